//! Resource–target assignment, Eq. 3–4 (SPEC §4, the paper's section IV and Fig. 9).
//!
//! # The objective
//!
//! `N` UAVs, `M` targets. For each pair `(i, j)` the planning stage gives either "unreachable"
//! or two normalised costs `mu_threat_ij`, `mu_length_ij` (dimensionless, in `[0, 1]`). With
//! the weights `alpha`, `beta` ≥ 0 the path cost of the pair is
//! `c_ij = alpha·mu_threat_ij + beta·mu_length_ij`. For an assignment `a = [j_1 … j_N]`, with
//! `m(j)` UAVs on target `j` and `n` distinct targets assigned, Eq. 3 is
//!
//! ```text
//! f(a) = Σ_i c_{i,a_i}                        path cost
//!      + Σ_{j : m(j) ≥ 1} g(m(j))             force cost   (ForceOver::Assigned, the default)
//!        (ForceOver::All: Σ over all j, g(0) for an unassigned target)
//!      + g(n)                                 spread cost
//! g(m) = 2 − 2 / (1 + exp(−2 (m − 1)))
//! ```
//!
//! Eq. 4 asks for the assignment minimising `f` in which every UAV gets exactly one reachable
//! target. A UAV that reaches no target is left unassigned, excluded from `f`, and reported in
//! [`Assignment::unassigned`].
//!
//! **Ties.** Objectives within [`TIE_TOLERANCE`]`·max(1, |f*|)` of the best `f*` count as tied
//! ([`tie_threshold`]); among the tied assignments the lexicographically smallest target vector
//! (target indices in scenario order, compared UAV by UAV) is returned. Every solver evaluates
//! `f` through the same function as [`objective`], in the same summation order, so "tied" means
//! the same thing to all of them.
//!
//! # Solvers
//!
//! - [`solve_brute`] ([`brute`]): plain enumeration of every assignment, the reference. It
//!   refuses instances with more than a given number of assignments.
//! - [`solve_exact`] ([`exact`]): branch and bound over the set of used targets with a
//!   Lagrangian bound (optimised multipliers, probing), one min-cost flow per surviving set,
//!   then a proven lexicographic canonicalisation. It returns the proven
//!   optimum; see that module for the optimality argument and its cost.
//! - [`pattern_table`] ([`patterns`]): for each vehicle pattern (the sorted multiset of `m(j)`,
//!   e.g. `[4, 2]` or `[2, 2, 1, 1]`) the best assignment having that pattern (Fig. 9), by branch
//!   and bound over load vectors with one transportation problem per surviving vector.
//!   [`pattern_table_brute`] is its reference.
//!
//! All solvers are deterministic: the same problem gives the same bits. The exact solver is
//! single-threaded; the pattern table solves its rows in parallel (rayon) and keeps their order,
//! so its result does not depend on the thread count.
//!
//! # Example
//!
//! ```
//! use uavcoop::assignment::{PairCost, Problem, solve_exact, solve_brute, BRUTE_FORCE_LIMIT};
//! use uavcoop::scenario::ForceOver;
//!
//! // Three UAVs, two targets; UAV 2 cannot reach target 0.
//! let c = |t, l| Some(PairCost { mu_threat: t, mu_length: l });
//! let costs = vec![c(0.1, 0.2), c(0.3, 0.1), c(0.2, 0.2), c(0.5, 0.5), None, c(0.4, 0.1)];
//! let p = Problem::new(3, 2, costs, 1.0, 1.0, ForceOver::Assigned).unwrap();
//! let best = solve_exact(&p).unwrap();
//! assert_eq!(best.targets, solve_brute(&p, BRUTE_FORCE_LIMIT).unwrap().targets);
//! assert_eq!(best.targets, vec![Some(0), Some(0), Some(1)]);
//! ```

pub mod brute;
pub mod exact;
mod flow;
pub mod patterns;
pub mod policy;

