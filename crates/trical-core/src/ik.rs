//! Inverse kinematics, chosen by the model's geometry (never its name).
//!
//! Two analytic families ([`Family`]) are solved in closed form, every configuration (up
//! to 8: shoulder front/back × elbow up/down × wrist flip/no-flip) inside the limits:
//!
//! - **spherical wrist** (KUKA, ABB, Fanuc; thesis §3.4): an offset shoulder (α0 ∈ {0°,
//!   180°}, α1 = ±90°), parallel axes 2 and 3 (α2 ∈ {0°, 180°}, β = 0), an elbow offset (a3) and a
//!   spherical wrist (α3, α4, α5 = ±90°, a4 = a5 = d5 = 0), for any link lengths, lateral
//!   offsets d2 + d3, base and tool;
//! - **UR** (Universal Robots and alike, [`ur`]): axes 2, 3 and 4 parallel, a
//!   non-spherical wrist with offsets d4, d5, d6, any lengths, signs and offsets.
//!
//! A calibrated model (non-zero β, perturbed α, the wrist offsets, compliance) whose
//! projection ([`Chain::analytic_projection`]) is a family member no farther than
//! [`NEAR_FAMILY_RAD`] / [`NEAR_FAMILY_MM`] is solved by damped Newton on the full model,
//! seeded from the analytic solutions of the projection; its flags are the projection's.
//! Any other chain is solved by multi-start Newton ([`numeric`]), and has no
//! configuration flags ([`Chain::configuration`] is `NotAnalytic` there,
//! [`IkSolution::has_config`] false).
//!
//! Joints with a range beyond ±180° (A4, A6 of the KR6; every UR joint) have
//! turn-equivalent solutions; one per configuration is returned: the one in (−180°,
//! 180°] if it is inside the limits, otherwise the first of q ± 360° that is.
//! [`nearest_turn`] moves a solution to the equivalent nearest a given joint vector.

pub mod numeric;
pub mod ur;

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use nalgebra::Vector3;

use crate::chain::{Chain, Joints, Link};
use crate::error::{CoreError, Result};
use crate::frame::Frame;
use crate::jacobian::JacobianWorkspace;
use ur::UrGeometry;

/// Shoulder configuration: the wrist centre in front of axis 1 or behind it (overhead).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Shoulder {
    /// Wrist centre on the side of axis 1 the arm points to (x of frame 1 ≥ 0).
    Front,
    /// Wrist centre behind axis 1.
    Back,
}

/// Elbow configuration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Elbow {
    /// The branch of the home pose (0, −90°, 90°, 0, 0, 0) of the KR AGILUS.
    Up,
    /// The other branch.
    Down,
}

/// Wrist configuration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Wrist {
    /// sin θ5 > 0 (A5 > 0 for the KR6).
    NoFlip,
    /// sin θ5 < 0.
    Flip,
}

/// The configuration flags of a solution.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Config {
    /// Shoulder front / back.
    pub shoulder: Shoulder,
    /// Elbow up / down.
    pub elbow: Elbow,
    /// Wrist flip / no flip.
    pub wrist: Wrist,
}

impl std::fmt::Display for Config {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = match self.shoulder {
            Shoulder::Front => "front",
            Shoulder::Back => "back",
        };
        let e = match self.elbow {
            Elbow::Up => "up",
            Elbow::Down => "down",
        };
        let w = match self.wrist {
            Wrist::NoFlip => "noflip",
            Wrist::Flip => "flip",
        };
        write!(f, "{s}/{e}/{w}")
    }
}

/// One IK solution: joint values (rad) and their configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkSolution {
    /// Joint values, rad, inside the limits.
    pub q: Joints,
    /// Configuration flags (meaningful only when `has_config`).
    pub config: Config,
    /// Whether `config` means something: false for a chain in no analytic family (solved
    /// by multi-start Newton), whose solutions have no defined configuration.
    pub has_config: bool,
}

/// Most solutions a target can have here: 8 configurations for the analytic family; a
/// calibrated wrist (a4, a5 ≠ 0) can have a few more close to its singularity.
pub const MAX_SOLUTIONS: usize = 16;

