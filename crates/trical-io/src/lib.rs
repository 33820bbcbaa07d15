//! trical-io: everything that touches the world outside the maths.
//!
//! For now: reading model files with the path in every error, and writing files whole or
//! not at all. The cell drivers (Sylvac indicators, KUKAVARPROXY, the campaign runner and
//! the simulated cell) will live here too.
// Library code returns typed errors, never panics; long functions are split into steps.
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]
#![cfg_attr(not(test), warn(clippy::too_many_lines))]

pub mod calibration;
pub mod campaign;
pub mod campaign_identity;
pub mod campaign_lock;
pub mod cell;
pub mod centering;
pub mod csv_table;
pub mod devices;
pub mod files;
pub mod krl_file;
pub mod kvp;
pub mod measurements;
pub mod plan_file;
pub mod recorder;
pub mod report;
pub mod simcell;
pub mod simulated_cell;
pub mod sylvac;

pub use files::{IoError, read_artifact, read_robot, write_atomic};
