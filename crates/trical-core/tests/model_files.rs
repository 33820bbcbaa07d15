//! Robot model files: round trips, parameters by name, and the errors of malformed files.

use crate::common;

use trical_core::params::{N_PARAMS, NAMES, THESIS_IDENTIFIED};
use trical_core::{CoreError, ParamId, RobotModel, Unit};

fn nominal_text() -> String {
    std::fs::read_to_string(common::data("robots/kr6-r700-sixx.toml")).unwrap()
}

#[test]
fn load_save_load_is_identical_for_every_shipped_model() {
    for f in [
        "robots/kr6-r700-sixx.toml",
        "robots/kr6-r700-sixx-thesis.toml",
    ] {
        let m1 = common::load(f);
        let text = m1.to_toml_string();
        let m2 = RobotModel::from_toml_str(&text).unwrap();
        assert_eq!(m1, m2, "{f}");
        assert_eq!(text, m2.to_toml_string());
    }
}

#[test]
fn shipped_models_hold_the_thesis_tables() {
    let n = common::nominal();
    let t = common::thesis();
    // Table 3.1 / 5.1 nominal and Table 5.1 identified, as typed in thesis-tables.toml.
    assert_eq!(n.get_by_name("a2").unwrap(), 315.0);
    assert_eq!(n.get_by_name("d4").unwrap(), -365.0);
    assert_eq!(n.get_by_name("theta3").unwrap(), -90.0);
    assert_eq!(n.get_by_name("base_x").unwrap(), -536.320);
    assert_eq!(t.get_by_name("a2").unwrap(), 315.16);
    assert_eq!(t.get_by_name("beta2").unwrap(), -0.005);
    assert_eq!(t.get_by_name("c5").unwrap(), -25.489e-3);
    assert_eq!(t.get_by_name("base_alpha").unwrap(), 0.254);
    assert_eq!(n.payload.mass_kg, 6.0);
    // The TCP is off the axis of joint 6.
    assert!(n.tool.xyz_mm[0].hypot(n.tool.xyz_mm[1]) > 10.0);
}

#[test]
fn parameter_vector_names_units_and_default_set() {
    assert_eq!(NAMES.len(), N_PARAMS);
    let m = common::thesis();
    for p in ParamId::all() {
        assert_eq!(ParamId::from_name(p.name()), Some(p));
    }
    assert_eq!(ParamId::parse("a2").unwrap().unit(), Unit::Mm);
    assert_eq!(ParamId::parse("alpha3").unwrap().unit(), Unit::Deg);
    assert_eq!(ParamId::parse("c5").unwrap().unit(), Unit::DegPerNm);
    assert_eq!(ParamId::parse("base_gamma").unwrap().unit(), Unit::Deg);
    assert_eq!(ParamId::parse("tool_z").unwrap().unit(), Unit::Mm);
    let ids = m.identified_parameters();
    assert_eq!(ids.len(), 31);
    assert_eq!(
        ids.iter().map(|p| p.name()).collect::<Vec<_>>(),
        THESIS_IDENTIFIED
    );
    assert_eq!(trical_core::params::thesis_model_parameters().len(), 43);
    let mut m2 = m.clone();
    m2.set_by_name("d6", -80.5).unwrap();
    assert_eq!(m2.joints[5].d_mm, -80.5);
    m2.set_by_name("tool_beta", 1.5).unwrap();
    assert_eq!(m2.tool.zyx_deg[1], 1.5);
    assert!(matches!(
        m2.set_by_name("d7", 1.0),
        Err(CoreError::UnknownParameter { .. })
    ));
    assert!(matches!(
        m2.set_by_name("a1", f64::NAN),
        Err(CoreError::NotFinite { .. })
    ));
    // Every parameter reads back what was set.
    for (k, p) in ParamId::all().enumerate() {
        m2.set_param(p, k as f64 + 0.25).unwrap();
    }
    assert_eq!(m2.parameter_vector()[7], 7.25);
}

fn expect_invalid(text: &str, field: &str) {
    match RobotModel::from_toml_str(text) {
        Err(CoreError::ModelInvalid { field: f, .. }) => assert_eq!(f, field),
        other => panic!("expected ModelInvalid for `{field}`, got {other:?}"),
    }
}

fn expect_syntax(text: &str, needle: &str) {
    match RobotModel::from_toml_str(text) {
        Err(e @ CoreError::ModelSyntax { .. }) => {
            let msg = e.to_string();
            assert!(msg.contains(needle), "`{needle}` not in: {msg}");
        }
        other => panic!("expected a syntax error mentioning `{needle}`, got {other:?}"),
    }
}

