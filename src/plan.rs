//! The planning pipeline: threats → field → triangulation → graph → optimal paths → per-pair
//! costs (SPEC §2–§3), then assignment and trajectories (§4–§5).
//!
//! [`Planner`] owns the parts that survive between decisions of a mission (the triangulation and
//! the threat field, both updated incrementally when a pop-up threat appears); [`Planner::paths`]
//! builds the graph for the current starts and targets and finds every pair's optimal path.

use crate::field::ThreatField;
use crate::geom::Vec2;
use crate::graph::{Graph, GraphParams};
use crate::scenario::{Region, Scenario, Threat};
use crate::search::{self, Outcome, Workspace};
use crate::triangulation::{Triangulation, TriangulationError};
use rayon::prelude::*;
use std::time::Instant;

/// The optimal path of one UAV–target pair.
#[derive(Clone, Debug, PartialEq)]
pub struct PairPath {
    /// Midpoint nodes from the start to the target (the waypoints), in flight order.
    pub waypoints: Vec<u32>,
    /// Sum of Eq. 2 weights along the path.
    pub weight: f64,
    /// `threat(i, j)`: sum of `mu_threat` over the path's nodes.
    pub threat: f64,
    /// `length(i, j)`: length of the polyline start → waypoints → target (m).
    pub length: f64,
}

/// Per-pair costs, `N × M` row-major (rows = UAVs, columns = targets); `None` = unreachable.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Costs {
    /// Number of UAVs (rows).
    pub n_uavs: usize,
    /// Number of targets (columns).
    pub n_targets: usize,
    /// Raw threat cost (sum of node `mu_threat`).
    pub threat: Vec<Option<f64>>,
    /// Raw path length (m).
    pub length: Vec<Option<f64>>,
    /// `threat` divided by its largest value over reachable pairs (0 when that is 0).
    pub mu_threat: Vec<Option<f64>>,
    /// `length` divided by its largest value over reachable pairs (0 when that is 0).
    pub mu_length: Vec<Option<f64>>,
}

impl Costs {
    /// From the pairs' paths (`N × M` row-major).
    pub fn from_paths(n_uavs: usize, n_targets: usize, paths: &[Option<PairPath>]) -> Costs {
        let threat: Vec<Option<f64>> = paths.iter().map(|p| p.as_ref().map(|p| p.threat)).collect();
        let length: Vec<Option<f64>> = paths.iter().map(|p| p.as_ref().map(|p| p.length)).collect();
        Costs {
            n_uavs,
            n_targets,
            mu_threat: normalise(&threat),
            mu_length: normalise(&length),
            threat,
            length,
        }
    }

    /// Index of pair `(i, j)`.
    #[inline]
    pub fn idx(&self, i: usize, j: usize) -> usize {
        i * self.n_targets + j
    }

    /// A row-major matrix of this shape as a `Vec` of rows (for output).
    pub fn rows(&self, m: &[Option<f64>]) -> Vec<Vec<Option<f64>>> {
        m.chunks(self.n_targets.max(1)).map(<[_]>::to_vec).collect()
    }
}

fn normalise(v: &[Option<f64>]) -> Vec<Option<f64>> {
    let max = v.iter().flatten().copied().fold(0.0, f64::max);
    v.iter().map(|x| x.map(|x| if max > 0.0 { x / max } else { 0.0 })).collect()
}

/// The graph and optimal paths of one decision.
#[derive(Clone, Debug)]
pub struct PathSet {
    /// The waypoint graph.
    pub graph: Graph,
    /// Per pair (row-major `N × M`): the optimal path, `None` if unreachable.
    pub paths: Vec<Option<PairPath>>,
    /// The per-pair costs.
    pub costs: Costs,
}

impl PathSet {
    /// The path of pair `(i, j)`.
    pub fn path(&self, i: usize, j: usize) -> Option<&PairPath> {
        self.paths[self.costs.idx(i, j)].as_ref()
    }
}

/// Wall times of the stages of one planning run (s), as `plan.json`'s `timings`.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Timings {
    /// Building (or updating) the triangulation.
    pub triangulation: f64,
    /// Building the threat field and evaluating it at midpoints and centroids.
    pub threat_field: f64,
    /// Building the waypoint graph (without the field evaluations).
    pub graph: f64,
    /// All optimal-path searches.
    pub paths: f64,
    /// The assignment.
    pub assignment: f64,
    /// Trajectory generation.
    pub trajectories: f64,
    /// The routes' report figures (quality, keep-out), measured after the trajectories.
    pub figures: f64,
    /// The whole run.
    pub total: f64,
}

/// The long-lived planning state: region, parameters, triangulation and threat field.
#[derive(Clone, Debug)]
pub struct Planner {
    /// The region.
    pub region: Region,
    /// Graph parameters (weights, eligibility, no-fly).
    pub params: GraphParams,
    /// The triangulation of the known threats.
    pub triangulation: Triangulation,
    /// The threat field of the known threats.
    pub field: ThreatField,
    /// Stage times of the last operations.
    pub timings: Timings,
    /// Whether [`Planner::decide`] fills the routes' report figures (quality, keep-out; true
    /// by default). They decide nothing: a batch of runs that reads only outcomes turns them off.
    pub measure: bool,
}

