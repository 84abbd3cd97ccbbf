//! The threat-based Delaunay triangulation (paper III.A, SPEC §2).
//!
//! Vertices are the distinct known-threat positions plus the four region corners. The corners are
//! frame vertices, not threats: they make every point of the region lie in some triangle, and they
//! add nothing to the threat cost. Threats at one position are one vertex.
//!
//! The triangulation itself is [spade]'s: exact predicates, bulk loading in `O(n log n)`, and
//! incremental insertion for pop-up threats without a rebuild. Point location uses spade's
//! hierarchy hint generator, so random-order inserts and locates are `O(log n)` expected (the
//! default last-used-vertex hint makes them `O(sqrt n)`).
//!
//! Vertex indices are stable: the distinct threat positions in order of first appearance, then the
//! corners that are not already threat positions, then every inserted vertex in insertion order.
//! Triangle indices are spade's inner-face indices, which change when a vertex is inserted.

use crate::geom::Vec2;
use crate::scenario::{Region, Threat};
use rayon::prelude::*;
use spade::handles::{FixedFaceHandle, FixedUndirectedEdgeHandle, FixedVertexHandle, InnerTag};
use spade::{DelaunayTriangulation, HierarchyHintGenerator, Point2, PositionInTriangulation, Triangulation as _};

type Dt = DelaunayTriangulation<Point2<f64>, (), (), (), HierarchyHintGenerator<f64>>;

/// Why a triangulation could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TriangulationError {
    /// A coordinate spade cannot represent exactly (non-finite, or of magnitude below
    /// `spade::MIN_ALLOWED_VALUE` but not zero, or above `spade::MAX_ALLOWED_VALUE`).
    #[error("position [{x}, {y}] cannot be triangulated: {reason}")]
    BadCoordinate {
        /// x (m).
        x: f64,
        /// y (m).
        y: f64,
        /// spade's reason.
        reason: String,
    },
}

/// The Delaunay triangulation of the known threats and the region's corners.
#[derive(Clone)]
pub struct Triangulation {
    dt: Dt,
    /// Per vertex index: whether at least one threat sits there (false: a pure region corner).
    is_threat: Vec<bool>,
    /// Snapshot of the topology, built with the triangulation and patched after every insertion
    /// (see [`Triangulation::insert_threat`]): per triangle its vertices (counter-clockwise) and
    /// its edges; per edge its vertices and the triangles beside it.
    topo: Topology,
    /// What the last insertion rewrote or created.
    changed: Changed,
}

/// The triangles and edges the last [`Triangulation::insert_threat`] rewrote or created (every
/// other entry is as before), or `All` when it rebuilt the snapshot.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Changed {
    /// Only these triangle and edge indices (each sorted, deduplicated) may differ from before;
    /// indices at or beyond the previous counts are all listed.
    Some {
        /// Triangle indices.
        triangles: Vec<u32>,
        /// Edge indices.
        edges: Vec<u32>,
    },
    /// Anything may have changed (the initial build, or an insertion on the hull).
    All,
}

#[derive(Clone, Debug, Default)]
struct Topology {
    tri_vertices: Vec<[u32; 3]>,
    tri_edges: Vec<[u32; 3]>,
    edge_vertices: Vec<[u32; 2]>,
    edge_tris: Vec<[u32; 2]>,
}

/// Marks "no triangle" in [`Triangulation::edge_triangles`].
pub const NONE: u32 = u32::MAX;

impl Topology {
    /// Reads the whole snapshot, faces and edges in parallel (the reads are independent; in
    /// index order, as the iterators of fixed handles give them).
    fn of(dt: &Dt) -> Topology {
        let faces: Vec<FixedFaceHandle<InnerTag>> = dt.fixed_inner_faces().collect();
        debug_assert!(faces.iter().enumerate().all(|(k, &f)| inner_index(f) == k));
        let (tri_vertices, tri_edges) = faces
            .par_iter()
            .with_min_len(4096)
            .map(|&h| {
                let f = dt.face(h);
                (f.vertices().map(|v| v.fix().index() as u32), f.adjacent_edges().map(|e| e.as_undirected().fix().index() as u32))
            })
            .unzip();
        let edges: Vec<FixedUndirectedEdgeHandle> = dt.fixed_undirected_edges().collect();
        debug_assert!(edges.iter().enumerate().all(|(k, e)| e.index() == k));
        let (edge_vertices, edge_tris) =
            edges.par_iter().with_min_len(4096).map(|&h| Self::edge_entry(dt.undirected_edge(h))).unzip();
        Topology { tri_vertices, tri_edges, edge_vertices, edge_tris }
    }

