//! The incremental event path: replanning every flying UAV after a pop-up threat without
//! rebuilding the waypoint graph (SPEC §6 replan, SPEC §3 graph).
//!
//! # State
//!
//! [`LiveGraph`] keeps, per triangulation edge, its two vertices as last seen, its eligibility,
//! its midpoint and the threat cost `J` there; per triangle its vertices, centroid, `J` at the
//! centroid, no-fly flag and the longest midpoint–midpoint edge inside it. When a threat is
//! inserted ([`LiveGraph::update`]):
//! - every stored `J` gets the new threat's `s / d⁴` (Eq. 1 is a sum): one streaming pass, in
//!   parallel, no field evaluation;
//! - only the entries the insertion rewrote ([`Triangulation::changed`]: the triangles around the
//!   new vertex and their edges) are re-read; those whose vertices changed are evaluated afresh.
//!
//! # Searches: A* with reference potentials
//!
//! A replan never materialises the graph: the SPEC §3 graph is implicit in the triangulation
//! (the neighbours of midpoint `e` are the other eligible edges of the non-no-fly triangles beside
//! `e`, plus the goal when `e` is an edge of a triangle holding it), and Eq. 2 weights are
//! computed on the fly with the expressions of [`crate::graph::Graph::build`].
//!
//! Per target, a **reference**: the exact distances `D(v)` from the target to every midpoint, by
//! one full Dijkstra, on the state of some earlier moment `S` (built by [`LiveGraph::prepare`]
//! once per mission, or on demand). Each UAV is then searched by A* from its start to its target
//! with the potential `h(v) = c · D(v)`, which stays a valid (consistent) lower bound however many
//! threats are inserted after `S`:
//! - **Weights of old arcs only grow, up to the scale `c`.** Write Eq. 2 as
//!   `W = alpha·(J_a + J_b)/(2 J_max) + beta·len/L_max`. Inserting threats only adds to every
//!   `J` (old midpoints keep their position), so with `c = min(J_max(S)/J_max, L_max(S)/L_max)`,
//!   `W ≥ c · W_S` on every arc between two midpoints that existed at `S`. Such an arc lies in a
//!   triangle that existed at `S`: a triangle created later holds the inserted vertex and two of
//!   its spokes, which are newer edges. No-fly flags only switch on (centroid costs only grow)
//!   and eligibility only switches off, so old arcs can only disappear. Hence
//!   `c·D(u) ≤ c·(W_S(u,v) + D(v)) ≤ W(u,v) + c·D(v)` on every old arc.
//! - **Midpoints created after `S`** (the cavities of the insertions, a few dozen) get
//!   `h(w) = min over arcs (W(w, x) + h(x))` (a Dijkstra over those few nodes from their old
//!   neighbours and the goal), which makes every arc out of them consistent; the arcs into them
//!   from old nodes, and the arcs from old nodes into the goal, are then checked. If a check fails
//!   (a new node would be a shortcut), the reference is rebuilt on the current state, for that
//!   target only.
//!
//! A consistent potential with `h(goal) = 0` is a lower bound of the distance to the goal, so A*
//! returns a shortest path. It is shrunk by a relative 1e-9 against rounding, and the search
//! reopens nodes, so it stays exact even if rounding made it slightly inconsistent. Right after a
//! pop-up, `c ≈ 1` and the potentials are nearly exact away from the new threat: each A* settles
//! little more than its path and the detour region around the pop-up.
//!
//! Why not reuse the old shortest-path trees directly: every midpoint's `J` changes (the new
//! threat's `s/d⁴` is tiny far away but not zero), and `J_max`, `L_max` rescale the two terms
//! independently, so the order of paths can change anywhere (only the ratio
//! `beta·J_max / (alpha·L_max)` of the unnormalised form `(J_a+J_b)/2 + λ·len` matters, and it
//! changes with `J_max`); an old tree is not exact, but it is a lower bound, which is what A*
//! needs.
//!
//! # Equivalence
//!
//! The graph searched is node for node and weight for weight the graph `Graph::build` would make
//! from the same triangulation; midpoint costs differ from a fresh evaluation only by the order of
//! the floating-point sum (and by the threat field's own certified 1e-6 approximation), so routes
//! equal a from-scratch decision unless two paths' weights are within that tolerance (SPEC §2
//! allows this). Ties between exactly equal paths may be broken differently (A* from the start
//! against Dijkstra from the target).
//!
//! # Cost
//!
//! Per event, `n` threats, `E ≈ 3n` edges, `T ≈ 2n` triangles, `N` UAVs: `O(E + T)` streaming
//! array work (update, `J_max`, `L_max`), `O(k log k)` for the `k` midpoints created since the
//! references, and `N` A* searches over the nodes whose reduced cost is below the pop-up's
//! detour. `benches/sim.rs` prints the figures ([`crate::sim::bench`]).
//!
//! **Measured** (release, 2 shared cores, 300 m threat spacing, 10 targets, UAVs 30 % along):
//! at 100 000 threats and 100 UAVs an event takes ~0.3 ms insertion, ~2 ms update, ~30 ms
//! searches (about 400 nodes settled per A*; seeding the references costs ~0.8 s once per
//! mission) and ~400 ms route building ([`build_route`]: trajectory, quality and keep-out, ~8 ms
//! of CPU per route), against ~5.8 s from scratch; before, the A* searches alone took ~11 s.

