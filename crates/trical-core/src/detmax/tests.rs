//! The incremental scores and the threaded starts make exactly the choices of the solves
//! one start after the other ([`super::reference`]): same poses, same log det.

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

use super::info::Info;
use super::score_table::ScoreTable;
use super::{DetmaxOptions, Pool, Selection, detmax, greedy, reference};
use crate::collision::CollisionModel;
use crate::plan::{self, PlanOptions};
use crate::{Artifact, RobotModel};

/// The pool `trical plan` builds with its defaults on the thesis cell.
fn thesis_pool() -> (Pool, Vec<usize>) {
    let model =
        RobotModel::from_toml_str(include_str!("../../../../data/robots/kr6-r700-sixx.toml"))
            .unwrap();
    let art = Artifact::from_toml_str(include_str!("../../../../data/artifacts/thesis-4ball.toml"))
        .unwrap();
    let cell: toml::Table =
        toml::from_str(include_str!("../../../../data/cells/thesis-cell.toml")).unwrap();
    let cell: CollisionModel = cell["collision"].clone().try_into().unwrap();
    let o = PlanOptions::default();
    let (cands, _) = plan::generate_pool(&model, &art, &cell, &o, &mut |_, _| {}).unwrap();
    let params = model.identified_parameters();
    let (pool, _) = plan::pool_blocks_scaled(&model, &cands, &params, art.balls.len());
    (pool, vec![o.per_ball; art.balls.len()])
}

fn random_pool(n: usize, m: usize, groups: usize, seed: u64) -> Pool {
    let mut r = StdRng::seed_from_u64(seed);
    Pool {
        m,
        group: (0..n).map(|i| i % groups).collect(),
        blocks: (0..3 * m * n).map(|_| r.random_range(-1.0..1.0)).collect(),
    }
}

fn assert_same(what: &str, fast: &Selection, slow: &Selection) {
    assert_eq!(fast.poses, slow.poses, "{what}: poses");
    assert_eq!(fast.exchanges, slow.exchanges, "{what}: exchanges");
    let tol = 1e-10 * slow.log_det.abs().max(1.0);
    assert!(
        (fast.log_det - slow.log_det).abs() <= tol,
        "{what}: log det {} vs {}",
        fast.log_det,
        slow.log_det
    );
}

#[test]
fn the_thesis_plan_selects_what_the_solves_select() {
    let (pool, quota) = thesis_pool();
    assert!(pool.len() > 1000, "{} candidates", pool.len());
    assert_same(
        "greedy",
        &greedy(&pool, &quota).unwrap(),
        &reference::greedy(&pool, &quota).unwrap(),
    );
    for seed in [0, 7] {
        let opts = DetmaxOptions {
            seed,
            ..DetmaxOptions::default()
        };
        let mut calls = Vec::new();
        let fast = detmax(&pool, &quota, &opts, &mut |d, t| calls.push((d, t))).unwrap();
        assert_same(
            &format!("seed {seed}"),
            &fast,
            &reference::detmax(&pool, &quota, &opts).unwrap(),
        );
        assert_eq!(calls.first(), Some(&(0, opts.starts)));
        assert_eq!(calls.last(), Some(&(opts.starts, opts.starts)));
    }
}

#[test]
fn random_pools_select_what_the_solves_select() {
    for (seed, m, groups, per) in [(1, 12, 3, 6), (2, 25, 4, 10), (3, 31, 4, 20)] {
        let pool = random_pool(200 * groups, m, groups, seed);
        let quota = vec![per; groups];
        for starts in [1, 3] {
            for greedy_start in [false, true] {
                let opts = DetmaxOptions {
                    starts,
                    seed,
                    greedy_start,
                    ..DetmaxOptions::default()
                };
                let what = format!("seed {seed}, m {m}, {starts} starts, greedy {greedy_start}");
                let fast = detmax(&pool, &quota, &opts, &mut |_, _| {}).unwrap();
                assert_same(
                    &what,
                    &fast,
                    &reference::detmax(&pool, &quota, &opts).unwrap(),
                );
            }
        }
    }
}

