//! `qgc/<UAV>.plan`: one QGroundControl plan file per routed UAV.
//!
//! `fileType "Plan"`, `version 1`; the mission (`version 2`, `firmwareType` of
//! [`Firmware`](super::ground::Firmware), `vehicleType` 1 = fixed wing, `cruiseSpeed` the UAV's
//! speed, `plannedHomePosition` its start at the origin's altitude) holds the items of
//! [`GroundMission::mission_items`] as `SimpleItem`s; the `geoFence` (`version 2`) has the
//! region as an inclusion polygon and every no-fly triangle as an exclusion polygon, each
//! clockwise as QGroundControl writes them, `[lat, lon]`, not closed; `rallyPoints` is
//! `{version: 2, points: []}` (MAVSDK's importer refuses the newer version 3 or a missing section).
//! Keys are sorted, as QGroundControl writes them.

use super::ground::{GroundFormat, GroundMission, GroundRoute, MAV_FRAME_GLOBAL_RELATIVE_ALT};
use crate::geom::Vec2;
use rayon::prelude::*;
use serde::Serialize;

/// The QGroundControl plan writer.
pub struct Qgc;

/// `MAV_TYPE_FIXED_WING`.
pub const VEHICLE_FIXED_WING: u8 = 1;
/// QGroundControl's `AltitudeMode` for heights relative to home.
const ALTITUDE_MODE_RELATIVE: u8 = 1;

impl Qgc {
    /// A clockwise, open `[lat, lon]` polygon.
    fn polygon(m: &GroundMission, pts: &[Vec2]) -> Vec<[f64; 2]> {
        let mut ring: Vec<[f64; 2]> = pts.iter().map(|&p| m.lat_lon(p).into()).collect();
        // In (x = lon, y = lat), clockwise is a negative signed area.
        let area2: f64 = ring.iter().zip(ring.iter().cycle().skip(1)).map(|(a, b)| a[1] * b[0] - b[1] * a[0]).sum();
        if area2 > 0.0 {
            ring.reverse();
        }
        ring
    }

    /// The geofence, serialised once (compact) for every plan of the mission: with thousands of
    /// no-fly triangles it is most of each file.
    fn geofence(m: &GroundMission) -> String {
        #[derive(Serialize)]
        struct Polygon {
            inclusion: bool,
            polygon: Vec<[f64; 2]>,
            version: u8,
        }
        #[derive(Serialize)]
        struct Fence {
            circles: [(); 0],
            polygons: Vec<Polygon>,
            version: u8,
        }
        let mut polygons = vec![Polygon { inclusion: true, polygon: Self::polygon(m, &m.scenario.region.corners()), version: 1 }];
        polygons.extend(m.no_fly.iter().map(|t| Polygon { inclusion: false, polygon: Self::polygon(m, t), version: 1 }));
        serde_json::to_string(&Fence { circles: [], polygons, version: 2 }).expect("a fence of numbers serialises")
    }

    /// The plan of one route, with the mission's `geoFence` (from [`Qgc::geofence`]): keys in
    /// QGroundControl's (sorted) order, one mission item per line.
    pub fn document(m: &GroundMission, r: &GroundRoute, fence: &str) -> Vec<u8> {
        /// A `SimpleItem`, keys in QGroundControl's order; the altitude keys only on an item
        /// with a position.
        #[derive(Serialize)]
        #[allow(non_snake_case)]
        struct Item {
            #[serde(skip_serializing_if = "Option::is_none")]
            AMSLAltAboveTerrain: Option<Option<f64>>,
            #[serde(skip_serializing_if = "Option::is_none")]
            Altitude: Option<f64>,
            #[serde(skip_serializing_if = "Option::is_none")]
            AltitudeMode: Option<u8>,
            autoContinue: bool,
            command: u16,
            doJumpId: usize,
            frame: u8,
            params: [f64; 7],
            #[serde(rename = "type")]
            kind: &'static str,
        }
        let u = &m.scenario.uavs[r.uav];
        let num = |x: f64| serde_json::to_string(&x).expect("a number serialises");
        let items = m.mission_items(r);
        let (home, home_alt) = m.home(r);
        let mut out = Vec::with_capacity(fence.len() + 400 * (items.len() + 2));
        let mut put = |s: &str| out.extend_from_slice(s.as_bytes());
        put("{\n  \"fileType\": \"Plan\",\n  \"geoFence\": ");
        put(fence);
        put(",\n  \"groundStation\": \"uavcoop\",\n  \"mission\": {\n");
        put(&format!("    \"cruiseSpeed\": {},\n", num(u.speed)));
        put(&format!("    \"firmwareType\": {},\n", m.options.firmware.mav_autopilot()));
        put(&format!("    \"globalPlanAltitudeMode\": {ALTITUDE_MODE_RELATIVE},\n"));
        put(&format!("    \"hoverSpeed\": {},\n", num(u.speed)));
        put("    \"items\": [\n");
        for (i, it) in items.iter().enumerate() {
            let positioned = it.frame == MAV_FRAME_GLOBAL_RELATIVE_ALT;
            let item = Item {
                AMSLAltAboveTerrain: positioned.then_some(None),
                Altitude: positioned.then_some(it.alt),
                AltitudeMode: positioned.then_some(ALTITUDE_MODE_RELATIVE),
                autoContinue: true,
                command: it.command,
                doJumpId: i + 1,
                frame: it.frame,
                params: [it.params[0], it.params[1], it.params[2], it.params[3], it.lat, it.lon, it.alt],
                kind: "SimpleItem",
            };
            put(if i == 0 { "      " } else { ",\n      " });
            put(&serde_json::to_string(&item).expect("an item of numbers serialises"));
        }
        put("\n    ],\n");
        put(&format!("    \"plannedHomePosition\": [{}, {}, {}],\n", num(home.lat), num(home.lon), num(home_alt)));
        put(&format!("    \"vehicleType\": {VEHICLE_FIXED_WING},\n    \"version\": 2\n  }},\n"));
        put("  \"rallyPoints\": {\"points\": [], \"version\": 2},\n  \"version\": 1\n}\n");
        out
    }
}

impl GroundFormat for Qgc {
    fn files(&self, m: &GroundMission) -> Vec<(String, Vec<u8>)> {
        let fence = Self::geofence(m);
        let stems = m.file_stems();
        m.routes
            .par_iter()
            .zip(stems.par_iter())
            .map(|(r, stem)| (format!("qgc/{stem}.plan"), Self::document(m, r, &fence)))
            .collect()
    }
}
