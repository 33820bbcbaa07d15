//! Parameter identification (thesis §4.3): Gauss–Newton on the identification Jacobian,
//! physically scaled columns, Levenberg–Marquardt damping when a step fails, and the
//! parameters' covariance.
//!
//! Each observation gives three equations `target − T(q; ρ)·r = 0`, weighted by 1/σ. One
//! iteration solves `J Δρ = ΔX` in the least-squares sense, `Δρ = J⁺ ΔX`, from the
//! singular values and vectors of J with *physically scaled* columns (see
//! [`physical_scales`]): every parameter is expressed as the millimetres it moves a point
//! at the arm's reach — a length as itself, an angle times the arm's characteristic length
//! L, a compliance times L and the joint's typical torque. The singular values and vectors
//! come from the eigen-decomposition of JᵀJ when the system is well conditioned
//! (condition number ≤ 1e4, see [`EIGEN_MAX_CONDITION`]) and from faer's SVD of J itself
//! otherwise (near rank deficiency, a parameter with no effect at all).
//!
//! Most identifications need neither. Bounds on the extreme eigenvalues of the scaled
//! normal equations (`s_max² ≤ tr N`, `s_min² ≥ 1/‖N⁻¹‖_F`, module `normal`) show every
//! direction determined with the same refusal bounds, and then each step is a Cholesky
//! solve of `N` and the covariance at the solution is var · N⁻¹; only the unit-RMS
//! singular values of the observability indices are computed, without vectors
//! (module `eigenvalues`). Where the bounds leave any doubt the decomposition and its rank
//! check decide, as above. The residuals and the Jacobian of a rigid model come from the
//! batch kernel's frames (module `residuals`, [`crate::simd`]), which agree with the scalar
//! chain to 1e-9 mm.
//!
//! # Undetermined data are refused
//!
//! With the rows weighted by 1/σ and the columns in millimetres, a singular direction of
//! scaled singular value s has an a-priori standard deviation of 1/s mm (the σ's given for
//! the measurements propagated, before any fit). A direction is *undetermined* when
//!
//! - s ≤ [`IdentifyOptions::rank_tolerance`] × s_max (numerically null: a parameter with
//!   no effect, two parameters that only move together), or
//! - 1/s > [`IdentifyOptions::max_std_mm`] (default 1 mm): the data leave that
//!   combination of parameters uncertain by more than a millimetre at the arm's reach.
//!
//! Each parameter's own a-priori σ (in the same millimetres) is at most the largest
//! direction's, so "every direction determined to 1 mm" also means every length known to
//! 1 mm, every angle to 1 mm / L (0.043° for the KR6 R700's L = 1344 mm) and every
//! compliance to 1 mm / (L·τ_typ). One mm is three orders of magnitude above what a
//! calibration is for (the thesis' 80 poses give σ ≤ 0.012 mm, 0.004°) and two below
//! what undetermined data give (one ball and 11 poses: σ(base_y) 10–75 mm a priori,
//! 121–1441 mm after the fit), so it separates them with margin on either side.
//!
//! Identification refuses undetermined data ([`CoreError::RankDeficient`]), naming the
//! parameters of those directions, unless `truncate` asks for the solution without them
//! (truncated SVD: those directions are left where the starting model has them, and
//! [`Identification::truncated`] lists them).

mod decomposition;
mod eigenvalues;
mod gram;
mod normal;
mod residuals;

/// A deterministic generator in [−0.5, 0.5) for the tests of the identification's
/// kernels (an LCG: the same matrices on every machine, no dependency).
#[cfg(test)]
fn test_rng(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed;
    move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }
}

use nalgebra::Vector3;

/// The scaled normal equations and their damped Cholesky solve, also the campaign's
/// aiming fit's ([`crate::approach`]).
pub(crate) use normal::Normal;
use normal::{DETERMINED_MARGIN, Limits};
use residuals::Residuals;

pub use decomposition::EIGEN_MAX_CONDITION;
use decomposition::{
    Left, ScaledSvd, covariance, null_directions, rank_check, rms_singular_values, scaled_columns,
    scaled_svd,
};

use crate::chain::{Chain, Workspace};
use crate::error::{CoreError, Result};
use crate::jacobian::JacobianWorkspace;
use crate::model::RobotModel;
use crate::observability::Observability;
use crate::observation::Observation;
use crate::params::{ParamId, ParamKind, Unit};

/// Options of [`identify`]. Check them with [`IdentifyOptions::validate`] (which
/// [`identify`] calls itself, so every front end refuses the same values).
#[derive(Debug, Clone, PartialEq)]
pub struct IdentifyOptions {
    /// Maximum Gauss–Newton iterations (at least 1: zero iterations would return the
    /// starting model as if calibrated).
    pub max_iterations: usize,
    /// Stop when the scaled step (mm at the arm's reach) is below this.
    pub step_tolerance: f64,
    /// Stop when a step lowers the cost by less than this fraction.
    pub cost_tolerance: f64,
    /// Stop when a step moves no predicted point by more than this, mm (to first order):
    /// the parameters then sit closer to the optimum than the measurements can tell
    /// (0.1 µm against the indicators' 1.8 µm), and the next Gauss–Newton step would not
    /// change a reported figure.
    pub point_tolerance_mm: f64,
    /// Physically scaled singular values below this × the largest are numerically null
    /// directions, in [0, 1).
    pub rank_tolerance: f64,
    /// Largest a-priori standard deviation a direction of the (physically scaled)
    /// parameters may have, mm at the arm's reach (module docs: why 1 mm).
    pub max_std_mm: f64,
    /// Drop undetermined directions (truncated SVD) instead of failing.
    pub truncate: bool,
    /// Report parameter pairs whose correlation exceeds this in magnitude, in (0, 1].
    pub correlation_threshold: f64,
    /// Regularise toward the starting model with this prior σ, mm at the arm's reach
    /// ([`crate::prior`]); None: least squares.
    pub prior_mm: Option<f64>,
}

