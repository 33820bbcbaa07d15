//! The identifiable parameter set of a robot model, computed: which parameters a
//! calibration with a given kind of measurement can determine, and why each other one
//! cannot be (`docs/identifiability.md`).
//!
//! # Method
//!
//! The identification Jacobian (the one [`crate::identify()`] iterates on, from
//! [`Chain::point_jacobian`]) is built over a deterministic random pose set inside the
//! joint limits, with the model's masses, payload and gravity, so that a compliance is
//! seen exactly where gravity loads its joint. Its columns are scaled physically
//! ([`physical_scales`]: millimetres at the arm's reach), then orthogonalised one after
//! the other in a fixed **preference order** ([`preference_order`]) by modified
//! Gram–Schmidt with re-orthogonalisation — a QR factorisation whose pivoting is that
//! order rather than the largest remaining column. A column that keeps less than
//! [`IdentifiableOptions::tolerance`] of its norm after removing its projection onto the
//! columns kept before it is *exactly dependent* on them and is dropped; a column whose
//! norm is below the same fraction of the largest column's is *unseen* (no measurement
//! sees the parameter) and is dropped. Everything else is kept.
//!
//! Exact dependencies (the base frame absorbing joint 1, two d's along parallel axes, d6
//! and the tool's z) leave relative residuals at rounding level (≈ 1e-16 to 1e-15); the
//! weakest genuinely identifiable parameter of the KR6 keeps about a tenth of its column.
//! The default tolerance 1e-6 sits between with five orders of margin or more on either
//! side, so the set does not depend on the pose count or the seed once the poses are a
//! few dozen.
//!
//! # Why a preference order
//!
//! Of a group of mutually dependent parameters any one can be kept; which one is a
//! convention. The order makes the result stable and the conventional one:
//!
//! 1. the base frame (`base_x..base_gamma`), so that it absorbs joint 1's α0, a0, β0, θ1
//!    and d1;
//! 2. joint by joint, 1 to 6: α_{i-1}, a_{i-1}, β_{i-1}, θ_i;
//! 3. the d's from joint 6 down to joint 1, so that of two d's along parallel axes the
//!    later one is kept (the thesis keeps d3 and drops d2);
//! 4. the tool frame (x, y, z, then its rotations), after the joint geometry, so that d6
//!    and θ6 are kept and the tool translations they duplicate are dropped;
//! 5. the compliances c1..c6.
//!
//! # Candidates
//!
//! Every parameter of the model, except β_{i-1} where joint i's axis is not parallel to
//! joint i-1's: Hayati's β is modelled only where α_{i-1} is within
//! [`PARALLEL_AXES_DEG`] of 0° or 180° (the rule of the URDF import), the rows whose MDH common normal is undefined or
//! ill-conditioned; elsewhere β duplicates the other MDH parameters. Parameters known
//! from elsewhere (a TCP measured on a CMM) can be left out with
//! [`IdentifiableOptions::exclude`].
//!
//! # The expected count
//!
//! For position measurements of a 6R arm the number of independent kinematic parameters
//! is 4R + 2P + 6 − 3 = 27 (Everett, Driels & Mooring 1987; Roth, Mooring & Ravani 1987;
//! Zhuang, Roth & Hamano 1992: 4 per revolute joint, 2 per prismatic, 6 for the base, 6
//! for the tool, minus the 3 tool rotations a point measurement cannot see), plus one
//! compliance per joint that gravity loads. On the KR6 R700 that is 27 + 5 (c2..c6; axis 1
//! is vertical, so c1 carries no gravity torque) = 32: the thesis' 31 and `tool_x`. The
//! thesis took the TCP from the probe's CMM measurement and identified none of the tool
//! frame: with the tool translation excluded the computed set is exactly the thesis' 31.
//!
//! # Measurement kinds
//!
//! A TriCal ball measurement and a laser-tracker point are the same equation, a known
//! world point equal to a point fixed in the TCP frame ([`crate::observation`]): both
//! give three position equations per pose and so the same identifiable set. The kind is
//! part of the interface so that a measurement that sees more (a full pose) or less (a
//! distance) can get its own rows without changing the callers.
//!
//! Pure and deterministic: the same model, kind and options give the same set.

use nalgebra::{DMatrix, DVector, Vector3};

use crate::chain::{Chain, Joints};
use crate::error::{CoreError, Result};
use crate::identify::physical_scales;
use crate::jacobian::JacobianWorkspace;
use crate::model::{Identify, RobotModel};
use crate::observation::{Observation, Source};
use crate::params::{ParamId, ParamKind};
use crate::serial_chain::PARALLEL_AXES_DEG;

