//! The compiled kinematic chain and forward kinematics.
//!
//! A [`Chain`] is the immutable, radian form of a [`RobotModel`] with the constant part of
//! each link transform precomputed; a [`Workspace`] is the scratch space one evaluation
//! writes (all link frames, the torques). The split is Pinocchio's model/data: the hot
//! loops of planning and identification reuse one workspace and allocate nothing.
//!
//! Link i (MDH, thesis eq. 3.3): `T = Rx(α) Tx(a) Ry(β) Rz(θ) Tz(d)`. Since `Rz` leaves the
//! z axis alone, this is `[R_αβ Rz(θ) | a·x̂ + d·R_αβ ẑ]` with `R_αβ = Rx(α) Ry(β)` constant:
//! one `sin_cos` per joint and evaluation.

use nalgebra::{Matrix3, Vector3};

use crate::frame::{Frame, rot_x, rot_y};
use crate::model::{RobotModel, STANDARD_GRAVITY};

/// Joint values, rad (`q_i` of the model is KUKA's `A_i`).
pub type Joints = [f64; 6];

/// One compiled MDH link.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Link {
    /// `Rx(α) Ry(β)`.
    pub r_ab: Matrix3<f64>,
    /// The constant translation `a·x̂ + d·R_αβ ẑ`, mm.
    pub p: Vector3<f64>,
    /// θ offset, rad.
    pub offset: f64,
    /// Compliance, rad per N·m.
    pub compliance: f64,
    /// Transmission error `[s1, c1, s2, c2]`, rad (see [`Link::joint_angle`]).
    pub harmonics: [f64; 4],
    /// α_{i-1}, rad.
    pub alpha: f64,
    /// a_{i-1}, mm.
    pub a: f64,
    /// β_{i-1}, rad.
    pub beta: f64,
    /// d_i, mm.
    pub d: f64,
    /// Link mass, kg.
    pub mass: f64,
    /// Centre of mass in the link frame, mm.
    pub com: Vector3<f64>,
}

impl Link {
    /// A massless, rigid link of the given geometry (rad, mm) with zero offset.
    pub fn new(alpha: f64, a: f64, beta: f64, d: f64) -> Link {
        let r_ab = rot_x(alpha) * rot_y(beta);
        Link {
            r_ab,
            p: Vector3::new(a, 0.0, 0.0) + r_ab.column(2) * d,
            offset: 0.0,
            compliance: 0.0,
            harmonics: [0.0; 4],
            alpha,
            a,
            beta,
            d,
            mass: 0.0,
            com: Vector3::zeros(),
        }
    }

    /// The link transform for joint angle `theta` (rad, offset and deflection included),
    /// given its sine and cosine.
    #[inline]
    pub fn transform_sc(&self, s: f64, c: f64) -> Frame {
        let c0 = self.r_ab.column(0);
        let c1 = self.r_ab.column(1);
        let x = c0 * c + c1 * s;
        let y = c1 * c - c0 * s;
        Frame {
            r: Matrix3::from_columns(&[x, y, self.r_ab.column(2).into_owned()]),
            p: self.p,
        }
    }

    /// The undeflected joint angle θ of reading `q` (rad): `q + offset + h(q)` with
    /// `h(q) = s1 sin q + c1 cos q + s2 sin 2q + c2 cos 2q`.
    #[inline]
    pub fn joint_angle(&self, q: f64) -> f64 {
        let h = self.harmonics;
        if h == [0.0; 4] {
            return q + self.offset;
        }
        let (s, c) = q.sin_cos();
        q + self.offset + h[0] * s + h[1] * c + h[2] * 2.0 * s * c + h[3] * (c * c - s * s)
    }

    /// dθ/dq of [`Link::joint_angle`]: `1 + h'(q)`.
    #[inline]
    pub fn joint_angle_rate(&self, q: f64) -> f64 {
        let h = self.harmonics;
        let (s, c) = q.sin_cos();
        1.0 + h[0] * c - h[1] * s + 2.0 * h[2] * (c * c - s * s) - 4.0 * h[3] * s * c
    }

    /// The basis function of transmission term `k` (0..4: sin q, cos q, sin 2q, cos 2q):
    /// ∂θ/∂(coefficient k).
    #[inline]
    pub fn harmonic_basis(q: f64, k: usize) -> f64 {
        match k {
            0 => q.sin(),
            1 => q.cos(),
            2 => (2.0 * q).sin(),
            _ => (2.0 * q).cos(),
        }
    }

