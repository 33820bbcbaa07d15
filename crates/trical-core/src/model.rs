//! The robot model as a file describes it: the TOML of `docs/formats.md`, in file units
//! (mm, degrees, degrees per N·m, kg).
//!
//! The model keeps the file's units so that load → save → load is exact: a value read as
//! `90.005` is written back as `90.005`. The maths works on a compiled [`crate::Chain`]
//! (radians, cached sines), built from a model in a few hundred nanoseconds.

use serde::{Deserialize, Serialize};

use crate::error::{CoreError, Result};
use crate::params::ParamId;

/// Standard gravity, m/s², the value pinocchio and roboticstoolbox use by default.
pub const STANDARD_GRAVITY: f64 = 9.81;

/// One MDH row (joint i): `T = Rx(alpha) Tx(a) Ry(beta) Rz(theta) Tz(d)` with
/// `theta = q + theta_offset + compliance·τ`; plus the link's mass data and limits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Joint {
    /// α_{i-1}, degrees.
    pub alpha_deg: f64,
    /// a_{i-1}, mm.
    pub a_mm: f64,
    /// β_{i-1} (Hayati), degrees; 0 where not modelled.
    #[serde(default)]
    pub beta_deg: f64,
    /// θ offset of joint i, degrees.
    #[serde(default)]
    pub theta_offset_deg: f64,
    /// d_i, mm.
    pub d_mm: f64,
    /// Joint compliance c_i, degrees per N·m.
    #[serde(default)]
    pub compliance_deg_per_nm: f64,
    /// Joint limits [min, max], degrees.
    pub limits_deg: [f64; 2],
    /// Mass of link i, kg (for the gravity model).
    #[serde(default)]
    pub mass_kg: f64,
    /// Centre of mass of link i in frame i, mm.
    #[serde(default)]
    pub com_mm: [f64; 3],
    /// Maximum axis speed, degrees per second (travel-time estimates, the simulator).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_speed_deg_s: Option<f64>,
}

/// A frame given as `Tr(x, y, z) Rz(alpha) Ry(beta) Rx(gamma)` (thesis eq. 3.5).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameSpec {
    /// Translation, mm.
    pub xyz_mm: [f64; 3],
    /// ZYX angles (alpha, beta, gamma), degrees.
    pub zyx_deg: [f64; 3],
}

/// What the flange carries while measuring.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Payload {
    /// Mass, kg.
    pub mass_kg: f64,
    /// Centre of mass in the flange frame F6, mm.
    pub com_mm: [f64; 3],
}

/// Direction of gravity: it acts along `-world_up` with [`STANDARD_GRAVITY`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gravity {
    /// Unit "up" vector in the world frame (normalised on load).
    pub world_up: [f64; 3],
}

impl Default for Gravity {
    fn default() -> Self {
        Self {
            world_up: [0.0, 0.0, 1.0],
        }
    }
}

/// The parameters to identify, by name.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Identify {
    /// Parameter names (see [`crate::params`]).
    pub parameters: Vec<String>,
}

/// A six-axis robot: MDH+β chain, base and tool frames, masses, payload, gravity.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotModel {
    /// Human-readable name.
    pub name: String,
    /// The six MDH rows, joint 1 first.
    pub joints: [Joint; 6],
    /// World (artifact) frame → robot base frame F0.
    pub base: FrameSpec,
    /// Flange frame F6 → TCP.
    pub tool: FrameSpec,
    /// What the flange carries.
    pub payload: Payload,
    /// Gravity direction.
    pub gravity: Gravity,
    /// The `[identify]` list, if the file gives one.
    pub identify: Option<Identify>,
}

/// The on-disk shape: like [`RobotModel`] but with a joint list of any length, so that a
/// wrong count is reported as such rather than as a serde length error.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RobotFile {
    name: String,
    joints: Vec<Joint>,
    base: FrameSpec,
    tool: FrameSpec,
    #[serde(default)]
    payload: Payload,
    #[serde(default)]
    gravity: Gravity,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    identify: Option<Identify>,
}

impl RobotModel {
    /// Parse and validate a robot model from TOML text.
    pub fn from_toml_str(text: &str) -> Result<RobotModel> {
        let file: RobotFile = toml::from_str(text).map_err(|e| CoreError::ModelSyntax {
            message: format!("robot model: {}", e.to_string().trim_end()),
        })?;
        let n = file.joints.len();
        let joints: [Joint; 6] = file
            .joints
            .try_into()
            .map_err(|_| CoreError::ModelInvalid {
                field: "joints".into(),
                reason: format!("exactly 6 [[joints]] tables are required, found {n}"),
            })?;
        let mut model = RobotModel {
            name: file.name,
            joints,
            base: file.base,
            tool: file.tool,
            payload: file.payload,
            gravity: file.gravity,
            identify: file.identify,
        };
        model.validate()?;
        let up = model.gravity.world_up;
        let norm = (up[0] * up[0] + up[1] * up[1] + up[2] * up[2]).sqrt();
        if (norm - 1.0).abs() > 1e-12 {
            model.gravity.world_up = [up[0] / norm, up[1] / norm, up[2] / norm];
        }
        Ok(model)
    }

