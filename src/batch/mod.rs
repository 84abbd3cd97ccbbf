//! Monte Carlo missions with attrition (issue 12): many seeded runs of one scenario, over a grid
//! of parameter points and assignment policies, with their statistics.
//!
//! # What a run is
//!
//! A batch has `points × policies × runs` runs. The parameter points are the Cartesian product
//! of the [`Sweep`]s (the first sweep varies slowest); with no sweep there is one point, the
//! scenario itself. Run `index` is
//! `index = (point · P + k) · runs + run` for the `k`-th policy of [`BatchSpec::policies`] (`P`
//! of them). Each run is a pure function of the scenario, the point, the policy and its seed
//! ([`run_seed`]): the mission of `uavcoop simulate` on the scenario with the point's values,
//! the policy's assignments, and the attrition draws of that seed ([`crate::sim::attrition`]).
//! The scenario must have an `[attrition]` table or sweep `kappa` (without either every run is
//! the same deterministic mission; allowed, and the statistics say so).
//!
//! # Cost
//!
//! The t = 0 plan and the mission without losses ([`Baseline`]) are computed once per
//! parameter point and policy (once per distinct `alpha`, `beta` and policy: a `kappa` sweep
//! shares them); a run resumes from the baseline's last state before its first loss or miss.
//!
//! # Determinism
//!
//! [`Batch::run_range`] runs in parallel (rayon) and returns the records in index order, so the
//! result does not depend on the thread count, and the records of consecutive chunks
//! concatenated are those of the whole range. Shards ([`Shard`]) are such chunks.

pub mod output;
pub mod plot;
pub mod stats;

pub use crate::assignment::Policy;
pub use stats::{SummaryRow, summarize, wilson_interval};

use crate::assignment::{Solver, TableOptions};
use crate::decide::{PlanOptions, plan_mission_by};
use crate::scenario::{Attrition, Scenario};
use crate::sim::attrition::{Baseline, Draws};
use crate::sim::{EndStatus, SimError, SimOptions, Summary, UavFate};
use rayon::prelude::*;
use serde::Serialize;
use serde::ser::{SerializeMap, Serializer};
use std::fmt;
use std::ops::Range;
use std::str::FromStr;
use std::sync::Arc;

/// Most points one sweep may have.
pub const MAX_SWEEP_POINTS: usize = 10_000;
/// Most parameter points of a batch (the product of its sweeps).
pub const MAX_POINTS: usize = 100_000;
/// Most runs of a batch (points × policies × runs).
pub const MAX_RUNS: u64 = 1 << 40;
/// Relative slack (of the step) with which a sweep's end is reached: `0:1:0.1` has 11 points
/// although `10 · 0.1` is not exactly 1 in floating point.
pub const SWEEP_END_SLACK: f64 = 1e-9;
/// Significant digits a sweep value keeps (`0.1 · 3` is written 0.3, not 0.30000000000000004).
pub const SWEEP_DIGITS: usize = 12;

/// A parameter a batch may sweep.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Param {
    /// `weights.alpha` (Eq. 2 and Eq. 3), ≥ 0.
    Alpha,
    /// `weights.beta` (Eq. 2 and Eq. 3), ≥ 0.
    Beta,
    /// `attrition.kappa` (hazard per unit of exposure), ≥ 0.
    Kappa,
}

impl Param {
    /// Every parameter.
    pub const ALL: [Param; 3] = [Param::Alpha, Param::Beta, Param::Kappa];

    /// The name used in sweep strings and column headers.
    pub fn as_str(self) -> &'static str {
        match self {
            Param::Alpha => "alpha",
            Param::Beta => "beta",
            Param::Kappa => "kappa",
        }
    }

    /// Set this parameter of `s` to `value` (a `kappa` without an `[attrition]` table creates
    /// one with `p_kill = 1`, seed 0).
    pub fn apply(self, s: &mut Scenario, value: f64) {
        match self {
            Param::Alpha => s.weights.alpha = value,
            Param::Beta => s.weights.beta = value,
            Param::Kappa => {
                let a = s.attrition.get_or_insert(Attrition { kappa: value, p_kill: 1.0, seed: 0 });
                a.kappa = value;
            }
        }
    }
}

