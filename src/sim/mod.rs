//! The mission simulation (paper II and VI, SPEC §6): plan at t = 0, fly, detect pop-up threats,
//! replan, strike, reassign, until the mission ends.
//!
//! # Method: exact event times, no time stepping
//!
//! Between events every flying UAV follows a fixed line/arc trajectory at its constant speed `V`,
//! so its pose at time `t` is evaluated exactly by arc length, `pose_at(V (t − t_route))`, never
//! integrated. The next event is the earliest of
//! - **arrival** of a flying UAV at its target: `t_route + length / V`;
//! - a **timed pop-up** becoming known at its `time` (at the current time if that is past);
//! - a **sensor detection** of an untimed pop-up: the first instant a flying UAV's distance to it
//!   equals its `sensor_range`, solved in closed form on each piece ([`crossing`]), once per
//!   flight for the pop-ups near it and kept sorted (`sensing`), so an event costs about the
//!   number of flying UAVs, not of pop-ups;
//! - the **time limit**.
//!
//! The simulation jumps to that instant: flown length grows by `V Δt` and exposure by the
//! adaptive quadrature of `J` along the stretch flown ([`exposure`]), with the threats known
//! during that stretch. `simulation.dt` is therefore not used for stepping (events are exact);
//! tracks are sampled every `sample_dt` and at every event time.
//!
//! # Order of simultaneous events (deterministic)
//!
//! Events whose computed times are exactly equal are processed together, in this order:
//! 1. arrivals, by UAV index: a `strike` each, a `target_destroyed` right after the strike that
//!    brings the target to `hits_required` (then, with `reassign = "none"`, a `hold` for each
//!    flying UAV of that target);
//! 2. pop-up detections, by pop-up index (`by` = the lowest-index UAV crossing at that time; for
//!    a timed pop-up, none): each is inserted into the triangulation and the field;
//! 3. if every target is destroyed, the mission ends; otherwise one decision for all flying UAVs:
//!    a `reassign` if a target was destroyed and `reassign = "all"`, else a `replan` if a threat
//!    was detected.
//!
//! # Decisions
//!
//! - `replan` (after a detection): every flying UAV, from its current pose to its current target
//!   ([`Targeting::Keep`]), over the graph of the new threat set, the current UAV positions and
//!   the alive targets. By default through the incremental [`live::LiveGraph`] (same routes as
//!   [`Planner::decide`], see its docs); [`SimOptions::incremental`] = false uses `decide`.
//! - `reassign` (after a destruction, `reassign = "all"`): [`Planner::decide`] with
//!   [`Targeting::Assign`] among the alive targets, from the current poses.
//! - A UAV left without a route (pose outside the region, or no path) keeps its current
//!   trajectory and target.
//!
//! # Choices SPEC §6 leaves open
//!
//! - With `reassign = "none"`, a UAV whose target is destroyed by others **holds**: it leaves the
//!   mission at that instant (a `hold` event; its track and exposure end there). Loitering
//!   indefinitely or flying home would need a destination the planner does not have.
//! - A UAV that reaches a target already destroyed (possible only when it had no route at the
//!   reassignment) still strikes and is expended; the strike has `"effective": false`.
//! - A UAV with no route at t = 0 never takes off (`idle`): it neither senses nor counts as
//!   flying; its track is its start pose.
//! - Only flying UAVs sense. A pop-up already within range at a decision instant is detected at
//!   that instant.
//! - The mission ends with status `completed` (every target destroyed), `no_uav_flying`, or
//!   `time_limit`.
//!
//! # Attrition (`[attrition]`, [`attrition`])
//!
//! With an `[attrition]` table a UAV is **lost** at the exact instant its exposure reaches its
//! drawn budget (a `loss` event with its position; it stops flying), and a strike **hits** with
//! probability `p_kill` (the `strike` event then carries `hit`; a miss expends the UAV and leaves
//! the target as it was). With `reassign = "all"`, a loss or a missed strike is followed at the
//! same instant by a reassignment of every UAV still flying, as a destruction is. A loss found
//! before the next other event is processed alone (a loss exactly at another event's time is
//! processed at the next step, at the same instant). Without the table nothing of this exists
//! and the outputs are those of a run without attrition, byte for byte.
//!
//! # Assignment policy
//!
//! [`SimOptions::policy`] chooses how every assignment of the run (t = 0 and each reassignment)
//! is made: Eq. 3 (the default) or one of the baselines of [`crate::assignment::Policy`].

pub mod attrition;
pub mod bench;
pub mod crossing;
pub mod exposure;
pub mod live;
pub mod resume;
mod sensing;

use crate::assignment::{Policy, Solver};
use crate::decide::{Agent, DecideError, MissionPlan, PlanOptions, Route, Targeting, plan_mission_by};
use crate::geom::Pose;
use crate::plan::Planner;
use crate::scenario::{Reassign, Scenario, Threat};
use crate::trajectory::{Piece, Trajectory};
use crate::triangulation::TriangulationError;
use crossing::SensorCrossing;
use rayon::prelude::*;
use std::time::Instant;

/// Default of [`SimOptions::max_samples`]: ten million track samples (about 320 MB held, about
/// 1.5 GB of `sim.json` and `tracks.csv` together).
pub const DEFAULT_MAX_SAMPLES: u64 = 10_000_000;

/// Default of [`SimOptions::max_record_threats`]: five million threats listed in decision
/// records (about 120 MB held, about 630 MB of `sim.json` at 126 bytes per listed threat).
pub const DEFAULT_MAX_RECORD_THREATS: u64 = 5_000_000;

