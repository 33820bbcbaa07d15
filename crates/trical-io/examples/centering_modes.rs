//! Full centring against accept-residual mode (issue 5), in the simulated cell.
//!
//! Plans 80 poses on the nominal KR 6 R700 sixx, runs the campaign on a [`SimCell`] whose
//! truth is the thesis robot, once per centring mode; identifies each measurement set from
//! the nominal model and validates it on noise-free tracker points of the truth (the run
//! itself is `tests/support/centering_run.rs`, shared with the test).
//!
//! `cargo run --release -p trical-io --example centering_modes`

use std::path::{Path, PathBuf};

use trical_core::observation::point_observations;
use trical_core::plan::{PlanOptions, plan};
use trical_core::sim::{self, Noise};
use trical_io::cell::Cell;
use trical_io::centering::CenteringSettings;
use trical_io::plan_file::PlanFile;

/// Time per indicator read, s (the Sylvac answers about 8 times a second).
const READ_S: f64 = 0.125;
/// Settle time after every robot motion, s.
const SETTLE_S: f64 = 0.5;

fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data")
        .join(rel)
}

#[path = "../tests/support/centering_run.rs"]
mod centering_run;

#[tokio::main(flavor = "current_thread")]
async fn main() {
    let nominal = trical_io::read_robot(&data("robots/kr6-r700-sixx.toml")).expect("nominal");
    let truth = trical_io::read_robot(&data("robots/kr6-r700-sixx-thesis.toml")).expect("truth");
    let art = trical_io::read_artifact(&data("artifacts/thesis-4ball.toml")).expect("artifact");
    let cell = Cell::read(&data("cells/thesis-cell.toml")).expect("cell");
    let o = PlanOptions::default();
    let p = plan(
        &nominal,
        &art,
        cell.collision().expect("collision"),
        &o,
        &mut |_, _, _| {},
    )
    .expect("plan");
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
        out.push((
            label,
            centering_run::run_mode(c, (&nominal, &truth, &art), &plan, &validation, 7).await,
        ));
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
    for (label, r) in &out {
        let n = r.summary.measured as f64;
        let time_s = r.motion_s + READ_S * r.reads as f64 + SETTLE_S * r.motions as f64;
        println!(
            "| {label} | {} | {:.2} | {:.1} | {:.4} | {:.4} | {:.4} |",
            r.summary.measured,
            r.moves_per_point(),
            time_s / n,
            r.id.rms_mm,
            r.validation_mean(),
            r.validation_errors.iter().copied().fold(0.0, f64::max)
        );
    }

    println!("\nIdentified parameters, difference from full centring (outside units):\n");
    print!("| parameter | full |");
    for (label, _) in &out[1..] {
        print!(" Δ {label} |");
    }
    println!();
    println!("|---|---|{}", "---|".repeat(out.len() - 1));
    for (k, e) in out[0].1.id.estimates.iter().enumerate() {
        print!("| {} | {:.5} |", e.id.name(), e.identified);
        for (_, r) in &out[1..] {
            print!(" {:+.5} |", r.id.estimates[k].identified - e.identified);
        }
        println!();
    }
}
