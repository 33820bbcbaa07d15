//! Snapshot tests (insta) of what `trical` shows its users: the shape of every `--json`
//! output (fk, ik, simulate, identify and `--batch`, validate, compensate, plan, plan
//! validation and tracker, measure, demo --short) and the human-readable tables of
//! identify, validate, plan validation and tracker, and demo --short.
//!
//! Shapes, not numbers: a JSON number becomes `<int>` or `<float>`, a string `<string>`
//! (except enumerations and file lists, kept with the temporary folder as `<tmp>`), and an
//! array whose elements share one shape is written once with its length. In the tables
//! every number becomes `#` with its decimals (`-538.006080` → `#.######`) and runs of
//! blanks one blank, so a snapshot changes when a key, a column or a line changes, not
//! when a value moves in its last digits or a platform rounds differently.
//!
//! Update after an intended change: `INSTA_UPDATE=always cargo test -p trical-cli --test
//! snapshots`, then read the `.snap` files under `tests/snapshots/`. CI sets `CI=true`, so
//! there a missing or different snapshot fails instead of being written.

use crate::common;

use common::{data, json, s, trical};
use serde_json::{Map, Value};
use std::path::Path;

/// Keys whose string values are shown as they are: enumerations and the files written.
const KEPT_STRINGS: &[&str] = &[
    "files", "out", "kind", "shoulder", "elbow", "wrist", "status",
];

/// The shape of a JSON value (see the module doc); `tmp` is replaced by `<tmp>` in the
/// strings kept.
fn shape(v: &Value, tmp: &str) -> Value {
    shape_in(v, tmp, false)
}

fn shape_in(v: &Value, tmp: &str, keep: bool) -> Value {
    match v {
        Value::Null => Value::Null,
        Value::Bool(_) => "<bool>".into(),
        Value::Number(n) if n.is_f64() => "<float>".into(),
        Value::Number(_) => "<int>".into(),
        Value::String(t) if keep => t.replace(tmp, "<tmp>").into(),
        Value::String(_) => "<string>".into(),
        Value::Array(items) => {
            let shapes: Vec<Value> = items.iter().map(|i| shape_in(i, tmp, keep)).collect();
            let same = shapes.len() >= 2 && shapes.iter().all(|x| *x == shapes[0]);
            match &shapes[..] {
                [Value::String(one), ..] if same => format!("[{one}; {}]", shapes.len()).into(),
                [first, ..] if same => {
                    Value::Array(vec![first.clone(), format!("×{}", shapes.len()).into()])
                }
                _ => Value::Array(shapes),
            }
        }
        Value::Object(o) => {
            let mut out = Map::new();
            for (k, x) in o {
                out.insert(
                    k.clone(),
                    shape_in(x, tmp, keep || KEPT_STRINGS.contains(&k.as_str())),
                );
            }
            Value::Object(out)
        }
    }
}

/// One JSON document per line (ik, compensate), as an array of shapes.
fn line_shapes(out: &str, tmp: &str) -> Value {
    shape(
        &Value::Array(out.lines().map(json).collect::<Vec<_>>()),
        tmp,
    )
}

