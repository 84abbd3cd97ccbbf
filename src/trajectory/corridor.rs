//! Corridor trajectories: SPEC §5.1, the default mode.
//!
//! A path crosses a sequence of **portals** (the Delaunay edges of its waypoints); each portal
//! has a **window**, the part of the edge at a safe distance from its threat endpoints. A corridor
//! trajectory starts at the UAV's pose, passes every window in order at a point and heading of
//! the planner's choosing, never turns tighter than `r_min`, and ends at the target.
//!
//! # Method
//!
//! 1. **Pulled polyline** ([`pull`]): the shortest polyline from the start through one point of
//!    each window, in order, to the target, by the funnel algorithm (exact: the legs between two
//!    consecutive windows lie in the triangle they share, which is convex, so the shortest path
//!    in the channel is the shortest path through the windows). It bends only at window ends, the
//!    **corners**. Its length is the lower bound the route's quality is measured against.
//! 2. **Nominal chain**: a key pose at each corner (the corner, moved [`CORNER_INSET`] into its
//!    window, with the heading bisecting the two legs) and the shortest Dubins path between
//!    consecutive key poses, the last one to the target with a free heading. Around a corner the
//!    curve then runs on the outer side of the polyline and crosses the corner's portal inside
//!    its window; every other window is checked by an exact crossing test.
//! 3. **Repair** where the nominal chain is poor (a window missed, a keep-out length, or much
//!    longer than the polyline): every window between the two key poses of such a leg becomes a
//!    stage with a few crossing points × headings, and a dynamic programme picks one state per
//!    stage, or skips up to [`MAX_SKIP`] stages when the leg crosses their windows anyway. The
//!    nominal chain is one of its candidates, so the repair never makes a route worse.
//! 4. **Refinement**: coordinate descent on the crossing point and heading of every pinned key
//!    pose whose legs are longer than their chords.
//!
//! Costs are compared lexicographically, keep-out length first (m outside the region or inside
//! no-fly triangles other than the start's and the target's, from an [`Airspace`]), then length:
//! a chain that stays out of keep-out zones always wins over one that does not.
//!
//! # Complexity
//!
//! Funnel `O(k)` amortised for `k` windows; nominal chain `O(k)` Dubins paths and crossing tests;
//! the repair `O(h · S² · MAX_SKIP)` for `h` repaired stages with `S` states each; nothing else
//! depends on the route's size. A straight corridor costs one Dubins path per corner.

use super::{Piece, Segment, Trajectory, Waypoint, dubins_shortest, dubins_to_point};
use crate::geom::{Pose, Vec2, orient, wrap_angle};

/// A portal of a path: the Delaunay edge a path crosses, its window and its midpoint (SPEC §5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Portal {
    /// The Delaunay edge's two endpoints (m).
    pub edge: [Vec2; 2],
    /// The window: the part of the edge at least `max(safe_distance, 0.05·|edge|)` from each
    /// endpoint that is a threat (m).
    pub window: [Vec2; 2],
    /// The edge's midpoint, the graph node (m).
    pub midpoint: Vec2,
}

/// Fraction of an edge's length kept clear at a threat endpoint at least (SPEC §5).
pub const WINDOW_MIN_FRACTION: f64 = 0.05;

impl Portal {
    /// The portal of `edge`, whose endpoint `k` is a threat when `threat[k]`, with the window of
    /// SPEC §5 for `safe_distance` (m).
    pub fn new(edge: [Vec2; 2], threat: [bool; 2], safe_distance: f64) -> Portal {
        let [a, b] = edge;
        let midpoint = a.midpoint(b);
        let len = a.dist(b);
        let margin = safe_distance.max(WINDOW_MIN_FRACTION * len);
        let window = match (b - a).normalized() {
            Some(u) if len > 0.0 => {
                let w0 = if threat[0] { a + u * margin.min(0.5 * len) } else { a };
                let w1 = if threat[1] { b - u * margin.min(0.5 * len) } else { b };
                // A margin beyond the midpoint (not possible for an eligible edge) leaves the
                // midpoint itself.
                if (w1 - w0).dot(u) < 0.0 { [midpoint, midpoint] } else { [w0, w1] }
            }
            _ => [midpoint, midpoint],
        };
        Portal { edge, window, midpoint }
    }
}

/// A portal given as a midpoint and its edge, with the whole edge as its window (no threat
/// endpoint known).
impl From<(Vec2, [Vec2; 2])> for Portal {
    fn from((midpoint, edge): (Vec2, [Vec2; 2])) -> Portal {
        Portal { edge, window: edge, midpoint }
    }
}

/// The pulled polyline of SPEC §5.1.
#[derive(Clone, Debug, PartialEq)]
pub struct Pulled {
    /// Its vertices: the start, the corners (window ends where it bends), the target (m).
    pub vertices: Vec<Vec2>,
    /// Per vertex, the portal it lies on: `None` for the start and the target.
    pub vertex_portal: Vec<Option<usize>>,
    /// Per portal, the point where the polyline crosses its window (m).
    pub crossings: Vec<Vec2>,
    /// Its length (m).
    pub length: f64,
}

/// Which end of each window lies on the left of the direction of travel through it:
/// `[left, right]` per portal. The path enters portal `i` from the side of the previous node
/// (the start, or the midpoint of portal `i − 1`: both lie in the triangle the portals share)
/// and leaves to the side of the next.
fn oriented_windows(start: Vec2, portals: &[Portal], target: Vec2) -> Vec<[Vec2; 2]> {
    portals
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let prev = if i == 0 { start } else { portals[i - 1].midpoint };
            let next = portals.get(i + 1).map_or(target, |q| q.midpoint);
            let [a, b] = p.edge;
            let mut side = orient(prev, p.midpoint, a) - orient(prev, p.midpoint, b);
            if side == 0.0 {
                side = orient(p.midpoint, next, a) - orient(p.midpoint, next, b);
            }
            let [w0, w1] = p.window;
            if side >= 0.0 { [w0, w1] } else { [w1, w0] }
        })
        .collect()
}

