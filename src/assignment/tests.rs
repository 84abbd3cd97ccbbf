use super::*;
use approx::assert_relative_eq;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn pc(t: f64, l: f64) -> Option<PairCost> {
    Some(PairCost { mu_threat: t, mu_length: l })
}

#[test]
fn g_by_hand() {
    assert_eq!(g(1), 1.0);
    assert_relative_eq!(g(2), 2.0 - 2.0 / (1.0 + (-2.0f64).exp()), max_relative = 1e-15);
    assert_relative_eq!(g(2), 0.238_405_844_044_234, max_relative = 1e-12);
    assert_relative_eq!(g(0), 2.0 - 2.0 / (1.0 + 2.0f64.exp()), max_relative = 1e-15);
    assert_relative_eq!(g(0), 1.761_594_155_955_765, max_relative = 1e-12);
    assert_relative_eq!(g(3), 2.0 - 2.0 / (1.0 + (-4.0f64).exp()), max_relative = 1e-15);
    assert!(g(0) > g(1));
    // Decreasing and convex for m ≥ 1 in floating point too (the flow relies on the marginals
    // g(m+1) − g(m) being non-decreasing); g(m) rounds to 0 from m = 20 on.
    for m in 1..300 {
        assert!(g(m + 1) <= g(m), "g decreasing at {m}");
        assert!(g(m + 2) - g(m + 1) >= g(m + 1) - g(m), "g convex at {m}");
    }
    assert_eq!(g(20), 0.0);
}

/// UAV 0: (0.1,0.2) (0.3,0.1); UAV 1: (0.2,0.2) (0.5,0.5); UAV 2: unreachable, (0.4,0.1).
/// alpha = 1, beta = 2, so c = [[0.5, 0.5], [0.6, 1.5], [-, 0.6]].
fn hand_3x2(force_over: ForceOver) -> Problem {
    let costs = vec![pc(0.1, 0.2), pc(0.3, 0.1), pc(0.2, 0.2), pc(0.5, 0.5), None, pc(0.4, 0.1)];
    Problem::new(3, 2, costs, 1.0, 2.0, force_over).unwrap()
}

#[test]
fn objective_by_hand_3x2() {
    let p = hand_3x2(ForceOver::Assigned);
    // [0, 0, 1]: path 0.5 + 0.6 + 0.6; force g(2) + g(1); spread g(2).
    let f = objective(&p, &[Some(0), Some(0), Some(1)]).unwrap();
    assert_relative_eq!(f, 1.7 + g(2) + 1.0 + g(2), max_relative = 1e-15);
    // [1, 1, 1]: path 0.5 + 1.5 + 0.6; force g(3); spread g(1) = 1.
    let f = objective(&p, &[Some(1), Some(1), Some(1)]).unwrap();
    assert_relative_eq!(f, 2.6 + g(3) + 1.0, max_relative = 1e-15);
    // [1, 0, 1]: path 0.5 + 0.6 + 0.6; force g(2) + g(1); spread g(2).
    let f = objective(&p, &[Some(1), Some(0), Some(1)]).unwrap();
    assert_relative_eq!(f, 1.7 + g(1) + g(2) + g(2), max_relative = 1e-15);
    // Under ForceOver::All an unused target adds g(0).
    let q = hand_3x2(ForceOver::All);
    let f = objective(&q, &[Some(1), Some(1), Some(1)]).unwrap();
    assert_relative_eq!(f, 2.6 + g(3) + g(0) + 1.0, max_relative = 1e-15);
    // Leaving a UAV out drops its path cost and load.
    let f = objective(&p, &[Some(0), None, None]).unwrap();
    assert_relative_eq!(f, 0.5 + 1.0 + 1.0, max_relative = 1e-15);

    // The optimum by hand: all eight assignments (UAV 2 only reaches target 1).
    // [0,0,1] and [1,0,1] tie at 1.7 + 1 + 2 g(2) ≈ 3.1768; [0,1,1]: 2.6 + 1 + 2 g(2);
    // [1,1,1]: 2.6 + g(3) + 1 ≈ 3.636; [0,0,1] is the lexicographically smallest of the tie.
    let best = solve_exact(&p).unwrap();
    assert_eq!(best.targets, vec![Some(0), Some(0), Some(1)]);
    assert_eq!(best.pattern, vec![2, 1]);
    assert_eq!(best.counts, vec![2, 1]);
    assert_relative_eq!(best.objective, 1.7 + 1.0 + 2.0 * g(2), max_relative = 1e-15);
    assert_eq!(solve_brute(&p, BRUTE_FORCE_LIMIT).unwrap(), best);
}

