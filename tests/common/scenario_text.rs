//! Helpers for the tests that edit a scenario's TOML text and check where errors point.

use std::path::PathBuf;

/// `base` with the first line starting with `key =` inside `[table]` replaced by `line`.
pub fn replace_key(base: &str, table: &str, key: &str, line: &str) -> String {
    let mut in_table = false;
    let mut done = false;
    let mut out = String::new();
    for l in base.lines() {
        if l.starts_with('[') {
            in_table = l.trim_matches(['[', ']']) == table;
        }
        if in_table && !done && l.starts_with(&format!("{key} =")) {
            out.push_str(line);
            done = true;
        } else {
            out.push_str(l);
        }
        out.push('\n');
    }
    assert!(done, "no `{key}` in [{table}]");
    out
}

/// 1-based (line, column) of the first occurrence of `needle` in `text`.
pub fn position(text: &str, needle: &str) -> (usize, usize) {
    let at = text
        .find(needle)
        .unwrap_or_else(|| panic!("`{needle}` not in the text"));
    let before = &text[..at];
    (
        before.matches('\n').count() + 1,
        before.rsplit('\n').next().unwrap().chars().count() + 1,
    )
}

/// A fresh folder `softreach-<prefix>-<pid>-<name>-<nanos>` under the system temp dir.
pub fn temp_dir(prefix: &str, name: &str) -> PathBuf {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos();
    let dir = std::env::temp_dir().join(format!(
        "softreach-{prefix}-{}-{name}-{nanos}",
        std::process::id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}
