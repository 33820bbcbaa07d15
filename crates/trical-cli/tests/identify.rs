//! `trical simulate` + `trical identify` end to end, and their refusals.

use crate::common;

use common::s;
use common::{data, identify_balls, trical};

use std::path::Path;

/// Table 5.1's identified values from the cleaned thesis tables, by parameter name.
fn table_5_1(name: &str) -> f64 {
    let text = std::fs::read_to_string(data("reference/thesis-tables.toml")).unwrap();
    let t: toml::Table = toml::from_str(&text).unwrap();
    let arr = |sec: &str, key: &str, i: usize| t[sec][key][i].as_float().unwrap();
    let (head, idx) = name.split_at(
        name.find(|c: char| c.is_ascii_digit())
            .unwrap_or(name.len()),
    );
    match (head, idx.parse::<usize>().ok()) {
        ("alpha", Some(i)) => arr("identified_mdh", "alpha_deg", i),
        ("a", Some(i)) => arr("identified_mdh", "a_mm", i),
        ("beta", Some(i)) => arr("identified_mdh", "beta_deg", i),
        ("d", Some(i)) => arr("identified_mdh", "d_mm", i - 1),
        ("theta", Some(i)) => arr("identified_mdh", "theta_offset_deg", i - 1),
        ("c", Some(i)) => arr("identified_mdh", "compliance_deg_per_nm", i - 1),
        _ => {
            let k = [
                "base_x",
                "base_y",
                "base_z",
                "base_alpha",
                "base_beta",
                "base_gamma",
            ]
            .iter()
            .position(|n| *n == name)
            .unwrap();
            if k < 3 {
                arr("identified_base", "xyz_mm", k)
            } else {
                arr("identified_base", "zyx_deg", k - 3)
            }
        }
    }
}

