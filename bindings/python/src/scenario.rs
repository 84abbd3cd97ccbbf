//! `uavcoop.Scenario`, `paper_scenario()` and `generate()`.

use crate::{args, errors};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use std::path::PathBuf;
use std::sync::Arc;
use uavcoop::generate::{GenerateParams, MAX_ITEMS};
use uavcoop::geom::Vec2;
use uavcoop::scenario::{self, Format, RawScenario, Scenario};

/// A validated mission scenario (the scenario file of FORMATS.md).
///
/// Build one with `Scenario.load(path)`, `Scenario.from_toml(text)`, `Scenario.from_json(text)`,
/// `Scenario.from_dict(d)`, `uavcoop.paper_scenario()` or `uavcoop.generate(...)`. Bad input
/// raises `uavcoop.ScenarioError` with the CLI's message (field and, for text, line).
#[pyclass(name = "Scenario", module = "uavcoop", frozen)]
#[derive(Clone)]
pub struct PyScenario {
    pub inner: Arc<Scenario>,
}

impl PyScenario {
    pub fn new(s: Scenario) -> Self {
        PyScenario { inner: Arc::new(s) }
    }
}

#[pymethods]
impl PyScenario {
    /// Load a scenario file: JSON when the name ends in `.json`, else TOML.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let s = py.detach(|| scenario::load_file(&path)).map_err(|e| errors::scenario(&e))?;
        Ok(Self::new(s))
    }

    /// A scenario from TOML text.
    #[staticmethod]
    fn from_toml(py: Python<'_>, text: &str) -> PyResult<Self> {
        let s = py.detach(|| scenario::load_str(text, Format::Toml)).map_err(|e| errors::scenario(&e))?;
        Ok(Self::new(s))
    }

    /// A scenario from JSON text (the scenario file's structure, or the `scenario` section of a
    /// plan.json).
    #[staticmethod]
    fn from_json(py: Python<'_>, text: &str) -> PyResult<Self> {
        let s = py.detach(|| scenario::load_str(text, Format::Json)).map_err(|e| errors::scenario(&e))?;
        Ok(Self::new(s))
    }

    /// A scenario from a dict with the scenario file's structure (as `to_dict()` returns it).
    /// Refusals name the field (`uav[2].speed`); a dict has no lines.
    #[staticmethod]
    fn from_dict(d: &Bound<'_, PyAny>) -> PyResult<Self> {
        if !d.is_instance_of::<PyDict>() {
            return Err(errors::input(format!(
                "a scenario dict was expected, not {}",
                args::type_name(d)
            )));
        }
        let mut de = pythonize::Depythonizer::from_object(d);
        let raw: RawScenario = serde_path_to_error::deserialize(&mut de).map_err(|e| {
            let path = e.path().to_string();
            let field = (path != ".").then_some(path);
            let message = match &field {
                Some(f) => format!("{f}: {}", e.inner()),
                None => e.inner().to_string(),
            };
            errors::scenario(&scenario::ScenarioError { field, line: None, column: None, message, file: None })
        })?;
        let s = Scenario::validate(raw).map_err(|e| errors::scenario(&e))?;
        Ok(Self::new(s))
    }

    /// The scenario as a dict: the file's structure with defaults filled and headings in
    /// radians (the `scenario` section of plan.json). `Scenario.from_dict` reads it back.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        errors::as_json(py, &*self.inner)
    }

    /// The scenario as TOML text (what `uavcoop generate` writes).
    fn to_toml(&self) -> String {
        self.inner.to_toml_string()
    }

    /// The scenario as JSON text (the `scenario` section of plan.json).
    fn to_json(&self) -> String {
        String::from_utf8(uavcoop::export::json::to_bytes(&*self.inner)).unwrap_or_default()
    }

    /// The scenario's name.
    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }

    /// UAV ids, in scenario order.
    #[getter]
    fn uav_ids(&self) -> Vec<String> {
        self.inner.uavs.iter().map(|u| u.id.clone()).collect()
    }

    /// Target ids, in scenario order.
    #[getter]
    fn target_ids(&self) -> Vec<String> {
        self.inner.targets.iter().map(|t| t.id.clone()).collect()
    }

    /// Known threats as an (m, 3) float64 array: x, y (m), strength.
    #[getter]
    fn threats<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let t = &self.inner.threats;
        let flat: Vec<f64> = t.iter().flat_map(|t| [t.position.x, t.position.y, t.strength]).collect();
        Array2::from_shape_vec((t.len(), 3), flat).expect("m × 3").into_pyarray(py)
    }

    /// The region as `((x_min, y_min), (x_max, y_max))` (m).
    #[getter]
    fn region(&self) -> ((f64, f64), (f64, f64)) {
        let r = &self.inner.region;
        ((r.min.x, r.min.y), (r.max.x, r.max.y))
    }

    /// Remarks on how the input was read (e.g. an ignored key), as the CLI prints them.
    #[getter]
    fn notes(&self) -> Vec<String> {
        self.inner.notes.clone()
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.extract::<PyRef<'_, PyScenario>>().is_ok_and(|o| *o.inner == *self.inner)
    }

    fn __repr__(&self) -> String {
        let s = &self.inner;
        format!(
            "Scenario({:?}: {} UAVs, {} targets, {} threats, {} pop-ups, trajectory = {})",
            s.name,
            s.uavs.len(),
            s.targets.len(),
            s.threats.len(),
            s.popups.len(),
            s.planner.trajectory.as_str()
        )
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        // Pickled as its JSON text (Ray ships scenarios to workers this way).
        let from_json = slf.get_type().getattr("from_json")?;
        Ok((from_json, (slf.get().to_json(),)))
    }
}

