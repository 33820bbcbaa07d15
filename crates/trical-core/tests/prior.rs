//! Regularisation toward nominal (`trical_core::prior`, `IdentifyOptions::prior_mm`):
//! the regularised estimate is the minimum of the cost the module documents (its gradient
//! by central differences vanishes there, and not at the least-squares solution); a weak
//! prior gives least squares, a strong one the nominal model (the base still free); the
//! reported bias (regularised minus least squares) is the closed-form shift
//! −(JᵀJ + D)⁻¹ D x_ls from a finite-difference Jacobian.

use crate::common;

use nalgebra::{DMatrix, DVector};
use trical_core::identify::physical_scales;
use trical_core::observation::{Observation, ball_observations};
use trical_core::params::{ParamId, ParamKind};
use trical_core::sim::{self, ErrorMagnitudes, Noise};
use trical_core::{Chain, IdentifyOptions, RobotModel, identify};

struct Case {
    nominal: RobotModel,
    params: Vec<ParamId>,
    obs: Vec<Observation>,
}

/// 48 thesis-artifact poses of a robot drawn from the default error magnitudes, with
/// the default noise or none.
fn case(noise: &Noise) -> Case {
    let nominal = common::nominal();
    let art = common::thesis_artifact();
    let poses = common::thesis_ball_poses(&nominal, 12);
    let params = nominal.identified_parameters();
    let truth = sim::true_robot(&nominal, &params, &ErrorMagnitudes::default(), 3).unwrap();
    let m = sim::ball_measurements_at(&truth, &nominal, &art, &poses, noise, 3).unwrap();
    let obs = ball_observations(&art, &m, 0.01).unwrap();
    Case {
        nominal,
        params,
        obs,
    }
}

/// The documented cost, written out from FK: Σ |target − T(q)·r|²/σ² + Σ μ x², x the
/// deviation from nominal in millimetres at the reach, μ = var / σ_p² (0 for the base).
fn cost(c: &Case, model: &RobotModel, scale: &[f64], var: f64, prior_mm: f64) -> f64 {
    let chain = Chain::new(model);
    let data: f64 = c
        .obs
        .iter()
        .map(|o| {
            (o.target - chain.tcp(&o.q).transform_point(&o.r)).norm_squared() / 0.01f64.powi(2)
        })
        .sum();
    let prior: f64 = c
        .params
        .iter()
        .zip(scale)
        .filter(|(p, _)| !matches!(p.kind(), ParamKind::Base(_)))
        .map(|(&p, s)| {
            let x = (model.param(p) - c.nominal.param(p)) * p.unit().to_internal() * s;
            x * x * var / (prior_mm * prior_mm)
        })
        .sum();
    data + prior
}

