//! Loading and validation: raw TOML / JSON → [`Scenario`] (SPEC §1, FORMATS.md "Scenario").
//!
//! # Method
//!
//! 1. The text is deserialised (serde) into a [`RawScenario`], which mirrors the file exactly:
//!    every field optional, unknown fields refused everywhere (a misspelt key is an error, never
//!    silently ignored). TOML and JSON share the same structure.
//! 2. [`Scenario::validate`] turns the raw file into a [`Scenario`] in one step: it fills the
//!    defaults and refuses anything SPEC §1 calls invalid, naming the field (`uav[2].speed`).
//! 3. For TOML, the field path of a refusal is looked up in a span-preserving parse of the same
//!    text to give the 1-based line of the field (of its table when the field is missing).
//!    Syntax and type errors carry the line of the offending byte.
//!
//! The loader never panics, whatever the bytes (property-tested against random and mutated input).
//!
//! The user-facing rules (defaults, altitudes, headings) are documented on
//! [`Scenario::validate`], which is public.

mod geo;
mod angle;
mod json_span;
mod path;
mod pieces;
mod point;
mod write;

pub use angle::MAX_HEADING_RAD;

use super::{Attrition, ForceOver, Popup, TrajectoryMode, Reassign, Region, Scenario, Target, Threat, Uav, Weights};
use super::{ALTITUDE_BASE, ALTITUDE_STEP, PlannerParams, SimParams};
use crate::geo::{LatLon, Projection};
use crate::geom::Vec2;
use path::{FieldPath, line_of_offset, offset_of, path_at};
use serde::Deserialize;
use std::collections::HashMap;
use std::fmt;
use std::path::{Path, PathBuf};

/// Default region (m) when the file has no `[region]` table: FORMATS.md's example values.
pub const DEFAULT_REGION: Region =
    Region { min: Vec2::new(0.0, 0.0), max: Vec2::new(8000.0, 6000.0) };

/// Largest accepted coordinate magnitude (m) of the region and of every position. Far beyond any
/// mission area, and far inside what the triangulation (spade accepts magnitudes up to about
/// 3e60) and the threat field (`d⁴` of Eq. 1) can represent.
pub const MAX_COORDINATE: f64 = 1.0e9;

/// Smallest accepted non-zero coordinate magnitude (m): the triangulation cannot represent
/// magnitudes below about 1.8e-43 other than 0, and squared distances of such values underflow.
pub const MIN_COORDINATE: f64 = 1.0e-30;

/// The note [`Scenario::notes`] carries when the file gives `simulation.dt`.
pub const DT_IGNORED_NOTE: &str =
    "simulation.dt is ignored: the simulation is exact between events (tracks are sampled every simulation.sample_dt)";

/// Default scenario name when the file gives none.
pub const DEFAULT_NAME: &str = "unnamed";

/// The two accepted file formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// TOML (the primary format; refusals name the line).
    Toml,
    /// The same structure as JSON.
    Json,
}

impl Format {
    /// The format a file name implies: `.json` (any case) is JSON, anything else TOML.
    pub fn from_path(path: &Path) -> Format {
        match path.extension().and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("json") => Format::Json,
            _ => Format::Toml,
        }
    }
}

/// The scenario file as written, before validation: every key optional, unknown keys refused.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a scenario table")]
pub struct RawScenario {
    /// Free-form name.
    pub name: Option<String>,
    /// `[origin]`: the geographic frame (optional).
    pub origin: Option<RawOrigin>,
    /// `[region]`.
    pub region: Option<RawRegion>,
    /// `[weights]`.
    pub weights: Option<RawWeights>,
    /// `[planner]`.
    pub planner: Option<RawPlanner>,
    /// `[simulation]`.
    pub simulation: Option<RawSimulation>,
    /// `[attrition]` (optional): losses and strike failures.
    pub attrition: Option<RawAttrition>,
    /// `[[uav]]`.
    #[serde(default)]
    pub uav: Vec<RawUav>,
    /// `[[target]]`.
    #[serde(default)]
    pub target: Vec<RawTarget>,
    /// `[[threat]]`.
    #[serde(default)]
    pub threat: Vec<RawThreat>,
    /// `[[popup]]`.
    #[serde(default)]
    pub popup: Vec<RawPopup>,
}

/// `[origin]` as written: where local `(0, 0)` lies on WGS84.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, expecting = "an [origin] table")]
pub struct RawOrigin {
    /// Latitude (degrees).
    pub lat: Option<f64>,
    /// Longitude (degrees).
    pub lon: Option<f64>,
    /// Altitude above mean sea level (m), default 0.
    pub alt: Option<f64>,
}

