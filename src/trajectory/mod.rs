//! Trajectory generation: SPEC §5, paper Section V (Eqs. 5–9) and its Appendix.
//!
//! A trajectory is a chain of [`Piece`]s — straight lines and circular arcs of the unicycle of
//! Eq. 5 at a constant turn rate — from the UAV's pose through every waypoint of its path to the
//! target. It is built one **segment** at a time:
//!
//! * Every waypoint (the midpoint of a Delaunay edge) gets the heading that crosses its edge
//!   orthogonally towards the next waypoint ([`waypoint_headings`]).
//! * Between two poses ([`segment_to_pose`], Fig. 5b): Eq. 7 (line, then the arc of the largest
//!   radius) or Eq. 8 (arc, then line) when the heading lines meet at a corner `D` ahead of `A`
//!   and behind `B`; two tangent arcs (Eq. 9), one at the limit turn rate, when that arc is
//!   tighter than `r_min` or there is no such corner; else the shortest Dubins path.
//! * To the target, with a free heading ([`segment_to_point`], Fig. 5a): one arc (Eq. 6), else
//!   the shortest curvature-bounded path to a point ([`dubins_to_point`], a CS or CC path).
//!
//! Every construction is **checked** before it is returned (radii `>= r_min`, non-negative
//! lengths, arcs of Eqs. 6–9 sweeping less than pi, pieces joined in position and heading, end at
//! `B` with `psi_B`, all to [`POSITION_TOLERANCE`] / [`HEADING_TOLERANCE`]); one that fails falls
//! through to the next, and the Dubins fallback always exists. A segment holds at most three
//! pieces in a fixed array, so building one allocates nothing.
//!
//! Names of constructions (FORMATS.md `construction`): `eq6`, `eq7`, `eq8`, `eq9`, and
//! `dubins-W` where `W` is the Dubins word: `LSL`, `RSR`, `LSR`, `RSL`, `RLR`, `LRL` between two
//! poses, `LS`, `RS`, `LR`, `RL` to a point with a free heading (`L` = left turn at the limit
//! rate, towards +psi; `R` = right; `S` = straight). A straight segment (equal headings, `B`
//! straight ahead) is recorded as `eq7` (its arc has zero length).
//!
//! ```
//! use uavcoop::geom::{Pose, Vec2};
//! use uavcoop::trajectory::{Trajectory, waypoint_headings};
//!
//! let start = Pose::new(Vec2::new(0.0, 0.0), 0.0);
//! let target = Vec2::new(2000.0, 600.0);
//! // One waypoint: the midpoint of a Delaunay edge from (900, -300) to (1000, 500).
//! let waypoints = waypoint_headings(
//!     &[(Vec2::new(950.0, 100.0), [Vec2::new(900.0, -300.0), Vec2::new(1000.0, 500.0)])],
//!     target,
//! );
//! let r_min = 100.0; // m
//! let t = Trajectory::generate(start, &waypoints, target, r_min);
//! t.check(r_min, start, target).unwrap();
//! t.check_waypoints(&waypoints).unwrap();
//! let mid = t.pose_at(0.5 * t.length());
//! assert!(mid.position.x > 0.0);
//! for piece in t.pieces() {
//!     println!("{:?} {} m, kappa {} 1/m, {}", piece.kind(), piece.length, piece.curvature, piece.construction);
//! }
//! ```
//!
//! Complexity: one segment costs O(1) (a few dozen trigonometric calls at most);
//! [`Trajectory::generate`] is O(waypoints); [`Trajectory::pose_at`] is O(log pieces).

mod construct;
pub mod corridor;
mod dubins;
mod piece;

pub use construct::{Eq78Failure, eq6, eq78, eq9, segment_to_point, segment_to_pose};
pub use dubins::{dubins_path, dubins_shortest, dubins_to_point, dubins_to_point_word};
pub use corridor::{Airspace, CorridorRoute, LegMemo, Portal, corridor_route, corridor_route_with, pull};
pub use piece::{Piece, PieceKind};

use crate::geom::{Pose, Vec2, wrap_angle};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::f64::consts::PI;
use std::fmt;
use std::ops::Range;
use std::str::FromStr;

/// Largest position error (m) a checked construction may have: at joins and at its end.
pub const POSITION_TOLERANCE: f64 = 1e-9;
/// Relative part of the position tolerance (per metre of `r_min` plus trajectory length): the
/// rounding of pieces whose radius or length is huge (`r_min = 1e9` m gives position errors of
/// order 1e-7 m), far below anything that could hide a gap.
pub const RELATIVE_POSITION_TOLERANCE: f64 = 1e-14;

