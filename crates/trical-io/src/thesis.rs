//! The thesis protocol on the simulated thesis cell (`trical demo --thesis`), once, for
//! every front end: plan the TriCal poses (DETMAX on O1, 20 per ball), predict the
//! accuracy they will give, measure them through the campaign runner on a cell with the
//! full error model (centring to 3 µm, motion timing), identify, validate on 500
//! tracker-facing poses measured by a simulated laser tracker registered through the
//! nests, calibrate again from 80 O1 tracker poses (thesis §5.4), and report the four rows
//! of Tables 5.2/5.3 (nominal, TriCal, tracker, and the floor: the true calibration
//! model's own error on the same points).
//!
//! [`Levers`] switch on trical's own TriCal protocol instead (issue 15: plan for and
//! identify each joint's transmission error, accept-residual centring), one lever at a
//! time or all ([`Levers::TRICAL`]); the tracker half stays the thesis'.
//!
//! One robot, one clock: the validation and the tracker calibration continue on the
//! physics the TriCal campaign left (the same realisation of the error model, warmed up
//! by the campaign, the approach directions where they were). [`tracker_protocol`] is
//! the tracker half alone (what the error model's `scale` is fitted on), its clock
//! starting where the thesis' TriCal campaign would end (80 poses × 30 s).

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use trical_core::IdentifyOptions;
use trical_core::collision::CollisionModel;
use trical_core::detmax::DetmaxOptions;
use trical_core::plan::{Objective, Plan, PlanOptions, plan_with_objective};
use trical_core::plan_tracker::{ValidationOptions, tracker_plan, validation_poses};
use trical_core::predict::Prediction;
use trical_core::sim::equivalent::EquivalentNoise;
use trical_core::sim::error_model::ErrorModel;
use trical_core::sim::physics::{CellPhysics, PhysicsOptions};
use trical_core::sim::tracker::{TrackerPlacement, tracker_campaign};
use trical_core::term_selection::{CvOptions, TermSelection};
use trical_core::validate::{ErrorStats, position_errors, stats};
use trical_core::{
    Artifact, BallMeasurement, CoreError, Joints, PointMeasurement, RobotModel, TrackerSetup,
};

use crate::calibration::{self, CalibrationError, Data, Settings};
use crate::campaign::{self, CampaignError, CampaignInputs, CampaignSettings, Progress};
use crate::files::IoError;
use crate::plan_file::PlanFile;
use crate::sim::in_process::SimCell;

mod fit;

pub use fit::fit_scale;

/// The thesis' mean centring time per pose, s (thesis §2.5): the clock at which the
/// thesis' validation starts after its 80-pose campaign, for [`tracker_protocol`].
pub const THESIS_CENTRING_S: f64 = 30.0;

/// Speed of the tracker campaigns' moves, % (the program's travel speed).
const TRACKER_VEL_PERCENT: u8 = 30;

/// Everything the protocol runs on.
#[derive(Debug, Clone)]
pub struct ThesisCell {
    /// The nominal model the plan and the identifications start from.
    pub nominal: RobotModel,
    /// The true robot's calibration model (the thesis' identified one).
    pub truth: RobotModel,
    /// The artifact (its nests register the tracker).
    pub artifact: Artifact,
    /// The cell's collision model.
    pub collision: CollisionModel,
    /// The laser tracker.
    pub tracker: TrackerSetup,
    /// The errors beyond the calibration model.
    pub errors: ErrorModel,
}

