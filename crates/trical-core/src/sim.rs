//! Simulation: a "true" robot that differs from the nominal one, and measurements taken on
//! it — seeded and deterministic, so every test, benchmark and demo can be repeated.
//!
//! The measurement model follows the cell: the robot is at actual joints `q_act`; the
//! encoders report `q = q_act − ε` (ε: the robot's repeatability, per joint); the
//! indicators read the ball centre in the actual TCP frame plus their own noise; a laser
//! tracker reads the actual TCP plus its noise.

pub mod equivalent;
pub mod error_model;
pub mod physics;
pub mod tracker;
pub mod true_robot;

use nalgebra::{Matrix3, Vector3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};

use crate::artifact::Artifact;
use crate::chain::{Chain, Joints, Workspace};
use crate::error::{CoreError, Result};
use crate::frame::Frame;
use crate::model::RobotModel;
use crate::observation::{BallMeasurement, PointMeasurement};
use crate::params::{ParamId, ParamKind};

/// The thesis' identified KR6 R700 sixx (Table 5.1), for the simulation's unit tests.
#[cfg(test)]
pub(crate) fn thesis_model() -> RobotModel {
    RobotModel::from_toml_str(include_str!(
        "../../../data/robots/kr6-r700-sixx-thesis.toml"
    ))
    .unwrap()
}

/// Half-ranges of the uniform errors drawn for a true robot (outside units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorMagnitudes {
    /// Link lengths and offsets a, d, mm.
    pub length_mm: f64,
    /// α and θ offsets, degrees.
    pub angle_deg: f64,
    /// β, degrees.
    pub beta_deg: f64,
    /// Base translation, mm.
    pub base_mm: f64,
    /// Base rotation, degrees.
    pub base_deg: f64,
    /// Tool translation, mm.
    pub tool_mm: f64,
    /// Tool rotation, degrees.
    pub tool_deg: f64,
    /// Compliances, degrees per N·m (Table 5.1 has up to 0.028).
    pub compliance_deg_per_nm: f64,
}

impl Default for ErrorMagnitudes {
    fn default() -> Self {
        Self {
            length_mm: 0.5,
            angle_deg: 0.05,
            beta_deg: 0.02,
            base_mm: 2.0,
            base_deg: 0.3,
            tool_mm: 0.2,
            tool_deg: 0.05,
            compliance_deg_per_nm: 0.03,
        }
    }
}

/// The deflection the most loaded joint of a true robot drawn with
/// [`ErrorMagnitudes::for_robot`] may have, degrees: the thesis' KR6 (Table 5.1) deflects
/// 0.2–0.3° at A2 and the wrist under its payload.
pub const TRUE_DEFLECTION_DEG: f64 = 0.2;

/// The reach at which [`ErrorMagnitudes::default`]'s base rotation is the registration
/// error of a cell, mm: the thesis' KR6 R700's (0.3° there moves the TCP by 3.7 mm).
pub const REGISTRATION_REACH_MM: f64 = 700.0;

impl ErrorMagnitudes {
    /// The default magnitudes with the compliance scaled to `model`'s size: so that the
    /// largest holding torque over random poses deflects its joint by at most
    /// [`TRUE_DEFLECTION_DEG`] (a KR210's torques are a hundred times a KR6's, and 0.03
    /// deg/N·m would turn its shoulder by degrees). A model without mass or payload keeps
    /// the default.
    ///
    /// The base rotation is scaled the other way, down by the reach beyond the KR6's
    /// ([`REGISTRATION_REACH_MM`]): it stands for how well the cell file registers the
    /// robot against the artifact, which is set up to millimetres (by jogging to the
    /// balls) on any robot, not to a fraction of a degree — 0.3° would put a KR210's
    /// artifact 8 mm off, beyond the probe's capture at the first pose.
    pub fn for_robot(model: &RobotModel) -> ErrorMagnitudes {
        let chain = Chain::new(model);
        let mut ws = Workspace::new();
        let mut tau_max = 0.0f64;
        for q in crate::identifiable::random_poses(model, 500, 1) {
            chain.fk(&q, &mut ws);
            tau_max = ws.tau.iter().fold(tau_max, |m, t| m.max(t.abs()));
        }
        let mut m = ErrorMagnitudes::default();
        if tau_max > 1e-6 {
            m.compliance_deg_per_nm = TRUE_DEFLECTION_DEG / tau_max;
        }
        let reach = crate::cell_layout::horizontal_reach(model);
        m.base_deg *= (REGISTRATION_REACH_MM / reach).min(1.0);
        m
    }
}

