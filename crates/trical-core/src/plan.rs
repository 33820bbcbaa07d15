//! Probe-pose planning (thesis §4.1, §4.4): a pool of safe, reachable TriCal poses at every
//! ball, DETMAX on O1, and an execution order with short travel.
//!
//! Probe orientation. The three indicators sit on the +x, +y and +z sides of the TCP frame
//! (their readings are the ball centre's TCP coordinates), so the ball's stem must leave
//! through the open octant (−x, −y, −z). The TCP frame's diagonal u = (1,1,1)/√3 is the
//! approach axis: a pose is an approach direction `a` (the world direction of u, over the
//! free, upper side of the ball) and a spin about it. The stem (straight down from the
//! ball) is clear when every TCP-frame component of its direction is below
//! −sin(`stem_margin_deg`); otherwise the pose is rejected as `contact`.
//!
//! Rejections (counted per reason, `docs/formats.md`): `joint_limits` (no IK solution
//! `limit_margin_deg` inside the limits), `singular` (|sin θ5| < sin `wrist_min_deg`, the
//! elbow within `elbow_min_deg` of stretched or folded, or the wrist centre within
//! `shoulder_min_mm` of axis 1; the last two at the approach pose too), `collision`
//! (probe or approach pose hits the cell or the robot itself), `contact` (stem not clear
//! of the probe), `unreachable` (no IK at all).

use nalgebra::{Matrix3, Vector3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

use crate::artifact::Artifact;
use crate::chain::{Chain, Joints, Workspace};
use crate::collision::{CollisionModel, CollisionWorkspace};
use crate::detmax::{self, DetmaxOptions, Pool};
use crate::error::{CoreError, Result};
use crate::frame::Frame;
use crate::jacobian::JacobianWorkspace;
use crate::model::RobotModel;
use crate::observability::Observability;
use crate::params::ParamId;

/// Options of the pool and the plan.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanOptions {
    /// Orientation samples in all (spread over the balls); each gives up to 8 IK branches.
    pub pool_orientations: usize,
    /// Largest angle of the approach axis from straight up, degrees.
    pub cone_deg: f64,
    /// Poses per ball.
    pub per_ball: usize,
    /// Joint-limit margin, degrees.
    pub limit_margin_deg: f64,
    /// Wrist singularity threshold: |θ5| (mod 180°) at least this, degrees.
    pub wrist_min_deg: f64,
    /// Elbow singularity threshold, degrees from stretched/folded.
    pub elbow_min_deg: f64,
    /// Shoulder singularity threshold: wrist centre at least this far from axis 1, mm.
    pub shoulder_min_mm: f64,
    /// The stem must be at least this far (degrees) inside the open octant.
    pub stem_margin_deg: f64,
    /// Approach poses are backed off this far along the approach axis, mm.
    pub approach_clearance_mm: f64,
    /// DETMAX options (starts, seed).
    pub detmax: DetmaxOptions,
    /// Payloads the poses may be measured with, kg (the probe with or without its weight
    /// disks; at most [`MAX_PAYLOADS`]): every candidate enters the pool once per payload,
    /// its compliance columns under that payload's torques, so DETMAX chooses poses and
    /// payloads together. Empty: the model's payload alone.
    pub payloads_kg: Vec<f64>,
}

/// The most payloads a plan may use.
pub const MAX_PAYLOADS: usize = 4;

impl PlanOptions {
    /// Refuse, by field, what no plan can be made with: counts of 0 or beyond the pool's
    /// bound, a clearance that is not a finite distance ≥ 0, more than [`MAX_PAYLOADS`]
    /// payloads, a repeated one or one that is not a finite mass. [`plan`] calls it
    /// first, so every front end refuses the same values before any work.
    pub fn validate(&self) -> Result<()> {
        check_counts(&[
            ("per_ball", self.per_ball),
            ("pool_orientations", self.pool_orientations),
            ("starts", self.detmax.starts),
        ])?;
        if !(self.approach_clearance_mm.is_finite() && self.approach_clearance_mm >= 0.0) {
            return Err(CoreError::InvalidOption {
                name: "approach_clearance_mm".into(),
                reason: format!(
                    "{} is not a finite distance ≥ 0 in mm",
                    self.approach_clearance_mm
                ),
            });
        }
        let bad = |reason: String| CoreError::InvalidOption {
            name: "payloads".into(),
            reason,
        };
        let p = &self.payloads_kg;
        if p.len() > MAX_PAYLOADS {
            return Err(bad(format!("{} payloads; at most {MAX_PAYLOADS}", p.len())));
        }
        for (i, kg) in p.iter().enumerate() {
            if !(kg.is_finite() && (0.0..=crate::model::MAX_MASS_KG).contains(kg)) {
                return Err(bad(format!("{kg} kg is not a mass in [0, 1e5] kg")));
            }
            if p[..i].contains(kg) {
                return Err(bad(format!("{kg} kg is given twice")));
            }
        }
        Ok(())
    }
}

