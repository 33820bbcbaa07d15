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
pub(crate) struct Normal {
    m: usize,
    /// `D JᵀJ D`, row-major m × m (both triangles).
    n: Vec<f64>,
    /// `D Jᵀe`.
    g: Vec<f64>,
    /// The Cholesky factor (lower triangle, row-major).
    l: Vec<f64>,
    /// The λ `l` is the factor of `N + λI` for (None: not factored since `N` changed).
    factored: Option<f64>,
    /// `N⁻¹` (row-major), and the scratch of its inversion.
    inv: Vec<f64>,
    w: Vec<f64>,
    /// A column of the factor as it is made.
    col: Vec<f64>,
}

/// What [`Normal::determined`] holds the bounds to: the rank check's refusal bounds and
/// the eigen path's conditioning ([`super::IdentifyOptions`], [`super::EIGEN_MAX_CONDITION`]).
pub(super) struct Limits {
    pub(super) rank_tolerance: f64,
    /// `max_std_mm`.
    pub(super) max_std: f64,
    pub(super) max_condition: f64,
    /// [`DETERMINED_MARGIN`] where a truncated solution is asked for, else 1.
    pub(super) margin: f64,
}

impl Normal {
    /// Scratch for `m` parameters.
    pub(crate) fn new(m: usize) -> Normal {
        Normal {
            m,
            n: vec![0.0; m * m],
            g: vec![0.0; m],
            l: vec![0.0; m * m],
            factored: None,
            inv: vec![0.0; m * m],
            w: vec![0.0; m * m],
            col: vec![0.0; m],
        }
    }

    /// Form `N` and `g` from the column-major `rows × m` Jacobian `j`, residuals `e` and
    /// column scales `scale`.
    pub(crate) fn accumulate(&mut self, j: &[f64], e: &[f64], rows: usize, scale: &[f64]) {
        gram_into(j, rows, self.m, Some(scale), &mut self.n);
        self.factored = None;
        super::gram::column_dots(j, rows, e, &mut self.g, crate::simd::Isa::detect());
        for (g, s) in self.g.iter_mut().zip(scale) {
            *g /= s;
        }
    }

    /// `N` as last accumulated (row-major m × m).
    pub(crate) fn gram(&self) -> &[f64] {
        &self.n
    }

