//! Many joint sets at once: TCP poses and holding torques of a batch, on the SIMD lanes
//! of [`crate::simd`] and split over the machine's cores when the batch is large. Each
//! thread's part is a contiguous run of poses computed as one thread would compute it,
//! so the numbers are the same bits whatever the split.

use std::num::NonZero;

use crate::chain::{Chain, Joints};
use crate::simd::{self, Isa};

/// Batches smaller than this many poses a thread stay on the calling thread: starting a
/// thread costs about as much as a hundred poses, and a batch's split must pay for it.
pub const POSES_PER_THREAD: usize = 4096;

/// The cores this process may use (1 when the platform cannot tell).
pub fn available_threads() -> usize {
    std::thread::available_parallelism().map_or(1, NonZero::get)
}

/// `f(joints, out)` over `qs` and the matching `width` values a pose of `out`, on up to
/// `threads` threads of at least [`POSES_PER_THREAD`] poses each.
fn split<F>(qs: &[Joints], out: &mut [f64], width: usize, threads: usize, f: F)
where
    F: Fn(&[Joints], &mut [f64]) + Sync,
{
    let n = qs.len().min(out.len() / width);
    let (qs, out) = (&qs[..n], &mut out[..n * width]);
    let threads = threads.min(n / POSES_PER_THREAD).max(1);
    if threads == 1 {
        f(qs, out);
        return;
    }
    // Whole lane groups a thread, so that each pose sits in the same group (SIMD or the
    // scalar tail) as on one thread.
    let per = n.div_ceil(threads).next_multiple_of(simd::MAX_LANES);
    std::thread::scope(|s| {
        for (q, o) in qs.chunks(per).zip(out.chunks_mut(per * width)) {
            let f = &f;
            s.spawn(move || f(q, o));
        }
    });
}

/// The TCP of every joint set, 16 row-major values of its 4×4 homogeneous matrix (mm) a
/// pose, into `out` (as many poses as both hold), on instruction set `isa`
/// ([`Isa::detect`] for the fastest). No torque pass for a rigid model.
pub fn poses_row_major(chain: &Chain, qs: &[Joints], out: &mut [f64], threads: usize, isa: Isa) {
    split(qs, out, 16, threads, |qs, out| {
        simd::poses_row_major(chain, qs, out, isa)
    });
}

/// The holding torques of every joint set (N·m, six a pose) into `out`.
pub fn holding_torques(chain: &Chain, qs: &[Joints], out: &mut [f64], threads: usize, isa: Isa) {
    split(qs, out, 6, threads, |qs, out| {
        simd::holding_torques(chain, qs, out, isa)
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{RobotModel, Workspace};

    #[test]
    fn a_split_batch_gives_the_same_bits_as_one_thread() {
        let model = RobotModel::from_toml_str(include_str!(
            "../../../data/robots/kr6-r700-sixx-thesis.toml"
        ))
        .unwrap();
        let chain = Chain::new(&model);
        let n = 3 * POSES_PER_THREAD + 17;
        let qs: Vec<Joints> = (0..n)
            .map(|k| std::array::from_fn(|j| ((k * 7 + j * 13) % 360) as f64 * 0.017 - 3.0))
            .collect();
        let mut ws = Workspace::new();
        for isa in Isa::available() {
            let (mut one, mut many) = (vec![0.0; 16 * n], vec![0.0; 16 * n]);
            poses_row_major(&chain, &qs, &mut one, 1, isa);
            poses_row_major(&chain, &qs, &mut many, 3, isa);
            assert!(
                one == many,
                "{}: poses differ between 1 and 3 threads",
                isa.name()
            );
            // n is odd: the last pose is a lane group's tail, on the scalar path.
            let last = chain.fk(&qs[n - 1], &mut ws).to_rows();
            assert_eq!(&one[16 * (n - 1)..], last.as_flattened());
            let (mut one, mut many) = (vec![0.0; 6 * n], vec![0.0; 6 * n]);
            holding_torques(&chain, &qs, &mut one, 1, isa);
            holding_torques(&chain, &qs, &mut many, 4, isa);
            assert!(
                one == many,
                "{}: torques differ between 1 and 4 threads",
                isa.name()
            );
        }
    }
}
