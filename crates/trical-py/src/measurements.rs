//! `trical.Measurements` (TriCal ball measurements) and `trical.Points` (3-D points of a
//! laser tracker): columns as numpy arrays in degrees and millimetres, radians inside, CSV
//! files through trical-io.

use std::path::PathBuf;

use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use trical_core::{BallMeasurement, PointMeasurement};
use trical_io::measurements as csv;

use crate::convert::{joint_rows_from_deg, joint_rows_to_deg, rows_of, vector_of};
use crate::errors::io_err;
use crate::robot::ArrayIn;

use crate::errors::csv_text_err;

fn check_len(what: &str, got: usize, n: usize) -> PyResult<()> {
    if got == n {
        Ok(())
    } else {
        Err(PyValueError::new_err(format!(
            "{what}: {got} rows, but q_deg has {n}"
        )))
    }
}

/// TriCal ball measurements: per centred pose the ball id, the joint readings q1..q6
/// (degrees) and the ball centre in the TCP frame r (mm, from the indicators), optionally
/// the payload (kg). Measurement equation: `ball_centre = T_world_tcp(q) · [r, 1]`.
/// Immutable.
#[pyclass(module = "trical", name = "Measurements", frozen)]
#[derive(Debug, Clone)]
pub struct Measurements {
    inner: Vec<BallMeasurement>,
}

impl Measurements {
    pub(crate) fn new(inner: Vec<BallMeasurement>) -> Measurements {
        Measurements { inner }
    }

    pub(crate) fn inner(&self) -> &[BallMeasurement] {
        &self.inner
    }
}

#[pymethods]
impl Measurements {
    /// Read a ball measurement CSV (`ball,q1..q6,rx,ry,rz[,payload_kg]`, degrees and mm;
    /// see docs/formats.md).
    ///
    /// Raises TricalIOError if the file cannot be read and MeasurementError, naming the
    /// file and the line, if a row is malformed or holds a non-finite value.
    #[staticmethod]
    fn from_csv(path: PathBuf) -> PyResult<Measurements> {
        csv::read_ball_csv(&path)
            .map(Measurements::new)
            .map_err(io_err)
    }

    /// Parse ball measurements from CSV text. Raises MeasurementError naming the line.
    #[staticmethod]
    fn from_csv_str(text: &str) -> PyResult<Measurements> {
        csv::parse_ball_rows(text)
            .map(|rows| Measurements::new(rows.into_iter().map(|(_, m)| m).collect()))
            .map_err(csv_text_err)
    }

    /// Ball measurements from arrays.
    ///
    /// `ball`: (N,) ball ids (whole numbers); `q_deg`: (N, 6) joint readings, degrees;
    /// `r_mm`: (N, 3) ball centres in the TCP frame, mm (default zeros: fully centred);
    /// `payload_kg`: (N,) payload mass during each measurement, kg, NaN meaning the
    /// model's payload (default: the model's for every row). Raises ValueError for wrong
    /// shapes, non-finite values, ids that are not whole numbers ≥ 0, negative payloads.
    #[staticmethod]
    #[pyo3(signature = (ball, q_deg, r_mm=None, payload_kg=None))]
    fn from_arrays(
        ball: ArrayIn<'_>,
        q_deg: ArrayIn<'_>,
        r_mm: Option<ArrayIn<'_>>,
        payload_kg: Option<ArrayIn<'_>>,
    ) -> PyResult<Measurements> {
        let q = joint_rows_from_deg(&q_deg.as_array(), "q_deg")?;
        let n = q.len();
        let ids = vector_of(&ball.as_array(), "ball", "ball ids")?;
        check_len("ball", ids.len(), n)?;
        let ids = ids
            .iter()
            .enumerate()
            .map(|(k, &v)| {
                if v.is_finite() && v.fract() == 0.0 && (0.0..=f64::from(u32::MAX)).contains(&v) {
                    Ok(v as u32)
                } else {
                    Err(PyValueError::new_err(format!(
                        "ball[{k}]: {v} is not a ball id (a whole number from 0 to {})",
                        u32::MAX
                    )))
                }
            })
            .collect::<PyResult<Vec<u32>>>()?;
        let r = match &r_mm {
            Some(r) => {
                let r = rows_of::<3>(&r.as_array(), "r_mm", "ball centres in the TCP frame, mm")?;
                check_len("r_mm", r.len(), n)?;
                r
            }
            None => vec![[0.0; 3]; n],
        };
        let payload = match &payload_kg {
            Some(p) => {
                let p = vector_of(&p.as_array(), "payload_kg", "payload masses in kg")?;
                check_len("payload_kg", p.len(), n)?;
                p.iter()
                    .enumerate()
                    .map(|(k, &m)| {
                        if m.is_nan() {
                            Ok(None)
                        } else if m.is_finite() && m >= 0.0 {
                            Ok(Some(m))
                        } else {
                            Err(PyValueError::new_err(format!(
                                "payload_kg[{k}]: {m} is not a mass in kg (finite, ≥ 0, or NaN \
                                 for the model's payload)"
                            )))
                        }
                    })
                    .collect::<PyResult<Vec<_>>>()?
            }
            None => vec![None; n],
        };
        Ok(Measurements::new(
            (0..n)
                .map(|k| BallMeasurement {
                    ball: ids[k],
                    q: q[k],
                    r: r[k],
                    payload_kg: payload[k],
                })
                .collect(),
        ))
    }

