//! The exact solver: branch and bound over the set of used targets, a min-cost flow per set,
//! then a proven lexicographic canonicalisation.
//!
//! # Decomposition
//!
//! Write `φ(m) = g(m)` (ForceOver::Assigned) or `φ(m) = g(m) − g(0)` plus the constant
//! `M·g(0)` (ForceOver::All). For the set `S` of used targets, `|S| = n`,
//!
//! ```text
//! f(a) = Σ_i c_{i,a_i} + Σ_{j∈S} φ(m(j)) + g(n) (+ M·g(0))
//! ```
//!
//! so once `S` is fixed, `g(n)` is a constant and the rest is a min-cost flow in which every
//! target of `S` takes at least one UAV and the `(k+1)`-th UAV on a target costs
//! `g(k+1) − g(k)`. Those marginals increase for `k ≥ 1` because `g` is convex on `[1, ∞)`
//! (`g(m) = 2 − 2σ(2(m − 1))` and the logistic `σ` is concave on `[0, ∞)`), so successive
//! shortest paths with one arc per increment solve it exactly (module `flow`). The optimum
//! is the best of these flows over all feasible `S`.
//!
//! # Branch and bound with a Lagrangian bound
//!
//! A node fixes some targets in (`IN`) and some out (`OUT`); the rest are free (`U`); its
//! completions are the `S` with `IN ⊆ S ⊆ IN ∪ U`. Relax "each UAV takes exactly one target"
//! with a multiplier `λ_i` per assignable UAV (any real values). With reduced costs
//! `d_ij = c_ij − λ_i`, for every assignment `a` of the node,
//!
//! ```text
//! f(a) = Σ_i λ_i + Σ_{j∈S} (φ(m(j)) + Σ_{i on j} d_ij) + g(|S|) (+ M·g(0))
//!      ≥ Σ_i λ_i + Σ_{j∈S} h_j(λ) + g(|S|) (+ M·g(0)),
//! h_j(λ) = min_{m ≥ 1} (φ(m) + R_j(m)),   R_j(m) = sum of the m smallest d_ij (allowed pairs),
//! ```
//!
//! because the UAVs on `j` are some `m(j) ≥ 1` UAVs that may take `j`, and dropping the
//! disjointness of the UAV groups only lowers the value. Minimising over the completions,
//! `L(λ) = Σ λ + Σ_{IN} h_j + min_t (t smallest h_j over U + g(|IN| + t))` (`1 ≤ |IN| + t ≤ N`)
//! is a lower bound of the node **for every `λ`** (weak duality); `λ = μ` (each UAV's cheapest
//! cost) gives the previous per-target bound, so the new bound is never weaker at the root.
//! `h_j` is exact and cheap: `φ(m) + R_j(m)` is convex in `m ≥ 1` (`R_j` has ascending
//! increments, `φ` is convex there), so every negative `d_ij` is taken, then the next smallest
//! while `d < φ(m) − φ(m + 1)`, and the first UAV is forced.
//!
//! `λ` is improved by subgradient ascent (`s_i = 1 −` the number of chosen targets that took
//! `i`, Polyak steps towards the incumbent, the step factor halved after a few steps without
//! gain): [`ROOT_ITERATIONS`] at the root, [`NODE_ITERATIONS`] elsewhere, warm-started from
//! the parent's best `λ`. Only the value matters for correctness: whatever `λ` the ascent
//! reaches, the bound is valid. For a fully decided node the dual optimum equals the flow
//! value of `S` (the flow LP is integral), so the bound closes in on the leaf values.
//!
//! **Probing.** At the node's best `λ`, the bound with a free target `j` forced in (resp.
//! out) is the same formula with `j` moved to `IN` (resp. `OUT`), `O(|U|)` each. A side whose
//! bound exceeds the cutoff holds no optimum or tied set, so `j` is fixed to the other side
//! (both sides: the node is pruned); the node is re-bounded until nothing more is fixed. The
//! branching target is the free one whose weaker side has the largest bound, its lower-bound
//! side first.
//!
//! **Incumbent.** Before branching: every UAV on its cheapest target; during the root ascent,
//! the flow of the relaxed solution's set every [`HEURISTIC_EVERY`] iterations (Lagrangian
//! heuristic); then a local search over sets (add, drop or swap one target) from the best
//! one. Every evaluated set within the tie threshold of the incumbent at the time is recorded,
//! exactly like a leaf, so the heuristics only tighten the cutoff.
//!
//! A node is pruned when its bound exceeds the cutoff: the tie threshold of the incumbent
//! plus [`BOUND_SLACK`](super::BOUND_SLACK) plus the rounding allowance below, so pruning and
//! probing never remove an optimum or a tied set. A leaf (no free target) solves the flow for
//! `S = IN` (unless a heuristic already did) and evaluates `f` with the shared evaluation.
//! Hence the incumbent at the end is the optimum `f*`, and every set whose flow value is
//! within the tie threshold of `f*` was evaluated and recorded.
//!
//! **Rounding.** `L(λ)` and `eval` are sums of at most `K = N(M + 1) + 2M + 4` terms whose
//! absolute values add up to at most `W` (multipliers are kept in a box around each UAV's
//! costs, so `W` is known per problem); each sum is off by at most `K·ε·W` (`ε` the machine
//! epsilon). The cutoff adds `2·K·ε·W` (the search's `round_slack`), so a rounded bound never
//! prunes a node whose exact bound is within the threshold.
//!
//! # Lexicographic canonicalisation
//!
//! With `T = tie_threshold(f*)` the answer is the lexicographically smallest assignment with
//! `f ≤ T`. An assignment using exactly the set `S` has `f ≥` the flow value of `S`, so every
//! such assignment uses one of the recorded sets with flow value `≤ T`. For each of them the
//! smallest is built UAV by UAV: for UAV `i` (prefix already fixed) first restrict UAV `i` to
//! all its reachable targets below the current witness's choice at once and ask whether some
//! assignment has `f ≤ T` (one oracle call; usually none has, and `i` keeps its choice). If one
//! has, with `i` on `j0`, try the targets `j < j0` in ascending order, each by restricting UAV
//! `i` to `j` and solving the flow for `S` again (after a cheap bound check); the first `j` whose
//! restricted optimum has `f ≤ T` is the smallest feasible choice given the prefix and its flow
//! solution becomes the witness; if none does, `j0` is it. Then UAV `i` is fixed and the next
//! UAV follows. By induction the result is the lexicographically smallest
//! assignment using `S` with `f ≤ T`; the smallest over the recorded sets is the answer, the
//! same rule brute force applies.
//!
//! # Cost
//!
//! A flow costs `O(N·(k² + N·k))` for `k = |S|`; one evaluation of `L(λ)` `O(N·M)` plus small
//! sorts. The number of nodes is at most `2^(M+1)` (the problem is a facility-location problem
//! with convex loads, NP-hard in general), but on the instances measured the root bound plus
//! probing decides every target (real planner costs, N = 30 … 4000, M = 30: 2 nodes), and
//! random costs in the hard regime `N ≈ M … 3M` need tens of nodes. The canonicalisation adds
//! at most `Σ_i |reach(i)|` oracle calls per tied set (usually one set), each a bound at
//! `λ = μ` (`O(N·|S|)`) and rarely a flow; at `N ≥ 1000` it is the largest part of the time.
//! Exactness holds up to floating-point rounding of the costs (differences below ~1e-14
//! relative are not resolved), far below [`TIE_TOLERANCE`](super::TIE_TOLERANCE).

