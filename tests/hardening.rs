//! Issue 14, one regression test per item: inputs that once exhausted the machine, hung, or
//! answered wrongly without a word. Every run of the binary here is bounded in time (a timeout)
//! and in memory (`ulimit -v` through `sh`), so a regression fails the test instead of taking
//! the machine; each case also checks that a refusal comes before the work (nothing written).

use assert_cmd::Command;
use std::path::Path;
use std::process::Output;
use std::time::{Duration, Instant};

/// Virtual memory a single run may map (KiB): far above what every case here needs (the binary
/// with its thread pools maps a few hundred MiB), far below what the old failures took.
const MEMORY_KIB: u64 = 3 * 1024 * 1024;

/// Wall time a single run may take (a slow, shared 2-core machine; the cases take well under
/// a second each on their own).
const TIMEOUT: Duration = Duration::from_secs(60);

fn bin() -> String {
    assert_cmd::cargo::cargo_bin("uavcoop").to_string_lossy().into_owned()
}

/// Run the binary with `args` under the memory and time bounds.
fn run(args: &[&str]) -> Output {
    let mut script = format!("ulimit -v {MEMORY_KIB}; exec '{}'", bin());
    for a in args {
        script.push_str(&format!(" '{}'", a.replace('\'', r"'\''")));
    }
    Command::new("sh").arg("-c").arg(script).timeout(TIMEOUT).output().expect("sh runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn files_in(dir: &Path) -> Vec<String> {
    match std::fs::read_dir(dir) {
        Ok(rd) => rd.map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect(),
        Err(_) => Vec::new(),
    }
}

#[track_caller]
fn refused(o: &Output, needles: &[&str]) -> String {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "exit 2 expected: {err}");
    assert!(err.starts_with("error: "), "a user error, not an internal one: {err}");
    for n in needles {
        assert!(err.contains(n), "{n:?} not in: {err}");
    }
    err
}

fn paper() -> String {
    std::fs::read_to_string("scenarios/paper.toml").unwrap()
}

/// The paper mission with its `[simulation]` table replaced by `table`.
fn paper_with_simulation(table: &str) -> String {
    let p = paper();
    let start = p.find("[simulation]").unwrap();
    let end = start + p[start..].find("\n\n").unwrap();
    format!("{}{table}{}", &p[..start], &p[end..])
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_string_lossy().into_owned()
}

// ---------------------------------------------------------------------------------------------
// Must not exhaust the machine.

#[test]
fn tiny_sample_dt_is_refused_before_holding_the_samples() {
    let d = tempfile::tempdir().unwrap();
    let f = write(d.path(), "s.toml", &paper_with_simulation("[simulation]\nsample_dt = 1e-6"));
    let out = d.path().join("out");
    for cmd in ["simulate", "mission"] {
        let o = run(&[cmd, &f, "--out", out.to_str().unwrap()]);
        refused(&o, &["10000000 samples", "simulation.sample_dt", "--max-samples"]);
        assert!(files_in(&out).is_empty(), "{cmd} wrote {:?}", files_in(&out));
    }
}

#[test]
fn a_slow_uav_over_a_long_time_limit_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let text = "[simulation]\ntime_limit = 2e7\n[[uav]]\nid = \"U\"\nposition = [100.0, 100.0]\nspeed = 1e-9\n\
                min_turn_radius = 100.0\n[[target]]\nid = \"T\"\nposition = [7000.0, 500.0]\n";
    let f = write(d.path(), "slow.toml", text);
    let out = d.path().join("out");
    let o = run(&["simulate", &f, "--out", out.to_str().unwrap()]);
    refused(&o, &["samples", "--max-samples"]);
    assert!(files_in(&out).is_empty());
}

