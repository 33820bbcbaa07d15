//! The laser tracker of a validation (thesis §4.1, §5.2, Fig. 4.3): where its head stands,
//! which way the SMR in TriCal's socket opens, how far off its axis the SMR still returns
//! the beam, and whether the beam from the SMR to the head passes clear of the robot.
//!
//! The SMR (a 1.5-in spherically mounted retroreflector) sits in the trihedral socket of
//! TriCal with its centre on the TCP (thesis §2.2, §5.2). Its opening is a fixed direction
//! in the TCP frame (`smr_direction_tool`); the tracker sees it while the angle between
//! that direction in the world and the line TCP → tracker head is within the acceptance
//! half-angle (about ±30° for a common SMR). The beam leaves the SMR's surface, 19.05 mm
//! from its centre, and must not cross any part of the robot or the probe.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::collision::{CollisionModel, CollisionWorkspace, segment_distance_sq};
use crate::error::{CoreError, ModelKind, Result};
use crate::frame::Frame;
use crate::model::{MAX_LENGTH_MM, check_range};

/// Radius of a 1.5-in SMR, mm: where the beam leaves the SMR toward the tracker.
pub const SMR_RADIUS_MM: f64 = 19.05;

/// Smallest distance of each nest from the line through the other two, mm: three nests
/// closer to a line than this do not fix a frame's orientation.
pub const MIN_NEST_SPREAD_MM: f64 = 1.0;

/// The `[tracker]` section of a cell file (`docs/formats.md`): the laser tracker of the
/// validation step and the SMR on TriCal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackerSetup {
    /// World position of the tracker head (where the beam comes from), mm.
    pub xyz_mm: [f64; 3],
    /// The SMR's opening direction in the TCP frame (the thesis' temporary tool frame,
    /// Fig. 4.3); any non-zero length, normalised on use.
    pub smr_direction_tool: [f64; 3],
    /// Largest angle between the SMR's opening and the line to the tracker that still
    /// returns the beam, degrees (default 30).
    #[serde(default = "default_half_angle")]
    pub acceptance_half_angle_deg: f64,
    /// World positions of the three magnetic nests that define the world frame (thesis
    /// Fig. 2.18), mm; `None`: take the artifact's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nests_xyz_mm: Option<[[f64; 3]; 3]>,
}

fn default_half_angle() -> f64 {
    30.0
}

/// Check three nest centres (field `field` of a file of `kind`): finite, within
/// ±[`MAX_LENGTH_MM`], and each at least [`MIN_NEST_SPREAD_MM`] from the line through
/// the other two (collinear nests do not define a frame).
pub(crate) fn check_nests(kind: ModelKind, field: &str, nests: &[[f64; 3]; 3]) -> Result<()> {
    for (k, n) in nests.iter().enumerate() {
        check_range(kind, || format!("{field}[{k}]"), n, MAX_LENGTH_MM, "mm")?;
    }
    let [a, b, c] = nests.map(Vector3::from);
    let twice_area = (b - a).cross(&(c - a)).norm();
    let longest = [(b - a).norm(), (c - b).norm(), (a - c).norm()]
        .into_iter()
        .fold(0.0, f64::max);
    // The smallest height of the triangle is twice its area over its longest side.
    let height = if longest > 0.0 {
        twice_area / longest
    } else {
        0.0
    };
    if height < MIN_NEST_SPREAD_MM {
        return Err(CoreError::model_invalid(
            kind,
            field,
            format!(
                "the three nests are collinear or coincide (a nest is {height:.3} mm from the \
                 line through the others; at least {MIN_NEST_SPREAD_MM} mm is needed to fix a frame)"
            ),
        ));
    }
    Ok(())
}

