//! The HTML around the figures: head and print/phone CSS, the accuracy and parameter
//! tables, and a sentence in place of every figure that has no data.

use std::fmt::Write as _;

use super::error_figures::{self, Drawn};
use super::fit_figures;
use super::{ReportPage, ValidationSet};
use crate::report::{PredictedAccuracy, Report};

/// Screen: one readable column; figures scale to the width (a phone gets the same
/// figure, smaller). Print: no backgrounds, no figure or table split across pages.
const CSS: &str = "\
:root{color-scheme:light}\
body{font-family:system-ui,-apple-system,'Segoe UI',Roboto,sans-serif;max-width:64rem;margin:0 auto;padding:1rem;color:#1a1a1a;background:#fff;line-height:1.45}\
h1{font-size:1.5rem;margin:.5rem 0}h2{font-size:1.2rem;margin-top:2rem;border-bottom:1px solid #ddd;padding-bottom:.2rem}\
.muted{color:#555}.note{color:#555;font-style:italic}\
figure{margin:1rem 0;break-inside:avoid;page-break-inside:avoid}\
figure svg{display:block;width:100%;height:auto}\
figcaption{font-size:.9rem;color:#444;margin-top:.3rem}\
.pair{display:grid;grid-template-columns:repeat(auto-fit,minmax(16rem,1fr));gap:1rem}\
.scroll{overflow-x:auto}\
table{border-collapse:collapse;margin:.5rem 0 1rem;font-variant-numeric:tabular-nums}\
td,th{border:1px solid #ccc;padding:.2rem .5rem;text-align:right}\
th:first-child,td:first-child{text-align:left}\
@media print{body{max-width:none;padding:0;font-size:10pt}h2{break-after:avoid;page-break-after:avoid}\
table,tr{break-inside:avoid;page-break-inside:avoid}.pair{grid-template-columns:1fr 1fr}.scroll{overflow:visible}\
*{background:transparent!important;box-shadow:none!important}}";

/// `s` escaped for HTML text and attribute values.
pub fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            c => o.push(c),
        }
    }
    o
}

/// `x` with `digits` decimals, or "—" when it is not finite.
pub fn num(x: f64, digits: usize) -> String {
    if x.is_finite() {
        format!("{x:.digits$}")
    } else {
        "—".into()
    }
}

/// `x` in scientific notation, or "—".
fn sci(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.2e}")
    } else {
        "—".into()
    }
}