/// `[region]` as written (m, or degrees with an origin).
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [region] table")]
pub struct RawRegion {
    /// South-west corner (m).
    #[serde(default, deserialize_with = "point::option")]
    pub min: Option<Vec2>,
    /// North-east corner (m).
    #[serde(default, deserialize_with = "point::option")]
    pub max: Option<Vec2>,
    /// South-west corner of a latitude/longitude box, `[south, west]` (degrees).
    #[serde(default, deserialize_with = "point::lat_lon")]
    pub min_lat_lon: Option<LatLon>,
    /// North-east corner of a latitude/longitude box, `[north, east]` (degrees).
    #[serde(default, deserialize_with = "point::lat_lon")]
    pub max_lat_lon: Option<LatLon>,
}

/// `[weights]` as written.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [weights] table")]
pub struct RawWeights {
    /// Threat weight of Eq. 2 and Eq. 3.
    pub alpha: Option<f64>,
    /// Length weight of Eq. 2 and Eq. 3.
    pub beta: Option<f64>,
}

/// `[planner]` as written.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [planner] table")]
pub struct RawPlanner {
    /// Midpoint eligibility distance (m).
    pub safe_distance: Option<f64>,
    /// No-fly radius (m), 0 = off.
    pub no_fly_radius: Option<f64>,
    /// `"assigned"` or `"all"`.
    pub force_over: Option<ForceOver>,
    /// `"corridor"` or `"paper"`.
    pub trajectory: Option<TrajectoryMode>,
}

/// `[simulation]` as written.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [simulation] table")]
pub struct RawSimulation {
    /// Former integration step (s): accepted and ignored (the simulation is exact between
    /// events); [`Scenario::notes`] then says so.
    pub dt: Option<f64>,
    /// Track sampling step (s).
    pub sample_dt: Option<f64>,
    /// Mission time limit (s).
    pub time_limit: Option<f64>,
    /// `"all"` or `"none"`.
    pub reassign: Option<Reassign>,
    /// Strikes to destroy a target (read as a signed integer so that 0 and negatives get a
    /// validation message rather than a type error).
    pub hits_required: Option<i64>,
}

/// `[attrition]` as written.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, expecting = "an [attrition] table")]
pub struct RawAttrition {
    /// Hazard per unit of exposure (m⁴ / (strength · s)); required.
    pub kappa: Option<f64>,
    /// Kill probability of one strike (default 1).
    pub p_kill: Option<f64>,
    /// Seed of the draws (default 0; read signed so that negatives get a validation message).
    pub seed: Option<i64>,
}

/// `[[uav]]` as written.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [[uav]] table")]
pub struct RawUav {
    /// Unique id.
    pub id: Option<String>,
    /// Initial position (m).
    #[serde(default, deserialize_with = "point::option")]
    pub position: Option<Vec2>,
    /// Position as `[lat, lon]` (degrees; needs an `[origin]`).
    #[serde(default, deserialize_with = "point::lat_lon")]
    pub lat_lon: Option<LatLon>,
    /// Initial heading (rad).
    pub heading: Option<f64>,
    /// Initial heading (degrees).
    pub heading_deg: Option<f64>,
    /// Speed (m/s).
    pub speed: Option<f64>,
    /// Minimum turn radius (m).
    pub min_turn_radius: Option<f64>,
    /// Altitude (m).
    pub altitude: Option<f64>,
    /// Pop-up sensing range (m).
    pub sensor_range: Option<f64>,
}

/// `[[target]]` as written.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [[target]] table")]
pub struct RawTarget {
    /// Unique id.
    pub id: Option<String>,
    /// Position (m).
    #[serde(default, deserialize_with = "point::option")]
    pub position: Option<Vec2>,
    /// Position as `[lat, lon]` (degrees; needs an `[origin]`).
    #[serde(default, deserialize_with = "point::lat_lon")]
    pub lat_lon: Option<LatLon>,
}

/// `[[threat]]` as written.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [[threat]] table")]
pub struct RawThreat {
    /// Position (m).
    #[serde(default, deserialize_with = "point::option")]
    pub position: Option<Vec2>,
    /// Position as `[lat, lon]` (degrees; needs an `[origin]`).
    #[serde(default, deserialize_with = "point::lat_lon")]
    pub lat_lon: Option<LatLon>,
    /// Strength (default 1).
    pub strength: Option<f64>,
}

