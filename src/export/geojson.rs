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
use serde::Serialize;
use serde_json::{Value, json};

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
struct Feature {
    #[serde(rename = "type")]
    kind: &'static str,
    geometry: Geometry,
    properties: Value,
}

#[derive(Serialize)]
struct Collection<'a> {
    #[serde(rename = "type")]
    kind: &'static str,
    name: &'a str,
    features: Vec<Feature>,
}

/// Twice the signed area of a ring in (lon, lat) (degrees²): > 0 counter-clockwise.
pub fn signed_area2(ring: &[Position]) -> f64 {
    ring.iter().zip(ring.iter().cycle().skip(1)).map(|(a, b)| a[0] * b[1] - b[0] * a[1]).sum()
}

fn feature(geometry: Geometry, properties: Value) -> Feature {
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
            json!({"kind": "region", "name": s.name}),
        ));
        for (i, t) in s.threats.iter().enumerate() {
            f.push(feature(
                Geometry::Point(Self::at(m, t.position, ground)),
                json!({"kind": "threat", "index": i, "strength": t.strength, "popup": false}),
            ));
        }
        for (i, t) in s.popups.iter().enumerate() {
            f.push(feature(
                Geometry::Point(Self::at(m, t.position, ground)),
                json!({"kind": "threat", "index": i, "strength": t.strength, "popup": true, "time": t.time}),
            ));
        }
        for tri in &m.no_fly {
            f.push(feature(Geometry::Polygon(vec![Self::ring(m, tri, ground)]), json!({"kind": "no_fly"})));
        }
        for t in &s.targets {
            f.push(feature(Geometry::Point(Self::at(m, t.position, ground)), json!({"kind": "target", "id": t.id})));
        }
        for (i, u) in s.uavs.iter().enumerate() {
            f.push(feature(
                Geometry::Point(Self::at(m, u.position, m.flight_alt_msl(i))),
                json!({"kind": "uav_start", "id": u.id, "speed": u.speed, "altitude": u.altitude, "heading": u.heading}),
            ));
        }
        for (r, st) in m.routes.iter().zip(m.stats()) {
            let alt = m.flight_alt_msl(r.uav);
            let uav = &s.uavs[r.uav].id;
            f.push(feature(
                Geometry::LineString(r.points.iter().map(|&p| Self::at(m, p, alt)).collect()),
                json!({
                    "kind": "route", "uav": uav, "target": s.targets[r.target].id, "length": r.length,
                    "constructions": r.constructions, "points": st.points, "short_legs": st.short_legs,
                    "min_leg": m.options.min_leg, "chord_tol": m.options.chord_tol,
                }),
            ));
            for (k, &w) in r.waypoints.iter().enumerate() {
                f.push(feature(Geometry::Point(Self::at(m, w, alt)), json!({"kind": "waypoint", "uav": uav, "index": k})));
            }
        }
        for tr in &m.tracks {
            if tr.points.len() < 2 {
                continue; // a LineString needs two positions
            }
            let alt = m.flight_alt_msl(tr.uav);
            f.push(feature(
                Geometry::LineString(tr.points.iter().map(|&p| Self::at(m, p, alt)).collect()),
                json!({"kind": "track", "uav": s.uavs[tr.uav].id, "times": tr.times}),
            ));
        }
        for e in &m.events {
            f.push(feature(
                Geometry::Point(Self::at(m, e.position, ground)),
                json!({"kind": "event", "event": e.kind, "t": e.t, "uav": e.uav, "target": e.target}),
            ));
        }
        super::json::to_bytes(&Collection { kind: "FeatureCollection", name: &s.name, features: f })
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
