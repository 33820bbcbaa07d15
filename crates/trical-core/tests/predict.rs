//! Predicted accuracy, each number against an independent source: the χ distribution of
//! an exactly linear toy, finite-difference Jacobians and nalgebra's SVD for the closed
//! form on the real model, and the spread of real identifications over seeded campaigns.

use crate::common;

use nalgebra::{DMatrix, Vector3};
use trical_core::observation::{ball_observations, point_observations};
use trical_core::predict::{PredictOptions, predict_accuracy, predict_from_fit};
use trical_core::sim::{self, Noise, PoseSpread};
use trical_core::{
    Artifact, Chain, CoreError, IdentifyOptions, Joints, Observation, ParamId, PointMeasurement,
    RobotModel, Source, Workspace, identify,
};

fn artifact() -> Artifact {
    Artifact::from_toml_str(
        &std::fs::read_to_string(common::data("artifacts/thesis-4ball.toml")).unwrap(),
    )
    .unwrap()
}

/// `n` random joint sets 10° inside the limits.
fn random_poses(model: &RobotModel, n: usize, seed: u64) -> Vec<Joints> {
    let chain = Chain::new(model);
    let mut rng = common::rng(seed);
    (0..n)
        .map(|_| common::random_q(&chain, &mut rng, 10f64.to_radians()))
        .collect()
}

fn ids(names: &[&str]) -> Vec<ParamId> {
    names.iter().map(|n| ParamId::parse(n).unwrap()).collect()
}

// --- (1) the closed form ----------------------------------------------------------------

#[test]
fn a_linear_toy_gives_the_chi_distribution_of_its_translation_error() {
    // Identify only the base translation from n tracker points: the TCP moves by exactly
    // δbase at every pose (J_v = I₃), so Σ = σ²/n · I₃ and the error at every validation
    // pose is the same |δbase| ~ (σ/√n)·χ₃. The median and 5/95 % quantiles of χ₃ are
    // √2.36597, √0.35185, √7.81473 (the χ²₃ table).
    let model = common::nominal();
    let n = 50;
    let sigma = 0.02;
    let pts: Vec<PointMeasurement> = random_poses(&model, n, 1)
        .into_iter()
        .map(|q| PointMeasurement { q, xyz: [0.0; 3] })
        .collect();
    let design = point_observations(&pts, 0.015).unwrap();
    let params = ids(&["base_x", "base_y", "base_z"]);
    let validation = random_poses(&model, 20, 2);
    let o = PredictOptions {
        draws: 20_000,
        seed: 3,
        ..PredictOptions::new(sigma, 0.0)
    };
    let p = predict_accuracy(&model, &design, &params, &validation, &o).unwrap();
    let unit = sigma / (n as f64).sqrt();
    let close = |got: f64, want: f64, tol: f64, what: &str| {
        assert!((got / want - 1.0).abs() < tol, "{what}: {got} vs {want}");
    };
    close(
        p.mean_mm,
        unit * 2.36597_f64.sqrt(),
        0.02,
        "median of the mean",
    );
    close(
        p.max_mm,
        unit * 2.36597_f64.sqrt(),
        0.02,
        "median of the max",
    );
    close(p.band.mean_lo, unit * 0.35185_f64.sqrt(), 0.04, "5 %");
    close(p.band.mean_hi, unit * 7.81473_f64.sqrt(), 0.03, "95 %");
    close(p.predicted_rms_mm, unit * 3f64.sqrt(), 1e-9, "closed form");
    assert!(
        p.std_mm < 1e-9 * unit,
        "one error at every pose: {}",
        p.std_mm
    );
    for s in &p.parameter_std {
        close(*s, unit, 1e-9, "σ(base)");
    }
    assert_eq!((p.n_validation, p.n_design, p.draws), (20, 50, 20_000));
    // The floor: the unmodelled σ adds to every design row (σ_eq² = σ_m² + σ_u²) and, at
    // each pose, 3σ_u² to E|e|².
    let su = 0.01;
    let o = PredictOptions {
        sigma_unmodelled_mm: su,
        ..o
    };
    let p = predict_accuracy(&model, &design, &params, &validation, &o).unwrap();
    let want = (3.0 * (sigma * sigma + su * su) / n as f64 + 3.0 * su * su).sqrt();
    close(p.predicted_rms_mm, want, 1e-9, "closed form with the floor");
    close(p.rms_mm, want, 0.1, "median RMS");
    // A floor given apart: σ_u on the design rows only, σ_f at each pose.
    let sf = 0.03;
    let apart = PredictOptions {
        sigma_floor_mm: Some(sf),
        ..o
    };
    let pf = predict_accuracy(&model, &design, &params, &validation, &apart).unwrap();
    let want_f = (3.0 * (sigma * sigma + su * su) / n as f64 + 3.0 * sf * sf).sqrt();
    close(
        pf.predicted_rms_mm,
        want_f,
        1e-9,
        "closed form, floor apart",
    );
    assert_eq!(pf.sigma_floor_mm, sf);
    // Deterministic for a seed; another seed moves the median by sampling error only.
    let again = predict_accuracy(&model, &design, &params, &validation, &o).unwrap();
    assert_eq!(p, again);
}

