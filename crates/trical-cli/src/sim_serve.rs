//! `trical sim serve`: run the simulated cell on real protocols — a virtual KUKA
//! controller (KUKAVARPROXY on 127.0.0.1) and three virtual Sylvac indicators on
//! pseudo-terminals — until Ctrl-C, so `trical measure` (or any other client) can be
//! pointed at it.

use std::path::PathBuf;

use clap::Subcommand;

/// `trical sim …`.
#[derive(Debug, Subcommand)]
pub enum SimCmd {
    /// Serve a simulated cell (controller on 127.0.0.1, indicators on ptys) until Ctrl-C.
    Serve(ServeArgs),
}

/// Arguments of `trical sim serve`.
#[derive(Debug, clap::Args)]
pub struct ServeArgs {
    /// The true robot model TOML (what the simulated arm really is).
    #[arg(long, value_name = "FILE")]
    robot: PathBuf,
    /// Artifact TOML (the balls the probe touches).
    #[arg(long, value_name = "FILE")]
    artifact: PathBuf,
    /// Controller port on 127.0.0.1 (0: any free port).
    #[arg(long, default_value_t = 7000)]
    port: u16,
    /// Seed of the motion and reading noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

/// Run `trical sim …`.
pub fn run(c: &SimCmd, json: bool) -> anyhow::Result<()> {
    match c {
        SimCmd::Serve(a) => serve(a, json),
    }
}

#[cfg(unix)]
fn serve(a: &ServeArgs, json: bool) -> anyhow::Result<()> {
    use trical_io::simulated_cell::{CellOptions, SimulatedCell};
    let truth = trical_io::read_robot(&a.robot)?;
    let artifact = trical_io::read_artifact(&a.artifact)?;
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()?;
    rt.block_on(async {
        let opts = CellOptions {
            port: a.port,
            seed: a.seed,
            ..CellOptions::default()
        };
        let cell = SimulatedCell::start(truth, &artifact, opts)
            .await
            .map_err(|e| anyhow::Error::new(e).context("simulated cell"))?;
        // The result is where the cell listens: printed (and flushed) before serving, so a
        // script can read it and connect.
        if json {
            crate::output::json_line(&serde_json::json!({
                "controller": cell.addr().to_string(),
                "indicators": cell.pty_paths(),
            }))?;
        } else {
            let mut text = format!("controller: {}\n", cell.addr());
            for (k, p) in cell.pty_paths().iter().enumerate() {
                text.push_str(&format!("indicator {}: {p}\n", k + 1));
            }
            crate::output::text(&text)?;
        }
        log::info!("serving; Ctrl-C to stop");
        tokio::signal::ctrl_c().await?;
        drop(cell);
        log::info!("stopped");
        anyhow::Ok(())
    })
}

#[cfg(not(unix))]
fn serve(a: &ServeArgs, _json: bool) -> anyhow::Result<()> {
    // Read the inputs anyway so their errors are reported first.
    trical_io::read_robot(&a.robot)?;
    trical_io::read_artifact(&a.artifact)?;
    let _ = (a.port, a.seed);
    anyhow::bail!(
        "trical sim serve: the simulated indicators need unix pseudo-terminals, which this \
         platform does not have; `trical demo` and `trical measure` with driver = \"sim\" \
         run the in-process simulated cell instead"
    )
}
