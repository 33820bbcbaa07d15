//! Exit statuses: which failure gets which code (README "Output, logs and exit codes").
//!
//! CI scripts branch on the status, so the rule is one function, applied once in `main`:
//! 3 when the machine failed us (a device, or the OS refusing to read or write a file
//! that exists), 2 when a robot's calibration is not good enough (`--fail-above`), 1 for
//! everything the user can fix in the input or the command line — malformed content
//! (a binary or non-UTF-8 file) included —, 130 when the user stopped it (Ctrl-C), 0
//! otherwise. Devices and the cell setup report io's typed errors (`DeviceError`,
//! `CellError`, `CampaignError`); nothing here parses a message.

use std::io::ErrorKind;

use trical_io::IoError;
use trical_io::campaign::CampaignError;
use trical_io::cell::CellError;
use trical_io::devices::DeviceError;

/// Success.
pub const OK: u8 = 0;
/// Usage or input error: a bad flag, a missing or malformed file, data that do not
/// determine the parameters.
pub const INPUT: u8 = 1;
/// A robot is above the `--fail-above` bound.
pub const BOUND: u8 = 2;
/// A device failed, or the OS failed to read or write a file.
pub const IO: u8 = 3;
/// Stopped by the user (Ctrl-C; 128 + SIGINT, as a shell reports it).
pub const STOPPED: u8 = 130;

/// The severity order of the codes when several failures meet (a batch): the user's
/// Ctrl-C (130) over I/O (3) over bound (2) over input (1) over ok (0). A failed bound is a verdict on a real robot
/// that somebody must act on, so a broken folder elsewhere must not hide it; an I/O
/// failure says the verdicts themselves may be incomplete, so it wins over both.
pub fn worst(a: u8, b: u8) -> u8 {
    let rank = |c: u8| match c {
        STOPPED => 4,
        IO => 3,
        BOUND => 2,
        INPUT => 1,
        _ => 0,
    };
    if rank(b) > rank(a) { b } else { a }
}

/// An error that carries its exit status: a command that has already printed its result
/// (a batch summary, an identification over the bound) and only needs to fail.
#[derive(Debug)]
pub struct Coded {
    /// The exit status.
    pub code: u8,
    /// What `trical: error:` says.
    pub message: String,
}

impl std::fmt::Display for Coded {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Coded {}

/// Whether an OS error is about the machine (3) rather than about the path or content the
/// user gave (1): a file that does not exist, an output that would overwrite a recorded
/// campaign, or content that is not text (`InvalidData`: a binary or non-UTF-8 file) is
/// fixed by changing the command line or the file.
fn os_failure(kind: ErrorKind) -> bool {
    !matches!(
        kind,
        ErrorKind::NotFound | ErrorKind::AlreadyExists | ErrorKind::InvalidData
    )
}

/// The exit status of a failed command.
pub fn code(e: &anyhow::Error) -> u8 {
    let mut code = INPUT;
    for c in e.chain() {
        let this = if let Some(x) = c.downcast_ref::<Coded>() {
            x.code
        } else if let Some(x) = c.downcast_ref::<CampaignError>() {
            campaign_code(x)
        } else if let Some(x) = c.downcast_ref::<CellError>() {
            match x {
                CellError::File(io) => io_code(io),
                CellError::Device { .. } => IO,
                CellError::NoCollision { .. }
                | CellError::NoTracker { .. }
                | CellError::Driver { .. }
                | CellError::Live { .. } => INPUT,
            }
        } else if c.downcast_ref::<DeviceError>().is_some() {
            IO
        } else if let Some(x) = c.downcast_ref::<IoError>() {
            io_code(x)
        } else if let Some(x) = c.downcast_ref::<std::io::Error>() {
            if os_failure(x.kind()) { IO } else { INPUT }
        } else {
            INPUT
        };
        code = worst(code, this);
    }
    code
}

/// A campaign's failure: a device or centring 3, Ctrl-C 130, its files as [`io_code`].
fn campaign_code(e: &CampaignError) -> u8 {
    match e {
        CampaignError::Device { .. } | CampaignError::Centering { .. } => IO,
        CampaignError::Io(io) => io_code(io),
        CampaignError::Stopped { .. } => STOPPED,
        // The address is in use or not this PC's: the system refused.
        CampaignError::LiveView { .. } => IO,
        // The folder is in use or holds another campaign; a bad plan or settings.
        CampaignError::Locked { .. }
        | CampaignError::AlreadyRecorded { .. }
        | CampaignError::NotACampaign { .. }
        | CampaignError::Mismatch { .. }
        | CampaignError::UnknownBall { .. }
        | CampaignError::TargetOutsideLimits { .. }
        | CampaignError::Settings(_) => INPUT,
    }
}

/// 3 for an OS-level failure to read or write, 1 for malformed content.
pub fn io_code(e: &IoError) -> u8 {
    match e {
        IoError::Read { cause, .. } | IoError::Write { cause, .. } if os_failure(cause.kind()) => {
            IO
        }
        _ => INPUT,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn precedence_is_io_then_bound_then_input() {
        assert_eq!(worst(OK, INPUT), INPUT);
        assert_eq!(worst(INPUT, BOUND), BOUND);
        assert_eq!(worst(BOUND, INPUT), BOUND);
        assert_eq!(worst(BOUND, IO), IO);
        assert_eq!(worst(IO, OK), IO);
        assert_eq!(worst(IO, STOPPED), STOPPED);
    }

    #[test]
    fn devices_and_setup_are_3_a_cell_without_what_it_needs_1() {
        let dev = DeviceError::Timeout {
            device: "10.0.0.1:7000".into(),
            timeout_ms: 1000,
        };
        assert_eq!(code(&anyhow::Error::new(dev.clone())), IO);
        let cell = CellError::Device {
            device: "robot controller".into(),
            source: dev,
        };
        assert_eq!(code(&anyhow::Error::new(cell)), IO);
        let no = CellError::NoCollision {
            path: "cell.toml".into(),
        };
        assert_eq!(code(&anyhow::Error::new(no)), INPUT);
    }

    #[test]
    fn a_stopped_campaign_is_130() {
        let e = anyhow::Error::new(CampaignError::Stopped { done: 2, total: 9 });
        assert_eq!(code(&e), 130);
    }

    #[test]
    fn content_that_is_not_text_is_input() {
        let e = anyhow::Error::new(IoError::Read {
            path: "robot.toml".into(),
            cause: std::io::Error::new(
                ErrorKind::InvalidData,
                "stream did not contain valid UTF-8",
            ),
        });
        assert_eq!(code(&e), INPUT);
    }

    #[test]
    fn os_failures_are_3_missing_files_and_bad_content_are_1() {
        let read = |kind| {
            anyhow::Error::new(IoError::Read {
                path: "x".into(),
                cause: std::io::Error::new(kind, "test"),
            })
        };
        assert_eq!(code(&read(ErrorKind::PermissionDenied)), IO);
        assert_eq!(code(&read(ErrorKind::NotFound)), INPUT);
        let csv = anyhow::Error::new(IoError::Csv {
            path: "m.csv".into(),
            line: 3,
            message: "bad".into(),
        });
        assert_eq!(code(&csv), INPUT);
        // Context around the error does not change its class.
        let wrapped = read(ErrorKind::Other).context("robot r1");
        assert_eq!(code(&wrapped), IO);
    }
}
