//! The JSON documents of FORMATS.md (`plan.json`, `sim.json`).
//!
//! Field names here are an interface other programs read: they may be added to, never renamed.

use crate::geo::{LatLon, Located, Projection};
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
    /// With a scenario origin: every vertex as `[lat, lon]` (degrees), in `vertices` order.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub vertices_lat_lon: Option<Vec<LatLon>>,
}

impl TriangulationDoc {
    /// From a triangulation and its graph's no-fly flags.
    pub fn new(tri: &Triangulation, graph: &Graph) -> Self {
        Self::with_no_fly(tri, &graph.no_fly)
    }

    /// From a triangulation and the no-fly flags of its triangles (e.g. a simulation's final
    /// state, which keeps the flags without a graph).
    pub fn with_no_fly(tri: &Triangulation, no_fly: &[bool]) -> Self {
        TriangulationDoc {
            vertices: tri.vertices().into_iter().map(<[f64; 2]>::from).collect(),
            threat_vertex: (0..tri.num_vertices()).map(|i| tri.is_threat_vertex(i)).collect(),
            triangles: tri.triangles().collect(),
            no_fly: no_fly.to_vec(),
            vertices_lat_lon: None,
        }
    }

    /// Adds `vertices_lat_lon` when there is a projection.
    pub fn locate(mut self, proj: Option<&Projection>) -> Self {
        self.vertices_lat_lon = proj.map(|p| self.vertices.iter().map(|&v| p.to_geo(v.into())).collect());
        self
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
    /// With a scenario origin: the position as `[lat, lon]` (degrees).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lat_lon: Option<LatLon>,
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
                    lat_lon: None,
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

    /// Adds every node's `lat_lon` when there is a projection.
    pub fn locate(mut self, proj: Option<&Projection>) -> Self {
        if let Some(p) = proj {
            for n in &mut self.nodes {
                n.lat_lon = Some(p.to_geo(n.position.into()));
            }
        }
        self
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

/// plan.json's `notes`: how the scenario was understood, then the routes' notes
/// ([`crate::decide::route_notes`]).
pub fn plan_notes(p: &crate::decide::MissionPlan) -> Vec<String> {
    let mut n = scenario_notes(&p.scenario);
    n.extend(crate::decide::route_notes(&p.scenario, &p.decision.routes, None));
    n
}

/// Serialise to pretty JSON bytes (the layout of [`super::pretty`]: arrays of scalars on one
/// line) with a trailing newline.
pub fn to_bytes<T: Serialize>(doc: &T) -> Vec<u8> {
    let mut v = Vec::new();
    doc.serialize(&mut serde_json::Serializer::with_formatter(&mut v, super::pretty::Pretty::default()))
        .expect("documents serialise");
    v.push(b'\n');
    v
}

/// `doc` as [`to_bytes`] formats it when it is the value of a member of a top-level object
/// (no trailing newline).
fn member_bytes<T: Serialize + ?Sized>(doc: &T) -> Vec<u8> {
    let mut v = Vec::new();
    doc.serialize(&mut serde_json::Serializer::with_formatter(&mut v, super::pretty::Pretty::nested(1)))
        .expect("documents serialise");
    v
}

/// plan.json: the bytes of [`to_bytes`] of [`PlanDoc::new`], with its members formatted in
/// parallel (at 20,000 threats the document is 24 MB; its graph, routes and pattern table are
/// the largest members).
pub fn plan_json(p: &crate::decide::MissionPlan) -> Vec<u8> {
    let slots = std::sync::Mutex::new(vec![Vec::new(); PLAN_JSON_PARTS]);
    plan_json_stream(p, &|k, bytes| slots.lock().unwrap_or_else(std::sync::PoisonError::into_inner)[k] = bytes);
    slots.into_inner().unwrap_or_else(std::sync::PoisonError::into_inner).concat()
}

/// The number of parts of [`plan_json_stream`].
pub const PLAN_JSON_PARTS: usize = 2 * PLAN_MEMBERS + 1;
/// plan.json's members.
const PLAN_MEMBERS: usize = 8;

/// [`plan_json`] in consecutive parts (the members and the text between them), as a stream:
/// `part(k, bytes)` receives part `k` (of [`PLAN_JSON_PARTS`]) as soon as it is formatted, from
/// whichever thread formatted it (the members are formatted in parallel, so parts arrive in any
/// order; the text between members comes first). A writer can so write the first members while
/// the last are still being formatted.
pub fn plan_json_stream(p: &crate::decide::MissionPlan, part: &(dyn Fn(usize, Vec<u8>) + Sync)) {
    use rayon::prelude::*;
    let doc = PlanDoc::new(p);
    // In PlanDoc's field order.
    let members: [(&str, &(dyn Fn() -> Vec<u8> + Sync)); PLAN_MEMBERS] = [
        ("scenario", &|| member_bytes(doc.scenario)),
        ("notes", &|| member_bytes(&doc.notes)),
        ("triangulation", &|| member_bytes(&doc.triangulation)),
        ("graph", &|| member_bytes(&doc.graph)),
        ("costs", &|| member_bytes(&doc.costs)),
        ("assignment", &|| member_bytes(&doc.assignment)),
        ("timings", &|| member_bytes(&doc.timings)),
        ("routes", &|| member_bytes(&doc.routes)),
    ];
    for (i, (name, _)) in members.iter().enumerate() {
        part(2 * i, format!("{}\n  \"{name}\": ", if i == 0 { "{" } else { "," }).into_bytes());
    }
    part(2 * PLAN_MEMBERS, b"\n}\n".to_vec());
    members.par_iter().enumerate().for_each(|(i, (_, make))| part(2 * i + 1, make()));
}

/// `timings` as in FORMATS.md.
pub type TimingsDoc = Timings;

/// `assignment`: one target id per UAV (`null`: reaches no target), the objective, its parts,
/// and the per-pattern table.
#[derive(Clone, Debug, Serialize)]
pub struct AssignmentDoc {
    /// Target id per UAV, scenario order.
    pub targets: Vec<Option<String>>,
    /// Eq. 3 at the optimum.
    pub objective: f64,
    /// Its parts: path costs, force, spread.
    pub parts: crate::assignment::ObjectiveParts,
    /// The solver that produced it.
    pub solver: String,
    /// Ids of UAVs that reach no target (left out of Eq. 3).
    pub unassigned: Vec<String>,
    /// The vehicle pattern of the optimum (sorted counts, descending).
    pub pattern: Vec<usize>,
    /// Per vehicle pattern, its best assignment (paper Fig. 9).
    pub patterns: Vec<PatternDoc>,
    /// Why `patterns` is empty, when it was not computed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub patterns_note: Option<String>,
    /// How many candidate patterns the table's time budget left out (listed in `patterns` as
    /// not computed, up to a limit); absent when the table is complete.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub patterns_missing: Option<u128>,
}

/// One row of the per-pattern table.
#[derive(Clone, Debug, Serialize)]
pub struct PatternDoc {
    /// Sorted counts, descending, e.g. `[4, 2]`.
    pub pattern: Vec<usize>,
    /// Target id per UAV; null when the row was not computed.
    pub targets: Option<Vec<Option<String>>>,
    /// Eq. 3 of that assignment; null when the row was not computed.
    pub objective: Option<f64>,
    /// Why the row was not computed (e.g. "time budget of 5 s exhausted"); absent when it was.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub not_computed: Option<String>,
}

/// One UAV's route (FORMATS.md `routes`).
#[derive(Clone, Debug, Serialize)]
pub struct RouteDoc<'a> {
    /// UAV id.
    pub uav: &'a str,
    /// Target id.
    pub target: &'a str,
    /// Waypoints: position, the Delaunay edge's endpoints, heading (and `lat_lon` of the
    /// position with a scenario origin).
    pub waypoints: Located<'a, crate::trajectory::Waypoint>,
    /// Trajectory pieces (and `lat_lon` of each piece's start with a scenario origin).
    pub trajectory: Located<'a, crate::trajectory::Piece>,
    /// Trajectory quality: length, Dubins-chain ratio, constructions used.
    pub quality: &'a crate::trajectory::Quality,
    /// Keep-out figures: length in no-fly triangles and outside the path corridor.
    pub keep_out: &'a crate::decide::KeepOut,
}

impl<'a> RouteDoc<'a> {
    /// The document of a route of scenario `s`.
    pub fn new(s: &'a Scenario, r: &'a crate::decide::Route) -> Self {
        let proj = s.origin.map(Projection::new);
        RouteDoc {
            uav: &s.uavs[r.uav].id,
            target: &s.targets[r.target].id,
            waypoints: Located::new(&r.waypoints, proj.as_ref(), |w| w.position),
            trajectory: Located::new(r.trajectory.pieces(), proj.as_ref(), |p| p.start),
            quality: &r.quality,
            keep_out: &r.keep_out,
        }
    }
}

/// Target ids of an assignment given as columns of a decision's target list.
fn ids(s: &Scenario, columns: &[usize], targets: &[Option<usize>]) -> Vec<Option<String>> {
    targets.iter().map(|t| t.map(|c| s.targets[columns[c]].id.clone())).collect()
}

/// The computed rows and the listed missing ones, merged in table order.
fn pattern_rows(
    s: &Scenario,
    d: &crate::decide::Decision,
    rows: &[crate::assignment::PatternBest],
    missing: Option<&crate::assignment::MissingPatterns>,
) -> Vec<PatternDoc> {
    let mut out: Vec<PatternDoc> = rows
        .iter()
        .map(|r| PatternDoc {
            pattern: r.pattern.clone(),
            targets: Some(ids(s, &d.targets, &r.targets)),
            objective: Some(r.objective),
            not_computed: None,
        })
        .collect();
    if let Some(m) = missing {
        out.extend(m.not_computed.iter().map(|pat| PatternDoc {
            pattern: pat.clone(),
            targets: None,
            objective: None,
            not_computed: Some(m.reason.clone()),
        }));
        out.sort_by(|a, b| crate::assignment::patterns::table_order(&a.pattern, &b.pattern));
    }
    out
}

impl AssignmentDoc {
    /// The assignment of a decision (with the pattern table of a t = 0 plan).
    pub fn new(
        s: &Scenario,
        d: &crate::decide::Decision,
        patterns: &Result<Vec<crate::assignment::PatternBest>, String>,
        missing: Option<&crate::assignment::MissingPatterns>,
        solver: crate::assignment::Solver,
    ) -> Option<Self> {
        let (_, a) = d.assignment.as_ref()?;
        let (rows, note) = match patterns {
            Ok(rows) => (rows.as_slice(), None),
            Err(why) => (&[][..], Some(why.clone())),
        };
        Some(AssignmentDoc {
            targets: ids(s, &d.targets, &a.targets),
            objective: a.objective,
            parts: a.parts,
            solver: solver.to_string(),
            unassigned: a.unassigned.iter().map(|&i| s.uavs[d.agents[i].uav].id.clone()).collect(),
            pattern: a.pattern.clone(),
            patterns: pattern_rows(s, d, rows, missing),
            patterns_note: note,
            patterns_missing: missing.map(|m| m.count),
        })
    }
}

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
    /// The optimal assignment and the per-pattern table.
    pub assignment: Option<AssignmentDoc>,
    /// Stage wall times (s).
    pub timings: Timings,
    /// One route per assigned UAV.
    pub routes: Vec<RouteDoc<'a>>,
}

impl<'a> PlanDoc<'a> {
    /// The document of a t = 0 plan (its large members made in parallel).
    pub fn new(p: &'a crate::decide::MissionPlan) -> Self {
        use rayon::prelude::*;
        let tri = &p.planner.triangulation;
        let d = &p.decision;
        let g = &d.paths.graph;
        let proj = p.scenario.origin.map(Projection::new);
        let ((triangulation, graph), (assignment, routes)) = rayon::join(
            || rayon::join(|| TriangulationDoc::new(tri, g).locate(proj.as_ref()), || GraphDoc::new(tri, g).locate(proj.as_ref())),
            || {
                rayon::join(
                    || AssignmentDoc::new(&p.scenario, d, &p.patterns, p.patterns_missing.as_ref(), p.solver),
                    || d.routes.par_iter().map(|r| RouteDoc::new(&p.scenario, r)).collect(),
                )
            },
        );
        PlanDoc {
            scenario: &p.scenario,
            notes: plan_notes(p),
            triangulation,
            graph,
            costs: CostsDoc::new(&d.paths.costs),
            assignment,
            timings: p.timings,
            routes,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::decide::{PlanOptions, plan_mission_with};

    #[test]
    fn plan_json_in_parallel_is_the_documents_bytes() {
        let geo = crate::scenario::load_file(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/geo/small.toml")))
            .expect("loads");
        let generated = crate::generate::generate(&crate::generate::GenerateParams { threats: 300, seed: 2, ..Default::default() })
            .expect("generates");
        for s in [crate::scenario::paper(), geo, generated] {
            let p = plan_mission_with(&s, &PlanOptions::default()).expect("plans");
            let (a, b) = (plan_json(&p), to_bytes(&PlanDoc::new(&p)));
            assert!(a == b, "{}: plan_json differs from to_bytes(PlanDoc)", s.name);
        }
    }
}
