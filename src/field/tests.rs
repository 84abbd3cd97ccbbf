use super::*;
use super::tree::Outcome;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn th(x: f64, y: f64, s: f64) -> Threat {
    Threat { position: Vec2::new(x, y), strength: s }
}

/// Asserts the guarantee: `|fast - exact| <= tol * exact` (exact infinities must match).
fn assert_close(fast: f64, exact: f64, tol: f64, what: &str) {
    assert!(!fast.is_nan(), "{what}: NaN (exact {exact})");
    if exact.is_infinite() {
        assert_eq!(fast, exact, "{what}");
        return;
    }
    let rel = (fast - exact).abs() / exact.max(f64::MIN_POSITIVE);
    assert!(rel <= tol, "{what}: fast {fast:e} exact {exact:e} rel {rel:e}");
}

fn uniform(n: usize, side: f64, rng: &mut ChaCha8Rng) -> Vec<Threat> {
    (0..n).map(|_| th(rng.random_range(0.0..side), rng.random_range(0.0..side), 1.0)).collect()
}

#[test]
fn empty_field_is_zero() {
    let f = ThreatField::new(&[]);
    assert!(f.is_empty());
    assert_eq!(f.len(), 0);
    assert_eq!(f.cost(Vec2::new(1.0, 2.0)), 0.0);
    assert_eq!(threat_cost_direct(&[], Vec2::ZERO), 0.0);
}

#[test]
fn single_threat_is_s_over_d4() {
    let t = [th(3.0, 4.0, 2.0)];
    let f = ThreatField::new(&t);
    let p = Vec2::ZERO;
    assert_eq!(threat_cost_direct(&t, p), 2.0 / 625.0);
    assert_eq!(f.cost(p), 2.0 / 625.0);
}

#[test]
fn zero_strengths_give_zero_even_on_them() {
    let t: Vec<Threat> = (0..200).map(|i| th(i as f64, 0.0, 0.0)).collect();
    let f = ThreatField::new(&t);
    assert_eq!(f.len(), 200);
    for p in [Vec2::new(5.0, 0.0), Vec2::new(5.5, 1.0), Vec2::new(-1e6, 3.0)] {
        assert_eq!(f.cost(p), 0.0);
        assert_eq!(threat_cost_direct(&t, p), 0.0);
    }
}

#[test]
fn on_a_threat_is_infinite_not_nan() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut t = uniform(500, 1000.0, &mut rng);
    t.push(th(10.0, 10.0, 0.0)); // on a zero-strength threat: that one adds 0
    let f = ThreatField::new(&t);
    for k in [0, 17, 499] {
        assert_eq!(f.cost(t[k].position), f64::INFINITY);
        assert_eq!(threat_cost_direct(&t, t[k].position), f64::INFINITY);
    }
    let p = Vec2::new(10.0, 10.0);
    assert_close(f.cost(p), threat_cost_direct(&t, p), FIELD_REL_TOL, "zero-strength site");
    let small = ThreatField::new(&t[..10]);
    assert_eq!(small.cost(t[3].position), f64::INFINITY);
}

#[test]
fn near_a_threat_is_accurate() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let t = uniform(2000, 10_000.0, &mut rng);
    let f = ThreatField::new(&t);
    for k in [0, 5, 1999] {
        for off in [1e-9, 1e-6, 1e-3, 1.0] {
            let p = t[k].position + Vec2::new(off, -0.5 * off);
            assert_close(f.cost(p), threat_cost_direct(&t, p), FIELD_REL_TOL, "near");
        }
    }
}

#[test]
fn duplicates_each_count() {
    let mut t = vec![th(50.0, 50.0, 1.0); 300];
    let p = Vec2::new(60.0, 50.0);
    let f = ThreatField::new(&t);
    assert_close(f.cost(p), 300.0 / 1e4, 1e-12, "all duplicates");
    assert_eq!(f.cost(Vec2::new(50.0, 50.0)), f64::INFINITY);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    t.extend(uniform(300, 100.0, &mut rng));
    let dup = t[400];
    t.extend(std::iter::repeat_n(dup, 50));
    let f = ThreatField::new(&t);
    for q in [p, Vec2::new(0.0, 0.0), dup.position + Vec2::new(1e-3, 0.0), Vec2::new(1e5, -1e5)] {
        assert_close(f.cost(q), threat_cost_direct(&t, q), FIELD_REL_TOL, "mixed duplicates");
    }
}

