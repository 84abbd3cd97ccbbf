//! `uavcoop export` and the `--export` flags of `plan` and `mission`: raw flags → validated
//! [`ExportOptions`] → the ground-station files of a plan.json / sim.json, plus `bench export`.

use super::Failure;
use anyhow::Context;
use std::path::Path;
use std::time::Instant;
use uavcoop::export::densify::{DEFAULT_CHORD_TOL_M, DEFAULT_MIN_LEG_M};
use uavcoop::export::ground::{ExportFormat, ExportOptions, Firmware, GroundMission, export_files};
use uavcoop::geo::Origin;

/// The `--firmware` values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum FirmwareArg {
    /// PX4 (firmwareType 12).
    Px4,
    /// ArduPilot (firmwareType 3).
    Ardupilot,
}

/// The options shared by `export` and the `--export` of `plan` and `mission`.
#[derive(clap::Args, Debug, Clone)]
pub struct GeoFlags {
    /// Largest distance (m) between an arc of the trajectory and the chords that replace it.
    #[arg(long, default_value_t = DEFAULT_CHORD_TOL_M, value_name = "M")]
    pub chord_tol: f64,
    /// Legs shorter than this (m) are reported: the autopilot switches waypoints early there.
    #[arg(long, default_value_t = DEFAULT_MIN_LEG_M, value_name = "M")]
    pub min_leg: f64,
    /// Autopilot of the QGroundControl plans.
    #[arg(long, value_enum, default_value = "px4")]
    pub firmware: FirmwareArg,
    /// Geographic origin (degrees, and metres above mean sea level, default 0) for a result
    /// without one, or to move the mission there.
    #[arg(long, value_name = "LAT,LON[,ALT]")]
    pub origin: Option<String>,
    /// Print how long exporting took, next to how long planning took.
    #[arg(long)]
    pub timings: bool,
}

/// `--format geojson,qgc,wpl` / `--export geojson,qgc,wpl`.
pub fn parse_format(s: &str) -> Result<ExportFormat, String> {
    s.parse()
}

/// `LAT,LON[,ALT]` → an origin (checked by the export).
fn parse_origin(s: &str) -> Result<Origin, Failure> {
    let bad = |why: &str| Failure::Input(anyhow::anyhow!("--origin {s:?}: {why}; give LAT,LON[,ALT] (degrees, m above mean sea level)"));
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if !(2..=3).contains(&parts.len()) {
        return Err(bad("needs two or three comma-separated numbers"));
    }
    let num = |t: &str| t.parse::<f64>().map_err(|_| bad(&format!("{t:?} is not a number")));
    let lat = num(parts[0])?;
    let lon = num(parts[1])?;
    let alt = parts.get(2).map(|t| num(t)).transpose()?.unwrap_or(0.0);
    Ok(Origin { lat, lon, alt })
}

impl GeoFlags {
    /// The validated options.
    pub fn options(&self) -> Result<ExportOptions, Failure> {
        let input = |m: String| Failure::Input(anyhow::anyhow!(m));
        if !(self.chord_tol.is_finite() && self.chord_tol > 0.0) {
            return Err(input(format!("--chord-tol {}: must be a positive number of metres", self.chord_tol)));
        }
        if !(self.min_leg.is_finite() && self.min_leg >= 0.0) {
            return Err(input(format!("--min-leg {}: must be a number of metres >= 0", self.min_leg)));
        }
        let firmware = match self.firmware {
            FirmwareArg::Px4 => Firmware::Px4,
            FirmwareArg::Ardupilot => Firmware::ArduPilot,
        };
        let origin = self.origin.as_deref().map(parse_origin).transpose()?;
        Ok(ExportOptions { chord_tol: self.chord_tol, min_leg: self.min_leg, firmware, origin })
    }
}

