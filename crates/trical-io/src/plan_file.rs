//! `plan.json` (`docs/formats.md`): the probe poses `trical measure` runs, in order.

use std::path::Path;

use serde::{Deserialize, Serialize};
use trical_core::Observability;
use trical_core::plan::{Plan, Rejections};

use crate::files::{IoError, read_text, write_atomic};

/// Rejected pool candidates by reason.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct Rejected {
    /// Outside the joint limits (with margin).
    pub joint_limits: usize,
    /// Collisions with the cell or the robot itself.
    pub collision: usize,
    /// Too close to a singularity.
    pub singular: usize,
    /// Ball stem not clear of the probe.
    pub contact: usize,
    /// No IK solution.
    #[serde(default)]
    pub unreachable: usize,
}

impl From<Rejections> for Rejected {
    fn from(r: Rejections) -> Self {
        Rejected {
            joint_limits: r.joint_limits,
            collision: r.collision,
            singular: r.singular,
            contact: r.contact,
            unreachable: r.unreachable,
        }
    }
}

/// What the accuracy objective did: the mean predicted position variance over the
/// validation poses per unit σ² of a reading (trace(W M⁻¹), `trical_core::accuracy`) of
/// the O1 selection it started from and of the plan, and the exchanges between them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AccuracyRecord {
    /// Of the O1 selection.
    pub o1_variance: f64,
    /// Of the plan.
    pub variance: f64,
    /// Exchanges made.
    pub exchanges: usize,
}

/// The accuracy predicted for a plan before it is measured (`trical plan`; docs/
/// prediction.md): medians and 5–95 % bands over the Monte Carlo draws, mm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PredictedRecord {
    /// Mean position error over the validation poses.
    pub mean_mm: f64,
    /// Max position error over them.
    pub max_mm: f64,
    /// 5–95 % band of the mean.
    pub mean_band_mm: [f64; 2],
    /// 5–95 % band of the max.
    pub max_band_mm: [f64; 2],
    /// Validation poses it is over.
    pub n_validation: usize,
    /// Which poses: "the plan's own poses" or the validation file.
    pub over: String,
}

impl PredictedRecord {
    /// The record of `p`, over the poses `over` names.
    pub fn new(p: &trical_core::predict::Prediction, over: &str) -> PredictedRecord {
        PredictedRecord {
            mean_mm: p.mean_mm,
            max_mm: p.max_mm,
            mean_band_mm: [p.band.mean_lo, p.band.mean_hi],
            max_band_mm: [p.band.max_lo, p.band.max_hi],
            n_validation: p.n_validation,
            over: over.into(),
        }
    }
}

/// One planned pose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannedPose {
    /// Ball id.
    pub ball: u32,
    /// Joints putting the nominal TCP on the ball centre, degrees.
    pub probe_deg: [f64; 6],
    /// The same orientation backed off along the approach axis, degrees.
    pub approach_deg: [f64; 6],
    /// The payload to measure it with, kg (`trical plan --payloads`; absent: the
    /// robot model's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub payload_kg: Option<f64>,
}

/// The file. Only `poses` is required: a plan made by another tool may carry none of
/// the planner's metadata (then the robot name is empty, the pool counts are 0 and the
/// observability is absent).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanFile {
    /// Robot name.
    #[serde(default)]
    pub robot: String,
    /// Candidates in the pool.
    #[serde(default)]
    pub pool_size: usize,
    /// Rejections by reason.
    #[serde(default)]
    pub rejected: Rejected,
    /// O1…O5 of the chosen set (absent in a plan from another tool).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub observability: Option<Observability>,
    /// Estimated travel time through the poses at full speed, s.
    #[serde(default)]
    pub travel_s: f64,
    /// The accuracy objective's record (`trical plan --objective accuracy`), absent for
    /// an O1 plan.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub accuracy: Option<AccuracyRecord>,
    /// The estimated time the campaign keeps the cell busy, s
    /// ([`crate::cell_time::estimated_cell_time_s`]; absent: not estimated).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cell_time_s: Option<f64>,
    /// The accuracy predicted before measuring (absent: not predicted).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub predicted: Option<PredictedRecord>,
    /// The poses, in execution order.
    pub poses: Vec<PlannedPose>,
}

impl PlanFile {
    /// The file of a plan.
    pub fn new(robot: &str, p: &Plan) -> PlanFile {
        PlanFile {
            robot: robot.into(),
            pool_size: p.pool_size,
            rejected: p.rejected.into(),
            observability: Some(p.observability),
            travel_s: p.travel_s,
            cell_time_s: None,
            predicted: None,
            accuracy: p
                .accuracy
                .map(|(o1_variance, variance, exchanges)| AccuracyRecord {
                    o1_variance,
                    variance,
                    exchanges,
                }),
            poses: p
                .poses
                .iter()
                .map(|(ball, c)| PlannedPose {
                    ball: *ball,
                    probe_deg: c.probe.map(f64::to_degrees),
                    approach_deg: c.approach.map(f64::to_degrees),
                    payload_kg: c.payload_kg,
                })
                .collect(),
        }
    }

    /// This plan with its estimated cell time for `model` on `artifact` with `settings`
    /// (the cell's velocities and centring).
    pub fn with_cell_time(
        mut self,
        model: &trical_core::RobotModel,
        artifact: &trical_core::Artifact,
        settings: &crate::campaign::CampaignSettings,
    ) -> PlanFile {
        self.cell_time_s = Some(crate::cell_time::estimated_cell_time_s(
            &self, model, artifact, settings,
        ));
        self
    }

    /// Pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
    }

    /// Write atomically.
    pub fn write(&self, path: &Path) -> Result<(), IoError> {
        write_atomic(path, self.to_json().as_bytes())
    }

    /// Read and check a plan file.
    pub fn read(path: &Path) -> Result<PlanFile, IoError> {
        let text = read_text(path)?;
        let p: PlanFile = serde_json::from_str(&text).map_err(|e| IoError::Csv {
            path: path.to_path_buf(),
            line: e.line(),
            message: format!("not a plan file: {e}"),
        })?;
        for (k, pose) in p.poses.iter().enumerate() {
            if pose
                .probe_deg
                .iter()
                .chain(&pose.approach_deg)
                .any(|v| !v.is_finite())
            {
                return Err(IoError::Csv {
                    path: path.to_path_buf(),
                    line: 0,
                    message: format!("pose {}: non-finite joint value", k + 1),
                });
            }
        }
        Ok(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plan_from_another_tool_needs_only_its_poses() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("plan.json");
        let q = "[0.0, -90.0, 90.0, 0.0, 30.0, 0.0]";
        std::fs::write(
            &p,
            format!(r#"{{"poses": [{{"ball": 2, "probe_deg": {q}, "approach_deg": {q}}}]}}"#),
        )
        .unwrap();
        let plan = PlanFile::read(&p).unwrap();
        assert_eq!(plan.poses.len(), 1);
        assert_eq!(plan.poses[0].ball, 2);
        assert_eq!(plan.poses[0].probe_deg[4], 30.0);
        assert!(plan.observability.is_none());
        // Written back, it stays a valid plan without invented metadata.
        let again: serde_json::Value = serde_json::from_str(&plan.to_json()).unwrap();
        assert!(again.get("observability").is_none());
        std::fs::write(&p, r#"{"robot": "x"}"#).unwrap();
        let e = PlanFile::read(&p).unwrap_err().to_string();
        assert!(e.contains("plan.json") && e.contains("poses"), "{e}");
    }
}
