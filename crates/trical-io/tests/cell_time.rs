//! The plan's cell-time estimate against the simulated campaign's clock: the same time
//! model, but the campaign's real centring moves and settles, so agreement is a check of
//! the estimate's assumptions; and the operator's placement trips added exactly.

use crate::common;

use common::{data, run_on_sim, small_plan, small_plan_on};
use trical_core::cell_layout::turned_placements;
use trical_io::campaign::{CampaignInputs, CampaignSettings};
use trical_io::cell_time::{
    PLACEMENT_MOVE_S, cell_time_margin_s, estimated_cell_time_s, plan_within_budget,
};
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

/// The thesis cell's models, artifact and a planner of `k` poses per ball on it.
fn budget_inputs() -> (
    trical_core::RobotModel,
    trical_core::Artifact,
    trical_core::collision::CollisionModel,
) {
    let nominal = trical_io::read_robot(&data("robots/kr6-r700-sixx.toml")).unwrap();
    let art = trical_io::read_artifact(&data("artifacts/thesis-4ball.toml")).unwrap();
    let cell = trical_io::cell::Cell::read(&data("cells/thesis-cell.toml")).unwrap();
    (nominal, art, cell.collision().unwrap().clone())
}

fn plan_k(
    nominal: &trical_core::RobotModel,
    art: &trical_core::Artifact,
    cell: &trical_core::collision::CollisionModel,
    k: usize,
) -> trical_core::Result<trical_core::plan::Plan> {
    let o = trical_core::plan::PlanOptions {
        pool_orientations: 1200,
        per_ball: k,
        ..Default::default()
    };
    trical_core::plan::plan(nominal, art, cell, &o, &mut |_, _, _| {})
}

#[test]
fn a_budget_gets_the_most_poses_per_ball_that_fit_with_their_margin() {
    let (nominal, art, cell) = budget_inputs();
    let s = CampaignSettings::default();
    let cost = |p: &trical_core::plan::Plan| {
        let f = trical_io::plan_file::PlanFile::new(&nominal.name, p);
        estimated_cell_time_s(&f, &nominal, &art, &s) + cell_time_margin_s(&f, &s)
    };
    // A budget between the costs of 6 and 7 poses per ball, measured by planning both
    // directly: the search must land on 6, from a first guess on either side.
    let (six, seven) = (
        cost(&plan_k(&nominal, &art, &cell, 6).unwrap()),
        cost(&plan_k(&nominal, &art, &cell, 7).unwrap()),
    );
    assert!(six < seven, "{six} {seven}");
    let budget = 0.5 * (six + seven);
    for guess in [2, 20] {
        let mut calls = 0;
        let (p, k) = plan_within_budget(budget, guess, &nominal, &art, &s, &mut |k| {
            calls += 1;
            plan_k(&nominal, &art, &cell, k)
        })
        .unwrap();
        assert_eq!(k, 6, "first guess {guess}");
        assert_eq!(p.poses.len(), 6 * art.balls.len());
        assert!(cost(&p) <= budget);
        assert!(calls <= 5, "first guess {guess}: {calls} plans");
    }
}

#[test]
fn a_budget_that_is_not_a_time_or_holds_no_pose_is_refused_by_name() {
    let (nominal, art, cell) = budget_inputs();
    let s = CampaignSettings::default();
    for bad in [f64::NAN, 0.0, -60.0, f64::INFINITY, 1e308 * 60.0] {
        let e = plan_within_budget(bad, 20, &nominal, &art, &s, &mut |k| {
            plan_k(&nominal, &art, &cell, k)
        })
        .unwrap_err()
        .to_string();
        assert!(e.contains("budget") && e.contains("min"), "{bad}: {e}");
    }
    let e = plan_within_budget(10.0, 20, &nominal, &art, &s, &mut |k| {
        plan_k(&nominal, &art, &cell, k)
    })
    .unwrap_err()
    .to_string();
    assert!(e.contains("cannot hold the fewest poses"), "{e}");
}

#[test]
fn each_payload_change_adds_the_operators_disk_change() {
    let (nominal, _, art, mut plan) = small_plan(3);
    let s = CampaignSettings::default();
    let without = estimated_cell_time_s(&plan, &nominal, &art, &s);
    // 12 poses: two changes in the order 1.3, 1.3, 6, 6, 6, 1.3, …
    for (i, p) in plan.poses.iter_mut().enumerate() {
        p.payload_kg = Some(if (2..5).contains(&i) { 6.0 } else { 1.3 });
    }
    let with = estimated_cell_time_s(&plan, &nominal, &art, &s);
    assert!(
        (with - without - 2.0 * trical_io::cell_time::PAYLOAD_CHANGE_S).abs() < 1e-9,
        "{with} vs {without}"
    );
}
