//! `trical compensate`: CSV and KRL round trips, unreachable targets reported.

use crate::common;

use common::{data, s, trical};

use trical_core::{Chain, Frame, RobotModel};
use trical_io::krl_file::{LiteralKind, find_literals};

const PROGRAM: &str = "&ACCESS RVP\r\n\
DEF trical_demo( )\r\n\
; a comment with a literal PTP {A1 1,A2 2,A3 3,A4 4,A5 5,A6 6}\r\n\
DECL E6POS XP1={X 500.0,Y 0.0,Z 430.0,A 0.0,B -10.0,C 0.0,S 2,T 10,E1 0.0,E2 0.0,E3 0.0,E4 0.0,E5 0.0,E6 0.0}\r\n\
DECL E6POS  XP2 = { x 562.5 , y -286.25,z 530,a -20,b -34,c -22.5, s 6, t 26 }   ; odd spacing\r\n\
DECL FRAME F1={X 1.0,Y 2.0,Z 3.0,A 0.0,B 0.0,C 0.0}\r\n\
DECL E6POS XP3={X 634.5,Y 0.0,Z 648.0,A 0.0,B -90.0,C 0.0,S 2,T 2} ; gimbal lock\r\n\
DECL E6AXIS XH={A1 0.0,A2 -90.0,A3 90.0,A4 0.0,A5 30.0,A6 0.0,E1 0.0}\r\n\
INI\r\n\
PTP XH\r\n\
PTP {A1 10, A2 -80,A3 100 ,A4 20,A5 40,A6 -30}  ; inline E6AXIS\r\n\
LIN XP1\r\n\
PTP_REL {A1 5}\r\n\
PTP {E6POS: X 679, Y 160, Z 538, A 167, B -85, C -158.5, S 2, T 10}\r\n\
END\r\n";

fn chain(rel: &str) -> Chain {
    let text = std::fs::read_to_string(data(rel)).unwrap();
    Chain::new(&RobotModel::from_toml_str(&text).unwrap())
}

/// The text with every literal value span cut out: what must not change.
fn skeleton(text: &str) -> String {
    let mut out = String::new();
    let mut at = 0;
    for l in find_literals(text) {
        for r in l.values.unwrap() {
            out.push_str(&text[at..r.start]);
            out.push('#');
            at = r.end;
        }
    }
    out.push_str(&text[at..]);
    out
}

fn nominal() -> String {
    s(&data("robots/kr6-r700-sixx.toml")).to_string()
}

fn thesis() -> String {
    s(&data("robots/kr6-r700-sixx-thesis.toml")).to_string()
}

/// `trical compensate --nominal <nominal> --calibrated <calibrated> <input> <path> --out
/// <out> <extra…>`: (exit code, stdout, stderr).
fn compensate(
    calibrated: &str,
    input: (&str, &std::path::Path),
    out: &std::path::Path,
    extra: &[&str],
) -> (i32, String, String) {
    let n = nominal();
    let mut args = vec![
        "compensate",
        "--nominal",
        &n,
        "--calibrated",
        calibrated,
        input.0,
        s(input.1),
        "--out",
        s(out),
    ];
    args.extend_from_slice(extra);
    trical(&args)
}

#[test]
fn krl_with_identical_models_is_byte_identical() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("p.src");
    let out = dir.path().join("o.src");
    std::fs::write(&src, PROGRAM).unwrap();
    let n = nominal();
    let (code, stdout, err) = compensate(&n, ("--krl", &src), &out, &[]);
    assert_eq!(code, 0, "{stdout}{err}");
    assert!(stdout.contains("6 target(s)"), "{stdout}");
    assert!(stdout.contains("$BASE = F0"), "{stdout}");
    assert_eq!(std::fs::read(&out).unwrap(), PROGRAM.as_bytes());
    // A Latin-1 file (not UTF-8) is kept byte for byte too.
    let mut latin1 = PROGRAM.as_bytes().to_vec();
    latin1.splice(0..0, b"; Gr\xfc\xdfe\r\n".iter().copied());
    std::fs::write(&src, &latin1).unwrap();
    let (code, stdout, err) = compensate(&n, ("--krl", &src), &out, &[]);
    assert_eq!(code, 0, "{stdout}{err}");
    assert_eq!(std::fs::read(&out).unwrap(), latin1);
}

