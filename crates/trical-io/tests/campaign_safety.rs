//! The campaign's data safety (issue 12): one campaign per folder, resuming checks what
//! it resumes, the joint readback is checked, impossible inputs and readings are refused,
//! and the joints in the CSV are the controller's, the same as in the MCAP trace.

use crate::common;

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, mpsc};
use std::time::Duration;

use trical_core::{Artifact, RobotModel};
use trical_io::campaign::{self, CampaignError, CampaignInputs, CampaignSettings, Summary};
use trical_io::campaign_lock::{LOCK_FILE, LockHolder, host_name};
use trical_io::devices::{DeviceError, Probe, RobotLink};
use trical_io::plan_file::PlanFile;
use trical_io::simcell::SimCell;

/// The thesis models, artifact and a plan (planned once per test binary); `n` poses of it.
fn small_plan(n: usize) -> (RobotModel, RobotModel, Artifact, PlanFile) {
    static PLAN: std::sync::OnceLock<(RobotModel, RobotModel, Artifact, PlanFile)> =
        std::sync::OnceLock::new();
    let (nominal, truth, art, plan) = PLAN.get_or_init(|| common::small_plan(3)).clone();
    let mut plan = plan;
    plan.poses.truncate(n);
    (nominal, truth, art, plan)
}

/// A cell with exact encoders at the plan's first approach pose.
fn cell(truth: &RobotModel, art: &Artifact, plan: &PlanFile, seed: u64) -> SimCell {
    let c = SimCell::new(
        truth,
        art,
        plan.poses[0].approach_deg.map(f64::to_radians),
        seed,
    );
    c.set_encoder_noise_deg(0.0);
    c
}

/// Run a campaign on `robot`/`probe` on a fresh runtime (callable from any thread).
fn run_blocking<R: RobotLink, P: Probe>(
    robot: &mut R,
    probe: &mut P,
    inputs: &CampaignInputs<'_>,
    dir: &Path,
    settings: &CampaignSettings,
    resume: bool,
    progress: &mut dyn FnMut(campaign::Progress),
) -> Result<Summary, CampaignError> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    rt.block_on(campaign::run(
        robot,
        probe,
        inputs,
        dir,
        settings,
        resume,
        Arc::new(AtomicBool::new(false)),
        progress,
    ))
}

/// The plan indices in `dir/measurements.csv`, in file order.
fn recorded(dir: &Path) -> Vec<usize> {
    std::fs::read_to_string(dir.join("measurements.csv"))
        .unwrap_or_default()
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect()
}

fn mcap_events(path: &Path) -> Vec<serde_json::Value> {
    let bytes = std::fs::read(path).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/events")
        .map(|m| serde_json::from_slice(&m.data).unwrap())
        .collect()
}

#[test]
fn a_second_run_on_a_running_folder_is_refused_naming_the_holder() {
    let (nominal, truth, art, plan) = small_plan(4);
    let dir = tempfile::tempdir().unwrap();
    let (running_tx, running_rx) = mpsc::channel::<()>();
    let (done_tx, done_rx) = mpsc::channel::<()>();
    let path = dir.path().to_path_buf();
    std::thread::scope(|scope| {
        let (truth, art, plan, nominal, path) = (&truth, &art, &plan, &nominal, &path);
        let first = scope.spawn(move || {
            let c = cell(truth, art, plan, 1);
            let (mut r, mut p) = (c.clone(), c);
            let mut signalled = false;
            // Hold the folder (mid-campaign) until the second run has been answered.
            let mut on_progress = |_: campaign::Progress| {
                if !signalled {
                    signalled = true;
                    running_tx.send(()).unwrap();
                    done_rx.recv_timeout(Duration::from_secs(60)).unwrap();
                }
            };
            let inputs = CampaignInputs::new(plan, nominal, art);
            let s = CampaignSettings::default();
            run_blocking(&mut r, &mut p, &inputs, path, &s, false, &mut on_progress)
        });
        running_rx.recv_timeout(Duration::from_secs(60)).unwrap();
        let c = cell(truth, art, plan, 2);
        let (mut r, mut p) = (c.clone(), c);
        let inputs = CampaignInputs::new(plan, nominal, art);
        let s = CampaignSettings::default();
        let second = run_blocking(&mut r, &mut p, &inputs, dir.path(), &s, true, &mut |_| {});
        done_tx.send(()).unwrap();
        let e = second.unwrap_err();
        let CampaignError::Locked { holder, .. } = &e else {
            panic!("{e}")
        };
        assert_eq!(holder.pid, std::process::id());
        assert_eq!(holder.host, host_name());
        let msg = e.to_string();
        assert!(
            msg.contains(&format!("pid {}", std::process::id())),
            "{msg}"
        );
        assert!(
            !msg.contains("--"),
            "a library message names no flag: {msg}"
        );
        let s = first.join().unwrap().unwrap();
        assert_eq!(s.measured, plan.poses.len());
    });
    let mut idx = recorded(dir.path());
    idx.sort();
    assert_eq!(idx, (1..=plan.poses.len()).collect::<Vec<_>>());
    assert!(!dir.path().join(LOCK_FILE).exists(), "released on return");
}

