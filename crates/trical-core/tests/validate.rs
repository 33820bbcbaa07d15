//! Validation: error statistics, rigid registration, ISO 9283 AP/RP.

use crate::common;

use nalgebra::{Matrix3, Vector3};
use rand_distr::{Distribution, Normal};
use trical_core::frame::rotation_angle;
use trical_core::validate::{
    best_fit_rigid, iso9283, pose_accuracy_repeatability, position_errors, stats,
};
use trical_core::{Chain, CoreError, Frame, PointMeasurement};

#[test]
fn stats_match_a_hand_computation() {
    // 1, 2, 3, 6: mean 3, deviations -2 -1 0 3 → Σd² = 14, sample var 14/3;
    // Σx² = 1 + 4 + 9 + 36 = 50 → rms √12.5.
    let s = stats(&[1.0, 2.0, 3.0, 6.0]);
    assert_eq!(s.n, 4);
    assert!((s.mean - 3.0).abs() < 1e-15);
    assert_eq!(s.max, 6.0);
    assert!((s.std - (14.0f64 / 3.0).sqrt()).abs() < 1e-14);
    assert!((s.rms - 12.5f64.sqrt()).abs() < 1e-14);
    let one = stats(&[2.5]);
    assert_eq!(
        (one.n, one.mean, one.max, one.std, one.rms),
        (1, 2.5, 2.5, 0.0, 2.5)
    );
    assert_eq!(stats(&[]).n, 0);
}

#[test]
fn position_errors_vanish_on_noise_free_points_of_the_same_model() {
    let model = common::thesis();
    let chain = Chain::new(&model);
    let mut rng = common::rng(7);
    let points: Vec<PointMeasurement> = (0..50)
        .map(|_| {
            let q = common::random_q(&chain, &mut rng, 0.1);
            let p = chain.tcp(&q).p;
            PointMeasurement {
                q,
                xyz: [p[0], p[1], p[2]],
            }
        })
        .collect();
    let e = position_errors(&model, &points);
    assert_eq!(e.len(), 50);
    assert!(e.iter().all(|&x| x < 1e-9), "{e:?}");
    // The nominal model is off by millimetres on the same points.
    let s = stats(&position_errors(&common::nominal(), &points));
    assert!(s.mean > 1.0, "{s:?}");
}

#[test]
fn registration_recovers_a_known_transform_from_noisy_nests() {
    let truth = Frame::from_xyz_zyx([1200.0, -350.0, 80.0], [0.7, -0.2, 0.4]);
    let from = [
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(1500.0, 0.0, 20.0),
        Vector3::new(0.0, 1200.0, -10.0),
        Vector3::new(700.0, 600.0, 900.0),
    ];
    let sigma = 0.01;
    let normal = Normal::new(0.0, sigma).unwrap();
    let mut rng = common::rng(3);
    let to: Vec<Vector3<f64>> = from
        .iter()
        .map(|f| truth.transform_point(f) + Vector3::from_fn(|_, _| normal.sample(&mut rng)))
        .collect();
    let (fit, res) = best_fit_rigid(&from, &to).unwrap();
    assert!((fit.r.determinant() - 1.0).abs() < 1e-12);
    // Expected precision: the rotation's covariance is σ²·M⁻¹ with
    // M = Σ (|dᵢ|² I − dᵢ dᵢᵀ) (dᵢ about the centroid); the translation at the centroid has
    // σ/√n per axis. Allow 5 standard deviations.
    let c = from.iter().sum::<Vector3<f64>>() / from.len() as f64;
    let m = from.iter().fold(Matrix3::zeros(), |a, f| {
        let d = f - c;
        a + Matrix3::identity() * d.norm_squared() - d * d.transpose()
    });
    let lambda_min = m.symmetric_eigenvalues().min();
    let rot_tol = 5.0 * sigma / lambda_min.sqrt();
    let pos_tol = 5.0 * sigma * (3.0 / from.len() as f64).sqrt();
    assert!(rot_tol < 1e-4, "the nests are poorly spread: {rot_tol}");
    let angle = rotation_angle(&(fit.r.transpose() * truth.r));
    assert!(
        angle < rot_tol,
        "rotation off by {angle} rad (tol {rot_tol})"
    );
    let dc = (fit.transform_point(&c) - truth.transform_point(&c)).norm();
    assert!(dc < pos_tol, "centroid off by {dc} mm (tol {pos_tol})");
    assert_eq!(res.len(), 4);
    assert!(res.iter().all(|&r| r < 5.0 * sigma), "{res:?}");
    // Noise-free: exact.
    let exact: Vec<_> = from.iter().map(|f| truth.transform_point(f)).collect();
    let (fit, res) = best_fit_rigid(&from, &exact).unwrap();
    assert!(rotation_angle(&(fit.r.transpose() * truth.r)) < 1e-12);
    assert!((fit.p - truth.p).norm() < 1e-9);
    assert!(res.iter().all(|&r| r < 1e-9));
}

