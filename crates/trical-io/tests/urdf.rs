//! URDF import and export on the published descriptions of ../shared/reference/urdf
//! (skipped with a message where that folder is absent) and on malformed ones. pinocchio
//! checks the imported and exported kinematics against its own URDF parser in
//! tests/python/test_urdf.py; here: the chain found, the refusals, and the round trip.

use std::path::PathBuf;

use trical_io::urdf::{ImportOptions, import_urdf_str, model_to_urdf, read_urdf};

fn shared() -> Option<PathBuf> {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/reference/urdf");
    if d.is_dir() {
        Some(d)
    } else {
        eprintln!(
            "skipped: {} is absent (a user's clone has no shared/)",
            d.display()
        );
        None
    }
}

fn urdfs() -> Vec<PathBuf> {
    let Some(d) = shared() else { return vec![] };
    let mut v: Vec<PathBuf> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "urdf"))
        .collect();
    v.sort();
    v
}

#[test]
fn every_six_axis_description_imports_and_round_trips_exactly() {
    let files = urdfs();
    let mut n = 0;
    for p in &files {
        let name = p.file_stem().unwrap().to_string_lossy().to_string();
        let r = read_urdf(p, &ImportOptions::default());
        if name == "lrmate200ic5h" {
            let e = r.unwrap_err().to_string();
            assert!(
                e.contains("5 actuated joint") && e.contains("six-axis"),
                "{e}"
            );
            continue;
        }
        let imp = r.unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(imp.joints.len(), 6);
        assert_eq!(imp.tip, "tool0", "{name}");
        let back = import_urdf_str(&model_to_urdf(&imp.model), &ImportOptions::default())
            .unwrap_or_else(|e| panic!("{name} re-import: {e}"));
        assert_eq!(back.base, "world");
        assert_eq!(back.tip, "tcp");
        for (k, (a, b)) in imp
            .model
            .parameter_vector()
            .iter()
            .zip(back.model.parameter_vector())
            .enumerate()
        {
            assert!((a - b).abs() < 1e-9, "{name}: parameter {k}: {a} vs {b}");
        }
        for (ja, jb) in imp.model.joints.iter().zip(&back.model.joints) {
            assert!((ja.mass_kg - jb.mass_kg).abs() < 1e-12);
            assert!(
                ja.com_mm
                    .iter()
                    .zip(&jb.com_mm)
                    .all(|(x, y)| (x - y).abs() < 1e-9)
            );
            assert!(
                ja.limits_deg
                    .iter()
                    .zip(&jb.limits_deg)
                    .all(|(x, y)| (x - y).abs() < 1e-9)
            );
        }
        n += 1;
    }
    if !files.is_empty() {
        assert_eq!(n, 15, "15 six-axis descriptions");
    }
}

#[test]
fn masses_come_from_inertials_and_their_absence_is_said() {
    let Some(d) = shared() else { return };
    let ur = read_urdf(&d.join("ur5e.urdf"), &ImportOptions::default()).unwrap();
    // UR5e's published link masses (ur_description): shoulder 3.7, upper arm 8.393,
    // forearm 2.275, wrists 1.219, 1.219, 0.1879 kg.
    let m: Vec<f64> = ur.model.joints.iter().map(|j| j.mass_kg).collect();
    for (x, want) in m.iter().zip([3.7, 8.393, 2.275, 1.219, 1.219, 0.1879]) {
        assert!((x - want).abs() < 1e-12, "{m:?}");
    }
    assert!(ur.notes.iter().all(|n| !n.contains("no <inertial>")));
    let kr = read_urdf(&d.join("kr6r700sixx.urdf"), &ImportOptions::default()).unwrap();
    assert!(
        kr.notes.iter().any(|n| n.contains("no <inertial>")),
        "{:?}",
        kr.notes
    );
    let abb = read_urdf(&d.join("irb2400_12_155.urdf"), &ImportOptions::default()).unwrap();
    assert!(
        abb.notes
            .iter()
            .any(|n| n.contains("joint_lever_a") && n.contains("mimics `joint_3`")),
        "{:?}",
        abb.notes
    );
}