/// Options of a simulation run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimOptions {
    /// Assignment solver at t = 0 and at reassignments.
    pub solver: Solver,
    /// Replan after pop-ups with the incremental [`live::LiveGraph`] (true, the default) or with
    /// [`Planner::decide`] from the planner's state (false).
    pub incremental: bool,
    /// Most track samples (all UAVs together) a run may record: before each flight stretch the
    /// samples it adds are counted, and a run that would pass the limit stops with
    /// [`SimError::TooManySamples`], having held at most this many.
    pub max_samples: u64,
    /// Most threats the decision records may list, all decisions together (each
    /// [`DecisionRecord`] lists every threat known at its moment, as `sim.json` does, so many
    /// pop-ups detected at many instants grow this as decisions × threats): a decision that
    /// would pass it stops the run with [`SimError::TooManyRecordThreats`] before it is computed.
    pub max_record_threats: u64,
    /// How every assignment of the run is made (t = 0 and each reassignment); Eq. 3 by default.
    pub policy: Policy,
    /// Record what a batch run does not read: track samples, decision records' threat lists and
    /// the routes' report figures (true, the default). False makes a run cheaper; its
    /// [`Summary`] is the same.
    pub record: bool,
}

impl Default for SimOptions {
    fn default() -> Self {
        SimOptions {
            policy: Policy::Eq3,
            record: true,
            solver: Solver::default(),
            incremental: true,
            max_samples: DEFAULT_MAX_SAMPLES,
            max_record_threats: DEFAULT_MAX_RECORD_THREATS,
        }
    }
}

/// How far a running simulation has got, for a progress display.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimProgress {
    /// Simulated time reached (s).
    pub t: f64,
    /// `simulation.time_limit` (s).
    pub time_limit: f64,
    /// Events recorded so far.
    pub events: usize,
    /// Pop-up threats detected so far, of the scenario's total.
    pub popups_known: usize,
    /// Track samples recorded so far.
    pub samples: u64,
}

/// Why a simulation could not run.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The triangulation refused a threat position.
    #[error(transparent)]
    Triangulation(#[from] TriangulationError),
    /// A decision failed.
    #[error(transparent)]
    Decide(#[from] DecideError),
    /// The tracks would pass [`SimOptions::max_samples`].
    #[error(
        "the tracks would pass {limit} samples (simulation.sample_dt = {sample_dt} s; reached by t = {t} s of \
         simulation.time_limit = {time_limit} s): raise simulation.sample_dt, lower simulation.time_limit, \
         or allow more with --max-samples"
    )]
    TooManySamples {
        /// The limit.
        limit: u64,
        /// Simulated time of the stretch that would pass it (s).
        t: f64,
        /// The scenario's `simulation.sample_dt` (s).
        sample_dt: f64,
        /// The scenario's `simulation.time_limit` (s).
        time_limit: f64,
    },
    /// The decision records would pass [`SimOptions::max_record_threats`].
    #[error(
        "the decision records would list more than {limit} threats (every replan and reassignment lists all \
         {known} threats known at t = {t} s; {decisions} decisions so far): fewer pop-ups detected at distinct \
         instants, or allow more with --max-record-threats"
    )]
    TooManyRecordThreats {
        /// The limit.
        limit: u64,
        /// Simulated time of the decision that would pass it (s).
        t: f64,
        /// Threats known then.
        known: usize,
        /// Decisions recorded before it.
        decisions: usize,
    },
}

/// A UAV's state as recorded in a decision event.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AgentState {
    /// Index in `scenario.uavs`.
    pub uav: usize,
    /// Pose at the decision (m, rad).
    pub pose: Pose,
    /// Target before the decision (index in `scenario.targets`).
    pub target: usize,
}

/// The state of one decision and its outcome: enough to recompute it from scratch.
#[derive(Clone, Debug)]
pub struct DecisionRecord {
    /// Every threat known at that moment (scenario threats, then detected pop-ups in order).
    pub threats: Vec<Threat>,
    /// Alive targets (scenario indices).
    pub targets: Vec<usize>,
    /// The agents (flying UAVs) with their poses and previous targets.
    pub uavs: Vec<AgentState>,
    /// The routes produced (empty when [`SimOptions::record`] is off: they became the flights).
    pub routes: Vec<Route>,
    /// Agents left without a route: they keep their trajectory while their target is alive, and
    /// loiter once it is destroyed (SPEC §6).
    pub unrouted: Vec<usize>,
    /// Wall time from the event to the new trajectories (s): the latency a vehicle waits for.
    pub compute_s: f64,
    /// Wall time of the routes' report figures computed afterwards (quality, keep-out, s).
    pub report_s: f64,
}

