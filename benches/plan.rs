//! The planning core (SPEC §2–§3) on generated scenarios: triangulation + field + graph + all
//! pair paths. `cargo bench --bench plan`; the per-stage split is `uavcoop bench plan`.

use uavcoop::generate::{GenerateParams, generate};
use uavcoop::geom::Vec2;
use uavcoop::plan::{Planner, plan_paths};
use uavcoop::scenario::Scenario;

fn main() {
    divan::main();
}

fn scenario(threats: usize) -> Scenario {
    let side = 300.0 * (threats as f64).sqrt();
    generate(&GenerateParams { uavs: 100, targets: 10, threats, popups: 0, seed: 1, size: Vec2::new(side, side), ..GenerateParams::default() })
        .expect("valid parameters")
}

/// The whole planning core, 100 UAVs × 10 targets.
#[divan::bench(args = [1_000, 10_000, 100_000], sample_count = 5)]
fn plan_core(b: divan::Bencher, threats: usize) {
    let s = scenario(threats);
    b.bench(|| plan_paths(&s).expect("plans"));
}

/// Triangulation and field build only.
#[divan::bench(args = [10_000, 100_000], sample_count = 5)]
fn triangulate(b: divan::Bencher, threats: usize) {
    let s = scenario(threats);
    b.bench(|| Planner::for_scenario(&s).expect("triangulates"));
}

/// Graph and all 1,000 paths on a built planner.
#[divan::bench(args = [10_000, 100_000], sample_count = 5)]
fn graph_and_paths(b: divan::Bencher, threats: usize) {
    let s = scenario(threats);
    let starts: Vec<Vec2> = s.uavs.iter().map(|u| u.position).collect();
    let goals: Vec<Vec2> = s.targets.iter().map(|t| t.position).collect();
    let mut p = Planner::for_scenario(&s).expect("triangulates");
    b.bench_local(|| p.paths(&starts, &goals));
}
