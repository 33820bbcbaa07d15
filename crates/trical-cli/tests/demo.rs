//! `trical demo --short`: the whole calibration on the simulated cell, as CI runs it.

use crate::common;

use common::trical;

#[test]
fn the_short_demo_calibrates_at_least_four_times_better_than_nominal() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo");
    let (code, stdout, err) = trical(&[
        "demo",
        "--short",
        "--seed",
        "3",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        stdout.contains("nominal model") && stdout.contains("floor"),
        "{stdout}"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("validation.json")).unwrap())
            .unwrap();
    let mean = |k: &str| v[k]["mean"].as_f64().unwrap();
    assert!(mean("calibrated") * 4.0 < mean("nominal"), "{v}");
    // Honest: the unmodelled errors and the tracker set a floor no calibration beats by
    // more than noise.
    assert!(mean("floor") > 0.0);
    assert!(mean("calibrated") > 0.8 * mean("floor"), "{v}");
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("<svg") && html.contains("identified") && html.contains("ball"));
    // io's page with everything the demo knows: 2 histograms, 2 workspace views,
    // residuals, one figure per parameter unit (mm, deg, deg/Nm), the correlations: 9.
    assert_eq!(html.matches("<figure").count(), 9, "{html}");
    assert!(!html.contains("http"));
    for f in [
        "plan.json",
        "measurements.csv",
        "session.mcap",
        "calibrated.toml",
        "report.json",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
    // The calibrated model loads like any other.
    let (code, _, err) = trical(&[
        "fk",
        "--robot",
        out.join("calibrated.toml").to_str().unwrap(),
        "--q",
        "0,-90,90,0,30,0",
    ]);
    assert_eq!(code, 0, "{err}");
}
