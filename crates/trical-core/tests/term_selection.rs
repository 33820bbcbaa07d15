//! Cross-validated selection of transmission-error terms (issue 15) on synthetic point
//! data: the truth is known, so what the selection accepts and what the identification
//! then recovers are checked against the truth, not against the code's own output.

use crate::common;

use nalgebra::Vector3;
use rand::rngs::StdRng;
use rand_distr::{Distribution, Normal};
use trical_core::params::harmonic_parameters;
use trical_core::term_selection::{CvOptions, TermSelection, select_harmonics};
use trical_core::{
    Chain, CoreError, IdentifyOptions, Joints, Observation, ParamId, ParamKind, RobotModel, Source,
    identify,
};

/// σ of each coordinate of a point, mm (a tracker's).
const SIGMA_MM: f64 = 0.015;

/// The transmission errors of the truth, degrees `[s1, c1, s2, c2]` per joint: about
/// 0.02° on every term of every joint, signs and sizes mixed.
const TRUE_HARMONICS: [[f64; 4]; 6] = [
    [0.020, -0.015, 0.012, 0.018],
    [-0.018, 0.022, -0.014, 0.010],
    [0.025, 0.012, 0.016, -0.020],
    [-0.016, -0.020, 0.018, 0.014],
    [0.022, 0.018, -0.012, -0.016],
    [-0.020, 0.016, 0.020, -0.012],
];

/// The thesis robot (Table 5.1: geometric errors and compliances on the nominal model,
/// all among the 31 identified parameters), with or without the transmission errors.
fn truth(harmonics: bool) -> RobotModel {
    let mut m = common::thesis();
    if harmonics {
        for (j, h) in m.joints.iter_mut().zip(TRUE_HARMONICS) {
            j.harmonics_deg = h;
        }
    }
    m.validate().unwrap();
    m
}

/// `n` random joint sets inside the limits (10° margin), over the whole workspace.
fn poses(model: &RobotModel, n: usize, rng: &mut StdRng) -> Vec<Joints> {
    let chain = Chain::new(model);
    (0..n)
        .map(|_| common::random_q(&chain, rng, 10f64.to_radians()))
        .collect()
}

/// Point observations of the truth's TCP at `qs`, with Gaussian noise of σ `noise` mm on
/// each coordinate.
fn observations(
    truth: &RobotModel,
    qs: &[Joints],
    noise: f64,
    rng: &mut StdRng,
) -> Vec<Observation> {
    let chain = Chain::new(truth);
    let normal = Normal::new(0.0, noise).unwrap();
    qs.iter()
        .map(|q| {
            let p = chain.tcp(q).p;
            let e = Vector3::new(normal.sample(rng), normal.sample(rng), normal.sample(rng));
            Observation {
                q: *q,
                r: Vector3::zeros(),
                target: p + e,
                payload_kg: None,
                sigma_mm: SIGMA_MM,
                source: Source::Point,
            }
        })
        .collect()
}

/// Mean TCP position error (mm) of `model` against `truth` over `qs`.
fn mean_error(model: &RobotModel, truth: &RobotModel, qs: &[Joints]) -> f64 {
    let (c, t) = (Chain::new(model), Chain::new(truth));
    qs.iter()
        .map(|q| (c.tcp(q).p - t.tcp(q).p).norm())
        .sum::<f64>()
        / qs.len() as f64
}

fn cv() -> CvOptions {
    CvOptions::default()
}

fn select(nominal: &RobotModel, obs: &[Observation], base: &[ParamId]) -> TermSelection {
    select_harmonics(nominal, obs, base, &IdentifyOptions::default(), &cv()).unwrap()
}

