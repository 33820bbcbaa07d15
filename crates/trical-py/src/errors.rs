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
//!     └── TricalIOError        a file could not be read or written (also an OSError)
//! ```
//!
//! Every `TricalError` carries the structure of its Rust error as attributes, `None`
//! where the error has none: `.path` (the file, a str), `.line` (1-based, header and
//! comments counted), `.field` (a model-file field such as `joints[3].limits_deg`, or a
//! CSV column such as `q1`) and `.parameters` (the undetermined parameters of a
//! rank-deficient identification, a list of names). `TricalIOError` also sets OSError's
//! `.filename`.
//!
//! | Rust error                                                        | Python exception      |
//! |-------------------------------------------------------------------|-----------------------|
//! | `CoreError::ModelSyntax`, `ModelInvalid`, `UnknownParameter`      | `ModelError`          |
//! | `CoreError::Unreachable`, `Singular`, `OutsideLimits`,            | `KinematicsError`     |
//! | `NotAnalytic`, `NoConvergence`, `JointTargetOutsideLimits`        |                       |
//! | `CoreError::UnknownBall`, `Registration`, `JointOutsideLimits`    | `MeasurementError`    |
//! | `CoreError::Planning`                                             | `PlanningError`       |
//! | `CoreError::RankDeficient`, `TooFewMeasurements`, `InvalidOption`,| `IdentificationError` |
//! | `Numerical`                                                       |                       |
//! | `CoreError::NotFinite`                                            | `ValueError`          |
//! | `IoError::Read`, `IoError::Write`                                 | `TricalIOError`       |
//! | `IoError::Csv`, `CsvField` (path and line in the message)         | `MeasurementError`    |
//! | `IoError::Invalid` (path in the message)                          | as its core error     |
//! | `IoError::Urdf` (path and XML line in the message)                | `ModelError`          |
//! | `CampaignError::Device`, `Centering`, `Stopped` (not by Ctrl-C)   | `DeviceError`         |
//! | `CampaignError::Stopped` by Ctrl-C in Python                      | `KeyboardInterrupt`   |
//! | `CampaignError::Io`                                               | as its I/O error      |
//! | `CampaignError::LiveView` (the address is in use)                 | `TricalIOError`       |
//!
//! The matches are exhaustive on purpose: a variant added to core or io does not compile
//! here until it has a row in this table.
//!
//! Bad call arguments (wrong shapes, NaN joint values, a non-rigid pose matrix, a negative
//! σ) are Python's own `ValueError`: they are mistakes of the caller, not of the model, the
//! measurements or the arm.

use std::path::Path;

use pyo3::exceptions::{PyException, PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};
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
/// `trical.TricalIOError`: a subclass of both [`TricalError`] and `OSError`, which
/// `create_exception!` cannot make (one base only); built once with `type()`.
static TRICAL_IO_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();

/// The `TricalIOError` type object.
pub fn trical_io_error_type(py: Python<'_>) -> PyResult<&Bound<'_, PyType>> {
    let ty = TRICAL_IO_ERROR.get_or_try_init(py, || -> PyResult<Py<PyType>> {
        let dict = PyDict::new(py);
        dict.set_item("__module__", "trical")?;
        dict.set_item(
            "__doc__",
            "A file could not be read or written; the message names the path. Also an \
             OSError, so `except OSError` catches it.",
        )?;
        let bases = PyTuple::new(
            py,
            [
                py.get_type::<TricalError>().into_any(),
                py.get_type::<PyOSError>().into_any(),
            ],
        )?;
        let ty = py
            .get_type::<PyType>()
            .call1(("TricalIOError", bases, dict))?;
        Ok(ty.cast_into::<PyType>()?.unbind())
    })?;
    Ok(ty.bind(py))
}

/// The structured attributes every [`TricalError`] has; `None` until an error sets them.
const ATTRIBUTES: [&str; 4] = ["path", "line", "field", "parameters"];

/// Add the exception classes to the module, with the class-level `None` defaults of
/// [`ATTRIBUTES`] (so an error raised without structure still has them).
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    let base = py.get_type::<TricalError>();
    for a in ATTRIBUTES {
        base.setattr(a, py.None())?;
    }
    m.add("TricalIOError", trical_io_error_type(py)?)?;
    Ok(())
}

/// What an error says of where it is: the attributes of its Python exception.
#[derive(Debug, Default)]
struct Detail {
    path: Option<String>,
    line: Option<usize>,
    field: Option<String>,
    parameters: Option<Vec<String>>,
}

impl Detail {
    fn of_core(e: &CoreError) -> Detail {
        match e {
            CoreError::ModelInvalid { field, .. } => Detail {
                field: Some(field.clone()),
                ..Detail::default()
            },
            CoreError::JointOutsideLimits { joint, .. } => Detail {
                field: Some(format!("q{joint}")),
                ..Detail::default()
            },
            CoreError::RankDeficient { unidentifiable } => Detail {
                parameters: Some(unidentifiable.clone()),
                ..Detail::default()
            },
            _ => Detail::default(),
        }
    }

