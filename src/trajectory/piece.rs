//! One piece of a trajectory: a straight line or a circular arc flown at a constant turn rate
//! (the unicycle of Eq. 5 with `omega` constant, so `kappa = omega / V` is constant).
//!
//! A piece is evaluated exactly: with `psi(s) = psi_0 + kappa s` the position is
//! `p(s) = p_0 + s · sinc(kappa s / 2) · (cos, sin)(psi_0 + kappa s / 2)` (the chord of the arc),
//! which is also accurate for a nearly straight arc and exact for a line (`kappa = 0`).

use super::Construction;
use crate::geom::{Pose, Vec2, mod2pi, orient, wrap_angle};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Whether a piece is straight or turning (FORMATS.md `kind`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PieceKind {
    /// A straight line (`curvature = 0`).
    Line,
    /// A circular arc (`curvature != 0`).
    Arc,
}

/// A line or a circular arc: the FORMATS.md trajectory piece
/// `{kind, start, heading, length, curvature, construction}`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(into = "PieceRepr", try_from = "PieceRepr")]
pub struct Piece {
    /// Where the piece begins (m).
    pub start: Vec2,
    /// Heading where the piece begins (rad, from +x towards +y).
    pub heading: f64,
    /// Arc length of the piece (m), `>= 0`.
    pub length: f64,
    /// Signed curvature `kappa = omega / V` (1/m): `> 0` turns towards +psi (left), `0` for a line.
    pub curvature: f64,
    /// The construction of SPEC §5 that made the segment this piece belongs to.
    pub construction: Construction,
}

/// The serialised form of a [`Piece`], with its redundant `kind`.
#[derive(Serialize, Deserialize)]
struct PieceRepr {
    kind: PieceKind,
    start: Vec2,
    heading: f64,
    length: f64,
    curvature: f64,
    construction: Construction,
}

impl From<Piece> for PieceRepr {
    fn from(p: Piece) -> Self {
        PieceRepr {
            kind: p.kind(),
            start: p.start,
            heading: p.heading,
            length: p.length,
            curvature: p.curvature,
            construction: p.construction,
        }
    }
}

impl TryFrom<PieceRepr> for Piece {
    type Error = String;
    fn try_from(r: PieceRepr) -> Result<Self, String> {
        let p = Piece {
            start: r.start,
            heading: r.heading,
            length: r.length,
            curvature: r.curvature,
            construction: r.construction,
        };
        if p.kind() != r.kind {
            return Err(format!(
                "piece kind {:?} contradicts its curvature {} 1/m (a line has curvature 0)",
                r.kind, r.curvature
            ));
        }
        Ok(p)
    }
}

/// `sin(x) / x`, 1 at 0. Accurate for every `x` (the relative error of `sin` is one ulp).
#[inline]
fn sinc(x: f64) -> f64 {
    if x == 0.0 { 1.0 } else { x.sin() / x }
}

/// Newton steps that polish a crossing found in closed form (see [`Piece::crossings`]).
const CROSSING_NEWTON_STEPS: usize = 2;

impl Piece {
    /// A piece from its start pose, length (m) and signed curvature (1/m).
    #[inline]
    pub fn new(start: Pose, length: f64, curvature: f64, construction: Construction) -> Self {
        Piece { start: start.position, heading: start.heading, length, curvature, construction }
    }

    /// Line or arc.
    #[inline]
    pub fn kind(&self) -> PieceKind {
        if self.curvature == 0.0 { PieceKind::Line } else { PieceKind::Arc }
    }

    /// The pose where the piece begins.
    #[inline]
    pub fn start_pose(&self) -> Pose {
        Pose::new(self.start, self.heading)
    }

    /// Signed turn of the heading along the piece, `kappa · length` (rad).
    #[inline]
    pub fn sweep(&self) -> f64 {
        self.curvature * self.length
    }

    /// Turn radius `1 / |kappa|` (m); infinite for a line.
    #[inline]
    pub fn radius(&self) -> f64 {
        1.0 / self.curvature.abs()
    }

    /// Centre of the arc's circle (m); `None` for a line.
    #[inline]
    pub fn center(&self) -> Option<Vec2> {
        (self.curvature != 0.0)
            .then(|| self.start + Vec2::from_heading(self.heading).perp() / self.curvature)
    }

    /// Exact pose at arc length `s` (m) from the piece's start. `s` is meant to lie in
    /// `[0, length]`; outside it the same line or circle is extrapolated. The heading is wrapped
    /// to `(-pi, pi]`.
    #[inline]
    pub fn pose_at(&self, s: f64) -> Pose {
        let half = 0.5 * self.curvature * s;
        let chord = s * sinc(half);
        Pose::new(
            self.start + Vec2::from_heading(self.heading + half) * chord,
            wrap_angle(self.heading + self.curvature * s),
        )
    }

    /// Arc length of one full turn, `2π / |kappa|` (m); infinite for a line.
    #[inline]
    pub fn turn_length(&self) -> f64 {
        std::f64::consts::TAU / self.curvature.abs()
    }

    /// The pose where the piece ends.
    #[inline]
    pub fn end(&self) -> Pose {
        self.pose_at(self.length)
    }

    /// The arc length `s` in `[s0, s1]` (m) of the piece's point nearest `p`, with that
    /// distance (m): a local minimum of the distance, which the exposure quadrature uses to place
    /// its panels around a close pass. For a line, the clamped projection; for an arc, the point
    /// on the ray from the centre through `p` if the stretch reaches it, else the nearer end (an
    /// arc of more than a turn reaches every angle; its first such point is taken).
    pub fn closest_approach(&self, p: Vec2, s0: f64, s1: f64) -> (f64, f64) {
        let at = |s: f64| (s, self.pose_at(s).position.dist(p));
        if !(s1 > s0) {
            return at(s0);
        }
        // A line, or an arc so flat over the stretch that it is one within rounding.
        let Some(c) = self.center().filter(|_| !((self.curvature * s1.abs().max(s0.abs())).abs() < 1e-9)) else {
            return at((p - self.start).dot(Vec2::from_heading(self.heading)).clamp(s0, s1));
        };
        let r = p - c;
        let (first, last) = (at(s0), at(s1));
        let ends = if first.1 <= last.1 { first } else { last };
        if r.norm2() == 0.0 {
            return first; // at the centre every point is as near
        }
        // The start lies at angle theta0 from the centre; the angle grows by kappa per metre.
        let k = self.curvature;
        let theta0 = (self.start - c).heading();
        let period = self.turn_length();
        let mut s = mod2pi(k.signum() * (r.heading() - theta0)) / k.abs();
        // The first such point at or after s0 (s0 may be negative for an extrapolated stretch).
        if s < s0 {
            s += ((s0 - s) / period).ceil() * period;
        }
        if s <= s1 {
            let inner = at(s);
            if inner.1 <= ends.1 {
                return inner;
            }
        }
        ends
    }

    /// Arc lengths `s` in `[0, length]` (m) where the piece crosses the full line through `e0`
    /// and `e1`, written into `out`; returns how many (0–2). A piece lying on the line reports
    /// none. Lines are solved exactly; arcs in closed form (`sin(beta) = q`), then polished by
    /// Newton steps on the exact [`Piece::pose_at`], so nearly straight arcs stay accurate.
    pub fn crossings(&self, e0: Vec2, e1: Vec2, out: &mut [f64; 2]) -> usize {
        let Some(u) = (e1 - e0).normalized() else { return 0 };
        let n = u.perp();
        let h0 = n.dot(self.start - e0);
        let mut count = 0;
        if self.curvature == 0.0 {
            let rate = n.dot(Vec2::from_heading(self.heading));
            if rate != 0.0 {
                let s = -h0 / rate;
                if (0.0..=self.length).contains(&s) {
                    out[0] = s;
                    count = 1;
                }
            }
            return count;
        }
        // f(s) = n·(p(s) − e0) = h0 + (sin(alpha + kappa s) − sin(alpha)) / kappa, alpha = psi0 − phi.
        let k = self.curvature;
        let alpha = self.heading - n.heading();
        let q = alpha.sin() - k * h0;
        if !(-1.0..=1.0).contains(&q) {
            return 0;
        }
        let b1 = q.asin();
        let period = self.turn_length();
        for beta in [b1, PI - b1] {
            let mut s = mod2pi(k.signum() * (beta - alpha)) / k.abs();
            for _ in 0..CROSSING_NEWTON_STEPS {
                let p = self.pose_at(s);
                let f = n.dot(p.position - e0);
                let df = n.dot(Vec2::from_heading(p.heading));
                if df == 0.0 {
                    break;
                }
                s -= f / df;
            }
            if s < 0.0 && s > -1e-9 * period {
                s = 0.0;
            }
            if (0.0..=self.length).contains(&s) && (count == 0 || out[0] != s) {
                out[count] = s;
                count += 1;
            }
            if q.abs() == 1.0 {
                break; // tangent: one root
            }
        }
        count
    }

    /// Exact length (m) of the part of this piece inside the triangle `a, b, c` (either
    /// orientation; its boundary counts as inside, which changes nothing since it has measure
    /// zero for a transversal piece). Allocation-free.
    ///
    /// Method: an arc of more than one full turn is cut into turns first. The crossings of the
    /// piece with the three edge lines then split `[0, length]` into at most 7 intervals on each of which the piece is wholly inside or outside; the midpoint of
    /// each decides, with exact orientation predicates.
    pub fn length_inside_triangle(&self, a: Vec2, b: Vec2, c: Vec2) -> f64 {
        self.chunks().map(|p| p.length_inside_triangle_once(a, b, c)).sum()
    }

    /// The piece cut into consecutive pieces that each turn by at most one full turn (so each
    /// crosses a line at most twice). A line or an arc of at most one turn is its own only chunk.
    fn chunks(&self) -> impl Iterator<Item = Piece> + '_ {
        let period = self.turn_length();
        let n = if self.length <= period { 1 } else { (self.length / period).ceil() as usize };
        (0..n).map(move |i| {
            let s0 = i as f64 * period.min(self.length);
            let s1 = if i + 1 == n { self.length } else { (i + 1) as f64 * period };
            let start = if i == 0 { self.start_pose() } else { self.pose_at(s0) };
            Piece::new(start, s1 - s0, self.curvature, self.construction)
        })
    }

    fn length_inside_triangle_once(&self, a: Vec2, b: Vec2, c: Vec2) -> f64 {
        let tri = [a, b, c];
        let mut cuts = [0.0f64; 8];
        let mut n = 0;
        cuts[n] = 0.0;
        n += 1;
        let mut buf = [0.0; 2];
        for i in 0..3 {
            let k = self.crossings(tri[i], tri[(i + 1) % 3], &mut buf);
            cuts[n..n + k].copy_from_slice(&buf[..k]);
            n += k;
        }
        cuts[n] = self.length;
        n += 1;
        let cuts = &mut cuts[..n];
        cuts.sort_unstable_by(f64::total_cmp);
        let mut inside = 0.0;
        for w in cuts.windows(2) {
            let (s0, s1) = (w[0], w[1]);
            if s1 > s0 && point_in_convex(&tri, self.pose_at(0.5 * (s0 + s1)).position) {
                inside += s1 - s0;
            }
        }
        inside
    }

    /// Exact length (m) of the part of this piece inside a convex polygon given by its vertices
    /// in order (either orientation). Same method as [`Piece::length_inside_triangle`]; allocates
    /// one small buffer of `2 · vertices + 2` arc lengths.
    pub fn length_inside_convex_polygon(&self, polygon: &[Vec2]) -> f64 {
        if polygon.len() < 3 {
            return 0.0;
        }
        self.chunks().map(|p| p.length_inside_convex_polygon_once(polygon)).sum()
    }

    fn length_inside_convex_polygon_once(&self, polygon: &[Vec2]) -> f64 {
        let mut cuts = Vec::with_capacity(2 * polygon.len() + 2);
        cuts.push(0.0);
        let mut buf = [0.0; 2];
        for i in 0..polygon.len() {
            let k = self.crossings(polygon[i], polygon[(i + 1) % polygon.len()], &mut buf);
            cuts.extend_from_slice(&buf[..k]);
        }
        cuts.push(self.length);
        cuts.sort_unstable_by(f64::total_cmp);
        cuts.windows(2)
            .filter(|w| w[1] > w[0])
            .filter(|w| point_in_convex(polygon, self.pose_at(0.5 * (w[0] + w[1])).position))
            .map(|w| w[1] - w[0])
            .sum()
    }
}

