//! The robot model as a file describes it: the TOML of `docs/formats.md`, in file units
//! (mm, degrees, degrees per N·m, kg).
//!
//! The model keeps the file's units so that load → save → load is exact: a value read as
//! `90.005` is written back as `90.005`. The maths works on a compiled [`crate::Chain`]
//! (radians, cached sines), built from a model in a few hundred nanoseconds.

use serde::{Deserialize, Serialize};

use crate::error::{CoreError, ModelKind, Result};
use crate::params::ParamId;

/// Standard gravity, m/s², the value pinocchio and roboticstoolbox use by default.
pub const STANDARD_GRAVITY: f64 = 9.81;

/// The physical range of every length in a model file or measurement, ±mm (100 m: far
/// beyond any cell, far below where squares and sums of lengths overflow).
pub const MAX_LENGTH_MM: f64 = 1e5;
/// The physical range of every angle in a model file or measurement, ±degrees (ten turns).
pub const MAX_ANGLE_DEG: f64 = 3600.0;
/// The largest mass of a link or payload, kg.
pub const MAX_MASS_KG: f64 = 1e5;
/// The largest joint compliance, degrees per N·m (real joints are near 1e-4).
pub const MAX_COMPLIANCE_DEG_PER_NM: f64 = 1.0;
/// The largest transmission-error coefficient, degrees (real reducers: arcminutes). It
/// also keeps `q ↦ q + h(q)` monotonic, so a joint angle has one reading.
pub const MAX_HARMONIC_DEG: f64 = 1.0;
/// The largest axis speed, degrees per second.
pub const MAX_SPEED_DEG_S: f64 = 1e5;
/// The largest component of `gravity.world_up` (a direction; normalised on load).
pub const MAX_UP_COMPONENT: f64 = 1e5;
/// How far a joint reading in a measurement or point file may lie beyond the model's
/// limits, degrees: room for encoder noise and soft limits set inside the model's, and
/// nothing like a reading no arm of the model can produce (q1 = 5000°).
pub const JOINT_LIMIT_MARGIN_DEG: f64 = 5.0;

/// Check that every value in `v` is finite and within ±`max` (`unit` for the message);
/// the error names the field of a file of `kind`.
pub(crate) fn check_range(
    kind: ModelKind,
    field: impl Fn() -> String,
    v: &[f64],
    max: f64,
    unit: &str,
) -> Result<()> {
    for x in v {
        if !x.is_finite() {
            return Err(CoreError::model_invalid(
                kind,
                field(),
                format!("{x} is not a finite number"),
            ));
        }
        if x.abs() > max {
            return Err(CoreError::model_invalid(
                kind,
                field(),
                format!("{x} is outside the physical range ±{max} {unit}"),
            ));
        }
    }
    Ok(())
}

/// Refuse joint readings `q` (rad) beyond `model`'s limits by more than `margin_deg`:
/// measurement and point files are checked with this where they meet the model, before
/// they become observations.
pub fn check_joints_within_limits(model: &RobotModel, q: &[f64; 6], margin_deg: f64) -> Result<()> {
    for (k, (j, &v)) in model.joints.iter().zip(q).enumerate() {
        let deg = v.to_degrees();
        let [lo, hi] = j.limits_deg;
        if !(deg >= lo - margin_deg && deg <= hi + margin_deg) {
            return Err(CoreError::JointOutsideLimits {
                joint: k + 1,
                value_deg: deg,
                min_deg: lo,
                max_deg: hi,
                margin_deg,
            });
        }
    }
    Ok(())
}

/// One MDH row (joint i): `T = Rx(alpha) Tx(a) Ry(beta) Rz(theta) Tz(d)` with
/// `theta = q + theta_offset + h(q) + compliance·τ`, where `h` is the joint's transmission
/// error in its first two harmonics of the joint turn (`harmonics_deg`, usually 0);
/// plus the link's mass data and limits.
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
    /// Transmission error of joint i, degrees: `[s1, c1, s2, c2]` in
    /// `h(q) = s1·sin q + c1·cos q + s2·sin 2q + c2·cos 2q` (a reducer's once- and
    /// twice-per-turn error; identified only when asked for, `docs/formats.md`).
    #[serde(default, skip_serializing_if = "is_zero4")]
    pub harmonics_deg: [f64; 4],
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

fn is_zero4(v: &[f64; 4]) -> bool {
    v.iter().all(|x| *x == 0.0)
}

/// Values smaller than this (mm or degrees) in a model computed from frames (an import,
/// a placed cell) are rounding residue and are written as 0.
pub const ROUNDING_RESIDUE: f64 = 1e-12;