    /// Write the measurements as a CSV file (degrees, mm, kg), whole or not at all
    /// (temporary file, then rename). Raises TricalIOError, naming the path, on failure.
    fn to_csv(&self, path: PathBuf) -> PyResult<()> {
        csv::write_ball_csv(&path, &self.inner).map_err(io_err)
    }

    /// The measurements as CSV text (the file format).
    fn to_csv_str(&self) -> String {
        csv::ball_csv(&self.inner)
    }

    /// The ball ids, shape (N,), int64.
    #[getter]
    fn ball<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        self.inner
            .iter()
            .map(|m| i64::from(m.ball))
            .collect::<Array1<i64>>()
            .into_pyarray(py)
    }

    /// The joint readings, degrees, shape (N, 6).
    #[getter]
    fn q_deg<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        joint_rows_to_deg(self.inner.iter().map(|m| &m.q)).into_pyarray(py)
    }

    /// The ball centres in the TCP frame (indicator readings), mm, shape (N, 3).
    #[getter]
    fn r_mm<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let rows: Vec<[f64; 3]> = self.inner.iter().map(|m| m.r).collect();
        Array2::from(rows).into_pyarray(py)
    }

    /// The payload of each measurement, kg, shape (N,); NaN where the model's applies.
    #[getter]
    fn payload_kg<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner
            .iter()
            .map(|m| m.payload_kg.unwrap_or(f64::NAN))
            .collect::<Array1<f64>>()
            .into_pyarray(py)
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    fn __repr__(&self) -> String {
        let mut balls: Vec<u32> = self.inner.iter().map(|m| m.ball).collect();
        balls.sort_unstable();
        balls.dedup();
        format!("Measurements(n={}, balls={balls:?})", self.inner.len())
    }

    /// Pickle support: Measurements pickle as their CSV text.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let rebuild = py.get_type::<Measurements>().getattr("from_csv_str")?;
        Ok((rebuild, (self.to_csv_str(),)))
    }
}

/// 3-D point measurements (a laser tracker's): per pose the joint readings q1..q6
/// (degrees) and the TCP position measured in the world frame (mm). Measurement equation:
/// `xyz = T_world_tcp(q) · [0, 0, 0, 1]`. Immutable.
#[pyclass(module = "trical", name = "Points", frozen)]
#[derive(Debug, Clone)]
pub struct Points {
    inner: Vec<PointMeasurement>,
}

impl Points {
    pub(crate) fn new(inner: Vec<PointMeasurement>) -> Points {
        Points { inner }
    }

    pub(crate) fn inner(&self) -> &[PointMeasurement] {
        &self.inner
    }
}

#[pymethods]
impl Points {
    /// Read a point measurement CSV (`q1..q6,x,y,z`, degrees and mm; docs/formats.md).
    ///
    /// Raises TricalIOError if the file cannot be read and MeasurementError, naming the
    /// file and the line, if a row is malformed or holds a non-finite value.
    #[staticmethod]
    fn from_csv(path: PathBuf) -> PyResult<Points> {
        csv::read_point_csv(&path).map(Points::new).map_err(io_err)
    }

    /// Parse point measurements from CSV text. Raises MeasurementError naming the line.
    #[staticmethod]
    fn from_csv_str(text: &str) -> PyResult<Points> {
        csv::parse_point_rows(text)
            .map(|rows| rows.into_iter().map(|(_, m)| m).collect())
            .map(Points::new)
            .map_err(csv_text_err)
    }

    /// Point measurements from arrays: `q_deg` (N, 6) joint readings in degrees, `xyz_mm`
    /// (N, 3) TCP positions in the world frame in mm. Raises ValueError for wrong shapes
    /// or non-finite values.
    #[staticmethod]
    fn from_arrays(q_deg: ArrayIn<'_>, xyz_mm: ArrayIn<'_>) -> PyResult<Points> {
        let q = joint_rows_from_deg(&q_deg.as_array(), "q_deg")?;
        let xyz = rows_of::<3>(&xyz_mm.as_array(), "xyz_mm", "TCP positions, mm")?;
        check_len("xyz_mm", xyz.len(), q.len())?;
        Ok(Points::new(
            q.iter()
                .zip(&xyz)
                .map(|(q, p)| PointMeasurement { q: *q, xyz: *p })
                .collect(),
        ))
    }

    /// Write the points as a CSV file (degrees, mm), whole or not at all (temporary file,
    /// then rename). Raises TricalIOError, naming the path, on failure.
    fn to_csv(&self, path: PathBuf) -> PyResult<()> {
        csv::write_point_csv(&path, &self.inner).map_err(io_err)
    }

    /// The points as CSV text (the file format).
    fn to_csv_str(&self) -> String {
        csv::point_csv(&self.inner)
    }

    /// The joint readings, degrees, shape (N, 6).
    #[getter]
    fn q_deg<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        joint_rows_to_deg(self.inner.iter().map(|m| &m.q)).into_pyarray(py)
    }

    /// The measured TCP positions in the world frame, mm, shape (N, 3).
    #[getter]
    fn xyz_mm<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let rows: Vec<[f64; 3]> = self.inner.iter().map(|m| m.xyz).collect();
        Array2::from(rows).into_pyarray(py)
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    fn __repr__(&self) -> String {
        format!("Points(n={})", self.inner.len())
    }

    /// Pickle support: Points pickle as their CSV text.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let rebuild = py.get_type::<Points>().getattr("from_csv_str")?;
        Ok((rebuild, (self.to_csv_str(),)))
    }
}
