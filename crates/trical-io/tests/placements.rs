//! A campaign over several placements of the artifact through the campaign runner: on
//! the simulated cell (every placement's balls stand at once) in one session, and as a
//! real cell runs it — one session per placement, the operator moving the artifact in
//! between, `--resume` carrying on — with each pose recorded exactly once and each point
//! on its placed ball.

use crate::common;

use common::{check_rows, data, run_on_sim, small_plan_on};
use trical_core::cell_layout::turned_placements;
use trical_core::{Artifact, RobotModel};
use trical_io::campaign::{self, CampaignError, CampaignInputs, CampaignSettings};
use trical_io::plan_file::PlanFile;
use trical_io::simcell::SimCell;

/// The thesis artifact with two more placements turned ±40° about axis 1, and a plan
/// of 2 poses per ball over all three.
fn placed_plan() -> (RobotModel, RobotModel, Artifact, PlanFile) {
    let nominal = trical_io::read_robot(&data("robots/kr6-r700-sixx.toml")).unwrap();
    let mut art = trical_io::read_artifact(&data("artifacts/thesis-4ball.toml")).unwrap();
    art.placements = turned_placements(&nominal.base.frame(), 2, 40.0).unwrap();
    art.validate().unwrap();
    small_plan_on(art, 2, 1200)
}

async fn session(
    cell: &SimCell,
    inputs: &CampaignInputs<'_>,
    dir: &std::path::Path,
    placement: Option<usize>,
    resume: bool,
) -> Result<campaign::Summary, CampaignError> {
    let settings = CampaignSettings {
        placement,
        ..CampaignSettings::default()
    };
    run_on_sim(cell, inputs, dir, &settings, resume).await
}

#[tokio::test]
async fn every_placement_is_measured_in_one_session_on_the_simulated_cell() {
    let (nominal, truth, art, plan) = placed_plan();
    assert_eq!(plan.poses.len(), 24);
    let dir = tempfile::tempdir().unwrap();
    let home = plan.poses[0].approach_deg.map(f64::to_radians);
    let cell = SimCell::new(&truth, &art, home, 3);
    cell.set_encoder_noise_deg(0.0);
    let inputs = CampaignInputs::new(&plan, &nominal, &art);
    let s = session(&cell, &inputs, dir.path(), None, false)
        .await
        .unwrap();
    assert_eq!((s.measured, s.elsewhere), (24, 0));
    // Each point through the true model on its ball where its placement put it.
    check_rows(dir.path(), &plan, &truth, &art, 0.01);
}

#[tokio::test]
async fn a_real_cell_measures_one_placement_per_session_and_resume_completes_the_campaign() {
    let (nominal, truth, art, plan) = placed_plan();
    let dir = tempfile::tempdir().unwrap();
    let home = plan.poses[0].approach_deg.map(f64::to_radians);
    let cell = SimCell::new(&truth, &art, home, 4);
    cell.set_encoder_noise_deg(0.0);
    let inputs = CampaignInputs::new(&plan, &nominal, &art);
    // A placement the artifact does not have is refused before anything moves.
    let e = session(&cell, &inputs, dir.path(), Some(3), false)
        .await
        .unwrap_err()
        .to_string();
    assert!(e.contains("placement 3") && e.contains("has 3"), "{e}");
    assert!(!dir.path().join("measurements.csv").exists());
    let per_placement = 8;
    let mut recorded = 0;
    for (k, resume) in [(0, false), (2, true), (1, true)] {
        let s = session(&cell, &inputs, dir.path(), Some(k), resume)
            .await
            .unwrap();
        assert_eq!(s.measured, per_placement, "placement {k}");
        assert_eq!(s.skipped, recorded, "placement {k}");
        assert_eq!(s.elsewhere, 24 - recorded - per_placement, "placement {k}");
        // The trace's time left counts this session's poses only (read back with the
        // mcap crate's reader): all of them at the start, none at the end, one fewer
        // with every recorded pose.
        let bytes = std::fs::read(&s.mcap).unwrap();
        let left: Vec<u64> = mcap::MessageStream::new(&bytes)
            .unwrap()
            .map(|m| m.unwrap())
            .filter(|m| m.channel.topic == "/progress")
            .map(|m| {
                let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
                v["left_poses"].as_u64().unwrap()
            })
            .collect();
        assert_eq!(left.first(), Some(&(per_placement as u64)), "placement {k}");
        assert_eq!(left.last(), Some(&0), "placement {k}");
        assert!(
            left.windows(2).all(|w| w[1] == w[0] || w[1] + 1 == w[0]),
            "{left:?}"
        );
        recorded += per_placement;
        let rows = trical_io::measurements::read_ball_csv(&s.csv).unwrap();
        assert_eq!(rows.len(), recorded);
        assert_eq!(
            rows.iter()
                .filter(|m| Artifact::placement_of(m.ball).0 == k)
                .count(),
            per_placement
        );
    }
    check_rows(dir.path(), &plan, &truth, &art, 0.01);
}
