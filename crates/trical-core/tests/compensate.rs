//! Compensation round trip: with the calibrated model as the truth, the unmodified
//! (nominal) controller driven to the fake target puts the TCP on the desired pose.

use crate::common;

use trical_core::compensate::{self, PoseFrame, fake_joints, fake_target};
use trical_core::ik::nearest_turn;
use trical_core::{Chain, CoreError, Frame, Joints};

fn max_dist(a: &Joints, b: &Joints) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// The controller: nominal IK of the fake target, the solution of the same configuration
/// as (and nearest to) the joints the compensation planned.
fn controller(nominal: &Chain, fake: &Frame, planned: &Joints) -> Joints {
    let sols = nominal.ik(fake).expect("nominal IK of the fake target");
    let config = nominal.configuration(planned).unwrap();
    sols.iter()
        .filter(|s| s.config == config)
        .map(|s| nearest_turn(nominal, &s.q, planned))
        .min_by(|a, b| max_dist(a, planned).total_cmp(&max_dist(b, planned)))
        .expect("a solution of the planned configuration")
}

#[test]
fn compensated_targets_land_on_the_desired_pose_on_the_true_robot() {
    let truth = Chain::new(&common::thesis());
    let nominal = Chain::new(&common::nominal());
    let mut rng = common::rng(60);
    let mut checked = 0;
    let mut tries = 0;
    while checked < 200 {
        tries += 1;
        assert!(tries < 5000, "too few reachable poses");
        let q = common::random_q(&truth, &mut rng, 0.1);
        // Away from the wrist singularity.
        if q[4].abs() < 0.1 {
            continue;
        }
        let desired = truth.tcp(&q);
        let (fake, qc) = match fake_target(&truth, &nominal, &desired, None) {
            Ok(v) => v,
            Err(CoreError::Singular { .. } | CoreError::OutsideLimits { .. }) => continue,
            Err(e) => panic!("q {q:?}: {e}"),
        };
        let (dp, dr) = truth.tcp(&qc).distance(&desired);
        assert!(dp < 1e-6 && dr < 1e-9, "calibrated IK: {dp} mm {dr} rad");
        let Ok(sols) = nominal.ik(&fake) else {
            continue;
        };
        if sols.is_empty() {
            continue;
        }
        let qn = controller(&nominal, &fake, &qc);
        let (dp, dr) = truth.tcp(&qn).distance(&desired);
        assert!(dp < 1e-6 && dr < 1e-9, "q {q:?}: {dp} mm {dr} rad");
        // With a reference the chosen solution is the nearest one: q itself here.
        let (_, qr) = fake_target(&truth, &nominal, &desired, Some(&q)).unwrap();
        assert!(max_dist(&qr, &q) < 1e-7, "{qr:?} vs {q:?}");
        checked += 1;
    }
}

#[test]
fn joint_targets_reach_the_nominal_meaning_of_the_joints() {
    let truth = Chain::new(&common::thesis());
    let nominal = Chain::new(&common::nominal());
    let mut rng = common::rng(61);
    let mut checked = 0;
    while checked < 100 {
        let q = common::random_q(&nominal, &mut rng, 0.1);
        if q[4].abs() < 0.1 {
            continue;
        }
        let Ok((qc, desired)) = fake_joints(&truth, &nominal, &q) else {
            continue;
        };
        let (dp, dr) = truth.tcp(&qc).distance(&nominal.tcp(&q));
        assert!(dp < 1e-6 && dr < 1e-9, "{dp} mm {dr} rad");
        assert_eq!(desired, nominal.tcp(&q));
        // Nearest q: no other calibrated solution is closer.
        for s in truth.ik(&desired).unwrap().iter() {
            let s = nearest_turn(&truth, &s.q, &q);
            if nominal.configuration(&s).ok() == nominal.configuration(&q).ok() {
                assert!(max_dist(&qc, &q) <= max_dist(&s, &q) + 1e-12);
            }
        }
        checked += 1;
    }
}

