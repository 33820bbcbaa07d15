//! `trical plan validation` and `trical plan tracker`: the files they write, their
//! determinism, and their refusals (exit 1, the file named).

use crate::common;

use common::{data, json, s, trical};

fn robot() -> String {
    s(&data("robots/kr6-r700-sixx.toml")).to_string()
}

fn cell() -> String {
    s(&data("cells/thesis-cell.toml")).to_string()
}

/// The data rows of a joint-set CSV, degrees.
fn rows(path: &std::path::Path) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("q1,q2,q3,q4,q5,q6"));
    lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect()
}

#[test]
fn validation_writes_count_rows_deterministically_per_seed() {
    let dir = tempfile::tempdir().unwrap();
    let out = |name: &str| dir.path().join(name);
    let run = |file: &str, seed: &str| {
        let (code, stdout, err) = trical(&[
            "plan",
            "validation",
            "--robot",
            &robot(),
            "--cell",
            &cell(),
            "--count",
            "50",
            "--seed",
            seed,
            "--out",
            s(&out(file)),
            "--json",
        ]);
        assert_eq!(code, 0, "{err}");
        json(&stdout)
    };
    let j = run("a.csv", "4");
    assert_eq!(j["count"], 50);
    assert!(j["rejected"]["smr_angle"].as_u64().unwrap() > 0);
    let a = rows(&out("a.csv"));
    assert_eq!(a.len(), 50);
    assert!(a.iter().all(|r| r.len() == 6));
    // q1 within the KR6's ±170° less the 5° margin.
    assert!(a.iter().all(|r| r[0].abs() <= 165.0));
    run("b.csv", "4");
    assert_eq!(
        std::fs::read(out("a.csv")).unwrap(),
        std::fs::read(out("b.csv")).unwrap()
    );
    run("c.csv", "5");
    assert_ne!(rows(&out("c.csv")), a);
    // The file is a joint-set file trical reads back (fk --joints).
    let (code, _, err) = trical(&["fk", "--robot", &robot(), "--joints", s(&out("a.csv"))]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn tracker_prints_o1_and_the_pool() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("t.csv");
    let (code, stdout, err) = trical(&[
        "plan",
        "tracker",
        "--robot",
        &robot(),
        "--cell",
        &cell(),
        "--count",
        "30",
        "--pool",
        "300",
        "--out",
        s(&out),
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let j = json(&stdout);
    assert_eq!(
        (j["count"].as_u64(), j["pool_size"].as_u64()),
        (Some(30), Some(300))
    );
    assert!(j["observability"]["O1"].as_f64().unwrap() > 0.0);
    assert_eq!(rows(&out).len(), 30);
    let (code, text, _) = trical(&[
        "plan",
        "tracker",
        "--robot",
        &robot(),
        "--cell",
        &cell(),
        "--count",
        "30",
        "--pool",
        "300",
        "--out",
        s(&out),
    ]);
    assert_eq!(code, 0);
    assert!(text.contains("pool 300 validation-like poses"), "{text}");
    assert!(text.contains("30 poses chosen by DETMAX: O1 "), "{text}");
}

#[test]
fn refusals_exit_1_naming_what_and_where() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("v.csv");
    // A cell without [tracker].
    let text = std::fs::read_to_string(cell()).unwrap();
    let (a, b) = (
        text.find("[tracker]").unwrap(),
        text.find("[collision]").unwrap(),
    );
    let bare =
        format!("{}{}", &text[..a], &text[b..]).replace("\"../", &format!("\"{}/", s(&data(""))));
    let no_tracker = dir.path().join("no-tracker.toml");
    std::fs::write(&no_tracker, bare).unwrap();
    for sub in ["validation", "tracker"] {
        let (code, _, err) = trical(&[
            "plan",
            sub,
            "--robot",
            &robot(),
            "--cell",
            s(&no_tracker),
            "--out",
            s(&out),
        ]);
        assert_eq!(code, 1, "{err}");
        assert!(
            err.contains("no-tracker.toml") && err.contains("no [tracker] section"),
            "{err}"
        );
    }
    for count in ["0", "1000000000"] {
        let (code, _, err) = trical(&[
            "plan",
            "validation",
            "--robot",
            &robot(),
            "--cell",
            &cell(),
            "--count",
            count,
            "--out",
            s(&out),
        ]);
        assert_eq!(code, 1, "{err}");
        assert!(err.contains("`count`") && err.contains(count), "{err}");
    }
    let (code, _, err) = trical(&[
        "plan",
        "tracker",
        "--robot",
        &robot(),
        "--cell",
        &cell(),
        "--count",
        "100",
        "--pool",
        "50",
        "--out",
        s(&out),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("pool"), "{err}");
    assert!(!out.exists(), "nothing is written on a refusal");
    // Mixing the probe plan's flags with a subcommand is a usage error.
    let (code, _, err) = trical(&["plan", "--artifact", "x.toml", "validation"]);
    assert_eq!(code, 1, "{err}");
}
