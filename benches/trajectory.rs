//! Trajectory generation benchmarks (SPEC §5).
//!
//! Before the timed benches, `main` prints the share of each construction and the length ratio
//! to the Dubins optimum on emulated planner paths: random layouts of 40 threats, 6 UAVs and 4
//! targets in an 8 km × 6 km region, the Delaunay midpoint graph of SPEC §3 with
//! `alpha = beta = 0.5`, `safe_distance = 150 m`, and a shortest path for every UAV–target pair
//! (the lead's planner will later give the same figures on its own paths).
//!
//! Run: `cargo bench --bench trajectory`.

use divan::{Bencher, black_box, counter::ItemsCount};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use spade::{DelaunayTriangulation, Point2, Triangulation};
use std::collections::BinaryHeap;
use std::f64::consts::{FRAC_PI_2, PI};
use uavcoop::geom::{Pose, Vec2, orient};
use uavcoop::trajectory::{
    Construction, ConstructionCounts, Trajectory, Waypoint, dubins_shortest, quality, segment_to_point,
    segment_to_pose, waypoint_headings,
};

const R_MIN: f64 = 100.0;
const PAIRS: usize = 4096;

fn main() {
    report_layouts(200);
    divan::main();
}

/// One emulated planner problem: start pose, waypoints, target.
struct Route {
    start: Pose,
    waypoints: Vec<Waypoint>,
    target: Vec2,
}

/// Random layouts → the optimal waypoint path of every UAV–target pair (SPEC §3, no no-fly).
fn layouts(n: usize, seed: u64) -> Vec<Route> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (w, h) = (8000.0, 6000.0);
    let safe = 150.0;
    let mut routes = Vec::new();
    for _ in 0..n {
        let threats: Vec<Vec2> =
            (0..40).map(|_| Vec2::new(rng.random_range(800.0..7200.0), rng.random_range(0.0..h))).collect();
        let uavs: Vec<Pose> = (0..6)
            .map(|_| {
                Pose::new(
                    Vec2::new(rng.random_range(100.0..700.0), rng.random_range(300.0..h - 300.0)),
                    rng.random_range(-FRAC_PI_2..FRAC_PI_2),
                )
            })
            .collect();
        let targets: Vec<Vec2> =
            (0..4).map(|_| Vec2::new(rng.random_range(7300.0..7900.0), rng.random_range(300.0..h - 300.0))).collect();
        let mut tri: DelaunayTriangulation<Point2<f64>> = DelaunayTriangulation::new();
        for p in threats.iter().chain(&[Vec2::new(0.0, 0.0), Vec2::new(w, 0.0), Vec2::new(w, h), Vec2::new(0.0, h)]) {
            tri.insert(Point2::new(p.x, p.y)).expect("finite");
        }
        let corner = |v: Point2<f64>| (v.x == 0.0 || v.x == w) && (v.y == 0.0 || v.y == h);
        let cost = |p: Vec2| threats.iter().map(|t| 1.0 / p.dist2(*t).powi(2)).sum::<f64>();
        // Nodes: eligible midpoints (by undirected edge index), then starts, then targets.
        let mut node_of_edge = vec![usize::MAX; tri.num_undirected_edges()];
        let mut nodes: Vec<(Vec2, [Vec2; 2], f64)> = Vec::new();
        for e in tri.undirected_edges() {
            let [p, q] = e.positions();
            let (p, q) = (Vec2::new(p.x, p.y), Vec2::new(q.x, q.y));
            let both_corners = corner(e.positions()[0]) && corner(e.positions()[1]);
            if both_corners || 0.5 * p.dist(q) >= safe {
                node_of_edge[e.index()] = nodes.len();
                let m = p.midpoint(q);
                nodes.push((m, [p, q], cost(m)));
            }
        }
        let j_max = nodes.iter().map(|n| n.2).fold(0.0, f64::max);
        let n_mid = nodes.len();
        let mut adj: Vec<Vec<usize>> = vec![Vec::new(); n_mid + uavs.len() + targets.len()];
        let mut pos: Vec<Vec2> = nodes.iter().map(|n| n.0).collect();
        pos.extend(uavs.iter().map(|u| u.position));
        pos.extend(targets.iter().copied());
        let mut mu: Vec<f64> = nodes.iter().map(|n| if j_max > 0.0 { n.2 / j_max } else { 0.0 }).collect();
        mu.resize(pos.len(), 0.0);
        for f in tri.inner_faces() {
            let ids: Vec<usize> = f
                .adjacent_edges()
                .iter()
                .map(|e| node_of_edge[e.as_undirected().index()])
                .filter(|&i| i != usize::MAX)
                .collect();
            for (i, &x) in ids.iter().enumerate() {
                for &y in &ids[i + 1..] {
                    adj[x].push(y);
                    adj[y].push(x);
                }
            }
            let [a, b, c] = f.positions().map(|p| Vec2::new(p.x, p.y));
            let inside = |p: Vec2| {
                let o = [orient(a, b, p), orient(b, c, p), orient(c, a, p)];
                o.iter().all(|&x| x >= 0.0) || o.iter().all(|&x| x <= 0.0)
            };
            for k in n_mid..pos.len() {
                if inside(pos[k]) {
                    for &x in &ids {
                        adj[k].push(x);
                        adj[x].push(k);
                    }
                }
            }
        }
        let l_max = adj
            .iter()
            .enumerate()
            .flat_map(|(i, v)| v.iter().map(move |&j| (i, j)))
            .map(|(i, j)| pos[i].dist(pos[j]))
            .fold(0.0, f64::max);
        let weight = |i: usize, j: usize| 0.25 * (mu[i] + mu[j]) + 0.5 * pos[i].dist(pos[j]) / l_max;
        for (ui, u) in uavs.iter().enumerate() {
            let src = n_mid + ui;
            // Dijkstra over midpoints only (starts/targets are not inner nodes).
            let mut dist = vec![f64::INFINITY; pos.len()];
            let mut prev = vec![usize::MAX; pos.len()];
            let mut heap = BinaryHeap::new();
            dist[src] = 0.0;
            heap.push(std::cmp::Reverse((Ord64(0.0), src)));
            while let Some(std::cmp::Reverse((Ord64(d), i))) = heap.pop() {
                if d > dist[i] || (i != src && i >= n_mid) {
                    continue;
                }
                for &j in &adj[i] {
                    if j >= n_mid && j < n_mid + uavs.len() {
                        continue;
                    }
                    let nd = d + weight(i, j);
                    if nd < dist[j] {
                        dist[j] = nd;
                        prev[j] = i;
                        heap.push(std::cmp::Reverse((Ord64(nd), j)));
                    }
                }
            }
            for (ti, t) in targets.iter().enumerate() {
                let dst = n_mid + uavs.len() + ti;
                if !dist[dst].is_finite() {
                    continue;
                }
                let mut chain = Vec::new();
                let mut k = prev[dst];
                while k != src && k != usize::MAX {
                    chain.push((nodes[k].0, nodes[k].1));
                    k = prev[k];
                }
                chain.reverse();
                routes.push(Route { start: *u, waypoints: waypoint_headings(&chain, *t), target: *t });
            }
        }
    }
    routes
}