impl Default for PlanOptions {
    fn default() -> Self {
        Self {
            pool_orientations: 2000,
            cone_deg: 40.0,
            per_ball: 20,
            limit_margin_deg: 5.0,
            wrist_min_deg: 10.0,
            elbow_min_deg: 10.0,
            shoulder_min_mm: 100.0,
            stem_margin_deg: 10.0,
            approach_clearance_mm: 30.0,
            detmax: DetmaxOptions::default(),
            payloads_kg: Vec::new(),
        }
    }
}

/// Why pool candidates were dropped.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Rejections {
    /// Outside the joint limits (with margin).
    pub joint_limits: usize,
    /// Hits the cell or the robot itself.
    pub collision: usize,
    /// Too close to a singularity.
    pub singular: usize,
    /// Stem not clear of the probe.
    pub contact: usize,
    /// No IK solution at all.
    pub unreachable: usize,
}

/// One candidate probe pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    /// Index of the ball in the artifact.
    pub ball_index: usize,
    /// Joints putting the nominal TCP on the ball centre, rad.
    pub probe: Joints,
    /// The same orientation backed off along the approach axis, rad.
    pub approach: Joints,
    /// The payload it is measured with, kg (None: the model's).
    pub payload_kg: Option<f64>,
}

/// A plan: the chosen poses in execution order.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Candidates kept in the pool.
    pub pool_size: usize,
    /// Why the others were dropped.
    pub rejected: Rejections,
    /// O1…O5 of the chosen set.
    pub observability: Observability,
    /// The chosen poses, in execution order: (ball id, candidate).
    pub poses: Vec<(u32, Candidate)>,
    /// Estimated travel time between consecutive poses at full axis speed, s.
    pub travel_s: f64,
    /// With the accuracy objective ([`plan_for_accuracy`]): the mean predicted position
    /// variance over the validation poses per unit σ² (trace(W M⁻¹), mm² per mm²) of the
    /// O1 selection and of the plan, and the exchanges between them.
    pub accuracy: Option<(f64, f64, usize)>,
}

/// The rotation with TCP-frame diagonal (1,1,1)/√3 along world `a`, spun by `spin` about it.
pub fn probe_rotation(a: &Vector3<f64>, spin: f64) -> Matrix3<f64> {
    let a = a.normalize();
    let helper = if a.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let b1 = (helper - a * helper.dot(&a)).normalize();
    let b2 = a.cross(&b1);
    let (s, c) = spin.sin_cos();
    let c1 = b1 * c + b2 * s;
    let c2 = a.cross(&c1);
    let world = Matrix3::from_columns(&[c1, c2, a]);
    let e1 = Vector3::new(1.0, -1.0, 0.0) / 2f64.sqrt();
    let e2 = Vector3::new(1.0, 1.0, -2.0) / 6f64.sqrt();
    let e3 = Vector3::new(1.0, 1.0, 1.0) / 3f64.sqrt();
    world * Matrix3::from_columns(&[e1, e2, e3]).transpose()
}

/// Whether the stem (straight down from the ball) leaves through the open octant of a
/// probe with rotation `r`, `margin` rad inside it.
pub fn stem_clear(r: &Matrix3<f64>, margin: f64) -> bool {
    let d = r.transpose() * Vector3::new(0.0, 0.0, -1.0);
    d.iter().all(|c| *c < -margin.sin())
}

fn singular(chain: &Chain, q: &Joints, ws: &mut Workspace, o: &PlanOptions) -> bool {
    let th5 = chain.links[4].joint_angle(q[4]);
    th5.sin().abs() < o.wrist_min_deg.to_radians().sin() || arm_singular(chain, q, ws, o)
}

