//! Fuzz targets of every parser of io: measurement, point and nest CSV, cell TOML,
//! plan.json, KRL files and KUKAVARPROXY literals, KUKAVARPROXY frames, Sylvac replies.
//!
//! Each runs `TRICAL_FUZZ_CASES` (default 20,000) mutated inputs in process (the
//! generator is `crates/trical-core/tests/support/fuzz.rs`) and asserts: no panic; a
//! refusal is the documented error (the `Result`'s `Err`), naming the file (and, for a
//! UTF-8 CSV, the line); an accepted value holds only finite numbers; where a format has
//! a writer, what was accepted is written back to the same bytes or values.
//! `scripts/fuzz-long` runs the same targets with 10⁶ cases.
//!
//! Not here: the joint-set CSV of `trical fk --joints` (`trical-cli/src/joints_csv.rs`)
//! is private to the binary, so it has no in-process entry point.

#[path = "../../trical-core/tests/support/fuzz.rs"]
mod fuzz;

use std::path::{Path, PathBuf};

use fuzz::{Outcome, all_finite, lossy, run};
use trical_core::{Chain, RobotModel};
use trical_io::cell::Cell;
use trical_io::krl_file;
use trical_io::kvp::{codec, krl};
use trical_io::measurements;
use trical_io::plan_file::PlanFile;
use trical_io::sylvac::protocol;

fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data")
        .join(rel)
}

fn read(rel: &str) -> Vec<u8> {
    std::fs::read(data(rel)).unwrap()
}

/// A scratch file the file-reading parsers read each case from (one per target).
struct Scratch {
    _dir: tempfile::TempDir,
    path: PathBuf,
}

impl Scratch {
    fn new(name: &str) -> Scratch {
        // In memory where there is a tmpfs: a file system write per case on a busy disk
        // costs milliseconds, 100× the parse.
        let shm = Path::new("/dev/shm");
        let dir = if shm.is_dir() {
            tempfile::Builder::new().tempdir_in(shm)
        } else {
            tempfile::tempdir()
        }
        .unwrap();
        let path = dir.path().join(name);
        Scratch { _dir: dir, path }
    }

    fn write(&self, bytes: &[u8]) -> &Path {
        std::fs::write(&self.path, bytes).unwrap();
        &self.path
    }
}

/// A refusal of a file reader: its message names the file, and the line when the file
/// is text (every content error of a text file is at a line).
fn assert_names_file_and_line(msg: &str, file: &str, input: &[u8]) {
    assert!(
        msg.contains(file),
        "the error does not name `{file}`: {msg}"
    );
    if std::str::from_utf8(input).is_ok() {
        assert!(
            msg.contains("line"),
            "the error does not name the line: {msg}"
        );
    }
}

/// Check one CSV format: the text parser (`parse`, on the input made UTF-8) and the file
/// reader (`read`, on the raw bytes) agree, refusals name the file and line, and every
/// accepted number is finite (`numbers` lists them).
fn csv_case<T>(
    input: &[u8],
    scratch: &Scratch,
    parse: impl Fn(&str) -> Result<Vec<T>, String>,
    read: impl Fn(&Path) -> Result<Vec<T>, String>,
    numbers: impl Fn(&T) -> Vec<f64>,
) -> Outcome {
    let text = lossy(input);
    let parsed = parse(&text);
    let from_file = read(scratch.write(input));
    match (&parsed, &from_file) {
        (_, Err(msg)) => {
            assert_names_file_and_line(msg, "fuzz.csv", input);
            Outcome::Refused
        }
        (Ok(p), Ok(f)) => {
            assert_eq!(p.len(), f.len(), "text and file parsers disagree");
            for row in f {
                let v = numbers(row);
                assert!(all_finite(&v), "accepted a non-finite value: {v:?}");
            }
            Outcome::Accepted
        }
        (Err(e), Ok(_)) => panic!("the file reader accepts what the text parser refuses: {e}"),
    }
}

