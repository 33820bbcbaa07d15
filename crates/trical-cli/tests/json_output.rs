//! `--json` on every command: stdout is JSON with the keys docs/formats.md documents, and
//! the numbers in it agree with the files the command wrote.

use crate::common;

use common::{data, identify_balls, json, s, simulate_points, trical};

use std::io::BufRead;
use std::path::Path;
use std::process::{Command, Stdio};

/// Every key in `keys` is present in the object `v`.
fn has_keys(v: &serde_json::Value, keys: &[&str]) {
    let o = v
        .as_object()
        .unwrap_or_else(|| panic!("not an object: {v}"));
    for k in keys {
        assert!(o.contains_key(*k), "no `{k}` in {v}");
    }
}

/// Data rows of a CSV (not the header, comments or blank lines).
fn csv_rows(p: &Path) -> usize {
    std::fs::read_to_string(p)
        .unwrap()
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .count()
        - 1
}

fn files_exist(v: &serde_json::Value) {
    for f in v["files"].as_array().unwrap() {
        let f = f.as_str().unwrap();
        assert!(Path::new(f).exists(), "{f}");
    }
}

#[test]
fn kinematics_identification_simulation_validation_and_compensation() {
    let dir = tempfile::tempdir().unwrap();
    let d = |n: &str| dir.path().join(n);
    let nominal = data("robots/kr6-r700-sixx.toml");
    let truth = data("robots/kr6-r700-sixx-thesis.toml");
    let art = data("artifacts/thesis-4ball.toml");

    let (c, out, err) = trical(&[
        "fk",
        "--json",
        "--robot",
        s(&nominal),
        "--q",
        "0,-90,90,0,30,0",
    ]);
    assert_eq!(c, 0, "{err}");
    has_keys(&json(&out), &["q_deg", "pose", "torques_nm"]);
    // Without --json: text, not JSON.
    let (_, text, _) = trical(&["fk", "--robot", s(&nominal), "--q", "0,-90,90,0,30,0"]);
    assert!(serde_json::from_str::<serde_json::Value>(&text).is_err());

    let (c, out, err) = trical(&[
        "ik",
        "--robot",
        s(&truth),
        "--pose",
        "-100,-300,60,20,10,5",
        "--json",
    ]);
    assert_eq!(c, 0, "{err}");
    for l in out.lines() {
        has_keys(
            &json(l),
            &["q_deg", "shoulder", "elbow", "wrist", "error_mm"],
        );
    }

    // simulate robot / balls / points: summaries of the files written.
    let (c, out, err) = trical(&[
        "simulate",
        "robot",
        "--nominal",
        s(&nominal),
        "--seed",
        "4",
        "--out",
        s(&d("true.toml")),
        "--json",
    ]);
    assert_eq!(c, 0, "{err}");
    let v = json(&out);
    has_keys(&v, &["files", "name", "seed", "parameters"]);
    files_exist(&v);
    assert_eq!(v["seed"], 4);
    let (c, out, err) = trical(&[
        "simulate",
        "balls",
        "--truth",
        s(&truth),
        "--artifact",
        s(&art),
        "--per-ball",
        "10",
        "--seed",
        "2",
        "--out",
        s(&d("m.csv")),
        "--json",
    ]);
    assert_eq!(c, 0, "{err}");
    let v = json(&out);
    has_keys(&v, &["files", "n", "balls", "per_ball", "seed"]);
    files_exist(&v);
    assert_eq!(v["n"].as_u64().unwrap() as usize, csv_rows(&d("m.csv")));
    assert_eq!(
        v["n"].as_u64().unwrap(),
        v["balls"].as_u64().unwrap() * v["per_ball"].as_u64().unwrap()
    );
    let (c, out, err) = trical(&[
        "simulate",
        "points",
        "--truth",
        s(&truth),
        "--n",
        "30",
        "--out",
        s(&d("p.csv")),
        "--json",
    ]);
    assert_eq!(c, 0, "{err}");
    let v = json(&out);
    has_keys(&v, &["files", "n", "seed"]);
    assert_eq!(v["n"].as_u64().unwrap() as usize, csv_rows(&d("p.csv")));

    // identify: the report, equal to the report file.
    let rep = d("report.json");
    let (c, out, err) = identify_balls(
        &d("m.csv"),
        &d("cal.toml"),
        &["--report", s(&rep), "--json"],
    );
    assert_eq!(c, 0, "{err}");
    let v = json(&out);
    has_keys(
        &v,
        &[
            "iterations",
            "converged",
            "residual_mm",
            "observability",
            "parameters",
            "sigma_factor",
            "n_ball",
            "n_point",
            "truncated",
            "correlations",
            "residuals_per_group",
            "singular_values",
        ],
    );
    assert_eq!(v, json(&std::fs::read_to_string(d("report.json")).unwrap()));
    assert_eq!(
        v["n_ball"].as_u64().unwrap() as usize,
        csv_rows(&d("m.csv"))
    );

    // identify --batch: the summary.
    let robot = d("batch/r1");
    std::fs::create_dir_all(&robot).unwrap();
    std::fs::copy(&nominal, robot.join("robot.toml")).unwrap();
    std::fs::copy(&art, robot.join("artifact.toml")).unwrap();
    std::fs::copy(d("m.csv"), robot.join("measurements.csv")).unwrap();
    let (c, out, err) = trical(&["identify", "--batch", s(&d("batch")), "--json"]);
    assert_eq!(c, 0, "{err}");
    let v = json(&out);
    has_keys(
        &v,
        &[
            "batch",
            "out",
            "fail_above_mm",
            "robots",
            "counts",
            "exit_code",
        ],
    );
    has_keys(&v["counts"], &["ok", "above_bound", "failed"]);
    has_keys(
        &v["robots"][0],
        &[
            "robot",
            "status",
            "exit_code",
            "error",
            "n_ball",
            "n_point",
            "iterations",
            "converged",
            "residual_mm",
            "validation",
            "judged_mm",
            "judged_by",
            "files",
        ],
    );
    files_exist(&v["robots"][0]);
    // Same data, same code path: the batch's residual is the single run's.
    assert_eq!(
        v["robots"][0]["residual_mm"],
        json(&std::fs::read_to_string(d("report.json")).unwrap())["residual_mm"]
    );

    // validate and compensate keep their shapes.
    simulate_points(&d("v.csv"), 20, 7);
    let (c, out, err) = trical(&[
        "validate",
        "--nominal",
        s(&nominal),
        "--calibrated",
        s(&d("cal.toml")),
        "--points",
        s(&d("v.csv")),
        "--json",
    ]);
    assert_eq!(c, 0, "{err}");
    let v = json(&out);
    has_keys(&v, &["n", "nominal", "calibrated"]);
    has_keys(&v["calibrated"], &["mean", "max", "std", "rms"]);
    std::fs::write(
        d("t.csv"),
        "x,y,z,alpha,beta,gamma\n-100,-300,60,20,10,5\n-120,-320,80,0,0,0\n",
    )
    .unwrap();
    let (c, out, err) = trical(&[
        "compensate",
        "--nominal",
        s(&nominal),
        "--calibrated",
        s(&d("cal.toml")),
        "--targets",
        s(&d("t.csv")),
        "--out",
        s(&d("fake.csv")),
        "--json",
    ]);
    assert_eq!(c, 0, "{err}");
    assert_eq!(out.lines().count(), 2);
    for l in out.lines() {
        has_keys(
            &json(l),
            &["line", "name", "kind", "desired", "fake", "q_deg", "error"],
        );
    }
}

