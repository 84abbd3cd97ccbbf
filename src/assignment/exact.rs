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
//! # Branch and bound
//!
//! Targets are decided in a fixed order (most UAVs' cheapest target first), include before
//! exclude. A node has the included set `IN` and the undecided set `U`; its completions are
//! the `S` with `IN ⊆ S ⊆ IN ∪ U`. Its lower bound is the smaller of a bound for `S = IN` and
//! one for `S ⊋ IN`; each of those is the larger of two valid bounds. With `μ_i` the cheapest
//! allowed cost of UAV `i` (over `IN`, resp. `IN ∪ U`) and the regrets `r_ij = c_ij − μ_i ≥ 0`:
//!
//! - *balanced*: `Σ_i μ_i + Σ_{j∈IN} min_i r_ij + min_n F(n)`, where `F(n)` is the least force +
//!   spread cost of any `n` used targets. The loads form a composition of the `N` assignable
//!   UAVs into `n` positive parts and `φ` is convex, so the balanced composition is cheapest:
//!   `F(n) = r·φ(q+1) + (n−r)·φ(q) + g(n) (+ M·g(0))`, `q = ⌊N/n⌋`, `r = N mod n`. The regret
//!   term holds because the targets of `IN` each need a UAV, and distinct targets distinct UAVs.
//! - *per target*: write `f = Σ_i μ_i + Σ_{j∈S} (φ(m(j)) + Σ_{i on j} r_ij) + g(n) (+ M·g(0))`.
//!   Dropping the disjointness of the UAV sets, target `j` contributes at least
//!   `h_j = min_{m ≥ 1} (φ(m) + R_j(m))`, `R_j(m)` the sum of its `m` smallest regrets. So
//!   `f ≥ Σ_i μ_i + Σ_{j∈IN} h_j + min_t (sum of the t smallest h_j over U + g(|IN| + t))`.
//!
//! A node is pruned when its bound exceeds the tie threshold of the incumbent (plus
//! [`BOUND_SLACK`](super::BOUND_SLACK) for rounding, so pruning never removes an optimum or a
//! tied assignment); a leaf (all targets decided) solves the flow for `S = IN` and evaluates
//! `f` with the shared evaluation. Hence the incumbent at the end is the optimum `f*`, and every
//! set whose flow value is within the tie threshold of `f*` was reached and recorded.
//!
//! # Lexicographic canonicalisation
//!
//! With `T = tie_threshold(f*)` the answer is the lexicographically smallest assignment with
//! `f ≤ T`. An assignment using exactly the set `S` has `f ≥` the flow value of `S`, so every
//! such assignment uses one of the recorded sets with flow value `≤ T`. For each of them the
//! smallest is built UAV by UAV: for UAV `i` (prefix already fixed) try its reachable targets
//! `j` below the current witness's choice in ascending order, each by restricting UAV `i` to `j`
//! and solving the flow for `S` again (after a cheap bound check); the first `j` whose
//! restricted optimum has `f ≤ T` is the smallest feasible choice given the prefix and its flow
//! solution becomes the witness; if none does, the witness's own choice is it. Then UAV `i` is
//! fixed and the next UAV follows. By induction the result is the lexicographically smallest
//! assignment using `S` with `f ≤ T`; the smallest over the recorded sets is the answer, the
//! same rule brute force applies.
//!
//! # Cost
//!
//! A flow costs `O(N·(k² + N·k))` for `k = |S|`; a node's bound `O(M·N log N)`. The number of
//! leaves is at most `2^M − 1` (the problem is a facility-location problem with convex loads,
//! NP-hard in general), but the bounds prune almost everything when path costs dominate
//! (`N ≫ M`): excluding a target costs the regrets of the UAVs that prefer it. The hard regime
//! is `N ≈ M…2M` with `M ≥ 20`. The canonicalisation adds at most `Σ_i |reach(i)|` flows per
//! tied set (usually one set), almost all closed by the cheap bound. Exactness holds up to
//! floating-point rounding of the costs (differences below ~1e-14 relative are not resolved),
//! far below [`TIE_TOLERANCE`](super::TIE_TOLERANCE).

use super::flow::{FlowWork, Loads};
use super::{AssignError, Assignment, Problem, eval, tie_threshold, with_slack};
use crate::scenario::ForceOver;

/// The proven optimum of Eq. 4, lexicographically smallest among ties (see the module docs).
pub fn solve_exact(p: &Problem) -> Result<Assignment, AssignError> {
    let targets = solve_targets(p);
    Ok(Assignment::from_targets(p, targets))
}