#[test]
fn objective_rejects_bad_vectors() {
    let p = hand_3x2(ForceOver::Assigned);
    assert!(matches!(objective(&p, &[Some(0)]), Err(AssignError::AssignmentLength { .. })));
    assert!(matches!(
        objective(&p, &[Some(2), Some(0), Some(1)]),
        Err(AssignError::TargetOutOfRange { uav: 0, target: 2, .. })
    ));
    assert!(matches!(
        objective(&p, &[Some(0), Some(0), Some(0)]),
        Err(AssignError::Unreachable { uav: 2, target: 0 })
    ));
}

#[test]
fn problem_validation() {
    let e = Problem::new(2, 2, vec![None; 3], 1.0, 1.0, ForceOver::Assigned).unwrap_err();
    assert!(matches!(e, AssignError::CostShape { expected: 4, got: 3, .. }));
    let e = Problem::new(1, 1, vec![pc(f64::NAN, 0.0)], 1.0, 1.0, ForceOver::Assigned);
    assert!(matches!(e, Err(AssignError::InvalidCost { which: "mu_threat", .. })));
    let e = Problem::new(1, 1, vec![pc(0.0, 0.0)], -1.0, 1.0, ForceOver::Assigned);
    assert!(matches!(e, Err(AssignError::InvalidWeight { name: "alpha", .. })));
}

#[test]
fn brute_refuses_large() {
    let p = Problem::new(10, 4, vec![pc(0.5, 0.5); 40], 1.0, 1.0, ForceOver::Assigned).unwrap();
    let e = solve_brute(&p, 1000).unwrap_err();
    assert_eq!(e, AssignError::TooLarge { n_uavs: 10, n_targets: 4, size: 1 << 20, limit: 1000 });
    assert!(e.to_string().contains("1048576") && e.to_string().contains("1000"));
}

#[test]
fn degenerate_sizes() {
    // N = 1, M = 1.
    let p = Problem::new(1, 1, vec![pc(0.2, 0.4)], 1.0, 1.0, ForceOver::Assigned).unwrap();
    let a = solve_exact(&p).unwrap();
    assert_eq!(a.targets, vec![Some(0)]);
    assert_relative_eq!(a.objective, 0.6 + 1.0 + 1.0, max_relative = 1e-15);
    // Nobody reaches anything.
    let p = Problem::new(2, 3, vec![None; 6], 1.0, 1.0, ForceOver::All).unwrap();
    let a = solve_exact(&p).unwrap();
    assert_eq!(a.targets, vec![None, None]);
    assert_eq!(a.unassigned, vec![0, 1]);
    assert_relative_eq!(a.objective, 4.0 * g(0), max_relative = 1e-15);
    assert_eq!(a, solve_brute(&p, 10).unwrap());
    assert_eq!(pattern_table(&p).unwrap(), pattern_table_brute(&p, 10).unwrap());
    // M > N.
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let p = random_problem(&mut rng, 2, 6, ForceOver::Assigned, 0.0, false);
    assert_eq!(solve_exact(&p).unwrap(), solve_brute(&p, BRUTE_FORCE_LIMIT).unwrap());
}

