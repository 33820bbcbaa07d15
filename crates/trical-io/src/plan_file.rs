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

/// One planned pose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannedPose {
    /// Ball id.
    pub ball: u32,
    /// Joints putting the nominal TCP on the ball centre, degrees.
    pub probe_deg: [f64; 6],
    /// The same orientation backed off along the approach axis, degrees.
    pub approach_deg: [f64; 6],
}

/// The file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanFile {
    /// Robot name.
    pub robot: String,
    /// Candidates in the pool.
    pub pool_size: usize,
    /// Rejections by reason.
    pub rejected: Rejected,
    /// O1…O5 of the chosen set.
    pub observability: Observability,
    /// Estimated travel time through the poses at full speed, s.
    #[serde(default)]
    pub travel_s: f64,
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
            observability: p.observability,
            travel_s: p.travel_s,
            poses: p
                .poses
                .iter()
                .map(|(ball, c)| PlannedPose {
                    ball: *ball,
                    probe_deg: c.probe.map(f64::to_degrees),
                    approach_deg: c.approach.map(f64::to_degrees),
                })
                .collect(),
        }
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
