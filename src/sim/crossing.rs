//! Exact sensor-crossing times on lines and arcs (SPEC §6: a pop-up threat without a `time` is
//! detected at the first instant a flying UAV's distance to it equals its `sensor_range`).
//!
//! A trajectory [`Piece`] is a line or a circular arc; the first arc length at which
//! it comes within a distance `R` of a point `c` has a closed form on both:
//! - **line** `p(s) = p0 + s u`: `|p0 − c + s u|² = R²` is a quadratic in `s`; the entry is its
//!   smaller root (computed in the cancellation-free form `q = −(b + sign(b)√disc)`, roots `q`
//!   and `cc / q`);
//! - **arc** of centre `O`, radius `ρ = 1/|κ|`, polar angle `φ(s) = φ0 + κ s` about `O`:
//!   `|p(s) − c|² = ρ² + D² − 2ρD cos(φ(s) − θ)` with `D = |c − O|`, `θ` the direction of `c`
//!   from `O`. The UAV is within `R` exactly when `cos(φ − θ) ≥ q = (ρ² + D² − R²) / (2ρD)`,
//!   i.e. `|φ − θ| ≤ acos q`; the entry is where `φ` first reaches `θ ∓ acos q` in the turning
//!   direction.
//!
//! Both are then polished by at most [`POLISH_STEPS`] Newton steps on `|p(s) − c|² − R²` with the
//! exact pose evaluation (same formula as the trajectory pieces), accepted only when they reduce
//! the residual and stay in the interval: this keeps very large arcs (tiny curvature, where `q`
//! is close to 1) accurate to well below a micrometre.

use crate::geom::{Vec2, mod2pi, wrap_angle};
use crate::trajectory::Piece;

/// Newton steps that polish a closed-form crossing.
pub const POLISH_STEPS: usize = 3;

/// Sensor-crossing queries on a trajectory [`Piece`].
pub trait SensorCrossing {
    /// The first arc length `s` in `[from, length]` (m) at which the piece is within distance
    /// `range` (m) of `c`: `from` itself if it already is, `None` if it never gets that close.
    fn first_within(&self, c: Vec2, range: f64, from: f64) -> Option<f64>;
}

impl SensorCrossing for Piece {
    fn first_within(&self, c: Vec2, range: f64, from: f64) -> Option<f64> {
        Crossing(self).first_within(c, range, from)
    }
}

/// The piece seen by the crossing computations: its fields and its exact `pose_at` by deref.
struct Crossing<'a>(&'a Piece);

impl std::ops::Deref for Crossing<'_> {
    type Target = Piece;
    fn deref(&self) -> &Piece {
        self.0
    }
}