#[test]
fn identical_models_leave_targets_unchanged_and_unreachable_is_an_error() {
    let nominal = Chain::new(&common::nominal());
    let q = [0.3, -1.2, 1.4, 0.5, 0.8, -0.4];
    let desired = nominal.tcp(&q);
    let (fake, qc) = fake_target(&nominal, &nominal, &desired, None).unwrap();
    let (dp, dr) = fake.distance(&desired);
    assert!(dp < 1e-9 && dr < 1e-12);
    assert!(max_dist(&qc, &q) < 1e-9);
    let far = Frame::translation(5000.0, 0.0, 0.0);
    assert!(fake_target(&nominal, &nominal, &far, None).is_err());
}

/// The KR 6 R700 sixx data sheet's limit of A1 is ±170°: a joint target at 500° (the
/// turn-equivalent of 140°, which is legal) is refused, naming A1, its value and the
/// limits — never compensated into the legal 140°.
#[test]
fn joint_target_outside_the_limits_is_refused_not_wrapped() {
    let truth = Chain::new(&common::thesis());
    let nominal = Chain::new(&common::nominal());
    let q = [500.0f64, -90.0, 90.0, 0.0, 45.0, 0.0].map(f64::to_radians);
    let err = fake_joints(&truth, &nominal, &q).unwrap_err();
    match err {
        CoreError::JointTargetOutsideLimits {
            joint,
            value_deg,
            min_deg,
            max_deg,
        } => {
            assert_eq!(joint, 1);
            assert!((value_deg - 500.0).abs() < 1e-9);
            assert!((min_deg + 170.0).abs() < 1e-9 && (max_deg - 170.0).abs() < 1e-9);
        }
        e => panic!("{e}"),
    }
    assert!(err_text(&truth, &nominal, &q).contains("A1 = 500"));
    // A5 beyond the data sheet's ±120° by 0.001°: refused too; at the limit: accepted.
    let a5 = |v: f64| [10.0f64, -80.0, 100.0, 20.0, v, -30.0].map(f64::to_radians);
    assert!(matches!(
        fake_joints(&truth, &nominal, &a5(120.001)),
        Err(CoreError::JointTargetOutsideLimits { joint: 5, .. })
    ));
    assert!(fake_joints(&truth, &nominal, &a5(119.0)).is_ok());
    assert!(matches!(
        compensate::fake_joints_deg(&truth, &nominal, &[0.0, -90.0, 90.0, 0.0, 45.0, 500.0]),
        Err(CoreError::JointTargetOutsideLimits { joint: 6, .. })
    ));
}

fn err_text(truth: &Chain, nominal: &Chain, q: &Joints) -> String {
    fake_joints(truth, nominal, q).unwrap_err().to_string()
}

/// Reference joints of a pose target outside the limits are refused the same way: they
/// say which motion was taught, and that motion is illegal.
#[test]
fn reference_joints_outside_the_limits_are_refused() {
    let truth = Chain::new(&common::thesis());
    let nominal = Chain::new(&common::nominal());
    let q = [0.3, -1.2, 1.4, 0.5, 0.8, -0.4];
    let desired = truth.tcp(&q);
    let mut reference = q;
    reference[0] += std::f64::consts::TAU; // 377°: the same pose, beyond ±170°
    assert!(matches!(
        fake_target(&truth, &nominal, &desired, Some(&reference)),
        Err(CoreError::JointTargetOutsideLimits { joint: 1, .. })
    ));
    assert!(fake_target(&truth, &nominal, &desired, Some(&q)).is_ok());
}

