//! A serial chain in URDF's form — each actuated joint's origin in the frame of the body
//! before it and its axis — and its exact conversion to trical's model (Modified DH with
//! Hayati's β, base and tool frames), and back.
//!
//! URDF places a frame on every body and turns body i about `axis` by `q_i`; the MDH model
//! puts frame i on axis i with x along the common normal to axis i+1. Both describe the
//! same six lines in space, so a chain converts without approximation: the conversion
//! finds each joint axis as a line in the root frame (at q = 0) and builds the MDH frames
//! on those lines, and `q_i` stays the URDF joint position (`z_i` is the URDF axis as
//! written; an axis that points the other way turns the MDH frame, never the sign of q).
//!
//! Frame choices, fixed so that the conversion is idempotent (import → export → import
//! gives the same numbers):
//! - frame 0 keeps the root's z if axis 1 is parallel to it (a floor, wall or ceiling
//!   mount of an arm whose first axis is vertical in its URDF), otherwise it sits on
//!   axis 1; the base frame is root → frame 0;
//! - consecutive axes within [`PARALLEL_AXES_DEG`] of parallel are related by Hayati's
//!   `Rx(α) Tx(a) Ry(β)` with `d = 0` on the first of them, as thesis §3.2 does for axes 2
//!   and 3: the common normal of nearly parallel axes runs away to infinity, β keeps the
//!   model continuous under the small errors calibration finds;
//! - other axes are joined by their common normal, its direction chosen so that the θ
//!   offset lies in (−90°, 90°] (with a margin so that rounding cannot flip it);
//! - frame 6 sits on axis 6 at the foot of the tip frame's origin, its x along the tip's
//!   x (or y) made perpendicular to the axis; the tool frame is frame 6 → tip.

use nalgebra::{Matrix3, Vector3};

use crate::error::{CoreError, ModelKind, Result};
use crate::frame::{Frame, rot_x, rot_y, rot_z};
use crate::model::{FrameSpec, Gravity, Joint, Payload, ROUNDING_RESIDUE, RobotModel};

/// Consecutive axes closer to parallel than this (degrees) are related by Hayati's β
/// instead of a common normal. 1° keeps every nominally parallel pair of the shipped
/// robots (exactly parallel in their URDFs) and any calibrated version of them on the β
/// form, and no nominally perpendicular pair near it.
pub const PARALLEL_AXES_DEG: f64 = 1.0;

/// Below this many mm two axes count as intersecting (the common normal has no length to
/// orient it by); far below any machining tolerance, far above rounding.
const INTERSECT_MM: f64 = 1e-9;

/// One actuated revolute joint of a [`SerialChain`].
#[derive(Debug, Clone, PartialEq)]
pub struct ChainJoint {
    /// The URDF joint's name (for messages).
    pub name: String,
    /// The joint frame in the frame of the body before it, at q = 0 (mm); fixed joints
    /// between two actuated ones are folded into it.
    pub origin: Frame,
    /// The rotation axis in the joint frame (any non-zero length; normalised here).
    pub axis: [f64; 3],
    /// Joint limits [min, max], degrees.
    pub limits_deg: [f64; 2],
    /// Maximum speed, degrees per second, if the URDF gives one.
    pub max_speed_deg_s: Option<f64>,
    /// Mass of the body this joint moves (its child link and everything fixed to it), kg.
    pub mass_kg: f64,
    /// That body's centre of mass in the joint frame, mm.
    pub com_mm: [f64; 3],
}

/// A six-axis serial chain as URDF gives it: joint frames in their parents, and the tip.
#[derive(Debug, Clone, PartialEq)]
pub struct SerialChain {
    /// The robot's name.
    pub name: String,
    /// The actuated joints from the root to the tip.
    pub joints: Vec<ChainJoint>,
    /// The tip frame (tool flange, `tool0`) in the frame of the last joint, mm.
    pub tip: Frame,
}

