//! The CLI's integration tests (the `trical` binary run as a user runs it), in one test binary: one link and one
//! compile of the shared helpers instead of one per file (`autotests = false` in
//! Cargo.toml). Each file is a module; `cargo test -p trical-cli <module>::` runs one.

mod common;

mod any_robot;
mod batch;
mod cli;
mod compensate;
mod data_export;
mod demo;
mod exit_codes;
mod identify;
mod json_output;
mod master;
mod measure;
mod placements;
mod plan;
mod plan_tracker;
mod snapshots;
mod static_binary;
mod validate;