impl fmt::Display for Param {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Why a batch was refused or failed.
#[derive(Debug, thiserror::Error)]
pub enum BatchError {
    /// A bad `--sweep` string.
    #[error("--sweep {text:?}: {why}")]
    Sweep {
        /// The string.
        text: String,
        /// What is wrong and how to write it.
        why: String,
    },
    /// A bad specification (policies, runs, shards, sizes).
    #[error("{0}")]
    Spec(String),
    /// A simulation failed.
    #[error(transparent)]
    Sim(#[from] SimError),
}

impl BatchError {
    /// Whether this is a refusal of the input (exit code 2) rather than an internal failure.
    pub fn is_input(&self) -> bool {
        match self {
            BatchError::Sweep { .. } | BatchError::Spec(_) => true,
            BatchError::Sim(SimError::Decide(d)) => d.is_input(),
            BatchError::Sim(_) => true,
        }
    }
}

/// One swept parameter and its values, from `name=start:stop:step` (inclusive of `stop`, to
/// [`SWEEP_END_SLACK`] of the step) or `name=value`.
#[derive(Clone, Debug, PartialEq)]
pub struct Sweep {
    /// The parameter.
    pub param: Param,
    /// Its values, ascending.
    pub values: Vec<f64>,
    /// The string it was parsed from.
    pub text: String,
}

/// `x` rounded to [`SWEEP_DIGITS`] significant digits.
fn round_sig(x: f64) -> f64 {
    format!("{:.*e}", SWEEP_DIGITS - 1, x).parse().unwrap_or(x)
}

impl FromStr for Sweep {
    type Err = BatchError;
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let bad = |why: String| BatchError::Sweep { text: text.to_owned(), why };
        let form = "write name=start:stop:step (e.g. alpha=0:1:0.1) or name=value";
        let (name, range) = text.split_once('=').ok_or_else(|| bad(format!("no `=`; {form}")))?;
        let param = Param::ALL.into_iter().find(|p| p.as_str() == name.trim()).ok_or_else(|| {
            bad(format!("unknown parameter {:?}; expected alpha, beta or kappa", name.trim()))
        })?;
        let num = |what: &str, v: &str| -> Result<f64, BatchError> {
            let x: f64 = v.trim().parse().map_err(|_| bad(format!("{what} {:?} is not a number; {form}", v.trim())))?;
            if !x.is_finite() {
                return Err(bad(format!("{what} = {x} must be a finite number")));
            }
            Ok(x)
        };
        let parts: Vec<&str> = range.split(':').collect();
        let values = match parts.as_slice() {
            [v] => vec![num("value", v)?],
            [a, b, c] => {
                let (start, stop, step) = (num("start", a)?, num("stop", b)?, num("step", c)?);
                if !(step > 0.0) {
                    return Err(bad(format!("step = {step} must be > 0")));
                }
                if stop < start {
                    return Err(bad(format!("stop = {stop} is below start = {start}; a sweep runs upwards")));
                }
                let n = ((stop - start) / step + SWEEP_END_SLACK).floor();
                if !(n < MAX_SWEEP_POINTS as f64) {
                    return Err(bad(format!(
                        "{} points; at most {MAX_SWEEP_POINTS} per sweep (use a larger step)",
                        if n.is_finite() { format!("{}", n + 1.0) } else { "too many".to_owned() }
                    )));
                }
                (0..=n as usize).map(|k| round_sig(start + k as f64 * step)).collect()
            }
            _ => return Err(bad(format!("{} `:`-separated parts; {form}", parts.len()))),
        };
        if let Some(x) = values.iter().find(|&&x| x < 0.0) {
            return Err(bad(format!("{param} = {x} must be >= 0")));
        }
        Ok(Sweep { param, values, text: text.to_owned() })
    }
}

/// The slice `i` of `k` (1-based: `1/3`, `2/3`, `3/3`) of a batch's runs: contiguous and
/// disjoint, together all of them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Shard {
    /// Which slice, `1..=count`.
    pub index: u64,
    /// How many slices.
    pub count: u64,
}

impl Shard {
    /// The run indices of this slice of `len` runs: `[len·(i−1)/k, len·i/k)`.
    pub fn range(&self, len: u64) -> Range<u64> {
        let at = |i: u64| (len as u128 * i as u128 / self.count as u128) as u64;
        at(self.index - 1)..at(self.index)
    }
}

impl FromStr for Shard {
    type Err = BatchError;
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let bad = |why: &str| BatchError::Spec(format!("--shard {text:?}: {why}"));
        let (i, k) = text.split_once('/').ok_or_else(|| bad("write i/K, e.g. 2/8 (the 2nd of 8 slices)"))?;
        let i: u64 = i.trim().parse().map_err(|_| bad("i is not a whole number"))?;
        let k: u64 = k.trim().parse().map_err(|_| bad("K is not a whole number"))?;
        if k == 0 || i == 0 || i > k {
            return Err(bad("need 1 <= i <= K (slices are numbered from 1)"));
        }
        Ok(Shard { index: i, count: k })
    }
}

