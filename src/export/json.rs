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

/// plan.json: the bytes of [`to_bytes`] of [`PlanDoc::new`], its [`PlanJson`] parts formatted
/// in parallel.
pub fn plan_json(p: &crate::decide::MissionPlan) -> Vec<u8> {
    use rayon::prelude::*;
    let doc = PlanJson::new(p);
    let parts: Vec<Vec<u8>> = (0..doc.len()).into_par_iter().map(|k| doc.part(k)).collect();
    parts.concat()
}

/// Graph nodes per part of [`PlanJson`] (about 140 bytes each).
const NODES_PER_PART: usize = 4096;
/// Graph edges per part of [`PlanJson`] (about 35 bytes each).
const EDGES_PER_PART: usize = 16384;
/// Routes per part of [`PlanJson`] (a route is some 100 kB at 20,000 threats).
const ROUTES_PER_PART: usize = 1;

/// plan.json cut into consecutive parts that can be formatted in parallel and written in order
/// as they come: the text between members, the small members whole, and the long arrays (the
/// graph's nodes and edges, the routes) in runs of elements. Concatenated, the parts are the
/// bytes of [`to_bytes`] of [`PlanDoc::new`]. At 20,000 threats the graph alone is half of the
/// 24 MB; formatted as one member it was the critical path, and nothing of it reached the disk
/// before all of it was formatted.
pub struct PlanJson<'a> {
    /// The document without the arrays below (left empty in it).
    doc: PlanDoc<'a>,
    nodes: Vec<NodeDoc>,
    edges: Vec<(u32, u32, f64)>,
    routes: Vec<RouteDoc<'a>>,
    parts: Vec<Part>,
}

/// One part of [`PlanJson`].
enum Part {
    /// Text known when the parts are cut (between members, the graph's shell).
    Text(Vec<u8>),
    /// A member of the document formatted whole.
    Member(Member),
    /// A run of the graph's nodes, edges, or of the routes.
    Nodes(std::ops::Range<usize>),
    Edges(std::ops::Range<usize>),
    Routes(std::ops::Range<usize>),
}

/// The members of [`PlanDoc`] formatted whole.
#[derive(Clone, Copy)]
enum Member {
    Scenario,
    Notes,
    Triangulation,
    Costs,
    Assignment,
    Timings,
}

impl<'a> PlanJson<'a> {
    /// The parts of `p`'s plan.json.
    pub fn new(p: &'a crate::decide::MissionPlan) -> Self {
        Self::with_runs(p, [NODES_PER_PART, EDGES_PER_PART, ROUTES_PER_PART])
    }

    /// The parts, with at most `runs` = (nodes, edges, routes) elements in an array's part.
    fn with_runs(p: &'a crate::decide::MissionPlan, runs: [usize; 3]) -> Self {
        let mut doc = PlanDoc::new(p);
        let nodes = std::mem::take(&mut doc.graph.nodes);
        let edges = std::mem::take(&mut doc.graph.edges);
        let routes = std::mem::take(&mut doc.routes);
        let mut parts = Vec::new();
        let text = |t: &[u8], parts: &mut Vec<Part>| parts.push(Part::Text(t.to_vec()));
        let member = |name: &str, first: bool| format!("{}\n  \"{name}\": ", if first { "{" } else { "," }).into_bytes();
        // In PlanDoc's field order.
        for (name, m) in [("scenario", Member::Scenario), ("notes", Member::Notes), ("triangulation", Member::Triangulation)] {
            text(&member(name, matches!(m, Member::Scenario)), &mut parts);
            parts.push(Part::Member(m));
        }
        // The graph's shell has its arrays empty: each `[]` is where its runs go.
        text(&member("graph", false), &mut parts);
        let shell = member_bytes(&doc.graph);
        let (n, e) = (hole(&shell, "nodes"), hole(&shell, "edges"));
        text(&shell[..n.start], &mut parts);
        parts.extend(runs_of(nodes.len(), runs[0]).map(Part::Nodes));
        text(&shell[n.end..e.start], &mut parts);
        parts.extend(runs_of(edges.len(), runs[1]).map(Part::Edges));
        text(&shell[e.end..], &mut parts);
        for (name, m) in [("costs", Member::Costs), ("assignment", Member::Assignment), ("timings", Member::Timings)] {
            text(&member(name, false), &mut parts);
            parts.push(Part::Member(m));
        }
        text(&member("routes", false), &mut parts);
        parts.extend(runs_of(routes.len(), runs[2]).map(Part::Routes));
        text(b"\n}\n", &mut parts);
        assert_eq!(parts.len(), Self::count_with_runs(p, runs), "PlanJson::count is the number of parts");
        PlanJson { doc, nodes, edges, routes, parts }
    }

