//! Threat field, Eq. 1 (SPEC §2): `J(p) = sum_k s_k / d(p, TH_k)^4` over all known threats.
//!
//! [`threat_cost_direct`] is the definition, summed term by term. [`ThreatField`] gives the same
//! number to a proven relative error [`FIELD_REL_TOL`] (1e-6) at every point, in about
//! `O(log n)` work per query after an `O(n log n)` build; [`ThreatField::exceedance`] decides
//! `J(p) > threshold` exactly (as the direct sum decides it), mostly much faster than a value.
//!
//! # Method
//!
//! Threats of positive strength go into a kd-tree (median split on the longer side, leaves of at
//! most 32). Every node stores its centre `c` (the bounding-box centre), a radius `R` with
//! `|w_k - c| <= R` for each of its threats `w_k`, its total strength `S`, and the complex
//! moments `M_nm = sum_k s_k delta_k^n conj(delta_k)^m`, `delta_k = w_k - c`, `0 <= n, m <= 10`
//! (stored scaled by `R^(n+m)`, for `m <= n` only: `M_mn = conj(M_nm)`).
//!
//! Write points as complex numbers and let `u = p - c`, `r = |u|`, `tau = R / r < 1`,
//! `t_k = delta_k / u` (so `|t_k| <= tau`). Then `p - w_k = u (1 - t_k)` and
//!
//! ```text
//! |p - w_k|^-4 = r^-4 |(1 - t_k)^-2|^2,   (1 - t)^-2 = sum_{n>=0} (n + 1) t^n.
//! ```
//!
//! Truncating the series at `n <= q` (`A_q(t)`, tail `B_q(t)`) gives the order-`q` expansion of
//! the node:
//!
//! ```text
//! J_node(p) ≈ r^-4 sum_k s_k |A_q(t_k)|^2 = r^-4 sum_{n,m<=q} (n+1)(m+1) u^-n conj(u)^-m M_nm.
//! ```
//!
//! # Error bound of one node
//!
//! With `F = (1 - tau)^-2 = sum (n + 1) tau^n` and
//! `T_q = sum_{n>q} (n + 1) tau^n = tau^(q+1) ((q + 2) - (q + 1) tau) / (1 - tau)^2`, each threat
//! has `|B_q(t_k)| <= T_q` and `|A_q(t_k)| <= F - T_q`, so
//! `| |A + B|^2 - |A|^2 | <= 2 |A| |B| + |B|^2 <= T_q (2 F - T_q) =: e_q(tau)`. Summing with the
//! weights `s_k >= 0`: `|J_node - expansion| <= S r^-4 e_q(tau)`. Besides, every term is at least
//! `s_k / (r + R)^4`, so `J_node >= S / (r + R)^4` and `J_node >= expansion - S r^-4 e_q`.
//!
//! *Tighter: effective strengths.* The bound above puts every threat on the rim `|delta| = R`.
//! The per-threat bound holds with `x_k = |t_k| = rho_k / r` (`rho_k = |delta_k|`) in place of
//! `tau`: `e_q(x) = 2 T_q(x) A_q(x) + T_q(x)^2` with `A_q(x) = sum_{n<=q} (n + 1) x^n`, a power
//! series with non-negative coefficients whose lowest power is `x^(q+1)`. So `e_q(x) / x^(q+1)`
//! is non-decreasing and `e_q(x_k) <= (x_k / tau)^(q+1) e_q(tau) = (rho_k / R)^(q+1) e_q(tau)`.
//! Summing: `|J_node - expansion| <= W_q r^-4 e_q(tau)` with
//! `W_q = sum_k s_k (rho_k / R)^(q+1) <= S`, stored per node and order (computed upwards by a
//! factor `1 + 1e-9` for its own rounding, capped at `S`). For threats spread over a node `W_q`
//! is a few percent of `S` (it cannot be below the strength of the farthest threat); this
//! removed a third of the direct terms of the `bench plan` workload.
//!
//! # Error bound of a query
//!
//! A query walks the tree from the root, nearer child first (the nearest threats dominate
//! `1/d^4`, so the certified lower bound `L` grows fast). A node with `tau < 0.75` whose bound
//! `S r^-4 e_q` fits its share of the budget for some `q <= 10` is summed by its expansion (or
//! directly, if that is cheaper); a leaf is summed directly; any other node is opened. Children
//! partition their parent, so the summed nodes partition the threats and
//! `J = sum_nodes J_node` exactly. The query keeps `E = sum e_node` (error bound: truncation
//! and the node's own rounding, see "Rounding") and `L = sum low_node` (the direct value
//! deflated by its rounding for direct nodes, `max(S/(r+R)^4, est - e)` for expanded ones),
//! hence `|Ĵ - J| <= E` and `L <= J` up to the rounding of these running sums, which
//! `Outcome::interval` adds (`(k + 16) u` relative for `k` summed nodes). With
//! `eps = 0.999 rel_tol` two budget rules are used:
//!
//! 1. *Fast pass* (heuristic share `0.15 tau^2 eps L` per node for truncation, and at most
//!    `0.01 eps L` for the node's rounding). Its result is returned only if the certificate
//!    `E' <= rel_tol L'` holds at the end (`E'`, `L'`: `E`, `L` with the running sums' rounding);
//!    then `|Ĵ - J| <= E' <= rel_tol L' <= rel_tol J`.
//! 2. *Provable pass*, run when the certificate fails (rare): a node may spend
//!    `(eps L - E) * S_node / S_unvisited`, truncation plus rounding, at most the unspent
//!    budget, so `E <= eps L` is an invariant (`L` only grows; a direct leaf adds at most
//!    `46 u` of its value to `E`), and the `1e-3 rel_tol` left over covers the running sums
//!    while they have fewer than about `4e-4 rel_tol / u` terms (3.6 million at 1e-6). Where
//!    even that fails (a tolerance below about 1e-13, or trees of billions of nodes) the query
//!    sums every threat directly.
//!
//! Threats added by [`ThreatField::insert`] wait in a side list summed exactly (and counted in
//! `L` from the start) until it holds [`SIDE_LIST_MAX`] threats, when the tree is rebuilt.
//!
//! # Groups of queries
//!
//! [`ThreatField::costs`] on a long batch sorts the points along a Z-curve and cuts them into
//! groups of at most 16 consecutive points, which walk the tree together: one traversal decides
//! every node once for the whole group. Let `b` be the group's bounding-box centre and `rho` a
//! radius with `|p - b| <= rho` for each of its points. For a node, `d = |b - c| - rho <= |p - c|`
//! at every point (triangle inequality; `|b - c|` is deflated and `rho` inflated by `1e-12`
//! relative, far more than their rounding). If `R < 0.75 d`, every point has `tau_p = R / |p - c|
//! <= R / d`, and `h_q` and `r^-4` are increasing in `tau` and decreasing in `r`, so the single
//! bound `W_q d^-4 h_q(R / d)` of the chosen order `q` holds at every point: each point evaluates
//! the node's expansion at its own `u = p - c` and adds that bound to its own `E`; its `L` gets
//! `max(S / (d' + R)^4, value - bound)` with `d' = |b - c| + rho >= |p - c|` (inflated likewise),
//! one interval bound for the whole group. Leaves (and nodes where the direct sum is cheaper) are summed directly at each
//! point; other nodes are opened, nearer child to `b` first. The budget is the fast pass's, with
//! the smallest running `L` of the group. Summed nodes still partition the threats for every
//! point, so `|Ĵ_p - J_p| <= E_p` and `L_p <= J_p` per point; a point is answered only if its
//! certificate `E_p <= eps L_p` holds, and otherwise alone by [`ThreatField::cost`] (fast, then
//! provable pass). Every batch value is thus within `rel_tol` of `J`. It depends on the point's
//! group (so, in the last bits, on the batch), never on the thread count; short batches
//! (under 4096 points) are evaluated point by point and equal [`ThreatField::cost`] bit for bit.
//! With AVX2 a node's expansion is evaluated at all points of the group at once (4 per vector),
//! and a direct sum runs over the threats with the group's points in the lanes (pairs per
//! division as below; if any product is out of range, point by point instead). Each lane's arithmetic is that of
//! its own point, so the rounding bounds below hold unchanged (an FMA rounds once, never more
//! often than the product and sum it replaces). On the `bench plan` workload a group visits a
//! tenth of the nodes per point that single queries visit, with about 20 % more expansions and
//! as many direct terms (100k threats: 11 nodes, 39 expansions, 1770 direct terms per point).
//!
//! # Direct sums
//!
//! Direct sums add terms in pairs with one division, `a / x + b / y = (a y + b x) / (x y)`, in
//! four independent lanes (module `kernel`), with AVX2 + FMA when the CPU has them (detected at
//! run time; AVX-512F for groups of points, below) and plain `f64` otherwise; extreme distances, where some `x y` is not a normal number
//! (or NaN), sum term by term. Per term: `dx`, `dy` one rounding each; `d^2` two (FMA:
//! `fma(dx, dx, dy * dy)`) or three; `d^4` one more: `d^4` is within `9 u` relative of the real
//! value (second order neglected, as everywhere here), and so is each real term `s / d^4`
//! computed from it. A pair then adds `num` (two roundings, both kernels: with FMA the product
//! `s_j x` and the fused `s_i y + s_j x`; without it the two products and their sum: two per
//! term either way), `x y` (one) and the division (one): at most `4 u` per term beyond the `9 u`,
//! all on non-negative quantities (the unpaired block of 4 and the tail: one division, `1 u`).
//! The lanes and the tail are sums of non-negative terms: `(m - 1) u` relative for `m` terms, in
//! any order. Every kernel result is therefore within `(m + 12) u` relative of the real sum of
//! its `m` terms (first order). On CPUs with AVX-512F the group sums (points in 8 lanes) replace
//! each pair's division by a reciprocal refined by two Newton steps, within `1.13 u` of `1 / (x y)`,
//! and add `num · r` with one FMA (module `kernel`, `avx512`): `0.13 u` more per pair, still
//! within `(m + 13) u`, the bound every kernel is held to here, far inside the per-threat
//! allowance below. A kernel's result depends only on its input, so every kernel is
//! deterministic (they may differ from each other in the last bits).
//!
//! *Rounding.* All terms are non-negative, so a floating-point sum of `n` of them has relative
//! error at most `n u` (`u = 2^-53`). A node's scaled moments (`|t| <= 1`) carry absolute errors
//! at most `(n_node + 40) u S`; the expansion's terms `(n+1)(m+1) |u|^-n |u|^-m |M_nm|` add up
//! to at most `S r^-4 (1 - tau)^-4 = S / (r - R)^4`, and its evaluation (powers of `w`, 66
//! products and sums, `r^-4`) adds at most about `150 u` of that. So each accepted expansion is
//! within `4 (n_node + 200) u S / (r - R)^4` of the real expansion (a factor 4 to spare), and
//! that is added to the node's `e` (for a group, at `r = d_min`, the largest). A direct node of
//! `m` terms is within `(m + 14) u` of its value (above). Every node thus pays for its own
//! rounding: the bound no longer grows with the total `n`. (It used to be one global
//! `4 * 2401 (n + 200) u`, taken from the budget: at 933k threats the budget was 0 and every
//! query summed every threat directly; issue 14.) The heuristic passes expand a node only if its
//! rounding is at most 1 % of the budget, so near nodes of many threats are opened instead.
//!
//! # Threshold decisions
//!
//! [`ThreatField::exceedance`] decides `J(p) > threshold` (no-fly triangles, SPEC §3) without
//! computing `J` to 1e-6. Let `D` be the floating-point direct sum ([`threat_cost_direct`] over
//! [`ThreatField::threats`], in that order); the answer is always `D > threshold`, bit for bit.
//!
//! *Why this is exact.* Each term `s / (dx^2 + dy^2)^2` of `D` is within `10 u` of its real value
//! (five roundings, `dx` included), and the sequential sum of `n` non-negative terms adds at most
//! `(n - 1) u` relative, so `|D - J| <= gamma J` with `gamma = (n + 16) u` (inflated by 0.1 % for
//! second-order terms; thresholds outside `[1e-280, 1e280]` go straight to direct summation, so
//! no underflow spoils this). A tree traversal gives, for the real `J`, an interval
//! `J in [lo, hi]`, `lo = max(est - E', L')`, `hi = est + E'` (truncation and rounding as above,
//! `Outcome::interval`), so
//! `D in [lo (1 - gamma), hi (1 + gamma)]` (8 more `u` cover the rounding of these products).
//! If `lo (1 - gamma) > threshold` then `D > threshold`; if `hi (1 + gamma) <= threshold` then
//! `D <= threshold`. Only when neither holds is another pass made, and after the last one `D`
//! itself is summed (`O(n)`).
//!
//! *Passes.* The traversal is the one above with an *absolute* budget `eta * threshold` shared
//! by the same heuristic rule (`KAPPA tau^2` per node), `eta = 1/8, 1e-3, 1e-6, 1e-9`: far from
//! the threshold the first, very cheap pass decides (at `J << threshold` low orders and big nodes
//! suffice; at `J >> threshold` the traversal stops as soon as `low` alone decides, usually after
//! the nearest leaf). Only points with `J` within about `1e-3` of the threshold need the second
//! pass, within about `1e-6` the third, `1e-9` the fourth, and within about `gamma + 1e-9` the
//! direct sum, which therefore also settles every case where `D` itself lies within rounding of
//! the threshold: the answer is then `D`'s, whichever side of the threshold the real `J` is.
//! That last step is `O(n)` and cannot be avoided: `D`'s bits depend on the order of all `n`
//! terms. It is reached only by points whose `J` lies within about `1e-9` relative of the
//! threshold, which a generic field hardly ever has (none in the 2 million centroids of the
//! 1M-threat benchmarks); a field built so that many centroids sit exactly on the threshold (a
//! lattice with `no_fly_radius` tuned to it) pays `O(n)` for each of those.
//!
//! *Batches.* [`ThreatField::exceedance_batch`] on at least 4096 points makes the first pass in
//! groups of nearby points, as [`ThreatField::costs`] does ("Groups of queries"): one traversal
//! with the first pass's absolute budget decides every node for the whole group, with bounds
//! valid at each of its points, and stops once every point's lower bound is past the stop level.
//! Each point then has its own certified interval and is decided by the same two tests; a point
//! they leave undecided is decided alone, by every pass as above. The answers are therefore
//! still `D > threshold`; a bound may depend on the point's group.
//!
//! *Bounds for increments.* The [`Exceedance::bound`] of a "no" answer is some `U` with
//! `D <= U <= threshold`. When a threat is appended, the new direct sum is `fl(D + term)` and
//! rounding is monotone, so `fl(U + term)` (the term computed as [`threat_cost_direct`] does)
//! bounds it again: a caller can keep "no" answers current with one term per insertion and decide
//! afresh only when the bound passes the threshold (`sim::live` does). A "yes" stays "yes": `D`
//! never decreases as threats are added.
//!
//! *Special values.* A query exactly on a threat of positive strength gives `+inf`; a threat of
//! strength 0 adds nothing anywhere (not even on itself, where `0/0` would be NaN); no threats,
//! or only zero strengths, give 0.

