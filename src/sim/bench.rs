//! The pop-up event benchmark: one run that times the incremental event path (insertion, update,
//! searches, routes) and planning the same state from scratch (`Planner::new` +
//! `decide(Targeting::Keep)`), and checks that both give the same routes.
//!
//! # Scenario
//!
//! [`crate::generate::generate`] with `threats` threats, `uavs` UAVs and [`BENCH_TARGETS`]
//! targets in a square region of side `BENCH_SPACING · sqrt(threats)` (a mean threat spacing of
//! about [`BENCH_SPACING`]). UAV `i` is planned to target `i mod 10` from its start, then flown
//! [`BENCH_FLOWN`] of its trajectory; that is the state before the event. The pop-up (strength 1)
//! appears at the centre of the region, slightly off the lattice of round coordinates.
//!
//! [`BENCH_RUNS`] pop-ups appear one after the other near the centre, [`BENCH_GAP`] of flight
//! apart (every UAV flies on along the route of the previous event), each an event timed on the
//! evolving state (median reported, and the first); the from-scratch plan is of the state at the
//! last one, timed once, and its routes are compared with the last event's: waypoints, and the
//! trajectories bit for bit. As in a simulation, the UAVs' corridor legs are kept from one
//! decision to the next (`decide::RouteMemos`), from the t = 0 plan on; the from-scratch plan
//! keeps none.

use crate::decide::{Agent, Targeting};
use crate::generate::{GenerateParams, generate};
use crate::geom::Vec2;
use crate::graph::GraphParams;
use crate::plan::Planner;
use crate::scenario::Threat;
use crate::sim::live::{LiveGraph, ReplanStats};
use crate::trajectory::corridor::LEGS_EVALUATED;
use std::fmt;
use std::sync::atomic::Ordering;
use std::time::Instant;

/// Number of targets of the benchmark scenario.
pub const BENCH_TARGETS: usize = 10;
/// Mean threat spacing the region is sized for (m).
pub const BENCH_SPACING: f64 = 300.0;
/// Fraction of its t = 0 trajectory every UAV has flown before the pop-up.
pub const BENCH_FLOWN: f64 = 0.3;
/// Timed repetitions of the incremental event (the median is reported).
pub const BENCH_RUNS: usize = 5;
/// Flight between two successive pop-ups (s): every UAV flies on along its new route.
pub const BENCH_GAP: f64 = 10.0;

/// Stage times of one incremental pop-up event (s).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EventTimes {
    /// `Planner::insert_threat`: triangulation insertion and field insertion.
    pub insert: f64,
    /// `LiveGraph::update`.
    pub update: f64,
    /// Path searches of the replan (including `J_max`/`L_max` and reference repair).
    pub searches: f64,
    /// Trajectory building (waypoint headings, Eq. 6–9 segments).
    pub trajectories: f64,
    /// The decision: insertion through trajectories, every UAV with its new trajectory.
    pub decided: f64,
    /// The routes' report figures (quality, keep-out), measured after the decision.
    pub figures: f64,
    /// The whole event, figures included.
    pub total: f64,
    /// CPU time of the whole event, all threads (s; from `/proc/self/stat`, 10 ms resolution;
    /// 0 where it cannot be read). Less noisy than wall time on a shared machine.
    pub cpu: f64,
    /// Dubins legs the corridor constructions computed for the event's trajectories.
    pub legs: f64,
}

/// Clock ticks per second of `/proc/self/stat` (`USER_HZ`, 100 on Linux).
const USER_HZ: f64 = 100.0;

/// User plus system CPU time of this process, all threads (s), where `/proc` tells.
pub fn process_cpu_seconds() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the command name (which is parenthesised and may hold spaces).
    let rest = &s[s.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let utime: f64 = f.get(11)?.parse().ok()?;
    let stime: f64 = f.get(12)?.parse().ok()?;
    Some((utime + stime) / USER_HZ)
}

/// Stage times of planning the same state from scratch (s).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ScratchTimes {
    /// Triangulation build.
    pub triangulation: f64,
    /// Field build and evaluations.
    pub field: f64,
    /// Graph build (without field evaluations).
    pub graph: f64,
    /// All searches.
    pub paths: f64,
    /// Trajectories (route building).
    pub routes: f64,
    /// The whole from-scratch plan.
    pub total: f64,
}

/// The figures of one [`event_bench`] run.
#[derive(Clone, Debug, PartialEq)]
pub struct EventBenchReport {
    /// Threats before the pop-up.
    pub threats: usize,
    /// UAVs (all flying).
    pub uavs: usize,
    /// Targets.
    pub targets: usize,
    /// Generator seed.
    pub seed: u64,
    /// Side of the square region (m).
    pub side: f64,
    /// Rayon threads.
    pub threads: usize,
    /// Seeding the incremental state from the t = 0 decision (`LiveGraph::from_graph`), once per
    /// mission, not part of the event (s).
    pub seed_live: f64,
    /// The incremental event (median of [`BENCH_RUNS`] successive pop-ups).
    pub event: EventTimes,
    /// Total of the first of those events (s).
    pub first_event: f64,
    /// The same state from scratch.
    pub scratch: ScratchTimes,
    /// Routes whose waypoints differ from the from-scratch routes (beyond 1e-9 m).
    pub differing_routes: usize,
    /// Of those, how many have path weights within 1e-9 relative (a tie SPEC §3 allows).
    pub tied_routes: usize,
    /// Routes whose trajectories equal the from-scratch ones bit for bit.
    pub identical_trajectories: usize,
    /// Search figures of the last incremental replan.
    pub stats: ReplanStats,
}