use super::flow::{FlowWork, Loads};
use super::{AssignError, Assignment, Problem, eval, tie_threshold, with_slack};
use crate::scenario::ForceOver;

/// Subgradient iterations at the root node (module docs, "Lagrangian bound"): at most this,
/// and `M²` on small problems.
pub(crate) const ROOT_ITERATIONS: usize = 300;
/// The ascent stops once the bound is within this relative gap of the incumbent (it cannot
/// rise above the node's optimum; stopping early is always safe).
const GAP_CLOSED: f64 = 1e-10;
/// With few targets branching is cheap and a long root ascent does not pay: the root runs at
/// most `SMALL_ROOT_PER_TARGET · M²` iterations (capped by [`ROOT_ITERATIONS`]).
const SMALL_ROOT_PER_TARGET: usize = 1;
/// Subgradient iterations at every other node (warm-started from the parent's multipliers).
pub(crate) const NODE_ITERATIONS: usize = 25;
/// Iterations without improvement after which the subgradient step factor is halved.
const PATIENCE: usize = 5;
/// Initial subgradient step factor at the root and at other nodes (Polyak's `θ`).
const THETA_ROOT: f64 = 2.0;
const THETA_NODE: f64 = 0.5;
/// The subgradient ascent stops once the step factor falls below this.
const THETA_MIN: f64 = 1e-3;
/// The root evaluates the flow of the relaxed solution's target set every this many
/// iterations (the Lagrangian heuristic of the module docs).
const HEURISTIC_EVERY: usize = 4;

/// Target status in the branch and bound.
const FREE: u8 = 0;
const IN: u8 = 1;
const OUT: u8 = 2;

/// The proven optimum of Eq. 4, lexicographically smallest among ties (see the module docs).
pub fn solve_exact(p: &Problem) -> Result<Assignment, AssignError> {
    let targets = solve_targets(p);
    Ok(Assignment::from_targets(p, targets))
}

/// Search effort of one [`solve_exact`] run: what the module docs' cost section counts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SearchStats {
    /// Branch-and-bound nodes whose Lagrangian bound was computed.
    pub nodes: u64,
    /// Leaves (fully decided target sets) whose flow was solved.
    pub leaves: u64,
    /// Flows solved by the incumbent heuristics (root Lagrangian sets and local search).
    pub heuristic_flows: u64,
    /// Targets decided by Lagrangian probing rather than by branching.
    pub fixed: u64,
    /// Distinct target sets within the tie threshold handed to the canonicalisation.
    pub tied_sets: u64,
}

/// [`solve_exact`] together with its search effort.
pub fn solve_exact_with_stats(p: &Problem) -> Result<(Assignment, SearchStats), AssignError> {
    let mut stats = SearchStats::default();
    let targets = solve_targets_stats(p, &mut stats);
    Ok((Assignment::from_targets(p, targets), stats))
}

