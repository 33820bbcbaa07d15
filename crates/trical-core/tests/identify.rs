//! Identification on simulated data: exact recovery of Table 5.1 from noise-free poses,
//! honest uncertainties under noise, and clear refusals.

use crate::common;

use trical_core::observation::{ball_observations, point_observations};
use trical_core::sim::{self, Noise, PoseSpread};
use trical_core::{Artifact, CoreError, IdentifyOptions, ParamId, RobotModel, identify};

fn artifact() -> Artifact {
    Artifact::from_toml_str(
        &std::fs::read_to_string(common::data("artifacts/thesis-4ball.toml")).unwrap(),
    )
    .unwrap()
}

/// Table 5.1's identified values, read from the cleaned thesis tables (not from our model
/// file), by parameter name.
fn table_5_1() -> Vec<(String, f64)> {
    let text = std::fs::read_to_string(common::data("reference/thesis-tables.toml")).unwrap();
    let t: toml::Table = toml::from_str(&text).unwrap();
    let arr = |sec: &str, key: &str| -> Vec<f64> {
        t[sec][key]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_float().unwrap())
            .collect()
    };
    let mut out = Vec::new();
    for i in 0..6 {
        out.push((format!("alpha{i}"), arr("identified_mdh", "alpha_deg")[i]));
        out.push((format!("a{i}"), arr("identified_mdh", "a_mm")[i]));
        out.push((format!("beta{i}"), arr("identified_mdh", "beta_deg")[i]));
        out.push((format!("d{}", i + 1), arr("identified_mdh", "d_mm")[i]));
        out.push((
            format!("theta{}", i + 1),
            arr("identified_mdh", "theta_offset_deg")[i],
        ));
        out.push((
            format!("c{}", i + 1),
            arr("identified_mdh", "compliance_deg_per_nm")[i],
        ));
    }
    for (k, n) in ["x", "y", "z"].iter().enumerate() {
        out.push((format!("base_{n}"), arr("identified_base", "xyz_mm")[k]));
    }
    for (k, n) in ["alpha", "beta", "gamma"].iter().enumerate() {
        out.push((format!("base_{n}"), arr("identified_base", "zyx_deg")[k]));
    }
    out
}

fn check_recovers_table_5_1(nominal: &RobotModel, calibrated: &RobotModel, ids: &[ParamId]) {
    let table = table_5_1();
    for p in ids {
        let want = table.iter().find(|(n, _)| n == p.name()).unwrap().1;
        let got = calibrated.param(*p);
        assert!(
            (got - want).abs() < 1e-6,
            "{}: identified {got}, Table 5.1 {want}",
            p.name()
        );
    }
    // Every other parameter is untouched, bit for bit.
    for p in ParamId::all().filter(|p| !ids.contains(p)) {
        assert_eq!(
            calibrated.param(p).to_bits(),
            nominal.param(p).to_bits(),
            "{}",
            p.name()
        );
    }
}

#[test]
fn eighty_noise_free_centred_poses_recover_table_5_1() {
    let (nominal, truth, art) = (common::nominal(), common::thesis(), artifact());
    let meas =
        sim::ball_measurements(&truth, &art, 20, &PoseSpread::default(), &Noise::NONE, 1).unwrap();
    assert_eq!(meas.len(), 80);
    let obs = ball_observations(&art, &meas, 0.01).unwrap();
    let ids = nominal.identified_parameters();
    assert_eq!(ids.len(), 31);
    let res = identify(&nominal, &obs, &ids, &IdentifyOptions::default()).unwrap();
    assert!(res.converged, "{:?}", res.cost_history);
    assert!(res.rms_mm < 1e-9, "{}", res.rms_mm);
    check_recovers_table_5_1(&nominal, &res.model, &ids);
}

#[test]
fn off_centre_poses_with_residual_readings_recover_table_5_1() {
    let (nominal, truth, art) = (common::nominal(), common::thesis(), artifact());
    let spread = PoseSpread {
        max_offset_mm: 2.0,
        ..PoseSpread::default()
    };
    let meas = sim::ball_measurements(&truth, &art, 20, &spread, &Noise::NONE, 2).unwrap();
    let largest = meas
        .iter()
        .map(|m| nalgebra::Vector3::from(m.r).norm())
        .fold(0.0, f64::max);
    assert!(largest > 1.5, "{largest}");
    let obs = ball_observations(&art, &meas, 0.01).unwrap();
    let ids = nominal.identified_parameters();
    let res = identify(&nominal, &obs, &ids, &IdentifyOptions::default()).unwrap();
    check_recovers_table_5_1(&nominal, &res.model, &ids);
}

