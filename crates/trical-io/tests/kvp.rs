//! The KUKAVARPROXY client and the KRL link against the virtual controller: protocol
//! quirks, recovery from injected faults, and motions of the simulated robot.

use std::path::Path;
use std::time::Duration;

use trical_io::devices::{DeviceError, RobotLink};
use trical_io::kvp::client::{KvpClient, KvpError, KvpOptions};
use trical_io::kvp::krl::parse_axis;
use trical_io::kvp::link::{KrlOptions, KrlRobot};
use trical_io::kvp::virtual_controller::{Fault, VcOptions, VirtualController};

fn truth() -> trical_core::RobotModel {
    let p =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/robots/kr6-r700-sixx-thesis.toml");
    trical_io::read_robot(&p).unwrap()
}

/// A pose away from singularities.
const HOME: [f64; 6] = [10.0, -80.0, 85.0, 20.0, 40.0, 30.0];

fn fast() -> VcOptions {
    VcOptions {
        time_scale: 1000.0,
        initial_joints: HOME,
        ..VcOptions::default()
    }
}

async fn start(opts: VcOptions) -> VirtualController {
    VirtualController::start(truth(), opts).await.unwrap()
}

fn client_opts() -> KvpOptions {
    KvpOptions {
        timeout: Duration::from_millis(500),
        keepalive: None,
        first_id: 1,
    }
}

async fn client(vc: &VirtualController) -> KvpClient {
    KvpClient::connect_with(vc.addr(), client_opts())
        .await
        .unwrap()
}

