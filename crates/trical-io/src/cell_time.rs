//! How long a plan keeps the cell busy, before it runs: the simulated cell's time model
//! (`trical_core::sim::physics::motion_time`, the slowest axis at its speed over the
//! program velocity, plus the settle after each motion) applied to the plan's PTPs —
//! travel to each approach pose, in to the probe pose, out again — plus the centring
//! moves a pose takes and the operator's trips to move the artifact between its
//! placements. It is what `trical plan` writes as `cell_time_s` and the simulated
//! campaign's `cell_time_s` checks it (`tests/cell_time.rs`).

use trical_core::sim::physics::{PhysicsOptions, axis_speeds_deg_s, motion_time};
use trical_core::{Artifact, RobotModel};

use crate::campaign::CampaignSettings;
use crate::plan_file::PlanFile;

/// The operator's time to move the artifact to its next placement, s: unclamp, lift
/// onto the next dowel holes, clamp, step clear (an estimate; the thesis moved it once,
/// to remove it for validation, and gives no time).
pub const PLACEMENT_MOVE_S: f64 = 120.0;

/// Centring moves per pose with full centring to 3 µm: measured on the thesis-faithful
/// simulation (`trical demo --thesis`, seeds 1–3: 279, 302, 278 moves for 80 poses).
pub const CENTRING_MOVES_FULL: f64 = 3.6;

/// Centring moves per pose with accept-residual centring (0.2 mm): the same runs with
/// `--protocol trical` (164, 186, 176 for 80 poses).
pub const CENTRING_MOVES_ACCEPT: f64 = 2.2;

/// The estimated robot and operator time of running `plan` with `model`'s axis speeds
/// and `settings`' velocities, s, from the first approach pose; the placements of
/// `artifact` the plan visits each cost [`PLACEMENT_MOVE_S`] after the first.
pub fn estimated_cell_time_s(
    plan: &PlanFile,
    model: &RobotModel,
    artifact: &Artifact,
    settings: &CampaignSettings,
) -> f64 {
    let speeds = axis_speeds_deg_s(model);
    let settle = PhysicsOptions::default().settle_s;
    let t = |a: &[f64; 6], b: &[f64; 6], v: u8| motion_time(&speeds, a, b, v) + settle;
    let moves = if settings.centering.accept_below_mm.is_some() {
        CENTRING_MOVES_ACCEPT
    } else {
        CENTRING_MOVES_FULL
    };
    let (travel, slow) = (settings.travel_vel_percent, settings.probe_vel_percent);
    let mut total = 0.0;
    let mut at = plan.poses.first().map(|p| p.approach_deg);
    let mut placements = Vec::new();
    for p in &plan.poses {
        if let Some(from) = at {
            total += t(&from, &p.approach_deg, travel);
        }
        total += 2.0 * t(&p.approach_deg, &p.probe_deg, slow) + moves * settle;
        at = Some(p.approach_deg);
        let k = Artifact::placement_of(p.ball).0;
        if artifact.placement_count() > 1 && !placements.contains(&k) {
            placements.push(k);
        }
    }
    total + placements.len().saturating_sub(1) as f64 * PLACEMENT_MOVE_S
}