/// The ways trical's TriCal protocol departs from the thesis' (issue 15), each one on its
/// own switch so that BENCHMARKS.md can measure it alone. All off: the thesis' protocol.
/// The tracker half is the thesis' whatever they say.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Levers {
    /// Plan for the model that will be identified: DETMAX maximises O1 of the 31
    /// parameters and every joint's transmission-error terms together, so the poses
    /// also tell the ripple of each joint apart.
    pub plan_harmonics: bool,
    /// Identify the transmission-error terms that cross-validation on held-out poses
    /// accepts (`trical_core::term_selection`) beside the 31.
    pub identify_harmonics: bool,
    /// Accept-residual centring: a pose is recorded as soon as every indicator reads
    /// below this bound, mm (the measurement equation uses the residual; BENCHMARKS.md,
    /// "Full centring vs accept-residual"). None: the thesis' full centring to 3 µm.
    pub accept_below_mm: Option<f64>,
    /// Plan for accuracy (`trical_core::accuracy`): after O1, exchange the poses to
    /// minimise the mean predicted variance over validation-like poses — another draw of
    /// the validation pool (seed `seed ^ ACCURACY_POOL_SEED`), never the poses scored.
    pub plan_accuracy: bool,
    /// Identify with Huber weights (`trical_core::robust`, threshold
    /// `DEFAULT_HUBER_K` robust σ's) against the odd bad centring.
    pub robust: bool,
    /// Regularise the identification toward nominal with this prior σ, mm at the arm's
    /// reach (`trical_core::prior`; the lever's own is `DEFAULT_PRIOR_MM`).
    pub prior_mm: Option<f64>,
    /// Weighted least squares with the error model's covariance: each equation weighed by
    /// the joint errors the identified model leaves out, at its pose
    /// (`ErrorModel::unmodelled_sigma_deg`, `trical_core::joint_noise`).
    pub wls: bool,
}

/// Mixed into the seed of the validation-like poses the accuracy objective plans for.
pub const ACCURACY_POOL_SEED: u64 = 0xACC0_0ACC;

/// The accept-residual bound of trical's protocol, mm: the coarser of the two measured
/// in BENCHMARKS.md (half the centring moves of full centring, no loss of accuracy).
pub const TRICAL_ACCEPT_BELOW_MM: f64 = 0.2;

impl Levers {
    /// trical's protocol: every lever on.
    pub const TRICAL: Levers = Levers {
        plan_harmonics: true,
        identify_harmonics: true,
        accept_below_mm: Some(TRICAL_ACCEPT_BELOW_MM),
        plan_accuracy: false,
        robust: false,
        prior_mm: None,
        wls: false,
    };

    /// The protocol's name: `thesis` (no lever), `trical` (every lever), else the levers
    /// on, `+`-joined (`plan-harmonics+accept`).
    pub fn name(&self) -> String {
        if *self == Levers::default() {
            return "thesis".into();
        }
        if *self == Levers::TRICAL {
            return "trical".into();
        }
        let mut on = Vec::new();
        let prior;
        if self.plan_harmonics {
            on.push("plan-harmonics");
        }
        if self.identify_harmonics {
            on.push("identify-harmonics");
        }
        if self.accept_below_mm.is_some() {
            on.push("accept");
        }
        if self.plan_accuracy {
            on.push("accuracy");
        }
        if self.robust {
            on.push("robust");
        }
        if self.wls {
            on.push("wls");
        }
        if let Some(p) = self.prior_mm {
            prior = format!("prior-{p}mm");
            on.push(&prior);
        }
        on.join("+")
    }

    /// The identification's settings under these levers: the harmonics selection, the
    /// robust loss, the prior and the weights of `errors` (the cell's error model) that
    /// they switch on.
    pub fn identify_settings(&self, errors: &ErrorModel) -> Settings {
        Settings {
            harmonics: self.identify_harmonics.then(CvOptions::default),
            robust_k: self.robust.then_some(trical_core::robust::DEFAULT_HUBER_K),
            joint_sigma_deg: self
                .wls
                .then(|| errors.unmodelled_sigma_deg(self.identify_harmonics)),
            options: IdentifyOptions {
                prior_mm: self.prior_mm,
                ..IdentifyOptions::default()
            },
            ..Settings::default()
        }
    }

    /// The campaign's settings under these levers (accept-residual centring or not).
    pub fn campaign_settings(&self) -> CampaignSettings {
        let mut settings = CampaignSettings::default();
        settings.centering.accept_below_mm = self.accept_below_mm;
        settings
    }

    /// `model`, with every joint's transmission terms among its identified parameters
    /// when `on` (`RobotModel::with_harmonics_identified`): what the plan's O1 is over
    /// ([`Levers::plan_harmonics`]) and what the prediction linearises
    /// ([`Levers::identify_harmonics`]).
    fn with_harmonics(model: &RobotModel, on: bool) -> RobotModel {
        if on {
            model.with_harmonics_identified()
        } else {
            model.clone()
        }
    }
}

