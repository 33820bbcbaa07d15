//! The shipped data files, embedded in the binary, and `trical data list|export`.
//!
//! Everything under the repository's `data/` is compiled in with `include_str!` (the
//! test `tests/data_export.rs` fails when a file there is not), so the binary needs no
//! files next to it: `trical demo` reads these, and `trical data export DIR` writes them
//! out with the same layout (`DIR/cells/thesis-cell.toml` finds `../robots/…`). The HTML
//! report is code (`trical_io::report_html`), so it is in the binary too.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use serde_json::json;

/// One embedded file.
#[derive(Debug, Clone, Copy)]
pub struct Embedded {
    /// Path relative to `data/`, `/`-separated.
    pub path: &'static str,
    /// What it is.
    pub about: &'static str,
    /// The file, byte for byte.
    pub text: &'static str,
}

macro_rules! embed {
    ($($name:ident = $path:literal, $about:literal;)*) => {
        $(
            #[doc = concat!("`data/", $path, "`: ", $about, ".")]
            pub const $name: &str = include_str!(concat!("../../../data/", $path));
        )*
        /// Every embedded file, in `data list` order.
        pub const FILES: &[Embedded] = &[$(Embedded { path: $path, about: $about, text: $name }),*];
    };
}

embed! {
    NOMINAL_ROBOT = "robots/kr6-r700-sixx.toml",
        "KR6 R700 sixx, nominal model (thesis Table 3.1/5.1)";
    THESIS_ROBOT = "robots/kr6-r700-sixx-thesis.toml",
        "KR6 R700 sixx, the thesis' identified model (Table 5.1)";
    KUKA_KR6_R900 = "robots/kuka-kr6-r900-sixx.toml",
        "KUKA KR6 R900 sixx, nominal model imported from its ROS-Industrial URDF";
    KUKA_KR10_R1100 = "robots/kuka-kr10-r1100-sixx.toml",
        "KUKA KR10 R1100 sixx, nominal model imported from its ROS-Industrial URDF";
    KUKA_KR16_2 = "robots/kuka-kr16-2.toml",
        "KUKA KR16-2, nominal model imported from its ROS-Industrial URDF";
    KUKA_KR210_L150 = "robots/kuka-kr210-l150.toml",
        "KUKA KR210 L150, nominal model imported from its ROS-Industrial URDF";
    ABB_IRB2400 = "robots/abb-irb2400.toml",
        "ABB IRB 2400, nominal model imported from its ROS-Industrial URDF";
    ABB_IRB6640 = "robots/abb-irb6640.toml",
        "ABB IRB 6640, nominal model imported from its ROS-Industrial URDF";
    FANUC_LRMATE200ID = "robots/fanuc-lrmate200id.toml",
        "Fanuc LR Mate 200iD, nominal model imported from its ROS-Industrial URDF";
    FANUC_M10IA = "robots/fanuc-m10ia.toml",
        "Fanuc M-10iA, nominal model imported from its ROS-Industrial URDF";
    FANUC_M20IA = "robots/fanuc-m20ia.toml",
        "Fanuc M-20iA, nominal model imported from its ROS-Industrial URDF";
    FANUC_CR7IA = "robots/fanuc-cr7ia.toml",
        "Fanuc CR-7iA, nominal model imported from its ROS-Industrial URDF";
    UR5 = "robots/ur5.toml",
        "Universal Robots UR5, nominal model imported from its ROS-Industrial URDF";
    UR5E = "robots/ur5e.toml",
        "Universal Robots UR5e, nominal model imported from its ROS-Industrial URDF";
    UR10E = "robots/ur10e.toml",
        "Universal Robots UR10e, nominal model imported from its ROS-Industrial URDF";
    THESIS_ARTIFACT = "artifacts/thesis-4ball.toml",
        "the thesis' 4-ball artifact (Table 2.1)";
    THESIS_CELL = "cells/thesis-cell.toml",
        "the thesis' cell: robot, probe, centring, collision model";
    KRL_INSTALL = "krl/INSTALL.md",
        "how to install the KRL program on the controller";
    KRL_SRC = "krl/trical.src",
        "the KRL program trical drives over KUKAVARPROXY";
    KRL_DAT = "krl/trical.dat",
        "its data list";
    KRL_GLOBALS = "krl/config_globals.dat",
        "the global variables to add to $config.dat";
    THESIS_TABLES = "reference/thesis-tables.toml",
        "the thesis' published numbers, re-typed";
    THESIS_ERRORS = "sim/thesis-errors.toml",
        "the simulated thesis cell's error model, fitted on the laser-tracker row";
    FOXGLOVE_LAYOUT = "foxglove/trical.json",
        "a Foxglove layout for `trical measure --live` and session.mcap: indicators, 3D, progress, events";
}

