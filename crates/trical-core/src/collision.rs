//! Collision and clearance checks of probe poses: simple, fast, conservative shapes.
//!
//! The cell is a table plane, boxes (the artifact's riser blocks) and capsules (ball stems);
//! the robot's links and the TriCal probe are capsules fixed in their link frames. A pose
//! collides when a robot capsule comes within the clearance of the table, a box or a stem,
//! or two non-adjacent robot capsules come within the clearance of each other. Capsules
//! and inflated boxes contain the real parts, so a pose that passes is clear; a pose that
//! fails may be a false alarm, which costs a pool candidate, never a crash.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::error::{CoreError, ModelKind, Result};
use crate::frame::Frame;
use crate::model::{MAX_LENGTH_MM, check_range};

/// A capsule: the points within `radius_mm` of the segment `from_mm`–`to_mm`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CapsuleSpec {
    /// What it is (for messages).
    #[serde(default)]
    pub name: String,
    /// The frame it is fixed in: 0 = robot base F0, 1..6 = link frames, 7 = the probe (in
    /// F6), -1 = the world (cell parts).
    pub frame: i32,
    /// Segment start, mm, in that frame.
    pub from_mm: [f64; 3],
    /// Segment end, mm.
    pub to_mm: [f64; 3],
    /// Radius, mm.
    pub radius_mm: f64,
}

/// A box in the world frame: axis-aligned, or turned by `rz_deg` about the vertical
/// through its centre (an artifact's riser block on another placement).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    /// What it is.
    #[serde(default)]
    pub name: String,
    /// Lower corner before the turn, mm.
    pub min_mm: [f64; 3],
    /// Upper corner before the turn, mm.
    pub max_mm: [f64; 3],
    /// Turn about the vertical through the box's centre, degrees (0: axis-aligned).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub rz_deg: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

impl BoxSpec {
    /// The box's centre, mm.
    fn centre(&self) -> Vector3<f64> {
        (Vector3::from(self.min_mm) + Vector3::from(self.max_mm)) / 2.0
    }

    /// Whether the segment `a`–`b` comes within `r` of the box: the segment turned into
    /// the box's own axes, then [`segment_hits_inflated_box`].
    pub fn hit_by(&self, a: &Vector3<f64>, b: &Vector3<f64>, r: f64) -> bool {
        if self.rz_deg == 0.0 {
            return segment_hits_inflated_box(a, b, &self.min_mm, &self.max_mm, r);
        }
        let c = self.centre();
        let back = crate::frame::rot_z(-self.rz_deg.to_radians());
        let (la, lb) = (c + back * (a - c), c + back * (b - c));
        segment_hits_inflated_box(&la, &lb, &self.min_mm, &self.max_mm, r)
    }
}

/// The collision model of a cell (`[collision]` of the cell TOML).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CollisionModel {
    /// Height of the table top in the world frame, mm: robot parts must stay above it.
    pub table_z_mm: f64,
    /// Distance every check keeps in addition to the shapes, mm.
    #[serde(default = "default_clearance")]
    pub clearance_mm: f64,
    /// Boxes (riser blocks), world frame.
    #[serde(default)]
    pub boxes: Vec<BoxSpec>,
    /// Capsules: cell parts (`frame = -1`, e.g. ball stems), robot links (0..6), probe (7).
    #[serde(default)]
    pub capsules: Vec<CapsuleSpec>,
}

fn default_clearance() -> f64 {
    5.0
}

/// Why a pose was rejected by the collision model.
#[derive(Debug, Clone, PartialEq)]
pub struct Hit {
    /// The robot part.
    pub part: String,
    /// What it hits.
    pub obstacle: String,
}

