//! Pose planning: determinant-lemma scores, DETMAX, planned poses, and what planning buys.

use crate::common;

use nalgebra::Vector3;
use rand::seq::SliceRandom;
use trical_core::collision::CollisionModel;
use trical_core::detmax::{self, DetmaxOptions};
use trical_core::observation::{ball_observations, point_observations};
use trical_core::plan::{self, PlanOptions};
use trical_core::sim::{self, ErrorMagnitudes, Noise};
use trical_core::{Artifact, Chain, IdentifyOptions, identify};

fn cell() -> CollisionModel {
    let text = std::fs::read_to_string(common::data("cells/thesis-cell.toml")).unwrap();
    let t: toml::Table = toml::from_str(&text).unwrap();
    t["collision"].clone().try_into().unwrap()
}

fn artifact() -> Artifact {
    Artifact::from_toml_str(
        &std::fs::read_to_string(common::data("artifacts/thesis-4ball.toml")).unwrap(),
    )
    .unwrap()
}

#[test]
fn determinant_lemma_scores_equal_full_recomputation() {
    let pool = common::random_pool(300, 12, 3, 1);
    let sel: Vec<usize> = (0..30).collect();
    let base = detmax::log_det_of(&pool, &sel);
    let scores = detmax::add_scores(&pool, &sel).unwrap();
    for i in 30..300 {
        let mut s = sel.clone();
        s.push(i);
        let full = detmax::log_det_of(&pool, &s) - base;
        assert!(
            (scores[i] - full).abs() < 1e-9 * (1.0 + full.abs()),
            "{i}: {} vs {full}",
            scores[i]
        );
    }
}

#[test]
fn detmax_never_lowers_det_and_beats_the_best_of_100_random_selections() {
    let pool = common::random_pool(600, 15, 3, 2);
    let quota = [10, 10, 10];
    let mut rng = common::rng(3);
    let mut best_random = f64::NEG_INFINITY;
    for _ in 0..100 {
        let mut sel = Vec::new();
        for g in 0..3 {
            let mut c: Vec<usize> = (0..600).filter(|i| i % 3 == g).collect();
            c.shuffle(&mut rng);
            sel.extend_from_slice(&c[..10]);
        }
        best_random = best_random.max(detmax::log_det_of(&pool, &sel));
    }
    // One start: its result is at least its own random start (never lowers det) and, as
    // the exchange climbs, far above the best random selection.
    for starts in [1, 4] {
        let opts = DetmaxOptions {
            starts,
            seed: 5,
            greedy_start: false,
            ..DetmaxOptions::default()
        };
        let s = detmax::detmax(&pool, &quota, &opts, &mut |_, _| {}).unwrap();
        assert!(s.log_det > best_random, "{} vs {best_random}", s.log_det);
        assert!(s.exchanges > 0);
        // Quotas kept.
        for g in 0..3 {
            assert_eq!(s.poses.iter().filter(|&&i| i % 3 == g).count(), 10);
        }
        assert!((detmax::log_det_of(&pool, &s.poses) - s.log_det).abs() < 1e-9);
    }
    // Started from the greedy selection, DETMAX is never worse than greedy.
    let greedy = detmax::greedy(&pool, &quota).unwrap();
    let from_greedy = detmax::detmax(
        &pool,
        &quota,
        &DetmaxOptions {
            starts: 1,
            ..DetmaxOptions::default()
        },
        &mut |_, _| {},
    )
    .unwrap();
    assert!(from_greedy.log_det >= greedy.log_det - 1e-9);
    assert!(greedy.log_det > best_random);
    // An exchange never lowers det: a run limited to k exchanges is ≤ one limited to k+1.
    let mut prev = f64::NEG_INFINITY;
    for k in 0..15 {
        let opts = DetmaxOptions {
            starts: 1,
            seed: 9,
            max_exchanges: k,
            greedy_start: false,
        };
        let s = detmax::detmax(&pool, &quota, &opts, &mut |_, _| {}).unwrap();
        assert!(s.log_det >= prev - 1e-9, "{k}: {} < {prev}", s.log_det);
        prev = s.log_det;
    }
}

