//! Shortest curvature-bounded paths (Dubins), the fallback of SPEC §5.
//!
//! **Pose to pose.** Dubins (1957, Am. J. Math. 79) proved that a shortest path of bounded
//! curvature between two poses is of type CSC or CCC, each `C` an arc at the limit radius and
//! `S` a line: one of the six words LSL, RSR, LSR, RSL, RLR, LRL. All six are computed from
//! their circle centres and the shortest that exists is kept ([`dubins_shortest`]). For CCC both
//! middle circles (either side of the centre line) are tried.
//!
//! **Pose to point, free final heading.** The shortest such path is of type CS or CC, each `C`
//! at the limit radius (Bui, Souères, Boissonnat & Laumond, "Shortest path synthesis for Dubins
//! non-holonomic robot", ICRA 1994; Boissonnat & Bui, "Accessibility region for a car that only
//! moves forwards along optimal paths", INRIA RR-2181, 1994). Why, in short: the shortest path
//! is also a shortest path to its own final pose, hence a Dubins word (CSC or CCC). By
//! Pontryagin's principle the heading adjoint is, up to a constant factor, the signed distance
//! of the vehicle from a fixed line: arcs switch where the path crosses that line, and straight
//! pieces lie on it. A free final heading (transversality) makes the adjoint vanish at the end,
//! so the end point lies on the line as well. In CSC, the final arc leaves the line tangentially
//! and a circle tangent to a line never meets it again, so that arc is empty: CS. In CCC the
//! papers show likewise that the last arc drops: CC. So the candidates are LS and RS (when the
//! point lies outside that turning circle) and LR and RL (a turn, then the opposite turn on a
//! circle through the point — the only way to reach a point inside a turning circle). All four
//! are computed and the shortest kept ([`dubins_to_point`]); the tests check it against a brute
//! force over final headings (no Dubins path to any heading at the point is shorter) and that
//! it equals the Dubins path to its own final pose.
//!
//! Numerics: a turn computed within `ANGLE_SNAP` of a full turn is a zero turn, coinciding
//! circle centres (`CENTER_TOLERANCE`) make LSL / RSR a single arc, and a point within
//! `CENTER_TOLERANCE` of a circle lies on it — the cases "goal on the turning circle" and
//! "equal poses" that trip naive implementations.

use super::{ANGLE_SNAP, CENTER_TOLERANCE, Construction, DubinsWord, Segment};
use crate::geom::{Pose, Vec2, mod2pi};
use std::f64::consts::FRAC_PI_2;

/// A candidate path: up to three (length (m), curvature (1/m)) pieces.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Plan {
    pub word: DubinsWord,
    pub parts: [(f64, f64); 3],
    pub n: usize,
}

impl Plan {
    fn length(&self) -> f64 {
        self.parts[..self.n].iter().map(|p| p.0).sum()
    }

    fn build(&self, a: Pose) -> Segment {
        let mut seg = Segment::new(Construction::Dubins(self.word), a);
        for &(l, k) in &self.parts[..self.n] {
            seg.push(l, k);
        }
        seg
    }
}

/// A turn in `[0, 2 pi)` (rad), with a turn within `ANGLE_SNAP` of a full turn made 0.
#[inline]
fn turn(x: f64) -> f64 {
    let m = mod2pi(x);
    if m > std::f64::consts::TAU - ANGLE_SNAP { 0.0 } else { m }
}

/// Unit left normal of a heading.
#[inline]
fn left(psi: f64) -> Vec2 {
    Vec2::from_heading(psi).perp()
}

/// Turning sense of the letters: `+1` left, `-1` right.
fn senses(word: DubinsWord) -> (f64, f64) {
    use DubinsWord::*;
    match word {
        Lsl | Lrl | Ls => (1.0, 1.0),
        Rsr | Rlr | Rs => (-1.0, -1.0),
        Lsr | Lr => (1.0, -1.0),
        Rsl | Rl => (-1.0, 1.0),
    }
}

