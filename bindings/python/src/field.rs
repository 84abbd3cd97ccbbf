//! `uavcoop.threat_cost()`: the fast threat field of Eq. 1 at many points.

use crate::scenario::PyScenario;
use crate::{args, errors};
use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;
use rayon::prelude::*;
use uavcoop::field::ThreatField;
use uavcoop::geom::Vec2;
use uavcoop::scenario::Threat;

/// Most threats accepted (as `uavcoop.generate`).
const MAX_THREATS: usize = uavcoop::generate::MAX_ITEMS;
/// Most points per call: 100 million, 800 MB of output.
const MAX_POINTS: usize = 100_000_000;
/// Points per parallel chunk. Fixed, so that every value (which depends on its point and the
/// batch it is summed in, in the last bits) is the same whatever the thread count.
const CHUNK: usize = 1 << 14;

/// Threat cost J (Eq. 1, `sum of s_i / d_i^4`) at each of `points`, an (n, 2) array (m):
/// an (n,) float64 array, within 1e-6 relative of the direct sum (the planner's own field).
///
/// `threats` is a `Scenario` (its known threats) or an (m, 2) array of positions (strength 1)
/// or an (m, 3) array of x, y, strength (strengths >= 0). The GIL is released while computing.
#[pyfunction]
pub fn threat_cost<'py>(py: Python<'py>, threats: &Bound<'py, PyAny>, points: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let threats: Vec<Threat> = match threats.extract::<PyRef<'_, PyScenario>>() {
        Ok(s) => s.inner.threats.clone(),
        Err(_) => {
            let rows = args::rows(threats, "threats", &[2, 3], 1.0, MAX_THREATS)?;
            if let Some(i) = rows.iter().position(|r| r[2] < 0.0) {
                return Err(errors::refuse(&format!("threats[{i}]"), format!("strength {} must be >= 0", rows[i][2])));
            }
            rows.into_iter().map(|r| Threat { position: Vec2::new(r[0], r[1]), strength: r[2] }).collect()
        }
    };
    let points = args::points(points, "points", MAX_POINTS)?;
    let out = py.detach(move || {
        let field = ThreatField::new(&threats);
        let mut out = vec![0.0; points.len()];
        out.par_chunks_mut(CHUNK).zip(points.par_chunks(CHUNK)).for_each(|(o, p)| field.costs(p, o));
        out
    });
    Ok(out.into_pyarray(py))
}
