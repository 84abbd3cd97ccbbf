//! `sim.json` (FORMATS.md): the scenario, the t = 0 plan, the events, the sampled tracks and the
//! summary of a [`SimResult`].
//!
//! Maps keyed by UAV or target id (`tracks`, `summary.*`, a reassignment's `assignment`) keep
//! scenario order. Apart from `timings` and `compute_s`, the same result gives the same bytes.

use super::json::{PlanDoc, RouteDoc, scenario_notes, to_bytes};
use crate::geo::{LatLon, Located, Projection};
use crate::geom::Vec2;
use crate::scenario::{Scenario, Threat};
use crate::sim::{DecisionRecord, EndStatus, Event, EventKind, SimResult, UavFate};
use serde::ser::{SerializeMap, Serializer};
use serde::Serialize;

/// A JSON object with keys in the given order.
pub struct Ordered<V>(Vec<(String, V)>);

impl<V: Serialize> Serialize for Ordered<V> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

/// A flying UAV's pose and target at a decision.
#[derive(Serialize)]
pub struct UavStateDoc<'a> {
    id: &'a str,
    position: Vec2,
    heading: f64,
    target: &'a str,
    #[serde(skip_serializing_if = "Option::is_none")]
    lat_lon: Option<LatLon>,
}

/// One event of `sim.json`'s `events` (FORMATS.md), tagged by `kind`.
#[derive(Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
#[allow(missing_docs)]
pub enum EventDoc<'a> {
    PopupDetected {
        t: f64,
        popup: usize,
        threat: Threat,
        by: Option<&'a str>,
        by_position: Option<Vec2>,
        /// With a scenario origin: the threat's position as `[lat, lon]`.
        #[serde(skip_serializing_if = "Option::is_none")]
        lat_lon: Option<LatLon>,
        /// With a scenario origin: `by_position` as `[lat, lon]`.
        #[serde(skip_serializing_if = "Option::is_none")]
        by_lat_lon: Option<LatLon>,
    },
    Replan {
        t: f64,
        #[serde(flatten)]
        decision: DecisionDoc<'a>,
    },
    Strike {
        t: f64,
        uav: &'a str,
        target: &'a str,
        effective: bool,
        /// With `[attrition]`: whether the strike hit (probability `p_kill`).
        #[serde(skip_serializing_if = "Option::is_none")]
        hit: Option<bool>,
    },
    Loss {
        t: f64,
        uav: &'a str,
        position: Vec2,
        /// With a scenario origin: `position` as `[lat, lon]`.
        #[serde(skip_serializing_if = "Option::is_none")]
        lat_lon: Option<LatLon>,
    },
    TargetDestroyed {
        t: f64,
        target: &'a str,
    },
    Reassign {
        t: f64,
        assignment: Ordered<&'a str>,
        objective: Option<f64>,
        #[serde(flatten)]
        decision: DecisionDoc<'a>,
    },
    Loiter {
        t: f64,
        uav: &'a str,
        target: &'a str,
    },
    Hold {
        t: f64,
        uav: &'a str,
        target: &'a str,
    },
    End {
        t: f64,
        status: EndStatus,
        reason: &'static str,
    },
}

/// `sim.json`'s `summary` (FORMATS.md): maps keyed by id, in scenario order.
#[derive(Serialize)]
pub struct SummaryDoc<'a> {
    status: EndStatus,
    reason: &'static str,
    end_time: f64,
    destroyed: Ordered<f64>,
    hits: Ordered<u32>,
    flown: Ordered<f64>,
    exposure: Ordered<f64>,
    fate: Ordered<UavFate>,
    #[serde(skip)]
    _s: std::marker::PhantomData<&'a ()>,
}

#[derive(Serialize)]
struct SimDoc<'a> {
    scenario: &'a Scenario,
    notes: Vec<String>,
    plan: PlanDoc<'a>,
    events: Vec<EventDoc<'a>>,
    tracks: Ordered<Vec<[f64; 4]>>,
    /// With a scenario origin: every track sample as `[t, lat, lon]` (s, degrees), aligned with `tracks`.
    #[serde(skip_serializing_if = "Option::is_none")]
    tracks_lat_lon: Option<Ordered<Vec<[f64; 3]>>>,
    summary: SummaryDoc<'a>,
}