/// The position tolerance (m) of a check at scale `scale` (m): [`POSITION_TOLERANCE`], or
/// [`RELATIVE_POSITION_TOLERANCE`] `· scale` where that is larger.
pub fn position_tolerance(scale: f64) -> f64 {
    let rel = RELATIVE_POSITION_TOLERANCE * scale;
    if rel.is_finite() { POSITION_TOLERANCE.max(rel) } else { POSITION_TOLERANCE }
}
/// Largest heading error (rad) a checked construction may have: at joins and at its end.
pub const HEADING_TOLERANCE: f64 = 1e-9;
/// Relative slack on the curvature bound: `|kappa| <= (1 + CURVATURE_TOLERANCE) / r_min`.
pub const CURVATURE_TOLERANCE: f64 = 1e-9;
/// Pieces shorter than this (m) are dropped from a segment (a heading change below 1e-14 rad
/// at `r_min >= 100 m`).
pub const MIN_PIECE_LENGTH: f64 = 1e-12;
/// Two headings closer than this (rad) are equal: Eqs. 7/8 then degenerate to a straight line
/// (when `B` lies on `A`'s heading line, within `POSITION_TOLERANCE / 10`) or do not exist.
pub const PARALLEL_TOLERANCE: f64 = 1e-12;
/// A computed turn within this (rad) of a full turn is a zero turn (rounding in `mod2pi`).
pub(crate) const ANGLE_SNAP: f64 = 1e-12;
/// Two circle centres closer than this (m) coincide; a point this close to a circle is on it.
pub(crate) const CENTER_TOLERANCE: f64 = 1e-10;

/// Maximum number of pieces in one segment (a CSC or CCC Dubins word).
pub const MAX_SEGMENT_PIECES: usize = 3;

/// A Dubins word: the sequence of turns (`L`eft, `R`ight at the limit rate) and `S`traight
/// lines of a shortest curvature-bounded path.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum DubinsWord {
    /// Left, straight, left (to a pose).
    Lsl,
    /// Right, straight, right (to a pose).
    Rsr,
    /// Left, straight, right (to a pose).
    Lsr,
    /// Right, straight, left (to a pose).
    Rsl,
    /// Right, left, right (to a pose).
    Rlr,
    /// Left, right, left (to a pose).
    Lrl,
    /// Left, straight (to a point, free final heading).
    Ls,
    /// Right, straight (to a point, free final heading).
    Rs,
    /// Left, right (to a point inside the left turning circle's reach, free final heading).
    Lr,
    /// Right, left (to a point, free final heading).
    Rl,
}

impl DubinsWord {
    /// The six words between two poses.
    pub const TO_POSE: [DubinsWord; 6] =
        [Self::Lsl, Self::Rsr, Self::Lsr, Self::Rsl, Self::Rlr, Self::Lrl];
    /// The four words to a point with a free final heading.
    pub const TO_POINT: [DubinsWord; 4] = [Self::Ls, Self::Rs, Self::Lr, Self::Rl];

    /// The word as letters, e.g. `"LSR"`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Lsl => "LSL",
            Self::Rsr => "RSR",
            Self::Lsr => "LSR",
            Self::Rsl => "RSL",
            Self::Rlr => "RLR",
            Self::Lrl => "LRL",
            Self::Ls => "LS",
            Self::Rs => "RS",
            Self::Lr => "LR",
            Self::Rl => "RL",
        }
    }
}

/// Which construction of SPEC §5 made a segment (FORMATS.md `construction`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Construction {
    /// Eq. 6: one arc from a pose to a point (last segment, free heading).
    Eq6,
    /// Eq. 7: a line, then the arc of the largest radius.
    Eq7,
    /// Eq. 8: the arc of the largest radius, then a line.
    Eq8,
    /// Eq. 9: two tangent arcs, one at the limit turn rate.
    Eq9,
    /// The shortest Dubins path (fallback; in corridor mode, every leg).
    Dubins(DubinsWord),
    /// Circling at the limit turn rate while a UAV has no route (SPEC §6, the holding rule).
    Hold,
}

impl Construction {
    /// True for the paper's constructions (Eqs. 6–9), whose arcs sweep less than pi.
    pub fn is_paper(self) -> bool {
        !matches!(self, Construction::Dubins(_) | Construction::Hold)
    }
}

