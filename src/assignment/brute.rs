//! Brute force: the reference the fast solvers are tested against (SPEC §4), never the solver.
//!
//! Enumerates every assignment of the assignable UAVs to their reachable targets in
//! lexicographic order (UAV 0 slowest), evaluating each with the shared evaluation of
//! [`objective`](super::objective). Two passes: the first finds the least `f*`; the second
//! returns the first assignment (hence the lexicographically smallest) with
//! `f ≤ tie_threshold(f*)`. The pattern table does the same per pattern.
//!
//! Cost: `Π_i |reach(i)| ≤ M^N` evaluations of `O(N + M)` each, twice.

use super::patterns::sort_table;
use super::{AssignError, Assignment, PatternBest, Problem, eval, tie_threshold};
use std::collections::BTreeMap;

/// Default enumeration limit of [`solve_brute`] (number of assignments).
pub const BRUTE_FORCE_LIMIT: u64 = 100_000_000;

/// The number of assignments brute force enumerates: `Π_i |reach(i)|` over the assignable
/// UAVs (≤ `M^N`), saturating at `u128::MAX`.
pub fn brute_force_size(p: &Problem) -> u128 {
    p.assignable_uavs()
        .iter()
        .fold(1u128, |acc, &i| acc.saturating_mul(p.reach(i).len() as u128))
}

fn check_size(p: &Problem, limit: u64) -> Result<(), AssignError> {
    let size = brute_force_size(p);
    if size > limit as u128 {
        return Err(AssignError::TooLarge {
            n_uavs: p.n_uavs(),
            n_targets: p.n_targets(),
            size,
            limit,
        });
    }
    Ok(())
}

/// Calls `visit` with every assignment in lexicographic order until it returns false.
fn enumerate(p: &Problem, mut visit: impl FnMut(&[Option<usize>]) -> bool) {
    let active = p.assignable_uavs();
    let mut digit = vec![0usize; active.len()];
    let mut targets = vec![None; p.n_uavs()];
    for &i in active {
        targets[i] = Some(p.reach(i)[0]);
    }
    loop {
        if !visit(&targets) {
            return;
        }
        // Odometer: the last UAV turns fastest.
        let mut k = active.len();
        loop {
            if k == 0 {
                return;
            }
            k -= 1;
            let i = active[k];
            let r = p.reach(i);
            digit[k] += 1;
            if digit[k] < r.len() {
                targets[i] = Some(r[digit[k]]);
                break;
            }
            digit[k] = 0;
            targets[i] = Some(r[0]);
        }
    }
}

/// Enumerates all assignments; refuses (naming the size and `limit`) when there are more than
/// `limit` of them. Lexicographically smallest among ties.
pub fn solve_brute(p: &Problem, limit: u64) -> Result<Assignment, AssignError> {
    check_size(p, limit)?;
    let mut counts = vec![0; p.n_targets()];
    let mut best = f64::INFINITY;
    enumerate(p, |t| {
        best = best.min(eval(p, t, &mut counts).total);
        true
    });
    let thr = tie_threshold(best);
    let mut found = vec![None; p.n_uavs()];
    enumerate(p, |t| {
        if eval(p, t, &mut counts).total <= thr {
            found.copy_from_slice(t);
            false
        } else {
            true
        }
    });
    Ok(Assignment::from_targets(p, found))
}

/// The pattern table by enumeration (the reference for [`pattern_table`](super::pattern_table)),
/// in the same order. Refuses like [`solve_brute`].
pub fn pattern_table_brute(p: &Problem, limit: u64) -> Result<Vec<PatternBest>, AssignError> {
    check_size(p, limit)?;
    let mut counts = vec![0; p.n_targets()];
    let mut key: Vec<usize> = Vec::with_capacity(p.n_targets());
    let mut best: BTreeMap<Vec<usize>, f64> = BTreeMap::new();
    let pattern_key = |counts: &[usize], key: &mut Vec<usize>| {
        key.clear();
        key.extend(counts.iter().copied().filter(|&c| c > 0));
        key.sort_unstable_by(|a, b| b.cmp(a));
    };
    enumerate(p, |t| {
        let f = eval(p, t, &mut counts).total;
        pattern_key(&counts, &mut key);
        match best.get_mut(key.as_slice()) {
            Some(b) => *b = b.min(f),
            None => {
                best.insert(key.clone(), f);
            }
        }
        true
    });
    let mut chosen: BTreeMap<Vec<usize>, PatternBest> = BTreeMap::new();
    let total = best.len();
    enumerate(p, |t| {
        let f = eval(p, t, &mut counts).total;
        pattern_key(&counts, &mut key);
        if !chosen.contains_key(key.as_slice()) && f <= tie_threshold(best[key.as_slice()]) {
            chosen.insert(
                key.clone(),
                PatternBest { pattern: key.clone(), targets: t.to_vec(), objective: f },
            );
        }
        chosen.len() < total
    });
    let mut table: Vec<PatternBest> = chosen.into_values().collect();
    sort_table(&mut table);
    Ok(table)
}
