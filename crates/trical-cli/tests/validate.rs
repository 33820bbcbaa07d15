//! `trical validate` on simulated tracker points, in the world and in a tracker frame.

use crate::common;

use common::{data, s, trical};

use std::path::Path;

/// Simulate `n` noise-free tracker points on the thesis model into `out`.
fn simulate_points(out: &Path, n: usize) {
    let truth = data("robots/kr6-r700-sixx-thesis.toml");
    let (code, _, err) = trical(&[
        "simulate",
        "points",
        "--truth",
        s(&truth),
        "--n",
        &n.to_string(),
        "--seed",
        "5",
        "--noise-free",
        "--out",
        s(out),
    ]);
    assert_eq!(code, 0, "{err}");
}

fn validate(points: &Path, nests: Option<&Path>) -> serde_json::Value {
    let nominal = data("robots/kr6-r700-sixx.toml");
    let thesis = data("robots/kr6-r700-sixx-thesis.toml");
    let mut args = vec![
        "validate",
        "--nominal",
        s(&nominal),
        "--calibrated",
        s(&thesis),
        "--points",
        s(points),
        "--json",
    ];
    if let Some(n) = nests {
        args.extend(["--nests", s(n)]);
    }
    let (code, out, err) = trical(&args);
    assert_eq!(code, 0, "{err}");
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"))
}

/// world → tracker: a rotation about z then x, and a translation.
fn to_tracker(p: [f64; 3]) -> [f64; 3] {
    let (sa, ca) = 0.8f64.sin_cos();
    let (sb, cb) = (-0.3f64).sin_cos();
    // Rz(a)
    let q = [ca * p[0] - sa * p[1], sa * p[0] + ca * p[1], p[2]];
    // Rx(b)
    let r = [q[0], cb * q[1] - sb * q[2], sb * q[1] + cb * q[2]];
    [r[0] + 2500.0, r[1] - 700.0, r[2] + 150.0]
}

/// The points CSV with every x,y,z mapped by `f`.
fn map_points(text: &str, f: impl Fn([f64; 3]) -> [f64; 3]) -> String {
    let mut lines = text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.is_empty());
    let header = lines.next().unwrap();
    let cols: Vec<&str> = header.split(',').collect();
    let ix = |n: &str| cols.iter().position(|c| *c == n).unwrap();
    let (x, y, z) = (ix("x"), ix("y"), ix("z"));
    let mut out = format!("{header}\n");
    for l in lines {
        let mut f_: Vec<String> = l.split(',').map(str::to_owned).collect();
        let p = [x, y, z].map(|k| f_[k].parse::<f64>().unwrap());
        let t = f(p);
        for (k, v) in [x, y, z].into_iter().zip(t) {
            f_[k] = format!("{v:.17e}");
        }
        out.push_str(&f_.join(","));
        out.push('\n');
    }
    out
}

fn num(v: &serde_json::Value, path: &[&str]) -> f64 {
    let mut v = v;
    for p in path {
        v = &v[*p];
    }
    v.as_f64()
        .unwrap_or_else(|| panic!("{path:?} not a number"))
}

