//! trical-io: everything that touches the world outside the maths.
//!
//! Files (model, artifact, cell, plan, measurement and KRL files, with the path and line
//! in every error; written whole or not at all), the cell's devices (KUKAVARPROXY and the
//! KRL contract, Sylvac indicators), one cell setup from `cell.toml` ([`cell::Cell::connect`]),
//! the calibration pipeline ([`calibration`]), the campaign runner with its recorder, and
//! the simulated cell ([`sim`]: one physics from `trical_core::sim::physics`, in process or
//! over the real protocols).
// Library code returns typed errors, never panics; long functions are split into steps.
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]
#![cfg_attr(not(test), warn(clippy::too_many_lines))]

pub mod calibration;
pub mod campaign;
pub mod campaign_identity;
pub mod campaign_lock;
pub mod cell;
pub mod cell_new;
pub mod cell_time;
pub mod centering;
pub mod csv_table;
pub mod devices;
pub mod files;
pub mod krl_file;
pub mod kvp;
pub mod live_view;
pub mod measurements;
pub mod model_file;
pub mod plan_file;
pub mod plan_prediction;
pub mod recorder;
pub mod report;
pub mod report_html;
pub mod sim;
pub mod sylvac;
pub mod thesis;
pub mod trace_scene;
pub mod urdf;

/// The in-process simulated cell at its old path (now [`sim::in_process`]).
pub use sim::in_process as simcell;
/// The simulated cell on the real protocols at its old path (now [`sim::loopback`]).
pub use sim::loopback as simulated_cell;

pub use files::{IoError, read_artifact, read_robot, write_atomic};
