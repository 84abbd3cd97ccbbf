//! The seeded scenario generator: reproducible, valid (survives the file round trip), scalable.

use uavcoop::generate::{GenerateError, GenerateParams, generate};
use uavcoop::geom::Vec2;
use uavcoop::scenario::{Format, Scenario, load_str};

fn params(seed: u64) -> GenerateParams {
    GenerateParams { seed, popups: 5, clusters: 3, ..GenerateParams::default() }
}

#[test]
fn same_seed_same_scenario() {
    assert_eq!(generate(&params(42)).unwrap(), generate(&params(42)).unwrap());
}

#[test]
fn different_seeds_differ() {
    let a = generate(&params(1)).unwrap();
    let b = generate(&params(2)).unwrap();
    assert_ne!(a.threats, b.threats);
    assert_ne!(a.uavs, b.uavs);
}

/// A pinned value: the generator must give the same numbers on every platform and release
/// (ChaCha8 + our own scaling). Update only on a deliberate change of the layout.
#[test]
fn output_is_pinned() {
    let s = generate(&GenerateParams::default()).unwrap();
    let first = (s.uavs[0].position, s.uavs[0].heading, s.uavs[0].speed, s.threats[0].position);
    let text = format!("{first:?}");
    assert_eq!(text, PINNED, "generator output changed: {text}");
}
const PINNED: &str = "(Vec2 { x: 613.8, y: 719.3 }, 0.1036, 25.6, Vec2 { x: 3447.3, y: 319.6 })";

#[test]
fn generated_scenarios_load_back_equal() {
    for seed in 0..8 {
        let s = generate(&params(seed)).unwrap();
        let text = s.to_toml_string();
        let back = load_str(&text, Format::Toml).unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert_eq!(back, s);
        let json = serde_json::to_string(&s).unwrap();
        assert_eq!(load_str(&json, Format::Json).unwrap(), s);
    }
}

fn check_layout(s: &Scenario) {
    let (w, h) = (s.region.max.x, s.region.max.y);
    for u in &s.uavs {
        assert!(u.position.x >= 0.02 * w && u.position.x <= 0.10 * w, "{u:?}");
        assert!(u.heading.abs() <= 0.26);
        assert!((25.0..=35.0).contains(&u.speed));
        assert_eq!(u.min_turn_radius, 100.0);
        assert_eq!(u.sensor_range, 800.0);
    }
    for t in &s.targets {
        assert!(t.position.x >= 0.90 * w && t.position.x <= 0.98 * w);
    }
    for t in &s.threats {
        assert!(t.position.x >= 0.15 * w && t.position.x <= 0.85 * w);
        assert!(t.position.y >= 0.0 && t.position.y <= h);
    }
    let timed = s.popups.iter().filter(|p| p.time.is_some()).count();
    assert_eq!(timed, s.popups.len().div_ceil(2));
    let mut alts: Vec<f64> = s.uavs.iter().map(|u| u.altitude).collect();
    alts.dedup();
    assert_eq!(alts.len(), s.uavs.len());
}

#[test]
fn layout_follows_the_paper() {
    let s = generate(&params(3)).unwrap();
    check_layout(&s);
    assert_eq!((s.weights.alpha, s.weights.beta), (0.5, 0.5));
    let spacing = (8000.0f64 * 6000.0 / 40.0).sqrt();
    assert!((s.planner.safe_distance - 0.15 * spacing).abs() <= 0.05);
    assert!((s.planner.no_fly_radius - 0.25 * spacing).abs() <= 0.05);
}

#[test]
fn scales_to_a_hundred_thousand_threats() {
    let p = GenerateParams { uavs: 100, targets: 10, threats: 100_000, popups: 10, seed: 9, ..GenerateParams::default() };
    let s = generate(&p).unwrap();
    assert_eq!((s.uavs.len(), s.targets.len(), s.threats.len(), s.popups.len()), (100, 10, 100_000, 10));
    check_layout(&s);
    // Valid: the validator accepts it unchanged (checked through JSON, the faster parser).
    let json = serde_json::to_string(&s).unwrap();
    assert_eq!(load_str(&json, Format::Json).unwrap(), s);
}

#[test]
fn zero_threats_and_odd_sizes_are_valid() {
    let p = GenerateParams { threats: 0, popups: 0, size: Vec2::new(123.4, 0.5), ..GenerateParams::default() };
    let s = generate(&p).unwrap();
    assert_eq!(s.planner.safe_distance, 0.0);
    let back = load_str(&s.to_toml_string(), Format::Toml).unwrap();
    assert_eq!(back, s);
}

#[test]
fn refuses_bad_parameters() {
    let p = GenerateParams::default();
    assert_eq!(generate(&GenerateParams { uavs: 0, ..p.clone() }), Err(GenerateError::NoUavs));
    assert_eq!(generate(&GenerateParams { targets: 0, ..p.clone() }), Err(GenerateError::NoTargets));
    let e = generate(&GenerateParams { size: Vec2::new(0.0, 1.0), ..p.clone() }).unwrap_err();
    assert!(e.to_string().contains("size = [0, 1]"), "{e}");
    assert!(generate(&GenerateParams { size: Vec2::new(f64::NAN, 1.0), ..p.clone() }).is_err());
    assert!(generate(&GenerateParams { clustered: 1.5, ..p }).is_err());
    assert_eq!(GenerateError::NoUavs.to_string(), "uavs = 0: a scenario needs at least one UAV");
}
