//! `trical._trical`: the native module of the `trical` Python package.
//!
//! A thin layer over `trical-core` (models, FK, IK, holding torques, identification,
//! simulation, pose planning, observability, validation, compensation) and `trical-io`
//! (model, artifact, cell, measurement and plan files, the identification report, KRL
//! rewriting, the campaign runner and the simulated cells): numpy arrays in millimetres and degrees on the Python side, radians inside;
//! every core and I/O error becomes a `trical.TricalError` subclass carrying the Rust
//! message (the table is in `errors.rs`). The package's public face is
//! `python/trical/__init__.py` (and `trical.simulate`); the types are in
//! `python/trical/_trical.pyi`.
// Library code returns typed errors, never panics; long functions are split into steps.
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]
#![cfg_attr(not(test), warn(clippy::too_many_lines))]

mod artifact;
mod compensate;
mod convert;
mod errors;
mod identify;
mod measurements;
mod observability;
mod plan;
mod predict;
mod robot;
mod sim;
mod simcell;
mod validate;

use pyo3::prelude::*;

pub use artifact::Artifact;
pub use errors::{
    DeviceError, IdentificationError, KinematicsError, MeasurementError, ModelError, PlanningError,
    TricalError,
};
pub use identify::{IdentifyResult, identify_py};
pub use measurements::{Measurements, Points};
pub use observability::{observability_indices, observability_py};
pub use plan::{Cell, Plan, plan_py, plan_tracker_py, plan_validation_py};
pub use predict::{predict_accuracy_py, predict_plan_py};
pub use robot::Robot;
pub use simcell::{Campaign, SimCell};
pub use validate::Validation;

/// TriCal robot calibration: MDH+β robot models, forward kinematics with joint
/// compliance, analytic and numerical inverse kinematics, static holding torques,
/// parameter identification from TriCal ball measurements and tracker points, simulation,
/// probe-pose planning and observability indices. Millimetres and degrees on the outside.
#[pymodule]
fn _trical(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("SIMD", trical_core::simd::Isa::detect().name())?;
    m.add(
        "PARAMETER_NAMES",
        pyo3::types::PyTuple::new(py, trical_core::params::NAMES)?,
    )?;
    m.add(
        "DEFAULT_SIGMA_BALL_MM",
        trical_core::observation::DEFAULT_SIGMA_BALL_MM,
    )?;
    m.add(
        "DEFAULT_SIGMA_POINT_MM",
        trical_core::observation::DEFAULT_SIGMA_POINT_MM,
    )?;
    m.add_class::<Robot>()?;
    m.add_class::<Artifact>()?;
    m.add_class::<Measurements>()?;
    m.add_class::<Points>()?;
    m.add_class::<IdentifyResult>()?;
    m.add_class::<Cell>()?;
    m.add_class::<Plan>()?;
    m.add_class::<SimCell>()?;
    m.add_class::<Campaign>()?;
    m.add_class::<Validation>()?;
    m.add_function(wrap_pyfunction!(predict::predict_accuracy_py, m)?)?;
    m.add_function(wrap_pyfunction!(predict::predict_plan_py, m)?)?;
    m.add_function(wrap_pyfunction!(validate::validate_py, m)?)?;
    m.add_function(wrap_pyfunction!(validate::position_errors_py, m)?)?;
    m.add_function(wrap_pyfunction!(validate::error_stats, m)?)?;
    m.add_function(wrap_pyfunction!(validate::register, m)?)?;
    m.add_function(wrap_pyfunction!(validate::transform_points, m)?)?;
    m.add_function(wrap_pyfunction!(validate::iso9283_py, m)?)?;
    m.add_function(wrap_pyfunction!(compensate::compensate_py, m)?)?;
    m.add_function(wrap_pyfunction!(compensate::compensate_joints, m)?)?;
    m.add_function(wrap_pyfunction!(compensate::compensate_krl, m)?)?;
    m.add_function(wrap_pyfunction!(identify::identify_py, m)?)?;
    m.add_function(wrap_pyfunction!(plan::plan_py, m)?)?;
    m.add_function(wrap_pyfunction!(plan::plan_validation_py, m)?)?;
    m.add_function(wrap_pyfunction!(plan::plan_tracker_py, m)?)?;
    m.add_function(wrap_pyfunction!(observability::observability_py, m)?)?;
    m.add_function(wrap_pyfunction!(observability::observability_indices, m)?)?;
    m.add_function(wrap_pyfunction!(sim::simulate_true_robot, m)?)?;
    m.add_function(wrap_pyfunction!(sim::simulate_ball_measurements, m)?)?;
    m.add_function(wrap_pyfunction!(sim::simulate_tracker_points, m)?)?;
    m.add("TricalError", py.get_type::<TricalError>())?;
    m.add("ModelError", py.get_type::<ModelError>())?;
    m.add("KinematicsError", py.get_type::<KinematicsError>())?;
    m.add("MeasurementError", py.get_type::<MeasurementError>())?;
    m.add("IdentificationError", py.get_type::<IdentificationError>())?;
    errors::register(m)?;
    m.add("PlanningError", py.get_type::<PlanningError>())?;
    m.add("DeviceError", py.get_type::<DeviceError>())?;
    Ok(())
}
