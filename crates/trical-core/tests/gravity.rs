//! Holding torques: the static Newton–Euler pass against the gradient of the potential
//! energy (an independent closed form: τ_i = ∂V/∂q_i with V = Σ m g·h).

use crate::common;

use nalgebra::Vector3;
use trical_core::{Chain, Joints, Workspace};

/// Potential energy (J) of links and payload at `q`, from the world positions of the
/// centres of mass only.
fn potential(chain: &Chain, q: &Joints) -> f64 {
    let mut ws = Workspace::new();
    let mut rigid = *chain;
    rigid.has_compliance = false;
    rigid.fk(q, &mut ws);
    let up = chain.up_g;
    let mut v = 0.0;
    for i in 0..6 {
        let c = ws.frames[i + 1].transform_point(&chain.links[i].com);
        v += chain.links[i].mass * up.dot(&c) * 1e-3;
    }
    let c = ws.frames[6].transform_point(&chain.payload_com);
    v + chain.payload_mass * up.dot(&c) * 1e-3
}

#[test]
fn torques_are_the_gradient_of_potential_energy() {
    for model in [common::nominal(), common::thesis()] {
        let chain = Chain::new(&model);
        let mut ws = Workspace::new();
        let mut rng = common::rng(5);
        for _ in 0..200 {
            let q = common::random_q(&chain, &mut rng, 0.0);
            let tau = chain.holding_torques(&q, &mut ws);
            for i in 0..6 {
                let h = 1e-5;
                let mut qp = q;
                let mut qm = q;
                qp[i] += h;
                qm[i] -= h;
                let fd = (potential(&chain, &qp) - potential(&chain, &qm)) / (2.0 * h);
                assert!(
                    (fd - tau[i]).abs() < 1e-7,
                    "joint {} τ {} fd {}",
                    i + 1,
                    tau[i],
                    fd
                );
            }
        }
    }
}

#[test]
fn a_point_mass_on_a_horizontal_arm_has_torque_m_g_l() {
    // Closed form: only the payload, the arm stretched horizontally at (0, 0, −90°…):
    // joint 2 carries m·g·(horizontal distance) and joint 1 carries nothing.
    let mut model = common::nominal();
    model.base = Default::default();
    for j in &mut model.joints {
        j.mass_kg = 0.0;
    }
    model.payload.mass_kg = 2.0;
    model.payload.com_mm = [0.0, 0.0, 0.0];
    let chain = Chain::new(&model);
    let mut ws = Workspace::new();
    let q = [0.0; 6]; // flange at (785, 0, 435), joint 2 at (25, 0, 400)
    let tau = chain.holding_torques(&q, &mut ws);
    chain.fk(&q, &mut ws); // the frames, for joint 2's axis
    let lever_m = (785.0 - 25.0) * 1e-3;
    // Project the moment of the weight about joint 2 on its axis.
    let z2 = ws.frames[2].r.column(2).into_owned();
    let m = Vector3::new(lever_m, 0.0, 0.035).cross(&Vector3::new(0.0, 0.0, 2.0 * 9.81));
    assert!((tau[1] - z2.dot(&m)).abs() < 1e-12);
    assert!((tau[1].abs() - 2.0 * 9.81 * lever_m).abs() < 1e-12);
    assert!(tau[0].abs() < 1e-12);
}