use crate::decide::{Agent, Route, build_route, measure_route};
use crate::search::Entry;
use crate::field::{Exceedance, ThreatField};
use crate::geom::Vec2;
use crate::graph::{Graph, GraphParams};
use crate::scenario::{Scenario, Threat};
use crate::triangulation::{Changed, NONE, Triangulation};
use rayon::prelude::*;
use std::collections::BinaryHeap;
use std::time::Instant;

/// Relative shrink of the reference potentials, against rounding in their sums (the search
/// reopens nodes, so a tiny inconsistency costs time, never optimality).
const POTENTIAL_SHRINK: f64 = 1e-9;

/// The incremental state of the waypoint graph (see the module docs).
#[derive(Clone, Debug)]
pub struct LiveGraph {
    /// Whether [`LiveGraph::replan`] fills the routes' report figures (true by default; see
    /// [`crate::plan::Planner::measure`]).
    pub measure: bool,
    params: GraphParams,
    edge_verts: Vec<[u32; 2]>,
    edge_eligible: Vec<bool>,
    edge_mid: Vec<Vec2>,
    edge_j: Vec<f64>,
    /// Per edge: the update count when its entry was last rewritten (0: from the seed graph).
    edge_born: Vec<u32>,
    /// `(update count, edge)` of every rewrite, in order.
    born_log: Vec<(u32, u32)>,
    tri_verts: Vec<[u32; 3]>,
    tri_centroid: Vec<Vec2>,
    /// Per triangle, when not no-fly: an upper bound (<= threshold) of the direct sum of Eq. 1
    /// at its centroid (see [`crate::field::Exceedance`]); unused otherwise.
    tri_bound: Vec<f64>,
    tri_no_fly: Vec<bool>,
    /// Longest midpoint–midpoint edge inside each triangle (m; 0 if fewer than two eligible).
    tri_pair_max: Vec<f64>,
    /// Number of updates so far.
    stamp: u32,
    /// The no-fly index of the trajectories, with the update count it indexed: kept by the
    /// decisions until the next insertion.
    no_fly_index: crate::airspace::KeptNoFlyIndex<u32>,
    /// Triangles whose no-fly flag or vertices may have changed since the state `no_fly_index`
    /// keeps: the next index is that one patched ([`crate::airspace::NoFlyIndex::patched`]).
    no_fly_changed: Vec<usize>,
    /// Reference distances, one per target position.
    refs: Vec<Reference>,
    /// The UAVs' corridor legs, shared with the planner of the same simulation
    /// ([`crate::decide::RouteMemos`]).
    pub route_memos: Option<std::sync::Arc<crate::decide::RouteMemos>>,
}

/// A consistent potential toward one target, valid for the state at update count `stamp`: at
/// first the exact distances of a full Dijkstra, then repaired at each replan (see the module
/// docs). `h(e) = mult · raw[e]`.
#[derive(Clone, Debug)]
struct Reference {
    goal: Vec2,
    stamp: u32,
    j_max: f64,
    l_max: f64,
    mult: f64,
    /// Per edge index, infinite where the goal is unreachable.
    raw: Vec<f64>,
}

impl Reference {
    #[inline]
    fn h(&self, e: usize) -> f64 {
        match self.raw.get(e) {
            Some(&r) => self.mult * r,
            None => f64::INFINITY,
        }
    }
}

/// Stage figures of one replan.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ReplanStats {
    /// References built during the replan (a target seen first, or a zero scale).
    pub rebuilt: usize,
    /// Midpoints created since the references, over all targets searched.
    pub fresh_nodes: usize,
    /// Nodes whose potential the repairs lowered or set, over all targets searched.
    pub repaired: usize,
    /// Nodes settled by all A* searches together.
    pub settled: usize,
    /// Smallest potential scale `c` over the targets searched.
    pub min_scale: f64,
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
    /// Per routed agent: its scenario UAV index and the Eq. 2 weight of its path.
    pub weights: Vec<(usize, f64)>,
    /// Wall time of the searches, with the `J_max` and `L_max` scans and the potentials (s).
    pub searches_s: f64,
    /// Wall time of building the trajectories (waypoint headings, Eq. 6–9 segments) (s).
    pub trajectories_s: f64,
    /// Wall time of the routes' report figures (quality, keep-out) (s).
    pub figures_s: f64,
    /// Search figures.
    pub stats: ReplanStats,
}

