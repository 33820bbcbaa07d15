//! DETMAX (thesis §4.4, Mitchell 1974): choose the probe poses that maximise O1.
//!
//! For a fixed number of poses n and a fixed column scaling, maximising
//! O1 = (σ1⋯σm)^{1/m}/√n is maximising det(JᵀJ) of the stacked 3×m pose blocks. With the
//! information matrix A = Σ BᵢᵀBᵢ and its Cholesky factor L, the matrix determinant lemma
//! scores a 3-row block B without any SVD:
//!
//! - adding: det(A + BᵀB) = det(A) · det(I₃ + WᵀW), W = L⁻¹Bᵀ;
//! - removing: det(A − BᵀB) = det(A) · det(I₃ − WᵀW).
//!
//! One exchange adds the pool pose that raises det most, then removes, among the selected
//! poses of the same ball (so every ball keeps its quota), the one whose loss hurts least;
//! it stops when the pose just added is the one removed. det never decreases. Each score
//! costs three triangular solves, O(m²), so a pass over a pool of N costs O(N·m²). The
//! first start is the greedy selection, the others random; the best is kept.
//! Deterministic for a given seed.

use rand::SeedableRng;
use rand::rngs::StdRng;
use rand::seq::SliceRandom;

use crate::error::{CoreError, Result};

/// A pool of candidate poses: for each, its ball (group) and its 3×m scaled Jacobian block
/// (row-major, 3m values).
#[derive(Debug, Clone)]
pub struct Pool {
    /// Number of parameters m.
    pub m: usize,
    /// The group (ball index, 0-based) of each pose.
    pub group: Vec<usize>,
    /// Blocks, 3m values each, pose after pose.
    pub blocks: Vec<f64>,
}

impl Pool {
    /// Number of poses.
    pub fn len(&self) -> usize {
        self.group.len()
    }
    /// Whether it is empty.
    pub fn is_empty(&self) -> bool {
        self.group.is_empty()
    }
    fn block(&self, i: usize) -> &[f64] {
        &self.blocks[3 * self.m * i..3 * self.m * (i + 1)]
    }
}

/// Options of [`detmax`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetmaxOptions {
    /// Random starts.
    pub starts: usize,
    /// Exchanges per start at most.
    pub max_exchanges: usize,
    /// Seed.
    pub seed: u64,
    /// Whether the first start is the greedy selection instead of a random one.
    pub greedy_start: bool,
}

impl Default for DetmaxOptions {
    fn default() -> Self {
        Self {
            starts: 4,
            max_exchanges: 500,
            seed: 0,
            greedy_start: true,
        }
    }
}

/// A selection and its quality.
#[derive(Debug, Clone, PartialEq)]
pub struct Selection {
    /// Indices into the pool, grouped as chosen.
    pub poses: Vec<usize>,
    /// log det(JᵀJ) of the selection.
    pub log_det: f64,
    /// Exchanges made by the winning start.
    pub exchanges: usize,
}

/// Reusable state: information matrix, its Cholesky factor, solve buffers.
struct State {
    m: usize,
    a: Vec<f64>,
    l: Vec<f64>,
    w: Vec<f64>,
}

impl State {
    fn new(m: usize) -> State {
        State {
            m,
            a: vec![0.0; m * m],
            l: vec![0.0; m * m],
            w: vec![0.0; 3 * m],
        }
    }

    /// A ± BᵀB.
    fn update(&mut self, b: &[f64], sign: f64) {
        add_outer(&mut self.a, self.m, b, sign);
    }

