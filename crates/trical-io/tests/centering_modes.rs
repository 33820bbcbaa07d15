//! Accept-residual mode (issue 5) against full centring in the simulated cell: it needs
//! fewer centring moves per point, and since the measurement equation uses the recorded
//! residual r ≠ 0, the calibrated model is as accurate. The full comparison (80 poses,
//! time per point) is `cargo run --release -p trical-io --example centering_modes`.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use trical_core::observation::{ball_observations, point_observations};
use trical_core::plan::{PlanOptions, plan};
use trical_core::sim::{self, Noise};
use trical_core::{Artifact, Chain, IdentifyOptions, Observation, RobotModel, identify};
use trical_io::campaign::{self, CampaignSettings};
use trical_io::cell::Cell;
use trical_io::centering::CenteringSettings;
use trical_io::measurements::read_ball_csv;
use trical_io::plan_file::PlanFile;
use trical_io::simcell::SimCell;

fn data(rel: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data")
        .join(rel)
}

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
    let dir = tempfile::tempdir().unwrap();
    let home = plan.poses[0].approach_deg.map(f64::to_radians);
    let cell = SimCell::new(truth, art, home, 11);
    let (mut r, mut p) = (cell.clone(), cell.clone());
    let settings = CampaignSettings {
        centering,
        ..CampaignSettings::default()
    };
    let s = campaign::run(
        &mut r,
        &mut p,
        plan,
        dir.path(),
        &settings,
        false,
        Arc::new(AtomicBool::new(false)),
        &mut |_| {},
    )
    .await
    .unwrap();
    assert_eq!(s.measured, plan.poses.len());
    let meas = read_ball_csv(&s.csv).unwrap();
    let worst_r = meas
        .iter()
        .flat_map(|m| m.r)
        .fold(0.0f64, |a, v| a.max(v.abs()));
    let obs = ball_observations(art, &meas, 0.01).unwrap();
    let opts = IdentifyOptions {
        truncate: true,
        ..IdentifyOptions::default()
    };
    let id = identify(nominal, &obs, &nominal.identified_parameters(), &opts).unwrap();
    let chain = Chain::new(&id.model);
    let mean = validation
        .iter()
        .map(|o| (chain.tcp(&o.q).p - o.target).norm())
        .sum::<f64>()
        / validation.len() as f64;
    (s.centering_moves as f64 / s.measured as f64, worst_r, mean)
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
    let p = plan(&nominal, &art, &cell.collision, &o, &mut |_, _, _| {}).unwrap();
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
