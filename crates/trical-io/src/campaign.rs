//! A measurement campaign: run a plan against a cell, pose after pose — approach, probe,
//! centre, record, retract — appending each measured point to `measurements.csv` (flushed
//! and synced before the next motion) and the whole trace to an MCAP session file.
//!
//! Nothing measured is lost and nothing is faked:
//! - one campaign per folder: `campaign.lock` ([`crate::campaign_lock`]) is held for the
//!   whole run, so two runs cannot interleave their rows;
//! - the folder records what it was measured with (`campaign.json`,
//!   [`crate::campaign_identity`]); resuming refuses another plan, another robot model or
//!   a file that is not a campaign's, and leaves such a file untouched;
//! - after every motion the controller's joints are read back and checked against the
//!   command (finite, inside the limits, on the PTP target, moved by a relative move);
//! - an indicator reading beyond the stroke is a device fault, never steered on;
//! - a crash, a dropped cable or Ctrl-C leaves every recorded row on disk, and resuming
//!   skips the poses already in the file (by their plan index), so every planned point
//!   ends up in the file exactly once.

use std::collections::{BTreeMap, BTreeSet};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use thiserror::Error;
use trical_core::approach::{ApproachCorrection, PoseAt, shifted_joints};
use trical_core::jacobian::JacobianWorkspace;
use trical_core::{Artifact, Chain, RobotModel, Workspace};

use crate::campaign_identity::CampaignIdentity;
use crate::campaign_lock::{CampaignLock, LockError, LockHolder};
use crate::centering::{Action, Centering, CenteringSettings, InvalidSetting, positive};
use crate::devices::{DeviceError, Probe, RobotLink};
use crate::files::{IoError, read_text};
use crate::measurements::parse_ball_csv;
use crate::plan_file::{PlanFile, PlannedPose};
use crate::recorder::{ProgressNote, Recorder, Topic, TraceError, TraceOptions};
use crate::trace_scene::SceneSource;

/// Why a campaign stopped (or did not start).
#[derive(Debug, Error)]
pub enum CampaignError {
    /// A device failed (or reported something impossible); the poses before it are on
    /// disk.
    #[error(
        "pose {pose} (ball {ball}): {source}; {done} of {total} poses are recorded, resume the campaign to continue"
    )]
    Device {
        /// Plan index (1-based).
        pose: usize,
        /// Ball id.
        ball: u32,
        /// The device error.
        source: DeviceError,
        /// Poses on disk.
        done: usize,
        /// Poses planned.
        total: usize,
    },
    /// Centring gave up.
    #[error(
        "pose {pose} (ball {ball}): {reason}; {done} of {total} poses are recorded, resume the campaign to continue"
    )]
    Centering {
        /// Plan index (1-based).
        pose: usize,
        /// Ball id.
        ball: u32,
        /// Why.
        reason: String,
        /// Poses on disk.
        done: usize,
        /// Poses planned.
        total: usize,
    },
    /// Stopped by the user (Ctrl-C) between motions.
    #[error("stopped by the user after {done} of {total} poses; resume the campaign to continue")]
    Stopped {
        /// Poses on disk.
        done: usize,
        /// Poses planned.
        total: usize,
    },
    /// Another run holds the campaign folder (`campaign.lock`).
    #[error(
        "{}: another campaign is running in this folder ({holder}); wait for it to finish, or remove {} if that run is gone",
        dir.display(), dir.join(crate::campaign_lock::LOCK_FILE).display()
    )]
    Locked {
        /// The campaign folder.
        dir: PathBuf,
        /// Who holds it.
        holder: LockHolder,
    },
    /// A fresh campaign was started in a folder that already holds one.
    #[error(
        "{}: a campaign is already recorded here; resume the campaign to continue it, or choose another output folder",
        dir.display()
    )]
    AlreadyRecorded {
        /// The campaign folder.
        dir: PathBuf,
    },
    /// Resuming a file that is not a campaign's measurements file (nothing was changed).
    #[error("{}:{line}: cannot resume: {reason}", path.display())]
    NotACampaign {
        /// The file.
        path: PathBuf,
        /// 1-based line (0: the whole file).
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// Resuming a campaign recorded with another plan, robot model or artifact (nothing
    /// was changed).
    #[error(
        "{}: cannot resume: the campaign was recorded with another {what} ({recorded}; this run has {now}); start a new campaign in another folder",
        dir.display()
    )]
    Mismatch {
        /// The campaign folder.
        dir: PathBuf,
        /// `plan`, `robot model` or `artifact`.
        what: &'static str,
        /// The recorded identity.
        recorded: String,
        /// This run's identity.
        now: String,
    },
    /// The plan names a ball the artifact does not have (refused before any motion).
    #[error("plan pose {pose}: ball {ball} is not on the artifact (its balls: {known:?})")]
    UnknownBall {
        /// Plan index (1-based).
        pose: usize,
        /// The ball id.
        ball: u32,
        /// The artifact's ball ids.
        known: Vec<u32>,
    },
    /// A planned target lies outside the robot model's joint limits (refused before any
    /// motion: a plan made for another robot, or edited by hand).
    #[error("plan pose {pose}: the {which} target: {source}")]
    TargetOutsideLimits {
        /// Plan index (1-based).
        pose: usize,
        /// `probe` or `approach`.
        which: &'static str,
        /// Which joint, by how much.
        source: trical_core::CoreError,
    },
    /// A setting is outside its range (refused before any motion).
    #[error("campaign settings: {0}")]
    Settings(#[from] InvalidSetting),
    /// A file could not be read or written.
    #[error(transparent)]
    Io(#[from] IoError),
    /// The live view could not listen (refused before any motion).
    #[error(
        "live view on {addr}: {reason} (another program may listen there: choose another \
         address, or port 0 for any free one)"
    )]
    LiveView {
        /// The address asked for.
        addr: std::net::SocketAddr,
        /// Why not.
        reason: String,
    },
}