/// Minimum length of a parallel chunk of the streaming passes.
const CHUNK: usize = 8192;

/// Least number of edges and of triangles a seeded live graph has room for beyond its own.
const ROOM: usize = 1024;

impl LiveGraph {
    /// Seed from a graph built over `tri` (its midpoint and centroid costs are reused as they are).
    pub fn from_graph(tri: &Triangulation, params: GraphParams, g: &Graph) -> LiveGraph {
        let n_e = tri.num_edges();
        let n_t = tri.num_triangles();
        let mut live = LiveGraph {
            measure: true,
            params,
            edge_verts: (0..n_e).map(|e| tri.edge(e).map(|v| v as u32)).collect(),
            edge_eligible: (0..n_e).map(|e| g.edge_node[e] != NONE).collect(),
            edge_mid: vec![Vec2::ZERO; n_e],
            edge_j: vec![0.0; n_e],
            edge_born: vec![0; n_e],
            born_log: Vec::new(),
            tri_verts: (0..n_t).map(|t| tri.triangle(t).map(|v| v as u32)).collect(),
            tri_centroid: (0..n_t).map(|t| tri.centroid(t)).collect(),
            tri_bound: if params.no_fly_radius > 0.0 { g.centroid_bound.clone() } else { vec![0.0; n_t] },
            tri_no_fly: g.no_fly.clone(),
            tri_pair_max: vec![0.0; n_t],
            stamp: 0,
            no_fly_index: Default::default(),
            no_fly_changed: Vec::new(),
            refs: Vec::new(),
            route_memos: None,
        };
        for e in 0..n_e {
            let n = g.edge_node[e];
            if n != NONE {
                live.edge_mid[e] = g.positions[n as usize];
                live.edge_j[e] = g.midpoint_j[n as usize];
            }
        }
        for t in 0..n_t {
            live.tri_pair_max[t] = live.pair_max(tri, t);
        }
        // Room for the edges and triangles of many insertions (each adds about three edges and
        // two triangles): the first pop-up of a mission then does not copy every array to grow
        // it (about 20 ms at 100,000 threats, on the event's clock).
        let (re, rt) = (ROOM.max(n_e / 64), ROOM.max(n_t / 64));
        live.edge_verts.reserve_exact(re);
        live.edge_eligible.reserve_exact(re);
        live.edge_mid.reserve_exact(re);
        live.edge_j.reserve_exact(re);
        live.edge_born.reserve_exact(re);
        live.tri_verts.reserve_exact(rt);
        live.tri_centroid.reserve_exact(rt);
        live.tri_bound.reserve_exact(rt);
        live.tri_no_fly.reserve_exact(rt);
        live.tri_pair_max.reserve_exact(rt);
        live
    }

