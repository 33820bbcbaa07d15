//! Extra error terms, accepted only where cross-validation says they help (issue 15).
//!
//! The 31-parameter model cannot represent a reducer's transmission error, the once- and
//! twice-per-turn ripple of each joint's output against its motor. Fitted on data that
//! cover a small part of the workspace (four balls), the geometry absorbs what it can of
//! that ripple locally and carries the rest, wrongly, to the rest of the workspace. The
//! terms `theta{i}_sin1 … _cos2` ([`crate::params::ParamKind::Harmonic`]) model it, but
//! each pair of them costs degrees of freedom the data may not support. So they are
//! accepted by K-fold cross-validation on held-out measurements: every (joint, order)
//! pair the data determine, as one block, only if the block lowers the held-out RMS by
//! [`CvOptions::min_gain`]. On request ([`CvOptions::backward`]) single pairs are then
//! removed while a removal lowers the held-out RMS.
//!
//! Why the block, and no pair-by-pair choice by default: every reducer has the error, and
//! held-out poses at the same balls judge interpolation between orientations, not the
//! extrapolation to the workspace the user cares about. A model with some joints' ripple
//! and not the others' was seen to carry the missing ones, wrongly, into the rest of the
//! workspace: on the thesis cell, forward selection, backward elimination and
//! leave-one-ball-out folds all validated worse than the block (BENCHMARKS.md, "trical's
//! TriCal protocol": seeds 1–20 to choose, 21–40 held out). Where the data do cover the
//! workspace (tracker points), backward elimination drops terms that are not there.
//!
//! Folds interleave the observations (observation k is in fold k mod K), so each ball's
//! poses, in plan order, are spread over every fold: held-out poses are other
//! orientations at the same balls, which is what the data can say. Deterministic: no
//! randomness.

use nalgebra::Vector3;

use crate::chain::{Chain, Workspace};
use crate::error::{CoreError, Result};
use crate::identify::{IdentifyOptions, identify};
use crate::model::RobotModel;
use crate::observation::Observation;
use crate::params::{ParamId, ParamKind, harmonic_parameters};

/// Options of [`select_harmonics`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CvOptions {
    /// Folds, at least 2.
    pub folds: usize,
    /// The block is accepted when it lowers the cross-validated RMS by at least this
    /// fraction (0.02: 2 %), in [0, 1).
    pub min_gain: f64,
    /// Then remove single pairs while a removal lowers the cross-validated RMS (module
    /// docs: off by default).
    pub backward: bool,
}

impl Default for CvOptions {
    fn default() -> Self {
        Self {
            folds: 5,
            min_gain: 0.02,
            backward: false,
        }
    }
}

impl CvOptions {
    /// Check the options: the one place they are judged.
    pub fn validate(&self) -> Result<()> {
        if self.folds < 2 {
            return Err(CoreError::InvalidOption {
                name: "folds".into(),
                reason: format!(
                    "{}: cross-validation needs at least 2 folds (one to fit, one to hold out)",
                    self.folds
                ),
            });
        }
        if !(0.0..1.0).contains(&self.min_gain) {
            return Err(CoreError::InvalidOption {
                name: "min_gain".into(),
                reason: format!("{}: a fraction in [0, 1) is required", self.min_gain),
            });
        }
        Ok(())
    }
}

/// One step of the forward selection.
#[derive(Debug, Clone, PartialEq)]
pub struct CvStep {
    /// The parameters added at this step (none: the start; every determined pair: the
    /// block).
    pub added: Vec<String>,
    /// The pair removed at this step (backward elimination).
    pub removed: Vec<String>,
    /// Parameters identified after it.
    pub parameters: usize,
    /// Cross-validated RMS of the held-out residual norms, mm.
    pub cv_rms_mm: f64,
}

/// The selection: the parameters to identify and how they were chosen.
#[derive(Debug, Clone, PartialEq)]
pub struct TermSelection {
    /// The starting parameters and the accepted terms, in that order.
    pub params: Vec<ParamId>,
    /// The accepted steps, the start first.
    pub steps: Vec<CvStep>,
    /// Folds used.
    pub folds: usize,
}