/// One joint's link transform in URDF form: what an exported URDF writes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UrdfJointOrigin {
    /// The joint frame in the previous link's frame at q = 0 (the axis is its z).
    pub origin: Frame,
}

/// A line in space: a point on it and its unit direction.
#[derive(Debug, Clone, Copy)]
struct Line {
    p: Vector3<f64>,
    z: Vector3<f64>,
}

/// The link parameters from frame i to the line of axis i+1.
#[derive(Debug, Clone, Copy)]
struct LinkStep {
    /// Frame i (on axis i) in the root frame.
    frame: Frame,
    /// α_i, rad.
    alpha: f64,
    /// a_i, mm.
    a: f64,
    /// β_i, rad.
    beta: f64,
}

impl SerialChain {
    /// The tip frame in the root frame at joint values `q` (rad), by URDF's rule: each
    /// joint frame is its origin in the parent, turned about its axis by q.
    pub fn fk(&self, q: &[f64; 6]) -> Frame {
        let mut f = Frame::IDENTITY;
        for (j, &qi) in self.joints.iter().zip(q) {
            let axis = unit(&Vector3::from(j.axis)).unwrap_or_else(Vector3::z);
            f = f * j.origin * Frame::rotation(axis_angle(&axis, qi));
        }
        f * self.tip
    }

    /// The model of this chain, exact: its rigid FK equals [`SerialChain::fk`] at every q.
    /// Compliances are zero and the payload empty; gravity points along the root's −z
    /// (ROS convention: z up).
    ///
    /// Errors: not exactly six joints, a non-finite number, a zero axis, or limits out of
    /// order, each naming the joint.
    pub fn to_model(&self) -> Result<RobotModel> {
        self.check()?;
        let (lines, body) = self.axis_lines();
        let tip = body[5] * self.tip;
        let f0 = first_step(&lines[0]);
        let mut prev = f0;
        let mut link = [[0.0; 3]; 6]; // α, a, β of each joint's row
        let mut theta_d_of = [[0.0; 2]; 6];
        let mut frames = [Frame::IDENTITY; 6];
        for i in 0..6 {
            // Frame i−1 → the pre-frame on axis i: Rx(α) Tx(a) Ry(β).
            let pre = prev.frame * link_transform(prev.alpha, prev.a, prev.beta);
            link[i] = [prev.alpha, prev.a, prev.beta];
            frames[i] = if i < 5 {
                prev = next_step(&pre, &lines[i], &lines[i + 1]);
                prev.frame
            } else {
                last_frame(&pre, &lines[5], &tip)
            };
            let (theta, d) = theta_d(&pre, &frames[i]);
            theta_d_of[i] = [theta, d];
        }
        Ok(self.assemble(&f0.frame, &link, &theta_d_of, &frames, &tip, &body))
    }