impl EventBenchReport {
    /// From-scratch time over event time.
    pub fn speedup(&self) -> f64 {
        self.scratch.total / self.event.total
    }
}

fn ms(s: f64) -> f64 {
    1e3 * s
}

impl fmt::Display for EventBenchReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (e, s) = (&self.event, &self.scratch);
        writeln!(
            f,
            "pop-up event: {} threats, {} UAVs, {} targets, region {:.0} m square, seed {}, {} threads",
            self.threats, self.uavs, self.targets, self.side, self.seed, self.threads
        )?;
        writeln!(f, "  incremental (median of {BENCH_RUNS} successive)  from scratch (state after the last)")?;
        writeln!(f, "    insert   {:>9.2} ms        triangulation {:>9.2} ms", ms(e.insert), ms(s.triangulation))?;
        writeln!(f, "    update   {:>9.2} ms        field         {:>9.2} ms", ms(e.update), ms(s.field))?;
        writeln!(f, "    searches {:>9.2} ms        graph         {:>9.2} ms", ms(e.searches), ms(s.graph))?;
        writeln!(f, "    trajectories {:>5.2} ms        paths         {:>9.2} ms", ms(e.trajectories), ms(s.paths))?;
        writeln!(f, "    = decided {:>6.2} ms        routes        {:>9.2} ms", ms(e.decided), ms(s.routes))?;
        writeln!(f, "    figures  {:>9.2} ms", ms(e.figures))?;
        writeln!(f, "    total    {:>9.2} ms        total         {:>9.2} ms", ms(e.total), ms(s.total))?;
        writeln!(f, "    cpu      {:>9.2} ms (all threads)   {:.0} Dubins legs", ms(e.cpu), e.legs)?;
        writeln!(
            f,
            "  every UAV has its new trajectory after {:.1} ms ({:.1}x faster than from scratch); with the routes' report figures (quality, keep-out) {:.1} ms ({:.1}x)",
            ms(e.decided),
            self.scratch.total / e.decided,
            ms(e.total),
            self.speedup()
        )?;
        writeln!(
            f,
            "  first event {:.1} ms; seeding the live state (graph copy, reference distances) once per mission: {:.1} ms",
            ms(self.first_event),
            ms(self.seed_live)
        )?;
        writeln!(
            f,
            "  searches: {} nodes settled, {} fresh midpoints, {} references rebuilt, potential scale {:.6}",
            self.stats.settled, self.stats.fresh_nodes, self.stats.rebuilt, self.stats.min_scale
        )?;
        write!(
            f,
            "  routes differing from scratch: {} of {} ({} of them exact ties within 1e-9); trajectories identical bit for bit: {}",
            self.differing_routes, self.uavs, self.tied_routes, self.identical_trajectories
        )
    }
}

