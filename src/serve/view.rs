//! `GET /api/view`: what the page draws, in one compact document. It is sim.json without what a
//! drawing does not need and a 10 000-threat mission makes large: the graph, the sampled tracks
//! (the page evaluates the line/arc pieces itself), the threat lists of each decision, the
//! routes' figures and portals, and the pattern table's assignments.
//!
//! ```jsonc
//! {
//!   "scenario": { ... },                 // as GET /api/scenario
//!   "file_popups": 1,                    // scenario.popup[..file_popups] came from the file, the rest from users
//!   "triangulation": { "vertices", "threat_vertex", "triangles", "no_fly" },   // t = 0, as plan.json
//!   "final_triangulation": { ... },      // with every detected pop-up inserted (absent: none detected)
//!   "costs": { ... },                   // as plan.json
//!   "assignment": {"targets", "objective", "pattern", "patterns": [{"pattern", "objective"}]},
//!   "routes": [{"uav", "target", "pieces": [[x, y, heading, length, curvature], ...],
//!               "midpoints": [[x, y], ...]}],                               // the t = 0 routes
//!   "events": [{"t", "kind", "uav"?, "target"?, "threat"?, "by"?, "routes"?, "unrouted"?,
//!               "compute_s"?, "objective"?}, ...],                           // sim.json's, trimmed
//!   "summary": { ... }                   // end_time, status, reason, destroyed, fate
//! }
//! ```

use super::state::Mission;
use crate::decide::Route;
use crate::export::json::{AssignmentDoc, CostsDoc, TriangulationDoc};
use crate::scenario::{Scenario, Threat};
use crate::sim::{DecisionRecord, EndStatus, EventKind, UavFate};
use serde::Serialize;
use std::collections::BTreeMap;

#[derive(Serialize)]
struct View<'a> {
    scenario: &'a Scenario,
    file_popups: usize,
    triangulation: TriangulationDoc,
    #[serde(skip_serializing_if = "Option::is_none")]
    final_triangulation: Option<TriangulationDoc>,
    costs: CostsDoc,
    assignment: Option<ViewAssignment>,
    routes: Vec<ViewRoute<'a>>,
    events: Vec<ViewEvent<'a>>,
    summary: ViewSummary<'a>,
}

#[derive(Serialize, Default)]
struct ViewEvent<'a> {
    t: f64,
    kind: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    uav: Option<&'a str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    target: Option<&'a str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    threat: Option<Threat>,
    #[serde(skip_serializing_if = "Option::is_none")]
    popup: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    by: Option<&'a str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    routes: Option<Vec<ViewRoute<'a>>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    unrouted: Option<Vec<&'a str>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    compute_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    objective: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    status: Option<EndStatus>,
    /// A strike: whether it destroyed (attrition's `p_kill`); a loss: where the UAV was lost.
    #[serde(skip_serializing_if = "Option::is_none")]
    hit: Option<bool>,
    #[serde(skip_serializing_if = "Option::is_none")]
    position: Option<crate::geom::Vec2>,
}

/// A route: its trajectory pieces as `[x, y, heading, length, curvature]` (m, rad, m, 1/m) and
/// its graph waypoints.
#[derive(Serialize)]
struct ViewRoute<'a> {
    uav: &'a str,
    target: &'a str,
    pieces: Vec<[f64; 5]>,
    midpoints: Vec<[f64; 2]>,
}

impl<'a> ViewRoute<'a> {
    fn new(s: &'a Scenario, r: &Route) -> Self {
        ViewRoute {
            uav: &s.uavs[r.uav].id,
            target: &s.targets[r.target].id,
            pieces: r.trajectory.pieces().iter().map(|p| [p.start.x, p.start.y, p.heading, p.length, p.curvature]).collect(),
            midpoints: r.waypoints.iter().map(|w| [w.midpoint.x, w.midpoint.y]).collect(),
        }
    }
}

/// The optimum and the Fig. 9 rows (pattern and objective; null: not computed in the budget).
#[derive(Serialize)]
struct ViewAssignment {
    targets: Vec<Option<String>>,
    objective: f64,
    pattern: Vec<usize>,
    patterns: Vec<ViewPattern>,
}

#[derive(Serialize)]
struct ViewPattern {
    pattern: Vec<usize>,
    objective: Option<f64>,
}

impl From<AssignmentDoc> for ViewAssignment {
    fn from(a: AssignmentDoc) -> Self {
        ViewAssignment {
            targets: a.targets,
            objective: a.objective,
            pattern: a.pattern,
            patterns: a.patterns.into_iter().map(|p| ViewPattern { pattern: p.pattern, objective: p.objective }).collect(),
        }
    }
}

#[derive(Serialize)]
struct ViewSummary<'a> {
    end_time: f64,
    status: EndStatus,
    reason: &'static str,
    destroyed: BTreeMap<&'a str, f64>,
    fate: Vec<UavFate>,
}

/// A replan or reassignment: its routes, unrouted UAVs and compute time.
fn decision_event<'a>(s: &'a Scenario, t: f64, kind: &'static str, r: &'a DecisionRecord) -> ViewEvent<'a> {
    ViewEvent {
        t,
        kind,
        routes: Some(r.routes.iter().map(|x| ViewRoute::new(s, x)).collect()),
        unrouted: Some(r.unrouted.iter().map(|&i| s.uavs[i].id.as_str()).collect()),
        compute_s: Some(r.compute_s),
        ..ViewEvent::default()
    }
}