    /// The reading `q` of undeflected joint angle `theta` (rad): the inverse of
    /// [`Link::joint_angle`], by fixed-point iteration (|h'| ≤ 6·`MAX_HARMONIC_DEG` in rad
    /// < 0.11, so each step gains at least a digit).
    pub fn reading_of(&self, theta: f64) -> f64 {
        let mut q = theta - self.offset;
        if self.harmonics == [0.0; 4] {
            return q;
        }
        for _ in 0..30 {
            let next = q - (self.joint_angle(q) - theta);
            let done = (next - q).abs() < 1e-15;
            q = next;
            if done {
                break;
            }
        }
        q
    }

    /// The link transform for joint angle `theta` (rad).
    #[inline]
    pub fn transform(&self, theta: f64) -> Frame {
        let (s, c) = theta.sin_cos();
        self.transform_sc(s, c)
    }
}

/// sin and cos of θ + δ from those of θ, for the small compliance deflections δ: the
/// angle-addition formulas with δ's sine and cosine from their Taylor series (exact to
/// rounding for |δ| < 0.01 rad, the next terms being below 1e-20), which saves FK's second
/// pass its six `sin_cos` calls. Larger δ fall back to `sin_cos` of the new angle.
#[inline]
fn shift_sin_cos((s, c): (f64, f64), delta: f64, theta_new: f64) -> (f64, f64) {
    if delta.abs() >= 0.01 {
        return theta_new.sin_cos();
    }
    // Taylor coefficients as products (a division costs as much as a dozen multiplies).
    const S3: f64 = -1.0 / 6.0;
    const S5: f64 = 1.0 / 120.0;
    const S7: f64 = -1.0 / 5040.0;
    const C2: f64 = -0.5;
    const C4: f64 = 1.0 / 24.0;
    const C6: f64 = -1.0 / 720.0;
    let d2 = delta * delta;
    let sd = delta * (1.0 + d2 * (S3 + d2 * (S5 + d2 * S7)));
    let cd = 1.0 + d2 * (C2 + d2 * (C4 + d2 * C6));
    (s * cd + c * sd, c * cd - s * sd)
}

/// The compiled robot: what FK, IK and the gravity model read.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chain {
    /// The six links.
    pub links: [Link; 6],
    /// World → base frame F0.
    pub base: Frame,
    /// Flange F6 → TCP.
    pub tool: Frame,
    /// The base frame's ZYX angles (alpha, beta, gamma), rad.
    pub base_zyx: [f64; 3],
    /// The tool frame's ZYX angles, rad.
    pub tool_zyx: [f64; 3],
    /// Payload mass, kg.
    pub payload_mass: f64,
    /// Payload centre of mass in F6, mm.
    pub payload_com: Vector3<f64>,
    /// Weight per kilogram in the world frame: `g · world_up`, N/kg (gravity's reaction).
    pub up_g: Vector3<f64>,
    /// Joint limits, rad.
    pub limits: [[f64; 2]; 6],
    /// Whether any compliance is non-zero (else FK skips its second pass).
    pub has_compliance: bool,
    /// Whether any joint has a transmission error (else θ = q + offset is taken directly,
    /// and IK is analytic where the geometry allows).
    pub has_harmonics: bool,
}

/// Scratch space of one FK evaluation.
#[derive(Debug, Clone, Copy)]
pub struct Workspace {
    /// World frames of F0 (base) .. F6 (flange), after compliance.
    pub frames: [Frame; 7],
    /// The TCP in the world frame, after compliance.
    pub tcp: Frame,
    /// Holding torques τ_i, N·m, evaluated on the undeflected chain.
    pub tau: [f64; 6],
    /// The joint angles θ_i actually used (q + offset + c·τ), rad.
    pub theta: [f64; 6],
    /// sin and cos of `theta`.
    sc: [(f64, f64); 6],
}

impl Default for Workspace {
    fn default() -> Self {
        Self::new()
    }
}

impl Workspace {
    /// A fresh workspace.
    pub fn new() -> Self {
        Self {
            frames: [Frame::IDENTITY; 7],
            tcp: Frame::IDENTITY,
            tau: [0.0; 6],
            theta: [0.0; 6],
            sc: [(0.0, 1.0); 6],
        }
    }
}

