//! `trical model params`: the identifiable parameter set of a robot model, computed
//! (`trical_core::identifiable`), printed with the reason for every dropped parameter and
//! optionally written into the file's `[identify]` table.

use std::path::PathBuf;

use serde::Serialize;
use trical_core::identifiable::{
    DropReason, IdentifiableOptions, IdentifiableSet, MeasurementKind, identifiable_parameters,
};
use trical_core::{CoreError, ParamId};

/// The measurement kind on the command line.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum KindArg {
    /// TriCal ball measurements.
    Balls,
    /// Laser-tracker (or any 3-D) points.
    Points,
}

impl From<KindArg> for MeasurementKind {
    fn from(k: KindArg) -> Self {
        match k {
            KindArg::Balls => MeasurementKind::Balls,
            KindArg::Points => MeasurementKind::Points,
        }
    }
}

/// Arguments of `trical model params`.
#[derive(Debug, clap::Args)]
pub struct ParamsArgs {
    /// Robot model TOML (docs/formats.md).
    #[arg(value_name = "ROBOT.toml")]
    pub robot: PathBuf,
    /// What the calibration measures (both are position measurements today and give the
    /// same set).
    #[arg(long, value_enum, default_value = "balls")]
    pub kind: KindArg,
    /// Write the set into the file's `[identify] parameters` (the rest of the file kept).
    #[arg(long)]
    pub write: bool,
    /// Number of random poses inside the joint limits the Jacobian is built on.
    #[arg(long, default_value_t = 200, value_name = "N")]
    pub poses: usize,
    /// Seed of the random poses.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Relative tolerance of the dependency test, in (0, 1).
    #[arg(long, default_value_t = 1e-6, value_name = "TOL")]
    pub tolerance: f64,
    /// Parameters known from elsewhere, left out (comma-separated names, e.g. the tool
    /// frame measured on a CMM: `tool_x,tool_y,tool_z`).
    #[arg(long, value_name = "NAMES", value_delimiter = ',')]
    pub exclude: Vec<String>,
}

#[derive(Serialize)]
struct DependencyLine {
    name: &'static str,
    coefficient: f64,
}

#[derive(Serialize)]
struct DroppedLine {
    name: &'static str,
    /// `unseen`, `dependent`, `excluded` or `no_link_masses`.
    reason: &'static str,
    explanation: String,
    residual: f64,
    on: Vec<DependencyLine>,
}

#[derive(Serialize)]
struct Report {
    robot: String,
    kind: &'static str,
    poses: usize,
    count: usize,
    parameters: Vec<String>,
    dropped: Vec<DroppedLine>,
    singular_values: Vec<f64>,
    /// Absent when no parameter is kept.
    #[serde(skip_serializing_if = "Option::is_none")]
    condition_number: Option<f64>,
    written: bool,
}

fn report(args: &ParamsArgs, set: &IdentifiableSet, written: bool) -> Report {
    let dropped = set
        .dropped
        .iter()
        .map(|d| {
            let (reason, on) = match &d.reason {
                DropReason::Unseen => ("unseen", Vec::new()),
                DropReason::Excluded => ("excluded", Vec::new()),
                DropReason::NoLinkMasses => ("no_link_masses", Vec::new()),
                DropReason::Dependent { on } => (
                    "dependent",
                    on.iter()
                        .map(|x| DependencyLine {
                            name: x.param.name(),
                            coefficient: x.coefficient,
                        })
                        .collect(),
                ),
            };
            DroppedLine {
                name: d.param.name(),
                reason,
                explanation: d.explain(),
                residual: d.residual,
                on,
            }
        })
        .collect();
    Report {
        robot: args.robot.display().to_string(),
        kind: set.kind.name(),
        poses: set.poses,
        count: set.kept.len(),
        parameters: set.names(),
        dropped,
        singular_values: set.singular_values.clone(),
        condition_number: set
            .condition_number
            .is_finite()
            .then_some(set.condition_number),
        written,
    }
}

fn text(r: &Report) -> String {
    let mut s = format!(
        "{}: {} identifiable parameters for {} measurements ({} random poses):\n",
        r.robot, r.count, r.kind, r.poses
    );
    for chunk in r.parameters.chunks(8) {
        s.push_str("  ");
        s.push_str(&chunk.join(" "));
        s.push('\n');
    }
    if let Some(c) = r.condition_number {
        s.push_str(&format!(
            "condition number of the scaled Jacobian: {c:.1}\n"
        ));
    }
    s.push_str(&format!("dropped ({}):\n", r.dropped.len()));
    for d in &r.dropped {
        s.push_str(&format!("  {:<11} {}\n", d.name, d.explanation));
    }
    if r.written {
        s.push_str(&format!(
            "written to [identify] parameters of {}\n",
            r.robot
        ));
    }
    s
}

/// Run `trical model params`.
pub fn run(args: &ParamsArgs, json: bool) -> anyhow::Result<()> {
    let model = trical_io::read_robot(&args.robot)?;
    let exclude = args
        .exclude
        .iter()
        .map(|n| ParamId::parse(n.trim()))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| anyhow::anyhow!("--exclude: {e}"))?;
    let options = IdentifiableOptions {
        poses: args.poses,
        seed: args.seed,
        tolerance: args.tolerance,
        exclude,
    };
    let set = identifiable_parameters(&model, args.kind.into(), &options).map_err(|e| {
        let hint = match e {
            CoreError::InvalidOption { .. } | CoreError::TooFewMeasurements { .. } => {
                " (see --poses, --tolerance)"
            }
            _ => "",
        };
        anyhow::anyhow!("{}: {e}{hint}", args.robot.display())
    })?;
    if args.write {
        trical_io::model_file::write_identify(&args.robot, &set.names())?;
    }
    let r = report(args, &set, args.write);
    if json {
        crate::output::finite_json_line(&r)
    } else {
        crate::output::text(&text(&r))
    }
}