/// An f64 ordered by `total_cmp` (for the Dijkstra heap of the emulated planner).
#[derive(Clone, Copy)]
struct Ord64(f64);
impl PartialEq for Ord64 {
    fn eq(&self, o: &Self) -> bool {
        self.cmp(o) == std::cmp::Ordering::Equal
    }
}
impl Eq for Ord64 {}
impl PartialOrd for Ord64 {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Ord64 {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&o.0)
    }
}

fn report_layouts(n: usize) {
    let routes = layouts(n, 7);
    let mut counts = ConstructionCounts::default();
    let mut last = ConstructionCounts::default();
    // Per construction kind (eq6, eq7, eq8, eq9, dubins to a pose, dubins to a point): ratios.
    let mut by_kind: [Vec<f64>; 6] = Default::default();
    let mut ratios = Vec::new();
    let mut chain_ratios = Vec::new();
    let mut spacing = Vec::new();
    for r in &routes {
        let t = Trajectory::generate(r.start, &r.waypoints, r.target, R_MIN);
        t.check(R_MIN, r.start, r.target).expect("valid trajectory");
        t.check_waypoints(&r.waypoints).expect("passes its waypoints");
        let q = quality(r.start, &r.waypoints, r.target, R_MIN, &t, None);
        for (k, (seg, &x)) in t.segments().iter().zip(&q.segment_ratios).enumerate() {
            let is_last = k + 1 == t.segments().len();
            if is_last {
                last.add(seg.construction);
            } else {
                counts.add(seg.construction);
                ratios.push(x);
            }
            let kind = match seg.construction {
                Construction::Eq6 => 0,
                Construction::Eq7 => 1,
                Construction::Eq8 => 2,
                Construction::Eq9 => 3,
                Construction::Dubins(_) if !is_last => 4,
                // Paper-mode chains hold no loiter circle; counted with the final Dubins words.
                Construction::Dubins(_) | Construction::Hold => 5,
            };
            by_kind[kind].push(x);
        }
        chain_ratios.push(q.ratio);
        let mut p = r.start.position;
        for w in &r.waypoints {
            spacing.push(p.dist(w.position));
            p = w.position;
        }
    }
    let stats = |v: &mut Vec<f64>| {
        if v.is_empty() {
            return (f64::NAN, f64::NAN, f64::NAN);
        }
        v.sort_by(f64::total_cmp);
        (v[v.len() / 2], v[(v.len() * 9) / 10], v[v.len() - 1])
    };
    let pct = |x: usize, of: usize| 100.0 * x as f64 / of as f64;
    let (sm, _, _) = stats(&mut spacing);
    println!(
        "emulated planner paths: {n} layouts, {} routes, median waypoint spacing {sm:.0} m, r_min {R_MIN} m",
        routes.len()
    );
    let c = counts.total();
    println!(
        "  {c} segments to a waypoint pose: eq7 {:.1} %, eq8 {:.1} %, eq9 {:.1} %, dubins {:.1} %  (eq7+eq8 {:.1} %)",
        pct(counts.eq7, c),
        pct(counts.eq8, c),
        pct(counts.eq9, c),
        pct(counts.dubins, c),
        pct(counts.eq7 + counts.eq8, c)
    );
    let l = last.total();
    println!("  {l} last segments (free heading): eq6 {:.1} %, dubins {:.1} %", pct(last.eq6, l), pct(last.dubins, l));
    let line = |name: &str, v: &mut Vec<f64>| {
        let (m, p90, mx) = stats(v);
        println!(
            "  {name:<34} n {:>6}: median {:>6.2} %, p90 {:>6.2} %, max {:>6.1} % longer than Dubins",
            v.len(),
            100.0 * (m - 1.0),
            100.0 * (p90 - 1.0),
            100.0 * (mx - 1.0)
        );
    };
    line("segments to a pose", &mut ratios);
    for (name, v) in ["eq6", "eq7", "eq8", "eq9", "dubins (pose)", "dubins (point)"].iter().zip(by_kind.iter_mut()) {
        line(name, v);
    }
    line("whole trajectory vs Dubins chain", &mut chain_ratios);
}

