//! Optimal paths in the waypoint graph (paper III.C, SPEC §3).
//!
//! A path from a UAV's start to a target minimises the sum of Eq. 2 weights over paths whose
//! inner nodes are midpoints only: it never passes through another UAV's start or another target.
//! Weights are non-negative, so Dijkstra's algorithm is exact; the graph is undirected with
//! symmetric weights, so one search from either end reaches every partner on the other side
//! ([`dijkstra`]). For one pair, [`astar`] is goal-directed with the admissible, consistent
//! heuristic `beta * |p - goal| / L_max`: every edge weighs at least `beta * len / L_max` and a
//! path is at least as long as the straight line.
//!
//! Written by hand rather than taken from a crate because the searches need the
//! inner-nodes-are-midpoints rule, early termination once every goal is settled, and reusable
//! buffers with no allocation per relaxation. `O((V + E) log V)` per search.

use crate::graph::Graph;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// Marks "no predecessor".
const NO_PRED: u32 = u32::MAX;

/// A label-setting search's heap entry: popped smallest `key` first, ties by node index (so the
/// order, and with it every search result, is deterministic). Shared with the simulation's
/// incremental searches.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Entry {
    /// Distance from the source.
    pub(crate) dist: f64,
    /// Priority (dist + heuristic); equal to `dist` for Dijkstra.
    pub(crate) key: f64,
    /// The node.
    pub(crate) node: u32,
}

impl PartialEq for Entry {
    fn eq(&self, o: &Self) -> bool {
        self.cmp(o) == Ordering::Equal
    }
}
impl Eq for Entry {}
impl PartialOrd for Entry {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Entry {
    /// Reversed, so that `BinaryHeap` pops the smallest key; ties by node index for determinism.
    fn cmp(&self, o: &Self) -> Ordering {
        o.key.total_cmp(&self.key).then_with(|| o.node.cmp(&self.node))
    }
}

/// A found path: node indices from the source to the goal, and its total Eq. 2 weight.
#[derive(Clone, Debug, PartialEq)]
pub struct Path {
    /// Nodes from the search's source to the goal, both included.
    pub nodes: Vec<u32>,
    /// Sum of edge weights.
    pub weight: f64,
}

/// The outcome of a search for one goal.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// The optimal path.
    Found(Path),
    /// No path through midpoints joins the two.
    Unreachable,
}

impl Outcome {
    /// The path, if found.
    pub fn path(&self) -> Option<&Path> {
        match self {
            Outcome::Found(p) => Some(p),
            Outcome::Unreachable => None,
        }
    }
}

/// Reusable search buffers (one per thread).
#[derive(Clone, Debug, Default)]
pub struct Workspace {
    dist: Vec<f64>,
    pred: Vec<u32>,
    touched: Vec<u32>,
    heap: BinaryHeap<Entry>,
    /// Per node: whether it is a goal not yet settled (all false between searches).
    goal: Vec<bool>,
}

impl Workspace {
    fn reset(&mut self, n: usize) {
        if self.dist.len() != n {
            self.dist.clear();
            self.dist.resize(n, f64::INFINITY);
            self.pred.clear();
            self.pred.resize(n, NO_PRED);
            self.goal.clear();
            self.goal.resize(n, false);
        } else {
            for &t in &self.touched {
                self.dist[t as usize] = f64::INFINITY;
                self.pred[t as usize] = NO_PRED;
            }
        }
        self.touched.clear();
        self.heap.clear();
    }

    fn path_to(&self, goal: u32) -> Outcome {
        let d = self.dist[goal as usize];
        if !d.is_finite() {
            return Outcome::Unreachable;
        }
        let mut nodes = vec![goal];
        let mut n = goal;
        while self.pred[n as usize] != NO_PRED {
            n = self.pred[n as usize];
            nodes.push(n);
        }
        nodes.reverse();
        Outcome::Found(Path { nodes, weight: d })
    }
}

/// Generic label-setting search; `h` is an admissible, consistent heuristic (0 for Dijkstra).
/// Stops once every goal is settled; with no goal at all, settles every node it reaches.
fn run(g: &Graph, ws: &mut Workspace, source: u32, goals: &[u32], h: impl Fn(u32) -> f64) {
    ws.reset(g.num_nodes());
    let mut remaining = 0;
    for &t in goals {
        if !ws.goal[t as usize] {
            ws.goal[t as usize] = true;
            remaining += 1;
        }
    }
    if remaining == 0 && !goals.is_empty() {
        return;
    }
    ws.dist[source as usize] = 0.0;
    ws.touched.push(source);
    ws.heap.push(Entry { dist: 0.0, key: h(source), node: source });
    while let Some(Entry { dist, node, .. }) = ws.heap.pop() {
        if dist > ws.dist[node as usize] {
            continue;
        }
        if ws.goal[node as usize] {
            ws.goal[node as usize] = false;
            remaining -= 1;
            if remaining == 0 {
                break;
            }
        }
        // Inner nodes are midpoints only: starts and targets other than the source are leaves.
        if node != source && !g.is_midpoint(node) {
            continue;
        }
        for &(m, w) in g.neighbours(node) {
            let nd = dist + w;
            let slot = &mut ws.dist[m as usize];
            if nd < *slot {
                if !slot.is_finite() {
                    ws.touched.push(m);
                }
                *slot = nd;
                ws.pred[m as usize] = node;
                g.prefetch_neighbours(m);
                ws.heap.push(Entry { dist: nd, key: nd + h(m), node: m });
            }
        }
    }
    for &t in goals {
        ws.goal[t as usize] = false;
    }
}

