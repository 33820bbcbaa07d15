//! The identification Jacobian against central finite differences, every parameter.

use crate::common;

use common::{fd_point_column, point};

use nalgebra::Vector3;
use rand::Rng;
use trical_core::jacobian::JacobianWorkspace;
use trical_core::{Chain, ParamId};

#[test]
fn every_column_matches_central_differences() {
    let params: Vec<ParamId> = ParamId::all().collect();
    let mut jw = JacobianWorkspace::new();
    let mut out = vec![[0.0; 3]; params.len()];
    let mut rng = common::rng(20);
    let mut thesis = common::thesis();
    // Tilt the base so that gravity is not along axis 1 (exercises every torque term).
    thesis.base.zyx_deg = [5.0, 4.0, -3.0];
    for model in [common::nominal(), common::thesis(), thesis] {
        let chain = Chain::new(&model);
        for _ in 0..25 {
            let q = common::random_q(&chain, &mut rng, 0.1);
            let r = Vector3::new(
                rng.random_range(-2.0..2.0),
                rng.random_range(-2.0..2.0),
                rng.random_range(-2.0..2.0),
            );
            let p = chain.point_jacobian(&q, &r, &params, &mut jw, &mut out);
            assert!((p - point(&model, &q, &r)).norm() < 1e-12);
            for (k, &param) in params.iter().enumerate() {
                let fd = fd_point_column(&model, param, &q, &r);
                let an = Vector3::from(out[k]);
                let tol = 1e-6 * (1.0 + fd.norm());
                assert!(
                    (fd - an).norm() < tol,
                    "{}: analytic {an:?} vs fd {fd:?} (q {q:?})",
                    param.name()
                );
            }
        }
    }
}

#[test]
fn joint_jacobian_with_compliance_matches_central_differences() {
    let mut model = common::thesis();
    model.base.zyx_deg = [5.0, 4.0, -3.0];
    let chain = Chain::new(&model);
    let mut jw = JacobianWorkspace::new();
    let mut rng = common::rng(21);
    for _ in 0..50 {
        let q = common::random_q(&chain, &mut rng, 0.1);
        let j = chain.joint_jacobian(&q, &mut jw);
        for c in 0..6 {
            let h = 1e-6;
            let (mut qp, mut qm) = (q, q);
            qp[c] += h;
            qm[c] -= h;
            let (tp, tm) = (chain.tcp(&qp), chain.tcp(&qm));
            let dp = (tp.p - tm.p) / (2.0 * h);
            // Angular velocity: the rotation vector of R(q+h) R(q−h)ᵀ over 2h.
            let dw = trical_core::frame::rotation_log(&(tp.r * tm.r.transpose())) / (2.0 * h);
            for k in 0..3 {
                assert!(
                    (j[(k, c)] - dp[k]).abs() < 1e-5 * (1.0 + dp.norm()),
                    "lin {k},{c}"
                );
                assert!((j[(k + 3, c)] - dw[k]).abs() < 1e-7, "ang {k},{c}");
            }
        }
    }
}
