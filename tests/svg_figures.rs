//! The SVG figures on the paper scenario, generated scenarios and degenerate inputs: well-formed,
//! expected elements, deterministic.

use uavcoop::assignment::Solver;
use uavcoop::decide::{MissionPlan, plan_mission};
use uavcoop::export::svg::{self, FigureOptions, well_formed};
use uavcoop::generate::{GenerateParams, generate};
use uavcoop::scenario::{Format, Scenario, load_file, load_str};
use uavcoop::sim::{SimOptions, simulate};

fn paper() -> Scenario {
    load_file(std::path::Path::new("scenarios/paper.toml")).expect("paper scenario")
}

/// The paper scenario with 1500 m sensors: its pop-up threat is detected earlier than with the
/// shipped 800 m, from further away.
fn paper_detecting() -> Scenario {
    let mut s = paper();
    for u in &mut s.uavs {
        u.sensor_range = 1500.0;
    }
    s
}

fn plan(s: &Scenario) -> MissionPlan {
    plan_mission(s, Solver::Exact).expect("plan")
}

fn all_plan_figures(p: &MissionPlan, o: &FigureOptions) -> Vec<(&'static str, String)> {
    vec![
        ("fig2", svg::fig2_triangulation(p, o)),
        ("fig3", svg::fig3_graph(p, o)),
        ("fig8", svg::fig8_scenario(p, o)),
        ("fig9", svg::fig9_objective(p, o)),
        ("fig10", svg::fig10_trajectories(p, o)),
    ]
}

fn count(doc: &str, needle: &str) -> usize {
    doc.matches(needle).count()
}

/// Write the figures to `$UAVCOOP_SVG_DIR` when set (to look at them).
fn dump(prefix: &str, figs: &[(&str, String)]) {
    if let Ok(dir) = std::env::var("UAVCOOP_SVG_DIR") {
        for (name, doc) in figs {
            std::fs::write(format!("{dir}/{prefix}_{name}.svg"), doc).unwrap();
        }
    }
}

#[test]
fn paper_figures_are_well_formed_and_complete() {
    let s = paper();
    let p = plan(&s);
    let sim = simulate(&paper_detecting(), &SimOptions::default()).expect("sim");
    let o = FigureOptions::default();
    let mut figs = all_plan_figures(&p, &o);
    figs.push(("fig11", svg::fig11_replan(&sim, &o)));
    let heat = FigureOptions { heat_map: true, ..o };
    figs.push(("fig10_heat", svg::fig10_trajectories(&p, &heat)));
    figs.push(("fig2_heat", svg::fig2_triangulation(&p, &heat)));
    dump("paper", &figs);
    for (name, doc) in &figs {
        well_formed(doc).unwrap_or_else(|e| panic!("{name}: {e}"));
        if *name != "fig9" {
            assert_eq!(count(doc, "class=\"uav\""), s.uavs.len(), "{name}: one UAV marker per UAV");
            assert_eq!(count(doc, "class=\"target\""), s.targets.len(), "{name}: one star per target");
        }
    }
    let fig = |n: &str| &figs.iter().find(|f| f.0 == n).unwrap().1;
    assert_eq!(count(fig("fig10"), "class=\"traj\""), p.decision.routes.len());
    assert_eq!(count(fig("fig2"), "class=\"threat\""), s.threats.len());
    assert_eq!(count(fig("fig8"), "class=\"popup\""), s.popups.len());
    assert_eq!(count(fig("fig3"), "class=\"opt\""), 1);
    assert_eq!(count(fig("fig9"), "class=\"optimum\""), 1);
    let rows = p.patterns.as_ref().unwrap().len();
    assert_eq!(count(fig("fig9"), "class=\"dot\"") + 1, rows);
    assert_eq!(count(fig("fig11"), "class=\"init\""), sim.initial.decision.routes.len());
    assert!(count(fig("fig11"), "class=\"traj\"") >= 1, "updated trajectories drawn");
    assert_eq!(count(fig("fig11"), "class=\"detect\""), 1, "detection point A");
    assert!(fig("fig10_heat").contains("class=\"h"), "heat map drawn");
}

