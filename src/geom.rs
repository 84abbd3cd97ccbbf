//! Plane geometry shared by every stage: points and vectors in metres, poses, angles.
//!
//! Frame (SPEC §1): `x`, `y` in metres; heading `psi` in radians, measured from +x towards +y.
//! Exact orientation and in-circle decisions are not made here: they go through
//! [`robust`] (see [`orient`]) or the Delaunay crate's own predicates.

use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::f64::consts::{PI, TAU};
use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub, SubAssign};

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

    /// Euclidean norm (m).
    #[inline]
    pub fn norm(self) -> f64 {
        self.x.hypot(self.y)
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

#[cfg(test)]
mod tests {
    use super::*;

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
