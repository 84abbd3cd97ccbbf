//! One decision of a mission (SPEC §4–§6): from the current state (known threats, the poses of
//! the UAVs still flying, the targets still alive) to one route per UAV.
//!
//! paths ([`Planner::paths`]) → assignment (Eq. 3–4, [`crate::assignment`]) or the UAVs'
//! current targets → waypoint headings and trajectories (Eq. 5–9, [`crate::trajectory`]).
//! The t = 0 plan, every replan after a pop-up threat and every reassignment after a strike are
//! all this one function, so a recorded state recomputes the same decision from scratch.

use crate::assignment::{self, AssignError, Assignment, PairCost, PatternBest, Problem, Solver};
use crate::geom::{Pose, Vec2};
use crate::plan::{PathSet, Planner, Timings};
use crate::scenario::Scenario;
use crate::airspace::{NoFlyIndex, RouteAirspace};
use crate::scenario::TrajectoryMode;
use crate::trajectory::corridor::RectAirspace;
use crate::trajectory::{self, Portal, Quality, Trajectory, Waypoint};
use crate::triangulation::{NONE, Triangulation, TriangulationError};
use rayon::prelude::*;
use std::time::Instant;

/// A UAV taking part in a decision.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Agent {
    /// Index in `scenario.uavs`.
    pub uav: usize,
    /// Current pose.
    pub pose: Pose,
}

impl Agent {
    /// Every UAV of a scenario at its initial pose, in scenario order: the agents of t = 0.
    pub fn initial(s: &Scenario) -> Vec<Agent> {
        s.uavs.iter().enumerate().map(|(uav, u)| Agent { uav, pose: Pose::new(u.position, u.heading) }).collect()
    }
}

/// How the targets of a decision are chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Targeting<'a> {
    /// Solve the assignment (Eq. 4) among the decision's targets.
    Assign(Solver),
    /// Assign by a policy ([`assignment::Policy`]; `Eq3` is [`Targeting::Assign`]) among the
    /// decision's targets.
    Policy(assignment::Policy, Solver),
    /// Keep, per agent, its current target (index in `scenario.targets`); an agent whose target is
    /// not among the decision's targets gets no route.
    Keep(&'a [usize]),
}

/// One UAV's route: its target, its waypoints with headings, and its trajectory.
#[derive(Clone, Debug)]
pub struct Route {
    /// Index in `scenario.uavs`.
    pub uav: usize,
    /// Index in `scenario.targets`.
    pub target: usize,
    /// Where the trajectory passes each portal of the optimal path, with its heading (SPEC §5).
    pub waypoints: Vec<Waypoint>,
    /// The flyable trajectory from the UAV's pose through the waypoints to the target.
    pub trajectory: Trajectory,
    /// Quality figures of the trajectory.
    pub quality: Quality,
    /// How much of the trajectory leaves the region, the path's corridor or enters no-fly
    /// triangles.
    pub keep_out: KeepOut,
    /// Length of the pulled polyline (m; corridor mode, SPEC §5.1), the lower bound of any
    /// corridor trajectory; `None` in paper mode.
    pub pulled_length: Option<f64>,
}

/// The keep-out question: does the flown curve stay where the path planner said it was safe?
/// `Default`: not measured yet.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct KeepOut {
    /// Length of the trajectory inside no-fly triangles that hold neither its start nor its
    /// target (m).
    pub no_fly_length: f64,
    /// Length of the trajectory outside the region (m).
    pub outside_region_length: f64,
    /// Length of the trajectory outside the triangles of its path corridor (m).
    pub outside_corridor_length: f64,
    /// The corridor: triangles holding the path's graph edges (triangle indices, sorted).
    pub corridor: Vec<usize>,
}

/// Largest gap (m) between an arc and the chords it is walked along when collecting the triangles
/// it meets; triangles beside the chords' triangles are added too, so a bulge of this size is
/// covered.
const ARC_CHORD_SAGITTA: f64 = 0.5;