/// `[[popup]]` as written.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [[popup]] table")]
pub struct RawPopup {
    /// Position (m).
    #[serde(default, deserialize_with = "point::option")]
    pub position: Option<Vec2>,
    /// Position as `[lat, lon]` (degrees; needs an `[origin]`).
    #[serde(default, deserialize_with = "point::lat_lon")]
    pub lat_lon: Option<LatLon>,
    /// Strength (default 1).
    pub strength: Option<f64>,
    /// Detection time (s); absent or `null`: detected by sensor.
    pub time: Option<f64>,
}

/// A refused scenario: which field, on which line (TOML), and why.
///
/// Displays as `scenario.toml:14: uav[2].speed = -3: must be > 0 (m/s)`: the file (when loaded
/// with [`load_file`]), the line (when known), then [`message`](Self::message).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub struct ScenarioError {
    /// Path of the offending field, e.g. `uav[2].speed` (None for errors not tied to a field,
    /// such as a TOML syntax error outside any key or an unreadable file).
    pub field: Option<String>,
    /// 1-based line in the file, where known (TOML and JSON: always for syntax, type and
    /// validation errors).
    pub line: Option<usize>,
    /// 1-based column (bytes) in the line, where known (JSON).
    pub column: Option<usize>,
    /// What is wrong and how to fix it, starting with the field and its value where known.
    pub message: String,
    /// The file, when loaded with [`load_file`].
    pub file: Option<PathBuf>,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (&self.file, self.line, self.column) {
            (Some(p), Some(l), Some(c)) => write!(f, "{}:{l}:{c}: ", p.display())?,
            (Some(p), Some(l), None) => write!(f, "{}:{l}: ", p.display())?,
            (Some(p), None, _) => write!(f, "{}: ", p.display())?,
            (None, Some(l), Some(c)) => write!(f, "line {l}, column {c}: ")?,
            (None, Some(l), None) => write!(f, "line {l}: ")?,
            (None, None, _) => {}
        }
        f.write_str(&self.message)
    }
}

/// A validation refusal before its line is known.
#[derive(Debug)]
struct Invalid {
    path: FieldPath,
    message: String,
}

impl Invalid {
    fn into_error(self) -> ScenarioError {
        ScenarioError { field: Some(self.path.to_string()), line: None, column: None, message: self.message, file: None }
    }
}

/// Where a value sits, without allocating: `table`, `table[index]`, `table.key` or
/// `table[index].key`. Turned into a [`FieldPath`] only when a refusal needs it, so validating
/// 100 000 threats allocates nothing per threat.
#[derive(Clone, Copy, Debug)]
struct Loc {
    table: &'static str,
    index: Option<usize>,
    key: Option<&'static str>,
}

impl Loc {
    /// A top-level key or table.
    const fn top(table: &'static str) -> Loc {
        Loc { table, index: None, key: None }
    }

    /// An element of an array of tables.
    const fn item(table: &'static str, index: usize) -> Loc {
        Loc { table, index: Some(index), key: None }
    }

    /// A key of this table.
    const fn at(self, key: &'static str) -> Loc {
        Loc { key: Some(key), ..self }
    }

    fn path(self) -> FieldPath {
        let mut p = match self.index {
            Some(i) => FieldPath::item(self.table, i),
            None => FieldPath::key(self.table),
        };
        if let Some(k) = self.key {
            p = p.join(k);
        }
        p
    }
}

/// A number as messages show it: shortest round-trip digits (`-3`, `0.5`, `NaN`, `inf`), in
/// exponent form below 1e-6 or from 1e16 on (`5e299`, not 300 digits).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Short(pub f64);

impl fmt::Display for Short {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let a = self.0.abs();
        if a != 0.0 && a.is_finite() && !(1e-6..1e16).contains(&a) { write!(f, "{:e}", self.0) } else { write!(f, "{}", self.0) }
    }
}

use Short as Num;

fn fmt_vec(v: Vec2) -> String {
    format!("[{}, {}]", Num(v.x), Num(v.y))
}

fn missing(loc: Loc, what: &str) -> Invalid {
    let path = loc.path();
    let message = format!("{path}: missing; {what}");
    Invalid { path, message }
}

fn bad(loc: Loc, value: impl fmt::Display, why: &str) -> Invalid {
    let path = loc.path();
    let message = format!("{path} = {value}: {why}");
    Invalid { path, message }
}

fn finite(loc: Loc, x: f64, unit: &str) -> Result<f64, Invalid> {
    if x.is_finite() { Ok(x) } else { Err(bad(loc, Num(x), &format!("must be a finite number ({unit})"))) }
}

