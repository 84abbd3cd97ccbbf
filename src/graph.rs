//! The weighted waypoint graph (paper III.B, SPEC §3).
//!
//! Nodes are laid out as `[midpoints | starts | targets]`:
//! - one **midpoint** node per *eligible* triangulation edge: an edge whose endpoints are both
//!   region corners, or whose half length is at least `safe_distance`;
//! - one **start** node per UAV and one **target** node per target, in scenario order.
//!
//! Node threat cost `mu_threat = J / J_max` (Eq. 1 normalised over the midpoint nodes); starts and
//! targets have 0. A triangle whose centroid has `J > 1 / no_fly_radius^4` is **no-fly** (decided
//! exactly, as the direct sum of Eq. 1 decides it: [`ThreatField::exceedance`]).
//! Edges: every pair of eligible midpoints of each triangle that is not no-fly; a start or target
//! to every eligible midpoint of each triangle containing it (no-fly or not); a start and a target
//! sharing a triangle to each other. Weights are Eq. 2:
//! `W = alpha (mu_h + mu_t) / 2 + beta len / L_max`, `L_max` the longest edge of the graph.
//!
//! Cost: `O(E)` for the structure plus one threat-field evaluation per midpoint and one threshold
//! decision per triangle centroid (the dominant terms at scale, done in parallel by
//! [`ThreatField::costs`] and [`ThreatField::exceedance_batch`]).
//! The adjacency is stored compressed (CSR) for the searches of [`crate::search`].

use crate::field::{Exceedance, ThreatField};
use crate::geom::Vec2;
use crate::scenario::{PlannerParams, Weights};
use crate::triangulation::{NONE, Triangulation};

/// What a graph node stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum NodeKind {
    /// The midpoint of an eligible triangulation edge: a candidate waypoint.
    Midpoint,
    /// A UAV's start position.
    Start,
    /// A target.
    Target,
}

/// An undirected graph edge.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Edge {
    /// One end (node index).
    pub a: u32,
    /// The other end (node index).
    pub b: u32,
    /// Euclidean length (m).
    pub length: f64,
    /// Eq. 2 weight (dimensionless).
    pub weight: f64,
}

/// The parameters of graph construction: SPEC §3's `safe_distance`, `no_fly_radius` and the gains.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GraphParams {
    /// Gains of Eq. 2.
    pub weights: Weights,
    /// Eligibility distance (m).
    pub safe_distance: f64,
    /// No-fly radius (m); 0 disables no-fly triangles.
    pub no_fly_radius: f64,
}

impl GraphParams {
    /// `1 / no_fly_radius^4`: a triangle whose centroid has a larger `J` is no-fly (SPEC §3).
    pub fn no_fly_threshold(&self) -> f64 {
        let r2 = self.no_fly_radius * self.no_fly_radius;
        1.0 / (r2 * r2)
    }

    /// From the scenario's tables.
    pub fn new(weights: Weights, planner: &PlannerParams) -> Self {
        GraphParams { weights, safe_distance: planner.safe_distance, no_fly_radius: planner.no_fly_radius }
    }
}