    /// The number of parts [`PlanJson::new`] cuts `p`'s plan.json into, known before the
    /// document is made (so that a writer can wait for them while it is).
    pub fn count(p: &crate::decide::MissionPlan) -> usize {
        Self::count_with_runs(p, [NODES_PER_PART, EDGES_PER_PART, ROUTES_PER_PART])
    }

    fn count_with_runs(p: &crate::decide::MissionPlan, runs: [usize; 3]) -> usize {
        // Six members with the text before each; the graph's text, its shell's three pieces;
        // the routes' text; the end.
        const FIXED: usize = 2 * 6 + 1 + 3 + 1 + 1;
        let g = &p.decision.paths.graph;
        let lengths = [g.num_nodes(), g.edges.len(), p.decision.routes.len()];
        FIXED + (0..3).map(|i| runs_of(lengths[i], runs[i]).count()).sum::<usize>()
    }

    /// The number of parts.
    pub fn len(&self) -> usize {
        self.parts.len()
    }

    /// Whether there is no part (never: a document has text).
    pub fn is_empty(&self) -> bool {
        self.parts.is_empty()
    }

    /// The bytes of part `k` (formatted now; parts can be formatted in any order, on any thread).
    pub fn part(&self, k: usize) -> Vec<u8> {
        match &self.parts[k] {
            Part::Text(t) => t.clone(),
            Part::Member(m) => match m {
                Member::Scenario => member_bytes(self.doc.scenario),
                Member::Notes => member_bytes(&self.doc.notes),
                Member::Triangulation => triangulation_bytes(&self.doc.triangulation),
                Member::Costs => member_bytes(&self.doc.costs),
                Member::Assignment => match &self.doc.assignment {
                    Some(a) => assignment_bytes(a),
                    None => member_bytes(&self.doc.assignment),
                },
                Member::Timings => member_bytes(&self.doc.timings),
            },
            Part::Nodes(r) => lines_run(&self.nodes, r.clone(), 2),
            Part::Edges(r) => lines_run(&self.edges, r.clone(), 2),
            Part::Routes(r) => routes_run(&self.routes, r.clone()),
        }
    }
}

/// `0..len` in consecutive runs of at most `per` (one empty run when `len` is 0, so that an
/// empty array still has its part).
fn runs_of(len: usize, per: usize) -> impl Iterator<Item = std::ops::Range<usize>> {
    let per = per.max(1);
    (0..len.div_ceil(per).max(1)).map(move |i| i * per..((i + 1) * per).min(len))
}

/// Where the empty array of member `key` is in `shell`, the text of a document's shell (the
/// document with its long arrays left empty, to be written into it). The first `"key": []`:
/// a string value cannot hold it, since its quotes would be escaped.
fn hole(shell: &[u8], key: &str) -> std::ops::Range<usize> {
    let needle = format!("\"{key}\": []");
    let at = shell.windows(needle.len()).position(|w| w == needle.as_bytes()).expect("the shell has the member's empty array");
    let at = at + needle.len() - 2;
    at..at + 2
}

/// `shell` with the empty array of each member `keys[i]` replaced by what `fill(i, out)`
/// appends, in the order the members come in the shell.
fn splice(out: &mut Vec<u8>, shell: &[u8], keys: &[&str], mut fill: impl FnMut(usize, &mut Vec<u8>)) {
    let mut from = 0;
    for (i, key) in keys.iter().enumerate() {
        let h = hole(&shell[from..], key);
        out.extend_from_slice(&shell[from..from + h.start]);
        fill(i, out);
        from += h.end;
    }
    out.extend_from_slice(&shell[from..]);
}

