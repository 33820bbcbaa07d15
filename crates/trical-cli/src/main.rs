//! `trical`: TriCal robot calibration from the command line.
//!
//! Exit codes (README "Output, logs and exit codes"; the rule is `exit::code`), with a
//! message on stderr (`trical: error: …`) for every non-zero one:
//!
//! | code | meaning |
//! |---|---|
//! | 0 | ok |
//! | 1 | usage or input error: bad flags (clap's usage errors too), a file that does not exist, malformed content, data that do not determine the parameters |
//! | 2 | a robot failed the `--fail-above` bound (`trical identify`); targets that cannot be compensated (outside the joint limits, unreachable: `trical compensate`) |
//! | 3 | a device failed, or the OS failed to read or write a file (permission, a folder where a file should be or the reverse, disk full, I/O error) |
//! | 130 | stopped by Ctrl-C (a campaign stops after the current motion, its files closed) |
//!
//! When several apply (a batch), the worst wins: 3 over 2 over 1. Device and setup
//! failures arrive as io's typed errors (`DeviceError`, `CellError`, `CampaignError`).
//!
//! stdout carries only the result (text, or JSON with `--json`); logs and progress go to
//! stderr (`-v`, `-vv`, `-q`, `RUST_LOG`).
// Library code returns typed errors, never panics; long functions are split into steps.
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]
#![cfg_attr(not(test), warn(clippy::too_many_lines))]

mod batch;
mod cell_cmd;
mod compensate;
mod data;
mod demo;
mod demo_thesis;
mod exit;
mod fk;
mod identify;
mod ik;
mod joints_csv;
mod logging;
mod master;
mod measure;
mod model;
mod model_params;
mod output;
mod plan;
mod plan_tracker;
mod prediction;
mod progress;
mod sim_serve;
mod simulate;
mod validate;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// `0.1.0 (commit 1a2b3c4)`: the git commit from `build.rs` (`-dirty`: the tree had
/// changes; `unknown`: built without git; `TRICAL_GIT_COMMIT` overrides).
const VERSION: &str = concat!(
    env!("CARGO_PKG_VERSION"),
    " (commit ",
    env!("TRICAL_BUILD_COMMIT"),
    ")"
);

/// `--version`: also the target and whether the C runtime is linked in statically.
const LONG_VERSION: &str = concat!(
    env!("CARGO_PKG_VERSION"),
    " (commit ",
    env!("TRICAL_BUILD_COMMIT"),
    ")\ntarget: ",
    env!("TRICAL_BUILD_TARGET"),
    "\nlinkage: ",
    env!("TRICAL_BUILD_LINKAGE"),
);

/// TriCal robot calibration: kinematics, identification and cell control for six-axis robots.
#[derive(Debug, Parser)]
#[command(name = "trical", version = VERSION, long_version = LONG_VERSION, about, long_about = None)]
struct Cli {
    /// Machine-readable JSON on stdout instead of text (shapes in docs/formats.md).
    #[arg(long, global = true, help_heading = "Output")]
    json: bool,
    /// More log messages on stderr: -v debug, -vv trace (RUST_LOG overrides).
    #[arg(short, long, action = clap::ArgAction::Count, global = true, help_heading = "Output")]
    verbose: u8,
    /// Errors only on stderr: no progress messages or bars (RUST_LOG overrides).
    #[arg(
        short,
        long,
        global = true,
        conflicts_with = "verbose",
        help_heading = "Output"
    )]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The whole calibration on the simulated cell: plan, measure, identify, validate.
    Demo(Box<demo::DemoArgs>),
    /// Forward kinematics: world → TCP pose (mm) with compliance, and holding torques (N·m).
    Fk(fk::FkArgs),
    /// Inverse kinematics: every joint solution (degrees) of a TCP pose inside the limits.
    Ik(ik::IkArgs),
    /// Compensation: desired targets (CSV or KRL) → fake targets for the nominal controller.
    Compensate(Box<compensate::CompensateArgs>),
    /// Identify the model's parameters from ball and/or point measurements.
    Identify(Box<identify::IdentifyArgs>),
    /// Master the indicators: preset all three with the master ball seated, read back.
    Master(master::MasterArgs),
    /// Run a plan against the cell (approach, probe, centre, record, retract).
    Measure(Box<measure::MeasureArgs>),
    /// A cell for a new robot: placement, probe, collision model.
    #[command(subcommand)]
    Cell(cell_cmd::CellCmd),
    /// Robot models: from and to URDF, their identifiable parameters.
    #[command(subcommand)]
    Model(model::ModelCmd),
    /// Plan the probe poses (pool, collision checks, DETMAX on O1, travel order), or the
    /// laser tracker's validation and calibration poses.
    Plan(Box<plan_tracker::PlanCmd>),
    /// The embedded data files (models, artifact, cell, KRL program): list or export.
    #[command(subcommand)]
    Data(data::DataCmd),
    /// Simulate a true robot and measurements on it.
    #[command(subcommand)]
    Simulate(simulate::SimulateCmd),
    /// Simulated cell on real protocols (virtual controller and indicators).
    #[command(subcommand)]
    Sim(sim_serve::SimCmd),
    /// Validate models on independent point measurements: position errors, ISO 9283.
    Validate(Box<validate::ValidateArgs>),
}

/// Common option: the robot model file.
#[derive(Debug, clap::Args)]
struct RobotArg {
    /// Robot model TOML (docs/formats.md).
    #[arg(long, value_name = "FILE")]
    robot: PathBuf,
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 1 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    logging::init(cli.verbose, cli.quiet);
    let json = cli.json;
    let result = match cli.command {
        Command::Data(c) => data::run(&c, json),
        Command::Demo(a) => demo::run(&a, json),
        Command::Fk(a) => fk::run(&a, json),
        Command::Ik(a) => ik::run(&a, json),
        Command::Compensate(a) => compensate::run(&a, json),
        Command::Identify(a) => identify::run(&a, json),
        Command::Master(a) => master::run(&a, json),
        Command::Measure(a) => measure::run(&a, json),
        Command::Model(c) => model::run(&c, json),
        Command::Cell(c) => cell_cmd::run(&c, json),
        Command::Plan(a) => plan_tracker::run(&a, json),
        Command::Simulate(c) => simulate::run(&c, json),
        Command::Sim(c) => sim_serve::run(&c, json),
        Command::Validate(a) => validate::run(&a, json),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e)
            if e.chain().any(|c| {
                c.downcast_ref::<std::io::Error>()
                    .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
            }) =>
        {
            // The reader of our output went away (`trical … | head`): not an error.
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("trical: error: {e:#}");
            ExitCode::from(exit::code(&e))
        }
    }
}

/// Parse `v1,v2,...` into exactly `N` finite numbers, naming the flag in errors.
pub(crate) fn parse_list<const N: usize>(flag: &str, text: &str) -> anyhow::Result<[f64; N]> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != N {
        anyhow::bail!(
            "{flag}: expected {N} comma-separated numbers, got {} in `{text}`",
            parts.len()
        );
    }
    let mut out = [0.0; N];
    for (i, p) in parts.iter().enumerate() {
        let v: f64 = p
            .parse()
            .map_err(|_| anyhow::anyhow!("{flag}: value {} `{p}` is not a number", i + 1))?;
        if !v.is_finite() {
            anyhow::bail!("{flag}: value {} `{p}` is not finite", i + 1);
        }
        out[i] = v;
    }
    Ok(out)
}