/// The waypoint graph over one triangulation, for one set of starts and targets.
#[derive(Clone, Debug)]
pub struct Graph {
    /// Node positions (m), `[midpoints | starts | targets]`.
    pub positions: Vec<Vec2>,
    /// Node threat costs `mu_threat` in [0, 1] (0 for starts and targets).
    pub mu_threat: Vec<f64>,
    /// Per midpoint node: the triangulation edge it is the midpoint of.
    pub midpoint_edge: Vec<u32>,
    /// Per midpoint node: the raw threat cost `J` (Eq. 1).
    pub midpoint_j: Vec<f64>,
    /// `J_max`: the largest `J` over midpoint nodes (0 if none).
    pub j_max: f64,
    /// Per triangulation edge: its midpoint node, or [`NONE`] if the edge is not eligible.
    pub edge_node: Vec<u32>,
    /// Per triangle: no-fly flag.
    pub no_fly: Vec<bool>,
    /// Per triangle: the bound of [`crate::field::Exceedance`] for `J` at the centroid against
    /// `1 / no_fly_radius^4`: an upper bound of the direct sum when the triangle is not no-fly, a
    /// lower bound above the threshold when it is (empty when no-fly triangles are disabled).
    pub centroid_bound: Vec<f64>,
    /// Per start: the triangles containing it (empty: outside the region, unreachable).
    pub start_triangles: Vec<Vec<usize>>,
    /// Per target: the triangles containing it.
    pub target_triangles: Vec<Vec<usize>>,
    /// All edges.
    pub edges: Vec<Edge>,
    /// `L_max`: the longest edge (m; 0 if no edges).
    pub l_max: f64,
    n_mid: usize,
    n_start: usize,
    n_target: usize,
    offsets: Vec<u32>,
    adjacency: Vec<(u32, f64)>,
}

/// What identifies the field's values of a graph: the triangulation's size (it only grows, by
/// insertions), the number of threats in the field, and the parameters that decide eligibility
/// and no-fly flags.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct FieldKey {
    vertices: usize,
    edges: usize,
    threats: usize,
    safe_distance: u64,
    no_fly_radius: u64,
}

impl FieldKey {
    pub(crate) fn of(tri: &Triangulation, field: &ThreatField, params: &GraphParams) -> FieldKey {
        FieldKey {
            vertices: tri.num_vertices(),
            edges: tri.num_edges(),
            threats: field.threats().len(),
            safe_distance: params.safe_distance.to_bits(),
            no_fly_radius: params.no_fly_radius.to_bits(),
        }
    }
}

/// The part of a graph that does not depend on its starts and targets: the threat-field values
/// (`J` at the eligible midpoints, the no-fly flags of the triangles with their bounds) and the
/// midpoint nodes with the edges between them. Kept by [`crate::plan::Planner`] between
/// decisions, so that a decision without a new threat (a reassignment after a strike or a loss)
/// neither evaluates the field nor lays out the midpoints again.
#[derive(Clone, Debug)]
pub struct FieldValues {
    key: FieldKey,
    midpoint_j: Vec<f64>,
    no_fly: Vec<bool>,
    centroid_bound: Vec<f64>,
    /// Midpoint positions in node order.
    midpoints: Vec<Vec2>,
    midpoint_edge: Vec<u32>,
    edge_node: Vec<u32>,
    /// The midpoint-to-midpoint edges, in graph order (their weights are the graph's own).
    midpoint_edges: Vec<Edge>,
}

impl FieldValues {
    /// Whether these are the values of `tri`, `field` and `params`: the same sizes and
    /// parameters. The triangulation and field only change by insertions, which change the
    /// sizes; [`crate::plan::Planner::insert_threat`] drops its values as well.
    pub fn fits(&self, tri: &Triangulation, field: &ThreatField, params: &GraphParams) -> bool {
        self.key == FieldKey::of(tri, field, params)
    }

    /// A copy, with room in the midpoints and their edges for `extra` more nodes and their
    /// edges (a graph's starts and targets).
    fn with_room(&self, extra: usize) -> FieldValues {
        fn copy<T: Copy>(v: &[T], room: usize) -> Vec<T> {
            let mut out = Vec::with_capacity(v.len() + room);
            out.extend_from_slice(v);
            out
        }
        FieldValues {
            key: self.key,
            midpoint_j: self.midpoint_j.clone(),
            no_fly: self.no_fly.clone(),
            centroid_bound: self.centroid_bound.clone(),
            midpoints: copy(&self.midpoints, extra),
            midpoint_edge: self.midpoint_edge.clone(),
            edge_node: self.edge_node.clone(),
            midpoint_edges: copy(&self.midpoint_edges, 8 * extra),
        }
    }
}

