//! `Aligned`: a buffer of f64 whose first value sits on a cache line (64 bytes: one
//! AVX-512 register), for the arrays the batch kernels stream through.
//!
//! The allocator gives 16 bytes. At that offset every 8-lane load straddles two cache
//! lines, and the identification's Gram kernel (240 × 25, AVX-512) took 3.96 µs against
//! 2.13 µs from a 64-byte boundary (AVX2: 4.80 against 3.52 µs). Over-allocating by
//! seven values and starting at the first boundary needs no `unsafe`.

use std::ops::{Deref, DerefMut};

/// Values a cache line holds.
const LINE: usize = 8;

/// `len` f64 from a 64-byte boundary; derefs to the slice.
#[derive(Debug)]
pub struct Aligned {
    raw: Vec<f64>,
    start: usize,
    len: usize,
}

impl Aligned {
    /// `len` zeros.
    pub fn zeros(len: usize) -> Aligned {
        let raw = vec![0.0; len + LINE - 1];
        let misaligned = raw.as_ptr().addr() % (LINE * size_of::<f64>());
        let start = if misaligned == 0 {
            0
        } else {
            (LINE * size_of::<f64>() - misaligned) / size_of::<f64>()
        };
        Aligned { raw, start, len }
    }
}

/// A clone is aligned in its own allocation (a copy of `raw` would keep the original's
/// offset, right only by chance).
impl Clone for Aligned {
    fn clone(&self) -> Aligned {
        let mut a = Aligned::zeros(self.len);
        a.copy_from_slice(self);
        a
    }
}

impl Deref for Aligned {
    type Target = [f64];
    fn deref(&self) -> &[f64] {
        &self.raw[self.start..self.start + self.len]
    }
}

impl DerefMut for Aligned {
    fn deref_mut(&mut self) -> &mut [f64] {
        &mut self.raw[self.start..self.start + self.len]
    }
}

#[cfg(test)]
mod tests {
    use super::Aligned;

    #[test]
    fn every_buffer_starts_on_a_cache_line_and_holds_its_length() {
        for len in [0, 1, 7, 8, 9, 240 * 25, 100_000] {
            let mut a = Aligned::zeros(len);
            assert_eq!(a.len(), len);
            assert!(a.iter().all(|&x| x == 0.0));
            if len > 0 {
                assert_eq!(a.as_ptr().addr() % 64, 0, "len {len}");
                a[len - 1] = 1.0;
                assert_eq!(a.iter().sum::<f64>(), 1.0);
            }
            // A clone is aligned on its own allocation.
            let b = a.clone();
            if len > 0 {
                assert_eq!(b.as_ptr().addr() % 64, 0, "clone of len {len}");
            }
        }
    }
}