/// Up to [`MAX_SOLUTIONS`] solutions, stored inline (no allocation).
#[derive(Debug, Clone, Copy)]
pub struct IkSolutions {
    sols: [IkSolution; MAX_SOLUTIONS],
    n: usize,
}

impl IkSolutions {
    fn new() -> Self {
        let empty = IkSolution {
            q: [0.0; 6],
            config: Config {
                shoulder: Shoulder::Front,
                elbow: Elbow::Up,
                wrist: Wrist::NoFlip,
            },
            has_config: true,
        };
        Self {
            sols: [empty; MAX_SOLUTIONS],
            n: 0,
        }
    }

    fn push(&mut self, s: IkSolution) {
        if self.n < MAX_SOLUTIONS {
            self.sols[self.n] = s;
            self.n += 1;
        }
    }

    /// The solutions as a slice.
    pub fn as_slice(&self) -> &[IkSolution] {
        &self.sols[..self.n]
    }

    /// How many.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Iterate.
    pub fn iter(&self) -> std::slice::Iter<'_, IkSolution> {
        self.as_slice().iter()
    }

    /// The solution of a given configuration, if present.
    pub fn with_config(&self, c: Config) -> Option<&IkSolution> {
        self.iter().find(|s| s.config == c)
    }
}

/// Tolerances of the solvers.
mod tol {
    /// |α − family value| (rad) accepted as exact by the analytic solver.
    pub const FAMILY_ANGLE: f64 = 1e-12;
    /// Lengths (mm) accepted as zero.
    pub const FAMILY_LENGTH: f64 = 1e-12;
    /// Wrist centre closer than this (mm) to axis 1: shoulder singularity.
    pub const SHOULDER_MM: f64 = 1e-6;
    /// |cos| of the elbow angle above 1 − this: arm stretched or folded (elbow singularity).
    pub const ELBOW: f64 = 1e-12;
    /// |sin θ5| below this: wrist singularity (axes 4 and 6 aligned).
    pub const WRIST: f64 = 1e-9;
    /// Numerical IK convergence, mm.
    pub const NUM_POS_MM: f64 = 1e-11;
    /// Numerical IK convergence, rad.
    pub const NUM_ROT_RAD: f64 = 1e-13;
}

/// The analytic geometry of a family member, checked and precomputed.
#[derive(Debug, Clone, Copy)]
struct Geometry {
    s0: f64, // cos α0 = ±1 (α0 ∈ {0, π})
    a0: f64,
    d1: f64,
    s1: f64, // sin α1 = ±1
    a1: f64,
    lat: f64, // d2 + c2·d3
    a2: f64,
    c2: f64,     // cos α2 = ±1 (α2 ∈ {0, π}: an Rx(π) reverses θ3 and mirrors what follows)
    b: [f64; 2], // wrist centre in frame 3, in the plane of axes 2–3: (a3, −c2·sin α3·d4)
    psi: f64,
    len_b: f64,
    s3: f64, // c2 · sin α3: the sign of the equivalent chain with α2 = 0
    s4: f64,
    s5: f64,
    d6: f64,
}

fn near(x: f64, v: f64, tol: f64) -> bool {
    (x - v).abs() <= tol
}