#[test]
fn simulated_measurements_identify_to_table_5_1_and_the_output_loads_again() {
    let dir = tempfile::tempdir().unwrap();
    let m = dir.path().join("m.csv");
    let cal = dir.path().join("cal.toml");
    let rep = dir.path().join("report.json");
    let truth = data("robots/kr6-r700-sixx-thesis.toml");
    let art = data("artifacts/thesis-4ball.toml");
    let (code, _, err) = trical(&[
        "simulate",
        "balls",
        "--truth",
        s(&truth),
        "--artifact",
        s(&art),
        "--per-ball",
        "20",
        "--seed",
        "11",
        "--noise-free",
        "--out",
        s(&m),
    ]);
    assert_eq!(code, 0, "{err}");
    let (code, out, err) = identify_balls(&m, &cal, &["--report", s(&rep), "--json"]);
    assert_eq!(code, 0, "{err}");
    let report: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(
        report,
        serde_json::from_str::<serde_json::Value>(&std::fs::read_to_string(&rep).unwrap()).unwrap()
    );
    assert_eq!(report["converged"], true);
    assert!(report["residual_mm"]["rms"].as_f64().unwrap() < 1e-8);
    for k in ["O1", "O2", "O3", "O4", "O5"] {
        assert!(report["observability"][k].as_f64().unwrap() > 0.0);
    }
    let params = report["parameters"].as_array().unwrap();
    assert_eq!(params.len(), 31);
    for p in params {
        let name = p["name"].as_str().unwrap();
        let got = p["identified"].as_f64().unwrap();
        assert!((got - table_5_1(name)).abs() < 1e-6, "{name}: {got}");
        assert!(p["std"].as_f64().unwrap() >= 0.0);
        assert!(["mm", "deg", "deg/Nm"].contains(&p["unit"].as_str().unwrap()));
    }
    // The calibrated file is a model like any other: FK runs on it.
    let (code, _, err) = trical(&["fk", "--robot", s(&cal), "--q", "0,-90,90,0,30,0", "--json"]);
    assert_eq!(code, 0, "{err}");
    // `--robust` (Huber weights, K = 3 by default) on the same clean data: Table 5.1 again;
    // a threshold that is not a finite positive number is refused by name.
    let (code, out, err) = identify_balls(&m, &cal, &["--robust", "--json"]);
    assert_eq!(code, 0, "{err}");
    let robust: serde_json::Value = serde_json::from_str(&out).unwrap();
    for p in robust["parameters"].as_array().unwrap() {
        let name = p["name"].as_str().unwrap();
        let got = p["identified"].as_f64().unwrap();
        assert!((got - table_5_1(name)).abs() < 1e-6, "robust {name}: {got}");
    }
    let (code, _, err) = identify_balls(&m, &dir.path().join("no.toml"), &["--robust", "0"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("robust"), "{err}");
    assert!(!dir.path().join("no.toml").exists());
    // `--prior-mm` (regularisation toward nominal): exact data outweigh any prior (it is
    // weighed against the residuals' own scatter), so Table 5.1 again, each parameter
    // with its bias; a σ that is not a positive length is refused by name.
    let (code, out, err) = identify_balls(&m, &cal, &["--prior-mm", "0.5", "--json"]);
    assert_eq!(code, 0, "{err}");
    let reg: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(reg["prior_mm"].as_f64(), Some(0.5), "{out}");
    for p in reg["parameters"].as_array().unwrap() {
        let name = p["name"].as_str().unwrap();
        let got = p["identified"].as_f64().unwrap();
        assert!((got - table_5_1(name)).abs() < 1e-6, "prior {name}: {got}");
        assert!(p["bias"].as_f64().unwrap().abs() < 1e-6, "{name}: {p}");
    }
    assert!(robust.get("prior_mm").is_none() && robust["parameters"][0].get("bias").is_none());
    let (code, _, err) = identify_balls(&m, &dir.path().join("no.toml"), &["--prior-mm=-1"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("prior_mm"), "{err}");
    assert!(!dir.path().join("no.toml").exists());
}

#[test]
fn tracker_points_alone_work_too() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("p.csv");
    let cal = dir.path().join("cal.toml");
    let truth = data("robots/kr6-r700-sixx-thesis.toml");
    let (code, _, err) = trical(&[
        "simulate",
        "points",
        "--truth",
        s(&truth),
        "--n",
        "80",
        "--out",
        s(&p),
    ]);
    assert_eq!(code, 0, "{err}");
    let nominal = data("robots/kr6-r700-sixx.toml");
    let (code, out, err) = trical(&[
        "identify",
        "--robot",
        s(&nominal),
        "--points",
        s(&p),
        "--out",
        s(&cal),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("converged"), "{out}");
}

#[test]
fn bad_input_is_refused_with_file_and_line_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let m = dir.path().join("m.csv");
    let cal = dir.path().join("cal.toml");
    let nominal = data("robots/kr6-r700-sixx.toml");
    std::fs::write(
        &m,
        "ball,q1,q2,q3,q4,q5,q6,rx,ry,rz\n1,0,-90,90,0,30,0,0,0,0\n2,0,-90,NaN,0,30,0,0,0,0\n",
    )
    .unwrap();
    let (code, _, err) = identify_balls(&m, &cal, &[]);
    assert_eq!(code, 1);
    assert!(err.contains("m.csv") && err.contains("line 3"), "{err}");
    assert!(!cal.exists());
    // Unknown ball.
    std::fs::write(
        &m,
        "ball,q1,q2,q3,q4,q5,q6,rx,ry,rz\n7,0,-90,90,0,30,0,0,0,0\n",
    )
    .unwrap();
    let (code, _, err) = identify_balls(&m, &cal, &[]);
    assert_eq!(code, 1);
    assert!(err.contains("unknown ball 7"), "{err}");
    // Too few measurements.
    std::fs::write(
        &m,
        "ball,q1,q2,q3,q4,q5,q6,rx,ry,rz\n1,0,-90,90,0,30,0,0,0,0\n",
    )
    .unwrap();
    let (code, _, err) = identify_balls(&m, &cal, &[]);
    assert_eq!(code, 1);
    assert!(err.contains("too few measurements"), "{err}");
    assert!(!cal.exists());
    // No measurements at all.
    let (code, _, err) = trical(&["identify", "--robot", s(&nominal), "--out", s(&cal)]);
    assert_eq!(code, 1);
    assert!(err.contains("nothing to identify"), "{err}");
}

#[test]
fn an_unobservable_parameter_is_named_unless_truncation_is_asked_for() {
    let dir = tempfile::tempdir().unwrap();
    // TCP and payload on the axis of joint 6.
    let on_axis = |src: &str, dst: &Path| {
        let t = std::fs::read_to_string(data(src))
            .unwrap()
            .replace(
                "xyz_mm = [30.0, 0.0, -120.0]",
                "xyz_mm = [0.0, 0.0, -120.0]",
            )
            .replace("com_mm = [20.0, 0.0, -70.0]", "com_mm = [0.0, 0.0, -70.0]");
        std::fs::write(dst, t).unwrap();
    };
    let truth = dir.path().join("truth.toml");
    let nominal = dir.path().join("nominal.toml");
    on_axis("robots/kr6-r700-sixx-thesis.toml", &truth);
    on_axis("robots/kr6-r700-sixx.toml", &nominal);
    let art = data("artifacts/thesis-4ball.toml");
    let m = dir.path().join("m.csv");
    let cal = dir.path().join("cal.toml");
    let (code, _, err) = trical(&[
        "simulate",
        "balls",
        "--truth",
        s(&truth),
        "--artifact",
        s(&art),
        "--noise-free",
        "--out",
        s(&m),
    ]);
    assert_eq!(code, 0, "{err}");
    let args = [
        "identify",
        "--robot",
        s(&nominal),
        "--artifact",
        s(&art),
        "--measurements",
        s(&m),
        "--out",
        s(&cal),
    ];
    let (code, _, err) = trical(&args);
    assert_eq!(code, 1);
    assert!(
        err.contains("rank-deficient") && err.contains("theta6"),
        "{err}"
    );
    let mut t = args.to_vec();
    t.push("--truncate");
    let (code, out, err) = trical(&t);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("TRUNCATED SVD") && out.contains("theta6"),
        "{out}"
    );
    // No prediction over a truncated solution: said, not invented.
    assert!(
        out.contains("predicted accuracy: not available (the data leave theta6"),
        "{out}"
    );
}