impl Default for IdentifyOptions {
    fn default() -> Self {
        Self {
            max_iterations: 50,
            step_tolerance: 1e-10,
            cost_tolerance: 1e-10,
            point_tolerance_mm: 1e-4,
            rank_tolerance: 1e-8,
            max_std_mm: 1.0,
            truncate: false,
            correlation_threshold: 0.95,
            prior_mm: None,
        }
    }
}

fn invalid(name: &str, reason: String) -> CoreError {
    CoreError::InvalidOption {
        name: name.into(),
        reason,
    }
}

impl IdentifyOptions {
    /// Check the options and the parameter list of an identification: the one place
    /// where they are judged, so the CLI, the batch and Python refuse the same values
    /// with the same words. [`identify`] calls it first.
    pub fn validate(&self, params: &[ParamId]) -> Result<()> {
        if self.max_iterations == 0 {
            return Err(invalid(
                "max_iterations",
                "0: at least one iteration is needed (zero would return the starting model as if calibrated)".into(),
            ));
        }
        let at_least_zero = [
            ("step_tolerance", self.step_tolerance),
            ("cost_tolerance", self.cost_tolerance),
            ("point_tolerance_mm", self.point_tolerance_mm),
        ];
        for (name, v) in at_least_zero {
            if !(v.is_finite() && v >= 0.0) {
                return Err(invalid(name, format!("{v} is not a finite number ≥ 0")));
            }
        }
        if !(self.rank_tolerance.is_finite() && (0.0..1.0).contains(&self.rank_tolerance)) {
            return Err(invalid(
                "rank_tolerance",
                format!("{} is not a number in [0, 1)", self.rank_tolerance),
            ));
        }
        if !(self.max_std_mm.is_finite() && self.max_std_mm > 0.0) {
            return Err(invalid(
                "max_std_mm",
                format!("{} is not a finite number of mm > 0", self.max_std_mm),
            ));
        }
        let c = self.correlation_threshold;
        if !(c.is_finite() && c > 0.0 && c <= 1.0) {
            return Err(invalid(
                "correlation_threshold",
                format!("{c} is not a number in (0, 1]"),
            ));
        }
        if let Some(p) = self.prior_mm
            && !(p.is_finite() && p > 0.0)
        {
            return Err(invalid(
                "prior_mm",
                format!("{p} is not a finite number of mm > 0"),
            ));
        }
        check_parameter_list(params)
    }
}

/// Refuse an empty parameter list or one that names a parameter twice (the second copy
/// would be a column equal to the first: an undetermined pair). Shared by
/// [`IdentifyOptions::validate`] and every front end that takes a list of names.
pub fn check_parameter_list(params: &[ParamId]) -> Result<()> {
    if params.is_empty() {
        return Err(invalid("parameters", "no parameter to identify".into()));
    }
    for (k, p) in params.iter().enumerate() {
        if params[..k].contains(p) {
            return Err(invalid(
                "parameters",
                format!("parameter `{}` listed twice", p.name()),
            ));
        }
    }
    Ok(())
}

/// One identified parameter, in its outside unit.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// Which parameter.
    pub id: ParamId,
    /// Value in the starting model.
    pub nominal: f64,
    /// Identified value.
    pub identified: f64,
    /// Standard deviation (a posteriori: scaled by the σ factor).
    pub std: f64,
    /// The bias toward nominal that a prior puts on `identified`, estimated as the
    /// regularised minus the least-squares value ([`IdentifyOptions::prior_mm`],
    /// [`crate::prior`]); 0 without a prior.
    pub bias: f64,
}

/// The result of an identification.
#[derive(Debug, Clone)]
pub struct Identification {
    /// The calibrated model (the starting one with the identified parameters replaced).
    pub model: RobotModel,
    /// The identified parameters.
    pub estimates: Vec<Estimate>,
    /// Gauss–Newton iterations done.
    pub iterations: usize,
    /// Whether a stopping rule (step or cost) was met before `max_iterations`.
    pub converged: bool,
    /// Residual `target − predicted` of each observation, mm.
    pub residuals: Vec<Vector3<f64>>,
    /// RMS of the residual norms, mm.
    pub rms_mm: f64,
    /// Largest residual norm, mm.
    pub max_mm: f64,
    /// √(SSR_w / (3n − m)): the a-posteriori σ factor (≈ 1 when the σ's are right).
    pub sigma_factor: f64,
    /// Singular values at the solution of the Jacobian with unit-RMS columns (the
    /// scaling of the observability indices and DETMAX), largest first.
    pub singular_values: Vec<f64>,
    /// Observability indices at the solution (unit-RMS columns).
    pub observability: Observability,
    /// Directions dropped by the truncated SVD, each as the parameters it involves.
    pub truncated: Vec<Vec<String>>,
    /// Pairs with |correlation| above the threshold: (a, b, ρ).
    pub correlations: Vec<(String, String, f64)>,
    /// Every pair's correlation ρ, row-major m × m in the order of [`estimates`](Self::estimates)
    /// (1 on the diagonal; 0 where a parameter has no variance, e.g. a direction dropped
    /// by the truncated SVD): what the report's heat map shows.
    pub correlation_matrix: Vec<f64>,
    /// Cost (weighted sum of squares) before each iteration and at the end.
    pub cost_history: Vec<f64>,
    /// The prior σ the estimate was regularised with ([`IdentifyOptions::prior_mm`]);
    /// None: least squares.
    pub prior_mm: Option<f64>,
}