/// The corridor of a path and the trajectory's keep-out lengths, computed exactly on the
/// triangles the trajectory meets. The path is given as the triangulation edges of its waypoints,
/// with the triangles holding its start and its target; `no_fly` has one flag per triangle.
pub fn keep_out(
    tri: &Triangulation,
    region: &crate::scenario::Region,
    no_fly: &[bool],
    start_tris: &[usize],
    mids: &[usize],
    goal_tris: &[usize],
    traj: &Trajectory,
) -> KeepOut {
    // Consecutive path nodes share a triangle: the corridor is those shared triangles.
    let edge_tris = |e: usize| -> Vec<usize> {
        tri.edge_triangles(e).into_iter().filter(|&t| t != NONE).map(|t| t as usize).collect()
    };
    let mut sets: Vec<Vec<usize>> = Vec::with_capacity(mids.len() + 2);
    sets.push(start_tris.to_vec());
    sets.extend(mids.iter().map(|&e| edge_tris(e)));
    sets.push(goal_tris.to_vec());
    let mut corridor: Vec<usize> = Vec::new();
    for w in sets.windows(2) {
        corridor.extend(w[0].iter().filter(|t| w[1].contains(t)));
    }
    corridor.sort_unstable();
    corridor.dedup();

    // Per piece, the triangles it meets (a superset of those it has length in): `(triangle,
    // piece)` pairs, so that each triangle's inside length sums only the pieces meeting it
    // (a piece outside a triangle has length exactly 0 in it) instead of every piece.
    let mut met: Vec<(usize, usize)> = Vec::new();
    let mut buf = Vec::new();
    let mut hint: Option<(Vec2, usize)> = None;
    for (k, p) in traj.pieces().iter().enumerate() {
        if p.curvature == 0.0 || p.length == 0.0 {
            crossed(tri, p.start, p.end().position, &mut hint, &mut buf);
            met.extend(buf.iter().map(|&t| (t, k)));
        } else {
            let r = 1.0 / p.curvature.abs();
            let step = if r > ARC_CHORD_SAGITTA { 2.0 * (1.0 - ARC_CHORD_SAGITTA / r).acos() * r } else { p.length };
            let n = ((p.length / step).ceil() as usize).clamp(1, 4096);
            let mut a = p.start;
            let mut arc_tris: Vec<usize> = Vec::new();
            for i in 1..=n {
                let b = p.pose_at(p.length * i as f64 / n as f64).position;
                crossed(tri, a, b, &mut hint, &mut buf);
                arc_tris.extend_from_slice(&buf);
                a = b;
            }
            arc_tris.sort_unstable();
            arc_tris.dedup();
            met.extend(arc_tris.iter().flat_map(|&t| tri.neighbours(t)).map(|t| (t, k)));
            met.extend(arc_tris.iter().map(|&t| (t, k)));
        }
    }
    met.sort_unstable();
    met.dedup();

    let pieces = traj.pieces();
    let boxes: Vec<[f64; 4]> = pieces.iter().map(piece_box).collect();
    // Pieces in order, as `Trajectory::length_inside_triangle` sums them, skipping those whose
    // box (widened by BOX_MARGIN) misses the triangle's: their length inside is exactly 0 (`+ 0.0`:
    // an empty f64 sum is -0.0).
    let inside = |t: usize| {
        let [a, b, c] = tri.triangle_positions(t);
        let tb = [a.x.min(b.x).min(c.x), a.y.min(b.y).min(c.y), a.x.max(b.x).max(c.x), a.y.max(b.y).max(c.y)];
        let lo = met.partition_point(|&(u, _)| u < t);
        let hi = met.partition_point(|&(u, _)| u <= t);
        met[lo..hi]
            .iter()
            .filter(|&&(_, k)| {
                let pb = &boxes[k];
                pb[0] <= tb[2] && tb[0] <= pb[2] && pb[1] <= tb[3] && tb[1] <= pb[3]
            })
            .map(|&(_, k)| pieces[k].length_inside_triangle(a, b, c))
            .sum::<f64>()
            + 0.0
    };
    let mut met_tris: Vec<usize> = met.iter().map(|&(t, _)| t).collect();
    met_tris.dedup();
    let allowed = |t: &usize| start_tris.contains(t) || goal_tris.contains(t);
    // `+ 0.0`: an empty f64 sum is -0.0.
    let no_fly_length =
        met_tris.iter().filter(|&&t| no_fly[t] && !allowed(&t)).map(|&t| inside(t)).sum::<f64>() + 0.0;
    let in_corridor: f64 = corridor.iter().map(|&t| inside(t)).sum();
    let region = RectAirspace { min: region.min, max: region.max };
    let outside_region_length = pieces.iter().map(|p| region.outside_length(p)).sum::<f64>() + 0.0;
    KeepOut {
        no_fly_length,
        outside_region_length,
        outside_corridor_length: (traj.length() - in_corridor).max(0.0),
        corridor,
    }
}

/// Widening of a piece's bounding box (m): far above the rounding of the positions it bounds.
const BOX_MARGIN: f64 = 1e-6;

