//! `uavcoop bench quality`: how flyable the trajectories of both modes are (issue 9's table), on
//! the paper mission and generated scenarios of 20–2,000 threats with `r_min` from 100 to 400 m.

use uavcoop::assignment::Solver;
use uavcoop::decide::{Route, plan_mission};
use uavcoop::generate::{GenerateParams, generate};
use uavcoop::geom::Vec2;
use uavcoop::scenario::{Scenario, TrajectoryMode};
use uavcoop::trajectory::pull;

/// Per route: length over the pulled polyline, over the waypoint polyline, full loops, length
/// outside the region (m), length in foreign no-fly triangles (m).
struct Row {
    pulled: f64,
    polyline: f64,
    loops: usize,
    outside: f64,
    no_fly: f64,
}

fn rows(s: &Scenario, routes: &[Route]) -> Vec<Row> {
    routes
        .iter()
        .map(|r| {
            let u = &s.uavs[r.uav];
            let portals: Vec<_> = r.waypoints.iter().map(|w| uavcoop::trajectory::Portal { edge: w.edge, window: w.window, midpoint: w.midpoint }).collect();
            let pulled = pull(u.position, &portals, s.targets[r.target].position).length;
            let len = r.trajectory.length();
            Row {
                pulled: if pulled > 0.0 { len / pulled } else { 1.0 },
                polyline: r.quality.polyline_ratio,
                loops: r.trajectory.full_loops(),
                outside: r.keep_out.outside_region_length,
                no_fly: r.keep_out.no_fly_length,
            }
        })
        .collect()
}

fn pct(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// The scenarios of the survey: the paper mission, then `n` generated ones.
pub fn scenarios(paper: &Scenario, n: usize, uavs: usize) -> anyhow::Result<Vec<Scenario>> {
    let mut out = vec![paper.clone()];
    for k in 0..n {
        // Threat counts log-spaced from 20 to 2,000, turn radii cycling 100–400 m.
        let f = if n > 1 { k as f64 / (n - 1) as f64 } else { 0.0 };
        let threats = (20.0 * 100f64.powf(f)).round() as usize;
        let mut s = generate(&GenerateParams { uavs, targets: 4, threats, seed: 1000 + k as u64, size: Vec2::new(8000.0, 6000.0), ..GenerateParams::default() })?;
        let r_min = [100.0, 200.0, 300.0, 400.0][k % 4];
        for u in &mut s.uavs {
            u.min_turn_radius = r_min;
        }
        out.push(s);
    }
    Ok(out)
}

/// Print the quality table of both modes over the survey's scenarios.
pub fn quality(paper: &Scenario, n: usize, uavs: usize) -> anyhow::Result<()> {
    let all = scenarios(paper, n, uavs)?;
    println!("quality: the paper mission and {n} generated scenarios (20-2,000 threats, r_min 100-400 m, {uavs} UAVs, 4 targets), both modes");
    for mode in [TrajectoryMode::Corridor, TrajectoryMode::Paper] {
        let mut rs = Vec::new();
        let mut secs = 0.0;
        let legs0 = uavcoop::trajectory::corridor::LEGS_EVALUATED.load(std::sync::atomic::Ordering::Relaxed);
        for s in &all {
            let mut s = s.clone();
            s.planner.trajectory = mode;
            let plan = plan_mission(&s, Solver::Exact)?;
            secs += plan.timings.trajectories;
            rs.extend(rows(&s, &plan.decision.routes));
        }
        let n = rs.len();
        let legs = uavcoop::trajectory::corridor::LEGS_EVALUATED.load(std::sync::atomic::Ordering::Relaxed) - legs0;
        let mut pulled: Vec<f64> = rs.iter().map(|r| r.pulled).collect();
        let mut poly: Vec<f64> = rs.iter().map(|r| r.polyline).collect();
        let mut loops: Vec<f64> = rs.iter().map(|r| r.loops as f64).collect();
        let mut outside: Vec<f64> = rs.iter().map(|r| r.outside).collect();
        let looping = rs.iter().filter(|r| r.loops > 0).count();
        let leaving = rs.iter().filter(|r| r.outside > 1e-6).count();
        let no_fly = rs.iter().filter(|r| r.no_fly > 1e-6).count();
        println!("\n{} mode: {n} routes, trajectories {:.1} ms in all, {legs} Dubins legs evaluated ({:.0} per route)", mode.as_str(), 1e3 * secs, legs as f64 / n as f64);
        println!("  {:<34} {:>9} {:>9} {:>9}", "", "median", "p95", "max");
        println!("  {:<34} {:>9.4} {:>9.4} {:>9.4}", "trajectory / pulled polyline", pct(&mut pulled, 0.5), pct(&mut pulled, 0.95), pct(&mut pulled, 1.0));
        println!("  {:<34} {:>9.4} {:>9.4} {:>9.4}", "trajectory / waypoint polyline", pct(&mut poly, 0.5), pct(&mut poly, 0.95), pct(&mut poly, 1.0));
        println!("  {:<34} {:>9.0} {:>9.0} {:>9.0}", "full loops per route", pct(&mut loops, 0.5), pct(&mut loops, 0.95), pct(&mut loops, 1.0));
        println!("  {:<34} {:>9.1} {:>9.1} {:>9.1}", "length outside the region (m)", pct(&mut outside, 0.5), pct(&mut outside, 0.95), pct(&mut outside, 1.0));
        println!("  routes with a full loop: {looping} of {n}; leaving the region: {leaving}; entering a foreign no-fly triangle: {no_fly}");
    }
    Ok(())
}
