//! `trical identify`: calibrate a robot model from TriCal ball measurements and/or 3-D
//! point measurements; write the calibrated model and the report. With `--batch DIR`,
//! the same for every robot folder of DIR (see `batch`).
//!
//! This file only parses the flags and prints: reading, identifying, the report and the
//! files are io's calibration pipeline ([`trical_io::calibration`]), which the batch and
//! Python run too.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::bail;
use trical_core::IdentifyOptions;
use trical_core::Joints;
use trical_core::observation::{DEFAULT_SIGMA_BALL_MM, DEFAULT_SIGMA_POINT_MM};
use trical_core::predict::{DEFAULT_DRAWS, Prediction, predict_from_fit};
use trical_core::term_selection::CvOptions;
use trical_io::calibration::{self, Calibration, CalibrationError, Inputs};

use crate::exit;

/// Arguments of `trical identify`.
#[derive(Debug, clap::Args)]
pub struct IdentifyArgs {
    /// Starting (nominal) robot model TOML; its `[identify]` list (default: the thesis'
    /// 31) says which parameters to identify.
    #[arg(
        long,
        value_name = "FILE",
        required_unless_present = "batch",
        conflicts_with = "batch"
    )]
    robot: Option<PathBuf>,
    /// Artifact TOML (ball centres); needed with --measurements.
    #[arg(long, value_name = "FILE", conflicts_with = "batch")]
    artifact: Option<PathBuf>,
    /// TriCal ball measurements CSV (`ball,q1..q6,rx,ry,rz[,payload_kg]`).
    #[arg(long, value_name = "FILE.csv", conflicts_with = "batch")]
    measurements: Option<PathBuf>,
    /// 3-D point (laser tracker) measurements CSV (`q1..q6,x,y,z`), world frame.
    #[arg(long, value_name = "FILE.csv", conflicts_with = "batch")]
    points: Option<PathBuf>,
    /// Where to write the calibrated model TOML; with --batch, the output folder
    /// (default: DIR itself), which gets `<robot>/calibrated.toml`, `<robot>/report.json`,
    /// `summary.json` and `summary.txt`.
    #[arg(long, value_name = "FILE|DIR", required_unless_present = "batch")]
    out: Option<PathBuf>,
    /// Where to write the report JSON.
    #[arg(long, value_name = "FILE", conflicts_with = "batch")]
    report: Option<PathBuf>,
    /// Where to write the HTML report (`report.html`: residuals, parameters and their σ,
    /// correlations, the predicted accuracy; one self-contained file).
    #[arg(long, value_name = "FILE.html", conflicts_with = "batch")]
    html: Option<PathBuf>,
    /// Calibrate every robot folder of DIR (`robot.toml`, `artifact.toml`,
    /// `measurements.csv` and/or `points.csv`, optional `validation-points.csv`).
    #[arg(long, value_name = "DIR")]
    batch: Option<PathBuf>,
    /// Joint sets (CSV `q1..q6`, degrees) to predict the calibrated accuracy on (default:
    /// the identification poses themselves).
    #[arg(long, value_name = "FILE.csv", conflicts_with = "batch")]
    validation: Option<PathBuf>,
    /// Exit status 2 when a robot's residual RMS (or, with validation points, the
    /// calibrated model's mean validation error) is above this, mm.
    #[arg(long, value_name = "MM")]
    fail_above: Option<f64>,
    #[command(flatten)]
    settings: Settings,
}

