//! IK of arms outside the KR AGILUS layout: the UR closed form (several MDH placements,
//! signs and offsets of UR5e, UR10e and UR5), a calibrated UR by Newton from its
//! projection, and a chain in no analytic family by multi-start Newton.

use crate::common;

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use nalgebra::Vector3;
use rand::Rng;
use trical_core::ik::Family;
use trical_core::{Chain, CoreError, Frame, Link, Workspace};

fn same_mod_turn(a: f64, b: f64) -> bool {
    let d = (a - b).rem_euclid(TAU);
    d.min(TAU - d) < 1e-8
}

/// A chain of the given MDH table (degrees, mm) on the KR6's gravity, ±360° limits.
fn chain_of(alpha_deg: [f64; 6], a: [f64; 6], d: [f64; 6], offset_deg: [f64; 6]) -> Chain {
    let mut c = Chain::new(&common::nominal());
    for i in 0..6 {
        let mut l = Link::new(alpha_deg[i].to_radians(), a[i], 0.0, d[i]);
        l.offset = offset_deg[i].to_radians();
        c.links[i] = l;
    }
    c.limits = [[-TAU, TAU]; 6];
    c.base = Frame::IDENTITY;
    c.tool = Frame::IDENTITY;
    c.has_compliance = false;
    c
}

/// UR5e exactly as UR's published DH table, converted to MDH (d on the same joints).
fn ur5e() -> Chain {
    chain_of(
        [0.0, 90.0, 0.0, 0.0, 90.0, -90.0],
        [0.0, 0.0, -425.0, -392.2, 0.0, 0.0],
        [162.5, 0.0, 0.0, 133.3, 99.7, 99.6],
        [0.0; 6],
    )
}

/// UR10e lengths with every right angle's sign flipped, positive a's, the lateral offset
/// split over joints 2 and 4, θ offsets of ±90° and 180°, a non-trivial base and tool.
fn ur10e_variant() -> Chain {
    let mut c = chain_of(
        [0.0, -90.0, 0.0, 0.0, -90.0, 90.0],
        [0.0, 0.0, 612.7, 571.55, 0.0, 0.0],
        [180.7, 60.0, 0.0, 114.15, 119.85, 116.55],
        [0.0, -90.0, 0.0, -90.0, 0.0, 180.0],
    );
    c.base = Frame::from_xyz_zyx([400.0, -250.0, 80.0], [0.4, 0.05, -0.1]);
    c.tool = Frame::from_xyz_zyx([10.0, -5.0, 150.0], [0.3, -0.2, 0.1]);
    c
}

/// UR5 lengths with α0 = 180° and the parallel axes written as 180°, shoulder offsets
/// a0, a1 and a wrist offset a4 (no longer a UR, still the family), offsets everywhere.
fn ur5_variant() -> Chain {
    let mut c = chain_of(
        [180.0, 90.0, 180.0, 180.0, 90.0, 90.0],
        [20.0, 15.0, 425.0, -392.25, 5.0, 0.0],
        [89.159, 0.0, 10.0, 109.15, 94.65, 82.3],
        [90.0, 0.0, 180.0, 0.0, -90.0, 30.0],
    );
    c.base = Frame::from_xyz_zyx([-100.0, 50.0, 700.0], [PI, 0.0, 0.2]);
    c.tool = Frame::from_xyz_zyx([0.0, 30.0, 90.0], [-0.5, 0.4, 0.0]);
    c
}