/// Sizes and seed of a run (defaults: the thesis').
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThesisOptions {
    /// Seed of everything (robot realisation, pools, noise).
    pub seed: u64,
    /// The TriCal protocol: its departures from the thesis'.
    pub levers: Levers,
    /// TriCal poses per ball (20).
    pub per_ball: usize,
    /// Orientation samples of the TriCal pool.
    pub plan_pool: usize,
    /// Validation poses (500).
    pub validation: usize,
    /// Tracker calibration poses (80).
    pub tracker_poses: usize,
    /// The tracker calibration's pool.
    pub tracker_pool: usize,
    /// Monte Carlo draws of the prediction.
    pub prediction_draws: usize,
    /// More placements of the artifact in the TriCal campaign, turned about axis 1
    /// (`trical_core::cell_layout::turned_placements`); 0: the thesis' one placement.
    pub placements: usize,
    /// The largest turn of those placements, degrees.
    pub placement_span_deg: f64,
    /// A cell-time budget, s: the TriCal poses per ball become the most whose estimated
    /// cell time fits it (`crate::cell_time::plan_within_budget`), `per_ball` the first
    /// guess. None: `per_ball` as given.
    pub budget_s: Option<f64>,
    /// Two payloads of the probe, kg (with and without weight disks), DETMAX choosing
    /// each pose's (`PlanOptions::payloads_kg`); None: the model's alone.
    pub payloads_kg: Option<[f64; 2]>,
}

/// The thesis protocol's cell time, s: 80 poses × 30 s of auto-centring (§2.5), the
/// budget trical's protocol is held to.
pub const THESIS_BUDGET_S: f64 = 80.0 * THESIS_CENTRING_S;

impl ThesisOptions {
    /// trical's TriCal protocol for `seed`: every lever ([`Levers::TRICAL`]), the artifact
    /// at two more placements turned ±30° about axis 1, and as many poses per ball as
    /// the thesis protocol's cell time ([`THESIS_BUDGET_S`]) holds.
    pub fn trical(seed: u64) -> ThesisOptions {
        ThesisOptions {
            seed,
            levers: Levers::TRICAL,
            placements: 2,
            placement_span_deg: 30.0,
            per_ball: 7,
            budget_s: Some(THESIS_BUDGET_S),
            ..ThesisOptions::default()
        }
    }
}

pub use crate::cell_time::PLACEMENT_MOVE_S;

impl Default for ThesisOptions {
    fn default() -> Self {
        Self {
            seed: 1,
            levers: Levers::default(),
            per_ball: 20,
            plan_pool: 6000,
            validation: 500,
            tracker_poses: 80,
            tracker_pool: 3000,
            prediction_draws: 400,
            placements: 0,
            placement_span_deg: 60.0,
            budget_s: None,
            payloads_kg: None,
        }
    }
}

/// Why the protocol stopped.
#[derive(Debug, thiserror::Error)]
pub enum ThesisError {
    /// A computation refused its input.
    #[error("{step}: {source}")]
    Core {
        /// The protocol step.
        step: &'static str,
        /// Why.
        source: CoreError,
    },
    /// The TriCal campaign failed.
    #[error("TriCal campaign: {0}")]
    Campaign(#[from] CampaignError),
    /// An identification failed.
    #[error("{step}: {source}")]
    Calibration {
        /// Which one.
        step: &'static str,
        /// Why.
        source: CalibrationError,
    },
    /// A file could not be written or read.
    #[error(transparent)]
    Io(#[from] IoError),
    /// The error model's fit did not converge.
    #[error("fit of the error model: {0}")]
    Fit(String),
    /// The simulated cell's state could not be read back after the campaign.
    #[error(
        "the simulated cell's state was lost after the TriCal campaign (a panic while it was held)"
    )]
    CellLost,
    /// The cell has no nests to register the tracker with.
    #[error(
        "neither the [tracker] section nor the artifact gives the three nests (nests_xyz_mm) that register the laser tracker"
    )]
    NoNests,
}