    fn with_path(mut self, path: &Path) -> Detail {
        self.path = Some(path.display().to_string());
        self
    }

    /// Set the attributes on `err`'s exception (left alone if Python refuses: the
    /// message still says it all).
    fn attach(self, err: PyErr) -> PyErr {
        Python::attach(|py| {
            let v = err.value(py);
            let _ = v.setattr("path", self.path.clone());
            let _ = v.setattr("line", self.line);
            let _ = v.setattr("field", self.field);
            let _ = v.setattr("parameters", self.parameters);
            if let Some(p) = self.path
                && v.is_instance_of::<PyOSError>()
            {
                let _ = v.setattr("filename", p);
            }
        });
        err
    }
}

/// A `TricalIOError` carrying `msg`.
fn trical_io_error(msg: String) -> PyErr {
    Python::attach(|py| match trical_io_error_type(py) {
        Ok(ty) => PyErr::from_type(ty.clone(), (msg,)),
        Err(e) => e,
    })
}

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
        CoreError::UnknownBall { .. }
        | CoreError::Registration { .. }
        | CoreError::JointOutsideLimits { .. } => MeasurementError::new_err(msg),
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
    Detail::of_core(&e).attach(core_class(&e, msg))
}

/// The Python exception of a core error from a call whose options are the caller's
/// arguments (simulate, plan): an invalid option or a non-finite value is the caller's
/// `ValueError`; anything else as [`core_err`].
pub fn arg_err(e: CoreError) -> PyErr {
    match e {
        CoreError::InvalidOption { .. } | CoreError::NotFinite { .. } => {
            PyValueError::new_err(e.to_string())
        }
        e => core_err(e),
    }
}

/// The Python exception of a core error about element `at` of an argument (`points[3]`):
/// the message starts with it.
pub fn core_err_at(e: CoreError, at: &str) -> PyErr {
    let msg = format!("{at}: {e}");
    Detail::of_core(&e).attach(core_class(&e, msg))
}

/// The Python exception of a core error met while changing the model: every error there
/// (a non-finite value included) is a [`ModelError`].
pub fn model_err(e: CoreError) -> PyErr {
    Detail::of_core(&e).attach(ModelError::new_err(e.to_string()))
}

/// The Python exception of an I/O error; its message names the path (and the line), its
/// attributes carry them.
pub fn io_err(e: IoError) -> PyErr {
    let msg = e.to_string();
    match e {
        IoError::Read { path, .. } | IoError::Write { path, .. } => Detail::default()
            .with_path(&path)
            .attach(trical_io_error(msg)),
        // A CSV row that does not parse or holds a non-finite value: bad measurement data.
        IoError::Csv { path, line, .. } => Detail {
            line: Some(line),
            ..Detail::default()
        }
        .with_path(&path)
        .attach(MeasurementError::new_err(msg)),
        IoError::CsvField {
            path, line, field, ..
        } => Detail {
            line: Some(line),
            field: Some(field),
            ..Detail::default()
        }
        .with_path(&path)
        .attach(MeasurementError::new_err(msg)),
        // A robot description that is not a six-axis chain: a model error.
        IoError::Urdf { path, .. } => Detail::default()
            .with_path(&path)
            .attach(ModelError::new_err(msg)),
        // A file that was read but whose content core refused: the class of core's error
        // (a model or artifact error), the message prefixed with the path.
        IoError::Invalid { path, problem } => Detail::of_core(&problem)
            .with_path(&path)
            .attach(core_class(&problem, msg)),
    }
}

/// A CSV text's parse error (no file) as a [`MeasurementError`] with `.line` and `.field`.
pub fn csv_text_err(e: trical_io::csv_table::CsvError) -> PyErr {
    let msg = e.to_string();
    Detail {
        line: Some(e.line),
        field: e.field,
        ..Detail::default()
    }
    .attach(MeasurementError::new_err(msg))
}

/// The Python exception of a campaign error: a device or centring failure is a
/// [`DeviceError`] (its message says how many poses are on disk), a file error as
/// [`io_err`].
pub fn campaign_err(e: trical_io::campaign::CampaignError) -> PyErr {
    use trical_io::campaign::CampaignError;
    match e {
        CampaignError::Io(io) => io_err(io),
        e @ CampaignError::LiveView { .. } => trical_io_error(e.to_string()),
        e @ (CampaignError::Device { .. }
        | CampaignError::Centering { .. }
        | CampaignError::Stopped { .. }) => DeviceError::new_err(e.to_string()),
        // The folder is in use, already holds a campaign, or holds another one.
        e @ (CampaignError::Locked { .. }
        | CampaignError::AlreadyRecorded { .. }
        | CampaignError::NotACampaign { .. }
        | CampaignError::Mismatch { .. }) => trical_io_error(e.to_string()),
        e @ (CampaignError::UnknownBall { .. }
        | CampaignError::TargetOutsideLimits { .. }
        | CampaignError::Settings(_)) => pyo3::exceptions::PyValueError::new_err(e.to_string()),
    }
}