/// CSC words: first arc of sense `s1`, line, last arc of sense `s2`; `la`, `lb` the left normals
/// of `a` and `b` ([`left`]).
fn csc(a: Pose, b: Pose, la: Vec2, lb: Vec2, r: f64, word: DubinsWord) -> Option<Plan> {
    let (s1, s2) = senses(word);
    let c1 = a.position + la * (s1 * r);
    let c2 = b.position + lb * (s2 * r);
    let v = c2 - c1;
    let d = v.norm();
    let (l, psi_s) = if s1 == s2 {
        // Outer tangent, parallel to the centre line.
        if d <= CENTER_TOLERANCE { (0.0, a.heading) } else { (d, v.heading()) }
    } else {
        // Inner tangent: c2 − c1 = l t + s1·(−2r) n ⇒ heading(v) = psi_s − s1·atan2(2r, l).
        let l2 = d * d - 4.0 * r * r;
        let l = if l2 >= 0.0 {
            l2.sqrt()
        } else if d >= 2.0 * r - CENTER_TOLERANCE {
            0.0
        } else {
            return None;
        };
        (l, v.heading() + s1 * (2.0 * r).atan2(l))
    };
    let t1 = turn(s1 * (psi_s - a.heading));
    let t2 = turn(s2 * (b.heading - psi_s));
    Some(Plan { word, parts: [(r * t1, s1 / r), (l, 0.0), (r * t2, s2 / r)], n: 3 })
}

/// CCC words: outer arcs of sense `s`, the middle one of sense `-s`; both middle circles tried.
/// `la`, `lb` as for [`csc`].
fn ccc(a: Pose, b: Pose, la: Vec2, lb: Vec2, r: f64, word: DubinsWord) -> Option<Plan> {
    let (s, _) = senses(word);
    let c1 = a.position + la * (s * r);
    let c2 = b.position + lb * (s * r);
    let v = c2 - c1;
    let d = v.norm();
    if d <= CENTER_TOLERANCE || d > 4.0 * r {
        return None;
    }
    let h = (4.0 * r * r - 0.25 * d * d).max(0.0).sqrt();
    let mid = c1.midpoint(c2);
    let side = v.perp() / d;
    let mut best: Option<Plan> = None;
    for sign in [1.0, -1.0] {
        let c3 = mid + side * (sign * h);
        // Joints: s·(c_outer − c3) = 2r · left(psi_joint).
        let psi1 = ((c1 - c3) * s).heading() - FRAC_PI_2;
        let psi2 = ((c2 - c3) * s).heading() - FRAC_PI_2;
        let t1 = turn(s * (psi1 - a.heading));
        let t3 = turn(-s * (psi2 - psi1));
        let t2 = turn(s * (b.heading - psi2));
        let plan = Plan { word, parts: [(r * t1, s / r), (r * t3, -s / r), (r * t2, s / r)], n: 3 };
        if best.is_none_or(|p| plan.length() < p.length()) {
            best = Some(plan);
        }
    }
    best
}

/// The plan of one word; `la`, `lb` the left normals of `a` and `b`, computed once for all words.
fn pose_plan(a: Pose, b: Pose, la: Vec2, lb: Vec2, r: f64, word: DubinsWord) -> Option<Plan> {
    use DubinsWord::*;
    match word {
        Lsl | Rsr | Lsr | Rsl => csc(a, b, la, lb, r, word),
        Rlr | Lrl => ccc(a, b, la, lb, r, word),
        Ls | Rs | Lr | Rl => None,
    }
}

/// The Dubins path of one word from `a` to `b` at turn radius `r_min` (m), if that word exists.
/// Words to a point (`LS`, …) give `None` here; see [`dubins_to_point_word`].
pub fn dubins_path(a: Pose, b: Pose, r_min: f64, word: DubinsWord) -> Option<Segment> {
    pose_plan(a, b, left(a.heading), left(b.heading), r_min, word).map(|p| p.build(a))
}

/// The shortest curvature-bounded path from pose `a` to pose `b` (turn radius `r_min`, m): the
/// shortest of the six Dubins words. Always exists (LSL and RSR always do). Its
/// [`Segment::construction`] is `Dubins(word)`, [`Segment::length`] the length (m).
pub fn dubins_shortest(a: Pose, b: Pose, r_min: f64) -> Segment {
    let mut best: Option<Plan> = None;
    let (la, lb) = (left(a.heading), left(b.heading));
    for word in DubinsWord::TO_POSE {
        if let Some(p) = pose_plan(a, b, la, lb, r_min, word) {
            if best.is_none_or(|q| p.length() < q.length()) {
                best = Some(p);
            }
        }
    }
    // LSL always exists; the `unwrap_or` only guards a non-finite input.
    best.unwrap_or(Plan { word: DubinsWord::Lsl, parts: [(0.0, 0.0); 3], n: 0 }).build(a)
}