fn core(step: &'static str) -> impl Fn(CoreError) -> ThesisError {
    move |source| ThesisError::Core { step, source }
}

/// The validation poses and the tracker's reading of them.
#[derive(Debug, Clone)]
pub struct Validation {
    /// The joint sets commanded, rad.
    pub poses: Vec<Joints>,
    /// The tracker's points (world frame, reported joints).
    pub points: Vec<PointMeasurement>,
}

/// The tracker half of the protocol: validation, tracker calibration, their errors.
#[derive(Debug, Clone)]
pub struct TrackerResult {
    /// The validation.
    pub validation: Validation,
    /// The tracker-calibrated model.
    pub calibrated: RobotModel,
    /// O1 of the tracker poses.
    pub o1: f64,
    /// Errors on the validation points: nominal, tracker-calibrated, floor (the true
    /// calibration model).
    pub nominal: ErrorStats,
    /// The tracker-calibrated model's.
    pub tracker: ErrorStats,
    /// The floor's.
    pub floor: ErrorStats,
}

/// A whole run.
#[derive(Debug, Clone)]
pub struct ThesisRun {
    /// The TriCal plan.
    pub plan: Plan,
    /// The prediction made from the plan before measuring.
    pub predicted: Prediction,
    /// The error model as the prediction's equivalent noise.
    pub noise: EquivalentNoise,
    /// The TriCal measurements.
    pub measurements: Vec<BallMeasurement>,
    /// Centring moves of the campaign.
    pub centering_moves: usize,
    /// Robot time of the TriCal campaign (motions and settling), s.
    pub cell_time_s: f64,
    /// The TriCal-calibrated model.
    pub trical: RobotModel,
    /// The TriCal-calibrated model's errors on the validation points.
    pub trical_stats: ErrorStats,
    /// The transmission-error terms trical's protocol accepted, and why.
    pub selection: Option<TermSelection>,
    /// The tracker half.
    pub tracker: TrackerResult,
}

/// The texts [`ThesisCell::from_texts`] parses (the shipped data files, embedded by the
/// binary).
#[derive(Debug, Clone, Copy)]
pub struct ThesisTexts<'a> {
    /// The nominal robot model TOML.
    pub nominal: &'a str,
    /// The true robot's calibration model TOML.
    pub truth: &'a str,
    /// The artifact TOML.
    pub artifact: &'a str,
    /// The cell TOML (its `[collision]` and `[tracker]` are read).
    pub cell: &'a str,
    /// The error model TOML.
    pub errors: &'a str,
}

impl ThesisCell {
    /// Parse and validate the inputs; each error names the text it is about.
    pub fn from_texts(t: &ThesisTexts<'_>) -> Result<ThesisCell, ThesisError> {
        let cell: toml::Table = toml::from_str(t.cell).map_err(|e| {
            core("cell")(CoreError::ModelSyntax {
                message: format!("cell: {}", e.to_string().trim_end()),
            })
        })?;
        let section = |name: &str| {
            cell.get(name).cloned().ok_or_else(|| {
                core("cell")(CoreError::ModelSyntax {
                    message: format!("cell: no [{name}] section, which the thesis protocol needs"),
                })
            })
        };
        let syntax = |name: &'static str| {
            move |e: toml::de::Error| {
                core("cell")(CoreError::ModelSyntax {
                    message: format!("cell [{name}]: {}", e.to_string().trim_end()),
                })
            }
        };
        let collision: CollisionModel = section("collision")?
            .try_into()
            .map_err(syntax("collision"))?;
        collision.validate().map_err(core("cell"))?;
        let tracker: TrackerSetup = section("tracker")?.try_into().map_err(syntax("tracker"))?;
        tracker.validate().map_err(core("cell"))?;
        Ok(ThesisCell {
            nominal: RobotModel::from_toml_str(t.nominal).map_err(core("nominal model"))?,
            truth: RobotModel::from_toml_str(t.truth).map_err(core("true model"))?,
            artifact: Artifact::from_toml_str(t.artifact).map_err(core("artifact"))?,
            collision,
            tracker,
            errors: ErrorModel::from_toml_str(t.errors).map_err(core("error model"))?,
        })
    }

    /// The tracker's placement (head and nests: the tracker section's, else the
    /// artifact's).
    pub fn placement(&self) -> Result<TrackerPlacement, ThesisError> {
        let nests = self
            .tracker
            .with_nests_from(&self.artifact)
            .nests_xyz_mm
            .ok_or(ThesisError::NoNests)?;
        Ok(TrackerPlacement {
            head_mm: self.tracker.xyz_mm,
            nests_mm: nests,
        })
    }

    /// The simulated cell's physics for `seed`, at `home_deg`, its clock at `start_s`.
    pub fn physics(&self, seed: u64, home_deg: [f64; 6], start_s: f64) -> CellPhysics {
        let opts = PhysicsOptions {
            seed,
            start_s,
            ..PhysicsOptions::default()
        };
        CellPhysics::with_errors(
            &self.truth,
            Some(&self.artifact),
            home_deg,
            opts,
            &self.errors,
        )
    }
}

