//! The JSON API (README "Workbench"): handlers and their refusals.
//!
//! Every refusal is a JSON object `{"error": "...", "field"?: "...", "line"?: n, "column"?: n}`
//! with a 4xx status (5xx only for an internal failure); no input makes a handler panic.

use super::state::{AppState, Mission};
use crate::export::ground::{ExportFormat, ExportOptions, GroundMission, export_files};
use crate::scenario::{self, Format, Popup, ScenarioError, Short};
use crate::sim::{EventKind, SimError};
use crate::sim::resume::ResumeError;
use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::extract::{Path, State};
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Deserialize;
use std::sync::Arc;

/// Largest body of `POST /api/popup` (bytes).
pub const POPUP_BODY_LIMIT: usize = 64 * 1024;

/// Largest body of `PUT /api/scenario` (bytes): about 100 000 threats of TOML.
pub const SCENARIO_BODY_LIMIT: usize = 8 * 1024 * 1024;

/// A refusal: status and JSON body.
#[derive(Debug)]
pub struct ApiError {
    status: StatusCode,
    error: String,
    field: Option<String>,
    line: Option<usize>,
    column: Option<usize>,
}

impl ApiError {
    /// A refusal with a message only.
    pub fn new(status: StatusCode, error: impl Into<String>) -> Self {
        ApiError { status, error: error.into(), field: None, line: None, column: None }
    }

    fn scenario(e: &ScenarioError) -> Self {
        ApiError {
            status: StatusCode::BAD_REQUEST,
            error: e.to_string(),
            field: e.field.clone(),
            line: e.line,
            column: e.column,
        }
    }

    fn resume(e: ResumeError) -> Self {
        match e {
            ResumeError::Sim(e) => ApiError::sim(e),
            e => ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, format!("internal error: {e}")),
        }
    }

    fn sim(e: SimError) -> Self {
        let internal = matches!(&e, SimError::Decide(d) if !d.is_input());
        let status = if internal { StatusCode::INTERNAL_SERVER_ERROR } else { StatusCode::UNPROCESSABLE_ENTITY };
        ApiError::new(status, e.to_string())
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let body = serde_json::json!({
            "error": self.error,
            "field": self.field,
            "line": self.line,
            "column": self.column,
        });
        (self.status, [(header::CONTENT_TYPE, "application/json")], body.to_string()).into_response()
    }
}

/// A JSON document response.
fn json_bytes(bytes: Arc<Vec<u8>>) -> Response {
    ([(header::CONTENT_TYPE, "application/json")], Bytes::from(bytes.as_ref().clone())).into_response()
}

/// A download: JSON bytes with a file name.
fn download(bytes: Vec<u8>, content_type: &'static str, name: &str) -> Response {
    let disposition = format!("attachment; filename=\"{name}\"");
    let mut r = ([(header::CONTENT_TYPE, content_type)], bytes).into_response();
    if let Ok(v) = header::HeaderValue::from_str(&disposition) {
        r.headers_mut().insert(header::CONTENT_DISPOSITION, v);
    }
    r
}

/// The body, or the extractor's refusal (413 past the limit) as a JSON refusal.
fn body(b: Result<Bytes, BytesRejection>) -> Result<Bytes, ApiError> {
    b.map_err(|e| {
        let status = e.status();
        let what = if status == StatusCode::PAYLOAD_TOO_LARGE { "request body too large" } else { "cannot read the request body" };
        ApiError::new(status, format!("{what}: {}", e.body_text()))
    })
}

/// The media type of the request (`application/json` of `application/json; charset=utf-8`).
fn media_type(h: &HeaderMap) -> Option<String> {
    let v = h.get(header::CONTENT_TYPE)?.to_str().ok()?;
    Some(v.split(';').next().unwrap_or("").trim().to_ascii_lowercase())
}

fn utf8(b: &[u8]) -> Result<&str, ApiError> {
    std::str::from_utf8(b).map_err(|e| ApiError::new(StatusCode::BAD_REQUEST, format!("body is not valid UTF-8 (byte {})", e.valid_up_to())))
}

