//! Regularisation toward the nominal model (issue 15's estimation levers): a Gaussian
//! prior on the deviations from the starting model, for parameters the data determine
//! only weakly.
//!
//! In the physically scaled units of [`mod@crate::identify`] every parameter is the
//! millimetres it moves a point at the arm's reach, so one prior σ_p (mm) says the same
//! of a length, an angle and a compliance: "the robot was built to about σ_p at the
//! reach". The identification then minimises
//!
//! ```text
//! Σ_k |e_k|² / σ_k²  +  Σ_i μ_i x_i²,     μ_i = ŝ² / σ_p²
//! ```
//!
//! with x the scaled deviation from the starting model and ŝ the a-posteriori σ factor of
//! the same data fitted without the prior (the residuals' own size: the prior is weighed
//! against what the data scatter by, not against the σ's typed in). Directions of the
//! data with scaled singular value s ≫ √μ keep their least-squares value; a direction with
//! s ≪ √μ stays near nominal. The price is a bias toward nominal, `−(JᵀJ + D)⁻¹ D x_true`
//! with D = diag(μ). It is reported per parameter as the regularised value minus the
//! least-squares value of the same data: to first order that difference is
//! `−(JᵀJ + D)⁻¹ D x_ls`, and x_ls is an unbiased estimate of x_true, so it is an unbiased
//! estimate of the bias.
//!
//! The base frame has no prior (μ = 0): it is where the robot was set down on the floor,
//! not a manufacturing tolerance. Within the directions the data determine (those that
//! [`mod@crate::identify`] keeps), the step solves the k×k system in the basis of the right
//! singular vectors, so a truncated solution stays truncated.

use nalgebra::{DMatrix, DVector};

/// The `prior` lever's σ, mm at the reach: the size of a manufacturing error of a link
/// length in the error model (`sim::ErrorMagnitudes`' 0.5 mm; its angles, 0.05° at the
/// KR6's 1344 mm, are 1.2 mm) — what a robot is built to, not a value fitted to a result.
pub const DEFAULT_PRIOR_MM: f64 = 0.5;

use crate::error::{CoreError, Result};
use crate::params::{ParamId, ParamKind};

/// The prior's weight μ_i of each parameter (module docs): `var / σ_p²`, 0 for the base.
pub(crate) fn weights(params: &[ParamId], var: f64, prior_mm: f64) -> Vec<f64> {
    params
        .iter()
        .map(|p| match p.kind() {
            ParamKind::Base(_) => 0.0,
            _ => var / (prior_mm * prior_mm),
        })
        .collect()
}

/// The right singular vectors kept, as an `m × k` matrix (`v` column-major `m × m`).
fn kept_basis(v: &[f64], m: usize, kept: &[usize]) -> DMatrix<f64> {
    DMatrix::from_fn(m, kept.len(), |r, c| v[kept[c] * m + r])
}

/// `S_K² + V_Kᵀ D V_K + λ I` over the kept directions.
fn system(s: &[f64], vk: &DMatrix<f64>, kept: &[usize], mu: &[f64], lambda: f64) -> DMatrix<f64> {
    let d = DMatrix::from_diagonal(&DVector::from_column_slice(mu));
    let mut a = vk.transpose() * d * vk;
    for (c, &k) in kept.iter().enumerate() {
        a[(c, c)] += s[k] * s[k] + lambda;
    }
    a
}

fn factor(a: DMatrix<f64>) -> Result<nalgebra::Cholesky<f64, nalgebra::Dyn>> {
    a.cholesky().ok_or_else(|| CoreError::Numerical {
        what: "the regularised normal equations are not positive definite".into(),
    })
}

/// The damped, regularised Gauss–Newton step (scaled, length m) over the `kept`
/// directions: `V_K y`, `(S_K² + V_Kᵀ D V_K + λ I) y = S_K (Uᵀe)_K − V_Kᵀ D x`.
pub(crate) fn step(
    s: &[f64],
    v: &[f64],
    kept: &[usize],
    ute: &[f64],
    mu: &[f64],
    x: &[f64],
    lambda: f64,
) -> Result<Vec<f64>> {
    let m = mu.len();
    let vk = kept_basis(v, m, kept);
    let dx = DVector::from_iterator(m, mu.iter().zip(x).map(|(a, b)| a * b));
    let mut b = -(vk.transpose() * dx);
    for (c, &k) in kept.iter().enumerate() {
        b[c] += s[k] * ute[k];
    }
    let y = factor(system(s, &vk, kept, mu, lambda))?.solve(&b);
    Ok((vk * y).as_slice().to_vec())
}

/// Covariance of the regularised estimate (row-major m × m, scaled units):
/// `var · V_K (S_K² + V_Kᵀ D V_K)⁻¹ V_Kᵀ` over the `kept` directions.
pub(crate) fn covariance(
    s: &[f64],
    v: &[f64],
    kept: &[usize],
    mu: &[f64],
    var: f64,
) -> Result<Vec<f64>> {
    let m = mu.len();
    let vk = kept_basis(v, m, kept);
    let inv = factor(system(s, &vk, kept, mu, 0.0))?.inverse();
    let full = &vk * inv * vk.transpose();
    Ok((0..m * m).map(|i| var * full[(i / m, i % m)]).collect())
}

/// The prior's part of the cost, `Σ μ_i x_i²`.
pub(crate) fn cost(mu: &[f64], x: &[f64]) -> f64 {
    mu.iter().zip(x).map(|(a, b)| a * b * b).sum()
}
