//! The closed-form IK of the UR family: three parallel axes and an offset, non-spherical
//! wrist (Hawkins, "Analytic inverse kinematics for the Universal Robots UR-5/UR-10
//! arms", 2013), written for Modified DH with any signs, offsets and frame choices.
//!
//! **Family** (0-based joints j = 0..5, link j = `Rx(αj) Tx(aj) Rz(θj) Tz(dj)`, β = 0):
//! α0 ∈ {0°, 180°} (any link 0 once its constant part is in the base, see [`super`]),
//! α1 = ±90°, α2, α3 ∈ {0°, 180°} (axes 1, 2, 3 parallel), α4, α5 = ±90°,
//! a5 = 0, a2 ≠ 0, a3 ≠ 0; a0, a1, a4 and every d free. Write s_j = sin αj for the
//! right angles and c_j = cos αj for the parallel ones.
//!
//! **Derivation.** Let `T = base⁻¹ · target · tool⁻¹` (the flange in F0) and
//! `P = p(T) − d5·z(T)`, the origin of frame 5 (on axis 4), fixed by the target since
//! a5 = 0. Let G be frame 1 rotated by Rx(α1) and shifted by a1 (frame 2 before its
//! Rz(θ1)): its z axis n is the common direction of axes 1–3, its xy plane the arm plane.
//!
//! 1. *Base.* Every link from G to frame 5 moves P only inside planes normal to n, so
//!    the lateral coordinate of P in G is the constant `D = d1 + c2·d2 + c2·c3·d3`
//!    (frame 5's origin has z = 0 in frame 4 because α4 = ±90°). With `u` = P with
//!    Rx(α0), Tx(a0) undone, `r, φ` its polar coordinates and `z_G(P) = −s1·(−sinθ0·u_x +
//!    cosθ0·u_y)`, this is `sin(θ0 − φ) = s1·D / r`: θ0 = φ + asin(s1·D/r)
//!    (*front*) or φ + π − asin(s1·D/r) (*back*); r < |D| is unreachable.
//! 2. *Wrist 2.* With `M = R_Gᵀ R(T) = Rz(Σ) E Rx(α4) Rz(θ4) Rx(α5) Rz(θ5)`, where
//!    `E = Rx(α2 + α3)` and `Σ = θ1 + c2·θ2 + c2·c3·θ3` (an Rx(180°) reverses the next
//!    rotation about z), the third row of M is `c2c3·s4·(sθ4·cθ5, −sθ4·sθ5, −s5·cθ4)`, so
//!    `cos θ4 = −s4·s5·c2·c3·M₂₂` and |sin θ4| = hypot(M₂₀, M₂₁): two wrist branches.
//!    sin θ4 = 0 (tool axis parallel to n) is the wrist singularity.
//! 3. *Wrist 3.* `θ5 = atan2(−σ·M₂₁, σ·M₂₀)` with σ = c2·c3·s4·sign(sin θ4).
//! 4. *Sum.* The third column of M is `(s5·sθ4·cosΣ, s5·sθ4·sinΣ, ·)`: Σ = atan2(s5·sθ4·M₁₂,
//!    s5·sθ4·M₀₂).
//! 5. *Arm.* In the arm plane (complex numbers, an Rx(180°) a conjugation) the xy
//!    coordinates of P in G are `a2·e^{iθ1} + a3·e^{i(θ1 + c2θ2)} + e^{iΣ}·Q`, with
//!    `Q = (a4, −c2·c3·s4·d4)` frame 5's origin in frame 4. So `R = P_xy − e^{iΣ}Q` is a
//!    planar two-link problem: γ = c2·θ2 = ±acos((|R|² − a2² − a3²) / (2·a2·a3)) (the elbow
//!    branches; |cos γ| = 1 is the stretched or folded elbow), θ1 = arg R − arg(a2 +
//!    a3·e^{iγ}), θ3 = c2·c3·(Σ − θ1 − γ).
//!
//! **Flags** (physical, the same for any MDH placement of the same arm):
//! - shoulder *front*: P on the +x side of frame 1 (x1 after θ0: the side the arm plane's
//!   x axis points to); *back*: the other root of step 1, the arm plane on the other
//!   side of axis 0 (UR's "shoulder left/right").
//! - elbow *up*: the elbow (axis 2) on the +z0 side of the line from axis 1 to axis 3,
//!   with the arm reaching out on its shoulder's side: `s0·s1·(−a2·a3·sin γ)·(±1 for
//!   front/back) ≥ 0` (z0 of the model's base frame; with link 0 moved into the base,
//!   the sign of z0·z1 stands for s0).
//! - wrist *noflip*: `s5·sin θ4 ≥ 0`, the tool axis z6 on the +x side of frame 4 (UR's
//!   "wrist up/down").