#[test]
fn harmonics_in_the_truth_are_accepted_and_recovered() {
    let nominal = common::nominal();
    let truth = truth(true);
    let base = nominal.identified_parameters();
    assert_eq!(base.len(), 31);
    let mut rng = common::rng(1520);
    let qs = poses(&nominal, 120, &mut rng);
    let obs = observations(&truth, &qs, SIGMA_MM, &mut rng);
    let sel = select(&nominal, &obs, &base);
    let accepted = sel.accepted();
    let names: Vec<_> = accepted.iter().map(|p| p.name()).collect();
    println!("accepted {names:?}; steps {:#?}", sel.steps);
    // Every joint has a transmission error of about 0.02° (≈ 0.2 mm at the arm's reach,
    // 15 × the noise): the selection must take terms, and the base parameters stay first.
    assert!(!accepted.is_empty(), "{:?}", sel.steps);
    assert_eq!(&sel.params[..base.len()], &base[..]);
    assert_eq!(sel.params.len(), base.len() + accepted.len());
    assert_eq!(sel.folds, CvOptions::default().folds);
    // Accepted terms come in (sin, cos) pairs of one joint and one order.
    assert_eq!(accepted.len() % 2, 0, "{names:?}");
    for pair in accepted.chunks(2) {
        match (pair[0].kind(), pair[1].kind()) {
            (ParamKind::Harmonic(j0, k0), ParamKind::Harmonic(j1, k1)) => {
                assert!(j0 == j1 && k0 / 2 == k1 / 2 && k0 != k1, "{names:?}");
            }
            _ => panic!("{names:?}"),
        }
    }
    // The selection said why: its held-out RMS fell from the start by at least min_gain.
    let first = &sel.steps[0];
    let last = sel.steps.last().unwrap();
    assert_eq!(first.parameters, base.len());
    assert_eq!(last.parameters, sel.params.len());
    assert!(
        last.cv_rms_mm <= first.cv_rms_mm * (1.0 - cv().min_gain),
        "{:?}",
        sel.steps
    );
    // The held-out RMS of the true model is the noise, √3 σ per point: the selected model
    // must come near it, the base model (which cannot represent the ripple) must not.
    let noise_rms = 3f64.sqrt() * SIGMA_MM;
    assert!(last.cv_rms_mm < 1.5 * noise_rms, "{:?}", sel.steps);
    assert!(first.cv_rms_mm > 3.0 * noise_rms, "{:?}", sel.steps);

    // Identify with the selection: every coefficient comes back within 4 σ of the truth.
    // On joints 1–5 σ is small against the coefficient (so the check has teeth); joint 6
    // turns a TCP only 30 mm off its axis, where 0.02° is 0.01 mm, below the noise, so its
    // terms are determined only to about 0.005°.
    let fit = identify(&nominal, &obs, &sel.params, &IdentifyOptions::default()).unwrap();
    assert!(fit.converged);
    let mut recovered = 0;
    for e in fit.estimates.iter() {
        let ParamKind::Harmonic(j, k) = e.id.kind() else {
            continue;
        };
        let want = TRUE_HARMONICS[j][k];
        println!(
            "{}: {:.5} ± {:.5} (truth {want})",
            e.id, e.identified, e.std
        );
        if j < 5 {
            assert!(e.std < 0.25 * want.abs(), "{}: σ {} vs {want}", e.id, e.std);
        }
        assert!(
            (e.identified - want).abs() < 4.0 * e.std,
            "{}: identified {} ± {}, truth {want}",
            e.id,
            e.identified,
            e.std
        );
        recovered += 1;
    }
    assert_eq!(recovered, accepted.len());
    // And the point of it all: on fresh poses over the workspace, the calibration with
    // the accepted terms is far closer to the truth than the 31-parameter one.
    let base_fit = identify(&nominal, &obs, &base, &IdentifyOptions::default()).unwrap();
    let fresh = poses(&nominal, 200, &mut rng);
    let (with, without) = (
        mean_error(&fit.model, &truth, &fresh),
        mean_error(&base_fit.model, &truth, &fresh),
    );
    println!("fresh poses: {with:.4} mm with the terms, {without:.4} mm without");
    assert!(with < 0.5 * without, "{with} vs {without}");
}

#[test]
fn without_harmonics_in_the_truth_no_term_is_accepted() {
    // The 31 parameters represent this truth exactly: extra terms can only fit noise, and
    // cross-validation must see that they do not help on held-out points.
    let nominal = common::nominal();
    let truth = truth(false);
    let base = nominal.identified_parameters();
    for seed in [1521, 1522] {
        let mut rng = common::rng(seed);
        let qs = poses(&nominal, 120, &mut rng);
        let obs = observations(&truth, &qs, SIGMA_MM, &mut rng);
        let sel = select(&nominal, &obs, &base);
        assert!(
            sel.accepted().is_empty(),
            "seed {seed}: accepted {:?}; steps {:?}",
            sel.accepted(),
            sel.steps
        );
        assert_eq!(sel.params, base);
        assert_eq!(sel.steps.len(), 1, "{:?}", sel.steps);
        assert_eq!(sel.steps[0].parameters, base.len());
        // The start's held-out RMS is the noise's (√3 σ per point), give or take the fit.
        let noise_rms = 3f64.sqrt() * SIGMA_MM;
        let r = sel.steps[0].cv_rms_mm;
        assert!(
            r > 0.8 * noise_rms && r < 1.3 * noise_rms,
            "{r} vs {noise_rms}"
        );
    }
}

