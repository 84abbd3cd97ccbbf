//! Attrition and batches (issue 12): the model's frequencies, exact loss budgets, runs resumed
//! from the baseline against runs from scratch, determinism across thread counts and shards,
//! and the command line.

use assert_cmd::Command;
use std::path::Path;
use uavcoop::batch::{Batch, BatchSpec, Policy, RunRecord, Sweep, run_seed};
use uavcoop::scenario::{Format, Scenario, load_str};
use uavcoop::sim::attrition::Draws;
use uavcoop::sim::{EventKind, SimOptions, UavFate, simulate};

/// One UAV flying east past one unit threat to one target.
const ONE: &str = r#"
name = "one-pass"
[region]
min = [0.0, 0.0]
max = [4000.0, 2000.0]
[[uav]]
id = "U1"
position = [200.0, 1000.0]
speed = 30.0
min_turn_radius = 100.0
[[target]]
id = "T1"
position = [3800.0, 1000.0]
[[threat]]
position = [2000.0, 1500.0]
"#;

fn one(attrition: &str) -> Scenario {
    load_str(&format!("{ONE}{attrition}"), Format::Toml).unwrap()
}

fn paper() -> Scenario {
    load_str(include_str!("../scenarios/paper.toml"), Format::Toml).unwrap()
}

fn spec(runs: u64, policies: &[Policy], sweeps: &[&str]) -> BatchSpec {
    BatchSpec { runs, seed: 7, policies: policies.to_vec(), sweeps: sweeps.iter().map(|w| w.parse::<Sweep>().unwrap()).collect() }
}

/// `|freq − p|` within 4 binomial standard deviations (the seeds are fixed: this is a check of
/// the model, not a flaky test).
fn assert_binomial(hits: usize, n: usize, p: f64, what: &str) {
    let freq = hits as f64 / n as f64;
    let sd = (p * (1.0 - p) / n as f64).sqrt();
    assert!((freq - p).abs() <= 4.0 * sd, "{what}: frequency {freq} vs probability {p} (sd {sd})");
}

#[test]
fn survival_frequency_is_exp_of_minus_kappa_exposure() {
    let s = one("");
    let x = simulate(&s, &SimOptions::default()).unwrap().summary.exposure[0];
    assert!(x > 0.0 && x.is_finite());
    let p_survive: f64 = 0.7;
    let kappa = -p_survive.ln() / x;
    let n = 4000;
    let b = Batch::new(&s, spec(n, &[Policy::Eq3], &[&format!("kappa={kappa}")])).unwrap();
    let records = b.run_range(0..b.len()).unwrap();
    let survived = records.iter().filter(|r| r.uavs_lost == 0).count();
    assert_binomial(survived, n as usize, p_survive, "survival");
    // A lost UAV never strikes: success is survival here.
    assert!(records.iter().all(|r| r.success == (r.uavs_lost == 0)));
}

#[test]
fn kill_frequency_is_p_kill() {
    let s = one("[attrition]\nkappa = 0.0\np_kill = 0.3\nseed = 1\n");
    let n = 4000;
    let b = Batch::new(&s, spec(n, &[Policy::Eq3], &[])).unwrap();
    let records = b.run_range(0..b.len()).unwrap();
    let destroyed = records.iter().filter(|r| r.targets_destroyed == 1).count();
    assert_binomial(destroyed, n as usize, 0.3, "p_kill");
    assert!(records.iter().all(|r| r.uavs_lost == 0));
}

