//! Any six-axis robot through the command line: a URDF imported, exported and imported
//! again, its identifiable parameters, a cell proposed for it that the planner can use,
//! and the whole simulated calibration (`demo --robot`) of shipped library models.
//! The URDFs come from ../shared/reference/urdf (skipped with a message where absent);
//! the library models are embedded.

mod common;

use common::{data, json, s, trical};

fn shared_urdf(name: &str) -> Option<std::path::PathBuf> {
    let p = data("").join(format!("../../shared/reference/urdf/{name}.urdf"));
    if p.exists() {
        Some(p)
    } else {
        eprintln!(
            "skipped: {} is absent (a user's clone has no shared/)",
            p.display()
        );
        None
    }
}

#[test]
fn import_export_import_and_params_through_the_cli() {
    let Some(urdf) = shared_urdf("irb2400_12_155") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let toml = dir.path().join("irb.toml");
    let (code, out, err) = trical(&["--json", "model", "import", s(&urdf), "--out", s(&toml)]);
    assert_eq!(code, 0, "{err}");
    let v = json(&out);
    assert_eq!(v["tip"], "tool0");
    assert_eq!(v["joints"].as_array().unwrap().len(), 6);
    assert!(
        err.contains("joint_lever_a") && err.contains("mimics `joint_3`"),
        "{err}"
    );
    let text = std::fs::read_to_string(&toml).unwrap();
    assert!(text.contains("irb2400_12_155.urdf") && text.contains("[identify]"));
    let back = dir.path().join("back.urdf");
    let (code, _, err) = trical(&["model", "export", s(&toml), "--urdf", s(&back)]);
    assert_eq!(code, 0, "{err}");
    let again = dir.path().join("again.toml");
    let (code, out, err) = trical(&["--json", "model", "import", s(&back), "--out", s(&again)]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(json(&out)["tip"], "tcp");
    // The same 32-line parameter block: compare the model tables numerically.
    let a: toml::Table = toml::from_str(&text).unwrap();
    let b: toml::Table = toml::from_str(&std::fs::read_to_string(&again).unwrap()).unwrap();
    for (ja, jb) in a["joints"]
        .as_array()
        .unwrap()
        .iter()
        .zip(b["joints"].as_array().unwrap())
    {
        for k in ["alpha_deg", "a_mm", "beta_deg", "theta_offset_deg", "d_mm"] {
            let (x, y) = (ja[k].as_float().unwrap(), jb[k].as_float().unwrap());
            assert!((x - y).abs() < 1e-9, "{k}: {x} vs {y}");
        }
    }
    let (code, out, err) = trical(&["--json", "model", "params", s(&toml)]);
    assert_eq!(code, 0, "{err}");
    let v = json(&out);
    // The flange as tool (TCP on axis 6): theta6 moves no measured point.
    let dropped: Vec<&str> = v["dropped"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| d["name"].as_str().unwrap())
        .collect();
    assert!(
        dropped.contains(&"theta6") && dropped.contains(&"d2"),
        "{dropped:?}"
    );
}

#[test]
fn a_five_axis_urdf_is_refused_with_exit_1() {
    let Some(urdf) = shared_urdf("lrmate200ic5h") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.toml");
    let (code, _, err) = trical(&["model", "import", s(&urdf), "--out", s(&out)]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("5 actuated joint(s)") && err.contains("lrmate200ic5h.urdf"),
        "{err}"
    );
    assert!(!out.exists(), "nothing written");
}

#[test]
fn a_proposed_cell_plans_and_does_not_overwrite() {
    let dir = tempfile::tempdir().unwrap();
    let cell = dir.path().join("cell");
    let robot = data("robots/ur5e.toml");
    let artifact = data("artifacts/thesis-4ball.toml");
    let args = [
        "--json",
        "cell",
        "new",
        "--robot",
        s(&robot),
        "--artifact",
        s(&artifact),
        "--out",
        s(&cell),
    ];
    let (code, out, err) = trical(&args);
    assert_eq!(code, 0, "{err}");
    let v = json(&out);
    for c in v["candidates"].as_array().unwrap() {
        assert!(c["candidates"].as_u64().unwrap() >= 20, "{v}");
    }
    let plan = dir.path().join("plan.json");
    let (code, _, err) = trical(&[
        "plan",
        "--robot",
        s(&cell.join("robot.toml")),
        "--artifact",
        s(&cell.join("artifact.toml")),
        "--cell",
        s(&cell.join("cell.toml")),
        "--out",
        s(&plan),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(plan.exists());
    let before = std::fs::read(cell.join("cell.toml")).unwrap();
    let (code, _, err) = trical(&args);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("already has"), "{err}");
    assert_eq!(
        std::fs::read(cell.join("cell.toml")).unwrap(),
        before,
        "untouched"
    );
}

/// calibrated / floor of `demo --robot MODEL --seed SEED` (the floor: the true robot's own
/// error on the same validation points, from the unmodelled errors and tracker noise).
fn demo_ratio(model: &str, seed: u64) -> (f64, f64) {
    let dir = tempfile::tempdir().unwrap();
    let (code, out, err) = trical(&[
        "--json",
        "demo",
        "--robot",
        model,
        "--seed",
        &seed.to_string(),
        "--out",
        s(dir.path()),
    ]);
    assert_eq!(code, 0, "{model} seed {seed}: {err}");
    let v = &json(&out)["validation"];
    let f = |k: &str| v[k]["mean"].as_f64().unwrap();
    (f("calibrated") / f("floor"), f("nominal") / f("calibrated"))
}

#[test]
fn a_ur_calibrates_to_within_one_and_a_half_times_the_floor() {
    // Embedded library model, found by its data path from any folder.
    let seeds = [1, 2, 3];
    let r: Vec<(f64, f64)> = seeds
        .iter()
        .map(|&k| demo_ratio("data/robots/ur5e.toml", k))
        .collect();
    let mean = r.iter().map(|x| x.0).sum::<f64>() / r.len() as f64;
    assert!(
        mean <= 1.5,
        "UR5e calibrated / floor over seeds {seeds:?}: {r:?}"
    );
    assert!(r.iter().all(|x| x.1 > 20.0), "improvement {r:?}");
}
