//! Batch runs with attrition (issue 12): `cargo bench --bench batch`.
//!
//! The paper mission with `kappa = 3e5` (about 1.2 losses per run, see README "Monte Carlo
//! missions with attrition") under each policy, and a generated mission (10,000 threats, 50
//! UAVs, 10 targets, seed 1, the same kappa). Each iteration is 64 consecutive runs of a
//! prepared [`Batch`] (preparation, the t = 0 plan and the lossless baseline, is outside the
//! timed loop); `uavcoop bench batch` prints the same as runs per second.

use uavcoop::batch::{Batch, BatchSpec, Policy};
use uavcoop::scenario::{Format, Scenario, load_str};

fn main() {
    divan::main();
}

/// Runs per iteration.
const CHUNK: u64 = 64;

fn paper() -> Scenario {
    let mut s = load_str(include_str!("../scenarios/paper.toml"), Format::Toml).expect("paper mission");
    s.attrition = Some(uavcoop::scenario::Attrition { kappa: 3e5, p_kill: 1.0, seed: 0 });
    s
}

fn batch(s: &Scenario, policy: Policy, runs: u64) -> Batch {
    Batch::new(s, BatchSpec { runs, seed: 1, policies: vec![policy], sweeps: Vec::new() }).expect("batch")
}

#[divan::bench(args = ["eq3", "nearest", "spread"])]
fn paper_64_runs(b: divan::Bencher, policy: &str) {
    let bt = batch(&paper(), policy.parse().expect("policy"), 100 * CHUNK);
    let mut at = 0;
    b.bench_local(|| {
        let r = bt.run_range(at..at + CHUNK).expect("runs");
        at = (at + CHUNK) % bt.len();
        r
    });
}

#[divan::bench(sample_count = 5, sample_size = 1)]
fn generated_10k_threats_50_uavs_8_runs(b: divan::Bencher) {
    // As `uavcoop bench`'s generated scenarios: a square region, mean threat spacing 300 m.
    let side = 300.0 * (10_000f64).sqrt();
    let p = uavcoop::generate::GenerateParams {
        uavs: 50,
        targets: 10,
        threats: 10_000,
        seed: 1,
        size: uavcoop::geom::Vec2::new(side, side),
        ..Default::default()
    };
    let mut s = uavcoop::generate::generate(&p).expect("generated mission");
    s.attrition = Some(uavcoop::scenario::Attrition { kappa: 3e5, p_kill: 1.0, seed: 0 });
    let bt = batch(&s, Policy::Eq3, 1000);
    let mut at = 0;
    b.bench_local(|| {
        let r = bt.run_range(at..at + 8).expect("runs");
        at += 8;
        r
    });
}