impl Geometry {
    fn of(links: &[Link; 6]) -> std::result::Result<Geometry, String> {
        let bad = |reason: String| Err(reason);
        let l = links;
        for (i, li) in l.iter().enumerate() {
            if li.beta.abs() > tol::FAMILY_ANGLE {
                return bad(format!("beta{i} is not 0"));
            }
        }
        let right = |a: f64| near(a.abs(), FRAC_PI_2, tol::FAMILY_ANGLE);
        let c0 = l[0].alpha.cos();
        if !(near(l[0].alpha, 0.0, tol::FAMILY_ANGLE)
            || near(l[0].alpha.abs(), PI, tol::FAMILY_ANGLE))
        {
            return bad("alpha0 must be 0 or 180 degrees".into());
        }
        if !right(l[1].alpha) {
            return bad("alpha1 must be ±90 degrees".into());
        }
        if !(near(l[2].alpha, 0.0, tol::FAMILY_ANGLE)
            || near(l[2].alpha.abs(), PI, tol::FAMILY_ANGLE))
        {
            return bad("alpha2 must be 0 or 180 degrees (axes 2 and 3 parallel)".into());
        }
        for k in 3..6 {
            if !right(l[k].alpha) {
                return bad(format!("alpha{k} must be ±90 degrees (spherical wrist)"));
            }
        }
        for (name, v) in [("a4", l[4].a), ("a5", l[5].a), ("d5", l[4].d)] {
            if v.abs() > tol::FAMILY_LENGTH {
                return bad(format!("{name} must be 0 (spherical wrist)"));
            }
        }
        if l[2].a.abs() < 1e-9 {
            return bad("a2 (upper arm) must not be 0".into());
        }
        // With α2 = π, Rx(π) Rz(θ3) = Rz(−θ3) Rx(π): the chain equals one with α2 = 0,
        // θ3 → −θ3, d3 → −d3, α3 → α3 + π, which is what c2 folds in.
        let c2 = l[2].alpha.cos().signum();
        let s3 = c2 * l[3].alpha.signum();
        let b = [l[3].a, -s3 * l[3].d];
        let len_b = b[0].hypot(b[1]);
        if len_b < 1e-9 {
            return bad("the forearm (a3, d4) has zero length".into());
        }
        Ok(Geometry {
            s0: c0.signum(),
            a0: l[0].a,
            d1: l[0].d,
            s1: l[1].alpha.signum(),
            a1: l[1].a,
            lat: l[1].d + c2 * l[2].d,
            a2: l[2].a,
            c2,
            b,
            psi: b[1].atan2(b[0]),
            len_b,
            s3,
            s4: l[4].alpha.signum(),
            s5: l[5].alpha.signum(),
            d6: l[5].d,
        })
    }

    /// `u`: the wrist centre in frame 0, with Rx(α0) and Tx(a0) undone.
    fn u_of(&self, wc: &Vector3<f64>) -> Vector3<f64> {
        // Rx(α0)ᵀ with α0 ∈ {0, π} is diag(1, s0, s0).
        Vector3::new(wc[0] - self.a0, self.s0 * wc[1], self.s0 * wc[2])
    }

    /// The wrist centre in the plane of axes 2–3 (frame "2 before Rz(θ2)"), given θ1.
    fn planar(&self, u: &Vector3<f64>, th1: f64) -> [f64; 2] {
        let (s, c) = th1.sin_cos();
        // w1 = Rz(−θ1) u − d1 ẑ ; g = Rx(α1)ᵀ w1 − a1 x̂ with α1 = ±90°.
        let w1 = Vector3::new(c * u[0] + s * u[1], -s * u[0] + c * u[1], u[2] - self.d1);
        [w1[0] - self.a1, self.s1 * w1[2]]
    }
}

/// One arm branch of the analytic IK: θ1..θ3 and their flags, before the wrist.
struct Arm {
    th: [f64; 3],
    shoulder: Shoulder,
    elbow: Elbow,
}

/// Shift a joint value by turns into its limits, preferring (−π, π].
fn fit_turn(v: f64, lim: [f64; 2]) -> Option<f64> {
    let mut w = v.rem_euclid(TAU);
    if w > PI {
        w -= TAU;
    }
    [w, w + TAU, w - TAU]
        .into_iter()
        .find(|x| *x >= lim[0] && *x <= lim[1])
}

/// The turn-equivalent of `q` (joint by joint, ± whole turns, inside the limits) nearest
/// to `reference`.
pub fn nearest_turn(chain: &Chain, q: &Joints, reference: &Joints) -> Joints {
    let mut out = *q;
    for i in 0..6 {
        let lim = chain.limits[i];
        let k = ((reference[i] - q[i]) / TAU).round();
        for cand in [
            q[i] + k * TAU,
            q[i] + (k - 1.0) * TAU,
            q[i] + (k + 1.0) * TAU,
        ] {
            if cand >= lim[0]
                && cand <= lim[1]
                && (cand - reference[i]).abs() < (out[i] - reference[i]).abs() + 1e-15
            {
                out[i] = cand;
            }
        }
    }
    out
}