/// The optimal target vector (length `N`, `None` for unassignable UAVs).
pub(crate) fn solve_targets(p: &Problem) -> Vec<Option<usize>> {
    solve_targets_stats(p, &mut SearchStats::default())
}

fn solve_targets_stats(p: &Problem, stats: &mut SearchStats) -> Vec<Option<usize>> {
    let active = p.assignable_uavs().to_vec();
    let mut full = vec![None; p.n_uavs()];
    if active.is_empty() {
        return full;
    }
    let cost = p.cost_matrix().to_vec();
    let mut search = Search::new(p, &active);
    let fstar = search.run(&cost);
    *stats = search.stats;
    let Some(fstar) = fstar else {
        // Unreachable in practice: "each UAV to its cheapest target" is always feasible.
        unreachable_fallback(p, &active, &mut full);
        return full;
    };
    let thr = tie_threshold(fstar);
    // Every set S holding a tied assignment has flow value ≤ thr and was collected (possibly
    // more than once: by a heuristic and as a leaf).
    let mut candidates: Vec<(Vec<usize>, Vec<usize>)> = std::mem::take(&mut search.collected)
        .into_iter()
        .filter(|(_, _, f)| *f <= thr)
        .map(|(set, w, _)| (set, w))
        .collect();
    candidates.sort();
    candidates.dedup_by(|a, b| a.0 == b.0);
    stats.tied_sets = candidates.len() as u64;
    let mut best: Option<Vec<usize>> = None;
    for (set, mut witness) in candidates {
        let mut c = cost.clone();
        canonicalise(p, &active, &mut c, &mut witness, |c| search.set_within(c, &set, thr));
        if best.as_ref().is_none_or(|b| witness < *b) {
            best = Some(witness);
        }
    }
    if let Some(w) = best {
        for (q, &i) in active.iter().enumerate() {
            full[i] = Some(w[q]);
        }
    }
    full
}

/// The UAV-by-UAV lexicographic canonicalisation of the module docs. `witness` (targets of the
/// active UAVs) must satisfy the oracle's condition on `cost`; `oracle(cost)` returns a
/// witness satisfying the same condition on the restricted `cost`, or None when there is none.
/// On return `witness` is the lexicographically smallest such assignment and `cost` has every
/// active row restricted to it.
pub(crate) fn canonicalise(
    p: &Problem,
    active: &[usize],
    cost: &mut [f64],
    witness: &mut Vec<usize>,
    mut oracle: impl FnMut(&[f64]) -> Option<Vec<usize>>,
) {
    let nt = p.n_targets();
    let mut saved = vec![0.0; nt];
    let mut smaller: Vec<usize> = Vec::with_capacity(nt);
    for (q, &i) in active.iter().enumerate() {
        let row = i * nt..(i + 1) * nt;
        saved.copy_from_slice(&cost[row.clone()]);
        smaller.clear();
        smaller.extend(p.reach(i).iter().copied().take_while(|&j| j < witness[q]).filter(|&j| saved[j] < f64::INFINITY));
        if !smaller.is_empty() {
            // One search over all the smaller targets at once: usually none of them qualifies,
            // and that one search proves it. Otherwise the witness found names some `j0`; the
            // smallest qualifying target is `j0` or one of the smaller targets below it.
            let row_cost = &mut cost[row.clone()];
            row_cost.fill(f64::INFINITY);
            for &j in &smaller {
                row_cost[j] = saved[j];
            }
            if let Some(w) = oracle(cost) {
                let j0 = w[q];
                *witness = w;
                for &j in smaller.iter().take_while(|&&j| j < j0) {
                    restrict(&mut cost[row.clone()], &saved, j);
                    if let Some(w) = oracle(cost) {
                        *witness = w;
                        break;
                    }
                }
            }
        }
        restrict(&mut cost[row.clone()], &saved, witness[q]);
    }
}

/// Each assignable UAV to its cheapest target (ties: lowest index). Never used on valid input;
/// kept so that the solver returns an assignment rather than panicking.
fn unreachable_fallback(p: &Problem, active: &[usize], full: &mut [Option<usize>]) {
    let nt = p.n_targets();
    let c = p.cost_matrix();
    for &i in active {
        full[i] = cheapest(&c[i * nt..(i + 1) * nt]);
    }
}

/// The cheapest finite entry of a cost row (ties: lowest index).
fn cheapest(row: &[f64]) -> Option<usize> {
    let mut best: Option<usize> = None;
    for (j, &c) in row.iter().enumerate() {
        if c < f64::INFINITY && best.is_none_or(|b| c < row[b]) {
            best = Some(j);
        }
    }
    best
}

/// Row `i` of the working cost matrix allows only target `j` (others `+∞`).
fn restrict(row: &mut [f64], saved: &[f64], j: usize) {
    row.fill(f64::INFINITY);
    row[j] = saved[j];
}

