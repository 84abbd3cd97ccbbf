//! Plane geometry shared by every stage: points and vectors in metres, poses, angles.
//!
//! Frame (SPEC §1): `x`, `y` in metres; heading `psi` in radians, measured from +x towards +y.
//! Exact orientation and in-circle decisions are not made here: they go through
//! [`robust`] (see [`orient`]) or the Delaunay crate's own predicates.

use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::f64::consts::{PI, TAU};
use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub, SubAssign};

/// Squared norms in `[NORM_FAST_MIN, NORM_FAST_MAX]` take the fast path of [`Vec2::norm`]: the
/// squares are normal numbers there (no gradual underflow), and far from overflow.
const NORM_FAST_MIN: f64 = 1e-290;
/// See [`NORM_FAST_MIN`].
const NORM_FAST_MAX: f64 = 1e290;

/// A point or a vector of the plane, in metres. Serialised as `[x, y]`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Vec2 {
    /// East (m).
    pub x: f64,
    /// North (m).
    pub y: f64,
}

impl Vec2 {
    /// The origin.
    pub const ZERO: Vec2 = Vec2 { x: 0.0, y: 0.0 };

    /// A vector from its components (m).
    #[inline]
    pub const fn new(x: f64, y: f64) -> Self {
        Vec2 { x, y }
    }

    /// The unit vector of heading `psi` (rad): `(cos psi, sin psi)`.
    #[inline]
    pub fn from_heading(psi: f64) -> Self {
        let (s, c) = psi.sin_cos();
        Vec2 { x: c, y: s }
    }

    /// Dot product.
    #[inline]
    pub fn dot(self, o: Vec2) -> f64 {
        self.x * o.x + self.y * o.y
    }

    /// The z component of the cross product `self × o` (> 0 when `o` is counter-clockwise of `self`).
    #[inline]
    pub fn cross(self, o: Vec2) -> f64 {
        self.x * o.y - self.y * o.x
    }

    /// Squared Euclidean norm (m²).
    #[inline]
    pub fn norm2(self) -> f64 {
        self.dot(self)
    }

    /// Euclidean norm (m): `sqrt(x² + y²)`, within 2 ulp of the real norm, where the squares
    /// neither overflow nor lose precision to underflow; `hypot` (libm, four times slower) only
    /// outside that range.
    #[inline]
    pub fn norm(self) -> f64 {
        let s = self.x * self.x + self.y * self.y;
        if (NORM_FAST_MIN..=NORM_FAST_MAX).contains(&s) { s.sqrt() } else { self.x.hypot(self.y) }
    }

    /// Distance to another point (m).
    #[inline]
    pub fn dist(self, o: Vec2) -> f64 {
        (self - o).norm()
    }

    /// Squared distance to another point (m²).
    #[inline]
    pub fn dist2(self, o: Vec2) -> f64 {
        (self - o).norm2()
    }

    /// The vector turned by +90° (towards +psi).
    #[inline]
    pub fn perp(self) -> Vec2 {
        Vec2 { x: -self.y, y: self.x }
    }

    /// The heading of this vector (rad, in `(-pi, pi]`).
    #[inline]
    pub fn heading(self) -> f64 {
        self.y.atan2(self.x)
    }

    /// This vector scaled to unit length; `None` for the zero vector.
    #[inline]
    pub fn normalized(self) -> Option<Vec2> {
        let n = self.norm();
        (n > 0.0 && n.is_finite()).then(|| self / n)
    }

    /// Midpoint of the segment `self`–`o`.
    #[inline]
    pub fn midpoint(self, o: Vec2) -> Vec2 {
        Vec2::new(0.5 * (self.x + o.x), 0.5 * (self.y + o.y))
    }

    /// Both components finite.
    #[inline]
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }

    /// As an array `[x, y]`.
    #[inline]
    pub fn to_array(self) -> [f64; 2] {
        [self.x, self.y]
    }
}

impl From<[f64; 2]> for Vec2 {
    #[inline]
    fn from(a: [f64; 2]) -> Self {
        Vec2::new(a[0], a[1])
    }
}

impl From<Vec2> for [f64; 2] {
    #[inline]
    fn from(v: Vec2) -> Self {
        [v.x, v.y]
    }
}

impl Add for Vec2 {
    type Output = Vec2;
    #[inline]
    fn add(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x + o.x, self.y + o.y)
    }
}

impl AddAssign for Vec2 {
    #[inline]
    fn add_assign(&mut self, o: Vec2) {
        self.x += o.x;
        self.y += o.y;
    }
}

