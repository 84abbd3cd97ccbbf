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
use serde_json::{Value, json};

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

    fn geofence(m: &GroundMission) -> Value {
        let mut polygons = vec![json!({"inclusion": true, "polygon": Self::polygon(m, &m.scenario.region.corners()), "version": 1})];
        polygons.extend(m.no_fly.iter().map(|t| json!({"inclusion": false, "polygon": Self::polygon(m, t), "version": 1})));
        json!({"circles": [], "polygons": polygons, "version": 2})
    }

    /// The plan of one route.
    pub fn document(m: &GroundMission, r: &GroundRoute, fence: &Value) -> Vec<u8> {
        let u = &m.scenario.uavs[r.uav];
        let items: Vec<Value> = m
            .mission_items(r)
            .iter()
            .enumerate()
            .map(|(i, it)| {
                let positioned = it.frame == MAV_FRAME_GLOBAL_RELATIVE_ALT;
                let mut item = json!({
                    "autoContinue": true,
                    "command": it.command,
                    "doJumpId": i + 1,
                    "frame": it.frame,
                    "params": [it.params[0], it.params[1], it.params[2], it.params[3], it.lat, it.lon, it.alt],
                    "type": "SimpleItem",
                });
                if positioned {
                    item["AMSLAltAboveTerrain"] = Value::Null;
                    item["Altitude"] = json!(it.alt);
                    item["AltitudeMode"] = json!(ALTITUDE_MODE_RELATIVE);
                }
                item
            })
            .collect();
        let (home, home_alt) = m.home(r);
        let doc = json!({
            "fileType": "Plan",
            "geoFence": fence,
            "groundStation": "uavcoop",
            "mission": {
                "cruiseSpeed": u.speed,
                "firmwareType": m.options.firmware.mav_autopilot(),
                "globalPlanAltitudeMode": ALTITUDE_MODE_RELATIVE,
                "hoverSpeed": u.speed,
                "items": items,
                "plannedHomePosition": [home.lat, home.lon, home_alt],
                "vehicleType": VEHICLE_FIXED_WING,
                "version": 2,
            },
            "rallyPoints": {"points": [], "version": 2},
            "version": 1,
        });
        super::json::to_bytes(&doc)
    }
}

impl GroundFormat for Qgc {
    fn files(&self, m: &GroundMission) -> Vec<(String, Vec<u8>)> {
        let fence = Self::geofence(m);
        m.routes
            .iter()
            .zip(m.file_stems())
            .map(|(r, stem)| (format!("qgc/{stem}.plan"), Self::document(m, r, &fence)))
            .collect()
    }
}