/// A true robot: `nominal` with uniform errors on `params`.
pub fn true_robot(
    nominal: &RobotModel,
    params: &[ParamId],
    mag: &ErrorMagnitudes,
    seed: u64,
) -> Result<RobotModel> {
    for (name, v) in [
        ("length_mm", mag.length_mm),
        ("angle_deg", mag.angle_deg),
        ("beta_deg", mag.beta_deg),
        ("base_mm", mag.base_mm),
        ("base_deg", mag.base_deg),
        ("tool_mm", mag.tool_mm),
        ("tool_deg", mag.tool_deg),
        ("compliance_deg_per_nm", mag.compliance_deg_per_nm),
    ] {
        check_magnitude(name, v)?;
    }
    let mut rng = StdRng::seed_from_u64(seed);
    let mut m = nominal.clone();
    for &p in params {
        let h = match p.kind() {
            ParamKind::A(_) | ParamKind::D(_) => mag.length_mm,
            // A transmission coefficient is an angle error of its joint.
            ParamKind::Alpha(_) | ParamKind::Theta(_) | ParamKind::Harmonic(..) => mag.angle_deg,
            ParamKind::Beta(_) => mag.beta_deg,
            ParamKind::C(_) => mag.compliance_deg_per_nm,
            ParamKind::Base(k) if k < 3 => mag.base_mm,
            ParamKind::Base(_) => mag.base_deg,
            ParamKind::Tool(k) if k < 3 => mag.tool_mm,
            ParamKind::Tool(_) => mag.tool_deg,
        };
        let v = m.param(p) + rng.random_range(-h..=h);
        m.set_param(p, v)?;
    }
    Ok(m)
}

/// Noise of the simulated instruments (standard deviations).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Noise {
    /// Joint repeatability, degrees per joint (1e-3° ≈ 0.01 mm per axis at the TCP, so
    /// the ISO 9283 RP of the KR6 ≈ 0.03 mm).
    pub joint_deg: f64,
    /// Indicator noise per reading, mm (Sylvac: 1.8 µm).
    pub indicator_mm: f64,
    /// Laser tracker noise per coordinate, mm.
    pub tracker_mm: f64,
}

impl Noise {
    /// No noise at all.
    pub const NONE: Noise = Noise {
        joint_deg: 0.0,
        indicator_mm: 0.0,
        tracker_mm: 0.0,
    };
}

impl Noise {
    /// Refuse a standard deviation that is negative or not finite, naming it.
    pub fn validate(&self) -> Result<()> {
        check_magnitude("noise.joint_deg", self.joint_deg)?;
        check_magnitude("noise.indicator_mm", self.indicator_mm)?;
        check_magnitude("noise.tracker_mm", self.tracker_mm)
    }
}

impl Default for Noise {
    fn default() -> Self {
        Self {
            joint_deg: 1e-3,
            indicator_mm: 0.0018,
            tracker_mm: 0.01,
        }
    }
}

/// A normal draw with standard deviation `sigma`. Always consumes the same amount of the
/// random stream, so a seed gives the same poses with and without noise.
fn gauss(rng: &mut StdRng, sigma: f64) -> f64 {
    let z: f64 = Normal::new(0.0, 1.0).map(|n| n.sample(rng)).unwrap_or(0.0);
    if sigma > 0.0 { z * sigma } else { 0.0 }
}

fn check_magnitude(name: &str, v: f64) -> Result<()> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(CoreError::InvalidOption {
            name: name.into(),
            reason: format!("{v} must be a finite number ≥ 0"),
        })
    }
}

