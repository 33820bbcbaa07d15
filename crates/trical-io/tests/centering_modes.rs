//! Accept-residual mode (issue 5) against full centring in the simulated cell: it needs
//! fewer centring moves per point, and since the measurement equation uses the recorded
//! residual r ≠ 0, the calibrated model is as accurate. The full comparison (80 poses,
//! time per point) is `cargo run --release -p trical-io --example centering_modes`.

use std::path::Path;

use trical_core::observation::point_observations;
use trical_core::plan::{PlanOptions, plan};
use trical_core::sim::{self, Noise};
use trical_core::{Artifact, Observation, RobotModel};
use trical_io::cell::Cell;
use trical_io::centering::CenteringSettings;
use trical_io::plan_file::PlanFile;

fn data(rel: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data")
        .join(rel)
}

#[path = "support/centering_run.rs"]
mod centering_run;

/// Centring moves per point, the largest recorded |r| (mm) and the mean validation error
/// of the calibrated model (mm).
async fn run_mode(
    centering: CenteringSettings,
    nominal: &RobotModel,
    truth: &RobotModel,
    art: &Artifact,
    plan: &PlanFile,
    validation: &[Observation],
) -> (f64, f64, f64) {
    let r = centering_run::run_mode(centering, (nominal, truth, art), plan, validation, 11).await;
    assert_eq!(r.summary.measured, plan.poses.len());
    (r.moves_per_point(), r.worst_r(), r.validation_mean())
}

#[tokio::test]
async fn accept_residual_mode_needs_fewer_moves_and_costs_no_accuracy() {
    let nominal = trical_io::read_robot(&data("robots/kr6-r700-sixx.toml")).unwrap();
    let truth = trical_io::read_robot(&data("robots/kr6-r700-sixx-thesis.toml")).unwrap();
    let art = trical_io::read_artifact(&data("artifacts/thesis-4ball.toml")).unwrap();
    let cell = Cell::read(&data("cells/thesis-cell.toml")).unwrap();
    let o = PlanOptions {
        pool_orientations: 1500,
        per_ball: 5,
        ..PlanOptions::default()
    };
    let p = plan(
        &nominal,
        &art,
        cell.collision().unwrap(),
        &o,
        &mut |_, _, _| {},
    )
    .unwrap();
    let plan = PlanFile::new(&nominal.name, &p);
    let pts = sim::tracker_points(&truth, 200, 10.0, &Noise::NONE, 99).unwrap();
    let validation = point_observations(&pts, 1.0).unwrap();

    let full = CenteringSettings::default();
    let accept = CenteringSettings {
        accept_below_mm: Some(0.2),
        ..full
    };
    let (moves_full, r_full, err_full) =
        run_mode(full, &nominal, &truth, &art, &plan, &validation).await;
    let (moves_acc, r_acc, err_acc) =
        run_mode(accept, &nominal, &truth, &art, &plan, &validation).await;
    eprintln!(
        "full: {moves_full:.2} moves/point, max |r| {r_full:.4} mm, validation {err_full:.4} mm; \
         accept 0.2 mm: {moves_acc:.2} moves/point, max |r| {r_acc:.4} mm, validation {err_acc:.4} mm"
    );
    assert!(
        r_full < full.tolerance_mm,
        "full centring recorded |r| {r_full}"
    );
    assert!(r_acc < 0.2, "accept mode recorded |r| {r_acc}");
    assert!(
        moves_acc < moves_full,
        "accept mode {moves_acc} moves/point vs full {moves_full}"
    );
    let allowed = (0.2 * err_full).max(0.01);
    assert!(
        err_acc <= err_full + allowed,
        "accept mode validates at {err_acc:.4} mm vs full centring {err_full:.4} mm"
    );
}