const CSV_TOKENS: &[&[u8]] = &[
    b"ball,q1,q2,q3,q4,q5,q6,rx,ry,rz,payload_kg\n",
    b"q1,q2,q3,q4,q5,q6,x,y,z\n",
    b"x_world,y_world,z_world,x_tracker,y_tracker,z_tracker\n",
    b",notes",
    b",\"a, quoted note\"",
    b"# comment\n",
    b"5000",
    b"-360",
    b"payload_kg",
    b"ball",
    b"q1",
];

fn ball_corpus() -> Vec<Vec<u8>> {
    vec![
        b"ball,q1,q2,q3,q4,q5,q6,rx,ry,rz,payload_kg\n\
          1,12.3456,-45.0,100.25,0.5,30,-60,0.0012,-0.0008,0.0021,6.0\n\
          2,-10,-80,95,20,40,-30,0.5,-1.25,2,\n\
          # a comment\n\
          4,0,-90,90,0,30,0,0,0,0,0\n"
            .to_vec(),
        b"# from another tool\r\nball,q1,q2,q3,q4,q5,q6,rx,ry,rz,time\r\n3,1,2,3,4,5,6,0.1,0.2,0.3,12:00\r\n"
            .to_vec(),
        measurements::ball_csv(&[trical_core::BallMeasurement {
            ball: 3,
            q: [0.1, -1.2, 1.3, 0.4, 0.5, -0.6],
            r: [0.0012, -0.0008, 0.0021],
            payload_kg: Some(6.0),
        }])
        .into_bytes(),
    ]
}

#[test]
fn ball_measurement_csv() {
    let s = Scratch::new("fuzz.csv");
    let r = run("ball_csv", 11, &ball_corpus(), CSV_TOKENS, |input| {
        csv_case(
            input,
            &s,
            |t| measurements::parse_ball_csv(t).map_err(|e| format!("{e:?}")),
            |p| measurements::read_ball_csv(p).map_err(|e| e.to_string()),
            |m| {
                let mut v = m.q.to_vec();
                v.extend(m.r);
                v.extend(m.payload_kg);
                if let Some(p) = m.payload_kg {
                    assert!(p >= 0.0, "accepted a negative payload {p}");
                }
                v
            },
        )
    });
    assert!(r.accepted > 0);
}

fn point_corpus() -> Vec<Vec<u8>> {
    vec![
        b"q1,q2,q3,q4,q5,q6,x,y,z\n0,-90,90,0,30,0,500.5,-20.25,430\n10,-80,100,20,40,-30,1,2,3\n"
            .to_vec(),
        b"\xef\xbb\xbfx,y,z,q1,q2,q3,q4,q5,q6,notes\r\n1,2,3,0,0,0,0,0,0,first\r\n".to_vec(),
        measurements::point_csv(&[trical_core::PointMeasurement {
            q: [0.1, -1.2, 1.3, 0.4, 0.5, -0.6],
            xyz: [512.25, -3.5, 600.0],
        }])
        .into_bytes(),
    ]
}

#[test]
fn point_measurement_csv() {
    let s = Scratch::new("fuzz.csv");
    let r = run("point_csv", 12, &point_corpus(), CSV_TOKENS, |input| {
        csv_case(
            input,
            &s,
            |t| measurements::parse_point_csv(t).map_err(|e| format!("{e:?}")),
            |p| measurements::read_point_csv(p).map_err(|e| e.to_string()),
            |m| m.q.iter().chain(&m.xyz).copied().collect(),
        )
    });
    assert!(r.accepted > 0);
}

fn nest_corpus() -> Vec<Vec<u8>> {
    vec![
        b"# nests\nx_world,y_world,z_world,x_tracker,y_tracker,z_tracker\n1,2,3,4,5,6\n\n7,8,9,10,11,12\n-0.5,1e3,2.25,3,4,5\n"
            .to_vec(),
        b"name,x_tracker,y_tracker,z_tracker,x_world,y_world,z_world\r\nA,1,2,3,4,5,6\r\n".to_vec(),
    ]
}

#[test]
fn nest_csv() {
    let s = Scratch::new("fuzz.csv");
    let r = run("nest_csv", 13, &nest_corpus(), CSV_TOKENS, |input| {
        csv_case(
            input,
            &s,
            |t| measurements::parse_nest_csv(t).map_err(|e| format!("{e:?}")),
            |p| measurements::read_nest_csv(p).map_err(|e| e.to_string()),
            |n| n.world.iter().chain(&n.tracker).copied().collect(),
        )
    });
    assert!(r.accepted > 0);
}

