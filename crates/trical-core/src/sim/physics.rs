//! The simulated cell's physics, once: the true robot, where the arm really stands after
//! a motion (the robot's repeatability), how long the motion took, and what the TriCal
//! probe reads there. Pure and deterministic: everything random is drawn from the seed.
//!
//! Why one place: the in-process cell (`trical_io::sim::in_process`) and the cell on the
//! real protocols (`trical_io::sim::loopback`, behind the virtual KUKA controller and the
//! virtual Sylvac indicators) wrap this same type, so for the same seed and the same
//! commands they report the same joints and the same readings, and an extension of the
//! error model (cyclic errors, backlash, thermal drift) is written here and nowhere else.
//!
//! The model, in degrees like the controller's `$AXIS_ACT`:
//! - the arm moves to the commanded joints (PTP), or by the commanded step from where it
//!   actually stands (a relative move), within a small motion jitter (uniform,
//!   ±`jitter_deg`): `joints_actual`;
//! - it settles slightly differently each time and the encoders do not see it: what the
//!   controller reports is the actual joints minus an error ε ~ N(0, σ) per joint, drawn
//!   anew after every motion (`joints_reported`; σ is the robot's repeatability);
//! - the true model (with its [`Unmodelled`] errors) maps the actual joints to the actual
//!   TCP; the probe touches the artifact ball nearest its TCP and reads that ball's centre
//!   in the TCP frame ([`ProbeModel::readings`]), with a reading noise drawn once per
//!   standstill (repeated reads at rest agree, as a Sylvac's display does);
//! - a motion takes the slowest axis's travel at its `max_speed_deg_s` (100 °/s when the
//!   model gives none) scaled by 100/velocity %, plus a settle time.

use nalgebra::Vector3;
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, Normal};

use super::error_model::ErrorModel;
use super::true_robot::{TrueRobot, normal};
use super::{ProbeModel, Unmodelled};
use crate::artifact::Artifact;
use crate::chain::{Chain, Workspace};
use crate::frame::Frame;
use crate::jacobian::JacobianWorkspace;
use crate::model::RobotModel;

/// The KUKA home pose the simulated arm starts at unless told otherwise, degrees.
pub const HOME_DEG: [f64; 6] = [0.0, -90.0, 90.0, 0.0, 45.0, 0.0];

/// Axis speed assumed when the model gives none, deg/s (a slow, safe figure).
pub const DEFAULT_SPEED_DEG_S: f64 = 100.0;

/// Cell time of one centring cycle beyond its motion and settle, s: sending the relative
/// move through the controller, its start and exact stop, and the indicators' dwell
/// before the PC reads them. The thesis gives the whole auto-centring as "30 seconds on
/// the average" (§2.5); its simulated protocol takes 3.5 cycles per pose (`trical demo
/// --thesis`, seeds 1–5: 286, 289, 264, 289, 274 moves for 80 poses), each with about
/// 0.35 s of motion and settle, so a cycle costs 30 / 3.5 − 0.35 ≈ 8 s. It is charged in
/// the simulated cell's clock (the thermal warm-up runs on it) and in the plan's
/// cell-time estimate alike.
pub const CENTRING_CYCLE_S: f64 = 8.0;

/// Settings of the physics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhysicsOptions {
    /// Seed of the repeatability and the reading noise.
    pub seed: u64,
    /// Repeatability: σ of the per-motion joint error ε, degrees per joint (default
    /// 1e-3°, ≈ 0.03 mm RP at the TCP of a KR 6).
    pub repeatability_deg: f64,
    /// The probe (tip, stroke, reading noise).
    pub probe: ProbeModel,
    /// Errors no calibration model can represent.
    pub unmodelled: Unmodelled,
    /// Settle time after each motion, s (robot time).
    pub settle_s: f64,
    /// Cell time of a relative tool move (a centring cycle) beyond its motion and settle,
    /// s: the controller's round trip for the move and the indicators' dwell before they
    /// are read ([`CENTRING_CYCLE_S`]).
    pub centring_cycle_s: f64,
    /// Half-width of the uniform motion jitter, degrees per joint (default 0: the arm
    /// ends exactly at the target; the encoders' error is the repeatability).
    pub jitter_deg: f64,
    /// Robot time already worked when this cell starts, s (the thermal warm-up's clock:
    /// a validation after a calibration campaign starts warm).
    pub start_s: f64,
}