impl fmt::Display for Construction {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Construction::Eq6 => f.write_str("eq6"),
            Construction::Eq7 => f.write_str("eq7"),
            Construction::Eq8 => f.write_str("eq8"),
            Construction::Eq9 => f.write_str("eq9"),
            Construction::Dubins(w) => write!(f, "dubins-{}", w.as_str()),
            Construction::Hold => f.write_str("hold"),
        }
    }
}

/// A construction name that is none of `eq6`–`eq9`, `dubins-<word>`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown trajectory construction {0:?}: expected eq6, eq7, eq8, eq9, hold or dubins-<LSL|RSR|LSR|RSL|RLR|LRL|LS|RS|LR|RL>")]
pub struct UnknownConstruction(pub String);

impl FromStr for Construction {
    type Err = UnknownConstruction;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Ok(match s {
            "eq6" => Construction::Eq6,
            "eq7" => Construction::Eq7,
            "eq8" => Construction::Eq8,
            "eq9" => Construction::Eq9,
            "hold" => Construction::Hold,
            _ => {
                let word = s
                    .strip_prefix("dubins-")
                    .and_then(|w| {
                        DubinsWord::TO_POSE
                            .iter()
                            .chain(DubinsWord::TO_POINT.iter())
                            .find(|d| d.as_str() == w)
                    })
                    .ok_or_else(|| UnknownConstruction(s.to_owned()))?;
                Construction::Dubins(*word)
            }
        })
    }
}

impl Serialize for Construction {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for Construction {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

/// Why a trajectory or segment fails its check. Every variant names the piece and the bad value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrajectoryError {
    /// A piece has a non-finite start, heading, length or curvature.
    #[error("piece {piece}: non-finite value ({value:?})")]
    NonFinite {
        /// Index of the piece.
        piece: usize,
        /// The piece.
        value: Piece,
    },
    /// A piece has a negative length.
    #[error("piece {piece}: negative length {length} m")]
    NegativeLength {
        /// Index of the piece.
        piece: usize,
        /// Its length (m).
        length: f64,
    },
    /// A piece turns tighter than `r_min`.
    #[error("piece {piece}: turn radius {radius} m is tighter than r_min = {r_min} m")]
    TooTight {
        /// Index of the piece.
        piece: usize,
        /// Its radius (m).
        radius: f64,
        /// The limit (m).
        r_min: f64,
    },
    /// An arc of Eqs. 6–9 sweeps pi or more.
    #[error("piece {piece} ({construction}): arc sweeps {sweep} rad, not less than pi")]
    Loop {
        /// Index of the piece.
        piece: usize,
        /// Its construction.
        construction: Construction,
        /// Its signed sweep (rad).
        sweep: f64,
    },
    /// A piece does not begin where the previous one ends.
    #[error("piece {piece} starts {gap} m and {heading_gap} rad away from the end of piece {}", piece - 1)]
    Join {
        /// Index of the later piece.
        piece: usize,
        /// Position gap (m).
        gap: f64,
        /// Heading gap (rad).
        heading_gap: f64,
    },
    /// The first piece does not begin at the start pose.
    #[error("trajectory starts {gap} m and {heading_gap} rad away from the start pose")]
    Start {
        /// Position gap (m).
        gap: f64,
        /// Heading gap (rad).
        heading_gap: f64,
    },
    /// The last piece does not end at the goal (position, and heading if constrained).
    #[error("trajectory ends {gap} m and {heading_gap} rad away from its goal")]
    End {
        /// Position gap (m).
        gap: f64,
        /// Heading gap (rad); 0 for a free heading.
        heading_gap: f64,
    },
    /// A waypoint is not passed (position and heading) in order.
    #[error("waypoint {index} at {position:?} with heading {heading} rad is not passed in order")]
    Waypoint {
        /// Index of the waypoint.
        index: usize,
        /// Its position (m).
        position: Vec2,
        /// Its heading (rad).
        heading: f64,
    },
    /// The minimum turn radius is not positive and finite.
    #[error("minimum turn radius {0} m must be positive and finite")]
    BadRadius(f64),
}

/// Checks a chain of pieces from `start` to `end` (with `end_heading` if constrained).
pub(crate) fn check_pieces(
    pieces: &[Piece],
    start: Pose,
    end: Vec2,
    end_heading: Option<f64>,
    r_min: f64,
) -> Result<(), TrajectoryError> {
    if !(r_min > 0.0 && r_min.is_finite()) {
        return Err(TrajectoryError::BadRadius(r_min));
    }
    let kappa_max = (1.0 + CURVATURE_TOLERANCE) / r_min;
    let tol = position_tolerance(r_min + pieces.iter().map(|p| p.length.abs()).sum::<f64>());
    let mut at = start;
    for (i, p) in pieces.iter().enumerate() {
        if !(p.start.is_finite() && p.heading.is_finite() && p.length.is_finite() && p.curvature.is_finite()) {
            return Err(TrajectoryError::NonFinite { piece: i, value: *p });
        }
        let gap = p.start.dist(at.position);
        let heading_gap = wrap_angle(p.heading - at.heading).abs();
        if gap > tol || heading_gap > HEADING_TOLERANCE {
            return Err(if i == 0 {
                TrajectoryError::Start { gap, heading_gap }
            } else {
                TrajectoryError::Join { piece: i, gap, heading_gap }
            });
        }
        if p.length < 0.0 {
            return Err(TrajectoryError::NegativeLength { piece: i, length: p.length });
        }
        if p.curvature.abs() > kappa_max {
            return Err(TrajectoryError::TooTight { piece: i, radius: p.radius(), r_min });
        }
        if p.construction.is_paper() && p.sweep().abs() >= PI {
            return Err(TrajectoryError::Loop { piece: i, construction: p.construction, sweep: p.sweep() });
        }
        at = p.end();
    }
    let gap = at.position.dist(end);
    let heading_gap = end_heading.map_or(0.0, |h| wrap_angle(h - at.heading).abs());
    if gap > tol || heading_gap > HEADING_TOLERANCE || gap.is_nan() || heading_gap.is_nan() {
        return Err(TrajectoryError::End { gap, heading_gap });
    }
    Ok(())
}

/// One segment of a trajectory, between two waypoints: at most three pieces, stored inline.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    /// The construction that made it.
    pub construction: Construction,
    start: Pose,
    pieces: [Piece; MAX_SEGMENT_PIECES],
    len: u8,
}

