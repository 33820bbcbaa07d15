//! Joint-set CSV files (`q1..q6` columns, degrees): the input of `trical fk --joints`.

use std::path::Path;

use anyhow::{Context, bail};

/// Read joint sets (degrees) from a CSV with a header naming `q1`..`q6` (other columns are
/// ignored). Errors give the file and line.
pub fn read(path: &Path) -> anyhow::Result<Vec<[f64; 6]>> {
    let text = trical_io::files::read_text(path)?;
    parse(&text).with_context(|| format!("{}", path.display()))
}

fn parse(text: &str) -> anyhow::Result<Vec<[f64; 6]>> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let Some((_, header)) = lines.next() else {
        bail!("empty file: expected a header with q1..q6");
    };
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let mut cols = [0usize; 6];
    for (k, col) in cols.iter_mut().enumerate() {
        let want = format!("q{}", k + 1);
        *col = names
            .iter()
            .position(|n| *n == want)
            .with_context(|| format!("line 1: header has no column `{want}`"))?;
    }
    let mut out = Vec::new();
    for (i, line) in lines {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let mut q = [0.0; 6];
        for k in 0..6 {
            let f = fields
                .get(cols[k])
                .with_context(|| format!("line {}: missing column q{}", i + 1, k + 1))?;
            let v: f64 = f
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite())
                .with_context(|| {
                    format!("line {}: q{} `{f}` is not a finite number", i + 1, k + 1)
                })?;
            q[k] = v;
        }
        out.push(q);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::parse;

    #[test]
    fn reads_columns_by_name() {
        let q = parse("ball,q1,q2,q3,q4,q5,q6\n1,1,2,3,4,5,6\n# note\n2,0,0,0,0,0,0.5\n").unwrap();
        assert_eq!(
            q,
            vec![
                [1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
                [0.0, 0.0, 0.0, 0.0, 0.0, 0.5]
            ]
        );
    }

    #[test]
    fn bad_rows_name_their_line() {
        let e = parse("q1,q2,q3,q4,q5,q6\n1,2,3,4,5,6\n1,2,x,4,5,6\n").unwrap_err();
        assert!(format!("{e:#}").contains("line 3: q3 `x`"), "{e:#}");
        let e = parse("q1,q2,q3,q4,q5,q6\n1,2,3\n").unwrap_err();
        assert!(
            format!("{e:#}").contains("line 2: missing column q4"),
            "{e:#}"
        );
        let e = parse("q1,q2,q3,q4,q5,q6\n1,2,3,4,5,NaN\n").unwrap_err();
        assert!(format!("{e:#}").contains("line 2: q6"), "{e:#}");
        let e = parse("a,b\n").unwrap_err();
        assert!(format!("{e:#}").contains("no column `q1`"), "{e:#}");
    }
}
