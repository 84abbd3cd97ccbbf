//! Scenario loading: every refusal of SPEC §1 (field path and line), every default of
//! FORMATS.md, the TOML / JSON round trips, degenerate-but-valid inputs, and fuzzing.

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use std::f64::consts::PI;
use uavcoop::geom::Vec2;
use uavcoop::scenario::{
    ALTITUDE_BASE, ALTITUDE_STEP, ForceOver, Format, Reassign, Scenario, ScenarioError, load_file, load_str,
};

const VALID: &str = include_str!("data/valid.toml");

/// 1-based line of the (unique) occurrence of `needle` in `text`.
fn line_of(text: &str, needle: &str) -> usize {
    assert_eq!(text.matches(needle).count(), 1, "fixture: {needle:?} must occur exactly once");
    let at = text.find(needle).unwrap();
    1 + text[..at].matches('\n').count()
}

/// `VALID` with the unique `needle` replaced.
fn with(needle: &str, new: &str) -> String {
    assert_eq!(VALID.matches(needle).count(), 1, "fixture: {needle:?} must occur exactly once");
    VALID.replacen(needle, new, 1)
}

fn toml_err(text: &str) -> ScenarioError {
    match load_str(text, Format::Toml) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e,
    }
}

/// Replace `needle` by `new`; the load must fail on `field`, at the line of `needle`.
#[track_caller]
fn refuse(needle: &str, new: &str, field: &str) -> ScenarioError {
    let e = toml_err(&with(needle, new));
    assert_eq!(e.field.as_deref(), Some(field), "{e}");
    assert_eq!(e.line, Some(line_of(VALID, needle)), "{e}");
    assert!(e.message.starts_with(field), "message names the field: {e}");
    e
}

fn valid() -> Scenario {
    load_str(VALID, Format::Toml).unwrap()
}

// ---------------------------------------------------------------------------------------------
// The fixture itself.

#[test]
fn fixture_loads_with_its_values() {
    let s = valid();
    assert_eq!(s.name, "test-fixture");
    assert_eq!(s.region.max, Vec2::new(8000.0, 6000.0));
    assert_eq!((s.weights.alpha, s.weights.beta), (0.6, 0.4));
    assert_eq!(s.planner.safe_distance, 150.0);
    assert_eq!(s.planner.no_fly_radius, 250.0);
    assert_eq!(s.planner.force_over, ForceOver::All);
    assert_eq!(s.simulation.sample_dt, 2.0);
    assert_eq!(s.simulation.time_limit, 1800.0);
    assert_eq!(s.simulation.reassign, Reassign::None);
    assert_eq!(s.simulation.hits_required, 2);
    assert_eq!(s.uavs.len(), 3);
    assert_eq!(s.uavs[0].heading, 90f64.to_radians());
    assert!((s.uavs[0].heading - PI / 2.0).abs() < 1e-15);
    assert_eq!(s.uavs[1].heading, 0.25);
    assert_eq!(s.uavs[2].heading, 0.0);
    assert_eq!(s.uavs[1].sensor_range, 700.0);
    assert_eq!(s.uavs[2].sensor_range, 0.0);
    assert!(!s.altitudes_assigned);
    assert_eq!(s.targets[1].id, "TA2");
    assert_eq!(s.threats.len(), 3);
    assert_eq!(s.threats[0].strength, 1.5);
    assert_eq!(s.threats[1].strength, 1.0);
    assert_eq!(s.popups[0].time, Some(120.0));
    assert_eq!(s.popups[0].strength, 1.0);
    assert_eq!(s.popups[1].time, None);
    assert_eq!(s.popups[1].strength, 2.5);
}

// ---------------------------------------------------------------------------------------------
// Refusals: one per rule of SPEC §1, each naming the field and its line.

#[test]
fn refuses_nan_speed() {
    let e = refuse("speed = 30.0", "speed = nan", "uav[0].speed");
    assert!(e.message.contains("finite"), "{e}");
}

#[test]
fn refuses_infinite_coordinate() {
    let e = refuse("position = [4000.0, 3500.0]", "position = [inf, 3500.0]", "threat[1].position");
    assert!(e.message.contains("finite"), "{e}");
}

#[test]
fn refuses_infinite_heading() {
    refuse("heading = 0.25", "heading = -inf", "uav[1].heading");
}

#[test]
fn refuses_nan_altitude() {
    refuse("altitude = 1200.0", "altitude = nan", "uav[2].altitude");
}

#[test]
fn refuses_points_of_wrong_length() {
    let e = refuse("position = [5000.0, 1500.0]", "position = [5000.0, 1500.0, 3.0]", "threat[2].position");
    assert!(e.message.contains("a point [x, y]"), "{e}");
    refuse("position = [7500.0, 1000.0]", "position = [7500.0]", "target[0].position");
    refuse("min = [0.0, 0.0]", "min = []", "region.min");
}

