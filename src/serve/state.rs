//! The server's live mission: the scenario, its simulation, the pop-ups users added, and the
//! planning queue (one job at a time, a bounded number waiting).

use crate::decide::MissionPlan;
use crate::export::{self, json};
use crate::scenario::{Popup, Scenario};
use crate::sim::resume::{Recorded, ResumeError, record};
use crate::sim::{Event, EventKind, SimError, SimOptions, SimResult};
use crate::scenario::Short;
use std::sync::{Arc, OnceLock, RwLock};
use tokio::sync::{Mutex, OwnedMutexGuard, OwnedRwLockWriteGuard, OwnedSemaphorePermit, RwLock as AsyncRwLock, RwLockReadGuard, Semaphore};

/// Planning jobs admitted at once: the one running and those waiting behind it. A job request
/// past it is answered 429 at once.
pub const JOB_SLOTS: usize = 4;

/// One simulated mission, with its documents serialised on first request.
pub struct Mission {
    /// The scenario the simulation ran: the loaded scenario with the users' pop-ups appended to
    /// its `popup` list as timed pop-ups (known at the time they were added).
    pub scenario: Scenario,
    /// How many of `scenario.popups` came from the scenario file (the rest are users').
    pub file_popups: usize,
    /// The simulation of `scenario` (its `initial` is the t = 0 plan), with the checkpoints a
    /// pop-up's mission resumes from.
    run: Recorded,
    plan_json: OnceLock<Arc<Vec<u8>>>,
    sim_json: OnceLock<Arc<Vec<u8>>>,
    view_json: OnceLock<Arc<Vec<u8>>>,
    heatmap_json: OnceLock<Arc<Vec<u8>>>,
    scenario_json: OnceLock<Arc<Vec<u8>>>,
}

impl Mission {
    /// Simulate `scenario` (of which the first `file_popups` pop-ups came from its file).
    pub fn simulate(scenario: Scenario, file_popups: usize, opts: &SimOptions) -> Result<Self, SimError> {
        let run = record(&scenario, opts)?;
        Ok(Mission::of(scenario, file_popups, run))
    }

    fn of(scenario: Scenario, file_popups: usize, run: Recorded) -> Self {
        Mission {
            scenario,
            file_popups,
            run,
            plan_json: OnceLock::new(),
            sim_json: OnceLock::new(),
            view_json: OnceLock::new(),
            heatmap_json: OnceLock::new(),
            scenario_json: OnceLock::new(),
        }
    }

    /// The mission of `scenario`, this one's with timed pop-ups appended ([`Mission::with_popup`]):
    /// this mission's run resumed from its last state before the first of them
    /// ([`crate::sim::resume`]), the same as simulating `scenario` from t = 0.
    pub fn with_popups(&self, scenario: Scenario) -> Result<Self, ResumeError> {
        self.with_popups_seeing(scenario, &mut |_| {})
    }

    /// [`Mission::with_popups`], calling `on_events` with each step's new events as the run
    /// makes them (the caller may answer from a decision before the run ends).
    pub fn with_popups_seeing(&self, scenario: Scenario, on_events: &mut dyn FnMut(&[Event])) -> Result<Self, ResumeError> {
        let run = self.run.resume_with(&scenario, on_events)?;
        Ok(Mission::of(scenario, self.file_popups, run))
    }

    /// The simulation.
    pub fn sim(&self) -> &SimResult {
        self.run.result()
    }

    /// The t = 0 plan.
    pub fn plan(&self) -> &MissionPlan {
        &self.sim().initial
    }

    /// `plan.json` of the t = 0 plan.
    pub fn plan_json(&self) -> Arc<Vec<u8>> {
        self.plan_json.get_or_init(|| Arc::new(json::plan_json(self.plan()))).clone()
    }

    /// `sim.json`.
    pub fn sim_json(&self) -> Arc<Vec<u8>> {
        self.sim_json.get_or_init(|| Arc::new(export::sim::sim_json(self.sim()))).clone()
    }

    /// The heat map of `J` at t = 0 ([`super::view::heatmap_json`]).
    pub fn heatmap_json(&self) -> Arc<Vec<u8>> {
        self.heatmap_json.get_or_init(|| Arc::new(super::view::heatmap_json(self))).clone()
    }

    /// The page's compact document ([`super::view`]).
    pub fn view_json(&self) -> Arc<Vec<u8>> {
        self.view_json.get_or_init(|| Arc::new(super::view::view_json(self))).clone()
    }

    /// The scenario as `plan.json`'s `scenario` section (it loads back as a scenario file).
    pub fn scenario_json(&self) -> Arc<Vec<u8>> {
        self.scenario_json.get_or_init(|| Arc::new(json::to_bytes(&self.scenario))).clone()
    }