impl Planner {
    /// Triangulate the known threats and build their field.
    pub fn new(region: Region, params: GraphParams, threats: &[Threat]) -> Result<Self, TriangulationError> {
        let clock = Instant::now();
        let triangulation = Triangulation::new(&region, threats)?;
        let t_tri = clock.elapsed().as_secs_f64();
        let clock = Instant::now();
        let field = ThreatField::new(threats);
        let t_field = clock.elapsed().as_secs_f64();
        let timings = Timings { triangulation: t_tri, threat_field: t_field, total: t_tri + t_field, ..Timings::default() };
        Ok(Planner { region, params, triangulation, field, timings, measure: true })
    }

    /// The planner of a scenario's t = 0 state.
    pub fn for_scenario(s: &Scenario) -> Result<Self, TriangulationError> {
        Planner::new(s.region, GraphParams::new(s.weights, &s.planner), &s.threats)
    }

    /// Add a (pop-up) threat: incremental insertion into the triangulation and the field.
    pub fn insert_threat(&mut self, threat: Threat) -> Result<(), TriangulationError> {
        let clock = Instant::now();
        self.triangulation.insert_threat(threat.position)?;
        let t_tri = clock.elapsed().as_secs_f64();
        self.field.insert(threat);
        self.timings.triangulation += t_tri;
        self.timings.threat_field += clock.elapsed().as_secs_f64() - t_tri;
        self.timings.total += clock.elapsed().as_secs_f64();
        Ok(())
    }

    /// Build the graph for these starts and targets and find every pair's optimal path.
    ///
    /// Searches run from the smaller side (one Dijkstra per target when there are no more targets
    /// than UAVs, else one per UAV), in parallel; results do not depend on the thread count.
    pub fn paths(&mut self, starts: &[Vec2], targets: &[Vec2]) -> PathSet {
        let clock = Instant::now();
        let (graph, field_s) = Graph::build_timed(&self.triangulation, &self.field, &self.params, starts, targets);
        self.timings.threat_field += field_s;
        self.timings.graph = clock.elapsed().as_secs_f64() - field_s;

        let clock = Instant::now();
        let paths = all_pairs(&graph, starts.len(), targets.len());
        self.timings.paths = clock.elapsed().as_secs_f64();
        let costs = Costs::from_paths(starts.len(), targets.len(), &paths);
        PathSet { graph, paths, costs }
    }
}

/// Every pair's optimal path, `N × M` row-major.
pub fn all_pairs(g: &Graph, n: usize, m: usize) -> Vec<Option<PairPath>> {
    let from_targets = m <= n;
    let (sources, goals): (Vec<u32>, Vec<u32>) = if from_targets {
        ((0..m).map(|j| g.target_node(j)).collect(), (0..n).map(|i| g.start_node(i)).collect())
    } else {
        ((0..n).map(|i| g.start_node(i)).collect(), (0..m).map(|j| g.target_node(j)).collect())
    };
    let per_source: Vec<Vec<Outcome>> = sources
        .par_iter()
        .map_init(Workspace::default, |ws, &s| search::dijkstra(g, ws, s, &goals))
        .collect();
    let mut out = vec![None; n * m];
    for (si, outcomes) in per_source.into_iter().enumerate() {
        for (gi, o) in outcomes.into_iter().enumerate() {
            let Outcome::Found(mut p) = o else { continue };
            let (i, j) = if from_targets {
                p.nodes.reverse();
                (gi, si)
            } else {
                (si, gi)
            };
            out[i * m + j] = Some(pair_path(g, &p.nodes, p.weight));
        }
    }
    out
}

/// A pair's path from its node sequence (start … target).
pub fn pair_path(g: &Graph, nodes: &[u32], weight: f64) -> PairPath {
    let threat = nodes.iter().map(|&n| g.mu_threat[n as usize]).sum();
    let length = nodes.windows(2).map(|w| g.positions[w[0] as usize].dist(g.positions[w[1] as usize])).sum();
    let waypoints = nodes[1..nodes.len() - 1].to_vec();
    debug_assert!(waypoints.iter().all(|&w| g.is_midpoint(w)));
    PairPath { waypoints, weight, threat, length }
}

/// The planning core of a scenario's t = 0 state: triangulation, field, graph, every pair's
/// optimal path and the costs (SPEC §2–§3). [`crate::decide::plan_mission`] goes on to the
/// assignment and the trajectories.
pub fn plan_paths(s: &Scenario) -> Result<(Planner, PathSet, Timings), TriangulationError> {
    let clock = Instant::now();
    let mut planner = Planner::for_scenario(s)?;
    let starts: Vec<Vec2> = s.uavs.iter().map(|u| u.position).collect();
    let targets: Vec<Vec2> = s.targets.iter().map(|t| t.position).collect();
    let paths = planner.paths(&starts, &targets);
    let mut timings = std::mem::take(&mut planner.timings);
    timings.total = clock.elapsed().as_secs_f64();
    Ok((planner, paths, timings))
}