#[test]
fn refuses_non_finite_region() {
    refuse("max = [8000.0, 6000.0]", "max = [8000.0, inf]", "region.max");
}

#[test]
fn refuses_negative_speed() {
    let e = refuse("speed = 32.0", "speed = -3", "uav[2].speed");
    assert_eq!(e.message, "uav[2].speed = -3: must be > 0 (m/s)");
}

#[test]
fn refuses_zero_speed() {
    refuse("speed = 31.0", "speed = 0.0", "uav[1].speed");
}

#[test]
fn refuses_zero_turn_radius() {
    refuse("min_turn_radius = 110.0", "min_turn_radius = 0", "uav[1].min_turn_radius");
}

#[test]
fn refuses_negative_turn_radius() {
    refuse("min_turn_radius = 120.0", "min_turn_radius = -1.0", "uav[2].min_turn_radius");
}

#[test]
fn refuses_negative_alpha() {
    refuse("alpha = 0.6", "alpha = -0.1", "weights.alpha");
}

#[test]
fn refuses_negative_beta() {
    refuse("beta = 0.4", "beta = -1e-9", "weights.beta");
}

#[test]
fn refuses_negative_safe_distance() {
    let e = refuse("safe_distance = 150.0", "safe_distance = -1.0", "planner.safe_distance");
    assert!(e.message.contains(">= 0"), "{e}");
}

#[test]
fn refuses_negative_no_fly_radius() {
    refuse("no_fly_radius = 250.0", "no_fly_radius = -250.0", "planner.no_fly_radius");
}

#[test]
fn refuses_negative_sensor_range() {
    refuse("sensor_range = 700.0", "sensor_range = -700.0", "uav[1].sensor_range");
}

#[test]
fn refuses_negative_threat_strength() {
    refuse("strength = 0.5", "strength = -0.5", "threat[2].strength");
}

#[test]
fn refuses_negative_popup_strength() {
    refuse("strength = 2.5", "strength = -2.5", "popup[1].strength");
}

#[test]
fn dt_is_accepted_and_noted_once() {
    assert!(valid().notes.is_empty(), "the fixture gives no dt");
    let s = load_str(&with("sample_dt = 2.0", "dt = 0.25\nsample_dt = 2.0"), Format::Toml).unwrap();
    assert_eq!(s.notes, vec![uavcoop::scenario::DT_IGNORED_NOTE.to_string()]);
    // Any number is accepted (it is not used); the rest of the scenario is unchanged.
    let s0 = load_str(&with("sample_dt = 2.0", "dt = -1\nsample_dt = 2.0"), Format::Toml).unwrap();
    assert_eq!(Scenario { notes: Vec::new(), ..s0 }, valid());
}

#[test]
fn refuses_non_positive_sample_dt() {
    refuse("sample_dt = 2.0", "sample_dt = -2.0", "simulation.sample_dt");
}

#[test]
fn refuses_non_positive_time_limit() {
    refuse("time_limit = 1800.0", "time_limit = 0", "simulation.time_limit");
}

#[test]
fn refuses_zero_hits_required() {
    refuse("hits_required = 2", "hits_required = 0", "simulation.hits_required");
}

#[test]
fn refuses_negative_hits_required() {
    refuse("hits_required = 2", "hits_required = -1", "simulation.hits_required");
}

#[test]
fn refuses_duplicate_uav_id() {
    let e = refuse("id = \"U2\"", "id = \"U1\"", "uav[1].id");
    assert!(e.message.contains("duplicate") && e.message.contains("uav[0]"), "{e}");
}

#[test]
fn refuses_duplicate_target_id() {
    refuse("id = \"TA2\"", "id = \"TA1\"", "target[1].id");
}

#[test]
fn refuses_empty_uav_id() {
    refuse("id = \"U3\"", "id = \"\"", "uav[2].id");
}

#[test]
fn refuses_empty_target_id() {
    refuse("id = \"TA1\"", "id = \"\"", "target[0].id");
}

#[test]
fn refuses_uav_outside_region() {
    let e = refuse("position = [600.0, 3000.0]", "position = [-0.5, 3000.0]", "uav[1].position");
    assert!(e.message.contains("outside the region"), "{e}");
}

#[test]
fn refuses_target_outside_region() {
    refuse("position = [7400.0, 5000.0]", "position = [7400.0, 6000.001]", "target[1].position");
}

#[test]
fn refuses_threat_outside_region() {
    refuse("position = [3000.0, 2500.0]", "position = [8000.5, 2500.0]", "threat[0].position");
}

#[test]
fn refuses_popup_outside_region() {
    refuse("position = [5200.0, 1500.0]", "position = [5200.0, -1500.0]", "popup[0].position");
}

