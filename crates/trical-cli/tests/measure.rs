//! `trical plan` → `trical measure` (simulated cell) → `trical identify`, end to end.

use crate::common;

use common::{data, s, trical};

#[test]
fn plan_measure_identify_on_the_simulated_cell() {
    let dir = tempfile::tempdir().unwrap();
    let d = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    let cell = data("cells/thesis-cell.toml");
    let robot = data("robots/kr6-r700-sixx.toml");
    let art = data("artifacts/thesis-4ball.toml");
    let (code, _, err) = trical(&[
        "plan",
        "--robot",
        robot.to_str().unwrap(),
        "--artifact",
        art.to_str().unwrap(),
        "--cell",
        cell.to_str().unwrap(),
        "--pool",
        "2000",
        "--out",
        &d("plan.json"),
    ]);
    assert_eq!(code, 0, "{err}");
    let (plan, run) = (d("plan.json"), d("run"));
    let measure = |extra: &[&str]| {
        let mut args = vec![
            "measure",
            "--cell",
            cell.to_str().unwrap(),
            "--plan",
            &plan,
            "--out",
            &run,
        ];
        args.extend_from_slice(extra);
        trical(&args)
    };
    let (code, out, err) = measure(&[]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("80 poses measured"), "{out}");
    // The same folder again without --resume is refused; with --resume nothing is redone.
    let (code, _, err) = measure(&[]);
    assert_ne!(code, 0);
    assert!(err.contains("--resume"), "{err}");
    let (code, out, err) = measure(&["--resume"]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("0 poses measured, 80 already recorded"),
        "{out}"
    );
    let (code, out, err) = trical(&[
        "identify",
        "--robot",
        robot.to_str().unwrap(),
        "--artifact",
        art.to_str().unwrap(),
        "--measurements",
        &format!("{}/measurements.csv", d("run")),
        "--out",
        &d("cal.toml"),
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let report: serde_json::Value = serde_json::from_str(&out).unwrap();
    // The simulated truth is the thesis model: a2 comes out at Table 5.1's 315.16 mm.
    let a2 = report["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "a2")
        .unwrap();
    assert!(
        (a2["identified"].as_f64().unwrap() - 315.16).abs() < 0.02,
        "{a2}"
    );
}

#[test]
fn an_unreachable_controller_is_a_device_failure_with_exit_status_3() {
    let dir = tempfile::tempdir().unwrap();
    let cell = std::fs::read_to_string(data("cells/thesis-cell.toml"))
        .unwrap()
        .replace("driver = \"sim\"", "driver = \"kukavarproxy\"")
        .replace("address = \"127.0.0.1:7000\"", "address = \"127.0.0.1:9\"")
        .replace("../robots/", &format!("{}/", data("robots").display()))
        .replace(
            "../artifacts/",
            &format!("{}/", data("artifacts").display()),
        );
    let cell_path = dir.path().join("cell.toml");
    std::fs::write(&cell_path, cell).unwrap();
    let plan = dir.path().join("plan.json");
    let (code, _, err) = trical(&[
        "plan",
        "--robot",
        data("robots/kr6-r700-sixx.toml").to_str().unwrap(),
        "--artifact",
        data("artifacts/thesis-4ball.toml").to_str().unwrap(),
        "--cell",
        cell_path.to_str().unwrap(),
        "--pool",
        "1200",
        "--per-ball",
        "3",
        "--out",
        plan.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = trical(&[
        "measure",
        "--cell",
        cell_path.to_str().unwrap(),
        "--plan",
        plan.to_str().unwrap(),
        "--out",
        dir.path().join("run").to_str().unwrap(),
    ]);
    assert_eq!(code, 3, "{err}");
    assert!(err.contains("127.0.0.1:9"), "{err}");
}

/// A plan of `per_ball` poses per ball on the thesis cell, in `dir/plan.json`.
fn small_plan(dir: &std::path::Path, per_ball: usize) -> String {
    let plan = dir.join("plan.json");
    let (code, _, err) = trical(&[
        "plan",
        "--robot",
        s(&data("robots/kr6-r700-sixx.toml")),
        "--artifact",
        s(&data("artifacts/thesis-4ball.toml")),
        "--cell",
        s(&data("cells/thesis-cell.toml")),
        "--pool",
        "1200",
        "--per-ball",
        &per_ball.to_string(),
        "--out",
        s(&plan),
    ]);
    assert_eq!(code, 0, "{err}");
    s(&plan).to_string()
}

/// `trical measure` on the simulated cell, running in the background.
fn spawn_measure(plan: &str, out: &std::path::Path, extra: &[&str]) -> std::process::Child {
    std::process::Command::new(env!("CARGO_BIN_EXE_trical"))
        .args(["measure", "--cell", s(&data("cells/thesis-cell.toml"))])
        .args(["--plan", plan, "--out", s(out)])
        .args(extra)
        .env_remove("RUST_LOG")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap()
}

/// Wait until `csv` holds at least `rows` complete rows (or the child has exited).
fn wait_for_rows(csv: &std::path::Path, rows: usize, child: &mut std::process::Child) {
    let t0 = std::time::Instant::now();
    loop {
        let n = std::fs::read_to_string(csv)
            .map(|t| t.matches('\n').count().saturating_sub(1))
            .unwrap_or(0);
        if n >= rows || child.try_wait().unwrap().is_some() {
            return;
        }
        assert!(t0.elapsed().as_secs() < 120, "no row recorded");
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
}

fn sigint(child: &std::process::Child) {
    let ok = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap()
        .success();
    assert!(ok);
}

#[cfg(unix)]
#[test]
fn ctrl_c_on_the_simulated_cell_exits_130_with_complete_rows_and_a_closed_mcap() {
    let dir = tempfile::tempdir().unwrap();
    // The thesis' 80 poses: the simulated run takes tens of milliseconds, the SIGINT has
    // to arrive before its end.
    let plan = small_plan(dir.path(), 20);
    let run = dir.path().join("run");
    let mut child = spawn_measure(&plan, &run, &[]);
    let csv = run.join("measurements.csv");
    wait_for_rows(&csv, 1, &mut child);
    sigint(&child);
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(err.contains("--resume"), "the CLI adds the flag: {err}");
    // Every row complete: the header's 12 fields and a newline.
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.ends_with('\n'));
    let rows: Vec<&str> = text.lines().skip(1).collect();
    assert!(!rows.is_empty() && rows.len() < 80, "{} rows", rows.len());
    assert!(rows.iter().all(|r| r.split(',').count() == 12), "{text}");
    // The MCAP was finished: its summary and footer read back, the last event is the stop.
    let bytes = std::fs::read(run.join("session.mcap")).unwrap();
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("a summary section");
    assert!(summary.stats.is_some_and(|s| s.message_count > 5));
    let last = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/events")
        .last()
        .unwrap();
    let ev: serde_json::Value = serde_json::from_slice(&last.data).unwrap();
    assert_eq!(ev["event"], "stopped", "{ev}");
    // Resuming completes the plan, each pose once.
    let (code, outp, err) = trical(&[
        "measure",
        "--cell",
        s(&data("cells/thesis-cell.toml")),
        "--plan",
        &plan,
        "--out",
        s(&run),
        "--resume",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        outp.contains(&format!("{} already recorded", rows.len())),
        "{outp}"
    );
    let mut idx: Vec<usize> = std::fs::read_to_string(&csv)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    idx.sort();
    assert_eq!(idx, (1..=80).collect::<Vec<_>>());
}

/// A measure on a folder another process holds exits 1, names the holder and writes
/// nothing; once the holder lets go, the same command runs. The holder is this test
/// process, taking the folder's lock as a run does: a simulated run of a plan ends within
/// milliseconds, too soon to be caught running by a second process reliably.
#[test]
fn a_measure_on_a_held_folder_exits_1_naming_the_holder() {
    let dir = tempfile::tempdir().unwrap();
    let plan = small_plan(dir.path(), 3);
    let run = dir.path().join("run");
    std::fs::create_dir_all(&run).unwrap();
    let lock = trical_io::campaign_lock::CampaignLock::acquire(&run).unwrap();
    let cell = data("cells/thesis-cell.toml");
    let args = [
        "measure",
        "--cell",
        s(&cell),
        "--plan",
        &plan,
        "--out",
        s(&run),
        "--resume",
    ];
    let (code, _, err) = trical(&args);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains(&format!("pid {}", std::process::id())),
        "{err}"
    );
    assert!(!run.join("measurements.csv").exists(), "nothing written");
    drop(lock);
    let (code, _, err) = trical(&args);
    assert_eq!(code, 0, "{err}");
    assert!(run.join("measurements.csv").exists());
}

#[test]
fn resuming_a_ball_file_that_is_not_a_campaign_exits_1_and_leaves_it_untouched() {
    let dir = tempfile::tempdir().unwrap();
    let plan = small_plan(dir.path(), 3);
    let run = dir.path().join("run");
    std::fs::create_dir_all(&run).unwrap();
    let csv = run.join("measurements.csv");
    common::simulate_balls(&csv, 3, 1);
    let before = std::fs::read(&csv).unwrap();
    let (code, _, err) = trical(&[
        "measure",
        "--cell",
        s(&data("cells/thesis-cell.toml")),
        "--plan",
        &plan,
        "--out",
        s(&run),
        "--resume",
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("pose"), "{err}");
    assert_eq!(std::fs::read(&csv).unwrap(), before, "byte-identical");
}