#[test]
fn far_outside_the_threats() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let t = uniform(3000, 1000.0, &mut rng);
    let f = ThreatField::new(&t);
    for p in [Vec2::new(-5000.0, 500.0), Vec2::new(1e7, 1e7), Vec2::new(1500.0, 1500.0)] {
        let (v, st) = f.cost_stats(p);
        assert_close(v, threat_cost_direct(&t, p), FIELD_REL_TOL, "far");
        assert!(st.nodes_visited < 200, "{st:?}");
    }
}

#[test]
fn provable_pass_alone_meets_the_bound() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let t = uniform(5000, 10_000.0, &mut rng);
    let tree = Tree::build(&t).expect("threats");
    let eps = truncation_budget(FIELD_REL_TOL);
    for _ in 0..200 {
        let p = Vec2::new(rng.random_range(-1000.0..11_000.0), rng.random_range(-1000.0..11_000.0));
        let start = Outcome::direct(0.0, 0);
        let o = tree.eval(p, eps, start, Budget::Provable, f64::INFINITY, &mut QueryStats::default());
        assert!(o.certified(FIELD_REL_TOL), "{o:?}");
        let exact = threat_cost_direct(&t, p);
        let (lo, hi, _) = o.interval();
        assert!(lo <= exact && exact <= hi, "{lo} {exact} {hi}");
        assert_close(o.est, exact, FIELD_REL_TOL, "provable");
    }
}

#[test]
fn batch_is_deterministic_across_thread_counts() {
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let t = uniform(3000, 5000.0, &mut rng);
    let f = ThreatField::new(&t);
    let pts: Vec<Vec2> =
        (0..6000).map(|_| Vec2::new(rng.random_range(0.0..5000.0), rng.random_range(0.0..5000.0))).collect();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
        let mut out = vec![0.0; pts.len()];
        pool.install(|| f.costs(&pts, &mut out));
        out
    };
    let (one, two) = (run(1), run(2));
    assert!(pts.len() >= BATCH_SORT_MIN, "exercise the grouped path");
    let mut stats_out = vec![0.0; pts.len()];
    let stats = f.costs_stats(&pts, &mut stats_out);
    assert_eq!(stats.points, pts.len());
    assert!(stats.nodes_visited > 0 && stats.direct_terms > 0, "{stats:?}");
    for (i, p) in pts.iter().enumerate() {
        assert_eq!(one[i].to_bits(), two[i].to_bits());
        assert_eq!(one[i].to_bits(), stats_out[i].to_bits());
        assert_close(one[i], threat_cost_direct(&t, *p), FIELD_REL_TOL, "grouped batch");
    }
}

/// Groups of nearby points (a random cluster of `GROUP` or fewer at a random scale) meet the
/// bound with the shared traversal, whichever kernel, and each value is that of a group.
fn check_groups(t: &[Threat], f: &ThreatField, rng: &mut ChaCha8Rng, side: f64) {
    for _ in 0..4 {
        let c = if rng.random_bool(0.5) {
            t[rng.random_range(0..t.len())].position
        } else {
            Vec2::new(rng.random_range(0.0..side), rng.random_range(0.0..side))
        };
        let w = side * 10f64.powf(rng.random_range(-6.0..0.0));
        let g = rng.random_range(1..=GROUP);
        let mut ps: Vec<Vec2> = (0..g).map(|_| c + Vec2::new(rng.random_range(-w..w), rng.random_range(-w..w))).collect();
        if rng.random_bool(0.2) {
            ps[0] = t[rng.random_range(0..t.len())].position;
        }
        for k in kernels() {
            let f = with_kernel(f, k);
            let mut out = vec![0.0; g];
            f.cost_group::<false>(&ps, &mut out);
            let mut again = vec![0.0; g];
            let st = f.cost_group::<true>(&ps, &mut again);
            assert_eq!(st.points, g);
            for (i, p) in ps.iter().enumerate() {
                assert_close(out[i], threat_cost_direct(t, *p), FIELD_REL_TOL, "group");
                assert_eq!(out[i].to_bits(), again[i].to_bits());
            }
        }
    }
}

