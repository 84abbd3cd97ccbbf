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

/// The table order of the module docs: `n` ascending, then pattern descending (patterns are
/// sorted counts, descending).
pub fn table_order(a: &[usize], b: &[usize]) -> Ordering {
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

/// The full pattern table with the default [`PATTERN_LIMIT`] and no time budget.
pub fn pattern_table(p: &Problem) -> Result<Vec<PatternBest>, AssignError> {
    pattern_table_with_limit(p, PATTERN_LIMIT)
}

/// The full pattern table, refusing when there are more than `limit` candidate patterns; no
/// time budget (every row is computed).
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
    Ok(pattern_table_within(p, &TableOptions { budget: None, list_limit: 0 }).rows)
}

/// Default time budget of the pattern table (s): [`TableOptions::default`].
pub const PATTERN_BUDGET_S: f64 = 5.0;

/// Most not-computed patterns a budgeted table lists by name ([`TableOptions::list_limit`]);
/// the rest are only counted.
pub const PATTERN_LIST_LIMIT: usize = 20_000;

/// How much of the pattern table to compute.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TableOptions {
    /// Wall-clock budget for the whole table; `None` computes every row. Rows not finished
    /// when it runs out are reported as not computed (each computed row is still exact).
    pub budget: Option<std::time::Duration>,
    /// Most not-computed candidate patterns listed in [`PatternTable::not_computed`]; the rest
    /// are counted in [`PatternTable::missing`] only (the table of 100 UAVs over 100 targets has
    /// 190 million candidates).
    pub list_limit: usize,
}

impl Default for TableOptions {
    /// A budget of [`PATTERN_BUDGET_S`] seconds, [`PATTERN_LIST_LIMIT`] listed gaps.
    fn default() -> Self {
        TableOptions { budget: Some(std::time::Duration::from_secs_f64(PATTERN_BUDGET_S)), list_limit: PATTERN_LIST_LIMIT }
    }
}

impl TableOptions {
    /// The default options with a budget of `seconds` (infinite: no budget).
    ///
    /// # Panics
    /// If `seconds` is negative or NaN (validate user input first).
    pub fn with_budget_s(seconds: f64) -> Self {
        assert!(seconds >= 0.0, "pattern budget must be >= 0 s, got {seconds}");
        let budget = if seconds.is_finite() { Some(std::time::Duration::from_secs_f64(seconds)) } else { None };
        TableOptions { budget, ..TableOptions::default() }
    }
}

/// A pattern table computed within a budget ([`pattern_table_within`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PatternTable {
    /// The computed rows, in table order (unrealisable patterns left out).
    pub rows: Vec<PatternBest>,
    /// Candidate patterns not computed, in table order, at most [`TableOptions::list_limit`].
    pub not_computed: Vec<Vec<usize>>,
    /// Number of candidate patterns ([`pattern_count`]).
    pub candidates: u128,
    /// Candidate patterns not computed (listed or not).
    pub missing: u128,
    /// Why rows are missing, e.g. "time budget of 5 s exhausted"; None when complete.
    pub reason: Option<String>,
}

impl PatternTable {
    /// The missing part of the table, None when it is complete.
    pub fn missing_patterns(&self) -> Option<MissingPatterns> {
        (self.missing > 0).then(|| MissingPatterns {
            not_computed: self.not_computed.clone(),
            count: self.missing,
            reason: self.reason.clone().unwrap_or_default(),
        })
    }
}

/// The candidate patterns a budgeted table did not compute.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MissingPatterns {
    /// The first of them, in table order (at most [`TableOptions::list_limit`]).
    pub not_computed: Vec<Vec<usize>>,
    /// How many there are (listed or not).
    pub count: u128,
    /// Why, e.g. "time budget of 5 s exhausted".
    pub reason: String,
}

