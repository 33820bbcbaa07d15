//! The calibration pipeline: read the inputs → observations → identify → report → files.
//!
//! One way through for every front end: `trical identify` and `trical identify --batch`
//! enter at [`calibrate`] with file paths; Python's `trical.identify`, which holds the
//! model and the measurements in memory already, enters after the read step at
//! [`calibrate_data`]. Both then get the same observations (with the same σ's), the same
//! option checks ([`trical_core::IdentifyOptions::validate`], called by identify), the
//! same report and the same files ([`Calibration::write`]).

use std::path::{Path, PathBuf};

use thiserror::Error;
use trical_core::model::check_joints_within_limits;
use trical_core::observation::{
    DEFAULT_SIGMA_BALL_MM, DEFAULT_SIGMA_POINT_MM, ball_observations, point_observations,
};
use trical_core::term_selection::{CvOptions, TermSelection, select_harmonics};
use trical_core::{
    Artifact, BallMeasurement, CoreError, Identification, IdentifyOptions, Observation, ParamId,
    PointMeasurement, RobotModel, identify,
};

use crate::files::{IoError, read_artifact, read_robot, write_atomic};
use crate::measurements::{read_ball_csv_for, read_point_csv_for};
use crate::report::{Report, SelectionReport};

/// The input files of one identification.
#[derive(Debug, Clone, Copy)]
pub struct Inputs<'a> {
    /// Starting (nominal) model.
    pub robot: &'a Path,
    /// Ball centres (needed with `measurements`).
    pub artifact: Option<&'a Path>,
    /// TriCal ball measurements CSV.
    pub measurements: Option<&'a Path>,
    /// Tracker points CSV used as identification input.
    pub points: Option<&'a Path>,
}

/// How a robot is identified: the σ's of the equations, the parameters, the solver's
/// options. The same for the CLI, the batch and Python.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// σ of a ball equation per coordinate, mm (indicators + repeatability).
    pub sigma_ball_mm: f64,
    /// σ of a point measurement per coordinate, mm.
    pub sigma_point_mm: f64,
    /// The parameters to identify; None: the model's `[identify]` list.
    pub parameters: Option<Vec<ParamId>>,
    /// The solver's options (checked by identify itself).
    pub options: IdentifyOptions,
    /// Add the joints' transmission-error terms that cross-validation accepts
    /// (`trical_core::term_selection`) to the parameters; None: identify them as given.
    pub harmonics: Option<CvOptions>,
    /// Identify with Huber weights of this threshold in robust σ's
    /// (`trical_core::robust`); None: least squares.
    pub robust_k: Option<f64>,
    /// Weigh each equation by these joint-angle errors seen at its pose (σ per joint,
    /// degrees; `trical_core::joint_noise`): weighted least squares with the error
    /// model's covariance. None: every equation of a kind weighs the same.
    pub joint_sigma_deg: Option<[f64; 6]>,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            sigma_ball_mm: DEFAULT_SIGMA_BALL_MM,
            sigma_point_mm: DEFAULT_SIGMA_POINT_MM,
            parameters: None,
            options: IdentifyOptions::default(),
            harmonics: None,
            robust_k: None,
            joint_sigma_deg: None,
        }
    }
}

/// Parameter names (as typed: surrounding spaces ignored) to ids; an unknown name is an
/// error naming it. Duplicates are judged by identify ([`IdentifyOptions::validate`]).
pub fn parse_parameters(names: &[String]) -> Result<Vec<ParamId>, CoreError> {
    names.iter().map(|n| ParamId::parse(n.trim())).collect()
}