/// What happened.
#[derive(Clone, Debug)]
pub enum EventKind {
    /// A pop-up threat became known.
    PopupDetected {
        /// Index in `scenario.popups`.
        popup: usize,
        /// The threat.
        threat: Threat,
        /// The UAV whose sensor detected it (`None`: known by its `time`).
        by: Option<usize>,
        /// That UAV's position at detection (m).
        by_position: Option<crate::geom::Vec2>,
    },
    /// Flying UAVs replanned to their targets after a detection.
    Replan(DecisionRecord),
    /// A UAV reached its target.
    Strike {
        /// UAV index.
        uav: usize,
        /// Target index.
        target: usize,
        /// False when the target was already destroyed.
        effective: bool,
        /// With attrition: whether an effective strike hit (probability `p_kill`); `None`
        /// without an `[attrition]` table (every effective strike hits).
        hit: Option<bool>,
    },
    /// A UAV was lost: its exposure reached its drawn budget ([`attrition`]).
    Loss {
        /// UAV index.
        uav: usize,
        /// Where it was lost (m).
        position: crate::geom::Vec2,
    },
    /// A target received its `hits_required`-th strike.
    TargetDestroyed {
        /// Target index.
        target: usize,
    },
    /// Flying UAVs reassigned among the alive targets after a destruction.
    Reassign {
        /// The decision.
        record: DecisionRecord,
        /// Eq. 3 objective of the assignment.
        objective: f64,
    },
    /// A UAV left without a route after its target was destroyed starts circling at `r_min`
    /// from its pose (SPEC §6, `reassign = "all"`); every later decision tries to route it again.
    Loiter {
        /// UAV index.
        uav: usize,
        /// Its destroyed target.
        target: usize,
    },
    /// A UAV whose target was destroyed left the mission (`reassign = "none"`).
    Hold {
        /// UAV index.
        uav: usize,
        /// Its destroyed target.
        target: usize,
    },
    /// The mission ended.
    End {
        /// Status.
        status: EndStatus,
    },
}

/// One recorded event.
#[derive(Clone, Debug)]
pub struct Event {
    /// Time (s).
    pub t: f64,
    /// What happened.
    pub kind: EventKind,
}

/// How the mission ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EndStatus {
    /// Every target destroyed.
    Completed,
    /// No UAV flying any more, targets left.
    NoUavFlying,
    /// The time limit was reached.
    TimeLimit,
}

impl EndStatus {
    /// A sentence for the summary.
    pub fn reason(self) -> &'static str {
        match self {
            EndStatus::Completed => "every target destroyed",
            EndStatus::NoUavFlying => "no UAV left flying (expended, holding or without a route) while targets remain",
            EndStatus::TimeLimit => "simulation.time_limit reached",
        }
    }
}

/// What became of a UAV.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum UavFate {
    /// Still flying at the end.
    Flying,
    /// Struck a target and was expended.
    Expended,
    /// Left the mission after its target was destroyed (`reassign = "none"`).
    Holding,
    /// Circling without a route at the end (its target destroyed, no live target reachable).
    Loitering,
    /// Never had a route.
    Idle,
    /// Lost to the threats (attrition).
    Lost,
}

/// One track sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackSample {
    /// Time (s).
    pub t: f64,
    /// Pose (m, rad).
    pub pose: Pose,
}

/// The summary of a run.
#[derive(Clone, Debug)]
pub struct Summary {
    /// Per target: time of destruction (s), `None` if it survived.
    pub destroyed: Vec<Option<f64>>,
    /// Per target: strikes received.
    pub hits: Vec<u32>,
    /// Per UAV: arc length flown (m).
    pub flown: Vec<f64>,
    /// Per UAV: exposure `∫ J dt` (strength · s / m⁴).
    pub exposure: Vec<f64>,
    /// Per UAV: its fate.
    pub fate: Vec<UavFate>,
    /// How the mission ended.
    pub status: EndStatus,
    /// End time (s).
    pub end_time: f64,
}

/// A finished simulation.
#[derive(Clone, Debug)]
pub struct SimResult {
    /// The scenario.
    pub scenario: Scenario,
    /// The t = 0 plan (Fig. 10; the "initial" trajectories of Fig. 11).
    pub initial: MissionPlan,
    /// Every event, in order (the `replan` routes are Fig. 11's updated trajectories; the
    /// `popup_detected` events give the pop-up and detection positions).
    pub events: Vec<Event>,
    /// Per UAV: its track, every `sample_dt` and at every event time while it flies.
    pub tracks: Vec<Vec<TrackSample>>,
    /// Summary.
    pub summary: Summary,
    /// The planning state at the end: the triangulation and field with every detected pop-up
    /// inserted (what Fig. 11 draws).
    pub final_planner: Planner,
    /// The no-fly flags of `final_planner`'s triangles (SPEC §3).
    pub final_no_fly: Vec<bool>,
}

impl SimResult {
    /// Notes on the mission a user must know about: keep-out lengths and empty trajectories of
    /// every decision ([`crate::decide::route_notes`]), and UAVs whose exposure is infinite (a
    /// UAV that flies over a threat's position: `J = s/d⁴` is infinite there; sim.json writes it
    /// as null).
    pub fn notes(&self) -> Vec<String> {
        let s = &self.scenario;
        let mut out = crate::decide::route_notes(s, &self.initial.decision.routes, Some(0.0));
        for e in &self.events {
            if let EventKind::Replan(rec) | EventKind::Reassign { record: rec, .. } = &e.kind {
                out.extend(crate::decide::route_notes(s, &rec.routes, Some(e.t)));
            }
        }
        for (i, x) in self.summary.exposure.iter().enumerate() {
            if !x.is_finite() {
                out.push(format!(
                    "{}: exposure is infinite (its track passes through a threat's position, where J = s/d^4 is unbounded); written null",
                    s.uavs[i].id
                ));
            }
        }
        out
    }
}

/// Current flight of a UAV: its trajectory from `t0`.
#[derive(Clone, Debug)]
struct Flight {
    target: usize,
    trajectory: Trajectory,
    t0: f64,
    /// Circling without a route (SPEC §6): never arrives.
    holding: bool,
    /// Piece geometry and start arc lengths (m), cached.
    pieces: Vec<(f64, Piece)>,
}

impl Flight {
    fn new(target: usize, trajectory: Trajectory, t0: f64) -> Self {
        let mut offset = 0.0;
        let pieces = trajectory
            .pieces()
            .iter()
            .map(|p| {
                let g = *p;
                let o = offset;
                offset += p.length;
                (o, g)
            })
            .collect();
        Flight { target, trajectory, t0, pieces, holding: false }
    }

