//! The pattern table (the paper's Fig. 9): for every realisable vehicle pattern, the best
//! assignment having it.
//!
//! A *pattern* is the multiset of non-zero loads `m(j)`, written sorted descending (`[4, 2]`,
//! `[2, 2, 1, 1]`): a partition of the `N` assignable UAVs into `n ≤ min(M, N)` parts. Within
//! one pattern the force and spread terms of Eq. 3 are constant, so the best assignment with
//! that pattern minimises path cost alone over all *load vectors* (which target takes which
//! part) and, per load vector, over the transportation problem "target `j` takes exactly
//! `cap_j` UAVs" (module `flow`, exact by successive shortest paths).
//!
//! # Method
//!
//! Branch and bound over load vectors: targets in a fixed order (most UAVs' cheapest target
//! first) get either no part or one of the remaining distinct part values. The bound at a node
//! is `Σ_i min c_ij` over the targets still allowed (decided with a part, or undecided) plus, for
//! each decided target with part `cap_j`, the sum of its `cap_j` smallest regrets
//! `c_ij − min_i` (its `cap_j` UAVs are distinct), plus the pattern's constant force and spread.
//! A leaf solves the transportation problem and evaluates `f` with the shared evaluation. Ties
//! are resolved as for the optimum (the UAV-by-UAV canonicalisation of [`exact`](super::exact),
//! restricted to the pattern), so each row is the lexicographically smallest assignment
//! with that pattern and `f ≤ tie_threshold(best of the pattern)`, exactly what
//! [`pattern_table_brute`](super::pattern_table_brute) returns.
//!
//! # Order
//!
//! Rows are sorted by the number of targets `n` ascending, then by pattern in descending
//! lexicographic order: `[6]`, `[5, 1]`, `[4, 2]`, `[3, 3]`, `[4, 1, 1]`, … (most concentrated
//! first). Unrealisable patterns (no assignment has them, because of unreachable pairs) are
//! left out.
//!
//! # Cost
//!
//! The number of candidate patterns is `p(N, ≤ min(M, N))`, the partitions of `N` into at most
//! `min(M, N)` parts ([`pattern_count`]): 18 for `N = 8, M = 5`, 3 590 for `N = 30, M = 10`,
//! 6 292 069 for `N = 100, M = 10`. Each costs a branch and bound over up to
//! `M!/(M−n)!/Π mult!` load vectors plus its canonicalisation. The full table is therefore
//! impractical at `N = 100, M = 10`; [`pattern_table`] refuses above [`PATTERN_LIMIT`]
//! candidate patterns with [`AssignError::TooManyPatterns`], [`pattern_table_with_limit`]
//! takes another limit, and [`pattern_best`] computes single rows (e.g. the optimum's pattern
//! and its neighbours) at any size. Every row produced is exact.

use super::exact::canonicalise;
use super::flow::{FlowWork, Loads};
use super::{
    AssignError, PatternBest, Problem, eval, pattern_force_spread, tie_threshold, with_slack,
};
use rayon::prelude::*;
use std::cmp::Ordering;

/// Default limit on candidate patterns for [`pattern_table`].
pub const PATTERN_LIMIT: u64 = 20_000;

/// The table order of the module docs: `n` ascending, then pattern descending.
pub(crate) fn table_order(a: &[usize], b: &[usize]) -> Ordering {
    a.len().cmp(&b.len()).then_with(|| b.cmp(a))
}

pub(crate) fn sort_table(table: &mut [PatternBest]) {
    table.sort_by(|a, b| table_order(&a.pattern, &b.pattern));
}

/// Number of candidate patterns: partitions of the assignable UAVs into at most
/// `min(M, N)` parts (1 when no UAV is assignable), saturating at `u128::MAX`.
pub fn pattern_count(p: &Problem) -> u128 {
    let n = p.assignable_uavs().len();
    let k = p.n_targets().min(n);
    // ways[s] = partitions of s into parts of size ≤ k (= into at most k parts, by conjugation).
    let mut ways = vec![0u128; n + 1];
    ways[0] = 1;
    for part in 1..=k {
        for s in part..=n {
            ways[s] = ways[s].saturating_add(ways[s - part]);
        }
    }
    ways[n]
}