/// How every robot is identified (the same flags in single and batch mode).
#[derive(Debug, Clone, clap::Args)]
pub struct Settings {
    /// σ of a ball equation per coordinate, mm (indicators + repeatability).
    #[arg(long, value_name = "MM", default_value_t = DEFAULT_SIGMA_BALL_MM)]
    sigma_ball_mm: f64,
    /// σ of a point measurement per coordinate, mm.
    #[arg(long, value_name = "MM", default_value_t = DEFAULT_SIGMA_POINT_MM)]
    sigma_point_mm: f64,
    /// Identify these parameters instead of the model's list (comma-separated names).
    #[arg(long, value_name = "NAMES", value_delimiter = ',')]
    parameters: Option<Vec<String>>,
    /// Solve with a truncated SVD when the data leave directions undetermined (the report
    /// lists them) instead of refusing.
    #[arg(long)]
    truncate: bool,
    /// Maximum Gauss–Newton iterations.
    #[arg(long, default_value_t = 50)]
    max_iterations: usize,
    /// Relative (physically scaled) singular value below which a direction counts as
    /// unobservable.
    #[arg(long, default_value_t = 1e-8)]
    rank_tolerance: f64,
    /// Largest a-priori σ a parameter direction may have, mm at the arm's reach (lengths
    /// in mm, angles × the arm length); beyond it the data are refused (or, with
    /// --truncate, the direction is dropped).
    #[arg(long, value_name = "MM", default_value_t = 1.0)]
    max_std_mm: f64,
    /// Also identify the joints' transmission errors (once- and twice-per-turn terms,
    /// `theta<i>_sin1..cos2`) that cross-validation on held-out poses accepts (the report
    /// gives the selection).
    #[arg(long)]
    harmonics: bool,
    /// Folds of that cross-validation.
    #[arg(long, value_name = "K", default_value_t = CvOptions::default().folds, requires = "harmonics")]
    cv_folds: usize,
    /// Then drop single (joint, order) pairs while that lowers the cross-validated error
    /// (off by default: on ball data it validated worse, BENCHMARKS.md).
    #[arg(long, requires = "harmonics")]
    cv_backward: bool,
    /// A robust loss against the odd bad centring: Huber weights beyond K robust σ's of
    /// the residual norms (iteratively reweighted; docs/formats.md).
    #[arg(long, value_name = "K", num_args = 0..=1, default_missing_value = "3")]
    robust: Option<f64>,
    /// Regularise toward the nominal model with a prior σ of MM at the arm's reach, for
    /// weakly determined parameters (the report gives each parameter's bias;
    /// docs/formats.md).
    #[arg(long, value_name = "MM")]
    prior_mm: Option<f64>,
    /// Weighted least squares: weigh each equation by joint-angle errors of these σ's
    /// (degrees, one per joint) seen at its pose, on top of its measurement σ
    /// (docs/formats.md).
    #[arg(long, value_delimiter = ',', value_name = "S1,..,S6")]
    joint_sigma_deg: Option<Vec<f64>>,
}

impl Settings {
    /// The pipeline's settings from the flags (names parsed; every value is judged by
    /// the pipeline and core).
    pub fn pipeline(&self) -> anyhow::Result<calibration::Settings> {
        let parameters = match &self.parameters {
            Some(names) => Some(calibration::parse_parameters(names)?),
            None => None,
        };
        Ok(calibration::Settings {
            sigma_ball_mm: self.sigma_ball_mm,
            sigma_point_mm: self.sigma_point_mm,
            parameters,
            options: IdentifyOptions {
                max_iterations: self.max_iterations,
                rank_tolerance: self.rank_tolerance,
                max_std_mm: self.max_std_mm,
                truncate: self.truncate,
                prior_mm: self.prior_mm,
                ..IdentifyOptions::default()
            },
            harmonics: self.harmonics.then_some(CvOptions {
                folds: self.cv_folds,
                backward: self.cv_backward,
                ..CvOptions::default()
            }),
            robust_k: self.robust,
            joint_sigma_deg: match &self.joint_sigma_deg {
                None => None,
                Some(v) => Some(<[f64; 6]>::try_from(v.as_slice()).map_err(|_| {
                    anyhow::anyhow!("--joint-sigma-deg takes six σ's, not {}", v.len())
                })?),
            },
        })
    }
}

/// A pipeline error for `main`: file errors as themselves (so that the exit status sees
/// them), the rest with the flags that fix them.
pub fn pipeline_error(e: CalibrationError) -> anyhow::Error {
    match e {
        CalibrationError::Io(io) => io.into(),
        CalibrationError::NoMeasurements => {
            anyhow::anyhow!("{e}: give --measurements (with --artifact) and/or --points")
        }
        CalibrationError::NoArtifact => anyhow::anyhow!("{e}: --measurements needs --artifact"),
        CalibrationError::NotConverged { .. } => anyhow::anyhow!("{e} (--max-iterations)"),
        // Core's error itself (the exit status reads it), with the file as its context:
        // the variant's own message would print the core message twice in a chain.
        CalibrationError::Core { file, source } => match file {
            Some(f) => anyhow::Error::new(source).context(f.display().to_string()),
            None => anyhow::Error::new(source),
        },
    }
}