fn cell_corpus() -> Vec<Vec<u8>> {
    let thesis = read("cells/thesis-cell.toml");
    let text = String::from_utf8(thesis.clone()).unwrap();
    let proxy = text
        .replace("driver = \"sim\"", "driver = \"kukavarproxy\"")
        .replace(
            "axes = [\"+x\", \"+y\", \"+z\"]",
            "axes = [\"-z\", \"+x\", \"-y\"]",
        );
    let minimal = "[robot]\ndriver = \"sim\"\nmodel = \"r.toml\"\n\
                   [probe]\nports = [\"COM3\", 'COM4', '\\\\.\\COM12']\naxes = [\"+x\", \"+y\", \"+z\"]\n\
                   [centering]\ntolerance_um = 1\nmax_step_mm = 0.5\nmax_iterations = 3\n\
                   [artifact]\nfile = '/abs/a.toml'\n\
                   [collision]\ntable_z_mm = 0\n";
    vec![thesis, proxy.into_bytes(), minimal.as_bytes().to_vec()]
}

const CELL_TOKENS: &[&[u8]] = &[
    b"[collision]\n",
    b"[[collision.boxes]]\nname = \"b\"\nmin_mm = [1, 1, 1]\nmax_mm = [0, 0, 0]\n",
    b"[[collision.capsules]]\nname = \"c\"\nframe = 99\nfrom_mm = [0, 0, 0]\nto_mm = [0, 0, 0]\nradius_mm = -1\n",
    b"max_step_mm = inf\n",
    b"max_iterations = 0\n",
    b"max_iterations = 18446744073709551616\n",
    b"baud = 4294967296\n",
    b"timeout_ms = -1\n",
    b"driver = \"sim\"\n",
    b"driver = \"kukavarproxy\"\n",
    b"ports = []\n",
    b"axes = [\"+x\", \"+x\", \"+x\"]\n",
    b"truth = \"\"\n",
    b"'''",
    b"nan",
    b"-inf",
];

#[test]
fn cell_toml() {
    let s = Scratch::new("cell.toml");
    let r = run(
        "cell_toml",
        14,
        &cell_corpus(),
        CELL_TOKENS,
        |input| match Cell::read(s.write(input)) {
            Ok(c) => {
                assert_eq!(c.probe.ports.len(), 3);
                assert_eq!(c.probe.axes.len(), 3);
                for a in &c.probe.axes {
                    assert!(protocol::Axis::parse(a).is_some(), "accepted axis `{a}`");
                }
                let k = &c.centering;
                assert!(
                    k.tolerance_um > 0.0 && k.max_step_mm > 0.0 && k.max_iterations > 0,
                    "accepted centring {k:?}"
                );
                assert!(matches!(c.robot.driver.as_str(), "sim" | "kukavarproxy"));
                assert!(c.robot.model.is_absolute() && c.artifact.file.is_absolute());
                Outcome::Accepted
            }
            Err(e) => {
                let msg = e.to_string();
                assert!(
                    msg.contains("cell.toml"),
                    "the error does not name the file: {msg}"
                );
                Outcome::Refused
            }
        },
    );
    assert!(r.accepted > 0);
}

fn plan_corpus() -> Vec<Vec<u8>> {
    let pose = |ball: u32, k: f64| trical_io::plan_file::PlannedPose {
        ball,
        probe_deg: [k, -90.0 + k, 90.0, 0.5, 30.0, -k],
        approach_deg: [k, -88.0 + k, 87.5, 0.5, 31.0, -k],
        payload_kg: (ball == 2).then_some(1.3),
    };
    let plan = PlanFile {
        predicted: None,
        robot: "KUKA KR6 R700 sixx".into(),
        pool_size: 9120,
        rejected: trical_io::plan_file::Rejected {
            joint_limits: 311,
            collision: 802,
            singular: 57,
            contact: 96,
            unreachable: 12,
        },
        observability: Some(trical_core::Observability {
            O1: 0.0123,
            O2: 1.5e-4,
            O3: 0.002,
            O4: 3.5e-7,
            O5: 1.25e-4,
        }),
        travel_s: 12.7,
        accuracy: None,
        cell_time_s: None,
        poses: vec![pose(1, 10.0), pose(2, -20.5), pose(4, 33.25)],
    };
    let compact = serde_json::to_string(&plan).unwrap();
    vec![plan.to_json().into_bytes(), compact.into_bytes()]
}