/// The pulled polyline from `start` through every portal's window, in order, to `target`: the
/// funnel algorithm ("simple stupid funnel") over the oriented windows. Exact up to the rounding
/// of the orientation tests' inputs; `O(k)` amortised.
pub fn pull(start: Vec2, portals: &[Portal], target: Vec2) -> Pulled {
    let windows = oriented_windows(start, portals, target);
    // Portal list of the funnel: the start, the windows, the target (degenerate portals).
    let n = windows.len() + 2;
    let portal = |i: usize| -> [Vec2; 2] {
        if i == 0 {
            [start, start]
        } else if i == n - 1 {
            [target, target]
        } else {
            windows[i - 1]
        }
    };
    let mut vertices = vec![start];
    let mut vertex_portal: Vec<Option<usize>> = vec![None];
    let (mut apex, mut left, mut right) = (start, start, start);
    let (mut left_i, mut right_i) = (0usize, 0usize);
    let mut i = 1;
    // Each restart moves the apex to a later portal, so this terminates; the bound guards it.
    let mut guard = 0usize;
    while i < n && guard <= n * n + 8 {
        guard += 1;
        let [l, r] = portal(i);
        // Right side: does `r` tighten the funnel?
        if orient(apex, right, r) >= 0.0 {
            if apex == right || orient(apex, left, r) < 0.0 {
                right = r;
                right_i = i;
            } else {
                // The right edge crosses the left: the left point is a corner.
                apex = left;
                push_vertex(&mut vertices, &mut vertex_portal, apex, left_i);
                right = apex;
                right_i = left_i;
                i = left_i + 1;
                continue;
            }
        }
        // Left side.
        if orient(apex, left, l) <= 0.0 {
            if apex == left || orient(apex, right, l) > 0.0 {
                left = l;
                left_i = i;
            } else {
                apex = right;
                push_vertex(&mut vertices, &mut vertex_portal, apex, right_i);
                left = apex;
                left_i = right_i;
                i = right_i + 1;
                continue;
            }
        }
        i += 1;
    }
    if *vertices.last().unwrap_or(&start) != target || vertices.len() == 1 {
        vertices.push(target);
        vertex_portal.push(None);
    } else {
        *vertex_portal.last_mut().expect("non-empty") = None;
    }
    // Funnel portal indices are 1-based over the windows; store window indices.
    for p in vertex_portal.iter_mut() {
        *p = p.and_then(|i| if i >= 1 && i <= windows.len() { Some(i - 1) } else { None });
    }

    // Crossing of every window: its corner, or the leg through it.
    let mut crossings = Vec::with_capacity(portals.len());
    let mut v = 0usize;
    for (w, win) in windows.iter().enumerate() {
        while v + 2 < vertices.len() && vertex_portal[v + 1].is_some_and(|p| p < w) {
            v += 1;
        }
        if vertex_portal[v + 1] == Some(w) {
            crossings.push(vertices[v + 1]);
            continue;
        }
        crossings.push(leg_window_point(vertices[v], vertices[v + 1], *win));
    }
    let length = vertices.windows(2).map(|p| p[0].dist(p[1])).sum();
    Pulled { vertices, vertex_portal, crossings, length }
}

fn push_vertex(vertices: &mut Vec<Vec2>, portal: &mut Vec<Option<usize>>, p: Vec2, i: usize) {
    if vertices.last() == Some(&p) {
        return;
    }
    vertices.push(p);
    portal.push(Some(i));
}

/// The point of window `w` on the line through `a` and `b` (clamped to the window; the window's
/// point nearest that line when they are parallel).
fn leg_window_point(a: Vec2, b: Vec2, w: [Vec2; 2]) -> Vec2 {
    let d = b - a;
    let e = w[1] - w[0];
    let denom = e.cross(d);
    let t = if denom != 0.0 {
        (a - w[0]).cross(d) / denom
    } else if e.norm2() > 0.0 {
        (a - w[0]).dot(e) / e.norm2()
    } else {
        0.0
    };
    w[0] + e * t.clamp(0.0, 1.0)
}

/// Where a trajectory may not fly: the length of pieces outside the region or inside a no-fly
/// triangle that holds neither the route's start nor its target (SPEC §5.1).
pub trait Airspace: Sync {
    /// Keep-out length (m) of `pieces`: the part outside the permitted airspace.
    fn keep_out_length(&self, pieces: &[Piece]) -> f64;

    /// [`Airspace::keep_out_length`] with each piece's [`piece_box`] already computed.
    fn keep_out_length_boxed(&self, pieces: &[Piece], boxes: &[[f64; 4]]) -> f64 {
        let _ = boxes;
        self.keep_out_length(pieces)
    }

    /// [`Airspace::keep_out_length_boxed`], which may stop once the length passes `limit`:
    /// `(length, true)` with the same bits as `keep_out_length_boxed`, or `(partial, false)` with
    /// `limit < partial · PARTIAL_DEFLATION` and `partial` a running sum of the full length's
    /// terms (so at most the full length, up to the rounding of its order).
    fn keep_out_length_until(&self, pieces: &[Piece], boxes: &[[f64; 4]], limit: f64) -> (f64, bool) {
        let _ = limit;
        (self.keep_out_length_boxed(pieces, boxes), true)
    }
}

/// Every point is permitted.
#[derive(Clone, Copy, Debug, Default)]
pub struct OpenAirspace;

impl Airspace for OpenAirspace {
    fn keep_out_length(&self, _: &[Piece]) -> f64 {
        0.0
    }
}

/// Only the inside of an axis-aligned rectangle `[min, max]` is permitted (m).
#[derive(Clone, Copy, Debug)]
pub struct RectAirspace {
    /// Lower-left corner (m).
    pub min: Vec2,
    /// Upper-right corner (m).
    pub max: Vec2,
}

impl RectAirspace {
    /// Length (m) of one piece outside the rectangle (exact).
    pub fn outside_length(&self, p: &Piece) -> f64 {
        self.outside_length_boxed(p, &piece_box(p))
    }