mod kernel;
mod tree;

use crate::geom::Vec2;
use crate::scenario::Threat;
use rayon::prelude::*;
use std::fmt;
pub use tree::QueryStats;
use kernel::Kernel;
use tree::{Budget, GROUP, GroupBudget, Tree};

/// Most points [`ThreatField::costs_group`] takes at once.
pub const GROUP_MAX: usize = GROUP;

/// Relative error bound guaranteed by [`ThreatField`] (1e-6): SPEC §2.
pub const FIELD_REL_TOL: f64 = 1e-6;

/// Below this many threats of positive strength no tree is built; every query sums directly.
pub const DIRECT_MAX: usize = 64;

/// Most pop-up threats kept in the side list before [`ThreatField::insert`] rebuilds the tree.
pub const SIDE_LIST_MAX: usize = 128;

/// `u = 2^-53`, the unit roundoff of `f64`.
const UNIT_ROUNDOFF: f64 = f64::EPSILON / 2.0;

/// Relative rounding bound of [`threat_cost_direct`] over `n` threats: `(n + 16) u`, inflated by
/// 0.1 % for the second-order terms (module docs, "Threshold decisions").
fn direct_rounding(n: usize) -> f64 {
    (n as f64 + 16.0) * UNIT_ROUNDOFF * 1.001
}