    /// Build the reference distances of these target positions (once per mission; replans build
    /// missing ones on demand). One full Dijkstra per target, in parallel.
    pub fn prepare(&mut self, tri: &Triangulation, goals: &[Vec2]) {
        let mut todo: Vec<Vec2> = Vec::new();
        for &g in goals {
            if !self.refs.iter().any(|r| r.goal == g) && !todo.contains(&g) {
                todo.push(g);
            }
        }
        if todo.is_empty() {
            return;
        }
        let (j_max, l_max) = self.scales(tri, &[], &todo);
        let built: Vec<Reference> = todo.par_iter().map(|&g| self.reference(tri, g, j_max, l_max)).collect();
        self.refs.extend(built);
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
        self.stamp += 1;
        let stamp = self.stamp;
        let add = |p: Vec2| {
            let d2 = threat.position.dist2(p);
            threat.strength / (d2 * d2)
        };
        // Every stored cost gets the new term; rewritten entries are overwritten below.
        self.edge_j
            .par_iter_mut()
            .zip(self.edge_mid.par_iter())
            .zip(self.edge_eligible.par_iter())
            .with_min_len(CHUNK)
            .for_each(|((j, &m), &el)| {
                if el {
                    *j += add(m);
                }
            });
        let no_fly = self.params.no_fly_radius > 0.0;
        let threshold = self.params.no_fly_threshold();
        // No-fly decisions stay exact (they are the direct sum's, see `ThreatField::exceedance`):
        // a no-fly triangle stays no-fly (the direct sum only grows); one that is not keeps an
        // upper bound of the direct sum at its centroid, grown by the same term with the same
        // rounding, and is decided afresh only when that bound passes the threshold.
        let mut redecide: Vec<usize> = Vec::new();
        if no_fly && threat.strength > 0.0 {
            self.tri_bound
                .par_iter_mut()
                .zip(self.tri_no_fly.par_iter())
                .zip(self.tri_centroid.par_iter())
                .with_min_len(CHUNK)
                .for_each(|((b, &nf), &c)| {
                    if !nf {
                        *b += add(c);
                    }
                });
            let n_old = self.tri_bound.len();
            redecide.extend((0..n_old).filter(|&t| !self.tri_no_fly[t] && !(self.tri_bound[t] <= threshold)));
        }
        let (n_e, n_t) = (tri.num_edges(), tri.num_triangles());
        let (old_e, old_t) = (self.edge_verts.len(), self.tri_verts.len());
        self.edge_verts.resize(n_e, [u32::MAX; 2]);
        self.edge_eligible.resize(n_e, false);
        self.edge_mid.resize(n_e, Vec2::ZERO);
        self.edge_j.resize(n_e, 0.0);
        self.edge_born.resize(n_e, stamp);
        self.tri_verts.resize(n_t, [u32::MAX; 3]);
        self.tri_centroid.resize(n_t, Vec2::ZERO);
        self.tri_bound.resize(n_t, 0.0);
        self.tri_no_fly.resize(n_t, false);
        self.tri_pair_max.resize(n_t, 0.0);
        let (edges, tris): (Vec<usize>, Vec<usize>) = match tri.changed() {
            Changed::Some { triangles, edges } => {
                (edges.iter().map(|&e| e as usize).collect(), triangles.iter().map(|&t| t as usize).collect())
            }
            Changed::All => ((0..n_e).collect(), (0..n_t).collect()),
        };
        // Edges.
        let mut fresh: Vec<usize> = Vec::new();
        for e in edges {
            let verts = tri.edge(e).map(|v| v as u32);
            if e < old_e && verts == self.edge_verts[e] {
                // Same midpoint; only eligibility can change (a corner that became a threat).
                if self.edge_eligible[e] && !self.eligible(tri, e) {
                    self.edge_eligible[e] = false;
                    self.edge_born[e] = stamp;
                    self.born_log.push((stamp, e as u32));
                }
            } else {
                self.edge_verts[e] = verts;
                self.edge_eligible[e] = self.eligible(tri, e);
                let [u, v] = tri.edge(e);
                self.edge_mid[e] = tri.vertex(u).midpoint(tri.vertex(v));
                self.edge_born[e] = stamp;
                self.born_log.push((stamp, e as u32));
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
        let mut fresh_t: Vec<usize> = redecide;
        for t in tris {
            let verts = tri.triangle(t).map(|v| v as u32);
            if !(t < old_t && verts == self.tri_verts[t]) {
                self.no_fly_changed.push(t);
                self.tri_verts[t] = verts;
                self.tri_centroid[t] = tri.centroid(t);
                if no_fly {
                    fresh_t.push(t);
                } else {
                    self.tri_no_fly[t] = false;
                }
            }
            self.tri_pair_max[t] = self.pair_max(tri, t);
        }
        if no_fly {
            fresh_t.sort_unstable();
            fresh_t.dedup();
            let points: Vec<Vec2> = fresh_t.iter().map(|&t| self.tri_centroid[t]).collect();
            let mut decided = vec![Exceedance::default(); points.len()];
            field.exceedance_batch(&points, threshold, &mut decided);
            for (&t, d) in fresh_t.iter().zip(&decided) {
                self.tri_bound[t] = d.bound;
                self.tri_no_fly[t] = d.exceeds;
            }
            self.no_fly_changed.extend_from_slice(&fresh_t);
        }
    }

    /// `J_max` over eligible midpoints and `L_max` over the graph edges of this decision (the
    /// triangles' internal edges, the start and target edges, the direct start–target edges).
    fn scales(&self, tri: &Triangulation, starts: &[Vec2], goals: &[Vec2]) -> (f64, f64) {
        let j_max = self
            .edge_j
            .par_iter()
            .zip(self.edge_eligible.par_iter())
            .with_min_len(CHUNK)
            .map(|(&j, &el)| if el { j } else { 0.0 })
            .reduce(|| 0.0, f64::max);
        let mut l_max = self
            .tri_pair_max
            .par_iter()
            .zip(self.tri_no_fly.par_iter())
            .with_min_len(CHUNK)
            .map(|(&l, &nf)| if nf { 0.0 } else { l })
            .reduce(|| 0.0, f64::max);
        let mut near = Vec::new();
        let st: Vec<Vec<usize>> = starts.iter().map(|&p| tri.locate(p).triangles().to_vec()).collect();
        let gt: Vec<Vec<usize>> = goals.iter().map(|&p| tri.locate(p).triangles().to_vec()).collect();
        for (tris, &p) in st.iter().chain(gt.iter()).zip(starts.iter().chain(goals)) {
            self.eligible_of(tri, tris, &mut near);
            if tris.is_empty() {
                self.boundary_of(tri, p, &mut near);
            }
            for &e in &near {
                l_max = l_max.max(self.edge_mid[e].dist(p));
            }
        }
        for (s, &a) in st.iter().zip(starts) {
            for (g, &b) in gt.iter().zip(goals) {
                if s.iter().any(|t| g.contains(t)) {
                    l_max = l_max.max(a.dist(b));
                }
            }
        }
        (j_max, l_max)
    }

    /// A full Dijkstra from `goal` over the current state (weights with these `J_max`, `L_max`).
    fn reference(&self, tri: &Triangulation, goal: Vec2, j_max: f64, l_max: f64) -> Reference {
        let ctx = Ctx::new(self, tri, j_max, l_max);
        let n_e = self.edge_j.len();
        let mut dist = vec![f64::INFINITY; n_e];
        let gt = tri.locate(goal).triangles().to_vec();
        let mut heap = BinaryHeap::new();
        let mut near = Vec::new();
        self.eligible_of(tri, &gt, &mut near);
        for &e in &near {
            let w = ctx.weight(ctx.mu(e), 0.0, self.edge_mid[e].dist(goal));
            if w < dist[e] {
                dist[e] = w;
                heap.push(Entry { key: w, dist: w, node: e as u32 });
            }
        }
        while let Some(Entry { dist: d, node, .. }) = heap.pop() {
            let e = node as usize;
            if d > dist[e] {
                continue;
            }
            ctx.for_each_neighbour(e, |f, w| {
                let nd = d + w;
                if nd < dist[f] {
                    dist[f] = nd;
                    heap.push(Entry { key: nd, dist: nd, node: f as u32 });
                }
            });
        }
        Reference { goal, stamp: self.stamp, j_max, l_max, mult: 1.0 - POTENTIAL_SHRINK, raw: dist }
    }

    /// Replan every agent to its kept target (`keep[k]`, a scenario target index, for agent `k`)
    /// among the alive `targets`, on the current state: the routes `Planner::decide` with
    /// `Targeting::Keep` would give (see the module docs).
    pub fn replan(
        &mut self,
        tri: &Triangulation,
        scenario: &Scenario,
        agents: &[Agent],
        targets: &[usize],
        keep: &[usize],
    ) -> LiveDecision {
        let clock = Instant::now();
        let start_pos: Vec<Vec2> = agents.iter().map(|a| a.pose.position).collect();
        let goal_pos: Vec<Vec2> = targets.iter().map(|&j| scenario.targets[j].position).collect();
        let starts: Vec<Vec<usize>> = start_pos.iter().map(|&p| tri.locate(p).triangles().to_vec()).collect();
        let goals: Vec<Vec<usize>> = goal_pos.iter().map(|&p| tri.locate(p).triangles().to_vec()).collect();
        let (j_max, l_max) = self.scales(tri, &start_pos, &goal_pos);
        // Columns with at least one agent.
        let cols: Vec<Option<usize>> = keep.iter().map(|j| targets.iter().position(|t| t == j)).collect();
        let mut used: Vec<usize> = cols.iter().flatten().copied().collect();
        used.sort_unstable();
        used.dedup();

        // Potentials per used column: the reference (built if missing), repaired to this state.
        let mut stats = ReplanStats { min_scale: f64::INFINITY, ..ReplanStats::default() };
        let missing: Vec<Vec2> =
            used.iter().map(|&c| goal_pos[c]).filter(|g| !self.refs.iter().any(|r| r.goal == *g)).collect();
        if !missing.is_empty() {
            stats.rebuilt += missing.len();
            let built: Vec<Reference> = missing.par_iter().map(|&g| self.reference(tri, g, j_max, l_max)).collect();
            self.refs.extend(built);
        }
        let mut refs = std::mem::take(&mut self.refs);
        let ref_of: Vec<Option<usize>> =
            (0..targets.len()).map(|c| refs.iter().position(|r| r.goal == goal_pos[c])).collect();
        {
            let this = &*self;
            let ctx = Ctx::new(this, tri, j_max, l_max);
            let outcomes: Vec<Option<Repair>> = refs
                .par_iter_mut()
                .map(|r| {
                    let c = used.iter().copied().find(|&c| goal_pos[c] == r.goal)?;
                    match this.repair(&ctx, r, &goals[c]) {
                        Some(rep) => Some(rep),
                        None => {
                            *r = this.reference(tri, r.goal, j_max, l_max);
                            Some(Repair { rebuilt: true, scale: 1.0, ..Repair::default() })
                        }
                    }
                })
                .collect();
            for o in outcomes.iter().flatten() {
                stats.rebuilt += usize::from(o.rebuilt);
                stats.fresh_nodes += o.fresh;
                stats.repaired += o.repaired;
                stats.min_scale = stats.min_scale.min(o.scale);
            }
        }
        self.refs = refs;

        let ctx = Ctx::new(self, tri, j_max, l_max);
        let found: Vec<Option<(usize, Vec<usize>, f64, usize)>> = cols
            .par_iter()
            .zip(start_pos.par_iter())
            .zip(starts.par_iter())
            .map_init(Search::default, |ws, ((col, &start), st)| {
                let col = (*col)?;
                let pot = &self.refs[ref_of[col]?];
                let (mids, w, settled) = ctx.search(ws, pot, start, st, goal_pos[col], &goals[col])?;
                Some((col, mids, w, settled))
            })
            .collect();
        stats.settled = found.iter().flatten().map(|f| f.3).sum();
        let searches_s = clock.elapsed().as_secs_f64();

        // Trajectories first (the decision), then their report figures (quality, keep-out).
        let clock = Instant::now();
        let no_fly_index =
            self.no_fly_index.get_patched(self.stamp, tri, &self.tri_no_fly, &scenario.region, Some(&self.no_fly_changed));
        self.no_fly_changed.clear();
        let no_fly_index = &no_fly_index;
        let memos = self.route_memos.as_deref();
        let no_fly = &self.tri_no_fly;
        let mut planned: Vec<Option<(Route, f64)>> = agents
            .par_iter()
            .zip(starts.par_iter())
            .zip(found.par_iter())
            .map(|((agent, st), f)| {
                let (col, mids, w, _) = f.as_ref()?;
                Some((build_route(tri, no_fly, no_fly_index, memos, scenario, agent, targets[*col], mids, st, &goals[*col], false), *w))
            })
            .collect();
        let trajectories_s = clock.elapsed().as_secs_f64();
        let clock = Instant::now();
        let measure = self.measure;
        planned.par_iter_mut().zip(agents.par_iter()).zip(starts.par_iter()).zip(found.par_iter()).for_each(
            |(((r, agent), st), f)| {
                if let (true, Some((route, _)), Some((col, mids, _, _))) = (measure, r.as_mut(), f.as_ref()) {
                    measure_route(route, tri, no_fly, scenario, agent, mids, st, &goals[*col]);
                }
            },
        );
        let figures_s = clock.elapsed().as_secs_f64();
        let mut routes = Vec::with_capacity(agents.len());
        let mut weights = Vec::with_capacity(agents.len());
        let mut unrouted = Vec::new();
        for (a, r) in agents.iter().zip(planned) {
            match r {
                Some((r, w)) => {
                    weights.push((a.uav, w));
                    routes.push(r);
                }
                None => unrouted.push(a.uav),
            }
        }
        if stats.min_scale == f64::INFINITY {
            stats.min_scale = 1.0;
        }
        LiveDecision { routes, unrouted, j_max, l_max, weights, searches_s, trajectories_s, figures_s, stats }
    }

    /// Repair reference `rf` to the current state (see the module docs): rescale it, then one
    /// Dijkstra from the midpoints created since it was last valid (each valued by its arcs to
    /// old nodes and the goal) and from the goal, lowering the potential wherever that gives less,
    /// pruned where it does not. `None` if the scale is zero (the reference must be rebuilt).
    fn repair(&self, ctx: &Ctx<'_>, rf: &mut Reference, gt: &[usize]) -> Option<Repair> {
        let ratio = |then: f64, now: f64| {
            if then > 0.0 {
                if now > 0.0 { then / now } else { 0.0 }
            } else {
                f64::INFINITY
            }
        };
        let mut c = f64::INFINITY;
        if self.params.weights.alpha != 0.0 {
            c = c.min(ratio(rf.j_max, ctx.j_max));
        }
        if self.params.weights.beta != 0.0 {
            c = c.min(ratio(rf.l_max, ctx.l_max));
        }
        if !(c > 0.0) || !c.is_finite() {
            return None;
        }
        let mult = rf.mult * c * (1.0 - POTENTIAL_SHRINK);
        if !(mult > 0.0) {
            return None;
        }
        let goal = rf.goal;
        let stamp = rf.stamp;
        let is_fresh = |e: usize| self.edge_born[e] > stamp;
        // Midpoints created since the reference, still eligible.
        let from = self.born_log.partition_point(|&(s, _)| s <= stamp);
        let mut fresh: Vec<u32> =
            self.born_log[from..].iter().map(|&(_, e)| e).filter(|&e| self.edge_eligible[e as usize]).collect();
        fresh.sort_unstable();
        fresh.dedup();
        // Values set or lowered (exact, before the division by `mult`).
        let mut val: std::collections::HashMap<u32, f64> = std::collections::HashMap::with_capacity(4 * fresh.len() + 8);
        let old_h = |e: usize| match rf.raw.get(e) {
            Some(&r) => mult * r,
            None => f64::INFINITY,
        };
        let cur = |val: &std::collections::HashMap<u32, f64>, e: usize| match val.get(&(e as u32)) {
            Some(&v) => v,
            None if is_fresh(e) => f64::INFINITY,
            None => old_h(e),
        };
        let mut heap: BinaryHeap<Entry> = BinaryHeap::new();
        for &w in &fresh {
            let e = w as usize;
            let mut best = f64::INFINITY;
            ctx.for_each_neighbour(e, |f, wt| {
                if !is_fresh(f) {
                    best = best.min(wt + old_h(f));
                }
            });
            if ctx.touches_goal(e, gt) {
                best = best.min(ctx.weight(ctx.mu(e), 0.0, self.edge_mid[e].dist(goal)));
            }
            val.insert(w, best);
            if best.is_finite() {
                heap.push(Entry { key: best, dist: best, node: w });
            }
        }
        // The goal as a source: its arcs may be new.
        let mut near = Vec::new();
        self.eligible_of(ctx.tri, gt, &mut near);
        for &e in &near {
            let nd = ctx.weight(ctx.mu(e), 0.0, self.edge_mid[e].dist(goal));
            if nd < cur(&val, e) {
                val.insert(e as u32, nd);
                heap.push(Entry { key: nd, dist: nd, node: e as u32 });
            }
        }
        while let Some(Entry { dist: d, node, .. }) = heap.pop() {
            if d > cur(&val, node as usize) {
                continue;
            }
            ctx.for_each_neighbour(node as usize, |f, wt| {
                let nd = d + wt;
                if nd < cur(&val, f) {
                    val.insert(f as u32, nd);
                    heap.push(Entry { key: nd, dist: nd, node: f as u32 });
                }
            });
        }
        // Commit: the repaired potential is the reference of this state.
        let n_e = self.edge_j.len();
        if rf.raw.len() < n_e {
            rf.raw.resize(n_e, f64::INFINITY);
        }
        // Fresh nodes no value reached (no arcs): unreachable.
        for &w in &fresh {
            if !val.contains_key(&w) {
                rf.raw[w as usize] = f64::INFINITY;
            }
        }
        let repaired = val.len();
        for (&e, &v) in &val {
            rf.raw[e as usize] = v / mult;
        }
        rf.mult = mult;
        rf.stamp = self.stamp;
        rf.j_max = ctx.j_max;
        rf.l_max = ctx.l_max;
        Some(Repair { rebuilt: false, fresh: fresh.len(), repaired, scale: c })
    }

    /// The current no-fly flags, one per triangle of the triangulation last updated.
    pub fn no_fly(&self) -> &[bool] {
        &self.tri_no_fly
    }

    /// Eligible region-boundary edges whose outer side holds `p` (a start outside the region,
    /// SPEC §3), appended to `near`.
    fn boundary_of(&self, tri: &Triangulation, p: Vec2, near: &mut Vec<usize>) {
        near.extend(tri.boundary_edges_facing(p).into_iter().filter(|&e| self.edge_eligible[e]));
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

/// What one repair did.
#[derive(Clone, Copy, Debug, Default)]
struct Repair {
    rebuilt: bool,
    fresh: usize,
    repaired: usize,
    scale: f64,
}

struct Ctx<'a> {
    live: &'a LiveGraph,
    tri: &'a Triangulation,
    j_max: f64,
    l_max: f64,
    alpha: f64,
    beta: f64,
}


/// Reusable A* buffers (one per rayon job): sparse, as a search settles few nodes.
/// Hasher of node ids (graph indices, not attacker input): one multiply, its high half folded
/// into the low bits the table indexes by. SipHash cost more than the rest of a search's step.
#[derive(Default)]
struct NodeHasher(u64);

impl std::hash::Hasher for NodeHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(self.0.rotate_left(8) ^ u64::from(b));
        }
    }
    fn write_u32(&mut self, x: u32) {
        self.write_u64(u64::from(x));
    }
    fn write_u64(&mut self, x: u64) {
        let h = x.wrapping_mul(0x9e37_79b9_7f4a_7c15);
        self.0 = h ^ (h >> 32);
    }
}

