//! Validation of a (calibrated) model against independent measurements: position-error
//! statistics, rigid registration of an instrument's frame onto the world frame, and the
//! ISO 9283 pose accuracy (AP) and repeatability (RP) of repeated poses.
//!
//! All lengths are in mm.

use nalgebra::{Matrix3, Vector3};

use crate::chain::{Chain, Joints, Workspace};
use crate::error::{CoreError, Result};
use crate::frame::Frame;
use crate::model::RobotModel;
use crate::observation::PointMeasurement;

/// The joint-space box a set of poses spans over the arm joints 1–3 (which place the
/// wrist; the wrist joints turn the probe at every ball anyway), rad: the volume a
/// calibration measured in. A model identified from poses in a narrow box extrapolates
/// outside it — e.g. with axis 1 hardly moving, a tilt of the base and an offset of θ2
/// move the TCP alike (crates/trical-core/tests/base_tilt_axis1.rs) — so accuracy
/// inside and over the whole workspace are different numbers, both worth stating.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmVolume {
    /// Smallest q1, q2, q3, rad.
    pub min: [f64; 3],
    /// Largest q1, q2, q3, rad.
    pub max: [f64; 3],
}

impl ArmVolume {
    /// The box of `qs` (None for no poses).
    pub fn of(qs: &[Joints]) -> Option<ArmVolume> {
        let first = qs.first()?;
        let mut v = ArmVolume {
            min: [first[0], first[1], first[2]],
            max: [first[0], first[1], first[2]],
        };
        for q in qs {
            for k in 0..3 {
                v.min[k] = v.min[k].min(q[k]);
                v.max[k] = v.max[k].max(q[k]);
            }
        }
        Some(v)
    }

    /// Whether `q`'s arm joints are inside the box.
    pub fn contains(&self, q: &Joints) -> bool {
        (0..3).all(|k| q[k] >= self.min[k] && q[k] <= self.max[k])
    }
}

/// Statistics of a set of position errors, mm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorStats {
    /// Number of errors.
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// Maximum.
    pub max: f64,
    /// Sample standard deviation (divisor `n − 1`; 0 when `n < 2`).
    pub std: f64,
    /// Root mean square.
    pub rms: f64,
}

/// The position error `|FK(q).p − xyz|` (mm, FK with compliance) of each point on `model`.
///
/// Non-finite inputs give non-finite errors (the CSV readers refuse them beforehand).
pub fn position_errors(model: &RobotModel, points: &[PointMeasurement]) -> Vec<f64> {
    let chain = Chain::new(model);
    let mut ws = Workspace::new();
    points
        .iter()
        .map(|m| (chain.fk(&m.q, &mut ws).p - Vector3::from(m.xyz)).norm())
        .collect()
}

/// Mean, max, sample standard deviation (divisor `n − 1`) and RMS of `errors`.
///
/// An empty slice gives `n = 0` and every statistic 0; a single value has `std = 0`.
pub fn stats(errors: &[f64]) -> ErrorStats {
    let n = errors.len();
    if n == 0 {
        return ErrorStats {
            n: 0,
            mean: 0.0,
            max: 0.0,
            std: 0.0,
            rms: 0.0,
        };
    }
    let nf = n as f64;
    let mean = errors.iter().sum::<f64>() / nf;
    let max = errors.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let rms = (errors.iter().map(|e| e * e).sum::<f64>() / nf).sqrt();
    let std = sample_std(errors, mean);
    ErrorStats {
        n,
        mean,
        max,
        std,
        rms,
    }
}

