//! The paper's segment constructions, Eqs. 6–9, in SPEC §5's frame and sign convention.
//!
//! Notation: `Δ = B − A`, `t = (cos psi, sin psi)` a heading's unit vector, `n = perp(t)` its
//! left normal, `Δψ = wrap(psi_B − psi_A)` in `(−pi, pi]`.
//!
//! * **Eq. 6** (Fig. 5a, free heading at B): the circle tangent to `t_A` at A through B has
//!   `kappa = 2 (Δ·n_A) / |Δ|²` (SPEC: `omega = 2V (Δy cos psi_A − Δx sin psi_A) / |Δ|²`). The
//!   chord makes the angle `theta = atan2(Δ·n_A, Δ·t_A)` with `t_A`, the arc sweeps `2 theta`
//!   (less than pi iff `Δ·t_A > 0`) and is `|Δ| theta / sin theta` long.
//! * **Eqs. 7/8** (Fig. 5b, Appendix): the heading lines `A + a t_A` and `B − b t_B` meet at
//!   `D`, `a t_A + b t_B = Δ`. When `a, b >= 0` (D ahead of A, behind B) and `0 < |Δψ| < pi`,
//!   the circles tangent to both lines inside the corner have their tangent points at
//!   `R tan(|Δψ|/2)` from D; the largest that stays on AD and DB has
//!   `R = min(a, b) / tan(|Δψ|/2)`. With `a >= b` it touches B's line at B: line (`a − b`), then
//!   arc — Eq. 7, `kappa = (1 − cos Δψ) / (Δ·n_A)`; with `a < b` it touches A's line at A:
//!   arc, then line (`b − a`) — Eq. 8, `kappa = (1 − cos Δψ) / (−Δ·n_B)`. Since
//!   `Δ·(t_A − t_B) = (a − b)(1 − cos Δψ)`, this is exactly the paper's sign condition. The
//!   Appendix's claim that this beats any line–arc–line of smaller radius is tested numerically.
//! * **Eq. 9**: two tangent arcs, A → C → B, one at the limit radius. With signed radii
//!   `rho = 1/kappa` the centres are `O_1 = A + rho_1 n_A`, `O_2 = B + rho_2 n_B`, and tangency
//!   at C means `|O_2 − O_1| = |rho_2 − rho_1|`, which is *linear* in the unknown radius:
//!   `rho_2 = (rho_1² − |B − O_1|²) / (2 ((B − O_1)·n_B + rho_1))` (and symmetrically for
//!   `rho_1`). The four choices (limit arc first or last, turning left or right) are tried and
//!   the shortest whose two arcs each sweep less than pi with radii `>= r_min` is kept
//!   (SPEC §5). `C = O_1 − rho_1 n_C` with `n_C = (O_2 − O_1)/(rho_2 − rho_1)`.
//!
//! Every candidate is built piece by piece from A (each piece starting at the exact end of the
//! previous one) and then checked against B ([`Segment::check`]); a candidate that fails is
//! dropped, so a returned construction is always valid.

use super::{
    Construction, PARALLEL_TOLERANCE, POSITION_TOLERANCE, Segment, dubins_shortest, dubins_to_point,
};
use crate::geom::{Pose, Vec2, mod2pi, wrap_angle};
use std::f64::consts::PI;

/// Why Eqs. 7/8 give no segment.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Eq78Failure {
    /// Equal headings with B off A's heading line (or behind A): no corner, no arc.
    Parallel,
    /// The heading lines do not meet ahead of A and behind B (or the headings are opposite):
    /// the arc would sweep pi or more.
    NoCorner,
    /// The largest arc is tighter than `r_min`.
    TooTight,
}