pub use brute::{BRUTE_FORCE_LIMIT, brute_force_size, pattern_table_brute, solve_brute};
pub use policy::{Policy, solve_policy};
pub use exact::{SearchStats, solve_exact, solve_exact_with_stats};
pub use patterns::{
    MissingPatterns, PATTERN_BUDGET_S, PATTERN_LIMIT, PATTERN_LIST_LIMIT, PatternTable, TableOptions,
    for_each_pattern, pattern_best, pattern_count, pattern_table, pattern_table_with_limit, pattern_table_within,
    table_order,
};

use crate::scenario::ForceOver;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;
use thiserror::Error;

/// Relative tie tolerance (dimensionless): objectives within `TIE_TOLERANCE · max(1, |f*|)` of
/// the best `f*` are tied (SPEC §4).
pub const TIE_TOLERANCE: f64 = 1e-12;

/// The largest objective still tied with the best value `best` (see [`TIE_TOLERANCE`]).
pub fn tie_threshold(best: f64) -> f64 {
    best + TIE_TOLERANCE * best.abs().max(1.0)
}

/// Eq. 3's sigmoid force weight of `m` UAVs on one target (dimensionless):
/// `g(m) = 2 − 2 / (1 + exp(−2 (m − 1)))`. `g(1) = 1`, `g(0) ≈ 1.7616`, decreasing in `m`,
/// convex for `m ≥ 1`, tending to 0. Also the spread term `g(n)` of `n` distinct targets.
pub fn g(m: usize) -> f64 {
    let x = m as f64 - 1.0;
    2.0 - 2.0 / (1.0 + (-2.0 * x).exp())
}

/// The normalised costs of one reachable UAV–target pair (dimensionless, in `[0, 1]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PairCost {
    /// Normalised threat cost `mu_threat_ij` of the planned path (SPEC §3).
    pub mu_threat: f64,
    /// Normalised length cost `mu_length_ij` of the planned path (SPEC §3).
    pub mu_length: f64,
}

/// Why an assignment problem or a query on it was rejected.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum AssignError {
    /// The cost table does not have `n_uavs · n_targets` entries.
    #[error("cost table has {got} entries, expected {n_uavs} UAVs × {n_targets} targets = {expected}")]
    CostShape { n_uavs: usize, n_targets: usize, expected: usize, got: usize },
    /// A pair cost is NaN, infinite or negative.
    #[error("{which} of UAV {uav} → target {target} is {value}; it must be finite and ≥ 0")]
    InvalidCost { uav: usize, target: usize, which: &'static str, value: f64 },
    /// A weight is NaN, infinite or negative.
    #[error("weight {name} = {value}; it must be finite and ≥ 0")]
    InvalidWeight { name: &'static str, value: f64 },
    /// An assignment vector of the wrong length.
    #[error("assignment has {got} entries for {expected} UAVs")]
    AssignmentLength { expected: usize, got: usize },
    /// An assignment names a target that does not exist.
    #[error("UAV {uav} is assigned target {target}, but there are only {n_targets} targets")]
    TargetOutOfRange { uav: usize, target: usize, n_targets: usize },
    /// An assignment names an unreachable pair.
    #[error("UAV {uav} is assigned target {target}, which it cannot reach")]
    Unreachable { uav: usize, target: usize },
    /// Brute force refused: too many assignments to enumerate.
    #[error(
        "brute force over {n_uavs} UAVs × {n_targets} targets would enumerate {size} assignments \
         (the product of each UAV's reachable-target count, ≤ M^N; saturates at 2^128), more than \
         the limit {limit}; use the exact solver"
    )]
    TooLarge { n_uavs: usize, n_targets: usize, size: u128, limit: u64 },
    /// The pattern table refused: too many candidate patterns.
    #[error(
        "the pattern table for {n_active} assignable UAVs and {n_targets} targets has {count} \
         candidate patterns (partitions of {n_active} into at most {max_parts} parts; saturates \
         at 2^128), more than the limit {limit}; raise the limit or ask for single patterns \
         with pattern_best"
    )]
    TooManyPatterns { n_active: usize, n_targets: usize, max_parts: usize, count: u128, limit: u64 },
    /// A pattern passed to [`pattern_best`] that is not a partition of the assignable UAVs.
    #[error(
        "pattern {pattern:?} is not a non-increasing list of positive counts summing to the \
         {n_active} assignable UAVs with at most {n_targets} parts"
    )]
    InvalidPattern { pattern: Vec<usize>, n_active: usize, n_targets: usize },
}

