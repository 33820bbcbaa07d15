//! `trical demo`: the whole calibration on the simulated cell, in one command.
//!
//! Truth: the thesis' identified KR6 R700 sixx (Table 5.1) plus errors no model can
//! represent (a cyclic transmission error of a few thousandths of a degree per joint) and
//! tracker noise. The demo plans 80 poses, measures them through the campaign runner on the
//! simulated cell (the code path of a real cell, time-accelerated), identifies, validates
//! on random collision-free poses measured by a simulated laser tracker, and compares with
//! a calibration from 80 tracker points — the layout of thesis Tables 5.2 and 5.3. It also
//! reports the floor set by the unmodelled errors and the tracker: the true model's own
//! error on the same points. No result can honestly be better than that floor.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use trical_core::collision::{CollisionModel, CollisionWorkspace};
use trical_core::observation::{
    DEFAULT_SIGMA_BALL_MM, DEFAULT_SIGMA_POINT_MM, ball_observations, point_observations,
};
use trical_core::plan::{PlanOptions, plan};
use trical_core::sim::{self, Unmodelled};
use trical_core::validate::{ErrorStats, position_errors, stats};
use trical_core::{Artifact, Chain, IdentifyOptions, Joints, RobotModel, Workspace, identify};
use trical_io::campaign::{self, CampaignSettings};
use trical_io::plan_file::PlanFile;
use trical_io::report::Report;
use trical_io::simcell::SimCell;

/// The shipped files, embedded (`crate::data`) so the demo runs from any folder with the
/// binary alone.
pub const NOMINAL_TOML: &str = crate::data::NOMINAL_ROBOT;
/// The thesis' identified model.
pub const THESIS_TOML: &str = crate::data::THESIS_ROBOT;
/// Table 2.1.
pub const ARTIFACT_TOML: &str = crate::data::THESIS_ARTIFACT;
/// The thesis cell.
pub const CELL_TOML: &str = crate::data::THESIS_CELL;

/// Thesis Table 5.2/5.3 (mean, max, std), mm: nominal, TriCal, laser tracker.
const THESIS: [(f64, f64, f64); 3] = [
    (2.423, 4.235, 0.828),
    (0.326, 0.624, 0.107),
    (0.231, 0.539, 0.087),
];

/// Arguments of `trical demo`.
#[derive(Debug, clap::Args)]
pub struct DemoArgs {
    /// Random seed (true robot's unmodelled errors, poses, noise).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output folder (its demo files are replaced).
    #[arg(long, default_value = "trical-demo")]
    out: PathBuf,
    /// A quick run (smaller pool, 150 validation poses) for CI and a first look.
    #[arg(long)]
    short: bool,
    /// Amplitude of the unmodelled cyclic joint errors, degrees.
    #[arg(long, default_value_t = 0.004)]
    unmodelled_deg: f64,
    /// Laser tracker noise per coordinate, mm.
    #[arg(long, default_value_t = 0.01)]
    tracker_noise_mm: f64,
}

fn parse(text: &str, what: &str) -> anyhow::Result<RobotModel> {
    RobotModel::from_toml_str(text).map_err(|e| anyhow::anyhow!("embedded {what}: {e}"))
}

/// Random joint sets inside the limits whose nominal pose is collision-free.
fn random_poses(
    model: &RobotModel,
    cell: &CollisionModel,
    n: usize,
    rng: &mut StdRng,
) -> Vec<Joints> {
    let chain = Chain::new(model);
    let mut ws = Workspace::new();
    let mut cws = CollisionWorkspace::default();
    let margin = 10f64.to_radians();
    let mut out = Vec::with_capacity(n);
    let mut tries = 0;
    while out.len() < n && tries < 200 * n {
        tries += 1;
        let q: Joints = std::array::from_fn(|k| {
            let l = chain.limits[k];
            rng.random_range(l[0] + margin..l[1] - margin)
        });
        chain.fk(&q, &mut ws);
        if cell.check(&ws.frames, &mut cws).is_none() {
            out.push(q);
        }
    }
    out
}

