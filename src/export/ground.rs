//! Ground-station exports: a plan or a simulation, read back from its `plan.json` / `sim.json`,
//! as a [`GroundMission`] in geographic coordinates, and the formats that write it
//! ([`GroundFormat`]: GeoJSON, QGroundControl `.plan`, MAVLink WPL 110).
//!
//! The mission is read from the JSON document, not from memory, so `uavcoop export` on a saved
//! file and `uavcoop plan --export` give the same bytes. Only the fields these exports need are
//! read (`scenario`, `triangulation`, `routes[].uav/target/trajectory/waypoints[].position/quality`,
//! and for a simulation `plan`, `events`, `tracks`); any other field is ignored, so files from
//! older and newer versions load.

use super::densify::{DEFAULT_CHORD_TOL_M, DEFAULT_MIN_LEG_M, DensifyError, densify, short_legs};
use crate::geo::{GeoError, LatLon, Origin, Projection};
use crate::geom::Vec2;
use crate::scenario::{RawScenario, Scenario, ScenarioError};
use crate::trajectory::Piece;
use rayon::prelude::*;
use serde::Deserialize;
use std::collections::HashMap;

/// `MAV_CMD_NAV_WAYPOINT`: fly to a position.
pub const MAV_CMD_NAV_WAYPOINT: u16 = 16;
/// `MAV_CMD_DO_CHANGE_SPEED`: set the speed.
pub const MAV_CMD_DO_CHANGE_SPEED: u16 = 178;
/// `MAV_FRAME_GLOBAL`: altitude above mean sea level (the WPL home row).
pub const MAV_FRAME_GLOBAL: u8 = 0;
/// `MAV_FRAME_MISSION`: a command without a position.
pub const MAV_FRAME_MISSION: u8 = 2;
/// `MAV_FRAME_GLOBAL_RELATIVE_ALT`: altitude above home.
pub const MAV_FRAME_GLOBAL_RELATIVE_ALT: u8 = 3;
/// `DO_CHANGE_SPEED` param 1: the speed is an airspeed (the model has no wind: airspeed is
/// ground speed).
pub const SPEED_TYPE_AIRSPEED: f64 = 0.0;
/// `DO_CHANGE_SPEED` param 3: leave the throttle alone.
pub const THROTTLE_NO_CHANGE: f64 = -1.0;
/// Coordinates are written rounded to this many decimals of a degree (1e-9° is 0.11 mm).
pub const DEGREE_DECIMALS: i32 = 9;
/// Altitudes are written rounded to this many decimals of a metre.
pub const ALTITUDE_DECIMALS: i32 = 3;

/// `x` written with exactly `d` decimals (`40.800000000` for `d = 9`), through integer
/// arithmetic: the digits of `format!("{x:.d$}")` (up to the rounding of `x · 10^d` to an
/// integer), several times faster on files of many thousand rows.
pub(crate) fn write_fixed(out: &mut String, x: f64, d: u32) {
    use std::fmt::Write;
    let scale = 10u64.pow(d);
    let n = (x * scale as f64).round();
    if !(n.abs() < 9e15) {
        let _ = write!(out, "{x:.*}", d as usize);
        return;
    }
    let n = n as i64;
    if n < 0 {
        out.push('-');
    }
    let a = n.unsigned_abs();
    let _ = write!(out, "{}.{:0w$}", a / scale, a % scale, w = d as usize);
}

/// `x` rounded to `d` decimals, for stable, readable output.
pub(crate) fn round(x: f64, d: i32) -> f64 {
    let s = 10f64.powi(d);
    let r = (x * s).round() / s;
    if r == 0.0 { 0.0 } else { r } // no "-0.0"
}

/// The autopilot a QGroundControl plan is for.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Firmware {
    /// PX4 (`firmwareType` 12, `MAV_AUTOPILOT_PX4`).
    #[default]
    Px4,
    /// ArduPilot (`firmwareType` 3, `MAV_AUTOPILOT_ARDUPILOTMEGA`).
    ArduPilot,
}

