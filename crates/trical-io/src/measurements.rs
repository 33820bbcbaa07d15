//! Measurement CSV files (`docs/formats.md`): TriCal ball measurements
//! (`ball,q1..q6,rx,ry,rz[,payload_kg]`) and 3-D point measurements (`q1..q6,x,y,z`).
//!
//! Columns are found by their header names, so extra columns (timestamps, notes) are
//! allowed; `#` starts a comment line. Joint values are degrees in the file and radians
//! in the returned structs. A bad row is an error naming the file and the line.

use std::fmt::Write as _;
use std::path::Path;

use trical_core::{BallMeasurement, PointMeasurement};

use crate::files::{IoError, read_text, write_atomic};

/// A parsed table: header names and (line number, fields) rows.
struct Table<'a> {
    header_line: usize,
    header: Vec<&'a str>,
    rows: Vec<(usize, Vec<&'a str>)>,
}

fn table(text: &str) -> Result<Table<'_>, (usize, String)> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let Some((header_line, header)) = lines.next() else {
        return Err((1, "empty file: a header line is required".into()));
    };
    Ok(Table {
        header_line,
        header: header.split(',').map(str::trim).collect(),
        rows: lines
            .map(|(n, l)| (n, l.split(',').map(str::trim).collect()))
            .collect(),
    })
}

impl Table<'_> {
    fn col(&self, name: &str) -> Result<usize, (usize, String)> {
        self.header.iter().position(|h| *h == name).ok_or_else(|| {
            (
                self.header_line,
                format!(
                    "header has no column `{name}` (found: {})",
                    self.header.join(",")
                ),
            )
        })
    }
}

fn number(fields: &[&str], col: usize, name: &str, line: usize) -> Result<f64, (usize, String)> {
    let f = fields
        .get(col)
        .ok_or_else(|| (line, format!("missing column `{name}`")))?;
    let v: f64 = f
        .parse()
        .map_err(|_| (line, format!("`{name}` = `{f}` is not a number")))?;
    if !v.is_finite() {
        return Err((line, format!("`{name}` = `{f}` is not finite")));
    }
    Ok(v)
}

fn joints(t: &Table<'_>, fields: &[&str], line: usize) -> Result<[f64; 6], (usize, String)> {
    let mut q = [0.0; 6];
    for (k, v) in q.iter_mut().enumerate() {
        let name = format!("q{}", k + 1);
        *v = number(fields, t.col(&name)?, &name, line)?.to_radians();
    }
    Ok(q)
}

fn csv_err(path: &Path) -> impl Fn((usize, String)) -> IoError + '_ {
    move |(line, message)| IoError::Csv {
        path: path.to_path_buf(),
        line,
        message,
    }
}

/// Parse ball measurements from CSV text; errors carry the line number.
pub fn parse_ball_csv(text: &str) -> Result<Vec<BallMeasurement>, (usize, String)> {
    let t = table(text)?;
    let ball = t.col("ball")?;
    let (rx, ry, rz) = (t.col("rx")?, t.col("ry")?, t.col("rz")?);
    let payload = t.col("payload_kg").ok();
    t.rows
        .iter()
        .map(|(line, f)| {
            let id = f.get(ball).copied().unwrap_or("");
            let id: u32 = id.parse().map_err(|_| {
                (
                    *line,
                    format!("`ball` = `{id}` is not a ball id (a whole number)"),
                )
            })?;
            let payload_kg = match payload {
                Some(c) if f.get(c).is_some_and(|s| !s.is_empty()) => {
                    let m = number(f, c, "payload_kg", *line)?;
                    if m < 0.0 {
                        return Err((*line, format!("`payload_kg` = {m} is negative")));
                    }
                    Some(m)
                }
                _ => None,
            };
            Ok(BallMeasurement {
                ball: id,
                q: joints(&t, f, *line)?,
                r: [
                    number(f, rx, "rx", *line)?,
                    number(f, ry, "ry", *line)?,
                    number(f, rz, "rz", *line)?,
                ],
                payload_kg,
            })
        })
        .collect()
}