    /// [`RectAirspace::outside_length`] with the piece's box `b` ([`piece_box`]).
    pub fn outside_length_boxed(&self, p: &Piece, b: &[f64; 4]) -> f64 {
        if b[0] >= self.min.x && b[1] >= self.min.y && b[2] <= self.max.x && b[3] <= self.max.y {
            return 0.0;
        }
        let poly = [self.min, Vec2::new(self.max.x, self.min.y), self.max, Vec2::new(self.min.x, self.max.y)];
        (p.length - p.length_inside_convex_polygon(&poly)).max(0.0)
    }
}

impl Airspace for RectAirspace {
    fn keep_out_length(&self, pieces: &[Piece]) -> f64 {
        pieces.iter().map(|p| self.outside_length(p)).sum()
    }
    fn keep_out_length_boxed(&self, pieces: &[Piece], boxes: &[[f64; 4]]) -> f64 {
        pieces.iter().zip(boxes).map(|(p, b)| self.outside_length_boxed(p, b)).sum()
    }
}

/// A box `[x_min, y_min, x_max, y_max]` (m) holding every point of the piece (its circle's box
/// for an arc, intersected with the box of the points within half its length of its middle).
pub fn piece_box(p: &Piece) -> [f64; 4] {
    let e = p.end().position;
    if p.curvature == 0.0 {
        return [p.start.x.min(e.x), p.start.y.min(e.y), p.start.x.max(e.x), p.start.y.max(e.y)];
    }
    let mid = p.pose_at(0.5 * p.length).position;
    let h = 0.5 * p.length;
    let r = 1.0 / p.curvature;
    let c = Vec2::new(p.start.x - r * p.heading.sin(), p.start.y + r * p.heading.cos());
    let ra = r.abs();
    // Rounding margin of the box (m), far above the error of the positions it bounds.
    let m = 1e-9 * (1.0 + ra);
    [(mid.x - h).max(c.x - ra) - m, (mid.y - h).max(c.y - ra) - m, (mid.x + h).min(c.x + ra) + m, (mid.y + h).min(c.y + ra) + m]
}

/// Distance (m) a corner's key pose is moved from the window end into the window (at most a
/// quarter of the window), so that the curve crosses the portal strictly inside it.
pub const CORNER_INSET: f64 = 0.5;
/// Window tolerance (m) of the crossing test: a crossing this close beyond a window end counts.
pub const WINDOW_TOLERANCE: f64 = 1e-9;
/// Keep-out lengths below this (m) count as zero when costs are compared.
pub const KEEP_OUT_EPS: f64 = 1e-9;
/// A keep-out test stops early only once its running sum `s` has `s · PARTIAL_DEFLATION >
/// limit`: the running sum of non-negative terms in one order then bounds the same terms summed
/// in any order from above the limit (`1 - 1e-9` covers the rounding of sums of millions of
/// terms, `n u` relative), so whether a leg passes its limit does not depend on the order an
/// index yields the triangles in, and a stopped test may be reused under any lower limit it
/// still decides ([`LegMemo`]).
pub const PARTIAL_DEFLATION: f64 = 1.0 - 1e-9;
/// Most stages one leg of the repair programme may skip (their windows then crossed by the leg).
pub const MAX_SKIP: usize = 3;
/// A nominal leg longer than its chord by more than this fraction plus [`EXCESS_ABS`] `· r_min`
/// is repaired.
pub const EXCESS_REL: f64 = 0.02;
/// See [`EXCESS_REL`].
pub const EXCESS_ABS: f64 = 0.15;
/// Heading offsets (rad) of a repaired stage's states around its pulled direction.
const HEADING_OFFSETS: [f64; 7] = [0.0, 0.35, -0.35, 0.8, -0.8, 1.35, -1.35];
/// Headings (the first of [`HEADING_OFFSETS`]) of a repaired stage's states away from the pulled
/// crossing: the wide turns are tried at the crossing only.
const OFF_CROSSING_HEADINGS: usize = 1;
/// Window positions of a repaired stage's states besides the pulled crossing, as fractions of the
/// way from the crossing towards each window end.
const POINT_FRACTIONS: [f64; 2] = [0.3, 0.65];
/// Coordinate-descent rounds of the refinement, each with half the previous steps.
const REFINE_ROUNDS: usize = 5;
/// A pin whose two legs are longer than their chords by more than this fraction is refined even
/// far from a repaired stage.
const REFINE_EXCESS: f64 = 0.01;
/// First steps of the refinement: window fraction and heading (rad).
const REFINE_STEP: (f64, f64) = (0.08, 0.2);

/// Dubins legs computed by corridor constructions since the process started (all threads): the
/// unit of work the benchmarks report. A leg asked for again within one construction is not
/// computed again ([`memo`]) and not counted again.
pub static LEGS_EVALUATED: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// A cost: keep-out length first, then length (m), compared lexicographically.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Cost {
    keep_out: f64,
    length: f64,
}

impl Cost {
    const ZERO: Cost = Cost { keep_out: 0.0, length: 0.0 };
    const INF: Cost = Cost { keep_out: f64::INFINITY, length: f64::INFINITY };
    fn add(self, o: Cost) -> Cost {
        Cost { keep_out: self.keep_out + o.keep_out, length: self.length + o.length }
    }
    fn less(self, o: Cost) -> bool {
        let (a, b) = (self.keep_out.max(KEEP_OUT_EPS), o.keep_out.max(KEEP_OUT_EPS));
        if (a - b).abs() > KEEP_OUT_EPS { a < b } else { self.length < o.length }
    }
}

/// One end of a leg: a pinned pose on a window, or the target.
#[derive(Clone, Copy, Debug, PartialEq)]
enum End {
    Pose(Pose),
    Target,
}

/// A leg evaluated: its segment and cost, and where it crosses the windows it skips.
#[derive(Clone, Copy, Debug)]
struct Leg {
    seg: Segment,
    cost: Cost,
}