fn variants() -> [(&'static str, Chain); 3] {
    [
        ("UR5e", ur5e()),
        ("UR10e variant", ur10e_variant()),
        ("UR5 variant", ur5_variant()),
    ]
}

/// The standard DH transform `Rz(θ) Tz(d) Tx(a) Rx(α)`.
fn dh(theta: f64, d: f64, a: f64, alpha: f64) -> Frame {
    let (st, ct) = theta.sin_cos();
    let (sa, ca) = alpha.sin_cos();
    Frame::new(
        nalgebra::Matrix3::new(ct, -st * ca, st * sa, st, ct * ca, -ct * sa, 0.0, sa, ca),
        Vector3::new(a * ct, a * st, d),
    )
}

#[test]
fn the_ur5e_test_model_is_urs_published_dh_table() {
    // UR's DH parameters of the UR5e (universal-robots.com, "DH parameters for
    // calculations of kinematics and dynamics"), standard DH.
    let d = [162.5, 0.0, 0.0, 133.3, 99.7, 99.6];
    let a = [0.0, -425.0, -392.2, 0.0, 0.0, 0.0];
    let alpha = [FRAC_PI_2, 0.0, 0.0, FRAC_PI_2, -FRAC_PI_2, 0.0];
    let chain = ur5e();
    let mut rng = common::rng(20);
    for _ in 0..100 {
        let q = common::random_q(&chain, &mut rng, 0.0);
        let mut t = Frame::IDENTITY;
        for i in 0..6 {
            t = t * dh(q[i], d[i], a[i], alpha[i]);
        }
        let (dp, dr) = chain.tcp(&q).distance(&t);
        assert!(dp < 1e-9 && dr < 1e-12, "{dp} {dr}");
    }
}

#[test]
fn families_are_detected_from_the_geometry() {
    for (name, c) in variants() {
        assert!(matches!(c.family(), Some(Family::Ur)), "{name}");
        assert!(c.is_analytic(), "{name}");
    }
    let kr6 = Chain::new(&common::nominal());
    assert!(matches!(kr6.family(), Some(Family::SphericalWrist)));
    assert!(generic().family().is_none());
    // A UR with a5 ≠ 0 is in no family, but near one.
    let mut c = ur5e();
    c.links[5] = Link::new(-FRAC_PI_2, 0.5, 0.0, 99.6);
    assert!(c.family().is_none() && !c.is_analytic());
    assert!(c.configuration(&[0.1, -1.0, 1.0, 0.5, 0.7, 0.0]).is_ok());
}

/// Whether q is clear of the UR singularities (so that its configuration is defined):
/// wrist (sin θ4 = 0), elbow (sin θ2 = 0) and shoulder (the wrist point, origin of frame
/// 5, in the plane of axes 0 and 1: x = 0 in frame 1, where front and back meet).
fn regular(c: &Chain, q: &[f64; 6]) -> bool {
    let th = |i: usize| q[i] + c.links[i].offset;
    let mut ws = Workspace::new();
    c.fk(q, &mut ws);
    let p1 = ws.frames[1].inverse().transform_point(&ws.frames[5].p);
    th(4).sin().abs() > 0.02 && th(2).sin().abs() > 0.02 && p1.x.abs() > 5.0
}

#[test]
fn ur_closed_form_round_trips_random_poses_and_finds_the_known_configuration() {
    let mut ws = Workspace::new();
    for (name, chain) in variants() {
        let mut rng = common::rng(21);
        let (mut checked, mut eight) = (0, 0);
        while checked < 400 {
            let q = common::random_q(&chain, &mut rng, 0.0);
            if !regular(&chain, &q) {
                continue;
            }
            let target = chain.fk(&q, &mut ws);
            let sols = match chain.ik_analytic(&target) {
                Ok(s) => s,
                Err(CoreError::Singular { .. }) => continue,
                Err(e) => panic!("{name} q {q:?}: {e}"),
            };
            for s in sols.iter() {
                assert!(chain.within_limits(&s.q) && s.has_config);
                let (dp, dr) = chain.fk(&s.q, &mut ws).distance(&target);
                assert!(dp < 1e-9 && dr < 1e-10, "{name} {q:?} {:?}: {dp} {dr}", s.q);
                assert_eq!(chain.configuration(&s.q).unwrap(), s.config, "{name}");
            }
            let config = chain.configuration(&q).unwrap();
            let s = sols
                .with_config(config)
                .unwrap_or_else(|| panic!("{name}: {config} of {q:?} not found"));
            assert!(
                s.q.iter().zip(&q).all(|(a, b)| same_mod_turn(*a, *b)),
                "{name}: {:?} vs {q:?}",
                s.q
            );
            // Distinct configurations, never two solutions with the same flags.
            let set: std::collections::HashSet<_> = sols.iter().map(|s| s.config).collect();
            assert_eq!(set.len(), sols.len(), "{name}");
            if sols.len() == 8 {
                eight += 1;
            }
            checked += 1;
        }
        // Within ±360° every joint fits: most poses have all 8 configurations.
        assert!(
            eight > checked / 4,
            "{name}: {eight} of {checked} with 8 solutions"
        );
    }
}

#[test]
fn a_generic_ur5e_pose_has_eight_distinct_solutions() {
    let chain = ur5e();
    let q = [0.3, -1.2, 1.4, -0.8, 1.1, 0.5];
    let sols = chain.ik(&chain.tcp(&q)).unwrap();
    assert_eq!(sols.len(), 8);
    for (i, a) in sols.iter().enumerate() {
        for b in sols.iter().skip(i + 1) {
            assert!(a.q.iter().zip(&b.q).any(|(x, y)| !same_mod_turn(*x, *y)));
        }
    }
}

#[test]
fn ur_flags_mean_what_they_say() {
    // Checked on the frames of FK, not on the solver's formulas: front ⇔ the wrist point
    // (origin of frame 5) on the +x side of frame 1; elbow up ⇔ axis 2 above the line
    // from axis 1 to axis 3 in the vertical plane the arm reaches into.
    let mut ws = Workspace::new();
    for (name, chain) in variants() {
        let mut rng = common::rng(22);
        let mut tested = 0;
        for _ in 0..2000 {
            let q = common::random_q(&chain, &mut rng, 0.0);
            if !regular(&chain, &q) {
                continue;
            }
            chain.fk(&q, &mut ws);
            let f0 = chain.base.inverse();
            let at = |k: usize| f0.transform_point(&ws.frames[k].p);
            let c = chain.configuration(&q).unwrap();
            let p1 = ws.frames[1].inverse().transform_point(&ws.frames[5].p);
            assert_eq!(c.shoulder == trical_core::Shoulder::Front, p1.x >= 0.0);
            let (s, e, w) = (at(2), at(3), at(4));
            let n = f0.transform_vector(&ws.frames[2].r.column(2).into_owned());
            let z = Vector3::z();
            let ws_ = w - s;
            let h = ws_ - n * ws_.dot(&n) - z * ws_.dot(&z);
            if h.norm() < 150.0 {
                continue;
            }
            let h = h.normalize();
            let es = e - s;
            let above = ws_.dot(&h) * es.dot(&z) - ws_.dot(&z) * es.dot(&h) > 0.0;
            assert_eq!(c.elbow == trical_core::Elbow::Up, above, "{name} {q:?}");
            tested += 1;
        }
        assert!(tested > 500, "{name} {tested}");
    }
}

/// The UR10e variant with calibration-sized errors: α and β of a few hundredths of a
/// degree (β on the parallel axes), lengths and offsets off by tenths of a mm and
/// hundredths of a degree, a5 ≠ 0, joint compliance with link masses.
fn calibrated_ur() -> Chain {
    let mut c = ur10e_variant();
    let mut rng = common::rng(23);
    for i in 0..6 {
        let l = c.links[i];
        let beta = if i == 2 || i == 3 {
            rng.random_range(-0.05f64..0.05).to_radians()
        } else {
            0.0
        };
        let mut n = Link::new(
            l.alpha + rng.random_range(-0.05f64..0.05).to_radians(),
            l.a + rng.random_range(-0.5..0.5),
            beta,
            l.d + rng.random_range(-0.5..0.5),
        );
        n.offset = l.offset + rng.random_range(-0.05f64..0.05).to_radians();
        n.compliance = 2e-6;
        n.mass = [7.4, 12.9, 4.0, 2.0, 2.0, 0.4][i];
        n.com = Vector3::new(20.0, 0.0, 30.0);
        c.links[i] = n;
    }
    c.links[5] = {
        let l = c.links[5];
        let mut n = Link::new(l.alpha, 0.3, 0.0, l.d);
        n.offset = l.offset;
        n.compliance = l.compliance;
        n.mass = l.mass;
        n.com = l.com;
        n
    };
    c.has_compliance = true;
    c
}

#[test]
fn a_calibrated_ur_is_solved_by_newton_from_its_projection() {
    let chain = calibrated_ur();
    assert!(!chain.is_analytic());
    assert!(matches!(
        chain.analytic_projection().family(),
        Some(Family::Ur)
    ));
    let mut ws = Workspace::new();
    let mut rng = common::rng(24);
    let mut checked = 0;
    while checked < 300 {
        let q = common::random_q(&chain, &mut rng, 0.0);
        if !regular(&chain, &q) {
            continue;
        }
        let target = chain.fk(&q, &mut ws);
        let sols = chain.ik(&target).unwrap_or_else(|e| panic!("q {q:?}: {e}"));
        for s in sols.iter() {
            let (dp, dr) = chain.fk(&s.q, &mut ws).distance(&target);
            assert!(dp < 1e-9 && dr < 1e-10, "{dp} {dr}");
            assert_eq!(chain.configuration(&s.q).unwrap(), s.config);
        }
        let config = chain.configuration(&q).unwrap();
        let s = sols
            .with_config(config)
            .unwrap_or_else(|| panic!("{config} of {q:?} not among the solutions"));
        assert!(
            s.q.iter().zip(&q).all(|(a, b)| same_mod_turn(*a, *b)),
            "{:?} vs {q:?}",
            s.q
        );
        checked += 1;
    }
}

/// An arm in no analytic family: skewed axes (α = 30°, 60°, −45°), offsets everywhere.
fn generic() -> Chain {
    let mut c = chain_of(
        [0.0, 90.0, 30.0, 60.0, 90.0, -45.0],
        [0.0, 50.0, 400.0, 80.0, 30.0, 20.0],
        [300.0, 40.0, -30.0, 350.0, 60.0, 80.0],
        [0.0, 10.0, -20.0, 0.0, 30.0, 0.0],
    );
    c.limits = [[-PI, PI]; 6];
    c.base = Frame::from_xyz_zyx([100.0, 0.0, 50.0], [0.2, 0.0, 0.0]);
    c.tool = Frame::translation(0.0, 0.0, 100.0);
    c
}

#[test]
fn a_chain_in_no_family_is_solved_by_multi_start_newton() {
    let chain = generic();
    assert!(!chain.is_analytic());
    let q0 = [0.1, -0.5, 0.7, 0.3, 1.0, -0.4];
    assert!(matches!(
        chain.configuration(&q0),
        Err(CoreError::NotAnalytic { .. })
    ));
    let mut ws = Workspace::new();
    let mut rng = common::rng(25);
    let (mut found, n) = (0, 40);
    for _ in 0..n {
        let q = common::random_q(&chain, &mut rng, 0.0);
        let target = chain.fk(&q, &mut ws);
        let sols = chain.ik(&target).unwrap_or_else(|e| panic!("q {q:?}: {e}"));
        for s in sols.iter() {
            assert!(!s.has_config && chain.within_limits(&s.q));
            let (dp, dr) = chain.fk(&s.q, &mut ws).distance(&target);
            assert!(dp < 1e-9 && dr < 1e-10, "{dp} {dr}");
        }
        for (i, a) in sols.iter().enumerate() {
            for b in sols.iter().skip(i + 1) {
                assert!(a.q.iter().zip(&b.q).any(|(x, y)| !same_mod_turn(*x, *y)));
            }
        }
        if sols
            .iter()
            .any(|s| s.q.iter().zip(&q).all(|(a, b)| same_mod_turn(*a, *b)))
        {
            found += 1;
        }
    }
    // The seeds reach the joints that made the target in nearly every case (200 of 200
    // when this was written).
    assert!(found >= n * 19 / 20, "{found} of {n}");
}

#[test]
fn bad_targets_are_errors_not_panics_or_nan() {
    let nan = Frame::translation(f64::NAN, 0.0, 0.0);
    let far = Frame::translation(5000.0, 100.0, 0.0);
    for (name, c) in variants()
        .into_iter()
        .chain([("calibrated UR", calibrated_ur()), ("generic", generic())])
    {
        assert!(
            matches!(c.ik(&nan), Err(CoreError::NotFinite { .. })),
            "{name}"
        );
        match c.ik(&far) {
            Err(CoreError::Unreachable { .. } | CoreError::NoConvergence { .. }) => {}
            other => panic!("{name}: {other:?}"),
        }
    }
    let c = ur5e();
    // The wrist point on axis 1 (inside the lateral offset d4 = 133.3 mm): unreachable.
    let t = Frame::new(trical_core::frame::rot_y(PI), Vector3::new(0.0, 0.0, 400.0));
    assert!(matches!(c.ik(&t), Err(CoreError::Unreachable { .. })));
    // Wrist singular (sin θ4 = 0): the tool axis parallel to axes 1–3. Whatever is
    // returned is finite and solves the target.
    let q = [0.3, -1.2, 1.5, 0.4, 0.0, 0.2];
    let t = c.tcp(&q);
    match c.ik(&t) {
        Ok(s) => {
            for s in s.iter() {
                let (dp, dr) = c.tcp(&s.q).distance(&t);
                assert!(dp < 1e-9 && dr < 1e-10, "{dp} {dr}");
            }
        }
        Err(e) => assert!(matches!(e, CoreError::Singular { kind: "wrist" }), "{e}"),
    }
}

#[test]
fn a_calibrated_ur_near_its_wrist_singularity_finds_the_joints_that_made_the_target() {
    // sin θ4 → 0 (down to 0.002, as the KR6's test of θ5 goes down to 0.001): only
    // Σ + ε·θ5 is well defined on the projection; the seeds split over Σ find q.
    let chain = calibrated_ur();
    let mut ws = Workspace::new();
    let mut rng = common::rng(26);
    for k in 0..120 {
        let mut q = common::random_q(&chain, &mut rng, 0.0);
        q[4] = [2e-3, -4e-3, 0.01, -0.03, PI + 5e-3, PI - 0.02][k % 6] - chain.links[4].offset;
        let target = chain.fk(&q, &mut ws);
        let sols = chain.ik(&target).unwrap_or_else(|e| panic!("{q:?}: {e}"));
        for s in sols.iter() {
            let (dp, dr) = chain.fk(&s.q, &mut ws).distance(&target);
            assert!(dp < 1e-9 && dr < 1e-10, "{dp} {dr}");
        }
        assert!(
            sols.iter()
                .any(|s| s.q.iter().zip(&q).all(|(a, b)| same_mod_turn(*a, *b))),
            "{q:?} not found among {:?}",
            sols.iter().map(|s| s.q).collect::<Vec<_>>()
        );
    }
}

#[test]
fn compensation_works_for_a_ur_and_for_a_chain_in_no_family() {
    // The calibrated IK of a desired pose reaches it on the calibrated model, in the
    // nominal configuration where there is one.
    let mut ws = Workspace::new();
    let mut perturbed = generic();
    let offset = perturbed.links[2].offset;
    perturbed.links[2] = Link::new(perturbed.links[2].alpha + 1e-3, 400.3, 0.0, -30.2);
    perturbed.links[2].offset = offset + 2e-4;
    for (nominal, calibrated, flagged) in [
        (ur10e_variant(), calibrated_ur(), true),
        (generic(), perturbed, false),
    ] {
        let mut rng = common::rng(27);
        let mut done = 0;
        for _ in 0..40 {
            let q = common::random_q(&nominal, &mut rng, 0.1);
            // Clear of the singularities, where small errors move the joints far.
            let th = |i: usize| q[i] + nominal.links[i].offset;
            if flagged && (!regular(&nominal, &q) || th(2).sin().abs() < 0.2) {
                continue;
            }
            let desired = nominal.fk(&q, &mut ws);
            let Ok(qc) = trical_core::compensate::calibrated_joints(
                &calibrated,
                &nominal,
                &desired,
                Some(&q),
            ) else {
                continue;
            };
            let (dp, dr) = calibrated.fk(&qc, &mut ws).distance(&desired);
            assert!(dp < 1e-9 && dr < 1e-10, "{dp} {dr}");
            if flagged {
                assert_eq!(
                    calibrated.configuration(&qc).unwrap(),
                    nominal.configuration(&q).unwrap()
                );
            }
            // Calibration-sized errors: the fake pose (nominal FK of the compensated
            // joints) is millimetres from the desired one, not another branch.
            let fake = nominal.fk(&qc, &mut ws);
            assert!((fake.p - desired.p).norm() < 10.0, "{flagged} {q:?} {qc:?}");
            done += 1;
        }
        assert!(done > 30, "{done}");
    }
}
