//! One campaign on the in-process simulated cell with given centring settings, then the
//! identification from its file and the validation of the result: shared by the
//! accept-residual test (`tests/centering_modes.rs`) and the full study
//! (`examples/centering_modes.rs`), which include this file with `#[path]`; each reads
//! what it needs of the result.
#![allow(dead_code)]

use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use trical_core::observation::ball_observations;
use trical_core::{
    Artifact, BallMeasurement, Chain, Identification, IdentifyOptions, Observation, RobotModel,
    identify,
};
use trical_io::campaign::{self, CampaignSettings, Summary};
use trical_io::centering::CenteringSettings;
use trical_io::devices::{DeviceError, Probe, RobotLink};
use trical_io::measurements::read_ball_csv;
use trical_io::plan_file::PlanFile;
use trical_io::simcell::SimCell;

/// The robot side of the simulated cell, counting motions.
struct Counted {
    cell: SimCell,
    motions: usize,
}

impl RobotLink for Counted {
    async fn joints(&mut self) -> Result<[f64; 6], DeviceError> {
        self.cell.joints().await
    }
    async fn ptp(&mut self, q_deg: [f64; 6], vel_percent: u8) -> Result<(), DeviceError> {
        self.motions += 1;
        self.cell.ptp(q_deg, vel_percent).await
    }
    async fn move_tool(&mut self, d_mm: [f64; 3], vel_percent: u8) -> Result<(), DeviceError> {
        self.motions += 1;
        self.cell.move_tool(d_mm, vel_percent).await
    }
}

/// The probe side of the same cell, counting reads.
struct CountedProbe {
    cell: SimCell,
    reads: usize,
}

impl Probe for CountedProbe {
    async fn read(&mut self) -> Result<[Option<f64>; 3], DeviceError> {
        self.reads += 1;
        self.cell.read().await
    }
}

/// What one mode did.
pub struct ModeRun {
    /// The campaign's summary.
    pub summary: Summary,
    /// Robot motions (PTP and relative moves).
    pub motions: usize,
    /// Probe reads.
    pub reads: usize,
    /// Simulated motion time, s.
    pub motion_s: f64,
    /// The recorded measurements.
    pub measurements: Vec<BallMeasurement>,
    /// The identification from them (truncated SVD allowed).
    pub id: Identification,
    /// The calibrated model's position error on each validation point, mm.
    pub validation_errors: Vec<f64>,
}

impl ModeRun {
    /// Centring moves per measured point.
    pub fn moves_per_point(&self) -> f64 {
        self.summary.centering_moves as f64 / self.summary.measured as f64
    }

    /// The largest |reading| recorded, mm.
    pub fn worst_r(&self) -> f64 {
        self.measurements
            .iter()
            .flat_map(|m| m.r)
            .fold(0.0f64, |a, v| a.max(v.abs()))
    }

    /// Mean validation error, mm.
    pub fn validation_mean(&self) -> f64 {
        self.validation_errors.iter().sum::<f64>() / self.validation_errors.len() as f64
    }
}

/// Run `plan` on a fresh cell (`truth`, `art`, `seed`) with `centering`; identify from the
/// file starting at `nominal`; validate on `validation`.
pub async fn run_mode(
    centering: CenteringSettings,
    (nominal, truth, art): (&RobotModel, &RobotModel, &Artifact),
    plan: &PlanFile,
    validation: &[Observation],
    seed: u64,
) -> ModeRun {
    let dir = tempfile::tempdir().expect("temporary directory");
    let home = plan.poses[0].approach_deg.map(f64::to_radians);
    let cell = SimCell::new(truth, art, home, seed);
    let mut robot = Counted {
        cell: cell.clone(),
        motions: 0,
    };
    let mut probe = CountedProbe {
        cell: cell.clone(),
        reads: 0,
    };
    let settings = CampaignSettings {
        centering,
        ..CampaignSettings::default()
    };
    let summary = campaign::run(
        &mut robot,
        &mut probe,
        &campaign::CampaignInputs::new(plan, nominal, art),
        dir.path(),
        &settings,
        false,
        Arc::new(AtomicBool::new(false)),
        &mut |_| {},
    )
    .await
    .expect("campaign");
    let measurements = read_ball_csv(&summary.csv).expect("measurements");
    let obs = ball_observations(art, &measurements, 0.01).expect("observations");
    let opts = IdentifyOptions {
        truncate: true,
        ..IdentifyOptions::default()
    };
    let id = identify(nominal, &obs, &nominal.identified_parameters(), &opts).expect("identify");
    let chain = Chain::new(&id.model);
    let validation_errors = validation
        .iter()
        .map(|o| (chain.tcp(&o.q).p - o.target).norm())
        .collect();
    ModeRun {
        summary,
        motions: robot.motions,
        reads: probe.reads,
        motion_s: cell.motion_seconds(),
        measurements,
        id,
        validation_errors,
    }
}
