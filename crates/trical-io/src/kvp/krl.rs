//! KRL structure literals — `{E6AXIS: A1 0.0, A2 -90.0, …}`,
//! `{FRAME: X 1.0, Y 0.0, Z -0.5, A 0.0, B 0.0, C 0.0}`, `{X 1, Y 2, …}` — and integers:
//! the one parser and the one printer of trical.
//!
//! KUKAVARPROXY carries variable values as these literals ([`parse_axis`],
//! [`format_axis`], …), and `.src`/`.dat` programs hold them as motion targets
//! ([`crate::krl_file`] finds them in a program and rewrites their numbers in place with
//! [`parse_fields`]'s byte ranges and [`format_number`]). Both read the same syntax the
//! same way: one parser, so that what the controller sends and what a program holds
//! cannot be read differently.

use std::ops::Range;

use thiserror::Error;

/// Decimals every number is printed with: 1 µm and 1 µ° — finer than the controller's
/// REAL (32-bit) resolution at arm scale, so a print → parse round trip loses nothing the
/// controller would keep.
pub const DECIMALS: usize = 6;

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

/// One `KEY value` field of a structure literal, as byte ranges of the text parsed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Field {
    /// The key, upper-cased (KRL is case-insensitive).
    pub key: String,
    /// Where the value's text is (trimmed).
    pub value: Range<usize>,
}

/// The parsed body of a structure literal: its type name (if given) and fields.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Fields {
    /// `E6POS`, `FRAME`, … upper-cased, if the literal starts with `TYPE:`.
    pub type_name: Option<String>,
    /// The `KEY value` fields in order.
    pub fields: Vec<Field>,
}

impl Fields {
    /// The value range of `key` (upper case), if present.
    pub fn get(&self, key: &str) -> Option<&Range<usize>> {
        self.fields.iter().find(|f| f.key == key).map(|f| &f.value)
    }
}

/// Parse the body `text[body]` of a structure literal (the text between its braces):
/// an optional `TYPE:` prefix, then `KEY value` fields separated by commas (empty parts
/// skipped). Ranges are into `text`, so a caller can rewrite values in place.
///
/// Errors: a field without a value (the reason names it).
pub fn parse_fields(text: &str, body: Range<usize>) -> Result<Fields, String> {
    let inner = text.get(body.clone()).ok_or("not a literal body")?;
    let mut start = body.start;
    let mut type_name = None;
    if let Some(colon) = inner.find(':')
        && !inner[..colon].contains(',')
    {
        type_name = Some(inner[..colon].trim().to_ascii_uppercase());
        start += colon + 1;
    }
    let mut fields = Vec::new();
    let mut pos = start;
    for part in text[start..body.end].split(',') {
        let part_start = pos;
        pos += part.len() + 1;
        let lead = part.len() - part.trim_start().len();
        let p = part.trim();
        if p.is_empty() {
            continue;
        }
        let Some(ws) = p.find(char::is_whitespace) else {
            return Err(format!("field `{p}` has no value"));
        };
        let rest = &p[ws..];
        let vlead = rest.len() - rest.trim_start().len();
        let vstart = part_start + lead + ws + vlead;
        fields.push(Field {
            key: p[..ws].to_ascii_uppercase(),
            value: vstart..vstart + rest.trim().len(),
        });
    }
    Ok(Fields { type_name, fields })
}

/// A KRL REAL as f64: finite, or the reason it is not.
pub fn parse_number(t: &str) -> Result<f64, String> {
    t.trim()
        .parse::<f64>()
        .ok()
        .filter(|x| x.is_finite())
        .ok_or_else(|| format!("`{t}` is not a finite number"))
}

/// The numbers of `keys` (upper case) in a parsed literal of `text`, in that order.
///
/// Errors: a key absent (all missing keys named) or a value not a finite number.
pub fn numbers_of<const N: usize>(
    text: &str,
    fields: &Fields,
    keys: &[&str; N],
) -> Result<[f64; N], String> {
    let missing: Vec<&str> = keys
        .iter()
        .filter(|k| fields.get(k).is_none())
        .copied()
        .collect();
    if !missing.is_empty() {
        return Err(format!("no field {}", missing.join(", ")));
    }
    let mut out = [0.0; N];
    for (o, k) in out.iter_mut().zip(keys) {
        let r = fields.get(k).cloned().unwrap_or_default();
        let v = text.get(r).unwrap_or("");
        *o = parse_number(v).map_err(|e| format!("{k} = {e}"))?;
    }
    Ok(out)
}