/// The analytic families, detected from the links (α, β and the lengths that must be 0).
#[derive(Debug, Clone, Copy)]
pub enum Family {
    /// Offset shoulder, parallel axes 2–3, spherical wrist (KUKA, ABB, Fanuc).
    SphericalWrist,
    /// Parallel axes 2, 3 and 4, non-spherical wrist (Universal Robots).
    Ur,
}

/// A family member's precomputed geometry.
#[derive(Debug, Clone, Copy)]
enum Solver {
    Spherical(Geometry),
    Ur(UrGeometry),
}

impl Solver {
    fn of(links: &[Link; 6]) -> Result<Solver> {
        match (Geometry::of(links), UrGeometry::of(links)) {
            (Ok(g), _) => Ok(Solver::Spherical(g)),
            (_, Ok(g)) => Ok(Solver::Ur(g)),
            (Err(a), Err(b)) => Err(CoreError::NotAnalytic {
                reason: format!("not a spherical-wrist arm ({a}) nor a UR-type arm ({b})"),
            }),
        }
    }
}

/// Largest |α − nearest multiple of 90°| and |β| (rad) of a model still solved from its
/// analytic projection (a calibrated model); beyond, multi-start Newton.
pub const NEAR_FAMILY_RAD: f64 = 0.05;
/// Largest length (mm) the projection sets to 0 (a4, a5, d5 of a spherical wrist; a5 of a
/// UR) of a model still solved from its analytic projection.
pub const NEAR_FAMILY_MM: f64 = 10.0;

fn snap_quarter(a: f64) -> f64 {
    (a / FRAC_PI_2).round() * FRAC_PI_2
}

impl Chain {
    /// The analytic family of this chain's geometry, if it is an exact member.
    pub fn family(&self) -> Option<Family> {
        match Solver::of(&self.first_link_in_base().links).ok()? {
            Solver::Spherical(_) => Some(Family::SphericalWrist),
            Solver::Ur(_) => Some(Family::Ur),
        }
    }

    /// The chain with the constant part of link 0, `Rx(α0) Tx(a0) Ry(β0)`, moved into the
    /// base frame (the same FK): what precedes joint 1 never constrains the IK, so the
    /// families are checked and solved on this form, and any α0, a0, β0 is allowed.
    fn first_link_in_base(&self) -> Chain {
        let mut out = *self;
        let l = self.links[0];
        out.base = self.base * Frame::new(l.r_ab, Vector3::new(l.a, 0.0, 0.0));
        let mut n = Link::new(0.0, 0.0, 0.0, l.d);
        n.offset = l.offset;
        n.compliance = l.compliance;
        n.mass = l.mass;
        n.com = l.com;
        out.links[0] = n;
        out
    }

    /// The nearest member of an analytic family: α of links 1–5 snapped to the nearest
    /// multiple of 90°, β of links 1–5 and compliances set to 0, and the lengths the
    /// family needs at 0 (a4, a5, d5 of a spherical wrist when α3 snaps to ±90°; a5 of a
    /// UR arm, α3 ∈ {0°, 180°}); link 0 as it is (its constant part is the base's). Its IK
    /// seeds the numerical solver. (When the snapped α fit no family, the result is in
    /// none and [`Chain::ik`] uses multi-start Newton.)
    pub fn analytic_projection(&self) -> Chain {
        let mut out = *self;
        let ur = snap_quarter(self.links[3].alpha).cos().abs() > 0.5;
        for (i, l) in self.links.iter().enumerate() {
            if i == 0 {
                let mut nl = Link::new(l.alpha, l.a, l.beta, l.d);
                nl.offset = l.offset;
                nl.mass = l.mass;
                nl.com = l.com;
                out.links[0] = nl;
                continue;
            }
            let alpha = snap_quarter(l.alpha);
            let (a, d) = match (i, ur) {
                (4, false) => (0.0, 0.0),
                (5, _) => (0.0, l.d),
                _ => (l.a, l.d),
            };
            let mut nl = Link::new(alpha, a, 0.0, d);
            nl.offset = l.offset;
            nl.mass = l.mass;
            nl.com = l.com;
            out.links[i] = nl;
        }
        out.has_compliance = false;
        out
    }

