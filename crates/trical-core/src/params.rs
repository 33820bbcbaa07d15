//! The parameter vector of a robot model: every number of the kinematic and stiffness
//! model by a stable name, with its unit.
//!
//! Names follow the thesis' indices (`docs/formats.md`): `alpha0..alpha5`, `a0..a5` and
//! `beta0..beta5` are α_{i-1}, a_{i-1}, β_{i-1} of joints 1..6; `theta1..theta6` (the
//! offsets), `d1..d6` and `c1..c6` are joint i's; then the base and tool frames; then each
//! joint's transmission error `theta{i}_sin1, _cos1, _sin2, _cos2` (the coefficients of
//! sin q, cos q, sin 2q, cos 2q in θ_i). That is 72 parameters; the thesis' model uses 43
//! of them (the first 48 but `beta0, beta1, beta3..beta5`).

use crate::error::{CoreError, Result};
use crate::model::RobotModel;

/// The unit a parameter has in files, reports and the Python API.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Unit {
    /// Millimetres.
    Mm,
    /// Degrees.
    Deg,
    /// Degrees per newton-metre (a joint compliance).
    DegPerNm,
}

impl Unit {
    /// The unit as written in reports: `mm`, `deg`, `deg/Nm`.
    pub fn symbol(self) -> &'static str {
        match self {
            Unit::Mm => "mm",
            Unit::Deg => "deg",
            Unit::DegPerNm => "deg/Nm",
        }
    }

    /// Factor from this unit to the one the maths uses (mm, rad, rad/N·m).
    pub fn to_internal(self) -> f64 {
        match self {
            Unit::Mm => 1.0,
            Unit::Deg | Unit::DegPerNm => std::f64::consts::PI / 180.0,
        }
    }
}

/// What a parameter is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ParamKind {
    /// α_{i-1} of joint `i+1` (index i = 0..5).
    Alpha(usize),
    /// a_{i-1} of joint `i+1`.
    A(usize),
    /// β_{i-1} of joint `i+1`.
    Beta(usize),
    /// θ offset of joint `i+1`.
    Theta(usize),
    /// d of joint `i+1`.
    D(usize),
    /// Compliance of joint `i+1`.
    C(usize),
    /// Base frame component: 0..3 = x, y, z; 3..6 = alpha, beta, gamma.
    Base(usize),
    /// Tool frame component, as `Base`.
    Tool(usize),
    /// Transmission-error coefficient of joint `i+1`: term 0..4 = sin q, cos q, sin 2q,
    /// cos 2q.
    Harmonic(usize, usize),
}

/// Number of parameters in the full vector.
pub const N_PARAMS: usize = 72;

/// Index of the first transmission-error parameter (`theta1_sin1`).
const FIRST_HARMONIC: usize = 48;

/// Every parameter name, in vector order (joint blocks of six, then base, then tool).
pub const NAMES: [&str; N_PARAMS] = [
    "alpha0",
    "a0",
    "beta0",
    "theta1",
    "d1",
    "c1", //
    "alpha1",
    "a1",
    "beta1",
    "theta2",
    "d2",
    "c2", //
    "alpha2",
    "a2",
    "beta2",
    "theta3",
    "d3",
    "c3", //
    "alpha3",
    "a3",
    "beta3",
    "theta4",
    "d4",
    "c4", //
    "alpha4",
    "a4",
    "beta4",
    "theta5",
    "d5",
    "c5", //
    "alpha5",
    "a5",
    "beta5",
    "theta6",
    "d6",
    "c6", //
    "base_x",
    "base_y",
    "base_z",
    "base_alpha",
    "base_beta",
    "base_gamma", //
    "tool_x",
    "tool_y",
    "tool_z",
    "tool_alpha",
    "tool_beta",
    "tool_gamma", //
    "theta1_sin1",
    "theta1_cos1",
    "theta1_sin2",
    "theta1_cos2",
    "theta2_sin1",
    "theta2_cos1",
    "theta2_sin2",
    "theta2_cos2",
    "theta3_sin1",
    "theta3_cos1",
    "theta3_sin2",
    "theta3_cos2",
    "theta4_sin1",
    "theta4_cos1",
    "theta4_sin2",
    "theta4_cos2",
    "theta5_sin1",
    "theta5_cos1",
    "theta5_sin2",
    "theta5_cos2",
    "theta6_sin1",
    "theta6_cos1",
    "theta6_sin2",
    "theta6_cos2",
];

