//! How long a plan keeps the cell busy, before it runs: the simulated cell's time model
//! (`trical_core::sim::physics::motion_time`, the slowest axis at its speed over the
//! program velocity, plus the settle after each motion) applied to the plan's PTPs —
//! travel to each approach pose, in to the probe pose, out again — plus the centring
//! cycles a pose takes (each [`trical_core::sim::physics::CENTRING_CYCLE_S`] beyond its
//! settle: about 30 s a pose with full centring, as the thesis measured) and the
//! operator's trips to move the artifact between its placements and to change the
//! probe's payload. It is what `trical plan` writes as `cell_time_s` and the simulated
//! campaign's clock checks it (`tests/cell_time.rs`); [`plan_within_budget`] plans to a
//! cell-time budget with it.

use trical_core::plan::Plan;
use trical_core::sim::physics::{PhysicsOptions, axis_speeds_deg_s, motion_time};
use trical_core::{Artifact, CoreError, RobotModel};

use crate::campaign::CampaignSettings;
use crate::plan_file::PlanFile;

/// The operator's time to move the artifact to its next placement, s: unclamp, lift
/// onto the next dowel holes, clamp, step clear (an estimate; the thesis moved it once,
/// to remove it for validation, and gives no time).
pub const PLACEMENT_MOVE_S: f64 = 120.0;

/// The operator's time to change the probe's weight disks between two payloads of a
/// plan, s: stop, open the cell, unbolt or bolt the disks on TriCal's bracket (§2.1), step
/// clear (an estimate; the thesis changed them between experiments, not within one).
pub const PAYLOAD_CHANGE_S: f64 = 60.0;

/// The operator's time a plan takes besides the robot's, s: a [`PLACEMENT_MOVE_S`] for
/// each placement of `artifact` the plan visits after the first and a
/// [`PAYLOAD_CHANGE_S`] each time the payload changes from one pose to the next.
pub fn operator_time_s(plan: &PlanFile, artifact: &Artifact) -> f64 {
    let mut placements = Vec::new();
    let (mut changes, mut carrying) = (0usize, None);
    for p in &plan.poses {
        let k = Artifact::placement_of(p.ball).0;
        if artifact.placement_count() > 1 && !placements.contains(&k) {
            placements.push(k);
        }
        if let Some(kg) = p.payload_kg {
            if carrying.is_some_and(|c| c != kg) {
                changes += 1;
            }
            carrying = Some(kg);
        }
    }
    placements.len().saturating_sub(1) as f64 * PLACEMENT_MOVE_S + changes as f64 * PAYLOAD_CHANGE_S
}

/// Centring moves per pose with full centring to 3 µm: measured on the thesis-faithful
/// simulation (`trical demo --thesis`, seeds 1–5: 286, 289, 264, 289, 274 moves for 80
/// poses, 3.50 a pose).
pub const CENTRING_MOVES_FULL: f64 = 3.5;

/// Centring moves per pose with accept-residual centring (0.2 mm): `trical demo --thesis
/// --protocol trical --per-ball 8` (three placements), seeds 1–5: 224, 241, 231, 220, 236
/// moves for 96 poses, 2.40 a pose.
pub const CENTRING_MOVES_ACCEPT: f64 = 2.4;

/// Campaign-to-campaign σ of the centring moves per pose, full centring: the same five
/// runs as [`CENTRING_MOVES_FULL`] (3.58, 3.61, 3.30, 3.61, 3.42 a pose).
pub const CENTRING_MOVES_SD_FULL: f64 = 0.14;

/// Campaign-to-campaign σ of the centring moves per pose, accept-residual centring: the
/// runs of [`CENTRING_MOVES_ACCEPT`] (2.33, 2.51, 2.41, 2.29, 2.46 a pose).
pub const CENTRING_MOVES_SD_ACCEPT: f64 = 0.09;

/// How much longer than [`estimated_cell_time_s`] a campaign of `plan` may run, s: two σ
/// of its centring moves (a run that needs more cycles a pose than the mean), the margin
/// a budget keeps ([`plan_within_budget`]).
pub fn cell_time_margin_s(plan: &PlanFile, settings: &CampaignSettings) -> f64 {
    let physics = PhysicsOptions::default();
    let sd = if settings.centering.accept_below_mm.is_some() {
        CENTRING_MOVES_SD_ACCEPT
    } else {
        CENTRING_MOVES_SD_FULL
    };
    2.0 * sd * plan.poses.len() as f64 * (physics.settle_s + physics.centring_cycle_s)
}

/// The estimated robot and operator time of running `plan` with `model`'s axis speeds
/// and `settings`' velocities, s, from the first approach pose, with the operator's
/// placement moves and payload changes ([`operator_time_s`]).
pub fn estimated_cell_time_s(
    plan: &PlanFile,
    model: &RobotModel,
    artifact: &Artifact,
    settings: &CampaignSettings,
) -> f64 {
    let speeds = axis_speeds_deg_s(model);
    let physics = PhysicsOptions::default();
    let settle = physics.settle_s;
    let cycle = settle + physics.centring_cycle_s;
    let t = |a: &[f64; 6], b: &[f64; 6], v: u8| motion_time(&speeds, a, b, v) + settle;
    let moves = if settings.centering.accept_below_mm.is_some() {
        CENTRING_MOVES_ACCEPT
    } else {
        CENTRING_MOVES_FULL
    };
    let (travel, slow) = (settings.travel_vel_percent, settings.probe_vel_percent);
    let mut total = 0.0;
    let mut at = plan.poses.first().map(|p| p.approach_deg);
    for p in &plan.poses {
        if let Some(from) = at {
            total += t(&from, &p.approach_deg, travel);
        }
        total += 2.0 * t(&p.approach_deg, &p.probe_deg, slow) + moves * cycle;
        at = Some(p.approach_deg);
    }
    total + operator_time_s(plan, artifact)
}

