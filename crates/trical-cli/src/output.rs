//! Results on stdout: one JSON document per line with `--json`, text otherwise. Logs and
//! progress never come here (see `logging`).

use std::io::Write;

use serde::Serialize;

/// `v` as a JSON value, refused if any number in it is not finite: serde_json writes NaN
/// and ±∞ as `null`, and a result with `null` where a number belongs must not leave with
/// exit 0. The error names the first such place (`pose[0][3]`). For documents whose
/// shape has no optional fields.
pub fn finite_json(v: &impl Serialize) -> anyhow::Result<serde_json::Value> {
    let value = serde_json::to_value(v)?;
    if let Some(at) = first_null(&value, String::new()) {
        anyhow::bail!(
            "a result is not a finite number at `{at}` (an intermediate computation overflowed); nothing was printed"
        );
    }
    Ok(value)
}

/// The path of the first `null` in `v`, if any.
fn first_null(v: &serde_json::Value, at: String) -> Option<String> {
    use serde_json::Value;
    match v {
        Value::Null => Some(if at.is_empty() {
            "(document)".into()
        } else {
            at
        }),
        Value::Array(a) => a
            .iter()
            .enumerate()
            .find_map(|(k, x)| first_null(x, format!("{at}[{k}]"))),
        Value::Object(o) => o.iter().find_map(|(k, x)| {
            let p = if at.is_empty() {
                k.clone()
            } else {
                format!("{at}.{k}")
            };
            first_null(x, p)
        }),
        _ => None,
    }
}

/// Print `v` as one line of JSON on stdout, refused (nothing printed) if a number in it
/// is not finite (see [`finite_json`]).
pub fn finite_json_line(v: &impl Serialize) -> anyhow::Result<()> {
    json_line(&finite_json(v)?)
}

/// Print `v` as one line of JSON on stdout.
pub fn json_line(v: &impl Serialize) -> anyhow::Result<()> {
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    serde_json::to_writer(&mut out, v)?;
    writeln!(out)?;
    out.flush()?;
    Ok(())
}

/// Print `text` (one or more lines) on stdout.
pub fn text(text: &str) -> anyhow::Result<()> {
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    out.write_all(text.as_bytes())?;
    if !text.ends_with('\n') {
        writeln!(out)?;
    }
    out.flush()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::finite_json;

    #[test]
    fn non_finite_numbers_are_refused_naming_where() {
        let ok = serde_json::json!({"pose": [[1.0, 2.0]], "n": 3});
        assert_eq!(finite_json(&ok).unwrap(), ok);
        #[derive(serde::Serialize)]
        struct Line {
            pose: [[f64; 2]; 2],
        }
        let e = finite_json(&Line {
            pose: [[1.0, 2.0], [3.0, f64::NAN]],
        })
        .unwrap_err()
        .to_string();
        assert!(e.contains("`pose[1][1]`"), "{e}");
        let e = finite_json(&serde_json::json!({"a": {"b": f64::INFINITY}}))
            .unwrap_err()
            .to_string();
        assert!(e.contains("`a.b`"), "{e}");
    }
}
