//! Inverse kinematics, chosen by the model's geometry (never its name).
//!
//! Two analytic families ([`Family`]) are solved in closed form, every configuration (up
//! to 8: shoulder front/back × elbow up/down × wrist flip/no-flip) inside the limits:
//!
//! - **spherical wrist** (KUKA, ABB, Fanuc; thesis §3.4, `ik/spherical.rs`): an offset
//!   shoulder (α1 = ±90°), parallel axes 2 and 3 (α2 ∈ {0°, 180°}), an elbow offset (a3)
//!   and a spherical wrist (α3, α4, α5 = ±90°, a4 = a5 = d5 = 0), β = 0, for any link
//!   lengths, lateral offsets d2 + d3, base and tool;
//! - **UR** (Universal Robots and alike, [`ur`]): α1 = ±90°, axes 2, 3 and 4 parallel, α4,
//!   α5 = ±90°, a5 = 0, β = 0: a non-spherical wrist with offsets d4, d5, d6, any lengths,
//!   signs and offsets.
//!
//! Link 0's constant part `Rx(α0) Tx(a0) Ry(β0)` precedes joint 1 and is moved into the
//! base before the family is checked, so any α0, a0, β0 is allowed.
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
mod spherical;
pub mod ur;

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use nalgebra::Vector3;

use crate::chain::{Chain, Joints, Link};
use crate::error::{CoreError, Result};
use crate::frame::Frame;
use crate::jacobian::JacobianWorkspace;
use spherical::{Geometry, spherical_configuration};
use ur::UrGeometry;

/// Shoulder configuration: the wrist centre in front of axis 1 or behind it (overhead).
/// For a UR arm the wrist point is the origin of frame 5 and front/back are UR's shoulder
/// left/right ([`ur`]).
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
    /// The branch of the home pose (0, −90°, 90°, 0, 0, 0) of the KR AGILUS; for a UR arm,
    /// the elbow above the line from shoulder to wrist ([`ur`]).
    Up,
    /// The other branch.
    Down,
}

/// Wrist configuration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Wrist {
    /// sin θ5 > 0 (A5 > 0 for the KR6); for a UR arm, the tool axis on the +x side of
    /// frame 4 ([`ur`]).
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

fn near(x: f64, v: f64, tol: f64) -> bool {
    (x - v).abs() <= tol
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
        n.harmonics = l.harmonics;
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
        out.has_harmonics = false;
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

    /// Whether the analytic solver is exact for this chain (family member, no compliance,
    /// no transmission error).
    pub fn is_analytic(&self) -> bool {
        !self.has_compliance
            && !self.has_harmonics()
            && Solver::of(&self.first_link_in_base().links).is_ok()
    }

    /// The configuration flags of `q` (from the analytic projection's geometry).
    ///
    /// Errors: [`CoreError::NotAnalytic`] for a chain not near any analytic family (its
    /// solutions have no flags).
    pub fn configuration(&self, q: &Joints) -> Result<Config> {
        let (proj, solver) = self.near_solver()?;
        // The model's joint angles, transmission errors included (the projection keeps
        // the offsets).
        let th: [f64; 6] = std::array::from_fn(|i| self.links[i].joint_angle(q[i]));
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
        if self.has_harmonics() {
            return Err(CoreError::NotAnalytic {
                reason: "the model has transmission errors (harmonics_deg)".into(),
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