#[test]
fn registration_gives_a_proper_rotation_for_mirrored_data() {
    // Mirrored targets: the best proper rotation, never a reflection.
    let from = [
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(100.0, 0.0, 0.0),
        Vector3::new(0.0, 100.0, 0.0),
        Vector3::new(0.0, 0.0, 100.0),
    ];
    let to: Vec<_> = from
        .iter()
        .map(|f| Vector3::new(f[0], f[1], -f[2]))
        .collect();
    let (fit, res) = best_fit_rigid(&from, &to).unwrap();
    assert!((fit.r.determinant() - 1.0).abs() < 1e-12);
    assert!(res.iter().any(|&r| r > 1.0));
}

#[test]
fn registration_refuses_too_few_collinear_or_non_finite_points() {
    let a = [Vector3::new(0.0, 0.0, 0.0), Vector3::new(1.0, 0.0, 0.0)];
    let e = best_fit_rigid(&a, &a).unwrap_err();
    assert!(e.to_string().contains("at least 3"), "{e}");
    let line: Vec<_> = (0..5)
        .map(|k| Vector3::new(k as f64 * 100.0, k as f64 * 50.0, -(k as f64)))
        .collect();
    let e = best_fit_rigid(&line, &line).unwrap_err();
    assert!(e.to_string().contains("collinear"), "{e}");
    let same = [Vector3::new(5.0, 5.0, 5.0); 3];
    assert!(best_fit_rigid(&same, &same).is_err());
    let mut bad = line.clone();
    bad[2] = Vector3::new(0.0, 300.0, 0.0);
    bad[1][0] = f64::NAN;
    assert!(matches!(
        best_fit_rigid(&bad, &line),
        Err(CoreError::NotFinite { .. })
    ));
    assert!(best_fit_rigid(&line[..3], &line[..4]).is_err());
}

#[test]
fn iso_ap_rp_match_a_hand_computation() {
    // Attained (1,0,0), (−1,0,0), (0,2,0), (0,−2,0) around commanded (0,0,1):
    // mean (0,0,0) → AP = 1; l = 1,1,2,2 → mean 1.5, sample std √(4·0.25/3) = √(1/3);
    // RP = 1.5 + 3·√(1/3) = 1.5 + √3.
    let att = [
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(-1.0, 0.0, 0.0),
        Vector3::new(0.0, 2.0, 0.0),
        Vector3::new(0.0, -2.0, 0.0),
    ];
    let (ap, rp) = pose_accuracy_repeatability(Vector3::new(0.0, 0.0, 1.0), &att);
    assert!((ap - 1.0).abs() < 1e-15);
    assert!((rp - (1.5 + 3f64.sqrt())).abs() < 1e-14, "{rp}");
    let (ap, rp) = pose_accuracy_repeatability(Vector3::zeros(), &[]);
    assert!(ap.is_nan() && rp.is_nan());
}

#[test]
fn iso9283_groups_repeated_poses() {
    let model = common::thesis();
    let chain = Chain::new(&model);
    let q1 = [0.1, -1.2, 1.0, 0.2, 0.5, -0.3];
    let q2 = [0.4, -1.0, 1.3, -0.2, 0.8, 0.6];
    let p1 = chain.tcp(&q1).p;
    let p2 = chain.tcp(&q2).p;
    let dx = Vector3::new(0.02, 0.0, 0.0);
    let mut q1b = q1;
    q1b[3] += 5e-10; // within the tolerance: the same pose
    let points = vec![
        (q1, p1 + dx),
        (q2, p2),
        (q1b, p1 - dx),
        ([0.0; 6], Vector3::zeros()), // measured once: left out
        (q2, p2 + Vector3::new(0.0, 0.0, 0.5)),
        (q1, p1 + dx),
    ];
    let poses = iso9283(&points, &model);
    assert_eq!(poses.len(), 2);
    assert_eq!((poses[0].q, poses[0].n), (q1, 3));
    assert_eq!((poses[1].q, poses[1].n), (q2, 2));
    let (ap, rp) = pose_accuracy_repeatability(p1, &[p1 + dx, p1 - dx, p1 + dx]);
    assert!((poses[0].ap - ap).abs() < 1e-12 && (poses[0].rp - rp).abs() < 1e-12);
    assert!((poses[0].commanded - p1).norm() < 1e-12);
    // Pose 2: mean at +0.25 in z → AP 0.25; l = 0.25, 0.25 → RP 0.25.
    assert!((poses[1].ap - 0.25).abs() < 1e-9, "{}", poses[1].ap);
    assert!((poses[1].rp - 0.25).abs() < 1e-9, "{}", poses[1].rp);
}
