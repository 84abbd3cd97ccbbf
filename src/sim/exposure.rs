//! Exposure along a flown track (SPEC §6): `∫ J(p(t)) dt` with the threats known at that moment.
//!
//! A UAV flies at constant speed `V`, so over a stretch of one piece `∫ J dt = (1/V) ∫ J(p(s)) ds`.
//! Each stretch is integrated by **globally adaptive Gauss–Kronrod (7, 15)** quadrature: the
//! stretch is split into panels, each panel's error is estimated by `|K15 − G7|`, and the panel of
//! the largest error is bisected until the summed error is at most [`EXPOSURE_REL_TOL`] times the
//! integral (or [`EXPOSURE_MAX_PANELS`] panels are used; the result then still carries its error
//! estimate). `J` is smooth away from the threats (a UAV never flies through one: waypoints are
//! midpoints), so the rule converges fast; near a close pass the bisection concentrates there.
//!
//! The 15 nodes of a panel are evaluated together, as one group of the threat field's tree
//! ([`ThreatField::costs_group`]): one traversal for the panel instead of one per node, about
//! 2.5× less work per value on the 10,000-threat batch benchmark. The panel's values then
//! depend (in their last bits, within the field's certified 1e-6) on the panel, never on the
//! thread count.

use crate::trajectory::Piece;
use crate::field::ThreatField;

/// Relative tolerance of every exposure integral.
pub const EXPOSURE_REL_TOL: f64 = 1e-6;
/// Largest number of panels per integrated stretch.
pub const EXPOSURE_MAX_PANELS: usize = 2000;
/// Initial panels per stretch (more for long stretches: one per [`EXPOSURE_PANEL_LENGTH`]).
pub const EXPOSURE_PANEL_LENGTH: f64 = 500.0;

/// Kronrod abscissae on [-1, 1] (non-negative half, descending) and weights; Gauss weights for
/// the odd-indexed abscissae (the 7-point Gauss rule).
const XK: [f64; 8] = [
    0.991_455_371_120_812_6,
    0.949_107_912_342_758_5,
    0.864_864_423_359_769_1,
    0.741_531_185_599_394_4,
    0.586_087_235_467_691_1,
    0.405_845_151_377_397_2,
    0.207_784_955_007_898_5,
    0.0,
];
const WK: [f64; 8] = [
    0.022_935_322_010_529_22,
    0.063_092_092_629_978_55,
    0.104_790_010_322_250_2,
    0.140_653_259_715_525_9,
    0.169_004_726_639_267_9,
    0.190_350_578_064_785_4,
    0.204_432_940_075_298_9,
    0.209_482_141_084_727_8,
];
const WG: [f64; 4] = [
    0.129_484_966_168_869_7,
    0.279_705_391_489_276_7,
    0.381_830_050_505_118_9,
    0.417_959_183_673_469_4,
];

/// Nodes of one Gauss–Kronrod (7, 15) panel.
pub const PANEL_NODES: usize = 15;
const _: () = assert!(PANEL_NODES <= crate::field::GROUP_MAX, "a panel's nodes are one field group");

/// The nodes of the panel `[a, b]`: the centre, then `c − x_i, c + x_i` for each abscissa.
fn panel_nodes(a: f64, b: f64) -> [f64; PANEL_NODES] {
    let c = 0.5 * (a + b);
    let h = 0.5 * (b - a);
    let mut x = [c; PANEL_NODES];
    for i in 0..7 {
        x[1 + 2 * i] = c - h * XK[i];
        x[2 + 2 * i] = c + h * XK[i];
    }
    x
}

/// One Gauss–Kronrod panel on `[a, b]` from the integrand at its nodes ([`panel_nodes`]
/// order): (K15 estimate, |K15 − G7|).
fn gk15(f: &[f64; PANEL_NODES], a: f64, b: f64) -> (f64, f64) {
    let h = 0.5 * (b - a);
    let mut k = WK[7] * f[0];
    let mut g = WG[3] * f[0];
    for i in 0..7 {
        let s = f[1 + 2 * i] + f[2 + 2 * i];
        k += WK[i] * s;
        if i % 2 == 1 {
            g += WG[i / 2] * s;
        }
    }
    (k * h, ((k - g) * h).abs())
}

/// `∫_a^b f` by globally adaptive Gauss–Kronrod (7, 15) to relative tolerance `rel_tol`:
/// (value, error estimate).
pub fn integrate(mut f: impl FnMut(f64) -> f64, a: f64, b: f64, rel_tol: f64, initial_panels: usize) -> (f64, f64) {
    integrate_panels(|x, out| *out = x.map(&mut f), a, b, rel_tol, initial_panels)
}