/// The arm's own singularities (elbow stretched or folded, wrist centre on axis 1): where
/// the TCP cannot move in some direction, however the wrist turns.
fn arm_singular(chain: &Chain, q: &Joints, ws: &mut Workspace, o: &PlanOptions) -> bool {
    chain.fk(q, ws);
    let f = &ws.frames;
    // Elbow: angle between upper arm (joint 2 → joint 3) and forearm (joint 3 → wrist
    // centre), both seen along axis 3 — an offset along the axis (a UR's forearm is 133 mm
    // to the side of its upper arm, which alone makes an 18° angle) does not keep the arm
    // away from stretched, where the elbow-up and elbow-down solutions meet.
    let z3 = f[3].r.column(2).into_owned();
    let in_plane = |w: Vector3<f64>| (w - z3 * w.dot(&z3)).normalize();
    let u = in_plane(f[3].p - f[2].p);
    let v = in_plane(f[4].p - f[3].p);
    if u.cross(&v).norm() < o.elbow_min_deg.to_radians().sin() {
        return true;
    }
    // Shoulder: the wrist centre's distance from axis 1 in the arm's plane, i.e. along
    // z1 × z2 — the lateral offset along axis 2 (a UR's shoulder offset) does not keep
    // the arm away from the singularity, where the front and back solutions meet.
    let z1 = f[1].r.column(2).into_owned();
    let n = z1.cross(&f[2].r.column(2));
    let w = f[4].p - f[1].p;
    if n.norm() < 1e-9 {
        return (w - z1 * w.dot(&z1)).norm() < o.shoulder_min_mm;
    }
    w.dot(&n).abs() / n.norm() < o.shoulder_min_mm
}

fn inside(chain: &Chain, q: &Joints, margin: f64) -> bool {
    q.iter()
        .zip(&chain.limits)
        .all(|(v, l)| *v >= l[0] + margin && *v <= l[1] - margin)
}

/// The largest pool of probe orientations (over all balls) and the largest quota of poses
/// per ball a plan takes: larger values are refused before anything is allocated.
pub const MAX_POOL: usize = 1_000_000;

/// Refuse counts that cannot be planned: zero, or beyond [`MAX_POOL`].
fn check_counts(counts: &[(&str, usize)]) -> Result<()> {
    for &(name, v) in counts {
        if v == 0 || v > MAX_POOL {
            return Err(CoreError::InvalidOption {
                name: name.into(),
                reason: format!("{v} is not a count from 1 to {MAX_POOL}"),
            });
        }
    }
    Ok(())
}