impl From<TraceError> for CampaignError {
    fn from(e: TraceError) -> Self {
        match e {
            TraceError::File(io) => CampaignError::Io(io),
            TraceError::Live { addr, reason } => CampaignError::LiveView { addr, reason },
        }
    }
}

impl From<LockError> for CampaignError {
    fn from(e: LockError) -> Self {
        match e {
            LockError::Held { dir, holder } => CampaignError::Locked { dir, holder },
            LockError::Io { path, cause } => CampaignError::Io(IoError::Write { path, cause }),
        }
    }
}

/// Settings of a campaign.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CampaignSettings {
    /// Centring.
    pub centering: CenteringSettings,
    /// Speed of moves between poses, % of the program's limits.
    pub travel_vel_percent: u8,
    /// Speed of the approach, centring and retract moves.
    pub probe_vel_percent: u8,
    /// Largest difference between a PTP target and the joints the controller reports
    /// after it, degrees (the cell file's `readback_tolerance_deg`; default 0.01°, ten
    /// times the repeatability of a small arm).
    pub readback_tolerance_deg: f64,
    /// Indicator stroke, mm: a reading beyond ±stroke/2 of the mastered zero cannot come
    /// from a working indicator (Sylvac S_Dial: 12.5 mm).
    pub stroke_mm: f64,
    /// Which placement of the artifact stands on the table (`docs/formats.md`): `Some(k)`
    /// measures placement k's poses and leaves the others for their own session (a real
    /// cell: the operator moves the artifact between sessions); `None` measures every
    /// pose (a simulated cell, where every placement's balls stand at once).
    pub placement: Option<usize>,
    /// Which payload the probe carries, kg (a plan with payloads): `Some(kg)` measures the
    /// poses planned with it (a real cell: the operator changes the weight disks between
    /// sessions); `None` measures every pose, telling the robot each change
    /// ([`RobotLink::set_payload`]: a simulated cell).
    pub payload_kg: Option<f64>,
    /// Aim each pose by the nominal model's error the poses recorded so far measured
    /// (`trical_core::approach`), up to this many mm; `None`: send the plan's joints as
    /// they are (the thesis' procedure).
    pub correct_approach_mm: Option<f64>,
    /// Serve the session to Foxglove live on this address (`None`: the MCAP file only;
    /// [`crate::live_view::address`] is the rule for choosing it).
    pub live: Option<std::net::SocketAddr>,
}

impl Default for CampaignSettings {
    fn default() -> Self {
        Self {
            centering: CenteringSettings::default(),
            travel_vel_percent: 30,
            probe_vel_percent: 5,
            readback_tolerance_deg: 0.01,
            stroke_mm: 12.5,
            placement: None,
            payload_kg: None,
            correct_approach_mm: None,
            live: None,
        }
    }
}

impl CampaignSettings {
    /// Check every value before the robot moves (the centring's as
    /// [`CenteringSettings::validate`]).
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        self.centering.validate()?;
        positive(
            "robot.readback_tolerance_deg",
            self.readback_tolerance_deg,
            "°",
        )?;
        positive("probe.stroke_mm", self.stroke_mm, "mm")?;
        if let Some(m) = self.correct_approach_mm {
            positive("centering.correct_approach_mm", m, "mm")?;
        }
        for (field, v) in [
            ("travel_vel_percent", self.travel_vel_percent),
            ("probe_vel_percent", self.probe_vel_percent),
        ] {
            if !(1..=100).contains(&v) {
                return Err(InvalidSetting {
                    field,
                    reason: format!("{v} % is not within 1..=100"),
                });
            }
        }
        Ok(())
    }
}

/// What a campaign runs: the plan, and what it was planned for — the robot model (its
/// joint limits check the readback, its identity is recorded) and the artifact (its
/// balls check the plan, its identity is recorded).
#[derive(Debug, Clone, Copy)]
pub struct CampaignInputs<'a> {
    /// The poses.
    pub plan: &'a PlanFile,
    /// The robot model the plan was made for (the nominal model).
    pub model: &'a RobotModel,
    /// The artifact on the table.
    pub artifact: &'a Artifact,
    /// Which cell (free text for `campaign.json`: a cell file, a driver and address).
    pub cell: &'a str,
}

impl<'a> CampaignInputs<'a> {
    /// The inputs of a campaign of `plan` for `model` on `artifact`, cell unnamed.
    pub fn new(plan: &'a PlanFile, model: &'a RobotModel, artifact: &'a Artifact) -> Self {
        CampaignInputs {
            plan,
            model,
            artifact,
            cell: "",
        }
    }

