//! Where a route may fly (SPEC §5.1): inside the region and out of the no-fly triangles, except
//! those holding the route's start or its target.
//!
//! [`NoFlyIndex`] buckets the no-fly triangles of one decision in a uniform grid over the region,
//! so that the keep-out length of a trajectory piece costs the few triangles near its bounding box
//! instead of a walk through the triangulation; [`RouteAirspace`] is the
//! [`Airspace`](crate::trajectory::Airspace) of one route, used by the corridor construction
//! to compare candidate legs and by the route's report figures.
//!
//! Built once per decision in `O(f + c)` for `f` no-fly triangles over `c <= f` grid cells (plus
//! the cells their boxes cover); a query costs the cells of the piece's box and an exact
//! length-inside-triangle per candidate (see [`Piece::length_inside_triangle`]).

use crate::geom::Vec2;
use crate::scenario::Region;
use crate::trajectory::corridor::{PARTIAL_DEFLATION, RectAirspace, piece_box};
use crate::trajectory::{Airspace, Piece};
use crate::triangulation::Triangulation;

/// Most grid cells of a [`NoFlyIndex`], whatever the number of triangles.
pub const MAX_CELLS: usize = 1 << 20;

/// The no-fly triangles of one decision, bucketed in a uniform grid.
#[derive(Clone, Debug)]
pub struct NoFlyIndex {
    min: Vec2,
    cell: f64,
    nx: usize,
    ny: usize,
    /// CSR: cell `c` holds `items[offsets[c]..offsets[c + 1]]`.
    offsets: Vec<u32>,
    items: Vec<u32>,
    /// Per no-fly triangle (in `items`' numbering): its triangle index, vertices and box.
    triangles: Vec<(usize, [Vec2; 3], [f64; 4])>,
    /// Per no-fly triangle: the cell of its box's lower-left corner (x, y), for counting a
    /// triangle that spans several cells once.
    first_cell: Vec<(u32, u32)>,
    /// Per no-fly triangle: its vertex indices (stable across insertions), so that the next
    /// index of the same triangulation copies the positions of the triangles it shares.
    verts: Vec<[usize; 3]>,
    region: RectAirspace,
}

/// A [`NoFlyIndex`] kept between decisions with the state it indexed (`K`, identifying the
/// triangulation and its no-fly flags) and its region: rebuilt only when either changes.
#[derive(Clone, Debug)]
pub(crate) struct KeptNoFlyIndex<K> {
    kept: Option<(K, [u64; 4], std::sync::Arc<NoFlyIndex>)>,
}

impl<K> Default for KeptNoFlyIndex<K> {
    fn default() -> Self {
        KeptNoFlyIndex { kept: None }
    }
}

impl<K: PartialEq> KeptNoFlyIndex<K> {
    /// The index of `no_fly` over `tri` in `region`, in state `state`: the kept one when it
    /// was built in the same state and region.
    pub(crate) fn get(&mut self, state: K, tri: &Triangulation, no_fly: &[bool], region: &Region) -> std::sync::Arc<NoFlyIndex> {
        let bits = [region.min.x, region.min.y, region.max.x, region.max.y].map(f64::to_bits);
        if let Some((k, b, index)) = &self.kept
            && *k == state
            && *b == bits
        {
            return index.clone();
        }
        let previous = self.kept.as_ref().filter(|(_, b, _)| *b == bits).map(|(_, _, i)| &**i);
        let index = std::sync::Arc::new(NoFlyIndex::with_previous(tri, no_fly, region, previous));
        self.kept = Some((state, bits, index.clone()));
        index
    }

    /// Take `other`'s kept index if this one keeps none (used only if its state is asked for).
    pub(crate) fn share_from(&mut self, other: &KeptNoFlyIndex<K>)
    where
        K: Clone,
    {
        if self.kept.is_none() {
            self.kept.clone_from(&other.kept);
        }
    }

    /// Drop the kept index.
    pub(crate) fn clear(&mut self) {
        self.kept = None;
    }

    /// Whether an index is kept.
    #[cfg(test)]
    pub(crate) fn is_kept(&self) -> bool {
        self.kept.is_some()
    }
}

