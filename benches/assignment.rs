//! Assignment solvers (SPEC §4): `cargo bench --bench assignment`.
//!
//! Instances: `mu_threat`, `mu_length` uniform in [0, 1] from a fixed-seed ChaCha8 stream,
//! `alpha = beta = 1`, every pair reachable, ForceOver::Assigned unless named.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use uavcoop::assignment::{
    PairCost, Problem, pattern_count, pattern_table, solve_brute, solve_exact,
};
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

/// At N = 100, M = 10 the table has 6 292 069 candidate patterns: only their count is
/// computed (the table itself is refused, see `assignment::patterns`).
#[divan::bench]
fn pattern_count_n100_m10(b: divan::Bencher) {
    let p = random(100, 10, 1, ForceOver::Assigned);
    b.bench(|| pattern_count(divan::black_box(&p)));
}
