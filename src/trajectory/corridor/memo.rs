//! Memo of the legs corridor constructions have evaluated, within one construction and, kept by
//! the caller, from one decision to the next.
//!
//! The construction asks for the same leg several times: the nominal chain's legs are checked
//! for quality, are candidates of the repair programme, seed the refinement, and are cut into
//! the trajectory at assembly. A UAV replanned after a pop-up asks again for most of the legs of
//! its previous construction: its path beyond the first corners is usually the same corridor.
//!
//! A leg is a pure function of its ends (a pose, and a pose or the target), `r_min`, the windows
//! it skips and the airspace. The memo keys it on the exact bits of the first three and a hash
//! of the windows, and stores the windows to compare on every hit (a hash collision is a miss,
//! never a wrong leg). Its Dubins segment and window crossings do not depend on the airspace;
//! its keep-out length does, and [`LegMemo::invalidate`] forgets it for every leg whose box meets
//! a triangle whose keep-out status changed. The keep-out length of a leg is a sum over the
//! triangles it meets in an order that does not depend on the rest of the airspace
//! ([`crate::airspace::NoFlyIndex`]), so a leg meeting no changed triangle has the same keep-out
//! length to the last bit. The memo therefore answers exactly what evaluating the leg would, and
//! a construction with a kept memo is the construction without it, bit for bit.

use super::{Cost, End};
use crate::geom::{Pose, Vec2};
use crate::trajectory::Segment;
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// A leg's identity: its start pose, its end (pose or target), `r_min` and the hash of the skipped
/// windows ([`WindowHashes::run`]), as bits.
pub(super) type Key = [u64; 8];

/// The key of the leg from `a` to `b` (the target `target` for [`End::Target`]) at `r_min`
/// skipping windows whose run hashes to `windows`, and the key's hash.
pub(super) fn key(a: Pose, b: End, target: Vec2, r_min: f64, windows: u64) -> (u64, Key) {
    let (tag, b) = match b {
        End::Pose(p) => (0, [p.position.x.to_bits(), p.position.y.to_bits(), p.heading.to_bits()]),
        End::Target => (1, [target.x.to_bits(), target.y.to_bits(), 0]),
    };
    let key = [a.position.x.to_bits(), a.position.y.to_bits(), a.heading.to_bits(), tag ^ (r_min.to_bits() << 1), b[0], b[1], b[2], windows];
    (hash(&key), key)
}

/// The hash of a [`Key`] (its slot in [`LegMemo::slots`]).
pub(super) fn hash(key: &Key) -> u64 {
    let mut f = KeyHasher(0);
    for &w in key {
        f.write_u64(w);
    }
    f.finish()
}

/// Hashes of the runs of a construction's windows, each in O(1) (a leg may skip hundreds of
/// windows, and is looked up several times): a polynomial hash modulo 2^64 of the windows'
/// own hashes, from prefix sums. The hash of a run depends on its windows only, not on where
/// it lies in the list, so runs of two constructions compare. Not collision-free, and not
/// relied on: a hit compares the windows themselves ([`same_leg`]).
pub(super) struct WindowHashes {
    /// `prefix[i]`: the hash of `windows[..i]`.
    prefix: Vec<u64>,
    /// `pow[n] = BASE^n`.
    pow: Vec<u64>,
}

/// The polynomial's base (odd, so its powers never vanish modulo 2^64).
const BASE: u64 = 0x9e37_79b9_7f4a_7c15;

impl WindowHashes {
    pub(super) fn new(windows: &[[Vec2; 2]]) -> WindowHashes {
        let mut prefix = Vec::with_capacity(windows.len() + 1);
        let mut pow = Vec::with_capacity(windows.len() + 1);
        let (mut h, mut p) = (0u64, 1u64);
        prefix.push(h);
        pow.push(p);
        for w in windows {
            let mut f = KeyHasher(0x243f_6a88_85a3_08d3);
            for q in w {
                f.write_u64(q.x.to_bits());
                f.write_u64(q.y.to_bits());
            }
            h = h.wrapping_mul(BASE).wrapping_add(f.finish());
            p = p.wrapping_mul(BASE);
            prefix.push(h);
            pow.push(p);
        }
        WindowHashes { prefix, pow }
    }