impl Segment {
    /// An empty segment at `start`.
    pub(crate) fn new(construction: Construction, start: Pose) -> Self {
        let blank = Piece::new(start, 0.0, 0.0, construction);
        Segment { construction, start, pieces: [blank; MAX_SEGMENT_PIECES], len: 0 }
    }

    /// Appends a piece of `length` (m) and `curvature` (1/m) where the last one ends (pieces
    /// shorter than [`MIN_PIECE_LENGTH`] are dropped).
    pub(crate) fn push(&mut self, length: f64, curvature: f64) {
        if length.is_finite() && length.abs() < MIN_PIECE_LENGTH {
            return;
        }
        let at = self.end();
        let i = self.len as usize;
        if i < MAX_SEGMENT_PIECES {
            self.pieces[i] = Piece::new(at, length, curvature, self.construction);
            self.len += 1;
        }
    }

    /// The pieces, in flight order.
    #[inline]
    pub fn pieces(&self) -> &[Piece] {
        &self.pieces[..self.len as usize]
    }

    /// The pose where the segment begins.
    #[inline]
    pub fn start(&self) -> Pose {
        self.start
    }

    /// The pose where the segment ends (its start if it has no pieces).
    #[inline]
    pub fn end(&self) -> Pose {
        self.pieces().last().map_or(self.start, Piece::end)
    }

    /// Total length (m).
    #[inline]
    pub fn length(&self) -> f64 {
        self.pieces().iter().map(|p| p.length).sum()
    }

    /// The Dubins word, if this is a Dubins path.
    pub fn word(&self) -> Option<DubinsWord> {
        match self.construction {
            Construction::Dubins(w) => Some(w),
            _ => None,
        }
    }

    /// Checks that the segment flies from `self.start()` to `b` (with heading `psi_b` if
    /// given) within `r_min` (m): the invariants of SPEC §5, as in [`Trajectory::check`].
    pub fn check(&self, b: Vec2, psi_b: Option<f64>, r_min: f64) -> Result<(), TrajectoryError> {
        check_pieces(self.pieces(), self.start, b, psi_b, r_min)
    }
}

/// Where a trajectory passes a portal of its path (FORMATS.md `waypoints`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Waypoint {
    /// The crossing point (m): on the window in corridor mode, the edge's midpoint in paper mode.
    pub position: Vec2,
    /// The portal: the Delaunay edge's two endpoints (m).
    pub edge: [Vec2; 2],
    /// The portal's window (SPEC §5, m).
    pub window: [Vec2; 2],
    /// The edge's midpoint, the graph node (m).
    pub midpoint: Vec2,
    /// The trajectory's heading at the crossing (rad).
    pub heading: f64,
}

