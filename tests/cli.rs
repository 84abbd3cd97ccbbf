//! End-to-end tests of the real `uavcoop` binary: the paper mission, generated scenarios, bad
//! input, and the structure of the JSON outputs (snapshots of their shape, not their numbers).

use assert_cmd::Command;
use serde_json::Value;
use std::path::Path;

fn uavcoop() -> Command {
    Command::cargo_bin("uavcoop").expect("binary built")
}

fn read_json(p: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display())))
        .unwrap_or_else(|e| panic!("{} is not JSON: {e}", p.display()))
}

/// The shape of a JSON value: object keys with the shape of their values, the shape of an
/// array's first element, and type names for scalars. Numbers change with the model; the shape is
/// the interface FORMATS.md fixes.
fn shape(v: &Value) -> Value {
    match v {
        Value::Object(m) => Value::Object(m.iter().map(|(k, v)| (k.clone(), shape(v))).collect()),
        Value::Array(a) => Value::Array(a.iter().take(1).map(shape).collect()),
        Value::Number(_) => Value::String("number".into()),
        Value::String(_) => Value::String("string".into()),
        Value::Bool(_) => Value::String("bool".into()),
        Value::Null => Value::String("null".into()),
    }
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = match std::fs::read_dir(dir) {
        Ok(rd) => rd.map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect(),
        Err(_) => Vec::new(),
    };
    v.sort();
    v
}

#[test]
fn paper_mission_writes_every_output() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("out");
    let assert = uavcoop().args(["mission", "--quiet", "--out"]).arg(&out).assert().success();
    assert!(assert.get_output().stdout.is_empty(), "--quiet prints nothing");
    for f in ["plan.json", "sim.json", "tracks.csv"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let plan = read_json(&out.join("plan.json"));
    // FORMATS.md's required core.
    for k in ["scenario", "triangulation", "graph", "costs", "assignment", "timings", "routes"] {
        assert!(plan.get(k).is_some(), "plan.json lacks {k}");
    }
    let targets: Vec<&str> = plan["assignment"]["targets"].as_array().unwrap().iter().map(|t| t.as_str().unwrap()).collect();
    assert_eq!(targets, ["TA2", "TA2", "TA2", "TA2", "TA1", "TA1"], "the paper's [2 2 2 2 1 1]");
    assert_eq!(plan["routes"].as_array().unwrap().len(), 6);
    let sim = read_json(&out.join("sim.json"));
    let kinds: Vec<&str> = sim["events"].as_array().unwrap().iter().map(|e| e["kind"].as_str().unwrap()).collect();
    assert!(kinds.contains(&"popup_detected") && kinds.contains(&"replan"), "{kinds:?}");
    assert_eq!(sim["summary"]["status"], "completed");
    let csv = std::fs::read_to_string(out.join("tracks.csv")).unwrap();
    // The paper mission has an origin: tracks.csv gains lat,lon.
    assert!(csv.starts_with("uav,t,x,y,heading,lat,lon\n"), "{}", &csv[..80]);
}

#[test]
fn plan_json_and_sim_json_keep_their_structure() {
    let d = tempfile::tempdir().unwrap();
    uavcoop().args(["mission", "--quiet", "--out"]).arg(d.path()).assert().success();
    let mut plan = read_json(&d.path().join("plan.json"));
    let mut sim = read_json(&d.path().join("sim.json"));
    // Wall times vary; their keys do not.
    plan["timings"] = shape(&plan["timings"]);
    sim["plan"]["timings"] = shape(&sim["plan"]["timings"]);
    insta::assert_json_snapshot!("plan_json_shape", shape(&plan));
    insta::assert_json_snapshot!("sim_json_shape", shape(&sim));
}

/// A JSON output without its wall times (`timings`, `compute_s`, `report_s`), which vary.
fn without_times(mut v: Value) -> Value {
    fn walk(v: &mut Value) {
        match v {
            Value::Object(m) => {
                m.remove("timings");
                m.remove("compute_s");
                m.remove("report_s");
                m.values_mut().for_each(walk);
            }
            Value::Array(a) => a.iter_mut().for_each(walk),
            _ => {}
        }
    }
    walk(&mut v);
    v
}

#[test]
fn outputs_are_deterministic_apart_from_times() {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    for d in [&a, &b] {
        uavcoop().args(["mission", "--quiet", "--out"]).arg(d.path()).assert().success();
    }
    for f in ["plan.json", "sim.json"] {
        assert_eq!(without_times(read_json(&a.path().join(f))), without_times(read_json(&b.path().join(f))), "{f} differs");
    }
    assert_eq!(std::fs::read(a.path().join("tracks.csv")).unwrap(), std::fs::read(b.path().join("tracks.csv")).unwrap());
}