/// Why a calibration could not be made.
#[derive(Debug, Error)]
pub enum CalibrationError {
    /// A file could not be read, parsed or written (the message names it).
    #[error(transparent)]
    Io(#[from] IoError),
    /// Neither ball measurements nor tracker points.
    #[error(
        "nothing to identify from: give ball measurements (with their artifact) and/or tracker points"
    )]
    NoMeasurements,
    /// Ball measurements without the artifact they were taken on.
    #[error("ball measurements need the artifact they were taken on (its ball centres)")]
    NoArtifact,
    /// The iterations ran out before a stopping rule was met: the model is no
    /// calibration, and it is not written (more iterations, or look for an outlier).
    #[error(
        "the identification did not converge in {iterations} iterations (residual RMS {rms_mm:.4} mm): no calibrated model is written; allow more iterations or look for a wrong measurement"
    )]
    NotConverged {
        /// Iterations spent.
        iterations: usize,
        /// Residual RMS at the last iterate, mm.
        rms_mm: f64,
    },
    /// Core refused the data or the options; `file` is the input it came from, if one.
    #[error("{}{source}", file.as_ref().map_or(String::new(), |f| format!("{}: ", f.display())))]
    Core {
        /// The input file the refused data came from.
        file: Option<PathBuf>,
        /// What core said.
        source: CoreError,
    },
}

impl From<CoreError> for CalibrationError {
    fn from(source: CoreError) -> Self {
        CalibrationError::Core { file: None, source }
    }
}

/// The inputs in memory: what the read step gives and where Python enters.
#[derive(Debug, Clone, Copy)]
pub struct Data<'a> {
    /// Starting (nominal) model.
    pub nominal: &'a RobotModel,
    /// Ball centres (needed when there are ball measurements).
    pub artifact: Option<&'a Artifact>,
    /// TriCal ball measurements.
    pub balls: &'a [BallMeasurement],
    /// Tracker points.
    pub points: &'a [PointMeasurement],
    /// The file the ball measurements came from (named in errors about them).
    pub ball_file: Option<&'a Path>,
    /// The file the points came from.
    pub point_file: Option<&'a Path>,
}

/// The inputs as read from their files (owned); [`Loaded::data`] views them.
#[derive(Debug, Clone)]
pub struct Loaded {
    nominal: RobotModel,
    artifact: Option<Artifact>,
    balls: Vec<BallMeasurement>,
    points: Vec<PointMeasurement>,
    ball_file: Option<PathBuf>,
    point_file: Option<PathBuf>,
}

impl Loaded {
    /// The in-memory view the rest of the pipeline takes.
    pub fn data(&self) -> Data<'_> {
        Data {
            nominal: &self.nominal,
            artifact: self.artifact.as_ref(),
            balls: &self.balls,
            points: &self.points,
            ball_file: self.ball_file.as_deref(),
            point_file: self.point_file.as_deref(),
        }
    }
}

/// Step 1, read: the model, the artifact and the measurement files, each error naming
/// its file. Ball measurements without an artifact, or no measurements at all, are
/// refused before anything is read.
pub fn read(inputs: Inputs<'_>) -> Result<Loaded, CalibrationError> {
    if inputs.measurements.is_none() && inputs.points.is_none() {
        return Err(CalibrationError::NoMeasurements);
    }
    if inputs.measurements.is_some() && inputs.artifact.is_none() {
        return Err(CalibrationError::NoArtifact);
    }
    let nominal = read_robot(inputs.robot)?;
    let artifact = inputs.artifact.map(read_artifact).transpose()?;
    // Rows whose joints lie beyond the model's limits (by more than the margin) are
    // refused here with their line; `observations` checks data from memory the same way.
    let balls = inputs
        .measurements
        .map(|p| read_ball_csv_for(p, &nominal))
        .transpose()?;
    let points = inputs
        .points
        .map(|p| read_point_csv_for(p, &nominal))
        .transpose()?;
    Ok(Loaded {
        nominal,
        artifact,
        balls: balls.unwrap_or_default(),
        points: points.unwrap_or_default(),
        ball_file: inputs.measurements.map(Path::to_path_buf),
        point_file: inputs.points.map(Path::to_path_buf),
    })
}

