//! The accuracy a plan will give, before the robot moves: the plan's poses as the design,
//! an error model ([`ErrorModel`], `data/sim/*.toml`) as equivalent noise
//! ([`trical_core::sim::equivalent`]), propagated to a validation pool
//! ([`trical_core::predict`]). Used by `trical plan` and by the thesis protocol, so a plan
//! is predicted one way.

use trical_core::observation::ball_observations;
use trical_core::plan::Plan;
use trical_core::predict::{PredictOptions, Prediction, predict_accuracy};
use trical_core::sim::equivalent::{EquivalentNoise, equivalent_noise};
use trical_core::sim::error_model::ErrorModel;
use trical_core::{Artifact, BallMeasurement, CoreError, Joints, RobotModel};

use crate::plan_file::PlanFile;

/// The shipped error model of the thesis cell (`data/sim/thesis-errors.toml`, fitted on a
/// KR6 R700 sixx): the default where no other is given (Python has no data folder).
pub const THESIS_ERROR_MODEL: &str = include_str!("../../../data/sim/thesis-errors.toml");

/// A design: (ball id, probe joints in rad, payload in kg or the model's) per planned
/// pose.
pub type Design = Vec<(u32, Joints, Option<f64>)>;

/// The design of a plan computed in memory.
pub fn plan_design(plan: &Plan) -> Design {
    plan.poses
        .iter()
        .map(|(b, c)| (*b, c.probe, c.payload_kg))
        .collect()
}

/// The design of a plan file (degrees in the file).
pub fn file_design(file: &PlanFile) -> Design {
    file.poses
        .iter()
        .map(|p| (p.ball, p.probe_deg.map(f64::to_radians), p.payload_kg))
        .collect()
}

/// Realisations of the error model the equivalent noise averages.
pub const REALISATIONS: usize = 16;

/// Monte Carlo draws of the prediction.
pub const DRAWS: usize = 400;

/// A plan's prediction and the equivalent noise it was made with.
#[derive(Debug, Clone)]
pub struct PlanPrediction {
    /// The prediction.
    pub prediction: Prediction,
    /// The error model as noise.
    pub noise: EquivalentNoise,
    /// Whether the pool is the plan's own poses (no validation pool given).
    pub own_poses: bool,
}

/// Predict the accuracy of the plan `design` (planned on `model` at the balls of `artifact`) on
/// `validation_q` (rad; `None`: the plan's own poses) for a robot with the errors of
/// `errors`; `tracker_head_mm` (world) adds the validation tracker's noise to the floor.
pub fn predict_plan(
    model: &RobotModel,
    artifact: &Artifact,
    design: &[(u32, Joints, Option<f64>)],
    errors: &ErrorModel,
    validation_q: Option<&[Joints]>,
    tracker_head_mm: Option<[f64; 3]>,
    seed: u64,
) -> Result<PlanPrediction, CoreError> {
    let design_q: Vec<Joints> = design.iter().map(|(_, q, _)| *q).collect();
    let pool = validation_q.unwrap_or(&design_q);
    let noise = equivalent_noise(
        model,
        errors,
        &design_q,
        pool,
        tracker_head_mm,
        REALISATIONS,
        seed,
    )?;
    let balls: Vec<BallMeasurement> = design
        .iter()
        .map(|(ball, q, payload_kg)| BallMeasurement {
            ball: *ball,
            q: *q,
            r: [0.0; 3],
            payload_kg: *payload_kg,
        })
        .collect();
    // σ only weights the (alike) rows here; the prediction's σ's are the noise's.
    let obs = ball_observations(artifact, &balls, noise.ball_mm.max(1e-6))?;
    let prediction = predict_accuracy(
        model,
        &obs,
        &model.identified_parameters(),
        pool,
        &PredictOptions {
            sigma_measurement_mm: noise.ball_mm,
            sigma_unmodelled_mm: noise.design_mm,
            sigma_floor_mm: Some(noise.floor_mm),
            draws: DRAWS,
            seed,
        },
    )?;
    Ok(PlanPrediction {
        prediction,
        noise,
        own_poses: validation_q.is_none(),
    })
}