impl Chain {
    /// Compile a (validated) model.
    pub fn new(model: &RobotModel) -> Chain {
        let links = std::array::from_fn(|i| {
            let j = &model.joints[i];
            let mut link = Link::new(
                j.alpha_deg.to_radians(),
                j.a_mm,
                j.beta_deg.to_radians(),
                j.d_mm,
            );
            link.offset = j.theta_offset_deg.to_radians();
            link.compliance = j.compliance_deg_per_nm.to_radians();
            link.harmonics = j.harmonics_deg.map(f64::to_radians);
            link.mass = j.mass_kg;
            link.com = Vector3::from(j.com_mm);
            link
        });
        let zyx = |f: &crate::model::FrameSpec| f.zyx_deg.map(f64::to_radians);
        let up = Vector3::from(model.gravity.world_up);
        let up = up / up.norm();
        Chain {
            links,
            base: model.base.frame(),
            tool: model.tool.frame(),
            base_zyx: zyx(&model.base),
            tool_zyx: zyx(&model.tool),
            payload_mass: model.payload.mass_kg,
            payload_com: Vector3::from(model.payload.com_mm),
            up_g: up * STANDARD_GRAVITY,
            limits: model.limits_rad(),
            has_compliance: model.joints.iter().any(|j| j.compliance_deg_per_nm != 0.0),
            has_harmonics: model.joints.iter().any(|j| j.harmonics_deg != [0.0; 4]),
        }
    }

    /// Forward kinematics with compliance: fills `ws` (frames, torques, θ) and returns the
    /// TCP in the world frame.
    ///
    /// The torques are evaluated on the undeflected chain and the deflection `c·τ` added
    /// once (the rule of `docs/formats.md`).
    pub fn fk(&self, q: &Joints, ws: &mut Workspace) -> Frame {
        self.undeflected_torques(q, ws);
        if self.has_compliance {
            let mut first = 6;
            for i in 0..6 {
                let delta = self.links[i].compliance * ws.tau[i];
                if delta != 0.0 {
                    first = first.min(i);
                    ws.theta[i] += delta;
                    ws.sc[i] = shift_sin_cos(ws.sc[i], delta, ws.theta[i]);
                }
            }
            // Frames before the first deflected joint are unchanged (c1 = 0 typically).
            self.chain_frames_from(ws, first);
        }
        ws.tcp
    }

    /// The TCP of `q` when only the pose is wanted: [`Chain::fk`] for a model with
    /// compliance (the deflection needs the torques); for a rigid model the frames alone,
    /// without the torque pass, which a rigid model's pose does not depend on. Fills
    /// `ws.frames`, `ws.tcp` and `ws.theta`; `ws.tau` is left as it was (callers that
    /// need the torques call [`Chain::fk`], as the identification Jacobian does for the
    /// compliance columns of a rigid nominal model).
    #[inline]
    pub fn pose(&self, q: &Joints, ws: &mut Workspace) -> Frame {
        if self.has_compliance {
            return self.fk(q, ws);
        }
        self.set_angles(q, ws);
        self.chain_frames(ws);
        ws.tcp
    }

    /// The TCP of `q` (convenience wrapper of [`Chain::fk`] with a local workspace).
    pub fn tcp(&self, q: &Joints) -> Frame {
        let mut ws = Workspace::new();
        self.fk(q, &mut ws)
    }

    /// Chain the link transforms from the sines and cosines in `ws.sc`: every link frame
    /// and the TCP, in the world frame.
    #[inline]
    fn chain_frames(&self, ws: &mut Workspace) {
        ws.frames[0] = self.base;
        self.chain_frames_from(ws, 0);
    }

    /// [`Chain::chain_frames`] from link `first` on, the frames before it kept.
    #[inline]
    fn chain_frames_from(&self, ws: &mut Workspace, first: usize) {
        let mut t = ws.frames[first];
        for i in first..6 {
            let (s, c) = ws.sc[i];
            t = t * self.links[i].transform_sc(s, c);
            ws.frames[i + 1] = t;
        }
        ws.tcp = t * self.tool;
    }

    /// Whether any joint has a transmission error (then IK is numerical).
    pub fn has_harmonics(&self) -> bool {
        self.has_harmonics
    }

