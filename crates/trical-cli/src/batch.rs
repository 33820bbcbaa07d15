//! `trical identify --batch DIR`: calibrate every robot of a folder, as a CI job does, and
//! judge each against `--fail-above`.
//!
//! One sub-folder per robot (its name is the robot's name in the summary), with fixed
//! file names so a CI job needs no configuration (README "Batch identification (CI)"):
//! `robot.toml` (nominal model), `artifact.toml` (needed with `measurements.csv`),
//! `measurements.csv` (TriCal balls) and/or `points.csv` (tracker points, identification
//! input), optionally `validation-points.csv` (tracker points kept out of the
//! identification). Hidden folders, plain files and the output folder itself are skipped.
//!
//! A broken robot never stops the batch: its error goes into the summary, and each
//! robot's files are written as soon as it is done, so a failure later (even of the
//! summary itself) loses nothing already computed.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;
use serde_json::Value;
use trical_core::validate::{ErrorStats, position_errors, stats};
use trical_io::IoError;
use trical_io::calibration::{self, Calibration, Inputs, calibrate};
use trical_io::report::ResidualStats;

use crate::exit;
use crate::identify::{Settings, pipeline_error};

/// The nominal model of a robot folder.
pub const ROBOT: &str = "robot.toml";
/// The artifact (ball centres).
pub const ARTIFACT: &str = "artifact.toml";
/// TriCal ball measurements.
pub const MEASUREMENTS: &str = "measurements.csv";
/// Tracker points used for the identification.
pub const POINTS: &str = "points.csv";
/// Tracker points used only to validate.
pub const VALIDATION: &str = "validation-points.csv";
/// What each robot's output folder gets.
pub const CALIBRATED: &str = "calibrated.toml";
/// The identification report.
pub const REPORT: &str = "report.json";
/// Validation statistics (when there are validation points).
pub const VALIDATION_JSON: &str = "validation.json";

/// One robot's line of the summary (docs/formats.md).
#[derive(Debug, Serialize)]
struct RobotLine {
    robot: String,
    /// `ok`, `above_bound` or `failed`.
    status: &'static str,
    exit_code: u8,
    error: Option<String>,
    n_ball: Option<usize>,
    n_point: Option<usize>,
    iterations: Option<usize>,
    converged: Option<bool>,
    residual_mm: Option<ResidualStats>,
    validation: Option<Value>,
    /// The number compared with `--fail-above`, mm.
    judged_mm: Option<f64>,
    /// `validation_mean` or `residual_rms`.
    judged_by: Option<&'static str>,
    files: Vec<String>,
}

#[derive(Debug, Serialize)]
struct Counts {
    ok: usize,
    above_bound: usize,
    failed: usize,
}

#[derive(Debug, Serialize)]
struct Summary {
    batch: String,
    out: String,
    fail_above_mm: Option<f64>,
    robots: Vec<RobotLine>,
    counts: Counts,
    exit_code: u8,
}

/// What one robot folder gave.
struct Done {
    cal: Calibration,
    validation: Option<(ErrorStats, ErrorStats)>,
    files: Vec<PathBuf>,
}

fn read_err(path: &Path) -> impl FnOnce(std::io::Error) -> IoError + '_ {
    move |cause| IoError::Read {
        path: path.to_path_buf(),
        cause,
    }
}

fn write_err(path: &Path) -> impl FnOnce(std::io::Error) -> IoError + '_ {
    move |cause| IoError::Write {
        path: path.to_path_buf(),
        cause,
    }
}

/// The robot folders of `dir`, by name; `out` is skipped when it lies inside `dir`.
fn robot_folders(dir: &Path, out: &Path) -> anyhow::Result<Vec<(String, PathBuf)>> {
    let out_canon = std::fs::canonicalize(out).ok();
    let mut folders = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(read_err(dir))? {
        let entry = entry.map_err(read_err(dir))?;
        let path = entry.path();
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') || !path.is_dir() {
            continue;
        }
        if out_canon.is_some() && std::fs::canonicalize(&path).ok() == out_canon {
            continue;
        }
        folders.push((name, path));
    }
    folders.sort();
    Ok(folders)
}

/// Remove what an earlier run wrote for this robot, so a robot that fails now does not
/// leave a calibrated model that looks current.
fn remove_stale(out_dir: &Path) -> anyhow::Result<()> {
    for f in [CALIBRATED, REPORT, VALIDATION_JSON] {
        let p = out_dir.join(f);
        match std::fs::remove_file(&p) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(write_err(&p)(e).into()),
        }
    }
    Ok(())
}