/// Step 2, observations: the ball measurements on the artifact and the points, with
/// their σ's; the balls first, in their order, then the points.
pub fn observations(data: &Data<'_>, s: &Settings) -> Result<Vec<Observation>, CalibrationError> {
    if data.balls.is_empty() && data.points.is_empty() {
        return Err(CalibrationError::NoMeasurements);
    }
    let in_file = |file: Option<&Path>| {
        let file = file.map(Path::to_path_buf);
        move |source| CalibrationError::Core { file, source }
    };
    // No joint set the robot cannot reach is calibrated from (files and memory alike).
    let margin = trical_core::model::JOINT_LIMIT_MARGIN_DEG;
    for q in data.balls.iter().map(|m| &m.q) {
        check_joints_within_limits(data.nominal, q, margin).map_err(in_file(data.ball_file))?;
    }
    for q in data.points.iter().map(|m| &m.q) {
        check_joints_within_limits(data.nominal, q, margin).map_err(in_file(data.point_file))?;
    }
    let mut obs = Vec::with_capacity(data.balls.len() + data.points.len());
    if !data.balls.is_empty() {
        let artifact = data.artifact.ok_or(CalibrationError::NoArtifact)?;
        obs.extend(
            ball_observations(artifact, data.balls, s.sigma_ball_mm)
                .map_err(in_file(data.ball_file))?,
        );
    }
    if !data.points.is_empty() {
        obs.extend(
            point_observations(data.points, s.sigma_point_mm).map_err(in_file(data.point_file))?,
        );
    }
    if let Some(sq) = &s.joint_sigma_deg {
        trical_core::joint_noise::weigh_by_joint_noise(data.nominal, &mut obs, sq)
            .map_err(in_file(None))?;
    }
    Ok(obs)
}

/// A finished identification: the calibrated model, its report and what they came from.
#[derive(Debug, Clone)]
pub struct Calibration {
    /// The starting model, as given.
    pub nominal: RobotModel,
    /// The identification (the calibrated model is its `model`).
    pub identification: Identification,
    /// The report (docs/formats.md).
    pub report: Report,
    /// The parameters identified, in order.
    pub params: Vec<ParamId>,
    /// How the transmission-error terms were chosen, when [`Settings::harmonics`] asked.
    pub selection: Option<TermSelection>,
}

/// Steps 2–4 on data in memory: observations → identify → report.
pub fn calibrate_data(data: &Data<'_>, s: &Settings) -> Result<Calibration, CalibrationError> {
    let obs = observations(data, s)?;
    let mut params = match &s.parameters {
        Some(p) => p.clone(),
        None => data.nominal.identified_parameters(),
    };
    let selection = match &s.harmonics {
        Some(cv) => {
            let sel = select_harmonics(data.nominal, &obs, &params, &s.options, cv)?;
            params.clone_from(&sel.params);
            Some(sel)
        }
        None => None,
    };
    let identification = match s.robust_k {
        Some(k) => {
            trical_core::robust::identify_robust(data.nominal, &obs, &params, &s.options, k)?
                .identification
        }
        None => identify(data.nominal, &obs, &params, &s.options)?,
    };
    let mut report = Report::new(&identification, &obs);
    report.harmonics = selection.as_ref().map(SelectionReport::new);
    Ok(Calibration {
        nominal: data.nominal.clone(),
        identification,
        report,
        params,
        selection,
    })
}

/// Steps 1–4 from files: read, then [`calibrate_data`].
pub fn calibrate(inputs: Inputs<'_>, s: &Settings) -> Result<Calibration, CalibrationError> {
    let loaded = read(inputs)?;
    calibrate_data(&loaded.data(), s)
}

/// A residual bound a calibration is judged against (mm): a finite number ≥ 0.
pub fn check_bound_mm(bound: f64) -> Result<f64, CalibrationError> {
    if bound.is_finite() && bound >= 0.0 {
        Ok(bound)
    } else {
        Err(CoreError::InvalidOption {
            name: "residual bound".into(),
            reason: format!("{bound} is not a finite number of mm ≥ 0"),
        }
        .into())
    }
}

impl Calibration {
    /// The calibrated model.
    pub fn model(&self) -> &RobotModel {
        &self.identification.model
    }

