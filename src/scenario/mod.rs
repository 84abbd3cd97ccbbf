//! The validated scenario (SPEC §1, FORMATS.md "Scenario").
//!
//! A raw file (TOML or JSON) becomes a [`Scenario`] through one validation step ([`Scenario::validate`]).
//! Past it, every number is finite, ids are distinct, speeds and turn radii are positive, weights
//! and distances are non-negative, and every UAV, target and threat lies inside the region.
//!
//! [`Scenario`] serialises with the scenario file's own keys (`uav`, `target`, `threat`,
//! `popup`), defaults filled and headings in radians: that is the `scenario` section of
//! `plan.json` and `sim.json`.

mod echo;
mod load;

pub use crate::geo::Origin;
pub use load::{
    DEFAULT_NAME, DEFAULT_REGION, DT_IGNORED_NOTE, Format, MAX_COORDINATE, MAX_HEADING_RAD, MIN_COORDINATE, RawOrigin, RawPopup, RawPlanner, RawRegion, RawAttrition, RawScenario, RawSimulation,
    RawTarget, RawThreat, RawUav, RawWeights, ScenarioError, Short, load_file, load_str,
};

use crate::geom::Vec2;
use serde::{Deserialize, Serialize};

/// The paper's mission (SPEC §8) as a scenario file: the default input of every command.
pub const PAPER_TOML: &str = include_str!("../../scenarios/paper.toml");

/// The paper's mission (SPEC §8), validated.
pub fn paper() -> Scenario {
    load_str(PAPER_TOML, Format::Toml).expect("the built-in paper scenario is valid")
}

/// A mission scenario, validated. Build one with [`load_str`] / [`load_file`] (or
/// [`Scenario::validate`] from a [`RawScenario`]).
///
/// Positions are local metres; with an [`origin`](Self::origin), x is east and y north of it
/// (SPEC §1) and the serialised scenario gives every position also as `lat_lon` (see `echo`).
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// Free-form name.
    pub name: String,
    /// The geographic frame, when the file gave `[origin]`: local (0, 0) there, UAV altitudes
    /// above its `alt`.
    pub origin: Option<Origin>,
    /// The rectangular region of operation.
    pub region: Region,
    /// Gains of Eq. 2 and Eq. 3.
    pub weights: Weights,
    /// Planner parameters (SPEC §3, §4).
    pub planner: PlannerParams,
    /// Simulation parameters (SPEC §6).
    pub simulation: SimParams,
    /// The attrition model (`[attrition]`): UAV losses and strike failures; `None` when the file
    /// has no such table (no losses, every strike destroys).
    pub attrition: Option<Attrition>,
    /// The UAVs, in scenario order.
    pub uavs: Vec<Uav>,
    /// The targets, in scenario order.
    pub targets: Vec<Target>,
    /// Threats known at t = 0, in scenario order.
    pub threats: Vec<Threat>,
    /// Pop-up threats, unknown at t = 0, in scenario order.
    pub popups: Vec<Popup>,
    /// True when the file gave no altitudes and distinct ones were assigned
    /// ([`ALTITUDE_BASE`] + [`ALTITUDE_STEP`] × index). Not part of the file format: outputs
    /// report it in their own `notes`.
    pub altitudes_assigned: bool,
    /// Remarks on the input that did not refuse it (e.g. [`DT_IGNORED_NOTE`]), for the caller to
    /// show once. Not part of the file format (not echoed in the outputs).
    pub notes: Vec<String>,
}

/// Base altitude (m) given to the first UAV when a scenario gives no altitudes.
pub const ALTITUDE_BASE: f64 = 1000.0;
/// Altitude separation (m) between consecutive UAVs when a scenario gives no altitudes.
pub const ALTITUDE_STEP: f64 = 100.0;

/// An axis-aligned rectangle, `min` < `max` componentwise (m).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Region {
    /// South-west corner (m).
    pub min: Vec2,
    /// North-east corner (m).
    pub max: Vec2,
}

impl Region {
    /// The four corners, counter-clockwise from `min`: `min`, `(max.x, min.y)`, `max`, `(min.x, max.y)`.
    pub fn corners(&self) -> [Vec2; 4] {
        [
            self.min,
            Vec2::new(self.max.x, self.min.y),
            self.max,
            Vec2::new(self.min.x, self.max.y),
        ]
    }

    /// Whether `p` lies in the closed rectangle.
    pub fn contains(&self, p: Vec2) -> bool {
        p.x >= self.min.x && p.x <= self.max.x && p.y >= self.min.y && p.y <= self.max.y
    }

    /// Width and height (m).
    pub fn size(&self) -> Vec2 {
        self.max - self.min
    }
}

/// The gains `alpha` (risk) and `beta` (fuel) of Eq. 2 and Eq. 3; both ≥ 0.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Weights {
    /// Weight of the threat cost.
    pub alpha: f64,
    /// Weight of the length cost.
    pub beta: f64,
}

impl Default for Weights {
    fn default() -> Self {
        Weights { alpha: 0.5, beta: 0.5 }
    }
}

/// Planner parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlannerParams {
    /// Minimum distance (m) of an eligible midpoint from its edge's threat endpoints (SPEC §3).
    pub safe_distance: f64,
    /// A triangle whose centroid is more exposed than a point at this distance (m) from one unit
    /// threat is no-fly (SPEC §3); 0 disables no-fly triangles.
    pub no_fly_radius: f64,
    /// Which targets the force term of Eq. 3 sums over (SPEC §4).
    pub force_over: ForceOver,
    /// How trajectories pass the portals of a path (SPEC §5).
    pub trajectory: TrajectoryMode,
}

