//! Conversions at the Python boundary: numpy arrays in degrees and millimetres to the
//! core's joint vectors (radians) and frames, and back.

use numpy::ndarray::{Array1, Array2, ArrayViewD, Ix2};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::{PyErr, PyResult};
use trical_core::{Config, Elbow, Frame, Joints, Shoulder, Wrist};

/// Tolerance on ‖RᵀR − I‖ (largest entry) and on the last row of a pose matrix.
const RIGID_TOL: f64 = 1e-6;

fn shape_str(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

fn not_finite(what: &str, index: &str, v: f64) -> pyo3::PyErr {
    PyValueError::new_err(format!("{what}{index}: value {v} is not finite"))
}

/// Six joint values in degrees (shape `(6,)`) to radians; NaN and ±inf are refused.
pub fn joints_from_deg(q: &ArrayViewD<'_, f64>, what: &str) -> PyResult<Joints> {
    if q.shape() != [6] {
        return Err(PyValueError::new_err(format!(
            "{what}: expected 6 joint values in degrees, shape (6,), got shape {}",
            shape_str(q.shape())
        )));
    }
    joints_from_deg_values(q.iter(), what)
}

/// Six joint values in degrees to radians; NaN and ±inf are refused.
fn joints_from_deg_values<'a>(q: impl Iterator<Item = &'a f64>, what: &str) -> PyResult<Joints> {
    let mut out = [0.0; 6];
    for (i, v) in q.take(6).enumerate() {
        if !v.is_finite() {
            return Err(not_finite(what, &format!("[{i}]"), *v));
        }
        out[i] = v.to_radians();
    }
    Ok(out)
}

/// A `(6,)` joint argument in degrees, to radians. A C-contiguous float64 numpy array is
/// read in place (the hot loop of a notebook calls `fk` pose by pose with one); anything
/// else is converted as numpy converts it, and checked by [`joints_from_deg`].
pub fn joints_arg(q: &Bound<'_, PyAny>, what: &str) -> PyResult<Joints> {
    if let Ok(a) = q.cast::<PyArray1<f64>>()
        && let Ok(ro) = a.try_readonly()
        && let Ok(values) = ro.as_slice()
        && values.len() == 6
    {
        return joints_from_deg_values(values.iter(), what);
    }
    let arr: crate::robot::ArrayIn<'_> = q
        .extract()
        .map_err(|e| PyTypeError::new_err(format!("{what}: {e}")))?;
    joints_from_deg(&arr.as_array(), what)
}

/// N joint vectors in degrees (shape `(N, 6)`) to radians; NaN and ±inf are refused.
pub fn joint_rows_from_deg(q: &ArrayViewD<'_, f64>, what: &str) -> PyResult<Vec<Joints>> {
    let shape = q.shape();
    if shape.len() != 2 || shape[1] != 6 {
        return Err(PyValueError::new_err(format!(
            "{what}: expected an (N, 6) array of joint values in degrees, got shape {}",
            shape_str(shape)
        )));
    }
    let q = q
        .view()
        .into_dimensionality::<Ix2>()
        .map_err(|e| PyValueError::new_err(format!("{what}: {e}")))?;
    let mut out = Vec::with_capacity(q.nrows());
    for (r, row) in q.rows().into_iter().enumerate() {
        let mut j = [0.0; 6];
        for (i, v) in j.iter_mut().enumerate() {
            let x = row[i];
            if !x.is_finite() {
                return Err(not_finite(what, &format!("[{r}, {i}]"), x));
            }
            *v = x.to_radians();
        }
        out.push(j);
    }
    Ok(out)
}

/// Write a frame as a row-major homogeneous 4×4 matrix into `out[..16]`.
pub fn write_frame(f: &Frame, out: &mut [f64]) {
    for (k, row) in f.to_rows().iter().enumerate() {
        out[4 * k..4 * k + 4].copy_from_slice(row);
    }
}

/// A frame as a (4, 4) homogeneous matrix, mm.
pub fn frame_to_array(f: &Frame) -> Array2<f64> {
    Array2::from(f.to_rows().to_vec())
}

/// Radians to a (6,) array of degrees.
pub fn joints_to_deg(q: &Joints) -> Array1<f64> {
    q.iter().map(|v| v.to_degrees()).collect()
}

/// An IK target: a (4, 4) homogeneous matrix (mm) or `[x, y, z, alpha, beta, gamma]`
/// (mm, degrees, `Tr(x,y,z) Rz(alpha) Ry(beta) Rx(gamma)`).
pub fn pose_to_frame(p: &ArrayViewD<'_, f64>, what: &str) -> PyResult<Frame> {
    if let Some((i, v)) = p.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(not_finite(what, &format!(" (flat index {i})"), *v));
    }
    match p.shape() {
        [6] => {
            let v: Vec<f64> = p.iter().copied().collect();
            Ok(Frame::from_xyz_zyx(
                [v[0], v[1], v[2]],
                [v[3].to_radians(), v[4].to_radians(), v[5].to_radians()],
            ))
        }
        [4, 4] => {
            let mut m = [[0.0; 4]; 4];
            for ((r, c), v) in p.iter().enumerate().map(|(k, v)| ((k / 4, k % 4), v)) {
                m[r][c] = *v;
            }
            let last = [0.0, 0.0, 0.0, 1.0];
            if m[3]
                .iter()
                .zip(&last)
                .any(|(a, b)| (a - b).abs() > RIGID_TOL)
            {
                return Err(PyValueError::new_err(format!(
                    "{what}: the last row of a homogeneous pose must be [0, 0, 0, 1], got {:?}",
                    m[3]
                )));
            }
            let f = Frame::from_rows(&m);
            let rtr = f.r.transpose() * f.r;
            let mut err: f64 = 0.0;
            for r in 0..3 {
                for c in 0..3 {
                    let id = if r == c { 1.0 } else { 0.0 };
                    err = err.max((rtr[(r, c)] - id).abs());
                }
            }
            if err > RIGID_TOL || f.r.determinant() <= 0.0 {
                return Err(PyValueError::new_err(format!(
                    "{what}: the rotation part is not a rotation matrix \
                     (max |RᵀR − I| = {err:.3e}, det = {:.6})",
                    f.r.determinant()
                )));
            }
            Ok(f)
        }
        s => Err(PyValueError::new_err(format!(
            "{what}: expected a (4, 4) homogeneous matrix in mm or [x, y, z, alpha, beta, gamma] \
             (mm, degrees), got shape {}",
            shape_str(s)
        ))),
    }
}

