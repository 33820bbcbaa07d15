//! A whole campaign through the real protocols: `KrlRobot` over KUKAVARPROXY to the
//! virtual controller and a `SylvacProbe` of three `SylvacClient`s on the virtual
//! indicators (pseudo-terminals on unix, duplex streams otherwise), with the controller
//! dropping every connection mid-plan and a flaky indicator.

use crate::common;

use common::{check_rows, data, small_plan};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use tokio::io::{AsyncRead, AsyncWrite};
use trical_core::Artifact;
use trical_io::campaign::{self, CampaignError, CampaignSettings};
use trical_io::kvp::client::{KvpClient, KvpOptions};
use trical_io::kvp::link::{KrlOptions, KrlRobot};
use trical_io::plan_file::PlanFile;
use trical_io::simulated_cell::{CellFaults, CellOptions, SimulatedCell};
use trical_io::sylvac::client::SylvacClient;
use trical_io::sylvac::probe::SylvacProbe;
use trical_io::sylvac::protocol::Axis;

fn opts() -> CellOptions {
    CellOptions {
        time_scale: 100.0,
        // Small enough that FK(reported q)·r stays within 0.01 mm of the ball.
        repeatability_deg: 1e-4,
        faults: CellFaults {
            controller_drop_after: Some(150),
            flaky_indicator_every: Some(5),
        },
        seed: 1,
        ..CellOptions::default()
    }
}