/// What to run: runs per point and policy, the seed, the policies, the sweeps.
#[derive(Clone, Debug, PartialEq)]
pub struct BatchSpec {
    /// Runs per parameter point and policy, ≥ 1.
    pub runs: u64,
    /// The batch seed `S` of [`run_seed`].
    pub seed: u64,
    /// The policies, in output order (at least one, each once).
    pub policies: Vec<Policy>,
    /// The swept parameters (each at most once).
    pub sweeps: Vec<Sweep>,
}

/// SplitMix64's output function of `x` (Steele, Lea & Flood 2014): add the golden gamma, then
/// two xor-shift-multiply rounds.
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of run `run` of policy `policy` at point `point` of a batch seeded `seed`:
/// `h(h(h(h(S) ^ point) ^ code) ^ run)` with `h` = [`splitmix64`] and `code` the policy's fixed
/// number (eq3 0, nearest 1, spread 2), so a run's seed does not depend on which other policies
/// or how many runs the batch has, nor on any iteration order.
pub fn run_seed(seed: u64, point: u64, policy: Policy, run: u64) -> u64 {
    let code = match policy {
        Policy::Eq3 => 0,
        Policy::Nearest => 1,
        Policy::Spread => 2,
    };
    splitmix64(splitmix64(splitmix64(splitmix64(seed) ^ point) ^ code) ^ run)
}

/// The outcome of one run: a row of `runs.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct RunRecord {
    /// Parameter point index.
    pub point: u64,
    /// Policy.
    pub policy: Policy,
    /// Run number within its point and policy, `0..runs`.
    pub run: u64,
    /// The run's attrition seed ([`run_seed`]).
    pub seed: u64,
    /// The swept parameters' values at the point, in sweep order.
    pub params: Vec<(Param, f64)>,
    /// Targets destroyed.
    pub targets_destroyed: u32,
    /// Every target destroyed.
    pub success: bool,
    /// Mission end time (s).
    pub end_time: f64,
    /// UAVs lost to the threats.
    pub uavs_lost: u32,
    /// Exposure summed over the UAVs (strength · s / m⁴).
    pub exposure_total: f64,
}

impl RunRecord {
    fn new(point: u64, policy: Policy, run: u64, seed: u64, params: Vec<(Param, f64)>, s: &Summary) -> RunRecord {
        RunRecord {
            point,
            policy,
            run,
            seed,
            params,
            targets_destroyed: s.destroyed.iter().filter(|d| d.is_some()).count() as u32,
            success: s.status == EndStatus::Completed,
            end_time: s.end_time,
            uavs_lost: s.fate.iter().filter(|&&f| f == UavFate::Lost).count() as u32,
            exposure_total: s.exposure.iter().sum(),
        }
    }
}

/// Serialises as a flat map in the `runs.csv` column order: `point, policy, run, seed`, one key
/// per swept parameter, then the outcome.
impl Serialize for RunRecord {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(9 + self.params.len()))?;
        m.serialize_entry("point", &self.point)?;
        m.serialize_entry("policy", &self.policy)?;
        m.serialize_entry("run", &self.run)?;
        m.serialize_entry("seed", &self.seed)?;
        for (p, v) in &self.params {
            m.serialize_entry(p.as_str(), v)?;
        }
        m.serialize_entry("targets_destroyed", &self.targets_destroyed)?;
        m.serialize_entry("success", &self.success)?;
        m.serialize_entry("end_time", &self.end_time)?;
        m.serialize_entry("uavs_lost", &self.uavs_lost)?;
        m.serialize_entry("exposure_total", &self.exposure_total)?;
        m.end()
    }
}

/// The prepared state of one (parameter point, policy): its scenario and baseline.
struct Cell {
    /// The attrition model at this point (`None`: no losses, every strike hits).
    model: Option<Attrition>,
    /// Index into [`Batch::baselines`].
    baseline: usize,
}

/// A prepared batch: the scenario, the spec, and per parameter point and policy the t = 0 plan
/// and the mission without losses, from which every run resumes.
pub struct Batch {
    spec: BatchSpec,
    /// Per point: the swept values.
    points: Vec<Vec<(Param, f64)>>,
    /// Per (point, policy), index `point · P + k`.
    cells: Vec<Cell>,
    baselines: Vec<Baseline>,
    n_uavs: usize,
}

