//! Fuzz targets of the model parsers of core: robot model and artifact TOML
//! (`RobotModel::from_toml_str`, `Artifact::from_toml_str`).
//!
//! Each runs `TRICAL_FUZZ_CASES` (default 20,000) mutated inputs in process (see
//! `tests/support/fuzz.rs`) and asserts: no panic; a refusal is the documented
//! `CoreError` whose message names the file kind; an accepted model has only finite
//! numbers, passes `validate`, and survives `to_toml_string` → `from_toml_str` unchanged.
//! `scripts/fuzz-long` runs the same targets with 10⁶ cases.

#[path = "support/fuzz.rs"]
mod fuzz;

use fuzz::{Outcome, all_finite, lossy, run};
use trical_core::{Artifact, RobotModel};

fn data(rel: &str) -> Vec<u8> {
    std::fs::read(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../data")
            .join(rel),
    )
    .unwrap()
}

/// The valid robot models: the two shipped files, one with an `[identify]` list and
/// without comments, one minimal (the optional tables left out).
fn robot_corpus() -> Vec<Vec<u8>> {
    let nominal = data("robots/kr6-r700-sixx.toml");
    let thesis = data("robots/kr6-r700-sixx-thesis.toml");
    let mut m = RobotModel::from_toml_str(std::str::from_utf8(&nominal).unwrap()).unwrap();
    m.identify = Some(trical_core::Identify {
        parameters: vec!["a1".into(), "d4".into(), "beta2".into(), "c2".into()],
    });
    let written = m.to_toml_string().into_bytes();
    let mut minimal = String::from(
        "name = \"min\"\nbase = { xyz_mm = [0, 0, 0], zyx_deg = [0, 0, 0] }\n\
         tool = { xyz_mm = [0, 0, 100], zyx_deg = [0, 0, 0] }\n",
    );
    for (alpha, a, d) in [
        (0, 0, 400),
        (-90, 25, 0),
        (0, 315, 0),
        (-90, 35, 365),
        (90, 0, 0),
        (-90, 0, 80),
    ] {
        minimal.push_str(&format!(
            "[[joints]]\nalpha_deg = {alpha}\na_mm = {a}\nd_mm = {d}\nlimits_deg = [-170, 170]\n"
        ));
    }
    vec![nominal, thesis, written, minimal.into_bytes()]
}

const TOML_TOKENS: &[&[u8]] = &[
    b"[[joints]]\n",
    b"[payload]\n",
    b"[gravity]\n",
    b"[identify]\n",
    b"parameters = [\"a1\", \"a1\"]\n",
    b"parameters = [\"nope\"]\n",
    b"world_up = [0.0, 0.0, 1e300]\n",
    b"world_up = [1e200, 1e200, 0]\n",
    b"world_up = [0, 0, 0]\n",
    b"limits_deg = [170.0, -170.0]\n",
    b"limits_deg = [-170.0, 170.0, 0.0]\n",
    b"max_speed_deg_s = 0\n",
    b"mass_kg = -1\n",
    b"com_mm = [1e308, 1e308, 1e308]\n",
    b"xyz_mm = [1e308, -1e308, 0]\n",
    b"nan",
    b"+nan",
    b"-inf",
    b"'''",
    b"\"\"\"",
    b"\\u0000",
    b"\\",
    b"1979-05-27T07:32:00Z",
    b"0o777",
    b"0b101",
    b"x = 1\n",
    b"name = 1\n",
    b"a.b.c = 1\n",
];

#[test]
fn robot_model_toml() {
    let corpus = robot_corpus();
    for c in &corpus {
        // A corpus of refusals would fuzz only the first few lines of the parser.
        RobotModel::from_toml_str(std::str::from_utf8(c).unwrap()).unwrap();
    }
    // Found by this target: an up vector whose norm overflows was read as [0, 0, 0].
    let nominal = std::str::from_utf8(&corpus[0]).unwrap();
    assert!(RobotModel::from_toml_str(&with_up(nominal, "[0.0, 1e300, 1e300]")).is_err());
    let r = run(
        "robot_toml",
        1,
        &corpus,
        TOML_TOKENS,
        |input| match RobotModel::from_toml_str(&lossy(input)) {
            Ok(m) => {
                check_robot(&m);
                Outcome::Accepted
            }
            Err(e) => {
                let msg = e.to_string();
                assert!(
                    msg.contains("robot"),
                    "a robot model refusal names the file kind: {msg}"
                );
                Outcome::Refused
            }
        },
    );
    assert!(r.accepted > 0, "no mutated model was accepted");
}