/// A table as a snapshot: paths replaced, every number masked, blanks collapsed.
fn masked(text: &str, paths: &[(&str, &str)]) -> String {
    let mut t = text.to_string();
    for (from, to) in paths {
        t = t.replace(from, to);
    }
    t.lines()
        .map(|l| {
            mask_numbers(l)
                .split_whitespace()
                .collect::<Vec<_>>()
                .join(" ")
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// Numbers (not digits inside names such as `q1`, `kr6`) become `#`, keeping the count
/// of decimals and an exponent's place: `-0.0138` → `#.####`, `5.169e-3` → `#.###e#`.
fn mask_numbers(line: &str) -> String {
    let c: Vec<char> = line.chars().collect();
    let mut out = String::new();
    let mut i = 0;
    let word = |ch: char| ch.is_alphanumeric() || ch == '_';
    while i < c.len() {
        let prev_word = i > 0 && (word(c[i - 1]) || c[i - 1] == '.');
        let digit_at = |k: usize| c.get(k).is_some_and(char::is_ascii_digit);
        let starts =
            !prev_word && (c[i].is_ascii_digit() || (matches!(c[i], '-' | '+') && digit_at(i + 1)));
        if !starts {
            out.push(c[i]);
            i += 1;
            continue;
        }
        if matches!(c[i], '-' | '+') {
            i += 1;
        }
        while digit_at(i) {
            i += 1;
        }
        out.push('#');
        if c.get(i) == Some(&'.') && digit_at(i + 1) {
            out.push('.');
            i += 1;
            while digit_at(i) {
                out.push('#');
                i += 1;
            }
        }
        if matches!(c.get(i), Some('e' | 'E'))
            && (digit_at(i + 1) || (matches!(c.get(i + 1), Some('-' | '+')) && digit_at(i + 2)))
        {
            out.push_str("e#");
            i += 2;
            while digit_at(i) {
                i += 1;
            }
        }
    }
    out
}

#[test]
fn number_masking_keeps_names_and_decimals() {
    assert_eq!(
        mask_numbers("base_x  mm  -536.320000  5.169e-3 q1 kr6-r700 (r = +0.961) 94.1× n  10"),
        "base_x  mm  #.######  #.###e# q1 kr6-r700 (r = #.###) #.#× n  #"
    );
    let v: Value = serde_json::from_str(
        r#"{"a": [1.5, 2.0], "n": 3, "m": [[1.0, 2.0], [3.0, 4.0]], "files": ["/t/x.csv"],
            "rows": [{"k": "x"}, {"k": "y"}], "e": null, "mixed": [1, 2.5]}"#,
    )
    .unwrap();
    assert_eq!(
        shape(&v, "/t"),
        serde_json::json!({"a": "[<float>; 2]", "n": "<int>", "m": "[[<float>; 2]; 2]",
            "files": ["<tmp>/x.csv"], "rows": [{"k": "<string>"}, "×2"], "e": null,
            "mixed": ["<int>", "<float>"]})
    );
}

/// Run `trical` and require exit 0; stdout.
fn ok(args: &[&str]) -> String {
    let (code, out, err) = trical(args);
    assert_eq!(code, 0, "trical {args:?}: {err}");
    out
}

fn settings() -> insta::Settings {
    let mut st = insta::Settings::clone_current();
    st.set_prepend_module_to_snapshot(false);
    st.set_omit_expression(true);
    st
}

/// The models and data every identification snapshot uses: 80 simulated ball
/// measurements (20 per ball, seed 2) and 30 points, as the demo measures.
struct Fixture {
    dir: tempfile::TempDir,
}

impl Fixture {
    fn new() -> Fixture {
        let f = Fixture {
            dir: tempfile::tempdir().unwrap(),
        };
        common::simulate_balls(&f.path("m.csv"), 20, 2);
        common::simulate_points(&f.path("v.csv"), 30, 7);
        f
    }

    fn path(&self, name: &str) -> std::path::PathBuf {
        self.dir.path().join(name)
    }

    fn tmp(&self) -> &str {
        s(self.dir.path())
    }
}

fn nominal() -> String {
    s(&data("robots/kr6-r700-sixx.toml")).to_string()
}

fn thesis() -> String {
    s(&data("robots/kr6-r700-sixx-thesis.toml")).to_string()
}

fn artifact() -> String {
    s(&data("artifacts/thesis-4ball.toml")).to_string()
}

#[test]
fn json_shapes_of_fk_ik_and_simulate() {
    let f = Fixture::new();
    let (nominal, thesis, art) = (nominal(), thesis(), artifact());
    let st = settings();
    st.bind(|| {
        let out = ok(&[
            "fk",
            "--json",
            "--robot",
            &nominal,
            "--q",
            "0,-90,90,0,30,0",
        ]);
        insta::assert_json_snapshot!("fk_json", shape(&json(&out), f.tmp()));
        let out = ok(&[
            "ik",
            "--robot",
            &thesis,
            "--pose",
            "-100,-300,60,20,10,5",
            "--json",
        ]);
        insta::assert_json_snapshot!("ik_json", line_shapes(&out, f.tmp()));
        let out = ok(&[
            "simulate",
            "robot",
            "--nominal",
            &nominal,
            "--seed",
            "4",
            "--out",
            s(&f.path("true.toml")),
            "--json",
        ]);
        insta::assert_json_snapshot!("simulate_robot_json", shape(&json(&out), f.tmp()));
        let out = ok(&[
            "simulate",
            "balls",
            "--truth",
            &thesis,
            "--artifact",
            &art,
            "--per-ball",
            "10",
            "--seed",
            "2",
            "--out",
            s(&f.path("b.csv")),
            "--json",
        ]);
        insta::assert_json_snapshot!("simulate_balls_json", shape(&json(&out), f.tmp()));
        let out = ok(&[
            "simulate",
            "points",
            "--truth",
            &thesis,
            "--n",
            "30",
            "--out",
            s(&f.path("p.csv")),
            "--json",
        ]);
        insta::assert_json_snapshot!("simulate_points_json", shape(&json(&out), f.tmp()));
    });
}

/// `trical identify` of the nominal model from the measurements `m`, writing `out`.
fn identify_args<'a>(m: &'a str, out: &'a str, nominal: &'a str, art: &'a str) -> Vec<&'a str> {
    vec![
        "identify",
        "--robot",
        nominal,
        "--artifact",
        art,
        "--measurements",
        m,
        "--out",
        out,
    ]
}

#[test]
fn identify_validate_and_compensate() {
    let f = Fixture::new();
    let (nominal, art) = (nominal(), artifact());
    let tmp = f.tmp().to_string();
    let data_dir = s(&data("")).trim_end_matches('/').to_string();
    let paths = [(tmp.as_str(), "<tmp>"), (data_dir.as_str(), "<data>")];
    let st = settings();
    st.bind(|| {
        // The table, then the JSON report of the same run.
        let (m, cal) = (f.path("m.csv"), f.path("cal.toml"));
        let table = ok(&identify_args(s(&m), s(&cal), &nominal, &art));
        insta::assert_snapshot!("identify_table", masked(&table, &paths));
        let mut args = identify_args(s(&m), s(&cal), &nominal, &art);
        args.push("--json");
        let out = ok(&args);
        insta::assert_json_snapshot!("identify_json", shape(&json(&out), &tmp));

        let batch = f.path("batch/r1");
        std::fs::create_dir_all(&batch).unwrap();
        std::fs::copy(&nominal, batch.join("robot.toml")).unwrap();
        std::fs::copy(&art, batch.join("artifact.toml")).unwrap();
        std::fs::copy(f.path("m.csv"), batch.join("measurements.csv")).unwrap();
        let out = ok(&["identify", "--batch", s(&f.path("batch")), "--json"]);
        insta::assert_json_snapshot!("identify_batch_json", shape(&json(&out), &tmp));

        let points = f.path("v.csv");
        let v = [
            "validate",
            "--nominal",
            &nominal,
            "--calibrated",
            s(&cal),
            "--points",
            s(&points),
        ];
        let table = ok(&v);
        insta::assert_snapshot!("validate_table", masked(&table, &paths));
        let mut vj = v.to_vec();
        vj.push("--json");
        let out = ok(&vj);
        insta::assert_json_snapshot!("validate_json", shape(&json(&out), &tmp));

        std::fs::write(
            f.path("t.csv"),
            "x,y,z,alpha,beta,gamma\n-100,-300,60,20,10,5\n-120,-320,80,0,0,0\n",
        )
        .unwrap();
        let out = ok(&[
            "compensate",
            "--nominal",
            &nominal,
            "--calibrated",
            s(&cal),
            "--targets",
            s(&f.path("t.csv")),
            "--out",
            s(&f.path("fake.csv")),
            "--json",
        ]);
        insta::assert_json_snapshot!("compensate_targets_json", line_shapes(&out, &tmp));
        std::fs::write(
            f.path("p.src"),
            "DEF p( )\r\nDECL E6AXIS XH={A1 0.0,A2 -90.0,A3 90.0,A4 0.0,A5 30.0,A6 0.0}\r\n\
             PTP {X 500.0,Y 0.0,Z 430.0,A 0.0,B -10.0,C 0.0}\r\nEND\r\n",
        )
        .unwrap();
        let out = ok(&[
            "compensate",
            "--nominal",
            &nominal,
            "--calibrated",
            s(&cal),
            "--krl",
            s(&f.path("p.src")),
            "--out",
            s(&f.path("o.src")),
            "--json",
        ]);
        insta::assert_json_snapshot!("compensate_krl_json", line_shapes(&out, &tmp));
    });
}

#[test]
fn plan_and_measure_json() {
    let dir = tempfile::tempdir().unwrap();
    let tmp = s(dir.path()).to_string();
    let plan = dir.path().join("plan.json");
    let cell = data("cells/thesis-cell.toml");
    settings().bind(|| {
        let out = ok(&[
            "plan",
            "--robot",
            &nominal(),
            "--artifact",
            &artifact(),
            "--cell",
            s(&cell),
            "--pool",
            "2000",
            "--per-ball",
            "5",
            "--out",
            s(&plan),
            "--json",
        ]);
        insta::assert_json_snapshot!("plan_json", shape(&json(&out), &tmp));
        let out = ok(&[
            "measure",
            "--cell",
            s(&cell),
            "--plan",
            s(&plan),
            "--out",
            s(&dir.path().join("run")),
            "--json",
        ]);
        insta::assert_json_snapshot!("measure_json", shape(&json(&out), &tmp));
    });
}

#[test]
fn plan_validation_and_tracker_json_and_text() {
    let dir = tempfile::tempdir().unwrap();
    let tmp = s(dir.path()).to_string();
    let cell = data("cells/thesis-cell.toml");
    let out = dir.path().join("poses.csv");
    let robot = nominal();
    let run = |sub: &str, extra: &[&str], json_flag: bool| {
        let mut args = vec![
            "plan",
            sub,
            "--robot",
            &robot,
            "--cell",
            s(&cell),
            "--out",
            s(&out),
        ];
        args.extend_from_slice(extra);
        if json_flag {
            args.push("--json");
        }
        ok(&args)
    };
    let paths = [(tmp.as_str(), "<tmp>")];
    settings().bind(|| {
        let v = run("validation", &["--count", "20"], true);
        insta::assert_json_snapshot!("plan_validation_json", shape(&json(&v), &tmp));
        let v = run("validation", &["--count", "20"], false);
        insta::assert_snapshot!("plan_validation_text", masked(&v, &paths));
        let t = run("tracker", &["--count", "12", "--pool", "200"], true);
        insta::assert_json_snapshot!("plan_tracker_json", shape(&json(&t), &tmp));
        let t = run("tracker", &["--count", "12", "--pool", "200"], false);
        insta::assert_snapshot!("plan_tracker_text", masked(&t, &paths));
    });
}

#[test]
fn demo_short_table_and_json() {
    let dir = tempfile::tempdir().unwrap();
    let tmp = s(dir.path()).to_string();
    let run = |name: &str, json_flag: bool| {
        let out = dir.path().join(name);
        let mut args = vec!["demo", "--short", "--seed", "2", "--out", s(&out)];
        if json_flag {
            args.push("--json");
        }
        (ok(&args), out)
    };
    settings().bind(|| {
        let (text, out) = run("demo", false);
        let out = s(&out).to_string();
        insta::assert_snapshot!(
            "demo_short_table",
            masked(&text, &[(out.as_str(), "<out>"), (tmp.as_str(), "<tmp>")])
        );
        let (out, _) = run("demo-json", true);
        insta::assert_json_snapshot!("demo_short_json", shape(&json(&out), &tmp));
    });
    assert!(Path::new(&tmp).exists());
}
