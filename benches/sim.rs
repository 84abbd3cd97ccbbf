//! The pop-up event path of the simulation (`cargo bench --bench sim`): inserting a pop-up
//! threat, updating the incremental graph state and replanning every flying UAV to its target,
//! against planning the same state from scratch (`Planner::new` + `decide`).
//!
//! State: a generated scenario (`threats` threats, `uavs` UAVs, 10 targets, 8 km × 6 km), every
//! UAV at its start pose and kept on target `i mod 10`, the pop-up in the middle of the region.

use std::sync::OnceLock;
use uavcoop::decide::{Agent, Targeting};
use uavcoop::generate::{GenerateParams, generate};
use uavcoop::geom::{Pose, Vec2};
use uavcoop::graph::GraphParams;
use uavcoop::plan::Planner;
use uavcoop::scenario::{Scenario, Threat};
use uavcoop::sim::live::LiveGraph;

fn main() {
    divan::main();
}

struct State {
    scenario: Scenario,
    planner: Planner,
    live: LiveGraph,
    agents: Vec<Agent>,
    targets: Vec<usize>,
    keep: Vec<usize>,
    popup: Threat,
}

fn state(threats: usize, uavs: usize) -> &'static State {
    static CACHE: OnceLock<std::sync::Mutex<Vec<((usize, usize), &'static State)>>> = OnceLock::new();
    let cache = CACHE.get_or_init(Default::default);
    let mut c = cache.lock().unwrap();
    if let Some((_, s)) = c.iter().find(|(k, _)| *k == (threats, uavs)) {
        return s;
    }
    let scenario = generate(&GenerateParams { uavs, targets: 10, threats, popups: 0, seed: 3, ..Default::default() }).unwrap();
    let mut planner = Planner::for_scenario(&scenario).unwrap();
    let agents: Vec<Agent> = scenario
        .uavs
        .iter()
        .enumerate()
        .map(|(i, u)| Agent { uav: i, pose: Pose::new(u.position, u.heading) })
        .collect();
    let targets: Vec<usize> = (0..scenario.targets.len()).collect();
    let keep: Vec<usize> = (0..uavs).map(|i| i % scenario.targets.len()).collect();
    let d = planner.decide(&scenario, &agents, &targets, Targeting::Keep(&keep)).unwrap();
    let live = LiveGraph::from_graph(&planner.triangulation, planner.params, &d.paths.graph);
    let c0 = scenario.region.min + scenario.region.size() * 0.5;
    let popup = Threat { position: c0 + Vec2::new(13.7, -21.1), strength: 1.0 };
    let s: &'static State = Box::leak(Box::new(State { scenario, planner, live, agents, targets, keep, popup }));
    c.push(((threats, uavs), s));
    s
}

const CASES: [(usize, usize); 4] = [(10_000, 10), (10_000, 100), (100_000, 10), (100_000, 100)];

/// Insertion + incremental update + replanning of every UAV (A*, parallel over UAVs).
#[divan::bench(args = CASES, sample_count = 10, sample_size = 1)]
fn event_incremental(bencher: divan::Bencher, (threats, uavs): (usize, usize)) {
    let s = state(threats, uavs);
    bencher.with_inputs(|| (s.planner.clone(), s.live.clone())).bench_local_values(|(mut planner, mut live)| {
        planner.insert_threat(s.popup).unwrap();
        live.update(&planner.triangulation, &planner.field, s.popup);
        live.replan(&planner.triangulation, &s.scenario, &s.agents, &s.targets, &s.keep)
    });
}

/// The same state planned from scratch: `Planner::new` with every threat, then `decide` (Keep).
#[divan::bench(args = CASES, sample_count = 3, sample_size = 1)]
fn event_from_scratch(bencher: divan::Bencher, (threats, uavs): (usize, usize)) {
    let s = state(threats, uavs);
    let mut all = s.scenario.threats.clone();
    all.push(s.popup);
    let params = GraphParams::new(s.scenario.weights, &s.scenario.planner);
    bencher.bench_local(|| {
        let mut planner = Planner::new(s.scenario.region, params, &all).unwrap();
        planner.decide(&s.scenario, &s.agents, &s.targets, Targeting::Keep(&s.keep)).unwrap()
    });
}
