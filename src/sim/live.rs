//! The incremental event path: replanning every flying UAV after a pop-up threat without
//! rebuilding the waypoint graph (SPEC §6 replan, SPEC §3 graph).
//!
//! [`LiveGraph`] keeps, per triangulation edge, its two vertices as last seen, its eligibility and
//! the threat cost `J` at its midpoint; per triangle its vertices, its no-fly flag with the bound
//! of [`crate::field::Exceedance`] at its centroid, and the longest midpoint–midpoint edge inside
//! it. When a threat is inserted
//! ([`LiveGraph::update`]):
//! - an edge whose vertex pair is unchanged keeps its midpoint, so its new `J` is the old one plus
//!   the new threat's `s / d⁴` (Eq. 1 is a sum); only the edges of the insertion's cavity (new or
//!   flipped edges, which spade appends or rewrites in place) are evaluated afresh;
//! - triangles likewise, with the exact no-fly decision kept exact: a no-fly triangle stays no-fly
//!   (the direct sum of Eq. 1 only grows), and one that is not keeps an upper bound `U` of the
//!   direct sum at its centroid, so `U + s / d⁴` (rounded as the direct sum rounds) still bounds
//!   it; only when that exceeds the threshold is the centroid decided afresh.
//!
//! A replan ([`LiveGraph::replan`]) never materialises the graph. The SPEC §3 graph is implicit
//! in the triangulation: the neighbours of midpoint node `e` are the other eligible edges of the
//! non-no-fly triangles beside `e`, plus the goal target when `e` is an edge of a triangle holding
//! it. Eq. 2 weights are computed on the fly from the node `J`, `J_max` and `L_max`, with the same
//! floating-point expressions as [`crate::graph::Graph::build`], so renormalisation is free.
//! `J_max` (over eligible midpoints) and `L_max` (over the triangles' cached longest edges, the
//! start and target edges of this decision's UAVs and alive targets, and their direct edges) are
//! one linear scan each. Each UAV is then searched with goal-directed A* (heuristic
//! `beta · |p − goal| / L_max`, admissible and consistent as in [`crate::search::astar`]), in
//! parallel over UAVs, and its route built exactly as [`crate::plan::Planner::decide`] builds it
//! (waypoint headings, trajectory, quality).
//!
//! **Equivalence.** The graph searched is node for node and weight for weight the graph
//! `Graph::build` would make from the same triangulation; midpoint costs differ from a fresh
//! evaluation only by the order of the floating-point sum (and by the threat field's own
//! certified 1e-6 approximation), so routes equal a from-scratch decision unless two paths' weights
//! are within that tolerance (SPEC §2 allows this). No-fly flags are exactly those of a fresh
//! build (both are the direct sum's decision, see [`ThreatField::exceedance`]). Ties between exactly equal paths may be broken
//! differently (A* from the start against Dijkstra from the target).
//!
//! **Cost** per event, `n` threats, `E ≈ 3n` edges, `T ≈ 2n` triangles, `N` UAVs: `O(E + T)`
//! plain array work for the update and the two scans (no field evaluation but the cavity's),
//! plus `N` A* searches, each over the corridor the heuristic leaves open.
//!
//! **Measured** (release, 2 cores, generated 8 km × 6 km layouts, 10 targets; `benches/sim.rs`):
//! at 10k threats the update is ~1 ms and insertion ~4 ms, but the searches dominate: when the
//! threat term of Eq. 2 outweighs the length term, `beta · |p − goal| / L_max` prunes little and
//! one A* costs about one full Dijkstra (~6 ms at 10k threats, ~110 ms at 100k), so an event
//! with 100 UAVs takes ~0.6 s at 10k threats and ~11 s at 100k (update 17 ms, insertion 58 ms). Planned improvement: one Dijkstra per distinct kept target (from the target, stopping
//! when its UAVs' starts are settled; midpoint-only trees do not depend on the starts) when there
//! are fewer targets than UAVs, as `Planner::paths` does.

