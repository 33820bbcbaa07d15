//! One campaign per folder: `campaign.lock`, an exclusive lock on the campaign folder.
//!
//! Two runs appending to one `measurements.csv` interleave and duplicate poses, so the
//! campaign runner takes this lock before it reads or writes anything in the folder and
//! keeps it until it returns (the lock is released by `Drop`, also on an error or a
//! panic). The lock is an OS file lock (`flock`/`LockFileEx`, released by the OS when the
//! process dies) on a small JSON file naming the holder: its pid, host and start time, so a
//! refused run can say who holds the folder.
//!
//! A lock file left behind by a run that was killed (kill -9, power loss) is stale: the OS
//! lock is free, and if its pid is not alive on this host it is taken over, which the
//! caller records. (The OS lock is `flock` on unix; elsewhere the lock is the file and
//! its pid alone.) A free OS lock whose recorded pid is still alive (a file system without
//! working file locks), or whose host is another machine (its pid cannot be checked), is
//! not taken over: the user decides.

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// The lock file's name in a campaign folder.
pub const LOCK_FILE: &str = "campaign.lock";

/// Who holds (or held) a campaign folder: what `campaign.lock` says.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct LockHolder {
    /// Process id of the holder.
    pub pid: u32,
    /// Host name of the machine the holder runs on.
    pub host: String,
    /// When the holder took the lock, UTC, ISO 8601.
    pub started: String,
}

impl std::fmt::Display for LockHolder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "pid {} on {} since {}",
            self.pid, self.host, self.started
        )
    }
}

/// Why the lock could not be taken.
#[derive(Debug, Error)]
pub enum LockError {
    /// Another run holds the folder.
    #[error(
        "{}: another campaign is running in this folder ({holder}); wait for it to finish, or remove {} if that run is gone",
        dir.display(), dir.join(LOCK_FILE).display()
    )]
    Held {
        /// The campaign folder.
        dir: PathBuf,
        /// Who holds it.
        holder: LockHolder,
    },
    /// The lock file could not be created, read or written.
    #[error("{}: cannot take the campaign lock: {cause}", path.display())]
    Io {
        /// The lock file.
        path: PathBuf,
        /// The OS error.
        #[source]
        cause: std::io::Error,
    },
}

/// A held campaign lock; dropping it removes the lock file and releases the OS lock.
#[derive(Debug)]
pub struct CampaignLock {
    path: PathBuf,
    file: Option<File>,
    taken_over: Option<LockHolder>,
}

impl CampaignLock {
    /// Take the lock of campaign folder `dir` (which must exist). Fails with
    /// [`LockError::Held`] naming the holder if another run has it.
    pub fn acquire(dir: &Path) -> Result<CampaignLock, LockError> {
        let path = dir.join(LOCK_FILE);
        let ioerr = |cause| LockError::Io {
            path: path.clone(),
            cause,
        };
        // A holder may remove the file between our open and our lock: retry on a new file.
        for _ in 0..8 {
            let mut file = OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(&path)
                .map_err(ioerr)?;
            if !os_lock(&file).map_err(ioerr)? {
                return Err(LockError::Held {
                    dir: dir.to_path_buf(),
                    holder: read_holder(&mut file).unwrap_or_else(unknown_holder),
                });
            }
            if !same_file(&file, &path) {
                continue;
            }
            let previous = read_holder(&mut file);
            // With an OS lock held, a record of our own pid is a lock this process leaked.
            if let Some(h) = &previous
                && (h.pid != std::process::id() || !cfg!(unix))
                && (h.host != host_name() || pid_alive(h.pid))
            {
                return Err(LockError::Held {
                    dir: dir.to_path_buf(),
                    holder: h.clone(),
                });
            }
            let me = LockHolder {
                pid: std::process::id(),
                host: host_name(),
                started: utc_now(),
            };
            let json = serde_json::to_string(&me).map_err(|e| ioerr(std::io::Error::other(e)))?;
            file.set_len(0).map_err(ioerr)?;
            file.seek(SeekFrom::Start(0)).map_err(ioerr)?;
            file.write_all(json.as_bytes()).map_err(ioerr)?;
            file.sync_data().map_err(ioerr)?;
            return Ok(CampaignLock {
                path,
                file: Some(file),
                taken_over: previous,
            });
        }
        Err(ioerr(std::io::Error::other(
            "the lock file keeps being replaced by another run",
        )))
    }

