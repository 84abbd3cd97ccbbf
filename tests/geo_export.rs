//! Geographic scenarios and ground-station exports, end to end through the real binary and the
//! library: golden files, densification against the exact trajectory, winding and `[lon, lat]`
//! order, refusals (exit 2, nothing written).
//!
//! The golden files under `tests/data/geo/golden/` are the export of the stored
//! `tests/data/geo/plan.json` (the plan of `tests/data/geo/small.toml`), so they do not move when
//! the planner does. Regenerate them deliberately with `UAVCOOP_BLESS=1 cargo test --release
//! --test geo_export`.

use assert_cmd::Command;
use std::path::{Path, PathBuf};
use uavcoop::export::densify::SAME_POINT_M;
use uavcoop::export::geojson::signed_area2;
use uavcoop::export::ground::{ExportOptions, GroundMission};
use uavcoop::geo::{LatLon, Origin, Projection};
use uavcoop::geom::Vec2;
use uavcoop::scenario::{Format, load_str};

/// Spacing (m) of the exact samples of each trajectory (the issue's 0.1 m).
const SAMPLE_M: f64 = 0.1;
/// Round-off allowance (m) on the chord tolerance: the points are rounded to 1e-9° (0.11 mm)
/// only in the files, not in the local polyline checked here.
const ROUND_OFF_M: f64 = 1e-6;

fn uavcoop() -> Command {
    Command::cargo_bin("uavcoop").unwrap()
}

fn data(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/geo").join(p)
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = walk(dir).into_iter().map(|p| p.strip_prefix(dir).unwrap().display().to_string()).collect();
    v.sort();
    v
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let Ok(rd) = std::fs::read_dir(dir) else { return Vec::new() };
    rd.flat_map(|e| {
        let p = e.unwrap().path();
        if p.is_dir() { walk(&p) } else { vec![p] }
    })
    .collect()
}

#[test]
fn exports_of_the_stored_plan_match_the_golden_files() {
    let d = tempfile::tempdir().unwrap();
    uavcoop()
        .args(["export", "--quiet", "--format", "geojson,qgc,wpl", "--out"])
        .arg(d.path())
        .arg(data("plan.json"))
        .assert()
        .success();
    let golden = data("golden");
    let got = files_in(d.path());
    assert_eq!(got, ["plan.geojson", "qgc/U1.plan", "qgc/U_2.plan", "wpl/U1.waypoints", "wpl/U_2.waypoints"]);
    for name in &got {
        let bytes = std::fs::read(d.path().join(name)).unwrap();
        let g = golden.join(name);
        if std::env::var_os("UAVCOOP_BLESS").is_some() {
            std::fs::create_dir_all(g.parent().unwrap()).unwrap();
            std::fs::write(&g, &bytes).unwrap();
        }
        let want = std::fs::read(&g).unwrap_or_else(|e| panic!("{}: {e} (bless with UAVCOOP_BLESS=1)", g.display()));
        assert!(bytes == want, "{name} differs from {}", g.display());
    }
}

fn mission(options: ExportOptions) -> GroundMission {
    let text = std::fs::read_to_string(data("plan.json")).unwrap();
    GroundMission::from_json(&text, options).unwrap()
}

fn seg_dist(p: Vec2, a: Vec2, b: Vec2) -> f64 {
    let ab = b - a;
    let l2 = ab.norm2();
    let t = if l2 == 0.0 { 0.0 } else { ((p - a).dot(ab) / l2).clamp(0.0, 1.0) };
    p.dist(a + ab * t)
}

#[test]
fn densified_routes_stay_within_the_chord_tolerance_of_the_exact_trajectory() {
    for tol in [0.5, 5.0, 25.0] {
        let m = mission(ExportOptions { chord_tol: tol, ..ExportOptions::default() });
        for r in &m.routes {
            assert_eq!(r.points[0], m.scenario.uavs[r.uav].position, "starts at the UAV");
            assert!(r.points.last().unwrap().dist(m.scenario.targets[r.target].position) <= SAME_POINT_M, "ends at the target");
            let mut worst: f64 = 0.0;
            for p in &r.pieces {
                let n = (p.length / SAMPLE_M).ceil().max(1.0) as usize;
                for i in 0..=n {
                    let q = p.pose_at(p.length * i as f64 / n as f64).position;
                    let d = r.points.windows(2).map(|w| seg_dist(q, w[0], w[1])).fold(f64::INFINITY, f64::min);
                    worst = worst.max(d);
                }
            }
            assert!(worst <= tol + ROUND_OFF_M, "{}: {worst} m from the polyline, tolerance {tol} m", m.scenario.uavs[r.uav].id);
        }
    }
}