impl Firmware {
    /// The `MAV_AUTOPILOT` value QGroundControl writes as `firmwareType`.
    pub fn mav_autopilot(self) -> u8 {
        match self {
            Firmware::Px4 => 12,
            Firmware::ArduPilot => 3,
        }
    }
}

/// How to export: densification, the leg length reported as short, the autopilot, and an origin
/// for a result that has none (or to move it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExportOptions {
    /// Largest chord-to-arc distance (m), > 0 (default [`DEFAULT_CHORD_TOL_M`]).
    pub chord_tol: f64,
    /// Legs shorter than this (m) are counted as short (default [`DEFAULT_MIN_LEG_M`]).
    pub min_leg: f64,
    /// The autopilot of the QGroundControl plans.
    pub firmware: Firmware,
    /// Origin to use instead of the result's (required when the result has none).
    pub origin: Option<Origin>,
}

impl Default for ExportOptions {
    fn default() -> Self {
        ExportOptions { chord_tol: DEFAULT_CHORD_TOL_M, min_leg: DEFAULT_MIN_LEG_M, firmware: Firmware::Px4, origin: None }
    }
}

/// Why a result cannot be exported (all of them bad input).
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// Not a plan.json / sim.json.
    #[error("not a plan.json or sim.json: {0}")]
    Json(#[from] serde_json::Error),
    /// Its `scenario` section is refused.
    #[error("its scenario: {0}")]
    Scenario(#[from] ScenarioError),
    /// No origin in the result and none given.
    #[error(
        "the result has no geographic origin: give one with --origin LAT,LON[,ALT] (degrees, metres above mean sea level), \
         or add an [origin] table (lat, lon, alt) to the scenario and plan again"
    )]
    NoOrigin,
    /// A bad `--origin`, or a region too large for the origin.
    #[error("{what}: {error}")]
    Geo {
        /// Which value.
        what: String,
        /// Why.
        error: GeoError,
    },
    /// A route names a UAV or target not in the scenario.
    #[error("routes[{index}]: {what} {id:?} is not in the scenario")]
    UnknownId {
        /// Route index.
        index: usize,
        /// "uav" or "target".
        what: &'static str,
        /// The id.
        id: String,
    },
    /// A trajectory cannot be densified with these options.
    #[error("route of {uav}: {error}")]
    Densify {
        /// UAV id.
        uav: String,
        /// Why.
        error: DensifyError,
    },
}

/// Whether the result was a plan or a simulation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// A `plan.json`.
    Plan,
    /// A `sim.json` (routes of its t = 0 plan, tracks and events).
    Sim,
}

/// One UAV's route, densified.
#[derive(Clone, Debug)]
pub struct GroundRoute {
    /// Index of the UAV in the scenario.
    pub uav: usize,
    /// Index of the target in the scenario.
    pub target: usize,
    /// The trajectory pieces (local m).
    pub pieces: Vec<Piece>,
    /// The waypoints' positions (local m).
    pub waypoints: Vec<Vec2>,
    /// The densified trajectory (local m): start first, target last.
    pub points: Vec<Vec2>,
    /// The same points in degrees, rounded to [`DEGREE_DECIMALS`].
    pub points_lat_lon: Vec<LatLon>,
    /// Trajectory length (m).
    pub length: f64,
    /// Segments per construction, as plan.json gives them.
    pub constructions: serde_json::Value,
}

/// A flown track.
#[derive(Clone, Debug)]
pub struct GroundTrack {
    /// Index of the UAV in the scenario.
    pub uav: usize,
    /// Sample times (s).
    pub times: Vec<f64>,
    /// Sample positions (local m).
    pub points: Vec<Vec2>,
}

/// An event worth a point on a map.
#[derive(Clone, Debug, PartialEq)]
pub struct GroundEvent {
    /// Time (s).
    pub t: f64,
    /// `popup_detected`, `strike`, `target_destroyed` or `hold` (a UAV leaving the mission).
    pub kind: String,
    /// Where (local m).
    pub position: Vec2,
    /// The UAV involved, if any.
    pub uav: Option<String>,
    /// The target involved, if any.
    pub target: Option<String>,
}