/// Notes on the simulation model that a reader of `sim.json` needs.
pub const SIM_NOTES: [&str; 4] = [
    "event times are exact crossings/arrivals; tracks are sampled every simulation.sample_dt and at every event",
    "exposure is the integral of J over time along the flown track with the threats known at each moment (adaptive Gauss-Kronrod, 1e-6 relative)",
    "reassign = none: a UAV whose target is destroyed holds (leaves the mission); a strike on a destroyed target has effective = false",
    "reassign = all: a UAV left without a route keeps its trajectory while its target lives; once the target is destroyed it loiters (circles left at r_min from its pose, a loiter event) and every later decision tries to route it again",
];

/// The state and outcome of one replan or reassignment: enough to recompute it from scratch.
#[derive(Serialize)]
pub struct DecisionDoc<'a> {
    /// Every threat known at that moment.
    threats: Located<'a, Threat>,
    /// The targets still alive.
    targets: Vec<&'a str>,
    /// The flying UAVs' poses and targets.
    uavs: Vec<UavStateDoc<'a>>,
    /// The routes produced.
    routes: Vec<RouteDoc<'a>>,
    /// UAVs left without a route (they keep their trajectories while their targets live).
    unrouted: Vec<&'a str>,
    /// Wall time from the event to the new trajectories (s).
    compute_s: f64,
    /// Wall time of the routes' report figures computed afterwards (s).
    report_s: f64,
}

impl<'a> DecisionDoc<'a> {
    fn new(s: &'a Scenario, r: &'a DecisionRecord, proj: Option<&Projection>) -> Self {
        DecisionDoc {
            threats: Located::new(&r.threats, proj, |t| t.position),
            targets: r.targets.iter().map(|&j| s.targets[j].id.as_str()).collect(),
            uavs: r
                .uavs
                .iter()
                .map(|a| UavStateDoc {
                    id: &s.uavs[a.uav].id,
                    position: a.pose.position,
                    heading: a.pose.heading,
                    target: &s.targets[a.target].id,
                    lat_lon: proj.map(|p| p.to_geo(a.pose.position)),
                })
                .collect(),
            routes: r.routes.iter().map(|x| RouteDoc::new(s, x)).collect(),
            unrouted: r.unrouted.iter().map(|&i| s.uavs[i].id.as_str()).collect(),
            compute_s: r.compute_s,
            report_s: r.report_s,
        }
    }
}

/// The document of one event, as `sim.json` lists it.
fn event_doc<'a>(s: &'a Scenario, proj: Option<&Projection>, e: &'a Event) -> EventDoc<'a> {
    let uid = |i: usize| s.uavs[i].id.as_str();
    let t = e.t;
    match &e.kind {
        EventKind::PopupDetected { popup, threat, by, by_position } => EventDoc::PopupDetected {
            t,
            popup: *popup,
            threat: *threat,
            by: by.map(uid),
            by_position: *by_position,
            lat_lon: proj.map(|p| p.to_geo(threat.position)),
            by_lat_lon: proj.and_then(|p| by_position.map(|b| p.to_geo(b))),
        },
        EventKind::Replan(rec) => EventDoc::Replan { t, decision: DecisionDoc::new(s, rec, proj) },
        EventKind::Strike { uav, target, effective, hit } => {
            EventDoc::Strike { t, uav: uid(*uav), target: &s.targets[*target].id, effective: *effective, hit: *hit }
        }
        EventKind::Loss { uav, position } => {
            EventDoc::Loss { t, uav: uid(*uav), position: *position, lat_lon: proj.map(|p| p.to_geo(*position)) }
        }
        EventKind::TargetDestroyed { target } => EventDoc::TargetDestroyed { t, target: &s.targets[*target].id },
        EventKind::Reassign { record, objective } => {
            let assignment = Ordered(
                record.routes.iter().map(|x| (s.uavs[x.uav].id.clone(), s.targets[x.target].id.as_str())).collect(),
            );
            EventDoc::Reassign {
                t,
                assignment,
                objective: objective.is_finite().then_some(*objective),
                decision: DecisionDoc::new(s, record, proj),
            }
        }
        EventKind::Hold { uav, target } => EventDoc::Hold { t, uav: uid(*uav), target: &s.targets[*target].id },
        EventKind::Loiter { uav, target } => EventDoc::Loiter { t, uav: uid(*uav), target: &s.targets[*target].id },
        EventKind::End { status } => EventDoc::End { t, status: *status, reason: status.reason() },
    }
}