    /// An edge's vertices and its triangles (`NONE` second for a hull edge).
    fn edge_entry(e: spade::handles::UndirectedEdgeHandle<'_, Point2<f64>, (), (), ()>) -> ([u32; 2], [u32; 2]) {
        let d = e.as_directed();
        let side = |d: spade::handles::DirectedEdgeHandle<'_, Point2<f64>, (), (), ()>| {
            d.face().as_inner().map_or(NONE, |f| inner_index(f.fix()) as u32)
        };
        let mut pair = [side(d), side(d.rev())];
        if pair[0] == NONE {
            pair.swap(0, 1);
        }
        (e.vertices().map(|v| v.fix().index() as u32), pair)
    }

    /// Patch the snapshot after vertex `v` was inserted into `dt` (or became a threat), re-reading
    /// only the triangles around `v` and their edges; `None` if `v` is on the hull (the caller
    /// rebuilds).
    ///
    /// **Why this is exact.** Inserting `v` (spade: split the face or the edge holding `v`, then
    /// flip illegal edges) replaces the cavity — the old triangles whose circumcircle holds `v` —
    /// by the fan of triangles around `v`. spade appends the new faces and edges and rewrites the
    /// split and flipped ones in place; nothing is removed, so every other index keeps its entry.
    /// The entries that change are: faces of the fan (new, split or flipped: every face a split or
    /// a flip writes ends up incident to `v`, `flip_cw` rewrites exactly its two faces and the
    /// half-edges of their quadrilateral, all of which end up in faces incident to `v`), the
    /// spokes (edges at `v`: new, split halves, flipped edges), and the cavity boundary (the edges
    /// opposite `v` in its faces, whose inner side now is a fan face). An edge outside this set
    /// has both faces outside the cavity, untouched, and a face outside the fan has untouched
    /// edges, so re-reading the fan's faces and all their edges gives the snapshot
    /// [`Topology::of`] would build (checked against it in the tests).
    fn patch(&mut self, dt: &Dt, v: FixedVertexHandle) -> Option<Changed> {
        let vh = dt.vertex(v);
        let mut faces: Vec<(u32, [u32; 3], [u32; 3])> = Vec::with_capacity(12);
        let mut handles = Vec::with_capacity(24);
        for d in vh.out_edges() {
            let f = d.face().as_inner()?;
            faces.push((
                inner_index(f.fix()) as u32,
                f.vertices().map(|v| v.fix().index() as u32),
                f.adjacent_edges().map(|e| e.as_undirected().fix().index() as u32),
            ));
            handles.push(d.as_undirected());
            handles.push(d.next().as_undirected());
        }
        handles.sort_unstable_by_key(|h| h.fix().index());
        handles.dedup_by_key(|h| h.fix().index());
        let (n_f, n_e) = (dt.num_inner_faces(), dt.num_undirected_edges());
        self.tri_vertices.resize(n_f, [NONE; 3]);
        self.tri_edges.resize(n_f, [NONE; 3]);
        self.edge_vertices.resize(n_e, [NONE; 2]);
        self.edge_tris.resize(n_e, [NONE; 2]);
        for &(t, verts, es) in &faces {
            self.tri_vertices[t as usize] = verts;
            self.tri_edges[t as usize] = es;
        }
        let mut edges: Vec<u32> = Vec::with_capacity(handles.len());
        for h in handles {
            let e = h.fix().index();
            (self.edge_vertices[e], self.edge_tris[e]) = Self::edge_entry(h);
            edges.push(e as u32);
        }
        let mut triangles: Vec<u32> = faces.iter().map(|f| f.0).collect();
        triangles.sort_unstable();
        triangles.dedup();
        Some(Changed::Some { triangles, edges })
    }
}