/// Squared distance between segments p1–q1 and p2–q2 (Ericson, Real-Time Collision
/// Detection, §5.1.9).
pub fn segment_distance_sq(
    p1: &Vector3<f64>,
    q1: &Vector3<f64>,
    p2: &Vector3<f64>,
    q2: &Vector3<f64>,
) -> f64 {
    let d1 = q1 - p1;
    let d2 = q2 - p2;
    let r = p1 - p2;
    let a = d1.dot(&d1);
    let e = d2.dot(&d2);
    let f = d2.dot(&r);
    let eps = 1e-12;
    let (s, t);
    if a <= eps && e <= eps {
        return r.dot(&r);
    }
    if a <= eps {
        s = 0.0;
        t = (f / e).clamp(0.0, 1.0);
    } else {
        let c = d1.dot(&r);
        if e <= eps {
            t = 0.0;
            s = (-c / a).clamp(0.0, 1.0);
        } else {
            let b = d1.dot(&d2);
            let denom = a * e - b * b;
            let mut s0 = if denom > eps {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let mut t0 = (b * s0 + f) / e;
            if t0 < 0.0 {
                t0 = 0.0;
                s0 = (-c / a).clamp(0.0, 1.0);
            } else if t0 > 1.0 {
                t0 = 1.0;
                s0 = ((b - c) / a).clamp(0.0, 1.0);
            }
            s = s0;
            t = t0;
        }
    }
    let c1 = p1 + d1 * s;
    let c2 = p2 + d2 * t;
    (c1 - c2).norm_squared()
}

/// Whether segment a–b meets the box [min − r, max + r] (slab test). The inflated box
/// contains the Minkowski sum of box and sphere, so this is conservative.
pub fn segment_hits_inflated_box(
    a: &Vector3<f64>,
    b: &Vector3<f64>,
    min: &[f64; 3],
    max: &[f64; 3],
    r: f64,
) -> bool {
    let d = b - a;
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for k in 0..3 {
        let (lo, hi) = (min[k] - r, max[k] + r);
        if d[k].abs() < 1e-12 {
            if a[k] < lo || a[k] > hi {
                return false;
            }
        } else {
            let (mut u, mut v) = ((lo - a[k]) / d[k], (hi - a[k]) / d[k]);
            if u > v {
                std::mem::swap(&mut u, &mut v);
            }
            t0 = t0.max(u);
            t1 = t1.min(v);
            if t0 > t1 {
                return false;
            }
        }
    }
    true
}

/// A capsule placed in the world.
#[derive(Debug, Clone, Copy)]
struct Placed {
    a: Vector3<f64>,
    b: Vector3<f64>,
    r: f64,
    frame: i32,
    index: usize,
}

/// A reusable buffer of placed robot capsules.
#[derive(Debug, Clone, Default)]
pub struct CollisionWorkspace {
    placed: Vec<Placed>,
}

impl CollisionWorkspace {
    /// The capsules last placed by [`CollisionModel::place_robot_capsules`] (or
    /// [`CollisionModel::check`]): world segment ends and radius, mm, and the frame.
    pub fn segments(&self) -> impl Iterator<Item = (Vector3<f64>, Vector3<f64>, f64, i32)> + '_ {
        self.placed.iter().map(|p| (p.a, p.b, p.r, p.frame))
    }
}

