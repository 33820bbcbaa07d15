//! `trical ik`: every inverse-kinematics solution of a TCP pose.

use std::io::Write;

use serde::Serialize;
use trical_core::{Chain, Frame, Workspace};

use crate::RobotArg;

/// Arguments of `trical ik`.
#[derive(Debug, clap::Args)]
pub struct IkArgs {
    #[command(flatten)]
    robot: RobotArg,
    /// TCP pose in the world frame: `x,y,z,alpha,beta,gamma` (mm; ZYX degrees).
    #[arg(long, value_name = "X,Y,Z,A,B,C", allow_hyphen_values = true)]
    pose: String,
}

#[derive(Serialize)]
struct IkLine {
    q_deg: [f64; 6],
    shoulder: &'static str,
    elbow: &'static str,
    wrist: &'static str,
    /// Position error of FK(q) against the target, mm.
    error_mm: f64,
}

/// Run `trical ik`.
pub fn run(args: &IkArgs, json: bool) -> anyhow::Result<()> {
    let model = trical_io::read_robot(&args.robot.robot)?;
    let p = crate::parse_list::<6>("--pose", &args.pose)?;
    let target = Frame::from_xyz_zyx(
        [p[0], p[1], p[2]],
        [p[3].to_radians(), p[4].to_radians(), p[5].to_radians()],
    );
    let chain = Chain::new(&model);
    let sols = chain.ik(&target)?;
    let mut ws = Workspace::new();
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    if !json {
        writeln!(
            out,
            "{} solution(s); joints in degrees; error = |FK(q) - target| in mm",
            sols.len()
        )?;
    }
    for s in sols.iter() {
        let err = (chain.fk(&s.q, &mut ws).p - target.p).norm();
        let c = s.config.to_string();
        let mut flags = c.split('/');
        // A chain in no analytic family has no configuration flags: "n/a", not a guess.
        let flag = |v: Option<&str>, yes: &'static str, no: &'static str| {
            if !s.has_config {
                "n/a"
            } else if v == Some(yes) {
                yes
            } else {
                no
            }
        };
        let line = IkLine {
            q_deg: s.q.map(f64::to_degrees),
            shoulder: flag(flags.next(), "front", "back"),
            elbow: flag(flags.next(), "up", "down"),
            wrist: flag(flags.next(), "flip", "noflip"),
            error_mm: err,
        };
        // A non-finite result is an error, in text as in JSON.
        let doc = crate::output::finite_json(&line)?;
        if json {
            writeln!(out, "{doc}")?;
        } else {
            writeln!(
                out,
                "{:<18} {}   error {:.1e}",
                c,
                crate::fk::fmt6(&line.q_deg, 4),
                err
            )?;
        }
    }
    out.flush()?;
    Ok(())
}