/// Event `index` of `r.events` as `sim.json` lists it (pretty JSON, trailing newline), or `None`
/// past the end.
pub fn event_json(r: &SimResult, index: usize) -> Option<Vec<u8>> {
    Some(event_json_of(&r.scenario, r.events.get(index)?))
}

/// One event of a simulation of `s` as `sim.json` lists it (bytes), from the event alone (while
/// the simulation still runs).
pub fn event_json_of(s: &Scenario, e: &Event) -> Vec<u8> {
    let proj = s.origin.map(Projection::new);
    to_bytes(&event_doc(s, proj.as_ref(), e))
}

/// [`event_json_of`] as compact JSON (no indentation): the same document in about a quarter
/// of the bytes, for answers over the network (a replan of 50 UAVs at 10,000 threats: 2.5 MB
/// instead of 9 MB).
pub fn event_json_compact_of(s: &Scenario, e: &Event) -> Vec<u8> {
    let proj = s.origin.map(Projection::new);
    serde_json::to_vec(&event_doc(s, proj.as_ref(), e)).expect("documents serialise")
}

/// `sim.json` as bytes (pretty JSON, trailing newline).
pub fn sim_json(r: &SimResult) -> Vec<u8> {
    let s = &r.scenario;
    let plan = PlanDoc::new(&r.initial);
    let proj = s.origin.map(Projection::new);
    let proj = proj.as_ref();
    let tracks = Ordered(
        r.tracks
            .iter()
            .enumerate()
            .map(|(i, tr)| {
                (s.uavs[i].id.clone(), tr.iter().map(|x| [x.t, x.pose.position.x, x.pose.position.y, x.pose.heading]).collect())
            })
            .collect(),
    );
    let tracks_lat_lon = proj.map(|p| {
        Ordered(
            r.tracks
                .iter()
                .enumerate()
                .map(|(i, tr)| {
                    let ll = tr.iter().map(|x| p.to_geo(x.pose.position)).zip(tr);
                    (s.uavs[i].id.clone(), ll.map(|(g, x)| [x.t, g.lat, g.lon]).collect())
                })
                .collect(),
        )
    });
    let mut notes = scenario_notes(s);
    notes.extend(SIM_NOTES.iter().map(|n| n.to_string()));
    notes.extend(r.notes());
    to_bytes(&SimDoc { scenario: s, notes, plan, events: event_docs(r), tracks, tracks_lat_lon, summary: summary_doc(r) })
}

/// `sim.json`'s `events`, in order.
pub fn event_docs(r: &SimResult) -> Vec<EventDoc<'_>> {
    let proj = r.scenario.origin.map(Projection::new);
    r.events.iter().map(|e| event_doc(&r.scenario, proj.as_ref(), e)).collect()
}

/// `sim.json`'s `summary`.
pub fn summary_doc(r: &SimResult) -> SummaryDoc<'_> {
    let s = &r.scenario;
    let sm = &r.summary;
    let per_uav = |v: &[f64]| Ordered(s.uavs.iter().zip(v).map(|(u, &x)| (u.id.clone(), x)).collect());
    SummaryDoc {
        status: sm.status,
        reason: sm.status.reason(),
        end_time: sm.end_time,
        destroyed: Ordered(
            s.targets.iter().zip(&sm.destroyed).filter_map(|(t, d)| d.map(|d| (t.id.clone(), d))).collect(),
        ),
        hits: Ordered(s.targets.iter().zip(&sm.hits).map(|(t, &h)| (t.id.clone(), h)).collect()),
        flown: per_uav(&sm.flown),
        exposure: per_uav(&sm.exposure),
        fate: Ordered(s.uavs.iter().zip(&sm.fate).map(|(u, &f)| (u.id.clone(), f)).collect()),
        _s: std::marker::PhantomData,
    }
}
