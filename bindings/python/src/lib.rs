//! `uavcoop._core`: the Python binding of the uavcoop library (PyO3, abi3).
//!
//! A thin layer: every call converts its arguments (refusing bad ones with
//! [`errors::ScenarioError`], never with PyO3's own `OverflowError`/`TypeError`), releases the
//! GIL, calls the library exactly as the CLI does, and builds numpy arrays straight from the Rust
//! results (no JSON round trip). The pure-Python package `uavcoop` (python/uavcoop) re-exports
//! these names and adds what is easier in Python (pandas, Ray).

mod args;
mod batch;
mod errors;
mod field;
mod plan;
mod scenario;
mod sim;

use pyo3::prelude::*;

/// The extension module.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("ScenarioError", py.get_type::<errors::ScenarioError>())?;
    m.add_class::<scenario::PyScenario>()?;
    m.add_class::<plan::PyPlan>()?;
    m.add_class::<plan::PyRoute>()?;
    m.add_class::<sim::PySimulation>()?;
    m.add_class::<batch::PyBatch>()?;
    m.add_function(wrap_pyfunction!(scenario::paper_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::generate, m)?)?;
    m.add_function(wrap_pyfunction!(plan::plan, m)?)?;
    m.add_function(wrap_pyfunction!(sim::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(field::threat_cost, m)?)?;
    m.add_function(wrap_pyfunction!(sim::write_figures, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
