//! Resumable runs: a simulation kept with checkpoints of its state, resumed with one more timed
//! pop-up instead of simulated again from t = 0 (the workbench's click, issue 13).
//!
//! # Why a resumed run is the run from scratch
//!
//! A timed pop-up of time `T` is a candidate event at `max(T, now)` and nothing else: before
//! it is known it changes no decision, no flight, no exposure. A run's *step* (one batch of
//! simultaneous events, or one loss) looks ahead to its *horizon*: the earliest candidate event
//! time, capped by the time limit (with attrition, losses are searched up to it). A step whose
//! horizon is before `T` is the same step with or without the pop-up, bit for bit; the first
//! step whose horizon reaches `T` may differ (the pop-up joins the batch at `T`, or cuts the
//! loss search short at `T`). So the state after every step of horizon `< T`, all earlier steps
//! of horizon `< T` too, is a state of the run with the pop-up, once the pop-up is added to it
//! as not yet known ([`Recorded::resume`]). Events exactly at `T` are thus never processed in
//! the state resumed from: the state at `T` after them is refused (its horizon is `T`), the one
//! before it used.
//!
//! # What a checkpoint holds, and the bound
//!
//! A checkpoint is a whole simulation state (the planner's triangulation and field, the live
//! graph, the UAVs' flights and sensing schedule) except its events and tracks: those only grow,
//! so a checkpoint keeps their lengths and a resumed run takes them from the recorded run's own
//! (which it shares up to the checkpoint). At most [`MAX_CHECKPOINTS`] are kept: one every
//! `stride` steps, the stride doubling (every other checkpoint dropped, the start always kept)
//! each time the count would pass the bound, so they stay evenly spread over the run's steps. At
//! 10 000 threats a state is estimated (not measured) at a few megabytes (the triangulation, the
//! field and the graph of about 20 000 triangles), so the bound keeps a mission's checkpoints to a
//! few hundred megabytes at most.
//! Resuming from an earlier checkpoint than the latest usable one is still exact; it only
//! simulates more.
//!
//! A resumed run shares the checkpoints it resumed from (they are valid for it: the pop-ups they
//! lack are all timed after their horizons) and records its own from there, so that it can be
//! resumed again (a second click).

use super::attrition::PieceIntegral;
use super::{Event, Pending, Sim, SimError, SimOptions, SimResult};
use crate::decide::{MissionPlan, PlanOptions, plan_mission_by};
use crate::scenario::Scenario;
use std::sync::Arc;

/// Most checkpoints a [`Recorded`] run keeps (see the module docs). Even, so that halving
/// keeps the start.
pub const MAX_CHECKPOINTS: usize = 64;

/// One kept state: the simulation after `step` steps, without its events and tracks.
struct Checkpoint {
    /// The state; its `events` and `tracks` are empty (see `events` and `tracks`).
    sim: Sim,
    /// Steps done (0: the start).
    step: u64,
    /// The latest horizon of the steps done (s; −∞ at the start).
    horizon: f64,
    /// How many of the run's events the state had.
    events: usize,
    /// Per UAV: how many track samples the state had.
    tracks: Vec<usize>,
    /// Per UAV: the exposure integrals of the pieces flown in the next step (empty after the
    /// last). A resumed run's first stretch ends earlier, so every piece it passes whole but
    /// the last is one of these, with the same bounds: the same integral, not computed again.
    next_pieces: Vec<Vec<PieceIntegral>>,
}

impl Checkpoint {
    /// The state of `sim` (its events and tracks counted, not copied).
    fn of(sim: &mut Sim, step: u64, horizon: f64) -> Self {
        let events = std::mem::take(&mut sim.events);
        let tracks = std::mem::take(&mut sim.tracks);
        let flown = sim.flown_pieces.take();
        let copy = sim.clone();
        sim.events = events;
        sim.tracks = tracks;
        sim.flown_pieces = flown;
        let tracks = sim.tracks.iter().map(Vec::len).collect();
        Checkpoint { sim: copy, step, horizon, events: sim.events.len(), tracks, next_pieces: Vec::new() }
    }
}

