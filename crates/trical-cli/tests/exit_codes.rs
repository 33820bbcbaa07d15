//! Exit statuses (README "Output, logs and exit codes"): 0 ok, 1 usage or input error,
//! 2 a robot above `--fail-above` (tests/batch.rs), 3 a device or OS-level I/O failure;
//! and the logs on stderr (`-q`, `-v`, `RUST_LOG`), never on stdout.

use crate::common;

use common::{data, identify_balls, s, simulate_balls, trical};

use std::process::Command;

#[test]
fn a_file_the_os_cannot_read_or_write_exits_3() {
    let dir = tempfile::tempdir().unwrap();
    // A folder where a file should be cannot be read, whoever we are (permission bits do
    // not stop root, which CI runs as).
    let folder = dir.path().join("model.toml");
    std::fs::create_dir(&folder).unwrap();
    let (code, out, err) = trical(&["fk", "--robot", s(&folder), "--q", "0,0,0,0,0,0"]);
    assert_eq!(code, 3, "{err}");
    assert!(
        err.contains("model.toml") && err.contains("cannot read"),
        "{err}"
    );
    assert!(out.is_empty());
    // A read the kernel fails with EIO (offset 0 of our own address space is unmapped).
    if cfg!(target_os = "linux") {
        let (code, _, err) = trical(&["fk", "--robot", "/proc/self/mem", "--q", "0,0,0,0,0,0"]);
        assert_eq!(code, 3, "{err}");
    }
    // Nor written: the output name is taken by a folder.
    let (code, _, err) = trical(&[
        "simulate",
        "points",
        "--truth",
        s(&data("robots/kr6-r700-sixx-thesis.toml")),
        "--n",
        "5",
        "--out",
        s(&folder),
    ]);
    assert_eq!(code, 3, "{err}");
    assert!(err.contains("cannot write"), "{err}");
    // The same for measurement files.
    let (code, _, err) = identify_balls(&folder, &dir.path().join("cal.toml"), &[]);
    assert_eq!(code, 3, "{err}");
}

#[test]
fn malformed_or_missing_input_exits_1() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "name = \"x\"\n[[joints]]\nalpha_deg = \"ninety\"\n").unwrap();
    let (code, _, err) = trical(&["fk", "--robot", s(&bad), "--q", "0,0,0,0,0,0"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("bad.toml"), "{err}");
    // A malformed CSV row names file and line.
    let m = dir.path().join("m.csv");
    std::fs::write(
        &m,
        "ball,q1,q2,q3,q4,q5,q6,rx,ry,rz\n1,0,-90,90,0,30,x,0,0,0\n",
    )
    .unwrap();
    let (code, _, err) = identify_balls(&m, &dir.path().join("cal.toml"), &[]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("m.csv") && err.contains("line 2"), "{err}");
    // A path that does not exist is the user's to fix: 1, not 3.
    let (code, _, err) = trical(&[
        "fk",
        "--robot",
        s(&dir.path().join("missing.toml")),
        "--q",
        "0,0,0,0,0,0",
    ]);
    assert_eq!(code, 1, "{err}");
    // Usage errors are 1 (clap would say 2), help is 0.
    assert_eq!(trical(&["identify"]).0, 1);
    assert_eq!(trical(&["--no-such-flag"]).0, 1);
    assert_eq!(trical(&["fk", "-q", "-v", "--robot", "x", "--q", "0"]).0, 1);
    assert_eq!(trical(&["identify", "--help"]).0, 0);
}