/// The pattern table within the time budget of `opts`: rows in table order until the budget
/// runs out (a row still running then is abandoned), the remaining candidates listed (up to
/// the list limit) and counted. Memory is bounded by the rows computed and the list limit,
/// whatever the number of candidates. Which rows get computed depends on the machine's speed;
/// every computed row is exact (the same as without a budget).
pub fn pattern_table_within(p: &Problem, opts: &TableOptions) -> PatternTable {
    let n_active = p.assignable_uavs().len();
    let max_parts = p.n_targets().min(n_active);
    let candidates = pattern_count(p);
    let mut table = PatternTable { candidates, ..PatternTable::default() };
    if n_active == 0 {
        table.rows.push(PatternSolver::new(p, None).empty());
        return table;
    }
    let deadline = opts.budget.map(|b| std::time::Instant::now() + b);
    let expired = || deadline.is_some_and(|d| std::time::Instant::now() >= d);
    // Rows are independent: patterns are generated in table order, in chunks, and each chunk
    // is solved in parallel with one solver per worker; collecting keeps the order, so the
    // table does not depend on the thread count (only, under a budget, on where it stops).
    let mut done: u128 = 0;
    let mut chunk: Vec<Vec<usize>> = Vec::with_capacity(PATTERN_CHUNK);
    let mut parts = Vec::with_capacity(max_parts);
    let mut out_of_time = false;
    let mut flush = |chunk: &mut Vec<Vec<usize>>, table: &mut PatternTable, out_of_time: &mut bool| {
        if !*out_of_time && expired() {
            *out_of_time = true;
        }
        if *out_of_time {
            let room = opts.list_limit.saturating_sub(table.not_computed.len());
            table.not_computed.extend(chunk.drain(..).take(room));
            chunk.clear();
            return;
        }
        let rows: Vec<RowOutcome> =
            chunk.par_iter().map_init(|| PatternSolver::new(p, deadline), |solver, pat| solver.best(pat)).collect();
        for (pat, row) in chunk.drain(..).zip(rows) {
            match row {
                RowOutcome::Row(r) => {
                    table.rows.push(r);
                    done += 1;
                }
                RowOutcome::Unrealisable => done += 1,
                RowOutcome::TimedOut => {
                    *out_of_time = true;
                    if table.not_computed.len() < opts.list_limit {
                        table.not_computed.push(pat);
                    }
                }
            }
        }
    };
    'sizes: for n in 1..=max_parts {
        let go_on = partitions(n_active, n, n_active, &mut parts, &mut |pat| {
            chunk.push(pat.to_vec());
            if chunk.len() == PATTERN_CHUNK {
                flush(&mut chunk, &mut table, &mut out_of_time);
            }
            // Once out of time, enumerate only while there is room in the list.
            !(out_of_time && table.not_computed.len() >= opts.list_limit)
        });
        if !go_on {
            break 'sizes;
        }
    }
    flush(&mut chunk, &mut table, &mut out_of_time);
    table.missing = candidates - done.min(candidates);
    if table.missing > 0 {
        let b = opts.budget.map_or(0.0, |b| b.as_secs_f64());
        table.reason = Some(format!("time budget of {b} s exhausted"));
    }
    table
}

/// Patterns per parallel batch of [`pattern_table_within`] (bounds the memory held by pending
/// patterns, and how long past the budget a batch may start).
const PATTERN_CHUNK: usize = 64;

