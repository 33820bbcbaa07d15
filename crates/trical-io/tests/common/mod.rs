//! Shared helpers of the cell tests: the repository's data, a small plan, and the check
//! that a campaign's file holds every planned pose once, each on its true ball.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use trical_core::plan::{PlanOptions, plan};
use trical_core::{Artifact, Chain, RobotModel};
use trical_io::cell::Cell;
use trical_io::measurements::read_ball_csv;
use trical_io::plan_file::PlanFile;

/// A file under the repository's `data/`.
pub fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data")
        .join(rel)
}

/// The nominal and true (thesis) models, the artifact, and a plan of `per_ball` poses per
/// ball on the thesis cell.
pub fn small_plan(per_ball: usize) -> (RobotModel, RobotModel, Artifact, PlanFile) {
    let art = trical_io::read_artifact(&data("artifacts/thesis-4ball.toml")).unwrap();
    small_plan_on(art, per_ball, 1500)
}

/// [`small_plan`] on the artifact `art` (e.g. with placements), from a pool of `pool`
/// orientations.
pub fn small_plan_on(
    art: Artifact,
    per_ball: usize,
    pool: usize,
) -> (RobotModel, RobotModel, Artifact, PlanFile) {
    let o = PlanOptions {
        pool_orientations: pool,
        per_ball,
        ..PlanOptions::default()
    };
    small_plan_with(art, &o)
}

/// [`small_plan_on`] with the plan options `o` (e.g. payloads).
pub fn small_plan_with(
    art: Artifact,
    o: &PlanOptions,
) -> (RobotModel, RobotModel, Artifact, PlanFile) {
    let nominal = trical_io::read_robot(&data("robots/kr6-r700-sixx.toml")).unwrap();
    let truth = trical_io::read_robot(&data("robots/kr6-r700-sixx-thesis.toml")).unwrap();
    let cell = Cell::read(&data("cells/thesis-cell.toml")).unwrap();
    let p = plan(
        &nominal,
        &art,
        cell.collision().unwrap(),
        o,
        &mut |_, _, _| {},
    )
    .unwrap();
    let file = PlanFile::new(&nominal.name, &p);
    (nominal, truth, art, file)
}

/// Every planned pose exactly once in `dir/measurements.csv`, each |r| below `max_r_mm`,
/// and each point through the true model within 0.01 mm of its ball.
pub fn check_rows(dir: &Path, plan: &PlanFile, truth: &RobotModel, art: &Artifact, max_r_mm: f64) {
    let text = std::fs::read_to_string(dir.join("measurements.csv")).unwrap();
    let idx: Vec<usize> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    let mut sorted = idx.clone();
    sorted.sort();
    assert_eq!(
        sorted,
        (1..=plan.poses.len()).collect::<Vec<_>>(),
        "each pose exactly once"
    );
    let rows = read_ball_csv(&dir.join("measurements.csv")).unwrap();
    let chain = Chain::new(truth);
    for (m, i) in rows.iter().zip(&idx) {
        assert_eq!(m.ball, plan.poses[i - 1].ball);
        assert!(m.r.iter().all(|v| v.abs() < max_r_mm), "{:?}", m.r);
        let p = chain
            .tcp(&m.q)
            .transform_point(&nalgebra::Vector3::from(m.r));
        let err = (p - art.centre(m.ball).unwrap()).norm();
        assert!(err < 0.01, "pose {i}: {err} mm");
    }
}

/// One campaign session of `inputs` on the in-process simulated cell `cell` into `dir`,
/// never stopped by the user.
pub async fn run_on_sim(
    cell: &trical_io::simcell::SimCell,
    inputs: &trical_io::campaign::CampaignInputs<'_>,
    dir: &Path,
    settings: &trical_io::campaign::CampaignSettings,
    resume: bool,
) -> Result<trical_io::campaign::Summary, trical_io::campaign::CampaignError> {
    let (mut r, mut p) = (cell.clone(), cell.clone());
    trical_io::campaign::run(
        &mut r,
        &mut p,
        inputs,
        dir,
        settings,
        resume,
        std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false)),
        &mut |_| {},
    )
    .await
}