#[test]
fn base_tip_and_name_options_choose_the_chain() {
    let Some(d) = shared() else { return };
    let o = ImportOptions {
        tip: Some("flange".into()),
        name: Some("my KR6".into()),
        ..ImportOptions::default()
    };
    let imp = read_urdf(&d.join("kr6r700sixx.urdf"), &o).unwrap();
    assert_eq!(
        (imp.tip.as_str(), imp.model.name.as_str()),
        ("flange", "my KR6")
    );
    let e = read_urdf(
        &d.join("kr6r700sixx.urdf"),
        &ImportOptions {
            tip: Some("nope".into()),
            ..o.clone()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("kr6r700sixx.urdf") && e.contains("`nope` is not in the description"),
        "{e}"
    );
    let e = read_urdf(
        &d.join("kr6r700sixx.urdf"),
        &ImportOptions {
            base: Some("link_3".into()),
            ..ImportOptions::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("3 actuated joint(s) (joint_a4, joint_a5, joint_a6)"),
        "{e}"
    );
}

const HEAD: &str = r#"<robot name="t"><link name="a"/><link name="b"/>"#;

fn bad(body: &str) -> String {
    import_urdf_str(&format!("{HEAD}{body}</robot>"), &ImportOptions::default()).unwrap_err()
}

#[test]
fn malformed_descriptions_are_refused_saying_what_and_where() {
    let e = import_urdf_str("<robot><link name='a'>", &ImportOptions::default()).unwrap_err();
    assert!(e.contains("not well-formed XML"), "{e}");
    let e = import_urdf_str("<html/>", &ImportOptions::default()).unwrap_err();
    assert!(e.contains("not <robot>"), "{e}");
    let j = |kind: &str, extra: &str| {
        format!(
            "<joint name=\"j\" type=\"{kind}\"><parent link=\"a\"/><child link=\"b\"/>{extra}</joint>"
        )
    };
    assert!(
        bad(&j(
            "revolute",
            "<origin xyz=\"0 NaN 0\"/><limit lower=\"-1\" upper=\"1\" velocity=\"1\"/>"
        ))
        .contains("not a finite number")
    );
    assert!(
        bad(&j(
            "revolute",
            "<origin xyz=\"0 1e308 0\"/><limit lower=\"-1\" upper=\"1\" velocity=\"1\"/>"
        ))
        .contains("within ±100")
    );
    assert!(bad(&j("revolute", "<origin xyz=\"0 0\"/>")).contains("3 numbers expected"));
    assert!(bad(&j("revolute", "")).contains("has no <limit>"));
    let e = bad(&j(
        "prismatic",
        "<limit lower=\"0\" upper=\"1\" velocity=\"1\"/>",
    ));
    assert!(e.contains("`j` is prismatic"), "{e}");
    let e = bad(&j(
        "revolute",
        "<limit lower=\"-1\" upper=\"1\" velocity=\"1\"/><mimic joint=\"k\"/>",
    ));
    assert!(e.contains("mimics `k`"), "{e}");
    let e =
        bad("<joint name=\"j\" type=\"fixed\"><parent link=\"a\"/><child link=\"zz\"/></joint>");
    assert!(
        e.contains("line 1") && e.contains("`zz`, which is not defined"),
        "{e}"
    );
    let e = bad(&j(
        "revolute",
        "<limit lower=\"-1\" upper=\"1\" velocity=\"1\"/>",
    ));
    assert!(e.contains("1 actuated joint(s) (j)"), "{e}");
    let e = import_urdf_str(
        r#"<robot name="t"><link name="a"/><link name="a"/></robot>"#,
        &ImportOptions::default(),
    )
    .unwrap_err();
    assert!(e.contains("defined twice"), "{e}");
}
