//! The accuracy objective (I-optimality): the Woodbury scores against full
//! recomputation, the exchange never raising the objective and keeping every ball's
//! count, and — independently of the linear algebra — a Monte Carlo of identifications
//! from noisy measurements at the planned poses, whose error at the validation poses the
//! accuracy plan lowers against the O1 plan.

use crate::common;

use nalgebra::DMatrix;
use rand::Rng;
use trical_core::accuracy::{add_gains, improve, mean_variance, variance_weights};
use trical_core::observation::ball_observations;
use trical_core::plan::{self, Objective, PlanOptions};
use trical_core::sim::{self, Noise};
use trical_core::{Chain, IdentifyOptions, Joints, identify};

fn random_weights(m: usize, seed: u64) -> DMatrix<f64> {
    let mut rng = common::rng(seed);
    // Validation blocks that weigh some parameters far more than others.
    let blocks: Vec<f64> = (0..3 * m * 40)
        .map(|k| rng.random_range(-1.0..1.0) * if k % m < 3 { 5.0 } else { 0.3 })
        .collect();
    variance_weights(&blocks, m).unwrap()
}

#[test]
fn woodbury_gains_equal_full_recomputation() {
    let (pool, w) = (common::random_pool(200, 10, 2, 1), random_weights(10, 2));
    let sel: Vec<usize> = (0..30).collect();
    let base = mean_variance(&pool, &sel, &w).unwrap();
    let gains = add_gains(&pool, &sel, &w).unwrap();
    for i in 30..200 {
        let mut s = sel.clone();
        s.push(i);
        let full = base - mean_variance(&pool, &s, &w).unwrap();
        assert!(
            (gains[i] - full).abs() < 1e-9 * (1.0 + full.abs()),
            "{i}: {} vs {full}",
            gains[i]
        );
        assert!(full > 0.0, "adding a pose never raises the variance");
    }
    // The objective is the mean trace of the TCP covariance: trace(W M⁻¹) by hand.
    let mut m = DMatrix::<f64>::zeros(10, 10);
    for &i in &sel {
        let b = DMatrix::from_row_slice(3, 10, &pool.blocks[30 * i..30 * (i + 1)]);
        m += b.transpose() * b;
    }
    let by_hand = (&w * m.try_inverse().unwrap()).trace();
    assert!((by_hand - base).abs() < 1e-12 * base, "{by_hand} vs {base}");
}

#[test]
fn the_exchange_never_raises_the_objective_and_keeps_each_balls_count() {
    let (pool, w) = (common::random_pool(600, 12, 3, 3), random_weights(12, 4));
    let start: Vec<usize> = (0..45).collect();
    let a = improve(&pool, &start, &w, 500).unwrap();
    assert!(a.exchanges > 0);
    assert!(a.variance < 0.8 * a.start_variance, "{a:?}");
    assert!((a.variance - mean_variance(&pool, &a.poses, &w).unwrap()).abs() < 1e-9);
    assert!((a.start_variance - mean_variance(&pool, &start, &w).unwrap()).abs() < 1e-9);
    for g in 0..3 {
        let count = |s: &[usize]| s.iter().filter(|&&i| pool.group[i] == g).count();
        assert_eq!(count(&a.poses), count(&start));
    }
    let mut sorted = a.poses.clone();
    sorted.sort();
    sorted.dedup();
    assert_eq!(sorted.len(), a.poses.len(), "no pose twice");
    // A singular start is refused, not guessed around.
    assert!(improve(&pool, &start[..3], &w, 10).is_err());
    let wrong = DMatrix::<f64>::identity(5, 5);
    assert!(improve(&pool, &start, &wrong, 10).is_err());
}

#[test]
fn planning_for_accuracy_lowers_the_simulated_error_where_the_user_works() {
    let nominal = common::nominal();
    let art = common::thesis_artifact();
    let cell = common::thesis_cell();
    // Where the user works: a box in front of the robot, low and to one side (not the
    // artifact's volume), drawn inside the limits.
    let chain = Chain::new(&nominal);
    let mut rng = common::rng(11);
    let validation: Vec<Joints> = (0..60)
        .map(|_| {
            let mut q = common::random_q(&chain, &mut rng, 0.2);
            q[0] = rng.random_range(0.6..1.2);
            q
        })
        .collect();
    let o = PlanOptions {
        pool_orientations: 1200,
        per_ball: 6,
        ..PlanOptions::default()
    };
    let p_o1 = plan::plan(&nominal, &art, &cell, &o, &mut |_, _, _| {}).unwrap();
    let p_acc = plan::plan_with_objective(
        &nominal,
        &art,
        &cell,
        &o,
        Objective::Accuracy,
        Some(&validation),
        &mut |_, _, _| {},
    )
    .unwrap();
    let (before, after, _) = p_acc.accuracy.unwrap();
    assert!(after < before, "{before} -> {after}");
    assert!(p_o1.accuracy.is_none());
    assert!(
        plan::plan_with_objective(
            &nominal,
            &art,
            &cell,
            &o,
            Objective::Accuracy,
            None,
            &mut |_, _, _| {}
        )
        .is_err()
    );
    // Monte Carlo: the exact robot, indicator and encoder noise only; identify from the
    // nominal model at each plan's poses, score the TCP error at the validation poses.
    let noise = Noise {
        joint_deg: 1e-3,
        indicator_mm: 2e-3,
        tracker_mm: 0.0,
    };
    let params = nominal.identified_parameters();
    let msq = |p: &plan::Plan| {
        let poses: Vec<(u32, Joints)> = p.poses.iter().map(|(b, c)| (*b, c.probe)).collect();
        let mut sum = 0.0;
        for seed in 0..24 {
            let meas =
                sim::ball_measurements_at(&nominal, &nominal, &art, &poses, &noise, seed).unwrap();
            let obs = ball_observations(&art, &meas, 2e-3).unwrap();
            let id = identify(&nominal, &obs, &params, &IdentifyOptions::default()).unwrap();
            let est = Chain::new(&id.model);
            for q in &validation {
                sum += (est.tcp(q).p - chain.tcp(q).p).norm_squared();
            }
        }
        sum / (24.0 * validation.len() as f64)
    };
    let (e_o1, e_acc) = (msq(&p_o1), msq(&p_acc));
    assert!(
        e_acc < 0.85 * e_o1,
        "mean squared error {e_acc:.3e} vs O1 {e_o1:.3e} mm²"
    );
}