/// The weighted Jacobian (column-major, 3n × m), weighted residual, raw residuals.
struct System {
    /// The weighted Jacobian, column-major, from a cache line (the Gram kernel streams it).
    j: crate::simd::Aligned,
    e: crate::simd::Aligned,
    rows: usize,
    m: usize,
}

impl System {
    fn new(n: usize, m: usize) -> System {
        System {
            j: crate::simd::Aligned::zeros(3 * n * m),
            e: crate::simd::Aligned::zeros(3 * n),
            rows: 3 * n,
            m,
        }
    }

    /// Rows `3k..3k + 3` from observation `k` (`o`), its predicted point `p` and the
    /// point's derivatives `cols` (one per parameter), weighted by 1/σ.
    fn set_block(&mut self, k: usize, o: &Observation, p: &Vector3<f64>, cols: &[[f64; 3]]) {
        self.set_residual(k, o, p);
        let (rows, w) = (self.rows, 1.0 / o.sigma_mm);
        for (c, col) in cols.iter().enumerate() {
            let at = c * rows + 3 * k;
            for (x, v) in self.j[at..at + 3].iter_mut().zip(col) {
                *x = v * w;
            }
        }
    }

    /// Rows `3k..3k + 3` of the residual: observation `k` (`o`) against its predicted
    /// point `p`, weighted by 1/σ.
    fn set_residual(&mut self, k: usize, o: &Observation, p: &Vector3<f64>) {
        let w = 1.0 / o.sigma_mm;
        for a in 0..3 {
            self.e[3 * k + a] = (o.target[a] - p[a]) * w;
        }
    }

    /// Norm of column `c`.
    fn column_norm(&self, c: usize) -> f64 {
        self.j[c * self.rows..(c + 1) * self.rows]
            .iter()
            .map(|x| x * x)
            .sum::<f64>()
            .sqrt()
    }
}

/// Per-observation chains: the model with the observation's payload.
fn chain_for(base: &Chain, obs: &Observation, model: &RobotModel) -> Chain {
    let mut c = *base;
    if let Some(m) = obs.payload_kg {
        c.payload_mass = m;
    } else {
        c.payload_mass = model.payload.mass_kg;
    }
    c
}

fn build(
    model: &RobotModel,
    obs: &[Observation],
    params: &[ParamId],
    sys: &mut System,
    jw: &mut JacobianWorkspace,
    cols: &mut [[f64; 3]],
) {
    let base = Chain::new(model);
    for (k, o) in obs.iter().enumerate() {
        let chain = chain_for(&base, o, model);
        let p = chain.point_jacobian(&o.q, &o.r, params, jw, cols);
        sys.set_block(k, o, &p, cols);
    }
}

/// The characteristic arm length L of a model, mm: the sum of every link length and
/// offset (|a|, |d|) and of the tool offset — an upper bound on the lever arm through
/// which an angle error moves the TCP, so that σ(angle)·L bounds the TCP motion it
/// causes. At least 100 mm (a model of zero lengths still gets a finite scale).
pub fn characteristic_length_mm(model: &RobotModel) -> f64 {
    let links: f64 = model
        .joints
        .iter()
        .map(|j| j.a_mm.abs() + j.d_mm.abs())
        .sum();
    let tool = Vector3::from(model.tool.xyz_mm).norm();
    (links + tool).max(100.0)
}

/// The physical scale of each parameter of `params`: millimetres per internal unit
/// (mm, rad, rad/N·m), i.e. how far one unit of the parameter moves a point at the arm's
/// reach. Lengths: 1. Angles: L ([`characteristic_length_mm`]). Compliances: L · τ_typ,
/// τ_typ the joint's RMS holding torque over the observations (N·m; what the data deflect
/// the joint with) — or, for a joint the data barely load (below 1e-3 of the most loaded
/// joint's), the most loaded joint's, so that an unexcited compliance counts as
/// undetermined at the torques the arm does see.
pub fn physical_scales(model: &RobotModel, obs: &[Observation], params: &[ParamId]) -> Vec<f64> {
    let length = characteristic_length_mm(model);
    // The torque pass only where a compliance is among the parameters.
    let compliance = params.iter().any(|p| matches!(p.kind(), ParamKind::C(_)));
    let torque = if compliance {
        typical_torques(model, obs)
    } else {
        [0.0; 6]
    };
    let most = torque.iter().copied().fold(0.0, f64::max);
    params
        .iter()
        .map(|p| match (p.unit(), p.kind()) {
            (Unit::Mm, _) => 1.0,
            (_, ParamKind::C(j)) => {
                let t = if torque[j] > 1e-3 * most {
                    torque[j]
                } else {
                    most
                };
                length * t.max(1e-9)
            }
            _ => length,
        })
        .collect()
}

/// RMS over the observations of each joint's holding torque, N·m.
fn typical_torques(model: &RobotModel, obs: &[Observation]) -> [f64; 6] {
    let base = Chain::new(model);
    let mut ws = Workspace::new();
    let mut sum = [0.0; 6];
    for o in obs {
        let tau = chain_for(&base, o, model).holding_torques(&o.q, &mut ws);
        for (s, t) in sum.iter_mut().zip(tau) {
            *s += t * t;
        }
    }
    let n = obs.len().max(1) as f64;
    sum.map(|s| (s / n).sqrt())
}

/// A step moving no point by more than this (mm) keeps the last Jacobian for the
/// statistics.
const STATS_MOVE_MM: f64 = 1e-4;

