//! Writing a [`Scenario`] back as a TOML scenario file (FORMATS.md structure).
//!
//! Every field is written, defaults included, so the file documents itself. Headings are written
//! as `heading` in radians (not `heading_deg`): the value round-trips exactly. Floats are written
//! with Rust's shortest round-trip representation, so [`load_str`](super::load_str) gives back an
//! equal scenario (with `altitudes_assigned = false`: the altitudes are then given).

use crate::geom::Vec2;
use crate::scenario::{ForceOver, Reassign, Scenario};
use std::fmt::Write;

/// A finite float as a TOML float literal (`30.0`, `1e-7`, `-0.5`). `{:?}` is the shortest
/// representation that parses back to the same f64 and always has a `.` or an exponent, which
/// TOML needs to read a float.
struct F(f64);

impl std::fmt::Display for F {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:?}", self.0)
    }
}

/// A point as a TOML array `[x, y]`.
struct P(Vec2);

impl std::fmt::Display for P {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "[{:?}, {:?}]", self.0.x, self.0.y)
    }
}

/// A TOML basic string.
fn string(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            '\r' => out.push_str("\\r"),
            c if c.is_control() => {
                let _ = write!(out, "\\u{:04X}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

impl Scenario {
    /// The scenario as a TOML scenario file (FORMATS.md), every field written, headings as
    /// `heading` (rad). Loading it back with [`load_str`](super::load_str) gives an equal
    /// scenario, except that `altitudes_assigned` is then false.
    pub fn to_toml_string(&self) -> String {
        // Writing to a String cannot fail: the `let _ =` discards an always-Ok result.
        let mut s = String::with_capacity(256 + 64 * (self.threats.len() + self.popups.len()));
        let _ = writeln!(s, "name = {}", string(&self.name));
        if let Some(o) = &self.origin {
            let _ = writeln!(s, "\n[origin]");
            let _ = writeln!(s, "lat = {}  # degrees, WGS84", F(o.lat));
            let _ = writeln!(s, "lon = {}  # degrees, WGS84", F(o.lon));
            let _ = writeln!(s, "alt = {}  # m above mean sea level", F(o.alt));
        }
        let _ = writeln!(s, "\n[region]");
        let _ = writeln!(s, "min = {}", P(self.region.min));
        let _ = writeln!(s, "max = {}", P(self.region.max));
        let _ = writeln!(s, "\n[weights]");
        let _ = writeln!(s, "alpha = {}", F(self.weights.alpha));
        let _ = writeln!(s, "beta = {}", F(self.weights.beta));
        let p = &self.planner;
        let _ = writeln!(s, "\n[planner]");
        let _ = writeln!(s, "safe_distance = {}  # m", F(p.safe_distance));
        let _ = writeln!(s, "no_fly_radius = {}  # m, 0 = off", F(p.no_fly_radius));
        let force = match p.force_over {
            ForceOver::Assigned => "assigned",
            ForceOver::All => "all",
        };
        let _ = writeln!(s, "force_over = \"{force}\"");
        let _ = writeln!(s, "trajectory = \"{}\"", p.trajectory.as_str());
        let m = &self.simulation;
        let _ = writeln!(s, "\n[simulation]");
        let _ = writeln!(s, "sample_dt = {}  # s", F(m.sample_dt));
        let _ = writeln!(s, "time_limit = {}  # s", F(m.time_limit));
        let reassign = match m.reassign {
            Reassign::All => "all",
            Reassign::None => "none",
        };
        let _ = writeln!(s, "reassign = \"{reassign}\"");
        let _ = writeln!(s, "hits_required = {}", m.hits_required);
        if let Some(a) = &self.attrition {
            let _ = writeln!(s, "\n[attrition]");
            let _ = writeln!(s, "kappa = {}  # hazard per unit of exposure", F(a.kappa));
            let _ = writeln!(s, "p_kill = {}", F(a.p_kill));
            let _ = writeln!(s, "seed = {}", a.seed);
        }
        for u in &self.uavs {
            let _ = writeln!(s, "\n[[uav]]");
            let _ = writeln!(s, "id = {}", string(&u.id));
            let _ = writeln!(s, "position = {}", P(u.position));
            let _ = writeln!(s, "heading = {}  # rad", F(u.heading));
            let _ = writeln!(s, "speed = {}  # m/s", F(u.speed));
            let _ = writeln!(s, "min_turn_radius = {}  # m", F(u.min_turn_radius));
            let _ = writeln!(s, "altitude = {}  # m", F(u.altitude));
            let _ = writeln!(s, "sensor_range = {}  # m", F(u.sensor_range));
        }
        for t in &self.targets {
            let _ = writeln!(s, "\n[[target]]");
            let _ = writeln!(s, "id = {}", string(&t.id));
            let _ = writeln!(s, "position = {}", P(t.position));
        }
        for t in &self.threats {
            let _ = writeln!(s, "\n[[threat]]");
            let _ = writeln!(s, "position = {}", P(t.position));
            let _ = writeln!(s, "strength = {}", F(t.strength));
        }
        for t in &self.popups {
            let _ = writeln!(s, "\n[[popup]]");
            let _ = writeln!(s, "position = {}", P(t.position));
            let _ = writeln!(s, "strength = {}", F(t.strength));
            if let Some(time) = t.time {
                let _ = writeln!(s, "time = {}  # s", F(time));
            }
        }
        s
    }
}
