//! `trical.validate` and friends: position errors of a model on independent points,
//! their statistics, rigid registration of a tracker's frame onto the world frame by
//! nests, and ISO 9283 pose accuracy/repeatability — all over `trical_core::validate`.

use std::path::PathBuf;

use numpy::ndarray::Array1;
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use trical_core::validate::{ErrorStats, best_fit_rigid, iso9283, position_errors, stats};
use trical_core::{Frame, PointMeasurement, RobotModel};

use crate::convert::{frame_to_array, joints_to_deg, pose_to_frame, rows_of, vector_of};
use crate::errors::{core_err, io_err};
use crate::measurements::Points;
use crate::robot::{ArrayIn, Robot};

/// `{"n", "mean", "max", "std", "rms"}` of error statistics (mm; `std` with divisor n − 1).
pub(crate) fn stats_dict<'py>(py: Python<'py>, s: &ErrorStats) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("n", s.n)?;
    d.set_item("mean", s.mean)?;
    d.set_item("max", s.max)?;
    d.set_item("std", s.std)?;
    d.set_item("rms", s.rms)?;
    Ok(d)
}

/// Position errors of many points on a model, without the GIL.
fn errors_of(py: Python<'_>, model: &RobotModel, points: &[PointMeasurement]) -> Vec<f64> {
    py.detach(|| position_errors(model, points))
}

/// The position error `|FK(q) − xyz|` of every point on `robot` (FK with compliance), mm,
/// shape (N,). Runs without the GIL.
#[pyfunction(name = "position_errors")]
pub fn position_errors_py<'py>(
    py: Python<'py>,
    robot: &Bound<'py, Robot>,
    points: &Bound<'py, Points>,
) -> Bound<'py, PyArray1<f64>> {
    Array1::from(errors_of(py, robot.get().model(), points.get().inner())).into_pyarray(py)
}

/// Statistics of position errors `errors_mm` (1-D, mm): a dict `{"n", "mean", "max",
/// "std", "rms"}`, `std` the sample standard deviation (divisor n − 1, 0 for n < 2). An
/// empty input gives n = 0 and zeros. Raises ValueError for a non-finite error.
#[pyfunction]
pub fn error_stats<'py>(py: Python<'py>, errors_mm: ArrayIn<'py>) -> PyResult<Bound<'py, PyDict>> {
    let e = vector_of(&errors_mm.as_array(), "errors_mm", "position errors in mm")?;
    if let Some((i, v)) = e.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "errors_mm[{i}]: value {v} is not finite"
        )));
    }
    stats_dict(py, &stats(&e))
}

/// World and tracker positions of the nests, mm.
type NestPairs = (Vec<[f64; 3]>, Vec<[f64; 3]>);

/// `(transform (4, 4), residuals (N,))` of :func:`register`.
type Registered<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>);

/// The nests of a registration: a path of a nests CSV, or `(world_xyz_mm, tracker_xyz_mm)`.
fn nest_pairs(nests: &Bound<'_, PyAny>) -> PyResult<NestPairs> {
    if let Ok(path) = nests.extract::<PathBuf>() {
        let rows = trical_io::measurements::read_nest_csv(&path).map_err(io_err)?;
        return Ok(rows.iter().map(|n| (n.world, n.tracker)).unzip());
    }
    let Ok((world, tracker)) = nests.extract::<(ArrayIn<'_>, ArrayIn<'_>)>() else {
        return Err(PyTypeError::new_err(
            "nests: expected the path of a nests CSV or a tuple (world_xyz_mm, tracker_xyz_mm) \
             of (N, 3) arrays",
        ));
    };
    let w = rows_of::<3>(&world.as_array(), "world_xyz_mm", "x, y, z in mm")?;
    let t = rows_of::<3>(&tracker.as_array(), "tracker_xyz_mm", "x, y, z in mm")?;
    if w.len() != t.len() {
        return Err(PyValueError::new_err(format!(
            "nests: {} world points but {} tracker points",
            w.len(),
            t.len()
        )));
    }
    Ok((w, t))
}

/// Best-fit rigid transform tracker → world of the nests, and the residual of each nest.
fn register_nests(world: &[[f64; 3]], tracker: &[[f64; 3]]) -> PyResult<(Frame, Vec<f64>)> {
    let w: Vec<_> = world.iter().map(|x| (*x).into()).collect();
    let t: Vec<_> = tracker.iter().map(|x| (*x).into()).collect();
    best_fit_rigid(&t, &w).map_err(core_err)
}

