//! The geographic frame: local metres (x east, y north of an origin, SPEC §1) ↔ WGS84
//! latitude/longitude, by the azimuthal equidistant projection (AEQD) about the origin.
//!
//! # Method
//!
//! A local point `p = (x, y)` lies at geodesic distance `s = |p|` from the origin along the
//! azimuth `az = atan2(x, y)` (clockwise from north). [`Projection::to_geo`] solves the direct
//! geodesic problem from the origin with `(az, s)`; [`Projection::to_local`] solves the inverse
//! problem origin → point for `(s, az)` and returns `(s sin az, s cos az)`. Both are Karney's
//! algorithms ("Algorithms for geodesics", J. Geodesy 87, 2013) in `geographiclib-rs`, accurate
//! to round-off (about 15 nm), so the round trip is exact to far below a millimetre over any
//! mission-sized region. This is GeographicLib's `AzimuthalEquidistant` and PROJ's
//! `+proj=aeqd +datum=WGS84` (which uses the same geodesic routines).
//!
//! Distances from the origin are exact; lengths and angles elsewhere are distorted by the
//! projection's scale: about 0.003 % at 100 km and 0.05 % at 400 km from the origin (a flat
//! equirectangular conversion is off by 1.5 % and 6 % there).
//!
//! # Units
//!
//! Latitudes and longitudes in degrees (WGS84), local coordinates and altitudes in metres.

use crate::geom::Vec2;
use geographiclib_rs::{DirectGeodesic, Geodesic, InverseGeodesic};
use serde::{Deserialize, Serialize};

/// Largest accepted latitude magnitude of a geographic point (degrees).
pub const MAX_LAT_DEG: f64 = 90.0;
/// Largest accepted longitude magnitude (degrees). Longitudes outside `[-180, 180]` are refused
/// rather than wrapped, so a typo (`lon = 1800`) is caught instead of silently moved.
pub const MAX_LON_DEG: f64 = 180.0;
/// Largest accepted distance (m) of a local point from the origin when a scenario has one.
/// The AEQD is one-to-one up to the antipode (about 20,000 km), but its distortion grows with
/// range (10 % near 1,500 km): past this range a local-metre scenario is no map of anything.
pub const MAX_RANGE_M: f64 = 1_000_000.0;

/// The geographic origin of a scenario: where local `(0, 0)` lies, and the altitude that UAV
/// altitudes are measured from.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Origin {
    /// Latitude (degrees, WGS84), strictly inside `(-90, 90)`: east and north are undefined at a pole.
    pub lat: f64,
    /// Longitude (degrees, WGS84), in `[-180, 180]`.
    pub lon: f64,
    /// Altitude of the origin above mean sea level (m); UAV altitudes are above this.
    pub alt: f64,
}

/// A geographic point (degrees, WGS84). Serialises as `[lat, lon]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(from = "[f64; 2]", into = "[f64; 2]")]
pub struct LatLon {
    /// Latitude (degrees), positive north.
    pub lat: f64,
    /// Longitude (degrees), positive east.
    pub lon: f64,
}

impl LatLon {
    /// A point from latitude and longitude (degrees).
    pub const fn new(lat: f64, lon: f64) -> Self {
        LatLon { lat, lon }
    }
}

impl From<[f64; 2]> for LatLon {
    fn from(a: [f64; 2]) -> Self {
        LatLon { lat: a[0], lon: a[1] }
    }
}

impl From<LatLon> for [f64; 2] {
    fn from(p: LatLon) -> Self {
        [p.lat, p.lon]
    }
}

