//! `report.html`: a self-contained page (inline CSS and SVG, no scripts, no network) that
//! reads at a glance — the before/after table, the error histogram (thesis Figure 5.4),
//! the parameter table, residuals per ball and the observability of the poses.

use std::fmt::Write as _;

use trical_core::validate::ErrorStats;
use trical_io::report::Report;

/// What the page shows.
#[derive(Debug)]
pub struct Page<'a> {
    /// Title line.
    pub title: String,
    /// Lines of context (truth, seed, counts).
    pub context: Vec<String>,
    /// (label, stats) rows of the accuracy table.
    pub rows: Vec<(String, ErrorStats)>,
    /// Position errors of the nominal model on the validation poses, mm.
    pub nominal_errors: &'a [f64],
    /// Position errors of the calibrated model, mm.
    pub calibrated_errors: &'a [f64],
    /// The identification report.
    pub report: &'a Report,
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// An SVG histogram of two error sets on shared bins.
fn histogram(a: &[f64], b: &[f64], label_a: &str, label_b: &str) -> String {
    let max = a.iter().chain(b).copied().fold(0.0f64, f64::max).max(1e-6);
    let bins = 40usize;
    let width = max / bins as f64;
    let count = |v: &[f64]| {
        let mut c = vec![0usize; bins];
        for x in v {
            let k = ((x / width) as usize).min(bins - 1);
            c[k] += 1;
        }
        c
    };
    let (ca, cb) = (count(a), count(b));
    let top = ca.iter().chain(&cb).copied().max().unwrap_or(1).max(1) as f64;
    let (w, h, left, bottom) = (720.0, 260.0, 50.0, 40.0);
    let bw = (w - left - 10.0) / bins as f64;
    let mut s = format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" role="img">"#
    );
    let y = |c: usize| (h - bottom) - (c as f64 / top) * (h - bottom - 20.0);
    for (k, (na, nb)) in ca.iter().zip(&cb).enumerate() {
        let x = left + k as f64 * bw;
        let _ = write!(
            s,
            r##"<rect x="{x:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="#d9534f" fill-opacity="0.55"/>"##,
            y(*na),
            bw * 0.95,
            (h - bottom) - y(*na)
        );
        let _ = write!(
            s,
            r##"<rect x="{x:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="#2a7ab0" fill-opacity="0.75"/>"##,
            y(*nb),
            bw * 0.95,
            (h - bottom) - y(*nb)
        );
    }
    let _ = write!(
        s,
        r##"<line x1="{left}" y1="{0}" x2="{1}" y2="{0}" stroke="#333"/>"##,
        h - bottom,
        w - 10.0
    );
    for t in 0..=4 {
        let v = max * t as f64 / 4.0;
        let x = left + (w - left - 10.0) * t as f64 / 4.0;
        let _ = write!(
            s,
            r##"<text x="{x:.1}" y="{:.1}" font-size="12" text-anchor="middle">{v:.2}</text>"##,
            h - bottom + 16.0
        );
    }
    let _ = write!(
        s,
        r##"<text x="{:.1}" y="{:.1}" font-size="12" text-anchor="middle">position error (mm)</text>"##,
        left + (w - left) / 2.0,
        h - 6.0
    );
    let _ = write!(
        s,
        r##"<rect x="{0}" y="8" width="12" height="12" fill="#d9534f" fill-opacity="0.55"/><text x="{1}" y="18" font-size="12">{label_a}</text>"##,
        w - 230.0,
        w - 214.0
    );
    let _ = write!(
        s,
        r##"<rect x="{0}" y="26" width="12" height="12" fill="#2a7ab0" fill-opacity="0.75"/><text x="{1}" y="36" font-size="12">{label_b}</text>"##,
        w - 230.0,
        w - 214.0
    );
    let _ = write!(
        s,
        r##"<text x="12" y="{:.1}" font-size="12" transform="rotate(-90 12 {:.1})">poses</text>"##,
        (h - bottom) / 2.0,
        (h - bottom) / 2.0
    );
    s.push_str("</svg>");
    s
}

