//! Arguments from Python, converted without PyO3's own exceptions: a wrong type, a negative or
//! huge integer, a NaN or a badly shaped array is a [`ScenarioError`](crate::errors) naming the
//! argument.

use crate::errors::refuse;
use numpy::{AllowTypeChange, PyArrayLike2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyBool;
use uavcoop::geom::Vec2;

/// A count in `0..=max`.
pub fn count(obj: &Bound<'_, PyAny>, name: &str, max: usize) -> PyResult<usize> {
    let n = integer(obj, name)?;
    if n < 0 || n > max as i128 {
        return Err(refuse(name, format!("{n} must be an integer from 0 to {max}")));
    }
    Ok(n as usize)
}

/// A whole number in `0..=u64::MAX` (a seed, a limit).
pub fn unsigned(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<u64> {
    let n = integer(obj, name)?;
    u64::try_from(n).map_err(|_| refuse(name, format!("{n} must be an integer from 0 to {}", u64::MAX)))
}

/// A Python integer (or anything with `__index__`, such as a numpy integer); not a bool.
fn integer(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<i128> {
    if obj.is_instance_of::<PyBool>() {
        return Err(refuse(name, "must be an integer, not a bool"));
    }
    let index = obj.call_method0("__index__").map_err(|_| {
        refuse(name, format!("must be an integer, not {}", type_name(obj)))
    })?;
    index.extract::<i128>().map_err(|_| refuse(name, "integer out of range"))
}

/// A finite real number.
pub fn real(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<f64> {
    if obj.is_instance_of::<PyBool>() {
        return Err(refuse(name, "must be a number, not a bool"));
    }
    let x: f64 = obj.extract().map_err(|_| refuse(name, format!("must be a number, not {}", type_name(obj))))?;
    if !x.is_finite() {
        return Err(refuse(name, format!("{x} must be finite")));
    }
    Ok(x)
}

/// An `(n, k)` float64 array (anything numpy converts: lists, other dtypes) with `k` in
/// `columns`, every entry finite, at most `max_rows` rows; rows returned as `Vec<[f64; 3]>`
/// (a missing third column is `default3`).
pub fn rows(
    obj: &Bound<'_, PyAny>,
    name: &str,
    columns: &[usize],
    default3: f64,
    max_rows: usize,
) -> PyResult<Vec<[f64; 3]>> {
    // numpy would cast complex numbers (dropping the imaginary part), bools and strings of
    // digits to float64 without a word: only integer and real arrays are accepted.
    let np = obj.py().import("numpy")?;
    let as_array = np.call_method1("asarray", (obj,)).map_err(|_| {
        refuse(name, format!("must be a 2-D array of numbers, shape (n, {}), not {}", cols(columns), describe(obj)))
    })?;
    let kind: String = as_array.getattr("dtype")?.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "i" | "u" | "f") {
        let dtype = as_array.getattr("dtype")?.str()?.to_string();
        return Err(refuse(name, format!("has dtype {dtype}; expected real numbers (float or integer)")));
    }
    let arr: PyArrayLike2<'_, f64, AllowTypeChange> = as_array.extract().map_err(|_| {
        refuse(name, format!("must be a 2-D array of numbers, shape (n, {}), not {}", cols(columns), describe(obj)))
    })?;
    let shape = arr.shape();
    let (n, k) = (shape[0], shape[1]);
    if !columns.contains(&k) {
        return Err(refuse(name, format!("has shape ({n}, {k}); expected (n, {})", cols(columns))));
    }
    if n > max_rows {
        return Err(refuse(name, format!("has {n} rows; at most {max_rows} are accepted")));
    }
    let view = arr.as_array();
    let mut out = Vec::with_capacity(n);
    for (i, row) in view.rows().into_iter().enumerate() {
        let r = [row[0], row[1], if k > 2 { row[2] } else { default3 }];
        if let Some(x) = r.iter().find(|x| !x.is_finite()) {
            return Err(refuse(&format!("{name}[{i}]"), format!("{x} is not a finite number")));
        }
        out.push(r);
    }
    Ok(out)
}

/// Points `(n, 2)`.
pub fn points(obj: &Bound<'_, PyAny>, name: &str, max_rows: usize) -> PyResult<Vec<Vec2>> {
    Ok(rows(obj, name, &[2], 0.0, max_rows)?.into_iter().map(|r| Vec2::new(r[0], r[1])).collect())
}

fn cols(columns: &[usize]) -> String {
    columns.iter().map(usize::to_string).collect::<Vec<_>>().join(" or ")
}

/// The Python type name of `obj`, for messages.
pub fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type().name().map_or_else(|_| "an unknown type".to_owned(), |n| n.to_string())
}

fn describe(obj: &Bound<'_, PyAny>) -> String {
    match obj.getattr("shape") {
        Ok(shape) => format!("{} of shape {}", type_name(obj), shape.str().map_or_else(|_| "?".to_owned(), |s| s.to_string())),
        Err(_) => type_name(obj),
    }
}