/// A plan or simulation ready for geographic export.
#[derive(Clone, Debug)]
pub struct GroundMission {
    /// Plan or simulation.
    pub source: Source,
    /// The scenario (with the origin in use).
    pub scenario: Scenario,
    /// The projection about the origin.
    pub proj: Projection,
    /// The no-fly triangles (local m, counter-clockwise).
    pub no_fly: Vec<[Vec2; 3]>,
    /// One route per routed UAV, scenario order of the result.
    pub routes: Vec<GroundRoute>,
    /// Flown tracks (simulation only).
    pub tracks: Vec<GroundTrack>,
    /// Events (simulation only).
    pub events: Vec<GroundEvent>,
    /// The options it was made with.
    pub options: ExportOptions,
}

/// Per-UAV figures of an export.
#[derive(Clone, Debug, PartialEq)]
pub struct RouteStats {
    /// UAV id.
    pub uav: String,
    /// Points of the densified trajectory.
    pub points: usize,
    /// Legs shorter than [`ExportOptions::min_leg`].
    pub short_legs: usize,
    /// The shortest leg (m).
    pub shortest_leg: f64,
}

// ---- the documents as read (only what is needed; unknown fields ignored) ----

#[derive(Deserialize)]
struct ResultIn {
    scenario: RawScenario,
    #[serde(default)]
    triangulation: Option<TriangulationIn>,
    #[serde(default)]
    routes: Option<Vec<RouteIn>>,
    #[serde(default)]
    plan: Option<PlanIn>,
    #[serde(default)]
    events: Vec<EventIn>,
    #[serde(default)]
    tracks: HashMap<String, Vec<[f64; 4]>>,
}

#[derive(Deserialize)]
struct PlanIn {
    #[serde(default)]
    triangulation: Option<TriangulationIn>,
    #[serde(default)]
    routes: Vec<RouteIn>,
}

#[derive(Deserialize)]
struct TriangulationIn {
    vertices: Vec<[f64; 2]>,
    triangles: Vec<[usize; 3]>,
    no_fly: Vec<bool>,
}

#[derive(Deserialize)]
struct RouteIn {
    uav: String,
    target: String,
    #[serde(default)]
    waypoints: Vec<WaypointIn>,
    trajectory: Vec<Piece>,
    #[serde(default)]
    quality: Option<QualityIn>,
}

#[derive(Deserialize)]
struct WaypointIn {
    position: [f64; 2],
}

#[derive(Deserialize)]
struct QualityIn {
    #[serde(default)]
    constructions: serde_json::Value,
}

#[derive(Deserialize)]
struct EventIn {
    t: f64,
    kind: String,
    #[serde(default)]
    threat: Option<ThreatIn>,
    #[serde(default)]
    by: Option<String>,
    #[serde(default)]
    uav: Option<String>,
    #[serde(default)]
    target: Option<String>,
}

#[derive(Deserialize)]
struct ThreatIn {
    position: [f64; 2],
}

impl GroundMission {
    /// Read a `plan.json` or `sim.json` document and prepare it for export.
    ///
    /// # Errors
    ///
    /// Bad JSON, a refused scenario section, no origin (in the result or the options), a route
    /// naming an unknown UAV or target, a trajectory the chord tolerance cannot densify.
    pub fn from_json(text: &str, options: ExportOptions) -> Result<GroundMission, ExportError> {
        let doc: ResultIn = serde_json::from_str(text)?;
        let scenario = Scenario::validate(doc.scenario)?;
        let (source, tri, routes_in) = match doc.plan {
            Some(plan) => (Source::Sim, plan.triangulation, plan.routes),
            None => (Source::Plan, doc.triangulation, doc.routes.unwrap_or_default()),
        };
        Self::build(source, scenario, tri, routes_in, &doc.tracks, &doc.events, options)
    }