use std::f64::consts::{PI, TAU};

use nalgebra::{Matrix3, Vector3};

use super::{
    Config, Elbow, IkSolution, IkSolutions, SEED_SPLIT, Shoulder, WRIST_SEED_ZONE, Wrist, near,
    tol, wrap_pi,
};
use crate::chain::{Chain, Link};
use crate::error::{CoreError, Result};
use crate::frame::Frame;

/// How many values of Σ the seeds of a calibrated UR try near the wrist singularity.
pub(super) const SIGMA_STEPS: usize = 8;

/// The checked, precomputed geometry of a UR-family chain.
#[derive(Debug, Clone, Copy)]
pub(super) struct UrGeometry {
    s0: f64,
    a0: f64,
    s1: f64,
    /// c2·c3.
    c23: f64,
    c2: f64,
    a2: f64,
    a3: f64,
    /// Frame 5's origin in frame 4 (xy), conjugated by c2·c3.
    q: [f64; 2],
    /// Lateral offset D of the arm plane.
    lat: f64,
    s4: f64,
    s5: f64,
    d5: f64,
    /// +1 when axis 0 points along +z of the base frame F0 (z0 · z1 ≥ 0), else −1: the
    /// elbow flag's "up".
    up: f64,
}

/// Whether `a` is 0° or 180° (then its cosine), else `None`.
fn parallel(a: f64) -> Option<f64> {
    (near(a, 0.0, tol::FAMILY_ANGLE) || near(a.abs(), PI, tol::FAMILY_ANGLE))
        .then(|| a.cos().signum())
}

/// Whether `a` is ±90° (then its sine), else `None`.
fn right(a: f64) -> Option<f64> {
    near(a.abs(), PI / 2.0, tol::FAMILY_ANGLE).then(|| a.signum())
}

impl UrGeometry {
    /// The geometry, or why the links are not of the UR family.
    pub(super) fn of(l: &[Link; 6]) -> std::result::Result<UrGeometry, String> {
        if let Some(i) = l.iter().position(|li| li.beta.abs() > tol::FAMILY_ANGLE) {
            return Err(format!("beta{i} is not 0"));
        }
        let s0 = parallel(l[0].alpha).ok_or("alpha0 must be 0 or 180 degrees")?;
        let s1 = right(l[1].alpha).ok_or("alpha1 must be ±90 degrees")?;
        let c2 = parallel(l[2].alpha).ok_or("alpha2 must be 0 or 180 degrees")?;
        let c3 = parallel(l[3].alpha)
            .ok_or("alpha3 must be 0 or 180 degrees (axes 2, 3 and 4 parallel)")?;
        let s4 = right(l[4].alpha).ok_or("alpha4 must be ±90 degrees")?;
        let s5 = right(l[5].alpha).ok_or("alpha5 must be ±90 degrees")?;
        if l[5].a.abs() > tol::FAMILY_LENGTH {
            return Err("a5 must be 0 (axes 5 and 6 intersect)".into());
        }
        if l[2].a.abs() < 1e-9 || l[3].a.abs() < 1e-9 {
            return Err("a2 and a3 (upper arm, forearm) must not be 0".into());
        }
        let c23 = c2 * c3;
        Ok(UrGeometry {
            s0,
            a0: l[0].a,
            s1,
            c23,
            c2,
            a2: l[2].a,
            a3: l[3].a,
            q: [l[4].a, -c23 * s4 * l[4].d],
            lat: l[1].d + c2 * l[2].d + c23 * l[3].d,
            s4,
            s5,
            d5: l[5].d,
            up: s0,
        })
    }

    /// The geometry with "up" (the elbow flag's) taken from the original first link when
    /// the solver works on the chain with link 0's constant part in the base: the sign of
    /// z1 · z0, `r_ab[(2, 2)]` of link 0.
    pub(super) fn with_first_link(mut self, l0: &Link) -> UrGeometry {
        self.up = if l0.r_ab[(2, 2)] >= 0.0 { 1.0 } else { -1.0 };
        self
    }

    /// P with Rx(α0) and Tx(a0) undone.
    fn u_of(&self, p: &Vector3<f64>) -> Vector3<f64> {
        Vector3::new(p[0] - self.a0, self.s0 * p[1], self.s0 * p[2])
    }

