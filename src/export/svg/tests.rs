//! Unit tests of the drawing primitives (the figures themselves: tests/svg_figures.rs).

use super::page::{Frame, nice_ticks, star, tick_label, trajectory_path, uav_triangle, wrap};
use crate::geom::{Pose, Vec2};
use crate::scenario::Region;
use crate::trajectory::{Construction, Piece, Trajectory};
use std::f64::consts::{FRAC_PI_2, PI};

/// 1 px per m, the plane's origin at the page's (0, 100): page y = 100 − plane y.
fn frame() -> Frame {
    let view = Region { min: Vec2::new(0.0, 0.0), max: Vec2::new(100.0, 100.0) };
    Frame { view, origin: (0.0, 0.0), scale: 1.0, size: (100.0, 100.0) }
}

fn one_piece(start: Pose, length: f64, curvature: f64) -> Trajectory {
    Trajectory::from_pieces(start, vec![Piece::new(start, length, curvature, Construction::Eq6)])
}

#[test]
fn left_turn_is_sweep_0_and_ends_where_the_piece_ends() {
    // Heading east from (10, 10), a left quarter turn of radius 20: ends at (30, 30) heading north.
    let t = one_piece(Pose::new(Vec2::new(10.0, 10.0), 0.0), 20.0 * FRAC_PI_2, 1.0 / 20.0);
    let d = trajectory_path(&frame(), &t);
    assert_eq!(d.as_str(), "M10 90A20 20 0 0 0 30 70");
}

#[test]
fn right_turn_is_sweep_1() {
    let t = one_piece(Pose::new(Vec2::new(10.0, 50.0), 0.0), 20.0 * FRAC_PI_2, -1.0 / 20.0);
    let d = trajectory_path(&frame(), &t);
    assert_eq!(d.as_str(), "M10 50A20 20 0 0 1 30 70");
}

#[test]
fn lines_are_l_and_loops_are_split_into_drawable_arcs() {
    let t = one_piece(Pose::new(Vec2::new(0.0, 0.0), 0.0), 50.0, 0.0);
    assert_eq!(trajectory_path(&frame(), &t).as_str(), "M0 100L50 100");
    // A full circle: one A command would start and end at the same point and draw nothing.
    let t = one_piece(Pose::new(Vec2::new(50.0, 20.0), 0.0), 2.0 * PI * 10.0, 0.1);
    let d = trajectory_path(&frame(), &t);
    assert_eq!(d.as_str().matches('A').count(), 2, "{}", d.as_str());
    assert!(d.as_str().ends_with("50 80"), "{}", d.as_str());
    // Three quarters of a turn is one command with the large-arc flag.
    let t = one_piece(Pose::new(Vec2::new(50.0, 20.0), 0.0), 1.5 * PI * 10.0, 0.1);
    assert!(trajectory_path(&frame(), &t).as_str().contains("A10 10 0 1 0"));
}

#[test]
fn ticks_are_nice_and_labels_have_the_decimals_they_need() {
    let t = nice_ticks(0.0, 8000.0, 7.0);
    assert_eq!(t.step, 2000.0);
    assert_eq!(t.values, vec![0.0, 2000.0, 4000.0, 6000.0, 8000.0]);
    let t = nice_ticks(3.52, 6.61, 8.0);
    assert_eq!(t.step, 0.5);
    assert_eq!(t.values.first(), Some(&4.0));
    assert_eq!(tick_label(2.5, 2.5), "2.5");
    assert_eq!(tick_label(4.0, 0.5), "4");
    assert_eq!(tick_label(0.25, 0.05), "0.25");
    assert_eq!(nice_ticks(1.0, 1.0, 5.0).values, vec![1.0]);
}

#[test]
fn markers_point_along_the_heading() {
    // Heading east on the page: the tip is the rightmost corner.
    let t = uav_triangle((0.0, 0.0), (1.0, 0.0), 4.0);
    assert!(t[0].0 > t[1].0 && t[0].0 > t[2].0);
    let s = star((0.0, 0.0), 10.0);
    assert!(s[0].0.abs() < 1e-12 && s[0].1 == -10.0);
}

#[test]
fn notes_wrap_on_words() {
    assert_eq!(wrap("a bb ccc dddd", 6), vec!["a bb", "ccc", "dddd"]);
    assert!(wrap("", 5).is_empty());
}

#[test]
fn pieces_of_many_turns_draw_a_bounded_number_of_arcs_ending_at_the_end() {
    // 1000.25 turns of radius 10: the circle once, then the quarter.
    let turns = 1000.25;
    let t = one_piece(Pose::new(Vec2::new(50.0, 20.0), 0.0), turns * 2.0 * PI * 10.0, 0.1);
    let d = trajectory_path(&frame(), &t);
    assert!(d.as_str().matches('A').count() <= 4, "{}", d.as_str());
    let end = frame().px(t.end().position);
    let last: Vec<f64> = d.as_str().rsplit(' ').take(2).map(|v| v.parse().unwrap()).collect();
    assert!((last[1] - end.0).abs() < 1e-6 && (last[0] - end.1).abs() < 1e-6, "{} vs {end:?}", d.as_str());
}

#[test]
fn piece_extremes_bound_arcs_exactly_whatever_their_radius() {
    use super::page::piece_extremes;
    // A half turn left from (0, 0) heading east, radius 1e9: the top of the circle is its extreme.
    let r = 1e9;
    let p = Piece::new(Pose::new(Vec2::new(0.0, 0.0), 0.0), PI * r, 1.0 / r, Construction::Eq6);
    let pts: Vec<Vec2> = piece_extremes(&p).collect();
    assert!(pts.len() <= 5);
    let max_x = pts.iter().map(|q| q.x).fold(f64::NEG_INFINITY, f64::max);
    let max_y = pts.iter().map(|q| q.y).fold(f64::NEG_INFINITY, f64::max);
    assert!((max_x - r).abs() < 1e-6 * r, "rightmost point of the half circle: {max_x}");
    assert!((max_y - 2.0 * r).abs() < 1e-6 * r, "end at the top: {max_y}");
    // Against dense sampling on an ordinary arc, turning right from heading 1 rad.
    let p = Piece::new(Pose::new(Vec2::new(3.0, 4.0), 1.0), 50.0, -1.0 / 20.0, Construction::Eq6);
    let pts: Vec<Vec2> = piece_extremes(&p).chain([p.start]).collect();
    let (lo, hi) = pts.iter().fold((Vec2::new(f64::INFINITY, f64::INFINITY), Vec2::new(f64::NEG_INFINITY, f64::NEG_INFINITY)), |(lo, hi), q| {
        (Vec2::new(lo.x.min(q.x), lo.y.min(q.y)), Vec2::new(hi.x.max(q.x), hi.y.max(q.y)))
    });
    for i in 0..=1000 {
        let q = p.pose_at(50.0 * f64::from(i) / 1000.0).position;
        assert!(q.x >= lo.x - 1e-9 && q.x <= hi.x + 1e-9 && q.y >= lo.y - 1e-9 && q.y <= hi.y + 1e-9, "{q:?} outside");
    }
}