impl TermSelection {
    /// The accepted transmission-error parameters.
    pub fn accepted(&self) -> Vec<ParamId> {
        self.params
            .iter()
            .copied()
            .filter(|p| matches!(p.kind(), ParamKind::Harmonic(..)))
            .collect()
    }
}

/// The candidate groups: for each joint, its once-per-turn pair, then its twice-per-turn
/// pair, each only where none of its terms is in `base`.
fn candidate_pairs(base: &[ParamId]) -> Vec<[ParamId; 2]> {
    let mut out = Vec::new();
    for j in 0..6 {
        let h = harmonic_parameters(&[j]);
        for pair in [[h[0], h[1]], [h[2], h[3]]] {
            if !pair.iter().any(|p| base.contains(p)) {
                out.push(pair);
            }
        }
    }
    out
}

/// What every step of the selection works on: the data, the starting parameters, the
/// options, and the training set's buffer.
struct Selector<'a> {
    start: &'a RobotModel,
    obs: &'a [Observation],
    base: &'a [ParamId],
    opts: &'a IdentifyOptions,
    folds: usize,
    train: Vec<Observation>,
}

impl Selector<'_> {
    /// `base` and the pairs' parameters, in that order.
    fn with_pairs(&self, pairs: &[[ParamId; 2]]) -> Vec<ParamId> {
        let mut p = self.base.to_vec();
        p.extend(pairs.iter().flatten());
        p
    }

    /// Cross-validated RMS of the held-out residual norms of identifying `params`, mm;
    /// None when some fold leaves them undetermined (or too few equations), which makes
    /// the set no candidate. Other errors (bad options, non-finite data) are returned.
    fn cv_rms(&mut self, params: &[ParamId]) -> Result<Option<f64>> {
        let (obs, folds) = (self.obs, self.folds);
        let mut ss = 0.0;
        let mut ws = Workspace::new();
        for f in 0..folds {
            self.train.clear();
            self.train.extend(
                obs.iter()
                    .enumerate()
                    .filter(|(k, _)| k % folds != f)
                    .map(|(_, o)| *o),
            );
            let fit = match identify(self.start, &self.train, params, self.opts) {
                Ok(fit) => fit,
                Err(CoreError::RankDeficient { .. } | CoreError::TooFewMeasurements { .. }) => {
                    return Ok(None);
                }
                Err(e) => return Err(e),
            };
            let chain = Chain::new(&fit.model);
            for (_, o) in obs.iter().enumerate().filter(|(k, _)| k % folds == f) {
                let mut c = chain;
                c.payload_mass = o.payload_kg.unwrap_or(fit.model.payload.mass_kg);
                let p: Vector3<f64> = c.fk(&o.q, &mut ws).transform_point(&o.r);
                ss += (o.target - p).norm_squared();
            }
        }
        Ok(Some((ss / obs.len() as f64).sqrt()))
    }

    /// The candidate pairs the data determine with every other: pairs an undetermined
    /// direction names are dropped (the last one when none is named but a fold is
    /// undetermined), and the cross-validated RMS of the rest. None: no pair is left.
    fn determined_pairs(&mut self, pairs: &mut Vec<[ParamId; 2]>) -> Result<Option<f64>> {
        loop {
            if pairs.is_empty() {
                return Ok(None);
            }
            let params = self.with_pairs(pairs);
            match identify(self.start, self.obs, &params, self.opts) {
                Err(CoreError::RankDeficient { unidentifiable }) => {
                    let named = unidentifiable
                        .iter()
                        .filter_map(|n| ParamId::from_name(n))
                        .find_map(|p| in_pairs(pairs, p));
                    match named {
                        Some(i) => {
                            pairs.remove(i);
                        }
                        None => return Err(CoreError::RankDeficient { unidentifiable }),
                    }
                }
                Err(CoreError::TooFewMeasurements { .. }) => {
                    pairs.pop();
                }
                Err(e) => return Err(e),
                Ok(_) => match self.cv_rms(&params)? {
                    Some(r) => return Ok(Some(r)),
                    // Determined on all data, not with a fold out: the last pair goes.
                    None => {
                        pairs.pop();
                    }
                },
            }
        }
    }

    /// Backward elimination, greedy on the cross-validated RMS: remove the pair whose
    /// removal lowers it most, while some removal lowers it at all. One step per removal
    /// into `steps`. (Requiring each kept pair to pay `min_gain` instead removes more,
    /// and on the thesis cell validated worse still: BENCHMARKS.md, "trical's TriCal
    /// protocol".)
    fn eliminate(
        &mut self,
        pairs: &mut Vec<[ParamId; 2]>,
        mut best: f64,
        steps: &mut Vec<CvStep>,
    ) -> Result<()> {
        loop {
            let mut round: Option<(usize, f64)> = None;
            for i in 0..pairs.len() {
                let mut trial = pairs.clone();
                trial.remove(i);
                let params = self.with_pairs(&trial);
                if let Some(r) = self.cv_rms(&params)?
                    && round.is_none_or(|(_, b)| r < b)
                {
                    round = Some((i, r));
                }
            }
            match round {
                Some((i, r)) if r < best => {
                    let gone = pairs.remove(i);
                    best = r;
                    steps.push(CvStep {
                        added: Vec::new(),
                        removed: gone.iter().map(|p| p.name().to_string()).collect(),
                        parameters: self.base.len() + 2 * pairs.len(),
                        cv_rms_mm: r,
                    });
                }
                _ => return Ok(()),
            }
        }
    }
}

