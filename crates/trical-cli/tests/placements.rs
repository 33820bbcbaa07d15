//! A campaign over several placements of the artifact through the command line, as an
//! operator runs it: `cell new --placements` writes them into the artifact, `plan` visits
//! each, `measure --placement` takes one per session and `--resume` the next; an unknown
//! placement is refused by name before anything moves.

use crate::common;

use common::{data, json, s, trical};

#[test]
fn cell_new_placements_plan_and_measure_one_placement_per_session() {
    let dir = tempfile::tempdir().unwrap();
    let cell = dir.path().join("cell");
    let (code, out, err) = trical(&[
        "--json",
        "cell",
        "new",
        "--robot",
        s(&data("robots/ur5e.toml")),
        "--artifact",
        s(&data("artifacts/thesis-4ball.toml")),
        "--out",
        s(&cell),
        "--placements",
        "2",
        "--placement-span-deg",
        "40",
    ]);
    assert_eq!(code, 0, "{err}");
    let v = json(&out);
    let ids: Vec<u64> = v["candidates"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["ball"].as_u64().unwrap())
        .collect();
    assert_eq!(
        ids,
        [1, 2, 3, 4, 1001, 1002, 1003, 1004, 2001, 2002, 2003, 2004]
    );
    let art = std::fs::read_to_string(cell.join("artifact.toml")).unwrap();
    assert_eq!(art.matches("[[placements]]").count(), 2, "{art}");
    assert!(art.contains("turned +40° about axis 1") && art.contains("turned -40° about axis 1"));
    let plan = dir.path().join("plan.json");
    let (code, _, err) = trical(&[
        "plan",
        "--robot",
        s(&cell.join("robot.toml")),
        "--artifact",
        s(&cell.join("artifact.toml")),
        "--cell",
        s(&cell.join("cell.toml")),
        "--per-ball",
        "2",
        "--pool",
        "1500",
        "--out",
        s(&plan),
    ]);
    assert_eq!(code, 0, "{err}");
    let run = dir.path().join("run");
    let cell_toml = cell.join("cell.toml");
    let measure = |extra: &[&str]| {
        let mut args = vec![
            "--json",
            "measure",
            "--cell",
            s(&cell_toml),
            "--plan",
            s(&plan),
            "--out",
            s(&run),
        ];
        args.extend_from_slice(extra);
        trical(&args)
    };
    let (code, _, err) = measure(&["--placement", "middle"]);
    assert_ne!(code, 0);
    assert!(
        err.contains("\"middle\"") && err.contains("turned +40°"),
        "{err}"
    );
    assert!(!run.join("measurements.csv").exists());
    let (code, out, err) = measure(&["--placement", "home"]);
    assert_eq!(code, 0, "{err}");
    let v = json(&out);
    assert_eq!(
        (v["measured"].as_u64(), v["elsewhere"].as_u64()),
        (Some(8), Some(16))
    );
    let (code, out, err) = measure(&["--resume", "--placement", "turned -40° about axis 1"]);
    assert_eq!(code, 0, "{err}");
    let v = json(&out);
    assert_eq!(
        (
            v["measured"].as_u64(),
            v["skipped"].as_u64(),
            v["elsewhere"].as_u64()
        ),
        (Some(8), Some(8), Some(8))
    );
    let (code, out, err) = measure(&["--resume", "--placement", "1"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(json(&out)["elsewhere"].as_u64(), Some(0));
    let rows = std::fs::read_to_string(run.join("measurements.csv")).unwrap();
    assert_eq!(rows.lines().count(), 1 + 24);
    // The measurements identify with the artifact file that names the placements.
    let (code, _, err) = trical(&[
        "identify",
        "--robot",
        s(&cell.join("robot.toml")),
        "--artifact",
        s(&cell.join("artifact.toml")),
        "--measurements",
        s(&run.join("measurements.csv")),
        "--out",
        s(&dir.path().join("calibrated.toml")),
    ]);
    assert_eq!(code, 0, "{err}");
}