impl Edge {
    /// The edge `a`–`b` between nodes at `positions`, with its length and no weight yet (the
    /// weights wait for `L_max`).
    #[inline]
    fn unweighted(a: u32, b: u32, positions: &[Vec2]) -> Edge {
        Edge { a, b, length: positions[a as usize].dist(positions[b as usize]), weight: 0.0 }
    }
}

impl Graph {
    /// Build the graph of SPEC §3 over `tri`, with threat costs from `field`.
    pub fn build(
        tri: &Triangulation,
        field: &ThreatField,
        params: &GraphParams,
        starts: &[Vec2],
        targets: &[Vec2],
    ) -> Graph {
        Self::build_timed(tri, field, params, starts, targets).0
    }

    /// [`Graph::build`], also returning the wall time spent evaluating the threat field (s).
    pub fn build_timed(
        tri: &Triangulation,
        field: &ThreatField,
        params: &GraphParams,
        starts: &[Vec2],
        targets: &[Vec2],
    ) -> (Graph, f64) {
        Self::build_reusing(tri, field, params, starts, targets, None)
    }

    /// The field's values of this graph (midpoint costs, no-fly flags), which every graph of the
    /// same triangulation, field and parameters shares whatever its starts and targets.
    pub fn field_values(&self, tri: &Triangulation, field: &ThreatField, params: &GraphParams) -> FieldValues {
        // Midpoint-to-midpoint edges come first (see `build_reusing`).
        let n_mid = self.n_mid as u32;
        let mid_edges = self.edges.partition_point(|e| e.b < n_mid);
        FieldValues {
            key: FieldKey::of(tri, field, params),
            midpoint_j: self.midpoint_j.clone(),
            no_fly: self.no_fly.clone(),
            centroid_bound: self.centroid_bound.clone(),
            midpoints: self.positions[..self.n_mid].to_vec(),
            midpoint_edge: self.midpoint_edge.clone(),
            edge_node: self.edge_node.clone(),
            midpoint_edges: self.edges[..mid_edges].to_vec(),
        }
    }

