//! `campaign.json`: what a campaign folder was recorded with — the plan (a hash of its
//! poses), the robot model and the artifact — written atomically when a campaign starts,
//! so that resuming can refuse a folder recorded with another plan or another robot
//! instead of appending rows that belong to a different experiment.
//!
//! The hashes are 64-bit FNV-1a over a fixed byte layout (`docs/formats.md`): stable
//! across runs, platforms and versions, and independent of how the JSON or TOML was
//! formatted (a plan re-saved by another tool with the same numbers has the same hash).

use std::path::Path;

use serde::{Deserialize, Serialize};
use trical_core::{Artifact, RobotModel};

use crate::files::{IoError, read_text, write_atomic};
use crate::plan_file::PlanFile;

/// The identity file's name in a campaign folder.
pub const IDENTITY_FILE: &str = "campaign.json";

/// The current layout of `campaign.json`.
pub const IDENTITY_FORMAT: u32 = 1;

/// What a campaign folder was recorded with.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct CampaignIdentity {
    /// Layout version of this file.
    pub format: u32,
    /// [`plan_hash`] of the plan.
    pub plan_hash: String,
    /// Poses in the plan.
    pub poses: usize,
    /// The robot model's name.
    pub robot: String,
    /// [`robot_hash`] of the robot model.
    pub robot_hash: String,
    /// The artifact's name.
    pub artifact: String,
    /// [`artifact_hash`] of the artifact.
    pub artifact_hash: String,
    /// Which cell the campaign ran on (free text: driver and address, or a file); kept
    /// for the record, not compared.
    #[serde(default)]
    pub cell: String,
    /// When the campaign started, UTC, ISO 8601.
    pub created: String,
}

/// 64-bit FNV-1a: a stable, dependency-free hash for identities (not for security).
#[derive(Debug, Clone, Copy)]
struct Fnv(u64);

impl Fnv {
    fn new() -> Fnv {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    fn bytes(mut self, b: &[u8]) -> Fnv {
        for &x in b {
            self.0 ^= u64::from(x);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
        self
    }
    fn f64s(self, v: &[f64]) -> Fnv {
        v.iter()
            .fold(self, |h, x| h.bytes(&x.to_bits().to_le_bytes()))
    }
    fn hex(self) -> String {
        format!("fnv1a64:{:016x}", self.0)
    }
}

/// The identity of a plan: FNV-1a over each pose's ball id (u32 little-endian), then its
/// six probe joints and six approach joints (f64 bits, little-endian), in plan order.
pub fn plan_hash(plan: &PlanFile) -> String {
    plan.poses
        .iter()
        .fold(Fnv::new(), |h, p| {
            h.bytes(&p.ball.to_le_bytes())
                .f64s(&p.probe_deg)
                .f64s(&p.approach_deg)
        })
        .hex()
}

/// The identity of a robot model: FNV-1a over its canonical TOML.
pub fn robot_hash(model: &RobotModel) -> String {
    Fnv::new().bytes(model.to_toml_string().as_bytes()).hex()
}

/// The identity of an artifact: FNV-1a over each ball's id (u32 LE) and centre (f64 LE),
/// every placement's balls included (without placements, the home balls: the hash of
/// folders recorded before placements existed).
pub fn artifact_hash(artifact: &Artifact) -> String {
    artifact
        .placed_balls()
        .iter()
        .fold(Fnv::new(), |h, b| {
            h.bytes(&b.id.to_le_bytes()).f64s(&b.xyz_mm)
        })
        .hex()
}

impl CampaignIdentity {
    /// The identity of a campaign of `plan` with `model` on `artifact` in `cell`.
    pub fn new(plan: &PlanFile, model: &RobotModel, artifact: &Artifact, cell: &str) -> Self {
        CampaignIdentity {
            format: IDENTITY_FORMAT,
            plan_hash: plan_hash(plan),
            poses: plan.poses.len(),
            robot: model.name.clone(),
            robot_hash: robot_hash(model),
            artifact: artifact.name.clone(),
            artifact_hash: artifact_hash(artifact),
            cell: cell.into(),
            created: crate::campaign_lock::utc_now(),
        }
    }

    /// Read `dir/campaign.json`; `None` if there is none.
    pub fn read(dir: &Path) -> Result<Option<CampaignIdentity>, IoError> {
        let path = dir.join(IDENTITY_FILE);
        if !path.exists() {
            return Ok(None);
        }
        let text = read_text(&path)?;
        serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| IoError::Csv {
                path,
                line: e.line(),
                message: format!("not a campaign identity file: {e}"),
            })
    }

    /// Write `dir/campaign.json` atomically.
    pub fn write(&self, dir: &Path) -> Result<(), IoError> {
        let json = serde_json::to_string_pretty(self).map_err(|e| IoError::Write {
            path: dir.join(IDENTITY_FILE),
            cause: std::io::Error::other(e),
        })?;
        write_atomic(&dir.join(IDENTITY_FILE), format!("{json}\n").as_bytes())
    }

    /// The first difference that makes `now` another campaign than `self` (recorded):
    /// what differs, what was recorded, what this run has.
    pub fn difference(&self, now: &CampaignIdentity) -> Option<(&'static str, String, String)> {
        let plan = |i: &CampaignIdentity| format!("{} poses, {}", i.poses, i.plan_hash);
        let robot = |i: &CampaignIdentity| format!("`{}` ({})", i.robot, i.robot_hash);
        let art = |i: &CampaignIdentity| format!("`{}` ({})", i.artifact, i.artifact_hash);
        if self.plan_hash != now.plan_hash || self.poses != now.poses {
            Some(("plan", plan(self), plan(now)))
        } else if self.robot_hash != now.robot_hash || self.robot != now.robot {
            Some(("robot model", robot(self), robot(now)))
        } else if self.artifact_hash != now.artifact_hash {
            Some(("artifact", art(self), art(now)))
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a64_matches_the_published_test_vectors() {
        // Test vectors of the FNV reference (isthe.com/chongo/tech/comp/fnv).
        assert_eq!(Fnv::new().hex(), "fnv1a64:cbf29ce484222325");
        assert_eq!(Fnv::new().bytes(b"a").hex(), "fnv1a64:af63dc4c8601ec8c");
        assert_eq!(
            Fnv::new().bytes(b"foobar").hex(),
            "fnv1a64:85944171f73967e8"
        );
    }
}