#[test]
fn pattern_count_values() {
    let mk = |n: usize, m: usize| {
        Problem::new(n, m, vec![pc(0.5, 0.5); n * m], 1.0, 1.0, ForceOver::Assigned).unwrap()
    };
    assert_eq!(pattern_count(&mk(6, 6)), 11);
    assert_eq!(pattern_count(&mk(8, 5)), 18);
    assert_eq!(pattern_count(&mk(30, 10)), 3590);
    assert_eq!(pattern_count(&mk(100, 10)), 6_292_069);
    let e = pattern_table(&mk(100, 10)).unwrap_err();
    assert!(matches!(e, AssignError::TooManyPatterns { count: 6_292_069, .. }));
    // The table's order: n ascending, then pattern descending.
    let t = pattern_table(&mk(6, 6)).unwrap();
    let pats: Vec<Vec<usize>> = t.iter().map(|r| r.pattern.clone()).collect();
    assert_eq!(pats[..5], [vec![6], vec![5, 1], vec![4, 2], vec![3, 3], vec![4, 1, 1]]);
    assert_eq!(pats.len(), 11);
}

/// A random problem: costs uniform in [0, 1] (random weights) or, with `alpha = beta = 1`, on
/// the grid {0, 0.25, …, 1} (many exact ties); each pair unreachable with probability
/// `p_unreach`. Among the 1200 instances of the main test, 120 have more than one assignment
/// tied with the optimum.
fn random_problem(
    rng: &mut ChaCha8Rng,
    n: usize,
    m: usize,
    force_over: ForceOver,
    p_unreach: f64,
    grid: bool,
) -> Problem {
    let draw = |rng: &mut ChaCha8Rng| {
        if grid { rng.random_range(0..=4) as f64 * 0.25 } else { rng.random::<f64>() }
    };
    let costs = (0..n * m)
        .map(|_| {
            if rng.random::<f64>() < p_unreach {
                None
            } else {
                let t = draw(rng);
                let l = draw(rng);
                pc(t, l)
            }
        })
        .collect();
    let (alpha, beta) = if grid { (1.0, 1.0) } else { (rng.random::<f64>(), rng.random::<f64>()) };
    Problem::new(n, m, costs, alpha, beta, force_over).unwrap()
}

fn compare(p: &Problem, label: &str) {
    let fast = solve_exact(p).unwrap();
    let slow = solve_brute(p, BRUTE_FORCE_LIMIT).unwrap();
    assert_relative_eq!(fast.objective, slow.objective, max_relative = 1e-12);
    assert_eq!(fast.targets, slow.targets, "{label}: {p:?}");
    assert_eq!(fast, slow, "{label}");
    let fast_t = pattern_table(p).unwrap();
    let slow_t = pattern_table_brute(p, BRUTE_FORCE_LIMIT).unwrap();
    assert_eq!(fast_t.len(), slow_t.len(), "{label}: pattern count");
    for (a, b) in fast_t.iter().zip(&slow_t) {
        assert_eq!(a.pattern, b.pattern, "{label}");
        assert_relative_eq!(a.objective, b.objective, max_relative = 1e-12);
        assert_eq!(a.targets, b.targets, "{label}: pattern {:?}", a.pattern);
    }
    // The optimum is the best row of the table.
    let row = fast_t.iter().find(|r| r.pattern == fast.pattern).unwrap();
    assert_eq!(row.targets, fast.targets, "{label}");
}

#[test]
fn exact_matches_brute_on_random_instances() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x5eed_a551);
    let mut count = 0;
    for k in 0..1200 {
        let n = rng.random_range(1..=8);
        let m = rng.random_range(1..=5);
        let force_over = if k % 2 == 0 { ForceOver::Assigned } else { ForceOver::All };
        let p_unreach = [0.0, 0.0, 0.2, 0.5][(k / 2) % 4];
        let grid = (k / 8) % 2 == 1;
        let p = random_problem(&mut rng, n, m, force_over, p_unreach, grid);
        compare(&p, &format!("instance {k} (N={n}, M={m}, {force_over:?}, unreach {p_unreach}, grid {grid})"));
        count += 1;
    }
    assert_eq!(count, 1200);
}