/// The thesis' 31 identified parameters (26 geometric + 5 compliances), the default of
/// `[identify]`.
pub const THESIS_IDENTIFIED: [&str; 31] = [
    "base_x",
    "base_y",
    "base_z",
    "base_alpha",
    "base_beta",
    "base_gamma", //
    "alpha1",
    "alpha2",
    "alpha3",
    "alpha4",
    "alpha5", //
    "a1",
    "a2",
    "a3",
    "a4",
    "a5", //
    "d3",
    "d4",
    "d5",
    "d6", //
    "theta2",
    "theta3",
    "theta4",
    "theta5",
    "theta6", //
    "beta2",
    "c2",
    "c3",
    "c4",
    "c5",
    "c6",
];

/// The parameters of the thesis' model (43 = 24 MDH + `beta2` + 12 base/tool + 6 compliances).
pub fn thesis_model_parameters() -> Vec<ParamId> {
    ParamId::all()
        .filter(|p| {
            !matches!(p.kind(), ParamKind::Beta(i) if i != 2)
                && !matches!(p.kind(), ParamKind::Harmonic(..))
        })
        .collect()
}

/// The transmission-error parameters of the given joints (0-based), in vector order.
pub fn harmonic_parameters(joints: &[usize]) -> Vec<ParamId> {
    ParamId::all()
        .filter(|p| matches!(p.kind(), ParamKind::Harmonic(j, _) if joints.contains(&j)))
        .collect()
}

/// A parameter, by its index in [`NAMES`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ParamId(u8);

impl ParamId {
    /// Every parameter, in vector order.
    pub fn all() -> impl Iterator<Item = ParamId> {
        (0..N_PARAMS as u8).map(ParamId)
    }

    /// The parameter of a name, if it exists.
    pub fn from_name(name: &str) -> Option<ParamId> {
        NAMES
            .iter()
            .position(|n| *n == name)
            .map(|i| ParamId(i as u8))
    }

    /// The parameter of a name, or an error naming it.
    pub fn parse(name: &str) -> Result<ParamId> {
        Self::from_name(name).ok_or_else(|| CoreError::UnknownParameter { name: name.into() })
    }

    /// Its index in the full vector.
    pub fn index(self) -> usize {
        self.0 as usize
    }

    /// Its stable name.
    pub fn name(self) -> &'static str {
        NAMES[self.index()]
    }

    /// What it is.
    pub fn kind(self) -> ParamKind {
        let i = self.index();
        if i < 36 {
            let j = i / 6;
            match i % 6 {
                0 => ParamKind::Alpha(j),
                1 => ParamKind::A(j),
                2 => ParamKind::Beta(j),
                3 => ParamKind::Theta(j),
                4 => ParamKind::D(j),
                _ => ParamKind::C(j),
            }
        } else if i < 42 {
            ParamKind::Base(i - 36)
        } else if i < FIRST_HARMONIC {
            ParamKind::Tool(i - 42)
        } else {
            let h = i - FIRST_HARMONIC;
            ParamKind::Harmonic(h / 4, h % 4)
        }
    }

    /// Its unit on the outside.
    pub fn unit(self) -> Unit {
        match self.kind() {
            ParamKind::A(_) | ParamKind::D(_) => Unit::Mm,
            ParamKind::C(_) => Unit::DegPerNm,
            ParamKind::Base(k) | ParamKind::Tool(k) if k < 3 => Unit::Mm,
            _ => Unit::Deg,
        }
    }
}

