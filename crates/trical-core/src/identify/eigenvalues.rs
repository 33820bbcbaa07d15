//! Eigenvalues of a small dense symmetric matrix, without eigenvectors: Householder
//! reduction to tridiagonal form (`tred2` without the accumulation of the
//! transformations; Golub & Van Loan §8.3), then the root-free QL iteration of LAPACK's
//! `dsterf` (Pal, Walker and Kahan).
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
    ql_root_free(&mut d, &mut e)?;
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

/// The eigenvalues of the symmetric tridiagonal matrix (`d`, `e`; `e` overwritten) into
/// `d`, by the root-free QL iteration of Pal, Walker and Kahan as LAPACK's `dsterf` runs
/// it: on the squared off-diagonal, so a step takes no square root and its chain of
/// dependent operations is two divisions long (the classical implicit QL's square root
/// and division were most of the eigenvalues' time). A shift from the leading 2 × 2
/// block, a 2 × 2 block solved in closed form. Each unreduced block is turned end for
/// end where its last diagonal entry is the smaller, which is `dsterf`'s choice between QL
/// and QR (only the values are wanted, so the order is free). On the identification's
/// Gram matrix that is 662 steps instead of 748. None without convergence.
fn ql_root_free(d: &mut [f64], e: &mut [f64]) -> Option<()> {
    let n = d.len();
    for x in e.iter_mut() {
        *x *= *x;
    }
    let mut l0 = 0;
    while l0 < n {
        let end = split_after(d, e, l0);
        if d[end].abs() < d[l0].abs() {
            d[l0..=end].reverse();
            e[l0..end].reverse();
        }
        ql_block(&mut d[l0..=end], &mut e[l0..=end])?;
        l0 = end + 1;
    }
    Some(())
}

/// Squared off-diagonals below this share of the product of their neighbours on the
/// diagonal are negligible (`dsterf`'s test).
const EPS2: f64 = f64::EPSILON * f64::EPSILON;

/// The last row of the unreduced block that starts at row `l`: the first negligible
/// squared off-diagonal at or after `l` ends it.
fn split_after(d: &[f64], e: &[f64], l: usize) -> usize {
    let mut m = l;
    while m + 1 < d.len() && e[m].abs() > EPS2 * (d[m] * d[m + 1]).abs() {
        m += 1;
    }
    m
}

/// The root-free QL iteration on one block (`e` squared; its last entry is not read).
fn ql_block(d: &mut [f64], e: &mut [f64]) -> Option<()> {
    let n = d.len();
    let mut l = 0;
    let mut iterations = 0;
    while l < n {
        // The first negligible off-diagonal at or after l splits the block there.
        let m = split_after(d, e, l);
        if m == l {
            l += 1;
            iterations = 0;
            continue;
        }
        if m == l + 1 {
            (d[l], d[l + 1]) = two_by_two(d[l], e[l].sqrt(), d[l + 1]);
            e[l] = 0.0;
            l += 2;
            iterations = 0;
            continue;
        }
        iterations += 1;
        if iterations > 60 {
            return None;
        }
        // The shift: the eigenvalue of the leading 2 × 2 block nearer d[l].
        let rte = e[l].sqrt();
        let mut sigma = (d[l + 1] - d[l]) / (2.0 * rte);
        // √(x² + 1) rather than `hypot` (see the unit-RMS note below).
        let r = (sigma * sigma + 1.0).sqrt();
        sigma = d[l] - rte / (sigma + r.copysign(sigma));
        let (mut c, mut s) = (1.0, 0.0);
        let mut gamma = d[m] - sigma;
        let mut p = gamma * gamma;
        for i in (l..m).rev() {
            // e[i] > 0 here (not negligible), so r > 0.
            let bb = e[i];
            let r = p + bb;
            if i + 1 != m {
                e[i + 1] = s * r;
            }
            // One reciprocal for c and s, and γ²/c as γ²·(r/p) (c = p/r): the two
            // divisions start together instead of one after the other.
            let old_c = c;
            let inv_r = 1.0 / r;
            let r_over_p = r / p;
            c = p * inv_r;
            s = bb * inv_r;
            let old_gamma = gamma;
            let alpha = d[i];
            gamma = c * (alpha - sigma) - s * old_gamma;
            d[i + 1] = old_gamma + (alpha - gamma);
            p = if c != 0.0 {
                gamma * gamma * r_over_p
            } else {
                old_c * bb
            };
        }
        e[l] = s * p;
        d[l] = sigma + gamma;
    }
    Some(())
}

/// The eigenvalues of `[[a, b], [b, c]]` (LAPACK's `dlae2`): the larger in magnitude
/// from the sum, the other from the determinant, without cancellation. Gram matrices of
/// unit-RMS columns are nowhere near overflow, so √(x² + y²) in place of `hypot` (an
/// overflow ends as a non-finite value: None).
fn two_by_two(a: f64, b: f64, c: f64) -> (f64, f64) {
    let (sm, adf, ab) = (a + c, (a - c).abs(), (2.0 * b).abs());
    let (acmx, acmn) = if a.abs() > c.abs() { (a, c) } else { (c, a) };
    let rt = (adf * adf + ab * ab).sqrt();
    if sm == 0.0 {
        return (0.5 * rt, -0.5 * rt);
    }
    let rt1 = 0.5 * (sm + rt.copysign(sm));
    (rt1, (acmx / rt1) * acmn - (b / rt1) * b)
}

#[cfg(test)]
mod tests {
    use super::*;

    use super::super::test_rng as rng;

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
