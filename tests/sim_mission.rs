//! Mission simulation (SPEC §6): the paper scenario, random missions, replans against
//! from-scratch decisions, exact sensor crossings, track continuity, determinism.

use uavcoop::decide::{Agent, Targeting};
use uavcoop::geom::{Vec2, wrap_angle};
use uavcoop::plan::Planner;
use uavcoop::scenario::{Reassign, Scenario, load_file};
use uavcoop::sim::{EndStatus, EventKind, SimOptions, SimResult, simulate};

fn paper() -> Scenario {
    load_file(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/paper.toml"))).unwrap()
}

fn random(seed: u64, popups: usize) -> Scenario {
    let p = uavcoop::generate::GenerateParams { seed, popups, threats: 30, ..Default::default() };
    uavcoop::generate::generate(&p).unwrap()
}

/// Tracks never jump, never turn tighter than r_min, and have increasing times.
fn check_tracks(r: &SimResult) {
    for (i, tr) in r.tracks.iter().enumerate() {
        let u = &r.scenario.uavs[i];
        for w in tr.windows(2) {
            let dt = w[1].t - w[0].t;
            assert!(dt > 0.0, "{}: times not increasing at {}", u.id, w[1].t);
            let d = w[0].pose.position.dist(w[1].pose.position);
            assert!(d <= u.speed * dt + 1e-6, "{}: jump of {d} m in {dt} s at t = {}", u.id, w[1].t);
            let turn = wrap_angle(w[1].pose.heading - w[0].pose.heading).abs();
            // Heading continuity and the turn-rate limit: |dpsi| <= V dt / r_min.
            assert!(turn <= u.speed * dt / u.min_turn_radius + 1e-6, "{}: heading jump {turn} at t = {}", u.id, w[1].t);
        }
    }
}

/// Every replan starts exactly at the recorded poses, and equals a from-scratch decision.
fn check_replans(r: &SimResult) {
    let s = &r.scenario;
    for e in &r.events {
        let EventKind::Replan(rec) = &e.kind else { continue };
        for route in &rec.routes {
            let a = rec.uavs.iter().find(|a| a.uav == route.uav).unwrap();
            assert_eq!(route.trajectory.start(), a.pose, "replanned trajectory starts at the UAV's pose");
            route.trajectory.check(s.uavs[route.uav].min_turn_radius, a.pose, s.targets[route.target].position).unwrap();
        }
        let mut planner = Planner::new(s.region, uavcoop::graph::GraphParams::new(s.weights, &s.planner), &rec.threats).unwrap();
        let agents: Vec<Agent> = rec.uavs.iter().map(|a| Agent { uav: a.uav, pose: a.pose }).collect();
        let keep: Vec<usize> = rec.uavs.iter().map(|a| a.target).collect();
        let d = planner.decide(s, &agents, &rec.targets, Targeting::Keep(&keep)).unwrap();
        assert_eq!(d.unrouted, rec.unrouted, "t = {}", e.t);
        assert_eq!(d.routes.len(), rec.routes.len());
        for (a, b) in d.routes.iter().zip(&rec.routes) {
            assert_eq!((a.uav, a.target), (b.uav, b.target));
            assert_eq!(a.waypoints.len(), b.waypoints.len(), "t = {}: UAV {} waypoints differ", e.t, a.uav);
            for (p, q) in a.waypoints.iter().zip(&b.waypoints) {
                assert!(p.position.dist(q.position) <= 1e-9 && (p.heading - q.heading).abs() <= 1e-9);
            }
            assert!((a.trajectory.length() - b.trajectory.length()).abs() <= 1e-9 * a.trajectory.length().max(1.0));
        }
    }
}

/// Sensor detections happen at the exact crossing: distance = range, and the track was farther
/// before.
fn check_detections(r: &SimResult) {
    let s = &r.scenario;
    for e in &r.events {
        let EventKind::PopupDetected { popup, by: Some(i), by_position, .. } = &e.kind else { continue };
        let c = s.popups[*popup].position;
        let range = s.uavs[*i].sensor_range;
        let d = by_position.unwrap().dist(c);
        if e.t > 0.0 {
            assert!((d - range).abs() <= 1e-6, "detection of popup {popup} at distance {d}, range {range}");
        }
        for sample in r.tracks[*i].iter().filter(|x| x.t < e.t) {
            assert!(sample.pose.position.dist(c) > range - 1e-9, "an earlier sample was within range");
        }
    }
}

fn destroyed_count(r: &SimResult) -> usize {
    r.summary.destroyed.iter().flatten().count()
}

#[test]
fn paper_mission_completes_as_drafted() {
    let r = simulate(&paper(), &SimOptions::default()).unwrap();
    assert_eq!(r.summary.status, EndStatus::Completed, "{:?}", r.summary);
    check_tracks(&r);
    check_replans(&r);
    check_detections(&r);
}

/// The paper scenario with its pop-up moved onto U5's planned route (half way), so that its
/// sensor detects it in flight (SPEC §8).
fn paper_on_route() -> Scenario {
    let mut s = paper();
    let r = simulate(&s, &SimOptions::default()).unwrap();
    let u5 = s.uavs.iter().position(|u| u.id == "U5").unwrap();
    let route = r.initial.decision.routes.iter().find(|r| r.uav == u5).unwrap();
    let p = route.trajectory.pose_at(0.5 * route.trajectory.length()).position;
    s.popups[0].position = Vec2::new((p.x * 10.0).round() / 10.0, (p.y * 10.0).round() / 10.0);
    s.popups[0].time = None;
    s
}

#[test]
fn paper_mission_completes_with_a_detected_popup_and_replan() {
    let r = simulate(&paper_on_route(), &SimOptions::default()).unwrap();
    assert_eq!(r.summary.status, EndStatus::Completed, "{:?}", r.summary);
    assert_eq!(destroyed_count(&r), r.scenario.targets.len());
    assert!(r.events.iter().any(|e| matches!(e.kind, EventKind::PopupDetected { by: Some(_), .. })));
    assert!(r.events.iter().any(|e| matches!(e.kind, EventKind::Replan(_))));
    check_tracks(&r);
    check_replans(&r);
    check_detections(&r);
    assert!(r.summary.exposure.iter().all(|&x| x.is_finite() && x >= 0.0));
    // Flown length is the arc length: at least the straight-line distance to where each ended.
    for (i, tr) in r.tracks.iter().enumerate() {
        let last = tr.last().unwrap();
        assert!(r.summary.flown[i] + 1e-6 >= last.pose.position.dist(r.scenario.uavs[i].position));
        assert!((r.summary.flown[i] - r.scenario.uavs[i].speed * (last.t - tr[0].t)).abs() < 1e-6);
    }
    let json = uavcoop::export::sim::sim_json(&r);
    let v: serde_json::Value = serde_json::from_slice(&json).unwrap();
    for k in ["scenario", "plan", "events", "tracks", "summary"] {
        assert!(v.get(k).is_some(), "sim.json lacks {k}");
    }
    assert!(v["plan"]["routes"].as_array().unwrap().len() == r.initial.decision.routes.len());
    let csv = String::from_utf8(uavcoop::export::csv::tracks_csv(&r)).unwrap();
    assert_eq!(csv.lines().count(), 1 + r.tracks.iter().map(Vec::len).sum::<usize>());
}

#[test]
fn random_missions_run_to_the_end_with_popups_and_reassignments() {
    let mut replans = 0;
    let mut reassigns = 0;
    for seed in 0..6u64 {
        let mut s = random(seed, 4);
        s.simulation.hits_required = 1 + (seed % 2) as u32;
        if seed % 3 == 2 {
            s.simulation.reassign = Reassign::None;
        }
        for u in &mut s.uavs {
            u.sensor_range = u.sensor_range.max(600.0);
        }
        let r = simulate(&s, &SimOptions::default()).unwrap();
        assert!(matches!(r.events.last().unwrap().kind, EventKind::End { .. }));
        match r.summary.status {
            EndStatus::Completed => assert_eq!(destroyed_count(&r), s.targets.len()),
            EndStatus::NoUavFlying => assert!(r.summary.fate.iter().all(|f| *f != uavcoop::sim::UavFate::Flying)),
            EndStatus::TimeLimit => assert!((r.summary.end_time - s.simulation.time_limit).abs() < 1e-9),
        }
        replans += r.events.iter().filter(|e| matches!(e.kind, EventKind::Replan(_))).count();
        reassigns += r.events.iter().filter(|e| matches!(e.kind, EventKind::Reassign { .. })).count();
        check_tracks(&r);
        check_replans(&r);
        check_detections(&r);
        // The incremental replans give what Planner::decide gives.
        let plain = simulate(&s, &SimOptions { incremental: false, ..Default::default() }).unwrap();
        assert_eq!(strip_times(&uavcoop::export::sim::sim_json(&r)), strip_times(&uavcoop::export::sim::sim_json(&plain)));
    }
    assert!(replans >= 3 && reassigns >= 3, "replans {replans}, reassigns {reassigns}");
}

/// sim.json without `timings` and `compute_s` values.
fn strip_times(json: &[u8]) -> String {
    fn strip(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Object(m) => {
                m.remove("timings");
                m.remove("compute_s");
                m.remove("report_s");
                m.values_mut().for_each(strip);
            }
            serde_json::Value::Array(a) => a.iter_mut().for_each(strip),
            _ => {}
        }
    }
    let mut v: serde_json::Value = serde_json::from_slice(json).unwrap();
    strip(&mut v);
    v.to_string()
}