/// The elements `run` of `items`, an array of containers (laid out one element per line)
/// that sits `depth` containers deep, as bytes that concatenate over consecutive runs to the
/// array's own: the first run opens it, each later one begins with the separator, the last
/// closes it.
fn array_run<T: Serialize>(items: &[T], run: std::ops::Range<usize>, depth: usize) -> Vec<u8> {
    let (first, last) = (run.start == 0, run.end == items.len());
    let mut v = Vec::new();
    items[run].serialize(&mut serde_json::Serializer::with_formatter(&mut v, super::pretty::Pretty::nested(depth)))
        .expect("documents serialise");
    if !(first && last) {
        // A run of a longer array is never empty, and its elements are on lines of their own.
        debug_assert!(v.starts_with(b"[\n"), "an array of containers");
    }
    if !first {
        v[0] = b',';
    }
    if !last {
        // The closing line: a line break, the indent, `]`.
        let close = v.iter().rposition(|&b| b == b'\n').expect("a run's closing line");
        v.truncate(close);
    }
    v
}

/// An element of the long arrays of plan.json (graph nodes and edges, triangulation vertices
/// and triangles, pattern rows) that writes its line itself: the bytes serde_json writes for it
/// in the layout of [`super::pretty`], without the cost of serde's generic path (at 20,000
/// threats the graph is half of plan.json's 24 MB and took 45 ms to format through serde;
/// written straight, a third of that). Tested against the serde path.
trait Line {
    /// Append this element's one-line form to `out`.
    fn line(&self, out: &mut Vec<u8>);
    /// About how many bytes [`Line::line`] appends (to size buffers).
    const BYTES: usize;
}

/// `v` as serde_json writes an f64: the shortest representation that reads back exactly, and
/// `null` for what JSON cannot hold.
fn push_f64(out: &mut Vec<u8>, v: f64) {
    if v.is_finite() {
        out.extend_from_slice(zmij::Buffer::new().format_finite(v).as_bytes());
    } else {
        out.extend_from_slice(b"null");
    }
}

fn push_uint(out: &mut Vec<u8>, v: u64) {
    out.extend_from_slice(itoa::Buffer::new().format(v).as_bytes());
}

/// `[a, b]`, an array of two numbers on its line.
fn push_pair(out: &mut Vec<u8>, a: f64, b: f64) {
    push_inline(out, &[a, b], |&x, out| push_f64(out, x));
}

impl Line for NodeDoc {
    const BYTES: usize = 150;
    fn line(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(match self.kind {
            NodeKind::Midpoint => b"{\"kind\": \"midpoint\", \"position\": ",
            NodeKind::Start => b"{\"kind\": \"start\", \"position\": ",
            NodeKind::Target => b"{\"kind\": \"target\", \"position\": ",
        });
        push_pair(out, self.position[0], self.position[1]);
        out.extend_from_slice(b", \"mu_threat\": ");
        push_f64(out, self.mu_threat);
        if let Some(j) = self.j {
            out.extend_from_slice(b", \"j\": ");
            push_f64(out, j);
        }
        if let Some(edge) = self.edge {
            out.extend_from_slice(b", \"edge\": ");
            push_inline(out, &edge, |&v, out| push_uint(out, v as u64));
        }
        if let Some(i) = self.index {
            out.extend_from_slice(b", \"index\": ");
            push_uint(out, i as u64);
        }
        end_located(out, self.lat_lon);
    }
}

impl Line for (u32, u32, f64) {
    const BYTES: usize = 40;
    fn line(&self, out: &mut Vec<u8>) {
        out.push(b'[');
        push_uint(out, self.0 as u64);
        out.extend_from_slice(b", ");
        push_uint(out, self.1 as u64);
        out.extend_from_slice(b", ");
        push_f64(out, self.2);
        out.push(b']');
    }
}

/// [`array_run`] for elements that write their own lines: the same bytes.
fn lines_run<T: Line>(items: &[T], run: std::ops::Range<usize>, depth: usize) -> Vec<u8> {
    let mut v = Vec::with_capacity(run.len() * (T::BYTES + 2 * depth + 4) + 16);
    push_lines(&mut v, items.len(), run, depth, |i, out| items[i].line(out));
    v
}