proptest! {
    #![proptest_config(Config {
        cases: 64,
        rng_seed: RngSeed::Fixed(0x9a0),
        failure_persistence: None,
        .. Config::default()
    })]

    #[test]
    fn groups_equal_direct(seed in any::<u64>(), kind in 0u8..4, n in 64usize..1500, extra in 0usize..100) {
        let (t, q) = scenario(seed, kind, n + extra);
        let mut f = ThreatField::new(&t[..n]);
        for x in &t[n..] {
            f.insert(*x);
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
        let side = q.iter().chain(t.iter().map(|t| &t.position)).fold(1.0f64, |m, p| m.max(p.x.abs()).max(p.y.abs()));
        check_groups(&t, &f, &mut rng, side);
        // The scenario's scattered points as one (wide) group.
        let g = q.len().min(GROUP);
        let mut out = vec![0.0; g];
        f.cost_group::<false>(&q[..g], &mut out);
        for (i, p) in q[..g].iter().enumerate() {
            assert_close(out[i], threat_cost_direct(&t, *p), FIELD_REL_TOL, "wide group");
        }
    }
}

#[test]
fn insert_keeps_order_and_accuracy() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let t = uniform(100, 1000.0, &mut rng);
    let mut f = ThreatField::new(&t);
    let mut all = t.clone();
    for i in 0..(2 * SIDE_LIST_MAX + 10) {
        let s = if i % 7 == 0 { 0.0 } else { rng.random_range(0.5..3.0) };
        let n = th(rng.random_range(0.0..1000.0), rng.random_range(0.0..1000.0), s);
        f.insert(n);
        all.push(n);
        if i % 37 == 0 {
            let p = Vec2::new(rng.random_range(0.0..1000.0), rng.random_range(0.0..1000.0));
            assert_close(f.cost(p), threat_cost_direct(&all, p), FIELD_REL_TOL, "after insert");
        }
    }
    assert_eq!(f.threats(), &all[..]);
    assert_eq!(f.len(), all.len());
}

#[test]
fn exact_tolerance_sums_directly() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let t = uniform(500, 1000.0, &mut rng);
    let f = ThreatField::with_tolerance(&t, 0.0);
    let p = Vec2::new(300.0, 700.0);
    assert_close(f.cost(p), threat_cost_direct(&t, p), 1e-13, "exact");
    assert_eq!(ThreatField::with_tolerance(&t, f64::NAN).rel_tol(), 0.0);
}

/// A random field of one of four kinds, and query points of five kinds.
fn scenario(seed: u64, kind: u8, n: usize) -> (Vec<Threat>, Vec<Vec2>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let side = 10f64.powf(rng.random_range(1.0..5.0));
    let mut t = Vec::with_capacity(n);
    match kind {
        0 => t = uniform(n, side, &mut rng),
        1 => {
            // Clustered: a few tight Gaussian-ish blobs.
            let centres: Vec<Vec2> =
                (0..4).map(|_| Vec2::new(rng.random_range(0.0..side), rng.random_range(0.0..side))).collect();
            for i in 0..n {
                let c = centres[i % 4];
                let w = side * 10f64.powf(rng.random_range(-4.0..-1.0));
                t.push(th(c.x + rng.random_range(-w..w), c.y + rng.random_range(-w..w), rng.random_range(0.0..2.0)));
            }
        }
        2 => {
            // A few very strong threats among weak ones, some of zero strength.
            for i in 0..n {
                let s = match i % 50 {
                    0 => 1e6,
                    1..=5 => 0.0,
                    _ => rng.random_range(1e-3..1.0),
                };
                t.push(th(rng.random_range(0.0..side), rng.random_range(0.0..side), s));
            }
        }
        _ => {
            // Points on a lattice with duplicates.
            for i in 0..n {
                let k = (i / 3) as f64;
                t.push(th((k % 20.0) * side / 20.0, (k / 20.0).floor() * side / 20.0, 1.0));
            }
        }
    }
    let mut q = Vec::new();
    for _ in 0..12 {
        q.push(Vec2::new(rng.random_range(0.0..side), rng.random_range(0.0..side)));
    }
    for _ in 0..8 {
        let a = t[rng.random_range(0..t.len())].position;
        let off = 10f64.powf(rng.random_range(-9.0..0.0)) * side.max(1.0) * 1e-3;
        q.push(a + Vec2::new(off, rng.random_range(-off..off)));
    }
    for _ in 0..4 {
        let a = t[rng.random_range(0..t.len())].position;
        let b = t[rng.random_range(0..t.len())].position;
        q.push(a.midpoint(b));
    }
    for _ in 0..4 {
        let r = side * 10f64.powf(rng.random_range(0.0..3.0));
        let phi: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        q.push(Vec2::new(side / 2.0, side / 2.0) + Vec2::from_heading(phi) * r);
    }
    q.push(t[0].position);
    (t, q)
}

