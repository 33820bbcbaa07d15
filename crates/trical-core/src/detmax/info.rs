//! The information matrix A = ridge·I + Σ BᵢᵀBᵢ of a selection, its Cholesky factor, and
//! the solves with that factor that DETMAX's scores and updates need.

use crate::error::{CoreError, Result};

/// A selection's information matrix (m×m, row-major) with its lower Cholesky factor and a
/// solve buffer: allocated once per run, reused by every start and exchange.
pub(super) struct Info {
    m: usize,
    a: Vec<f64>,
    l: Vec<f64>,
    /// W = L⁻¹Bᵀ of the last block solved: three rows of m.
    w: Vec<f64>,
}

impl Info {
    pub(super) fn new(m: usize) -> Info {
        Info {
            m,
            a: vec![0.0; m * m],
            l: vec![0.0; m * m],
            w: vec![0.0; 3 * m],
        }
    }

    /// A = ridge·I: the empty selection, kept invertible.
    pub(super) fn reset(&mut self, ridge: f64) {
        let m = self.m;
        self.a.iter_mut().for_each(|x| *x = 0.0);
        for i in 0..m {
            self.a[i * m + i] = ridge;
        }
    }

    /// A ± BᵀB.
    pub(super) fn update(&mut self, b: &[f64], sign: f64) {
        super::add_outer(&mut self.a, self.m, b, sign);
    }

    /// Cholesky of A into L (row-major lower); false if A is not positive definite.
    pub(super) fn factor(&mut self) -> bool {
        let m = self.m;
        for i in 0..m {
            for j in 0..=i {
                let mut s = self.a[i * m + j];
                for k in 0..j {
                    s -= self.l[i * m + k] * self.l[j * m + k];
                }
                if i == j {
                    if s.is_nan() || s <= 0.0 {
                        return false;
                    }
                    self.l[i * m + i] = s.sqrt();
                } else {
                    self.l[i * m + j] = s / self.l[j * m + j];
                }
            }
        }
        true
    }

    /// [`Info::factor`], or the error that the matrix lost positive definiteness.
    pub(super) fn refactor(&mut self) -> Result<()> {
        if self.factor() {
            Ok(())
        } else {
            Err(CoreError::Numerical {
                what: "DETMAX information matrix lost positive definiteness".into(),
            })
        }
    }

    /// log det A from the factor.
    pub(super) fn log_det(&self) -> f64 {
        (0..self.m).map(|i| 2.0 * self.l[i * self.m + i].ln()).sum()
    }

    /// Forward substitution L W = Bᵀ for the three rows of a block at once (one pass
    /// over L).
    fn forward(&mut self, b: &[f64]) {
        let m = self.m;
        let (w0, rest) = self.w.split_at_mut(m);
        let (w1, w2) = rest.split_at_mut(m);
        let (b0, b1, b2) = (&b[..m], &b[m..2 * m], &b[2 * m..3 * m]);
        for i in 0..m {
            let li = &self.l[i * m..i * m + i];
            let (mut s0, mut s1, mut s2) = (b0[i], b1[i], b2[i]);
            for k in 0..i {
                let l = li[k];
                s0 -= l * w0[k];
                s1 -= l * w1[k];
                s2 -= l * w2[k];
            }
            let d = 1.0 / self.l[i * m + i];
            w0[i] = s0 * d;
            w1[i] = s1 * d;
            w2[i] = s2 * d;
        }
    }

    /// G = B A⁻¹ Bᵀ = WᵀW of a block, packed as [g00, g01, g02, g11, g12, g22].
    pub(super) fn gram(&mut self, b: &[f64]) -> [f64; 6] {
        self.forward(b);
        let m = self.m;
        let w = &self.w;
        let dot = |p: usize, q: usize| -> f64 {
            w[p * m..(p + 1) * m]
                .iter()
                .zip(&w[q * m..(q + 1) * m])
                .map(|(x, y)| x * y)
                .sum()
        };
        [
            dot(0, 0),
            dot(0, 1),
            dot(0, 2),
            dot(1, 1),
            dot(1, 2),
            dot(2, 2),
        ]
    }

    /// V = A⁻¹Bᵀ of a block into `v` (m×3, column-major): forward, then backward
    /// substitution with Lᵀ.
    pub(super) fn solve(&mut self, b: &[f64], v: &mut [f64]) {
        self.forward(b);
        let m = self.m;
        for c in 0..3 {
            let w = &self.w[c * m..(c + 1) * m];
            let vc = &mut v[c * m..(c + 1) * m];
            for i in (0..m).rev() {
                let mut s = w[i];
                for k in i + 1..m {
                    s -= self.l[k * m + i] * vc[k];
                }
                vc[i] = s / self.l[i * m + i];
            }
        }
    }

    /// log det(I₃ + sign·B A⁻¹ Bᵀ) by three triangular solves: the score of a block
    /// computed from scratch (the reference for the incremental table).
    pub(super) fn score(&mut self, b: &[f64], sign: f64) -> f64 {
        let g = self.gram(b);
        log_det_i3(&g, sign)
    }
}

/// det(I₃ + sign·G) for a symmetric G packed as [g00, g01, g02, g11, g12, g22]: the factor
/// by which det A changes when the block enters (+1) or leaves (−1). The exchanges compare
/// these directly (the logarithm is monotone, and the hot loops need no `ln`).
#[inline]
pub(super) fn det_i3(g: &[f64; 6], sign: f64) -> f64 {
    let [a, b, c, d, e, f] = g.map(|x| sign * x);
    let (a, d, f) = (1.0 + a, 1.0 + d, 1.0 + f);
    // Rows (a b c), (b d e), (c e f), expanded along the first row.
    a * (d * f - e * e) - b * (b * f - e * c) + c * (b * e - d * c)
}

/// ln [`det_i3`]; −∞ when the determinant is not positive (a removal that would leave A
/// singular).
pub(super) fn log_det_i3(g: &[f64; 6], sign: f64) -> f64 {
    let det = det_i3(g, sign);
    if det > 0.0 {
        det.ln()
    } else {
        f64::NEG_INFINITY
    }
}
