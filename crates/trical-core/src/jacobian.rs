//! The identification Jacobian: derivatives of the predicted point `T_world_tcp(q)·r` with
//! respect to every model parameter, analytically.
//!
//! Every parameter is an elementary motion somewhere in the chain
//! `B · Π Rx(α) Tx(a) Ry(β) Rz(θ) Tz(d) · Tool`: a rotation about a known axis through a
//! known point, or a translation along a known axis, of everything after it. A rotation ω
//! through o moves the point P by `ω × (P − o)`, a translation v by `v`.
//!
//! Compliance makes θ_j = q_j + offset_j + c_j·τ_j(ρ), and τ depends on the geometry: a
//! geometric parameter also turns every compliant joint by `c_j·∂τ_j/∂ρ`. That term is
//! computed exactly from the undeflected chain (where τ is evaluated): the same motion
//! applied to the link frames and centres of mass it moves, in closed form below. The
//! derivative with respect to c_j itself is `τ_j · ∂P/∂θ_j`.
//!
//! Units inside: mm per mm, mm per rad, mm per (rad/N·m).

use nalgebra::Vector3;

use crate::chain::{Chain, Joints, Workspace};
use crate::frame::Frame;
use crate::params::{ParamId, ParamKind};

mod columns;

pub use columns::{BatchPoses, RigidColumns};
use columns::{Column, Framed};

/// Scratch space of the Jacobian (a FK workspace plus the undeflected frames).
#[derive(Debug, Clone, Copy)]
pub struct JacobianWorkspace {
    /// The deflected evaluation (frames, τ, θ).
    pub fk: Workspace,
    rigid: [Frame; 7],
    /// Σ_{k ≥ j} m_k c_k (world, kg·mm) for j = 1..6 (index j − 1), payload in link 6.
    mass_moment: [Vector3<f64>; 6],
    /// Σ_{k ≥ j} m_k, kg.
    mass_sum: [f64; 6],
    /// Per joint j (undeflected): the quantities ∂τ_j/∂(motion) is made of (see
    /// `torque_derivative`): z_j, z_j × (G_j × g), z_j·G_j, G_j·g, g × z_j.
    joint_terms: [JointTerms; 6],
}

/// Per-joint precomputed terms of the torque derivative.
#[derive(Debug, Clone, Copy, Default)]
struct JointTerms {
    z: Vector3<f64>,
    z_x_gxg: Vector3<f64>,
    z_dot_g: f64,
    gj_dot_g: f64,
    g_x_z: Vector3<f64>,
}

impl Default for JacobianWorkspace {
    fn default() -> Self {
        Self::new()
    }
}

impl JacobianWorkspace {
    /// A fresh workspace.
    pub fn new() -> Self {
        Self {
            fk: Workspace::new(),
            rigid: [Frame::IDENTITY; 7],
            mass_moment: [Vector3::zeros(); 6],
            mass_sum: [0.0; 6],
            joint_terms: [JointTerms::default(); 6],
        }
    }
}

/// An elementary motion of part of the chain.
#[derive(Clone, Copy)]
enum Motion {
    /// Rotation about unit axis `w` through point `o`.
    Rot { w: Vector3<f64>, o: Vector3<f64> },
    /// Translation along unit axis `v`.
    Trans { v: Vector3<f64> },
}

impl Motion {
    #[inline]
    fn moves(&self, p: &Vector3<f64>) -> Vector3<f64> {
        match self {
            Motion::Rot { w, o } => w.cross(&(p - o)),
            Motion::Trans { v } => *v,
        }
    }
}