/// The full pattern table with the default [`PATTERN_LIMIT`].
pub fn pattern_table(p: &Problem) -> Result<Vec<PatternBest>, AssignError> {
    pattern_table_with_limit(p, PATTERN_LIMIT)
}

/// The full pattern table, refusing when there are more than `limit` candidate patterns.
pub fn pattern_table_with_limit(p: &Problem, limit: u64) -> Result<Vec<PatternBest>, AssignError> {
    let n_active = p.assignable_uavs().len();
    let max_parts = p.n_targets().min(n_active);
    let count = pattern_count(p);
    if count > limit as u128 {
        return Err(AssignError::TooManyPatterns {
            n_active,
            n_targets: p.n_targets(),
            max_parts,
            count,
            limit,
        });
    }
    if n_active == 0 {
        return Ok(vec![PatternSolver::new(p).empty()]);
    }
    // Rows are independent: patterns are generated in table order, in chunks, and each chunk
    // is solved in parallel with one solver per worker; collecting keeps the order, so the
    // table does not depend on the thread count.
    let mut table = Vec::new();
    let mut chunk: Vec<Vec<usize>> = Vec::with_capacity(PATTERN_CHUNK);
    let mut parts = Vec::with_capacity(max_parts);
    let flush = |chunk: &mut Vec<Vec<usize>>, table: &mut Vec<PatternBest>| {
        let rows: Vec<Option<PatternBest>> = chunk
            .par_iter()
            .map_init(|| PatternSolver::new(p), |solver, pat| solver.best(pat))
            .collect();
        table.extend(rows.into_iter().flatten());
        chunk.clear();
    };
    for n in 1..=max_parts {
        partitions(n_active, n, n_active, &mut parts, &mut |pat| {
            chunk.push(pat.to_vec());
            if chunk.len() == PATTERN_CHUNK {
                flush(&mut chunk, &mut table);
            }
        });
    }
    flush(&mut chunk, &mut table);
    Ok(table)
}

/// Patterns per parallel batch of [`pattern_table_with_limit`] (bounds the memory held by
/// pending patterns).
const PATTERN_CHUNK: usize = 4096;

/// Calls `visit` with every candidate pattern of the table, in table order (`n` ascending,
/// then descending lexicographic): the partitions of the assignable UAVs into at most
/// `min(M, N)` parts. There are [`pattern_count`] of them.
pub fn for_each_pattern(p: &Problem, mut visit: impl FnMut(&[usize])) {
    let n_active = p.assignable_uavs().len();
    let max_parts = p.n_targets().min(n_active);
    let mut parts = Vec::with_capacity(max_parts);
    for n in 1..=max_parts {
        partitions(n_active, n, n_active, &mut parts, &mut visit);
    }
}

/// The best assignment having `pattern` (non-increasing positive counts summing to the number
/// of assignable UAVs, at most `M` parts), or None when no assignment has it.
pub fn pattern_best(p: &Problem, pattern: &[usize]) -> Result<Option<PatternBest>, AssignError> {
    let n_active = p.assignable_uavs().len();
    let valid = pattern.iter().sum::<usize>() == n_active
        && pattern.len() <= p.n_targets()
        && pattern.iter().all(|&c| c > 0)
        && pattern.windows(2).all(|w| w[0] >= w[1]);
    if !valid {
        return Err(AssignError::InvalidPattern {
            pattern: pattern.to_vec(),
            n_active,
            n_targets: p.n_targets(),
        });
    }
    let mut solver = PatternSolver::new(p);
    if n_active == 0 {
        return Ok(Some(solver.empty()));
    }
    Ok(solver.best(pattern))
}

