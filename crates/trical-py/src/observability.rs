//! `trical.observability_indices` and `trical.observability`: the observability indices
//! O1…O5 of a given matrix, or of the identification Jacobian of a robot at joint sets.

use numpy::ndarray::Ix2;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use trical_core::Observability;
use trical_core::observability::of_matrix;
use trical_core::plan::observability_at;

use crate::convert::joint_rows_from_deg;
use crate::errors::core_err;
use crate::identify::parameter_ids;
use crate::robot::{ArrayIn, Robot};

/// `{"O1": …, …, "O5": …}`.
pub(crate) fn observability_dict<'py>(
    py: Python<'py>,
    o: &Observability,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in [
        ("O1", o.O1),
        ("O2", o.O2),
        ("O3", o.O3),
        ("O4", o.O4),
        ("O5", o.O5),
    ] {
        d.set_item(k, v)?;
    }
    Ok(d)
}

/// The indices of a matrix with fewer rows than columns: σmin = 0, so every index is 0.
const UNDETERMINED: Observability = Observability {
    O1: 0.0,
    O2: 0.0,
    O3: 0.0,
    O4: 0.0,
    O5: 0.0,
};

/// The observability indices O1…O5 of `matrix` (shape (rows, m): an identification
/// Jacobian, 3 rows per pose, one column per parameter), from its singular values
/// σ1 ≥ … ≥ σm; no scaling is applied. `n_poses` (default rows // 3, at least 1) is the
/// n of O1. With fewer rows than columns σmin = 0 and every index is 0.
#[pyfunction]
#[pyo3(signature = (matrix, n_poses=None))]
pub fn observability_indices<'py>(
    py: Python<'py>,
    matrix: ArrayIn<'py>,
    n_poses: Option<i64>,
) -> PyResult<Bound<'py, PyDict>> {
    let a = matrix.as_array();
    let a = a.into_dimensionality::<Ix2>().map_err(|_| {
        PyValueError::new_err(format!(
            "matrix: expected a 2-D array (rows, parameters), got {} dimension(s)",
            matrix.as_array().ndim()
        ))
    })?;
    let (rows, cols) = a.dim();
    if rows == 0 || cols == 0 {
        return Err(PyValueError::new_err(format!(
            "matrix: expected at least one row and one column, got shape ({rows}, {cols})"
        )));
    }
    if let Some(((r, c), v)) = a.indexed_iter().find(|(_, v)| !v.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "matrix[{r}, {c}]: value {v} is not finite"
        )));
    }
    let n = match n_poses {
        None => (rows / 3).max(1),
        Some(n) if n >= 1 => usize::try_from(n)
            .map_err(|_| PyValueError::new_err(format!("n_poses: {n} is too large")))?,
        Some(n) => {
            return Err(PyValueError::new_err(format!(
                "n_poses: {n} is not a positive number of poses"
            )));
        }
    };
    if rows < cols {
        return observability_dict(py, &UNDETERMINED);
    }
    let data: Vec<f64> = a.iter().copied().collect();
    let o = py
        .detach(move || of_matrix(&data, rows, cols, n))
        .map_err(core_err)?;
    observability_dict(py, &o)
}

/// The observability indices O1…O5 of the identification Jacobian of `robot` at the joint
/// sets `q_deg` ((N, 6), degrees): the TCP position's derivatives (3 rows per pose) with
/// respect to `parameters` (default: the model's `[identify]` list), in internal units (mm
/// per mm, mm per rad, mm per rad/N·m), each column divided by its RMS over the poses
/// (‖column‖ / √N) before the SVD; n = N. Fewer equations (3N) than parameters: every
/// index is 0.
#[pyfunction(name = "observability")]
#[pyo3(signature = (robot, q_deg, *, parameters=None))]
pub fn observability_py<'py>(
    py: Python<'py>,
    robot: &Bound<'py, Robot>,
    q_deg: ArrayIn<'py>,
    parameters: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let qs = joint_rows_from_deg(&q_deg.as_array(), "q_deg")?;
    let model = robot.get().model().clone();
    let ids = parameter_ids(&model, parameters)?;
    if qs.is_empty() {
        return Err(PyValueError::new_err("q_deg: no poses (shape (0, 6))"));
    }
    if ids.is_empty() {
        return Err(PyValueError::new_err("parameters: no parameters given"));
    }
    if 3 * qs.len() < ids.len() {
        return observability_dict(py, &UNDETERMINED);
    }
    let o = py
        .detach(move || observability_at(&model, &qs, &ids))
        .map_err(core_err)?;
    observability_dict(py, &o)
}