/// What the corridor construction made: the trajectory, its waypoints and the pulled polyline.
#[derive(Clone, Debug)]
pub struct CorridorRoute {
    /// The trajectory.
    pub trajectory: Trajectory,
    /// One waypoint per portal: where the trajectory crosses the window, with its heading.
    pub waypoints: Vec<Waypoint>,
    /// The pulled polyline's length (m): the lower bound of any corridor trajectory.
    pub pulled_length: f64,
    /// Stages of the repair programme (0 when the nominal chain was good everywhere).
    pub repaired_stages: usize,
}

struct Builder<'a> {
    start: Pose,
    portals: &'a [Portal],
    target: Vec2,
    r_min: f64,
    airspace: &'a dyn Airspace,
    /// The legs evaluated so far, or kept from earlier constructions ([`memo`]).
    memo: std::cell::RefCell<&'a mut LegMemo>,
    /// The portals' windows, in order (the memo's keys).
    windows: &'a [[Vec2; 2]],
    /// Hashes of the runs of `windows`, each in O(1).
    window_hashes: memo::WindowHashes,
}

impl Builder<'_> {
    /// The window of portal `i` as `(w0, w1)`.
    fn window(&self, i: usize) -> [Vec2; 2] {
        self.portals[i].window
    }

    /// The leg from `a` to `b`, if it crosses the windows of portals `skipped` (in order); with
    /// `crossings`, the arc lengths of those crossings along the leg are written there.
    fn leg(&self, a: Pose, b: End, skipped: std::ops::Range<usize>, crossings: Option<&mut Vec<f64>>) -> Option<Leg> {
        let (cost, seg) = self.lookup(a, b, skipped, crossings, Cost::ZERO, Cost::INF, true)?;
        Some(Leg { seg: seg?, cost })
    }

    /// The cost of [`Builder::leg`], `None` also when `base` plus the leg cannot be less than
    /// `bound`: decided on the length alone before the costlier crossing and keep-out tests
    /// (keep-out only adds), and during the keep-out test as soon as the keep-out alone decides
    /// it (in dense fields most candidate legs cross no-fly triangles, and their exact lengths
    /// inside cost most).
    fn leg_within(&self, a: Pose, b: End, skipped: std::ops::Range<usize>, base: Cost, bound: Cost) -> Option<Cost> {
        self.lookup(a, b, skipped, None, base, bound, false).map(|(c, _)| c)
    }

    /// [`Builder::leg_within`] with the crossings, and the segment if `want_seg`: from the memo,
    /// evaluated (and kept) if it is not there.
    #[allow(clippy::too_many_arguments)]
    fn lookup(
        &self,
        a: Pose,
        b: End,
        skipped: std::ops::Range<usize>,
        crossings: Option<&mut Vec<f64>>,
        base: Cost,
        bound: Cost,
        want_seg: bool,
    ) -> Option<(Cost, Option<Segment>)> {
        use std::collections::hash_map::Entry as Slot;
        let windows = &self.windows[skipped.clone()];
        let (hash, key) = memo::key(a, b, self.target, self.r_min, self.window_hashes.run(skipped.clone()));
        let mut guard = self.memo.borrow_mut();
        let LegMemo { entries, slots, crossings: pool, windows: kept_windows, generation, hits } = &mut **guard;
        let generation = *generation;
        let evaluate = || {
            LEGS_EVALUATED.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            let seg = match b {
                End::Pose(p) => dubins_shortest(a, p, self.r_min),
                End::Target => dubins_to_point(a, self.target, self.r_min),
            };
            let bbox = seg.pieces().iter().map(piece_box).fold(
                [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY],
                |m, b| [m[0].min(b[0]), m[1].min(b[1]), m[2].max(b[2]), m[3].max(b[3])],
            );
            memo::Entry {
                key,
                length: seg.length(),
                seg,
                tested: None,
                bbox,
                windows_at: skipped.start as u32,
                windows_n: windows.len() as u32,
                used: generation,
            }
        };
        let mut collided;
        let entry: &mut memo::Entry = match slots.entry(hash) {
            Slot::Occupied(o) if memo::same_leg(kept_windows, self.windows, generation, &entries[*o.get() as usize], &key, skipped.clone()) => {
                *hits += 1;
                let e = &mut entries[*o.get() as usize];
                // Its windows are now this construction's run (what `retain_last` keeps).
                e.used = generation;
                e.windows_at = skipped.start as u32;
                e
            }
            // A hash collision (another leg, same hash): evaluated, not kept.
            Slot::Occupied(_) => {
                collided = evaluate();
                &mut collided
            }
            Slot::Vacant(v) => {
                v.insert(entries.len() as u32);
                entries.push(evaluate());
                entries.last_mut().expect("just pushed")
            }
        };
        if !(Cost { keep_out: base.keep_out, length: base.length + entry.length }).less(bound) {
            return None;
        }
        // Past this keep-out (the leg's own), `base` plus the leg cannot be less than `bound`
        // whatever its length: the test may stop there.
        let limit = if bound.keep_out.is_finite() {
            bound.keep_out.max(KEEP_OUT_EPS) + KEEP_OUT_EPS - base.keep_out
        } else {
            f64::INFINITY
        };
        let tested = match entry.tested {
            // Known in full, or known to pass this limit in any order of summation (a partial
            // keep-out length is a running sum in the order of one index: deflated, it bounds
            // the sum in every order, so this rejection is what a test now would give).
            Some(t) if t.is_none_or(|(c, _, _, complete)| complete || c.keep_out * PARTIAL_DEFLATION > limit) => t,
            _ => {
                let t = self.test(&entry.seg, skipped, pool, limit);
                entry.tested = Some(t);
                t
            }
        };
        let (cost, at, n, complete) = tested?;
        if !complete || cost.keep_out > limit {
            return None;
        }
        if let Some(o) = crossings {
            o.clear();
            o.extend_from_slice(&pool[at..at + n]);
        }
        Some((cost, want_seg.then_some(entry.seg)))
    }

    /// The crossing and keep-out tests of a leg's segment: `None` if it misses a window of
    /// `skipped`; else its cost and the run of `crossings` where it appended the arc lengths of
    /// its crossings (start, count).
    fn test(
        &self,
        seg: &Segment,
        skipped: std::ops::Range<usize>,
        crossings: &mut Vec<f64>,
        keep_out_limit: f64,
    ) -> Option<(Cost, usize, usize, bool)> {
        let at = crossings.len();
        let pieces = seg.pieces();
        // Each piece's end and box, once: the crossing tests and the keep-out test share them.
        let mut ends = [Vec2::default(); super::MAX_SEGMENT_PIECES];
        let mut boxes = [[0.0; 4]; super::MAX_SEGMENT_PIECES];
        for (i, p) in pieces.iter().enumerate() {
            ends[i] = p.end().position;
            boxes[i] = piece_box(p);
        }
        let (ends, boxes) = (&ends[..pieces.len()], &boxes[..pieces.len()]);
        let mut from = (0usize, 0.0f64);
        for w in skipped {
            let Some(s) = first_window_crossing(pieces, ends, boxes, from, self.window(w)) else {
                crossings.truncate(at);
                return None;
            };
            from = s;
            let offset: f64 = pieces[..s.0].iter().map(|p| p.length).sum();
            crossings.push(offset + s.1);
        }
        let (keep_out, complete) = self.airspace.keep_out_length_until(pieces, boxes, keep_out_limit);
        let cost = Cost { keep_out, length: seg.length() };
        Some((cost, at, crossings.len() - at, complete))
    }
}