impl Default for PhysicsOptions {
    fn default() -> Self {
        Self {
            seed: 1,
            repeatability_deg: 1e-3,
            probe: ProbeModel::default(),
            unmodelled: Unmodelled::NONE,
            settle_s: 0.3,
            centring_cycle_s: CENTRING_CYCLE_S,
            jitter_deg: 0.0,
            start_s: 0.0,
        }
    }
}

/// Why the robot refused a motion; [`MotionRefused::code`] is the `TRICAL_ERR` value of
/// the KRL contract (`docs/formats.md`).
#[derive(Debug, Clone, PartialEq)]
pub enum MotionRefused {
    /// The relative move has no inverse-kinematics solution.
    Unreachable(String),
    /// The target is outside the joint limits.
    JointLimit,
}

impl MotionRefused {
    /// `TRICAL_ERR`: 1 unreachable, 2 joint limit.
    pub fn code(&self) -> i64 {
        match self {
            MotionRefused::Unreachable(_) => 1,
            MotionRefused::JointLimit => 2,
        }
    }

    /// What the refusal means, for a device error.
    pub fn reason(&self) -> String {
        match self {
            MotionRefused::Unreachable(e) => format!("unreachable: {e}"),
            MotionRefused::JointLimit => "joint limit".into(),
        }
    }
}

/// One executed motion, for a wrapper that animates it: where the encoders and the arm
/// were and are now (degrees), and how long it took (s, without settling).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    /// Reported joints before, degrees.
    pub from_reported: [f64; 6],
    /// Actual joints before, degrees.
    pub from_actual: [f64; 6],
    /// Reported joints after (actual − ε), degrees.
    pub to_reported: [f64; 6],
    /// Actual joints after (the target within the jitter), degrees.
    pub to_actual: [f64; 6],
    /// Motion time, s (robot time, without the settle).
    pub seconds: f64,
}

/// The simulated cell's state and physics (see the module documentation).
#[derive(Debug, Clone)]
pub struct CellPhysics {
    truth: TrueRobot,
    speeds_deg_s: [f64; 6],
    balls: Vec<Vector3<f64>>,
    opts: PhysicsOptions,
    reported: [f64; 6],
    actual: [f64; 6],
    /// The lost-motion offsets, output − motor, rad ([`TrueRobot::play_after`]).
    play: [f64; 6],
    rng: StdRng,
    motions: u64,
    motion_s: f64,
    jw: JacobianWorkspace,
}

