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

use crate::chain::{Chain, Joints};
use crate::error::Result;
use crate::frame::Frame;
use crate::ik::{IkSolution, nearest_turn};

fn max_dist(a: &Joints, b: &Joints) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// The calibrated IK solution of `desired` chosen by the rule of the module docs.
pub fn calibrated_joints(
    calibrated: &Chain,
    nominal: &Chain,
    desired: &Frame,
    reference: Option<&Joints>,
) -> Result<Joints> {
    let sols = calibrated.ik(desired)?;
    let reference = match reference {
        Some(r) => Some(*r),
        None => nominal
            .ik(desired)
            .ok()
            .and_then(|s| s.iter().next().map(|s| s.q)),
    };
    let Some(r) = reference else {
        // The nominal model cannot reach it but the calibrated one can: its first solution.
        return Ok(sols.as_slice()[0].q);
    };
    let config = nominal.configuration(&r).ok();
    let pick = |cands: &mut dyn Iterator<Item = &IkSolution>| -> Option<Joints> {
        cands
            .map(|s| nearest_turn(calibrated, &s.q, &r))
            .min_by(|a, b| max_dist(a, &r).total_cmp(&max_dist(b, &r)))
    };
    let same = pick(&mut sols.iter().filter(|s| Some(s.config) == config));
    match same {
        Some(q) => Ok(q),
        None => Ok(pick(&mut sols.iter()).unwrap_or(sols.as_slice()[0].q)),
    }
}

/// The fake world pose of a desired world TCP pose, and the calibrated joints it
/// reaches: `(FK_nominal(q), q)` with `q` = [`calibrated_joints`].
///
/// Errors: the calibrated IK's (`Unreachable`, `Singular`, `OutsideLimits`, …).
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
pub fn fake_joints(calibrated: &Chain, nominal: &Chain, q: &Joints) -> Result<(Joints, Frame)> {
    let desired = nominal.tcp(q);
    let qc = calibrated_joints(calibrated, nominal, &desired, Some(q))?;
    Ok((qc, desired))
}