proptest! {
    #![proptest_config(Config {
        cases: 96,
        rng_seed: RngSeed::Fixed(0x7e1d),
        failure_persistence: None,
        .. Config::default()
    })]

    #[test]
    fn fast_equals_direct(seed in any::<u64>(), kind in 0u8..4, n in 64usize..1500) {
        let (t, q) = scenario(seed, kind, n);
        let f = ThreatField::new(&t);
        if let Some(tree) = &f.tree {
            prop_assert_eq!(tree.check(), Ok(()));
        }
        let mut batch = vec![0.0; q.len()];
        f.costs(&q, &mut batch);
        for (i, p) in q.iter().enumerate() {
            let exact = threat_cost_direct(&t, *p);
            assert_close(batch[i], exact, FIELD_REL_TOL, "fast vs direct");
            prop_assert_eq!(batch[i].to_bits(), f.cost(*p).to_bits());
        }
    }

    #[test]
    fn fast_equals_direct_after_inserts(seed in any::<u64>(), kind in 0u8..4, n in 64usize..600, extra in 0usize..300) {
        let (t, q) = scenario(seed, kind, n + extra);
        let mut f = ThreatField::new(&t[..n]);
        for x in &t[n..] {
            f.insert(*x);
        }
        prop_assert_eq!(f.threats(), &t[..]);
        for p in &q {
            assert_close(f.cost(*p), threat_cost_direct(&t, *p), FIELD_REL_TOL, "after inserts");
        }
    }
}

/// Thresholds around the direct value `d`: exactly it, one ulp either side, and relative offsets
/// from 1e-12 to 0.5 either side.
fn thresholds_around(d: f64) -> Vec<f64> {
    let mut v = vec![d, f64::from_bits(d.to_bits() + 1), f64::from_bits(d.to_bits() - 1)];
    for rel in [1e-12, 1e-9, 1e-7, 1e-6, 1e-4, 1e-2, 0.5] {
        v.push(d * (1.0 + rel));
        v.push(d * (1.0 - rel));
    }
    v
}

/// The decision of `exceedance` is that of the direct sum, and its bound is on the right side.
fn assert_exceedance(f: &ThreatField, p: Vec2, t: f64) {
    let d = threat_cost_direct(f.threats(), p);
    let e = f.exceedance(p, t);
    assert_eq!(e.exceeds, d > t, "p {p:?} threshold {t:e} direct {d:e}: {e:?}");
    if e.exceeds {
        assert!(t < e.bound && e.bound <= d, "p {p:?} threshold {t:e} direct {d:e}: {e:?}");
    } else if !t.is_nan() && !d.is_nan() {
        assert!(d <= e.bound && e.bound <= t, "p {p:?} threshold {t:e} direct {d:e}: {e:?}");
    }
    assert_eq!(f.exceeds(p, t), e.exceeds);
}

#[test]
fn exceedance_special_thresholds_and_points() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let t = uniform(2000, 1000.0, &mut rng);
    let f = ThreatField::new(&t);
    let p = Vec2::new(500.0, 500.0);
    for th in [0.0, -1.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e-300, 1e300, f64::MIN_POSITIVE] {
        assert_exceedance(&f, p, th);
        assert_exceedance(&f, t[3].position, th);
        assert_exceedance(&f, Vec2::new(f64::NAN, 0.0), th);
        assert_exceedance(&f, Vec2::new(1e200, -1e200), th);
    }
    assert!(f.exceeds(t[3].position, 1e300));
    assert!(!f.exceeds(t[3].position, f64::INFINITY));
    let empty = ThreatField::new(&[]);
    assert!(!empty.exceeds(p, 0.0));
    assert!(empty.exceeds(p, -1.0));
}