#[test]
fn output_is_identical_whatever_the_thread_count() {
    let s = paper_on_route();
    let run = |threads| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| strip_times(&uavcoop::export::sim::sim_json(&simulate(&s, &SimOptions::default()).unwrap())))
    };
    assert_eq!(run(1), run(2));
}

#[test]
fn a_timed_popup_is_known_at_its_time_and_the_time_limit_ends_the_mission() {
    let mut s = paper();
    for p in &mut s.popups {
        p.time = Some(42.25);
    }
    s.simulation.time_limit = 100.0;
    let r = simulate(&s, &SimOptions::default()).unwrap();
    let det: Vec<f64> =
        r.events.iter().filter(|e| matches!(e.kind, EventKind::PopupDetected { .. })).map(|e| e.t).collect();
    assert_eq!(det, vec![42.25; s.popups.len()]);
    assert_eq!(r.summary.status, EndStatus::TimeLimit);
    // Samples every sample_dt plus the event time.
    let tr = &r.tracks[0];
    assert!(tr.iter().any(|x| x.t == 42.25));
    assert!(tr.iter().any(|x| x.t == 42.0) && tr.iter().any(|x| x.t == 43.0));
    assert_eq!(tr.last().unwrap().t, 100.0);
    let _ = Vec2::ZERO;
}