fn positive(loc: Loc, x: f64, unit: &str) -> Result<f64, Invalid> {
    finite(loc, x, unit)?;
    if x > 0.0 { Ok(x) } else { Err(bad(loc, Num(x), &format!("must be > 0 ({unit})"))) }
}

fn non_negative(loc: Loc, x: f64, unit: &str) -> Result<f64, Invalid> {
    finite(loc, x, unit)?;
    if x >= 0.0 { Ok(x) } else { Err(bad(loc, Num(x), &format!("must be >= 0 ({unit})"))) }
}

/// Whether a coordinate lies in the supported range: 0, or a magnitude in
/// [`MIN_COORDINATE`, `MAX_COORDINATE`].
fn coordinate_supported(c: f64) -> bool {
    c == 0.0 || (MIN_COORDINATE..=MAX_COORDINATE).contains(&c.abs())
}

fn finite_vec(loc: Loc, v: Vec2) -> Result<Vec2, Invalid> {
    if !(v.x.is_finite() && v.y.is_finite()) {
        return Err(bad(loc, fmt_vec(v), "coordinates must be finite numbers (m)"));
    }
    if coordinate_supported(v.x) && coordinate_supported(v.y) {
        Ok(v)
    } else {
        let why = format!(
            "coordinates must be 0 or of magnitude between {} and {} (m)",
            Num(MIN_COORDINATE),
            Num(MAX_COORDINATE)
        );
        Err(bad(loc, fmt_vec(v), &why))
    }
}

/// A position: present, finite, inside the region.
fn position(item: Loc, p: Option<Vec2>, region: &Region) -> Result<Vec2, Invalid> {
    let loc = item.at("position");
    let p = p.ok_or_else(|| missing(loc, "give `position = [x, y]` (m)"))?;
    let p = finite_vec(loc, p)?;
    if region.contains(p) {
        Ok(p)
    } else {
        Err(bad(loc, fmt_vec(p), &format!("outside the region {} to {} (m)", fmt_vec(region.min), fmt_vec(region.max))))
    }
}

/// An id: present, non-empty, unique among `seen` (id → index of its first holder).
fn id<'a>(item: Loc, id: Option<&'a String>, seen: &mut HashMap<&'a str, usize>) -> Result<String, Invalid> {
    let loc = item.at("id");
    let id = id.ok_or_else(|| missing(loc, "give a unique `id` string"))?;
    if id.is_empty() {
        return Err(bad(loc, "\"\"", "must not be empty"));
    }
    if let Some(&first) = seen.get(id.as_str()) {
        return Err(bad(loc, format!("{id:?}"), &format!("duplicate id (also {}[{first}])", item.table)));
    }
    seen.insert(id.as_str(), item.index.unwrap_or(0));
    Ok(id.clone())
}

