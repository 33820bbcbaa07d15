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
use trical_core::observation::{DEFAULT_SIGMA_POINT_MM, point_observations};
use trical_core::plan::{Plan, PlanOptions, plan};
use trical_core::sim::{self, Unmodelled};
use trical_core::validate::{ArmVolume, ErrorStats, position_errors, stats};
use trical_core::{
    Artifact, Chain, Identification, IdentifyOptions, Joints, ParamId, RobotModel, Workspace,
    identify,
};
use trical_io::calibration::{self, Data};
use trical_io::campaign::{self, CampaignSettings, Summary};
use trical_io::plan_file::PlanFile;
use trical_io::report::Report;
use trical_io::sim::in_process::SimCell;
use trical_io::thesis::{Levers, ThesisOptions};

/// The shipped files, embedded (`crate::data`) so the demo runs from any folder with the
/// binary alone.
pub const NOMINAL_TOML: &str = crate::data::NOMINAL_ROBOT;
/// The thesis' identified model.
pub const THESIS_TOML: &str = crate::data::THESIS_ROBOT;
/// Table 2.1.
pub const ARTIFACT_TOML: &str = crate::data::THESIS_ARTIFACT;
/// The thesis cell.
pub const CELL_TOML: &str = crate::data::THESIS_CELL;

/// Arguments of `trical demo`.
#[derive(Debug, clap::Args)]
pub struct DemoArgs {
    /// Random seed (true robot's unmodelled errors, poses, noise).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output folder (its demo files are replaced).
    #[arg(long, default_value = "trical-demo")]
    pub out: PathBuf,
    /// A quick run (smaller pool, 150 validation poses) for CI and a first look.
    #[arg(long)]
    short: bool,
    /// Amplitude of the unmodelled cyclic joint errors, degrees.
    #[arg(long, default_value_t = 0.004)]
    unmodelled_deg: f64,
    /// Laser tracker noise per coordinate, mm.
    #[arg(long, default_value_t = 0.01)]
    tracker_noise_mm: f64,
    /// Any robot: a model file whose tool frame is the flange (a `trical model import`,
    /// or a shipped one: `data/robots/ur5e.toml`, found embedded when the file is not
    /// there). The cell is proposed around the thesis artifact (`trical cell new`), the
    /// true robot is the model with random errors on its identifiable parameters.
    #[arg(long, value_name = "FILE", conflicts_with = "thesis")]
    pub robot: Option<PathBuf>,
    /// This many more placements of the artifact, turned about axis 1 by up to
    /// ±--placement-span-deg (a campaign that moves the artifact between them).
    /// Default 0 (`--thesis --protocol trical`: 2).
    #[arg(long)]
    pub placements: Option<usize>,
    /// With --placements: the largest turn, degrees (default 60; `--protocol trical`: 30).
    #[arg(long)]
    pub placement_span_deg: Option<f64>,
    /// Poses planned per ball (of every placement). Default 20; `--thesis --protocol
    /// trical`: as many as its cell-time budget holds.
    #[arg(long)]
    pub per_ball: Option<usize>,
    /// With --thesis: plan as many poses per ball as this much cell time holds, minutes
    /// (`--protocol trical`: the thesis protocol's 80 × 30 s = 40 min).
    #[arg(long, requires = "thesis", conflicts_with = "per_ball")]
    pub budget_min: Option<f64>,
    /// With --thesis: two payloads of the probe, kg (e.g. `1.3,6`: TriCal without and with
    /// its weight disks), DETMAX choosing each pose's; the operator changes the disks
    /// once per placement.
    #[arg(long, requires = "thesis", value_delimiter = ',', value_name = "KG,KG")]
    pub payloads: Option<Vec<f64>>,
    /// The thesis protocol on the thesis-faithful simulation (its fitted error model,
    /// tracker-facing validation, O1 tracker calibration), printed beside Tables 5.2/5.3.
    #[arg(long, conflicts_with_all = ["short", "unmodelled_deg", "tracker_noise_mm"])]
    pub thesis: bool,
    /// With --thesis: refit the error model's scale on the laser-tracker row (Table 5.3)
    /// and write OUT/thesis-errors.toml instead of running the protocol.
    #[arg(long, requires = "thesis")]
    pub fit: bool,
    /// With --thesis: the TriCal protocol — the thesis' (80 O1 poses at one placement, 31
    /// parameters) or trical's (the artifact at three placements, accept-residual
    /// centring, as many poses as the thesis protocol's 40 min hold, and the joints'
    /// transmission errors where cross-validation accepts them).
    #[arg(long, value_enum, default_value_t = ProtocolArg::Thesis, requires = "thesis")]
    pub protocol: ProtocolArg,
    /// With --thesis: the thesis' protocol with only these of trical's levers (to measure
    /// each alone; BENCHMARKS.md): plan-harmonics, identify-harmonics, accept, accuracy,
    /// robust, prior, wls.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        requires = "thesis",
        conflicts_with = "protocol"
    )]
    pub levers: Option<Vec<LeverArg>>,
    /// Regularise the identification toward nominal with this prior σ, mm at the arm's
    /// reach (`trical identify --prior-mm`; with --thesis the `prior` lever at another σ).
    #[arg(long, value_name = "MM")]
    pub prior_mm: Option<f64>,
}

