//! Exit statuses: which failure gets which code (README "Output, logs and exit codes").
//!
//! CI scripts branch on the status, so the rule is one function, applied once in `main`:
//! 3 when the machine failed us (a device, or the OS refusing to read or write a file
//! that exists), 2 when a robot's calibration is not good enough (`--fail-above`), 1 for
//! everything the user can fix in the input or the command line, 0 otherwise.

use std::io::ErrorKind;

use trical_io::IoError;
use trical_io::campaign::CampaignError;

/// Success.
pub const OK: u8 = 0;
/// Usage or input error: a bad flag, a missing or malformed file, data that do not
/// determine the parameters.
pub const INPUT: u8 = 1;
/// A robot is above the `--fail-above` bound.
pub const BOUND: u8 = 2;
/// A device failed, or the OS failed to read or write a file.
pub const IO: u8 = 3;
/// Stopped by the user (Ctrl-C, SIGINT): 128 + 2, as shells report it.
pub const INTERRUPTED: u8 = 130;

/// The severity order of the codes when several failures meet (a batch): the user's
/// Ctrl-C (130) over I/O (3) over bound (2) over input (1) over ok (0). A failed bound is a verdict on a real robot
/// that somebody must act on, so a broken folder elsewhere must not hide it; an I/O
/// failure says the verdicts themselves may be incomplete, so it wins over both.
pub fn worst(a: u8, b: u8) -> u8 {
    let rank = |c: u8| match c {
        INTERRUPTED => 4,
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

/// Whether an OS error is about the machine (3) rather than about the path the user gave
/// (1): a file that does not exist, or an output that would overwrite a recorded
/// campaign, is fixed by changing the command line.
fn os_failure(kind: ErrorKind) -> bool {
    !matches!(kind, ErrorKind::NotFound | ErrorKind::AlreadyExists)
}

/// The exit status of a failed command.
pub fn code(e: &anyhow::Error) -> u8 {
    let mut code = INPUT;
    for c in e.chain() {
        let this = if let Some(x) = c.downcast_ref::<Coded>() {
            x.code
        } else if c.downcast_ref::<crate::DeviceFailure>().is_some() {
            IO
        } else if let Some(x) = c.downcast_ref::<CampaignError>() {
            match x {
                CampaignError::Device { .. } | CampaignError::Centering { .. } => IO,
                CampaignError::Io(io) => io_code(io),
                CampaignError::Stopped { .. } => INTERRUPTED,
                // The folder is in use or holds another campaign; bad plan or settings.
                _ => INPUT,
            }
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