    /// The same mission as [`from_json`](Self::from_json) of the plan's `plan.json`, from the
    /// plan in memory (what `plan --export` does: no need to parse what was just written). The
    /// JSON round trip is exact, so both give the same files.
    pub fn from_plan(plan: &crate::decide::MissionPlan, options: ExportOptions) -> Result<GroundMission, ExportError> {
        let s = &plan.scenario;
        let d = &plan.decision;
        let t = super::json::TriangulationDoc::new(&plan.planner.triangulation, &d.paths.graph);
        let tri = TriangulationIn { vertices: t.vertices, triangles: t.triangles, no_fly: t.no_fly };
        let routes = d
            .routes
            .iter()
            .map(|r| RouteIn {
                uav: s.uavs[r.uav].id.clone(),
                target: s.targets[r.target].id.clone(),
                waypoints: r.waypoints.iter().map(|w| WaypointIn { position: w.position.into() }).collect(),
                trajectory: r.trajectory.pieces().to_vec(),
                quality: Some(QualityIn {
                    constructions: serde_json::to_value(r.quality.constructions).unwrap_or(serde_json::Value::Null),
                }),
            })
            .collect();
        Self::build(Source::Plan, s.clone(), Some(tri), routes, &HashMap::new(), &[], options)
    }

    fn build(
        source: Source,
        mut scenario: Scenario,
        tri: Option<TriangulationIn>,
        routes_in: Vec<RouteIn>,
        doc_tracks: &HashMap<String, Vec<[f64; 4]>>,
        doc_events: &[EventIn],
        options: ExportOptions,
    ) -> Result<GroundMission, ExportError> {
        if let Some(o) = options.origin {
            let o = o.check().map_err(|error| ExportError::Geo { what: "--origin".into(), error })?;
            scenario.origin = Some(o);
        }
        let origin = scenario.origin.ok_or(ExportError::NoOrigin)?;
        let proj = Projection::new(origin);
        for c in scenario.region.corners() {
            proj.check_range(c).map_err(|error| ExportError::Geo { what: format!("region corner {c:?}"), error })?;
        }
        let no_fly = tri
            .map(|t| {
                let v = |i: usize| t.vertices.get(i).copied().map(Vec2::from);
                t.triangles
                    .iter()
                    .zip(&t.no_fly)
                    .filter(|&(_, &nf)| nf)
                    .filter_map(|(tr, _)| Some([v(tr[0])?, v(tr[1])?, v(tr[2])?]))
                    .collect()
            })
            .unwrap_or_default();
        let uav_index: HashMap<&str, usize> = scenario.uavs.iter().enumerate().map(|(i, u)| (u.id.as_str(), i)).collect();
        let target_index: HashMap<&str, usize> =
            scenario.targets.iter().enumerate().map(|(i, t)| (t.id.as_str(), i)).collect();
        let mut routes = Vec::with_capacity(routes_in.len());
        for (index, r) in routes_in.into_iter().enumerate() {
            let unknown = |what, id: &str| ExportError::UnknownId { index, what, id: id.to_owned() };
            let uav = *uav_index.get(r.uav.as_str()).ok_or_else(|| unknown("uav", &r.uav))?;
            let target = *target_index.get(r.target.as_str()).ok_or_else(|| unknown("target", &r.target))?;
            let mut points = densify(&r.trajectory, options.chord_tol)
                .map_err(|error| ExportError::Densify { uav: r.uav.clone(), error })?;
            let start = scenario.uavs[uav].position;
            let goal = scenario.targets[target].position;
            if points.first().is_none_or(|p| p.dist(start) > super::densify::SAME_POINT_M) {
                points.insert(0, start);
            }
            if points.last().is_none_or(|p| p.dist(goal) > super::densify::SAME_POINT_M) {
                points.push(goal);
            }
            routes.push(GroundRoute {
                uav,
                target,
                length: r.trajectory.iter().map(|p| p.length).sum(),
                pieces: r.trajectory,
                waypoints: r.waypoints.iter().map(|w| Vec2::from(w.position)).collect(),
                points,
                points_lat_lon: Vec::new(),
                constructions: r.quality.map(|q| q.constructions).unwrap_or(serde_json::Value::Null),
            });
        }
        // Each point is projected once, for every format; routes in parallel (order kept).
        routes.par_iter_mut().for_each(|r| r.points_lat_lon = r.points.iter().map(|&p| lat_lon(&proj, p)).collect());
        let tracks = match source {
            Source::Plan => Vec::new(),
            Source::Sim => scenario
                .uavs
                .iter()
                .enumerate()
                .filter_map(|(uav, u)| {
                    let samples = doc_tracks.get(&u.id)?;
                    Some(GroundTrack {
                        uav,
                        times: samples.iter().map(|s| s[0]).collect(),
                        points: samples.iter().map(|s| Vec2::new(s[1], s[2])).collect(),
                    })
                })
                .collect(),
        };
        let mut events = Vec::new();
        for e in doc_events {
            let target_at = |id: &Option<String>| {
                id.as_deref().and_then(|id| target_index.get(id)).map(|&j| scenario.targets[j].position)
            };
            let position = match e.kind.as_str() {
                "popup_detected" => e.threat.as_ref().map(|t| Vec2::from(t.position)),
                "strike" | "target_destroyed" => target_at(&e.target),
                "hold" => e.uav.as_deref().and_then(|id| {
                    let track = tracks.iter().find(|tr| scenario.uavs[tr.uav].id == id)?;
                    let k = track.times.iter().rposition(|&t| t <= e.t)?;
                    Some(track.points[k])
                }),
                _ => None,
            };
            if let Some(position) = position {
                events.push(GroundEvent {
                    t: e.t,
                    kind: e.kind.clone(),
                    position,
                    uav: e.uav.clone().or_else(|| e.by.clone()),
                    target: e.target.clone(),
                });
            }
        }
        Ok(GroundMission { source, scenario, proj, no_fly, routes, tracks, events, options })
    }