/// The constants of the Lagrangian relaxation (module docs).
struct Model {
    nt: usize,
    /// `φ(m)`, index `m = 0..=na + 1`.
    phi: Vec<f64>,
    /// `drop[m] = φ(m − 1) − φ(m) > 0` for `m ≥ 2` (0 below), the saving of the `m`-th UAV.
    drop: Vec<f64>,
    /// `g(n)`, index `n = 0..=na + 1`.
    spread: Vec<f64>,
    /// `M·g(0)` (ForceOver::All) or 0.
    constant: f64,
    /// `g(m + 1) − g(m)` indexed by the load `m` (0 unused): the flow's convex marginals.
    marginal: Vec<f64>,
    /// The box the multipliers are kept in, per active UAV (any `λ` gives a valid bound).
    lam_lo: Vec<f64>,
    lam_hi: Vec<f64>,
}

/// The relaxed problem at one multiplier vector: per-target values `h_j(λ)` and choices.
#[derive(Default)]
struct Relax {
    /// `h_j(λ)` per target (`+∞` when no allowed UAV can take `j`, or `j` is out).
    h: Vec<f64>,
    /// The UAVs (local indices) target `j` takes in its best choice: `sel[j·na ..][..sel_len[j]]`.
    sel: Vec<u32>,
    sel_len: Vec<usize>,
    /// Non-negative reduced costs that may still be taken, `(d, q)`.
    cand: Vec<(f64, u32)>,
    /// Free targets with finite `h`, ascending by `(h, index)`, and their prefix sums.
    free: Vec<usize>,
    prefix: Vec<f64>,
    /// `Σ λ + Σ_{IN} h_j + constant`, `|IN|`, and the number of free targets chosen.
    base: f64,
    n_in: usize,
    t_best: usize,
    /// Targets in the relaxed solution's set.
    pick: Vec<bool>,
}

impl Relax {
    /// `L(λ)` for the node given by `status` (module docs), `+∞` when the node is infeasible.
    /// `ct` is the working cost matrix transposed to target-major order over the active UAVs
    /// (`ct[j·na + q]`).
    fn eval(&mut self, md: &Model, ct: &[f64], na: usize, status: &[u8], lam: &[f64]) -> f64 {
        let nt = md.nt;
        self.h.clear();
        self.h.resize(nt, f64::INFINITY);
        self.sel.resize(nt * na, 0);
        self.sel_len.clear();
        self.sel_len.resize(nt, 0);
        self.pick.clear();
        self.pick.resize(nt, false);
        self.free.clear();
        let mut base = 0.0;
        for &l in lam {
            base += l;
        }
        let mut n_in = 0;
        for j in 0..nt {
            if status[j] == OUT {
                continue;
            }
            let h = self.target_value(md, &ct[j * na..(j + 1) * na], lam, j);
            self.h[j] = h;
            if status[j] == IN {
                if h == f64::INFINITY {
                    return f64::INFINITY;
                }
                base += h;
                n_in += 1;
                self.pick[j] = true;
            } else if h < f64::INFINITY {
                self.free.push(j);
            }
        }
        base += md.constant;
        self.base = base;
        self.n_in = n_in;
        if n_in > na {
            return f64::INFINITY;
        }
        let h = &self.h;
        self.free.sort_unstable_by(|&a, &b| h[a].total_cmp(&h[b]).then(a.cmp(&b)));
        self.prefix.clear();
        self.prefix.push(0.0);
        let mut acc = 0.0;
        for &j in &self.free {
            acc += self.h[j];
            self.prefix.push(acc);
        }
        let (best, t) = best_completion(&self.prefix, md, n_in, na, |t| self.prefix[t]);
        self.t_best = t;
        for &j in &self.free[..t.min(self.free.len())] {
            self.pick[j] = true;
        }
        base + best
    }

    /// `h_j(λ) = min_{m ≥ 1} (φ(m) + R_j(m))`, recording the chosen UAVs.
    fn target_value(&mut self, md: &Model, col: &[f64], lam: &[f64], j: usize) -> f64 {
        let na = col.len();
        let sel = &mut self.sel[j * na..(j + 1) * na];
        let mut count = 0;
        let mut neg = 0.0;
        self.cand.clear();
        let mut min_pos = (f64::INFINITY, u32::MAX);
        let wide = if na >= 2 { md.drop[2] } else { 0.0 };
        for (q, (&c, &l)) in col.iter().zip(lam).enumerate() {
            if c == f64::INFINITY {
                continue;
            }
            let d = c - l;
            if d < 0.0 {
                sel[count] = q as u32;
                count += 1;
                neg += d;
            } else {
                if d < wide {
                    self.cand.push((d, q as u32));
                }
                if d < min_pos.0 {
                    min_pos = (d, q as u32);
                }
            }
        }
        let mut sum = neg;
        if count == 0 {
            // The first UAV is forced (m ≥ 1): the smallest reduced cost.
            if min_pos.1 == u32::MAX {
                self.sel_len[j] = 0;
                return f64::INFINITY;
            }
            sel[0] = min_pos.1;
            count = 1;
            sum = min_pos.0;
            // Drop it from the candidates if it is there.
            if let Some(k) = self.cand.iter().position(|&(_, q)| q == min_pos.1) {
                self.cand.swap_remove(k);
            }
        }
        // Then the next smallest while its increment d − drop[m + 1] is negative; the
        // increments increase with m (convexity), so stop at the first that is not. The
        // candidates are filtered by the shrinking limit as m grows (no full sort).
        while count < na {
            let limit = md.drop[count + 1];
            self.cand.retain(|&(d, _)| d < limit);
            let Some(k) = (0..self.cand.len()).min_by(|&a, &b| {
                let (x, y) = (self.cand[a], self.cand[b]);
                x.0.total_cmp(&y.0).then(x.1.cmp(&y.1))
            }) else {
                break;
            };
            let (d, q) = self.cand.swap_remove(k);
            sel[count] = q;
            count += 1;
            sum += d;
        }
        self.sel_len[j] = count;
        md.phi[count] + sum
    }