#[test]
fn exceedance_bound_survives_an_insertion() {
    // What `sim::live` relies on: a bound `U >= D` not exceeding the threshold, plus the new
    // threat's term rounded as the direct sum rounds it, bounds the new direct sum.
    let mut rng = ChaCha8Rng::seed_from_u64(10);
    let t = uniform(3000, 3000.0, &mut rng);
    let mut f = ThreatField::new(&t);
    let pts: Vec<Vec2> =
        (0..300).map(|_| Vec2::new(rng.random_range(0.0..3000.0), rng.random_range(0.0..3000.0))).collect();
    let th = 1.0 / 30f64.powi(4);
    let mut bounds = vec![Exceedance::default(); pts.len()];
    f.exceedance_batch(&pts, th, &mut bounds);
    for _ in 0..20 {
        let n = Threat { position: Vec2::new(rng.random_range(0.0..3000.0), rng.random_range(0.0..3000.0)), strength: 1.5 };
        f.insert(n);
        for (p, b) in pts.iter().zip(bounds.iter_mut()) {
            if b.exceeds {
                assert!(f.exceeds(*p, th));
                continue;
            }
            let d2 = n.position.dist2(*p);
            b.bound += n.strength / (d2 * d2);
            assert!(threat_cost_direct(f.threats(), *p) <= b.bound);
            if !(b.bound <= th) {
                *b = f.exceedance(*p, th);
            }
        }
    }
}

/// Batches decide in groups first (module docs, "Threshold decisions"): every decision is still
/// the direct sum's, every bound on its right side of the direct sum, and the bits do not depend
/// on the thread count. Thresholds: the no-fly kind, and the direct sums of some of the points
/// themselves (exactly, and an ulp and 1e-9 either side), so that groups hold points undecided
/// by their shared pass.
#[test]
fn exceedance_batch_is_exact_and_thread_independent() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let t = uniform(3000, 5000.0, &mut rng);
    let f = ThreatField::new(&t);
    let pts: Vec<Vec2> =
        (0..6000).map(|_| Vec2::new(rng.random_range(0.0..5000.0), rng.random_range(0.0..5000.0))).collect();
    let direct: Vec<f64> = pts.iter().map(|p| threat_cost_direct(&t, *p)).collect();
    let mut thresholds = vec![1.0 / 40f64.powi(4)];
    for &d in direct.iter().step_by(1500) {
        let up = f64::from_bits(d.to_bits() + 1);
        thresholds.extend([d, up, d * (1.0 + 1e-9), d * (1.0 - 1e-9)]);
    }
    let run = |threads: usize, th: f64| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
        let mut out = vec![Exceedance::default(); pts.len()];
        let mut flags = vec![false; pts.len()];
        pool.install(|| {
            f.exceedance_batch(&pts, th, &mut out);
            f.exceeds_batch(&pts, th, &mut flags);
        });
        (out, flags)
    };
    for th in thresholds {
        let ((one, f1), (two, f2)) = (run(1, th), run(2, th));
        for (i, &d) in direct.iter().enumerate() {
            let e = one[i];
            assert_eq!((e.exceeds, e.bound.to_bits()), (two[i].exceeds, two[i].bound.to_bits()));
            assert_eq!((e.exceeds, f1[i], f2[i]), (d > th, d > th, d > th), "point {i}, threshold {th:e}, direct {d:e}");
            if e.exceeds {
                assert!(th < e.bound && e.bound <= d, "point {i}: {e:?}, threshold {th:e}, direct {d:e}");
            } else {
                assert!(d <= e.bound && e.bound <= th, "point {i}: {e:?}, threshold {th:e}, direct {d:e}");
            }
        }
        assert!(one.iter().any(|e| e.exceeds) && one.iter().any(|e| !e.exceeds));
    }
}

