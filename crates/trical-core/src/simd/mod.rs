//! Batch kernels on SIMD lanes, chosen at run time: the one binary runs on any x86-64 and
//! uses AVX-512 (8 lanes), AVX2+FMA (4 lanes) or SSE4.2 (2 lanes) where the CPU has
//! them, through pulp's safe target-feature dispatch (no `unsafe` here). Every kernel
//! computes what the scalar reference computes ([`Chain::pose`],
//! [`Chain::holding_torques`]) to rounding — the tests hold each instruction set to
//! 1e-9 mm of it — and groups that the lanes cannot serve (a batch's tail, a non-finite
//! or huge joint value) take the scalar path itself. AVX-512 and AVX2 both fuse their
//! multiply-adds and take the same steps in every lane, so a pose's frames and torques
//! are the same bits on either (tested); only the sums across lanes (the
//! identification's Gram matrix, [`mod@crate::identify`]) group differently.

mod aligned;
mod fk;
mod lanes;
mod sincos;

use pulp::{Simd, WithSimd};

use crate::chain::{Chain, Joints, Workspace};
pub use aligned::Aligned;
use fk::Group;
pub use fk::{FRAME_VALUES, FRAMES_WIDTH};
pub(crate) use lanes::Lanes;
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
    /// x86-64-v4: AVX-512 (F, BW, CD, DQ, VL), 8 f64 lanes.
    Avx512,
}

impl Isa {
    /// The fastest instruction set this CPU has (no allocation: the batch calls of the
    /// Python bindings ask on every call).
    pub fn detect() -> Isa {
        [Isa::Avx512, Isa::Avx2Fma, Isa::Sse42]
            .into_iter()
            .find(|i| i.is_supported())
            .unwrap_or(Isa::Scalar)
    }

    /// Every instruction set this CPU can run, the scalar path first.
    pub fn available() -> Vec<Isa> {
        [Isa::Scalar, Isa::Sse42, Isa::Avx2Fma, Isa::Avx512]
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
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => pulp::x86::V4::try_new().is_some(),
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
            Isa::Avx512 => "avx-512 (8 lanes)",
        }
    }
}

/// A batch kernel's own scalar path: what [`dispatch`] runs where no SIMD set serves.
pub(crate) trait ScalarPath: WithSimd {
    /// The kernel one value at a time.
    fn scalar(self) -> Self::Output;
}

/// Run `kernel` on instruction set `isa`, or on its scalar path where `isa` is the
/// scalar one or a set this CPU lacks (never a fault): the one place every batch kernel
/// is dispatched from.
pub(crate) fn dispatch<K: ScalarPath>(isa: Isa, kernel: K) -> K::Output {
    #[cfg(target_arch = "x86_64")]
    match isa {
        Isa::Avx512 => {
            if let Some(s) = pulp::x86::V4::try_new() {
                return Simd::vectorize(s, kernel);
            }
        }
        Isa::Avx2Fma => {
            if let Some(s) = pulp::x86::V3::try_new() {
                return Simd::vectorize(s, kernel);
            }
        }
        Isa::Sse42 => {
            if let Some(s) = pulp::x86::V2::try_new() {
                return Simd::vectorize(s, kernel);
            }
        }
        Isa::Scalar => {}
    }
    kernel.scalar()
}

/// Run `op` on instruction set `isa`; None for the scalar path or a set this CPU lacks
/// (the tests' probes), through [`dispatch`] like every kernel.
#[cfg(test)]
pub(crate) fn with_isa<Op: WithSimd>(isa: Isa, op: Op) -> Option<Op::Output> {
    /// `op` with no scalar path: only dispatched to a SIMD set the CPU has.
    struct Probe<Op>(Op);
    impl<Op: WithSimd> WithSimd for Probe<Op> {
        type Output = Option<Op::Output>;
        #[inline(always)]
        fn with_simd<S: Simd>(self, s: S) -> Self::Output {
            Some(self.0.with_simd(s))
        }
    }
    impl<Op: WithSimd> ScalarPath for Probe<Op> {
        fn scalar(self) -> Self::Output {
            None
        }
    }
    dispatch(isa, Probe(op))
}

