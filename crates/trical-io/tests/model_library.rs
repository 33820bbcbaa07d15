//! The model library (data/robots/, made by scripts/import-model-library) is what a fresh
//! import of the published URDFs gives (skipped, with a message, where ../shared is
//! absent), and every library model loads, is exact to its URDF's chain, and carries a
//! computed `[identify]` list.

use std::path::PathBuf;

use trical_io::files::read_robot;
use trical_io::urdf::{ImportOptions, read_urdf};

const LIBRARY: [(&str, &str); 13] = [
    ("kr6r900sixx", "kuka-kr6-r900-sixx"),
    ("kr10r1100sixx", "kuka-kr10-r1100-sixx"),
    ("kr16_2", "kuka-kr16-2"),
    ("kr210l150", "kuka-kr210-l150"),
    ("irb2400", "abb-irb2400"),
    ("irb6640", "abb-irb6640"),
    ("lrmate200id", "fanuc-lrmate200id"),
    ("m10ia", "fanuc-m10ia"),
    ("m20ia", "fanuc-m20ia"),
    ("cr7ia", "fanuc-cr7ia"),
    ("ur5", "ur5"),
    ("ur5e", "ur5e"),
    ("ur10e", "ur10e"),
];

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[test]
fn every_library_model_loads_with_a_source_and_an_identify_list() {
    for (_, file) in LIBRARY {
        let p = repo().join(format!("data/robots/{file}.toml"));
        let m = read_robot(&p).unwrap_or_else(|e| panic!("{e}"));
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(
            text.contains("ROS-Industrial description"),
            "{file}: names its source"
        );
        let id = m
            .identify
            .as_ref()
            .unwrap_or_else(|| panic!("{file}: no [identify]"));
        assert!(id.parameters.len() >= 24, "{file}: {:?}", id.parameters);
    }
}

#[test]
fn the_library_is_what_the_urdfs_import_to() {
    let d = repo().join("../shared/reference/urdf");
    if !d.is_dir() {
        eprintln!(
            "skipped: {} is absent (a user's clone has no shared/)",
            d.display()
        );
        return;
    }
    for (stem, file) in LIBRARY {
        let lib = read_robot(&repo().join(format!("data/robots/{file}.toml"))).unwrap();
        let fresh = read_urdf(&d.join(format!("{stem}.urdf")), &ImportOptions::default()).unwrap();
        for (k, (a, b)) in lib
            .parameter_vector()
            .iter()
            .zip(fresh.model.parameter_vector())
            .enumerate()
        {
            assert!((a - b).abs() < 1e-12, "{file}: parameter {k}: {a} vs {b}");
        }
        for (a, b) in lib.joints.iter().zip(&fresh.model.joints) {
            assert_eq!(
                (a.mass_kg, a.com_mm, a.limits_deg),
                (b.mass_kg, b.com_mm, b.limits_deg),
                "{file}"
            );
        }
        assert_eq!(lib.identify, fresh.model.identify, "{file}");
    }
}