/// The largest first-order motion (mm) of a predicted point under the scaled `step`:
/// `max_k |J_k · step|` over the observations, J the weighted Jacobian of `sys` (rows
/// divided by σ, so σ brings them back to mm).
fn largest_point_move_mm(sys: &System, obs: &[Observation], scale: &[f64], step: &[f64]) -> f64 {
    let rows = sys.rows;
    // J · (step / scale), column by column (J is column-major).
    let mut moved = vec![0.0; rows];
    for c in 0..sys.m {
        let f = step[c] / scale[c];
        for (d, j) in moved.iter_mut().zip(&sys.j[c * rows..(c + 1) * rows]) {
            *d += j * f;
        }
    }
    obs.iter()
        .zip(moved.chunks_exact(3))
        .map(|(o, d)| (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() * o.sigma_mm)
        .fold(0.0, f64::max)
}

/// Refuse the observations before any work: enough equations, valid σ's.
fn check_observations(obs: &[Observation], m: usize) -> Result<()> {
    if 3 * obs.len() < m {
        return Err(CoreError::TooFewMeasurements {
            equations: 3 * obs.len(),
            parameters: m,
        });
    }
    for (k, o) in obs.iter().enumerate() {
        if !(o.sigma_mm.is_finite() && o.sigma_mm > 0.0) {
            return Err(invalid(
                &format!("sigma of observation {}", k + 1),
                format!("{} is not a positive number", o.sigma_mm),
            ));
        }
    }
    Ok(())
}

/// Where Gauss–Newton left off: the model, its cost and what the statistics may reuse.
struct Fit {
    model: RobotModel,
    cost: f64,
    iterations: usize,
    converged: bool,
    /// What of the last linearisation the statistics may reuse: it is still the one at
    /// the solution if the model has not moved since by more than a step whose effect on
    /// the points is negligible for them.
    reusable: Reuse,
}

/// What the statistics may reuse of the last linearisation.
enum Reuse {
    /// Nothing: linearise again at the solution.
    Nothing,
    /// The Jacobian in [`Solver::sys`] (a normal-equation step): decompose it.
    System,
    /// Its decomposition, rank-checked.
    Svd(ScaledSvd),
}

/// Normal-equation steps are on ([`normal`]): s_max of the decomposition that found
/// every direction determined. Its column scales are the physical ones (the fast path
/// needs no dead column, and only a dead column changes them).
struct FastPath {
    smax: f64,
}

/// The state of one identification: inputs, scratch space and what is recorded.
struct Solver<'a> {
    obs: &'a [Observation],
    params: &'a [ParamId],
    opts: &'a IdentifyOptions,
    physical: Vec<f64>,
    sys: System,
    jw: JacobianWorkspace,
    cols: Vec<[f64; 3]>,
    lambda: f64,
    cost_history: Vec<f64>,
    truncated: Vec<Vec<String>>,
    /// The prior's weight of each parameter ([`crate::prior`]); empty: none.
    mu: Vec<f64>,
    /// The starting model's parameters, internal units (what the prior pulls toward).
    nominal: Vec<f64>,
    /// Scratch of the normal-equation steps.
    normal: Normal,
    /// Scratch of the cost evaluations.
    residuals: Residuals,
    /// Whether the next step may skip the decomposition ([`normal`]).
    fast: Option<FastPath>,
    /// Whether normal-equation steps may be taken at all (tests compare without them).
    allow_fast: bool,
}

/// An accepted damped step: the new model, its cost, the scaled step.
struct Step {
    model: RobotModel,
    cost: f64,
    scaled: Vec<f64>,
}