#[test]
fn malformed_files_name_the_field() {
    let good = nominal_text();
    // Not six joints.
    let five = {
        let idx = good.rfind("[[joints]]").unwrap();
        let end = good[idx..].find("\n[base]").unwrap() + idx;
        format!("{}{}", &good[..idx], &good[end..])
    };
    expect_invalid(&five, "joints");
    // Non-finite numbers.
    expect_invalid(
        &good.replacen("a_mm = 25.0", "a_mm = nan", 1),
        "joints[2].a_mm",
    );
    expect_invalid(
        &good.replacen("d_mm = -365.0", "d_mm = inf", 1),
        "joints[4].d_mm",
    );
    // Limits out of order.
    expect_invalid(
        &good.replacen(
            "limits_deg = [-190.0, 45.0]",
            "limits_deg = [45.0, -190.0]",
            1,
        ),
        "joints[2].limits_deg",
    );
    // Negative masses.
    expect_invalid(
        &good.replacen("mass_kg = 5.0", "mass_kg = -5.0", 1),
        "joints[3].mass_kg",
    );
    expect_invalid(
        &good.replacen("mass_kg = 6.0", "mass_kg = -6.0", 1),
        "payload.mass_kg",
    );
    // Zero gravity direction.
    expect_invalid(
        &good.replacen(
            "world_up = [0.0, 0.0, 1.0]",
            "world_up = [0.0, 0.0, 0.0]",
            1,
        ),
        "gravity.world_up",
    );
    // Unknown identify parameter, duplicate.
    expect_invalid(
        &format!("{good}\n[identify]\nparameters = [\"a2\", \"zeta9\"]\n"),
        "identify.parameters[1]",
    );
    expect_invalid(
        &format!("{good}\n[identify]\nparameters = [\"a2\", \"a2\"]\n"),
        "identify.parameters[1]",
    );
    // Unknown keys, wrong types, missing keys, broken syntax.
    expect_syntax(
        &good.replacen("a_mm = 25.0", "a_mm = 25.0\nlength = 3", 1),
        "length",
    );
    expect_syntax(&good.replacen("[tool]", "[tol]", 1), "tol");
    expect_syntax(&good.replacen("a_mm = 25.0", "a_mm = \"25\"", 1), "a_mm");
    expect_syntax(&good.replacen("d_mm = -80.0\n", "\n", 1), "d_mm");
    expect_syntax("name = \"x\"\n[[joints]\n", "line");
}

#[test]
fn a_model_without_optional_tables_loads_with_defaults() {
    let text = nominal_text();
    let cut = text.find("[payload]").unwrap();
    let m = RobotModel::from_toml_str(&text[..cut]).unwrap();
    assert_eq!(m.payload.mass_kg, 0.0);
    assert_eq!(m.gravity.world_up, [0.0, 0.0, 1.0]);
    // A tilted up vector is normalised.
    let tilted = text.replace("world_up = [0.0, 0.0, 1.0]", "world_up = [0.0, 0.0, 2.0]");
    assert_eq!(
        RobotModel::from_toml_str(&tilted).unwrap().gravity.world_up,
        [0.0, 0.0, 1.0]
    );
}

#[test]
fn magnitudes_beyond_the_physical_range_are_refused_naming_the_field() {
    let good = nominal_text();
    // 1e300 in world_up overflowed the norm to ∞ and normalised to NaN.
    expect_invalid(
        &good.replacen(
            "world_up = [0.0, 0.0, 1.0]",
            "world_up = [0.0, 0.0, 1e300]",
            1,
        ),
        "gravity.world_up",
    );
    expect_invalid(
        &good.replacen(
            "com_mm = [10.0, 0.0, 70.0]",
            "com_mm = [1e308, 0.0, 70.0]",
            1,
        ),
        "joints[1].com_mm",
    );
    expect_invalid(
        &good.replacen(
            "com_mm = [20.0, 0.0, -70.0]",
            "com_mm = [20.0, 0.0, -1e308]",
            1,
        ),
        "payload.com_mm",
    );
    expect_invalid(
        &good.replacen("a_mm = 25.0", "a_mm = 1e6", 1),
        "joints[2].a_mm",
    );
    expect_invalid(
        &good.replacen("mass_kg = 6.0", "mass_kg = 1e9", 1),
        "payload.mass_kg",
    );
    // Just inside the documented ranges: accepted.
    let edge = good.replacen(
        "com_mm = [10.0, 0.0, 70.0]",
        &format!(
            "com_mm = [{}, 0.0, 70.0]",
            trical_core::model::MAX_LENGTH_MM
        ),
        1,
    );
    assert!(RobotModel::from_toml_str(&edge).is_ok());
}