#[test]
fn one_ball_and_eleven_poses_are_refused_naming_the_base_unless_truncated() {
    let dir = tempfile::tempdir().unwrap();
    // The thesis artifact with ball 3 only.
    let text = std::fs::read_to_string(data("artifacts/thesis-4ball.toml")).unwrap();
    let blocks: Vec<&str> = text.split("[[balls]]").collect();
    let one = format!("{}[[balls]]{}", blocks[0], blocks[3]);
    assert!(one.contains("id = 3") && !one.contains("id = 1"), "{one}");
    let art = dir.path().join("one-ball.toml");
    std::fs::write(&art, one).unwrap();
    let m = dir.path().join("m.csv");
    let cal = dir.path().join("cal.toml");
    let truth = data("robots/kr6-r700-sixx-thesis.toml");
    let (code, _, err) = trical(&[
        "simulate",
        "balls",
        "--truth",
        s(&truth),
        "--artifact",
        s(&art),
        "--per-ball",
        "11",
        "--seed",
        "3",
        "--out",
        s(&m),
    ]);
    assert_eq!(code, 0, "{err}");
    let nominal = data("robots/kr6-r700-sixx.toml");
    let args = [
        "identify",
        "--robot",
        s(&nominal),
        "--artifact",
        s(&art),
        "--measurements",
        s(&m),
        "--out",
        s(&cal),
    ];
    // One ball cannot tell the base's position from the arm's lengths (σ of tens of mm,
    // crates/trical-core/tests/identify.rs computes it by finite differences).
    let (code, _, err) = trical(&args);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("rank-deficient") && err.contains("base_y"),
        "{err}"
    );
    assert!(!cal.exists());
    let mut t = args.to_vec();
    t.push("--truncate");
    let (code, out, err) = trical(&t);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("TRUNCATED SVD") && out.contains("base_y"),
        "{out}"
    );
}