#[test]
fn a_loss_happens_where_the_exposure_reaches_the_drawn_budget() {
    let x = simulate(&one(""), &SimOptions::default()).unwrap().summary.exposure[0];
    // A kappa and seed under which U1 is lost on the way (budget below its full exposure).
    let kappa = 5.0 / x;
    let seed = (0..100u64)
        .find(|&seed| {
            let a = uavcoop::scenario::Attrition { kappa, p_kill: 1.0, seed };
            Draws::new(&a, seed, 1).budget[0] < 0.9 * x
        })
        .unwrap();
    let s = one(&format!("[attrition]\nkappa = {kappa:?}\nseed = {seed}\n"));
    let r = simulate(&s, &SimOptions::default()).unwrap();
    let budget = Draws::new(&s.attrition.unwrap(), seed, 1).budget[0];
    assert_eq!(r.summary.fate[0], UavFate::Lost);
    let got = r.summary.exposure[0];
    assert!(((got - budget) / budget).abs() < 1e-5, "exposure at loss {got} vs budget {budget}");
    let loss = r.events.iter().find(|e| matches!(e.kind, EventKind::Loss { .. })).expect("a loss event");
    // The track ends at the loss, at the position recorded.
    let last = r.tracks[0].last().unwrap();
    assert_eq!(last.t, loss.t);
    if let EventKind::Loss { position, .. } = loss.kind {
        assert!((last.pose.position - position).norm() < 1e-9);
    }
    let json = String::from_utf8(uavcoop::export::sim::sim_json(&r)).unwrap();
    assert!(json.contains("\"kind\": \"loss\"") && json.contains("\"attrition\": {"));
    assert!(json.contains("\"lost\""));
    // Without the table there is no attrition echo, no hit field, no loss.
    let plain = String::from_utf8(uavcoop::export::sim::sim_json(&simulate(&one(""), &SimOptions::default()).unwrap())).unwrap();
    assert!(!plain.contains("attrition") && !plain.contains("\"hit\"") && !plain.contains("\"loss\""));
}

#[test]
fn runs_resumed_from_the_baseline_equal_runs_from_scratch() {
    // The paper mission with losses that matter, every policy: each batch run against
    // `simulate` of the scenario with that run's seed.
    let kappa = 1.5e8;
    let mut s = paper();
    s.attrition = Some(uavcoop::scenario::Attrition { kappa, p_kill: 0.8, seed: 0 });
    let runs = 6;
    let b = Batch::new(&s, spec(runs, &Policy::ALL, &[])).unwrap();
    let records = b.run_range(0..b.len()).unwrap();
    let mut deviated = 0;
    for r in &records {
        assert_eq!(r.seed, run_seed(7, 0, r.policy, r.run));
        let mut one = s.clone();
        one.attrition = Some(uavcoop::scenario::Attrition { seed: r.seed, ..s.attrition.unwrap() });
        let sim = simulate(&one, &SimOptions { policy: r.policy, ..SimOptions::default() }).unwrap();
        let sm = &sim.summary;
        assert_eq!(r.end_time.to_bits(), sm.end_time.to_bits(), "{r:?}");
        assert_eq!(r.exposure_total.to_bits(), sm.exposure.iter().sum::<f64>().to_bits(), "{r:?}");
        assert_eq!(r.uavs_lost as usize, sm.fate.iter().filter(|&&f| f == UavFate::Lost).count());
        assert_eq!(r.targets_destroyed as usize, sm.destroyed.iter().filter(|d| d.is_some()).count());
        deviated += usize::from(r.uavs_lost > 0 || !r.success);
    }
    assert!(deviated > 0, "the test must see losses");
}

#[test]
fn results_do_not_depend_on_threads_or_chunks() {
    let mut s = paper();
    s.attrition = Some(uavcoop::scenario::Attrition { kappa: 2.5e8, p_kill: 0.9, seed: 0 });
    let b = Batch::new(&s, spec(20, &[Policy::Eq3, Policy::Spread], &["alpha=0.3:0.7:0.2"])).unwrap();
    let pool = |n| rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap();
    let one: Vec<RunRecord> = pool(1).install(|| b.run_range(0..b.len()).unwrap());
    let two: Vec<RunRecord> = pool(2).install(|| b.run_range(0..b.len()).unwrap());
    assert_eq!(one, two);
    let mut chunks = Vec::new();
    let mut at = 0;
    for size in [1, 7, 50, 3] {
        chunks.extend(b.run_range(at..(at + size).min(b.len())).unwrap());
        at = (at + size).min(b.len());
    }
    chunks.extend(b.run_range(at..b.len()).unwrap());
    assert_eq!(chunks, one);
    assert_eq!(b.run(17).unwrap(), one[17]);
}