impl Chain {
    /// The predicted world point `T_world_tcp(q)·r` (mm) and its derivative with respect to
    /// each parameter of `params` (internal units), written to `out[k]`. Allocation-free.
    ///
    /// `out` must have `params.len()` entries.
    pub fn point_jacobian(
        &self,
        q: &Joints,
        r: &Vector3<f64>,
        params: &[ParamId],
        jw: &mut JacobianWorkspace,
        out: &mut [[f64; 3]],
    ) -> Vector3<f64> {
        debug_assert_eq!(out.len(), params.len());
        // Undeflected frames (τ lives there), then the deflected evaluation.
        if self.has_compliance {
            self.holding_torques(q, &mut jw.fk);
            jw.rigid = jw.fk.frames;
            self.prepare_mass_moments(jw);
        }
        // The torques are read by the compliance columns (τ_j ∂P/∂θ_j); without those a
        // rigid model's pose needs no torque pass.
        // (`pose` is `fk` itself for a model with compliance: the parameter list is only
        // read for a rigid one.)
        let rigid_pose =
            !self.has_compliance && !params.iter().any(|p| matches!(p.kind(), ParamKind::C(_)));
        let tcp = if rigid_pose {
            self.pose(q, &mut jw.fk)
        } else {
            self.fk(q, &mut jw.fk)
        };
        let p = tcp.transform_point(r);
        let d = &jw.fk.frames;
        let tool_world = d[6] * self.tool;
        // ∂P/∂θ_j on the deflected chain.
        let dp_dtheta: [Vector3<f64>; 6] = std::array::from_fn(|j| {
            let f = &d[j + 1];
            f.r.column(2).cross(&(p - f.p))
        });
        let deflected = Framed {
            frames: d,
            tcp: &tool_world,
        };
        // The undeflected chain's tool frame is only read by tool parameters, which move
        // no link: any tool frame will do there.
        let undeflected = Framed {
            frames: &jw.rigid,
            tcp: &tool_world,
        };
        for (k, &param) in params.iter().enumerate() {
            let column = Column::of(self, param);
            let mut col = match param.kind() {
                ParamKind::C(j) => dp_dtheta[j] * jw.fk.tau[j],
                _ => column.motion(&deflected).moves(&p),
            };
            if self.has_compliance && !matches!(param.kind(), ParamKind::C(_) | ParamKind::Tool(_))
            {
                let m = column.motion(&undeflected);
                let dtau = self.torque_derivative(jw, &m, column.first);
                for j in 0..6 {
                    let c = self.links[j].compliance;
                    if c != 0.0 {
                        col += dp_dtheta[j] * (c * dtau[j]);
                    }
                }
            }
            out[k] = column.scaled(col, q);
        }
        p
    }

    /// Suffix sums of mass and mass moment over the undeflected frames in `jw.rigid`, and
    /// the per-joint terms of the torque derivative.
    fn prepare_mass_moments(&self, jw: &mut JacobianWorkspace) {
        let f = &jw.rigid;
        let g = self.up_g;
        let mut s = f[6].transform_point(&self.payload_com) * self.payload_mass;
        let mut m = self.payload_mass;
        for i in (0..6).rev() {
            let l = &self.links[i];
            s += f[i + 1].transform_point(&l.com) * l.mass;
            m += l.mass;
            jw.mass_moment[i] = s;
            jw.mass_sum[i] = m;
            // G_j = Σ_{k≥j} m_k (c_k − o_j), τ_j = z_j·(G_j × g).
            let z = f[i + 1].r.column(2).into_owned();
            let gj = s - f[i + 1].p * m;
            jw.joint_terms[i] = JointTerms {
                z,
                z_x_gxg: z.cross(&gj.cross(&g)),
                z_dot_g: z.dot(&gj),
                gj_dot_g: gj.dot(&g),
                g_x_z: g.cross(&z),
            };
        }
    }

    /// ∂τ_j (N·m per unit motion) when `motion` moves links `first..=6` of the undeflected
    /// chain: joints that move along turn with it, joints before it see their load move.
    ///
    /// With G_j = Σ_{k≥j} m_k (c_k − o_j) and τ_j = z_j·(G_j × g), a rotation ω of joint j
    /// and everything outboard gives `δτ_j = (ω × z_j)·(G_j × g) + z_j·((ω·g) G_j − ω (G_j·g))`;
    /// for a joint inboard of the motion only the load moves: `δτ_j = z_j·((ω·g) H − ω (H·g))`
    /// with H the mass moment of the moving part about the rotation's point, or
    /// `z_j·(v × g)·m` for a translation v of a moving mass m.
    fn torque_derivative(&self, jw: &JacobianWorkspace, motion: &Motion, first: usize) -> [f64; 6] {
        let g = self.up_g;
        let mut out = [0.0; 6];
        if first > 6 {
            return out;
        }
        match motion {
            Motion::Rot { w, o } => {
                let wg = w.dot(&g);
                let h = jw.mass_moment[first - 1] - o * jw.mass_sum[first - 1];
                let hg = h.dot(&g);
                for j in 1..=6 {
                    if self.links[j - 1].compliance == 0.0 {
                        continue;
                    }
                    let t = &jw.joint_terms[j - 1];
                    let zw = t.z.dot(w);
                    out[j - 1] = if j >= first {
                        w.dot(&t.z_x_gxg) + t.z_dot_g * wg - zw * t.gj_dot_g
                    } else {
                        t.z.dot(&h) * wg - zw * hg
                    } * 1e-3;
                }
            }
            Motion::Trans { v } => {
                let mass = jw.mass_sum[first - 1];
                for j in 1..first {
                    if self.links[j - 1].compliance == 0.0 {
                        continue;
                    }
                    out[j - 1] = v.dot(&jw.joint_terms[j - 1].g_x_z) * mass * 1e-3;
                }
            }
        }
        out
    }
}