    /// Refuse what cannot be run before anything moves: bad settings, unknown balls,
    /// targets outside the joint limits (no margin: the controller's own limits are the
    /// model's, and a plan's targets were chosen inside them).
    fn check(&self, settings: &CampaignSettings) -> Result<(), CampaignError> {
        settings.validate()?;
        if let Some(k) = settings.placement
            && k >= self.artifact.placement_count()
        {
            return Err(CampaignError::Settings(InvalidSetting {
                field: "placement",
                reason: format!(
                    "placement {k} is not on the artifact, which has {} (0 = home)",
                    self.artifact.placement_count()
                ),
            }));
        }
        let payloads: Vec<f64> = self
            .plan
            .poses
            .iter()
            .filter_map(|p| p.payload_kg)
            .collect();
        if let Some(kg) = settings.payload_kg
            && !payloads.contains(&kg)
        {
            let mut listed: Vec<String> = payloads.iter().map(|p| format!("{p}")).collect();
            listed.dedup();
            return Err(CampaignError::Settings(InvalidSetting {
                field: "payload",
                reason: if listed.is_empty() {
                    format!("{kg} kg: the plan has no payloads (plan --payloads)")
                } else {
                    format!(
                        "{kg} kg is not a payload of the plan ({} kg)",
                        listed.join(", ")
                    )
                },
            }));
        }
        let known: Vec<u32> = self.artifact.placed_balls().iter().map(|b| b.id).collect();
        for (i, p) in self.plan.poses.iter().enumerate() {
            if let Some(kg) = p.payload_kg
                && !(kg.is_finite() && (0.0..=trical_core::model::MAX_MASS_KG).contains(&kg))
            {
                return Err(CampaignError::Settings(InvalidSetting {
                    field: "payload_kg",
                    reason: format!("pose {}: {kg} kg is not a mass in [0, 1e5] kg", i + 1),
                }));
            }
            if !known.contains(&p.ball) {
                return Err(CampaignError::UnknownBall {
                    pose: i + 1,
                    ball: p.ball,
                    known,
                });
            }
            for (which, q) in [("probe", &p.probe_deg), ("approach", &p.approach_deg)] {
                let q_rad = q.map(f64::to_radians);
                trical_core::model::check_joints_within_limits(self.model, &q_rad, 0.0).map_err(
                    |source| CampaignError::TargetOutsideLimits {
                        pose: i + 1,
                        which,
                        source,
                    },
                )?;
            }
        }
        Ok(())
    }
}

/// Progress report.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// Poses recorded (including earlier sessions).
    pub done: usize,
    /// Poses planned.
    pub total: usize,
    /// Centring iteration of the current pose.
    pub iteration: usize,
    /// Largest |reading| of the current pose, mm.
    pub residual_mm: f64,
    /// Where the live view listens (the system's port when 0 was asked for); `None`
    /// without a live view.
    pub live: Option<std::net::SocketAddr>,
}

/// What a finished campaign did.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Poses measured in this session.
    pub measured: usize,
    /// Poses skipped because an earlier session recorded them.
    pub skipped: usize,
    /// Poses on other placements of the artifact, left for their own sessions.
    pub elsewhere: usize,
    /// Centring moves in this session.
    pub centering_moves: usize,
    /// The measurements file.
    pub csv: PathBuf,
    /// The session trace.
    pub mcap: PathBuf,
    /// The holder of a stale `campaign.lock` (a run that died) this session took over.
    pub lock_taken_over: Option<LockHolder>,
}

/// The header of a campaign's measurements file: the ball-measurement columns of
/// `docs/formats.md` plus the plan index used when resuming.
pub const CAMPAIGN_HEADER: &str = "pose,ball,q1,q2,q3,q4,q5,q6,rx,ry,rz,payload_kg";

/// The plan indices already recorded in a campaign file's `text`, checked against the
/// plan; and the text to keep (a torn last line, from a crash while writing it, dropped).
/// Nothing is written here: a refused file stays byte-identical.
fn recorded_poses(
    path: &Path,
    text: &str,
    plan: &PlanFile,
) -> Result<(BTreeSet<usize>, String), CampaignError> {
    let refuse = |line: usize, reason: String| CampaignError::NotACampaign {
        path: path.to_path_buf(),
        line,
        reason,
    };
    let body = text.strip_prefix('\u{feff}').unwrap_or(text);
    let header: String = body
        .lines()
        .next()
        .unwrap_or("")
        .chars()
        .filter(|c| !c.is_whitespace())
        .collect();
    if header != CAMPAIGN_HEADER {
        return Err(refuse(
            1,
            format!(
                "the header is `{header}`, not a campaign's `{CAMPAIGN_HEADER}` (a `pose` column first)"
            ),
        ));
    }
    let kept = match body.rfind('\n') {
        Some(cut) if !body.ends_with('\n') => body[..=cut].to_string(),
        Some(_) => body.to_string(),
        None => format!("{body}\n"),
    };
    parse_ball_csv(&kept).map_err(|(line, message)| refuse(line, message))?;
    let mut done = BTreeMap::new();
    for (n, line) in kept.lines().enumerate().skip(1) {
        if line.trim().is_empty() || line.starts_with('#') {
            continue;
        }
        let mut cols = line.split(',').map(str::trim);
        let idx = cols.next().and_then(|s| s.parse::<usize>().ok());
        let ball = cols.next().and_then(|s| s.parse::<u32>().ok());
        let (Some(idx), Some(ball)) = (idx, ball) else {
            return Err(refuse(n + 1, "no plan index in the `pose` column".into()));
        };
        match plan.poses.get(idx.wrapping_sub(1)) {
            Some(p) if p.ball == ball => {}
            Some(p) => {
                return Err(refuse(
                    n + 1,
                    format!(
                        "pose {idx} is on ball {ball} here but on ball {} in the plan",
                        p.ball
                    ),
                ));
            }
            None => {
                return Err(refuse(
                    n + 1,
                    format!("pose {idx} is not in the plan (1..={})", plan.poses.len()),
                ));
            }
        }
        if let Some(first) = done.insert(idx, n + 1) {
            return Err(refuse(
                n + 1,
                format!("pose {idx} is recorded twice (lines {first} and {})", n + 1),
            ));
        }
    }
    Ok((done.into_keys().collect(), kept))
}

