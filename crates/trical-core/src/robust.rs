//! A robust loss for the odd bad centring (issue 15's estimation levers): Huber weights by
//! iteratively reweighted least squares around [`identify`].
//!
//! Each round identifies from the starting model with every observation's σ divided by
//! √w, w = min(1, c / |e|): |e| is the observation's residual norm in units of its σ and
//! c = `k` × ŝ, with ŝ the residuals' robust scale — the median of |e| over 1.538, the
//! median of the norm of a 3-D standard normal, so ŝ ≈ 1 when the σ's are right and ≈ the
//! a-posteriori σ factor when unmodelled errors inflate every residual alike. An
//! observation within c of the fit keeps its full weight (least squares); one beyond it
//! weighs as if its error were only c, so a pose centred on dirt or logged against the
//! wrong ball pulls the parameters linearly, not quadratically. It stops when no weight
//! moves by more than 1e-3, or after `max_rounds`.

use crate::error::{CoreError, Result};
use crate::identify::{Identification, IdentifyOptions, identify};
use crate::model::RobotModel;
use crate::observation::Observation;
use crate::params::ParamId;

/// Huber's threshold in robust σ's of a residual norm (a 3-D normal's norm exceeds 3 σ
/// about 3 % of the time: those lose a little weight, an outlier much).
pub const DEFAULT_HUBER_K: f64 = 3.0;

/// Rounds of reweighting at most.
pub const MAX_ROUNDS: usize = 8;

/// Median norm of a standard normal 3-vector.
const MEDIAN_CHI3: f64 = 1.538;

/// A robust identification: the fit and each observation's final weight in (0, 1].
#[derive(Debug, Clone)]
pub struct RobustFit {
    /// The identification of the last round (its residuals against the true targets, its
    /// σ factor under the weighted σ's).
    pub identification: Identification,
    /// Weight of each observation (1: least squares).
    pub weights: Vec<f64>,
    /// Reweighting rounds done.
    pub rounds: usize,
}

/// [`identify`] with Huber weights (module docs); `k` is the threshold in robust σ's,
/// refused unless finite and positive.
pub fn identify_robust(
    start: &RobotModel,
    obs: &[Observation],
    params: &[ParamId],
    opts: &IdentifyOptions,
    k: f64,
) -> Result<RobustFit> {
    if !(k.is_finite() && k > 0.0) {
        return Err(CoreError::InvalidOption {
            name: "robust".into(),
            reason: format!("a Huber threshold of {k} robust σ is not a finite number > 0"),
        });
    }
    let mut weights = vec![1.0; obs.len()];
    let mut id = identify(start, obs, params, opts)?;
    let mut rounds = 0;
    while rounds < MAX_ROUNDS {
        let e: Vec<f64> = id
            .residuals
            .iter()
            .zip(obs)
            .map(|(r, o)| r.norm() / o.sigma_mm)
            .collect();
        let mut sorted = e.clone();
        sorted.sort_by(f64::total_cmp);
        let scale = (sorted[sorted.len() / 2] / MEDIAN_CHI3).max(1e-12);
        let c = k * scale;
        let next: Vec<f64> = e.iter().map(|ei| (c / ei.max(1e-300)).min(1.0)).collect();
        let moved = next
            .iter()
            .zip(&weights)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        weights = next;
        rounds += 1;
        let weighted: Vec<Observation> = obs
            .iter()
            .zip(&weights)
            .map(|(o, w)| Observation {
                sigma_mm: o.sigma_mm / w.sqrt(),
                ..*o
            })
            .collect();
        id = identify(start, &weighted, params, opts)?;
        if moved < 1e-3 {
            break;
        }
    }
    Ok(RobustFit {
        identification: id,
        weights,
        rounds,
    })
}