/// The first crossing at or after `(piece, s)` of `pieces` with the window segment `w`:
/// `(piece index, arc length in it)`. Exact crossings of each piece with the window's line
/// ([`Piece::crossings`]), plus the piece's ends when they lie on the line within
/// [`WINDOW_TOLERANCE`] (a crossing at a junction of two pieces); the point must lie on the
/// window within the same tolerance.
fn first_window_crossing(pieces: &[Piece], ends: &[Vec2], boxes: &[[f64; 4]], from: (usize, f64), w: [Vec2; 2]) -> Option<(usize, f64)> {
    let e = w[1] - w[0];
    let t = WINDOW_TOLERANCE;
    let wb = [w[0].x.min(w[1].x) - t, w[0].y.min(w[1].y) - t, w[0].x.max(w[1].x) + t, w[0].y.max(w[1].y) + t];
    let len2 = e.norm2();
    let on_window = |q: Vec2| -> bool {
        if len2 == 0.0 {
            return q.dist(w[0]) <= WINDOW_TOLERANCE;
        }
        let t = (q - w[0]).dot(e) / len2;
        let tol = WINDOW_TOLERANCE / len2.sqrt();
        (-tol..=1.0 + tol).contains(&t)
    };
    let off_line = |q: Vec2| -> f64 { if len2 == 0.0 { q.dist(w[0]) } else { (q - w[0]).cross(e).abs() / len2.sqrt() } };
    let mut buf = [0.0; 2];
    for (k, p) in pieces.iter().enumerate().skip(from.0) {
        let b = &boxes[k];
        if b[0] > wb[2] || wb[0] > b[2] || b[1] > wb[3] || wb[1] > b[3] {
            continue; // The piece's box misses the window's.
        }
        let lo = if k == from.0 { from.1 } else { 0.0 };
        let mut hits = [f64::INFINITY; 4];
        let mut n = if len2 > 0.0 { p.crossings(w[0], w[1], &mut buf) } else { 0 };
        hits[..n].copy_from_slice(&buf[..n]);
        if off_line(p.start) <= WINDOW_TOLERANCE {
            hits[n] = 0.0;
            n += 1;
        }
        if off_line(ends[k]) <= WINDOW_TOLERANCE {
            hits[n] = p.length;
            n += 1;
        }
        let hits = &mut hits[..n];
        hits.sort_unstable_by(f64::total_cmp);
        for &s in hits.iter() {
            if s >= lo && on_window(p.pose_at(s).position) {
                return Some((k, s));
            }
        }
    }
    None
}

/// The pulled polyline's corners and directions, and the nominal key poses (module docs, step 2).
struct Nominal {
    /// Per window: whether the pulled polyline bends there.
    corner: Vec<bool>,
    /// Per window: the pulled direction (rad): the leg through it, the bisector at a corner.
    direction: Vec<f64>,
    /// Per window: the window parameter (0 at `window[0]`, 1 at `window[1]`) of the nominal pose.
    t: Vec<f64>,
}

/// The point of a portal's window at parameter `t` in `[0, 1]`.
fn window_point(p: &Portal, t: f64) -> Vec2 {
    let [w0, w1] = p.window;
    w0 + (w1 - w0) * t.clamp(0.0, 1.0)
}

impl Nominal {
    fn new(pulled: &Pulled, portals: &[Portal]) -> Nominal {
        let k = portals.len();
        let mut corner = vec![false; k];
        let mut direction = vec![0.0; k];
        let v = &pulled.vertices;
        let mut leg = 0usize;
        for w in 0..k {
            while leg + 2 < v.len() && pulled.vertex_portal[leg + 1].is_some_and(|p| p < w) {
                leg += 1;
            }
            if pulled.vertex_portal[leg + 1] == Some(w) {
                corner[w] = true;
                let din = (v[leg + 1] - v[leg]).heading();
                let dout = (v[(leg + 2).min(v.len() - 1)] - v[leg + 1]).heading();
                direction[w] = wrap_angle(din + 0.5 * wrap_angle(dout - din));
            } else {
                let d = v[leg + 1] - v[leg];
                direction[w] = if d.norm2() > 0.0 {
                    d.heading()
                } else {
                    (portals[w].window[1] - portals[w].window[0]).perp().heading()
                };
            }
        }
        let t = (0..k)
            .map(|w| {
                let [w0, w1] = portals[w].window;
                let e = w1 - w0;
                let len2 = e.norm2();
                if len2 == 0.0 {
                    return 0.0;
                }
                let t = ((pulled.crossings[w] - w0).dot(e) / len2).clamp(0.0, 1.0);
                if !corner[w] {
                    return t;
                }
                let inset = (CORNER_INSET / len2.sqrt()).min(0.25);
                if t < 0.5 { t + inset } else { t - inset }
            })
            .collect();
        Nominal { corner, direction, t }
    }