/// Run a planning job: a place in the queue or 429, then one job at a time, the work on a
/// blocking thread (a panic there becomes a 500, never a dropped connection).
async fn job<T: Send + 'static>(
    state: &AppState,
    work: impl FnOnce(Arc<Mission>) -> Result<T, ApiError> + Send + 'static,
) -> Result<T, ApiError> {
    let Some(_slot) = state.try_slot() else { return Err(busy()) };
    let _running = state.lock_job().await;
    let current = state.current();
    tokio::task::spawn_blocking(move || work(current))
        .await
        .map_err(|e| ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, format!("internal error: the planning job failed: {e}")))?
}

/// `GET /api/scenario`: the current scenario (the `scenario` section of plan.json, user pop-ups
/// included as timed pop-ups).
pub async fn get_scenario(State(st): State<Arc<AppState>>) -> Response {
    let m = current(&st).await;
    json_bytes(m.scenario_json())
}

/// `GET /api/plan`: plan.json of the t = 0 plan.
pub async fn get_plan(State(st): State<Arc<AppState>>) -> Result<Response, ApiError> {
    document(&st, Mission::plan_json).await
}

/// `GET /api/sim`: sim.json of the current mission.
pub async fn get_sim(State(st): State<Arc<AppState>>) -> Result<Response, ApiError> {
    document(&st, Mission::sim_json).await
}

/// `GET /api/view`: the page's compact document ([`super::view`]).
pub async fn get_view(State(st): State<Arc<AppState>>) -> Result<Response, ApiError> {
    document(&st, Mission::view_json).await
}

/// `GET /api/heatmap`: `log10 J` of the t = 0 threats on a grid over the region (the page's
/// optional heat map).
pub async fn get_heatmap(State(st): State<Arc<AppState>>) -> Result<Response, ApiError> {
    document(&st, Mission::heatmap_json).await
}

/// One of the current mission's documents, serialised (on first request) off the async threads.
async fn document(st: &AppState, doc: fn(&Mission) -> Arc<Vec<u8>>) -> Result<Response, ApiError> {
    let m = current(st).await;
    let bytes = blocking(move || doc(&m)).await?;
    Ok(json_bytes(bytes))
}

/// The current mission, once no pop-up's mission is being completed.
async fn current(st: &AppState) -> Arc<Mission> {
    let _settled = st.settled().await;
    st.current()
}

/// Serialising a large document runs off the async threads.
async fn blocking<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> Result<T, ApiError> {
    tokio::task::spawn_blocking(f)
        .await
        .map_err(|e| ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, format!("internal error: {e}")))
}

/// `PUT /api/scenario`: replace the scenario (TOML or JSON by `Content-Type`), plan and
/// simulate it from scratch. The answer is the new scenario, as `GET /api/scenario`.
pub async fn put_scenario(State(st): State<Arc<AppState>>, headers: HeaderMap, b: Result<Bytes, BytesRejection>) -> Result<Response, ApiError> {
    let format = match media_type(&headers).as_deref() {
        Some("application/toml") => Format::Toml,
        Some("application/json") => Format::Json,
        other => {
            return Err(ApiError::new(
                StatusCode::UNSUPPORTED_MEDIA_TYPE,
                format!(
                    "Content-Type must be application/toml or application/json (got {})",
                    other.map_or("none".to_string(), |o| format!("{o:?}"))
                ),
            ));
        }
    };
    let b = body(b)?;
    let text = utf8(&b)?;
    let s = scenario::load_str(text, format).map_err(|e| ApiError::scenario(&e))?;
    let opts = st.options;
    let st2 = st.clone();
    job(&st, move |_| {
        let file_popups = s.popups.len();
        let m = Mission::simulate(s, file_popups, &opts).map_err(ApiError::sim)?;
        m.view_json();
        let bytes = m.scenario_json();
        st2.replace(m);
        Ok(json_bytes(bytes))
    })
    .await
}

