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
//! This module only finds, parses and prints: the literal syntax is the one parser of
//! [`crate::kvp::krl`] (shared with KUKAVARPROXY values), the numbers come from
//! [`trical_core::compensate`] (`fake_pose_deg`, `fake_joints_deg`).
//!
//! Rewriting replaces only the text of the `X Y Z A B C` (or `A1..A6`) values; every other
//! byte (other fields such as `S`, `T`, `E1`, spacing, comments, line endings) is kept. A
//! value whose new number equals the old one to 1e-9 (pose angles A B C modulo 360°; joint
//! values exactly, since A1 = 500° and 140° are different motions) keeps its original
//! text, so compensation with identical models leaves a file byte-identical. New values
//! are written by [`format_number`].
//!
//! A joint target outside the joint limits, or a pose the calibrated robot reaches only
//! outside them, is reported and left unchanged — never rewritten into a legal motion.
//!
//! Frames: a pose literal is taken relative to the active `$BASE`, assumed to be the
//! robot base F0 of the *nominal* model (world pose = nominal base · literal), with the
//! active `$TOOL` the models' tool. `S` and `T` are not decoded: the configuration is
//! chosen by the rule of [`trical_core::compensate`].

use std::ops::Range;

use trical_core::compensate::{PoseFrame, fake_joints_deg, fake_pose_deg};
use trical_core::{Chain, CoreError};

use crate::kvp::krl::{AXIS_KEYS, Fields, POSE_KEYS, format_number, parse_fields, parse_number};

/// What a literal is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LiteralKind {
    /// X, Y, Z (mm), A, B, C (degrees; A B C = Rz Ry Rx = our ZYX).
    Pose,
    /// A1..A6, degrees.
    Axis,
}

impl LiteralKind {
    /// `pose` or `axis`, as reports name it.
    pub fn name(self) -> &'static str {
        match self {
            LiteralKind::Pose => "pose",
            LiteralKind::Axis => "axis",
        }
    }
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
            *o = parse_number(text.get(r.clone()).unwrap_or(""))?;
        }
        Ok(out)
    }
}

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

/// The type a `DECL` before a literal declares: `DECL E6POS X=` and `DECL GLOBAL E6POS X=`
/// (words last first: X, E6POS, [GLOBAL,] DECL).
fn declared_type(upper: &[String]) -> Option<String> {
    let p = upper.iter().position(|w| w == "DECL")?;
    let ty = p.checked_sub(1).and_then(|q| upper.get(q))?;
    if ty != "GLOBAL" {
        return Some(ty.clone());
    }
    p.checked_sub(2).and_then(|q| upper.get(q)).cloned()
}

/// The kind of a literal from its explicit or declared type, or — untyped after a motion
/// keyword — from its fields; `None` for anything that is not a motion target.
fn kind_of(type_name: Option<&str>, motion: bool, fields: &Fields) -> Option<LiteralKind> {
    match type_name {
        Some("E6POS" | "POS") => Some(LiteralKind::Pose),
        Some("E6AXIS" | "AXIS") => Some(LiteralKind::Axis),
        Some(_) => None,
        None if motion && AXIS_KEYS.iter().all(|k| fields.get(k).is_some()) => {
            Some(LiteralKind::Axis)
        }
        None if motion && POSE_KEYS.iter().any(|k| fields.get(k).is_some()) => {
            Some(LiteralKind::Pose)
        }
        None => None,
    }
}

fn classify(
    text: &str,
    line_start: usize,
    open: usize,
    end: usize,
    line: usize,
) -> Option<KrlLiteral> {
    let parsed = parse_fields(text, open + 1..end - 1);
    let before = &text[line_start..open];
    let words = words_before(before);
    let upper: Vec<String> = words.iter().map(|w| w.to_ascii_uppercase()).collect();
    let assigned = before.trim_end().ends_with('=');
    let motion = !assigned && upper.first().is_some_and(|w| MOTIONS.contains(&w.as_str()));
    let empty = Fields {
        type_name: None,
        fields: Vec::new(),
    };
    let fields = parsed.as_ref().unwrap_or(&empty);
    let explicit = fields.type_name.clone().or_else(|| {
        // A malformed body still names its type before the colon.
        let inner = &text[open + 1..end - 1];
        let (ty, _) = inner.split_once(':')?;
        (!ty.contains(',')).then(|| ty.trim().to_ascii_uppercase())
    });
    let type_name = explicit.or(if assigned {
        declared_type(&upper)
    } else {
        None
    });
    let kind = kind_of(type_name.as_deref(), motion, fields)?;
    let name = if assigned {
        words.first().map(|w| w.to_string()).unwrap_or_default()
    } else {
        format!("{} (inline)", words.first().unwrap_or(&""))
    };
    let keys = match kind {
        LiteralKind::Pose => &POSE_KEYS,
        LiteralKind::Axis => &AXIS_KEYS,
    };
    let values = parsed.and_then(|f| {
        let missing: Vec<&str> = keys
            .iter()
            .filter(|k| f.get(k).is_none())
            .copied()
            .collect();
        if !missing.is_empty() {
            return Err(format!("no field {}", missing.join(", ")));
        }
        Ok(keys.map(|k| f.get(k).cloned().unwrap_or_default()))
    });
    Some(KrlLiteral {
        line,
        name,
        kind,
        span: open..end,
        values,
    })
}