#[test]
fn refuses_region_inverted_in_x() {
    refuse("max = [8000.0, 6000.0]", "max = [0.0, 6000.0]", "region.max");
}

#[test]
fn refuses_region_inverted_in_y() {
    refuse("max = [8000.0, 6000.0]", "max = [8000.0, -1.0]", "region.max");
}

#[test]
fn refuses_negative_popup_time() {
    refuse("time = 120.0", "time = -1.0", "popup[0].time");
}

#[test]
fn refuses_both_headings() {
    let e = toml_err(&with("heading = 0.25", "heading = 0.25\nheading_deg = 10.0"));
    assert_eq!(e.field.as_deref(), Some("uav[1].heading_deg"));
    assert_eq!(e.line, Some(line_of(VALID, "heading = 0.25") + 1));
    assert!(e.message.contains("not both"), "{e}");
}

#[test]
fn refuses_empty_uav_list() {
    let text: String = VALID.replace("[[uav]]", "[[ignored]]");
    // Unknown tables are refused first; so build a file without any uav instead.
    assert!(toml_err(&text).message.contains("unknown field"));
    let text = "[[target]]\nid = \"T\"\nposition = [1.0, 1.0]\n";
    let e = toml_err(text);
    assert_eq!(e.field.as_deref(), Some("uav"));
    assert_eq!(e.line, Some(1));
    let e = toml_err(&format!("uav = []\n{text}"));
    assert_eq!(e.field.as_deref(), Some("uav"));
    assert_eq!(e.line, Some(1));
}

#[test]
fn refuses_empty_target_list() {
    let text = "\n[[uav]]\nid = \"U\"\nposition = [1.0, 1.0]\nspeed = 1.0\nmin_turn_radius = 1.0\n";
    let e = toml_err(text);
    assert_eq!(e.field.as_deref(), Some("target"));
    assert_eq!(e.line, Some(1));
}

#[test]
fn refuses_missing_field_at_its_table() {
    // A missing field is reported at its table ([[uav]] of U2: header or first key).
    let e = toml_err(&with("speed = 31.0\n", ""));
    assert_eq!(e.field.as_deref(), Some("uav[1].speed"));
    let line = e.line.unwrap();
    let header = line_of(VALID, "id = \"U2\"") - 1;
    assert!(line == header || line == header + 1, "{e}");
    assert!(e.message.contains("missing"), "{e}");

    let e = toml_err(&with("max = [8000.0, 6000.0]\n", ""));
    assert_eq!(e.field.as_deref(), Some("region.max"));
    assert_eq!(e.line, Some(line_of(VALID, "[region]")));

    let e = toml_err(&with("position = [7500.0, 1000.0]\n", ""));
    assert_eq!(e.field.as_deref(), Some("target[0].position"));
}

#[test]
fn refuses_partial_altitudes() {
    let e = toml_err(&with("altitude = 1100.0\n", ""));
    assert_eq!(e.field.as_deref(), Some("uav[1].altitude"));
    assert!(e.message.contains("every UAV or to none"), "{e}");
}

#[test]
fn refuses_equal_altitudes() {
    let e = refuse("altitude = 1200.0", "altitude = 1000.0", "uav[2].altitude");
    assert!(e.message.contains("uav[0].altitude"), "{e}");
}

#[test]
fn refuses_unknown_fields_everywhere() {
    for (needle, new, field) in [
        ("speed = 31.0", "speeed = 31.0", "uav[1].speeed"),
        ("alpha = 0.6", "alpah = 0.6", "weights.alpah"),
        ("sample_dt = 2.0", "sample_dt = 2.0\nstep = 1.0", "simulation.step"),
        ("name = \"test-fixture\"", "name = \"test-fixture\"\nnmae = 1", "nmae"),
        ("time = 120.0", "tme = 120.0", "popup[0].tme"),
        ("strength = 1.5", "strenght = 1.5", "threat[0].strenght"),
        ("id = \"TA2\"", "id = \"TA2\"\nheading = 0.0", "target[1].heading"),
    ] {
        let text = with(needle, new);
        let e = toml_err(&text);
        assert!(e.message.contains("unknown field"), "{e}");
        let bad_key = new.lines().last().unwrap();
        assert_eq!(e.line, Some(line_of(&text, bad_key)), "{e}");
        assert_eq!(e.field.as_deref(), Some(field), "{e}");
    }
}