impl Waypoint {
    /// The waypoint as a pose.
    #[inline]
    pub fn pose(&self) -> Pose {
        Pose::new(self.position, self.heading)
    }
}

/// Waypoints of SPEC §5.2 (paper mode) for a path's portals, in path order, followed by the
/// target: each at its edge's midpoint, crossing the edge orthogonally towards the next waypoint
/// (the target after the last): the unit normal `n` of the edge with `n · (p_next − p_k) > 0`.
/// When the next point lies on the edge's line (`n · (p_next − p_k) = 0`, which a Delaunay path
/// does not produce) the normal on the side of the previous waypoint's motion is taken
/// (`n · (p_k − p_prev) >= 0`), and for the first waypoint the edge direction turned by +90°. A
/// degenerate edge (both ends equal) gives the heading straight towards the next point.
pub fn waypoint_headings<P: Copy + Into<Portal>>(portals: &[P], target: Vec2) -> Vec<Waypoint> {
    let portals: Vec<Portal> = portals.iter().map(|&p| p.into()).collect();
    let mut out: Vec<Waypoint> = Vec::with_capacity(portals.len());
    for (k, portal) in portals.iter().enumerate() {
        let p = portal.midpoint;
        let edge = portal.edge;
        let next = portals.get(k + 1).map_or(target, |w| w.midpoint);
        let to_next = next - p;
        let heading = match (edge[1] - edge[0]).normalized() {
            None => to_next.heading(),
            Some(u) => {
                let n = u.perp();
                let side = n.dot(to_next);
                let flip = if side != 0.0 {
                    side < 0.0
                } else if k > 0 {
                    n.dot(p - out[k - 1].position) < 0.0
                } else {
                    false
                };
                if flip { (-n).heading() } else { n.heading() }
            }
        };
        out.push(Waypoint { position: p, edge, window: portal.window, midpoint: p, heading });
    }
    out
}

/// Where one segment of a [`Trajectory`] lies and what made it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SegmentInfo {
    /// The construction.
    pub construction: Construction,
    /// Indices of its pieces in [`Trajectory::pieces`].
    pub first_piece: usize,
    /// Number of pieces.
    pub piece_count: usize,
    /// The pose it starts from (`A`).
    pub from: Pose,
    /// The point it flies to (`B`, m).
    pub to: Vec2,
    /// The heading required at `B` (rad); `None` for a free heading (the target).
    pub to_heading: Option<f64>,
}

impl SegmentInfo {
    /// The piece indices.
    pub fn pieces(&self) -> Range<usize> {
        self.first_piece..self.first_piece + self.piece_count
    }
}

/// A planned trajectory: a chain of lines and arcs (SPEC §5). Serialises as the FORMATS.md
/// array of pieces.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    start: Pose,
    pieces: Vec<Piece>,
    /// Arc length (m) at which each piece begins.
    offsets: Vec<f64>,
    segments: Vec<SegmentInfo>,
}

impl Serialize for Trajectory {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.pieces.serialize(s)
    }
}

impl Trajectory {
    /// The trajectory of SPEC §5 from `start` through `waypoints` (with their headings, see
    /// [`waypoint_headings`]) to `target`, never turning tighter than `r_min` (m). Every segment
    /// is [`segment_to_pose`] except the last, [`segment_to_point`].
    pub fn generate(start: Pose, waypoints: &[Waypoint], target: Vec2, r_min: f64) -> Trajectory {
        let mut t = Trajectory::empty(start);
        t.pieces.reserve(2 * waypoints.len() + 3);
        let mut a = start;
        for w in waypoints {
            let seg = segment_to_pose(a, w.pose(), r_min);
            t.push_segment(&seg, w.position, Some(w.heading));
            a = w.pose();
        }
        let seg = segment_to_point(a, target, r_min);
        t.push_segment(&seg, target, None);
        t
    }

    /// A trajectory from its start pose and pieces, e.g. read back from a plan. It has no
    /// segment records ([`Trajectory::segments`] is empty, so [`quality`] counts nothing); check
    /// it with [`Trajectory::check`].
    pub fn from_pieces(start: Pose, pieces: Vec<Piece>) -> Trajectory {
        let mut t = Trajectory::empty(start);
        for p in pieces {
            t.offsets.push(t.length());
            t.pieces.push(p);
        }
        t
    }