/// [`corridor::piece_box`](crate::trajectory::corridor::piece_box) widened by [`BOX_MARGIN`].
fn piece_box(p: &crate::trajectory::Piece) -> [f64; 4] {
    let [x0, y0, x1, y1] = crate::trajectory::corridor::piece_box(p);
    let m = BOX_MARGIN;
    [x0 - m, y0 - m, x1 + m, y1 + m]
}

/// The triangles the segment `a`–`b` meets, sorted, into `buf`: what
/// [`Triangulation::triangles_crossed`] gives, by a straight walk from the triangle of the
/// previous segment's end (`hint`) when that decides, else by `triangles_crossed` itself.
fn crossed(tri: &Triangulation, a: Vec2, b: Vec2, hint: &mut Option<(Vec2, usize)>, buf: &mut Vec<usize>) {
    buf.clear();
    if let Some((p, t)) = *hint {
        // The triangle holding `a`: the hint's, or one short walk from the hint's point.
        let ta = if p == a { Some(t) } else { tri.walk_segment(t, p, a, buf) };
        buf.clear();
        if let Some(ta) = ta {
            if let Some(tb) = tri.walk_segment(ta, a, b, buf) {
                buf.sort_unstable();
                buf.dedup();
                *hint = Some((b, tb));
                return;
            }
        }
        buf.clear();
    }
    tri.triangles_crossed(a, b, buf);
    *hint = match tri.locate(b) {
        crate::triangulation::Location::Face(t) => Some((b, t)),
        _ => None,
    };
}

/// The outcome of one decision.
#[derive(Clone, Debug)]
pub struct Decision {
    /// The agents, in the order given.
    pub agents: Vec<Agent>,
    /// The targets (indices in `scenario.targets`), in the order given: the columns of the costs.
    pub targets: Vec<usize>,
    /// Graph, paths and costs (rows = agents, columns = `targets`).
    pub paths: PathSet,
    /// The assignment problem and its solution, with [`Targeting::Assign`]. The solution's
    /// target indices are columns (positions in `targets`).
    pub assignment: Option<(Problem, Assignment)>,
    /// One route per agent that has one, in agent order.
    pub routes: Vec<Route>,
    /// Agents (indices in `scenario.uavs`) left without a route: no reachable target, or a kept
    /// target that is gone.
    pub unrouted: Vec<usize>,
    /// Stage times (s).
    pub timings: Timings,
}