/// A campaign folder opened for recording: locked, identity checked or written, the
/// measurements file open for appending.
struct Folder {
    log: std::fs::File,
    csv: PathBuf,
    done: BTreeSet<usize>,
    lock: CampaignLock,
}

/// Lock `dir`, check what a resumed campaign recorded (or that a fresh one finds no
/// campaign), write `campaign.json`, and open `measurements.csv` for appending.
fn open_folder(
    dir: &Path,
    inputs: &CampaignInputs<'_>,
    resume: bool,
) -> Result<Folder, CampaignError> {
    std::fs::create_dir_all(dir).map_err(|cause| IoError::Write {
        path: dir.to_path_buf(),
        cause,
    })?;
    let lock = CampaignLock::acquire(dir)?;
    let csv = dir.join("measurements.csv");
    let werr = |cause| IoError::Write {
        path: csv.clone(),
        cause,
    };
    let now = CampaignIdentity::new(inputs.plan, inputs.model, inputs.artifact, inputs.cell);
    let recorded = CampaignIdentity::read(dir)?;
    let has_rows = std::fs::metadata(&csv).is_ok_and(|m| m.len() > 0);
    if !resume && (has_rows || recorded.is_some()) {
        return Err(CampaignError::AlreadyRecorded {
            dir: dir.to_path_buf(),
        });
    }
    let mut done = BTreeSet::new();
    if has_rows {
        let text = read_text(&csv)?;
        let (poses, kept) = recorded_poses(&csv, &text, inputs.plan)?;
        let Some(was) = &recorded else {
            return Err(CampaignError::NotACampaign {
                path: dir.join(crate::campaign_identity::IDENTITY_FILE),
                line: 0,
                reason: "the folder has no campaign identity file, so what its rows were measured with is unknown; start a new campaign in another folder".into(),
            });
        };
        check_identity(dir, was, &now)?;
        if kept != text {
            crate::write_atomic(&csv, kept.as_bytes())?;
        }
        done = poses;
    } else if let Some(was) = &recorded {
        check_identity(dir, was, &now)?;
    }
    if recorded.is_none() {
        now.write(dir)?;
    }
    let mut log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&csv)
        .map_err(werr)?;
    if !has_rows {
        writeln!(log, "{CAMPAIGN_HEADER}").map_err(werr)?;
        log.sync_data().map_err(werr)?;
    }
    Ok(Folder {
        log,
        csv,
        done,
        lock,
    })
}

fn check_identity(
    dir: &Path,
    was: &CampaignIdentity,
    now: &CampaignIdentity,
) -> Result<(), CampaignError> {
    match was.difference(now) {
        Some((what, recorded, now)) => Err(CampaignError::Mismatch {
            dir: dir.to_path_buf(),
            what,
            recorded,
            now,
        }),
        None => Ok(()),
    }
}

/// The first free `session[-N].mcap` in `dir`.
fn session_path(dir: &Path) -> PathBuf {
    (0..)
        .map(|k| {
            dir.join(if k == 0 {
                "session.mcap".to_string()
            } else {
                format!("session-{k}.mcap")
            })
        })
        .find(|p| !p.exists())
        .unwrap_or_else(|| dir.join("session.mcap"))
}

fn json_arr(v: &[f64]) -> String {
    let items: Vec<String> = v
        .iter()
        .map(|x| {
            if x.is_finite() {
                format!("{x}")
            } else {
                "null".into()
            }
        })
        .collect();
    format!("[{}]", items.join(","))
}

/// One campaign row: plan index, ball, the joints exactly as the controller reported
/// them (degrees, shortest round-trip form: the same text as the MCAP's `/joints`), the
/// readings, the payload the pose was measured with (empty: the model's).
fn campaign_row(
    idx: usize,
    ball: u32,
    q_deg: &[f64; 6],
    r: &[f64; 3],
    payload_kg: Option<f64>,
) -> String {
    let mut s = format!("{idx},{ball}");
    for v in q_deg.iter().chain(r) {
        s.push_str(&format!(",{v}"));
    }
    s.push(',');
    if let Some(kg) = payload_kg {
        s.push_str(&format!("{kg}"));
    }
    s
}

/// The joint readback check: what the controller reports after a motion must be what
/// was commanded, or the row would record a robot that is not where it says.
struct Readback {
    chain: Chain,
    limits_deg: [[f64; 2]; 6],
    tolerance_deg: f64,
}

/// Slack of the relative-move check, mm: the readback's own repeatability noise (σ
/// 1e-3° per joint is about 0.03 mm at the TCP of a small arm) and the nominal model's
/// error over a millimetre-sized move stay far below it; a frozen or jumping axis not.
const MOVE_SLACK_MM: f64 = 0.3;

impl Readback {
    fn new(model: &RobotModel, tolerance_deg: f64) -> Readback {
        Readback {
            chain: Chain::new(model),
            limits_deg: model.joints.each_ref().map(|j| j.limits_deg),
            tolerance_deg,
        }
    }

    fn fail(reason: String) -> Result<(), DeviceError> {
        Err(DeviceError::Readback { reason })
    }