/// Calls `visit` with every candidate pattern of the table, in table order (`n` ascending,
/// then descending lexicographic): the partitions of the assignable UAVs into at most
/// `min(M, N)` parts. There are [`pattern_count`] of them.
pub fn for_each_pattern(p: &Problem, mut visit: impl FnMut(&[usize])) {
    let n_active = p.assignable_uavs().len();
    let max_parts = p.n_targets().min(n_active);
    let mut parts = Vec::with_capacity(max_parts);
    for n in 1..=max_parts {
        partitions(n_active, n, n_active, &mut parts, &mut |pat| {
            visit(pat);
            true
        });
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
    let mut solver = PatternSolver::new(p, None);
    if n_active == 0 {
        return Ok(Some(solver.empty()));
    }
    Ok(match solver.best(pattern) {
        RowOutcome::Row(r) => Some(r),
        RowOutcome::Unrealisable | RowOutcome::TimedOut => None,
    })
}

/// Partitions of `total` into exactly `n` parts each ≤ `max`, descending lexicographic order,
/// while `visit` returns true; false once it returned false (the enumeration stopped).
fn partitions(
    total: usize,
    n: usize,
    max: usize,
    parts: &mut Vec<usize>,
    visit: &mut impl FnMut(&[usize]) -> bool,
) -> bool {
    if n == 0 {
        return total != 0 || visit(parts);
    }
    if total < n {
        return true;
    }
    let hi = max.min(total - (n - 1));
    let lo = total.div_ceil(n);
    for a in (lo..=hi).rev() {
        parts.push(a);
        let go_on = partitions(total - a, n - 1, a, parts, visit);
        parts.pop();
        if !go_on {
            return false;
        }
    }
    true
}

/// The result of one row.
enum RowOutcome {
    Row(PatternBest),
    Unrealisable,
    TimedOut,
}

#[derive(Clone, Copy)]
enum Goal {
    Minimise,
    Within(f64),
}

/// Search nodes between two looks at the clock (a node costs up to about `N M^2` for its flow
/// bound: 1 ms at 100 × 100).
const CLOCK_EVERY: u32 = 16;

/// Branch and bound over load vectors for one pattern at a time.
struct PatternSolver<'p> {
    p: &'p Problem,
    active: Vec<usize>,
    order: Vec<usize>,
    /// Part assigned to each target (0 = none / undecided), by target index.
    cap: Vec<usize>,
    decided: Vec<bool>,
    /// Distinct part values, descending, and how many of each are still to place.
    values: Vec<usize>,
    left: Vec<usize>,
    parts_left: usize,
    constant: f64,
    set: Vec<usize>,
    set_cap: Vec<usize>,
    mins: Vec<f64>,
    regrets: Vec<f64>,
    flow: FlowWork,
    /// The relaxation's network: targets, their least and most loads.
    rset: Vec<usize>,
    rdemand: Vec<usize>,
    rcap: Vec<usize>,
    out: Vec<usize>,
    loads: Vec<usize>,
    spare: Vec<usize>,
    targets_buf: Vec<Option<usize>>,
    counts: Vec<usize>,
    bound: f64,
    goal_min: bool,
    best: Option<(f64, Vec<usize>)>,
    stop: bool,
    deadline: Option<std::time::Instant>,
    ticks: u32,
    timed_out: bool,
}

