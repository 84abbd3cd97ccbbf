//! Corridor mode: the pulled polyline against brute force, and the trajectory's invariants on
//! random corridors and random scenarios.

use super::*;
use crate::trajectory::{TrajectoryError, check_pieces};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use std::f64::consts::PI;

fn config(cases: u32, seed: u64) -> Config {
    Config { cases, rng_seed: RngSeed::Fixed(seed), failure_persistence: None, ..Config::default() }
}

/// A random channel: portals `(L_i, R_i)` across a wandering strip, consecutive ones in a convex
/// quadrilateral, with windows shrunk at "threat" ends; the start before the first, the target
/// after the last.
fn channel() -> impl Strategy<Value = (Vec2, Vec<Portal>, Vec2)> {
    (1usize..7, proptest::collection::vec((-1.0..1.0f64, 0.3..1.0f64, 0.3..1.0f64, 0.0..0.45f64, 0.0..0.45f64), 7), -1.0..1.0f64, -1.0..1.0f64)
        .prop_map(|(k, raw, s, t)| {
            let dx = 300.0;
            let portals: Vec<Portal> = raw[..k]
                .iter()
                .enumerate()
                .map(|(i, &(c, up, down, m0, m1))| {
                    let x = (i as f64 + 1.0) * dx;
                    let centre = 250.0 * c;
                    let a = Vec2::new(x + 40.0 * c, centre + 400.0 * up);
                    let b = Vec2::new(x - 40.0 * c, centre - 400.0 * down);
                    let len = a.dist(b);
                    let u = (b - a) * (1.0 / len);
                    let window = [a + u * (m0 * len), b - u * (m1 * len)];
                    Portal { edge: [a, b], window, midpoint: a.midpoint(b) }
                })
                .collect();
            let start = Vec2::new(0.0, 300.0 * s);
            let target = Vec2::new((k as f64 + 1.0) * dx, 300.0 * t);
            (start, portals, target)
        })
}

/// Shortest polyline through the windows by exhaustive search over a grid of window points and a
/// local refinement: an upper bound of the optimum, within `slack` (m) of it.
fn brute_pull(start: Vec2, portals: &[Portal], target: Vec2) -> (f64, f64) {
    let k = portals.len();
    let steps = match k {
        1 => 2000,
        2 => 300,
        3 => 60,
        _ => 14,
    };
    let point = |w: usize, t: f64| window_point(&portals[w], t);
    let length = |ts: &[f64]| {
        let mut p = start;
        let mut l = 0.0;
        for (w, &t) in ts.iter().enumerate() {
            let q = point(w, t);
            l += p.dist(q);
            p = q;
        }
        l + p.dist(target)
    };
    let mut best = f64::INFINITY;
    let mut best_ts = vec![0.0; k];
    let mut idx = vec![0usize; k];
    loop {
        let ts: Vec<f64> = idx.iter().map(|&i| i as f64 / steps as f64).collect();
        let l = length(&ts);
        if l < best {
            best = l;
            best_ts = ts;
        }
        let mut d = 0;
        while d < k {
            idx[d] += 1;
            if idx[d] <= steps {
                break;
            }
            idx[d] = 0;
            d += 1;
        }
        if d == k {
            break;
        }
    }
    // Refinement: coordinate descent with shrinking steps (never worse than the grid).
    let mut h = 1.0 / steps as f64;
    for _ in 0..60 {
        for w in 0..k {
            for dir in [-1.0, 1.0] {
                let mut ts = best_ts.clone();
                ts[w] = (ts[w] + dir * h).clamp(0.0, 1.0);
                let l = length(&ts);
                if l < best {
                    best = l;
                    best_ts = ts;
                }
            }
        }
        h *= 0.7;
    }
    // A grid step moves a point by at most |window| / steps: the optimum is within this.
    let slack: f64 = portals.iter().map(|p| 2.0 * p.window[0].dist(p.window[1]) / steps as f64).sum();
    (best, slack)
}