/// Node-keyed map of a search.
type NodeMap<V> = std::collections::HashMap<u32, V, std::hash::BuildHasherDefault<NodeHasher>>;

#[derive(Default)]
struct Search {
    /// Node → (distance, predecessor).
    label: NodeMap<(f64, u32)>,
    heap: BinaryHeap<Entry>,
    near: Vec<usize>,
}

const NO_PRED: u32 = u32::MAX;

impl<'a> Ctx<'a> {
    fn new(live: &'a LiveGraph, tri: &'a Triangulation, j_max: f64, l_max: f64) -> Self {
        Ctx { live, tri, j_max, l_max, alpha: live.params.weights.alpha, beta: live.params.weights.beta }
    }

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

    /// The midpoint neighbours of midpoint `e` (through non-no-fly triangles) with arc weights.
    #[inline]
    fn for_each_neighbour(&self, e: usize, mut f: impl FnMut(usize, f64)) {
        let (mu_e, p_e) = (self.mu(e), self.live.edge_mid[e]);
        for t in self.tri.edge_triangles(e) {
            if t == NONE || self.live.tri_no_fly[t as usize] {
                continue;
            }
            for g in self.tri.triangle_edges(t as usize) {
                if g != e && self.live.edge_eligible[g] {
                    f(g, self.weight(mu_e, self.mu(g), p_e.dist(self.live.edge_mid[g])));
                }
            }
        }
    }

