//! Assignment solvers (SPEC §4): `cargo bench --bench assignment`.
//!
//! Two kinds of instances:
//! - random: `mu_threat`, `mu_length` uniform in [0, 1] from a fixed-seed ChaCha8 stream,
//!   `alpha = beta = 1`, every pair reachable, ForceOver::Assigned unless named;
//! - real (`real_*`): the cost matrix of planned paths, as `uavcoop bench assign` builds it: a
//!   generated scenario (1000 threats, region sized for 300 m mean spacing, seed 1), every
//!   UAV–target path planned, `Problem` from `mu_threat`/`mu_length` with the scenario's
//!   weights and force reading. Planning happens once per case, outside the timed loop.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use uavcoop::assignment::{
    PairCost, Problem, TableOptions, pattern_best, pattern_count, pattern_table, pattern_table_within, solve_brute,
    solve_exact,
};
use uavcoop::generate::{GenerateParams, generate};
use uavcoop::geom::Vec2;
use uavcoop::plan::plan_paths;
use uavcoop::scenario::ForceOver;

fn main() {
    divan::main();
}

fn random(n: usize, m: usize, seed: u64, force_over: ForceOver) -> Problem {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let costs = (0..n * m)
        .map(|_| Some(PairCost { mu_threat: rng.random(), mu_length: rng.random() }))
        .collect();
    Problem::new(n, m, costs, 1.0, 1.0, force_over).expect("valid random problem")
}

#[divan::bench]
fn exact_n100_m10_assigned(b: divan::Bencher) {
    let p = random(100, 10, 1, ForceOver::Assigned);
    b.bench(|| solve_exact(divan::black_box(&p)));
}

#[divan::bench]
fn exact_n100_m10_all(b: divan::Bencher) {
    let p = random(100, 10, 1, ForceOver::All);
    b.bench(|| solve_exact(divan::black_box(&p)));
}

#[divan::bench]
fn exact_n10_m4(b: divan::Bencher) {
    let p = random(10, 4, 1, ForceOver::Assigned);
    b.bench(|| solve_exact(divan::black_box(&p)));
}

#[divan::bench(sample_count = 10)]
fn brute_n10_m4(b: divan::Bencher) {
    let p = random(10, 4, 1, ForceOver::Assigned);
    b.bench(|| solve_brute(divan::black_box(&p), u64::MAX));
}

/// Scaling sweep over (N, M), encoded as `N * 1000 + M`; each sample one solve.
#[divan::bench(
    args = [10_010, 10_020, 10_030, 20_020, 30_020, 50_010, 100_020, 200_010, 300_030, 1_000_010],
    sample_count = 5,
    sample_size = 1
)]
fn exact_sweep(b: divan::Bencher, nm: usize) {
    let p = random(nm / 1000, nm % 1000, 1, ForceOver::Assigned);
    b.bench(|| solve_exact(divan::black_box(&p)));
}

/// The full pattern table where it is practical, (N, M) as `N * 1000 + M`, with p(N, ≤ M)
/// candidate patterns: (8, 5): 18, (12, 6): 58, (20, 6): 282.
#[divan::bench(args = [8_005, 12_006, 20_006], sample_count = 5, sample_size = 1)]
fn pattern_table_small(b: divan::Bencher, nm: usize) {
    let p = random(nm / 1000, nm % 1000, 1, ForceOver::Assigned);
    b.bench(|| pattern_table(divan::black_box(&p)));
}

/// N UAVs over N targets on real costs (issue 14: 16 × 16 took more than 60 s): the optimum,
/// and the pattern table under the default 5 s budget (how many rows it completes is printed
/// by `uavcoop bench assign`; 30 × 30 has 5 604 candidate patterns, 100 × 100 190 million).
#[divan::bench(args = [16, 30, 50, 100], sample_count = 3, sample_size = 1)]
fn real_square_optimum(b: divan::Bencher, n: usize) {
    let p = real(n, n);
    b.bench(|| solve_exact(divan::black_box(&p)));
}

