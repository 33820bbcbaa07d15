//! The identification report (`report.json`, `docs/formats.md`): what `trical identify`
//! writes and `trical.identify` returns as a dict.

use serde::{Deserialize, Serialize};
use trical_core::term_selection::TermSelection;
use trical_core::{Identification, Observability, Observation, Source};

/// Residual statistics, mm.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ResidualStats {
    /// Root mean square of the residual norms.
    pub rms: f64,
    /// Largest residual norm.
    pub max: f64,
}

/// One parameter's line.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ParameterLine {
    /// Stable name.
    pub name: String,
    /// `mm`, `deg` or `deg/Nm`.
    pub unit: String,
    /// Value in the starting model.
    pub nominal: f64,
    /// Identified value.
    pub identified: f64,
    /// Standard deviation.
    pub std: f64,
    /// With a prior (`prior_mm`): the bias toward nominal it puts on `identified`,
    /// estimated as the regularised minus the least-squares value (`trical_core::prior`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bias: Option<f64>,
}

/// A strongly correlated pair.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Correlation {
    /// First parameter.
    pub a: String,
    /// Second parameter.
    pub b: String,
    /// Correlation coefficient.
    pub r: f64,
}

/// Residuals of the measurements at one ball (or of all tracker points: `ball` = None).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct GroupResiduals {
    /// Ball id, or None for point measurements.
    pub ball: Option<u32>,
    /// How many measurements.
    pub n: usize,
    /// RMS of their residual norms, mm.
    pub rms: f64,
    /// Largest, mm.
    pub max: f64,
}

/// The residual of one measurement, in the order of the measurement files (ball
/// measurements, then tracker points): the report's per-pose figure.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct MeasurementResidual {
    /// Ball id, or None for a point measurement.
    pub ball: Option<u32>,
    /// Norm of the residual, mm.
    pub mm: f64,
}

/// One step of the transmission-error selection (`trical_core::term_selection`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct SelectionStep {
    /// Parameters added at this step (the start: none; then the block of every pair the
    /// data determine).
    pub added: Vec<String>,
    /// The pair removed at this step (backward elimination).
    pub removed: Vec<String>,
    /// Parameters identified after it.
    pub parameters: usize,
    /// Cross-validated RMS of the held-out residual norms, mm.
    pub cv_rms_mm: f64,
}

/// How the transmission-error terms were chosen (`identify` with harmonics asked for).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct SelectionReport {
    /// Folds of the cross-validation.
    pub folds: usize,
    /// The terms accepted (identified beside the starting list).
    pub accepted: Vec<String>,
    /// The steps, the start first.
    pub steps: Vec<SelectionStep>,
}

impl SelectionReport {
    /// The report of a selection.
    pub fn new(s: &TermSelection) -> SelectionReport {
        SelectionReport {
            folds: s.folds,
            accepted: s.accepted().iter().map(|p| p.name().to_string()).collect(),
            steps: s
                .steps
                .iter()
                .map(|st| SelectionStep {
                    added: st.added.clone(),
                    removed: st.removed.clone(),
                    parameters: st.parameters,
                    cv_rms_mm: st.cv_rms_mm,
                })
                .collect(),
        }
    }
}

/// The report.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Report {
    /// Gauss–Newton iterations.
    pub iterations: usize,
    /// Whether a stopping rule was met.
    pub converged: bool,
    /// Residuals at the solution.
    pub residual_mm: ResidualStats,
    /// O1…O5 at the solution (column-scaled Jacobian).
    pub observability: Observability,
    /// Every identified parameter.
    pub parameters: Vec<ParameterLine>,
    /// A-posteriori σ factor √(SSR_w/(3n − m)).
    pub sigma_factor: f64,
    /// Number of ball measurements.
    pub n_ball: usize,
    /// Number of point measurements.
    pub n_point: usize,
    /// Directions dropped by a truncated SVD (empty: full-rank solution).
    pub truncated: Vec<Vec<String>>,
    /// Pairs correlated beyond the threshold.
    pub correlations: Vec<Correlation>,
    /// Residuals per ball (and for the point measurements).
    pub residuals_per_group: Vec<GroupResiduals>,
    /// The residual of every measurement, in measurement order (absent in reports
    /// written before it was added: empty).
    #[serde(default)]
    pub residuals_per_measurement: Vec<MeasurementResidual>,
    /// Correlation ρ of every pair of parameters, one row per parameter in the order of
    /// `parameters` (absent in older reports: empty).
    #[serde(default)]
    pub correlation_matrix: Vec<Vec<f64>>,
    /// Scaled singular values, largest first.
    pub singular_values: Vec<f64>,
    /// The transmission-error selection, when one was asked for.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub harmonics: Option<SelectionReport>,
    /// The prior σ the parameters were regularised toward nominal with, mm at the reach.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prior_mm: Option<f64>,
}

fn stats(norms: &[f64]) -> (f64, f64) {
    if norms.is_empty() {
        return (0.0, 0.0);
    }
    let rms = (norms.iter().map(|x| x * x).sum::<f64>() / norms.len() as f64).sqrt();
    (rms, norms.iter().copied().fold(0.0, f64::max))
}

