//! The `trical` binary: output formats of docs/formats.md and exit codes.

use crate::common;

use common::{data, trical};

use std::path::{Path, PathBuf};

/// The nominal model with base and tool at identity, written to a temporary folder.
fn bare_model(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(data("robots/kr6-r700-sixx.toml")).unwrap();
    let text = text
        .replace(
            "xyz_mm = [-536.32, -21.901, -58.349]",
            "xyz_mm = [0.0, 0.0, 0.0]",
        )
        .replace("xyz_mm = [30.0, 0.0, -120.0]", "xyz_mm = [0.0, 0.0, 0.0]");
    let p = dir.join("bare.toml");
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn fk_json_gives_the_published_flange_positions() {
    let dir = tempfile::tempdir().unwrap();
    let robot = bare_model(dir.path());
    let robot = robot.to_str().unwrap();
    // docs/protocols.md: the flange at (785, 0, 435) at zero, (470, 0, 750) at home.
    for (q, p) in [
        ("0,0,0,0,0,0", [785.0, 0.0, 435.0]),
        ("0,-90,90,0,0,0", [470.0, 0.0, 750.0]),
    ] {
        let (code, out, err) = trical(&["fk", "--robot", robot, "--q", q, "--json"]);
        assert_eq!(code, 0, "{err}");
        let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
        let pose = v["pose"].as_array().unwrap();
        assert_eq!(pose.len(), 4);
        for k in 0..3 {
            let x = pose[k][3].as_f64().unwrap();
            assert!((x - p[k]).abs() < 1e-9, "{q}: {out}");
        }
        assert_eq!(v["q_deg"].as_array().unwrap().len(), 6);
        assert_eq!(v["torques_nm"].as_array().unwrap().len(), 6);
    }
}

#[test]
fn fk_batch_reads_a_joint_csv_and_prints_one_line_per_row() {
    let dir = tempfile::tempdir().unwrap();
    let robot = bare_model(dir.path());
    let csv = dir.path().join("q.csv");
    std::fs::write(
        &csv,
        "q1,q2,q3,q4,q5,q6\n0,0,0,0,0,0\n0,-90,90,0,0,0\n10,-30,40,5,6,7\n",
    )
    .unwrap();
    let (code, out, err) = trical(&[
        "fk",
        "--robot",
        robot.to_str().unwrap(),
        "--joints",
        csv.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(out.lines().count(), 3);
    // A bad row names the file and line; exit status 1.
    std::fs::write(&csv, "q1,q2,q3,q4,q5,q6\n0,0,0,0,0,0\n0,-90,abc,0,0,0\n").unwrap();
    let (code, _, err) = trical(&[
        "fk",
        "--robot",
        robot.to_str().unwrap(),
        "--joints",
        csv.to_str().unwrap(),
    ]);
    assert_eq!(code, 1);
    assert!(err.contains("q.csv") && err.contains("line 3"), "{err}");
}

#[test]
fn ik_lists_solutions_that_fk_maps_back_to_the_target() {
    let robot = data("robots/kr6-r700-sixx-thesis.toml");
    let robot = robot.to_str().unwrap();
    let (code, out, err) = trical(&[
        "ik",
        "--robot",
        robot,
        "--pose",
        "-100,-300,60,20,10,5",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let lines: Vec<serde_json::Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert!(lines.len() >= 2);
    for l in &lines {
        // Feed each solution back through `trical fk` and compare with the target.
        let q: Vec<String> = l["q_deg"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| format!("{:.15}", v.as_f64().unwrap()))
            .collect();
        let (code, out, _) = trical(&["fk", "--robot", robot, "--q", &q.join(","), "--json"]);
        assert_eq!(code, 0);
        let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
        let pose = v["pose"].as_array().unwrap();
        let target = [-100.0, -300.0, 60.0];
        for k in 0..3 {
            assert!((pose[k][3].as_f64().unwrap() - target[k]).abs() < 1e-9);
        }
    }
}

#[test]
fn errors_are_messages_with_exit_status_1() {
    let robot = data("robots/kr6-r700-sixx.toml");
    let robot = robot.to_str().unwrap();
    let (code, _, err) = trical(&["ik", "--robot", robot, "--pose", "5000,0,0,0,0,0"]);
    assert_eq!(code, 1);
    assert!(err.contains("unreachable"), "{err}");
    let (code, _, err) = trical(&["fk", "--robot", "/nonexistent.toml", "--q", "0,0,0,0,0,0"]);
    assert_eq!(code, 1);
    assert!(err.contains("/nonexistent.toml"), "{err}");
    let (code, _, err) = trical(&["fk", "--robot", robot, "--q", "0,0,nan,0,0,0"]);
    assert_eq!(code, 1);
    assert!(err.contains("--q"), "{err}");
    let (code, _, _) = trical(&["fk"]);
    assert_eq!(code, 1, "usage errors exit 1");
    let (code, out, _) = trical(&["--version"]);
    assert_eq!(code, 0);
    assert!(out.contains("trical"));
}

#[test]
fn fk_reads_an_excel_export_like_a_plain_file() {
    let dir = tempfile::tempdir().unwrap();
    let robot = bare_model(dir.path());
    let robot = robot.to_str().unwrap();
    let csv = dir.path().join("excel.csv");
    std::fs::write(
        &csv,
        "\u{feff}# from Excel\r\nq1,q2,q3,q4,q5,q6,notes\r\n\"0\",\"-90\",90,0,0,0,\"home, again\"\r\n",
    )
    .unwrap();
    let (code, out, err) = trical(&[
        "fk",
        "--robot",
        robot,
        "--joints",
        csv.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    // docs/protocols.md: the flange at (470, 0, 750) at home.
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    for (k, want) in [470.0, 0.0, 750.0].iter().enumerate() {
        assert!(
            (v["pose"][k][3].as_f64().unwrap() - want).abs() < 1e-9,
            "{out}"
        );
    }
    // A joint beyond any physical angle: line 4 of the file and the column.
    std::fs::write(
        &csv,
        "\u{feff}# c\r\nq1,q2,q3,q4,q5,q6\r\n0,0,0,0,0,0\r\n0,0,0,0,0,1e300\r\n",
    )
    .unwrap();
    let (code, out, err) = trical(&[
        "fk",
        "--robot",
        robot,
        "--joints",
        csv.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(code, 1, "{out}");
    assert!(out.is_empty() || !out.contains("null"), "{out}");
    assert!(
        err.contains("excel.csv") && err.contains("line 4") && err.contains("`q6`"),
        "{err}"
    );
}

#[test]
fn out_of_range_models_and_counts_exit_1_naming_what() {
    let dir = tempfile::tempdir().unwrap();
    let good = std::fs::read_to_string(data("robots/kr6-r700-sixx.toml")).unwrap();
    let bad = dir.path().join("bad.toml");
    for (from, to, field) in [
        (
            "limits_deg = [-190.0, 45.0]",
            "limits_deg = [-190.0, 45.0, 1.0]",
            "joints[2].limits_deg",
        ),
        (
            "world_up = [0.0, 0.0, 1.0]",
            "world_up = [0.0, 0.0, 1e300]",
            "gravity.world_up",
        ),
    ] {
        std::fs::write(&bad, good.replacen(from, to, 1)).unwrap();
        let (code, out, err) = trical(&[
            "fk",
            "--robot",
            bad.to_str().unwrap(),
            "--q",
            "0,0,0,0,0,0",
            "--json",
        ]);
        assert_eq!(code, 1, "{out}");
        assert!(err.contains("bad.toml") && err.contains(field), "{err}");
    }
    // A count no machine can allocate is refused before allocating.
    let out = dir.path().join("m.csv");
    let (code, _, err) = trical(&[
        "simulate",
        "balls",
        "--truth",
        data("robots/kr6-r700-sixx.toml").to_str().unwrap(),
        "--artifact",
        data("artifacts/thesis-4ball.toml").to_str().unwrap(),
        "--per-ball",
        "100000000",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("per_ball") && err.contains("1000000"), "{err}");
    assert!(!out.exists());
}
