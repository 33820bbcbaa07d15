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
//! it stops when the pose just added is the one removed. det never decreases. A score
//! from scratch costs three triangular solves, O(m²); the score table keeps every
//! candidate's 3×3 Bᵢ A⁻¹ Bᵢᵀ current by rank-3 updates instead (one matrix product of
//! the pool, 9m a candidate), which makes the same choices (tested against the solves).
//! The first start is the greedy selection, the others random; the random starts are
//! drawn in order from the seed and then run on every core; the best is kept, the first
//! in start order on a tie. Deterministic for a given seed, whatever the core count.
//!
//! A start is not stopped early when it cannot beat the best so far, because no cheap
//! bound shows that it cannot. The sharpest one is from concavity: any selection S′
//! within the quotas has log det A′ ≤ log det A + m·ln(T/m), where T is the sum of each
//! ball's quota-many largest tr Gᵢ against the current A. On the thesis pool that bound
//! stays above the greedy start's result (log det 97.05). Five random starts ended at
//! 96.3–96.9, and at those final selections the bounds were still 97.95–98.38, so it
//! would never stop one. Stopping on a guess instead would change the plans.

use rand::SeedableRng;
use rand::rngs::StdRng;
use rand::seq::SliceRandom;

use crate::error::{CoreError, Result};

mod info;
#[cfg(test)]
mod reference;
mod score_table;
#[cfg(test)]
mod tests;

