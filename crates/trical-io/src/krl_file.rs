//! Motion-target literals in KRL source (`.src`) and data (`.dat`) files, found and
//! rewritten in place.
//!
//! A literal is compensated when it is a pose (`E6POS`, `POS`) or a joint target
//! (`E6AXIS`, `AXIS`), its type known from an explicit `{E6POS: …}` prefix, from the
//! declaration it initialises (`DECL [GLOBAL] E6POS XP1={…}`), or — for an untyped
//! literal right after an absolute motion keyword (`PTP`, `LIN`, `CIRC`, `SPTP`, `SLIN`,
//! `SCIRC`) — from its fields (`A1..A6` → axis, `X..C` → pose). `FRAME` literals,
//! relative motions (`*_REL`) and everything in comments (`;` to the end of the line) are
//! never touched.
//!
//! Rewriting replaces only the text of the `X Y Z A B C` (or `A1..A6`) values; every other
//! byte (other fields such as `S`, `T`, `E1`, spacing, comments, line endings) is kept. A
//! value whose new number equals the old one to 1e-9 (angles modulo 360°) keeps its
//! original text, so compensation with identical models leaves a file byte-identical.
//! New values are written with 6 decimals.
//!
//! Frames: a pose literal is taken relative to the active `$BASE`, assumed to be the
//! robot base F0 of the *nominal* model (world pose = nominal base · literal), with the
//! active `$TOOL` the models' tool. `S` and `T` are not decoded: the configuration is
//! chosen by the rule of [`trical_core::compensate`].

use std::ops::Range;

use trical_core::compensate::{fake_joints, fake_target};
use trical_core::frame::rotation_angle;
use trical_core::{Chain, Frame};

/// What a literal is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LiteralKind {
    /// X, Y, Z (mm), A, B, C (degrees; A B C = Rz Ry Rx = our ZYX).
    Pose,
    /// A1..A6, degrees.
    Axis,
}

/// One motion-target literal of a KRL text.
#[derive(Debug, Clone, PartialEq)]
pub struct KrlLiteral {
    /// 1-based line of its opening brace.
    pub line: usize,
    /// The variable it initialises or is assigned to, or `PTP (inline)` etc.
    pub name: String,
    /// Pose or joints.
    pub kind: LiteralKind,
    /// Byte range of the whole literal, braces included.
    pub span: Range<usize>,
    /// Byte ranges of the six values (X..C or A1..A6), if all six are present.
    pub values: Result<[Range<usize>; 6], String>,
}

impl KrlLiteral {
    /// The six numbers of the literal in `text` (the text it was found in).
    pub fn numbers(&self, text: &str) -> Result<[f64; 6], String> {
        let spans = self.values.as_ref().map_err(Clone::clone)?;
        let mut out = [0.0; 6];
        for (o, r) in out.iter_mut().zip(spans) {
            let t = text.get(r.clone()).unwrap_or("");
            *o = t
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("`{t}` is not a finite number"))?;
        }
        Ok(out)
    }
}

const POSE_KEYS: [&str; 6] = ["X", "Y", "Z", "A", "B", "C"];
const AXIS_KEYS: [&str; 6] = ["A1", "A2", "A3", "A4", "A5", "A6"];
const MOTIONS: [&str; 6] = ["PTP", "LIN", "CIRC", "SPTP", "SLIN", "SCIRC"];

fn is_ident(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_' || c == '$'
}

/// The identifiers of the statement text before a literal, last first.
fn words_before(before: &str) -> Vec<&str> {
    before
        .split(|c: char| !is_ident(c))
        .filter(|w| !w.is_empty())
        .rev()
        .collect()
}

/// Every motion-target literal of `text`, in order.
pub fn find_literals(text: &str) -> Vec<KrlLiteral> {
    let mut out = Vec::new();
    let bytes = text.as_bytes();
    let mut i = 0;
    let mut line = 1;
    let mut line_start = 0;
    let mut in_comment = false;
    while i < bytes.len() {
        let c = bytes[i];
        match c {
            b'\n' => {
                line += 1;
                line_start = i + 1;
                in_comment = false;
            }
            b';' => in_comment = true,
            b'{' if !in_comment => {
                let Some(len) = text[i..].find('}') else {
                    break;
                };
                let end = i + len + 1;
                if let Some(lit) = classify(text, line_start, i, end, line) {
                    out.push(lit);
                }
                line += text[i..end].matches('\n').count();
                if let Some(nl) = text[i..end].rfind('\n') {
                    line_start = i + nl + 1;
                }
                i = end;
                continue;
            }
            _ => {}
        }
        i += 1;
    }
    out
}

