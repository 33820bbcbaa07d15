//! Why a TriCal calibration of an arm that sees the artifact over a narrow range of axis 1
//! extrapolates poorly (issue 14, the ABB IRB 2400): the base's tilt and the joint-2
//! offset are told apart only by the motion of axis 1.
//!
//! Independent reference (rigid-body kinematics, no trical output): with q1 held fixed,
//! axis 2 is a fixed line in the world, so a small rotation θ2 about it moves the TCP by a
//! rigid twist — which a small rotation and translation of the base (the six base
//! parameters) reproduces exactly. The scaled point Jacobian of the six base parameters
//! plus θ2 is then rank-deficient (smallest singular value zero to rounding); only
//! varying q1 turns axis 2 and separates them, the more the wider q1 spreads.

use nalgebra::{DMatrix, Vector3};
use trical_core::jacobian::JacobianWorkspace;
use trical_core::{Chain, Joints, ParamId, RobotModel};

fn robot(file: &str) -> RobotModel {
    let path = format!("{}/../../data/robots/{file}", env!("CARGO_MANIFEST_DIR"));
    RobotModel::from_toml_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Deterministic joint values: q1 spread uniformly over ±`q1_half_deg`, the others over
/// the inner half of their limits (a low-discrepancy sequence, no random numbers).
fn poses(chain: &Chain, q1_half_deg: f64, n: usize) -> Vec<Joints> {
    let golden = [
        0.618_034, 0.754_878, 0.569_840, 0.438_744, 0.341_081, 0.265_127,
    ];
    (0..n)
        .map(|i| {
            std::array::from_fn(|k| {
                let u = ((i as f64 + 0.5) * golden[k]).fract() - 0.5; // in [-0.5, 0.5)
                if k == 0 {
                    2.0 * u * q1_half_deg.to_radians()
                } else {
                    let l = chain.limits[k];
                    0.5 * (l[0] + l[1]) + u * 0.5 * (l[1] - l[0])
                }
            })
        })
        .collect()
}

/// Smallest over largest singular value of the column-RMS-scaled point Jacobian of
/// `names` at `qs`.
fn conditioning(model: &RobotModel, qs: &[Joints], names: &[&str]) -> f64 {
    let chain = Chain::new(model);
    let params: Vec<ParamId> = names.iter().map(|n| ParamId::parse(n).unwrap()).collect();
    let mut jw = JacobianWorkspace::new();
    let mut cols = vec![[0.0; 3]; params.len()];
    let mut a = DMatrix::<f64>::zeros(3 * qs.len(), params.len());
    for (i, q) in qs.iter().enumerate() {
        chain.point_jacobian(q, &Vector3::zeros(), &params, &mut jw, &mut cols);
        for (k, c) in cols.iter().enumerate() {
            for r in 0..3 {
                a[(3 * i + r, k)] = c[r];
            }
        }
    }
    for k in 0..a.ncols() {
        let rms = (a.column(k).norm_squared() / a.nrows() as f64).sqrt();
        a.column_mut(k).scale_mut(1.0 / rms);
    }
    let sv = a.singular_values();
    sv.min() / sv.max()
}

const BASE_AND_THETA2: [&str; 7] = [
    "base_x",
    "base_y",
    "base_z",
    "base_alpha",
    "base_beta",
    "base_gamma",
    "theta2",
];

#[test]
fn theta2_is_a_base_tilt_when_axis_1_does_not_move() {
    for file in ["abb-irb2400.toml", "kuka-kr16-2.toml", "ur5e.toml"] {
        let m = robot(file);
        let chain = Chain::new(&m);
        let fixed = conditioning(&m, &poses(&chain, 0.0, 60), &BASE_AND_THETA2);
        eprintln!(
            "{file}: fixed q1 {fixed:e}, ±180° {}",
            conditioning(&m, &poses(&chain, 180.0, 60), &BASE_AND_THETA2)
        );
        assert!(fixed < 1e-9, "{file}: q1 fixed, σmin/σmax = {fixed:e}");
        let full = conditioning(&m, &poses(&chain, 180.0, 60), &BASE_AND_THETA2);
        assert!(full > 0.05, "{file}: q1 over ±180°, σmin/σmax = {full}");
    }
}

#[test]
fn a_wider_spread_of_axis_1_separates_theta2_from_the_base_tilt() {
    // The IRB 2400's plan at the proposed cell reaches the balls with q1 in about ±45°
    // only (its q3 range, −60°…65°, has no overhead configuration); the KR 16-2's plan
    // covers ±180°. The separation grows with the spread, so ±45° is several times worse
    // conditioned than ±180°.
    let m = robot("abb-irb2400.toml");
    let chain = Chain::new(&m);
    let c: Vec<f64> = [15.0, 45.0, 90.0, 180.0]
        .iter()
        .map(|h| conditioning(&m, &poses(&chain, *h, 60), &BASE_AND_THETA2))
        .collect();
    eprintln!("σmin/σmax for q1 over ±15°, ±45°, ±90°, ±180°: {c:?}");
    assert!(c.windows(2).all(|w| w[0] < w[1]), "not increasing: {c:?}");
    assert!(c[1] < 0.5 * c[3], "±45° {} vs ±180° {}", c[1], c[3]);
}
