//! Exposure along a flown track (SPEC §6): `∫ J(p(t)) dt` with the threats known at that moment.
//!
//! A UAV flies at constant speed `V`, so over a stretch of one piece `∫ J dt = (1/V) ∫ J(p(s)) ds`.
//! Each stretch is integrated by **globally adaptive Gauss–Kronrod (7, 15)** quadrature: the
//! stretch is split into panels, each panel's error is estimated by `|K15 − G7|`, and the panel of
//! the largest error is bisected until the summed error is at most [`EXPOSURE_REL_TOL`] times the
//! integral (or [`EXPOSURE_MAX_PANELS`] panels are used; the result then still carries its error
//! estimate). `J` is smooth away from the threats (a UAV never flies through one: waypoints are
//! midpoints), so the rule converges fast. A close pass is a peak about as wide as its distance,
//! which equal panels can straddle unseen where other threats dominate the integrand, so the
//! initial panels are graded around every pass closer than an eighth of a panel
//! (`close_pass_breaks`); the bisection then refines what remains. Those peaks are the work of
//! a few threats: [`piece_exposure`] integrates the threats within a panel's length of the
//! stretch (its near set) apart, by their direct sum, and the rest of the field, smooth at the
//! panel's scale, on one panel of field values per initial panel (mostly).
//!
//! The 15 nodes of a panel are evaluated together, as one group of the threat field's tree
//! ([`ThreatField::costs_group`]): one traversal for the panel instead of one per node, about
//! 2.5× less work per value on the 10,000-threat batch benchmark. The panel's values then
//! depend (in their last bits, within the field's certified 1e-6) on the panel, never on the
//! thread count.

use crate::field::{ThreatField, threat_cost_direct};
use crate::geom::Vec2;
use crate::scenario::Threat;
use crate::trajectory::Piece;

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

/// `∫_a^b f` by globally adaptive Gauss–Kronrod (7, 15) to relative tolerance `rel_tol`,
/// starting from `initial_panels` equal panels: (value, error estimate).
pub fn integrate(mut f: impl FnMut(f64) -> f64, a: f64, b: f64, rel_tol: f64, initial_panels: usize) -> (f64, f64) {
    let breaks = uniform_breaks(a, b, initial_panels);
    integrate_panels(|x, out| *out = x.map(&mut f), &breaks, rel_tol)
}

/// `n` (at least 1, at most [`EXPOSURE_MAX_PANELS`]) equal panels of `[a, b]`: their `n + 1` ends.
fn uniform_breaks(a: f64, b: f64, n: usize) -> Vec<f64> {
    let n = n.clamp(1, EXPOSURE_MAX_PANELS);
    let mut v: Vec<f64> = (0..n).map(|i| a + (b - a) * i as f64 / n as f64).collect();
    v.push(b);
    v
}

/// [`integrate`] over the initial panels between consecutive `breaks` (ascending, first `a`,
/// last `b`), with the integrand evaluated a panel at a time: `f(nodes, values)` fills the
/// values at the panel's [`PANEL_NODES`] nodes (so that they can be evaluated together).
pub fn integrate_panels(
    f: impl FnMut(&[f64; PANEL_NODES], &mut [f64; PANEL_NODES]),
    breaks: &[f64],
    rel_tol: f64,
) -> (f64, f64) {
    integrate_panels_beside(f, breaks, rel_tol, 0.0)
}

