//! Threat field (Eq. 1): build and batch evaluation, against direct summation.
//!
//! Run with `cargo bench --bench field` (`FIELD_PLAN_ONLY=1`: only the `bench plan` workload,
//! with the per-point counts of grouped batches and the CPU time of one batch). Threats uniform
//! in a 100 km square, ~5 query points per threat. Also prints the average traversal statistics
//! once per size; with `FIELD_STATS_ONLY=1` it prints only those and exits.

use divan::Bencher;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use uavcoop::field::{Exceedance, QueryStats, ThreatField, threat_cost_direct};
use uavcoop::generate::{GenerateParams, generate};
use uavcoop::graph::{Graph, GraphParams};
use uavcoop::triangulation::Triangulation;
use uavcoop::geom::Vec2;
use uavcoop::scenario::Threat;

const SIDE: f64 = 100_000.0;
/// (threats, query points)
const SIZES: [(usize, usize); 2] = [(10_000, 50_000), (100_000, 500_000)];

fn main() {
    plan_workload();
    if std::env::var("FIELD_PLAN_ONLY").is_ok() {
        return;
    }
    for &(n, m) in &SIZES {
        let (t, q) = data(n, m);
        let f = ThreatField::new(&t);
        let (mut nodes, mut exp, mut dir, mut fb) = (0usize, 0usize, 0usize, 0usize);
        let t0 = std::time::Instant::now();
        let mut out = vec![0.0; q.len()];
        f.costs(&q, &mut out);
        println!("n={n} m={m}: one untimed-harness batch run {:?}", t0.elapsed());
        for p in &q {
            let (_, s) = f.cost_stats(*p);
            nodes += s.nodes_visited;
            exp += s.expansions;
            dir += s.direct_terms;
            fb += s.fallback as usize;
        }
        let k = q.len() as f64;
        println!(
            "n={n} m={m}: per query {:.1} nodes visited, {:.1} expansions, {:.1} direct terms, {} fallbacks",
            nodes as f64 / k,
            exp as f64 / k,
            dir as f64 / k,
            fb
        );
    }
    {
        // Clustered: 100k threats in 20 blobs of 1 km, queries uniform and near threats.
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let centres: Vec<Vec2> =
            (0..20).map(|_| Vec2::new(rng.random_range(0.0..SIDE), rng.random_range(0.0..SIDE))).collect();
        let t: Vec<Threat> = (0..100_000)
            .map(|i| Threat {
                position: centres[i % 20] + Vec2::new(rng.random_range(-500.0..500.0), rng.random_range(-500.0..500.0)),
                strength: 1.0,
            })
            .collect();
        let mut q: Vec<Vec2> =
            (0..20_000).map(|_| Vec2::new(rng.random_range(0.0..SIDE), rng.random_range(0.0..SIDE))).collect();
        q.extend((0..20_000).map(|i| t[i * 5].position + Vec2::new(3.0, -2.0)));
        let f = ThreatField::new(&t);
        let (mut nodes, mut dir, mut fb) = (0usize, 0usize, 0usize);
        let t0 = std::time::Instant::now();
        for p in &q {
            let (_, s) = f.cost_stats(*p);
            nodes += s.nodes_visited;
            dir += s.direct_terms;
            fb += s.fallback as usize;
        }
        let k = q.len() as f64;
        println!(
            "clustered n=100000, {} queries (half near threats): {:.1} us/query single-threaded, {:.1} nodes, {:.1} direct terms, {fb} fallbacks",
            q.len(),
            t0.elapsed().as_secs_f64() * 1e6 / k,
            nodes as f64 / k,
            dir as f64 / k
        );
    }
    if std::env::var("FIELD_STATS_ONLY").is_ok() {
        return;
    }
    divan::main();
}

fn data(n: usize, m: usize) -> (Vec<Threat>, Vec<Vec2>) {
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let t = (0..n)
        .map(|_| Threat {
            position: Vec2::new(rng.random_range(0.0..SIDE), rng.random_range(0.0..SIDE)),
            strength: 1.0,
        })
        .collect();
    let q = (0..m).map(|_| Vec2::new(rng.random_range(0.0..SIDE), rng.random_range(0.0..SIDE))).collect();
    (t, q)
}