/// Pose pairs 100–2000 m apart, headings within ±90° of the chord (waypoint crossings).
fn forward_pairs(seed: u64) -> Vec<(Pose, Pose)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..PAIRS)
        .map(|_| {
            let a = Vec2::new(rng.random_range(0.0..8000.0), rng.random_range(0.0..6000.0));
            let d = rng.random_range(100.0..2000.0);
            let dir = rng.random_range(-PI..PI);
            let b = a + Vec2::from_heading(dir) * d;
            (
                Pose::new(a, dir + rng.random_range(-FRAC_PI_2..FRAC_PI_2)),
                Pose::new(b, dir + rng.random_range(-FRAC_PI_2..FRAC_PI_2)),
            )
        })
        .collect()
}

/// Pose pairs 100–2000 m apart, uniformly random headings.
fn random_pairs(seed: u64) -> Vec<(Pose, Pose)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..PAIRS)
        .map(|_| {
            let a = Vec2::new(rng.random_range(0.0..8000.0), rng.random_range(0.0..6000.0));
            let d = rng.random_range(100.0..2000.0);
            let b = a + Vec2::from_heading(rng.random_range(-PI..PI)) * d;
            (Pose::new(a, rng.random_range(-PI..PI)), Pose::new(b, rng.random_range(-PI..PI)))
        })
        .collect()
}

/// Consecutive pose pairs of emulated planner paths.
fn layout_pairs() -> Vec<(Pose, Pose)> {
    let mut out = Vec::new();
    for r in layouts(40, 11) {
        let mut a = r.start;
        for w in &r.waypoints {
            out.push((a, w.pose()));
            a = w.pose();
        }
    }
    out
}

#[divan::bench]
fn segment_to_pose_forward(bencher: Bencher) {
    let pairs = forward_pairs(1);
    bencher.counter(ItemsCount::new(pairs.len())).bench(|| {
        for &(a, b) in &pairs {
            black_box(segment_to_pose(black_box(a), black_box(b), R_MIN));
        }
    });
}

#[divan::bench]
fn segment_to_pose_random_headings(bencher: Bencher) {
    let pairs = random_pairs(2);
    bencher.counter(ItemsCount::new(pairs.len())).bench(|| {
        for &(a, b) in &pairs {
            black_box(segment_to_pose(black_box(a), black_box(b), R_MIN));
        }
    });
}

#[divan::bench]
fn segment_to_pose_planner_paths(bencher: Bencher) {
    let pairs = layout_pairs();
    bencher.counter(ItemsCount::new(pairs.len())).bench(|| {
        for &(a, b) in &pairs {
            black_box(segment_to_pose(black_box(a), black_box(b), R_MIN));
        }
    });
}

#[divan::bench]
fn segment_to_point_forward(bencher: Bencher) {
    let pairs = forward_pairs(3);
    bencher.counter(ItemsCount::new(pairs.len())).bench(|| {
        for &(a, b) in &pairs {
            black_box(segment_to_point(black_box(a), black_box(b.position), R_MIN));
        }
    });
}

#[divan::bench]
fn dubins_shortest_random(bencher: Bencher) {
    let pairs = random_pairs(4);
    bencher.counter(ItemsCount::new(pairs.len())).bench(|| {
        for &(a, b) in &pairs {
            black_box(dubins_shortest(black_box(a), black_box(b), R_MIN));
        }
    });
}

#[divan::bench]
fn generate_planner_trajectories(bencher: Bencher) {
    let routes = layouts(10, 13);
    bencher.counter(ItemsCount::new(routes.len())).bench(|| {
        for r in &routes {
            black_box(Trajectory::generate(r.start, &r.waypoints, r.target, R_MIN));
        }
    });
}