#[test]
fn tracker_points_alone_recover_table_5_1() {
    let (nominal, truth) = (common::nominal(), common::thesis());
    let pts = sim::tracker_points(&truth, 80, 10.0, &Noise::NONE, 3).unwrap();
    let obs = point_observations(&pts, 0.015).unwrap();
    let ids = nominal.identified_parameters();
    let res = identify(&nominal, &obs, &ids, &IdentifyOptions::default()).unwrap();
    check_recovers_table_5_1(&nominal, &res.model, &ids);
}

#[test]
fn reported_standard_deviations_match_the_monte_carlo_spread() {
    // 200 seeded runs with Gaussian indicator noise on the same 80 poses: the estimate
    // errors divided by the reported std must have an RMS near 1 for every parameter.
    let (nominal, truth, art) = (common::nominal(), common::thesis(), artifact());
    let clean =
        sim::ball_measurements(&truth, &art, 20, &PoseSpread::default(), &Noise::NONE, 4).unwrap();
    let ids = nominal.identified_parameters();
    let sigma = 0.0018;
    let runs = 200;
    let mut sum_sq = vec![0.0; ids.len()];
    let mut rng = common::rng(40);
    use rand_distr::{Distribution, Normal};
    let normal = Normal::new(0.0, sigma).unwrap();
    for _ in 0..runs {
        let noisy: Vec<_> = clean
            .iter()
            .map(|m| {
                let mut m = *m;
                for a in 0..3 {
                    m.r[a] += normal.sample(&mut rng);
                }
                m
            })
            .collect();
        let obs = ball_observations(&art, &noisy, sigma).unwrap();
        let res = identify(&nominal, &obs, &ids, &IdentifyOptions::default()).unwrap();
        for (k, e) in res.estimates.iter().enumerate() {
            let err = e.identified - truth.param(e.id);
            sum_sq[k] += (err / e.std).powi(2);
        }
    }
    for (k, p) in ids.iter().enumerate() {
        let rms = (sum_sq[k] / runs as f64).sqrt();
        assert!(
            (0.8..=1.25).contains(&rms),
            "{}: RMS of error/std = {rms}",
            p.name()
        );
    }
}

#[test]
fn tcp_on_the_axis_of_joint_6_is_refused_naming_theta6() {
    let art = artifact();
    let mut nominal = common::nominal();
    let mut truth = common::thesis();
    // TCP and payload on the axis of joint 6: turning θ6 moves nothing, not even the
    // gravity torques (an off-axis payload would make θ6 faintly visible through them).
    for m in [&mut nominal, &mut truth] {
        m.tool.xyz_mm = [0.0, 0.0, -120.0];
        m.payload.com_mm = [0.0, 0.0, -70.0];
    }
    let meas =
        sim::ball_measurements(&truth, &art, 20, &PoseSpread::default(), &Noise::NONE, 5).unwrap();
    let obs = ball_observations(&art, &meas, 0.01).unwrap();
    let ids = nominal.identified_parameters();
    match identify(&nominal, &obs, &ids, &IdentifyOptions::default()) {
        Err(CoreError::RankDeficient { unidentifiable }) => {
            // θ6 (and c6, which acts through it) have no effect at all; with the TCP on
            // the axis the wrist's last link also loses one length (d5 vs d6, a5, α5).
            assert_eq!(unidentifiable[0], "theta6", "{unidentifiable:?}");
            assert!(
                unidentifiable.contains(&"c6".to_string()),
                "{unidentifiable:?}"
            );
            let msg = CoreError::RankDeficient { unidentifiable }.to_string();
            assert!(msg.contains("theta6"), "{msg}");
        }
        other => panic!("expected a rank error, got {other:?}"),
    }
    // With a truncated SVD it goes through and says what it dropped.
    let opts = IdentifyOptions {
        truncate: true,
        ..IdentifyOptions::default()
    };
    let res = identify(&nominal, &obs, &ids, &opts).unwrap();
    assert_eq!(res.truncated[0], vec!["theta6".to_string()]);
    // What is left unsolved is the directions the data determine worse than 1 mm: far
    // below the 0.01 mm the measurements are good for.
    assert!(res.rms_mm < 1e-3, "{}", res.rms_mm);
    assert_eq!(
        res.model.param(ParamId::parse("theta6").unwrap()),
        nominal.param(ParamId::parse("theta6").unwrap())
    );
}