impl TrackerSetup {
    /// Check the values: finite and within ±[`MAX_LENGTH_MM`], a non-zero SMR direction,
    /// a half-angle in (0, 90]°, nests that fix a frame. Errors name the `tracker.` field of
    /// the cell file.
    pub fn validate(&self) -> Result<()> {
        let k = ModelKind::Cell;
        check_range(
            k,
            || "tracker.xyz_mm".into(),
            &self.xyz_mm,
            MAX_LENGTH_MM,
            "mm",
        )?;
        let dir = || "tracker.smr_direction_tool".to_string();
        check_range(k, dir, &self.smr_direction_tool, MAX_LENGTH_MM, "")?;
        if Vector3::from(self.smr_direction_tool).norm() < 1e-9 {
            return Err(CoreError::model_invalid(
                k,
                dir(),
                "the SMR direction must be a non-zero vector",
            ));
        }
        let h = self.acceptance_half_angle_deg;
        if !(h.is_finite() && h > 0.0 && h <= 90.0) {
            return Err(CoreError::model_invalid(
                k,
                "tracker.acceptance_half_angle_deg",
                format!("{h} is not an angle in (0, 90] degrees"),
            ));
        }
        if let Some(n) = &self.nests_xyz_mm {
            check_nests(k, "tracker.nests_xyz_mm", n)?;
        }
        Ok(())
    }

    /// This setup with its nests: its own `nests_xyz_mm`, else `artifact`'s (the nests
    /// usually sit on the artifact); `None` when neither gives them.
    pub fn with_nests_from(&self, artifact: &crate::artifact::Artifact) -> TrackerSetup {
        TrackerSetup {
            nests_xyz_mm: self.nests_xyz_mm.or(artifact.nests_xyz_mm),
            ..self.clone()
        }
    }

    /// The SMR's opening direction in the TCP frame, unit length.
    pub fn smr_direction(&self) -> Vector3<f64> {
        let d = Vector3::from(self.smr_direction_tool);
        let n = d.norm();
        if n > 0.0 { d / n } else { Vector3::z() }
    }

    /// The tracker head's world position, mm.
    pub fn head(&self) -> Vector3<f64> {
        Vector3::from(self.xyz_mm)
    }

    /// Angle between the SMR's opening in the world (`tcp.r` · direction) and the line
    /// from the TCP to the tracker head, degrees (0: the SMR looks straight at the
    /// tracker). A TCP on the head itself is 180° (never visible).
    pub fn smr_angle_deg(&self, tcp: &Frame) -> f64 {
        let open = tcp.r * self.smr_direction();
        let to = self.head() - tcp.p;
        let n = to.norm();
        if n <= 0.0 {
            return 180.0;
        }
        (open.dot(&to) / n).clamp(-1.0, 1.0).acos().to_degrees()
    }

    /// Whether the tracker sees the SMR at `tcp`: within the acceptance half-angle.
    pub fn smr_visible(&self, tcp: &Frame) -> bool {
        self.smr_angle_deg(tcp) <= self.acceptance_half_angle_deg
    }

