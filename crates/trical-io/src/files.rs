//! Model files on disk.

use std::io::Write;
use std::path::{Path, PathBuf};

use thiserror::Error;
use trical_core::{CoreError, RobotModel};

/// A file that could not be read, parsed or written; always names the path.
#[derive(Debug, Error)]
pub enum IoError {
    /// Reading failed.
    #[error("{path}: cannot read: {cause}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why (kept out of the error chain: the message already says it).
        cause: std::io::Error,
    },
    /// Writing failed (nothing was replaced).
    #[error("{path}: cannot write: {cause}")]
    Write {
        /// The file.
        path: PathBuf,
        /// Why (kept out of the error chain: the message already says it).
        cause: std::io::Error,
    },
    /// A CSV row (or header) is malformed.
    #[error("{path}: line {line}: {message}")]
    Csv {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A value in one column of a CSV row is malformed or outside its range.
    #[error("{path}: line {line}: {message}")]
    CsvField {
        /// The file.
        path: PathBuf,
        /// 1-based line number (header and comments counted).
        line: usize,
        /// The column's header name, e.g. `q1`.
        field: String,
        /// What is wrong (names the column too).
        message: String,
    },
    /// A robot description (URDF) that cannot be read as a six-axis chain.
    #[error("{path}: {message}")]
    Urdf {
        /// The file.
        path: PathBuf,
        /// What is wrong, with the XML line where there is one.
        message: String,
    },
    /// The content is invalid.
    #[error("{path}: {problem}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What core said of it.
        problem: CoreError,
    },
}

/// Read a whole text file.
pub fn read_text(path: &Path) -> Result<String, IoError> {
    std::fs::read_to_string(path).map_err(|cause| IoError::Read {
        path: path.to_path_buf(),
        cause,
    })
}

/// Read and validate a robot model TOML.
pub fn read_robot(path: &Path) -> Result<RobotModel, IoError> {
    let text = read_text(path)?;
    RobotModel::from_toml_str(&text).map_err(|problem| IoError::Invalid {
        path: path.to_path_buf(),
        problem,
    })
}

/// Read and validate an artifact TOML.
pub fn read_artifact(path: &Path) -> Result<trical_core::Artifact, IoError> {
    let text = read_text(path)?;
    trical_core::Artifact::from_toml_str(&text).map_err(|problem| IoError::Invalid {
        path: path.to_path_buf(),
        problem,
    })
}

/// Read and validate a simulation error model TOML (`data/sim/*.toml`).
pub fn read_error_model(path: &Path) -> Result<trical_core::sim::error_model::ErrorModel, IoError> {
    let text = read_text(path)?;
    trical_core::sim::error_model::ErrorModel::from_toml_str(&text).map_err(|problem| {
        IoError::Invalid {
            path: path.to_path_buf(),
            problem,
        }
    })
}

/// Write a file whole or not at all: a temporary file in the same folder, flushed and
/// synced, then renamed over the target.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    let err = |cause| IoError::Write {
        path: path.to_path_buf(),
        cause,
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(err(e));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_replaces_whole_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("m.toml");
        write_atomic(&p, b"first").unwrap();
        write_atomic(&p, b"second").unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "second");
        // No temporary file is left behind.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn write_into_missing_folder_is_an_error_naming_the_path() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("missing").join("m.toml");
        let e = write_atomic(&p, b"x").unwrap_err().to_string();
        assert!(e.contains("missing"), "{e}");
    }

    #[test]
    fn unreadable_model_names_the_path() {
        let e = read_robot(Path::new("/nonexistent/robot.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("/nonexistent/robot.toml"), "{e}");
    }
}