#[test]
fn planned_poses_are_on_their_balls_inside_limits_and_collision_free() {
    let model = common::nominal();
    let art = artifact();
    let cell = cell();
    let o = PlanOptions {
        pool_orientations: 2000,
        ..PlanOptions::default()
    };
    let p = plan::plan(&model, &art, &cell, &o, &mut |_, _, _| {}).unwrap();
    assert_eq!(p.poses.len(), 80);
    let chain = Chain::new(&model);
    let mut ws = trical_core::Workspace::new();
    let mut cws = trical_core::collision::CollisionWorkspace::default();
    for (id, c) in &p.poses {
        let centre = art.centre(*id).unwrap();
        let tcp = chain.fk(&c.probe, &mut ws);
        assert!(
            (tcp.p - centre).norm() < 1e-6,
            "ball {id}: {}",
            (tcp.p - centre).norm()
        );
        assert!(chain.within_limits(&c.probe) && chain.within_limits(&c.approach));
        assert!(cell.check(&ws.frames, &mut cws).is_none());
        assert!(plan::stem_clear(&tcp.r, 0.1));
        // The approach pose: same orientation, backed off along the diagonal.
        let app = chain.fk(&c.approach, &mut ws);
        let a = tcp.r * Vector3::new(1.0, 1.0, 1.0) / 3f64.sqrt();
        assert!((app.p - (centre + a * o.approach_clearance_mm)).norm() < 1e-6);
        assert!((app.r - tcp.r).norm() < 1e-9);
    }
    for g in 1..=4 {
        assert_eq!(p.poses.iter().filter(|(id, _)| *id == g).count(), 20);
    }
    // Observability indices from faer's SVD agree with nalgebra's SVD of the same matrix.
    let params = model.identified_parameters();
    let (cands, _) = plan::generate_pool(&model, &art, &cell, &o, &mut |_, _| {}).unwrap();
    let pool = plan::pool_blocks(&model, &cands, &params, 4);
    // Poses spread over the pool (all four balls): a well-conditioned set.
    let sel: Vec<usize> = (0..80).map(|k| k * cands.len() / 80).collect();
    let ob = plan::observability_of(&pool, &sel).unwrap();
    let m = pool.m;
    let j = nalgebra::DMatrix::from_fn(240, m, |r, c| {
        pool.blocks[3 * m * sel[r / 3] + (r % 3) * m + c]
    });
    let s = j.singular_values();
    let o1 = (s.iter().map(|v| v.ln()).sum::<f64>() / m as f64).exp() / 80f64.sqrt();
    let (smin, smax) = (s.min(), s.max());
    assert!(
        (ob.O1 - o1).abs() < 1e-9 * o1,
        "O1 {} vs {o1}; s {:?}",
        ob.O1,
        s.as_slice()
    );
    assert!((ob.O2 - smin / smax).abs() < 1e-9);
    assert!((ob.O3 - smin).abs() < 1e-9);
    assert!((ob.O4 - smin * smin / smax).abs() < 1e-9);
    assert!((ob.O5 - 1.0 / s.iter().map(|v| 1.0 / v).sum::<f64>()).abs() < 1e-9);
}