    /// A trajectory with no pieces, at `start`.
    pub fn empty(start: Pose) -> Trajectory {
        Trajectory { start, pieces: Vec::new(), offsets: Vec::new(), segments: Vec::new() }
    }

    /// [`Trajectory::empty`] with room for `segments` segments of up to three pieces each.
    pub fn with_capacity(start: Pose, segments: usize) -> Trajectory {
        Trajectory {
            start,
            pieces: Vec::with_capacity(3 * segments),
            offsets: Vec::with_capacity(3 * segments),
            segments: Vec::with_capacity(segments),
        }
    }

    /// Appends a segment that flies to `to` (with `to_heading` if constrained). The caller makes
    /// it start where the trajectory ends; [`Trajectory::check`] verifies that.
    pub fn push_segment(&mut self, seg: &Segment, to: Vec2, to_heading: Option<f64>) {
        self.segments.push(SegmentInfo {
            construction: seg.construction,
            first_piece: self.pieces.len(),
            piece_count: seg.pieces().len(),
            from: seg.start(),
            to,
            to_heading,
        });
        for p in seg.pieces() {
            self.offsets.push(self.length());
            self.pieces.push(*p);
        }
    }

    /// The start pose.
    pub fn start(&self) -> Pose {
        self.start
    }

    /// The pieces, in flight order.
    pub fn pieces(&self) -> &[Piece] {
        &self.pieces
    }

    /// The segments, in flight order.
    pub fn segments(&self) -> &[SegmentInfo] {
        &self.segments
    }

    /// Total length (m).
    pub fn length(&self) -> f64 {
        match (self.offsets.last(), self.pieces.last()) {
            (Some(o), Some(p)) => o + p.length,
            _ => 0.0,
        }
    }

    /// Index of the piece holding arc length `s` (clamped), or `None` if there are no pieces.
    fn piece_index(&self, s: f64) -> Option<usize> {
        if self.pieces.is_empty() {
            return None;
        }
        Some(self.offsets.partition_point(|&o| o <= s).saturating_sub(1))
    }

    /// Exact pose at arc length `s` (m), clamped to `[0, length]`. O(log pieces).
    pub fn pose_at(&self, s: f64) -> Pose {
        let s = s.clamp(0.0, self.length());
        match self.piece_index(s) {
            None => self.start,
            Some(i) => self.pieces[i].pose_at((s - self.offsets[i]).min(self.pieces[i].length)),
        }
    }

    /// Poses every `step` metres from the start, plus the end: `(s, pose)` pairs. A step that is
    /// not positive and finite gives the start and the end only.
    pub fn sample(&self, step: f64) -> Vec<(f64, Pose)> {
        let total = self.length();
        let mut out = Vec::new();
        if step > 0.0 && step.is_finite() {
            let n = (total / step).ceil() as usize;
            out.reserve(n + 1);
            let mut i = 0usize;
            // A walking piece index instead of a search per sample.
            let mut k = 0usize;
            loop {
                let s = i as f64 * step;
                if s >= total {
                    break;
                }
                while k + 1 < self.pieces.len() && self.offsets[k + 1] <= s {
                    k += 1;
                }
                out.push((s, self.pieces[k].pose_at(s - self.offsets[k])));
                i += 1;
            }
        } else {
            out.push((0.0, self.pose_at(0.0)));
        }
        out.push((total, self.end()));
        out
    }

    /// The final pose.
    pub fn end(&self) -> Pose {
        self.pieces.last().map_or(self.start, Piece::end)
    }

    /// Checks the invariants of SPEC §5: the first piece starts at `start`, each piece joins the
    /// next in position and heading, none turns tighter than `r_min` (m), lengths are
    /// non-negative, arcs of Eqs. 6–9 sweep less than pi, and the last piece ends at `end`.
    pub fn check(&self, r_min: f64, start: Pose, end: Vec2) -> Result<(), TrajectoryError> {
        let gap = start.position.dist(self.start.position);
        let heading_gap = wrap_angle(start.heading - self.start.heading).abs();
        if gap > POSITION_TOLERANCE || heading_gap > HEADING_TOLERANCE {
            return Err(TrajectoryError::Start { gap, heading_gap });
        }
        check_pieces(&self.pieces, start, end, None, r_min)
    }