/// Only joint 2 has a once-per-turn error (0.03°): the nominal model, that truth, the 31
/// parameters, 120 point observations over the workspace and the rng after them.
fn one_joint_ripple() -> (
    RobotModel,
    RobotModel,
    Vec<ParamId>,
    Vec<Observation>,
    rand::rngs::StdRng,
) {
    let nominal = common::nominal();
    let mut truth = truth(false);
    truth.joints[1].harmonics_deg = [0.03, -0.025, 0.0, 0.0];
    let base = nominal.identified_parameters();
    let mut rng = common::rng(1523);
    let qs = poses(&nominal, 120, &mut rng);
    let obs = observations(&truth, &qs, SIGMA_MM, &mut rng);
    (nominal, truth, base, obs, rng)
}

#[test]
fn one_joint_with_a_ripple_gets_its_terms() {
    // Only joint 2 has a once-per-turn error (0.03°): its pair must be among the
    // accepted, and its value recovered.
    let (nominal, truth, base, obs, _) = one_joint_ripple();
    let sel = select(&nominal, &obs, &base);
    let names: Vec<_> = sel.accepted().iter().map(|p| p.name()).collect();
    println!("accepted {names:?}; steps {:#?}", sel.steps);
    assert!(
        names.contains(&"theta2_sin1") && names.contains(&"theta2_cos1"),
        "{names:?}"
    );
    let fit = identify(&nominal, &obs, &sel.params, &IdentifyOptions::default()).unwrap();
    for e in &fit.estimates {
        if let ParamKind::Harmonic(j, k) = e.id.kind() {
            let want = truth.joints[j].harmonics_deg[k];
            assert!(
                (e.identified - want).abs() < 4.0 * e.std + 1e-4,
                "{}: identified {} ± {}, truth {want}",
                e.id,
                e.identified,
                e.std
            );
        }
    }
}

#[test]
fn bad_cv_options_are_refused_naming_the_field() {
    let nominal = common::nominal();
    let base = nominal.identified_parameters();
    let mut rng = common::rng(1524);
    let qs = poses(&nominal, 40, &mut rng);
    let obs = observations(&truth(true), &qs, SIGMA_MM, &mut rng);
    let cases = [
        (
            CvOptions {
                folds: 1,
                ..CvOptions::default()
            },
            "folds",
        ),
        (
            CvOptions {
                folds: 0,
                ..CvOptions::default()
            },
            "folds",
        ),
        (
            CvOptions {
                min_gain: 1.5,
                ..CvOptions::default()
            },
            "min_gain",
        ),
        (
            CvOptions {
                min_gain: 1.0,
                ..CvOptions::default()
            },
            "min_gain",
        ),
        (
            CvOptions {
                min_gain: -0.1,
                ..CvOptions::default()
            },
            "min_gain",
        ),
        (
            CvOptions {
                min_gain: f64::NAN,
                ..CvOptions::default()
            },
            "min_gain",
        ),
    ];
    for (opts, field) in cases {
        assert!(opts.validate().is_err(), "{opts:?}");
        match select_harmonics(&nominal, &obs, &base, &IdentifyOptions::default(), &opts) {
            Err(CoreError::InvalidOption { name, reason }) => {
                assert_eq!(name, field, "{opts:?}: {reason}");
                assert!(!reason.is_empty());
            }
            other => panic!("{opts:?}: expected InvalidOption, got {other:?}"),
        }
    }
    assert!(CvOptions::default().validate().is_ok());
    // Bad identification options are refused too, before any fit.
    let bad = IdentifyOptions {
        max_iterations: 0,
        ..IdentifyOptions::default()
    };
    match select_harmonics(&nominal, &obs, &base, &bad, &cv()) {
        Err(CoreError::InvalidOption { name, .. }) => assert_eq!(name, "max_iterations"),
        other => panic!("expected InvalidOption, got {other:?}"),
    }
}

/// Held-out RMS (mm) of identifying `params` with K interleaved folds (observation k in
/// fold k mod K), written out here from the definition.
fn cv_rms(nominal: &RobotModel, obs: &[Observation], params: &[ParamId], folds: usize) -> f64 {
    let mut ss = 0.0;
    for f in 0..folds {
        let train: Vec<Observation> = obs
            .iter()
            .enumerate()
            .filter(|(k, _)| k % folds != f)
            .map(|(_, o)| *o)
            .collect();
        let fit = identify(nominal, &train, params, &IdentifyOptions::default()).unwrap();
        let chain = Chain::new(&fit.model);
        for (_, o) in obs.iter().enumerate().filter(|(k, _)| k % folds == f) {
            ss += (o.target - chain.tcp(&o.q).p).norm_squared();
        }
    }
    (ss / obs.len() as f64).sqrt()
}