/// Why a literal was left unchanged.
#[derive(Debug, Clone, PartialEq)]
pub enum LiteralError {
    /// The literal does not parse (a field missing, a value not a number): the file is
    /// wrong, whatever the models.
    Malformed(String),
    /// A well-formed target the compensation refuses: outside the joint limits,
    /// unreachable by the calibrated robot, singular.
    NotCompensated(CoreError),
}

impl std::fmt::Display for LiteralError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LiteralError::Malformed(m) => write!(f, "malformed literal: {m}"),
            LiteralError::NotCompensated(e) => write!(f, "{e}"),
        }
    }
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
    /// Why the literal was left unchanged (malformed, outside the limits, unreachable).
    pub error: Option<LiteralError>,
}

fn same(a: f64, b: f64, modulo_turn: bool) -> bool {
    let d = if modulo_turn {
        let d = (a - b).rem_euclid(360.0);
        d.min(360.0 - d)
    } else {
        (a - b).abs()
    };
    d <= 1e-9
}

/// Replace the values of each literal by `new[k]` (where `Some`), keeping every other
/// byte and the original text of values equal to 1e-9 (pose angles modulo 360°, joint
/// values exactly).
pub fn rewrite(text: &str, literals: &[KrlLiteral], new: &[Option<[f64; 6]>]) -> String {
    let mut out = String::with_capacity(text.len() + 64);
    let mut at = 0;
    for (lit, nv) in literals.iter().zip(new) {
        let (Some(nv), Ok(spans), Ok(old)) = (nv, &lit.values, lit.numbers(text)) else {
            continue;
        };
        for (k, r) in spans.iter().enumerate() {
            let orientation = lit.kind == LiteralKind::Pose && k >= 3;
            if same(old[k], nv[k], orientation) || r.start < at {
                continue;
            }
            out.push_str(&text[at..r.start]);
            out.push_str(&format_number(nv[k]));
            at = r.end;
        }
    }
    out.push_str(&text[at..]);
    out
}

/// The compensated numbers of one literal, by the rules of [`trical_core::compensate`].
fn compensate_literal(
    lit: &KrlLiteral,
    text: &str,
    calibrated: &Chain,
    nominal: &Chain,
) -> Result<[f64; 6], LiteralError> {
    let v = lit.numbers(text).map_err(LiteralError::Malformed)?;
    let r = match lit.kind {
        LiteralKind::Pose => {
            fake_pose_deg(calibrated, nominal, &v, PoseFrame::NominalBase, None).map(|f| f.pose)
        }
        LiteralKind::Axis => fake_joints_deg(calibrated, nominal, &v),
    };
    r.map_err(LiteralError::NotCompensated)
}

/// Compensate every literal of a KRL text: the rewritten text and a report per literal.
/// Literals that cannot be compensated (outside the limits, unreachable, malformed) are
/// left unchanged and reported with an error.
pub fn compensate_text(
    text: &str,
    calibrated: &Chain,
    nominal: &Chain,
) -> (String, Vec<LiteralReport>) {
    let literals = find_literals(text);
    let mut reports = Vec::with_capacity(literals.len());
    let mut new = Vec::with_capacity(literals.len());
    for lit in &literals {
        let result = compensate_literal(lit, text, calibrated, nominal);
        let nv = result.as_ref().ok().copied();
        new.push(nv);
        reports.push(LiteralReport {
            line: lit.line,
            name: lit.name.clone(),
            kind: lit.kind,
            old: lit.numbers(text).ok(),
            new: nv,
            error: result.err(),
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

    /// Joint values are motions, not angles modulo a turn: A4 = 370° is a different
    /// command from 10° (the KR 6 A4 range is ±185°), so a new value a whole turn away is
    /// written, not taken as "unchanged"; pose angles A B C are orientations and are.
    #[test]
    fn joint_values_a_turn_apart_are_rewritten_pose_angles_are_kept() {
        let text = "DECL E6AXIS XA={A1 0,A2 -90,A3 90,A4 10,A5 30,A6 0}\n\
                    DECL E6POS XP={X 1,Y 2,Z 3,A 10,B 20,C 30}\n";
        let l = find_literals(text);
        let out = rewrite(
            text,
            &l,
            &[
                Some([0.0, -90.0, 90.0, 370.0, 30.0, 0.0]),
                Some([1.0, 2.0, 3.0, 370.0, 20.0, -330.0]),
            ],
        );
        assert_eq!(out, text.replacen("A4 10,", "A4 370.000000,", 1));
    }

    #[test]
    fn malformed_literals_are_reported_as_such() {
        let text = "DECL E6AXIS XM={A1 0,A2}\nDECL E6POS XP={X 1,Y 2,Z nan,A 0,B 0,C 0}\n";
        let l = find_literals(text);
        assert_eq!(l.len(), 2);
        assert!(
            l[0].values
                .as_ref()
                .unwrap_err()
                .contains("`A2` has no value")
        );
        assert!(l[1].numbers(text).unwrap_err().contains("`nan`"));
    }
}