    /// The part of a graph that does not depend on its starts and targets ([`FieldValues`]),
    /// with room left for `extra` more nodes and their edges; and the seconds spent in the field.
    fn midpoint_layout(tri: &Triangulation, field: &ThreatField, params: &GraphParams, extra: usize) -> (FieldValues, f64) {
        use rayon::prelude::*;
        // Eligible midpoints, in edge order.
        let n_edges = tri.num_edges();
        let mids: Vec<Option<Vec2>> = (0..n_edges)
            .into_par_iter()
            .with_min_len(4096)
            .map(|e| {
                let [u, v] = tri.edge(e);
                let (pu, pv) = (tri.vertex(u), tri.vertex(v));
                let eligible = (!tri.is_threat_vertex(u) && !tri.is_threat_vertex(v))
                    || 0.5 * pu.dist(pv) >= params.safe_distance;
                eligible.then(|| pu.midpoint(pv))
            })
            .collect();
        let mut edge_node = vec![NONE; n_edges];
        let mut in_edge_order = Vec::with_capacity(n_edges);
        let mut midpoint_edge = Vec::with_capacity(n_edges);
        for (e, m) in mids.iter().enumerate() {
            if let Some(m) = *m {
                in_edge_order.push(m);
                midpoint_edge.push(e as u32);
            }
        }
        drop(mids);
        let n_mid = in_edge_order.len();
        let n_tri = tri.num_triangles();

        // Two sides at once, each parallel inside: the midpoints' Hilbert order and threat costs,
        // and the centroids' no-fly decisions. The serial parts of either (the order's keys and
        // permutations, the centroids) then run beside the other's field evaluations instead of
        // leaving a core idle; every value is the same as one after the other.
        let clock = std::time::Instant::now();
        let ((order, midpoint_j, order_s), (no_fly, centroid_bound)) = rayon::join(
            || {
                // Midpoints numbered along a Hilbert curve, so that a search's frontier touches
                // nearby memory (the searches are bound by memory latency). `order[k]`: the k-th
                // midpoint's rank in edge order.
                let order = crate::geom::curve_order(&in_edge_order, crate::geom::hilbert_key);
                let order_s = clock.elapsed().as_secs_f64();
                // In edge order (the batch's order decides its groups, so its last bits).
                let mut j_edge = vec![0.0; n_mid];
                field.costs(&in_edge_order, &mut j_edge);
                let midpoint_j: Vec<f64> = order.iter().map(|&o| j_edge[o as usize]).collect();
                (order, midpoint_j, order_s)
            },
            || {
                if params.no_fly_radius > 0.0 {
                    let centroids: Vec<Vec2> = (0..n_tri).into_par_iter().with_min_len(4096).map(|t| tri.centroid(t)).collect();
                    // Only `J > threshold` matters here: a certified decision, exact (that of
                    // the direct sum), and much cheaper than the value to 1e-6.
                    let threshold = params.no_fly_threshold();
                    let mut decided = vec![Exceedance::default(); n_tri];
                    field.exceedance_batch(&centroids, threshold, &mut decided);
                    (decided.iter().map(|d| d.exceeds).collect(), decided.iter().map(|d| d.bound).collect())
                } else {
                    (vec![false; n_tri], Vec::new())
                }
            },
        );
        let mut positions = Vec::with_capacity(n_mid + extra);
        positions.extend(order.iter().map(|&k| in_edge_order[k as usize]));
        drop(in_edge_order);
        let midpoint_edge: Vec<u32> = order.iter().map(|&k| midpoint_edge[k as usize]).collect();
        for (k, &e) in midpoint_edge.iter().enumerate() {
            edge_node[e as usize] = k as u32;
        }
        // The field's share of this stage: both sides but the midpoints' order.
        let field_s = (clock.elapsed().as_secs_f64() - order_s).max(0.0);

        // Midpoint-to-midpoint edges: (a, b) with a < b, lengths now, weights once L_max is
        // known. Per triangle in order (a parallel collect keeps it).
        let positions_ref = &positions;
        let edge_node_ref = &edge_node;
        let no_fly_ref = &no_fly;
        let mut edges: Vec<Edge> = (0..n_tri)
            .into_par_iter()
            .with_min_len(4096)
            .flat_map_iter(|t| {
                let m = if no_fly_ref[t] { [NONE; 3] } else { tri.triangle_edges(t).map(|e| edge_node_ref[e]) };
                [(0, 1), (0, 2), (1, 2)]
                    .into_iter()
                    .filter(move |&(i, j)| m[i] != NONE && m[j] != NONE)
                    .map(move |(i, j)| Edge::unweighted(m[i].min(m[j]), m[i].max(m[j]), positions_ref))
            })
            .collect();
        edges.reserve(8 * extra);
        let key = FieldKey::of(tri, field, params);
        let values = FieldValues {
            key,
            midpoint_j,
            no_fly,
            centroid_bound,
            midpoints: positions,
            midpoint_edge,
            edge_node,
            midpoint_edges: edges,
        };
        (values, field_s)
    }

