//! Criterion benchmark of the identification (issue 3 goal: 80 poses × 31 parameters from
//! nominal to convergence ≤ 2 ms), plus one Jacobian row block.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector3;
use trical_core::jacobian::JacobianWorkspace;
use trical_core::observation::{ball_observations, point_observations};
use trical_core::sim::{self, Noise, PoseSpread};
use trical_core::{Artifact, Chain, IdentifyOptions, ParamId, RobotModel, identify};

fn read(rel: &str) -> String {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data")
        .join(rel);
    std::fs::read_to_string(path).expect("data file")
}

fn bench(c: &mut Criterion) {
    let nominal = RobotModel::from_toml_str(&read("robots/kr6-r700-sixx.toml")).expect("model");
    let truth =
        RobotModel::from_toml_str(&read("robots/kr6-r700-sixx-thesis.toml")).expect("model");
    let art = Artifact::from_toml_str(&read("artifacts/thesis-4ball.toml")).expect("artifact");
    let meas = sim::ball_measurements(
        &truth,
        &art,
        20,
        &PoseSpread::default(),
        &Noise::default(),
        1,
    )
    .expect("poses");
    let obs = ball_observations(&art, &meas, 0.01).expect("observations");
    let params = nominal.identified_parameters();
    let opts = IdentifyOptions::default();
    c.bench_function("identify_80_poses_31_parameters", |b| {
        b.iter(|| black_box(identify(black_box(&nominal), &obs, &params, &opts).expect("identify")))
    });
    // Issue 17's problem (scripts/bench_identify_numpy.py): 80 tracker points of the
    // thesis robot without β and compliance, the 25 parameters a point sees.
    let mut rigid = truth.clone();
    for p in ParamId::all().filter(|p| p.name().starts_with("beta") || p.name().starts_with('c')) {
        rigid.set_param(p, 0.0).expect("parameter");
    }
    let points = sim::tracker_points(&rigid, 80, 10.0, &Noise::default(), 3).expect("points");
    let point_obs = point_observations(&points, 0.01).expect("observations");
    // The base frame, α1..α5, a1..a5, d3..d6, θ2..θ6 (the script's PARAMS).
    let ranges = [("alpha", 1..6), ("a", 1..6), ("d", 3..7), ("theta", 2..7)];
    let point_params: Vec<ParamId> = ParamId::all()
        .filter(|p| p.name().starts_with("base_"))
        .chain(ranges.into_iter().flat_map(|(n, r)| {
            r.map(move |i| ParamId::from_name(&format!("{n}{i}")).expect("name"))
        }))
        .collect();
    assert_eq!(point_params.len(), 25);
    c.bench_function("identify_80_tracker_points_25_parameters", |b| {
        b.iter(|| {
            black_box(
                identify(black_box(&nominal), &point_obs, &point_params, &opts).expect("identify"),
            )
        })
    });
    let chain = Chain::new(&truth);
    let mut jw = JacobianWorkspace::new();
    let mut out = vec![[0.0; 3]; params.len()];
    let r = Vector3::new(0.001, -0.002, 0.0005);
    c.bench_function("point_jacobian_31_parameters_with_compliance", |b| {
        b.iter(|| {
            black_box(chain.point_jacobian(black_box(&meas[7].q), &r, &params, &mut jw, &mut out))
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