    /// Finite and inside the limits (by more than the tolerance: encoder noise at a limit).
    fn sane(&self, q: &[f64; 6]) -> Result<(), DeviceError> {
        for (k, (v, l)) in q.iter().zip(&self.limits_deg).enumerate() {
            if !v.is_finite() {
                return Self::fail(format!("A{} = {v}, not a finite angle", k + 1));
            }
            if *v < l[0] - self.tolerance_deg || *v > l[1] + self.tolerance_deg {
                let shown = if v.abs() < 1e6 {
                    format!("{v}")
                } else {
                    format!("{v:e}")
                };
                return Self::fail(format!(
                    "A{} = {shown}° is outside its limits [{}°, {}°]",
                    k + 1,
                    l[0],
                    l[1]
                ));
            }
        }
        Ok(())
    }

    /// After a PTP to `target`: every joint within the tolerance of its target.
    fn after_ptp(&self, target: &[f64; 6], q: &[f64; 6]) -> Result<(), DeviceError> {
        self.sane(q)?;
        for k in 0..6 {
            if (q[k] - target[k]).abs() > self.tolerance_deg {
                return Self::fail(format!(
                    "A{} = {}° after a PTP to {}° (more than {}° off)",
                    k + 1,
                    q[k],
                    target[k],
                    self.tolerance_deg
                ));
            }
        }
        Ok(())
    }

    /// After a relative tool move by `d` mm from `before`: the joints changed (not
    /// frozen), and the TCP displacement by the model's FK is the commanded step.
    fn after_move(&self, before: &[f64; 6], q: &[f64; 6], d: [f64; 3]) -> Result<(), DeviceError> {
        self.sane(q)?;
        let step = nalgebra::Vector3::from(d);
        let change = (0..6).map(|k| (q[k] - before[k]).abs()).fold(0.0, f64::max);
        if step.norm() > 0.0 && change < 1e-9 {
            return Self::fail(format!(
                "the joints did not change after a {:.4} mm tool move (frozen at {})",
                step.norm(),
                json_arr(q)
            ));
        }
        let rad = |v: &[f64; 6]| v.map(f64::to_radians);
        let moved = (self.chain.tcp(&rad(before)).inverse() * self.chain.tcp(&rad(q))).p;
        let off = (moved - step).norm();
        if off > 0.5 * step.norm() + MOVE_SLACK_MM {
            return Self::fail(format!(
                "the TCP moved by ({:.4}, {:.4}, {:.4}) mm for a ({:.4}, {:.4}, {:.4}) mm tool move",
                moved[0], moved[1], moved[2], d[0], d[1], d[2]
            ));
        }
        Ok(())
    }
}

/// A running campaign: its files, its counts, its checks. Fields drop in order: the
/// trace and the measurements file are closed before the folder lock is released.
struct Session<'a> {
    rec: Option<Recorder>,
    folder: Folder,
    recorded: usize,
    total: usize,
    /// The poses this session measures that were not recorded when it started
    /// ([`for_this_session`]).
    session_poses: usize,
    summary: Summary,
    settings: &'a CampaignSettings,
    readback: Readback,
    stop: Arc<AtomicBool>,
    artifact: &'a Artifact,
    model: &'a RobotModel,
    aim: Aim,
}

/// The approach correction of a session (`CampaignSettings::correct_approach_mm`).
struct Aim {
    estimate: ApproachCorrection,
    /// The parameters its linearised model fit moves: the model's identifiable ones.
    params: Vec<trical_core::ParamId>,
    ws: Workspace,
    jw: JacobianWorkspace,
}

impl Session<'_> {
    /// The approach and probe joints to send for `pose`, degrees: the plan's, or aimed
    /// by the estimated model error at its ball (an `aim` event says by how much).
    fn aimed(
        &mut self,
        idx: usize,
        pose: &PlannedPose,
    ) -> Result<([f64; 6], [f64; 6]), CampaignError> {
        let planned = (pose.approach_deg, pose.probe_deg);
        let (Some(max), Ok(centre)) = (
            self.settings.correct_approach_mm,
            self.artifact.centre(pose.ball),
        ) else {
            return Ok(planned);
        };
        // The error at the probe pose (the point at the TCP, where centring puts it).
        let at = PoseAt {
            chain: &self.readback.chain,
            params: &self.aim.params,
            q: pose.probe_deg.map(f64::to_radians),
            r: nalgebra::Vector3::zeros(),
        };
        let offset = self
            .aim
            .estimate
            .offset_at(pose.ball, &centre, &at, &mut self.aim.jw);
        if offset.norm() < 0.05 {
            return Ok(planned);
        }
        let chain = &self.readback.chain;
        let mut out = [[0.0; 6]; 2];
        for (k, (which, q)) in [("approach", pose.approach_deg), ("probe", pose.probe_deg)]
            .into_iter()
            .enumerate()
        {
            let q = q.map(f64::to_radians);
            let shifted =
                shifted_joints(chain, &q, &offset, max, &mut self.aim.ws, &mut self.aim.jw)
                    .map_err(|e| CampaignError::Centering {
                        pose: idx,
                        ball: pose.ball,
                        reason: format!("cannot aim the {which} pose: {e}"),
                        done: self.recorded,
                        total: self.total,
                    })?;
            trical_core::model::check_joints_within_limits(self.model, &shifted, 0.0).map_err(
                |source| CampaignError::TargetOutsideLimits {
                    pose: idx,
                    which,
                    source,
                },
            )?;
            out[k] = shifted.map(f64::to_degrees);
        }
        self.event(
            idx,
            "aim",
            &format!(
                "targets moved by [{:.3}, {:.3}, {:.3}] mm (world), from {} recorded poses",
                offset.x,
                offset.y,
                offset.z,
                self.aim.estimate.len()
            ),
        );
        Ok((out[0], out[1]))
    }

    /// Learn from a recorded pose: where the nominal model puts its point.
    fn learn(&mut self, ball: u32, q_deg: &[f64; 6], r: &[f64; 3]) {
        if self.settings.correct_approach_mm.is_none() {
            return;
        }
        if let Ok(centre) = self.artifact.centre(ball) {
            let q = q_deg.map(f64::to_radians);
            let r = nalgebra::Vector3::from(*r);
            let tcp = self.readback.chain.fk(&q, &mut self.aim.ws);
            let predicted = tcp.transform_point(&r);
            let at = PoseAt {
                chain: &self.readback.chain,
                params: &self.aim.params,
                q,
                r,
            };
            self.aim
                .estimate
                .record_at(ball, predicted, centre, &at, &mut self.aim.jw);
        }
    }
}