    /// The holder of a stale lock this lock replaced (a run that died without releasing).
    pub fn taken_over(&self) -> Option<&LockHolder> {
        self.taken_over.as_ref()
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for CampaignLock {
    fn drop(&mut self) {
        // Remove while still holding the OS lock, so no other run sees our record free.
        let _ = std::fs::remove_file(&self.path);
        // Closing the file releases the OS lock.
        self.file.take();
    }
}

/// Take the OS lock on `file` without waiting: whether it was free.
#[cfg(unix)]
fn os_lock(file: &File) -> std::io::Result<bool> {
    use rustix::fs::{FlockOperation, flock};
    match flock(file, FlockOperation::NonBlockingLockExclusive) {
        Ok(()) => Ok(true),
        Err(e) if e == rustix::io::Errno::WOULDBLOCK => Ok(false),
        Err(e) => Err(e.into()),
    }
}

/// No OS lock here: the file and its pid are the lock.
#[cfg(not(unix))]
fn os_lock(_file: &File) -> std::io::Result<bool> {
    Ok(true)
}

fn unknown_holder() -> LockHolder {
    LockHolder {
        pid: 0,
        host: "an unknown host".into(),
        started: "an unknown time".into(),
    }
}

/// The holder recorded in the file, if it holds one.
fn read_holder(file: &mut File) -> Option<LockHolder> {
    let mut text = String::new();
    file.seek(SeekFrom::Start(0)).ok()?;
    file.read_to_string(&mut text).ok()?;
    serde_json::from_str(text.trim()).ok()
}

/// Whether the open file is still the one at `path` (a releasing holder removes it).
#[cfg(unix)]
fn same_file(file: &File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), std::fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

/// Whether the open file is still the one at `path` (a releasing holder removes it).
#[cfg(not(unix))]
fn same_file(_file: &File, path: &Path) -> bool {
    path.exists()
}

/// This machine's name, as the lock file records it.
pub fn host_name() -> String {
    ["/proc/sys/kernel/hostname", "/etc/hostname"]
        .iter()
        .filter_map(|p| std::fs::read_to_string(p).ok())
        .map(|s| s.trim().to_string())
        .chain(
            ["HOSTNAME", "COMPUTERNAME"]
                .iter()
                .filter_map(|v| std::env::var(v).ok()),
        )
        .find(|s| !s.is_empty())
        .unwrap_or_else(|| "localhost".into())
}

/// Whether process `pid` is alive on this machine. Where that cannot be told, it is
/// assumed alive: a lock is never taken from a run that might still be measuring.
pub fn pid_alive(pid: u32) -> bool {
    if pid == 0 {
        return true;
    }
    let proc_root = Path::new("/proc");
    if proc_root.join("self").exists() {
        // A zombie (exited, not yet reaped) is not alive: it cannot be measuring.
        return match std::fs::read_to_string(proc_root.join(pid.to_string()).join("stat")) {
            Ok(stat) => !stat
                .rsplit_once(')')
                .is_some_and(|(_, rest)| rest.trim_start().starts_with('Z')),
            Err(_) => false,
        };
    }
    if cfg!(unix) {
        return std::process::Command::new("kill")
            .args(["-0", &pid.to_string()])
            .stderr(std::process::Stdio::null())
            .status()
            .map_or(true, |s| s.success());
    }
    true
}

/// Now, UTC, ISO 8601 to the second.
pub fn utc_now() -> String {
    let secs = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let (days, rem) = (secs / 86_400, secs % 86_400);
    let (y, m, d) = civil_from_days(days as i64);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem / 60 % 60,
        rem % 60
    )
}

/// The proleptic Gregorian date of a day count since 1970-01-01 (H. Hinnant's algorithm).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let y = yoe + era * 400 + i64::from(m <= 2);
    (y, m, d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dates_match_known_days() {
        // 1970-01-01 is day 0; 2000-03-01 is day 11017; 2024-02-29 is day 19782.
        assert_eq!(civil_from_days(0), (1970, 1, 1));
        assert_eq!(civil_from_days(11_017), (2000, 3, 1));
        assert_eq!(civil_from_days(19_782), (2024, 2, 29));
    }

    #[test]
    fn a_second_lock_is_refused_naming_the_holder_and_released_on_drop() {
        let dir = tempfile::tempdir().unwrap();
        let a = CampaignLock::acquire(dir.path()).unwrap();
        assert!(a.taken_over().is_none());
        let e = CampaignLock::acquire(dir.path()).unwrap_err();
        let LockError::Held { holder, .. } = &e else {
            panic!("{e}")
        };
        assert_eq!(holder.pid, std::process::id());
        assert!(
            e.to_string()
                .contains(&format!("pid {}", std::process::id()))
        );
        drop(a);
        assert!(!dir.path().join(LOCK_FILE).exists());
        CampaignLock::acquire(dir.path()).unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn a_lock_of_a_dead_process_is_taken_over_and_a_live_one_is_not() {
        let dir = tempfile::tempdir().unwrap();
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let dead = child.id();
        child.wait().unwrap();
        assert!(!pid_alive(dead));
        let stale = LockHolder {
            pid: dead,
            host: host_name(),
            started: "2026-01-01T00:00:00Z".into(),
        };
        let p = dir.path().join(LOCK_FILE);
        std::fs::write(&p, serde_json::to_string(&stale).unwrap()).unwrap();
        let l = CampaignLock::acquire(dir.path()).unwrap();
        assert_eq!(l.taken_over(), Some(&stale));
        drop(l);
        // A live pid (this test's parent) without an OS lock: not taken over.
        let live = LockHolder {
            pid: std::os::unix::process::parent_id(),
            ..stale
        };
        std::fs::write(&p, serde_json::to_string(&live).unwrap()).unwrap();
        let e = CampaignLock::acquire(dir.path()).unwrap_err();
        assert!(matches!(e, LockError::Held { holder, .. } if holder == live));
        assert!(p.exists(), "a refused run leaves the holder's file alone");
    }
}
