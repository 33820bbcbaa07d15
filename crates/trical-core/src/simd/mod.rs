//! Batch kernels on SIMD lanes, chosen at run time: the one binary runs on any x86-64 and
//! uses AVX2+FMA (4 lanes) or SSE4.2 (2 lanes) where the CPU has them, through pulp's
//! safe target-feature dispatch (no `unsafe` here). Every kernel computes what the scalar
//! reference computes ([`Chain::pose`], [`Chain::holding_torques`]) to rounding — the
//! tests hold each instruction set to 1e-9 mm of it — and groups that the lanes cannot
//! serve (a batch's tail, a non-finite or huge joint value) take the scalar path itself.
//!
//! AVX-512 (8 lanes) needs pulp's `x86-v4` feature, which stays off until a machine with
//! it can run the tests.

mod fk;
mod lanes;
mod sincos;

use pulp::{Simd, WithSimd};

use crate::chain::{Chain, Joints, Workspace};
use fk::Group;
pub use fk::{FRAME_VALUES, FRAMES_WIDTH};
pub use lanes::MAX_LANES;

/// An instruction set a batch kernel can run on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Isa {
    /// The scalar reference path, one pose at a time (libm `sin_cos`).
    Scalar,
    /// x86-64-v2: SSE4.2, 2 f64 lanes, no FMA.
    Sse42,
    /// x86-64-v3: AVX2 and FMA, 4 f64 lanes.
    Avx2Fma,
}

impl Isa {
    /// The fastest instruction set this CPU has (no allocation: the batch calls of the
    /// Python bindings ask on every call).
    pub fn detect() -> Isa {
        [Isa::Avx2Fma, Isa::Sse42]
            .into_iter()
            .find(|i| i.is_supported())
            .unwrap_or(Isa::Scalar)
    }

    /// Every instruction set this CPU can run, the scalar path first.
    pub fn available() -> Vec<Isa> {
        [Isa::Scalar, Isa::Sse42, Isa::Avx2Fma]
            .into_iter()
            .filter(|i| i.is_supported())
            .collect()
    }

    /// Whether this CPU can run it.
    pub fn is_supported(self) -> bool {
        match self {
            Isa::Scalar => true,
            #[cfg(target_arch = "x86_64")]
            Isa::Sse42 => pulp::x86::V2::try_new().is_some(),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2Fma => pulp::x86::V3::try_new().is_some(),
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// Its name as benchmarks print it.
    pub fn name(self) -> &'static str {
        match self {
            Isa::Scalar => "scalar",
            Isa::Sse42 => "sse4.2 (2 lanes)",
            Isa::Avx2Fma => "avx2+fma (4 lanes)",
        }
    }
}

/// Run `op` on instruction set `isa`; None for the scalar path or a set this CPU lacks.
pub(crate) fn with_isa<Op: WithSimd>(isa: Isa, op: Op) -> Option<Op::Output> {
    #[cfg(target_arch = "x86_64")]
    {
        match isa {
            Isa::Avx2Fma => return pulp::x86::V3::try_new().map(|s| Simd::vectorize(s, op)),
            Isa::Sse42 => return pulp::x86::V2::try_new().map(|s| Simd::vectorize(s, op)),
            Isa::Scalar => {}
        }
    }
    let _ = (isa, op);
    None
}

/// What a batch writes per pose.
#[derive(Debug, Clone, Copy)]
enum Output {
    /// The TCP, 16 row-major values of its homogeneous matrix (mm).
    PoseRows,
    /// The six holding torques (N·m).
    Torques,
    /// The world frames F0..F6 and the TCP ([`FRAMES_WIDTH`] values).
    Frames,
}

impl Output {
    fn width(self) -> usize {
        match self {
            Output::PoseRows => 16,
            Output::Torques => 6,
            Output::Frames => FRAMES_WIDTH,
        }
    }