/// Whether `p` is one of the pair's.
fn in_pairs(pairs: &[[ParamId; 2]], p: ParamId) -> Option<usize> {
    pairs.iter().position(|pair| pair.contains(&p))
}

/// The selection (module docs): every candidate pair the data determine, kept as a block
/// only if it lowers the cross-validated RMS by [`CvOptions::min_gain`]; then, with
/// [`CvOptions::backward`], backward elimination (`Selector::eliminate`) while a removal lowers it.
///
/// Errors: the options ([`CvOptions::validate`], [`IdentifyOptions::validate`]); `base`
/// itself undetermined ([`CoreError::RankDeficient`], as [`identify`] says it), also with
/// a fold held out; anything [`identify`] refuses in the data.
pub fn select_harmonics(
    start: &RobotModel,
    obs: &[Observation],
    base: &[ParamId],
    opts: &IdentifyOptions,
    cv: &CvOptions,
) -> Result<TermSelection> {
    cv.validate()?;
    opts.validate(base)?;
    let mut sel = Selector {
        start,
        obs,
        base,
        opts,
        folds: cv.folds,
        train: Vec::with_capacity(obs.len()),
    };
    let Some(base_rms) = sel.cv_rms(base)? else {
        // Say why, as the identification would.
        identify(start, obs, base, opts)?;
        return Err(CoreError::InvalidOption {
            name: "folds".into(),
            reason: format!(
                "{}: with a fold held out the starting parameters are undetermined; use fewer folds or more poses",
                cv.folds
            ),
        });
    };
    let mut steps = vec![CvStep {
        added: Vec::new(),
        removed: Vec::new(),
        parameters: base.len(),
        cv_rms_mm: base_rms,
    }];
    let rejected = |steps| TermSelection {
        params: base.to_vec(),
        steps,
        folds: cv.folds,
    };
    let mut pairs = candidate_pairs(base);
    let full = sel.determined_pairs(&mut pairs)?;
    let Some(best) = full.filter(|r| *r <= base_rms * (1.0 - cv.min_gain)) else {
        return Ok(rejected(steps));
    };
    steps.push(CvStep {
        added: pairs
            .iter()
            .flatten()
            .map(|p| p.name().to_string())
            .collect(),
        removed: Vec::new(),
        parameters: base.len() + 2 * pairs.len(),
        cv_rms_mm: best,
    });
    if cv.backward {
        sel.eliminate(&mut pairs, best, &mut steps)?;
    }
    if pairs.is_empty() {
        return Ok(rejected(steps));
    }
    Ok(TermSelection {
        params: sel.with_pairs(&pairs),
        steps,
        folds: cv.folds,
    })
}
