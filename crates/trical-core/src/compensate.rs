//! Compensation: targets for an unmodified controller that land on the desired pose.
//!
//! The controller runs the nominal model. To put the real TCP (the calibrated model) on a
//! desired world pose `T`, solve `q = IK_calibrated(T)` and send the controller the pose
//! `FK_nominal(q)` (the *fake target*): its nominal IK returns `q`, and the real arm at
//! `q` is at `T`.
//!
//! Which calibrated solution (the rule): the reference joints are `reference` if given,
//! else the first solution of the nominal IK of `T` (what the controller would do with
//! the uncompensated target). Among the calibrated solutions with the same configuration
//! flags as the reference, the one nearest the reference (joint-space max norm, after
//! moving each solution to its turn-equivalent nearest the reference) is taken; if no
//! calibrated solution has that configuration, the nearest of all.
//!
//! Joint targets (E6AXIS): what the programmer meant by `q` is the pose `FK_nominal(q)`;
//! the fake joint target is `IK_calibrated(FK_nominal(q))` nearest `q`.
//!
//! Illegal targets stay illegal: a joint target (or the reference joints of a pose
//! target) outside the nominal joint limits is refused with
//! [`CoreError::JointTargetOutsideLimits`], never moved into the limits — A1 = 500° and
//! A1 = 140° reach the same pose, but the controller refuses the first and the arm would
//! take a different path for the second. Pose targets whose every calibrated IK solution
//! is outside the limits are refused by the IK (`OutsideLimits`).
//!
//! The functions ending in `_deg` take and give the numbers of a program (mm and
//! degrees, ZYX = KUKA's A B C), so that front ends (CSV, KRL, Python) only parse and
//! print.

use crate::chain::{Chain, Joints};
use crate::error::{CoreError, Result};
use crate::frame::{Frame, rotation_angle};
use crate::ik::{IkSolution, nearest_turn};
use crate::jacobian::JacobianWorkspace;

/// Slack (rad) of the limit check of joint targets: a value printed at the limit and
/// read back must stay legal.
const LIMIT_SLACK_RAD: f64 = 1e-12;

/// An orientation that changes by less than this (rad) keeps the angles it was given in
/// (A and C are ill conditioned near B = ±90°, so re-deriving them would rewrite them).
const SAME_ORIENTATION_RAD: f64 = 1e-11;

fn max_dist(a: &Joints, b: &Joints) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Refuse a joint target outside the limits of `chain` (the controller's, for a target
/// taught on it): the first joint outside, with its value and limits in degrees.
///
/// Errors: [`CoreError::NotFinite`] for a non-finite value,
/// [`CoreError::JointTargetOutsideLimits`] for the first joint outside.
pub fn check_joint_target(chain: &Chain, q: &Joints) -> Result<()> {
    for (i, (v, lim)) in q.iter().zip(&chain.limits).enumerate() {
        if !v.is_finite() {
            return Err(CoreError::NotFinite {
                what: format!("joint target A{}", i + 1),
                value: *v,
            });
        }
        if *v < lim[0] - LIMIT_SLACK_RAD || *v > lim[1] + LIMIT_SLACK_RAD {
            return Err(CoreError::JointTargetOutsideLimits {
                joint: i + 1,
                value_deg: v.to_degrees(),
                min_deg: lim[0].to_degrees(),
                max_deg: lim[1].to_degrees(),
            });
        }
    }
    Ok(())
}

/// The calibrated IK solution of `desired` chosen by the rule of the module docs.
///
/// Errors: `reference` outside the nominal limits
/// ([`CoreError::JointTargetOutsideLimits`]) and the calibrated IK's (`Unreachable`,
/// `Singular`, `OutsideLimits`, …).
pub fn calibrated_joints(
    calibrated: &Chain,
    nominal: &Chain,
    desired: &Frame,
    reference: Option<&Joints>,
) -> Result<Joints> {
    if let Some(r) = reference {
        check_joint_target(nominal, r)?;
        if let Some(q) = continued_from(calibrated, nominal, desired, r) {
            return Ok(q);
        }
    }
    let sols = calibrated.ik(desired)?;
    let first = sols
        .iter()
        .next()
        .map(|s| s.q)
        .ok_or(CoreError::OutsideLimits { n: 0 })?;
    let reference = match reference {
        Some(r) => Some(*r),
        None => nominal
            .ik(desired)
            .ok()
            .and_then(|s| s.iter().next().map(|s| s.q)),
    };
    let Some(r) = reference else {
        // The nominal model cannot reach it but the calibrated one can: its first solution.
        return Ok(first);
    };
    let config = nominal.configuration(&r).ok();
    let pick = |cands: &mut dyn Iterator<Item = &IkSolution>| -> Option<Joints> {
        cands
            .map(|s| nearest_turn(calibrated, &s.q, &r))
            .min_by(|a, b| max_dist(a, &r).total_cmp(&max_dist(b, &r)))
    };
    let same = pick(&mut sols.iter().filter(|s| Some(s.config) == config));
    Ok(same.or_else(|| pick(&mut sols.iter())).unwrap_or(first))
}

/// The calibrated joints reached by damped Newton from the reference joints `r`, when
/// they stay inside the limits and in `r`'s arm configuration (where `r` has one).
///
/// Why first: the solution continued from the joints the program already holds is the
/// one the robot would have taken. The analytic branches are ambiguous at a singular
/// wrist (A5 = 0, the home posture of `config_globals.dat`), where picking among them
/// moved a home posture compensated with identical models to another arm configuration.
fn continued_from(
    calibrated: &Chain,
    nominal: &Chain,
    desired: &Frame,
    r: &Joints,
) -> Option<Joints> {
    let mut jw = JacobianWorkspace::new();
    let q = calibrated.ik_numeric(desired, r, &mut jw).ok()?;
    if !calibrated.within_limits(&q) {
        return None;
    }
    match (nominal.configuration(r), calibrated.configuration(&q)) {
        (Ok(a), Ok(b)) if a != b => None,
        _ => Some(q),
    }
}

/// The fake world pose of a desired world TCP pose, and the calibrated joints it
/// reaches: `(FK_nominal(q), q)` with `q` = [`calibrated_joints`].
///
/// Errors: `reference` outside the limits, and the calibrated IK's (`Unreachable`,
/// `Singular`, `OutsideLimits`, …).
pub fn fake_target(
    calibrated: &Chain,
    nominal: &Chain,
    desired: &Frame,
    reference: Option<&Joints>,
) -> Result<(Frame, Joints)> {
    let q = calibrated_joints(calibrated, nominal, desired, reference)?;
    Ok((nominal.tcp(&q), q))
}

/// The fake joint target of a joint target `q` (rad): `IK_calibrated(FK_nominal(q))`
/// nearest `q`, and the desired world pose `FK_nominal(q)`.
///
/// Errors: `q` outside the nominal limits ([`CoreError::JointTargetOutsideLimits`]: the
/// controller would refuse it, so compensation must not make it legal), and the
/// calibrated IK's.
pub fn fake_joints(calibrated: &Chain, nominal: &Chain, q: &Joints) -> Result<(Joints, Frame)> {
    check_joint_target(nominal, q)?;
    let desired = nominal.tcp(q);
    let qc = calibrated_joints(calibrated, nominal, &desired, Some(q))?;
    Ok((qc, desired))
}

/// What the six numbers of a pose target are measured from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PoseFrame {
    /// The world frame (CSV targets, Python).
    World,
    /// The robot base F0 of the nominal model (KRL literals with `$BASE` = F0).
    NominalBase,
}

