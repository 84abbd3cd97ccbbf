//! `uavcoop.ScenarioError`: every refusal of user input, with the CLI's message.

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

pyo3::create_exception!(
    uavcoop,
    ScenarioError,
    PyValueError,
    "Bad input (a scenario field, an argument or an array), refused with the CLI's message: the \
     field and, for text, the line. Attributes `field`, `line` and `column` are None where unknown."
);

/// A refusal with a message of our own, tied to an argument or field (`field`, e.g. `points`).
pub fn refuse(field: &str, message: impl std::fmt::Display) -> PyErr {
    with_attributes(format!("{field}: {message}"), Some(field), None, None)
}

/// The library's scenario refusal, message as the CLI prints it.
pub fn scenario(e: &uavcoop::scenario::ScenarioError) -> PyErr {
    with_attributes(e.to_string(), e.field.as_deref(), e.line, e.column)
}

/// A refusal with only a message (the message names what is wrong).
pub fn input(message: impl std::fmt::Display) -> PyErr {
    with_attributes(message.to_string(), None, None, None)
}

/// A planner failure that is not the input's fault (a bug): `RuntimeError`.
pub fn internal(message: impl std::fmt::Display) -> PyErr {
    PyRuntimeError::new_err(format!("internal error (please report): {message}"))
}

fn with_attributes(message: String, field: Option<&str>, line: Option<usize>, column: Option<usize>) -> PyErr {
    Python::attach(|py| {
        let err = ScenarioError::new_err(message);
        let value = err.value(py);
        // Setting attributes on a fresh exception object cannot fail short of memory exhaustion;
        // the message alone is still the whole refusal if it does.
        let _ = value.setattr("field", field);
        let _ = value.setattr("line", line);
        let _ = value.setattr("column", column);
        err
    })
}

/// A serialisable value as Python objects exactly as `json.load` reads it from the CLI's files
/// (lists, not tuples; null for non-finite numbers), so that dicts from this module compare equal
/// to the parsed plan.json and sim.json.
pub fn as_json<'py, T: serde::Serialize + ?Sized>(py: Python<'py>, value: &T) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value).map_err(internal)?;
    py.import("json")?.call_method1("loads", (text,))
}