/// Central-difference gradient of [`cost`] in the scaled units (per mm at the reach).
fn gradient(c: &Case, at: &RobotModel, scale: &[f64], var: f64, prior_mm: f64) -> Vec<f64> {
    c.params
        .iter()
        .zip(scale)
        .map(|(&p, s)| {
            let h = 1e-4 / (s * p.unit().to_internal());
            let mut up = at.clone();
            up.set_param(p, at.param(p) + h).unwrap();
            let mut down = at.clone();
            down.set_param(p, at.param(p) - h).unwrap();
            (cost(c, &up, scale, var, prior_mm) - cost(c, &down, scale, var, prior_mm)) / 2e-4
        })
        .collect()
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

#[test]
fn the_regularised_estimate_minimises_the_documented_cost() {
    let c = case(&Noise::default());
    let ls = identify(&c.nominal, &c.obs, &c.params, &IdentifyOptions::default()).unwrap();
    let var = ls.sigma_factor * ls.sigma_factor;
    let prior_mm = 0.05;
    let opts = IdentifyOptions {
        prior_mm: Some(prior_mm),
        ..IdentifyOptions::default()
    };
    let reg = identify(&c.nominal, &c.obs, &c.params, &opts).unwrap();
    let scale = physical_scales(&c.nominal, &c.obs, &c.params);
    let g_reg = norm(&gradient(&c, &reg.model, &scale, var, prior_mm));
    let g_ls = norm(&gradient(&c, &ls.model, &scale, var, prior_mm));
    eprintln!("|∇cost| at the regularised estimate {g_reg:.3e}, at least squares {g_ls:.3e}");
    assert!(g_ls > 1.0, "the prior must matter at this σ_p: {g_ls}");
    assert!(g_reg < 1e-3 * g_ls, "{g_reg} vs {g_ls}");
    assert!(
        cost(&c, &reg.model, &scale, var, prior_mm) < cost(&c, &ls.model, &scale, var, prior_mm)
    );
    // Its fit is worse than least squares (the prior costs residuals).
    eprintln!(
        "residual RMS {:.5} mm regularised, {:.5} least squares",
        reg.rms_mm, ls.rms_mm
    );
    assert!(reg.rms_mm >= ls.rms_mm);
}

#[test]
fn a_weak_prior_is_least_squares_and_a_strong_one_keeps_the_nominal_geometry() {
    let c = case(&Noise::default());
    let ls = identify(&c.nominal, &c.obs, &c.params, &IdentifyOptions::default()).unwrap();
    let with = |p: f64| {
        let o = IdentifyOptions {
            prior_mm: Some(p),
            ..IdentifyOptions::default()
        };
        identify(&c.nominal, &c.obs, &c.params, &o).unwrap()
    };
    let weak = with(1e4);
    for (a, b) in weak.estimates.iter().zip(&ls.estimates) {
        let tol = 1e-6 * (1.0 + b.identified.abs()) + 1e-3 * b.std;
        assert!(
            (a.identified - b.identified).abs() < tol,
            "{}: {} vs {}",
            a.id.name(),
            a.identified,
            b.identified
        );
        assert!(a.bias.abs() < 1e-3 * b.std.max(1e-12), "{}", a.id.name());
        assert_eq!(b.bias, 0.0);
    }
    let strong = with(1e-6);
    let mut base_moved = false;
    for (e, l) in strong.estimates.iter().zip(&ls.estimates) {
        let moved = (e.identified - e.nominal).abs();
        if matches!(e.id.kind(), ParamKind::Base(_)) {
            base_moved |= moved > 0.1;
        } else {
            let ls_moved = (l.identified - l.nominal).abs();
            assert!(
                moved <= 1e-3 * ls_moved + 1e-12,
                "{} moved {moved} (least squares {ls_moved})",
                e.id.name()
            );
        }
    }
    assert!(
        base_moved,
        "the base frame has no prior and must still be fitted"
    );
}

/// The weighted identification Jacobian by central differences of FK, in the scaled
/// units (3n × m; rows / σ, columns per mm at the reach).
fn fd_jacobian(c: &Case, at: &RobotModel, scale: &[f64]) -> DMatrix<f64> {
    let points = |m: &RobotModel| -> Vec<f64> {
        let chain = Chain::new(m);
        c.obs
            .iter()
            .flat_map(|o| {
                let p = chain.tcp(&o.q).transform_point(&o.r);
                [p.x, p.y, p.z]
            })
            .collect()
    };
    let mut j = DMatrix::zeros(3 * c.obs.len(), c.params.len());
    for (k, (&p, s)) in c.params.iter().zip(scale).enumerate() {
        let h = 1e-3 / (s * p.unit().to_internal());
        let (mut up, mut down) = (at.clone(), at.clone());
        up.set_param(p, at.param(p) + h).unwrap();
        down.set_param(p, at.param(p) - h).unwrap();
        for (r, (a, b)) in points(&up).iter().zip(points(&down)).enumerate() {
            j[(r, k)] = (a - b) / 2e-3 / 0.01;
        }
    }
    j
}

#[test]
fn the_reported_bias_is_the_closed_form_shift_toward_nominal() {
    let c = case(&Noise::default());
    let ls = identify(&c.nominal, &c.obs, &c.params, &IdentifyOptions::default()).unwrap();
    let var = ls.sigma_factor * ls.sigma_factor;
    let prior_mm = 0.02;
    let opts = IdentifyOptions {
        prior_mm: Some(prior_mm),
        ..IdentifyOptions::default()
    };
    let reg = identify(&c.nominal, &c.obs, &c.params, &opts).unwrap();
    // −(JᵀJ + D)⁻¹ D x_ls from a finite-difference Jacobian at the least-squares model.
    let scale = physical_scales(&c.nominal, &c.obs, &c.params);
    let j = fd_jacobian(&c, &ls.model, &scale);
    let m = c.params.len();
    let mu = DVector::from_iterator(
        m,
        c.params.iter().map(|p| match p.kind() {
            ParamKind::Base(_) => 0.0,
            _ => var / (prior_mm * prior_mm),
        }),
    );
    let x = DVector::from_iterator(
        m,
        c.params
            .iter()
            .zip(&scale)
            .map(|(&p, s)| (ls.model.param(p) - c.nominal.param(p)) * p.unit().to_internal() * s),
    );
    let a = j.transpose() * &j + DMatrix::from_diagonal(&mu);
    let expected = -a.cholesky().unwrap().solve(&mu.component_mul(&x));
    let mut checked = 0;
    for (k, e) in reg.estimates.iter().enumerate() {
        let want = expected[k] / (scale[k] * e.id.unit().to_internal());
        let std = ls.estimates[k].std;
        assert!(
            // First order: a 0.02 mm prior moves some parameters by 100 σ (d4 by
            // 1.7 mm), so the closed form's linearisation error is allowed a tenth of the
            // shift and half a σ.
            (e.bias - want).abs() < 0.1 * want.abs() + 0.5 * std,
            "{}: reported bias {} vs closed form {} (σ {})",
            e.id.name(),
            e.bias,
            want,
            std
        );
        checked += usize::from(want.abs() > std);
    }
    assert!(
        checked >= 2,
        "only {checked} parameters pulled by more than their σ"
    );
}

#[test]
fn a_prior_that_is_not_a_positive_length_is_refused_by_name() {
    let c = case(&Noise::default());
    for p in [f64::NAN, 0.0, -1.0, f64::INFINITY, 1e308 * 10.0] {
        let o = IdentifyOptions {
            prior_mm: Some(p),
            ..IdentifyOptions::default()
        };
        let e = identify(&c.nominal, &c.obs, &c.params, &o)
            .unwrap_err()
            .to_string();
        assert!(e.contains("prior_mm"), "{p}: {e}");
    }
}
