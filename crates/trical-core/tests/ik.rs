//! Inverse kinematics: FK(IK(T)) = T for every solution, and the known configuration is found.

use crate::common;

use std::f64::consts::{PI, TAU};

use trical_core::{Chain, CoreError, Frame, Workspace};

fn same_mod_turn(a: f64, b: f64) -> bool {
    let d = (a - b).rem_euclid(TAU);
    d.min(TAU - d) < 1e-8
}

#[test]
fn analytic_ik_round_trips_1000_random_poses_and_finds_the_known_configuration() {
    let model = common::nominal();
    let chain = Chain::new(&model);
    assert!(chain.is_analytic());
    let mut ws = Workspace::new();
    let mut rng = common::rng(10);
    let mut checked = 0;
    let mut total_solutions = 0;
    while checked < 1000 {
        let q = common::random_q(&chain, &mut rng, 0.02);
        // Stay clear of the wrist singularity (q5 = 0) so the configuration is defined.
        if q[4].abs() < 0.02 {
            continue;
        }
        let target = chain.fk(&q, &mut ws);
        let sols = match chain.ik_analytic(&target) {
            Ok(s) => s,
            Err(CoreError::Singular { .. }) => continue,
            Err(e) => panic!("q {q:?}: {e}"),
        };
        for s in sols.iter() {
            assert!(chain.within_limits(&s.q));
            let t = chain.fk(&s.q, &mut ws);
            let (dp, dr) = t.distance(&target);
            assert!(
                dp < 1e-9 && dr < 1e-9,
                "q {q:?} sol {:?}: {dp} mm {dr} rad",
                s.q
            );
            assert_eq!(chain.configuration(&s.q).unwrap(), s.config);
        }
        let config = chain.configuration(&q).unwrap();
        let s = sols
            .with_config(config)
            .unwrap_or_else(|| panic!("configuration {config} of {q:?} not among the solutions"));
        assert!(
            s.q.iter().zip(&q).all(|(a, b)| same_mod_turn(*a, *b)),
            "{:?} vs {q:?}",
            s.q
        );
        total_solutions += sols.len();
        checked += 1;
    }
    // The KR6 reaches most poses in several configurations.
    assert!(total_solutions > 2 * checked, "{total_solutions}");
}

#[test]
fn every_configuration_appears_somewhere() {
    let chain = Chain::new(&common::nominal());
    let mut ws = Workspace::new();
    let mut rng = common::rng(11);
    let mut seen = std::collections::HashSet::new();
    for _ in 0..2000 {
        let q = common::random_q(&chain, &mut rng, 0.05);
        if let Ok(s) = chain.ik_analytic(&chain.fk(&q, &mut ws)) {
            seen.extend(s.iter().map(|s| s.config));
        }
    }
    assert_eq!(seen.len(), 8, "{seen:?}");
}

#[test]
fn home_pose_is_front_elbow_up() {
    let chain = Chain::new(&common::nominal());
    let home = [0.0, -PI / 2.0, PI / 2.0, 0.0, 0.3, 0.0];
    let c = chain.configuration(&home).unwrap();
    assert_eq!(c.to_string(), "front/up/noflip");
}

#[test]
fn numerical_ik_converges_on_the_calibrated_model() {
    let model = common::thesis();
    let chain = Chain::new(&model);
    assert!(!chain.is_analytic());
    let mut ws = Workspace::new();
    let mut rng = common::rng(12);
    for _ in 0..2000 {
        let q = common::random_q(&chain, &mut rng, 0.01);
        let target = chain.fk(&q, &mut ws);
        // The wrist centre this close to axis 1 is the shoulder singularity.
        let wc = ws.frames[4].p - chain.base.p;
        if wc.x.hypot(wc.y) < 1.0 || q[4].abs() < 1e-3 {
            continue;
        }
        let sols = chain.ik(&target).unwrap_or_else(|e| panic!("q {q:?}: {e}"));
        for s in sols.iter() {
            let (dp, dr) = chain.fk(&s.q, &mut ws).distance(&target);
            assert!(dp < 1e-9 && dr < 1e-9, "{dp} {dr}");
            assert_eq!(chain.configuration(&s.q).unwrap(), s.config);
        }
        // The configuration of q is found, and it is q (up to whole turns).
        let config = chain.configuration(&q).unwrap();
        let s = sols
            .with_config(config)
            .unwrap_or_else(|| panic!("configuration {config} of {q:?} not among the solutions"));
        assert!(
            s.q.iter().zip(&q).all(|(a, b)| same_mod_turn(*a, *b)),
            "{:?} vs {q:?}",
            s.q
        );
    }
}