impl Session<'_> {
    fn record(&self, topic: Topic, json: String) {
        if let Some(r) = &self.rec {
            r.record(topic, json);
        }
    }

    /// The joints as read back: the robot's frames in the trace.
    fn robot_at(&self, q: &[f64; 6]) {
        if let Some(r) = &self.rec {
            r.robot_at(*q);
        }
    }

    /// Where the campaign is: the trace's `/progress` (and the target on `/scene`).
    fn note_progress(&self, pose: usize, ball: u32, starting: bool) {
        let Some(r) = &self.rec else { return };
        if starting {
            let label = format!("pose {pose} of {} · ball {ball}", self.total);
            r.target(ball, label);
        }
        r.progress(ProgressNote {
            pose,
            ball,
            done: self.recorded,
            total: self.total,
            measured_now: self.summary.measured,
            session_poses: self.session_poses,
        });
    }

    fn live(&self) -> Option<std::net::SocketAddr> {
        self.rec.as_ref().and_then(Recorder::live_addr)
    }

    fn event(&self, pose: usize, ev: &str, detail: &str) {
        self.record(
            Topic::Events,
            format!(
                r#"{{"pose":{pose},"event":"{ev}","detail":{}}}"#,
                serde_json::Value::String(detail.into())
            ),
        );
    }

    fn command(&self, pose: usize, kind: &str, target: &[f64]) {
        self.record(
            Topic::Commands,
            format!(
                r#"{{"pose":{pose},"kind":"{kind}","target":{}}}"#,
                json_arr(target)
            ),
        );
    }

    fn device(&self, pose: usize, ball: u32, source: DeviceError) -> CampaignError {
        self.event(pose, "device_fault", &source.to_string());
        CampaignError::Device {
            pose,
            ball,
            source,
            done: self.recorded,
            total: self.total,
        }
    }

    /// `Stopped` if the user asked to stop (checked only between motions).
    fn check_stop(&self, pose: usize, when: &str) -> Result<(), CampaignError> {
        if self.stop.load(Ordering::SeqCst) {
            self.event(pose, "stopped", when);
            return Err(CampaignError::Stopped {
                done: self.recorded,
                total: self.total,
            });
        }
        Ok(())
    }

    /// Close the trace (footer, index): the error of any write during the session.
    fn close(&mut self) -> Result<(), IoError> {
        self.rec.take().map_or(Ok(()), Recorder::finish)
    }
}

/// PTP to `target` and check the readback; the joints as read.
async fn ptp<R: RobotLink>(
    s: &Session<'_>,
    robot: &mut R,
    (idx, ball): (usize, u32),
    kind: &str,
    target: [f64; 6],
    vel: u8,
) -> Result<[f64; 6], CampaignError> {
    s.command(idx, kind, &target);
    let dev = |e| s.device(idx, ball, e);
    robot.ptp(target, vel).await.map_err(dev)?;
    let q = robot.joints().await.map_err(dev)?;
    s.robot_at(&q);
    s.readback.after_ptp(&target, &q).map_err(dev)?;
    Ok(q)
}

/// Read the three indicators (a flaky line gets two more tries); a reading that is not
/// finite or beyond the stroke is a device fault.
async fn read_probe<P: Probe>(
    s: &Session<'_>,
    probe: &mut P,
    (idx, ball): (usize, u32),
) -> Result<[Option<f64>; 3], CampaignError> {
    let half = s.settings.stroke_mm / 2.0;
    let mut tries = 0;
    let readings = loop {
        match probe.read().await {
            Ok(r) => break r,
            Err(DeviceError::Indicator { index, reason }) if tries < 2 => {
                tries += 1;
                s.event(
                    idx,
                    "indicator_retry",
                    &format!("indicator {index}: {reason}"),
                );
            }
            Err(e) => return Err(s.device(idx, ball, e)),
        }
    };
    for (k, v) in readings.iter().enumerate() {
        if let Some(v) = v
            && !(v.is_finite() && v.abs() <= half)
        {
            let reason = format!("reading {v} mm is beyond the stroke (±{half} mm)");
            return Err(s.device(
                idx,
                ball,
                DeviceError::Indicator {
                    index: k + 1,
                    reason,
                },
            ));
        }
    }
    Ok(readings)
}

