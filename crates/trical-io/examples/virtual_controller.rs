//! A virtual KUKA controller (KUKAVARPROXY on 127.0.0.1) for trying `trical` and other
//! KUKAVARPROXY clients without a robot.
//!
//! ```text
//! cargo run --release -p trical-io --example virtual_controller -- <robot.toml>
//!     [--port N (0: ephemeral, default 7000)] [--time-scale F (default 1)]
//!     [--seconds S (default 60)]
//! ```
//!
//! Prints `listening on 127.0.0.1:PORT`, then serves until stdin closes or the time is up
//! (so a test harness that dies never leaves it running).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use trical_io::kvp::virtual_controller::{VcOptions, VirtualController};

struct Args {
    robot: PathBuf,
    port: u16,
    time_scale: f64,
    seconds: f64,
}

fn parse_args() -> Result<Args, String> {
    let mut it = std::env::args().skip(1);
    let mut robot = None;
    let mut port = 7000u16;
    let mut time_scale = 1.0f64;
    let mut seconds = 60.0f64;
    let value = |it: &mut std::iter::Skip<std::env::Args>, flag: &str| {
        it.next().ok_or_else(|| format!("{flag} needs a value"))
    };
    while let Some(a) = it.next() {
        match a.as_str() {
            "--port" => {
                port = value(&mut it, "--port")?
                    .parse()
                    .map_err(|e| format!("--port: {e}"))?
            }
            "--time-scale" => {
                time_scale = value(&mut it, "--time-scale")?
                    .parse()
                    .map_err(|e| format!("--time-scale: {e}"))?
            }
            "--seconds" => {
                seconds = value(&mut it, "--seconds")?
                    .parse()
                    .map_err(|e| format!("--seconds: {e}"))?
            }
            _ if robot.is_none() => robot = Some(PathBuf::from(a)),
            other => return Err(format!("unexpected argument `{other}`")),
        }
    }
    if !(time_scale.is_finite() && time_scale > 0.0) {
        return Err("--time-scale must be positive".into());
    }
    if !(seconds.is_finite() && seconds > 0.0) {
        return Err("--seconds must be positive".into());
    }
    Ok(Args {
        robot: robot.ok_or(
            "usage: virtual_controller <robot.toml> [--port N] [--time-scale F] [--seconds S]",
        )?,
        port,
        time_scale,
        seconds,
    })
}

#[tokio::main]
async fn main() -> ExitCode {
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    let truth = match trical_io::read_robot(&args.robot) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::FAILURE;
        }
    };
    let opts = VcOptions {
        port: args.port,
        time_scale: args.time_scale,
        ..VcOptions::default()
    };
    let vc = match VirtualController::start(truth, opts).await {
        Ok(vc) => vc,
        Err(e) => {
            eprintln!("cannot listen on 127.0.0.1:{}: {e}", args.port);
            return ExitCode::FAILURE;
        }
    };
    println!("listening on {}", vc.addr());
    // Blocking stdin on its own thread (tokio's io-std is not enabled in this crate).
    let (tx, rx) = tokio::sync::oneshot::channel::<()>();
    std::thread::spawn(move || {
        let _ = std::io::copy(&mut std::io::stdin().lock(), &mut std::io::sink());
        let _ = tx.send(());
    });
    tokio::select! {
        _ = rx => {}
        _ = tokio::time::sleep(Duration::from_secs_f64(args.seconds)) => {}
    }
    vc.shutdown().await;
    ExitCode::SUCCESS
}