/// What a batch writes per pose.
#[derive(Debug, Clone, Copy)]
enum Output {
    /// The TCP, 16 row-major values of its homogeneous matrix (mm).
    PoseRows,
    /// The six holding torques (N·m).
    Torques,
}

impl Output {
    fn width(self) -> usize {
        match self {
            Output::PoseRows => 16,
            Output::Torques => 6,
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
        }
    }
}

/// Poses a block of the frames layout holds. Value `v` (of [`FRAMES_WIDTH`]) of pose `k`
/// is at `(k / FRAMES_BLOCK) · FRAMES_BLOCK · FRAMES_WIDTH + v · FRAMES_BLOCK + k %
/// FRAMES_BLOCK`: a value of eight consecutive poses is one AVX-512 register, stored as
/// it is (two AVX2 registers, four SSE ones; the scalar path and a batch's last, partial
/// block write them one by one).
pub const FRAMES_BLOCK: usize = MAX_LANES;

// Every instruction set's lane count (2, 4, 8) divides a block: a group of lanes never
// spans two blocks.
const _: () = assert!(FRAMES_BLOCK.is_multiple_of(8));

/// The values [`frames`] writes for `n` poses (whole blocks).
pub fn frames_len(n: usize) -> usize {
    n.div_ceil(FRAMES_BLOCK) * FRAMES_BLOCK * FRAMES_WIDTH
}

/// One pose's frames in a buffer [`frames`] wrote: value `v` of the pose is
/// `block[v · FRAMES_BLOCK + lane]`.
#[derive(Debug, Clone, Copy)]
pub struct PoseFrames<'a> {
    block: &'a [f64],
    lane: usize,
}

impl<'a> PoseFrames<'a> {
    /// Pose `k` of `buf`.
    #[inline]
    pub fn of(buf: &'a [f64], k: usize) -> PoseFrames<'a> {
        let w = FRAMES_BLOCK * FRAMES_WIDTH;
        let b = k / FRAMES_BLOCK;
        PoseFrames {
            block: &buf[b * w..(b + 1) * w],
            lane: k % FRAMES_BLOCK,
        }
    }

    /// Value `v` (< [`FRAMES_WIDTH`]): frame `v / FRAME_VALUES` (F0..F6, then the TCP),
    /// its rotation column-major, then its origin.
    #[inline(always)]
    pub fn value(&self, v: usize) -> f64 {
        self.block[v * FRAMES_BLOCK + self.lane]
    }

    /// Value `v` of this pose and the `count − 1` poses after it in its block (which
    /// holds them: `lane + count ≤ FRAMES_BLOCK`), contiguous.
    #[inline(always)]
    pub(crate) fn values(&self, v: usize, count: usize) -> &'a [f64] {
        let at = v * FRAMES_BLOCK + self.lane;
        &self.block[at..at + count]
    }

    /// Frame `i` (0..=6: F0..F6; 7: the TCP).
    #[inline]
    pub fn frame(&self, i: usize) -> crate::frame::Frame {
        let v = |k: usize| self.value(i * FRAME_VALUES + k);
        crate::frame::Frame {
            r: nalgebra::Matrix3::new(v(0), v(3), v(6), v(1), v(4), v(7), v(2), v(5), v(8)),
            p: nalgebra::Vector3::new(v(9), v(10), v(11)),
        }
    }
}

/// The frames of `q` by the scalar chain into lane `lane` of a block of the frames
/// layout.
fn scalar_frames(chain: &Chain, q: &Joints, ws: &mut Workspace, block: &mut [f64], lane: usize) {
    chain.pose(q, ws);
    for (i, f) in ws.frames.iter().chain([&ws.tcp]).enumerate() {
        let values = f.r.as_slice().iter().chain(f.p.as_slice());
        for (k, &x) in values.enumerate() {
            block[(i * FRAME_VALUES + k) * FRAMES_BLOCK + lane] = x;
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

impl ScalarPath for Batch<'_> {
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
        let mut group = Group::at_base(s, self.chain);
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
                Output::PoseRows => {
                    group.evaluate(s, self.chain, &q, false);
                    group.write_tcp_rows(out);
                }
                Output::Torques => {
                    group.evaluate(s, self.chain, &q, true);
                    group.write_torques(out);
                }
            }
        }
    }
}

