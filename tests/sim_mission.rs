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