    /// Holding torques τ (N·m) of `q`: what each joint must exert to hold the arm still
    /// against gravity, payload included, on the undeflected chain. Fills `ws` with the
    /// undeflected frames.
    pub fn holding_torques(&self, q: &Joints, ws: &mut Workspace) -> [f64; 6] {
        self.undeflected_torques(q, ws);
        ws.tau
    }

    /// θ = q + offset + h(q), its sines and cosines, the undeflected frames and their τ,
    /// into `ws`.
    #[inline]
    fn undeflected_torques(&self, q: &Joints, ws: &mut Workspace) {
        self.set_angles(q, ws);
        self.chain_frames(ws);
        ws.tau = self.torques_from_frames(&ws.frames);
    }

    /// θ = q + offset + h(q) and its sines and cosines, into `ws`.
    #[inline]
    fn set_angles(&self, q: &Joints, ws: &mut Workspace) {
        for i in 0..6 {
            let l = &self.links[i];
            ws.theta[i] = if self.has_harmonics {
                l.joint_angle(q[i])
            } else {
                q[i] + l.offset
            };
            ws.sc[i] = ws.theta[i].sin_cos();
        }
    }

    /// The static Newton–Euler pass of thesis §3.5 (eqs. 3.38–3.46 with q̇ = q̈ = 0 and the
    /// base accelerated upward by g, eq. 3.47): from the flange inward, accumulate the
    /// weight carried and its moment about each joint origin; τ_i is that moment on the
    /// joint axis z_i. Written in the world frame because FK has the world frames at hand
    /// (measured faster than Craig's link-frame form, which must rotate f and n per link).
    pub fn torques_from_frames(&self, frames: &[Frame; 7]) -> [f64; 6] {
        // With S_i = Σ_{k≥i} m_k c_k and M_i = Σ_{k≥i} m_k over the links outboard of joint
        // i (payload on link 6), the moment of their weights about o_i is
        // G_i × u with G_i = S_i − M_i o_i and u = g·up, so τ_i = z_i·(G_i × u)
        // = G_i·(u × z_i): two suffix sums and one triple product per joint.
        let mut tau = [0.0; 6];
        let mut s = Vector3::zeros();
        let mut mass = 0.0;
        if self.payload_mass != 0.0 {
            s = frames[6].transform_point(&self.payload_com) * self.payload_mass;
            mass = self.payload_mass;
        }
        for i in (0..6).rev() {
            let f = &frames[i + 1];
            let l = &self.links[i];
            if l.mass != 0.0 {
                s += f.transform_point(&l.com) * l.mass;
                mass += l.mass;
            }
            let g = s - f.p * mass;
            tau[i] = g.dot(&self.up_g.cross(&f.r.column(2))) * 1e-3;
        }
        tau
    }

    /// The geometric Jacobian (6×6, rows: linear mm/rad then angular rad/rad) of the TCP
    /// with respect to θ, from the frames of the last [`Chain::fk`] in `ws`, world frame.
    pub fn geometric_jacobian(&self, ws: &Workspace) -> nalgebra::Matrix6<f64> {
        let mut j = nalgebra::Matrix6::zeros();
        let p = ws.tcp.p;
        for i in 0..6 {
            let f = &ws.frames[i + 1];
            let z = f.r.column(2).into_owned();
            let v = z.cross(&(p - f.p));
            for k in 0..3 {
                j[(k, i)] = v[k];
                j[(k + 3, i)] = z[k];
            }
        }
        j
    }

    /// Whether `q` lies inside the joint limits (inclusive).
    pub fn within_limits(&self, q: &Joints) -> bool {
        q.iter()
            .zip(&self.limits)
            .all(|(v, l)| *v >= l[0] && *v <= l[1])
    }
}

#[cfg(test)]
mod tests {
    use super::shift_sin_cos;

    #[test]
    fn shifted_sin_cos_equals_direct_evaluation() {
        for k in 0..2000 {
            let theta = -7.0 + k as f64 * 0.007;
            let delta = ((k as f64) * 0.37).sin() * 0.0099;
            let (s, c) = shift_sin_cos(theta.sin_cos(), delta, theta + delta);
            let (s2, c2) = (theta + delta).sin_cos();
            assert!(
                (s - s2).abs() < 1e-15 && (c - c2).abs() < 1e-15,
                "{theta} {delta}"
            );
        }
        // Large deflections take the direct path.
        let (s, c) = shift_sin_cos((0.0, 1.0), 0.5, 0.5);
        assert_eq!((s, c), 0.5f64.sin_cos());
    }
}
