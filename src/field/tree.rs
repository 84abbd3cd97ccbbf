//! The kd-tree of threats with per-node multipole moments, and the certified traversal.
//!
//! See the module docs of [`crate::field`] for the method and the error proof; this file holds the
//! data layout and the arithmetic.

use super::kernel::Kernel;
use crate::geom::Vec2;
use crate::scenario::Threat;
use rayon::prelude::*;

/// Largest multipole order `q` (per variable: the expansion keeps `n, m <= q`).
pub(crate) const ORDER: usize = 10;
/// Number of stored moments `M_nm`, `0 <= m <= n <= ORDER`.
const NCOEF: usize = (ORDER + 1) * (ORDER + 2) / 2;
/// Most threats in a leaf.
const LEAF_SIZE: usize = 32;
/// Largest `tau = R / |p - c|` at which a node may be expanded; nearer nodes are opened.
const TAU_MAX: f64 = 0.75;
/// Relative inflation of each node radius, so that `|delta_k| <= R` survives rounding.
const RADIUS_INFLATION: f64 = 1.0 + 1e-12;
/// Cost of one multipole coefficient in units of one direct term (measured on the `bench plan`
/// workload with the AVX2 kernels, approximate; only speed depends on it).
const COEF_COST: usize = 2;
/// Most points in a group of [`Tree::eval_group`].
pub(crate) const GROUP: usize = super::kernel::MANY;
/// Inflation of a group's radius and deflation of a centre distance, so that the computed
/// `d_min = |b - c| - rho` stays below every `|p - c|` despite rounding (a few `u` each).
const GROUP_INFLATION: f64 = 1.0 + 1e-12;
/// See [`GROUP_INFLATION`].
const GROUP_DEFLATION: f64 = 1.0 - 1e-12;
/// Deepest possible tree: median splits halve the count, so depth <= log2(n) + 1 < 64.
const STACK: usize = 64;

/// Index of `M_nm` (`m <= n`) in a node's moment block (complex numbers, interleaved re/im).
#[inline(always)]
const fn idx(n: usize, m: usize) -> usize {
    n * (n + 1) / 2 + m
}

#[derive(Clone, Copy, Debug)]
struct Node {
    /// Expansion centre `c` (m): the centre of the node's bounding box.
    cx: f64,
    cy: f64,
    /// `R`: an upper bound of `|w_k - c|` over the node's threats (m).
    radius: f64,
    /// Scale of the stored moments (m): `radius`, or 1 when the radius is 0.
    scale: f64,
    /// `S`: total strength of the node.
    strength: f64,
    /// `W_q = sum_k s_k (|w_k - c| / R)^(q+1)` for `q = 0..=ORDER` (inflated for rounding): the
    /// effective strength of the order-`q` truncation bound (module docs of [`crate::field`]).
    weight: [f64; ORDER + 1],
    /// Threat range `start..end` in tree order.
    start: u32,
    end: u32,
    /// Index of the second child (the first child is `self + 1`); 0 for a leaf.
    right: u32,
}

/// Diagnostics of one query (see [`super::ThreatField::cost_stats`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct QueryStats {
    /// Tree nodes popped from the traversal stack.
    pub nodes_visited: usize,
    /// Nodes summed with a multipole expansion.
    pub expansions: usize,
    /// Threat terms summed directly (tree and side list).
    pub direct_terms: usize,
    /// Whether the fast pass missed its certificate and the provable pass ran.
    pub fallback: bool,
}

/// How a traversal shares the error budget among nodes.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(crate) enum Budget {
    /// Heuristic shares `KAPPA * tau^2` of `eps * J_low`; certified only by the final check.
    Fast,
    /// Provable shares: `(eps * J_low - E) * S_node / S_unvisited`; the final check always holds.
    Provable,
    /// Heuristic shares `KAPPA * tau^2` of a fixed absolute budget (the `eps` argument, in the
    /// units of `J`): for threshold decisions, where the error only has to be small against the
    /// threshold. Nothing is certified but `|est - J| <= err` and `low <= J` (as always).
    Absolute,
}