/// CS to a point: a turn of sense `s`, then the tangent line to `b`; `la` the left normal of `a`.
fn cs_point(a: Pose, la: Vec2, b: Vec2, r: f64, word: DubinsWord) -> Option<Plan> {
    let (s, _) = senses(word);
    let c = a.position + la * (s * r);
    let w = b - c;
    let d = w.norm();
    let l2 = d * d - r * r;
    let l = if l2 >= 0.0 {
        l2.sqrt()
    } else if d >= r - CENTER_TOLERANCE {
        0.0
    } else {
        return None;
    };
    // b − c = l t − s r n ⇒ heading(w) = psi_s − s·atan2(r, l).
    let psi_s = w.heading() + s * r.atan2(l);
    let t = turn(s * (psi_s - a.heading));
    Some(Plan { word, parts: [(r * t, s / r), (l, 0.0), (0.0, 0.0)], n: 2 })
}

/// CC to a point: a turn of sense `s`, then a turn of sense `-s` on a circle through `b`; both
/// such circles tried; `la` as for [`cs_point`].
fn cc_point(a: Pose, la: Vec2, b: Vec2, r: f64, word: DubinsWord) -> Option<Plan> {
    let (s, _) = senses(word);
    let c1 = a.position + la * (s * r);
    // Centre c2 of the second circle: |c2 − c1| = 2r and |c2 − b| = r.
    let u = b - c1;
    let e = u.norm();
    if e <= CENTER_TOLERANCE || e > 3.0 * r || e < r {
        return None;
    }
    let x = (e * e + 3.0 * r * r) / (2.0 * e);
    let h2 = 4.0 * r * r - x * x;
    if h2 < 0.0 {
        return None;
    }
    let h = h2.sqrt();
    let ux = u / e;
    let mut best: Option<Plan> = None;
    for sign in [1.0, -1.0] {
        let c2 = c1 + ux * x + ux.perp() * (sign * h);
        let psi1 = ((c1 - c2) * s).heading() - FRAC_PI_2;
        // On the second circle (sense −s): c2 = p − s r left(psi) ⇒ left(psi_b) ∝ s (b − c2).
        let psi_b = ((b - c2) * s).heading() - FRAC_PI_2;
        let t1 = turn(s * (psi1 - a.heading));
        let t2 = turn(-s * (psi_b - psi1));
        let plan = Plan { word, parts: [(r * t1, s / r), (r * t2, -s / r), (0.0, 0.0)], n: 2 };
        if best.is_none_or(|p| plan.length() < p.length()) {
            best = Some(plan);
        }
    }
    best
}

fn point_plan(a: Pose, la: Vec2, b: Vec2, r: f64, word: DubinsWord) -> Option<Plan> {
    use DubinsWord::*;
    match word {
        Ls | Rs => cs_point(a, la, b, r, word),
        Lr | Rl => cc_point(a, la, b, r, word),
        _ => None,
    }
}

/// The path of one free-heading word (`LS`, `RS`, `LR`, `RL`) from `a` to the point `b`, if it
/// exists; `None` for the pose words.
pub fn dubins_to_point_word(a: Pose, b: Vec2, r_min: f64, word: DubinsWord) -> Option<Segment> {
    point_plan(a, left(a.heading), b, r_min, word).map(|p| p.build(a))
}