    /// Checks that the trajectory passes through every waypoint with its heading, in order: each
    /// must be the end of some piece after the previous one's (to the tolerances).
    pub fn check_waypoints(&self, waypoints: &[Waypoint]) -> Result<(), TrajectoryError> {
        // The largest arc radius sets the rounding scale, as `r_min` does in `check`.
        let r_max = self.pieces.iter().filter(|p| p.curvature != 0.0).map(|p| p.radius()).fold(0.0, f64::max);
        let tol = position_tolerance(self.length() + r_max);
        let mut next_piece = 0;
        for (index, w) in waypoints.iter().enumerate() {
            let found = (next_piece..self.pieces.len()).find(|&i| {
                let e = self.pieces[i].end();
                e.position.dist(w.position) <= tol
                    && wrap_angle(e.heading - w.heading).abs() <= HEADING_TOLERANCE
            });
            match found {
                Some(i) => next_piece = i + 1,
                None if index == 0
                    && next_piece == 0
                    && self.start.position.dist(w.position) <= tol
                    && wrap_angle(self.start.heading - w.heading).abs() <= HEADING_TOLERANCE => {}
                None => {
                    return Err(TrajectoryError::Waypoint { index, position: w.position, heading: w.heading });
                }
            }
        }
        Ok(())
    }

    /// Splits at arc length `s` (m, clamped): the part flown up to `s` and the part after it,
    /// which starts exactly at `pose_at(s)`. The segment holding `s` is cut in two, both halves
    /// keeping its construction. Used to replan or reassign from mid-flight.
    pub fn split_at(&self, s: f64) -> (Trajectory, Trajectory) {
        let s = s.clamp(0.0, self.length());
        let cut = self.pose_at(s);
        let mut before = Trajectory::empty(self.start);
        let mut after = Trajectory::empty(cut);
        for seg in &self.segments {
            let mut head = Vec::new();
            let mut tail = Vec::new();
            for i in seg.pieces() {
                let p = self.pieces[i];
                let (o0, o1) = (self.offsets[i], self.offsets[i] + p.length);
                if o1 <= s {
                    head.push(p);
                } else if o0 >= s {
                    tail.push(p);
                } else {
                    let l0 = s - o0;
                    head.push(Piece { length: l0, ..p });
                    tail.push(Piece::new(cut, p.length - l0, p.curvature, p.construction));
                }
            }
            if tail.is_empty() {
                before.push_pieces(seg, &head, seg.from, (seg.to, seg.to_heading));
            } else if head.is_empty() {
                after.push_pieces(seg, &tail, seg.from, (seg.to, seg.to_heading));
            } else {
                before.push_pieces(seg, &head, seg.from, (cut.position, Some(cut.heading)));
                after.push_pieces(seg, &tail, cut, (seg.to, seg.to_heading));
            }
        }
        (before, after)
    }

    /// The part of the trajectory after arc length `s` (m): `split_at(s).1`.
    pub fn remaining_from(&self, s: f64) -> Trajectory {
        self.split_at(s).1
    }

    fn push_pieces(&mut self, seg: &SegmentInfo, pieces: &[Piece], from: Pose, to: (Vec2, Option<f64>)) {
        self.segments.push(SegmentInfo {
            construction: seg.construction,
            first_piece: self.pieces.len(),
            piece_count: pieces.len(),
            from,
            to: to.0,
            to_heading: to.1,
        });
        for p in pieces {
            self.offsets.push(self.length());
            self.pieces.push(*p);
        }
    }

    /// Number of full loops: maximal runs of pieces that never turn the other way (lines
    /// included) whose total turn exceeds `2π`, counted once per `2π` beyond the first.
    pub fn full_loops(&self) -> usize {
        let mut loops = 0;
        let (mut sign, mut turn) = (0.0f64, 0.0f64);
        let close = |turn: f64| (turn / std::f64::consts::TAU).floor() as usize;
        for p in &self.pieces {
            let k = p.curvature;
            if k != 0.0 && p.length > 0.0 {
                if sign != 0.0 && k.signum() != sign {
                    loops += close(turn);
                    turn = 0.0;
                }
                sign = k.signum();
                turn += (k * p.length).abs();
            }
        }
        loops + close(turn)
    }

    /// Total length (m) of the trajectory inside the triangle `a, b, c` (exact, see
    /// [`Piece::length_inside_triangle`]).
    pub fn length_inside_triangle(&self, a: Vec2, b: Vec2, c: Vec2) -> f64 {
        self.pieces.iter().map(|p| p.length_inside_triangle(a, b, c)).sum()
    }
}

/// How many segments each construction made.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct ConstructionCounts {
    /// Eq. 6 segments.
    pub eq6: usize,
    /// Eq. 7 segments.
    pub eq7: usize,
    /// Eq. 8 segments.
    pub eq8: usize,
    /// Eq. 9 segments.
    pub eq9: usize,
    /// Dubins fallbacks (pose and point words).
    pub dubins: usize,
}