/// Thresholds outside `[THRESHOLD_MIN, THRESHOLD_MAX]` (and NaN) are decided by direct summation:
/// the rounding analysis assumes normal numbers.
const THRESHOLD_MIN: f64 = 1e-280;
/// See [`THRESHOLD_MIN`].
const THRESHOLD_MAX: f64 = 1e280;

/// Absolute truncation budgets of the successive passes of [`ThreatField::exceedance`], as
/// fractions of the threshold; undecided after the last, it sums directly.
const EXCEEDANCE_PASSES: [f64; 4] = [0.125, 1e-3, 1e-6, 1e-9];

/// Traversal diagnostics summed over a batch (see [`ThreatField::costs_stats`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BatchStats {
    /// Query points.
    pub points: usize,
    /// Tree nodes visited (a node visited once for a group of points counts once).
    pub nodes_visited: usize,
    /// Multipole expansions evaluated (one per point and node).
    pub expansions: usize,
    /// Threat terms summed directly (one per point and threat).
    pub direct_terms: usize,
    /// Points whose shared traversal missed its certificate and that were evaluated alone.
    pub fallbacks: usize,
}

impl BatchStats {
    fn add(&mut self, s: &QueryStats, fallbacks: usize) {
        self.nodes_visited += s.nodes_visited;
        self.expansions += s.expansions;
        self.direct_terms += s.direct_terms;
        self.fallbacks += fallbacks;
    }
}