/// Partitions of `total` into exactly `n` parts each ≤ `max`, descending lexicographic order.
fn partitions(
    total: usize,
    n: usize,
    max: usize,
    parts: &mut Vec<usize>,
    visit: &mut impl FnMut(&[usize]),
) {
    if n == 0 {
        if total == 0 {
            visit(parts);
        }
        return;
    }
    if total < n {
        return;
    }
    let hi = max.min(total - (n - 1));
    let lo = total.div_ceil(n);
    for a in (lo..=hi).rev() {
        parts.push(a);
        partitions(total - a, n - 1, a, parts, visit);
        parts.pop();
    }
}

#[derive(Clone, Copy)]
enum Goal {
    Minimise,
    Within(f64),
}

/// Branch and bound over load vectors for one pattern at a time.
struct PatternSolver<'p> {
    p: &'p Problem,
    active: Vec<usize>,
    order: Vec<usize>,
    /// Part assigned to each target (0 = none / undecided), by target index.
    cap: Vec<usize>,
    decided: Vec<bool>,
    values: Vec<usize>,
    left: Vec<usize>,
    parts_left: usize,
    constant: f64,
    set: Vec<usize>,
    set_cap: Vec<usize>,
    mins: Vec<f64>,
    regrets: Vec<f64>,
    flow: FlowWork,
    out: Vec<usize>,
    targets_buf: Vec<Option<usize>>,
    counts: Vec<usize>,
    bound: f64,
    goal_min: bool,
    best: Option<(f64, Vec<usize>)>,
    stop: bool,
}

impl<'p> PatternSolver<'p> {
    fn new(p: &'p Problem) -> Self {
        let nt = p.n_targets();
        let active = p.assignable_uavs().to_vec();
        let c = p.cost_matrix();
        let mut fav = vec![0usize; nt];
        for &i in &active {
            let mut best: Option<usize> = None;
            for &j in p.reach(i) {
                if best.is_none_or(|b| c[i * nt + j] < c[i * nt + b]) {
                    best = Some(j);
                }
            }
            if let Some(b) = best {
                fav[b] += 1;
            }
        }
        let mut order: Vec<usize> = (0..nt).collect();
        order.sort_by_key(|&j| (std::cmp::Reverse(fav[j]), j));
        let na = active.len();
        PatternSolver {
            p,
            order,
            cap: vec![0; nt],
            decided: vec![false; nt],
            values: Vec::new(),
            left: Vec::new(),
            parts_left: 0,
            constant: 0.0,
            set: Vec::with_capacity(nt),
            set_cap: Vec::with_capacity(nt),
            mins: vec![0.0; na],
            regrets: Vec::with_capacity(na),
            flow: FlowWork::default(),
            out: vec![0; na],
            targets_buf: vec![None; p.n_uavs()],
            counts: vec![0; nt],
            active,
            bound: f64::INFINITY,
            goal_min: true,
            best: None,
            stop: false,
        }
    }

    fn empty(&mut self) -> PatternBest {
        let targets = vec![None; self.p.n_uavs()];
        let objective = eval(self.p, &targets, &mut self.counts).total;
        PatternBest { pattern: Vec::new(), targets, objective }
    }

    /// The row for `pattern` (non-increasing, valid), None when unrealisable.
    fn best(&mut self, pattern: &[usize]) -> Option<PatternBest> {
        self.values.clear();
        self.left.clear();
        for &v in pattern {
            if self.values.last() == Some(&v) {
                if let Some(l) = self.left.last_mut() {
                    *l += 1;
                }
            } else {
                self.values.push(v);
                self.left.push(1);
            }
        }
        self.parts_left = pattern.len();
        self.constant = pattern_force_spread(self.p, pattern);
        let mut cost = self.p.cost_matrix().to_vec();
        let (fbest, mut witness) = self.run(&cost, Goal::Minimise)?;
        let thr = tie_threshold(fbest);
        let active = self.active.clone();
        let p = self.p;
        canonicalise(p, &active, &mut cost, &mut witness, |c| {
            self.run(c, Goal::Within(thr)).map(|(_, w)| w)
        });
        let mut targets = vec![None; p.n_uavs()];
        for (q, &i) in active.iter().enumerate() {
            targets[i] = Some(witness[q]);
        }
        let objective = eval(p, &targets, &mut self.counts).total;
        Some(PatternBest { pattern: pattern.to_vec(), targets, objective })
    }