use crate::decide::{Agent, Route, build_route};
use crate::field::{Exceedance, ThreatField};
use crate::geom::Vec2;
use crate::graph::{Graph, GraphParams};
use crate::scenario::{Scenario, Threat};
use crate::triangulation::{NONE, Triangulation};
use rayon::prelude::*;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// The incremental state of the waypoint graph (see the module docs).
#[derive(Clone, Debug)]
pub struct LiveGraph {
    params: GraphParams,
    edge_verts: Vec<[u32; 2]>,
    edge_eligible: Vec<bool>,
    edge_mid: Vec<Vec2>,
    edge_j: Vec<f64>,
    tri_verts: Vec<[u32; 3]>,
    /// Per triangle, when not no-fly: an upper bound (<= threshold) of the direct sum of Eq. 1
    /// at its centroid (see [`crate::field::Exceedance`]); unused otherwise.
    tri_bound: Vec<f64>,
    tri_no_fly: Vec<bool>,
    /// Longest midpoint–midpoint edge inside each triangle (m; 0 if fewer than two eligible).
    tri_pair_max: Vec<f64>,
}

/// The routes of one incremental replan.
#[derive(Clone, Debug)]
pub struct LiveDecision {
    /// One route per agent that has one, in agent order.
    pub routes: Vec<Route>,
    /// Agents (scenario UAV indices) left without a route.
    pub unrouted: Vec<usize>,
    /// `J_max` of this decision.
    pub j_max: f64,
    /// `L_max` of this decision (m).
    pub l_max: f64,
}

fn centroid(tri: &Triangulation, t: usize) -> Vec2 {
    let [a, b, c] = tri.triangle_positions(t);
    Vec2::new((a.x + b.x + c.x) / 3.0, (a.y + b.y + c.y) / 3.0)
}

fn no_fly_threshold(params: &GraphParams) -> f64 {
    let r2 = params.no_fly_radius * params.no_fly_radius;
    1.0 / (r2 * r2)
}

impl LiveGraph {
    /// Seed from a graph built over `tri` (its midpoint and centroid costs are reused as they are).
    pub fn from_graph(tri: &Triangulation, params: GraphParams, g: &Graph) -> LiveGraph {
        let n_e = tri.num_edges();
        let mut live = LiveGraph {
            params,
            edge_verts: (0..n_e).map(|e| tri.edge(e).map(|v| v as u32)).collect(),
            edge_eligible: (0..n_e).map(|e| g.edge_node[e] != NONE).collect(),
            edge_mid: vec![Vec2::ZERO; n_e],
            edge_j: vec![0.0; n_e],
            tri_verts: (0..tri.num_triangles()).map(|t| tri.triangle(t).map(|v| v as u32)).collect(),
            tri_bound: if params.no_fly_radius > 0.0 {
                g.centroid_bound.clone()
            } else {
                vec![0.0; tri.num_triangles()]
            },
            tri_no_fly: g.no_fly.clone(),
            tri_pair_max: vec![0.0; tri.num_triangles()],
        };
        for e in 0..n_e {
            let n = g.edge_node[e];
            if n != NONE {
                live.edge_mid[e] = g.positions[n as usize];
                live.edge_j[e] = g.midpoint_j[n as usize];
            }
        }
        for t in 0..tri.num_triangles() {
            live.tri_pair_max[t] = live.pair_max(tri, t);
        }
        live
    }

    fn eligible(&self, tri: &Triangulation, e: usize) -> bool {
        let [u, v] = tri.edge(e);
        (!tri.is_threat_vertex(u) && !tri.is_threat_vertex(v))
            || 0.5 * tri.vertex(u).dist(tri.vertex(v)) >= self.params.safe_distance
    }

    fn pair_max(&self, tri: &Triangulation, t: usize) -> f64 {
        let es = tri.triangle_edges(t);
        let mut m = 0.0f64;
        for (i, j) in [(0, 1), (0, 2), (1, 2)] {
            if self.edge_eligible[es[i]] && self.edge_eligible[es[j]] {
                m = m.max(self.edge_mid[es[i]].dist(self.edge_mid[es[j]]));
            }
        }
        m
    }