/// The files of the ground-station export of one JSON result (`name` for messages).
pub fn files(
    name: &str,
    json: &[u8],
    formats: &[ExportFormat],
    options: ExportOptions,
) -> Result<(GroundMission, Vec<(String, Vec<u8>)>), Failure> {
    let text = std::str::from_utf8(json).map_err(|e| Failure::Input(anyhow::anyhow!("{name}: not UTF-8: {e}")))?;
    let m = GroundMission::from_json(text, options).map_err(|e| Failure::Input(anyhow::anyhow!("{name}: {e}")))?;
    let files = export_files(&m, formats);
    Ok((m, files))
}

/// Per UAV: points and short legs.
pub fn print_stats(m: &GroundMission) {
    for s in m.stats() {
        println!(
            "  {}: {} points, {} legs shorter than {} m{}",
            s.uav,
            s.points,
            s.short_legs,
            m.options.min_leg,
            if s.shortest_leg.is_finite() { format!(" (shortest {:.1} m)", s.shortest_leg) } else { String::new() }
        );
    }
}

/// `uavcoop export RESULT --format … [--out DIR] …`.
pub fn run(result: &Path, formats: &[ExportFormat], out: &Path, flags: &GeoFlags, quiet: bool) -> Result<(), Failure> {
    let options = flags.options()?;
    let bytes = std::fs::read(result)
        .with_context(|| format!("reading {}", result.display()))
        .map_err(Failure::Input)?;
    let clock = Instant::now();
    let (m, files) = files(&result.display().to_string(), &bytes, formats, options)?;
    let export_s = clock.elapsed().as_secs_f64();
    super::write(out, &files)?;
    if !quiet {
        println!("exported {} routes (chord tolerance {} m):", m.routes.len(), options.chord_tol);
        print_stats(&m);
        if flags.timings {
            println!("times (ms): export {:.1} (reading, densifying, rendering; writing not included)", 1e3 * export_s);
        }
        super::print_written(out, &files);
    }
    Ok(())
}

/// `bench export`: plan a generated mission (with an origin), then export its plan.json in all
/// three formats; medians of `runs` runs of each, both printed.
pub fn bench(threats: usize, uavs: usize, targets: usize, runs: usize, seed: u64) -> anyhow::Result<()> {
    let mut s = super::bench::scenario(threats, uavs, targets, seed)?;
    s.origin = Some(Origin { lat: 40.80, lon: -119.15, alt: 1190.0 });
    println!(
        "export: {threats} threats, {uavs} UAVs, {targets} targets, region {:.0} m square, {} threads, {runs} runs (median)",
        s.region.size().x,
        rayon::current_num_threads()
    );
    let formats = [ExportFormat::GeoJson, ExportFormat::Qgc, ExportFormat::Wpl];
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (mut plan_t, mut json_t, mut read_t, mut fmt_t) = (Vec::new(), Vec::new(), Vec::new(), [Vec::new(), Vec::new(), Vec::new()]);
    let mut memory_t = Vec::new();
    let (mut summary, mut json_len) = (String::new(), 0);
    for _ in 0..runs.max(1) {
        let clock = Instant::now();
        let plan = uavcoop::decide::plan_mission(&s, uavcoop::assignment::Solver::Exact)?;
        plan_t.push(clock.elapsed().as_secs_f64());
        let clock = Instant::now();
        let from_memory = GroundMission::from_plan(&plan, ExportOptions::default())?;
        memory_t.push(clock.elapsed().as_secs_f64());
        drop(from_memory);
        let clock = Instant::now();
        let json = uavcoop::export::json::plan_json(&plan);
        json_t.push(clock.elapsed().as_secs_f64());
        json_len = json.len();
        drop(plan);
        let clock = Instant::now();
        let m = GroundMission::from_json(std::str::from_utf8(&json)?, ExportOptions::default())?;
        read_t.push(clock.elapsed().as_secs_f64());
        let mut out = Vec::new();
        for (k, f) in formats.iter().enumerate() {
            let clock = Instant::now();
            out.extend(export_files(&m, &[*f]));
            fmt_t[k].push(clock.elapsed().as_secs_f64());
        }
        let points: usize = m.routes.iter().map(|r| r.points.len()).sum();
        let bytes: usize = out.iter().map(|(_, b)| b.len()).sum();
        summary = format!("{} routes, {points} points, {} no-fly triangles; {} files, {:.1} MB", m.routes.len(), m.no_fly.len(), out.len(), bytes as f64 / 1e6);
    }
    let (plan_s, json_s, read_s, memory_s) = (median(plan_t), median(json_t), median(read_t), median(memory_t));
    let [g, q, w] = fmt_t.map(median);
    println!("  planning (plan_mission)          {:>9.1} ms", 1e3 * plan_s);
    println!("  plan.json to memory              {:>9.1} ms   ({:.1} MB; not part of either figure)", 1e3 * json_s, json_len as f64 / 1e6);
    println!("  export: read plan.json, densify  {:>9.1} ms", 1e3 * read_s);
    println!("  export: GeoJSON / QGC / WPL      {:>9.1} / {:.1} / {:.1} ms   ({summary})", 1e3 * g, 1e3 * q, 1e3 * w);
    let export_s = read_s + g + q + w;
    println!("  export total (uavcoop export)    {:>9.1} ms   = {:.2} x planning", 1e3 * export_s, export_s / plan_s);
    println!("  plan --export: from memory       {:>9.1} ms   (instead of reading plan.json)", 1e3 * memory_s);
    let in_run = memory_s + g + q + w;
    println!("  export total (plan --export)     {:>9.1} ms   = {:.2} x planning", 1e3 * in_run, in_run / plan_s);
    Ok(())
}

