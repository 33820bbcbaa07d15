//! `trical identify --batch DIR`: one calibration per robot folder, a summary, and the
//! `--fail-above` verdict; a broken robot never costs the others their results.

use crate::common;

use common::{data, json, s, simulate_balls, simulate_points, trical};

use std::path::{Path, PathBuf};

/// A robot folder with the nominal model and the thesis artifact, nothing measured yet.
fn robot_folder(dir: &Path) {
    std::fs::create_dir_all(dir).unwrap();
    std::fs::copy(data("robots/kr6-r700-sixx.toml"), dir.join("robot.toml")).unwrap();
    std::fs::copy(
        data("artifacts/thesis-4ball.toml"),
        dir.join("artifact.toml"),
    )
    .unwrap();
}

/// A good robot folder: the nominal model and artifact, 10 TriCal poses per ball measured
/// on the thesis truth, and (optionally) validation points.
fn good_robot(dir: &Path, seed: u64, validation: bool) -> PathBuf {
    robot_folder(dir);
    simulate_balls(&dir.join("measurements.csv"), 10, seed);
    if validation {
        simulate_points(&dir.join("validation-points.csv"), 40, seed + 100);
    }
    dir.to_path_buf()
}

/// A robot folder whose measurements have a malformed row 3.
fn malformed_robot(dir: &Path) {
    robot_folder(dir);
    std::fs::write(
        dir.join("measurements.csv"),
        "ball,q1,q2,q3,q4,q5,q6,rx,ry,rz\n1,0,-90,90,0,30,0,0,0,0\n2,0,-90,NaN,0,30,0,0,0,0\n",
    )
    .unwrap();
}