#[test]
fn the_updated_table_equals_the_table_filled_from_scratch() {
    // From a full-rank selection of ten poses (where DETMAX updates; greedy refills while
    // rank deficient), ten poses in and three out: after each change every score is the
    // one the solves give.
    let pool = random_pool(300, 15, 3, 11);
    let mut info = Info::new(pool.m);
    info.reset(1e-9);
    for k in 200..210 {
        info.update(pool.block(k), 1.0);
    }
    assert!(info.factor());
    let mut table = ScoreTable::new(&pool);
    table.fill(&pool, &mut info);
    let changes: Vec<(usize, f64)> = (0..10)
        .map(|k| (k * 7, 1.0))
        .chain([(14, -1.0), (0, -1.0), (63, -1.0)])
        .collect();
    for (k, sign) in changes {
        table.update(&pool, &mut info, k, sign).unwrap();
        info.update(pool.block(k), sign);
        assert!(info.factor());
        let mut fresh = ScoreTable::new(&pool);
        fresh.fill(&pool, &mut info);
        for i in 0..pool.len() {
            for (s, f) in [
                (table.add_score(i), fresh.add_score(i)),
                (table.remove_score(i), fresh.remove_score(i)),
            ] {
                assert!(
                    s == f || (s - f).abs() < 1e-9 * (1.0 + f.abs()),
                    "after {k} ({sign}): {i}: {s} vs {f}"
                );
            }
        }
    }
}

#[test]
fn an_exchange_staged_in_one_pass_is_two_updates_bit_for_bit() {
    // The addition staged, the removal scores read after it, then both applied in one
    // pass: every G the same bits as two updates one after the other.
    let pool = random_pool(300, 15, 3, 12);
    let selected = || {
        let mut info = Info::new(pool.m);
        info.reset(1e-9);
        for k in 100..112 {
            info.update(pool.block(k), 1.0);
        }
        assert!(info.factor());
        info
    };
    let (mut info, mut info2) = (selected(), selected());
    let (mut staged, mut twice) = (ScoreTable::new(&pool), ScoreTable::new(&pool));
    staged.fill(&pool, &mut info);
    twice.fill(&pool, &mut info2);
    let (add, rem) = (7, 104);
    staged.stage(0, &pool, &mut info, add, 1.0, 0).unwrap();
    twice.update(&pool, &mut info2, add, 1.0).unwrap();
    for i in std::iter::once(add).chain(100..112) {
        let (a, b) = (
            staged.remove_score_after_staged(&pool, i),
            twice.remove_score(i),
        );
        assert_eq!(a.to_bits(), b.to_bits(), "removal score of {i}");
    }
    for inf in [&mut info, &mut info2] {
        inf.update(pool.block(add), 1.0);
        assert!(inf.factor());
    }
    staged.stage(1, &pool, &mut info, rem, -1.0, 1).unwrap();
    staged.commit(&pool, 2);
    twice.update(&pool, &mut info2, rem, -1.0).unwrap();
    for i in 0..pool.len() {
        let (a, b) = (staged.add_score(i), twice.add_score(i));
        assert_eq!(a.to_bits(), b.to_bits(), "score of {i}");
    }
    assert_eq!(staged.stale(), twice.stale());
}

#[test]
fn the_result_does_not_depend_on_the_number_of_threads() {
    let pool = random_pool(600, 20, 3, 4);
    let quota = [10, 10, 10];
    let members = super::group_members(&pool, &quota).unwrap();
    let mut rng = StdRng::seed_from_u64(5);
    let firsts: Vec<Vec<usize>> = (0..5)
        .map(|_| super::random_start(&members, &quota, &mut rng))
        .collect();
    let runs: Vec<Vec<(Vec<usize>, usize)>> = [1, 2, 5]
        .into_iter()
        .map(|workers| {
            super::run_starts(&pool, quota.len(), &firsts, 500, workers, &mut |_, _| {})
                .into_iter()
                .map(|r| {
                    let s = r.unwrap();
                    (s.poses, s.exchanges)
                })
                .collect()
        })
        .collect();
    assert_eq!(runs[0], runs[1]);
    assert_eq!(runs[0], runs[2]);
}
