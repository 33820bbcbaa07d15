//! Any six-axis robot through the command line: a URDF imported, exported and imported
//! again, its identifiable parameters, a cell proposed for it that the planner can use,
//! and the whole simulated calibration (`demo --robot`) of shipped library models.
//! The URDFs come from ../shared/reference/urdf (skipped with a message where absent);
//! the library models are embedded.

use crate::common;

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

/// Of `demo --robot MODEL --seed SEED`: calibrated / floor over the whole workspace,
/// nominal / calibrated, and calibrated / floor inside the calibrated arm volume (the
/// floor: the true robot's own error on the same validation points, from the unmodelled
/// errors and tracker noise).
fn demo_ratio(model: &str, seed: u64, extra: &[&str]) -> (f64, f64, f64) {
    let dir = tempfile::tempdir().unwrap();
    let seed_s = seed.to_string();
    let mut args = vec![
        "--json",
        "demo",
        "--robot",
        model,
        "--seed",
        &seed_s,
        "--out",
        s(dir.path()),
    ];
    args.extend_from_slice(extra);
    let (code, out, err) = trical(&args);
    assert_eq!(code, 0, "{model} seed {seed}: {err}");
    let v = &json(&out)["validation"];
    let f = |k: &str| v[k]["mean"].as_f64().unwrap();
    let i = |k: &str| v["in_volume"][k]["mean"].as_f64().unwrap();
    (
        f("calibrated") / f("floor"),
        f("nominal") / f("calibrated"),
        i("calibrated") / i("floor"),
    )
}

fn mean(r: &[(f64, f64, f64)], k: usize) -> f64 {
    r.iter().map(|x| [x.0, x.1, x.2][k]).sum::<f64>() / r.len() as f64
}

fn ratios(model: &str, seeds: &[u64]) -> Vec<(f64, f64, f64)> {
    seeds.iter().map(|&k| demo_ratio(model, k, &[])).collect()
}

/// The thesis' KR6 from its URDF in a proposed cell: the URDF has the hand model's link
/// lengths, so the thesis artifact is used unscaled (reach ratio 1, flange to flange), and
/// every seed plans 20 poses per ball (the forearm capsule once rejected the wrist bent
/// past 90°, well inside A5's ±120°, and with it most probe poses: seeds 1 and 2 failed).
#[test]
fn the_thesis_kr6_from_its_urdf_gets_the_thesis_artifact_and_calibrates() {
    let Some(urdf) = shared_urdf("kr6r700sixx") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("kr6.toml");
    let (code, _, err) = trical(&["model", "import", s(&urdf), "--out", s(&model)]);
    assert_eq!(code, 0, "{err}");
    let out = dir.path().join("demo");
    let (code, _, err) = trical(&[
        "demo",
        "--robot",
        s(&model),
        "--seed",
        "1",
        "--out",
        s(&out),
    ]);
    assert_eq!(code, 0, "{err}");
    let campaign: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("campaign.json")).unwrap()).unwrap();
    let name = campaign["artifact"].as_str().unwrap();
    assert!(name.ends_with("(scaled ×1.000)"), "{name}");
    let r = ratios(s(&model), &[1, 2, 3]);
    assert!(
        mean(&r, 0) <= 2.0,
        "KR6 calibrated / floor, seeds 1-3: {r:?}"
    );
    assert!(r.iter().all(|x| x.1 > 20.0), "improvement {r:?}");
}

// The bar: within 1.5× the floor. Measured over seeds 1–8: UR5e 1.36, LR Mate
// 200iD 1.35 on average, single seeds 1.08–1.63 (BENCHMARKS.md, "Any robot"); here the
// mean of seeds 1–3.
#[test]
fn a_ur_calibrates_to_within_one_and_a_half_times_the_floor() {
    // Embedded library model, found by its data path from any folder.
    let r = ratios("data/robots/ur5e.toml", &[1, 2, 3]);
    assert!(
        mean(&r, 0) <= 1.5,
        "UR5e calibrated / floor, seeds 1-3: {r:?}"
    );
    assert!(r.iter().all(|x| x.1 > 20.0), "improvement {r:?}");
}

#[test]
fn a_fanuc_calibrates_to_within_one_and_a_half_times_the_floor() {
    let r = ratios("data/robots/fanuc-lrmate200id.toml", &[1, 2, 3]);
    assert!(
        mean(&r, 0) <= 1.5,
        "LR Mate 200iD calibrated / floor, seeds 1-3: {r:?}"
    );
    assert!(r.iter().all(|x| x.1 > 20.0), "improvement {r:?}");
}

