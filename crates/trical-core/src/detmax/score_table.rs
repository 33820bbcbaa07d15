//! Every candidate's 3×3 Gᵢ = Bᵢ A⁻¹ Bᵢᵀ, kept current as poses enter and leave the
//! selection, so that a score is a 3×3 determinant instead of three triangular solves.
//!
//! When A changes by s·BₖᵀBₖ (s = ±1), Woodbury gives
//! (A + s BₖᵀBₖ)⁻¹ = A⁻¹ − Vₖ (s I₃ + Gₖ)⁻¹ Vₖᵀ with Vₖ = A⁻¹Bₖᵀ, hence
//! Gᵢ' = Gᵢ − Pᵢ (s I₃ + Gₖ)⁻¹ Pᵢᵀ with Pᵢ = Bᵢ Vₖ: 9m multiply-adds a candidate, against
//! the ≈ 1.5 m² of the solves, in one pass over the pool (faer's matrix product measured
//! slower here: it packs the whole 3N × m pool again for every update). An exchange's two
//! updates (the addition, then the removal chosen from the scores after it) are staged
//! and applied in the same pass, which reads the pool (7 MB for the thesis plan) once
//! instead of twice; each candidate still gets the two updates' operations in order, so
//! the same bits as two passes. Rounding accumulates
//! with every update, so the table is recomputed from the factor after
//! [`REFILL_AFTER`] updates; the selection stays the one the solves would make.

use super::Pool;
use super::info::{Info, det_i3};
use crate::error::{CoreError, Result};

/// Updates after which the table is recomputed from scratch (bounds the rounding drift:
/// a fill costs what one exchange of the solves did).
pub(super) const REFILL_AFTER: usize = 32;

/// The Gᵢ of a pool and the buffers of their updates.
pub(super) struct ScoreTable {
    /// Gᵢ packed as [g00, g01, g02, g11, g12, g22].
    g: Vec<[f64; 6]>,
    /// Changes staged for the next pass over the pool, applied in order.
    staged: [Change; 2],
    since_fill: usize,
}

/// One rank-3 change A += s·BₖᵀBₖ as every Gᵢ sees it: Vₖ = A⁻¹Bₖᵀ (m×3 column-major,
/// A before the change) and (s I₃ + Gₖ)⁻¹.
struct Change {
    v: Vec<f64>,
    minv: [[f64; 3]; 3],
}

impl ScoreTable {
    pub(super) fn new(pool: &Pool) -> ScoreTable {
        let change = || Change {
            v: vec![0.0; 3 * pool.m],
            minv: [[0.0; 3]; 3],
        };
        ScoreTable {
            g: vec![[0.0; 6]; pool.len()],
            staged: [change(), change()],
            since_fill: 0,
        }
    }

    /// Every Gᵢ from scratch; `info` must hold the factor of the current A.
    pub(super) fn fill(&mut self, pool: &Pool, info: &mut Info) {
        for (i, g) in self.g.iter_mut().enumerate() {
            *g = info.gram(pool.block(i));
        }
        self.since_fill = 0;
    }

    /// Whether enough updates have accumulated that the next step should refill.
    pub(super) fn stale(&self) -> bool {
        self.since_fill >= REFILL_AFTER
    }

    /// det(A + BᵢᵀBᵢ) / det A (compared as is: the order of the log det ratios).
    #[inline]
    pub(super) fn add_score(&self, i: usize) -> f64 {
        positive(det_i3(&self.g[i], 1.0))
    }

    /// det(A − BᵢᵀBᵢ) / det A (the tests; an exchange reads the scores after a staged
    /// addition, [`ScoreTable::remove_score_after_staged`]).
    #[cfg(test)]
    pub(super) fn remove_score(&self, i: usize) -> f64 {
        positive(det_i3(&self.g[i], -1.0))
    }

    /// det(A' − BᵢᵀBᵢ) / det A' after the first staged change ([`ScoreTable::stage`]),
    /// A' = A + that change, without applying it to the table.
    pub(super) fn remove_score_after_staged(&self, pool: &Pool, i: usize) -> f64 {
        positive(det_i3(&self.staged_g(pool, i, 1), -1.0))
    }