/// Why a decision could not be made.
#[derive(Debug, thiserror::Error)]
pub enum DecideError {
    /// The assignment stage refused (e.g. brute force above its size limit).
    #[error(transparent)]
    Assignment(#[from] AssignError),
    /// The triangulation refused a position.
    #[error(transparent)]
    Triangulation(#[from] TriangulationError),
    /// A route's trajectory failed its check (SPEC §5.3): an internal error, never an output.
    #[error("internal: the trajectory of UAV {uav} fails its check: {error}")]
    Trajectory {
        /// The UAV's id.
        uav: String,
        /// What the check found.
        error: trajectory::TrajectoryError,
    },
}

impl DecideError {
    /// Whether the error lies in the input (a refusal) rather than in the planner.
    pub fn is_input(&self) -> bool {
        !matches!(self, DecideError::Trajectory { .. })
    }
}

/// The checks of SPEC §5.3 on one route flown from `pose`: the trajectory starts at the pose,
/// joins, never turns tighter than `r_min`, passes every recorded waypoint in order and ends at
/// the target. Run on every route of every decision, in release builds too.
pub fn check_route(scenario: &Scenario, pose: Pose, route: &Route) -> Result<(), DecideError> {
    let r_min = scenario.uavs[route.uav].min_turn_radius;
    let goal = scenario.targets[route.target].position;
    route
        .trajectory
        .check(r_min, pose, goal)
        .and_then(|()| route.trajectory.check_waypoints(&route.waypoints))
        .map_err(|error| DecideError::Trajectory { uav: scenario.uavs[route.uav].id.clone(), error })
}

/// Keep-out lengths below this (m) are not reported.
pub const KEEP_OUT_NOTE: f64 = 1e-6;

/// Notes on routes a user must know about (plan.json and sim.json `notes`, CLI warnings): keep-out
/// lengths (SPEC §5.1: the planner found no trajectory that stays inside the region and out of
/// foreign no-fly triangles) and UAVs that start on their target. `t`: the decision's time.
pub fn route_notes(scenario: &Scenario, routes: &[Route], t: Option<f64>) -> Vec<String> {
    let when = t.map(|t| format!(" (decision at t = {t:.1} s)")).unwrap_or_default();
    let mut out = Vec::new();
    for r in routes {
        let id = &scenario.uavs[r.uav].id;
        let k = &r.keep_out;
        if k.no_fly_length > KEEP_OUT_NOTE {
            out.push(format!(
                "{id}: {:.1} m of its trajectory to {} lie inside no-fly triangles that hold neither its start nor its target{when}",
                k.no_fly_length, scenario.targets[r.target].id
            ));
        }
        if k.outside_region_length > KEEP_OUT_NOTE {
            out.push(format!(
                "{id}: {:.1} m of its trajectory to {} lie outside the region{when}",
                k.outside_region_length, scenario.targets[r.target].id
            ));
        }
        if r.trajectory.pieces().is_empty() {
            out.push(format!(
                "{id} starts on its target {}: its trajectory is empty and its quality counts no segment{when}",
                scenario.targets[r.target].id
            ));
        }
    }
    out
}

/// The t = 0 plan of a scenario (SPEC §7): the decision for all UAVs among all targets, and the
/// best assignment of every vehicle pattern (the paper's Fig. 9).
#[derive(Clone, Debug)]
pub struct MissionPlan {
    /// The scenario as understood.
    pub scenario: Scenario,
    /// Triangulation and threat field of the known threats.
    pub planner: Planner,
    /// The decision: paths, costs, assignment, routes.
    pub decision: Decision,
    /// The per-pattern table (its computed rows), or why it was not computed.
    pub patterns: Result<Vec<PatternBest>, String>,
    /// The candidate patterns the table's time budget left out ([`PlanOptions::patterns`]).
    pub patterns_missing: Option<assignment::MissingPatterns>,
    /// The assignment solver used.
    pub solver: Solver,
    /// Stage times (s).
    pub timings: Timings,
}

/// Options of [`plan_mission_with`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PlanOptions {
    /// The assignment solver.
    pub solver: Solver,
    /// How much of the pattern table to compute (its time budget); the optimum itself is never
    /// subject to it.
    pub patterns: assignment::TableOptions,
}

/// Plan a scenario's t = 0 decision with the given assignment solver (and the default pattern
/// table budget).
pub fn plan_mission(s: &Scenario, solver: Solver) -> Result<MissionPlan, DecideError> {
    plan_mission_with(s, &PlanOptions { solver, ..PlanOptions::default() })
}

/// Plan a scenario's t = 0 decision with `opts`.
pub fn plan_mission_with(s: &Scenario, opts: &PlanOptions) -> Result<MissionPlan, DecideError> {
    plan_mission_by(s, opts, assignment::Policy::Eq3)
}

/// [`plan_mission_with`], the t = 0 assignment made by `policy` (the pattern table is Eq. 3's).
pub fn plan_mission_by(s: &Scenario, opts: &PlanOptions, policy: assignment::Policy) -> Result<MissionPlan, DecideError> {
    let solver = opts.solver;
    let clock = Instant::now();
    let mut planner = Planner::for_scenario(s)?;
    // A simulation of this plan replans from its legs (`RouteMemos`).
    planner.route_memos = Some(std::sync::Arc::new(RouteMemos::new(s.uavs.len())));
    let agents = Agent::initial(s);
    let targets: Vec<usize> = (0..s.targets.len()).collect();
    let decision = planner.decide(s, &agents, &targets, Targeting::Policy(policy, solver))?;
    let t_patterns = Instant::now();
    let (patterns, patterns_missing) = match &decision.assignment {
        Some((problem, _)) => {
            let t = assignment::pattern_table_within(problem, &opts.patterns);
            let missing = t.missing_patterns();
            (Ok(t.rows), missing)
        }
        None => (Ok(Vec::new()), None),
    };
    let mut timings = decision.timings;
    timings.assignment += t_patterns.elapsed().as_secs_f64();
    timings.total = clock.elapsed().as_secs_f64();
    Ok(MissionPlan { scenario: s.clone(), planner, decision, patterns, patterns_missing, solver, timings })
}

/// The corridor legs of every UAV's last construction, kept from one decision to the next
/// ([`trajectory::LegMemo`]): a UAV replanned after a pop-up or a strike computes only the legs
/// its previous construction did not ask for, or whose keep-out length may have changed, and
/// gets the route a fresh construction gives, bit for bit.
///
/// Each UAV's memo remembers the airspace its keep-out lengths were measured in (the decision's
/// [`NoFlyIndex`] and the no-fly triangles its route was allowed to cross); before the next
/// construction every leg meeting a triangle whose keep-out status changed forgets its tests
/// (`K_old Δ K_new ⊆ (no-fly_old Δ no-fly_new) ∪ (allowed_old Δ allowed_new)`, triangles
/// compared by their vertices).
#[derive(Debug, Default)]
pub struct RouteMemos {
    uavs: Vec<std::sync::Mutex<UavMemo>>,
    /// Recent no-fly changes between two indexes, computed once for every UAV (the `Arc`s keep
    /// both alive, so their addresses identify them).
    diffs: std::sync::Mutex<Vec<NoFlyDiff>>,
}

type NoFlyDiff = (std::sync::Arc<NoFlyIndex>, std::sync::Arc<NoFlyIndex>, std::sync::Arc<Vec<[f64; 4]>>);

/// Most no-fly differences [`RouteMemos`] keeps.
const KEPT_DIFFS: usize = 4;

#[derive(Debug, Default)]
struct UavMemo {
    legs: trajectory::LegMemo,
    /// The index and the allowed triangles (canonical vertices) the kept tests were made in.
    airspace: Option<(std::sync::Arc<NoFlyIndex>, Vec<[Vec2; 3]>)>,
}

impl RouteMemos {
    /// Empty memos for `uavs` UAVs (scenario indices).
    pub fn new(uavs: usize) -> RouteMemos {
        RouteMemos { uavs: (0..uavs).map(|_| Default::default()).collect(), diffs: Default::default() }
    }

