use trical_core::RobotModel;
use trical_core::identifiable::*;

fn kr6() -> RobotModel {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/robots/kr6-r700-sixx.toml"
    ))
    .unwrap();
    RobotModel::from_toml_str(&text).unwrap()
}

#[test]
fn explore() {
    let m = kr6();
    let s = identifiable_parameters(&m, MeasurementKind::Balls, &IdentifiableOptions::default())
        .unwrap();
    println!("kept {} {:?}", s.kept.len(), s.names());
    for d in &s.dropped {
        println!("{} {:.2e} {}", d.param, d.residual, d.explain());
    }
    println!("sv {:?} cond {}", s.singular_values, s.condition_number);
}
