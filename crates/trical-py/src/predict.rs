//! `trical.predict_accuracy`: the predicted accuracy of a calibration from its design
//! (ball measurements, tracker points or a plan) and an error model, without the GIL —
//! `trical_core::predict` (docs/prediction.md).

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use trical_core::predict::{PredictOptions, Prediction, predict_accuracy};
use trical_core::{BallMeasurement, CoreError, ParamId};
use trical_io::calibration::{self, CalibrationError, Data, Settings};

use crate::artifact::Artifact;
use crate::convert::joint_rows_from_deg;
use crate::errors::{arg_err, core_err, io_err};
use crate::identify::parameter_ids;
use crate::measurements::{Measurements, Points};
use crate::plan::Plan;
use crate::robot::{ArrayIn, Robot};

/// The design as the pipeline takes it: ball measurements (a plan's poses become
/// measurements read at the ball centre) or points.
enum Design {
    Balls(Vec<BallMeasurement>),
    Points(Vec<trical_core::PointMeasurement>),
}

fn design_of(design: &Bound<'_, PyAny>) -> PyResult<Design> {
    if let Ok(m) = design.cast::<Measurements>() {
        return Ok(Design::Balls(m.get().inner().to_vec()));
    }
    if let Ok(p) = design.cast::<Points>() {
        return Ok(Design::Points(p.get().inner().to_vec()));
    }
    if let Ok(plan) = design.cast::<Plan>() {
        return Ok(Design::Balls(
            plan.get()
                .file()
                .poses
                .iter()
                .map(|p| BallMeasurement {
                    ball: p.ball,
                    q: p.probe_deg.map(f64::to_radians),
                    r: [0.0; 3],
                    payload_kg: None,
                })
                .collect(),
        ));
    }
    Err(PyTypeError::new_err(format!(
        "design: expected trical.Measurements, trical.Points or trical.Plan, got {}",
        design
            .get_type()
            .name()
            .map_or_else(|_| "?".into(), |n| n.to_string())
    )))
}

/// The Python exception of a prediction error: invalid options and non-finite values are
/// the caller's ValueError; undetermined designs IdentificationError (as `identify`).
fn predict_err(e: CoreError) -> PyErr {
    match e {
        e @ (CoreError::InvalidOption { .. } | CoreError::NotFinite { .. }) => arg_err(e),
        e => core_err(e),
    }
}

fn pipeline_err(e: CalibrationError) -> PyErr {
    match e {
        CalibrationError::NoMeasurements => {
            PyValueError::new_err("design: no poses: the prediction needs the poses of a design")
        }
        CalibrationError::NoArtifact => PyTypeError::new_err(
            "predict_accuracy: ball measurements and plans need the artifact: pass `artifact`",
        ),
        CalibrationError::Io(io) => io_err(io),
        CalibrationError::Core { source, .. } => predict_err(source),
        e @ CalibrationError::NotConverged { .. } => PyValueError::new_err(e.to_string()),
    }
}

/// The dict of a prediction (the `prediction` object of `trical identify --json`,
/// without `pool`).
fn prediction_dict<'py>(
    py: Python<'py>,
    p: &Prediction,
    params: &[ParamId],
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in [
        ("mean_mm", p.mean_mm),
        ("max_mm", p.max_mm),
        ("std_mm", p.std_mm),
        ("rms_mm", p.rms_mm),
        ("predicted_rms_mm", p.predicted_rms_mm),
        ("sigma_measurement_mm", p.sigma_measurement_mm),
        ("sigma_unmodelled_mm", p.sigma_unmodelled_mm),
        ("sigma_floor_mm", p.sigma_floor_mm),
    ] {
        d.set_item(k, v)?;
    }
    let band = PyDict::new(py);
    band.set_item("mean_lo", p.band.mean_lo)?;
    band.set_item("mean_hi", p.band.mean_hi)?;
    band.set_item("max_lo", p.band.max_lo)?;
    band.set_item("max_hi", p.band.max_hi)?;
    d.set_item("band", band)?;
    d.set_item("n_validation", p.n_validation)?;
    d.set_item("n_design", p.n_design)?;
    d.set_item("draws", p.draws)?;
    d.set_item("seed", p.seed)?;
    d.set_item("method", &p.method)?;
    let stds = PyList::empty(py);
    for (id, s) in params.iter().zip(&p.parameter_std) {
        let e = PyDict::new(py);
        e.set_item("name", id.name())?;
        e.set_item("unit", id.unit().symbol())?;
        e.set_item("std", s)?;
        stds.append(e)?;
    }
    d.set_item("parameter_std", stds)?;
    Ok(d)
}