/// How a group traversal ([`Tree::eval_group`]) shares its error budget: as [`Budget::Fast`]
/// (with the group's smallest running `low`) or as [`Budget::Absolute`].
#[derive(Clone, Copy, PartialEq)]
pub(crate) enum GroupBudget {
    /// `eps`: relative, shares `KAPPA tau^2 eps low`.
    Fast(f64),
    /// `eps`: absolute (units of `J`), shares `KAPPA tau^2 eps`; the traversal stops once every
    /// point's `low` is above `stop_above`.
    Absolute { eps: f64, stop_above: f64 },
}

impl GroupBudget {
    /// Whether an absolute traversal stops here, every point's `low` past `stop_above`; if so,
    /// with `sp` nodes left unvisited, the outcomes are marked incomplete (only `low` counts).
    #[inline(always)]
    fn stops(self, acc: &mut [Outcome], sp: usize) -> bool {
        let GroupBudget::Absolute { stop_above, .. } = self else { return false };
        if !acc.iter().all(|o| o.low > stop_above) {
            return false;
        }
        if sp > 0 {
            acc.iter_mut().for_each(|o| o.complete = false);
        }
        true
    }
}

/// Heuristic share of the fast pass, per unit `tau^2` (tuned, not part of the proof).
const KAPPA: f64 = 0.15;
/// Heuristic share of the budget one node's rounding bound may take in the fast passes (not
/// part of the proof: the final certificate counts every node's rounding).
const ROUND_SHARE: f64 = 0.01;

/// Unit roundoff of `f64`, `u = 2^-53`.
const U: f64 = f64::EPSILON / 2.0;
/// Rounding of a direct sum of `m` terms by [`Kernel`]: within `(m + 13) u` of the real sum
/// (module docs of [`crate::field`], "Direct sums"); one more `u`, and 0.1 % for second order.
#[inline(always)]
fn direct_rounding(m: usize) -> f64 {
    (m as f64 + 14.0) * U * 1.001
}
/// Rounding of one accepted expansion of a node of `m` threats, strength `S`, radius `R`, at
/// distance `r` (absolute, units of `J`): `4 (m + 200) u S / (r - R)^4` (module docs, "Rounding").
#[inline(always)]
fn expansion_rounding(m: usize, strength: f64, r_minus_radius: f64) -> f64 {
    let d2 = r_minus_radius * r_minus_radius;
    4.0 * (m as f64 + 200.0) * U * strength / (d2 * d2)
}

/// Inflation of a computed truncation bound for its own rounding (a few dozen `u` at most).
const ERR_INFLATION: f64 = 1.0 + 1e-10;

/// Result of one traversal: estimate, certified error bound, certified lower bound.
///
/// `err` bounds the truncation and the rounding of every summed node; `low` is the sum of the
/// nodes' certified lower bounds. What is left, the rounding of these running sums themselves
/// (`summed` terms each), is applied by [`Outcome::interval`].
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Outcome {
    pub est: f64,
    pub err: f64,
    pub low: f64,
    /// Number of partial sums added into `est`, `err` and `low` (nodes and the side list).
    pub summed: u32,
    /// Whether every node was summed (false: stopped early on `low > stop_above`; then only
    /// `low` is meaningful).
    pub complete: bool,
}

impl Outcome {
    /// The outcome of a direct sum `v` of `m` terms (the side list): nothing else summed yet.
    pub(crate) fn direct(v: f64, m: usize) -> Outcome {
        let mut o = Outcome { complete: true, ..Outcome::default() };
        o.add_direct(v, m);
        o
    }

    /// Adds a node summed directly: `v` of `m` terms.
    #[inline(always)]
    fn add_direct(&mut self, v: f64, m: usize) {
        let r = direct_rounding(m);
        self.est += v;
        self.err += r * v;
        self.low += v * (1.0 - r);
        self.summed += 1;
    }

    /// Adds an expanded node: value `v`, bound `e` of its truncation and rounding, and `interval`
    /// a certified lower bound of its part of `J`.
    #[inline(always)]
    fn add_expansion(&mut self, v: f64, e: f64, interval: f64) {
        self.est += v;
        self.err += e;
        self.low += interval.max(v - e);
        self.summed += 1;
    }

    /// Relative rounding of the running sums: `summed` non-negative additions each, plus a few
    /// roundings per term of the lower bounds (`S / (r + R)^4`, `v (1 - r)`).
    #[inline]
    pub(crate) fn sum_rounding(summed: u32) -> f64 {
        (summed as f64 + 16.0) * U * 1.001
    }

