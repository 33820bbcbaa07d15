//! `trical.identify` and `trical.IdentifyResult`: parameter identification from TriCal
//! ball measurements and/or 3-D points, without the GIL; the report of `trical identify`.

use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use trical_core::term_selection::CvOptions;
use trical_core::{Identification, IdentifyOptions, ParamId, RobotModel};
use trical_io::calibration::{self, CalibrationError, Data, Settings};

use crate::artifact::Artifact;
use crate::errors::{core_err, io_err};
use crate::measurements::{Measurements, Points};
use crate::observability::observability_dict;
use crate::robot::Robot;

/// The parameter list of `identify`: names (str) → ids; None → the model's `[identify]`.
pub(crate) fn parameter_ids(
    model: &RobotModel,
    parameters: Option<&Bound<'_, PyAny>>,
) -> PyResult<Vec<ParamId>> {
    let Some(obj) = parameters else {
        return Ok(model.identified_parameters());
    };
    if obj.is_instance_of::<pyo3::types::PyString>() {
        return Err(PyTypeError::new_err(
            "parameters: expected a list of parameter names, got a single str",
        ));
    }
    let mut ids: Vec<ParamId> = Vec::new();
    for item in obj.try_iter().map_err(|_| {
        PyTypeError::new_err(format!(
            "parameters: expected a list of parameter names, got {}",
            obj.get_type()
                .name()
                .map_or_else(|_| "?".into(), |n| n.to_string())
        ))
    })? {
        let item = item?;
        let name: String = item.extract().map_err(|_| {
            PyTypeError::new_err(format!("parameters: names must be str, got {item}"))
        })?;
        ids.push(ParamId::parse(&name).map_err(core_err)?);
    }
    // A name listed twice is a mistake of the call: core's rule, Python's ValueError.
    if ids.len() > 1 {
        trical_core::identify::check_parameter_list(&ids)
            .map_err(|e| PyValueError::new_err(format!("parameters: {e}")))?;
    }
    Ok(ids)
}

// The literal defaults of `identify` (literal so that Python's signature shows them) are
// core's.
const _: () = assert!(trical_core::observation::DEFAULT_SIGMA_BALL_MM == 0.01);
const _: () = assert!(trical_core::observation::DEFAULT_SIGMA_POINT_MM == 0.015);

/// The Python exception of a pipeline error: no measurements, or ball measurements
/// without their artifact, are mistakes of the call (TypeError, naming the arguments).
fn pipeline_err(e: CalibrationError) -> PyErr {
    match e {
        CalibrationError::NoMeasurements => PyTypeError::new_err(
            "identify: no measurements: pass ball `measurements` (with their `artifact`) \
             and/or tracker `points`",
        ),
        CalibrationError::NoArtifact => PyTypeError::new_err(
            "identify: ball measurements need the artifact they were taken on: pass \
             `artifact`",
        ),
        CalibrationError::Io(io) => io_err(io),
        CalibrationError::Core { source, .. } => core_err(source),
        // Python returns the result with `converged` to look at; not raised there.
        e @ CalibrationError::NotConverged { .. } => core_err(trical_core::CoreError::Numerical {
            what: e.to_string(),
        }),
    }
}

/// The result of :func:`identify`: the calibrated robot, the identified parameters with
/// their standard deviations, the residuals and the report. Immutable.
///
/// Units: parameters in their outside units (mm, deg, deg/Nm; see `units`), residuals
/// and their statistics in mm.
#[pyclass(module = "trical", name = "IdentifyResult", frozen)]
#[derive(Debug)]
pub struct IdentifyResult {
    robot: Py<Robot>,
    id: Identification,
    /// Serialised when asked for (`report`, `report_json`): most callers read the numbers.
    report: trical_io::report::Report,
}

impl IdentifyResult {
    fn column<'py>(
        &self,
        py: Python<'py>,
        f: impl Fn(&trical_core::Estimate) -> f64,
    ) -> Bound<'py, PyArray1<f64>> {
        self.id
            .estimates
            .iter()
            .map(f)
            .collect::<Array1<f64>>()
            .into_pyarray(py)
    }
}

#[pymethods]
impl IdentifyResult {
    /// The calibrated robot: the starting model with the identified parameters replaced
    /// (every other parameter unchanged).
    #[getter]
    fn robot(&self, py: Python<'_>) -> Py<Robot> {
        self.robot.clone_ref(py)
    }

