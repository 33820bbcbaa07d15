//! A plan with two payloads through the campaign runner: the simulated cell changes its
//! robot's load when the plan does and every row records its payload, so each point
//! lies on its ball through the true robot *under that payload*; a real cell, which
//! cannot change weight disks itself, stops before the first change, and measures one
//! payload per session instead.

use crate::common;

use common::{data, run_on_sim, small_plan_with};
use trical_core::plan::PlanOptions;
use trical_core::{Artifact, Chain, RobotModel};
use trical_io::campaign::{self, CampaignInputs, CampaignSettings};
use trical_io::devices::{DeviceError, RobotLink};
use trical_io::measurements::read_ball_csv;
use trical_io::plan_file::PlanFile;
use trical_io::simcell::SimCell;

const PAYLOADS: [f64; 2] = [1.3, 6.0];

/// The thesis cell's models and artifact, and a plan of 3 poses per ball over both
/// payloads.
fn payload_plan() -> (RobotModel, RobotModel, Artifact, PlanFile) {
    let art = trical_io::read_artifact(&data("artifacts/thesis-4ball.toml")).unwrap();
    let o = PlanOptions {
        pool_orientations: 1200,
        per_ball: 3,
        payloads_kg: PAYLOADS.to_vec(),
        ..PlanOptions::default()
    };
    small_plan_with(art, &o)
}

#[tokio::test]
async fn the_simulated_cell_carries_each_poses_payload_and_the_rows_record_it() {
    let (nominal, truth, art, plan) = payload_plan();
    let planned: Vec<f64> = plan.poses.iter().map(|p| p.payload_kg.unwrap()).collect();
    assert!(
        PAYLOADS.iter().all(|kg| planned.contains(kg)),
        "{planned:?}"
    );
    // One change at one placement: the poses come in two runs.
    let runs = 1 + planned.windows(2).filter(|w| w[0] != w[1]).count();
    assert_eq!(runs, 2, "{planned:?}");
    let dir = tempfile::tempdir().unwrap();
    let home = plan.poses[0].approach_deg.map(f64::to_radians);
    let cell = SimCell::new(&truth, &art, home, 5);
    cell.set_encoder_noise_deg(0.0);
    let inputs = CampaignInputs::new(&plan, &nominal, &art);
    let s = run_on_sim(
        &cell,
        &inputs,
        dir.path(),
        &CampaignSettings::default(),
        false,
    )
    .await
    .unwrap();
    assert_eq!(s.measured, plan.poses.len());
    let rows = read_ball_csv(&dir.path().join("measurements.csv")).unwrap();
    let (mut own, mut other) = (0.0, 0.0);
    for (m, p) in rows.iter().zip(&plan.poses) {
        assert_eq!(m.payload_kg, p.payload_kg);
        // Independent: the truth's FK with compliance under a given payload.
        let off = |kg: f64| {
            let mut c = Chain::new(&truth);
            c.payload_mass = kg;
            let x = c.tcp(&m.q).transform_point(&nalgebra::Vector3::from(m.r));
            (x - art.centre(m.ball).unwrap()).norm()
        };
        let kg = m.payload_kg.unwrap();
        let swapped = if kg == PAYLOADS[0] {
            PAYLOADS[1]
        } else {
            PAYLOADS[0]
        };
        assert!(
            off(kg) < 0.01,
            "ball {}: {} mm under {kg} kg",
            m.ball,
            off(kg)
        );
        own += off(kg);
        other += off(swapped);
    }
    assert!(
        other > 2.0 * own,
        "under the other payload {other} vs own {own}"
    );
}

/// A robot link that cannot change the payload (the trait's default), like a real one.
struct Fixed(SimCell);

impl RobotLink for Fixed {
    async fn joints(&mut self) -> Result<[f64; 6], DeviceError> {
        self.0.joints().await
    }
    async fn ptp(&mut self, q: [f64; 6], v: u8) -> Result<(), DeviceError> {
        self.0.ptp(q, v).await
    }
    async fn move_tool(&mut self, d: [f64; 3], v: u8) -> Result<(), DeviceError> {
        self.0.move_tool(d, v).await
    }
}

#[tokio::test]
async fn a_real_cell_stops_before_a_payload_change_and_measures_one_payload_per_session() {
    let (nominal, truth, art, plan) = payload_plan();
    let dir = tempfile::tempdir().unwrap();
    let home = plan.poses[0].approach_deg.map(f64::to_radians);
    let sim = SimCell::new(&truth, &art, home, 6);
    let inputs = CampaignInputs::new(&plan, &nominal, &art);
    let run = |settings: CampaignSettings, resume: bool| {
        let (mut r, mut p) = (Fixed(sim.clone()), sim.clone());
        let inputs = &inputs;
        let dir = dir.path().to_path_buf();
        async move {
            campaign::run(
                &mut r,
                &mut p,
                inputs,
                &dir,
                &settings,
                resume,
                std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false)),
                &mut |_| {},
            )
            .await
        }
    };
    // No --payload: refused at the first pose, before it moves, naming the way out.
    let e = run(CampaignSettings::default(), false)
        .await
        .unwrap_err()
        .to_string();
    assert!(e.contains("--payload"), "{e}");
    let rows = |d: &std::path::Path| read_ball_csv(&d.join("measurements.csv")).unwrap();
    assert!(rows(dir.path()).is_empty());
    // A payload the plan does not have is refused by name.
    let e = run(
        CampaignSettings {
            payload_kg: Some(2.0),
            ..CampaignSettings::default()
        },
        true,
    )
    .await
    .unwrap_err()
    .to_string();
    assert!(e.contains("2 kg") && e.contains("1.3, 6"), "{e}");
    // One session per payload, resumed.
    let n = plan.poses.len();
    let mut done = 0;
    for kg in PAYLOADS {
        let s = run(
            CampaignSettings {
                payload_kg: Some(kg),
                ..CampaignSettings::default()
            },
            true,
        )
        .await
        .unwrap();
        let here = plan
            .poses
            .iter()
            .filter(|p| p.payload_kg == Some(kg))
            .count();
        assert_eq!(s.measured, here, "{kg} kg");
        assert_eq!(s.elsewhere, n - done - here, "{kg} kg");
        done += here;
    }
    let r = rows(dir.path());
    assert_eq!(r.len(), n);
    assert!(r.iter().all(|m| m.payload_kg.is_some()));
}