/// `--protocol`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ProtocolArg {
    /// The thesis' TriCal protocol.
    Thesis,
    /// trical's TriCal protocol: every lever, three placements, the thesis' cell time.
    Trical,
}

/// `--levers`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LeverArg {
    /// DETMAX over the transmission-error terms too.
    PlanHarmonics,
    /// Identify the transmission-error terms cross-validation accepts.
    IdentifyHarmonics,
    /// Accept-residual centring.
    Accept,
    /// After O1, plan for the mean predicted error over validation-like poses.
    Accuracy,
    /// Identify with Huber weights (a robust loss against the odd bad centring).
    Robust,
    /// Regularise toward nominal (a prior of the error model's manufacturing size).
    Prior,
    /// Weighted least squares with the error model's joint errors at each pose.
    Wls,
}

/// The largest turn of `--placements` when not given, degrees.
const DEFAULT_SPAN_DEG: f64 = 60.0;

impl DemoArgs {
    /// The thesis-faithful run's options: the protocol's own (`ThesisOptions::trical`
    /// for `--protocol trical`), with what the command line gives in their place.
    pub fn thesis_options(&self) -> anyhow::Result<ThesisOptions> {
        let base = if self.levers.is_none() && self.protocol == ProtocolArg::Trical {
            ThesisOptions::trical(self.seed)
        } else {
            ThesisOptions {
                seed: self.seed,
                levers: self.levers(),
                ..ThesisOptions::default()
            }
        };
        let payloads_kg = match self.payloads.as_deref() {
            None => base.payloads_kg,
            Some(p) => Some(<[f64; 2]>::try_from(p).map_err(|_| {
                anyhow::anyhow!(
                    "--payloads takes two masses in kg (e.g. 1.3,6), not {}",
                    p.len()
                )
            })?),
        };
        Ok(ThesisOptions {
            levers: Levers {
                prior_mm: self.prior_mm.or(base.levers.prior_mm),
                ..base.levers
            },
            per_ball: self.per_ball.unwrap_or(base.per_ball),
            placements: self.placements.unwrap_or(base.placements),
            placement_span_deg: self.placement_span_deg.unwrap_or(base.placement_span_deg),
            payloads_kg,
            budget_s: match (self.budget_min, self.per_ball) {
                (Some(m), _) => Some(m * 60.0),
                (None, Some(_)) => None,
                (None, None) => base.budget_s,
            },
            ..base
        })
    }

    /// The protocol's levers from `--protocol` / `--levers`.
    pub fn levers(&self) -> Levers {
        let Some(on) = &self.levers else {
            return match self.protocol {
                ProtocolArg::Thesis => Levers::default(),
                ProtocolArg::Trical => Levers::TRICAL,
            };
        };
        Levers {
            plan_harmonics: on.contains(&LeverArg::PlanHarmonics),
            identify_harmonics: on.contains(&LeverArg::IdentifyHarmonics),
            accept_below_mm: on
                .contains(&LeverArg::Accept)
                .then_some(trical_io::thesis::TRICAL_ACCEPT_BELOW_MM),
            plan_accuracy: on.contains(&LeverArg::Accuracy),
            robust: on.contains(&LeverArg::Robust),
            wls: on.contains(&LeverArg::Wls),
            prior_mm: on
                .contains(&LeverArg::Prior)
                .then_some(trical_core::prior::DEFAULT_PRIOR_MM),
        }
    }
}

