//! Updating a robot model file in place: its `[identify]` table replaced (or added at the
//! end), every other line — comments included — kept as the user wrote it.
//!
//! The edit is on the text, then checked on the model: the new text must load to exactly
//! the old model with the new list. When the file gives the list in a form the text edit
//! does not handle (an inline `identify = {...}`, dotted keys), the model is written anew
//! with [`RobotModel::to_toml_string`] under a comment saying so, instead.

use std::path::Path;

use trical_core::model::Identify;
use trical_core::{CoreError, ParamId, RobotModel};

use crate::files::{IoError, read_text, write_atomic};

/// The comment on the `[identify]` header written by [`replace_identify`].
pub const IDENTIFY_COMMENT: &str =
    "# identifiable set computed by trical (docs/identifiability.md)";

/// Names per line in the written `parameters` list.
const NAMES_PER_LINE: usize = 6;

/// The `[identify]` table text for `names`.
fn identify_table(names: &[String]) -> String {
    let mut out = format!("[identify]                 {IDENTIFY_COMMENT}\nparameters = [\n");
    for chunk in names.chunks(NAMES_PER_LINE) {
        let quoted: Vec<String> = chunk.iter().map(|n| format!("\"{n}\"")).collect();
        out.push_str("    ");
        out.push_str(&quoted.join(", "));
        out.push_str(",\n");
    }
    out.push_str("]\n");
    out
}

/// Whether `line` is a table header (`[name]` or `[[name]]`), and its name.
fn header_name(line: &str) -> Option<&str> {
    let t = line.trim_start();
    let inner = t.strip_prefix("[[").or_else(|| t.strip_prefix('['))?;
    let end = inner.find(']')?;
    let name = inner[..end].trim();
    let starts_like_key = name
        .chars()
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_' || c == '"');
    starts_like_key.then_some(name)
}

/// Whether `line` is blank or a comment only.
fn is_blank_or_comment(line: &str) -> bool {
    let t = line.trim();
    t.is_empty() || t.starts_with('#')
}

/// `text` with the `[identify]` table's lines replaced by `table` (or `table` appended).
fn splice(text: &str, table: &str) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let Some(start) = lines
        .iter()
        .position(|l| header_name(l) == Some("identify"))
    else {
        let mut out = text.to_string();
        if !out.is_empty() && !out.ends_with('\n') {
            out.push('\n');
        }
        if !out.is_empty() {
            out.push('\n');
        }
        out.push_str(table);
        return out;
    };
    let mut end = lines[start + 1..]
        .iter()
        .position(|l| header_name(l).is_some())
        .map_or(lines.len(), |k| start + 1 + k);
    // Comments and blank lines just before the next table belong to it.
    while end > start + 1 && is_blank_or_comment(lines[end - 1]) {
        end -= 1;
    }
    let mut out = String::new();
    for l in &lines[..start] {
        out.push_str(l);
        out.push('\n');
    }
    out.push_str(table);
    for l in &lines[end..] {
        out.push_str(l);
        out.push('\n');
    }
    out
}

/// The text of a robot model file with its `[identify] parameters` set to `names`: only
/// that table's lines change (see the module documentation for the fallback). Errors: the
/// text is not a valid robot model, or a name is not a parameter.
pub fn replace_identify(text: &str, names: &[String]) -> Result<String, CoreError> {
    let model = RobotModel::from_toml_str(text)?;
    for n in names {
        ParamId::parse(n)?;
    }
    let mut expected = model;
    expected.identify = Some(Identify {
        parameters: names.to_vec(),
    });
    let edited = splice(text, &identify_table(names));
    if RobotModel::from_toml_str(&edited).ok().as_ref() == Some(&expected) {
        return Ok(edited);
    }
    // The text edit did not give the model expected: write the model anew.
    expected.validate()?;
    Ok(format!(
        "# Rewritten by trical with a computed [identify] list; the original file's\n# comments could not be kept.\n{}",
        expected.to_toml_string()
    ))
}

/// Set the `[identify] parameters` of the robot model file at `path` to `names`, keeping
/// the rest of the file; written whole or not at all. Returns the model as now written.
pub fn write_identify(path: &Path, names: &[String]) -> Result<RobotModel, IoError> {
    let invalid = |problem| IoError::Invalid {
        path: path.to_path_buf(),
        problem,
    };
    let text = read_text(path)?;
    let edited = replace_identify(&text, names).map_err(invalid)?;
    let model = RobotModel::from_toml_str(&edited).map_err(invalid)?;
    write_atomic(path, edited.as_bytes())?;
    Ok(model)
}

#[cfg(test)]
mod tests {
    use super::*;

    const KR6: &str = include_str!("../../../data/robots/kr6-r700-sixx.toml");

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn adds_a_table_and_keeps_every_other_line() {
        let list = names(&["base_x", "a1", "d3", "tool_x", "c2", "c3", "c4", "theta2"]);
        let out = replace_identify(KR6, &list).unwrap();
        assert!(
            out.starts_with(KR6.trim_end()),
            "original lines must come first"
        );
        let m = RobotModel::from_toml_str(&out).unwrap();
        assert_eq!(m.identify.unwrap().parameters, list);
        assert_eq!(out.matches("[identify]").count(), 1);
    }

    #[test]
    fn replaces_an_existing_table_and_keeps_the_next() {
        let first = replace_identify(KR6, &names(&["a1", "a2"])).unwrap();
        // Move the table before [gravity] to check the table after it survives.
        let text = first.replace("[gravity]\nworld_up = [0.0, 0.0, 1.0]\n", "")
            + "\n# gravity comment\n[gravity]\nworld_up = [0.0, 0.0, 1.0]\n";
        let second = replace_identify(&text, &names(&["d4"])).unwrap();
        assert!(second.contains("# gravity comment\n[gravity]"));
        assert!(second.contains("# KUKA KR6 R700 sixx, nominal model"));
        let m = RobotModel::from_toml_str(&second).unwrap();
        assert_eq!(m.identify.unwrap().parameters, names(&["d4"]));
        assert_eq!(second.matches("[identify]").count(), 1);
    }

    #[test]
    fn an_inline_list_is_rewritten_whole() {
        let text = KR6.replace(
            "name = \"KUKA KR6 R700 sixx\"",
            "name = \"KUKA KR6 R700 sixx\"\nidentify = { parameters = [\"a1\"] }",
        );
        assert!(RobotModel::from_toml_str(&text).is_ok());
        let out = replace_identify(&text, &names(&["a2"])).unwrap();
        let m = RobotModel::from_toml_str(&out).unwrap();
        assert_eq!(m.identify.unwrap().parameters, names(&["a2"]));
    }

    #[test]
    fn unknown_names_and_bad_models_are_refused() {
        let e = replace_identify(KR6, &names(&["a9"])).unwrap_err();
        assert!(matches!(e, CoreError::UnknownParameter { .. }), "{e}");
        let e = replace_identify("name = 1", &names(&["a1"])).unwrap_err();
        assert!(matches!(e, CoreError::ModelSyntax { .. }), "{e}");
    }
}