/// Eq. 6: one arc from pose `a` to point `b`, if it is not tighter than `r_min` (m) and sweeps
/// less than pi. A point straight ahead gives a line (recorded as `eq6`).
pub fn eq6(a: Pose, b: Vec2, r_min: f64) -> Option<Segment> {
    let d = b - a.position;
    let t = a.direction();
    let along = d.dot(t);
    let lateral = d.dot(t.perp());
    if !(along > 0.0) {
        return None;
    }
    let kappa = 2.0 * lateral / d.norm2();
    if kappa.abs() * r_min > 1.0 {
        return None;
    }
    let theta = lateral.atan2(along);
    let length = if theta == 0.0 { d.norm() } else { d.norm() * theta / theta.sin() };
    let mut seg = Segment::new(Construction::Eq6, a);
    seg.push(length, kappa);
    seg.check(b, None, r_min).is_ok().then_some(seg)
}

/// Eqs. 7/8: a line and one arc of the largest radius from pose `a` to pose `b` (Fig. 5b),
/// when the heading lines meet ahead of A and behind B and the arc is not tighter than
/// `r_min` (m).
pub fn eq78(a: Pose, b: Pose, r_min: f64) -> Result<Segment, Eq78Failure> {
    let delta = b.position - a.position;
    let (ta, tb) = (a.direction(), b.direction());
    let dpsi = wrap_angle(b.heading - a.heading);
    if dpsi.abs() <= PARALLEL_TOLERANCE {
        // Equal headings: a straight line if B lies on A's heading line ahead of A.
        if delta.dot(ta.perp()).abs() <= 0.1 * POSITION_TOLERANCE && delta.dot(ta) > 0.0 {
            let mut seg = Segment::new(Construction::Eq7, a);
            seg.push(delta.dot(ta), 0.0);
            if seg.check(b.position, Some(b.heading), r_min).is_ok() {
                return Ok(seg);
            }
        }
        return Err(Eq78Failure::Parallel);
    }
    if dpsi.abs() >= PI - PARALLEL_TOLERANCE {
        return Err(Eq78Failure::NoCorner);
    }
    let sin = ta.cross(tb);
    let (ca, cb) = (delta.cross(tb), ta.cross(delta));
    // a = ca / sin, b = cb / sin; both must be >= 0.
    if !(ca * sin >= 0.0 && cb * sin >= 0.0) {
        return Err(Eq78Failure::NoCorner);
    }
    let (da, db) = (ca / sin, cb / sin);
    let tan_half = (0.5 * dpsi.abs()).tan();
    let radius = da.min(db) / tan_half;
    if !(radius >= r_min) {
        return Err(Eq78Failure::TooTight);
    }
    let kappa = dpsi.signum() / radius;
    let arc = radius * dpsi.abs();
    let seg = if da >= db {
        let mut s = Segment::new(Construction::Eq7, a);
        s.push(da - db, 0.0);
        s.push(arc, kappa);
        s
    } else {
        let mut s = Segment::new(Construction::Eq8, a);
        s.push(arc, kappa);
        s.push(db - da, 0.0);
        s
    };
    match seg.check(b.position, Some(b.heading), r_min) {
        Ok(()) => Ok(seg),
        Err(_) => Err(Eq78Failure::NoCorner),
    }
}

/// Signed sweep (rad) of an arc of turning sense `sense` from heading `from` to `to`.
#[inline]
fn sweep(sense: f64, from: f64, to: f64) -> f64 {
    sense * mod2pi(sense * (to - from))
}

/// One Eq. 9 candidate: signed radii (m) and the joint heading, with its length (m).
#[derive(Clone, Copy, Debug)]
struct TwoArcs {
    rho1: f64,
    rho2: f64,
    sweep1: f64,
    sweep2: f64,
    length: f64,
}