    /// Circling left at `r_min` (m) from `pose` from `t0` for `length` (m): the holding rule.
    fn hold(target: usize, pose: Pose, r_min: f64, length: f64, t0: f64) -> Self {
        let piece = Piece::new(pose, length, 1.0 / r_min, crate::trajectory::Construction::Hold);
        let mut f = Flight::new(target, Trajectory::from_pieces(pose, vec![piece]), t0);
        f.holding = true;
        f
    }
}

#[derive(Clone, Debug)]
struct UavState {
    flight: Option<Flight>,
    fate: UavFate,
    speed: f64,
    flown: f64,
    exposure: f64,
}

impl UavState {
    fn s_at(&self, t: f64) -> f64 {
        let f = self.flight.as_ref().expect("flying");
        (self.speed * (t - f.t0)).clamp(0.0, f.trajectory.length())
    }
    fn pose_at(&self, t: f64) -> Pose {
        let f = self.flight.as_ref().expect("flying");
        f.trajectory.pose_at(self.speed * (t - f.t0))
    }
    fn arrival(&self) -> f64 {
        let f = self.flight.as_ref().expect("flying");
        f.t0 + f.trajectory.length() / self.speed
    }
}

/// The earliest sensor crossing of the pop-up at `c` (within `range`) by the flight of `u` from
/// time `now`.
fn sensor_time(u: &UavState, now: f64, c: crate::geom::Vec2, range: f64) -> Option<f64> {
    let f = u.flight.as_ref()?;
    let s_now = u.s_at(now);
    for (o, g) in &f.pieces {
        if o + g.length < s_now {
            continue;
        }
        if let Some(s) = g.first_within(c, range, (s_now - o).max(0.0)) {
            return Some(now.max(f.t0 + (o + s) / u.speed));
        }
    }
    None
}

/// Run the mission of `scenario` (see the module docs).
pub fn simulate(scenario: &Scenario, opts: &SimOptions) -> Result<SimResult, SimError> {
    simulate_with_progress(scenario, opts, &mut |_| {})
}

/// [`simulate`], calling `progress` after every batch of simultaneous events.
pub fn simulate_with_progress(
    scenario: &Scenario,
    opts: &SimOptions,
    progress: &mut dyn FnMut(&SimProgress),
) -> Result<SimResult, SimError> {
    // The t = 0 plan, as `uavcoop plan` makes it (with the run's policy); the simulation's
    // planner starts from its state (a decision changes only the planner's timings).
    let initial = plan_mission_by(scenario, &PlanOptions { solver: opts.solver, ..PlanOptions::default() }, opts.policy)?;
    run_planned(scenario, initial, opts, progress)
}

/// [`simulate`] from a t = 0 plan already made: `initial` must be the t = 0 plan of this
/// scenario with `opts.solver` and `opts.policy` (as [`simulate`] makes it), or of one that
/// differs from it only in its pop-ups (the t = 0 plan does not see them), with
/// `initial.scenario` set to `scenario`. The result is the one [`simulate`] gives, without
/// planning t = 0 again.
pub fn simulate_planned(scenario: &Scenario, initial: MissionPlan, opts: &SimOptions) -> Result<SimResult, SimError> {
    run_planned(scenario, initial, opts, &mut |_| {})
}

/// [`simulate_planned`], calling `progress` after every batch of simultaneous events (as
/// [`simulate_with_progress`] does).
pub fn simulate_planned_with_progress(
    scenario: &Scenario,
    initial: MissionPlan,
    opts: &SimOptions,
    progress: &mut dyn FnMut(&SimProgress),
) -> Result<SimResult, SimError> {
    run_planned(scenario, initial, opts, progress)
}

/// The mission from its t = 0 plan, with the scenario's own attrition draws.
fn run_planned(
    scenario: &Scenario,
    initial: MissionPlan,
    opts: &SimOptions,
    progress: &mut dyn FnMut(&SimProgress),
) -> Result<SimResult, SimError> {
    let draws = scenario.attrition.map(|a| attrition::Draws::new(&a, a.seed, scenario.uavs.len()));
    Sim::from_plan(std::sync::Arc::new(scenario.clone()), opts, initial, draws).run(progress)
}

#[derive(Clone)]
struct Sim {
    /// Shared with the copies of a state.
    s: std::sync::Arc<Scenario>,
    opts: SimOptions,
    planner: Planner,
    live: Option<live::LiveGraph>,
    /// Shared, so that copies of a state (the checkpoints of [`attrition::Baseline`]) do not
    /// copy the plan.
    initial: std::sync::Arc<MissionPlan>,
    uavs: Vec<UavState>,
    hits: Vec<u32>,
    destroyed: Vec<Option<f64>>,
    popup_known: Vec<bool>,
    events: Vec<Event>,
    tracks: Vec<Vec<TrackSample>>,
    /// Total length of `tracks`.
    samples: u64,
    /// Number of `true` in `popup_known`.
    popups_known: usize,
    /// Threats listed by the decision records so far.
    record_threats: u64,
    /// Decision records so far.
    decisions: usize,
    /// Pending timed pop-ups and sensor crossings of the current flights.
    sensing: sensing::Sensing,
    t: f64,
    /// The run's attrition draws (`None`: no losses, every strike hits).
    draws: Option<attrition::Draws>,
    /// Exposure integrals the loss check already computed from the current time, for
    /// [`Sim::advance`].
    pending: Option<Pending>,
    /// When `Some`, [`Sim::advance`] leaves here per UAV the integrals of the pieces of its last
    /// stretch, for a resumed run to reuse ([`resume`]).
    flown_pieces: Option<Vec<Vec<attrition::PieceIntegral>>>,
    /// Exposure integrals computed by another run of the same mission (a batch's baseline).
    memo: Option<std::sync::Arc<attrition::PieceMemo>>,
}