fn parse(text: &str, what: &str) -> anyhow::Result<RobotModel> {
    RobotModel::from_toml_str(text).map_err(|e| anyhow::anyhow!("embedded {what}: {e}"))
}

/// Random joint sets inside the limits (and, given `volume`, with q1–q3 inside it) whose
/// nominal pose is collision-free.
fn random_poses(
    model: &RobotModel,
    cell: &CollisionModel,
    n: usize,
    rng: &mut StdRng,
    volume: Option<&ArmVolume>,
) -> Vec<Joints> {
    let mut chain = Chain::new(model);
    if let Some(v) = volume {
        // The draw below keeps 10° inside the limits: widen the box by as much.
        let m = 10f64.to_radians();
        for k in 0..3 {
            let lo = (v.min[k] - m).max(chain.limits[k][0]);
            let hi = (v.max[k] + m)
                .min(chain.limits[k][1])
                .max(lo + 2.0 * m + 1e-6);
            chain.limits[k] = [lo, hi];
        }
    }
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

/// The demo's inputs: the embedded models, artifact and collision model, and the true
/// robot's unmodelled errors.
struct Inputs {
    nominal: RobotModel,
    truth: RobotModel,
    artifact: Artifact,
    cell: CollisionModel,
    unmodelled: Unmodelled,
}

/// A robot model from a file, or the embedded file of that path under `data/` (so
/// `--robot data/robots/ur5e.toml` works from any folder with the binary alone).
fn robot_model(path: &std::path::Path) -> anyhow::Result<RobotModel> {
    if path.exists() {
        return Ok(trical_io::files::read_robot(path)?);
    }
    let rel = path.to_string_lossy().replace('\\', "/");
    let rel = rel.trim_start_matches("./").trim_start_matches("data/");
    match crate::data::FILES.iter().find(|f| f.path == rel) {
        Some(f) => parse(f.text, f.path),
        None => anyhow::bail!(
            "{}: no such file, and no embedded model of that name (trical data list)",
            path.display()
        ),
    }
}

/// The inputs of `--robot`: the proposed cell around the thesis artifact, a true robot
/// with random errors on the identifiable parameters (compliance scaled to the robot).
fn robot_inputs(a: &DemoArgs, path: &std::path::Path) -> anyhow::Result<Inputs> {
    use trical_core::cell_layout::{
        LayoutOptions, horizontal_reach, propose_cell, scaled_artifact,
    };
    let robot = robot_model(path)?;
    // The thesis artifact, resized to span the same share of this robot's reach as of
    // the KR6's: both reaches to the flange (`robot`'s tool is its flange; the thesis
    // model's is the probe's TCP, 120 mm further out, which would shrink the artifact
    // by 13 % for the KR6 itself).
    let mut thesis_kr6 = parse(NOMINAL_TOML, "nominal model")?;
    thesis_kr6.tool = Default::default();
    let factor = horizontal_reach(&robot) / horizontal_reach(&thesis_kr6);
    let artifact = scaled_artifact(&Artifact::from_toml_str(ARTIFACT_TOML)?, factor)?;
    let layout = propose_cell(&robot, &artifact, &LayoutOptions::default())?;
    let artifact = placed(a, artifact, &layout.model)?;
    let nominal = layout.model;
    let mag = sim::ErrorMagnitudes::for_robot(&nominal);
    let truth = sim::true_robot(&nominal, &nominal.identified_parameters(), &mag, a.seed)?;
    Ok(Inputs {
        nominal,
        truth,
        artifact,
        cell: layout.collision,
        unmodelled: Unmodelled::draw(a.unmodelled_deg, a.seed),
    })
}

/// `artifact` with `--placements` turned about axis 1 of `robot`.
fn placed(a: &DemoArgs, artifact: Artifact, robot: &RobotModel) -> anyhow::Result<Artifact> {
    Ok(trical_core::cell_layout::with_turned_placements(
        &artifact,
        &robot.base.frame(),
        a.placements.unwrap_or(0),
        a.placement_span_deg.unwrap_or(DEFAULT_SPAN_DEG),
    )?)
}

/// The embedded files, parsed.
fn load_inputs(a: &DemoArgs) -> anyhow::Result<Inputs> {
    if let Some(path) = &a.robot {
        return robot_inputs(a, path);
    }
    let cell_t: toml::Table = toml::from_str(CELL_TOML)?;
    let cell: CollisionModel = cell_t
        .get("collision")
        .cloned()
        .ok_or_else(|| anyhow::anyhow!("embedded cell has no [collision]"))?
        .try_into()?;
    let nominal = parse(NOMINAL_TOML, "nominal model")?;
    Ok(Inputs {
        artifact: placed(a, Artifact::from_toml_str(ARTIFACT_TOML)?, &nominal)?,
        nominal,
        truth: parse(THESIS_TOML, "thesis model")?,
        cell,
        unmodelled: Unmodelled::draw(a.unmodelled_deg, a.seed),
    })
}

/// The output folder, without the campaign files of an earlier demo (a demo never
/// resumes); `trical demo` and `trical demo --thesis` alike.
pub(crate) fn prepare_out(out: &std::path::Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(out)?;
    for f in ["measurements.csv", "session.mcap", "campaign.json"] {
        let p = out.join(f);
        if p.exists() {
            std::fs::remove_file(&p)?;
        }
    }
    Ok(())
}

/// Step 1: plan the probe poses and write plan.json.
fn plan_step(a: &DemoArgs, inp: &Inputs, hidden: bool) -> anyhow::Result<(PlanFile, Plan)> {
    let mut o = PlanOptions {
        pool_orientations: if a.short { 2000 } else { 6000 },
        per_ball: a.per_ball.unwrap_or(PlanOptions::default().per_ball),
        ..PlanOptions::default()
    };
    o.detmax.seed = a.seed;
    let mut bars = crate::progress::Stages::new(hidden);
    let p = plan(
        &inp.nominal,
        &inp.artifact,
        &inp.cell,
        &o,
        &mut |s, d, t| bars.update(s, d, t),
    )?;
    bars.finish();
    let plan_file = PlanFile::new(&inp.nominal.name, &p);
    plan_file.write(&a.out.join("plan.json"))?;
    log::info!(
        "planned {} poses from a pool of {} (O1 {:.4})",
        plan_file.poses.len(),
        p.pool_size,
        p.observability.O1
    );
    Ok((plan_file, p))
}

/// Step 2: measure the plan on the in-process simulated cell through the campaign
/// runner; the summary and the simulated motion time, s.
fn measure_step(
    a: &DemoArgs,
    inp: &Inputs,
    plan_file: &PlanFile,
    hidden: bool,
) -> anyhow::Result<(Summary, f64)> {
    let home = plan_file
        .poses
        .first()
        .map(|p| p.approach_deg.map(f64::to_radians))
        .unwrap_or([0.0; 6]);
    let sim_cell = SimCell::new(&inp.truth, &inp.artifact, home, a.seed);
    sim_cell.set_unmodelled(inp.unmodelled);
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    let bar = crate::progress::bar(plan_file.poses.len() as u64, "measure", hidden);
    let summary = rt.block_on(async {
        let (mut r, mut pr) = (sim_cell.clone(), sim_cell.clone());
        campaign::run(
            &mut r,
            &mut pr,
            &campaign::CampaignInputs::new(plan_file, &inp.nominal, &inp.artifact),
            &a.out,
            &CampaignSettings {
                // A robot trical has never seen: its base and links may put the balls
                // beyond the probe's capture; aim by what the poses measured.
                correct_approach_mm: a
                    .robot
                    .is_some()
                    .then_some(trical_core::approach::DEFAULT_MAX_CORRECTION_MM),
                ..CampaignSettings::default()
            },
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
    let motion_s = sim_cell.motion_seconds();
    log::info!(
        "measured {} poses, {} centring moves ({motion_s:.0} s of simulated cell time)",
        summary.measured,
        summary.centering_moves,
    );
    Ok((summary, motion_s))
}

/// Step 3: identify from the measurement file, as a user would; write calibrated.toml
/// and report.json.
fn identify_step(
    a: &DemoArgs,
    inp: &Inputs,
    summary: &Summary,
) -> anyhow::Result<(Identification, Report, Vec<ParamId>)> {
    let meas = trical_io::measurements::read_ball_csv(&summary.csv)?;
    let cal = calibration::calibrate_data(
        &Data {
            nominal: &inp.nominal,
            artifact: Some(&inp.artifact),
            balls: &meas,
            points: &[],
            ball_file: Some(&summary.csv),
            point_file: None,
        },
        &calibration::Settings {
            options: IdentifyOptions {
                prior_mm: a.prior_mm,
                ..IdentifyOptions::default()
            },
            ..calibration::Settings::default()
        },
    )?;
    let (id, report, params) = (cal.identification, cal.report, cal.params);
    trical_io::write_atomic(
        &a.out.join("calibrated.toml"),
        id.model.to_toml_string().as_bytes(),
    )?;
    trical_io::write_atomic(&a.out.join("report.json"), report.to_json().as_bytes())?;
    log::info!(
        "identified {} parameters: residual RMS {:.4} mm after {} iterations",
        params.len(),
        id.rms_mm,
        id.iterations
    );
    Ok((id, report, params))
}

/// The position errors of the four models on the validation poses and their statistics:
/// nominal, TriCal-calibrated, tracker-calibrated, the true model (the floor).
struct Validation {
    errors: [Vec<f64>; 4],
    /// Where the validation points were measured (world frame, mm).
    positions: Vec<[f64; 3]>,
    stats: [ErrorStats; 4],
    /// The same four on validation poses inside the calibrated arm volume.
    in_volume: [ErrorStats; 4],
}

/// Steps 4 and 5: validation poses measured by a simulated laser tracker, and a tracker
/// calibration on 80 other poses for Table 5.3; writes validation-points.csv and
/// tracker-calibrated.toml.
fn validate_step(
    a: &DemoArgs,
    inp: &Inputs,
    calibrated: &RobotModel,
    params: &[ParamId],
    plan_file: &PlanFile,
) -> anyhow::Result<Validation> {
    let mut rng = StdRng::seed_from_u64(a.seed.wrapping_mul(0x9e37_79b9));
    let n_validation = if a.short { 150 } else { 500 };
    let vq = random_poses(&inp.nominal, &inp.cell, n_validation, &mut rng, None);
    let tracker = |qs: &[Joints], seed| {
        sim::tracker_points_at(&inp.truth, qs, &inp.unmodelled, a.tracker_noise_mm, seed)
    };
    let validation = tracker(&vq, a.seed + 1);
    trical_io::measurements::write_point_csv(&a.out.join("validation-points.csv"), &validation)?;
    let tq = random_poses(&inp.nominal, &inp.cell, 80, &mut rng, None);
    let tracker_pts = tracker(&tq, a.seed + 2);
    let tracker_id = identify(
        &inp.nominal,
        &point_observations(&tracker_pts, DEFAULT_SIGMA_POINT_MM)?,
        params,
        &IdentifyOptions::default(),
    )?;
    trical_io::write_atomic(
        &a.out.join("tracker-calibrated.toml"),
        tracker_id.model.to_toml_string().as_bytes(),
    )?;
    let errors = [&inp.nominal, calibrated, &tracker_id.model, &inp.truth]
        .map(|m| position_errors(m, &validation));
    let stats_all = [0, 1, 2, 3].map(|k| stats(&errors[k]));
    // Inside the arm volume the plan measured in (q1–q3 as its probe poses span them).
    let planned: Vec<Joints> = plan_file
        .poses
        .iter()
        .map(|p| p.probe_deg.map(f64::to_radians))
        .collect();
    let volume = ArmVolume::of(&planned).ok_or_else(|| anyhow::anyhow!("the plan has no poses"))?;
    let iq = random_poses(
        &inp.nominal,
        &inp.cell,
        n_validation,
        &mut rng,
        Some(&volume),
    );
    let inside = tracker(&iq, a.seed + 3);
    let in_volume = [&inp.nominal, calibrated, &tracker_id.model, &inp.truth]
        .map(|m| stats(&position_errors(m, &inside)));
    Ok(Validation {
        errors,
        positions: validation.iter().map(|p| p.xyz).collect(),
        stats: stats_all,
        in_volume,
    })
}

/// The result table (thesis Tables 5.2/5.3 layout) with the floor and the verdict; the
/// thesis' numbers beside it for the thesis robot (`with_thesis`).
fn table(v: &Validation, with_thesis: bool) -> anyhow::Result<String> {
    // Thesis Tables 5.2/5.3 (mean, max, std), mm: nominal, TriCal, laser tracker.
    let rows = crate::demo_thesis::thesis_rows()?;
    let thesis = |k: usize| with_thesis.then_some(rows[k]);
    let [s_nom, s_cal, s_trk, s_floor] = &v.stats;
    let line = |label: &str, s: &ErrorStats, thesis: Option<(f64, f64, f64)>| {
        let t = thesis.map_or(String::new(), |(m, x, d)| {
            format!("   (thesis {m:.3} / {x:.3} / {d:.3})")
        });
        format!(
            "{label:<32} {:>7.3} {:>7.3} {:>7.3}{t}",
            s.mean, s.max, s.std
        )
    };
    let mut out = String::new();
    writeln!(out)?;
    writeln!(
        out,
        "Position errors on {} validation poses (mm)      mean     max     std",
        s_nom.n
    )?;
    writeln!(out, "{}", line("nominal model", s_nom, thesis(0)))?;
    writeln!(
        out,
        "{}",
        line("calibrated, TriCal (80 poses)", s_cal, thesis(1))
    )?;
    writeln!(
        out,
        "{}",
        line("calibrated, laser tracker (80)", s_trk, thesis(2))
    )?;
    writeln!(
        out,
        "{}",
        line("floor: the true model itself", s_floor, None)
    )?;
    let [i_nom, i_cal, i_trk, i_floor] = &v.in_volume;
    writeln!(
        out,
        "Inside the calibrated arm volume (q1-q3 as the plan spans them; {} poses):",
        i_nom.n
    )?;
    writeln!(out, "{}", line("nominal model", i_nom, None))?;
    writeln!(
        out,
        "{}",
        line("calibrated, TriCal (80 poses)", i_cal, None)
    )?;
    writeln!(
        out,
        "{}",
        line("calibrated, laser tracker (80)", i_trk, None)
    )?;
    writeln!(
        out,
        "{}",
        line("floor: the true model itself", i_floor, None)
    )?;
    writeln!(out)?;
    let gain = s_nom.mean / s_cal.mean.max(1e-12);
    let vs_floor = s_cal.mean / s_floor.mean.max(1e-12);
    let in_floor = i_cal.mean / i_floor.mean.max(1e-12);
    if with_thesis {
        writeln!(
            out,
            "TriCal improves the mean error {gain:.1}× (thesis: {:.1}×); calibrated / floor = {vs_floor:.2} ({in_floor:.2} inside the calibrated volume).",
            rows[0].0 / rows[1].0
        )?;
        writeln!(
            out,
            "The floor is what unmodelled cyclic errors and tracker noise leave; no calibration of this model can beat it.\n\
             The simulated robot is the thesis' calibrated one, so its nominal error differs from the real robot's;\n\
             compare the improvement and the gap to the floor, not the absolute numbers."
        )?;
    } else {
        writeln!(
            out,
            "TriCal improves the mean error {gain:.1}×; calibrated / floor = {vs_floor:.2} ({in_floor:.2} inside the\n\
             calibrated volume). The floor is what unmodelled cyclic errors and tracker noise leave; no calibration of\n\
             this model can beat it. The true robot is the model with random errors (seeded), in a cell proposed for\n\
             it around the thesis artifact scaled to its reach."
        )?;
    }
    if s_cal.mean < s_floor.mean {
        writeln!(
            out,
            "note: the TriCal mean is below the floor by {:.4} mm — within the noise of {} points",
            s_floor.mean - s_cal.mean,
            s_nom.n
        )?;
    }
    Ok(out)
}

/// validation.json's content.
fn validation_json(a: &DemoArgs, v: &Validation) -> serde_json::Value {
    let j = |s: &ErrorStats| serde_json::json!({"mean": s.mean, "max": s.max, "std": s.std, "rms": s.rms});
    let [s_nom, s_cal, s_trk, s_floor] = &v.stats;
    serde_json::json!({
        "n": s_nom.n,
        "nominal": j(s_nom),
        "calibrated": j(s_cal),
        "tracker_calibrated": j(s_trk),
        "floor": j(s_floor),
        "in_volume": {
            "n": v.in_volume[0].n,
            "nominal": j(&v.in_volume[0]),
            "calibrated": j(&v.in_volume[1]),
            "tracker_calibrated": j(&v.in_volume[2]),
            "floor": j(&v.in_volume[3]),
        },
        "seed": a.seed,
    })
}

/// Write report.html (io's page: the validation errors and the identification).
fn write_html(
    a: &DemoArgs,
    plan: (&PlanFile, &Plan),
    v: &Validation,
    report: &Report,
) -> anyhow::Result<()> {
    use trical_io::report_html::{ReportPage, ValidationSet, render};
    let [s_nom, s_cal, s_trk, s_floor] = v.stats;
    let page = ReportPage {
        title: "trical calibration report — simulated KUKA KR6 R700 sixx".into(),
        context: vec![
            format!(
                "Truth: thesis Table 5.1 plus cyclic joint errors up to {}° and tracker noise {} mm; seed {}.",
                a.unmodelled_deg, a.tracker_noise_mm, a.seed
            ),
            format!(
                "{} TriCal poses planned by DETMAX on O1 from a pool of {}; validated on {} random collision-free poses.",
                plan.0.poses.len(),
                plan.1.pool_size,
                s_nom.n
            ),
        ],
        validation: Some(ValidationSet {
            rows: vec![
                ("nominal model".into(), s_nom),
                ("calibrated, TriCal".into(), s_cal),
                ("calibrated, laser tracker".into(), s_trk),
                ("floor (true model)".into(), s_floor),
            ],
            nominal_mm: &v.errors[0],
            calibrated_mm: &v.errors[1],
            positions_mm: &v.positions,
        }),
        identification: Some(report),
        prediction: None,
    };
    trical_io::write_atomic(&a.out.join("report.html"), render(&page).as_bytes())?;
    Ok(())
}

/// The files the demo writes, in its output folder.
const FILES: [&str; 9] = [
    "plan.json",
    "measurements.csv",
    "session.mcap",
    "calibrated.toml",
    "report.json",
    "validation-points.csv",
    "validation.json",
    "tracker-calibrated.toml",
    "report.html",
];

/// Run `trical demo`: plan, measure, identify, validate, report — each a step above.
pub fn run(a: &DemoArgs, json: bool) -> anyhow::Result<()> {
    if a.thesis {
        return crate::demo_thesis::run(a, json);
    }
    let inp = load_inputs(a)?;
    prepare_out(&a.out)?;
    let hidden = crate::progress::hidden(json);
    let truth_is = if a.robot.is_some() {
        format!(
            "{} with random errors on its identifiable parameters",
            inp.nominal.name
        )
    } else {
        "KR6 R700 sixx = thesis Table 5.1".into()
    };
    log::info!(
        "trical demo: simulated {truth_is} + cyclic joint errors up to {}° + tracker noise {} mm (seed {})",
        a.unmodelled_deg,
        a.tracker_noise_mm,
        a.seed
    );
    let (plan_file, p) = plan_step(a, &inp, hidden)?;
    let (summary, motion_s) = measure_step(a, &inp, &plan_file, hidden)?;
    let (id, report, params) = identify_step(a, &inp, &summary)?;
    let v = validate_step(a, &inp, &id.model, &params, &plan_file)?;
    let validation = validation_json(a, &v);
    trical_io::write_atomic(
        &a.out.join("validation.json"),
        serde_json::to_string_pretty(&validation)?.as_bytes(),
    )?;
    write_html(a, (&plan_file, &p), &v, &report)?;
    if !json {
        let mut out = table(&v, a.robot.is_none())?;
        writeln!(
            out,
            "\nwritten to {}: plan.json measurements.csv session.mcap calibrated.toml report.json validation.json report.html",
            a.out.display()
        )?;
        return crate::output::text(&out);
    }
    let files: Vec<String> = FILES
        .iter()
        .map(|f| a.out.join(f).display().to_string())
        .collect();
    crate::output::json_line(&serde_json::json!({
        "out": a.out.display().to_string(),
        "files": files,
        "plan": {"poses": plan_file.poses.len(), "pool_size": p.pool_size,
                 "O1": p.observability.O1},
        "measure": {"measured": summary.measured, "centering_moves": summary.centering_moves,
                    "motion_s": motion_s},
        "identify": {"parameters": params.len(), "iterations": id.iterations,
                     "residual_rms_mm": id.rms_mm},
        "validation": validation,
    }))
}
