//! `uavcoop.plan()`, `Plan` and `Route`.

use crate::scenario::{PyScenario, extract};
use crate::{args, errors};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use std::sync::Arc;
use uavcoop::assignment::{Solver, TableOptions};
use uavcoop::decide::{DecideError, MissionPlan, PlanOptions, Route};
use uavcoop::export::json::{self, AssignmentDoc, RouteDoc};
use uavcoop::export::svg::{self, FigureOptions};
use uavcoop::scenario::Scenario;

/// Most samples one `Route.sample` call returns (24 bytes each): 10 million, 240 MB.
pub const MAX_ROUTE_SAMPLES: f64 = 1e7;

/// Plan a scenario's t = 0 decision (SPEC §3–§5), exactly as `uavcoop plan` does: paths,
/// costs, the Eq. 3 assignment with its per-pattern table (paper Fig. 9), trajectories.
///
/// `solver`: "exact" (default) or "brute". `pattern_budget`: seconds for the pattern table
/// (default 5; `float("inf")` computes every row). The GIL is released while planning.
#[pyfunction]
#[pyo3(signature = (scenario, solver = None, pattern_budget = None))]
pub fn plan(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
    solver: Option<&Bound<'_, PyAny>>,
    pattern_budget: Option<&Bound<'_, PyAny>>,
) -> PyResult<PyPlan> {
    let s = extract(scenario)?;
    let opts = PlanOptions { solver: solver_arg(solver)?, patterns: budget_arg(pattern_budget)? };
    let p = py.detach(|| uavcoop::decide::plan_mission_with(&s, &opts)).map_err(decide_error)?;
    Ok(PyPlan { inner: Arc::new(p) })
}

/// The `solver` argument: "exact" (default) or "brute".
pub fn solver_arg(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Solver> {
    let Some(obj) = obj else { return Ok(Solver::default()) };
    let name: String = obj
        .cast::<PyString>()
        .map_err(|_| errors::refuse("solver", "must be \"exact\" or \"brute\""))?
        .to_string();
    name.parse::<Solver>().map_err(|e| errors::refuse("solver", e))
}

/// The `pattern_budget` argument: seconds ≥ 0, infinity for no limit.
pub fn budget_arg(obj: Option<&Bound<'_, PyAny>>) -> PyResult<TableOptions> {
    let Some(obj) = obj else { return Ok(TableOptions::default()) };
    let x: f64 = obj.extract().map_err(|_| errors::refuse("pattern_budget", "must be a number of seconds"))?;
    if x.is_nan() || x < 0.0 {
        return Err(errors::refuse("pattern_budget", format!("{x} must be >= 0 s (inf: no limit)")));
    }
    Ok(TableOptions::with_budget_s(x))
}

/// A decision error: the input's fault → `ScenarioError`; a failed trajectory check → a bug.
pub fn decide_error(e: DecideError) -> PyErr {
    if e.is_input() { errors::input(e) } else { errors::internal(e) }
}

/// The t = 0 plan of a scenario (what plan.json holds).
#[pyclass(name = "Plan", module = "uavcoop", frozen)]
pub struct PyPlan {
    pub inner: Arc<MissionPlan>,
}

impl PyPlan {
    fn assignment_doc(&self) -> Option<AssignmentDoc> {
        let p = &*self.inner;
        AssignmentDoc::new(&p.scenario, &p.decision, &p.patterns, p.patterns_missing.as_ref(), p.solver)
    }
}

#[pymethods]
impl PyPlan {
    /// The scenario as understood.
    #[getter]
    fn scenario(&self) -> PyScenario {
        PyScenario::new(self.inner.scenario.clone())
    }

    /// Per-pair costs as N × M float64 arrays (rows = UAVs, columns = targets, scenario order):
    /// `threat`, `length` (m), `mu_threat`, `mu_length` (normalised); NaN = unreachable.
    #[getter]
    fn costs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = &self.inner.decision.paths.costs;
        let d = PyDict::new(py);
        for (name, m) in [("threat", &c.threat), ("length", &c.length), ("mu_threat", &c.mu_threat), ("mu_length", &c.mu_length)] {
            d.set_item(name, matrix(py, c.n_uavs, c.n_targets, m))?;
        }
        Ok(d)
    }

    /// The optimal assignment: per UAV (scenario order) its target id, None where unassigned.
    #[getter]
    fn assignment(&self) -> Vec<Option<String>> {
        match self.assignment_doc() {
            Some(a) => a.targets,
            None => vec![None; self.inner.scenario.uavs.len()],
        }
    }

    /// Eq. 3 at the optimum (None when no UAV reaches any target).
    #[getter]
    fn objective(&self) -> Option<f64> {
        self.assignment_doc().map(|a| a.objective)
    }

    /// The per-pattern table (paper Fig. 9): dicts as plan.json's `assignment.patterns`
    /// (`pattern`, `targets`, `objective`, and `not_computed` for rows the budget left out).
    #[getter]
    fn patterns<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let rows = self.assignment_doc().map(|a| a.patterns).unwrap_or_default();
        errors::as_json(py, &rows)
    }

    /// One `Route` per routed UAV, in scenario order.
    #[getter]
    fn routes(&self) -> Vec<PyRoute> {
        (0..self.inner.decision.routes.len()).map(|index| PyRoute { plan: self.inner.clone(), index }).collect()
    }

    /// Stage wall times (s), as plan.json's `timings`.
    #[getter]
    fn timings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        errors::as_json(py, &self.inner.timings)
    }

    /// Notes on the plan a user must know about (as plan.json's `notes`).
    #[getter]
    fn notes(&self) -> Vec<String> {
        json::plan_notes(&self.inner)
    }

    /// plan.json as text: the bytes `uavcoop plan` writes for this scenario (apart from
    /// `timings`).
    fn to_json(&self, py: Python<'_>) -> String {
        let p = self.inner.clone();
        py.detach(move || String::from_utf8(json::plan_json(&p)).unwrap_or_default())
    }

    /// Paper Fig. 10 (planned trajectories over the triangulation) as SVG, for Jupyter.
    fn _repr_svg_(&self, py: Python<'_>) -> String {
        let p = self.inner.clone();
        py.detach(move || svg::fig10_trajectories(&p, &FigureOptions::default()))
    }

    fn __repr__(&self) -> String {
        let p = &*self.inner;
        format!(
            "Plan({:?}: {} routes, objective {}, {:.3} s)",
            p.scenario.name,
            p.decision.routes.len(),
            self.objective().map_or_else(|| "None".to_owned(), |o| format!("{o:.6}")),
            p.timings.total
        )
    }
}