/// Why a geographic value is refused; the caller adds the field name.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GeoError {
    /// A latitude outside `[-90, 90]` (or a non-finite one).
    #[error("latitude {0} is outside [-90, 90] degrees")]
    Latitude(f64),
    /// A longitude outside `[-180, 180]` (or a non-finite one).
    #[error("longitude {0} is outside [-180, 180] degrees (give it in that range; it is not wrapped)")]
    Longitude(f64),
    /// An origin at a pole, where east and north are undefined.
    #[error("origin latitude {0} is at a pole: east and north are undefined there; move the origin off the pole")]
    Pole(f64),
    /// A non-finite altitude.
    #[error("altitude {0} must be a finite number (m)")]
    Altitude(f64),
    /// A local point too far from the origin for a meaningful map.
    #[error("is {0:.0} m from the origin, farther than {MAX_RANGE_M} m: the map projection would distort it too much")]
    Range(f64),
}

/// Check a latitude/longitude pair.
pub fn check_lat_lon(p: LatLon) -> Result<LatLon, GeoError> {
    if !(p.lat.abs() <= MAX_LAT_DEG) {
        return Err(GeoError::Latitude(p.lat));
    }
    if !(p.lon.abs() <= MAX_LON_DEG) {
        return Err(GeoError::Longitude(p.lon));
    }
    Ok(p)
}

impl Origin {
    /// Check an origin: latitude strictly inside `(-90, 90)`, longitude in `[-180, 180]`, finite
    /// altitude.
    pub fn check(self) -> Result<Origin, GeoError> {
        check_lat_lon(LatLon::new(self.lat, self.lon))?;
        if self.lat.abs() == MAX_LAT_DEG {
            return Err(GeoError::Pole(self.lat));
        }
        if !self.alt.is_finite() {
            return Err(GeoError::Altitude(self.alt));
        }
        Ok(self)
    }
}

/// The azimuthal equidistant projection about an [`Origin`] on WGS84.
///
/// # Examples
///
/// ```
/// use uavcoop::geo::{Origin, Projection};
/// use uavcoop::geom::Vec2;
/// let p = Projection::new(Origin { lat: 40.64, lon: -73.78, alt: 0.0 });
/// let ll = p.to_geo(Vec2::new(3000.0, 4000.0));
/// let back = p.to_local(ll);
/// assert!((back - Vec2::new(3000.0, 4000.0)).norm() < 1e-6);
/// ```
#[derive(Clone, Debug)]
pub struct Projection {
    origin: Origin,
    geod: Geodesic,
}

impl Projection {
    /// The projection about `origin` (assumed [checked](Origin::check)).
    pub fn new(origin: Origin) -> Self {
        Projection { origin, geod: Geodesic::wgs84() }
    }

    /// The origin.
    pub fn origin(&self) -> Origin {
        self.origin
    }

    /// Local metres (x east, y north) → latitude/longitude (degrees), longitude in `[-180, 180]`.
    pub fn to_geo(&self, p: Vec2) -> LatLon {
        let s = p.norm();
        if s == 0.0 {
            return LatLon::new(self.origin.lat, self.origin.lon);
        }
        let az = p.x.atan2(p.y).to_degrees();
        let (lat, lon): (f64, f64) = self.geod.direct(self.origin.lat, self.origin.lon, az, s);
        LatLon::new(lat, wrap_lon(lon))
    }

    /// Latitude/longitude (degrees) → local metres (x east, y north).
    pub fn to_local(&self, q: LatLon) -> Vec2 {
        let (s, az, _, _): (f64, f64, f64, f64) = self.geod.inverse(self.origin.lat, self.origin.lon, q.lat, q.lon);
        let az = az.to_radians();
        Vec2::new(s * az.sin(), s * az.cos())
    }

    /// Refuse a local point farther than [`MAX_RANGE_M`] from the origin.
    pub fn check_range(&self, p: Vec2) -> Result<Vec2, GeoError> {
        let r = p.norm();
        if r <= MAX_RANGE_M { Ok(p) } else { Err(GeoError::Range(r)) }
    }
}

/// A slice serialised item by item, each with its own fields and, when a projection is given,
/// a `lat_lon` beside them (the position `at` picks, projected). How `plan.json` and `sim.json`
/// give every position also in degrees when the scenario has an origin.
pub struct Located<'a, T> {
    items: &'a [T],
    proj: Option<Projection>,
    at: fn(&T) -> Vec2,
}