    /// The identified parameters' names, in the order of `nominal`, `identified`, `std`.
    #[getter]
    fn names(&self) -> Vec<&'static str> {
        self.id.estimates.iter().map(|e| e.id.name()).collect()
    }

    /// The unit of each identified parameter: `"mm"`, `"deg"` or `"deg/Nm"`.
    #[getter]
    fn units(&self) -> Vec<&'static str> {
        self.id
            .estimates
            .iter()
            .map(|e| e.id.unit().symbol())
            .collect()
    }

    /// The parameters' values in the starting model, shape (m,), their units.
    #[getter]
    fn nominal<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.column(py, |e| e.nominal)
    }

    /// The identified values, shape (m,), their units.
    #[getter]
    fn identified<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.column(py, |e| e.identified)
    }

    /// The standard deviations of the identified values, shape (m,), their units (from
    /// the covariance scaled by the a-posteriori σ factor).
    #[getter]
    fn std<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.column(py, |e| e.std)
    }

    /// Residual `target − predicted` of every measurement at the solution, mm, shape
    /// (N, 3): the ball measurements first (in their order), then the points.
    #[getter]
    fn residuals_mm<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let rows: Vec<[f64; 3]> = self
            .id
            .residuals
            .iter()
            .map(|r| [r[0], r[1], r[2]])
            .collect();
        Array2::from(rows).into_pyarray(py)
    }

    /// Gauss–Newton iterations done.
    #[getter]
    fn iterations(&self) -> usize {
        self.id.iterations
    }

    /// Whether a stopping rule (step or cost) was met before `max_iterations`.
    #[getter]
    fn converged(&self) -> bool {
        self.id.converged
    }

    /// RMS of the residual norms at the solution, mm.
    #[getter]
    fn rms_mm(&self) -> f64 {
        self.id.rms_mm
    }

    /// The largest residual norm at the solution, mm.
    #[getter]
    fn max_mm(&self) -> f64 {
        self.id.max_mm
    }

    /// The a-posteriori σ factor √(SSR_w / (3N − m)): ≈ 1 when the σ's given are right.
    #[getter]
    fn sigma_factor(&self) -> f64 {
        self.id.sigma_factor
    }

    /// The scaled singular values of the identification Jacobian at the solution,
    /// largest first (dimensionless).
    #[getter]
    fn singular_values<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.id.singular_values.clone().into_pyarray(py)
    }

    /// The observability indices O1..O5 at the solution, `{"O1": …, …, "O5": …}`.
    #[getter]
    fn observability<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        observability_dict(py, &self.id.observability)
    }

    /// Parameter pairs whose correlation exceeds 0.95 in magnitude: `(a, b, r)` tuples.
    #[getter]
    fn correlations(&self) -> Vec<(String, String, f64)> {
        self.id.correlations.clone()
    }

    /// The directions a truncated SVD dropped, each as the parameters it involves
    /// (largest share first); empty for a full-rank solution.
    #[getter]
    fn truncated(&self) -> Vec<Vec<String>> {
        self.id.truncated.clone()
    }

    /// The identification report as a dict: the content of `report_json()` (what
    /// `trical identify --report` writes; docs/formats.md). A new dict on each access.
    #[getter]
    fn report<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        py.import("json")?
            .getattr("loads")?
            .call1((self.report.to_json(),))
    }

    /// The identification report as JSON text (the `report.json` format).
    fn report_json(&self) -> String {
        self.report.to_json()
    }

    /// One dict per identified parameter: `{"name", "unit", "nominal", "identified",
    /// "change", "std"}`, values in the parameter's unit (`change` = identified − nominal).
    fn parameter_table<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for e in &self.id.estimates {
            let d = PyDict::new(py);
            d.set_item("name", e.id.name())?;
            d.set_item("unit", e.id.unit().symbol())?;
            d.set_item("nominal", e.nominal)?;
            d.set_item("identified", e.identified)?;
            d.set_item("change", e.identified - e.nominal)?;
            d.set_item("std", e.std)?;
            list.append(d)?;
        }
        Ok(list)
    }

    fn __repr__(&self) -> String {
        format!(
            "IdentifyResult(parameters={}, measurements={}, iterations={}, converged={}, \
             rms_mm={:.3e}, max_mm={:.3e})",
            self.id.estimates.len(),
            self.id.residuals.len(),
            self.id.iterations,
            if self.id.converged { "True" } else { "False" },
            self.id.rms_mm,
            self.id.max_mm
        )
    }
}

