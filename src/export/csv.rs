//! `tracks.csv`: one row per track sample, `uav,t,x,y,heading` (id, s, m, m, rad), UAVs in
//! scenario order, samples in time order. Numbers are written with Rust's shortest round-trip
//! formatting, so the file is deterministic and lossless.

use crate::sim::SimResult;
use std::fmt::Write;

/// The CSV header line.
pub const TRACKS_HEADER: &str = "uav,t,x,y,heading";

/// `tracks.csv` as bytes.
pub fn tracks_csv(r: &SimResult) -> Vec<u8> {
    let mut out = String::with_capacity(64 * r.tracks.iter().map(Vec::len).sum::<usize>() + 32);
    out.push_str(TRACKS_HEADER);
    out.push('\n');
    for (u, track) in r.scenario.uavs.iter().zip(&r.tracks) {
        let id = quote(&u.id);
        for s in track {
            let _ = writeln!(out, "{id},{},{},{},{}", s.t, s.pose.position.x, s.pose.position.y, s.pose.heading);
        }
    }
    out.into_bytes()
}

/// An id as a CSV field: quoted (with doubled quotes) when it holds a comma, quote or newline.
fn quote(id: &str) -> String {
    if id.contains([',', '"', '\n', '\r']) { format!("\"{}\"", id.replace('"', "\"\"")) } else { id.to_string() }
}