#[test]
fn plan_and_measure_on_the_simulated_cell() {
    let dir = tempfile::tempdir().unwrap();
    let d = |n: &str| dir.path().join(n);
    let cell = data("cells/thesis-cell.toml");
    let (c, out, err) = trical(&[
        "plan",
        "--robot",
        s(&data("robots/kr6-r700-sixx.toml")),
        "--artifact",
        s(&data("artifacts/thesis-4ball.toml")),
        "--cell",
        s(&cell),
        "--pool",
        "2000",
        "--per-ball",
        "5",
        "--out",
        s(&d("plan.json")),
        "--json",
    ]);
    assert_eq!(c, 0, "{err}");
    let v = json(&out);
    has_keys(
        &v,
        &[
            "robot",
            "pool_size",
            "rejected",
            "observability",
            "travel_s",
            "poses",
        ],
    );
    // The printed plan is the file, with the predicted accuracy beside it.
    let mut v = v;
    let prediction = v.as_object_mut().unwrap().remove("prediction").unwrap();
    has_keys(
        &prediction,
        &[
            "mean_mm",
            "max_mm",
            "band",
            "n_validation",
            "pool",
            "method",
        ],
    );
    assert_eq!(prediction["n_validation"], 20);
    assert_eq!(v, json(&std::fs::read_to_string(d("plan.json")).unwrap()));
    // The file records the prediction it printed.
    assert_eq!(v["predicted"]["mean_mm"], prediction["mean_mm"]);
    assert_eq!(v["predicted"]["max_mm"], prediction["max_mm"]);
    assert_eq!(v["predicted"]["n_validation"], 20);
    assert!(v["cell_time_s"].as_f64().unwrap() > 0.0);
    let (c, out, err) = trical(&[
        "measure",
        "--cell",
        s(&cell),
        "--plan",
        s(&d("plan.json")),
        "--out",
        s(&d("run")),
        "--json",
    ]);
    assert_eq!(c, 0, "{err}");
    let m = json(&out);
    has_keys(
        &m,
        &["files", "measured", "skipped", "centering_moves", "planned"],
    );
    files_exist(&m);
    assert_eq!(
        m["planned"].as_u64().unwrap() as usize,
        v["poses"].as_array().unwrap().len()
    );
    assert_eq!(
        m["measured"].as_u64().unwrap() as usize,
        csv_rows(&d("run/measurements.csv"))
    );
}

