//! The core's integration tests, in one test binary: one link and one
//! compile of the shared helpers instead of one per file (`autotests = false` in
//! Cargo.toml). Each file is a module; `cargo test -p trical-core <module>::` runs one.

mod common;

mod accuracy;
mod base_tilt_axis1;
mod compensate;
mod fk;
mod frames;
mod fuzz_models;
mod gravity;
mod harmonics;
mod identifiable;
mod identify;
mod ik;
mod ik_families;
mod ik_ur;
mod jacobian;
mod joint_noise;
mod model_files;
mod placements;
mod plan;
mod plan_tracker;
mod predict;
mod prior;
mod robust;
mod roundtrip_props;
mod serial_chain;
mod term_selection;
mod validate;