/// Parse point measurements from CSV text; errors carry the line number.
pub fn parse_point_csv(text: &str) -> Result<Vec<PointMeasurement>, (usize, String)> {
    let t = table(text)?;
    let (x, y, z) = (t.col("x")?, t.col("y")?, t.col("z")?);
    t.rows
        .iter()
        .map(|(line, f)| {
            Ok(PointMeasurement {
                q: joints(&t, f, *line)?,
                xyz: [
                    number(f, x, "x", *line)?,
                    number(f, y, "y", *line)?,
                    number(f, z, "z", *line)?,
                ],
            })
        })
        .collect()
}

/// Read a ball measurement CSV.
pub fn read_ball_csv(path: &Path) -> Result<Vec<BallMeasurement>, IoError> {
    parse_ball_csv(&read_text(path)?).map_err(csv_err(path))
}

/// Read a point measurement CSV.
pub fn read_point_csv(path: &Path) -> Result<Vec<PointMeasurement>, IoError> {
    parse_point_csv(&read_text(path)?).map_err(csv_err(path))
}

/// A nest (a tracker target holder) measured in the world frame and in the tracker's
/// frame, mm: three or more register tracker data onto the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nest {
    /// Position in the world (artifact) frame.
    pub world: [f64; 3],
    /// Position in the tracker's frame.
    pub tracker: [f64; 3],
}

/// The columns of a nests CSV.
pub const NEST_COLUMNS: [&str; 6] = [
    "x_world",
    "y_world",
    "z_world",
    "x_tracker",
    "y_tracker",
    "z_tracker",
];

/// Parse a nests CSV (columns by name, `#` comments); errors carry the line number.
pub fn parse_nest_csv(text: &str) -> Result<Vec<Nest>, (usize, String)> {
    let t = table(text)?;
    let cols = NEST_COLUMNS.map(|name| t.col(name));
    let mut idx = [0usize; 6];
    for (k, c) in cols.into_iter().enumerate() {
        idx[k] = c?;
    }
    t.rows
        .iter()
        .map(|(line, f)| {
            let mut v = [0.0; 6];
            for k in 0..6 {
                v[k] = number(f, idx[k], NEST_COLUMNS[k], *line)?;
            }
            Ok(Nest {
                world: [v[0], v[1], v[2]],
                tracker: [v[3], v[4], v[5]],
            })
        })
        .collect()
}

/// Read a nests CSV.
pub fn read_nest_csv(path: &Path) -> Result<Vec<Nest>, IoError> {
    parse_nest_csv(&read_text(path)?).map_err(csv_err(path))
}

/// The header of a ball measurement CSV.
pub const BALL_HEADER: &str = "ball,q1,q2,q3,q4,q5,q6,rx,ry,rz,payload_kg";

/// One ball measurement as a CSV line (no newline), joints in degrees, shortest
/// round-trip decimal representation.
pub fn ball_row(m: &BallMeasurement) -> String {
    let mut s = format!("{}", m.ball);
    for q in m.q {
        let _ = write!(s, ",{}", q.to_degrees());
    }
    for r in m.r {
        let _ = write!(s, ",{r}");
    }
    match m.payload_kg {
        Some(p) => {
            let _ = write!(s, ",{p}");
        }
        None => s.push(','),
    }
    s
}

/// Ball measurements as CSV text.
pub fn ball_csv(meas: &[BallMeasurement]) -> String {
    let mut s = String::from(BALL_HEADER);
    s.push('\n');
    for m in meas {
        s.push_str(&ball_row(m));
        s.push('\n');
    }
    s
}

/// Point measurements as CSV text.
pub fn point_csv(meas: &[PointMeasurement]) -> String {
    let mut s = String::from("q1,q2,q3,q4,q5,q6,x,y,z\n");
    for m in meas {
        let cols: Vec<String> =
            m.q.iter()
                .map(|q| q.to_degrees().to_string())
                .chain(m.xyz.iter().map(|v| v.to_string()))
                .collect();
        s.push_str(&cols.join(","));
        s.push('\n');
    }
    s
}

/// Write ball measurements (whole file, atomically).
pub fn write_ball_csv(path: &Path, meas: &[BallMeasurement]) -> Result<(), IoError> {
    write_atomic(path, ball_csv(meas).as_bytes())
}