#[test]
fn three_concurrent_resumed_runs_record_every_pose_exactly_once() {
    let (nominal, truth, art, plan) = small_plan(4);
    let dir = tempfile::tempdir().unwrap();
    let start = std::sync::Barrier::new(3);
    let results: Vec<Result<Summary, CampaignError>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..3)
            .map(|k| {
                let (start, nominal, truth, art, plan) = (&start, &nominal, &truth, &art, &plan);
                let dir = dir.path();
                scope.spawn(move || {
                    let c = cell(truth, art, plan, 10 + k);
                    let (mut r, mut p) = (c.clone(), c);
                    let inputs = CampaignInputs::new(plan, nominal, art);
                    start.wait();
                    let s = CampaignSettings::default();
                    run_blocking(&mut r, &mut p, &inputs, dir, &s, true, &mut |_| {})
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    assert!(results.iter().any(Result::is_ok));
    for r in &results {
        if let Err(e) = r {
            assert!(matches!(e, CampaignError::Locked { .. }), "{e}");
        }
    }
    let mut idx = recorded(dir.path());
    idx.sort();
    assert_eq!(
        idx,
        (1..=plan.poses.len()).collect::<Vec<_>>(),
        "each pose exactly once"
    );
}

#[test]
fn a_stale_lock_of_a_dead_process_is_taken_over_and_the_trace_says_so() {
    let (nominal, truth, art, plan) = small_plan(4);
    let dir = tempfile::tempdir().unwrap();
    let mut child = std::process::Command::new("true").spawn().unwrap();
    let dead = child.id();
    child.wait().unwrap();
    let stale = LockHolder {
        pid: dead,
        host: host_name(),
        started: "2026-01-01T00:00:00Z".into(),
    };
    std::fs::write(
        dir.path().join(LOCK_FILE),
        serde_json::to_string(&stale).unwrap(),
    )
    .unwrap();
    let c = cell(&truth, &art, &plan, 1);
    let (mut r, mut p) = (c.clone(), c);
    let inputs = CampaignInputs::new(&plan, &nominal, &art);
    let s = run_blocking(
        &mut r,
        &mut p,
        &inputs,
        dir.path(),
        &CampaignSettings::default(),
        false,
        &mut |_| {},
    )
    .unwrap();
    assert_eq!(s.lock_taken_over, Some(stale));
    assert_eq!(s.measured, plan.poses.len());
    let events = mcap_events(&s.mcap);
    let took = events
        .iter()
        .find(|e| e["event"] == "lock_taken_over")
        .expect("a lock_taken_over event");
    assert!(
        took["detail"]
            .as_str()
            .unwrap()
            .contains(&format!("pid {dead}"))
    );
    assert!(!dir.path().join(LOCK_FILE).exists());
}

/// A partial campaign (stopped after `n` poses) of `plan` in `dir`.
fn partial(
    (nominal, truth, art, plan): (&RobotModel, &RobotModel, &Artifact, &PlanFile),
    dir: &Path,
    n: usize,
) {
    let c = cell(truth, art, plan, 5);
    let (mut r, mut p) = (c.clone(), c);
    let stop = Arc::new(AtomicBool::new(false));
    let stopper = stop.clone();
    let rt = tokio::runtime::Builder::new_current_thread()
        .build()
        .unwrap();
    let e = rt
        .block_on(campaign::run(
            &mut r,
            &mut p,
            &CampaignInputs::new(plan, nominal, art),
            dir,
            &CampaignSettings::default(),
            false,
            stop,
            &mut |g| {
                if g.done >= n {
                    stopper.store(true, Ordering::SeqCst);
                }
            },
        ))
        .unwrap_err();
    assert!(matches!(e, CampaignError::Stopped { .. }), "{e}");
}

#[test]
fn resuming_refuses_a_ball_csv_another_plan_and_another_robot_leaving_the_file_untouched() {
    let (nominal, truth, art, plan) = small_plan(4);
    let settings = CampaignSettings::default();
    // 1. A `trical simulate balls` file: ball ids in the first column, no `pose`.
    let dir = tempfile::tempdir().unwrap();
    let sim = trical_core::sim::ball_measurements(
        &truth,
        &art,
        2,
        &trical_core::sim::PoseSpread::default(),
        &trical_core::sim::Noise::NONE,
        4,
    )
    .unwrap();
    let csv = dir.path().join("measurements.csv");
    std::fs::write(&csv, trical_io::measurements::ball_csv(&sim)).unwrap();
    let before = std::fs::read(&csv).unwrap();
    let c = cell(&truth, &art, &plan, 1);
    let (mut r, mut p) = (c.clone(), c);
    let inputs = CampaignInputs::new(&plan, &nominal, &art);
    let e = run_blocking(
        &mut r,
        &mut p,
        &inputs,
        dir.path(),
        &settings,
        true,
        &mut |_| {},
    )
    .unwrap_err();
    assert!(
        matches!(&e, CampaignError::NotACampaign { line: 1, .. }),
        "{e}"
    );
    assert!(e.to_string().contains("pose"), "{e}");
    assert_eq!(std::fs::read(&csv).unwrap(), before, "byte-identical");
    // 2. Another plan: the same poses with one joint changed by 1e-6°.
    let dir = tempfile::tempdir().unwrap();
    partial((&nominal, &truth, &art, &plan), dir.path(), 2);
    let csv = dir.path().join("measurements.csv");
    let before = std::fs::read(&csv).unwrap();
    assert_eq!(recorded(dir.path()).len(), 2);
    let mut other = plan.clone();
    other.poses[3].probe_deg[4] += 1e-6;
    let inputs = CampaignInputs::new(&other, &nominal, &art);
    let e = run_blocking(
        &mut r,
        &mut p,
        &inputs,
        dir.path(),
        &settings,
        true,
        &mut |_| {},
    )
    .unwrap_err();
    assert!(
        matches!(&e, CampaignError::Mismatch { what: "plan", .. }),
        "{e}"
    );
    assert_eq!(std::fs::read(&csv).unwrap(), before);
    // 3. Another robot model (one parameter changed).
    let mut robot = nominal.clone();
    robot.name = format!("{} (recalibrated)", robot.name);
    let inputs = CampaignInputs::new(&plan, &robot, &art);
    let e = run_blocking(
        &mut r,
        &mut p,
        &inputs,
        dir.path(),
        &settings,
        true,
        &mut |_| {},
    )
    .unwrap_err();
    assert!(
        matches!(
            &e,
            CampaignError::Mismatch {
                what: "robot model",
                ..
            }
        ),
        "{e}"
    );
    assert_eq!(std::fs::read(&csv).unwrap(), before);
    // The same plan and robot resume, and finish the plan.
    let inputs = CampaignInputs::new(&plan, &nominal, &art);
    let s = run_blocking(
        &mut r,
        &mut p,
        &inputs,
        dir.path(),
        &settings,
        true,
        &mut |_| {},
    )
    .unwrap();
    assert_eq!((s.skipped, s.measured), (2, plan.poses.len() - 2));
}

/// How a [`Lying`] robot lies about its joints.
#[derive(Debug, Clone, Copy)]
enum Lie {
    /// `$AXIS_ACT` stops updating after relative moves (reports the last PTP's joints).
    FrozenAfterPtp,
    /// `$AXIS_ACT` never updates (reports the first value read).
    Frozen,
    /// A1 = 1e308.
    Huge,
}

/// A robot link that moves the simulated robot but lies in its joint readback.
struct Lying {
    cell: SimCell,
    lie: Lie,
    first: Option<[f64; 6]>,
    last_ptp: Option<[f64; 6]>,
}

impl RobotLink for Lying {
    async fn joints(&mut self) -> Result<[f64; 6], DeviceError> {
        let q = self.cell.joints().await?;
        let first = *self.first.get_or_insert(q);
        Ok(match self.lie {
            Lie::Frozen => first,
            Lie::FrozenAfterPtp => self.last_ptp.unwrap_or(q),
            Lie::Huge => [1e308, q[1], q[2], q[3], q[4], q[5]],
        })
    }
    async fn ptp(&mut self, q_deg: [f64; 6], vel_percent: u8) -> Result<(), DeviceError> {
        self.cell.ptp(q_deg, vel_percent).await?;
        self.last_ptp = Some(self.cell.joints().await?);
        Ok(())
    }
    async fn move_tool(&mut self, d_mm: [f64; 3], vel_percent: u8) -> Result<(), DeviceError> {
        self.cell.move_tool(d_mm, vel_percent).await
    }
}

#[test]
fn a_frozen_or_impossible_joint_readback_is_a_device_fault_and_nothing_is_recorded() {
    let (nominal, truth, art, plan) = small_plan(4);
    for lie in [Lie::FrozenAfterPtp, Lie::Frozen, Lie::Huge] {
        let dir = tempfile::tempdir().unwrap();
        let c = cell(&truth, &art, &plan, 1);
        let mut robot = Lying {
            cell: c.clone(),
            lie,
            first: None,
            last_ptp: None,
        };
        let mut probe = c;
        let inputs = CampaignInputs::new(&plan, &nominal, &art);
        let s = CampaignSettings::default();
        let e = run_blocking(
            &mut robot,
            &mut probe,
            &inputs,
            dir.path(),
            &s,
            false,
            &mut |_| {},
        )
        .unwrap_err();
        let CampaignError::Device {
            pose: 1,
            source: DeviceError::Readback { reason },
            done: 0,
            ..
        } = &e
        else {
            panic!("{lie:?}: {e}")
        };
        match lie {
            Lie::FrozenAfterPtp => assert!(reason.contains("did not change"), "{reason}"),
            Lie::Frozen => assert!(reason.contains("after a PTP"), "{reason}"),
            Lie::Huge => assert!(reason.contains("A1 = 1e308"), "{reason}"),
        }
        assert!(
            recorded(dir.path()).is_empty(),
            "{lie:?}: nothing fake recorded"
        );
    }
}

/// A probe whose indicator 2 reads `value` (beyond the stroke or not finite).
struct Overrange {
    cell: SimCell,
    value: f64,
}

impl Probe for Overrange {
    async fn read(&mut self) -> Result<[Option<f64>; 3], DeviceError> {
        let r = self.cell.read().await?;
        Ok([r[0], Some(self.value), r[2]])
    }
}

/// A robot that counts its motions.
struct Counted(SimCell, Arc<Mutex<usize>>);

impl RobotLink for Counted {
    async fn joints(&mut self) -> Result<[f64; 6], DeviceError> {
        self.0.joints().await
    }
    async fn ptp(&mut self, q_deg: [f64; 6], vel_percent: u8) -> Result<(), DeviceError> {
        *self.1.lock().unwrap() += 1;
        self.0.ptp(q_deg, vel_percent).await
    }
    async fn move_tool(&mut self, d_mm: [f64; 3], vel_percent: u8) -> Result<(), DeviceError> {
        *self.1.lock().unwrap() += 1;
        self.0.move_tool(d_mm, vel_percent).await
    }
}

#[test]
fn an_indicator_beyond_its_stroke_is_a_device_fault_not_steered_on() {
    let (nominal, truth, art, plan) = small_plan(4);
    // The stroke is 12.5 mm: readings lie within ±6.25 mm of the mastered zero.
    for value in [6.3, -40.0, f64::INFINITY, f64::NAN] {
        let dir = tempfile::tempdir().unwrap();
        let c = cell(&truth, &art, &plan, 1);
        let motions = Arc::new(Mutex::new(0));
        let mut robot = Counted(c.clone(), motions.clone());
        let mut probe = Overrange { cell: c, value };
        let inputs = CampaignInputs::new(&plan, &nominal, &art);
        let s = CampaignSettings::default();
        let e = run_blocking(
            &mut robot,
            &mut probe,
            &inputs,
            dir.path(),
            &s,
            false,
            &mut |_| {},
        )
        .unwrap_err();
        assert!(
            matches!(
                &e,
                CampaignError::Device {
                    pose: 1,
                    source: DeviceError::Indicator { index: 2, .. },
                    ..
                }
            ),
            "{value}: {e}"
        );
        // Approach and probe PTPs only: no centring move was commanded on the reading.
        assert_eq!(*motions.lock().unwrap(), 2, "{value}");
        assert!(recorded(dir.path()).is_empty());
    }
}

#[test]
fn unknown_balls_and_impossible_settings_are_refused_before_any_motion() {
    let (nominal, truth, art, plan) = small_plan(4);
    let c = cell(&truth, &art, &plan, 1);
    let motions = Arc::new(Mutex::new(0));
    let mut robot = Counted(c.clone(), motions.clone());
    let mut probe = c;
    let dir = tempfile::tempdir().unwrap();
    let mut bad = plan.clone();
    bad.poses[2].ball = 99;
    let inputs = CampaignInputs::new(&bad, &nominal, &art);
    let s = CampaignSettings::default();
    let e = run_blocking(
        &mut robot,
        &mut probe,
        &inputs,
        dir.path(),
        &s,
        false,
        &mut |_| {},
    )
    .unwrap_err();
    assert!(
        matches!(
            &e,
            CampaignError::UnknownBall {
                pose: 3,
                ball: 99,
                ..
            }
        ),
        "{e}"
    );
    let inputs = CampaignInputs::new(&plan, &nominal, &art);
    for step in [f64::INFINITY, f64::NAN, 0.0] {
        let mut s = CampaignSettings::default();
        s.centering.max_step_mm = step;
        let e = run_blocking(
            &mut robot,
            &mut probe,
            &inputs,
            dir.path(),
            &s,
            false,
            &mut |_| {},
        )
        .unwrap_err();
        let CampaignError::Settings(bad) = &e else {
            panic!("{e}")
        };
        assert_eq!(bad.field, "centering.max_step_mm");
    }
    // A target beyond the model's limits (A1 at its limit + 0.5°), found before the first
    // motion even when it is the last pose's.
    let mut far = plan.clone();
    let last = far.poses.len() - 1;
    far.poses[last].approach_deg[0] = nominal.joints[0].limits_deg[1] + 0.5;
    let inputs = CampaignInputs::new(&far, &nominal, &art);
    let s = CampaignSettings::default();
    let e = run_blocking(
        &mut robot,
        &mut probe,
        &inputs,
        dir.path(),
        &s,
        false,
        &mut |_| {},
    )
    .unwrap_err();
    assert!(
        matches!(
            &e,
            CampaignError::TargetOutsideLimits { pose, which: "approach", .. } if *pose == last + 1
        ),
        "{e}"
    );
    assert!(e.to_string().contains("q1 = 170.5°"), "{e}");
    assert_eq!(*motions.lock().unwrap(), 0);
    assert!(!dir.path().join("measurements.csv").exists());
}

/// A robot link that keeps every joint readback it returned.
struct Reads(SimCell, Vec<[f64; 6]>);

impl RobotLink for Reads {
    async fn joints(&mut self) -> Result<[f64; 6], DeviceError> {
        let q = self.0.joints().await?;
        self.1.push(q);
        Ok(q)
    }
    async fn ptp(&mut self, q_deg: [f64; 6], vel_percent: u8) -> Result<(), DeviceError> {
        self.0.ptp(q_deg, vel_percent).await
    }
    async fn move_tool(&mut self, d_mm: [f64; 3], vel_percent: u8) -> Result<(), DeviceError> {
        self.0.move_tool(d_mm, vel_percent).await
    }
}

#[test]
fn the_csv_joints_are_the_controller_readback_bit_for_bit_and_match_the_mcap() {
    let (nominal, truth, art, plan) = small_plan(12);
    let dir = tempfile::tempdir().unwrap();
    let c = cell(&truth, &art, &plan, 1);
    c.set_encoder_noise_deg(1e-3);
    let mut robot = Reads(c.clone(), Vec::new());
    let mut probe = c;
    let inputs = CampaignInputs::new(&plan, &nominal, &art);
    let s = CampaignSettings::default();
    let sum = run_blocking(
        &mut robot,
        &mut probe,
        &inputs,
        dir.path(),
        &s,
        false,
        &mut |_| {},
    )
    .unwrap();
    let text = std::fs::read_to_string(&sum.csv).unwrap();
    let rows: Vec<Vec<String>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    assert_eq!(rows.len(), plan.poses.len());
    let bytes = std::fs::read(&sum.mcap).unwrap();
    let joints: Vec<serde_json::Value> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/joints")
        .map(|m| serde_json::from_slice(&m.data).unwrap())
        .collect();
    assert_eq!(joints.len(), rows.len());
    for (row, msg) in rows.iter().zip(&joints) {
        assert_eq!(row[0], msg["pose"].to_string());
        let q: Vec<f64> = row[2..8].iter().map(|v| v.parse().unwrap()).collect();
        // Bit for bit one of the readbacks the controller gave (no radian round trip).
        assert!(
            robot.1.iter().any(|r| r.as_slice() == q.as_slice()),
            "pose {}: {q:?} is not a readback",
            row[0]
        );
        let m: Vec<f64> = msg["q_deg"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert_eq!(q, m, "CSV and MCAP agree");
    }
    // The library's reading of the file gives the same angles, in radians.
    let back = trical_io::measurements::read_ball_csv(&sum.csv).unwrap();
    for (m, row) in back.iter().zip(&rows) {
        let deg: f64 = row[2].parse().unwrap();
        assert!((m.q[0] - deg.to_radians()).abs() <= 1e-15 * deg.to_radians().abs().max(1.0));
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn readback_faults_injected_in_the_virtual_controller_are_device_faults() {
    use trical_io::kvp::client::{KvpClient, KvpOptions};
    use trical_io::kvp::link::{KrlOptions, KrlRobot};
    use trical_io::kvp::virtual_controller::{Fault, VcOptions, VirtualController};
    let (nominal, truth, art, plan) = small_plan(4);
    for fault in [Fault::FrozenAxisAct(true), Fault::AxisActA1(Some(1e308))] {
        let vc = VirtualController::start(
            truth.clone(),
            VcOptions {
                time_scale: 1000.0,
                ..VcOptions::default()
            },
        )
        .await
        .unwrap();
        vc.inject(fault);
        let client = KvpClient::connect_with(
            vc.addr(),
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
                motion_timeout: Duration::from_secs(10),
            },
        )
        .await
        .unwrap();
        // The probe is never read: the readback fails after the first motion.
        let mut probe = cell(&truth, &art, &plan, 1);
        let dir = tempfile::tempdir().unwrap();
        let e = campaign::run(
            &mut robot,
            &mut probe,
            &CampaignInputs::new(&plan, &nominal, &art),
            dir.path(),
            &CampaignSettings::default(),
            false,
            Arc::new(AtomicBool::new(false)),
            &mut |_| {},
        )
        .await
        .unwrap_err();
        assert!(
            matches!(
                &e,
                CampaignError::Device {
                    pose: 1,
                    source: DeviceError::Readback { .. },
                    ..
                }
            ),
            "{fault:?}: {e}"
        );
        assert!(recorded(dir.path()).is_empty());
        vc.shutdown().await;
    }
}