    /// The hash of `windows[run]`, its length mixed in.
    pub(super) fn run(&self, run: std::ops::Range<usize>) -> u64 {
        let n = run.end - run.start;
        let h = self.prefix[run.end].wrapping_sub(self.prefix[run.start].wrapping_mul(self.pow[n]));
        let mut f = KeyHasher(h);
        f.write_u64(n as u64);
        f.finish()
    }
}

/// What is known of a leg: its Dubins segment and box, where the windows it skips are, and once
/// its crossing and keep-out tests ran, their outcome (`None` if it misses a skipped window;
/// else its cost, where its crossings are stored in [`LegMemo::crossings`], and whether the
/// keep-out length is complete or only a lower bound past the limit the test was given).
#[derive(Clone, Copy, Debug)]
pub(super) struct Entry {
    /// The full key (the map is keyed by its hash).
    pub key: Key,
    pub seg: Segment,
    /// The segment's length (m).
    pub length: f64,
    pub tested: Option<Option<(Cost, usize, usize, bool)>>,
    /// Box `[x0, y0, x1, y1]` of the segment's pieces (m).
    pub bbox: [f64; 4],
    /// Its skipped windows: `windows[at..at + n]` of the construction that last asked for it
    /// (the current one's if `used` is its generation, else [`LegMemo::windows`]).
    pub windows_at: u32,
    pub windows_n: u32,
    /// The construction that last asked for it ([`LegMemo::generation`]).
    pub used: u32,
}

/// Legs evaluated by corridor constructions: one construction's, or kept by a caller from one
/// decision to the next for one UAV (see the module docs). Answers are exact either way.
#[derive(Clone, Debug, Default)]
pub struct LegMemo {
    /// The legs, in the order they were first asked for.
    pub(super) entries: Vec<Entry>,
    /// Per hash of a [`Key`] (hashed once more by the identity hasher): its leg in `entries`.
    /// The legs live apart from the table so that growing it moves 12-byte slots, not the
    /// legs (a few hundred bytes each): a table of legs grown by doubling moved them eight
    /// times and faulted in fresh pages each time, a quarter of the legs' lookups in a plan,
    /// while a vector of them grows in place.
    pub(super) slots: HashMap<u64, u32, BuildHasherDefault<IdentityHasher>>,
    /// Crossing arc lengths of the tested legs, each leg's run contiguous.
    pub(super) crossings: Vec<f64>,
    /// The windows of the last construction, where the kept entries' skipped windows are.
    pub(super) windows: Vec<[Vec2; 2]>,
    /// The current construction's number.
    pub(super) generation: u32,
    /// Legs found here (not evaluated) since the memo was made: a diagnostic.
    pub(super) hits: u64,
}

/// Whether entry `e` is the leg of `key` skipping `current[skipped]`: the key, and the windows
/// compared bit for bit (`e`'s are in `current` if the construction `generation` asked for it
/// already, else in `kept`, the last construction's).
pub(super) fn same_leg(
    kept: &[[Vec2; 2]],
    current: &[[Vec2; 2]],
    generation: u32,
    e: &Entry,
    key: &Key,
    skipped: std::ops::Range<usize>,
) -> bool {
    if e.key != *key || e.windows_n as usize != skipped.len() {
        return false;
    }
    let (at, n) = (e.windows_at as usize, e.windows_n as usize);
    let stored = if e.used == generation {
        if at == skipped.start {
            return true;
        }
        &current[at..at + n]
    } else {
        &kept[at..at + n]
    };
    let bits = |w: &[Vec2; 2]| [w[0].x.to_bits(), w[0].y.to_bits(), w[1].x.to_bits(), w[1].y.to_bits()];
    stored.iter().zip(&current[skipped]).all(|(s, w)| bits(s) == bits(w))
}

impl LegMemo {

    /// Legs answered from the memo instead of evaluated, over its lifetime.
    pub fn hits(&self) -> u64 {
        self.hits
    }

    /// Number of legs held.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether no leg is held.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Starts a construction: legs asked for from now on are marked as this construction's.
    pub(super) fn begin(&mut self) {
        self.generation = self.generation.wrapping_add(1);
    }

