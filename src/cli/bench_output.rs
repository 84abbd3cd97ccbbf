//! `bench output`: the whole `plan` command's work on a generated mission: planning against
//! rendering plan.json and the figures and writing them, as wall and CPU time.

use std::time::Instant;
use uavcoop::assignment::Solver;
use uavcoop::decide::plan_mission_with;
use uavcoop::export::svg::FigureOptions;
use uavcoop::sim::bench::process_cpu_seconds;

/// Plan a generated mission of `threats` threats, `uavs` UAVs, `targets` targets (pattern table
/// off, as `plan --pattern-budget 0`), render its files and write them to a temporary
/// directory, `runs` times; print the median of each stage and the ratio of the whole to the
/// planning (`timings.total`).
pub fn output(threats: usize, uavs: usize, targets: usize, runs: usize, seed: u64) -> anyhow::Result<()> {
    let s = super::bench::scenario(threats, uavs, targets, seed)?;
    let dir = tempfile::tempdir()?;
    let opts = super::plan_options(Solver::Exact, 0.0);
    let figures = FigureOptions::default();
    // (planning wall, its CPU, rendering wall, writing wall, the rest's CPU, bytes, rendering and
    // writing overlapped as `plan` does)
    let mut rows: Vec<[f64; 7]> = Vec::new();
    for _ in 0..runs.max(1) {
        let cpu0 = process_cpu_seconds().unwrap_or(0.0);
        let plan = plan_mission_with(&s, &opts)?;
        let cpu1 = process_cpu_seconds().unwrap_or(0.0);
        let clock = Instant::now();
        let files = super::plan_files(&plan, &figures);
        let render = clock.elapsed().as_secs_f64();
        let clock = Instant::now();
        uavcoop::export::write_all(dir.path(), &files)?;
        let write = clock.elapsed().as_secs_f64();
        let cpu2 = process_cpu_seconds().unwrap_or(0.0);
        // As `plan` does it: each file staged as soon as it is made.
        let clock = Instant::now();
        let staging = uavcoop::export::Staging::new(dir.path())?;
        super::stage_plan_files(&plan, &figures, &staging)?;
        staging.commit()?;
        let overlapped = clock.elapsed().as_secs_f64();
        let bytes: usize = files.iter().map(|(_, b)| b.len()).sum();
        rows.push([plan.timings.total, cpu1 - cpu0, render, write, cpu2 - cpu1, bytes as f64, overlapped]);
    }
    let med = |k: usize| {
        let mut v: Vec<f64> = rows.iter().map(|r| r[k]).collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (plan, plan_cpu, render, write, out_cpu, bytes, overlapped) = (med(0), med(1), med(2), med(3), med(4), med(5), med(6));
    println!(
        "output: {threats} threats, {uavs} UAVs, {targets} targets, {} threads, {} runs (median), {:.1} MB written",
        rayon::current_num_threads(),
        rows.len(),
        bytes / 1e6
    );
    println!("  planning (timings.total) {:>9.1} ms   cpu {:>9.1} ms", 1e3 * plan, 1e3 * plan_cpu);
    println!("  rendering files          {:>9.1} ms", 1e3 * render);
    println!("  writing files            {:>9.1} ms   cpu (rendering + writing) {:>9.1} ms", 1e3 * write, 1e3 * out_cpu);
    println!("  both overlapped (as plan)  {:>9.1} ms   whole / planning: {:.2}", 1e3 * overlapped, (plan + overlapped) / plan);
    println!(
        "  whole / planning: {:.2} (wall), {:.2} (cpu)",
        (plan + render + write) / plan,
        (plan_cpu + out_cpu) / plan_cpu.max(f64::MIN_POSITIVE)
    );
    process(&s, dir.path(), runs)
}

/// The `uavcoop plan` process itself (this executable, `--pattern-budget 0`) on scenario `s`,
/// `runs` times, as it is and with `--sync`: its wall time from spawn to exit against the
/// `timings.total` its plan.json reports (medians).
fn process(s: &uavcoop::scenario::Scenario, dir: &std::path::Path, runs: usize) -> anyhow::Result<()> {
    let scenario = dir.join("scenario.toml");
    std::fs::write(&scenario, s.to_toml_string())?;
    let out = dir.join("process");
    let exe = std::env::current_exe()?;
    let med = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let mut rows = Vec::new();
    for sync in [false, true] {
        let (mut wall, mut total) = (Vec::new(), Vec::new());
        for _ in 0..runs.max(1) {
            let clock = Instant::now();
            let status = std::process::Command::new(&exe)
                .arg("plan")
                .arg(&scenario)
                .arg("--out")
                .arg(&out)
                .args(["--pattern-budget", "0", "--quiet"])
                .args(sync.then_some("--sync"))
                .status()?;
            wall.push(clock.elapsed().as_secs_f64());
            anyhow::ensure!(status.success(), "uavcoop plan failed: {status}");
            let doc: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("plan.json"))?)?;
            total.push(doc["timings"]["total"].as_f64().ok_or_else(|| anyhow::anyhow!("plan.json has timings.total"))?);
        }
        let ratios: Vec<f64> = wall.iter().zip(&total).map(|(w, t)| w / t).collect();
        rows.push((sync, med(wall), med(total), med(ratios)));
    }
    // The process reads the scenario before planning: that is part of the whole too.
    let mut read = Vec::new();
    for _ in 0..runs.max(1) {
        let clock = Instant::now();
        uavcoop::scenario::load_file(&scenario)?;
        read.push(clock.elapsed().as_secs_f64());
    }
    let bytes = std::fs::metadata(&scenario)?.len();
    println!("  reading the scenario ({:.1} MB) {:>7.1} ms (in this process)", bytes as f64 / 1e6, 1e3 * med(read));
    for (sync, wall, total, ratio) in rows {
        println!(
            "  the `uavcoop plan{}` process {:>9.1} ms   its timings.total {:>9.1} ms   whole / planning: {ratio:.2} (median of runs)",
            if sync { " --sync" } else { "" },
            1e3 * wall,
            1e3 * total,
        );
    }
    Ok(())
}
