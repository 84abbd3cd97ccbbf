//! Shared by the cargo-fuzz targets (`fuzz/fuzz_targets/`) and their stable-toolchain runs in
//! `tests/fuzz.rs`: what each target does with its bytes, so both exercise the same code.
//!
//! - [`load_toml`], [`load_json`]: the scenario loader on arbitrary text: it returns a scenario
//!   or a refusal, never panics; a TOML refusal names an existing line.
//! - [`plan_small`]: the bytes decoded into a small valid scenario ([`small_scenario`]), then the
//!   whole plan and a short simulation: no panic, and every route passes `Trajectory::check`
//!   from its UAV's pose to its target.

#![allow(dead_code)]

use uavcoop::assignment::Solver;
use uavcoop::decide::plan_mission;
use uavcoop::geom::{Pose, Vec2};
use uavcoop::scenario::{Format, Scenario, load_str};
use uavcoop::sim::{SimOptions, simulate};

/// The loader on TOML text.
pub fn load_toml(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    if let Err(e) = load_str(&text, Format::Toml) {
        let line = e.line.expect("a TOML refusal carries its line");
        assert!(line >= 1 && line <= text.lines().count().max(1) + 1, "line {line} of {}: {e}", text.lines().count());
    }
}

/// The loader on JSON text.
pub fn load_json(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    if let Err(e) = load_str(&text, Format::Json) {
        if let Some(line) = e.line {
            assert!(line >= 1 && line <= text.lines().count().max(1) + 1, "line {line}: {e}");
        }
    }
}

/// Reads bytes as numbers; zeros past the end.
struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn byte(&mut self) -> u8 {
        match self.0.split_first() {
            Some((&b, rest)) => {
                self.0 = rest;
                b
            }
            None => 0,
        }
    }

    /// A number in `[0, 1]` from two bytes.
    fn unit(&mut self) -> f64 {
        f64::from(u16::from_le_bytes([self.byte(), self.byte()])) / f64::from(u16::MAX)
    }

    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    fn point(&mut self, size: Vec2) -> Vec2 {
        Vec2::new(self.range(0.0, size.x), self.range(0.0, size.y))
    }
}

/// A small valid scenario from bytes: 1–3 UAVs, 1–3 targets, 0–15 threats, 0–3 pop-ups, a region
/// from 50 m to 20 km wide, turn radii from 1 m to 2 km, any headings; positions may coincide.
pub fn small_scenario(data: &[u8]) -> Scenario {
    let mut b = Bytes(data);
    let size = Vec2::new(b.range(50.0, 20_000.0), b.range(50.0, 20_000.0));
    let n_uavs = 1 + b.byte() as usize % 3;
    let n_targets = 1 + b.byte() as usize % 3;
    let n_threats = b.byte() as usize % 16;
    let n_popups = b.byte() as usize % 4;
    let mut text = format!(
        "[region]\nmin = [0.0, 0.0]\nmax = [{:?}, {:?}]\n[planner]\nsafe_distance = {:?}\nno_fly_radius = {:?}\n\
         [simulation]\nsample_dt = 5.0\ntime_limit = 2000.0\n",
        size.x,
        size.y,
        b.range(0.0, 0.05) * size.x,
        b.range(0.0, 0.1) * size.x
    );
    for i in 0..n_uavs {
        let p = b.point(size);
        text += &format!(
            "[[uav]]\nid = \"U{i}\"\nposition = [{:?}, {:?}]\nheading = {:?}\nspeed = {:?}\nmin_turn_radius = {:?}\n\
             sensor_range = {:?}\n",
            p.x,
            p.y,
            b.range(-10.0, 10.0),
            b.range(5.0, 60.0),
            b.range(1.0, 2000.0),
            b.range(0.0, 0.3) * size.x
        );
    }
    for j in 0..n_targets {
        let p = b.point(size);
        text += &format!("[[target]]\nid = \"T{j}\"\nposition = [{:?}, {:?}]\n", p.x, p.y);
    }
    for _ in 0..n_threats {
        let p = b.point(size);
        text += &format!("[[threat]]\nposition = [{:?}, {:?}]\nstrength = {:?}\n", p.x, p.y, b.range(0.1, 3.0));
    }
    for k in 0..n_popups {
        let p = b.point(size);
        let time = if k % 2 == 0 { format!("time = {:?}\n", b.range(0.0, 300.0)) } else { String::new() };
        text += &format!("[[popup]]\nposition = [{:?}, {:?}]\n{time}", p.x, p.y);
    }
    load_str(&text, Format::Toml).unwrap_or_else(|e| panic!("the decoder writes valid scenarios: {e}\n{text}"))
}

/// The whole plan and a short simulation of [`small_scenario`]`(data)`; returns the number of
/// routes checked.
pub fn plan_small(data: &[u8]) -> usize {
    let s = small_scenario(data);
    let plan = match plan_mission(&s, Solver::Exact) {
        Ok(p) => p,
        // A refusal is an answer (e.g. a position the planner cannot use), not a crash.
        Err(_) => return 0,
    };
    for r in &plan.decision.routes {
        let u = &s.uavs[r.uav];
        let start = Pose::new(u.position, u.heading);
        let end = s.targets[r.target].position;
        if let Err(e) = r.trajectory.check(u.min_turn_radius, start, end) {
            panic!("route of {} to {} fails its check: {e:?}\n{s:?}", u.id, s.targets[r.target].id);
        }
    }
    let _ = simulate(&s, &SimOptions { max_samples: 100_000, ..SimOptions::default() });
    plan.decision.routes.len()
}