/// Why the benchmark could not run.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// The generator refused.
    #[error(transparent)]
    Generate(#[from] crate::generate::GenerateError),
    /// Planning failed.
    #[error(transparent)]
    Sim(#[from] crate::sim::SimError),
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Time one pop-up event at `threats` threats and `uavs` UAVs (see the module docs).
pub fn event_bench(threats: usize, uavs: usize, seed: u64) -> Result<EventBenchReport, BenchError> {
    let side = BENCH_SPACING * (threats.max(1) as f64).sqrt();
    let p = GenerateParams {
        uavs,
        targets: BENCH_TARGETS,
        threats,
        popups: 0,
        seed,
        size: Vec2::new(side, side),
        ..GenerateParams::default()
    };
    let scenario = generate(&p)?;
    let mut planner = Planner::for_scenario(&scenario).map_err(crate::sim::SimError::from)?;
    planner.route_memos = Some(std::sync::Arc::new(crate::decide::RouteMemos::new(scenario.uavs.len())));
    let targets: Vec<usize> = (0..scenario.targets.len()).collect();
    let keep: Vec<usize> = (0..uavs).map(|i| i % scenario.targets.len()).collect();
    let start = Agent::initial(&scenario);
    let d0 = planner.decide(&scenario, &start, &targets, Targeting::Keep(&keep)).map_err(crate::sim::SimError::from)?;
    let clock = Instant::now();
    let mut live = LiveGraph::from_graph(&planner.triangulation, planner.params, &d0.paths.graph);
    live.route_memos = planner.route_memos.clone();
    let goals: Vec<Vec2> = scenario.targets.iter().map(|t| t.position).collect();
    live.prepare(&planner.triangulation, &goals);
    let seed_live = clock.elapsed().as_secs_f64();
    // Fly every routed UAV part of its trajectory.
    let mut agents = start.clone();
    for r in &d0.routes {
        agents[r.uav].pose = r.trajectory.pose_at(BENCH_FLOWN * r.trajectory.length());
    }
    let centre = scenario.region.min + scenario.region.size() * 0.5;
    let popups: Vec<Threat> = (0..BENCH_RUNS)
        .map(|k| Threat { position: centre + Vec2::new(13.7 + 211.3 * k as f64, -21.1 + 97.9 * k as f64), strength: 1.0 })
        .collect();

    // Successive pop-ups on one state, as in a mission (the first also repairs the references
    // from the t = 0 state, and its UAVs have flown further since their last construction).
    let mut runs: Vec<EventTimes> = Vec::with_capacity(BENCH_RUNS);
    let mut last: Option<crate::sim::live::LiveDecision> = None;
    for &popup in &popups {
        for r in last.iter().flat_map(|d| &d.routes) {
            let flown = BENCH_GAP * scenario.uavs[r.uav].speed;
            agents[r.uav].pose = r.trajectory.pose_at(flown.min(r.trajectory.length()));
        }
        let cpu0 = process_cpu_seconds();
        let legs0 = LEGS_EVALUATED.load(Ordering::Relaxed);
        let clock = Instant::now();
        planner.insert_threat(popup).map_err(crate::sim::SimError::from)?;
        let insert = clock.elapsed().as_secs_f64();
        let c = Instant::now();
        live.update(&planner.triangulation, &planner.field, popup);
        let update = c.elapsed().as_secs_f64();
        let d = live.replan(&planner.triangulation, &scenario, &agents, &targets, &keep);
        let total = clock.elapsed().as_secs_f64();
        let decided = total - d.figures_s;
        let cpu = cpu0.zip(process_cpu_seconds()).map_or(0.0, |(a, b)| b - a);
        let legs = (LEGS_EVALUATED.load(Ordering::Relaxed) - legs0) as f64;
        runs.push(EventTimes {
            insert,
            update,
            searches: d.searches_s,
            trajectories: d.trajectories_s,
            decided,
            figures: d.figures_s,
            total,
            cpu,
            legs,
        });
        last = Some(d);
    }
    let first_event = runs[0].total;
    let m = |f: fn(&EventTimes) -> f64| median(runs.iter().map(f).collect());
    let event = EventTimes {
        insert: m(|t| t.insert),
        update: m(|t| t.update),
        searches: m(|t| t.searches),
        trajectories: m(|t| t.trajectories),
        decided: m(|t| t.decided),
        figures: m(|t| t.figures),
        total: m(|t| t.total),
        cpu: m(|t| t.cpu),
        legs: m(|t| t.legs),
    };
    let live_d = last.expect("BENCH_RUNS > 0");

    // The same state from scratch.
    let mut all = scenario.threats.clone();
    all.extend_from_slice(&popups);
    let clock = Instant::now();
    let params = GraphParams::new(scenario.weights, &scenario.planner);
    let mut fresh = Planner::new(scenario.region, params, &all).map_err(crate::sim::SimError::from)?;
    let d = fresh.decide(&scenario, &agents, &targets, Targeting::Keep(&keep)).map_err(crate::sim::SimError::from)?;
    let total = clock.elapsed().as_secs_f64();
    let t = d.timings;
    let scratch = ScratchTimes {
        triangulation: t.triangulation,
        field: t.threat_field,
        graph: t.graph,
        paths: t.paths,
        routes: t.trajectories,
        total,
    };

    // Equivalence.
    let mut differing_routes = 0;
    let mut tied_routes = 0;
    let mut identical_trajectories = 0;
    for (i, a) in d.routes.iter().enumerate() {
        let Some(b) = live_d.routes.iter().find(|r| r.uav == a.uav) else {
            differing_routes += 1;
            continue;
        };
        identical_trajectories += usize::from(a.trajectory == b.trajectory);
        let same = a.waypoints.len() == b.waypoints.len()
            && a.waypoints.iter().zip(&b.waypoints).all(|(p, q)| p.position.dist(q.position) <= 1e-9);
        if !same {
            differing_routes += 1;
            let col = targets.iter().position(|&t| t == a.target).expect("kept target");
            let w = d.paths.path(i, col).map(|p| p.weight);
            let lw = live_d.weights.iter().find(|(u, _)| *u == a.uav).map(|&(_, w)| w);
            if let (Some(w), Some(lw)) = (w, lw) {
                if (w - lw).abs() <= 1e-9 * w.abs().max(lw.abs()) {
                    tied_routes += 1;
                }
            }
        }
    }
    differing_routes += live_d.routes.len().saturating_sub(d.routes.len());

    Ok(EventBenchReport {
        threats,
        uavs,
        targets: scenario.targets.len(),
        seed,
        side,
        threads: rayon::current_num_threads(),
        seed_live,
        event,
        first_event,
        scratch,
        differing_routes,
        tied_routes,
        identical_trajectories,
        stats: live_d.stats,
    })
}