/// Rigid registration of an instrument's frame onto the world frame from points measured
/// in both (≥ 3, not collinear; "nests" of a laser tracker): the transform T (4, 4, mm)
/// with `world ≈ T · tracker`, least squares (SVD of the cross-covariance, det +1), and
/// the residual distance of each point after the fit, mm, shape (N,).
///
/// `world_xyz_mm`, `tracker_xyz_mm`: (N, 3) arrays, mm. Raises MeasurementError if the
/// points do not fix a transform (fewer than 3, collinear), ValueError for bad shapes.
#[pyfunction]
pub fn register<'py>(
    py: Python<'py>,
    world_xyz_mm: ArrayIn<'py>,
    tracker_xyz_mm: ArrayIn<'py>,
) -> PyResult<Registered<'py>> {
    let w = rows_of::<3>(&world_xyz_mm.as_array(), "world_xyz_mm", "x, y, z in mm")?;
    let t = rows_of::<3>(
        &tracker_xyz_mm.as_array(),
        "tracker_xyz_mm",
        "x, y, z in mm",
    )?;
    if w.len() != t.len() {
        return Err(PyValueError::new_err(format!(
            "tracker_xyz_mm: {} rows, but world_xyz_mm has {}",
            t.len(),
            w.len()
        )));
    }
    let (f, residuals) = register_nests(&w, &t)?;
    Ok((
        frame_to_array(&f).into_pyarray(py),
        Array1::from(residuals).into_pyarray(py),
    ))
}

/// Points with every measured position mapped through the rigid transform `transform`
/// ((4, 4) homogeneous matrix or `[x, y, z, alpha, beta, gamma]`, mm and degrees); joints
/// unchanged. E.g. tracker-frame points registered into the world frame.
#[pyfunction]
pub fn transform_points(points: &Bound<'_, Points>, transform: ArrayIn<'_>) -> PyResult<Points> {
    let f = pose_to_frame(&transform.as_array(), "transform")?;
    Ok(Points::new(moved(points.get().inner(), &f)))
}

fn moved(points: &[PointMeasurement], f: &Frame) -> Vec<PointMeasurement> {
    points
        .iter()
        .map(|p| {
            let x = f.transform_point(&p.xyz.into());
            PointMeasurement {
                q: p.q,
                xyz: [x[0], x[1], x[2]],
            }
        })
        .collect()
}

/// ISO 9283 pose accuracy and repeatability of every pose measured more than once in
/// `points` (joint sets equal within 1e-9 rad): a list of dicts `{"q_deg": (6,) array,
/// "n": int, "commanded_mm": (3,), "mean_mm": (3,), "ap_mm": float, "rp_mm": float}`, the
/// commanded position being `robot`'s FK. Empty if no pose repeats.
#[pyfunction(name = "iso9283")]
pub fn iso9283_py<'py>(
    py: Python<'py>,
    robot: &Bound<'py, Robot>,
    points: &Bound<'py, Points>,
) -> PyResult<Bound<'py, PyList>> {
    iso_list(py, robot.get().model(), points.get().inner())
}

fn iso_list<'py>(
    py: Python<'py>,
    model: &RobotModel,
    points: &[PointMeasurement],
) -> PyResult<Bound<'py, PyList>> {
    let pairs: Vec<_> = points.iter().map(|p| (p.q, p.xyz.into())).collect();
    let list = PyList::empty(py);
    for p in iso9283(&pairs, model) {
        let d = PyDict::new(py);
        d.set_item("q_deg", joints_to_deg(&p.q).into_pyarray(py))?;
        d.set_item("n", p.n)?;
        d.set_item(
            "commanded_mm",
            Array1::from(p.commanded.as_slice().to_vec()).into_pyarray(py),
        )?;
        d.set_item(
            "mean_mm",
            Array1::from(p.mean.as_slice().to_vec()).into_pyarray(py),
        )?;
        d.set_item("ap_mm", p.ap)?;
        d.set_item("rp_mm", p.rp)?;
        list.append(d)?;
    }
    Ok(list)
}

/// The result of :func:`validate`. Immutable; lengths in mm.
#[pyclass(module = "trical", name = "Validation", frozen)]
#[derive(Debug)]
pub struct Validation {
    errors: Vec<f64>,
    nominal_errors: Option<Vec<f64>>,
    stats: ErrorStats,
    nominal_stats: Option<ErrorStats>,
    registration: Option<(Frame, Vec<f64>)>,
    iso: Py<PyList>,
    points: Points,
}