/// Centre the probe on the ball from joints `q` (as read); the readings to record and
/// the joints as read after the last motion.
async fn centre<R: RobotLink, P: Probe>(
    s: &mut Session<'_>,
    robot: &mut R,
    probe: &mut P,
    (idx, pose): (usize, &PlannedPose),
    approach: [f64; 6],
    mut q: [f64; 6],
    progress: &mut dyn FnMut(Progress),
) -> Result<([f64; 3], [f64; 6]), CampaignError> {
    let at = (idx, pose.ball);
    let mut c = Centering::new(s.settings.centering);
    loop {
        let readings = read_probe(s, probe, at).await?;
        let r: Vec<f64> = readings.iter().map(|v| v.unwrap_or(f64::NAN)).collect();
        s.record(
            Topic::Indicators,
            format!(
                r#"{{"pose":{idx},"iteration":{},"r_mm":{}}}"#,
                c.moves(),
                json_arr(&r)
            ),
        );
        progress(Progress {
            done: s.recorded,
            total: s.total,
            iteration: c.moves(),
            residual_mm: r
                .iter()
                .filter(|v| v.is_finite())
                .fold(0.0f64, |m, v| m.max(v.abs())),
            live: s.live(),
        });
        match c.step(readings) {
            Action::Move(d) => {
                s.check_stop(idx, "by the user, during centring")?;
                s.command(idx, "move_tool", &d);
                let dev = |e| s.device(idx, pose.ball, e);
                robot
                    .move_tool(d, s.settings.probe_vel_percent)
                    .await
                    .map_err(dev)?;
                let after = robot.joints().await.map_err(dev)?;
                s.robot_at(&after);
                s.readback.after_move(&q, &after, d).map_err(dev)?;
                q = after;
            }
            Action::Done(r) => {
                s.summary.centering_moves += c.moves();
                return Ok((r, q));
            }
            Action::Fail(f) => {
                s.event(idx, "centering_failed", &f.to_string());
                // Back off before stopping: never leave the probe pressed on the ball.
                let _ = robot.ptp(approach, s.settings.probe_vel_percent).await;
                return Err(CampaignError::Centering {
                    pose: idx,
                    ball: pose.ball,
                    reason: f.to_string(),
                    done: s.recorded,
                    total: s.total,
                });
            }
        }
    }
}

