//! Attrition (issue 12): UAV losses by exposure, strikes that may fail.
//!
//! # The model
//!
//! A UAV carries a hazard rate `kappa · J(p(t))` (per second): it is lost at the first time its
//! exposure `X(t) = ∫₀ᵗ J(p(τ)) dτ` (the integral the simulation accumulates, strength · s / m⁴)
//! reaches `E / kappa`, where `E ~ Exp(1)` is drawn once per UAV and run. So a flight of
//! exposure `X` is survived with probability `exp(−kappa · X)`. A strike destroys (counts as one
//! of `hits_required` hits on) its target with probability `p_kill`. See
//! [`crate::scenario::Attrition`] for the parameters and a calibration of `kappa`.
//!
//! # Draws: one stream per UAV
//!
//! UAV `i` of a run with seed `seed` draws from the ChaCha8 stream `(seed, stream = i)`: first
//! `U₁` for its budget `E = −ln(1 − U₁)`, then `U₂` for its strike (a hit when `U₂ < p_kill`).
//! A UAV strikes at most once (it is expended), so every draw is fixed before the run starts:
//! results never depend on the order of events or on the thread count.
//!
//! # Loss times, exactly
//!
//! Between events a UAV follows fixed line/arc pieces at constant speed `V`, so `X` grows by
//! `(1/V) ∫ J ds` along them. [`stretch`] integrates a stretch piece by piece (the adaptive
//! Gauss–Kronrod of [`super::exposure`]); on the piece where the budget is reached it solves
//! `∫_{lo}^{s} J ds = need` for `s` by a safeguarded Newton iteration (the derivative is `J`
//! itself; a step that leaves the bracket is replaced by bisection) to [`LOSS_ARC_TOL`].
//!
//! # Many runs of one mission: [`Baseline`]
//!
//! A run is deterministic until its first *deviation*: the first loss, or the first strike that
//! misses. Before it, the run is the mission without attrition, event for event. [`Baseline`]
//! simulates that mission once and keeps its state after every batch of events; a run resumes
//! from the last state that precedes its deviation (every UAV's exposure there below its budget,
//! every strike made by then a hit) and simulates only the rest, where its losses, misses and
//! the replans and reassignments they cause are real. A run whose draws cause no deviation at
//! all is the baseline's outcome itself. The result is the same, bit for bit, as simulating the
//! run from t = 0 (tested).
//!
//! Every exposure integral the baseline computed is kept by piece and bounds ([`PieceMemo`]):
//! a run's first stretch repeats the baseline's, and its flights planned after a loss often end
//! with pieces of the baseline's flights bit for bit, so a run takes these integrals instead of
//! computing them (about a fifth of a run's time on the 10,000-threat batch benchmark). An
//! integral is a function of the piece, its bounds and the field alone, so the bits are those
//! of computing it. (A run resumed by [`super::resume`] takes its recorded first stretch's
//! integrals in its loss search the same way, by piece index.)

use super::exposure::piece_exposure;
use super::{EventKind, Sim, SimError, SimOptions, Summary};
use crate::decide::MissionPlan;
use crate::field::ThreatField;
use crate::scenario::{Attrition, Scenario};
use crate::trajectory::Piece;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::HashMap;
use std::sync::Arc;

/// Arc-length tolerance of a loss point (m): the root is bracketed to this width (about
/// 3e-8 s at 30 m/s), far below the exposure integral's own 1e-6 relative accuracy.
pub const LOSS_ARC_TOL: f64 = 1e-6;
/// Most iterations of the loss-point search (bisection alone halves a 1e9 m piece to
/// [`LOSS_ARC_TOL`] in 50).
pub const LOSS_MAX_ITER: usize = 200;

/// The random draws of one run: fixed per UAV before the run starts.
#[derive(Clone, Debug, PartialEq)]
pub struct Draws {
    /// Per UAV: the exposure (strength · s / m⁴) at which it is lost, `E / kappa`
    /// (`+∞` when `kappa = 0`).
    pub budget: Vec<f64>,
    /// Per UAV: whether its strike hits (destroys, or counts towards `hits_required`).
    pub hit: Vec<bool>,
}

