//! Weighted least squares with the error model's covariance (`trical_core::joint_noise`,
//! `ErrorModel::unmodelled_sigma_deg`): each σ against the same formula with the joint
//! columns by central differences of FK (θ offsets) and the total weight kept, joint 1's
//! ratios against the point's distance from the vertical axis, and the error model's σ per joint against the sample
//! variance of its own cyclic terms and lost motion.

use crate::common;

use nalgebra::Vector3;
use trical_core::joint_noise::weigh_by_joint_noise;
use trical_core::observation::{Observation, Source};
use trical_core::params::NAMES;
use trical_core::sim::error_model::ErrorModel;
use trical_core::{Chain, ParamId};

fn observations(n: usize) -> Vec<Observation> {
    let model = common::nominal();
    let chain = Chain::new(&model);
    let mut rng = common::rng(11);
    (0..n)
        .map(|_| Observation {
            q: common::random_q(&chain, &mut rng, 0.2),
            r: Vector3::new(0.003, -0.002, 0.001),
            target: Vector3::zeros(),
            payload_kg: None,
            sigma_mm: 0.01,
            source: Source::Ball(1),
        })
        .collect()
}

#[test]
fn each_sigma_grows_by_the_joint_errors_seen_at_its_pose() {
    let model = common::nominal();
    let sq = [0.01, 0.008, 0.012, 0.02, 0.015, 0.03];
    let mut obs = observations(20);
    let before = obs.clone();
    weigh_by_joint_noise(&model, &mut obs, &sq).unwrap();
    // Unnormalised: σ_k² + Σ σ_i² ‖J_i‖² / 3 with the columns by central differences.
    let grown: Vec<f64> = before
        .iter()
        .map(|b| {
            let extra: f64 = (0..6)
                .map(|i| {
                    let theta = ParamId::from_name(&format!("theta{}", i + 1)).unwrap();
                    let col = common::fd_point_column(&model, theta, &b.q, &b.r);
                    (sq[i].to_radians() * col.norm()).powi(2) / 3.0
                })
                .sum();
            (b.sigma_mm.powi(2) + extra).sqrt()
        })
        .collect();
    // Then scaled to the old total weight Σ 1/σ².
    let total = |s: &mut dyn Iterator<Item = f64>| s.map(|x| 1.0 / (x * x)).sum::<f64>();
    let f =
        (total(&mut grown.iter().copied()) / total(&mut before.iter().map(|o| o.sigma_mm))).sqrt();
    for (o, g) in obs.iter().zip(&grown) {
        let want = g * f;
        assert!(
            (o.sigma_mm - want).abs() < 1e-7 * want,
            "{} vs {want}",
            o.sigma_mm
        );
    }
    let (lo, hi) = obs.iter().fold((f64::MAX, 0.0f64), |(l, h), o| {
        (l.min(o.sigma_mm), h.max(o.sigma_mm))
    });
    assert!(
        hi > 1.5 * lo,
        "the poses must weigh differently: {lo}..{hi}"
    );
    // Joint 1 alone, the base frame set to the world's: its column's norm is the point's
    // distance from the vertical axis through the origin.
    let mut upright = model.clone();
    for name in NAMES.iter().filter(|n| n.starts_with("base_")) {
        upright
            .set_param(ParamId::from_name(name).unwrap(), 0.0)
            .unwrap();
    }
    let mut one = before.clone();
    let s1 = 0.01f64;
    weigh_by_joint_noise(&upright, &mut one, &[s1, 0.0, 0.0, 0.0, 0.0, 0.0]).unwrap();
    let grown: Vec<f64> = before
        .iter()
        .map(|b| {
            let p = common::point(&upright, &b.q, &b.r);
            let radius = (p.x * p.x + p.y * p.y).sqrt();
            (b.sigma_mm.powi(2) + (s1.to_radians() * radius).powi(2) / 3.0).sqrt()
        })
        .collect();
    for k in 1..one.len() {
        // The ratios are the closed form's (the common scale aside).
        let (got, want) = (one[k].sigma_mm / one[0].sigma_mm, grown[k] / grown[0]);
        assert!((got - want).abs() < 1e-9, "{got} vs {want}");
    }
    // Zero joint errors change nothing.
    let mut same = before.clone();
    weigh_by_joint_noise(&model, &mut same, &[0.0; 6]).unwrap();
    assert!(
        same.iter()
            .zip(&before)
            .all(|(a, b)| a.sigma_mm == b.sigma_mm)
    );
}

#[test]
fn a_joint_sigma_that_is_not_a_finite_angle_is_refused_by_index() {
    let model = common::nominal();
    for v in [f64::NAN, -0.01, f64::INFINITY] {
        let mut obs = observations(3);
        let mut sq = [0.01; 6];
        sq[4] = v;
        let e = weigh_by_joint_noise(&model, &mut obs, &sq)
            .unwrap_err()
            .to_string();
        assert!(e.contains("joint_sigma_deg[4]"), "{v}: {e}");
        assert!(obs.iter().all(|o| o.sigma_mm == 0.01), "nothing re-weighed");
    }
}

#[test]
fn the_error_models_joint_sigma_is_the_spread_of_its_own_terms() {
    let text = std::fs::read_to_string(common::data("sim/thesis-errors.toml")).unwrap();
    let em = ErrorModel::from_toml_str(&text).unwrap();
    let j = &em.joints;
    let mut rng = common::rng(5);
    use rand::Rng;
    for (cyclic, sigma) in [
        (false, em.unmodelled_sigma_deg(false)),
        (true, em.unmodelled_sigma_deg(true)),
    ] {
        for i in 0..6 {
            // The joint-angle error at uniformly spread angles, random phases and the
            // side the lost motion sits on, as the true robot draws them.
            let n = 200_000;
            let mut sum2 = 0.0;
            for _ in 0..n {
                let q: f64 = rng.random_range(0.0..std::f64::consts::TAU);
                let ph: [f64; 3] = std::array::from_fn(|_| rng.random_range(0.0..6.3));
                let mut e = j.gear_deg[i] * (j.gear_order[i] * q + ph[2]).sin();
                if !cyclic {
                    e += j.cyclic_1x_deg[i] * (q + ph[0]).sin()
                        + j.cyclic_2x_deg[i] * (2.0 * q + ph[1]).sin();
                }
                let side = if rng.random_bool(0.5) { 0.5 } else { -0.5 };
                e += side * j.lost_motion_deg[i];
                sum2 += (em.scale * e).powi(2);
            }
            let rms = (sum2 / n as f64).sqrt();
            assert!(
                (sigma[i] - rms).abs() < 0.01 * rms,
                "joint {} (cyclic identified {cyclic}): {} vs sampled {rms}",
                i + 1,
                sigma[i]
            );
        }
    }
}