/// The body of `POST /api/popup`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PopupRequest {
    /// Where (m), inside the region.
    position: [f64; 2],
    /// When it becomes known (s), from 0 to the end of the current simulation.
    t: f64,
    /// Strength of Eq. 1 (default 1), ≥ 0.
    #[serde(default = "one")]
    strength: f64,
    /// Whether the answer lists the threats known at the decision (default true, as sim.json
    /// does). False leaves the answer's `threats` empty: the page knows them, and at 10 000
    /// threats the list is most of the answer (about 1.3 MB).
    #[serde(default = "yes")]
    answer_threats: bool,
    /// The answer's form: `"event"` (default), the decision's event as in sim.json; `"view"`,
    /// the decision as `GET /api/view` lists its events (routes as trajectory pieces and
    /// midpoints: what the page draws, a tenth of the bytes).
    #[serde(default)]
    answer: AnswerForm,
}

/// The form of `POST /api/popup`'s answer.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq)]
#[serde(rename_all = "snake_case")]
enum AnswerForm {
    /// As sim.json lists the event.
    #[default]
    Event,
    /// As the view document lists it.
    View,
}

fn yes() -> bool {
    true
}

fn one() -> f64 {
    1.0
}

/// `POST /api/popup {"position": [x, y], "t": s}` (optional: `"strength"`, default 1;
/// `"answer_threats": false` to leave the answer's `threats` list empty): a pop-up threat known at `t`, through the
/// simulation's own path (it is a timed pop-up of the mission from now on: the simulation up to
/// `t` is unchanged, at `t` the threat is inserted and every flying UAV replanned). The answer is
/// that decision's event as in sim.json (a `replan`, or a `reassign` when a target fell at the
/// same instant); 409 when no UAV is flying at `t`, and then nothing changes.
pub async fn post_popup(State(st): State<Arc<AppState>>, headers: HeaderMap, b: Result<Bytes, BytesRejection>) -> Result<Response, ApiError> {
    if media_type(&headers).as_deref() != Some("application/json") {
        return Err(ApiError::new(StatusCode::UNSUPPORTED_MEDIA_TYPE, "Content-Type must be application/json"));
    }
    let b = body(b)?;
    let req: PopupRequest = serde_json::from_slice(&b).map_err(|e| {
        let mut err = ApiError::new(StatusCode::BAD_REQUEST, format!("popup request: {e}"));
        if e.line() > 0 {
            err.line = Some(e.line());
            err.column = Some(e.column());
        }
        err
    })?;
    let [x, y] = req.position;
    for (field, v) in [("position[0]", x), ("position[1]", y), ("t", req.t), ("strength", req.strength)] {
        if !v.is_finite() {
            let mut e = ApiError::new(StatusCode::BAD_REQUEST, format!("{field} = {}: must be a finite number", Short(v)));
            e.field = Some(field.into());
            return Err(e);
        }
    }
    if req.strength < 0.0 {
        let mut e = ApiError::new(StatusCode::BAD_REQUEST, format!("strength = {}: must be >= 0", Short(req.strength)));
        e.field = Some("strength".into());
        return Err(e);
    }
    let Some(slot) = st.try_slot() else { return Err(busy()) };
    let running = st.lock_job().await;
    let m = st.current();
    let p = crate::geom::Vec2::new(x, y);
    if let Some((field, why)) = super::state::popup_refusal(&m, p, req.t) {
        let mut e = ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, why);
        e.field = Some(field.into());
        return Err(e);
    }
    // One run on a blocking thread, the job's place and lock held throughout: the mission
    // resumed from its last state before t (`crate::sim::resume`) answers as soon as the
    // decision at t is made, and runs on to the end while reads wait for it.
    let unsettled = st.unsettle().await;
    let (tx, rx) = tokio::sync::oneshot::channel::<Result<Vec<u8>, ApiError>>();
    let st2 = st.clone();
    let t = req.t;
    tokio::task::spawn_blocking(move || {
        let (_slot, _running, _unsettled) = (slot, running, unsettled);
        let scenario = m.with_popup(Popup { position: p, strength: req.strength, time: Some(t) });
        let index = scenario.popups.len() - 1;
        let names = scenario.clone();
        let conflict = || {
            let why = format!("no UAV is flying at t = {} s (the mission is over by then): nothing to replan; the pop-up was not added", Short(t));
            ApiError::new(StatusCode::CONFLICT, why)
        };
        let (mut tx, mut replanned) = (Some(tx), false);
        let next = m.with_popups_seeing(scenario, &mut |events| {
            if tx.is_none() || !events.iter().any(|e| super::state::is_detection(e, index)) {
                return;
            }
            let answer = match super::state::decision_after_popup(events, index) {
                Some(k) => {
                    replanned = true;
                    let mut e = events[k].clone();
                    if let (false, EventKind::Replan(r) | EventKind::Reassign { record: r, .. }) = (req.answer_threats, &mut e.kind) {
                        r.threats = Vec::new();
                    }
                    Ok(match req.answer {
                        AnswerForm::Event => crate::export::sim::event_json_compact_of(&names, &e),
                        AnswerForm::View => super::view::decision_view_json(&names, &e).expect("a decision event"),
                    })
                }
                None => Err(conflict()),
            };
            if let Some(tx) = tx.take() {
                let _ = tx.send(answer);
            }
        });
        match next {
            Ok(next) if replanned => {
                next.view_json();
                st2.replace(next);
            }
            // Never detected: the mission ended before t.
            Ok(_) => drop(tx.map(|tx| tx.send(Err(conflict())))),
            Err(e) => match tx {
                Some(tx) => drop(tx.send(Err(ApiError::resume(e)))),
                None => eprintln!("error: the mission with the pop-up at t = {t} s could not be completed: {e}"),
            },
        }
    });
    match rx.await {
        Ok(r) => Ok(([(header::CONTENT_TYPE, "application/json")], r?).into_response()),
        Err(_) => Err(ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, "internal error: the planning job failed")),
    }
}

