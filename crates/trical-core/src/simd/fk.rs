//! Forward kinematics and holding torques of `S::F64_LANES` joint sets at once, in
//! structure-of-arrays form: the same formulas as [`Chain::fk`] (which stays the
//! reference and is what the tests compare against), with every scalar a register of
//! lanes, the sines and cosines from [`super::sincos`] instead of libm, and products with
//! the chain's constants skipped where the constant is zero (branches every lane takes
//! alike).
//!
//! Plain index loops, no closures over lanes (`array::from_fn`, `map`): a closure is a
//! function of its own, compiled without the target features of the dispatching function,
//! so the intrinsics inside it are calls (measured 7× slower than the scalar path).

use nalgebra::{Matrix3, Vector3};
use pulp::Simd;

use super::lanes::{Lanes, MAX_LANES};
use super::sincos::sin_cos;
use crate::chain::{Chain, Joints};
use crate::frame::Frame;

/// Values a frame is written as: the rotation column-major (9), then the origin (3).
pub const FRAME_VALUES: usize = 12;

/// Values a pose's frames are written as: F0..F6 and the TCP.
pub const FRAMES_WIDTH: usize = 8 * FRAME_VALUES;

/// A frame of every lane: rotation columns `r[col][row]` and origin `p`.
#[derive(Debug, Clone, Copy)]
struct Frames<S: Simd> {
    r: [[Lanes<S>; 3]; 3],
    p: [Lanes<S>; 3],
}

/// What one group evaluation leaves: the world frames F0..F6, the TCP, the torques. On
/// a cache line, so that no register of it straddles two (pulp's vector types align to
/// 8 bytes only).
#[repr(C, align(64))]
pub struct Group<S: Simd> {
    frames: [Frames<S>; 7],
    tcp: Frames<S>,
    tau: [Lanes<S>; 6],
}

/// `Σ a_k · c_k + acc` with constant `c_k`, zero constants skipped.
#[inline(always)]
fn dot_c<S: Simd>(a: &[Lanes<S>; 3], c: [f64; 3], acc: Lanes<S>) -> Lanes<S> {
    let acc = a[0].mul_add_c(c[0], acc);
    let acc = a[1].mul_add_c(c[1], acc);
    a[2].mul_add_c(c[2], acc)
}

/// `f.r · m` for a constant rotation `m`.
#[inline(always)]
fn rotate<S: Simd>(f: &Frames<S>, m: &Matrix3<f64>, zero: Lanes<S>) -> [[Lanes<S>; 3]; 3] {
    let mut out = [[zero; 3]; 3];
    for (j, col) in out.iter_mut().enumerate() {
        for (row, v) in col.iter_mut().enumerate() {
            let r = [f.r[0][row], f.r[1][row], f.r[2][row]];
            *v = dot_c(&r, [m[(0, j)], m[(1, j)], m[(2, j)]], zero);
        }
    }
    out
}

/// `f.p + f.r · v` for a constant vector `v`.
#[inline(always)]
fn point<S: Simd>(f: &Frames<S>, v: &Vector3<f64>) -> [Lanes<S>; 3] {
    let mut out = f.p;
    for (row, o) in out.iter_mut().enumerate() {
        let r = [f.r[0][row], f.r[1][row], f.r[2][row]];
        *o = dot_c(&r, [v[0], v[1], v[2]], f.p[row]);
    }
    out
}

/// `f · t` for a constant frame `t`.
#[inline(always)]
fn times<S: Simd>(f: &Frames<S>, t: &Frame, zero: Lanes<S>) -> Frames<S> {
    Frames {
        r: rotate(f, &t.r, zero),
        p: point(f, &t.p),
    }
}

/// The constant frame `t` in every lane.
#[inline(always)]
fn splat_frame<S: Simd>(s: S, t: &Frame) -> Frames<S> {
    let zero = Lanes::splat(s, 0.0);
    let mut f = Frames {
        r: [[zero; 3]; 3],
        p: [zero; 3],
    };
    for row in 0..3 {
        for j in 0..3 {
            f.r[j][row] = Lanes::splat(s, t.r[(row, j)]);
        }
        f.p[row] = Lanes::splat(s, t.p[row]);
    }
    f
}

