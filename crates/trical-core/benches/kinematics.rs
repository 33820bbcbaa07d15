//! Criterion benchmarks of the hot kinematics: FK to the TCP with compliance, analytic IK
//! (spherical wrist and UR), numerical IK on a calibrated model, holding torques; batch FK
//! per pose on every instruction set this CPU has (issue 17). Goals (issue 2): FK ≤ 200 ns,
//! analytic IK (all solutions) ≤ 2 µs. Results go to BENCHMARKS.md.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use trical_core::simd::{self, Isa};
use trical_core::{Chain, RobotModel, Workspace};

fn load(rel: &str) -> Chain {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data")
        .join(rel);
    let text = std::fs::read_to_string(path).expect("data file");
    Chain::new(&RobotModel::from_toml_str(&text).expect("valid model"))
}

fn joint_sets(n: usize) -> Vec<[f64; 6]> {
    // A fixed, deterministic spread of joint sets inside the KR6 limits.
    (0..n)
        .map(|k| {
            let t = k as f64 * 0.618_033_988_75;
            [
                (t * 1.3).sin() * 2.5,
                -1.6 + (t * 0.7).sin() * 1.2,
                1.2 + (t * 1.1).cos() * 0.9,
                (t * 2.3).sin() * 2.0,
                0.2 + (t * 1.7).cos().abs() * 1.5,
                (t * 0.3).cos() * 3.0,
            ]
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let thesis = load("robots/kr6-r700-sixx-thesis.toml");
    let nominal = load("robots/kr6-r700-sixx.toml");
    let qs = joint_sets(1024);
    let mut ws = Workspace::new();

    let mut k = 0;
    c.bench_function("fk_tcp_with_compliance (thesis model)", |b| {
        b.iter(|| {
            k = (k + 1) & 1023;
            black_box(thesis.fk(black_box(&qs[k]), &mut ws))
        })
    });
    c.bench_function("fk_tcp_rigid (nominal model)", |b| {
        b.iter(|| {
            k = (k + 1) & 1023;
            black_box(nominal.fk(black_box(&qs[k]), &mut ws))
        })
    });
    c.bench_function("pose_rigid (nominal model, no torque pass)", |b| {
        b.iter(|| {
            k = (k + 1) & 1023;
            black_box(nominal.pose(black_box(&qs[k]), &mut ws))
        })
    });
    c.bench_function("holding_torques", |b| {
        b.iter(|| {
            k = (k + 1) & 1023;
            black_box(thesis.holding_torques(black_box(&qs[k]), &mut ws))
        })
    });
    let targets: Vec<_> = qs.iter().map(|q| nominal.fk(q, &mut ws)).collect();
    c.bench_function("ik_analytic_all_solutions", |b| {
        b.iter(|| {
            k = (k + 1) & 1023;
            black_box(nominal.ik_analytic(black_box(&targets[k])).ok())
        })
    });
    let targets_cal: Vec<_> = qs.iter().map(|q| thesis.fk(q, &mut ws)).collect();
    c.bench_function("ik_numeric_all_solutions (thesis model)", |b| {
        b.iter(|| {
            k = (k + 1) & 1023;
            black_box(thesis.ik(black_box(&targets_cal[k])).ok())
        })
    });
    // UR5e (UR's DH table in MDH): the UR closed form, on the KR6 joint spread.
    let mut ur = nominal;
    let alpha = [0.0f64, 90.0, 0.0, 0.0, 90.0, -90.0];
    let a = [0.0, 0.0, -425.0, -392.2, 0.0, 0.0];
    let d = [162.5, 0.0, 0.0, 133.3, 99.7, 99.6];
    for i in 0..6 {
        ur.links[i] = trical_core::Link::new(alpha[i].to_radians(), a[i], 0.0, d[i]);
    }
    ur.limits = [[-std::f64::consts::TAU, std::f64::consts::TAU]; 6];
    ur.has_compliance = false;
    let targets_ur: Vec<_> = qs.iter().map(|q| ur.fk(q, &mut ws)).collect();
    c.bench_function("ik_analytic_all_solutions (UR5e)", |b| {
        b.iter(|| {
            k = (k + 1) & 1023;
            black_box(ur.ik_analytic(black_box(&targets_ur[k])).ok())
        })
    });
    // Batch FK on one thread, 1024 poses a call: time per call / 1024 is the time per pose.
    let mut out = vec![0.0; 16 * qs.len()];
    let mut tau = vec![0.0; 6 * qs.len()];
    for isa in Isa::available() {
        let name = isa.name();
        c.bench_function(&format!("batch_1024_poses_with_compliance [{name}]"), |b| {
            b.iter(|| simd::poses_row_major(&thesis, black_box(&qs), &mut out, isa))
        });
        c.bench_function(&format!("batch_1024_poses_rigid [{name}]"), |b| {
            b.iter(|| simd::poses_row_major(&nominal, black_box(&qs), &mut out, isa))
        });
        c.bench_function(&format!("batch_1024_holding_torques [{name}]"), |b| {
            b.iter(|| simd::holding_torques(&thesis, black_box(&qs), &mut tau, isa))
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
