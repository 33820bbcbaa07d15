//! Transmission errors (`harmonics_deg`, issue 15) against independent references: the
//! closed form θ = q + θoff + s1 sin q + c1 cos q + s2 sin 2q + c2 cos 2q written out here,
//! central finite differences of FK, and the TOML text of the model file.

use crate::common;

use common::{fd_point_column, point};

use std::f64::consts::TAU;

use nalgebra::Vector3;
use rand::Rng;
use rand::rngs::StdRng;
use trical_core::frame::rotation_log;
use trical_core::jacobian::JacobianWorkspace;
use trical_core::params::{N_PARAMS, harmonic_parameters, thesis_model_parameters};
use trical_core::{Chain, CoreError, Link, ParamId, ParamKind, RobotModel, Unit, Workspace};

/// h(q) of coefficients `[s1, c1, s2, c2]` (any unit; the result is in the same unit).
fn closed_form_h(c: &[f64; 4], q: f64) -> f64 {
    c[0] * q.sin() + c[1] * q.cos() + c[2] * (2.0 * q).sin() + c[3] * (2.0 * q).cos()
}

/// Random coefficients in ±`amp` degrees on every joint of `model`.
fn with_random_harmonics(model: &RobotModel, rng: &mut StdRng, amp: f64) -> RobotModel {
    let mut m = model.clone();
    for j in &mut m.joints {
        j.harmonics_deg = std::array::from_fn(|_| rng.random_range(-amp..amp));
    }
    m.validate().unwrap();
    m
}

/// The thesis model with its base tilted (gravity off axis 1: every torque term acts).
fn tilted_thesis() -> RobotModel {
    let mut m = common::thesis();
    m.base.zyx_deg = [5.0, 4.0, -3.0];
    m
}

/// Models without and with compliance, with a tilted base, each with random harmonics.
fn random_models(rng: &mut StdRng, amp: f64) -> Vec<RobotModel> {
    [common::nominal(), common::thesis(), tilted_thesis()]
        .iter()
        .map(|m| with_random_harmonics(m, rng, amp))
        .collect()
}

fn same_mod_turn(a: f64, b: f64, tol: f64) -> bool {
    let d = (a - b).rem_euclid(TAU);
    d.min(TAU - d) < tol
}

// ---------------------------------------------------------------------------------------
// 1. FK
// ---------------------------------------------------------------------------------------

#[test]
fn fk_with_harmonics_equals_fk_with_the_offset_moved_by_h_of_q() {
    let mut rng = common::rng(1501);
    let mut checked = 0;
    for model in random_models(&mut rng, 0.8) {
        let chain = Chain::new(&model);
        assert!(chain.has_harmonics());
        for _ in 0..40 {
            let q = common::random_q(&chain, &mut rng, 0.05);
            // The same robot with no transmission error and θoff + h(q) as its offset, for
            // this pose only.
            let mut frozen = model.clone();
            for (i, j) in frozen.joints.iter_mut().enumerate() {
                j.theta_offset_deg += closed_form_h(&j.harmonics_deg, q[i]);
                j.harmonics_deg = [0.0; 4];
            }
            let fc = Chain::new(&frozen);
            assert!(!fc.has_harmonics());
            let (t, want) = (chain.tcp(&q), fc.tcp(&q));
            let (dp, dr) = t.distance(&want);
            assert!(dp < 1e-9 && dr < 1e-12, "q {q:?}: {dp} mm, {dr} rad");
            // The undeflected joint angle is the closed form.
            for i in 0..6 {
                let j = &model.joints[i];
                let want = q[i]
                    + (j.theta_offset_deg + closed_form_h(&j.harmonics_deg, q[i])).to_radians();
                let got = chain.links[i].joint_angle(q[i]);
                assert!((got - want).abs() < 1e-13, "joint {i}: {got} vs {want}");
            }
            checked += 1;
        }
    }
    assert_eq!(checked, 120);
}

#[test]
fn harmonics_move_the_tcp_by_what_they_are_worth() {
    // The FK check above is not vacuous: 0.5° on cos q of joint 2 moves the TCP by
    // millimetres, exactly as an offset of 0.5° · cos q2 of θ2 does.
    let nominal = common::nominal();
    let q: [f64; 6] = [0.3, -1.2, 0.8, 0.4, 0.9, -0.5];
    let mut h = nominal.clone();
    h.joints[1].harmonics_deg = [0.0, 0.5, 0.0, 0.0];
    let mut off = nominal.clone();
    off.joints[1].theta_offset_deg += 0.5 * q[1].cos();
    let moved = (point(&h, &q, &Vector3::zeros()) - point(&nominal, &q, &Vector3::zeros())).norm();
    assert!(moved > 1.0, "{moved} mm");
    let d = (point(&h, &q, &Vector3::zeros()) - point(&off, &q, &Vector3::zeros())).norm();
    assert!(d < 1e-9, "{d}");
}