/// The options of every batch run: no tracks, records or report figures.
fn run_options(policy: Policy) -> SimOptions {
    SimOptions { policy, record: false, solver: Solver::Exact, ..SimOptions::default() }
}

impl Batch {
    /// Check the spec and prepare every parameter point and policy (in parallel): their t = 0
    /// plans and missions without losses.
    pub fn new(scenario: &Scenario, spec: BatchSpec) -> Result<Batch, BatchError> {
        if spec.runs == 0 {
            return Err(BatchError::Spec("--runs must be >= 1".into()));
        }
        if spec.policies.is_empty() {
            return Err(BatchError::Spec("give at least one policy (eq3, nearest, spread)".into()));
        }
        for (k, p) in spec.policies.iter().enumerate() {
            if spec.policies[..k].contains(p) {
                return Err(BatchError::Spec(format!("policy {p} given twice")));
            }
        }
        for (k, w) in spec.sweeps.iter().enumerate() {
            if spec.sweeps[..k].iter().any(|v| v.param == w.param) {
                return Err(BatchError::Spec(format!("--sweep {}: {} is swept twice", w.text, w.param)));
            }
        }
        let n_points = spec.sweeps.iter().try_fold(1usize, |n, w| n.checked_mul(w.values.len()).filter(|&n| n <= MAX_POINTS));
        let n_points = n_points.ok_or_else(|| {
            BatchError::Spec(format!("the sweeps make more than {MAX_POINTS} parameter points; sweep fewer values"))
        })?;
        let total = (n_points as u128) * spec.policies.len() as u128 * spec.runs as u128;
        if total > MAX_RUNS as u128 {
            return Err(BatchError::Spec(format!("{total} runs; at most {MAX_RUNS}")));
        }
        // Points: mixed radix, the last sweep fastest.
        let points: Vec<Vec<(Param, f64)>> = (0..n_points)
            .map(|mut p| {
                let mut v = vec![(Param::Alpha, 0.0); spec.sweeps.len()];
                for (k, w) in spec.sweeps.iter().enumerate().rev() {
                    v[k] = (w.param, w.values[p % w.values.len()]);
                    p /= w.values.len();
                }
                v
            })
            .collect();
        // One baseline per distinct (alpha, beta, policy): kappa changes only the draws.
        let mut keys: Vec<(u64, u64, Policy)> = Vec::new();
        let mut cells = Vec::with_capacity(points.len() * spec.policies.len());
        let mut scenarios: Vec<Scenario> = Vec::new();
        for values in &points {
            let mut s = scenario.clone();
            for &(param, v) in values {
                param.apply(&mut s, v);
            }
            for &policy in &spec.policies {
                let key = (s.weights.alpha.to_bits(), s.weights.beta.to_bits(), policy);
                let baseline = match keys.iter().position(|k| *k == key) {
                    Some(b) => b,
                    None => {
                        keys.push(key);
                        scenarios.push(s.clone());
                        keys.len() - 1
                    }
                };
                cells.push(Cell { model: s.attrition, baseline });
            }
        }
        let no_table = TableOptions { budget: Some(std::time::Duration::ZERO), list_limit: 0 };
        let baselines = scenarios
            .into_par_iter()
            .zip(keys.into_par_iter())
            .map(|(s, (_, _, policy))| {
                let opts = run_options(policy);
                let plan = plan_mission_by(&s, &PlanOptions { solver: opts.solver, patterns: no_table }, policy)
                    .map_err(SimError::from)?;
                Ok(Baseline::new(Arc::new(s), &opts, plan)?)
            })
            .collect::<Result<Vec<_>, BatchError>>()?;
        Ok(Batch { spec, points, cells, baselines, n_uavs: scenario.uavs.len() })
    }

    /// How many exposure integrals the runs so far took from their baselines instead of
    /// computing them ([`Baseline::integrals_taken`]; a diagnostic).
    pub fn integrals_taken(&self) -> u64 {
        self.baselines.iter().map(Baseline::integrals_taken).sum()
    }

    /// The spec.
    pub fn spec(&self) -> &BatchSpec {
        &self.spec
    }

    /// The swept values of every parameter point, in point order.
    pub fn points(&self) -> &[Vec<(Param, f64)>] {
        &self.points
    }

    /// Total number of runs: points × policies × runs.
    pub fn len(&self) -> u64 {
        self.cells.len() as u64 * self.spec.runs
    }