    /// [`Graph::build_timed`], taking the field's values from `known` when they belong to this
    /// triangulation, field and parameters ([`FieldValues::fits`]) instead of evaluating the
    /// field again: the same graph, bit for bit (the values are those of the same evaluation).
    pub fn build_reusing(
        tri: &Triangulation,
        field: &ThreatField,
        params: &GraphParams,
        starts: &[Vec2],
        targets: &[Vec2],
        known: Option<&FieldValues>,
    ) -> (Graph, f64) {
        let known = known.filter(|k| k.fits(tri, field, params));
        let mut field_s = 0.0;
        let extra = starts.len() + targets.len();
        let values = match known {
            Some(k) => k.with_room(extra),
            None => {
                let (values, seconds) = Self::midpoint_layout(tri, field, params, extra);
                field_s += seconds;
                values
            }
        };
        let FieldValues {
            midpoint_j,
            no_fly,
            centroid_bound,
            midpoints: mut positions,
            midpoint_edge,
            edge_node,
            midpoint_edges: mut edges,
            ..
        } = values;
        let n_mid = midpoint_edge.len();
        let j_max = midpoint_j.iter().copied().fold(0.0, f64::max);

        let mut mu_threat: Vec<f64> =
            midpoint_j.iter().map(|&j| if j_max > 0.0 { j / j_max } else { 0.0 }).collect();
        mu_threat.resize(n_mid + extra, 0.0);
        positions.extend_from_slice(starts);
        positions.extend_from_slice(targets);

        // Edges of the starts and targets: (a, b) with a < b, lengths now, weights once L_max
        // is known.
        let push = |edges: &mut Vec<Edge>, a: u32, b: u32, positions: &[Vec2]| edges.push(Edge::unweighted(a, b, positions));
        let locate = |p: Vec2| tri.locate(p).triangles().to_vec();
        let start_triangles: Vec<Vec<usize>> = starts.iter().map(|&p| locate(p)).collect();
        let target_triangles: Vec<Vec<usize>> = targets.iter().map(|&p| locate(p)).collect();
        let mut near: Vec<u32> = Vec::with_capacity(16);
        let eligible_of = |tris: &[usize], near: &mut Vec<u32>| {
            near.clear();
            for &t in tris {
                near.extend(tri.triangle_edges(t).iter().map(|&e| edge_node[e]).filter(|&n| n != NONE));
            }
            near.sort_unstable();
            near.dedup();
        };
        for (i, tris) in start_triangles.iter().chain(target_triangles.iter()).enumerate() {
            let node = (n_mid + i) as u32;
            eligible_of(tris, &mut near);
            if tris.is_empty() {
                // Outside the region (a start in flight): the boundary edges it faces (SPEC §3).
                let p = if i < starts.len() { starts[i] } else { targets[i - starts.len()] };
                near.extend(tri.boundary_edges_facing(p).into_iter().map(|e| edge_node[e]).filter(|&n| n != NONE));
            }
            for &m in &near {
                push(&mut edges, m, node, &positions);
            }
        }
        for (i, st) in start_triangles.iter().enumerate() {
            for (j, tt) in target_triangles.iter().enumerate() {
                if st.iter().any(|t| tt.contains(t)) {
                    let a = (n_mid + i) as u32;
                    let b = (n_mid + starts.len() + j) as u32;
                    push(&mut edges, a, b, &positions);
                }
            }
        }

        let l_max = edges.iter().map(|e| e.length).fold(0.0, f64::max);
        let Weights { alpha, beta } = params.weights;
        for e in &mut edges {
            let threat = 0.5 * (mu_threat[e.a as usize] + mu_threat[e.b as usize]);
            let length = if l_max > 0.0 { e.length / l_max } else { 0.0 };
            e.weight = alpha * threat + beta * length;
        }

        let (offsets, adjacency) = csr(positions.len(), &edges);
        let graph = Graph {
            positions,
            mu_threat,
            midpoint_edge,
            midpoint_j,
            j_max,
            edge_node,
            no_fly,
            centroid_bound,
            start_triangles,
            target_triangles,
            edges,
            l_max,
            n_mid,
            n_start: starts.len(),
            n_target: targets.len(),
            offsets,
            adjacency,
        };
        (graph, field_s)
    }

    /// Number of nodes.
    pub fn num_nodes(&self) -> usize {
        self.positions.len()
    }

    /// Number of midpoint nodes.
    pub fn num_midpoints(&self) -> usize {
        self.n_mid
    }

    /// Node index of start `i` (UAV `i`).
    pub fn start_node(&self, i: usize) -> u32 {
        debug_assert!(i < self.n_start);
        (self.n_mid + i) as u32
    }

