//! `tracks.csv`: one row per track sample, `uav,t,x,y,heading` (id, s, m, m, rad), UAVs in
//! scenario order, samples in time order. Numbers are written with Rust's shortest round-trip
//! formatting, so the file is deterministic and lossless. When the scenario has an origin, two
//! more columns `lat,lon` give the position in degrees (WGS84) with [`LAT_LON_DECIMALS`]
//! decimals (8 decimals of a degree: about 1 mm).

use crate::geo::Projection;
use crate::sim::SimResult;
use std::fmt::Write;

/// The CSV header line.
pub const TRACKS_HEADER: &str = "uav,t,x,y,heading";
/// The CSV header line when the scenario has an origin.
pub const TRACKS_HEADER_GEO: &str = "uav,t,x,y,heading,lat,lon";
/// Decimals of the `lat,lon` columns (degrees).
pub const LAT_LON_DECIMALS: usize = 8;

/// `tracks.csv` as bytes.
pub fn tracks_csv(r: &SimResult) -> Vec<u8> {
    let mut out = String::with_capacity(64 * r.tracks.iter().map(Vec::len).sum::<usize>() + 32);
    let proj = r.scenario.origin.map(Projection::new);
    out.push_str(if proj.is_some() { TRACKS_HEADER_GEO } else { TRACKS_HEADER });
    out.push('\n');
    for (u, track) in r.scenario.uavs.iter().zip(&r.tracks) {
        let id = quote(&u.id);
        for s in track {
            let p = s.pose.position;
            let _ = write!(out, "{id},{},{},{},{}", s.t, p.x, p.y, s.pose.heading);
            if let Some(g) = &proj {
                let ll = g.to_geo(p);
                let _ = write!(out, ",{:.*},{:.*}", LAT_LON_DECIMALS, ll.lat, LAT_LON_DECIMALS, ll.lon);
            }
            out.push('\n');
        }
    }
    out.into_bytes()
}

/// An id as a CSV field: quoted (with doubled quotes) when it holds a comma, quote or newline.
fn quote(id: &str) -> String {
    if id.contains([',', '"', '\n', '\r']) { format!("\"{}\"", id.replace('"', "\"\"")) } else { id.to_string() }
}
