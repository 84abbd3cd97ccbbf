//! `plan.geojson` / `sim.geojson`: one RFC 7946 FeatureCollection of the mission.
//!
//! Positions are `[lon, lat, alt]` (degrees, WGS84; metres above mean sea level): ground
//! features (region, threats, no-fly triangles, targets) at the origin's altitude, flight
//! features (UAV starts, routes, waypoints, tracks) at the origin's altitude plus the UAV's.
//! Polygon exterior rings are counter-clockwise (RFC 7946 §3.1.6) and closed. Every feature has
//! a `kind` property: `region`, `threat`, `no_fly`, `target`, `uav_start`, `route`, `waypoint`,
//! and for a simulation also `track` and `event`. Geometries crossing the 180° meridian are not
//! split (RFC 7946 §3.1.9 asks for it); missions there are not supported.

use super::ground::{ALTITUDE_DECIMALS, GroundFormat, GroundMission, Source, round};
use crate::geom::Vec2;
use rayon::prelude::*;
use serde::Serialize;
use serde_json::Value;

/// The GeoJSON writer.
pub struct GeoJson;

/// A position `[lon, lat, alt]`.
type Position = [f64; 3];

#[derive(Serialize)]
#[serde(tag = "type", content = "coordinates")]
enum Geometry {
    Point(Position),
    LineString(Vec<Position>),
    Polygon(Vec<Vec<Position>>),
}

#[derive(Serialize)]
struct Feature<'a> {
    #[serde(rename = "type")]
    kind: &'static str,
    geometry: Geometry,
    properties: Props<'a>,
}