#[test]
fn a_parameter_pair_that_only_moves_together_is_named() {
    // d1 and base_z both translate the whole arm along the (vertical) axis 1: identifying
    // both leaves their sum determined and their difference not.
    let (nominal, truth, art) = (common::nominal(), common::thesis(), artifact());
    let meas =
        sim::ball_measurements(&truth, &art, 20, &PoseSpread::default(), &Noise::NONE, 6).unwrap();
    let obs = ball_observations(&art, &meas, 0.01).unwrap();
    let mut ids = nominal.identified_parameters();
    ids.push(ParamId::parse("d1").unwrap());
    match identify(&nominal, &obs, &ids, &IdentifyOptions::default()) {
        Err(CoreError::RankDeficient { unidentifiable }) => {
            assert!(
                unidentifiable.contains(&"d1".to_string()),
                "{unidentifiable:?}"
            );
            assert!(
                unidentifiable.contains(&"base_z".to_string()),
                "{unidentifiable:?}"
            );
        }
        other => panic!("expected a rank error, got {other:?}"),
    }
}

#[test]
fn fewer_poses_than_parameters_is_a_clear_error() {
    let (nominal, truth, art) = (common::nominal(), common::thesis(), artifact());
    let meas =
        sim::ball_measurements(&truth, &art, 2, &PoseSpread::default(), &Noise::NONE, 7).unwrap();
    let obs = ball_observations(&art, &meas, 0.01).unwrap();
    let err = identify(
        &nominal,
        &obs,
        &nominal.identified_parameters(),
        &IdentifyOptions::default(),
    )
    .unwrap_err();
    assert!(
        matches!(
            err,
            CoreError::TooFewMeasurements {
                equations: 24,
                parameters: 31
            }
        ),
        "{err}"
    );
    // An unknown ball is named.
    let mut bad = meas.clone();
    bad[0].ball = 9;
    assert!(matches!(
        ball_observations(&art, &bad, 0.01),
        Err(CoreError::UnknownBall { id: 9 })
    ));
}

// --- undetermined data, and the options' one validation ---------------------------------

/// The predicted world point of `o` on `model`: FK of its own, through the public chain.
fn predicted(model: &RobotModel, o: &trical_core::Observation) -> nalgebra::Vector3<f64> {
    let mut m = model.clone();
    if let Some(p) = o.payload_kg {
        m.payload.mass_kg = p;
    }
    let mut ws = trical_core::Workspace::new();
    trical_core::Chain::new(&m)
        .fk(&o.q, &mut ws)
        .transform_point(&o.r)
}