    /// Node index of target `j`.
    pub fn target_node(&self, j: usize) -> u32 {
        debug_assert!(j < self.n_target);
        (self.n_mid + self.n_start + j) as u32
    }

    /// Number of start nodes.
    pub fn num_starts(&self) -> usize {
        self.n_start
    }

    /// Number of target nodes.
    pub fn num_targets(&self) -> usize {
        self.n_target
    }

    /// What node `n` stands for.
    pub fn kind(&self, n: u32) -> NodeKind {
        let n = n as usize;
        if n < self.n_mid {
            NodeKind::Midpoint
        } else if n < self.n_mid + self.n_start {
            NodeKind::Start
        } else {
            NodeKind::Target
        }
    }

    /// Whether node `n` is a midpoint (the only nodes a path may pass through).
    #[inline]
    pub fn is_midpoint(&self, n: u32) -> bool {
        (n as usize) < self.n_mid
    }

    /// Neighbours of `n` with the Eq. 2 weights of the edges to them.
    #[inline]
    pub fn neighbours(&self, n: u32) -> &[(u32, f64)] {
        let (a, b) = (self.offsets[n as usize] as usize, self.offsets[n as usize + 1] as usize);
        &self.adjacency[a..b]
    }

    /// Ask the CPU to start loading node `n`'s adjacency into cache: a search calls this when it
    /// puts `n` on its frontier, so that the adjacency is near by the time `n` is settled. A
    /// label-setting search settles nodes in order of distance, which scatters them over the
    /// node numbering however the nodes are ordered; without this, reading the adjacency of the
    /// node just settled was a cache miss most of the time (two thirds of a search's time at
    /// 1,000,000 threats). A hint only: no effect on any result.
    #[inline(always)]
    pub fn prefetch_neighbours(&self, n: u32) {
        if let (Some(&a), Some(&b)) = (self.offsets.get(n as usize), self.offsets.get(n as usize + 1)) {
            // Both ends: a list of a few 16-byte entries may straddle two cache lines.
            crate::geom::prefetch(self.adjacency.as_ptr().wrapping_add(a as usize));
            crate::geom::prefetch(self.adjacency.as_ptr().wrapping_add((b as usize).saturating_sub(1)));
        }
    }

    /// The triangulation edge of midpoint node `n`.
    pub fn midpoint_edge(&self, n: u32) -> usize {
        self.midpoint_edge[n as usize] as usize
    }
}