/// One assignment problem (Eq. 3–4): costs, weights and the force-term reading. Validated.
#[derive(Clone, Debug, PartialEq)]
pub struct Problem {
    n_uavs: usize,
    n_targets: usize,
    pairs: Vec<Option<PairCost>>,
    alpha: f64,
    beta: f64,
    force_over: ForceOver,
    /// `c_ij = alpha·mu_threat + beta·mu_length`, `+∞` when unreachable; row-major N×M.
    cost: Vec<f64>,
    /// Reachable targets of each UAV, ascending.
    reach: Vec<Vec<usize>>,
    /// UAVs that reach at least one target, ascending.
    active: Vec<usize>,
    /// `g(0..=max(N, M) + 1)`, filled by [`g`] itself.
    g_table: Vec<f64>,
}

impl Problem {
    /// Validates and builds a problem. `costs` is row-major `n_uavs × n_targets` (entry
    /// `i·n_targets + j` is UAV `i` → target `j`), `None` for an unreachable pair. `alpha` and
    /// `beta` are the gains of Eq. 3 (dimensionless, ≥ 0). Pair costs must be finite and ≥ 0
    /// (normally in `[0, 1]`).
    pub fn new(
        n_uavs: usize,
        n_targets: usize,
        costs: Vec<Option<PairCost>>,
        alpha: f64,
        beta: f64,
        force_over: ForceOver,
    ) -> Result<Self, AssignError> {
        let expected = n_uavs * n_targets;
        if costs.len() != expected {
            return Err(AssignError::CostShape { n_uavs, n_targets, expected, got: costs.len() });
        }
        for (name, value) in [("alpha", alpha), ("beta", beta)] {
            if !value.is_finite() || value < 0.0 {
                return Err(AssignError::InvalidWeight { name, value });
            }
        }
        let mut cost = vec![f64::INFINITY; expected];
        let mut reach = vec![Vec::new(); n_uavs];
        for (k, pc) in costs.iter().enumerate() {
            let (uav, target) = (k / n_targets, k % n_targets);
            if let Some(pc) = pc {
                for (which, value) in [("mu_threat", pc.mu_threat), ("mu_length", pc.mu_length)] {
                    if !value.is_finite() || value < 0.0 {
                        return Err(AssignError::InvalidCost { uav, target, which, value });
                    }
                }
                cost[k] = alpha * pc.mu_threat + beta * pc.mu_length;
                reach[uav].push(target);
            }
        }
        let active = (0..n_uavs).filter(|&i| !reach[i].is_empty()).collect();
        let g_table = (0..=n_uavs.max(n_targets) + 1).map(g).collect();
        Ok(Problem {
            n_uavs,
            n_targets,
            pairs: costs,
            alpha,
            beta,
            force_over,
            cost,
            reach,
            active,
            g_table,
        })
    }

    /// Number of UAVs `N`.
    pub fn n_uavs(&self) -> usize {
        self.n_uavs
    }
    /// Number of targets `M`.
    pub fn n_targets(&self) -> usize {
        self.n_targets
    }
    /// Threat gain `alpha` (dimensionless).
    pub fn alpha(&self) -> f64 {
        self.alpha
    }
    /// Length gain `beta` (dimensionless).
    pub fn beta(&self) -> f64 {
        self.beta
    }
    /// Which targets the force term sums over.
    pub fn force_over(&self) -> ForceOver {
        self.force_over
    }
    /// The normalised costs of UAV `uav` → target `target`, `None` when unreachable or out of
    /// range.
    pub fn pair(&self, uav: usize, target: usize) -> Option<PairCost> {
        if uav < self.n_uavs && target < self.n_targets {
            self.pairs[uav * self.n_targets + target]
        } else {
            None
        }
    }
    /// Path cost `c_ij = alpha·mu_threat_ij + beta·mu_length_ij` (dimensionless), `None` when
    /// unreachable or out of range.
    pub fn path_cost(&self, uav: usize, target: usize) -> Option<f64> {
        self.pair(uav, target).map(|_| self.cost[uav * self.n_targets + target])
    }
    /// The UAVs that reach no target (they stay unassigned), ascending.
    pub fn unreachable_uavs(&self) -> Vec<usize> {
        (0..self.n_uavs).filter(|&i| self.reach[i].is_empty()).collect()
    }
    /// The UAVs that reach at least one target, ascending.
    pub fn assignable_uavs(&self) -> &[usize] {
        &self.active
    }

