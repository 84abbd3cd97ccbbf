//! `uavcoop.simulate()`, `Simulation` and `write_figures()`.

use crate::plan::{PyPlan, solver_arg};
use crate::scenario::{PyScenario, extract};
use crate::{args, errors};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::sync::Arc;
use uavcoop::export::svg::{self, FigureOptions};
use uavcoop::export;
use uavcoop::sim::{DEFAULT_MAX_RECORD_THREATS, DEFAULT_MAX_SAMPLES, SimError, SimOptions, SimResult};

/// Fly the mission (SPEC §6) exactly as `uavcoop simulate` does: pop-up threats, replans,
/// strikes, reassignments. `max_samples` and `max_record_threats` are the CLI's limits
/// (`--max-samples`, `--max-record-threats`); a run that would pass one raises
/// `ScenarioError`. The GIL is released while simulating.
#[pyfunction]
#[pyo3(signature = (scenario, solver = None, max_samples = None, max_record_threats = None))]
pub fn simulate(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
    solver: Option<&Bound<'_, PyAny>>,
    max_samples: Option<&Bound<'_, PyAny>>,
    max_record_threats: Option<&Bound<'_, PyAny>>,
) -> PyResult<PySimulation> {
    let s = extract(scenario)?;
    let limit = |obj: Option<&Bound<'_, PyAny>>, name: &str, default: u64| match obj {
        None => Ok(default),
        Some(o) => args::unsigned(o, name),
    };
    let opts = SimOptions {
        solver: solver_arg(solver)?,
        max_samples: limit(max_samples, "max_samples", DEFAULT_MAX_SAMPLES)?,
        max_record_threats: limit(max_record_threats, "max_record_threats", DEFAULT_MAX_RECORD_THREATS)?,
        ..SimOptions::default()
    };
    let r = py.detach(|| uavcoop::sim::simulate(&s, &opts)).map_err(sim_error)?;
    Ok(PySimulation { inner: Arc::new(r), plan: Default::default() })
}

fn sim_error(e: SimError) -> PyErr {
    match e {
        SimError::Decide(d) => crate::plan::decide_error(d),
        other => errors::input(other),
    }
}

/// A finished mission simulation (what sim.json holds).
#[pyclass(name = "Simulation", module = "uavcoop", frozen)]
pub struct PySimulation {
    pub inner: Arc<SimResult>,
    /// The t = 0 plan as a `Plan`, copied out of the result on first access.
    plan: std::sync::OnceLock<Arc<uavcoop::decide::MissionPlan>>,
}

#[pymethods]
impl PySimulation {
    /// The scenario.
    #[getter]
    fn scenario(&self) -> PyScenario {
        PyScenario::new(self.inner.scenario.clone())
    }

    /// The t = 0 plan.
    #[getter]
    fn plan(&self) -> PyPlan {
        PyPlan { inner: self.plan.get_or_init(|| Arc::new(self.inner.initial.clone())).clone() }
    }

    /// Every event, in order, as dicts exactly as sim.json's `events` (`kind`, `t`, ...).
    #[getter]
    fn events<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        errors::as_json(py, &export::sim::event_docs(&self.inner))
    }

    /// Per UAV id (scenario order): its track as an (n, 4) float64 array of t (s), x, y (m),
    /// heading (rad), sampled every `simulation.sample_dt` and at every event.
    #[getter]
    fn tracks<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (u, tr) in self.inner.scenario.uavs.iter().zip(&self.inner.tracks) {
            let flat: Vec<f64> = tr.iter().flat_map(|x| [x.t, x.pose.position.x, x.pose.position.y, x.pose.heading]).collect();
            let a: Bound<'py, PyArray2<f64>> = Array2::from_shape_vec((tr.len(), 4), flat).expect("n × 4").into_pyarray(py);
            d.set_item(&u.id, a)?;
        }
        Ok(d)
    }

    /// The summary, as sim.json's `summary` (status, end_time, destroyed, hits, flown,
    /// exposure, fate).
    #[getter]
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        errors::as_json(py, &export::sim::summary_doc(&self.inner))
    }

    /// Notes on the mission a user must know about (as the CLI warns).
    #[getter]
    fn notes(&self) -> Vec<String> {
        self.inner.notes()
    }

    /// sim.json as text: the bytes `uavcoop simulate` writes (apart from `timings` and
    /// `compute_s`/`report_s`).
    fn to_json(&self, py: Python<'_>) -> String {
        let r = self.inner.clone();
        py.detach(move || String::from_utf8(export::sim::sim_json(&r)).unwrap_or_default())
    }

    /// Paper Fig. 11 (updated against initial trajectories after a pop-up) as SVG, for Jupyter.
    fn _repr_svg_(&self, py: Python<'_>) -> String {
        let r = self.inner.clone();
        py.detach(move || svg::fig11_replan(&r, &FigureOptions::default()))
    }

    fn __repr__(&self) -> String {
        let r = &*self.inner;
        format!(
            "Simulation({:?}: {} events, ended at {:.1} s: {})",
            r.scenario.name,
            r.events.len(),
            r.summary.end_time,
            r.summary.status.reason()
        )
    }
}

/// Write the SVG figures the CLI writes into `out_dir` (created if missing), atomically each:
/// for a `Plan` paper Figs. 2, 3, 8, 9, 10 (as `uavcoop plan`); for a `Simulation` those of
/// its t = 0 plan and Fig. 11 (as `uavcoop mission`). Returns the paths written.
#[pyfunction]
#[pyo3(signature = (result, out_dir, heat_map = false))]
pub fn write_figures(py: Python<'_>, result: &Bound<'_, PyAny>, out_dir: PathBuf, heat_map: bool) -> PyResult<Vec<PathBuf>> {
    let o = FigureOptions { heat_map, ..FigureOptions::default() };
    let files: Vec<(String, Vec<u8>)> = if let Ok(p) = result.cast::<PyPlan>() {
        let p = p.get().inner.clone();
        py.detach(|| named(svg::plan_figures(&p, &o)))
    } else if let Ok(r) = result.cast::<PySimulation>() {
        let r = r.get().inner.clone();
        py.detach(|| {
            let mut f = named(svg::plan_figures(&r.initial, &o));
            f.extend(named(svg::sim_figures(&r, &o)));
            f
        })
    } else {
        return Err(errors::refuse("result", "must be a uavcoop.Plan or uavcoop.Simulation"));
    };
    py.detach(|| export::write_all(&out_dir, &files))
        .map_err(|e| errors::refuse("out_dir", format!("{}: cannot write: {e}", out_dir.display())))?;
    Ok(files.iter().map(|(n, _)| out_dir.join(n)).collect())
}

fn named(v: Vec<(&'static str, String)>) -> Vec<(String, Vec<u8>)> {
    v.into_iter().map(|(n, s)| (n.to_owned(), s.into_bytes())).collect()
}
