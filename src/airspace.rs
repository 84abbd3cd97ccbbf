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

/// Changes since an index's base was built (entries gone from it plus extra triangles) past
/// this many, or past a quarter of the base (at least 16), make the next index a fresh build
/// instead of a patch ([`NoFlyIndex::patched`]).
const PATCH_MAX: usize = 4096;

/// A no-fly triangle as indexed: its triangle index, vertices ([`canonical`]) and box.
type Indexed = (usize, [Vec2; 3], [f64; 4]);

/// Bit `i` of `bits` (64 a word; past the end: unset).
#[inline(always)]
fn bit(bits: &[u64], i: usize) -> bool {
    bits.get(i / 64).is_some_and(|w| w >> (i % 64) & 1 == 1)
}

/// The no-fly triangles of one decision, bucketed in a uniform grid.
///
/// After a pop-up only the triangles around it change, so an index is a shared `base` grid
/// less the entries `gone` from it plus a small grid of the `extra` triangles no-fly since
/// ([`NoFlyIndex::patched`]): the next decision's index costs the changes, not a copy of every
/// no-fly triangle (8 ms of a pop-up's 40–60 ms to new trajectories at 100,000 threats). A
/// query sums the same triangles either way, in an order that depends on the triangles alone,
/// so a patched index answers what a fresh one would, bit for bit.
#[derive(Clone, Debug)]
pub struct NoFlyIndex {
    base: std::sync::Arc<Grid>,
    /// Per entry of `base.triangles` (bits, 64 a word; empty when none is): whether it is no
    /// longer no-fly, or no longer this triangle.
    gone: Vec<u64>,
    gone_count: usize,
    /// No-fly triangles not in `base`, in triangle-index order.
    extra: Grid,
    region: RectAirspace,
}

