//! The next pop-up detections without a scan of every pop-up at every event.
//!
//! # Method
//!
//! A flying UAV's trajectory is fixed until a decision gives it a new one, so the first sensor
//! crossing of each pop-up by that flight is fixed too: it is computed once per flight
//! ([`Sensing::set_flight`]) and kept in a list sorted by time. The next detection is then the
//! front of the UAVs' lists (entries of pop-ups that became known meanwhile are dropped there),
//! and the next timed pop-up the front of one list sorted by time.
//!
//! Only pop-ups near the flight are tried: untimed pop-ups sit in a uniform grid
//! ([`PopupGrid`]), and each piece asks for the cells its bounding box, grown by the sensor
//! range, overlaps. A flight change thus costs about the number of pop-ups within sensor range
//! of the new route, and an event about the number of flying UAVs; before, every event tried
//! every pop-up against every flying UAV's remaining pieces (O(pop-ups × UAVs × pieces) per
//! event, O(pop-ups²) over a run with many detections).
//!
//! The times are those the full scan computed (the same [`super::crossing`] solutions from the
//! same instant), and ties resolve the same way (by pop-up index; the lowest UAV index detects).

use crate::geom::Vec2;
use crate::scenario::Popup;
use crate::trajectory::Piece;

/// Mean number of untimed pop-ups per grid cell.
const POPUPS_PER_CELL: f64 = 2.0;

/// A uniform grid over the untimed pop-ups' bounding box, cells in compressed rows.
#[derive(Clone, Debug)]
pub(super) struct PopupGrid {
    min: Vec2,
    /// Cell side (m), > 0.
    cell: f64,
    nx: usize,
    ny: usize,
    /// Per cell `c`: `items[start[c]..start[c + 1]]` are its pop-up indices, ascending.
    start: Vec<u32>,
    items: Vec<u32>,
}

impl PopupGrid {
    /// The grid of the pop-ups `ids` (indices into `popups`).
    fn new(popups: &[Popup], ids: &[usize]) -> Self {
        let (mut lo, mut hi) = (Vec2::new(f64::INFINITY, f64::INFINITY), Vec2::new(f64::NEG_INFINITY, f64::NEG_INFINITY));
        for &k in ids {
            let p = popups[k].position;
            lo = Vec2::new(lo.x.min(p.x), lo.y.min(p.y));
            hi = Vec2::new(hi.x.max(p.x), hi.y.max(p.y));
        }
        if ids.is_empty() {
            return PopupGrid { min: Vec2::ZERO, cell: 1.0, nx: 1, ny: 1, start: vec![0, 0], items: Vec::new() };
        }
        let size = hi - lo;
        let cells = (ids.len() as f64 / POPUPS_PER_CELL).max(1.0);
        let mut cell = (size.x.max(f64::MIN_POSITIVE) * size.y.max(f64::MIN_POSITIVE) / cells).sqrt();
        // Degenerate (collinear or coincident) pop-ups: cells along the longer side.
        cell = cell.max(size.x.max(size.y) / cells).max(f64::MIN_POSITIVE);
        let count = |extent: f64| ((extent / cell).floor() as usize).saturating_add(1).min(ids.len().max(1));
        let (nx, ny) = (count(size.x), count(size.y));
        let mut grid = PopupGrid { min: lo, cell, nx, ny, start: vec![0; nx * ny + 1], items: vec![0; ids.len()] };
        for &k in ids {
            let c = grid.cell_of(popups[k].position);
            grid.start[c + 1] += 1;
        }
        for c in 0..nx * ny {
            grid.start[c + 1] += grid.start[c];
        }
        let mut fill = grid.start.clone();
        for &k in ids {
            let c = grid.cell_of(popups[k].position);
            grid.items[fill[c] as usize] = k as u32;
            fill[c] += 1;
        }
        grid
    }

    fn index(&self, v: f64, lo: f64, n: usize) -> usize {
        let i = ((v - lo) / self.cell).floor();
        if i >= 0.0 { (i as usize).min(n - 1) } else { 0 }
    }

    fn cell_of(&self, p: Vec2) -> usize {
        self.index(p.y, self.min.y, self.ny) * self.nx + self.index(p.x, self.min.x, self.nx)
    }

    /// Call `f` with every pop-up in a cell that meets the box `[lo, hi]`.
    fn for_each_in(&self, lo: Vec2, hi: Vec2, mut f: impl FnMut(usize)) {
        let (x0, x1) = (self.index(lo.x, self.min.x, self.nx), self.index(hi.x, self.min.x, self.nx));
        let (y0, y1) = (self.index(lo.y, self.min.y, self.ny), self.index(hi.y, self.min.y, self.ny));
        for y in y0..=y1 {
            let row = y * self.nx;
            let (a, b) = (self.start[row + x0] as usize, self.start[row + x1 + 1] as usize);
            for &k in &self.items[a..b] {
                f(k as usize);
            }
        }
    }
}

/// A conservative bounding box of a piece: its chord's box grown by half its length (every
/// point of a piece is within half its length of one of its ends), and for an arc no larger
/// than its circle's box.
fn piece_box(p: &Piece) -> (Vec2, Vec2) {
    let (a, b) = (p.start, p.end().position);
    let h = 0.5 * p.length;
    let mut lo = Vec2::new(a.x.min(b.x) - h, a.y.min(b.y) - h);
    let mut hi = Vec2::new(a.x.max(b.x) + h, a.y.max(b.y) + h);
    if let Some(c) = p.center() {
        let r = p.radius();
        lo = Vec2::new(lo.x.max(c.x - r), lo.y.max(c.y - r));
        hi = Vec2::new(hi.x.min(c.x + r), hi.y.min(c.y + r));
    }
    (lo, hi)
}