/// The rows of a row-major m × m matrix (empty when its size is not m²).
fn correlation_rows(flat: &[f64], m: usize) -> Vec<Vec<f64>> {
    if m == 0 || flat.len() != m * m {
        return Vec::new();
    }
    flat.chunks(m).map(<[f64]>::to_vec).collect()
}

impl Report {
    /// The report of an identification from its observations.
    pub fn new(id: &Identification, obs: &[Observation]) -> Report {
        let mut groups: Vec<(Option<u32>, Vec<f64>)> = Vec::new();
        for (o, r) in obs.iter().zip(&id.residuals) {
            let key = match o.source {
                Source::Ball(b) => Some(b),
                Source::Point => None,
            };
            match groups.iter_mut().find(|(k, _)| *k == key) {
                Some((_, v)) => v.push(r.norm()),
                None => groups.push((key, vec![r.norm()])),
            }
        }
        groups.sort_by_key(|(k, _)| k.map_or(u64::MAX, u64::from));
        Report {
            iterations: id.iterations,
            converged: id.converged,
            residual_mm: ResidualStats {
                rms: id.rms_mm,
                max: id.max_mm,
            },
            observability: id.observability,
            parameters: id
                .estimates
                .iter()
                .map(|e| ParameterLine {
                    name: e.id.name().into(),
                    unit: e.id.unit().symbol().into(),
                    nominal: e.nominal,
                    identified: e.identified,
                    std: e.std,
                    bias: id.prior_mm.map(|_| e.bias),
                })
                .collect(),
            sigma_factor: id.sigma_factor,
            n_ball: obs
                .iter()
                .filter(|o| matches!(o.source, Source::Ball(_)))
                .count(),
            n_point: obs.iter().filter(|o| o.source == Source::Point).count(),
            truncated: id.truncated.clone(),
            correlations: id
                .correlations
                .iter()
                .map(|(a, b, r)| Correlation {
                    a: a.clone(),
                    b: b.clone(),
                    r: *r,
                })
                .collect(),
            residuals_per_group: groups
                .into_iter()
                .map(|(ball, v)| {
                    let (rms, max) = stats(&v);
                    GroupResiduals {
                        ball,
                        n: v.len(),
                        rms,
                        max,
                    }
                })
                .collect(),
            residuals_per_measurement: obs
                .iter()
                .zip(&id.residuals)
                .map(|(o, r)| MeasurementResidual {
                    ball: match o.source {
                        Source::Ball(b) => Some(b),
                        Source::Point => None,
                    },
                    mm: r.norm(),
                })
                .collect(),
            correlation_matrix: correlation_rows(&id.correlation_matrix, id.estimates.len()),
            singular_values: id.singular_values.clone(),
            harmonics: None,
            prior_mm: id.prior_mm,
        }
    }

    /// Pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
    }
}

/// The predicted accuracy as the report shows it: the `prediction` object of
/// `trical identify`'s report file (docs/formats.md), its statistics and band.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct PredictedAccuracy {
    /// Median over the Monte Carlo draws of the mean position error, mm.
    pub mean_mm: f64,
    /// Median of the largest error, mm.
    pub max_mm: f64,
    /// The 5–95 % band of both.
    pub band: PredictedBand,
    /// How many poses the statistics are over.
    pub n_validation: usize,
    /// Which poses (a file, or "the identification poses").
    #[serde(default)]
    pub pool: String,
}

/// 5–95 % band of a [`PredictedAccuracy`], mm.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct PredictedBand {
    /// 5 % of the mean error.
    pub mean_lo: f64,
    /// 95 % of the mean error.
    pub mean_hi: f64,
    /// 5 % of the largest error.
    pub max_lo: f64,
    /// 95 % of the largest error.
    pub max_hi: f64,
}

impl PredictedAccuracy {
    /// From core's prediction over the poses named `pool`.
    pub fn new(p: &trical_core::predict::Prediction, pool: &str) -> PredictedAccuracy {
        PredictedAccuracy {
            mean_mm: p.mean_mm,
            max_mm: p.max_mm,
            band: PredictedBand {
                mean_lo: p.band.mean_lo,
                mean_hi: p.band.mean_hi,
                max_lo: p.band.max_lo,
                max_hi: p.band.max_hi,
            },
            n_validation: p.n_validation,
            pool: pool.to_string(),
        }
    }
}

/// A report file as `trical identify --report` writes it: the report, and the predicted
/// accuracy when it has one.
#[derive(Debug, Deserialize)]
struct ReportFile {
    #[serde(flatten)]
    report: Report,
    #[serde(default)]
    prediction: Option<PredictedAccuracy>,
}

/// Read a report file (`trical identify --report`, `report.json` of the demo or a
/// batch): the report and its prediction, if any. A file that is not one is refused
/// with its name and the JSON line.
pub fn read_report_file(
    path: &std::path::Path,
) -> Result<(Report, Option<PredictedAccuracy>), crate::IoError> {
    let text = crate::files::read_text(path)?;
    let f: ReportFile = serde_json::from_str(&text).map_err(|e| crate::IoError::Csv {
        path: path.to_path_buf(),
        line: e.line(),
        message: format!("not an identification report: {e}"),
    })?;
    Ok((f.report, f.prediction))
}
