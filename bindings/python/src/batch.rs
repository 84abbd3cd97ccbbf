//! `uavcoop._core.Batch`: a prepared Monte Carlo batch (issue 12), run in chunks. The Python
//! function `uavcoop.batch` drives it locally or as Ray tasks.

use crate::scenario::{PyScenario, extract};
use crate::{args, errors};
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use std::sync::Arc;
use uavcoop::batch::{Batch, BatchError, BatchSpec, Policy, Sweep};
use uavcoop::scenario::Scenario;

/// A prepared batch: the scenario, runs per point and policy, seed, policies and sweeps, with
/// each (point, policy)'s t = 0 plan and lossless mission computed once. Run `i` is a pure
/// function of these inputs and `i`, so any split of `0..len(batch)` into chunks, run anywhere,
/// concatenates to the same records. Pickles as its inputs (a Ray worker prepares its own copy).
#[pyclass(name = "Batch", module = "uavcoop", frozen)]
pub struct PyBatch {
    scenario: Arc<Scenario>,
    /// Inputs as given, for pickling.
    runs: u64,
    seed: u64,
    policies: Vec<String>,
    sweeps: Vec<String>,
    batch: Batch,
}

fn batch_error(e: BatchError) -> PyErr {
    if e.is_input() { errors::input(e) } else { errors::internal(e) }
}

#[pymethods]
impl PyBatch {
    /// `Batch(scenario, runs, seed=0, policies=("eq3", "nearest", "spread"), sweeps=())`;
    /// `sweeps` are the CLI's `--sweep` strings (`"alpha=0:1:0.1"`, `"kappa=2e5"`).
    #[new]
    #[pyo3(signature = (scenario, runs, seed = None, policies = None, sweeps = None))]
    fn new(
        py: Python<'_>,
        scenario: &Bound<'_, PyAny>,
        runs: &Bound<'_, PyAny>,
        seed: Option<&Bound<'_, PyAny>>,
        policies: Option<Vec<String>>,
        sweeps: Option<Vec<String>>,
    ) -> PyResult<Self> {
        let s = extract(scenario)?;
        let runs = args::count(runs, "runs", usize::MAX)? as u64;
        let seed = seed.map_or(Ok(0), |x| args::unsigned(x, "seed"))?;
        let policies = policies.unwrap_or_else(|| Policy::ALL.iter().map(|p| p.to_string()).collect());
        let sweeps = sweeps.unwrap_or_default();
        let parsed_policies = policies
            .iter()
            .map(|p| p.trim().parse::<Policy>().map_err(|e| errors::refuse("policies", e)))
            .collect::<PyResult<Vec<_>>>()?;
        let parsed_sweeps =
            sweeps.iter().map(|w| w.parse::<Sweep>()).collect::<Result<Vec<_>, _>>().map_err(batch_error)?;
        let spec = BatchSpec { runs, seed, policies: parsed_policies, sweeps: parsed_sweeps };
        let batch = py.detach(|| Batch::new(&s, spec)).map_err(batch_error)?;
        Ok(PyBatch { scenario: s, runs, seed, policies, sweeps, batch })
    }

    /// Total runs: parameter points × policies × runs.
    fn __len__(&self) -> usize {
        self.batch.len() as usize
    }

    /// The swept parameters' names, in sweep order (the runs' parameter columns).
    #[getter]
    fn parameters(&self) -> Vec<&'static str> {
        self.batch.spec().sweeps.iter().map(|w| w.param.as_str()).collect()
    }

    /// Runs `start..stop` as dicts in index order (the columns of runs.csv). `threads`: the
    /// size of a thread pool for this call (default: the global pool); results never depend
    /// on it. The GIL is released while running.
    #[pyo3(signature = (start, stop, threads = None))]
    fn run_range<'py>(
        &self,
        py: Python<'py>,
        start: &Bound<'py, PyAny>,
        stop: &Bound<'py, PyAny>,
        threads: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let len = self.batch.len() as usize;
        let (a, b) = (args::count(start, "start", len)? as u64, args::count(stop, "stop", len)? as u64);
        if a > b {
            return Err(errors::refuse("stop", format!("{b} is below start = {a}")));
        }
        let threads = threads.map(|t| args::count(t, "threads", 1024)).transpose()?;
        let records = py
            .detach(|| match threads {
                Some(n) if n > 0 => match rayon::ThreadPoolBuilder::new().num_threads(n).build() {
                    Ok(pool) => pool.install(|| self.batch.run_range(a..b)),
                    Err(e) => Err(BatchError::Spec(format!("threads = {n}: {e}"))),
                },
                _ => self.batch.run_range(a..b),
            })
            .map_err(batch_error)?;
        errors::as_json(py, &records)
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let me = slf.get();
        let py = slf.py();
        let args = (PyScenario { inner: me.scenario.clone() }, me.runs, me.seed, me.policies.clone(), me.sweeps.clone());
        Ok((slf.get_type().into_any(), args.into_pyobject(py)?))
    }

    fn __repr__(&self) -> String {
        format!(
            "Batch({:?}: {} runs = {} points x {} policies x {} runs, seed {})",
            self.scenario.name,
            self.batch.len(),
            self.batch.points().len(),
            self.policies.len(),
            self.runs,
            self.seed
        )
    }
}