    /// Bring the state up to date after `threat` was inserted into `tri` and `field`.
    pub fn update(&mut self, tri: &Triangulation, field: &ThreatField, threat: Threat) {
        let add = |p: Vec2| {
            let d2 = threat.position.dist2(p);
            threat.strength / (d2 * d2)
        };
        // Edges.
        let n_e = tri.num_edges();
        let old_e = self.edge_verts.len();
        self.edge_verts.resize(n_e, [u32::MAX; 2]);
        self.edge_eligible.resize(n_e, false);
        self.edge_mid.resize(n_e, Vec2::ZERO);
        self.edge_j.resize(n_e, 0.0);
        let mut fresh: Vec<usize> = Vec::new();
        for e in 0..n_e {
            let verts = tri.edge(e).map(|v| v as u32);
            if e < old_e && verts == self.edge_verts[e] {
                if self.edge_eligible[e] {
                    self.edge_j[e] += add(self.edge_mid[e]);
                }
            } else {
                self.edge_verts[e] = verts;
                self.edge_eligible[e] = self.eligible(tri, e);
                let [u, v] = tri.edge(e);
                self.edge_mid[e] = tri.vertex(u).midpoint(tri.vertex(v));
                if self.edge_eligible[e] {
                    fresh.push(e);
                }
            }
        }
        let points: Vec<Vec2> = fresh.iter().map(|&e| self.edge_mid[e]).collect();
        let mut js = vec![0.0; points.len()];
        field.costs(&points, &mut js);
        for (&e, &j) in fresh.iter().zip(&js) {
            self.edge_j[e] = j;
        }
        // Triangles.
        let n_t = tri.num_triangles();
        let old_t = self.tri_verts.len();
        self.tri_verts.resize(n_t, [u32::MAX; 3]);
        self.tri_bound.resize(n_t, 0.0);
        self.tri_no_fly.resize(n_t, false);
        self.tri_pair_max.resize(n_t, 0.0);
        let no_fly = self.params.no_fly_radius > 0.0;
        let threshold = no_fly_threshold(&self.params);
        let mut decide: Vec<usize> = Vec::new();
        for t in 0..n_t {
            let verts = tri.triangle(t).map(|v| v as u32);
            if t < old_t && verts == self.tri_verts[t] {
                // A no-fly triangle stays no-fly; otherwise the bound grows by the same term
                // (same rounding) as the direct sum, and is decided again only if it passes.
                if no_fly && !self.tri_no_fly[t] && threat.strength > 0.0 {
                    self.tri_bound[t] += add(centroid(tri, t));
                    if !(self.tri_bound[t] <= threshold) {
                        decide.push(t);
                    }
                }
            } else {
                self.tri_verts[t] = verts;
                self.tri_pair_max[t] = self.pair_max(tri, t);
                if no_fly {
                    decide.push(t);
                } else {
                    self.tri_no_fly[t] = false;
                }
            }
        }
        if no_fly {
            let points: Vec<Vec2> = decide.iter().map(|&t| centroid(tri, t)).collect();
            let mut decided = vec![Exceedance::default(); points.len()];
            field.exceedance_batch(&points, threshold, &mut decided);
            for (&t, d) in decide.iter().zip(&decided) {
                self.tri_bound[t] = d.bound;
                self.tri_no_fly[t] = d.exceeds;
            }
        }
    }

