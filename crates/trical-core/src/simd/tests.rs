//! Every instruction set against the scalar reference ([`Chain::pose`],
//! [`Chain::holding_torques`]) on the shipped models and variants of them that exercise
//! each branch of the kernel (compliance, transmission errors, payload, a tilted world),
//! at random joints, edge values (0, ±π, the limits) and values the lanes must hand back
//! to the scalar path (NaN, ±∞, 1e308).

use super::*;
use rand::{Rng, SeedableRng, rngs::StdRng};

use crate::test_models::shipped as model;

/// The shipped KR6 models and UR5e, and the thesis model with transmission errors, a
/// payload, no compliance on joint 2 and a tilted gravity direction.
fn chains() -> Vec<(String, Chain)> {
    let mut out: Vec<(String, Chain)> = [
        "kr6-r700-sixx-thesis.toml",
        "kr6-r700-sixx.toml",
        "ur5e.toml",
        "abb-irb2400.toml",
    ]
    .iter()
    .map(|f| (f.to_string(), Chain::new(&model(f))))
    .collect();
    let mut m = model("kr6-r700-sixx-thesis.toml");
    for (i, j) in m.joints.iter_mut().enumerate() {
        j.harmonics_deg = [0.01 * i as f64, -0.02, 0.005, 0.003 * i as f64];
    }
    m.joints[1].compliance_deg_per_nm = 0.0;
    m.payload.mass_kg = 3.5;
    m.payload.com_mm = [10.0, -20.0, 60.0];
    m.gravity.world_up = [0.1, -0.2, 0.97];
    out.push(("thesis + harmonics, payload, tilt".into(), Chain::new(&m)));
    out
}

/// Random joints inside and around the limits, then edge values.
fn joint_sets(chain: &Chain, n: usize, seed: u64) -> Vec<Joints> {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut qs: Vec<Joints> = (0..n)
        .map(|_| {
            std::array::from_fn(|i| {
                let [lo, hi] = chain.limits[i];
                rng.random_range(lo - 0.5..hi + 0.5)
            })
        })
        .collect();
    let pi = std::f64::consts::PI;
    for edge in [0.0, pi, -pi, pi / 2.0, -pi / 2.0, 2.0 * pi] {
        qs.push([edge; 6]);
    }
    qs.push(std::array::from_fn(|i| chain.limits[i][0]));
    qs.push(std::array::from_fn(|i| chain.limits[i][1]));
    qs
}

fn compare(got: &[f64], want: &[f64], width: usize, tol: f64, what: &str) {
    for (k, (g, w)) in got.chunks(width).zip(want.chunks(width)).enumerate() {
        for (i, (a, b)) in g.iter().zip(w).enumerate() {
            let ok = (a - b).abs() <= tol || (a.is_nan() && b.is_nan()) || a == b;
            assert!(ok, "{what}: pose {k} value {i}: {a} vs reference {b}");
        }
    }
}

#[test]
fn every_instruction_set_matches_the_scalar_reference() {
    let isas = Isa::available();
    eprintln!(
        "instruction sets: {:?}",
        isas.iter().map(|i| i.name()).collect::<Vec<_>>()
    );
    for (name, chain) in chains() {
        let qs = joint_sets(&chain, 4001, 17);
        let n = qs.len();
        let (mut want_p, mut want_t) = (vec![0.0; 16 * n], vec![0.0; 6 * n]);
        poses_row_major(&chain, &qs, &mut want_p, Isa::Scalar);
        holding_torques(&chain, &qs, &mut want_t, Isa::Scalar);
        // The scalar path is Chain::fk / Chain::holding_torques themselves.
        let mut ws = Workspace::new();
        assert_eq!(
            &want_p[16 * 5..16 * 6],
            chain.fk(&qs[5], &mut ws).to_rows().as_flattened()
        );
        assert_eq!(
            &want_t[6 * 9..6 * 10],
            &chain.holding_torques(&qs[9], &mut ws)
        );
        for &isa in &isas[1..] {
            let (mut p, mut t) = (vec![f64::NAN; 16 * n], vec![f64::NAN; 6 * n]);
            poses_row_major(&chain, &qs, &mut p, isa);
            holding_torques(&chain, &qs, &mut t, isa);
            // 1e-9 mm on positions, and rotations to 1e-12; torques to 1e-9 N·m.
            compare(
                &p,
                &want_p,
                16,
                1e-9,
                &format!("{name} {} poses", isa.name()),
            );
            for (g, w) in p.chunks(4).zip(want_p.chunks(4)) {
                for (a, b) in g[..3].iter().zip(&w[..3]) {
                    assert!(
                        (a - b).abs() < 1e-12,
                        "{name} {}: rotation {a} vs {b}",
                        isa.name()
                    );
                }
            }
            compare(
                &t,
                &want_t,
                6,
                1e-9,
                &format!("{name} {} torques", isa.name()),
            );
        }
    }
}