/// A dependency coefficient is reported when its share of the dropped column (the kept
/// column times its coefficient, relative to the dropped column, both scaled) is above
/// this: smaller shares are rounding.
pub const DEPENDENCY_SHARE_MIN: f64 = 1e-6;

/// What the calibration measures at each pose.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MeasurementKind {
    /// TriCal ball measurements: the TCP's position at a known ball centre.
    Balls,
    /// 3-D points of a laser tracker (or any instrument): the TCP's position.
    Points,
}

impl MeasurementKind {
    /// The kind's name in files and on the command line: `balls`, `points`.
    pub fn name(self) -> &'static str {
        match self {
            MeasurementKind::Balls => "balls",
            MeasurementKind::Points => "points",
        }
    }
}

/// Options of [`identifiable_parameters`].
#[derive(Debug, Clone, PartialEq)]
pub struct IdentifiableOptions {
    /// Number of random poses (each gives three equations). At least a third of the
    /// candidate count; the default 200 gives every dependency a wide margin.
    pub poses: usize,
    /// Seed of the pose generator (the set is the same for any seed; the numbers in the
    /// report move slightly).
    pub seed: u64,
    /// Relative tolerance in (0, 1): a column keeping less than this fraction of its norm
    /// against the columns kept before it is dependent; one below this fraction of the
    /// largest column's norm is unseen.
    pub tolerance: f64,
    /// Parameters left out of the candidates (known from elsewhere, e.g. the TCP from a
    /// CMM measurement of the probe); they are reported as excluded.
    pub exclude: Vec<ParamId>,
}

impl Default for IdentifiableOptions {
    fn default() -> Self {
        Self {
            poses: 200,
            seed: 1,
            tolerance: 1e-6,
            exclude: Vec::new(),
        }
    }
}

impl IdentifiableOptions {
    /// Refuse a pose count of zero and a tolerance outside (0, 1).
    pub fn validate(&self) -> Result<()> {
        if self.poses == 0 {
            return Err(CoreError::InvalidOption {
                name: "number of poses".into(),
                reason: "at least one pose is needed (a few dozen for a meaningful set)".into(),
            });
        }
        if !(self.tolerance.is_finite() && self.tolerance > 0.0 && self.tolerance < 1.0) {
            return Err(CoreError::InvalidOption {
                name: "tolerance".into(),
                reason: format!("{} is not a number in (0, 1)", self.tolerance),
            });
        }
        Ok(())
    }
}

/// One kept parameter a dropped one depends on: a change δ of the dropped parameter moves
/// every measured point as `coefficient · δ` of this one does (outside units: mm, deg,
/// deg/N·m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dependency {
    /// The kept parameter.
    pub param: ParamId,
    /// The coefficient (outside units of the dropped parameter per outside unit of this).
    pub coefficient: f64,
}

/// Why a parameter is not identifiable.
#[derive(Debug, Clone, PartialEq)]
pub enum DropReason {
    /// Its column is zero: no measurement of this kind sees it.
    Unseen,
    /// Its column is a combination of kept columns (largest share first).
    Dependent {
        /// The kept parameters of the combination.
        on: Vec<Dependency>,
    },
    /// Left out by [`IdentifiableOptions::exclude`].
    Excluded,
    /// A compliance of a model without link masses: its holding torques are the
    /// payload's alone and miss the arm's own weight, which causes most of a real arm's
    /// deflection (the KR6: 28 kg of links against a 6 kg probe); a compliance fitted to
    /// the payload's torque would absorb that weight's effect — and, where the arm moves
    /// little, joint offsets too (c·τ of a nearly constant τ is an offset).
    NoLinkMasses,
}

/// A dropped parameter and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Dropped {
    /// The parameter.
    pub param: ParamId,
    /// Why it is dropped.
    pub reason: DropReason,
    /// Fraction of its scaled column left after removing the kept columns (0 for
    /// excluded parameters; 1 would be fully independent).
    pub residual: f64,
}

impl Dropped {
    /// The reason in words, for reports: what, and for an unseen parameter why.
    pub fn explain(&self) -> String {
        match &self.reason {
            DropReason::Excluded => "excluded: known from elsewhere, not identified".into(),
            DropReason::NoLinkMasses => {
                "the model has no link masses: its torques miss the arm's own weight \
                 (give mass_kg and com_mm to identify compliance)"
                    .into()
            }
            DropReason::Unseen => format!("no measurement sees it: {}", unseen_why(self.param)),
            DropReason::Dependent { on } => {
                let terms: Vec<String> = on
                    .iter()
                    .map(|d| format!("{:+.4}·{}", d.coefficient, d.param))
                    .collect();
                let names: Vec<&str> = on.iter().map(|d| d.param.name()).collect();
                format!(
                    "exactly dependent on {} ({} ≡ {})",
                    names.join(", "),
                    self.param,
                    terms.join(" ")
                )
            }
        }
    }
}