/// The triangle's vertices in a fixed order, the same whatever the triangulation's numbering:
/// rotated (orientation kept) to start at the least vertex by `(x, y)` bits. A triangle's
/// keep-out contribution is then a function of its position alone.
pub fn canonical(v: [Vec2; 3]) -> [Vec2; 3] {
    let bits = |p: Vec2| (p.x.to_bits(), p.y.to_bits());
    let first = (0..3).min_by_key(|&i| bits(v[i])).unwrap_or(0);
    [v[first], v[(first + 1) % 3], v[(first + 2) % 3]]
}

/// A triangle's vertices as bits: two triangles are the same triangle when these are equal
/// (their vertices [`canonical`]).
pub fn triangle_bits(v: &[Vec2; 3]) -> [(u64, u64); 3] {
    v.map(|p| (p.x.to_bits(), p.y.to_bits()))
}

/// Boxes of the triangles no-fly in exactly one of `a` and `b` (compared by their vertices):
/// where a keep-out length may differ between the two decisions (`O(f)` for `f` triangles).
pub fn changed_boxes(a: &NoFlyIndex, b: &NoFlyIndex) -> Vec<[f64; 4]> {
    use std::collections::HashSet;
    let key = triangle_bits;
    // Both lists are in triangle-index order, and an insertion renumbers few triangles: a merge
    // by index pairs off the unchanged ones; the rest are compared by their vertices.
    let (mut i, mut j) = (0, 0);
    let (mut only_a, mut only_b) = (Vec::new(), Vec::new());
    let (ta, tb) = (&a.triangles, &b.triangles);
    while i < ta.len() || j < tb.len() {
        match (ta.get(i), tb.get(j)) {
            (Some(x), Some(y)) if x.0 == y.0 => {
                if key(&x.1) != key(&y.1) {
                    only_a.push(x);
                    only_b.push(y);
                }
                i += 1;
                j += 1;
            }
            (Some(x), Some(y)) if x.0 < y.0 => {
                only_a.push(x);
                i += 1;
            }
            (Some(x), None) => {
                only_a.push(x);
                i += 1;
            }
            (_, Some(y)) => {
                only_b.push(y);
                j += 1;
            }
            (None, None) => break,
        }
    }
    let in_a: HashSet<_> = only_a.iter().map(|t| key(&t.1)).collect();
    let in_b: HashSet<_> = only_b.iter().map(|t| key(&t.1)).collect();
    let changed_a = only_a.iter().filter(|t| !in_b.contains(&key(&t.1)));
    let changed_b = only_b.iter().filter(|t| !in_a.contains(&key(&t.1)));
    changed_a.chain(changed_b).map(|t| t.2).collect()
}

/// The box `[x0, y0, x1, y1]` of a triangle (m).
pub fn triangle_box(t: &[Vec2; 3]) -> [f64; 4] {
    [
        t[0].x.min(t[1].x).min(t[2].x),
        t[0].y.min(t[1].y).min(t[2].y),
        t[0].x.max(t[1].x).max(t[2].x),
        t[0].y.max(t[1].y).max(t[2].y),
    ]
}

fn boxes_meet(a: &[f64; 4], b: &[f64; 4]) -> bool {
    a[0] <= b[2] && b[0] <= a[2] && a[1] <= b[3] && b[1] <= a[3]
}

impl NoFlyIndex {
    /// Index the triangles of `tri` flagged in `no_fly` (one flag per triangle), in `region`.
    pub fn new(tri: &Triangulation, no_fly: &[bool], region: &Region) -> NoFlyIndex {
        NoFlyIndex::with_previous(tri, no_fly, region, None)
    }

