//! Scenario generation and loading at scale (`cargo bench --bench scenario`).

use uavcoop::generate::{GenerateParams, generate};
use uavcoop::scenario::{Format, load_str};

fn main() {
    divan::main();
}

fn params(threats: usize) -> GenerateParams {
    GenerateParams { uavs: 100, targets: 10, threats, popups: 10, seed: 1, ..GenerateParams::default() }
}

/// Generate 100 UAVs, 10 targets and `threats` threats.
#[divan::bench(args = [1_000, 100_000])]
fn generate_scenario(threats: usize) -> uavcoop::scenario::Scenario {
    generate(divan::black_box(&params(threats))).unwrap()
}

/// Parse and validate the TOML file of a generated scenario.
#[divan::bench(args = [1_000, 100_000], sample_count = 10)]
fn load_toml(bencher: divan::Bencher, threats: usize) {
    let text = generate(&params(threats)).unwrap().to_toml_string();
    bencher.bench(|| load_str(divan::black_box(&text), Format::Toml).unwrap());
}

/// Parse and validate the JSON form (plan.json's `scenario` section) of a generated scenario.
#[divan::bench(args = [1_000, 100_000], sample_count = 10)]
fn load_json(bencher: divan::Bencher, threats: usize) {
    let text = serde_json::to_string(&generate(&params(threats)).unwrap()).unwrap();
    bencher.bench(|| load_str(divan::black_box(&text), Format::Json).unwrap());
}

/// Write a generated scenario as TOML.
#[divan::bench(args = [100_000], sample_count = 10)]
fn to_toml(bencher: divan::Bencher, threats: usize) {
    let s = generate(&params(threats)).unwrap();
    bencher.bench(|| divan::black_box(&s).to_toml_string());
}
