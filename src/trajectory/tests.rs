//! Tests of the trajectory module: hand-made cases for every construction and property tests
//! (fixed seeds) of the SPEC §5 invariants.

use super::*;
use crate::geom::{Pose, Vec2, wrap_angle};
use approx::assert_abs_diff_eq;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use std::f64::consts::{FRAC_PI_2, PI, TAU};

const R: f64 = 100.0;

fn pose(x: f64, y: f64, psi: f64) -> Pose {
    Pose::new(Vec2::new(x, y), psi)
}

/// Proptest settings: fixed seed, `cases` cases (or `TRAJ_CASES` for a long run, e.g.
/// `TRAJ_CASES=1000000 cargo test --release --lib trajectory::`).
fn config(cases: u32, seed: u64) -> Config {
    let cases = std::env::var("TRAJ_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(cases);
    Config { cases, rng_seed: RngSeed::Fixed(seed), failure_persistence: None, ..Config::default() }
}

/// SPEC §5's closed forms, kappa = omega / V.
fn spec_eq6(a: Pose, b: Vec2) -> f64 {
    let d = b - a.position;
    2.0 * (d.y * a.heading.cos() - d.x * a.heading.sin()) / d.norm2()
}
fn spec_eq7(a: Pose, b: Pose) -> f64 {
    let d = b.position - a.position;
    ((a.heading - b.heading).cos() - 1.0) / (d.x * a.heading.sin() - d.y * a.heading.cos())
}
fn spec_eq8(a: Pose, b: Pose) -> f64 {
    let d = b.position - a.position;
    (1.0 - (a.heading - b.heading).cos()) / (d.x * b.heading.sin() - d.y * b.heading.cos())
}

fn arc_kappa(seg: &Segment) -> f64 {
    seg.pieces().iter().find(|p| p.kind() == PieceKind::Arc).map_or(0.0, |p| p.curvature)
}

fn check_to_pose(seg: &Segment, b: Pose, r: f64) {
    seg.check(b.position, Some(b.heading), r).unwrap_or_else(|e| panic!("{e}: {seg:?} -> {b:?}"));
}

// ---------------------------------------------------------------- hand-made cases

#[test]
fn eq6_single_arc() {
    let a = pose(0.0, 0.0, 0.0);
    let b = Vec2::new(300.0, 100.0);
    let s = segment_to_point(a, b, R);
    assert_eq!(s.construction, Construction::Eq6);
    assert_eq!(s.pieces().len(), 1);
    assert_abs_diff_eq!(s.pieces()[0].curvature, spec_eq6(a, b), epsilon = 1e-15);
    assert_abs_diff_eq!(s.pieces()[0].radius(), 500.0, epsilon = 1e-9);
    s.check(b, None, R).unwrap();
    // Straight ahead: a line.
    let s = segment_to_point(a, Vec2::new(700.0, 0.0), R);
    assert_eq!(s.construction, Construction::Eq6);
    assert_eq!(s.pieces()[0].kind(), PieceKind::Line);
    // Too tight and behind: the free-heading Dubins path.
    for b in [Vec2::new(10.0, 50.0), Vec2::new(-300.0, 20.0)] {
        let s = segment_to_point(a, b, R);
        assert!(matches!(s.construction, Construction::Dubins(_)), "{s:?}");
        s.check(b, None, R).unwrap();
    }
}

#[test]
fn eq7_line_then_arc() {
    let a = pose(0.0, 0.0, 0.0);
    let b = pose(1000.0, 300.0, FRAC_PI_2);
    let s = segment_to_pose(a, b, R);
    assert_eq!(s.construction, Construction::Eq7);
    let p = s.pieces();
    assert_eq!((p[0].kind(), p[1].kind()), (PieceKind::Line, PieceKind::Arc));
    assert_abs_diff_eq!(p[0].length, 700.0, epsilon = 1e-9);
    assert_abs_diff_eq!(p[1].radius(), 300.0, epsilon = 1e-9);
    assert_abs_diff_eq!(p[1].curvature, spec_eq7(a, b), epsilon = 1e-15);
    check_to_pose(&s, b, R);
    // Right turn, mirrored.
    let b = pose(1000.0, -300.0, -FRAC_PI_2);
    let s = segment_to_pose(a, b, R);
    assert_eq!(s.construction, Construction::Eq7);
    assert_abs_diff_eq!(arc_kappa(&s), spec_eq7(a, b), epsilon = 1e-15);
    assert!(arc_kappa(&s) < 0.0);
}

#[test]
fn eq8_arc_then_line() {
    let a = pose(0.0, 0.0, 0.0);
    let b = pose(300.0, 1000.0, FRAC_PI_2);
    let s = segment_to_pose(a, b, R);
    assert_eq!(s.construction, Construction::Eq8);
    let p = s.pieces();
    assert_eq!((p[0].kind(), p[1].kind()), (PieceKind::Arc, PieceKind::Line));
    assert_abs_diff_eq!(p[0].radius(), 300.0, epsilon = 1e-9);
    assert_abs_diff_eq!(p[1].length, 700.0, epsilon = 1e-9);
    assert_abs_diff_eq!(p[0].curvature, spec_eq8(a, b), epsilon = 1e-15);
    check_to_pose(&s, b, R);
}

#[test]
fn equal_headings() {
    let a = pose(0.0, 0.0, 0.4);
    // On the heading line: a straight eq7.
    let b = pose(800.0 * 0.4f64.cos(), 800.0 * 0.4f64.sin(), 0.4);
    let s = segment_to_pose(a, b, R);
    assert_eq!(s.construction, Construction::Eq7);
    assert_abs_diff_eq!(s.length(), 800.0, epsilon = 1e-9);
    check_to_pose(&s, b, R);
    // Off the line: no Eq. 7/8, Dubins (SPEC §5).
    let b = pose(1000.0, 200.0, 0.4);
    let s = segment_to_pose(a, b, R);
    assert!(matches!(s.construction, Construction::Dubins(_)));
    check_to_pose(&s, b, R);
}

#[test]
fn eq9_when_too_tight() {
    let a = pose(0.0, 0.0, 0.0);
    let b = pose(400.0, 60.0, 1.2); // largest arc radius 94.5 < 100
    assert_eq!(eq78(a, b, R).unwrap_err(), Eq78Failure::TooTight);
    let s = segment_to_pose(a, b, R);
    assert_eq!(s.construction, Construction::Eq9);
    assert_eq!(s.pieces().len(), 2);
    assert!(s.pieces().iter().all(|p| p.kind() == PieceKind::Arc && p.sweep().abs() < PI));
    assert!(s.pieces().iter().any(|p| (p.radius() - R).abs() < 1e-9));
    check_to_pose(&s, b, R);
}

#[test]
fn eq9_when_no_corner() {
    let a = pose(0.0, 0.0, 0.0);
    let b = pose(800.0, 300.0, -FRAC_PI_2); // D = (800, 0) is ahead of B
    assert_eq!(eq78(a, b, R).unwrap_err(), Eq78Failure::NoCorner);
    let s = segment_to_pose(a, b, R);
    assert_eq!(s.construction, Construction::Eq9);
    check_to_pose(&s, b, R);
    // An S-curve (opposite senses).
    let b = pose(900.0, 400.0, -0.3);
    let s = segment_to_pose(a, b, R);
    assert_eq!(s.construction, Construction::Eq9);
    let p = s.pieces();
    assert!(p[0].curvature * p[1].curvature < 0.0);
    check_to_pose(&s, b, R);
}

#[test]
fn dubins_when_nothing_else() {
    // Same place, opposite heading: nothing but a loop.
    let a = pose(0.0, 0.0, 0.0);
    let b = pose(0.0, 0.0, PI);
    let s = segment_to_pose(a, b, R);
    assert!(matches!(s.construction, Construction::Dubins(_)), "{s:?}");
    check_to_pose(&s, b, R);
}

#[test]
fn construction_names_round_trip() {
    let all = [Construction::Eq6, Construction::Eq7, Construction::Eq8, Construction::Eq9]
        .into_iter()
        .chain(DubinsWord::TO_POSE.iter().chain(DubinsWord::TO_POINT.iter()).map(|&w| Construction::Dubins(w)));
    for c in all {
        let s = serde_json::to_string(&c).unwrap();
        assert_eq!(serde_json::from_str::<Construction>(&s).unwrap(), c);
        assert_eq!(c.to_string().parse::<Construction>().unwrap(), c);
    }
    assert_eq!(Construction::Dubins(DubinsWord::Lsr).to_string(), "dubins-LSR");
    assert_eq!(Construction::Dubins(DubinsWord::Rl).to_string(), "dubins-RL");
    assert!("dubins-SSS".parse::<Construction>().is_err());
}

#[test]
fn waypoint_headings_cross_orthogonally_towards_next() {
    let wps = [
        (Vec2::new(100.0, 0.0), [Vec2::new(100.0, -50.0), Vec2::new(100.0, 50.0)]),
        (Vec2::new(200.0, 100.0), [Vec2::new(150.0, 150.0), Vec2::new(250.0, 50.0)]),
    ];
    let w = waypoint_headings(&wps, Vec2::new(0.0, 500.0));
    assert_abs_diff_eq!(w[0].heading, 0.0, epsilon = 1e-15);
    assert_abs_diff_eq!(w[1].heading, 0.25 * PI, epsilon = 1e-15);
    // Edge given the other way round: the same headings.
    let wps2 = [(wps[0].0, [wps[0].1[1], wps[0].1[0]]), wps[1]];
    assert_eq!(waypoint_headings(&wps2, Vec2::new(0.0, 500.0))[0].heading, w[0].heading);
}

#[test]
fn trajectory_serialises_as_pieces() {
    let start = pose(0.0, 0.0, 0.0);
    let wps = waypoint_headings(&[(Vec2::new(500.0, 0.0), [Vec2::new(500.0, -100.0), Vec2::new(500.0, 100.0)])], Vec2::new(900.0, 300.0));
    let t = Trajectory::generate(start, &wps, Vec2::new(900.0, 300.0), R);
    let v: serde_json::Value = serde_json::to_value(&t).unwrap();
    let arr = v.as_array().unwrap();
    assert_eq!(arr.len(), t.pieces().len());
    for key in ["kind", "start", "heading", "length", "curvature", "construction"] {
        assert!(arr[0].get(key).is_some(), "{key}");
    }
}

#[test]
fn check_fails_on_corruption() {
    let start = pose(0.0, 0.0, 0.3);
    let target = Vec2::new(2000.0, 500.0);
    let wps = waypoint_headings(
        &[
            (Vec2::new(600.0, 200.0), [Vec2::new(550.0, 400.0), Vec2::new(650.0, 0.0)]),
            (Vec2::new(1200.0, -100.0), [Vec2::new(1200.0, -400.0), Vec2::new(1250.0, 200.0)]),
        ],
        target,
    );
    let t = Trajectory::generate(start, &wps, target, R);
    t.check(R, start, target).unwrap();
    t.check_waypoints(&wps).unwrap();
    Trajectory::from_pieces(start, t.pieces().to_vec()).check(R, start, target).unwrap();
    let mutate = |f: &dyn Fn(&mut Piece)| {
        let mut pieces = t.pieces().to_vec();
        f(&mut pieces[1]);
        Trajectory::from_pieces(start, pieces)
    };
    let bad = mutate(&|p| p.heading += 1e-6);
    assert!(matches!(bad.check(R, start, target), Err(TrajectoryError::Join { piece: 1, .. })));
    let bad = mutate(&|p| p.length += 1e-3);
    assert!(bad.check(R, start, target).is_err());
    let bad = mutate(&|p| p.curvature = 1.5 / R);
    assert!(bad.check(R, start, target).is_err());
    assert!(t.check(R, start, target + Vec2::new(1e-6, 0.0)).is_err());
    assert!(t.check(R, pose(0.0, 0.0, 0.31), target).is_err());
    assert!(t.check(2.0 * t.pieces().iter().map(|p| p.radius()).fold(f64::INFINITY, f64::min), start, target).is_err());
    let mut wrong = wps.clone();
    wrong[1].heading += 0.01;
    assert!(t.check_waypoints(&wrong).is_err());
}

#[test]
fn split_keeps_geometry() {
    let start = pose(0.0, 0.0, 0.0);
    let target = Vec2::new(1500.0, 800.0);
    let wps = waypoint_headings(&[(Vec2::new(700.0, 100.0), [Vec2::new(700.0, -200.0), Vec2::new(720.0, 400.0)])], target);
    let t = Trajectory::generate(start, &wps, target, R);
    for s in [0.0, 1.0, 350.0, t.length() * 0.5, t.length() - 1.0, t.length()] {
        let (h, tail) = t.split_at(s);
        assert_abs_diff_eq!(h.length() + tail.length(), t.length(), epsilon = 1e-9);
        let cut = t.pose_at(s);
        h.check(R, start, cut.position).unwrap();
        tail.check(R, cut, target).unwrap();
        assert_eq!(tail.start(), cut);
        for k in 0..10 {
            let u = tail.length() * k as f64 / 9.0;
            let (p, q) = (tail.pose_at(u), t.pose_at(s + u));
            assert!(p.position.dist(q.position) < 1e-9 && wrap_angle(p.heading - q.heading).abs() < 1e-9);
        }
    }
}

// ---------------------------------------------------------------- properties

fn arb_pose(extent: f64) -> impl Strategy<Value = Pose> {
    (-extent..extent, -extent..extent, -PI..PI).prop_map(|(x, y, h)| pose(x, y, h))
}

/// Pose pairs 0–3000 m apart (some very close), any headings, r_min 30–300 m.
fn arb_pair() -> impl Strategy<Value = (Pose, Pose, f64)> {
    (arb_pose(1000.0), 0.0..3000.0f64, 0.0..TAU, -PI..PI, 30.0..300.0f64, 0..8u8).prop_map(
        |(a, d, dir, h, r, k)| {
            let d = if k == 0 { d * 1e-3 } else { d };
            (a, pose(a.position.x + d * dir.cos(), a.position.y + d * dir.sin(), h), r)
        },
    )
}

proptest! {
    #![proptest_config(config(2000, 0x7a1))]

    /// Every segment to a pose is valid, never shorter than Dubins; Dubins is valid.
    #[test]
    fn segment_to_pose_is_valid((a, b, r) in arb_pair()) {
        let s = segment_to_pose(a, b, r);
        check_to_pose(&s, b, r);
        let d = dubins_shortest(a, b, r);
        check_to_pose(&d, b, r);
        prop_assert!(s.length() >= d.length() - 1e-9, "{} < dubins {}", s.length(), d.length());
        if s.construction.is_paper() {
            prop_assert!(s.pieces().iter().all(|p| p.sweep().abs() < PI));
        }
        match s.construction {
            Construction::Eq7 if s.pieces().len() == 2 => {
                let k = spec_eq7(a, b);
                prop_assert!((arc_kappa(&s) - k).abs() <= 1e-7 * k.abs(), "{} vs {}", arc_kappa(&s), k);
            }
            Construction::Eq8 => {
                let k = spec_eq8(a, b);
                prop_assert!((arc_kappa(&s) - k).abs() <= 1e-7 * k.abs(), "{} vs {}", arc_kappa(&s), k);
            }
            Construction::Eq9 => {
                prop_assert!(s.pieces().iter().any(|p| (p.radius() - r).abs() <= 1e-9 * r));
            }
            _ => {}
        }
    }

    /// Every segment to a point is valid, never shorter than the free-heading Dubins path,
    /// which is optimal over all final headings.
    #[test]
    fn segment_to_point_is_valid((a, b, r) in arb_pair()) {
        let p = b.position;
        let s = segment_to_point(a, p, r);
        s.check(p, None, r).unwrap();
        let d = dubins_to_point(a, p, r);
        d.check(p, None, r).unwrap();
        prop_assert!(s.length() >= d.length() - 1e-9);
        if s.construction == Construction::Eq6 && s.pieces()[0].curvature != 0.0 {
            let k = spec_eq6(a, p);
            prop_assert!((s.pieces()[0].curvature - k).abs() <= 1e-9 * k.abs());
        }
        // The free-heading optimum is a Dubins path to its own final pose …
        let e = d.end();
        let to_pose = dubins_shortest(a, Pose::new(p, e.heading), r).length();
        prop_assert!((to_pose - d.length()).abs() <= 1e-7 * (1.0 + d.length()), "{to_pose} vs {}", d.length());
    }

    /// Dubins against brute force: any random curvature-bounded path (CSC/CCC-like or
    /// arbitrary) is no shorter than the Dubins path to its end pose.
    #[test]
    fn dubins_is_no_longer_than_random_feasible_paths(
        a in arb_pose(500.0),
        r in 30.0..300.0f64,
        parts in proptest::collection::vec((-1.0..1.0f64, 0.0..1.0f64, 0..3u8), 1..5),
    ) {
        let mut at = a;
        let mut total = 0.0;
        for (k, l, kind) in parts {
            let kappa = match kind { 0 => 0.0, 1 => k.signum() / r, _ => k / r };
            let len = l * 4.0 * r;
            let piece = Piece::new(at, len, kappa, Construction::Eq6);
            at = piece.end();
            total += len;
        }
        let d = dubins_shortest(a, at, r);
        check_to_pose(&d, at, r);
        prop_assert!(d.length() <= total + 1e-7, "dubins {} > feasible {}", d.length(), total);
        let p = dubins_to_point(a, at.position, r);
        prop_assert!(p.length() <= d.length() + 1e-9);
    }

    /// Free-heading Dubins against a brute force over final headings.
    #[test]
    fn dubins_to_point_beats_every_final_heading((a, b, r) in arb_pair()) {
        let d = dubins_to_point(a, b.position, r).length();
        for k in 0..360 {
            let h = -PI + TAU * k as f64 / 360.0;
            let l = dubins_shortest(a, Pose::new(b.position, h), r).length();
            prop_assert!(l >= d - 1e-7, "heading {h}: {l} < {d}");
        }
    }

    /// The Appendix: in a corner configuration, line + largest arc is no longer than any
    /// line–arc–line of a smaller radius >= r_min.
    #[test]
    fn appendix_largest_radius_is_shortest(
        a in arb_pose(500.0), da in 50.0..2000.0f64, db in 50.0..2000.0f64,
        turn in 0.05..(PI - 0.05), left in any::<bool>(), u in 0.0..1.0f64,
    ) {
        let dpsi = if left { turn } else { -turn };
        let d = a.position + a.direction() * da;
        let hb = a.heading + dpsi;
        let b = Pose::new(d + Vec2::from_heading(hb) * db, hb);
        let tan = (0.5 * turn).tan();
        let r_max = da.min(db) / tan;
        let r_min = 0.2 * r_max;
        let best = eq78(a, b, r_min).unwrap();
        check_to_pose(&best, b, r_min);
        let radius = r_min + u * (r_max - r_min);
        let mut s = Segment::new(Construction::Eq7, a);
        s.push(da - radius * tan, 0.0);
        s.push(radius * turn, dpsi.signum() / radius);
        s.push(db - radius * tan, 0.0);
        check_to_pose(&s, b, r_min);
        prop_assert!(best.length() <= s.length() + 1e-9);
        let widest = best.pieces().iter().filter(|p| p.kind() == PieceKind::Arc).map(|p| p.radius()).fold(0.0, f64::max);
        prop_assert!((widest - r_max).abs() < 1e-6 * r_max, "{widest} vs {r_max}");
    }

    /// Random waypoint chains: generated trajectories pass `check` and `check_waypoints`,
    /// sampling agrees with `pose_at`, quality >= 1 per segment.
    #[test]
    fn chains_are_valid(
        start in arb_pose(100.0),
        steps in proptest::collection::vec((100.0..2000.0f64, -1.2..1.2f64, -0.8..0.8f64, 50.0..400.0f64), 1..8),
        r in 50.0..150.0f64,
    ) {
        let mut p = start.position;
        let mut dir = start.heading;
        let mut raw = Vec::new();
        for &(len, turn, tilt, half) in &steps {
            dir += turn;
            p += Vec2::from_heading(dir) * len;
            let u = Vec2::from_heading(dir + FRAC_PI_2 + tilt);
            raw.push((p, [p - u * half, p + u * half]));
        }
        let target = raw.pop().unwrap().0;
        let wps = waypoint_headings(&raw, target);
        for (k, w) in wps.iter().enumerate() {
            let next = wps.get(k + 1).map_or(target, |n| n.position);
            let t = Vec2::from_heading(w.heading);
            prop_assert!(t.dot(w.edge[1] - w.edge[0]).abs() < 1e-9 * w.edge[0].dist(w.edge[1]));
            prop_assert!(t.dot(next - w.position) > 0.0);
        }
        let t = Trajectory::generate(start, &wps, target, r);
        t.check(r, start, target).unwrap();
        t.check_waypoints(&wps).unwrap();
        let q = quality(start, &wps, target, r, &t, None);
        prop_assert_eq!(q.constructions.total(), wps.len() + 1);
        prop_assert!(q.segment_ratios.iter().all(|&x| x >= 1.0 - 1e-9));
        prop_assert!(q.ratio >= 1.0 - 1e-9);
        for (s, pose) in t.sample(37.0) {
            let e = t.pose_at(s);
            prop_assert!(e.position.dist(pose.position) < 1e-9 && wrap_angle(e.heading - pose.heading).abs() < 1e-9);
        }
        let sm = t.sample(37.0);
        prop_assert_eq!(sm.last().unwrap().0, t.length());
        prop_assert!(sm.windows(2).all(|w| w[1].0 > w[0].0));
    }

    /// Length inside a triangle against a fine midpoint-rule sample.
    #[test]
    fn length_inside_triangle_matches_sampling(
        a in arb_pose(300.0), len in 1.0..2000.0f64, k in -0.02..0.02f64, line in any::<bool>(),
        t in proptest::array::uniform3((-400.0..400.0f64, -400.0..400.0f64)),
    ) {
        let kappa = if line { 0.0 } else { k };
        let p = Piece::new(a, len, kappa, Construction::Eq6);
        let [ta, tb, tc] = t.map(|(x, y)| Vec2::new(x, y));
        let exact = p.length_inside_triangle(ta, tb, tc);
        let n = 20_000;
        let ds = len / n as f64;
        let sampled: f64 = (0..n)
            .filter(|&i| {
                let q = p.pose_at((i as f64 + 0.5) * ds).position;
                let o = [crate::geom::orient(ta, tb, q), crate::geom::orient(tb, tc, q), crate::geom::orient(tc, ta, q)];
                o.iter().all(|&x| x >= 0.0) || o.iter().all(|&x| x <= 0.0)
            })
            .count() as f64 * ds;
        prop_assert!((exact - sampled).abs() <= 6.0 * ds + 1e-9, "exact {exact} sampled {sampled}");
        prop_assert!(exact <= len + 1e-9);
        let poly = p.length_inside_convex_polygon(&[ta, tb, tc]);
        prop_assert!((poly - exact).abs() < 1e-9);
    }
}

/// Degenerate layouts: positions on a coarse grid (multiples of r_min / 2) and headings in
/// multiples of pi/4, so that equal and opposite headings, points on turning circles and on
/// heading lines, and coincident poses all occur.
fn arb_grid_pair() -> impl Strategy<Value = (Pose, Pose)> {
    (-6i32..=6, -6i32..=6, -4i32..4, -6i32..=6, -6i32..=6, -4i32..4).prop_map(|(ax, ay, ah, bx, by, bh)| {
        let g = 0.5 * R;
        (
            pose(ax as f64 * g, ay as f64 * g, ah as f64 * PI / 4.0),
            pose(bx as f64 * g, by as f64 * g, bh as f64 * PI / 4.0),
        )
    })
}

proptest! {
    #![proptest_config(config(4000, 0xdeadbeef))]

    #[test]
    fn degenerate_segments_are_valid((a, b) in arb_grid_pair()) {
        let s = segment_to_pose(a, b, R);
        check_to_pose(&s, b, R);
        let d = dubins_shortest(a, b, R);
        check_to_pose(&d, b, R);
        prop_assert!(s.length() >= d.length() - 1e-9);
        let p = segment_to_point(a, b.position, R);
        p.check(b.position, None, R).unwrap();
        let dp = dubins_to_point(a, b.position, R);
        dp.check(b.position, None, R).unwrap();
        prop_assert!(dp.length() <= d.length() + 1e-9);
        prop_assert!(p.length() >= dp.length() - 1e-9);
    }
}