/// One export done inside `plan` or `mission`: its mission and how long it took (s).
pub struct Report {
    mission: GroundMission,
    seconds: f64,
}

/// Add the `--export` files of `plan` (every format, made from the plan in memory: the same
/// files as from its plan.json) and of the `sim.json` among `files` (its GeoJSON) to `files`.
/// Nothing is written here.
pub fn extend(
    files: &mut Vec<(String, Vec<u8>)>,
    plan: &uavcoop::decide::MissionPlan,
    formats: &[ExportFormat],
    flags: &GeoFlags,
) -> Result<Vec<Report>, Failure> {
    if formats.is_empty() {
        return Ok(Vec::new());
    }
    let options = flags.options()?;
    let mut reports = Vec::new();
    let clock = Instant::now();
    let mission = GroundMission::from_plan(plan, options).map_err(|e| Failure::Input(anyhow::anyhow!("plan.json: {e}")))?;
    let mut added = export_files(&mission, formats);
    reports.push(Report { mission, seconds: clock.elapsed().as_secs_f64() });
    for (name, bytes) in files.iter() {
        if name != "sim.json" || !formats.contains(&ExportFormat::GeoJson) {
            continue;
        }
        let wanted = [ExportFormat::GeoJson];
        let clock = Instant::now();
        let (mission, more) = self::files(name, bytes, &wanted, options)?;
        reports.push(Report { mission, seconds: clock.elapsed().as_secs_f64() });
        added.extend(more);
    }
    files.extend(added);
    Ok(reports)
}

/// Print the per-UAV figures of the exports (once: the plan's), and with `--timings` the
/// export time next to the planning time `planning_s`.
pub fn print_reports(reports: &[Report], flags: &GeoFlags, planning_s: f64) {
    let Some(first) = reports.first() else { return };
    println!("ground-station export (chord tolerance {} m):", first.mission.options.chord_tol);
    print_stats(&first.mission);
    if flags.timings {
        let export_s: f64 = reports.iter().map(|r| r.seconds).sum();
        println!("times (ms): planning {:.1}, export {:.1}", 1e3 * planning_s, 1e3 * export_s);
    }
}