/// A certified threshold decision (see [`ThreatField::exceedance`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Exceedance {
    /// Whether `threat_cost_direct(threats, p) > threshold`.
    pub exceeds: bool,
    /// A bound of that direct sum `D` (units of `J`): `threshold < bound <= D` when `exceeds`,
    /// `D <= bound <= threshold` otherwise (`bound = D` when it was summed directly).
    pub bound: f64,
}

/// The error budget a traversal shares among its nodes for a relative tolerance `rel_tol`:
/// [`BUDGET_SHARE`] of it, the rest covering the rounding of the traversal's running sums
/// (module docs, "Rounding").
fn truncation_budget(rel_tol: f64) -> f64 {
    rel_tol * BUDGET_SHARE
}

/// Share of the tolerance the nodes' truncation and rounding bounds may use (the rest, `1e-3`
/// relative, covers the rounding of the running sums: `(nodes + 16) u`, far below it).
const BUDGET_SHARE: f64 = 1.0 - 1e-3;

/// Eq. 1 by direct summation: the tested reference. `p` in m, result in `1/m^4` (times strength).
///
/// A point exactly on a threat of positive strength gives `+inf`; threats of strength 0 add 0.
pub fn threat_cost_direct(threats: &[Threat], p: Vec2) -> f64 {
    threats
        .iter()
        .filter(|t| t.strength > 0.0)
        .map(|t| {
            let d2 = p.dist2(t.position);
            t.strength / (d2 * d2)
        })
        .sum()
}

/// Eq. 1 to a proven relative error (default [`FIELD_REL_TOL`]), for many queries.
///
/// ```
/// use uavcoop::field::{ThreatField, threat_cost_direct, FIELD_REL_TOL};
/// use uavcoop::geom::Vec2;
/// use uavcoop::scenario::Threat;
///
/// let threats: Vec<Threat> = (0..500)
///     .map(|i| Threat { position: Vec2::new((i % 25) as f64 * 100.0, (i / 25) as f64 * 100.0), strength: 1.0 })
///     .collect();
/// let field = ThreatField::new(&threats);
/// let p = Vec2::new(1234.5, 987.6);
/// let (fast, exact) = (field.cost(p), threat_cost_direct(&threats, p));
/// assert!((fast - exact).abs() <= FIELD_REL_TOL * exact);
/// ```
#[derive(Clone)]
pub struct ThreatField {
    /// All threats, in insertion order.
    threats: Vec<Threat>,
    /// Tree over the positive-strength threats present at the last (re)build.
    tree: Option<Tree>,
    /// Positive-strength threats not in the tree (structure of arrays): summed directly.
    side_x: Vec<f64>,
    side_y: Vec<f64>,
    side_s: Vec<f64>,
    /// Direct-sum kernel (of the side list; the tree has its own).
    kernel: Kernel,
    /// Requested relative tolerance.
    rel_tol: f64,
}