proptest! {
    #![proptest_config(Config {
        cases: 48,
        rng_seed: RngSeed::Fixed(0xe8ce),
        failure_persistence: None,
        .. Config::default()
    })]

    #[test]
    fn exceedance_equals_direct_decision(seed in any::<u64>(), kind in 0u8..4, n in 64usize..1200, extra in 0usize..200) {
        let (t, q) = scenario(seed, kind, n + extra);
        let mut f = ThreatField::new(&t[..n]);
        for x in &t[n..] {
            f.insert(*x);
        }
        for p in &q {
            let d = threat_cost_direct(&t, *p);
            if d.is_finite() && d > 0.0 {
                for th in thresholds_around(d) {
                    assert_exceedance(&f, *p, th);
                }
            } else {
                assert_exceedance(&f, *p, 1.0);
            }
        }
    }
}

#[test]
fn paired_direct_sums_survive_extreme_distances() {
    let t: Vec<Threat> = (0..100).map(|i| th((i % 10) as f64, (i / 10) as f64, 1.0 + (i % 3) as f64)).collect();
    let f = ThreatField::new(&t);
    let (xs, ys, ss): (Vec<f64>, Vec<f64>, Vec<f64>) =
        (t.iter().map(|t| t.position.x).collect(), t.iter().map(|t| t.position.y).collect(), t.iter().map(|t| t.strength).collect());
    for p in [Vec2::new(3.0 + 1e-80, 4.0), Vec2::new(3.0, 4.0), Vec2::new(1e80, 0.0), Vec2::new(1e70, 1e70), Vec2::new(4.5, 4.5)] {
        let exact = threat_cost_direct(&t, p);
        for k in kernels() {
            for n in [100, 99, 13, 12, 8, 7, 4, 3, 1, 0] {
                let part = threat_cost_direct(&t[..n], p);
                assert_close(k.direct(&xs[..n], &ys[..n], &ss[..n], p), part, 1e-13, "paired direct");
            }
        }
        assert_close(f.cost(p), exact, FIELD_REL_TOL, "extreme");
    }
}

/// Every direct-sum kernel this CPU can run.
fn kernels() -> Vec<Kernel> {
    let mut v = vec![Kernel::Portable];
    v.extend(Kernel::avx2());
    v.extend(Kernel::avx512());
    v
}

/// `f` with every tree and side-list sum done by kernel `k`.
fn with_kernel(f: &ThreatField, k: Kernel) -> ThreatField {
    let mut g = f.clone();
    g.kernel = k;
    if let Some(tree) = &mut g.tree {
        tree.kernel = k;
    }
    g
}

#[test]
fn kernels_handle_special_values() {
    // A threat on the query point in every lane position and block kind, a NaN product
    // (`0 * inf`: one threat on the point, one absurdly far), and a NaN point.
    for k in kernels() {
        for n in [1usize, 3, 4, 5, 8, 9, 12, 13, 16, 17] {
            for on in 0..n {
                let xs: Vec<f64> = (0..n).map(|i| if i == on { 1.0 } else { 10.0 + i as f64 }).collect();
                let ys = vec![2.0; n];
                let ss = vec![1.5; n];
                assert_eq!(k.direct(&xs, &ys, &ss, Vec2::new(1.0, 2.0)), f64::INFINITY, "{k:?} n {n} on {on}");
                let mut far = xs.clone();
                far[(on + 4) % n] = 1e100;
                if (on + 4) % n != on {
                    assert_eq!(k.direct(&far, &ys, &ss, Vec2::new(1.0, 2.0)), f64::INFINITY, "{k:?} n {n} far");
                }
                assert!(k.direct(&xs, &ys, &ss, Vec2::new(f64::NAN, 2.0)).is_nan());
            }
        }
    }
}

