//! `trical model import|export|params`: robot models from and to URDF (`params`: see
//! `model_params`).
//!
//! The reading, conversion and writing live in `trical_io::urdf` (and the geometry in
//! core's `serial_chain`); this module parses the command line, calls them and prints.

use std::path::PathBuf;

use anyhow::Context;
use serde_json::json;
use trical_io::files::{read_robot, write_atomic};
use trical_io::urdf::{
    ImportOptions, compliance_left_out, harmonics_left_out, model_to_urdf, read_urdf,
};

/// `trical model …`.
#[derive(Debug, clap::Subcommand)]
pub enum ModelCmd {
    /// Import a URDF's six-axis chain as a model TOML (exact MDH + beta conversion).
    Import(ImportArgs),
    /// Export a model as URDF for ROS/MoveIt (geometry, limits, masses; not compliance).
    Export(ExportArgs),
    /// The identifiable parameters of a model, computed, with the reason for each drop.
    Params(crate::model_params::ParamsArgs),
}

/// Arguments of `trical model import`.
#[derive(Debug, clap::Args)]
pub struct ImportArgs {
    /// The robot description (URDF, plain XML; expand xacro first).
    #[arg(value_name = "ROBOT.urdf")]
    urdf: PathBuf,
    /// The model TOML to write.
    #[arg(long, value_name = "FILE")]
    out: PathBuf,
    /// The link the chain ends at (default: tool0, else the end of the longest chain).
    #[arg(long, value_name = "LINK")]
    tip: Option<String>,
    /// The link the chain starts at (default: the root link).
    #[arg(long, value_name = "LINK")]
    base: Option<String>,
    /// The model's name (default: the URDF's robot name).
    #[arg(long)]
    name: Option<String>,
}

/// Arguments of `trical model export`.
#[derive(Debug, clap::Args)]
pub struct ExportArgs {
    /// The model TOML.
    #[arg(value_name = "ROBOT.toml")]
    model: PathBuf,
    /// The URDF to write.
    #[arg(long, value_name = "FILE")]
    urdf: PathBuf,
}

/// Run `trical model …`.
pub fn run(c: &ModelCmd, json: bool) -> anyhow::Result<()> {
    match c {
        ModelCmd::Import(a) => import(a, json),
        ModelCmd::Export(a) => export(a, json),
        ModelCmd::Params(a) => crate::model_params::run(a, json),
    }
}

fn import(a: &ImportArgs, json: bool) -> anyhow::Result<()> {
    let opts = ImportOptions {
        base: a.base.clone(),
        tip: a.tip.clone(),
        name: a.name.clone(),
    };
    let imp = read_urdf(&a.urdf, &opts)?;
    let source = a.urdf.file_name().map_or_else(
        || a.urdf.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    write_atomic(&a.out, imp.to_toml_string(&source).as_bytes())?;
    for n in &imp.notes {
        log::warn!("{n}");
    }
    if json {
        return crate::output::json_line(&json!({
            "model": a.out.display().to_string(),
            "name": imp.model.name,
            "base": imp.base,
            "tip": imp.tip,
            "joints": imp.joints,
            "notes": imp.notes,
        }));
    }
    crate::output::text(&format!(
        "imported {} ({} -> {}, joints {}) into {}\n",
        imp.model.name,
        imp.base,
        imp.tip,
        imp.joints.join(", "),
        a.out.display()
    ))
}

fn export(a: &ExportArgs, json: bool) -> anyhow::Result<()> {
    let model = read_robot(&a.model)?;
    write_atomic(&a.urdf, model_to_urdf(&model).as_bytes())
        .with_context(|| format!("exporting {}", a.model.display()))?;
    let compliant = compliance_left_out(&model);
    if compliant {
        log::warn!(
            "the joint compliances have no URDF form: the URDF is the rigid geometry (its header says so)"
        );
    }
    let harmonic = harmonics_left_out(&model);
    if harmonic {
        log::warn!(
            "the joints' transmission errors have no URDF form: the URDF's FK is the model's without them (its header gives them)"
        );
    }
    if json {
        return crate::output::json_line(&json!({
            "urdf": a.urdf.display().to_string(),
            "name": model.name,
            "compliance_left_out": compliant,
            "harmonics_left_out": harmonic,
        }));
    }
    crate::output::text(&format!("wrote {} ({})\n", a.urdf.display(), model.name))
}