#[pymethods]
impl Validation {
    /// The position error of each point on the validated robot, mm, shape (N,).
    #[getter]
    fn errors_mm<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Array1::from(self.errors.clone()).into_pyarray(py)
    }

    /// `{"n", "mean", "max", "std", "rms"}` of `errors_mm`, mm.
    #[getter]
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        stats_dict(py, &self.stats)
    }

    /// The errors of the same points on the `nominal` robot, mm, or None if none was given.
    #[getter]
    fn nominal_errors_mm<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.nominal_errors
            .as_ref()
            .map(|e| Array1::from(e.clone()).into_pyarray(py))
    }

    /// Statistics of `nominal_errors_mm`, or None.
    #[getter]
    fn nominal_stats<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.nominal_stats
            .as_ref()
            .map(|s| stats_dict(py, s))
            .transpose()
    }

    /// With `nests`: `{"transform": (4, 4) tracker → world, "residuals_mm": (K,),
    /// "residual": stats dict}`; else None.
    #[getter]
    fn registration<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some((f, residuals)) = &self.registration else {
            return Ok(None);
        };
        let d = PyDict::new(py);
        d.set_item("transform", frame_to_array(f).into_pyarray(py))?;
        d.set_item(
            "residuals_mm",
            Array1::from(residuals.clone()).into_pyarray(py),
        )?;
        d.set_item("residual", stats_dict(py, &stats(residuals))?)?;
        Ok(Some(d))
    }

    /// ISO 9283 AP/RP of the repeated poses on the validated robot (see :func:`iso9283`).
    #[getter]
    fn iso9283<'py>(&self, py: Python<'py>) -> Bound<'py, PyList> {
        self.iso.bind(py).clone()
    }

    /// The points compared, in the world frame (registered if `nests` were given).
    #[getter]
    fn points(&self) -> Points {
        self.points.clone()
    }

    fn __repr__(&self) -> String {
        let nominal = self.nominal_stats.map_or(String::new(), |s| {
            format!(", nominal_mean_mm={:.4}", s.mean)
        });
        format!(
            "Validation(n={}, mean_mm={:.4}, max_mm={:.4}{nominal})",
            self.stats.n, self.stats.mean, self.stats.max
        )
    }
}

/// Validate `robot` (typically the calibrated model) on independent 3-D points (laser
/// tracker): the position error of every point (FK with compliance, mm), its statistics,
/// and ISO 9283 AP/RP of repeated poses. With `nominal`, the same errors of the nominal
/// model for comparison. With `nests` (the path of a nests CSV, or a tuple
/// `(world_xyz_mm, tracker_xyz_mm)` of (K, 3) arrays) the points are in the tracker's
/// frame and are first registered into the world frame by the best-fit rigid transform of
/// the nests. The same computation as `trical validate`. Runs FK without the GIL.
///
/// Raises MeasurementError for unusable nests (fewer than 3, collinear, a bad CSV row),
/// ValueError if there are no points.
#[pyfunction(name = "validate")]
#[pyo3(signature = (robot, points, *, nominal=None, nests=None))]
pub fn validate_py(
    py: Python<'_>,
    robot: &Bound<'_, Robot>,
    points: &Bound<'_, Points>,
    nominal: Option<&Bound<'_, Robot>>,
    nests: Option<&Bound<'_, PyAny>>,
) -> PyResult<Validation> {
    let mut pts = points.get().inner().to_vec();
    if pts.is_empty() {
        return Err(PyValueError::new_err("points: no point measurements"));
    }
    // Joint readings no arm of this model can give (beyond the limits by more than the
    // documented margin) are refused, naming the point and the joint.
    for (k, p) in pts.iter().enumerate() {
        trical_core::model::check_joints_within_limits(
            robot.get().model(),
            &p.q,
            trical_core::model::JOINT_LIMIT_MARGIN_DEG,
        )
        .map_err(|e| crate::errors::core_err_at(e, &format!("points[{k}]")))?;
    }
    let registration = match nests {
        Some(n) => {
            let (w, t) = nest_pairs(n)?;
            let (f, residuals) = register_nests(&w, &t)?;
            pts = moved(&pts, &f);
            Some((f, residuals))
        }
        None => None,
    };
    let model = robot.get().model();
    let errors = errors_of(py, model, &pts);
    let nominal_errors = nominal.map(|n| errors_of(py, n.get().model(), &pts));
    let iso = iso_list(py, model, &pts)?.unbind();
    Ok(Validation {
        stats: stats(&errors),
        nominal_stats: nominal_errors.as_deref().map(stats),
        errors,
        nominal_errors,
        registration,
        iso,
        points: Points::new(pts),
    })
}
