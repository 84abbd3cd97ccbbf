//! The SVG figures on the paper scenario, generated scenarios and degenerate inputs: well-formed,
//! expected elements, deterministic.

use uavcoop::assignment::Solver;
use uavcoop::decide::{MissionPlan, plan_mission};
use uavcoop::export::svg::{self, FigureOptions, well_formed};
use uavcoop::generate::{GenerateParams, generate};
use uavcoop::scenario::{Scenario, load_file};
use uavcoop::sim::{SimOptions, SimResult, simulate};

fn paper() -> Scenario {
    load_file(std::path::Path::new("scenarios/paper.toml")).expect("paper scenario")
}

/// The paper scenario with sensors long enough to detect its pop-up threat on the planned routes.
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