    /// The subgradient `s_q = 1 − #{picked targets that take q}`; returns `Σ s_q²`.
    fn subgradient(&self, na: usize, s: &mut [f64]) -> f64 {
        s.fill(1.0);
        for (j, &on) in self.pick.iter().enumerate() {
            if on {
                for &q in &self.sel[j * na..j * na + self.sel_len[j]] {
                    s[q as usize] -= 1.0;
                }
            }
        }
        s.iter().map(|x| x * x).sum()
    }
}

/// `min_t (prefix(t) + g(n_in + t))` over the admissible `t` (`1 ≤ n_in + t ≤ na`, `t` at most
/// the number of free targets), and the minimising `t` (smallest among ties); `+∞` if none.
fn best_completion(
    prefix: &[f64],
    md: &Model,
    n_in: usize,
    na: usize,
    value: impl Fn(usize) -> f64,
) -> (f64, usize) {
    let mut best = (f64::INFINITY, 0);
    let t_max = (prefix.len() - 1).min(na.saturating_sub(n_in));
    for t in 0..=t_max {
        if n_in + t == 0 {
            continue;
        }
        let v = value(t) + md.spread[n_in + t];
        if v < best.0 {
            best = (v, t);
        }
    }
    best
}

/// Branch-and-bound state, reusable across runs on the same problem.
pub(crate) struct Search<'p> {
    p: &'p Problem,
    active: Vec<usize>,
    n_act: usize,
    md: Model,
    /// Absolute allowance (dimensionless) for rounding in a Lagrangian bound and in `eval`,
    /// added to every cutoff (module docs, "Rounding").
    round_slack: f64,
    status: Vec<u8>,
    /// The working cost matrix, target-major over the active UAVs (see [`Relax::eval`]).
    ct: Vec<f64>,
    /// Multipliers per depth, `(M + 2) × na`.
    lam: Vec<f64>,
    cur: Vec<f64>,
    sub: Vec<f64>,
    relax: Relax,
    /// Targets fixed by probing, undone on return (a stack shared by all depths).
    fixed: Vec<usize>,
    probe_in: Vec<f64>,
    probe_out: Vec<f64>,
    set_buf: Vec<usize>,
    seen: std::collections::HashSet<Vec<bool>>,
    flow: FlowWork,
    out: Vec<usize>,
    targets_buf: Vec<Option<usize>>,
    counts: Vec<usize>,
    // Run state: the incumbent, and every evaluated set (set, flow solution, f) that was
    // within the tie threshold of the incumbent when found.
    bound: f64,
    collected: Vec<(Vec<usize>, Vec<usize>, f64)>,
    stats: SearchStats,
    /// Stop after the root's heuristics (tests of the incumbent).
    #[cfg(test)]
    root_only: bool,
}

impl<'p> Search<'p> {
    pub(crate) fn new(p: &'p Problem, active: &[usize]) -> Self {
        let nt = p.n_targets();
        let na = active.len();
        let g0 = if p.force_over() == ForceOver::All { p.gt(0) } else { 0.0 };
        let phi: Vec<f64> = (0..=na + 1).map(|m| p.gt(m) - g0).collect();
        let drop = (0..=na + 1).map(|m| if m >= 2 { phi[m - 1] - phi[m] } else { 0.0 }).collect();
        let spread = (0..=na + 1).map(|n| p.gt(n)).collect();
        let marginal = (0..=na).map(|m| if m == 0 { 0.0 } else { p.gt(m + 1) - p.gt(m) }).collect();
        let c = p.cost_matrix();
        let reach = 2.0 + p.gt(0);
        let mut lam_lo = Vec::with_capacity(na);
        let mut lam_hi = Vec::with_capacity(na);
        let mut mass = 0.0;
        for &i in active {
            let row = &c[i * nt..(i + 1) * nt];
            let finite = row.iter().copied().filter(|x| x.is_finite());
            let lo = finite.clone().fold(f64::INFINITY, f64::min);
            let hi = finite.fold(0.0, f64::max);
            lam_lo.push(lo - reach);
            lam_hi.push(hi + reach);
            mass += (nt as f64 + 1.0) * ((lo - reach).abs().max(hi + reach)) + nt as f64 * hi;
        }
        mass += nt as f64 * (2.0 + phi.iter().fold(0.0f64, |a, x| a.max(x.abs()))) + 2.0;
        let terms = (na * (nt + 1) + 2 * nt + 4) as f64;
        let round_slack = 2.0 * terms * f64::EPSILON * mass;
        Search {
            p,
            active: active.to_vec(),
            n_act: na,
            md: Model { nt, phi, drop, spread, constant: nt as f64 * g0, marginal, lam_lo, lam_hi },
            round_slack,
            status: vec![FREE; nt],
            ct: vec![f64::INFINITY; nt * na],
            lam: vec![0.0; (nt + 2) * na],
            cur: vec![0.0; na],
            sub: vec![0.0; na],
            relax: Relax::default(),
            fixed: Vec::with_capacity(nt),
            probe_in: vec![f64::INFINITY; nt],
            probe_out: vec![f64::INFINITY; nt],
            set_buf: Vec::with_capacity(nt),
            seen: Default::default(),
            flow: FlowWork::default(),
            out: vec![0; na],
            targets_buf: vec![None; p.n_uavs()],
            counts: vec![0; nt],
            bound: f64::INFINITY,
            collected: Vec::new(),
            stats: SearchStats::default(),
            #[cfg(test)]
            root_only: false,
        }
    }