/// Every model of the library (the `trical data list` entries imported from a URDF), as
/// the issue asks: the whole simulated calibration runs in a cell proposed for it and
/// improves on the nominal model by a large factor. Before, the UR5 stopped at an approach
/// pose aimed past its stretched elbow, and the KR210 and IRB 6640 planned no pose at all
/// (their wrist capsule bulged over the probe).
#[test]
fn every_library_model_runs_the_whole_simulated_calibration() {
    let (code, out, err) = trical(&["--json", "data", "list"]);
    assert_eq!(code, 0, "{err}");
    let list = json(&out);
    let models: Vec<String> = list["files"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|f| f["about"].as_str().unwrap().contains("URDF"))
        .map(|f| format!("data/{}", f["path"].as_str().unwrap()))
        .collect();
    assert!(models.len() >= 13, "{models:?}");
    for m in &models {
        let dir = tempfile::tempdir().unwrap();
        let (code, out, err) = trical(&[
            "--json",
            "demo",
            "--short",
            "--robot",
            m,
            "--out",
            s(dir.path()),
        ]);
        assert_eq!(code, 0, "{m}: {err}");
        let v = &json(&out)["validation"];
        let f = |k: &str| v[k]["mean"].as_f64().unwrap();
        let improvement = f("nominal") / f("calibrated");
        assert!(improvement > 5.0, "{m}: nominal / calibrated {improvement}");
    }
    // The thesis' nominal KR6 carries the probe as its tool: not a flange to mount one on.
    let dir = tempfile::tempdir().unwrap();
    let (code, _, err) = trical(&[
        "demo",
        "--short",
        "--robot",
        "data/robots/kr6-r700-sixx.toml",
        "--out",
        s(dir.path()),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("tool frame is 124 mm from frame 6"), "{err}");
}

/// The ABB: the IRB 6640 with the artifact at two more placements (turned ±60°
/// about axis 1, 7 poses per ball of each: 84), within 1.5× the floor. Measured over seeds
/// 1–8: 1.16 on average, no seed above 1.28; at one placement 1.54, at the bar
/// (BENCHMARKS.md, "Any robot"). Here the mean of seeds 1–3.
#[test]
fn an_abb_with_two_more_placements_calibrates_to_within_one_and_a_half_times_the_floor() {
    let r: Vec<_> = [1u64, 2, 3]
        .iter()
        .map(|&k| {
            demo_ratio(
                "data/robots/abb-irb6640.toml",
                k,
                &["--placements", "2", "--per-ball", "7"],
            )
        })
        .collect();
    assert!(
        mean(&r, 0) <= 1.5,
        "IRB 6640 calibrated / floor, seeds 1-3: {r:?}"
    );
    assert!(r.iter().all(|x| x.1 > 10.0), "improvement {r:?}");
}

#[test]
fn an_abb_calibrates_to_the_floor_inside_its_calibrated_volume_only() {
    // The IRB 2400 reaches the artifact with q1 within ±45°: inside that volume TriCal is
    // at the floor, over the whole workspace it extrapolates (README, `demo --robot`).
    let r = ratios("data/robots/abb-irb2400.toml", &[1, 2]);
    assert!(
        mean(&r, 2) <= 1.5,
        "IRB 2400 inside the calibrated volume: {r:?}"
    );
    assert!(mean(&r, 0) > mean(&r, 2), "{r:?}");
    // Two more placements of the artifact, turned ±60° about axis 1: the same balls at
    // other q1 tell the base tilt from the shoulder's offset, and the whole-workspace
    // error falls (BENCHMARKS.md, "any robot"), though not yet to 1.5× the floor.
    let turned: Vec<_> = [1u64, 2]
        .iter()
        .map(|&k| {
            demo_ratio(
                "data/robots/abb-irb2400.toml",
                k,
                &["--placements", "2", "--per-ball", "7"],
            )
        })
        .collect();
    assert!(mean(&turned, 0) < 0.75 * mean(&r, 0), "{turned:?} vs {r:?}");
    assert!(mean(&turned, 2) <= 1.5, "{turned:?}");
}

/// ZYX angles (degrees) of a 4×4 pose matrix as `trical fk --json` gives it.
fn pose_arg(m: &serde_json::Value) -> String {
    let r = |i: usize, j: usize| m[i][j].as_f64().unwrap();
    let alpha = r(1, 0).atan2(r(0, 0)).to_degrees();
    let beta = (-r(2, 0)).atan2(r(0, 0).hypot(r(1, 0))).to_degrees();
    let gamma = r(2, 1).atan2(r(2, 2)).to_degrees();
    format!("{},{},{},{alpha},{beta},{gamma}", r(0, 3), r(1, 3), r(2, 3))
}

#[test]
fn ik_of_a_ur_through_the_cli_finds_the_joints_that_made_the_pose() {
    let robot = data("robots/ur5e.toml");
    let q = "20,-70,60,-40,35,15";
    let (code, out, err) = trical(&["--json", "fk", "--robot", s(&robot), "--q", q]);
    assert_eq!(code, 0, "{err}");
    let pose = pose_arg(&json(&out)["pose"]);
    let (code, out, err) = trical(&["--json", "ik", "--robot", s(&robot), "--pose", &pose]);
    assert_eq!(code, 0, "{err}");
    let want: Vec<f64> = q.split(',').map(|x| x.parse().unwrap()).collect();
    let found = out.lines().map(json).any(|l| {
        let g: Vec<f64> = l["q_deg"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        g.iter().zip(&want).all(|(a, b)| (a - b).abs() < 1e-6)
    });
    assert!(found, "{out}");
    assert!(
        out.lines().count() >= 4,
        "a UR pose has several configurations: {out}"
    );
    assert!(
        out.lines().all(|l| json(l)["shoulder"] != "n/a"),
        "the UR is a family: {out}"
    );
}