/// Compressed adjacency of an undirected edge list; neighbours in edge order.
fn csr(n: usize, edges: &[Edge]) -> (Vec<u32>, Vec<(u32, f64)>) {
    let mut offsets = vec![0u32; n + 1];
    for e in edges {
        offsets[e.a as usize + 1] += 1;
        offsets[e.b as usize + 1] += 1;
    }
    for i in 0..n {
        offsets[i + 1] += offsets[i];
    }
    let mut fill = offsets.clone();
    let mut adjacency = vec![(0u32, 0.0f64); 2 * edges.len()];
    for e in edges {
        adjacency[fill[e.a as usize] as usize] = (e.b, e.weight);
        fill[e.a as usize] += 1;
        adjacency[fill[e.b as usize] as usize] = (e.a, e.weight);
        fill[e.b as usize] += 1;
    }
    (offsets, adjacency)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{Region, Threat};

    fn region() -> Region {
        Region { min: Vec2::new(0.0, 0.0), max: Vec2::new(1000.0, 1000.0) }
    }

    fn params(safe: f64, no_fly: f64) -> GraphParams {
        GraphParams { weights: Weights { alpha: 0.5, beta: 0.5 }, safe_distance: safe, no_fly_radius: no_fly }
    }

    fn threat(x: f64, y: f64) -> Threat {
        Threat { position: Vec2::new(x, y), strength: 1.0 }
    }

    #[test]
    fn zero_threats_every_edge_is_eligible_and_costs_vanish() {
        let tri = Triangulation::new(&region(), &[]).unwrap();
        let field = ThreatField::new(&[]);
        let g = Graph::build(&tri, &field, &params(1e9, 100.0), &[Vec2::new(100.0, 500.0)], &[Vec2::new(900.0, 500.0)]);
        // Corner-to-corner edges are eligible whatever the safe distance.
        assert_eq!(g.num_midpoints(), 5);
        assert_eq!(g.j_max, 0.0);
        assert!(g.mu_threat.iter().all(|&m| m == 0.0));
        assert!(g.no_fly.iter().all(|&f| !f));
        // 2 triangles × 3 pairs, plus the start's and the target's 3 midpoints each (or 5 when on
        // the diagonal), plus no start–target edge unless they share a triangle.
        assert!(g.edges.len() >= 12);
        assert!(g.edges.iter().all(|e| e.weight >= 0.0 && e.weight <= 0.5 + 1e-12));
        assert!((g.l_max - g.edges.iter().map(|e| e.length).fold(0.0, f64::max)).abs() == 0.0);
    }

    #[test]
    fn eligibility_follows_safe_distance_and_no_fly_removes_triangle_edges() {
        let threats = [threat(500.0, 500.0)];
        let tri = Triangulation::new(&region(), &threats).unwrap();
        let field = ThreatField::new(&threats);
        // Threat-to-corner edges have half-length ~353.6 m.
        let g = Graph::build(&tri, &field, &params(400.0, 0.0), &[], &[]);
        assert_eq!(g.num_midpoints(), 4, "only the four region sides");
        let g = Graph::build(&tri, &field, &params(300.0, 0.0), &[], &[]);
        assert_eq!(g.num_midpoints(), 8);
        assert_eq!(g.edges.len(), 4 * 3);
        // Centroids are 333.3 m from the threat: a 340 m radius makes all four no-fly.
        let s = Vec2::new(500.0, 100.0);
        let g = Graph::build(&tri, &field, &params(300.0, 340.0), &[s], &[]);
        assert!(g.no_fly.iter().all(|&f| f));
        // No midpoint–midpoint edges; the start still reaches its triangle's three midpoints.
        assert_eq!(g.edges.len(), 3);
        assert!(g.edges.iter().all(|e| e.b == g.start_node(0)));
        let g = Graph::build(&tri, &field, &params(300.0, 330.0), &[], &[]);
        assert!(g.no_fly.iter().all(|&f| !f));
    }

    #[test]
    fn start_on_a_vertex_connects_to_every_triangle_around_it() {
        let threats = [threat(500.0, 500.0)];
        let tri = Triangulation::new(&region(), &threats).unwrap();
        let field = ThreatField::new(&threats);
        let g = Graph::build(&tri, &field, &params(0.0, 0.0), &[Vec2::new(500.0, 500.0)], &[Vec2::new(500.0, 0.0)]);
        assert_eq!(g.start_triangles[0].len(), 4);
        let from_start = g.neighbours(g.start_node(0)).len();
        // All 8 midpoints, plus the target (which lies on the south side, in a shared triangle).
        assert_eq!(from_start, 9);
        assert_eq!(g.target_triangles[0].len(), 1);
    }

    #[test]
    fn mu_threat_is_normalised_by_the_largest_midpoint_cost() {
        let threats = [threat(300.0, 300.0), threat(700.0, 650.0), threat(700.0, 650.0)];
        let tri = Triangulation::new(&region(), &threats).unwrap();
        let field = ThreatField::new(&threats);
        let g = Graph::build(&tri, &field, &params(0.0, 0.0), &[], &[]);
        let max = g.mu_threat.iter().copied().fold(0.0, f64::max);
        assert!((max - 1.0).abs() < 1e-15);
        for (k, &j) in g.midpoint_j.iter().enumerate() {
            let direct = crate::field::threat_cost_direct(&threats, g.positions[k]);
            assert!((j - direct).abs() <= 1e-6 * direct);
        }
    }
}
