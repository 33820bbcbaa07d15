//! `trical master`: refuses the simulated probe, reports unreachable indicators as a
//! device failure naming the port.

use crate::common;

use common::{data, trical};

#[test]
fn master_refuses_sim_and_names_a_missing_port() {
    let (code, _, err) = trical(&[
        "master",
        "--cell",
        data("cells/thesis-cell.toml").to_str().unwrap(),
    ]);
    assert_eq!(code, 1);
    assert!(err.contains("mastered by construction"), "{err}");
    let dir = tempfile::tempdir().unwrap();
    let cell = std::fs::read_to_string(data("cells/thesis-cell.toml"))
        .unwrap()
        .replace("driver = \"sim\"", "driver = \"kukavarproxy\"")
        .replace("/dev/ttyUSB0", "/nonexistent/ttyTRICAL0")
        .replace("../robots/", &format!("{}/", data("robots").display()))
        .replace(
            "../artifacts/",
            &format!("{}/", data("artifacts").display()),
        );
    let p = dir.path().join("cell.toml");
    std::fs::write(&p, cell).unwrap();
    let (code, _, err) = trical(&["master", "--cell", p.to_str().unwrap()]);
    assert_eq!(code, 3, "{err}");
    assert!(err.contains("ttyTRICAL0"), "{err}");
}