/// A frame given as `Tr(x, y, z) Rz(alpha) Ry(beta) Rx(gamma)` (thesis eq. 3.5).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameSpec {
    /// Translation, mm.
    pub xyz_mm: [f64; 3],
    /// ZYX angles (alpha, beta, gamma), degrees.
    pub zyx_deg: [f64; 3],
}

impl FrameSpec {
    /// The frame it describes (mm, rad inside).
    pub fn frame(&self) -> crate::frame::Frame {
        crate::frame::Frame::from_xyz_zyx(self.xyz_mm, self.zyx_deg.map(f64::to_radians))
    }

    /// The spec of a frame, the inverse of [`FrameSpec::frame`]; values below
    /// [`ROUNDING_RESIDUE`] are written as 0 so that files read cleanly.
    pub fn of_frame(f: &crate::frame::Frame) -> FrameSpec {
        let tidy = |x: f64| if x.abs() < ROUNDING_RESIDUE { 0.0 } else { x };
        let zyx = f.zyx();
        FrameSpec {
            xyz_mm: [tidy(f.p[0]), tidy(f.p[1]), tidy(f.p[2])],
            zyx_deg: zyx.map(|a| tidy(a.to_degrees())),
        }
    }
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

/// A joint as the file gives it: like [`Joint`] but with a `limits_deg` list of any length,
/// so that a wrong count is reported naming `joints[i].limits_deg`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct JointFile {
    alpha_deg: f64,
    a_mm: f64,
    #[serde(default)]
    beta_deg: f64,
    #[serde(default)]
    theta_offset_deg: f64,
    d_mm: f64,
    #[serde(default)]
    compliance_deg_per_nm: f64,
    #[serde(default)]
    harmonics_deg: [f64; 4],
    limits_deg: Vec<f64>,
    #[serde(default)]
    mass_kg: f64,
    #[serde(default)]
    com_mm: [f64; 3],
    #[serde(default)]
    max_speed_deg_s: Option<f64>,
}

impl JointFile {
    /// The joint, or an error naming `joints[i].limits_deg` (`i` 1-based, as messages say).
    fn into_joint(self, i: usize) -> Result<Joint> {
        let n = self.limits_deg.len();
        let limits_deg: [f64; 2] = self.limits_deg.try_into().map_err(|_| {
            CoreError::model_invalid(
                ModelKind::Robot,
                format!("joints[{i}].limits_deg"),
                format!("exactly 2 values [min, max] are required, found {n}"),
            )
        })?;
        Ok(Joint {
            alpha_deg: self.alpha_deg,
            a_mm: self.a_mm,
            beta_deg: self.beta_deg,
            theta_offset_deg: self.theta_offset_deg,
            d_mm: self.d_mm,
            compliance_deg_per_nm: self.compliance_deg_per_nm,
            harmonics_deg: self.harmonics_deg,
            limits_deg,
            mass_kg: self.mass_kg,
            com_mm: self.com_mm,
            max_speed_deg_s: self.max_speed_deg_s,
        })
    }
}

