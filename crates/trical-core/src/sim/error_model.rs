//! The error model of a simulated cell: every error a real robot and real instruments have
//! beside what the 31-parameter calibration model (MDH + β + base + joint compliance)
//! represents, each with a documented amplitude (`docs/error-model.md`,
//! `data/sim/thesis-errors.toml`).
//!
//! Robot errors no calibration parameter can absorb:
//! - per joint, cyclic transmission errors at 1× and 2× per joint turn and at the gear's
//!   higher harmonic (`gear_order` cycles per turn), each with its own random phase;
//! - lost motion (backlash): the output lags by half the lost motion behind the side the
//!   joint last moved toward, so it depends on the approach direction;
//! - encoder repeatability (the reported joints differ from the actual ones by a fresh
//!   N(0, σ) draw after every motion);
//! - bending: the gravity moment at each joint has a part perpendicular to the joint axis
//!   (the A1 bearing under the arm's overhang, the upper arm and forearm bending); joint
//!   compliance only acts about the axis, so this tilt is unmodelled;
//! - thermal drift: the arm warms up during the campaign (`warmup_k` with time constant
//!   `time_constant_s`) and every link length grows by `expansion_per_k` per kelvin.
//!
//! Measurement errors: the CMM's uncertainty on the ball centres and on the TCP in the tool
//! frame, the balls' sphericity, the indicators' noise and resolution, the laser tracker's
//! noise (a constant part and a part growing with distance) and the nests' seating
//! repeatability in the tracker registration.
//!
//! `scale` multiplies the robot's mechanical errors (cyclic, gear, lost motion, bending)
//! and is the one number fitted to the thesis (`[fit]` of the data file): the amplitudes
//! give the shape, the fit the size.

use serde::{Deserialize, Serialize};

use crate::error::{CoreError, Result};

/// Per-joint errors of the transmissions and encoders.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointErrors {
    /// σ of the encoders' per-motion error, degrees (the robot's repeatability).
    pub encoder_repeatability_deg: f64,
    /// Amplitude of the cyclic error once per joint turn, degrees.
    pub cyclic_1x_deg: [f64; 6],
    /// Amplitude of the cyclic error twice per joint turn, degrees.
    pub cyclic_2x_deg: [f64; 6],
    /// Amplitude of the gear's higher harmonic, degrees.
    pub gear_deg: [f64; 6],
    /// Cycles of the gear harmonic per joint turn.
    pub gear_order: [f64; 6],
    /// Lost motion (full width), degrees.
    pub lost_motion_deg: [f64; 6],
}

/// Bending of the links and tilting of the bearings under the gravity moment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkErrors {
    /// Rotation per N·m of the moment perpendicular to joint i's axis, degrees per N·m.
    pub bending_deg_per_nm: [f64; 6],
}

/// The arm's warm-up during a campaign.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThermalErrors {
    /// Linear expansion of the links, 1/K (cast aluminium: 23e-6).
    pub expansion_per_k: f64,
    /// Temperature rise at the end of the warm-up, K.
    pub warmup_k: f64,
    /// Time constant of the warm-up, s of robot time.
    pub time_constant_s: f64,
}

/// Errors of the instruments and of the cell's reference geometry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeasurementErrors {
    /// σ of the CMM's ball-centre coordinates, µm (thesis: 1.9 µm).
    pub cmm_ball_um: f64,
    /// Sphericity tolerance of a datum ball, ± µm (thesis §2.6: ±1.27 µm): a reading's
    /// error from the ball's form, uniform within it.
    pub ball_sphericity_um: f64,
    /// σ of an indicator reading, µm (Sylvac: 1.8 µm).
    pub indicator_noise_um: f64,
    /// Indicator resolution, µm (readings are rounded to it).
    pub indicator_resolution_um: f64,
    /// σ of the CMM-measured TCP's coordinates in the tool frame, µm (thesis §2.6: ≤ 2 µm).
    pub tcp_cmm_um: f64,
    /// σ of a tracker coordinate at zero distance, µm.
    pub tracker_um: f64,
    /// Growth of the tracker's σ with distance, µm per m.
    pub tracker_um_per_m: f64,
    /// σ of an SMR's seating in a magnetic nest, µm (the registration's error).
    pub nest_um: f64,
}