#[test]
fn unreachable_and_singular_targets_are_errors_not_nan() {
    let chain = Chain::new(&common::nominal());
    let far = Frame::translation(5000.0, 0.0, 0.0);
    assert!(matches!(chain.ik(&far), Err(CoreError::Unreachable { .. })));
    // The wrist centre on axis 1: shoulder singularity. Put the TCP so that the wrist
    // centre is straight above the base (in F0: x = y = 0).
    let mut model = common::nominal();
    model.base = Default::default();
    model.tool = Default::default();
    let c = Chain::new(&model);
    // z6 down: the flange (wc + d6·z6, d6 = −80) 80 mm above the wrist centre at (0, 0, 900).
    let r = trical_core::frame::rot_y(PI);
    let t = Frame::new(r, nalgebra::Vector3::new(0.0, 0.0, 980.0));
    let z6 = t.r.column(2);
    assert!((t.p - z6 * -80.0 - nalgebra::Vector3::new(0.0, 0.0, 900.0)).norm() < 1e-9);
    assert!(matches!(
        c.ik(&t),
        Err(CoreError::Singular { kind: "shoulder" })
    ));
    let nan = Frame::translation(f64::NAN, 0.0, 0.0);
    assert!(matches!(c.ik(&nan), Err(CoreError::NotFinite { .. })));
    // The wrist straight: axes 4 and 6 aligned (q5 = 0) is a wrist singularity.
    let t = c.tcp(&[0.3, -1.2, 1.5, 0.4, 0.0, 0.2]);
    let e = c.ik(&t);
    // The other elbow/shoulder branches are regular, so solutions may exist; but none of
    // them is the singular branch and none is NaN.
    if let Ok(s) = e {
        assert!(s.iter().all(|s| s.q.iter().all(|v| v.is_finite())));
        assert!(s.iter().all(|s| s.q[4].abs() > 1e-6));
    }
}

#[test]
fn every_solution_is_found_again_from_each_other() {
    // Each solution, fed back through FK, reproduces the same set of solutions.
    let chain = Chain::new(&common::nominal());
    let mut ws = Workspace::new();
    let q = [0.4, -1.1, 1.3, 0.7, 0.9, -0.5];
    let target = chain.fk(&q, &mut ws);
    let sols = chain.ik(&target).unwrap();
    for s in sols.iter() {
        let again = chain.ik(&chain.fk(&s.q, &mut ws)).unwrap();
        assert_eq!(again.len(), sols.len());
    }
}

#[test]
fn nearest_turn_moves_to_the_equivalent_closest_to_a_reference() {
    let chain = Chain::new(&common::nominal());
    let q = [0.0, -1.0, 1.0, 3.0, 0.5, 3.0];
    let reference = [0.0, -1.0, 1.0, -3.0, 0.5, -3.5];
    let n = trical_core::ik::nearest_turn(&chain, &q, &reference);
    assert!((n[5] - (3.0 - TAU)).abs() < 1e-12);
    // Joint 4 (±185°) cannot reach 3 − 2π: it stays where it is.
    assert_eq!(n[3], 3.0);
    assert!(chain.within_limits(&n));
}

#[test]
fn a_target_just_beyond_the_calibrated_arms_reach_is_unreachable_not_a_convergence_failure() {
    // The thesis model (compliance: numerical IK). Stretch the arm: the q3 that puts the
    // wrist centre farthest from the shoulder (axis 2), found by scanning FK.
    let chain = Chain::new(&common::thesis());
    let mut ws = Workspace::new();
    let mut reach = |q3: f64| {
        chain.fk(&[0.2, -0.6, q3, 0.3, 0.8, 0.1], &mut ws);
        (ws.frames[4].p - ws.frames[2].p).norm()
    };
    let q3 = (0..=20_000)
        .map(|k| -0.5 + 1.0 * f64::from(k) / 20_000.0)
        .max_by(|a, b| reach(*a).total_cmp(&reach(*b)))
        .unwrap();
    let q = [0.2, -0.6, q3, 0.3, 0.8, 0.1];
    let at_edge = chain.fk(&q, &mut ws);
    let out = (ws.frames[4].p - ws.frames[2].p).normalize();
    // 2 mm farther out, same orientation: the wrist centre is 2 mm beyond its reach.
    let beyond = Frame::new(at_edge.r, at_edge.p + out * 2.0);
    match chain.ik(&beyond) {
        Err(CoreError::Unreachable { reason }) => assert!(reason.contains("edge"), "{reason}"),
        other => panic!("expected Unreachable, got {other:?}"),
    }
    // 2 mm inward it is reachable again.
    let inside = Frame::new(at_edge.r, at_edge.p - out * 2.0);
    assert!(chain.ik(&inside).is_ok());
}