impl Draws {
    /// The draws of `n_uavs` UAVs under `model` from `seed` (see the module docs).
    pub fn new(model: &Attrition, seed: u64, n_uavs: usize) -> Draws {
        let mut budget = Vec::with_capacity(n_uavs);
        let mut hit = Vec::with_capacity(n_uavs);
        for i in 0..n_uavs {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(i as u64);
            let u1: f64 = rng.random();
            let u2: f64 = rng.random();
            let e = -(1.0 - u1).ln();
            budget.push(if model.kappa > 0.0 { e / model.kappa } else { f64::INFINITY });
            hit.push(u2 < model.p_kill);
        }
        Draws { budget, hit }
    }
}

/// `∫ J ds` along `pieces` (each with its start arc length, m) from arc length `sa` to `sb`,
/// stopping where it reaches `need` (strength / m³): `(integral, None)` when it stays below,
/// `(need, Some(s))` with the arc length `s` where it reaches it.
pub fn stretch(field: &ThreatField, pieces: &[(f64, Piece)], sa: f64, sb: f64, need: f64) -> (f64, Option<f64>) {
    stretch_cached(field, None, pieces, sa, sb, need, &[], None)
}

/// One piece's integral over a stretch: `(piece index, lo, hi, ∫_lo^hi J ds)`.
pub(super) type PieceIntegral = (usize, f64, f64, f64);

/// [`stretch`], taking the integrals of `known` pieces (same index and bounds) or of pieces in
/// `memo` instead of computing them again, and keeping in `keep` those of the pieces passed
/// whole. A piece's integral is a function of the piece, its bounds and the field alone, so the
/// result is the same bits.
#[allow(clippy::too_many_arguments)]
pub(super) fn stretch_cached(
    field: &ThreatField,
    memo: Option<MemoRef<'_>>,
    pieces: &[(f64, Piece)],
    sa: f64,
    sb: f64,
    need: f64,
    known: &[PieceIntegral],
    mut keep: Option<&mut Vec<PieceIntegral>>,
) -> (f64, Option<f64>) {
    let mut total = 0.0;
    for (k, (o, g)) in pieces.iter().enumerate() {
        let (lo, hi) = ((sa - o).max(0.0), (sb - o).min(g.length));
        if !(hi > lo) {
            continue;
        }
        let inc = integral_of(field, memo, known, k, g, lo, hi);
        if need.is_finite() && total + inc >= need {
            let s = loss_point(field, g, lo, hi, need - total);
            return (need, Some(o + s));
        }
        if let Some(v) = keep.as_deref_mut() {
            v.push((k, lo, hi, inc));
        }
        total += inc;
    }
    (total, None)
}

/// The integral of piece `k` over `lo..hi` among `known` (ascending by piece index, as
/// [`stretch_cached`] and [`first_loss_scan`] keep them), if it is there with these bounds.
#[inline]
fn known_integral(known: &[PieceIntegral], k: usize, lo: f64, hi: f64) -> Option<f64> {
    let at = known.partition_point(|p| p.0 < k);
    known[at..].iter().take_while(|p| p.0 == k).find(|p| p.1 == lo && p.2 == hi).map(|p| p.3)
}

/// `∫_lo^hi J ds` along piece `k` (`g`): from `known` or `memo` when there, else computed.
#[inline]
fn integral_of(field: &ThreatField, memo: Option<MemoRef<'_>>, known: &[PieceIntegral], k: usize, g: &Piece, lo: f64, hi: f64) -> f64 {
    if let Some(v) = known_integral(known, k, lo, hi) {
        return v;
    }
    if let Some(m) = memo
        && let Some(&v) = m.table.get(&piece_key(g, lo, hi))
    {
        m.taken.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        return v;
    }
    piece_exposure(field, g, lo, hi)
}

/// A [`PieceMemo`]'s table of one field state, with the memo's counter.
#[derive(Clone, Copy)]
pub(super) struct MemoRef<'a> {
    table: &'a MemoTable,
    taken: &'a std::sync::atomic::AtomicU64,
}