/// The pool of candidate probe poses of `model` (nominal) at every ball.
pub fn generate_pool(
    model: &RobotModel,
    artifact: &Artifact,
    cell: &CollisionModel,
    o: &PlanOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<(Vec<Candidate>, Rejections)> {
    cell.validate()?;
    check_counts(&[("pool_orientations", o.pool_orientations)])?;
    let chain = Chain::new(model);
    let mut rng = StdRng::seed_from_u64(o.detmax.seed ^ 0x9e37_79b9_7f4a_7c15);
    let mut ws = Workspace::new();
    let mut cws = CollisionWorkspace::default();
    let mut jw = JacobianWorkspace::new();
    let mut rej = Rejections::default();
    let mut out = Vec::new();
    let margin = o.limit_margin_deg.to_radians();
    // The pool size is per ball of the artifact; each placement adds its own.
    let per_ball = o.pool_orientations.div_ceil(artifact.balls.len().max(1));
    let balls = artifact.placed_balls();
    let total = per_ball * balls.len();
    // Only one placement stands on the table at a time: each ball's poses are checked
    // against the artifact where that ball's placement puts it.
    let cells = cell.per_placement(artifact);
    for (bi, ball) in balls.iter().enumerate() {
        let cell = &cells[Artifact::placement_of(ball.id).0.min(cells.len() - 1)];
        let centre = Vector3::from(ball.xyz_mm);
        for k in 0..per_ball {
            if k % 64 == 0 {
                progress(bi * per_ball + k, total);
            }
            // Uniform over the spherical cap around up; uniform spin.
            let cz = 1.0 - rng.random_range(0.0..=1.0) * (1.0 - o.cone_deg.to_radians().cos());
            let sz = (1.0 - cz * cz).max(0.0).sqrt();
            let phi = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
            let a = Vector3::new(sz * phi.cos(), sz * phi.sin(), cz);
            let spin = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
            let r = probe_rotation(&a, spin);
            if !stem_clear(&r, o.stem_margin_deg.to_radians()) {
                rej.contact += 1;
                continue;
            }
            let target = Frame::new(r, centre);
            let approach_target = Frame::new(r, centre + a * o.approach_clearance_mm);
            let sols = match chain.ik(&target) {
                Ok(s) => s,
                Err(CoreError::OutsideLimits { .. }) => {
                    rej.joint_limits += 1;
                    continue;
                }
                Err(CoreError::Singular { .. }) => {
                    rej.singular += 1;
                    continue;
                }
                Err(_) => {
                    rej.unreachable += 1;
                    continue;
                }
            };
            for s in sols.iter() {
                if !inside(&chain, &s.q, margin) {
                    rej.joint_limits += 1;
                    continue;
                }
                if singular(&chain, &s.q, &mut ws, o) {
                    rej.singular += 1;
                    continue;
                }
                chain.fk(&s.q, &mut ws);
                if cell.check(&ws.frames, &mut cws).is_some() {
                    rej.collision += 1;
                    continue;
                }
                // The approach pose: same branch, found by Newton from the probe pose.
                let Ok(app) = chain.ik_numeric(&approach_target, &s.q, &mut jw) else {
                    rej.unreachable += 1;
                    continue;
                };
                if !inside(&chain, &app, margin) {
                    rej.joint_limits += 1;
                    continue;
                }
                // The approach pose is the first target the robot is sent to, and the
                // campaign may aim it by the measured model error: near an arm
                // singularity (an elbow almost stretched) that small shift is out of
                // reach. (Near the wrist's, the wrist still follows.)
                if arm_singular(&chain, &app, &mut ws, o) {
                    rej.singular += 1;
                    continue;
                }
                chain.fk(&app, &mut ws);
                if cell.check(&ws.frames, &mut cws).is_some() {
                    rej.collision += 1;
                    continue;
                }
                out.push(Candidate {
                    ball_index: bi,
                    probe: s.q,
                    approach: app,
                    payload_kg: None,
                });
            }
        }
    }
    progress(total, total);
    Ok((out, rej))
}

/// The scaled identification blocks of pool candidates: 3×m per pose (r = 0 at the
/// nominal model), each column divided by its RMS over the pool.
pub fn pool_blocks(
    model: &RobotModel,
    cands: &[Candidate],
    params: &[ParamId],
    groups: usize,
) -> Pool {
    pool_blocks_scaled(model, cands, params, groups).0
}

/// The TCP point Jacobians (3×m, row-major, one block per pose) of `model` at joints
/// `qs` for `params`, column k divided by `scale[k]`: validation poses in a pool's
/// scaling ([`pool_blocks_scaled`]).
pub fn scaled_blocks(
    model: &RobotModel,
    qs: &[Joints],
    params: &[ParamId],
    scale: &[f64],
) -> Vec<f64> {
    let chain = Chain::new(model);
    let m = params.len();
    let mut jw = JacobianWorkspace::new();
    let mut cols = vec![[0.0; 3]; m];
    let mut out = vec![0.0; 3 * m * qs.len()];
    for (i, q) in qs.iter().enumerate() {
        chain.point_jacobian(q, &Vector3::zeros(), params, &mut jw, &mut cols);
        for r in 0..3 {
            for k in 0..m {
                out[3 * m * i + r * m + k] = cols[k][r] / scale[k];
            }
        }
    }
    out
}

/// [`pool_blocks`] and the column scale it divided by.
pub fn pool_blocks_scaled(
    model: &RobotModel,
    cands: &[Candidate],
    params: &[ParamId],
    groups: usize,
) -> (Pool, Vec<f64>) {
    let m = params.len();
    let mut blocks = vec![0.0; 3 * m * cands.len()];
    // Each payload's candidates through the model under that payload's torques.
    let mut payloads: Vec<Option<f64>> = Vec::new();
    for c in cands {
        if !payloads.contains(&c.payload_kg) {
            payloads.push(c.payload_kg);
        }
    }
    for payload in payloads {
        let mut under = model.clone();
        if let Some(kg) = payload {
            under.payload.mass_kg = kg;
        }
        let idx: Vec<usize> = (0..cands.len())
            .filter(|&i| cands[i].payload_kg == payload)
            .collect();
        let probes: Vec<Joints> = idx.iter().map(|&i| cands[i].probe).collect();
        let b = scaled_blocks(&under, &probes, params, &vec![1.0; m]);
        for (j, &i) in idx.iter().enumerate() {
            blocks[3 * m * i..3 * m * (i + 1)].copy_from_slice(&b[3 * m * j..3 * m * (j + 1)]);
        }
    }
    // Column RMS over the pool (per pose).
    let n = cands.len().max(1) as f64;
    let mut scale = vec![0.0; m];
    for i in 0..cands.len() {
        for r in 0..3 {
            for k in 0..m {
                scale[k] += blocks[3 * m * i + r * m + k].powi(2);
            }
        }
    }
    for s in &mut scale {
        *s = (*s / n).sqrt();
        if s.is_nan() || *s <= 0.0 {
            *s = 1.0;
        }
    }
    for i in 0..cands.len() {
        for r in 0..3 {
            for k in 0..m {
                blocks[3 * m * i + r * m + k] /= scale[k];
            }
        }
    }
    let pool = Pool {
        m,
        group: cands.iter().map(|c| c.ball_index.min(groups)).collect(),
        blocks,
    };
    (pool, scale)
}

/// Observability of pool poses `sel` (SVD of the stacked scaled blocks).
pub fn observability_of(pool: &Pool, sel: &[usize]) -> Result<Observability> {
    let m = pool.m;
    let rows = 3 * sel.len();
    let mut col_major = vec![0.0; rows * m];
    for (k, &i) in sel.iter().enumerate() {
        for r in 0..3 {
            for c in 0..m {
                col_major[c * rows + 3 * k + r] = pool.blocks[3 * m * i + r * m + c];
            }
        }
    }
    let a = faer::MatRef::from_column_major_slice(&col_major, rows, m);
    let mut s = a.singular_values().map_err(|e| CoreError::Numerical {
        what: format!("SVD ({e:?})"),
    })?;
    // Fewer equations than parameters: the missing singular values are zeros.
    s.resize(m, 0.0);
    Ok(Observability::from_singular_values(&s, sel.len()))
}

/// Travel time (s) between two joint sets at full axis speed (the slowest axis decides).
fn travel(a: &Joints, b: &Joints, speed: &[f64; 6]) -> f64 {
    (0..6)
        .map(|k| (a[k] - b[k]).abs() / speed[k])
        .fold(0.0, f64::max)
}

/// Order poses for short travel: nearest neighbour from the first, then 2-opt.
pub fn order_for_travel(poses: &[Joints], speed: &[f64; 6]) -> (Vec<usize>, f64) {
    let n = poses.len();
    if n == 0 {
        return (Vec::new(), 0.0);
    }
    let d = |i: usize, j: usize| travel(&poses[i], &poses[j], speed);
    let mut order = vec![0usize];
    let mut used = vec![false; n];
    used[0] = true;
    for _ in 1..n {
        let last = *order.last().unwrap_or(&0);
        let next = (0..n)
            .filter(|&j| !used[j])
            .min_by(|&a, &b| d(last, a).total_cmp(&d(last, b)));
        if let Some(j) = next {
            used[j] = true;
            order.push(j);
        }
    }
    // 2-opt on the open path.
    let mut improved = true;
    let mut passes = 0;
    while improved && passes < 50 {
        improved = false;
        passes += 1;
        for i in 0..n.saturating_sub(2) {
            for k in i + 2..n {
                let (a, b) = (order[i], order[i + 1]);
                let c = order[k];
                let before = d(a, b) + if k + 1 < n { d(c, order[k + 1]) } else { 0.0 };
                let after = d(a, c) + if k + 1 < n { d(b, order[k + 1]) } else { 0.0 };
                if after + 1e-12 < before {
                    order[i + 1..=k].reverse();
                    improved = true;
                }
            }
        }
    }
    let total = order.windows(2).map(|w| d(w[0], w[1])).sum();
    (order, total)
}

/// Plan `per_ball` poses at every ball: pool, DETMAX on O1, travel order.
pub fn plan(
    model: &RobotModel,
    artifact: &Artifact,
    cell: &CollisionModel,
    o: &PlanOptions,
    progress: &mut dyn FnMut(&str, usize, usize),
) -> Result<Plan> {
    plan_for(model, artifact, cell, o, None, progress)
}

/// What a plan optimises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Objective {
    /// O1 (D-optimality, the thesis'): DETMAX on the determinant of the information.
    #[default]
    O1,
    /// After O1, the mean predicted position variance over validation poses
    /// ([`plan_for_accuracy`]).
    Accuracy,
}