/// Many UAVs reaching nothing, and all-equal costs (every assignment of a pattern ties).
#[test]
fn exact_matches_brute_on_degenerate_instances() {
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    for k in 0..100 {
        let n = rng.random_range(1..=7);
        let m = rng.random_range(1..=4);
        let force_over = if k % 2 == 0 { ForceOver::Assigned } else { ForceOver::All };
        let mut costs: Vec<Option<PairCost>> = (0..n * m)
            .map(|_| if rng.random::<f64>() < 0.3 { None } else { pc(0.5, 0.25) })
            .collect();
        // Knock out one UAV entirely.
        let dead = rng.random_range(0..n);
        for c in &mut costs[dead * m..(dead + 1) * m] {
            *c = None;
        }
        let p = Problem::new(n, m, costs, 1.0, 1.0, force_over).unwrap();
        assert!(p.unreachable_uavs().contains(&dead));
        compare(&p, &format!("degenerate {k}"));
        let a = solve_exact(&p).unwrap();
        assert_eq!(a.targets[dead], None);
        assert!(a.unassigned.contains(&dead));
    }
}

#[test]
fn equal_costs_pick_two_balanced_targets() {
    // Six UAVs, three targets, equal path costs: g(n) favours more targets, Σ g(m(j)) fewer,
    // and among two targets convexity of g favours balance: (3, 3) wins over (4, 2) and (6).
    let p = Problem::new(6, 3, vec![pc(0.5, 0.5); 18], 1.0, 1.0, ForceOver::Assigned).unwrap();
    let a = solve_exact(&p).unwrap();
    assert_eq!(a.pattern, vec![3, 3]);
    assert_eq!(a.targets, vec![Some(0), Some(0), Some(0), Some(1), Some(1), Some(1)]);
}

/// The optimum by exhaustion over target sets: one min-cost flow per non-empty set (module
/// `flow`), independent of the branch and bound's bounds, heuristics and probing.
fn optimum_over_sets(p: &Problem) -> f64 {
    use super::flow::{FlowWork, Loads};
    let active = p.assignable_uavs().to_vec();
    let m = p.n_targets();
    let marginal: Vec<f64> =
        (0..=active.len()).map(|k| if k == 0 { 0.0 } else { g(k + 1) - g(k) }).collect();
    let mut flow = FlowWork::default();
    let mut out = vec![0; active.len()];
    let mut best = f64::INFINITY;
    for mask in 1u32..(1 << m) {
        let set: Vec<usize> = (0..m).filter(|&j| mask >> j & 1 == 1).collect();
        let loads = Loads::Convex { marginal: &marginal };
        if set.len() <= active.len() && flow.solve(p.cost_matrix(), m, &active, &set, loads, &mut out) {
            let mut t = vec![None; p.n_uavs()];
            for (q, &i) in active.iter().enumerate() {
                t[i] = Some(out[q]);
            }
            best = best.min(objective(p, &t).unwrap());
        }
    }
    best
}

/// Beyond brute force's reach: the optimum equals exhaustion over all 2^M target sets, at
/// N up to 40 (the hard regime N ≈ M … 4M), both force readings, some pairs unreachable.
#[test]
fn exact_matches_set_exhaustion_on_larger_instances() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x1a6_2a49);
    for k in 0..24 {
        let n = rng.random_range(8..=40);
        let m = rng.random_range(5..=10);
        let force_over = if k % 2 == 0 { ForceOver::Assigned } else { ForceOver::All };
        let p_unreach = [0.0, 0.1, 0.3][k % 3];
        let p = random_problem(&mut rng, n, m, force_over, p_unreach, k % 4 == 3);
        let a = solve_exact(&p).unwrap();
        let reference = optimum_over_sets(&p);
        assert!(
            a.objective <= tie_threshold(reference) && reference <= tie_threshold(a.objective),
            "instance {k} (N={n}, M={m}): exact {} vs sets {reference}",
            a.objective
        );
        // Repeatable bit for bit, and the stats variant returns the same assignment.
        assert_eq!(solve_exact(&p).unwrap(), a);
        let (b, stats) = exact::solve_exact_with_stats(&p).unwrap();
        assert_eq!(a, b);
        assert!(stats.nodes >= 1 && stats.tied_sets >= 1, "{stats:?}");
    }
}