impl Sub for Vec2 {
    type Output = Vec2;
    #[inline]
    fn sub(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x - o.x, self.y - o.y)
    }
}

impl SubAssign for Vec2 {
    #[inline]
    fn sub_assign(&mut self, o: Vec2) {
        self.x -= o.x;
        self.y -= o.y;
    }
}

impl Mul<f64> for Vec2 {
    type Output = Vec2;
    #[inline]
    fn mul(self, k: f64) -> Vec2 {
        Vec2::new(self.x * k, self.y * k)
    }
}

impl Mul<Vec2> for f64 {
    type Output = Vec2;
    #[inline]
    fn mul(self, v: Vec2) -> Vec2 {
        v * self
    }
}

impl Div<f64> for Vec2 {
    type Output = Vec2;
    #[inline]
    fn div(self, k: f64) -> Vec2 {
        Vec2::new(self.x / k, self.y / k)
    }
}

impl Neg for Vec2 {
    type Output = Vec2;
    #[inline]
    fn neg(self) -> Vec2 {
        Vec2::new(-self.x, -self.y)
    }
}

impl Serialize for Vec2 {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        [self.x, self.y].serialize(s)
    }
}

impl<'de> Deserialize<'de> for Vec2 {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        <[f64; 2]>::deserialize(d).map(Vec2::from)
    }
}

/// A position and a heading: the state of the unicycle of Eq. 5 at one instant.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position (m).
    pub position: Vec2,
    /// Heading `psi` (rad), from +x towards +y.
    pub heading: f64,
}

impl Pose {
    /// A pose from a position (m) and a heading (rad).
    #[inline]
    pub const fn new(position: Vec2, heading: f64) -> Self {
        Pose { position, heading }
    }

    /// The unit vector of the heading.
    #[inline]
    pub fn direction(&self) -> Vec2 {
        Vec2::from_heading(self.heading)
    }
}

/// An angle wrapped to `(-pi, pi]` (rad).
#[inline]
pub fn wrap_angle(a: f64) -> f64 {
    let mut r = a.rem_euclid(TAU);
    if r > PI {
        r -= TAU;
    }
    r
}

/// An angle wrapped to `[0, 2 pi)` (rad); the paper's and Dubins' `mod2pi`.
#[inline]
pub fn mod2pi(a: f64) -> f64 {
    let r = a.rem_euclid(TAU);
    if r >= TAU { 0.0 } else { r }
}

/// Exact orientation of the triple `(a, b, c)`: > 0 counter-clockwise, < 0 clockwise, 0 collinear.
///
/// The sign is exact (Shewchuk's adaptive predicate via [`robust::orient2d`]); the magnitude is
/// only an approximation of twice the signed area.
#[inline]
pub fn orient(a: Vec2, b: Vec2, c: Vec2) -> f64 {
    robust::orient2d(
        robust::Coord { x: a.x, y: a.y },
        robust::Coord { x: b.x, y: b.y },
        robust::Coord { x: c.x, y: c.y },
    )
}

/// Exact in-circle test: > 0 when `d` lies strictly inside the circle through the counter-clockwise
/// triangle `(a, b, c)`, 0 on it, < 0 outside ([`robust::incircle`]).
#[inline]
pub fn incircle(a: Vec2, b: Vec2, c: Vec2, d: Vec2) -> f64 {
    let k = |p: Vec2| robust::Coord { x: p.x, y: p.y };
    robust::incircle(k(a), k(b), k(c), k(d))
}

