//! The ball artifact: datum-ball centres in the world frame, as a CMM measured them, and
//! the other places on the table the artifact is moved to during one campaign.
//!
//! A placement is the artifact moved rigidly to another set of the table's precision
//! holes (a turn about the vertical and a shift), its frame measured once through its
//! three nests. Ball `b` in placement `k` (1-based, in file order) is ball
//! `k ·` [`PLACEMENT_ID_STRIDE`] `+ b` everywhere a ball is named — plans, measurement
//! files, reports — so that every tool downstream sees one artifact with more balls.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::error::{CoreError, ModelKind, Result};
use crate::frame::{Frame, rot_z};
use crate::model::{MAX_LENGTH_MM, check_range};

/// Ball ids of placement `k` are `k * PLACEMENT_ID_STRIDE + id`; the home placement's
/// ids must be below it when the artifact has placements.
pub const PLACEMENT_ID_STRIDE: u32 = 1000;

/// Most placements one artifact file may list (each is a trip to the table by the
/// operator; more than this is a typo, not a plan).
pub const MAX_PLACEMENTS: usize = 16;

/// Another place of the artifact on the table: the artifact turned by `rz_deg` about
/// the world's vertical axis through the world origin, then shifted by `xyz_mm`. Its
/// frame is known from its nests (measured once, like the ball centres).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Placement {
    /// What the operator is told ("turned 60° left"), in messages and events.
    pub name: String,
    /// Shift after the turn, world frame, mm.
    pub xyz_mm: [f64; 3],
    /// Turn about the world z axis, degrees, within ±180.
    pub rz_deg: f64,
}