/// Why a parameter's column is zero, by what it is.
fn unseen_why(p: ParamId) -> &'static str {
    match p.kind() {
        ParamKind::Tool(k) if k >= 3 => {
            "a point at the TCP does not move when the tool frame turns about it (position-only measurements)"
        }
        ParamKind::C(_) => {
            "gravity loads this joint at no pose (its axis is vertical, or the model has no masses and no payload)"
        }
        _ => "it moves no measured point at any pose",
    }
}

/// The identifiable set of a model for a measurement kind.
#[derive(Debug, Clone, PartialEq)]
pub struct IdentifiableSet {
    /// The measurement kind it was computed for.
    pub kind: MeasurementKind,
    /// The identifiable parameters, in the canonical order of [`crate::params::NAMES`].
    pub kept: Vec<ParamId>,
    /// The candidates that are not, in preference order, each with its reason.
    pub dropped: Vec<Dropped>,
    /// Every parameter considered: the excluded ones, then the candidates in preference
    /// order ([`preference_order`]).
    pub candidates: Vec<ParamId>,
    /// Singular values of the scaled Jacobian of the kept parameters, largest first (mm
    /// at the arm's reach per unit pose set; their ratio is what matters).
    pub singular_values: Vec<f64>,
    /// Largest over smallest singular value of that Jacobian.
    pub condition_number: f64,
    /// Number of poses the Jacobian was built on.
    pub poses: usize,
}

impl IdentifiableSet {
    /// The kept parameters' names, canonical order (what `[identify] parameters` holds).
    pub fn names(&self) -> Vec<String> {
        self.kept.iter().map(|p| p.name().to_string()).collect()
    }

    /// `model` with its `[identify]` list set to this set.
    pub fn apply_to(&self, model: &RobotModel) -> RobotModel {
        with_identify(model, &self.kept)
    }
}

/// `model` with `identify: Some(Identify { parameters })` set to `params` (canonical order,
/// no duplicates), written by [`RobotModel::to_toml_string`] as `[identify] parameters`.
pub fn with_identify(model: &RobotModel, params: &[ParamId]) -> RobotModel {
    let mut sorted = params.to_vec();
    sorted.sort();
    sorted.dedup();
    let mut out = model.clone();
    out.identify = Some(Identify {
        parameters: sorted.iter().map(|p| p.name().to_string()).collect(),
    });
    out
}

/// Whether joint `i+1`'s axis is parallel (or nearly: within
/// [`PARALLEL_AXES_DEG`], the rule the URDF import uses to choose the β form) to the
/// previous one's (for i = 0: to the base frame's z), i.e. whether β_i is modelled: there
/// the MDH common normal, and with it d_{i-1}, is undefined or ill-conditioned, and
/// Hayati's β keeps the model continuous.
pub fn parallel_to_previous(model: &RobotModel, i: usize) -> bool {
    model.joints[i].alpha_deg.to_radians().sin().abs() < PARALLEL_AXES_DEG.to_radians().sin()
}

/// The candidates of `model` in preference order (see the module documentation), without
/// the parameters of `exclude`.
pub fn preference_order(model: &RobotModel, exclude: &[ParamId]) -> Vec<ParamId> {
    let by = |kind: ParamKind| ParamId::all().find(|p| p.kind() == kind);
    let mut order: Vec<ParamKind> = (0..6).map(ParamKind::Base).collect();
    for i in 0..6 {
        order.push(ParamKind::Alpha(i));
        order.push(ParamKind::A(i));
        if parallel_to_previous(model, i) {
            order.push(ParamKind::Beta(i));
        }
        order.push(ParamKind::Theta(i));
    }
    order.extend((0..6).rev().map(ParamKind::D));
    order.extend((0..6).map(ParamKind::Tool));
    order.extend((0..6).map(ParamKind::C));
    order
        .into_iter()
        .filter_map(by)
        .filter(|p| !exclude.contains(p))
        .collect()
}