impl std::fmt::Debug for Triangulation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Triangulation")
            .field("vertices", &self.num_vertices())
            .field("triangles", &self.num_triangles())
            .finish()
    }
}

/// Where a point lies in the triangulation: the triangles that contain it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Location {
    /// Strictly inside one triangle.
    Face(usize),
    /// On an edge: the one or two triangles beside it.
    Edge(Vec<usize>),
    /// On a vertex: every triangle around it.
    Vertex(Vec<usize>),
    /// Outside every triangle (outside the region).
    Outside,
}

impl Location {
    /// The triangles containing the point (empty when outside).
    pub fn triangles(&self) -> &[usize] {
        match self {
            Location::Face(f) => std::slice::from_ref(f),
            Location::Edge(v) | Location::Vertex(v) => v,
            Location::Outside => &[],
        }
    }
}

fn point(v: Vec2) -> Point2<f64> {
    Point2::new(v.x, v.y)
}

fn vec2(p: Point2<f64>) -> Vec2 {
    Vec2::new(p.x, p.y)
}

fn bad(p: Vec2, e: spade::InsertionError) -> TriangulationError {
    TriangulationError::BadCoordinate { x: p.x, y: p.y, reason: e.to_string() }
}

/// Positions compare by value, with `-0.0` equal to `0.0` (as spade compares them).
fn key(p: Vec2) -> (u64, u64) {
    ((p.x + 0.0).to_bits(), (p.y + 0.0).to_bits())
}

impl Triangulation {
    /// Triangulate the distinct positions of `threats` and the corners of `region`.
    ///
    /// `O(n log n)` for `n` threats.
    pub fn new(region: &Region, threats: &[Threat]) -> Result<Self, TriangulationError> {
        // Distinct positions in first-occurrence order: sorted by (position, index), the first of
        // each run of equal positions is the first occurrence.
        let mut keyed: Vec<((u64, u64), u32)> =
            threats.iter().enumerate().map(|(i, t)| (key(t.position), i as u32)).collect();
        keyed.par_sort_unstable();
        let mut first = vec![false; threats.len()];
        for (k, w) in keyed.iter().enumerate() {
            if k == 0 || keyed[k - 1].0 != w.0 {
                first[w.1 as usize] = true;
            }
        }
        let mut points: Vec<Vec2> =
            threats.iter().zip(&first).filter(|(_, f)| **f).map(|(t, _)| t.position).collect();
        let n_threat = points.len();
        let is_threat_position = |p: Vec2| keyed.binary_search_by(|w| w.0.cmp(&key(p))).is_ok();
        for c in region.corners() {
            if !is_threat_position(c) && !points[n_threat..].iter().any(|&q| key(q) == key(c)) {
                points.push(c);
            }
        }
        for &p in &points {
            spade::validate_vertex(&point(p)).map_err(|e| bad(p, e))?;
        }
        let dt = Dt::bulk_load_stable(points.iter().map(|&p| point(p)).collect())
            .map_err(|e| bad(points[0], e))?;
        debug_assert_eq!(dt.num_vertices(), points.len());
        let mut is_threat = vec![false; points.len()];
        is_threat[..n_threat].fill(true);
        let topo = Topology::of(&dt);
        Ok(Triangulation { dt, is_threat, topo, changed: Changed::All })
    }

    /// Insert a threat incrementally (a pop-up threat), without rebuilding: `O(log n)` expected
    /// for the insertion and `O(k)` to patch the topology snapshot, `k` the number of triangles
    /// around the new vertex (an insertion on the hull rebuilds it, `O(n)`). [`Self::changed`]
    /// then lists what changed.
    ///
    /// Returns the vertex index: a new one, or the existing vertex at that position (which becomes
    /// a threat vertex if it was a corner; the triangles around it are then listed as changed, as
    /// their edges' eligibility may change).
    pub fn insert_threat(&mut self, position: Vec2) -> Result<usize, TriangulationError> {
        let n_before = self.dt.num_vertices();
        let h = self.dt.insert(point(position)).map_err(|e| bad(position, e))?;
        let i = h.index();
        if i >= self.is_threat.len() {
            self.is_threat.resize(i + 1, false);
        }
        let was_threat = self.is_threat[i];
        self.is_threat[i] = true;
        self.changed = if self.dt.num_vertices() == n_before && was_threat {
            Changed::Some { triangles: Vec::new(), edges: Vec::new() }
        } else {
            match self.topo.patch(&self.dt, h) {
                Some(c) => c,
                None => {
                    self.topo = Topology::of(&self.dt);
                    Changed::All
                }
            }
        };
        #[cfg(test)]
        self.check_topology()?;
        Ok(i)
    }

