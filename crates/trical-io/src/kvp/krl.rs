//! KRL literals as KUKAVARPROXY carries them: `{E6AXIS: A1 0.0, A2 -90.0, …}`,
//! `{FRAME: X 1.0, Y 0.0, Z -0.5, A 0.0, B 0.0, C 0.0}`, integers.

use thiserror::Error;

/// A value that is not the KRL literal expected.
#[derive(Debug, Error, Clone, PartialEq, Eq)]
#[error("not a KRL {expected} literal: `{text}` ({reason})")]
pub struct KrlError {
    /// What was expected.
    pub expected: &'static str,
    /// The text received (shortened).
    pub text: String,
    /// Why not.
    pub reason: String,
}

fn err(expected: &'static str, text: &str, reason: impl Into<String>) -> KrlError {
    KrlError {
        expected,
        text: text.chars().take(80).collect(),
        reason: reason.into(),
    }
}

/// A parsed structure literal: its type name (if given) and its (key, value) fields.
pub type KrlStruct = (Option<String>, Vec<(String, String)>);

/// The fields of a structure literal `{TYPE: K1 v1, K2 v2, …}` (the type name may be
/// absent), keys upper-cased, values as text.
pub fn parse_struct(text: &str) -> Result<KrlStruct, KrlError> {
    let t = text.trim();
    let inner = t
        .strip_prefix('{')
        .and_then(|s| s.strip_suffix('}'))
        .ok_or_else(|| err("structure", text, "no braces"))?;
    let (ty, body) = match inner.split_once(':') {
        Some((ty, body)) if !ty.contains(',') => (Some(ty.trim().to_ascii_uppercase()), body),
        _ => (None, inner),
    };
    let mut fields = Vec::new();
    for part in body.split(',') {
        let part = part.trim();
        if part.is_empty() {
            continue;
        }
        let (k, v) = part
            .split_once(char::is_whitespace)
            .ok_or_else(|| err("structure", text, format!("field `{part}` has no value")))?;
        fields.push((k.trim().to_ascii_uppercase(), v.trim().to_string()));
    }
    Ok((ty, fields))
}

fn numbers(text: &str, expected: &'static str, keys: &[&str]) -> Result<Vec<f64>, KrlError> {
    let (_, fields) = parse_struct(text).map_err(|e| KrlError { expected, ..e })?;
    keys.iter()
        .map(|k| {
            let v = fields
                .iter()
                .find(|(fk, _)| fk == k)
                .ok_or_else(|| err(expected, text, format!("no field {k}")))?;
            v.1.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| {
                    err(
                        expected,
                        text,
                        format!("{k} = `{}` is not a finite number", v.1),
                    )
                })
        })
        .collect()
}

/// Joint values A1..A6 (degrees) of an E6AXIS (or AXIS) literal.
pub fn parse_axis(text: &str) -> Result<[f64; 6], KrlError> {
    let v = numbers(text, "E6AXIS", &["A1", "A2", "A3", "A4", "A5", "A6"])?;
    Ok([v[0], v[1], v[2], v[3], v[4], v[5]])
}

/// X Y Z (mm) A B C (degrees) of a FRAME/POS literal.
pub fn parse_frame(text: &str) -> Result<[f64; 6], KrlError> {
    let v = numbers(text, "FRAME", &["X", "Y", "Z", "A", "B", "C"])?;
    Ok([v[0], v[1], v[2], v[3], v[4], v[5]])
}

/// An INT literal.
pub fn parse_int(text: &str) -> Result<i64, KrlError> {
    text.trim()
        .parse()
        .map_err(|_| err("INT", text, "not an integer"))
}

/// An E6AXIS literal of joints A1..A6 (degrees), external axes 0.
pub fn format_axis(a: &[f64; 6]) -> String {
    format!(
        "{{E6AXIS: A1 {:.6}, A2 {:.6}, A3 {:.6}, A4 {:.6}, A5 {:.6}, A6 {:.6}, E1 0.0, E2 0.0, E3 0.0, E4 0.0, E5 0.0, E6 0.0}}",
        a[0], a[1], a[2], a[3], a[4], a[5]
    )
}

/// A FRAME literal (mm, degrees).
pub fn format_frame(f: &[f64; 6]) -> String {
    format!(
        "{{FRAME: X {:.6}, Y {:.6}, Z {:.6}, A {:.6}, B {:.6}, C {:.6}}}",
        f[0], f[1], f[2], f[3], f[4], f[5]
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn literals_of_protocols_md() {
        let a = parse_axis("{E6AXIS: A1 0.0, A2 -90.0, A3 90.0, A4 0.0, A5 0.0, A6 0.0, E1 0.0}")
            .unwrap();
        assert_eq!(a, [0.0, -90.0, 90.0, 0.0, 0.0, 0.0]);
        let f = parse_frame("{FRAME: X 1.0, Y 0.0, Z -0.5, A 0.0, B 0.0, C 0.0}").unwrap();
        assert_eq!(f, [1.0, 0.0, -0.5, 0.0, 0.0, 0.0]);
        assert_eq!(
            parse_axis(&format_axis(&[1.5, -2.25, 3.0, 4.0, 5.0, -6.125])).unwrap(),
            [1.5, -2.25, 3.0, 4.0, 5.0, -6.125]
        );
        assert_eq!(parse_frame(&format_frame(&a)).unwrap(), a);
        assert_eq!(parse_int(" 42 ").unwrap(), 42);
        // Lower case keys and no type name are accepted (controllers differ).
        assert_eq!(
            parse_axis("{a1 1, a2 2, a3 3, a4 4, a5 5, a6 6}").unwrap(),
            [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
        );
    }

    #[test]
    fn malformed_literals_are_errors() {
        assert!(parse_axis("").is_err());
        assert!(
            parse_axis("{E6AXIS: A1 0.0, A2 -90.0}")
                .unwrap_err()
                .reason
                .contains("A3")
        );
        assert!(
            parse_axis("{E6AXIS: A1 x, A2 1, A3 1, A4 1, A5 1, A6 1}")
                .unwrap_err()
                .reason
                .contains("A1")
        );
        assert!(parse_axis("{E6AXIS: A1 nan, A2 1, A3 1, A4 1, A5 1, A6 1}").is_err());
        assert!(parse_frame("E6AXIS A1 0").is_err());
        assert!(parse_int("1.5").is_err());
    }
}