/// A number as every KRL literal trical writes it: fixed point, [`DECIMALS`] decimals.
pub fn format_number(v: f64) -> String {
    format!("{v:.DECIMALS$}")
}

/// A structure literal `{TYPE: K1 v1, K2 v2, …}` of numbers, then `extra` text fields
/// verbatim (`E1 0.0`, …).
pub fn format_struct(type_name: &str, keys: &[&str], values: &[f64], extra: &str) -> String {
    let mut parts: Vec<String> = keys
        .iter()
        .zip(values)
        .map(|(k, v)| format!("{k} {}", format_number(*v)))
        .collect();
    if !extra.is_empty() {
        parts.push(extra.to_string());
    }
    format!("{{{type_name}: {}}}", parts.join(", "))
}

/// Keys of an E6AXIS/AXIS literal.
pub const AXIS_KEYS: [&str; 6] = ["A1", "A2", "A3", "A4", "A5", "A6"];
/// Keys of the pose part of an E6POS/POS/FRAME literal.
pub const POSE_KEYS: [&str; 6] = ["X", "Y", "Z", "A", "B", "C"];

/// A parsed structure literal: its type name (if given) and its (key, value) fields.
pub type KrlStruct = (Option<String>, Vec<(String, String)>);

/// The fields of a structure literal `{TYPE: K1 v1, K2 v2, …}` (the type name may be
/// absent), keys upper-cased, values as text.
pub fn parse_struct(text: &str) -> Result<KrlStruct, KrlError> {
    let (_, f) = braced(text, "structure")?;
    let fields = f
        .fields
        .iter()
        .map(|fl| (fl.key.clone(), text[fl.value.clone()].to_string()))
        .collect();
    Ok((f.type_name, fields))
}

/// The parsed fields of a whole `{…}` literal (surrounding blanks allowed), ranges into
/// `text`.
fn braced(text: &str, expected: &'static str) -> Result<(Range<usize>, Fields), KrlError> {
    let lead = text.len() - text.trim_start().len();
    let t = text.trim();
    if !(t.starts_with('{') && t.ends_with('}') && t.len() >= 2) {
        return Err(err(expected, text, "no braces"));
    }
    let body = lead + 1..lead + t.len() - 1;
    let fields = parse_fields(text, body.clone()).map_err(|r| err(expected, text, r))?;
    Ok((body, fields))
}

fn numbers(text: &str, expected: &'static str, keys: &[&str; 6]) -> Result<[f64; 6], KrlError> {
    let (_, f) = braced(text, expected)?;
    numbers_of(text, &f, keys).map_err(|r| err(expected, text, r))
}

/// Joint values A1..A6 (degrees) of an E6AXIS (or AXIS) literal.
pub fn parse_axis(text: &str) -> Result<[f64; 6], KrlError> {
    numbers(text, "E6AXIS", &AXIS_KEYS)
}

/// X Y Z (mm) A B C (degrees) of a FRAME/POS literal.
pub fn parse_frame(text: &str) -> Result<[f64; 6], KrlError> {
    numbers(text, "FRAME", &POSE_KEYS)
}

/// An INT literal.
pub fn parse_int(text: &str) -> Result<i64, KrlError> {
    text.trim()
        .parse()
        .map_err(|_| err("INT", text, "not an integer"))
}

/// An E6AXIS literal of joints A1..A6 (degrees), external axes 0.
pub fn format_axis(a: &[f64; 6]) -> String {
    format_struct(
        "E6AXIS",
        &AXIS_KEYS,
        a,
        "E1 0.0, E2 0.0, E3 0.0, E4 0.0, E5 0.0, E6 0.0",
    )
}

/// A FRAME literal (mm, degrees).
pub fn format_frame(f: &[f64; 6]) -> String {
    format_struct("FRAME", &POSE_KEYS, f, "")
}

/// An E6POS literal (mm, degrees) with status `S` and turn `T`, external axes 0.
pub fn format_e6pos(p: &[f64; 6], s: u8, t: u8) -> String {
    format_struct(
        "E6POS",
        &POSE_KEYS,
        p,
        &format!("S {s}, T {t}, E1 0.0, E2 0.0, E3 0.0, E4 0.0, E5 0.0, E6 0.0"),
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