    /// Every Gᵢ after A += sign·BₖᵀBₖ; `info` must hold the factor of A before the change.
    pub(super) fn update(
        &mut self,
        pool: &Pool,
        info: &mut Info,
        k: usize,
        sign: f64,
    ) -> Result<()> {
        self.stage(0, pool, info, k, sign, 0)?;
        self.commit(pool, 1);
        Ok(())
    }

    /// Stage change `slot` (0 or 1), A += sign·BₖᵀBₖ, for [`ScoreTable::commit`]; `info`
    /// must hold the factor of A before it (after the changes staged before it), and
    /// Gₖ is taken after the `after` changes staged before it.
    pub(super) fn stage(
        &mut self,
        slot: usize,
        pool: &Pool,
        info: &mut Info,
        k: usize,
        sign: f64,
        after: usize,
    ) -> Result<()> {
        let gk = self.staged_g(pool, k, after);
        let change = &mut self.staged[slot];
        info.solve(pool.block(k), &mut change.v);
        let inv = inverse_sym3([
            sign + gk[0],
            gk[1],
            gk[2],
            sign + gk[3],
            gk[4],
            sign + gk[5],
        ])
        .ok_or_else(|| CoreError::Numerical {
            what: format!("DETMAX update of candidate {k} is singular (sI + G not invertible)"),
        })?;
        let [i00, i01, i02, i11, i12, i22] = inv;
        change.minv = [[i00, i01, i02], [i01, i11, i12], [i02, i12, i22]];
        Ok(())
    }

    /// Gᵢ after the first `n` staged changes (the table unchanged).
    fn staged_g(&self, pool: &Pool, i: usize, n: usize) -> [f64; 6] {
        let mut g = self.g[i];
        for change in &self.staged[..n] {
            change.apply(&mut g, pool.block(i), pool.m);
        }
        g
    }

    /// Apply the first `n` staged changes to every Gᵢ, in order, in one pass over the
    /// pool (each candidate gets exactly the operations of `n` updates one after the
    /// other, so the same bits, with the pool read once: the pass is memory-bound).
    pub(super) fn commit(&mut self, pool: &Pool, n: usize) {
        let m = pool.m;
        let staged = &self.staged[..n];
        for (g, b) in self.g.iter_mut().zip(pool.blocks.chunks_exact(3 * m)) {
            for change in staged {
                change.apply(g, b, m);
            }
        }
        self.since_fill += n;
    }
}

impl Change {
    /// Gᵢ −= Pᵢ M⁻¹ Pᵢᵀ for candidate block `b` (3×m row-major), Pᵢ = Bᵢ Vₖ.
    #[inline(always)]
    fn apply(&self, g: &mut [f64; 6], b: &[f64], m: usize) {
        let minv = &self.minv;
        let (v0, rest) = self.v.split_at(m);
        let (v1, v2) = rest.split_at(m);
        // Pᵢ = Bᵢ Vₖ: nine dot products over the parameters.
        let pi = [
            dot3(&b[..m], v0, v1, v2),
            dot3(&b[m..2 * m], v0, v1, v2),
            dot3(&b[2 * m..3 * m], v0, v1, v2),
        ];
        // T = Pᵢ M⁻¹, then Gᵢ −= T Pᵢᵀ (its six distinct entries).
        let t: [[f64; 3]; 3] = std::array::from_fn(|r| {
            std::array::from_fn(|c| {
                pi[r][0] * minv[0][c] + pi[r][1] * minv[1][c] + pi[r][2] * minv[2][c]
            })
        });
        let tp = |r: usize, q: usize| t[r][0] * pi[q][0] + t[r][1] * pi[q][1] + t[r][2] * pi[q][2];
        g[0] -= tp(0, 0);
        g[1] -= tp(0, 1);
        g[2] -= tp(0, 2);
        g[3] -= tp(1, 1);
        g[4] -= tp(1, 2);
        g[5] -= tp(2, 2);
    }
}