impl<'a> Solver<'a> {
    fn new(
        start: &RobotModel,
        obs: &'a [Observation],
        params: &'a [ParamId],
        opts: &'a IdentifyOptions,
    ) -> Solver<'a> {
        let m = params.len();
        Solver {
            obs,
            params,
            opts,
            physical: physical_scales(start, obs, params),
            sys: System::new(obs.len(), m),
            jw: JacobianWorkspace::new(),
            cols: vec![[0.0; 3]; m],
            lambda: 0.0,
            cost_history: Vec::new(),
            truncated: Vec::new(),
            mu: Vec::new(),
            nominal: params
                .iter()
                .map(|&p| start.param(p) * p.unit().to_internal())
                .collect(),
            normal: Normal::new(m),
            residuals: Residuals::new(obs),
            fast: None,
            allow_fast: true,
        }
    }

    /// The scaled deviation of `model` from the starting model ([`crate::prior`]'s x).
    fn deviation(&self, model: &RobotModel, scale: &[f64]) -> Vec<f64> {
        self.params
            .iter()
            .enumerate()
            .map(|(k, &p)| (model.param(p) * p.unit().to_internal() - self.nominal[k]) * scale[k])
            .collect()
    }

    /// The cost that is minimised: the weighted residuals' and, with a prior, its part.
    fn cost(&mut self, model: &RobotModel) -> f64 {
        let data = self.residuals.evaluate(model, self.obs, None);
        if self.mu.is_empty() {
            return data;
        }
        data + crate::prior::cost(&self.mu, &self.deviation(model, &self.physical))
    }

    /// The Jacobian and residuals at `model`, into `self.sys`.
    fn build(&mut self, model: &RobotModel) {
        let (obs, params) = (self.obs, self.params);
        if self
            .residuals
            .build_rigid(model, obs, params, &mut self.sys)
        {
            return;
        }
        build(
            model,
            self.obs,
            self.params,
            &mut self.sys,
            &mut self.jw,
            &mut self.cols,
        );
    }

    /// Gauss–Newton iterations from `start` until a stopping rule or `max_iterations`.
    fn gauss_newton(&mut self, start: &RobotModel) -> Result<Fit> {
        let mut fit = Fit {
            model: start.clone(),
            cost: self.cost(start),
            iterations: 0,
            converged: false,
            reusable: Reuse::Nothing,
        };
        for it in 0..self.opts.max_iterations {
            self.build(&fit.model);
            self.cost_history.push(fit.cost);
            // Normal-equation steps from the start where bounds from the normal equations
            // themselves show every direction determined ([`Normal::determined`]).
            let first = it == 0 && self.allow_fast && self.mu.is_empty();
            if self.fast.is_some() || first {
                let sys = &self.sys;
                self.normal
                    .accumulate(&sys.j, &sys.e, sys.rows, &self.physical);
            }
            if first {
                let limits = self.limits();
                self.fast = self
                    .normal
                    .determined(&limits)
                    .map(|smax2| FastPath { smax: smax2.sqrt() });
            }
            // A normal-equation step where the rank is known, else the decomposition and
            // its rank check (which may switch the normal-equation steps on).
            let (accepted, svd) = match self.normal_step(&fit.model, fit.cost)? {
                Some(accepted) => (accepted, None),
                None => {
                    let svd = scaled_svd(&self.sys, &self.physical, None)?;
                    let null = rank_check(&svd, self.params, self.opts, &mut self.truncated)?;
                    self.fast = self.fast_path(&svd, &null);
                    (
                        self.damped_step(&fit.model, fit.cost, &svd, &null)?,
                        Some(svd),
                    )
                }
            };
            fit.iterations = it + 1;
            let reuse = |svd: Option<ScaledSvd>| svd.map_or(Reuse::System, Reuse::Svd);
            let Some(step) = accepted else {
                // No step lowers the cost: at a minimum to rounding.
                fit.converged = true;
                fit.reusable = reuse(svd);
                break;
            };
            let step_norm = step.scaled.iter().map(|x| x * x).sum::<f64>().sqrt();
            let scale = svd.as_ref().map_or(&self.physical, |svd| &svd.scale);
            let moved_mm = largest_point_move_mm(&self.sys, self.obs, scale, &step.scaled);
            let decrease = fit.cost - step.cost;
            fit.model = step.model;
            fit.cost = step.cost;
            // A step that moves no point by more than 0.1 µm leaves the Jacobian (and so
            // the statistics) the same to far better than their own uncertainty.
            fit.reusable = if moved_mm <= STATS_MOVE_MM {
                reuse(svd)
            } else {
                Reuse::Nothing
            };
            if step_norm < self.opts.step_tolerance
                || decrease <= self.opts.cost_tolerance * fit.cost.max(1e-300)
                || moved_mm <= self.opts.point_tolerance_mm
            {
                fit.converged = true;
                break;
            }
        }
        self.cost_history.push(fit.cost);
        Ok(fit)
    }

    /// Normal-equation steps for the iterations after `svd` if it shows every direction
    /// determined ([`normal`]; with a margin where a truncated solution is asked for) and
    /// the plain least squares they solve (no prior, no dead or dropped direction, the
    /// eigen path's conditioning).
    fn fast_path(&self, svd: &ScaledSvd, null: &[usize]) -> Option<FastPath> {
        let smax = svd.smax();
        let smin = svd.s.iter().copied().fold(f64::INFINITY, f64::min);
        let bound = (self.opts.rank_tolerance * smax).max(1.0 / self.opts.max_std_mm);
        let plain = self.mu.is_empty() && null.is_empty() && svd.dead.is_empty();
        let eigen = matches!(svd.left, Left::Scaled(_));
        let margin = self.limits().margin;
        (self.allow_fast && plain && eigen && smin > margin * bound).then_some(FastPath { smax })
    }

    /// The bounds a direction is determined within: the rank check's, the eigen path's
    /// conditioning, and the margin where a truncated solution is asked for.
    fn limits(&self) -> Limits {
        Limits {
            rank_tolerance: self.opts.rank_tolerance,
            max_std: self.opts.max_std_mm,
            max_condition: EIGEN_MAX_CONDITION,
            // Without truncation the rank check at the solution refuses what a step made
            // undetermined; a truncated solution needs its set of directions to stay put.
            margin: if self.opts.truncate {
                DETERMINED_MARGIN
            } else {
                1.0
            },
        }
    }

    /// The damped step of [`Solver::damped_step`] from the normal equations of the
    /// Jacobian in `self.sys`: `Some(step)` (None inside: no step lowers the cost), or
    /// None where there is no fast path or a pivot puts the rank in doubt (which turns the
    /// fast path off).
    fn normal_step(&mut self, model: &RobotModel, cost: f64) -> Result<Option<Option<Step>>> {
        let Some(fast) = self.fast.take() else {
            return Ok(None);
        };
        let smax2 = fast.smax * fast.smax;
        let mut step = vec![0.0; self.params.len()];
        for _ in 0..12 {
            if !self.normal.solve(self.lambda, &mut step) {
                return Ok(None);
            }
            let trial = self.apply(model, &self.physical, &step)?;
            let c_new = self.cost(&trial);
            if c_new <= cost {
                self.lambda_after_success(smax2);
                self.fast = Some(fast);
                return Ok(Some(Some(Step {
                    model: trial,
                    cost: c_new,
                    scaled: step,
                })));
            }
            self.lambda_after_failure(smax2);
        }
        self.fast = Some(fast);
        Ok(Some(None))
    }

    /// Levenberg–Marquardt damping after an accepted step: divided by 10, and 0 once
    /// negligible against s_max².
    fn lambda_after_success(&mut self, smax2: f64) {
        self.lambda = if self.lambda < 1e-12 * smax2 {
            0.0
        } else {
            self.lambda / 10.0
        };
    }

    /// After a step that raised the cost: 1e-6 s_max² to start with, then ×10.
    fn lambda_after_failure(&mut self, smax2: f64) {
        self.lambda = if self.lambda == 0.0 {
            1e-6 * smax2
        } else {
            self.lambda * 10.0
        };
    }

    /// The Levenberg–Marquardt step from `model` (cost `cost`) over the kept directions:
    /// the Gauss–Newton step if it lowers the cost, else damped ×10 up to 12 times.
    /// None if no step lowers the cost.
    fn damped_step(
        &mut self,
        model: &RobotModel,
        cost: f64,
        svd: &ScaledSvd,
        null: &[usize],
    ) -> Result<Option<Step>> {
        let m = self.params.len();
        let smax = svd.smax();
        let ute = svd.ute(&self.sys.e);
        let kept: Vec<usize> = (0..m).filter(|c| !null.contains(c)).collect();
        let x = self.deviation(model, &svd.scale);
        for _ in 0..12 {
            let mut step = vec![0.0; m];
            if self.mu.is_empty() {
                for &c in &kept {
                    let s = svd.s[c];
                    let f = s / (s * s + self.lambda) * ute[c];
                    for k in 0..m {
                        step[k] += svd.v[c * m + k] * f;
                    }
                }
            } else {
                step = crate::prior::step(&svd.s, &svd.v, &kept, &ute, &self.mu, &x, self.lambda)?;
            }
            // A parameter with no effect at all stays where it is (the minimum-norm
            // solution, to rounding).
            for &k in &svd.dead {
                step[k] = 0.0;
            }
            let trial = self.apply(model, &svd.scale, &step)?;
            let c_new = self.cost(&trial);
            if c_new <= cost {
                self.lambda_after_success(smax * smax);
                return Ok(Some(Step {
                    model: trial,
                    cost: c_new,
                    scaled: step,
                }));
            }
            self.lambda_after_failure(smax * smax);
        }
        Ok(None)
    }

    /// `model` moved by the `step` in units of `scale`.
    fn apply(&self, model: &RobotModel, scale: &[f64], step: &[f64]) -> Result<RobotModel> {
        let mut trial = model.clone();
        for (k, &p) in self.params.iter().enumerate() {
            let d = step[k] / scale[k] / p.unit().to_internal();
            trial.set_param(p, trial.param(p) + d)?;
        }
        Ok(trial)
    }

    /// The column scales and the covariance of the scaled parameters at the solution of
    /// `fit` from the decomposition of its Jacobian (and its rank check where normal-
    /// equation steps skipped it): over the kept directions, with the prior where there
    /// is one.
    fn decomposed_covariance(
        &mut self,
        reusable: Reuse,
        model: &RobotModel,
        var: f64,
    ) -> Result<(Vec<f64>, Vec<f64>)> {
        let m = self.params.len();
        // The Jacobian of the last iteration is still the one at the solution if reusable.
        let svd = match reusable {
            Reuse::Svd(svd) => svd,
            // The last normal-equation step formed this Jacobian's Gram matrix already,
            // in the physical scales (the fast path has no dead column).
            Reuse::System => scaled_svd(&self.sys, &self.physical, Some(self.normal.gram()))?,
            Reuse::Nothing => {
                self.build(model);
                scaled_svd(&self.sys, &self.physical, None)?
            }
        };
        if self.fast.is_some() {
            // Normal-equation steps skipped the rank check since it found every direction
            // determined with margin: it is done again at the solution.
            rank_check(&svd, self.params, self.opts, &mut self.truncated)?;
        }
        let null = null_directions(&svd, self.opts);
        let cov = if self.mu.is_empty() {
            covariance(&svd, &null, var)
        } else {
            let kept: Vec<usize> = (0..m).filter(|c| !null.contains(c)).collect();
            crate::prior::covariance(&svd.s, &svd.v, &kept, &self.mu, var)?
        };
        Ok((svd.scale, cov))
    }

    /// Residuals, covariance, correlations and indices at the solution of `fit`.
    fn statistics(mut self, start: &RobotModel, mut fit: Fit) -> Result<Identification> {
        let (n, m) = (self.obs.len(), self.params.len());
        let reused_system = matches!(fit.reusable, Reuse::System);
        let mut residuals = Vec::with_capacity(n);
        let ssr = self
            .residuals
            .evaluate(&fit.model, self.obs, Some(&mut residuals));
        let dof = 3 * n - m;
        let var = if dof > 0 { ssr / dof as f64 } else { 1.0 };
        // After normal-equation steps, the last step's normal equations are the solution's:
        // where their bounds show every direction determined, the covariance is var · N⁻¹
        // and no decomposition is needed ([`Normal::determined`]).
        let at_solution = Limits {
            margin: 1.0,
            ..self.limits()
        };
        let by_normal = reused_system
            && self.fast.is_some()
            && self.mu.is_empty()
            && self.normal.determined(&at_solution).is_some();
        let (scale, cov) = if by_normal {
            let cov = self.normal.inverse().iter().map(|x| x * var).collect();
            (self.physical.clone(), cov)
        } else {
            let reusable = std::mem::replace(&mut fit.reusable, Reuse::Nothing);
            self.decomposed_covariance(reusable, &fit.model, var)?
        };
        let estimates = self
            .params
            .iter()
            .enumerate()
            .map(|(k, &p)| Estimate {
                id: p,
                nominal: start.param(p),
                identified: fit.model.param(p),
                std: cov[k * m + k].max(0.0).sqrt() / (scale[k] * p.unit().to_internal()),
                bias: 0.0,
            })
            .collect();
        let rho = correlation_matrix(&cov, m);
        let norms: Vec<f64> = residuals.iter().map(|r| r.norm()).collect();
        let rms_mm = (norms.iter().map(|x| x * x).sum::<f64>() / n as f64).sqrt();
        let max_mm = norms.iter().copied().fold(0.0, f64::max);
        let known = reused_system.then(|| (self.normal.gram(), &self.physical[..]));
        let singular_values = rms_singular_values(&self.sys, n, known)?;
        Ok(Identification {
            model: fit.model,
            estimates,
            iterations: fit.iterations,
            converged: fit.converged,
            residuals,
            rms_mm,
            max_mm,
            sigma_factor: var.sqrt(),
            observability: Observability::from_singular_values(&singular_values, n),
            singular_values,
            truncated: std::mem::take(&mut self.truncated),
            correlations: correlations(&rho, self.params, self.opts.correlation_threshold),
            correlation_matrix: rho,
            cost_history: self.cost_history,
            prior_mm: self.opts.prior_mm.filter(|_| !self.mu.is_empty()),
        })
    }
}