/// The configuration strings of a core configuration.
pub fn config_strs(c: &Config) -> (&'static str, &'static str, &'static str) {
    (
        match c.shoulder {
            Shoulder::Front => "front",
            Shoulder::Back => "back",
        },
        match c.elbow {
            Elbow::Up => "up",
            Elbow::Down => "down",
        },
        match c.wrist {
            Wrist::NoFlip => "noflip",
            Wrist::Flip => "flip",
        },
    )
}

/// N rows of K finite values (shape `(N, K)`); `desc` says what a row holds, for errors.
pub fn rows_of<const K: usize>(
    a: &ArrayViewD<'_, f64>,
    what: &str,
    desc: &str,
) -> PyResult<Vec<[f64; K]>> {
    let shape = a.shape();
    if shape.len() != 2 || shape[1] != K {
        return Err(PyValueError::new_err(format!(
            "{what}: expected an (N, {K}) array of {desc}, got shape {}",
            shape_str(shape)
        )));
    }
    let a = a
        .view()
        .into_dimensionality::<Ix2>()
        .map_err(|e| PyValueError::new_err(format!("{what}: {e}")))?;
    a.rows()
        .into_iter()
        .enumerate()
        .map(|(r, row)| {
            let mut out = [0.0; K];
            for (i, v) in out.iter_mut().enumerate() {
                let x = row[i];
                if !x.is_finite() {
                    return Err(not_finite(what, &format!("[{r}, {i}]"), x));
                }
                *v = x;
            }
            Ok(out)
        })
        .collect()
}

/// A 1-D array of N values (shape `(N,)`), not checked for finiteness.
pub fn vector_of(a: &ArrayViewD<'_, f64>, what: &str, desc: &str) -> PyResult<Vec<f64>> {
    if a.ndim() != 1 {
        return Err(PyValueError::new_err(format!(
            "{what}: expected a 1-D array of {desc}, shape (N,), got shape {}",
            shape_str(a.shape())
        )));
    }
    Ok(a.iter().copied().collect())
}

/// Radians to an (N, 6) array of degrees.
pub fn joint_rows_to_deg<'a>(qs: impl ExactSizeIterator<Item = &'a Joints>) -> Array2<f64> {
    let rows: Vec<[f64; 6]> = qs.map(|q| q.map(f64::to_degrees)).collect();
    Array2::from(rows)
}

/// A whole number ≥ 0 from Python that fits the Rust integer `T` (a count such as
/// `per_ball`, a seed): an int too large for it (`10**30`) or negative is a `ValueError`
/// naming the bound, not pyo3's `OverflowError`. Counts too large to simulate or plan
/// are refused by core, before anything is allocated.
#[derive(Debug, Clone, Copy)]
pub struct Whole<T>(pub T);

impl<'a, 'py, T> pyo3::FromPyObject<'a, 'py> for Whole<T>
where
    T: for<'b> pyo3::FromPyObject<'b, 'py> + std::fmt::Display + num_bound::Max,
{
    type Error = PyErr;

    fn extract(obj: pyo3::Borrowed<'a, 'py, pyo3::PyAny>) -> PyResult<Self> {
        let py = obj.py();
        match obj.extract::<T>() {
            Ok(v) => Ok(Whole(v)),
            Err(e) => {
                let e: PyErr = e.into();
                if e.is_instance_of::<pyo3::exceptions::PyOverflowError>(py) {
                    Err(PyValueError::new_err(format!(
                        "{} is not a whole number from 0 to {}",
                        &*obj,
                        T::MAX_VALUE
                    )))
                } else {
                    Err(e)
                }
            }
        }
    }
}

/// `#[pyo3(from_py_with = whole_usize)]`: a count as [`Whole`] (ValueError beyond usize).
pub fn whole_usize(obj: &pyo3::Bound<'_, pyo3::PyAny>) -> PyResult<usize> {
    use pyo3::types::PyAnyMethods;
    obj.extract::<Whole<usize>>().map(|w| w.0)
}

/// `#[pyo3(from_py_with = whole_u64)]`: a seed as [`Whole`] (ValueError beyond u64).
pub fn whole_u64(obj: &pyo3::Bound<'_, pyo3::PyAny>) -> PyResult<u64> {
    use pyo3::types::PyAnyMethods;
    obj.extract::<Whole<u64>>().map(|w| w.0)
}

/// The largest value of the integer types [`Whole`] takes.
pub mod num_bound {
    /// An integer type's largest value, for messages.
    pub trait Max {
        /// The largest value.
        const MAX_VALUE: Self;
    }
    impl Max for usize {
        const MAX_VALUE: usize = usize::MAX;
    }
    impl Max for u64 {
        const MAX_VALUE: u64 = u64::MAX;
    }
}
