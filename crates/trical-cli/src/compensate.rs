//! `trical compensate`: desired targets → fake targets for the unmodified controller
//! (IK of the calibrated model, FK of the nominal one).
//!
//! Inputs: a CSV of world poses (`x,y,z,alpha,beta,gamma`, mm and ZYX degrees, optional
//! reference joints `q1..q6` in degrees) or a KRL `.src`/`.dat` whose E6POS/POS/E6AXIS/AXIS
//! literals are rewritten in place (see `trical_io::krl_file`; poses relative to the
//! nominal model's base F0, i.e. `$BASE` = F0 and `$TOOL` = the model's tool).
//!
//! Targets that cannot be compensated — outside the joint limits (a joint target, the
//! reference joints of a pose) or unreachable by the calibrated robot — are never moved
//! into a legal motion: each is reported with its line, the exit status is 2 (1 if a
//! literal is malformed), and nothing is written unless `--skip-unreachable` is given
//! (then the CSV omits those rows and the KRL file keeps those literals unchanged).

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use serde::Serialize;
use trical_core::Chain;
use trical_core::compensate::{PoseFrame, fake_pose_deg};
use trical_io::krl_file::{self, LiteralError};

use crate::exit;

/// Arguments of `trical compensate`.
#[derive(Debug, clap::Args)]
#[command(group(clap::ArgGroup::new("input").required(true).args(["targets", "krl"])))]
pub struct CompensateArgs {
    /// The nominal model: what the controller runs.
    #[arg(long, value_name = "FILE")]
    nominal: PathBuf,
    /// The calibrated model: the real robot.
    #[arg(long, value_name = "FILE")]
    calibrated: PathBuf,
    /// Desired world poses: CSV `x,y,z,alpha,beta,gamma[,q1..q6]` (mm, ZYX degrees).
    #[arg(long, value_name = "FILE")]
    targets: Option<PathBuf>,
    /// A KRL program (.src/.dat) whose motion-target literals are compensated.
    #[arg(long, value_name = "FILE")]
    krl: Option<PathBuf>,
    /// Where the compensated CSV or KRL file goes.
    #[arg(long, value_name = "FILE")]
    out: PathBuf,
    /// Write the output even if some targets cannot be compensated (still exit status 2).
    #[arg(long)]
    skip_unreachable: bool,
}

#[derive(Serialize)]
struct Line {
    line: usize,
    name: String,
    kind: &'static str,
    desired: Option<[f64; 6]>,
    fake: Option<[f64; 6]>,
    q_deg: Option<[f64; 6]>,
    error: Option<String>,
    /// The target is malformed (input error, exit 1) rather than refused (exit 2).
    #[serde(skip)]
    malformed: bool,
}

/// Run `trical compensate`.
pub fn run(args: &CompensateArgs, json: bool) -> anyhow::Result<()> {
    let nominal = Chain::new(&trical_io::read_robot(&args.nominal)?);
    let calibrated = Chain::new(&trical_io::read_robot(&args.calibrated)?);
    let (lines, bytes) = match (&args.targets, &args.krl) {
        (Some(t), _) => csv(t, &calibrated, &nominal)?,
        (None, Some(k)) => krl(k, &calibrated, &nominal)?,
        (None, None) => bail!("give --targets or --krl"),
    };
    let failed = lines.iter().filter(|l| l.error.is_some()).count();
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    if !json {
        writeln!(
            out,
            "{} target(s), {} compensated, {} not compensated{}",
            lines.len(),
            lines.len() - failed,
            failed,
            if args.krl.is_some() {
                "; KRL poses relative to the nominal base F0 ($BASE = F0, $TOOL = model tool)"
            } else {
                "; poses in the world frame"
            }
        )?;
    }
    for l in &lines {
        if json {
            serde_json::to_writer(&mut out, l)?;
            writeln!(out)?;
        } else if let Some(e) = &l.error {
            writeln!(
                out,
                "line {} {} ({}): NOT compensated: {e}",
                l.line, l.name, l.kind
            )?;
        } else if let (Some(d), Some(f)) = (l.desired, l.fake) {
            writeln!(
                out,
                "line {} {} ({}): {} -> {}",
                l.line,
                l.name,
                l.kind,
                crate::fk::fmt6(&d, 4),
                crate::fk::fmt6(&f, 4)
            )?;
        }
    }
    out.flush()?;
    if failed == 0 || args.skip_unreachable {
        trical_io::write_atomic(&args.out, &bytes)?;
    }
    if failed > 0 {
        return Err(not_compensated(&lines, args).into());
    }
    Ok(())
}

/// The error of a run with targets left uncompensated: which (line and name), whether
/// the output was written, exit 2 (1 if any target is malformed input).
fn not_compensated(lines: &[Line], args: &CompensateArgs) -> exit::Coded {
    let bad: Vec<&Line> = lines.iter().filter(|l| l.error.is_some()).collect();
    let which: Vec<String> = bad
        .iter()
        .map(|l| format!("line {} {}", l.line, l.name))
        .collect();
    let written = if args.skip_unreachable {
        format!("{} written without them", args.out.display())
    } else {
        format!(
            "nothing written to {} (use --skip-unreachable to write the others)",
            args.out.display()
        )
    };
    let first = bad
        .first()
        .and_then(|l| l.error.as_deref())
        .map(|e| format!("; first: {e}"))
        .unwrap_or_default();
    exit::Coded {
        code: if bad.iter().any(|l| l.malformed) {
            exit::INPUT
        } else {
            exit::BOUND
        },
        message: format!(
            "{} target(s) cannot be compensated ({}){first}; {written}",
            bad.len(),
            which.join(", ")
        ),
    }
}