    /// `[lo, hi]` containing the real `J` of the traversed threats, and `E >= |est - J|` (units
    /// of `J`). Only meaningful for a complete traversal, except `lo` (always a lower bound).
    #[inline]
    pub(crate) fn interval(&self) -> (f64, f64, f64) {
        let rho = Self::sum_rounding(self.summed);
        // est is a sum of values v_i with |v_i| <= v_i + 2 e_i: its rounding is below
        // rho (|est| + 2 err); err itself may be rounded down by rho relative.
        let e = (self.err * ERR_INFLATION * (1.0 + rho) + rho * (self.est.abs() + 2.0 * self.err)) * (1.0 + 4.0 * U);
        let low = self.low * (1.0 - rho);
        if !self.complete {
            return (low, f64::INFINITY, f64::INFINITY);
        }
        ((self.est - e).max(low), self.est + e, e)
    }

    /// Whether `|est - J| <= rel_tol J` is certified.
    #[inline]
    pub(crate) fn certified(&self, rel_tol: f64) -> bool {
        let (_, _, e) = self.interval();
        e <= rel_tol * self.low * (1.0 - Self::sum_rounding(self.summed))
    }
}

#[derive(Clone)]
pub(crate) struct Tree {
    nodes: Vec<Node>,
    /// `NCOEF` complex moments per node, `M~_nm = sum_k s_k (d_k / scale)^n conj(d_k / scale)^m`.
    moments: Vec<f64>,
    /// Threat coordinates and strengths in tree order (positive strengths only).
    xs: Vec<f64>,
    ys: Vec<f64>,
    ss: Vec<f64>,
    /// Direct-sum kernel.
    pub(crate) kernel: Kernel,
}

impl Tree {
    /// Builds the tree over the threats of positive strength; `None` when there are none.
    pub(crate) fn build(threats: &[Threat]) -> Option<Tree> {
        let mut pts: Vec<Threat> = threats.iter().copied().filter(|t| t.strength > 0.0).collect();
        if pts.is_empty() {
            return None;
        }
        let mut nodes = Vec::with_capacity(2 * pts.len() / LEAF_SIZE + 2);
        split(&mut pts, 0, &mut nodes);
        let xs: Vec<f64> = pts.iter().map(|t| t.position.x).collect();
        let ys: Vec<f64> = pts.iter().map(|t| t.position.y).collect();
        let ss: Vec<f64> = pts.iter().map(|t| t.strength).collect();
        nodes.par_iter_mut().for_each(|node| node_weights(node, &xs, &ys, &ss));
        let kernel = Kernel::detect();
        let mut moments = vec![0.0; nodes.len() * 2 * NCOEF];
        moments.par_chunks_mut(2 * NCOEF).zip(nodes.par_iter()).for_each(|(block, node)| {
            node_moments(node, &xs, &ys, &ss, block, kernel);
        });
        Some(Tree { nodes, moments, xs, ys, ss, kernel })
    }

    /// Checks the invariants the error proof relies on: children partition their parent's threat
    /// range, every threat lies within its node's radius, node strengths are the sums.
    #[cfg(test)]
    pub(crate) fn check(&self) -> Result<(), String> {
        for (i, node) in self.nodes.iter().enumerate() {
            let (a, b) = (node.start as usize, node.end as usize);
            if a >= b || b > self.xs.len() {
                return Err(format!("node {i}: bad range {a}..{b}"));
            }
            let mut s = 0.0;
            for k in a..b {
                let d = ((self.xs[k] - node.cx).powi(2) + (self.ys[k] - node.cy).powi(2)).sqrt();
                if d > node.radius {
                    return Err(format!("node {i}: threat {k} at {d} outside radius {}", node.radius));
                }
                s += self.ss[k];
            }
            for q in 0..=ORDER {
                let w: f64 = (a..b)
                    .map(|k| {
                        let d = ((self.xs[k] - node.cx).powi(2) + (self.ys[k] - node.cy).powi(2)).sqrt();
                        self.ss[k] * (d / node.radius).powi(q as i32 + 1)
                    })
                    .sum();
                if !(node.radius == 0.0 || w <= node.weight[q] * (1.0 + 1e-12)) || node.weight[q] > node.strength {
                    return Err(format!("node {i}: W_{q} = {} but the sum is {w}", node.weight[q]));
                }
            }
            if (s - node.strength).abs() > 1e-12 * s {
                return Err(format!("node {i}: strength {} != sum {s}", node.strength));
            }
            if node.right != 0 {
                let (l, r) = (&self.nodes[i + 1], &self.nodes[node.right as usize]);
                if l.start != node.start || l.end != r.start || r.end != node.end {
                    return Err(format!("node {i}: children do not partition {a}..{b}"));
                }
            } else if b - a > LEAF_SIZE {
                return Err(format!("leaf {i} holds {} threats", b - a));
            }
        }
        Ok(())
    }