/// Any multipliers give a lower bound: on every node (targets in / out / free) of small
/// instances, `L(λ)` never exceeds the best objective of the assignments consistent with it.
#[test]
fn lagrangian_bound_is_valid_for_any_multipliers() {
    let mut rng = ChaCha8Rng::seed_from_u64(0xb0_0d);
    for k in 0..150 {
        let n = rng.random_range(1..=6);
        let m = rng.random_range(1..=4);
        let force_over = if k % 2 == 0 { ForceOver::Assigned } else { ForceOver::All };
        let p = random_problem(&mut rng, n, m, force_over, [0.0, 0.3][k % 2], k % 3 == 0);
        let na = p.assignable_uavs().len();
        if na == 0 {
            continue;
        }
        // Best objective per used-target set (bitmask), by enumeration.
        let mut best_by_set = vec![f64::INFINITY; 1 << m];
        let active = p.assignable_uavs().to_vec();
        let mut digit = vec![0usize; na];
        loop {
            let mut t = vec![None; n];
            let mut mask = 0usize;
            for (q, &i) in active.iter().enumerate() {
                let j = p.reach(i)[digit[q]];
                t[i] = Some(j);
                mask |= 1 << j;
            }
            let f = objective(&p, &t).unwrap();
            best_by_set[mask] = best_by_set[mask].min(f);
            let mut q = na;
            loop {
                if q == 0 {
                    break;
                }
                q -= 1;
                digit[q] += 1;
                if digit[q] < p.reach(active[q]).len() {
                    break;
                }
                digit[q] = 0;
            }
            if digit.iter().all(|&d| d == 0) {
                break;
            }
        }
        for trial in 0..6 {
            let status: Vec<u8> = (0..m).map(|_| rng.random_range(0..3u8)).collect();
            let lam: Vec<f64> = (0..na)
                .map(|_| if trial == 0 { 0.0 } else { rng.random_range(-1.5..3.5) })
                .collect();
            let consistent = (1..1usize << m)
                .filter(|&s| (0..m).all(|j| match status[j] {
                    1 => s >> j & 1 == 1,
                    2 => s >> j & 1 == 0,
                    _ => true,
                }))
                .map(|s| best_by_set[s])
                .fold(f64::INFINITY, f64::min);
            let l = exact::lagrangian_bound(&p, &status, &lam);
            assert!(
                l <= consistent + 1e-9,
                "instance {k}: L = {l} > {consistent} for status {status:?}, λ {lam:?}"
            );
        }
    }
}

/// The root heuristics' incumbent is a feasible assignment, evaluated correctly, never below
/// the proven optimum.
#[test]
fn root_incumbent_is_feasible_and_not_below_the_optimum() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x1c0b);
    for k in 0..60 {
        let n = rng.random_range(1..=30);
        let m = rng.random_range(1..=8);
        let force_over = if k % 2 == 0 { ForceOver::Assigned } else { ForceOver::All };
        let p = random_problem(&mut rng, n, m, force_over, [0.0, 0.2][k % 2], k % 3 == 0);
        let best = solve_exact(&p).unwrap();
        match exact::root_incumbent(&p) {
            Some((t, f)) => {
                assert_eq!(objective(&p, &t).unwrap(), f, "instance {k}");
                for &i in p.assignable_uavs() {
                    assert!(t[i].is_some(), "instance {k}: UAV {i} left out");
                }
                assert!(f >= best.objective - 1e-12 * best.objective.abs().max(1.0), "instance {k}");
            }
            None => assert!(p.assignable_uavs().is_empty()),
        }
    }
}