/// The most measurements one call simulates (a million: minutes of work, tens of MB):
/// larger counts are refused before anything is allocated.
pub const MAX_SIMULATED: usize = 1_000_000;

/// Refuse a count of `total` measurements (`None`: it overflowed) above [`MAX_SIMULATED`].
fn check_count(name: &str, total: Option<usize>) -> Result<()> {
    match total {
        Some(t) if t <= MAX_SIMULATED => Ok(()),
        _ => Err(CoreError::InvalidOption {
            name: name.into(),
            reason: format!("at most {MAX_SIMULATED} measurements can be simulated at once"),
        }),
    }
}

/// How centred poses are drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseSpread {
    /// Half-angle of the cone of probe directions around straight down, degrees.
    pub cone_deg: f64,
    /// Largest residual reading |r|, mm (0: fully centred poses).
    pub max_offset_mm: f64,
    /// Joint-limit margin, degrees.
    pub margin_deg: f64,
}

impl PoseSpread {
    /// Refuse a spread no pose can have: a negative or non-finite field, a cone wider than
    /// a half-turn.
    pub fn validate(&self) -> Result<()> {
        check_magnitude("cone_deg", self.cone_deg)?;
        if self.cone_deg > 180.0 {
            return Err(CoreError::InvalidOption {
                name: "cone_deg".into(),
                reason: format!("{} is more than 180 degrees", self.cone_deg),
            });
        }
        check_magnitude("max_offset_mm", self.max_offset_mm)?;
        check_magnitude("margin_deg", self.margin_deg)
    }
}

impl Default for PoseSpread {
    fn default() -> Self {
        Self {
            cone_deg: 60.0,
            max_offset_mm: 0.0,
            margin_deg: 5.0,
        }
    }
}

/// A random TCP orientation whose probe axis (−z of the TCP, flange → TCP) lies within
/// `cone` rad of straight down, with a random spin about it.
fn probe_orientation(rng: &mut StdRng, cone: f64) -> Matrix3<f64> {
    // Uniform on the spherical cap around +z (the TCP's z points up, away from the ball).
    let cz = 1.0 - rng.random_range(0.0..=1.0) * (1.0 - cone.cos());
    let sz = (1.0 - cz * cz).max(0.0).sqrt();
    let phi = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
    let z = Vector3::new(sz * phi.cos(), sz * phi.sin(), cz);
    let helper = if z.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let x0 = (helper - z * helper.dot(&z)).normalize();
    let y0 = z.cross(&x0);
    let spin = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
    let (s, c) = spin.sin_cos();
    let x = x0 * c + y0 * s;
    let y = z.cross(&x);
    Matrix3::from_columns(&[x, y, z])
}

fn inside_margin(chain: &Chain, q: &Joints, margin: f64) -> bool {
    q.iter()
        .zip(&chain.limits)
        .all(|(v, l)| *v >= l[0] + margin && *v <= l[1] - margin)
}