/// The text summary of `trical identify`, with the predicted accuracy (or why there is
/// none) over the pool named `pool`.
pub fn text(
    cal: &Calibration,
    out_path: &Path,
    predicted: &Result<Prediction, trical_core::CoreError>,
    pool: &str,
) -> String {
    let report = &cal.report;
    let mut t = String::new();
    // Writing to a String cannot fail.
    let _ = writeln!(
        t,
        "identified {} parameters from {} ball + {} point measurements: {} after {} iterations",
        cal.params.len(),
        report.n_ball,
        report.n_point,
        if report.converged {
            "converged"
        } else {
            "NOT converged"
        },
        report.iterations
    );
    let _ = writeln!(
        t,
        "residual RMS {:.4} mm, max {:.4} mm; sigma factor {:.3}; O1 {:.4e}",
        report.residual_mm.rms,
        report.residual_mm.max,
        report.sigma_factor,
        report.observability.O1
    );
    if !report.truncated.is_empty() {
        let _ = writeln!(
            t,
            "TRUNCATED SVD: these directions were not determined by the data and were left as they were:"
        );
        for d in &report.truncated {
            let _ = writeln!(t, "  {}", d.join(" + "));
        }
    }
    let _ = writeln!(
        t,
        "{:<12} {:>7} {:>14} {:>14} {:>12}",
        "parameter", "unit", "nominal", "identified", "std"
    );
    for p in &report.parameters {
        let _ = writeln!(
            t,
            "{:<12} {:>7} {:>14.6} {:>14.6} {:>12.3e}",
            p.name, p.unit, p.nominal, p.identified, p.std
        );
    }
    for c in &report.correlations {
        let _ = writeln!(t, "correlated: {} ~ {} (r = {:+.3})", c.a, c.b, c.r);
    }
    for g in &report.residuals_per_group {
        let what = g.ball.map_or("points".to_string(), |b| format!("ball {b}"));
        let _ = writeln!(
            t,
            "residuals {what:<8} n {:>3}  rms {:.4} mm  max {:.4} mm",
            g.n, g.rms, g.max
        );
    }
    match predicted {
        Ok(p) => t.push_str(&crate::prediction::text(p, pool)),
        Err(trical_core::CoreError::RankDeficient { unidentifiable }) => {
            let _ = writeln!(
                t,
                "predicted accuracy: not available (the data leave {} undetermined; a truncated solution has no prediction)",
                unidentifiable.join(" + ")
            );
        }
        Err(e) => {
            let _ = writeln!(t, "predicted accuracy: not available ({e})");
        }
    }
    let _ = writeln!(t, "calibrated model written to {}", out_path.display());
    t
}

/// The validation pool of the prediction: the joint sets of `file` (degrees → rad), or
/// the identification poses; and the words saying which.
fn validation_pool(
    file: Option<&Path>,
    obs: &[trical_core::Observation],
) -> anyhow::Result<(Vec<Joints>, String)> {
    match file {
        Some(f) => {
            let deg = crate::joints_csv::read(f)?;
            if deg.is_empty() {
                bail!("{}: no joint set to predict the accuracy on", f.display());
            }
            let q = deg.iter().map(|q| q.map(f64::to_radians)).collect();
            Ok((q, f.display().to_string()))
        }
        None => Ok((
            obs.iter().map(|o| o.q).collect(),
            "the identification poses".into(),
        )),
    }
}

/// The predicted accuracy of a calibration from its achieved residuals over `pool`;
/// `Err` with core's reason when it cannot be made (a truncated solution), which is
/// reported but does not undo the calibration.
fn prediction(
    cal: &Calibration,
    obs: &[trical_core::Observation],
    pool: &[Joints],
) -> Result<Prediction, trical_core::CoreError> {
    predict_from_fit(
        &cal.identification,
        obs,
        &cal.params,
        pool,
        DEFAULT_DRAWS,
        0,
    )
}

