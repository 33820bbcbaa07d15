//! Joint-set CSV files (`q1..q6` columns, degrees): the input of `trical fk --joints`.
//! The reader is io's ([`trical_io::measurements::read_joints_csv`]); this module only
//! keeps the CLI's name for it.

use std::path::Path;

/// Read joint sets (degrees) from a CSV with a header naming `q1`..`q6` (other columns are
/// ignored). Errors give the file, the line and the column.
pub fn read(path: &Path) -> anyhow::Result<Vec<[f64; 6]>> {
    Ok(trical_io::measurements::read_joints_csv(path)?)
}
