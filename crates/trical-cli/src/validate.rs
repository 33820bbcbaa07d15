//! `trical validate`: position errors of a nominal and a calibrated model on independent
//! point measurements, optionally registered from the tracker's frame via nests, and the
//! ISO 9283 AP/RP of repeated poses.

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, bail};
use serde_json::{Value, json};
use trical_core::PointMeasurement;
use trical_core::validate::{ErrorStats, best_fit_rigid, iso9283, position_errors, stats};

/// Arguments of `trical validate`.
#[derive(Debug, clap::Args)]
pub struct ValidateArgs {
    /// Nominal robot model TOML.
    #[arg(long, value_name = "FILE")]
    nominal: PathBuf,
    /// Calibrated robot model TOML.
    #[arg(long, value_name = "FILE")]
    calibrated: PathBuf,
    /// Point measurements CSV (`q1..q6,x,y,z`): world frame, or the tracker's frame with
    /// --nests.
    #[arg(long, value_name = "FILE.csv")]
    points: PathBuf,
    /// Nests measured in both frames (`x_world,y_world,z_world,x_tracker,y_tracker,z_tracker`,
    /// ≥ 3 non-collinear rows): the points are registered from the tracker's frame to the
    /// world frame before comparing.
    #[arg(long, value_name = "FILE.csv")]
    nests: Option<PathBuf>,
    /// Where to write the HTML report (`report.html`: error histograms of both models,
    /// error versus position, the table; one self-contained file).
    #[arg(long, value_name = "FILE.html")]
    html: Option<PathBuf>,
    /// The identification report (`trical identify --report`) of the calibrated model:
    /// the HTML report then shows the identification and the predicted accuracy too.
    #[arg(long, value_name = "FILE.json", requires = "html")]
    report: Option<PathBuf>,
}

/// `{mean, max, std, rms}` of docs/formats.md.
pub(crate) fn stats_json(s: &ErrorStats) -> Value {
    json!({"mean": s.mean, "max": s.max, "std": s.std, "rms": s.rms})
}

/// Register `points` from the tracker's frame to the world frame on the nests of `path`:
/// the transform and the nests' residuals.
fn register(
    path: &std::path::Path,
    points: &mut [PointMeasurement],
) -> anyhow::Result<(trical_core::Frame, Vec<f64>)> {
    let nests = trical_io::measurements::read_nest_csv(path)?;
    let tracker: Vec<_> = nests.iter().map(|n| n.tracker.into()).collect();
    let world: Vec<_> = nests.iter().map(|n| n.world.into()).collect();
    let (t, residuals) = best_fit_rigid(&tracker, &world)
        .with_context(|| format!("registering the nests of {}", path.display()))?;
    for p in points.iter_mut() {
        let x = t.transform_point(&p.xyz.into());
        p.xyz = [x[0], x[1], x[2]];
    }
    Ok((t, residuals))
}

/// Write the HTML report of a validation (io's page), with the identification and its
/// prediction when `--report` gave them.
fn write_html(
    path: &std::path::Path,
    a: &ValidateArgs,
    points: &[PointMeasurement],
    [errors_nom, errors_cal]: [&[f64]; 2],
    registered: bool,
) -> anyhow::Result<()> {
    use trical_io::report_html::{ReportPage, ValidationSet, render};
    let report = a
        .report
        .as_deref()
        .map(trical_io::report::read_report_file)
        .transpose()?;
    let calibrated_name = trical_io::read_robot(&a.calibrated)?.name;
    let positions: Vec<[f64; 3]> = points.iter().map(|p| p.xyz).collect();
    let page = ReportPage {
        title: format!("trical validation report — {calibrated_name}"),
        context: vec![format!(
            "Nominal model {}, calibrated model {}, {} points from {}{}.",
            a.nominal.display(),
            a.calibrated.display(),
            points.len(),
            a.points.display(),
            if registered {
                " (registered on the nests)"
            } else {
                ""
            }
        )],
        validation: Some(ValidationSet {
            rows: vec![
                ("nominal model".into(), stats(errors_nom)),
                ("calibrated model".into(), stats(errors_cal)),
            ],
            nominal_mm: errors_nom,
            calibrated_mm: errors_cal,
            positions_mm: &positions,
        }),
        identification: report.as_ref().map(|r| &r.0),
        prediction: report.as_ref().and_then(|r| r.1.clone()),
    };
    trical_io::files::write_atomic(path, render(&page).as_bytes())?;
    Ok(())
}

