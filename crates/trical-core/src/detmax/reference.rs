//! DETMAX as it was before the incremental score table: every score by three triangular
//! solves, the starts one after the other. Kept for the tests, which check that the table
//! and the threads make exactly its choices.

use rand::SeedableRng;
use rand::rngs::StdRng;

use super::info::Info;
use super::{
    DETMAX_RIDGE, DetmaxOptions, Pool, Selection, greedy_ridge, group_members, log_det_of,
    random_start,
};
use crate::error::{CoreError, Result};

fn exchange(
    info: &mut Info,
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
        info.refactor()?;
        let mut add = None;
        let mut add_score = f64::NEG_INFINITY;
        for i in 0..pool.len() {
            if selected[i] || pool.group[i] >= groups {
                continue;
            }
            let s = info.score(pool.block(i), 1.0);
            if s > add_score {
                add_score = s;
                add = Some(i);
            }
        }
        let Some(add) = add else { break };
        info.update(pool.block(add), 1.0);
        info.refactor()?;
        let g = pool.group[add];
        let mut rem = add;
        let mut rem_score = info.score(pool.block(add), -1.0);
        for &j in sel.iter() {
            if pool.group[j] != g {
                continue;
            }
            let s = info.score(pool.block(j), -1.0);
            if s > rem_score {
                rem_score = s;
                rem = j;
            }
        }
        info.update(pool.block(rem), -1.0);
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

/// [`super::detmax`] by the solves, one start after the other.
pub(super) fn detmax(pool: &Pool, quota: &[usize], opts: &DetmaxOptions) -> Result<Selection> {
    let members = group_members(pool, quota)?;
    let mut rng = StdRng::seed_from_u64(opts.seed);
    let mut best: Option<Selection> = None;
    let mut info = Info::new(pool.m);
    for start in 0..opts.starts.max(1) {
        let mut sel: Vec<usize> = if start == 0 && opts.greedy_start {
            greedy(pool, quota)?.poses
        } else {
            random_start(&members, quota, &mut rng)
        };
        info.reset(DETMAX_RIDGE);
        for &i in &sel {
            info.update(pool.block(i), 1.0);
        }
        let exchanges = exchange(&mut info, pool, quota.len(), &mut sel, opts.max_exchanges)?;
        let log_det = log_det_of(pool, &sel);
        if best.as_ref().is_none_or(|b| log_det > b.log_det) {
            best = Some(Selection {
                poses: sel,
                log_det,
                exchanges,
            });
        }
    }
    best.ok_or(CoreError::Numerical {
        what: "DETMAX found no selection".into(),
    })
}

/// [`super::greedy`] by the solves.
pub(super) fn greedy(pool: &Pool, quota: &[usize]) -> Result<Selection> {
    let mut info = Info::new(pool.m);
    info.reset(greedy_ridge(pool));
    let mut left = quota.to_vec();
    let mut selected = vec![false; pool.len()];
    let mut sel = Vec::new();
    let n: usize = quota.iter().sum();
    while sel.len() < n {
        info.refactor()?;
        let mut best = None;
        let mut best_score = f64::NEG_INFINITY;
        for i in 0..pool.len() {
            let g = pool.group[i];
            if selected[i] || g >= left.len() || left[g] == 0 {
                continue;
            }
            let s = info.score(pool.block(i), 1.0);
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
        info.update(pool.block(i), 1.0);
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