/// `[row·v0, row·v1, row·v2]`, each with four running sums (over j mod 4, added as
/// (s₀ + s₁) + (s₂ + s₃)): one running sum per product is a chain of dependent adds the
/// CPU cannot overlap, four let it (and the compiler puts them in vector registers).
/// Plain products and sums, no fused multiply-add: the same bits on every x86-64.
#[inline(always)]
fn dot3(row: &[f64], v0: &[f64], v1: &[f64], v2: &[f64]) -> [f64; 3] {
    let n = row.len();
    let (v0, v1, v2) = (&v0[..n], &v1[..n], &v2[..n]);
    let mut acc = [[0.0; 4]; 3];
    let quads = row
        .chunks_exact(4)
        .zip(v0.chunks_exact(4))
        .zip(v1.chunks_exact(4).zip(v2.chunks_exact(4)));
    for ((x, a), (b, c)) in quads {
        for l in 0..4 {
            acc[0][l] += x[l] * a[l];
            acc[1][l] += x[l] * b[l];
            acc[2][l] += x[l] * c[l];
        }
    }
    for j in n - n % 4..n {
        acc[0][0] += row[j] * v0[j];
        acc[1][0] += row[j] * v1[j];
        acc[2][0] += row[j] * v2[j];
    }
    [
        (acc[0][0] + acc[0][1]) + (acc[0][2] + acc[0][3]),
        (acc[1][0] + acc[1][1]) + (acc[1][2] + acc[1][3]),
        (acc[2][0] + acc[2][1]) + (acc[2][2] + acc[2][3]),
    ]
}

/// Whether score `s` beats `best` as their logarithms compare (the solves' order, where a
/// tie in ln keeps the earlier candidate): the `ln` is taken only when the two are within
/// 1e-9 of each other, where it can turn ulp-apart twins (a pose and its wrist flip)
/// into a tie.
#[inline]
pub(super) fn better(s: f64, best: f64) -> bool {
    if s <= best {
        false
    } else if s > best * (1.0 + 1e-9) {
        true
    } else {
        s.ln() > best.ln()
    }
}

/// A determinant ratio, or −∞ where it is not positive (a change that would leave A
/// singular, or NaN): the order the log det ratios of the solves give.
#[inline]
fn positive(det: f64) -> f64 {
    if det > 0.0 { det } else { f64::NEG_INFINITY }
}

/// The inverse of a symmetric 3×3 packed as [a00, a01, a02, a11, a12, a22] (by
/// cofactors), or `None` when it is singular or not finite.
fn inverse_sym3(s: [f64; 6]) -> Option<[f64; 6]> {
    let [a, b, c, d, e, f] = s;
    let c00 = d * f - e * e;
    let c01 = c * e - b * f;
    let c02 = b * e - c * d;
    let det = a * c00 + b * c01 + c * c02;
    if !det.is_finite() || det.abs() <= f64::MIN_POSITIVE {
        return None;
    }
    let r = 1.0 / det;
    Some([
        c00 * r,
        c01 * r,
        c02 * r,
        (a * f - c * c) * r,
        (b * c - a * e) * r,
        (a * d - b * b) * r,
    ])
}

#[cfg(test)]
mod tests {
    use super::inverse_sym3;

    #[test]
    fn the_packed_inverse_times_the_matrix_is_the_identity() {
        let s = [4.0, 1.0, -0.5, 3.0, 0.25, 2.0];
        let inv = inverse_sym3(s).unwrap();
        let full = |x: [f64; 6]| [[x[0], x[1], x[2]], [x[1], x[3], x[4]], [x[2], x[4], x[5]]];
        let (a, b) = (full(s), full(inv));
        for r in 0..3 {
            for c in 0..3 {
                let v: f64 = (0..3).map(|k| a[r][k] * b[k][c]).sum();
                assert!(
                    (v - f64::from(u8::from(r == c))).abs() < 1e-14,
                    "({r},{c}) = {v}"
                );
            }
        }
        assert!(inverse_sym3([1.0, 1.0, 0.0, 1.0, 0.0, 1.0]).is_none());
        assert!(inverse_sym3([f64::NAN, 0.0, 0.0, 1.0, 0.0, 1.0]).is_none());
    }
}