    /// The origin in use.
    pub fn origin(&self) -> Origin {
        self.proj.origin()
    }

    /// A local point in degrees, rounded to [`DEGREE_DECIMALS`].
    pub fn lat_lon(&self, p: Vec2) -> LatLon {
        lat_lon(&self.proj, p)
    }

    /// Altitude above mean sea level (m) of a UAV's flight level.
    pub fn flight_alt_msl(&self, uav: usize) -> f64 {
        round(self.origin().alt + self.scenario.uavs[uav].altitude, ALTITUDE_DECIMALS)
    }

    /// Points, short legs and the shortest leg of every route.
    pub fn stats(&self) -> Vec<RouteStats> {
        self.routes
            .iter()
            .map(|r| RouteStats {
                uav: self.scenario.uavs[r.uav].id.clone(),
                points: r.points.len(),
                short_legs: short_legs(&r.points, self.options.min_leg),
                shortest_leg: r.points.windows(2).map(|w| w[0].dist(w[1])).fold(f64::INFINITY, f64::min),
            })
            .collect()
    }

    /// The mission items of a route, after the home position: `DO_CHANGE_SPEED` to the UAV's
    /// speed, then one `NAV_WAYPOINT` per densified point (frame relative to home, at the UAV's
    /// altitude), the first at the UAV's start, the last at its target.
    pub fn mission_items(&self, r: &GroundRoute) -> Vec<MissionItem> {
        let u = &self.scenario.uavs[r.uav];
        let alt = round(u.altitude, ALTITUDE_DECIMALS);
        let mut items = Vec::with_capacity(r.points.len() + 1);
        items.push(MissionItem {
            command: MAV_CMD_DO_CHANGE_SPEED,
            frame: MAV_FRAME_MISSION,
            params: [SPEED_TYPE_AIRSPEED, u.speed, THROTTLE_NO_CHANGE, 0.0],
            lat: 0.0,
            lon: 0.0,
            alt: 0.0,
        });
        items.extend(r.points_lat_lon.iter().map(|&g| {
            MissionItem {
                command: MAV_CMD_NAV_WAYPOINT,
                frame: MAV_FRAME_GLOBAL_RELATIVE_ALT,
                params: [0.0; 4],
                lat: g.lat,
                lon: g.lon,
                alt,
            }
        }));
        items
    }