    /// Legs answered from the memos instead of evaluated, over their lifetime (all UAVs).
    pub fn hits(&self) -> u64 {
        self.uavs.iter().map(|m| m.lock().unwrap_or_else(|e| e.into_inner()).legs.hits()).sum()
    }

    /// Boxes of the triangles no-fly in exactly one of `old` and `new`.
    fn changed(&self, old: &std::sync::Arc<NoFlyIndex>, new: &std::sync::Arc<NoFlyIndex>) -> std::sync::Arc<Vec<[f64; 4]>> {
        if std::sync::Arc::ptr_eq(old, new) {
            return std::sync::Arc::default();
        }
        let mut diffs = self.diffs.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((_, _, d)) = diffs.iter().find(|(a, b, _)| std::sync::Arc::ptr_eq(a, old) && std::sync::Arc::ptr_eq(b, new)) {
            return d.clone();
        }
        let d = std::sync::Arc::new(crate::airspace::changed_boxes(old, new));
        if diffs.len() >= KEPT_DIFFS {
            diffs.remove(0);
        }
        diffs.push((old.clone(), new.clone(), d.clone()));
        d
    }

    /// The corridor route of UAV `uav` with its kept legs, made valid for this airspace first.
    #[allow(clippy::too_many_arguments)]
    fn corridor_route(
        &self,
        uav: usize,
        tri: &Triangulation,
        index: &std::sync::Arc<NoFlyIndex>,
        allowed: &[usize],
        start: Pose,
        portals: &[Portal],
        goal: Vec2,
        r_min: f64,
    ) -> trajectory::CorridorRoute {
        let airspace = RouteAirspace { index, allowed };
        let Some(cell) = self.uavs.get(uav) else {
            return trajectory::corridor_route(start, portals, goal, r_min, &airspace);
        };
        let mut memo = cell.lock().unwrap_or_else(|e| e.into_inner());
        let allowed_now: Vec<[Vec2; 3]> = allowed.iter().map(|&t| crate::airspace::canonical(tri.triangle_positions(t))).collect();
        if let Some((old, old_allowed)) = &memo.airspace {
            let mut changed: Vec<[f64; 4]> = self.changed(old, index).to_vec();
            let same = |a: &[Vec2; 3], b: &[Vec2; 3]| crate::airspace::triangle_bits(a) == crate::airspace::triangle_bits(b);
            for t in old_allowed.iter().filter(|t| !allowed_now.iter().any(|u| same(t, u))) {
                changed.push(crate::airspace::triangle_box(t));
            }
            for t in allowed_now.iter().filter(|t| !old_allowed.iter().any(|u| same(t, u))) {
                changed.push(crate::airspace::triangle_box(t));
            }
            memo.legs.invalidate(&changed);
        }
        let route = trajectory::corridor_route_with(start, portals, goal, r_min, &airspace, &mut memo.legs);
        memo.airspace = Some((index.clone(), allowed_now));
        route
    }
}

/// The portals of a path given as the triangulation edges of its waypoints, with their windows
/// for `safe_distance` (m; SPEC §5).
pub fn portals(tri: &Triangulation, mids: &[usize], safe_distance: f64) -> Vec<Portal> {
    mids.iter()
        .map(|&e| {
            let [u, v] = tri.edge(e);
            Portal::new([tri.vertex(u), tri.vertex(v)], [tri.is_threat_vertex(u), tri.is_threat_vertex(v)], safe_distance)
        })
        .collect()
}

/// Build one UAV's route along a path given as the triangulation edges of its waypoints (SPEC §5),
/// in the scenario's trajectory mode: its waypoints and trajectory, and with `figures` also its
/// quality and keep-out figures ([`measure_route`]). Shared by [`Planner::decide`] and the
/// simulation's incremental replans, so both make routes the same way. `no_fly_index` indexes
/// the no-fly triangles of `no_fly` (one flag per triangle of `tri`).
#[allow(clippy::too_many_arguments)]
pub fn build_route(
    tri: &Triangulation,
    no_fly: &[bool],
    no_fly_index: &std::sync::Arc<NoFlyIndex>,
    memos: Option<&RouteMemos>,
    scenario: &Scenario,
    agent: &Agent,
    target: usize,
    mids: &[usize],
    start_tris: &[usize],
    goal_tris: &[usize],
    figures: bool,
) -> Route {
    let goal = scenario.targets[target].position;
    let portals = portals(tri, mids, scenario.planner.safe_distance);
    let r_min = scenario.uavs[agent.uav].min_turn_radius;
    let (waypoints, traj, pulled_length) = match scenario.planner.trajectory {
        TrajectoryMode::Paper => {
            let waypoints = trajectory::waypoint_headings(&portals, goal);
            let traj = Trajectory::generate(agent.pose, &waypoints, goal, r_min);
            (waypoints, traj, None)
        }
        TrajectoryMode::Corridor => {
            let mut allowed: Vec<usize> = start_tris.iter().chain(goal_tris).copied().collect();
            allowed.sort_unstable();
            allowed.dedup();
            let c = match memos {
                Some(m) => m.corridor_route(agent.uav, tri, no_fly_index, &allowed, agent.pose, &portals, goal, r_min),
                None => {
                    let airspace = RouteAirspace { index: no_fly_index, allowed: &allowed };
                    trajectory::corridor_route(agent.pose, &portals, goal, r_min, &airspace)
                }
            };
            (c.waypoints, c.trajectory, Some(c.pulled_length))
        }
    };
    let mut route = Route {
        uav: agent.uav,
        target,
        waypoints,
        trajectory: traj,
        quality: Quality::default(),
        keep_out: KeepOut::default(),
        pulled_length,
    };
    if figures {
        measure_route(&mut route, tri, no_fly, scenario, agent, mids, start_tris, goal_tris);
    }
    route
}

/// Fill a route's report figures: its [`Quality`] against the Dubins chain and its [`KeepOut`]
/// lengths. They describe the trajectory and decide nothing, so a caller on a latency budget (the
/// simulation's event path) may build trajectories first and measure them after.
#[allow(clippy::too_many_arguments)]
pub fn measure_route(
    route: &mut Route,
    tri: &Triangulation,
    no_fly: &[bool],
    scenario: &Scenario,
    agent: &Agent,
    mids: &[usize],
    start_tris: &[usize],
    goal_tris: &[usize],
) {
    let goal = scenario.targets[route.target].position;
    let r_min = scenario.uavs[agent.uav].min_turn_radius;
    route.quality = trajectory::quality(agent.pose, &route.waypoints, goal, r_min, &route.trajectory, route.pulled_length);
    route.keep_out = keep_out(tri, &scenario.region, no_fly, start_tris, mids, goal_tris, &route.trajectory);
}

impl Planner {
    /// Make one decision for `agents` among `targets` (indices in `scenario.targets`).
    pub fn decide(
        &mut self,
        scenario: &Scenario,
        agents: &[Agent],
        targets: &[usize],
        targeting: Targeting<'_>,
    ) -> Result<Decision, DecideError> {
        let clock = Instant::now();
        // Triangulation and field times pending since the last decision (build or insertions)
        // belong to this one; the other stages are timed below.
        let pending = std::mem::take(&mut self.timings);
        self.timings.triangulation = pending.triangulation;
        self.timings.threat_field = pending.threat_field;
        let starts: Vec<Vec2> = agents.iter().map(|a| a.pose.position).collect();
        let goals: Vec<Vec2> = targets.iter().map(|&j| scenario.targets[j].position).collect();
        let paths = self.paths(&starts, &goals);

        let t_assign = Instant::now();
        let (columns, assignment): (Vec<Option<usize>>, _) = match targeting {
            Targeting::Assign(_) | Targeting::Policy(..) => {
                let (policy, solver) = match targeting {
                    Targeting::Policy(policy, solver) => (policy, solver),
                    Targeting::Assign(solver) => (assignment::Policy::Eq3, solver),
                    Targeting::Keep(_) => (assignment::Policy::Eq3, Solver::default()), // not this arm
                };
                let costs = &paths.costs;
                let pairs: Vec<Option<PairCost>> = costs
                    .mu_threat
                    .iter()
                    .zip(&costs.mu_length)
                    .map(|(t, l)| Some(PairCost { mu_threat: (*t)?, mu_length: (*l)? }))
                    .collect();
                let problem = Problem::new(
                    agents.len(),
                    targets.len(),
                    pairs,
                    scenario.weights.alpha,
                    scenario.weights.beta,
                    scenario.planner.force_over,
                )?;
                let solution = assignment::solve_policy(&problem, policy, solver)?;
                (solution.targets.clone(), Some((problem, solution)))
            }
            Targeting::Keep(current) => {
                let cols = current.iter().map(|j| targets.iter().position(|t| t == j)).collect();
                (cols, None)
            }
        };
        self.timings.assignment = t_assign.elapsed().as_secs_f64();

        let t_traj = Instant::now();
        let no_fly_index = self.no_fly_index(&paths.graph.no_fly, &scenario.region);
        let no_fly_index = &no_fly_index;
        let memos = self.route_memos.as_deref();
        let tri = &self.triangulation;
        let graph = &paths.graph;
        let mut planned: Vec<Option<(Route, Vec<usize>, usize)>> = agents
            .par_iter()
            .zip(columns.par_iter())
            .enumerate()
            .map(|(i, (agent, col))| {
                let col = (*col)?;
                let path = paths.path(i, col)?;
                let mids: Vec<usize> = path.waypoints.iter().map(|&w| graph.midpoint_edge(w)).collect();
                let route = build_route(
                    tri,
                    &graph.no_fly,
                    no_fly_index,
                    memos,
                    scenario,
                    agent,
                    targets[col],
                    &mids,
                    &graph.start_triangles[i],
                    &graph.target_triangles[col],
                    false,
                );
                Some((route, mids, col))
            })
            .collect();
        self.timings.trajectories = t_traj.elapsed().as_secs_f64();
        // The report figures describe the routes and decide nothing: measured after them.
        let t_figures = Instant::now();
        let measure = self.measure;
        planned.par_iter_mut().enumerate().for_each(|(i, p)| {
            if let (true, Some((route, mids, col))) = (measure, p) {
                let (st, gt) = (&graph.start_triangles[i], &graph.target_triangles[*col]);
                measure_route(route, tri, &graph.no_fly, scenario, &agents[i], mids, st, gt);
            }
        });
        self.timings.figures = t_figures.elapsed().as_secs_f64();
        let planned: Vec<Option<Route>> = planned.into_iter().map(|p| p.map(|(r, _, _)| r)).collect();
        for (agent, r) in agents.iter().zip(&planned) {
            if let Some(r) = r {
                check_route(scenario, agent.pose, r)?;
            }
        }

        let mut routes = Vec::with_capacity(agents.len());
        let mut unrouted = Vec::new();
        for (agent, r) in agents.iter().zip(planned) {
            match r {
                Some(r) => routes.push(r),
                None => unrouted.push(agent.uav),
            }
        }
        self.timings.total = pending.total + clock.elapsed().as_secs_f64();
        let timings = std::mem::take(&mut self.timings);
        Ok(Decision {
            agents: agents.to_vec(),
            targets: targets.to_vec(),
            paths,
            assignment,
            routes,
            unrouted,
            timings,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::{GenerateParams, generate};

    /// A UAV's kept legs give the route of a fresh construction, bit for bit, after its
    /// airspace changed under them (no-fly triangles added and removed across its corridor, its
    /// start moved): the legs meeting a changed triangle are tested again, the others answer
    /// from the memo. The changes do change routes (a memo that forgot nothing would fail).
    #[test]
    fn kept_legs_follow_airspace_changes_exactly() {
        use rand::{Rng, SeedableRng};
        let (mut changed_routes, mut checked) = (0, 0);
        for seed in 0..6u64 {
            let s = generate(&GenerateParams { uavs: 6, targets: 2, threats: 300, seed, ..GenerateParams::default() }).unwrap();
            let mut planner = Planner::for_scenario(&s).unwrap();
            let starts: Vec<Vec2> = s.uavs.iter().map(|u| u.position).collect();
            let goals: Vec<Vec2> = s.targets.iter().map(|t| t.position).collect();
            let set = planner.paths(&starts, &goals);
            let tri = &planner.triangulation;
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            // Airspaces: the graph's no-fly triangles, then with a third of all flags flipped.
            let a_flags = set.graph.no_fly.clone();
            let b_flags: Vec<bool> = a_flags.iter().map(|&f| f ^ rng.random_bool(0.3)).collect();
            let index_a = std::sync::Arc::new(NoFlyIndex::new(tri, &a_flags, &s.region));
            let index_b = std::sync::Arc::new(NoFlyIndex::new(tri, &b_flags, &s.region));
            let memos = RouteMemos::new(s.uavs.len());
            for (i, u) in s.uavs.iter().enumerate() {
                let Some(path) = set.path(i, 0) else { continue };
                let mids: Vec<usize> = path.waypoints.iter().map(|&w| set.graph.midpoint_edge(w)).collect();
                let ports = portals(tri, &mids, s.planner.safe_distance);
                let (goal, r) = (goals[0], u.min_turn_radius);
                let start = Pose::new(u.position, u.heading);
                let first = memos.corridor_route(i, tri, &index_a, &[], start, &ports, goal, r);
                // Fly a little and replan in the other airspace, from the kept legs.
                let moved = first.trajectory.pose_at(0.02 * first.trajectory.length());
                for (index, from) in [(&index_b, start), (&index_b, moved), (&index_a, moved)] {
                    let kept = memos.corridor_route(i, tri, index, &[], from, &ports, goal, r);
                    let fresh = trajectory::corridor_route(from, &ports, goal, r, &RouteAirspace { index, allowed: &[] });
                    assert_eq!(kept.trajectory, fresh.trajectory, "seed {seed} uav {i}");
                    assert_eq!(kept.waypoints, fresh.waypoints, "seed {seed} uav {i}");
                    checked += 1;
                    if std::sync::Arc::ptr_eq(index, &index_b) && from == start {
                        changed_routes += usize::from(fresh.trajectory != first.trajectory);
                    }
                }
            }
        }
        assert!(checked >= 60, "{checked} routes checked");
        assert!(changed_routes >= 5, "the airspace change altered only {changed_routes} routes");
        }

    /// Keep-out lengths equal a fine sampling of the trajectory located in the triangulation.
    #[test]
    fn keep_out_matches_sampling() {
        let (mut seen_no_fly, mut seen_outside) = (false, false);
        for seed in 0..12 {
            let mut s = generate(&GenerateParams { uavs: 3, targets: 2, threats: 40, seed, ..GenerateParams::default() }).unwrap();
            s.planner.no_fly_radius *= 1.1; // more no-fly triangles, for trajectories to cut through
            s.planner.trajectory = TrajectoryMode::Paper; // loops that cross them
            let plan = plan_mission(&s, Solver::Exact).unwrap();
            assert!(!plan.decision.routes.is_empty(), "seed {seed}: no route to check");
            let tri = &plan.planner.triangulation;
            let g = &plan.decision.paths.graph;
            for r in &plan.decision.routes {
                let step = 0.25;
                let n = (r.trajectory.length() / step).ceil() as usize;
                let (mut nf, mut out) = (0.0, 0.0);
                for k in 0..n {
                    let ds = r.trajectory.length() / n as f64;
                    let p = r.trajectory.pose_at((k as f64 + 0.5) * ds).position;
                    let tris = tri.locate(p);
                    let tris = tris.triangles();
                    let allowed = |t: &usize| {
                        g.start_triangles[r.uav].contains(t) || g.target_triangles[r.target].contains(t)
                    };
                    if tris.iter().any(|t| g.no_fly[*t] && !allowed(t)) {
                        nf += ds;
                    }
                    if !tris.iter().any(|t| r.keep_out.corridor.binary_search(t).is_ok()) {
                        out += ds;
                    }
                }
                let tol = 2.0 + 1e-3 * r.trajectory.length();
                seen_no_fly |= nf > 1.0;
                seen_outside |= out > 1.0;
                assert!((nf - r.keep_out.no_fly_length).abs() < tol, "seed {seed}: no-fly {nf} vs {}", r.keep_out.no_fly_length);
                assert!((out - r.keep_out.outside_corridor_length).abs() < tol, "seed {seed}: outside {out} vs {}", r.keep_out.outside_corridor_length);
            }
        }
        assert!(seen_no_fly && seen_outside, "the cases exercise both lengths: {seen_no_fly} {seen_outside}");
    }
}
