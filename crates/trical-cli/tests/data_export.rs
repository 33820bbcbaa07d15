//! `trical data export|list`: the embedded files are exactly the repository's `data/`, byte
//! for byte — a file added under `data/` and not embedded fails here — and an export never
//! overwrites a changed file without `--force`.

use crate::common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use common::{s, trical};

/// Every file under `dir`, keyed by its `/`-separated path relative to `dir`.
fn walk(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    fn go(root: &Path, dir: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let p = entry.unwrap().path();
            if p.is_dir() {
                go(root, &p, out);
            } else {
                let rel: Vec<String> = p
                    .strip_prefix(root)
                    .unwrap()
                    .components()
                    .map(|c| c.as_os_str().to_string_lossy().into_owned())
                    .collect();
                out.insert(rel.join("/"), std::fs::read(&p).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    go(dir, dir, &mut out);
    out
}

fn repo_data() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data")
}

#[test]
fn export_writes_every_data_file_byte_for_byte() {
    let repo = walk(&repo_data());
    assert!(repo.len() >= 9, "data/ has {} files", repo.len());
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("shipped");
    let (code, stdout, err) = trical(&["data", "export", s(&out)]);
    assert_eq!(code, 0, "{err}");
    let exported = walk(&out);
    let missing: Vec<&String> = repo.keys().filter(|k| !exported.contains_key(*k)).collect();
    assert!(
        missing.is_empty(),
        "files under data/ that the binary does not embed (add them to the table in \
         crates/trical-cli/src/data.rs): {missing:?}"
    );
    let extra: Vec<&String> = exported.keys().filter(|k| !repo.contains_key(*k)).collect();
    assert!(extra.is_empty(), "embedded but not under data/: {extra:?}");
    for (rel, bytes) in &repo {
        assert!(
            exported[rel] == *bytes,
            "{rel}: the exported file differs from data/{rel}"
        );
        assert!(
            stdout.contains(rel.as_str()),
            "{rel} not reported:\n{stdout}"
        );
    }

    // The exported cell file resolves its relative paths to the exported models.
    let cell = trical_io::cell::Cell::read(&out.join("cells").join("thesis-cell.toml")).unwrap();
    trical_io::read_robot(&cell.robot.model).unwrap();
    trical_io::read_artifact(&cell.artifact.file).unwrap();

    // `data list` names every file.
    let (code, list, err) = trical(&["data", "list"]);
    assert_eq!(code, 0, "{err}");
    for rel in repo.keys() {
        assert!(list.contains(rel.as_str()), "{rel} not listed:\n{list}");
    }
}

#[test]
fn export_refuses_to_overwrite_a_changed_file_unless_forced() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path();
    let (code, _, err) = trical(&["data", "export", s(out)]);
    assert_eq!(code, 0, "{err}");
    // Again: identical files are fine.
    let (code, stdout, err) = trical(&["data", "export", s(out)]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("unchanged"), "{stdout}");

    let cell = out.join("cells").join("thesis-cell.toml");
    let robot = out.join("robots").join("kr6-r700-sixx.toml");
    std::fs::write(&cell, "# my cell\n").unwrap();
    std::fs::remove_file(&robot).unwrap();
    let (code, _, err) = trical(&["data", "export", s(out)]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("thesis-cell.toml") && err.contains("--force"),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(&cell).unwrap(), "# my cell\n");
    assert!(
        !robot.exists(),
        "nothing is written when the export is refused"
    );

    let (code, stdout, err) = trical(&["data", "export", "--force", s(out)]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("replaced"), "{stdout}");
    assert_eq!(
        std::fs::read(&cell).unwrap(),
        std::fs::read(repo_data().join("cells").join("thesis-cell.toml")).unwrap()
    );
    assert!(robot.exists());
}
