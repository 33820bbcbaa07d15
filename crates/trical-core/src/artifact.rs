//! The ball artifact: datum-ball centres in the world frame, as a CMM measured them.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::error::{CoreError, Result};

/// One datum ball.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ball {
    /// The ball's id, as measurement files name it.
    pub id: u32,
    /// Centre in the world frame, mm.
    pub xyz_mm: [f64; 3],
}

/// An artifact file (`docs/formats.md`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Artifact {
    /// Human-readable name.
    pub name: String,
    /// Ball diameter, mm (25.4 for the thesis' 1-inch balls).
    pub ball_diameter_mm: f64,
    /// The balls.
    pub balls: Vec<Ball>,
}

impl Artifact {
    /// Parse and validate an artifact from TOML text.
    pub fn from_toml_str(text: &str) -> Result<Artifact> {
        let a: Artifact = toml::from_str(text).map_err(|e| CoreError::ModelSyntax {
            message: format!("artifact: {}", e.to_string().trim_end()),
        })?;
        a.validate()?;
        Ok(a)
    }

    /// Write the artifact as TOML.
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("# serialisation failed: {e}\n"))
    }

    /// Check the balls: at least one, unique ids, finite centres, positive diameter.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: String, reason: String| CoreError::ModelInvalid { field, reason };
        if !(self.ball_diameter_mm.is_finite() && self.ball_diameter_mm > 0.0) {
            return Err(bad(
                "artifact.ball_diameter_mm".into(),
                format!("{} is not a positive number", self.ball_diameter_mm),
            ));
        }
        if self.balls.is_empty() {
            return Err(bad("artifact.balls".into(), "no [[balls]] given".into()));
        }
        for (k, b) in self.balls.iter().enumerate() {
            if b.xyz_mm.iter().any(|v| !v.is_finite()) {
                return Err(bad(
                    format!("artifact.balls[{k}].xyz_mm"),
                    "not a finite number".into(),
                ));
            }
            if self.balls[..k].iter().any(|o| o.id == b.id) {
                return Err(bad(
                    format!("artifact.balls[{k}].id"),
                    format!("ball id {} is used twice", b.id),
                ));
            }
        }
        Ok(())
    }

    /// The centre of ball `id`, mm, or `UnknownBall`.
    pub fn centre(&self, id: u32) -> Result<Vector3<f64>> {
        self.balls
            .iter()
            .find(|b| b.id == id)
            .map(|b| Vector3::from(b.xyz_mm))
            .ok_or(CoreError::UnknownBall { id })
    }
}