impl<'p> PatternSolver<'p> {
    fn new(p: &'p Problem, deadline: Option<std::time::Instant>) -> Self {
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
            rset: Vec::with_capacity(nt),
            rdemand: Vec::with_capacity(nt),
            rcap: Vec::with_capacity(nt),
            out: vec![0; na],
            loads: vec![0; nt],
            spare: Vec::with_capacity(nt),
            targets_buf: vec![None; p.n_uavs()],
            counts: vec![0; nt],
            active,
            bound: f64::INFINITY,
            goal_min: true,
            best: None,
            stop: false,
            deadline,
            ticks: 0,
            timed_out: false,
        }
    }

    fn empty(&mut self) -> PatternBest {
        let targets = vec![None; self.p.n_uavs()];
        let objective = eval(self.p, &targets, &mut self.counts).total;
        PatternBest { pattern: Vec::new(), targets, objective }
    }

    /// The row for `pattern` (non-increasing, valid).
    fn best(&mut self, pattern: &[usize]) -> RowOutcome {
        self.timed_out = false;
        // Look at the clock at the first node of every row.
        self.ticks = CLOCK_EVERY;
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
        let Some((fbest, mut witness)) = self.run(&cost, Goal::Minimise) else {
            return if self.timed_out { RowOutcome::TimedOut } else { RowOutcome::Unrealisable };
        };
        let thr = tie_threshold(fbest);
        let active = self.active.clone();
        let p = self.p;
        canonicalise(p, &active, &mut cost, &mut witness, |c| {
            self.run(c, Goal::Within(thr)).map(|(_, w)| w)
        });
        if self.timed_out {
            return RowOutcome::TimedOut;
        }
        let mut targets = vec![None; p.n_uavs()];
        for (q, &i) in active.iter().enumerate() {
            targets[i] = Some(witness[q]);
        }
        let objective = eval(p, &targets, &mut self.counts).total;
        RowOutcome::Row(PatternBest { pattern: pattern.to_vec(), targets, objective })
    }

    fn run(&mut self, cost: &[f64], goal: Goal) -> Option<(f64, Vec<usize>)> {
        self.cap.fill(0);
        self.decided.fill(false);
        self.set.clear();
        self.set_cap.clear();
        self.best = None;
        self.stop = self.timed_out;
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
        if self.timed_out {
            return None;
        }
        self.best.take()
    }

    /// The cheap bound: `Σ_i min c_ij` over the targets still allowed, plus for each decided
    /// target with part `cap_j` the sum of its `cap_j` smallest regrets `c_ij − min_i`.
    fn regret_bound(&mut self, cost: &[f64]) -> f64 {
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

    /// The flow bound: the cheapest assignment in which every decided target takes exactly its
    /// part and every undecided one at most the largest part still to place (a relaxation of
    /// "the undecided targets take the remaining parts"), left in `self.out`. Its path cost
    /// plus the pattern's constant; `+∞` when even the relaxation is infeasible. Dominates
    /// [`regret_bound`](Self::regret_bound) (each UAV pays at least its minimum, and a decided
    /// target's UAVs are distinct).
    fn flow_bound(&mut self, cost: &[f64]) -> f64 {
        let nt = self.p.n_targets();
        let vmax = self.values.iter().zip(&self.left).find(|&(_, &l)| l > 0).map_or(0, |(&v, _)| v);
        self.rset.clear();
        self.rdemand.clear();
        self.rcap.clear();
        for j in 0..nt {
            let (lo, hi) = if self.decided[j] { (self.cap[j], self.cap[j]) } else { (0, vmax) };
            if hi > 0 {
                self.rset.push(j);
                self.rdemand.push(lo);
                self.rcap.push(hi);
            }
        }
        let loads = Loads::Bounded { demand: &self.rdemand, cap: &self.rcap };
        if !self.flow.solve(cost, nt, &self.active, &self.rset, loads, &mut self.out) {
            return f64::INFINITY;
        }
        let mut s = 0.0;
        for (q, &i) in self.active.iter().enumerate() {
            s += cost[i * nt + self.out[q]];
        }
        s + self.constant
    }

    /// Whether the relaxed assignment in `self.out` has the pattern: the loads of the undecided
    /// targets are the parts still to place.
    fn relaxation_fits(&mut self) -> bool {
        self.loads.fill(0);
        for &j in &self.out {
            self.loads[j] += 1;
        }
        self.spare.clear();
        for (j, &l) in self.loads.iter().enumerate() {
            if l > 0 && !self.decided[j] {
                self.spare.push(l);
            }
        }
        if self.spare.len() != self.parts_left {
            return false;
        }
        self.spare.sort_unstable_by(|a, b| b.cmp(a));
        let mut k = 0;
        for (&v, &l) in self.values.iter().zip(&self.left) {
            for _ in 0..l {
                if self.spare[k] != v {
                    return false;
                }
                k += 1;
            }
        }
        true
    }

    fn out_of_time(&mut self) -> bool {
        self.ticks += 1;
        if self.ticks > CLOCK_EVERY {
            self.ticks = 0;
            if self.deadline.is_some_and(|d| std::time::Instant::now() >= d) {
                self.timed_out = true;
                self.stop = true;
            }
        }
        self.timed_out
    }

    fn dfs(&mut self, cost: &[f64], depth: usize) {
        if self.stop || self.out_of_time() {
            return;
        }
        let lb = self.regret_bound(cost);
        if lb == f64::INFINITY || lb > with_slack(self.bound) {
            return;
        }
        let lb = self.flow_bound(cost);
        if lb == f64::INFINITY || lb > with_slack(self.bound) {
            return;
        }
        // Every part placed: the relaxation is the transportation problem itself. Otherwise,
        // when the relaxed optimum has the pattern it is the best of this whole subtree.
        if self.parts_left == 0 || self.relaxation_fits() {
            self.accept();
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
        if nt - depth > self.parts_left {
            self.dfs(cost, depth + 1);
        }
        self.decided[t] = false;
    }

    /// Takes the assignment in `self.out` (it has the pattern) as a candidate.
    fn accept(&mut self) {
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
