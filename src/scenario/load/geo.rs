//! The geographic hooks of validation: `[origin]`, `lat_lon` points and the
//! `min_lat_lon`/`max_lat_lon` region, turned into local metres by [`crate::geo`].
//!
//! A point may be given as `position = [x, y]` (m) or, when the scenario has an `[origin]`, as
//! `lat_lon = [lat, lon]` (degrees, WGS84). Both may be given only when they agree to within
//! [`POSITION_AGREEMENT_M`]: that is how `plan.json` echoes a geographic scenario (local
//! position and `lat_lon` side by side), and it must load back; `position` is then used as is.

use super::{Invalid, Loc, Num, RawOrigin, RawRegion, Short, bad, fmt_vec, missing};
use crate::geo::{GeoError, LatLon, Origin, Projection, check_lat_lon};
use crate::geom::Vec2;
use crate::scenario::Region;

/// Largest distance (m) between a point's `position` and its `lat_lon` when a file gives both
/// (as `plan.json`'s echo of a geographic scenario does: there they agree to nanometres).
pub const POSITION_AGREEMENT_M: f64 = 0.01;

fn fmt_ll(p: LatLon) -> String {
    format!("[{}, {}]", Num(p.lat), Num(p.lon))
}

/// A refusal of a geographic value.
fn geo_bad(loc: Loc, value: String, e: GeoError) -> Invalid {
    bad(loc, value, &e.to_string())
}

/// `[origin]`: absent, or latitude, longitude (degrees) and an optional altitude (m, default 0).
pub(super) fn origin(raw: Option<&RawOrigin>) -> Result<Option<Origin>, Invalid> {
    let Some(o) = raw else { return Ok(None) };
    let t = Loc::top("origin");
    let lat = o.lat.ok_or_else(|| missing(t.at("lat"), "give `lat` (degrees north, WGS84)"))?;
    let lon = o.lon.ok_or_else(|| missing(t.at("lon"), "give `lon` (degrees east, WGS84)"))?;
    let alt = o.alt.unwrap_or(0.0);
    let origin = Origin { lat, lon, alt };
    origin.check().map(Some).map_err(|e| match e {
        GeoError::Longitude(_) => geo_bad(t.at("lon"), Num(lon).to_string(), e),
        GeoError::Altitude(_) => geo_bad(t.at("alt"), Num(alt).to_string(), e),
        _ => geo_bad(t.at("lat"), Num(lat).to_string(), e),
    })
}

/// A checked geographic point and its local position.
fn project(loc: Loc, p: LatLon, proj: Option<&Projection>) -> Result<Vec2, Invalid> {
    let p = check_lat_lon(p).map_err(|e| geo_bad(loc, fmt_ll(p), e))?;
    let proj = proj.ok_or_else(|| {
        bad(loc, fmt_ll(p), "needs an [origin] table (lat, lon, alt) to place it; or give local metres instead")
    })?;
    Ok(proj.to_local(p))
}

/// A point field's local position: from `position`, from `lat_lon`, or from both when they agree.
pub(super) fn located(
    item: Loc,
    position: Option<Vec2>,
    lat_lon: Option<LatLon>,
    proj: Option<&Projection>,
) -> Result<Option<Vec2>, Invalid> {
    let Some(ll) = lat_lon else { return Ok(position) };
    let loc = item.at("lat_lon");
    let from_ll = project(loc, ll, proj)?;
    match position {
        None => Ok(Some(from_ll)),
        Some(p) => {
            let gap = p.dist(from_ll);
            if gap <= POSITION_AGREEMENT_M {
                Ok(Some(p))
            } else {
                Err(bad(
                    loc,
                    fmt_ll(ll),
                    &format!(
                        "lies {} m from position = {}; give one of `position` and `lat_lon`",
                        Short((gap * 1e3).round() / 1e3),
                        fmt_vec(p)
                    ),
                ))
            }
        }
    }
}

/// The region from `min_lat_lon = [south, west]` and `max_lat_lon = [north, east]`: the smallest
/// local rectangle holding the four projected corners of that box. `None` when neither is given.
/// Mixing a local and a geographic corner is refused.
pub(super) fn region(r: &RawRegion, proj: Option<&Projection>) -> Result<Option<Region>, Invalid> {
    let t = Loc::top("region");
    let (sw, ne) = match (r.min_lat_lon, r.max_lat_lon) {
        (None, None) => return Ok(None),
        (Some(sw), Some(ne)) => (sw, ne),
        (Some(_), None) => return Err(missing(t.at("max_lat_lon"), "give `max_lat_lon = [north, east]` with `min_lat_lon`")),
        (None, Some(_)) => return Err(missing(t.at("min_lat_lon"), "give `min_lat_lon = [south, west]` with `max_lat_lon`")),
    };
    if let Some(m) = r.min.or(r.max) {
        let key = if r.min.is_some() { "min" } else { "max" };
        return Err(bad(t.at(key), fmt_vec(m), "give the region either as `min`/`max` (m) or as `min_lat_lon`/`max_lat_lon`, not both"));
    }
    let corners = [
        (sw, "min_lat_lon"),
        (LatLon::new(sw.lat, ne.lon), "max_lat_lon"),
        (ne, "max_lat_lon"),
        (LatLon::new(ne.lat, sw.lon), "min_lat_lon"),
    ];
    check_lat_lon(sw).map_err(|e| geo_bad(t.at("min_lat_lon"), fmt_ll(sw), e))?;
    check_lat_lon(ne).map_err(|e| geo_bad(t.at("max_lat_lon"), fmt_ll(ne), e))?;
    if !(ne.lat > sw.lat && ne.lon > sw.lon) {
        return Err(bad(
            t.at("max_lat_lon"),
            fmt_ll(ne),
            &format!(
                "must exceed region.min_lat_lon = {} in both latitude and longitude (a box across the 180° meridian is not supported)",
                fmt_ll(sw)
            ),
        ));
    }
    let mut min = Vec2::new(f64::INFINITY, f64::INFINITY);
    let mut max = Vec2::new(f64::NEG_INFINITY, f64::NEG_INFINITY);
    for (c, key) in corners {
        let p = project(t.at(key), c, proj)?;
        min = Vec2::new(min.x.min(p.x), min.y.min(p.y));
        max = Vec2::new(max.x.max(p.x), max.y.max(p.y));
    }
    // `+ 0.0` writes a -0 (a corner due north or east of the origin) as 0.
    Ok(Some(Region { min: Vec2::new(min.x + 0.0, min.y + 0.0), max: Vec2::new(max.x + 0.0, max.y + 0.0) }))
}

/// With an origin, every corner of the region must lie within the projection's range.
pub(super) fn check_region_range(region: &Region, proj: Option<&Projection>, given_as_lat_lon: bool) -> Result<(), Invalid> {
    let Some(proj) = proj else { return Ok(()) };
    let (lo, hi) = if given_as_lat_lon { ("min_lat_lon", "max_lat_lon") } else { ("min", "max") };
    for (i, c) in region.corners().into_iter().enumerate() {
        if let Err(e) = proj.check_range(c) {
            let key = if i == 0 { lo } else { hi };
            return Err(bad(Loc::top("region").at(key), format!("corner {}", fmt_vec(c)), &e.to_string()));
        }
    }
    Ok(())
}