/// Whether `v` is a unit vector.
fn unit(v: [f64; 3]) -> bool {
    ((v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt() - 1.0).abs() < 1e-9
}

/// A robot model file with its `[gravity]` table set to `up`.
fn with_up(model: &str, up: &str) -> String {
    let mut m = RobotModel::from_toml_str(model).unwrap().to_toml_string();
    let start = m.find("world_up = ").unwrap();
    let end = start + m[start..].find('\n').unwrap();
    m.replace_range(start..end, &format!("world_up = {up}"));
    m
}

/// What an accepted model must be: finite, valid, and the same after a write and a read.
fn check_robot(m: &RobotModel) {
    assert!(
        unit(m.gravity.world_up),
        "up vector {:?}",
        m.gravity.world_up
    );
    for j in &m.joints {
        assert!(
            all_finite(
                [
                    &j.alpha_deg,
                    &j.a_mm,
                    &j.beta_deg,
                    &j.theta_offset_deg,
                    &j.d_mm,
                    &j.compliance_deg_per_nm,
                    &j.mass_kg,
                ]
                .into_iter()
                .chain(&j.limits_deg)
                .chain(&j.com_mm)
                .chain(&j.max_speed_deg_s)
            ),
            "accepted joint with a non-finite value: {j:?}"
        );
    }
    assert!(
        all_finite(
            m.base
                .xyz_mm
                .iter()
                .chain(&m.base.zyx_deg)
                .chain(&m.tool.xyz_mm)
                .chain(&m.tool.zyx_deg)
                .chain(&m.payload.com_mm)
                .chain([&m.payload.mass_kg])
                .chain(&m.gravity.world_up)
        ),
        "accepted a non-finite frame, payload or gravity: {m:?}"
    );
    let up = m.gravity.world_up;
    let norm = (up[0] * up[0] + up[1] * up[1] + up[2] * up[2]).sqrt();
    assert!(
        (norm - 1.0).abs() < 1e-9,
        "accepted gravity.world_up {up:?} is not a unit vector"
    );
    if let Err(e) = m.validate() {
        panic!("an accepted model fails its own validation: {e}");
    }
    let back = RobotModel::from_toml_str(&m.to_toml_string())
        .unwrap_or_else(|e| panic!("an accepted model does not read back: {e}"));
    assert_eq!(&back, m, "an accepted model changes in a write and read");
}

fn artifact_corpus() -> Vec<Vec<u8>> {
    let file = data("artifacts/thesis-4ball.toml");
    let a = Artifact::from_toml_str(std::str::from_utf8(&file).unwrap()).unwrap();
    let one =
        "name = \"one\"\nball_diameter_mm = 25.4\n[[balls]]\nid = 7\nxyz_mm = [1.5, -2, 3e2]\n";
    let inline = "name = \"inline\"\nball_diameter_mm = 1\nballs = [{ id = 1, xyz_mm = [0, 0, 0] }, { id = 2, xyz_mm = [1, 1, 1] }]\n";
    vec![
        file,
        a.to_toml_string().into_bytes(),
        one.as_bytes().to_vec(),
        inline.as_bytes().to_vec(),
    ]
}

const ARTIFACT_TOKENS: &[&[u8]] = &[
    b"[[balls]]\nid = 1\nxyz_mm = [0, 0, 0]\n",
    b"[[balls]]\nid = 4294967296\nxyz_mm = [0, 0, 0]\n",
    b"id = -1\n",
    b"ball_diameter_mm = 0\n",
    b"xyz_mm = [1, 2]\n",
    b"xyz_mm = [1e308, 1e308, 1e308]\n",
    b"balls = []\n",
    b"nan",
    b"-inf",
    b"'''",
];

#[test]
fn artifact_toml() {
    let corpus = artifact_corpus();
    for c in &corpus {
        Artifact::from_toml_str(std::str::from_utf8(c).unwrap()).unwrap();
    }
    let r = run(
        "artifact_toml",
        2,
        &corpus,
        ARTIFACT_TOKENS,
        |input| match Artifact::from_toml_str(&lossy(input)) {
            Ok(a) => {
                assert!(
                    a.ball_diameter_mm.is_finite() && a.ball_diameter_mm > 0.0,
                    "accepted diameter {}",
                    a.ball_diameter_mm
                );
                assert!(!a.balls.is_empty(), "accepted an artifact without balls");
                for (k, b) in a.balls.iter().enumerate() {
                    assert!(all_finite(&b.xyz_mm), "accepted ball {b:?}");
                    assert!(
                        a.balls[..k].iter().all(|o| o.id != b.id),
                        "accepted a duplicate id {}",
                        b.id
                    );
                }
                if let Err(e) = a.validate() {
                    panic!("an accepted artifact fails its own validation: {e}");
                }
                let back = Artifact::from_toml_str(&a.to_toml_string())
                    .unwrap_or_else(|e| panic!("an accepted artifact does not read back: {e}"));
                assert_eq!(back, a, "an accepted artifact changes in a write and read");
                Outcome::Accepted
            }
            Err(e) => {
                let msg = e.to_string();
                assert!(
                    msg.contains("artifact"),
                    "an artifact refusal names the file kind: {msg}"
                );
                Outcome::Refused
            }
        },
    );
    assert!(r.accepted > 0, "no mutated artifact was accepted");
}