impl Scenario {
    /// Validate a raw scenario: fill the defaults and refuse invalid input (SPEC §1), naming the
    /// field. The returned error has no line: [`load_str`] adds it for TOML.
    ///
    /// # Defaults (FORMATS.md)
    ///
    /// Only `uav` and `target` are required. An omitted table takes the values FORMATS.md shows,
    /// except the planner distances, which default to 0:
    ///
    /// | field | default |
    /// |---|---|
    /// | `name` | `"unnamed"` |
    /// | `region` | `min = [0, 0]`, `max = [8000, 6000]` (m); when the table is given, both keys are required |
    /// | `weights.alpha`, `weights.beta` | 0.5, 0.5 |
    /// | `planner.safe_distance`, `planner.no_fly_radius` | 0 m, 0 m (no-fly triangles off) |
    /// | `planner.force_over` | `"assigned"` |
    /// | `planner.trajectory` | `"corridor"` (SPEC §5.1; `"paper"` for §5.2) |
    /// | `simulation.sample_dt`, `time_limit` | 1.0 s, 3600 s (`simulation.dt` is ignored) |
    /// | `simulation.reassign`, `hits_required` | `"all"`, 1 |
    /// | `uav.heading` / `uav.heading_deg` | 0 (east); give at most one of the two |
    /// | `uav.altitude` | see below |
    /// | `uav.sensor_range` | 0 m (the UAV never senses pop-up threats) |
    /// | `threat.strength`, `popup.strength` | 1 |
    /// | `popup.time` | absent: detected by a UAV's `sensor_range` |
    /// | `threat`, `popup` | no threats, no pop-ups |
    ///
    /// Within a given `weights`, `planner` or `simulation` table each key may be omitted separately.
    ///
    /// # Altitudes
    ///
    /// Altitudes must be pairwise distinct. When no UAV gives one, UAV `i` gets
    /// [`ALTITUDE_BASE`] + [`ALTITUDE_STEP`] × `i` and
    /// [`Scenario::altitudes_assigned`] is set. When only some UAVs give one, the file is refused
    /// (naming the first UAV without one): mixing given and invented altitudes would silently decide
    /// the vertical separation for the user.
    ///
    /// # Headings
    ///
    /// `heading` is in radians, `heading_deg` in degrees. Both are reduced into (−π, π] radians
    /// here, and the reduced value is the one stored, used and echoed: degrees exactly at any
    /// finite magnitude, radians (to about one ulp) up to `|heading|` ≤ [`MAX_HEADING_RAD`] and
    /// refused beyond. [`Scenario`] stores and serialises radians under `heading`, so `plan.json`'s `scenario` section
    /// loads back with [`load_str`]`(.., Format::Json)` to an equal scenario (with
    /// `altitudes_assigned = false`, since the altitudes are then given).
    ///
    /// # Refusals
    ///
    /// Non-finite numbers (TOML can write `nan` and `inf`); speed, turn radius,
    /// `sample_dt` or `time_limit` ≤ 0; negative weights, `safe_distance`, `no_fly_radius`,
    /// `sensor_range`, strengths or pop-up times; `hits_required` < 1; empty or duplicate UAV ids,
    /// empty or duplicate target ids; a UAV, target, threat or pop-up outside the closed region;
    /// a region with `max` ≤ `min` in x or y; no UAV or no target; equal altitudes; both
    /// headings given; `|heading|` > [`MAX_HEADING_RAD`]; a point that is not `[x, y]`; a
    /// coordinate (region or position) that is neither 0 nor of magnitude in
    /// [[`MIN_COORDINATE`], [`MAX_COORDINATE`]] m; a target id equal to a UAV id (one namespace);
    /// any unknown key. Zero, one, coincident or collinear threats are valid.
    ///
    /// # Notes
    ///
    /// `simulation.dt` is accepted and ignored (the simulation is exact between events);
    /// [`Scenario::notes`] then carries [`DT_IGNORED_NOTE`] for the caller to show.
    ///
    /// # Example
    ///
    /// ```
    /// use uavcoop::scenario::{Format, load_str};
    /// let text = "[[uav]]\nid = \"U1\"\nposition = [0.0, 0.0]\nspeed = -3\nmin_turn_radius = 100.0\n\
    ///             [[target]]\nid = \"TA1\"\nposition = [10.0, 0.0]\n";
    /// let err = load_str(text, Format::Toml).unwrap_err();
    /// assert_eq!(err.field.as_deref(), Some("uav[0].speed"));
    /// assert_eq!(err.to_string(), "line 4: uav[0].speed = -3: must be > 0 (m/s)");
    /// ```
    pub fn validate(raw: RawScenario) -> Result<Scenario, ScenarioError> {
        validate(&raw).map_err(Invalid::into_error)
    }
}