/// Sample standard deviation (divisor `n − 1`) about `mean`; 0 when `n < 2`.
fn sample_std(v: &[f64], mean: f64) -> f64 {
    if v.len() < 2 {
        return 0.0;
    }
    (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
}

/// Relative size of the second principal spread (√λ₂/√λ₁) below which a point set counts
/// as collinear for [`best_fit_rigid`].
pub const COLLINEAR_TOLERANCE: f64 = 1e-6;

fn centroid(v: &[Vector3<f64>]) -> Vector3<f64> {
    v.iter().fold(Vector3::zeros(), |a, x| a + x) / v.len() as f64
}

fn registration_error(reason: String) -> CoreError {
    CoreError::Registration { reason }
}

/// Refuse a set of points that does not fix a rotation: all points (nearly) on one line.
fn check_spread(what: &str, v: &[Vector3<f64>], c: &Vector3<f64>) -> Result<()> {
    let cov = v.iter().fold(Matrix3::zeros(), |a, x| {
        let d = x - c;
        a + d * d.transpose()
    });
    let mut ev: Vec<f64> = cov.symmetric_eigenvalues().iter().copied().collect();
    ev.sort_by(|a, b| b.total_cmp(a));
    if ev[0] <= 0.0 || ev[1].max(0.0).sqrt() <= COLLINEAR_TOLERANCE * ev[0].sqrt() {
        return Err(registration_error(format!(
            "the {what} points are collinear (or coincide): a rigid registration needs at \
             least 3 points not on one line"
        )));
    }
    Ok(())
}

/// The rigid transform `T` (proper rotation, det +1) minimising `Σ |T·from_i − to_i|²`
/// (Kabsch/Horn: SVD of the 3×3 cross-covariance), and the residual `|T·from_i − to_i|`
/// (mm) of each point.
///
/// Refuses fewer than 3 point pairs, slices of different lengths, non-finite coordinates,
/// and point sets (either side) that are collinear.
pub fn best_fit_rigid(from: &[Vector3<f64>], to: &[Vector3<f64>]) -> Result<(Frame, Vec<f64>)> {
    if from.len() != to.len() {
        return Err(registration_error(format!(
            "{} points to register onto {} points: the two lists must pair up",
            from.len(),
            to.len()
        )));
    }
    if from.len() < 3 {
        return Err(registration_error(format!(
            "a rigid registration needs at least 3 non-collinear points, got {}",
            from.len()
        )));
    }
    for (k, x) in from.iter().chain(to.iter()).enumerate() {
        if let Some(&value) = x.iter().find(|v| !v.is_finite()) {
            let (side, i) = if k < from.len() {
                ("from", k)
            } else {
                ("to", k - from.len())
            };
            return Err(CoreError::NotFinite {
                what: format!("registration point {} ({side})", i + 1),
                value,
            });
        }
    }
    let (cf, ct) = (centroid(from), centroid(to));
    check_spread("source", from, &cf)?;
    check_spread("target", to, &ct)?;
    let h = from.iter().zip(to).fold(Matrix3::zeros(), |a, (f, t)| {
        a + (f - cf) * (t - ct).transpose()
    });
    let svd = h
        .try_svd(true, true, f64::EPSILON, 1000)
        .ok_or_else(|| CoreError::Numerical {
            what: "SVD of the registration cross-covariance did not converge".into(),
        })?;
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Err(CoreError::Numerical {
            what: "SVD of the registration cross-covariance".into(),
        });
    };
    let v = v_t.transpose();
    let d = (v * u.transpose()).determinant().signum();
    let r = v * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose();
    let frame = Frame::new(r, ct - r * cf);
    let residuals = from
        .iter()
        .zip(to)
        .map(|(f, t)| (frame.transform_point(f) - t).norm())
        .collect();
    Ok((frame, residuals))
}

/// ISO 9283 pose accuracy and repeatability of the attained positions of one commanded
/// position: `AP = |mean − commanded|` and `RP = mean(l) + 3·S_l`, with `l_j` the distance
/// of each attained position from their mean and `S_l` the sample standard deviation
/// (divisor `n − 1`, as in ISO 9283; 0 for a single position).
///
/// An empty `attained` gives `(NaN, NaN)`.
pub fn pose_accuracy_repeatability(
    commanded: Vector3<f64>,
    attained: &[Vector3<f64>],
) -> (f64, f64) {
    if attained.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mean = centroid(attained);
    let ap = (mean - commanded).norm();
    let l: Vec<f64> = attained.iter().map(|x| (x - mean).norm()).collect();
    let l_mean = l.iter().sum::<f64>() / l.len() as f64;
    (ap, l_mean + 3.0 * sample_std(&l, l_mean))
}

/// Joint tolerance (rad) under which two measurements count as the same commanded pose.
pub const SAME_POSE_TOLERANCE_RAD: f64 = 1e-9;

/// One repeated pose of [`iso9283`].
#[derive(Debug, Clone, PartialEq)]
pub struct IsoPose {
    /// The joints of the pose (those of its first measurement), rad.
    pub q: Joints,
    /// How many measurements of it.
    pub n: usize,
    /// The commanded position: the model's FK of `q`, mm.
    pub commanded: Vector3<f64>,
    /// The mean attained position, mm.
    pub mean: Vector3<f64>,
    /// Pose accuracy, mm.
    pub ap: f64,
    /// Pose repeatability, mm.
    pub rp: f64,
}

/// ISO 9283 AP and RP of every repeated pose in `points` (joints, measured position):
/// measurements whose joints all agree within [`SAME_POSE_TOLERANCE_RAD`] with a pose's
/// first measurement are grouped; poses measured once are left out. The commanded position
/// is `model`'s FK. Poses come in the order of their first measurement.
pub fn iso9283(points: &[(Joints, Vector3<f64>)], model: &RobotModel) -> Vec<IsoPose> {
    let mut groups: Vec<(Joints, Vec<Vector3<f64>>)> = Vec::new();
    for (q, x) in points {
        let same = |g: &&mut (Joints, Vec<Vector3<f64>>)| {
            g.0.iter()
                .zip(q)
                .all(|(a, b)| (a - b).abs() <= SAME_POSE_TOLERANCE_RAD)
        };
        match groups.iter_mut().find(same) {
            Some(g) => g.1.push(*x),
            None => groups.push((*q, vec![*x])),
        }
    }
    let chain = Chain::new(model);
    let mut ws = Workspace::new();
    groups
        .into_iter()
        .filter(|(_, xs)| xs.len() >= 2)
        .map(|(q, xs)| {
            let commanded = chain.fk(&q, &mut ws).p;
            let (ap, rp) = pose_accuracy_repeatability(commanded, &xs);
            IsoPose {
                q,
                n: xs.len(),
                commanded,
                mean: centroid(&xs),
                ap,
                rp,
            }
        })
        .collect()
}