async fn robot(vc: &VirtualController) -> KrlRobot {
    KrlRobot::new(
        client(vc).await,
        KrlOptions {
            poll: Duration::from_millis(2),
            motion_timeout: Duration::from_secs(10),
        },
    )
    .await
    .unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn read_and_write() {
    let vc = start(fast()).await;
    assert!(vc.addr().ip().is_loopback());
    let c = client(&vc).await;
    assert_eq!(c.read("$OV_PRO").await.unwrap(), "100");
    assert_eq!(c.write("TRICAL_VEL", "25").await.unwrap(), "25");
    assert_eq!(c.read("trical_vel").await.unwrap(), "25");
    assert_eq!(c.read("PING").await.unwrap(), "PONG");
    let q = parse_axis(&c.read("$AXIS_ACT").await.unwrap()).unwrap();
    for i in 0..6 {
        assert!((q[i] - HOME[i]).abs() < 1e-6);
    }
    // $POS_ACT is the TCP relative to the robot base.
    let pos = trical_io::kvp::krl::parse_frame(&c.read("$POS_ACT").await.unwrap()).unwrap();
    let st = vc.state();
    let tcp = st.chain().base.inverse() * st.actual_tcp();
    for k in 0..3 {
        assert!((pos[k] - tcp.p[k]).abs() < 0.01, "{pos:?}");
    }
    // A value that is not an INT is refused with status 0.
    assert!(matches!(
        c.write("TRICAL_VEL", "fast").await,
        Err(KvpError::Failed { .. })
    ));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn unknown_variable_and_lost_link_are_errors() {
    let vc = start(fast()).await;
    let c = client(&vc).await;
    let e = c.read("NO_SUCH_VARIABLE").await.unwrap_err();
    assert!(matches!(e, KvpError::UnknownVariable { ref name, .. } if name == "NO_SUCH_VARIABLE"));
    assert!(matches!(DeviceError::from(e), DeviceError::Protocol { .. }));
    vc.inject(Fault::LinkLost(true));
    let e = c.read("$OV_PRO").await.unwrap_err();
    assert!(matches!(e, KvpError::Failed { .. }), "{e:?}");
    assert!(matches!(
        DeviceError::from(e),
        DeviceError::Disconnected { .. }
    ));
    vc.inject(Fault::LinkLost(false));
    assert_eq!(c.read("$OV_PRO").await.unwrap(), "100");
    assert_eq!(c.stats().await.connects, 1);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn stale_replies_are_discarded() {
    let vc = start(fast()).await;
    let c = client(&vc).await;
    vc.inject(Fault::Stale(3));
    for _ in 0..5 {
        assert_eq!(c.read("$OV_PRO").await.unwrap(), "100");
    }
    assert_eq!(c.stats().await.stale_discarded, 3);

    // A reply that arrives after its request timed out is skipped by the next request.
    let c = KvpClient::connect_with(
        vc.addr(),
        KvpOptions {
            timeout: Duration::from_millis(100),
            ..client_opts()
        },
    )
    .await
    .unwrap();
    vc.inject(Fault::Slow {
        count: 1,
        delay: Duration::from_millis(300),
    });
    assert!(matches!(
        c.read("TRICAL_SEQ").await,
        Err(KvpError::Timeout { .. })
    ));
    tokio::time::sleep(Duration::from_millis(300)).await;
    assert_eq!(c.read("$OV_PRO").await.unwrap(), "100");
    let s = c.stats().await;
    assert_eq!((s.stale_discarded, s.connects), (1, 1));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ids_wrap() {
    let vc = start(fast()).await;
    let c = KvpClient::connect_with(
        vc.addr(),
        KvpOptions {
            first_id: u16::MAX - 1,
            ..client_opts()
        },
    )
    .await
    .unwrap();
    for _ in 0..4 {
        assert_eq!(c.read("$OV_PRO").await.unwrap(), "100");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn reconnects_after_a_dropped_connection() {
    let vc = start(fast()).await;
    let c = client(&vc).await;
    let other = client(&vc).await;
    assert_eq!(c.read("$OV_PRO").await.unwrap(), "100");
    vc.inject(Fault::DropAllAfter(1));
    // The request is not answered, the connection drops; the client reconnects and retries.
    assert_eq!(c.write("TRICAL_VEL", "30").await.unwrap(), "30");
    assert_eq!(c.stats().await.connects, 2);
    // Every connection was dropped: the other client reconnects too.
    assert_eq!(other.read("TRICAL_VEL").await.unwrap(), "30");
    assert_eq!(other.stats().await.connects, 2);
    assert_eq!(vc.stats().connections, 4);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn keepalive_keeps_an_idle_client_connected() {
    let vc = start(VcOptions {
        idle_timeout: Duration::from_millis(300),
        ..fast()
    })
    .await;
    let c = KvpClient::connect_with(
        vc.addr(),
        KvpOptions {
            keepalive: Some(Duration::from_millis(100)),
            ..client_opts()
        },
    )
    .await
    .unwrap();
    tokio::time::sleep(Duration::from_millis(1000)).await;
    assert_eq!(c.read("$OV_PRO").await.unwrap(), "100");
    let s = c.stats().await;
    assert_eq!(s.connects, 1, "{s:?}");
    assert!(s.pings >= 3, "{s:?}");
    assert_eq!(vc.stats().idle_drops, 0);
    assert!(vc.stats().pings >= 3);

    // Without keep-alive the proxy drops the idle client, which then reconnects.
    let quiet = client(&vc).await;
    tokio::time::sleep(Duration::from_millis(600)).await;
    assert_eq!(quiet.read("$OV_PRO").await.unwrap(), "100");
    assert_eq!(quiet.stats().await.connects, 2);
    assert_eq!(vc.stats().idle_drops, 1);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn at_most_max_clients() {
    let vc = start(VcOptions {
        max_clients: 2,
        ..fast()
    })
    .await;
    let a = client(&vc).await;
    let b = client(&vc).await;
    assert_eq!(a.read("$OV_PRO").await.unwrap(), "100");
    assert_eq!(b.read("$OV_PRO").await.unwrap(), "100");
    let c = client(&vc).await;
    assert!(matches!(
        c.read("$OV_PRO").await,
        Err(KvpError::Disconnected { .. })
    ));
    assert!(vc.stats().rejected >= 1);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn garbage_is_a_protocol_error() {
    let vc = start(fast()).await;
    let c = client(&vc).await;
    vc.inject(Fault::Garbage(1));
    let e = c.read("$OV_PRO").await.unwrap_err();
    assert!(matches!(e, KvpError::Protocol { .. }), "{e:?}");
    assert!(matches!(DeviceError::from(e), DeviceError::Protocol { .. }));
    // The next request starts on a fresh connection.
    assert_eq!(c.read("$OV_PRO").await.unwrap(), "100");
    assert_eq!(c.stats().await.connects, 2);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ptp_moves_the_virtual_robot() {
    let vc = start(fast()).await;
    let mut r = robot(&vc).await;
    let q0 = r.joints().await.unwrap();
    for i in 0..6 {
        assert!((q0[i] - HOME[i]).abs() < 1e-6);
    }
    let target = [-20.0, -60.0, 70.0, -10.0, 55.0, 100.0];
    r.ptp(target, 50).await.unwrap();
    let q = r.joints().await.unwrap();
    let actual = vc.state().actual_joints();
    for i in 0..6 {
        // The arm stands at the target; the encoders report it within the repeatability
        // (σ = 1e-3°, `trical_core::sim::physics`).
        assert!((actual[i] - target[i]).abs() < 1e-6, "{actual:?}");
        assert!((q[i] - target[i]).abs() < 6e-3, "{q:?}");
    }
    assert_eq!(r.seq(), 1);
    assert_eq!(vc.state().var("TRICAL_ACK").as_deref(), Some("1"));
    // The watch channel saw the motion.
    assert_eq!(*vc.state().watch_joints().borrow(), actual);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_sequence_counter_continues() {
    let vc = start(fast()).await;
    let c = client(&vc).await;
    c.write("TRICAL_SEQ", "41").await.unwrap();
    c.write("TRICAL_ACK", "41").await.unwrap();
    let mut r = robot(&vc).await;
    assert_eq!(r.seq(), 41);
    r.ptp(HOME, 100).await.unwrap();
    assert_eq!(r.seq(), 42);
    assert_eq!(c.read("TRICAL_ACK").await.unwrap(), "42");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn refusals() {
    let vc = start(fast()).await;
    let mut r = robot(&vc).await;
    // A2 beyond +45°.
    let e = r
        .ptp([0.0, 60.0, 90.0, 0.0, 30.0, 0.0], 50)
        .await
        .unwrap_err();
    assert!(matches!(e, DeviceError::Refused { code: 2, .. }), "{e:?}");
    let q = r.joints().await.unwrap();
    assert!((q[1] - HOME[1]).abs() < 1e-6, "the robot did not move");
    // Far out of reach: no IK solution.
    let e = r.move_tool([0.0, 0.0, 3000.0], 50).await.unwrap_err();
    assert!(matches!(e, DeviceError::Refused { code: 1, .. }), "{e:?}");
    // A speed outside 1..100 is refused before anything is sent.
    let seq = r.seq();
    let e = r.ptp(HOME, 0).await.unwrap_err();
    assert!(matches!(e, DeviceError::Refused { code: 3, .. }), "{e:?}");
    assert_eq!(r.seq(), seq);
    // The controller refuses a bad command number with 3.
    let c = client(&vc).await;
    c.write("TRICAL_CMD", "7").await.unwrap();
    c.write("TRICAL_SEQ", &(seq + 1).to_string()).await.unwrap();
    for _ in 0..200 {
        if c.read("TRICAL_ACK").await.unwrap() == (seq + 1).to_string() {
            break;
        }
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    assert_eq!(c.read("TRICAL_ERR").await.unwrap(), "3");
    // And the link still works afterwards (its counter re-read).
    let mut r = robot(&vc).await;
    r.ptp(HOME, 100).await.unwrap();
}

/// The TCP offset of `b` from `a`, in `a`'s tool frame.
fn tool_offset(a: &trical_core::Frame, b: &trical_core::Frame) -> [f64; 3] {
    let d = a.r.transpose() * (b.p - a.p);
    [d[0], d[1], d[2]]
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn tool_moves_follow_the_tool_frame() {
    let d = [1.0, -2.0, 0.5];
    // Exact without repeatability noise.
    let vc = start(VcOptions {
        repeatability_deg: 0.0,
        ..fast()
    })
    .await;
    let mut r = robot(&vc).await;
    let a = vc.actual_tcp();
    r.move_tool(d, 20).await.unwrap();
    let b = vc.actual_tcp();
    let off = tool_offset(&a, &b);
    for k in 0..3 {
        assert!((off[k] - d[k]).abs() < 1e-6, "{off:?}");
    }
    // The orientation is kept.
    assert!((a.r - b.r).abs().max() < 1e-9);

    // With a repeatability of 1e-3° per joint, within a few hundredths of a mm.
    let vc = start(VcOptions {
        repeatability_deg: 1e-3,
        seed: 99,
        ..fast()
    })
    .await;
    let mut r = robot(&vc).await;
    for _ in 0..3 {
        let a = vc.actual_tcp();
        r.move_tool(d, 20).await.unwrap();
        let b = vc.actual_tcp();
        let off = tool_offset(&a, &b);
        for k in 0..3 {
            assert!((off[k] - d[k]).abs() < 0.1, "{off:?}");
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn motion_time_follows_axis_speed_and_velocity() {
    // Real time: A1 by 36° at 100 % (360°/s) takes 0.1 s, at 10 % 1 s.
    let vc = start(VcOptions {
        time_scale: 10.0,
        settle: Duration::ZERO,
        repeatability_deg: 0.0,
        ..fast()
    })
    .await;
    let mut r = robot(&vc).await;
    let mut q = HOME;
    q[0] += 36.0;
    let t0 = std::time::Instant::now();
    r.ptp(q, 10).await.unwrap();
    let dt = t0.elapsed().as_secs_f64();
    assert!((0.09..2.0).contains(&dt), "{dt}");

    // A motion that outlasts the motion timeout is a Timeout.
    let mut slow = KrlRobot::new(
        client(&vc).await,
        KrlOptions {
            poll: Duration::from_millis(5),
            motion_timeout: Duration::from_millis(30),
        },
    )
    .await
    .unwrap();
    let e = slow.ptp(HOME, 1).await.unwrap_err();
    assert!(matches!(e, DeviceError::Timeout { .. }), "{e:?}");
}