#[test]
fn krl_with_the_calibrated_model_changes_only_the_numbers_in_literals() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("p.src");
    let out = dir.path().join("o.src");
    std::fs::write(&src, PROGRAM).unwrap();
    let (code, stdout, err) = compensate(&thesis(), ("--krl", &src), &out, &["--json"]);
    assert_eq!(code, 0, "{stdout}{err}");
    let text = std::fs::read_to_string(&out).unwrap();
    assert_ne!(text, PROGRAM);
    assert_eq!(skeleton(&text), skeleton(PROGRAM));
    let reports: Vec<serde_json::Value> = stdout
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let lits = find_literals(&text);
    assert_eq!(lits.len(), 6);
    assert_eq!(reports.len(), 6);
    let truth = chain("robots/kr6-r700-sixx-thesis.toml");
    let nom = chain("robots/kr6-r700-sixx.toml");
    let old_lits = find_literals(PROGRAM);
    for ((lit, rep), old) in lits.iter().zip(&reports).zip(&old_lits) {
        assert_eq!(rep["line"].as_u64().unwrap() as usize, lit.line);
        assert!(rep["error"].is_null(), "{rep}");
        let v = lit.numbers(&text).unwrap();
        let fake = rep["fake"].as_array().unwrap();
        for k in 0..6 {
            assert!((v[k] - fake[k].as_f64().unwrap()).abs() < 1e-6, "{rep}");
        }
        // The unmodified controller driven to the output reaches what was meant.
        let o = old.numbers(PROGRAM).unwrap();
        let pose = |v: &[f64; 6]| {
            nom.base
                * Frame::from_xyz_zyx([v[0], v[1], v[2]], [v[3], v[4], v[5]].map(f64::to_radians))
        };
        let (reached, meant) = match lit.kind {
            LiteralKind::Axis => (
                truth.tcp(&v.map(f64::to_radians)),
                nom.tcp(&o.map(f64::to_radians)),
            ),
            LiteralKind::Pose => {
                let meant = pose(&o);
                let sols = nom.ik(&pose(&v)).unwrap();
                let best = sols
                    .iter()
                    .map(|s| truth.tcp(&s.q))
                    .min_by(|a, b| a.distance(&meant).0.total_cmp(&b.distance(&meant).0))
                    .unwrap();
                (best, meant)
            }
        };
        let (dp, dr) = reached.distance(&meant);
        assert!(
            dp < 1e-4 && dr < 1e-7,
            "line {}: {dp} mm {dr} rad",
            lit.line
        );
    }
}

#[test]
fn unreachable_literal_is_reported_with_its_line_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("p.src");
    let out = dir.path().join("o.src");
    let program = PROGRAM.replace("INI\r\n", "INI\r\nPTP {X 5000,Y 0,Z 0,A 0,B 0,C 0}\r\n");
    std::fs::write(&src, &program).unwrap();
    let (code, stdout, err) = compensate(&thesis(), ("--krl", &src), &out, &[]);
    assert_eq!(code, 2, "{stdout}{err}");
    assert!(err.contains("line 10"), "{err}");
    assert!(
        stdout.contains("line 10 PTP (inline) (pose): NOT compensated"),
        "{stdout}"
    );
    assert!(!out.exists());
    let (code, _, err) = compensate(&thesis(), ("--krl", &src), &out, &["--skip-unreachable"]);
    assert_eq!(code, 2, "{err}");
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.contains("\r\nPTP {X 5000,Y 0,Z 0,A 0,B 0,C 0}\r\n"));
    assert_eq!(skeleton(&text), skeleton(&program));
}

#[test]
fn csv_targets_give_fake_poses_and_calibrated_joints() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("t.csv");
    let out = dir.path().join("o.csv");
    let truth = chain("robots/kr6-r700-sixx-thesis.toml");
    let qs = [
        [0.2, -1.3, 1.5, 0.3, 0.9, -0.2],
        [-0.5, -1.0, 1.2, -0.4, -0.7, 0.6],
        [1.0, -1.6, 1.9, 1.1, 0.5, 2.0],
    ];
    let mut text = String::from("x,y,z,alpha,beta,gamma\n");
    for q in &qs {
        let t = truth.tcp(q);
        let a = t.zyx().map(f64::to_degrees);
        text.push_str(&format!(
            "{:.12},{:.12},{:.12},{:.12},{:.12},{:.12}\n",
            t.p[0], t.p[1], t.p[2], a[0], a[1], a[2]
        ));
    }
    std::fs::write(&csv, &text).unwrap();
    let (code, stdout, err) = compensate(&thesis(), ("--targets", &csv), &out, &[]);
    assert_eq!(code, 0, "{stdout}{err}");
    let result = std::fs::read_to_string(&out).unwrap();
    let mut lines = result.lines();
    assert_eq!(
        lines.next(),
        Some("x,y,z,alpha,beta,gamma,q1,q2,q3,q4,q5,q6")
    );
    let nom = chain("robots/kr6-r700-sixx.toml");
    for (line, q) in lines.zip(&qs) {
        let v: Vec<f64> = line.split(',').map(|f| f.parse().unwrap()).collect();
        let qc: [f64; 6] = std::array::from_fn(|k| v[6 + k].to_radians());
        let (dp, dr) = truth.tcp(&qc).distance(&truth.tcp(q));
        assert!(dp < 1e-6 && dr < 1e-9, "{dp} {dr}");
        let fake = Frame::from_xyz_zyx([v[0], v[1], v[2]], [v[3], v[4], v[5]].map(f64::to_radians));
        let (dp, _) = fake.distance(&nom.tcp(&qc));
        assert!(dp < 1e-6);
    }
    // An unreachable row: reported with its line, exit 2, nothing written.
    std::fs::remove_file(&out).unwrap();
    std::fs::write(&csv, format!("{text}5000,0,0,0,0,0\n")).unwrap();
    let (code, _, err) = compensate(&thesis(), ("--targets", &csv), &out, &[]);
    assert_eq!(code, 2);
    assert!(err.contains("line 5"), "{err}");
    assert!(!out.exists());
    // A malformed row names its line.
    std::fs::write(&csv, "x,y,z,alpha,beta,gamma\n1,2,x,4,5,6\n").unwrap();
    let (code, _, err) = compensate(&thesis(), ("--targets", &csv), &out, &[]);
    assert_eq!(code, 1);
    assert!(err.contains("line 2: z `x`"), "{err}");
}