impl Placement {
    /// The placement as a frame: world point of the home artifact → where it now is.
    pub fn frame(&self) -> Frame {
        Frame::new(rot_z(self.rz_deg.to_radians()), Vector3::from(self.xyz_mm))
    }
}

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
    /// Centres of the three magnetic nests for 1.5-in SMRs that define the world frame
    /// (thesis Fig. 2.18), mm; the laser tracker is registered to the world through them.
    /// `None`: the file gives none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nests_xyz_mm: Option<[[f64; 3]; 3]>,
    /// The other places the artifact is moved to in a campaign (empty: it stays put).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub placements: Vec<Placement>,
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

    /// Check the balls: at least one, unique ids, centres within ±[`MAX_LENGTH_MM`], a
    /// positive diameter within it; nests (if any) that fix a frame.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: String, reason: String| {
            CoreError::model_invalid(ModelKind::Artifact, field, reason)
        };
        if !(self.ball_diameter_mm.is_finite()
            && self.ball_diameter_mm > 0.0
            && self.ball_diameter_mm <= MAX_LENGTH_MM)
        {
            return Err(bad(
                "artifact.ball_diameter_mm".into(),
                format!("{} is not a positive number", self.ball_diameter_mm),
            ));
        }
        if self.balls.is_empty() {
            return Err(bad("artifact.balls".into(), "no [[balls]] given".into()));
        }
        for (k, b) in self.balls.iter().enumerate() {
            check_range(
                ModelKind::Artifact,
                || format!("artifact.balls[{k}].xyz_mm"),
                &b.xyz_mm,
                MAX_LENGTH_MM,
                "mm",
            )?;
            if self.balls[..k].iter().any(|o| o.id == b.id) {
                return Err(bad(
                    format!("artifact.balls[{k}].id"),
                    format!("ball id {} is used twice", b.id),
                ));
            }
        }
        if let Some(n) = &self.nests_xyz_mm {
            crate::tracker::check_nests(ModelKind::Artifact, "artifact.nests_xyz_mm", n)?;
        }
        self.validate_placements()
    }

    /// Placements: at most [`MAX_PLACEMENTS`], named, finite, turns within ±180°, home
    /// ids below [`PLACEMENT_ID_STRIDE`], and nests to measure each placement's frame by.
    fn validate_placements(&self) -> Result<()> {
        let bad = |field: String, reason: String| {
            CoreError::model_invalid(ModelKind::Artifact, field, reason)
        };
        if self.placements.is_empty() {
            return Ok(());
        }
        if self.placements.len() > MAX_PLACEMENTS {
            return Err(bad(
                "artifact.placements".into(),
                format!(
                    "{} placements listed, at most {MAX_PLACEMENTS}",
                    self.placements.len()
                ),
            ));
        }
        if self.nests_xyz_mm.is_none() {
            return Err(bad(
                "artifact.placements".into(),
                "a placement's frame is measured through the artifact's nests, and \
                 nests_xyz_mm is not given"
                    .into(),
            ));
        }
        if let Some((k, b)) = self
            .balls
            .iter()
            .enumerate()
            .find(|(_, b)| b.id >= PLACEMENT_ID_STRIDE)
        {
            return Err(bad(
                format!("artifact.balls[{k}].id"),
                format!(
                    "ball id {} is not below {PLACEMENT_ID_STRIDE}, which an artifact with \
                     placements needs (ball b of placement k is k*{PLACEMENT_ID_STRIDE}+b)",
                    b.id
                ),
            ));
        }
        for (k, p) in self.placements.iter().enumerate() {
            let field = |f: &str| format!("artifact.placements[{k}].{f}");
            if p.name.trim().is_empty() {
                return Err(bad(field("name"), "is empty".into()));
            }
            if self.placements[..k].iter().any(|o| o.name == p.name) {
                return Err(bad(field("name"), format!("{:?} is used twice", p.name)));
            }
            check_range(
                ModelKind::Artifact,
                || field("xyz_mm"),
                &p.xyz_mm,
                MAX_LENGTH_MM,
                "mm",
            )?;
            check_range(
                ModelKind::Artifact,
                || field("rz_deg"),
                &[p.rz_deg],
                180.0,
                "°",
            )?;
        }
        Ok(())
    }

    /// How many places the artifact stands in during a campaign: 1 + its placements.
    pub fn placement_count(&self) -> usize {
        1 + self.placements.len()
    }

    /// The frame of placement `k` (0: home, the identity), or `None` past the last.
    pub fn placement_frame(&self, k: usize) -> Option<Frame> {
        match k {
            0 => Some(Frame::IDENTITY),
            _ => self.placements.get(k - 1).map(Placement::frame),
        }
    }

    /// The name of placement `k` for messages ("home" for 0).
    pub fn placement_name(&self, k: usize) -> &str {
        match k {
            0 => "home",
            _ => self.placements.get(k - 1).map_or("?", |p| p.name.as_str()),
        }
    }

    /// The placement a user names: `home` or `0`, a placement's name, or its number
    /// (1-based, in file order); anything else is refused with the names there are.
    pub fn placement_index(&self, name: &str) -> Result<usize> {
        let name = name.trim();
        if name == "home" {
            return Ok(0);
        }
        if let Some(k) = self.placements.iter().position(|p| p.name == name) {
            return Ok(k + 1);
        }
        match name.parse::<usize>() {
            Ok(k) if k < self.placement_count() => Ok(k),
            _ => {
                let names: Vec<String> = std::iter::once("home".to_string())
                    .chain(self.placements.iter().map(|p| format!("{:?}", p.name)))
                    .collect();
                Err(CoreError::InvalidOption {
                    name: "placement".into(),
                    reason: format!(
                        "{name:?} is not a placement of the artifact {:?} (its placements: {}, or their numbers 0..{})",
                        self.name,
                        names.join(", "),
                        self.placement_count() - 1
                    ),
                })
            }
        }
    }

    /// The placement ball `id` belongs to (0 for the home balls); its home id.
    pub fn placement_of(id: u32) -> (usize, u32) {
        (
            (id / PLACEMENT_ID_STRIDE) as usize,
            id % PLACEMENT_ID_STRIDE,
        )
    }

    /// Every ball of every placement, world frame: the home balls, then placement 1's
    /// (ids `1000 + id`), and so on. Without placements, exactly [`Artifact::balls`].
    pub fn placed_balls(&self) -> Vec<Ball> {
        let mut out = self.balls.clone();
        for (k, p) in self.placements.iter().enumerate() {
            let f = p.frame();
            let k = k as u32 + 1;
            out.extend(self.balls.iter().map(|b| Ball {
                id: k * PLACEMENT_ID_STRIDE + b.id,
                xyz_mm: f.transform_point(&Vector3::from(b.xyz_mm)).into(),
            }));
        }
        out
    }

    /// The centre of ball `id` (of any placement), mm, or `UnknownBall`.
    pub fn centre(&self, id: u32) -> Result<Vector3<f64>> {
        let (k, home) = if self.placements.is_empty() {
            (0, id)
        } else {
            Artifact::placement_of(id)
        };
        let frame = self
            .placement_frame(k)
            .ok_or(CoreError::UnknownBall { id })?;
        self.balls
            .iter()
            .find(|b| b.id == home)
            .map(|b| frame.transform_point(&Vector3::from(b.xyz_mm)))
            .ok_or(CoreError::UnknownBall { id })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BALLS: &str =
        "name = \"a\"\nball_diameter_mm = 25.4\n[[balls]]\nid = 1\nxyz_mm = [0, 0, 0]\n";

    #[test]
    fn nests_are_optional_round_trip_and_must_fix_a_frame() {
        let a = Artifact::from_toml_str(BALLS).unwrap();
        assert!(a.nests_xyz_mm.is_none());
        assert!(!a.to_toml_string().contains("nests"));
        let with = BALLS.replace(
            "[[balls]]",
            "nests_xyz_mm = [[0, 0, 0], [300, 0, 0], [0, 200, 0]]\n[[balls]]",
        );
        let a = Artifact::from_toml_str(&with).unwrap();
        assert_eq!(a.nests_xyz_mm.unwrap()[1], [300.0, 0.0, 0.0]);
        assert_eq!(Artifact::from_toml_str(&a.to_toml_string()).unwrap(), a);
        let line = BALLS.replace(
            "[[balls]]",
            "nests_xyz_mm = [[0, 0, 0], [300, 0, 0], [150, 0.1, 0]]\n[[balls]]",
        );
        let e = Artifact::from_toml_str(&line).unwrap_err().to_string();
        assert!(
            e.starts_with("artifact: `artifact.nests_xyz_mm`") && e.contains("collinear"),
            "{e}"
        );
        let two = BALLS.replace(
            "[[balls]]",
            "nests_xyz_mm = [[0, 0, 0], [300, 0, 0]]\n[[balls]]",
        );
        assert!(Artifact::from_toml_str(&two).is_err());
    }
}