proptest! {
    #![proptest_config(Config {
        cases: 48,
        rng_seed: RngSeed::Fixed(0x51d),
        failure_persistence: None,
        .. Config::default()
    })]

    /// Both kernels meet the bound on whole fields, and each is deterministic.
    #[test]
    fn every_kernel_equals_direct(seed in any::<u64>(), kind in 0u8..4, n in 64usize..1500) {
        let (t, q) = scenario(seed, kind, n);
        let base = ThreatField::new(&t);
        for k in kernels() {
            let f = with_kernel(&base, k);
            let mut batch = vec![0.0; q.len()];
            f.costs(&q, &mut batch);
            for (i, p) in q.iter().enumerate() {
                let exact = threat_cost_direct(&t, *p);
                assert_close(batch[i], exact, FIELD_REL_TOL, "kernel vs direct");
                prop_assert_eq!(batch[i].to_bits(), f.cost(*p).to_bits());
                let d = if exact.is_finite() && exact > 0.0 { exact } else { 1.0 };
                for th in [d, d * (1.0 + 1e-9), d * (1.0 - 1e-9)] {
                    assert_exceedance(&f, *p, th);
                }
            }
        }
    }

    /// Kernels agree with the term-by-term sum on raw slices of any length to rounding.
    #[test]
    fn kernels_equal_plain_sum(seed in any::<u64>(), n in 0usize..40) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let t: Vec<Threat> = (0..n).map(|_| th(rng.random_range(-50.0..50.0), rng.random_range(-50.0..50.0), rng.random_range(1e-3..10.0))).collect();
        let (xs, ys, ss): (Vec<f64>, Vec<f64>, Vec<f64>) =
            (t.iter().map(|t| t.position.x).collect(), t.iter().map(|t| t.position.y).collect(), t.iter().map(|t| t.strength).collect());
        let p = Vec2::new(rng.random_range(-60.0..60.0), rng.random_range(-60.0..60.0));
        let exact = threat_cost_direct(&t, p);
        for k in kernels() {
            let v = k.direct(&xs, &ys, &ss, p);
            assert_close(v, exact, 64.0 * f64::EPSILON, "kernel");
            prop_assert_eq!(v.to_bits(), k.direct(&xs, &ys, &ss, p).to_bits());
        }
    }
}

/// Regression (issue 14, threat density): the rounding bound of a query used to grow with the
/// total number of threats, `4 * 2401 (n + 200) u`, and was taken from the truncation budget;
/// past `n` of about `rel_tol / 1.07e-12` (933k threats at 1e-6) the budget was 0 and every
/// query summed every threat directly (1M threats: 5e9 terms for 5000 points). Each node now
/// bounds its own rounding. At `rel_tol = 1e-7` the old cliff sat at 93k threats: 120k
/// threats at the benchmark's 300 m spacing must still expand far nodes, and be right.
#[test]
fn rounding_does_not_grow_with_the_threat_count() {
    let mut rng = ChaCha8Rng::seed_from_u64(14);
    let n = 120_000;
    let side = 300.0 * (n as f64).sqrt();
    let t = uniform(n, side, &mut rng);
    let tol = 1e-7;
    let f = ThreatField::with_tolerance(&t, tol);
    let q: Vec<Vec2> =
        (0..40).map(|_| Vec2::new(rng.random_range(0.0..side), rng.random_range(0.0..side))).collect();
    for p in &q {
        let (v, st) = f.cost_stats(*p);
        assert_close(v, threat_cost_direct(&t, *p), tol, "120k threats at 1e-7");
        assert!(st.expansions > 0 && st.direct_terms < n / 20, "{st:?}");
    }
    let mut batch = vec![0.0; q.len()];
    let st = f.costs_stats(&q, &mut batch);
    assert!(st.direct_terms < q.len() * n / 20, "{st:?}");
}

/// Exact threshold decisions in a field of extreme density: 50,000 threats in a 1 m square
/// (spacing 4.5 mm), mixed strengths, and thresholds at the direct sum itself, one ulp either
/// side and at relative offsets down to 1e-12 (module docs, "Threshold decisions"); with the
/// number of full direct sums counted: only thresholds within rounding of `D` may need one.
#[test]
fn exceedance_is_exact_at_extreme_density() {
    let mut rng = ChaCha8Rng::seed_from_u64(41);
    let n = 50_000;
    let t: Vec<Threat> =
        (0..n).map(|_| th(rng.random_range(0.0..1.0), rng.random_range(0.0..1.0), rng.random_range(0.5..2.0))).collect();
    let f = ThreatField::new(&t);
    let mut direct_sums = 0;
    let mut decisions = 0;
    for _ in 0..30 {
        let p = Vec2::new(rng.random_range(-0.2..1.2), rng.random_range(-0.2..1.2));
        let d = threat_cost_direct(&t, p);
        for th in thresholds_around(d) {
            assert_exceedance(&f, p, th);
            let (_, st) = f.exceedance_stats(p, th);
            decisions += 1;
            if st.direct_terms >= n {
                direct_sums += 1;
                let rel = (th - d).abs() / d;
                assert!(rel < 1e-9, "a direct sum for a threshold {rel:e} away from D");
            }
        }
    }
    // At most the thresholds within 1e-9 of D (the exact value, 2 ulps, 1e-12 twice; 1e-9 twice).
    assert!(direct_sums <= 7 * 30, "{direct_sums} of {decisions}");
}

