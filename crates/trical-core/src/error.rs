//! The errors of trical-core: each says what went wrong and where.

use thiserror::Error;

/// Everything core can refuse. Bad input is one of these, never a panic.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CoreError {
    /// A TOML file (robot model, artifact, cell) does not parse (syntax, wrong type,
    /// unknown key); the message says which file kind.
    #[error("{message}")]
    ModelSyntax {
        /// The parser's message, with line and column.
        message: String,
    },
    /// A field of a model file (robot model, artifact, cell, collision model) has an
    /// invalid value; `kind` says which file kind, so the message points at the right file.
    #[error("{kind}: `{field}`: {reason}")]
    ModelInvalid {
        /// Which kind of file the field is in.
        kind: ModelKind,
        /// Path of the field, e.g. `joints[3].limits_deg`.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A joint reading beyond the model's limits by more than the allowed margin: no arm
    /// of this model can report it (a corrupted file, the wrong robot model).
    #[error(
        "q{joint} = {value_deg}° is outside the joint limits [{min_deg}, {max_deg}]° by more than the {margin_deg}° margin"
    )]
    JointOutsideLimits {
        /// The joint, 1-based.
        joint: usize,
        /// The reading, degrees.
        value_deg: f64,
        /// The model's lower limit, degrees.
        min_deg: f64,
        /// The model's upper limit, degrees.
        max_deg: f64,
        /// The margin allowed beyond the limits, degrees.
        margin_deg: f64,
    },
    /// A parameter name that trical does not know.
    #[error(
        "unknown parameter `{name}` (known: alpha0..alpha5, a0..a5, beta0..beta5, theta1..theta6, d1..d6, c1..c6, base_x..base_gamma, tool_x..tool_gamma)"
    )]
    UnknownParameter {
        /// The name given.
        name: String,
    },
    /// A value that must be finite was not.
    #[error("{what}: value {value} is not finite")]
    NotFinite {
        /// Which input.
        what: String,
        /// The value.
        value: f64,
    },
    /// An IK target out of reach of the arm.
    #[error("inverse kinematics: target unreachable ({reason})")]
    Unreachable {
        /// Why: which sub-problem has no solution.
        reason: String,
    },
    /// An IK target at (or numerically too close to) a singular configuration.
    #[error("inverse kinematics: target is singular ({kind} singularity)")]
    Singular {
        /// `shoulder`, `elbow` or `wrist`.
        kind: &'static str,
    },
    /// Every IK solution lies outside the joint limits.
    #[error("inverse kinematics: {n} solution(s) found, none inside the joint limits")]
    OutsideLimits {
        /// How many solutions there were before the limit check.
        n: usize,
    },
    /// The model is not of the analytic family (offset shoulder, parallel 2–3, spherical wrist).
    #[error("analytic inverse kinematics: model is not of the supported family: {reason}")]
    NotAnalytic {
        /// Which condition failed.
        reason: String,
    },
    /// The numerical IK did not converge.
    #[error(
        "numerical inverse kinematics did not converge after {iterations} iterations (position error {position_mm:.3e} mm, rotation error {rotation_rad:.3e} rad)"
    )]
    NoConvergence {
        /// Iterations spent.
        iterations: usize,
        /// Remaining position error, mm.
        position_mm: f64,
        /// Remaining rotation error, rad.
        rotation_rad: f64,
    },
    /// A measurement names a ball the artifact does not have.
    #[error("unknown ball {id}: the artifact has no ball with that id")]
    UnknownBall {
        /// The id given.
        id: u32,
    },
    /// The data leave parameters undetermined.
    #[error("rank-deficient identification: the measurements do not determine {}; remove them from [identify], add poses that move them, or ask for a truncated-SVD solution", .unidentifiable.join(" + "))]
    RankDeficient {
        /// The parameters in the unobservable direction(s), largest share first.
        unidentifiable: Vec<String>,
    },
    /// Fewer equations than parameters.
    #[error(
        "too few measurements: {equations} equations for {parameters} parameters (each pose gives 3)"
    )]
    TooFewMeasurements {
        /// Equations available (3 per measurement).
        equations: usize,
        /// Parameters asked for.
        parameters: usize,
    },
    /// An invalid option value.
    #[error("invalid option `{name}`: {reason}")]
    InvalidOption {
        /// The option.
        name: String,
        /// Why.
        reason: String,
    },
    /// Pose planning cannot meet its quota (too few candidate poses at a ball).
    #[error("pose planning: {reason}")]
    Planning {
        /// What is missing, and at which ball.
        reason: String,
    },
    /// The points of a rigid registration do not fix a transform (too few, collinear,
    /// mismatched counts).
    #[error("registration: {reason}")]
    Registration {
        /// Why.
        reason: String,
    },
    /// A linear-algebra routine failed (should not happen on finite data).
    #[error("linear algebra failed: {what}")]
    Numerical {
        /// Which routine.
        what: String,
    },
    /// A joint target (or the reference joints of a pose target) outside the joint
    /// limits: compensation refuses it instead of moving it into the limits, because the
    /// legal motion it would become (500° wrapped to 140°) is not the one programmed.
    #[error(
        "joint target A{joint} = {}° is outside the joint limits [{}°, {}°]",
        short_deg(.value_deg), short_deg(.min_deg), short_deg(.max_deg)
    )]
    JointTargetOutsideLimits {
        /// Which joint, 1-based (A1..A6).
        joint: usize,
        /// The value given, degrees.
        value_deg: f64,
        /// The lower limit, degrees.
        min_deg: f64,
        /// The upper limit, degrees.
        max_deg: f64,
    },
}

/// Degrees as a user typed them: rounded to 1e-9 (a degree → radian → degree round trip
/// turns 377 into 377.00000000000006).
fn short_deg(v: &f64) -> f64 {
    let r = (v * 1e9).round() / 1e9;
    if r.is_finite() { r } else { *v }
}

/// The kind of model file a [`CoreError::ModelInvalid`] is about: the word the message
/// starts with, so a user knows which file to open.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelKind {
    /// A robot model TOML.
    Robot,
    /// An artifact TOML.
    Artifact,
    /// A cell TOML.
    Cell,
    /// The collision model (the `[collision]` section of a cell file).
    Collision,
    /// A robot description (URDF) being converted to a model.
    Urdf,
}

impl std::fmt::Display for ModelKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            ModelKind::Robot => "robot model",
            ModelKind::Artifact => "artifact",
            ModelKind::Cell => "cell",
            ModelKind::Collision => "collision model",
            ModelKind::Urdf => "robot description (URDF)",
        })
    }
}

impl CoreError {
    /// A [`CoreError::ModelInvalid`] of a file of `kind`: the constructor every model-file
    /// reader uses (core, io's cell reader).
    pub fn model_invalid(
        kind: ModelKind,
        field: impl Into<String>,
        reason: impl Into<String>,
    ) -> CoreError {
        CoreError::ModelInvalid {
            kind,
            field: field.into(),
            reason: reason.into(),
        }
    }
}

/// Result alias for trical-core.
pub type Result<T> = std::result::Result<T, CoreError>;

/// Check that a value is finite, naming it in the error.
pub(crate) fn finite(what: impl FnOnce() -> String, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(CoreError::NotFinite {
            what: what(),
            value,
        })
    }
}