proptest::proptest! {
    #![proptest_config(proptest::test_runner::Config {
        cases: 160,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x9a77),
        failure_persistence: None,
        .. proptest::test_runner::Config::default()
    })]

    /// The fast table (flow-bounded rows, relaxed optima taken as leaves) equals the brute-force
    /// table row for row: same patterns, same lexicographically smallest assignments, same
    /// objectives, on random small instances with ties (grid costs), unreachable pairs and both
    /// force readings; and a budgeted table without pressure is the same table, complete.
    #[test]
    fn pattern_table_equals_brute(seed in proptest::prelude::any::<u64>(), n in 1usize..=7, m in 1usize..=5, kind in 0u8..6) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let force_over = if kind % 2 == 0 { ForceOver::Assigned } else { ForceOver::All };
        let p_unreach = [0.0, 0.25, 0.5][(kind / 2) as usize % 3];
        let p = random_problem(&mut rng, n, m, force_over, p_unreach, kind >= 3);
        let fast = pattern_table(&p).unwrap();
        let slow = pattern_table_brute(&p, BRUTE_FORCE_LIMIT).unwrap();
        proptest::prop_assert_eq!(&fast, &slow);
        let t = pattern_table_within(&p, &TableOptions::default());
        proptest::prop_assert_eq!(&t.rows, &slow);
        proptest::prop_assert_eq!(t.missing, 0);
        proptest::prop_assert!(t.reason.is_none() && t.not_computed.is_empty());
    }
}

/// A zero budget computes no row and lists every candidate as not computed, in table order,
/// with the reason; the count is the number of candidates.
#[test]
fn zero_budget_lists_every_pattern_as_missing() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x0b0d);
    let p = random_problem(&mut rng, 8, 5, ForceOver::Assigned, 0.0, false);
    let opts = TableOptions { budget: Some(std::time::Duration::ZERO), list_limit: 1000 };
    let t = pattern_table_within(&p, &opts);
    assert!(t.rows.is_empty());
    assert_eq!(t.candidates, 18);
    assert_eq!(t.missing, 18);
    let mut all = Vec::new();
    for_each_pattern(&p, |pat| all.push(pat.to_vec()));
    assert_eq!(t.not_computed, all);
    assert_eq!(t.reason.as_deref(), Some("time budget of 0 s exhausted"));
    let m = t.missing_patterns().unwrap();
    assert_eq!((m.count, m.not_computed.len()), (18, 18));
}

/// 100 UAVs over 100 targets: 190,569,292 candidate patterns. A budgeted table stops near its
/// budget, lists at most the list limit and counts the rest; nothing is sized from the count.
/// Its computed rows are those of single-row queries.
#[test]
fn huge_table_is_bounded_by_its_budget() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x100);
    let p = random_problem(&mut rng, 100, 100, ForceOver::Assigned, 0.0, false);
    assert_eq!(pattern_count(&p), 190_569_292);
    let opts = TableOptions { budget: Some(std::time::Duration::from_millis(300)), list_limit: 500 };
    let clock = std::time::Instant::now();
    let t = pattern_table_within(&p, &opts);
    // Generous: a chunk of rows may finish its current search step past the deadline.
    assert!(clock.elapsed().as_secs_f64() < 10.0, "{:?}", clock.elapsed());
    assert_eq!(t.candidates, 190_569_292);
    assert_eq!(t.not_computed.len(), 500);
    assert_eq!(t.missing + t.rows.len() as u128, t.candidates);
    assert!(t.reason.as_deref().is_some_and(|r| r.contains("time budget")));
    for r in t.rows.iter().take(3) {
        assert_eq!(pattern_best(&p, &r.pattern).unwrap().as_ref(), Some(r));
    }
}