/// AVX-512 and AVX2 take the same fused steps in every lane: the same bits, pose for
/// pose (where the CPU has both).
#[test]
fn avx512_and_avx2_give_the_same_bits() {
    let isas = Isa::available();
    if !(isas.contains(&Isa::Avx512) && isas.contains(&Isa::Avx2Fma)) {
        eprintln!("skipped: this CPU lacks AVX-512 or AVX2");
        return;
    }
    for (name, chain) in chains() {
        let qs = joint_sets(&chain, 1001, 5);
        let n = qs.len();
        let run = |isa| {
            let (mut p, mut t) = (vec![f64::NAN; 16 * n], vec![f64::NAN; 6 * n]);
            let mut f = vec![f64::NAN; super::frames_len(n)];
            poses_row_major(&chain, &qs, &mut p, isa);
            holding_torques(&chain, &qs, &mut t, isa);
            super::frames(&chain, &qs, &mut f, isa);
            [p, t, f].map(|v| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
        };
        assert!(
            run(Isa::Avx512) == run(Isa::Avx2Fma),
            "{name}: AVX-512 and AVX2 differ"
        );
    }
}

#[test]
fn values_the_lanes_cannot_serve_take_the_scalar_path() {
    let chain = Chain::new(&model("kr6-r700-sixx-thesis.toml"));
    let mut qs = joint_sets(&chain, 37, 3);
    qs[2][3] = f64::NAN;
    qs[9][0] = f64::INFINITY;
    qs[14][5] = -1e308;
    qs[21][1] = 5000.0;
    let n = qs.len();
    let mut want = vec![0.0; 16 * n];
    poses_row_major(&chain, &qs, &mut want, Isa::Scalar);
    for isa in Isa::available() {
        let mut got = vec![0.0; 16 * n];
        poses_row_major(&chain, &qs, &mut got, isa);
        // The groups holding them are computed by the scalar path: the same bits.
        for k in [2, 9, 14, 21] {
            let (g, w) = (&got[16 * k..16 * k + 16], &want[16 * k..16 * k + 16]);
            for (a, b) in g.iter().zip(w) {
                assert!(
                    a.to_bits() == b.to_bits(),
                    "{}: pose {k}: {a} vs {b}",
                    isa.name()
                );
            }
        }
        compare(&got, &want, 16, 1e-9, isa.name());
    }
}

#[test]
fn a_short_output_writes_only_the_poses_it_holds() {
    let chain = Chain::new(&model("kr6-r700-sixx.toml"));
    let qs = joint_sets(&chain, 11, 5);
    for isa in Isa::available() {
        let mut out = vec![7.0; 16 * 5 + 3];
        poses_row_major(&chain, &qs, &mut out, isa);
        assert!(out[16 * 5..].iter().all(|&v| v == 7.0), "{}", isa.name());
        let mut want = vec![0.0; 16 * 5];
        poses_row_major(&chain, &qs[..5], &mut want, Isa::Scalar);
        compare(&out[..16 * 5], &want, 16, 1e-9, isa.name());
    }
}

#[test]
fn every_instruction_set_gives_the_frames_of_the_scalar_chain() {
    // The frames the identification Jacobian is built from: F0..F6 and the TCP as
    // Chain::fk leaves them in its workspace (after compliance), each instruction set to
    // 1e-9 mm and 1e-12 in rotation; the scalar path is the workspace itself.
    for (name, chain) in chains() {
        let qs = joint_sets(&chain, 257, 23);
        let n = qs.len();
        let mut ws = Workspace::new();
        let mut want = vec![0.0; FRAMES_WIDTH * n];
        for (q, o) in qs.iter().zip(want.chunks_exact_mut(FRAMES_WIDTH)) {
            chain.fk(q, &mut ws);
            for (f, v) in ws
                .frames
                .iter()
                .chain([&ws.tcp])
                .zip(o.chunks_exact_mut(FRAME_VALUES))
            {
                for col in 0..3 {
                    for row in 0..3 {
                        v[3 * col + row] = f.r[(row, col)];
                    }
                }
                v[9..].copy_from_slice(&[f.p.x, f.p.y, f.p.z]);
            }
        }
        for isa in Isa::available() {
            let mut buf = vec![f64::NAN; frames_len(n)];
            frames(&chain, &qs, &mut buf, isa);
            // Pose-major, as `want` is: the layout read back by its own reader.
            let got: Vec<f64> = (0..n)
                .flat_map(|k| (0..FRAMES_WIDTH).map(move |v| (k, v)))
                .map(|(k, v)| PoseFrames::of(&buf, k).value(v))
                .collect();
            compare(
                &got,
                &want,
                FRAMES_WIDTH,
                1e-9,
                &format!("{name} {} frames", isa.name()),
            );
            for (g, w) in got.chunks(FRAME_VALUES).zip(want.chunks(FRAME_VALUES)) {
                for (a, b) in g[..9].iter().zip(&w[..9]) {
                    assert!(
                        (a - b).abs() < 1e-12,
                        "{name} {}: rotation {a} vs {b}",
                        isa.name()
                    );
                }
            }
        }
    }
}