    /// Nodes are pruned when their bound exceeds this (the incumbent's tie threshold plus the
    /// rounding allowances).
    fn cutoff(&self) -> f64 {
        with_slack(tie_threshold(self.bound)) + self.round_slack
    }

    /// Runs the branch and bound on the full cost matrix `cost`. Returns the optimum `f*`, or
    /// None when no assignment exists.
    pub(crate) fn run(&mut self, cost: &[f64]) -> Option<f64> {
        let nt = self.p.n_targets();
        let na = self.n_act;
        self.status.fill(FREE);
        self.fixed.clear();
        self.collected.clear();
        self.seen.clear();
        self.bound = f64::INFINITY;
        self.transpose(cost);
        // Incumbent 1: every UAV on its cheapest target.
        let mut greedy = vec![0; na];
        for (q, &i) in self.active.iter().enumerate() {
            match cheapest(&cost[i * nt..(i + 1) * nt]) {
                Some(j) => greedy[q] = j,
                None => return None,
            }
        }
        self.record_assignment(&greedy);
        // λ = μ (cheapest cost per UAV) at the root.
        for (q, &i) in self.active.iter().enumerate() {
            self.lam[q] = cost[i * nt..(i + 1) * nt].iter().copied().fold(f64::INFINITY, f64::min);
        }
        self.dfs(cost, 0);
        (self.bound < f64::INFINITY).then_some(self.bound)
    }

    /// Fills `ct` from the row-major working matrix `cost`.
    fn transpose(&mut self, cost: &[f64]) {
        let nt = self.p.n_targets();
        let na = self.n_act;
        for (q, &i) in self.active.iter().enumerate() {
            for (j, &c) in cost[i * nt..(i + 1) * nt].iter().enumerate() {
                self.ct[j * na + q] = c;
            }
        }
    }

    /// Evaluates an assignment (per active UAV), updates the incumbent and records it when
    /// tied; returns its `f`.
    fn record_assignment(&mut self, w: &[usize]) -> f64 {
        self.targets_buf.fill(None);
        for (q, &i) in self.active.iter().enumerate() {
            self.targets_buf[i] = Some(w[q]);
        }
        let f = eval(self.p, &self.targets_buf, &mut self.counts).total;
        if f <= tie_threshold(self.bound) {
            let set = (0..self.p.n_targets()).filter(|&j| self.counts[j] > 0).collect();
            self.collected.push((set, w.to_vec(), f));
        }
        if f < self.bound {
            self.bound = f;
        }
        f
    }

    /// Solves the flow of the set `set_buf` (ascending), records the result and returns its `f`.
    fn evaluate_set(&mut self, cost: &[f64]) -> Option<f64> {
        let nt = self.p.n_targets();
        if self.set_buf.is_empty() || self.set_buf.len() > self.n_act {
            return None;
        }
        let loads = Loads::Convex { marginal: &self.md.marginal };
        if !self.flow.solve(cost, nt, &self.active, &self.set_buf, loads, &mut self.out) {
            return None;
        }
        let out = std::mem::take(&mut self.out);
        let f = self.record_assignment(&out);
        self.out = out;
        Some(f)
    }

    /// Optimises the multipliers of depth `depth` by subgradient ascent (Polyak steps towards
    /// the incumbent), starting from the stored ones; stores the best back and leaves
    /// `relax` evaluated at them. Returns the best bound; stops early once it exceeds the
    /// cutoff. At the root also runs the Lagrangian heuristic.
    fn optimise(&mut self, cost: &[f64], depth: usize, iterations: usize) -> f64 {
        let na = self.n_act;
        let slot = depth * na..(depth + 1) * na;
        self.cur.copy_from_slice(&self.lam[slot.clone()]);
        let mut value = self.relax.eval(&self.md, &self.ct, self.n_act, &self.status, &self.cur);
        let mut best = value;
        let mut theta = if depth == 0 { THETA_ROOT } else { THETA_NODE };
        let mut stale = 0;
        let mut improved_last = true;
        for k in 0..iterations {
            let closed = self.bound - best <= GAP_CLOSED * self.bound.abs().max(1.0);
            if best > self.cutoff() || value == f64::INFINITY || theta < THETA_MIN || closed {
                break;
            }
            if depth == 0 && k % HEURISTIC_EVERY == 0 {
                self.lagrangian_heuristic(cost);
            }
            let norm2 = self.relax.subgradient(na, &mut self.sub);
            if norm2 == 0.0 {
                break;
            }
            let gap = (self.bound - value).max(1e-9 * self.bound.abs().max(1.0));
            let step = theta * gap / norm2;
            for q in 0..na {
                let l = self.cur[q] + step * self.sub[q];
                self.cur[q] = l.clamp(self.md.lam_lo[q], self.md.lam_hi[q]);
            }
            value = self.relax.eval(&self.md, &self.ct, self.n_act, &self.status, &self.cur);
            if value > best {
                best = value;
                self.lam[slot.clone()].copy_from_slice(&self.cur);
                stale = 0;
                improved_last = true;
            } else {
                improved_last = false;
                stale += 1;
                if stale >= PATIENCE {
                    theta *= 0.5;
                    stale = 0;
                }
            }
        }
        if !improved_last {
            // Leave `relax` at the best multipliers (probing reads it).
            self.cur.copy_from_slice(&self.lam[slot]);
            best = self.relax.eval(&self.md, &self.ct, self.n_act, &self.status, &self.cur);
        }
        best
    }

