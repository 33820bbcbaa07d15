//! Numerical IK: damped Newton from a seed, and multi-start Newton for chains in no
//! analytic family.
//!
//! A chain with no closed form (axes at 30°, 60°, …, far from any family member) is
//! solved from a fixed, deterministic set of [`MULTI_START_SEEDS`] seeds: a Halton
//! sequence (bases 2, 3, 5, 7, 11, 13) over each joint's range clipped to one turn
//! (−180°, 180°]. Each seed runs at most 100 damped Newton iterations, so one target costs
//! at most `MULTI_START_SEEDS × 100` FK + Jacobian evaluations. The converged solutions
//! inside the limits are deduplicated (equal up to whole turns within 1e-7 rad). A general
//! 6R arm has up to 16 solutions; the seeds find those whose basins they fall in, which
//! is not proven to be all of them.

use std::f64::consts::PI;

use nalgebra::{Matrix6, Vector6};

use super::{
    Config, Elbow, IkSolution, IkSolutions, Shoulder, Wrist, check_frame, fit_limits,
    same_mod_turn, tol,
};
use crate::chain::{Chain, Joints, Workspace};
use crate::error::{CoreError, Result};
use crate::frame::{Frame, rotation_log};
use crate::jacobian::JacobianWorkspace;

/// How many seeds the multi-start solver tries (bounded work: see the module docs).
pub const MULTI_START_SEEDS: usize = 64;

/// The placeholder flags of a solution of a chain in no analytic family
/// ([`IkSolution::has_config`] is false there).
const NO_CONFIG: Config = Config {
    shoulder: Shoulder::Front,
    elbow: Elbow::Up,
    wrist: Wrist::NoFlip,
};

/// The `k`-th element of the van der Corput sequence in base `b`, in [0, 1).
fn radical_inverse(mut k: usize, b: usize) -> f64 {
    let mut f = 1.0;
    let mut r = 0.0;
    while k > 0 {
        f /= b as f64;
        r += f * (k % b) as f64;
        k /= b;
    }
    r
}

impl Chain {
    /// The `k`-th multi-start seed: a Halton point over the joint ranges clipped to one
    /// turn, offset by half a cell so that the first seed is the middle of the ranges.
    fn multi_start_seed(&self, k: usize) -> Joints {
        const BASES: [usize; 6] = [2, 3, 5, 7, 11, 13];
        std::array::from_fn(|i| {
            let lo = self.limits[i][0].max(-PI);
            let hi = self.limits[i][1].min(PI);
            let t = (radical_inverse(k, BASES[i]) + 0.5).fract();
            lo + (hi - lo) * t
        })
    }

    /// IK of a chain in no analytic family: damped Newton from every multi-start seed,
    /// the distinct solutions inside the limits (up to [`super::MAX_SOLUTIONS`]), without
    /// configuration flags. Errors: the first Newton failure when none converges
    /// (`Unreachable`, `NoConvergence`), or `OutsideLimits`.
    pub(super) fn ik_multi_start(&self, target: &Frame) -> Result<IkSolutions> {
        let mut jw = JacobianWorkspace::new();
        let mut out = IkSolutions::new();
        let mut first_err = None;
        let mut converged = 0;
        for k in 0..MULTI_START_SEEDS {
            let seed = self.multi_start_seed(k);
            match self.ik_numeric(target, &seed, &mut jw) {
                Ok(q) => {
                    converged += 1;
                    if let Some(q) = fit_limits(&q, &self.limits) {
                        let known = out
                            .iter()
                            .any(|o| o.q.iter().zip(&q).all(|(a, b)| same_mod_turn(*a, *b)));
                        if !known {
                            out.push(IkSolution {
                                q,
                                config: NO_CONFIG,
                                has_config: false,
                            });
                        }
                    }
                }
                Err(e) => {
                    first_err.get_or_insert(e);
                }
            }
        }
        if out.is_empty() {
            if converged > 0 {
                return Err(CoreError::OutsideLimits { n: converged });
            }
            return Err(first_err.unwrap_or(CoreError::Unreachable {
                reason: "no seed converged".into(),
            }));
        }
        Ok(out)
    }