/// `mission` simulates from the plan it writes instead of planning t = 0 again: its sim.json
/// and tracks are those of `simulate` (pop-ups replanned, targets reassigned).
#[test]
fn mission_simulates_what_simulate_does() {
    let d = tempfile::tempdir().unwrap();
    let file = d.path().join("s.toml");
    uavcoop().args(["generate", "--uavs", "6", "--targets", "3", "--threats", "80", "--popups", "4", "--seed", "3", "--out"]).arg(&file).assert().success();
    let (m, s) = (d.path().join("mission"), d.path().join("simulate"));
    uavcoop().args(["mission", "--quiet"]).arg(&file).arg("--out").arg(&m).assert().success();
    uavcoop().args(["simulate", "--quiet"]).arg(&file).arg("--out").arg(&s).assert().success();
    let sim = read_json(&m.join("sim.json"));
    assert!(sim["events"].as_array().unwrap().iter().any(|e| e["kind"] == "replan"), "the scenario replans");
    assert_eq!(without_times(sim), without_times(read_json(&s.join("sim.json"))));
    assert_eq!(std::fs::read(m.join("tracks.csv")).unwrap(), std::fs::read(s.join("tracks.csv")).unwrap());
}

#[test]
fn generated_scenarios_plan_and_simulate() {
    let d = tempfile::tempdir().unwrap();
    for (i, args) in [["--uavs", "5", "--targets", "3", "--threats", "60", "--popups", "2"], ["--uavs", "1", "--targets", "1", "--threats", "0", "--popups", "0"]]
        .iter()
        .enumerate()
    {
        let file = d.path().join(format!("s{i}.toml"));
        uavcoop().arg("generate").args(*args).args(["--seed", "7", "--out"]).arg(&file).assert().success();
        let out = d.path().join(format!("out{i}"));
        uavcoop().args(["mission", "--quiet"]).arg(&file).arg("--out").arg(&out).assert().success();
        let plan = read_json(&out.join("plan.json"));
        assert!(plan["assignment"]["objective"].is_number());
        let json_file = d.path().join(format!("s{i}.json"));
        uavcoop().arg("generate").args(*args).args(["--seed", "7", "--out"]).arg(&json_file).assert().success();
        uavcoop().args(["plan", "--quiet"]).arg(&json_file).arg("--out").arg(d.path().join(format!("json{i}"))).assert().success();
    }
}

#[test]
fn generate_is_reproducible() {
    let a = uavcoop().args(["generate", "--threats", "20", "--seed", "3"]).output().unwrap();
    let b = uavcoop().args(["generate", "--threats", "20", "--seed", "3"]).output().unwrap();
    assert!(a.status.success());
    assert_eq!(a.stdout, b.stdout);
    let c = uavcoop().args(["generate", "--threats", "20", "--seed", "4"]).output().unwrap();
    assert_ne!(a.stdout, c.stdout);
}

#[test]
fn assign_prints_the_pattern_table_with_both_solvers() {
    for solver in ["exact", "brute"] {
        let out = uavcoop().args(["assign", "--solver", solver]).output().unwrap();
        assert!(out.status.success());
        let text = String::from_utf8(out.stdout).unwrap();
        assert!(text.contains("(4,2)") && text.contains("[2 2 2 2 1 1]") && text.contains("<- optimum"), "{text}");
        assert_eq!(text.lines().filter(|l| l.starts_with('(')).count(), 9, "{text}");
    }
}

