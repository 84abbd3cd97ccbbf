//! Threat field, Eq. 1 (SPEC §2): `J(p) = sum_k s_k / d(p, TH_k)^4` over all known threats.
//!
//! [`threat_cost_direct`] is the definition, summed term by term. [`ThreatField`] gives the same
//! number to a proven relative error [`FIELD_REL_TOL`] (1e-6) at every point, in about
//! `O(log n)` work per query after an `O(n log n)` build.
//!
//! # Method
//!
//! Threats of positive strength go into a kd-tree (median split on the longer side, leaves of at
//! most 16). Every node stores its centre `c` (the bounding-box centre), a radius `R` with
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
//! # Error bound of a query
//!
//! A query walks the tree from the root, nearer child first (the nearest threats dominate
//! `1/d^4`, so the certified lower bound `L` grows fast). A node with `tau < 0.75` whose bound
//! `S r^-4 e_q` fits its share of the budget for some `q <= 10` is summed by its expansion (or
//! directly, if that is cheaper); a leaf is summed directly; any other node is opened. Children
//! partition their parent, so the summed nodes partition the threats and
//! `J = sum_nodes J_node` exactly. The query keeps `E = sum e_node` (error bound) and
//! `L = sum low_node` (exact value for direct nodes, `max(S/(r+R)^4, est - e)` for expanded ones),
//! hence `|Ĵ - J| <= E` and `L <= J`. Two budget rules are used:
//!
//! 1. *Fast pass* (heuristic share `0.05 tau^2 eps L` per node). Its result is returned only if
//!    the certificate `E <= eps L` holds at the end; then `|Ĵ - J| <= E <= eps L <= eps J`.
//! 2. *Provable pass*, run when the certificate fails (rare): a node may spend
//!    `(eps L - E) * S_node / S_unvisited`, at most the unspent budget, so `E <= eps L` is an
//!    invariant (`L` only grows), and again `|Ĵ - J| <= eps J`.
//!
//! Threats added by [`ThreatField::insert`] wait in a side list summed exactly (and counted in
//! `L` from the start) until it holds [`SIDE_LIST_MAX`] threats, when the tree is rebuilt.
//!
//! *Rounding.* All terms are non-negative, so the floating-point sum of `n` terms has relative
//! error at most `n 2^-53` (< 1e-11 for `n <= 10^5`); an expansion's terms are bounded by
//! `((1 + tau)/(1 - tau))^4 <= 5000` times its value, which keeps its rounding below 1e-11
//! relative as well. The budget therefore uses `0.999 rel_tol`, leaving `1e-3 rel_tol` for
//! rounding (enough for `rel_tol >= 1e-8`).
//!
//! *Special values.* A query exactly on a threat of positive strength gives `+inf`; a threat of
//! strength 0 adds nothing anywhere (not even on itself, where `0/0` would be NaN); no threats,
//! or only zero strengths, give 0.

mod tree;

use crate::geom::Vec2;
use crate::scenario::Threat;
use rayon::prelude::*;
use std::fmt;
pub use tree::QueryStats;
use tree::{Budget, Tree, direct};

/// Relative error bound guaranteed by [`ThreatField`] (1e-6): SPEC §2.
pub const FIELD_REL_TOL: f64 = 1e-6;

/// Below this many threats of positive strength no tree is built; every query sums directly.
pub const DIRECT_MAX: usize = 64;

/// Most pop-up threats kept in the side list before [`ThreatField::insert`] rebuilds the tree.
pub const SIDE_LIST_MAX: usize = 128;

/// Share of the tolerance given to the truncation bound; the rest covers rounding.
const ROUNDING_RESERVE: f64 = 0.999;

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

    /// Builds the field with relative tolerance `rel_tol` (dimensionless). A tolerance that is
    /// not a positive number (0, negative, NaN) means exact: every term is summed directly.
    pub fn with_tolerance(threats: &[Threat], rel_tol: f64) -> Self {
        let rel_tol = if rel_tol > 0.0 { rel_tol.min(0.5) } else { 0.0 };
        let mut field = ThreatField {
            threats: threats.to_vec(),
            tree: None,
            side_x: Vec::new(),
            side_y: Vec::new(),
            side_s: Vec::new(),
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
        let side = direct(&self.side_x, &self.side_y, &self.side_s, p);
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
        let eps = self.rel_tol * ROUNDING_RESERVE;
        let fast = tree.eval(p, eps, side, Budget::Fast, &mut stats);
        if fast.err <= eps * fast.low {
            return (side + fast.est, stats);
        }
        stats.fallback = true;
        let sure = tree.eval(p, eps, side, Budget::Provable, &mut stats);
        debug_assert!(sure.err <= eps * sure.low);
        (side + sure.est, stats)
    }

    /// [`cost`](Self::cost) at every point, in parallel (rayon). Each entry depends on its point
    /// only, so the bits do not depend on the thread count.
    ///
    /// # Panics
    /// If `points` and `out` differ in length (a caller bug).
    pub fn costs(&self, points: &[Vec2], out: &mut [f64]) {
        assert_eq!(points.len(), out.len(), "costs: points and out differ in length");
        points
            .par_iter()
            .zip(out.par_iter_mut())
            .with_min_len(512)
            .for_each(|(p, o)| *o = self.cost(*p));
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

#[cfg(test)]
mod tests;