#[test]
fn syntax_and_type_errors_have_lines() {
    let text = with("speed = 31.0", "speed = 31.0.0");
    let e = toml_err(&text);
    assert_eq!(e.line, Some(line_of(VALID, "speed = 31.0")), "{e}");

    let text = with("name = \"test-fixture\"", "name = \"unterminated");
    assert_eq!(toml_err(&text).line, Some(line_of(VALID, "name = \"test-fixture\"")));

    let text = with("speed = 32.0", "speed = \"fast\"");
    let e = toml_err(&text);
    assert_eq!(e.line, Some(line_of(VALID, "speed = 32.0")), "{e}");
    assert_eq!(e.field.as_deref(), Some("uav[2].speed"), "{e}");

    let text = with("position = [5000.0, 1500.0]", "position = [5000.0, \"x\"]");
    let e = toml_err(&text);
    assert_eq!(e.line, Some(line_of(VALID, "position = [5000.0, 1500.0]")), "{e}");

    let text = with("force_over = \"all\"", "force_over = \"some\"");
    let e = toml_err(&text);
    assert_eq!(e.line, Some(line_of(VALID, "force_over = \"all\"")), "{e}");
    assert_eq!(e.field.as_deref(), Some("planner.force_over"), "{e}");
}

#[test]
fn display_names_file_line_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("scenario.toml");
    std::fs::write(&path, with("speed = 32.0", "speed = -3")).unwrap();
    let e = load_file(&path).unwrap_err();
    let line = line_of(VALID, "speed = 32.0");
    assert_eq!(e.to_string(), format!("{}:{line}: uav[2].speed = -3: must be > 0 (m/s)", path.display()));
    assert_eq!(e.file.as_deref(), Some(path.as_path()));

    let e = load_str(&with("speed = 32.0", "speed = -3"), Format::Toml).unwrap_err();
    assert_eq!(e.to_string(), format!("line {line}: uav[2].speed = -3: must be > 0 (m/s)"));

    let e = load_file(&dir.path().join("absent.toml")).unwrap_err();
    assert!(e.to_string().contains("absent.toml: cannot read"), "{e}");

    std::fs::write(&path, b"name = \"a\"\n\xff\xfe\n").unwrap();
    let e = load_file(&path).unwrap_err();
    assert_eq!(e.line, Some(2), "{e}");
}

#[test]
fn load_file_picks_format_by_extension() {
    let dir = tempfile::tempdir().unwrap();
    let json = serde_json::to_string_pretty(&valid()).unwrap();
    let path = dir.path().join("s.JSON");
    std::fs::write(&path, &json).unwrap();
    assert_eq!(load_file(&path).unwrap(), valid());
    let path = dir.path().join("s.toml");
    std::fs::write(&path, VALID).unwrap();
    assert_eq!(load_file(&path).unwrap(), valid());
}

// ---------------------------------------------------------------------------------------------
// JSON: same structure, same refusals (lines for syntax and type errors).

#[test]
fn json_refusals() {
    let mut v = serde_json::to_value(valid()).unwrap();
    v["uav"][2]["speed"] = serde_json::json!(-3.0);
    let e = load_str(&serde_json::to_string_pretty(&v).unwrap(), Format::Json).unwrap_err();
    assert_eq!(e.field.as_deref(), Some("uav[2].speed"));
    assert_eq!(e.message, "uav[2].speed = -3: must be > 0 (m/s)");

    let mut v = serde_json::to_value(valid()).unwrap();
    v["uav"][0]["speeed"] = serde_json::json!(3.0);
    let text = serde_json::to_string_pretty(&v).unwrap();
    let e = load_str(&text, Format::Json).unwrap_err();
    assert!(e.message.contains("unknown field"), "{e}");
    assert!(e.line.is_some(), "{e}");

    let e = load_str("{\n\"name\": \"x\",\n\"uav\": [1,\n", Format::Json).unwrap_err();
    assert_eq!(e.line, Some(3), "{e}");

    let e = load_str("{\"name\": \"x\"}", Format::Json).unwrap_err();
    assert_eq!(e.field.as_deref(), Some("uav"));
}

// ---------------------------------------------------------------------------------------------
// Defaults.

const MINIMAL: &str = r#"
[[uav]]
id = "U1"
position = [100.0, 100.0]
speed = 30.0
min_turn_radius = 100.0

[[uav]]
id = "U2"
position = [100.0, 300.0]
speed = 30.0
min_turn_radius = 100.0

[[uav]]
id = "U3"
position = [100.0, 500.0]
speed = 30.0
min_turn_radius = 100.0

[[target]]
id = "T"
position = [7000.0, 500.0]
"#;

#[test]
fn defaults_of_omitted_tables() {
    let s = load_str(MINIMAL, Format::Toml).unwrap();
    assert_eq!(s.name, "unnamed");
    assert_eq!(s.region.min, Vec2::new(0.0, 0.0));
    assert_eq!(s.region.max, Vec2::new(8000.0, 6000.0));
    assert_eq!(s.weights.alpha, 0.5);
    assert_eq!(s.weights.beta, 0.5);
    assert_eq!(s.planner.safe_distance, 0.0);
    assert_eq!(s.planner.no_fly_radius, 0.0);
    assert_eq!(s.planner.force_over, ForceOver::Assigned);
    assert_eq!(s.simulation.sample_dt, 1.0);
    assert_eq!(s.simulation.time_limit, 3600.0);
    assert_eq!(s.simulation.reassign, Reassign::All);
    assert_eq!(s.simulation.hits_required, 1);
    assert!(s.threats.is_empty() && s.popups.is_empty());
}