/// A `<figure>` with its caption, or the reason it could not be drawn / has no data.
fn figure(h: &mut String, drawn: Option<Drawn>, caption: &str, empty: &str) {
    match drawn {
        Some(Ok(f)) => {
            let _ = write!(
                h,
                r#"<figure style="max-width:{}px">{}<figcaption>{}</figcaption></figure>"#,
                f.width,
                f.svg,
                esc(caption)
            );
        }
        Some(Err(e)) => {
            let _ = write!(
                h,
                r#"<p class="note">{}: the figure could not be drawn ({}).</p>"#,
                esc(caption),
                esc(&e)
            );
        }
        None => {
            let _ = write!(h, r#"<p class="note">{}</p>"#, esc(empty));
        }
    }
}

/// The page as one HTML document.
pub fn render(p: &ReportPage<'_>) -> String {
    let mut h = String::new();
    let _ = write!(
        h,
        r#"<!doctype html><html lang="en"><head><meta charset="utf-8"><meta name="viewport" content="width=device-width, initial-scale=1"><title>{t}</title><style>{CSS}</style></head><body><h1>{t}</h1>"#,
        t = esc(&p.title)
    );
    for c in &p.context {
        let _ = write!(h, r#"<p class="muted">{}</p>"#, esc(c));
    }
    match &p.validation {
        Some(v) => validation(&mut h, v),
        None => h.push_str(
            r#"<h2>Validation</h2><p class="note">No validation points: the errors of the models were not measured.</p>"#,
        ),
    }
    if let Some(pred) = &p.prediction {
        prediction(&mut h, pred, p.validation.as_ref());
    }
    match p.identification {
        Some(r) => identification(&mut h, r),
        None => h.push_str(
            r#"<h2>Identification</h2><p class="note">No identification report was given.</p>"#,
        ),
    }
    h.push_str(r#"<p class="muted">Written by trical. The method: C. Icli, “New Method and Portable Measurement Device for the Calibration of Industrial Robots”, ÉTS Montréal, 2020.</p></body></html>"#);
    h
}

fn validation(h: &mut String, v: &ValidationSet<'_>) {
    let n = v.rows.first().map_or(v.nominal_mm.len(), |r| r.1.n);
    let _ = write!(
        h,
        "<h2>Position errors on {n} validation points (mm)</h2><div class=\"scroll\"><table><tr><th></th><th>mean</th><th>max</th><th>std</th><th>rms</th><th>n</th></tr>"
    );
    for (label, s) in &v.rows {
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            esc(label),
            num(s.mean, 3),
            num(s.max, 3),
            num(s.std, 3),
            num(s.rms, 3),
            s.n
        );
    }
    h.push_str("</table></div><div class=\"pair\">");
    let count = |e: &[f64]| super::scales::finite(e).len();
    for (errors, name, colour) in [
        (
            v.nominal_mm,
            "nominal model",
            plotters::style::RGBColor(214, 96, 77),
        ),
        (
            v.calibrated_mm,
            "calibrated model",
            plotters::style::RGBColor(33, 113, 181),
        ),
    ] {
        figure(
            h,
            error_figures::histogram(errors, name, colour),
            &format!(
                "Position errors of the {name} on {} points, on its own scale.",
                count(errors)
            ),
            &format!("No position errors of the {name} to show."),
        );
    }
    h.push_str("</div>");
    for (errors, name) in [
        (v.calibrated_mm, "calibrated model"),
        (v.nominal_mm, "nominal model"),
    ] {
        figure(
            h,
            error_figures::workspace(v.positions_mm, errors, name),
            &format!(
                "Error of the {name} versus position in the workspace (world frame), each point coloured by its error."
            ),
            &format!("No positions of the validation points: no workspace view of the {name}."),
        );
    }
}

fn prediction(h: &mut String, p: &PredictedAccuracy, v: Option<&ValidationSet<'_>>) {
    // The calibrated row: the second of the table (the first is the nominal model).
    let achieved = v
        .and_then(|v| v.rows.get(1))
        .filter(|r| r.1.n > 0)
        .map(|r| (r.1.mean, r.1.max));
    let _ = write!(
        h,
        "<h2>Predicted accuracy</h2><p>Predicted on {} poses ({}): mean {} mm (5–95 %: {}–{}), max {} mm (5–95 %: {}–{}).{}</p>",
        p.n_validation,
        esc(&p.pool),
        num(p.mean_mm, 4),
        num(p.band.mean_lo, 4),
        num(p.band.mean_hi, 4),
        num(p.max_mm, 4),
        num(p.band.max_lo, 4),
        num(p.band.max_hi, 4),
        match achieved {
            Some((mean, max)) => format!(
                " Achieved on the validation points: mean {} mm, max {} mm.",
                num(mean, 4),
                num(max, 4)
            ),
            None => " No validation points to compare it with.".into(),
        }
    );
    figure(
        h,
        Some(fit_figures::accuracy(p, achieved)),
        "Predicted accuracy (bars at the median, lines over the 5–95 % band) beside the achieved one.",
        "",
    );
}

fn identification(h: &mut String, r: &Report) {
    let _ = write!(
        h,
        "<h2>Identification</h2><p>{} parameters identified from {} ball and {} point measurements; {} after {} iterations; residual RMS {} mm, max {} mm; σ factor {}.</p>",
        r.parameters.len(),
        r.n_ball,
        r.n_point,
        if r.converged {
            "converged"
        } else {
            "not converged"
        },
        r.iterations,
        num(r.residual_mm.rms, 4),
        num(r.residual_mm.max, 4),
        num(r.sigma_factor, 3)
    );
    let o = &r.observability;
    let _ = write!(
        h,
        "<p>Observability of the poses (column-scaled Jacobian): O1 {}, O2 {}, O3 {}, O4 {}, O5 {}.</p>",
        sci(o.O1),
        sci(o.O2),
        sci(o.O3),
        sci(o.O4),
        sci(o.O5)
    );
    if !r.truncated.is_empty() {
        h.push_str("<p>Left undetermined by the data (truncated SVD):</p><ul>");
        for d in &r.truncated {
            let _ = write!(h, "<li>{}</li>", esc(&d.join(" + ")));
        }
        h.push_str("</ul>");
    }
    h.push_str("<h2>Residuals</h2>");
    figure(
        h,
        fit_figures::residuals(&r.residuals_per_group, &r.residuals_per_measurement),
        "Residual norms at the solution: RMS and largest per ball (left), every measurement in order (right).",
        "No residuals in this report.",
    );
    parameters(h, r);
}

fn parameters(h: &mut String, r: &Report) {
    h.push_str("<h2>Parameters</h2>");
    if r.parameters.is_empty() {
        h.push_str(r#"<p class="note">No parameter was identified.</p>"#);
        return;
    }
    let mut units: Vec<&str> = Vec::new();
    for l in &r.parameters {
        if !units.contains(&l.unit.as_str()) {
            units.push(&l.unit);
        }
    }
    for u in units {
        let lines: Vec<_> = r.parameters.iter().filter(|l| l.unit == u).collect();
        figure(
            h,
            fit_figures::parameters(&lines, u),
            &format!(
                "The {} parameters in {u}: correction applied to the nominal model (left) and standard deviation σ (right).",
                lines.len()
            ),
            "",
        );
    }
    h.push_str("<div class=\"scroll\"><table><tr><th>parameter</th><th>unit</th><th>nominal</th><th>identified</th><th>correction</th><th>σ</th></tr>");
    for l in &r.parameters {
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            esc(&l.name),
            esc(&l.unit),
            num(l.nominal, 6),
            num(l.identified, 6),
            num(l.identified - l.nominal, 6),
            sci(l.std)
        );
    }
    h.push_str("</table></div><h2>Correlations</h2>");
    let names: Vec<String> = r.parameters.iter().map(|l| l.name.clone()).collect();
    figure(
        h,
        fit_figures::correlations(&names, &r.correlation_matrix),
        "Correlation ρ of every pair of identified parameters (red +1, white 0, blue −1).",
        "No correlation matrix in this report (written by an older trical).",
    );
    if r.correlations.is_empty() {
        h.push_str("<p>No pair is correlated beyond |ρ| = 0.95.</p>");
    } else {
        h.push_str("<p>Strongly correlated pairs:</p><ul>");
        for c in &r.correlations {
            let _ = write!(
                h,
                "<li>{} ~ {} (ρ = {})</li>",
                esc(&c.a),
                esc(&c.b),
                if c.r.is_finite() {
                    format!("{:+.3}", c.r)
                } else {
                    "—".into()
                }
            );
        }
        h.push_str("</ul>");
    }
}
