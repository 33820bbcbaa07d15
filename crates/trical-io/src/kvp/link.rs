//! [`KrlRobot`]: the [`RobotLink`] of a KUKA controller, through KUKAVARPROXY and the KRL
//! contract of `docs/formats.md` (the program in `data/krl/trical.src`).
//!
//! A command is: write the target (`TRICAL_AXIS` or `TRICAL_FRAME`), `TRICAL_VEL` and
//! `TRICAL_CMD`, then increment `TRICAL_SEQ` — the trigger, written last so the robot
//! never sees a half-written command — and poll until `TRICAL_ACK == TRICAL_SEQ`; then
//! `TRICAL_ERR` says whether the robot refused. The sequence counter continues from the
//! controller's value, so a new session never re-triggers or skips one.

use std::time::Duration;

use crate::devices::{DeviceError, RobotLink};
use crate::kvp::client::{KvpClient, KvpError};
use crate::kvp::krl::{format_axis, format_frame, parse_axis, parse_int};

/// Settings of the motion handshake.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KrlOptions {
    /// How often `TRICAL_ACK` is polled while a motion runs.
    pub poll: Duration,
    /// Longest a motion (with settling) may take before [`DeviceError::Timeout`].
    pub motion_timeout: Duration,
}

impl Default for KrlOptions {
    fn default() -> Self {
        Self {
            poll: Duration::from_millis(20),
            motion_timeout: Duration::from_secs(120),
        }
    }
}

/// A KUKA robot driven through the TRICAL_* globals.
#[derive(Debug)]
pub struct KrlRobot {
    client: KvpClient,
    opts: KrlOptions,
    seq: i64,
}

/// `TRICAL_ERR` in words.
fn refusal(code: i64) -> String {
    match code {
        1 => "target unreachable".into(),
        2 => "target outside the joint limits".into(),
        3 => "bad command (unknown TRICAL_CMD or TRICAL_VEL out of 1..100)".into(),
        c => format!("unknown TRICAL_ERR code {c}"),
    }
}

impl KrlRobot {
    /// Drive the robot behind `client`; reads `TRICAL_SEQ` so the counter continues.
    pub async fn new(client: KvpClient, opts: KrlOptions) -> Result<KrlRobot, DeviceError> {
        let mut robot = KrlRobot {
            client,
            opts,
            seq: 0,
        };
        robot.seq = robot.read_int("TRICAL_SEQ").await?;
        Ok(robot)
    }

    /// The underlying client (e.g. to read `$OV_PRO`).
    pub fn client(&self) -> &KvpClient {
        &self.client
    }

    /// The last sequence number sent.
    pub fn seq(&self) -> i64 {
        self.seq
    }

    fn device(&self) -> String {
        self.client.addr().to_string()
    }

    async fn read_int(&self, name: &str) -> Result<i64, DeviceError> {
        let v = self.client.read(name).await?;
        parse_int(&v).map_err(|e| DeviceError::Protocol {
            device: self.device(),
            reason: format!("{name}: {e}"),
        })
    }

    async fn write(&self, name: &str, value: &str) -> Result<(), DeviceError> {
        self.client
            .write(name, value)
            .await
            .map(|_| ())
            .map_err(|e| match e {
                // Status 0 on a write: the variable is not declared or not writable.
                KvpError::Failed { addr, name } => DeviceError::Protocol {
                    device: addr,
                    reason: format!(
                        "writing `{name}` failed (declared in $config.dat? see data/krl/)"
                    ),
                },
                other => other.into(),
            })
    }

    fn check_vel(vel_percent: u8) -> Result<(), DeviceError> {
        if (1..=100).contains(&vel_percent) {
            Ok(())
        } else {
            Err(DeviceError::Refused {
                code: 3,
                reason: format!("velocity {vel_percent} % is not in 1..100 (not sent)"),
            })
        }
    }

    /// Pull the trigger and wait for the acknowledgement, then read `TRICAL_ERR`.
    async fn trigger(&mut self, cmd: i64, vel_percent: u8) -> Result<(), DeviceError> {
        self.write("TRICAL_VEL", &vel_percent.to_string()).await?;
        self.write("TRICAL_CMD", &cmd.to_string()).await?;
        // KRL INT is 32 bits; wrap to 1 (never 0, the value of a fresh $config.dat).
        let next = if self.seq >= i64::from(i32::MAX) || self.seq < 0 {
            1
        } else {
            self.seq + 1
        };
        self.write("TRICAL_SEQ", &next.to_string()).await?;
        self.seq = next;
        let start = tokio::time::Instant::now();
        let deadline = start + self.opts.motion_timeout;
        let poll = self.opts.poll.max(Duration::from_millis(1));
        // Bounded by the motion timeout (and so by timeout / poll iterations).
        loop {
            let ack = self.read_int("TRICAL_ACK").await?;
            if ack == next {
                break;
            }
            if tokio::time::Instant::now() + poll > deadline {
                return Err(DeviceError::Timeout {
                    device: self.device(),
                    timeout_ms: self.opts.motion_timeout.as_millis() as u64,
                });
            }
            tokio::time::sleep(poll).await;
        }
        match self.read_int("TRICAL_ERR").await? {
            0 => Ok(()),
            code => Err(DeviceError::Refused {
                code,
                reason: refusal(code),
            }),
        }
    }
}

impl RobotLink for KrlRobot {
    async fn joints(&mut self) -> Result<[f64; 6], DeviceError> {
        let v = self.client.read("$AXIS_ACT").await?;
        parse_axis(&v).map_err(|e| DeviceError::Protocol {
            device: self.device(),
            reason: e.to_string(),
        })
    }

    async fn ptp(&mut self, q_deg: [f64; 6], vel_percent: u8) -> Result<(), DeviceError> {
        Self::check_vel(vel_percent)?;
        if q_deg.iter().any(|v| !v.is_finite()) {
            return Err(DeviceError::Refused {
                code: 3,
                reason: format!("non-finite joint target {q_deg:?} (not sent)"),
            });
        }
        self.write("TRICAL_AXIS", &format_axis(&q_deg)).await?;
        self.trigger(1, vel_percent).await
    }

    async fn move_tool(&mut self, d_mm: [f64; 3], vel_percent: u8) -> Result<(), DeviceError> {
        Self::check_vel(vel_percent)?;
        if d_mm.iter().any(|v| !v.is_finite()) {
            return Err(DeviceError::Refused {
                code: 3,
                reason: format!("non-finite tool move {d_mm:?} (not sent)"),
            });
        }
        let f = [d_mm[0], d_mm[1], d_mm[2], 0.0, 0.0, 0.0];
        self.write("TRICAL_FRAME", &format_frame(&f)).await?;
        self.trigger(2, vel_percent).await
    }
}
