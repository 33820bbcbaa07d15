//! `trical identify`: calibrate a robot model from TriCal ball measurements and/or 3-D
//! point measurements; write the calibrated model and the report.

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, bail};
use trical_core::observation::{
    DEFAULT_SIGMA_BALL_MM, DEFAULT_SIGMA_POINT_MM, ball_observations, point_observations,
};
use trical_core::{IdentifyOptions, ParamId, identify};
use trical_io::report::Report;

/// Arguments of `trical identify`.
#[derive(Debug, clap::Args)]
pub struct IdentifyArgs {
    /// Starting (nominal) robot model TOML; its `[identify]` list (default: the thesis'
    /// 31) says which parameters to identify.
    #[arg(long, value_name = "FILE")]
    robot: PathBuf,
    /// Artifact TOML (ball centres); needed with --measurements.
    #[arg(long, value_name = "FILE")]
    artifact: Option<PathBuf>,
    /// TriCal ball measurements CSV (`ball,q1..q6,rx,ry,rz[,payload_kg]`).
    #[arg(long, value_name = "FILE.csv")]
    measurements: Option<PathBuf>,
    /// 3-D point (laser tracker) measurements CSV (`q1..q6,x,y,z`), world frame.
    #[arg(long, value_name = "FILE.csv")]
    points: Option<PathBuf>,
    /// Where to write the calibrated model TOML.
    #[arg(long, value_name = "FILE")]
    out: PathBuf,
    /// Where to write the report JSON.
    #[arg(long, value_name = "FILE")]
    report: Option<PathBuf>,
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
    /// Relative singular value below which a direction counts as unobservable.
    #[arg(long, default_value_t = 1e-8)]
    rank_tolerance: f64,
    /// Print the report JSON instead of the text summary.
    #[arg(long)]
    json: bool,
}

/// Run `trical identify`.
pub fn run(a: &IdentifyArgs) -> anyhow::Result<()> {
    let nominal = trical_io::read_robot(&a.robot)?;
    let mut obs = Vec::new();
    if let Some(m) = &a.measurements {
        let Some(art) = &a.artifact else {
            bail!("--measurements needs --artifact (the ball centres)");
        };
        let artifact = trical_io::read_artifact(art)?;
        let meas = trical_io::measurements::read_ball_csv(m)?;
        obs.extend(
            ball_observations(&artifact, &meas, a.sigma_ball_mm)
                .with_context(|| format!("{}", m.display()))?,
        );
    }
    if let Some(p) = &a.points {
        let pts = trical_io::measurements::read_point_csv(p)?;
        obs.extend(
            point_observations(&pts, a.sigma_point_mm)
                .with_context(|| format!("{}", p.display()))?,
        );
    }
    if obs.is_empty() {
        bail!("nothing to identify from: give --measurements (with --artifact) and/or --points");
    }
    let params: Vec<ParamId> = match &a.parameters {
        Some(names) => names
            .iter()
            .map(|n| ParamId::parse(n.trim()))
            .collect::<Result<_, _>>()?,
        None => nominal.identified_parameters(),
    };
    let opts = IdentifyOptions {
        max_iterations: a.max_iterations,
        rank_tolerance: a.rank_tolerance,
        truncate: a.truncate,
        ..IdentifyOptions::default()
    };
    let result = identify(&nominal, &obs, &params, &opts)?;
    let report = Report::new(&result, &obs);
    let header = format!(
        "# Calibrated by trical {} (`trical identify`) from {} ball and {} point measurements;\n\
         # residual RMS {:.4} mm, max {:.4} mm. Identified: {}.\n",
        env!("CARGO_PKG_VERSION"),
        report.n_ball,
        report.n_point,
        report.residual_mm.rms,
        report.residual_mm.max,
        params
            .iter()
            .map(|p| p.name())
            .collect::<Vec<_>>()
            .join(" ")
    );
    trical_io::write_atomic(
        &a.out,
        format!("{header}{}", result.model.to_toml_string()).as_bytes(),
    )?;
    if let Some(r) = &a.report {
        trical_io::write_atomic(r, report.to_json().as_bytes())?;
    }
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    if a.json {
        writeln!(out, "{}", report.to_json())?;
        return Ok(());
    }
    writeln!(
        out,
        "identified {} parameters from {} ball + {} point measurements: {} after {} iterations",
        params.len(),
        report.n_ball,
        report.n_point,
        if report.converged {
            "converged"
        } else {
            "NOT converged"
        },
        report.iterations
    )?;
    writeln!(
        out,
        "residual RMS {:.4} mm, max {:.4} mm; sigma factor {:.3}; O1 {:.4e}",
        report.residual_mm.rms,
        report.residual_mm.max,
        report.sigma_factor,
        report.observability.O1
    )?;
    if !report.truncated.is_empty() {
        writeln!(
            out,
            "TRUNCATED SVD: these directions were not determined by the data and were left as they were:"
        )?;
        for d in &report.truncated {
            writeln!(out, "  {}", d.join(" + "))?;
        }
    }
    writeln!(
        out,
        "{:<12} {:>7} {:>14} {:>14} {:>12}",
        "parameter", "unit", "nominal", "identified", "std"
    )?;
    for p in &report.parameters {
        writeln!(
            out,
            "{:<12} {:>7} {:>14.6} {:>14.6} {:>12.3e}",
            p.name, p.unit, p.nominal, p.identified, p.std
        )?;
    }
    for c in &report.correlations {
        writeln!(out, "correlated: {} ~ {} (r = {:+.3})", c.a, c.b, c.r)?;
    }
    for g in &report.residuals_per_group {
        let what = g.ball.map_or("points".to_string(), |b| format!("ball {b}"));
        writeln!(
            out,
            "residuals {what:<8} n {:>3}  rms {:.4} mm  max {:.4} mm",
            g.n, g.rms, g.max
        )?;
    }
    writeln!(out, "calibrated model written to {}", a.out.display())?;
    Ok(())
}
