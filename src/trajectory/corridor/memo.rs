//! Memo of the legs one corridor construction has evaluated.
//!
//! The construction asks for the same leg several times: the nominal chain's legs are checked
//! for quality, are candidates of the repair programme, seed the refinement, and are cut into
//! the trajectory at assembly; the refinement's accepted legs are cut again at assembly. A leg is
//! a pure function of its ends, the windows it skips and the builder's fixed inputs (`r_min`, the
//! portals, the airspace), so the memo keys it on the exact bits of its ends and the skipped
//! range and returns what the first evaluation found: the answers, and so the trajectory, are
//! the same as without it, bit for bit.

use super::{Cost, End};
use crate::geom::Pose;
use crate::trajectory::Segment;
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};
use std::ops::Range;

/// A leg's identity: its start pose, its end (pose or target) and the skipped windows, as bits.
pub(super) type Key = [u64; 8];

/// The key of the leg from `a` to `b` skipping `skipped`.
pub(super) fn key(a: Pose, b: End, skipped: &Range<usize>) -> Key {
    let (tag, b) = match b {
        End::Pose(p) => (0, [p.position.x.to_bits(), p.position.y.to_bits(), p.heading.to_bits()]),
        End::Target => (1, [0; 3]),
    };
    [
        a.position.x.to_bits(),
        a.position.y.to_bits(),
        a.heading.to_bits(),
        tag,
        b[0],
        b[1],
        b[2],
        ((skipped.start as u64) << 32) ^ skipped.end as u64,
    ]
}

/// What is known of a leg: its Dubins segment, and once its crossing and keep-out tests ran,
/// their outcome (`None` if it misses a skipped window; else its cost, where its crossings are
/// stored in [`Memo::crossings`], and whether the keep-out length is complete or only a lower
/// bound past the limit the test was given).
#[derive(Clone, Copy, Debug)]
pub(super) struct Entry {
    pub seg: Segment,
    pub tested: Option<Option<(Cost, usize, usize, bool)>>,
}

/// The memo of one construction.
#[derive(Default)]
pub(super) struct Memo {
    pub entries: HashMap<Key, Entry, BuildHasherDefault<KeyHasher>>,
    /// Crossing arc lengths of the tested legs, each leg's run contiguous.
    pub crossings: Vec<f64>,
}

/// A multiply-rotate hasher for [`Key`]s (the keys are floating-point bits, not attacker input).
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