#[test]
fn defaults_of_uav_fields() {
    let s = load_str(MINIMAL, Format::Toml).unwrap();
    for (i, u) in s.uavs.iter().enumerate() {
        assert_eq!(u.heading, 0.0);
        assert_eq!(u.sensor_range, 0.0);
        assert_eq!(u.altitude, ALTITUDE_BASE + ALTITUDE_STEP * i as f64);
    }
    assert!(s.altitudes_assigned);
}

#[test]
fn defaults_of_threat_and_popup_fields() {
    let text = format!("{MINIMAL}\n[[threat]]\nposition = [1.0, 2.0]\n\n[[popup]]\nposition = [3.0, 4.0]\n");
    let s = load_str(&text, Format::Toml).unwrap();
    assert_eq!(s.threats[0].strength, 1.0);
    assert_eq!(s.popups[0].strength, 1.0);
    assert_eq!(s.popups[0].time, None);
}

#[test]
fn defaults_of_single_keys_in_given_tables() {
    let text = format!(
        "name = \"n\"\n[weights]\nalpha = 0.9\n[planner]\nsafe_distance = 5.0\n[simulation]\ndt = 0.1\n{MINIMAL}"
    );
    let s = load_str(&text, Format::Toml).unwrap();
    assert_eq!((s.weights.alpha, s.weights.beta), (0.9, 0.5));
    assert_eq!((s.planner.safe_distance, s.planner.no_fly_radius), (5.0, 0.0));
    assert_eq!(s.planner.force_over, ForceOver::Assigned);
    assert_eq!(s.notes.len(), 1, "dt is noted as ignored");
    assert_eq!(s.simulation.sample_dt, 1.0);
    assert_eq!(s.simulation.time_limit, 3600.0);
    assert_eq!(s.simulation.hits_required, 1);
}

#[test]
fn integers_are_accepted_for_floats() {
    let s = load_str(&MINIMAL.replace("speed = 30.0", "speed = 30"), Format::Toml).unwrap();
    assert_eq!(s.uavs[0].speed, 30.0);
}

// ---------------------------------------------------------------------------------------------
// Degenerate but valid.

fn with_threats(threats: &[[f64; 2]]) -> Scenario {
    let mut text = MINIMAL.to_owned();
    for t in threats {
        text.push_str(&format!("\n[[threat]]\nposition = [{:?}, {:?}]\n", t[0], t[1]));
    }
    load_str(&text, Format::Toml).unwrap()
}

#[test]
fn zero_threats_are_valid() {
    assert!(with_threats(&[]).threats.is_empty());
}

#[test]
fn a_single_threat_is_valid() {
    assert_eq!(with_threats(&[[4000.0, 3000.0]]).threats.len(), 1);
}

#[test]
fn duplicate_threat_positions_are_valid() {
    let s = with_threats(&[[4000.0, 3000.0], [4000.0, 3000.0], [4000.0, 3000.0]]);
    assert_eq!(s.threats.len(), 3);
}

#[test]
fn collinear_threats_are_valid() {
    let s = with_threats(&[[1000.0, 1000.0], [2000.0, 2000.0], [3000.0, 3000.0], [4000.0, 4000.0]]);
    assert_eq!(s.threats.len(), 4);
}

#[test]
fn points_on_the_region_border_are_inside() {
    let s = with_threats(&[[0.0, 0.0], [8000.0, 6000.0], [8000.0, 0.0], [0.0, 3000.0]]);
    assert_eq!(s.threats.len(), 4);
}

#[test]
fn zero_strength_and_zero_time_are_valid() {
    let text = format!("{MINIMAL}\n[[threat]]\nposition = [1.0, 2.0]\nstrength = 0.0\n\n[[popup]]\nposition = [3.0, 4.0]\ntime = 0.0\n");
    let s = load_str(&text, Format::Toml).unwrap();
    assert_eq!(s.threats[0].strength, 0.0);
    assert_eq!(s.popups[0].time, Some(0.0));
}

// ---------------------------------------------------------------------------------------------
// Round trips.