    /// Refuse what the conversion cannot take, naming the joint.
    fn check(&self) -> Result<()> {
        let bad = |field: String, reason: String| {
            CoreError::model_invalid(ModelKind::Urdf, field, reason)
        };
        if self.joints.len() != 6 {
            let names: Vec<&str> = self.joints.iter().map(|j| j.name.as_str()).collect();
            return Err(bad(
                "joints".into(),
                format!(
                    "trical models six-axis arms: the chain has {} actuated joint(s) ({})",
                    self.joints.len(),
                    names.join(", ")
                ),
            ));
        }
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        for j in &self.joints {
            let o = &j.origin;
            if !finite(o.r.as_slice()) || !finite(o.p.as_slice()) || !finite(&j.com_mm) {
                return Err(bad(
                    format!("joint `{}`", j.name),
                    "a value is not finite".into(),
                ));
            }
            if unit(&Vector3::from(j.axis)).is_none() {
                return Err(bad(
                    format!("joint `{}` axis", j.name),
                    format!("{:?} is not a direction", j.axis),
                ));
            }
            let [lo, hi] = j.limits_deg;
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(bad(
                    format!("joint `{}` limits", j.name),
                    format!("[{lo}, {hi}]° is not an interval"),
                ));
            }
        }
        if !finite(self.tip.r.as_slice()) || !finite(self.tip.p.as_slice()) {
            return Err(bad("tip".into(), "a value is not finite".into()));
        }
        Ok(())
    }

    /// Each axis as a line in the root frame at q = 0, and each body's frame there.
    fn axis_lines(&self) -> ([Line; 6], [Frame; 6]) {
        let mut f = Frame::IDENTITY;
        let mut lines = [Line {
            p: Vector3::zeros(),
            z: Vector3::z(),
        }; 6];
        let mut body = [Frame::IDENTITY; 6];
        for (i, j) in self.joints.iter().enumerate() {
            f = f * j.origin;
            body[i] = f;
            let axis = unit(&Vector3::from(j.axis)).unwrap_or_else(Vector3::z);
            lines[i] = Line {
                p: f.p,
                z: f.r * axis,
            };
        }
        (lines, body)
    }

    /// The model from the frames found: MDH rows, base, tool, masses in the MDH frames.
    fn assemble(
        &self,
        frame0: &Frame,
        link: &[[f64; 3]; 6],
        theta_d: &[[f64; 2]; 6],
        frames: &[Frame; 6],
        tip: &Frame,
        body: &[Frame; 6],
    ) -> RobotModel {
        let joints: [Joint; 6] = std::array::from_fn(|i| {
            let j = &self.joints[i];
            let [theta, d] = theta_d[i];
            let com_root = body[i].transform_point(&Vector3::from(j.com_mm));
            let com = frames[i].inverse().transform_point(&com_root);
            Joint {
                alpha_deg: tidy(link[i][0].to_degrees()),
                a_mm: tidy(link[i][1]),
                beta_deg: tidy(link[i][2].to_degrees()),
                theta_offset_deg: tidy(theta.to_degrees()),
                d_mm: tidy(d),
                compliance_deg_per_nm: 0.0,
                harmonics_deg: [0.0; 4],
                limits_deg: j.limits_deg,
                mass_kg: j.mass_kg,
                com_mm: if j.mass_kg > 0.0 {
                    [tidy(com[0]), tidy(com[1]), tidy(com[2])]
                } else {
                    [0.0; 3]
                },
                max_speed_deg_s: j.max_speed_deg_s,
            }
        });
        RobotModel {
            name: self.name.clone(),
            joints,
            base: FrameSpec::of_frame(frame0),
            tool: FrameSpec::of_frame(&(frames[5].inverse() * *tip)),
            payload: Payload::default(),
            gravity: Gravity::default(),
            identify: None,
        }
    }
}

/// The URDF joint origins of a model's rigid geometry: joint i's frame in link i−1's
/// (link 0 = frame 0) is `Rx(α) Tx(a) Ry(β) Rz(θ offset) Tz(d)` with axis z — exact,
/// because `Rz(q)` commutes with `Tz(d)`. Compliance and transmission errors have no URDF
/// form and are left out.
pub fn urdf_joint_origins(model: &RobotModel) -> [UrdfJointOrigin; 6] {
    std::array::from_fn(|i| {
        let j = &model.joints[i];
        let origin = link_transform(j.alpha_deg.to_radians(), j.a_mm, j.beta_deg.to_radians())
            * Frame::rotation(rot_z(j.theta_offset_deg.to_radians()))
            * Frame::translation(0.0, 0.0, j.d_mm);
        UrdfJointOrigin { origin }
    })
}