fn busy() -> ApiError {
    ApiError::new(
        StatusCode::TOO_MANY_REQUESTS,
        format!("the planner is busy ({} jobs running or queued); try again shortly", super::state::JOB_SLOTS),
    )
}

/// Ground-station files of the t = 0 plan, or why there are none.
fn ground(m: &Mission, format: ExportFormat) -> Result<Vec<(String, Vec<u8>)>, ApiError> {
    if m.scenario.origin.is_none() {
        return Err(ApiError::new(
            StatusCode::CONFLICT,
            "the scenario has no geographic origin: add an [origin] table (lat, lon, alt) to it to export GeoJSON or QGroundControl plans",
        ));
    }
    let g = GroundMission::from_plan(m.plan(), ExportOptions::default())
        .map_err(|e| ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, e.to_string()))?;
    Ok(export_files(&g, &[format]))
}

/// `GET /api/export/geojson`: plan.geojson of the t = 0 plan (409 without an origin).
pub async fn get_geojson(State(st): State<Arc<AppState>>) -> Result<Response, ApiError> {
    let m = current(&st).await;
    let files = blocking(move || ground(&m, ExportFormat::GeoJson)).await??;
    let (name, bytes) = files.into_iter().next().ok_or_else(|| ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, "no GeoJSON file"))?;
    Ok(download(bytes, "application/geo+json", &name))
}

/// `GET /api/export/qgc`: the QGroundControl plan files' names (`qgc/<UAV>.plan`).
pub async fn get_qgc_list(State(st): State<Arc<AppState>>) -> Result<Response, ApiError> {
    let m = current(&st).await;
    let files = blocking(move || ground(&m, ExportFormat::Qgc)).await??;
    let names: Vec<&str> = files.iter().map(|(n, _)| n.trim_start_matches("qgc/")).collect();
    Ok(([(header::CONTENT_TYPE, "application/json")], serde_json::json!({ "files": names }).to_string()).into_response())
}

/// `GET /api/export/qgc/{file}`: one UAV's QGroundControl `.plan` (404 for an unknown file).
pub async fn get_qgc(State(st): State<Arc<AppState>>, Path(file): Path<String>) -> Result<Response, ApiError> {
    let m = current(&st).await;
    let files = blocking(move || ground(&m, ExportFormat::Qgc)).await??;
    let wanted = format!("qgc/{file}");
    let (_, bytes) = files
        .into_iter()
        .find(|(n, _)| *n == wanted)
        .ok_or_else(|| ApiError::new(StatusCode::NOT_FOUND, format!("no QGroundControl plan {file:?}: see GET /api/export/qgc")))?;
    Ok(download(bytes, "application/json", &file))
}