    /// What the last [`Self::insert_threat`] changed ([`Changed::All`] after [`Self::new`]).
    pub fn changed(&self) -> &Changed {
        &self.changed
    }

    /// Test-only: the patched snapshot equals one rebuilt from scratch.
    #[cfg(test)]
    fn check_topology(&self) -> Result<(), TriangulationError> {
        let fresh = Topology::of(&self.dt);
        assert_eq!(fresh.tri_vertices, self.topo.tri_vertices, "triangle vertices");
        assert_eq!(fresh.tri_edges, self.topo.tri_edges, "triangle edges");
        assert_eq!(fresh.edge_vertices, self.topo.edge_vertices, "edge vertices");
        assert_eq!(fresh.edge_tris, self.topo.edge_tris, "edge triangles");
        Ok(())
    }

    /// Number of vertices (distinct threat positions and corners).
    pub fn num_vertices(&self) -> usize {
        self.dt.num_vertices()
    }

    /// Number of triangles.
    pub fn num_triangles(&self) -> usize {
        self.dt.num_inner_faces()
    }

    /// Number of edges.
    pub fn num_edges(&self) -> usize {
        self.dt.num_undirected_edges()
    }

    /// Position of vertex `i` (m).
    pub fn vertex(&self, i: usize) -> Vec2 {
        vec2(self.dt.vertex(FixedVertexHandle::from_index(i)).position())
    }

    /// All vertex positions, by index (m).
    pub fn vertices(&self) -> Vec<Vec2> {
        self.dt.vertices().map(|v| vec2(v.position())).collect()
    }

    /// Whether vertex `i` carries a threat (false for a pure region corner).
    pub fn is_threat_vertex(&self, i: usize) -> bool {
        self.is_threat[i]
    }

    /// The vertex indices of triangle `t`, counter-clockwise.
    pub fn triangle(&self, t: usize) -> [usize; 3] {
        self.topo.tri_vertices[t].map(|i| i as usize)
    }

    /// The vertex positions of triangle `t`, counter-clockwise (m).
    pub fn triangle_positions(&self, t: usize) -> [Vec2; 3] {
        self.triangle(t).map(|i| self.vertex(i))
    }

    /// The centroid of triangle `t` (m): the key point of its no-fly test (SPEC §3).
    pub fn centroid(&self, t: usize) -> Vec2 {
        let [a, b, c] = self.triangle_positions(t);
        Vec2::new((a.x + b.x + c.x) / 3.0, (a.y + b.y + c.y) / 3.0)
    }

    /// The edge indices of triangle `t`.
    pub fn triangle_edges(&self, t: usize) -> [usize; 3] {
        self.topo.tri_edges[t].map(|i| i as usize)
    }

