//! Every relative link in the project's Markdown pages leads somewhere: the file exists, and
//! an anchor (`page.md#section`) names a heading of that page, spelled as the forges spell
//! heading anchors (lower case; letters, digits, `-`, `_` and spaces kept, spaces turned into
//! `-`, other characters dropped; a repeated heading gets `-1`, `-2`, …). Pages move (the
//! dated measurements went from `docs/benchmarks.md` to `docs/notes/`); this keeps the links
//! honest.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// The Markdown pages checked: the top-level ones, `docs/` (with `docs/notes/`) and `python/`.
fn pages() -> Vec<PathBuf> {
    let root = Path::new(ROOT);
    let mut out = Vec::new();
    let mut dirs = vec![root.join("docs"), root.join("python")];
    for f in std::fs::read_dir(root).unwrap() {
        let p = f.unwrap().path();
        if p.extension().is_some_and(|e| e == "md") {
            out.push(p);
        }
    }
    while let Some(d) = dirs.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for f in entries {
            let p = f.unwrap().path();
            let name = p.file_name().unwrap().to_string_lossy().to_string();
            if p.is_dir() {
                // Built or installed trees are not the project's pages.
                if !name.starts_with('.') && name != "target" && name != "node_modules" {
                    dirs.push(p);
                }
            } else if name.ends_with(".md") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// The lines outside fenced code blocks, numbered from 1.
fn prose(text: &str) -> Vec<(usize, &str)> {
    let mut fenced = false;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if !fenced {
            out.push((i + 1, line));
        }
    }
    out
}

/// A heading's anchor, as the forges make it.
fn slug(heading: &str) -> String {
    // Links and code spans in a heading count by their text.
    let mut text = String::new();
    let mut rest = heading;
    while let Some(i) = rest.find("](") {
        let Some(j) = rest[i..].find(')') else { break };
        text.push_str(&rest[..i].replace('[', ""));
        rest = &rest[i + j + 1..];
    }
    text.push_str(rest);
    text.trim()
        .to_lowercase()
        .chars()
        .filter(|&c| c.is_alphanumeric() || c == '-' || c == '_' || c == ' ')
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

fn anchors(text: &str) -> BTreeSet<String> {
    let mut seen: Vec<String> = Vec::new();
    let mut out = BTreeSet::new();
    for (_, line) in prose(text) {
        let hashes = line.chars().take_while(|&c| c == '#').count();
        if (1..=6).contains(&hashes) && line[hashes..].starts_with(' ') {
            let s = slug(&line[hashes..]);
            let n = seen.iter().filter(|t| **t == s).count();
            out.insert(if n == 0 {
                s.clone()
            } else {
                format!("{s}-{n}")
            });
            seen.push(s);
        }
    }
    out
}

/// The targets of the inline links `](target)` on a line (not inside code spans).
fn targets(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut in_code = false;
    let b = line.as_bytes();
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'`' {
            in_code = !in_code;
        } else if !in_code
            && b[i] == b']'
            && b.get(i + 1) == Some(&b'(')
            && let Some(j) = line[i + 2..].find(')')
        {
            let t = &line[i + 2..i + 2 + j];
            if !t.contains(char::is_whitespace) {
                out.push(t.to_string());
            }
            i += 2 + j;
        }
        i += 1;
    }
    out
}

fn broken_links() -> Vec<String> {
    let root = Path::new(ROOT);
    let mut bad = Vec::new();
    for page in pages() {
        let text = std::fs::read_to_string(&page).unwrap();
        let shown = page.strip_prefix(root).unwrap().display().to_string();
        for (n, line) in prose(&text) {
            for t in targets(line) {
                if t.contains("://") || t.starts_with("mailto:") {
                    continue;
                }
                let (path, anchor) = t.split_once('#').unwrap_or((&t, ""));
                let file = if path.is_empty() {
                    page.clone()
                } else {
                    page.parent().unwrap().join(path)
                };
                if !file.exists() {
                    bad.push(format!("{shown}:{n}: `{t}`: no file {}", file.display()));
                    continue;
                }
                if !anchor.is_empty()
                    && file.extension().is_some_and(|e| e == "md")
                    && !anchors(&std::fs::read_to_string(&file).unwrap()).contains(anchor)
                {
                    bad.push(format!("{shown}:{n}: `{t}`: no heading with that anchor"));
                }
            }
        }
    }
    bad
}

#[test]
fn anchors_follow_the_forges_spelling() {
    assert_eq!(
        slug(" Paper trunk: the default sweep (`make demo`)"),
        "paper-trunk-the-default-sweep-make-demo"
    );
    assert_eq!(
        slug(" Soft SOFA trunk: a 12 × 3 boundary"),
        "soft-sofa-trunk-a-12--3-boundary"
    );
    assert_eq!(
        slug(" [`softreach boundary`](cli.md)"),
        "softreach-boundary"
    );
    let a = anchors("# A\n## Notes\n```\n# not a heading\n```\n## Notes\n");
    assert_eq!(
        a,
        ["a", "notes", "notes-1"]
            .map(String::from)
            .into_iter()
            .collect()
    );
    assert_eq!(
        targets("see [x](a.md#b), `[y](not.md)` and [z](https://e.org)"),
        vec!["a.md#b".to_string(), "https://e.org".to_string()]
    );
}

#[test]
fn every_relative_link_in_the_docs_leads_to_a_file_and_heading() {
    let bad = broken_links();
    assert!(bad.is_empty(), "broken links:\n{}", bad.join("\n"));
}
