//! A measurement campaign: run a plan against a cell, pose after pose — approach, probe,
//! centre, record, retract — appending each measured point to `measurements.csv` (flushed
//! and synced before the next motion) and the whole trace to an MCAP session file.
//!
//! Nothing measured is lost: a crash, a dropped cable or Ctrl-C leaves every recorded row
//! on disk, and `resume` skips the poses already in the file (by their plan index), so
//! every planned point ends up in the file exactly once.

use std::collections::BTreeSet;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use thiserror::Error;
use trical_core::BallMeasurement;

use crate::centering::{Action, Centering, CenteringSettings};
use crate::devices::{DeviceError, Probe, RobotLink};
use crate::files::{IoError, read_text};
use crate::measurements::{ball_row, parse_ball_csv};
use crate::plan_file::PlanFile;
use crate::recorder::{Recorder, Topic};

/// Why a campaign stopped.
#[derive(Debug, Error)]
pub enum CampaignError {
    /// A device failed; the poses before it are on disk.
    #[error(
        "pose {pose} (ball {ball}): {source}; {done} of {total} poses are recorded, run again with --resume"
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
        "pose {pose} (ball {ball}): {reason}; {done} of {total} poses are recorded, run again with --resume"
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
    #[error("stopped by the user after {done} of {total} poses; run again with --resume")]
    Stopped {
        /// Poses on disk.
        done: usize,
        /// Poses planned.
        total: usize,
    },
    /// A file could not be read or written.
    #[error(transparent)]
    Io(#[from] IoError),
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
}

impl Default for CampaignSettings {
    fn default() -> Self {
        Self {
            centering: CenteringSettings::default(),
            travel_vel_percent: 30,
            probe_vel_percent: 5,
        }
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
}

/// What a finished campaign did.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Poses measured in this session.
    pub measured: usize,
    /// Poses skipped because an earlier session recorded them.
    pub skipped: usize,
    /// Centring moves in this session.
    pub centering_moves: usize,
    /// The measurements file.
    pub csv: PathBuf,
    /// The session trace.
    pub mcap: PathBuf,
}

/// The header of a campaign's measurements file: the ball-measurement columns of
/// `docs/formats.md` plus the plan index used by `--resume`.
pub const CAMPAIGN_HEADER: &str = "pose,ball,q1,q2,q3,q4,q5,q6,rx,ry,rz,payload_kg";

/// Open (or create) the measurements file; return it and the plan indices already in it.
/// A torn last line (a crash while writing it) is dropped before appending.
fn open_log(path: &Path, resume: bool) -> Result<(std::fs::File, BTreeSet<usize>), IoError> {
    let werr = |cause| IoError::Write {
        path: path.to_path_buf(),
        cause,
    };
    let mut done = BTreeSet::new();
    if resume && path.exists() {
        let mut text = read_text(path)?;
        if !text.ends_with('\n') {
            if let Some(cut) = text.rfind('\n') {
                text.truncate(cut + 1);
            } else {
                text.clear();
            }
            crate::write_atomic(path, text.as_bytes())?;
        }
        if !text.trim().is_empty() {
            parse_ball_csv(&text).map_err(|(line, message)| IoError::Csv {
                path: path.to_path_buf(),
                line,
                message,
            })?;
            for (n, line) in text.lines().enumerate().skip(1) {
                let idx = line
                    .split(',')
                    .next()
                    .and_then(|s| s.trim().parse::<usize>().ok());
                match idx {
                    Some(i) => {
                        done.insert(i);
                    }
                    None if line.trim().is_empty() || line.starts_with('#') => {}
                    None => {
                        return Err(IoError::Csv {
                            path: path.to_path_buf(),
                            line: n + 1,
                            message: "no plan index in the `pose` column: not a campaign file"
                                .into(),
                        });
                    }
                }
            }
        }
    } else if path.exists() && !resume {
        return Err(werr(std::io::Error::new(
            std::io::ErrorKind::AlreadyExists,
            "a campaign is already recorded here; use --resume to continue it or choose another --out",
        )));
    }
    let fresh = !path.exists()
        || std::fs::metadata(path)
            .map(|m| m.len() == 0)
            .unwrap_or(true);
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .map_err(werr)?;
    if fresh {
        writeln!(f, "{CAMPAIGN_HEADER}").map_err(werr)?;
        f.sync_data().map_err(werr)?;
    }
    Ok((f, done))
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

/// Run `plan` on the cell; write `measurements.csv` and `session[-N].mcap` into `out_dir`.
#[allow(clippy::too_many_arguments)]
pub async fn run<R: RobotLink, P: Probe>(
    robot: &mut R,
    probe: &mut P,
    plan: &PlanFile,
    out_dir: &Path,
    settings: &CampaignSettings,
    resume: bool,
    stop: Arc<AtomicBool>,
    progress: &mut dyn FnMut(Progress),
) -> Result<Summary, CampaignError> {
    std::fs::create_dir_all(out_dir).map_err(|cause| IoError::Write {
        path: out_dir.to_path_buf(),
        cause,
    })?;
    let csv = out_dir.join("measurements.csv");
    let (mut log, done) = open_log(&csv, resume)?;
    let mut k = 0;
    let mcap = loop {
        let name = if k == 0 {
            "session.mcap".to_string()
        } else {
            format!("session-{k}.mcap")
        };
        let p = out_dir.join(name);
        if !p.exists() {
            break p;
        }
        k += 1;
    };
    let rec = Recorder::start(&mcap)?;
    let total = plan.poses.len();
    let mut recorded = done.len();
    let mut summary = Summary {
        measured: 0,
        skipped: 0,
        centering_moves: 0,
        csv: csv.clone(),
        mcap: mcap.clone(),
    };
    let event = |pose: usize, ev: &str, detail: &str| {
        rec.record(
            Topic::Events,
            format!(
                r#"{{"pose":{pose},"event":"{ev}","detail":{}}}"#,
                serde_json::Value::String(detail.into())
            ),
        )
    };
    event(
        0,
        "session_start",
        &format!("{total} poses planned, {recorded} already recorded"),
    );
    for (i, pose) in plan.poses.iter().enumerate() {
        let idx = i + 1;
        if done.contains(&idx) {
            summary.skipped += 1;
            continue;
        }
        if stop.load(Ordering::SeqCst) {
            event(idx, "stopped", "by the user");
            rec.finish()?;
            return Err(CampaignError::Stopped {
                done: recorded,
                total,
            });
        }
        let dev = |source: DeviceError, recorded: usize| CampaignError::Device {
            pose: idx,
            ball: pose.ball,
            source,
            done: recorded,
            total,
        };
        event(idx, "pose_start", &format!("ball {}", pose.ball));
        rec.record(
            Topic::Commands,
            format!(
                r#"{{"pose":{idx},"kind":"ptp_approach","target":{}}}"#,
                json_arr(&pose.approach_deg)
            ),
        );
        robot
            .ptp(pose.approach_deg, settings.travel_vel_percent)
            .await
            .map_err(|e| dev(e, recorded))?;
        rec.record(
            Topic::Commands,
            format!(
                r#"{{"pose":{idx},"kind":"ptp_probe","target":{}}}"#,
                json_arr(&pose.probe_deg)
            ),
        );
        robot
            .ptp(pose.probe_deg, settings.probe_vel_percent)
            .await
            .map_err(|e| dev(e, recorded))?;
        let mut c = Centering::new(settings.centering);
        let r = loop {
            // A flaky indicator line (garbage, a parity error) gets two more tries.
            let mut tries = 0;
            let readings = loop {
                match probe.read().await {
                    Ok(r) => break r,
                    Err(DeviceError::Indicator { index, reason }) if tries < 2 => {
                        tries += 1;
                        event(
                            idx,
                            "indicator_retry",
                            &format!("indicator {index}: {reason}"),
                        );
                    }
                    Err(e) => return Err(dev(e, recorded)),
                }
            };
            let r: Vec<f64> = readings.iter().map(|v| v.unwrap_or(f64::NAN)).collect();
            rec.record(
                Topic::Indicators,
                format!(
                    r#"{{"pose":{idx},"iteration":{},"r_mm":{}}}"#,
                    c.moves(),
                    json_arr(&r)
                ),
            );
            let worst = r.iter().fold(
                0.0f64,
                |m, v| if v.is_finite() { m.max(v.abs()) } else { m },
            );
            progress(Progress {
                done: recorded,
                total,
                iteration: c.moves(),
                residual_mm: worst,
            });
            match c.step(readings) {
                Action::Move(d) => {
                    if stop.load(Ordering::SeqCst) {
                        event(idx, "stopped", "by the user, during centring");
                        rec.finish()?;
                        return Err(CampaignError::Stopped {
                            done: recorded,
                            total,
                        });
                    }
                    rec.record(
                        Topic::Commands,
                        format!(
                            r#"{{"pose":{idx},"kind":"move_tool","target":{}}}"#,
                            json_arr(&d)
                        ),
                    );
                    robot
                        .move_tool(d, settings.probe_vel_percent)
                        .await
                        .map_err(|e| dev(e, recorded))?;
                }
                Action::Done(r) => break r,
                Action::Fail(f) => {
                    event(idx, "centering_failed", &f.to_string());
                    // Back off before stopping: never leave the probe pressed on the ball.
                    let _ = robot
                        .ptp(pose.approach_deg, settings.probe_vel_percent)
                        .await;
                    rec.finish()?;
                    return Err(CampaignError::Centering {
                        pose: idx,
                        ball: pose.ball,
                        reason: f.to_string(),
                        done: recorded,
                        total,
                    });
                }
            }
        };
        summary.centering_moves += c.moves();
        let q_deg = robot.joints().await.map_err(|e| dev(e, recorded))?;
        rec.record(
            Topic::Joints,
            format!(r#"{{"pose":{idx},"q_deg":{}}}"#, json_arr(&q_deg)),
        );
        let m = BallMeasurement {
            ball: pose.ball,
            q: q_deg.map(f64::to_radians),
            r,
            payload_kg: None,
        };
        let werr = |cause| IoError::Write {
            path: csv.clone(),
            cause,
        };
        writeln!(log, "{idx},{}", ball_row(&m)).map_err(werr)?;
        log.sync_data().map_err(werr)?;
        recorded += 1;
        summary.measured += 1;
        event(idx, "recorded", &format!("{} centring moves", c.moves()));
        robot
            .ptp(pose.approach_deg, settings.probe_vel_percent)
            .await
            .map_err(|e| dev(e, recorded))?;
        progress(Progress {
            done: recorded,
            total,
            iteration: 0,
            residual_mm: 0.0,
        });
    }
    event(
        0,
        "session_end",
        &format!("{recorded} of {total} poses recorded"),
    );
    rec.finish()?;
    Ok(summary)
}