/// What the loss check integrated from time `t0` (see [`Sim::first_loss`]).
#[derive(Clone, Debug)]
enum Pending {
    /// No loss before `t1`: each UAV's increment over `t0 → t1`.
    Whole { t0: f64, t1: f64, inc: Vec<f64> },
    /// Per UAV, integrals of pieces of the stretch from `t0` computed already: those the loss
    /// check passed whole before it stopped at a loss, or those a resumed state's next step
    /// integrated (taken by the loss check as well as by [`Sim::advance`]).
    Pieces { t0: f64, pieces: Vec<Vec<attrition::PieceIntegral>> },
}

#[derive(Clone, Debug)]
enum Cand {
    Arrive(usize),
    Popup { popup: usize, by: Option<usize> },
}

impl Sim {
    /// The state at t = 0 from the t = 0 plan of `s`, with the run's attrition draws.
    fn from_plan(s: std::sync::Arc<Scenario>, opts: &SimOptions, initial: MissionPlan, draws: Option<attrition::Draws>) -> Self {
        let mut planner = initial.planner.clone();
        planner.measure = opts.record;
        // Decisions follow one another: those with no threat inserted in between reuse the
        // targets' shortest-path trees.
        planner.keep_trees = true;
        let decision = &initial.decision;
        let live = opts.incremental.then(|| {
            let mut live = live::LiveGraph::from_graph(&planner.triangulation, planner.params, &decision.paths.graph);
            live.measure = opts.record;
            live.route_memos = planner.route_memos.clone();
            let goals: Vec<crate::geom::Vec2> = s.targets.iter().map(|t| t.position).collect();
            live.prepare(&planner.triangulation, &goals);
            live
        });
        let mut uavs: Vec<UavState> = s
            .uavs
            .iter()
            .map(|u| UavState { flight: None, fate: UavFate::Idle, speed: u.speed, flown: 0.0, exposure: 0.0 })
            .collect();
        for r in &decision.routes {
            uavs[r.uav].flight = Some(Flight::new(r.target, r.trajectory.clone(), 0.0));
            uavs[r.uav].fate = UavFate::Flying;
        }
        let tracks = s.uavs.iter().map(|u| vec![TrackSample { t: 0.0, pose: Pose::new(u.position, u.heading) }]).collect();
        let mut sim = Sim {
            opts: *opts,
            planner,
            live,
            initial: std::sync::Arc::new(initial),
            uavs,
            hits: vec![0; s.targets.len()],
            destroyed: vec![None; s.targets.len()],
            popup_known: vec![false; s.popups.len()],
            events: Vec::new(),
            samples: s.uavs.len() as u64,
            popups_known: 0,
            record_threats: 0,
            decisions: 0,
            sensing: sensing::Sensing::new(&s.popups, s.uavs.len()),
            tracks,
            t: 0.0,
            draws,
            pending: None,
            flown_pieces: None,
            memo: None,
            s,
        };
        let routed: Vec<usize> = sim.initial.decision.routes.iter().map(|r| r.uav).collect();
        for i in routed {
            sim.refresh_sensing(i);
        }
        sim
    }

    /// UAV `i` has a new flight: its pending sensor crossings are recomputed from now.
    fn refresh_sensing(&mut self, i: usize) {
        let range = self.s.uavs[i].sensor_range;
        let (t, popups, known) = (self.t, &self.s.popups, &self.popup_known);
        let u = &self.uavs[i];
        let Some(f) = u.flight.as_ref() else { return };
        self.sensing.set_flight(i, &f.pieces, u.s_at(t), range, known, |k| sensor_time(u, t, popups[k].position, range));
    }