    /// The calibrated TOML: the model with two comment lines saying how it was made.
    pub fn toml(&self) -> String {
        let header = format!(
            "# Calibrated by trical {} (`trical identify`) from {} ball and {} point measurements;\n\
             # residual RMS {:.4} mm, max {:.4} mm. Identified: {}.\n",
            env!("CARGO_PKG_VERSION"),
            self.report.n_ball,
            self.report.n_point,
            self.report.residual_mm.rms,
            self.report.residual_mm.max,
            self.params
                .iter()
                .map(|p| p.name())
                .collect::<Vec<_>>()
                .join(" ")
        );
        format!("{header}{}", self.model().to_toml_string())
    }

    /// `Ok` if the identification converged; a model from iterations that ran out is no
    /// calibration (Python, which returns the result to look at, shows `converged`).
    pub fn ensure_converged(&self) -> Result<(), CalibrationError> {
        let id = &self.identification;
        if id.converged {
            Ok(())
        } else {
            Err(CalibrationError::NotConverged {
                iterations: id.iterations,
                rms_mm: id.rms_mm,
            })
        }
    }

    /// Step 5, files: the calibrated model TOML and (if asked) the report JSON, each
    /// whole or not at all (after [`Calibration::ensure_converged`] in the CLI).
    pub fn write(&self, model: &Path, report: Option<&Path>) -> Result<(), IoError> {
        write_atomic(model, self.toml().as_bytes())?;
        if let Some(r) = report {
            write_atomic(r, self.report.to_json().as_bytes())?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use trical_core::sim::{self, Noise, PoseSpread};

    fn data_file(rel: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../data")
            .join(rel)
    }

    #[test]
    fn files_and_memory_take_the_same_way_and_the_outputs_load_again() {
        let dir = tempfile::tempdir().unwrap();
        let (robot, art_path) = (
            data_file("robots/kr6-r700-sixx.toml"),
            data_file("artifacts/thesis-4ball.toml"),
        );
        let truth = read_robot(&data_file("robots/kr6-r700-sixx-thesis.toml")).unwrap();
        let art = read_artifact(&art_path).unwrap();
        let meas =
            sim::ball_measurements(&truth, &art, 20, &PoseSpread::default(), &Noise::NONE, 1)
                .unwrap();
        let csv = dir.path().join("m.csv");
        crate::measurements::write_ball_csv(&csv, &meas).unwrap();
        let inputs = Inputs {
            robot: &robot,
            artifact: Some(&art_path),
            measurements: Some(&csv),
            points: None,
        };
        let s = Settings::default();
        let from_files = calibrate(inputs, &s).unwrap();
        let nominal = read_robot(&robot).unwrap();
        let in_memory = calibrate_data(
            &Data {
                nominal: &nominal,
                artifact: Some(&art),
                balls: &from_files_balls(&csv),
                points: &[],
                ball_file: None,
                point_file: None,
            },
            &s,
        )
        .unwrap();
        assert_eq!(from_files.report, in_memory.report);
        let (model, report) = (dir.path().join("cal.toml"), dir.path().join("r.json"));
        from_files.write(&model, Some(&report)).unwrap();
        let again = read_robot(&model).unwrap();
        for p in &from_files.params {
            assert_eq!(again.param(*p), from_files.model().param(*p), "{p}");
        }
        let json: Report =
            serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
        assert_eq!(json, from_files.report);
    }

    fn from_files_balls(csv: &Path) -> Vec<BallMeasurement> {
        crate::measurements::read_ball_csv(csv).unwrap()
    }

    #[test]
    fn missing_inputs_and_bad_options_are_refused_before_identifying() {
        let robot = data_file("robots/kr6-r700-sixx.toml");
        let csv = data_file("robots/kr6-r700-sixx.toml");
        let none = Inputs {
            robot: &robot,
            artifact: None,
            measurements: None,
            points: None,
        };
        let s = Settings::default();
        assert!(matches!(
            calibrate(none, &s),
            Err(CalibrationError::NoMeasurements)
        ));
        let no_art = Inputs {
            measurements: Some(&csv),
            ..none
        };
        assert!(matches!(
            calibrate(no_art, &s),
            Err(CalibrationError::NoArtifact)
        ));
        assert!(check_bound_mm(f64::INFINITY).is_err());
        assert_eq!(check_bound_mm(0.0).unwrap(), 0.0);
    }
}
