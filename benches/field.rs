//! Threat field (Eq. 1): build and batch evaluation, against direct summation.
//!
//! Run with `cargo bench --bench field`. Threats uniform in a 100 km square, ~5 query points per
//! threat. Also prints the average traversal statistics once per size; with `FIELD_STATS_ONLY=1`
//! it prints only those and exits.

use divan::Bencher;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use uavcoop::field::{ThreatField, threat_cost_direct};
use uavcoop::geom::Vec2;
use uavcoop::scenario::Threat;

const SIDE: f64 = 100_000.0;
/// (threats, query points)
const SIZES: [(usize, usize); 2] = [(10_000, 50_000), (100_000, 500_000)];

fn main() {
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