/// Identify the parameters of `robot` (the starting, e.g. nominal, model) from TriCal ball
/// measurements on `artifact` and/or 3-D `points`: Gauss–Newton with SVD on scaled columns
/// and Levenberg–Marquardt damping, without the GIL.
///
/// Each measurement gives three equations `target = T_world_tcp(q) · r` weighted by
/// 1/σ (`sigma_ball_mm`, `sigma_point_mm`, mm). `parameters`: names to identify (default:
/// the model's `[identify]` list, the thesis' 31). A direction the data do not determine
/// — physically scaled singular value below `rank_tolerance` × the largest, or an
/// a-priori σ above `max_std_mm` (mm at the arm's reach: lengths in mm, angles times the
/// arm's length) — raises IdentificationError naming its parameters, unless `truncate`
/// asks for the truncated-SVD solution without those directions. `harmonics`: also
/// identify the joints' transmission-error terms (`theta<i>_sin1..cos2`) that
/// `cv_folds`-fold cross-validation on held-out measurements accepts (as a block; with
/// `cv_backward`, then pair by pair); the report's
/// `harmonics` gives the choice. `robust`: Huber weights beyond that many robust σ's of
/// the residual norms (e.g. 3.0; `trical identify --robust`), against the odd bad
/// centring. `prior_mm`: regularise toward the nominal model with that prior σ, mm at
/// the arm's reach (`trical identify --prior-mm`; the report's parameters then carry
/// each one's `bias`). `joint_sigma_deg`: six σ's (degrees) of the joint-angle errors the
/// model leaves out; each equation is weighted by them as seen at its pose (weighted least
/// squares, `trical identify --joint-sigma-deg`). The same pipeline as `trical identify`
/// (trical_io::calibration), entered with the data in memory.
///
/// Raises TypeError without measurements, or with ball measurements but no artifact;
/// ValueError for a parameter listed twice; ModelError for an unknown parameter name;
/// MeasurementError for a ball the artifact lacks; IdentificationError for an invalid
/// option (a non-positive σ, `max_iterations=0`, a tolerance out of range: judged by
/// core, named as core names them), too few measurements or undetermined parameters.
#[pyfunction(name = "identify")]
#[pyo3(signature = (robot, artifact=None, measurements=None, points=None, *,
    parameters=None, sigma_ball_mm=0.01, sigma_point_mm=0.015, truncate=false,
    max_iterations=50, rank_tolerance=1e-8, max_std_mm=1.0, harmonics=false, cv_folds=5, cv_backward=false,
    robust=None, prior_mm=None, joint_sigma_deg=None))]
#[allow(clippy::too_many_arguments)]
pub fn identify_py(
    py: Python<'_>,
    robot: &Bound<'_, Robot>,
    artifact: Option<&Bound<'_, Artifact>>,
    measurements: Option<&Bound<'_, Measurements>>,
    points: Option<&Bound<'_, Points>>,
    parameters: Option<&Bound<'_, PyAny>>,
    sigma_ball_mm: f64,
    sigma_point_mm: f64,
    truncate: bool,
    max_iterations: usize,
    rank_tolerance: f64,
    max_std_mm: f64,
    harmonics: bool,
    cv_folds: usize,
    cv_backward: bool,
    robust: Option<f64>,
    prior_mm: Option<f64>,
    joint_sigma_deg: Option<[f64; 6]>,
) -> PyResult<IdentifyResult> {
    let start = robot.get().model();
    // Enter the pipeline after its read step: the data are in memory already.
    let data = Data {
        nominal: start,
        artifact: artifact.map(|a| a.get().inner()),
        balls: measurements.map_or(&[][..], |m| m.get().inner()),
        points: points.map_or(&[][..], |p| p.get().inner()),
        ball_file: None,
        point_file: None,
    };
    let settings = Settings {
        sigma_ball_mm,
        sigma_point_mm,
        parameters: Some(parameter_ids(start, parameters)?),
        options: IdentifyOptions {
            max_iterations,
            rank_tolerance,
            max_std_mm,
            truncate,
            prior_mm,
            ..IdentifyOptions::default()
        },
        harmonics: harmonics.then_some(CvOptions {
            folds: cv_folds,
            backward: cv_backward,
            ..CvOptions::default()
        }),
        robust_k: robust,
        joint_sigma_deg,
    };
    let cal = py
        .detach(|| calibration::calibrate_data(&data, &settings))
        .map_err(pipeline_err)?;
    let id = cal.identification;
    let robot = Py::new(py, Robot::from_model(id.model.clone()))?;
    Ok(IdentifyResult {
        robot,
        id,
        report: cal.report,
    })
}