/// Arguments of `trical data`.
#[derive(Debug, clap::Subcommand)]
pub enum DataCmd {
    /// List the embedded files (paths relative to the export folder).
    List,
    /// Write the embedded files into DIR, with the layout of the repository's `data/`.
    Export(ExportArgs),
}

/// Arguments of `trical data export`.
#[derive(Debug, clap::Args)]
pub struct ExportArgs {
    /// Folder to write into (created if needed).
    #[arg(value_name = "DIR")]
    dir: PathBuf,
    /// Overwrite files that exist with different content.
    #[arg(long)]
    force: bool,
}

/// Run `trical data …`; `json`: one JSON document on stdout instead of text.
pub fn run(c: &DataCmd, json: bool) -> anyhow::Result<()> {
    match c {
        DataCmd::List if json => {
            let files: Vec<_> = FILES
                .iter()
                .map(|f| json!({"path": f.path, "bytes": f.text.len(), "about": f.about}))
                .collect();
            crate::output::json_line(&json!({
                "files": files,
                "report_template": "built in (code, not a data file)",
            }))
        }
        DataCmd::List => {
            let mut text = String::new();
            for f in FILES {
                text += &format!("{:<36} {:>7} B  {}\n", f.path, f.text.len(), f.about);
            }
            text += "(the HTML report template is code in the binary, not a data file)\n";
            crate::output::text(&text)
        }
        DataCmd::Export(a) => {
            let done = export(&a.dir, a.force)?;
            if json {
                let files: Vec<_> = done
                    .iter()
                    .map(|(p, status)| json!({"path": p.display().to_string(), "status": status}))
                    .collect();
                crate::output::json_line(&json!({
                    "dir": a.dir.display().to_string(),
                    "files": files,
                }))
            } else {
                let text: String = done
                    .iter()
                    .map(|(p, status)| format!("{status:<9} {}\n", p.display()))
                    .collect();
                crate::output::text(&text)
            }
        }
    }
}

/// `robots/x.toml` under `dir`, joined component by component (portable separators).
fn target(dir: &Path, rel: &str) -> PathBuf {
    rel.split('/').fold(dir.to_path_buf(), |p, c| p.join(c))
}

/// Write every embedded file under `dir`. Nothing is written when a file exists with
/// other content and `force` is off; the error names every such file. Returns each path
/// with `written`, `unchanged` or `replaced`.
pub fn export(dir: &Path, force: bool) -> anyhow::Result<Vec<(PathBuf, &'static str)>> {
    let mut plan = Vec::with_capacity(FILES.len());
    let mut conflicts = Vec::new();
    for f in FILES {
        let path = target(dir, f.path);
        let status = match std::fs::read(&path) {
            Ok(old) if old == f.text.as_bytes() => "unchanged",
            Ok(_) => {
                conflicts.push(path.display().to_string());
                "replaced"
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => "written",
            Err(e) => {
                return Err(e).with_context(|| format!("{}: cannot read", path.display()));
            }
        };
        plan.push((path, status, f.text));
    }
    if !conflicts.is_empty() && !force {
        bail!(
            "refusing to overwrite {} with content other than the embedded one \
             (nothing written; --force overwrites): {}",
            if conflicts.len() == 1 {
                "1 file".to_string()
            } else {
                format!("{} files", conflicts.len())
            },
            conflicts.join(", ")
        );
    }
    let mut done = Vec::with_capacity(plan.len());
    for (path, status, text) in plan {
        if status != "unchanged" {
            if let Some(parent) = path.parent() {
                std::fs::create_dir_all(parent)
                    .with_context(|| format!("{}: cannot create the folder", parent.display()))?;
            }
            trical_io::write_atomic(&path, text.as_bytes())?;
        }
        done.push((path, status));
    }
    Ok(done)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_are_relative_unique_and_slash_separated() {
        let mut seen = std::collections::BTreeSet::new();
        for f in FILES {
            assert!(
                !f.path.starts_with('/') && !f.path.contains('\\'),
                "{}",
                f.path
            );
            assert!(!f.path.split('/').any(|c| c == ".." || c.is_empty()));
            assert!(seen.insert(f.path), "{} twice", f.path);
            assert!(!f.text.is_empty(), "{}", f.path);
        }
    }
}