/// How `scale` was fitted (recorded, not used by the simulation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitRecord {
    /// What was matched.
    pub target: String,
    /// How.
    pub method: String,
    /// The seeds averaged.
    pub seeds: Vec<u64>,
    /// The target mean error, mm.
    pub target_mean_mm: f64,
    /// The achieved mean error per seed at the fitted scale, mm.
    pub achieved_mean_mm: Vec<f64>,
}

/// The whole error model (the `data/sim/*.toml` files).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ErrorModel {
    /// Multiplies the mechanical errors (cyclic, gear, lost motion, bending).
    pub scale: f64,
    /// Transmissions and encoders.
    pub joints: JointErrors,
    /// Bending.
    pub links: LinkErrors,
    /// Warm-up.
    pub thermal: ThermalErrors,
    /// Instruments.
    pub measurement: MeasurementErrors,
    /// The fit of `scale`, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fit: Option<FitRecord>,
}

/// The largest amplitude accepted anywhere in the model (in its own unit): an amplitude
/// above it is a typo, not a robot.
pub const MAX_AMPLITUDE: f64 = 10.0;

impl ErrorModel {
    /// σ per joint (degrees) of the joint-angle errors a calibration model leaves out,
    /// over uniformly spread joint angles: each cyclic term of amplitude A contributes
    /// A²/2, lost motion of full width w a ±w/2 offset (w²/4), all × `scale`. The once-
    /// and twice-per-turn terms are left out when `cyclic_identified` (the model fits
    /// them, `identify --harmonics`). The encoders' repeatability is not in it (it is
    /// in the measurement σ), nor bending and warm-up (not joint angles). What
    /// [`crate::joint_noise::weigh_by_joint_noise`] weighs the equations with.
    pub fn unmodelled_sigma_deg(&self, cyclic_identified: bool) -> [f64; 6] {
        let j = &self.joints;
        std::array::from_fn(|i| {
            let cyclic = if cyclic_identified {
                0.0
            } else {
                0.5 * (j.cyclic_1x_deg[i].powi(2) + j.cyclic_2x_deg[i].powi(2))
            };
            let var = cyclic + 0.5 * j.gear_deg[i].powi(2) + 0.25 * j.lost_motion_deg[i].powi(2);
            self.scale * var.sqrt()
        })
    }

    /// No error at all: the simulation is the calibration model itself.
    pub fn none() -> ErrorModel {
        ErrorModel {
            scale: 0.0,
            joints: JointErrors {
                encoder_repeatability_deg: 0.0,
                cyclic_1x_deg: [0.0; 6],
                cyclic_2x_deg: [0.0; 6],
                gear_deg: [0.0; 6],
                gear_order: [1.0; 6],
                lost_motion_deg: [0.0; 6],
            },
            links: LinkErrors {
                bending_deg_per_nm: [0.0; 6],
            },
            thermal: ThermalErrors {
                expansion_per_k: 0.0,
                warmup_k: 0.0,
                time_constant_s: 1.0,
            },
            measurement: MeasurementErrors {
                cmm_ball_um: 0.0,
                ball_sphericity_um: 0.0,
                indicator_noise_um: 0.0,
                indicator_resolution_um: 0.0,
                tcp_cmm_um: 0.0,
                tracker_um: 0.0,
                tracker_um_per_m: 0.0,
                nest_um: 0.0,
            },
            fit: None,
        }
    }

    /// Parse and validate a model from TOML text.
    pub fn from_toml_str(text: &str) -> Result<ErrorModel> {
        let m: ErrorModel = toml::from_str(text).map_err(|e| CoreError::ModelSyntax {
            message: format!("error model: {}", e.to_string().trim_end()),
        })?;
        m.validate()?;
        Ok(m)
    }

