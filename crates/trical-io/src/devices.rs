//! What a campaign needs from the cell, as two traits: a robot that reports its joints
//! and moves (PTP in joints, relative moves of the TCP in the tool frame), and a probe
//! that reads its three indicators. Real drivers (KUKAVARPROXY, Sylvac serial lines) and
//! the simulated cell implement them; the campaign runner is generic over both.

use thiserror::Error;

/// A device failure: what and where, never a panic.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum DeviceError {
    /// No answer within the timeout.
    #[error("{device}: no answer within {timeout_ms} ms")]
    Timeout {
        /// Which device (address or port).
        device: String,
        /// The timeout.
        timeout_ms: u64,
    },
    /// The connection dropped or could not be made.
    #[error("{device}: connection lost: {reason}")]
    Disconnected {
        /// Which device.
        device: String,
        /// Why.
        reason: String,
    },
    /// The device answered something that is not a valid reply.
    #[error("{device}: bad reply: {reason}")]
    Protocol {
        /// Which device.
        device: String,
        /// What was wrong.
        reason: String,
    },
    /// The device cannot do what the campaign asks of it (nothing was sent).
    #[error("{reason}")]
    Unsupported {
        /// What, and what to do instead.
        reason: String,
    },
    /// The robot refused a command (`TRICAL_ERR`).
    #[error("robot refused the command: {reason} (TRICAL_ERR {code})")]
    Refused {
        /// TRICAL_ERR value.
        code: i64,
        /// Its meaning.
        reason: String,
    },
    /// The robot's joint readback (`$AXIS_ACT`) does not match the motion just commanded:
    /// not finite, outside the joint limits, off the PTP target, or frozen or jumping
    /// after a relative move. Recording it would fake a measurement.
    #[error("robot joint readback: {reason}")]
    Readback {
        /// What is wrong, with the values.
        reason: String,
    },
    /// An indicator error other than "not touching" (ERR0, ERR1, ERR2, garbage), or a
    /// reading beyond the indicator's stroke.
    #[error("indicator {index}: {reason}")]
    Indicator {
        /// 1, 2 or 3.
        index: usize,
        /// What it said.
        reason: String,
    },
}

/// The robot side of the KRL contract (`docs/formats.md`), in degrees and mm.
#[allow(async_fn_in_trait)]
pub trait RobotLink {
    /// Actual joints A1..A6, degrees.
    async fn joints(&mut self) -> Result<[f64; 6], DeviceError>;
    /// PTP to joints (degrees) at `vel_percent`; returns when the motion has settled.
    async fn ptp(&mut self, q_deg: [f64; 6], vel_percent: u8) -> Result<(), DeviceError>;
    /// Move the TCP by `d_mm` in the tool frame (LIN_REL #TOOL); returns when settled.
    async fn move_tool(&mut self, d_mm: [f64; 3], vel_percent: u8) -> Result<(), DeviceError>;
    /// The probe now carries `kg` (a plan with `--payloads`): a simulated cell changes its
    /// robot's load; a real one cannot change weight disks by itself, so it refuses, and
    /// such a plan is measured one payload per session (`trical measure --payload`).
    async fn set_payload(&mut self, kg: f64) -> Result<(), DeviceError> {
        Err(DeviceError::Unsupported {
            reason: format!(
                "this robot cannot put {kg} kg on the probe by itself: measure the plan one payload per session (--payload KG)"
            ),
        })
    }
}

/// The three indicators, already mapped to the TCP frame (the cell's `axes`): the ball
/// centre's x, y, z in mm; `None` where an indicator is out of range (ERR3: not touching
/// or past its stroke).
#[allow(async_fn_in_trait)]
pub trait Probe {
    /// Read all three (concurrently where the hardware allows).
    async fn read(&mut self) -> Result<[Option<f64>; 3], DeviceError>;
}
