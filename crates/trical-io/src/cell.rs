//! The cell file (`cell.toml`, `docs/formats.md`): which robot and indicators a campaign
//! talks to, how centring behaves, which artifact is on the table, and the cell's
//! collision model. Relative paths in it are relative to the cell file's folder.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use trical_core::collision::CollisionModel;

use crate::files::{IoError, read_text};

/// `[robot]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSection {
    /// `kukavarproxy` or `sim`.
    pub driver: String,
    /// Controller address (KUKAVARPROXY), `host:port`.
    #[serde(default)]
    pub address: String,
    /// The robot model file.
    pub model: PathBuf,
    /// `driver = "sim"` only: the true robot the simulated cell moves (default: `model`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub truth: Option<PathBuf>,
}

/// `[probe]`: the three indicators.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProbeSection {
    /// Serial ports of indicators 1, 2, 3 (`/dev/ttyUSB0`, `COM3`, …).
    pub ports: Vec<String>,
    /// Baud rate (Sylvac: 4800, 7E2).
    #[serde(default = "default_baud")]
    pub baud: u32,
    /// The TCP-frame coordinate each reading is, sign first (`+x`, `-z`, …).
    pub axes: Vec<String>,
    /// Reply timeout, ms.
    #[serde(default = "default_timeout")]
    pub timeout_ms: u64,
}

fn default_baud() -> u32 {
    4800
}
fn default_timeout() -> u64 {
    1000
}

/// `[centering]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CenteringSection {
    /// Stop when every |reading| is below this, µm.
    pub tolerance_um: f64,
    /// Largest relative move per step, mm.
    pub max_step_mm: f64,
    /// Give up after this many moves.
    pub max_iterations: usize,
}

/// `[artifact]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArtifactSection {
    /// The artifact file.
    pub file: PathBuf,
}

/// A whole cell file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cell {
    /// The robot.
    pub robot: RobotSection,
    /// The indicators.
    pub probe: ProbeSection,
    /// Centring.
    pub centering: CenteringSection,
    /// The artifact.
    pub artifact: ArtifactSection,
    /// The collision model.
    pub collision: CollisionModel,
}

impl Cell {
    /// Parse and validate a cell file; relative paths are resolved against its folder.
    pub fn read(path: &Path) -> Result<Cell, IoError> {
        let text = read_text(path)?;
        let invalid = |problem| IoError::Invalid {
            path: path.to_path_buf(),
            problem,
        };
        let mut cell: Cell = toml::from_str(&text).map_err(|e| {
            invalid(trical_core::CoreError::ModelSyntax {
                message: format!("cell: {}", e.to_string().trim_end()),
            })
        })?;
        cell.collision.validate().map_err(invalid)?;
        let bad = |field: &str, reason: String| {
            invalid(trical_core::CoreError::model_invalid(
                trical_core::error::ModelKind::Cell,
                field,
                reason,
            ))
        };
        if cell.probe.ports.len() != 3 || cell.probe.axes.len() != 3 {
            return Err(bad(
                "probe",
                "exactly three ports and three axes are required".into(),
            ));
        }
        for a in &cell.probe.axes {
            if !matches!(a.as_str(), "+x" | "-x" | "+y" | "-y" | "+z" | "-z") {
                return Err(bad(
                    "probe.axes",
                    format!("`{a}` is not one of +x -x +y -y +z -z"),
                ));
            }
        }
        let c = &cell.centering;
        if !(c.tolerance_um > 0.0 && c.max_step_mm > 0.0 && c.max_iterations > 0) {
            return Err(bad(
                "centering",
                "tolerance, step limit and iteration limit must be positive".into(),
            ));
        }
        let dir = path.parent().unwrap_or(Path::new("."));
        for p in [&mut cell.robot.model, &mut cell.artifact.file]
            .into_iter()
            .chain(cell.robot.truth.as_mut())
        {
            if p.is_relative() {
                *p = dir.join(&*p);
            }
        }
        if !matches!(cell.robot.driver.as_str(), "sim" | "kukavarproxy") {
            return Err(bad(
                "robot.driver",
                format!("`{}` is not `sim` or `kukavarproxy`", cell.robot.driver),
            ));
        }
        Ok(cell)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_thesis_cell_reads_and_resolves_its_paths() {
        let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/cells/thesis-cell.toml");
        let c = Cell::read(&p).unwrap();
        assert!(c.robot.model.exists(), "{}", c.robot.model.display());
        assert!(c.artifact.file.exists());
        assert_eq!(c.probe.baud, 4800);
        assert_eq!(c.collision.boxes.len(), 2);
        crate::read_robot(&c.robot.model).unwrap();
        crate::read_artifact(&c.artifact.file).unwrap();
    }

    #[test]
    fn bad_cells_are_refused_with_the_path() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("cell.toml");
        let good = std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/cells/thesis-cell.toml"),
        )
        .unwrap();
        std::fs::write(
            &p,
            good.replace(
                "axes = [\"+x\", \"+y\", \"+z\"]",
                "axes = [\"+x\", \"+y\", \"up\"]",
            ),
        )
        .unwrap();
        let e = Cell::read(&p).unwrap_err().to_string();
        assert!(e.contains("cell.toml") && e.contains("probe.axes"), "{e}");
        std::fs::write(
            &p,
            good.replace("clearance_mm = 5.0", "clearance_mm = -1.0"),
        )
        .unwrap();
        let e = Cell::read(&p).unwrap_err().to_string();
        assert!(e.contains("clearance_mm"), "{e}");
    }
}