    /// Whether the beam from the SMR's surface ([`SMR_RADIUS_MM`] from the TCP toward the
    /// tracker) to the tracker head passes outside every robot capsule (links 0..6, the
    /// probe) of `collision` at link frames `frames` (world, F0..F6). The beam is thin
    /// beside the capsules, which already contain the parts, so only their radius counts.
    pub fn line_of_sight_clear(
        &self,
        frames: &[Frame; 7],
        tcp: &Frame,
        collision: &CollisionModel,
        ws: &mut CollisionWorkspace,
    ) -> bool {
        let head = self.head();
        let to = head - tcp.p;
        let n = to.norm();
        if n <= SMR_RADIUS_MM {
            return false;
        }
        let start = tcp.p + to * (SMR_RADIUS_MM / n);
        collision.place_robot_capsules(frames, ws);
        ws.segments()
            .all(|(a, b, r, _)| segment_distance_sq(&start, &head, &a, &b) >= r * r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collision::CapsuleSpec;
    use crate::frame::{rot_x, rot_z};

    fn setup() -> TrackerSetup {
        TrackerSetup {
            xyz_mm: [1000.0, 0.0, 0.0],
            smr_direction_tool: [1.0, 0.0, 0.0],
            acceptance_half_angle_deg: 30.0,
            nests_xyz_mm: None,
        }
    }

    #[test]
    fn smr_angle_of_hand_built_frames() {
        let t = setup();
        // Opening along world x, tracker along world x: 0°.
        assert!(t.smr_angle_deg(&Frame::IDENTITY).abs() < 1e-9);
        // Rotated 40° about z: the opening is 40° off the line.
        let f = Frame::rotation(rot_z(40f64.to_radians()));
        assert!((t.smr_angle_deg(&f) - 40.0).abs() < 1e-9);
        assert!(!t.smr_visible(&f));
        // A TCP at (0, 1000·tan 25°, 0), opening along x: the line to the tracker is 25°
        // below it (closed form atan).
        let y = 1000.0 * 25f64.to_radians().tan();
        let f = Frame::translation(0.0, y, 0.0);
        assert!((t.smr_angle_deg(&f) - 25.0).abs() < 1e-9);
        assert!(t.smr_visible(&f));
        // Direction -(1,1,1) in the tool, TCP frame rotated so that its -(1,1,1) points at
        // world +x: angle 0. The rotation taking -(1,1,1)/√3 to x: built from columns.
        let t2 = TrackerSetup {
            smr_direction_tool: [-2.0, -2.0, -2.0],
            ..setup()
        };
        let u = -Vector3::new(1.0, 1.0, 1.0) / 3f64.sqrt();
        let v = Vector3::new(1.0, -1.0, 0.0) / 2f64.sqrt();
        let w = u.cross(&v);
        let tool = nalgebra::Matrix3::from_columns(&[u, v, w]);
        let r = tool.transpose(); // maps u to x
        let f = Frame::rotation(r);
        assert!(
            t2.smr_angle_deg(&f).abs() < 1e-6,
            "{}",
            t2.smr_angle_deg(&f)
        );
        // Turned 90° about world z: 90° off.
        let f = Frame::rotation(rot_z(std::f64::consts::FRAC_PI_2) * r);
        assert!((t2.smr_angle_deg(&f) - 90.0).abs() < 1e-6);
        // Rolling about the line of sight changes nothing.
        let f = Frame::rotation(rot_x(1.0) * r);
        assert!(t2.smr_angle_deg(&f).abs() < 1e-6);
    }

    fn one_capsule(frame: i32, from: [f64; 3], to: [f64; 3], r: f64) -> CollisionModel {
        CollisionModel {
            table_z_mm: -1000.0,
            clearance_mm: 5.0,
            boxes: Vec::new(),
            capsules: vec![CapsuleSpec {
                name: "blocker".into(),
                frame,
                from_mm: from,
                to_mm: to,
                radius_mm: r,
            }],
        }
    }

    #[test]
    fn line_of_sight_is_blocked_by_a_capsule_across_it() {
        let t = setup();
        let frames = [Frame::IDENTITY; 7];
        let tcp = Frame::IDENTITY;
        let mut ws = CollisionWorkspace::default();
        // A link-3 capsule crossing the beam (along y at x = 500), 10 mm radius.
        let across = one_capsule(3, [500.0, -100.0, 0.0], [500.0, 100.0, 0.0], 10.0);
        assert!(!t.line_of_sight_clear(&frames, &tcp, &across, &mut ws));
        // The same capsule 10.5 mm above the beam: clear (radius only, no clearance).
        let above = one_capsule(3, [500.0, -100.0, 10.5], [500.0, 100.0, 10.5], 10.0);
        assert!(t.line_of_sight_clear(&frames, &tcp, &above, &mut ws));
        // 9.5 mm: blocked.
        let near = one_capsule(3, [500.0, -100.0, 9.5], [500.0, 100.0, 9.5], 10.0);
        assert!(!t.line_of_sight_clear(&frames, &tcp, &near, &mut ws));
        // Placed through the link frame: a capsule at the origin of frame 5, frame 5 moved
        // onto the beam.
        let mut moved = frames;
        moved[5] = Frame::translation(300.0, 0.0, 0.0);
        let local = one_capsule(5, [0.0, 0.0, -50.0], [0.0, 0.0, 50.0], 5.0);
        assert!(t.line_of_sight_clear(&frames, &tcp, &local, &mut ws));
        assert!(!t.line_of_sight_clear(&moved, &tcp, &local, &mut ws));
        // Behind the SMR (x < 0) or inside its radius: not on the beam.
        let behind = one_capsule(3, [-100.0, -100.0, 0.0], [-100.0, 100.0, 0.0], 50.0);
        assert!(t.line_of_sight_clear(&frames, &tcp, &behind, &mut ws));
        let inside = one_capsule(7, [0.0, -5.0, 0.0], [0.0, 5.0, 0.0], 15.0);
        assert!(t.line_of_sight_clear(&frames, &tcp, &inside, &mut ws));
        let touching = one_capsule(7, [0.0, -5.0, 0.0], [0.0, 5.0, 0.0], 19.5);
        assert!(!t.line_of_sight_clear(&frames, &tcp, &touching, &mut ws));
        // World capsules (the artifact's stems) are not the robot.
        let world = one_capsule(-1, [500.0, -100.0, 0.0], [500.0, 100.0, 0.0], 10.0);
        assert!(t.line_of_sight_clear(&frames, &tcp, &world, &mut ws));
    }

    #[test]
    fn without_artifact_drops_boxes_and_world_capsules() {
        let mut m = one_capsule(-1, [0.0; 3], [0.0, 0.0, 10.0], 3.0);
        m.capsules
            .extend(one_capsule(2, [0.0; 3], [100.0, 0.0, 0.0], 20.0).capsules);
        m.boxes.push(crate::collision::BoxSpec {
            name: "riser".into(),
            min_mm: [0.0; 3],
            max_mm: [1.0; 3],
            rz_deg: 0.0,
        });
        let v = m.without_artifact();
        assert!(v.boxes.is_empty());
        assert_eq!(v.capsules.len(), 1);
        assert_eq!(v.capsules[0].frame, 2);
        assert_eq!(
            (v.table_z_mm, v.clearance_mm),
            (m.table_z_mm, m.clearance_mm)
        );
        // A link crossing the riser collides in the full cell, not in the validation cell.
        let mut frames = [Frame::IDENTITY; 7];
        frames[2] = Frame::translation(-50.0, 0.5, 0.5);
        let mut ws = CollisionWorkspace::default();
        assert!(m.check(&frames, &mut ws).is_some());
        assert!(v.check(&frames, &mut ws).is_none());
    }

    #[test]
    fn bad_setups_are_refused_naming_the_field() {
        let field = |t: TrackerSetup| match t.validate() {
            Err(CoreError::ModelInvalid { field, .. }) => field,
            other => panic!("{other:?}"),
        };
        setup().validate().unwrap();
        assert_eq!(
            field(TrackerSetup {
                xyz_mm: [f64::NAN, 0.0, 0.0],
                ..setup()
            }),
            "tracker.xyz_mm"
        );
        assert_eq!(
            field(TrackerSetup {
                xyz_mm: [2e5, 0.0, 0.0],
                ..setup()
            }),
            "tracker.xyz_mm"
        );
        assert_eq!(
            field(TrackerSetup {
                smr_direction_tool: [0.0; 3],
                ..setup()
            }),
            "tracker.smr_direction_tool"
        );
        for h in [0.0, -5.0, 90.5, f64::INFINITY] {
            assert_eq!(
                field(TrackerSetup {
                    acceptance_half_angle_deg: h,
                    ..setup()
                }),
                "tracker.acceptance_half_angle_deg"
            );
        }
        TrackerSetup {
            acceptance_half_angle_deg: 90.0,
            ..setup()
        }
        .validate()
        .unwrap();
        let collinear = [[0.0, 0.0, 0.0], [100.0, 0.0, 0.0], [200.0, 0.5, 0.0]];
        assert_eq!(
            field(TrackerSetup {
                nests_xyz_mm: Some(collinear),
                ..setup()
            }),
            "tracker.nests_xyz_mm"
        );
        let good = [[0.0, 0.0, 0.0], [100.0, 0.0, 0.0], [200.0, 3.0, 0.0]];
        TrackerSetup {
            nests_xyz_mm: Some(good),
            ..setup()
        }
        .validate()
        .unwrap();
        // The TOML defaults: half-angle 30°, no nests; unknown keys refused.
        let t: TrackerSetup =
            toml::from_str("xyz_mm = [1, 2, 3]\nsmr_direction_tool = [0, 0, 1]\n").unwrap();
        assert_eq!(t.acceptance_half_angle_deg, 30.0);
        assert!(t.nests_xyz_mm.is_none());
        assert!(
            toml::from_str::<TrackerSetup>(
                "xyz_mm = [1, 2, 3]\nsmr_direction_tool = [0, 0, 1]\nfoo = 1\n"
            )
            .is_err()
        );
    }
}
