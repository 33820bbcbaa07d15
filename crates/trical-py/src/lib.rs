//! `trical._trical`: the native module of the `trical` Python package.
//!
//! A thin layer over `trical-core` (models, FK, IK, holding torques) and `trical-io`
//! (model files): numpy arrays in millimetres and degrees on the Python side, radians
//! inside; every core and I/O error becomes a `trical.TricalError` subclass carrying the
//! Rust message. The package's public face is `python/trical/__init__.py`; the types are
//! in `python/trical/_trical.pyi`.

mod convert;
mod errors;
mod robot;

use pyo3::prelude::*;

pub use errors::{KinematicsError, ModelError, TricalError, TricalIOError};
pub use robot::Robot;

/// TriCal robot calibration: MDH+β robot models, forward kinematics with joint
/// compliance, analytic and numerical inverse kinematics, static holding torques.
/// Millimetres and degrees on the outside.
#[pymodule]
fn _trical(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add(
        "PARAMETER_NAMES",
        pyo3::types::PyTuple::new(py, trical_core::params::NAMES)?,
    )?;
    m.add_class::<Robot>()?;
    m.add("TricalError", py.get_type::<TricalError>())?;
    m.add("ModelError", py.get_type::<ModelError>())?;
    m.add("KinematicsError", py.get_type::<KinematicsError>())?;
    m.add("TricalIOError", py.get_type::<TricalIOError>())?;
    Ok(())
}
