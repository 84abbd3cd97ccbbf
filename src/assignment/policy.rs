//! Assignment policies to compare with Eq. 3 (issue 12): same paths, same costs, only the choice
//! of targets differs.
//!
//! All three read the same normalised path cost the Eq. 3 cost term uses,
//! `c_ij = alpha·mu_threat_ij + beta·mu_length_ij` ([`Problem::path_cost`], SPEC §3–4), over the
//! reachable pairs only; a UAV that reaches no target stays unassigned in all of them.
//!
//! - [`Policy::Eq3`]: the paper's assignment, the exact minimum of Eq. 3 ([`super::solve`]).
//! - [`Policy::Nearest`]: every UAV to its cheapest reachable target (smallest `c_ij`; among equal
//!   costs the first in target order), no cooperation: the minimum of `Σ c_ij` alone.
//! - [`Policy::Spread`]: the UAVs split as evenly as possible over the targets, cheapest first.
//!   With `n` assignable UAVs and `M` targets: every target gets `⌊n/M⌋` or `⌈n/M⌉` UAVs when
//!   `n ≥ M`, and at most one when `n < M`; among those splits the one of least `Σ c_ij`. When
//!   reachability allows no such split, the smallest cap `c > ⌈n/M⌉` such that some assignment
//!   puts at most `c` UAVs on every target, and the cheapest such assignment. Exact: a
//!   transportation problem (min-cost flow with load bounds) per cap tried.
//!
//! Every policy returns an [`Assignment`] whose `objective` is Eq. 3 evaluated on it, so the
//! policies can be compared on the paper's objective too.

use super::flow::{FlowWork, Loads};
use super::{AssignError, Assignment, Problem, Solver, solve};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// How targets are chosen at every assignment of a mission (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Policy {
    /// The exact minimum of Eq. 3 (the paper's cooperation strategy).
    #[default]
    Eq3,
    /// Each UAV to its cheapest reachable target.
    Nearest,
    /// UAVs split as evenly as possible over the targets, cheapest first.
    Spread,
}

impl Policy {
    /// Every policy, in the order of the docs.
    pub const ALL: [Policy; 3] = [Policy::Eq3, Policy::Nearest, Policy::Spread];

    /// The name used on the command line and in outputs.
    pub fn as_str(self) -> &'static str {
        match self {
            Policy::Eq3 => "eq3",
            Policy::Nearest => "nearest",
            Policy::Spread => "spread",
        }
    }
}

impl fmt::Display for Policy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Policy {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Policy::ALL
            .into_iter()
            .find(|p| p.as_str() == s)
            .ok_or_else(|| format!("unknown policy {s:?}; expected \"eq3\", \"nearest\" or \"spread\""))
    }
}

/// The assignment `policy` makes for problem `p` (Eq. 3 with `solver` for [`Policy::Eq3`]).
pub fn solve_policy(p: &Problem, policy: Policy, solver: Solver) -> Result<Assignment, AssignError> {
    match policy {
        Policy::Eq3 => solve(p, solver),
        Policy::Nearest => Ok(Assignment::from_targets(p, nearest(p))),
        Policy::Spread => Ok(Assignment::from_targets(p, spread(p))),
    }
}

/// [`Policy::Nearest`]: per UAV the reachable target of least `c_ij`, the first among equals.
pub fn nearest(p: &Problem) -> Vec<Option<usize>> {
    (0..p.n_uavs())
        .map(|i| {
            let row = &p.cost_matrix()[i * p.n_targets()..(i + 1) * p.n_targets()];
            p.reach(i).iter().copied().fold(None, |best: Option<usize>, j| match best {
                Some(b) if row[b] <= row[j] => Some(b),
                _ => Some(j),
            })
        })
        .collect()
}

/// The load bounds [`Policy::Spread`] tries first for `n` UAVs over `m` targets: `(demand, cap)`
/// per target.
pub fn spread_bounds(n: usize, m: usize) -> (usize, usize) {
    if n >= m { (n / m, n.div_ceil(m)) } else { (0, 1) }
}