    /// Cholesky of A into L (row-major lower); false if A is not positive definite.
    fn factor(&mut self) -> bool {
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

    fn log_det(&self) -> f64 {
        (0..self.m).map(|i| 2.0 * self.l[i * self.m + i].ln()).sum()
    }

    /// log det(I₃ + sign·WᵀW) with W = L⁻¹Bᵀ (−∞ when not positive).
    fn score(&mut self, b: &[f64], sign: f64) -> f64 {
        let m = self.m;
        // Forward substitution L W = Bᵀ for the three rows at once (one pass over L).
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
        let w = &self.w;
        let dot = |p: usize, q: usize| -> f64 {
            w[p * m..(p + 1) * m]
                .iter()
                .zip(&w[q * m..(q + 1) * m])
                .map(|(x, y)| x * y)
                .sum()
        };
        let g = [
            [1.0 + sign * dot(0, 0), sign * dot(0, 1), sign * dot(0, 2)],
            [sign * dot(0, 1), 1.0 + sign * dot(1, 1), sign * dot(1, 2)],
            [sign * dot(0, 2), sign * dot(1, 2), 1.0 + sign * dot(2, 2)],
        ];
        let det = g[0][0] * (g[1][1] * g[2][2] - g[1][2] * g[2][1])
            - g[0][1] * (g[1][0] * g[2][2] - g[1][2] * g[2][0])
            + g[0][2] * (g[1][0] * g[2][1] - g[1][1] * g[2][0]);
        if det > 0.0 {
            det.ln()
        } else {
            f64::NEG_INFINITY
        }
    }
}

/// `a` (m×m, either storage order: the result is symmetric) ± BᵀB for a 3×m row-major
/// block `b`: the information of one pose added or taken away.
pub(crate) fn add_outer(a: &mut [f64], m: usize, b: &[f64], sign: f64) {
    for r in 0..3 {
        let row = &b[r * m..(r + 1) * m];
        for i in 0..m {
            let bi = row[i] * sign;
            if bi == 0.0 {
                continue;
            }
            let ai = &mut a[i * m..(i + 1) * m];
            for j in 0..m {
                ai[j] += bi * row[j];
            }
        }
    }
}

/// log det(JᵀJ) of a selection (a full recomputation, for checks and reports).
pub fn log_det_of(pool: &Pool, poses: &[usize]) -> f64 {
    let mut st = State::new(pool.m);
    for &i in poses {
        st.update(pool.block(i), 1.0);
    }
    if st.factor() {
        st.log_det()
    } else {
        f64::NEG_INFINITY
    }
}

/// The add-score of every pool pose against the selection `poses` (log det ratio), for
/// tests and diagnostics: `log det(A + BᵢᵀBᵢ) − log det(A)`.
pub fn add_scores(pool: &Pool, poses: &[usize]) -> Result<Vec<f64>> {
    let mut st = State::new(pool.m);
    for &i in poses {
        st.update(pool.block(i), 1.0);
    }
    if !st.factor() {
        return Err(CoreError::Numerical {
            what: "the selection's information matrix is singular".into(),
        });
    }
    Ok((0..pool.len())
        .map(|i| st.score(pool.block(i), 1.0))
        .collect())
}

/// The pool poses of every group, after checking that each group can meet its quota.
fn group_members(pool: &Pool, quota: &[usize]) -> Result<Vec<Vec<usize>>> {
    let groups = quota.len();
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); groups];
    for (i, &g) in pool.group.iter().enumerate() {
        if g < groups {
            members[g].push(i);
        }
    }
    for (g, q) in quota.iter().enumerate() {
        if members[g].len() < *q {
            return Err(CoreError::Planning {
                reason: format!(
                    "ball #{} has {} candidate poses for a quota of {q}: enlarge the pool or lower the per-ball quota",
                    g + 1,
                    members[g].len()
                ),
            });
        }
    }
    Ok(members)
}

/// A random selection within the quotas (the starts after the greedy one).
fn random_start(members: &[Vec<usize>], quota: &[usize], rng: &mut StdRng) -> Vec<usize> {
    let mut sel = Vec::with_capacity(quota.iter().sum());
    for (g, q) in quota.iter().enumerate() {
        let mut c = members[g].clone();
        c.shuffle(rng);
        sel.extend_from_slice(&c[..*q]);
    }
    sel
}

/// Factor the information matrix, or say that it lost positive definiteness.
fn refactor(st: &mut State) -> Result<()> {
    if st.factor() {
        Ok(())
    } else {
        Err(CoreError::Numerical {
            what: "DETMAX information matrix lost positive definiteness".into(),
        })
    }
}