/// The most poses per ball a cell-time budget allows: a user's "40 minutes of the cell"
/// (`trical plan --budget-min`), or trical's protocol held to the thesis protocol's time.
pub const MAX_BUDGET_PER_BALL: usize = 200;

/// A plan that fills `budget_s` of cell time: the most poses per ball (at most
/// [`MAX_BUDGET_PER_BALL`]) whose [`estimated_cell_time_s`] with its
/// [`cell_time_margin_s`] fits it. `plan_with(k)` plans `k` poses per ball (any
/// objective); it is called a few times: at `first_guess` (or the
/// fewest above it the planner accepts: enough equations for the parameters), then at
/// the count that plan's time per pose predicts, then one step at a time until the
/// boundary is found. The plan and its per-ball count; a budget that cannot hold the
/// fewest poses, or that is not a positive finite time, is refused by name.
pub fn plan_within_budget(
    budget_s: f64,
    first_guess: usize,
    model: &RobotModel,
    artifact: &Artifact,
    settings: &CampaignSettings,
    plan_with: &mut dyn FnMut(usize) -> trical_core::Result<Plan>,
) -> trical_core::Result<(Plan, usize)> {
    if !(budget_s.is_finite() && budget_s > 0.0) {
        return Err(CoreError::InvalidOption {
            name: "budget".into(),
            reason: format!(
                "{} min is not a positive, finite cell time",
                budget_s / 60.0
            ),
        });
    }
    let time = |p: &Plan| {
        let file = PlanFile::new(&model.name, p);
        estimated_cell_time_s(&file, model, artifact, settings)
            + cell_time_margin_s(&file, settings)
    };
    // The fewest poses per ball the planner accepts (enough equations for the
    // parameters), from the first guess up.
    let mut min_k = first_guess.clamp(1, MAX_BUDGET_PER_BALL);
    let first = loop {
        match plan_with(min_k) {
            Err(CoreError::TooFewMeasurements { .. }) if min_k < MAX_BUDGET_PER_BALL => {
                min_k += 1;
            }
            other => break other?,
        }
    };
    let t = time(&first);
    let trips = operator_time_s(&PlanFile::new(&model.name, &first), artifact);
    // The time per pose is nearly constant: the first plan's rate gives the count to try.
    let per_pose = (t - trips).max(1e-9) / first.poses.len().max(1) as f64;
    let balls = (first.poses.len() / min_k).max(1);
    let aim = ((budget_s - trips) / (per_pose * balls as f64)).floor();
    // Below `floor` the planner refused (too few equations); 1 if it never did.
    let mut floor = if first_guess < min_k { min_k } else { 1 };
    let mut k = if aim.is_finite() && aim >= 1.0 {
        (aim as usize).clamp(1, MAX_BUDGET_PER_BALL)
    } else {
        1
    }
    .max(floor);
    let mut best: Option<(Plan, usize)> = None;
    let mut over: Option<(usize, f64)> = None;
    let mut cached = Some((min_k, first));
    loop {
        let p = match cached.take() {
            Some((g, p)) if g == k => p,
            _ => match plan_with(k) {
                Err(CoreError::TooFewMeasurements { .. }) => {
                    floor = k + 1;
                    if over.is_some_and(|(o, _)| o <= floor) {
                        break;
                    }
                    k = floor;
                    continue;
                }
                other => other?,
            },
        };
        let t = time(&p);
        if t <= budget_s {
            best = Some((p, k));
            if k >= MAX_BUDGET_PER_BALL || over.is_some_and(|(o, _)| o == k + 1) {
                break;
            }
            k += 1;
        } else {
            over = Some((k, t));
            if best.as_ref().is_some_and(|b| b.1 + 1 == k) || k <= floor {
                break;
            }
            k -= 1;
        }
    }
    best.ok_or_else(|| CoreError::InvalidOption {
        name: "budget".into(),
        reason: format!(
            "{:.1} min of cell time cannot hold the fewest poses that determine the parameters: {} per ball take {:.1} min",
            budget_s / 60.0,
            over.map_or(floor, |o| o.0),
            over.map_or(f64::NAN, |o| o.1) / 60.0
        ),
    })
}

/// `plan_with(per_ball)`, or with a budget (s) the plan [`plan_within_budget`] finds from
/// that first guess: the one way `trical plan`, Python's `plan` and the thesis protocol
/// choose their count.
pub fn plan_per_ball_or_budget(
    budget_s: Option<f64>,
    per_ball: usize,
    model: &RobotModel,
    artifact: &Artifact,
    settings: &CampaignSettings,
    plan_with: &mut dyn FnMut(usize) -> trical_core::Result<Plan>,
) -> trical_core::Result<Plan> {
    match budget_s {
        Some(b) => {
            plan_within_budget(b, per_ball, model, artifact, settings, plan_with).map(|r| r.0)
        }
        None => plan_with(per_ball),
    }
}