    /// Keeps only the legs the last construction asked for (a kept memo holds one route's
    /// worth), with that construction's `windows` (where their skipped windows are), compacting
    /// the crossing runs when the dropped ones are most of them.
    pub(super) fn retain_last(&mut self, windows: Vec<[Vec2; 2]>) {
        let generation = self.generation;
        self.entries.retain(|e| e.used == generation);
        self.slots.clear();
        self.slots.extend(self.entries.iter().enumerate().map(|(i, e)| (hash(&e.key), i as u32)));
        self.windows = windows;
        // The crossing runs of the dropped legs are compacted away only once they are most of
        // the pool (a replan keeps most legs: copying the pool every time cost more).
        let live: usize = self.entries.iter().map(|e| if let Some(Some((_, _, n, _))) = e.tested { n } else { 0 }).sum();
        if self.crossings.len() <= 2 * live + 4096 {
            return;
        }
        let old_c = std::mem::take(&mut self.crossings);
        for e in &mut self.entries {
            if let Some(Some((cost, at, n, complete))) = e.tested {
                let moved = self.crossings.len();
                self.crossings.extend_from_slice(&old_c[at..at + n]);
                e.tested = Some(Some((cost, moved, n, complete)));
            }
        }
    }

    /// Forgets the tests (window crossings and keep-out length) of every leg whose box meets one
    /// of `changed` (boxes `[x0, y0, x1, y1]` of triangles whose keep-out status changed). The
    /// Dubins segments stay: they depend on the ends only. A keep-out length known only as a
    /// lower bound (a test stopped past its limit) stays too: it is used only where it decides
    /// in any order of summation, hence whatever the index (`PARTIAL_DEFLATION`).
    pub fn invalidate(&mut self, changed: &[[f64; 4]]) {
        if changed.is_empty() {
            return;
        }
        // The changes are mostly local (around a pop-up): their union box rejects most legs.
        let union = changed.iter().fold([f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY], |u, c| {
            [u[0].min(c[0]), u[1].min(c[1]), u[2].max(c[2]), u[3].max(c[3])]
        });
        for e in &mut self.entries {
            if e.tested.is_some() && boxes_meet(&union, &e.bbox) && changed.iter().any(|c| boxes_meet(c, &e.bbox)) {
                e.tested = None;
            }
        }
    }
}

fn boxes_meet(a: &[f64; 4], b: &[f64; 4]) -> bool {
    a[0] <= b[2] && b[0] <= a[2] && a[1] <= b[3] && b[1] <= a[3]
}

/// A multiply-rotate hasher for [`Key`]s (the keys are floating-point bits, not attacker input;
/// a collision costs a miss, never a wrong answer).
#[derive(Default)]
pub(super) struct KeyHasher(u64);

impl Hasher for KeyHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for chunk in bytes.chunks(8) {
            let mut w = [0u8; 8];
            w[..chunk.len()].copy_from_slice(chunk);
            self.write_u64(u64::from_le_bytes(w));
        }
    }
    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x517c_c1b7_2722_0a95);
    }
    fn write_usize(&mut self, x: usize) {
        self.write_u64(x as u64);
    }
}

/// The hasher of [`LegMemo::entries`]: their keys are hashes already.
#[derive(Default)]
pub(super) struct IdentityHasher(u64);

impl Hasher for IdentityHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = self.0.rotate_left(8) ^ u64::from(b);
        }
    }
    fn write_u64(&mut self, x: u64) {
        self.0 = x;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The hash of a run depends on its windows only: equal runs at different places of two
    /// lists hash alike, and changing, dropping or reordering a window changes the hash.
    #[test]
    fn run_hashes_follow_the_windows_not_their_place() {
        let w = |i: u32| [Vec2::new(f64::from(i), 1.0), Vec2::new(f64::from(i), 2.0 + f64::from(i))];
        let a: Vec<[Vec2; 2]> = (0..40).map(w).collect();
        let b: Vec<[Vec2; 2]> = (7..60).map(w).collect();
        let (ha, hb) = (WindowHashes::new(&a), WindowHashes::new(&b));
        for lo in 7..40 {
            for hi in lo..40 {
                assert_eq!(ha.run(lo..hi), hb.run(lo - 7..hi - 7), "run {lo}..{hi}");
            }
        }
        assert_ne!(ha.run(10..20), ha.run(10..21));
        assert_ne!(ha.run(10..20), ha.run(11..21));
        assert_ne!(ha.run(0..0), ha.run(0..1));
        let mut c = a.clone();
        c.swap(12, 13);
        assert_ne!(ha.run(10..20), WindowHashes::new(&c).run(10..20));
        c = a.clone();
        c[15][1].y = -0.0;
        assert_ne!(ha.run(10..20), WindowHashes::new(&c).run(10..20));
    }
}