/// ρ_ab = cov_ab / √(cov_aa · cov_bb) of every pair (row-major m × m): 1 on the
/// diagonal, 0 for a parameter without variance. The scaling of the parameters is
/// diagonal, so the scaled covariance gives the physical correlations.
fn correlation_matrix(cov: &[f64], m: usize) -> Vec<f64> {
    // Each standard deviation once, not a square root a pair.
    let sd: Vec<f64> = (0..m).map(|a| cov[a * m + a].sqrt()).collect();
    let mut rho = vec![0.0; m * m];
    for a in 0..m {
        for b in 0..m {
            let d = sd[a] * sd[b];
            if d > 0.0 && d.is_finite() {
                rho[a * m + b] = if a == b {
                    1.0
                } else {
                    (cov[a * m + b] / d).clamp(-1.0, 1.0)
                };
            }
        }
    }
    rho
}

/// The pairs whose correlation (`rho`, [`correlation_matrix`]) exceeds `threshold` in
/// magnitude: (a, b, ρ).
fn correlations(rho: &[f64], params: &[ParamId], threshold: f64) -> Vec<(String, String, f64)> {
    let m = params.len();
    let mut out = Vec::new();
    for a in 0..m {
        for b in a + 1..m {
            let r = rho[a * m + b];
            if r.abs() > threshold {
                out.push((
                    params[a].name().to_string(),
                    params[b].name().to_string(),
                    r,
                ));
            }
        }
    }
    out
}

