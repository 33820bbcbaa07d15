//! The residuals of a model at every observation, from the batch pose kernel.
//!
//! Every Gauss–Newton trial step is judged by its cost: the weighted sum of squared
//! residuals over all observations, one forward kinematics per observation. Those are
//! computed here on the SIMD lanes of [`crate::simd`] (the instruction set of this CPU),
//! which agree with the scalar [`Chain::fk`] to 1e-9 mm (its tests), far below any
//! residual a calibration resolves; the order of the sum is the observations' order, so
//! a run is reproducible on one machine. Observations that carry payloads of their own
//! (several payloads in one data set) take the scalar path, one chain per payload.
//!
//! The Jacobian of a rigid model (no compliance in the model or among the parameters) is
//! built from the same kernel's frames ([`RigidColumns`]); one with
//! compliance needs its undeflected chain and torque derivatives, the scalar
//! [`Chain::point_jacobian`].

use nalgebra::Vector3;

use crate::chain::{Chain, Joints, Workspace};
use crate::jacobian::{BatchPoses, RigidColumns};
use crate::model::RobotModel;
use crate::observation::Observation;
use crate::params::ParamId;
use crate::simd::{self, Isa, PoseFrames};

use super::System;

/// The observations' joint sets in one array and the poses' scratch: built once per
/// identification, reused by every evaluation.
pub(super) struct Residuals {
    qs: Vec<Joints>,
    /// The observations' points in the TCP frame and weights 1/σ.
    rs: Vec<Vector3<f64>>,
    weights: Vec<f64>,
    /// The predicted world points of the last Jacobian.
    points: Vec<Vector3<f64>>,
    /// Every pose's frames in the batch layout ([`simd::frames`]; when `one_chain`).
    frames: simd::Aligned,
    /// The chain `frames` were computed for: an evaluation or a Jacobian of the same
    /// chain (the accepted trial step's, then its linearisation) reads them again.
    frames_of: Option<Chain>,
    /// Whether every observation carries the model's payload (one chain for all).
    one_chain: bool,
    isa: Isa,
}

impl Residuals {
    pub(super) fn new(obs: &[Observation]) -> Residuals {
        let one_chain = obs.iter().all(|o| o.payload_kg.is_none());
        Residuals {
            qs: obs.iter().map(|o| o.q).collect(),
            rs: obs.iter().map(|o| o.r).collect(),
            weights: obs.iter().map(|o| 1.0 / o.sigma_mm).collect(),
            points: vec![Vector3::zeros(); obs.len()],
            frames: simd::Aligned::zeros(simd::frames_len(obs.len())),
            frames_of: None,
            one_chain,
            isa: Isa::detect(),
        }
    }

    /// Weighted cost of `model` over `obs` (the observations this was built from), and
    /// the raw residuals `target − predicted` into `residuals` when given.
    pub(super) fn evaluate(
        &mut self,
        model: &RobotModel,
        obs: &[Observation],
        mut residuals: Option<&mut Vec<Vector3<f64>>>,
    ) -> f64 {
        if let Some(r) = residuals.as_deref_mut() {
            r.clear();
        }
        let chain = Chain::new(model);
        if self.one_chain {
            self.frames_for(&chain);
        }
        let mut ws = Workspace::new();
        let mut cost = 0.0;
        for (k, o) in obs.iter().enumerate() {
            let p = if self.one_chain {
                PoseFrames::of(&self.frames, k)
                    .frame(7)
                    .transform_point(&o.r)
            } else {
                let mut c = chain;
                c.payload_mass = o.payload_kg.unwrap_or(model.payload.mass_kg);
                // `pose`: a rigid model's pose without the torque pass.
                c.pose(&o.q, &mut ws).transform_point(&o.r)
            };
            let d = o.target - p;
            cost += d.norm_squared() / (o.sigma_mm * o.sigma_mm);
            if let Some(r) = residuals.as_deref_mut() {
                r.push(d);
            }
        }
        cost
    }

    /// The weighted Jacobian and residuals of `model` at `obs` into `sys`, from the batch
    /// kernel's frames, where the model is rigid and no compliance is identified; false
    /// (nothing written) otherwise.
    pub(super) fn build_rigid(
        &mut self,
        model: &RobotModel,
        obs: &[Observation],
        params: &[ParamId],
        sys: &mut System,
    ) -> bool {
        let chain = Chain::new(model);
        // One chain for every pose, no compliance in it or among the parameters.
        let columns = RigidColumns::new(&chain, params).filter(|_| self.one_chain);
        let Some(columns) = columns else {
            return false;
        };
        self.frames_for(&chain);
        let poses = BatchPoses {
            frames: &self.frames,
            qs: &self.qs,
            rs: &self.rs,
            weights: &self.weights,
            isa: self.isa,
        };
        columns.jacobian_into(&poses, &mut self.points, &mut sys.j);
        for (k, (o, p)) in obs.iter().zip(&self.points).enumerate() {
            sys.set_residual(k, o, p);
        }
        true
    }

    /// The frames of every pose of `chain` into `self.frames`, unless they are there.
    fn frames_for(&mut self, chain: &Chain) {
        if self.frames_of.as_ref() != Some(chain) {
            simd::frames(chain, &self.qs, &mut self.frames, self.isa);
            self.frames_of = Some(*chain);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_models::shipped as model;

    /// 41 observations of points off the TCP, targets a few mm from the model's.
    fn observations(payloads: &[Option<f64>]) -> Vec<Observation> {
        (0..41)
            .map(|k| {
                let t = k as f64;
                Observation {
                    q: std::array::from_fn(|i| 0.05 * t - 1.0 + 0.3 * i as f64),
                    r: Vector3::new(0.5 * t, -1.0, 20.0),
                    target: Vector3::new(400.0 + t, -50.0 + 2.0 * t, 600.0 - t),
                    payload_kg: payloads[k % payloads.len()],
                    sigma_mm: 0.01 + 0.001 * (k % 3) as f64,
                    source: crate::observation::Source::Point,
                }
            })
            .collect()
    }

    /// The cost from the scalar Chain::fk, observation by observation.
    fn reference(model: &RobotModel, obs: &[Observation]) -> f64 {
        let mut ws = Workspace::new();
        obs.iter()
            .map(|o| {
                let mut c = Chain::new(model);
                c.payload_mass = o.payload_kg.unwrap_or(model.payload.mass_kg);
                let d = o.target - c.fk(&o.q, &mut ws).transform_point(&o.r);
                d.norm_squared() / (o.sigma_mm * o.sigma_mm)
            })
            .sum()
    }

    #[test]
    fn the_cost_is_the_scalar_chains_with_one_payload_or_several() {
        let thesis = model("kr6-r700-sixx-thesis.toml");
        let mut moved = thesis.clone();
        moved.joints[2].a_mm += 0.3;
        for payloads in [vec![None], vec![None, Some(3.0), Some(0.0)]] {
            let obs = observations(&payloads);
            let mut res = Residuals::new(&obs);
            assert_eq!(res.one_chain, payloads.len() == 1);
            // The same model twice (the frames read again), another, and back.
            for m in [&thesis, &thesis, &moved, &thesis] {
                let mut r = Vec::new();
                let got = res.evaluate(m, &obs, Some(&mut r));
                let want = reference(m, &obs);
                assert!(
                    (got - want).abs() <= 1e-9 * want,
                    "{payloads:?}: {got} vs {want}"
                );
                assert_eq!(r.len(), obs.len());
            }
        }
    }
}