#[test]
fn pairs_that_do_not_help_are_not_kept() {
    // Only joint 2 has a ripple. By the selection's own criterion (held-out RMS, folds
    // k mod K, written out above) the model with joint 2's pair alone beats the model with
    // every pair by more than min_gain; the selection must then not keep every pair.
    let (nominal, truth, base, obs, mut rng) = one_joint_ripple();
    let mut pair = base.clone();
    pair.extend([
        ParamId::parse("theta2_sin1").unwrap(),
        ParamId::parse("theta2_cos1").unwrap(),
    ]);
    let mut all = base.clone();
    all.extend(harmonic_parameters(&[0, 1, 2, 3, 4, 5]));
    let folds = cv().folds;
    let (cv_pair, cv_all) = (
        cv_rms(&nominal, &obs, &pair, folds),
        cv_rms(&nominal, &obs, &all, folds),
    );
    println!("CV RMS: joint 2's pair {cv_pair:.5} mm, every pair {cv_all:.5} mm");
    assert!(
        cv_pair < cv_all * (1.0 - cv().min_gain),
        "{cv_pair} vs {cv_all}"
    );
    // And the extra terms cost accuracy where it matters: on fresh poses.
    let fresh = poses(&nominal, 300, &mut rng);
    let fit_pair = identify(&nominal, &obs, &pair, &IdentifyOptions::default()).unwrap();
    // The default keeps the block (module docs: on ball data a pair-by-pair choice
    // validated worse); here, with points over the workspace, the block costs little.
    let block = select(&nominal, &obs, &base);
    assert_eq!(block.accepted().len(), 24, "{:?}", block.steps);
    let fit_block = identify(&nominal, &obs, &block.params, &IdentifyOptions::default()).unwrap();
    let e_block = mean_error(&fit_block.model, &truth, &fresh);
    let sel = select_harmonics(
        &nominal,
        &obs,
        &base,
        &IdentifyOptions::default(),
        &CvOptions {
            backward: true,
            ..cv()
        },
    )
    .unwrap();
    let fit_sel = identify(&nominal, &obs, &sel.params, &IdentifyOptions::default()).unwrap();
    let (e_pair, e_sel) = (
        mean_error(&fit_pair.model, &truth, &fresh),
        mean_error(&fit_sel.model, &truth, &fresh),
    );
    println!("fresh poses: {e_pair:.5} mm with joint 2's pair, {e_sel:.5} mm with the selection");
    // Backward elimination minimises the held-out RMS greedily (it does not insist on the
    // fewest terms): joint 2's pair is kept, most of the 11 spurious pairs are dropped,
    // and what it keeps costs little where it matters. (Measured: 2 spurious pairs kept,
    // 9.2 µm on fresh poses against 7.4 µm with joint 2's pair alone. A rule that makes
    // every kept pair pay min_gain gets 7.4 µm here; on the thesis cell's ball data both
    // validate worse than the block — BENCHMARKS.md, "trical's TriCal protocol".)
    let names: Vec<_> = sel.accepted().iter().map(|p| p.name()).collect();
    assert!(
        names.contains(&"theta2_sin1") && names.contains(&"theta2_cos1"),
        "steps {:?}",
        sel.steps
    );
    assert!(names.len() <= 8, "{names:?}");
    assert!(e_sel < 1.5 * e_pair, "{e_sel} vs {e_pair}");
    assert!(e_block < 1.5 * e_pair, "{e_block} vs {e_pair}");
}

