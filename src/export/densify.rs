//! Trajectories as polylines for autopilots that fly straight legs only.
//!
//! Neither PX4 nor ArduPlane flies an arc on a fixed-wing mission (`NAV_ARC_WAYPOINT` is
//! ArduCopter only), so every arc becomes chords whose distance from the arc, the sagitta
//! `r (1 - cos(θ/2))` of a chord spanning the angle `θ`, stays within a tolerance; a line keeps
//! its two ends. Points lie exactly on the trajectory ([`Piece::pose_at`]).

use crate::geom::Vec2;
use crate::trajectory::Piece;
use std::f64::consts::PI;

/// Default largest distance (m) between a chord and its arc (`--chord-tol`).
pub const DEFAULT_CHORD_TOL_M: f64 = 5.0;
/// Default autopilot switching distance (m) (`--min-leg`): legs shorter than this are where a
/// fixed-wing typically turns early and cuts the corner (PX4's and ArduPlane's acceptance
/// radius and L1 lead are of this order at cruise speed).
pub const DEFAULT_MIN_LEG_M: f64 = 70.0;
/// Most points of one densified route. A tolerance that would need more is refused: ground
/// stations and autopilots hold a few thousand mission items at most.
pub const MAX_POINTS_PER_ROUTE: usize = 20_000;
/// Consecutive points closer than this (m) are one point (a zero-length piece, a join).
pub const SAME_POINT_M: f64 = 1e-6;
/// Largest angle (rad) one chord may span, whatever the tolerance: a chord spanning more than
/// a half turn would cut across the circle.
const MAX_CHORD_ANGLE: f64 = PI / 2.0;

/// Why a trajectory cannot be densified.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DensifyError {
    /// The tolerance is not a positive finite number.
    #[error("chord tolerance {0} m must be a positive finite number")]
    Tolerance(f64),
    /// The tolerance would make too many points.
    #[error("chord tolerance {tol} m needs {points} points (more than {MAX_POINTS_PER_ROUTE}); give a larger --chord-tol")]
    TooManyPoints {
        /// The tolerance (m).
        tol: f64,
        /// Points it would need.
        points: usize,
    },
}

/// Chords needed for an arc of radius `r` (m) sweeping `sweep` (rad, unsigned) within `tol` (m).
fn chords(r: f64, sweep: f64, tol: f64) -> f64 {
    let theta = if tol >= r { MAX_CHORD_ANGLE } else { (2.0 * (1.0 - tol / r).acos()).min(MAX_CHORD_ANGLE) };
    (sweep / theta).ceil().max(1.0)
}

/// The trajectory made of `pieces` as points: its start, then every piece's end, with arcs cut
/// into chords within `tol` (m) of the arc. Consecutive duplicates are dropped.
///
/// # Errors
///
/// A tolerance that is not positive and finite, or one that would need more than
/// [`MAX_POINTS_PER_ROUTE`] points (counted before any point is made).
///
/// # Examples
///
/// ```
/// use uavcoop::export::densify::densify;
/// use uavcoop::geom::Pose;
/// use uavcoop::trajectory::{Construction, Piece};
/// // A half circle of radius 100 m: chords within 5 m of it.
/// let arc = Piece::new(Pose::new(Default::default(), 0.0), std::f64::consts::PI * 100.0, 0.01, Construction::Eq6);
/// let pts = densify(&[arc], 5.0).unwrap();
/// assert_eq!(pts.len(), 6); // 5 chords of 36° each: sagitta 100 (1 - cos 18°) = 4.9 m
/// ```
pub fn densify(pieces: &[Piece], tol: f64) -> Result<Vec<Vec2>, DensifyError> {
    if !(tol.is_finite() && tol > 0.0) {
        return Err(DensifyError::Tolerance(tol));
    }
    let mut n = 1.0;
    for p in pieces {
        n += if p.curvature == 0.0 { 1.0 } else { chords(p.radius(), p.sweep().abs(), tol) };
    }
    if n > MAX_POINTS_PER_ROUTE as f64 {
        return Err(DensifyError::TooManyPoints { tol, points: n.min(usize::MAX as f64) as usize });
    }
    let mut out: Vec<Vec2> = Vec::with_capacity(n as usize);
    let mut push = |q: Vec2| {
        if out.last().is_none_or(|l: &Vec2| l.dist(q) > SAME_POINT_M) {
            out.push(q);
        }
    };
    if let Some(first) = pieces.first() {
        push(first.start);
    }
    for p in pieces {
        if p.curvature == 0.0 {
            push(p.end().position);
        } else {
            let k = chords(p.radius(), p.sweep().abs(), tol) as usize;
            for i in 1..=k {
                push(p.pose_at(p.length * i as f64 / k as f64).position);
            }
        }
    }
    Ok(out)
}