impl Objective {
    /// `o1` or `accuracy` (as the CLI and Python name it); anything else is refused.
    pub fn parse(name: &str) -> Result<Objective> {
        match name.trim() {
            "o1" | "O1" => Ok(Objective::O1),
            "accuracy" => Ok(Objective::Accuracy),
            other => Err(CoreError::InvalidOption {
                name: "objective".into(),
                reason: format!("{other:?} is not o1 or accuracy"),
            }),
        }
    }
}

/// Plan with `objective`: [`plan`] for O1 (the validation poses are not used), else
/// [`plan_for_accuracy`] over `validation` (required).
pub fn plan_with_objective(
    model: &RobotModel,
    artifact: &Artifact,
    cell: &CollisionModel,
    o: &PlanOptions,
    objective: Objective,
    validation: Option<&[Joints]>,
    progress: &mut dyn FnMut(&str, usize, usize),
) -> Result<Plan> {
    match objective {
        Objective::O1 => plan(model, artifact, cell, o, progress),
        Objective::Accuracy => plan_for_accuracy(
            model,
            artifact,
            cell,
            o,
            validation.unwrap_or(&[]),
            progress,
        ),
    }
}

/// Plan for accuracy where the user works: [`plan`]'s O1 selection, then exchanged to
/// minimise the mean predicted position variance over the validation joints
/// `validation` (rad; `crate::accuracy`). The plan stays full rank: the exchange starts
/// from the O1 selection and never lets the information matrix lose rank.
pub fn plan_for_accuracy(
    model: &RobotModel,
    artifact: &Artifact,
    cell: &CollisionModel,
    o: &PlanOptions,
    validation: &[Joints],
    progress: &mut dyn FnMut(&str, usize, usize),
) -> Result<Plan> {
    if validation.is_empty() {
        return Err(CoreError::InvalidOption {
            name: "objective".into(),
            reason: "the accuracy objective needs the validation poses it plans for".into(),
        });
    }
    plan_for(model, artifact, cell, o, Some(validation), progress)
}