impl<T> Clone for Located<'_, T> {
    fn clone(&self) -> Self {
        Located { items: self.items, proj: self.proj.clone(), at: self.at }
    }
}

impl<T> std::fmt::Debug for Located<'_, T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Located").field("items", &self.items.len()).field("projected", &self.proj.is_some()).finish()
    }
}

impl<'a, T> Located<'a, T> {
    /// `items`, located by `at` through `proj` (no `lat_lon` without one).
    pub fn new(items: &'a [T], proj: Option<&Projection>, at: fn(&T) -> Vec2) -> Self {
        Located { items, proj: proj.cloned(), at }
    }

    /// The items.
    pub fn items(&self) -> &'a [T] {
        self.items
    }

    /// The `lat_lon` item `i` is written with (none without a projection).
    pub fn lat_lon(&self, i: usize) -> Option<LatLon> {
        self.proj.as_ref().map(|p| p.to_geo((self.at)(&self.items[i])))
    }

    /// The same located list with no item (a document's shell).
    pub fn emptied(&self) -> Self {
        Located { items: &[], proj: self.proj.clone(), at: self.at }
    }
}

/// One item with its `lat_lon`.
#[derive(Serialize)]
struct WithLatLon<'a, T: Serialize> {
    #[serde(flatten)]
    item: &'a T,
    #[serde(skip_serializing_if = "Option::is_none")]
    lat_lon: Option<LatLon>,
}

impl<T: Serialize> Serialize for Located<'_, T> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match &self.proj {
            None => self.items.serialize(s),
            Some(p) => s.collect_seq(
                self.items.iter().map(|item| WithLatLon { item, lat_lon: Some(p.to_geo((self.at)(item))) }),
            ),
        }
    }
}