#[test]
fn joint_angle_rate_and_basis_are_the_derivatives_of_the_closed_form() {
    let mut rng = common::rng(1502);
    for _ in 0..200 {
        let c: [f64; 4] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
        let off = rng.random_range(-90.0..90.0);
        let mut link = Link::new(0.0, 0.0, 0.0, 0.0);
        link.offset = f64::to_radians(off);
        link.harmonics = c.map(f64::to_radians);
        let q = rng.random_range(-3.0..3.0);
        let hstep = 1e-6;
        let theta = |q: f64| q + (off + closed_form_h(&c, q)).to_radians();
        let fd = (theta(q + hstep) - theta(q - hstep)) / (2.0 * hstep);
        let rate = link.joint_angle_rate(q);
        assert!((rate - fd).abs() < 1e-8, "rate {rate} vs fd {fd}");
        // ∂θ/∂coefficient k is the k-th basis function: sin q, cos q, sin 2q, cos 2q.
        let want = [q.sin(), q.cos(), (2.0 * q).sin(), (2.0 * q).cos()];
        for (k, w) in want.iter().enumerate() {
            assert!((Link::harmonic_basis(q, k) - w).abs() < 1e-15, "k {k}");
        }
    }
}

#[test]
fn reading_of_inverts_joint_angle_even_at_the_largest_coefficients() {
    let mut rng = common::rng(1503);
    let max = trical_core::model::MAX_HARMONIC_DEG;
    for case in 0..500 {
        // Every coefficient at ±MAX (the steepest h' the validation allows) for the first
        // cases, then random ones.
        let c: [f64; 4] = if case < 16 {
            std::array::from_fn(|k| if (case >> k) & 1 == 1 { max } else { -max })
        } else {
            std::array::from_fn(|_| rng.random_range(-max..max))
        };
        let mut link = Link::new(0.0, 0.0, 0.0, 0.0);
        link.offset = rng.random_range(-2.0..2.0);
        link.harmonics = c.map(f64::to_radians);
        let q = rng.random_range(-6.0..6.0);
        let back = link.reading_of(link.joint_angle(q));
        assert!((back - q).abs() < 1e-12, "{c:?} q {q}: {back}");
        let theta = rng.random_range(-6.0..6.0);
        let again = link.joint_angle(link.reading_of(theta));
        assert!((again - theta).abs() < 1e-12, "{c:?} θ {theta}: {again}");
    }
    // Without harmonics it is the plain offset.
    let mut link = Link::new(0.0, 0.0, 0.0, 0.0);
    link.offset = 0.25;
    assert_eq!(link.reading_of(1.0), 0.75);
}

// ---------------------------------------------------------------------------------------
// 2. Point Jacobian
// ---------------------------------------------------------------------------------------

/// Every column of `params` against central differences of FK (outside-unit steps,
/// divided by the internal unit), on `poses` random poses of each model.
fn check_point_jacobian(models: &[RobotModel], params: &[ParamId], poses: usize, seed: u64) {
    let mut jw = JacobianWorkspace::new();
    let mut out = vec![[0.0; 3]; params.len()];
    let mut rng = common::rng(seed);
    for model in models {
        let chain = Chain::new(model);
        for _ in 0..poses {
            let q = common::random_q(&chain, &mut rng, 0.1);
            let r = Vector3::new(
                rng.random_range(-2.0..2.0),
                rng.random_range(-2.0..2.0),
                rng.random_range(-2.0..2.0),
            );
            let p = chain.point_jacobian(&q, &r, params, &mut jw, &mut out);
            assert!((p - point(model, &q, &r)).norm() < 1e-12);
            for (k, &param) in params.iter().enumerate() {
                let fd = fd_point_column(model, param, &q, &r);
                let an = Vector3::from(out[k]);
                let tol = 1e-6 * (1.0 + fd.norm());
                assert!(
                    (fd - an).norm() < tol,
                    "{} ({}): analytic {an:?} vs fd {fd:?} (q {q:?})",
                    param.name(),
                    model.name
                );
            }
        }
    }
}

#[test]
fn harmonic_columns_match_central_differences_from_zero_coefficients() {
    // Where an identification starts: every coefficient 0 (the chain takes the plain
    // path), with and without compliance.
    let models = [common::nominal(), common::thesis(), tilted_thesis()];
    let params = harmonic_parameters(&[0, 1, 2, 3, 4, 5]);
    assert_eq!(params.len(), 24);
    check_point_jacobian(&models, &params, 15, 1504);
}