/// A piece's geometry and integration bounds, bit for bit: what its integral depends on
/// besides the field.
pub(super) type PieceKey = [u64; 7];

/// The [`PieceKey`] of piece `g` over `lo..hi`.
#[inline]
fn piece_key(g: &Piece, lo: f64, hi: f64) -> PieceKey {
    [g.start.x, g.start.y, g.heading, g.length, g.curvature, lo, hi].map(f64::to_bits)
}

/// Integrals by piece, under one field state.
type MemoTable = HashMap<PieceKey, f64>;

/// The exposure integrals a [`Baseline`] computed, by piece and bounds, per field state (the
/// pop-ups known, in the order they became known: the field is a function of that sequence).
/// A run's flights after a decision often repeat the baseline's pieces bit for bit (a corridor
/// trajectory planned again from further along the same corridor ends with the same pieces), so
/// its loss search and its stretches take these instead of integrating them again.
#[derive(Default)]
pub(super) struct PieceMemo {
    states: Vec<(Vec<crate::scenario::Threat>, MemoTable)>,
    /// Integrals taken from the memo so far (by any run; a diagnostic).
    taken: std::sync::atomic::AtomicU64,
}

impl PieceMemo {
    /// The table of `field`, the field of a simulation of `s`, if there is one: that of the same
    /// pop-ups, known in the same order.
    pub(super) fn table(&self, field: &ThreatField, s: &Scenario) -> Option<MemoRef<'_>> {
        let popups = &field.threats()[s.threats.len()..];
        let (_, table) = self.states.iter().find(|(p, _)| p[..] == *popups)?;
        Some(MemoRef { table, taken: &self.taken })
    }

    /// Keep the integrals `flown` (per UAV) of the flights of `sim` under its field.
    fn keep(&mut self, sim: &Sim, flown: &[Vec<PieceIntegral>]) {
        let popups = &sim.planner.field.threats()[sim.s.threats.len()..];
        let at = match self.states.iter().position(|(p, _)| p[..] == *popups) {
            Some(at) => at,
            None => {
                self.states.push((popups.to_vec(), MemoTable::new()));
                self.states.len() - 1
            }
        };
        let table = &mut self.states[at].1;
        for (u, integrals) in sim.uavs.iter().zip(flown) {
            let Some(f) = u.flight.as_ref() else { continue };
            for &(k, lo, hi, v) in integrals {
                table.insert(piece_key(&f.pieces[k].1, lo, hi), v);
            }
        }
    }
}

/// Simulated time (s) by which [`first_loss_scan`] advances its horizon per round: every flying UAV
/// integrates the pieces it starts before the horizon. Past the first loss at most one round's
/// pieces per UAV are integrated in vain (their integrals are kept for the stretch up to the
/// loss), against the whole rest of every trajectory when each UAV was integrated to the next
/// event at once.
pub const LOSS_SCAN_ROUND_S: f64 = 5.0;

/// One UAV's stretch for [`first_loss_scan`]: its pieces with start arc lengths (m), the stretch's arc
/// lengths `sa → sb` (m), the integral `need` of `J ds` that loses it (strength / m³), and the
/// time map of its flight (`t = t0 + s / speed`); `known` holds integrals of its pieces over
/// this stretch computed before (as [`stretch_cached`] takes them).
pub(super) struct ScanStretch<'a> {
    pub pieces: &'a [(f64, Piece)],
    pub known: &'a [PieceIntegral],
    pub sa: f64,
    pub sb: f64,
    pub need: f64,
    pub t0: f64,
    pub speed: f64,
}

/// Per UAV after a [`first_loss_scan`]: the integral of `J ds` over the pieces it integrated, the
/// arc length where it reached its need (if it did), and the integrals of the pieces it passed
/// whole.
pub(super) type ScanResult = (f64, Option<f64>, Vec<PieceIntegral>);

