//! `uavcoop serve`: the mission workbench in the browser (feature `serve`).
//!
//! An axum server holding one live mission ([`state::Mission`]: scenario, t = 0 plan,
//! simulation, the pop-ups users added) and a page compiled into the binary (`assets/`: plain
//! HTML, JavaScript and CSS, no build step, no network). The page uses only the JSON API
//! ([`api`], README "Workbench"):
//!
//! | route | answer |
//! |---|---|
//! | `GET /api/scenario` | the scenario (plan.json's `scenario` section) |
//! | `PUT /api/scenario` | replace it (`application/toml` or `application/json`, ≤ [`api::SCENARIO_BODY_LIMIT`]); 400 with the CLI's message |
//! | `GET /api/plan` | plan.json of the t = 0 plan |
//! | `GET /api/sim` | sim.json of the current mission |
//! | `GET /api/view` | the page's compact document ([`view`]) |
//! | `POST /api/popup` | `{"position": [x, y], "t": s}` (≤ [`api::POPUP_BODY_LIMIT`]) → the replan event, as in sim.json |
//! | `GET /api/export/geojson`, `/api/export/qgc`, `/api/export/qgc/{file}` | ground-station files (409 without an origin) |
//!
//! Planning jobs (`PUT /api/scenario`, `POST /api/popup`) run one at a time on a blocking
//! thread, with at most [`state::JOB_SLOTS`] admitted (429 past that); reads never wait for them.

pub mod api;
pub mod state;
pub mod view;

use axum::Router;
use axum::extract::DefaultBodyLimit;
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use std::net::{IpAddr, SocketAddr};
use std::sync::Arc;

pub use state::{AppState, Mission};

const INDEX_HTML: &str = include_str!("assets/index.html");
const APP_JS: &str = include_str!("assets/app.js");
const STYLE_CSS: &str = include_str!("assets/style.css");
const FAVICON_SVG: &str = include_str!("assets/favicon.svg");

fn asset(content_type: &'static str, body: &'static str) -> Response {
    ([(header::CONTENT_TYPE, content_type), (header::CACHE_CONTROL, "no-cache")], body).into_response()
}

async fn not_found() -> api::ApiError {
    api::ApiError::new(StatusCode::NOT_FOUND, "no such route: see the README's Workbench section for the API")
}

/// The server's routes over `state`.
pub fn router(state: Arc<AppState>) -> Router {
    let popup = axum::routing::post(api::post_popup).layer(DefaultBodyLimit::max(api::POPUP_BODY_LIMIT));
    let scenario = get(api::get_scenario)
        .put(api::put_scenario)
        .layer(DefaultBodyLimit::max(api::SCENARIO_BODY_LIMIT));
    Router::new()
        .route("/", get(|| async { asset("text/html; charset=utf-8", INDEX_HTML) }))
        .route("/app.js", get(|| async { asset("text/javascript; charset=utf-8", APP_JS) }))
        .route("/style.css", get(|| async { asset("text/css; charset=utf-8", STYLE_CSS) }))
        .route("/favicon.svg", get(|| async { asset("image/svg+xml", FAVICON_SVG) }))
        .route("/favicon.ico", get(|| async { asset("image/svg+xml", FAVICON_SVG) }))
        .route("/api/scenario", scenario)
        .route("/api/plan", get(api::get_plan))
        .route("/api/sim", get(api::get_sim))
        .route("/api/view", get(api::get_view))
        .route("/api/heatmap", get(api::get_heatmap))
        .route("/api/popup", popup)
        .route("/api/export/geojson", get(api::get_geojson))
        .route("/api/export/qgc", get(api::get_qgc_list))
        .route("/api/export/qgc/{file}", get(api::get_qgc))
        .fallback(not_found)
        .with_state(state)
}

/// Serve `state` on `bind:port` (`port` 0: a free one) until the process ends. Prints the URL on
/// stdout (flushed, so a script can read it), and a warning on stderr when `bind` is not a
/// loopback address.
pub fn run(state: AppState, bind: IpAddr, port: u16) -> anyhow::Result<()> {
    use anyhow::Context;
    use std::io::Write;
    if !bind.is_loopback() {
        eprintln!(
            "warning: --bind {bind} is not a loopback address: anyone who can reach this machine can use the workbench \
             (it has no authentication)"
        );
    }
    let rt = tokio::runtime::Builder::new_multi_thread().enable_all().build().context("cannot start the async runtime")?;
    rt.block_on(async move {
        let listener = tokio::net::TcpListener::bind(SocketAddr::new(bind, port))
            .await
            .with_context(|| format!("cannot listen on {bind}:{port}"))?;
        let addr = listener.local_addr().context("the listener has no address")?;
        println!("{}", url(addr));
        std::io::stdout().flush().ok();
        axum::serve(listener, router(Arc::new(state))).await.context("the server stopped")
    })
}

/// `http://ADDR:PORT/` (IPv6 in brackets).
pub fn url(addr: SocketAddr) -> String {
    format!("http://{addr}/")
}