/// `--pattern-budget 0`: no row of the table computed, every candidate listed as not computed
/// with the reason and counted, in the CLI's table and in plan.json; the optimum is unaffected.
/// A negative budget is refused with exit 2, naming the flag.
#[test]
fn pattern_budget_lists_rows_not_computed() {
    let out = uavcoop().args(["assign", "--pattern-budget", "0"]).output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(text.lines().filter(|l| l.starts_with('(') && l.contains("not computed")).count(), 9, "{text}");
    assert!(text.contains("9 of the vehicle patterns not computed: time budget of 0 s exhausted"), "{text}");
    assert!(text.contains("optimum [2 2 2 2 1 1]"), "{text}");

    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("out");
    let out = uavcoop().args(["plan", "-q", "--pattern-budget", "0", "--out"]).arg(&dir).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let plan = read_json(&dir.join("plan.json"));
    let a = &plan["assignment"];
    assert_eq!(a["patterns_missing"], 9);
    let rows = a["patterns"].as_array().unwrap();
    assert_eq!(rows.len(), 9);
    assert_eq!(rows[0]["pattern"], serde_json::json!([6]));
    for r in rows {
        assert!(r["objective"].is_null() && r["targets"].is_null(), "{r}");
        assert_eq!(r["not_computed"], "time budget of 0 s exhausted");
    }
    assert!(a["objective"].is_number());

    let full = tempfile::tempdir().unwrap();
    let out = uavcoop().args(["plan", "-q", "--out"]).arg(full.path().join("o")).output().unwrap();
    assert!(out.status.success());
    let plan = read_json(&full.path().join("o/plan.json"));
    assert!(plan["assignment"].get("patterns_missing").is_none());
    assert!(plan["assignment"]["patterns"][0].get("not_computed").is_none());

    let out = uavcoop().args(["assign", "--pattern-budget=-1"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--pattern-budget"));
}

/// Each bad file gets one clear message naming the field (and line), exit 2, and nothing written.
#[test]
fn bad_input_exits_2_and_writes_nothing() {
    let paper = std::fs::read_to_string("scenarios/paper.toml").unwrap();
    let cases: Vec<(&str, String, &str)> = vec![
        ("typo", paper.replacen("speed = 30.0", "sped = 30.0", 1), "sped"),
        ("nan", paper.replacen("speed = 30.0", "speed = nan", 1), "uav[0].speed"),
        ("outside", paper.replacen("position = [500.0, 5200.0]", "position = [-500.0, 5200.0]", 1), "uav[0].position"),
        ("truncated", paper[..paper.len() / 2].trim_end_matches(|c| c != '[').to_string(), "truncated.toml:"),
    ];
    for (name, text, needle) in cases {
        let d = tempfile::tempdir().unwrap();
        let file = d.path().join(format!("{name}.toml"));
        std::fs::write(&file, text).unwrap();
        let out_dir = d.path().join("out");
        for cmd in ["plan", "mission", "simulate"] {
            let out = uavcoop().arg(cmd).arg(&file).arg("--out").arg(&out_dir).output().unwrap();
            assert_eq!(out.status.code(), Some(2), "{name} {cmd}: {}", String::from_utf8_lossy(&out.stderr));
            let err = String::from_utf8(out.stderr).unwrap();
            assert!(err.contains(needle), "{name}: {err}");
            assert!(err.contains("line") || err.contains(".toml:"), "{name}: no line in {err}");
            assert_eq!(err.lines().count(), 1, "{name}: one message: {err}");
            assert!(files_in(&out_dir).is_empty(), "{name} {cmd}: wrote {:?}", files_in(&out_dir));
        }
    }
    let out = uavcoop().args(["plan", "/nonexistent/scenario.toml"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
}

/// Issue 14's case: in paper mode, `generate --seed 5 --popups 3` makes U1 and U2 fly through a
/// no-fly triangle that holds neither their start nor their target. The CLI warns, naming the
/// UAV and the length, and plan.json lists it in `notes`; corridor mode (the default) avoids it.
#[test]
fn keep_out_lengths_are_warned_and_noted() {
    let d = tempfile::tempdir().unwrap();
    let generated = d.path().join("g5.toml");
    uavcoop().args(["generate", "--seed", "5", "--popups", "3", "--out"]).arg(&generated).assert().success();
    let text = std::fs::read_to_string(&generated).unwrap();
    let paper = d.path().join("g5-paper.toml");
    std::fs::write(&paper, text.replace("trajectory = \"corridor\"", "trajectory = \"paper\"")).unwrap();
    let out = d.path().join("paper");
    let run = uavcoop().arg("plan").arg(&paper).arg("--out").arg(&out).assert().success();
    let stderr = String::from_utf8(run.get_output().stderr.clone()).unwrap();
    assert!(stderr.contains("warning: U1: ") && stderr.contains("no-fly"), "{stderr}");
    let plan = read_json(&out.join("plan.json"));
    let notes: Vec<&str> = plan["notes"].as_array().unwrap().iter().filter_map(Value::as_str).collect();
    assert!(notes.iter().any(|n| n.starts_with("U1: ") && n.contains("no-fly")), "{notes:?}");
    let out = d.path().join("corridor");
    let run = uavcoop().arg("plan").arg(&generated).arg("--out").arg(&out).assert().success();
    let stderr = String::from_utf8(run.get_output().stderr.clone()).unwrap();
    assert!(!stderr.contains("warning"), "{stderr}");
    let plan = read_json(&out.join("plan.json"));
    for r in plan["routes"].as_array().unwrap() {
        assert_eq!(r["keep_out"]["no_fly_length"].as_f64(), Some(0.0), "{}", r["uav"]);
        assert_eq!(r["keep_out"]["outside_region_length"].as_f64(), Some(0.0), "{}", r["uav"]);
    }
}

/// `uavcoop … | head`: a standard output closed by its reader ends the process by SIGPIPE, as
/// it ends other command-line tools, not by a panic ("failed printing to stdout").
#[cfg(unix)]
#[test]
fn a_closed_stdout_ends_the_process_quietly_by_sigpipe() {
    use std::os::unix::process::ExitStatusExt;
    use std::process::Stdio;
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_uavcoop"))
        .args(["assign"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Closed before the table (printed after the planning) is written.
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.signal(), Some(libc::SIGPIPE), "{:?}: {stderr}", out.status);
    assert!(!stderr.contains("panicked"), "{stderr}");
}