/// The first loss among several UAVs' stretches, integrating them forward in simulated time
/// together (rounds of [`LOSS_SCAN_ROUND_S`]) and stopping once no piece not yet integrated can
/// start before the earliest loss found. Each UAV's pieces are integrated in their order with
/// the arithmetic of [`stretch_cached`] (integrals in its `known` or in `memo` taken, not
/// computed again), so its integrals and loss point are the same bits; a UAV stopped early
/// simply has fewer pieces integrated. Without a loss every stretch is integrated whole. `None`
/// entries (UAVs not flying) get `(0, None, [])`.
pub(super) fn first_loss_scan(field: &ThreatField, memo: Option<MemoRef<'_>>, stretches: &[Option<ScanStretch<'_>>]) -> Vec<ScanResult> {
    use rayon::prelude::*;
    /// One UAV's progress: next piece, running total, loss arc length, kept integrals.
    struct Cursor {
        next: usize,
        total: f64,
        at: Option<f64>,
        keep: Vec<PieceIntegral>,
        done: bool,
    }
    impl Cursor {
        /// Skip to the next piece with a part in the stretch: its index, bounds and start time;
        /// `None` (and done) past the stretch.
        fn peek(&mut self, st: &ScanStretch<'_>) -> Option<(usize, f64, f64, f64)> {
            while !self.done {
                let Some((o, g)) = st.pieces.get(self.next) else { break };
                let (lo, hi) = ((st.sa - o).max(0.0), (st.sb - o).min(g.length));
                if hi > lo {
                    return Some((self.next, lo, hi, st.t0 + (o + lo) / st.speed));
                }
                if *o >= st.sb {
                    break;
                }
                self.next += 1;
            }
            self.done = true;
            None
        }
    }
    let mut cursors: Vec<Cursor> = stretches
        .iter()
        .map(|st| Cursor { next: 0, total: 0.0, at: None, keep: Vec::new(), done: st.is_none() })
        .collect();
    let mut horizon = f64::NEG_INFINITY;
    let mut best = f64::INFINITY;
    loop {
        // The earliest piece not integrated yet; a round covers at least it (so slow UAVs with
        // pieces far apart in time take one round per piece, not one per LOSS_SCAN_ROUND_S).
        let earliest = cursors
            .iter_mut()
            .zip(stretches)
            .filter_map(|(c, st)| c.peek(st.as_ref()?).map(|p| p.3))
            .fold(f64::INFINITY, f64::min);
        if earliest == f64::INFINITY || earliest > best {
            break;
        }
        horizon = (horizon + LOSS_SCAN_ROUND_S).max(earliest).min(best);
        let h = horizon;
        cursors.par_iter_mut().zip(stretches.par_iter()).for_each(|(c, st)| {
            let Some(st) = st else { return };
            while let Some((k, lo, hi, start)) = c.peek(st) {
                if start > h {
                    break;
                }
                let g = &st.pieces[k].1;
                let inc = integral_of(field, memo, st.known, k, g, lo, hi);
                if st.need.is_finite() && c.total + inc >= st.need {
                    let s = loss_point(field, g, lo, hi, st.need - c.total);
                    c.total = st.need;
                    c.at = Some(st.pieces[k].0 + s);
                    c.done = true;
                    break;
                }
                c.keep.push((k, lo, hi, inc));
                c.total += inc;
                c.next += 1;
            }
        });
        for (c, st) in cursors.iter().zip(stretches) {
            if let (Some(at), Some(st)) = (c.at, st) {
                best = best.min(st.t0 + at / st.speed);
            }
        }
    }
    cursors.into_iter().map(|c| (c.total, c.at, c.keep)).collect()
}

/// The arc length `s` in `[lo, hi]` (m) along `piece` where `∫_{lo}^{s} J ds` reaches `need`
/// (≥ 0), given that it does by `hi`: safeguarded Newton on the cumulative integral.
pub fn loss_point(field: &ThreatField, piece: &Piece, lo: f64, hi: f64, need: f64) -> f64 {
    if !(need > 0.0) {
        return lo;
    }
    // Bracket [a, b]: the integral to a is below need (ia), to b at least need.
    let (mut a, mut b, mut ia) = (lo, hi, 0.0);
    let mut s = 0.5 * (lo + hi);
    for _ in 0..LOSS_MAX_ITER {
        let is = ia + piece_exposure(field, piece, a, s);
        if is < need {
            a = s;
            ia = is;
        } else {
            b = s;
        }
        if b - a <= LOSS_ARC_TOL {
            break;
        }
        let j = field.cost(piece.pose_at(s).position);
        let newton = s - (is - need) / j;
        s = if newton.is_finite() && newton > a && newton < b { newton } else { 0.5 * (a + b) };
        // A Newton step that lands within the tolerance of a bracket end settles it: probe
        // just past it, so the next evaluation closes the bracket.
        if s - a < 0.5 * LOSS_ARC_TOL {
            s = (a + 0.5 * LOSS_ARC_TOL).min(b);
        } else if b - s < 0.5 * LOSS_ARC_TOL {
            s = (b - 0.5 * LOSS_ARC_TOL).max(a);
        }
    }
    0.5 * (a + b)
}