#[test]
fn geojson_rings_are_counter_clockwise_and_positions_lon_lat_alt() {
    let bytes = std::fs::read(data("golden/plan.geojson")).unwrap();
    let doc: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
    let origin = Origin { lat: 47.40, lon: 8.55, alt: 430.0 };
    let mut polygons = 0;
    for f in doc["features"].as_array().unwrap() {
        let g = &f["geometry"];
        let pos = |v: &serde_json::Value| -> [f64; 3] { serde_json::from_value(v.clone()).unwrap() };
        let all: Vec<[f64; 3]> = match g["type"].as_str().unwrap() {
            "Point" => vec![pos(&g["coordinates"])],
            "LineString" => g["coordinates"].as_array().unwrap().iter().map(pos).collect(),
            "Polygon" => {
                polygons += 1;
                let ring: Vec<[f64; 3]> = g["coordinates"][0].as_array().unwrap().iter().map(pos).collect();
                assert_eq!(ring.first(), ring.last(), "closed");
                assert!(signed_area2(&ring[..ring.len() - 1]) > 0.0, "counter-clockwise: {f}");
                ring
            }
            other => panic!("unexpected geometry {other}"),
        };
        for [lon, lat, alt] in all {
            // [lon, lat]: the origin is at 8.55° E, 47.40° N.
            assert!((lon - origin.lon).abs() < 0.1 && (lat - origin.lat).abs() < 0.1, "{lon}, {lat}");
            assert!(alt >= origin.alt);
        }
    }
    assert!(polygons >= 3, "the region and the no-fly triangles");
}

#[test]
fn qgc_fence_polygons_are_clockwise_lat_lon() {
    let doc: serde_json::Value = serde_json::from_slice(&std::fs::read(data("golden/qgc/U1.plan")).unwrap()).unwrap();
    for poly in doc["geoFence"]["polygons"].as_array().unwrap() {
        let pts: Vec<[f64; 2]> = serde_json::from_value(poly["polygon"].clone()).unwrap();
        assert!((pts[0][0] - 47.4).abs() < 0.1 && (pts[0][1] - 8.55).abs() < 0.1, "[lat, lon]");
        // Signed area in (x = lon, y = lat): clockwise is negative.
        let a: f64 = pts.iter().zip(pts.iter().cycle().skip(1)).map(|(p, q)| p[1] * q[0] - q[1] * p[0]).sum();
        assert!(a < 0.0, "clockwise: {poly}");
    }
    assert_eq!(doc["mission"]["firmwareType"], 12);
    assert_eq!(doc["rallyPoints"], serde_json::json!({"points": [], "version": 2}));
}

#[test]
fn plan_export_flag_gives_the_same_files_as_the_export_command() {
    let d = tempfile::tempdir().unwrap();
    let a = d.path().join("a");
    let b = d.path().join("b");
    uavcoop().args(["plan", "--quiet", "--export", "geojson,qgc,wpl", "--out"]).arg(&a).arg(data("small.toml")).assert().success();
    uavcoop().args(["export", "--quiet", "--format", "wpl,qgc,geojson", "--out"]).arg(&b).arg(a.join("plan.json")).assert().success();
    for name in files_in(&b) {
        assert_eq!(std::fs::read(a.join(&name)).unwrap(), std::fs::read(b.join(&name)).unwrap(), "{name}");
    }
}