/// The joint angles θ = q + offset + h(q) of lanes `q`, rad.
#[inline(always)]
fn angles<S: Simd>(s: S, chain: &Chain, q: &[[f64; MAX_LANES]; 6]) -> [Lanes<S>; 6] {
    let mut out = [Lanes::splat(s, 0.0); 6];
    for (i, o) in out.iter_mut().enumerate() {
        let l = &chain.links[i];
        let qi = Lanes::load(s, &q[i]);
        let theta = qi + Lanes::splat(s, l.offset);
        if l.harmonics == [0.0; 4] {
            *o = theta;
            continue;
        }
        let (sq, cq) = sin_cos(qi);
        let [h0, h1, h2, h3] = l.harmonics;
        let h = sq.mul_add_c(h0, cq * h1);
        let h = (sq * cq).mul_add_c(2.0 * h2, h);
        *o = (cq * cq - sq * sq).mul_add_c(h3, h) + theta;
    }
    out
}

impl<S: Simd> Group<S> {
    /// A group whose every frame is the chain's base, to [`Group::evaluate`] into.
    #[inline(always)]
    pub fn at_base(s: S, chain: &Chain) -> Group<S> {
        let base = splat_frame(s, &chain.base);
        Group {
            frames: [base; 7],
            tcp: base,
            tau: [Lanes::splat(s, 0.0); 6],
        }
    }

    /// The undeflected chain of lanes `q` (and, for a model with compliance or when
    /// `torques` asks for them, its holding torques), then the deflection and the chain
    /// again from the first compliant joint: [`Chain::fk`]'s rule. Into this group (made
    /// by [`Group::at_base`] for `chain`, reused for every group of a batch): a new group
    /// returned for each was moved, 3 KB a group, 40 % of the frames kernel's time.
    #[inline(always)]
    pub fn evaluate(&mut self, s: S, chain: &Chain, q: &[[f64; MAX_LANES]; 6], torques: bool) {
        let zero = Lanes::splat(s, 0.0);
        let mut theta = angles(s, chain, q);
        let g = self;
        g.chain_from(chain, &theta, 0, zero);
        if chain.has_compliance || torques {
            g.tau = g.torques(chain, zero);
        }
        if chain.has_compliance {
            let first = chain
                .links
                .iter()
                .position(|l| l.compliance != 0.0)
                .unwrap_or(6);
            for i in first..6 {
                theta[i] = g.tau[i].mul_add_c(chain.links[i].compliance, theta[i]);
            }
            g.chain_from(chain, &theta, first, zero);
        }
    }

    /// Frames `first + 1 ..= 6` and the TCP from frame `first` and the angles.
    #[inline(always)]
    fn chain_from(&mut self, chain: &Chain, theta: &[Lanes<S>; 6], first: usize, zero: Lanes<S>) {
        for i in first..6 {
            let l = &chain.links[i];
            let f = &self.frames[i];
            let m = rotate(f, &l.r_ab, zero);
            let (sn, cs) = sin_cos(theta[i]);
            let (mut x, mut y) = (m[0], m[1]);
            for k in 0..3 {
                x[k] = m[0][k].mul_add(cs, m[1][k] * sn);
                y[k] = m[1][k].mul_add(cs, -(m[0][k] * sn));
            }
            let p = point(f, &l.p);
            self.frames[i + 1] = Frames { r: [x, y, m[2]], p };
        }
        self.tcp = times(&self.frames[6], &chain.tool, zero);
    }