impl std::fmt::Display for ParamId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl RobotModel {
    /// The value of a parameter in its outside unit (mm, deg, deg/N·m).
    pub fn param(&self, p: ParamId) -> f64 {
        match p.kind() {
            ParamKind::Alpha(j) => self.joints[j].alpha_deg,
            ParamKind::A(j) => self.joints[j].a_mm,
            ParamKind::Beta(j) => self.joints[j].beta_deg,
            ParamKind::Theta(j) => self.joints[j].theta_offset_deg,
            ParamKind::D(j) => self.joints[j].d_mm,
            ParamKind::C(j) => self.joints[j].compliance_deg_per_nm,
            ParamKind::Base(k) if k < 3 => self.base.xyz_mm[k],
            ParamKind::Base(k) => self.base.zyx_deg[k - 3],
            ParamKind::Tool(k) if k < 3 => self.tool.xyz_mm[k],
            ParamKind::Tool(k) => self.tool.zyx_deg[k - 3],
            ParamKind::Harmonic(j, h) => self.joints[j].harmonics_deg[h],
        }
    }

    /// A mutable reference to a parameter's value (outside unit).
    fn param_mut(&mut self, p: ParamId) -> &mut f64 {
        match p.kind() {
            ParamKind::Alpha(j) => &mut self.joints[j].alpha_deg,
            ParamKind::A(j) => &mut self.joints[j].a_mm,
            ParamKind::Beta(j) => &mut self.joints[j].beta_deg,
            ParamKind::Theta(j) => &mut self.joints[j].theta_offset_deg,
            ParamKind::D(j) => &mut self.joints[j].d_mm,
            ParamKind::C(j) => &mut self.joints[j].compliance_deg_per_nm,
            ParamKind::Base(k) if k < 3 => &mut self.base.xyz_mm[k],
            ParamKind::Base(k) => &mut self.base.zyx_deg[k - 3],
            ParamKind::Tool(k) if k < 3 => &mut self.tool.xyz_mm[k],
            ParamKind::Tool(k) => &mut self.tool.zyx_deg[k - 3],
            ParamKind::Harmonic(j, h) => &mut self.joints[j].harmonics_deg[h],
        }
    }

    /// Set a parameter (outside unit). Non-finite values are refused.
    pub fn set_param(&mut self, p: ParamId, value: f64) -> Result<()> {
        crate::error::finite(|| format!("parameter `{}`", p.name()), value)?;
        *self.param_mut(p) = value;
        Ok(())
    }

    /// The value of a parameter by name.
    pub fn get_by_name(&self, name: &str) -> Result<f64> {
        Ok(self.param(ParamId::parse(name)?))
    }

    /// Set a parameter by name.
    pub fn set_by_name(&mut self, name: &str, value: f64) -> Result<()> {
        self.set_param(ParamId::parse(name)?, value)
    }

    /// The model with every joint's transmission-error terms added to its identified
    /// parameters (the `[identify]` list, or the thesis' 31): what a plan for an
    /// identification with harmonics maximises O1 over, and what a prediction made before
    /// measuring linearises (the cross-validation's choice is not known yet).
    pub fn with_harmonics_identified(&self) -> RobotModel {
        let mut p = self.identified_parameters();
        for h in harmonic_parameters(&[0, 1, 2, 3, 4, 5]) {
            if !p.contains(&h) {
                p.push(h);
            }
        }
        let mut m = self.clone();
        m.identify = Some(crate::model::Identify {
            parameters: p.iter().map(|p| p.name().to_string()).collect(),
        });
        m
    }

    /// The full parameter vector ([`N_PARAMS`] values, outside units), in [`NAMES`] order.
    pub fn parameter_vector(&self) -> [f64; N_PARAMS] {
        std::array::from_fn(|i| self.param(ParamId(i as u8)))
    }
}