#[divan::bench(args = SIZES, sample_count = 10)]
fn build(bencher: Bencher, (n, m): (usize, usize)) {
    let (t, _) = data(n, m);
    bencher.bench(|| ThreatField::new(divan::black_box(&t)));
}

#[divan::bench(args = SIZES, sample_count = 10)]
fn batch(bencher: Bencher, (n, m): (usize, usize)) {
    let (t, q) = data(n, m);
    let f = ThreatField::new(&t);
    let mut out = vec![0.0; q.len()];
    bencher.bench_local(|| f.costs(divan::black_box(&q), &mut out));
}

#[divan::bench(args = SIZES, sample_count = 10)]
fn single_queries(bencher: Bencher, (n, m): (usize, usize)) {
    let (t, q) = data(n, m);
    let f = ThreatField::new(&t);
    let q = &q[..10_000];
    bencher.bench_local(|| q.iter().map(|p| f.cost(*p)).sum::<f64>());
}

/// Direct summation on 1000 query points; multiply by m / 1000 for the full batch.
#[divan::bench(args = SIZES, sample_count = 5)]
fn direct_1000_points(bencher: Bencher, (n, m): (usize, usize)) {
    let (t, q) = data(n, m);
    let q = &q[..1000];
    bencher.bench_local(|| q.iter().map(|p| threat_cost_direct(divan::black_box(&t), *p)).sum::<f64>());
}

/// The workload of `uavcoop bench plan --threats 100000`: the generated scenario (300 m mean
/// spacing), the midpoints of its graph (values to 1e-6) and its triangle centroids (no-fly
/// decisions), timed on all threads, with per-query statistics.
fn plan_workload() {
    let n = std::env::var("FIELD_PLAN_THREATS").ok().and_then(|v| v.parse().ok()).unwrap_or(100_000usize);
    let side = 300.0 * (n as f64).sqrt();
    let p = GenerateParams { uavs: 100, targets: 10, threats: n, popups: 0, size: Vec2::new(side, side), ..GenerateParams::default() };
    let s = generate(&p).expect("scenario");
    let tri = Triangulation::new(&s.region, &s.threats).expect("triangulation");
    let params = GraphParams::new(s.weights, &s.planner);
    let t0 = std::time::Instant::now();
    let f = ThreatField::new(&s.threats);
    let build = t0.elapsed();
    let no_field = ThreatField::new(&[]);
    let g = Graph::build(&tri, &no_field, &params, &[], &[]);
    let mids: Vec<Vec2> = g.positions[..g.num_midpoints()].to_vec();
    let cents: Vec<Vec2> = (0..tri.num_triangles()).map(|t| tri.centroid(t)).collect();
    let threshold = params.no_fly_threshold();
    let mut best = (f64::INFINITY, f64::INFINITY);
    let mut vals = vec![0.0; mids.len()];
    let mut dec = vec![Exceedance::default(); cents.len()];
    for _ in 0..3 {
        let t0 = std::time::Instant::now();
        f.costs(&mids, &mut vals);
        let a = t0.elapsed().as_secs_f64();
        let t0 = std::time::Instant::now();
        f.exceedance_batch(&cents, threshold, &mut dec);
        let b = t0.elapsed().as_secs_f64();
        best = (best.0.min(a), best.1.min(b));
    }
    let stats = |v: &mut dyn FnMut(Vec2) -> QueryStats, pts: &[Vec2]| {
        let (mut nodes, mut exp, mut dir, mut fb) = (0usize, 0usize, 0usize, 0usize);
        let step = (pts.len() / 20_000).max(1);
        let t0 = std::time::Instant::now();
        let mut k = 0;
        for &p in pts.iter().step_by(step) {
            let s = v(p);
            nodes += s.nodes_visited;
            exp += s.expansions;
            dir += s.direct_terms;
            fb += s.fallback as usize;
            k += 1;
        }
        let us = t0.elapsed().as_secs_f64() * 1e6 / k as f64;
        let k = k as f64;
        format!(
            "{us:.2} us/query single-threaded (with stats), {:.1} nodes, {:.1} expansions, {:.1} direct terms, {fb} of {k} fallbacks",
            nodes as f64 / k,
            exp as f64 / k,
            dir as f64 / k
        )
    };
    // CPU time (all threads of the process) of one more midpoint batch: robust to a loaded
    // machine, unlike the wall time above.
    let c0 = process_cpu_seconds();
    f.costs(&mids, &mut vals);
    let cpu = process_cpu_seconds() - c0;
    let bs = f.costs_stats(&mids, &mut vals);
    let k = bs.points as f64;
    let no_fly = dec.iter().filter(|d| d.exceeds).count();
    println!("plan workload, {n} threats: build {:.1} ms", build.as_secs_f64() * 1e3);
    println!(
        "  {} midpoints, costs: {:.1} ms on {} threads ({:.0} ms CPU); {}",
        mids.len(),
        best.0 * 1e3,
        rayon::current_num_threads(),
        cpu * 1e3,
        stats(&mut |p| f.cost_stats(p).1, &mids)
    );
    println!(
        "  batch (groups of nearby points): per point {:.2} nodes visited, {:.1} expansions, {:.1} direct terms; {} of {} points alone",
        bs.nodes_visited as f64 / k,
        bs.expansions as f64 / k,
        bs.direct_terms as f64 / k,
        bs.fallbacks,
        bs.points
    );
    println!(
        "  {} centroids ({no_fly} no-fly), exceedance: {:.1} ms; {}",
        cents.len(),
        best.1 * 1e3,
        stats(&mut |p| f.exceedance_stats(p, threshold).1, &cents)
    );
}

