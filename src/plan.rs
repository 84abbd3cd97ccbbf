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
    /// The field's values and midpoint layout of the last graph built ([`Graph::build_reusing`]),
    /// kept with `keep_trees`: the next decision on the same triangulation and field reuses them.
    /// Shared by the copies of a planner.
    field_values: Option<std::sync::Arc<crate::graph::FieldValues>>,
    /// Whether [`Planner::paths`] keeps the shortest-path trees of its targets, and the graph's
    /// field values and midpoint layout, for the next decision (false by default: a single plan
    /// has no next decision, and copying the layout would only cost memory). The simulation turns
    /// it on.
    pub keep_trees: bool,
    /// The kept trees ([`TargetTrees`]).
    target_trees: Option<std::sync::Arc<TargetTrees>>,
    /// The no-fly index of the last decision ([`Planner::no_fly_index`]), with the
    /// triangulation and field state it indexed.
    no_fly_index: crate::airspace::KeptNoFlyIndex<crate::graph::FieldKey>,
    /// The UAVs' corridor legs kept from one decision to the next ([`crate::decide::RouteMemos`];
    /// `None`: every construction starts afresh). Routes are the same either way. Shared by the
    /// copies of a planner.
    pub route_memos: Option<std::sync::Arc<crate::decide::RouteMemos>>,
}

/// Full shortest-path trees from target positions over the midpoints ([`search::tree`]), valid
/// for one weighting of the graph: the same triangulation, field and parameters (so the same
/// midpoints, arcs and threat terms) and the same `J_max` and `L_max`. Eq. 2 weights between
/// midpoints then do not depend on the starts, and a start's optimal path to a target is its best
/// arc into the target's tree ([`search::path_from_tree`]): the result of the early-stopping
/// search, bit for bit.
#[derive(Debug)]
struct TargetTrees {
    key: TreesKey,
    trees: Vec<(Vec2, std::sync::Arc<search::Tree>)>,
}

/// What the weights between midpoints depend on.
#[derive(Clone, Copy, Debug, PartialEq)]
struct TreesKey {
    field: crate::graph::FieldKey,
    j_max: u64,
    l_max: u64,
    alpha: u64,
    beta: u64,
}

impl Planner {
    /// Triangulate the known threats and build their field.
    pub fn new(region: Region, params: GraphParams, threats: &[Threat]) -> Result<Self, TriangulationError> {
        // Independent stages: spade's bulk load is sequential, so the field's (parallel) tree
        // build takes the other core meanwhile. Each stage reports its own wall time; `total`
        // is the wall time of both.
        let clock = Instant::now();
        let ((triangulation, t_tri), (field, t_field)) = rayon::join(
            || {
                let clock = Instant::now();
                (Triangulation::new(&region, threats), clock.elapsed().as_secs_f64())
            },
            || {
                let clock = Instant::now();
                (ThreatField::new(threats), clock.elapsed().as_secs_f64())
            },
        );
        let triangulation = triangulation?;
        let timings = Timings { triangulation: t_tri, threat_field: t_field, total: clock.elapsed().as_secs_f64(), ..Timings::default() };
        Ok(Planner { region, params, triangulation, field, timings, measure: true, field_values: None, keep_trees: false, target_trees: None, no_fly_index: Default::default(), route_memos: None })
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
        self.field_values = None;
        self.target_trees = None;
        self.no_fly_index.clear();
        self.timings.triangulation += t_tri;
        self.timings.threat_field += clock.elapsed().as_secs_f64() - t_tri;
        self.timings.total += clock.elapsed().as_secs_f64();
        Ok(())
    }

    /// Build the graph for these starts and targets and find every pair's optimal path. The
    /// field is evaluated, and the midpoint nodes with their edges laid out, once per
    /// triangulation and field state: a later call with no threat inserted in between reuses
    /// them and adds only the starts' and targets' edges (the same graph as building it afresh).
    ///
    /// Searches run from the smaller side (one Dijkstra per target when there are no more targets
    /// than UAVs, else one per UAV), in parallel; results do not depend on the thread count.
    pub fn paths(&mut self, starts: &[Vec2], targets: &[Vec2]) -> PathSet {
        let clock = Instant::now();
        let (graph, field_s) = Graph::build_reusing(
            &self.triangulation,
            &self.field,
            &self.params,
            starts,
            targets,
            self.field_values.as_deref(),
        );
        if self.keep_trees && !self.field_values.as_deref().is_some_and(|v| v.fits(&self.triangulation, &self.field, &self.params)) {
            self.field_values = Some(std::sync::Arc::new(graph.field_values(&self.triangulation, &self.field, &self.params)));
        }
        self.timings.threat_field += field_s;
        self.timings.graph = clock.elapsed().as_secs_f64() - field_s;

        let clock = Instant::now();
        let paths = if self.keep_trees && targets.len() <= starts.len() {
            self.pairs_from_trees(&graph, starts.len(), targets)
        } else {
            all_pairs(&graph, starts.len(), targets.len())
        };
        self.timings.paths = clock.elapsed().as_secs_f64();
        let costs = Costs::from_paths(starts.len(), targets.len(), &paths);
        PathSet { graph, paths, costs }
    }
}