/// Identify one robot folder and write its files into `out_dir`.
fn one_robot(folder: &Path, out_dir: &Path, s: &calibration::Settings) -> anyhow::Result<Done> {
    remove_stale(out_dir)?;
    let file = |name: &str| Some(folder.join(name)).filter(|p| p.exists());
    let Some(robot) = file(ROBOT) else {
        anyhow::bail!("{}: no {ROBOT} (the nominal model)", folder.display());
    };
    let (artifact, measurements, points) = (file(ARTIFACT), file(MEASUREMENTS), file(POINTS));
    if measurements.is_none() && points.is_none() {
        anyhow::bail!(
            "{}: neither {MEASUREMENTS} nor {POINTS}: nothing to identify from",
            folder.display()
        );
    }
    if measurements.is_some() && artifact.is_none() {
        anyhow::bail!(
            "{}: {MEASUREMENTS} needs {ARTIFACT} (the ball centres)",
            folder.display()
        );
    }
    // Validation points are read first: a malformed file fails the robot before the
    // (slower) identification.
    let validation_points = match file(VALIDATION) {
        Some(p) => {
            let pts = trical_io::measurements::read_point_csv(&p)?;
            if pts.is_empty() {
                anyhow::bail!("{}: no point measurements", p.display());
            }
            Some(pts)
        }
        None => None,
    };
    let inputs = Inputs {
        robot: &robot,
        artifact: artifact.as_deref(),
        measurements: measurements.as_deref(),
        points: points.as_deref(),
    };
    let cal = calibrate(inputs, s).map_err(pipeline_error)?;
    cal.ensure_converged().map_err(pipeline_error)?;
    std::fs::create_dir_all(out_dir).map_err(write_err(out_dir))?;
    let (model, report) = (out_dir.join(CALIBRATED), out_dir.join(REPORT));
    cal.write(&model, Some(&report))?;
    let mut files = vec![model, report];
    let validation = match validation_points {
        Some(pts) => {
            let e_nom = stats(&position_errors(&cal.nominal, &pts));
            let e_cal = stats(&position_errors(cal.model(), &pts));
            let path = out_dir.join(VALIDATION_JSON);
            let doc = validation_json(&e_nom, &e_cal);
            trical_io::write_atomic(&path, serde_json::to_string_pretty(&doc)?.as_bytes())?;
            files.push(path);
            Some((e_nom, e_cal))
        }
        None => None,
    };
    Ok(Done {
        cal,
        validation,
        files,
    })
}

/// `{n, nominal, calibrated}`: the shape of `trical validate --json`.
fn validation_json(nominal: &ErrorStats, calibrated: &ErrorStats) -> Value {
    serde_json::json!({
        "n": nominal.n,
        "nominal": crate::validate::stats_json(nominal),
        "calibrated": crate::validate::stats_json(calibrated),
    })
}

fn line(name: &str, folder: &Path, result: anyhow::Result<Done>, bound: Option<f64>) -> RobotLine {
    match result {
        Ok(d) => {
            let r = &d.cal.report;
            let (judged, by) = match &d.validation {
                Some((_, cal)) => (cal.mean, "validation_mean"),
                None => (r.residual_mm.rms, "residual_rms"),
            };
            let above = bound.is_some_and(|b| judged.is_nan() || judged > b);
            if above {
                log::warn!("{name}: {by} {judged:.4} mm is above --fail-above");
            } else {
                log::info!("{name}: {by} {judged:.4} mm");
            }
            RobotLine {
                robot: name.to_string(),
                status: if above { "above_bound" } else { "ok" },
                exit_code: if above { exit::BOUND } else { exit::OK },
                error: None,
                n_ball: Some(r.n_ball),
                n_point: Some(r.n_point),
                iterations: Some(r.iterations),
                converged: Some(r.converged),
                residual_mm: Some(r.residual_mm.clone()),
                validation: d.validation.map(|(n, c)| validation_json(&n, &c)),
                judged_mm: Some(judged),
                judged_by: Some(by),
                files: d.files.iter().map(|p| p.display().to_string()).collect(),
            }
        }
        Err(e) => {
            // Say where: file errors name their file already; others (rank-deficient
            // data) get the robot folder.
            let mut message = format!("{e:#}");
            let here = folder.display().to_string();
            if !message.contains(&here) {
                message = format!("{here}: {message}");
            }
            log::warn!("{name}: failed: {message}");
            RobotLine {
                robot: name.to_string(),
                status: "failed",
                exit_code: exit::code(&e),
                error: Some(message),
                n_ball: None,
                n_point: None,
                iterations: None,
                converged: None,
                residual_mm: None,
                validation: None,
                judged_mm: None,
                judged_by: None,
                files: Vec::new(),
            }
        }
    }
}

fn opt<T: std::fmt::Display>(v: Option<T>, f: impl Fn(T) -> String) -> String {
    v.map_or_else(|| "-".to_string(), f)
}

