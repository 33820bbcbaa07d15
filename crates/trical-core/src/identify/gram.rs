//! The Gram matrix `JᵀJ` of a tall, narrow column-major matrix on the SIMD lanes.
//!
//! The identification forms it once a linearisation (240 × 25 for 80 tracker points):
//! faer's general triangular product took 12 µs there, its packing and blocking made for
//! large matrices. Here each column is held against four others at a time down the rows,
//! two rows of registers at once into eight sums (five loads a four products).
//! The order of the sums is fixed by the instruction set, so a run is reproducible on
//! one machine; across instruction sets the entries agree to rounding (tests).

use pulp::{Simd, WithSimd};

use crate::simd::{self, Isa, Lanes, MAX_LANES, ScalarPath};

/// Columns a column is held against at once.
const BLOCK: usize = 4;

/// The lower triangle (`out[a · m + b]`, b ≤ a) of `jᵀj` for the column-major `rows × m`
/// matrix `j`, on instruction set `isa` (the scalar path for one this CPU lacks).
pub(super) fn lower_gram(j: &[f64], rows: usize, m: usize, out: &mut [f64], isa: Isa) {
    simd::dispatch(isa, Kernel { j, rows, m, out });
}

/// `out[a] = j_aᵀ e` for every column `a` of the column-major `rows × m` matrix `j`, on
/// instruction set `isa` (the scalar path for one this CPU lacks): the right-hand side
/// of the normal equations, in the Gram kernel's order of sums.
pub(super) fn column_dots(j: &[f64], rows: usize, e: &[f64], out: &mut [f64], isa: Isa) {
    simd::dispatch(isa, Dots { j, rows, e, out });
}

impl ScalarPath for Dots<'_> {
    fn scalar(self) {
        for (a, o) in self.out.iter_mut().enumerate() {
            let col = &self.j[a * self.rows..(a + 1) * self.rows];
            *o = col.iter().zip(self.e).map(|(x, y)| x * y).sum();
        }
    }
}

struct Dots<'a> {
    j: &'a [f64],
    rows: usize,
    e: &'a [f64],
    out: &'a mut [f64],
}

impl WithSimd for Dots<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, s: S) {
        let Dots { j, rows, e, out } = self;
        let (ye, te) = S::as_simd_f64s(&e[..rows]);
        let zero = Lanes::splat(s, 0.0);
        let mut t = [0.0; MAX_LANES];
        for (a, o) in out.iter_mut().enumerate() {
            let (xa, ta) = S::as_simd_f64s(&j[a * rows..(a + 1) * rows]);
            let n = xa.len().min(ye.len());
            // Four independent sums down the rows.
            let (xa, y) = (&xa[..n], &ye[..n]);
            let mut acc = [zero; 4];
            for k in (0..n - n % 4).step_by(4) {
                for h in 0..4 {
                    acc[h] = Lanes { v: xa[k + h], s }.mul_add(Lanes { v: y[k + h], s }, acc[h]);
                }
            }
            for k in n - n % 4..n {
                acc[0] = Lanes { v: xa[k], s }.mul_add(Lanes { v: y[k], s }, acc[0]);
            }
            ((acc[0] + acc[1]) + (acc[2] + acc[3])).store(&mut t);
            let tail: f64 = ta.iter().zip(te).map(|(x, y)| x * y).sum();
            *o = t[..S::F64_LANES].iter().sum::<f64>() + tail;
        }
    }
}

struct Kernel<'a> {
    j: &'a [f64],
    rows: usize,
    m: usize,
    out: &'a mut [f64],
}

impl ScalarPath for Kernel<'_> {
    fn scalar(self) {
        let Kernel { j, rows, m, out } = self;
        let column = |c: usize| &j[c * rows..(c + 1) * rows];
        for a in 0..m {
            for b in 0..=a {
                out[a * m + b] = column(a).iter().zip(column(b)).map(|(x, y)| x * y).sum();
            }
        }
    }
}

impl WithSimd for Kernel<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, s: S) {
        let Kernel { j, rows, m, out } = self;
        // Each column as registers and a scalar tail.
        let column = |c: usize| S::as_simd_f64s(&j[c * rows..(c + 1) * rows]);
        let lanes = S::F64_LANES;
        let zero = Lanes::splat(s, 0.0);
        let mut t = [0.0; MAX_LANES];
        for a in 0..m {
            let (xa, ta) = column(a);
            let mut b = 0;
            while b <= a {
                let width = (a + 1 - b).min(BLOCK);
                let cb: [(&[S::f64s], &[f64]); BLOCK] =
                    std::array::from_fn(|i| column(b + i.min(width - 1)));
                // Two rows of registers at a time into separate sums: eight independent
                // chains of products, enough to hide the latency of each.
                let n = xa.len();
                let yb: [&[S::f64s]; BLOCK] = std::array::from_fn(|i| &cb[i].0[..n]);
                let mut acc = [[zero; BLOCK]; 2];
                for k in (0..n - n % 2).step_by(2) {
                    for h in 0..2 {
                        let x = Lanes { v: xa[k + h], s };
                        for i in 0..BLOCK {
                            acc[h][i] = x.mul_add(Lanes { v: yb[i][k + h], s }, acc[h][i]);
                        }
                    }
                }
                if n % 2 == 1 {
                    let x = Lanes { v: xa[n - 1], s };
                    for i in 0..BLOCK {
                        acc[1][i] = x.mul_add(Lanes { v: yb[i][n - 1], s }, acc[1][i]);
                    }
                }
                for i in 0..width {
                    (acc[0][i] + acc[1][i]).store(&mut t);
                    let tail: f64 = ta.iter().zip(cb[i].1).map(|(x, y)| x * y).sum();
                    out[a * m + b + i] = t[..lanes].iter().sum::<f64>() + tail;
                }
                b += width;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_instruction_set_gives_the_gram_matrix_and_the_column_dots() {
        // Against the plain sums of products, on a matrix whose row count is no multiple
        // of any lane count and whose column count no multiple of the block.
        let (rows, m) = (243, 11);
        let mut next = super::super::test_rng(7);
        let j: Vec<f64> = (0..rows * m).map(|_| next()).collect();
        let e: Vec<f64> = (0..rows).map(|r| (r as f64 * 0.37).sin()).collect();
        for isa in Isa::available() {
            let mut dots = vec![f64::NAN; m];
            column_dots(&j, rows, &e, &mut dots, isa);
            for (a, d) in dots.iter().enumerate() {
                let want: f64 = (0..rows).map(|r| j[a * rows + r] * e[r]).sum();
                assert!(
                    (d - want).abs() < 1e-12 * rows as f64,
                    "{} dot {a}",
                    isa.name()
                );
            }
            let mut got = vec![f64::NAN; m * m];
            lower_gram(&j, rows, m, &mut got, isa);
            for a in 0..m {
                for b in 0..=a {
                    let want: f64 = (0..rows).map(|r| j[a * rows + r] * j[b * rows + r]).sum();
                    let g = got[a * m + b];
                    assert!(
                        (g - want).abs() < 1e-12 * rows as f64,
                        "{} ({a}, {b}): {g} vs {want}",
                        isa.name()
                    );
                }
            }
        }
    }
}