/// A scenario given as a `Scenario` or as a path / TOML text is not accepted implicitly:
/// functions take `Scenario` objects only, and say so.
pub fn extract<'py>(obj: &Bound<'py, PyAny>) -> PyResult<Arc<Scenario>> {
    if let Ok(s) = obj.extract::<PyRef<'_, PyScenario>>() {
        return Ok(s.inner.clone());
    }
    let hint = if obj.is_instance_of::<PyString>() { " (load a file with uavcoop.Scenario.load(path))" } else { "" };
    Err(errors::refuse(
        "scenario",
        format!(
            "a uavcoop.Scenario was expected, not {}{hint}",
            args::type_name(obj)
        ),
    ))
}

/// The paper's mission (SPEC §8), the default of every CLI command.
#[pyfunction]
pub fn paper_scenario() -> PyScenario {
    PyScenario::new(scenario::paper())
}

/// A seeded random scenario: the same as `uavcoop generate` for the same arguments.
/// `size` is the region's (width, height) in m (default 8000 × 6000).
#[pyfunction]
#[pyo3(signature = (*, uavs, targets, threats, popups = None, seed = None, size = None))]
pub fn generate(
    py: Python<'_>,
    uavs: &Bound<'_, PyAny>,
    targets: &Bound<'_, PyAny>,
    threats: &Bound<'_, PyAny>,
    popups: Option<&Bound<'_, PyAny>>,
    seed: Option<&Bound<'_, PyAny>>,
    size: Option<&Bound<'_, PyAny>>,
) -> PyResult<PyScenario> {
    let defaults = GenerateParams::default();
    let size = match size {
        None => defaults.size,
        Some(obj) => {
            let pair: Vec<Bound<'_, PyAny>> = obj
                .try_iter()
                .and_then(|it| it.collect())
                .map_err(|_| errors::refuse("size", "must be a pair (width, height) of numbers (m)"))?;
            if pair.len() != 2 {
                return Err(errors::refuse("size", format!("must be a pair (width, height), not {} numbers", pair.len())));
            }
            Vec2::new(args::real(&pair[0], "size[0]")?, args::real(&pair[1], "size[1]")?)
        }
    };
    let p = GenerateParams {
        uavs: args::count(uavs, "uavs", MAX_ITEMS)?,
        targets: args::count(targets, "targets", MAX_ITEMS)?,
        threats: args::count(threats, "threats", MAX_ITEMS)?,
        popups: popups.map_or(Ok(0), |p| args::count(p, "popups", MAX_ITEMS))?,
        seed: seed.map_or(Ok(0), |s| args::unsigned(s, "seed"))?,
        size,
        ..defaults
    };
    let s = py.detach(|| uavcoop::generate::generate(&p)).map_err(errors::input)?;
    Ok(PyScenario::new(s))
}
