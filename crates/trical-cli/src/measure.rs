//! `trical measure`: run a plan against the cell and record every point.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use trical_io::campaign::{self, CampaignError, CampaignInputs};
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
    /// The placement of the artifact now on the table (`home`, a placement's name or
    /// number): only its poses are measured; the rest wait for their own session.
    /// Default: home on a real cell, every placement on the simulated one.
    #[arg(long, value_name = "NAME")]
    placement: Option<String>,
    /// The payload now on the probe, kg (a plan with `--payloads`): only its poses are
    /// measured; the rest wait for their own session. Default: the simulated cell
    /// changes it itself; a real cell stops at the plan's first payload.
    #[arg(long, value_name = "KG")]
    payload: Option<f64>,
    /// Show the campaign live in Foxglove (Open connection → Foxglove WebSocket): a
    /// server on ADDR, default 127.0.0.1:8765 (port 0: any free port, printed). Loopback
    /// only unless the cell file's `[live] bind` names the address; it only publishes.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = "")]
    live: Option<String>,
}

/// A campaign error with the flag that helps, and its exit status (a stop by Ctrl-C: 130).
fn hinted(e: CampaignError) -> anyhow::Error {
    let hint = match &e {
        CampaignError::Device { .. }
        | CampaignError::Centering { .. }
        | CampaignError::Stopped { .. } => {
            " (the same `trical measure` with --resume continues it)"
        }
        CampaignError::AlreadyRecorded { .. } => {
            " (--resume continues it; --out chooses another folder)"
        }
        CampaignError::NotACampaign { .. } | CampaignError::Mismatch { .. } => {
            " (--out chooses another folder for a new campaign)"
        }
        _ => "",
    };
    let message = format!("{e}{hint}");
    let code = crate::exit::code(&anyhow::Error::new(e));
    anyhow::Error::new(crate::exit::Coded { code, message })
}

/// Run `trical measure`.
pub fn run(a: &MeasureArgs, json: bool) -> anyhow::Result<()> {
    let cell = Cell::read(&a.cell)?;
    let plan = PlanFile::read(&a.plan)?;
    let model = trical_io::read_robot(&cell.robot.model)?;
    let artifact = trical_io::read_artifact(&cell.artifact.file)?;
    let live = a
        .live
        .as_deref()
        .map(|r| cell.live_address(Some(r)))
        .transpose()?;
    let placement = a
        .placement
        .as_deref()
        .map(|p| artifact.placement_index(p))
        .transpose()?;
    let cell_name = format!("{} ({})", a.cell.display(), cell.robot.driver);
    let inputs = CampaignInputs {
        cell: &cell_name,
        ..CampaignInputs::new(&plan, &model, &artifact)
    };
    let stop = Arc::new(AtomicBool::new(false));
    // One worker thread: the Ctrl-C watcher runs there even while the in-process
    // simulated cell keeps the campaign's thread busy without ever yielding.
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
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
        let mut told_live = false;
        let mut on_progress = |p: campaign::Progress| {
            if let (Some(addr), false) = (p.live, told_live) {
                told_live = true;
                log::info!(
                    "live view: ws://{addr} (Foxglove: Open connection → Foxglove WebSocket)"
                );
            }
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
            placement,
            payload_kg: a.payload,
            live,
        };
        let mut c = cell.connect(&opts).await?;
        anyhow::Ok(
            campaign::run(
                &mut c.robot,
                &mut c.probe,
                &inputs,
                &a.out,
                &c.settings,
                a.resume,
                stop.clone(),
                &mut on_progress,
            )
            .await
            .map_err(hinted)?,
        )
    });
    bar.finish_and_clear();
    let s = summary?;
    if let Some(h) = &s.lock_taken_over {
        log::warn!(
            "{}: took over the stale campaign lock of {h} (that run is gone)",
            a.out.display()
        );
    }
    print_summary(&s, plan.poses.len(), json)
}

/// The campaign's summary: one JSON line, or a sentence.
fn print_summary(s: &campaign::Summary, planned: usize, json: bool) -> anyhow::Result<()> {
    if json {
        crate::output::json_line(&serde_json::json!({
            "files": [s.csv.display().to_string(), s.mcap.display().to_string()],
            "measured": s.measured,
            "skipped": s.skipped,
            "elsewhere": s.elsewhere,
            "centering_moves": s.centering_moves,
            "planned": planned,
        }))
    } else {
        let elsewhere = match s.elsewhere {
            0 => String::new(),
            n => format!(
                "; {n} poses on other placements of the artifact or payloads wait: move it \
                 or change the disks, then --resume --placement NAME / --payload KG"
            ),
        };
        crate::output::text(&format!(
            "{} poses measured, {} already recorded, {} centring moves; {} and {}{elsewhere}",
            s.measured,
            s.skipped,
            s.centering_moves,
            s.csv.display(),
            s.mcap.display()
        ))
    }
}