    /// Write the model as TOML (the format it was read from; comments are not kept).
    pub fn to_toml_string(&self) -> String {
        let file = RobotFile {
            name: self.name.clone(),
            joints: self.joints.to_vec(),
            base: self.base,
            tool: self.tool,
            payload: self.payload,
            gravity: self.gravity,
            identify: self.identify.clone(),
        };
        // Serialising plain structs of numbers and strings cannot fail; fall back to a
        // message in the file rather than panic if it ever did.
        toml::to_string(&file).unwrap_or_else(|e| format!("# serialisation failed: {e}\n"))
    }

    /// Check every field; the error names the first bad one.
    pub fn validate(&self) -> Result<()> {
        fn bad(field: String, reason: impl Into<String>) -> CoreError {
            CoreError::ModelInvalid {
                field,
                reason: reason.into(),
            }
        }
        fn fin(field: impl Fn() -> String, v: &[f64]) -> Result<()> {
            match v.iter().find(|x| !x.is_finite()) {
                Some(x) => Err(bad(field(), format!("{x} is not a finite number"))),
                None => Ok(()),
            }
        }
        for (i, j) in self.joints.iter().enumerate() {
            let f = |name: &str| format!("joints[{}].{name}", i + 1);
            fin(|| f("alpha_deg"), &[j.alpha_deg])?;
            fin(|| f("a_mm"), &[j.a_mm])?;
            fin(|| f("beta_deg"), &[j.beta_deg])?;
            fin(|| f("theta_offset_deg"), &[j.theta_offset_deg])?;
            fin(|| f("d_mm"), &[j.d_mm])?;
            fin(|| f("compliance_deg_per_nm"), &[j.compliance_deg_per_nm])?;
            fin(|| f("limits_deg"), &j.limits_deg)?;
            fin(|| f("mass_kg"), &[j.mass_kg])?;
            fin(|| f("com_mm"), &j.com_mm)?;
            if j.limits_deg[0] >= j.limits_deg[1] {
                return Err(bad(
                    f("limits_deg"),
                    format!(
                        "limits out of order: min {} must be below max {}",
                        j.limits_deg[0], j.limits_deg[1]
                    ),
                ));
            }
            if j.mass_kg < 0.0 {
                return Err(bad(f("mass_kg"), format!("negative mass {}", j.mass_kg)));
            }
            if let Some(v) = j.max_speed_deg_s {
                fin(|| f("max_speed_deg_s"), &[v])?;
                if v <= 0.0 {
                    return Err(bad(
                        f("max_speed_deg_s"),
                        format!("speed {v} must be positive"),
                    ));
                }
            }
        }
        for (name, fr) in [("base", &self.base), ("tool", &self.tool)] {
            fin(|| format!("{name}.xyz_mm"), &fr.xyz_mm)?;
            fin(|| format!("{name}.zyx_deg"), &fr.zyx_deg)?;
        }
        fin(|| "payload.mass_kg".into(), &[self.payload.mass_kg])?;
        fin(|| "payload.com_mm".into(), &self.payload.com_mm)?;
        if self.payload.mass_kg < 0.0 {
            return Err(bad(
                "payload.mass_kg".into(),
                format!("negative mass {}", self.payload.mass_kg),
            ));
        }
        let up = self.gravity.world_up;
        fin(|| "gravity.world_up".into(), &up)?;
        if (up[0] * up[0] + up[1] * up[1] + up[2] * up[2]).sqrt() < 1e-9 {
            return Err(bad(
                "gravity.world_up".into(),
                "the up vector must not be zero",
            ));
        }
        if let Some(id) = &self.identify {
            let mut seen = std::collections::BTreeSet::new();
            for (k, name) in id.parameters.iter().enumerate() {
                if ParamId::from_name(name).is_none() {
                    return Err(bad(
                        format!("identify.parameters[{k}]"),
                        format!("unknown parameter `{name}`"),
                    ));
                }
                if !seen.insert(name.as_str()) {
                    return Err(bad(
                        format!("identify.parameters[{k}]"),
                        format!("`{name}` is listed twice"),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The parameters to identify: the file's `[identify]` list, or the thesis' 31.
    pub fn identified_parameters(&self) -> Vec<ParamId> {
        match &self.identify {
            Some(id) => id
                .parameters
                .iter()
                .filter_map(|n| ParamId::from_name(n))
                .collect(),
            None => crate::params::THESIS_IDENTIFIED
                .iter()
                .filter_map(|n| ParamId::from_name(n))
                .collect(),
        }
    }

    /// Joint limits in rad.
    pub fn limits_rad(&self) -> [[f64; 2]; 6] {
        std::array::from_fn(|i| {
            let l = self.joints[i].limits_deg;
            [l[0].to_radians(), l[1].to_radians()]
        })
    }
}