#[test]
fn json_round_trip_of_the_serialised_scenario() {
    let s = valid();
    let v = serde_json::to_value(&s).unwrap();
    assert_eq!(v["uav"][0]["heading"], serde_json::json!(90f64.to_radians()));
    assert!(v["popup"][1]["time"].is_null());
    let back = load_str(&v.to_string(), Format::Json).unwrap();
    assert_eq!(back, s);
    let back = load_str(&serde_json::to_string_pretty(&s).unwrap(), Format::Json).unwrap();
    assert_eq!(back, s);
}

#[test]
fn json_round_trip_with_assigned_altitudes() {
    let s = load_str(MINIMAL, Format::Toml).unwrap();
    assert!(s.altitudes_assigned);
    let back = load_str(&serde_json::to_string(&s).unwrap(), Format::Json).unwrap();
    assert_eq!(back, Scenario { altitudes_assigned: false, ..s });
}

#[test]
fn toml_round_trip() {
    for s in [valid(), load_str(MINIMAL, Format::Toml).unwrap()] {
        let text = s.to_toml_string();
        let back = load_str(&text, Format::Toml).unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert_eq!(back, Scenario { altitudes_assigned: false, ..s });
    }
}

#[test]
fn toml_round_trip_of_awkward_names_and_numbers() {
    let mut s = valid();
    s.name = "a \"quoted\" \\ name\twith\u{1} control\nand newline, ünïcödé".into();
    s.uavs[0].heading = 1e-300;
    s.uavs[1].heading = -PI;
    s.uavs[2].speed = 1e-7;
    s.threats[0].position = Vec2::new(1234.5678901234567, 1e-5);
    s.weights.alpha = 0.0;
    let text = s.to_toml_string();
    assert_eq!(load_str(&text, Format::Toml).unwrap_or_else(|e| panic!("{e}\n{text}")), s);
}

proptest! {
    #![proptest_config(Config { cases: 128, rng_seed: RngSeed::Fixed(7), failure_persistence: None, ..Config::default() })]

    /// Arbitrary finite values survive both round trips bit for bit.
    #[test]
    fn round_trips_keep_every_bit(
        heading in -PI..=PI,
        x in 0.0f64..8000.0,
        y in 0.0f64..6000.0,
        speed in 1e-3f64..1e3,
        time in 0.0f64..1e4,
    ) {
        let mut s = valid();
        s.uavs[0].heading = heading;
        s.uavs[1].speed = speed;
        s.threats[2].position = Vec2::new(x, y);
        s.popups[0].time = Some(time);
        let back = load_str(&s.to_toml_string(), Format::Toml).unwrap();
        prop_assert_eq!(&back, &s);
        let back = load_str(&serde_json::to_string(&s).unwrap(), Format::Json).unwrap();
        prop_assert_eq!(&back, &s);
    }
}

// ---------------------------------------------------------------------------------------------
// Fuzzing: the loader returns Ok or Err, never panics.

fn fuzz_config(seed: u64, cases: u32) -> Config {
    Config { cases, rng_seed: RngSeed::Fixed(seed), failure_persistence: None, ..Config::default() }
}

fn load_both(text: &str) {
    let _ = load_str(text, Format::Toml);
    let _ = load_str(text, Format::Json);
}

#[derive(Clone, Debug)]
enum Mutation {
    SetByte(usize, u8),
    InsertByte(usize, u8),
    DeleteByte(usize),
    DeleteLine(usize),
    DuplicateLine(usize),
    SwapLines(usize, usize),
    Truncate(usize),
    ReplaceNumber(usize, &'static str),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let special = prop::sample::select(vec![
        "nan", "-inf", "inf", "-0.0", "0", "-1", "1e309", "99999999999999999999", "\"x\"", "[]", "[1.0]",
        "{}", "true", "1979-05-27", "-9223372036854775808", "[nan, nan]", "[1.0, 2.0, 3.0]",
    ]);
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Mutation::SetByte(i, b)),
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Mutation::InsertByte(i, b)),
        any::<usize>().prop_map(Mutation::DeleteByte),
        any::<usize>().prop_map(Mutation::DeleteLine),
        any::<usize>().prop_map(Mutation::DuplicateLine),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Mutation::SwapLines(a, b)),
        any::<usize>().prop_map(Mutation::Truncate),
        (any::<usize>(), special).prop_map(|(i, s)| Mutation::ReplaceNumber(i, s)),
    ]
}

