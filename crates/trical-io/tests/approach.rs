//! Aiming by the measured model error (`CampaignSettings::correct_approach_mm`) and
//! centring with an indicator out of contact: a robot whose base is 4 mm and 0.25° from
//! where its model says, beyond what the probe catches from the plan's joints without moves out of contact.
//! Reference: the true robot (every recorded point through it lands on its ball) and the
//! same campaign without aiming.

use crate::common;

use common::{check_rows, run_on_sim, small_plan};
use trical_io::campaign::{self, CampaignError, CampaignInputs, CampaignSettings};
use trical_io::simcell::SimCell;

async fn run(
    aim: Option<f64>,
    contact_moves: usize,
) -> (Result<campaign::Summary, CampaignError>, tempfile::TempDir) {
    let (nominal, mut truth, art, plan) = small_plan(3);
    truth.base.xyz_mm[0] += 4.0;
    truth.base.zyx_deg[0] += 0.25;
    let dir = tempfile::tempdir().unwrap();
    let home = plan.poses[0].approach_deg.map(f64::to_radians);
    let cell = SimCell::new(&truth, &art, home, 5);
    cell.set_encoder_noise_deg(0.0);
    let mut settings = CampaignSettings {
        correct_approach_mm: aim,
        ..CampaignSettings::default()
    };
    settings.centering.contact_moves = contact_moves;
    let inputs = CampaignInputs::new(&plan, &nominal, &art);
    let s = run_on_sim(&cell, &inputs, dir.path(), &settings, false).await;
    if s.is_ok() {
        check_rows(dir.path(), &plan, &truth, &art, 0.01);
    }
    (s, dir)
}

#[tokio::test]
async fn aiming_by_the_measured_error_finds_every_ball_of_a_robot_far_from_its_model() {
    // The thesis' procedure: the plan's joints, stop at the first ERR3.
    let (strict, _d) = run(None, 0).await;
    let e = strict.unwrap_err().to_string();
    assert!(e.contains("not touching the ball (ERR3)"), "{e}");
    // Aimed, with contact moves: every pose recorded (check_rows: each point on its ball
    // through the true robot), in fewer centring moves than without aiming.
    let (aimed, dir) = run(Some(15.0), 8).await;
    let aimed = aimed.unwrap();
    assert_eq!(aimed.measured, 12);
    let mcap = std::fs::read(dir.path().join("session.mcap")).unwrap();
    assert!(
        mcap.windows(b"targets moved by".len())
            .any(|w| w == b"targets moved by"),
        "an aim event in the trace"
    );
    let (unaimed, _d) = run(None, 8).await;
    match unaimed {
        // Each pose still centres to 3 µm (two or three moves from 0.1 mm): a quarter
        // fewer in all, the first pose at each ball unaimed by its own error.
        Ok(s) => assert!(
            4 * aimed.centering_moves <= 3 * s.centering_moves,
            "aimed {} moves, unaimed {}",
            aimed.centering_moves,
            s.centering_moves
        ),
        Err(e) => assert!(e.to_string().contains("ERR3"), "{e}"),
    }
    // A model error beyond the bound stops the campaign before the motion, saying why.
    let (bounded, _d) = run(Some(0.5), 8).await;
    match bounded {
        Err(e) => assert!(e.to_string().contains("mm off"), "{e}"),
        Ok(s) => panic!("a 4 mm error was corrected with a 0.5 mm bound: {s:?}"),
    }
}
