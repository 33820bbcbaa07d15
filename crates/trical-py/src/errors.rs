//! The Python exceptions of `trical` and the mapping of the Rust errors onto them.
//!
//! ```text
//! Exception
//! └── TricalError
//!     ├── ModelError       model file syntax / invalid value / unknown parameter
//!     ├── KinematicsError  unreachable, singular, outside limits, no convergence, not analytic
//!     └── TricalIOError    a file could not be read or written
//! ```
//!
//! Bad call arguments (wrong shapes, NaN joint values, a non-rigid pose matrix) are Python's
//! own `ValueError`: they are mistakes of the caller, not of the model or the arm.

use pyo3::PyErr;
use pyo3::exceptions::{PyException, PyValueError};
use trical_core::CoreError;
use trical_io::IoError;

pyo3::create_exception!(
    trical,
    TricalError,
    PyException,
    "Base class of every error trical raises (besides ValueError for bad arguments)."
);
pyo3::create_exception!(
    trical,
    ModelError,
    TricalError,
    "The robot model is malformed or invalid, or a parameter name is unknown."
);
pyo3::create_exception!(
    trical,
    KinematicsError,
    TricalError,
    "Inverse kinematics failed: target unreachable or singular, every solution outside the \
     joint limits, no convergence, or the model is not of the analytic family."
);
pyo3::create_exception!(
    trical,
    TricalIOError,
    TricalError,
    "A file could not be read or written; the message names the path."
);

/// The Python exception of a core error, carrying its `Display` message.
pub fn core_err(e: CoreError) -> PyErr {
    let msg = e.to_string();
    match e {
        CoreError::ModelSyntax { .. }
        | CoreError::ModelInvalid { .. }
        | CoreError::UnknownParameter { .. } => ModelError::new_err(msg),
        CoreError::Unreachable { .. }
        | CoreError::Singular { .. }
        | CoreError::OutsideLimits { .. }
        | CoreError::NotAnalytic { .. }
        | CoreError::NoConvergence { .. } => KinematicsError::new_err(msg),
        CoreError::NotFinite { .. } => PyValueError::new_err(msg),
        // Identification errors (unknown ball, rank deficiency, too few measurements, …)
        // and any variant core adds later: the base class, with core's message.
        _ => TricalError::new_err(msg),
    }
}

/// The Python exception of a core error met while changing the model: every error there
/// (a non-finite value included) is a [`ModelError`].
pub fn model_err(e: CoreError) -> PyErr {
    ModelError::new_err(e.to_string())
}

/// The Python exception of an I/O error; its message names the path.
pub fn io_err(e: IoError) -> PyErr {
    let msg = e.to_string();
    match e {
        IoError::Read { .. } | IoError::Write { .. } => TricalIOError::new_err(msg),
        // A file that was read but whose content core refused: a model error, the message
        // prefixed with the path.
        IoError::Invalid { .. } => ModelError::new_err(msg),
    }
}