#[test]
fn export_refusals_exit_2_and_write_nothing() {
    let d = tempfile::tempdir().unwrap();
    // A plan without an origin.
    let plain = d.path().join("plain");
    uavcoop().args(["plan", "--quiet", "--out"]).arg(&plain).arg("tests/data/valid.toml").assert().success();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec![plain.join("plan.json").display().to_string()], "--origin LAT,LON"),
        (vec![plain.join("plan.json").display().to_string(), "--origin".into(), "91,8".into()], "latitude 91"),
        (vec![plain.join("plan.json").display().to_string(), "--origin".into(), "47,8,x".into()], "--origin"),
        (vec![data("plan.json").display().to_string(), "--chord-tol".into(), "0".into()], "--chord-tol"),
        (vec![data("plan.json").display().to_string(), "--chord-tol".into(), "1e-9".into()], "larger --chord-tol"),
        (vec![data("plan.json").display().to_string(), "--min-leg=-1".into()], "--min-leg"),
        (vec![data("small.toml").display().to_string()], "not a plan.json or sim.json"),
    ];
    for (args, needle) in cases {
        let out_dir = d.path().join("out");
        let out = uavcoop().arg("export").args(&args).args(["--format", "geojson,qgc,wpl", "--out"]).arg(&out_dir).output().unwrap();
        let err = String::from_utf8(out.stderr).unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(files_in(&out_dir).is_empty(), "{args:?} wrote {:?}", files_in(&out_dir));
    }
    // With --origin the plain plan exports.
    let out_dir = d.path().join("moved");
    uavcoop().arg("export").arg(plain.join("plan.json")).args(["--origin", "47.4,8.55,430", "--format", "wpl", "--quiet", "--out"]).arg(&out_dir).assert().success();
    assert!(!files_in(&out_dir).is_empty());
    // An unknown format is a usage error (exit 2).
    uavcoop().arg("export").arg(data("plan.json")).args(["--format", "kml"]).assert().code(2);
    // plan --export refuses before writing anything.
    let out_dir = d.path().join("planned");
    let out = uavcoop().args(["plan", "tests/data/valid.toml", "--export", "qgc", "--out"]).arg(&out_dir).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8(out.stderr).unwrap().contains("--origin"));
    assert!(files_in(&out_dir).is_empty());
}

const BASE: &str = "[[uav]]\nid = \"U1\"\nposition = [100.0, 100.0]\nspeed = 20.0\nmin_turn_radius = 50.0\n\n[[target]]\nid = \"T1\"\nposition = [500.0, 500.0]\n";