fn plan_for(
    model: &RobotModel,
    artifact: &Artifact,
    cell: &CollisionModel,
    o: &PlanOptions,
    validation: Option<&[Joints]>,
    progress: &mut dyn FnMut(&str, usize, usize),
) -> Result<Plan> {
    o.validate()?;
    let (cands, rejected) =
        generate_pool(model, artifact, cell, o, &mut |d, t| progress("pool", d, t))?;
    let params = model.identified_parameters();
    let balls = artifact.placed_balls();
    let groups = balls.len();
    let cands = with_payloads(cands, &o.payloads_kg);
    let (pool, scale) = pool_blocks_scaled(model, &cands, &params, groups);
    let quota = vec![o.per_ball; groups];
    let mut sel = detmax::detmax(&pool, &quota, &o.detmax, &mut |d, t| {
        progress("detmax", d, t)
    })?;
    let accuracy = match validation {
        Some(qs) => {
            let w = crate::accuracy::variance_weights(
                &scaled_blocks(model, qs, &params, &scale),
                params.len(),
            )?;
            let a = crate::accuracy::improve(&pool, &sel.poses, &w, o.detmax.max_exchanges)?;
            sel.poses = a.poses;
            Some((a.start_variance, a.variance, a.exchanges))
        }
        None => None,
    };
    let observability = observability_of(&pool, &sel.poses)?;
    let speed: [f64; 6] = std::array::from_fn(|k| {
        model.joints[k]
            .max_speed_deg_s
            .unwrap_or(180.0)
            .to_radians()
    });
    // Travel order within each placement and payload, those in turn: the operator moves
    // the artifact once per placement and changes the payload once per payload in it,
    // the payloads in reverse order at every other placement (the last one stays on).
    let placement = |i: usize| Artifact::placement_of(balls[cands[i].ball_index].id).0;
    let setups: Vec<Option<f64>> = if o.payloads_kg.is_empty() {
        vec![None]
    } else {
        o.payloads_kg.iter().map(|p| Some(*p)).collect()
    };
    let mut poses = Vec::with_capacity(sel.poses.len());
    let mut travel_s = 0.0;
    let order = |k: usize| -> Vec<Option<f64>> {
        let mut s = setups.clone();
        if k % 2 == 1 {
            s.reverse();
        }
        s
    };
    for (k, payload) in
        (0..artifact.placement_count()).flat_map(|k| order(k).into_iter().map(move |p| (k, p)))
    {
        let here: Vec<usize> = sel
            .poses
            .iter()
            .copied()
            .filter(|&i| placement(i) == k && cands[i].payload_kg == payload)
            .collect();
        if here.is_empty() {
            continue;
        }
        let probes: Vec<Joints> = here.iter().map(|&i| cands[i].probe).collect();
        let (order, t) = order_for_travel(&probes, &speed);
        travel_s += t;
        poses.extend(order.iter().map(|&j| {
            let c = cands[here[j]];
            (balls[c.ball_index].id, c)
        }));
    }
    Ok(Plan {
        pool_size: cands.len(),
        rejected,
        observability,
        poses,
        travel_s,
        accuracy,
    })
}