/// Identify `params` of `start` from `obs`: validate the options
/// ([`IdentifyOptions::validate`]) and the observations, iterate Gauss–Newton, and give
/// the statistics at the solution. Undetermined data are refused (module docs).
pub fn identify(
    start: &RobotModel,
    obs: &[Observation],
    params: &[ParamId],
    opts: &IdentifyOptions,
) -> Result<Identification> {
    opts.validate(params)?;
    check_observations(obs, params.len())?;
    let mut solver = Solver::new(start, obs, params, opts);
    let fit = solver.gauss_newton(start)?;
    let Some(prior_mm) = opts.prior_mm else {
        return solver.statistics(start, fit);
    };
    // The prior is weighed against the residuals' own scatter: the σ factor of the same
    // data fitted without it (crate::prior).
    let plain = solver.statistics(start, fit)?;
    let var = plain.sigma_factor * plain.sigma_factor;
    let mut solver = Solver::new(start, obs, params, opts);
    solver.mu = crate::prior::weights(params, var, prior_mm);
    let fit = solver.gauss_newton(start)?;
    let mut reg = solver.statistics(start, fit)?;
    for (e, l) in reg.estimates.iter_mut().zip(&plain.estimates) {
        e.bias = e.identified - l.identified;
    }
    Ok(reg)
}

/// The identification Jacobian of a design as [`identify`] linearises it, for the
/// accuracy prediction ([`crate::predict`]): the same rows (weighted by 1/σ of each
/// observation), the same physical column scales and the same refusal of undetermined
/// data, so a design the prediction accepts is one the identification would solve.
pub(crate) struct Design {
    /// The weighted, scaled Jacobian, column-major `rows × m`.
    pub(crate) js: crate::simd::Aligned,
    /// Rows (3 per observation).
    pub(crate) rows: usize,
    /// Millimetres per internal unit of each column (what divides it).
    pub(crate) scale: Vec<f64>,
    /// Singular values of `js`, descending.
    pub(crate) s: Vec<f64>,
    /// Right singular vectors, column-major `m × m`.
    pub(crate) v: Vec<f64>,
}

/// [`Design`] of `obs` at `model`: options and observations checked as [`identify`]
/// checks them; undetermined directions refused ([`CoreError::RankDeficient`]) whatever
/// `opts.truncate` says (a prediction over a truncated solution would hide them).
pub(crate) fn design(
    model: &RobotModel,
    obs: &[Observation],
    params: &[ParamId],
    opts: &IdentifyOptions,
) -> Result<Design> {
    opts.validate(params)?;
    check_observations(obs, params.len())?;
    let m = params.len();
    let mut sys = System::new(obs.len(), m);
    let mut jw = JacobianWorkspace::new();
    let mut cols = vec![[0.0; 3]; m];
    build(model, obs, params, &mut sys, &mut jw, &mut cols);
    let svd = scaled_svd(&sys, &physical_scales(model, obs, params), None)?;
    let strict = IdentifyOptions {
        truncate: false,
        ..opts.clone()
    };
    rank_check(&svd, params, &strict, &mut Vec::new())?;
    Ok(Design {
        js: scaled_columns(&sys, &svd.scale)?,
        rows: sys.rows,
        scale: svd.scale,
        s: svd.s,
        v: svd.v,
    })
}