fn validate(raw: &RawScenario) -> Result<Scenario, Invalid> {
    let name = raw.name.clone().unwrap_or_else(|| DEFAULT_NAME.to_owned());

    let origin = geo::origin(raw.origin.as_ref())?;
    let proj = origin.map(Projection::new);
    let proj = proj.as_ref();
    let geo_region = match &raw.region {
        Some(r) => geo::region(r, proj)?,
        None => None,
    };
    let region = match (&raw.region, geo_region) {
        (_, Some(r)) => r,
        (None, None) => DEFAULT_REGION,
        (Some(r), None) => {
            let t = Loc::top("region");
            let min = r.min.ok_or_else(|| missing(t.at("min"), "give `min = [x, y]` (m)"))?;
            let max = r.max.ok_or_else(|| missing(t.at("max"), "give `max = [x, y]` (m)"))?;
            let min = finite_vec(t.at("min"), min)?;
            let max = finite_vec(t.at("max"), max)?;
            if !(max.x > min.x && max.y > min.y) {
                return Err(bad(
                    t.at("max"),
                    fmt_vec(max),
                    &format!("must exceed region.min = {} in both x and y (m)", fmt_vec(min)),
                ));
            }
            Region { min, max }
        }
    };
    geo::check_region_range(&region, proj, geo_region.is_some())?;

    let mut weights = Weights::default();
    if let Some(w) = &raw.weights {
        let t = Loc::top("weights");
        if let Some(a) = w.alpha {
            weights.alpha = non_negative(t.at("alpha"), a, "dimensionless")?;
        }
        if let Some(b) = w.beta {
            weights.beta = non_negative(t.at("beta"), b, "dimensionless")?;
        }
    }

    let mut planner = PlannerParams::default();
    if let Some(pl) = &raw.planner {
        let t = Loc::top("planner");
        if let Some(d) = pl.safe_distance {
            planner.safe_distance = non_negative(t.at("safe_distance"), d, "m")?;
        }
        if let Some(r) = pl.no_fly_radius {
            planner.no_fly_radius = non_negative(t.at("no_fly_radius"), r, "m; 0 = off")?;
        }
        if let Some(f) = pl.force_over {
            planner.force_over = f;
        }
        if let Some(m) = pl.trajectory {
            planner.trajectory = m;
        }
    }

    let mut simulation = SimParams::default();
    if let Some(s) = &raw.simulation {
        let t = Loc::top("simulation");
        if let Some(dt) = s.sample_dt {
            simulation.sample_dt = positive(t.at("sample_dt"), dt, "s")?;
        }
        if let Some(x) = s.time_limit {
            simulation.time_limit = positive(t.at("time_limit"), x, "s")?;
        }
        if let Some(r) = s.reassign {
            simulation.reassign = r;
        }
        if let Some(h) = s.hits_required {
            simulation.hits_required = match u32::try_from(h) {
                Ok(h) if h >= 1 => h,
                _ => return Err(bad(t.at("hits_required"), h, "must be an integer >= 1")),
            };
        }
    }

    let attrition = match &raw.attrition {
        None => None,
        Some(a) => {
            let t = Loc::top("attrition");
            let kappa = a.kappa.ok_or_else(|| missing(t.at("kappa"), "give `kappa` (hazard per unit of exposure, >= 0)"))?;
            let kappa = non_negative(t.at("kappa"), kappa, "m^4 per strength-second of exposure")?;
            let p_kill = match a.p_kill {
                Some(p) => {
                    let p = finite(t.at("p_kill"), p, "probability")?;
                    if !(0.0..=1.0).contains(&p) {
                        return Err(bad(t.at("p_kill"), Num(p), "must be a probability in [0, 1]"));
                    }
                    p
                }
                None => 1.0,
            };
            let seed = match a.seed {
                Some(x) => u64::try_from(x).map_err(|_| bad(t.at("seed"), x, "must be an integer >= 0"))?,
                None => 0,
            };
            Some(Attrition { kappa, p_kill, seed })
        }
    };

    if raw.uav.is_empty() {
        return Err(missing(Loc::top("uav"), "give at least one [[uav]]"));
    }
    if raw.target.is_empty() {
        return Err(missing(Loc::top("target"), "give at least one [[target]]"));
    }

    let mut seen = HashMap::with_capacity(raw.uav.len());
    let mut uavs = Vec::with_capacity(raw.uav.len());
    for (i, u) in raw.uav.iter().enumerate() {
        let item = Loc::item("uav", i);
        let id = id(item, u.id.as_ref(), &mut seen)?;
        let position = position(item, geo::located(item, u.position, u.lat_lon, proj)?, &region)?;
        let heading = match (u.heading, u.heading_deg) {
            (Some(_), Some(d)) => {
                return Err(bad(
                    item.at("heading_deg"),
                    Num(d),
                    "give either `heading` (rad) or `heading_deg`, not both",
                ));
            }
            (Some(h), None) => {
                let h = finite(item.at("heading"), h, "rad")?;
                angle::reduce_rad(h).ok_or_else(|| {
                    let why = format!(
                        "|heading| must be <= {} rad; give it reduced, or as heading_deg (reduced exactly at any size)",
                        Num(MAX_HEADING_RAD)
                    );
                    bad(item.at("heading"), Num(h), &why)
                })?
            }
            (None, Some(d)) => {
                let d = finite(item.at("heading_deg"), d, "degrees")?;
                angle::reduce_deg(d).ok_or_else(|| bad(item.at("heading_deg"), Num(d), "must be a finite number (degrees)"))?
            }
            (None, None) => 0.0,
        };
        let speed = u.speed.ok_or_else(|| missing(item.at("speed"), "give `speed` (m/s, > 0)"))?;
        let speed = positive(item.at("speed"), speed, "m/s")?;
        let r = u
            .min_turn_radius
            .ok_or_else(|| missing(item.at("min_turn_radius"), "give `min_turn_radius` (m, > 0)"))?;
        let min_turn_radius = positive(item.at("min_turn_radius"), r, "m")?;
        let altitude = match u.altitude {
            Some(h) => finite(item.at("altitude"), h, "m")?,
            None => f64::NAN, // filled below
        };
        let sensor_range = match u.sensor_range {
            Some(s) => non_negative(item.at("sensor_range"), s, "m; 0 = no sensing")?,
            None => 0.0,
        };
        uavs.push(Uav { id, position, heading, speed, min_turn_radius, altitude, sensor_range });
    }

    let given = raw.uav.iter().filter(|u| u.altitude.is_some()).count();
    let altitudes_assigned = given == 0;
    if altitudes_assigned {
        for (i, u) in uavs.iter_mut().enumerate() {
            u.altitude = ALTITUDE_BASE + ALTITUDE_STEP * i as f64;
        }
    } else if given < uavs.len() {
        let i = raw.uav.iter().position(|u| u.altitude.is_none()).unwrap_or(0);
        return Err(missing(
            Loc::item("uav", i).at("altitude"),
            "give an altitude (m) to every UAV or to none (then distinct ones are assigned)",
        ));
    } else {
        // Pairwise distinct: sort indices by altitude, compare neighbours (O(n log n)).
        let mut order: Vec<usize> = (0..uavs.len()).collect();
        order.sort_by(|&a, &b| uavs[a].altitude.total_cmp(&uavs[b].altitude).then(a.cmp(&b)));
        for w in order.windows(2) {
            let (a, b) = (w[0].min(w[1]), w[0].max(w[1]));
            if uavs[a].altitude == uavs[b].altitude {
                return Err(bad(
                    Loc::item("uav", b).at("altitude"),
                    Num(uavs[b].altitude),
                    &format!("same as uav[{a}].altitude; altitudes must be pairwise distinct (m)"),
                ));
            }
        }
    }

    let uav_ids = seen;
    let mut seen = HashMap::with_capacity(raw.target.len());
    let mut targets = Vec::with_capacity(raw.target.len());
    for (j, t) in raw.target.iter().enumerate() {
        let item = Loc::item("target", j);
        let id = id(item, t.id.as_ref(), &mut seen)?;
        if let Some(&i) = uav_ids.get(id.as_str()) {
            let why = format!("same id as uav[{i}]; UAVs and targets share one namespace of ids (events name either)");
            return Err(bad(item.at("id"), format!("{id:?}"), &why));
        }
        let position = position(item, geo::located(item, t.position, t.lat_lon, proj)?, &region)?;
        targets.push(Target { id, position });
    }

    let strength = |item: Loc, s: Option<f64>| match s {
        Some(s) => non_negative(item.at("strength"), s, "dimensionless"),
        None => Ok(1.0),
    };

    let mut threats = Vec::with_capacity(raw.threat.len());
    for (k, t) in raw.threat.iter().enumerate() {
        let item = Loc::item("threat", k);
        let position = position(item, geo::located(item, t.position, t.lat_lon, proj)?, &region)?;
        threats.push(Threat { position, strength: strength(item, t.strength)? });
    }

    let mut popups = Vec::with_capacity(raw.popup.len());
    for (k, t) in raw.popup.iter().enumerate() {
        let item = Loc::item("popup", k);
        let position = position(item, geo::located(item, t.position, t.lat_lon, proj)?, &region)?;
        let strength = strength(item, t.strength)?;
        let time = match t.time {
            Some(x) => Some(non_negative(item.at("time"), x, "s")?),
            None => None,
        };
        popups.push(Popup { position, strength, time });
    }

    let mut notes = Vec::new();
    if raw.simulation.as_ref().is_some_and(|s| s.dt.is_some()) {
        notes.push(DT_IGNORED_NOTE.to_owned());
    }

    Ok(Scenario { name, origin, region, weights, planner, simulation, attrition, uavs, targets, threats, popups, altitudes_assigned, notes })
}

