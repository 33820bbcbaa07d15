//! Identification on simulated data: exact recovery of Table 5.1 from noise-free poses,
//! honest uncertainties under noise, and clear refusals.

mod common;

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
    assert!(res.rms_mm < 1e-6, "{}", res.rms_mm);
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