/// Why a run could not be resumed.
#[derive(Debug, thiserror::Error)]
pub enum ResumeError {
    /// The scenario is not the recorded one with timed pop-ups appended.
    #[error("cannot resume the recorded mission: {0}")]
    NotAnExtension(String),
    /// The resumed simulation failed.
    #[error(transparent)]
    Sim(#[from] SimError),
}

/// A finished simulation with checkpoints of its state, to be resumed with more timed pop-ups
/// ([`Recorded::resume`]). Made by [`record`] or [`record_planned`].
pub struct Recorded {
    result: SimResult,
    /// Ascending by step; the first is the start.
    checkpoints: Vec<Arc<Checkpoint>>,
    /// Steps between kept checkpoints.
    stride: u64,
    /// For a resumed run: the time of the state it resumed from (s).
    resumed_from: Option<f64>,
}

/// [`crate::sim::simulate`], keeping checkpoints.
pub fn record(scenario: &Scenario, opts: &SimOptions) -> Result<Recorded, SimError> {
    let initial = plan_mission_by(scenario, &PlanOptions { solver: opts.solver, ..PlanOptions::default() }, opts.policy)?;
    record_planned(scenario, initial, opts)
}

/// [`crate::sim::simulate_planned`] (same requirements on `initial`), keeping checkpoints.
pub fn record_planned(scenario: &Scenario, initial: MissionPlan, opts: &SimOptions) -> Result<Recorded, SimError> {
    let draws = scenario.attrition.map(|a| super::attrition::Draws::new(&a, a.seed, scenario.uavs.len()));
    let mut sim = Sim::from_plan(Arc::new(scenario.clone()), opts, initial, draws);
    let start = Checkpoint::of(&mut sim, 0, f64::NEG_INFINITY);
    drive(sim, Vec::new(), Some(start), 1, &mut |_| {})
}

/// Run `sim` to the end, keeping checkpoints after `kept` every `stride` steps within
/// [`MAX_CHECKPOINTS`]; `open` is the state `sim` is in when it is to be kept (else the last of
/// `kept` is). `on_events` sees each step's new events.
fn drive(
    mut sim: Sim,
    mut kept: Vec<Arc<Checkpoint>>,
    mut open: Option<Checkpoint>,
    mut stride: u64,
    on_events: &mut dyn FnMut(&[Event]),
) -> Result<Recorded, SimError> {
    let last = open.as_ref().map_or_else(|| kept.last().map(|c| (c.step, c.horizon)), |c| Some((c.step, c.horizon)));
    let (mut step, mut horizon) = last.expect("a run starts from a checkpoint");
    let limit = sim.s.simulation.time_limit;
    sim.flown_pieces = Some(Vec::new());
    let status = loop {
        // The step's horizon (module docs): what `Sim::step` looks ahead to. Only skipping
        // pop-ups known already, `next_events` leaves the state as the step finds it.
        let ahead = sim.next_events().0.min(limit);
        let before = sim.events.len();
        let done = sim.step()?;
        on_events(&sim.events[before..]);
        if let Some(mut c) = open.take() {
            c.next_pieces = sim.flown_pieces.replace(Vec::new()).unwrap_or_default();
            kept.push(Arc::new(c));
            if kept.len() > MAX_CHECKPOINTS {
                stride *= 2;
                kept.retain(|c| c.step % stride == 0);
            }
        }
        if let Some(status) = done {
            break status;
        }
        step += 1;
        horizon = horizon.max(ahead);
        if step % stride == 0 {
            open = Some(Checkpoint::of(&mut sim, step, horizon));
        }
    };
    let before = sim.events.len();
    let summary = sim.finish(status);
    on_events(&sim.events[before..]);
    let mut result = sim.into_result(summary);
    // The plan's scenario is the run's (a resumed run carries the plan of the recorded one).
    if result.initial.scenario != result.scenario {
        result.initial.scenario = result.scenario.clone();
    }
    Ok(Recorded { result, checkpoints: kept, stride, resumed_from: None })
}

impl Recorded {
    /// The finished simulation.
    pub fn result(&self) -> &SimResult {
        &self.result
    }

    /// The finished simulation, without the checkpoints.
    pub fn into_result(self) -> SimResult {
        self.result
    }

    /// Times of the kept states (s), ascending; the first is the start (0).
    pub fn checkpoint_times(&self) -> Vec<f64> {
        self.checkpoints.iter().map(|c| c.sim.t).collect()
    }

