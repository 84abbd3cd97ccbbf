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
use serde_json::value::RawValue;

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
    fn geofence(m: &GroundMission) -> Box<RawValue> {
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
        let text = serde_json::to_string(&Fence { circles: [], polygons, version: 2 }).expect("a fence serialises");
        RawValue::from_string(text).expect("serde_json wrote valid JSON")
    }

    /// The plan of one route, with the mission's `geoFence` (from [`Qgc::geofence`]).
    pub fn document(m: &GroundMission, r: &GroundRoute, fence: &RawValue) -> Vec<u8> {
        let u = &m.scenario.uavs[r.uav];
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
        let items: Vec<Item> = m
            .mission_items(r)
            .iter()
            .enumerate()
            .map(|(i, it)| {
                let positioned = it.frame == MAV_FRAME_GLOBAL_RELATIVE_ALT;
                Item {
                    AMSLAltAboveTerrain: positioned.then_some(None),
                    Altitude: positioned.then_some(it.alt),
                    AltitudeMode: positioned.then_some(ALTITUDE_MODE_RELATIVE),
                    autoContinue: true,
                    command: it.command,
                    doJumpId: i + 1,
                    frame: it.frame,
                    params: [it.params[0], it.params[1], it.params[2], it.params[3], it.lat, it.lon, it.alt],
                    kind: "SimpleItem",
                }
            })
            .collect();
        let items_len = items.len();
        let (home, home_alt) = m.home(r);
        // Keys in QGroundControl's (sorted) order; the fence is spliced in as written once.
        #[derive(Serialize)]
        #[serde(rename_all = "camelCase")]
        struct Mission {
            cruise_speed: f64,
            firmware_type: u8,
            global_plan_altitude_mode: u8,
            hover_speed: f64,
            items: Vec<Item>,
            planned_home_position: [f64; 3],
            vehicle_type: u8,
            version: u8,
        }
        #[derive(Serialize)]
        struct Rally {
            points: [(); 0],
            version: u8,
        }
        #[derive(Serialize)]
        #[serde(rename_all = "camelCase")]
        struct PlanFile<'a> {
            file_type: &'static str,
            geo_fence: &'a RawValue,
            ground_station: &'static str,
            mission: Mission,
            rally_points: Rally,
            version: u8,
        }
        let doc = PlanFile {
            file_type: "Plan",
            geo_fence: fence,
            ground_station: "uavcoop",
            mission: Mission {
                cruise_speed: u.speed,
                firmware_type: m.options.firmware.mav_autopilot(),
                global_plan_altitude_mode: ALTITUDE_MODE_RELATIVE,
                hover_speed: u.speed,
                items,
                planned_home_position: [home.lat, home.lon, home_alt],
                vehicle_type: VEHICLE_FIXED_WING,
                version: 2,
            },
            rally_points: Rally { points: [], version: 2 },
            version: 1,
        };
        let mut out = Vec::with_capacity(fence.get().len() + 512 * (items_len + 4));
        // Serialising plain structs, strings and numbers to memory cannot fail.
        let _ = serde_json::to_writer_pretty(&mut out, &doc);
        out.push(b'\n');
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