/// A compensated pose target, in the numbers of a program.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FakePose {
    /// The fake target: X Y Z (mm), A B C (degrees, ZYX), in the frame it was given in.
    pub pose: [f64; 6],
    /// The calibrated joints that reach the desired pose, degrees.
    pub q_deg: [f64; 6],
}

/// The frame of six program numbers `[x, y, z, a, b, c]` (mm, ZYX degrees) measured
/// from `frame`, in the world.
pub fn pose_of_deg(nominal: &Chain, v: &[f64; 6], frame: PoseFrame) -> Frame {
    let local = Frame::from_xyz_zyx([v[0], v[1], v[2]], [v[3], v[4], v[5]].map(f64::to_radians));
    match frame {
        PoseFrame::World => local,
        PoseFrame::NominalBase => nominal.base * local,
    }
}

/// The fake target of a pose target given as program numbers (mm, ZYX degrees, measured
/// from `frame`), with optional reference joints (degrees). An orientation the
/// compensation leaves unchanged keeps the angles it was given in.
///
/// Errors: as [`fake_target`].
pub fn fake_pose_deg(
    calibrated: &Chain,
    nominal: &Chain,
    target: &[f64; 6],
    frame: PoseFrame,
    reference_deg: Option<&[f64; 6]>,
) -> Result<FakePose> {
    let desired = pose_of_deg(nominal, target, frame);
    let reference = reference_deg.map(|r| r.map(f64::to_radians));
    let (fake, q) = fake_target(calibrated, nominal, &desired, reference.as_ref())?;
    let (fake_local, desired_local) = match frame {
        PoseFrame::World => (fake, desired),
        PoseFrame::NominalBase => {
            let inv = nominal.base.inverse();
            (inv * fake, inv * desired)
        }
    };
    let unchanged = rotation_angle(&(fake_local.r.transpose() * desired_local.r));
    let abc = if unchanged < SAME_ORIENTATION_RAD {
        [target[3], target[4], target[5]]
    } else {
        fake_local.zyx().map(f64::to_degrees)
    };
    let p = fake_local.p;
    Ok(FakePose {
        pose: [p[0], p[1], p[2], abc[0], abc[1], abc[2]],
        q_deg: q.map(f64::to_degrees),
    })
}

/// The fake joint target (degrees) of a joint target A1..A6 (degrees): [`fake_joints`]
/// in a program's units.
///
/// Errors: as [`fake_joints`].
pub fn fake_joints_deg(calibrated: &Chain, nominal: &Chain, a_deg: &[f64; 6]) -> Result<[f64; 6]> {
    let (q, _) = fake_joints(calibrated, nominal, &a_deg.map(f64::to_radians))?;
    Ok(q.map(f64::to_degrees))
}