    /// Whether the batch has no run (never: runs ≥ 1 and one point at least).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The (point, policy index, run) of run `index`.
    pub fn locate(&self, index: u64) -> (u64, usize, u64) {
        let (cell, run) = (index / self.spec.runs, index % self.spec.runs);
        let p = self.spec.policies.len() as u64;
        (cell / p, (cell % p) as usize, run)
    }

    /// Run `index` (< [`Batch::len`]): a pure function of the scenario, the spec and the index.
    pub fn run(&self, index: u64) -> Result<RunRecord, BatchError> {
        if index >= self.len() {
            return Err(BatchError::Spec(format!("run index {index} out of range 0..{}", self.len())));
        }
        let (point, k, run) = self.locate(index);
        let policy = self.spec.policies[k];
        let cell = &self.cells[(point as usize) * self.spec.policies.len() + k];
        let seed = run_seed(self.spec.seed, point, policy, run);
        let baseline = &self.baselines[cell.baseline];
        let summary = match &cell.model {
            Some(model) => baseline.run(Draws::new(model, seed, self.n_uavs))?,
            None => baseline.outcome().clone(),
        };
        Ok(RunRecord::new(point, policy, run, seed, self.points[point as usize].clone(), &summary))
    }

    /// The runs of `range`, in index order (in parallel; the same records whatever the thread
    /// count, and chunks of a range concatenated give the whole range).
    pub fn run_range(&self, range: Range<u64>) -> Result<Vec<RunRecord>, BatchError> {
        self.run_range_with(range, &|| {})
    }

    /// [`Batch::run_range`], calling `tick` after every run (from any thread).
    pub fn run_range_with(&self, range: Range<u64>, tick: &(dyn Fn() + Sync)) -> Result<Vec<RunRecord>, BatchError> {
        range
            .into_par_iter()
            .map(|i| {
                let r = self.run(i);
                tick();
                r
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sweeps_parse_and_refuse_clearly() {
        let w: Sweep = "alpha=0:1:0.1".parse().unwrap();
        assert_eq!(w.param, Param::Alpha);
        assert_eq!(w.values.len(), 11);
        assert_eq!(w.values[3], 0.3);
        assert_eq!(*w.values.last().unwrap(), 1.0);
        assert_eq!("kappa=2.5e8".parse::<Sweep>().unwrap().values, vec![2.5e8]);
        for (text, says) in [
            ("alpha=1:0:0.1", "below start"),
            ("alpha=0:1:0", "step = 0 must be > 0"),
            ("alpha=0:1:-0.1", "must be > 0"),
            ("foo=0:1:0.1", "unknown parameter \"foo\""),
            ("alpha=NaN:1:0.1", "must be a finite number"),
            ("alpha=0:nan:0.1", "must be a finite number"),
            ("alpha=0:1:1e-9", "at most 10000 per sweep"),
            ("alpha=0:1e300:1e-300", "at most 10000 per sweep"),
            ("alpha", "no `=`"),
            ("alpha=0:1", "2 `:`-separated parts"),
            ("alpha=x", "is not a number"),
            ("beta=-1", "must be >= 0"),
        ] {
            let e = text.parse::<Sweep>().unwrap_err().to_string();
            assert!(e.contains(says) && e.contains(text), "{text}: {e}");
        }
    }

    #[test]
    fn shards_cover_the_runs_disjointly() {
        for len in [0u64, 1, 2, 7, 100, 1001] {
            for k in 1..=7u64 {
                let mut next = 0;
                for i in 1..=k {
                    let r = Shard { index: i, count: k }.range(len);
                    assert_eq!(r.start, next);
                    next = r.end;
                }
                assert_eq!(next, len);
            }
        }
        assert!("0/3".parse::<Shard>().is_err() && "4/3".parse::<Shard>().is_err() && "1/0".parse::<Shard>().is_err());
        assert_eq!("2/3".parse::<Shard>().unwrap(), Shard { index: 2, count: 3 });
    }

    #[test]
    fn run_seeds_are_documented_splitmix_chains() {
        // SplitMix64 reference value (seed 0, first output): 0xE220A8397B1DCDAF.
        assert_eq!(splitmix64(0), 0xE220_A839_7B1D_CDAF);
        let a = run_seed(1, 2, Policy::Nearest, 3);
        assert_eq!(a, splitmix64(splitmix64(splitmix64(splitmix64(1) ^ 2) ^ 1) ^ 3));
        assert_ne!(a, run_seed(1, 2, Policy::Spread, 3));
        assert_ne!(a, run_seed(1, 3, Policy::Nearest, 3));
    }
}
