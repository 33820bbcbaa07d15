//! The accuracy objective: choose the probe poses that minimise the mean predicted
//! position variance over the user's validation poses (I-optimality), not O1.
//!
//! With the scaled information matrix M = Σ BᵢᵀBᵢ of the selected 3×m pose blocks and
//! W = (1/n) Σ_v J_vᵀJ_v of the validation poses' TCP Jacobians in the same column
//! scaling, the mean over the validation poses of the trace of the TCP's position
//! covariance is σ² · trace(W M⁻¹). The Woodbury identity scores a 3-row block B
//! without refactoring M: with G = B M⁻¹ Bᵀ and H = B M⁻¹ W M⁻¹ Bᵀ (3×3),
//!
//! - adding B lowers trace(W M⁻¹) by trace((I + G)⁻¹ H);
//! - removing a selected B raises it by trace((I − G)⁻¹ H).
//!
//! The exchange is DETMAX's (`detmax`): add the pool pose that lowers the objective most,
//! remove, among the selected poses of the same ball, the one whose loss hurts least,
//! stop when the pose just added is the one removed. The objective never increases. It
//! starts from the O1 selection (which is full rank), so a plan is first observable and
//! then tuned for where the user works. Each score costs O(m²) in reused buffers; M⁻¹
//! and M⁻¹WM⁻¹ are recomputed, O(m³), once per add or remove.

use nalgebra::{DMatrix, Matrix3};

use crate::detmax::Pool;
use crate::error::{CoreError, Result};

/// The result of [`improve`].
#[derive(Debug, Clone, PartialEq)]
pub struct AccuracySelection {
    /// Indices into the pool.
    pub poses: Vec<usize>,
    /// trace(W M⁻¹) of the start, per unit σ² (mm² per σ² of a reading).
    pub start_variance: f64,
    /// trace(W M⁻¹) of the result.
    pub variance: f64,
    /// Exchanges made.
    pub exchanges: usize,
}

/// W = (1/n) Σ JᵀJ of `n` scaled 3×m blocks (row-major, 3m values each), m×m.
pub fn variance_weights(blocks: &[f64], m: usize) -> Result<DMatrix<f64>> {
    let n = blocks.len() / (3 * m).max(1);
    if n == 0 || blocks.len() != 3 * m * n {
        return Err(CoreError::InvalidOption {
            name: "accuracy poses".into(),
            reason: "no validation pose to plan for".into(),
        });
    }
    let b = DMatrix::from_row_slice(3 * n, m, blocks);
    Ok(b.transpose() * &b / n as f64)
}

/// Reusable state: M, M⁻¹, A = M⁻¹WM⁻¹ and the per-candidate buffers.
struct State {
    m: usize,
    info: DMatrix<f64>,
    inv: DMatrix<f64>,
    a: DMatrix<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
}

impl State {
    fn new(pool: &Pool, sel: &[usize]) -> State {
        let m = pool.m;
        let mut s = State {
            m,
            info: DMatrix::zeros(m, m),
            inv: DMatrix::zeros(m, m),
            a: DMatrix::zeros(m, m),
            y: vec![0.0; 3 * m],
            z: vec![0.0; 3 * m],
        };
        for &i in sel {
            s.update(block(pool, i), 1.0);
        }
        s
    }

    fn update(&mut self, b: &[f64], sign: f64) {
        crate::detmax::add_outer(self.info.as_mut_slice(), self.m, b, sign);
    }

    /// M⁻¹ and A; false if M is not positive definite.
    fn refresh(&mut self, w: &DMatrix<f64>) -> bool {
        let Some(ch) = self.info.clone().cholesky() else {
            return false;
        };
        self.inv = ch.inverse();
        self.a = &self.inv * w * &self.inv;
        true
    }

    /// trace(W M⁻¹).
    fn variance(&self, w: &DMatrix<f64>) -> f64 {
        w.component_mul(&self.inv).sum()
    }