/// A longitude wrapped to `[-180, 180]` (degrees).
fn wrap_lon(lon: f64) -> f64 {
    if lon.abs() <= MAX_LON_DEG {
        lon
    } else {
        let w = (lon + 180.0).rem_euclid(360.0) - 180.0;
        if w == -180.0 && lon > 0.0 { 180.0 } else { w }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// One millimetre (m): the round-trip tolerance the issue asks for.
    const MM: f64 = 1e-3;
    /// A latitude/longitude difference (degrees) well under a millimetre on the ground
    /// (1e-9 degree of latitude is 0.11 mm).
    const DEG_SUB_MM: f64 = 1e-9;

    fn proj(lat: f64, lon: f64) -> Projection {
        Projection::new(Origin { lat, lon, alt: 0.0 })
    }

    /// GeographicLib's documented example (`Geodesic` class docs, also geographiclib-rs's):
    /// the point 10,000 km north-east (azimuth 45°) of JFK (40.64, -73.78) is
    /// (32.621100463725796, 49.052487092959836). In AEQD about JFK it is the local point at
    /// 10,000 km on the 45° bearing.
    #[test]
    fn published_direct_example_jfk_10000_km_north_east() {
        let p = proj(40.64, -73.78);
        let s = 10.0e6;
        let az = 45f64.to_radians();
        let local = Vec2::new(s * az.sin(), s * az.cos());
        let ll = p.to_geo(local);
        assert!((ll.lat - 32.621100463725796).abs() < DEG_SUB_MM, "{ll:?}");
        assert!((ll.lon - 49.052487092959836).abs() < DEG_SUB_MM, "{ll:?}");
        assert!(p.to_local(ll).dist(local) < MM);
    }

    /// Karney (2013), "Algorithms for geodesics", the worked direct example (Table 2):
    /// φ1 = 40°, α1 = 30°, s12 = 10,000 km gives φ2 = 41.79331020506°, λ12 = 137.84490004377°
    /// (the longitude on the auxiliary sphere, ω12 = 137.84520106289°, is not the answer).
    #[test]
    fn published_direct_example_karney_2013_table_2() {
        let p = proj(40.0, 0.0);
        let s = 10.0e6;
        let az = 30f64.to_radians();
        let local = Vec2::new(s * az.sin(), s * az.cos());
        let ll = p.to_geo(local);
        assert!((ll.lat - 41.79331020506).abs() < 1e-10, "{ll:?}");
        assert!((ll.lon - 137.84490004377).abs() < 1e-10, "{ll:?}");
        assert!(p.to_local(ll).dist(local) < MM);
    }

    /// The distance from the origin is exact in AEQD: a point 400 km due east of the equator
    /// origin lies on the equator at longitude 400 km / (a · π / 180) with WGS84's
    /// a = 6,378,137 m (the equator is a geodesic of the ellipsoid).
    #[test]
    fn equator_is_exact() {
        let p = proj(0.0, 0.0);
        let ll = p.to_geo(Vec2::new(400_000.0, 0.0));
        let expected = (400_000.0 / 6_378_137.0f64).to_degrees();
        assert!(ll.lat.abs() < 1e-12);
        assert!((ll.lon - expected).abs() < 1e-12, "{} vs {expected}", ll.lon);
    }

    #[test]
    fn origin_maps_to_origin() {
        let p = proj(47.5, 8.25);
        assert_eq!(p.to_geo(Vec2::ZERO), LatLon::new(47.5, 8.25));
        assert!(p.to_local(LatLon::new(47.5, 8.25)).norm() < 1e-9);
    }

    #[test]
    fn refusals() {
        assert_eq!(check_lat_lon(LatLon::new(90.5, 0.0)), Err(GeoError::Latitude(90.5)));
        assert_eq!(check_lat_lon(LatLon::new(-91.0, 0.0)), Err(GeoError::Latitude(-91.0)));
        assert!(matches!(check_lat_lon(LatLon::new(f64::NAN, 0.0)), Err(GeoError::Latitude(_))));
        assert_eq!(check_lat_lon(LatLon::new(0.0, 180.5)), Err(GeoError::Longitude(180.5)));
        assert!(check_lat_lon(LatLon::new(-90.0, -180.0)).is_ok());
        assert_eq!(Origin { lat: 90.0, lon: 0.0, alt: 0.0 }.check(), Err(GeoError::Pole(90.0)));
        assert!(matches!(Origin { lat: 10.0, lon: 0.0, alt: f64::INFINITY }.check(), Err(GeoError::Altitude(_))));
        assert!(proj(0.0, 0.0).check_range(Vec2::new(MAX_RANGE_M, 1.0)).is_err());
    }

    #[test]
    fn longitude_wraps_across_the_antimeridian() {
        let p = proj(-17.7, 179.99);
        let ll = p.to_geo(Vec2::new(20_000.0, 0.0));
        assert!(ll.lon < -179.0, "{ll:?}");
        assert!(p.to_local(ll).dist(Vec2::new(20_000.0, 0.0)) < MM);
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 512, rng_seed: proptest::test_runner::RngSeed::Fixed(10), ..ProptestConfig::default() })]

        /// local → geographic → local within 1 mm anywhere within 400 km of any origin off the
        /// poles (the issue's figure).
        #[test]
        fn round_trip_within_a_millimetre_over_400_km(
            lat in -85.0f64..85.0, lon in -180.0f64..180.0,
            r in 0.0f64..400_000.0, bearing in 0.0f64..std::f64::consts::TAU,
        ) {
            let p = proj(lat, lon);
            let local = Vec2::new(r * bearing.sin(), r * bearing.cos());
            let ll = p.to_geo(local);
            prop_assert!(check_lat_lon(ll).is_ok());
            let back = p.to_local(ll);
            prop_assert!(back.dist(local) < MM, "{local:?} -> {ll:?} -> {back:?}");
        }
    }
}