#[test]
fn too_little_data_is_refused_with_what_to_do() {
    let nominal = common::nominal();
    let base = nominal.identified_parameters();
    let mut rng = common::rng(1525);
    let qs = poses(&nominal, 14, &mut rng);
    let obs = observations(&truth(true), &qs, SIGMA_MM, &mut rng);
    // 14 points (42 equations) determine the 31 parameters, but with one of 5 folds out
    // (11 points, 33 equations, and fewer directions) the fit of a fold is short: the
    // error names the folds and says what to do.
    let sel = select_harmonics(&nominal, &obs, &base, &IdentifyOptions::default(), &cv());
    assert!(
        identify(&nominal, &obs, &base, &IdentifyOptions::default()).is_ok(),
        "the starting parameters must be determined on all 14 points for this case"
    );
    match sel {
        Err(CoreError::InvalidOption { name, reason }) => {
            assert_eq!(name, "folds");
            assert!(reason.contains("fewer folds"), "{reason}");
        }
        other => panic!("expected InvalidOption(folds), got {other:?}"),
    }
    // 8 points cannot determine 31 parameters at all: the identification's own error.
    match select_harmonics(
        &nominal,
        &obs[..8],
        &base,
        &IdentifyOptions::default(),
        &cv(),
    ) {
        Err(CoreError::TooFewMeasurements {
            equations,
            parameters,
        }) => assert_eq!((equations, parameters), (24, 31)),
        other => panic!("expected TooFewMeasurements, got {other:?}"),
    }
    // No data at all: an error, not a NaN RMS.
    assert!(select_harmonics(&nominal, &[], &base, &IdentifyOptions::default(), &cv()).is_err());
}

#[test]
fn a_non_finite_observation_is_refused_not_selected_around() {
    let nominal = common::nominal();
    let base = nominal.identified_parameters();
    let mut rng = common::rng(1526);
    let qs = poses(&nominal, 60, &mut rng);
    let mut obs = observations(&truth(true), &qs, SIGMA_MM, &mut rng);
    obs[17].target.y = f64::NAN;
    match select_harmonics(&nominal, &obs, &base, &IdentifyOptions::default(), &cv()) {
        Err(CoreError::NotFinite { .. }) => {}
        other => panic!("expected NotFinite, got {other:?}"),
    }
}

#[test]
fn the_selection_is_deterministic() {
    let nominal = common::nominal();
    let base = nominal.identified_parameters();
    let mut rng = common::rng(1527);
    let qs = poses(&nominal, 80, &mut rng);
    let obs = observations(&truth(true), &qs, SIGMA_MM, &mut rng);
    let a = select(&nominal, &obs, &base);
    let b = select(&nominal, &obs, &base);
    assert_eq!(a, b);
}

#[test]
fn on_the_thesis_ball_poses_the_terms_pay_over_the_workspace() {
    // The case: TriCal's 80 centred poses at the four balls (indicator noise
    // 3 µm per axis), the workspace judged on fresh poses everywhere. With the ripple in
    // the truth the accepted terms must cut the error over the workspace; without it,
    // nothing is accepted.
    use trical_core::observation::ball_observations;
    use trical_core::sim::{self, Noise, PoseSpread};
    let art = trical_core::Artifact::from_toml_str(
        &std::fs::read_to_string(common::data("artifacts/thesis-4ball.toml")).unwrap(),
    )
    .unwrap();
    let nominal = common::nominal();
    let base = nominal.identified_parameters();
    let opts = IdentifyOptions::default();
    for (harmonics, seed) in [(true, 1528), (false, 1529)] {
        let truth = truth(harmonics);
        let meas =
            sim::ball_measurements(&truth, &art, 20, &PoseSpread::default(), &Noise::NONE, seed)
                .unwrap();
        assert_eq!(meas.len(), 80);
        let mut rng = common::rng(seed);
        let normal = Normal::new(0.0, 0.003).unwrap();
        let noisy: Vec<_> = meas
            .iter()
            .map(|m| {
                let mut m = *m;
                for a in 0..3 {
                    m.r[a] += normal.sample(&mut rng);
                }
                m
            })
            .collect();
        let obs = ball_observations(&art, &noisy, 0.01).unwrap();
        let sel = select_harmonics(&nominal, &obs, &base, &opts, &cv()).unwrap();
        let fresh = poses(&nominal, 300, &mut rng);
        let with = identify(&nominal, &obs, &sel.params, &opts).unwrap();
        let without = identify(&nominal, &obs, &base, &opts).unwrap();
        let (e_with, e_without) = (
            mean_error(&with.model, &truth, &fresh),
            mean_error(&without.model, &truth, &fresh),
        );
        println!(
            "harmonics {harmonics}: {} terms, fresh poses {e_with:.4} mm vs {e_without:.4} mm",
            sel.accepted().len()
        );
        if harmonics {
            assert!(!sel.accepted().is_empty(), "{:?}", sel.steps);
            assert!(e_with < 0.2 * e_without, "{e_with} vs {e_without}");
        } else {
            assert!(sel.accepted().is_empty(), "{:?}", sel.steps);
            assert_eq!(sel.params, base);
        }
    }
}