    /// Solves the flow of the relaxed solution's target set if it has not been seen yet.
    fn lagrangian_heuristic(&mut self, cost: &[f64]) {
        if self.seen.contains(&self.relax.pick) {
            return;
        }
        self.seen.insert(self.relax.pick.clone());
        self.set_buf.clear();
        self.set_buf.extend((0..self.p.n_targets()).filter(|&j| self.relax.pick[j]));
        self.stats.heuristic_flows += 1;
        self.evaluate_set(cost);
    }

    /// Local search over target sets from the incumbent's set: add, drop or swap one target
    /// while that lowers the flow value (first improvement, targets in index order).
    fn local_search(&mut self, cost: &[f64]) {
        let nt = self.p.n_targets();
        let Some(start) = self.incumbent_set() else { return };
        let mut set = start;
        let mut value = self.bound;
        let mut improved = true;
        while improved {
            improved = false;
            let mut moves: Vec<Vec<bool>> = Vec::new();
            for j in 0..nt {
                let mut s = set.clone();
                s[j] = !s[j];
                moves.push(s);
            }
            for a in 0..nt {
                for b in 0..nt {
                    if set[a] && !set[b] {
                        let mut s = set.clone();
                        s[a] = false;
                        s[b] = true;
                        moves.push(s);
                    }
                }
            }
            for s in moves {
                if self.seen.contains(&s) {
                    continue;
                }
                self.seen.insert(s.clone());
                self.set_buf.clear();
                self.set_buf.extend((0..nt).filter(|&j| s[j]));
                self.stats.heuristic_flows += 1;
                if let Some(f) = self.evaluate_set(cost) {
                    if f < value {
                        value = f;
                        set = s;
                        improved = true;
                        break;
                    }
                }
            }
        }
    }

    /// The target set of the best recorded assignment.
    fn incumbent_set(&self) -> Option<Vec<bool>> {
        let (set, _, _) = self
            .collected
            .iter()
            .filter(|(_, _, f)| *f == self.bound)
            .min_by(|a, b| a.0.cmp(&b.0))?;
        let mut v = vec![false; self.p.n_targets()];
        for &j in set {
            v[j] = true;
        }
        Some(v)
    }

    /// Lagrangian probing (module docs): with the multipliers fixed, the bound of the node
    /// with a free target forced in and forced out. Fixes targets whose one side exceeds the
    /// cutoff; returns None when both sides of some target do (the node is pruned), else the
    /// number fixed.
    fn probe(&mut self, cutoff: f64) -> Option<usize> {
        let na = self.n_act;
        let nt = self.p.n_targets();
        let r = &self.relax;
        let len = r.free.len();
        let mut fixed = 0;
        for j in 0..nt {
            if self.status[j] == FREE && r.h[j] == f64::INFINITY {
                self.status[j] = OUT;
                self.fixed.push(j);
                fixed += 1;
            }
        }
        for (pos, &j) in r.free.iter().enumerate() {
            let hj = r.h[j];
            // Prefix sums of the free list without j.
            let without = |t: usize| if t < pos + 1 { r.prefix[t] } else { r.prefix[t + 1] - hj };
            let shorter = &r.prefix[..len];
            let (out_v, _) = best_completion(shorter, &self.md, r.n_in, na, without);
            let (in_v, _) = best_completion(shorter, &self.md, r.n_in + 1, na, without);
            self.probe_out[j] = r.base + out_v;
            self.probe_in[j] = r.base + hj + in_v;
        }
        for k in 0..len {
            let j = self.relax.free[k];
            let (lin, lout) = (self.probe_in[j], self.probe_out[j]);
            if lin > cutoff && lout > cutoff {
                return None;
            }
            if lin > cutoff {
                self.status[j] = OUT;
                self.fixed.push(j);
                fixed += 1;
            } else if lout > cutoff {
                self.status[j] = IN;
                self.fixed.push(j);
                fixed += 1;
            }
        }
        Some(fixed)
    }

    fn dfs(&mut self, cost: &[f64], depth: usize) {
        let mark = self.fixed.len();
        self.search_node(cost, depth);
        for &j in &self.fixed[mark..] {
            self.status[j] = FREE;
        }
        self.fixed.truncate(mark);
    }