    /// [`NoFlyIndex::new`], taking the vertex positions of every triangle it shares with
    /// `previous` (an index of an earlier state of the same triangulation) from there: the same
    /// index, without the random reads of the vertices (most of its build after an insertion).
    pub fn with_previous(tri: &Triangulation, no_fly: &[bool], region: &Region, previous: Option<&NoFlyIndex>) -> NoFlyIndex {
        use rayon::prelude::*;
        let ids: Vec<usize> = no_fly.par_iter().enumerate().filter(|&(_, &f)| f).map(|(t, _)| t).collect();
        let verts: Vec<[usize; 3]> = ids.par_iter().map(|&t| tri.triangle(t)).collect();
        // Where `previous` holds the same triangle (both in index order; `u32::MAX`: nowhere).
        let mut known: Vec<u32> = vec![u32::MAX; ids.len()];
        if let Some(p) = previous {
            let mut j = 0;
            for (k, &t) in ids.iter().enumerate() {
                while j < p.triangles.len() && p.triangles[j].0 < t {
                    j += 1;
                }
                if j < p.triangles.len() && p.triangles[j].0 == t && p.verts[j] == verts[k] {
                    known[k] = j as u32;
                }
            }
        }
        let triangles: Vec<(usize, [Vec2; 3], [f64; 4])> = ids
            .par_iter()
            .zip(known.par_iter())
            .map(|(&t, &j)| match previous.filter(|_| j != u32::MAX) {
                Some(p) => p.triangles[j as usize],
                None => {
                    let v = canonical(tri.triangle_positions(t));
                    (t, v, triangle_box(&v))
                }
            })
            .collect();
        let size = region.size();
        let area = (size.x * size.y).max(f64::MIN_POSITIVE);
        let cells = triangles.len().clamp(1, MAX_CELLS) as f64;
        let mut cell = (area / cells).sqrt();
        if !(cell.is_finite() && cell > 0.0) {
            cell = size.x.max(size.y).max(1.0);
        }
        let nx = ((size.x / cell).ceil() as usize).clamp(1, MAX_CELLS);
        let ny = ((size.y / cell).ceil() as usize).clamp(1, (MAX_CELLS / nx).max(1));
        // Cells may be wider than `cell` after the clamps: recompute from the counts.
        let cell = (size.x / nx as f64).max(size.y / ny as f64).max(f64::MIN_POSITIVE);
        let mut index = NoFlyIndex {
            min: region.min,
            cell,
            nx,
            ny,
            offsets: vec![0; nx * ny + 1],
            items: Vec::new(),
            first_cell: Vec::new(),
            triangles,
            verts,
            region: RectAirspace { min: region.min, max: region.max },
        };
        let ranges: Vec<(usize, usize, usize, usize)> = index.triangles.par_iter().map(|(_, _, b)| index.cell_range(b)).collect();
        index.first_cell = ranges.iter().map(|&(x0, y0, _, _)| (x0 as u32, y0 as u32)).collect();
        // Two passes: count, then fill (CSR).
        let mut counts = vec![0u32; nx * ny];
        for &(x0, y0, x1, y1) in &ranges {
            for y in y0..=y1 {
                for x in x0..=x1 {
                    counts[y * nx + x] += 1;
                }
            }
        }
        let mut acc = 0u32;
        for (c, &n) in counts.iter().enumerate() {
            index.offsets[c] = acc;
            acc += n;
        }
        index.offsets[nx * ny] = acc;
        index.items = vec![0; acc as usize];
        let mut fill: Vec<u32> = index.offsets[..nx * ny].to_vec();
        for (i, &(x0, y0, x1, y1)) in ranges.iter().enumerate() {
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let c = y * nx + x;
                    index.items[fill[c] as usize] = i as u32;
                    fill[c] += 1;
                }
            }
        }
        index
    }

    /// Number of no-fly triangles indexed.
    pub fn len(&self) -> usize {
        self.triangles.len()
    }

    /// Whether no triangle is no-fly.
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// The cells `(x0, y0, x1, y1)` a box `[x0, y0, x1, y1]` overlaps, clamped to the grid.
    #[inline]
    fn cell_range(&self, b: &[f64; 4]) -> (usize, usize, usize, usize) {
        // Clamped at 0 before the conversion, the truncation of `as` is the floor (and NaN
        // converts to 0): no call to `floor`, which the index build and every keep-out query
        // made four times.
        let ix = |x: f64| (((x - self.min.x) / self.cell).max(0.0) as usize).min(self.nx - 1);
        let iy = |y: f64| (((y - self.min.y) / self.cell).max(0.0) as usize).min(self.ny - 1);
        (ix(b[0]), iy(b[1]), ix(b[2]), iy(b[3]))
    }

    /// Length (m) of `piece` inside no-fly triangles other than those in `allowed` (sorted
    /// triangle indices). Exact.
    pub fn no_fly_length(&self, piece: &Piece, allowed: &[usize]) -> f64 {
        self.no_fly_length_boxed(piece, &piece_box(piece), allowed)
    }

    /// [`NoFlyIndex::no_fly_length`] with the piece's box `b` ([`piece_box`]).
    pub fn no_fly_length_boxed(&self, piece: &Piece, b: &[f64; 4], allowed: &[usize]) -> f64 {
        self.no_fly_length_until(piece, b, allowed, 0.0, f64::INFINITY).0
    }

    /// [`NoFlyIndex::no_fly_length_boxed`], stopping as soon as `base` plus the running sum
    /// `s` passes `limit` deflated ([`PARTIAL_DEFLATION`]: `(base + s) · PARTIAL_DEFLATION >
    /// limit`): `(length, true)`, or `(s, false)`.
    pub fn no_fly_length_until(&self, piece: &Piece, b: &[f64; 4], allowed: &[usize], base: f64, limit: f64) -> (f64, bool) {
        if self.triangles.is_empty() || piece.length == 0.0 {
            return (0.0, true);
        }
        let b = *b;
        let (x0, y0, x1, y1) = self.cell_range(&b);
        let shape = Shape::of(piece);
        // Cells visited in order; a triangle in several cells is counted once (by its first cell
        // within the range).
        // The complete length is summed in increasing order of the terms, not in the order the
        // grid yields them: it then depends on the set of triangles the piece meets, not on the
        // grid (whose cells follow the number of triangles) or the triangles' numbering, so a
        // leg kept from an earlier decision keeps its length when no triangle it meets changed
        // (`trajectory::LegMemo`).
        let mut terms = [0.0f64; 16];
        let mut n = 0usize;
        let mut more: Vec<f64> = Vec::new();
        let mut total = 0.0;
        for y in y0..=y1 {
            for x in x0..=x1 {
                let c = y * self.nx + x;
                for &i in &self.items[self.offsets[c] as usize..self.offsets[c + 1] as usize] {
                    let (cx0, cy0) = self.first_cell[i as usize];
                    if (cx0 as usize).max(x0) != x || (cy0 as usize).max(y0) != y {
                        continue; // Counted in an earlier cell of this range.
                    }
                    let (t, v, tb) = &self.triangles[i as usize];
                    if !boxes_meet(&b, tb) || allowed.binary_search(t).is_ok() {
                        continue;
                    }
                    if !may_meet(&shape, v) {
                        continue;
                    }
                    let inside = piece.length_inside_triangle(v[0], v[1], v[2]);
                    if inside == 0.0 {
                        continue;
                    }
                    total += inside;
                    if (base + total) * PARTIAL_DEFLATION > limit {
                        return (total, false);
                    }
                    if n < terms.len() {
                        terms[n] = inside;
                        n += 1;
                    } else {
                        more.push(inside);
                    }
                }
            }
        }
        if n <= 1 {
            return (total, true);
        }
        let terms = if more.is_empty() {
            &mut terms[..n]
        } else {
            more.extend_from_slice(&terms[..n]);
            &mut more[..]
        };
        terms.sort_unstable_by(f64::total_cmp);
        (terms.iter().sum(), true)
    }

    /// Length (m) of `piece` outside the region. Exact.
    pub fn outside_region_length(&self, piece: &Piece) -> f64 {
        self.region.outside_length(piece)
    }
}