    /// The projection's solver, if the projection is a family member within
    /// [`NEAR_FAMILY_RAD`] / [`NEAR_FAMILY_MM`] of this chain.
    fn near_solver(&self) -> Result<(Chain, Solver)> {
        let proj = self.analytic_projection().first_link_in_base();
        let solver = Solver::of(&proj.links)?;
        let mut angle: f64 = 0.0;
        let mut length: f64 = 0.0;
        for (l, p) in self.links.iter().zip(&proj.links).skip(1) {
            angle = angle.max((l.alpha - p.alpha).abs()).max(l.beta.abs());
            length = length.max((l.a - p.a).abs()).max((l.d - p.d).abs());
        }
        if angle > NEAR_FAMILY_RAD || length > NEAR_FAMILY_MM {
            return Err(CoreError::NotAnalytic {
                reason: format!(
                    "the model is {:.3} degrees and {length:.3} mm from the nearest analytic \
                     arm: no configuration flags (inverse kinematics is numerical)",
                    angle.to_degrees()
                ),
            });
        }
        Ok((proj, solver))
    }

    /// Whether the analytic solver is exact for this chain (family member, no compliance).
    pub fn is_analytic(&self) -> bool {
        !self.has_compliance && Solver::of(&self.first_link_in_base().links).is_ok()
    }

    /// The configuration flags of `q` (from the analytic projection's geometry).
    ///
    /// Errors: [`CoreError::NotAnalytic`] for a chain not near any analytic family (its
    /// solutions have no flags).
    pub fn configuration(&self, q: &Joints) -> Result<Config> {
        let (proj, solver) = self.near_solver()?;
        let th: [f64; 6] = std::array::from_fn(|i| q[i] + proj.links[i].offset);
        match solver {
            Solver::Spherical(g) => Ok(spherical_configuration(&proj, &g, &th)),
            Solver::Ur(g) => Ok(ur::configuration(
                &proj,
                &g.with_first_link(&self.links[0]),
                &th,
            )),
        }
    }

    /// Analytic IK of a TCP pose in the world frame: every configuration inside the limits.
    ///
    /// Errors: [`CoreError::NotAnalytic`] if the chain is not a family member (use
    /// [`Chain::ik`]), `Unreachable`, `Singular`, or `OutsideLimits`.
    pub fn ik_analytic(&self, target: &Frame) -> Result<IkSolutions> {
        check_frame(target)?;
        if self.has_compliance {
            return Err(CoreError::NotAnalytic {
                reason: "the model has joint compliance".into(),
            });
        }
        let raw = self.ik_analytic_raw(target, false)?;
        let n = raw.len();
        let mut out = IkSolutions::new();
        for s in raw.iter() {
            if let Some(q) = fit_limits(&s.q, &self.limits) {
                out.push(IkSolution { q, ..*s });
            }
        }
        if out.is_empty() {
            return Err(CoreError::OutsideLimits { n });
        }
        Ok(out)
    }

    /// Analytic solutions in θ − offset form, wrapped to (−π, π], before the limit check.
    ///
    /// `seeding`: the solutions only seed the numerical solver on a nearby (calibrated)
    /// model, which may reach what its projection cannot: a stretched elbow slightly out of
    /// reach is clamped to the boundary, and singular branches give a representative seed
    /// instead of an error.
    fn ik_analytic_raw(&self, target: &Frame, seeding: bool) -> Result<IkSolutions> {
        let c = self.first_link_in_base();
        let t06 = c.base.inverse() * *target * c.tool.inverse();
        match Solver::of(&c.links)? {
            Solver::Spherical(g) => c.ik_spherical_raw(&g, &t06, seeding),
            Solver::Ur(g) => ur::solve(&c, &g.with_first_link(&self.links[0]), &t06, seeding, 0),
        }
    }

