//! `trical simulate`: a true robot and measurements taken on it, for trying the method
//! without a cell and for tests. Seeded: the same seed gives the same files.

use std::path::PathBuf;

use serde_json::json;

use clap::Subcommand;
use trical_core::sim::{self, ErrorMagnitudes, Noise, PoseSpread};

/// What to simulate.
#[derive(Debug, Subcommand)]
pub enum SimulateCmd {
    /// Draw a true robot: the nominal model with uniform errors on its identified
    /// parameters (lengths ±0.5 mm, angles ±0.05°, β ±0.02°, base ±2 mm / ±0.3°,
    /// compliances ±0.03 °/N·m).
    Robot {
        /// Nominal robot model.
        #[arg(long, value_name = "FILE")]
        nominal: PathBuf,
        /// Random seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Where to write the true model.
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
    },
    /// TriCal ball measurements on a true robot: the TCP on each ball (IK on the truth),
    /// random probe orientations, encoder and indicator noise.
    Balls {
        /// The true robot model.
        #[arg(long, value_name = "FILE")]
        truth: PathBuf,
        /// Artifact TOML.
        #[arg(long, value_name = "FILE")]
        artifact: PathBuf,
        /// Poses per ball.
        #[arg(long, default_value_t = 20)]
        per_ball: usize,
        /// Random seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Largest residual reading |r|, mm (0: fully centred poses).
        #[arg(long, default_value_t = 0.0)]
        offset_mm: f64,
        /// Half-angle of the probe-direction cone around straight down, degrees.
        #[arg(long, default_value_t = 60.0)]
        cone_deg: f64,
        /// No noise at all.
        #[arg(long)]
        noise_free: bool,
        /// Where to write the measurements CSV.
        #[arg(long, value_name = "FILE.csv")]
        out: PathBuf,
    },
    /// Laser-tracker points at random joint sets of a true robot.
    Points {
        /// The true robot model.
        #[arg(long, value_name = "FILE")]
        truth: PathBuf,
        /// How many points.
        #[arg(long, default_value_t = 500)]
        n: usize,
        /// Random seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Joint-limit margin, degrees.
        #[arg(long, default_value_t = 10.0)]
        margin_deg: f64,
        /// No noise at all.
        #[arg(long)]
        noise_free: bool,
        /// Where to write the points CSV.
        #[arg(long, value_name = "FILE.csv")]
        out: PathBuf,
    },
}

fn noise(free: bool) -> Noise {
    if free { Noise::NONE } else { Noise::default() }
}

/// The result on stdout: the JSON summary or the text line.
fn report(json: bool, doc: serde_json::Value, text: String) -> anyhow::Result<()> {
    if json {
        crate::output::finite_json_line(&doc)
    } else {
        crate::output::text(&text)
    }
}

/// Run `trical simulate`.
pub fn run(cmd: &SimulateCmd, json: bool) -> anyhow::Result<()> {
    match cmd {
        SimulateCmd::Robot { nominal, seed, out } => {
            let m = trical_io::read_robot(nominal)?;
            let truth = sim::true_robot(
                &m,
                &m.identified_parameters(),
                &ErrorMagnitudes::default(),
                *seed,
            )?;
            let parameters = m.identified_parameters().len();
            let mut t = truth;
            t.name = format!("{} (simulated truth, seed {seed})", t.name);
            trical_io::write_atomic(out, t.to_toml_string().as_bytes())?;
            report(
                json,
                json!({"files": [out.display().to_string()], "name": t.name, "seed": seed, "parameters": parameters}),
                format!(
                    "true robot `{}` ({parameters} parameters perturbed) written to {}",
                    t.name,
                    out.display()
                ),
            )?;
        }
        SimulateCmd::Balls {
            truth,
            artifact,
            per_ball,
            seed,
            offset_mm,
            cone_deg,
            noise_free,
            out,
        } => {
            let t = trical_io::read_robot(truth)?;
            let a = trical_io::read_artifact(artifact)?;
            let spread = PoseSpread {
                cone_deg: *cone_deg,
                max_offset_mm: *offset_mm,
                ..PoseSpread::default()
            };
            let m = sim::ball_measurements(&t, &a, *per_ball, &spread, &noise(*noise_free), *seed)?;
            trical_io::measurements::write_ball_csv(out, &m)?;
            report(
                json,
                json!({"files": [out.display().to_string()], "n": m.len(), "balls": a.placed_balls().len(),
                       "per_ball": per_ball, "seed": seed}),
                format!("{} ball measurements written to {}", m.len(), out.display()),
            )?;
        }
        SimulateCmd::Points {
            truth,
            n,
            seed,
            margin_deg,
            noise_free,
            out,
        } => {
            let t = trical_io::read_robot(truth)?;
            let p = sim::tracker_points(&t, *n, *margin_deg, &noise(*noise_free), *seed)?;
            trical_io::measurements::write_point_csv(out, &p)?;
            report(
                json,
                json!({"files": [out.display().to_string()], "n": p.len(), "seed": seed}),
                format!("{} points written to {}", p.len(), out.display()),
            )?;
        }
    }
    Ok(())
}