/// Append the elements `run` of an array of `len` containers that sits `depth` deep, each
/// written by `line(i, out)`, as [`array_run`] does.
fn push_lines(v: &mut Vec<u8>, len: usize, run: std::ops::Range<usize>, depth: usize, mut line: impl FnMut(usize, &mut Vec<u8>)) {
    if len == 0 {
        v.extend_from_slice(b"[]");
        return;
    }
    let (first, last) = (run.start == 0, run.end == len);
    v.push(if first { b'[' } else { b',' });
    for (k, i) in run.enumerate() {
        if k > 0 {
            v.push(b',');
        }
        push_break(v, depth + 1);
        line(i, v);
    }
    if last {
        push_break(v, depth);
        v.push(b']');
    }
}

/// A line break and the indent of `level`.
fn push_break(out: &mut Vec<u8>, level: usize) {
    out.push(b'\n');
    out.resize(out.len() + super::pretty::INDENT * level, b' ');
}

/// An element's line that may end with a `lat_lon` member (the items of [`Located`]).
trait LocatedLine {
    fn line_at(&self, out: &mut Vec<u8>, lat_lon: Option<LatLon>);
}

/// The end of an element's line: `, "lat_lon": [lat, lon]}`, or `}` without one.
fn end_located(out: &mut Vec<u8>, lat_lon: Option<LatLon>) {
    if let Some(ll) = lat_lon {
        out.extend_from_slice(b", \"lat_lon\": ");
        push_pair(out, ll.lat, ll.lon);
    }
    out.push(b'}');
}

impl LocatedLine for crate::trajectory::Waypoint {
    fn line_at(&self, out: &mut Vec<u8>, lat_lon: Option<LatLon>) {
        let pair = |out: &mut Vec<u8>, p: crate::geom::Vec2| push_pair(out, p.x, p.y);
        let two = |out: &mut Vec<u8>, ends: [crate::geom::Vec2; 2]| push_inline(out, &ends, |&p, out| pair(out, p));
        out.extend_from_slice(b"{\"position\": ");
        pair(out, self.position);
        out.extend_from_slice(b", \"edge\": ");
        two(out, self.edge);
        out.extend_from_slice(b", \"window\": ");
        two(out, self.window);
        out.extend_from_slice(b", \"midpoint\": ");
        pair(out, self.midpoint);
        out.extend_from_slice(b", \"heading\": ");
        push_f64(out, self.heading);
        end_located(out, lat_lon);
    }
}

impl LocatedLine for crate::trajectory::Piece {
    fn line_at(&self, out: &mut Vec<u8>, lat_lon: Option<LatLon>) {
        use std::io::Write as _;
        out.extend_from_slice(match self.kind() {
            crate::trajectory::PieceKind::Line => b"{\"kind\": \"line\", \"start\": ",
            crate::trajectory::PieceKind::Arc => b"{\"kind\": \"arc\", \"start\": ",
        });
        push_pair(out, self.start.x, self.start.y);
        out.extend_from_slice(b", \"heading\": ");
        push_f64(out, self.heading);
        out.extend_from_slice(b", \"length\": ");
        push_f64(out, self.length);
        out.extend_from_slice(b", \"curvature\": ");
        push_f64(out, self.curvature);
        // The names of constructions are plain ASCII: nothing to escape.
        let _ = write!(out, ", \"construction\": \"{}\"", self.construction);
        end_located(out, lat_lon);
    }
}

impl Line for [f64; 2] {
    const BYTES: usize = 40;
    fn line(&self, out: &mut Vec<u8>) {
        push_pair(out, self[0], self[1]);
    }
}

impl Line for LatLon {
    const BYTES: usize = 40;
    fn line(&self, out: &mut Vec<u8>) {
        push_pair(out, self.lat, self.lon);
    }
}

impl Line for [usize; 3] {
    const BYTES: usize = 20;
    fn line(&self, out: &mut Vec<u8>) {
        push_inline(out, self, |&v, out| push_uint(out, v as u64));
    }
}

