//! Weighted least squares with the error model's covariance (issue 15's estimation
//! levers): each equation weighted by the joint errors the model leaves out, seen at its
//! pose.
//!
//! A joint-angle error δq_i of σ_i moves a point by J_i δq_i, J_i the point's column of
//! the geometric Jacobian, so at a stretched pose the same transmission error moves the
//! TCP further than at a folded one. With those errors independent across joints, an
//! equation's covariance is `σ_meas² I + Σ_i σ_i² J_i J_iᵀ`; the identification takes one
//! σ per equation, so each gets the isotropic part of that matrix (a third of its trace):
//!
//! ```text
//! σ_k² = σ_meas² + Σ_i σ_i² ‖J_i(q_k)‖² / 3
//! ```
//!
//! Only the relative weights change: the σ's of each kind of equation (ball, point) are
//! then scaled together so that their total weight Σ 1/σ_k² stays what it was. So the
//! a-priori σ's of the parameters, the rule that refuses undetermined directions
//! ([`mod@crate::identify`], `max_std_mm`) and the a-posteriori σ factor keep their meaning,
//! and a pose weighs less only because another weighs more.
//!
//! It treats a systematic error as if it were drawn afresh at every pose — the usual
//! approximation of weighted least squares. The σ_i come from the error model
//! ([`crate::sim::error_model::ErrorModel::unmodelled_sigma_deg`]) or from the user.

use crate::chain::{Chain, Workspace};
use crate::error::{CoreError, Result};
use crate::model::RobotModel;
use crate::observation::{Observation, Source};

/// Re-weigh `obs` (module docs): each σ grows by the joint errors `sigma_q_deg` (σ per
/// joint, degrees, finite and ≥ 0) projected to its point at its pose, on `model` with
/// the observation's payload; then each kind's σ's are scaled to their old total weight.
pub fn weigh_by_joint_noise(
    model: &RobotModel,
    obs: &mut [Observation],
    sigma_q_deg: &[f64; 6],
) -> Result<()> {
    if let Some((i, v)) = sigma_q_deg
        .iter()
        .enumerate()
        .find(|(_, v)| !(v.is_finite() && **v >= 0.0))
    {
        return Err(CoreError::InvalidOption {
            name: format!("joint_sigma_deg[{i}]"),
            reason: format!("{v} is not a finite number of degrees ≥ 0"),
        });
    }
    let base = Chain::new(model);
    let mut ws = Workspace::new();
    let before: Vec<f64> = obs.iter().map(|o| o.sigma_mm).collect();
    for o in obs.iter_mut() {
        let mut chain = base;
        chain.payload_mass = o.payload_kg.unwrap_or(model.payload.mass_kg);
        let tcp = chain.fk(&o.q, &mut ws);
        let point = tcp.transform_point(&o.r);
        let mut extra = 0.0;
        for (i, s) in sigma_q_deg.iter().enumerate() {
            let f = &ws.frames[i + 1];
            let column = f.r.column(2).cross(&(point - f.p));
            extra += (s.to_radians() * column.norm()).powi(2) / 3.0;
        }
        o.sigma_mm = (o.sigma_mm * o.sigma_mm + extra).sqrt();
    }
    for ball in [true, false] {
        let of_kind = |o: &Observation| matches!(o.source, Source::Ball(_)) == ball;
        let weight = |s: f64| 1.0 / (s * s);
        let old: f64 = obs
            .iter()
            .zip(&before)
            .filter(|(o, _)| of_kind(o))
            .map(|(_, s)| weight(*s))
            .sum();
        let new: f64 = obs
            .iter()
            .filter(|o| of_kind(o))
            .map(|o| weight(o.sigma_mm))
            .sum();
        if new > 0.0 {
            let f = (new / old).sqrt();
            for o in obs.iter_mut().filter(|o| of_kind(o)) {
                o.sigma_mm *= f;
            }
        }
    }
    Ok(())
}