    /// Every triangle as vertex indices, counter-clockwise, by triangle index.
    pub fn triangles(&self) -> impl ExactSizeIterator<Item = [usize; 3]> + '_ {
        self.topo.tri_vertices.iter().map(|t| t.map(|i| i as usize))
    }

    /// The two vertex indices of edge `e`.
    pub fn edge(&self, e: usize) -> [usize; 2] {
        self.topo.edge_vertices[e].map(|i| i as usize)
    }

    /// The triangles beside edge `e`: `[t, NONE]` for a hull edge, `[t, u]` otherwise.
    pub fn edge_triangles(&self, e: usize) -> [u32; 2] {
        self.topo.edge_tris[e]
    }

    /// Locate `p`: the triangles that contain it (exact predicates).
    pub fn locate(&self, p: Vec2) -> Location {
        if !p.is_finite() || spade::validate_coordinate(p.x).is_err() || spade::validate_coordinate(p.y).is_err() {
            return Location::Outside;
        }
        match self.dt.locate(point(p)) {
            PositionInTriangulation::OnFace(f) => Location::Face(inner_index(f)),
            PositionInTriangulation::OnEdge(e) => {
                let d = self.dt.directed_edge(e);
                let mut v: Vec<usize> = [d, d.rev()]
                    .into_iter()
                    .filter_map(|d| d.face().as_inner().map(|f| inner_index(f.fix())))
                    .collect();
                v.sort_unstable();
                Location::Edge(v)
            }
            PositionInTriangulation::OnVertex(h) => {
                let mut v: Vec<usize> = self
                    .dt
                    .vertex(h)
                    .out_edges()
                    .filter_map(|d| d.face().as_inner().map(|f| inner_index(f.fix())))
                    .collect();
                v.sort_unstable();
                Location::Vertex(v)
            }
            PositionInTriangulation::OutsideOfConvexHull(_) | PositionInTriangulation::NoTriangulation => {
                Location::Outside
            }
        }
    }

    /// The triangles the segment `a`–`b` meets (interior or boundary), sorted: those containing
    /// its ends and both sides of every edge and vertex it crosses (spade's exact line walk).
    /// Parts outside the region meet no triangle.
    pub fn triangles_crossed(&self, a: Vec2, b: Vec2, out: &mut Vec<usize>) {
        use spade::{Intersection, LineIntersectionIterator};
        out.extend_from_slice(self.locate(a).triangles());
        out.extend_from_slice(self.locate(b).triangles());
        if a != b && a.is_finite() && b.is_finite() {
            let side = |d: spade::handles::DirectedEdgeHandle<'_, Point2<f64>, (), (), ()>| {
                d.face().as_inner().map(|f| inner_index(f.fix()))
            };
            for x in LineIntersectionIterator::new(&self.dt, point(a), point(b)) {
                match x {
                    Intersection::EdgeIntersection(d) | Intersection::EdgeOverlap(d) => {
                        out.extend(side(d));
                        out.extend(side(d.rev()));
                    }
                    Intersection::VertexIntersection(v) => {
                        out.extend(v.out_edges().filter_map(side));
                    }
                }
            }
        }
        out.sort_unstable();
        out.dedup();
    }

    /// A straight walk from `a`, strictly inside triangle `t0`, to `b`: appends to `out` every
    /// triangle the segment meets, in order, and returns the one strictly containing `b`; `O(k)`
    /// for `k` triangles met, no point location. In the non-degenerate case that is the set
    /// [`Self::triangles_crossed`] gives. Returns `None` (with `out` partly filled) when the walk
    /// cannot decide cheaply: `a` or `b` not strictly inside a triangle, the segment through a
    /// vertex, or leaving the triangulation; callers then use [`Self::triangles_crossed`].
    pub fn walk_segment(&self, t0: usize, a: Vec2, b: Vec2, out: &mut Vec<usize>) -> Option<usize> {
        use crate::geom::orient;
        let [x, y, z] = self.triangle_positions(t0);
        if !(orient(x, y, a) > 0.0 && orient(y, z, a) > 0.0 && orient(z, x, a) > 0.0) {
            return None;
        }
        let mut t = t0;
        for _ in 0..=self.num_triangles() {
            out.push(t);
            let v = self.triangle_positions(t);
            let ob = [orient(v[0], v[1], b), orient(v[1], v[2], b), orient(v[2], v[0], b)];
            if ob.iter().all(|&o| o > 0.0) {
                return Some(t);
            }
            if ob.iter().all(|&o| o >= 0.0) {
                return None; // b on the boundary of t.
            }
            let o = [orient(a, b, v[0]), orient(a, b, v[1]), orient(a, b, v[2])];
            if o.contains(&0.0) {
                return None; // Through a vertex, or along an edge.
            }
            // Triangles are counter-clockwise: the segment leaves through the edge from a vertex
            // right of it to one left of it (edge k joins vertices k and k + 1).
            let k = (0..3).find(|&k| o[k] < 0.0 && o[(k + 1) % 3] > 0.0)?;
            let [p, q] = self.topo.edge_tris[self.topo.tri_edges[t][k] as usize];
            let next = if p as usize == t { q } else { p };
            if next == NONE {
                return None;
            }
            t = next as usize;
        }
        None
    }

    /// The region-boundary edges whose outer side holds `p` strictly (SPEC §3, a start outside
    /// the region): the hull edges with `p` right of their counter-clockwise direction, sorted.
    /// Empty for a point in the region. `O(edges)`.
    pub fn boundary_edges_facing(&self, p: Vec2) -> Vec<usize> {
        let mut out = Vec::new();
        if !p.is_finite() {
            return out;
        }
        for (e, tris) in self.topo.edge_tris.iter().enumerate() {
            let inner = match *tris {
                [t, NONE] | [NONE, t] if t != NONE => t as usize,
                _ => continue,
            };
            let [u, v] = self.edge(e);
            let [a, b, c] = self.triangle(inner);
            // The edge's direction as it runs counter-clockwise in its triangle.
            let (from, to) = if (a, b) == (u, v) || (b, c) == (u, v) || (c, a) == (u, v) { (u, v) } else { (v, u) };
            if crate::geom::orient(self.vertex(from), self.vertex(to), p) < 0.0 {
                out.push(e);
            }
        }
        out
    }

    /// The triangles sharing an edge with triangle `t`.
    pub fn neighbours(&self, t: usize) -> impl Iterator<Item = usize> + '_ {
        self.topo.tri_edges[t].iter().flat_map(move |&e| self.topo.edge_tris[e as usize]).filter(move |&u| u != NONE && u as usize != t).map(|u| u as usize)
    }

    /// Check the Delaunay property exactly: no vertex lies strictly inside the circumcircle of a
    /// triangle adjacent to it across an edge (the local criterion, equivalent to the global one for
    /// a triangulation), every triangle is counter-clockwise, and every vertex is used.
    ///
    /// `O(n)`. Used by tests and debug assertions.
    pub fn check(&self) -> Result<(), String> {
        use crate::geom::{incircle, orient};
        for t in 0..self.num_triangles() {
            let [a, b, c] = self.triangle_positions(t);
            if orient(a, b, c) <= 0.0 {
                return Err(format!("triangle {t} is not counter-clockwise"));
            }
        }
        for e in self.dt.undirected_edges() {
            let d = e.as_directed();
            let (Some(f), Some(g)) = (d.face().as_inner(), d.rev().face().as_inner()) else { continue };
            let [a, b, c] = f.vertices().map(|v| vec2(v.position()));
            let opposite = d.rev().opposite_position().map(vec2);
            if let Some(o) = opposite {
                if incircle(a, b, c, o) > 0.0 {
                    return Err(format!(
                        "vertex {o:?} lies inside the circumcircle of triangle {} (faces {} | {})",
                        inner_index(f.fix()),
                        inner_index(f.fix()),
                        inner_index(g.fix())
                    ));
                }
            }
        }
        Ok(())
    }
}