#[test]
fn quiet_runs_leave_stderr_empty_and_logs_never_reach_stdout() {
    let dir = tempfile::tempdir().unwrap();
    let m = dir.path().join("m.csv");
    simulate_balls(&m, 10, 4);
    let robot = data("robots/kr6-r700-sixx.toml");
    let art = data("artifacts/thesis-4ball.toml");
    let cal = dir.path().join("cal.toml");
    let identify = |flags: &[&str]| identify_balls(&m, &cal, flags);
    let (code, out, err) = identify(&["-q"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.is_empty(), "{err}");
    assert!(out.contains("residual RMS"), "{out}");
    // By default the progress message goes to stderr, and stdout is the same result.
    let (code, out2, err) = identify(&[]);
    assert_eq!(code, 0);
    assert!(err.contains("calibrated model written to"), "{err}");
    assert_eq!(out, out2);
    // With --json stdout is exactly one JSON document, whatever the log level.
    let (_, out, err) = identify(&["--json", "-vv"]);
    serde_json::from_str::<serde_json::Value>(&out).unwrap();
    assert!(!err.is_empty());

    // The demo: -q silences its progress; RUST_LOG overrides the flags.
    let demo = dir.path().join("demo");
    let (code, out, err) = trical(&["demo", "--short", "--out", s(&demo), "-q"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.is_empty(), "{err}");
    assert!(out.contains("floor"), "{out}");
    let run = Command::new(env!("CARGO_BIN_EXE_trical"))
        .args(["identify", "--robot", s(&robot), "--artifact", s(&art)])
        .args(["--measurements", s(&m), "--out", s(&cal), "-v"])
        .env("RUST_LOG", "error")
        .output()
        .unwrap();
    assert!(run.status.success());
    assert!(
        run.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    // A failure still says so under -q.
    let (code, _, err) = trical(&[
        "fk",
        "-q",
        "--robot",
        "/nonexistent.toml",
        "--q",
        "0,0,0,0,0,0",
    ]);
    assert_eq!(code, 1);
    assert!(err.starts_with("trical: error:"), "{err}");
}

/// A file whose content is not text (binary, or text in another encoding) is the user's
/// to fix: exit 1 with the path, whichever input it is (item 8); 3 stays for the OS.
#[test]
fn binary_and_non_utf8_inputs_exit_1_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let contents: [(&str, &[u8]); 3] = [
        // An executable's first bytes: not UTF-8.
        ("binary", b"\x7fELF\x02\x01\x01\x00\x00\x00\xff\xfe\x00\x00"),
        // Latin-1 text ("é" as one byte 0xE9): not UTF-8.
        ("latin1", b"name = \"caf\xe9\"\n"),
        // NUL bytes that happen to be valid UTF-8: malformed content all the same.
        ("nul", b"\x00\x00\x00\x00"),
    ];
    for (kind, bytes) in contents {
        let robot = dir.path().join(format!("{kind}-robot.toml"));
        std::fs::write(&robot, bytes).unwrap();
        let (code, out, err) = trical(&["fk", "--robot", s(&robot), "--q", "0,0,0,0,0,0"]);
        assert_eq!(code, 1, "{kind} robot: {err}");
        assert!(err.contains(&format!("{kind}-robot.toml")), "{err}");
        assert!(out.is_empty());

        let m = dir.path().join(format!("{kind}-m.csv"));
        std::fs::write(&m, bytes).unwrap();
        let (code, _, err) = identify_balls(&m, &dir.path().join("cal.toml"), &[]);
        assert_eq!(code, 1, "{kind} measurements: {err}");
        assert!(err.contains(&format!("{kind}-m.csv")), "{err}");

        let cell = dir.path().join(format!("{kind}-cell.toml"));
        std::fs::write(&cell, bytes).unwrap();
        let (code, _, err) = trical(&["master", "--cell", s(&cell)]);
        assert_eq!(code, 1, "{kind} cell: {err}");
        assert!(err.contains(&format!("{kind}-cell.toml")), "{err}");
    }
}

/// The thesis cell with absolute paths, optionally without its `[collision]` section and
/// with another driver line.
fn thesis_cell(
    dir: &std::path::Path,
    collision: bool,
    driver: &str,
    name: &str,
) -> std::path::PathBuf {
    let text = std::fs::read_to_string(data("cells/thesis-cell.toml")).unwrap();
    let text = text
        .replace("\"../robots/", &format!("\"{}/", s(&data("robots"))))
        .replace("\"../artifacts/", &format!("\"{}/", s(&data("artifacts"))))
        .replace("driver = \"sim\"", driver);
    let text = if collision {
        text
    } else {
        text[..text.find("[collision]").unwrap()].to_string()
    };
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// `[collision]` is optional: `measure` runs without it, `plan` says it needs it (exit 1).
#[test]
fn a_cell_without_collision_measures_but_cannot_plan() {
    let dir = tempfile::tempdir().unwrap();
    let full = thesis_cell(dir.path(), true, "driver = \"sim\"", "full.toml");
    let bare = thesis_cell(dir.path(), false, "driver = \"sim\"", "bare.toml");
    let plan = dir.path().join("plan.json");
    let args = |cell: &std::path::Path| {
        vec![
            "plan".to_string(),
            "--robot".into(),
            s(&data("robots/kr6-r700-sixx.toml")).into(),
            "--artifact".into(),
            s(&data("artifacts/thesis-4ball.toml")).into(),
            "--cell".into(),
            s(cell).into(),
            "--pool".into(),
            "1200".into(),
            "--per-ball".into(),
            "3".into(),
            "--out".into(),
            s(&plan).into(),
        ]
    };
    let a = args(&bare);
    let (code, _, err) = trical(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("bare.toml") && err.contains("no [collision] section, which planning needs"),
        "{err}"
    );
    let a = args(&full);
    let (code, _, err) = trical(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(code, 0, "{err}");
    let out = dir.path().join("campaign");
    let (code, out_text, err) = trical(&[
        "measure",
        "--cell",
        s(&bare),
        "--plan",
        s(&plan),
        "--out",
        s(&out),
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let j: serde_json::Value = serde_json::from_str(&out_text).unwrap();
    assert_eq!(j["measured"], 12, "{j}");
}

/// A device that cannot be set up is a typed device error from io: exit 3, naming it.
#[test]
fn indicators_that_cannot_be_opened_exit_3_naming_the_ports() {
    let dir = tempfile::tempdir().unwrap();
    let cell = thesis_cell(dir.path(), false, "driver = \"kukavarproxy\"", "real.toml");
    let text = std::fs::read_to_string(&cell)
        .unwrap()
        .replace("/dev/ttyUSB0", "/nonexistent/tty-a");
    std::fs::write(&cell, text).unwrap();
    let (code, _, err) = trical(&["master", "--cell", s(&cell)]);
    assert_eq!(code, 3, "{err}");
    assert!(err.contains("/nonexistent/tty-a"), "{err}");
    // The simulated cell has no indicators to master: the user's to fix, 1.
    let sim = thesis_cell(dir.path(), false, "driver = \"sim\"", "sim.toml");
    let (code, _, err) = trical(&["master", "--cell", s(&sim)]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("sim.toml") && err.contains("mastered by construction"),
        "{err}"
    );
}