/// User + system CPU time of this process, all threads (s), from `/proc/self/stat` (10 ms ticks
/// on Linux; NaN elsewhere).
fn process_cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else { return f64::NAN };
    let Some(rest) = stat.rsplit_once(')').map(|(_, r)| r) else { return f64::NAN };
    let fields: Vec<&str> = rest.split_whitespace().collect();
    // After the command name: state is field 3, utime 14, stime 15 (1-based in proc(5)).
    let ticks = |i: usize| fields.get(i - 3).and_then(|v| v.parse::<f64>().ok()).unwrap_or(f64::NAN);
    (ticks(14) + ticks(15)) / 100.0
}

/// Issue 14's threat-density sweep: `n` threats uniform at 300 m mean spacing (a square of
/// side `300 sqrt(n)` m) or in the paper's 8 km × 6 km region, encoded `n * 10 + d` (`d = 0`:
/// 300 m spacing, `1`: paper region); 20,000 query points in the same region, each timed
/// sample one batch (1M threats used to sum every threat directly at every point).
#[divan::bench(args = [100_000, 100_001, 1_000_000, 1_000_001], sample_count = 3, sample_size = 1)]
fn density_costs(bencher: Bencher, nd: usize) {
    let (t, q) = density_data(nd / 10, nd % 10 == 1);
    let f = ThreatField::new(&t);
    let mut out = vec![0.0; q.len()];
    bencher.bench_local(|| f.costs(divan::black_box(&q), &mut out));
}

/// See [`density_costs`]: no-fly decisions at the generator's threshold (`no_fly_radius` of
/// 0.25 of the mean spacing).
#[divan::bench(args = [100_000, 100_001, 1_000_000, 1_000_001], sample_count = 3, sample_size = 1)]
fn density_exceedance(bencher: Bencher, nd: usize) {
    let (n, paper) = (nd / 10, nd % 10 == 1);
    let (t, q) = density_data(n, paper);
    let f = ThreatField::new(&t);
    let (w, h) = if paper { (8000.0, 6000.0) } else { let s = 300.0 * (n as f64).sqrt(); (s, s) };
    let spacing = (w * h / n as f64).sqrt();
    let threshold = 1.0 / (0.25 * spacing).powi(4);
    let mut out = vec![Exceedance::default(); q.len()];
    bencher.bench_local(|| f.exceedance_batch(divan::black_box(&q), threshold, &mut out));
}

fn density_data(n: usize, paper: bool) -> (Vec<Threat>, Vec<Vec2>) {
    let (w, h) = if paper { (8000.0, 6000.0) } else { let s = 300.0 * (n as f64).sqrt(); (s, s) };
    let mut rng = ChaCha8Rng::seed_from_u64(14);
    let t = (0..n)
        .map(|_| Threat { position: Vec2::new(rng.random_range(0.0..w), rng.random_range(0.0..h)), strength: 1.0 })
        .collect();
    let q = (0..20_000).map(|_| Vec2::new(rng.random_range(0.0..w), rng.random_range(0.0..h))).collect();
    (t, q)
}