#[test]
fn validate_in_world_and_tracker_frames() {
    let dir = tempfile::tempdir().unwrap();
    let pts = dir.path().join("p.csv");
    simulate_points(&pts, 200);
    let world = validate(&pts, None);
    assert_eq!(world["n"], 200);
    assert!(num(&world, &["calibrated", "max"]) < 1e-6, "{world}");
    assert!(num(&world, &["nominal", "mean"]) > 1.0, "{world}");
    for k in ["mean", "max", "std", "rms"] {
        assert!(num(&world, &["nominal", k]).is_finite());
    }
    assert!(world.get("registration").is_none() && world.get("iso9283").is_none());

    // The same points seen by a tracker in a rotated and translated frame.
    let text = std::fs::read_to_string(&pts).unwrap();
    let tracked = dir.path().join("tracker.csv");
    std::fs::write(&tracked, map_points(&text, to_tracker)).unwrap();
    let nests = dir.path().join("nests.csv");
    let mut csv = String::from("x_world,y_world,z_world,x_tracker,y_tracker,z_tracker\n");
    for w in [
        [800.0, -400.0, 0.0],
        [800.0, 400.0, 0.0],
        [300.0, 0.0, 20.0],
        [600.0, 0.0, 700.0],
    ] {
        let t = to_tracker(w);
        csv.push_str(&format!(
            "{},{},{},{:.17e},{:.17e},{:.17e}\n",
            w[0], w[1], w[2], t[0], t[1], t[2]
        ));
    }
    std::fs::write(&nests, csv).unwrap();
    let reg = validate(&tracked, Some(&nests));
    for k in ["mean", "max", "std", "rms"] {
        for m in ["nominal", "calibrated"] {
            let (a, b) = (num(&world, &[m, k]), num(&reg, &[m, k]));
            assert!((a - b).abs() < 1e-6, "{m}.{k}: {a} vs {b}");
        }
    }
    let res = reg["registration"]["residuals_mm"].as_array().unwrap();
    assert_eq!(res.len(), 4);
    assert!(res.iter().all(|r| r.as_f64().unwrap() < 1e-6), "{reg}");

    // Without registration the tracker-frame points are far off.
    let raw = validate(&tracked, None);
    assert!(num(&raw, &["calibrated", "mean"]) > 100.0);

    // Text output mentions both models and the registration.
    let nominal = data("robots/kr6-r700-sixx.toml");
    let thesis = data("robots/kr6-r700-sixx-thesis.toml");
    let (code, out, err) = trical(&[
        "validate",
        "--nominal",
        s(&nominal),
        "--calibrated",
        s(&thesis),
        "--points",
        s(&tracked),
        "--nests",
        s(&nests),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("registration") && out.contains("nominal") && out.contains("calibrated"));
}

#[test]
fn validate_reports_iso9283_for_repeated_poses() {
    let dir = tempfile::tempdir().unwrap();
    let pts = dir.path().join("p.csv");
    simulate_points(&pts, 3);
    let text = std::fs::read_to_string(&pts).unwrap();
    let mut lines: Vec<&str> = text.lines().filter(|l| !l.starts_with('#')).collect();
    // Repeat the first pose three times, the second twice.
    let (a, b) = (lines[1], lines[2]);
    lines.extend([a, a, b]);
    let rep = dir.path().join("rep.csv");
    std::fs::write(&rep, lines.join("\n") + "\n").unwrap();
    let v = validate(&rep, None);
    assert_eq!(v["n"], 6);
    let iso = v["iso9283"].as_array().unwrap();
    assert_eq!(iso.len(), 2, "{v}");
    assert_eq!(iso[0]["n"], 3);
    assert_eq!(iso[1]["n"], 2);
    for p in iso {
        assert!(p["ap_calibrated"].as_f64().unwrap() < 1e-6, "{p}");
        assert!(p["ap_nominal"].as_f64().unwrap() > 0.01, "{p}");
        assert!(p["rp"].as_f64().unwrap() < 1e-9, "{p}");
    }
}

#[test]
fn validate_refuses_bad_nests() {
    let dir = tempfile::tempdir().unwrap();
    let pts = dir.path().join("p.csv");
    simulate_points(&pts, 5);
    let nominal = data("robots/kr6-r700-sixx.toml");
    let run = |nests: &str| {
        let f = dir.path().join("nests.csv");
        std::fs::write(&f, nests).unwrap();
        trical(&[
            "validate",
            "--nominal",
            s(&nominal),
            "--calibrated",
            s(&nominal),
            "--points",
            s(&pts),
            "--nests",
            s(&f),
        ])
    };
    let head = "x_world,y_world,z_world,x_tracker,y_tracker,z_tracker\n";
    let (code, _, err) = run(&format!("{head}0,0,0,0,0,0\n1,0,0,1,0,0\n"));
    assert_eq!(code, 1);
    assert!(err.contains("at least 3"), "{err}");
    let (code, _, err) = run(&format!("{head}0,0,0,0,0,0\n1,0,0,1,0,0\n2,0,0,2,0,0\n"));
    assert_eq!(code, 1);
    assert!(err.contains("collinear"), "{err}");
    let (code, _, err) = run(&format!("{head}0,0,0,0,0,zz\n"));
    assert_eq!(code, 1);
    assert!(err.contains("line 2") && err.contains("z_tracker"), "{err}");
}

#[test]
fn points_beyond_the_joint_limits_exit_1_naming_path_line_and_joint() {
    let dir = tempfile::tempdir().unwrap();
    let pts = dir.path().join("p.csv");
    simulate_points(&pts, 3);
    let nominal = data("robots/kr6-r700-sixx.toml");
    let run = || {
        trical(&[
            "validate",
            "--nominal",
            s(&nominal),
            "--calibrated",
            s(&nominal),
            "--points",
            s(&pts),
            "--json",
        ])
    };
    assert_eq!(run().0, 0);
    // Joint 1 of the shipped model stops at ±170°: 300° on the third data row (line 4)
    // is beyond it by far more than the 5° margin; 174° is within the margin.
    let text = std::fs::read_to_string(&pts).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mut cells: Vec<String> = lines[3].split(',').map(str::to_string).collect();
    cells[0] = "174".into();
    lines[3] = cells.join(",");
    std::fs::write(&pts, lines.join("\n") + "\n").unwrap();
    assert_eq!(run().0, 0, "within the margin");
    cells[0] = "300".into();
    lines[3] = cells.join(",");
    std::fs::write(&pts, lines.join("\n") + "\n").unwrap();
    let (code, out, err) = run();
    assert_eq!(code, 1, "{out}");
    assert!(out.is_empty(), "{out}");
    assert!(
        err.contains("p.csv")
            && err.contains("line 4")
            && err.contains("q1")
            && err.contains("limits"),
        "{err}"
    );
}
