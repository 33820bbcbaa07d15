//! The simulated robot's truth: the calibration model's geometry and compliance (a
//! [`Chain`]) plus one seeded realisation of an [`ErrorModel`]'s robot errors — where the
//! TCP really is when the arm stands at given motor-side joints, having approached them
//! from given directions, after a given time of work.
//!
//! The order of the effects, from the motor to the TCP:
//! 1. output joint = motor joint + cyclic errors (1×, 2×, gear harmonic, and the legacy
//!    single harmonic of [`Unmodelled`]) + the lost-motion offset ([`TrueRobot::play_after`]:
//!    the side of the last long motion for a joint whose gravity load is below
//!    [`PRELOAD_NM`], the gear against its loaded flank otherwise);
//! 2. the chain with its joint compliance (the calibration model's own physics);
//! 3. the bending under the gravity moment perpendicular to each joint axis, as small
//!    rotations of everything outboard about the joint origin;
//! 4. thermal growth: every length of the arm scales by `1 + α·ΔT(t)` about the base
//!    origin (uniform expansion of all a, d and the tool scales the TCP position exactly).
//!
//! The CMM's error on the TCP in the tool frame is drawn once into the tool.

use nalgebra::{Rotation3, Vector3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};

use super::Unmodelled;
use super::error_model::ErrorModel;
use crate::chain::{Chain, Joints, Workspace};
use crate::frame::Frame;
use crate::model::RobotModel;

/// Holding torque above which a joint's gear stays against its loaded flank, N·m: the
/// gravity load takes up the play whatever the approach direction (a small arm's joint
/// friction is of this order). Below it the play shows.
pub const PRELOAD_NM: f64 = 5.0;

/// A joint motion longer than this (0.1°) takes up the lost motion on its side; shorter
/// ones (centring steps: a millimetre at the TCP is a few hundredths of a degree) stay
/// within the elastic wind-up.
pub const LOST_MOTION_TRAVEL_RAD: f64 = 0.1 * std::f64::consts::PI / 180.0;

/// One sinusoid of a joint's transmission error: `amplitude · sin(cycles · q + phase)`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Harmonic {
    amplitude: f64,
    cycles: f64,
    phase: f64,
}

impl Harmonic {
    const ZERO: Harmonic = Harmonic {
        amplitude: 0.0,
        cycles: 1.0,
        phase: 0.0,
    };

    fn at(&self, q: f64) -> f64 {
        if self.amplitude == 0.0 {
            0.0
        } else {
            self.amplitude * (self.cycles * q + self.phase).sin()
        }
    }
}

/// The true robot of a simulation (see the module documentation).
#[derive(Debug, Clone)]
pub struct TrueRobot {
    chain: Chain,
    /// Per joint: 1×, 2×, gear, legacy ([`Unmodelled`]); amplitudes in rad.
    harmonics: [[Harmonic; 4]; 6],
    /// Half the lost motion, rad.
    half_lost_motion: [f64; 6],
    /// Bending, rad per N·m.
    bending: [f64; 6],
    /// The warm-up and the expansion.
    thermal: super::error_model::ThermalErrors,
}

/// A normal draw of σ `sigma` (0 when σ is 0; always consumes the stream the same way).
pub(crate) fn normal(rng: &mut StdRng, sigma: f64) -> f64 {
    let z: f64 = Normal::new(0.0, 1.0).map(|n| n.sample(rng)).unwrap_or(0.0);
    if sigma > 0.0 { z * sigma } else { 0.0 }
}

impl TrueRobot {
    /// The calibration model `truth` exactly, without any further error.
    pub fn exact(truth: &RobotModel) -> TrueRobot {
        let none = ErrorModel::none();
        TrueRobot {
            chain: Chain::new(truth),
            harmonics: [[Harmonic::ZERO; 4]; 6],
            half_lost_motion: [0.0; 6],
            bending: [0.0; 6],
            thermal: none.thermal,
        }
    }