/// Predict the accuracy a calibration of `robot` from the poses of `design` will reach on
/// the validation joint sets `validation_q_deg` ((N, 6), degrees): the covariance of the
/// identified parameters (every coordinate of every design row with σ_eq² =
/// `sigma_measurement_mm`² + `sigma_unmodelled_mm`²) propagated to the TCP, plus the
/// unmodelled error at each validation pose (`sigma_floor_mm`, default
/// `sigma_unmodelled_mm`); Monte Carlo medians and 5–95 % band over
/// `draws` seeded draws. Runs without the GIL.
///
/// `design`: trical.Measurements (with their `artifact`), trical.Points, or a trical.Plan
/// (its probe poses at the balls of `artifact`). `parameters`: names (default: the
/// model's `[identify]` list).
///
/// Returns a dict `{"mean_mm", "max_mm", "std_mm", "rms_mm", "predicted_rms_mm", "band":
/// {"mean_lo", "mean_hi", "max_lo", "max_hi"}, "n_validation", "n_design",
/// "parameter_std": [{"name", "unit", "std"}], "sigma_measurement_mm",
/// "sigma_unmodelled_mm", "sigma_floor_mm", "draws", "seed", "method"}` (mm;
/// docs/prediction.md).
///
/// Raises ValueError for a σ that is not a finite number ≥ 0, `draws` outside 10..100000,
/// no validation pose, a non-finite joint; TypeError for a design of another type or a
/// ball design without `artifact`; IdentificationError when the design leaves parameters
/// undetermined (named) or has too few poses.
#[pyfunction(name = "predict_accuracy")]
#[pyo3(signature = (robot, design, validation_q_deg, sigma_measurement_mm,
    sigma_unmodelled_mm=0.0, *, sigma_floor_mm=None, artifact=None, parameters=None,
    draws=400, seed=0))]
#[allow(clippy::too_many_arguments)]
pub fn predict_accuracy_py<'py>(
    py: Python<'py>,
    robot: &Bound<'py, Robot>,
    design: &Bound<'py, PyAny>,
    validation_q_deg: ArrayIn<'py>,
    sigma_measurement_mm: f64,
    sigma_unmodelled_mm: f64,
    sigma_floor_mm: Option<f64>,
    artifact: Option<&Bound<'py, Artifact>>,
    parameters: Option<&Bound<'py, PyAny>>,
    draws: usize,
    seed: u64,
) -> PyResult<Bound<'py, PyDict>> {
    let model = robot.get().model();
    let validation = joint_rows_from_deg(&validation_q_deg.as_array(), "validation_q_deg")?;
    let params = parameter_ids(model, parameters)?;
    let design = design_of(design)?;
    let (balls, points) = match &design {
        Design::Balls(b) => (&b[..], &[][..]),
        Design::Points(p) => (&[][..], &p[..]),
    };
    let data = Data {
        nominal: model,
        artifact: artifact.map(|a| a.get().inner()),
        balls,
        points,
        ball_file: None,
        point_file: None,
    };
    let settings = Settings {
        sigma_ball_mm: trical_core::observation::DEFAULT_SIGMA_BALL_MM,
        sigma_point_mm: trical_core::observation::DEFAULT_SIGMA_POINT_MM,
        parameters: Some(params.clone()),
        options: trical_core::IdentifyOptions::default(),
        harmonics: None,
        robust_k: None,
        joint_sigma_deg: None,
    };
    let obs = calibration::observations(&data, &settings).map_err(pipeline_err)?;
    let o = PredictOptions {
        sigma_measurement_mm,
        sigma_unmodelled_mm,
        sigma_floor_mm,
        draws,
        seed,
    };
    let p = py
        .detach(|| predict_accuracy(model, &obs, &params, &validation, &o))
        .map_err(predict_err)?;
    prediction_dict(py, &p, &params)
}

