//! The Python exceptions of `trical` and the mapping of the Rust errors onto them.
//!
//! ```text
//! Exception
//! └── TricalError
//!     ├── ModelError           model or artifact syntax / invalid value / unknown parameter
//!     ├── KinematicsError      unreachable, singular, outside limits, no convergence, not analytic
//!     ├── MeasurementError     a malformed measurement CSV row, a ball the artifact lacks
//!     ├── IdentificationError  rank deficiency, too few measurements, invalid option, numerics
//!     ├── PlanningError        too few candidate poses at a ball for the per-ball quota
//!     ├── DeviceError          the robot refused a command, a device timed out, dropped or
//!     │                        answered garbage, or centring gave up (SimCell.measure)
//!     └── TricalIOError        a file could not be read or written
//! ```
//!
//! | Rust error                                                        | Python exception      |
//! |-------------------------------------------------------------------|-----------------------|
//! | `CoreError::ModelSyntax`, `ModelInvalid`, `UnknownParameter`      | `ModelError`          |
//! | `CoreError::Unreachable`, `Singular`, `OutsideLimits`,            | `KinematicsError`     |
//! | `NotAnalytic`, `NoConvergence`, `JointTargetOutsideLimits`        |                       |
//! | `CoreError::UnknownBall`, `Registration`                          | `MeasurementError`    |
//! | `CoreError::Planning`                                             | `PlanningError`       |
//! | `CoreError::RankDeficient`, `TooFewMeasurements`, `InvalidOption`,| `IdentificationError` |
//! | `Numerical`                                                       |                       |
//! | `CoreError::NotFinite`                                            | `ValueError`          |
//! | `IoError::Read`, `IoError::Write`                                 | `TricalIOError`       |
//! | `IoError::Csv` (path and line in the message)                     | `MeasurementError`    |
//! | `IoError::Invalid` (path in the message)                          | as its core error     |
//! | `CampaignError::Device`, `Centering`, `Stopped` (not by Ctrl-C)   | `DeviceError`         |
//! | `CampaignError::Stopped` by Ctrl-C in Python                      | `KeyboardInterrupt`   |
//! | `CampaignError::Io`                                               | as its I/O error      |
//!
//! The matches are exhaustive on purpose: a variant added to core or io does not compile
//! here until it has a row in this table.
//!
//! Bad call arguments (wrong shapes, NaN joint values, a non-rigid pose matrix, a negative
//! σ) are Python's own `ValueError`: they are mistakes of the caller, not of the model, the
//! measurements or the arm.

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
    "The robot model (or artifact) is malformed or invalid, or a parameter name is unknown."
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
    MeasurementError,
    TricalError,
    "Measurements are malformed (a bad CSV row: the message names the file and the line) \
     or name a ball the artifact does not have."
);
pyo3::create_exception!(
    trical,
    IdentificationError,
    TricalError,
    "Identification failed: the measurements leave parameters undetermined (the message \
     names them), there are too few measurements, an option is invalid, or the linear \
     algebra failed."
);
pyo3::create_exception!(
    trical,
    PlanningError,
    TricalError,
    "Pose planning cannot meet its quota: a ball has too few safe, reachable, \
     collision-free candidate poses (the message names it); enlarge the pool or lower the \
     per-ball quota."
);
pyo3::create_exception!(
    trical,
    DeviceError,
    TricalError,
    "A campaign stopped on the cell: the robot refused a command, a device timed out, \
     dropped the connection or answered garbage, or centring gave up. The message names \
     the pose and the ball; every pose measured before it is on disk (resume=True)."
);
pyo3::create_exception!(
    trical,
    TricalIOError,
    TricalError,
    "A file could not be read or written; the message names the path."
);

/// The Python exception class of a core error, given the message to carry.
fn core_class(e: &CoreError, msg: String) -> PyErr {
    match e {
        CoreError::ModelSyntax { .. }
        | CoreError::ModelInvalid { .. }
        | CoreError::UnknownParameter { .. } => ModelError::new_err(msg),
        CoreError::Unreachable { .. }
        | CoreError::Singular { .. }
        | CoreError::OutsideLimits { .. }
        | CoreError::NotAnalytic { .. }
        | CoreError::NoConvergence { .. }
        | CoreError::JointTargetOutsideLimits { .. } => KinematicsError::new_err(msg),
        CoreError::UnknownBall { .. } | CoreError::Registration { .. } => {
            MeasurementError::new_err(msg)
        }
        CoreError::Planning { .. } => PlanningError::new_err(msg),
        CoreError::RankDeficient { .. }
        | CoreError::TooFewMeasurements { .. }
        | CoreError::InvalidOption { .. }
        | CoreError::Numerical { .. } => IdentificationError::new_err(msg),
        CoreError::NotFinite { .. } => PyValueError::new_err(msg),
    }
}

/// The Python exception of a core error, carrying its `Display` message.
pub fn core_err(e: CoreError) -> PyErr {
    let msg = e.to_string();
    core_class(&e, msg)
}

/// The Python exception of a core error met while changing the model: every error there
/// (a non-finite value included) is a [`ModelError`].
pub fn model_err(e: CoreError) -> PyErr {
    ModelError::new_err(e.to_string())
}

/// The Python exception of an I/O error; its message names the path (and the line).
pub fn io_err(e: IoError) -> PyErr {
    let msg = e.to_string();
    match e {
        IoError::Read { .. } | IoError::Write { .. } => TricalIOError::new_err(msg),
        // A CSV row that does not parse or holds a non-finite value: bad measurement data.
        IoError::Csv { .. } => MeasurementError::new_err(msg),
        // A file that was read but whose content core refused: the class of core's error
        // (a model or artifact error), the message prefixed with the path.
        IoError::Invalid { problem, .. } => core_class(&problem, msg),
    }
}

/// The Python exception of a campaign error: a device or centring failure is a
/// [`DeviceError`] (its message says how many poses are on disk), a file error as
/// [`io_err`].
pub fn campaign_err(e: trical_io::campaign::CampaignError) -> PyErr {
    use trical_io::campaign::CampaignError;
    match e {
        CampaignError::Io(io) => io_err(io),
        e @ (CampaignError::Device { .. }
        | CampaignError::Centering { .. }
        | CampaignError::Stopped { .. }) => DeviceError::new_err(e.to_string()),
    }
}