    /// The elbow flag of the elbow angle γ = c2·θ2 in a shoulder configuration.
    fn elbow(&self, sin_gamma: f64, shoulder: Shoulder) -> Elbow {
        let side = match shoulder {
            Shoulder::Front => 1.0,
            Shoulder::Back => -1.0,
        };
        if self.up * self.s0 * self.s1 * (-self.a2 * self.a3 * sin_gamma) * side >= 0.0 {
            Elbow::Up
        } else {
            Elbow::Down
        }
    }

    /// The wrist flag of θ4.
    fn wrist(&self, sin_th4: f64) -> Wrist {
        if self.s5 * sin_th4 >= 0.0 {
            Wrist::NoFlip
        } else {
            Wrist::Flip
        }
    }
}

/// Frame G (frame 1 rotated by Rx(α1), shifted by a1) for base angle θ0, in F0.
fn frame_g(chain: &Chain, th0: f64) -> Frame {
    let l1 = &chain.links[1];
    chain.links[0].transform(th0) * Frame::new(l1.r_ab, Vector3::new(l1.a, 0.0, 0.0))
}

/// The configuration of joint angles θ (offsets included) of a UR-family chain.
pub(super) fn configuration(chain: &Chain, g: &UrGeometry, th: &[f64; 6]) -> Config {
    let mut f = Frame::IDENTITY;
    for (i, t) in th.iter().enumerate().take(5) {
        f = f * chain.links[i].transform(*t);
    }
    let u = g.u_of(&f.p);
    let (s, c) = th[0].sin_cos();
    let shoulder = if c * u[0] + s * u[1] >= 0.0 {
        Shoulder::Front
    } else {
        Shoulder::Back
    };
    Config {
        shoulder,
        elbow: g.elbow(g.c2 * th[2].sin(), shoulder),
        wrist: g.wrist(th[4].sin()),
    }
}

/// Everything one shoulder branch needs.
struct Branch {
    th0: f64,
    shoulder: Shoulder,
    m: Matrix3<f64>,
    /// P in G, xy.
    p: [f64; 2],
}

/// All solutions (θ − offset wrapped to (−π, π], before the limit check) of the flange
/// pose `t06` in F0. `seeding`: as for the spherical wrist — clamp a slightly out-of-reach
/// elbow or lateral offset, and split singular branches instead of failing. Near the
/// wrist singularity (|sin θ4| < `WRIST_SEED_ZONE`) only Σ + ε·θ5 is defined (ε = M₂₂ = ±1
/// there) and the Σ found is noise: seed step `step` (0..[`SIGMA_STEPS`]) puts Σ at
/// `step · 360° / SIGMA_STEPS` from it in those branches, and returns the regular
/// branches at step 0 only.
pub(super) fn solve(
    chain: &Chain,
    g: &UrGeometry,
    t06: &Frame,
    seeding: bool,
    step: usize,
) -> Result<IkSolutions> {
    let z6 = t06.r.column(2).into_owned();
    let p = t06.p - z6 * g.d5;
    let u = g.u_of(&p);
    let r = u[0].hypot(u[1]);
    let k = g.s1 * g.lat;
    if k.abs() > r + tol::SHOULDER_MM && !(seeding && k.abs() <= 1.02 * r) {
        return Err(CoreError::Unreachable {
            reason: format!(
                "the wrist point is {r:.3} mm from axis 1, inside the arm plane's lateral \
                 offset {:.3} mm",
                k.abs()
            ),
        });
    }
    if r < tol::SHOULDER_MM && !seeding {
        return Err(CoreError::Singular { kind: "shoulder" });
    }
    let phi = u[1].atan2(u[0]);
    let mut asn = (k / r.max(k.abs()).max(1e-300)).clamp(-1.0, 1.0).asin();
    if seeding {
        // Seeds on either side of the front/back boundary start apart (as the elbow's).
        asn = asn.clamp(SEED_SPLIT - PI / 2.0, PI / 2.0 - SEED_SPLIT);
    }
    let mut out = IkSolutions::new();
    let mut first_err = None;
    for (shoulder, th0) in [
        (Shoulder::Front, phi + asn),
        (Shoulder::Back, phi + PI - asn),
    ] {
        let fg = frame_g(chain, th0);
        let pg = fg.inverse().transform_point(&p);
        let b = Branch {
            th0,
            shoulder,
            m: fg.r.transpose() * t06.r,
            p: [pg[0], pg[1]],
        };
        if let Err(e) = wrists(chain, g, &b, (seeding, step), &mut out) {
            first_err.get_or_insert(e);
        }
    }
    if out.is_empty() {
        return Err(first_err.unwrap_or(CoreError::Unreachable {
            reason: "no branch has a solution".into(),
        }));
    }
    Ok(out)
}