/// Legs (consecutive point pairs) shorter than `min_leg` (m).
pub fn short_legs(points: &[Vec2], min_leg: f64) -> usize {
    points.windows(2).filter(|w| w[0].dist(w[1]) < min_leg).count()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Pose;
    use crate::trajectory::Construction;
    use proptest::prelude::*;

    /// Spacing (m) of the exact samples the polyline is checked against (the issue's 0.1 m).
    const SAMPLE_M: f64 = 0.1;
    /// Round-off allowance (m) on top of the tolerance.
    const ROUND_OFF_M: f64 = 1e-7;

    fn seg_dist(p: Vec2, a: Vec2, b: Vec2) -> f64 {
        let ab = b - a;
        let l2 = ab.norm2();
        let t = if l2 == 0.0 { 0.0 } else { ((p - a).dot(ab) / l2).clamp(0.0, 1.0) };
        p.dist(a + ab * t)
    }

    fn poly_dist(p: Vec2, pts: &[Vec2]) -> f64 {
        pts.windows(2).map(|w| seg_dist(p, w[0], w[1])).fold(f64::INFINITY, f64::min)
    }

    /// A chain of pieces from random (length, curvature) pairs, joined end to start.
    fn chain(spec: &[(f64, f64)]) -> Vec<Piece> {
        let mut pose = Pose::new(Vec2::new(100.0, -50.0), 0.3);
        spec.iter()
            .map(|&(len, k)| {
                let p = Piece::new(pose, len, k, Construction::Eq6);
                pose = p.end();
                p
            })
            .collect()
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 64, rng_seed: proptest::test_runner::RngSeed::Fixed(7), ..ProptestConfig::default() })]

        /// Every point of the exact trajectory, sampled every 0.1 m, lies within the tolerance
        /// of the polyline, and every polyline point lies on the trajectory.
        #[test]
        fn densified_within_tolerance_of_the_exact_trajectory(
            spec in proptest::collection::vec((1.0f64..800.0, prop_oneof![Just(0.0), -0.01f64..-0.001, 0.001f64..0.01]), 1..5),
            tol in 0.05f64..20.0,
        ) {
            let pieces = chain(&spec);
            let pts = densify(&pieces, tol).unwrap();
            prop_assert_eq!(pts[0], pieces[0].start);
            prop_assert!(pts.last().unwrap().dist(pieces.last().unwrap().end().position) < 1e-9);
            for p in &pieces {
                let n = (p.length / SAMPLE_M).ceil() as usize;
                for i in 0..=n {
                    let q = p.pose_at(p.length * i as f64 / n as f64).position;
                    let d = poly_dist(q, &pts);
                    prop_assert!(d <= tol + ROUND_OFF_M, "sample {q:?} is {d} m from the polyline (tol {tol})");
                }
            }
        }
    }

    #[test]
    fn lines_keep_their_two_ends() {
        let pieces = chain(&[(500.0, 0.0), (300.0, 0.0)]);
        let pts = densify(&pieces, 5.0).unwrap();
        assert_eq!(pts.len(), 3);
        assert_eq!(pts[0], pieces[0].start);
    }

    #[test]
    fn zero_length_pieces_add_no_point() {
        let pieces = chain(&[(0.0, 0.01), (100.0, 0.0), (0.0, 0.0)]);
        assert_eq!(densify(&pieces, 5.0).unwrap().len(), 2);
    }

    #[test]
    fn tolerance_refusals() {
        let pieces = chain(&[(10_000.0, 0.01)]);
        assert_eq!(densify(&pieces, 0.0), Err(DensifyError::Tolerance(0.0)));
        assert!(matches!(densify(&pieces, f64::NAN), Err(DensifyError::Tolerance(_))));
        assert!(matches!(densify(&pieces, 1e-9), Err(DensifyError::TooManyPoints { .. })));
        // A huge tolerance still cuts a full circle into quarter-turn chords.
        let circle = chain(&[(2.0 * PI * 100.0, 0.01)]);
        assert_eq!(densify(&circle, 1e9).unwrap().len(), 5);
    }

    #[test]
    fn short_legs_counted() {
        let pts = [Vec2::new(0.0, 0.0), Vec2::new(10.0, 0.0), Vec2::new(110.0, 0.0), Vec2::new(150.0, 0.0)];
        assert_eq!(short_legs(&pts, 70.0), 2);
        assert_eq!(short_legs(&pts, 5.0), 0);
    }
}