    /// Number of threats in the tree.
    pub(crate) fn len(&self) -> usize {
        self.xs.len()
    }

    /// Number of nodes.
    pub(crate) fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Calls `f(position, strength)` for every threat of the tree inside the box
    /// `[x_min, y_min, x_max, y_max]` (m), in tree order. Visits only nodes whose disc meets the
    /// box: `O(log n + k)` for `k` threats in or near it.
    pub(crate) fn for_each_in_box(&self, b: [f64; 4], mut f: impl FnMut(Vec2, f64)) {
        let mut stack = [0u32; STACK];
        let mut sp = 1usize;
        while sp > 0 {
            sp -= 1;
            let node = &self.nodes[stack[sp] as usize];
            // Distance from the node's centre to the box, against its radius.
            let dx = (b[0] - node.cx).max(node.cx - b[2]).max(0.0);
            let dy = (b[1] - node.cy).max(node.cy - b[3]).max(0.0);
            if dx * dx + dy * dy > node.radius * node.radius {
                continue;
            }
            if node.right == 0 {
                for k in node.start as usize..node.end as usize {
                    let p = Vec2::new(self.xs[k], self.ys[k]);
                    if in_box(b, p) {
                        f(p, self.ss[k]);
                    }
                }
                continue;
            }
            let i = stack[sp] as usize;
            stack[sp] = node.right;
            stack[sp + 1] = (i + 1) as u32;
            sp += 2;
        }
    }

    /// Eq. 1 by direct summation over all threats of the tree.
    pub(crate) fn direct_all(&self, p: Vec2) -> f64 {
        self.kernel.direct(&self.xs, &self.ys, &self.ss, p)
    }

    /// One certified traversal, added to `start` (the side list's outcome: its value counts in
    /// `low`, which sizes the budget). The traversal stops early, with an incomplete `est` and
    /// `err` but a valid `low`, as soon as `low > stop_above`.
    pub(crate) fn eval(
        &self,
        p: Vec2,
        eps: f64,
        start: Outcome,
        budget: Budget,
        stop_above: f64,
        stats: &mut QueryStats,
    ) -> Outcome {
        let mut o = start;
        let mut unvisited = self.nodes[0].strength;
        let mut stack = [0u32; STACK];
        let mut sp = 1usize;
        while sp > 0 {
            sp -= 1;
            let i = stack[sp] as usize;
            let node = &self.nodes[i];
            stats.nodes_visited += 1;
            let count = (node.end - node.start) as usize;
            let ux = p.x - node.cx;
            let uy = p.y - node.cy;
            let r2 = ux * ux + uy * uy;
            let rr = node.radius;
            let mut cheap_direct = false;
            if rr * rr < TAU_MAX * TAU_MAX * r2 {
                // Expandable: tau = R / r < TAU_MAX.
                let r = r2.sqrt();
                let tau = rr / r;
                let inv_r4 = 1.0 / (r2 * r2);
                let round = expansion_rounding(count, node.strength, r - rr);
                // Truncation budget; rounding is checked against its own heuristic share in the
                // heuristic passes, and shares the budget in the provable one.
                let b = match budget {
                    Budget::Fast => eps * o.low * KAPPA * tau * tau,
                    Budget::Absolute => eps * KAPPA * tau * tau,
                    Budget::Provable => {
                        let share = if unvisited > 0.0 { (node.strength / unvisited).min(1.0) } else { 1.0 };
                        (eps * o.low - o.err).max(0.0) * share - round
                    }
                };
                let round_ok = match budget {
                    Budget::Fast => round <= eps * o.low * ROUND_SHARE,
                    Budget::Absolute => round <= eps * ROUND_SHARE,
                    Budget::Provable => true,
                };
                if let Some((q, e)) = if round_ok { choose_order(tau, &node.weight, inv_r4, b) } else { None } {
                    let ncoef = (q + 1) * (q + 2) / 2;
                    // Otherwise the direct sum below is cheaper (and exact).
                    cheap_direct = count <= COEF_COST * ncoef;
                    if !cheap_direct {
                        let v = self.expand(i, ux, uy, inv_r4, q);
                        let lower_interval = node.strength / ((r + rr) * (r + rr)).powi(2);
                        o.add_expansion(v, e + round, lower_interval);
                        unvisited -= node.strength;
                        stats.expansions += 1;
                        if o.low > stop_above {
                            o.complete = sp == 0;
                            break;
                        }
                        continue;
                    }
                }
            }
            if node.right == 0 || cheap_direct {
                let (a, b) = (node.start as usize, node.end as usize);
                let v = self.kernel.direct(&self.xs[a..b], &self.ys[a..b], &self.ss[a..b], p);
                o.add_direct(v, count);
                unvisited -= node.strength;
                stats.direct_terms += count;
                if o.low > stop_above {
                    o.complete = sp == 0;
                    break;
                }
                continue;
            }
            // Open: push the farther child first so that the nearer one is popped next.
            let left = i + 1;
            let right = node.right as usize;
            let dl = dist2(&self.nodes[left], p);
            let dr = dist2(&self.nodes[right], p);
            let (near, far) = if dl <= dr { (left, right) } else { (right, left) };
            stack[sp] = far as u32;
            stack[sp + 1] = near as u32;
            sp += 2;
        }
        o
    }