    fn run(&mut self, cost: &[f64], goal: Goal) -> Option<(f64, Vec<usize>)> {
        self.cap.fill(0);
        self.decided.fill(false);
        self.set.clear();
        self.set_cap.clear();
        self.best = None;
        self.stop = false;
        match goal {
            Goal::Minimise => {
                self.goal_min = true;
                self.bound = f64::INFINITY;
            }
            Goal::Within(t) => {
                self.goal_min = false;
                self.bound = t;
            }
        }
        self.dfs(cost, 0);
        self.best.take()
    }

    fn lower_bound(&mut self, cost: &[f64]) -> f64 {
        let nt = self.p.n_targets();
        let mut s = 0.0;
        for (q, &i) in self.active.iter().enumerate() {
            let row = &cost[i * nt..(i + 1) * nt];
            let mut m = f64::INFINITY;
            for (j, &c) in row.iter().enumerate() {
                if (!self.decided[j] || self.cap[j] > 0) && c < m {
                    m = c;
                }
            }
            if m == f64::INFINITY {
                return m;
            }
            self.mins[q] = m;
            s += m;
        }
        for k in 0..self.set.len() {
            let (j, cap) = (self.set[k], self.set_cap[k]);
            self.regrets.clear();
            for (q, &i) in self.active.iter().enumerate() {
                self.regrets.push(cost[i * nt + j] - self.mins[q]);
            }
            if cap > self.regrets.len() {
                return f64::INFINITY;
            }
            self.regrets.select_nth_unstable_by(cap - 1, f64::total_cmp);
            for &r in &self.regrets[..cap] {
                s += r;
            }
            if s == f64::INFINITY {
                return s;
            }
        }
        s + self.constant
    }

    fn dfs(&mut self, cost: &[f64], depth: usize) {
        if self.stop {
            return;
        }
        let lb = self.lower_bound(cost);
        if lb == f64::INFINITY || lb > with_slack(self.bound) {
            return;
        }
        if self.parts_left == 0 {
            self.leaf(cost);
            return;
        }
        let nt = self.p.n_targets();
        if depth == nt {
            return;
        }
        let t = self.order[depth];
        self.decided[t] = true;
        // A part on t, largest value first.
        for v in 0..self.values.len() {
            if self.left[v] == 0 {
                continue;
            }
            self.left[v] -= 1;
            self.parts_left -= 1;
            self.cap[t] = self.values[v];
            self.set.push(t);
            self.set_cap.push(self.values[v]);
            self.dfs(cost, depth + 1);
            self.set.pop();
            self.set_cap.pop();
            self.cap[t] = 0;
            self.parts_left += 1;
            self.left[v] += 1;
            if self.stop {
                self.decided[t] = false;
                return;
            }
        }
        // No part on t, if enough targets remain.
        if nt - depth - 1 >= self.parts_left {
            self.dfs(cost, depth + 1);
        }
        self.decided[t] = false;
    }

    fn leaf(&mut self, cost: &[f64]) {
        let nt = self.p.n_targets();
        let loads = Loads::Exact { cap: &self.set_cap };
        if !self.flow.solve(cost, nt, &self.active, &self.set, loads, &mut self.out) {
            return;
        }
        self.targets_buf.fill(None);
        for (q, &i) in self.active.iter().enumerate() {
            self.targets_buf[i] = Some(self.out[q]);
        }
        let f = eval(self.p, &self.targets_buf, &mut self.counts).total;
        if self.goal_min {
            if f < self.bound {
                self.bound = f;
                self.best = Some((f, self.out.clone()));
            }
        } else if f <= self.bound {
            self.best = Some((f, self.out.clone()));
            self.stop = true;
        }
    }
}