/// Validation (thesis §5.2): the tracker-facing pool on the nominal model, measured in
/// the order drawn by the tracker on `physics`.
pub fn validate_on(
    cell: &ThesisCell,
    physics: &mut CellPhysics,
    o: &ThesisOptions,
) -> Result<Validation, ThesisError> {
    let poses = validation_pool(cell, o)?;
    measure_with_tracker(
        cell,
        physics,
        &poses,
        o.seed ^ 0x5A11,
        "validation measurement",
    )
    .map(|points| Validation { poses, points })
}

/// The validation poses (thesis §5.2) of `o`'s seed and count, on the nominal model.
pub fn validation_pool(cell: &ThesisCell, o: &ThesisOptions) -> Result<Vec<Joints>, ThesisError> {
    let pool = validation_poses(
        &cell.nominal,
        &cell.collision,
        &cell.tracker,
        &ValidationOptions {
            count: o.validation,
            seed: o.seed,
            ..ValidationOptions::default()
        },
    )
    .map_err(core("validation poses"))?;
    Ok(pool.poses)
}

/// The tracker's points at `poses` (rad), visited in order on `physics`.
fn measure_with_tracker(
    cell: &ThesisCell,
    physics: &mut CellPhysics,
    poses: &[Joints],
    seed: u64,
    step: &'static str,
) -> Result<Vec<PointMeasurement>, ThesisError> {
    let deg: Vec<[f64; 6]> = poses.iter().map(|q| q.map(f64::to_degrees)).collect();
    let c = tracker_campaign(
        physics,
        &cell.placement()?,
        &cell.errors.measurement,
        &deg,
        TRACKER_VEL_PERCENT,
        seed,
    )
    .map_err(core(step))?;
    Ok(c.points)
}

/// The tracker calibration (thesis §5.4) on `physics`, then the errors of the nominal,
/// tracker-calibrated and true models on `validation`.
pub fn tracker_calibration_on(
    cell: &ThesisCell,
    physics: &mut CellPhysics,
    validation: Validation,
    o: &ThesisOptions,
) -> Result<TrackerResult, ThesisError> {
    let tp = tracker_plan(
        &cell.nominal,
        &cell.collision,
        &cell.tracker,
        o.tracker_poses,
        o.tracker_pool,
        &DetmaxOptions {
            seed: o.seed ^ 0x7CA1,
            ..DetmaxOptions::default()
        },
    )
    .map_err(core("tracker calibration poses"))?;
    let points = measure_with_tracker(
        cell,
        physics,
        &tp.poses,
        o.seed ^ 0x7CA2,
        "tracker calibration measurement",
    )?;
    let data = Data {
        nominal: &cell.nominal,
        artifact: None,
        balls: &[],
        points: &points,
        ball_file: None,
        point_file: None,
    };
    let cal = calibration::calibrate_data(&data, &Settings::default())
        .and_then(|c| c.ensure_converged().map(|()| c))
        .map_err(|source| ThesisError::Calibration {
            step: "tracker calibration",
            source,
        })?;
    let of = |m: &RobotModel| stats(&position_errors(m, &validation.points));
    Ok(TrackerResult {
        nominal: of(&cell.nominal),
        tracker: of(cal.model()),
        floor: of(&cell.truth),
        calibrated: cal.model().clone(),
        o1: tp.observability.O1,
        validation,
    })
}

