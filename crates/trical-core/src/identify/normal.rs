//! Gauss–Newton steps from the normal equations, for the iterations after the rank is
//! known.
//!
//! The first linearisation decomposes the scaled Jacobian (eigen or SVD, module docs of
//! [`super`]) and checks every direction. When all are determined (with a margin,
//! [`DETERMINED_MARGIN`], where a truncated solution is asked for), a later step is the same Levenberg–Marquardt step computed
//! without the decomposition: `(N + λI) x = g` with `N = D JᵀJ D`, `g = D Jᵀe` and
//! `D = diag(1/scale)`, by Cholesky (m³/6 flops against the decomposition's ~9m³), from
//! J as it was built, neither copied nor scaled. The decomposition and the rank check
//! come back at the solution, for the statistics, and wherever the rank is in doubt: a Cholesky pivot that
//! loses more than [`PIVOT_FLOOR`] of its column sends that iteration to the
//! decomposition, and its rank check, again.

/// Where a truncated solution is asked for, a direction counts as determined with margin
/// when its scaled singular value is this many times above both refusal bounds
/// (`rank_tolerance · s_max` and `1/max_std_mm`): a Gauss–Newton step moves the model by
/// calibration-sized amounts (mm, 0.1°), which changes a singular value by far less than
/// a factor of ten, so the truncated set cannot change under the normal-equation steps.
/// Without truncation no margin is needed: the rank check at the solution refuses what
/// became undetermined.
pub(super) const DETERMINED_MARGIN: f64 = 10.0;

/// A Cholesky pivot below this fraction of its diagonal entry (the part of a column not
/// explained by the columns before it) puts the rank in doubt: 1e-8 of N's diagonal is a
/// sine of 1e-4 between a column and the span of the others, a condition number of N
/// far beyond the 1e8 (1e4 for J) the eigen path itself accepts.
pub(super) const PIVOT_FLOOR: f64 = 1e-8;

/// The scaled normal equations of one linearisation and the scratch of their solution.
pub(super) struct Normal {
    m: usize,
    /// `D JᵀJ D`, row-major m × m (both triangles).
    n: Vec<f64>,
    /// `D Jᵀe`.
    g: Vec<f64>,
    /// The Cholesky factor (lower triangle, row-major).
    l: Vec<f64>,
}

impl Normal {
    /// Scratch for `m` parameters.
    pub(super) fn new(m: usize) -> Normal {
        Normal {
            m,
            n: vec![0.0; m * m],
            g: vec![0.0; m],
            l: vec![0.0; m * m],
        }
    }

    /// Form `N` and `g` from the column-major `rows × m` Jacobian `j`, residuals `e` and
    /// column scales `scale`.
    pub(super) fn accumulate(&mut self, j: &[f64], e: &[f64], rows: usize, scale: &[f64]) {
        gram_into(j, rows, self.m, Some(scale), &mut self.n);
        for (a, g) in self.g.iter_mut().enumerate() {
            *g = dot(&j[a * rows..(a + 1) * rows], e) / scale[a];
        }
    }

    /// `N` as last accumulated (row-major m × m).
    pub(super) fn gram(&self) -> &[f64] {
        &self.n
    }

    /// Solve `(N + λI) x = g` into `x`; false (x unspecified) when a pivot falls below
    /// [`PIVOT_FLOOR`] of its diagonal entry or is not a positive number.
    pub(super) fn solve(&mut self, lambda: f64, x: &mut [f64]) -> bool {
        let m = self.m;
        let (n, l) = (&self.n, &mut self.l);
        for i in 0..m {
            for k in 0..=i {
                let mut s = n[i * m + k] + if i == k { lambda } else { 0.0 };
                s -= dot(&l[i * m..i * m + k], &l[k * m..k * m + k]);
                if i == k {
                    let diag = n[i * m + i] + lambda;
                    if s.is_nan() || s <= PIVOT_FLOOR * diag {
                        return false;
                    }
                    l[i * m + i] = s.sqrt();
                } else {
                    l[i * m + k] = s / l[k * m + k];
                }
            }
        }
        // L y = g, then Lᵀ x = y.
        for i in 0..m {
            x[i] = (self.g[i] - dot(&l[i * m..i * m + i], &x[..i])) / l[i * m + i];
        }
        for i in (0..m).rev() {
            let mut s = x[i];
            for k in i + 1..m {
                s -= l[k * m + i] * x[k];
            }
            x[i] = s / l[i * m + i];
        }
        true
    }
}