fn uavcoop() -> Command {
    Command::cargo_bin("uavcoop").unwrap()
}

fn read_dir(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (e.file_name().to_string_lossy().into_owned(), std::fs::read(e.path()).unwrap())
        })
        .collect();
    v.sort();
    v
}

#[test]
fn shards_merge_to_the_bytes_of_one_run_and_bad_sweeps_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let scen = dir.path().join("paper.toml");
    std::fs::write(&scen, format!("{}\n[attrition]\nkappa = 2.5e8\np_kill = 0.9\n", include_str!("../scenarios/paper.toml")))
        .unwrap();
    let args = ["--runs", "8", "--seed", "3", "--policy", "eq3,nearest", "--sweep", "alpha=0.2:0.8:0.3", "--sweep", "kappa=1e8:3e8:2e8"];
    let whole = dir.path().join("whole");
    uavcoop().arg("batch").arg(&scen).args(args).arg("--out").arg(&whole).arg("--quiet").assert().success();
    let mut shard_dirs = Vec::new();
    for i in 1..=3 {
        let d = dir.path().join(format!("shard{i}"));
        uavcoop()
            .arg("batch")
            .arg(&scen)
            .args(args)
            .args(["--shard", &format!("{i}/3")])
            .env("RAYON_NUM_THREADS", if i == 2 { "1" } else { "2" })
            .arg("--out")
            .arg(&d)
            .arg("--quiet")
            .assert()
            .success();
        shard_dirs.push(d);
    }
    let merged = dir.path().join("merged");
    uavcoop().arg("batch-merge").arg("--out").arg(&merged).args(shard_dirs.iter().rev()).arg("--quiet").assert().success();
    let (w, m) = (read_dir(&whole), read_dir(&merged));
    let names: Vec<&str> = w.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["batch.json", "heatmap-eq3.svg", "heatmap-nearest.svg", "runs.csv", "summary.csv"]);
    assert_eq!(w, m, "batch-merge of 3 shards writes the bytes of one run");
    let runs = String::from_utf8(w[3].1.clone()).unwrap();
    assert!(runs.starts_with("point,policy,run,seed,alpha,kappa,targets_destroyed,success,end_time,uavs_lost,exposure_total\n"));
    assert_eq!(runs.lines().count(), 1 + 3 * 2 * 2 * 8);
    // One thread gives the same bytes.
    let single = dir.path().join("single");
    uavcoop().arg("batch").arg(&scen).args(args).env("RAYON_NUM_THREADS", "1").arg("--out").arg(&single).arg("--quiet").assert().success();
    assert_eq!(read_dir(&single), w);
    // A missing shard is refused.
    uavcoop().arg("batch-merge").arg("--out").arg(dir.path().join("m2")).args(&shard_dirs[..2]).assert().code(2);

    for bad in ["alpha=1:0:0.1", "alpha=0:1:0", "foo=0:1:0.1", "alpha=NaN:1:0.1", "alpha=0:1:1e-9", "kappa=-1"] {
        let out = dir.path().join("bad");
        let a = uavcoop().arg("batch").arg(&scen).args(["--runs", "2", "--sweep", bad]).arg("--out").arg(&out).assert().code(2);
        let err = String::from_utf8(a.get_output().stderr.clone()).unwrap();
        assert!(err.contains(&format!("--sweep \"{bad}\"")), "{bad}: {err}");
        assert!(!out.exists(), "a refused batch writes nothing");
    }
    uavcoop().arg("batch").arg(&scen).args(["--runs", "2", "--policy", "eq4"]).arg("--out").arg(dir.path().join("b2")).assert().code(2);
    uavcoop().arg("batch").arg(&scen).args(["--runs", "2", "--shard", "4/3"]).arg("--out").arg(dir.path().join("b3")).assert().code(2);
}