/// The wall time of the thesis' TriCal campaign, s: 30 s per pose.
fn thesis_campaign_s(cell: &ThesisCell, o: &ThesisOptions) -> f64 {
    (o.per_ball * cell.artifact.placed_balls().len()) as f64 * THESIS_CENTRING_S
}

/// The tracker half alone on a fresh realisation of seed `o.seed` (what the error model
/// is fitted on): validation, then the tracker calibration.
pub fn tracker_protocol(
    cell: &ThesisCell,
    o: &ThesisOptions,
) -> Result<TrackerResult, ThesisError> {
    let start = thesis_campaign_s(cell, o);
    let mut physics = cell.physics(o.seed, trical_core::sim::physics::HOME_DEG, start);
    let v = validate_on(cell, &mut physics, o)?;
    tracker_calibration_on(cell, &mut physics, v, o)
}

/// Plan the TriCal poses on the nominal model and predict the accuracy they will give on
/// `validation` (before anything is measured).
pub fn plan_and_predict(
    cell: &ThesisCell,
    validation: &[Joints],
    o: &ThesisOptions,
) -> Result<(Plan, Prediction, EquivalentNoise), ThesisError> {
    let nominal = Levers::with_harmonics(&cell.nominal, o.levers.plan_harmonics);
    let like = if o.levers.plan_accuracy {
        Some(validation_pool(
            cell,
            &ThesisOptions {
                seed: o.seed ^ ACCURACY_POOL_SEED,
                ..*o
            },
        )?)
    } else {
        None
    };
    let mut plan_with = |per_ball: usize| {
        let mut po = PlanOptions {
            pool_orientations: o.plan_pool,
            per_ball,
            payloads_kg: o.payloads_kg.map_or_else(Vec::new, |p| p.to_vec()),
            ..PlanOptions::default()
        };
        po.detmax.seed = o.seed;
        plan_with_objective(
            &nominal,
            &cell.artifact,
            &cell.collision,
            &po,
            if like.is_some() {
                Objective::Accuracy
            } else {
                Objective::O1
            },
            like.as_deref(),
            &mut |_, _, _| {},
        )
    };
    let p = crate::cell_time::plan_per_ball_or_budget(
        o.budget_s,
        o.per_ball,
        &cell.nominal,
        &cell.artifact,
        &o.levers.campaign_settings(),
        &mut plan_with,
    )
    .map_err(core("plan"))?;
    // Linearised at the truth's calibration model: the simulation knows it (a user's
    // `trical plan` linearises at the nominal model).
    let pp = crate::plan_prediction::predict_plan(
        &Levers::with_harmonics(&cell.truth, o.levers.identify_harmonics),
        &cell.artifact,
        &crate::plan_prediction::plan_design(&p),
        &cell.errors,
        Some(validation),
        Some(cell.tracker.xyz_mm),
        o.seed,
    )
    .map_err(core("prediction"))?;
    let (predicted, noise) = (pp.prediction, pp.noise);
    Ok((p, predicted, noise))
}