/// Fields of the literal body `text[start..end]` (braces excluded): (key upper-cased,
/// value range).
fn fields(text: &str, start: usize, end: usize) -> (Option<String>, Vec<(String, Range<usize>)>) {
    let mut body_start = start;
    let inner = &text[start..end];
    let mut ty = None;
    if let Some(colon) = inner.find(':')
        && !inner[..colon].contains(',')
    {
        ty = Some(inner[..colon].trim().to_ascii_uppercase());
        body_start = start + colon + 1;
    }
    let mut out = Vec::new();
    let mut pos = body_start;
    for part in text[body_start..end].split(',') {
        let part_start = pos;
        pos += part.len() + 1;
        let lead = part.len() - part.trim_start().len();
        let p = part.trim();
        let Some(ws) = p.find(char::is_whitespace) else {
            continue;
        };
        let key = p[..ws].to_ascii_uppercase();
        let rest = &p[ws..];
        let vlead = rest.len() - rest.trim_start().len();
        let v = rest.trim();
        let vstart = part_start + lead + ws + vlead;
        out.push((key, vstart..vstart + v.len()));
    }
    (ty, out)
}

fn classify(
    text: &str,
    line_start: usize,
    open: usize,
    end: usize,
    line: usize,
) -> Option<KrlLiteral> {
    let (ty, fields) = fields(text, open + 1, end - 1);
    let before = &text[line_start..open];
    let words = words_before(before);
    let upper: Vec<String> = words.iter().map(|w| w.to_ascii_uppercase()).collect();
    let assigned = before.trim_end().ends_with('=');
    let decl_type = upper
        .iter()
        .position(|w| w == "DECL")
        .and_then(|p| p.checked_sub(1).and_then(|q| upper.get(q)))
        .filter(|t| *t != "GLOBAL")
        .cloned()
        .or_else(|| {
            // `DECL GLOBAL E6POS X={…}`: words last first are X, E6POS, GLOBAL, DECL.
            let p = upper.iter().position(|w| w == "DECL")?;
            p.checked_sub(2).and_then(|q| upper.get(q)).cloned()
        });
    let has = |keys: &[&str]| keys.iter().all(|k| fields.iter().any(|(f, _)| f == k));
    let motion = !assigned && upper.first().is_some_and(|w| MOTIONS.contains(&w.as_str()));
    let type_name = ty.or(if assigned { decl_type } else { None });
    let kind = match type_name.as_deref() {
        Some("E6POS" | "POS") => LiteralKind::Pose,
        Some("E6AXIS" | "AXIS") => LiteralKind::Axis,
        Some(_) => return None,
        None if motion && has(&AXIS_KEYS) => LiteralKind::Axis,
        None if motion && fields.iter().any(|(k, _)| POSE_KEYS.contains(&k.as_str())) => {
            LiteralKind::Pose
        }
        None => return None,
    };
    let name = if assigned {
        words.first().map(|w| w.to_string()).unwrap_or_default()
    } else {
        format!("{} (inline)", words.first().unwrap_or(&""))
    };
    let keys = match kind {
        LiteralKind::Pose => &POSE_KEYS,
        LiteralKind::Axis => &AXIS_KEYS,
    };
    let mut ranges = Vec::with_capacity(6);
    let mut missing = Vec::new();
    for k in keys {
        match fields.iter().find(|(f, _)| f == k) {
            Some((_, r)) => ranges.push(r.clone()),
            None => missing.push(*k),
        }
    }
    let values = <[Range<usize>; 6]>::try_from(ranges)
        .map_err(|_| format!("no field {}", missing.join(", ")));
    Some(KrlLiteral {
        line,
        name,
        kind,
        span: open..end,
        values,
    })
}

/// What happened to one literal.
#[derive(Debug, Clone, PartialEq)]
pub struct LiteralReport {
    /// 1-based line.
    pub line: usize,
    /// Variable name (or `PTP (inline)`).
    pub name: String,
    /// Pose or joints.
    pub kind: LiteralKind,
    /// The values read (X..C or A1..A6), if they parse.
    pub old: Option<[f64; 6]>,
    /// The compensated values written.
    pub new: Option<[f64; 6]>,
    /// Why the literal was left unchanged (unreachable, malformed).
    pub error: Option<String>,
}

fn same(a: f64, b: f64, angle: bool) -> bool {
    let d = if angle {
        let d = (a - b).rem_euclid(360.0);
        d.min(360.0 - d)
    } else {
        (a - b).abs()
    };
    d <= 1e-9
}

