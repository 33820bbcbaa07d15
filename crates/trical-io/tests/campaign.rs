//! A whole campaign against the in-process simulated cell, with injected faults and
//! `--resume`: every planned point exactly once, each within tolerance of its true ball.

use crate::common;

use common::{check_rows, small_plan};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use trical_io::campaign::{self, CampaignError, CampaignInputs, CampaignSettings};
use trical_io::measurements::read_ball_csv;
use trical_io::simcell::{Faults, SimCell};

#[tokio::test]
async fn a_campaign_with_a_dropped_link_completes_with_resume() {
    let (nominal, truth, art, plan) = small_plan(3);
    let dir = tempfile::tempdir().unwrap();
    let home = plan.poses[0].approach_deg.map(f64::to_radians);
    let settings = CampaignSettings::default();
    let stop = Arc::new(AtomicBool::new(false));
    // First session: the link drops part-way.
    let cell = SimCell::new(&truth, &art, home, 1);
    // Exact encoders: every recorded row must then satisfy the measurement equation to
    // the indicators' noise (check_rows).
    cell.set_encoder_noise_deg(0.0);
    cell.set_faults(Faults {
        drop_after_calls: Some(60),
        flaky_probe_every: Some(7),
    });
    let (mut r, mut p) = (cell.clone(), cell.clone());
    let e = campaign::run(
        &mut r,
        &mut p,
        &CampaignInputs::new(&plan, &nominal, &art),
        dir.path(),
        &settings,
        false,
        stop.clone(),
        &mut |_| {},
    )
    .await
    .unwrap_err();
    let CampaignError::Device { done, total, .. } = e else {
        panic!("{e}")
    };
    assert!(done > 0 && done < total, "{done}/{total}");
    // Running again without resuming refuses to overwrite, with its own error.
    let cell2 = SimCell::new(&truth, &art, home, 2);
    cell2.set_encoder_noise_deg(0.0);
    let (mut r2, mut p2) = (cell2.clone(), cell2.clone());
    assert!(matches!(
        campaign::run(
            &mut r2,
            &mut p2,
            &CampaignInputs::new(&plan, &nominal, &art),
            dir.path(),
            &settings,
            false,
            stop.clone(),
            &mut |_| {}
        )
        .await,
        Err(CampaignError::AlreadyRecorded { .. })
    ));
    // A torn last line from the crash is tolerated.
    let csv = dir.path().join("measurements.csv");
    let mut text = std::fs::read_to_string(&csv).unwrap();
    text.push_str("99,1,0.1,0.2");
    std::fs::write(&csv, text).unwrap();
    // Second session, flaky indicator still there: resume completes.
    cell2.set_faults(Faults {
        drop_after_calls: None,
        flaky_probe_every: Some(5),
    });
    let s = campaign::run(
        &mut r2,
        &mut p2,
        &CampaignInputs::new(&plan, &nominal, &art),
        dir.path(),
        &settings,
        true,
        stop,
        &mut |_| {},
    )
    .await
    .unwrap();
    assert_eq!(s.skipped, done);
    assert_eq!(s.measured, total - done);
    assert!(dir.path().join("session.mcap").exists() && dir.path().join("session-1.mcap").exists());
    check_rows(dir.path(), &plan, &truth, &art, 0.003);
}

#[tokio::test]
async fn ctrl_c_stops_between_motions_and_keeps_what_was_measured() {
    let (nominal, truth, art, plan) = small_plan(3);
    let dir = tempfile::tempdir().unwrap();
    let cell = SimCell::new(
        &truth,
        &art,
        plan.poses[0].approach_deg.map(f64::to_radians),
        3,
    );
    cell.set_encoder_noise_deg(0.0);
    let (mut r, mut p) = (cell.clone(), cell.clone());
    let stop = Arc::new(AtomicBool::new(false));
    let stopper = stop.clone();
    let e = campaign::run(
        &mut r,
        &mut p,
        &CampaignInputs::new(&plan, &nominal, &art),
        dir.path(),
        &CampaignSettings::default(),
        false,
        stop,
        &mut |pr| {
            if pr.done >= 2 {
                stopper.store(true, std::sync::atomic::Ordering::SeqCst);
            }
        },
    )
    .await
    .unwrap_err();
    assert!(matches!(e, CampaignError::Stopped { done: 2, .. }), "{e}");
    let rows = read_ball_csv(&dir.path().join("measurements.csv")).unwrap();
    assert_eq!(rows.len(), 2);
    // The MCAP file was closed cleanly: it reads back.
    let bytes = std::fs::read(dir.path().join("session.mcap")).unwrap();
    assert!(mcap::MessageStream::new(&bytes).unwrap().count() > 5);
}