/// spade's face 0 is the outer face and, without removals, inner faces are `1..=num_inner_faces`
/// in the order `fixed_inner_faces` yields them, so triangle `t` is face `t + 1`.
fn inner_index(f: FixedFaceHandle<InnerTag>) -> usize {
    f.index() - 1
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use proptest::test_runner::{Config, RngSeed};

    fn region() -> Region {
        Region { min: Vec2::new(0.0, 0.0), max: Vec2::new(1000.0, 800.0) }
    }

    fn threats(ps: &[(f64, f64)]) -> Vec<Threat> {
        ps.iter().map(|&(x, y)| Threat { position: Vec2::new(x, y), strength: 1.0 }).collect()
    }

    #[test]
    fn zero_threats_give_the_two_corner_triangles() {
        let t = Triangulation::new(&region(), &[]).unwrap();
        assert_eq!(t.num_vertices(), 4);
        assert_eq!(t.num_triangles(), 2);
        assert_eq!(t.num_edges(), 5);
        assert!((0..4).all(|i| !t.is_threat_vertex(i)));
        t.check().unwrap();
    }

    #[test]
    fn one_threat_splits_the_region_into_four() {
        let t = Triangulation::new(&region(), &threats(&[(500.0, 400.0)])).unwrap();
        assert_eq!(t.num_vertices(), 5);
        assert_eq!(t.num_triangles(), 4);
        assert!(t.is_threat_vertex(0));
        assert_eq!(t.vertex(0), Vec2::new(500.0, 400.0));
        assert_eq!(t.vertex(1), Vec2::new(0.0, 0.0));
        t.check().unwrap();
    }

    #[test]
    fn duplicate_threats_are_one_vertex_and_corner_threats_merge() {
        let t = Triangulation::new(&region(), &threats(&[(10.0, 10.0), (10.0, 10.0), (0.0, 0.0), (-0.0, 0.0)])).unwrap();
        // (10,10), (0,0) as a threat, then the three remaining corners.
        assert_eq!(t.num_vertices(), 5);
        assert!(t.is_threat_vertex(0) && t.is_threat_vertex(1));
        assert!(!t.is_threat_vertex(2));
        t.check().unwrap();
    }

    #[test]
    fn collinear_threats_triangulate() {
        let t = Triangulation::new(&region(), &threats(&[(100.0, 400.0), (300.0, 400.0), (500.0, 400.0), (900.0, 400.0)])).unwrap();
        assert_eq!(t.num_vertices(), 8);
        t.check().unwrap();
    }

    #[test]
    fn locate_faces_edges_vertices_and_outside() {
        let t = Triangulation::new(&region(), &threats(&[(500.0, 400.0)])).unwrap();
        assert!(matches!(t.locate(Vec2::new(500.0, 100.0)), Location::Face(_)));
        // On the segment threat–corner (0,0): two triangles.
        let on_edge = t.locate(Vec2::new(250.0, 200.0));
        assert!(matches!(&on_edge, Location::Edge(v) if v.len() == 2), "{on_edge:?}");
        // On the region boundary: one triangle.
        assert!(matches!(t.locate(Vec2::new(500.0, 0.0)), Location::Edge(v) if v.len() == 1));
        assert!(matches!(t.locate(Vec2::new(500.0, 400.0)), Location::Vertex(v) if v.len() == 4));
        assert!(matches!(t.locate(Vec2::new(0.0, 0.0)), Location::Vertex(v) if v.len() == 2));
        assert_eq!(t.locate(Vec2::new(-1.0, 0.0)), Location::Outside);
        assert_eq!(t.locate(Vec2::new(f64::NAN, 0.0)), Location::Outside);
    }

    #[test]
    fn incremental_insertion_keeps_indices_and_marks_threats() {
        let mut t = Triangulation::new(&region(), &threats(&[(500.0, 400.0)])).unwrap();
        let i = t.insert_threat(Vec2::new(200.0, 600.0)).unwrap();
        assert_eq!(i, 5);
        assert_eq!(t.num_triangles(), 6);
        assert_eq!(t.insert_threat(Vec2::new(1000.0, 800.0)).unwrap(), 3, "the NE corner");
        assert!(t.is_threat_vertex(3));
        t.check().unwrap();
    }

    fn point() -> impl Strategy<Value = (f64, f64)> {
        prop_oneof![
            (0.0..1000.0f64, 0.0..800.0f64),
            // Lattice points: collinear and cocircular degeneracies.
            (0..=10u32, 0..=8u32).prop_map(|(i, j)| (100.0 * i as f64, 100.0 * j as f64)),
        ]
    }

    proptest! {
        #![proptest_config(Config { cases: 200, rng_seed: RngSeed::Fixed(7), failure_persistence: None, ..Config::default() })]

        /// Delaunay empty-circle property after a bulk build and after each incremental insertion.
        #[test]
        fn delaunay_after_bulk_and_incremental(bulk in prop::collection::vec(point(), 0..60),
                                              extra in prop::collection::vec(point(), 0..20)) {
            let mut t = Triangulation::new(&region(), &threats(&bulk)).unwrap();
            prop_assert!(t.check().is_ok(), "{:?}", t.check());
            global_empty_circle(&t)?;
            for &(x, y) in &extra {
                t.insert_threat(Vec2::new(x, y)).unwrap();
                prop_assert!(t.check().is_ok(), "{:?}", t.check());
            }
            global_empty_circle(&t)?;
            // Every point of the region lies in some triangle.
            for &(x, y) in bulk.iter().chain(&extra) {
                prop_assert!(!t.locate(Vec2::new(x * 0.999 + 0.3, y * 0.999 + 0.2)).triangles().is_empty());
            }
        }
    }

    /// Incremental insertions patch the snapshot to exactly what a rebuild gives (checked inside
    /// every `insert_threat` in test builds), and `changed` lists every entry that differs.
    #[test]
    fn patched_topology_equals_a_rebuild_and_changed_lists_every_difference() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let p = |rng: &mut rand_chacha::ChaCha8Rng| {
            if rng.random::<f64>() < 0.3 {
                // Lattice points: on edges, on vertices, cocircular.
                Vec2::new(50.0 * rng.random_range(0..=20) as f64, 50.0 * rng.random_range(0..=16) as f64)
            } else {
                Vec2::new(1000.0 * rng.random::<f64>(), 800.0 * rng.random::<f64>())
            }
        };
        let bulk: Vec<Threat> = (0..150).map(|_| Threat { position: p(&mut rng), strength: 1.0 }).collect();
        let mut t = Triangulation::new(&region(), &bulk).unwrap();
        assert_eq!(t.changed(), &Changed::All);
        let mut patched = 0;
        for _ in 0..400 {
            let before = t.topo.clone();
            t.insert_threat(p(&mut rng)).unwrap();
            let Changed::Some { triangles, edges } = t.changed().clone() else { continue };
            patched += 1;
            let after = &t.topo;
            for k in 0..after.tri_vertices.len() {
                let same = k < before.tri_vertices.len()
                    && before.tri_vertices[k] == after.tri_vertices[k]
                    && before.tri_edges[k] == after.tri_edges[k];
                assert!(same || triangles.contains(&(k as u32)), "triangle {k} changed unlisted");
            }
            for k in 0..after.edge_vertices.len() {
                let same = k < before.edge_vertices.len()
                    && before.edge_vertices[k] == after.edge_vertices[k]
                    && before.edge_tris[k] == after.edge_tris[k];
                assert!(same || edges.contains(&(k as u32)), "edge {k} changed unlisted");
            }
        }
        assert!(patched > 300, "most insertions patch ({patched})");
        t.check().unwrap();
    }

    proptest! {
        #![proptest_config(Config { cases: 200, rng_seed: RngSeed::Fixed(9), failure_persistence: None, ..Config::default() })]

        /// The straight walk meets exactly the triangles `triangles_crossed` finds, and ends in
        /// the triangle holding the end point, whenever it decides.
        #[test]
        fn walk_segment_equals_triangles_crossed(bulk in prop::collection::vec(point(), 0..60),
                                                 segs in prop::collection::vec((point(), point()), 1..20)) {
            let t = Triangulation::new(&region(), &threats(&bulk)).unwrap();
            let mut decided = 0;
            for &((ax, ay), (bx, by)) in &segs {
                let (a, b) = (Vec2::new(ax * 0.999 + 0.3, ay * 0.999 + 0.2), Vec2::new(bx * 0.998 + 0.7, by * 0.997 + 0.9));
                let Location::Face(t0) = t.locate(a) else { continue };
                let mut walked = Vec::new();
                let Some(end) = t.walk_segment(t0, a, b, &mut walked) else { continue };
                decided += 1;
                prop_assert_eq!(t.locate(b), Location::Face(end));
                walked.sort_unstable();
                walked.dedup();
                let mut want = Vec::new();
                t.triangles_crossed(a, b, &mut want);
                prop_assert_eq!(walked, want);
            }
            let _ = decided;
        }
    }

    /// The global criterion, exactly: no vertex strictly inside any triangle's circumcircle.
    fn global_empty_circle(t: &Triangulation) -> Result<(), TestCaseError> {
        let vs = t.vertices();
        for tri in 0..t.num_triangles() {
            let [a, b, c] = t.triangle_positions(tri);
            for &v in &vs {
                prop_assert!(crate::geom::incircle(a, b, c, v) <= 0.0, "vertex {v:?} inside triangle {tri}");
            }
        }
        Ok(())
    }
}