/// The whole protocol, its files in `out_dir` (plan.json, artifact.toml, measurements.csv,
/// the session trace, campaign.json, calibrated.toml, tracker-calibrated.toml,
/// validation-points.csv).
pub fn run(
    cell: &ThesisCell,
    o: &ThesisOptions,
    out_dir: &Path,
    progress: &mut dyn FnMut(Progress),
) -> Result<ThesisRun, ThesisError> {
    let placed;
    let cell = if o.placements > 0 {
        let mut c = cell.clone();
        c.artifact = trical_core::cell_layout::with_turned_placements(
            &cell.artifact,
            &cell.nominal.base.frame(),
            o.placements,
            o.placement_span_deg,
        )
        .map_err(core("placements"))?;
        placed = c;
        &placed
    } else {
        cell
    };
    // The validation poses depend on the nominal model and the seed only: drawn first so
    // the prediction can use them, measured after the campaign.
    let val_q = validation_pool(cell, o)?;
    let (p, predicted, noise) = plan_and_predict(cell, &val_q, o)?;
    let plan_file = PlanFile::new(&cell.nominal.name, &p);
    plan_file.write(&out_dir.join("plan.json"))?;
    // The artifact as measured (its placements): what `trical identify --artifact` needs
    // to read measurements.csv again.
    crate::write_atomic(
        &out_dir.join("artifact.toml"),
        cell.artifact.to_toml_string().as_bytes(),
    )?;
    let home = plan_file
        .poses
        .first()
        .map_or(trical_core::sim::physics::HOME_DEG, |q| q.approach_deg);
    let sim = SimCell::with_physics(cell.physics(o.seed, home, 0.0));
    let settings = o.levers.campaign_settings();
    let summary = measure(cell, &plan_file, &sim, &settings, out_dir, progress)?;
    let measurements = crate::measurements::read_ball_csv(&summary.csv)?;
    let cal = calibration::calibrate_data(
        &Data {
            nominal: &cell.nominal,
            artifact: Some(&cell.artifact),
            balls: &measurements,
            points: &[],
            ball_file: Some(&summary.csv),
            point_file: None,
        },
        &o.levers.identify_settings(&cell.errors),
    )
    .and_then(|c| c.ensure_converged().map(|()| c))
    .map_err(|source| ThesisError::Calibration {
        step: "TriCal identification",
        source,
    })?;
    cal.write(
        &out_dir.join("calibrated.toml"),
        Some(&out_dir.join("report.json")),
    )?;
    let cell_time_s =
        sim.motion_seconds() + crate::cell_time::operator_time_s(&plan_file, &cell.artifact);
    // The validation continues on the robot the campaign left; a cell whose state was
    // lost is no reason to make up another robot.
    let mut physics = sim.physics().ok_or(ThesisError::CellLost)?;
    // The tracker measures the robot with its own payload (the model's), whatever the
    // campaign's last payload was.
    physics.set_payload_mass(cell.truth.payload.mass_kg);
    // The warm-up follows the thesis' wall time (30 s per pose), not the motion time.
    physics.advance_clock(thesis_campaign_s(cell, o) - physics.motion_seconds());
    let points = measure_with_tracker(
        cell,
        &mut physics,
        &val_q,
        o.seed ^ 0x5A11,
        "validation measurement",
    )?;
    let v = Validation {
        poses: val_q,
        points,
    };
    crate::measurements::write_point_csv(&out_dir.join("validation-points.csv"), &v.points)?;
    let tracker = tracker_calibration_on(cell, &mut physics, v, o)?;
    crate::write_atomic(
        &out_dir.join("tracker-calibrated.toml"),
        tracker.calibrated.to_toml_string().as_bytes(),
    )?;
    let trical_stats = stats(&position_errors(cal.model(), &tracker.validation.points));
    Ok(ThesisRun {
        plan: p,
        predicted,
        noise,
        measurements,
        centering_moves: summary.centering_moves,
        cell_time_s,
        trical: cal.model().clone(),
        trical_stats,
        selection: cal.selection.clone(),
        tracker,
    })
}

/// The TriCal campaign on the simulated cell through the campaign runner (a current-
/// thread runtime: the simulated devices answer at once).
fn measure(
    cell: &ThesisCell,
    plan_file: &PlanFile,
    sim: &SimCell,
    settings: &CampaignSettings,
    out_dir: &Path,
    progress: &mut dyn FnMut(Progress),
) -> Result<campaign::Summary, ThesisError> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(|cause| IoError::Write {
            path: out_dir.to_path_buf(),
            cause,
        })?;
    let summary = rt.block_on(async {
        let (mut r, mut pr) = (sim.clone(), sim.clone());
        campaign::run(
            &mut r,
            &mut pr,
            &CampaignInputs::new(plan_file, &cell.nominal, &cell.artifact),
            out_dir,
            settings,
            false,
            Arc::new(AtomicBool::new(false)),
            progress,
        )
        .await
    })?;
    Ok(summary)
}