#[test]
fn identification_from_planned_poses_validates_better_than_from_random_pool_poses() {
    let nominal = common::nominal();
    let art = artifact();
    let cell = cell();
    let params = nominal.identified_parameters();
    let o = PlanOptions {
        pool_orientations: 2000,
        ..PlanOptions::default()
    };
    let (cands, _) = plan::generate_pool(&nominal, &art, &cell, &o, &mut |_, _| {}).unwrap();
    let pool = plan::pool_blocks(&nominal, &cands, &params, 4);
    let sel = detmax::detmax(&pool, &[20; 4], &o.detmax, &mut |_, _| {}).unwrap();
    let planned: Vec<(u32, [f64; 6])> = sel
        .poses
        .iter()
        .map(|&i| (art.balls[cands[i].ball_index].id, cands[i].probe))
        .collect();
    let mut rng = common::rng(77);
    let (mut err_plan, mut err_rand) = (0.0, 0.0);
    let seeds = 6;
    for seed in 0..seeds {
        let truth =
            sim::true_robot(&nominal, &params, &ErrorMagnitudes::default(), 100 + seed).unwrap();
        let validate = |cal: &trical_core::RobotModel| {
            let pts = sim::tracker_points(&truth, 300, 10.0, &Noise::NONE, 500 + seed).unwrap();
            let obs = point_observations(&pts, 1.0).unwrap();
            let c = Chain::new(cal);
            obs.iter()
                .map(|o| (c.tcp(&o.q).p - o.target).norm())
                .sum::<f64>()
                / obs.len() as f64
        };
        let run = |poses: &[(u32, [f64; 6])]| {
            let m =
                sim::ball_measurements_at(&truth, &nominal, &art, poses, &Noise::default(), seed)
                    .unwrap();
            let obs = ball_observations(&art, &m, 0.01).unwrap();
            let opts = IdentifyOptions {
                truncate: true,
                ..IdentifyOptions::default()
            };
            validate(&identify(&nominal, &obs, &params, &opts).unwrap().model)
        };
        err_plan += run(&planned);
        let mut random = Vec::new();
        for g in 0..4 {
            let mut c: Vec<usize> = (0..cands.len())
                .filter(|&i| cands[i].ball_index == g)
                .collect();
            c.shuffle(&mut rng);
            random.extend(c[..20].iter().map(|&i| (art.balls[g].id, cands[i].probe)));
        }
        err_rand += run(&random);
    }
    let (err_plan, err_rand) = (err_plan / seeds as f64, err_rand / seeds as f64);
    assert!(
        err_plan < err_rand,
        "planned {err_plan:.4} mm vs random {err_rand:.4} mm"
    );
    eprintln!("mean validation error: planned {err_plan:.4} mm, random {err_rand:.4} mm");
}

#[test]
fn payloads_give_every_pose_one_of_them_in_one_run_each_and_bad_ones_are_refused() {
    let model = common::nominal();
    let (art, cell) = (artifact(), cell());
    let o = PlanOptions {
        pool_orientations: 1200,
        per_ball: 6,
        payloads_kg: vec![1.3, 6.0],
        ..PlanOptions::default()
    };
    let p = plan::plan(&model, &art, &cell, &o, &mut |_, _, _| {}).unwrap();
    assert_eq!(p.poses.len(), 24);
    let kg: Vec<f64> = p.poses.iter().map(|(_, c)| c.payload_kg.unwrap()).collect();
    assert!(kg.contains(&1.3) && kg.contains(&6.0), "{kg:?}");
    assert_eq!(kg.windows(2).filter(|w| w[0] != w[1]).count(), 1, "{kg:?}");
    for b in &art.balls {
        assert_eq!(p.poses.iter().filter(|(id, _)| *id == b.id).count(), 6);
    }
    for (bad, what) in [
        (vec![1.3, 1.3], "twice"),
        (vec![f64::NAN], "not a mass"),
        (vec![-1.0], "not a mass"),
        (vec![1.0, 2.0, 3.0, 4.0, 5.0], "at most 4"),
    ] {
        let o = PlanOptions {
            payloads_kg: bad.clone(),
            ..o.clone()
        };
        let e = plan::plan(&model, &art, &cell, &o, &mut |_, _, _| {})
            .unwrap_err()
            .to_string();
        assert!(e.contains("payloads") && e.contains(what), "{bad:?}: {e}");
    }
}

#[test]
fn plan_options_are_refused_by_field_before_any_work() {
    let model = common::nominal();
    let (art, cell) = (artifact(), cell());
    let with = |f: &dyn Fn(&mut PlanOptions)| {
        let mut o = PlanOptions::default();
        f(&mut o);
        o
    };
    for (o, field) in [
        (with(&|o| o.per_ball = 0), "per_ball"),
        (with(&|o| o.pool_orientations = 0), "pool_orientations"),
        (with(&|o| o.detmax.starts = 0), "starts"),
        (
            with(&|o| o.approach_clearance_mm = -1.0),
            "approach_clearance_mm",
        ),
        (
            with(&|o| o.approach_clearance_mm = f64::NAN),
            "approach_clearance_mm",
        ),
        (
            with(&|o| o.approach_clearance_mm = f64::INFINITY),
            "approach_clearance_mm",
        ),
    ] {
        assert!(o.validate().is_err(), "{field}");
        let mut progressed = false;
        let e = plan::plan(&model, &art, &cell, &o, &mut |_, _, _| progressed = true)
            .unwrap_err()
            .to_string();
        assert!(e.contains(field), "{field}: {e}");
        assert!(!progressed, "{field}: refused only after the pool");
    }
    assert!(PlanOptions::default().validate().is_ok());
}