fn generated(threats: usize, seed: u64) -> Scenario {
    generate(&GenerateParams { threats, seed, ..GenerateParams::default() }).expect("generate")
}

/// Every figure of a plan and its simulation: well formed, one marker per UAV and per target,
/// one trajectory path per route, one optimum.
fn check_all(name: &str, s: &Scenario) -> Vec<(&'static str, String)> {
    let p = plan(s);
    let sim = simulate(s, &SimOptions::default()).expect("sim");
    let o = FigureOptions::default();
    let mut figs = all_plan_figures(&p, &o);
    figs.push(("fig11", svg::fig11_replan(&sim, &o)));
    figs.push(("fig2_heat", svg::fig2_triangulation(&p, &FigureOptions { heat_map: true, width_px: 600.0 })));
    dump(name, &figs);
    for (fig, doc) in &figs {
        well_formed(doc).unwrap_or_else(|e| panic!("{name} {fig}: {e}"));
        assert!(!doc.contains("NaN") && !doc.contains("inf"), "{name} {fig}: non-finite number");
        if *fig != "fig9" {
            assert_eq!(count(doc, "class=\"uav\""), s.uavs.len(), "{name} {fig}");
            assert_eq!(count(doc, "class=\"target\""), s.targets.len(), "{name} {fig}");
        }
    }
    let fig = |n: &str| &figs.iter().find(|f| f.0 == n).unwrap().1;
    assert_eq!(count(fig("fig10"), "class=\"traj\""), p.decision.routes.len(), "{name}");
    assert_eq!(count(fig("fig11"), "class=\"init\""), sim.initial.decision.routes.len(), "{name}");
    let optimum = usize::from(p.decision.assignment.is_some());
    assert_eq!(count(fig("fig9"), "class=\"optimum\""), optimum, "{name}");
    figs
}

#[test]
fn generated_scenarios() {
    for seed in [1, 2, 3] {
        check_all(&format!("gen{seed}"), &generated(40, seed));
    }
}

#[test]
fn zero_threats() {
    let s = load_file(std::path::Path::new("scenarios/minimal.toml")).unwrap();
    assert!(s.threats.is_empty());
    let figs = check_all("minimal", &s);
    // No threat dots; the corner-to-corner midpoints are still drawn.
    assert!(figs.iter().all(|(_, d)| !d.contains("class=\"threat\"")));
}

const ONE_UAV: &str = r#"
name = "one"
[[uav]]
id = "U1"
position = [500.0, 3000.0]
speed = 30.0
min_turn_radius = 100.0
[[target]]
id = "TA1"
position = [7500.0, 2500.0]
[[threat]]
position = [4000.0, 3000.0]
[[threat]]
position = [4000.0, 2000.0]
"#;

#[test]
fn one_uav() {
    let s = load_str(ONE_UAV, Format::Toml).unwrap();
    let figs = check_all("one", &s);
    let fig9 = &figs.iter().find(|f| f.0 == "fig9").unwrap().1;
    assert!(fig9.contains("[1]"), "the one assignment is labelled");
}

/// Every triangle no-fly: only a UAV sharing a triangle with a target reaches it.
const UNREACHABLE: &str = r#"
name = "unreachable"
[region]
min = [0.0, 0.0]
max = [1000.0, 1000.0]
[planner]
no_fly_radius = 100000.0
[[uav]]
id = "U1"
position = [100.0, 500.0]
speed = 30.0
min_turn_radius = 20.0
[[uav]]
id = "U2"
position = [900.0, 500.0]
speed = 30.0
min_turn_radius = 20.0
[[target]]
id = "TA1"
position = [150.0, 450.0]
[[threat]]
position = [500.0, 500.0]
"#;