fn num(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

fn batch(input: &Path, out: &Path, extra: &[&str]) -> (i32, serde_json::Value, String) {
    let mut args = vec!["identify", "--batch", s(input), "--out", s(out), "--json"];
    args.extend_from_slice(extra);
    let (code, stdout, err) = trical(&args);
    (code, json(&stdout), err)
}

#[test]
fn three_robots_two_good_one_broken() {
    let tmp = tempfile::tempdir().unwrap();
    let input = tmp.path().join("robots");
    let out = tmp.path().join("results");
    good_robot(&input.join("alpha"), 1, false);
    let beta = good_robot(&input.join("beta"), 2, true);
    malformed_robot(&input.join("broken"));

    let (code, summary, err) = batch(&input, &out, &[]);
    assert_eq!(code, 1, "a broken robot is an input error: {err}");
    assert!(
        err.contains("trical: error:") && err.contains("broken"),
        "{err}"
    );
    // The summary on stdout is the one on disk.
    let on_disk = json(&std::fs::read_to_string(out.join("summary.json")).unwrap());
    assert_eq!(summary, on_disk);
    assert_eq!(summary["exit_code"], 1);
    assert_eq!(summary["fail_above_mm"], serde_json::Value::Null);
    let robots = summary["robots"].as_array().unwrap();
    let names: Vec<&str> = robots
        .iter()
        .map(|r| r["robot"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["alpha", "beta", "broken"]);
    assert_eq!(summary["counts"]["ok"], 2);
    assert_eq!(summary["counts"]["failed"], 1);
    assert_eq!(summary["counts"]["above_bound"], 0);

    let broken = &robots[2];
    assert_eq!(broken["status"], "failed");
    assert_eq!(broken["exit_code"], 1);
    let e = broken["error"].as_str().unwrap();
    assert!(
        e.contains("measurements.csv") && e.contains("line 3"),
        "{e}"
    );
    assert!(!out.join("broken/calibrated.toml").exists());

    for r in &robots[..2] {
        let name = r["robot"].as_str().unwrap();
        assert_eq!(r["status"], "ok");
        assert_eq!(r["error"], serde_json::Value::Null);
        // Each robot's report is on disk, and the summary's numbers are the report's.
        let report = json(&std::fs::read_to_string(out.join(name).join("report.json")).unwrap());
        assert_eq!(r["residual_mm"], report["residual_mm"]);
        assert_eq!(r["n_ball"], report["n_ball"]);
        assert_eq!(r["iterations"], report["iterations"]);
        // The calibrated model loads like any other.
        let cal = out.join(name).join("calibrated.toml");
        let (c, _, err) = trical(&["fk", "--robot", s(&cal), "--q", "0,-90,90,0,30,0"]);
        assert_eq!(c, 0, "{err}");
    }
    // alpha has no validation points: judged by its residual RMS.
    assert_eq!(robots[0]["judged_by"], "residual_rms");
    assert_eq!(robots[0]["judged_mm"], robots[0]["residual_mm"]["rms"]);
    assert_eq!(robots[0]["validation"], serde_json::Value::Null);
    // beta is judged by the calibrated model's mean error on its validation points, which
    // `trical validate` computes independently from the files.
    assert_eq!(robots[1]["judged_by"], "validation_mean");
    let (c, v, err) = trical(&[
        "validate",
        "--nominal",
        s(&beta.join("robot.toml")),
        "--calibrated",
        s(&out.join("beta/calibrated.toml")),
        "--points",
        s(&beta.join("validation-points.csv")),
        "--json",
    ]);
    assert_eq!(c, 0, "{err}");
    let v = json(&v);
    let val = &robots[1]["validation"];
    assert_eq!(val["n"], v["n"]);
    for model in ["nominal", "calibrated"] {
        for k in ["mean", "max", "std", "rms"] {
            assert!(
                (num(&val[model][k]) - num(&v[model][k])).abs() < 1e-9,
                "{model} {k}: {val} vs {v}"
            );
        }
    }
    assert_eq!(robots[1]["judged_mm"], val["calibrated"]["mean"]);
    let written = json(&std::fs::read_to_string(out.join("beta/validation.json")).unwrap());
    assert_eq!(&written, val);

    // Without --json the text table is printed, and it is summary.txt.
    let (code, text, _) = trical(&["identify", "--batch", s(&input), "--out", s(&out), "-q"]);
    assert_eq!(code, 1);
    assert_eq!(
        text,
        std::fs::read_to_string(out.join("summary.txt")).unwrap()
    );
    for name in ["alpha", "beta", "broken", "FAILED", "line 3"] {
        assert!(text.contains(name), "{name}: {text}");
    }
}

#[test]
fn fail_above_bounds_come_from_the_summary() {
    let tmp = tempfile::tempdir().unwrap();
    let input = tmp.path().join("robots");
    let out = tmp.path().join("results");
    good_robot(&input.join("a"), 5, false);
    good_robot(&input.join("b"), 6, true);
    let (code, summary, err) = batch(&input, &out, &[]);
    assert_eq!(code, 0, "{err}");
    let judged: Vec<f64> = summary["robots"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| num(&r["judged_mm"]))
        .collect();
    let (lo, hi) = (
        judged.iter().cloned().fold(f64::INFINITY, f64::min),
        judged.iter().cloned().fold(0.0, f64::max),
    );
    assert!(lo > 0.0 && lo <= hi);

    // Above every robot's value: passes.
    let bound = format!("{}", hi * 1.01);
    let (code, summary, err) = batch(&input, &out, &["--fail-above", &bound]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(summary["counts"]["above_bound"], 0);

    // Below the smallest: every robot fails the bound, exit status 2.
    let bound = format!("{}", lo * 0.99);
    let (code, summary, err) = batch(&input, &out, &["--fail-above", &bound]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--fail-above"), "{err}");
    assert_eq!(summary["exit_code"], 2);
    assert_eq!(summary["counts"]["above_bound"], judged.len());
    for r in summary["robots"].as_array().unwrap() {
        assert_eq!(r["status"], "above_bound");
        assert_eq!(r["exit_code"], 2);
        // Still calibrated and written: the bound judges, it does not discard.
        assert!(
            out.join(r["robot"].as_str().unwrap())
                .join("calibrated.toml")
                .exists()
        );
    }

    // Between the two: only the worse robot fails.
    if hi > lo * 1.02 {
        let bound = format!("{}", (lo + hi) / 2.0);
        let (code, summary, _) = batch(&input, &out, &["--fail-above", &bound]);
        assert_eq!(code, 2);
        assert_eq!(summary["counts"]["above_bound"], 1);
    }

    // Precedence: a failed bound (2) wins over a broken folder (1).
    malformed_robot(&input.join("c-broken"));
    let bound = format!("{}", lo * 0.99);
    let (code, summary, _) = batch(&input, &out, &["--fail-above", &bound]);
    assert_eq!(code, 2);
    assert_eq!(summary["counts"]["failed"], 1);
    // …and an OS-level read failure (3) wins over both: a folder where the measurements
    // file should be cannot be read.
    let d = input.join("d-unreadable");
    std::fs::create_dir_all(d.join("measurements.csv")).unwrap();
    std::fs::copy(data("robots/kr6-r700-sixx.toml"), d.join("robot.toml")).unwrap();
    std::fs::copy(data("artifacts/thesis-4ball.toml"), d.join("artifact.toml")).unwrap();
    let (code, summary, _) = batch(&input, &out, &["--fail-above", &bound]);
    assert_eq!(code, 3);
    let last = &summary["robots"][3];
    assert_eq!(last["robot"], "d-unreadable");
    assert_eq!(last["exit_code"], 3);
    // The good robots were still calibrated in that run.
    assert_eq!(summary["counts"]["above_bound"], 2);
}

#[test]
fn a_single_robot_is_judged_by_its_residual_rms() {
    let tmp = tempfile::tempdir().unwrap();
    let r = good_robot(&tmp.path().join("r"), 9, false);
    let cal = tmp.path().join("cal.toml");
    let args = |bound: &str| {
        vec![
            "identify".to_string(),
            "--robot".into(),
            s(&r.join("robot.toml")).into(),
            "--artifact".into(),
            s(&r.join("artifact.toml")).into(),
            "--measurements".into(),
            s(&r.join("measurements.csv")).into(),
            "--out".into(),
            s(&cal).into(),
            "--json".into(),
            "--fail-above".into(),
            bound.into(),
        ]
    };
    let run = |bound: &str| {
        let a = args(bound);
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        trical(&a)
    };
    let (code, out, err) = run("1000");
    assert_eq!(code, 0, "{err}");
    let rms = num(&json(&out)["residual_mm"]["rms"]);
    let (code, _, _) = run(&format!("{}", rms * 1.01));
    assert_eq!(code, 0);
    let (code, _, err) = run(&format!("{}", rms * 0.99));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("residual RMS"), "{err}");
    let (code, _, _) = run("-1");
    assert_eq!(code, 1, "a negative bound is a usage error");
}

#[test]
fn rank_deficient_and_incomplete_folders_are_reported_not_fatal() {
    let tmp = tempfile::tempdir().unwrap();
    let input = tmp.path().join("robots");
    let good = good_robot(&input.join("good"), 3, false);
    // TCP and payload on the axis of joint 6: nothing can determine theta6 / c6.
    let on_axis = input.join("on-axis");
    std::fs::create_dir_all(&on_axis).unwrap();
    let t = std::fs::read_to_string(data("robots/kr6-r700-sixx.toml"))
        .unwrap()
        .replace(
            "xyz_mm = [30.0, 0.0, -120.0]",
            "xyz_mm = [0.0, 0.0, -120.0]",
        )
        .replace("com_mm = [20.0, 0.0, -70.0]", "com_mm = [0.0, 0.0, -70.0]");
    std::fs::write(on_axis.join("robot.toml"), t).unwrap();
    for f in ["artifact.toml", "measurements.csv"] {
        std::fs::copy(good.join(f), on_axis.join(f)).unwrap();
    }
    // No robot.toml at all; and a hidden folder, which is not a robot.
    std::fs::create_dir_all(input.join("empty")).unwrap();
    std::fs::create_dir_all(input.join(".cache")).unwrap();
    // Without --out the results go next to the inputs.
    let (code, stdout, err) = trical(&["identify", "--batch", s(&input), "--json"]);
    assert_eq!(code, 1, "{err}");
    let summary = json(&stdout);
    let robots = summary["robots"].as_array().unwrap();
    let names: Vec<&str> = robots
        .iter()
        .map(|r| r["robot"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["empty", "good", "on-axis"]);
    assert!(
        robots[0]["error"]
            .as_str()
            .unwrap()
            .contains("no robot.toml")
    );
    assert_eq!(robots[1]["status"], "ok");
    assert!(input.join("good/calibrated.toml").exists());
    let e = robots[2]["error"].as_str().unwrap();
    assert!(e.contains("rank-deficient") && e.contains("on-axis"), "{e}");
    assert!(input.join("summary.json").exists() && input.join("summary.txt").exists());
    // A batch folder that does not exist is an input error.
    let (code, _, err) = trical(&["identify", "--batch", s(&tmp.path().join("nope"))]);
    assert_eq!(code, 1, "{err}");
    // Single-robot flags do not mix with --batch.
    let (code, _, _) = trical(&[
        "identify",
        "--batch",
        s(&input),
        "--robot",
        s(&good.join("robot.toml")),
    ]);
    assert_eq!(code, 1);
}
