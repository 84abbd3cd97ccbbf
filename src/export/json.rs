//! The JSON documents of FORMATS.md (`plan.json`, `sim.json`).
//!
//! Field names here are an interface other programs read: they may be added to, never renamed.

use crate::graph::{Graph, NodeKind};
use crate::plan::{Costs, Timings};
use crate::scenario::Scenario;
use crate::triangulation::Triangulation;
use serde::Serialize;

/// `triangulation`: vertices, counter-clockwise triangles, no-fly flags.
#[derive(Clone, Debug, Serialize)]
pub struct TriangulationDoc {
    /// Vertex positions (m): threats' distinct positions, then the region corners not already
    /// threat positions, then inserted (pop-up) vertices.
    pub vertices: Vec<[f64; 2]>,
    /// Which vertices carry a threat (false: a region corner).
    pub threat_vertex: Vec<bool>,
    /// Triangles as vertex indices, counter-clockwise.
    pub triangles: Vec<[usize; 3]>,
    /// One no-fly flag per triangle.
    pub no_fly: Vec<bool>,
}

impl TriangulationDoc {
    /// From a triangulation and its graph's no-fly flags.
    pub fn new(tri: &Triangulation, graph: &Graph) -> Self {
        TriangulationDoc {
            vertices: tri.vertices().into_iter().map(<[f64; 2]>::from).collect(),
            threat_vertex: (0..tri.num_vertices()).map(|i| tri.is_threat_vertex(i)).collect(),
            triangles: tri.triangles().collect(),
            no_fly: graph.no_fly.clone(),
        }
    }
}

/// One graph node.
#[derive(Clone, Debug, Serialize)]
pub struct NodeDoc {
    /// midpoint, start or target.
    pub kind: NodeKind,
    /// Position (m).
    pub position: [f64; 2],
    /// Normalised threat cost in [0, 1].
    pub mu_threat: f64,
    /// For a midpoint: the raw threat cost `J` (Eq. 1) and its Delaunay edge's vertex indices.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub j: Option<f64>,
    /// For a midpoint: the vertex indices of its Delaunay edge.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub edge: Option<[usize; 2]>,
    /// For a start or a target: the UAV's or target's index in scenario order.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub index: Option<usize>,
}

/// `graph`: nodes, edges `[from, to, weight]`, and the normalisers.
#[derive(Clone, Debug, Serialize)]
pub struct GraphDoc {
    /// Nodes: midpoints, then one start per UAV, then one per target.
    pub nodes: Vec<NodeDoc>,
    /// Edges `[from, to, weight]` (Eq. 2).
    pub edges: Vec<(u32, u32, f64)>,
    /// `J_max` over midpoint nodes.
    pub j_max: f64,
    /// `L_max`, the longest edge (m).
    pub l_max: f64,
}

impl GraphDoc {
    /// From a graph over `tri`.
    pub fn new(tri: &Triangulation, g: &Graph) -> Self {
        let n_mid = g.num_midpoints();
        let nodes = (0..g.num_nodes() as u32)
            .map(|n| {
                let k = g.kind(n);
                let i = n as usize;
                let mid = k == NodeKind::Midpoint;
                NodeDoc {
                    kind: k,
                    position: g.positions[i].into(),
                    mu_threat: g.mu_threat[i],
                    j: mid.then(|| g.midpoint_j[i]),
                    edge: mid.then(|| tri.edge(g.midpoint_edge(n))),
                    index: match k {
                        NodeKind::Midpoint => None,
                        NodeKind::Start => Some(i - n_mid),
                        NodeKind::Target => Some(i - n_mid - g.num_starts()),
                    },
                }
            })
            .collect();
        GraphDoc {
            nodes,
            edges: g.edges.iter().map(|e| (e.a, e.b, e.weight)).collect(),
            j_max: g.j_max,
            l_max: g.l_max,
        }
    }
}

/// `costs`: `N × M` matrices, rows = UAVs, columns = targets, `null` = unreachable.
#[derive(Clone, Debug, Serialize)]
pub struct CostsDoc {
    /// Raw threat cost (sum of node `mu_threat`).
    pub threat: Vec<Vec<Option<f64>>>,
    /// Raw length (m).
    pub length: Vec<Vec<Option<f64>>>,
    /// Normalised threat cost.
    pub mu_threat: Vec<Vec<Option<f64>>>,
    /// Normalised length cost.
    pub mu_length: Vec<Vec<Option<f64>>>,
}

impl CostsDoc {
    /// From per-pair costs.
    pub fn new(c: &Costs) -> Self {
        CostsDoc {
            threat: c.rows(&c.threat),
            length: c.rows(&c.length),
            mu_threat: c.rows(&c.mu_threat),
            mu_length: c.rows(&c.mu_length),
        }
    }
}

/// Notes on how the scenario was understood (e.g. assigned altitudes).
pub fn scenario_notes(s: &Scenario) -> Vec<String> {
    let mut notes = Vec::new();
    if s.altitudes_assigned {
        notes.push(format!(
            "no altitudes given: UAV i flies at {} m + {} m x i",
            crate::scenario::ALTITUDE_BASE,
            crate::scenario::ALTITUDE_STEP
        ));
    }
    notes
}

/// Serialise to pretty JSON bytes with a trailing newline.
pub fn to_bytes<T: Serialize>(doc: &T) -> Vec<u8> {
    let mut v = serde_json::to_vec_pretty(doc).expect("documents serialise");
    v.push(b'\n');
    v
}

/// `timings` as in FORMATS.md.
pub type TimingsDoc = Timings;

/// `plan.json`.
#[derive(Clone, Debug, Serialize)]
pub struct PlanDoc<'a> {
    /// The scenario as understood, defaults filled, headings in radians.
    pub scenario: &'a Scenario,
    /// How the scenario was understood, where not plain from it.
    pub notes: Vec<String>,
    /// The Delaunay triangulation.
    pub triangulation: TriangulationDoc,
    /// The waypoint graph.
    pub graph: GraphDoc,
    /// Per-pair costs.
    pub costs: CostsDoc,
    /// Stage wall times (s).
    pub timings: Timings,
}

impl<'a> PlanDoc<'a> {
    /// The document of a plan.
    pub fn new(p: &'a crate::plan::MissionPlan) -> Self {
        let tri = &p.planner.triangulation;
        let g = &p.paths.graph;
        PlanDoc {
            scenario: &p.scenario,
            notes: scenario_notes(&p.scenario),
            triangulation: TriangulationDoc::new(tri, g),
            graph: GraphDoc::new(tri, g),
            costs: CostsDoc::new(&p.paths.costs),
            timings: p.timings,
        }
    }
}
