//! Full centring against accept-residual mode (issue 5), in the simulated cell.
//!
//! Plans 80 poses on the nominal KR 6 R700 sixx, runs the campaign on a [`SimCell`] whose
//! truth is the thesis robot, once per centring mode; identifies each measurement set from
//! the nominal model and validates it on noise-free tracker points of the truth.
//!
//! `cargo run --release -p trical-io --example centering_modes`

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use trical_core::observation::{ball_observations, point_observations};
use trical_core::plan::{PlanOptions, plan};
use trical_core::sim::{self, Noise};
use trical_core::{Artifact, Chain, Identification, IdentifyOptions, RobotModel, identify};
use trical_io::campaign::{self, CampaignSettings};
use trical_io::cell::Cell;
use trical_io::centering::CenteringSettings;
use trical_io::devices::{DeviceError, Probe, RobotLink};
use trical_io::measurements::read_ball_csv;
use trical_io::plan_file::PlanFile;
use trical_io::simcell::SimCell;

/// Time per indicator read, s (the Sylvac answers about 8 times a second).
const READ_S: f64 = 0.125;
/// Settle time after every robot motion, s.
const SETTLE_S: f64 = 0.5;

fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data")
        .join(rel)
}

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

struct Outcome {
    label: String,
    points: usize,
    moves_per_point: f64,
    time_per_point_s: f64,
    id: Identification,
    val_mean_mm: f64,
    val_max_mm: f64,
}

#[allow(clippy::too_many_arguments)]
async fn run_mode(
    label: &str,
    centering: CenteringSettings,
    nominal: &RobotModel,
    truth: &RobotModel,
    art: &Artifact,
    plan: &PlanFile,
    validation: &[trical_core::Observation],
    seed: u64,
) -> Outcome {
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
        plan,
        dir.path(),
        &settings,
        false,
        Arc::new(AtomicBool::new(false)),
        &mut |_| {},
    )
    .await
    .expect("campaign");
    let n = summary.measured;
    let time_s =
        cell.motion_seconds() + READ_S * probe.reads as f64 + SETTLE_S * robot.motions as f64;
    let meas = read_ball_csv(&summary.csv).expect("measurements");
    let obs = ball_observations(art, &meas, 0.01).expect("observations");
    let opts = IdentifyOptions {
        truncate: true,
        ..IdentifyOptions::default()
    };
    let id = identify(nominal, &obs, &nominal.identified_parameters(), &opts).expect("identify");
    let chain = Chain::new(&id.model);
    let errs: Vec<f64> = validation
        .iter()
        .map(|o| (chain.tcp(&o.q).p - o.target).norm())
        .collect();
    Outcome {
        label: label.into(),
        points: n,
        moves_per_point: summary.centering_moves as f64 / n as f64,
        time_per_point_s: time_s / n as f64,
        val_mean_mm: errs.iter().sum::<f64>() / errs.len() as f64,
        val_max_mm: errs.iter().copied().fold(0.0, f64::max),
        id,
    }
}

#[tokio::main(flavor = "current_thread")]
async fn main() {
    let nominal = trical_io::read_robot(&data("robots/kr6-r700-sixx.toml")).expect("nominal");
    let truth = trical_io::read_robot(&data("robots/kr6-r700-sixx-thesis.toml")).expect("truth");
    let art = trical_io::read_artifact(&data("artifacts/thesis-4ball.toml")).expect("artifact");
    let cell = Cell::read(&data("cells/thesis-cell.toml")).expect("cell");
    let o = PlanOptions::default();
    let p = plan(&nominal, &art, &cell.collision, &o, &mut |_, _, _| {}).expect("plan");
    let plan = PlanFile::new(&nominal.name, &p);
    let pts = sim::tracker_points(&truth, 500, 10.0, &Noise::NONE, 2024).expect("tracker");
    let validation = point_observations(&pts, 1.0).expect("validation points");

    let full = CenteringSettings {
        tolerance_mm: 0.003,
        ..CenteringSettings::default()
    };
    let modes = [
        ("full centring (3 µm)", full),
        (
            "accept-residual 0.2 mm",
            CenteringSettings {
                accept_below_mm: Some(0.2),
                ..full
            },
        ),
        (
            "accept-residual 0.05 mm",
            CenteringSettings {
                accept_below_mm: Some(0.05),
                ..full
            },
        ),
    ];
    let mut out = Vec::new();
    for (label, c) in modes {
        out.push(run_mode(label, c, &nominal, &truth, &art, &plan, &validation, 7).await);
    }

    println!(
        "{} poses planned; validation on 500 noise-free tracker points of the truth.\n",
        plan.poses.len()
    );
    println!(
        "Time model per point: simulated motion time of the SimCell (joint travel at the \
         commanded speed + 0.2 s per motion) + {READ_S} s per indicator read (Sylvac ~8 \
         replies/s) + {SETTLE_S} s settle per robot motion (approach, probe, centring moves, \
         retract), divided by the points measured.\n"
    );
    println!(
        "| mode | points | moves/point | time/point s | residual RMS mm | validation mean mm | max mm |"
    );
    println!("|---|---|---|---|---|---|---|");
    for r in &out {
        println!(
            "| {} | {} | {:.2} | {:.1} | {:.4} | {:.4} | {:.4} |",
            r.label,
            r.points,
            r.moves_per_point,
            r.time_per_point_s,
            r.id.rms_mm,
            r.val_mean_mm,
            r.val_max_mm
        );
    }

    println!("\nIdentified parameters, difference from full centring (outside units):\n");
    print!("| parameter | full |");
    for r in &out[1..] {
        print!(" Δ {} |", r.label);
    }
    println!();
    println!("|---|---|{}", "---|".repeat(out.len() - 1));
    for (k, e) in out[0].id.estimates.iter().enumerate() {
        print!("| {} | {:.5} |", e.id.name(), e.identified);
        for r in &out[1..] {
            print!(" {:+.5} |", r.id.estimates[k].identified - e.identified);
        }
        println!();
    }
}
