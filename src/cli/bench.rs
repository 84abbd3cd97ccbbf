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

/// `bench trajectory`: segment constructions per second (one core), the share of each
/// construction and the length ratio to the Dubins optimum, on the optimal paths of every
/// UAV–target pair of a scenario.
pub fn trajectory(s: &uavcoop::scenario::Scenario) -> anyhow::Result<()> {
    use uavcoop::geom::Pose;
    use uavcoop::trajectory::{
        Construction, dubins_shortest, dubins_to_point, segment_to_point, segment_to_pose, waypoint_headings,
    };
    let (planner, set, _) = plan_paths(s)?;
    let tri = &planner.triangulation;
    let g = &set.graph;
    // Every pair's segments: (from pose, to pose or point, r_min).
    let mut to_pose: Vec<(Pose, Pose, f64)> = Vec::new();
    let mut to_point: Vec<(Pose, Vec2, f64)> = Vec::new();
    for (i, u) in s.uavs.iter().enumerate() {
        for (j, t) in s.targets.iter().enumerate() {
            let Some(p) = set.path(i, j) else { continue };
            let marks: Vec<(Vec2, [Vec2; 2])> = p
                .waypoints
                .iter()
                .map(|&w| {
                    let [a, b] = tri.edge(g.midpoint_edge(w));
                    (g.positions[w as usize], [tri.vertex(a), tri.vertex(b)])
                })
                .collect();
            let wps = waypoint_headings(&marks, t.position);
            let mut a = Pose::new(u.position, u.heading);
            for w in &wps {
                to_pose.push((a, w.pose(), u.min_turn_radius));
                a = w.pose();
            }
            to_point.push((a, t.position, u.min_turn_radius));
        }
    }
    let n = to_pose.len() + to_point.len();
    // Throughput: every segment built once per round, on this thread only.
    let rounds = (2_000_000 / n.max(1)).clamp(1, 1000);
    let clock = Instant::now();
    let mut acc = 0.0;
    for _ in 0..rounds {
        for &(a, b, r) in &to_pose {
            acc += segment_to_pose(a, b, r).length();
        }
        for &(a, b, r) in &to_point {
            acc += segment_to_point(a, b, r).length();
        }
    }
    std::hint::black_box(acc);
    let rate = (rounds * n) as f64 / clock.elapsed().as_secs_f64();

    let (mut eq78, mut eq9, mut dub, mut eq6, mut dub_last) = (0usize, 0usize, 0usize, 0usize, 0usize);
    let mut ratios: Vec<f64> = Vec::with_capacity(n);
    for &(a, b, r) in &to_pose {
        let seg = segment_to_pose(a, b, r);
        match seg.construction {
            Construction::Eq7 | Construction::Eq8 => eq78 += 1,
            Construction::Eq9 => eq9 += 1,
            _ => dub += 1,
        }
        let d = dubins_shortest(a, b, r).length();
        ratios.push(if d > 0.0 { seg.length() / d } else { 1.0 });
    }
    let mut last_ratios: Vec<f64> = Vec::with_capacity(to_point.len());
    for &(a, b, r) in &to_point {
        let seg = segment_to_point(a, b, r);
        match seg.construction {
            Construction::Eq6 => eq6 += 1,
            _ => dub_last += 1,
        }
        let d = dubins_to_point(a, b, r).length();
        last_ratios.push(if d > 0.0 { seg.length() / d } else { 1.0 });
    }
    let pct = |k: usize, of: usize| 100.0 * k as f64 / of.max(1) as f64;
    let stats = |v: &mut Vec<f64>| -> (f64, f64) {
        v.sort_by(f64::total_cmp);
        if v.is_empty() { (1.0, 1.0) } else { (v[v.len() / 2], v[v.len() - 1]) }
    };
    let (med, max) = stats(&mut ratios);
    let (lmed, lmax) = stats(&mut last_ratios);
    println!(
        "trajectory: {} ({} threats, {} UAVs, {} targets): {} segments of {} pair paths",
        s.name,
        s.threats.len(),
        s.uavs.len(),
        s.targets.len(),
        n,
        to_point.len()
    );
    println!("  constructions per second, one core: {:.2} M", rate / 1e6);
    println!(
        "  segments to a waypoint pose ({}): Eq. 7/8 {:.1} %, Eq. 9 {:.1} %, Dubins {:.1} %; length / Dubins optimum median {:.4}, max {:.4}",
        to_pose.len(),
        pct(eq78, to_pose.len()),
        pct(eq9, to_pose.len()),
        pct(dub, to_pose.len()),
        med,
        max
    );
    println!(
        "  last segments ({}): Eq. 6 {:.1} %, Dubins {:.1} %; length / free-heading Dubins optimum median {:.4}, max {:.4}",
        to_point.len(),
        pct(eq6, to_point.len()),
        pct(dub_last, to_point.len()),
        lmed,
        lmax
    );
    Ok(())
}

/// `bench assign`: exact against brute force on cost matrices of real plans.
pub fn assign(threats: usize, sizes: &[(usize, usize)], seed: u64, table: &uavcoop::assignment::TableOptions) -> anyhow::Result<()> {
    use uavcoop::assignment::{BRUTE_FORCE_LIMIT, PairCost, Problem, brute_force_size, pattern_table_within, solve_brute, solve_exact};
    for &(n, m) in sizes {
        let s = scenario(threats, n, m, seed)?;
        let (_, set, _) = plan_paths(&s)?;
        let c = &set.costs;
        let pairs: Vec<Option<PairCost>> =
            c.mu_threat.iter().zip(&c.mu_length).map(|(t, l)| Some(PairCost { mu_threat: (*t)?, mu_length: (*l)? })).collect();
        let p = Problem::new(n, m, pairs, s.weights.alpha, s.weights.beta, s.planner.force_over)?;
        let time = |f: &mut dyn FnMut()| {
            let mut runs = Vec::new();
            let total = Instant::now();
            while runs.len() < 3 || (total.elapsed().as_secs_f64() < 0.5 && runs.len() < 1000) {
                let c = Instant::now();
                f();
                runs.push(c.elapsed().as_secs_f64());
            }
            median(runs)
        };
        let exact = time(&mut || {
            std::hint::black_box(solve_exact(&p).expect("solves"));
        });
        let size = brute_force_size(&p);
        let mut line = format!("assign N={n:<4} M={m:<3} exact {:>10.3} ms", 1e3 * exact);
        if size <= BRUTE_FORCE_LIMIT as u128 && size <= 5_000_000 {
            let brute = time(&mut || {
                std::hint::black_box(solve_brute(&p, BRUTE_FORCE_LIMIT).expect("solves"));
            });
            let same = solve_brute(&p, BRUTE_FORCE_LIMIT)?.targets == solve_exact(&p)?.targets;
            line += &format!("   brute ({size} assignments) {:>10.3} ms   brute/exact {:>8.0}x   same: {same}", 1e3 * brute, brute / exact);
        }
        let clock = Instant::now();
        let t = pattern_table_within(&p, table);
        let ms = 1e3 * clock.elapsed().as_secs_f64();
        line += &format!("   pattern table {ms:.1} ms: {} of {} candidate patterns done", t.candidates - t.missing, t.candidates);
        if t.missing > 0 {
            line += &format!(" ({} rows; {} not computed: {})", t.rows.len(), t.missing, t.reason.as_deref().unwrap_or(""));
        } else {
            line += &format!(" ({} rows)", t.rows.len());
        }
        println!("{line}");
    }
    Ok(())
}