/// `per_ball` TriCal measurements at every ball of `artifact`, taken on the robot `truth`:
/// the true TCP put on the ball (or `max_offset_mm` off it) by IK on the true model, in
/// random orientations, with encoder and indicator noise.
pub fn ball_measurements(
    truth: &RobotModel,
    artifact: &Artifact,
    per_ball: usize,
    spread: &PoseSpread,
    noise: &Noise,
    seed: u64,
) -> Result<Vec<BallMeasurement>> {
    spread.validate()?;
    noise.validate()?;
    let balls = artifact.placed_balls();
    check_count("per_ball", per_ball.checked_mul(balls.len()))?;
    let chain = Chain::new(truth);
    let mut rng = StdRng::seed_from_u64(seed);
    let mut ws = Workspace::new();
    let margin = spread.margin_deg.to_radians();
    let mut out = Vec::with_capacity(per_ball * balls.len());
    for ball in &balls {
        let centre = Vector3::from(ball.xyz_mm);
        let mut got = 0;
        let mut tries = 0;
        while got < per_ball {
            tries += 1;
            if tries > 200 * per_ball.max(1) {
                return Err(CoreError::Unreachable {
                    reason: format!(
                        "ball {}: only {got} of {per_ball} probe poses reachable inside the limits",
                        ball.id
                    ),
                });
            }
            let r = probe_orientation(&mut rng, spread.cone_deg.to_radians());
            // Reading r_true: the ball centre in the TCP frame.
            let r_true = if spread.max_offset_mm > 0.0 {
                let dir = Vector3::new(
                    gauss(&mut rng, 1.0),
                    gauss(&mut rng, 1.0),
                    gauss(&mut rng, 1.0),
                );
                dir.normalize() * rng.random_range(0.0..=spread.max_offset_mm)
            } else {
                Vector3::zeros()
            };
            let target = Frame::new(r, centre - r * r_true);
            let Ok(sols) = chain.ik(&target) else {
                continue;
            };
            let ok: Vec<_> = sols
                .iter()
                .filter(|s| inside_margin(&chain, &s.q, margin))
                .collect();
            if ok.is_empty() {
                continue;
            }
            let q_act = ok[rng.random_range(0..ok.len())].q;
            // What the instruments report.
            let tcp = chain.fk(&q_act, &mut ws);
            let reading = tcp.inverse().transform_point(&centre);
            let q_read: Joints =
                std::array::from_fn(|i| q_act[i] - gauss(&mut rng, noise.joint_deg.to_radians()));
            out.push(BallMeasurement {
                ball: ball.id,
                q: q_read,
                r: std::array::from_fn(|a| reading[a] + gauss(&mut rng, noise.indicator_mm)),
                payload_kg: None,
            });
            got += 1;
        }
    }
    Ok(out)
}

/// `n` laser-tracker points at random joint sets inside the limits (minus a margin), the
/// TCP position measured with tracker noise and the encoders with repeatability noise.
pub fn tracker_points(
    truth: &RobotModel,
    n: usize,
    margin_deg: f64,
    noise: &Noise,
    seed: u64,
) -> Result<Vec<PointMeasurement>> {
    check_count("n", Some(n))?;
    noise.validate()?;
    let chain = Chain::new(truth);
    check_magnitude("margin_deg", margin_deg)?;
    let margin = margin_deg.to_radians();
    if let Some(k) = (0..6).find(|&k| chain.limits[k][1] - chain.limits[k][0] <= 2.0 * margin) {
        return Err(CoreError::InvalidOption {
            name: "margin_deg".into(),
            reason: format!(
                "a margin of {margin_deg}° leaves nothing of joint {}'s range [{}, {}] degrees",
                k + 1,
                truth.joints[k].limits_deg[0],
                truth.joints[k].limits_deg[1]
            ),
        });
    }
    let mut rng = StdRng::seed_from_u64(seed);
    let mut ws = Workspace::new();
    Ok((0..n)
        .map(|_| {
            let q_act: Joints = std::array::from_fn(|i| {
                let l = chain.limits[i];
                rng.random_range(l[0] + margin..l[1] - margin)
            });
            let p = chain.fk(&q_act, &mut ws).p;
            PointMeasurement {
                q: std::array::from_fn(|i| {
                    q_act[i] - gauss(&mut rng, noise.joint_deg.to_radians())
                }),
                xyz: std::array::from_fn(|a| p[a] + gauss(&mut rng, noise.tracker_mm)),
            }
        })
        .collect())
}