const JSON_TOKENS: &[&[u8]] = &[
    b"null",
    b"{}",
    b"[]",
    b"\"poses\": []",
    b"\"\\u0000\"",
    b"\"\\ud800\"",
    b"1e400",
    b"-1e400",
    b"{\"ball\": 1, \"probe_deg\": [0,0,0,0,0,0], \"approach_deg\": [0,0,0,0,0,0]}",
    b"[0,0,0,0,0]",
    b"[0,0,0,0,0,0,0]",
];

#[test]
fn plan_json() {
    let s = Scratch::new("plan.json");
    let r = run(
        "plan_json",
        15,
        &plan_corpus(),
        JSON_TOKENS,
        |input| match PlanFile::read(s.write(input)) {
            Ok(p) => {
                for pose in &p.poses {
                    assert!(
                        all_finite(pose.probe_deg.iter().chain(&pose.approach_deg)),
                        "accepted a non-finite pose {pose:?}"
                    );
                }
                Outcome::Accepted
            }
            Err(e) => {
                let msg = e.to_string();
                assert!(
                    msg.contains("plan.json"),
                    "the error does not name the file: {msg}"
                );
                Outcome::Refused
            }
        },
    );
    assert!(r.accepted > 0);
}

fn krl_corpus() -> Vec<Vec<u8>> {
    let program = "&ACCESS RVP\r\n\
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
    let globals = read("krl/config_globals.dat");
    let dat = "DEFDAT p\nDECL GLOBAL E6AXIS XHOME={A1 0,A2 -90,A3 90,A4 0,A5 0,A6 0}\n\
               DECL POS XP9={X 400,Y 100,Z 500,A 10,B 20,C 30}\nDECL AXIS XA={A1 1,A2 -91,A3 92,A4 3,A5 44,A6 5}\nENDDAT\n";
    vec![
        program.as_bytes().to_vec(),
        globals,
        dat.as_bytes().to_vec(),
        read("krl/trical.src"),
    ]
}

const KRL_TOKENS: &[&[u8]] = &[
    b"{",
    b"}",
    b"{E6POS: ",
    b"{E6AXIS: ",
    b"DECL E6AXIS X=",
    b"DECL GLOBAL E6POS X=",
    b"PTP ",
    b"LIN ",
    b"SPTP {A1 1,A2 2,A3 3,A4 4,A5 5,A6 6}",
    b"PTP {X 1,Y 2,Z 3,A 4,B 5,C 6}",
    b"A1 ",
    b"X ",
    b"500",
    b"-90",
    b"1e12",
    b";",
];

fn chain(rel: &str) -> Chain {
    let text = std::fs::read_to_string(data(rel)).unwrap();
    Chain::new(&RobotModel::from_toml_str(&text).unwrap())
}

/// Whether compensation rewrites the literal: a new value differs from the old by more
/// than 1e-9 (angles modulo 360°), the rule of `krl_file`'s documentation.
fn rewritten(r: &krl_file::LiteralReport) -> bool {
    let (Some(old), Some(new)) = (r.old, r.new) else {
        return false;
    };
    (0..6).any(|k| {
        let angle = r.kind == krl_file::LiteralKind::Axis || k >= 3;
        let d = if angle {
            let d = (old[k] - new[k]).rem_euclid(360.0);
            d.min(360.0 - d)
        } else {
            (old[k] - new[k]).abs()
        };
        d > 1e-9
    })
}