impl ConstructionCounts {
    /// Counts one segment.
    pub fn add(&mut self, c: Construction) {
        match c {
            Construction::Eq6 => self.eq6 += 1,
            Construction::Eq7 => self.eq7 += 1,
            Construction::Eq8 => self.eq8 += 1,
            Construction::Eq9 => self.eq9 += 1,
            Construction::Dubins(_) => self.dubins += 1,
            Construction::Hold => {}
        }
    }

    /// Adds another tally.
    pub fn merge(&mut self, o: &ConstructionCounts) {
        self.eq6 += o.eq6;
        self.eq7 += o.eq7;
        self.eq8 += o.eq8;
        self.eq9 += o.eq9;
        self.dubins += o.dubins;
    }

    /// Total segments.
    pub fn total(&self) -> usize {
        self.eq6 + self.eq7 + self.eq8 + self.eq9 + self.dubins
    }
}

/// How a trajectory compares with the polylines and chains it could be measured against.
/// `Default`: not measured yet (all zero).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Quality {
    /// Length of the trajectory (m).
    pub length: f64,
    /// Length of the waypoint polyline: start → edge midpoints → target (m).
    pub polyline_length: f64,
    /// `length / polyline_length` (1 when both are 0).
    pub polyline_ratio: f64,
    /// Length of the pulled polyline (SPEC §5.1, m): the lower bound of a corridor trajectory;
    /// absent in paper mode.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pulled_length: Option<f64>,
    /// `length / pulled_length` (1 when both are 0); absent in paper mode.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pulled_ratio: Option<f64>,
    /// Length of the chain of shortest Dubins paths through the same waypoint poses, the last
    /// segment to the target with a free heading (m).
    pub dubins_chain_length: f64,
    /// `length / dubins_chain_length` (1 when both are 0).
    pub ratio: f64,
    /// Segments per construction.
    pub constructions: ConstructionCounts,
    /// Per segment: its length over the Dubins optimum for the same poses (1 when both are 0).
    pub segment_ratios: Vec<f64>,
}

/// `l / d`, 1 when both are 0.
fn length_ratio(l: f64, d: f64) -> f64 {
    if d > 0.0 {
        l / d
    } else if l > 0.0 {
        f64::INFINITY
    } else {
        1.0
    }
}

/// Quality of `trajectory` (made from the same arguments) against the waypoint polyline, the
/// pulled polyline when given (corridor mode), and the shortest Dubins chain through the same
/// waypoint poses. A trajectory with no segments (a UAV that starts on its target) counts no
/// construction and no segment ratio.
pub fn quality(
    start: Pose,
    waypoints: &[Waypoint],
    target: Vec2,
    r_min: f64,
    trajectory: &Trajectory,
    pulled_length: Option<f64>,
) -> Quality {
    let mut constructions = ConstructionCounts::default();
    let mut segment_ratios = Vec::with_capacity(waypoints.len() + 1);
    let mut dubins_chain_length = 0.0;
    let mut a = start;
    let segs = trajectory.segments();
    let empty = segs.is_empty() && trajectory.pieces().is_empty();
    if !empty {
        for k in 0..=waypoints.len() {
            let d = match waypoints.get(k) {
                Some(w) => dubins_shortest(a, w.pose(), r_min).length(),
                None => dubins_to_point(a, target, r_min).length(),
            };
            dubins_chain_length += d;
            if let Some(seg) = segs.get(k) {
                constructions.add(seg.construction);
                let l: f64 = seg.pieces().map(|i| trajectory.pieces()[i].length).sum();
                segment_ratios.push(length_ratio(l, d));
            }
            if let Some(w) = waypoints.get(k) {
                a = w.pose();
            }
        }
    }
    let length = trajectory.length();
    let mut polyline_length = 0.0;
    let mut p = start.position;
    for w in waypoints {
        polyline_length += p.dist(w.midpoint);
        p = w.midpoint;
    }
    polyline_length += p.dist(target);
    Quality {
        length,
        polyline_length,
        polyline_ratio: length_ratio(length, polyline_length),
        pulled_length,
        pulled_ratio: pulled_length.map(|d| length_ratio(length, d)),
        dubins_chain_length,
        ratio: length_ratio(length, dubins_chain_length),
        constructions,
        segment_ratios,
    }
}

#[cfg(test)]
mod tests;