#[test]
fn scenario_refusals_name_the_field_and_the_line() {
    let origin = "[origin]\nlat = 47.4\nlon = 8.55\nalt = 430.0\n\n";
    let cases: Vec<(String, &str, usize, &str)> = vec![
        (BASE.replace("position = [500.0, 500.0]", "lat_lon = [47.4, 8.56]"), "target[0].lat_lon", 9, "needs an [origin]"),
        (format!("{origin}{}", BASE.replace("position = [500.0, 500.0]", "lat_lon = [91.0, 8.56]")), "target[0].lat_lon", 14, "latitude 91"),
        (format!("{origin}{}", BASE.replace("position = [500.0, 500.0]", "lat_lon = [47.4, 181.0]")), "target[0].lat_lon", 14, "longitude 181"),
        (format!("{origin}{}", BASE.replace("position = [500.0, 500.0]", "position = [500.0, 500.0]\nlat_lon = [47.41, 8.56]")), "target[0].lat_lon", 15, "give one of"),
        (format!("{origin}{}", BASE.replace("position = [500.0, 500.0]", "lat_lon = [47.4, 8.56, 3.0]")), "target[0].lat_lon", 14, "[lat, lon]"),
        (format!("[origin]\nlat = 90.0\nlon = 8.0\n\n{BASE}"), "origin.lat", 2, "pole"),
        (format!("[origin]\nlat = 47.0\nlon = -200.0\n\n{BASE}"), "origin.lon", 3, "outside [-180, 180]"),
        (format!("[origin]\nlon = 8.0\n\n{BASE}"), "origin.lat", 1, "missing"),
        (format!("{origin}[region]\nmin_lat_lon = [47.4, 8.55]\n\n{BASE}"), "region.max_lat_lon", 6, "missing"),
        (format!("{origin}[region]\nmin_lat_lon = [47.4, 8.55]\nmax_lat_lon = [47.3, 8.6]\n\n{BASE}"), "region.max_lat_lon", 8, "must exceed"),
        (format!("{origin}[region]\nmin = [0.0, 0.0]\nmin_lat_lon = [47.4, 8.55]\nmax_lat_lon = [47.5, 8.6]\n\n{BASE}"), "region.min", 7, "not both"),
        (format!("[origin]\nlat = 47.4\nlon = 8.55\n\n[region]\nmin = [0.0, 0.0]\nmax = [2000000.0, 10.0]\n\n{BASE}"), "region.max", 7, "farther than"),
    ];
    for (text, field, line, needle) in cases {
        let e = load_str(&text, Format::Toml).expect_err(&text);
        assert_eq!(e.field.as_deref(), Some(field), "{e}\n{text}");
        assert_eq!(e.line, Some(line), "{e}\n{text}");
        assert!(e.message.contains(needle), "{e}");
    }
    // The same refusal in JSON names the field.
    let e = load_str(r#"{"uav": [{"id": "U1", "lat_lon": [47.4, 8.5], "speed": 1, "min_turn_radius": 1}], "target": [{"id": "T1", "position": [1, 1]}]}"#, Format::Json).unwrap_err();
    assert_eq!(e.field.as_deref(), Some("uav[0].lat_lon"));
}

#[test]
fn lat_lon_points_land_on_their_local_positions() {
    let o = Origin { lat: -33.9, lon: 18.4, alt: 20.0 };
    let p = Projection::new(o);
    let local = [Vec2::new(100.0, 100.0), Vec2::new(380_000.0, 210_000.0)];
    let ll: Vec<LatLon> = local.iter().map(|&v| p.to_geo(v)).collect();
    let text = format!(
        "[origin]\nlat = {:?}\nlon = {:?}\nalt = 20.0\n\n[region]\nmin = [0.0, 0.0]\nmax = [400000.0, 300000.0]\n\n\
         [[uav]]\nid = \"U1\"\nlat_lon = [{:?}, {:?}]\nspeed = 20.0\nmin_turn_radius = 50.0\n\n\
         [[target]]\nid = \"T1\"\nlat_lon = [{:?}, {:?}]\n",
        o.lat, o.lon, ll[0].lat, ll[0].lon, ll[1].lat, ll[1].lon
    );
    let s = load_str(&text, Format::Toml).unwrap();
    assert_eq!(s.origin, Some(o));
    assert!(s.uavs[0].position.dist(local[0]) < 1e-3);
    assert!(s.targets[0].position.dist(local[1]) < 1e-3, "{:?}", s.targets[0].position);
}

#[test]
fn a_geographic_scenario_echo_loads_back_equal() {
    let s = uavcoop::scenario::load_file(&data("small.toml")).unwrap();
    assert!(s.origin.is_some());
    let json = String::from_utf8(uavcoop::export::json::to_bytes(&s)).unwrap();
    assert!(json.contains("\"lat_lon\""), "positions also in degrees");
    let back = load_str(&json, Format::Json).unwrap();
    assert_eq!(back, uavcoop::scenario::Scenario { altitudes_assigned: false, ..s.clone() });
    // And as TOML.
    let back = load_str(&s.to_toml_string(), Format::Toml).unwrap();
    assert_eq!(back, uavcoop::scenario::Scenario { altitudes_assigned: false, ..s });
}

#[test]
fn region_from_a_lat_lon_box_holds_its_four_corners() {
    let s = uavcoop::scenario::load_file(&data("small.toml")).unwrap();
    let p = Projection::new(s.origin.unwrap());
    for (lat, lon) in [(47.40, 8.55), (47.40, 8.59), (47.42, 8.59), (47.42, 8.55)] {
        let c = p.to_local(LatLon::new(lat, lon));
        let r = &s.region;
        assert!(c.x >= r.min.x - 1e-9 && c.x <= r.max.x + 1e-9 && c.y >= r.min.y - 1e-9 && c.y <= r.max.y + 1e-9, "{c:?} {r:?}");
    }
    assert_eq!(s.region.min, Vec2::new(0.0, 0.0));
}
