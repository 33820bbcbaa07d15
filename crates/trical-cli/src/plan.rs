//! `trical plan`: a safe, reachable, collision-free set of probe poses with the best O1
//! we can find, in an order with short travel.

use std::io::Write;
use std::path::PathBuf;

use trical_core::plan::{PlanOptions, plan_with_objective};
use trical_io::cell::Cell;
use trical_io::plan_file::{PlanFile, PredictedRecord};
use trical_io::plan_prediction::predict_plan;

/// Arguments of `trical plan`.
#[derive(Debug, clap::Args)]
pub struct PlanArgs {
    /// Robot model (nominal) TOML.
    #[arg(long, value_name = "FILE")]
    robot: PathBuf,
    /// Artifact TOML.
    #[arg(long, value_name = "FILE")]
    artifact: PathBuf,
    /// Cell TOML (its `[collision]` model).
    #[arg(long, value_name = "FILE")]
    cell: PathBuf,
    /// Poses per ball (with --budget-min: the first guess).
    #[arg(long, default_value_t = 20)]
    per_ball: usize,
    /// Plan as many poses per ball as this much cell time holds, minutes (the estimated
    /// cell time with a margin of two σ of the centring moves; docs/formats.md).
    #[arg(long, value_name = "MIN")]
    budget_min: Option<f64>,
    /// Payloads the probe may carry, kg (with and without its weight disks, e.g.
    /// `1.3,6`): DETMAX chooses the payload of each pose with it, so compliance is
    /// told from geometry; poses are ordered by payload (one change each).
    #[arg(long, value_name = "KG,KG", value_delimiter = ',')]
    payloads: Vec<f64>,
    /// Orientation samples for the pool, over the artifact's balls (each gives up to 8 IK
    /// branches; each placement of the artifact adds as many).
    #[arg(long, default_value_t = 4000)]
    pool: usize,
    /// Random seed (pool and DETMAX starts).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// DETMAX random starts.
    #[arg(long, default_value_t = 4)]
    starts: usize,
    /// Approach poses are backed off this far along the approach axis, mm.
    #[arg(long, default_value_t = 30.0)]
    clearance_mm: f64,
    /// Where to write plan.json.
    #[arg(long, value_name = "FILE")]
    out: PathBuf,
    /// Error model for the predicted accuracy (`data/sim/*.toml`; default: the shipped
    /// thesis cell's, fitted on a KR6 R700 sixx).
    #[arg(long, value_name = "FILE")]
    errors: Option<PathBuf>,
    /// Validation poses for the predicted accuracy (CSV q1..q6, degrees, e.g. from
    /// `trical plan validation`); default: the plan's own poses.
    #[arg(long, value_name = "FILE")]
    validation: Option<PathBuf>,
    /// Plan for an identification with the joints' transmission errors
    /// (`trical identify --harmonics`): O1 over the model's parameters and every joint's
    /// `theta<i>_sin1..cos2`, and the prediction over them all.
    #[arg(long)]
    harmonics: bool,
    /// What the plan optimises: `o1` (the thesis' DETMAX) or `accuracy` (after O1, the
    /// mean predicted error over the --validation poses, which it then needs).
    #[arg(long, default_value = "o1", value_name = "o1|accuracy")]
    objective: String,
}

/// The error model and the validation poses (rad) of `--errors` / `--validation`.
fn prediction_inputs(
    a: &PlanArgs,
) -> anyhow::Result<(
    trical_core::sim::error_model::ErrorModel,
    Option<Vec<trical_core::Joints>>,
)> {
    let errors = match &a.errors {
        Some(f) => trical_io::files::read_error_model(f)?,
        None => {
            trical_core::sim::error_model::ErrorModel::from_toml_str(crate::data::THESIS_ERRORS)?
        }
    };
    let validation = match &a.validation {
        Some(f) => Some(
            crate::joints_csv::read(f)?
                .iter()
                .map(|q| q.map(f64::to_radians))
                .collect(),
        ),
        None => None,
    };
    Ok((errors, validation))
}

