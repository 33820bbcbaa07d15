//! Eigenvalues of a small dense symmetric matrix, without eigenvectors: Householder
//! reduction to tridiagonal form, then the implicit QL iteration with Wilkinson-type
//! shifts (the classical `tred2`/`tqli` pair without the accumulation of the
//! transformations; Golub & Van Loan §8.3).
//!
//! Why not nalgebra's `symmetric_eigenvalues`: on the identification's 25 × 25 Gram
//! matrices it took ~30 µs (its generic Householder and Givens code), a tenth of a whole
//! identification; this takes a third of that. The tests hold it to nalgebra's values.

/// The eigenvalues of the symmetric `m × m` matrix `a` (row-major, both triangles;
/// overwritten), in no particular order. None if the iteration does
/// not converge within 60 sweeps of a value or a value is not finite (the caller falls
/// back to a full decomposition).
pub(super) fn symmetric_eigenvalues(a: &mut [f64], m: usize) -> Option<Vec<f64>> {
    if m == 0 {
        return Some(Vec::new());
    }
    let (mut d, mut e) = tridiagonalize(a, m);
    ql_implicit(&mut d, &mut e)?;
    d.iter().all(|x| x.is_finite()).then_some(d)
}

/// Householder reduction of the symmetric `a` to a tridiagonal matrix
/// with the same eigenvalues: its diagonal `d` and subdiagonal `e` (`e[i]` between rows
/// i and i + 1; `e[m − 1] = 0`).
fn tridiagonalize(a: &mut [f64], m: usize) -> (Vec<f64>, Vec<f64>) {
    let mut e = vec![0.0; m];
    let mut v = vec![0.0; m];
    let mut w = vec![0.0; m];
    for k in 0..m.saturating_sub(2) {
        // x = a[k+1.., k]; H = I − β v vᵀ maps x to α e₁.
        let norm = (k + 1..m)
            .map(|i| a[i * m + k] * a[i * m + k])
            .sum::<f64>()
            .sqrt();
        if norm == 0.0 {
            e[k] = 0.0;
            continue;
        }
        let x0 = a[(k + 1) * m + k];
        let alpha = if x0 > 0.0 { -norm } else { norm };
        for i in k + 1..m {
            v[i] = a[i * m + k];
        }
        v[k + 1] -= alpha;
        let vv: f64 = (k + 1..m).map(|i| v[i] * v[i]).sum();
        e[k] = alpha;
        if vv == 0.0 {
            continue;
        }
        let beta = 2.0 / vv;
        // p = β A₂₂ v, w = p − (β pᵀv / 2) v, A₂₂ ← A₂₂ − v wᵀ − w vᵀ: both triangles,
        // row by row (contiguous, which the compiler vectorises; twice the flops of one
        // triangle and still faster).
        for i in k + 1..m {
            let row = &a[i * m + k + 1..(i + 1) * m];
            w[i] = beta * row.iter().zip(&v[k + 1..]).map(|(x, y)| x * y).sum::<f64>();
        }
        let half = 0.5 * beta * (k + 1..m).map(|i| w[i] * v[i]).sum::<f64>();
        for i in k + 1..m {
            w[i] -= half * v[i];
        }
        for i in k + 1..m {
            let (vi, wi) = (v[i], w[i]);
            let row = &mut a[i * m + k + 1..(i + 1) * m];
            for ((x, vj), wj) in row.iter_mut().zip(&v[k + 1..]).zip(&w[k + 1..]) {
                *x -= vi * wj + wi * vj;
            }
        }
    }
    if m >= 2 {
        e[m - 2] = a[(m - 1) * m + m - 2];
    }
    let d = (0..m).map(|i| a[i * m + i]).collect();
    (d, e)
}