/// Solves the tangency for the free radius; `first_fixed` says which arc has `rho_fixed`.
fn two_arcs(a: Pose, b: Pose, rho_fixed: f64, first_fixed: bool, r_min: f64) -> Option<TwoArcs> {
    let (na, nb) = (a.direction().perp(), b.direction().perp());
    let (rho1, rho2) = if first_fixed {
        let o1 = a.position + na * rho_fixed;
        let w = b.position - o1;
        let den = 2.0 * (w.dot(nb) + rho_fixed);
        (rho_fixed, (rho_fixed * rho_fixed - w.norm2()) / den)
    } else {
        let o2 = b.position + nb * rho_fixed;
        let w = a.position - o2;
        let den = 2.0 * (w.dot(na) + rho_fixed);
        ((rho_fixed * rho_fixed - w.norm2()) / den, rho_fixed)
    };
    if !(rho1.is_finite() && rho2.is_finite() && rho1.abs() >= r_min && rho2.abs() >= r_min) {
        return None;
    }
    let o1 = a.position + na * rho1;
    let o2 = b.position + nb * rho2;
    let nc = ((o2 - o1) * (rho2 - rho1).signum()).normalized()?;
    let psi_c = nc.heading() - std::f64::consts::FRAC_PI_2;
    let sweep1 = sweep(rho1.signum(), a.heading, psi_c);
    let sweep2 = sweep(rho2.signum(), psi_c, b.heading);
    if sweep1.abs() >= PI || sweep2.abs() >= PI {
        return None;
    }
    let length = rho1.abs() * sweep1.abs() + rho2.abs() * sweep2.abs();
    Some(TwoArcs { rho1, rho2, sweep1, sweep2, length })
}

/// Eq. 9: two tangent arcs from pose `a` to pose `b`, one at the limit radius `r_min` (m): the
/// shortest of the four choices whose arcs each sweep less than pi with radii `>= r_min`.
pub fn eq9(a: Pose, b: Pose, r_min: f64) -> Option<Segment> {
    let mut cands: [Option<TwoArcs>; 4] = [None; 4];
    for (i, (rho, first)) in
        [(r_min, true), (-r_min, true), (r_min, false), (-r_min, false)].into_iter().enumerate()
    {
        cands[i] = two_arcs(a, b, rho, first, r_min);
    }
    cands.sort_unstable_by(|x, y| match (x, y) {
        (Some(x), Some(y)) => x.length.total_cmp(&y.length),
        (Some(_), None) => std::cmp::Ordering::Less,
        (None, Some(_)) => std::cmp::Ordering::Greater,
        (None, None) => std::cmp::Ordering::Equal,
    });
    for c in cands.iter().flatten() {
        let mut seg = Segment::new(Construction::Eq9, a);
        seg.push(c.rho1.abs() * c.sweep1.abs(), 1.0 / c.rho1);
        seg.push(c.rho2.abs() * c.sweep2.abs(), 1.0 / c.rho2);
        if seg.check(b.position, Some(b.heading), r_min).is_ok() {
            return Some(seg);
        }
    }
    None
}

/// A segment from pose `a` to pose `b` (Fig. 5b) within turn radius `r_min` (m): Eq. 7/8 when
/// the heading lines meet ahead of A and behind B and the arc is wide enough; else Eq. 9; else
/// (and for equal headings with B off the heading line) the shortest Dubins path. Always
/// succeeds.
pub fn segment_to_pose(a: Pose, b: Pose, r_min: f64) -> Segment {
    match eq78(a, b, r_min) {
        Ok(seg) => return seg,
        Err(Eq78Failure::TooTight | Eq78Failure::NoCorner) => {
            if let Some(seg) = eq9(a, b, r_min) {
                return seg;
            }
        }
        Err(Eq78Failure::Parallel) => {}
    }
    dubins_shortest(a, b, r_min)
}

/// The last segment, from pose `a` to the target point `b` with a free heading (Fig. 5a),
/// within turn radius `r_min` (m): Eq. 6 when its arc is wide enough and sweeps less than pi,
/// else the shortest curvature-bounded path to the point. Always succeeds.
pub fn segment_to_point(a: Pose, b: Vec2, r_min: f64) -> Segment {
    eq6(a, b, r_min).unwrap_or_else(|| dubins_to_point(a, b, r_min))
}