    /// The scenario with one more user pop-up (a timed one).
    pub fn with_popup(&self, popup: Popup) -> Scenario {
        let mut s = self.scenario.clone();
        s.popups.push(popup);
        s.notes.clear();
        s
    }

    /// The index in `sim.events` of the decision that followed the detection of pop-up
    /// `popup` ([`decision_after_popup`]).
    pub fn decision_after_popup(&self, popup: usize) -> Option<usize> {
        decision_after_popup(&self.sim().events, popup)
    }
}

/// Whether `e` is the detection of pop-up `popup`.
pub fn is_detection(e: &Event, popup: usize) -> bool {
    matches!(e.kind, EventKind::PopupDetected { popup: k, .. } if k == popup)
}

/// The index in `events` (a simulation's, or one step's) of the decision (a `replan`, or a
/// `reassign` when a target fell at the same instant) that followed the detection of pop-up
/// `popup`, if any (none when no UAV flies by then).
pub fn decision_after_popup(events: &[Event], popup: usize) -> Option<usize> {
    let at = events.iter().position(|e| is_detection(e, popup))?;
    let t = events[at].t;
    events[at..]
        .iter()
        .take_while(|e| e.t == t)
        .position(|e| matches!(e.kind, EventKind::Replan(_) | EventKind::Reassign { .. }))
        .map(|k| at + k)
}

/// The server's state, shared by the handlers.
pub struct AppState {
    /// The current mission. Readers clone the `Arc` and never wait for a planning job.
    current: RwLock<Arc<Mission>>,
    /// Admission to the planning queue ([`JOB_SLOTS`]).
    slots: Arc<Semaphore>,
    /// Held by the one running planning job.
    job: Arc<Mutex<()>>,
    /// Held (written) while a pop-up's mission is being completed after its answer: reads wait
    /// for it, so that they see the mission with that pop-up.
    settled: Arc<AsyncRwLock<()>>,
    /// Simulation options of every job.
    pub options: SimOptions,
}

/// A place in the planning queue; dropping it frees the place.
pub struct Slot(#[allow(dead_code)] OwnedSemaphorePermit);

impl AppState {
    /// The state serving `mission`.
    pub fn new(mission: Mission, options: SimOptions) -> Self {
        AppState {
            current: RwLock::new(Arc::new(mission)),
            slots: Arc::new(Semaphore::new(JOB_SLOTS)),
            job: Arc::new(Mutex::new(())),
            settled: Arc::new(AsyncRwLock::new(())),
            options,
        }
    }

    /// The current mission.
    pub fn current(&self) -> Arc<Mission> {
        match self.current.read() {
            Ok(g) => g.clone(),
            Err(poisoned) => poisoned.into_inner().clone(),
        }
    }

    /// Replace the current mission.
    pub fn replace(&self, m: Mission) {
        let m = Arc::new(m);
        match self.current.write() {
            Ok(mut g) => *g = m,
            Err(poisoned) => *poisoned.into_inner() = m,
        }
    }

    /// A place in the planning queue, or `None` when [`JOB_SLOTS`] are taken.
    pub fn try_slot(&self) -> Option<Slot> {
        self.slots.clone().try_acquire_owned().ok().map(Slot)
    }

    /// Wait for the running job (if any) to finish; jobs run one at a time in the order they
    /// get here.
    pub async fn lock_job(&self) -> OwnedMutexGuard<()> {
        self.job.clone().lock_owned().await
    }

    /// Wait until no pop-up's mission is being completed (reads call this first).
    pub async fn settled(&self) -> RwLockReadGuard<'_, ()> {
        self.settled.read().await
    }

    /// Make reads wait until the guard is dropped.
    pub async fn unsettle(&self) -> OwnedRwLockWriteGuard<()> {
        self.settled.clone().write_owned().await
    }
}

/// Why a pop-up could not be added to `m` at `t` (s), as (field, message); None: it can.
pub fn popup_refusal(m: &Mission, p: crate::geom::Vec2, t: f64) -> Option<(&'static str, String)> {
    let r = &m.scenario.region;
    if !r.contains(p) {
        return Some((
            "position",
            format!(
                "position = [{}, {}]: outside the region [{}, {}] to [{}, {}]",
                Short(p.x), Short(p.y), Short(r.min.x), Short(r.min.y), Short(r.max.x), Short(r.max.y)
            ),
        ));
    }
    let end = m.sim().summary.end_time;
    if !(0.0..=end).contains(&t) {
        return Some(("t", format!("t = {}: must be from 0 to the end of the current simulation, {} s", Short(t), Short(end))));
    }
    None
}
