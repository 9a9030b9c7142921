//! The library's layers, read from its source: each top-level module imports only modules of
//! lower layers (docs/design.md), and the files of `fem` and `statics` import each other
//! without circles.
//!
//! The reading is textual: a path `crate::m::...` (or `crate::{m, ...}`) outside comments and
//! before a file's `#[cfg(test)]` is a dependency on `m`; inside a module, `super::f` and
//! `crate::m::f` are dependencies on its file `f`. Unit tests may use anything.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The layers, lowest first. A module may use modules of lower layers only.
const LAYERS: &[&[&str]] = &[
    &["error", "Error", "Result"],
    &["stop", "cores", "version_key", "MODEL_REVISION"],
    &["mesh"],
    &["actuation", "io"],
    &["fem"],
    &["statics"],
    &["scenario", "nlp"],
    &["forward", "convergence"],
    &["workspace"],
    &["report"],
];

/// Imports that break the layers today, each with what removes it. The test fails
/// when one of them goes, so that this list stays true. (Empty since the report moved above
/// `forward` and `workspace`, and `forward` stopped importing `workspace`.)
const KNOWN: &[(&str, &str, &str)] = &[];

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The code lines of a file before its unit tests, comments removed.
fn code_lines(path: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut out = Vec::new();
    for line in text.lines() {
        let t = line.trim();
        if t.starts_with("#[cfg(test)]") {
            break;
        }
        let code = match t.find("//") {
            Some(i) => &t[..i],
            None => t,
        };
        out.push(code.to_string());
    }
    out
}

/// The identifiers that follow `prefix` in `line`: `prefix::a`, or each `a` of
/// `prefix::{a, b::c, ...}` (one level of braces).
fn after(line: &str, prefix: &str) -> Vec<String> {
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect()
    };
    let mut out = Vec::new();
    let pat = format!("{prefix}::");
    let mut rest = line;
    while let Some(i) = rest.find(&pat) {
        // `prefix` must start an identifier path (not `foo_crate::`).
        let before = rest[..i].chars().last();
        rest = &rest[i + pat.len()..];
        if before.is_some_and(|c| c.is_ascii_alphanumeric() || c == '_') {
            continue;
        }
        if let Some(inner) = rest.strip_prefix('{') {
            let end = inner.find('}').unwrap_or(inner.len());
            for part in inner[..end].split(',') {
                let id = ident(part.trim());
                if !id.is_empty() {
                    out.push(id);
                }
            }
        } else {
            let id = ident(rest);
            if !id.is_empty() {
                out.push(id);
            }
        }
    }
    out
}

/// Top-level module of a file under `src/` (None for the crate root and the binary).
fn top_module(rel: &Path) -> Option<String> {
    let first = rel.components().next()?.as_os_str().to_str()?.to_string();
    let name = first.trim_end_matches(".rs").to_string();
    (!matches!(name.as_str(), "lib" | "main" | "cli")).then_some(name)
}

#[test]
fn every_module_imports_only_lower_layers() {
    let layer: BTreeMap<&str, usize> = LAYERS
        .iter()
        .enumerate()
        .flat_map(|(i, ms)| ms.iter().map(move |m| (*m, i)))
        .collect();
    let mut files = Vec::new();
    rust_files(&src(), &mut files);
    files.sort();
    let mut found: BTreeMap<(String, String), Vec<String>> = BTreeMap::new();
    for path in &files {
        let rel = path.strip_prefix(src()).unwrap();
        let Some(from) = top_module(rel) else {
            continue;
        };
        let from_layer = *layer
            .get(from.as_str())
            .unwrap_or_else(|| panic!("src/{}: module {from} has no layer", rel.display()));
        for (i, line) in code_lines(path).iter().enumerate() {
            for to in after(line, "crate") {
                if to == from || to == "self" {
                    continue;
                }
                let to_layer = *layer
                    .get(to.as_str())
                    .unwrap_or_else(|| panic!("src/{}: module {to} has no layer", rel.display()));
                if to_layer >= from_layer {
                    found
                        .entry((from.clone(), to.clone()))
                        .or_default()
                        .push(format!("src/{}:{}", rel.display(), i + 1));
                }
            }
        }
    }
    let known: BTreeSet<(String, String)> = KNOWN
        .iter()
        .map(|(a, b, _)| (a.to_string(), b.to_string()))
        .collect();
    let new: Vec<String> = found
        .iter()
        .filter(|(k, _)| !known.contains(*k))
        .map(|((a, b), at)| {
            format!(
                "{a} imports {b} (a layer not below it) at {}",
                at.join(", ")
            )
        })
        .collect();
    assert!(
        new.is_empty(),
        "imports against the layers:\n{}",
        new.join("\n")
    );
    let gone: Vec<String> = KNOWN
        .iter()
        .filter(|(a, b, _)| !found.contains_key(&(a.to_string(), b.to_string())))
        .map(|(a, b, why)| format!("{a} → {b} ({why})"))
        .collect();
    assert!(
        gone.is_empty(),
        "these known breaks are gone; remove them from KNOWN:\n{}",
        gone.join("\n")
    );
}

