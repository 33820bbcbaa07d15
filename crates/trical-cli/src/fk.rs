//! `trical fk`: forward kinematics and holding torques of one or many joint sets.

use std::io::Write;
use std::path::PathBuf;

use anyhow::bail;
use serde::Serialize;
use trical_core::{Chain, Workspace};

use crate::RobotArg;

/// Arguments of `trical fk`.
#[derive(Debug, clap::Args)]
pub struct FkArgs {
    #[command(flatten)]
    robot: RobotArg,
    /// One joint set, degrees: `q1,q2,q3,q4,q5,q6`.
    #[arg(
        long,
        value_name = "Q1,..,Q6",
        allow_hyphen_values = true,
        conflicts_with = "joints"
    )]
    q: Option<String>,
    /// A CSV of joint sets (header with q1..q6, degrees): one output per row.
    #[arg(long, value_name = "FILE.csv")]
    joints: Option<PathBuf>,
}

#[derive(Serialize)]
struct FkLine {
    q_deg: [f64; 6],
    pose: [[f64; 4]; 4],
    torques_nm: [f64; 6],
}

/// Run `trical fk`.
pub fn run(args: &FkArgs, json: bool) -> anyhow::Result<()> {
    let model = trical_io::read_robot(&args.robot.robot)?;
    let sets = match (&args.q, &args.joints) {
        (Some(q), None) => vec![crate::parse_list::<6>("--q", q)?],
        (None, Some(path)) => crate::joints_csv::read(path)?,
        _ => bail!("give one joint set with --q or a CSV of them with --joints"),
    };
    let chain = Chain::new(&model);
    let mut ws = Workspace::new();
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    for q_deg in sets {
        let q = q_deg.map(f64::to_radians);
        let tcp = chain.fk(&q, &mut ws);
        let line = FkLine {
            q_deg,
            pose: tcp.to_rows(),
            torques_nm: ws.tau,
        };
        // A non-finite result is an error, in text as in JSON.
        let doc = crate::output::finite_json(&line)?;
        if json {
            writeln!(out, "{doc}")?;
        } else {
            let zyx = tcp.zyx().map(f64::to_degrees);
            writeln!(out, "q_deg     {}", fmt6(&line.q_deg, 4))?;
            writeln!(
                out,
                "tcp_mm    x {:.6}  y {:.6}  z {:.6}   zyx_deg {:.6} {:.6} {:.6}",
                tcp.p[0], tcp.p[1], tcp.p[2], zyx[0], zyx[1], zyx[2]
            )?;
            writeln!(out, "torque_Nm {}", fmt6(&line.torques_nm, 4))?;
            for row in &line.pose {
                writeln!(
                    out,
                    "  [{:>12.6} {:>12.6} {:>12.6} {:>12.6}]",
                    row[0], row[1], row[2], row[3]
                )?;
            }
        }
    }
    out.flush()?;
    Ok(())
}

pub(crate) fn fmt6(v: &[f64; 6], digits: usize) -> String {
    v.iter()
        .map(|x| format!("{x:>10.digits$}"))
        .collect::<Vec<_>>()
        .join(" ")
}