/// Dijkstra from `source` to every node of `goals`: one optimal path (or unreachable) per goal,
/// in the order of `goals`.
pub fn dijkstra(g: &Graph, ws: &mut Workspace, source: u32, goals: &[u32]) -> Vec<Outcome> {
    run(g, ws, source, goals, |_| 0.0);
    goals.iter().map(|&t| ws.path_to(t)).collect()
}

/// Marks, in a [`Tree`], a midpoint whose next node toward the source is the source itself.
pub const TO_SOURCE: u32 = u32::MAX - 1;

/// The shortest-path tree of a full Dijkstra from `source` over the midpoints (inner nodes
/// midpoints only, as every search here): per midpoint node, its distance from the source and
/// the next node toward it (a midpoint, [`TO_SOURCE`], or `u32::MAX` when unreachable).
#[derive(Clone, Debug, PartialEq)]
pub struct Tree {
    /// Per midpoint: distance from the source (∞ if unreachable).
    pub dist: Vec<f64>,
    /// Per midpoint: the next node toward the source.
    pub next: Vec<u32>,
}

/// A full Dijkstra from `source` (a start or a target node): its [`Tree`] over the midpoints.
/// The distances and the next nodes are those of [`dijkstra`] from the same source for every
/// midpoint that search settles (it is the same search, run to the end).
pub fn tree(g: &Graph, ws: &mut Workspace, source: u32) -> Tree {
    run(g, ws, source, &[], |_| 0.0);
    let n = g.num_midpoints();
    let next = ws.pred[..n].iter().map(|&p| if p == source { TO_SOURCE } else { p }).collect();
    Tree { dist: ws.dist[..n].to_vec(), next }
}

/// The optimal path from node `leaf` (a start or target node of `g`) to the source of `tree`
/// (a node of `g` at index `source`), as [`dijkstra`] from the source with `leaf` as a goal finds
/// it: the first strictly best of the leaf's arcs in the order the search relaxes them (the
/// direct arc from the source first, then the midpoints by distance and index). Nodes from the
/// leaf to the source.
pub fn path_from_tree(g: &Graph, tree: &Tree, source: u32, leaf: u32) -> Outcome {
    let mut best: Option<(f64, u32)> = None;
    let mut consider = |d: f64, via: u32| {
        if best.is_none_or(|(b, _)| d < b) {
            best = Some((d, via));
        }
    };
    let mut mids: Vec<(f64, u32, f64)> = Vec::new();
    for &(m, w) in g.neighbours(leaf) {
        if m == source {
            consider(0.0 + w, source);
        } else if g.is_midpoint(m) && tree.dist[m as usize].is_finite() {
            mids.push((tree.dist[m as usize], m, w));
        }
    }
    mids.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    for (d, m, w) in mids {
        consider(d + w, m);
    }
    let Some((weight, via)) = best else { return Outcome::Unreachable };
    let mut nodes = vec![leaf];
    let mut n = via;
    while n != source {
        nodes.push(n);
        n = match tree.next[n as usize] {
            TO_SOURCE => source,
            next => next,
        };
    }
    nodes.push(source);
    Outcome::Found(Path { nodes, weight })
}

/// A* from `source` to `goal` with the heuristic `beta * |p - goal| / L_max` (admissible and
/// consistent for Eq. 2 weights).
pub fn astar(g: &Graph, ws: &mut Workspace, source: u32, goal: u32, beta: f64) -> Outcome {
    let target = g.positions[goal as usize];
    let k = if g.l_max > 0.0 { beta / g.l_max } else { 0.0 };
    // Shrink the heuristic by a relative 1e-12 so rounding can never make it overestimate.
    let k = k * (1.0 - 1e-12);
    run(g, ws, source, &[goal], |n| k * g.positions[n as usize].dist(target));
    ws.path_to(goal)
}