/// One UAV's pending crossings: `(time, pop-up)` ascending, the front at `next`.
#[derive(Clone, Debug, Default)]
struct Pending {
    list: Vec<(f64, usize)>,
    next: usize,
}

/// The detection schedule of a simulation (module docs).
#[derive(Clone, Debug)]
pub(super) struct Sensing {
    grid: PopupGrid,
    /// Timed pop-ups `(time, index)` ascending; those before `timed_next` are known.
    timed: Vec<(f64, usize)>,
    timed_next: usize,
    per_uav: Vec<Pending>,
    /// Per pop-up: the last [`Sensing::set_flight`] that tried it (deduplicates across pieces).
    stamp: Vec<u32>,
    generation: u32,
}

impl Sensing {
    /// The schedule of `popups` for `n_uavs` UAVs, none flying yet.
    pub(super) fn new(popups: &[Popup], n_uavs: usize) -> Self {
        let untimed: Vec<usize> = (0..popups.len()).filter(|&k| popups[k].time.is_none()).collect();
        let mut timed: Vec<(f64, usize)> =
            popups.iter().enumerate().filter_map(|(k, p)| p.time.map(|t| (t, k))).collect();
        timed.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        Sensing {
            grid: PopupGrid::new(popups, &untimed),
            timed,
            timed_next: 0,
            per_uav: vec![Pending::default(); n_uavs],
            stamp: vec![0; popups.len()],
            generation: 0,
        }
    }

    /// UAV `i` flies a new trajectory from arc length `s_now`: its pending crossings become
    /// those `crossing(k)` gives for the unknown untimed pop-ups within `range` of the pieces
    /// not yet flown (`pieces`: start arc length and piece).
    pub(super) fn set_flight(
        &mut self,
        i: usize,
        pieces: &[(f64, Piece)],
        s_now: f64,
        range: f64,
        known: &[bool],
        mut crossing: impl FnMut(usize) -> Option<f64>,
    ) {
        let pending = &mut self.per_uav[i];
        pending.list.clear();
        pending.next = 0;
        if !(range > 0.0) {
            return;
        }
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            self.stamp.fill(0);
            self.generation = 1;
        }
        let g = self.generation;
        let mut near: Vec<usize> = Vec::new();
        for (o, p) in pieces {
            if o + p.length < s_now {
                continue;
            }
            let (lo, hi) = piece_box(p);
            let (lo, hi) = (Vec2::new(lo.x - range, lo.y - range), Vec2::new(hi.x + range, hi.y + range));
            let stamp = &mut self.stamp;
            self.grid.for_each_in(lo, hi, |k| {
                if stamp[k] != g && !known[k] {
                    stamp[k] = g;
                    near.push(k);
                }
            });
        }
        near.sort_unstable();
        let pending = &mut self.per_uav[i];
        pending.list.extend(near.into_iter().filter_map(|k| crossing(k).map(|t| (t, k))));
        pending.list.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    }

    /// The earliest pending detection of UAV `i` (dropping known pop-ups from the front).
    fn front(&mut self, i: usize, known: &[bool]) -> Option<f64> {
        let p = &mut self.per_uav[i];
        while p.next < p.list.len() && known[p.list[p.next].1] {
            p.next += 1;
        }
        p.list.get(p.next).map(|e| e.0)
    }

    /// The earliest time of a pending timed pop-up or a sensor detection by one of `flying`
    /// (ascending), from `now`, with every candidate at that time: `(pop-up, Some(uav))` for a
    /// detection (the lowest-index UAV that crosses it then), `(pop-up, None)` for a timed one;
    /// ascending by pop-up.
    pub(super) fn next(&mut self, now: f64, flying: &[usize], known: &[bool]) -> (f64, Vec<(usize, Option<usize>)>) {
        let mut best = f64::INFINITY;
        if let Some(&(t, _)) = self.timed.get(self.timed_next) {
            best = best.min(t.max(now));
        }
        for &i in flying {
            if let Some(t) = self.front(i, known) {
                best = best.min(t);
            }
        }
        let mut out: Vec<(usize, Option<usize>)> = Vec::new();
        if !best.is_finite() {
            return (best, out);
        }
        for &(t, k) in &self.timed[self.timed_next..] {
            if t.max(now) != best {
                break;
            }
            out.push((k, None));
        }
        for &i in flying {
            let p = &self.per_uav[i];
            for &(t, k) in &p.list[p.next..] {
                if t != best {
                    break;
                }
                if !known[k] {
                    out.push((k, Some(i)));
                }
            }
        }
        // One entry per pop-up: the lowest-index UAV (flying is ascending, so the first pushed).
        out.sort_by_key(|&(k, by)| (k, by.map_or(0, |i| i + 1)));
        out.dedup_by_key(|e| e.0);
        (best, out)
    }

    /// One more pop-up, index `k` (the next one), timed at `t` (s), not known yet: it joins the
    /// timed list where [`Sensing::new`] would have put it. `t` must not be before a timed
    /// pop-up already known (it is placed after them).
    pub(super) fn add_timed(&mut self, k: usize, t: f64) {
        debug_assert_eq!(k, self.stamp.len(), "pop-ups are added in index order");
        self.stamp.push(0);
        let at = self.timed.partition_point(|&(a, j)| a.total_cmp(&t).then(j.cmp(&k)).is_lt());
        self.timed.insert(at.max(self.timed_next), (t, k));
    }

    /// Move the timed front past the timed pop-ups that are known now.
    pub(super) fn mark_known(&mut self, known: &[bool]) {
        while self.timed_next < self.timed.len() && known[self.timed[self.timed_next].1] {
            self.timed_next += 1;
        }
    }
}