/// [`integrate`] with the integrand evaluated a panel at a time: `f(nodes, values)` fills the
/// values at the panel's [`PANEL_NODES`] nodes (so that they can be evaluated together).
pub fn integrate_panels(
    mut f: impl FnMut(&[f64; PANEL_NODES], &mut [f64; PANEL_NODES]),
    a: f64,
    b: f64,
    rel_tol: f64,
    initial_panels: usize,
) -> (f64, f64) {
    if !(b > a) {
        return (0.0, 0.0);
    }
    let mut values = [0.0; PANEL_NODES];
    let mut panel = |lo: f64, hi: f64| {
        f(&panel_nodes(lo, hi), &mut values);
        gk15(&values, lo, hi)
    };
    let n0 = initial_panels.clamp(1, EXPOSURE_MAX_PANELS);
    let mut panels: Vec<(f64, f64, f64, f64)> = Vec::with_capacity(n0 + 16);
    for i in 0..n0 {
        let lo = a + (b - a) * i as f64 / n0 as f64;
        let hi = if i + 1 == n0 { b } else { a + (b - a) * (i + 1) as f64 / n0 as f64 };
        let (v, e) = panel(lo, hi);
        panels.push((lo, hi, v, e));
    }
    loop {
        let total: f64 = panels.iter().map(|p| p.2).sum();
        let err: f64 = panels.iter().map(|p| p.3).sum();
        if !(err > rel_tol * total.abs()) || !total.is_finite() || panels.len() >= EXPOSURE_MAX_PANELS {
            return (total, err);
        }
        // Bisect the worst panel (first of the largest, for determinism).
        let (w, _) = panels
            .iter()
            .enumerate()
            .fold((0, -1.0), |(bi, be), (i, p)| if p.3 > be { (i, p.3) } else { (bi, be) });
        let (lo, hi, _, _) = panels[w];
        let mid = 0.5 * (lo + hi);
        if !(mid > lo && mid < hi) {
            return (total, err); // cannot split further in floating point
        }
        let (v1, e1) = panel(lo, mid);
        let (v2, e2) = panel(mid, hi);
        panels[w] = (lo, mid, v1, e1);
        panels.push((mid, hi, v2, e2));
    }
}

/// `∫ J ds` (1/m³ · m, strength units) along `piece` from arc length `s0` to `s1` (m), to
/// [`EXPOSURE_REL_TOL`]. Divide by the speed for `∫ J dt`. The nodes of each panel are
/// evaluated together ([`ThreatField::costs_group`]: one traversal of the field's tree).
pub fn piece_exposure(field: &ThreatField, piece: &Piece, s0: f64, s1: f64) -> f64 {
    if field.is_empty() {
        return 0.0;
    }
    let n = ((s1 - s0) / EXPOSURE_PANEL_LENGTH).ceil().max(1.0) as usize;
    let mut points = [crate::geom::Vec2::ZERO; PANEL_NODES];
    let f = |s: &[f64; PANEL_NODES], out: &mut [f64; PANEL_NODES]| {
        for (p, &s) in points.iter_mut().zip(s) {
            *p = piece.pose_at(s).position;
        }
        field.costs_group(&points, out);
    };
    integrate_panels(f, s0, s1, EXPOSURE_REL_TOL, n).0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Vec2;
    use crate::scenario::Threat;

    #[test]
    fn gauss_kronrod_integrates_polynomials_and_peaks() {
        let (v, _) = integrate(|x| x.powi(5), 0.0, 2.0, 1e-12, 1);
        assert!((v - 64.0 / 6.0).abs() < 1e-12);
        // A 1/d^4 pass at 10 m: ∫ dx / (x² + 100)² over R = π / (2 · 1000).
        let (v, _) = integrate(|x| 1.0 / (x * x + 100.0).powi(2), -1e4, 1e4, 1e-9, 1);
        let want = std::f64::consts::PI / 2000.0;
        assert!(((v - want) / want).abs() < 1e-8, "{v} vs {want}");
    }

    #[test]
    fn exposure_of_a_straight_pass_matches_the_closed_form() {
        let field = ThreatField::new(&[Threat { position: Vec2::new(500.0, 100.0), strength: 2.0 }]);
        let line = Piece::new(crate::geom::Pose::new(Vec2::new(0.0, 0.0), 0.0), 1000.0, 0.0, crate::trajectory::Construction::Eq6);
        // ∫_{-500}^{500} 2 / (x² + 100²)² dx, closed form of ∫ dx/(x²+a²)².
        let a: f64 = 100.0;
        let prim = |x: f64| x / (2.0 * a * a * (x * x + a * a)) + (x / a).atan() / (2.0 * a.powi(3));
        let want = 2.0 * (prim(500.0) - prim(-500.0));
        let got = piece_exposure(&field, &line, 0.0, 1000.0);
        assert!(((got - want) / want).abs() < 1e-6, "{got} vs {want}");
    }
}