/// The files of module `m` (`src/m/...`) and the files of `m` each one imports.
fn file_graph(m: &str) -> BTreeMap<String, BTreeSet<String>> {
    let dir = src().join(m);
    let mut files = Vec::new();
    rust_files(&dir, &mut files);
    // A file's name within the module: `model` for src/m/model.rs, `material` for
    // src/m/material/mod.rs and src/m/material/*.rs alike (a submodule counts as one).
    let name = |p: &Path| -> String {
        let rel = p.strip_prefix(&dir).unwrap();
        let first = rel
            .components()
            .next()
            .unwrap()
            .as_os_str()
            .to_str()
            .unwrap();
        first.trim_end_matches(".rs").to_string()
    };
    let names: BTreeSet<String> = files.iter().map(|p| name(p)).collect();
    let mut graph = BTreeMap::new();
    for p in &files {
        let me = name(p);
        if me == "mod" {
            continue;
        }
        let nested = p.parent() != Some(dir.as_path());
        let mut deps = BTreeSet::new();
        for line in code_lines(p) {
            let mut targets = after(&line, &format!("crate::{m}"));
            // `super::` of a file directly in the module names a sibling file; inside a
            // submodule folder it names the submodule's own files.
            if !nested {
                targets.extend(after(&line, "super"));
            }
            for t in targets {
                if t != me && names.contains(&t) && t != "mod" {
                    deps.insert(t);
                }
            }
        }
        graph.entry(me).or_insert_with(BTreeSet::new).extend(deps);
    }
    graph
}

/// A circle in `graph`, if there is one (as the list of files along it).
fn circle(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        n: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        path: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(n.to_string(), 1);
        path.push(n.to_string());
        for d in graph.get(n).into_iter().flatten() {
            match state.get(d.as_str()).copied().unwrap_or(0) {
                1 => {
                    let start = path.iter().position(|x| x == d).unwrap();
                    let mut c = path[start..].to_vec();
                    c.push(d.clone());
                    return Some(c);
                }
                0 => {
                    if let Some(c) = visit(d, graph, state, path) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        path.pop();
        state.insert(n.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for n in graph.keys() {
        if state.get(n.as_str()).copied().unwrap_or(0) == 0
            && let Some(c) = visit(n, graph, &mut state, &mut Vec::new())
        {
            return Some(c);
        }
    }
    None
}

#[test]
fn fem_and_statics_files_import_without_circles() {
    for m in ["fem", "statics"] {
        let g = file_graph(m);
        assert!(g.len() > 3, "{m}: read only {} files", g.len());
        if let Some(c) = circle(&g) {
            panic!("src/{m}: its files import in a circle: {}", c.join(" → "));
        }
    }
}

#[test]
fn the_reader_sees_imports_and_circles() {
    assert_eq!(after("use crate::fem::model::FeModel;", "crate"), ["fem"]);
    assert_eq!(
        after("use crate::{error::Error, stop};", "crate"),
        ["error", "stop"]
    );
    assert!(after("use foo_crate::x;", "crate").is_empty());
    assert_eq!(after("use super::linear::X;", "super"), ["linear"]);
    let g: BTreeMap<String, BTreeSet<String>> = [
        ("a", vec!["b"]),
        ("b", vec!["c"]),
        ("c", vec!["a"]),
        ("d", vec![]),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v.into_iter().map(String::from).collect()))
    .collect();
    assert_eq!(circle(&g).unwrap(), ["a", "b", "c", "a"]);
    let mut acyclic = g.clone();
    acyclic.get_mut("c").unwrap().clear();
    assert!(circle(&acyclic).is_none());
}