/// SplitMix64: a tiny deterministic generator, so the pose set does not change with a
/// version of a random-number crate.
fn splitmix(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// `n` joint sets drawn uniformly inside `model`'s joint limits (rad), deterministic in
/// `seed`.
pub fn random_poses(model: &RobotModel, n: usize, seed: u64) -> Vec<Joints> {
    let limits = model.limits_rad();
    let mut state = seed;
    (0..n)
        .map(|_| {
            std::array::from_fn(|i| {
                limits[i][0] + (limits[i][1] - limits[i][0]) * splitmix(&mut state)
            })
        })
        .collect()
}

/// The observations a measurement kind makes at `poses`: a point at the TCP (r = 0, the
/// fully centred ball or the tracker's reflector), the model's payload, unit weights.
fn observations(kind: MeasurementKind, poses: &[Joints]) -> Vec<Observation> {
    poses
        .iter()
        .map(|q| Observation {
            q: *q,
            r: Vector3::zeros(),
            target: Vector3::zeros(),
            payload_kg: None,
            sigma_mm: 1.0,
            source: match kind {
                MeasurementKind::Balls => Source::Ball(0),
                MeasurementKind::Points => Source::Point,
            },
        })
        .collect()
}

/// The physically scaled identification Jacobian (3 rows per pose, one column per
/// parameter of `params`, divided by its [`physical_scales`]) of `model` for `kind` over the pose set of
/// `options`: the matrix [`identifiable_parameters`] decides on, for checks.
pub fn scaled_jacobian(
    model: &RobotModel,
    kind: MeasurementKind,
    options: &IdentifiableOptions,
    params: &[ParamId],
) -> Result<DMatrix<f64>> {
    model.validate()?;
    options.validate()?;
    let poses = random_poses(model, options.poses, options.seed);
    let obs = observations(kind, &poses);
    let scales = physical_scales(model, &obs, params);
    let chain = Chain::new(model);
    let mut jw = JacobianWorkspace::new();
    let mut cols = vec![[0.0; 3]; params.len()];
    let mut j = DMatrix::zeros(3 * obs.len(), params.len());
    for (k, o) in obs.iter().enumerate() {
        chain.point_jacobian(&o.q, &o.r, params, &mut jw, &mut cols);
        for (c, col) in cols.iter().enumerate() {
            for a in 0..3 {
                j[(3 * k + a, c)] = col[a] / scales[c];
            }
        }
    }
    if j.iter().any(|x| !x.is_finite()) {
        return Err(CoreError::Numerical {
            what: "the identification Jacobian has a non-finite entry".into(),
        });
    }
    Ok(j)
}

/// The result of the sequential orthogonalisation: for each column, kept or why not.
struct Orthogonalised {
    /// Orthonormal basis of the kept columns (in the order kept).
    q: Vec<DVector<f64>>,
    /// R of the kept columns: `r[k]` = coefficients of kept column k on `q[0..=k]`.
    r: Vec<Vec<f64>>,
    /// Indices (into the candidate list) of the kept columns, in the order kept.
    kept: Vec<usize>,
    /// Per candidate: (residual fraction, kept?, projection onto q if dropped as dependent).
    status: Vec<(f64, Status)>,
}

enum Status {
    Kept,
    Unseen,
    Dependent(Vec<f64>),
}

/// Modified Gram–Schmidt, twice, of the columns of `j` in their order.
fn orthogonalise(j: &DMatrix<f64>, tol: f64) -> Orthogonalised {
    let largest = (0..j.ncols())
        .map(|c| j.column(c).norm())
        .fold(0.0, f64::max);
    let mut out = Orthogonalised {
        q: Vec::new(),
        r: Vec::new(),
        kept: Vec::new(),
        status: Vec::new(),
    };
    for c in 0..j.ncols() {
        let col: DVector<f64> = j.column(c).into_owned();
        let norm = col.norm();
        if norm <= tol * largest || norm == 0.0 {
            out.status.push((0.0, Status::Unseen));
            continue;
        }
        let mut v = col.clone();
        let mut coef = vec![0.0; out.q.len()];
        for _pass in 0..2 {
            for (k, qk) in out.q.iter().enumerate() {
                let p = qk.dot(&v);
                coef[k] += p;
                v -= qk * p;
            }
        }
        let rest = v.norm();
        let frac = rest / norm;
        if frac <= tol {
            out.status.push((frac, Status::Dependent(coef)));
        } else {
            coef.push(rest);
            out.q.push(v / rest);
            out.r.push(coef);
            out.kept.push(c);
            out.status.push((frac, Status::Kept));
        }
    }
    out
}

/// Solve R x = y for the first `y.len()` kept columns (R upper triangular, stored by
/// column in `o.r`): the columns kept before the dropped one `y` was projected at.
fn back_substitute(o: &Orthogonalised, y: &[f64]) -> Vec<f64> {
    let n = y.len();
    let mut x = vec![0.0; n];
    for i in (0..n).rev() {
        let mut s = y[i];
        for (k, xk) in x.iter().enumerate().skip(i + 1) {
            s -= o.r[k][i] * xk;
        }
        x[i] = s / o.r[i][i];
    }
    x
}

/// The dependency of a dropped column, from its projection `y` onto the kept basis:
/// coefficients in outside units, shares above [`DEPENDENCY_SHARE_MIN`], largest first.
fn dependency(
    o: &Orthogonalised,
    y: &[f64],
    j: &DMatrix<f64>,
    col: usize,
    cand: &[ParamId],
    scales: &[f64],
) -> Vec<Dependency> {
    let x = back_substitute(o, y);
    let norm = j.column(col).norm();
    let d = cand[col];
    let mut deps: Vec<(f64, Dependency)> = o
        .kept
        .iter()
        .zip(&x)
        .filter_map(|(&k, &xk)| {
            let share = (xk * j.column(k).norm() / norm).abs();
            (share > DEPENDENCY_SHARE_MIN).then(|| {
                let p = cand[k];
                // Scaled column = J_internal / scale, J_outside = J_internal · to_internal.
                let coefficient =
                    xk * scales[col] / scales[k] * d.unit().to_internal() / p.unit().to_internal();
                (
                    share,
                    Dependency {
                        param: p,
                        coefficient,
                    },
                )
            })
        })
        .collect();
    deps.sort_by(|a, b| b.0.total_cmp(&a.0));
    deps.into_iter().map(|(_, d)| d).collect()
}

/// The identifiable parameters of `model` for measurements of `kind` (see the module
/// documentation for the method, the preference order and the expected counts).
///
/// Errors: an invalid model (non-finite or out-of-range values), invalid options (no
/// poses, a tolerance outside (0, 1)), or fewer equations than candidates.
pub fn identifiable_parameters(
    model: &RobotModel,
    kind: MeasurementKind,
    options: &IdentifiableOptions,
) -> Result<IdentifiableSet> {
    model.validate()?;
    options.validate()?;
    let massless: Vec<ParamId> = if model.joints.iter().all(|j| j.mass_kg == 0.0) {
        ParamId::all()
            .filter(|p| matches!(p.kind(), ParamKind::C(_)) && !options.exclude.contains(p))
            .collect()
    } else {
        Vec::new()
    };
    let left_out: Vec<ParamId> = options.exclude.iter().chain(&massless).copied().collect();
    let candidates = preference_order(model, &left_out);
    if 3 * options.poses < candidates.len() {
        return Err(CoreError::TooFewMeasurements {
            equations: 3 * options.poses,
            parameters: candidates.len(),
        });
    }
    let j = scaled_jacobian(model, kind, options, &candidates)?;
    let obs = observations(kind, &random_poses(model, options.poses, options.seed));
    let scales = physical_scales(model, &obs, &candidates);
    let o = orthogonalise(&j, options.tolerance);
    let mut kept = Vec::new();
    let mut dropped: Vec<Dropped> = options
        .exclude
        .iter()
        .map(|&p| Dropped {
            param: p,
            reason: DropReason::Excluded,
            residual: 0.0,
        })
        .chain(massless.iter().map(|&p| Dropped {
            param: p,
            reason: DropReason::NoLinkMasses,
            residual: 0.0,
        }))
        .collect();
    for (c, (frac, status)) in o.status.iter().enumerate() {
        let param = candidates[c];
        let reason = match status {
            Status::Kept => {
                kept.push(param);
                continue;
            }
            Status::Unseen => DropReason::Unseen,
            Status::Dependent(y) => DropReason::Dependent {
                on: dependency(&o, y, &j, c, &candidates, &scales),
            },
        };
        dropped.push(Dropped {
            param,
            reason,
            residual: *frac,
        });
    }
    let (singular_values, condition_number) = spectrum(&j, &o.kept);
    kept.sort();
    let mut all = options.exclude.clone();
    all.extend(&candidates);
    Ok(IdentifiableSet {
        kind,
        kept,
        dropped,
        candidates: all,
        singular_values,
        condition_number,
        poses: options.poses,
    })
}

/// Singular values (largest first) and condition number of the columns `cols` of `j`.
fn spectrum(j: &DMatrix<f64>, cols: &[usize]) -> (Vec<f64>, f64) {
    if cols.is_empty() {
        return (Vec::new(), f64::INFINITY);
    }
    let sub = j.select_columns(cols);
    let mut s: Vec<f64> = sub.singular_values().iter().copied().collect();
    s.sort_by(|a, b| b.total_cmp(a));
    let cond = match (s.first(), s.last()) {
        (Some(&hi), Some(&lo)) if lo > 0.0 => hi / lo,
        _ => f64::INFINITY,
    };
    (s, cond)
}