impl fmt::Debug for ThreatField {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ThreatField")
            .field("threats", &self.threats.len())
            .field("tree_threats", &self.tree.as_ref().map_or(0, Tree::len))
            .field("tree_nodes", &self.tree.as_ref().map_or(0, Tree::node_count))
            .field("side_list", &self.side_s.len())
            .field("rel_tol", &self.rel_tol)
            .finish()
    }
}

impl ThreatField {
    /// Builds the field with the tolerance [`FIELD_REL_TOL`]; `O(n log n)`.
    pub fn new(threats: &[Threat]) -> Self {
        Self::with_tolerance(threats, FIELD_REL_TOL)
    }

    /// Builds the field with relative tolerance `rel_tol` (dimensionless, capped at 0.5). A
    /// tolerance that is not a positive number (0, negative, NaN) means exact: every term is
    /// summed directly.
    pub fn with_tolerance(threats: &[Threat], rel_tol: f64) -> Self {
        let rel_tol = if rel_tol > 0.0 { rel_tol.min(0.5) } else { 0.0 };
        let mut field = ThreatField {
            threats: threats.to_vec(),
            tree: None,
            side_x: Vec::new(),
            side_y: Vec::new(),
            side_s: Vec::new(),
            kernel: Kernel::detect(),
            rel_tol,
        };
        field.rebuild();
        field
    }

    /// Puts every positive-strength threat into a fresh tree (or the side list when few).
    fn rebuild(&mut self) {
        self.side_x.clear();
        self.side_y.clear();
        self.side_s.clear();
        let positive = self.threats.iter().filter(|t| t.strength > 0.0).count();
        if positive >= DIRECT_MAX && self.rel_tol > 0.0 {
            self.tree = Tree::build(&self.threats);
        } else {
            self.tree = None;
            for t in self.threats.iter().filter(|t| t.strength > 0.0) {
                self.side_x.push(t.position.x);
                self.side_y.push(t.position.y);
                self.side_s.push(t.strength);
            }
        }
    }

    fn push_side(&mut self, t: &Threat) {
        self.side_x.push(t.position.x);
        self.side_y.push(t.position.y);
        self.side_s.push(t.strength);
    }

    /// `J(p)` of Eq. 1 (`p` in m), within the relative tolerance of the field.
    ///
    /// Allocation-free. `+inf` on a threat of positive strength; NaN only for a NaN point.
    pub fn cost(&self, p: Vec2) -> f64 {
        self.cost_impl::<false>(p).0
    }

    /// [`cost`](Self::cost) with the traversal's diagnostics (same value, same bits).
    pub fn cost_stats(&self, p: Vec2) -> (f64, QueryStats) {
        self.cost_impl::<true>(p)
    }

    #[inline]
    fn cost_impl<const STATS: bool>(&self, p: Vec2) -> (f64, QueryStats) {
        let mut stats = QueryStats::default();
        let side = self.kernel.direct(&self.side_x, &self.side_y, &self.side_s, p);
        if STATS {
            stats.direct_terms += self.side_s.len();
        }
        let Some(tree) = &self.tree else {
            return (side, stats);
        };
        if !p.is_finite() {
            stats.direct_terms += tree.len();
            return (side + tree.direct_all(p), stats);
        }
        let eps = truncation_budget(self.rel_tol);
        let start = tree::Outcome::direct(side, self.side_s.len());
        let fast = tree.eval(p, eps, start, Budget::Fast, f64::INFINITY, &mut stats);
        if fast.certified(self.rel_tol) {
            return (fast.est, stats);
        }
        stats.fallback = true;
        let sure = tree.eval(p, eps, start, Budget::Provable, f64::INFINITY, &mut stats);
        if sure.certified(self.rel_tol) {
            return (sure.est, stats);
        }
        // Only for tolerances near the rounding of a direct sum (below about 1e-13) or trees of
        // billions of nodes: the direct sum is then the best there is.
        stats.direct_terms += tree.len();
        (side + tree.direct_all(p), stats)
    }

    /// Calls `f(position, strength)` for every threat of positive strength inside the box
    /// `[x_min, y_min, x_max, y_max]` (m): the tree's in tree order, then the side list's.
    pub fn for_each_threat_in_box(&self, b: [f64; 4], mut f: impl FnMut(Vec2, f64)) {
        if let Some(tree) = &self.tree {
            tree.for_each_in_box(b, &mut f);
        }
        for ((&x, &y), &s) in self.side_x.iter().zip(&self.side_y).zip(&self.side_s) {
            let p = Vec2::new(x, y);
            if tree::in_box(b, p) {
                f(p, s);
            }
        }
    }

    /// [`cost`](Self::cost) at every point, to the same guarantee, in parallel (rayon). Batches
    /// of at least 4096 points are evaluated in groups of nearby points sharing one traversal
    /// (module docs, "Groups of queries"): a value then depends on its point and its group, so it
    /// may differ from [`cost`](Self::cost) in the last bits; it never depends on the thread
    /// count. Shorter batches equal [`cost`](Self::cost) bit for bit.
    ///
    /// # Panics
    /// If `points` and `out` differ in length (a caller bug).
    pub fn costs(&self, points: &[Vec2], out: &mut [f64]) {
        self.costs_impl::<false>(points, out);
    }