/// SplitMix64's finaliser: a well-spread seed for the reading noise of standstill `n`.
fn mix(seed: u64, n: u64) -> u64 {
    let mut z = seed ^ n.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0x5EED_0F9E;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn rad(q: &[f64; 6]) -> [f64; 6] {
    q.map(f64::to_radians)
}

impl CellPhysics {
    /// The true robot `truth` standing exactly at `home_deg`, the balls of `artifact`
    /// (`None`: no artifact, every indicator reads out of range).
    pub fn new(
        truth: &RobotModel,
        artifact: Option<&Artifact>,
        home_deg: [f64; 6],
        opts: PhysicsOptions,
    ) -> CellPhysics {
        CellPhysics::around(TrueRobot::exact(truth), truth, artifact, home_deg, opts)
    }

    /// The cell around the true robot `true_robot` (of the calibration model `truth`,
    /// whose axis speeds time the motions); `opts.unmodelled` is added to it.
    fn around(
        mut true_robot: TrueRobot,
        truth: &RobotModel,
        artifact: Option<&Artifact>,
        home_deg: [f64; 6],
        opts: PhysicsOptions,
    ) -> CellPhysics {
        true_robot.set_unmodelled(&opts.unmodelled);
        CellPhysics {
            truth: true_robot,
            speeds_deg_s: axis_speeds_deg_s(truth),
            // Every placement's balls at once: the campaign visits one placement at a
            // time and the probe touches the nearest ball.
            balls: artifact
                .map(|a| {
                    a.placed_balls()
                        .iter()
                        .map(|b| Vector3::from(b.xyz_mm))
                        .collect()
                })
                .unwrap_or_default(),
            opts,
            reported: home_deg,
            actual: home_deg,
            play: [0.0; 6],
            rng: StdRng::seed_from_u64(opts.seed),
            motions: 0,
            motion_s: 0.0,
            jw: JacobianWorkspace::new(),
        }
    }

    /// The cell of the thesis-faithful simulation: the true robot `truth` with one seeded
    /// realisation of `errors` (its transmissions, lost motion, bending, warm-up and the
    /// TCP's CMM error), the balls where they really are (the artifact file's centres off
    /// by the CMM's uncertainty), the probe with the indicators' noise, resolution and the
    /// balls' form error, and the encoders' repeatability of `errors`. `opts.seed` seeds
    /// everything; `opts`' probe geometry, settle time and clock are kept.
    pub fn with_errors(
        truth: &RobotModel,
        artifact: Option<&Artifact>,
        home_deg: [f64; 6],
        opts: PhysicsOptions,
        errors: &ErrorModel,
    ) -> CellPhysics {
        let m = &errors.measurement;
        let opts = PhysicsOptions {
            repeatability_deg: errors.joints.encoder_repeatability_deg,
            probe: ProbeModel {
                noise_mm: m.indicator_noise_um * 1e-3,
                resolution_mm: m.indicator_resolution_um * 1e-3,
                form_mm: m.ball_sphericity_um * 1e-3,
                ..opts.probe
            },
            ..opts
        };
        let robot = TrueRobot::new(truth, errors, opts.seed);
        let mut p = CellPhysics::around(robot, truth, artifact, home_deg, opts);
        if let Some(a) = artifact {
            p.balls = true_balls(a, errors, opts.seed);
        }
        p
    }

    /// The true chain (compiled; without the errors of [`TrueRobot`]).
    pub fn chain(&self) -> &Chain {
        self.truth.chain()
    }

    /// The true robot.
    pub fn true_robot(&self) -> &TrueRobot {
        &self.truth
    }

    /// The settings in force.
    pub fn options(&self) -> &PhysicsOptions {
        &self.opts
    }

    /// PTP to `target_deg` at `vel_percent`: refused outside the joint limits.
    pub fn move_ptp(
        &mut self,
        target_deg: [f64; 6],
        vel_percent: u8,
    ) -> Result<Motion, MotionRefused> {
        if !target_deg.iter().all(|v| v.is_finite())
            || !self.truth.chain().within_limits(&rad(&target_deg))
        {
            return Err(MotionRefused::JointLimit);
        }
        Ok(self.finish(target_deg, vel_percent))
    }

    /// Move the TCP by `delta` in the tool frame (LIN_REL #TOOL): the arm moves by the
    /// step from where it actually stands (a relative move does not carry the encoders'
    /// error along); refused when unreachable or outside the joint limits.
    pub fn move_tool(&mut self, delta: &Frame, vel_percent: u8) -> Result<Motion, MotionRefused> {
        let from = rad(&self.actual);
        let chain = self.truth.chain();
        let goal = chain.tcp(&from) * *delta;
        let q = chain
            .ik_numeric(&goal, &from, &mut self.jw)
            .map_err(|e| MotionRefused::Unreachable(e.to_string()))?;
        if !chain.within_limits(&q) {
            return Err(MotionRefused::JointLimit);
        }
        let m = self.finish(q.map(f64::to_degrees), vel_percent);
        self.motion_s += self.opts.centring_cycle_s.max(0.0);
        Ok(m)
    }

    /// Execute an accepted motion: time it, jitter it, settle with a fresh encoder error.
    fn finish(&mut self, target: [f64; 6], vel_percent: u8) -> Motion {
        let seconds = self.motion_time(&self.actual, &target, vel_percent);
        let j = self.opts.jitter_deg;
        let mut to_actual = target;
        if j > 0.0 {
            for v in &mut to_actual {
                *v += rand::Rng::random_range(&mut self.rng, -j..=j);
            }
        }
        let sigma = self.opts.repeatability_deg;
        let mut to_reported = to_actual;
        if let Ok(n) = Normal::new(0.0, sigma)
            && sigma > 0.0
        {
            for v in &mut to_reported {
                *v -= n.sample(&mut self.rng);
            }
        }
        let m = Motion {
            from_reported: self.reported,
            from_actual: self.actual,
            to_reported,
            to_actual,
            seconds,
        };
        let mut ws = Workspace::new();
        self.play =
            self.truth
                .play_after(&rad(&self.actual), &self.play, &rad(&to_actual), &mut ws);
        self.reported = to_reported;
        self.actual = to_actual;
        self.motions += 1;
        self.motion_s += seconds + self.opts.settle_s;
        m
    }

    /// How long a motion from `from` to `to` (degrees) takes at `vel_percent`, s: the
    /// slowest axis at its top speed, scaled by 100/velocity (1..=100 %).
    pub fn motion_time(&self, from: &[f64; 6], to: &[f64; 6], vel_percent: u8) -> f64 {
        motion_time(&self.speeds_deg_s, from, to, vel_percent)
    }

    /// The settle time after each motion, s.
    pub fn settle_s(&self) -> f64 {
        self.opts.settle_s
    }

    /// What the encoders report (`$AXIS_ACT`), degrees.
    pub fn joints_reported(&self) -> [f64; 6] {
        self.reported
    }

    /// Where the arm actually stands, degrees.
    pub fn joints_actual(&self) -> [f64; 6] {
        self.actual
    }

    /// The actual TCP of the true robot with the arm at `actual_deg` (unmodelled errors
    /// included).
    pub fn tcp_at(&self, actual_deg: &[f64; 6]) -> Frame {
        let mut ws = Workspace::new();
        let clock = self.opts.start_s + self.motion_s;
        self.truth.tcp(&rad(actual_deg), &self.play, clock, &mut ws)
    }

    /// The actual TCP now.
    pub fn actual_tcp(&self) -> Frame {
        self.tcp_at(&self.actual)
    }

    /// The probe's readings now (mm; `None`: out of contact or stroke).
    pub fn readings(&self) -> [Option<f64>; 3] {
        self.readings_at(&self.actual)
    }

    /// The probe's readings with the arm at `actual_deg` (a wrapper animating a motion),
    /// with the reading noise of the current standstill.
    pub fn readings_at(&self, actual_deg: &[f64; 6]) -> [Option<f64>; 3] {
        let inv = self.tcp_at(actual_deg).inverse();
        // The probe touches whichever ball is nearest its TCP; none at all: out of range.
        let Some(r) = self
            .balls
            .iter()
            .map(|b| inv.transform_point(b))
            .min_by(|a, b| a.norm().total_cmp(&b.norm()))
        else {
            return [None; 3];
        };
        let mut rng = StdRng::seed_from_u64(mix(self.opts.seed, self.motions));
        self.opts.probe.readings(&r, &mut rng)
    }

    /// Motions executed so far.
    pub fn motions(&self) -> u64 {
        self.motions
    }

    /// Robot time so far (motions, settling, and [`CellPhysics::advance_clock`]), s.
    pub fn motion_seconds(&self) -> f64 {
        self.motion_s
    }

    /// Set the repeatability σ, degrees (non-finite or negative: 0). Takes effect from the
    /// next motion; 0 also makes the reported joints exact now.
    pub fn set_repeatability_deg(&mut self, sigma_deg: f64) {
        self.opts.repeatability_deg = if sigma_deg.is_finite() && sigma_deg > 0.0 {
            sigma_deg
        } else {
            0.0
        };
        if self.opts.repeatability_deg == 0.0 {
            self.reported = self.actual;
        }
    }

    /// The probe now carries `kg` ([`TrueRobot::set_payload_mass`]).
    pub fn set_payload_mass(&mut self, kg: f64) {
        self.truth.set_payload_mass(kg);
    }

    /// Let `seconds` of robot time pass without motion (the warm-up goes on): a cell
    /// whose wall time runs ahead of its motion time (reads, an operator) catches up.
    pub fn advance_clock(&mut self, seconds: f64) {
        if seconds.is_finite() && seconds > 0.0 {
            self.motion_s += seconds;
        }
    }

    /// Give the true robot errors no calibration model can represent.
    pub fn set_unmodelled(&mut self, unmodelled: Unmodelled) {
        self.opts.unmodelled = unmodelled;
        self.truth.set_unmodelled(&unmodelled);
    }
}

/// The axis speeds of `model`, deg/s: its `max_speed_deg_s`, else
/// [`DEFAULT_SPEED_DEG_S`].
pub fn axis_speeds_deg_s(model: &RobotModel) -> [f64; 6] {
    std::array::from_fn(|k| {
        model.joints[k]
            .max_speed_deg_s
            .filter(|s| s.is_finite() && *s > 0.0)
            .unwrap_or(DEFAULT_SPEED_DEG_S)
    })
}

/// The simulated cell's time for a motion from `from` to `to` (degrees) at
/// `vel_percent` with axis speeds `speeds_deg_s`, s (without the settle): the slowest
/// axis at its top speed, scaled by 100/velocity (1..=100 %). What
/// [`CellPhysics::motion_time`] runs and a plan's cell-time estimate uses.
pub fn motion_time(
    speeds_deg_s: &[f64; 6],
    from: &[f64; 6],
    to: &[f64; 6],
    vel_percent: u8,
) -> f64 {
    let t = (0..6)
        .map(|k| (to[k] - from[k]).abs() / speeds_deg_s[k])
        .fold(0.0, f64::max);
    t * 100.0 / f64::from(vel_percent.clamp(1, 100))
}

/// Where the balls of `artifact` really are in a simulated cell (seed `seed`): each
/// ball off its CMM centre by the CMM's uncertainty (`cmm_ball_um`, once per physical
/// ball), and each placement off its file frame by the error of measuring that frame
/// through its three nests — each nest off by the SMR's seating (`nest_um`) and the
/// CMM's uncertainty, the frame the best rigid fit of the nests (as the tracker's
/// registration is, `sim::tracker`). Home-placement balls draw exactly what they drew
/// before placements existed.
fn true_balls(a: &Artifact, errors: &ErrorModel, seed: u64) -> Vec<Vector3<f64>> {
    let m = &errors.measurement;
    let mut rng = StdRng::seed_from_u64(mix(seed, u64::MAX));
    let s = m.cmm_ball_um * 1e-3;
    let home: Vec<Vector3<f64>> = a
        .balls
        .iter()
        .map(|b| {
            Vector3::from(b.xyz_mm)
                + Vector3::new(
                    normal(&mut rng, s),
                    normal(&mut rng, s),
                    normal(&mut rng, s),
                )
        })
        .collect();
    let mut out = home.clone();
    let nests: Vec<Vector3<f64>> = a
        .nests_xyz_mm
        .map(|n| n.iter().map(|x| Vector3::from(*x)).collect())
        .unwrap_or_default();
    let mut rng = StdRng::seed_from_u64(mix(seed, u64::MAX - 1));
    let sn = m.nest_um.hypot(m.cmm_ball_um) * 1e-3;
    for p in &a.placements {
        let f = p.frame();
        let placed: Vec<Vector3<f64>> = nests.iter().map(|n| f.transform_point(n)).collect();
        let measured: Vec<Vector3<f64>> = placed
            .iter()
            .map(|n| {
                n + Vector3::new(
                    normal(&mut rng, sn),
                    normal(&mut rng, sn),
                    normal(&mut rng, sn),
                )
            })
            .collect();
        // The file's frame is the measured one; the truth is off it by the fit's error.
        let off = crate::validate::best_fit_rigid(&measured, &placed)
            .map(|(t, _)| t)
            .unwrap_or(Frame::IDENTITY);
        out.extend(
            home.iter()
                .map(|b| off.transform_point(&f.transform_point(b))),
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::sim::thesis_model as thesis;

    const HOME: [f64; 6] = [0.0, -90.0, 90.0, 0.0, 45.0, 0.0];

    #[test]
    fn motion_time_is_the_slowest_axis_over_its_speed() {
        let m = thesis();
        let p = CellPhysics::new(&m, None, HOME, PhysicsOptions::default());
        // A1 alone, 36° at its top speed, at 50 %: 36/v1 · 2.
        let v1 = m.joints[0].max_speed_deg_s.unwrap();
        let mut to = HOME;
        to[0] = 36.0;
        let t = p.motion_time(&HOME, &to, 50);
        assert!((t - 36.0 / v1 * 2.0).abs() < 1e-12, "{t}");
    }

    #[test]
    fn repeatability_is_seeded_and_has_its_sigma() {
        let m = thesis();
        let opts = PhysicsOptions {
            repeatability_deg: 0.01,
            jitter_deg: 1e-4,
            seed: 7,
            ..PhysicsOptions::default()
        };
        let mut a = CellPhysics::new(&m, None, HOME, opts);
        let mut b = CellPhysics::new(&m, None, HOME, opts);
        let mut sq = 0.0;
        let n = 2000;
        for k in 0..n {
            let mut t = HOME;
            t[0] = if k % 2 == 0 { 10.0 } else { 0.0 };
            let ma = a.move_ptp(t, 100).unwrap();
            let mb = b.move_ptp(t, 100).unwrap();
            assert_eq!(ma, mb);
            assert_eq!(a.joints_actual(), ma.to_actual);
            for i in 0..6 {
                assert!((ma.to_actual[i] - t[i]).abs() <= opts.jitter_deg, "{i}");
            }
            sq += (0..6)
                .map(|i| (ma.to_actual[i] - ma.to_reported[i]).powi(2))
                .sum::<f64>();
        }
        let sigma = (sq / (6 * n) as f64).sqrt();
        // σ of 12 000 normal draws: within 3 % of 0.01 (standard error ≈ 0.65 %).
        assert!((sigma - 0.01).abs() < 3e-4, "{sigma}");
    }

    #[test]
    fn limits_and_unreachable_moves_are_refused_with_their_codes() {
        let m = thesis();
        let mut p = CellPhysics::new(&m, None, HOME, PhysicsOptions::default());
        let mut t = HOME;
        t[0] = 500.0;
        assert_eq!(p.move_ptp(t, 10).unwrap_err().code(), 2);
        t[0] = f64::NAN;
        assert_eq!(p.move_ptp(t, 10).unwrap_err().code(), 2);
        let far = Frame::translation(1e5, 0.0, 0.0);
        assert_eq!(p.move_tool(&far, 10).unwrap_err().code(), 1);
        assert_eq!(p.motions(), 0);
    }

    #[test]
    fn a_tool_move_costs_its_motion_settle_and_centring_cycle_a_ptp_no_cycle() {
        let m = thesis();
        let mut p = CellPhysics::new(&m, None, HOME, PhysicsOptions::default());
        let step = p.move_tool(&Frame::translation(0.5, 0.0, 0.0), 10).unwrap();
        let after_tool = p.motion_seconds();
        assert!(
            (after_tool - (step.seconds + 0.3 + CENTRING_CYCLE_S)).abs() < 1e-12,
            "{after_tool}"
        );
        let mut t = HOME;
        t[0] += 10.0;
        let ptp = p.move_ptp(t, 50).unwrap();
        let d = p.motion_seconds() - after_tool;
        assert!((d - (ptp.seconds + 0.3)).abs() < 1e-12, "{d}");
    }

    #[test]
    fn a_tool_move_displaces_the_believed_tcp_by_the_step() {
        let m = thesis();
        let mut p = CellPhysics::new(
            &m,
            None,
            HOME,
            PhysicsOptions {
                repeatability_deg: 0.0,
                jitter_deg: 0.0,
                ..PhysicsOptions::default()
            },
        );
        let before = p.chain().tcp(&rad(&HOME));
        p.move_tool(&Frame::translation(1.0, 2.0, -3.0), 10)
            .unwrap();
        assert_eq!(p.joints_reported(), p.joints_actual());
        let after = p.chain().tcp(&rad(&p.joints_reported()));
        // The displacement in the tool frame is the commanded step.
        let d = before.inverse().transform_point(&Vector3::from(after.p));
        assert!((d - Vector3::new(1.0, 2.0, -3.0)).norm() < 1e-6, "{d}");
    }

    #[test]
    fn readings_are_the_ball_centre_in_the_tcp_frame_and_stable_at_rest() {
        let m = thesis();
        let chain = Chain::new(&m);
        let tcp = chain.tcp(&rad(&HOME));
        // A ball 1 mm along the TCP's x: readings ≈ (1, 0, 0) within the noise.
        let c = tcp.transform_point(&Vector3::new(1.0, 0.0, 0.0));
        let art = Artifact {
            name: "one ball".into(),
            ball_diameter_mm: 25.4,
            balls: vec![crate::Ball {
                id: 1,
                xyz_mm: [c[0], c[1], c[2]],
            }],
            nests_xyz_mm: None,
            placements: Vec::new(),
        };
        let p = CellPhysics::new(&m, Some(&art), HOME, PhysicsOptions::default());
        let r = p.readings();
        let noise = PhysicsOptions::default().probe.noise_mm;
        for (k, want) in [1.0, 0.0, 0.0].into_iter().enumerate() {
            let v = r[k].unwrap();
            assert!((v - want).abs() < 6.0 * noise, "{k}: {v}");
        }
        assert_eq!(p.readings(), r);
        let none = CellPhysics::new(&m, None, HOME, PhysicsOptions::default());
        assert_eq!(none.readings(), [None; 3]);
    }
}