/// Append one row and sync it before the next motion; the same joints go to `/joints`.
fn record_row(
    s: &mut Session<'_>,
    (idx, ball): (usize, u32),
    q_deg: &[f64; 6],
    r: &[f64; 3],
    payload_kg: Option<f64>,
) -> Result<(), CampaignError> {
    s.record(
        Topic::Joints,
        format!(r#"{{"pose":{idx},"q_deg":{}}}"#, json_arr(q_deg)),
    );
    if let Some(k) = q_deg.iter().chain(r).position(|v| !v.is_finite()) {
        let reason = format!("value {k} of the row is not finite");
        return Err(s.device(idx, ball, DeviceError::Readback { reason }));
    }
    let werr = |cause| IoError::Write {
        path: s.folder.csv.clone(),
        cause,
    };
    let row = campaign_row(idx, ball, q_deg, r, payload_kg);
    writeln!(s.folder.log, "{row}").map_err(werr)?;
    s.folder.log.sync_data().map_err(werr)?;
    s.recorded += 1;
    s.summary.measured += 1;
    Ok(())
}

/// One pose: approach, probe, centre, record, retract.
async fn measure_pose<R: RobotLink, P: Probe>(
    s: &mut Session<'_>,
    robot: &mut R,
    probe: &mut P,
    (idx, pose): (usize, &PlannedPose),
    progress: &mut dyn FnMut(Progress),
) -> Result<(), CampaignError> {
    let at = (idx, pose.ball);
    let (travel, slow) = (s.settings.travel_vel_percent, s.settings.probe_vel_percent);
    s.event(idx, "pose_start", &format!("ball {}", pose.ball));
    s.note_progress(idx, pose.ball, true);
    let (approach, probe_at) = s.aimed(idx, pose)?;
    ptp(s, robot, at, "ptp_approach", approach, travel).await?;
    let q = ptp(s, robot, at, "ptp_probe", probe_at, slow).await?;
    let moves_before = s.summary.centering_moves;
    let (r, q) = centre(s, robot, probe, (idx, pose), approach, q, progress).await?;
    record_row(s, at, &q, &r, pose.payload_kg)?;
    s.learn(pose.ball, &q, &r);
    let moves = s.summary.centering_moves - moves_before;
    s.event(idx, "recorded", &format!("{moves} centring moves"));
    ptp(s, robot, at, "ptp_retract", approach, slow).await?;
    s.note_progress(idx, pose.ball, false);
    progress(Progress {
        done: s.recorded,
        total: s.total,
        iteration: 0,
        residual_mm: 0.0,
        live: s.live(),
    });
    Ok(())
}

/// What stands in the cell: the artifact's placement and the probe's payload.
#[derive(Default)]
struct Setup {
    standing: Option<usize>,
    carrying: Option<f64>,
}

/// Whether `pose` is measured by a session of `settings`: on its placement of the
/// artifact and with its payload, where the session names them.
fn for_this_session(settings: &CampaignSettings, pose: &PlannedPose) -> bool {
    let (k, _) = Artifact::placement_of(pose.ball);
    !(settings.placement.is_some_and(|on| on != k)
        || settings
            .payload_kg
            .is_some_and(|on| pose.payload_kg.is_some_and(|p| p != on)))
}

/// Whether pose `idx` is this session's (its placement and payload), and if so the cell
/// set up for it: the placement announced, a new payload put on the robot (or, with
/// the session's payload given, only announced).
async fn set_up<R: RobotLink>(
    s: &mut Session<'_>,
    robot: &mut R,
    (idx, pose): (usize, &PlannedPose),
    setup: &mut Setup,
) -> Result<bool, CampaignError> {
    let settings = s.settings;
    let (k, _) = Artifact::placement_of(pose.ball);
    if !for_this_session(settings, pose) {
        s.summary.elsewhere += 1;
        return Ok(false);
    }
    if s.artifact.placement_count() > 1 && setup.standing != Some(k) {
        setup.standing = Some(k);
        let name = s.artifact.placement_name(k);
        s.event(
            idx,
            "placement",
            &format!("artifact at placement {k} ({name})"),
        );
    }
    if let Some(kg) = pose.payload_kg
        && setup.carrying != Some(kg)
    {
        setup.carrying = Some(kg);
        if settings.payload_kg.is_none() {
            let told = robot.set_payload(kg).await;
            told.map_err(|e| s.device(idx, pose.ball, e))?;
        }
        s.event(idx, "payload", &format!("probe carries {kg} kg"));
    }
    Ok(true)
}

/// The session's trace: the JSON channels, the scene of the campaign's robot and
/// artifact, its estimated cell time for `/progress`, the live view if asked for.
fn start_trace(
    mcap: &Path,
    inputs: &CampaignInputs<'_>,
    settings: &CampaignSettings,
) -> Result<Recorder, CampaignError> {
    let estimated = crate::cell_time::estimated_cell_time_s(
        inputs.plan,
        inputs.model,
        inputs.artifact,
        settings,
    );
    let opts = TraceOptions {
        live: settings.live,
        scene: Some(SceneSource::new(inputs.model, inputs.artifact)),
        estimated_s: Some(estimated),
    };
    Ok(Recorder::start_with(mcap, opts)?)
}

/// The session has started: its event, where the live view listens, the first progress.
fn announce_start(s: &Session<'_>, progress: &mut dyn FnMut(Progress)) {
    let (total, recorded) = (s.total, s.recorded);
    s.event(
        0,
        "session_start",
        &format!("{total} poses planned, {recorded} already recorded"),
    );
    if let Some(addr) = s.live() {
        s.event(0, "live_view", &format!("ws://{addr}"));
    }
    s.note_progress(0, 0, false);
    progress(Progress {
        done: recorded,
        total,
        iteration: 0,
        residual_mm: 0.0,
        live: s.live(),
    });
}

/// Run the plan of `inputs` on the cell; write `measurements.csv`, `campaign.json` and
/// `session[-N].mcap` into `out_dir`, holding `campaign.lock` while running. `resume`
/// continues the campaign recorded there (same plan, robot model and artifact).
#[allow(clippy::too_many_arguments)]
pub async fn run<R: RobotLink, P: Probe>(
    robot: &mut R,
    probe: &mut P,
    inputs: &CampaignInputs<'_>,
    out_dir: &Path,
    settings: &CampaignSettings,
    resume: bool,
    stop: Arc<AtomicBool>,
    progress: &mut dyn FnMut(Progress),
) -> Result<Summary, CampaignError> {
    inputs.check(settings)?;
    let folder = open_folder(out_dir, inputs, resume)?;
    let mcap = session_path(out_dir);
    let plan = inputs.plan;
    let rec = start_trace(&mcap, inputs, settings)?;
    let mut s = Session {
        rec: Some(rec),
        recorded: folder.done.len(),
        total: plan.poses.len(),
        session_poses: (plan.poses.iter().enumerate())
            .filter(|(i, p)| !folder.done.contains(&(i + 1)) && for_this_session(settings, p))
            .count(),
        summary: Summary {
            measured: 0,
            skipped: 0,
            elsewhere: 0,
            centering_moves: 0,
            csv: folder.csv.clone(),
            mcap,
            lock_taken_over: folder.lock.taken_over().cloned(),
        },
        folder,
        settings,
        readback: Readback::new(inputs.model, settings.readback_tolerance_deg),
        stop,
        artifact: inputs.artifact,
        model: inputs.model,
        aim: Aim {
            estimate: ApproachCorrection::new(),
            params: inputs.model.identified_parameters(),
            ws: Workspace::new(),
            jw: JacobianWorkspace::new(),
        },
    };
    if let Some(h) = s.folder.lock.taken_over() {
        let detail = format!("stale lock of {h} (not running) taken over");
        s.event(0, "lock_taken_over", &detail);
    }
    let total = s.total;
    announce_start(&s, progress);
    let mut result = Ok(());
    let mut setup = Setup::default();
    for (i, pose) in plan.poses.iter().enumerate() {
        if s.folder.done.contains(&(i + 1)) {
            s.summary.skipped += 1;
            continue;
        }
        match set_up(&mut s, robot, (i + 1, pose), &mut setup).await {
            Ok(true) => {}
            Ok(false) => continue,
            Err(e) => {
                result = Err(e);
                break;
            }
        }
        result = match s.check_stop(i + 1, "by the user") {
            Ok(()) => measure_pose(&mut s, robot, probe, (i + 1, pose), progress).await,
            Err(e) => Err(e),
        };
        if result.is_err() {
            break;
        }
    }
    if result.is_ok() {
        let elsewhere = match s.summary.elsewhere {
            0 => String::new(),
            n => format!("; {n} on other placements of the artifact or payloads"),
        };
        s.event(
            0,
            "session_end",
            &format!("{} of {total} poses recorded{elsewhere}", s.recorded),
        );
    }
    let closed = s.close();
    result?;
    closed?;
    Ok(s.summary.clone())
}