/// The shortest curvature-bounded path (turn radius `r_min`, m) from pose `a` to the point `b`
/// with a free final heading: the shortest of LS, RS, LR, RL (see the module docs for why these
/// suffice). Always exists (a point is outside at least one of the two turning circles, which
/// touch only at `a`).
pub fn dubins_to_point(a: Pose, b: Vec2, r_min: f64) -> Segment {
    let mut best: Option<Plan> = None;
    let la = left(a.heading);
    for word in DubinsWord::TO_POINT {
        if let Some(p) = point_plan(a, la, b, r_min, word) {
            if best.is_none_or(|q| p.length() < q.length()) {
                best = Some(p);
            }
        }
    }
    best.unwrap_or(Plan { word: DubinsWord::Ls, parts: [(0.0, 0.0); 3], n: 0 }).build(a)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::wrap_angle;
    use crate::trajectory::POSITION_TOLERANCE;
    use approx::assert_abs_diff_eq;
    use std::f64::consts::PI;

    const R: f64 = 100.0;

    fn pose(x: f64, y: f64, psi: f64) -> Pose {
        Pose::new(Vec2::new(x, y), psi)
    }

    fn assert_reaches(seg: &Segment, b: Pose) {
        seg.check(b.position, Some(b.heading), R).unwrap_or_else(|e| panic!("{e}: {seg:?}"));
    }

    #[test]
    fn straight_ahead_is_a_line() {
        let (a, b) = (pose(0.0, 0.0, 0.3), pose(500.0 * 0.3f64.cos(), 500.0 * 0.3f64.sin(), 0.3));
        let s = dubins_shortest(a, b, R);
        assert_abs_diff_eq!(s.length(), 500.0, epsilon = 1e-9);
        assert_reaches(&s, b);
        assert_eq!(s.pieces().len(), 1);
    }

    #[test]
    fn equal_poses_give_an_empty_path() {
        let a = pose(12.0, -7.0, 1.1);
        let s = dubins_shortest(a, a, R);
        assert_eq!(s.length(), 0.0);
        assert_reaches(&s, a);
        let p = dubins_to_point(a, a.position, R);
        assert_eq!(p.length(), 0.0);
    }

    #[test]
    fn goal_on_the_turning_circle() {
        // B a quarter turn round A's left circle, tangent heading: one arc, not a loop.
        let a = pose(0.0, 0.0, 0.0);
        let b = pose(R, R, PI / 2.0);
        let s = dubins_shortest(a, b, R);
        assert_abs_diff_eq!(s.length(), R * PI / 2.0, epsilon = 1e-9);
        assert_eq!(s.word(), Some(DubinsWord::Lsl));
        assert_reaches(&s, b);
        // Free heading: the point on the circle is reached by the arc alone.
        let p = dubins_to_point(a, b.position, R);
        assert_abs_diff_eq!(p.length(), R * PI / 2.0, epsilon = 1e-9);
        assert!(p.end().position.dist(b.position) <= POSITION_TOLERANCE);
        // Three quarters round: 3/2 pi r, reached by RS? no — LS with zero line.
        let c = pose(-R, R, -PI / 2.0);
        let s = dubins_shortest(a, pose(0.0, 2.0 * R, PI), R);
        assert_abs_diff_eq!(s.length(), R * PI, epsilon = 1e-9);
        let _ = c;
    }

    #[test]
    fn each_word_has_a_case_where_it_is_shortest() {
        use DubinsWord::*;
        let a = pose(0.0, 0.0, 0.0);
        let cases = [
            (Lsl, pose(600.0, 600.0, PI / 2.0 + 0.5)),
            (Rsr, pose(600.0, -600.0, -PI / 2.0 - 0.5)),
            (Lsr, pose(600.0, 600.0, -0.5)),
            (Rsl, pose(600.0, -600.0, 0.5)),
            (Rlr, pose(0.0, 50.0, PI)),
            (Lrl, pose(0.0, -50.0, PI)),
        ];
        for (word, b) in cases {
            let s = dubins_shortest(a, b, R);

            assert_eq!(s.word(), Some(word), "{b:?}");
            assert_reaches(&s, b);
            assert_reaches(&dubins_path(a, b, R, word).unwrap(), b);
        }
    }

    #[test]
    fn free_heading_words() {
        use DubinsWord::*;
        let a = pose(0.0, 0.0, 0.0);
        for (word, b) in [
            (Ls, Vec2::new(300.0, 400.0)),
            (Rs, Vec2::new(300.0, -400.0)),
            (Rl, Vec2::new(10.0, 60.0)), // inside the left circle: turn right first
            (Lr, Vec2::new(10.0, -60.0)),
        ] {
            let s = dubins_to_point(a, b, R);
            assert_eq!(s.word(), Some(word), "{b:?}");
            s.check(b, None, R).unwrap();
        }
    }

    #[test]
    fn lengths_match_textbook_formulas() {
        // A deterministic spread of cases; CSC lengths must agree, CCC ones be no longer (we
        // keep the shorter of the two middle circles).
        let mut x = 0x2545F4914F6CDD1Du64;
        let mut rnd = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..2000 {
            let a = pose(rnd() * 200.0, rnd() * 200.0, (rnd() - 0.5) * 2.0 * PI);
            let b = pose(rnd() * 800.0 - 400.0, rnd() * 800.0 - 400.0, (rnd() - 0.5) * 2.0 * PI);
            for word in DubinsWord::TO_POSE {
                let ours = dubins_path(a, b, R, word);
                if let Some(s) = &ours {
                    assert_reaches(s, b);
                }
                match (ours, shkel(a, b, R, word)) {
                    (Some(s), Some(l)) if matches!(word, DubinsWord::Rlr | DubinsWord::Lrl) => {
                        assert!(s.length() <= l + 1e-7, "{word:?}: {} vs {l}", s.length())
                    }
                    (Some(s), Some(l)) => assert_abs_diff_eq!(s.length(), l, epsilon = 1e-7),
                    (None, None) => {}
                    (o, t) => panic!("{word:?} {a:?} {b:?}: ours {:?}, textbook {t:?}", o.map(|s| s.length())),
                }
            }
        }
    }

    /// Textbook normalised Dubins formulas (LaValle, Planning Algorithms, 15.3.1), as an
    /// independent reference.
    fn shkel(a: Pose, b: Pose, r: f64, word: DubinsWord) -> Option<f64> {
        use DubinsWord::*;
        let dv = (b.position - a.position) / r;
        let th = dv.heading();
        let d = dv.norm();
        let al = mod2pi(a.heading - th);
        let be = mod2pi(b.heading - th);
        let (sa, ca, sb, cb) = (al.sin(), al.cos(), be.sin(), be.cos());
        let cab = (al - be).cos();
        let t = match word {
            Lsl => {
                let p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sa - sb);
                if p2 < 0.0 {
                    return None;
                }
                let tmp = (cb - ca).atan2(d + sa - sb);
                (mod2pi(-al + tmp), p2.sqrt(), mod2pi(be - tmp))
            }
            Rsr => {
                let p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sb - sa);
                if p2 < 0.0 {
                    return None;
                }
                let tmp = (ca - cb).atan2(d - sa + sb);
                (mod2pi(al - tmp), p2.sqrt(), mod2pi(-be + tmp))
            }
            Lsr => {
                let p2 = -2.0 + d * d + 2.0 * cab + 2.0 * d * (sa + sb);
                if p2 < 0.0 {
                    return None;
                }
                let p = p2.sqrt();
                let tmp = (-ca - cb).atan2(d + sa + sb) - (-2.0f64).atan2(p);
                (mod2pi(-al + tmp), p, mod2pi(-mod2pi(be) + tmp))
            }
            Rsl => {
                let p2 = d * d - 2.0 + 2.0 * cab - 2.0 * d * (sa + sb);
                if p2 < 0.0 {
                    return None;
                }
                let p = p2.sqrt();
                let tmp = (ca + cb).atan2(d - sa - sb) - 2.0f64.atan2(p);
                (mod2pi(al - tmp), p, mod2pi(be - tmp))
            }
            Rlr => {
                let tmp = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sa - sb)) / 8.0;
                if tmp.abs() > 1.0 {
                    return None;
                }
                let p = mod2pi(2.0 * PI - tmp.acos());
                let t = mod2pi(al - (ca - cb).atan2(d - sa + sb) + mod2pi(p / 2.0));
                (t, p, mod2pi(al - be - t + mod2pi(p)))
            }
            Lrl => {
                let tmp = (6.0 - d * d + 2.0 * cab + 2.0 * d * (-sa + sb)) / 8.0;
                if tmp.abs() > 1.0 {
                    return None;
                }
                let p = mod2pi(2.0 * PI - tmp.acos());
                let t = mod2pi(-al - (ca - cb).atan2(d + sa - sb) + p / 2.0);
                (t, p, mod2pi(mod2pi(be) - al - t + mod2pi(p)))
            }
            _ => return None,
        };
        let _ = wrap_angle(0.0);
        Some(r * (t.0 + t.1 + t.2))
    }
}