    fn pose(&self, portals: &[Portal], w: usize) -> Pose {
        Pose::new(window_point(&portals[w], self.t[w]), self.direction[w])
    }
}

/// The nominal chain alone (module docs, step 2): the pulled polyline with its corners rounded by
/// Dubins legs at `r_min` (m) through the key poses, if it passes every window in order.
pub fn fillet_chain(start: Pose, portals: &[Portal], target: Vec2, r_min: f64) -> Option<Trajectory> {
    let pulled = pull(start.position, portals, target);
    let nominal = Nominal::new(&pulled, portals);
    let mut memo = LegMemo::default();
    let windows: Vec<[Vec2; 2]> = portals.iter().map(|p| p.window).collect();
    let window_hashes = memo::WindowHashes::new(&windows);
    let b = Builder { start, portals, target, r_min, airspace: &OpenAirspace, memo: std::cell::RefCell::new(&mut memo), windows: &windows, window_hashes };
    let mut t = Trajectory::empty(start);
    let mut a = start;
    let mut lo = 0;
    let keys = (0..portals.len()).filter(|&w| nominal.corner[w]);
    for w in keys.map(Some).chain(std::iter::once(None)) {
        let (end, hi) = match w {
            Some(w) => (End::Pose(nominal.pose(portals, w)), w),
            None => (End::Target, portals.len()),
        };
        let leg = b.leg(a, end, lo..hi, None)?;
        let e = leg.seg.end();
        t.push_segment(&leg.seg, e.position, w.map(|_| e.heading));
        a = e;
        lo = hi + 1;
    }
    Some(t)
}

/// The corridor trajectory of SPEC §5.1 from `start` through the windows of `portals` to
/// `target`, never turning tighter than `r_min` (m), keeping out of what `airspace` forbids
/// wherever it can (see the module docs).
pub fn corridor_route(start: Pose, portals: &[Portal], target: Vec2, r_min: f64, airspace: &dyn Airspace) -> CorridorRoute {
    corridor_route_with(start, portals, target, r_min, airspace, &mut LegMemo::default())
}

/// [`corridor_route`] with the legs of `memo`, kept from earlier constructions for the same UAV:
/// the same route, bit for bit, computing only the legs the memo does not hold (see [`memo`]).
/// The caller keeps `memo` valid for `airspace` ([`LegMemo::invalidate`]); afterwards it holds
/// the legs this construction asked for.
pub fn corridor_route_with(
    start: Pose,
    portals: &[Portal],
    target: Vec2,
    r_min: f64,
    airspace: &dyn Airspace,
    memo: &mut LegMemo,
) -> CorridorRoute {
    let windows: Vec<[Vec2; 2]> = portals.iter().map(|p| p.window).collect();
    memo.begin();
    let route = build(start, portals, target, r_min, airspace, memo, &windows);
    memo.retain_last(windows);
    route
}

