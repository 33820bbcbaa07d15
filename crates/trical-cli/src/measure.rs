//! `trical measure`: run a plan against the cell and record every point.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::bail;
use indicatif::{ProgressBar, ProgressStyle};
use trical_io::campaign::{self, CampaignSettings};
use trical_io::cell::Cell;
use trical_io::centering::CenteringSettings;
use trical_io::plan_file::PlanFile;
use trical_io::simcell::SimCell;

/// Arguments of `trical measure`.
#[derive(Debug, clap::Args)]
pub struct MeasureArgs {
    /// Cell TOML (robot driver, indicators, centring, artifact).
    #[arg(long, value_name = "FILE")]
    cell: PathBuf,
    /// plan.json from `trical plan`.
    #[arg(long, value_name = "FILE")]
    plan: PathBuf,
    /// Output folder: measurements.csv and session.mcap.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Continue a campaign in DIR, skipping the poses already recorded.
    #[arg(long)]
    resume: bool,
    /// Accept-residual mode: stop centring once every |reading| is below this, mm.
    #[arg(long, value_name = "MM")]
    accept_below_mm: Option<f64>,
    /// Seed of the simulated cell (driver = "sim").
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

/// Run `trical measure`.
pub fn run(a: &MeasureArgs) -> anyhow::Result<()> {
    let cell = Cell::read(&a.cell)?;
    let plan = PlanFile::read(&a.plan)?;
    let c = &cell.centering;
    let settings = CampaignSettings {
        centering: CenteringSettings {
            tolerance_mm: c.tolerance_um * 1e-3,
            max_step_mm: c.max_step_mm,
            max_iterations: c.max_iterations,
            accept_below_mm: a.accept_below_mm,
        },
        ..CampaignSettings::default()
    };
    let stop = Arc::new(AtomicBool::new(false));
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    let bar = ProgressBar::new(plan.poses.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{prefix:>8} [{bar:40}] {pos}/{len} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_prefix("measure");
    let summary = rt.block_on(async {
        let s2 = stop.clone();
        tokio::spawn(async move {
            if tokio::signal::ctrl_c().await.is_ok() {
                eprintln!("\nCtrl-C: stopping after the current motion; files are closed cleanly");
                s2.store(true, Ordering::SeqCst);
            }
        });
        let mut on_progress = |p: campaign::Progress| {
            bar.set_position(p.done as u64);
            bar.set_message(format!(
                "centring iteration {} residual {:.4} mm",
                p.iteration, p.residual_mm
            ));
        };
        match cell.robot.driver.as_str() {
            "sim" => {
                let truth_path = cell.robot.truth.as_ref().unwrap_or(&cell.robot.model);
                let truth = trical_io::read_robot(truth_path)?;
                let artifact = trical_io::read_artifact(&cell.artifact.file)?;
                let home = plan
                    .poses
                    .first()
                    .map(|p| p.approach_deg.map(f64::to_radians))
                    .unwrap_or([0.0; 6]);
                let sim = SimCell::new(&truth, &artifact, home, a.seed);
                let (mut r, mut p) = (sim.clone(), sim);
                Ok(campaign::run(
                    &mut r,
                    &mut p,
                    &plan,
                    &a.out,
                    &settings,
                    a.resume,
                    stop.clone(),
                    &mut on_progress,
                )
                .await?)
            }
            "kukavarproxy" => {
                // The real cell: the KRL contract over KUKAVARPROXY, three Sylvac lines.
                let opts = trical_io::kvp::client::KvpOptions {
                    timeout: std::time::Duration::from_millis(cell.probe.timeout_ms.max(1000)),
                    ..Default::default()
                };
                let client =
                    trical_io::kvp::client::KvpClient::connect_str(&cell.robot.address, opts)
                        .await
                        .map_err(|e| {
                            crate::DeviceFailure(format!(
                                "robot controller {}: {e}",
                                cell.robot.address
                            ))
                        })?;
                let mut robot = trical_io::kvp::link::KrlRobot::new(
                    client,
                    trical_io::kvp::link::KrlOptions::default(),
                )
                .await
                .map_err(|e| crate::DeviceFailure(format!("robot controller: {e}")))?;
                let mut probe =
                    trical_io::sylvac::probe::SylvacProbe::open(&cell.probe).map_err(|e| {
                        crate::DeviceFailure(format!("indicators of {}: {e}", a.cell.display()))
                    })?;
                Ok(campaign::run(
                    &mut robot,
                    &mut probe,
                    &plan,
                    &a.out,
                    &settings,
                    a.resume,
                    stop.clone(),
                    &mut on_progress,
                )
                .await?)
            }
            other => bail!("robot driver `{other}` is not `sim` or `kukavarproxy`"),
        }
    });
    bar.finish_and_clear();
    let s = summary?;
    println!(
        "{} poses measured, {} already recorded, {} centring moves; {} and {}",
        s.measured,
        s.skipped,
        s.centering_moves,
        s.csv.display(),
        s.mcap.display()
    );
    Ok(())
}