/// Indices of `points` in the order of a space-filling curve: sorted by `key` of each point's
/// cell in a 65536 × 65536 grid over the bounding box of the finite points ([`morton_key`],
/// [`hilbert_key`]), ties by index, so the order is deterministic; non-finite points last, in
/// input order. Nearby points end up near each other in the order (the field's groups of
/// queries, the graph's node numbering).
pub fn curve_order(points: &[Vec2], key: impl Fn(u32, u32) -> u64 + Sync) -> Vec<u32> {
    use rayon::prelude::*;
    let (mut x0, mut y0, mut x1, mut y1) = (f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
    for p in points.iter().filter(|p| p.is_finite()) {
        x0 = x0.min(p.x);
        x1 = x1.max(p.x);
        y0 = y0.min(p.y);
        y1 = y1.max(p.y);
    }
    let sx = if x1 > x0 { 65535.0 / (x1 - x0) } else { 0.0 };
    let sy = if y1 > y0 { 65535.0 / (y1 - y0) } else { 0.0 };
    let mut keyed: Vec<(u64, u32)> = points
        .par_iter()
        .with_min_len(4096)
        .enumerate()
        .map(|(i, p)| {
            // Both keys stay below u64::MAX (32 bits), so the non-finite points sort last.
            let k = if p.is_finite() { key(((p.x - x0) * sx) as u32, ((p.y - y0) * sy) as u32) } else { u64::MAX };
            (k, i as u32)
        })
        .collect();
    keyed.par_sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

/// Position of cell `(x, y)` (16 bits each) along the Z-order (Morton) curve: the bits
/// interleaved.
pub fn morton_key(x: u32, y: u32) -> u64 {
    let spread = |v: u32| -> u64 {
        let mut v = v as u64 & 0xffff;
        v = (v | (v << 8)) & 0x00ff_00ff;
        v = (v | (v << 4)) & 0x0f0f_0f0f;
        v = (v | (v << 2)) & 0x3333_3333;
        (v | (v << 1)) & 0x5555_5555
    };
    spread(x) | (spread(y) << 1)
}

/// Position of cell `(x, y)` (16 bits each) along the Hilbert curve of order 16: unlike the
/// Z-order curve, consecutive cells are always neighbours.
pub fn hilbert_key(x: u32, y: u32) -> u64 {
    let (mut x, mut y) = (x & 0xffff, y & 0xffff);
    let mut d = 0u64;
    let mut s = 1u32 << 15;
    while s > 0 {
        let rx = u32::from(x & s > 0);
        let ry = u32::from(y & s > 0);
        d += u64::from(s) * u64::from(s) * u64::from((3 * rx) ^ ry);
        // Rotate the quadrant so that the curve stays continuous.
        if ry == 0 {
            if rx == 1 {
                x = 0xffff - x;
                y = 0xffff - y;
            }
            std::mem::swap(&mut x, &mut y);
        }
        s >>= 1;
    }
    d
}

/// Ask the CPU to start loading the cache line holding `p`: a hint for memory a hot loop will
/// read soon (a search's frontier). No effect on any result; no-op off x86-64.
#[inline(always)]
pub fn prefetch<T>(p: *const T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch never faults, whatever the address, and changes no memory; `p` is not
    // dereferenced.
    unsafe {
        core::arch::x86_64::_mm_prefetch::<{ core::arch::x86_64::_MM_HINT_T0 }>(p.cast())
    };
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hilbert_keys_walk_the_grid_cell_by_cell() {
        // The curve starts at the origin and fills every 2^k square there before leaving it: the
        // 256 x 256 cells at the origin take the keys 0..65536, each a step from the previous.
        let mut at = vec![(u32::MAX, u32::MAX); 1 << 16];
        for x in 0..256 {
            for y in 0..256 {
                let d = hilbert_key(x, y) as usize;
                assert!(d < at.len() && at[d].0 == u32::MAX, "key {d} of ({x}, {y})");
                at[d] = (x, y);
            }
        }
        for w in at.windows(2) {
            assert_eq!(w[0].0.abs_diff(w[1].0) + w[0].1.abs_diff(w[1].1), 1, "{:?} -> {:?}", w[0], w[1]);
        }
        assert_eq!(hilbert_key(0xffff, 0), u64::from(u32::MAX), "the curve ends at the far corner of its side");
    }

    #[test]
    fn wrap_angle_range() {
        assert_eq!(wrap_angle(PI), PI);
        assert_eq!(wrap_angle(-PI), PI);
        assert!((wrap_angle(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-15);
        assert!((mod2pi(-0.5) - (TAU - 0.5)).abs() < 1e-15);
    }

    #[test]
    fn orientation_is_exact_on_collinear_points() {
        let a = Vec2::new(0.1, 0.1);
        let b = Vec2::new(0.2, 0.2);
        let c = Vec2::new(0.3, 0.3);
        assert_eq!(orient(a, b, c), 0.0);
        assert!(orient(Vec2::ZERO, Vec2::new(1.0, 0.0), Vec2::new(0.0, 1.0)) > 0.0);
    }

    #[test]
    fn serialises_as_pair() {
        let v = Vec2::new(1.5, -2.0);
        assert_eq!(serde_json::to_string(&v).unwrap(), "[1.5,-2.0]");
        let back: Vec2 = serde_json::from_str("[1.5,-2.0]").unwrap();
        assert_eq!(back, v);
    }
}