    /// trace((I ± G)⁻¹ H) for block `b` (sign +1: the gain of adding it, −1: the loss of
    /// removing it); −∞ where I − G is singular (removing it would lose rank).
    fn score(&mut self, b: &[f64], sign: f64) -> f64 {
        let m = self.m;
        // y = B M⁻¹, z = B A (3×m each).
        for r in 0..3 {
            let row = &b[r * m..(r + 1) * m];
            for j in 0..m {
                let (mut sy, mut sz) = (0.0, 0.0);
                for (k, bk) in row.iter().enumerate() {
                    if *bk != 0.0 {
                        sy += bk * self.inv[(k, j)];
                        sz += bk * self.a[(k, j)];
                    }
                }
                self.y[r * m + j] = sy;
                self.z[r * m + j] = sz;
            }
        }
        let mut g: Matrix3<f64> = Matrix3::identity();
        let mut h: Matrix3<f64> = Matrix3::zeros();
        for r in 0..3 {
            for c in 0..3 {
                let col = &b[c * m..(c + 1) * m];
                let (mut sg, mut sh) = (0.0, 0.0);
                for j in 0..m {
                    sg += self.y[r * m + j] * col[j];
                    sh += self.z[r * m + j] * col[j];
                }
                g[(r, c)] += sign * sg;
                h[(r, c)] = sh;
            }
        }
        match g.try_inverse() {
            Some(gi) if g.determinant() > 1e-12 => (gi * h).trace(),
            _ => f64::NEG_INFINITY,
        }
    }
}

fn block(pool: &Pool, i: usize) -> &[f64] {
    &pool.blocks[3 * pool.m * i..3 * pool.m * (i + 1)]
}

fn singular() -> CoreError {
    CoreError::Numerical {
        what: "the selection's information matrix is singular: plan for O1 first".into(),
    }
}

/// trace(W M⁻¹) of a selection (a full recomputation, for checks and reports).
pub fn mean_variance(pool: &Pool, sel: &[usize], w: &DMatrix<f64>) -> Result<f64> {
    let mut st = State::new(pool, sel);
    if !st.refresh(w) {
        return Err(singular());
    }
    Ok(st.variance(w))
}

/// The lowering of trace(W M⁻¹) each pool pose would give if added to `sel` (for tests
/// and diagnostics).
pub fn add_gains(pool: &Pool, sel: &[usize], w: &DMatrix<f64>) -> Result<Vec<f64>> {
    let mut st = State::new(pool, sel);
    if !st.refresh(w) {
        return Err(singular());
    }
    Ok((0..pool.len())
        .map(|i| st.score(block(pool, i), 1.0))
        .collect())
}

/// Exchange from `start` (each group keeps its count) until no exchange lowers
/// trace(W M⁻¹), at most `max_exchanges` times.
pub fn improve(
    pool: &Pool,
    start: &[usize],
    w: &DMatrix<f64>,
    max_exchanges: usize,
) -> Result<AccuracySelection> {
    if w.nrows() != pool.m || w.ncols() != pool.m {
        return Err(CoreError::InvalidOption {
            name: "accuracy weights".into(),
            reason: format!("{}×{} for {} parameters", w.nrows(), w.ncols(), pool.m),
        });
    }
    let mut sel = start.to_vec();
    let mut chosen = vec![false; pool.len()];
    for &i in &sel {
        chosen[i] = true;
    }
    let mut st = State::new(pool, &sel);
    if !st.refresh(w) {
        return Err(singular());
    }
    let start_variance = st.variance(w);
    let mut exchanges = 0;
    while exchanges < max_exchanges {
        // Add: the pose that lowers the objective most.
        let mut best = (f64::NEG_INFINITY, usize::MAX);
        for i in 0..pool.len() {
            if !chosen[i] {
                let g = st.score(block(pool, i), 1.0);
                if g > best.0 {
                    best = (g, i);
                }
            }
        }
        let (gain, add) = best;
        if add == usize::MAX || gain <= 0.0 {
            break;
        }
        st.update(block(pool, add), 1.0);
        if !st.refresh(w) {
            return Err(singular());
        }
        // Remove: in the same group, the selected pose (the new one included) whose
        // removal raises the objective least.
        let g = pool.group[add];
        let mut worst = (f64::INFINITY, usize::MAX);
        for &j in sel.iter().chain(std::iter::once(&add)) {
            if pool.group[j] == g {
                let loss = st.score(block(pool, j), -1.0);
                let loss = if loss.is_finite() {
                    loss
                } else {
                    f64::INFINITY
                };
                if loss < worst.0 {
                    worst = (loss, j);
                }
            }
        }
        let remove = worst.1;
        st.update(block(pool, remove), -1.0);
        if !st.refresh(w) {
            return Err(singular());
        }
        if remove == add {
            break;
        }
        chosen[add] = true;
        chosen[remove] = false;
        let k = sel.iter().position(|&j| j == remove).unwrap_or(0);
        sel[k] = add;
        exchanges += 1;
    }
    Ok(AccuracySelection {
        variance: st.variance(w),
        poses: sel,
        start_variance,
        exchanges,
    })
}
