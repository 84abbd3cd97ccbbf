//! Min-cost flow for a fixed set of used targets: successive shortest paths, one UAV at a time.
//!
//! The network: each assignable UAV supplies one unit; UAV `i` → target `j` costs `c_ij`; target
//! `j` → sink carries the load `m(j)`. Two load models:
//!
//! - [`Loads::Convex`] (solver): each target of the set must get at least one UAV, and the
//!   `k`-th UAV beyond the first costs the marginal `g(k+1) − g(k)` of the force term. The
//!   first unit is a demand arc of cost `−BIG` (lexicographically: any path that meets an unmet
//!   demand beats any that does not, then real cost decides), so the shortest path ends at a
//!   target with load 0 whenever one is reachable. The marginals are increasing for `k ≥ 1`
//!   (`g` is convex there), so one arc per increment, filled in order, represents the convex
//!   cost exactly.
//! - [`Loads::Bounded`] (pattern table): target `j` takes between `demand[j]` and `cap[j]` UAVs
//!   (with `demand = cap` summing to the number of UAVs, a transportation problem). Units below
//!   the demand cost `−BIG` as the first unit of `Convex` does; within each target the unit
//!   costs are non-decreasing, so the rule "end at the cheapest target short of its demand if
//!   one is reachable, else at the cheapest one below its cap" is successive shortest paths on
//!   the full network.
//!
//! Successive shortest paths, adding UAVs one at a time, keep the flow optimal for the UAVs
//! added so far (the residual graph has no negative cycle), so the final flow is optimal.
//! Paths never pass through the sink, so they run on the *target graph*: an arc `a → b` for
//! every UAV `q` now on `a`, cost `c_qb − c_qa` (move `q` from `a` to `b`); a path from the new
//! UAV `u` is `u → j_1 → … → j_k`, ending with one more UAV on `j_k`. Shortest paths use
//! Dijkstra with node potentials (reduced costs ≥ 0; the potentials are the previous
//! distances, capped for unreached nodes), dense, `O(k²)` per UAV for `k` targets, plus
//! `O(m(a)·k)` to refresh the arcs out of each target on the path. Dijkstra's predecessor tree
//! is acyclic, so rounding noise in reduced costs can at worst make a path suboptimal by
//! rounding, never loop.

/// How target loads are constrained and charged.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Loads<'a> {
    /// At least one UAV per target, then convex marginals `marginal[m] = g(m+1) − g(m)`
    /// (indexed by the current load `m ≥ 1`).
    Convex { marginal: &'a [f64] },
    /// Between `demand[k]` and `cap[k]` UAVs on the `k`-th target of the set, no load cost (the
    /// pattern table's relaxation). Units below the demand are charged `−BIG` as for
    /// [`Loads::Convex`]: a path ends at a target short of its demand whenever one is reachable.
    Bounded { demand: &'a [usize], cap: &'a [usize] },
}

const NONE: usize = usize::MAX;

/// Reusable buffers for [`FlowWork::solve`]. No allocation once warmed up.
#[derive(Default, Debug)]
pub(crate) struct FlowWork {
    cl: Vec<f64>,       // local costs, n_uavs × k
    asg: Vec<usize>,    // local target of each local UAV, NONE if not yet added
    load: Vec<usize>,   // per local target
    members: Vec<Vec<usize>>,
    w: Vec<f64>,        // k × k arc costs
    warg: Vec<usize>,   // k × k UAV realising the arc
    pot: Vec<f64>,
    dist: Vec<f64>,
    pred: Vec<usize>,
    pred_uav: Vec<usize>,
    done: Vec<bool>,
    touched: Vec<bool>,
}