#[test]
fn unreachable_pairs() {
    let s = load_str(UNREACHABLE, Format::Toml).unwrap();
    let p = plan(&s);
    assert_eq!(p.decision.unrouted, vec![1], "U2 cannot reach TA1");
    let figs = check_all("unreachable", &s);
    let fig10 = &figs.iter().find(|f| f.0 == "fig10").unwrap().1;
    assert!(fig10.contains("no route: U2"));
    // A small region: axes in m.
    assert!(fig10.contains("x (m, east)"));
}

#[test]
fn patterns_err_draws_the_optimum_alone() {
    let mut p = plan(&paper());
    p.patterns = Err("too many vehicle patterns".to_string());
    let doc = svg::fig9_objective(&p, &FigureOptions::default());
    well_formed(&doc).unwrap();
    assert_eq!(count(&doc, "class=\"optimum\""), 1);
    assert_eq!(count(&doc, "class=\"dot\""), 0);
    assert!(doc.contains("too many vehicle patterns"));
}

#[test]
fn no_popup_detected_is_said() {
    // The shipped paper scenario's pop-up lies beyond the sensors' reach of the planned routes.
    let sim = simulate(&paper(), &SimOptions::default()).unwrap();
    let doc = svg::fig11_replan(&sim, &FigureOptions::default());
    well_formed(&doc).unwrap();
    let detected = sim.events.iter().filter(|e| matches!(e.kind, uavcoop::sim::EventKind::PopupDetected { .. })).count();
    assert_eq!(count(&doc, "class=\"detect\""), detected);
    // The note (wrapped over lines) says so.
    assert_eq!(doc.contains(">no pop-up threat"), detected == 0);
}

#[test]
fn deterministic() {
    let s = paper_detecting();
    let (p1, p2) = (plan(&s), plan(&s));
    let (s1, s2) = (simulate(&s, &SimOptions::default()).unwrap(), simulate(&s, &SimOptions::default()).unwrap());
    for o in [FigureOptions::default(), FigureOptions { width_px: 1400.0, heat_map: true }] {
        let a = all_plan_figures(&p1, &o);
        let b = all_plan_figures(&p2, &o);
        assert_eq!(a, b);
        assert_eq!(svg::fig11_replan(&s1, &o), svg::fig11_replan(&s2, &o));
    }
}

#[test]
fn thousands_of_threats_are_one_dotted_path() {
    let s = generated(2500, 11);
    let p = plan(&s);
    let o = FigureOptions::default();
    for (name, doc) in all_plan_figures(&p, &o) {
        well_formed(&doc).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(count(&doc, "class=\"threat\""), 0, "{name}: no circle per threat");
        assert!(doc.len() < 1_000_000, "{name}: {} bytes", doc.len());
    }
}

/// The 10 000-threat figures: run with `cargo test --release --test svg_figures -- --ignored`.
#[test]
#[ignore]
fn large_scenario_figures_stay_small() {
    let s = generated(10_000, 7);
    let t = std::time::Instant::now();
    let p = plan(&s);
    eprintln!("plan {:?}", t.elapsed());
    let o = FigureOptions::default();
    let t = std::time::Instant::now();
    let mut figs = all_plan_figures(&p, &o);
    figs.push(("fig10_heat", svg::fig10_trajectories(&p, &FigureOptions { heat_map: true, ..o })));
    eprintln!("figures {:?}", t.elapsed());
    let t = std::time::Instant::now();
    let sim = simulate(&s, &SimOptions::default()).expect("sim");
    figs.push(("fig11", svg::fig11_replan(&sim, &o)));
    eprintln!("sim+fig11 {:?}", t.elapsed());
    dump("large", &figs);
    for (name, doc) in &figs {
        eprintln!("{name}: {} bytes", doc.len());
        well_formed(doc).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(doc.len() < 3_000_000, "{name}: {} bytes", doc.len());
    }
}