impl SerialChain {
    /// The chain a model's rigid geometry describes, as its exported URDF does: frame 0
    /// (the base frame) folded into joint 1's origin, z axes, the tool frame as the tip.
    /// [`SerialChain::to_model`] of it gives the model back when the model is in the
    /// conversion's own frame choices (an imported one).
    pub fn of_model(model: &RobotModel) -> SerialChain {
        let origins = urdf_joint_origins(model);
        let base = model.base.frame();
        let joints = origins
            .iter()
            .zip(&model.joints)
            .enumerate()
            .map(|(i, (o, j))| ChainJoint {
                name: format!("joint_{}", i + 1),
                origin: if i == 0 { base * o.origin } else { o.origin },
                axis: [0.0, 0.0, 1.0],
                limits_deg: j.limits_deg,
                max_speed_deg_s: j.max_speed_deg_s,
                mass_kg: j.mass_kg,
                com_mm: j.com_mm,
            })
            .collect();
        SerialChain {
            name: model.name.clone(),
            joints,
            tip: model.tool.frame(),
        }
    }
}

/// `Rx(α) Tx(a) Ry(β)`: the part of an MDH link before its joint's rotation.
fn link_transform(alpha: f64, a: f64, beta: f64) -> Frame {
    Frame::rotation(rot_x(alpha)) * Frame::translation(a, 0.0, 0.0) * Frame::rotation(rot_y(beta))
}

/// Frame 0: the root frame if axis 1 is parallel to the root's z (then joined to axis 1
/// by the β form), else a frame on axis 1 itself (α0 = a0 = β0 = 0).
fn first_step(l1: &Line) -> LinkStep {
    let ez = Vector3::z();
    if parallel(&ez, &l1.z) {
        let root = Frame::IDENTITY;
        hayati_step(&Vector3::zeros(), &ez, &root.r.column(0).into_owned(), l1)
    } else {
        let foot = l1.p - l1.z * l1.p.dot(&l1.z);
        let x = perpendicular(&l1.z, &[Vector3::x(), Vector3::y()]);
        LinkStep {
            frame: frame_from(foot, x, l1.z),
            alpha: 0.0,
            a: 0.0,
            beta: 0.0,
        }
    }
}

/// Frame i on axis i (`pre` is the pre-frame there, from frame i−1) and its link
/// parameters to axis i+1.
fn next_step(pre: &Frame, li: &Line, next: &Line) -> LinkStep {
    let z = li.z;
    if parallel(&z, &next.z) {
        // d_i = 0: frame i at the pre-frame's origin; x toward where axis i+1 crosses the
        // plane normal to axis i there (the pre-frame's x where they coincide).
        return hayati_step(&pre.p, &z, &pre.r.column(0).into_owned(), next);
    }
    let cross = z.cross(&next.z);
    let n = cross / cross.norm();
    // Closest points: li.p + s z and next.p + t next.z with the joining vector ⟂ both.
    let w = li.p - next.p;
    let b = z.dot(&next.z);
    let (dz, dn) = (z.dot(&w), next.z.dot(&w));
    let den = 1.0 - b * b;
    let s = (b * dn - dz) / den;
    let foot = li.p + z * s;
    let t = (dn - b * dz) / den;
    let other = next.p + next.z * t;
    // x = ±n: the sign that puts the θ offset in (−90°, 90°] (rounding-proof margin).
    let px = pre.r.column(0).into_owned();
    let py = pre.r.column(1).into_owned();
    let theta = n.dot(&py).atan2(n.dot(&px));
    let keep =
        theta > -std::f64::consts::FRAC_PI_2 + 1e-9 && theta <= std::f64::consts::FRAC_PI_2 + 1e-9;
    let x = if keep { n } else { -n };
    let a = (other - foot).dot(&x);
    let a = if a.abs() < INTERSECT_MM { 0.0 } else { a };
    let alpha = cross.dot(&x).atan2(b);
    LinkStep {
        frame: frame_from(foot, x, z),
        alpha,
        a,
        beta: 0.0,
    }
}