use info::Info;
use score_table::{ScoreTable, better};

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
    pub(super) fn block(&self, i: usize) -> &[f64] {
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

/// The ridge of a DETMAX start's information matrix (keeps it invertible while the
/// selection is rank deficient; far below any pose's information).
const DETMAX_RIDGE: f64 = 1e-9;

/// The greedy selection's ridge: 1e-6 of the pool's mean squared block entry.
fn greedy_ridge(pool: &Pool) -> f64 {
    let scale = (0..pool.len())
        .map(|i| pool.block(i).iter().map(|x| x * x).sum::<f64>())
        .sum::<f64>()
        / (pool.len().max(1) * pool.m) as f64;
    1e-6 * scale.max(1e-300)
}

/// log det(JᵀJ) of a selection (a full recomputation, for checks and reports).
pub fn log_det_of(pool: &Pool, poses: &[usize]) -> f64 {
    let mut info = Info::new(pool.m);
    for &i in poses {
        info.update(pool.block(i), 1.0);
    }
    if info.factor() {
        info.log_det()
    } else {
        f64::NEG_INFINITY
    }
}

/// The add-score of every pool pose against the selection `poses` (log det ratio), for
/// tests and diagnostics: `log det(A + BᵢᵀBᵢ) − log det(A)`, by the solves.
pub fn add_scores(pool: &Pool, poses: &[usize]) -> Result<Vec<f64>> {
    let mut info = Info::new(pool.m);
    for &i in poses {
        info.update(pool.block(i), 1.0);
    }
    if !info.factor() {
        return Err(CoreError::Numerical {
            what: "the selection's information matrix is singular".into(),
        });
    }
    Ok((0..pool.len())
        .map(|i| info.score(pool.block(i), 1.0))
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

/// Exchanges from the selection `sel` until the pose added is the one removed (or
/// `max_exchanges`); `info` holds the selection's information matrix. Returns the count.
fn exchange(
    info: &mut Info,
    table: &mut ScoreTable,
    pool: &Pool,
    groups: usize,
    sel: &mut [usize],
    max_exchanges: usize,
) -> Result<usize> {
    let mut selected = vec![false; pool.len()];
    for &i in sel.iter() {
        selected[i] = true;
    }
    info.refactor()?;
    table.fill(pool, info);
    let mut exchanges = 0;
    while exchanges < max_exchanges {
        // Here `info` holds the factor of the selection's A and `table` its scores.
        if table.stale() {
            table.fill(pool, info);
        }
        // Add: the unselected pose that raises det most.
        let mut add = None;
        let mut add_score = f64::NEG_INFINITY;
        for i in 0..pool.len() {
            if selected[i] || pool.group[i] >= groups {
                continue;
            }
            let s = table.add_score(i);
            if better(s, add_score) {
                add_score = s;
                add = Some(i);
            }
        }
        let Some(add) = add else { break };
        // The pool's scores change once an exchange is decided, in one pass for both of
        // its updates; the removal reads only the scores of the group's selected poses
        // after the addition.
        table.stage(0, pool, info, add, 1.0, 0)?;
        info.update(pool.block(add), 1.0);
        info.refactor()?;
        // Remove: among the group's selected poses and the new one, the least loss.
        let g = pool.group[add];
        let mut rem = add;
        let mut rem_score = table.remove_score_after_staged(pool, add);
        for &j in sel.iter() {
            if pool.group[j] != g {
                continue;
            }
            let s = table.remove_score_after_staged(pool, j);
            if better(s, rem_score) {
                rem_score = s;
                rem = j;
            }
        }
        if rem == add {
            info.update(pool.block(rem), -1.0);
            break;
        }
        table.stage(1, pool, info, rem, -1.0, 1)?;
        table.commit(pool, 2);
        info.update(pool.block(rem), -1.0);
        info.refactor()?;
        selected[add] = true;
        selected[rem] = false;
        if let Some(pos) = sel.iter().position(|&j| j == rem) {
            sel[pos] = add;
        }
        exchanges += 1;
    }
    Ok(exchanges)
}

/// One start: exchanges from its first selection, and the selection's log det.
fn run_start(
    pool: &Pool,
    groups: usize,
    mut sel: Vec<usize>,
    max_exchanges: usize,
) -> Result<Selection> {
    let mut info = Info::new(pool.m);
    info.reset(DETMAX_RIDGE);
    for &i in &sel {
        info.update(pool.block(i), 1.0);
    }
    let mut table = ScoreTable::new(pool);
    let exchanges = exchange(&mut info, &mut table, pool, groups, &mut sel, max_exchanges)?;
    let log_det = log_det_of(pool, &sel);
    Ok(Selection {
        poses: sel,
        log_det,
        exchanges,
    })
}

/// Every start from its first selection, on up to `workers` threads; the results in start
/// order (so the choice among them does not depend on which thread finished first).
/// `progress(done, starts)` is called on the calling thread.
fn run_starts(
    pool: &Pool,
    groups: usize,
    firsts: &[Vec<usize>],
    max_exchanges: usize,
    workers: usize,
    progress: &mut dyn FnMut(usize, usize),
) -> Vec<Result<Selection>> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let starts = firsts.len();
    progress(0, starts);
    if workers <= 1 {
        return firsts
            .iter()
            .enumerate()
            .map(|(k, sel)| {
                let r = run_start(pool, groups, sel.clone(), max_exchanges);
                progress(k + 1, starts);
                r
            })
            .collect();
    }
    let mut out: Vec<Option<Result<Selection>>> = (0..starts).map(|_| None).collect();
    let next = AtomicUsize::new(0);
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::scope(|s| {
        for _ in 0..workers {
            let (tx, next) = (tx.clone(), &next);
            s.spawn(move || {
                loop {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    if k >= starts {
                        break;
                    }
                    let r = run_start(pool, groups, firsts[k].clone(), max_exchanges);
                    if tx.send((k, r)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        for (done, (k, r)) in rx.iter().enumerate() {
            out[k] = Some(r);
            progress(done + 1, starts);
        }
    });
    out.into_iter().flatten().collect()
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
    // The first start is the greedy selection (so DETMAX is never worse than greedy), the
    // others random within the quotas, drawn in start order from the seed.
    let starts = opts.starts.max(1);
    let mut rng = StdRng::seed_from_u64(opts.seed);
    let mut firsts = Vec::with_capacity(starts);
    for start in 0..starts {
        firsts.push(if start == 0 && opts.greedy_start {
            greedy(pool, quota)?.poses
        } else {
            random_start(&members, quota, &mut rng)
        });
    }
    let workers = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
    let results = run_starts(
        pool,
        quota.len(),
        &firsts,
        opts.max_exchanges,
        workers.min(starts),
        progress,
    );
    let mut best: Option<Selection> = None;
    for r in results {
        let s = r?;
        if best.as_ref().is_none_or(|b| s.log_det > b.log_det) {
            best = Some(s);
        }
    }
    best.ok_or(CoreError::Numerical {
        what: "DETMAX found no selection".into(),
    })
}

/// Greedy selection (for comparison with DETMAX, and DETMAX's first start): starting from
/// nothing (a tiny ridge), repeatedly add the pose that raises det most among the groups
/// still under quota.
pub fn greedy(pool: &Pool, quota: &[usize]) -> Result<Selection> {
    let not_pd = || CoreError::Numerical {
        what: "greedy information matrix not positive definite".into(),
    };
    let mut info = Info::new(pool.m);
    info.reset(greedy_ridge(pool));
    if !info.factor() {
        return Err(not_pd());
    }
    let mut table = ScoreTable::new(pool);
    table.fill(pool, &mut info);
    let mut left = quota.to_vec();
    let mut selected = vec![false; pool.len()];
    let mut sel = Vec::new();
    let n: usize = quota.iter().sum();
    while sel.len() < n {
        if table.stale() {
            table.fill(pool, &mut info);
        }
        let mut best = None;
        let mut best_score = f64::NEG_INFINITY;
        for i in 0..pool.len() {
            let g = pool.group[i];
            if selected[i] || g >= left.len() || left[g] == 0 {
                continue;
            }
            let s = table.add_score(i);
            if better(s, best_score) {
                best_score = s;
                best = Some(i);
            }
        }
        let Some(i) = best else {
            return Err(CoreError::Planning {
                reason: "not enough candidate poses for the per-ball quota".into(),
            });
        };
        // While the selection is rank deficient, A is the ridge in some directions and the
        // Gᵢ are huge there: an update would subtract nearly equal numbers, so the table is
        // filled from the new factor instead (as the solves would score).
        let deficient = 3 * sel.len() < pool.m;
        if !deficient {
            table.update(pool, &mut info, i, 1.0)?;
        }
        info.update(pool.block(i), 1.0);
        if !info.factor() {
            return Err(not_pd());
        }
        if deficient {
            table.fill(pool, &mut info);
        }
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