/// See [`real_square_optimum`]: the table within its default budget.
#[divan::bench(args = [16, 30, 50, 100], sample_count = 2, sample_size = 1)]
fn real_square_table_budgeted(b: divan::Bencher, n: usize) {
    let p = real(n, n);
    b.bench(|| pattern_table_within(divan::black_box(&p), &TableOptions::default()));
}

/// At N = 100, M = 10 the table has 6 292 069 candidate patterns: only their count is
/// computed here (the table itself runs under a budget, see `assignment::patterns`).
#[divan::bench]
fn pattern_count_n100_m10(b: divan::Bencher) {
    let p = random(100, 10, 1, ForceOver::Assigned);
    b.bench(|| pattern_count(divan::black_box(&p)));
}

/// The assignment problem of a generated scenario's planned paths (see the module docs).
fn real(n: usize, m: usize) -> Problem {
    let threats = 1000;
    let side = 300.0 * (threats as f64).sqrt();
    let gp = GenerateParams {
        uavs: n,
        targets: m,
        threats,
        popups: 0,
        seed: 1,
        size: Vec2::new(side, side),
        ..GenerateParams::default()
    };
    let s = generate(&gp).expect("valid generated scenario");
    let (_, set, _) = plan_paths(&s).expect("plans");
    let c = &set.costs;
    let pairs = c
        .mu_threat
        .iter()
        .zip(&c.mu_length)
        .map(|(t, l)| Some(PairCost { mu_threat: (*t)?, mu_length: (*l)? }))
        .collect();
    Problem::new(n, m, pairs, s.weights.alpha, s.weights.beta, s.planner.force_over)
        .expect("valid planned problem")
}

/// Exact solves on real cost matrices, (N, M) as `N * 1000 + M`.
#[divan::bench(
    args = [100_010, 200_010, 100_020, 100_030, 30_030, 50_030, 300_030, 1_000_030, 2_000_030],
    sample_count = 5,
    sample_size = 1
)]
fn real_exact(b: divan::Bencher, nm: usize) {
    let p = real(nm / 1000, nm % 1000);
    b.bench(|| solve_exact(divan::black_box(&p)));
}

/// Brute force on a real N = 10, M = 4 matrix (4^10 assignments), against `real_exact_n10_m4`.
#[divan::bench(sample_count = 5, sample_size = 1)]
fn real_brute_n10_m4(b: divan::Bencher) {
    let p = real(10, 4);
    b.bench(|| solve_brute(divan::black_box(&p), u64::MAX));
}

#[divan::bench]
fn real_exact_n10_m4(b: divan::Bencher) {
    let p = real(10, 4);
    b.bench(|| solve_exact(divan::black_box(&p)));
}

/// The hard regime N ≈ M … 3M on random costs at M = 30, and the large-N end.
#[divan::bench(args = [30_030, 50_030, 80_030, 1_000_030], sample_count = 3, sample_size = 1)]
fn exact_m30(b: divan::Bencher, nm: usize) {
    let p = random(nm / 1000, nm % 1000, 1, ForceOver::Assigned);
    b.bench(|| solve_exact(divan::black_box(&p)));
}

/// Single pattern-table rows at N = 100, M = 10 (real costs; the table has 6 292 069
/// candidate patterns). Row cost grows steeply with the number of parts: measured 0.1 ms for
/// `[100]`, 4.0 s for `[27, 27, 20, 14, 9, 2, 1]`, 37 s for 8 parts, 231 s for 9 parts.
#[divan::bench(args = [0, 1, 2], sample_count = 3, sample_size = 1)]
fn real_pattern_row_n100_m10(b: divan::Bencher, which: usize) {
    let p = real(100, 10);
    let pattern: &[usize] = match which {
        0 => &[100],
        1 => &[57, 40, 3],
        _ => &[27, 27, 20, 14, 9, 2, 1],
    };
    b.bench(|| pattern_best(divan::black_box(&p), pattern).expect("valid pattern"));
}