/// Steps 2–4 for both wrist branches of a shoulder branch, then the arm.
fn wrists(
    chain: &Chain,
    g: &UrGeometry,
    b: &Branch,
    (seeding, step): (bool, usize),
    out: &mut IkSolutions,
) -> Result<()> {
    let m = &b.m;
    let c4 = (-g.s4 * g.s5 * g.c23 * m[(2, 2)]).clamp(-1.0, 1.0);
    let s4abs = m[(2, 0)].hypot(m[(2, 1)]);
    if s4abs < tol::WRIST && !seeding {
        return Err(CoreError::Singular { kind: "wrist" });
    }
    let mut first_err = None;
    for wrist in [Wrist::NoFlip, Wrist::Flip] {
        let sg = if wrist == Wrist::NoFlip { g.s5 } else { -g.s5 };
        let mut th4 = (sg * s4abs).atan2(c4);
        if seeding && th4.sin().abs() < SEED_SPLIT {
            th4 = if c4 >= 0.0 {
                sg * SEED_SPLIT
            } else {
                sg * (PI - SEED_SPLIT)
            };
        }
        let sigma = g.c23 * g.s4 * sg;
        let th5 = (-sigma * m[(2, 1)]).atan2(sigma * m[(2, 0)]);
        let sum = (g.s5 * sg * m[(1, 2)]).atan2(g.s5 * sg * m[(0, 2)]);
        let near_singular = seeding && th4.sin().abs() < WRIST_SEED_ZONE;
        if !near_singular && step != 0 {
            continue;
        }
        let shift = if near_singular {
            step as f64 * TAU / SIGMA_STEPS as f64
        } else {
            0.0
        };
        let eps = if m[(2, 2)] >= 0.0 { 1.0 } else { -1.0 };
        let w = [th4, th5 - eps * shift, sum + shift];
        if let Err(e) = arm(chain, g, b, w, wrist, seeding, out) {
            first_err.get_or_insert(e);
        }
    }
    first_err.map_or(Ok(()), Err)
}

/// Step 5: both elbow branches of a shoulder and wrist branch (`w` = θ4, θ5, Σ).
fn arm(
    chain: &Chain,
    g: &UrGeometry,
    b: &Branch,
    w: [f64; 3],
    wrist: Wrist,
    seeding: bool,
    out: &mut IkSolutions,
) -> Result<()> {
    let [th4, th5, sum] = w;
    let (ss, cs) = sum.sin_cos();
    let rx = b.p[0] - (cs * g.q[0] - ss * g.q[1]);
    let ry = b.p[1] - (ss * g.q[0] + cs * g.q[1]);
    let rr = rx * rx + ry * ry;
    let mut cg = (rr - g.a2 * g.a2 - g.a3 * g.a3) / (2.0 * g.a2 * g.a3);
    if seeding && cg.abs() <= 1.05 {
        cg = cg.clamp(-1.0, 1.0);
    }
    if cg.abs() > 1.0 {
        return Err(CoreError::Unreachable {
            reason: format!(
                "the wrist is {:.3} mm from axis 2, outside the arm's range",
                rr.sqrt()
            ),
        });
    }
    if cg.abs() > 1.0 - tol::ELBOW && !seeding {
        return Err(CoreError::Singular { kind: "elbow" });
    }
    let acs = if seeding {
        cg.acos().max(SEED_SPLIT)
    } else {
        cg.acos()
    };
    for sign in [1.0, -1.0] {
        let gamma = sign * acs;
        let (sgm, cgm) = gamma.sin_cos();
        let th1 = ry.atan2(rx) - (g.a3 * sgm).atan2(g.a2 + g.a3 * cgm);
        let th2 = g.c2 * gamma;
        let th3 = g.c23 * (sum - th1 - gamma);
        let th = [b.th0, th1, th2, th3, th4, th5];
        let q = std::array::from_fn(|i| wrap_pi(th[i] - chain.links[i].offset));
        out.push(IkSolution {
            q,
            config: Config {
                shoulder: b.shoulder,
                elbow: g.elbow(sgm, b.shoulder),
                wrist,
            },
            has_config: true,
        });
    }
    Ok(())
}