fn apply(text: &[u8], m: &Mutation) -> Vec<u8> {
    let mut b = text.to_vec();
    let n = b.len().max(1);
    let mut lines: Vec<Vec<u8>> = text.split(|&c| c == b'\n').map(<[u8]>::to_vec).collect();
    let nl = lines.len().max(1);
    let join = |lines: &[Vec<u8>]| lines.join(&b'\n');
    match *m {
        Mutation::SetByte(i, v) => {
            if !b.is_empty() {
                b[i % n] = v;
            }
            b
        }
        Mutation::InsertByte(i, v) => {
            b.insert(i % (b.len() + 1), v);
            b
        }
        Mutation::DeleteByte(i) => {
            if !b.is_empty() {
                b.remove(i % n);
            }
            b
        }
        Mutation::DeleteLine(i) => {
            lines.remove(i % nl);
            join(&lines)
        }
        Mutation::DuplicateLine(i) => {
            let l = lines[i % nl].clone();
            lines.insert(i % nl, l);
            join(&lines)
        }
        Mutation::SwapLines(i, j) => {
            lines.swap(i % nl, j % nl);
            join(&lines)
        }
        Mutation::Truncate(i) => {
            b.truncate(i % (b.len() + 1));
            b
        }
        Mutation::ReplaceNumber(i, s) => {
            // Replace the value of the i-th `key = value` line.
            let kv: Vec<usize> = (0..lines.len()).filter(|&k| lines[k].contains(&b'=')).collect();
            if let Some(&k) = kv.get(i % kv.len().max(1)) {
                let eq = lines[k].iter().position(|&c| c == b'=').unwrap_or(0);
                lines[k].truncate(eq + 1);
                lines[k].extend_from_slice(b" ");
                lines[k].extend_from_slice(s.as_bytes());
            }
            join(&lines)
        }
    }
}

proptest! {
    #![proptest_config(fuzz_config(1, 2048))]

    #[test]
    fn never_panics_on_random_bytes(bytes in prop::collection::vec(any::<u8>(), 0..512)) {
        load_both(&String::from_utf8_lossy(&bytes));
    }

    #[test]
    fn never_panics_on_random_ascii(text in "[ -~\n\\[\\]=\"]{0,400}") {
        load_both(&text);
    }
}

proptest! {
    #![proptest_config(fuzz_config(2, 4096))]

    #[test]
    fn never_panics_on_mutated_toml(ms in prop::collection::vec(mutation(), 1..6)) {
        let mut b = VALID.as_bytes().to_vec();
        for m in &ms {
            b = apply(&b, m);
        }
        let text = String::from_utf8_lossy(&b);
        if let Err(e) = load_str(&text, Format::Toml) {
            // A TOML refusal always knows its line, and the line exists.
            let line = e.line.expect("TOML errors carry a line");
            prop_assert!(line >= 1 && line <= text.lines().count().max(1) + 1, "{}", e);
        }
    }
}

proptest! {
    #![proptest_config(fuzz_config(3, 2048))]

    #[test]
    fn never_panics_on_mutated_json(ms in prop::collection::vec(mutation(), 1..6)) {
        let json = serde_json::to_string_pretty(&valid()).unwrap();
        let mut b = json.into_bytes();
        for m in &ms {
            b = apply(&b, m);
        }
        let _ = load_str(&String::from_utf8_lossy(&b), Format::Json);
    }
}

// ---------------------------------------------------------------------------------------------
// Shipped examples.

#[test]
fn every_shipped_scenario_loads() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if matches!(path.extension().and_then(|e| e.to_str()), Some("toml" | "json")) {
            let s = load_file(&path).unwrap_or_else(|e| panic!("{e}"));
            let back = load_str(&s.to_toml_string(), Format::Toml).unwrap();
            assert_eq!(back, Scenario { altitudes_assigned: false, ..s });
            n += 1;
        }
    }
    assert!(n >= 2, "scenarios/ holds the examples");
}

#[test]
fn validate_on_an_empty_raw_scenario_refuses_cleanly() {
    let e = Scenario::validate(uavcoop::scenario::RawScenario::default()).unwrap_err();
    assert_eq!(e.field.as_deref(), Some("uav"));
    assert_eq!(e.line, None);
}

#[test]
fn json_accepts_nulls_and_degrees() {
    let text = r#"{"uav": [{"id": "U", "position": [1, 2], "heading_deg": 180, "speed": 3, "min_turn_radius": 4,
                  "altitude": null, "sensor_range": null}],
                 "target": [{"id": "T", "position": [5, 6]}],
                 "popup": [{"position": [7, 8], "time": null, "strength": null}],
                 "weights": null}"#;
    let s = load_str(text, Format::Json).unwrap();
    assert_eq!(s.uavs[0].heading, PI);
    assert_eq!(s.popups[0].time, None);
    assert_eq!(s.popups[0].strength, 1.0);
    assert!(s.altitudes_assigned);
}

// ---------------------------------------------------------------------------------------------
// Issue 14: ranges, angles, one id namespace, JSON positions, hints.