/// A piece's line (its two ends) or circle (centre and radius), for [`may_meet`].
enum Shape {
    Line(Vec2, Vec2),
    Circle(Vec2, f64),
}

impl Shape {
    fn of(p: &Piece) -> Shape {
        match p.center() {
            Some(c) => Shape::Circle(c, p.radius()),
            None => Shape::Line(p.start, p.end().position),
        }
    }
}

/// Relative margin of the circle-versus-triangle rejection in [`may_meet`].
const MEET_MARGIN: f64 = 1e-9;

/// A conservative test, without trigonometry: false only if `piece` certainly does not meet the
/// triangle `v` (then its length inside is 0). A line is separated from the triangle by the
/// line's own axis or one of the triangle's edges (exact orientation predicates); an arc's circle
/// misses the triangle when the triangle lies wholly inside it or wholly beyond its radius.
fn may_meet(shape: &Shape, v: &[Vec2; 3]) -> bool {
    use crate::geom::orient;
    if let Shape::Line(a, b) = *shape {
        if a == b {
            return true;
        }
        let o = [orient(a, b, v[0]), orient(a, b, v[1]), orient(a, b, v[2])];
        if o.iter().all(|&x| x > 0.0) || o.iter().all(|&x| x < 0.0) {
            return false;
        }
        // Counter-clockwise or not, a separating triangle edge has the segment strictly on the
        // side away from the third vertex.
        for i in 0..3 {
            let (p, q, r) = (v[i], v[(i + 1) % 3], v[(i + 2) % 3]);
            let side = orient(p, q, r);
            if side == 0.0 {
                continue;
            }
            if orient(p, q, a) * side < 0.0 && orient(p, q, b) * side < 0.0 {
                return false;
            }
        }
        return true;
    }
    let Shape::Circle(c, r) = *shape else { return true };
    // Squared distances against squared radii: the margin (1e-9 relative) dwarfs the rounding of
    // the squares (a few 1e-16), so both rejections stay conservative.
    let far2 = v.iter().map(|p| p.dist2(c)).fold(0.0, f64::max);
    let inner = r * (1.0 - MEET_MARGIN);
    if far2 < inner * inner {
        return false; // The triangle lies inside the circle.
    }
    let outer = r * (1.0 + MEET_MARGIN);
    near_distance2(c, v) <= outer * outer
}