#[test]
fn krl_file_literals() {
    let nominal = chain("robots/kr6-r700-sixx.toml");
    let r = run("krl_file", 16, &krl_corpus(), KRL_TOKENS, |input| {
        let text = lossy(input);
        let lits = krl_file::find_literals(&text);
        let lines = text.matches('\n').count() + 1;
        for l in &lits {
            assert!((1..=lines).contains(&l.line), "line {} of {lines}", l.line);
            assert!(text.get(l.span.clone()).is_some(), "span {:?}", l.span);
            if let Ok(spans) = &l.values {
                for sp in spans {
                    assert!(text.get(sp.clone()).is_some(), "value span {sp:?}");
                }
            }
            if let Ok(v) = l.numbers(&text) {
                assert!(all_finite(&v), "accepted {v:?}");
            }
        }
        // Nothing to change: every byte is kept.
        assert_eq!(
            krl_file::rewrite(&text, &lits, &vec![None; lits.len()]),
            text
        );
        // New values: only the value spans change, to numbers that read back.
        let new: Vec<Option<[f64; 6]>> = lits
            .iter()
            .map(|l| l.numbers(&text).ok().map(|v| v.map(|x| x + 0.5)))
            .collect();
        let out = krl_file::rewrite(&text, &lits, &new);
        let relit = krl_file::find_literals(&out);
        assert_eq!(
            relit.len(),
            lits.len(),
            "rewriting changed the literals found"
        );
        // Identical models: the file comes back byte for byte (docs: KRL compensation).
        let (same, reports) = krl_file::compensate_text(&text, &nominal, &nominal);
        assert_eq!(reports.len(), lits.len());
        for rep in &reports {
            if let Some(v) = rep.new {
                assert!(all_finite(&v), "compensated to {v:?}");
            }
            assert!(rep.new.is_some() != rep.error.is_some(), "{rep:?}");
        }
        if same != text {
            let changed: Vec<&krl_file::LiteralReport> =
                reports.iter().filter(|r| rewritten(r)).collect();
            let text: Vec<String> = changed
                .iter()
                .map(|r| format!("line {} {:?}: {:?} -> {:?}", r.line, r.kind, r.old, r.new))
                .collect();
            panic!("identical models changed the file: {}", text.join("; "));
        }
        if lits.is_empty() {
            Outcome::Refused
        } else {
            Outcome::Accepted
        }
    });
    assert!(r.accepted > 0);
}

fn literal_corpus() -> Vec<Vec<u8>> {
    [
        "{E6AXIS: A1 0.0, A2 -90.0, A3 90.0, A4 0.0, A5 0.0, A6 0.0, E1 0.0}",
        "{FRAME: X 1.0, Y 0.0, Z -0.5, A 0.0, B 0.0, C 0.0}",
        "{a1 1, a2 2, a3 3, a4 4, a5 5, a6 6}",
        "{E6POS: X 679, Y 160, Z 538, A 167, B -85, C -158.5, S 2, T 10}",
        " 42 ",
        "-7",
        &krl::format_axis(&[1.5, -2.25, 3.0, 4.0, 5.0, -6.125]),
        &krl::format_frame(&[10.0, -20.0, 30.5, 0.0, -90.0, 180.0]),
    ]
    .iter()
    .map(|s| s.as_bytes().to_vec())
    .collect()
}

#[test]
fn kvp_krl_literals() {
    let r = run("kvp_literal", 17, &literal_corpus(), KRL_TOKENS, |input| {
        let text = lossy(input);
        let mut accepted = false;
        if let Ok((_, fields)) = krl::parse_struct(&text) {
            accepted = true;
            for (k, _) in &fields {
                assert_eq!(*k, k.to_ascii_uppercase());
            }
        }
        for parse in [krl::parse_axis, krl::parse_frame] {
            match parse(&text) {
                Ok(v) => {
                    assert!(all_finite(&v), "accepted {v:?}");
                    accepted = true;
                }
                Err(e) => assert!(!e.to_string().is_empty()),
            }
        }
        if krl::parse_int(&text).is_ok() {
            accepted = true;
        }
        if accepted {
            Outcome::Accepted
        } else {
            Outcome::Refused
        }
    });
    assert!(r.accepted > 0);
}