/// One kept state of the baseline: the simulation after a batch of events.
#[derive(Clone)]
struct Checkpoint {
    sim: Sim,
    /// Time of the state (s).
    t: f64,
}

impl Checkpoint {
    /// The state of `sim` (without the integrals it keeps of its last stretch).
    fn of(sim: &mut Sim) -> Checkpoint {
        let flown = sim.flown_pieces.take();
        let copy = sim.clone();
        sim.flown_pieces = flown;
        Checkpoint { t: copy.t, sim: copy }
    }
}

/// A mission without attrition, simulated once, with its state after every batch of events:
/// runs with attrition draws resume from it (see the module docs).
pub struct Baseline {
    checkpoints: Vec<Checkpoint>,
    /// Per UAV: the time of its strike in the baseline, `+∞` if none.
    strike_t: Vec<f64>,
    /// Per UAV: its exposure at the end of the baseline (strength · s / m⁴).
    end_exposure: Vec<f64>,
    /// The baseline's outcome.
    end: Summary,
    /// Every exposure integral the baseline computed.
    memo: Arc<PieceMemo>,
}

impl Baseline {
    /// Simulate `s` without attrition from its t = 0 plan `initial` (made with `opts.policy`),
    /// keeping every state a run may resume from.
    pub fn new(s: Arc<Scenario>, opts: &SimOptions, initial: MissionPlan) -> Result<Self, SimError> {
        let n = s.uavs.len();
        let mut sim = Sim::from_plan(s, opts, initial, None);
        sim.flown_pieces = Some(Vec::new());
        let mut checkpoints = vec![Checkpoint::of(&mut sim)];
        let mut memo = PieceMemo::default();
        let status = loop {
            let done = sim.step()?;
            let flown = sim.flown_pieces.replace(Vec::new()).unwrap_or_default();
            // The step flew the flights of the state before it, under its field.
            memo.keep(&checkpoints.last().expect("the start is kept").sim, &flown);
            if let Some(status) = done {
                break status;
            }
            checkpoints.push(Checkpoint::of(&mut sim));
        };
        // A run resumes from its last shared state; states before the baseline's first
        // reassignment keep no graph layout or trees yet: they take those of the later states,
        // so that every run does not build them again at its first loss.
        if let Some(last) = checkpoints.last_mut() {
            last.sim.planner.share_caches_from(&sim.planner);
        }
        for i in (0..checkpoints.len().saturating_sub(1)).rev() {
            let (earlier, later) = checkpoints.split_at_mut(i + 1);
            earlier[i].sim.planner.share_caches_from(&later[0].sim.planner);
        }
        let end = sim.finish(status);
        let mut strike_t = vec![f64::INFINITY; n];
        for e in &sim.events {
            if let EventKind::Strike { uav, .. } = e.kind {
                strike_t[uav] = strike_t[uav].min(e.t);
            }
        }
        let end_exposure = end.exposure.clone();
        Ok(Baseline { checkpoints, strike_t, end_exposure, end, memo: Arc::new(memo) })
    }

    /// The outcome of the baseline itself (no losses, every strike a hit).
    pub fn outcome(&self) -> &Summary {
        &self.end
    }

    /// How many exposure integrals the runs so far took from the baseline's instead of
    /// computing them (a diagnostic: it depends on which runs were made).
    pub fn integrals_taken(&self) -> u64 {
        self.memo.taken.load(std::sync::atomic::Ordering::Relaxed)
    }