/// A pose target reached only with a joint outside the limits: every IK solution is
/// refused (the error is the IK's), none is moved into the limits.
#[test]
fn pose_target_reached_only_outside_the_limits_is_refused() {
    let truth = Chain::new(&common::thesis());
    let nominal = Chain::new(&common::nominal());
    // A5 = 130° (data sheet limit ±120°), the wrist flip giving −130°: both wrist
    // branches are beyond the limits (FK does not look at limits).
    let q = [0.0f64, -90.0, 90.0, 0.0, 130.0, 0.0].map(f64::to_radians);
    let desired = nominal.tcp(&q);
    match fake_target(&truth, &nominal, &desired, None) {
        Err(CoreError::OutsideLimits { .. }) => {}
        Ok((_, qc)) => panic!("compensated into {qc:?}"),
        Err(e) => panic!("{e}"),
    }
}

/// Program numbers (mm, ZYX degrees) relative to the nominal base: the fake target in
/// the same frame, and an unchanged orientation keeps its original angle text values.
#[test]
fn pose_targets_in_program_numbers_relative_to_the_base() {
    let truth = Chain::new(&common::thesis());
    let nominal = Chain::new(&common::nominal());
    let q = [0.3, -1.2, 1.4, 0.5, 0.8, -0.4];
    let world = truth.tcp(&q);
    let local = nominal.base.inverse() * world;
    let a = local.zyx().map(f64::to_degrees);
    let v = [local.p[0], local.p[1], local.p[2], a[0], a[1], a[2]];
    let fp = compensate::fake_pose_deg(&truth, &nominal, &v, PoseFrame::NominalBase, None).unwrap();
    // The calibrated robot at q_deg is on the desired world pose …
    let qc = fp.q_deg.map(f64::to_radians);
    let (dp, dr) = truth.tcp(&qc).distance(&world);
    assert!(dp < 1e-6 && dr < 1e-9, "{dp} {dr}");
    // … and the fake numbers, read relative to the nominal base, are FK_nominal(q).
    let p = fp.pose;
    let fake = nominal.base
        * Frame::from_xyz_zyx([p[0], p[1], p[2]], [p[3], p[4], p[5]].map(f64::to_radians));
    let (dp, dr) = fake.distance(&nominal.tcp(&qc));
    assert!(dp < 1e-6 && dr < 1e-9, "{dp} {dr}");
    // Identical models: the numbers come back (angles exactly, they are kept).
    let same =
        compensate::fake_pose_deg(&nominal, &nominal, &v, PoseFrame::NominalBase, None).unwrap();
    for k in 0..3 {
        assert!((same.pose[k] - v[k]).abs() < 1e-9);
    }
    assert_eq!(&same.pose[3..], &v[3..]);
}

/// The home posture of `data/krl/config_globals.dat` sits on the wrist singularity
/// (A5 = 0), where the analytic IK's branches are ambiguous; compensating it with
/// identical models once moved it to another arm configuration (A2 2.4°, A3 −79°, A5
/// 77°; found by the KRL fuzz target). With identical models every joint target must
/// come back as it was, on and next to the singularity, and with a calibrated model the
/// compensated joints stay next to the target, in its configuration.
#[test]
fn joint_targets_at_the_singular_wrist_stay_in_their_configuration() {
    let nominal = Chain::new(&common::nominal());
    let truth = Chain::new(&common::thesis());
    for a5 in [0.0, 1e-7, -1e-4, 0.5] {
        let q: Joints = [0.0, -90.0, 90.0, 0.0, a5, 0.0].map(f64::to_radians);
        let (qc, _) = fake_joints(&nominal, &nominal, &q).unwrap();
        assert!(max_dist(&qc, &q) < 1e-9, "A5 = {a5}°: {qc:?}");
        let (qt, desired) = fake_joints(&truth, &nominal, &q).unwrap();
        // Same place on the true robot, and the arm (A1–A3) where the model errors put it;
        // on the singularity itself A4 and A6 may turn freely against each other.
        assert!((truth.tcp(&qt).p - desired.p).norm() < 1e-6, "A5 = {a5}°");
        let arm = |v: &Joints| [v[0], v[1], v[2], 0.0, 0.0, 0.0];
        assert!(
            max_dist(&arm(&qt), &arm(&q)) < 1.0_f64.to_radians(),
            "A5 = {a5}°: {qt:?}"
        );
    }
}
