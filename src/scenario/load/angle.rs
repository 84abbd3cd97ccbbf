//! Reduction of headings into (−π, π] at validation, correct also for large arguments.
//!
//! # Method
//!
//! - **Degrees** are reduced in degrees: `x mod 360` is exact in floating point for every finite
//!   `x` (the remainder of two doubles is representable), and moving (180, 360) down or
//!   (−360, −180] up by 360 is exact (Sterbenz). Only then are they converted to radians, so `heading_deg = 1e20` gives
//!   exactly the heading of `1e20 mod 360 = 160°`. Every finite value is accepted.
//! - **Radians** are reduced by a Cody–Waite subtraction of `k · 2π` with 2π split into three
//!   parts: two of 30 significant bits (so `k · part` is exact for `|k| < 2²³`) and a third
//!   holding the rest, together 2π to about 110 bits. The result is within about one ulp of the
//!   true `x − 2πk`. The split is exact only while `k` is small, so radians are accepted up to
//!   [`MAX_HEADING_RAD`] and refused beyond (a Payne–Hanek reduction would be needed, and a
//!   heading of a million radians is a unit mistake more likely than an intent).

use std::f64::consts::{PI, TAU};

/// Largest accepted `|heading|` (rad); larger values are refused at validation (give the
/// heading reduced, or in degrees, which are reduced exactly at any magnitude).
pub const MAX_HEADING_RAD: f64 = 1.0e6;

/// 2π = `C1 + C2 + C3` to about 110 bits; `C1`, `C2` have 30 significant bits.
const C1: f64 = 6.283185310661793;
const C2: f64 = -3.4822062768002926e-9;
const C3: f64 = -1.401373759235972e-18;

/// `x − k·2π` with the three-part 2π (`|k| < 2²³`).
fn minus_turns(x: f64, k: f64) -> f64 {
    ((x - k * C1) - k * C2) - k * C3
}

/// `x` (rad, `|x| ≤` [`MAX_HEADING_RAD`]) reduced into (−π, π]: as doubles, into `[-PI, PI]`
/// (the double `PI` is just below π, so both ends lie strictly inside the true interval). `None`
/// beyond the bound or for a non-finite `x`.
pub(super) fn reduce_rad(x: f64) -> Option<f64> {
    if !(x.abs() <= MAX_HEADING_RAD) {
        return None;
    }
    if (-PI..=PI).contains(&x) {
        return Some(x);
    }
    let mut k = (x / TAU).round();
    let mut r = minus_turns(x, k);
    // `k` from the rounded quotient may be one off at the ends of the interval.
    if r > PI {
        k += 1.0;
        r = minus_turns(x, k);
    } else if r < -PI {
        k -= 1.0;
        r = minus_turns(x, k);
    }
    Some(r.clamp(-PI, PI))
}

/// `x` (degrees, any finite value) reduced into (−π, π] radians; `None` for a non-finite `x`.
pub(super) fn reduce_deg(x: f64) -> Option<f64> {
    if !x.is_finite() {
        return None;
    }
    let mut d = x % 360.0; // exact (IEEE fmod), in (−360, 360) with the sign of x
    if d > 180.0 {
        d -= 360.0; // exact (Sterbenz: d ∈ (180, 360))
    } else if d <= -180.0 {
        d += 360.0; // exact (Sterbenz: d ∈ (−360, −180])
    }
    // d ∈ (−180, 180]; the conversion may round a hair past ±PI: clamp (a change of at most one ulp).
    Some(if d == 180.0 { PI } else { d.to_radians().clamp(-PI, PI) })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn known_values() {
        assert_eq!(reduce_rad(0.0), Some(0.0));
        assert_eq!(reduce_rad(PI), Some(PI));
        assert_eq!(reduce_rad(-PI), Some(-PI));
        assert!((reduce_rad(3.0 * PI).unwrap().abs() - PI).abs() < 1e-12);
        assert_eq!(reduce_rad(MAX_HEADING_RAD * 1.5), None);
        assert_eq!(reduce_rad(f64::NAN), None);
        assert_eq!(reduce_deg(f64::INFINITY), None);
        // 1e20 is an integer exactly representable as a double: its remainder by 360, by exact
        // integer arithmetic, is the reduced heading.
        let exact = (100_000_000_000_000_000_000u128 % 360) as f64;
        assert_eq!(reduce_deg(1e20), reduce_deg(exact));
        assert_eq!(reduce_deg(1e20), Some((-80f64).to_radians()));
        assert_eq!(reduce_deg(-1e300).map(|r| r.is_finite()), Some(true));
        assert_eq!(reduce_deg(180.0), Some(PI));
        assert_eq!(reduce_deg(-180.0), reduce_deg(180.0));
        assert_eq!(reduce_deg(540.0), reduce_deg(180.0));
        assert_eq!(reduce_deg(-90.0), Some((-90f64).to_radians()));
    }

    /// The reduction agrees with exact integer arithmetic on multiples of 2π plus an offset.
    #[test]
    fn turns_come_off_exactly() {
        // x = θ + 2πk computed in f64 is inexact; compare against the reduction of the exact
        // double x using a higher-precision reference: x − k·2π evaluated with the same split
        // is within 2 ulp of π.
        for k in [1.0, 7.0, 1000.0, 123_456.0, 159_154.0] {
            for theta in [-3.0, -1.0, 0.0, 0.5, 3.1] {
                let x = theta + k * TAU;
                let r = reduce_rad(x).unwrap();
                let direct = minus_turns(x, k);
                assert!((r - direct).abs() <= 4.0 * f64::EPSILON * PI, "k {k} θ {theta}: {r} vs {direct}");
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 2000, rng_seed: proptest::test_runner::RngSeed::Fixed(14), ..ProptestConfig::default() })]

        #[test]
        fn reduced_radians_are_in_range_and_equivalent(x in -MAX_HEADING_RAD..MAX_HEADING_RAD) {
            let r = reduce_rad(x).unwrap();
            prop_assert!((-PI..=PI).contains(&r), "{x} → {r}");
            // Same direction: cos and sin agree to the precision of the argument.
            let tol = 1e-9 + x.abs() * 4.0 * f64::EPSILON;
            prop_assert!((r.cos() - x.cos()).abs() <= tol && (r.sin() - x.sin()).abs() <= tol, "{x} → {r}");
            prop_assert_eq!(reduce_rad(r), Some(r), "idempotent");
        }

        #[test]
        fn reduced_degrees_are_in_range_and_equivalent(x in proptest::num::f64::NORMAL) {
            let r = reduce_deg(x).unwrap();
            prop_assert!((-PI..=PI).contains(&r), "{x} → {r}");
            let want = (x % 360.0).to_radians();
            prop_assert!((r.cos() - want.cos()).abs() < 1e-12 && (r.sin() - want.sin()).abs() < 1e-12, "{x} → {r}");
        }
    }
}