    /// `truth` with one seeded realisation of `errors`: random phases for every harmonic,
    /// the TCP's CMM error drawn into the tool.
    pub fn new(truth: &RobotModel, errors: &ErrorModel, seed: u64) -> TrueRobot {
        let mut rng = StdRng::seed_from_u64(seed ^ 0x7E_0E_A7_0B);
        let mut t = TrueRobot::exact(truth);
        let j = &errors.joints;
        let k = errors.scale;
        let phase =
            |rng: &mut StdRng| rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
        for i in 0..6 {
            let parts = [
                (j.cyclic_1x_deg[i], 1.0),
                (j.cyclic_2x_deg[i], 2.0),
                (j.gear_deg[i], j.gear_order[i]),
            ];
            for (h, (amp, cycles)) in parts.into_iter().enumerate() {
                t.harmonics[i][h] = Harmonic {
                    amplitude: (k * amp).to_radians(),
                    cycles,
                    phase: phase(&mut rng),
                };
            }
            t.half_lost_motion[i] = 0.5 * (k * j.lost_motion_deg[i]).to_radians();
            t.bending[i] = (k * errors.links.bending_deg_per_nm[i]).to_radians();
        }
        let s = errors.measurement.tcp_cmm_um * 1e-3;
        let d = Vector3::new(
            normal(&mut rng, s),
            normal(&mut rng, s),
            normal(&mut rng, s),
        );
        t.chain.tool.p += d;
        t.thermal = errors.thermal.clone();
        t
    }

    /// Add (replace) the legacy single cyclic error of [`Unmodelled`].
    pub fn set_unmodelled(&mut self, u: &Unmodelled) {
        for i in 0..6 {
            self.harmonics[i][3] = Harmonic {
                amplitude: u.amplitude[i],
                cycles: u.cycles[i],
                phase: u.phase[i],
            };
        }
    }

    /// The compiled chain (geometry, compliance, limits) of the truth.
    pub fn chain(&self) -> &Chain {
        &self.chain
    }

    /// The payload's mass is now `kg` (weight disks put on or taken off the probe; its
    /// centre of mass stays): the gravity torques, so compliance and bending, follow.
    pub fn set_payload_mass(&mut self, kg: f64) {
        if kg.is_finite() && kg >= 0.0 {
            self.chain.payload_mass = kg;
        }
    }

    /// The lost-motion offsets (output − motor, rad) after the motors moved from `from`
    /// (with offsets `play`) to `to` (rad). A joint holding more than [`PRELOAD_NM`]
    /// against gravity sits on its loaded flank, `−h·sign(τ)` (h: half the lost motion).
    /// A lighter one trails by h behind the direction of its last motion larger than
    /// [`LOST_MOTION_TRAVEL_RAD`]; a smaller motion (a centring step) stays within the
    /// joint's elastic wind-up and keeps the offset it had — the lost motion of a small
    /// arm is hysteresis, not free play, or no centring could converge to 3 µm.
    pub fn play_after(
        &self,
        from: &Joints,
        play: &[f64; 6],
        to: &Joints,
        ws: &mut Workspace,
    ) -> [f64; 6] {
        if self.half_lost_motion.iter().all(|h| *h == 0.0) {
            return [0.0; 6];
        }
        let tau = self.chain.holding_torques(to, ws);
        std::array::from_fn(|i| {
            let h = self.half_lost_motion[i];
            let travel = to[i] - from[i];
            if h == 0.0 {
                0.0
            } else if tau[i].abs() > PRELOAD_NM {
                -h * tau[i].signum()
            } else if travel.abs() > LOST_MOTION_TRAVEL_RAD {
                -h * travel.signum()
            } else {
                play[i]
            }
        })
    }

