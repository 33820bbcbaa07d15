//! `trical cell new`: propose a cell for a robot trical has never seen (the layout rules
//! are core's `cell_layout`, the files io's `cell_new`; this parses, calls and prints).

use std::path::PathBuf;

use serde_json::json;
use trical_core::cell_layout::LayoutOptions;
use trical_io::cell_new::new_cell;
use trical_io::files::{read_artifact, read_robot};

/// `trical cell …`.
#[derive(Debug, clap::Subcommand)]
pub enum CellCmd {
    /// Propose a cell: the robot placed facing the artifact, the TriCal probe on its
    /// flange, a collision model sized from its links; writes robot.toml, artifact.toml
    /// and cell.toml into OUT and reports the probe poses the planner finds per ball.
    New(NewArgs),
}

/// Arguments of `trical cell new`.
#[derive(Debug, clap::Args)]
pub struct NewArgs {
    /// The robot model, its tool frame the flange (as `trical model import` writes it).
    #[arg(long, value_name = "FILE")]
    robot: PathBuf,
    /// The artifact (ball centres).
    #[arg(long, value_name = "FILE")]
    artifact: PathBuf,
    /// The folder to write the cell into (created if needed).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// The artifact's centre from axis 1, as a fraction of the flange's horizontal reach.
    #[arg(long, default_value_t = LayoutOptions::default().reach_fraction, value_name = "F")]
    reach_fraction: f64,
    /// The probe's mass on the flange, kg.
    #[arg(long, default_value_t = LayoutOptions::default().payload_kg, value_name = "KG")]
    payload_kg: f64,
    /// The extension tube between flange and probe, mm (default: as long as makes the
    /// TCP's lever from the wrist centre the thesis KR6's in proportion to the reach, in
    /// 50 mm steps; 0 on an arm the KR6's size).
    #[arg(long, value_name = "MM")]
    extension_mm: Option<f64>,
    /// More placements of the artifact, turned about the robot's axis 1 (written into
    /// OUT/artifact.toml as `[[placements]]`; measured one per session).
    #[arg(long, default_value_t = 0, value_name = "N")]
    placements: usize,
    /// The largest turn of those placements, degrees.
    #[arg(long, default_value_t = 60.0, value_name = "DEG")]
    placement_span_deg: f64,
    /// Replace the files of an earlier cell in OUT.
    #[arg(long)]
    force: bool,
}

/// Run `trical cell …`.
pub fn run(c: &CellCmd, json: bool) -> anyhow::Result<()> {
    let CellCmd::New(a) = c;
    let robot = read_robot(&a.robot)?;
    let artifact = read_artifact(&a.artifact)?;
    let o = LayoutOptions {
        reach_fraction: a.reach_fraction,
        payload_kg: a.payload_kg,
        extension_mm: a.extension_mm,
        ..LayoutOptions::default()
    };
    let turns = Some((a.placements, a.placement_span_deg));
    let cell = new_cell(&robot, &artifact, &a.out, &o, turns, a.force)?;
    let short = cell.short_balls();
    if !short.is_empty() {
        log::warn!(
            "balls {short:?} have fewer than {} candidate probe poses: move the artifact (--reach-fraction) or simplify the collision model",
            cell.per_ball
        );
    }
    if json {
        let per_ball: Vec<_> = cell
            .candidates
            .iter()
            .map(|(id, n)| json!({"ball": id, "candidates": n}))
            .collect();
        return crate::output::json_line(&json!({
            "out": a.out.display().to_string(),
            "files": cell.files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>(),
            "reach_mm": cell.layout.reach_mm,
            "extension_mm": cell.layout.extension_mm,
            "base": cell.layout.model.base,
            "identify": cell.layout.model.identified_parameters().iter().map(|p| p.name()).collect::<Vec<_>>(),
            "candidates": per_ball,
            "per_ball": cell.per_ball,
        }));
    }
    let mut text = format!(
        "proposed a cell for {} (reach {:.0} mm) in {}:\n",
        cell.layout.model.name,
        cell.layout.reach_mm,
        a.out.display()
    );
    let b = &cell.layout.model.base;
    text += &format!(
        "  robot base in the artifact frame: [{:.1}, {:.1}, {:.1}] mm\n",
        b.xyz_mm[0], b.xyz_mm[1], b.xyz_mm[2]
    );
    if cell.layout.extension_mm > 0.0 {
        text += &format!(
            "  the probe on a {:.0} mm extension tube along the flange's axis\n",
            cell.layout.extension_mm
        );
    }
    for (id, n) in &cell.candidates {
        text += &format!("  ball {id}: {n} candidate probe poses\n");
    }
    text += &format!(
        "  {} parameters to identify; files: robot.toml artifact.toml cell.toml\n",
        cell.layout.model.identified_parameters().len()
    );
    crate::output::text(&text)
}