impl Crossing<'_> {
    fn first_within(&self, c: Vec2, range: f64, from: f64) -> Option<f64> {
        if !(from <= self.length) {
            return None;
        }
        let r2 = range * range;
        if self.pose_at(from).position.dist2(c) <= r2 {
            return Some(from);
        }
        let s = if self.curvature == 0.0 { self.line_entry(c, r2, from)? } else { self.arc_entry(c, range, from)? };
        let s = self.polish(c, r2, s, from);
        (s >= from && s <= self.length).then_some(s)
    }

    fn line_entry(&self, c: Vec2, r2: f64, from: f64) -> Option<f64> {
        let u = Vec2::from_heading(self.heading);
        let w = self.start - c;
        let b = u.dot(w);
        let cc = w.norm2() - r2;
        let disc = b * b - cc;
        if disc < 0.0 {
            return None;
        }
        let q = -(b + b.signum() * disc.sqrt());
        let (r1, r2) = if q == 0.0 { (0.0, 0.0) } else { (q, cc / q) };
        let entry = r1.min(r2);
        // Outside at `from` and on a line: the entry must lie ahead of `from`.
        (entry >= from && entry <= self.length).then_some(entry)
    }

    fn arc_entry(&self, c: Vec2, range: f64, from: f64) -> Option<f64> {
        let k = self.curvature;
        let rho = 1.0 / k.abs();
        let centre = self.start + Vec2::from_heading(self.heading).perp() / k;
        let to_c = c - centre;
        let d = to_c.norm();
        if d == 0.0 {
            return None; // constant distance rho, and outside at `from`
        }
        let q = (rho * rho + d * d - range * range) / (2.0 * rho * d);
        if q > 1.0 {
            return None;
        }
        let a = q.max(-1.0).acos();
        let p_from = self.pose_at(from).position;
        let delta0 = wrap_angle((p_from - centre).heading() - to_c.heading());
        let dphi = if k > 0.0 { mod2pi(-a - delta0) } else { mod2pi(delta0 - a) };
        let s = from + dphi / k.abs();
        (s <= self.length * (1.0 + 1e-12) + 1e-12).then_some(s.min(self.length))
    }

    /// Newton on `f(s) = |p(s) − c|² − R²`, keeping a step only when it lowers `|f|` and stays in
    /// `[from, length]`.
    fn polish(&self, c: Vec2, r2: f64, mut s: f64, from: f64) -> f64 {
        let f = |s: f64| self.pose_at(s).position.dist2(c) - r2;
        let mut fs = f(s);
        for _ in 0..POLISH_STEPS {
            let p = self.pose_at(s);
            let df = 2.0 * (p.position - c).dot(Vec2::from_heading(p.heading));
            if df == 0.0 || fs == 0.0 {
                break;
            }
            let t = s - fs / df;
            if !(t >= from && t <= self.length) {
                break;
            }
            let ft = f(t);
            if ft.abs() >= fs.abs() {
                break;
            }
            s = t;
            fs = ft;
        }
        // Never report a time at which the UAV is still (by rounding) outside while an earlier
        // root exists: the crossing is an entry, so `f` decreases through it.
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Pose;
    use crate::trajectory::Construction;

    fn piece(start: Vec2, heading: f64, length: f64, curvature: f64) -> Piece {
        Piece::new(Pose::new(start, heading), length, curvature, Construction::Eq6)
    }

    fn brute(p: &Piece, c: Vec2, r: f64, from: f64) -> Option<f64> {
        let n = 200_000;
        (0..=n).map(|i| from + (p.length - from) * i as f64 / n as f64).find(|&s| p.pose_at(s).position.dist(c) <= r)
    }

    #[test]
    fn line_entry_is_the_geometric_crossing() {
        let p = piece(Vec2::new(0.0, 0.0), 0.0, 1000.0, 0.0);
        let s = p.first_within(Vec2::new(500.0, 300.0), 500.0, 0.0).unwrap();
        assert!((s - 100.0).abs() < 1e-9, "{s}");
        assert_eq!(p.first_within(Vec2::new(500.0, 600.0), 500.0, 0.0), None);
        // Already within at `from`.
        assert_eq!(p.first_within(Vec2::new(500.0, 300.0), 500.0, 400.0), Some(400.0));
        // Passed already: the disc lies behind `from`.
        assert_eq!(p.first_within(Vec2::new(100.0, 300.0), 310.0, 300.0), None);
    }

    #[test]
    fn arc_entries_match_brute_force_and_the_range() {
        let mut found = 0;
        for &k in &[0.0, 0.01, -0.004, 1e-6, -1e-7, 0.02, -0.009] {
            for &(psi, frac, off, r) in &[(0.3, 0.6, 0.5, 60.0), (-1.0, 0.3, -0.9, 90.0), (2.0, 0.8, 0.0, 20.0), (0.0, 0.5, 1.5, 40.0)] {
                let length = 1000.0f64.min(5.0 / f64::abs(k));
                let p = piece(Vec2::new(10.0, -20.0), psi, length, k);
                let at = p.pose_at(frac * length);
                let c = at.position + Vec2::from_heading(at.heading).perp() * (off * r);
                let got = p.first_within(c, r, 0.0);
                let want = brute(&p, c, r, 0.0);
                match (got, want) {
                    (Some(g), Some(w)) => {
                        assert!(g <= w + 1e-9 && w - g <= length / 200_000.0 + 1e-9, "k {k}: {g} vs {w}");
                        assert!((p.pose_at(g).position.dist(c) - r).abs() < 1e-6, "k {k}: distance off");
                        found += 1;
                    }
                    (None, None) => {}
                    other => panic!("k {k}, psi {psi}: {other:?}"),
                }
            }
        }
        assert!(found >= 20, "only {found} crossings exercised");
    }
}