    /// `g(m)` from the table (identical bits to [`g`]).
    #[inline]
    pub(crate) fn gt(&self, m: usize) -> f64 {
        self.g_table[m]
    }
    pub(crate) fn cost_matrix(&self) -> &[f64] {
        &self.cost
    }
    pub(crate) fn reach(&self, uav: usize) -> &[usize] {
        &self.reach[uav]
    }
}

/// The three parts of Eq. 3 and their sum (dimensionless).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ObjectiveParts {
    /// `Σ_i c_{i,a_i}`.
    pub path: f64,
    /// `Σ_j g(m(j))` over the targets of the [`ForceOver`] reading.
    pub force: f64,
    /// `g(n)`, `n` distinct targets assigned.
    pub spread: f64,
    /// `f = (path + force) + spread`, summed in that order.
    pub total: f64,
}

/// An assignment with its objective.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Assignment {
    /// Target of each UAV, in UAV order; `None` for a UAV that reaches no target.
    pub targets: Vec<Option<usize>>,
    /// `f` of Eq. 3 (dimensionless).
    pub objective: f64,
    /// The parts of `objective`.
    pub parts: ObjectiveParts,
    /// UAVs left unassigned because they reach no target, ascending.
    pub unassigned: Vec<usize>,
    /// UAVs per target, `m(j)`, in target order.
    pub counts: Vec<usize>,
    /// The vehicle pattern: non-zero `m(j)` sorted descending.
    pub pattern: Vec<usize>,
}

impl Assignment {
    /// Builds the report for `targets`, evaluating `f` with [`objective_parts`].
    pub(crate) fn from_targets(p: &Problem, targets: Vec<Option<usize>>) -> Self {
        let mut counts = vec![0; p.n_targets];
        let parts = eval(p, &targets, &mut counts);
        let pattern = pattern_of(&counts);
        Assignment {
            targets,
            objective: parts.total,
            parts,
            unassigned: p.unreachable_uavs(),
            counts,
            pattern,
        }
    }
}

/// The best assignment having one vehicle pattern (a row of Fig. 9).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PatternBest {
    /// Non-zero UAV counts per target, sorted descending, e.g. `[4, 2]`.
    pub pattern: Vec<usize>,
    /// The best assignment with that pattern (lexicographically smallest among ties).
    pub targets: Vec<Option<usize>>,
    /// Its objective `f` (dimensionless).
    pub objective: f64,
}

/// Which solver to run (the CLI's `--solver`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Solver {
    /// [`solve_exact`], the default.
    #[default]
    Exact,
    /// [`solve_brute`] with [`BRUTE_FORCE_LIMIT`].
    Brute,
}

impl fmt::Display for Solver {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Solver::Exact => "exact",
            Solver::Brute => "brute",
        })
    }
}

impl FromStr for Solver {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "exact" => Ok(Solver::Exact),
            "brute" => Ok(Solver::Brute),
            _ => Err(format!("unknown solver {s:?}; expected \"exact\" or \"brute\"")),
        }
    }
}

/// Runs the chosen solver (brute force with [`BRUTE_FORCE_LIMIT`]).
pub fn solve(p: &Problem, solver: Solver) -> Result<Assignment, AssignError> {
    match solver {
        Solver::Exact => solve_exact(p),
        Solver::Brute => solve_brute(p, BRUTE_FORCE_LIMIT),
    }
}