impl Default for PlannerParams {
    fn default() -> Self {
        PlannerParams {
            safe_distance: 0.0,
            no_fly_radius: 0.0,
            force_over: ForceOver::Assigned,
            trajectory: TrajectoryMode::Corridor,
        }
    }
}

/// The two readings of the force term of Eq. 3 (SPEC §4).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ForceOver {
    /// Sum `g(m(j))` over targets with at least one UAV (the default).
    #[default]
    Assigned,
    /// Sum over all targets, `g(0)` for an unassigned one.
    All,
}

/// The two trajectory modes of SPEC §5.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TrajectoryMode {
    /// SPEC §5.1 (the default): through each portal's window at a point and heading the planner
    /// chooses, as short as it can, inside the region and out of no-fly triangles.
    #[default]
    Corridor,
    /// SPEC §5.2: the paper's literal construction, crossing every edge midpoint orthogonally
    /// (Eqs. 6–9 with the Dubins fallback), loops included.
    Paper,
}

impl TrajectoryMode {
    /// The name used in scenario files and outputs.
    pub fn as_str(self) -> &'static str {
        match self {
            TrajectoryMode::Corridor => "corridor",
            TrajectoryMode::Paper => "paper",
        }
    }
}

/// What UAVs do after a target is destroyed (SPEC §6).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Reassign {
    /// Reassign every flying UAV among the remaining targets (the default).
    #[default]
    All,
    /// Keep the old targets.
    None,
}

/// Simulation parameters (SPEC §6). The file's `simulation.dt` is accepted and ignored (the
/// simulation is exact between events), so it is not kept here (see [`DT_IGNORED_NOTE`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimParams {
    /// Step of the recorded tracks (s), > 0.
    pub sample_dt: f64,
    /// The mission ends at this time (s), > 0.
    pub time_limit: f64,
    /// Reassignment policy after a target is destroyed.
    pub reassign: Reassign,
    /// Strikes needed to destroy a target, ≥ 1.
    pub hits_required: u32,
}

impl Default for SimParams {
    fn default() -> Self {
        SimParams { sample_dt: 1.0, time_limit: 3600.0, reassign: Reassign::All, hits_required: 1 }
    }
}

/// The attrition model of a scenario's `[attrition]` table (issue 12).
///
/// A UAV is lost when its exposure `∫ J dt` (strength · s / m⁴) reaches `E / kappa`, with
/// `E ~ Exp(1)` drawn per UAV and run: a hazard rate `kappa · J`, so a flight of exposure `X`
/// survives with probability `exp(−kappa · X)`. A strike destroys its target with probability
/// `p_kill`; a target needs `simulation.hits_required` successful strikes. The draws come from
/// `seed` (see `sim::attrition`).
///
/// # Calibration
///
/// A straight pass at speed `V` (m/s) at closest distance `d` (m) from one threat of strength `s`
/// collects, over the whole line, `X = π s / (2 V d³)` (from `∫ dx / (x² + d²)² = π / (2 d³)`).
/// For `s = 1`, `d = 500 m` and the paper mission's `V = 30 m/s`: `X = 4.19e-10`, so
/// `kappa = −ln(P) / X`: a survival probability `P = 0.9` of that pass is `kappa = 2.5e8`,
/// `P = 0.5` is `kappa = 1.65e9` ([`Attrition::kappa_for_survival`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Attrition {
    /// Hazard per unit of exposure (m⁴ / (strength · s)), ≥ 0; 0 = no losses.
    pub kappa: f64,
    /// Probability that one strike destroys (counts as a hit on) its target, in [0, 1]; default 1.
    pub p_kill: f64,
    /// Seed of the draws (the runs of `uavcoop batch` derive their own).
    pub seed: u64,
}

impl Attrition {
    /// Exposure (strength · s / m⁴) of a whole straight pass at closest distance `d` (m) from a
    /// threat of strength `s`, at speed `v` (m/s): `π s / (2 v d³)`.
    pub fn straight_pass_exposure(s: f64, d: f64, v: f64) -> f64 {
        std::f64::consts::PI * s / (2.0 * v * d.powi(3))
    }

    /// The `kappa` under which that pass is survived with probability `survival` (in (0, 1]).
    pub fn kappa_for_survival(survival: f64, s: f64, d: f64, v: f64) -> f64 {
        -survival.ln() / Self::straight_pass_exposure(s, d, v)
    }
}

/// A UAV.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Uav {
    /// Unique id (among UAVs).
    pub id: String,
    /// Initial position (m), inside the region.
    pub position: Vec2,
    /// Initial heading (rad), in (−π, π] (reduced at validation).
    pub heading: f64,
    /// Constant speed `V` (m/s), > 0.
    pub speed: f64,
    /// Minimum turn radius `r_min` (m), > 0.
    pub min_turn_radius: f64,
    /// Constant flight altitude (m); pairwise distinct.
    pub altitude: f64,
    /// Pop-up threats within this distance (m) are detected; 0 = no sensing.
    pub sensor_range: f64,
}

/// A target.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Target {
    /// Unique id (among targets).
    pub id: String,
    /// Position (m), inside the region.
    pub position: Vec2,
}

/// A known threat (a radar site).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Threat {
    /// Position (m), inside the region.
    pub position: Vec2,
    /// Strength `s` of Eq. 1 (default 1), ≥ 0.
    pub strength: f64,
}

/// A pop-up threat: unknown until detected (SPEC §6).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Popup {
    /// Position (m), inside the region.
    pub position: Vec2,
    /// Strength (default 1), ≥ 0.
    pub strength: f64,
    /// Detection time (s); `None`: detected when a UAV comes within its `sensor_range`.
    pub time: Option<f64>,
}

impl Popup {
    /// The threat this pop-up becomes once detected.
    pub fn threat(&self) -> Threat {
        Threat { position: self.position, strength: self.strength }
    }
}