    /// Whether midpoint `e` is joined to the goal (an edge of a triangle holding it).
    #[inline]
    fn touches_goal(&self, e: usize, gt: &[usize]) -> bool {
        self.tri.edge_triangles(e).iter().any(|&t| t != NONE && gt.contains(&(t as usize)))
    }

    /// A* from a start (in triangles `st`) to the potential's goal (in triangles `gt`): the
    /// midpoint edges of the optimal path, its weight and the number of nodes settled, or `None`
    /// if unreachable. Node ids: edges `0..E`, start `E`, goal `E + 1`.
    fn search(
        &self,
        ws: &mut Search,
        pot: &Reference,
        start: Vec2,
        st: &[usize],
        goal: Vec2,
        gt: &[usize],
    ) -> Option<(Vec<usize>, f64, usize)> {
        debug_assert_eq!(goal, pot.goal);
        if gt.is_empty() {
            return None;
        }
        let n_e = self.live.edge_j.len();
        let (s_node, g_node) = (n_e as u32, n_e as u32 + 1);
        ws.label.clear();
        ws.heap.clear();
        let live = self.live;
        let h = |node: u32| if node == g_node || node == s_node { 0.0 } else { pot.h(node as usize) };

        ws.label.insert(s_node, (0.0, NO_PRED));
        ws.heap.push(Entry { key: 0.0, dist: 0.0, node: s_node });
        let relax = |ws: &mut Search, from: u32, m: u32, w: f64, d: f64| {
            let nd = d + w;
            let better = ws.label.get(&m).is_none_or(|l| nd < l.0);
            if better {
                let hm = h(m);
                if hm == f64::INFINITY {
                    return; // Cannot reach the goal.
                }
                ws.label.insert(m, (nd, from));
                ws.heap.push(Entry { key: nd + hm, dist: nd, node: m });
            }
        };
        let mut settled = 0;
        while let Some(Entry { dist, node, .. }) = ws.heap.pop() {
            if ws.label.get(&node).is_some_and(|l| dist > l.0) {
                continue;
            }
            settled += 1;
            if node == g_node {
                break;
            }
            if node == s_node {
                let mut near = std::mem::take(&mut ws.near);
                live.eligible_of(self.tri, st, &mut near);
                if st.is_empty() {
                    live.boundary_of(self.tri, start, &mut near);
                }
                for &e in &near {
                    let w = self.weight(0.0, self.mu(e), live.edge_mid[e].dist(start));
                    relax(ws, s_node, e as u32, w, dist);
                }
                ws.near = near;
                if st.iter().any(|t| gt.contains(t)) {
                    relax(ws, s_node, g_node, self.weight(0.0, 0.0, start.dist(goal)), dist);
                }
                continue;
            }
            let e = node as usize;
            self.for_each_neighbour(e, |f, w| relax(ws, node, f as u32, w, dist));
            if self.touches_goal(e, gt) {
                relax(ws, node, g_node, self.weight(self.mu(e), 0.0, live.edge_mid[e].dist(goal)), dist);
            }
        }
        let &(total, mut n) = ws.label.get(&g_node)?;
        let mut mids = Vec::new();
        while n != s_node {
            mids.push(n as usize);
            n = ws.label[&n].1;
        }
        mids.reverse();
        Some((mids, total, settled))
    }
}