    /// The scalar reference for one pose.
    fn scalar(self, chain: &Chain, q: &Joints, ws: &mut Workspace, out: &mut [f64]) {
        match self {
            Output::PoseRows => {
                for (k, row) in chain.pose(q, ws).to_rows().iter().enumerate() {
                    out[4 * k..4 * k + 4].copy_from_slice(row);
                }
            }
            Output::Torques => out.copy_from_slice(&chain.holding_torques(q, ws)),
            Output::Frames => {
                chain.pose(q, ws);
                let frames = ws.frames.iter().chain([&ws.tcp]);
                for (f, o) in frames.zip(out.chunks_exact_mut(FRAME_VALUES)) {
                    o[..9].copy_from_slice(f.r.as_slice());
                    o[9..].copy_from_slice(f.p.as_slice());
                }
            }
        }
    }
}

/// One batch on one thread.
struct Batch<'a> {
    chain: &'a Chain,
    qs: &'a [Joints],
    out: &'a mut [f64],
    what: Output,
}

impl Batch<'_> {
    fn scalar(self) {
        let mut ws = Workspace::new();
        let w = self.what.width();
        for (q, o) in self.qs.iter().zip(self.out.chunks_exact_mut(w)) {
            self.what.scalar(self.chain, q, &mut ws, o);
        }
    }
}

impl WithSimd for Batch<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, s: S) {
        let lanes = S::F64_LANES;
        let w = self.what.width();
        let mut ws = Workspace::new();
        let groups = self.qs.chunks(lanes).zip(self.out.chunks_mut(lanes * w));
        for (qs, out) in groups {
            let lanes_q = if qs.len() == lanes {
                fk::transpose(self.chain, qs)
            } else {
                None
            };
            let Some(q) = lanes_q else {
                for (q, o) in qs.iter().zip(out.chunks_exact_mut(w)) {
                    self.what.scalar(self.chain, q, &mut ws, o);
                }
                continue;
            };
            match self.what {
                Output::PoseRows => Group::eval(s, self.chain, &q, false).write_tcp_rows(out),
                Output::Torques => Group::eval(s, self.chain, &q, true).write_torques(out),
                Output::Frames => Group::eval(s, self.chain, &q, false).write_frames(out),
            }
        }
    }
}

fn run(chain: &Chain, qs: &[Joints], out: &mut [f64], what: Output, isa: Isa) {
    let n = qs.len().min(out.len() / what.width());
    let batch = Batch {
        chain,
        qs: &qs[..n],
        out: &mut out[..n * what.width()],
        what,
    };
    if isa.is_supported() && isa != Isa::Scalar {
        with_isa(isa, batch);
    } else {
        // The scalar path, also for a set this CPU lacks (never a fault).
        batch.scalar();
    }
}

/// The TCP of every joint set, 16 row-major values a pose, into `out` (as many poses as
/// both hold), on one thread and instruction set `isa`. No torque pass for a rigid model.
pub fn poses_row_major(chain: &Chain, qs: &[Joints], out: &mut [f64], isa: Isa) {
    run(chain, qs, out, Output::PoseRows, isa);
}

/// The world frames F0..F6 and the TCP of every joint set ([`FRAMES_WIDTH`] values a
/// pose, [`FRAME_VALUES`] a frame: the rotation column-major, then the origin; after
/// compliance, as [`Chain::fk`] leaves them in its workspace) into `out`, on one thread
/// and instruction set `isa`: what the identification Jacobian of a rigid model is made
/// from ([`Chain::point_jacobian_from_frames`]).
pub fn frames(chain: &Chain, qs: &[Joints], out: &mut [f64], isa: Isa) {
    run(chain, qs, out, Output::Frames, isa);
}

/// One frame as [`frames`] writes it, from its [`FRAME_VALUES`] values.
#[inline]
pub fn frame_from(values: &[f64]) -> crate::frame::Frame {
    let v = &values[..FRAME_VALUES];
    crate::frame::Frame {
        r: nalgebra::Matrix3::new(v[0], v[3], v[6], v[1], v[4], v[7], v[2], v[5], v[8]),
        p: nalgebra::Vector3::new(v[9], v[10], v[11]),
    }
}

/// The holding torques of every joint set (N·m, six a pose) into `out`, on one thread
/// and instruction set `isa`.
pub fn holding_torques(chain: &Chain, qs: &[Joints], out: &mut [f64], isa: Isa) {
    run(chain, qs, out, Output::Torques, isa);
}

#[cfg(test)]
mod tests;