/// The predicted world point of `o` on `model`, through the public FK.
fn predicted(model: &RobotModel, o: &Observation) -> Vector3<f64> {
    let mut ws = Workspace::new();
    Chain::new(model).fk(&o.q, &mut ws).transform_point(&o.r)
}

/// Central-difference Jacobian (3n × m, outside units) of the points of `obs` on `model`.
fn fd_jacobian(model: &RobotModel, obs: &[Observation], params: &[ParamId]) -> DMatrix<f64> {
    let mut j = DMatrix::<f64>::zeros(3 * obs.len(), params.len());
    for (c, p) in params.iter().enumerate() {
        let h = match p.unit() {
            trical_core::Unit::Mm => 1e-4,
            trical_core::Unit::Deg => 1e-5,
            trical_core::Unit::DegPerNm => 1e-6,
        };
        let (mut plus, mut minus) = (model.clone(), model.clone());
        plus.set_param(*p, model.param(*p) + h).unwrap();
        minus.set_param(*p, model.param(*p) - h).unwrap();
        for (k, o) in obs.iter().enumerate() {
            let d = (predicted(&plus, o) - predicted(&minus, o)) / (2.0 * h);
            for a in 0..3 {
                j[(3 * k + a, c)] = d[a];
            }
        }
    }
    j
}

fn tcp_observations(qs: &[Joints]) -> Vec<Observation> {
    qs.iter()
        .map(|q| Observation {
            q: *q,
            r: Vector3::zeros(),
            target: Vector3::zeros(),
            payload_kg: None,
            sigma_mm: 1.0,
            source: Source::Point,
        })
        .collect()
}