/// Parse and validate a scenario from text.
pub fn load_str(text: &str, format: Format) -> Result<Scenario, ScenarioError> {
    match format {
        Format::Toml => load_toml(text),
        Format::Json => load_json(text),
    }
}

fn load_toml(text: &str) -> Result<Scenario, ScenarioError> {
    // The span-preserving tree is rebuilt only on a refusal: keeping it alongside the
    // deserialiser would cost a copy of the whole document on every successful load.
    let spans = || toml::de::DeTable::parse(text).ok();
    let parsed = if text.len() >= pieces::MIN_BYTES { pieces::parse(text, rayon::current_num_threads()) } else { None };
    let raw = match parsed {
        Some(raw) => raw,
        None => parse_toml(text, &spans)?,
    };
    validate(&raw).map_err(|inv| {
        let line = spans().map_or(1, |doc| line_of_offset(text, offset_of(&doc, &inv.path)));
        ScenarioError { line: Some(line), ..inv.into_error() }
    })
}

/// The whole text parsed as one document; a refusal names the line (and the field when known).
fn parse_toml<'a>(text: &'a str, spans: &dyn Fn() -> Option<toml::Spanned<toml::de::DeTable<'a>>>) -> Result<RawScenario, ScenarioError> {
    let de = toml::de::Deserializer::parse(text).map_err(|e| {
        let line = e.span().map(|s| line_of_offset(text, s.start));
        let message = format!("{}{}", e.message(), array_table_hint(text));
        ScenarioError { field: None, line, column: None, message, file: None }
    })?;
    RawScenario::deserialize(de).map_err(|e| {
        let offset = e.span().map(|s| s.start);
        let field = match (offset, spans()) {
            (Some(o), Some(doc)) => path_at(&doc, o).map(|p| p.to_string()),
            _ => None,
        };
        let message = match &field {
            Some(f) => format!("{f}: {}{}", e.message(), array_table_hint(text)),
            None => format!("{}{}", e.message(), array_table_hint(text)),
        };
        let line = Some(offset.map_or(1, |o| line_of_offset(text, o)));
        ScenarioError { field, line, column: None, message, file: None }
    })
}

