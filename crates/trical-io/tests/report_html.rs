//! report.html from io's renderer: the figures the content calls for, self-contained (no
//! URL, no script), every shown text escaped, every table number present, and pages for
//! empty or NaN data that say so instead of failing. The browser checks the layout
//! (tests/python/test_report_html.py).

use trical_core::Observability;
use trical_core::validate::{ErrorStats, stats};
use trical_io::report::{
    Correlation, GroupResiduals, MeasurementResidual, ParameterLine, PredictedAccuracy,
    PredictedBand, Report, ResidualStats,
};
use trical_io::report_html::{ReportPage, ValidationSet, render};

fn line(name: &str, unit: &str, nominal: f64, identified: f64, std: f64) -> ParameterLine {
    ParameterLine {
        name: name.into(),
        unit: unit.into(),
        nominal,
        identified,
        std,
        bias: None,
    }
}

fn report(parameters: Vec<ParameterLine>) -> Report {
    let m = parameters.len();
    let rho: Vec<Vec<f64>> = (0..m)
        .map(|a| (0..m).map(|b| if a == b { 1.0 } else { 0.3 }).collect())
        .collect();
    Report {
        iterations: 4,
        converged: true,
        residual_mm: ResidualStats {
            rms: 0.0123,
            max: 0.0456,
        },
        observability: Observability {
            O1: 0.47,
            O2: 0.02,
            O3: 0.49,
            O4: 0.01,
            O5: 0.07,
        },
        parameters,
        sigma_factor: 0.98,
        n_ball: 6,
        n_point: 0,
        truncated: vec![],
        correlations: vec![Correlation {
            a: "a5".into(),
            b: "theta5".into(),
            r: 0.993,
        }],
        residuals_per_group: vec![
            GroupResiduals {
                ball: Some(1),
                n: 3,
                rms: 0.01,
                max: 0.02,
            },
            GroupResiduals {
                ball: Some(2),
                n: 3,
                rms: 0.012,
                max: 0.03,
            },
        ],
        residuals_per_measurement: (0..6)
            .map(|k| MeasurementResidual {
                ball: Some(1 + k / 3),
                mm: 0.005 * f64::from(k + 1),
            })
            .collect(),
        correlation_matrix: rho,
        singular_values: vec![1.0],
        harmonics: None,
        prior_mm: None,
    }
}

fn prediction() -> PredictedAccuracy {
    PredictedAccuracy {
        mean_mm: 0.0166,
        max_mm: 0.0355,
        band: PredictedBand {
            mean_lo: 0.0152,
            mean_hi: 0.0181,
            max_lo: 0.0301,
            max_hi: 0.043,
        },
        n_validation: 80,
        pool: "the identification poses".into(),
    }
}

fn count(h: &str, what: &str) -> usize {
    h.matches(what).count()
}