/// The report with the prediction beside it (the report's keys in their order, then
/// `prediction` when there is one).
#[derive(serde::Serialize)]
struct ReportWithPrediction<'a> {
    #[serde(flatten)]
    report: &'a trical_io::report::Report,
    #[serde(skip_serializing_if = "Option::is_none")]
    prediction: Option<serde_json::Value>,
}

/// The report JSON of `trical identify` (the `--report` file and the `--json` output):
/// io's report and the predicted accuracy over the pool named `pool`.
fn report_json(
    cal: &Calibration,
    predicted: &Result<Prediction, trical_core::CoreError>,
    pool: &str,
) -> anyhow::Result<String> {
    let prediction = match predicted {
        Ok(p) => Some(crate::prediction::json(p, pool, &cal.params)?),
        Err(_) => None,
    };
    Ok(serde_json::to_string_pretty(&ReportWithPrediction {
        report: &cal.report,
        prediction,
    })?)
}

/// Write the HTML report of an identification (io's page: no validation points here;
/// `trical validate --report --html` adds them).
fn write_html(
    path: &Path,
    robot: &Path,
    cal: &Calibration,
    predicted: &Result<Prediction, trical_core::CoreError>,
    pool: &str,
) -> anyhow::Result<()> {
    use trical_io::report_html::{ReportPage, render};
    let page = ReportPage {
        title: format!(
            "trical calibration report — {}",
            cal.identification.model.name
        ),
        context: vec![format!(
            "Starting model {}; {} parameters identified.",
            robot.display(),
            cal.params.len()
        )],
        validation: None,
        identification: Some(&cal.report),
        prediction: predicted
            .as_ref()
            .ok()
            .map(|p| trical_io::report::PredictedAccuracy::new(p, pool)),
    };
    trical_io::files::write_atomic(path, render(&page).as_bytes())?;
    Ok(())
}

/// Run `trical identify`.
pub fn run(a: &IdentifyArgs, json: bool) -> anyhow::Result<()> {
    if let Some(dir) = &a.batch {
        let out = a.out.clone().unwrap_or_else(|| dir.clone());
        return crate::batch::run(dir, &out, &a.settings, a.fail_above, json);
    }
    let (Some(robot), Some(out)) = (&a.robot, &a.out) else {
        bail!("give --robot and --out (or --batch DIR)");
    };
    let inputs = Inputs {
        robot,
        artifact: a.artifact.as_deref(),
        measurements: a.measurements.as_deref(),
        points: a.points.as_deref(),
    };
    let bound = a
        .fail_above
        .map(calibration::check_bound_mm)
        .transpose()
        .map_err(pipeline_error)?;
    let settings = a.settings.pipeline()?;
    let loaded = calibration::read(inputs).map_err(pipeline_error)?;
    let data = loaded.data();
    let obs = calibration::observations(&data, &settings).map_err(pipeline_error)?;
    // A validation file that does not read is refused before the work.
    let (pool, pool_name) = validation_pool(a.validation.as_deref(), &obs)?;
    let cal = calibration::calibrate_data(&data, &settings).map_err(pipeline_error)?;
    cal.ensure_converged().map_err(pipeline_error)?;
    let predicted = prediction(&cal, &obs, &pool);
    if let Err(e) = &predicted {
        log::debug!("no accuracy prediction: {e}");
    }
    let report = report_json(&cal, &predicted, &pool_name)?;
    cal.write(out, None)?;
    if let Some(r) = &a.report {
        trical_io::files::write_atomic(r, report.as_bytes())?;
    }
    if let Some(h) = &a.html {
        write_html(h, robot, &cal, &predicted, &pool_name)?;
    }
    log::info!(
        "calibrated model written to {}{}",
        out.display(),
        a.report
            .as_ref()
            .map_or(String::new(), |r| format!(", report to {}", r.display()))
    );
    if json {
        crate::output::text(&report)?;
    } else {
        crate::output::text(&text(&cal, out, &predicted, &pool_name))?;
    }
    if let Some(bound) = bound {
        let rms = cal.report.residual_mm.rms;
        if rms > bound {
            return Err(exit::Coded {
                code: exit::BOUND,
                message: format!(
                    "{}: residual RMS {rms:.4} mm is above --fail-above {bound} mm",
                    robot.display()
                ),
            }
            .into());
        }
    }
    Ok(())
}