impl FlowWork {
    /// Assigns every UAV of `uavs` to a target of `set`, minimising path cost plus the load
    /// cost of `loads`. `cost` is the row-major `n_rows × m` matrix (`+∞` = not allowed).
    /// On success writes the chosen target (a global index) of each UAV, in `uavs` order, to
    /// `out` and returns true; returns false when the set admits no feasible assignment.
    pub(crate) fn solve(
        &mut self,
        cost: &[f64],
        m: usize,
        uavs: &[usize],
        set: &[usize],
        loads: Loads<'_>,
        out: &mut [usize],
    ) -> bool {
        let k = set.len();
        let nu = uavs.len();
        if k == 0 {
            return nu == 0;
        }
        self.cl.clear();
        for &i in uavs {
            let row = &cost[i * m..(i + 1) * m];
            self.cl.extend(set.iter().map(|&j| row[j]));
        }
        reset(&mut self.asg, nu, NONE);
        reset(&mut self.load, k, 0);
        self.members.resize_with(k, Vec::new);
        for mem in &mut self.members[..k] {
            mem.clear();
        }
        reset(&mut self.w, k * k, f64::INFINITY);
        reset(&mut self.warg, k * k, NONE);
        reset(&mut self.pot, k, 0.0);
        reset(&mut self.dist, k, 0.0);
        reset(&mut self.pred, k, NONE);
        reset(&mut self.pred_uav, k, NONE);
        reset(&mut self.done, k, false);
        reset(&mut self.touched, k, false);

        for u in 0..nu {
            // Dijkstra on reduced costs from the new UAV u.
            let cu = &self.cl[u * k..(u + 1) * k];
            for t in 0..k {
                self.dist[t] = cu[t] - self.pot[t];
                self.pred[t] = NONE;
                self.done[t] = false;
            }
            loop {
                let mut a = NONE;
                let mut best = f64::INFINITY;
                for t in 0..k {
                    if !self.done[t] && self.dist[t] < best {
                        best = self.dist[t];
                        a = t;
                    }
                }
                if a == NONE {
                    break;
                }
                self.done[a] = true;
                if self.members[a].is_empty() {
                    continue;
                }
                let da = self.dist[a] + self.pot[a];
                for b in 0..k {
                    if self.done[b] {
                        continue;
                    }
                    let wab = self.w[a * k + b];
                    if wab < f64::INFINITY {
                        let nd = da + wab - self.pot[b];
                        if nd < self.dist[b] {
                            self.dist[b] = nd;
                            self.pred[b] = a;
                            self.pred_uav[b] = self.warg[a * k + b];
                        }
                    }
                }
            }
            // Choose where the path ends.
            let mut end = NONE;
            let mut best = f64::INFINITY;
            match loads {
                Loads::Convex { marginal } => {
                    for t in 0..k {
                        if self.load[t] == 0 && self.dist[t] < f64::INFINITY {
                            let d = self.dist[t] + self.pot[t];
                            if d < best {
                                best = d;
                                end = t;
                            }
                        }
                    }
                    if end == NONE {
                        for t in 0..k {
                            if self.dist[t] < f64::INFINITY {
                                let d = self.dist[t] + self.pot[t] + marginal[self.load[t]];
                                if d < best {
                                    best = d;
                                    end = t;
                                }
                            }
                        }
                    }
                }
                Loads::Bounded { demand, cap } => {
                    for pass in [true, false] {
                        for t in 0..k {
                            let open = if pass { self.load[t] < demand[t] } else { self.load[t] < cap[t] };
                            if open && self.dist[t] < f64::INFINITY {
                                let d = self.dist[t] + self.pot[t];
                                if d < best {
                                    best = d;
                                    end = t;
                                }
                            }
                        }
                        if end != NONE {
                            break;
                        }
                    }
                }
            }
            if end == NONE {
                return false;
            }
            // New potentials: the real distances, unreached nodes raised by the largest one.
            let mut dmax: f64 = 0.0;
            for t in 0..k {
                if self.dist[t] < f64::INFINITY {
                    dmax = dmax.max(self.dist[t]);
                }
            }
            for t in 0..k {
                self.pot[t] += if self.dist[t] < f64::INFINITY { self.dist[t] } else { dmax };
            }
            // Augment: walk back from `end`, moving UAVs one target forward.
            self.load[end] += 1;
            let mut b = end;
            loop {
                self.touched[b] = true;
                let a = self.pred[b];
                if a == NONE {
                    self.asg[u] = b;
                    self.members[b].push(u);
                    break;
                }
                let q = self.pred_uav[b];
                let pos = self.members[a].iter().position(|&x| x == q);
                if let Some(pos) = pos {
                    self.members[a].swap_remove(pos);
                }
                self.asg[q] = b;
                self.members[b].push(q);
                b = a;
            }
            // Refresh the arcs out of every touched target.
            for a in 0..k {
                if !self.touched[a] {
                    continue;
                }
                self.touched[a] = false;
                let row = &mut self.w[a * k..(a + 1) * k];
                let rarg = &mut self.warg[a * k..(a + 1) * k];
                row.fill(f64::INFINITY);
                rarg.fill(NONE);
                for &q in &self.members[a] {
                    let cq = &self.cl[q * k..(q + 1) * k];
                    let base = cq[a];
                    for b in 0..k {
                        if b != a && cq[b] < f64::INFINITY {
                            let d = cq[b] - base;
                            if d < row[b] {
                                row[b] = d;
                                rarg[b] = q;
                            }
                        }
                    }
                }
            }
        }
        if let Loads::Convex { .. } = loads {
            if self.load[..k].contains(&0) {
                return false;
            }
        }
        if let Loads::Bounded { demand, .. } = loads {
            if self.load[..k].iter().zip(demand).any(|(&l, &d)| l < d) {
                return false;
            }
        }
        for u in 0..nu {
            out[u] = set[self.asg[u]];
        }
        true
    }
}

fn reset<T: Clone>(v: &mut Vec<T>, n: usize, x: T) {
    v.clear();
    v.resize(n, x);
}