/// Every window is crossed, in order, by an exact segment–curve crossing test on the pieces
/// (independent of the recorded waypoints); returns the arc lengths of the crossings.
fn crossings_in_order(t: &Trajectory, portals: &[Portal]) -> Result<Vec<f64>, String> {
    let pieces = t.pieces();
    let mut out = Vec::new();
    let (mut k, mut s, mut offset) = (0usize, 0.0f64, 0.0f64);
    for (w, p) in portals.iter().enumerate() {
        let ends: Vec<Vec2> = pieces.iter().map(|p| p.end().position).collect();
        let boxes: Vec<[f64; 4]> = pieces.iter().map(piece_box).collect();
        let found = first_window_crossing(pieces, &ends, &boxes, (k, s), p.window)
            .ok_or_else(|| format!("window {w} not crossed after piece {k} s {s}"))?;
        offset += pieces[k..found.0].iter().map(|p| p.length).sum::<f64>();
        k = found.0;
        s = found.1;
        out.push(offset + s);
    }
    Ok(out)
}

fn check_route(start: Pose, portals: &[Portal], target: Vec2, r: f64, c: &CorridorRoute) -> Result<(), TestCaseError> {
    let t = &c.trajectory;
    t.check(r, start, target).map_err(|e: TrajectoryError| TestCaseError::fail(format!("check: {e}")))?;
    check_pieces(t.pieces(), start, target, None, r).map_err(|e| TestCaseError::fail(e.to_string()))?;
    t.check_waypoints(&c.waypoints).map_err(|e| TestCaseError::fail(format!("waypoints: {e}")))?;
    prop_assert_eq!(c.waypoints.len(), portals.len());
    for (w, (wp, p)) in c.waypoints.iter().zip(portals).enumerate() {
        // On the window (distance to the segment).
        let e = p.window[1] - p.window[0];
        let u = if e.norm2() > 0.0 { ((wp.position - p.window[0]).dot(e) / e.norm2()).clamp(0.0, 1.0) } else { 0.0 };
        let d = wp.position.dist(p.window[0] + e * u);
        prop_assert!(d < 1e-6, "waypoint {} is {} m off its window", w, d);
        prop_assert_eq!(wp.window, p.window);
        prop_assert_eq!(wp.edge, p.edge);
    }
    crossings_in_order(t, portals).map_err(TestCaseError::fail)?;
    prop_assert!(t.length() >= c.pulled_length * (1.0 - 1e-12) - 1e-9, "length {} below the pulled polyline {}", t.length(), c.pulled_length);
    Ok(())
}

proptest! {
    #![proptest_config(config(600, 0xc0221d0))]

    /// The pulled polyline passes every window, is never longer than the brute-force optimum and
    /// never shorter than it by more than the grid's slack.
    #[test]
    fn pulled_polyline_is_optimal((start, portals, target) in channel()) {
        prop_assume!(portals.len() <= 4);
        let p = pull(start, &portals, target);
        let (brute, slack) = brute_pull(start, &portals, target);
        prop_assert!(p.length <= brute + 1e-9, "pulled {} longer than brute force {}", p.length, brute);
        prop_assert!(p.length >= brute - slack - 1e-9, "pulled {} below brute force {} - {}", p.length, brute, slack);
        for (w, (&q, portal)) in p.crossings.iter().zip(&portals).enumerate() {
            let e = portal.window[1] - portal.window[0];
            let u = ((q - portal.window[0]).dot(e) / e.norm2()).clamp(0.0, 1.0);
            prop_assert!(q.dist(portal.window[0] + e * u) < 1e-6, "crossing {} off its window", w);
        }
        // Its length is that of the polyline through its crossings.
        let mut l = 0.0;
        let mut a = start;
        for &q in &p.crossings {
            l += a.dist(q);
            a = q;
        }
        l += a.dist(target);
        prop_assert!((l - p.length).abs() < 1e-6 * (1.0 + l), "crossings polyline {} vs {}", l, p.length);
    }

    /// Corridor trajectories on random channels: start at the pose, pass every window in order,
    /// respect r_min, join, end at the target, never shorter than the pulled polyline.
    #[test]
    fn corridor_trajectory_is_valid((start, portals, target) in channel(), psi in -PI..PI, r in 30.0..400.0f64) {
        let pose = Pose::new(start, psi);
        let c = corridor_route(pose, &portals, target, r, &OpenAirspace);
        check_route(pose, &portals, target, r, &c)?;
    }

    /// Whenever the rounded pulled polyline is itself feasible and inside the region, the
    /// corridor trajectory has no keep-out length either.
    #[test]
    fn feasible_fillet_means_no_keep_out((start, portals, target) in channel(), psi in -PI..PI, r in 30.0..400.0f64, margin in 0.0..800.0f64) {
        let pose = Pose::new(start, psi);
        let k = portals.len() as f64;
        let region = RectAirspace { min: Vec2::new(-margin, -700.0 - margin), max: Vec2::new((k + 1.0) * 300.0 + margin, 700.0 + margin) };
        let c = corridor_route(pose, &portals, target, r, &region);
        check_route(pose, &portals, target, r, &c)?;
        if let Some(f) = fillet_chain(pose, &portals, target, r) {
            if region.keep_out_length(f.pieces()) == 0.0 {
                let k = region.keep_out_length(c.trajectory.pieces());
                prop_assert!(k <= KEEP_OUT_EPS, "fillet chain inside, corridor trajectory {} m outside", k);
            }
        }
    }
}

