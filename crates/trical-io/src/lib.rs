//! trical-io: everything that touches the world outside the maths.
//!
//! For now: reading model files with the path in every error, and writing files whole or
//! not at all. The cell drivers (Sylvac indicators, KUKAVARPROXY, the campaign runner and
//! the simulated cell) will live here too.

pub mod calibration;
pub mod campaign;
pub mod cell;
pub mod centering;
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