#[test]
fn demo_summarises_its_files_and_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("demo");
    let (c, out, err) = trical(&[
        "demo",
        "--short",
        "--seed",
        "2",
        "--out",
        s(&out_dir),
        "--json",
    ]);
    assert_eq!(c, 0, "{err}");
    let v = json(&out);
    has_keys(
        &v,
        &["out", "files", "plan", "measure", "identify", "validation"],
    );
    has_keys(&v["plan"], &["poses", "pool_size", "O1"]);
    has_keys(&v["measure"], &["measured", "centering_moves", "motion_s"]);
    has_keys(
        &v["identify"],
        &["parameters", "iterations", "residual_rms_mm"],
    );
    files_exist(&v);
    assert_eq!(
        v["validation"],
        json(&std::fs::read_to_string(out_dir.join("validation.json")).unwrap())
    );
    let report = json(&std::fs::read_to_string(out_dir.join("report.json")).unwrap());
    let rms = v["identify"]["residual_rms_mm"].as_f64().unwrap();
    assert!((rms - report["residual_mm"]["rms"].as_f64().unwrap()).abs() < 1e-12);
    assert_eq!(
        v["measure"]["measured"].as_u64().unwrap() as usize,
        csv_rows(&out_dir.join("measurements.csv"))
    );
}

/// `trical sim serve --json` prints where it listens; `trical master` reaches its virtual
/// indicators through a cell file that names them.
#[cfg(unix)]
#[test]
fn sim_serve_and_master() {
    let dir = tempfile::tempdir().unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_trical"))
        .args([
            "sim",
            "serve",
            "--robot",
            s(&data("robots/kr6-r700-sixx-thesis.toml")),
            "--artifact",
            s(&data("artifacts/thesis-4ball.toml")),
            "--port",
            "0",
            "--json",
            "-q",
        ])
        .env_remove("RUST_LOG")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    std::io::BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let v = json(&line);
    has_keys(&v, &["controller", "indicators"]);
    let ports: Vec<String> = v["indicators"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p.as_str().unwrap().to_string())
        .collect();
    assert_eq!(ports.len(), 3);
    let cell = std::fs::read_to_string(data("cells/thesis-cell.toml"))
        .unwrap()
        .replace("driver = \"sim\"", "driver = \"kukavarproxy\"")
        .replace(
            "ports = [\"/dev/ttyUSB0\", \"/dev/ttyUSB1\", \"/dev/ttyUSB2\"]",
            &format!("ports = {:?}", ports),
        )
        .replace("../robots/", &format!("{}/", data("robots").display()))
        .replace(
            "../artifacts/",
            &format!("{}/", data("artifacts").display()),
        );
    let p = dir.path().join("cell.toml");
    std::fs::write(&p, cell).unwrap();
    // The simulated arm is not seated on the master ball, so the virtual indicators are
    // out of range: a device failure (3) through the real protocol, and no result on
    // stdout. (The success shape, `{mastered, preset_mm, read_back_mm}`, needs a seated
    // master ball.)
    let (c, out, err) = trical(&["master", "--cell", s(&p), "--json"]);
    // Stop the server with Ctrl-C (SIGINT) before asserting, so it never outlives the test.
    let pid = child.id().to_string();
    let _ = Command::new("kill").args(["-INT", &pid]).status();
    let status = child.wait().unwrap();
    assert_eq!(c, 3, "{err}");
    assert!(err.contains("ERR3") && err.contains(&ports[0]), "{err}");
    assert!(out.is_empty(), "{out}");
    assert!(status.success(), "{status:?}");
    // -q: nothing on stderr from the server either.
    let mut server_err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut server_err).unwrap();
    assert!(server_err.is_empty(), "{server_err}");
}