/// [`Policy::Spread`] (see the module docs).
pub fn spread(p: &Problem) -> Vec<Option<usize>> {
    let uavs = p.assignable_uavs();
    let (n, m) = (uavs.len(), p.n_targets());
    let mut out = vec![None; p.n_uavs()];
    if n == 0 {
        return out;
    }
    let set: Vec<usize> = (0..m).collect();
    let (d0, c0) = spread_bounds(n, m);
    let mut work = FlowWork::default();
    let mut chosen = vec![0; n];
    // The even split first, then caps c0 + 1, c0 + 2, … without a demand; a cap of n always
    // fits (every assignable UAV reaches some target).
    let tries = std::iter::once((d0, c0)).chain((c0 + 1..=n).map(|c| (0, c)));
    for (d, c) in tries {
        let (demand, cap) = (vec![d; m], vec![c; m]);
        if work.solve(p.cost_matrix(), m, uavs, &set, Loads::Bounded { demand: &demand, cap: &cap }, &mut chosen) {
            for (&i, &j) in uavs.iter().zip(&chosen) {
                out[i] = Some(j);
            }
            return out;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assignment::PairCost;
    use crate::scenario::ForceOver;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_problem(rng: &mut ChaCha8Rng, n: usize, m: usize, p_unreachable: f64) -> Problem {
        let costs = (0..n * m)
            .map(|_| {
                (rng.random::<f64>() >= p_unreachable)
                    .then(|| PairCost { mu_threat: rng.random::<f64>(), mu_length: rng.random::<f64>() })
            })
            .collect();
        Problem::new(n, m, costs, 0.5, 0.5, ForceOver::Assigned).unwrap()
    }

    /// Every assignment of the assignable UAVs to reachable targets (others `None`).
    fn all_assignments(p: &Problem) -> Vec<Vec<Option<usize>>> {
        let mut out = vec![vec![None; p.n_uavs()]];
        for &i in p.assignable_uavs() {
            out = out
                .into_iter()
                .flat_map(|a| {
                    p.reach(i).iter().map(move |&j| {
                        let mut b = a.clone();
                        b[i] = Some(j);
                        b
                    })
                })
                .collect();
        }
        out
    }

    fn path_cost(p: &Problem, a: &[Option<usize>]) -> f64 {
        a.iter().enumerate().filter_map(|(i, t)| t.map(|j| p.path_cost(i, j).unwrap())).sum()
    }

    fn loads(p: &Problem, a: &[Option<usize>]) -> Vec<usize> {
        let mut l = vec![0; p.n_targets()];
        for j in a.iter().flatten() {
            l[*j] += 1;
        }
        l
    }

    /// Spread by its definition, by enumeration: the cheapest assignment within the first
    /// feasible load bounds.
    fn spread_brute(p: &Problem) -> f64 {
        let all = all_assignments(p);
        let n = p.assignable_uavs().len();
        let (d0, c0) = spread_bounds(n, p.n_targets());
        let tries = std::iter::once((d0, c0)).chain((c0 + 1..=n.max(c0 + 1)).map(|c| (0, c)));
        for (d, c) in tries {
            let best = all
                .iter()
                .filter(|a| loads(p, a).iter().all(|&l| l >= d && l <= c))
                .map(|a| path_cost(p, a))
                .fold(f64::INFINITY, f64::min);
            if best.is_finite() {
                return best;
            }
        }
        0.0
    }

    #[test]
    fn policies_match_brute_force_on_small_instances() {
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        for case in 0..400 {
            let (n, m) = (rng.random_range(1..=6), rng.random_range(1..=4));
            let p = random_problem(&mut rng, n, m, if case % 3 == 0 { 0.4 } else { 0.0 });
            let all = all_assignments(&p);
            // Nearest: the unconstrained minimum of the path cost, first target among ties.
            let near = nearest(&p);
            let best = all.iter().map(|a| path_cost(&p, a)).fold(f64::INFINITY, f64::min);
            assert!((path_cost(&p, &near) - best).abs() <= 1e-12 * (1.0 + best), "case {case}");
            // Spread: loads within the bounds of its definition, and the cheapest such.
            let sp = spread(&p);
            for &i in p.assignable_uavs() {
                assert!(sp[i].is_some_and(|j| p.path_cost(i, j).is_some()), "case {case}: UAV {i} unassigned");
            }
            let want = spread_brute(&p);
            assert!((path_cost(&p, &sp) - want).abs() <= 1e-9 * (1.0 + want), "case {case}: {} vs {want}", path_cost(&p, &sp));
            let na = p.assignable_uavs().len();
            if case % 3 != 0 && na > 0 {
                // Everything reachable: the even split itself.
                let (d, c) = spread_bounds(na, m);
                assert!(loads(&p, &sp).iter().all(|&l| l >= d && l <= c), "case {case}: {:?}", loads(&p, &sp));
            }
            // Eq. 3 through the policy is the solver's optimum.
            let eq3 = solve_policy(&p, Policy::Eq3, Solver::Exact).unwrap();
            assert_eq!(eq3, solve(&p, Solver::Exact).unwrap());
            for policy in Policy::ALL {
                let a = solve_policy(&p, policy, Solver::Exact).unwrap();
                assert!(a.objective >= eq3.objective - 1e-12, "Eq. 3 is the minimum of f");
            }
        }
    }

    #[test]
    fn policy_names_round_trip() {
        for p in Policy::ALL {
            assert_eq!(p.as_str().parse::<Policy>().unwrap(), p);
        }
        assert!("eq4".parse::<Policy>().unwrap_err().contains("unknown policy \"eq4\""));
    }
}