/// [`integrate_panels`] for one part of a sum whose other parts add up to `beside` (≥ 0): the
/// error is held to `rel_tol` of the whole, `|total| + beside`, not of this part alone.
fn integrate_panels_beside(
    mut f: impl FnMut(&[f64; PANEL_NODES], &mut [f64; PANEL_NODES]),
    breaks: &[f64],
    rel_tol: f64,
    beside: f64,
) -> (f64, f64) {
    let (Some(&a), Some(&b)) = (breaks.first(), breaks.last()) else { return (0.0, 0.0) };
    if !(b > a) {
        return (0.0, 0.0);
    }
    let mut values = [0.0; PANEL_NODES];
    let mut panel = |lo: f64, hi: f64| {
        f(&panel_nodes(lo, hi), &mut values);
        gk15(&values, lo, hi)
    };
    let mut panels: Vec<(f64, f64, f64, f64)> = Vec::with_capacity(breaks.len() + 16);
    for w in breaks.windows(2) {
        if w[1] > w[0] {
            let (v, e) = panel(w[0], w[1]);
            panels.push((w[0], w[1], v, e));
        }
    }
    loop {
        let total: f64 = panels.iter().map(|p| p.2).sum();
        let err: f64 = panels.iter().map(|p| p.3).sum();
        if !(err > rel_tol * (total.abs() + beside)) || !total.is_finite() || panels.len() >= EXPOSURE_MAX_PANELS {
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

/// A threat passing within this fraction of an initial panel's length of the piece gets panel
/// ends graded around its closest approach (`close_pass_breaks`).
pub const CLOSE_PASS_FRACTION: f64 = 0.125;
/// Ratio of the graded panel lengths around a close pass: `4 d, 16 d, 64 d, …` either side of
/// the closest approach at distance `d`, up to the initial panel's length.
const CLOSE_PASS_GRADING: f64 = 4.0;

/// Panel ends of `[s0, s1]` along `piece` for [`piece_exposure`]: equal panels of at most
/// [`EXPOSURE_PANEL_LENGTH`], plus, for every threat whose closest approach `d` to the stretch is
/// under [`CLOSE_PASS_FRACTION`] of that length, ends at the closest approach and at `4 d`,
/// `16 d`, … either side of it.
///
/// Why: `s / d(s)^4` peaks there with a width of about `d`. Equal panels alone put their
/// nodes tens of metres apart, and in a field whose other threats dominate the panel's value a
/// peak a few metres wide between two nodes barely moves the Kronrod–Gauss difference, so the
/// adaptive rule accepted panels that had missed most of a close pass (a third of the integral
/// of a 5 km holding arc passing 0.09 m from a threat on each of its five turns). On graded panels the peak is resolved from
/// the start, each panel a few times its distance from the peak long.
fn close_pass_breaks(field: &ThreatField, piece: &Piece, s0: f64, s1: f64) -> Vec<f64> {
    let h = panel_length(s0, s1);
    let b = stretch_box(piece, s0, s1, CLOSE_PASS_FRACTION * h);
    close_pass_breaks_of(|f| field.for_each_threat_in_box(b, |p, _| f(p)), piece, s0, s1)
}

/// Initial panels of `[s0, s1]`: as many equal ones as needed for at most
/// [`EXPOSURE_PANEL_LENGTH`] each.
fn panel_count(s0: f64, s1: f64) -> usize {
    ((s1 - s0) / EXPOSURE_PANEL_LENGTH).ceil().max(1.0) as usize
}

/// The length of the initial panels of `[s0, s1]` ([`panel_count`]).
fn panel_length(s0: f64, s1: f64) -> f64 {
    (s1 - s0) / panel_count(s0, s1) as f64
}

/// The bounding box of `piece` from `s0` to `s1`, widened by `margin` on every side: every point
/// within `margin` of that stretch lies in it.
fn stretch_box(piece: &Piece, s0: f64, s1: f64, margin: f64) -> [f64; 4] {
    let from = piece.pose_at(s0);
    let sub = Piece { start: from.position, heading: from.heading, length: s1 - s0, ..*piece };
    let b = crate::trajectory::corridor::piece_box(&sub);
    [b[0] - margin, b[1] - margin, b[2] + margin, b[3] + margin]
}

/// [`close_pass_breaks`] over the threats that `threats(f)` calls `f` with (a superset of those
/// near the stretch: the others are skipped).
fn close_pass_breaks_of(threats: impl FnOnce(&mut dyn FnMut(Vec2)), piece: &Piece, s0: f64, s1: f64) -> Vec<f64> {
    let mut breaks = uniform_breaks(s0, s1, panel_count(s0, s1));
    let h = panel_length(s0, s1);
    let reach = CLOSE_PASS_FRACTION * h;
    let before = breaks.len();
    // An arc of more than one turn (a holding circle) passes a threat once per turn.
    let turn = piece.turn_length();
    threats(&mut |p| {
        let mut lo = s0;
        while lo < s1 && breaks.len() < EXPOSURE_MAX_PANELS / 2 {
            let hi = (lo + turn).min(s1);
            let (s, d) = piece.closest_approach(p, lo, hi);
            lo = hi;
            // d = 0: the track runs through the threat; its exposure is infinite whatever the
            // panels, and a panel end there would hide the pole from every node.
            if !(d < reach && d > 0.0) {
                continue;
            }
            breaks.push(s);
            let mut w = CLOSE_PASS_GRADING * d;
            while w < h {
                breaks.extend([s - w, s + w].into_iter().filter(|&x| x > s0 && x < s1));
                w *= CLOSE_PASS_GRADING;
            }
        }
    });
    if breaks.len() > before {
        breaks.retain(|&x| x >= s0 && x <= s1);
        breaks.sort_by(f64::total_cmp);
        breaks.dedup();
    }
    breaks
}

/// `∫ J ds` (1/m³ · m, strength units) along `piece` from arc length `s0` to `s1` (m), to
/// [`EXPOSURE_REL_TOL`]. Divide by the speed for `∫ J dt`.
///
/// *Near and far.* The threats within one initial panel's length of the stretch (at most
/// [`NEAR_MAX`] of them) are its *near* set `N`, and `J = J_N + (J − J_N)`:
///
/// - `∫ J_N ds` sums `N` directly at each node (a few terms), on panels graded around its close
///   passes (`close_pass_breaks`): every peak of the integrand is in this part.
/// - `∫ (J − J_N) ds` evaluates the whole field at each node (the 15 nodes of a panel together,
///   [`ThreatField::costs_group`]: one traversal of the tree) and subtracts `J_N`. What is left
///   has no threat nearer than a panel's length, so it is smooth at the panel's scale and one
///   Gauss–Kronrod panel per initial panel is almost always accepted (Gauss–Kronrod converges
///   like `ρ^(-2n)` for `ρ ≈ 3.7` when the nearest singularity is a panel's length away).
///
/// Its error is held to the tolerance of the whole (`integrate_panels_beside`), so the smooth
/// part is not refined for digits the near part swamps. The field's certified `1e-6` of `J` at
/// each node bounds the far part's error by `1e-6 ∫ J`, as before the split. On the
/// 10,000-threat batch benchmark the pieces are short (160 m on average) and pass between
/// threats 150 m apart: without the split a piece took 1.7 panels of field values, bisected
/// around the threats beside it; with it, one. A stretch with more than [`NEAR_MAX`] threats that
/// near (a dense field) or through a threat is integrated whole, as one part with graded panels.
pub fn piece_exposure(field: &ThreatField, piece: &Piece, s0: f64, s1: f64) -> f64 {
    if field.is_empty() || !(s1 > s0) {
        return 0.0;
    }
    let Some((near, n_near)) = near_set(field, piece, s0, s1) else {
        let breaks = close_pass_breaks(field, piece, s0, s1);
        let f = |s: &[f64; PANEL_NODES], out: &mut [f64; PANEL_NODES]| field_at_nodes(field, piece, s, out, |_| 0.0);
        return integrate_panels(f, &breaks, EXPOSURE_REL_TOL).0;
    };
    let near = &near[..n_near];
    let near_part = if near.is_empty() {
        0.0
    } else {
        let breaks = close_pass_breaks_of(|f| near.iter().for_each(|t| f(t.position)), piece, s0, s1);
        let f = |s: &[f64; PANEL_NODES], out: &mut [f64; PANEL_NODES]| {
            for (o, &s) in out.iter_mut().zip(s) {
                *o = threat_cost_direct(near, piece.pose_at(s).position);
            }
        };
        integrate_panels(f, &breaks, EXPOSURE_REL_TOL).0
    };
    let f = |s: &[f64; PANEL_NODES], out: &mut [f64; PANEL_NODES]| field_at_nodes(field, piece, s, out, |p| threat_cost_direct(near, p));
    let breaks = uniform_breaks(s0, s1, panel_count(s0, s1));
    near_part + integrate_panels_beside(f, &breaks, EXPOSURE_REL_TOL, near_part.abs()).0
}

/// `J` at a panel's nodes `s` along `piece`, evaluated together ([`ThreatField::costs_group`]:
/// one traversal of the field's tree), less `minus(p)` at each node `p`.
fn field_at_nodes(field: &ThreatField, piece: &Piece, s: &[f64; PANEL_NODES], out: &mut [f64; PANEL_NODES], minus: impl Fn(Vec2) -> f64) {
    let points = s.map(|s| piece.pose_at(s).position);
    field.costs_group(&points, out);
    for (o, &p) in out.iter_mut().zip(&points) {
        *o -= minus(p);
    }
}

/// The near set of [`piece_exposure`] (its threats and how many), or `None` when the stretch is
/// to be integrated whole: more than [`NEAR_MAX`] near threats, or a track through one.
fn near_set(field: &ThreatField, piece: &Piece, s0: f64, s1: f64) -> Option<([Threat; NEAR_MAX], usize)> {
    let mut near = [Threat { position: Vec2::ZERO, strength: 0.0 }; NEAR_MAX];
    let mut n = 0;
    field.for_each_threat_in_box(stretch_box(piece, s0, s1, panel_length(s0, s1)), |position, strength| {
        if n < NEAR_MAX {
            near[n] = Threat { position, strength };
        }
        n += 1;
    });
    let through = || near[..n].iter().any(|t| !(piece.closest_approach(t.position, s0, s1).1 > 0.0));
    (n <= NEAR_MAX && !through()).then_some((near, n))
}

/// Most threats in the near set of [`piece_exposure`]: beyond it (a field so dense that more
/// than this many threats lie within a panel's length of a stretch) the stretch is integrated
/// whole.
pub const NEAR_MAX: usize = 48;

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

#[cfg(test)]
mod close_pass_tests {
    use super::*;
    use crate::field::threat_cost_direct;
    use crate::geom::{Pose, Vec2};
    use crate::scenario::Threat;
    use crate::trajectory::Construction;
    use rand::{Rng, SeedableRng};

    /// `∫_0^len s / ((x - x0)² + a²)² dx` (a line along +x, a threat at `(x0, ±a)`): closed form.
    fn pass(len: f64, x0: f64, a: f64, s: f64) -> f64 {
        let prim = |x: f64| x / (2.0 * a * a * (x * x + a * a)) + (x / a).atan() / (2.0 * a.powi(3));
        s * (prim(len - x0) - prim(-x0))
    }

    /// A straight pass at 0.3 m to 100 m from one threat, anywhere along pieces of 0.7 to 20 km,
    /// between two rows of threats that dominate the integrand away from the pass: within the
    /// tolerance of the closed form.
    #[test]
    fn close_straight_passes_match_the_closed_form() {
        for &len in &[700.0, 2000.0, 8000.0, 20000.0] {
            let mut rows = Vec::new();
            let mut x = -1000.0;
            while x < len + 1000.0 {
                rows.push(Threat { position: Vec2::new(x, 400.0), strength: 1.0 });
                rows.push(Threat { position: Vec2::new(x + 150.0, -400.0), strength: 1.0 });
                x += 300.0;
            }
            for &d in &[0.3, 2.0, 10.0, 40.0, 100.0] {
                for k in 0..12 {
                    let x0 = (k as f64 + 0.37) / 12.0 * len;
                    let mut th = rows.clone();
                    th.push(Threat { position: Vec2::new(x0, d), strength: 1.5 });
                    let field = ThreatField::new(&th);
                    let line = Piece::new(Pose::new(Vec2::ZERO, 0.0), len, 0.0, Construction::Eq6);
                    let want: f64 = th.iter().map(|t| pass(len, t.position.x, t.position.y.abs(), t.strength)).sum();
                    let got = piece_exposure(&field, &line, 0.0, len);
                    let e = ((got - want) / want).abs();
                    assert!(e < 2.0 * EXPOSURE_REL_TOL, "len {len}, pass at {d} m, x0 {x0}: {got} vs {want} ({e:.2e})");
                }
            }
        }
    }

    /// Random lines and arcs (arcs of up to five turns: holding circles) through 2,000 random
    /// threats, some passing within centimetres of one: against a reference summed directly and
    /// integrated to 1e-11 from 4 m panels. Before the graded panels, an arc passing 0.09 m from
    /// a threat on each of its turns came out a third short (17 % short with panels graded around
    /// its first turn only).
    ///
    /// Two fields: 2,000 threats (most long pieces have more than [`NEAR_MAX`] near threats and
    /// are integrated whole) and 300 (most are split into near and far parts); both kinds are
    /// checked in each.
    #[test]
    fn random_pieces_through_a_field_match_a_fine_reference() {
        for (n_threats, seed) in [(2000, 7), (300, 8)] {
            random_pieces_in(n_threats, seed);
        }
    }

    fn random_pieces_in(n_threats: usize, seed: u64) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let th: Vec<Threat> = (0..n_threats)
            .map(|_| Threat {
                position: Vec2::new(rng.random_range(0.0..8000.0), rng.random_range(0.0..8000.0)),
                strength: rng.random_range(0.5..2.0),
            })
            .collect();
        let field = ThreatField::new(&th);
        let mut split = [0; 2];
        for k in 0..150 {
            let len = rng.random_range(100.0..8000.0);
            let kappa = if k % 2 == 0 { 0.0 } else { rng.random_range(-0.01..0.01) };
            let start = Pose::new(Vec2::new(rng.random_range(1000.0..7000.0), rng.random_range(1000.0..7000.0)), rng.random_range(-3.0..3.0));
            let p = Piece::new(start, len, kappa, Construction::Eq6);
            if k % 3 != 0 {
                // Most cheaply: only the pieces the generator put near a threat are checked.
                let d = th.iter().map(|t| p.closest_approach(t.position, 0.0, len).1).fold(f64::INFINITY, f64::min);
                if d > 5.0 {
                    continue;
                }
            }
            let got = piece_exposure(&field, &p, 0.0, len);
            split[usize::from(near_set(&field, &p, 0.0, len).is_some())] += 1;
            let (want, _) = integrate(|s| threat_cost_direct(&th, p.pose_at(s).position), 0.0, len, 1e-11, (len / 4.0) as usize);
            let e = ((got - want) / want).abs();
            assert!(e < 2.0 * EXPOSURE_REL_TOL, "{n_threats} threats, piece {k} (length {len}, curvature {kappa}): {got} vs {want} ({e:.2e})");
        }
        assert!(split.iter().all(|&c| c >= 5), "{n_threats} threats: pieces integrated whole, split: {split:?}");
    }

    /// [`Piece::closest_approach`] against dense sampling, on lines and arcs of up to 13 turns.
    #[test]
    fn closest_approach_is_the_sampled_minimum() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        for _ in 0..2000 {
            let len = rng.random_range(10.0..8000.0);
            let kappa = if rng.random_bool(0.3) { 0.0 } else { rng.random_range(-0.01..0.01) };
            let start = Pose::new(Vec2::new(rng.random_range(0.0..100.0), rng.random_range(0.0..100.0)), rng.random_range(-3.0..3.0));
            let p = Piece::new(start, len, kappa, Construction::Eq6);
            let q = Vec2::new(rng.random_range(-3000.0..3000.0), rng.random_range(-3000.0..3000.0));
            let s0 = rng.random_range(0.0..0.5 * len);
            let s1 = rng.random_range(s0..len);
            let (s, d) = p.closest_approach(q, s0, s1);
            let sampled = (0..=20_000).map(|i| p.pose_at(s0 + (s1 - s0) * i as f64 / 20_000.0).position.dist(q)).fold(f64::INFINITY, f64::min);
            assert!(s >= s0 && s <= s1 && d <= sampled + 1e-6 && (p.pose_at(s).position.dist(q) - d).abs() < 1e-9);
        }
    }
}
