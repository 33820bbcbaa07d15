//! Compensation round trip: with the calibrated model as the truth, the unmodified
//! (nominal) controller driven to the fake target puts the TCP on the desired pose.

mod common;

use trical_core::compensate::{fake_joints, fake_target};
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