    /// Replan every agent to its kept target (`keep[k]`, a scenario target index, for agent `k`)
    /// among the alive `targets`, on the current state: the routes `Planner::decide` with
    /// `Targeting::Keep` would give (see the module docs).
    pub fn replan(
        &self,
        tri: &Triangulation,
        scenario: &Scenario,
        agents: &[Agent],
        targets: &[usize],
        keep: &[usize],
    ) -> LiveDecision {
        let starts: Vec<Vec<usize>> = agents.iter().map(|a| tri.locate(a.pose.position).triangles().to_vec()).collect();
        let goals: Vec<Vec<usize>> =
            targets.iter().map(|&j| tri.locate(scenario.targets[j].position).triangles().to_vec()).collect();
        let j_max = self
            .edge_j
            .iter()
            .zip(&self.edge_eligible)
            .filter(|(_, el)| **el)
            .map(|(&j, _)| j)
            .fold(0.0, f64::max);
        // L_max: triangle-internal edges, then start/target edges and direct start–target edges.
        let mut l_max = self
            .tri_pair_max
            .iter()
            .zip(&self.tri_no_fly)
            .filter(|(_, nf)| !**nf)
            .map(|(&l, _)| l)
            .fold(0.0, f64::max);
        let mut near = Vec::new();
        let positions = agents.iter().map(|a| a.pose.position).chain(targets.iter().map(|&j| scenario.targets[j].position));
        for (tris, p) in starts.iter().chain(goals.iter()).zip(positions) {
            self.eligible_of(tri, tris, &mut near);
            for &e in &near {
                l_max = l_max.max(self.edge_mid[e].dist(p));
            }
        }
        for (st, a) in starts.iter().zip(agents) {
            for (gt, &j) in goals.iter().zip(targets) {
                if st.iter().any(|t| gt.contains(t)) {
                    l_max = l_max.max(a.pose.position.dist(scenario.targets[j].position));
                }
            }
        }
        let ctx = Ctx { live: self, tri, j_max, l_max, alpha: self.params.weights.alpha, beta: self.params.weights.beta };
        let planned: Vec<Option<Route>> = agents
            .par_iter()
            .zip(starts.par_iter())
            .zip(keep.par_iter())
            .map_init(Search::default, |ws, ((agent, st), &target)| {
                let col = targets.iter().position(|&t| t == target)?;
                let goal_pos = scenario.targets[target].position;
                let mids = ctx.search(ws, agent.pose.position, st, goal_pos, &goals[col])?;
                Some(build_route(tri, &self.tri_no_fly, scenario, agent, target, &mids, st, &goals[col]))
            })
            .collect();
        let mut routes = Vec::with_capacity(agents.len());
        let mut unrouted = Vec::new();
        for (a, r) in agents.iter().zip(planned) {
            match r {
                Some(r) => routes.push(r),
                None => unrouted.push(a.uav),
            }
        }
        LiveDecision { routes, unrouted, j_max, l_max }
    }

    /// Eligible edges of the triangles `tris`, sorted and deduplicated.
    fn eligible_of(&self, tri: &Triangulation, tris: &[usize], near: &mut Vec<usize>) {
        near.clear();
        for &t in tris {
            near.extend(tri.triangle_edges(t).into_iter().filter(|&e| self.edge_eligible[e]));
        }
        near.sort_unstable();
        near.dedup();
    }
}

struct Ctx<'a> {
    live: &'a LiveGraph,
    tri: &'a Triangulation,
    j_max: f64,
    l_max: f64,
    alpha: f64,
    beta: f64,
}

#[derive(Clone, Copy, Debug)]
struct Entry {
    key: f64,
    dist: f64,
    node: u32,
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
    fn cmp(&self, o: &Self) -> Ordering {
        o.key.total_cmp(&self.key).then_with(|| o.node.cmp(&self.node))
    }
}

/// Reusable A* buffers (one per thread).
#[derive(Default)]
struct Search {
    dist: Vec<f64>,
    pred: Vec<u32>,
    touched: Vec<u32>,
    heap: BinaryHeap<Entry>,
    near: Vec<usize>,
}

const NO_PRED: u32 = u32::MAX;