    /// For a run made by [`Recorded::resume`]: the time of the state it resumed from (s).
    pub fn resumed_from(&self) -> Option<f64> {
        self.resumed_from
    }

    /// The run of `scenario`, which must be the recorded scenario with timed pop-ups appended to
    /// its `popups` (its `notes` may differ): resumed from the last kept state that precedes the
    /// earliest of their times (module docs) and run to the end. The result is the simulation of
    /// `scenario` from t = 0, event for event, except the decisions' wall-clock figures.
    pub fn resume(&self, scenario: &Scenario) -> Result<Recorded, ResumeError> {
        self.resume_with(scenario, &mut |_| {})
    }

    /// [`Recorded::resume`], calling `on_events` with the events of each step as they are made
    /// (a caller may answer from a decision before the run ends).
    pub fn resume_with(&self, scenario: &Scenario, on_events: &mut dyn FnMut(&[Event])) -> Result<Recorded, ResumeError> {
            let first = self.first_added(scenario)?;
        // Horizons are kept as running maxima, so the usable checkpoints are a prefix; the
        // start (horizon −∞) always is one.
        let usable = self.checkpoints.partition_point(|c| c.horizon < first).max(1);
        let c = &self.checkpoints[usable - 1];
        let mut sim = c.sim.clone();
        sim.events = self.result.events[..c.events].to_vec();
        sim.tracks = self.result.tracks.iter().zip(&c.tracks).map(|(t, &n)| t[..n].to_vec()).collect();
        for k in sim.popup_known.len()..scenario.popups.len() {
            let t = scenario.popups[k].time.expect("checked: added pop-ups are timed");
            sim.popup_known.push(false);
            sim.sensing.add_timed(k, t);
        }
        sim.s = Arc::new(scenario.clone());
        // The first stretch reuses the integrals of the pieces the recorded one passed whole
        // (with attrition, in the loss search too).
        if c.next_pieces.len() == sim.uavs.len() {
            sim.pending = Some(Pending::Pieces { t0: sim.t, pieces: c.next_pieces.clone() });
        }
        let mut run = drive(sim, self.checkpoints[..usable].to_vec(), None, self.stride, on_events)?;
        run.resumed_from = Some(c.sim.t);
        Ok(run)
    }