#[test]
fn options_are_judged_by_core_with_their_names() {
    let dir = tempfile::tempdir().unwrap();
    let m = dir.path().join("m.csv");
    let cal = dir.path().join("cal.toml");
    let truth = data("robots/kr6-r700-sixx-thesis.toml");
    let art = data("artifacts/thesis-4ball.toml");
    let (code, _, err) = trical(&[
        "simulate",
        "balls",
        "--truth",
        s(&truth),
        "--artifact",
        s(&art),
        "--noise-free",
        "--out",
        s(&m),
    ]);
    assert_eq!(code, 0, "{err}");
    for (extra, words) in [
        (&["--max-iterations", "0"][..], "max_iterations"),
        (
            &["--parameters", "a2,d4,a2"][..],
            "parameter `a2` listed twice",
        ),
        (&["--rank-tolerance", "2"][..], "rank_tolerance"),
        (&["--max-std-mm", "0"][..], "max_std_mm"),
        (
            &["--sigma-ball-mm=-1"][..],
            "sigma of the ball measurements",
        ),
        (&["--fail-above", "inf"][..], "residual bound"),
    ] {
        let (code, _, err) = identify_balls(&m, &cal, extra);
        assert_eq!(code, 1, "{extra:?}: {err}");
        assert!(err.contains(words), "{extra:?}: {err}");
        // Said once: the pipeline's error does not repeat core's message.
        assert_eq!(err.matches(words).count(), 1, "{extra:?}: {err}");
        assert!(!cal.exists(), "{extra:?}");
    }
}

/// A measurement whose joints the robot cannot take (q1 = 176°, 6° past the KR6's
/// ±170° in data/robots/kr6-r700-sixx.toml, beyond the 5° margin) is refused with its
/// file, line and joint; one 1° past the limit (inside the margin: a robot may be
/// mastered a little off) is accepted.
#[test]
fn joints_beyond_the_limits_are_refused_with_file_line_and_joint() {
    let dir = tempfile::tempdir().unwrap();
    let m = dir.path().join("m.csv");
    let cal = dir.path().join("cal.toml");
    common::simulate_balls(&m, 20, 4);
    let text = std::fs::read_to_string(&m).unwrap();
    let with_q1 = |v: &str| -> String {
        let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
        let mut f: Vec<String> = lines[2].split(',').map(str::to_string).collect();
        f[1] = v.into();
        lines[2] = f.join(",");
        lines.join("\n") + "\n"
    };
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, with_q1("176.0")).unwrap();
    let (code, _, err) = identify_balls(&bad, &cal, &[]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("bad.csv") && err.contains("line 3") && err.contains("q1"),
        "{err}"
    );
    assert!(!cal.exists());
    // 1° past the limit (inside the margin) is read; on this data (one measurement 1° off,
    // 12 mm at the ball) the iterations run out, and a model that did not converge is no
    // calibration: exit 1, nothing written.
    std::fs::write(&bad, with_q1("171.0")).unwrap();
    let (code, _, err) = identify_balls(&bad, &cal, &[]);
    assert!(!err.contains("joint limits"), "{err}");
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("did not converge"), "{err}");
    assert!(!cal.exists());
}

// --- the predicted accuracy ---------------------------------------------------------------

/// 80 simulated ball measurements with the default noise (seed 12) in `dir`.
fn noisy_measurements(dir: &Path) -> std::path::PathBuf {
    let m = dir.join("m.csv");
    let (code, _, err) = trical(&[
        "simulate",
        "balls",
        "--truth",
        s(&data("robots/kr6-r700-sixx-thesis.toml")),
        "--artifact",
        s(&data("artifacts/thesis-4ball.toml")),
        "--per-ball",
        "20",
        "--seed",
        "12",
        "--out",
        s(&m),
    ]);
    assert_eq!(code, 0, "{err}");
    m
}