    /// Damped Newton (Levenberg–Marquardt) on the full model, compliance included, from
    /// `seed` (rad). Converges to 1e-11 mm / 1e-13 rad; fails with `Unreachable` when no
    /// damped step gets closer (the branch's nearest pose is off the target) and with
    /// `NoConvergence` when the iterations run out.
    ///
    /// The Jacobian is that of the full model ([`Chain::joint_jacobian`], the deflection's
    /// change with q included), so convergence stays quadratic near singularities.
    pub fn ik_numeric(
        &self,
        target: &Frame,
        seed: &Joints,
        jw: &mut JacobianWorkspace,
    ) -> Result<Joints> {
        check_frame(target)?;
        // Weight of rotation errors against position errors: a characteristic length, mm.
        const L: f64 = 500.0;
        const MAX_ITER: usize = 100;
        let residual = |ws: &Workspace| -> (Vector6<f64>, f64, f64) {
            let dp = target.p - ws.tcp.p;
            let dr = rotation_log(&(target.r * ws.tcp.r.transpose()));
            let e = Vector6::new(dp[0], dp[1], dp[2], L * dr[0], L * dr[1], L * dr[2]);
            (e, dp.norm(), dr.norm())
        };
        let mut q = *seed;
        self.fk(&q, &mut jw.fk);
        let (mut e, mut ep, mut er) = residual(&jw.fk);
        let mut lambda = 1e-9;
        let (mut iterations, mut stalled) = (0, false);
        for _ in 0..MAX_ITER {
            if ep < tol::NUM_POS_MM && er < tol::NUM_ROT_RAD {
                return Ok(q);
            }
            let mut j = self.joint_jacobian(&q, jw);
            for c in 0..6 {
                for r in 3..6 {
                    j[(r, c)] *= L;
                }
            }
            let jt = j.transpose();
            let jtj = jt * j;
            let g = jt * e;
            let cost = e.norm_squared();
            let mut improved = false;
            for _ in 0..12 {
                let a: Matrix6<f64> = jtj + Matrix6::identity() * (lambda * (1.0 + jtj.trace()));
                let Some(dq) = a.cholesky().map(|ch| ch.solve(&g)) else {
                    lambda *= 10.0;
                    continue;
                };
                let mut qn = q;
                for i in 0..6 {
                    qn[i] += dq[i];
                }
                self.fk(&qn, &mut jw.fk);
                let (en, epn, ern) = residual(&jw.fk);
                if en.norm_squared() < cost || (epn < tol::NUM_POS_MM && ern < tol::NUM_ROT_RAD) {
                    q = qn;
                    e = en;
                    ep = epn;
                    er = ern;
                    lambda = (lambda * 0.1).max(1e-15);
                    improved = true;
                    break;
                }
                lambda *= 10.0;
            }
            if !improved {
                // Restore the workspace to q for the caller, then give up.
                self.fk(&q, &mut jw.fk);
                stalled = true;
                break;
            }
            iterations += 1;
        }
        if ep < tol::NUM_POS_MM && er < tol::NUM_ROT_RAD {
            return Ok(q);
        }
        if stalled {
            // No step, however damped, gets closer: a local minimum of the pose error, i.e.
            // the nearest the arm gets from this branch (past the edge of the workspace, or
            // a target the calibrated arm cannot reach although the nominal one can).
            return Err(CoreError::Unreachable {
                reason: format!(
                    "the nearest pose this branch reaches is {ep:.3e} mm and {er:.3e} rad \
                     away (the target is at or beyond the edge of the workspace)"
                ),
            });
        }
        Err(CoreError::NoConvergence {
            iterations,
            position_mm: ep,
            rotation_rad: er,
        })
    }
}