/// The optimal target vector (length `N`, `None` for unassignable UAVs).
pub(crate) fn solve_targets(p: &Problem) -> Vec<Option<usize>> {
    let active = p.assignable_uavs().to_vec();
    let mut full = vec![None; p.n_uavs()];
    if active.is_empty() {
        return full;
    }
    let cost = p.cost_matrix().to_vec();
    let mut search = Search::new(p, &active);
    let Some(fstar) = search.run(&cost) else {
        // Unreachable in practice: "each UAV to its cheapest target" is always feasible.
        unreachable_fallback(p, &active, &mut full);
        return full;
    };
    let thr = tie_threshold(fstar);
    // Every set S holding a tied assignment has flow value ≤ thr and was collected.
    let candidates: Vec<(Vec<usize>, Vec<usize>)> = std::mem::take(&mut search.collected)
        .into_iter()
        .filter(|(_, _, f)| *f <= thr)
        .map(|(set, w, _)| (set, w))
        .collect();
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
    for (q, &i) in active.iter().enumerate() {
        let row = i * nt..(i + 1) * nt;
        saved.copy_from_slice(&cost[row.clone()]);
        for &j in p.reach(i) {
            if j >= witness[q] {
                break;
            }
            if saved[j] == f64::INFINITY {
                continue;
            }
            restrict(&mut cost[row.clone()], &saved, j);
            if let Some(w) = oracle(cost) {
                *witness = w;
                break;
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
        let mut best = None;
        for &j in p.reach(i) {
            if best.is_none_or(|b: usize| c[i * nt + j] < c[i * nt + b]) {
                best = Some(j);
            }
        }
        full[i] = best;
    }
}

/// Row `i` of the working cost matrix allows only target `j` (others `+∞`).
fn restrict(row: &mut [f64], saved: &[f64], j: usize) {
    row.fill(f64::INFINITY);
    row[j] = saved[j];
}

/// Which per-depth minima the regrets are taken against.
#[derive(Clone, Copy, Debug)]
enum Mins {
    In(usize),
    All(usize),
}

/// Branch-and-bound state, reusable across runs on the same problem.
pub(crate) struct Search<'p> {
    p: &'p Problem,
    active: Vec<usize>,
    n_act: usize,
    /// `F(n)` of the module docs, index `n` (0 unused).
    force_lb: Vec<f64>,
    marginal: Vec<f64>,
    order: Vec<usize>,
    /// 0 undecided, 1 in, 2 out (per target).
    status: Vec<u8>,
    in_set: Vec<usize>,
    /// Per depth: min over IN ∪ U and over IN of each active UAV's cost.
    min_all: Vec<f64>,
    min_in: Vec<f64>,
    /// `φ(m)` of the module docs, index `m` (0 unused).
    phi: Vec<f64>,
    /// The constant `M·g(0)` (ForceOver::All) or 0.
    constant: f64,
    regrets: Vec<f64>,
    h_buf: Vec<f64>,
    flow: FlowWork,
    out: Vec<usize>,
    targets_buf: Vec<Option<usize>>,
    counts: Vec<usize>,
    // Run state: the incumbent, and every leaf (set, flow solution, f) that was within the
    // tie threshold of the incumbent when found.
    bound: f64,
    collected: Vec<(Vec<usize>, Vec<usize>, f64)>,
}

impl<'p> Search<'p> {
    pub(crate) fn new(p: &'p Problem, active: &[usize]) -> Self {
        let nt = p.n_targets();
        let n_act = active.len();
        let g0 = if p.force_over() == ForceOver::All { p.gt(0) } else { 0.0 };
        let mut force_lb = vec![f64::INFINITY; nt.min(n_act) + 1];
        for (n, slot) in force_lb.iter_mut().enumerate().skip(1) {
            let (q, r) = (n_act / n, n_act % n);
            *slot = r as f64 * p.gt(q + 1)
                + (n - r) as f64 * p.gt(q)
                + (nt - n) as f64 * g0
                + p.gt(n);
        }
        let marginal: Vec<f64> =
            (0..=n_act).map(|m| if m == 0 { 0.0 } else { p.gt(m + 1) - p.gt(m) }).collect();
        // Order: targets that are the cheapest for more UAVs first, then by index.
        let c = p.cost_matrix();
        let mut fav = vec![0usize; nt];
        for &i in active {
            let mut best = None;
            for &j in p.reach(i) {
                if best.is_none_or(|b: usize| c[i * nt + j] < c[i * nt + b]) {
                    best = Some(j);
                }
            }
            if let Some(b) = best {
                fav[b] += 1;
            }
        }
        let mut order: Vec<usize> = (0..nt).collect();
        order.sort_by_key(|&j| (std::cmp::Reverse(fav[j]), j));
        let phi = (0..=n_act + 1).map(|m| p.gt(m) - g0).collect();
        Search {
            p,
            phi,
            constant: nt as f64 * g0,
            regrets: Vec::with_capacity(n_act),
            h_buf: Vec::with_capacity(nt),
            active: active.to_vec(),
            n_act,
            force_lb,
            marginal,
            order,
            status: vec![0; nt],
            in_set: Vec::with_capacity(nt),
            min_all: vec![f64::INFINITY; (nt + 1) * n_act],
            min_in: vec![f64::INFINITY; (nt + 1) * n_act],
            flow: FlowWork::default(),
            out: vec![0; n_act],
            targets_buf: vec![None; p.n_uavs()],
            counts: vec![0; nt],
            bound: f64::INFINITY,
            collected: Vec::new(),
        }
    }

    /// Runs the branch and bound on the working cost matrix `cost` (a restriction of the
    /// problem's). Returns `(f, targets per active UAV)` of the best leaf (Minimise) or of the
    /// first leaf with `f ≤` the threshold (Within), or None when there is none.
    pub(crate) fn run(&mut self, cost: &[f64]) -> Option<f64> {
        let nt = self.p.n_targets();
        self.status.fill(0);
        self.in_set.clear();
        self.collected.clear();
        self.bound = f64::INFINITY;
        for (q, &i) in self.active.iter().enumerate() {
            let row = &cost[i * nt..(i + 1) * nt];
            self.min_all[q] = row.iter().copied().fold(f64::INFINITY, f64::min);
            self.min_in[q] = f64::INFINITY;
        }
        self.dfs(cost, 0);
        (self.bound < f64::INFINITY).then_some(self.bound)
    }

    /// Whether some assignment using exactly the targets of `set` (each at least once) has
    /// `f ≤ thr` on the working matrix `cost`; returns it (per active UAV) if so.
    fn set_within(&mut self, cost: &[f64], set: &[usize], thr: f64) -> Option<Vec<usize>> {
        let nt = self.p.n_targets();
        let na = self.n_act;
        // Cheap bound first: each UAV's cheapest allowed target in the set, plus the
        // least regret per target, plus F(|S|).
        let mut path = 0.0;
        for (q, &i) in self.active.iter().enumerate() {
            let m = set.iter().map(|&j| cost[i * nt + j]).fold(f64::INFINITY, f64::min);
            self.min_in[q] = m;
            path += m;
        }
        if path == f64::INFINITY || set.len() > na {
            return None;
        }
        for &j in set {
            let mut r = f64::INFINITY;
            for (q, &i) in self.active.iter().enumerate() {
                r = r.min(cost[i * nt + j] - self.min_in[q]);
            }
            path += r;
        }
        let cutoff = with_slack(thr);
        if path + self.force_lb[set.len()] > cutoff {
            return None;
        }
        let mut s = self.min_in[..na].iter().sum::<f64>() + self.p.gt(set.len()) + self.constant;
        for &j in set {
            s += self.target_bound(cost, j, Mins::In(0));
        }
        if s > cutoff {
            return None;
        }
        let loads = Loads::Convex { marginal: &self.marginal };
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

    /// The node's lower bound; `cutoff`: once the bound is known to exceed it, the cheap part
    /// is returned without computing the per-target part.
    fn lower_bound(&mut self, cost: &[f64], depth: usize, cutoff: f64) -> f64 {
        let nt = self.p.n_targets();
        let na = self.n_act;
        let a = self.in_set.len();
        let u = nt - depth;
        let mut lb = f64::INFINITY;
        // S = IN.
        if a >= 1 && a <= na {
            let mins = depth * na..(depth + 1) * na;
            let old = self.path_bound(cost, &self.min_in[mins.clone()]) + self.force_lb[a];
            if old > cutoff {
                lb = lb.min(old);
            } else {
                let mut s = self.min_in[mins.clone()].iter().sum::<f64>() + self.p.gt(a) + self.constant;
                for k in 0..a {
                    let j = self.in_set[k];
                    s += self.target_bound(cost, j, Mins::In(depth));
                }
                lb = lb.min(old.max(s));
            }
        }
        // S ⊋ IN.
        let hi = (a + u).min(na).min(self.force_lb.len() - 1);
        if u > 0 && a < hi {
            let mins = depth * na..(depth + 1) * na;
            let force = self.force_lb[a + 1..=hi].iter().copied().fold(f64::INFINITY, f64::min);
            let old = self.path_bound(cost, &self.min_all[mins.clone()]) + force;
            if old > cutoff {
                lb = lb.min(old);
            } else {
                let mut s = self.min_all[mins].iter().sum::<f64>() + self.constant;
                for k in 0..a {
                    let j = self.in_set[k];
                    s += self.target_bound(cost, j, Mins::All(depth));
                }
                let mut hu = std::mem::take(&mut self.h_buf);
                hu.clear();
                for k in depth..nt {
                    let j = self.order[k];
                    hu.push(self.target_bound(cost, j, Mins::All(depth)));
                }
                hu.sort_unstable_by(f64::total_cmp);
                let mut best = f64::INFINITY;
                let mut acc = 0.0;
                for (t, &h) in hu.iter().enumerate().take(hi - a) {
                    acc += h;
                    best = best.min(acc + self.p.gt(a + t + 1));
                }
                self.h_buf = hu;
                lb = lb.min(old.max(s + best));
            }
        }
        lb
    }

    /// The per-target bound `h_j = min_{m ≥ 1} (φ(m) + R_j(m))`, `R_j(m)` the sum of the `m`
    /// smallest regrets `c_ij − mins[i]` over all UAVs (module docs), `+∞` when no UAV may
    /// take `j`.
    fn target_bound(&mut self, cost: &[f64], j: usize, mins: Mins) -> f64 {
        let nt = self.p.n_targets();
        let na = self.n_act;
        let mins = match mins {
            Mins::In(d) => &self.min_in[d * na..(d + 1) * na],
            Mins::All(d) => &self.min_all[d * na..(d + 1) * na],
        };
        self.regrets.clear();
        for (q, &i) in self.active.iter().enumerate() {
            let c = cost[i * nt + j];
            if c < f64::INFINITY {
                self.regrets.push(c - mins[q]);
            }
        }
        self.regrets.sort_unstable_by(f64::total_cmp);
        let floor = self.phi[na];
        let mut best = f64::INFINITY;
        let mut acc = 0.0;
        for (m, &r) in self.regrets.iter().enumerate() {
            acc += r;
            best = best.min(self.phi[m + 1] + acc);
            if acc + floor >= best {
                break;
            }
        }
        best
    }

    /// `Σ_i mins[i] + Σ_{j∈IN} min_i (c_ij − mins[i])`, `+∞` when some UAV or IN target has
    /// no allowed pair.
    fn path_bound(&self, cost: &[f64], mins: &[f64]) -> f64 {
        let nt = self.p.n_targets();
        let mut s = 0.0;
        for &m in mins {
            s += m;
        }
        if s == f64::INFINITY {
            return s;
        }
        for &j in &self.in_set {
            let mut r = f64::INFINITY;
            for (q, &i) in self.active.iter().enumerate() {
                let d = cost[i * nt + j] - mins[q];
                if d < r {
                    r = d;
                }
            }
            s += r;
        }
        s
    }

    fn dfs(&mut self, cost: &[f64], depth: usize) {
        let cutoff = with_slack(tie_threshold(self.bound));
        let lb = self.lower_bound(cost, depth, cutoff);
        if lb == f64::INFINITY || lb > cutoff {
            return;
        }
        let nt = self.p.n_targets();
        let na = self.n_act;
        if depth == nt {
            self.leaf(cost);
            return;
        }
        let t = self.order[depth];
        // Include t.
        {
            let (cur, next) = self.min_all.split_at_mut((depth + 1) * na);
            next[..na].copy_from_slice(&cur[depth * na..]);
            let (cur, next) = self.min_in.split_at_mut((depth + 1) * na);
            let cur = &cur[depth * na..];
            for (q, &i) in self.active.iter().enumerate() {
                next[q] = cur[q].min(cost[i * nt + t]);
            }
        }
        self.status[t] = 1;
        self.in_set.push(t);
        self.dfs(cost, depth + 1);
        self.in_set.pop();
        // Exclude t.
        self.status[t] = 2;
        {
            let (cur, next) = self.min_in.split_at_mut((depth + 1) * na);
            next[..na].copy_from_slice(&cur[depth * na..]);
            let (cur, next) = self.min_all.split_at_mut((depth + 1) * na);
            let cur = &cur[depth * na..];
            for (q, &i) in self.active.iter().enumerate() {
                let row = &cost[i * nt..(i + 1) * nt];
                next[q] = if row[t] == cur[q] {
                    let mut m = f64::INFINITY;
                    for (j, &c) in row.iter().enumerate() {
                        if self.status[j] != 2 && c < m {
                            m = c;
                        }
                    }
                    m
                } else {
                    cur[q]
                };
            }
        }
        self.dfs(cost, depth + 1);
        self.status[t] = 0;
    }

    fn leaf(&mut self, cost: &[f64]) {
        if self.in_set.is_empty() {
            return;
        }
        let nt = self.p.n_targets();
        let loads = Loads::Convex { marginal: &self.marginal };
        if !self.flow.solve(cost, nt, &self.active, &self.in_set, loads, &mut self.out) {
            return;
        }
        self.targets_buf.fill(None);
        for (q, &i) in self.active.iter().enumerate() {
            self.targets_buf[i] = Some(self.out[q]);
        }
        let f = eval(self.p, &self.targets_buf, &mut self.counts).total;
        if f <= tie_threshold(self.bound) {
            self.collected.push((self.in_set.clone(), self.out.clone(), f));
        }
        if f < self.bound {
            self.bound = f;
        }
    }
}