    /// One traversal shared by a group of nearby points `ps` (at most [`GROUP`]): every node is
    /// decided once for the whole group, with bounds valid at each of its points (module docs of
    /// [`crate::field`], "Groups of queries"). `acc[j]` enters holding the side list's part of
    /// point `j` (est = low = that part, err = 0) and leaves with the point's estimate, error
    /// bound and lower bound; what they certify is the caller's to check. With
    /// [`GroupBudget::Absolute`] the traversal stops, leaving every outcome incomplete, as soon
    /// as every point's `low` passes `stop_above`.
    pub(crate) fn eval_group(&self, ps: &[Vec2], budget: GroupBudget, acc: &mut [Outcome], stats: &mut QueryStats) {
        let g = ps.len().min(acc.len()).min(GROUP);
        let (ps, acc) = (&ps[..g], &mut acc[..g]);
        if g == 0 {
            return;
        }
        // Bounding-box centre b and a radius rho >= |p - b| for every point.
        let (mut x0, mut y0, mut x1, mut y1) = (f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
        for p in ps {
            x0 = x0.min(p.x);
            x1 = x1.max(p.x);
            y0 = y0.min(p.y);
            y1 = y1.max(p.y);
        }
        let b = Vec2::new(0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let rho = ps.iter().map(|p| p.dist2(b)).fold(0.0, f64::max).sqrt() * GROUP_INFLATION;
        let mut stack = [0u32; STACK];
        let mut sp = 1usize;
        while sp > 0 {
            sp -= 1;
            let i = stack[sp] as usize;
            let node = &self.nodes[i];
            stats.nodes_visited += 1;
            let count = (node.end - node.start) as usize;
            let rr = node.radius;
            // d_min <= |p - c| for every point of the group.
            let d_min = dist2(node, b).sqrt() * GROUP_DEFLATION - rho;
            let mut cheap_direct = false;
            if d_min > 0.0 && rr < TAU_MAX * d_min {
                let tau = rr / d_min;
                let d2 = d_min * d_min;
                let inv_r4 = 1.0 / (d2 * d2);
                // The budget of the fast pass with the smallest running `low` of the group, or the
                // absolute one of a threshold decision.
                let scale = match budget {
                    GroupBudget::Fast(eps) => eps * acc.iter().map(|o| o.low).fold(f64::INFINITY, f64::min),
                    GroupBudget::Absolute { eps, .. } => eps,
                };
                // (r - R)^-4 is largest at r = d_min: one rounding bound for every point.
                let round = expansion_rounding(count, node.strength, d_min - rr);
                let round_ok = round <= scale * ROUND_SHARE;
                let share = scale * KAPPA * tau * tau;
                if let Some((q, e)) = if round_ok { choose_order(tau, &node.weight, inv_r4, share) } else { None } {
                    let ncoef = (q + 1) * (q + 2) / 2;
                    cheap_direct = count <= COEF_COST * ncoef;
                    if !cheap_direct {
                        let mom = &self.moments[i * 2 * NCOEF..(i + 1) * 2 * NCOEF];
                        let mut vals = [0.0f64; GROUP];
                        let mut ux = [0.0f64; GROUP];
                        let mut uy = [0.0f64; GROUP];
                        for l in 0..GROUP {
                            // Lanes past the group repeat its last point (results unused).
                            let p = ps[l.min(g - 1)];
                            ux[l] = p.x - node.cx;
                            uy[l] = p.y - node.cy;
                        }
                        if !self.kernel.expand_many(mom, node.scale, &ux, &uy, g, q, &mut vals) {
                            for (p, v) in ps.iter().zip(vals.iter_mut()) {
                                let (ux, uy) = (p.x - node.cx, p.y - node.cy);
                                let r2 = ux * ux + uy * uy;
                                *v = self.expand(i, ux, uy, 1.0 / (r2 * r2), q);
                            }
                        }
                        // |p - c| + R <= d_max + R at every point: one interval bound for all.
                        let d_max = (dist2(node, b).sqrt() + rho) * GROUP_INFLATION + rr;
                        let lower_interval = node.strength / (d_max * d_max).powi(2) * GROUP_DEFLATION;
                        for (o, &v) in acc.iter_mut().zip(&vals[..g]) {
                            o.add_expansion(v, e + round, lower_interval);
                        }
                        stats.expansions += g;
                        if budget.stops(acc, sp) {
                            return;
                        }
                        continue;
                    }
                }
            }
            if node.right == 0 || cheap_direct {
                let (a, z) = (node.start as usize, node.end as usize);
                let mut vals = [0.0f64; GROUP];
                self.kernel.direct_many(&self.xs[a..z], &self.ys[a..z], &self.ss[a..z], ps, &mut vals);
                for (o, &v) in acc.iter_mut().zip(&vals[..g]) {
                    o.add_direct(v, count);
                }
                stats.direct_terms += g * count;
                if budget.stops(acc, sp) {
                    return;
                }
                continue;
            }
            let left = i + 1;
            let right = node.right as usize;
            let dl = dist2(&self.nodes[left], b);
            let dr = dist2(&self.nodes[right], b);
            let (near, far) = if dl <= dr { (left, right) } else { (right, left) };
            stack[sp] = far as u32;
            stack[sp + 1] = near as u32;
            sp += 2;
        }
    }

    /// The order-`q` expansion of node `i` at `u = p - c`: `|u|^-4 sum_{n,m<=q} a_n conj(a_m) M~_nm`
    /// with `a_n = (n + 1) w^n`, `w = scale / u`.
    #[inline]
    fn expand(&self, i: usize, ux: f64, uy: f64, inv_r4: f64, q: usize) -> f64 {
        let node = &self.nodes[i];
        let mom = &self.moments[i * 2 * NCOEF..(i + 1) * 2 * NCOEF];
        // w = scale / u = scale * conj(u) / |u|^2.
        let k = node.scale / (ux * ux + uy * uy);
        let (wr, wi) = (k * ux, -k * uy);
        let mut ar = [0.0f64; ORDER + 1];
        let mut ai = [0.0f64; ORDER + 1];
        let (mut pr, mut pi) = (1.0, 0.0);
        for n in 0..=q {
            let c = (n + 1) as f64;
            ar[n] = c * pr;
            ai[n] = c * pi;
            let t = pr * wr - pi * wi;
            pi = pr * wi + pi * wr;
            pr = t;
        }
        let mut total = 0.0;
        for n in 0..=q {
            let base = 2 * idx(n, 0);
            // acc = sum_{m<n} conj(a_m) M_nm
            let (mut sr, mut si) = (0.0, 0.0);
            for m in 0..n {
                let (mr, mi) = (mom[base + 2 * m], mom[base + 2 * m + 1]);
                sr += ar[m] * mr + ai[m] * mi;
                si += ar[m] * mi - ai[m] * mr;
            }
            let re_an_acc = ar[n] * sr - ai[n] * si;
            let mnn = mom[base + 2 * n];
            total += 2.0 * re_an_acc + (ar[n] * ar[n] + ai[n] * ai[n]) * mnn;
        }
        total * inv_r4
    }
}

/// Whether `p` lies in the box `[x_min, y_min, x_max, y_max]` (its edges included).
#[inline(always)]
pub(crate) fn in_box(b: [f64; 4], p: Vec2) -> bool {
    p.x >= b[0] && p.x <= b[2] && p.y >= b[1] && p.y <= b[3]
}

/// Squared distance from `p` to a node's centre (m^2), to order the children.
#[inline(always)]
fn dist2(node: &Node, p: Vec2) -> f64 {
    let dx = p.x - node.cx;
    let dy = p.y - node.cy;
    dx * dx + dy * dy
}

/// Smallest order `q <= ORDER` whose truncation bound `W_q r^-4 h_q(tau)` is at most `budget`,
/// with that bound. `h_q(tau) = T_q (2 / (1 - tau)^2 - T_q)`,
/// `T_q = tau^(q+1) ((q + 2) - (q + 1) tau) / (1 - tau)^2`.
#[inline]
fn choose_order(tau: f64, weight: &[f64; ORDER + 1], inv_r4: f64, budget: f64) -> Option<(usize, f64)> {
    let om = 1.0 - tau;
    let inv_om2 = 1.0 / (om * om);
    // Most rejected nodes fail even at the highest order: test it first.
    let top = tau.powi(ORDER as i32 + 1) * ((ORDER + 2) as f64 - (ORDER + 1) as f64 * tau) * inv_om2;
    if weight[ORDER] * inv_r4 * top * (2.0 * inv_om2 - top) > budget {
        return None;
    }
    let mut tp = tau; // tau^(q+1)
    for (q, &w) in weight.iter().enumerate() {
        let t = tp * ((q + 2) as f64 - (q + 1) as f64 * tau) * inv_om2;
        let e = w * inv_r4 * t * (2.0 * inv_om2 - t);
        if e <= budget {
            return Some((q, e));
        }
        tp *= tau;
    }
    None
}

/// Recursive median split on the longer side of the bounding box; pushes nodes in preorder.
fn split(pts: &mut [Threat], start: usize, nodes: &mut Vec<Node>) {
    let (mut x0, mut y0, mut x1, mut y1) = (f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
    let mut strength = 0.0;
    for t in pts.iter() {
        x0 = x0.min(t.position.x);
        x1 = x1.max(t.position.x);
        y0 = y0.min(t.position.y);
        y1 = y1.max(t.position.y);
        strength += t.strength;
    }
    let cx = 0.5 * (x0 + x1);
    let cy = 0.5 * (y0 + y1);
    let mut r2max: f64 = 0.0;
    for t in pts.iter() {
        let dx = t.position.x - cx;
        let dy = t.position.y - cy;
        r2max = r2max.max(dx * dx + dy * dy);
    }
    let radius = r2max.sqrt() * RADIUS_INFLATION;
    let me = nodes.len();
    nodes.push(Node {
        cx,
        cy,
        radius,
        scale: if radius > 0.0 { radius } else { 1.0 },
        strength,
        weight: [0.0; ORDER + 1],
        start: start as u32,
        end: (start + pts.len()) as u32,
        right: 0,
    });
    if pts.len() <= LEAF_SIZE {
        return;
    }
    let mid = pts.len() / 2;
    if x1 - x0 >= y1 - y0 {
        pts.select_nth_unstable_by(mid, |a, b| a.position.x.total_cmp(&b.position.x));
    } else {
        pts.select_nth_unstable_by(mid, |a, b| a.position.y.total_cmp(&b.position.y));
    }
    let (lo, hi) = pts.split_at_mut(mid);
    split(lo, start, nodes);
    let right = nodes.len() as u32;
    nodes[me].right = right;
    split(hi, start + mid, nodes);
}

/// Relative inflation of the computed `W_q` so that it bounds the real sum: each of its at most
/// `n` terms carries at most `ORDER + 8` roundings and the sum `n`, so `1e-9` covers `n < 10^6`
/// per node with a wide margin (a tree of more threats than that only loses the gain: the
/// weights are capped at `S`, the bound without them).
const WEIGHT_INFLATION: f64 = 1.0 + 1e-9;

/// `W_q` of one node (see [`Node::weight`]), capped at the strength `S` (`W_q <= S` holds exactly).
fn node_weights(node: &mut Node, xs: &[f64], ys: &[f64], ss: &[f64]) {
    let mut w = [0.0f64; ORDER + 1];
    if node.radius > 0.0 {
        for k in node.start as usize..node.end as usize {
            let (dx, dy) = (xs[k] - node.cx, ys[k] - node.cy);
            let x = (dx * dx + dy * dy).sqrt() / node.radius;
            let mut pw = ss[k] * x;
            for wq in w.iter_mut() {
                *wq += pw;
                pw *= x;
            }
        }
    }
    for wq in w.iter_mut() {
        *wq = (*wq * WEIGHT_INFLATION).min(node.strength);
    }
    node.weight = w;
}

/// Scaled moments of one node, summed directly over its threats (4 threats at a time in lanes,
/// the lanes added at the end in a fixed order: still a sum of the same products, so the rounding
/// bound of the module docs holds). Compiled twice, with AVX2 + FMA when the CPU has them.
fn node_moments(node: &Node, xs: &[f64], ys: &[f64], ss: &[f64], block: &mut [f64], kernel: Kernel) {
    match kernel {
        Kernel::Portable => node_moments_body(node, xs, ys, ss, block),
        // SAFETY: both exist only once `avx2` and `fma` were detected on this CPU.
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2Fma | Kernel::Avx512 => unsafe { node_moments_avx2(node, xs, ys, ss, block) },
    }
}

/// [`node_moments_body`] compiled for AVX2 + FMA.
///
/// # Safety
/// The CPU must support `avx2` and `fma`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn node_moments_avx2(node: &Node, xs: &[f64], ys: &[f64], ss: &[f64], block: &mut [f64]) {
    node_moments_body(node, xs, ys, ss, block);
}

#[inline(always)]
fn node_moments_body(node: &Node, xs: &[f64], ys: &[f64], ss: &[f64], block: &mut [f64]) {
    const L: usize = 4;
    let inv = 1.0 / node.scale;
    let mut acc = [[0.0f64; L]; 2 * NCOEF];
    let (start, end) = (node.start as usize, node.end as usize);
    let mut k = start;
    while k < end {
        let mut tr = [0.0f64; L];
        let mut ti = [0.0f64; L];
        let mut s = [0.0f64; L];
        for l in 0..L.min(end - k) {
            tr[l] = (xs[k + l] - node.cx) * inv;
            ti[l] = (ys[k + l] - node.cy) * inv;
            s[l] = ss[k + l];
        }
        // Lanes past the end have s = 0 and t = 0: they add exact zeros.
        let mut pr = [[0.0f64; L]; ORDER + 1];
        let mut pi = [[0.0f64; L]; ORDER + 1];
        let (mut a, mut b) = ([1.0f64; L], [0.0f64; L]);
        for n in 0..=ORDER {
            pr[n] = a;
            pi[n] = b;
            for l in 0..L {
                let t = a[l] * tr[l] - b[l] * ti[l];
                b[l] = a[l] * ti[l] + b[l] * tr[l];
                a[l] = t;
            }
        }
        for n in 0..=ORDER {
            let base = 2 * idx(n, 0);
            let mut snr = [0.0f64; L];
            let mut sni = [0.0f64; L];
            for l in 0..L {
                snr[l] = s[l] * pr[n][l];
                sni[l] = s[l] * pi[n][l];
            }
            for m in 0..=n {
                // s t^n conj(t^m)
                let (re, im) = acc.split_at_mut(base + 2 * m + 1);
                let (re, im) = (&mut re[base + 2 * m], &mut im[0]);
                for l in 0..L {
                    re[l] += snr[l] * pr[m][l] + sni[l] * pi[m][l];
                    im[l] += sni[l] * pr[m][l] - snr[l] * pi[m][l];
                }
            }
        }
        k += L;
    }
    for (b, a) in block.iter_mut().zip(&acc) {
        *b = (a[0] + a[1]) + (a[2] + a[3]);
    }
}