    fn search_node(&mut self, cost: &[f64], depth: usize) {
        let na = self.n_act;
        let nt = self.p.n_targets();
        let mut iterations =
            if depth == 0 { ROOT_ITERATIONS.min(SMALL_ROOT_PER_TARGET * nt * nt) } else { NODE_ITERATIONS };
        loop {
            self.stats.nodes += 1;
            let lb = self.optimise(cost, depth, iterations);
            if depth == 0 && self.stats.nodes == 1 {
                self.local_search(cost);
                #[cfg(test)]
                if self.root_only {
                    return;
                }
            }
            let cutoff = self.cutoff();
            if lb > cutoff {
                return;
            }
            match self.probe(cutoff) {
                None => return,
                Some(0) => break,
                Some(k) => self.stats.fixed += k as u64,
            }
            iterations = NODE_ITERATIONS;
        }
        // Branch on the free target whose weaker side has the largest bound.
        let mut pick: Option<(f64, usize)> = None;
        for j in 0..nt {
            if self.status[j] == FREE {
                let v = self.probe_in[j].min(self.probe_out[j]);
                if pick.is_none_or(|(b, _)| v > b) {
                    pick = Some((v, j));
                }
            }
        }
        let Some((_, t)) = pick else {
            self.leaf(cost);
            return;
        };
        let first = if self.probe_in[t] <= self.probe_out[t] { IN } else { OUT };
        let second = if first == IN { OUT } else { IN };
        for side in [first, second] {
            let (a, b) = self.lam.split_at_mut((depth + 1) * na);
            b[..na].copy_from_slice(&a[depth * na..]);
            self.status[t] = side;
            self.dfs(cost, depth + 1);
        }
        self.status[t] = FREE;
    }

    fn leaf(&mut self, cost: &[f64]) {
        self.set_buf.clear();
        self.set_buf.extend((0..self.p.n_targets()).filter(|&j| self.status[j] == IN));
        // A set the heuristics already solved was recorded then, against a threshold at least
        // as loose as the current one.
        let key: Vec<bool> = self.status.iter().map(|&s| s == IN).collect();
        if self.seen.contains(&key) {
            return;
        }
        self.stats.leaves += 1;
        self.evaluate_set(cost);
    }

    /// Whether some assignment using exactly the targets of `set` (each at least once) has
    /// `f ≤ thr` on the working matrix `cost`; returns it (per active UAV) if so. The bound is
    /// the Lagrangian one at `λ = μ` (each UAV's cheapest allowed cost in the set).
    fn set_within(&mut self, cost: &[f64], set: &[usize], thr: f64) -> Option<Vec<usize>> {
        let nt = self.p.n_targets();
        if set.is_empty() || set.len() > self.n_act {
            return None;
        }
        self.status.fill(OUT);
        for &j in set {
            self.status[j] = IN;
        }
        for (q, &i) in self.active.iter().enumerate() {
            let m = set.iter().map(|&j| cost[i * nt + j]).fold(f64::INFINITY, f64::min);
            if m == f64::INFINITY {
                return None;
            }
            self.cur[q] = m;
        }
        self.transpose(cost);
        let lb = self.relax.eval(&self.md, &self.ct, self.n_act, &self.status, &self.cur);
        if lb > with_slack(thr) + self.round_slack {
            return None;
        }
        let loads = Loads::Convex { marginal: &self.md.marginal };
        if !self.flow.solve(cost, nt, &self.active, set, loads, &mut self.out) {
            return None;
        }
        self.targets_buf.fill(None);
        for (q, &i) in self.active.iter().enumerate() {
            self.targets_buf[i] = Some(self.out[q]);
        }
        let f = eval(self.p, &self.targets_buf, &mut self.counts).total;
        (f <= thr).then(|| self.out.clone())
    }
}

/// The Lagrangian bound `L(λ)` of the node `status` (per target: 0 free, 1 in, 2 out) at the
/// multipliers `lam` (one per assignable UAV, any values); for tests of its validity.
#[cfg(test)]
pub(crate) fn lagrangian_bound(p: &Problem, status: &[u8], lam: &[f64]) -> f64 {
    let active = p.assignable_uavs().to_vec();
    let mut s = Search::new(p, &active);
    s.transpose(p.cost_matrix());
    s.status.copy_from_slice(status);
    s.relax.eval(&s.md, &s.ct, s.n_act, &s.status, lam)
}

/// The incumbent the root heuristics reach before any branching (greedy, Lagrangian
/// heuristic, local search): `(targets, f)`; for tests.
#[cfg(test)]
pub(crate) fn root_incumbent(p: &Problem) -> Option<(Vec<Option<usize>>, f64)> {
    let active = p.assignable_uavs().to_vec();
    if active.is_empty() {
        return None;
    }
    let cost = p.cost_matrix().to_vec();
    let mut s = Search::new(p, &active);
    s.root_only = true;
    s.run(&cost)?;
    let (_, w, f) = s.collected.iter().filter(|(_, _, f)| *f == s.bound).min_by(|a, b| a.1.cmp(&b.1))?;
    let mut full = vec![None; p.n_uavs()];
    for (q, &i) in active.iter().enumerate() {
        full[i] = Some(w[q]);
    }
    Some((full, *f))
}