impl CollisionModel {
    /// Check the values: finite and within ±[`MAX_LENGTH_MM`], radii and clearance ≥ 0,
    /// frames in range, boxes ordered.
    pub fn validate(&self) -> Result<()> {
        let ck = ModelKind::Collision;
        let bad = |field: String, reason: String| CoreError::model_invalid(ck, field, reason);
        let mm = MAX_LENGTH_MM;
        check_range(
            ck,
            || "collision.table_z_mm".into(),
            &[self.table_z_mm],
            mm,
            "mm",
        )?;
        check_range(
            ck,
            || "collision.clearance_mm".into(),
            &[self.clearance_mm],
            mm,
            "mm",
        )?;
        if self.clearance_mm < 0.0 {
            return Err(bad("collision.clearance_mm".into(), "must be ≥ 0".into()));
        }
        for (k, c) in self.capsules.iter().enumerate() {
            let f = format!("collision.capsules[{k}]");
            if !(-1..=7).contains(&c.frame) {
                return Err(bad(
                    format!("{f}.frame"),
                    format!("{} is not -1 (world), 0..6 (links) or 7 (probe)", c.frame),
                ));
            }
            check_range(ck, || format!("{f}.from_mm"), &c.from_mm, mm, "mm")?;
            check_range(ck, || format!("{f}.to_mm"), &c.to_mm, mm, "mm")?;
            check_range(ck, || format!("{f}.radius_mm"), &[c.radius_mm], mm, "mm")?;
            if c.radius_mm < 0.0 {
                return Err(bad(
                    format!("{f}.radius_mm"),
                    "the radius must be ≥ 0".into(),
                ));
            }
        }
        for (k, b) in self.boxes.iter().enumerate() {
            let f = format!("collision.boxes[{k}]");
            check_range(ck, || format!("{f}.min_mm"), &b.min_mm, mm, "mm")?;
            check_range(ck, || format!("{f}.max_mm"), &b.max_mm, mm, "mm")?;
            if (0..3).any(|i| b.min_mm[i] > b.max_mm[i]) {
                return Err(bad(f, "min_mm must be ≤ max_mm".into()));
            }
            check_range(ck, || format!("{f}.rz_deg"), &[b.rz_deg], 180.0, "°")?;
        }
        Ok(())
    }

    /// The cell as validation sees it (thesis §4.1: "the artifact is removed for
    /// validation; the only collision is the table"): the table, the clearance and the
    /// robot's own capsules (frames 0..7), without the boxes and the world capsules
    /// (frame -1: ball stems), which leave the cell with the artifact.
    pub fn without_artifact(&self) -> CollisionModel {
        CollisionModel {
            table_z_mm: self.table_z_mm,
            clearance_mm: self.clearance_mm,
            boxes: Vec::new(),
            capsules: self
                .capsules
                .iter()
                .filter(|c| c.frame >= 0)
                .cloned()
                .collect(),
        }
    }

    /// The cell as it stands for each placement of `artifact` (index 0: home, as
    /// [`crate::Artifact::placement_of`] numbers them): only one placement is on the
    /// table at a time.
    pub fn per_placement(&self, artifact: &crate::Artifact) -> Vec<CollisionModel> {
        std::iter::once(self.clone())
            .chain(
                artifact
                    .placements
                    .iter()
                    .map(|p| self.with_artifact_moved(p)),
            )
            .collect()
    }

    /// The cell with its artifact parts (the boxes and the world capsules) moved to
    /// `placement` (a turn about the vertical and a shift): capsules and box centres
    /// move, boxes turn with it.
    pub fn with_artifact_moved(&self, placement: &crate::Placement) -> CollisionModel {
        let (frame, rz_deg) = (placement.frame(), placement.rz_deg);
        let boxes = self
            .boxes
            .iter()
            .map(|b| {
                let (c, half) = (
                    b.centre(),
                    (Vector3::from(b.max_mm) - Vector3::from(b.min_mm)) / 2.0,
                );
                let c = frame.transform_point(&c);
                // Into (-180, 180].
                let rz = -((180.0 - (b.rz_deg + rz_deg)).rem_euclid(360.0) - 180.0);
                BoxSpec {
                    name: b.name.clone(),
                    min_mm: (c - half).into(),
                    max_mm: (c + half).into(),
                    rz_deg: rz,
                }
            })
            .collect();
        let capsules = self
            .capsules
            .iter()
            .map(|c| match c.frame {
                -1 => CapsuleSpec {
                    from_mm: frame.transform_point(&Vector3::from(c.from_mm)).into(),
                    to_mm: frame.transform_point(&Vector3::from(c.to_mm)).into(),
                    ..c.clone()
                },
                _ => c.clone(),
            })
            .collect();
        CollisionModel {
            boxes,
            capsules,
            ..self.clone()
        }
    }