/// Run `trical plan`.
pub fn run(a: &PlanArgs, json: bool) -> anyhow::Result<()> {
    let model = trical_io::read_robot(&a.robot)?;
    let model = if a.harmonics {
        model.with_harmonics_identified()
    } else {
        model
    };
    let artifact = trical_io::read_artifact(&a.artifact)?;
    let cell = Cell::read(&a.cell)?;
    // Inputs of the prediction are read before the work, so a bad file costs nothing.
    let (errors, validation) = prediction_inputs(a)?;
    let objective = trical_core::plan::Objective::parse(&a.objective)?;
    let settings = cell.campaign_settings(None);
    let collision = cell.collision()?;
    let mut bars = crate::progress::Stages::new(crate::progress::hidden(json));
    let mut plan_with = |per_ball: usize| {
        let mut o = PlanOptions {
            pool_orientations: a.pool,
            per_ball,
            approach_clearance_mm: a.clearance_mm,
            payloads_kg: a.payloads.clone(),
            ..PlanOptions::default()
        };
        o.detmax.seed = a.seed;
        o.detmax.starts = a.starts;
        plan_with_objective(
            &model,
            &artifact,
            collision,
            &o,
            objective,
            validation.as_deref(),
            &mut |stage, done, total| bars.update(stage, done, total),
        )
    };
    let p = trical_io::cell_time::plan_per_ball_or_budget(
        a.budget_min.map(|m| m * 60.0),
        a.per_ball,
        &model,
        &artifact,
        &settings,
        &mut plan_with,
    )?;
    bars.finish();
    let mut file = PlanFile::new(&model.name, &p).with_cell_time(&model, &artifact, &settings);
    let head = cell.tracker().ok().map(|t| t.xyz_mm);
    let pp = predict_plan(
        &model,
        &artifact,
        &trical_io::plan_prediction::plan_design(&p),
        &errors,
        validation.as_deref(),
        head,
        a.seed,
    )?;
    let pool = if pp.own_poses {
        "the plan's own poses".to_string()
    } else {
        format!(
            "validation poses of {}",
            a.validation.as_deref().unwrap_or(&a.out).display()
        )
    };
    file.predicted = Some(PredictedRecord::new(&pp.prediction, &pool));
    // A plan with a non-finite number (a `null` in plan.json) is refused before writing.
    crate::output::finite_json(&file)?;
    file.write(&a.out)?;
    let params = model.identified_parameters();
    let mut out = std::io::stdout().lock();
    if json {
        let mut v = crate::output::finite_json(&file)?;
        if let Some(o) = v.as_object_mut() {
            o.insert(
                "prediction".into(),
                crate::prediction::json(&pp.prediction, &pool, &params)?,
            );
        }
        writeln!(out, "{v}")?;
        return Ok(());
    }
    let margin_s = trical_io::cell_time::cell_time_margin_s(&file, &settings);
    let balls = artifact.placed_balls().len().max(1);
    summary_text(&mut out, a, &file, balls, margin_s)?;
    write!(out, "{}", crate::prediction::text(&pp.prediction, &pool))?;
    Ok(())
}

/// The text summary of a plan written to `a.out` (`balls` placed balls; `margin_s`: the
/// budget's margin).
fn summary_text(
    out: &mut dyn Write,
    a: &PlanArgs,
    file: &PlanFile,
    balls: usize,
    margin_s: f64,
) -> anyhow::Result<()> {
    let r = &file.rejected;
    writeln!(
        out,
        "pool {} candidate poses (rejected: joint limits {}, collision {}, singular {}, contact {}, unreachable {})",
        file.pool_size, r.joint_limits, r.collision, r.singular, r.contact, r.unreachable
    )?;
    if let Some(ob) = &file.observability {
        writeln!(
            out,
            "{} poses chosen by DETMAX: O1 {:.4e}, O2 {:.3e}, O3 {:.3e}, O4 {:.3e}, O5 {:.3e}",
            file.poses.len(),
            ob.O1,
            ob.O2,
            ob.O3,
            ob.O4,
            ob.O5
        )?;
    }
    writeln!(
        out,
        "travel at full speed {:.1} s; estimated cell time {:.0} s; plan written to {}",
        file.travel_s,
        file.cell_time_s.unwrap_or(f64::NAN),
        a.out.display()
    )?;
    if let Some(m) = a.budget_min {
        writeln!(
            out,
            "budget {m} min: {} poses per ball (estimated {:.1} min, {:.1} min more if the centring takes two σ more moves)",
            file.poses.len() / balls,
            file.cell_time_s.unwrap_or(f64::NAN) / 60.0,
            margin_s / 60.0
        )?;
    }
    Ok(())
}