    /// [`costs`](Self::costs) with the traversal diagnostics summed over the batch (same
    /// values, same bits).
    ///
    /// # Panics
    /// If `points` and `out` differ in length (a caller bug).
    pub fn costs_stats(&self, points: &[Vec2], out: &mut [f64]) -> BatchStats {
        self.costs_impl::<true>(points, out)
    }

    fn costs_impl<const STATS: bool>(&self, points: &[Vec2], out: &mut [f64]) -> BatchStats {
        assert_eq!(points.len(), out.len(), "costs: points and out differ in length");
        if points.len() < BATCH_SORT_MIN || self.tree.is_none() {
            let mut stats = vec![QueryStats::default(); if STATS { points.len() } else { 0 }];
            if STATS {
                self.par_map(points, &mut stats, |p| self.cost_stats(p).1);
            }
            self.par_map(points, out, |p| self.cost(p));
            let mut total = BatchStats { points: points.len(), ..BatchStats::default() };
            for s in &stats {
                total.add(s, 1);
            }
            return total;
        }
        let order = morton_order(points);
        let mut values = vec![0.0; points.len()];
        let mut stats = vec![BatchStats::default(); if STATS { order.len().div_ceil(GROUP) } else { 0 }];
        let run = |v: &mut [f64], idx: &[u32]| {
            let mut ps = [Vec2::ZERO; GROUP];
            for (p, &i) in ps.iter_mut().zip(idx) {
                *p = points[i as usize];
            }
            self.cost_group::<STATS>(&ps[..idx.len()], v)
        };
        if STATS {
            values.par_chunks_mut(GROUP).zip(order.par_chunks(GROUP)).zip(stats.par_iter_mut()).with_min_len(32).for_each(
                |((v, idx), s)| *s = run(v, idx),
            );
        } else {
            values.par_chunks_mut(GROUP).zip(order.par_chunks(GROUP)).with_min_len(32).for_each(|(v, idx)| {
                run(v, idx);
            });
        }
        for (v, &i) in values.iter().zip(&order) {
            out[i as usize] = *v;
        }
        let mut total = BatchStats::default();
        for s in &stats {
            total.points += s.points;
            total.nodes_visited += s.nodes_visited;
            total.expansions += s.expansions;
            total.direct_terms += s.direct_terms;
            total.fallbacks += s.fallbacks;
        }
        total
    }

    /// [`costs`](Self::costs) at the cell centres of a grid over `region`: `cols` columns and as
    /// many rows as its aspect ratio gives, within `min_rows..=2 * cols`; row-major from the top
    /// row (largest y) down. Returns the number of rows and the values (the heat maps of the
    /// figures and of the workbench).
    pub fn costs_on_grid(&self, region: &crate::scenario::Region, cols: usize, min_rows: usize) -> (usize, Vec<f64>) {
        let size = region.size();
        let cols = cols.max(1);
        let rows = ((cols as f64 * size.y / size.x).round() as usize).clamp(min_rows.max(1), 2 * cols);
        let (cw, ch) = (size.x / cols as f64, size.y / rows as f64);
        let pts: Vec<Vec2> = (0..rows * cols)
            .map(|i| Vec2::new(region.min.x + (i % cols) as f64 * cw + cw / 2.0, region.max.y - (i / cols) as f64 * ch - ch / 2.0))
            .collect();
        let mut j = vec![0.0; pts.len()];
        self.costs(&pts, &mut j);
        (rows, j)
    }

    /// [`cost`](Self::cost) at a few nearby points (at most [`GROUP_MAX`], e.g. the nodes of
    /// one quadrature panel), to the same guarantee, with one shared traversal of the tree
    /// (module docs, "Groups of queries"), on the calling thread. A value depends on its point
    /// and its group, so it may differ from [`cost`](Self::cost) in the last bits.
    ///
    /// # Panics
    /// If `points` and `out` differ in length or hold more than [`GROUP_MAX`] points (a
    /// caller bug).
    pub fn costs_group(&self, points: &[Vec2], out: &mut [f64]) {
        assert!(points.len() == out.len() && points.len() <= GROUP, "costs_group: at most {GROUP} points, one value each");
        if !points.is_empty() {
            self.cost_group::<false>(points, out);
        }
    }

    /// [`cost`](Self::cost) to the same guarantee at a group of at most [`GROUP`] nearby points,
    /// with one shared traversal (module docs, "Groups of queries"); a point whose certificate
    /// fails (or any point, if one is not finite) gets `cost` alone.
    fn cost_group<const STATS: bool>(&self, ps: &[Vec2], out: &mut [f64]) -> BatchStats {
        let g = ps.len().min(out.len()).min(GROUP);
        let mut total = BatchStats { points: g, ..BatchStats::default() };
        let Some(tree) = &self.tree else {
            for (p, o) in ps.iter().zip(out.iter_mut()) {
                *o = self.cost(*p);
            }
            return total;
        };
        let eps = truncation_budget(self.rel_tol);
        let mut acc = [tree::Outcome::default(); GROUP];
        let mut shared = QueryStats::default();
        if ps[..g].iter().all(|p| p.is_finite()) {
            for (a, p) in acc.iter_mut().zip(&ps[..g]) {
                let side = self.kernel.direct(&self.side_x, &self.side_y, &self.side_s, *p);
                *a = tree::Outcome::direct(side, self.side_s.len());
            }
            shared.direct_terms += g * self.side_s.len();
            tree.eval_group(&ps[..g], GroupBudget::Fast(eps), &mut acc[..g], &mut shared);
        } else {
            // Never certified below: every point alone.
            acc.iter_mut().for_each(|a| a.err = f64::INFINITY);
        }
        total.add(&shared, 0);
        for ((p, o), a) in ps.iter().zip(out.iter_mut()).zip(&acc[..g]) {
            *o = if a.certified(self.rel_tol) {
                a.est
            } else if STATS {
                let (v, s) = self.cost_stats(*p);
                total.add(&s, 1);
                v
            } else {
                self.cost(*p)
            };
        }
        total
    }