#[test]
fn limits_with_three_values_name_the_joint_field() {
    let good = nominal_text();
    let bad = good.replacen(
        "limits_deg = [-190.0, 45.0]",
        "limits_deg = [-190.0, 45.0, 10.0]",
        1,
    );
    expect_invalid(&bad, "joints[2].limits_deg");
    let msg = RobotModel::from_toml_str(&bad).unwrap_err().to_string();
    assert!(msg.contains("found 3"), "{msg}");
}

#[test]
fn invalid_values_name_the_file_kind() {
    let good = nominal_text();
    let e = RobotModel::from_toml_str(&good.replacen("a_mm = 25.0", "a_mm = nan", 1))
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("robot model: `joints[2].a_mm`"), "{e}");
    let art = std::fs::read_to_string(common::data("artifacts/thesis-4ball.toml")).unwrap();
    let e = trical_core::Artifact::from_toml_str(&art.replacen(
        "xyz_mm = [-79.539, -330.141, 17.531]",
        "xyz_mm = [1e308, -330.141, 17.531]",
        1,
    ))
    .unwrap_err();
    assert!(
        matches!(&e, CoreError::ModelInvalid { kind: trical_core::error::ModelKind::Artifact, field, .. } if field == "artifact.balls[0].xyz_mm"),
        "{e:?}"
    );
    assert!(e.to_string().starts_with("artifact: "), "{e}");
    let coll = trical_core::collision::CollisionModel {
        table_z_mm: 1e308,
        clearance_mm: 5.0,
        boxes: vec![],
        capsules: vec![],
    };
    let e = coll.validate().unwrap_err().to_string();
    assert!(
        e.starts_with("collision model: `collision.table_z_mm`"),
        "{e}"
    );
}

#[test]
fn joints_beyond_the_limits_by_more_than_the_margin_are_refused() {
    use trical_core::model::{JOINT_LIMIT_MARGIN_DEG, check_joints_within_limits};
    let m = common::nominal();
    let mut q = [0.0, -90f64.to_radians(), 90f64.to_radians(), 0.0, 0.0, 0.0];
    assert!(check_joints_within_limits(&m, &q, JOINT_LIMIT_MARGIN_DEG).is_ok());
    q[0] = 5000f64.to_radians();
    match check_joints_within_limits(&m, &q, JOINT_LIMIT_MARGIN_DEG) {
        Err(CoreError::JointOutsideLimits { joint: 1, .. }) => {}
        other => panic!("expected q1 outside the limits, got {other:?}"),
    }
    // Joint 3's upper limit (156° in the file) plus just under / over the margin.
    let hi = m.joints[2].limits_deg[1];
    q[0] = 0.0;
    q[2] = (hi + JOINT_LIMIT_MARGIN_DEG - 0.01).to_radians();
    assert!(check_joints_within_limits(&m, &q, JOINT_LIMIT_MARGIN_DEG).is_ok());
    q[2] = (hi + JOINT_LIMIT_MARGIN_DEG + 0.01).to_radians();
    assert!(matches!(
        check_joints_within_limits(&m, &q, JOINT_LIMIT_MARGIN_DEG),
        Err(CoreError::JointOutsideLimits { joint: 3, .. })
    ));
}

#[test]
fn simulated_counts_beyond_the_maximum_are_refused_before_allocating() {
    use trical_core::sim::{self, MAX_SIMULATED, Noise, PoseSpread};
    let m = common::nominal();
    let art = trical_core::Artifact::from_toml_str(
        &std::fs::read_to_string(common::data("artifacts/thesis-4ball.toml")).unwrap(),
    )
    .unwrap();
    for per_ball in [100_000_000, usize::MAX] {
        let e = sim::ball_measurements(&m, &art, per_ball, &PoseSpread::default(), &Noise::NONE, 0)
            .unwrap_err();
        assert!(
            matches!(e, CoreError::InvalidOption { ref name, .. } if name == "per_ball"),
            "{e:?}"
        );
    }
    let e = sim::tracker_points(&m, MAX_SIMULATED + 1, 10.0, &Noise::NONE, 0).unwrap_err();
    assert!(
        matches!(e, CoreError::InvalidOption { ref name, .. } if name == "n"),
        "{e:?}"
    );
}