/// The β form from a frame at `origin` with z along `z`: x toward the point where `next`
/// crosses the plane normal to z through the origin (`hint` if they meet there), a its
/// distance, α and β the rotations that carry z onto next's direction.
fn hayati_step(
    origin: &Vector3<f64>,
    z: &Vector3<f64>,
    hint: &Vector3<f64>,
    next: &Line,
) -> LinkStep {
    let t = (origin - next.p).dot(z) / next.z.dot(z);
    let cross_at = next.p + next.z * t;
    let v = cross_at - origin;
    let v = v - z * v.dot(z);
    let (x, a) = if v.norm() > INTERSECT_MM {
        (v / v.norm(), v.norm())
    } else {
        (perpendicular(z, &[*hint, Vector3::x(), Vector3::y()]), 0.0)
    };
    let frame = frame_from(*origin, x, *z);
    let zn = frame.r.transpose() * next.z;
    let beta = zn[0].clamp(-1.0, 1.0).asin();
    let alpha = (-zn[1]).atan2(zn[2]);
    LinkStep {
        frame,
        alpha,
        a,
        beta,
    }
}

/// Frame 6: on axis 6 at the foot of the tip's origin, x along the tip's x (or y, z)
/// made perpendicular to the axis.
fn last_frame(pre: &Frame, l6: &Line, tip: &Frame) -> Frame {
    let z = l6.z;
    let foot = pre.p + z * (tip.p - pre.p).dot(&z);
    let x = perpendicular(
        &z,
        &[
            tip.r.column(0).into_owned(),
            tip.r.column(1).into_owned(),
            tip.r.column(2).into_owned(),
        ],
    );
    frame_from(foot, x, z)
}

/// θ offset and d of joint i: the turn about z from the pre-frame's x to frame i's, and
/// the distance along z between their origins.
fn theta_d(pre: &Frame, fi: &Frame) -> (f64, f64) {
    let px = pre.r.column(0).into_owned();
    let py = pre.r.column(1).into_owned();
    let x = fi.r.column(0).into_owned();
    let theta = x.dot(&py).atan2(x.dot(&px));
    let d = (fi.p - pre.p).dot(&pre.r.column(2).into_owned());
    (theta, d)
}

/// A frame from its origin and its x and z axes (orthonormal).
fn frame_from(origin: Vector3<f64>, x: Vector3<f64>, z: Vector3<f64>) -> Frame {
    let y = z.cross(&x);
    Frame::new(Matrix3::from_columns(&[x, y, z]), origin)
}

/// The first of `hints` made perpendicular to `z` that is not along it, normalised.
fn perpendicular(z: &Vector3<f64>, hints: &[Vector3<f64>]) -> Vector3<f64> {
    for h in hints
        .iter()
        .chain([Vector3::x(), Vector3::y(), Vector3::z()].iter())
    {
        let v = h - z * h.dot(z);
        if v.norm() > 1e-6 {
            return v / v.norm();
        }
    }
    Vector3::x()
}

/// Whether two unit directions are within [`PARALLEL_AXES_DEG`] of parallel (either sense).
fn parallel(a: &Vector3<f64>, b: &Vector3<f64>) -> bool {
    a.cross(b).norm() < PARALLEL_AXES_DEG.to_radians().sin()
}

/// `v` normalised, or None for a zero or non-finite vector.
fn unit(v: &Vector3<f64>) -> Option<Vector3<f64>> {
    let n = v.norm();
    (n.is_finite() && n > 1e-12).then(|| v / n)
}

/// The rotation by `angle` about the unit `axis` (Rodrigues).
fn axis_angle(axis: &Vector3<f64>, angle: f64) -> Matrix3<f64> {
    nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_unchecked(*axis), angle).into_inner()
}

/// `x`, with rounding residue below [`ROUNDING_RESIDUE`] written as 0.
fn tidy(x: f64) -> f64 {
    if x.abs() < ROUNDING_RESIDUE { 0.0 } else { x }
}