#[test]
fn identify_predicts_the_accuracy_from_its_residuals() {
    let dir = tempfile::tempdir().unwrap();
    let m = noisy_measurements(dir.path());
    let cal = dir.path().join("cal.toml");
    let rep = dir.path().join("report.json");
    let (code, out, err) = identify_balls(&m, &cal, &["--report", s(&rep), "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    // The report file is the --json output, prediction included.
    assert_eq!(
        v,
        serde_json::from_str::<serde_json::Value>(&std::fs::read_to_string(&rep).unwrap()).unwrap()
    );
    let p = &v["prediction"];
    let n = v["n_ball"].as_f64().unwrap();
    let params = v["parameters"].as_array().unwrap().len() as f64;
    // σ is the residual RMS per coordinate made unbiased: from the report's own RMS of
    // the residual norms, rms·√(n / (3n − m)), all of it counted as unmodelled.
    let rms = v["residual_mm"]["rms"].as_f64().unwrap();
    let sigma = rms * (n / (3.0 * n - params)).sqrt();
    let got = p["sigma_unmodelled_mm"].as_f64().unwrap();
    assert!((got / sigma - 1.0).abs() < 1e-9, "{got} vs {sigma}");
    assert_eq!(p["sigma_measurement_mm"].as_f64().unwrap(), 0.0);
    assert_eq!(p["n_validation"].as_f64().unwrap(), n);
    assert_eq!(p["pool"], "the identification poses");
    // The floor alone puts E|e| at σ·2√2/√π (the mean of χ₃) and E|e|² at 3σ²; the
    // parameters' uncertainty only adds to it.
    let mean = p["mean_mm"].as_f64().unwrap();
    assert!(mean >= 0.98 * sigma * 1.5958, "{mean} vs σ {sigma}");
    assert!(p["predicted_rms_mm"].as_f64().unwrap() >= 3f64.sqrt() * sigma);
    let band = &p["band"];
    assert!(band["mean_lo"].as_f64().unwrap() <= mean && mean <= band["mean_hi"].as_f64().unwrap());
    assert_eq!(p["parameter_std"].as_array().unwrap().len() as f64, params);
    assert!(
        p["method"]
            .as_str()
            .unwrap()
            .contains("mm from the achieved residuals"),
        "{p}"
    );
    // The text says it in one line, with the band.
    let (code, out, err) = identify_balls(&m, &cal, &[]);
    assert_eq!(code, 0, "{err}");
    let line = out
        .lines()
        .find(|l| l.starts_with("predicted accuracy on 80 poses (the identification poses): mean "))
        .unwrap_or_else(|| panic!("{out}"));
    assert!(
        line.contains("(5–95 %: ") && line.contains(", max "),
        "{line}"
    );
    assert!(
        out.contains("  how: linearised covariance propagation: σ per coordinate"),
        "{out}"
    );
}

#[test]
fn a_validation_file_is_the_pool_and_a_bad_one_is_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let m = noisy_measurements(dir.path());
    let cal = dir.path().join("cal.toml");
    let val = dir.path().join("val.csv");
    std::fs::write(
        &val,
        "q1,q2,q3,q4,q5,q6\n0,-90,90,0,30,0\n10,-80,80,20,40,30\n-20,-100,100,-30,50,-60\n",
    )
    .unwrap();
    let (code, out, err) = identify_balls(&m, &cal, &["--validation", s(&val), "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["prediction"]["n_validation"], 3);
    assert!(
        v["prediction"]["pool"]
            .as_str()
            .unwrap()
            .ends_with("val.csv")
    );
    // A joint that is not a number: the file and the line, nothing written.
    std::fs::remove_file(&cal).unwrap();
    std::fs::write(&val, "q1,q2,q3,q4,q5,q6\n0,-90,90,0,30,0\n0,-90,x,0,30,0\n").unwrap();
    let (code, _, err) = identify_balls(&m, &cal, &["--validation", s(&val)]);
    assert_eq!(code, 1);
    assert!(err.contains("val.csv") && err.contains("line 3"), "{err}");
    assert!(!cal.exists());
    // A file without joint sets.
    std::fs::write(&val, "q1,q2,q3,q4,q5,q6\n").unwrap();
    let (code, _, err) = identify_balls(&m, &cal, &["--validation", s(&val)]);
    assert_eq!(code, 1);
    assert!(err.contains("no joint set"), "{err}");
    assert!(!cal.exists());
}