/// TriCal measurements on the true robot at given poses: each `(ball id, q)` is a pose
/// planned on a nominal model; the cell centres it on the true robot (the orientation of
/// the nominal pose, the true TCP on the ball: Newton on the true model from q), then the
/// encoders and indicators read it with noise.
pub fn ball_measurements_at(
    truth: &RobotModel,
    nominal: &RobotModel,
    artifact: &Artifact,
    poses: &[(u32, Joints)],
    noise: &Noise,
    seed: u64,
) -> Result<Vec<BallMeasurement>> {
    let chain = Chain::new(truth);
    let nom = Chain::new(nominal);
    let mut rng = StdRng::seed_from_u64(seed);
    let mut ws = Workspace::new();
    let mut jw = crate::jacobian::JacobianWorkspace::new();
    poses
        .iter()
        .map(|(id, q)| {
            let centre = artifact.centre(*id)?;
            let r = nom.fk(q, &mut ws).r;
            let q_act = chain.ik_numeric(&Frame::new(r, centre), q, &mut jw)?;
            let tcp = chain.fk(&q_act, &mut ws);
            let reading = tcp.inverse().transform_point(&centre);
            Ok(BallMeasurement {
                ball: *id,
                q: std::array::from_fn(|i| {
                    q_act[i] - gauss(&mut rng, noise.joint_deg.to_radians())
                }),
                r: std::array::from_fn(|a| reading[a] + gauss(&mut rng, noise.indicator_mm)),
                payload_kg: None,
            })
        })
        .collect()
}

/// The simulated TriCal probe: three mastered indicators with flat tips along the TCP
/// frame's +x, +y, +z axes, pushing on a datum ball (plane–sphere contact).
///
/// A flat tip touches the sphere at its extreme point along the plunger axis, so reading k
/// is the ball centre's coordinate k in the TCP frame (0 when the centre is on the TCP,
/// after mastering) whatever the other two are — while the contact point stays on the
/// tip (transverse offset ≤ the tip radius) and the plunger inside its stroke. Outside
/// that the indicator answers `ERR3`, here `None`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProbeModel {
    /// Flat tip radius, mm (Sylvac 11.5 mm tips).
    pub tip_radius_mm: f64,
    /// Plunger stroke, mm; readings are valid within ±stroke/2 of the mastered zero.
    pub stroke_mm: f64,
    /// Reading noise, mm.
    pub noise_mm: f64,
    /// Resolution, mm: readings are rounded to it (0: not rounded).
    pub resolution_mm: f64,
    /// A ball's form error, ± mm: each reading is off by a uniform draw within it (the
    /// contact point differs from pose to pose).
    pub form_mm: f64,
}

impl Default for ProbeModel {
    fn default() -> Self {
        Self {
            tip_radius_mm: 5.75,
            stroke_mm: 12.5,
            noise_mm: 0.0018,
            resolution_mm: 0.0,
            form_mm: 0.0,
        }
    }
}

impl ProbeModel {
    /// The three readings (mm) for a ball centre `r` in the TCP frame, `None` for an
    /// indicator out of contact or stroke (ERR3). `rng` draws the noise.
    pub fn readings(&self, r: &Vector3<f64>, rng: &mut StdRng) -> [Option<f64>; 3] {
        std::array::from_fn(|k| {
            let (i, j) = ((k + 1) % 3, (k + 2) % 3);
            let transverse = r[i].hypot(r[j]);
            let noise = gauss(rng, self.noise_mm);
            let form = if self.form_mm > 0.0 {
                rng.random_range(-self.form_mm..=self.form_mm)
            } else {
                0.0
            };
            if transverse <= self.tip_radius_mm && r[k].abs() <= self.stroke_mm / 2.0 {
                let v = r[k] + noise + form;
                Some(if self.resolution_mm > 0.0 {
                    (v / self.resolution_mm).round() * self.resolution_mm
                } else {
                    v
                })
            } else {
                None
            }
        })
    }
}

/// Errors the calibration model cannot represent, for an honest simulation: a cyclic
/// transmission error per joint, `δ_i(q) = amplitude_i · sin(cycles_i · q_i + phase_i)`.
/// The arm stands at `q + δ(q)` when its encoders read `q`; no MDH parameter can absorb
/// that, so it sets a floor under any calibration's accuracy.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Unmodelled {
    /// Amplitude per joint, rad.
    pub amplitude: [f64; 6],
    /// Cycles per revolution of the joint.
    pub cycles: [f64; 6],
    /// Phase per joint, rad.
    pub phase: [f64; 6],
}

impl Unmodelled {
    /// None at all.
    pub const NONE: Unmodelled = Unmodelled {
        amplitude: [0.0; 6],
        cycles: [1.0; 6],
        phase: [0.0; 6],
    };

