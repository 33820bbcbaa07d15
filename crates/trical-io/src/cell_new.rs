//! `trical cell new`: a cell folder for a robot trical has never seen — the robot model
//! placed and fitted with the TriCal probe, the artifact, and a cell file with the
//! proposed collision model — with a check that the planner finds probe poses at every
//! ball. The layout rules are core's [`trical_core::cell_layout`]; this writes them.

use std::path::{Path, PathBuf};

use trical_core::cell_layout::{CellLayout, LayoutOptions, propose_cell};
use trical_core::plan::{PlanOptions, generate_pool};
use trical_core::{Artifact, CoreError, RobotModel};

use crate::cell::{ArtifactSection, Cell, CenteringSection, ProbeSection, RobotSection};
use crate::files::{IoError, write_atomic};

/// The files of a new cell, in its folder.
pub const FILES: [&str; 3] = ["robot.toml", "artifact.toml", "cell.toml"];

/// What [`new_cell`] wrote and found.
#[derive(Debug, Clone)]
pub struct NewCell {
    /// The proposed layout.
    pub layout: CellLayout,
    /// Candidate probe poses the planner's pool finds at each ball (ball id, count), with
    /// the planner's default options.
    pub candidates: Vec<(u32, usize)>,
    /// The poses per ball a default plan takes: a ball with fewer candidates cannot be
    /// planned as the cell stands.
    pub per_ball: usize,
    /// The files written.
    pub files: Vec<PathBuf>,
}

impl NewCell {
    /// The balls with fewer candidate probe poses than a default plan takes: the cell
    /// cannot be planned as it stands until the artifact moves or the shapes shrink.
    pub fn short_balls(&self) -> Vec<u32> {
        self.candidates
            .iter()
            .filter(|(_, n)| *n < self.per_ball)
            .map(|(id, _)| *id)
            .collect()
    }
}

/// Why a cell could not be proposed or written.
#[derive(Debug, thiserror::Error)]
pub enum NewCellError {
    /// The inputs or the layout are invalid.
    #[error(transparent)]
    Core(#[from] CoreError),
    /// A file could not be written.
    #[error(transparent)]
    Io(#[from] IoError),
    /// Files of an earlier cell are in the folder (nothing was written).
    #[error(
        "{}: already has {} (nothing written; remove them or choose another folder)",
        .dir.display(),
        .files.join(", ")
    )]
    Exists {
        /// The folder.
        dir: PathBuf,
        /// The files that exist.
        files: Vec<String>,
    },
}

/// Propose a cell for `robot` (tool frame = its flange) around `artifact` and write it
/// into `dir` (created if needed; `replace`: overwrite an earlier cell's files, which
/// are otherwise left untouched with an error). `turns`: (count, largest turn in
/// degrees) of more placements of the artifact turned about the placed robot's axis 1
/// ([`trical_core::cell_layout::turned_placements`]), written into the artifact file.
pub fn new_cell(
    robot: &RobotModel,
    artifact: &Artifact,
    dir: &Path,
    o: &LayoutOptions,
    turns: Option<(usize, f64)>,
    replace: bool,
) -> Result<NewCell, NewCellError> {
    let layout = propose_cell(robot, artifact, o)?;
    let artifact = &match turns {
        Some((n, span)) => trical_core::cell_layout::with_turned_placements(
            artifact,
            &layout.model.base.frame(),
            n,
            span,
        )?,
        None => artifact.clone(),
    };
    let existing: Vec<String> = FILES
        .iter()
        .filter(|f| dir.join(f).exists())
        .map(|f| f.to_string())
        .collect();
    if !existing.is_empty() && !replace {
        return Err(NewCellError::Exists {
            dir: dir.to_path_buf(),
            files: existing,
        });
    }
    let plan = PlanOptions::default();
    let (pool, _) = generate_pool(
        &layout.model,
        artifact,
        &layout.collision,
        &plan,
        &mut |_, _| {},
    )?;
    let candidates = artifact
        .placed_balls()
        .iter()
        .enumerate()
        .map(|(i, b)| (b.id, pool.iter().filter(|c| c.ball_index == i).count()))
        .collect();
    std::fs::create_dir_all(dir).map_err(|cause| IoError::Write {
        path: dir.to_path_buf(),
        cause,
    })?;
    let texts = [
        robot_text(&layout),
        artifact.to_toml_string(),
        cell_text(&layout)?,
    ];
    let mut files = Vec::new();
    for (f, t) in FILES.iter().zip(texts) {
        let p = dir.join(f);
        write_atomic(&p, t.as_bytes())?;
        files.push(p);
    }
    Ok(NewCell {
        layout,
        candidates,
        per_ball: plan.per_ball,
        files,
    })
}

fn robot_text(l: &CellLayout) -> String {
    format!(
        "# {}, placed in a cell proposed by `trical cell new` (docs/formats.md):\n\
         # base = the robot's mounting frame in the artifact (world) frame, an ESTIMATE until\n\
         # calibrated; tool = the TriCal probe's TCP on the flange; payload = the probe.\n\
         # [identify] computed for this tool. Reach (flange, horizontal): {:.0} mm.\n{}",
        l.model.name,
        l.reach_mm,
        l.model.to_toml_string()
    )
}

fn cell_text(l: &CellLayout) -> Result<String, CoreError> {
    let cell = Cell {
        robot: RobotSection {
            driver: "sim".into(),
            address: "127.0.0.1:7000".into(),
            model: "robot.toml".into(),
            truth: None,
            readback_tolerance_deg: None,
        },
        probe: ProbeSection {
            ports: ["/dev/ttyUSB0", "/dev/ttyUSB1", "/dev/ttyUSB2"]
                .map(String::from)
                .to_vec(),
            ..ProbeSection::default()
        },
        centering: CenteringSection {
            tolerance_um: 3.0,
            max_step_mm: 1.0,
            max_iterations: 20,
            contact_moves: crate::centering::DEFAULT_CONTACT_MOVES,
            correct_approach_mm: trical_core::approach::DEFAULT_MAX_CORRECTION_MM,
        },
        artifact: ArtifactSection {
            file: "artifact.toml".into(),
        },
        collision: Some(l.collision.clone()),
        tracker: None,
        live: None,
        file: PathBuf::new(),
    };
    let body = toml::to_string(&cell).map_err(|e| CoreError::ModelSyntax {
        message: format!("cell: {e}"),
    })?;
    Ok(format!(
        "# A TriCal cell proposed by `trical cell new` for {}: the robot on the artifact's\n\
         # table, facing it; a collision model sized from the robot's link lengths (capsules\n\
         # along the links, the probe of the thesis cell, a stem under each ball). Check every\n\
         # shape against the real cell before moving the robot: add riser blocks as\n\
         # [[collision.boxes]], set driver = \"kukavarproxy\" and the address for a real\n\
         # controller, the indicators' ports, and a [tracker] for validation.\n\n{body}",
        l.model.name
    ))
}