/// [`frames`] of one batch on one thread.
struct FramesBatch<'a> {
    chain: &'a Chain,
    qs: &'a [Joints],
    /// [`frames_len`] of the poses.
    out: &'a mut [f64],
}

impl ScalarPath for FramesBatch<'_> {
    fn scalar(self) {
        let mut ws = Workspace::new();
        let blocks = self.qs.chunks(FRAMES_BLOCK);
        for (qs, b) in blocks.zip(self.out.chunks_exact_mut(FRAMES_BLOCK * FRAMES_WIDTH)) {
            for (lane, q) in qs.iter().enumerate() {
                scalar_frames(self.chain, q, &mut ws, b, lane);
            }
        }
    }
}

impl WithSimd for FramesBatch<'_> {
    type Output = ();

    /// A block's poses in groups of the lanes (a group the lanes cannot serve by the
    /// scalar chain).
    #[inline(always)]
    fn with_simd<S: Simd>(self, s: S) {
        let (chain, lanes) = (self.chain, S::F64_LANES);
        let mut ws = Workspace::new();
        let mut group = Group::at_base(s, chain);
        let blocks = self.qs.chunks(FRAMES_BLOCK);
        for (qs, block) in blocks.zip(self.out.chunks_exact_mut(FRAMES_BLOCK * FRAMES_WIDTH)) {
            for (g, qs) in qs.chunks(lanes).enumerate() {
                let lane0 = g * lanes;
                let q = if qs.len() == lanes {
                    fk::transpose(chain, qs)
                } else {
                    None
                };
                let Some(q) = q else {
                    for (i, q) in qs.iter().enumerate() {
                        scalar_frames(chain, q, &mut ws, block, lane0 + i);
                    }
                    continue;
                };
                group.evaluate(s, chain, &q, false);
                group.write_frames(block, lane0);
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
    dispatch(isa, batch);
}

/// The TCP of every joint set, 16 row-major values a pose, into `out` (as many poses as
/// both hold), on one thread and instruction set `isa`. No torque pass for a rigid model.
pub fn poses_row_major(chain: &Chain, qs: &[Joints], out: &mut [f64], isa: Isa) {
    run(chain, qs, out, Output::PoseRows, isa);
}

/// The world frames F0..F6 and the TCP of every joint set ([`FRAMES_WIDTH`] values a
/// pose, [`FRAME_VALUES`] a frame: the rotation column-major, then the origin; after
/// compliance, as [`Chain::fk`] leaves them in its workspace) into `out` in the frames
/// layout ([`FRAMES_BLOCK`], read back by [`PoseFrames`]; [`frames_len`] values for
/// every pose, else as many whole blocks as `out` holds), on one thread and instruction
/// set `isa`: what the identification Jacobian of a rigid model is made from
/// ([`crate::jacobian::RigidColumns`]).
pub fn frames(chain: &Chain, qs: &[Joints], out: &mut [f64], isa: Isa) {
    let n = qs
        .len()
        .min(out.len() / (FRAMES_BLOCK * FRAMES_WIDTH) * FRAMES_BLOCK);
    let batch = FramesBatch {
        chain,
        qs: &qs[..n],
        out: &mut out[..frames_len(n)],
    };
    dispatch(isa, batch);
}

/// The holding torques of every joint set (N·m, six a pose) into `out`, on one thread
/// and instruction set `isa`.
pub fn holding_torques(chain: &Chain, qs: &[Joints], out: &mut [f64], isa: Isa) {
    run(chain, qs, out, Output::Torques, isa);
}

#[cfg(test)]
mod tests;