    /// Whether `J(p) > threshold` (`p` in m, `threshold` in the units of `J`), decided exactly:
    /// the answer is always that of `threat_cost_direct(self.threats(), p) > threshold`, the
    /// floating-point direct sum, whatever the tolerance of the field. See
    /// [`exceedance`](Self::exceedance) and the module docs ("Threshold decisions").
    pub fn exceeds(&self, p: Vec2, threshold: f64) -> bool {
        self.exceedance(p, threshold).exceeds
    }

    /// [`exceeds`](Self::exceeds) at every point, in parallel; bits independent of the thread
    /// count.
    ///
    /// # Panics
    /// If `points` and `out` differ in length (a caller bug).
    pub fn exceeds_batch(&self, points: &[Vec2], threshold: f64, out: &mut [bool]) {
        assert_eq!(points.len(), out.len(), "exceeds_batch: points and out differ in length");
        self.par_map(points, out, |p| self.exceeds(p, threshold));
    }

    /// [`exceedance`](Self::exceedance) at every point, in parallel. The decisions are those of
    /// [`exceeds`](Self::exceeds), always. Batches of at least 4096 points make their first pass
    /// in groups of nearby points sharing one traversal (module docs, "Threshold decisions"), so
    /// a bound may depend on the point's group; it never depends on the thread count.
    ///
    /// # Panics
    /// If `points` and `out` differ in length (a caller bug).
    pub fn exceedance_batch(&self, points: &[Vec2], threshold: f64, out: &mut [Exceedance]) {
        assert_eq!(points.len(), out.len(), "exceedance_batch: points and out differ in length");
        let grouped = match &self.tree {
            Some(tree) if points.len() >= BATCH_SORT_MIN => self.decision_bounds(tree, threshold).map(|b| (tree, b)),
            _ => None,
        };
        let Some((tree, (slack, stop))) = grouped else {
            self.par_map(points, out, |p| self.exceedance(p, threshold));
            return;
        };
        let order = morton_order(points);
        let mut values = vec![Exceedance::default(); points.len()];
        values.par_chunks_mut(GROUP).zip(order.par_chunks(GROUP)).with_min_len(32).for_each(|(v, idx)| {
            let mut ps = [Vec2::ZERO; GROUP];
            for (p, &i) in ps.iter_mut().zip(idx) {
                *p = points[i as usize];
            }
            self.exceedance_group(tree, &ps[..idx.len()], threshold, (slack, stop), v);
        });
        for (v, &i) in values.iter().zip(&order) {
            out[i as usize] = *v;
        }
    }

    /// The decisions at a group of at most [`GROUP`] nearby points: a first pass shared by the
    /// group (the budget of the first pass of [`exceedance`](Self::exceedance), stopping once
    /// every point's lower bound decides); a point it leaves undecided (or any point, if one is
    /// not finite) gets [`exceedance`](Self::exceedance) alone.
    fn exceedance_group(&self, tree: &Tree, ps: &[Vec2], threshold: f64, (slack, stop): (f64, f64), out: &mut [Exceedance]) {
        let g = ps.len().min(out.len()).min(GROUP);
        let mut acc = [tree::Outcome::default(); GROUP];
        let finite = ps[..g].iter().all(|p| p.is_finite());
        if finite {
            for (a, p) in acc.iter_mut().zip(&ps[..g]) {
                let side = self.kernel.direct(&self.side_x, &self.side_y, &self.side_s, *p);
                *a = tree::Outcome::direct(side, self.side_s.len());
            }
            let budget = GroupBudget::Absolute { eps: EXCEEDANCE_PASSES[0] * threshold, stop_above: stop };
            tree.eval_group(&ps[..g], budget, &mut acc[..g], &mut QueryStats::default());
        }
        for ((p, o), a) in ps.iter().zip(out.iter_mut()).zip(&acc[..g]) {
            let shared = if finite { decided(a, threshold, slack) } else { None };
            *o = shared.unwrap_or_else(|| self.exceedance(*p, threshold));
        }
    }

    /// The slack and the stop level of a threshold decision over `tree` (module docs, "Threshold
    /// decisions"): the direct sum `D` lies within `slack` relative of the real `J`, and a running
    /// `low` above `stop` decides "yes" whatever the number of summed nodes. `None` where only the
    /// direct sum decides (a threshold outside the normal range, or too many threats).
    fn decision_bounds(&self, tree: &Tree, threshold: f64) -> Option<(f64, f64)> {
        // J (real) lies in [lo, hi] => D lies in [lo (1 - slack), hi (1 + slack)].
        let slack = direct_rounding(self.threats.len()) + 8.0 * UNIT_ROUNDOFF;
        if !(THRESHOLD_MIN..=THRESHOLD_MAX).contains(&threshold) || slack > 1e-3 {
            return None;
        }
        // The running `low` past which `lo (1 - slack) > threshold` holds, whatever the number
        // of summed nodes (at most every node and the side list).
        let rho_max = tree::Outcome::sum_rounding(tree.node_count() as u32 + 1);
        Some((slack, threshold / (1.0 - rho_max) / (1.0 - slack) * (1.0 + 8.0 * UNIT_ROUNDOFF)))
    }