    /// [`Chain::ik_analytic_raw`] of the spherical-wrist family, `t06` the flange in F0.
    fn ik_spherical_raw(&self, g: &Geometry, t06: &Frame, seeding: bool) -> Result<IkSolutions> {
        let z6 = t06.r.column(2).into_owned();
        let wc = t06.p - z6 * g.d6;
        let u = g.u_of(&wc);
        let r = u[0].hypot(u[1]);
        let k = g.lat / g.s1;
        if r < tol::SHOULDER_MM && !seeding {
            return Err(CoreError::Singular { kind: "shoulder" });
        }
        if k.abs() > r {
            return Err(CoreError::Unreachable {
                reason: format!(
                    "wrist centre {:.3} mm from axis 1, inside the lateral offset {:.3} mm",
                    r,
                    k.abs()
                ),
            });
        }
        let phi = u[1].atan2(u[0]);
        let asn = (k / r.max(k.abs())).clamp(-1.0, 1.0).asin();
        let mut out = IkSolutions::new();
        let mut first_err = None;
        for (shoulder, th1) in [
            (Shoulder::Front, phi + asn),
            (Shoulder::Back, phi + PI - asn),
        ] {
            let p = g.planar(&u, th1);
            let rr = p[0] * p[0] + p[1] * p[1];
            let mut dd = (rr - g.a2 * g.a2 - g.len_b * g.len_b) / (2.0 * g.a2 * g.len_b);
            if seeding && dd.abs() <= 1.05 {
                dd = dd.clamp(-1.0, 1.0);
            }
            if dd.abs() > 1.0 {
                first_err.get_or_insert(CoreError::Unreachable {
                    reason: format!(
                        "wrist centre {:.3} mm from axis 2, outside the arm's range",
                        rr.sqrt()
                    ),
                });
                continue;
            }
            if dd.abs() > 1.0 - tol::ELBOW && !seeding {
                first_err.get_or_insert(CoreError::Singular { kind: "elbow" });
                continue;
            }
            // Seeds on either side of a stretched elbow start apart, so that Newton finds
            // both branches of the calibrated arm.
            let acs = if seeding {
                dd.acos().max(SEED_SPLIT)
            } else {
                dd.acos()
            };
            for sign in [1.0, -1.0] {
                // φ = c2·θ3, the elbow angle of the equivalent chain with α2 = 0.
                let phi3 = -g.psi + sign * acs;
                let (s3, c3) = phi3.sin_cos();
                let qx = g.a2 + c3 * g.b[0] - s3 * g.b[1];
                let qy = s3 * g.b[0] + c3 * g.b[1];
                let th2 = p[1].atan2(p[0]) - qy.atan2(qx);
                let arm = Arm {
                    th: [th1, th2, g.c2 * phi3],
                    shoulder,
                    elbow: elbow_of_sign(sign, g),
                };
                if let Err(e) = self.wrist_solutions(g, t06, &arm, seeding, &mut out) {
                    first_err.get_or_insert(e);
                }
            }
        }
        if out.is_empty() {
            return Err(first_err.unwrap_or(CoreError::Unreachable {
                reason: "no branch has a solution".into(),
            }));
        }
        Ok(out)
    }