/// Squared distance (m²) from `p` to the triangle `v` (0 inside).
fn near_distance2(p: Vec2, v: &[Vec2; 3]) -> f64 {
    use crate::geom::orient;
    let s = [orient(v[0], v[1], p), orient(v[1], v[2], p), orient(v[2], v[0], p)];
    if s.iter().all(|&x| x >= 0.0) || s.iter().all(|&x| x <= 0.0) {
        return 0.0;
    }
    (0..3)
        .map(|i| {
            let (a, b) = (v[i], v[(i + 1) % 3]);
            let e = b - a;
            let t = if e.norm2() > 0.0 { ((p - a).dot(e) / e.norm2()).clamp(0.0, 1.0) } else { 0.0 };
            p.dist2(a + e * t)
        })
        .fold(f64::INFINITY, f64::min)
}

/// The airspace of one route: the region, less the no-fly triangles not in `allowed` (the
/// triangles holding its start or its target, sorted).
#[derive(Clone, Copy, Debug)]
pub struct RouteAirspace<'a> {
    /// The decision's no-fly triangles.
    pub index: &'a NoFlyIndex,
    /// Triangles the route may cross although they are no-fly (sorted).
    pub allowed: &'a [usize],
}

impl Airspace for RouteAirspace<'_> {
    fn keep_out_length(&self, pieces: &[Piece]) -> f64 {
        pieces
            .iter()
            .map(|p| self.index.outside_region_length(p) + self.index.no_fly_length(p, self.allowed))
            .sum()
    }
    fn keep_out_length_boxed(&self, pieces: &[Piece], boxes: &[[f64; 4]]) -> f64 {
        self.keep_out_length_until(pieces, boxes, f64::INFINITY).0
    }
    fn keep_out_length_until(&self, pieces: &[Piece], boxes: &[[f64; 4]], limit: f64) -> (f64, bool) {
        // Piece by piece, as a sum over the pieces of (outside + no-fly): stopped, the partial
        // sums are lower bounds (every length is non-negative).
        let mut total = 0.0;
        for (p, b) in pieces.iter().zip(boxes) {
            let outside = self.index.region.outside_length_boxed(p, b);
            // The index stops once the running total would pass the limit (deflated).
            let (no_fly, whole) = self.index.no_fly_length_until(p, b, self.allowed, total + outside, limit);
            total += outside + no_fly;
            if !whole || total * PARTIAL_DEFLATION > limit {
                return (total, false);
            }
        }
        (total, true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Pose;
    use crate::scenario::Threat;
    use crate::trajectory::Construction;
    use crate::trajectory::DubinsWord;

    /// `n` random threats 1 m or more inside `[0, w] × [0, h]`, their triangulation, each
    /// triangle no-fly with probability `p`, and the index of those.
    fn random_index(rng: &mut rand_chacha::ChaCha8Rng, w: f64, h: f64, n: usize, p: f64) -> (Triangulation, Vec<bool>, NoFlyIndex) {
        use rand::Rng;
        let region = Region { min: Vec2::new(0.0, 0.0), max: Vec2::new(w, h) };
        let threats: Vec<Threat> = (0..n)
            .map(|_| Threat { position: Vec2::new(rng.random_range(1.0..w - 1.0), rng.random_range(1.0..h - 1.0)), strength: 1.0 })
            .collect();
        let tri = Triangulation::new(&region, &threats).unwrap();
        let no_fly: Vec<bool> = (0..tri.num_triangles()).map(|_| rng.random_bool(p)).collect();
        let index = NoFlyIndex::new(&tri, &no_fly, &region);
        (tri, no_fly, index)
    }

    /// The index gives the same no-fly length as summing every no-fly triangle.
    #[test]
    fn index_matches_all_triangles() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let (tri, no_fly, index) = random_index(&mut rng, 5000.0, 4000.0, 200, 0.3);
        for _ in 0..300 {
            let start = Pose::new(Vec2::new(rng.random_range(-500.0..5500.0), rng.random_range(-500.0..4500.0)), rng.random_range(-3.0..3.0));
            let curvature = if rng.random_bool(0.3) { 0.0 } else { rng.random_range(-0.01..0.01) };
            let p = Piece::new(start, rng.random_range(0.0..3000.0), curvature, Construction::Dubins(DubinsWord::Lsl));
            let allowed: Vec<usize> = (0..tri.num_triangles()).filter(|_| rng.random_bool(0.05)).collect();
            let brute: f64 = (0..tri.num_triangles())
                .filter(|&t| no_fly[t] && allowed.binary_search(&t).is_err())
                .map(|t| {
                    let [a, b, c] = tri.triangle_positions(t);
                    p.length_inside_triangle(a, b, c)
                })
                .sum();
            let fast = index.no_fly_length(&p, &allowed);
            assert!((brute - fast).abs() <= 1e-6 * (1.0 + brute), "{brute} vs {fast}");
        }
    }

    /// A keep-out length with a limit is the full one, bit for bit, or a partial sum past the
    /// limit and at most the full one.
    #[test]
    fn keep_out_with_a_limit_is_whole_or_past_it() {
        use crate::trajectory::Airspace;
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
        let (_, _, index) = random_index(&mut rng, 3000.0, 3000.0, 400, 0.4);
        let air = RouteAirspace { index: &index, allowed: &[] };
        let (mut whole, mut stopped) = (0, 0);
        for _ in 0..300 {
            let mut pose = Pose::new(Vec2::new(rng.random_range(-300.0..3300.0), rng.random_range(-300.0..3300.0)), rng.random_range(-3.0..3.0));
            let pieces: Vec<Piece> = (0..3)
                .map(|_| {
                    let curvature = if rng.random_bool(0.4) { 0.0 } else { rng.random_range(-0.01..0.01) };
                    let p = Piece::new(pose, rng.random_range(0.0..1500.0), curvature, Construction::Dubins(DubinsWord::Lsl));
                    pose = p.end();
                    p
                })
                .collect();
            let boxes: Vec<[f64; 4]> = pieces.iter().map(piece_box).collect();
            let full = air.keep_out_length_boxed(&pieces, &boxes);
            let limit = full * rng.random_range(0.0..1.5);
            let (got, complete) = air.keep_out_length_until(&pieces, &boxes, limit);
            if complete {
                assert_eq!(got.to_bits(), full.to_bits());
                whole += 1;
            } else {
                assert!(limit < got && got <= full, "limit {limit}, partial {got}, full {full}");
                stopped += 1;
            }
        }
        assert!(whole > 20 && stopped > 20, "{whole} whole, {stopped} stopped");
    }
}