async fn campaign_against<S>(cell: &SimulatedCell, streams: [S; 3], plan: &PlanFile) -> usize
where
    S: AsyncRead + AsyncWrite + Unpin,
{
    let client = KvpClient::connect_str(
        &cell.addr().to_string(),
        KvpOptions {
            timeout: Duration::from_secs(1),
            keepalive: None,
            first_id: 1,
        },
    )
    .await
    .unwrap();
    let mut robot = KrlRobot::new(
        client,
        KrlOptions {
            poll: Duration::from_millis(2),
            motion_timeout: Duration::from_secs(5),
        },
    )
    .await
    .unwrap();
    let [a, b, c] = streams;
    let cfg = |k: usize| {
        trical_io::sylvac::client::ClientConfig::new(format!("ind{k}"), Duration::from_millis(300))
    };
    let axes = ["+x", "+y", "+z"].map(|s| Axis::parse(s).unwrap());
    let mut probe = SylvacProbe::new(
        [
            SylvacClient::new(a, cfg(1)),
            SylvacClient::new(b, cfg(2)),
            SylvacClient::new(c, cfg(3)),
        ],
        axes,
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    // Accept-residual centring: the 0.001-mm display and the reading noise make the
    // full 0.003-mm centring a matter of luck; the measurement uses the residual anyway.
    let mut settings = CampaignSettings::default();
    settings.centering.accept_below_mm = Some(0.05);
    let nominal = trical_io::read_robot(&data("robots/kr6-r700-sixx.toml")).unwrap();
    let artifact = art();
    let inputs = campaign::CampaignInputs::new(plan, &nominal, &artifact);
    let mut sessions = 0;
    // Bounded: the client normally rides over the drop; otherwise resume once or twice.
    for attempt in 0..3 {
        sessions += 1;
        let r = campaign::run(
            &mut robot,
            &mut probe,
            &inputs,
            dir.path(),
            &settings,
            attempt > 0,
            stop.clone(),
            &mut |_| {},
        )
        .await;
        match r {
            Ok(_) => break,
            Err(CampaignError::Device { .. }) if attempt < 2 => continue,
            Err(e) => panic!("{e}"),
        }
    }
    let (truth, art) = (cell.controller().truth().clone(), art());
    check_rows(dir.path(), plan, &truth, &art, 0.05);
    assert!(
        cell.controller().stats().connections >= 2,
        "the drop happened"
    );
    assert!(cell.flaky_injections() > 0, "the flaky indicator was hit");
    sessions
}

fn art() -> Artifact {
    trical_io::read_artifact(&data("artifacts/thesis-4ball.toml")).unwrap()
}

#[cfg(unix)]
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_campaign_over_sockets_and_ptys_survives_drops_and_garbage() {
    let (_, truth, art, plan) = small_plan(3);
    let cell = SimulatedCell::start(truth, &art, opts()).await.unwrap();
    assert_eq!(cell.pty_paths().len(), 3);
    let streams = cell.pty_paths().iter().map(|p| {
        let s = trical_io::sylvac::client::SerialSettings {
            port: p.clone(),
            baud: 4800,
            timeout: Duration::from_millis(300),
        };
        trical_io::sylvac::client::open_port(&s).unwrap()
    });
    let streams: [_; 3] = streams.collect::<Vec<_>>().try_into().unwrap();
    let sessions = tokio::time::timeout(
        Duration::from_secs(30),
        campaign_against(&cell, streams, &plan),
    )
    .await
    .unwrap();
    assert!(sessions <= 3);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_campaign_over_sockets_and_duplex_survives_drops_and_garbage() {
    let (_, truth, art, plan) = small_plan(3);
    let (cell, streams) = SimulatedCell::start_in_process(truth, &art, opts())
        .await
        .unwrap();
    let sessions = tokio::time::timeout(
        Duration::from_secs(30),
        campaign_against(&cell, streams, &plan),
    )
    .await
    .unwrap();
    assert!(sessions <= 3);
}

/// Both wrappers of the one physics (`trical_core::sim::physics`) — in process behind the
/// traits and on loopback behind KUKAVARPROXY — report the same joints and the same
/// readings for the same seed and commands: bit for bit, because the commands are
/// representable in the KRL literals (3 decimals) and the physics is the same code.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn in_process_and_loopback_give_the_same_measurement_for_the_same_seed() {
    use trical_core::sim::physics::{CellPhysics, PhysicsOptions};
    use trical_io::devices::{Probe, RobotLink};
    use trical_io::sim::in_process::SimCell;

    let (_, truth, art, plan) = small_plan(3);
    let k = |v: f64| (v * 1000.0).round() / 1000.0;
    let approach = plan.poses[0].approach_deg.map(k);
    let target = plan.poses[0].probe_deg.map(k);
    let seed = 11;
    let mut sim = SimCell::with_physics(CellPhysics::new(
        &truth,
        Some(&art),
        approach,
        PhysicsOptions {
            seed,
            repeatability_deg: 1e-3,
            ..PhysicsOptions::default()
        },
    ));
    let (cell, _streams) = SimulatedCell::start_in_process(
        truth.clone(),
        &art,
        CellOptions {
            time_scale: 1000.0,
            repeatability_deg: 1e-3,
            seed,
            initial_joints: Some(approach),
            ..CellOptions::default()
        },
    )
    .await
    .unwrap();
    let client = KvpClient::connect_str(&cell.addr().to_string(), KvpOptions::default())
        .await
        .unwrap();
    let mut robot = KrlRobot::new(client, KrlOptions::default()).await.unwrap();

    sim.ptp(target, 5).await.unwrap();
    robot.ptp(target, 5).await.unwrap();
    sim.move_tool([0.5, -0.25, 1.0], 5).await.unwrap();
    robot.move_tool([0.5, -0.25, 1.0], 5).await.unwrap();

    let in_process = sim.read().await.unwrap();
    // The loopback indicators' raw readings once the arm has settled there.
    let mut loopback = cell.readings();
    for _ in 0..100 {
        if cell.controller().actual_joints() == sim.physics().unwrap().joints_actual() {
            loopback = cell.readings();
            break;
        }
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    // `$AXIS_ACT` is a KRL literal with 6 decimals: equal to that resolution.
    let (over_kvp, direct) = (robot.joints().await.unwrap(), sim.joints().await.unwrap());
    for i in 0..6 {
        assert!(
            (over_kvp[i] - direct[i]).abs() <= 5e-7,
            "A{}: {over_kvp:?} {direct:?}",
            i + 1
        );
    }
    assert_eq!(
        cell.controller().actual_joints(),
        sim.physics().unwrap().joints_actual()
    );
    assert!(in_process.iter().all(Option::is_some), "{in_process:?}");
    assert_eq!(loopback, in_process);
    // And the repeatability did act: the arm is not where the encoders say.
    assert_ne!(
        cell.controller().actual_joints(),
        cell.controller().reported_joints()
    );
}