#[test]
fn a_full_page_has_every_figure_and_no_url_or_script() {
    let nominal: Vec<f64> = (0..200).map(|k| 1.0 + f64::from(k % 50) * 0.1).collect();
    let calibrated: Vec<f64> = (0..200).map(|k| 0.01 + f64::from(k % 37) * 0.001).collect();
    let positions: Vec<[f64; 3]> = (0..200)
        .map(|k| {
            let t = f64::from(k) * 0.1;
            [500.0 * t.cos(), 500.0 * t.sin(), 300.0 + f64::from(k)]
        })
        .collect();
    let r = report(vec![
        line("a2", "mm", 315.0, 315.157, 0.0035),
        line("d4", "mm", -365.0, -365.34, 0.0062),
        line("theta3", "deg", -90.0, -89.9556, 0.00158),
        line("c2", "deg/Nm", 0.0, 0.002977, 7.41e-6),
    ]);
    let (s_nom, s_cal) = (stats(&nominal), stats(&calibrated));
    let page = ReportPage {
        title: "report".into(),
        context: vec![],
        validation: Some(ValidationSet {
            rows: vec![("nominal".into(), s_nom), ("calibrated".into(), s_cal)],
            nominal_mm: &nominal,
            calibrated_mm: &calibrated,
            positions_mm: &positions,
        }),
        identification: Some(&r),
        prediction: Some(prediction()),
    };
    let h = render(&page);
    // 2 histograms + 2 workspace views + prediction + residuals + 3 units + correlations.
    assert_eq!(count(&h, "<figure"), 10, "{h}");
    assert_eq!(count(&h, "<svg"), 10);
    assert_eq!(count(&h, "</svg>"), 10);
    assert!(h.contains(r#"<meta name="viewport""#) && h.contains("@media print"));
    assert!(h.contains("viewBox=") && h.contains("width:100%"));
    assert!(!h.contains("http"), "a URL in the page");
    assert!(!h.contains("<script") && !h.contains("<img") && !h.contains("<link"));
    assert!(!h.contains("NaN") && !h.contains("inf"));
    // The table's numbers, as formatted independently here.
    for s in [&s_nom, &s_cal] {
        for x in [s.mean, s.max, s.std, s.rms] {
            assert!(h.contains(&format!("<td>{x:.3}</td>")), "{x}");
        }
    }
    for l in &r.parameters {
        assert!(h.contains(&format!("<td>{:.6}</td>", l.identified)));
        assert!(h.contains(&format!("<td>{:.2e}</td>", l.std)));
    }
    assert!(h.contains("mean 0.0166 mm (5–95 %: 0.0152–0.0181)"));
    assert!(h.contains(&format!(
        "mean {:.4} mm, max {:.4} mm",
        s_cal.mean, s_cal.max
    )));
    // Axis titles are text the browser lays out.
    for label in [
        "position error (mm)",
        "x (mm)",
        "z (mm)",
        "residual (mm)",
        "ball 2",
    ] {
        assert!(h.contains(label), "{label}");
    }
}

#[test]
fn shown_text_is_escaped() {
    let r = report(vec![line("<b>&x", "mm", 0.0, 1.0, 0.1)]);
    let page = ReportPage {
        title: "robot \"<i>\" & co".into(),
        context: vec!["file <a.csv>".into()],
        validation: None,
        identification: Some(&r),
        prediction: None,
    };
    let h = render(&page);
    assert!(h.contains("robot &quot;&lt;i&gt;&quot; &amp; co"));
    assert!(h.contains("file &lt;a.csv&gt;"));
    assert!(h.contains("&lt;b&gt;&amp;x"));
    assert!(!h.contains("<b>") && !h.contains("<i>") && !h.contains("<a.csv>"));
}

#[test]
fn empty_and_nan_data_give_a_page_that_says_so() {
    let nan = ErrorStats {
        n: 0,
        mean: f64::NAN,
        max: f64::NAN,
        std: f64::NAN,
        rms: f64::NAN,
    };
    let mut r = report(vec![]);
    r.residuals_per_group.clear();
    r.residuals_per_measurement.clear();
    r.correlations.clear();
    r.residual_mm.rms = f64::NAN;
    let mut p = prediction();
    p.mean_mm = f64::NAN;
    let page = ReportPage {
        title: "empty".into(),
        context: vec![],
        validation: Some(ValidationSet {
            rows: vec![("nominal".into(), nan), ("calibrated".into(), nan)],
            nominal_mm: &[],
            calibrated_mm: &[f64::NAN],
            positions_mm: &[],
        }),
        identification: Some(&r),
        prediction: Some(p),
    };
    let h = render(&page);
    assert!(h.contains("No position errors of the nominal model to show."));
    assert!(h.contains("No position errors of the calibrated model to show."));
    assert!(h.contains("No positions of the validation points"));
    assert!(h.contains("No residuals in this report."));
    assert!(h.contains("No parameter was identified."));
    assert!(!h.contains("NaN"), "{h}");
    // Only the prediction has something to draw.
    assert_eq!(count(&h, "<figure"), 1);
    let none = render(&ReportPage {
        title: "nothing".into(),
        context: vec![],
        validation: None,
        identification: None,
        prediction: None,
    });
    assert!(none.contains("No validation points") && none.contains("No identification report"));
    assert_eq!(count(&none, "<figure"), 0);
}

#[test]
fn a_report_file_reads_back_with_its_prediction_and_bad_ones_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let r = report(vec![line("a2", "mm", 315.0, 315.1, 0.01)]);
    let mut v: serde_json::Value = serde_json::from_str(&r.to_json()).unwrap();
    v["prediction"] = serde_json::to_value(prediction()).unwrap();
    let path = dir.path().join("report.json");
    std::fs::write(&path, v.to_string()).unwrap();
    let (back, pred) = trical_io::report::read_report_file(&path).unwrap();
    assert_eq!(back, r);
    assert_eq!(pred, Some(prediction()));
    // An older report (no per-measurement residuals or matrix) still reads.
    let mut old = v.clone();
    let o = old.as_object_mut().unwrap();
    o.remove("residuals_per_measurement");
    o.remove("correlation_matrix");
    o.remove("prediction");
    std::fs::write(&path, old.to_string()).unwrap();
    let (back, pred) = trical_io::report::read_report_file(&path).unwrap();
    assert!(back.correlation_matrix.is_empty() && pred.is_none());
    std::fs::write(&path, "{\"iterations\": 3}").unwrap();
    let e = trical_io::report::read_report_file(&path)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("report.json") && e.contains("not an identification report"),
        "{e}"
    );
}