/// The eigenvalues of the symmetric tridiagonal matrix (`d`, `e`) into `d`, by implicit
/// QL steps with a shift from the leading 2 × 2 block; None without convergence.
fn ql_implicit(d: &mut [f64], e: &mut [f64]) -> Option<()> {
    let n = d.len();
    for l in 0..n {
        let mut iterations = 0;
        loop {
            // The first negligible subdiagonal entry at or after l splits the matrix.
            let mut m = l;
            while m + 1 < n {
                let dd = d[m].abs() + d[m + 1].abs();
                if e[m].abs() <= f64::EPSILON * dd {
                    break;
                }
                m += 1;
            }
            if m == l {
                break;
            }
            iterations += 1;
            if iterations > 60 {
                return None;
            }
            let mut g = (d[l + 1] - d[l]) / (2.0 * e[l]);
            // √(x² + y²) rather than `hypot`: libm's guards against overflow cost a
            // tenth of the identification, and Gram matrices of unit-RMS columns are
            // nowhere near 1e150 (an overflow ends as a non-finite value: None).
            let mut r = (g * g + 1.0).sqrt();
            g = d[m] - d[l] + e[l] / (g + r.copysign(g));
            let (mut s, mut c, mut p) = (1.0, 1.0, 0.0);
            let mut underflow = false;
            for i in (l..m).rev() {
                let f = s * e[i];
                let b = c * e[i];
                r = (f * f + g * g).sqrt();
                e[i + 1] = r;
                if r == 0.0 {
                    // The rotation underflowed: deflate and start this value again.
                    d[i + 1] -= p;
                    e[m] = 0.0;
                    underflow = true;
                    break;
                }
                s = f / r;
                c = g / r;
                g = d[i + 1] - p;
                r = (d[i] - g) * s + 2.0 * c * b;
                p = s * r;
                d[i + 1] = g + p;
                g = c * r - b;
            }
            if underflow {
                continue;
            }
            d[l] -= p;
            e[l] = g;
            e[m] = 0.0;
        }
    }
    Some(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic generator in [−0.5, 0.5).
    fn rng(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed;
        move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        }
    }

    /// Ours and nalgebra's (an independent implementation), both sorted.
    fn both(a: &[f64], m: usize) -> (Vec<f64>, Vec<f64>) {
        let mut ours = symmetric_eigenvalues(&mut a.to_vec(), m).expect("converges");
        let theirs = nalgebra::DMatrix::from_row_slice(m, m, a).symmetric_eigenvalues();
        let mut theirs: Vec<f64> = theirs.iter().copied().collect();
        ours.sort_by(f64::total_cmp);
        theirs.sort_by(f64::total_cmp);
        (ours, theirs)
    }

    fn assert_close(a: &[f64], m: usize, what: &str) {
        let (ours, theirs) = both(a, m);
        let scale = theirs
            .iter()
            .fold(0.0_f64, |s, x| s.max(x.abs()))
            .max(1e-300);
        for (x, y) in ours.iter().zip(&theirs) {
            assert!(
                (x - y).abs() <= 1e-13 * scale,
                "{what}: {x} vs {y} (scale {scale})"
            );
        }
    }

    #[test]
    fn random_symmetric_matrices_match_nalgebra() {
        for (seed, m) in [(1, 1), (2, 2), (3, 3), (4, 7), (5, 25), (6, 31), (7, 48)] {
            let mut next = rng(seed);
            let mut a = vec![0.0; m * m];
            for i in 0..m {
                for j in 0..=i {
                    let x = next();
                    a[i * m + j] = x;
                    a[j * m + i] = x;
                }
            }
            assert_close(&a, m, &format!("random {m}×{m}"));
        }
    }

    #[test]
    fn gram_matrices_over_sixteen_decades_match_nalgebra() {
        // JᵀJ of a 240 × 25 matrix with columns scaled over 1e-4..1e4 (a condition of
        // 1e16 in the Gram matrix): the small eigenvalues to the large one's rounding.
        let (rows, m) = (240, 25);
        let mut next = rng(11);
        let j: Vec<f64> = (0..rows * m)
            .map(|k| next() * 10f64.powf(-4.0 + 8.0 * (k / rows) as f64 / (m - 1) as f64))
            .collect();
        let mut g = vec![0.0; m * m];
        for a in 0..m {
            for b in 0..m {
                g[a * m + b] = (0..rows).map(|r| j[a * rows + r] * j[b * rows + r]).sum();
            }
        }
        assert_close(&g, m, "graded Gram");
    }

    #[test]
    fn special_structures_match_their_closed_forms() {
        // Zero, identity (one value, repeated), diagonal, and already tridiagonal (the
        // second-difference matrix: 2 − 2cos(kπ/(m+1))).
        let m = 9;
        let zero = vec![0.0; m * m];
        assert!(
            symmetric_eigenvalues(&mut zero.clone(), m)
                .unwrap()
                .iter()
                .all(|&x| x == 0.0)
        );
        let mut id = vec![0.0; m * m];
        let mut diag = vec![0.0; m * m];
        let mut lap = vec![0.0; m * m];
        for i in 0..m {
            id[i * m + i] = 1.0;
            diag[i * m + i] = (i as f64 - 4.0) * 1e3;
            lap[i * m + i] = 2.0;
            if i + 1 < m {
                lap[(i + 1) * m + i] = -1.0;
                lap[i * m + i + 1] = -1.0;
            }
        }
        for x in symmetric_eigenvalues(&mut id, m).unwrap() {
            assert!((x - 1.0).abs() < 1e-15);
        }
        let mut dv = symmetric_eigenvalues(&mut diag, m).unwrap();
        dv.sort_by(f64::total_cmp);
        for (i, x) in dv.iter().enumerate() {
            assert_eq!(*x, (i as f64 - 4.0) * 1e3);
        }
        let mut lv = symmetric_eigenvalues(&mut lap, m).unwrap();
        lv.sort_by(f64::total_cmp);
        for (k, x) in lv.iter().enumerate() {
            let want = 2.0 - 2.0 * ((k + 1) as f64 * std::f64::consts::PI / (m + 1) as f64).cos();
            assert!((x - want).abs() < 1e-14, "{x} vs {want}");
        }
    }

    #[test]
    fn non_finite_input_gives_none_not_nan() {
        let mut a = vec![1.0, 0.5, 0.5, f64::NAN];
        assert!(symmetric_eigenvalues(&mut a, 2).is_none());
        let mut b = vec![1.0, f64::INFINITY, f64::INFINITY, 1.0];
        assert!(symmetric_eigenvalues(&mut b, 2).is_none());
    }
}