    fn flying(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.uavs.len()).filter(|&i| self.uavs[i].fate == UavFate::Flying)
    }

    fn alive_targets(&self) -> Vec<usize> {
        (0..self.s.targets.len()).filter(|&j| self.destroyed[j].is_none()).collect()
    }

    fn next_events(&mut self) -> (f64, Vec<Cand>) {
        let mut best = f64::INFINITY;
        let mut cands: Vec<(f64, Cand)> = Vec::new();
        for i in self.flying() {
            if self.uavs[i].flight.as_ref().is_some_and(|f| !f.holding) {
                cands.push((self.uavs[i].arrival().max(self.t), Cand::Arrive(i)));
            }
        }
        // Timed pop-ups and sensor crossings, from the schedule kept per flight ([`sensing`]).
        let sensing: Vec<usize> = self.flying().filter(|&i| self.s.uavs[i].sensor_range > 0.0).collect();
        let (t_popup, popups) = self.sensing.next(self.t, &sensing, &self.popup_known);
        cands.extend(popups.into_iter().map(|(popup, by)| (t_popup, Cand::Popup { popup, by })));
        for (t, _) in &cands {
            best = best.min(*t);
        }
        let now: Vec<Cand> = cands.into_iter().filter(|(t, _)| *t == best).map(|(_, c)| c).collect();
        (best, now)
    }

    /// Refuse a stretch `t0 → t1` whose samples would pass the limit: at most
    /// `⌊t1/dt⌋ − ⌊t0/dt⌋` periodic samples and one at `t1` per flying UAV (counted in f64, so
    /// that no product of user numbers overflows).
    fn check_samples(&self, t0: f64, t1: f64) -> Result<(), SimError> {
        let dt = self.s.simulation.sample_dt;
        let per_uav = ((t1 / dt).floor() - (t0 / dt).floor()).max(0.0) + 1.0;
        let added = per_uav * self.flying().count() as f64;
        if self.samples as f64 + added > self.opts.max_samples as f64 {
            return Err(SimError::TooManySamples {
                limit: self.opts.max_samples,
                t: t1,
                sample_dt: dt,
                time_limit: self.s.simulation.time_limit,
            });
        }
        Ok(())
    }

    /// Fly every flying UAV from `self.t` to `t1`: flown length, exposure, track samples.
    fn advance(&mut self, t1: f64) -> Result<(), SimError> {
        let t0 = self.t;
        if self.opts.record {
            self.check_samples(t0, t1)?;
        }
        let before: usize = self.tracks.iter().map(Vec::len).sum();
        let (whole, pieces) = match self.pending.take() {
            Some(Pending::Whole { t0: a, t1: b, inc }) if a == t0 && b == t1 => (Some(inc), None),
            Some(Pending::Pieces { t0: a, pieces }) if a == t0 => (None, Some(pieces)),
            _ => (None, None),
        };
        // Per UAV: the piece integrals of this stretch, when kept for a resumed run ([`resume`]).
        let mut flown: Vec<Vec<attrition::PieceIntegral>> = vec![Vec::new(); self.uavs.len()];
        let keep_flown = self.flown_pieces.is_some();
        if t1 > t0 {
            let field = &self.planner.field;
            let memo = self.memo.as_deref().and_then(|m| m.table(field, &self.s));
            let dt = self.s.simulation.sample_dt;
            let record = self.opts.record;
            let each = self.uavs.par_iter_mut().zip(self.tracks.par_iter_mut()).zip(flown.par_iter_mut());
            each.enumerate().for_each(|(i, ((u, track), keep))| {
                if u.fate != UavFate::Flying {
                    return;
                }
                let (sa, sb) = (u.s_at(t0), u.s_at(t1));
                let f = u.flight.as_ref().expect("flying");
                let known = pieces.as_ref().map_or(&[][..], |p| p[i].as_slice());
                let keep = keep_flown.then_some(keep);
                let integral = match &whole {
                    Some(inc) => inc[i],
                    None => attrition::stretch_cached(field, memo, &f.pieces, sa, sb, f64::INFINITY, known, keep).0,
                };
                u.exposure += integral / u.speed;
                u.flown += sb - sa;
                if !record {
                    return;
                }
                let mut k = (t0 / dt).floor() as u64 + 1;
                loop {
                    let t = k as f64 * dt;
                    if t >= t1 {
                        break;
                    }
                    if t > t0 {
                        track.push(TrackSample { t, pose: u.pose_at(t) });
                    }
                    k += 1;
                }
            });
        }
        if keep_flown {
            self.flown_pieces = Some(flown);
        }
        self.t = t1;
        for i in 0..self.uavs.len() {
            if self.opts.record && self.uavs[i].fate == UavFate::Flying && self.tracks[i].last().is_none_or(|s| s.t < t1) {
                let pose = self.uavs[i].pose_at(t1);
                self.tracks[i].push(TrackSample { t: t1, pose });
            }
        }
        let after: usize = self.tracks.iter().map(Vec::len).sum();
        self.samples += (after - before) as u64;
        Ok(())
    }

    /// One step: the next batch of simultaneous events (or the next loss) is processed, or
    /// the mission ends (its status).
    fn step(&mut self) -> Result<Option<EndStatus>, SimError> {
        let limit = self.s.simulation.time_limit;
        if self.alive_targets().is_empty() {
            return Ok(Some(EndStatus::Completed));
        }
        if self.flying().next().is_none() {
            return Ok(Some(EndStatus::NoUavFlying));
        }
        let (t_next, cands) = self.next_events();
        if let Some((t_loss, i)) = self.first_loss(if t_next <= limit { t_next } else { limit }) {
            self.advance(t_loss)?;
            self.lose(i)?;
            return Ok(None);
        }
        if !(t_next <= limit) {
            self.advance(limit)?;
            return Ok(Some(EndStatus::TimeLimit));
        }
        self.advance(t_next)?;
        self.process(cands)?;
        Ok(None)
    }

    /// The earliest loss before `t1` (time, UAV; the lowest index among equal times), if the
    /// run has attrition draws. Without one, the exposure increments to `t1` are kept for
    /// [`Sim::advance`].
    fn first_loss(&mut self, t1: f64) -> Option<(f64, usize)> {
        let draws = self.draws.as_ref()?;
        let t0 = self.t;
        if !(t1 > t0) {
            return None;
        }
        // Integrals of this stretch's pieces known already (a resumed run's first stretch).
        let known = match self.pending.take() {
            Some(Pending::Pieces { t0: a, pieces }) if a == t0 && pieces.len() == self.uavs.len() => pieces,
            _ => Vec::new(),
        };
        let stretches: Vec<Option<attrition::ScanStretch<'_>>> = self
            .uavs
            .iter()
            .enumerate()
            .map(|(i, u)| {
                if u.fate != UavFate::Flying {
                    return None;
                }
                let f = u.flight.as_ref().expect("flying");
                let need = (draws.budget[i] - u.exposure) * u.speed;
                let known = known.get(i).map_or(&[][..], Vec::as_slice);
                Some(attrition::ScanStretch { pieces: &f.pieces, known, sa: u.s_at(t0), sb: u.s_at(t1), need, t0: f.t0, speed: u.speed })
            })
            .collect();
        let memo = self.memo.as_deref().and_then(|m| m.table(&self.planner.field, &self.s));
        let scanned = attrition::first_loss_scan(&self.planner.field, memo, &stretches);
        let found: Vec<(f64, Option<f64>, Vec<attrition::PieceIntegral>)> = scanned
            .into_iter()
            .zip(&self.uavs)
            .map(|((inc, at, keep), u)| {
                let t = at.map(|s| (u.flight.as_ref().expect("a loss is on a flight").t0 + s / u.speed).clamp(t0, t1));
                (inc, t, keep)
            })
            .collect();
        let first = found
            .iter()
            .enumerate()
            .filter_map(|(i, f)| f.1.map(|t| (t, i)))
            .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        self.pending = Some(match first {
            None => Pending::Whole { t0, t1, inc: found.into_iter().map(|f| f.0).collect() },
            Some(_) => Pending::Pieces { t0, pieces: found.into_iter().map(|f| f.2).collect() },
        });
        first
    }

    /// UAV `i` is lost now; with `reassign = "all"` the UAVs still flying are reassigned.
    fn lose(&mut self, i: usize) -> Result<(), SimError> {
        let t = self.t;
        let position = self.uavs[i].pose_at(t).position;
        self.uavs[i].fate = UavFate::Lost;
        self.events.push(Event { t, kind: EventKind::Loss { uav: i, position } });
        if self.s.simulation.reassign == Reassign::All && !self.alive_targets().is_empty() && self.flying().next().is_some() {
            let (record, objective) = self.decision(true)?;
            self.apply(record, objective);
        }
        Ok(())
    }

    /// The mission ends with `status`: the `end` event, loitering fates, the summary.
    fn finish(&mut self, status: EndStatus) -> Summary {
        let t = self.t;
        self.events.push(Event { t, kind: EventKind::End { status } });
        for u in &mut self.uavs {
            if u.fate == UavFate::Flying && u.flight.as_ref().is_some_and(|f| f.holding) {
                u.fate = UavFate::Loitering;
            }
        }
        Summary {
            destroyed: self.destroyed.clone(),
            hits: self.hits.clone(),
            flown: self.uavs.iter().map(|u| u.flown).collect(),
            exposure: self.uavs.iter().map(|u| u.exposure).collect(),
            fate: self.uavs.iter().map(|u| u.fate).collect(),
            status,
            end_time: t,
        }
    }

    fn run(mut self, progress: &mut dyn FnMut(&SimProgress)) -> Result<SimResult, SimError> {
        let limit = self.s.simulation.time_limit;
        let status = loop {
            if let Some(status) = self.step()? {
                break status;
            }
            progress(&SimProgress {
                t: self.t,
                time_limit: limit,
                events: self.events.len(),
                popups_known: self.popups_known,
                samples: self.samples,
            });
        };
        let summary = self.finish(status);
        Ok(self.into_result(summary))
    }

    /// The finished run as a [`SimResult`] (after [`Sim::finish`] gave its `summary`).
    fn into_result(self, summary: Summary) -> SimResult {
        let final_no_fly = match &self.live {
            Some(live) => live.no_fly().to_vec(),
            None => crate::graph::Graph::build(&self.planner.triangulation, &self.planner.field, &self.planner.params, &[], &[]).no_fly,
        };
        SimResult {
            scenario: (*self.s).clone(),
            initial: std::sync::Arc::try_unwrap(self.initial).unwrap_or_else(|a| (*a).clone()),
            events: self.events,
            tracks: self.tracks,
            summary,
            final_planner: self.planner,
            final_no_fly,
        }
    }

    fn process(&mut self, cands: Vec<Cand>) -> Result<(), SimError> {
        let t = self.t;
        let mut destroyed_now = false;
        let mut missed_now = false;
        let mut detected_now = false;
        let mut arrivals: Vec<usize> =
            cands.iter().filter_map(|c| if let Cand::Arrive(i) = c { Some(*i) } else { None }).collect();
        arrivals.sort_unstable();
        for i in arrivals {
            let target = self.uavs[i].flight.as_ref().expect("flying").target;
            let effective = self.destroyed[target].is_none();
            let hit = self.draws.as_ref().map(|d| effective && d.hit[i]);
            self.uavs[i].fate = UavFate::Expended;
            self.events.push(Event { t, kind: EventKind::Strike { uav: i, target, effective, hit } });
            if !effective {
                continue;
            }
            if hit == Some(false) {
                missed_now = true;
                continue;
            }
            self.hits[target] += 1;
            if self.hits[target] >= self.s.simulation.hits_required {
                self.destroyed[target] = Some(t);
                destroyed_now = true;
                self.events.push(Event { t, kind: EventKind::TargetDestroyed { target } });
                if self.s.simulation.reassign == Reassign::None {
                    let holders: Vec<usize> = self
                        .flying()
                        .filter(|&k| self.uavs[k].flight.as_ref().is_some_and(|f| f.target == target))
                        .collect();
                    for k in holders {
                        self.uavs[k].fate = UavFate::Holding;
                        self.events.push(Event { t, kind: EventKind::Hold { uav: k, target } });
                    }
                }
            }
        }
        let mut popups: Vec<(usize, Option<usize>)> = cands
            .iter()
            .filter_map(|c| if let Cand::Popup { popup, by } = c { Some((*popup, *by)) } else { None })
            .collect();
        popups.sort_unstable();
        for (k, by) in popups {
            let threat = self.s.popups[k].threat();
            self.popup_known[k] = true;
            self.popups_known += 1;
            detected_now = true;
            let by_position = by.map(|i| self.uavs[i].pose_at(t).position);
            self.planner.insert_threat(threat)?;
            if let Some(live) = &mut self.live {
                live.update(&self.planner.triangulation, &self.planner.field, threat);
            }
            self.events.push(Event { t, kind: EventKind::PopupDetected { popup: k, threat, by, by_position } });
        }
        self.sensing.mark_known(&self.popup_known);
        if self.alive_targets().is_empty() || self.flying().next().is_none() {
            return Ok(());
        }
        if (destroyed_now || missed_now) && self.s.simulation.reassign == Reassign::All {
            let (record, objective) = self.decision(true)?;
            self.apply(record, objective);
        } else if detected_now {
            let (record, _) = self.decision(false)?;
            // A replan that cuts a UAV off from its target (or leaves a loitering UAV without
            // one) becomes a reassignment, if that routes one of them (SPEC §6).
            let cut_off: Vec<usize> = record.unrouted.clone();
            self.apply(record, None);
            if !cut_off.is_empty() && self.s.simulation.reassign == Reassign::All {
                let (record, objective) = self.decision(true)?;
                if record.routes.iter().any(|r| cut_off.contains(&r.uav)) {
                    self.apply(record, objective);
                }
            }
        }
        Ok(())
    }

    /// One decision for every flying UAV: reassignment (`assign`) or replan to kept targets. The
    /// record and, for a reassignment, its objective; nothing is applied yet.
    fn decision(&mut self, assign: bool) -> Result<(DecisionRecord, Option<f64>), SimError> {
        let t = self.t;
        let known = self.planner.field.threats().len();
        if self.opts.record && self.record_threats as f64 + known as f64 > self.opts.max_record_threats as f64 {
            let limit = self.opts.max_record_threats;
            return Err(SimError::TooManyRecordThreats { limit, t, known, decisions: self.decisions });
        }
        self.record_threats += known as u64;
        self.decisions += 1;
        let clock = Instant::now();
        let flying: Vec<usize> = self.flying().collect();
        let agents: Vec<Agent> = flying.iter().map(|&i| Agent { uav: i, pose: self.uavs[i].pose_at(t) }).collect();
        let keep: Vec<usize> = flying.iter().map(|&i| self.uavs[i].flight.as_ref().expect("flying").target).collect();
        let targets = self.alive_targets();
        let (routes, unrouted, objective, report_s) = match (&mut self.live, assign) {
            (Some(live), false) => {
                let d = live.replan(&self.planner.triangulation, &self.s, &agents, &targets, &keep);
                (d.routes, d.unrouted, None, d.figures_s)
            }
            _ => {
                let targeting = if assign { Targeting::Policy(self.opts.policy, self.opts.solver) } else { Targeting::Keep(&keep) };
                let d = self.planner.decide(&self.s, &agents, &targets, targeting)?;
                let objective = d.assignment.as_ref().map(|(_, a)| a.objective);
                (d.routes, d.unrouted, objective, d.timings.figures)
            }
        };
        let compute_s = (clock.elapsed().as_secs_f64() - report_s).max(0.0);
        for r in &routes {
            let a = agents.iter().find(|a| a.uav == r.uav).expect("a route's UAV is an agent");
            crate::decide::check_route(&self.s, a.pose, r)?;
        }
        let record = DecisionRecord {
            threats: if self.opts.record { self.planner.field.threats().to_vec() } else { Vec::new() },
            targets,
            uavs: agents.iter().zip(&keep).map(|(a, &target)| AgentState { uav: a.uav, pose: a.pose, target }).collect(),
            routes,
            unrouted,
            compute_s,
            report_s,
        };
        Ok((record, if assign { Some(objective.unwrap_or(f64::NAN)) } else { None }))
    }

    /// Apply a decision: new flights for the routed UAVs; an unrouted UAV keeps its flight while
    /// its target is alive and loiters once it is destroyed (SPEC §6). Records the event (a
    /// reassignment when `objective` is given) and the loiter events after it.
    fn apply(&mut self, mut record: DecisionRecord, objective: Option<f64>) {
        let t = self.t;
        if self.opts.record {
            for r in &record.routes {
                self.uavs[r.uav].flight = Some(Flight::new(r.target, r.trajectory.clone(), t));
                self.refresh_sensing(r.uav);
            }
        } else {
            // Not recorded: the trajectories move into the flights (the record keeps no routes).
            for r in std::mem::take(&mut record.routes) {
                self.uavs[r.uav].flight = Some(Flight::new(r.target, r.trajectory, t));
                self.refresh_sensing(r.uav);
            }
        }
        let mut loiter = Vec::new();
        for &i in &record.unrouted {
            let u = &self.uavs[i];
            let Some(f) = u.flight.as_ref() else { continue };
            if self.destroyed[f.target].is_some() && !f.holding {
                let pose = u.pose_at(t);
                let r_min = self.s.uavs[i].min_turn_radius;
                // Long enough to circle until the time limit.
                let length = (u.speed * (self.s.simulation.time_limit - t)).max(0.0) + 1.0;
                let target = f.target;
                self.uavs[i].flight = Some(Flight::hold(target, pose, r_min, length, t));
                self.refresh_sensing(i);
                loiter.push(Event { t, kind: EventKind::Loiter { uav: i, target } });
            }
        }
        let kind = match objective {
            Some(objective) => EventKind::Reassign { record, objective },
            None => EventKind::Replan(record),
        };
        self.events.push(Event { t, kind });
        self.events.extend(loiter);
    }
}
