//! Criterion benchmarks of planning (issue 4 goal: pool of 10,000 → 80 poses ≤ 0.5 s),
//! and the O1 of DETMAX vs greedy vs random selections printed for BENCHMARKS.md.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand::seq::SliceRandom;
use trical_core::collision::CollisionModel;
use trical_core::detmax::{self, DetmaxOptions};
use trical_core::plan::{self, PlanOptions};
use trical_core::{Artifact, RobotModel};

fn read(rel: &str) -> String {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data")
        .join(rel);
    std::fs::read_to_string(path).expect("data file")
}

fn bench(c: &mut Criterion) {
    let model = RobotModel::from_toml_str(&read("robots/kr6-r700-sixx.toml")).expect("model");
    let art = Artifact::from_toml_str(&read("artifacts/thesis-4ball.toml")).expect("artifact");
    let cell_t: toml::Table = toml::from_str(&read("cells/thesis-cell.toml")).expect("cell");
    let cell: CollisionModel = cell_t["collision"].clone().try_into().expect("collision");
    let o = PlanOptions {
        pool_orientations: 10_500,
        ..PlanOptions::default()
    };
    let (cands, _) = plan::generate_pool(&model, &art, &cell, &o, &mut |_, _| {}).expect("pool");
    let params = model.identified_parameters();
    let pool = plan::pool_blocks(&model, &cands, &params, 4);
    let quota = [20; 4];
    let n = 80.0f64;
    let m = params.len() as f64;
    let o1 = |log_det: f64| (log_det / (2.0 * m)).exp() / n.sqrt();
    // O1 comparison (printed once).
    let mut rng = StdRng::seed_from_u64(1);
    let mut randoms: Vec<f64> = (0..100)
        .map(|_| {
            let mut sel = Vec::new();
            for g in 0..4 {
                let mut idx: Vec<usize> = (0..pool.len()).filter(|&i| pool.group[i] == g).collect();
                idx.shuffle(&mut rng);
                sel.extend_from_slice(&idx[..20]);
            }
            o1(detmax::log_det_of(&pool, &sel))
        })
        .collect();
    randoms.sort_by(f64::total_cmp);
    let greedy = detmax::greedy(&pool, &quota).expect("greedy");
    let d1 = detmax::detmax(
        &pool,
        &quota,
        &DetmaxOptions {
            starts: 1,
            greedy_start: false,
            ..DetmaxOptions::default()
        },
        &mut |_, _| {},
    )
    .expect("detmax");
    let d4 =
        detmax::detmax(&pool, &quota, &DetmaxOptions::default(), &mut |_, _| {}).expect("detmax");
    eprintln!(
        "pool {} candidates, 80 poses: O1 random median {:.4} best-of-100 {:.4}; greedy {:.4}; DETMAX 1 start {:.4} ({} exchanges), 4 starts {:.4}",
        pool.len(),
        randoms[50],
        randoms[99],
        o1(greedy.log_det),
        o1(d1.log_det),
        d1.exchanges,
        o1(d4.log_det)
    );
    let mut g = c.benchmark_group("plan");
    g.sample_size(10);
    g.bench_function(format!("detmax_1_start_pool_{}_to_80", pool.len()), |b| {
        b.iter(|| {
            black_box(detmax::detmax(
                &pool,
                &quota,
                &DetmaxOptions {
                    starts: 1,
                    greedy_start: false,
                    ..DetmaxOptions::default()
                },
                &mut |_, _| {},
            ))
        })
    });
    g.bench_function(format!("detmax_4_starts_pool_{}_to_80", pool.len()), |b| {
        b.iter(|| {
            black_box(detmax::detmax(
                &pool,
                &quota,
                &DetmaxOptions::default(),
                &mut |_, _| {},
            ))
        })
    });
    g.bench_function("greedy_pool_to_80", |b| {
        b.iter(|| black_box(detmax::greedy(&pool, &quota)))
    });
    g.bench_function("pool_generation_10500_orientations", |b| {
        b.iter(|| black_box(plan::generate_pool(&model, &art, &cell, &o, &mut |_, _| {})))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