#[test]
fn max_samples_is_the_limit_and_the_flag_raises_it() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("out");
    // The paper mission records a few thousand samples (six UAVs, about 480 s, every second).
    let o = run(&["simulate", "--max-samples", "1000", "--out", out.to_str().unwrap()]);
    refused(&o, &["1000 samples"]);
    assert!(files_in(&out).is_empty());
    let o = run(&["--quiet", "simulate", "--max-samples", "100000", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let csv = std::fs::read_to_string(out.join("tracks.csv")).unwrap();
    let rows = csv.lines().count() - 1;
    assert!(rows > 1000 && rows <= 100_000, "{rows} samples");
}

#[test]
fn huge_turn_radius_plans_with_bounded_figures() {
    let d = tempfile::tempdir().unwrap();
    let f = write(d.path(), "r.toml", &paper().replace("min_turn_radius = 100.0", "min_turn_radius = 1e9"));
    let out = d.path().join("out");
    let clock = Instant::now();
    let o = run(&["--quiet", "plan", &f, "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(clock.elapsed() < Duration::from_secs(30), "{:?}", clock.elapsed());
    for name in ["plan.json", "fig10-trajectories.svg"] {
        let len = std::fs::metadata(out.join(name)).unwrap().len();
        assert!(len < 5_000_000, "{name}: {len} bytes");
    }
}

#[test]
fn micrometre_region_plans_with_bounded_figures() {
    let d = tempfile::tempdir().unwrap();
    let f = d.path().join("tiny.toml");
    let o = run(&["generate", "--size", "1e-6", "1e-6", "--out", f.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let out = d.path().join("out");
    let o = run(&["--quiet", "plan", f.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(matches!(o.status.code(), Some(0 | 2)), "a plan or a clear refusal: {}", stderr(&o));
}

// ---------------------------------------------------------------------------------------------
// Clear messages, right exit codes.

#[test]
fn out_naming_a_file_or_a_device_is_a_user_error() {
    let d = tempfile::tempdir().unwrap();
    let file = write(d.path(), "exists.txt", "keep me");
    for cmd in ["plan", "simulate", "mission"] {
        for target in [file.as_str(), "/dev/null"] {
            let o = run(&[cmd, "--out", target]);
            refused(&o, &["--out", target, "not a directory"]);
        }
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "keep me");
    let below = format!("{file}/sub");
    refused(&run(&["plan", "--out", &below]), &["--out", &below, "not a directory"]);
}

#[test]
fn generate_out_in_a_missing_directory_or_on_a_device_is_a_user_error() {
    refused(&run(&["generate", "--out", "/nonexistent/dir/x.toml"]), &["--out /nonexistent/dir/x.toml", "/nonexistent/dir"]);
    refused(&run(&["generate", "--out", "/dev/null"]), &["--out /dev/null", "not a regular file"]);
    let meta = std::fs::metadata("/dev/null").unwrap();
    assert!(!meta.is_file(), "/dev/null is still a device");
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().to_str().unwrap();
    refused(&run(&["generate", "--out", dir]), &["--out", "not a regular file"]);
}

#[test]
fn generate_refuses_sizes_whose_values_are_not_representable() {
    for size in [["1e300", "1e300"], ["1e10", "5"], ["0", "1"], ["1e-40", "1"]] {
        let o = run(&["generate", "--size", size[0], size[1]]);
        let err = refused(&o, &["size = ["]);
        assert!(err.len() < 200, "short numbers: {err}");
        assert!(o.stdout.is_empty(), "nothing written: {}", String::from_utf8_lossy(&o.stdout));
    }
    let o = run(&["generate", "--size", "1e9", "1e9", "--threats", "3"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(!String::from_utf8_lossy(&o.stdout).contains("inf"));
}

#[test]
fn a_far_threat_names_field_line_and_the_supported_range() {
    let d = tempfile::tempdir().unwrap();
    let p = paper();
    let at = p.find("[[threat]]\nposition = [").unwrap() + "[[threat]]\nposition = ".len();
    let end = at + p[at..].find(']').unwrap() + 1;
    let text = format!("{}[5e299, 100.0]{}", &p[..at], &p[end..]);
    let line = 1 + text[..at].matches('\n').count();
    let f = write(d.path(), "far.toml", &text);
    let o = run(&["plan", &f, "--out", d.path().join("out").to_str().unwrap()]);
    let err = refused(&o, &[&format!("far.toml:{line}: threat[0].position = [5e299, 100]"), "1e-30", "1000000000"]);
    assert!(err.len() < 300, "{err}");
}

#[test]
fn json_errors_name_path_line_and_column() {
    let d = tempfile::tempdir().unwrap();
    let base = "{\n  \"uav\": [\n    {\"id\": \"U\", \"position\": [1, 2], \"speed\": SPEED, \"min_turn_radius\": 4}\n  ],\n  \"target\": [{\"id\": \"T\", \"position\": [5, 6]}]\n}\n";
    for (name, speed, why) in [
        ("range", "1e400", "number out of range"),
        ("string", "\"3\"", "invalid type: string"),
        ("nan", "NaN", "expected value"),
        ("dup", "3, \"speed\": 4", "duplicate field"),
        ("negative", "-3", "must be > 0"),
    ] {
        let f = write(d.path(), &format!("{name}.json"), &base.replace("SPEED", speed));
        let o = run(&["plan", &f, "--out", d.path().join("out").to_str().unwrap()]);
        let err = refused(&o, &[why, "uav[0]", &format!("{name}.json:3:")]);
        assert_eq!(err.lines().count(), 1, "{err}");
    }
}

#[test]
fn single_bracket_array_tables_get_a_hint() {
    let d = tempfile::tempdir().unwrap();
    for n in [1, 6] {
        let f = write(d.path(), "t.toml", &paper().replacen("[[uav]]", "[uav]", n));
        let o = run(&["plan", &f, "--out", d.path().join("out").to_str().unwrap()]);
        refused(&o, &["[[uav]]", "double brackets"]);
    }
}

#[test]
fn a_uav_id_equal_to_a_target_id_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let f = write(d.path(), "ids.toml", &paper().replacen("id = \"TA1\"", "id = \"U3\"", 1));
    let o = run(&["plan", &f, "--out", d.path().join("out").to_str().unwrap()]);
    refused(&o, &["target[0].id = \"U3\"", "uav[2]", "namespace"]);
}

#[test]
fn simulation_dt_is_accepted_and_noted_once() {
    let d = tempfile::tempdir().unwrap();
    let f = write(d.path(), "dt.toml", &paper_with_simulation("[simulation]\ndt = 0.5\nsample_dt = 5.0"));
    let o = run(&["plan", &f, "--out", d.path().join("out").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(stderr(&o).matches("simulation.dt is ignored").count(), 1, "{}", stderr(&o));
    let o = run(&["--quiet", "plan", &f, "--out", d.path().join("out").to_str().unwrap()]);
    assert!(stderr(&o).is_empty(), "--quiet: {}", stderr(&o));
    // The shipped scenarios no longer carry it.
    for name in ["paper", "crossing", "minimal"] {
        let text = std::fs::read_to_string(format!("scenarios/{name}.toml")).unwrap();
        assert!(!text.lines().any(|l| l.trim_start().starts_with("dt ")), "{name}.toml still gives dt");
    }
}

// ---------------------------------------------------------------------------------------------
// Must not be silently wrong: headings.

#[test]
fn huge_headings_are_reduced_and_echoed_reduced_or_refused() {
    let d = tempfile::tempdir().unwrap();
    let p = paper();
    let first = p.find("heading_deg = ").unwrap();
    let end = first + p[first..].find('\n').unwrap();
    for (value, deg) in [("heading_deg = 1e20", -80.0), ("heading_deg = 1e15", 1e15 % 360.0), ("heading_deg = -1e300", f64::NAN)] {
        let text = format!("{}{value}{}", &p[..first], &p[end..]);
        let f = write(d.path(), "h.toml", &text);
        let out = d.path().join("out");
        let o = run(&["--quiet", "plan", &f, "--out", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(0), "{value}: {}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("plan.json")).unwrap()).unwrap();
        let h = v["scenario"]["uav"][0]["heading"].as_f64().unwrap();
        assert!((-std::f64::consts::PI..=std::f64::consts::PI).contains(&h), "{value}: echoed {h}");
        if deg.is_finite() {
            let want = if deg > 180.0 { deg - 360.0 } else { deg };
            assert!((h - want.to_radians()).abs() < 1e-12, "{value}: {h} vs {want}°");
        }
    }
    let text = format!("{}heading = 1e16{}", &p[..first], &p[end..]);
    let f = write(d.path(), "h.toml", &text);
    refused(&run(&["plan", &f, "--out", d.path().join("o2").to_str().unwrap()]), &["uav[0].heading = 1e16", "1000000 rad"]);
}

// ---------------------------------------------------------------------------------------------
// Pop-ups: one replan per instant, and the per-flight detection schedule misses nothing.

use uavcoop::generate::{GenerateParams, generate};
use uavcoop::sim::{EventKind, SimOptions, simulate};

#[test]
fn detections_at_one_instant_share_one_replan() {
    let mut s = uavcoop::scenario::load_str(&paper(), uavcoop::scenario::Format::Toml).unwrap();
    let first = s.popups[0];
    s.popups = (0..5)
        .map(|k| uavcoop::scenario::Popup {
            position: first.position + uavcoop::geom::Vec2::new(40.0 * k as f64, 0.0),
            time: Some(100.0),
            ..first
        })
        .collect();
    let r = simulate(&s, &SimOptions::default()).unwrap();
    let at = |kind: fn(&EventKind) -> bool| r.events.iter().filter(|e| e.t == 100.0 && kind(&e.kind)).count();
    assert_eq!(at(|k| matches!(k, EventKind::PopupDetected { .. })), 5);
    assert_eq!(at(|k| matches!(k, EventKind::Replan(_))), 1);
}

/// No pop-up is ever within a flying UAV's sensor range before it is detected: checked on every
/// track sample against every pop-up (brute force), for a mission with hundreds of pop-ups.
#[test]
fn no_popup_is_passed_undetected() {
    let s = generate(&GenerateParams { popups: 400, seed: 3, ..GenerateParams::default() }).unwrap();
    let r = simulate(&s, &SimOptions::default()).unwrap();
    let mut detected = vec![f64::INFINITY; s.popups.len()];
    for e in &r.events {
        if let EventKind::PopupDetected { popup, by, by_position, .. } = &e.kind {
            detected[*popup] = e.t;
            if let (Some(i), Some(p)) = (by, by_position) {
                let d = p.dist(s.popups[*popup].position);
                assert!(d <= s.uavs[*i].sensor_range + 1e-6, "pop-up {popup} detected from {d} m");
            }
        }
    }
    assert!(detected.iter().filter(|t| t.is_finite()).count() > 50, "the mission detects many pop-ups");
    // Sensor tolerance (m): crossings are exact to far below this.
    const TOL: f64 = 1e-6;
    for (i, track) in r.tracks.iter().enumerate() {
        if r.summary.fate[i] == uavcoop::sim::UavFate::Idle {
            continue; // never flew, never sensed
        }
        let range = s.uavs[i].sensor_range;
        for sample in track {
            for (k, p) in s.popups.iter().enumerate() {
                if p.time.is_none() && sample.t < detected[k] {
                    let d = sample.pose.position.dist(p.position);
                    assert!(d > range - TOL, "U{} at t = {} is {d} m from pop-up {k}, detected only at {}", i + 1, sample.t, detected[k]);
                }
            }
        }
    }
}

#[test]
fn many_popups_are_refused_past_the_record_limit_with_nothing_written() {
    let d = tempfile::tempdir().unwrap();
    let f = d.path().join("p.toml");
    let o = run(&["generate", "--popups", "3000", "--seed", "1", "--out", f.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let out = d.path().join("out");
    let o = run(&["simulate", f.to_str().unwrap(), "--max-record-threats", "20000", "--out", out.to_str().unwrap()]);
    refused(&o, &["more than 20000 threats", "--max-record-threats", "decisions so far"]);
    assert!(files_in(&out).is_empty());
}
