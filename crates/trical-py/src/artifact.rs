//! `trical.Artifact`: the ball artifact (datum-ball centres in the world frame, mm).

use std::path::PathBuf;

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;
use trical_core::CoreError;

use crate::errors::{MeasurementError, core_err, io_err};

/// The ball artifact of a TriCal calibration: datum balls with ids and their centres in
/// the world (artifact) frame, mm, as a CMM measured them. Immutable.
#[pyclass(module = "trical", name = "Artifact", frozen)]
#[derive(Debug, Clone)]
pub struct Artifact {
    inner: trical_core::Artifact,
}

impl Artifact {
    /// An Artifact of a core artifact.
    pub(crate) fn new(inner: trical_core::Artifact) -> Artifact {
        Artifact { inner }
    }

    /// The core artifact.
    pub(crate) fn inner(&self) -> &trical_core::Artifact {
        &self.inner
    }
}

/// A ball id from Python (any int); one outside u32 cannot be a ball of any artifact.
pub(crate) fn unknown_ball(id: i64) -> PyErr {
    match u32::try_from(id) {
        Ok(id) => core_err(CoreError::UnknownBall { id }),
        Err(_) => MeasurementError::new_err(format!(
            "unknown ball {id}: the artifact has no ball with that id"
        )),
    }
}

#[pymethods]
impl Artifact {
    /// Read an artifact TOML file (see docs/formats.md).
    ///
    /// Raises TricalIOError if the file cannot be read and ModelError if its content is
    /// malformed or invalid; both messages name the path.
    #[staticmethod]
    fn from_toml(path: PathBuf) -> PyResult<Artifact> {
        trical_io::read_artifact(&path)
            .map(|inner| Artifact { inner })
            .map_err(io_err)
    }

    /// Parse an artifact from TOML text. Raises ModelError if it is malformed or invalid.
    #[staticmethod]
    fn from_toml_str(text: &str) -> PyResult<Artifact> {
        trical_core::Artifact::from_toml_str(text)
            .map(|inner| Artifact { inner })
            .map_err(core_err)
    }

    /// The artifact as TOML text (the file format; comments are not kept).
    fn to_toml(&self) -> String {
        self.inner.to_toml_string()
    }

    /// The artifact's human-readable name.
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    /// The diameter of the datum balls, mm.
    #[getter]
    fn ball_diameter_mm(&self) -> f64 {
        self.inner.ball_diameter_mm
    }

    /// The ball ids, in file order, every placement's included (ball b of placement k
    /// is k*1000 + b).
    #[getter]
    fn ids(&self) -> Vec<u32> {
        self.inner.placed_balls().iter().map(|b| b.id).collect()
    }

    /// The centre of ball `id` in the world frame, mm, shape (3,). Raises
    /// MeasurementError if the artifact has no such ball.
    fn centre<'py>(&self, py: Python<'py>, id: i64) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let c = u32::try_from(id)
            .ok()
            .and_then(|id| self.inner.centre(id).ok())
            .ok_or_else(|| unknown_ball(id))?;
        Ok(c.as_slice().to_vec().into_pyarray(py))
    }

    /// Every ball centre in the world frame, mm: shape (K, 3), rows in `ids` order.
    fn centres<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let rows: Vec<[f64; 3]> = self.inner.placed_balls().iter().map(|b| b.xyz_mm).collect();
        Array2::from(rows).into_pyarray(py)
    }

    fn __len__(&self) -> usize {
        self.inner.placed_balls().len()
    }

    fn __repr__(&self) -> String {
        format!(
            "Artifact(name={:?}, balls={:?})",
            self.inner.name,
            self.ids()
        )
    }

    /// Pickle support: an Artifact pickles as its TOML text.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let rebuild = py.get_type::<Artifact>().getattr("from_toml_str")?;
        Ok((rebuild, (self.inner.to_toml_string(),)))
    }
}