#[cfg(test)]
mod tests {
    use super::decomposition::svd_by_eigen;
    use super::*;
    use faer::MatRef;
    use rand::{Rng, SeedableRng};

    /// A column-major `rows × m` matrix with singular values spread over `cond`.
    fn matrix(rows: usize, m: usize, cond: f64, seed: u64) -> Vec<f64> {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let mut a: Vec<f64> = (0..rows * m).map(|_| rng.random_range(-1.0..1.0)).collect();
        // Stretch column c by cond^(c/(m-1)): the condition number grows to ~cond.
        for c in 0..m {
            let f = cond.powf(c as f64 / (m - 1) as f64);
            for r in 0..rows {
                a[c * rows + r] /= f;
            }
        }
        a
    }

    /// The thesis problem (80 simulated TriCal poses on the Table 5.1 robot, 31
    /// parameters) and a tracker one (80 points, the rigid parameters).
    fn problems() -> Vec<(RobotModel, Vec<Observation>, Vec<ParamId>)> {
        let read = |rel: &str| {
            let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../../data")
                .join(rel);
            std::fs::read_to_string(path).unwrap()
        };
        let nominal = RobotModel::from_toml_str(&read("robots/kr6-r700-sixx.toml")).unwrap();
        let truth = RobotModel::from_toml_str(&read("robots/kr6-r700-sixx-thesis.toml")).unwrap();
        let art = crate::Artifact::from_toml_str(&read("artifacts/thesis-4ball.toml")).unwrap();
        let noise = crate::sim::Noise::default();
        let meas = crate::sim::ball_measurements(&truth, &art, 20, &Default::default(), &noise, 1)
            .unwrap();
        let balls = crate::observation::ball_observations(&art, &meas, 0.01).unwrap();
        let params = nominal.identified_parameters();
        let rigid: Vec<ParamId> = params
            .iter()
            .copied()
            .filter(|p| !matches!(p.kind(), ParamKind::C(_)))
            .collect();
        let mut ws = Workspace::new();
        let chain = Chain::new(&truth);
        let pts: Vec<crate::observation::PointMeasurement> = meas
            .iter()
            .map(|m| crate::observation::PointMeasurement {
                q: m.q,
                xyz: chain.fk(&m.q, &mut ws).p.into(),
            })
            .collect();
        let points = crate::observation::point_observations(&pts, 0.015).unwrap();
        vec![(nominal.clone(), balls, params), (nominal, points, rigid)]
    }

    #[test]
    fn normal_equation_steps_reach_the_decompositions_solution_and_statistics() {
        let opts = IdentifyOptions::default();
        for (start, obs, params) in problems() {
            let run = |allow_fast: bool| {
                let mut solver = Solver::new(&start, &obs, &params, &opts);
                solver.allow_fast = allow_fast;
                let fit = solver.gauss_newton(&start).unwrap();
                let used_fast = solver.fast.is_some();
                (solver.statistics(&start, fit).unwrap(), used_fast)
            };
            let ((fast, used), (svd, _)) = (run(true), run(false));
            assert!(used, "the fast path is taken on well-determined data");
            assert!(
                (fast.rms_mm - svd.rms_mm).abs() < 1e-9,
                "{} {}",
                fast.rms_mm,
                svd.rms_mm
            );
            for (a, b) in fast.estimates.iter().zip(&svd.estimates) {
                let tol = 1e-6 * b.std.max(1e-12);
                assert!((a.identified - b.identified).abs() < tol, "{:?}", a.id);
                assert!(
                    (a.std - b.std).abs() < 1e-6 * b.std,
                    "{:?} σ {} {}",
                    a.id,
                    a.std,
                    b.std
                );
            }
            for (a, b) in fast.singular_values.iter().zip(&svd.singular_values) {
                assert!((a - b).abs() < 1e-9 * svd.singular_values[0], "{a} {b}");
            }
        }
    }

    #[test]
    fn the_eigen_path_agrees_with_faers_svd_where_it_is_taken() {
        let (rows, m) = (240, 31);
        let a = matrix(rows, m, 100.0, 3);
        let (s, v) = svd_by_eigen(&a, rows, m).expect("well conditioned");
        let svd = MatRef::from_column_major_slice(&a, rows, m)
            .thin_svd()
            .unwrap();
        let (s_ref, v_ref) = (svd.S().column_vector(), svd.V());
        for c in 0..m {
            assert!((s[c] - s_ref[c]).abs() <= 1e-10 * s_ref[0], "σ{c}");
            // Singular vectors agree up to sign.
            let dot: f64 = (0..m).map(|r| v[c * m + r] * v_ref[(r, c)]).sum();
            assert!((dot.abs() - 1.0).abs() < 1e-8, "v{c}: {dot}");
        }
    }

    #[test]
    fn ill_conditioned_systems_go_to_the_svd() {
        let (rows, m) = (60, 8);
        assert!(svd_by_eigen(&matrix(rows, m, 1e6, 4), rows, m).is_none());
        let mut a = matrix(rows, m, 10.0, 5);
        // Column 3 a copy of column 2: rank-deficient.
        let (c2, c3) = (a[2 * rows..3 * rows].to_vec(), 3 * rows);
        a[c3..c3 + rows].copy_from_slice(&c2);
        assert!(svd_by_eigen(&a, rows, m).is_none());
    }
}
