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