/// `trical demo --thesis --json`: the documented last line, with the four rows of
/// Tables 5.2/5.3 on 500 poses; the TriCal and tracker rows agree with `trical validate`
/// run on the files the demo wrote.
#[test]
fn demo_thesis_reports_the_tables_rows_and_its_files_agree() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("thesis");
    let (c, out, err) = trical(&[
        "demo",
        "--thesis",
        "--seed",
        "3",
        "--out",
        s(&out_dir),
        "--json",
    ]);
    assert_eq!(c, 0, "{err}");
    let v = json(out.lines().last().unwrap());
    has_keys(
        &v,
        &[
            "protocol",
            "seed",
            "validation",
            "predicted_trical",
            "cell_time_s",
        ],
    );
    assert_eq!(v["protocol"], "thesis");
    assert_eq!(v["seed"], 3);
    for row in ["nominal", "trical", "tracker", "floor"] {
        has_keys(&v["validation"][row], &["mean", "max", "std", "rms", "n"]);
        assert_eq!(v["validation"][row]["n"], 500, "{row}");
    }
    has_keys(
        &v["predicted_trical"],
        &["mean", "max", "std", "rms", "n", "band"],
    );
    assert!(v["cell_time_s"].as_f64().unwrap() > 0.0);
    let pts = out_dir.join("validation-points.csv");
    for (model, row) in [
        ("calibrated.toml", "trical"),
        ("tracker-calibrated.toml", "tracker"),
    ] {
        let (c, o, e) = trical(&[
            "validate",
            "--nominal",
            s(&data("robots/kr6-r700-sixx.toml")),
            "--calibrated",
            s(&out_dir.join(model)),
            "--points",
            s(&pts),
            "--json",
        ]);
        assert_eq!(c, 0, "{e}");
        let w = json(&o);
        for k in ["mean", "max", "std"] {
            let (a, b) = (
                w["calibrated"][k].as_f64().unwrap(),
                v["validation"][row][k].as_f64().unwrap(),
            );
            assert!((a - b).abs() < 1e-9, "{row} {k}: validate {a} vs demo {b}");
        }
        let nominal = w["nominal"]["mean"].as_f64().unwrap();
        assert!((nominal - v["validation"]["nominal"]["mean"].as_f64().unwrap()).abs() < 1e-9);
    }
}