    /// Solve `(N + λI) x = g` into `x`; false (x unspecified) when a pivot falls below
    /// [`PIVOT_FLOOR`] of its diagonal entry or is not a positive number.
    pub(crate) fn solve(&mut self, lambda: f64, x: &mut [f64]) -> bool {
        if !self.factor(lambda) {
            return false;
        }
        let (m, l) = (self.m, &self.l);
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

    /// Whether `N` shows every direction determined without a decomposition, from bounds
    /// on its extreme eigenvalues (the squared singular values of the scaled Jacobian):
    /// `s_max² ≤ tr N` and `s_min² ≥ 1 / ‖N⁻¹‖_F` (the Frobenius norm bounds the
    /// spectral one). Determined: the Cholesky factor exists, the conditioning is within
    /// the eigen path's (`s_max/s_min ≤ max_condition`) and
    /// `s_min > margin · max(rank_tolerance · s_max, 1/max_std)`, the refusal bounds of
    /// the decomposition's rank check. The bounds are loose by at most √m in s_max and
    /// m^¼ in s_min, so a doubtful case goes to the decomposition, never the other way.
    /// Some(the bound on s_max²) when determined, and then [`Normal::inverse`] is N⁻¹.
    pub(super) fn determined(&mut self, limits: &Limits) -> Option<f64> {
        let m = self.m;
        let trace: f64 = (0..m).map(|i| self.n[i * m + i]).sum();
        if !(trace.is_finite() && trace > 0.0 && self.factor(0.0)) {
            return None;
        }
        self.invert();
        let frobenius = self.inv.iter().map(|x| x * x).sum::<f64>().sqrt();
        if !frobenius.is_finite() || frobenius <= 0.0 {
            return None;
        }
        let (smax2, smin2) = (trace, 1.0 / frobenius);
        let bound = (limits.rank_tolerance * smax2.sqrt()).max(1.0 / limits.max_std);
        let conditioned = smax2 <= limits.max_condition * limits.max_condition * smin2;
        (conditioned && smin2.sqrt() > limits.margin * bound).then_some(smax2)
    }

    /// `N⁻¹` (row-major m × m) as [`Normal::determined`] last formed it: the covariance of
    /// the scaled parameters per unit variance.
    pub(super) fn inverse(&self) -> &[f64] {
        &self.inv
    }

    /// `N⁻¹ = L⁻ᵀ L⁻¹` from the factor of `N` into `self.inv`. Both products row by row,
    /// as sums of contiguous rows the compiler vectorises (5.3 µs on 25 × 25, where dot
    /// products down the columns took 8.9 µs).
    fn invert(&mut self) {
        let m = self.m;
        let l = &self.l;
        // W = L⁻¹ (lower triangle, row-major): row i of W L = e_i gives
        // W[i][..i] = −(Σ_{k<i} L[i][k] W[k][..=k]) / L[i][i], W[i][i] = 1 / L[i][i].
        let w = &mut self.w;
        for i in 0..m {
            let (done, rest) = w.split_at_mut(i * m);
            let row = &mut rest[..m];
            row[..i].fill(0.0);
            for k in 0..i {
                let lik = l[i * m + k];
                for (x, y) in row[..=k].iter_mut().zip(&done[k * m..k * m + k + 1]) {
                    *x += lik * y;
                }
            }
            let d = 1.0 / l[i * m + i];
            row[..i].iter_mut().for_each(|x| *x *= -d);
            row[i] = d;
        }
        // N⁻¹ = Wᵀ W = Σ_k W[k]ᵀ W[k] (row k of W has entries 0..=k): the lower
        // triangle, then mirrored.
        let inv = &mut self.inv;
        inv.fill(0.0);
        for k in 0..m {
            let row = &w[k * m..k * m + k + 1];
            for (a, &wa) in row.iter().enumerate() {
                for (x, y) in inv[a * m..a * m + a + 1].iter_mut().zip(row) {
                    *x += wa * y;
                }
            }
        }
        for a in 0..m {
            for b in 0..a {
                inv[b * m + a] = inv[a * m + b];
            }
        }
    }

    /// The Cholesky factor of `N + λI` into `self.l`; false when a pivot falls below
    /// [`PIVOT_FLOOR`] of its diagonal entry or is not a positive number.
    ///
    /// Right-looking: each column of L, then its outer product off the rows below, each
    /// row's update a contiguous sum the compiler vectorises (1.6 µs on 25 × 25, where
    /// a dot product an entry took 3.5 µs). A pivot is the diagonal entry left after the
    /// columns before it, as in the dot-product form.
    fn factor(&mut self, lambda: f64) -> bool {
        if self.factored == Some(lambda) {
            return true;
        }
        self.factored = None;
        let m = self.m;
        let (n, l, col) = (&self.n, &mut self.l, &mut self.col);
        for i in 0..m {
            l[i * m..i * m + i + 1].copy_from_slice(&n[i * m..i * m + i + 1]);
            l[i * m + i] += lambda;
        }
        for k in 0..m {
            let pivot = l[k * m + k];
            let diag = n[k * m + k] + lambda;
            if pivot.is_nan() || pivot <= PIVOT_FLOOR * diag {
                return false;
            }
            let d = pivot.sqrt();
            l[k * m + k] = d;
            for i in k + 1..m {
                col[i] = l[i * m + k] / d;
                l[i * m + k] = col[i];
            }
            for i in k + 1..m {
                let c = col[i];
                let row = &mut l[i * m + k + 1..i * m + i + 1];
                for (x, y) in row.iter_mut().zip(&col[k + 1..=i]) {
                    *x -= c * y;
                }
            }
        }
        self.factored = Some(lambda);
        true
    }
}

/// The Gram matrix `D jᵀj D` (m × m, symmetric, so row- and column-major alike) of the
/// column-major `rows × m` matrix `j`, `D = diag(1/scale)` (identity without `scale`):
/// the lower triangle on this CPU's SIMD lanes ([`super::gram`]), then scaled and
/// mirrored.
pub(super) fn gram_into(j: &[f64], rows: usize, m: usize, scale: Option<&[f64]>, out: &mut [f64]) {
    super::gram::lower_gram(j, rows, m, out, crate::simd::Isa::detect());
    let s = |c: usize| scale.map_or(1.0, |s| s[c]);
    for a in 0..m {
        for b in 0..=a {
            let v = out[a * m + b] / (s(a) * s(b));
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
        let mut next = super::super::test_rng(12345);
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

    fn limits(max_std: f64) -> Limits {
        Limits {
            rank_tolerance: 1e-8,
            max_std,
            max_condition: 1e4,
            margin: 1.0,
        }
    }

    #[test]
    fn determined_holds_bounds_of_the_eigenvalues_and_gives_the_inverse() {
        // A random 60 × 7 system scaled over two decades, against nalgebra's eigenvalues
        // and inverse of the same N.
        let (rows, m) = (60, 7);
        let mut next = super::super::test_rng(99);
        let j: Vec<f64> = (0..rows * m)
            .map(|k| next() * (1.0 + (k / rows) as f64 * 15.0))
            .collect();
        let scale: Vec<f64> = (0..m).map(|k| 0.5 + k as f64).collect();
        let mut normal = Normal::new(m);
        normal.accumulate(&j, &vec![0.0; rows], rows, &scale);
        let n = nalgebra::DMatrix::from_row_slice(m, m, normal.gram());
        let ev = n.clone().symmetric_eigenvalues();
        let (lmax, lmin) = (ev.max(), ev.min());
        let smax2 = normal.determined(&limits(1.0)).expect("well determined");
        assert!(smax2 >= lmax, "trace bound {smax2} below λmax {lmax}");
        let frob = normal.inverse().iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!(
            1.0 / frob <= lmin,
            "Frobenius bound {} above λmin {lmin}",
            1.0 / frob
        );
        let inv = n.try_inverse().expect("invertible");
        for a in 0..m {
            for b in 0..m {
                let (x, y) = (normal.inverse()[a * m + b], inv[(a, b)]);
                assert!(
                    (x - y).abs() <= 1e-12 * inv.amax(),
                    "N⁻¹[{a},{b}] {x} vs {y}"
                );
            }
        }
        // A σ bound above what the data give (1/s_min² of every direction exceeds it):
        // in doubt, so the caller decomposes.
        assert!(normal.determined(&limits(0.1 / lmin.sqrt())).is_none());
        // Columns scaled so that the condition exceeds the eigen path's: in doubt.
        let wide: Vec<f64> = (0..m).map(|k| 10f64.powi(3 * k as i32)).collect();
        normal.accumulate(&j, &vec![0.0; rows], rows, &wide);
        assert!(normal.determined(&limits(1e30)).is_none());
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
        assert!(normal.determined(&limits(1.0)).is_none());
        j[2 * rows + 7] += 0.5; // now independent
        normal.accumulate(&j, &vec![1.0; rows], rows, &[1.0; 3]);
        assert!(normal.solve(0.0, &mut [0.0; 3]));
    }
}