/// An N × M float64 array from row-major optional values (None → NaN).
pub fn matrix<'py>(py: Python<'py>, n: usize, m: usize, v: &[Option<f64>]) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = v.iter().map(|x| x.unwrap_or(f64::NAN)).collect();
    Array2::from_shape_vec((n, m), flat).expect("N × M costs").into_pyarray(py)
}

/// One UAV's route: its target, waypoints and trajectory (plan.json's `routes[i]`).
#[pyclass(name = "Route", module = "uavcoop", frozen)]
pub struct PyRoute {
    /// The plan holding the route (shared, not copied).
    plan: Arc<MissionPlan>,
    /// Its index in the plan's routes.
    index: usize,
}

impl PyRoute {
    fn route(&self) -> &Route {
        &self.plan.decision.routes[self.index]
    }

    fn scenario(&self) -> &Scenario {
        &self.plan.scenario
    }
}

#[pymethods]
impl PyRoute {
    /// The UAV's id.
    #[getter]
    fn uav(&self) -> &str {
        &self.scenario().uavs[self.route().uav].id
    }

    /// The target's id.
    #[getter]
    fn target(&self) -> &str {
        &self.scenario().targets[self.route().target].id
    }

    /// Waypoints as a (k, 2) float64 array: where the trajectory crosses each portal (m).
    #[getter]
    fn waypoints<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let w = &self.route().waypoints;
        let flat: Vec<f64> = w.iter().flat_map(|w| [w.position.x, w.position.y]).collect();
        Array2::from_shape_vec((w.len(), 2), flat).expect("k × 2").into_pyarray(py)
    }

    /// Waypoints as dicts, as in plan.json (`position`, `edge`, `window`, `midpoint`,
    /// `heading`, and `lat_lon` with a scenario origin).
    #[getter]
    fn waypoint_details<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        errors::as_json(py, &RouteDoc::new(self.scenario(), self.route()).waypoints)
    }

    /// Trajectory pieces as dicts, as in plan.json (`kind`, `start`, `heading`, `length`,
    /// `curvature`, `construction`, ...).
    #[getter]
    fn pieces<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        errors::as_json(py, &RouteDoc::new(self.scenario(), self.route()).trajectory)
    }

    /// Trajectory length (m).
    #[getter]
    fn length(&self) -> f64 {
        self.route().trajectory.length()
    }

    /// Quality figures, as plan.json's `quality`.
    #[getter]
    fn quality<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        errors::as_json(py, &self.route().quality)
    }

    /// Keep-out figures, as plan.json's `keep_out`.
    #[getter]
    fn keep_out<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        errors::as_json(py, &self.route().keep_out)
    }

    /// The trajectory sampled every `step` metres of arc length, both ends included: an
    /// (n, 3) float64 array of x, y (m), heading (rad). Exact poses, not interpolated.
    fn sample<'py>(&self, py: Python<'py>, step: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let step = args::real(step, "step")?;
        if step <= 0.0 {
            return Err(errors::refuse("step", format!("{step} must be > 0 (m)")));
        }
        let n = (self.route().trajectory.length() / step).ceil() + 1.0;
        if n > MAX_ROUTE_SAMPLES {
            return Err(errors::refuse(
                "step",
                format!("{step} m would give {n:.0} samples of a {:.0} m trajectory; at most {MAX_ROUTE_SAMPLES:.0}", self.length()),
            ));
        }
        let samples = self.route().trajectory.sample(step);
        let flat: Vec<f64> = samples.iter().flat_map(|(_, p)| [p.position.x, p.position.y, p.heading]).collect();
        Ok(Array2::from_shape_vec((samples.len(), 3), flat).expect("n × 3").into_pyarray(py))
    }

    fn __repr__(&self) -> String {
        format!(
            "Route({} -> {}: {} waypoints, {} pieces, {:.1} m)",
            self.uav(),
            self.target(),
            self.route().waypoints.len(),
            self.route().trajectory.pieces().len(),
            self.length()
        )
    }
}