    /// The model as TOML.
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("# serialisation failed: {e}\n"))
    }

    /// The same model with the mechanical errors scaled by `scale` instead.
    pub fn with_scale(&self, scale: f64) -> ErrorModel {
        ErrorModel {
            scale,
            ..self.clone()
        }
    }

    /// Every amplitude finite, ≥ 0 and below [`MAX_AMPLITUDE`]; the time constant and the
    /// gear orders positive.
    pub fn validate(&self) -> Result<()> {
        let j = &self.joints;
        let t = &self.thermal;
        let m = &self.measurement;
        let mut values: Vec<(String, f64)> = vec![
            ("scale".into(), self.scale),
            (
                "joints.encoder_repeatability_deg".into(),
                j.encoder_repeatability_deg,
            ),
            ("thermal.expansion_per_k".into(), t.expansion_per_k),
            ("thermal.warmup_k".into(), t.warmup_k),
            ("measurement.cmm_ball_um".into(), m.cmm_ball_um),
            (
                "measurement.ball_sphericity_um".into(),
                m.ball_sphericity_um,
            ),
            (
                "measurement.indicator_noise_um".into(),
                m.indicator_noise_um,
            ),
            (
                "measurement.indicator_resolution_um".into(),
                m.indicator_resolution_um,
            ),
            ("measurement.tcp_cmm_um".into(), m.tcp_cmm_um),
            ("measurement.tracker_um".into(), m.tracker_um),
            ("measurement.tracker_um_per_m".into(), m.tracker_um_per_m),
            ("measurement.nest_um".into(), m.nest_um),
        ];
        for (name, arr) in [
            ("joints.cyclic_1x_deg", &j.cyclic_1x_deg),
            ("joints.cyclic_2x_deg", &j.cyclic_2x_deg),
            ("joints.gear_deg", &j.gear_deg),
            ("joints.lost_motion_deg", &j.lost_motion_deg),
            ("links.bending_deg_per_nm", &self.links.bending_deg_per_nm),
        ] {
            values.extend(
                arr.iter()
                    .enumerate()
                    .map(|(i, v)| (format!("{name}[{i}]"), *v)),
            );
        }
        for (name, v) in values {
            if !(v.is_finite() && (0.0..=MAX_AMPLITUDE).contains(&v)) {
                return Err(invalid(
                    &name,
                    format!("{v} must be a finite number in [0, {MAX_AMPLITUDE}]"),
                ));
            }
        }
        if !(t.time_constant_s.is_finite() && t.time_constant_s > 0.0) {
            return Err(invalid(
                "thermal.time_constant_s",
                format!("{} must be a positive number", t.time_constant_s),
            ));
        }
        if let Some((i, v)) = j
            .gear_order
            .iter()
            .enumerate()
            .find(|(_, v)| !(v.is_finite() && **v > 0.0 && **v <= 1e4))
        {
            return Err(invalid(
                &format!("joints.gear_order[{i}]"),
                format!("{v} must be a positive number of cycles per turn (≤ 10000)"),
            ));
        }
        Ok(())
    }
}

impl ThermalErrors {
    /// The temperature rise after `t_s` seconds of robot time, K (a first-order approach
    /// to `warmup_k`).
    pub fn rise_at(&self, t_s: f64) -> f64 {
        if self.warmup_k == 0.0 {
            return 0.0;
        }
        self.warmup_k * (1.0 - (-t_s.max(0.0) / self.time_constant_s).exp())
    }
}

fn invalid(name: &str, reason: String) -> CoreError {
    CoreError::InvalidOption {
        name: format!("error model {name}"),
        reason,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_model_parses_and_round_trips() {
        let text = include_str!("../../../../data/sim/thesis-errors.toml");
        let m = ErrorModel::from_toml_str(text).unwrap();
        assert!(m.scale > 0.0);
        let back = ErrorModel::from_toml_str(&m.to_toml_string()).unwrap();
        assert_eq!(back, m);
    }

    #[test]
    fn bad_amplitudes_are_refused_by_name() {
        let mut m = ErrorModel::none();
        m.joints.lost_motion_deg[3] = f64::NAN;
        let e = m.validate().unwrap_err().to_string();
        assert!(e.contains("joints.lost_motion_deg[3]"), "{e}");
        let mut m = ErrorModel::none();
        m.measurement.tracker_um = -1.0;
        assert!(m.validate().unwrap_err().to_string().contains("tracker_um"));
        let mut m = ErrorModel::none();
        m.thermal.time_constant_s = 0.0;
        assert!(m.validate().is_err());
        let e = ErrorModel::from_toml_str("scale = 1\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("error model"), "{e}");
    }

    #[test]
    fn warmup_follows_a_first_order_approach() {
        let mut m = ErrorModel::none();
        m.thermal.warmup_k = 2.0;
        m.thermal.time_constant_s = 100.0;
        assert_eq!(m.thermal.rise_at(0.0), 0.0);
        // 1 − e^{−1} of the rise after one time constant.
        assert!((m.thermal.rise_at(100.0) - 2.0 * (1.0 - (-1f64).exp())).abs() < 1e-12);
        assert!((m.thermal.rise_at(1e6) - 2.0).abs() < 1e-9);
    }
}