/// Run `trical demo`.
pub fn run(a: &DemoArgs, json: bool) -> anyhow::Result<()> {
    let nominal = parse(NOMINAL_TOML, "nominal model")?;
    let truth = parse(THESIS_TOML, "thesis model")?;
    let artifact = Artifact::from_toml_str(ARTIFACT_TOML)?;
    let cell_t: toml::Table = toml::from_str(CELL_TOML)?;
    let cell: CollisionModel = cell_t
        .get("collision")
        .cloned()
        .ok_or_else(|| anyhow::anyhow!("embedded cell has no [collision]"))?
        .try_into()?;
    std::fs::create_dir_all(&a.out)?;
    for f in ["measurements.csv", "session.mcap"] {
        let p = a.out.join(f);
        if p.exists() {
            std::fs::remove_file(&p)?;
        }
    }
    let unmodelled = Unmodelled::draw(a.unmodelled_deg, a.seed);
    let mut rng = StdRng::seed_from_u64(a.seed.wrapping_mul(0x9e37_79b9));
    let n_validation = if a.short { 150 } else { 500 };
    let say = |s: &str| log::info!("{s}");
    let hidden = crate::progress::hidden(json);

    say(&format!(
        "trical demo: simulated KR6 R700 sixx = thesis Table 5.1 + cyclic joint errors up to {}° + tracker noise {} mm (seed {})",
        a.unmodelled_deg, a.tracker_noise_mm, a.seed
    ));
    // 1. Plan.
    let mut o = PlanOptions {
        pool_orientations: if a.short { 2000 } else { 6000 },
        ..PlanOptions::default()
    };
    o.detmax.seed = a.seed;
    let mut bars = crate::progress::Stages::new(hidden);
    let p = plan(&nominal, &artifact, &cell, &o, &mut |s, d, t| {
        bars.update(s, d, t)
    })?;
    bars.finish();
    let plan_file = PlanFile::new(&nominal.name, &p);
    plan_file.write(&a.out.join("plan.json"))?;
    say(&format!(
        "planned {} poses from a pool of {} (O1 {:.4})",
        plan_file.poses.len(),
        p.pool_size,
        p.observability.O1
    ));
    // 2. Measure, through the campaign runner.
    let home = plan_file
        .poses
        .first()
        .map(|p| p.approach_deg.map(f64::to_radians))
        .unwrap_or([0.0; 6]);
    let sim_cell = SimCell::new(&truth, &artifact, home, a.seed);
    sim_cell.set_unmodelled(unmodelled);
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    let bar = crate::progress::bar(plan_file.poses.len() as u64, "measure", hidden);
    let summary = rt.block_on(async {
        let (mut r, mut pr) = (sim_cell.clone(), sim_cell.clone());
        campaign::run(
            &mut r,
            &mut pr,
            &campaign::CampaignInputs::new(&plan_file, &nominal, &artifact),
            &a.out,
            &CampaignSettings::default(),
            false,
            Arc::new(AtomicBool::new(false)),
            &mut |g| {
                bar.set_position(g.done as u64);
                bar.set_message(format!(
                    "centring iteration {} residual {:.4} mm",
                    g.iteration, g.residual_mm
                ));
            },
        )
        .await
    })?;
    bar.finish_and_clear();
    say(&format!(
        "measured {} poses, {} centring moves ({:.0} s of simulated motion)",
        summary.measured,
        summary.centering_moves,
        sim_cell.motion_seconds()
    ));
    // 3. Identify from the file, as a user would.
    let meas = trical_io::measurements::read_ball_csv(&summary.csv)?;
    let obs = ball_observations(&artifact, &meas, DEFAULT_SIGMA_BALL_MM)?;
    let params = nominal.identified_parameters();
    let id = identify(&nominal, &obs, &params, &IdentifyOptions::default())?;
    let report = Report::new(&id, &obs);
    trical_io::write_atomic(
        &a.out.join("calibrated.toml"),
        id.model.to_toml_string().as_bytes(),
    )?;
    trical_io::write_atomic(&a.out.join("report.json"), report.to_json().as_bytes())?;
    say(&format!(
        "identified {} parameters: residual RMS {:.4} mm after {} iterations",
        params.len(),
        id.rms_mm,
        id.iterations
    ));
    // 4. Validation poses measured by a simulated laser tracker.
    let vq = random_poses(&nominal, &cell, n_validation, &mut rng);
    let validation =
        sim::tracker_points_at(&truth, &vq, &unmodelled, a.tracker_noise_mm, a.seed + 1);
    trical_io::measurements::write_point_csv(&a.out.join("validation-points.csv"), &validation)?;
    // 5. A laser-tracker calibration on other poses, for Table 5.3.
    let tq = random_poses(&nominal, &cell, 80, &mut rng);
    let tracker_pts =
        sim::tracker_points_at(&truth, &tq, &unmodelled, a.tracker_noise_mm, a.seed + 2);
    let tracker_id = identify(
        &nominal,
        &point_observations(&tracker_pts, DEFAULT_SIGMA_POINT_MM)?,
        &params,
        &IdentifyOptions::default(),
    )?;
    trical_io::write_atomic(
        &a.out.join("tracker-calibrated.toml"),
        tracker_id.model.to_toml_string().as_bytes(),
    )?;
    let e_nom = position_errors(&nominal, &validation);
    let e_cal = position_errors(&id.model, &validation);
    let e_trk = position_errors(&tracker_id.model, &validation);
    let e_floor = position_errors(&truth, &validation);
    let (s_nom, s_cal, s_trk, s_floor) =
        (stats(&e_nom), stats(&e_cal), stats(&e_trk), stats(&e_floor));
    let line = |label: &str, s: &ErrorStats, thesis: Option<(f64, f64, f64)>| {
        let t = thesis.map_or(String::new(), |(m, x, d)| {
            format!("   (thesis {m:.3} / {x:.3} / {d:.3})")
        });
        format!(
            "{label:<32} {:>7.3} {:>7.3} {:>7.3}{t}",
            s.mean, s.max, s.std
        )
    };
    // The table is the result: built here, printed at the end unless --json.
    let mut out = String::new();
    writeln!(out)?;
    writeln!(
        out,
        "Position errors on {} validation poses (mm)      mean     max     std",
        s_nom.n
    )?;
    writeln!(out, "{}", line("nominal model", &s_nom, Some(THESIS[0])))?;
    writeln!(
        out,
        "{}",
        line("calibrated, TriCal (80 poses)", &s_cal, Some(THESIS[1]))
    )?;
    writeln!(
        out,
        "{}",
        line("calibrated, laser tracker (80)", &s_trk, Some(THESIS[2]))
    )?;
    writeln!(
        out,
        "{}",
        line("floor: the true model itself", &s_floor, None)
    )?;
    writeln!(out)?;
    writeln!(
        out,
        "TriCal improves the mean error {:.1}× (thesis: {:.1}×). The floor is what unmodelled cyclic errors and tracker noise leave;",
        s_nom.mean / s_cal.mean.max(1e-12),
        THESIS[0].0 / THESIS[1].0
    )?;
    writeln!(
        out,
        "no calibration of this model can beat it. The simulated robot is the thesis' calibrated one, so its nominal error"
    )?;
    writeln!(
        out,
        "differs from the real robot's; compare the improvement and the gap to the floor, not the absolute numbers."
    )?;
    if s_cal.mean < s_floor.mean {
        writeln!(
            out,
            "note: the TriCal mean is below the floor by {:.4} mm — within the noise of {} points",
            s_floor.mean - s_cal.mean,
            s_nom.n
        )?;
    }
    let validation_json = serde_json::json!({
        "n": s_nom.n,
        "nominal": {"mean": s_nom.mean, "max": s_nom.max, "std": s_nom.std, "rms": s_nom.rms},
        "calibrated": {"mean": s_cal.mean, "max": s_cal.max, "std": s_cal.std, "rms": s_cal.rms},
        "tracker_calibrated": {"mean": s_trk.mean, "max": s_trk.max, "std": s_trk.std, "rms": s_trk.rms},
        "floor": {"mean": s_floor.mean, "max": s_floor.max, "std": s_floor.std, "rms": s_floor.rms},
        "seed": a.seed,
    });
    trical_io::write_atomic(
        &a.out.join("validation.json"),
        serde_json::to_string_pretty(&validation_json)?.as_bytes(),
    )?;
    let page = crate::report_html::Page {
        title: "trical calibration report — simulated KUKA KR6 R700 sixx".into(),
        context: vec![
            format!(
                "Truth: thesis Table 5.1 plus cyclic joint errors up to {}° and tracker noise {} mm; seed {}.",
                a.unmodelled_deg, a.tracker_noise_mm, a.seed
            ),
            format!(
                "{} TriCal poses planned by DETMAX on O1 from a pool of {}; validated on {} random collision-free poses.",
                plan_file.poses.len(),
                p.pool_size,
                s_nom.n
            ),
        ],
        rows: vec![
            ("nominal model".into(), s_nom),
            ("calibrated, TriCal".into(), s_cal),
            ("calibrated, laser tracker".into(), s_trk),
            ("floor (true model)".into(), s_floor),
        ],
        nominal_errors: &e_nom,
        calibrated_errors: &e_cal,
        report: &report,
    };
    trical_io::write_atomic(
        &a.out.join("report.html"),
        crate::report_html::render(&page).as_bytes(),
    )?;
    writeln!(
        out,
        "\nwritten to {}: plan.json measurements.csv session.mcap calibrated.toml report.json validation.json report.html",
        a.out.display()
    )?;
    if !json {
        return crate::output::text(&out);
    }
    let files: Vec<String> = [
        "plan.json",
        "measurements.csv",
        "session.mcap",
        "calibrated.toml",
        "report.json",
        "validation-points.csv",
        "validation.json",
        "tracker-calibrated.toml",
        "report.html",
    ]
    .iter()
    .map(|f| a.out.join(f).display().to_string())
    .collect();
    crate::output::json_line(&serde_json::json!({
        "out": a.out.display().to_string(),
        "files": files,
        "plan": {"poses": plan_file.poses.len(), "pool_size": p.pool_size,
                 "O1": p.observability.O1},
        "measure": {"measured": summary.measured, "centering_moves": summary.centering_moves,
                    "motion_s": sim_cell.motion_seconds()},
        "identify": {"parameters": params.len(), "iterations": id.iterations,
                     "residual_rms_mm": id.rms_mm},
        "validation": validation_json,
    }))
}