#[test]
fn coordinates_outside_the_supported_range_are_refused_with_short_numbers() {
    let e = refuse("position = [5000.0, 1500.0]", "position = [5e299, 1500.0]", "threat[2].position");
    assert_eq!(
        e.message,
        "threat[2].position = [5e299, 1500]: coordinates must be 0 or of magnitude between 1e-30 and 1000000000 (m)"
    );
    let e = refuse("position = [5000.0, 1500.0]", "position = [1e-50, 1500.0]", "threat[2].position");
    assert!(e.message.contains("[1e-50, 1500]"), "{e}");
    let e = toml_err(&with("max = [8000.0, 6000.0]", "max = [2e9, 6000.0]"));
    assert_eq!(e.field.as_deref(), Some("region.max"), "{e}");
    // The bounds themselves are accepted.
    let s = load_str(&with("max = [8000.0, 6000.0]", "max = [1e9, 6000.0]"), Format::Toml).unwrap();
    assert_eq!(s.region.max.x, uavcoop::scenario::MAX_COORDINATE);
}

#[test]
fn headings_are_reduced_at_validation() {
    let deg = |d: &str| load_str(&with("heading_deg = 90.0", &format!("heading_deg = {d}")), Format::Toml).unwrap().uavs[0].heading;
    assert_eq!(deg("1e20"), (-80f64).to_radians(), "1e20 mod 360 = 280");
    assert_eq!(deg("-1e300"), deg(&format!("{}", -1e300f64 % 360.0)));
    assert_eq!(deg("540"), PI);
    assert_eq!(deg("-180"), PI);
    let rad = |r: &str| load_str(&with("heading = 0.25", &format!("heading = {r}")), Format::Toml).unwrap().uavs[1].heading;
    assert!((rad("7.0") - (7.0 - 2.0 * PI)).abs() < 1e-15);
    assert!((-PI..=PI).contains(&rad("-999999.5")));
    let e = refuse("heading = 0.25", "heading = 1e16", "uav[1].heading");
    assert!(e.message.contains("1e16") && e.message.contains("heading_deg"), "{e}");
    // What is echoed is what is used: the reduced value.
    let s = load_str(&with("heading_deg = 90.0", "heading_deg = 450.0"), Format::Toml).unwrap();
    assert_eq!(serde_json::to_value(&s).unwrap()["uav"][0]["heading"], serde_json::json!(90f64.to_radians()));
}

#[test]
fn uav_and_target_ids_share_one_namespace() {
    let first_uav = valid().uavs[0].id.clone();
    let e = refuse("id = \"TA2\"", &format!("id = \"{first_uav}\""), "target[1].id");
    assert!(e.message.contains("uav[0]") && e.message.contains("namespace"), "{e}");
}

#[test]
fn json_errors_carry_path_line_and_column() {
    let v = serde_json::to_value(valid()).unwrap();
    let text = serde_json::to_string_pretty(&v).unwrap();
    let speed = text.find("\"speed\": 32.0").expect("uav[2].speed in the pretty JSON");
    let line = 1 + text[..speed].matches('\n').count();
    let column = speed - text[..speed].rfind('\n').map_or(0, |i| i + 1) + 1;
    for (new, why) in [("1e400", "number out of range"), ("\"32\"", "invalid type"), ("NaN", "expected value")] {
        let e = load_str(&text.replacen("\"speed\": 32.0", &format!("\"speed\": {new}"), 1), Format::Json).unwrap_err();
        assert_eq!(e.field.as_deref(), Some("uav[2].speed"), "{e}");
        assert!(e.message.starts_with("uav[2].speed: ") && e.message.contains(why), "{e}");
        assert_eq!(e.line, Some(line), "{e}");
        assert!(e.column.is_some_and(|c| c > column), "{e}");
    }
    let e = load_str(&text.replacen("\"speed\": 32.0", "\"speed\": 32.0, \"speed\": 3.0", 1), Format::Json).unwrap_err();
    assert!(e.message.contains("duplicate field") && e.field.as_deref() == Some("uav[2]"), "{e}");
    assert_eq!(e.line, Some(line), "{e}");
    // Validation refusals point at the key.
    let e = load_str(&text.replacen("\"speed\": 32.0", "\"speed\": -3.0", 1), Format::Json).unwrap_err();
    assert_eq!((e.line, e.column), (Some(line), Some(column)), "{e}");
    assert_eq!(e.to_string(), format!("line {line}, column {column}: uav[2].speed = -3: must be > 0 (m/s)"));
}

#[test]
fn single_bracket_array_tables_get_a_hint() {
    for n in [1, 2] {
        let e = toml_err(&VALID.replacen("[[uav]]", "[uav]", n));
        assert!(e.message.contains("opens `[uav]`") && e.message.contains("`[[uav]]`"), "{e}");
    }
    let e = toml_err(&VALID.replacen("[[target]]", "[target]", 1));
    assert!(e.message.contains("`[[target]]`"), "{e}");
    // No hint where there is no such slip.
    assert!(!toml_err(&with("speed = 31.0", "speed = 31.0.0")).message.contains("hint"));
}