#[test]
fn the_closed_form_and_the_draws_agree_with_finite_differences_on_the_real_model() {
    // Σ = σ_eq² (JᵀJ)⁻¹ from a central-difference Jacobian inverted with nalgebra's SVD,
    // J_v by central differences too: √(mean trace(J_v Σ J_vᵀ) + 3σ_u²) and √diag Σ
    // computed here, independent of the analytic Jacobian and of predict's algebra.
    let (nominal, art) = (common::nominal(), artifact());
    let meas = sim::ball_measurements(&nominal, &art, 20, &PoseSpread::default(), &Noise::NONE, 5)
        .unwrap();
    let design = ball_observations(&art, &meas, 0.01).unwrap();
    let params = nominal.identified_parameters();
    let validation = random_poses(&nominal, 60, 6);
    let (sm, su) = (0.0018, 0.004);
    let o = PredictOptions {
        draws: 2000,
        ..PredictOptions::new(sm, su)
    };
    let p = predict_accuracy(&nominal, &design, &params, &validation, &o).unwrap();

    let j = fd_jacobian(&nominal, &design, &params);
    let svd = j.svd(false, true);
    let vt = svd.v_t.unwrap();
    let s2 = svd.singular_values.map(|s| 1.0 / (s * s));
    let cov = vt.transpose() * DMatrix::from_diagonal(&s2) * &vt * (sm * sm + su * su);
    for (k, par) in params.iter().enumerate() {
        let want = cov[(k, k)].sqrt();
        assert!(
            (p.parameter_std[k] / want - 1.0).abs() < 1e-4,
            "{}: {} vs {want}",
            par.name(),
            p.parameter_std[k]
        );
    }
    let jv = fd_jacobian(&nominal, &tcp_observations(&validation), &params);
    let trace = (&jv * &cov * jv.transpose()).trace() / validation.len() as f64;
    let want = (trace + 3.0 * su * su).sqrt();
    assert!(
        (p.predicted_rms_mm / want - 1.0).abs() < 1e-4,
        "{} vs {want}",
        p.predicted_rms_mm
    );
    // The draws' median RMS sits near the expected RMS (a weighted χ with many degrees
    // of freedom: its median is within a few per cent of its RMS).
    assert!(
        (p.rms_mm / want - 1.0).abs() < 0.08,
        "{} vs {want}",
        p.rms_mm
    );
    assert!(p.band.mean_lo < p.mean_mm && p.mean_mm < p.band.mean_hi);
    assert!(p.band.max_lo < p.max_mm && p.max_mm < p.band.max_hi);
    assert!(p.method.contains("2000 Monte Carlo draws"), "{}", p.method);
}

// --- (2) Monte Carlo against the real identification ------------------------------------

/// The position error of `model` against `truth` at each pose, mm.
fn achieved_errors(truth: &RobotModel, model: &RobotModel, qs: &[Joints]) -> Vec<f64> {
    let (t, m) = (Chain::new(truth), Chain::new(model));
    let mut ws = Workspace::new();
    qs.iter()
        .map(|q| (t.fk(q, &mut ws).p - m.fk(q, &mut ws).p).norm())
        .collect()
}

#[test]
fn the_prediction_matches_the_spread_of_simulated_identifications() {
    // The thesis robot as the truth (the nominal plus Table 5.1's errors), 80 centred
    // poses planned on the nominal model, indicator noise only (no joint noise, nothing
    // unmodelled): the covariance propagation is then exact to first order, and the mean
    // validation error over seeded campaigns must land on the prediction.
    let (nominal, truth, art) = (common::nominal(), common::thesis(), artifact());
    let planned: Vec<(u32, Joints)> =
        sim::ball_measurements(&nominal, &art, 20, &PoseSpread::default(), &Noise::NONE, 8)
            .unwrap()
            .iter()
            .map(|m| (m.ball, m.q))
            .collect();
    let design: Vec<Observation> = planned
        .iter()
        .map(|(ball, q)| Observation {
            q: *q,
            r: Vector3::zeros(),
            target: art.centre(*ball).unwrap(),
            payload_kg: None,
            sigma_mm: 0.01,
            source: Source::Ball(*ball),
        })
        .collect();
    let params = nominal.identified_parameters();
    let validation = random_poses(&nominal, 200, 9);
    let sigma = 0.0018;
    let noise = Noise {
        joint_deg: 0.0,
        indicator_mm: sigma,
        tracker_mm: 0.0,
    };
    let o = PredictOptions::new(sigma, 0.0);
    let p = predict_accuracy(&nominal, &design, &params, &validation, &o).unwrap();

    let seeds = 30;
    let mut means = Vec::new();
    let mut residual_sigma = Vec::new();
    for seed in 0..seeds {
        let meas = sim::ball_measurements_at(&truth, &nominal, &art, &planned, &noise, 100 + seed)
            .unwrap();
        let obs = ball_observations(&art, &meas, 0.01).unwrap();
        let id = identify(&nominal, &obs, &params, &IdentifyOptions::default()).unwrap();
        assert!(id.converged);
        let e = achieved_errors(&truth, &id.model, &validation);
        means.push(e.iter().sum::<f64>() / e.len() as f64);
        if seed < 3 {
            // After the fit, from the residuals: σ ≈ the indicator noise (unbiased).
            let after = predict_from_fit(&id, &obs, &params, &validation, 100, 0).unwrap();
            residual_sigma.push(after.sigma_unmodelled_mm);
            assert!(after.method.contains("from the achieved residuals"));
        }
    }
    let achieved = means.iter().sum::<f64>() / seeds as f64;
    assert!(
        (achieved / p.mean_mm - 1.0).abs() < 0.15,
        "achieved mean {achieved:.5} mm over {seeds} seeds, predicted {:.5} mm ({:?})",
        p.mean_mm,
        p.band
    );
    let inside = means
        .iter()
        .filter(|m| (p.band.mean_lo..=p.band.mean_hi).contains(m))
        .count();
    assert!(
        inside as f64 >= 0.75 * seeds as f64,
        "{inside} of {seeds} inside the 5–95 % band {:?}: {means:?}",
        p.band
    );
    for s in residual_sigma {
        assert!((s / sigma - 1.0).abs() < 0.2, "σ from residuals {s}");
    }
}

