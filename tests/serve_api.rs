//! The workbench's JSON API in process (tower's `oneshot`): every route, the hostile cases of
//! issue 13, and a burst of concurrent planning requests.
#![cfg(feature = "serve")]

use axum::Router;
use axum::body::Body;
use axum::http::{Request, StatusCode, header};
use http_body_util::BodyExt;
use serde_json::Value;
use std::sync::Arc;
use tower::ServiceExt;
use uavcoop::scenario::{self, Format};
use uavcoop::serve::{AppState, Mission, router};
use uavcoop::sim::SimOptions;

const PAPER: &str = include_str!("../scenarios/paper.toml");

fn app() -> Router {
    let s = scenario::load_str(PAPER, Format::Toml).expect("paper scenario loads");
    let n = s.popups.len();
    let opts = SimOptions::default();
    router(Arc::new(AppState::new(Mission::simulate(s, n, &opts).expect("paper mission simulates"), opts)))
}

async fn send(app: &Router, req: Request<Body>) -> (StatusCode, Option<String>, Vec<u8>) {
    let r = app.clone().oneshot(req).await.expect("the router answers");
    let status = r.status();
    let ct = r.headers().get(header::CONTENT_TYPE).map(|v| v.to_str().unwrap_or("").to_string());
    let body = r.into_body().collect().await.expect("body").to_bytes().to_vec();
    (status, ct, body)
}

async fn get(app: &Router, uri: &str) -> (StatusCode, Option<String>, Vec<u8>) {
    send(app, Request::get(uri).body(Body::empty()).unwrap()).await
}

async fn get_json(app: &Router, uri: &str) -> Value {
    let (status, ct, body) = get(app, uri).await;
    assert_eq!(status, StatusCode::OK, "{uri}: {}", String::from_utf8_lossy(&body));
    assert_eq!(ct.as_deref(), Some("application/json"), "{uri}");
    serde_json::from_slice(&body).expect("JSON")
}

fn with_body(method: &str, uri: &str, ct: Option<&str>, body: impl Into<Body>) -> Request<Body> {
    let mut b = Request::builder().method(method).uri(uri);
    if let Some(ct) = ct {
        b = b.header(header::CONTENT_TYPE, ct);
    }
    b.body(body.into()).unwrap()
}

fn popup(body: &str) -> Request<Body> {
    with_body("POST", "/api/popup", Some("application/json"), body.to_string())
}

/// A refusal: status, JSON body with `error`.
async fn refused(app: &Router, req: Request<Body>, want: StatusCode) -> Value {
    let (status, ct, body) = send(app, req).await;
    let text = String::from_utf8_lossy(&body).to_string();
    assert_eq!(status, want, "{text}");
    assert_eq!(ct.as_deref(), Some("application/json"), "{text}");
    let v: Value = serde_json::from_slice(&body).expect("a JSON refusal");
    assert!(v["error"].as_str().is_some_and(|e| !e.is_empty()), "{text}");
    v
}

