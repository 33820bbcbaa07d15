//! The closed-form IK of the spherical-wrist family (KUKA, ABB, Fanuc; thesis §3.4): an
//! offset shoulder, parallel axes 2 and 3, an elbow offset and a spherical wrist. The
//! wrist centre fixes θ1 (two roots: front/back) and, through the planar two-link arm of
//! axes 2–3, θ2 and θ3 (elbow up/down); the orientation left, `Rx(α3)ᵀ R03ᵀ R06 = Rz(θ4)
//! Rx(α4) Rz(θ5) Rx(α5) Rz(θ6)`, gives the wrist (flip/no flip). α2 = 180° is the same arm
//! with θ3 counted the other way (folded into `c2`).

use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::Vector3;

use super::{
    Config, Elbow, IkSolution, IkSolutions, SEED_SPLIT, Shoulder, Wrist, near, tol, wrap_pi,
};
use crate::chain::{Chain, Link};
use crate::error::{CoreError, Result};
use crate::frame::Frame;

/// The analytic geometry of a family member, checked and precomputed.
#[derive(Debug, Clone, Copy)]
pub(super) struct Geometry {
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

impl Geometry {
    pub(super) fn of(links: &[Link; 6]) -> std::result::Result<Geometry, String> {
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
    pub(super) fn u_of(&self, wc: &Vector3<f64>) -> Vector3<f64> {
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

impl Chain {
    /// [`Chain::ik_analytic_raw`] of the spherical-wrist family, `t06` the flange in F0.
    pub(super) fn ik_spherical_raw(
        &self,
        g: &Geometry,
        t06: &Frame,
        seeding: bool,
    ) -> Result<IkSolutions> {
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
}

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
pub(super) fn spherical_configuration(proj: &Chain, g: &Geometry, th: &[f64; 6]) -> Config {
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