/// Predict the accuracy `plan` will give before the robot moves, from an error model
/// (`trical plan` prints the same; docs/prediction.md): the error model's equivalent
/// noise (instruments, unmodelled errors as the design aliases them, the floor at the
/// validation poses, over 16 seeded realisations) propagated to the TCP at
/// `validation_q_deg` ((N, 6) degrees; default the plan's own poses). `errors`: the path
/// of an error model TOML (docs/formats.md); default the shipped thesis cell's, fitted
/// on a KR6 R700 sixx. `tracker_xyz_mm`: the validation tracker's head, world frame, to
/// add its noise to the floor. Runs without the GIL.
///
/// Returns the dict of `predict_accuracy` plus `"noise"`: `{"ball_mm", "tracker_mm",
/// "design_mm", "floor_mm", "realisations"}` and `"pool"` ("plan" or "validation").
///
/// Raises TricalIOError / ModelError for an unreadable or invalid error model file,
/// ValueError for bad validation poses, IdentificationError when the plan leaves
/// parameters undetermined.
#[pyfunction(name = "predict_plan")]
#[pyo3(signature = (robot, plan, artifact, *, errors=None, validation_q_deg=None,
    tracker_xyz_mm=None, seed=0))]
#[allow(clippy::too_many_arguments)]
pub fn predict_plan_py<'py>(
    py: Python<'py>,
    robot: &Bound<'py, Robot>,
    plan: &Bound<'py, Plan>,
    artifact: &Bound<'py, Artifact>,
    errors: Option<std::path::PathBuf>,
    validation_q_deg: Option<ArrayIn<'py>>,
    tracker_xyz_mm: Option<[f64; 3]>,
    seed: u64,
) -> PyResult<Bound<'py, PyDict>> {
    use trical_core::sim::error_model::ErrorModel;
    use trical_io::plan_prediction::{THESIS_ERROR_MODEL, file_design, predict_plan};
    let model = robot.get().model();
    let error_model = match errors {
        Some(path) => trical_io::files::read_error_model(&path).map_err(io_err)?,
        None => ErrorModel::from_toml_str(THESIS_ERROR_MODEL).map_err(core_err)?,
    };
    let validation = validation_q_deg
        .map(|v| joint_rows_from_deg(&v.as_array(), "validation_q_deg"))
        .transpose()?;
    let design = file_design(plan.get().file());
    let art = artifact.get().inner();
    let pp = py
        .detach(|| {
            predict_plan(
                model,
                art,
                &design,
                &error_model,
                validation.as_deref(),
                tracker_xyz_mm,
                seed,
            )
        })
        .map_err(predict_err)?;
    let d = prediction_dict(py, &pp.prediction, &model.identified_parameters())?;
    let n = PyDict::new(py);
    n.set_item("ball_mm", pp.noise.ball_mm)?;
    n.set_item("tracker_mm", pp.noise.tracker_mm)?;
    n.set_item("design_mm", pp.noise.design_mm)?;
    n.set_item("floor_mm", pp.noise.floor_mm)?;
    n.set_item("realisations", pp.noise.realisations)?;
    d.set_item("noise", n)?;
    d.set_item("pool", if pp.own_poses { "plan" } else { "validation" })?;
    Ok(d)
}