/// A straight corridor gives a straight trajectory when the UAV already points down it.
#[test]
fn straight_corridor_is_a_line() {
    let portals: Vec<Portal> = (1..6)
        .map(|i| {
            let x = 200.0 * i as f64;
            Portal::new([Vec2::new(x, -300.0), Vec2::new(x, 300.0)], [true, true], 50.0)
        })
        .collect();
    let start = Pose::new(Vec2::new(0.0, 0.0), 0.0);
    let c = corridor_route(start, &portals, Vec2::new(1200.0, 0.0), 100.0, &OpenAirspace);
    assert!((c.trajectory.length() - 1200.0).abs() < 1e-9, "{}", c.trajectory.length());
    assert!((c.pulled_length - 1200.0).abs() < 1e-9);
    assert_eq!(c.repaired_stages, 0);
}

/// Windows keep `max(safe_distance, 5 %)` from threat ends and nothing from region corners.
#[test]
fn windows_follow_spec() {
    let p = Portal::new([Vec2::new(0.0, 0.0), Vec2::new(1000.0, 0.0)], [true, false], 20.0);
    assert_eq!(p.window, [Vec2::new(50.0, 0.0), Vec2::new(1000.0, 0.0)]);
    let p = Portal::new([Vec2::new(0.0, 0.0), Vec2::new(1000.0, 0.0)], [true, true], 200.0);
    assert_eq!(p.window, [Vec2::new(200.0, 0.0), Vec2::new(800.0, 0.0)]);
    assert_eq!(p.midpoint, Vec2::new(500.0, 0.0));
}

/// Random scenarios planned in corridor mode: every route passes every window in order and is
/// valid; lengths are never below the pulled polyline.
#[test]
fn generated_scenarios_in_corridor_mode() {
    use crate::assignment::Solver;
    use crate::decide::plan_mission;
    use crate::generate::{GenerateParams, generate};
    let mut routes = 0;
    for seed in 0..16u64 {
        let mut s = generate(&GenerateParams { uavs: 4, targets: 3, threats: 20 + 15 * seed as usize, seed, ..GenerateParams::default() }).unwrap();
        for (i, u) in s.uavs.iter_mut().enumerate() {
            u.min_turn_radius = 100.0 + 60.0 * ((seed as usize + i) % 5) as f64;
        }
        let plan = plan_mission(&s, Solver::Exact).unwrap();
        for r in &plan.decision.routes {
            let u = &s.uavs[r.uav];
            let start = Pose::new(u.position, u.heading);
            let target = s.targets[r.target].position;
            let portals: Vec<Portal> = r.waypoints.iter().map(|w| Portal { edge: w.edge, window: w.window, midpoint: w.midpoint }).collect();
            let c = CorridorRoute { trajectory: r.trajectory.clone(), waypoints: r.waypoints.clone(), pulled_length: r.pulled_length.unwrap(), repaired_stages: 0 };
            check_route(start, &portals, target, u.min_turn_radius, &c).unwrap_or_else(|e| panic!("seed {seed} {}: {e}", u.id));
            routes += 1;
        }
    }
    assert!(routes >= 40, "{routes}");
}
