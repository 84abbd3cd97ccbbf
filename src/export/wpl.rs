//! `wpl/<UAV>.waypoints`: the mission of [`GroundMission::mission_items`] as a QGC WPL 110 text
//! file (read by Mission Planner, QGroundControl and pymavlink's `MAVWPLoader`).
//!
//! The first line is `QGC WPL 110`; then one tab-separated row per item,
//! `INDEX CURRENT FRAME COMMAND P1 P2 P3 P4 LAT LON ALT AUTOCONTINUE`. Row 0 is the home
//! position (frame 0, altitude above mean sea level: the origin's), marked current; the items
//! follow from index 1. Coordinates have [`DEGREE_DECIMALS`] decimals, altitudes [`ALTITUDE_DECIMALS`].

use super::ground::{GroundFormat, GroundMission, GroundRoute, MAV_CMD_NAV_WAYPOINT, MAV_FRAME_GLOBAL, write_fixed, DEGREE_DECIMALS, ALTITUDE_DECIMALS};
use rayon::prelude::*;
use std::fmt::Write;

/// The WPL 110 writer.
pub struct Wpl;

/// The header line.
pub const WPL_HEADER: &str = "QGC WPL 110";

impl Wpl {
    /// The file of one route.
    pub fn document(m: &GroundMission, r: &GroundRoute) -> Vec<u8> {
        let items = m.mission_items(r);
        let mut out = String::with_capacity(64 * (items.len() + 2));
        out.push_str(WPL_HEADER);
        out.push('\n');
        let (home, home_alt) = m.home(r);
        let mut row = |i: usize, current: u8, frame: u8, cmd: u16, p: [f64; 4], lat: f64, lon: f64, alt: f64| {
            let _ = write!(out, "{i}\t{current}\t{frame}\t{cmd}\t{}\t{}\t{}\t{}\t", p[0], p[1], p[2], p[3]);
            write_fixed(&mut out, lat, DEGREE_DECIMALS as u32);
            out.push('\t');
            write_fixed(&mut out, lon, DEGREE_DECIMALS as u32);
            out.push('\t');
            write_fixed(&mut out, alt, ALTITUDE_DECIMALS as u32);
            out.push_str("\t1\n");
        };
        row(0, 1, MAV_FRAME_GLOBAL, MAV_CMD_NAV_WAYPOINT, [0.0; 4], home.lat, home.lon, home_alt);
        for (k, it) in items.iter().enumerate() {
            row(k + 1, 0, it.frame, it.command, it.params, it.lat, it.lon, it.alt);
        }
        out.into_bytes()
    }
}

impl GroundFormat for Wpl {
    fn files(&self, m: &GroundMission) -> Vec<(String, Vec<u8>)> {
        let stems = m.file_stems();
        m.routes.par_iter().zip(stems.par_iter()).map(|(r, stem)| (format!("wpl/{stem}.waypoints"), Self::document(m, r))).collect()
    }
}