/// Every decision of a mission routes every flying UAV, and no strike hits a destroyed target.
fn every_uav_routed_no_wasted_strike(r: &SimResult) {
    for e in &r.events {
        match &e.kind {
            EventKind::Replan(rec) | EventKind::Reassign { record: rec, .. } => {
                assert!(rec.unrouted.is_empty(), "t = {}: unrouted {:?}", e.t, rec.unrouted);
                assert_eq!(rec.routes.len(), rec.uavs.len(), "t = {}", e.t);
                assert!(rec.compute_s >= 0.0 && rec.report_s >= 0.0);
            }
            EventKind::Strike { effective, uav, .. } => assert!(*effective, "t = {}: UAV {uav} struck a destroyed target", e.t),
            _ => {}
        }
    }
}

/// SPEC §5.1 is the default: on the paper mission every flying UAV is routed at every replan and
/// reassignment, no strike hits a destroyed target, all four targets fall, and no trajectory
/// leaves the region (as they did in paper mode).
#[test]
fn paper_mission_in_corridor_mode_wastes_no_uav() {
    for s in [paper(), paper_on_route()] {
        assert_eq!(s.planner.trajectory, uavcoop::scenario::TrajectoryMode::Corridor);
        let r = simulate(&s, &SimOptions::default()).unwrap();
        assert_eq!(r.summary.status, EndStatus::Completed, "{:?}", r.summary);
        assert_eq!(destroyed_count(&r), 4);
        assert!(r.events.iter().any(|e| matches!(e.kind, EventKind::Replan(_))));
        every_uav_routed_no_wasted_strike(&r);
        check_tracks(&r);
        check_replans(&r);
        let routes = r.initial.decision.routes.iter().chain(r.events.iter().flat_map(|e| match &e.kind {
            EventKind::Replan(rec) | EventKind::Reassign { record: rec, .. } => rec.routes.as_slice(),
            _ => &[],
        }));
        for route in routes {
            assert!(route.keep_out.outside_region_length <= 1e-9, "{}: {} m outside", route.uav, route.keep_out.outside_region_length);
            assert!(route.keep_out.no_fly_length <= 1e-9);
        }
    }
}