impl Chain {
    /// The 6×6 Jacobian of the TCP twist (rows: linear mm/rad, then angular rad/rad, world
    /// frame) with respect to the joint readings q, compliance included:
    /// `J_geo(θ) · (I + C ∂τ/∂q)`, since θ = q + offset + C τ(q). Evaluates FK into `jw.fk`.
    ///
    /// Near a singularity the small coupling term matters: without it a Newton iteration
    /// converges only linearly, at a rate the near-singular J amplifies.
    pub fn joint_jacobian(&self, q: &Joints, jw: &mut JacobianWorkspace) -> nalgebra::Matrix6<f64> {
        let mut coupling = nalgebra::Matrix6::<f64>::identity();
        if self.has_compliance {
            self.holding_torques(q, &mut jw.fk);
            jw.rigid = jw.fk.frames;
            self.prepare_mass_moments(jw);
            for j in 0..6 {
                let f = &jw.rigid[j + 1];
                let m = Motion::Rot {
                    w: f.r.column(2).into_owned(),
                    o: f.p,
                };
                let dtau = self.torque_derivative(jw, &m, j + 1);
                for i in 0..6 {
                    coupling[(i, j)] += self.links[i].compliance * dtau[i];
                }
            }
        }
        // θ = q + offset + h(q) + C τ(θ_undeflected): the chain rule through h scales
        // column j by dθ_j/dq_j.
        if self.has_harmonics {
            for j in 0..6 {
                let rate = self.links[j].joint_angle_rate(q[j]);
                coupling.column_mut(j).scale_mut(rate);
            }
        }
        self.fk(q, &mut jw.fk);
        self.geometric_jacobian(&jw.fk) * coupling
    }
}

#[cfg(test)]
mod frames_tests {
    use super::*;
    use crate::simd::{self, Isa};
    use crate::test_models::shipped as model;

    /// Every rigid parameter: geometry, β, base, tool and transmission-error terms.
    fn rigid_params() -> Vec<ParamId> {
        ParamId::all()
            .filter(|p| !matches!(p.kind(), ParamKind::C(_)))
            .collect()
    }

    #[test]
    fn the_jacobian_from_batch_frames_is_the_jacobian_of_the_chain() {
        // A rigid KR6 with a tool offset, β's and transmission errors, and the UR5e:
        // the columns from each instruction set's frames and Jacobian kernel (its
        // lanes for two blocks of poses, the scalar path for the ninth) against
        // point_jacobian's own forward kinematics, to 1e-9 mm per unit.
        let mut kr6 = model("kr6-r700-sixx.toml");
        kr6.tool.xyz_mm = [5.0, -3.0, 120.0];
        kr6.tool.zyx_deg = [10.0, -5.0, 3.0];
        for (i, j) in kr6.joints.iter_mut().enumerate() {
            j.beta_deg = 0.01 * i as f64;
            j.harmonics_deg = [0.01, -0.02 * i as f64, 0.005, 0.003];
        }
        let params = rigid_params();
        let r = Vector3::new(1.5, -2.0, 30.0);
        for m in [kr6, model("ur5e.toml")] {
            let chain = Chain::new(&m);
            assert!(!chain.has_compliance);
            let qs: Vec<Joints> = (0..9)
                .map(|k| std::array::from_fn(|i| 0.3 * (k as f64 - 4.0) + 0.2 * i as f64))
                .collect();
            let n = qs.len();
            // A point and a weight of each pose's own.
            let rs: Vec<Vector3<f64>> = (0..n).map(|k| r * (1.0 + 0.1 * k as f64)).collect();
            let weights: Vec<f64> = (0..n).map(|k| 1.0 / (0.01 + 0.002 * k as f64)).collect();
            let mut jw = JacobianWorkspace::new();
            let mut want = vec![[0.0; 3]; params.len()];
            let columns = RigidColumns::new(&chain, &params).expect("rigid");
            for isa in Isa::available() {
                let mut buf = vec![0.0; simd::frames_len(n)];
                simd::frames(&chain, &qs, &mut buf, isa);
                let mut points = vec![Vector3::zeros(); n];
                let mut got = vec![0.0; 3 * n * params.len()];
                let poses = BatchPoses {
                    frames: &buf,
                    qs: &qs,
                    rs: &rs,
                    weights: &weights,
                    isa,
                };
                columns.jacobian_into(&poses, &mut points, &mut got);
                for (k, q) in qs.iter().enumerate() {
                    let p_want = chain.point_jacobian(q, &rs[k], &params, &mut jw, &mut want);
                    assert!((p_want - points[k]).norm() < 1e-9, "{}: point", isa.name());
                    for (c, col) in want.iter().enumerate() {
                        for a in 0..3 {
                            let g = got[c * 3 * n + 3 * k + a];
                            assert!(
                                (g - col[a] * weights[k]).abs() < 1e-9 * weights[k],
                                "{} {}: {} vs {}",
                                isa.name(),
                                params[c].name(),
                                g,
                                col[a] * weights[k]
                            );
                        }
                    }
                }
            }
        }
    }
}