    /// The decision of [`exceeds`](Self::exceeds) with a certified bound of the direct sum
    /// `D = threat_cost_direct(self.threats(), p)`: `threshold < bound <= D` when it exceeds,
    /// `D <= bound <= threshold` when not. Allocation-free.
    pub fn exceedance(&self, p: Vec2, threshold: f64) -> Exceedance {
        self.exceedance_impl::<false>(p, threshold).0
    }

    /// [`exceedance`](Self::exceedance) with the traversal's diagnostics (summed over passes).
    pub fn exceedance_stats(&self, p: Vec2, threshold: f64) -> (Exceedance, QueryStats) {
        self.exceedance_impl::<true>(p, threshold)
    }

    fn exceedance_impl<const STATS: bool>(&self, p: Vec2, threshold: f64) -> (Exceedance, QueryStats) {
        let mut stats = QueryStats::default();
        let exact = |stats: &mut QueryStats| {
            stats.direct_terms += self.threats.len();
            let d = threat_cost_direct(&self.threats, p);
            Exceedance { exceeds: d > threshold, bound: d }
        };
        let Some(tree) = &self.tree else {
            return (exact(&mut stats), stats);
        };
        let Some((slack, stop)) = self.decision_bounds(tree, threshold).filter(|_| p.is_finite()) else {
            stats.fallback = true;
            return (exact(&mut stats), stats);
        };
        let side = self.kernel.direct(&self.side_x, &self.side_y, &self.side_s, p);
        if STATS {
            stats.direct_terms += self.side_s.len();
        }
        let start = tree::Outcome::direct(side, self.side_s.len());
        for eta in EXCEEDANCE_PASSES {
            let o = tree.eval(p, eta * threshold, start, Budget::Absolute, stop, &mut stats);
            if let Some(d) = decided(&o, threshold, slack) {
                return (d, stats);
            }
        }
        stats.fallback = true;
        (exact(&mut stats), stats)
    }

    /// `f` at every point, in parallel; long batches in Morton (Z-curve) order so that
    /// consecutive queries walk the same nodes (cache locality). Each value still depends on its
    /// own point only.
    fn par_map<T: Send + Copy + Default>(&self, points: &[Vec2], out: &mut [T], f: impl Fn(Vec2) -> T + Sync) {
        if points.len() < BATCH_SORT_MIN || self.tree.is_none() {
            points.par_iter().zip(out.par_iter_mut()).with_min_len(512).for_each(|(p, o)| *o = f(*p));
            return;
        }
        let order = morton_order(points);
        let mut values = vec![T::default(); points.len()];
        values.par_iter_mut().zip(order.par_iter()).with_min_len(512).for_each(|(v, &i)| *v = f(points[i as usize]));
        for (v, &i) in values.iter().zip(&order) {
            out[i as usize] = *v;
        }
    }

    /// Adds a (pop-up) threat: appended to a side list summed directly, `O(1)`; every
    /// [`SIDE_LIST_MAX`] insertions the tree is rebuilt (`O(n log n)`, amortised
    /// `O(n log n / SIDE_LIST_MAX)` per insertion).
    pub fn insert(&mut self, threat: Threat) {
        self.threats.push(threat);
        if threat.strength > 0.0 {
            self.push_side(&threat);
            if self.side_s.len() > SIDE_LIST_MAX {
                self.rebuild();
            }
        }
    }

    /// All threats, in insertion order.
    pub fn threats(&self) -> &[Threat] {
        &self.threats
    }

    /// Number of threats (including zero-strength ones).
    pub fn len(&self) -> usize {
        self.threats.len()
    }

    /// Whether there are no threats.
    pub fn is_empty(&self) -> bool {
        self.threats.is_empty()
    }

    /// The relative tolerance this field guarantees (dimensionless).
    pub fn rel_tol(&self) -> f64 {
        self.rel_tol
    }
}

/// The decision a traversal's outcome certifies against `threshold`, if any: `D` (the direct
/// sum) lies in `[lo (1 - slack), hi (1 + slack)]` (module docs, "Threshold decisions").
fn decided(o: &tree::Outcome, threshold: f64, slack: f64) -> Option<Exceedance> {
    let (lo, hi, _) = o.interval();
    let lo = lo * (1.0 - slack);
    if lo > threshold {
        return Some(Exceedance { exceeds: true, bound: lo });
    }
    let hi = hi * (1.0 + slack);
    (hi <= threshold).then_some(Exceedance { exceeds: false, bound: hi })
}

/// Batches at least this long are evaluated in Morton order.
const BATCH_SORT_MIN: usize = 4096;

/// Indices of `points` along a Z-order curve over their bounding box (non-finite points last,
/// in input order).
fn morton_order(points: &[Vec2]) -> Vec<u32> {
    crate::geom::curve_order(points, crate::geom::morton_key)
}

#[cfg(test)]
mod tests;