/// Triangles in a uniform grid over the region (one [`NoFlyIndex`] layer).
#[derive(Clone, Debug)]
struct Grid {
    min: Vec2,
    cell: f64,
    nx: usize,
    ny: usize,
    /// CSR: cell `c` holds `items[offsets[c]..offsets[c + 1]]`.
    offsets: Vec<u32>,
    items: Vec<u32>,
    /// Per triangle (in `items`' numbering, in triangle-index order): its triangle index,
    /// vertices and box.
    triangles: Vec<Indexed>,
    /// Per triangle: the cell of its box's lower-left corner (x, y), for counting a triangle
    /// that spans several cells once.
    first_cell: Vec<(u32, u32)>,
    /// Per triangle: its vertex indices (stable across insertions), so that the next index of
    /// the same triangulation copies the positions of the triangles it shares.
    verts: Vec<[usize; 3]>,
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
        self.get_patched(state, tri, no_fly, region, None)
    }

    /// [`KeptNoFlyIndex::get`], given `changed`: every triangle whose flag or vertices may
    /// differ from the kept index's state (see [`NoFlyIndex::patched`]), when the caller knows.
    pub(crate) fn get_patched(
        &mut self,
        state: K,
        tri: &Triangulation,
        no_fly: &[bool],
        region: &Region,
        changed: Option<&[usize]>,
    ) -> std::sync::Arc<NoFlyIndex> {
        let bits = [region.min.x, region.min.y, region.max.x, region.max.y].map(f64::to_bits);
        if let Some((k, b, index)) = &self.kept
            && *k == state
            && *b == bits
        {
            return index.clone();
        }
        let previous = self.kept.as_ref().filter(|(_, b, _)| *b == bits).map(|(_, _, i)| &**i);
        let index = std::sync::Arc::new(match (previous, changed) {
            (Some(p), Some(c)) => NoFlyIndex::patched(tri, no_fly, region, p, c),
            _ => NoFlyIndex::with_previous(tri, no_fly, region, previous),
        });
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
/// where a keep-out length may differ between the two decisions (`O(f)` for `f` triangles, or
/// the changes alone when both share a base: [`NoFlyIndex::patched`]).
pub fn changed_boxes(a: &NoFlyIndex, b: &NoFlyIndex) -> Vec<[f64; 4]> {
    use std::collections::HashSet;
    let key = triangle_bits;
    let (mut only_a, mut only_b): (Vec<&Indexed>, Vec<&Indexed>) = (Vec::new(), Vec::new());
    if std::sync::Arc::ptr_eq(&a.base, &b.base) {
        // The base entries gone from one but not the other, and both extras.
        let words = a.base.triangles.len().div_ceil(64);
        let word = |g: &[u64], w: usize| g.get(w).copied().unwrap_or(0);
        for w in 0..words {
            let (ga, gb) = (word(&a.gone, w), word(&b.gone, w));
            let mut diff = ga ^ gb;
            while diff != 0 {
                let bit = diff.trailing_zeros() as usize;
                diff &= diff - 1;
                let e = &a.base.triangles[64 * w + bit];
                if gb >> bit & 1 == 1 { only_a.push(e) } else { only_b.push(e) }
            }
        }
        only_a.extend(&a.extra.triangles);
        only_b.extend(&b.extra.triangles);
    } else {
        // Both lists are in triangle-index order, and an insertion renumbers few triangles: a
        // merge by index pairs off the unchanged ones; the rest are compared by their vertices.
        let (ta, tb) = (a.live_with_verts(), b.live_with_verts());
        let (mut i, mut j) = (0, 0);
        while i < ta.len() || j < tb.len() {
            match (ta.get(i).map(|e| e.0), tb.get(j).map(|e| e.0)) {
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

impl Grid {
    /// The grid of `triangles` (in triangle-index order, with their vertex indices `verts`) over
    /// `region`: about one cell per triangle, at most [`MAX_CELLS`].
    fn build(triangles: Vec<Indexed>, verts: Vec<[usize; 3]>, region: &Region) -> Grid {
        use rayon::prelude::*;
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
        let mut grid =
            Grid { min: region.min, cell, nx, ny, offsets: vec![0; nx * ny + 1], items: Vec::new(), first_cell: Vec::new(), triangles, verts };
        let ranges: Vec<(usize, usize, usize, usize)> =
            grid.triangles.par_iter().with_min_len(4096).map(|(_, _, b)| grid.cell_range(b)).collect();
        grid.first_cell = ranges.iter().map(|&(x0, y0, _, _)| (x0 as u32, y0 as u32)).collect();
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
            grid.offsets[c] = acc;
            acc += n;
        }
        grid.offsets[nx * ny] = acc;
        grid.items = vec![0; acc as usize];
        let mut fill: Vec<u32> = grid.offsets[..nx * ny].to_vec();
        for (i, &(x0, y0, x1, y1)) in ranges.iter().enumerate() {
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let c = y * nx + x;
                    grid.items[fill[c] as usize] = i as u32;
                    fill[c] += 1;
                }
            }
        }
        grid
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

    /// Calls `f` with the vertices of every triangle here whose box meets `b`, that is not in
    /// `allowed` nor marked in `gone` (bits per entry; empty: none) and that the shape may
    /// meet, once each, until `f` returns false: then false.
    #[inline]
    fn visit(&self, b: &[f64; 4], shape: &Shape, allowed: &[usize], gone: &[u64], mut f: impl FnMut(&[Vec2; 3]) -> bool) -> bool {
        if self.triangles.is_empty() {
            return true;
        }
        let (x0, y0, x1, y1) = self.cell_range(b);
        // Cells visited in order; a triangle in several cells is counted once (by its first cell
        // within the range).
        for y in y0..=y1 {
            for x in x0..=x1 {
                let c = y * self.nx + x;
                for &i in &self.items[self.offsets[c] as usize..self.offsets[c + 1] as usize] {
                    let (cx0, cy0) = self.first_cell[i as usize];
                    if (cx0 as usize).max(x0) != x || (cy0 as usize).max(y0) != y {
                        continue; // Counted in an earlier cell of this range.
                    }
                    let (t, v, tb) = &self.triangles[i as usize];
                    if !boxes_meet(b, tb) || allowed.binary_search(t).is_ok() {
                        continue;
                    }
                    if bit(gone, i as usize) {
                        continue;
                    }
                    if !may_meet(shape, v) {
                        continue;
                    }
                    if !f(v) {
                        return false;
                    }
                }
            }
        }
        true
    }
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
        // Where `previous` holds the same triangle (both in index order; `None`: nowhere).
        let old: Vec<(&Indexed, &[usize; 3])> = previous.map(NoFlyIndex::live_with_verts).unwrap_or_default();
        let mut known: Vec<Option<&Indexed>> = vec![None; ids.len()];
        let mut j = 0;
        for (k, &t) in ids.iter().enumerate() {
            while j < old.len() && old[j].0.0 < t {
                j += 1;
            }
            if j < old.len() && old[j].0.0 == t && *old[j].1 == verts[k] {
                known[k] = Some(old[j].0);
            }
        }
        let triangles: Vec<Indexed> = ids
            .par_iter()
            .zip(known.par_iter())
            .map(|(&t, &k)| match k {
                Some(e) => *e,
                None => {
                    let v = canonical(tri.triangle_positions(t));
                    (t, v, triangle_box(&v))
                }
            })
            .collect();
        NoFlyIndex {
            base: std::sync::Arc::new(Grid::build(triangles, verts, region)),
            gone: Vec::new(),
            gone_count: 0,
            extra: Grid::build(Vec::new(), Vec::new(), region),
            region: RectAirspace { min: region.min, max: region.max },
        }
    }

    /// The index of `no_fly` over `tri` in `region`, from `previous`, an index of an earlier
    /// state of the same triangulation in the same region, and `changed`: every triangle whose
    /// flag or vertices may differ from that state (any order, repeats allowed; triangles new
    /// since are among them). It shares `previous`'s base and costs the changes; when they
    /// grow past [`PATCH_MAX`] or a quarter of the base it is a fresh build
    /// ([`NoFlyIndex::with_previous`]). Either way the index of `no_fly`: queries answer what
    /// [`NoFlyIndex::new`]'s would, bit for bit.
    pub fn patched(tri: &Triangulation, no_fly: &[bool], region: &Region, previous: &NoFlyIndex, changed: &[usize]) -> NoFlyIndex {
        let mut changed = changed.to_vec();
        changed.sort_unstable();
        changed.dedup();
        let base = &previous.base.triangles;
        let mut gone = previous.gone.clone();
        gone.resize(base.len().div_ceil(64), 0);
        let mut gone_count = previous.gone_count;
        for &t in &changed {
            if let Ok(i) = base.binary_search_by_key(&t, |e| e.0)
                && !bit(&gone, i)
            {
                gone[i / 64] |= 1 << (i % 64);
                gone_count += 1;
            }
        }
        let is_changed = |t: usize| changed.binary_search(&t).is_ok();
        let kept = previous.extra.triangles.iter().zip(&previous.extra.verts).filter(|(e, _)| !is_changed(e.0));
        let now: Vec<(Indexed, [usize; 3])> = changed
            .iter()
            .filter(|&&t| no_fly.get(t).copied().unwrap_or(false))
            .map(|&t| {
                let v = canonical(tri.triangle_positions(t));
                ((t, v, triangle_box(&v)), tri.triangle(t))
            })
            .collect();
        let mut extra: Vec<(Indexed, [usize; 3])> = kept.map(|(e, v)| (*e, *v)).chain(now).collect();
        if extra.len() + gone_count > (base.len() / 4).clamp(16, PATCH_MAX) {
            return NoFlyIndex::with_previous(tri, no_fly, region, Some(previous));
        }
        extra.sort_unstable_by_key(|(e, _)| e.0);
        let (triangles, verts) = extra.into_iter().unzip();
        NoFlyIndex {
            base: previous.base.clone(),
            gone: if gone_count == 0 { Vec::new() } else { gone },
            gone_count,
            extra: Grid::build(triangles, verts, region),
            region: RectAirspace { min: region.min, max: region.max },
        }
    }

    /// The indexed triangles with their vertex indices, in triangle-index order.
    fn live_with_verts(&self) -> Vec<(&Indexed, &[usize; 3])> {
        let base = self.base.triangles.iter().zip(&self.base.verts).enumerate().filter(|(i, _)| !bit(&self.gone, *i)).map(|(_, e)| e);
        let mut out: Vec<(&Indexed, &[usize; 3])> = Vec::with_capacity(self.len());
        let mut extra = self.extra.triangles.iter().zip(&self.extra.verts).peekable();
        for e in base {
            while let Some(x) = extra.next_if(|x| x.0.0 < e.0.0) {
                out.push(x);
            }
            out.push(e);
        }
        out.extend(extra);
        out
    }

    /// Number of no-fly triangles indexed.
    pub fn len(&self) -> usize {
        self.base.triangles.len() - self.gone_count + self.extra.triangles.len()
    }

    /// Whether no triangle is no-fly.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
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
        if self.is_empty() || piece.length == 0.0 {
            return (0.0, true);
        }
        let shape = Shape::of(piece);
        // The complete length is summed in increasing order of the terms, not in the order the
        // grids yield them: it then depends on the set of triangles the piece meets, not on the
        // grids (whose cells follow the number of triangles), on which of them holds a triangle
        // or on the triangles' numbering, so a leg kept from an earlier decision keeps its
        // length when no triangle it meets changed (`trajectory::LegMemo`).
        let mut terms = [0.0f64; 16];
        let mut n = 0usize;
        let mut more: Vec<f64> = Vec::new();
        let mut total = 0.0;
        let mut add = |v: &[Vec2; 3]| {
            let inside = piece.length_inside_triangle(v[0], v[1], v[2]);
            if inside == 0.0 {
                return true;
            }
            total += inside;
            if (base + total) * PARTIAL_DEFLATION > limit {
                return false;
            }
            if n < terms.len() {
                terms[n] = inside;
                n += 1;
            } else {
                more.push(inside);
            }
            true
        };
        let whole = self.base.visit(b, &shape, allowed, &self.gone, &mut add) && self.extra.visit(b, &shape, allowed, &[], &mut add);
        if !whole {
            return (total, false);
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

    /// An index patched after insertions and flag changes, over many rounds, answers what a
    /// fresh index of the same flags answers, bit for bit, holds the same triangles, and its
    /// difference from the previous index (shared base) is the fresh one's (merged lists).
    #[test]
    fn patched_index_is_the_fresh_index() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let region = Region { min: Vec2::new(0.0, 0.0), max: Vec2::new(4000.0, 3000.0) };
        let (mut tri, mut no_fly, mut index) = random_index(&mut rng, 4000.0, 3000.0, 300, 0.3);
        let (mut patched_rounds, mut rebuilt_rounds) = (0, 0);
        for round in 0..40 {
            let before: Vec<[usize; 3]> = (0..tri.num_triangles()).map(|t| tri.triangle(t)).collect();
            for _ in 0..rng.random_range(0..4) {
                let p = Vec2::new(rng.random_range(1.0..3999.0), rng.random_range(1.0..2999.0));
                tri.insert_threat(p).unwrap();
            }
            no_fly.resize(tri.num_triangles(), false);
            let mut changed: Vec<usize> =
                (0..tri.num_triangles()).filter(|&t| before.get(t) != Some(&tri.triangle(t))).collect();
            for t in changed.clone() {
                no_fly[t] = rng.random_bool(0.3);
            }
            // Flips far from the insertions, and repeats in the list.
            for _ in 0..rng.random_range(0..(if round % 10 == 9 { 2000 } else { 20 })) {
                let t = rng.random_range(0..tri.num_triangles());
                no_fly[t] = !no_fly[t];
                changed.push(t);
            }
            if !changed.is_empty() {
                changed.push(changed[0]);
            }
            let patched = NoFlyIndex::patched(&tri, &no_fly, &region, &index, &changed);
            let fresh = NoFlyIndex::new(&tri, &no_fly, &region);
            if std::sync::Arc::ptr_eq(&patched.base, &index.base) { patched_rounds += 1 } else { rebuilt_rounds += 1 }
            let live = |i: &NoFlyIndex| i.live_with_verts().iter().map(|(e, v)| (e.0, triangle_bits(&e.1), **v)).collect::<Vec<_>>();
            assert_eq!(live(&patched), live(&fresh), "round {round}");
            assert_eq!(patched.len(), fresh.len());
            let sorted = |mut v: Vec<[f64; 4]>| {
                v.sort_unstable_by_key(|b| b.map(f64::to_bits));
                v
            };
            assert_eq!(sorted(changed_boxes(&index, &patched)), sorted(changed_boxes(&index, &fresh)), "round {round}");
            for _ in 0..40 {
                let start = Pose::new(Vec2::new(rng.random_range(-300.0..4300.0), rng.random_range(-300.0..3300.0)), rng.random_range(-3.0..3.0));
                let curvature = if rng.random_bool(0.3) { 0.0 } else { rng.random_range(-0.01..0.01) };
                let p = Piece::new(start, rng.random_range(0.0..2500.0), curvature, Construction::Dubins(DubinsWord::Lsl));
                let allowed: Vec<usize> = (0..tri.num_triangles()).filter(|_| rng.random_bool(0.02)).collect();
                let (a, b) = (patched.no_fly_length(&p, &allowed), fresh.no_fly_length(&p, &allowed));
                assert_eq!(a.to_bits(), b.to_bits(), "round {round}: {a} vs {b}");
            }
            index = patched;
        }
        assert!(patched_rounds >= 10 && rebuilt_rounds >= 1, "{patched_rounds} patched, {rebuilt_rounds} rebuilt");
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