/// The construction; `windows` are those of `portals`, in order.
fn build(
    start: Pose,
    portals: &[Portal],
    target: Vec2,
    r_min: f64,
    airspace: &dyn Airspace,
    memo: &mut LegMemo,
    windows: &[[Vec2; 2]],
) -> CorridorRoute {
    let pulled = pull(start.position, portals, target);
    let window_hashes = memo::WindowHashes::new(windows);
    let b = Builder { start, portals, target, r_min, airspace, memo: std::cell::RefCell::new(memo), windows, window_hashes };
    let k = portals.len();
    if k == 0 && start.position == target {
        return CorridorRoute { trajectory: Trajectory::empty(start), waypoints: Vec::new(), pulled_length: 0.0, repaired_stages: 0 };
    }

    let Nominal { corner, direction, t: nominal_t } = Nominal::new(&pulled, portals);
    let at_param = |w: usize, t: f64| window_point(&portals[w], t);
    let nominal = |w: usize| Pose::new(at_param(w, nominal_t[w]), direction[w]);

    // Stage list: None = the start, Some(w) = window w; the target is the end.
    // Nominal chain over the corners.
    let keys: Vec<usize> = (0..k).filter(|&w| corner[w]).collect();
    let mut hot = vec![false; k];
    {
        let mut prev: Option<usize> = None;
        let mut ends: Vec<Option<usize>> = keys.iter().map(|&w| Some(w)).collect();
        ends.push(None);
        for &next in &ends {
            let a = prev.map_or(start, nominal);
            let (bend, bpos, range) = match next {
                Some(w) => (End::Pose(nominal(w)), nominal(w).position, prev.map_or(0, |p| p + 1)..w),
                None => (End::Target, target, prev.map_or(0, |p| p + 1)..k),
            };
            let chord = a.position.dist(bpos);
            let good = b.leg(a, bend, range.clone(), None).is_some_and(|l| {
                l.cost.keep_out <= KEEP_OUT_EPS && l.cost.length <= chord * (1.0 + EXCESS_REL) + EXCESS_ABS * r_min
            });
            if !good {
                let lo = prev.unwrap_or(0);
                let hi = next.unwrap_or(k.saturating_sub(1));
                for h in hot.iter_mut().take(hi + 1).skip(lo) {
                    *h = true;
                }
            }
            prev = next;
        }
    }

    // Stages: the corners and the hot windows, in order, with their states.
    let stage_windows: Vec<usize> = (0..k).filter(|&w| corner[w] || hot[w]).collect();
    let states: Vec<Vec<(f64, f64)>> = stage_windows
        .iter()
        .map(|&w| {
            let t0 = nominal_t[w];
            let mut v = vec![(t0, direction[w])];
            if hot[w] {
                let mut ts = vec![t0];
                for f in POINT_FRACTIONS {
                    for end in [0.0, 1.0] {
                        let t = t0 + (end - t0) * f;
                        if (t - t0).abs() > 1e-6 {
                            ts.push(t);
                        }
                    }
                }
                ts.truncate(3);
                for &t in &ts {
                    let headings = if t == t0 { HEADING_OFFSETS.len() } else { OFF_CROSSING_HEADINGS };
                    for (j, &dh) in HEADING_OFFSETS.iter().enumerate().take(headings) {
                        if t == t0 && j == 0 {
                            continue;
                        }
                        v.push((t, wrap_angle(direction[w] + dh)));
                    }
                }
            }
            v
        })
        .collect();
    let n_st = stage_windows.len();
    let pose_of = |s: usize, j: usize| -> Pose {
        let (t, h) = states[s][j];
        Pose::new(at_param(stage_windows[s], t), h)
    };
    let repaired_stages = stage_windows.iter().filter(|&&w| hot[w]).count();

    // Dynamic programme over stages (index 0 = the start, 1..=n_st = stages, n_st + 1 = target).
    let mut best: Vec<Vec<(Cost, usize, usize)>> = Vec::with_capacity(n_st + 2);
    best.push(vec![(Cost::ZERO, usize::MAX, usize::MAX)]);
    for s in 0..n_st {
        best.push(vec![(Cost::INF, usize::MAX, usize::MAX); states[s].len()]);
    }
    best.push(vec![(Cost::INF, usize::MAX, usize::MAX)]);
    let first_window = |node: usize| if node == 0 { 0 } else { stage_windows[node - 1] + 1 };
    let mut order: Vec<(f64, usize)> = Vec::new();
    let mut from_poses: Vec<Pose> = Vec::new();
    for from in 0..=n_st {
        let n_from = best[from].len();
        from_poses.clear();
        from_poses.extend((0..n_from).map(|a| if from == 0 { start } else { pose_of(from - 1, a) }));
        // Successors: the next stage, and up to MAX_SKIP more while the skipped ones are hot
        // (nominal-to-nominal legs between consecutive corners are always included).
        let mut to = from + 1;
        let mut skipped_hot = 0;
        loop {
            let to_window = if to <= n_st { Some(stage_windows[to - 1]) } else { None };
            let n_to = if to <= n_st { states[to - 1].len() } else { 1 };
            for bj in 0..n_to {
                let (bend, range) = match to_window {
                    Some(w) => (End::Pose(pose_of(to - 1, bj)), first_window(from)..w),
                    None => (End::Target, first_window(from)..k),
                };
                let to_pos = match bend {
                    End::Pose(p) => p.position,
                    End::Target => target,
                };
                // The chord bounds the leg from below. Candidates are tried in order of that
                // bound (cost so far plus chord; ties by state): the best is usually among the
                // first, and the bound then ends most others before any Dubins path is computed.
                order.clear();
                order.extend(
                    (0..n_from)
                        .filter(|&a| !best[from][a].0.keep_out.is_infinite())
                        .map(|a| (best[from][a].0.length + to_pos.dist(from_poses[a].position), a)),
                );
                order.sort_unstable_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
                for &(bound, a) in &order {
                    let c0 = best[from][a].0;
                    if !(Cost { keep_out: c0.keep_out, length: bound }).less(best[to][bj].0) {
                        continue;
                    }
                    let Some(leg_cost) = b.leg_within(from_poses[a], bend, range.clone(), c0, best[to][bj].0) else {
                        continue;
                    };
                    let c = c0.add(leg_cost);
                    if c.less(best[to][bj].0) {
                        best[to][bj] = (c, from, a);
                    }
                }
            }
            if to > n_st {
                break;
            }
            let w = stage_windows[to - 1];
            if !hot[w] {
                break;
            }
            skipped_hot += 1;
            if skipped_hot > MAX_SKIP {
                // The nominal leg to the next corner (or the target), beyond the skips: the
                // nominal chain stays a candidate of the programme.
                let is_key = |node: usize| node == 0 || corner[stage_windows[node - 1]];
                if is_key(from) {
                    let next = (to..=n_st).find(|&t| corner[stage_windows[t - 1]]).unwrap_or(n_st + 1);
                    let pa = if from == 0 { start } else { pose_of(from - 1, 0) };
                    let (bend, range) = if next <= n_st {
                        (End::Pose(pose_of(next - 1, 0)), first_window(from)..stage_windows[next - 1])
                    } else {
                        (End::Target, first_window(from)..k)
                    };
                    if let Some(leg) = b.leg(pa, bend, range, None) {
                        let c = best[from][0].0.add(leg.cost);
                        if c.less(best[next][0].0) {
                            best[next][0] = (c, from, 0);
                        }
                    }
                }
                break;
            }
            to += 1;
        }
    }
    // Backtrack.
    let mut chain: Vec<(usize, usize)> = Vec::new(); // (node, state)
    let (mut node, mut st) = (n_st + 1, 0usize);
    while node != 0 {
        chain.push((node, st));
        let (_, pn, ps) = best[node][st];
        if pn == usize::MAX {
            break;
        }
        node = pn;
        st = ps;
    }
    chain.reverse();
    // The pinned poses of the chain (window, pose), then the target.
    let mut pins: Vec<(usize, f64, f64)> = chain
        .iter()
        .filter(|&&(n, _)| n >= 1 && n <= n_st)
        .map(|&(n, j)| (stage_windows[n - 1], states[n - 1][j].0, states[n - 1][j].1))
        .collect();

    // Refinement: coordinate descent on the pins' window position and heading.
    let pin_pose = |p: &(usize, f64, f64)| Pose::new(at_param(p.0, p.1), p.2);
    let leg_cost = |pins: &[(usize, f64, f64)], i: usize, base: Cost, bound: Cost| -> Option<Cost> {
        // Leg i: from pin i − 1 (or the start) to pin i (or the target).
        let a = if i == 0 { start } else { pin_pose(&pins[i - 1]) };
        let lo = if i == 0 { 0 } else { pins[i - 1].0 + 1 };
        let (bend, hi) = match pins.get(i) {
            Some(p) => (End::Pose(pin_pose(p)), p.0),
            None => (End::Target, k),
        };
        b.leg_within(a, bend, lo..hi, base, bound)
    };
    let mut legs: Vec<Option<Cost>> = (0..=pins.len()).map(|i| leg_cost(&pins, i, Cost::ZERO, Cost::INF)).collect();
    let mut step = REFINE_STEP;
    for _ in 0..REFINE_ROUNDS {
        for i in 0..pins.len() {
            let (Some(x), Some(y)) = (legs[i], legs[i + 1]) else { continue };
            let mut cur = x.add(y);
            let chord = {
                let a = if i == 0 { start.position } else { pin_pose(&pins[i - 1]).position };
                let c = pins.get(i + 1).map_or(target, |p| pin_pose(p).position);
                let m = pin_pose(&pins[i]).position;
                a.dist(m) + m.dist(c)
            };
            // Only where a leg is hot, keeps out, or costs more than REFINE_EXCESS over its chords:
            // a gentle corner's nominal pose is all but optimal already.
            let near_hot = hot[pins[i].0] || (i > 0 && hot[pins[i - 1].0]) || pins.get(i + 1).is_some_and(|p| hot[p.0]);
            if cur.keep_out <= KEEP_OUT_EPS && !near_hot && cur.length <= chord * (1.0 + REFINE_EXCESS) {
                continue;
            }
            for (dt, dh) in [(step.0, 0.0), (-step.0, 0.0), (0.0, step.1), (0.0, -step.1)] {
                let old = pins[i];
                let cand = (old.0, (old.1 + dt).clamp(0.0, 1.0), wrap_angle(old.2 + dh));
                if cand == old {
                    continue;
                }
                pins[i] = cand;
                let better = leg_cost(&pins, i, Cost::ZERO, cur)
                    .and_then(|nx| leg_cost(&pins, i + 1, nx, cur).map(|ny| (nx, ny)))
                    .filter(|(nx, ny)| nx.add(*ny).less(cur));
                match better {
                    Some((nx, ny)) => {
                        legs[i] = Some(nx);
                        legs[i + 1] = Some(ny);
                        cur = nx.add(ny);
                    }
                    None => pins[i] = old,
                }
            }
        }
        step = (0.5 * step.0, 0.5 * step.1);
    }

    // Assemble: every leg, cut where it crosses the windows it skips.
    let mut trajectory = Trajectory::with_capacity(start, k + 1);
    let mut waypoints = Vec::with_capacity(k);
    let mut crossings = Vec::new();
    let mut a = start;
    let mut lo = 0usize;
    for i in 0..=pins.len() {
        let (bend, hi) = match pins.get(i) {
            Some(p) => (End::Pose(pin_pose(p)), p.0),
            None => (End::Target, k),
        };
        let Some(leg) = b.leg(a, bend, lo..hi, Some(&mut crossings)) else {
            // Not reachable (every DP leg was checked); keep the trajectory whole regardless.
            return fallback_route(&b, &pulled, &nominal);
        };
        let mut cuts: Vec<(f64, usize)> = crossings.iter().copied().zip(lo..hi).collect();
        cuts.sort_by(|x, y| x.0.total_cmp(&y.0));
        let mut from_s = 0.0;
        let mut from_pose = a;
        for &(s, w) in &cuts {
            let piece = sub_segment(&leg.seg, from_pose, from_s, s);
            let end = piece.end();
            trajectory.push_segment(&piece, end.position, Some(end.heading));
            waypoints.push(waypoint(&portals[w], end));
            from_s = s;
            from_pose = end;
        }
        let total = leg.seg.length();
        let rest = sub_segment(&leg.seg, from_pose, from_s, total);
        match pins.get(i) {
            Some(p) => {
                let pose = pin_pose(p);
                trajectory.push_segment(&rest, pose.position, Some(pose.heading));
                waypoints.push(waypoint(&portals[p.0], rest.end()));
                a = rest.end();
                lo = p.0 + 1;
            }
            None => trajectory.push_segment(&rest, target, None),
        }
    }
    CorridorRoute { trajectory, waypoints, pulled_length: pulled.length, repaired_stages }
}