impl Ctx<'_> {
    #[inline]
    fn mu(&self, e: usize) -> f64 {
        if self.j_max > 0.0 { self.live.edge_j[e] / self.j_max } else { 0.0 }
    }

    /// Eq. 2, the expressions of `Graph::build`.
    #[inline]
    fn weight(&self, mu_a: f64, mu_b: f64, len: f64) -> f64 {
        let threat = 0.5 * (mu_a + mu_b);
        let length = if self.l_max > 0.0 { len / self.l_max } else { 0.0 };
        self.alpha * threat + self.beta * length
    }

    /// A* from a start (in triangles `st`) to a goal (in triangles `gt`): the midpoint edges of
    /// the optimal path, or `None` if unreachable. Node ids: edges `0..E`, start `E`, goal `E + 1`.
    fn search(&self, ws: &mut Search, start: Vec2, st: &[usize], goal: Vec2, gt: &[usize]) -> Option<Vec<usize>> {
        if st.is_empty() || gt.is_empty() {
            return None;
        }
        let n_e = self.live.edge_j.len();
        let (s_node, g_node) = (n_e as u32, n_e as u32 + 1);
        let n = n_e + 2;
        if ws.dist.len() != n {
            ws.dist.clear();
            ws.dist.resize(n, f64::INFINITY);
            ws.pred.clear();
            ws.pred.resize(n, NO_PRED);
        } else {
            for &t in &ws.touched {
                ws.dist[t as usize] = f64::INFINITY;
                ws.pred[t as usize] = NO_PRED;
            }
        }
        ws.touched.clear();
        ws.heap.clear();
        let k = if self.l_max > 0.0 { self.beta / self.l_max } else { 0.0 } * (1.0 - 1e-12);
        let h = |p: Vec2| k * p.dist(goal);
        let pos = |node: u32| if node == s_node { start } else if node == g_node { goal } else { self.live.edge_mid[node as usize] };

        ws.dist[s_node as usize] = 0.0;
        ws.touched.push(s_node);
        ws.heap.push(Entry { key: h(start), dist: 0.0, node: s_node });
        let relax = |ws: &mut Search, from: u32, m: u32, w: f64, d: f64| {
            let nd = d + w;
            let slot = &mut ws.dist[m as usize];
            if nd < *slot {
                if !slot.is_finite() {
                    ws.touched.push(m);
                }
                *slot = nd;
                ws.pred[m as usize] = from;
                ws.heap.push(Entry { key: nd + h(pos(m)), dist: nd, node: m });
            }
        };
        let tri = self.tri;
        while let Some(Entry { dist, node, .. }) = ws.heap.pop() {
            if dist > ws.dist[node as usize] {
                continue;
            }
            if node == g_node {
                break;
            }
            if node == s_node {
                let mut near = std::mem::take(&mut ws.near);
                self.live.eligible_of(tri, st, &mut near);
                for &e in &near {
                    let w = self.weight(0.0, self.mu(e), self.live.edge_mid[e].dist(start));
                    relax(ws, s_node, e as u32, w, dist);
                }
                ws.near = near;
                if st.iter().any(|t| gt.contains(t)) {
                    relax(ws, s_node, g_node, self.weight(0.0, 0.0, start.dist(goal)), dist);
                }
                continue;
            }
            let e = node as usize;
            let (mu_e, p_e) = (self.mu(e), self.live.edge_mid[e]);
            let mut to_goal = false;
            for t in tri.edge_triangles(e) {
                if t == NONE {
                    continue;
                }
                let t = t as usize;
                to_goal |= gt.contains(&t);
                if self.live.tri_no_fly[t] {
                    continue;
                }
                for f in tri.triangle_edges(t) {
                    if f != e && self.live.edge_eligible[f] {
                        let w = self.weight(mu_e, self.mu(f), p_e.dist(self.live.edge_mid[f]));
                        relax(ws, node, f as u32, w, dist);
                    }
                }
            }
            if to_goal {
                relax(ws, node, g_node, self.weight(mu_e, 0.0, p_e.dist(goal)), dist);
            }
        }
        if !ws.dist[g_node as usize].is_finite() {
            return None;
        }
        let mut mids = Vec::new();
        let mut n = ws.pred[g_node as usize];
        while n != s_node {
            mids.push(n as usize);
            n = ws.pred[n as usize];
        }
        mids.reverse();
        Some(mids)
    }
}