/// The a-priori standard deviation of each parameter (outside units): the covariance
/// (JᵀJ)⁻¹ of a central-difference Jacobian with rows weighted by 1/σ, inverted with
/// nalgebra's SVD — independent of the analytic Jacobian and the solver under test.
fn a_priori_std(model: &RobotModel, obs: &[trical_core::Observation], ids: &[ParamId]) -> Vec<f64> {
    let mut j = nalgebra::DMatrix::<f64>::zeros(3 * obs.len(), ids.len());
    for (c, p) in ids.iter().enumerate() {
        let h = match p.unit() {
            trical_core::Unit::Mm => 1e-4,
            trical_core::Unit::Deg => 1e-5,
            trical_core::Unit::DegPerNm => 1e-6,
        };
        let (mut plus, mut minus) = (model.clone(), model.clone());
        plus.set_param(*p, model.param(*p) + h).unwrap();
        minus.set_param(*p, model.param(*p) - h).unwrap();
        for (k, o) in obs.iter().enumerate() {
            let d = (predicted(&plus, o) - predicted(&minus, o)) / (2.0 * h * o.sigma_mm);
            for a in 0..3 {
                j[(3 * k + a, c)] = d[a];
            }
        }
    }
    let svd = j.svd(false, true);
    let vt = svd.v_t.unwrap();
    (0..ids.len())
        .map(|k| {
            (0..ids.len())
                .map(|c| (vt[(c, k)] / svd.singular_values[c]).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .collect()
}

fn one_ball(id: u32) -> Artifact {
    let mut art = artifact();
    art.balls.retain(|b| b.id == id);
    art
}

#[test]
fn one_ball_and_eleven_poses_are_refused_naming_the_base_and_truncate_still_solves() {
    // The case: ball 3, 11 poses, the thesis' 31 parameters, the default noise.
    let (nominal, truth, art) = (common::nominal(), common::thesis(), one_ball(3));
    let meas = sim::ball_measurements(
        &truth,
        &art,
        11,
        &PoseSpread::default(),
        &Noise::default(),
        3,
    )
    .unwrap();
    let obs = ball_observations(&art, &meas, 0.01).unwrap();
    let ids = nominal.identified_parameters();
    // From the finite-difference Jacobian: the base position is known to tens of mm only
    // (one ball cannot tell the base's translation from the arm's lengths).
    let std = a_priori_std(&nominal, &obs, &ids);
    let base_y = ids.iter().position(|p| p.name() == "base_y").unwrap();
    assert!(std[base_y] > 10.0, "σ(base_y) {}", std[base_y]);
    match identify(&nominal, &obs, &ids, &IdentifyOptions::default()) {
        Err(CoreError::RankDeficient { unidentifiable }) => {
            for name in ["base_x", "base_y", "base_z"] {
                assert!(
                    unidentifiable.contains(&name.to_string()),
                    "{name}: {unidentifiable:?}"
                );
            }
        }
        other => panic!("expected a refusal, got {other:?}"),
    }
    let opts = IdentifyOptions {
        truncate: true,
        ..IdentifyOptions::default()
    };
    let res = identify(&nominal, &obs, &ids, &opts).unwrap();
    assert!(!res.truncated.is_empty());
    assert!(res.truncated.iter().flatten().any(|n| n == "base_y"));
    // What is solved is what the data determine: the fit is at the noise level.
    assert!(res.rms_mm < 0.05, "{}", res.rms_mm);
}

#[test]
fn reported_std_is_the_finite_difference_sigma_and_a_parameter_beyond_the_bound_is_refused() {
    // 80 good poses: the finite-difference σ of every length is far below 1 mm, and the
    // reported std is that σ times the σ factor (an independent check of the covariance).
    let (nominal, truth, art) = (common::nominal(), common::thesis(), artifact());
    let meas = sim::ball_measurements(
        &truth,
        &art,
        20,
        &PoseSpread::default(),
        &Noise::default(),
        4,
    )
    .unwrap();
    let obs = ball_observations(&art, &meas, 0.01).unwrap();
    let ids = nominal.identified_parameters();
    let res = identify(&nominal, &obs, &ids, &IdentifyOptions::default()).unwrap();
    let std = a_priori_std(&res.model, &obs, &ids);
    for (k, e) in res.estimates.iter().enumerate() {
        let want = std[k] * res.sigma_factor;
        assert!(
            (e.std - want).abs() <= 1e-3 * want,
            "{}: std {} vs finite differences {want}",
            e.id.name(),
            e.std
        );
    }
    // With a bound below base_z's a-priori σ (finite differences), base_z is refused
    // (the default bound, 1 mm, accepted the same data above).
    let bz = ids.iter().position(|p| p.name() == "base_z").unwrap();
    let tight = IdentifyOptions {
        max_std_mm: 0.5 * std[bz],
        ..IdentifyOptions::default()
    };
    match identify(&nominal, &obs, &ids, &tight) {
        Err(CoreError::RankDeficient { unidentifiable }) => {
            assert!(
                unidentifiable.contains(&"base_z".to_string()),
                "{unidentifiable:?}"
            );
        }
        other => panic!("expected a refusal, got {other:?}"),
    }
}

#[test]
fn options_are_validated_once_in_core_with_names() {
    let (nominal, truth, art) = (common::nominal(), common::thesis(), artifact());
    let meas =
        sim::ball_measurements(&truth, &art, 20, &PoseSpread::default(), &Noise::NONE, 1).unwrap();
    let obs = ball_observations(&art, &meas, 0.01).unwrap();
    let ids = nominal.identified_parameters();
    let check = |opts: IdentifyOptions, params: &[ParamId], name: &str, words: &str| {
        let err = identify(&nominal, &obs, params, &opts).unwrap_err();
        match &err {
            CoreError::InvalidOption { name: n, .. } => assert_eq!(n, name, "{err}"),
            other => panic!("expected InvalidOption, got {other:?}"),
        }
        assert!(err.to_string().contains(words), "{err}");
        assert_eq!(opts.validate(params).unwrap_err(), err);
    };
    let d = IdentifyOptions::default;
    // Zero iterations would hand back the nominal model as if calibrated.
    check(
        IdentifyOptions {
            max_iterations: 0,
            ..d()
        },
        &ids,
        "max_iterations",
        "at least one iteration",
    );
    for bad in [-1e-9, 1.0, f64::NAN, f64::INFINITY] {
        check(
            IdentifyOptions {
                rank_tolerance: bad,
                ..d()
            },
            &ids,
            "rank_tolerance",
            "[0, 1)",
        );
    }
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        check(
            IdentifyOptions {
                max_std_mm: bad,
                ..d()
            },
            &ids,
            "max_std_mm",
            "> 0",
        );
    }
    check(
        IdentifyOptions {
            step_tolerance: f64::NAN,
            ..d()
        },
        &ids,
        "step_tolerance",
        "finite",
    );
    check(
        IdentifyOptions {
            correlation_threshold: 1.5,
            ..d()
        },
        &ids,
        "correlation_threshold",
        "(0, 1]",
    );
    let a2 = ParamId::parse("a2").unwrap();
    check(
        d(),
        &[a2, ParamId::parse("d4").unwrap(), a2],
        "parameters",
        "parameter `a2` listed twice",
    );
    check(d(), &[], "parameters", "no parameter");
    assert!(d().validate(&ids).is_ok());
}