/// A decision event (`replan` or `reassign`) as the view lists it (compact JSON bytes): its
/// routes as trajectory pieces and midpoints only, what the page draws. `None` for any other
/// event.
pub fn decision_view_json(s: &Scenario, e: &crate::sim::Event) -> Option<Vec<u8>> {
    let ev = match &e.kind {
        EventKind::Replan(r) => decision_event(s, e.t, "replan", r),
        EventKind::Reassign { record, objective } => {
            ViewEvent { objective: objective.is_finite().then_some(*objective), ..decision_event(s, e.t, "reassign", record) }
        }
        _ => return None,
    };
    Some(serde_json::to_vec(&ev).expect("documents serialise"))
}

/// The view document of `m` (compact JSON bytes).
pub fn view_json(m: &Mission) -> Vec<u8> {
    let sim = m.sim();
    let s = &sim.scenario;
    let plan = &sim.initial;
    let d = &plan.decision;
    let uid = |i: usize| s.uavs[i].id.as_str();
    let tid = |j: usize| s.targets[j].id.as_str();
    let decision = |t, kind, r| decision_event(s, t, kind, r);
    let events = sim
        .events
        .iter()
        .map(|e| {
            let t = e.t;
            match &e.kind {
                EventKind::PopupDetected { popup, threat, by, .. } => ViewEvent {
                    t,
                    kind: "popup_detected",
                    threat: Some(*threat),
                    popup: Some(*popup),
                    by: by.map(uid),
                    ..ViewEvent::default()
                },
                EventKind::Replan(r) => decision(t, "replan", r),
                EventKind::Reassign { record, objective } => {
                    ViewEvent { objective: objective.is_finite().then_some(*objective), ..decision(t, "reassign", record) }
                }
                EventKind::Strike { uav, target, hit, .. } => ViewEvent {
                    t,
                    kind: "strike",
                    uav: Some(uid(*uav)),
                    target: Some(tid(*target)),
                    hit: *hit,
                    ..ViewEvent::default()
                },
                EventKind::Loss { uav, position } => {
                    ViewEvent { t, kind: "loss", uav: Some(uid(*uav)), position: Some(*position), ..ViewEvent::default() }
                }
                EventKind::TargetDestroyed { target } => {
                    ViewEvent { t, kind: "target_destroyed", target: Some(tid(*target)), ..ViewEvent::default() }
                }
                EventKind::Loiter { uav, target } => {
                    ViewEvent { t, kind: "loiter", uav: Some(uid(*uav)), target: Some(tid(*target)), ..ViewEvent::default() }
                }
                EventKind::Hold { uav, target } => {
                    ViewEvent { t, kind: "hold", uav: Some(uid(*uav)), target: Some(tid(*target)), ..ViewEvent::default() }
                }
                EventKind::End { status } => ViewEvent { t, kind: "end", status: Some(*status), ..ViewEvent::default() },
            }
        })
        .collect();
    let detected = sim.events.iter().any(|e| matches!(e.kind, EventKind::PopupDetected { .. }));
    let final_triangulation =
        detected.then(|| TriangulationDoc::with_no_fly(&sim.final_planner.triangulation, &sim.final_no_fly));
    let sm = &sim.summary;
    let view = View {
        scenario: s,
        file_popups: m.file_popups,
        triangulation: TriangulationDoc::new(&plan.planner.triangulation, &d.paths.graph),
        final_triangulation,
        costs: CostsDoc::new(&d.paths.costs),
        assignment: AssignmentDoc::new(s, d, &plan.patterns, plan.patterns_missing.as_ref(), plan.solver).map(ViewAssignment::from),
        routes: d.routes.iter().map(|r| ViewRoute::new(s, r)).collect(),
        events,
        summary: ViewSummary {
            end_time: sm.end_time,
            status: sm.status,
            reason: sm.status.reason(),
            destroyed: s.targets.iter().zip(&sm.destroyed).filter_map(|(t, d)| d.map(|d| (t.id.as_str(), d))).collect(),
            fate: sm.fate.clone(),
        },
    };
    serde_json::to_vec(&view).expect("documents serialise")
}

/// Columns of [`heatmap_json`]'s grid (rows follow the region's aspect ratio, at most twice as
/// many).
pub const HEATMAP_COLS: usize = 200;

/// The threat cost `J` (Eq. 1) of the scenario's known threats (t = 0) on a grid over the
/// region, as `log10 J` (compact JSON): `{"region": [x0, y0, x1, y1], "cols", "rows",
/// "log10_j": [...]}`, row-major from the top row (largest y) down, each value at its cell's
/// centre (`null` where `J` = 0). Evaluated by the library's threat field (to its 1e-6 bound).
pub fn heatmap_json(m: &Mission) -> Vec<u8> {
    let sim = m.sim();
    let field = &sim.initial.planner.field;
    let r = sim.scenario.region;
    let cols = HEATMAP_COLS;
    let (rows, j) = field.costs_on_grid(&r, cols, 1);
    let log10_j: Vec<Option<f64>> = j.iter().map(|&x| (x > 0.0 && x.is_finite()).then(|| x.log10())).collect();
    #[derive(Serialize)]
    struct Heatmap {
        region: [f64; 4],
        cols: usize,
        rows: usize,
        log10_j: Vec<Option<f64>>,
    }
    let doc = Heatmap { region: [r.min.x, r.min.y, r.max.x, r.max.y], cols, rows, log10_j };
    serde_json::to_vec(&doc).expect("documents serialise")
}