/// The KR 6 R700 sixx data sheet limits A1 to ±170°. `A1 500` is the turn-equivalent of
/// the legal 140°: it must be reported with its line and exit 2, never rewritten into
/// 140° (or any legal value), with or without `--skip-unreachable`.
#[test]
fn krl_joint_target_outside_the_limits_is_reported_not_legalised() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("p.src");
    let out = dir.path().join("o.src");
    let illegal = "DECL E6AXIS XBAD={A1 500,A2 -90,A3 90,A4 0,A5 30,A6 0}\r\n";
    let program = PROGRAM.replace("INI\r\n", &format!("INI\r\n{illegal}"));
    std::fs::write(&src, &program).unwrap();
    for calibrated in [nominal(), thesis()] {
        let (code, stdout, err) = compensate(&calibrated, ("--krl", &src), &out, &[]);
        assert_eq!(code, 2, "{stdout}{err}");
        assert!(err.contains("line 10 XBAD"), "{err}");
        assert!(err.contains("A1 = 500"), "{err}");
        assert!(
            stdout.contains("line 10 XBAD (axis): NOT compensated"),
            "{stdout}"
        );
        assert!(!out.exists());
        let (code, _, err) =
            compensate(&calibrated, ("--krl", &src), &out, &["--skip-unreachable"]);
        assert_eq!(code, 2, "{err}");
        let text = std::fs::read_to_string(&out).unwrap();
        assert!(
            text.contains(illegal),
            "the illegal literal is kept as it was"
        );
        std::fs::remove_file(&out).unwrap();
    }
    // Malformed (a field missing) is an input error: exit 1.
    let program = PROGRAM.replace("INI\r\n", "INI\r\nDECL E6AXIS XM={A1 0,A2 -90}\r\n");
    std::fs::write(&src, &program).unwrap();
    let (code, stdout, err) = compensate(&thesis(), ("--krl", &src), &out, &[]);
    assert_eq!(code, 1, "{stdout}{err}");
    assert!(err.contains("line 10 XM"), "{err}");
}

/// CSV reference joints beyond the limits (q1 = 377° for a pose reached at 17°): the row
/// is reported with its line and exit 2, not solved with the legal 17°.
#[test]
fn csv_targets_outside_the_limits_are_reported_not_legalised() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("t.csv");
    let out = dir.path().join("o.csv");
    let nom = chain("robots/kr6-r700-sixx.toml");
    let q = [17.0f64, -80.0, 100.0, 20.0, 40.0, -30.0];
    let t = nom.tcp(&q.map(f64::to_radians));
    let a = t.zyx().map(f64::to_degrees);
    let pose = format!(
        "{:.9},{:.9},{:.9},{:.9},{:.9},{:.9}",
        t.p[0], t.p[1], t.p[2], a[0], a[1], a[2]
    );
    let header = "x,y,z,alpha,beta,gamma,q1,q2,q3,q4,q5,q6\n";
    std::fs::write(&csv, format!("{header}{pose},17,-80,100,20,40,-30\n")).unwrap();
    let (code, stdout, err) = compensate(&thesis(), ("--targets", &csv), &out, &[]);
    assert_eq!(code, 0, "{stdout}{err}");
    std::fs::remove_file(&out).unwrap();
    std::fs::write(&csv, format!("{header}{pose},377,-80,100,20,40,-30\n")).unwrap();
    let (code, stdout, err) = compensate(&thesis(), ("--targets", &csv), &out, &[]);
    assert_eq!(code, 2, "{stdout}{err}");
    assert!(err.contains("line 2 row 2"), "{err}");
    assert!(err.contains("A1 = 377"), "{err}");
    assert!(!out.exists());
}