/// Replace the values of each literal by `new[k]` (where `Some`), keeping every other
/// byte and the original text of values equal to 1e-9.
pub fn rewrite(text: &str, literals: &[KrlLiteral], new: &[Option<[f64; 6]>]) -> String {
    let mut out = String::with_capacity(text.len() + 64);
    let mut at = 0;
    for (lit, nv) in literals.iter().zip(new) {
        let (Some(nv), Ok(spans), Ok(old)) = (nv, &lit.values, lit.numbers(text)) else {
            continue;
        };
        for (k, r) in spans.iter().enumerate() {
            let angle = lit.kind == LiteralKind::Axis || k >= 3;
            if same(old[k], nv[k], angle) || r.start < at {
                continue;
            }
            out.push_str(&text[at..r.start]);
            out.push_str(&format!("{:.6}", nv[k]));
            at = r.end;
        }
    }
    out.push_str(&text[at..]);
    out
}

/// A literal's pose (mm, degrees, relative to F0) as a world frame of `chain`.
fn world_of(chain: &Chain, v: &[f64; 6]) -> Frame {
    chain.base * Frame::from_xyz_zyx([v[0], v[1], v[2]], [v[3], v[4], v[5]].map(f64::to_radians))
}

/// Compensate every literal of a KRL text: the rewritten text and a report per literal.
/// Literals that cannot be compensated (unreachable, malformed) are left unchanged and
/// reported with an error.
pub fn compensate_text(
    text: &str,
    calibrated: &Chain,
    nominal: &Chain,
) -> (String, Vec<LiteralReport>) {
    let literals = find_literals(text);
    let mut reports = Vec::with_capacity(literals.len());
    let mut new = Vec::with_capacity(literals.len());
    for lit in &literals {
        let old = lit.numbers(text);
        let result = old.clone().and_then(|v| match lit.kind {
            LiteralKind::Pose => {
                let desired = world_of(nominal, &v);
                fake_target(calibrated, nominal, &desired, None)
                    .map(|(fake, _)| {
                        let rel = nominal.base.inverse() * fake;
                        let lit = nominal.base.inverse() * desired;
                        // An unchanged orientation keeps its angles (A and C are ill
                        // conditioned near B = ±90°).
                        let a = if rotation_angle(&(rel.r.transpose() * lit.r)) < 1e-11 {
                            [v[3], v[4], v[5]]
                        } else {
                            rel.zyx().map(f64::to_degrees)
                        };
                        [rel.p[0], rel.p[1], rel.p[2], a[0], a[1], a[2]]
                    })
                    .map_err(|e| e.to_string())
            }
            LiteralKind::Axis => fake_joints(calibrated, nominal, &v.map(f64::to_radians))
                .map(|(q, _)| q.map(f64::to_degrees))
                .map_err(|e| e.to_string()),
        });
        let (nv, error) = match result {
            Ok(nv) => (Some(nv), None),
            Err(e) => (None, Some(e)),
        };
        new.push(nv);
        reports.push(LiteralReport {
            line: lit.line,
            name: lit.name.clone(),
            kind: lit.kind,
            old: old.ok(),
            new: nv,
            error,
        });
    }
    (rewrite(text, &literals, &new), reports)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_declared_and_inline_literals_but_not_frames_rel_or_comments() {
        let text = "DECL E6POS XP1={X 1.5,Y 2,Z 3,A 4,B 5,C 6,S 2,T 10,E1 0.0}\r\n\
                    ; PTP {A1 0,A2 0,A3 0,A4 0,A5 0,A6 0}\r\n\
                    DECL FRAME F={X 1,Y 2,Z 3,A 4,B 5,C 6}\r\n\
                    PTP_REL {A1 10}\r\n\
                    PTP  {A1 1, A2 -90 ,A3 90,A4 0,A5 45,A6 0}\r\n\
                    DECL GLOBAL E6AXIS XH={A1 0,A2 -90,A3 90,A4 0,A5 0,A6 0,E1 0}\r\n\
                    LIN {X 1,Y 2}\r\n";
        let l = find_literals(text);
        assert_eq!(l.len(), 4, "{l:?}");
        assert_eq!((l[0].line, l[0].name.as_str()), (1, "XP1"));
        assert_eq!(l[0].numbers(text).unwrap(), [1.5, 2.0, 3.0, 4.0, 5.0, 6.0]);
        assert_eq!((l[1].line, l[1].kind), (5, LiteralKind::Axis));
        assert_eq!(l[1].name, "PTP (inline)");
        assert_eq!(l[1].numbers(text).unwrap()[1], -90.0);
        assert_eq!((l[2].line, l[2].name.as_str()), (6, "XH"));
        assert!(l[3].values.as_ref().unwrap_err().contains('Z'));
        let mut new = vec![None; 4];
        new[0] = Some([1.5, 2.0, 3.25, 364.0, 5.0, 6.0]);
        let out = rewrite(text, &l, &new);
        assert_eq!(out, text.replacen("Z 3,", "Z 3.250000,", 1));
    }
}
