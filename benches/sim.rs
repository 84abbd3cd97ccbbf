//! The pop-up event of the simulation (`cargo bench --bench sim`): insertion, incremental update
//! and replanning of every flying UAV, against planning the same state from scratch, measured in
//! one run by [`uavcoop::sim::bench::event_bench`] (a generated scenario with a mean threat
//! spacing of 300 m, 10 targets, UAVs flown 30 % of their t = 0 trajectories).
//!
//! Prints the 100 000-threat / 100-UAV report, then the growth with threats (100 UAVs) and with
//! UAVs (100 000 threats). `UAVCOOP_BENCH_QUICK=1` runs only the 10 000-threat cases.

use uavcoop::sim::bench::{EventBenchReport, event_bench};

fn row(r: &EventBenchReport) {
    println!(
        "{:>8} {:>5} | {:>8.2} {:>8.2} {:>8.2} {:>8.2} {:>9.2} {:>8.2} {:>9.2} | {:>9.1} {:>7.1}x | {:>3} ({})",
        r.threats,
        r.uavs,
        1e3 * r.event.insert,
        1e3 * r.event.update,
        1e3 * r.event.searches,
        1e3 * r.event.trajectories,
        1e3 * r.event.decided,
        1e3 * r.event.figures,
        1e3 * r.event.total,
        1e3 * r.scratch.total,
        r.speedup(),
        r.differing_routes,
        r.tied_routes
    );
}

fn main() {
    let quick = std::env::var_os("UAVCOOP_BENCH_QUICK").is_some();
    let big = if quick { 10_000 } else { 100_000 };
    let run = |t, u| event_bench(t, u, 3).expect("benchmark scenario");
    let main_case = run(big, 100);
    println!("{main_case}\n");
    println!(" threats  UAVs |   insert   update searches    traj.   decided  figures     event | scratch   speedup | differ (ties)  [ms]");
    let threats: &[usize] = if quick { &[10_000] } else { &[10_000, 30_000, 100_000] };
    for &t in threats {
        if t == big {
            row(&main_case);
        } else {
            row(&run(t, 100));
        }
    }
    for u in [10, 30] {
        row(&run(big, u));
    }
}