/// The text table (`summary.txt`, and stdout without `--json`).
fn text(s: &Summary) -> String {
    let mut t = String::new();
    let width = s
        .robots
        .iter()
        .map(|r| r.robot.chars().count())
        .max()
        .unwrap_or(5)
        .max(5);
    // Writing to a String cannot fail.
    let _ = writeln!(
        t,
        "{:<width$}  {:<11} {:>6} {:>7} {:>5} {:>9} {:>9} {:>6} {:>10} {:>10}",
        "robot",
        "status",
        "n_ball",
        "n_point",
        "iter",
        "rms_mm",
        "max_mm",
        "val_n",
        "val_nom_mm",
        "val_cal_mm"
    );
    for r in &s.robots {
        let status = match r.status {
            "ok" => "ok",
            "above_bound" => "ABOVE",
            _ => "FAILED",
        };
        let v = |k: &str| {
            r.validation
                .as_ref()
                .and_then(|v| v[k]["mean"].as_f64())
                .map_or("-".to_string(), |x| format!("{x:.4}"))
        };
        let _ = writeln!(
            t,
            "{:<width$}  {:<11} {:>6} {:>7} {:>5} {:>9} {:>9} {:>6} {:>10} {:>10}",
            r.robot,
            status,
            opt(r.n_ball, |x| x.to_string()),
            opt(r.n_point, |x| x.to_string()),
            opt(r.iterations, |x| x.to_string()),
            opt(r.residual_mm.as_ref().map(|x| x.rms), |x| format!("{x:.4}")),
            opt(r.residual_mm.as_ref().map(|x| x.max), |x| format!("{x:.4}")),
            opt(r.validation.as_ref().and_then(|v| v["n"].as_u64()), |x| x
                .to_string()),
            v("nominal"),
            v("calibrated"),
        );
        if let Some(e) = &r.error {
            let _ = writeln!(t, "{:<width$}  error (exit {}): {e}", "", r.exit_code);
        }
    }
    let bound = s
        .fail_above_mm
        .map_or("no --fail-above bound".to_string(), |b| {
            format!("{} above --fail-above {b} mm", s.counts.above_bound)
        });
    let _ = writeln!(
        t,
        "{} robot(s): {} ok, {bound}, {} failed; exit status {}; outputs in {}",
        s.robots.len(),
        s.counts.ok,
        s.counts.failed,
        s.exit_code,
        s.out
    );
    t
}

/// Run the batch over `dir`, writing into `out`.
pub fn run(
    dir: &Path,
    out: &Path,
    s: &Settings,
    bound: Option<f64>,
    json: bool,
) -> anyhow::Result<()> {
    if !dir.is_dir() {
        // Let the OS say why (missing: input error; unreadable: I/O failure).
        std::fs::read_dir(dir).map_err(read_err(dir))?;
        anyhow::bail!("{}: --batch needs a folder", dir.display());
    }
    let bound = bound
        .map(calibration::check_bound_mm)
        .transpose()
        .map_err(pipeline_error)?;
    let settings = s.pipeline()?;
    std::fs::create_dir_all(out).map_err(write_err(out))?;
    let folders = robot_folders(dir, out)?;
    if folders.is_empty() {
        anyhow::bail!(
            "{}: no robot folders (one sub-folder per robot, with {ROBOT} and {MEASUREMENTS} and/or {POINTS})",
            dir.display()
        );
    }
    let mut robots = Vec::with_capacity(folders.len());
    for (k, (name, folder)) in folders.iter().enumerate() {
        log::info!("[{}/{}] {name}", k + 1, folders.len());
        let result = one_robot(folder, &out.join(name), &settings);
        robots.push(line(name, folder, result, bound));
    }
    let count = |st: &str| robots.iter().filter(|r| r.status == st).count();
    let counts = Counts {
        ok: count("ok"),
        above_bound: count("above_bound"),
        failed: count("failed"),
    };
    let code = robots
        .iter()
        .fold(exit::OK, |c, r| exit::worst(c, r.exit_code));
    let summary = Summary {
        batch: dir.display().to_string(),
        out: out.display().to_string(),
        fail_above_mm: bound,
        robots,
        counts,
        exit_code: code,
    };
    let doc = serde_json::to_string_pretty(&summary)?;
    let table = text(&summary);
    // Print first: if the summary files cannot be written, the table is still seen.
    if json {
        crate::output::json_line(&summary)?;
    } else {
        crate::output::text(&table)?;
    }
    trical_io::write_atomic(&out.join("summary.json"), doc.as_bytes())?;
    trical_io::write_atomic(&out.join("summary.txt"), table.as_bytes())?;
    if code == exit::OK {
        return Ok(());
    }
    let which = |st: &str| {
        summary
            .robots
            .iter()
            .filter(|r| r.status == st)
            .map(|r| r.robot.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut parts = Vec::new();
    if summary.counts.failed > 0 {
        parts.push(format!(
            "{} robot(s) failed ({})",
            summary.counts.failed,
            which("failed")
        ));
    }
    if summary.counts.above_bound > 0 {
        parts.push(format!(
            "{} robot(s) above --fail-above {} mm ({})",
            summary.counts.above_bound,
            bound.unwrap_or(f64::NAN),
            which("above_bound")
        ));
    }
    Err(exit::Coded {
        code,
        message: format!(
            "batch {}: {}; see {}",
            dir.display(),
            parts.join("; "),
            out.join("summary.txt").display()
        ),
    }
    .into())
}