/// The arrays of tables of a scenario: one `[[name]]` header per entry.
const ARRAY_TABLES: [&str; 4] = ["uav", "target", "threat", "popup"];

/// A hint for the common slip of `[uav]` for `[[uav]]` (TOML reports it as a duplicate key or
/// an invalid type): names the first such header, or is empty.
fn array_table_hint(text: &str) -> String {
    for (n, line) in text.lines().enumerate() {
        let head = line.split('#').next().unwrap_or("").trim();
        let Some(name) = head.strip_prefix('[').and_then(|h| h.strip_suffix(']')) else { continue };
        let name = name.trim();
        if !name.starts_with('[') && ARRAY_TABLES.contains(&name) {
            return format!(
                " (hint: line {} opens `[{name}]`; each entry is its own `[[{name}]]` table, with double brackets)",
                n + 1
            );
        }
    }
    String::new()
}

/// 1-based line and byte column of `offset` in `text`.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let end = offset.min(text.len());
    let line_start = text.as_bytes()[..end].iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    (line_of_offset(text, end), end - line_start + 1)
}

fn load_json(text: &str) -> Result<Scenario, ScenarioError> {
    let mut de = serde_json::Deserializer::from_str(text);
    let raw: RawScenario = serde_path_to_error::deserialize(&mut de)
        .map_err(|e| json_error(e.path().to_string(), e.inner()))?;
    de.end().map_err(|e| json_error(".".to_owned(), &e))?;
    validate(&raw).map_err(|inv| {
        let (line, column) = line_column(text, json_span::offset_of(text, &inv.path));
        ScenarioError { line: Some(line), column: Some(column), ..inv.into_error() }
    })
}

/// A serde_json error with the field path where it happened (`.` is the document itself).
fn json_error(path: String, e: &serde_json::Error) -> ScenarioError {
    let field = (path != ".").then_some(path);
    let inner = json_message(e);
    let message = match &field {
        Some(f) => format!("{f}: {inner}"),
        None => inner,
    };
    let known = e.line() > 0;
    ScenarioError {
        field,
        line: known.then_some(e.line()),
        column: known.then_some(e.column()),
        message,
        file: None,
    }
}

/// serde_json's message without its trailing " at line L column C" (line and column are fields).
fn json_message(e: &serde_json::Error) -> String {
    let s = e.to_string();
    match s.rfind(" at line ") {
        Some(i) if e.line() > 0 => s[..i].to_owned(),
        _ => s,
    }
}

/// Read, parse and validate a scenario file (format from the extension: `.json` is JSON, else
/// TOML). Errors carry the path.
pub fn load_file(path: &Path) -> Result<Scenario, ScenarioError> {
    let with_file = |mut e: ScenarioError| {
        e.file = Some(path.to_owned());
        e
    };
    let bytes = std::fs::read(path).map_err(|e| {
        with_file(ScenarioError { field: None, line: None, column: None, message: format!("cannot read: {e}"), file: None })
    })?;
    let text = std::str::from_utf8(&bytes).map_err(|e| {
        let at = e.valid_up_to();
        with_file(ScenarioError {
            field: None,
            line: Some(1 + bytes[..at].iter().filter(|&&b| b == b'\n').count()),
            column: None,
            message: format!("not valid UTF-8 (byte {at})"),
            file: None,
        })
    })?;
    load_str(text, Format::from_path(path)).map_err(with_file)
}