/// A Dubins chain through every window's nominal pose: always passes every window. Used only if
/// the assembly could not reproduce a leg it had evaluated.
fn fallback_route(b: &Builder<'_>, pulled: &Pulled, nominal: &dyn Fn(usize) -> Pose) -> CorridorRoute {
    let mut trajectory = Trajectory::empty(b.start);
    let mut waypoints = Vec::with_capacity(b.portals.len());
    let mut a = b.start;
    for (w, p) in b.portals.iter().enumerate() {
        let pose = nominal(w);
        let seg = dubins_shortest(a, pose, b.r_min);
        trajectory.push_segment(&seg, pose.position, Some(pose.heading));
        waypoints.push(waypoint(p, seg.end()));
        a = seg.end();
    }
    let seg = dubins_to_point(a, b.target, b.r_min);
    trajectory.push_segment(&seg, b.target, None);
    CorridorRoute { trajectory, waypoints, pulled_length: pulled.length, repaired_stages: b.portals.len() }
}

fn waypoint(p: &Portal, at: Pose) -> Waypoint {
    Waypoint { position: at.position, edge: p.edge, window: p.window, midpoint: p.midpoint, heading: at.heading }
}

/// The part of `seg` between arc lengths `s0` and `s1` (m), as a segment starting at `from`
/// (the pose at `s0`), with the same construction.
fn sub_segment(seg: &Segment, from: Pose, s0: f64, s1: f64) -> Segment {
    let mut out = Segment::new(seg.construction, from);
    let mut offset = 0.0;
    for p in seg.pieces() {
        let (a, b) = (offset, offset + p.length);
        let lo = a.max(s0);
        let hi = b.min(s1);
        if hi > lo {
            out.push(hi - lo, p.curvature);
        }
        offset = b;
    }
    out
}

mod memo;
pub use memo::LegMemo;
#[cfg(test)]
mod tests;