/// Bellman–Ford over the same graph and rule (inner nodes midpoints only): the simple reference
/// the tests compare [`dijkstra`] with. `O(V E)`.
pub fn bellman_ford(g: &Graph, source: u32) -> Vec<f64> {
    let n = g.num_nodes();
    let mut dist = vec![f64::INFINITY; n];
    dist[source as usize] = 0.0;
    for _ in 0..n {
        let mut changed = false;
        for e in &g.edges {
            for (u, v) in [(e.a, e.b), (e.b, e.a)] {
                let du = dist[u as usize];
                if !du.is_finite() || (u != source && !g.is_midpoint(u)) {
                    continue;
                }
                if du + e.weight < dist[v as usize] {
                    dist[v as usize] = du + e.weight;
                    changed = true;
                }
            }
        }
        if !changed {
            break;
        }
    }
    dist
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Vec2;
    use crate::graph::GraphParams;
    use crate::plan::Planner;
    use crate::scenario::{Region, Threat, Weights};
    use proptest::prelude::*;
    use proptest::test_runner::{Config, RngSeed};

    fn pt() -> impl Strategy<Value = Vec2> {
        prop_oneof![
            4 => (0.0..1000.0f64, 0.0..1000.0f64).prop_map(|(x, y)| Vec2::new(x, y)),
            1 => (0..=4u32, 0..=4u32).prop_map(|(i, j)| Vec2::new(250.0 * i as f64, 250.0 * j as f64)),
        ]
    }

    prop_compose! {
        fn instance()(threats in prop::collection::vec(pt(), 0..25),
                      starts in prop::collection::vec(pt(), 1..4),
                      targets in prop::collection::vec(pt(), 1..4),
                      safe in prop_oneof![Just(0.0), 0.0..120.0f64],
                      no_fly in prop_oneof![Just(0.0), 0.0..200.0f64],
                      alpha in 0.0..1.0f64, beta in 0.0..1.0f64)
            -> (Vec<Vec2>, Vec<Vec2>, Vec<Vec2>, GraphParams) {
            (threats, starts, targets, GraphParams { weights: Weights { alpha, beta }, safe_distance: safe, no_fly_radius: no_fly })
        }
    }

    proptest! {
        #![proptest_config(Config { cases: 300, rng_seed: RngSeed::Fixed(11), failure_persistence: None, ..Config::default() })]

        /// Dijkstra (with early termination and the midpoints-only rule) equals Bellman–Ford;
        /// A* equals Dijkstra; paths run through midpoints only and their weights add up.
        #[test]
        fn dijkstra_equals_bellman_ford((threats, starts, targets, params) in instance()) {
            let region = Region { min: Vec2::new(0.0, 0.0), max: Vec2::new(1000.0, 1000.0) };
            let threats: Vec<Threat> = threats.into_iter().map(|position| Threat { position, strength: 1.0 }).collect();
            let mut planner = Planner::new(region, params, &threats).unwrap();
            let set = planner.paths(&starts, &targets);
            let g = &set.graph;
            let mut ws = Workspace::default();
            for j in 0..targets.len() {
                let reference = bellman_ford(g, g.target_node(j));
                let goals: Vec<u32> = (0..starts.len()).map(|i| g.start_node(i)).collect();
                let found = dijkstra(g, &mut ws, g.target_node(j), &goals);
                for (i, o) in found.iter().enumerate() {
                    let want = reference[g.start_node(i) as usize];
                    match o {
                        Outcome::Unreachable => prop_assert!(want.is_infinite()),
                        Outcome::Found(p) => {
                            prop_assert!((p.weight - want).abs() <= 1e-12 * want.max(1.0), "{} vs {}", p.weight, want);
                            prop_assert!(p.nodes[1..p.nodes.len() - 1].iter().all(|&n| g.is_midpoint(n)));
                            let sum: f64 = p.nodes.windows(2).map(|w| {
                                g.neighbours(w[0]).iter().find(|(m, _)| *m == w[1]).map(|&(_, w)| w).unwrap()
                            }).sum();
                            prop_assert!((sum - p.weight).abs() <= 1e-12 * p.weight.max(1.0));
                            let a = astar(g, &mut ws, g.start_node(i), g.target_node(j), params.weights.beta);
                            let aw = a.path().map(|p| p.weight).unwrap();
                            prop_assert!((aw - want).abs() <= 1e-12 * want.max(1.0), "A* {} vs {}", aw, want);
                            // The plan's pair path agrees.
                            let pp = set.path(i, j).unwrap();
                            prop_assert!((pp.weight - want).abs() <= 1e-12 * want.max(1.0));
                        }
                    }
                }
            }
        }

        /// A target's full tree gives every start the path the early-stopping Dijkstra from
        /// that target finds: the same nodes and the same weight, bit for bit.
        #[test]
        fn tree_paths_are_dijkstra_paths((threats, starts, targets, params) in instance()) {
            let region = Region { min: Vec2::new(0.0, 0.0), max: Vec2::new(1000.0, 1000.0) };
            let threats: Vec<Threat> = threats.into_iter().map(|position| Threat { position, strength: 1.0 }).collect();
            let mut planner = Planner::new(region, params, &threats).unwrap();
            let g = planner.paths(&starts, &targets).graph;
            let mut ws = Workspace::default();
            let goals: Vec<u32> = (0..starts.len()).map(|i| g.start_node(i)).collect();
            for j in 0..targets.len() {
                let t = tree(&g, &mut ws, g.target_node(j));
                let found = dijkstra(&g, &mut ws, g.target_node(j), &goals);
                for (i, o) in found.into_iter().enumerate() {
                    let mut want = o;
                    if let Outcome::Found(p) = &mut want {
                        p.nodes.reverse();
                    }
                    prop_assert_eq!(path_from_tree(&g, &t, g.target_node(j), g.start_node(i)), want);
                }
            }
        }
    }
}
