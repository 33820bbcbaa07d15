//! `trical plan`: plan.json as docs/formats.md, the poses on their balls.

use crate::common;

use common::{data, trical};

#[test]
fn plan_json_has_the_documented_fields_and_the_probe_poses_reach_their_balls() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("plan.json");
    let robot = data("robots/kr6-r700-sixx.toml");
    let art = data("artifacts/thesis-4ball.toml");
    let (code, _, err) = trical(&[
        "plan",
        "--robot",
        robot.to_str().unwrap(),
        "--artifact",
        art.to_str().unwrap(),
        "--cell",
        data("cells/thesis-cell.toml").to_str().unwrap(),
        "--pool",
        "1500",
        "--per-ball",
        "10",
        "--seed",
        "3",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(plan["robot"], "KUKA KR6 R700 sixx");
    assert!(plan["pool_size"].as_u64().unwrap() > 40);
    for k in ["joint_limits", "collision", "singular", "contact"] {
        assert!(plan["rejected"][k].is_u64(), "{k}");
    }
    assert!(plan["observability"]["O1"].as_f64().unwrap() > 0.0);
    let poses = plan["poses"].as_array().unwrap();
    assert_eq!(poses.len(), 40);
    // Independent check through `trical fk`: each probe pose puts the TCP on its ball.
    let balls = [
        [-79.539, -330.141, 17.531],
        [-79.193, 287.805, 18.740],
        [-79.650, -21.958, 276.388],
        [26.379, -21.676, 170.489],
    ];
    for p in poses.iter().step_by(7) {
        let ball = p["ball"].as_u64().unwrap() as usize;
        let q: Vec<String> = p["probe_deg"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| format!("{:.15}", v.as_f64().unwrap()))
            .collect();
        assert_eq!(p["approach_deg"].as_array().unwrap().len(), 6);
        let (code, out, _) = trical(&[
            "fk",
            "--robot",
            robot.to_str().unwrap(),
            "--q",
            &q.join(","),
            "--json",
        ]);
        assert_eq!(code, 0);
        let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
        for k in 0..3 {
            let x = v["pose"][k][3].as_f64().unwrap();
            assert!((x - balls[ball - 1][k]).abs() < 1e-6, "ball {ball}: {x}");
        }
    }
}

#[test]
fn an_impossible_quota_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let (code, _, err) = trical(&[
        "plan",
        "--robot",
        data("robots/kr6-r700-sixx.toml").to_str().unwrap(),
        "--artifact",
        data("artifacts/thesis-4ball.toml").to_str().unwrap(),
        "--cell",
        data("cells/thesis-cell.toml").to_str().unwrap(),
        "--pool",
        "40",
        "--per-ball",
        "20",
        "--out",
        dir.path().join("p.json").to_str().unwrap(),
    ]);
    assert_eq!(code, 1);
    assert!(err.contains("candidate poses for a quota of 20"), "{err}");
}

/// `--objective accuracy`: the plan records the objective before and after the exchange
/// (lower after), it needs `--validation`, and an unknown objective is refused by name.
#[test]
fn plan_for_accuracy_records_its_objective_and_needs_validation_poses() {
    let dir = tempfile::tempdir().unwrap();
    let (robot, art, cell) = (
        data("robots/kr6-r700-sixx.toml"),
        data("artifacts/thesis-4ball.toml"),
        data("cells/thesis-cell.toml"),
    );
    let validation = dir.path().join("validation.csv");
    let (code, _, err) = trical(&[
        "plan",
        "validation",
        "--robot",
        robot.to_str().unwrap(),
        "--cell",
        cell.to_str().unwrap(),
        "--count",
        "60",
        "--out",
        validation.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let out = dir.path().join("plan.json");
    let run = |extra: &[&str]| {
        let mut args = vec![
            "plan",
            "--robot",
            robot.to_str().unwrap(),
            "--artifact",
            art.to_str().unwrap(),
            "--cell",
            cell.to_str().unwrap(),
            "--pool",
            "1500",
            "--per-ball",
            "8",
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        trical(&args)
    };
    let (code, _, err) = run(&["--objective", "accuracy"]);
    assert_ne!(code, 0);
    assert!(err.contains("validation poses"), "{err}");
    let (code, _, err) = run(&["--objective", "best"]);
    assert_ne!(code, 0);
    assert!(err.contains("\"best\" is not o1 or accuracy"), "{err}");
    let (code, _, err) = run(&[
        "--objective",
        "accuracy",
        "--validation",
        validation.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let a = &plan["accuracy"];
    assert!(
        a["variance"].as_f64().unwrap() < a["o1_variance"].as_f64().unwrap(),
        "{a}"
    );
    assert_eq!(plan["poses"].as_array().unwrap().len(), 32);
    // The estimated cell time: at least the settles of three PTPs per pose.
    assert!(
        plan["cell_time_s"].as_f64().unwrap() > 32.0 * 3.0 * 0.3,
        "{plan}"
    );
    // An O1 plan carries no such record.
    let (code, _, err) = run(&[]);
    assert_eq!(code, 0, "{err}");
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert!(plan.get("accuracy").is_none());
}