#[test]
fn every_column_matches_central_differences_with_harmonics_present() {
    // All 72 columns (geometry, compliances, base, tool and the 24 coefficients) on
    // models whose joints all have a transmission error.
    let mut rng = common::rng(1505);
    let models = random_models(&mut rng, 0.5);
    let params: Vec<ParamId> = ParamId::all().collect();
    assert_eq!(params.len(), N_PARAMS);
    check_point_jacobian(&models, &params, 8, 1506);
}

// ---------------------------------------------------------------------------------------
// 3. Joint Jacobian
// ---------------------------------------------------------------------------------------

#[test]
fn joint_jacobian_with_harmonics_matches_central_differences_in_q() {
    let mut rng = common::rng(1507);
    let mut jw = JacobianWorkspace::new();
    for model in random_models(&mut rng, 0.8) {
        let chain = Chain::new(&model);
        for _ in 0..30 {
            let q = common::random_q(&chain, &mut rng, 0.1);
            let j = chain.joint_jacobian(&q, &mut jw);
            for c in 0..6 {
                let h = 1e-6;
                let (mut qp, mut qm) = (q, q);
                qp[c] += h;
                qm[c] -= h;
                let (tp, tm) = (chain.tcp(&qp), chain.tcp(&qm));
                let dp = (tp.p - tm.p) / (2.0 * h);
                let dw = rotation_log(&(tp.r * tm.r.transpose())) / (2.0 * h);
                for k in 0..3 {
                    assert!(
                        (j[(k, c)] - dp[k]).abs() < 1e-5 * (1.0 + dp.norm()),
                        "{}: lin {k},{c}: {} vs {} (q {q:?})",
                        model.name,
                        j[(k, c)],
                        dp[k]
                    );
                    assert!(
                        (j[(k + 3, c)] - dw[k]).abs() < 1e-7,
                        "{}: ang {k},{c}: {} vs {}",
                        model.name,
                        j[(k + 3, c)],
                        dw[k]
                    );
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// 4. IK
// ---------------------------------------------------------------------------------------

/// A few hundredths of a degree on every joint, different per joint and term.
fn small_harmonics(model: &RobotModel) -> RobotModel {
    let mut m = model.clone();
    for (i, j) in m.joints.iter_mut().enumerate() {
        let s = 0.01 * (i as f64 + 1.0);
        j.harmonics_deg = [0.03 - s * 0.2, -0.02 + s * 0.1, 0.015, -0.01 - s * 0.05];
    }
    m.validate().unwrap();
    m
}

fn check_ik_round_trips(model: &RobotModel, seed: u64, poses: usize) {
    let chain = Chain::new(model);
    assert!(chain.has_harmonics());
    assert!(!chain.is_analytic(), "{}", model.name);
    let mut ws = Workspace::new();
    let mut rng = common::rng(seed);
    let mut checked = 0;
    while checked < poses {
        let q = common::random_q(&chain, &mut rng, 0.05);
        // Clear of the wrist singularity (θ5 = 0), where only θ4 + θ6 is defined.
        if q[4].sin().abs() < 0.1 {
            continue;
        }
        let target = chain.fk(&q, &mut ws);
        let sols = chain
            .ik(&target)
            .unwrap_or_else(|e| panic!("{}: q {q:?}: {e}", model.name));
        assert!(!sols.is_empty());
        for s in sols.iter() {
            assert!(chain.within_limits(&s.q));
            let (dp, dr) = chain.fk(&s.q, &mut ws).distance(&target);
            assert!(
                dp < 1e-6 && dr < 1e-9,
                "{}: q {q:?} sol {:?}: {dp} mm {dr} rad",
                model.name,
                s.q
            );
        }
        // The pose came from q: q itself must be among the solutions.
        assert!(
            sols.iter()
                .any(|s| s.q.iter().zip(&q).all(|(a, b)| same_mod_turn(*a, *b, 1e-7))),
            "{}: {q:?} not among {:?}",
            model.name,
            sols.as_slice()
        );
        checked += 1;
    }
}

#[test]
fn ik_of_a_model_with_harmonics_reproduces_the_target() {
    // Without compliance: only the harmonics make the nominal model non-analytic.
    let nominal = common::nominal();
    assert!(Chain::new(&nominal).is_analytic());
    check_ik_round_trips(&small_harmonics(&nominal), 1508, 25);
    // The thesis model: compliance and harmonics.
    check_ik_round_trips(&small_harmonics(&common::thesis()), 1509, 25);
    // Large transmission errors (up to 0.8° per term, near the file's limit of 1°): the
    // seeds of the rigid projection are further off, Newton still gets there.
    let mut rng = common::rng(1512);
    for m in random_models(&mut rng, 0.8).iter().take(2) {
        check_ik_round_trips(m, 1513, 15);
    }
}

#[test]
fn analytic_ik_refuses_a_model_with_harmonics_and_says_why() {
    let chain = Chain::new(&small_harmonics(&common::nominal()));
    let target = chain.tcp(&[0.2, -1.0, 0.5, 0.3, 0.8, 0.1]);
    match chain.ik_analytic(&target) {
        Err(CoreError::NotAnalytic { reason }) => {
            assert!(reason.contains("harmonics_deg"), "{reason}")
        }
        other => panic!("expected NotAnalytic, got {other:?}"),
    }
}

#[test]
fn reading_of_inverts_joint_angle_on_the_model_links() {
    let model = small_harmonics(&common::thesis());
    let chain = Chain::new(&model);
    let mut rng = common::rng(1510);
    for _ in 0..200 {
        let q = common::random_q(&chain, &mut rng, 0.0);
        for (i, l) in chain.links.iter().enumerate() {
            let back = l.reading_of(l.joint_angle(q[i]));
            assert!((back - q[i]).abs() < 1e-12, "joint {i}: {back} vs {}", q[i]);
        }
    }
}

// ---------------------------------------------------------------------------------------
// 5. Model file and parameter names
// ---------------------------------------------------------------------------------------

#[test]
fn a_model_with_harmonics_round_trips_exactly_through_toml() {
    let mut rng = common::rng(1511);
    for model in random_models(&mut rng, 0.9) {
        let text = model.to_toml_string();
        assert_eq!(text.matches("harmonics_deg").count(), 6, "{text}");
        let back = RobotModel::from_toml_str(&text).unwrap();
        assert_eq!(back, model);
        for (a, b) in back.joints.iter().zip(&model.joints) {
            for k in 0..4 {
                assert_eq!(a.harmonics_deg[k].to_bits(), b.harmonics_deg[k].to_bits());
            }
        }
    }
    // One joint only: the key is written for that joint only.
    let mut m = common::nominal();
    m.joints[3].harmonics_deg = [0.0, 0.0, 0.0, -0.0123];
    let text = m.to_toml_string();
    assert_eq!(text.matches("harmonics_deg").count(), 1, "{text}");
    assert_eq!(RobotModel::from_toml_str(&text).unwrap(), m);
}

#[test]
fn a_model_without_harmonics_writes_no_harmonics_key() {
    for m in [common::nominal(), common::thesis()] {
        assert!(m.joints.iter().all(|j| j.harmonics_deg == [0.0; 4]));
        let text = m.to_toml_string();
        assert!(!text.contains("harmonics"), "{text}");
    }
}

/// The nominal model's file with `line` added to the `[[joints]]` table of joint `joint`
/// (1-based).
fn nominal_text_with(joint: usize, line: &str) -> String {
    let text = std::fs::read_to_string(common::data("robots/kr6-r700-sixx.toml")).unwrap();
    let mut out = String::new();
    let mut seen = 0;
    for l in text.lines() {
        out.push_str(l);
        out.push('\n');
        if l.starts_with("[[joints]]") {
            seen += 1;
            if seen == joint {
                out.push_str(line);
                out.push('\n');
            }
        }
    }
    assert_eq!(seen, 6);
    out
}

#[test]
fn harmonics_are_read_from_the_file_text() {
    let text = nominal_text_with(3, "harmonics_deg = [0.01, -0.02, 0.003, 1.0]");
    let m = RobotModel::from_toml_str(&text).unwrap();
    assert_eq!(m.joints[2].harmonics_deg, [0.01, -0.02, 0.003, 1.0]);
    for (i, j) in m.joints.iter().enumerate() {
        if i != 2 {
            assert_eq!(j.harmonics_deg, [0.0; 4]);
        }
    }
    // Through the parameter names too.
    assert_eq!(m.get_by_name("theta3_sin1").unwrap(), 0.01);
    assert_eq!(m.get_by_name("theta3_cos1").unwrap(), -0.02);
    assert_eq!(m.get_by_name("theta3_sin2").unwrap(), 0.003);
    assert_eq!(m.get_by_name("theta3_cos2").unwrap(), 1.0);
}

#[test]
fn out_of_range_or_non_finite_harmonics_are_refused_naming_the_field() {
    for (joint, value) in [
        (1, "[2.0, 0.0, 0.0, 0.0]"),
        (4, "[0.0, 0.0, -1.5, 0.0]"),
        (2, "[nan, 0.0, 0.0, 0.0]"),
        (6, "[0.0, inf, 0.0, 0.0]"),
    ] {
        let text = nominal_text_with(joint, &format!("harmonics_deg = {value}"));
        let err = RobotModel::from_toml_str(&text).unwrap_err();
        let field = format!("joints[{joint}].harmonics_deg");
        match &err {
            CoreError::ModelInvalid { field: f, .. } => assert_eq!(f, &field, "{err}"),
            other => panic!("{value}: expected ModelInvalid, got {other:?}"),
        }
        assert!(err.to_string().contains(&field), "{err}");
    }
    // The wrong number of coefficients is a syntax error, not a panic.
    let text = nominal_text_with(2, "harmonics_deg = [0.1, 0.2]");
    assert!(matches!(
        RobotModel::from_toml_str(&text),
        Err(CoreError::ModelSyntax { .. })
    ));
    // A model built in memory is judged the same way.
    let mut m = common::nominal();
    m.set_by_name("theta5_sin2", 2.0).unwrap();
    match m.validate() {
        Err(CoreError::ModelInvalid { field, .. }) => assert_eq!(field, "joints[5].harmonics_deg"),
        other => panic!("expected ModelInvalid, got {other:?}"),
    }
    assert!(m.set_by_name("theta5_sin2", f64::NAN).is_err());
}

#[test]
fn harmonic_parameter_names_resolve() {
    let p = ParamId::parse("theta3_cos2").unwrap();
    assert_eq!(p.kind(), ParamKind::Harmonic(2, 3));
    assert_eq!(p.unit(), Unit::Deg);
    assert_eq!(N_PARAMS, 72);
    let terms = ["sin1", "cos1", "sin2", "cos2"];
    let mut m = common::nominal();
    for i in 1..=6 {
        for (k, t) in terms.iter().enumerate() {
            let name = format!("theta{i}_{t}");
            let p = ParamId::parse(&name).unwrap();
            assert_eq!(p.kind(), ParamKind::Harmonic(i - 1, k), "{name}");
            assert_eq!(p.name(), name);
            let v = 0.001 * (10 * i + k) as f64;
            m.set_param(p, v).unwrap();
            assert_eq!(m.joints[i - 1].harmonics_deg[k], v, "{name}");
        }
    }
    assert!(ParamId::parse("theta7_sin1").is_err());
    assert!(ParamId::parse("theta3_sin3").is_err());
    let some = harmonic_parameters(&[0, 5]);
    let names: Vec<_> = some.iter().map(|p| p.name()).collect();
    assert_eq!(
        names,
        [
            "theta1_sin1",
            "theta1_cos1",
            "theta1_sin2",
            "theta1_cos2",
            "theta6_sin1",
            "theta6_cos1",
            "theta6_sin2",
            "theta6_cos2"
        ]
    );
}

#[test]
fn the_thesis_model_parameters_are_still_43_without_harmonics() {
    let p = thesis_model_parameters();
    assert_eq!(p.len(), 43);
    assert!(
        !p.iter()
            .any(|p| matches!(p.kind(), ParamKind::Harmonic(..)))
    );
    // And the default identification list is still the thesis' 31.
    let ids = common::nominal().identified_parameters();
    assert_eq!(ids.len(), 31);
    assert!(
        !ids.iter()
            .any(|p| matches!(p.kind(), ParamKind::Harmonic(..)))
    );
}

#[test]
fn configuration_flags_are_those_of_the_joint_angles_with_harmonics() {
    // The reference is the same arm at this pose without harmonics: the offsets moved by
    // h(q) (an analytic model, whose flags are of its true joint angles).
    let mut model = common::nominal();
    model.joints[4].harmonics_deg = [0.0, 0.05, 0.0, 0.0];
    let chain = Chain::new(&model);
    let off5 = model.joints[4].theta_offset_deg.to_radians();
    // θ5 without h is −0.02°, with h (≈ +0.05° near q5 = 0) it is +0.03°: the other wrist.
    let q = [0.3, -1.4, 0.6, 0.7, -off5 - 0.02f64.to_radians(), 0.2];
    let mut frozen = model.clone();
    for (i, j) in frozen.joints.iter_mut().enumerate() {
        j.theta_offset_deg += closed_form_h(&j.harmonics_deg, q[i]);
        j.harmonics_deg = [0.0; 4];
    }
    let want = Chain::new(&frozen).configuration(&q).unwrap();
    let got = chain.configuration(&q).unwrap();
    assert_eq!(got, want, "flags of {q:?}");
}