#[test]
fn attrition_fields_are_validated_with_field_and_line() {
    for (table, field, says) in [
        ("[attrition]\nkappa = -1.0\n", "attrition.kappa", "must be >= 0"),
        ("[attrition]\nkappa = nan\n", "attrition.kappa", "finite"),
        ("[attrition]\nkappa = 1.0\np_kill = 1.5\n", "attrition.p_kill", "probability in [0, 1]"),
        ("[attrition]\nkappa = 1.0\nseed = -3\n", "attrition.seed", "integer >= 0"),
        ("[attrition]\np_kill = 0.5\n", "attrition.kappa", "missing"),
        ("[attrition]\nkappa = 1.0\nkapa = 2.0\n", "attrition", "unknown field"),
    ] {
        let e = load_str(&format!("{ONE}{table}"), Format::Toml).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains(field) && msg.contains(says), "{table}: {msg}");
        assert!(e.line.is_some_and(|l| l >= 16), "{table}: line {:?}", e.line);
    }
    let s = one("[attrition]\nkappa = 3.0\n");
    assert_eq!(s.attrition, Some(uavcoop::scenario::Attrition { kappa: 3.0, p_kill: 1.0, seed: 0 }));
    // Echoed and read back, TOML and JSON.
    let back = load_str(&s.to_toml_string(), Format::Toml).unwrap();
    assert_eq!(back.attrition, s.attrition);
    let json = String::from_utf8(uavcoop::export::json::to_bytes(&s)).unwrap();
    assert_eq!(load_str(&json, Format::Json).unwrap().attrition, s.attrition);
}

#[test]
fn runs_taking_the_baselines_integrals_equal_runs_from_scratch() {
    // A generated mission whose replans after losses repeat pieces of the baseline's flights:
    // runs take those integrals from the baseline (counted) and still equal `simulate`.
    let p = uavcoop::generate::GenerateParams { seed: 3, threats: 400, uavs: 8, targets: 3, ..Default::default() };
    let mut s = uavcoop::generate::generate(&p).unwrap();
    s.simulation.reassign = uavcoop::scenario::Reassign::All;
    let lossless = simulate(&s, &SimOptions::default()).unwrap();
    let mut exposures = lossless.summary.exposure.clone();
    exposures.sort_by(f64::total_cmp);
    // About half the UAVs lost: survival exp(−kappa · exposure) of the median flight is 1/2.
    let kappa = std::f64::consts::LN_2 / exposures[exposures.len() / 2];
    s.attrition = Some(uavcoop::scenario::Attrition { kappa, p_kill: 1.0, seed: 0 });
    let b = Batch::new(&s, spec(8, &[Policy::Eq3], &[])).unwrap();
    let records = b.run_range(0..b.len()).unwrap();
    assert!(b.integrals_taken() > 0, "no run took an integral from the baseline");
    let mut lost = 0;
    for r in &records {
        let mut one = s.clone();
        one.attrition = Some(uavcoop::scenario::Attrition { seed: r.seed, ..s.attrition.unwrap() });
        let sm = simulate(&one, &SimOptions::default()).unwrap().summary;
        assert_eq!(r.end_time.to_bits(), sm.end_time.to_bits(), "{r:?}");
        assert_eq!(r.exposure_total.to_bits(), sm.exposure.iter().sum::<f64>().to_bits(), "{r:?}");
        assert_eq!(r.uavs_lost as usize, sm.fate.iter().filter(|&&f| f == UavFate::Lost).count());
        lost += r.uavs_lost;
    }
    assert!(lost > 0, "the test must see losses");
}