/// The page as HTML.
pub fn render(p: &Page<'_>) -> String {
    let mut h = String::new();
    let _ = write!(
        h,
        r#"<!doctype html><html lang="en"><head><meta charset="utf-8"><title>{}</title><style>
body{{font-family:system-ui,sans-serif;max-width:60rem;margin:2rem auto;padding:0 1rem;color:#222}}
table{{border-collapse:collapse;margin:0.5rem 0 1.5rem}}td,th{{border:1px solid #ccc;padding:0.25rem 0.6rem;text-align:right}}
th:first-child,td:first-child{{text-align:left}}h1{{font-size:1.5rem}}h2{{font-size:1.15rem;margin-top:2rem}}.muted{{color:#666}}
</style></head><body><h1>{}</h1>"#,
        esc(&p.title),
        esc(&p.title)
    );
    for c in &p.context {
        let _ = write!(h, r#"<p class="muted">{}</p>"#, esc(c));
    }
    h.push_str("<h2>Position errors on the validation poses (mm)</h2><table><tr><th></th><th>mean</th><th>max</th><th>std</th><th>rms</th><th>n</th></tr>");
    for (label, s) in &p.rows {
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{:.3}</td><td>{:.3}</td><td>{:.3}</td><td>{:.3}</td><td>{}</td></tr>",
            esc(label),
            s.mean,
            s.max,
            s.std,
            s.rms,
            s.n
        );
    }
    h.push_str("</table>");
    h.push_str(&histogram(
        p.nominal_errors,
        p.calibrated_errors,
        "nominal model",
        "calibrated model",
    ));
    let r = p.report;
    let _ = write!(
        h,
        "<h2>Identification</h2><p>{} parameters from {} ball and {} point measurements; {} after {} iterations; residual RMS {:.4} mm, max {:.4} mm; σ factor {:.3}.</p>",
        r.parameters.len(),
        r.n_ball,
        r.n_point,
        if r.converged {
            "converged"
        } else {
            "not converged"
        },
        r.iterations,
        r.residual_mm.rms,
        r.residual_mm.max,
        r.sigma_factor
    );
    let o = &r.observability;
    let _ = write!(
        h,
        "<p>Observability of the poses (column-scaled Jacobian): O1 {:.4}, O2 {:.3e}, O3 {:.3e}, O4 {:.3e}, O5 {:.3e}.</p>",
        o.O1, o.O2, o.O3, o.O4, o.O5
    );
    h.push_str("<table><tr><th>parameter</th><th>unit</th><th>nominal</th><th>identified</th><th>std</th></tr>");
    for l in &r.parameters {
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{:.6}</td><td>{:.6}</td><td>{:.2e}</td></tr>",
            esc(&l.name),
            esc(&l.unit),
            l.nominal,
            l.identified,
            l.std
        );
    }
    h.push_str("</table><h2>Residuals per ball (mm)</h2><table><tr><th>ball</th><th>n</th><th>rms</th><th>max</th></tr>");
    for g in &r.residuals_per_group {
        let b = g.ball.map_or("points".to_string(), |b| b.to_string());
        let _ = write!(
            h,
            "<tr><td>{b}</td><td>{}</td><td>{:.4}</td><td>{:.4}</td></tr>",
            g.n, g.rms, g.max
        );
    }
    h.push_str("</table>");
    if !r.correlations.is_empty() {
        h.push_str("<h2>Strongly correlated parameters</h2><ul>");
        for c in &r.correlations {
            let _ = write!(
                h,
                "<li>{} ~ {} (r = {:+.3})</li>",
                esc(&c.a),
                esc(&c.b),
                c.r
            );
        }
        h.push_str("</ul>");
    }
    h.push_str(r#"<p class="muted">Written by trical. The method: C. Icli, "New Method and Portable Measurement Device for the Calibration of Industrial Robots", ÉTS Montréal, 2020.</p></body></html>"#);
    h
}