/// Exchanges from the selection `sel` until the pose added is the one removed (or
/// `max_exchanges`); `st` holds the selection's information matrix. Returns the count.
fn exchange(
    st: &mut State,
    pool: &Pool,
    groups: usize,
    sel: &mut [usize],
    max_exchanges: usize,
) -> Result<usize> {
    let mut selected = vec![false; pool.len()];
    for &i in sel.iter() {
        selected[i] = true;
    }
    let mut exchanges = 0;
    while exchanges < max_exchanges {
        refactor(st)?;
        // Add: the unselected pose that raises det most.
        let mut add = None;
        let mut add_score = f64::NEG_INFINITY;
        for i in 0..pool.len() {
            if selected[i] || pool.group[i] >= groups {
                continue;
            }
            let s = st.score(pool.block(i), 1.0);
            if s > add_score {
                add_score = s;
                add = Some(i);
            }
        }
        let Some(add) = add else { break };
        st.update(pool.block(add), 1.0);
        refactor(st)?;
        // Remove: among the group's selected poses and the new one, the least loss.
        let g = pool.group[add];
        let mut rem = add;
        let mut rem_score = st.score(pool.block(add), -1.0);
        for &j in sel.iter() {
            if pool.group[j] != g {
                continue;
            }
            let s = st.score(pool.block(j), -1.0);
            if s > rem_score {
                rem_score = s;
                rem = j;
            }
        }
        st.update(pool.block(rem), -1.0);
        if rem == add {
            break;
        }
        selected[add] = true;
        selected[rem] = false;
        if let Some(pos) = sel.iter().position(|&j| j == rem) {
            sel[pos] = add;
        }
        exchanges += 1;
    }
    Ok(exchanges)
}

/// Choose `quota[g]` poses of every group g by DETMAX.
pub fn detmax(
    pool: &Pool,
    quota: &[usize],
    opts: &DetmaxOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Selection> {
    let m = pool.m;
    let members = group_members(pool, quota)?;
    let n: usize = quota.iter().sum();
    if 3 * n < m {
        return Err(CoreError::TooFewMeasurements {
            equations: 3 * n,
            parameters: m,
        });
    }
    let mut rng = StdRng::seed_from_u64(opts.seed);
    let mut best: Option<Selection> = None;
    let mut st = State::new(m);
    let ridge = 1e-9;
    let starts = opts.starts.max(1);
    for start in 0..starts {
        progress(start, starts);
        // The first start is the greedy selection (so DETMAX is never worse than greedy),
        // the others random within the quotas.
        let mut sel: Vec<usize> = if start == 0 && opts.greedy_start {
            greedy(pool, quota)?.poses
        } else {
            random_start(&members, quota, &mut rng)
        };
        st.a.iter_mut().for_each(|x| *x = 0.0);
        for i in 0..m {
            st.a[i * m + i] = ridge;
        }
        for &i in &sel {
            st.update(pool.block(i), 1.0);
        }
        let exchanges = exchange(&mut st, pool, quota.len(), &mut sel, opts.max_exchanges)?;
        let log_det = log_det_of(pool, &sel);
        if best.as_ref().is_none_or(|b| log_det > b.log_det) {
            best = Some(Selection {
                poses: sel,
                log_det,
                exchanges,
            });
        }
    }
    progress(starts, starts);
    best.ok_or(CoreError::Numerical {
        what: "DETMAX found no selection".into(),
    })
}

/// Greedy selection (for comparison with DETMAX): starting from nothing (a tiny ridge),
/// repeatedly add the pose that raises det most among the groups still under quota.
pub fn greedy(pool: &Pool, quota: &[usize]) -> Result<Selection> {
    let m = pool.m;
    let mut st = State::new(m);
    let scale = (0..pool.len())
        .map(|i| pool.block(i).iter().map(|x| x * x).sum::<f64>())
        .sum::<f64>()
        / (pool.len().max(1) * m) as f64;
    for i in 0..m {
        st.a[i * m + i] = 1e-6 * scale.max(1e-300);
    }
    let mut left = quota.to_vec();
    let mut selected = vec![false; pool.len()];
    let mut sel = Vec::new();
    let n: usize = quota.iter().sum();
    while sel.len() < n {
        if !st.factor() {
            return Err(CoreError::Numerical {
                what: "greedy information matrix not positive definite".into(),
            });
        }
        let mut best = None;
        let mut best_score = f64::NEG_INFINITY;
        for i in 0..pool.len() {
            let g = pool.group[i];
            if selected[i] || g >= left.len() || left[g] == 0 {
                continue;
            }
            let s = st.score(pool.block(i), 1.0);
            if s > best_score {
                best_score = s;
                best = Some(i);
            }
        }
        let Some(i) = best else {
            return Err(CoreError::Planning {
                reason: "not enough candidate poses for the per-ball quota".into(),
            });
        };
        st.update(pool.block(i), 1.0);
        selected[i] = true;
        left[pool.group[i]] -= 1;
        sel.push(i);
    }
    let log_det = log_det_of(pool, &sel);
    Ok(Selection {
        poses: sel,
        log_det,
        exchanges: 0,
    })
}