/// `p` inside or on the convex polygon (either orientation), by exact orientation signs.
fn point_in_convex(polygon: &[Vec2], p: Vec2) -> bool {
    let (mut pos, mut neg) = (false, false);
    for i in 0..polygon.len() {
        let o = orient(polygon[i], polygon[(i + 1) % polygon.len()], p);
        pos |= o > 0.0;
        neg |= o < 0.0;
    }
    !(pos && neg)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;
    use std::f64::consts::FRAC_PI_2;

    fn arc(x: f64, y: f64, psi: f64, len: f64, k: f64) -> Piece {
        Piece::new(Pose::new(Vec2::new(x, y), psi), len, k, Construction::Eq6)
    }

    #[test]
    fn quarter_circle_ends_where_expected() {
        let p = arc(0.0, 0.0, 0.0, 100.0 * FRAC_PI_2, 0.01);
        let e = p.end();
        assert_abs_diff_eq!(e.position.x, 100.0, epsilon = 1e-12);
        assert_abs_diff_eq!(e.position.y, 100.0, epsilon = 1e-12);
        assert_abs_diff_eq!(e.heading, FRAC_PI_2, epsilon = 1e-15);
        assert_abs_diff_eq!(p.center().unwrap().y, 100.0, epsilon = 1e-12);
        let r = arc(0.0, 0.0, 0.0, 100.0 * FRAC_PI_2, -0.01).end();
        assert_abs_diff_eq!(r.position.y, -100.0, epsilon = 1e-12);
    }

    #[test]
    fn pose_matches_integrated_unicycle() {
        // Euler–midpoint integration of Eq. 5 against the closed form.
        let p = arc(10.0, -5.0, 0.7, 400.0, -0.004);
        let (mut x, mut y, mut psi) = (10.0f64, -5.0f64, 0.7f64);
        let n = 400_000;
        let ds = 400.0 / n as f64;
        for _ in 0..n {
            let m = psi + 0.5 * p.curvature * ds;
            x += ds * m.cos();
            y += ds * m.sin();
            psi += p.curvature * ds;
        }
        let e = p.end();
        assert_abs_diff_eq!(e.position.x, x, epsilon = 1e-6);
        assert_abs_diff_eq!(e.position.y, y, epsilon = 1e-6);
    }

    #[test]
    fn length_inside_triangle_line() {
        let p = arc(-10.0, 1.0, 0.0, 30.0, 0.0);
        let l = p.length_inside_triangle(Vec2::new(0.0, 0.0), Vec2::new(10.0, 0.0), Vec2::new(0.0, 10.0));
        assert_abs_diff_eq!(l, 9.0, epsilon = 1e-12);
        // Fully inside, and reversed orientation.
        let q = arc(1.0, 1.0, 0.0, 2.0, 0.0);
        let l = q.length_inside_triangle(Vec2::new(0.0, 10.0), Vec2::new(10.0, 0.0), Vec2::new(0.0, 0.0));
        assert_abs_diff_eq!(l, 2.0, epsilon = 1e-12);
    }

    #[test]
    fn length_inside_square_full_circle() {
        // A full circle of radius 10 about the origin inside a square [-5,5]^2 … compare with
        // the analytic value: the circle is outside the square entirely (r > 5√2? no: 10 > 7.07).
        let c = arc(0.0, -10.0, 0.0, std::f64::consts::TAU * 10.0, 0.1);
        let sq = [Vec2::new(-5.0, -5.0), Vec2::new(5.0, -5.0), Vec2::new(5.0, 5.0), Vec2::new(-5.0, 5.0)];
        assert_eq!(c.length_inside_convex_polygon(&sq), 0.0);
        // Square [-8,8]^2: each side cuts the circle; the inside arcs subtend 4 · 2 · acos(8/10)... no:
        // the circle is outside where |x| > 8 or |y| > 8; each cap subtends 2 acos(0.8).
        let sq = [Vec2::new(-8.0, -8.0), Vec2::new(8.0, -8.0), Vec2::new(8.0, 8.0), Vec2::new(-8.0, 8.0)];
        let expect = 10.0 * (std::f64::consts::TAU - 4.0 * 2.0 * 0.8f64.acos());
        assert_abs_diff_eq!(c.length_inside_convex_polygon(&sq), expect, epsilon = 1e-9);
        // Triangle version on one quarter: half the square is the triangle (-8,-8),(8,-8),(8,8).
        let t = c.length_inside_triangle(sq[0], sq[1], sq[2]);
        let u = c.length_inside_triangle(sq[0], sq[2], sq[3]);
        assert_abs_diff_eq!(t + u, expect, epsilon = 1e-9);
    }

    #[test]
    fn nearly_straight_arc_crossings_are_accurate() {
        let p = arc(0.0, 0.0, 0.0, 1000.0, 1e-12);
        let mut out = [0.0; 2];
        let n = p.crossings(Vec2::new(300.0, -1.0), Vec2::new(300.0, 1.0), &mut out);
        assert_eq!(n, 1);
        assert_abs_diff_eq!(out[0], 300.0, epsilon = 1e-9);
    }

    #[test]
    fn serialises_with_kind() {
        let p = arc(1.0, 2.0, 0.5, 3.0, 0.0);
        let s = serde_json::to_string(&p).unwrap();
        assert_eq!(
            s,
            r#"{"kind":"line","start":[1.0,2.0],"heading":0.5,"length":3.0,"curvature":0.0,"construction":"eq6"}"#
        );
        let back: Piece = serde_json::from_str(&s).unwrap();
        assert_eq!(back, p);
        assert!(serde_json::from_str::<Piece>(&s.replace("\"line\"", "\"arc\"")).is_err());
    }
}
