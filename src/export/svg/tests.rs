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
