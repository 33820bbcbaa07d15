//! `trical demo --thesis`: the thesis protocol end to end on the simulated thesis cell
//! with the fitted error model (`trical_io::thesis`), printed in the layout of thesis
//! Tables 5.2/5.3 with the thesis' numbers beside ours; `--fit` refits the error model's
//! scale on the laser-tracker row.

use std::fmt::Write as _;

use trical_core::predict::Prediction;
use trical_core::validate::ErrorStats;
use trical_io::report::SelectionReport;
use trical_io::thesis::{self, Levers, ThesisCell, ThesisOptions, ThesisRun, ThesisTexts};

use crate::data;
use crate::demo::DemoArgs;

/// Seeds the fit of the error model averages.
pub const FIT_SEEDS: [u64; 8] = [1, 2, 3, 4, 5, 6, 7, 8];

/// One row of the thesis' Tables 5.2/5.3, mm.
#[derive(Debug, Clone, Copy, serde::Deserialize)]
struct ThesisRow {
    mean: f64,
    max: f64,
    std: f64,
}

/// The `[results]` of the shipped thesis tables.
#[derive(Debug, serde::Deserialize)]
struct ThesisResults {
    nominal: ThesisRow,
    trical: ThesisRow,
    laser_tracker: ThesisRow,
}

fn thesis_results() -> anyhow::Result<ThesisResults> {
    let t: toml::Table = toml::from_str(data::THESIS_TABLES)?;
    let r = t
        .get("results")
        .cloned()
        .ok_or_else(|| anyhow::anyhow!("embedded thesis tables have no [results]"))?;
    Ok(r.try_into()?)
}

/// Tables 5.2/5.3 as (mean, max, std), mm: nominal, TriCal, laser tracker.
pub(crate) fn thesis_rows() -> anyhow::Result<[(f64, f64, f64); 3]> {
    let t = thesis_results()?;
    Ok([t.nominal, t.trical, t.laser_tracker].map(|r| (r.mean, r.max, r.std)))
}

/// The shipped thesis cell.
pub fn shipped_cell() -> anyhow::Result<ThesisCell> {
    Ok(ThesisCell::from_texts(&ThesisTexts {
        nominal: data::NOMINAL_ROBOT,
        truth: data::THESIS_ROBOT,
        artifact: data::THESIS_ARTIFACT,
        cell: data::THESIS_CELL,
        errors: data::THESIS_ERRORS,
    })?)
}

fn stats_json(s: &ErrorStats) -> serde_json::Value {
    serde_json::json!({"mean": s.mean, "max": s.max, "std": s.std, "rms": s.rms, "n": s.n})
}

fn prediction_json(p: &Prediction) -> serde_json::Value {
    serde_json::json!({
        "mean": p.mean_mm, "max": p.max_mm, "std": p.std_mm, "rms": p.rms_mm,
        "n": p.n_validation,
        "band": {"mean": [p.band.mean_lo, p.band.mean_hi], "max": [p.band.max_lo, p.band.max_hi]},
        "method": p.method,
    })
}

fn row(label: &str, s: &ErrorStats, thesis: Option<ThesisRow>) -> String {
    let t = thesis.map_or(String::new(), |r| {
        format!("   {:>7.3} {:>7.3} {:>7.3}", r.mean, r.max, r.std)
    });
    format!(
        "{label:<36} {:>7.3} {:>7.3} {:>7.3}{t}",
        s.mean, s.max, s.std
    )
}

/// The human output: Tables 5.2/5.3 with the thesis beside.
fn table(r: &ThesisRun, t: &ThesisResults, levers: &Levers) -> anyhow::Result<String> {
    let tr = &r.tracker;
    let mut out = String::new();
    writeln!(out)?;
    writeln!(
        out,
        "Position errors on {} validation poses (mm): the simulation, and the thesis beside",
        tr.nominal.n
    )?;
    writeln!(
        out,
        "{:<36} {:>7} {:>7} {:>7}   {:>7} {:>7} {:>7}",
        "", "mean", "max", "std", "thesis", "max", "std"
    )?;
    writeln!(
        out,
        "{}",
        row("Table 5.2  nominal model", &tr.nominal, Some(t.nominal))
    )?;
    writeln!(
        out,
        "{}",
        row(
            &if *levers == Levers::default() {
                format!("Table 5.3  TriCal ({} ball poses)", r.measurements.len())
            } else {
                let name = levers.name();
                let name = if name == "trical" {
                    "trical's protocol".to_string()
                } else {
                    name
                };
                format!("TriCal, {name} ({} poses)", r.measurements.len())
            },
            &r.trical_stats,
            Some(t.trical)
        )
    )?;
    writeln!(
        out,
        "{}",
        row(
            "Table 5.3  laser tracker (80)",
            &tr.tracker,
            Some(t.laser_tracker)
        )
    )?;
    writeln!(
        out,
        "{}",
        row("floor: the true 31-parameter model", &tr.floor, None)
    )?;
    let p = &r.predicted;
    writeln!(
        out,
        "{:<36} {:>7.3} {:>7.3} {:>7.3}   (5–95 %: mean {:.3}–{:.3}, max {:.3}–{:.3})",
        "predicted TriCal, before measuring",
        p.mean_mm,
        p.max_mm,
        p.std_mm,
        p.band.mean_lo,
        p.band.mean_hi,
        p.band.max_lo,
        p.band.max_hi
    )?;
    writeln!(out)?;
    if let Some(sel) = &r.selection {
        writeln!(
            out,
            "Transmission-error terms identified: {} of 24 ({}-fold cross-validation of the ball poses: held-out RMS {:.4} → {:.4} mm).",
            sel.accepted().len(),
            sel.folds,
            sel.steps.first().map_or(f64::NAN, |s| s.cv_rms_mm),
            sel.steps.last().map_or(f64::NAN, |s| s.cv_rms_mm),
        )?;
    }
    writeln!(
        out,
        "TriCal / tracker mean ratio {:.2} (thesis {:.2}). The tracker row is what the error model's scale was fitted on",
        r.trical_stats.mean / tr.tracker.mean.max(1e-12),
        t.trical.mean / t.laser_tracker.mean
    )?;
    writeln!(
        out,
        "(data/sim/thesis-errors.toml); the TriCal row is out of sample, printed as it came. The nominal row differs from"
    )?;
    writeln!(
        out,
        "the thesis mostly through Table 5.1's base frame (docs/error-model.md, \"The nominal error\")."
    )?;
    writeln!(
        out,
        "TriCal campaign: {} poses, {} centring moves, {:.0} min of cell time; O1 {:.4} (tracker poses O1 {:.4}).",
        r.measurements.len(),
        r.centering_moves,
        r.cell_time_s / 60.0,
        r.plan.observability.O1,
        tr.o1
    )?;
    Ok(out)
}