/// Write point measurements (whole file, atomically).
pub fn write_point_csv(path: &Path, meas: &[PointMeasurement]) -> Result<(), IoError> {
    write_atomic(path, point_csv(meas).as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ball_rows_round_trip() {
        let m = vec![
            BallMeasurement {
                ball: 3,
                q: [0.1, -1.2, 1.3, 0.4, 0.5, -0.6],
                r: [0.0012, -0.0008, 0.0021],
                payload_kg: Some(6.0),
            },
            BallMeasurement {
                ball: 1,
                q: [0.0; 6],
                r: [0.0; 3],
                payload_kg: None,
            },
        ];
        let back = parse_ball_csv(&ball_csv(&m)).unwrap();
        for (a, b) in m.iter().zip(&back) {
            assert_eq!(a.ball, b.ball);
            assert_eq!(a.r, b.r);
            assert_eq!(a.payload_kg, b.payload_kg);
            for k in 0..6 {
                assert!((a.q[k] - b.q[k]).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn bad_rows_name_their_line() {
        let head = "ball,q1,q2,q3,q4,q5,q6,rx,ry,rz\n";
        let e = parse_ball_csv(&format!(
            "{head}1,0,0,0,0,0,0,0,0,0\n# note\n2,0,0,NaN,0,0,0,0,0,0\n"
        ))
        .unwrap_err();
        assert_eq!(e.0, 4);
        assert!(e.1.contains("q3") && e.1.contains("finite"), "{}", e.1);
        let e = parse_ball_csv(&format!("{head}x,0,0,0,0,0,0,0,0,0\n")).unwrap_err();
        assert_eq!(e.0, 2);
        assert!(e.1.contains("ball"), "{}", e.1);
        let e = parse_ball_csv(&format!("{head}1,0,0,0\n")).unwrap_err();
        assert!(e.1.contains("missing column `q4`"), "{}", e.1);
        let e = parse_ball_csv("q1,q2\n").unwrap_err();
        assert!(e.1.contains("`ball`"), "{}", e.1);
        // The header's own line, after comments.
        let e = parse_ball_csv("# a comment\n\nball,q1\n").unwrap_err();
        assert_eq!(e.0, 3, "{}", e.1);
        let e = parse_point_csv("q1,q2,q3,q4,q5,q6,x,y,z\n0,0,0,0,0,0,1,2,abc\n").unwrap_err();
        assert_eq!(e.0, 2);
        assert!(e.1.contains("`z`"), "{}", e.1);
    }

    #[test]
    fn nests_csv_parses_and_refuses_bad_rows() {
        let text = "# nests\nx_world,y_world,z_world,x_tracker,y_tracker,z_tracker\n\
                    1,2,3,4,5,6\n\n7,8,9,10,11,12\n";
        let n = parse_nest_csv(text).unwrap();
        assert_eq!(n.len(), 2);
        assert_eq!(n[1].world, [7.0, 8.0, 9.0]);
        assert_eq!(n[1].tracker, [10.0, 11.0, 12.0]);
        let e = parse_nest_csv("x_world,y_world\n").unwrap_err();
        assert!(e.1.contains("z_world"), "{e:?}");
        let head = "x_world,y_world,z_world,x_tracker,y_tracker,z_tracker\n";
        let e = parse_nest_csv(&format!("{head}1,2,3,4,5,x\n")).unwrap_err();
        assert_eq!(e.0, 2);
        let e = parse_nest_csv(&format!("{head}1,2,3\n")).unwrap_err();
        assert!(e.1.contains("x_tracker"), "{e:?}");
        let e = parse_nest_csv(&format!("{head}1,2,3,4,5,inf\n")).unwrap_err();
        assert!(e.1.contains("not finite"), "{e:?}");
        assert!(parse_nest_csv("").is_err());
    }

    #[test]
    fn file_errors_carry_path_and_line() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("m.csv");
        std::fs::write(
            &p,
            "ball,q1,q2,q3,q4,q5,q6,rx,ry,rz\n1,0,0,0,0,0,nan,0,0,0\n",
        )
        .unwrap();
        let e = read_ball_csv(&p).unwrap_err().to_string();
        assert!(
            e.contains("m.csv") && e.contains("line 2") && e.contains("q6"),
            "{e}"
        );
    }
}