/// `trical demo --thesis --protocol trical`: the protocol's name and its selection in the
/// JSON; the calibrated model carries the accepted transmission errors, and `trical
/// validate` on the files reproduces the row (so the terms are in the file, not only in
/// memory); `trical identify --harmonics` on the demo's measurements makes the same
/// choice; `--levers` and `--protocol` exclude each other.
#[test]
fn demo_thesis_trical_protocol_writes_what_it_reports() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("trical");
    let (c, out, err) = trical(&[
        "demo",
        "--thesis",
        "--protocol",
        "trical",
        "--seed",
        "3",
        "--out",
        s(&out_dir),
        "--json",
    ]);
    assert_eq!(c, 0, "{err}");
    let v = json(out.lines().last().unwrap());
    assert_eq!(v["protocol"], "trical");
    // trical's protocol: three placements, as many poses as the thesis' 40 min hold.
    assert_eq!(v["placements"], 2);
    assert_eq!(v["budget_s"], 2400.0);
    assert!(v["cell_time_s"].as_f64().unwrap() <= 2400.0, "{v}");
    let art = std::fs::read_to_string(out_dir.join("artifact.toml")).unwrap();
    assert_eq!(art.matches("[[placements]]").count(), 2, "{art}");
    let accepted: Vec<String> = v["selection"]["accepted"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_str().unwrap().to_string())
        .collect();
    assert!(!accepted.is_empty(), "{v}");
    let ratio = v["validation"]["trical"]["mean"].as_f64().unwrap()
        / v["validation"]["tracker"]["mean"].as_f64().unwrap();
    assert!((ratio - v["ratio_to_tracker"].as_f64().unwrap()).abs() < 1e-12);
    let calibrated = std::fs::read_to_string(out_dir.join("calibrated.toml")).unwrap();
    assert!(calibrated.contains("harmonics_deg"), "{calibrated}");
    let (c, o, e) = trical(&[
        "validate",
        "--nominal",
        s(&data("robots/kr6-r700-sixx.toml")),
        "--calibrated",
        s(&out_dir.join("calibrated.toml")),
        "--points",
        s(&out_dir.join("validation-points.csv")),
        "--json",
    ]);
    assert_eq!(c, 0, "{e}");
    let (a, b) = (
        json(&o)["calibrated"]["mean"].as_f64().unwrap(),
        v["validation"]["trical"]["mean"].as_f64().unwrap(),
    );
    assert!((a - b).abs() < 1e-9, "validate {a} vs demo {b}");
    // The same identification from the files, through `trical identify`.
    let report = dir.path().join("report.json");
    let (c, _, e) = trical(&[
        "identify",
        "--robot",
        s(&data("robots/kr6-r700-sixx.toml")),
        "--artifact",
        s(&out_dir.join("artifact.toml")),
        "--measurements",
        s(&out_dir.join("measurements.csv")),
        "--harmonics",
        "--out",
        s(&dir.path().join("again.toml")),
        "--report",
        s(&report),
    ]);
    assert_eq!(c, 0, "{e}");
    let r = json(&std::fs::read_to_string(&report).unwrap());
    assert_eq!(r["harmonics"]["accepted"], v["selection"]["accepted"]);
    assert_eq!(r["harmonics"]["folds"], 5);
    let (c, _, e) = trical(&[
        "demo",
        "--thesis",
        "--protocol",
        "trical",
        "--levers",
        "accept",
        "--out",
        s(&out_dir),
    ]);
    assert_eq!(c, 1, "{e}");
    assert!(e.contains("--levers") && e.contains("--protocol"), "{e}");
}

/// `trical plan --harmonics`: the plan is for an identification with every joint's
/// transmission terms, so its prediction lists their σ; and because the error model's
/// robot has that ripple, modelling it predicts a smaller error than the plain plan does
/// (the linearised prediction of docs/prediction.md, fed by data/sim/thesis-errors.toml).
#[test]
fn plan_for_harmonics_predicts_them() {
    let dir = tempfile::tempdir().unwrap();
    let (robot, artifact, cell) = (
        data("robots/kr6-r700-sixx.toml"),
        data("artifacts/thesis-4ball.toml"),
        data("cells/thesis-cell.toml"),
    );
    let run = |extra: &[&str]| {
        let out = dir.path().join("plan.json");
        let mut args = vec![
            "plan",
            "--robot",
            s(&robot),
            "--artifact",
            s(&artifact),
            "--cell",
            s(&cell),
            "--pool",
            "2000",
            "--out",
            s(&out),
            "--json",
        ];
        args.extend_from_slice(extra);
        let (c, o, e) = trical(&args);
        assert_eq!(c, 0, "{e}");
        json(&o)
    };
    let (plain, harm) = (run(&[]), run(&["--harmonics"]));
    let names = |v: &serde_json::Value| -> Vec<String> {
        v["prediction"]["parameter_std"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p["name"].as_str().unwrap().to_string())
            .collect()
    };
    assert_eq!(names(&plain).len(), 31);
    let h = names(&harm);
    assert_eq!(h.len(), 55);
    for j in 1..=6 {
        for t in ["sin1", "cos1", "sin2", "cos2"] {
            assert!(h.contains(&format!("theta{j}_{t}")), "{h:?}");
        }
    }
    let mean = |v: &serde_json::Value| v["prediction"]["mean_mm"].as_f64().unwrap();
    assert!(
        mean(&harm) < mean(&plain),
        "{} vs {}",
        mean(&harm),
        mean(&plain)
    );
}
