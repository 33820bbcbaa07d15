//! Shared helpers of the core integration tests.
#![allow(dead_code)]

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use trical_core::{Chain, Joints, RobotModel};

/// The repository's `data/` folder.
pub fn data(rel: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data")
        .join(rel)
}

pub fn load(rel: &str) -> RobotModel {
    let text = std::fs::read_to_string(data(rel)).unwrap();
    RobotModel::from_toml_str(&text).unwrap()
}

pub fn nominal() -> RobotModel {
    load("robots/kr6-r700-sixx.toml")
}

pub fn thesis() -> RobotModel {
    load("robots/kr6-r700-sixx-thesis.toml")
}

/// The thesis' four-ball artifact (`data/artifacts/thesis-4ball.toml`).
pub fn thesis_artifact() -> trical_core::Artifact {
    trical_core::Artifact::from_toml_str(
        &std::fs::read_to_string(data("artifacts/thesis-4ball.toml")).unwrap(),
    )
    .unwrap()
}

/// The collision model of the thesis cell (`data/cells/thesis-cell.toml`).
pub fn thesis_cell() -> trical_core::collision::CollisionModel {
    let text = std::fs::read_to_string(data("cells/thesis-cell.toml")).unwrap();
    let t: toml::Table = toml::from_str(&text).unwrap();
    t["collision"].clone().try_into().unwrap()
}

/// A DETMAX plan of `per_ball` poses per ball of the thesis artifact in the thesis cell
/// (1200 orientations a ball), as (ball, probe joints).
pub fn thesis_ball_poses(model: &RobotModel, per_ball: usize) -> Vec<(u32, [f64; 6])> {
    let o = trical_core::plan::PlanOptions {
        pool_orientations: 1200,
        per_ball,
        ..trical_core::plan::PlanOptions::default()
    };
    let p = trical_core::plan::plan(
        model,
        &thesis_artifact(),
        &thesis_cell(),
        &o,
        &mut |_, _, _| {},
    )
    .unwrap();
    p.poses.iter().map(|(b, c)| (*b, c.probe)).collect()
}

pub fn rng(seed: u64) -> StdRng {
    StdRng::seed_from_u64(seed)
}

/// A random joint vector inside the limits, `margin` rad from each.
pub fn random_q(chain: &Chain, rng: &mut StdRng, margin: f64) -> Joints {
    std::array::from_fn(|i| {
        let l = chain.limits[i];
        rng.random_range(l[0] + margin..l[1] - margin)
    })
}

/// The world point `T_world_tcp(q)·r` of `model` (mm).
pub fn point(model: &RobotModel, q: &Joints, r: &nalgebra::Vector3<f64>) -> nalgebra::Vector3<f64> {
    Chain::new(model).tcp(q).transform_point(r)
}

/// Central difference of [`point`] in parameter `p` (per internal unit: mm, rad,
/// rad/N·m), the step 1e-4 in the outside unit (1e-5 deg/N·m for a compliance).
pub fn fd_point_column(
    model: &RobotModel,
    p: trical_core::ParamId,
    q: &Joints,
    r: &nalgebra::Vector3<f64>,
) -> nalgebra::Vector3<f64> {
    let unit = p.unit();
    let h = match unit {
        trical_core::Unit::DegPerNm => 1e-5,
        _ => 1e-4,
    };
    let v = model.param(p);
    let mut mp = model.clone();
    mp.set_param(p, v + h).unwrap();
    let mut mm = model.clone();
    mm.set_param(p, v - h).unwrap();
    (point(&mp, q, r) - point(&mm, q, r)) / (2.0 * h * unit.to_internal())
}

/// A pool of `n` random 3×m blocks in `groups` groups (pose i in group i mod groups), for
/// DETMAX and accuracy-objective checks.
pub fn random_pool(n: usize, m: usize, groups: usize, seed: u64) -> trical_core::detmax::Pool {
    let mut r = rng(seed);
    trical_core::detmax::Pool {
        m,
        group: (0..n).map(|i| i % groups).collect(),
        blocks: (0..3 * m * n).map(|_| r.random_range(-1.0..1.0)).collect(),
    }
}