fn frame_corpus() -> Vec<Vec<u8>> {
    let mut c = vec![
        codec::encode_request(1, codec::Mode::Read, "$OV_PRO", None).unwrap(),
        codec::encode_request(2, codec::Mode::Write, "$OV_PRO", Some("10")).unwrap(),
        codec::encode_request(
            65535,
            codec::Mode::Write,
            "TRICAL_AXIS",
            Some("{E6AXIS: A1 1.0, A2 -90.0, A3 90.0, A4 0.0, A5 30.0, A6 0.0}"),
        )
        .unwrap(),
        codec::encode_reply(1, 0, b"100", true).unwrap(),
        codec::encode_reply(2, 1, b"10", false).unwrap(),
        codec::encode_reply(8, 0, b"{E6AXIS: A1 0.0}", true).unwrap(),
        codec::encode_reply(9, 0, b"", true).unwrap(),
    ];
    // Two frames in one read.
    let mut two = c[3].clone();
    two.extend_from_slice(&c[5]);
    c.push(two);
    c
}

const FRAME_TOKENS: &[&[u8]] = &[
    b"\x00\x00",
    b"\xff\xff",
    b"\x00\x01",
    b"\x00\x01\x01",
    b"\x00\x06",
    b"\x00\x03",
];

#[test]
fn kvp_frames() {
    let r = run("kvp_frames", 18, &frame_corpus(), FRAME_TOKENS, |input| {
        let mut accepted = false;
        if let Ok(rep) = codec::decode_reply(input) {
            accepted = true;
            // What decodes encodes back to the same bytes (status 0 or 1).
            if matches!(input.last(), Some(0 | 1)) {
                assert_eq!(
                    codec::encode_reply(rep.id, rep.mode, &rep.value, rep.ok).unwrap(),
                    input
                );
            }
        }
        if let Ok(req) = codec::decode_request(input) {
            accepted = true;
            // Names and values are text: bytes that are not UTF-8 come back replaced.
            let lossless = !req.name.contains('\u{fffd}')
                && !req.value.as_deref().unwrap_or("").contains('\u{fffd}');
            if lossless {
                assert_eq!(
                    codec::encode_request(req.id, req.mode, &req.name, req.value.as_deref())
                        .unwrap(),
                    input
                );
            }
        }
        // In pieces: the buffer yields whole frames and keeps the rest.
        let mut fb = codec::FrameBuffer::default();
        let cut = input.len() / 3;
        let mut total = 0;
        for chunk in [&input[..cut], &input[cut..]] {
            fb.extend(chunk);
            while let Some(f) = fb.next_frame() {
                total += f.len();
                let _ = codec::decode_reply(&f);
                let _ = codec::decode_request(&f);
            }
        }
        assert_eq!(total + fb.pending(), input.len());
        if accepted {
            Outcome::Accepted
        } else {
            Outcome::Refused
        }
    });
    assert!(r.accepted > 0);
}

fn sylvac_corpus() -> Vec<Vec<u8>> {
    [
        "+001.234\r",
        "-0.0025\r",
        " 12.5000",
        "6.350",
        "ERR0\r",
        "ERR3\r",
        "err2",
        "+001.2\r34\r-0.0025\rERR",
    ]
    .iter()
    .map(|s| s.as_bytes().to_vec())
    .collect()
}

#[test]
fn sylvac_replies() {
    let r = run(
        "sylvac",
        19,
        &sylvac_corpus(),
        &[b"ERR", b"ERR1", b"+", b"-", b"."],
        |input| {
            let mut accepted = false;
            match protocol::parse_value(&lossy(input)) {
                Ok(v) => {
                    assert!(v.is_finite(), "accepted the reading {v}");
                    accepted = true;
                }
                Err(e) => assert!(!e.to_string().is_empty()),
            }
            let mut lb = protocol::LineBuffer::default();
            for chunk in input.chunks(5) {
                lb.extend(chunk);
                while let Some(line) = lb.next_line() {
                    if let Ok(v) = protocol::parse_value(&line) {
                        assert!(v.is_finite(), "accepted the reading {v}");
                    }
                }
            }
            let _ = protocol::Axis::parse(&lossy(input));
            if accepted {
                Outcome::Accepted
            } else {
                Outcome::Refused
            }
        },
    );
    assert!(r.accepted > 0);
}