    /// Whether a run with `draws` is still the baseline at a state of exposures `exposure` at
    /// time `t`: no budget reached, every strike made by then a hit.
    fn unchanged(&self, draws: &Draws, exposure: impl Iterator<Item = f64>, t: f64) -> bool {
        exposure.zip(&draws.budget).all(|(x, b)| x < *b)
            && self.strike_t.iter().zip(&draws.hit).all(|(&ts, &hit)| ts > t || hit)
    }

    /// The outcome of one run with `draws`: the same as simulating it from t = 0.
    pub fn run(&self, draws: Draws) -> Result<Summary, SimError> {
        if self.unchanged(&draws, self.end_exposure.iter().copied(), f64::INFINITY) {
            return Ok(self.end.clone());
        }
        // The states the run shares with the baseline form a prefix (exposures and strikes
        // only grow); the first state is the start, shared by every run.
        let shared = self
            .checkpoints
            .partition_point(|c| self.unchanged(&draws, c.sim.uavs.iter().map(|u| u.exposure), c.t));
        let mut sim = self.checkpoints[shared.saturating_sub(1)].sim.clone();
        sim.draws = Some(draws);
        sim.memo = Some(self.memo.clone());
        let status = loop {
            if let Some(status) = sim.step()? {
                break status;
            }
        };
        Ok(sim.finish(status))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::{Pose, Vec2};
    use crate::scenario::Threat;
    use crate::trajectory::Construction;

    /// Cumulative `∫ J ds` by the composite Simpson rule on a fine grid (the reference).
    fn simpson(field: &ThreatField, piece: &Piece, a: f64, b: f64, n: usize) -> f64 {
        let h = (b - a) / n as f64;
        let f = |s: f64| field.cost(piece.pose_at(s).position);
        let mut sum = f(a) + f(b);
        for k in 1..n {
            sum += f(a + k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
        }
        sum * h / 3.0
    }

    #[test]
    fn loss_points_match_a_fine_numerical_integration_on_lines_and_arcs() {
        let field = ThreatField::new(&[
            Threat { position: Vec2::new(500.0, 300.0), strength: 1.0 },
            Threat { position: Vec2::new(900.0, -400.0), strength: 2.5 },
        ]);
        let line = Piece::new(Pose::new(Vec2::new(0.0, 0.0), 0.2), 1500.0, 0.0, Construction::Eq6);
        let arc = Piece::new(Pose::new(Vec2::new(100.0, -100.0), 0.0), 1800.0, 1.0 / 700.0, Construction::Eq6);
        for piece in [line, arc] {
            let total = simpson(&field, &piece, 0.0, piece.length, 200_000);
            for frac in [0.01, 0.3, 0.5, 0.77, 0.999] {
                let need = frac * total;
                let s = loss_point(&field, &piece, 0.0, piece.length, need);
                let reached = simpson(&field, &piece, 0.0, s, 200_000);
                assert!(((reached - need) / need).abs() < 2e-6, "frac {frac}: {reached} vs {need}");
                // The same through the stretch of two pieces, split at an arbitrary offset.
                let cut = 0.37 * piece.length;
                let first = Piece::new(Pose::new(piece.start, piece.heading), cut, piece.curvature, Construction::Eq6);
                let second = Piece::new(piece.pose_at(cut), piece.length - cut, piece.curvature, Construction::Eq6);
                let (got, at) = stretch(&field, &[(0.0, first), (cut, second)], 0.0, piece.length, need);
                assert_eq!(got, need);
                let at = at.expect("reached");
                assert!((at - s).abs() < 1e-3 * (1.0 + s / 1000.0), "frac {frac}: {at} vs {s}");
            }
            let (got, at) = stretch(&field, &[(0.0, piece)], 0.0, piece.length, 2.0 * total);
            assert!(at.is_none() && ((got - total) / total).abs() < 1e-6);
        }
    }

    /// The time-ordered scan finds the loss that integrating every UAV's whole stretch finds,
    /// with the same bits, and integrates no piece that starts after it.
    #[test]
    fn the_loss_scan_finds_the_first_loss_of_whole_stretches() {
        let field = ThreatField::new(&[
            Threat { position: Vec2::new(2000.0, 300.0), strength: 1.0 },
            Threat { position: Vec2::new(6000.0, -250.0), strength: 3.0 },
        ]);
        // Three UAVs on parallel tracks of 40 pieces of 250 m, at different speeds and offsets.
        let tracks: Vec<Vec<(f64, Piece)>> = (0..3)
            .map(|k| {
                let y = 100.0 * k as f64;
                (0..40)
                    .map(|i| {
                        let s0 = 250.0 * i as f64;
                        (s0, Piece::new(Pose::new(Vec2::new(s0, y), 0.0), 250.0, 0.0, Construction::Eq6))
                    })
                    .collect()
            })
            .collect();
        let speeds = [30.0, 22.0, 41.0];
        let whole: Vec<f64> = tracks.iter().map(|t| stretch(&field, t, 120.0, 9900.0, f64::INFINITY).0).collect();
        for frac in [0.05, 0.3, 0.6, 0.95, 1.5] {
            let needs: Vec<f64> = whole.iter().enumerate().map(|(i, w)| w * frac * (1.0 + 0.2 * i as f64)).collect();
            let stretches: Vec<Option<ScanStretch<'_>>> = tracks
                .iter()
                .zip(&speeds)
                .zip(&needs)
                .map(|((t, &speed), &need)| Some(ScanStretch { pieces: t, known: &[], sa: 120.0, sb: 9900.0, need, t0: -3.0, speed }))
                .chain(std::iter::once(None))
                .collect();
            let scanned = first_loss_scan(&field, None, &stretches);
            assert_eq!(scanned.len(), 4);
            assert_eq!(scanned[3], (0.0, None, Vec::new()));
            let time = |i: usize, s: f64| -3.0 + s / speeds[i];
            let reference: Vec<(f64, Option<f64>)> =
                (0..3).map(|i| stretch(&field, &tracks[i], 120.0, 9900.0, needs[i])).collect();
            let first = reference.iter().enumerate().filter_map(|(i, r)| r.1.map(|s| (time(i, s), i))).min_by(|a, b| a.0.total_cmp(&b.0));
            let got = scanned.iter().enumerate().filter_map(|(i, r)| r.1.map(|s| (time(i, s), i))).min_by(|a, b| a.0.total_cmp(&b.0));
            assert_eq!(got, first, "frac {frac}");
            for (i, r) in scanned.iter().take(3).enumerate() {
                match first {
                    None => assert_eq!((r.0, r.1), reference[i], "no loss: whole stretches"),
                    Some((t, _)) => {
                        // Every piece integrated starts no later than the loss.
                        assert!(r.2.iter().all(|&(k, lo, _, _)| time(i, tracks[i][k].0 + lo) <= t));
                    }
                }
            }
        }
    }

    #[test]
    fn draws_are_per_uav_streams_and_follow_the_model() {
        let model = Attrition { kappa: 2.0, p_kill: 0.25, seed: 7 };
        let a = Draws::new(&model, 7, 3);
        let b = Draws::new(&model, 7, 5);
        assert_eq!(a.budget[..], b.budget[..3], "adding UAVs leaves the others' draws alone");
        assert_ne!(Draws::new(&model, 8, 3), a);
        let n = 20_000;
        let d = Draws::new(&model, 1, n);
        let mean = d.budget.iter().sum::<f64>() / n as f64; // E / kappa: mean 1/2, sd 1/2
        assert!((mean - 0.5).abs() < 4.0 * 0.5 / (n as f64).sqrt(), "{mean}");
        let hits = d.hit.iter().filter(|&&h| h).count() as f64 / n as f64;
        assert!((hits - 0.25).abs() < 4.0 * (0.25f64 * 0.75 / n as f64).sqrt(), "{hits}");
        let none = Draws::new(&Attrition { kappa: 0.0, p_kill: 1.0, seed: 0 }, 0, 4);
        assert!(none.budget.iter().all(|b| b.is_infinite()) && none.hit.iter().all(|&h| h));
    }
}