/// A point of `uav`'s t = 0 trajectory `frac` of the way along.
fn ahead_on_route(plan: &Value, uav: &str, frac: f64) -> [f64; 2] {
    let route = plan["routes"].as_array().unwrap().iter().find(|r| r["uav"] == uav).expect("route");
    let pieces = route["trajectory"].as_array().unwrap();
    let total: f64 = pieces.iter().map(|p| p["length"].as_f64().unwrap()).sum();
    let mut want = frac * total;
    for p in pieces {
        let len = p["length"].as_f64().unwrap();
        if want <= len {
            let (x, y) = (p["start"][0].as_f64().unwrap(), p["start"][1].as_f64().unwrap());
            let (h, k) = (p["heading"].as_f64().unwrap(), p["curvature"].as_f64().unwrap());
            let pos = if k.abs() < 1e-12 {
                [x + want * h.cos(), y + want * h.sin()]
            } else {
                [x + ((h + k * want).sin() - h.sin()) / k, y - ((h + k * want).cos() - h.cos()) / k]
            };
            return pos;
        }
        want -= len;
    }
    unreachable!("frac within the route")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_route_answers() {
    let app = app();
    for (uri, ct) in [
        ("/", "text/html; charset=utf-8"),
        ("/app.js", "text/javascript; charset=utf-8"),
        ("/style.css", "text/css; charset=utf-8"),
        ("/favicon.ico", "image/svg+xml"),
        ("/favicon.svg", "image/svg+xml"),
    ] {
        let (status, got, body) = get(&app, uri).await;
        assert_eq!(status, StatusCode::OK, "{uri}");
        assert_eq!(got.as_deref(), Some(ct), "{uri}");
        assert!(!body.is_empty(), "{uri}");
    }
    let sc = get_json(&app, "/api/scenario").await;
    // The scenario loads back as a scenario file (JSON), equal to the paper mission.
    let back = scenario::load_str(&sc.to_string(), Format::Json).expect("GET /api/scenario loads back");
    let paper = scenario::load_str(PAPER, Format::Toml).unwrap();
    assert_eq!(back.uavs, paper.uavs);
    assert_eq!(back.threats, paper.threats);
    let plan = get_json(&app, "/api/plan").await;
    assert_eq!(plan["routes"].as_array().unwrap().len(), 6, "the paper mission routes all six UAVs");
    let sim = get_json(&app, "/api/sim").await;
    assert!(sim["events"].as_array().unwrap().iter().any(|e| e["kind"] == "replan"), "the paper mission replans after its pop-up");
    let view = get_json(&app, "/api/view").await;
    assert_eq!(view["routes"].as_array().unwrap().len(), 6);
    assert_eq!(view["events"].as_array().unwrap().len(), sim["events"].as_array().unwrap().len());
    assert_eq!(view["triangulation"]["triangles"], plan["triangulation"]["triangles"]);
    // Ground-station files of the t = 0 plan (the paper mission has an origin).
    let (status, ct, body) = get(&app, "/api/export/geojson").await;
    assert_eq!((status, ct.as_deref()), (StatusCode::OK, Some("application/geo+json")));
    let gj: Value = serde_json::from_slice(&body).unwrap();
    assert_eq!(gj["type"], "FeatureCollection");
    let list = get_json(&app, "/api/export/qgc").await;
    assert_eq!(list["files"].as_array().unwrap().len(), 6, "{list}");
    let (status, _, body) = get(&app, "/api/export/qgc/U1.plan").await;
    assert_eq!(status, StatusCode::OK);
    assert_eq!(serde_json::from_slice::<Value>(&body).unwrap()["fileType"], "Plan");
    refused(&app, Request::get("/api/export/qgc/nope.plan").body(Body::empty()).unwrap(), StatusCode::NOT_FOUND).await;
    refused(&app, Request::get("/api/nothing").body(Body::empty()).unwrap(), StatusCode::NOT_FOUND).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn popup_replans_through_the_simulation() {
    let app = app();
    let plan = get_json(&app, "/api/plan").await;
    let before = get_json(&app, "/api/sim").await;
    let n_popups = before["scenario"]["popup"].as_array().unwrap().len();
    let p = ahead_on_route(&plan, "U1", 0.6);
    let t = 30.0;
    let (status, _, body) = send(&app, popup(&format!(r#"{{"position": [{}, {}], "t": {t}}}"#, p[0], p[1]))).await;
    assert_eq!(status, StatusCode::OK, "{}", String::from_utf8_lossy(&body));
    let ev: Value = serde_json::from_slice(&body).unwrap();
    assert_eq!(ev["kind"], "replan");
    assert_eq!(ev["t"].as_f64(), Some(t));
    assert!(ev["compute_s"].as_f64().is_some());
    let threats = ev["threats"].as_array().unwrap();
    assert!(threats.iter().any(|x| x["position"][0].as_f64() == Some(p[0]) && x["position"][1].as_f64() == Some(p[1])), "the new threat is known");
    // The routes start at the flying UAVs' poses, and U1's changed.
    let u1 = ev["routes"].as_array().unwrap().iter().find(|r| r["uav"] == "U1").expect("U1 replanned");
    let old = plan["routes"].as_array().unwrap().iter().find(|r| r["uav"] == "U1").unwrap();
    assert_ne!(u1["trajectory"], old["trajectory"]);
    // GET /api/sim is now the mission with that pop-up, and lists exactly this event.
    let after = get_json(&app, "/api/sim").await;
    let events = after["events"].as_array().unwrap();
    assert!(events.iter().any(|e| e["kind"] == "popup_detected" && e["popup"].as_u64() == Some(n_popups as u64) && e["t"].as_f64() == Some(t)));
    assert!(events.contains(&ev), "the answer is the replan event of sim.json");
    // Before t the mission is unchanged.
    let early = |v: &Value| -> Vec<Value> { v["events"].as_array().unwrap().iter().filter(|e| e["t"].as_f64().unwrap() < t).cloned().collect() };
    assert_eq!(early(&before), early(&after));
    assert_eq!(after["scenario"]["popup"].as_array().unwrap().len(), n_popups + 1);
    let sc = get_json(&app, "/api/scenario").await;
    assert_eq!(sc["popup"][n_popups]["time"].as_f64(), Some(t));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn hostile_popups_are_refused() {
    let app = app();
    let sim = get_json(&app, "/api/sim").await;
    let end = sim["summary"]["end_time"].as_f64().unwrap();
    let bad = |body: &str| popup(body);
    // Malformed JSON, NaN, numbers out of range, missing and unknown fields.
    for body in [
        r#"{"position": [100, 100], "t": "#,
        r#"{"position": [NaN, 100], "t": 10}"#,
        r#"{"position": [1e999, 100], "t": 10}"#,
        r#"{"position": [100, 100]}"#,
        r#"{"position": [100], "t": 10}"#,
        r#"{"position": [100, 100], "t": 10, "colour": "red"}"#,
        r#"{"position": [100, 100], "t": 10, "strength": -1}"#,
        r#"[1, 2]"#,
        "",
    ] {
        refused(&app, bad(body), StatusCode::BAD_REQUEST).await;
    }
    let v = refused(&app, bad(r#"{"position": [100, 100], "t": 10, "colour": "red"}"#), StatusCode::BAD_REQUEST).await;
    assert!(v["error"].as_str().unwrap().contains("colour"), "{v}");
    // Outside the region, before 0, past the end.
    let v = refused(&app, bad(r#"{"position": [-5, 100], "t": 10}"#), StatusCode::UNPROCESSABLE_ENTITY).await;
    assert_eq!(v["field"], "position");
    let v = refused(&app, bad(&format!(r#"{{"position": [100, 100], "t": {}}}"#, end + 1.0)), StatusCode::UNPROCESSABLE_ENTITY).await;
    assert_eq!(v["field"], "t");
    refused(&app, bad(r#"{"position": [100, 100], "t": -1}"#), StatusCode::UNPROCESSABLE_ENTITY).await;
    // At the very end every target is destroyed (the paper mission completes): nothing flies,
    // nothing to replan, nothing added.
    assert_eq!(sim["summary"]["status"], "completed");
    let v = refused(&app, bad(&format!(r#"{{"position": [100, 100], "t": {end}}}"#)), StatusCode::CONFLICT).await;
    assert!(v["error"].as_str().unwrap().contains("not added"), "{v}");
    // Wrong or missing content type.
    refused(&app, with_body("POST", "/api/popup", Some("text/plain"), r#"{"position": [100, 100], "t": 1}"#), StatusCode::UNSUPPORTED_MEDIA_TYPE).await;
    refused(&app, with_body("POST", "/api/popup", None, r#"{"position": [100, 100], "t": 1}"#), StatusCode::UNSUPPORTED_MEDIA_TYPE).await;
    // A body past 64 KB.
    let big = format!(r#"{{"position": [100, 100], "t": 1, "pad": "{}"}}"#, "x".repeat(70 * 1024));
    refused(&app, popup(&big), StatusCode::PAYLOAD_TOO_LARGE).await;
    // Nothing changed, and the server still answers.
    assert_eq!(get_json(&app, "/api/sim").await, sim);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn scenarios_are_replaced_or_refused_as_the_cli_refuses_them() {
    let app = app();
    // A scenario with a bad field: 400 with the loader's field and line.
    let broken = PAPER.replacen("speed = ", "speed = -", 1);
    let line = broken.lines().position(|l| l.contains("speed = -")).unwrap() + 1;
    let v = refused(&app, with_body("PUT", "/api/scenario", Some("application/toml"), broken), StatusCode::BAD_REQUEST).await;
    assert_eq!(v["line"].as_u64(), Some(line as u64), "{v}");
    assert!(v["field"].as_str().unwrap().starts_with("uav[0].speed"), "{v}");
    assert!(v["error"].as_str().unwrap().contains(&format!("line {line}")), "{v}");
    // An unknown field, as the CLI refuses it.
    let unknown = PAPER.replacen("[weights]", "[weights]\ngamma = 1.0", 1);
    let v = refused(&app, with_body("PUT", "/api/scenario", Some("application/toml"), unknown), StatusCode::BAD_REQUEST).await;
    assert!(v["error"].as_str().unwrap().contains("gamma"), "{v}");
    // Syntax errors in JSON, a wrong content type, a body past the limit, invalid UTF-8.
    refused(&app, with_body("PUT", "/api/scenario", Some("application/json"), "{\"name\": "), StatusCode::BAD_REQUEST).await;
    refused(&app, with_body("PUT", "/api/scenario", Some("text/plain"), PAPER), StatusCode::UNSUPPORTED_MEDIA_TYPE).await;
    refused(&app, with_body("PUT", "/api/scenario", None, PAPER), StatusCode::UNSUPPORTED_MEDIA_TYPE).await;
    let huge = format!("{PAPER}\n# {}\n", "x".repeat(uavcoop::serve::api::SCENARIO_BODY_LIMIT));
    refused(&app, with_body("PUT", "/api/scenario", Some("application/toml"), huge), StatusCode::PAYLOAD_TOO_LARGE).await;
    refused(&app, with_body("PUT", "/api/scenario", Some("application/toml"), vec![0xff, 0xfe]), StatusCode::BAD_REQUEST).await;
    // A valid scenario replaces the mission (JSON: the scenario section of GET /api/scenario, edited).
    let mut sc = get_json(&app, "/api/scenario").await;
    sc["uav"][0]["position"] = serde_json::json!([600.0, 5100.0]);
    sc["uav"][0].as_object_mut().unwrap().remove("lat_lon"); // it would disagree with the new position
    sc["name"] = "moved".into();
    let (status, _, body) = send(&app, with_body("PUT", "/api/scenario", Some("application/json"), sc.to_string())).await;
    assert_eq!(status, StatusCode::OK, "{}", String::from_utf8_lossy(&body));
    let plan = get_json(&app, "/api/plan").await;
    assert_eq!(plan["scenario"]["name"], "moved");
    assert_eq!(plan["scenario"]["uav"][0]["position"], serde_json::json!([600.0, 5100.0]));
    // Without a geographic origin the exports say why there are none.
    let mut no_origin = sc.clone();
    no_origin.as_object_mut().unwrap().remove("origin");
    for list in ["uav", "target", "threat", "popup"] {
        for item in no_origin[list].as_array_mut().unwrap() {
            item.as_object_mut().unwrap().remove("lat_lon");
        }
    }
    let (status, _, body) = send(&app, with_body("PUT", "/api/scenario", Some("application/json"), no_origin.to_string())).await;
    assert_eq!(status, StatusCode::OK, "{}", String::from_utf8_lossy(&body));
    for uri in ["/api/export/geojson", "/api/export/qgc", "/api/export/qgc/U1.plan"] {
        let v = refused(&app, Request::get(uri).body(Body::empty()).unwrap(), StatusCode::CONFLICT).await;
        assert!(v["error"].as_str().unwrap().contains("origin"), "{uri}: {v}");
    }
    // TOML too.
    let (status, _, _) = send(&app, with_body("PUT", "/api/scenario", Some("application/toml; charset=utf-8"), PAPER)).await;
    assert_eq!(status, StatusCode::OK);
    assert_eq!(get_json(&app, "/api/scenario").await["name"], get_json(&app, "/api/plan").await["scenario"]["name"]);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_burst_gets_some_429s_and_the_server_keeps_serving() {
    let app = app();
    let req = || with_body("PUT", "/api/scenario", Some("application/toml"), PAPER);
    // Polled together in one task: the first requests take the queue's places before any job
    // can finish, the rest are turned away at once.
    let (a, b, c, d, e, f, g, h) = tokio::join!(
        send(&app, req()), send(&app, req()), send(&app, req()), send(&app, req()),
        send(&app, req()), send(&app, req()), send(&app, req()), send(&app, req())
    );
    let statuses: Vec<StatusCode> = [a, b, c, d, e, f, g, h].into_iter().map(|r| r.0).collect();
    let ok = statuses.iter().filter(|s| **s == StatusCode::OK).count();
    let busy = statuses.iter().filter(|s| **s == StatusCode::TOO_MANY_REQUESTS).count();
    assert_eq!(ok, uavcoop::serve::state::JOB_SLOTS, "{statuses:?}");
    assert_eq!(ok + busy, statuses.len(), "{statuses:?}");
    // Still serving, reads and jobs alike.
    get_json(&app, "/api/sim").await;
    let (status, _, _) = send(&app, req()).await;
    assert_eq!(status, StatusCode::OK);
}

/// `value` without the wall-clock fields (`compute_s`, `report_s`, `timings`), recursively.
fn without_clocks(value: &mut Value) {
    match value {
        Value::Object(m) => {
            for k in ["compute_s", "report_s", "timings"] {
                m.remove(k);
            }
            m.values_mut().for_each(without_clocks);
        }
        Value::Array(a) => a.iter_mut().for_each(without_clocks),
        _ => {}
    }
}

#[test]
fn a_popup_mission_reusing_the_t0_plan_is_the_mission_simulated_from_scratch() {
    let s = scenario::load_str(PAPER, Format::Toml).unwrap();
    let opts = SimOptions::default();
    let m = Mission::simulate(s.clone(), s.popups.len(), &opts).unwrap();
    let popup = uavcoop::scenario::Popup { position: uavcoop::geom::Vec2::new(4000.0, 3000.0), strength: 1.0, time: Some(50.0) };
    let with = m.with_popup(popup);
    let reused = m.with_popups(with.clone()).unwrap();
    let fresh = Mission::simulate(with, s.popups.len(), &opts).unwrap();
    let mut a: Value = serde_json::from_slice(&reused.sim_json()).unwrap();
    let mut b: Value = serde_json::from_slice(&fresh.sim_json()).unwrap();
    without_clocks(&mut a);
    without_clocks(&mut b);
    assert_eq!(a, b);
    assert!(reused.decision_after_popup(s.popups.len()).is_some());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_clicks_in_a_row_give_the_mission_with_both_popups() {
    let app = app();
    let plan = get_json(&app, "/api/plan").await;
    let s = scenario::load_str(PAPER, Format::Toml).unwrap();
    let n = s.popups.len();
    // The second click earlier than the first (the first's own states are then of no use), and
    // a third later than both (resumed from the second's states).
    let clicks = [("U1", 0.6, 40.0), ("U2", 0.5, 25.0), ("U3", 0.5, 60.0)];
    let mut with = s.clone();
    for (k, &(uav, frac, t)) in clicks.iter().enumerate() {
        let p = ahead_on_route(&plan, uav, frac);
        // The second asks for the answer without its threat list, as the page does.
        let brief = k == 1;
        let body = format!(r#"{{"position": [{}, {}], "t": {t}, "answer_threats": {}}}"#, p[0], p[1], !brief);
        let (status, _, body) = send(&app, popup(&body)).await;
        assert_eq!(status, StatusCode::OK, "click {k}: {}", String::from_utf8_lossy(&body));
        let mut ev: Value = serde_json::from_slice(&body).unwrap();
        assert_eq!(ev["t"].as_f64(), Some(t));
        assert_eq!(ev["threats"].as_array().unwrap().is_empty(), brief, "click {k}");
        with.popups.push(uavcoop::scenario::Popup { position: uavcoop::geom::Vec2::new(p[0], p[1]), strength: 1.0, time: Some(t) });
        // GET /api/sim is the mission of every pop-up so far, simulated from scratch.
        let mut served = get_json(&app, "/api/sim").await;
        let at = served["events"].as_array().unwrap().iter().find(|e| e["kind"] == ev["kind"] && e["t"] == ev["t"]).expect("the decision");
        if brief {
            assert!(at["threats"].as_array().unwrap().len() > s.threats.len());
            ev["threats"] = at["threats"].clone();
        }
        assert_eq!(at, &ev, "click {k}: the answer is sim.json's event");
        let fresh = Mission::simulate(with.clone(), n, &SimOptions::default()).unwrap();
        let mut want: Value = serde_json::from_slice(&fresh.sim_json()).unwrap();
        without_clocks(&mut served);
        without_clocks(&mut want);
        assert_eq!(served, want, "click {k}");
    }
    let sc = get_json(&app, "/api/scenario").await;
    assert_eq!(sc["popup"].as_array().unwrap().len(), n + clicks.len());
}

/// `"answer": "view"` answers the decision as `GET /api/view` then lists it (the page's form);
/// an unknown form is refused.
#[tokio::test]
async fn a_popup_answered_in_the_view_form_is_the_views_event() {
    let app = app();
    let plan = get_json(&app, "/api/plan").await;
    let p = ahead_on_route(&plan, "U2", 0.5);
    let body = format!(r#"{{"position": [{}, {}], "t": 30, "answer": "view"}}"#, p[0], p[1]);
    let (status, _, body) = send(&app, popup(&body)).await;
    assert_eq!(status, StatusCode::OK, "{}", String::from_utf8_lossy(&body));
    let ev: Value = serde_json::from_slice(&body).unwrap();
    assert!(ev["routes"].as_array().unwrap().iter().all(|r| r["pieces"].as_array().is_some_and(|p| !p.is_empty())));
    let view = get_json(&app, "/api/view").await;
    let listed = view["events"].as_array().unwrap().iter().find(|e| e["kind"] == ev["kind"] && e["t"] == ev["t"]).expect("the decision");
    let without_clock = |v: &Value| {
        let mut v = v.clone();
        v["compute_s"] = Value::Null;
        v
    };
    assert_eq!(without_clock(listed), without_clock(&ev));
    let body = format!(r#"{{"position": [{}, {}], "t": 31, "answer": "pdf"}}"#, p[0], p[1]);
    let (status, _, _) = send(&app, popup(&body)).await;
    assert_eq!(status, StatusCode::BAD_REQUEST);
}

/// `GET /api/heatmap`: `log10 J` of the t = 0 threats on the region's grid, each value that of
/// the direct sum of Eq. 1 at its cell's centre (within the field's 1e-6).
#[tokio::test]
async fn the_heat_map_is_the_threat_cost_on_the_regions_grid() {
    let app = app();
    let h = get_json(&app, "/api/heatmap").await;
    let s = scenario::load_str(PAPER, Format::Toml).unwrap();
    let (cols, rows) = (h["cols"].as_u64().unwrap() as usize, h["rows"].as_u64().unwrap() as usize);
    let values = h["log10_j"].as_array().unwrap();
    assert_eq!(values.len(), cols * rows);
    let r = s.region;
    assert_eq!(h["region"], serde_json::json!([r.min.x, r.min.y, r.max.x, r.max.y]));
    let size = r.size();
    assert!((rows as f64 / cols as f64 - size.y / size.x).abs() < 2.0 / cols as f64);
    for k in [0, cols - 1, cols * rows / 2 + 7, cols * rows - 1] {
        let (c, w) = (k % cols, k / cols);
        let p = uavcoop::geom::Vec2::new(
            r.min.x + (c as f64 + 0.5) * size.x / cols as f64,
            r.max.y - (w as f64 + 0.5) * size.y / rows as f64,
        );
        let want = uavcoop::field::threat_cost_direct(&s.threats, p).log10();
        let got = values[k].as_f64().unwrap();
        assert!((got - want).abs() < 1e-6, "cell {k}: {got} vs {want}");
    }
}