    /// Output joint angles (rad) with the motors at `q` (rad) and lost-motion offsets
    /// `play` ([`TrueRobot::play_after`]).
    pub fn output_joints(&self, q: &Joints, play: &[f64; 6]) -> Joints {
        std::array::from_fn(|i| {
            let cyclic: f64 = self.harmonics[i].iter().map(|h| h.at(q[i])).sum();
            q[i] + cyclic + play[i]
        })
    }

    /// The true TCP (world frame) with the motors at `q` (rad) and lost-motion offsets
    /// `play`, after `elapsed_s` of robot time. `ws` is scratch space.
    pub fn tcp(&self, q: &Joints, play: &[f64; 6], elapsed_s: f64, ws: &mut Workspace) -> Frame {
        let out = self.output_joints(q, play);
        let tcp = self.chain.fk(&out, ws);
        let mut tcp = self.bent(ws, &tcp);
        let growth = self.thermal.expansion_per_k * self.thermal.rise_at(elapsed_s);
        if growth != 0.0 {
            let o = self.chain.base.p;
            tcp.p = o + (tcp.p - o) * (1.0 + growth);
        }
        tcp
    }

    /// `tcp` after the bending under the gravity moments, from the frames of the last FK
    /// in `ws`. The moment of the weights outboard of joint i about its origin is
    /// `G_i × u` (the notation of [`Chain::torques_from_frames`]); its part along the
    /// joint axis is what compliance models, the rest tilts the outboard arm by
    /// `−bending_i · M⊥` (the weights' own sense: the arm sags).
    fn bent(&self, ws: &Workspace, tcp: &Frame) -> Frame {
        if self.bending.iter().all(|b| *b == 0.0) {
            return *tcp;
        }
        let c = &self.chain;
        let frames = &ws.frames;
        let (mut s, mut mass) = (Vector3::zeros(), 0.0);
        if c.payload_mass != 0.0 {
            s = frames[6].transform_point(&c.payload_com) * c.payload_mass;
            mass = c.payload_mass;
        }
        let (mut rot, mut disp) = (Vector3::zeros(), Vector3::zeros());
        for i in (0..6).rev() {
            let f = &frames[i + 1];
            let l = &c.links[i];
            if l.mass != 0.0 {
                s += f.transform_point(&l.com) * l.mass;
                mass += l.mass;
            }
            if self.bending[i] == 0.0 {
                continue;
            }
            let moment = (s - f.p * mass).cross(&c.up_g) * 1e-3;
            let z = f.r.column(2).into_owned();
            let perp = moment - z * moment.dot(&z);
            let phi = -perp * self.bending[i];
            rot += phi;
            disp += phi.cross(&(tcp.p - f.p));
        }
        let r = Rotation3::new(rot).into_inner() * tcp.r;
        Frame::new(r, tcp.p + disp)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::error_model::ErrorModel;

    use crate::sim::thesis_model as thesis;

    const Q: Joints = [0.3, -1.2, 1.1, 0.4, 0.9, -0.5];

    #[test]
    fn without_errors_it_is_the_calibration_model() {
        let m = thesis();
        let t = TrueRobot::exact(&m);
        let mut ws = Workspace::new();
        let a = t.tcp(&Q, &[0.0; 6], 1e4, &mut ws);
        let b = Chain::new(&m).tcp(&Q);
        assert!((a.p - b.p).norm() < 1e-12);
    }

    #[test]
    fn lost_motion_is_a_play_for_light_joints_and_a_flank_for_loaded_ones() {
        let m = thesis();
        let mut e = ErrorModel::none();
        e.scale = 1.0;
        e.joints.lost_motion_deg = [0.02; 6];
        let t = TrueRobot::new(&m, &e, 3);
        let h = 0.01f64.to_radians();
        let mut ws = Workspace::new();
        let tau = t.chain().holding_torques(&Q, &mut ws);
        let mut from = Q;
        from[0] -= 0.1;
        from[5] += 0.1;
        let play = t.play_after(&from, &[0.0; 6], &Q, &mut ws);
        // A1 carries no gravity torque: it came from below, so it trails by h.
        assert!(tau[0].abs() < PRELOAD_NM);
        assert!((play[0] + h).abs() < 1e-15, "{play:?}");
        // A2 is loaded: on its loaded flank whatever the approach.
        assert!(tau[1].abs() > PRELOAD_NM);
        assert!((play[1] + h * tau[1].signum()).abs() < 1e-15);
        // A6 came from above: it trails by h on the other side, if light.
        if tau[5].abs() < PRELOAD_NM {
            assert!((play[5] - h).abs() < 1e-15);
        }
        // A centring step (shorter than the travel that takes up the play) keeps the offset.
        let mut back = Q;
        back[0] -= 0.5 * LOST_MOTION_TRAVEL_RAD;
        assert_eq!(t.play_after(&Q, &play, &back, &mut ws)[0], play[0]);
        // A long motion back down reverses it.
        back[0] = Q[0] - 0.1;
        assert!((t.play_after(&Q, &play, &back, &mut ws)[0] - h).abs() < 1e-15);
    }

    #[test]
    fn cyclic_errors_are_bounded_by_the_sum_of_their_amplitudes() {
        let m = thesis();
        let mut e = ErrorModel::none();
        e.scale = 2.0;
        e.joints.cyclic_1x_deg = [0.01; 6];
        e.joints.cyclic_2x_deg = [0.005; 6];
        e.joints.gear_deg = [0.002; 6];
        e.joints.gear_order = [31.0; 6];
        let t = TrueRobot::new(&m, &e, 5);
        let bound = (2.0f64 * 0.017).to_radians();
        let mut seen = 0.0f64;
        for k in 0..2000 {
            let q = [f64::from(k) * 0.0031 - 3.0; 6];
            let o = t.output_joints(&q, &[0.0; 6]);
            for i in 0..6 {
                seen = seen.max((o[i] - q[i]).abs());
                assert!((o[i] - q[i]).abs() <= bound + 1e-15);
            }
        }
        // The sum of three sinusoids of random phase reaches well over half the bound.
        assert!(seen > 0.5 * bound, "{seen}");
    }

    #[test]
    fn bending_moves_the_tcp_as_a_finite_rotation_about_the_joint_would() {
        // Only joint 1 bends (the A1 bearing tilt): the TCP moves by φ × (p − o1) with
        // φ = −k · M⊥; check against rotating the whole chain about o1 by the same φ.
        let m = thesis();
        let mut e = ErrorModel::none();
        e.scale = 1.0;
        e.links.bending_deg_per_nm[0] = 1e-3;
        let t = TrueRobot::new(&m, &e, 1);
        let mut ws = Workspace::new();
        let bent = t.tcp(&Q, &[0.0; 6], 0.0, &mut ws);
        let exact = TrueRobot::exact(&m).tcp(&Q, &[0.0; 6], 0.0, &mut ws);
        let o1 = ws.frames[1].p;
        let d = bent.p - exact.p;
        // The displacement is perpendicular to the lever and to A1's axis component.
        assert!(d.norm() > 1e-3, "{d}");
        assert!(d.dot(&(exact.p - o1)).abs() < 1e-6 * d.norm() * (exact.p - o1).norm() + 1e-9);
    }

    #[test]
    fn thermal_growth_scales_the_tcp_about_the_base() {
        let m = thesis();
        let mut e = ErrorModel::none();
        e.thermal.expansion_per_k = 1e-4;
        e.thermal.warmup_k = 2.0;
        e.thermal.time_constant_s = 10.0;
        let t = TrueRobot::new(&m, &e, 1);
        let mut ws = Workspace::new();
        let cold = t.tcp(&Q, &[0.0; 6], 0.0, &mut ws);
        let warm = t.tcp(&Q, &[0.0; 6], 1e6, &mut ws);
        let o = Chain::new(&m).base.p;
        let want = (cold.p - o).norm() * 2e-4;
        assert!(((warm.p - cold.p).norm() - want).abs() < 1e-9);
    }
}