    /// The wrist step of the analytic IK: both wrist solutions (flip / no flip) of an arm
    /// branch, pushed to `out`. `Singular` (wrist) when axes 4 and 6 align, unless
    /// seeding (then a representative split seed).
    fn wrist_solutions(
        &self,
        g: &Geometry,
        t06: &Frame,
        arm: &Arm,
        seeding: bool,
        out: &mut IkSolutions,
    ) -> Result<()> {
        let [th1, th2, th3] = arm.th;
        // Orientation of frame 3, then the wrist.
        let r03 = self.links[0].transform(th1).r
            * self.links[1].transform(th2).r
            * self.links[2].transform(th3).r;
        // M = Rx(α3)ᵀ R03ᵀ R06 = Rz(θ4) Rx(α4) Rz(θ5) Rx(α5) Rz(θ6).
        let m = self.links[3].r_ab.transpose() * r03.transpose() * t06.r;
        let (mx, my, mz) = (m[(0, 2)], m[(1, 2)], m[(2, 2)]);
        let s5abs = mx.hypot(my);
        if s5abs < tol::WRIST && !seeding {
            return Err(CoreError::Singular { kind: "wrist" });
        }
        let c5 = -g.s4 * g.s5 * mz;
        for (wrist, sg) in [(Wrist::NoFlip, 1.0), (Wrist::Flip, -1.0)] {
            let mut th5 = (sg * s5abs).atan2(c5);
            if seeding && th5.sin().abs() < SEED_SPLIT {
                th5 = if c5 >= 0.0 {
                    sg * SEED_SPLIT
                } else {
                    sg * (PI - SEED_SPLIT)
                };
            }
            let th4 = (g.s5 * sg * my).atan2(g.s5 * sg * mx);
            let th6 = (-g.s4 * sg * m[(2, 1)]).atan2(g.s4 * sg * m[(2, 0)]);
            let th = [th1, th2, th3, th4, th5, th6];
            let q = std::array::from_fn(|i| wrap_pi(th[i] - self.links[i].offset));
            out.push(IkSolution {
                q,
                config: Config {
                    shoulder: arm.shoulder,
                    elbow: arm.elbow,
                    wrist,
                },
                has_config: true,
            });
        }
        Ok(())
    }

    /// IK of a TCP pose in the world frame for any model: analytic where it is exact;
    /// for a model near a family member (calibrated), damped Newton on the full model
    /// from every analytic seed of the projection; otherwise multi-start Newton
    /// ([`numeric`]). Solutions are inside the limits: one per configuration, and near the
    /// wrist singularity of a calibrated model every distinct one found (up to
    /// [`MAX_SOLUTIONS`]).
    pub fn ik(&self, target: &Frame) -> Result<IkSolutions> {
        check_frame(target)?;
        if self.is_analytic() {
            return self.ik_analytic(target);
        }
        let Ok((proj, solver)) = self.near_solver() else {
            return self.ik_multi_start(target);
        };
        let mut acc = NewtonSeeds {
            chain: self,
            target,
            jw: JacobianWorkspace::new(),
            out: IkSolutions::new(),
            last_err: None,
            n: 0,
        };
        match solver {
            Solver::Spherical(_) => {
                let seeds = proj.ik_analytic_raw(target, true)?;
                let counter = -(self.links[4].alpha.signum() * self.links[5].alpha.signum());
                for s in seeds.iter() {
                    // Near the wrist singularity only θ4 + θ6 is well defined, and a
                    // calibrated (not quite spherical) wrist has several solutions there:
                    // seed the split at several angles so that Newton finds each.
                    let th4 = s.q[4] + self.links[4].offset;
                    let near_wrist = th4.sin().abs() < WRIST_SEED_ZONE;
                    let splits = if near_wrist { WRIST_SPLITS } else { 1 };
                    for k in 0..splits {
                        let shift = TAU * k as f64 / splits as f64;
                        let mut seed = s.q;
                        seed[3] += shift;
                        seed[5] += shift * counter;
                        acc.run(&seed)?;
                    }
                }
            }
            Solver::Ur(g) => {
                // The UR's wrist singularity splits by Σ inside the closed form (the arm
                // moves with Σ): see `ur::solve`.
                let c = &proj;
                let g = g.with_first_link(&self.links[0]);
                let t06 = c.base.inverse() * *target * c.tool.inverse();
                let mut first = None;
                for step in 0..ur::SIGMA_STEPS {
                    match ur::solve(c, &g, &t06, true, step) {
                        Ok(seeds) => {
                            for s in seeds.iter() {
                                acc.run(&s.q)?;
                            }
                        }
                        Err(e) if step == 0 => first = Some(e),
                        Err(_) => {}
                    }
                }
                if let (Some(e), 0) = (first, acc.n) {
                    return Err(e);
                }
            }
        }
        if acc.out.is_empty() {
            return Err(acc
                .last_err
                .unwrap_or(CoreError::OutsideLimits { n: acc.n }));
        }
        Ok(acc.out)
    }
}