/// The properties of each kind of feature, `kind` first.
#[derive(Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
enum Props<'a> {
    Region { name: &'a str },
    Threat { index: usize, strength: f64, popup: bool, #[serde(skip_serializing_if = "Option::is_none")] time: Option<f64> },
    NoFly,
    Target { id: &'a str },
    UavStart { id: &'a str, speed: f64, altitude: f64, heading: f64 },
    Route {
        uav: &'a str,
        target: &'a str,
        length: f64,
        constructions: &'a Value,
        points: usize,
        short_legs: usize,
        min_leg: f64,
        chord_tol: f64,
    },
    Waypoint { uav: &'a str, index: usize },
    Track { uav: &'a str, times: &'a [f64] },
    Event { event: &'a str, t: f64, uav: Option<&'a str>, target: Option<&'a str> },
}

/// Twice the signed area of a ring in (lon, lat) (degrees²): > 0 counter-clockwise.
pub fn signed_area2(ring: &[Position]) -> f64 {
    ring.iter().zip(ring.iter().cycle().skip(1)).map(|(a, b)| a[0] * b[1] - b[0] * a[1]).sum()
}

fn feature(geometry: Geometry, properties: Props<'_>) -> Feature<'_> {
    Feature { kind: "Feature", geometry, properties }
}

impl GeoJson {
    fn at(m: &GroundMission, p: Vec2, alt: f64) -> Position {
        let g = m.lat_lon(p);
        [g.lon, g.lat, alt]
    }

    /// A closed counter-clockwise ring through `pts`.
    fn ring(m: &GroundMission, pts: &[Vec2], alt: f64) -> Vec<Position> {
        let mut ring: Vec<Position> = pts.iter().map(|&p| Self::at(m, p, alt)).collect();
        if signed_area2(&ring) < 0.0 {
            ring.reverse();
        }
        ring.push(ring[0]);
        ring
    }

    /// The FeatureCollection.
    pub fn document(m: &GroundMission) -> Vec<u8> {
        let s = &m.scenario;
        let ground = round(m.origin().alt, ALTITUDE_DECIMALS);
        let mut f = Vec::new();
        f.push(feature(
            Geometry::Polygon(vec![Self::ring(m, &s.region.corners(), ground)]),
            Props::Region { name: &s.name },
        ));
        // The many ground features are projected in parallel; collecting keeps their order.
        f.par_extend(s.threats.par_iter().enumerate().map(|(index, t)| {
            feature(
                Geometry::Point(Self::at(m, t.position, ground)),
                Props::Threat { index, strength: t.strength, popup: false, time: None },
            )
        }));
        f.extend(s.popups.iter().enumerate().map(|(index, t)| {
            feature(
                Geometry::Point(Self::at(m, t.position, ground)),
                Props::Threat { index, strength: t.strength, popup: true, time: t.time },
            )
        }));
        f.par_extend(m.no_fly.par_iter().map(|tri| feature(Geometry::Polygon(vec![Self::ring(m, tri, ground)]), Props::NoFly)));
        for t in &s.targets {
            f.push(feature(Geometry::Point(Self::at(m, t.position, ground)), Props::Target { id: &t.id }));
        }
        for (i, u) in s.uavs.iter().enumerate() {
            f.push(feature(
                Geometry::Point(Self::at(m, u.position, m.flight_alt_msl(i))),
                Props::UavStart { id: &u.id, speed: u.speed, altitude: u.altitude, heading: u.heading },
            ));
        }
        for (r, st) in m.routes.iter().zip(m.stats()) {
            let alt = m.flight_alt_msl(r.uav);
            let uav = s.uavs[r.uav].id.as_str();
            f.push(feature(
                Geometry::LineString(r.points_lat_lon.iter().map(|g| [g.lon, g.lat, alt]).collect()),
                Props::Route {
                    uav,
                    target: &s.targets[r.target].id,
                    length: r.length,
                    constructions: &r.constructions,
                    points: st.points,
                    short_legs: st.short_legs,
                    min_leg: m.options.min_leg,
                    chord_tol: m.options.chord_tol,
                },
            ));
            for (index, &w) in r.waypoints.iter().enumerate() {
                f.push(feature(Geometry::Point(Self::at(m, w, alt)), Props::Waypoint { uav, index }));
            }
        }
        for tr in &m.tracks {
            if tr.points.len() < 2 {
                continue; // a LineString needs two positions
            }
            let alt = m.flight_alt_msl(tr.uav);
            f.push(feature(
                Geometry::LineString(tr.points.par_iter().map(|&p| Self::at(m, p, alt)).collect()),
                Props::Track { uav: &s.uavs[tr.uav].id, times: &tr.times },
            ));
        }
        for e in &m.events {
            f.push(feature(
                Geometry::Point(Self::at(m, e.position, ground)),
                Props::Event { event: &e.kind, t: e.t, uav: e.uav.as_deref(), target: e.target.as_deref() },
            ));
        }
        // One feature per line: readable, diff-friendly, and each line serialised in parallel.
        let lines: Vec<Vec<u8>> = f
            .par_iter()
            .map(|feat| serde_json::to_vec(feat).expect("a feature of numbers and strings serialises"))
            .collect();
        let mut out = Vec::with_capacity(lines.iter().map(|l| l.len() + 2).sum::<usize>() + 128 + s.name.len());
        out.extend_from_slice(b"{\"type\":\"FeatureCollection\",\"name\":");
        out.extend(serde_json::to_vec(&s.name).expect("a string serialises"));
        out.extend_from_slice(b",\"features\":[\n");
        for (i, l) in lines.iter().enumerate() {
            if i > 0 {
                out.extend_from_slice(b",\n");
            }
            out.extend_from_slice(l);
        }
        out.extend_from_slice(b"\n]}\n");
        out
    }

    /// The file name for a mission of this source.
    pub fn file_name(source: Source) -> &'static str {
        match source {
            Source::Plan => "plan.geojson",
            Source::Sim => "sim.geojson",
        }
    }
}

impl GroundFormat for GeoJson {
    fn files(&self, m: &GroundMission) -> Vec<(String, Vec<u8>)> {
        vec![(Self::file_name(m.source).to_string(), Self::document(m))]
    }
}
