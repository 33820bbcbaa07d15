//! `trical`: TriCal robot calibration from the command line.
//!
//! Exit codes: 0 ok, 1 usage or input error, 3 a device or I/O failure during a campaign
//! (a clear message on stderr in every case).

mod compensate;
mod demo;
mod fk;
mod identify;
mod ik;
mod joints_csv;
mod master;
mod measure;
mod plan;
mod progress;
mod report_html;
mod sim_serve;
mod simulate;
mod validate;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// TriCal robot calibration: kinematics, identification and cell control for six-axis robots.
#[derive(Debug, Parser)]
#[command(name = "trical", version, about, long_about = None)]
struct Cli {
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
    /// Plan the probe poses: pool, collision checks, DETMAX on O1, travel order.
    Plan(Box<plan::PlanArgs>),
    /// Simulate a true robot and measurements on it.
    #[command(subcommand)]
    Simulate(simulate::SimulateCmd),
    /// Simulated cell on real protocols (virtual controller and indicators).
    #[command(subcommand)]
    Sim(sim_serve::SimCmd),
    /// Validate models on independent point measurements: position errors, ISO 9283.
    Validate(Box<validate::ValidateArgs>),
}

/// A device could not be reached or set up (exit status 3).
#[derive(Debug)]
pub(crate) struct DeviceFailure(pub String);

impl std::fmt::Display for DeviceFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for DeviceFailure {}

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
    let result = match cli.command {
        Command::Demo(a) => demo::run(&a),
        Command::Fk(a) => fk::run(&a),
        Command::Ik(a) => ik::run(&a),
        Command::Compensate(a) => compensate::run(&a),
        Command::Identify(a) => identify::run(&a),
        Command::Master(a) => master::run(&a),
        Command::Measure(a) => measure::run(&a),
        Command::Plan(a) => plan::run(&a),
        Command::Simulate(c) => simulate::run(&c),
        Command::Sim(c) => sim_serve::run(&c),
        Command::Validate(a) => validate::run(&a),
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
            // Exit status 3 for a device or I/O failure during a campaign, 1 otherwise.
            let device = e.downcast_ref::<DeviceFailure>().is_some()
                || e.downcast_ref::<trical_io::campaign::CampaignError>()
                    .is_some_and(|c| {
                        !matches!(c, trical_io::campaign::CampaignError::Stopped { .. })
                    });
            ExitCode::from(if device { 3 } else { 1 })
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