/// Damped Newton from analytic seeds, the distinct solutions inside the limits kept.
struct NewtonSeeds<'a> {
    chain: &'a Chain,
    target: &'a Frame,
    jw: JacobianWorkspace,
    out: IkSolutions,
    last_err: Option<CoreError>,
    /// Seeds run.
    n: usize,
}

impl NewtonSeeds<'_> {
    /// Newton from `seed`; a new solution inside the limits is kept with the flags of where
    /// it converged (Newton may slide into a neighbouring branch near a boundary).
    fn run(&mut self, seed: &Joints) -> Result<()> {
        self.n += 1;
        match self.chain.ik_numeric(self.target, seed, &mut self.jw) {
            Ok(q) => match fit_limits(&q, &self.chain.limits) {
                Some(q) => {
                    let config = self.chain.configuration(&q)?;
                    let known = self
                        .out
                        .iter()
                        .any(|o| o.q.iter().zip(&q).all(|(a, b)| same_mod_turn(*a, *b)));
                    if !known {
                        self.out.push(IkSolution {
                            q,
                            config,
                            has_config: true,
                        });
                    }
                }
                None => {
                    self.last_err
                        .get_or_insert(CoreError::OutsideLimits { n: self.n });
                }
            },
            Err(e) => {
                self.last_err.get_or_insert(e);
            }
        }
        Ok(())
    }
}

/// |sin θ5| of a seed below which the wrist counts as near-singular for seeding.
const WRIST_SEED_ZONE: f64 = 0.05;
/// How many θ4/θ6 splits are tried from a near-singular seed.
const WRIST_SPLITS: usize = 8;

/// How far (rad) seeds of two branches are pushed apart at a branch boundary.
const SEED_SPLIT: f64 = 0.02;

fn elbow_of_sign(sign: f64, g: &Geometry) -> Elbow {
    // For the KR AGILUS (α1 = +90°, α3 = +90°) the home pose (0, −90°, 90°, 0, 0, 0) has
    // θ3 + ψ > 0; orient the flag by the family's signs so it means the same elsewhere.
    let orient = g.s1 * g.s3;
    if sign * orient >= 0.0 {
        Elbow::Up
    } else {
        Elbow::Down
    }
}

/// The configuration of joint angles θ (offsets included) of a spherical-wrist chain.
fn spherical_configuration(proj: &Chain, g: &Geometry, th: &[f64; 6]) -> Config {
    let mut f = Frame::IDENTITY;
    for (i, t) in th.iter().enumerate().take(4) {
        f = f * proj.links[i].transform(*t);
    }
    let u = g.u_of(&f.p);
    let (s, c) = th[0].sin_cos();
    let front = c * u[0] + s * u[1] >= 0.0;
    let elbow_sin = (g.c2 * th[2] + g.psi).sin();
    Config {
        shoulder: if front {
            Shoulder::Front
        } else {
            Shoulder::Back
        },
        elbow: elbow_of_sign(elbow_sin, g),
        wrist: if th[4].sin() >= 0.0 {
            Wrist::NoFlip
        } else {
            Wrist::Flip
        },
    }
}

/// Whether two joint values are equal up to whole turns (1e-7 rad).
fn same_mod_turn(a: f64, b: f64) -> bool {
    let d = (a - b).rem_euclid(TAU);
    d.min(TAU - d) < 1e-7
}

fn wrap_pi(v: f64) -> f64 {
    let mut w = v.rem_euclid(TAU);
    if w > PI {
        w -= TAU;
    }
    w
}

fn fit_limits(q: &Joints, limits: &[[f64; 2]; 6]) -> Option<Joints> {
    let mut out = [0.0; 6];
    for i in 0..6 {
        out[i] = fit_turn(q[i], limits[i])?;
    }
    Some(out)
}

fn check_frame(t: &Frame) -> Result<()> {
    if t.r.iter().chain(t.p.iter()).all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(CoreError::NotFinite {
            what: "IK target pose".into(),
            value: f64::NAN,
        })
    }
}