/// Run `trical demo --thesis` (and `--fit`).
pub fn run(a: &DemoArgs, json: bool) -> anyhow::Result<()> {
    let cell = shipped_cell()?;
    std::fs::create_dir_all(&a.out)?;
    let o = a.thesis_options()?;
    if a.fit {
        return fit(&cell, &o, a, json);
    }
    crate::demo::prepare_out(&a.out)?;
    let hidden = crate::progress::hidden(json);
    let bar = crate::progress::bar(80, "measure", hidden);
    let r = thesis::run(&cell, &o, &a.out, &mut |g| {
        bar.set_position(g.done as u64);
    })?;
    bar.finish_and_clear();
    let t = thesis_results()?;
    if !json {
        let mut out = table(&r, &t, &o.levers)?;
        writeln!(out, "\nwritten to {}", a.out.display())?;
        return crate::output::text(&out);
    }
    let tr = &r.tracker;
    let mut v = serde_json::json!({
        "protocol": o.levers.name(),
        "seed": a.seed,
        "ratio_to_tracker": r.trical_stats.mean / tr.tracker.mean,
        "validation": {
            "nominal": stats_json(&tr.nominal),
            "trical": stats_json(&r.trical_stats),
            "tracker": stats_json(&tr.tracker),
            "floor": stats_json(&tr.floor),
        },
        "predicted_trical": prediction_json(&r.predicted),
        "cell_time_s": r.cell_time_s,
        "placements": o.placements,
        "centering_moves": r.centering_moves,
        "points": r.measurements.len(),
        "o1": {"trical": r.plan.observability.O1, "tracker": tr.o1},
        "equivalent_noise_mm": {"ball": r.noise.ball_mm, "tracker": r.noise.tracker_mm,
                                "design": r.noise.design_mm, "floor": r.noise.floor_mm},
        "error_scale": cell.errors.scale,
        "thesis": {
            "nominal": {"mean": t.nominal.mean, "max": t.nominal.max, "std": t.nominal.std},
            "trical": {"mean": t.trical.mean, "max": t.trical.max, "std": t.trical.std},
            "tracker": {"mean": t.laser_tracker.mean, "max": t.laser_tracker.max, "std": t.laser_tracker.std},
        },
    });
    if let Some(b) = o.budget_s {
        v["budget_s"] = b.into();
    }
    if let Some(p) = o.payloads_kg {
        v["payloads_kg"] = serde_json::json!(p);
    }
    if let Some(sel) = &r.selection {
        v["selection"] = serde_json::to_value(SelectionReport::new(sel))?;
    }
    crate::output::finite_json_line(&v)
}

/// `--fit`: refit the scale on the tracker row and write `thesis-errors.toml` (scale and
/// `[fit]`) into the output folder.
fn fit(cell: &ThesisCell, o: &ThesisOptions, a: &DemoArgs, json: bool) -> anyhow::Result<()> {
    let target = thesis_results()?.laser_tracker.mean;
    let fitted = thesis::fit_scale(cell, o, &FIT_SEEDS, target, &mut |k, m| {
        log::info!("scale {k:.4}: tracker mean {m:.4} mm");
    })?;
    let path = a.out.join("thesis-errors.toml");
    trical_io::write_atomic(&path, fitted.to_toml_string().as_bytes())?;
    if json {
        return crate::output::finite_json_line(&serde_json::json!({
            "scale": fitted.scale, "fit": fitted.fit, "file": path.display().to_string(),
        }));
    }
    crate::output::text(&format!(
        "fitted scale {:.4} (target: tracker mean {target} mm over seeds {:?}); written to {}\n",
        fitted.scale,
        FIT_SEEDS,
        path.display()
    ))
}