/// The same decisions in the no-fly setting of a dense generated field: 200,000 threats in the
/// paper's 8 km × 6 km region, thresholds `1 / r^4` for radii that put a share of the centroids
/// on either side, every answer compared with the direct sum's.
#[test]
fn exceedance_near_the_no_fly_threshold_in_a_dense_field() {
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let n = 200_000;
    let t: Vec<Threat> =
        (0..n).map(|_| th(rng.random_range(0.0..8000.0), rng.random_range(0.0..6000.0), 1.0)).collect();
    let f = ThreatField::new(&t);
    let q: Vec<Vec2> = (0..60).map(|_| Vec2::new(rng.random_range(0.0..8000.0), rng.random_range(0.0..6000.0))).collect();
    for p in &q {
        let d = threat_cost_direct(&t, *p);
        // The threshold at the point's own value, and the generator's radius.
        for th in [d, d * (1.0 + 1e-10), d * (1.0 - 1e-10), 1.0 / 1.7f64.powi(4)] {
            assert_exceedance(&f, *p, th);
        }
    }
}

/// The group kernels (points in lanes) on raw slices: every lane within the direct-sum rounding
/// bound `(m + 13) u` of the exact sum (module docs, "Direct sums"; the AVX-512 kernel's Newton
/// reciprocals included), for every group size and every kernel, and a threat on one point of
/// the group gives that point `+inf` (the term-by-term fallback) without spoiling the others.
#[test]
fn group_kernels_meet_the_direct_rounding_bound() {
    use super::kernel::MANY;
    let mut rng = ChaCha8Rng::seed_from_u64(0x6a7);
    for k in kernels() {
        for round in 0..400 {
            let n = rng.random_range(0..70usize);
            let g = 1 + round % MANY;
            let xs: Vec<f64> = (0..n).map(|_| rng.random_range(-5e3..5e3)).collect();
            let ys: Vec<f64> = (0..n).map(|_| rng.random_range(-5e3..5e3)).collect();
            let ss: Vec<f64> = (0..n).map(|_| rng.random_range(1e-3..10.0)).collect();
            let mut ps: Vec<Vec2> = (0..g).map(|_| Vec2::new(rng.random_range(-6e3..6e3), rng.random_range(-6e3..6e3))).collect();
            let on = (round % 7 == 3 && n > 0).then(|| {
                let j = rng.random_range(0..g);
                ps[j] = Vec2::new(xs[n / 2], ys[n / 2]);
                j
            });
            let mut out = [0.0; MANY];
            k.direct_many(&xs, &ys, &ss, &ps, &mut out);
            for (j, p) in ps.iter().enumerate() {
                if on == Some(j) {
                    assert_eq!(out[j], f64::INFINITY, "{k:?}: a threat on point {j}");
                    continue;
                }
                // Reference: the same terms divided one by one and summed in order, itself
                // within `(n + 9) u` of the real sum; the bound allows both errors. One Newton
                // step fewer (2^-28) would miss it by five orders of magnitude.
                let terms: Vec<f64> = (0..n)
                    .map(|i| {
                        let (dx, dy) = (p.x - xs[i], p.y - ys[i]);
                        let d2 = dx * dx + dy * dy;
                        ss[i] / (d2 * d2)
                    })
                    .collect();
                let exact: f64 = terms.iter().sum();
                let bound = (n as f64 + 13.0 + 12.0) * f64::EPSILON / 2.0 * exact;
                assert!((out[j] - exact).abs() <= bound, "{k:?} n {n} g {g}: {} vs {exact}", out[j]);
            }
        }
    }
}