/// Checks an assignment vector against the problem: right length, targets in range, pairs
/// reachable. `None` entries are allowed (the UAV is left out of `f`).
fn check(p: &Problem, targets: &[Option<usize>]) -> Result<(), AssignError> {
    if targets.len() != p.n_uavs {
        return Err(AssignError::AssignmentLength { expected: p.n_uavs, got: targets.len() });
    }
    for (uav, t) in targets.iter().enumerate() {
        if let Some(target) = *t {
            if target >= p.n_targets {
                return Err(AssignError::TargetOutOfRange {
                    uav,
                    target,
                    n_targets: p.n_targets,
                });
            }
            if p.pairs[uav * p.n_targets + target].is_none() {
                return Err(AssignError::Unreachable { uav, target });
            }
        }
    }
    Ok(())
}

/// Eq. 3 for any assignment (`None` = the UAV is left out of `f`), dimensionless.
pub fn objective(p: &Problem, targets: &[Option<usize>]) -> Result<f64, AssignError> {
    objective_parts(p, targets).map(|parts| parts.total)
}

/// Eq. 3 for any assignment, split into its path, force and spread parts.
pub fn objective_parts(p: &Problem, targets: &[Option<usize>]) -> Result<ObjectiveParts, AssignError> {
    check(p, targets)?;
    let mut counts = vec![0; p.n_targets];
    Ok(eval(p, targets, &mut counts))
}

/// Eq. 3, unchecked, allocation-free: the single evaluation every solver uses. `counts` (length
/// `M`) is overwritten with `m(j)`. Summation order: path over UAVs in order, force over
/// targets in order, then `(path + force) + spread`.
pub(crate) fn eval(p: &Problem, targets: &[Option<usize>], counts: &mut [usize]) -> ObjectiveParts {
    counts.fill(0);
    let m = p.n_targets;
    let mut path = 0.0;
    for (i, t) in targets.iter().enumerate() {
        if let Some(j) = *t {
            path += p.cost[i * m + j];
            counts[j] += 1;
        }
    }
    let mut force = 0.0;
    let mut n = 0;
    for &c in counts.iter() {
        if c >= 1 {
            force += p.g_table[c];
            n += 1;
        } else if p.force_over == ForceOver::All {
            force += p.g_table[0];
        }
    }
    let spread = p.g_table[n];
    ObjectiveParts { path, force, spread, total: path + force + spread }
}

/// The vehicle pattern of per-target counts: the non-zero counts, sorted descending.
pub(crate) fn pattern_of(counts: &[usize]) -> Vec<usize> {
    let mut v: Vec<usize> = counts.iter().copied().filter(|&c| c > 0).collect();
    v.sort_unstable_by(|a, b| b.cmp(a));
    v
}

/// The force and spread part of `f` for a pattern (`parts` = non-zero counts, any order):
/// `Σ g(parts) (+ (M − n)·g(0) under ForceOver::All) + g(n)`. Summed in a different order than
/// [`eval`], so use it for bounds only.
pub(crate) fn pattern_force_spread(p: &Problem, parts: &[usize]) -> f64 {
    let n = parts.len();
    let mut force: f64 = parts.iter().map(|&c| p.g_table[c]).sum();
    if p.force_over == ForceOver::All {
        force += (p.n_targets - n) as f64 * p.g_table[0];
    }
    force + p.g_table[n]
}

/// Relative slack (dimensionless) added to bounds before pruning so that floating-point
/// rounding in a lower bound (sums of at most a few hundred terms) never prunes a node that
/// holds an optimum or a tied assignment. Pruning less is always safe.
pub(crate) const BOUND_SLACK: f64 = 1e-12;

/// `x` plus the pruning slack.
#[inline]
pub(crate) fn with_slack(x: f64) -> f64 {
    x + BOUND_SLACK * x.abs().max(1.0)
}

#[cfg(test)]
mod tests;
