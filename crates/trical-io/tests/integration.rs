//! The io crate's integration tests (the simulated cell, parsers, protocols), in one test binary: one link and one
//! compile of the shared helpers instead of one per file (`autotests = false` in
//! Cargo.toml). Each file is a module; `cargo test -p trical-io <module>::` runs one.

mod common;

mod approach;
mod campaign;
mod campaign_safety;
mod cell_sockets;
mod cell_time;
mod cell_windows_ports;
mod centering_modes;
mod fuzz_parsers;
mod kvp;
mod kvp_slots;
mod measurement_props;
mod model_library;
mod payloads;
mod placements;
mod report_html;
mod roundtrip_props;
mod sylvac;
mod thesis;
mod urdf;