impl Planner {
    /// Take the caches `later` (a later state of the same mission) kept between decisions where
    /// this planner has none: its field values and midpoint layout, its targets' trees and its
    /// no-fly index. Each is used only where its key matches the state it is asked in, so the
    /// decisions are the same with them or without them; a run resumed from an early state
    /// (before its first reassignment) then does not build them again (`sim::attrition`).
    pub(crate) fn share_caches_from(&mut self, later: &Planner) {
        if self.field_values.is_none() {
            self.field_values.clone_from(&later.field_values);
        }
        if self.target_trees.is_none() {
            self.target_trees.clone_from(&later.target_trees);
        }
        self.no_fly_index.share_from(&later.no_fly_index);
    }
}

impl Planner {
    /// The index of the no-fly triangles `no_fly` (the flags of a graph of this planner's current
    /// triangulation, field and parameters) in `region`: built once per such state and region,
    /// shared by the decisions that follow (a reassignment indexes nothing again).
    pub fn no_fly_index(&mut self, no_fly: &[bool], region: &Region) -> std::sync::Arc<crate::airspace::NoFlyIndex> {
        let state = crate::graph::FieldKey::of(&self.triangulation, &self.field, &self.params);
        self.no_fly_index.get(state, &self.triangulation, no_fly, region)
    }

    /// [`all_pairs`] through the targets' kept trees ([`TargetTrees`]): a target's tree is
    /// reused when the weighting is the one it was grown for, grown in full otherwise; the
    /// paths are those [`all_pairs`] finds.
    fn pairs_from_trees(&mut self, g: &Graph, n: usize, targets: &[Vec2]) -> Vec<Option<PairPath>> {
        let w = self.params.weights;
        let key = TreesKey {
            field: crate::graph::FieldKey::of(&self.triangulation, &self.field, &self.params),
            j_max: g.j_max.to_bits(),
            l_max: g.l_max.to_bits(),
            alpha: w.alpha.to_bits(),
            beta: w.beta.to_bits(),
        };
        let kept = self.target_trees.as_deref().filter(|t| t.key == key);
        let trees: Vec<std::sync::Arc<search::Tree>> = targets
            .par_iter()
            .enumerate()
            .map_init(Workspace::default, |ws, (j, p)| {
                match kept.and_then(|k| k.trees.iter().find(|(q, _)| q == p)) {
                    Some((_, t)) => t.clone(),
                    None => std::sync::Arc::new(search::tree(g, ws, g.target_node(j))),
                }
            })
            .collect();
        let m = targets.len();
        let out = (0..n * m)
            .into_par_iter()
            .map(|k| {
                let (i, j) = (k / m, k % m);
                match search::path_from_tree(g, &trees[j], g.target_node(j), g.start_node(i)) {
                    Outcome::Found(p) => Some(pair_path(g, &p.nodes, p.weight)),
                    Outcome::Unreachable => None,
                }
            })
            .collect();
        self.target_trees = Some(std::sync::Arc::new(TargetTrees { key, trees: targets.iter().copied().zip(trees).collect() }));
        out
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::{GenerateParams, generate};

    /// A planner that keeps its targets' trees (and its field values, midpoint layout and no-fly
    /// index) gives the graphs, indexes and path sets of a fresh planner, decision after
    /// decision, as the starts move and targets drop out; a threat inserted in between
    /// invalidates them all.
    #[test]
    fn kept_trees_and_field_values_give_the_paths_of_a_fresh_planner() {
        let s = generate(&GenerateParams { uavs: 8, targets: 3, threats: 300, seed: 4, ..GenerateParams::default() }).unwrap();
        let mut kept = Planner::for_scenario(&s).unwrap();
        kept.keep_trees = true;
        let mut starts: Vec<Vec2> = s.uavs.iter().map(|u| u.position).collect();
        let mut targets: Vec<Vec2> = s.targets.iter().map(|t| t.position).collect();
        for step in 0..6 {
            if step == 3 {
                let threat = Threat { position: Vec2::new(4100.0, 2900.0), strength: 1.0 };
                kept.insert_threat(threat).unwrap();
                assert!(kept.field_values.is_none() && kept.target_trees.is_none() && !kept.no_fly_index.is_kept());
            }
            let mut fresh = kept.clone();
            fresh.keep_trees = false;
            fresh.field_values = None;
            fresh.target_trees = None;
            let (a, b) = (kept.paths(&starts, &targets), fresh.paths(&starts, &targets));
            assert_eq!(a.paths, b.paths, "step {step}");
            assert_eq!(a.costs, b.costs);
            // The whole graph, bit for bit (Debug prints every f64 exactly), its layout reused.
            assert_eq!(format!("{:?}", a.graph), format!("{:?}", b.graph), "step {step}");
            // The no-fly index: kept while nothing is inserted, always that of the current flags.
            let index = kept.no_fly_index(&a.graph.no_fly, &s.region);
            let fresh_index = crate::airspace::NoFlyIndex::new(&kept.triangulation, &b.graph.no_fly, &s.region);
            assert_eq!(format!("{index:?}"), format!("{fresh_index:?}"), "step {step}");
            assert!(std::sync::Arc::ptr_eq(&index, &kept.no_fly_index(&a.graph.no_fly, &s.region)));
            assert!(kept.target_trees.is_some() && kept.field_values.is_some());
            // The UAVs fly a quarter of the way to the first target; one target falls.
            for p in &mut starts {
                *p = *p + (targets[0] - *p) * 0.25;
            }
            if step == 1 {
                targets.pop();
            }
            starts.pop();
        }
    }
}