/// Run `trical validate`.
pub fn run(a: &ValidateArgs, json: bool) -> anyhow::Result<()> {
    let nominal = trical_io::read_robot(&a.nominal)?;
    let calibrated = trical_io::read_robot(&a.calibrated)?;
    // Joints beyond the nominal model's limits (by more than the margin) are refused.
    let mut points: Vec<PointMeasurement> =
        trical_io::measurements::read_point_csv_for(&a.points, &nominal)?;
    if points.is_empty() {
        bail!("{}: no point measurements", a.points.display());
    }
    let registration = match &a.nests {
        Some(path) => Some(register(path, &mut points)?),
        None => None,
    };
    let errors_nom = position_errors(&nominal, &points);
    let errors_cal = position_errors(&calibrated, &points);
    let e_nom = stats(&errors_nom);
    let e_cal = stats(&errors_cal);
    if let Some(path) = &a.html {
        let registered = registration.is_some();
        write_html(path, a, &points, [&errors_nom, &errors_cal], registered)?;
    }
    let pairs: Vec<_> = points.iter().map(|p| (p.q, p.xyz.into())).collect();
    let iso_nom = iso9283(&pairs, &nominal);
    let iso_cal = iso9283(&pairs, &calibrated);

    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    if json {
        let mut doc = json!({
            "n": points.len(),
            "nominal": stats_json(&e_nom),
            "calibrated": stats_json(&e_cal),
        });
        if let Some((t, residuals)) = &registration {
            let zyx = t.zyx();
            doc["registration"] = json!({
                "residuals_mm": residuals,
                "residual": stats_json(&stats(residuals)),
                "xyz_mm": [t.p[0], t.p[1], t.p[2]],
                "zyx_deg": zyx.map(f64::to_degrees),
            });
        }
        if !iso_nom.is_empty() {
            doc["iso9283"] = iso_nom
                .iter()
                .zip(&iso_cal)
                .map(|(n, c)| {
                    json!({
                        "q_deg": n.q.map(f64::to_degrees),
                        "n": n.n,
                        "mean_mm": [n.mean[0], n.mean[1], n.mean[2]],
                        "ap_nominal": n.ap,
                        "ap_calibrated": c.ap,
                        "rp": n.rp,
                    })
                })
                .collect();
        }
        let doc = crate::output::finite_json(&doc)?;
        writeln!(out, "{doc}")?;
        return Ok(());
    }
    if let Some((t, residuals)) = &registration {
        let r = stats(residuals);
        let zyx = t.zyx().map(f64::to_degrees);
        writeln!(
            out,
            "registration tracker → world on {} nests: residual max {:.4} mm, rms {:.4} mm \
             (xyz {:.3} {:.3} {:.3} mm, zyx {:.4} {:.4} {:.4}°)",
            r.n, r.max, r.rms, t.p[0], t.p[1], t.p[2], zyx[0], zyx[1], zyx[2]
        )?;
        for (k, e) in residuals.iter().enumerate() {
            writeln!(out, "  nest {}: {e:.4} mm", k + 1)?;
        }
    }
    writeln!(out, "position errors on {} points (mm):", points.len())?;
    for (name, s) in [("nominal", &e_nom), ("calibrated", &e_cal)] {
        writeln!(
            out,
            "  {name:<10}  mean {:.4}  max {:.4}  std {:.4}  rms {:.4}",
            s.mean, s.max, s.std, s.rms
        )?;
    }
    if !iso_nom.is_empty() {
        writeln!(out, "ISO 9283, {} repeated poses (mm):", iso_nom.len())?;
        for (k, (n, c)) in iso_nom.iter().zip(&iso_cal).enumerate() {
            writeln!(
                out,
                "  pose {} (n = {}): AP nominal {:.4}, AP calibrated {:.4}, RP {:.4}",
                k + 1,
                n.n,
                n.ap,
                c.ap,
                n.rp
            )?;
        }
    }
    Ok(())
}
