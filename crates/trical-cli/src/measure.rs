//! `trical measure`: run a plan against the cell and record every point.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use trical_io::campaign;
use trical_io::cell::{Cell, ConnectOptions};
use trical_io::plan_file::PlanFile;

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
pub fn run(a: &MeasureArgs, json: bool) -> anyhow::Result<()> {
    let cell = Cell::read(&a.cell)?;
    let plan = PlanFile::read(&a.plan)?;
    let stop = Arc::new(AtomicBool::new(false));
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    let bar = crate::progress::bar(
        plan.poses.len() as u64,
        "measure",
        crate::progress::hidden(json),
    );
    let summary = rt.block_on(async {
        let s2 = stop.clone();
        tokio::spawn(async move {
            if tokio::signal::ctrl_c().await.is_ok() {
                log::warn!("Ctrl-C: stopping after the current motion; files are closed cleanly");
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
        // The simulated arm starts at the first approach pose.
        let opts = ConnectOptions {
            seed: a.seed,
            home_deg: plan.poses.first().map(|p| p.approach_deg),
            accept_below_mm: a.accept_below_mm,
        };
        let mut c = cell.connect(&opts).await?;
        anyhow::Ok(
            campaign::run(
                &mut c.robot,
                &mut c.probe,
                &plan,
                &a.out,
                &c.settings,
                a.resume,
                stop.clone(),
                &mut on_progress,
            )
            .await?,
        )
    });
    bar.finish_and_clear();
    let s = summary?;
    if json {
        crate::output::json_line(&serde_json::json!({
            "files": [s.csv.display().to_string(), s.mcap.display().to_string()],
            "measured": s.measured,
            "skipped": s.skipped,
            "centering_moves": s.centering_moves,
            "planned": plan.poses.len(),
        }))
    } else {
        crate::output::text(&format!(
            "{} poses measured, {} already recorded, {} centring moves; {} and {}",
            s.measured,
            s.skipped,
            s.centering_moves,
            s.csv.display(),
            s.mcap.display()
        ))
    }
}