    /// The earliest time of the pop-ups `scenario` adds to the recorded one (s; +∞ when none),
    /// or why `scenario` is not the recorded one with timed pop-ups appended.
    fn first_added(&self, scenario: &Scenario) -> Result<f64, ResumeError> {
        let old = &self.result.scenario;
        let refuse = |why: String| Err(ResumeError::NotAnExtension(why));
        let n = old.popups.len();
        if scenario.popups.len() < n || scenario.popups[..n] != old.popups[..] {
            return refuse(format!("the recorded scenario's {n} pop-ups are not the first of the new scenario's"));
        }
        let bare = |s: &Scenario| Scenario { popups: Vec::new(), notes: Vec::new(), ..s.clone() };
        if bare(scenario) != bare(old) {
            return refuse("the scenarios differ in more than their pop-ups".into());
        }
        let mut first = f64::INFINITY;
        for (k, p) in scenario.popups.iter().enumerate().skip(n) {
            match p.time {
                Some(t) if t.is_finite() => first = first.min(t),
                _ => return refuse(format!("popup[{k}].time: an added pop-up must have a finite time")),
            }
        }
        Ok(first)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Vec2;
    use crate::scenario::{Attrition, Popup, Reassign};
    use crate::sim::{EventKind, simulate_planned};

    fn paper() -> Scenario {
        crate::scenario::load_str(include_str!("../../scenarios/paper.toml"), crate::scenario::Format::Toml).expect("paper loads")
    }

    /// A generated mission with sensed pop-ups, replans and reassignments.
    fn generated() -> Scenario {
        let p = crate::generate::GenerateParams { seed: 4, popups: 4, threats: 30, ..Default::default() };
        let mut s = crate::generate::generate(&p).expect("generates");
        s.simulation.hits_required = 2;
        s.simulation.reassign = Reassign::All;
        for u in &mut s.uavs {
            u.sensor_range = u.sensor_range.max(600.0);
        }
        s
    }

    /// sim.json of `r` with the decisions' wall-clock figures zeroed.
    fn json(r: &SimResult) -> String {
        let mut r = r.clone();
        for e in &mut r.events {
            if let EventKind::Replan(x) | EventKind::Reassign { record: x, .. } = &mut e.kind {
                x.compute_s = 0.0;
                x.report_s = 0.0;
            }
        }
        String::from_utf8(crate::export::sim::sim_json(&r)).expect("UTF-8")
    }

    fn plan(s: &Scenario, opts: &SimOptions) -> MissionPlan {
        plan_mission_by(s, &PlanOptions { solver: opts.solver, ..PlanOptions::default() }, opts.policy).expect("plans")
    }

    /// The mission of `s` from t = 0 (reusing the t = 0 plan `initial`, as `simulate` would make it).
    fn fresh(s: &Scenario, initial: &MissionPlan, opts: &SimOptions) -> SimResult {
        let mut initial = initial.clone();
        initial.scenario = s.clone();
        simulate_planned(s, initial, opts).expect("simulates")
    }

    /// `s` with a timed pop-up at `position` at `t`.
    fn with_popup(s: &Scenario, position: Vec2, t: f64) -> Scenario {
        let mut s = s.clone();
        s.popups.push(Popup { position, strength: 1.0, time: Some(t) });
        s
    }

    /// A point on the first route, ahead of its UAV.
    fn on_route(initial: &MissionPlan, frac: f64) -> Vec2 {
        let tr = &initial.decision.routes[0].trajectory;
        tr.pose_at(frac * tr.length()).position
    }

    /// Pop-up times: before the first event, between events, exactly at every distinct event
    /// time (decisions, strikes, losses), after the last decision, and at the end.
    fn probe_times(r: &SimResult) -> Vec<f64> {
        let mut at: Vec<f64> = r.events.iter().map(|e| e.t).collect();
        at.dedup();
        let mut out = vec![0.0, 0.5 * at[0]];
        out.extend(at.windows(2).map(|w| 0.5 * (w[0] + w[1])));
        out.extend(&at);
        let last_decision = r.events.iter().rev().find(|e| matches!(e.kind, EventKind::Replan(_) | EventKind::Reassign { .. }));
        if let Some(d) = last_decision {
            out.push(0.5 * (d.t + r.summary.end_time));
        }
        out.push(r.summary.end_time);
        out
    }

    /// Every resumed run of `s` plus a pop-up at a probe time is the run from scratch; returns how
    /// many resumed from a state after the start.
    fn check(s: &Scenario, opts: &SimOptions) -> usize {
        let initial = plan(s, opts);
        let rec = record_planned(s, initial.clone(), opts).expect("records");
        assert_eq!(json(rec.result()), json(&fresh(s, &initial, opts)), "a recorded run is the plain run");
        let p = on_route(&initial, 0.6);
        let mut later = 0;
        for t in probe_times(rec.result()) {
            let s2 = with_popup(s, p, t);
            let resumed = rec.resume(&s2).expect("resumes");
            let from = resumed.resumed_from().expect("resumed");
            assert!(from <= t, "t = {t}: resumed from {from}");
            later += usize::from(from > 0.0);
            assert_eq!(json(resumed.result()), json(&fresh(&s2, &initial, opts)), "pop-up at t = {t}");
            assert_eq!(resumed.result().final_no_fly, fresh(&s2, &initial, opts).final_no_fly);
        }
        later
    }

    #[test]
    fn resumed_paper_missions_are_the_missions_from_scratch() {
        assert!(check(&paper(), &SimOptions::default()) > 3);
    }

    #[test]
    fn resumed_generated_missions_are_the_missions_from_scratch() {
        let s = generated();
        let r = crate::sim::simulate(&s, &SimOptions::default()).unwrap();
        let decisions = r.events.iter().filter(|e| matches!(e.kind, EventKind::Replan(_) | EventKind::Reassign { .. })).count();
        assert!(decisions >= 3, "{decisions} decisions");
        assert!(check(&s, &SimOptions::default()) > 3);
        // Decisions through Planner::decide instead of the live graph.
        check(&s, &SimOptions { incremental: false, ..Default::default() });
    }

    #[test]
    fn resumed_missions_with_losses_are_the_missions_from_scratch() {
        let mut s = generated();
        let r = crate::sim::simulate(&s, &SimOptions::default()).unwrap();
        let mut x: Vec<f64> = r.summary.exposure.iter().copied().filter(|x| x.is_finite() && *x > 0.0).collect();
        x.sort_by(f64::total_cmp);
        // About half the UAVs' budgets run out before the end (exposure ~ Exp(kappa)).
        s.attrition = Some(Attrition { kappa: 1.4 / x[x.len() / 2], p_kill: 0.7, seed: 11 });
        let r = crate::sim::simulate(&s, &SimOptions::default()).unwrap();
        assert!(r.events.iter().any(|e| matches!(e.kind, EventKind::Loss { .. })), "the mission has losses");
        check(&s, &SimOptions::default());
    }

    #[test]
    fn a_resumed_run_resumes_again() {
        let s = generated();
        let opts = SimOptions::default();
        let initial = plan(&s, &opts);
        let rec = record_planned(&s, initial.clone(), &opts).unwrap();
        let end = rec.result().summary.end_time;
        let (a, b) = (on_route(&initial, 0.5), on_route(&initial, 0.8));
        for (t1, t2) in [(0.4 * end, 0.6 * end), (0.6 * end, 0.3 * end), (0.5 * end, 0.5 * end)] {
            let s1 = with_popup(&s, a, t1);
            let first = rec.resume(&s1).unwrap();
            let s2 = with_popup(&s1, b, t2);
            let second = first.resume(&s2).unwrap();
            assert_eq!(json(second.result()), json(&fresh(&s2, &initial, &opts)), "pop-ups at {t1} s, then {t2} s");
            // Both at once from the first recording: the same.
            assert_eq!(json(rec.resume(&s2).unwrap().result()), json(second.result()));
        }
    }

    #[test]
    fn checkpoints_stay_within_the_bound_evenly_spread() {
        let mut s = paper();
        let opts = SimOptions::default();
        let initial = plan(&s, &opts);
        let end = record_planned(&s, initial.clone(), &opts).unwrap().result().summary.end_time;
        // 300 timed pop-ups in a corner, at distinct times: a step each.
        let corner = s.region.min + (s.region.max - s.region.min) * 0.02;
        for k in 0..300 {
            let t = end * 0.9 * (k as f64 + 0.5) / 300.0;
            s.popups.push(Popup { position: corner + Vec2::new(k as f64, 0.0), strength: 1e-3, time: Some(t) });
        }
        let rec = record_planned(&s, initial.clone(), &opts).unwrap();
        let steps = rec.result().events.iter().filter(|e| matches!(e.kind, EventKind::PopupDetected { .. })).count();
        assert!(steps >= 300);
        let times = rec.checkpoint_times();
        assert!(times.len() <= MAX_CHECKPOINTS && times.len() > MAX_CHECKPOINTS / 2, "{} checkpoints", times.len());
        assert_eq!(times[0], 0.0);
        assert!(times.windows(2).all(|w| w[0] <= w[1]));
        let steps: Vec<u64> = rec.checkpoints.iter().map(|c| c.step).collect();
        assert!(steps.windows(2).all(|w| w[1] - w[0] == rec.stride), "every {} steps: {steps:?}", rec.stride);
        // Resuming from the thinned checkpoints is still exact.
        let p = on_route(&initial, 0.7);
        for t in [0.1 * end, 0.45 * end, 0.8 * end] {
            let s2 = with_popup(&s, p, t);
            assert_eq!(json(rec.resume(&s2).unwrap().result()), json(&fresh(&s2, &initial, &opts)), "t = {t}");
        }
    }

    #[test]
    fn only_timed_popups_appended_resume() {
        let s = paper();
        let rec = record(&s, &SimOptions::default()).unwrap();
        let mut other = s.clone();
        other.uavs[0].speed *= 1.5;
        assert!(matches!(rec.resume(&other), Err(ResumeError::NotAnExtension(_))));
        let mut sensed = s.clone();
        sensed.popups.push(Popup { position: Vec2::new(1.0, 1.0), strength: 1.0, time: None });
        let e = rec.resume(&sensed).err().expect("refused").to_string();
        assert!(e.contains(&format!("popup[{}].time", s.popups.len())), "{e}");
        let mut fewer = s.clone();
        fewer.popups.clear();
        assert!(rec.resume(&fewer).is_err());
        // Nothing added: the recorded run again.
        assert_eq!(json(rec.resume(&s).unwrap().result()), json(rec.result()));
    }
}