/// An array of scalars, on one line: `[a, b, c]`.
fn push_inline<T>(out: &mut Vec<u8>, items: &[T], mut scalar: impl FnMut(&T, &mut Vec<u8>)) {
    out.push(b'[');
    for (i, x) in items.iter().enumerate() {
        if i > 0 {
            out.extend_from_slice(b", ");
        }
        scalar(x, out);
    }
    out.push(b']');
}

fn push_bool(out: &mut Vec<u8>, b: bool) {
    out.extend_from_slice(if b { b"true" } else { b"false" });
}

/// A string as serde_json writes it (quoted, escaped).
fn push_str(out: &mut Vec<u8>, s: &str) {
    serde_json::to_writer(&mut *out, s).expect("a string serialises");
}

/// The member `triangulation` (1 deep) in the bytes serde writes for it: its shell through
/// serde, its arrays written straight.
fn triangulation_bytes(t: &TriangulationDoc) -> Vec<u8> {
    let shell = member_bytes(&TriangulationDoc {
        vertices: Vec::new(),
        threat_vertex: Vec::new(),
        triangles: Vec::new(),
        no_fly: Vec::new(),
        vertices_lat_lon: t.vertices_lat_lon.as_ref().map(|_| Vec::new()),
    });
    let mut out = Vec::with_capacity(shell.len() + 50 * t.vertices.len() + 30 * t.triangles.len());
    let located = t.vertices_lat_lon.as_deref().unwrap_or(&[]);
    let keys: &[&str] = if t.vertices_lat_lon.is_some() {
        &["vertices", "threat_vertex", "triangles", "no_fly", "vertices_lat_lon"]
    } else {
        &["vertices", "threat_vertex", "triangles", "no_fly"]
    };
    splice(&mut out, &shell, keys, |i, out| match i {
        0 => push_lines(out, t.vertices.len(), 0..t.vertices.len(), 2, |k, out| t.vertices[k].line(out)),
        1 => push_inline(out, &t.threat_vertex, |&b, out| push_bool(out, b)),
        2 => push_lines(out, t.triangles.len(), 0..t.triangles.len(), 2, |k, out| t.triangles[k].line(out)),
        3 => push_inline(out, &t.no_fly, |&b, out| push_bool(out, b)),
        _ => push_lines(out, located.len(), 0..located.len(), 2, |k, out| located[k].line(out)),
    });
    out
}

impl Line for PatternDoc {
    const BYTES: usize = 120;
    fn line(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(b"{\"pattern\": ");
        push_inline(out, &self.pattern, |&c, out| push_uint(out, c as u64));
        out.extend_from_slice(b", \"targets\": ");
        match &self.targets {
            None => out.extend_from_slice(b"null"),
            Some(t) => push_inline(out, t, |id, out| match id {
                Some(id) => push_str(out, id),
                None => out.extend_from_slice(b"null"),
            }),
        }
        out.extend_from_slice(b", \"objective\": ");
        match self.objective {
            Some(f) => push_f64(out, f),
            None => out.extend_from_slice(b"null"),
        }
        if let Some(why) = &self.not_computed {
            out.extend_from_slice(b", \"not_computed\": ");
            push_str(out, why);
        }
        out.push(b'}');
    }
}

/// The member `assignment` (1 deep) in the bytes serde writes for it: its shell through serde,
/// the pattern table written straight (20,000 rows when a budget cuts it short).
fn assignment_bytes(a: &AssignmentDoc) -> Vec<u8> {
    let shell = member_bytes(&AssignmentDoc {
        targets: a.targets.clone(),
        objective: a.objective,
        parts: a.parts,
        solver: a.solver.clone(),
        unassigned: a.unassigned.clone(),
        pattern: a.pattern.clone(),
        patterns: Vec::new(),
        patterns_note: a.patterns_note.clone(),
        patterns_missing: a.patterns_missing,
    });
    let mut out = Vec::with_capacity(shell.len() + (PatternDoc::BYTES + 8) * a.patterns.len());
    let n = a.patterns.len();
    splice(&mut out, &shell, &["patterns"], |_, out| push_lines(out, n, 0..n, 2, |k, out| a.patterns[k].line(out)));
    out
}