fn krl(path: &Path, calibrated: &Chain, nominal: &Chain) -> anyhow::Result<(Vec<Line>, Vec<u8>)> {
    let bytes = std::fs::read(path).map_err(|cause| trical_io::IoError::Read {
        path: path.to_path_buf(),
        cause,
    })?;
    // KRL files are often Latin-1 (umlauts in comments): decode byte for byte then, and
    // encode the same way, so that every byte outside the literals is kept.
    let (text, latin1) = match String::from_utf8(bytes) {
        Ok(t) => (t, false),
        Err(e) => (
            e.into_bytes().iter().map(|&b| char::from(b)).collect(),
            true,
        ),
    };
    let (new_text, reports) = krl_file::compensate_text(&text, calibrated, nominal);
    let new_bytes = if latin1 {
        // Only ASCII is inserted, so every char is below 256.
        new_text
            .chars()
            .map(|c| u8::try_from(c).unwrap_or(b'?'))
            .collect()
    } else {
        new_text.into_bytes()
    };
    let lines = reports
        .into_iter()
        .map(|r| Line {
            line: r.line,
            name: r.name,
            kind: r.kind.name(),
            desired: r.old,
            fake: r.new,
            q_deg: None,
            malformed: matches!(r.error, Some(LiteralError::Malformed(_))),
            error: r.error.map(|e| e.to_string()),
        })
        .collect();
    Ok((lines, new_bytes))
}

/// A CSV row: 1-based line, pose (mm, degrees), optional reference joints (degrees).
type Row = (usize, [f64; 6], Option<[f64; 6]>);

fn parse_csv(text: &str) -> anyhow::Result<Vec<Row>> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let Some((hl, header)) = lines.next() else {
        bail!("empty file: expected a header x,y,z,alpha,beta,gamma");
    };
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let col = |n: &str| names.iter().position(|h| *h == n);
    let mut pose_cols = [0usize; 6];
    for (c, n) in pose_cols
        .iter_mut()
        .zip(["x", "y", "z", "alpha", "beta", "gamma"])
    {
        *c = col(n).with_context(|| format!("line {}: header has no column `{n}`", hl + 1))?;
    }
    let q_cols: Vec<Option<usize>> = (1..=6).map(|k| col(&format!("q{k}"))).collect();
    let q_cols: Option<Vec<usize>> = match q_cols.iter().filter(|c| c.is_some()).count() {
        0 => None,
        6 => Some(q_cols.into_iter().flatten().collect()),
        _ => bail!("line {}: give all of q1..q6 or none", hl + 1),
    };
    let mut out = Vec::new();
    for (i, line) in lines {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let get = |c: usize, n: &str| -> anyhow::Result<f64> {
            let f = fields
                .get(c)
                .with_context(|| format!("line {}: missing column {n}", i + 1))?;
            f.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .with_context(|| format!("line {}: {n} `{f}` is not a finite number", i + 1))
        };
        let mut pose = [0.0; 6];
        for (k, n) in ["x", "y", "z", "alpha", "beta", "gamma"].iter().enumerate() {
            pose[k] = get(pose_cols[k], n)?;
        }
        let q = match &q_cols {
            Some(cols) => {
                let mut q = [0.0; 6];
                for k in 0..6 {
                    q[k] = get(cols[k], &format!("q{}", k + 1))?;
                }
                Some(q)
            }
            None => None,
        };
        out.push((i + 1, pose, q));
    }
    Ok(out)
}

fn csv(path: &Path, calibrated: &Chain, nominal: &Chain) -> anyhow::Result<(Vec<Line>, Vec<u8>)> {
    let text = trical_io::files::read_text(path)?;
    let rows = parse_csv(&text).with_context(|| format!("{}", path.display()))?;
    let mut lines = Vec::with_capacity(rows.len());
    let mut csv = String::from("x,y,z,alpha,beta,gamma,q1,q2,q3,q4,q5,q6\n");
    for (line, p, q) in rows {
        let mut l = Line {
            line,
            name: format!("row {line}"),
            kind: "pose",
            desired: Some(p),
            fake: None,
            q_deg: None,
            error: None,
            malformed: false,
        };
        match fake_pose_deg(calibrated, nominal, &p, PoseFrame::World, q.as_ref()) {
            Ok(fp) => {
                let cells: Vec<String> = fp
                    .pose
                    .iter()
                    .chain(&fp.q_deg)
                    .map(|v| format!("{v:.9}"))
                    .collect();
                csv.push_str(&cells.join(","));
                csv.push('\n');
                l.fake = Some(fp.pose);
                l.q_deg = Some(fp.q_deg);
            }
            Err(e) => l.error = Some(e.to_string()),
        }
        lines.push(l);
    }
    Ok((lines, csv.into_bytes()))
}