/// O1…O5 of the identification Jacobian at joint sets `qs` (rad; the TCP point, r = 0, on
/// `model`) for `params`, columns scaled by their RMS over these poses.
pub fn observability_at(
    model: &RobotModel,
    qs: &[Joints],
    params: &[ParamId],
) -> Result<Observability> {
    if qs.is_empty() || params.is_empty() {
        return Err(CoreError::InvalidOption {
            name: "poses".into(),
            reason: "observability needs at least one pose and one parameter".into(),
        });
    }
    let pool = point_pool(model, qs, params);
    let sel: Vec<usize> = (0..qs.len()).collect();
    observability_of(&pool, &sel)
}

/// `cands` once per payload of `payloads_kg` (unchanged when it is empty; checked by
/// [`PlanOptions::validate`]).
fn with_payloads(cands: Vec<Candidate>, payloads_kg: &[f64]) -> Vec<Candidate> {
    if payloads_kg.is_empty() {
        return cands;
    }
    payloads_kg
        .iter()
        .flat_map(|p| {
            cands.iter().map(move |c| Candidate {
                payload_kg: Some(*p),
                ..*c
            })
        })
        .collect()
}

/// The scaled blocks ([`pool_blocks`]) of the TCP point at joint sets `qs` (rad), one
/// group: a tracker's poses, or any set judged on O1 without balls.
pub fn point_pool(model: &RobotModel, qs: &[Joints], params: &[ParamId]) -> Pool {
    let cands: Vec<Candidate> = qs
        .iter()
        .map(|q| Candidate {
            ball_index: 0,
            probe: *q,
            approach: *q,
            payload_kg: None,
        })
        .collect();
    pool_blocks(model, &cands, params, 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A UR's elbow is stretched at q3 = 0 (its URDF's zero pose: upper arm and forearm
    /// in line), but its forearm sits 133 mm along the joint axes beside the upper arm:
    /// the elbow check sees the arm along axis 3, so a pose 2° from stretched is singular
    /// and one 30° from it is not (the wrist bent 60°, the wrist centre far from axis 1).
    #[test]
    fn a_ur_elbow_near_stretched_is_singular_despite_its_lateral_offset() {
        let m = RobotModel::from_toml_str(include_str!("../../../data/robots/ur5e.toml")).unwrap();
        let chain = Chain::new(&m);
        let mut ws = Workspace::new();
        let o = PlanOptions::default();
        let q = |q3: f64| [0.0, -30.0, q3, -60.0, 60.0, 0.0].map(f64::to_radians);
        for q3 in [2.0, -2.0, 9.0] {
            assert!(singular(&chain, &q(q3), &mut ws, &o), "q3 = {q3}°");
        }
        for q3 in [30.0, -30.0, 11.0] {
            assert!(!singular(&chain, &q(q3), &mut ws, &o), "q3 = {q3}°");
        }
    }
}