/// The Gram matrix `D jᵀj D` (m × m, symmetric, so row- and column-major alike) of the
/// column-major `rows × m` matrix `j`, `D = diag(1/scale)` (identity without `scale`):
/// one dot product of two columns per entry of the upper triangle.
pub(super) fn gram_into(j: &[f64], rows: usize, m: usize, scale: Option<&[f64]>, out: &mut [f64]) {
    let col = |c: usize| &j[c * rows..(c + 1) * rows];
    let s = |c: usize| scale.map_or(1.0, |s| s[c]);
    for a in 0..m {
        let ca = col(a);
        for b in a..m {
            let v = dot(ca, col(b)) / (s(a) * s(b));
            out[a * m + b] = v;
            out[b * m + a] = v;
        }
    }
}

/// `a · b` with four running sums (a single sum is one long chain of dependent adds,
/// four let the CPU overlap them and the compiler use vector registers).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a4, b4) = (a[..n].chunks_exact(4), b[..n].chunks_exact(4));
    let tail: f64 = a4
        .remainder()
        .iter()
        .zip(b4.remainder())
        .map(|(x, y)| x * y)
        .sum();
    let mut acc = [0.0; 4];
    for (x, y) in a4.zip(b4) {
        for k in 0..4 {
            acc[k] += x[k] * y[k];
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cholesky_step_is_the_least_squares_step_of_the_scaled_system() {
        // A random 60 × 7 system; nalgebra's SVD of the scaled matrix gives the reference
        // damped step V diag(s/(s²+λ)) Uᵀe.
        let (rows, m) = (60, 7);
        let mut seed = 12345u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let j: Vec<f64> = (0..rows * m).map(|_| next()).collect();
        let e: Vec<f64> = (0..rows).map(|_| next()).collect();
        let scale: Vec<f64> = (0..m).map(|k| 0.5 + k as f64).collect();
        let mut normal = Normal::new(m);
        normal.accumulate(&j, &e, rows, &scale);
        let js = nalgebra::DMatrix::from_fn(rows, m, |r, c| j[c * rows + r] / scale[c]);
        let svd = js.clone().svd(true, true);
        let ev = nalgebra::DVector::from_column_slice(&e);
        for lambda in [0.0, 0.3] {
            let mut x = vec![0.0; m];
            assert!(normal.solve(lambda, &mut x));
            let u = svd.u.as_ref().unwrap();
            let vt = svd.v_t.as_ref().unwrap();
            let mut want = nalgebra::DVector::zeros(m);
            for c in 0..m {
                let s = svd.singular_values[c];
                let f = s / (s * s + lambda) * u.column(c).dot(&ev);
                want += vt.row(c).transpose() * f;
            }
            for k in 0..m {
                assert!(
                    (x[k] - want[k]).abs() < 1e-12,
                    "λ {lambda}: {} vs {}",
                    x[k],
                    want[k]
                );
            }
        }
    }

    #[test]
    fn a_dependent_column_puts_the_rank_in_doubt() {
        let (rows, m) = (30, 3);
        let mut j = vec![0.0; rows * m];
        for r in 0..rows {
            let t = r as f64 * 0.1;
            j[r] = t.sin();
            j[rows + r] = t.cos();
            j[2 * rows + r] = 2.0 * t.sin() - 0.5 * t.cos(); // in the span of the others
        }
        let mut normal = Normal::new(m);
        normal.accumulate(&j, &vec![1.0; rows], rows, &[1.0; 3]);
        assert!(!normal.solve(0.0, &mut [0.0; 3]));
        j[2 * rows + 7] += 0.5; // now independent
        normal.accumulate(&j, &vec![1.0; rows], rows, &[1.0; 3]);
        assert!(normal.solve(0.0, &mut [0.0; 3]));
    }
}