// --- (3) bad input ----------------------------------------------------------------------

#[test]
fn bad_input_is_refused_with_what_and_where() {
    let (nominal, art) = (common::nominal(), artifact());
    let meas = sim::ball_measurements(&nominal, &art, 20, &PoseSpread::default(), &Noise::NONE, 10)
        .unwrap();
    let design = ball_observations(&art, &meas, 0.01).unwrap();
    let params = nominal.identified_parameters();
    let validation = random_poses(&nominal, 10, 11);
    let ok = PredictOptions::new(0.002, 0.0);
    let run = |d: &[Observation], v: &[Joints], o: &PredictOptions| {
        predict_accuracy(&nominal, d, &params, v, o).unwrap_err()
    };
    // NaN σ.
    let e = run(&design, &validation, &PredictOptions::new(f64::NAN, 0.0));
    assert!(
        matches!(&e, CoreError::InvalidOption { name, .. } if name == "sigma_measurement_mm"),
        "{e}"
    );
    // No design, no validation pose, a validation joint that is not finite.
    let e = run(&[], &validation, &ok);
    assert!(
        matches!(e, CoreError::TooFewMeasurements { equations: 0, .. }),
        "{e}"
    );
    let e = run(&design, &[], &ok);
    assert!(e.to_string().contains("validation poses"), "{e}");
    // Too much work: the draws × poses bound, named.
    let many = vec![validation[0]; 1000];
    let big = PredictOptions {
        draws: trical_core::predict::MAX_DRAWS,
        ..ok
    };
    let e = run(&design, &many, &big);
    assert!(e.to_string().contains("draws × poses"), "{e}");
    let mut bad = validation.clone();
    bad[3][4] = f64::NAN;
    let e = run(&design, &bad, &ok);
    assert!(e.to_string().contains("validation pose 4, q5"), "{e}");
    // An undetermined design (one ball, 11 poses: the base translation is not
    // determined) is refused naming the parameters, as identify refuses it.
    let mut one = art.clone();
    one.balls.retain(|b| b.id == 3);
    let few = sim::ball_measurements(&nominal, &one, 11, &PoseSpread::default(), &Noise::NONE, 3)
        .unwrap();
    let d = ball_observations(&one, &few, 0.01).unwrap();
    match run(&d, &validation, &ok) {
        CoreError::RankDeficient { unidentifiable } => {
            assert!(
                unidentifiable.iter().any(|n| n.starts_with("base_")),
                "{unidentifiable:?}"
            );
        }
        other => panic!("expected a refusal, got {other}"),
    }
}