/// One route of plan.json (an element of `routes`, 1 deep) in the bytes serde writes for it:
/// its shell (the route with no waypoint and no piece) formatted through serde, its two long
/// arrays written line by line into the shell's `[]`.
fn push_route(out: &mut Vec<u8>, r: &RouteDoc<'_>) {
    let shell = RouteDoc {
        uav: r.uav,
        target: r.target,
        waypoints: r.waypoints.emptied(),
        trajectory: r.trajectory.emptied(),
        quality: r.quality,
        keep_out: r.keep_out,
    };
    // As the element it is: `[`, the element on its lines, the closing line.
    let text = array_run(std::slice::from_ref(&shell), 0..1, 1);
    let close = text.iter().rposition(|&b| b == b'\n').expect("a closing line");
    // The element's own line break and indent are the array's, written by push_lines.
    let element = &text[1 + 1 + 2 * super::pretty::INDENT..close];
    splice(out, element, &["waypoints", "trajectory"], |i, out| match i {
        0 => push_located_lines(out, &r.waypoints),
        _ => push_located_lines(out, &r.trajectory),
    });
}

/// The items of `items` (an array 3 deep, in a route) on their lines, each with its `lat_lon`.
fn push_located_lines<T: LocatedLine>(out: &mut Vec<u8>, items: &Located<'_, T>) {
    let n = items.items().len();
    push_lines(out, n, 0..n, 3, |i, out| items.items()[i].line_at(out, items.lat_lon(i)));
}

/// The routes `run` of `routes` (the member `routes`, 1 deep), as [`array_run`] writes them.
fn routes_run(routes: &[RouteDoc<'_>], run: std::ops::Range<usize>) -> Vec<u8> {
    let mut v = Vec::new();
    push_lines(&mut v, routes.len(), run, 1, |i, out| push_route(out, &routes[i]));
    v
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
        // Ids that need escaping, and a pattern table cut short (rows not computed).
        let mut odd = crate::scenario::paper();
        odd.uavs[0].id = "U \"one\" \\ \u{e9}\t".into();
        odd.targets[1].id = "T<2>\n".into();
        let budget0 = PlanOptions { patterns: crate::assignment::TableOptions::with_budget_s(0.0), ..PlanOptions::default() };
        let cases = [(crate::scenario::paper(), PlanOptions::default()), (geo, PlanOptions::default()), (generated, PlanOptions::default()), (odd.clone(), PlanOptions::default()), (odd, budget0)];
        for (s, opts) in cases {
            let p = plan_mission_with(&s, &opts).expect("plans");
            let (a, b) = (plan_json(&p), to_bytes(&PlanDoc::new(&p)));
            assert!(a == b, "{}: plan_json differs from to_bytes(PlanDoc)", s.name);
            // The lines written straight are serde's.
            let doc = PlanDoc::new(&p);
            let g = &doc.graph;
            for i in 0..g.nodes.len() {
                let runs = [lines_run(&g.nodes, i..i + 1, 2), array_run(&g.nodes, i..i + 1, 2)];
                assert!(runs[0] == runs[1], "{}: node {i}: {:?}", s.name, runs.map(String::from_utf8));
            }
            assert_eq!(lines_run(&g.edges, 0..g.edges.len(), 2), array_run(&g.edges, 0..g.edges.len(), 2), "{}: edges", s.name);
            assert!(triangulation_bytes(&doc.triangulation) == member_bytes(&doc.triangulation), "{}: triangulation", s.name);
            if let Some(a) = &doc.assignment {
                assert!(assignment_bytes(a) == member_bytes(a), "{}: assignment", s.name);
            }
            let routes = &doc.routes;
            for i in 0..routes.len() {
                let runs = [routes_run(routes, i..i + 1), array_run(routes, i..i + 1, 1)];
                assert!(runs[0] == runs[1], "{}: route {i}: {:?}", s.name, runs.map(String::from_utf8));
            }
            // Runs of one, two and three elements: every array cut at every place.
            for runs in [[1, 1, 1], [2, 3, 2], [3, 2, 3]] {
                let doc = PlanJson::with_runs(&p, runs);
                let cut: Vec<u8> = (0..doc.len()).flat_map(|k| doc.part(k)).collect();
                assert!(cut == b, "{}: the parts of runs {runs:?} differ from to_bytes(PlanDoc)", s.name);
            }
        }
    }
}
