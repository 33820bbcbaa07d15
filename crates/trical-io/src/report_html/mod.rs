//! `report.html`: the calibration report as one self-contained page — inline CSS and
//! SVG figures drawn by plotters' SVG backend, no script, no font or image fetched, so
//! it opens offline, prints (print CSS) and reads on a phone (every figure scales to the
//! width).
//!
//! What it shows depends on what is known ([`ReportPage`]): the position errors of the
//! nominal and calibrated models on validation points (histograms, each on its own scale
//! as in the thesis' Fig. 5.4; error versus position, top and side views), the
//! identification (residuals per ball and per measurement, parameter corrections and
//! σ's, the correlation heat map) and the predicted accuracy beside the achieved one.
//! Missing parts are said so on the page, never a crash: the CLI's `identify --html`,
//! `validate --html` and `demo` all write it.
//!
//! [`page`] lays out the HTML; [`error_figures`] and [`fit_figures`] draw the figures;
//! [`scales`] holds the NaN-safe axis ranges, histogram bins and colour scales they share.

pub mod error_figures;
pub mod fit_figures;
pub mod page;
pub mod scales;

use trical_core::validate::ErrorStats;

use crate::report::{PredictedAccuracy, Report};

pub use page::render;

/// Position errors of the models on validation points.
#[derive(Debug, Clone)]
pub struct ValidationSet<'a> {
    /// (label, statistics) rows of the accuracy table: the nominal model first, the
    /// calibrated one second (the predicted accuracy is compared with it), then any
    /// others (e.g. the demo's tracker calibration and floor).
    pub rows: Vec<(String, ErrorStats)>,
    /// Position errors of the nominal model, mm, one per point.
    pub nominal_mm: &'a [f64],
    /// Position errors of the calibrated model, mm, in the same order.
    pub calibrated_mm: &'a [f64],
    /// Where each point was measured (world frame, mm), in the same order; empty when
    /// unknown (the workspace figures are then left out, saying so).
    pub positions_mm: &'a [[f64; 3]],
}

/// What the page shows; every part is optional.
#[derive(Debug, Clone)]
pub struct ReportPage<'a> {
    /// Title (the `<title>` and the heading).
    pub title: String,
    /// Lines of context under the title (what was simulated or measured, seeds, files).
    pub context: Vec<String>,
    /// Validation errors, when there are validation points.
    pub validation: Option<ValidationSet<'a>>,
    /// The identification report, when the page is about an identification.
    pub identification: Option<&'a Report>,
    /// The accuracy predicted from the identification, when one was made.
    pub prediction: Option<PredictedAccuracy>,
}