/// The paper's literal mode is kept: the same mission runs to the end with the old constructions.
#[test]
fn paper_mode_is_kept() {
    let mut s = paper();
    s.planner.trajectory = uavcoop::scenario::TrajectoryMode::Paper;
    let r = simulate(&s, &SimOptions::default()).unwrap();
    check_tracks(&r);
    let constructions: Vec<String> =
        r.initial.decision.routes.iter().flat_map(|x| x.trajectory.pieces().iter().map(|p| p.construction.to_string())).collect();
    assert!(constructions.iter().any(|c| c.starts_with("eq")), "{constructions:?}");
    for route in &r.initial.decision.routes {
        for w in &route.waypoints {
            assert_eq!(w.position, w.midpoint, "paper mode crosses at the midpoint");
        }
    }
}

/// SPEC §6, holding: U1 and U2 share TA1; at t = 1 s a ring of pop-ups closes around U1 (every
/// edge near it is then too short to be eligible, so it has no route); U2 destroys TA1 at once.
/// U1 must then loiter (circle at r_min from its pose), never flying on to strike the destroyed
/// target.
#[test]
fn a_uav_without_a_route_loiters_instead_of_striking_a_destroyed_target() {
    let mut text = String::from(
        "[region]\nmin = [0.0, 0.0]\nmax = [4000.0, 3000.0]\n[planner]\nsafe_distance = 150.0\n[simulation]\ntime_limit = 200.0\n\
         [[uav]]\nid = \"U1\"\nposition = [1000.0, 1500.0]\nspeed = 30.0\nmin_turn_radius = 100.0\n\
         [[uav]]\nid = \"U2\"\nposition = [2900.0, 1500.0]\nspeed = 30.0\nmin_turn_radius = 100.0\n\
         [[target]]\nid = \"TA1\"\nposition = [3000.0, 1500.0]\n[[target]]\nid = \"TA2\"\nposition = [3800.0, 300.0]\n",
    );
    text.push_str("[[popup]]\nposition = [1150.000, 1500.000]\ntime = 1.0\n
[[popup]]\nposition = [1127.082, 1570.534]\ntime = 1.0\n
[[popup]]\nposition = [1067.082, 1614.127]\ntime = 1.0\n
[[popup]]\nposition = [992.918, 1614.127]\ntime = 1.0\n
[[popup]]\nposition = [932.918, 1570.534]\ntime = 1.0\n
[[popup]]\nposition = [910.000, 1500.000]\ntime = 1.0\n
[[popup]]\nposition = [932.918, 1429.466]\ntime = 1.0\n
[[popup]]\nposition = [992.918, 1385.873]\ntime = 1.0\n
[[popup]]\nposition = [1067.082, 1385.873]\ntime = 1.0\n
[[popup]]\nposition = [1127.082, 1429.466]\ntime = 1.0\n");
    let s = uavcoop::scenario::load_str(&text, uavcoop::scenario::Format::Toml).unwrap();
    let r = simulate(&s, &SimOptions::default()).unwrap();
    check_tracks(&r);
    assert_eq!(r.initial.decision.routes.iter().map(|x| x.target).collect::<Vec<_>>(), vec![0, 0]);
    let loiter = r.events.iter().find_map(|e| match e.kind {
        EventKind::Loiter { uav, target } => Some((e.t, uav, target)),
        _ => None,
    });
    let (t, uav, target) = loiter.expect("U1 loiters");
    assert_eq!((uav, target), (0, 0));
    for e in &r.events {
        if let EventKind::Strike { uav, effective, .. } = e.kind {
            assert!(effective && uav == 1, "only U2 strikes, and effectively");
        }
    }
    let start = r.tracks[0].iter().find(|x| x.t >= t).unwrap().pose.position;
    let r_min = s.uavs[0].min_turn_radius;
    assert!(r.tracks[0].iter().filter(|x| x.t >= t).all(|x| x.pose.position.dist(start) <= 2.0 * r_min + 1e-6));
    assert_eq!(r.summary.fate[0], uavcoop::sim::UavFate::Loitering);
    assert_eq!(r.summary.status, EndStatus::TimeLimit);
}

/// A replan from a pose outside the region connects to the boundary edges it faces (SPEC §3).
#[test]
fn a_start_outside_the_region_is_routed() {
    let s = paper();
    let mut planner = Planner::for_scenario(&s).unwrap();
    let agents = vec![Agent { uav: 0, pose: uavcoop::geom::Pose::new(Vec2::new(500.0, 6150.0), 0.0) }];
    let d = planner.decide(&s, &agents, &[0, 1], Targeting::Assign(uavcoop::assignment::Solver::Exact)).unwrap();
    assert!(d.unrouted.is_empty(), "{:?}", d.unrouted);
    let r = &d.routes[0];
    r.trajectory.check(s.uavs[0].min_turn_radius, agents[0].pose, s.targets[r.target].position).unwrap();
    // Only the way in lies outside.
    assert!(r.keep_out.outside_region_length > 0.0 && r.keep_out.outside_region_length < 1000.0, "{}", r.keep_out.outside_region_length);
}

/// The UAVs' corridor legs kept from one decision to the next (`decide::RouteMemos`) change
/// nothing: missions with pop-ups, replans and reassignments, in fields dense enough for
/// no-fly triangles to change at every insertion, give the same sim.json, bit for bit, as
/// missions whose every construction starts afresh; and the memos are used.
#[test]
fn kept_corridor_legs_give_the_routes_of_fresh_constructions() {
    use uavcoop::decide::{PlanOptions, plan_mission_with};
    use uavcoop::sim::simulate_planned;
    let mut hits = 0;
    for seed in 0..4u64 {
        let p = uavcoop::generate::GenerateParams { seed: 40 + seed, popups: 5, threats: 150 + 100 * seed as usize, ..Default::default() };
        let mut s = uavcoop::generate::generate(&p).unwrap();
        for (k, pop) in s.popups.iter_mut().enumerate() {
            pop.time = Some(15.0 + 12.0 * k as f64);
        }
        let opts = SimOptions::default();
        let kept = plan_mission_with(&s, &PlanOptions::default()).unwrap();
        let memos = kept.planner.route_memos.clone().expect("a plan keeps its UAVs' legs");
        let mut fresh = kept.clone();
        fresh.planner.route_memos = None;
        let a = simulate_planned(&s, kept, &opts).unwrap();
        let b = simulate_planned(&s, fresh, &opts).unwrap();
        assert!(a.events.iter().any(|e| matches!(e.kind, EventKind::Replan(_))), "seed {seed}: no replan");
        assert_eq!(strip_times(&uavcoop::export::sim::sim_json(&a)), strip_times(&uavcoop::export::sim::sim_json(&b)), "seed {seed}");
        hits += memos.hits();
    }
    assert!(hits > 1000, "the memos were hardly used: {hits} hits");
}