    /// The robot's capsules (frames 0..6 and the probe, 7, in F6) placed in the world for
    /// link frames `frames`, into `ws`; read them with [`CollisionWorkspace::segments`].
    /// For checks beside [`CollisionModel::check`] (a tracker's line of sight).
    pub fn place_robot_capsules(&self, frames: &[Frame; 7], ws: &mut CollisionWorkspace) {
        ws.placed.clear();
        for (index, c) in self.capsules.iter().enumerate() {
            if c.frame < 0 {
                continue;
            }
            let f = &frames[c.frame.min(6) as usize];
            ws.placed.push(Placed {
                a: f.transform_point(&Vector3::from(c.from_mm)),
                b: f.transform_point(&Vector3::from(c.to_mm)),
                r: c.radius_mm,
                frame: c.frame,
                index,
            });
        }
    }

    /// Whether two robot frames' capsules are checked against each other: not the same or
    /// adjacent links, and not two parts of the wrist (links 4, 5, 6 and the probe), which
    /// the joint limits keep apart and whose capsules overlap by construction.
    fn self_pair(fa: i32, fb: i32) -> bool {
        let (lo, hi) = (fa.min(fb), fa.max(fb));
        hi - lo >= 2 && lo < 4
    }

    /// The first collision of the robot at link frames `frames` (world, F0..F6), or None.
    pub fn check(&self, frames: &[Frame; 7], ws: &mut CollisionWorkspace) -> Option<Hit> {
        self.place_robot_capsules(frames, ws);
        let cl = self.clearance_mm;
        let name = |p: &Placed| {
            let c = &self.capsules[p.index];
            if c.name.is_empty() {
                format!("capsule {} (frame {})", p.index, p.frame)
            } else {
                c.name.clone()
            }
        };
        for p in &ws.placed {
            // The base and link 1 stand on the table and around axis 1: not checked against
            // the cell (they do not move relative to it in a way the plan can change).
            if p.frame <= 1 {
                continue;
            }
            if p.a.z.min(p.b.z) - p.r < self.table_z_mm + cl {
                return Some(Hit {
                    part: name(p),
                    obstacle: "table".into(),
                });
            }
            for b in &self.boxes {
                if b.hit_by(&p.a, &p.b, p.r + cl) {
                    return Some(Hit {
                        part: name(p),
                        obstacle: b.name.clone(),
                    });
                }
            }
            for w in self.capsules.iter().filter(|c| c.frame < 0) {
                let lim = p.r + w.radius_mm + cl;
                if segment_distance_sq(
                    &p.a,
                    &p.b,
                    &Vector3::from(w.from_mm),
                    &Vector3::from(w.to_mm),
                ) < lim * lim
                {
                    return Some(Hit {
                        part: name(p),
                        obstacle: w.name.clone(),
                    });
                }
            }
        }
        for (i, p) in ws.placed.iter().enumerate() {
            for q in &ws.placed[i + 1..] {
                if !Self::self_pair(p.frame, q.frame) {
                    continue;
                }
                let lim = p.r + q.r + cl;
                if segment_distance_sq(&p.a, &p.b, &q.a, &q.b) < lim * lim {
                    return Some(Hit {
                        part: name(p),
                        obstacle: name(q),
                    });
                }
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64, z: f64) -> Vector3<f64> {
        Vector3::new(x, y, z)
    }

    #[test]
    fn segment_distances_of_hand_built_cases() {
        // Parallel segments 3 apart.
        assert!(
            (segment_distance_sq(
                &v(0., 0., 0.),
                &v(10., 0., 0.),
                &v(0., 3., 0.),
                &v(10., 3., 0.)
            ) - 9.0)
                .abs()
                < 1e-12
        );
        // Crossing segments (skew by 2 in z).
        assert!(
            (segment_distance_sq(
                &v(-1., 0., 0.),
                &v(1., 0., 0.),
                &v(0., -1., 2.),
                &v(0., 1., 2.)
            ) - 4.0)
                .abs()
                < 1e-12
        );
        // End to end along a line, gap 1.
        assert!(
            (segment_distance_sq(
                &v(0., 0., 0.),
                &v(1., 0., 0.),
                &v(2., 0., 0.),
                &v(5., 0., 0.)
            ) - 1.0)
                .abs()
                < 1e-12
        );
        // Touching.
        assert!(
            segment_distance_sq(
                &v(0., 0., 0.),
                &v(1., 1., 1.),
                &v(1., 1., 1.),
                &v(2., 0., 0.)
            ) < 1e-24
        );
        // Degenerate: points.
        assert!(
            (segment_distance_sq(
                &v(0., 0., 0.),
                &v(0., 0., 0.),
                &v(3., 4., 0.),
                &v(3., 4., 0.)
            ) - 25.0)
                .abs()
                < 1e-12
        );
    }

    #[test]
    fn segment_box_cases() {
        let (lo, hi) = ([0.0, 0.0, 0.0], [1.0, 1.0, 1.0]);
        assert!(segment_hits_inflated_box(
            &v(-1., 0.5, 0.5),
            &v(2., 0.5, 0.5),
            &lo,
            &hi,
            0.0
        ));
        assert!(!segment_hits_inflated_box(
            &v(-1., 1.6, 0.5),
            &v(2., 1.6, 0.5),
            &lo,
            &hi,
            0.5
        ));
        assert!(segment_hits_inflated_box(
            &v(-1., 1.4, 0.5),
            &v(2., 1.4, 0.5),
            &lo,
            &hi,
            0.5
        ));
        assert!(!segment_hits_inflated_box(
            &v(2., 2., 2.),
            &v(3., 3., 3.),
            &lo,
            &hi,
            0.1
        ));
        // Segment ending just short of the box.
        assert!(!segment_hits_inflated_box(
            &v(-3., 0.5, 0.5),
            &v(-0.2, 0.5, 0.5),
            &lo,
            &hi,
            0.1
        ));
        assert!(segment_hits_inflated_box(
            &v(-3., 0.5, 0.5),
            &v(-0.05, 0.5, 0.5),
            &lo,
            &hi,
            0.1
        ));
    }

    #[test]
    fn touching_and_clear_robot_parts() {
        let model = CollisionModel {
            table_z_mm: 0.0,
            clearance_mm: 1.0,
            boxes: vec![BoxSpec {
                name: "riser".into(),
                min_mm: [100.0, -10.0, 0.0],
                max_mm: [120.0, 10.0, 50.0],
                rz_deg: 0.0,
            }],
            capsules: vec![
                CapsuleSpec {
                    name: "stem".into(),
                    frame: -1,
                    from_mm: [0.0, 200.0, 0.0],
                    to_mm: [0.0, 200.0, 80.0],
                    radius_mm: 4.0,
                },
                CapsuleSpec {
                    name: "arm".into(),
                    frame: 2,
                    from_mm: [0.0, 0.0, 0.0],
                    to_mm: [50.0, 0.0, 0.0],
                    radius_mm: 10.0,
                },
            ],
        };
        model.validate().unwrap();
        let mut ws = CollisionWorkspace::default();
        let at = |x: f64, y: f64, z: f64| {
            let mut f = [Frame::IDENTITY; 7];
            f[2] = Frame::translation(x, y, z);
            f
        };
        assert_eq!(model.check(&at(0.0, 0.0, 100.0), &mut ws), None);
        // 10.5 above the table with radius 10 and clearance 1: touching.
        assert_eq!(
            model.check(&at(0.0, 0.0, 10.5), &mut ws).unwrap().obstacle,
            "table"
        );
        assert_eq!(model.check(&at(0.0, 0.0, 11.5), &mut ws), None);
        // Reaching into the riser.
        assert_eq!(
            model.check(&at(60.0, 0.0, 40.0), &mut ws).unwrap().obstacle,
            "riser"
        );
        assert_eq!(model.check(&at(38.0, 0.0, 40.0), &mut ws), None);
        // Against the stem: capsule axis 14.5 from the stem axis < 10 + 4 + 1.
        assert_eq!(
            model
                .check(&at(-25.0, 185.5, 40.0), &mut ws)
                .unwrap()
                .obstacle,
            "stem"
        );
        assert_eq!(model.check(&at(-25.0, 184.0, 40.0), &mut ws), None);
    }
}