    /// The home position of a route's UAV: its start, at the origin's altitude (m above mean
    /// sea level).
    pub fn home(&self, r: &GroundRoute) -> (LatLon, f64) {
        (self.lat_lon(self.scenario.uavs[r.uav].position), round(self.origin().alt, ALTITUDE_DECIMALS))
    }

    /// A file-name stem per route's UAV: the id with anything but ASCII letters, digits, `-`,
    /// `_` and `.` replaced by `_` (and a leading `.` too), made unique by a `-N` suffix.
    pub fn file_stems(&self) -> Vec<String> {
        let mut seen = std::collections::HashSet::new();
        self.routes
            .iter()
            .map(|r| {
                let id = &self.scenario.uavs[r.uav].id;
                let mut stem: String = id
                    .chars()
                    .enumerate()
                    .map(|(i, c)| if c.is_ascii_alphanumeric() || c == '-' || c == '_' || (c == '.' && i > 0) { c } else { '_' })
                    .collect();
                if !seen.insert(stem.clone()) {
                    let mut n = 2;
                    while !seen.insert(format!("{stem}-{n}")) {
                        n += 1;
                    }
                    stem = format!("{stem}-{n}");
                }
                stem
            })
            .collect()
    }
}

/// A local point in degrees through `proj`, rounded to [`DEGREE_DECIMALS`].
fn lat_lon(proj: &Projection, p: Vec2) -> LatLon {
    let g = proj.to_geo(p);
    LatLon::new(round(g.lat, DEGREE_DECIMALS), round(g.lon, DEGREE_DECIMALS))
}

/// One MAVLink mission item (the fields of a `.plan` SimpleItem and of a WPL row).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MissionItem {
    /// `MAV_CMD`.
    pub command: u16,
    /// `MAV_FRAME`.
    pub frame: u8,
    /// Params 1–4.
    pub params: [f64; 4],
    /// Latitude (degrees; 0 for a command without a position).
    pub lat: f64,
    /// Longitude (degrees).
    pub lon: f64,
    /// Altitude (m, in the item's frame).
    pub alt: f64,
}

/// An export format: the files (path relative to the output directory, bytes) of a mission.
/// Writing them is the caller's business ([`super::write_all`]).
pub trait GroundFormat {
    /// The files of `m`.
    fn files(&self, m: &GroundMission) -> Vec<(String, Vec<u8>)>;
}

/// The formats `--format` / `--export` name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ExportFormat {
    /// `plan.geojson` / `sim.geojson`.
    GeoJson,
    /// `qgc/<UAV>.plan`.
    Qgc,
    /// `wpl/<UAV>.waypoints`.
    Wpl,
}

impl std::str::FromStr for ExportFormat {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "geojson" => Ok(ExportFormat::GeoJson),
            "qgc" => Ok(ExportFormat::Qgc),
            "wpl" => Ok(ExportFormat::Wpl),
            _ => Err(format!("unknown export format {s:?}: give geojson, qgc or wpl (comma-separated for several)")),
        }
    }
}

/// The files of every format in `formats` (each once, in the order given).
pub fn export_files(m: &GroundMission, formats: &[ExportFormat]) -> Vec<(String, Vec<u8>)> {
    let mut done = Vec::new();
    let mut files = Vec::new();
    for &f in formats {
        if done.contains(&f) {
            continue;
        }
        done.push(f);
        let fmt: &dyn GroundFormat = match f {
            ExportFormat::GeoJson => &super::geojson::GeoJson,
            ExportFormat::Qgc => &super::qgc::Qgc,
            ExportFormat::Wpl => &super::wpl::Wpl,
        };
        files.extend(fmt.files(m));
    }
    files
}
