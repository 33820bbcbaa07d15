//! Measurements as the identification sees them: one point equation per pose.
//!
//! A TriCal ball measurement says `ball_world = T_world_tcp(q) · r` (r the ball centre in
//! the TCP frame as the indicators read it, ≈ 0 after full centring); a laser-tracker
//! point says `x_world = T_world_tcp(q) · 0`. Both are the same equation with a known
//! world point and a known point in the TCP frame, so both become an [`Observation`].

use nalgebra::Vector3;

use crate::artifact::Artifact;
use crate::chain::Joints;
use crate::error::{CoreError, Result};

/// Where the known world point of an observation came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// A TriCal measurement at the artifact ball with this id.
    Ball(u32),
    /// A 3-D point measured by a tracker (or any instrument) in the world frame.
    Point,
}

/// A TriCal ball measurement as recorded (a row of `measurements.csv`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BallMeasurement {
    /// Ball id.
    pub ball: u32,
    /// Joint readings, rad.
    pub q: Joints,
    /// Ball centre in the TCP frame from the indicators, mm.
    pub r: [f64; 3],
    /// Payload during the measurement, kg (None: the model's).
    pub payload_kg: Option<f64>,
}

/// A 3-D point measurement (a row of a tracker CSV).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointMeasurement {
    /// Joint readings, rad.
    pub q: Joints,
    /// The TCP in the world frame, mm.
    pub xyz: [f64; 3],
}

/// One point equation `target = T_world_tcp(q) · r`, weighted by `1/sigma`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// Joint readings, rad.
    pub q: Joints,
    /// The point in the TCP frame, mm.
    pub r: Vector3<f64>,
    /// The known point in the world frame, mm.
    pub target: Vector3<f64>,
    /// Payload mass, kg (None: the model's).
    pub payload_kg: Option<f64>,
    /// Standard deviation of each coordinate of the equation's residual, mm.
    pub sigma_mm: f64,
    /// Where it came from.
    pub source: Source,
}

/// Default σ of a TriCal ball equation, mm: the indicators' 1.8 µm and the robot's
/// repeatability (0.03 mm RP ≈ 0.01 mm per axis) together.
pub const DEFAULT_SIGMA_BALL_MM: f64 = 0.01;
/// Default σ of a tracker point, mm (tracker noise with the same repeatability).
pub const DEFAULT_SIGMA_POINT_MM: f64 = 0.015;

fn check_finite(what: &str, k: usize, v: &[f64]) -> Result<()> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(CoreError::NotFinite {
            what: format!("{what} {}", k + 1),
            value: v
                .iter()
                .copied()
                .find(|x| !x.is_finite())
                .unwrap_or(f64::NAN),
        })
    }
}

/// Refuse a σ that is not a finite positive number of mm (a zero σ would weigh its
/// equations infinitely, a negative or NaN one would make the cost meaningless).
fn check_sigma(what: &str, sigma_mm: f64) -> Result<f64> {
    if sigma_mm.is_finite() && sigma_mm > 0.0 {
        Ok(sigma_mm)
    } else {
        Err(CoreError::InvalidOption {
            name: format!("sigma of the {what}"),
            reason: format!("{sigma_mm} is not a finite number of mm > 0"),
        })
    }
}

/// Observations of ball measurements on an artifact (ball ids resolved), each equation
/// weighted by 1/`sigma_mm` (a finite positive number of mm).
pub fn ball_observations(
    artifact: &Artifact,
    meas: &[BallMeasurement],
    sigma_mm: f64,
) -> Result<Vec<Observation>> {
    let sigma_mm = check_sigma("ball measurements", sigma_mm)?;
    meas.iter()
        .enumerate()
        .map(|(k, m)| {
            check_finite("ball measurement", k, &m.q)?;
            check_finite("ball measurement", k, &m.r)?;
            Ok(Observation {
                q: m.q,
                r: Vector3::from(m.r),
                target: artifact.centre(m.ball)?,
                payload_kg: m.payload_kg,
                sigma_mm,
                source: Source::Ball(m.ball),
            })
        })
        .collect()
}

/// Observations of 3-D point measurements, weighted by 1/`sigma_mm` (finite, > 0).
pub fn point_observations(meas: &[PointMeasurement], sigma_mm: f64) -> Result<Vec<Observation>> {
    let sigma_mm = check_sigma("point measurements", sigma_mm)?;
    meas.iter()
        .enumerate()
        .map(|(k, m)| {
            check_finite("point measurement", k, &m.q)?;
            check_finite("point measurement", k, &m.xyz)?;
            Ok(Observation {
                q: m.q,
                r: Vector3::zeros(),
                target: Vector3::from(m.xyz),
                payload_kg: None,
                sigma_mm,
                source: Source::Point,
            })
        })
        .collect()
}
