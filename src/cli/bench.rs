//! `uavcoop bench`: the figures the issues ask for, printed. Timing uses wall clock over repeated
//! runs (median); peak memory is the process's high-water mark (`VmHWM`).

use std::time::Instant;
use uavcoop::field::threat_cost_direct;
use uavcoop::generate::{GenerateParams, generate};
use uavcoop::geom::Vec2;
use uavcoop::plan::{Timings, plan_paths};

/// Mean threat spacing (m) of benchmark scenarios: the region grows with the threat count.
const SPACING: f64 = 300.0;

/// A benchmark scenario: `threats` threats, `uavs` UAVs, `targets` targets, square region sized
/// for a mean threat spacing of [`SPACING`].
pub fn scenario(threats: usize, uavs: usize, targets: usize, seed: u64) -> anyhow::Result<uavcoop::scenario::Scenario> {
    let side = SPACING * (threats.max(1) as f64).sqrt();
    let p = GenerateParams { uavs, targets, threats, popups: 0, seed, size: Vec2::new(side, side), ..GenerateParams::default() };
    Ok(generate(&p)?)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Peak resident memory of this process (MiB), where /proc tells.
pub fn peak_rss_mib() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// `bench plan`: per-stage times of the planning core (triangulation, field, graph, paths).
pub fn plan(threats: usize, uavs: usize, targets: usize, runs: usize, seed: u64) -> anyhow::Result<()> {
    let s = scenario(threats, uavs, targets, seed)?;
    println!(
        "plan: {threats} threats, {uavs} UAVs, {targets} targets, region {:.0} m square, {} threads, {runs} runs (median)",
        s.region.size().x,
        rayon::current_num_threads()
    );
    let mut all: Vec<Timings> = Vec::new();
    let mut graph_nodes = 0;
    let mut edges = 0;
    let mut points = 0;
    for _ in 0..runs {
        let clock = Instant::now();
        let (planner, paths, mut t) = plan_paths(&s)?;
        t.total = clock.elapsed().as_secs_f64();
        graph_nodes = paths.graph.num_nodes();
        edges = paths.graph.edges.len();
        points = paths.graph.num_midpoints() + planner.triangulation.num_triangles();
        all.push(t);
    }
    let m = |f: fn(&Timings) -> f64| median(all.iter().map(f).collect());
    println!("  triangulation {:>9.1} ms", 1e3 * m(|t| t.triangulation));
    println!("  threat field  {:>9.1} ms   (build + {points} evaluations)", 1e3 * m(|t| t.threat_field));
    println!("  graph         {:>9.1} ms   ({graph_nodes} nodes, {edges} edges)", 1e3 * m(|t| t.graph));
    println!("  paths         {:>9.1} ms   ({} searches)", 1e3 * m(|t| t.paths), targets.min(uavs));
    println!("  assignment    {:>9.1} ms", 1e3 * m(|t| t.assignment));
    println!("  trajectories  {:>9.1} ms", 1e3 * m(|t| t.trajectories));
    println!("  total         {:>9.1} ms", 1e3 * m(|t| t.total));
    if let Some(mib) = peak_rss_mib() {
        println!("  peak memory   {mib:>9.1} MiB");
    }
    // Direct summation for comparison: time it on a sample of points and extrapolate.
    let sample: Vec<Vec2> = s.threats.iter().take(200).map(|t| t.position + Vec2::new(7.0, 3.0)).collect();
    let clock = Instant::now();
    let mut acc = 0.0;
    for &q in &sample {
        acc += threat_cost_direct(&s.threats, q);
    }
    let per_point = clock.elapsed().as_secs_f64() / sample.len() as f64;
    std::hint::black_box(acc);
    let direct = per_point * points as f64 / rayon::current_num_threads() as f64;
    println!("  direct-sum field would take {:.1} ms here ({:.1} ns per point-threat term)", 1e3 * direct, 1e9 * per_point / threats.max(1) as f64);
    Ok(())
}