    /// A seeded draw: amplitudes of `max_deg` × U(0.5, 1), 1–4 cycles per revolution,
    /// random phases ("a few thousandths of a degree": `max_deg` = 0.004 by default).
    pub fn draw(max_deg: f64, seed: u64) -> Unmodelled {
        let mut rng = StdRng::seed_from_u64(seed);
        Unmodelled {
            amplitude: std::array::from_fn(|_| {
                max_deg.abs().to_radians() * rng.random_range(0.5..=1.0)
            }),
            cycles: std::array::from_fn(|_| f64::from(rng.random_range(1..=4u8))),
            phase: std::array::from_fn(|_| {
                rng.random_range(-std::f64::consts::PI..std::f64::consts::PI)
            }),
        }
    }
}

/// A laser tracker measuring the true TCP at the given encoder readings `qs` (rad): the
/// arm stands where the true robot with the cyclic errors `unmodelled` puts it
/// ([`true_robot::TrueRobot`], the simulation's one physics), the tracker adds its noise.
pub fn tracker_points_at(
    truth: &RobotModel,
    qs: &[Joints],
    unmodelled: &Unmodelled,
    tracker_mm: f64,
    seed: u64,
) -> Vec<PointMeasurement> {
    let mut robot = true_robot::TrueRobot::exact(truth);
    robot.set_unmodelled(unmodelled);
    let mut rng = StdRng::seed_from_u64(seed);
    let mut ws = Workspace::new();
    qs.iter()
        .map(|q| {
            let p = robot.tcp(q, &[0.0; 6], 0.0, &mut ws).p;
            PointMeasurement {
                q: *q,
                xyz: std::array::from_fn(|a| p[a] + gauss(&mut rng, tracker_mm)),
            }
        })
        .collect()
}

#[cfg(test)]
mod option_tests {
    use super::*;

    /// Spreads and noises no simulation can take are refused by name, whichever front end
    /// gave them (the Python bindings pass them through).
    #[test]
    fn bad_spreads_and_noises_are_refused_by_name() {
        let truth = crate::test_models::shipped("kr6-r700-sixx-thesis.toml");
        let artifact =
            Artifact::from_toml_str(include_str!("../../../data/artifacts/thesis-4ball.toml"))
                .unwrap();
        let spread = PoseSpread::default();
        let bad_spreads = [
            (
                "cone_deg",
                PoseSpread {
                    cone_deg: 200.0,
                    ..spread
                },
            ),
            (
                "cone_deg",
                PoseSpread {
                    cone_deg: -1.0,
                    ..spread
                },
            ),
            (
                "max_offset_mm",
                PoseSpread {
                    max_offset_mm: f64::NAN,
                    ..spread
                },
            ),
            (
                "margin_deg",
                PoseSpread {
                    margin_deg: -2.0,
                    ..spread
                },
            ),
        ];
        for (name, s) in bad_spreads {
            let e = ball_measurements(&truth, &artifact, 2, &s, &Noise::default(), 1)
                .unwrap_err()
                .to_string();
            assert!(e.contains(name), "{e}");
        }
        let noise = Noise::default();
        let bad_noises = [
            (
                "noise.joint_deg",
                Noise {
                    joint_deg: -1e-3,
                    ..noise
                },
            ),
            (
                "noise.indicator_mm",
                Noise {
                    indicator_mm: f64::INFINITY,
                    ..noise
                },
            ),
            (
                "noise.tracker_mm",
                Noise {
                    tracker_mm: f64::NAN,
                    ..noise
                },
            ),
        ];
        for (name, n) in bad_noises {
            let e = tracker_points(&truth, 3, 5.0, &n, 1)
                .unwrap_err()
                .to_string();
            assert!(e.contains(name), "{e}");
            let e = ball_measurements(&truth, &artifact, 2, &spread, &n, 1)
                .unwrap_err()
                .to_string();
            assert!(e.contains(name), "{e}");
        }
        assert!(ball_measurements(&truth, &artifact, 2, &spread, &noise, 1).is_ok());
    }
}