/// The on-disk shape: like [`RobotModel`] but with a joint list of any length, so that a
/// wrong count is reported as such rather than as a serde length error. `J` is
/// [`JointFile`] when reading, [`Joint`] when writing.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RobotFile<J> {
    name: String,
    joints: Vec<J>,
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
        let file: RobotFile<JointFile> =
            toml::from_str(text).map_err(|e| CoreError::ModelSyntax {
                message: format!("robot model: {}", e.to_string().trim_end()),
            })?;
        let n = file.joints.len();
        let joints = file
            .joints
            .into_iter()
            .enumerate()
            .map(|(k, j)| j.into_joint(k + 1))
            .collect::<Result<Vec<Joint>>>()?;
        let joints: [Joint; 6] = joints.try_into().map_err(|_| {
            CoreError::model_invalid(
                ModelKind::Robot,
                "joints",
                format!("exactly 6 [[joints]] tables are required, found {n}"),
            )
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

    /// Check every field: finite, within its physical range (the `MAX_*` constants),
    /// limits ordered, masses ≥ 0; the error names the first bad one.
    pub fn validate(&self) -> Result<()> {
        for (i, j) in self.joints.iter().enumerate() {
            validate_joint(i + 1, j)?;
        }
        for (name, fr) in [("base", &self.base), ("tool", &self.tool)] {
            let rk = ModelKind::Robot;
            check_range(
                rk,
                || format!("{name}.xyz_mm"),
                &fr.xyz_mm,
                MAX_LENGTH_MM,
                "mm",
            )?;
            check_range(
                rk,
                || format!("{name}.zyx_deg"),
                &fr.zyx_deg,
                MAX_ANGLE_DEG,
                "°",
            )?;
        }
        self.validate_payload_and_gravity()?;
        if let Some(id) = &self.identify {
            validate_identify(id)?;
        }
        Ok(())
    }

    fn validate_payload_and_gravity(&self) -> Result<()> {
        let bad =
            |field: &str, reason: String| CoreError::model_invalid(ModelKind::Robot, field, reason);
        let m = self.payload.mass_kg;
        check_range(
            ModelKind::Robot,
            || "payload.mass_kg".into(),
            &[m],
            MAX_MASS_KG,
            "kg",
        )?;
        let com = &self.payload.com_mm;
        check_range(
            ModelKind::Robot,
            || "payload.com_mm".into(),
            com,
            MAX_LENGTH_MM,
            "mm",
        )?;
        if m < 0.0 {
            return Err(bad("payload.mass_kg", format!("negative mass {m}")));
        }
        let up = self.gravity.world_up;
        check_range(
            ModelKind::Robot,
            || "gravity.world_up".into(),
            &up,
            MAX_UP_COMPONENT,
            "",
        )?;
        if (up[0] * up[0] + up[1] * up[1] + up[2] * up[2]).sqrt() < 1e-9 {
            return Err(bad(
                "gravity.world_up",
                "the up vector must not be zero".into(),
            ));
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

/// Check one joint's fields (`i` 1-based, as messages name it).
fn validate_joint(i: usize, j: &Joint) -> Result<()> {
    let rk = ModelKind::Robot;
    let f = |name: &'static str| move || format!("joints[{i}].{name}");
    check_range(rk, f("alpha_deg"), &[j.alpha_deg], MAX_ANGLE_DEG, "°")?;
    check_range(rk, f("a_mm"), &[j.a_mm], MAX_LENGTH_MM, "mm")?;
    check_range(rk, f("beta_deg"), &[j.beta_deg], MAX_ANGLE_DEG, "°")?;
    check_range(
        rk,
        f("theta_offset_deg"),
        &[j.theta_offset_deg],
        MAX_ANGLE_DEG,
        "°",
    )?;
    check_range(rk, f("d_mm"), &[j.d_mm], MAX_LENGTH_MM, "mm")?;
    let c = j.compliance_deg_per_nm;
    check_range(
        rk,
        f("compliance_deg_per_nm"),
        &[c],
        MAX_COMPLIANCE_DEG_PER_NM,
        "°/(N·m)",
    )?;
    check_range(
        rk,
        f("harmonics_deg"),
        &j.harmonics_deg,
        MAX_HARMONIC_DEG,
        "°",
    )?;
    check_range(rk, f("limits_deg"), &j.limits_deg, MAX_ANGLE_DEG, "°")?;
    check_range(rk, f("mass_kg"), &[j.mass_kg], MAX_MASS_KG, "kg")?;
    check_range(rk, f("com_mm"), &j.com_mm, MAX_LENGTH_MM, "mm")?;
    if j.limits_deg[0] >= j.limits_deg[1] {
        return Err(CoreError::model_invalid(
            rk,
            f("limits_deg")(),
            format!(
                "limits out of order: min {} must be below max {}",
                j.limits_deg[0], j.limits_deg[1]
            ),
        ));
    }
    if j.mass_kg < 0.0 {
        return Err(CoreError::model_invalid(
            rk,
            f("mass_kg")(),
            format!("negative mass {}", j.mass_kg),
        ));
    }
    if let Some(v) = j.max_speed_deg_s {
        check_range(rk, f("max_speed_deg_s"), &[v], MAX_SPEED_DEG_S, "°/s")?;
        if v <= 0.0 {
            return Err(CoreError::model_invalid(
                rk,
                f("max_speed_deg_s")(),
                format!("speed {v} must be positive"),
            ));
        }
    }
    Ok(())
}

/// Check the `[identify]` list: known names, none twice.
fn validate_identify(id: &Identify) -> Result<()> {
    let mut seen = std::collections::BTreeSet::new();
    for (k, name) in id.parameters.iter().enumerate() {
        let field = || format!("identify.parameters[{k}]");
        if ParamId::from_name(name).is_none() {
            return Err(CoreError::model_invalid(
                ModelKind::Robot,
                field(),
                format!("unknown parameter `{name}`"),
            ));
        }
        if !seen.insert(name.as_str()) {
            return Err(CoreError::model_invalid(
                ModelKind::Robot,
                field(),
                format!("`{name}` is listed twice"),
            ));
        }
    }
    Ok(())
}
