//! The plan's cell-time estimate against the simulated campaign's clock: the same time
//! model, but the campaign's real centring moves and settles, so agreement is a check of
//! the estimate's assumptions; and the operator's placement trips added exactly.

mod common;

use common::{data, run_on_sim, small_plan, small_plan_on};
use trical_core::cell_layout::turned_placements;
use trical_io::campaign::{CampaignInputs, CampaignSettings};
use trical_io::cell_time::{PLACEMENT_MOVE_S, estimated_cell_time_s};
use trical_io::simcell::SimCell;

#[tokio::test]
async fn the_estimate_is_within_a_fifth_of_the_simulated_campaigns_clock() {
    let (nominal, truth, art, plan) = small_plan(5);
    for accept in [None, Some(0.2)] {
        let mut settings = CampaignSettings::default();
        settings.centering.accept_below_mm = accept;
        let estimate = estimated_cell_time_s(&plan, &nominal, &art, &settings);
        let home = plan.poses[0].approach_deg.map(f64::to_radians);
        let cell = SimCell::new(&truth, &art, home, 7);
        let dir = tempfile::tempdir().unwrap();
        let inputs = CampaignInputs::new(&plan, &nominal, &art);
        run_on_sim(&cell, &inputs, dir.path(), &settings, false)
            .await
            .unwrap();
        let simulated = cell.motion_seconds();
        assert!(
            (estimate - simulated).abs() < 0.2 * simulated,
            "accept {accept:?}: estimated {estimate:.1} s, simulated {simulated:.1} s"
        );
        // The plan file carries it.
        let file = plan.clone().with_cell_time(&nominal, &art, &settings);
        assert_eq!(file.cell_time_s, Some(estimate));
    }
}

#[test]
fn each_placement_after_the_first_adds_the_operators_trip() {
    let nominal = trical_io::read_robot(&data("robots/kr6-r700-sixx.toml")).unwrap();
    let mut art = trical_io::read_artifact(&data("artifacts/thesis-4ball.toml")).unwrap();
    art.placements = turned_placements(&nominal.base.frame(), 2, 30.0).unwrap();
    let (nominal, _, art, plan) = small_plan_on(art, 2, 1200);
    let s = CampaignSettings::default();
    let with = estimated_cell_time_s(&plan, &nominal, &art, &s);
    let mut fixed = art.clone();
    fixed.placements.clear();
    let without = estimated_cell_time_s(&plan, &nominal, &fixed, &s);
    assert!(
        (with - without - 2.0 * PLACEMENT_MOVE_S).abs() < 1e-9,
        "{with} vs {without}"
    );
}