    /// [`Chain::torques_from_frames`] on every lane.
    #[inline(always)]
    fn torques(&self, chain: &Chain, zero: Lanes<S>) -> [Lanes<S>; 6] {
        let mut tau = [zero; 6];
        let mut sum = [zero; 3];
        let mut mass = 0.0;
        if chain.payload_mass != 0.0 {
            let c = point(&self.frames[6], &chain.payload_com);
            for k in 0..3 {
                sum[k] = c[k] * chain.payload_mass;
            }
            mass = chain.payload_mass;
        }
        let u = chain.up_g;
        for i in (0..6).rev() {
            let f = &self.frames[i + 1];
            let l = &chain.links[i];
            if l.mass != 0.0 {
                let c = point(f, &l.com);
                for k in 0..3 {
                    sum[k] = c[k].mul_add_c(l.mass, sum[k]);
                }
                mass += l.mass;
            }
            let mut g = sum;
            for k in 0..3 {
                g[k] = f.p[k].mul_add_c(-mass, sum[k]);
            }
            let z = &f.r[2];
            // u × z with the constant u, then g · (u × z).
            let uz = [
                z[2].mul_add_c(u[1], z[1].mul_add_c(-u[2], zero)),
                z[0].mul_add_c(u[2], z[2].mul_add_c(-u[0], zero)),
                z[1].mul_add_c(u[0], z[0].mul_add_c(-u[1], zero)),
            ];
            tau[i] = g[0].mul_add(uz[0], g[1].mul_add(uz[1], g[2] * uz[2])) * 1e-3;
        }
        tau
    }

    /// Lane `k`'s TCP as 16 row-major values of its homogeneous matrix, for every lane.
    #[inline(always)]
    pub fn write_tcp_rows(&self, out: &mut [f64]) {
        let mut buf = [[0.0; MAX_LANES]; 12];
        for row in 0..3 {
            for col in 0..3 {
                self.tcp.r[col][row].store(&mut buf[4 * row + col]);
            }
            self.tcp.p[row].store(&mut buf[4 * row + 3]);
        }
        for (k, o) in out.chunks_exact_mut(16).take(S::F64_LANES).enumerate() {
            for (v, b) in o[..12].iter_mut().zip(&buf) {
                *v = b[k];
            }
            o[12..].copy_from_slice(&[0.0, 0.0, 0.0, 1.0]);
        }
    }

    /// Every lane's world frames F0..F6 and TCP, 12 values a frame (the rotation
    /// column-major, then the origin: [`FRAME_VALUES`]), into a block of the frames
    /// layout ([`super::FRAMES_BLOCK`]) from its lane `lane0` on: each value of every lane
    /// is one register, stored where it goes (no transpose through a buffer).
    #[inline(always)]
    pub fn write_frames(&self, block: &mut [f64], lane0: usize) {
        for (i, f) in self.frames.iter().chain([&self.tcp]).enumerate() {
            let at = i * FRAME_VALUES;
            for col in 0..3 {
                for row in 0..3 {
                    put(block, at + 3 * col + row, lane0, f.r[col][row]);
                }
            }
            for row in 0..3 {
                put(block, at + 9 + row, lane0, f.p[row]);
            }
        }
    }

    /// Every lane's six torques, N·m.
    #[inline(always)]
    pub fn write_torques(&self, out: &mut [f64]) {
        let mut buf = [[0.0; MAX_LANES]; 6];
        for (t, b) in self.tau.iter().zip(&mut buf) {
            t.store(b);
        }
        for (k, o) in out.chunks_exact_mut(6).take(S::F64_LANES).enumerate() {
            for (v, b) in o.iter_mut().zip(&buf) {
                *v = b[k];
            }
        }
    }
}

/// Value `v` of every lane into a block of the frames layout from lane `lane0` on.
#[inline(always)]
fn put<S: Simd>(block: &mut [f64], v: usize, lane0: usize, x: Lanes<S>) {
    let at = v * super::FRAMES_BLOCK + lane0;
    x.store_slice(&mut block[at..at + S::F64_LANES]);
}

/// The joint sets `qs` (one per lane) as lanes of each joint, or None if one value lies
/// outside the polynomial `sin_cos`'s domain (non-finite or beyond
/// [`super::sincos::MAX_ARG`] with the offset): that group takes the scalar path.
#[inline(always)]
pub fn transpose(chain: &Chain, qs: &[Joints]) -> Option<[[f64; MAX_LANES]; 6]> {
    let mut q = [[0.0; MAX_LANES]; 6];
    for (k, joints) in qs.iter().enumerate() {
        for (i, &v) in joints.iter().enumerate() {
            let x = (v + chain.links[i].offset).abs();
            if x.is_nan() || x > super::sincos::MAX_ARG - 1.0 {
                return None;
            }
            q[i][k] = v;
        }
    }
    Some(q)
}
