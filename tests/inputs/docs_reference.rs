//! The reference pages against the code they describe.
//!
//! - `docs/scenarios.md` against the scenario parser (`src/scenario/schema.rs`). The parser's own keys
//!   come from serde: every scenario table is a struct with `deny_unknown_fields`, and feeding
//!   a table an unknown key (`zzz_probe`) makes serde list the fields that table accepts. The
//!   test walks the tables from the top level down (a key is itself a table, or an array of
//!   tables, when the same probe one level deeper draws the same "unknown field" error), and
//!   compares each table's keys with the `| \`key\` |` rows under the page's heading for that
//!   table. A key or table on one side only fails the test.
//! - `docs/cli.md` against the clap parser of the `softreach` binary, read from its `--help`
//!   output: every subcommand has a `## \`softreach NAME\`` section, and the long flags in that
//!   section's table rows are exactly the flags the command accepts (`--help` aside).
//!
//! Both run in well under a second after the build: nothing is solved.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::process::Command;

const PROBE: &str = "zzz_probe";

fn read_doc(name: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("docs")
        .join(name);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// How a key nests: as a table (`key = { ... }`) or as an array of tables (`key = [{ ... }]`).
#[derive(Clone, Copy, Debug)]
enum Nest {
    Table,
    Array,
}

/// Inline TOML that puts `{ zzz_probe = 1 }` at `path`.
fn probe_text(path: &[(String, Nest)]) -> String {
    let mut value = format!("{{ {PROBE} = 1 }}");
    let wrap = |v: String, nest: Nest| match nest {
        Nest::Table => v,
        Nest::Array => format!("[{v}]"),
    };
    if let Some((_, nest)) = path.last() {
        value = wrap(value, *nest);
    }
    // Build from the inside out: path[0] = { path[1] = { ... } }.
    for i in (1..path.len()).rev() {
        let inner = format!("{{ {} = {value} }}", path[i].0);
        value = wrap(inner, path[i - 1].1);
    }
    match path.first() {
        None => format!("{PROBE} = 1\n"),
        Some((k, _)) => format!("{k} = {value}\n"),
    }
}

/// The keys serde says the table at `path` accepts, or None when `path` is not a table there.
fn accepted_keys(path: &[(String, Nest)]) -> Option<BTreeSet<String>> {
    let text = probe_text(path);
    let err = match softreach::scenario::Scenario::parse(&text, None) {
        Ok(_) => panic!("the parser accepted an unknown key:\n{text}"),
        Err(e) => e.to_string(),
    };
    let marker = format!("unknown field `{PROBE}`");
    let at = err.find(&marker)?;
    let rest = &err[at + marker.len()..];
    if rest.contains("there are no fields") {
        return Some(BTreeSet::new());
    }
    let expected = rest
        .split_once("expected")
        .unwrap_or_else(|| panic!("no field list in serde's message: {err}"))
        .1;
    let keys: BTreeSet<String> = expected
        .split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_string)
        .collect();
    assert!(!keys.is_empty(), "no field list in serde's message: {err}");
    Some(keys)
}

/// Every table the parser accepts, by dotted name ("" for the top level), with its keys.
fn parser_tables() -> BTreeMap<String, BTreeSet<String>> {
    let mut out = BTreeMap::new();
    let mut todo: Vec<Vec<(String, Nest)>> = vec![vec![]];
    while let Some(path) = todo.pop() {
        let keys = accepted_keys(&path).expect("a table found by the walk");
        for k in &keys {
            for nest in [Nest::Table, Nest::Array] {
                let mut sub = path.clone();
                sub.push((k.clone(), nest));
                if accepted_keys(&sub).is_some() {
                    todo.push(sub);
                    break;
                }
            }
        }
        let name: Vec<&str> = path.iter().map(|(k, _)| k.as_str()).collect();
        out.insert(name.join("."), keys);
    }
    out
}

/// The page's tables: a `## \`[name]\`` or `## \`[[name]]\`` heading ("## Top level" for the
/// top level) and the `| \`key\` |` rows under it.
fn documented_tables(doc: &str) -> BTreeMap<String, BTreeSet<String>> {
    let mut out: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let mut current: Option<String> = None;
    for line in doc.lines() {
        if let Some(h) = line.strip_prefix("## ") {
            let h = h.trim();
            current = if h == "Top level" {
                Some(String::new())
            } else {
                h.strip_prefix('`')
                    .and_then(|h| h.strip_suffix('`'))
                    .map(|h| h.trim_matches(|c| c == '[' || c == ']').to_string())
            };
            if let Some(c) = &current {
                assert!(
                    out.insert(c.clone(), BTreeSet::new()).is_none(),
                    "docs/scenarios.md documents table `{c}` twice"
                );
            }
            continue;
        }
        if let (Some(c), Some(row)) = (&current, line.strip_prefix("| `")) {
            let key = row.split('`').next().unwrap_or_default().to_string();
            assert!(
                out.get_mut(c).expect("section").insert(key.clone()),
                "docs/scenarios.md documents `{key}` twice in `{c}`"
            );
        }
    }
    out
}

/// Keys on one side only, as readable lines.
fn differences(
    parser: &BTreeMap<String, BTreeSet<String>>,
    doc: &BTreeMap<String, BTreeSet<String>>,
) -> Vec<String> {
    let mut bad = Vec::new();
    let label = |t: &str| {
        if t.is_empty() {
            "the top level".to_string()
        } else {
            format!("[{t}]")
        }
    };
    for (t, keys) in parser {
        match doc.get(t) {
            None => bad.push(format!("table {} is accepted but not documented", label(t))),
            Some(d) => {
                for k in keys.difference(d) {
                    bad.push(format!(
                        "{}: `{k}` is accepted but not documented",
                        label(t)
                    ));
                }
                for k in d.difference(keys) {
                    bad.push(format!(
                        "{}: `{k}` is documented but not accepted",
                        label(t)
                    ));
                }
            }
        }
    }
    for t in doc.keys().filter(|t| !parser.contains_key(*t)) {
        bad.push(format!("table {} is documented but not accepted", label(t)));
    }
    bad
}

#[test]
fn scenario_reference_documents_exactly_the_keys_the_parser_accepts() {
    let parser = parser_tables();
    // The walk must find the nested tables, or it would check nothing below the top level.
    for t in ["", "mesh", "tendon", "tendon.route", "loads.point", "rays"] {
        assert!(
            parser.contains_key(t),
            "the walk missed table `{t}`: {parser:?}"
        );
    }
    assert!(parser["mesh"].contains("generator") && parser["fixed"].contains("box"));
    let doc = documented_tables(&read_doc("scenarios.md"));
    let bad = differences(&parser, &doc);
    assert!(
        bad.is_empty(),
        "docs/scenarios.md and src/scenario/schema.rs disagree:\n{}",
        bad.join("\n")
    );
}

#[test]
fn scenario_check_reports_a_missing_and_an_extra_key() {
    // The comparison itself: a page without `rays.mirror` and with an invented key fails.
    let parser = parser_tables();
    let mut doc = parser.clone();
    doc.get_mut("rays").unwrap().remove("mirror");
    doc.get_mut("mesh").unwrap().insert("colour".into());
    let bad = differences(&parser, &doc);
    assert_eq!(bad.len(), 2, "{bad:?}");
    assert!(
        bad.iter()
            .any(|b| b.contains("`mirror` is accepted but not documented"))
    );
    assert!(
        bad.iter()
            .any(|b| b.contains("`colour` is documented but not accepted"))
    );
}

fn help(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_softreach"))
        .args(args)
        .arg("--help")
        .output()
        .expect("run softreach --help");
    assert!(out.status.success(), "softreach {args:?} --help failed");
    String::from_utf8(out.stdout).expect("UTF-8 help")
}

/// The lines of a clap help section ("Commands:", "Options:").
fn section<'a>(help: &'a str, title: &str) -> Vec<&'a str> {
    help.lines()
        .skip_while(|l| l.trim_end() != title)
        .skip(1)
        .take_while(|l| !l.trim().is_empty())
        .collect()
}

/// Subcommands and, for each, its long flags, from `--help`.
fn cli_tree() -> BTreeMap<String, BTreeSet<String>> {
    let top = help(&[]);
    let commands: Vec<String> = section(&top, "Commands:")
        .iter()
        .filter_map(|l| l.split_whitespace().next())
        .filter(|c| *c != "help")
        .map(str::to_string)
        .collect();
    assert!(commands.len() >= 5, "no commands in:\n{top}");
    let mut tree = BTreeMap::new();
    tree.insert(String::new(), long_flags(&top));
    for c in commands {
        let h = help(&[&c]);
        tree.insert(c, long_flags(&h));
    }
    tree
}

fn long_flags(help: &str) -> BTreeSet<String> {
    section(help, "Options:")
        .iter()
        .filter(|l| l.trim_start().starts_with('-'))
        .filter_map(|l| {
            // "  -o, --out <OUT>  Output folder" or "      --n-z <N_Z>".
            let spec = l.trim_start().split("  ").next()?;
            spec.split([',', ' ', '='])
                .find(|t| t.starts_with("--"))
                .map(str::to_string)
        })
        .filter(|f| f != "--help")
        .collect()
}

/// The page's commands: `## \`softreach NAME\`` (`## \`softreach\`` for the global options) and
/// the long flags in its table rows.
fn documented_cli(doc: &str) -> BTreeMap<String, BTreeSet<String>> {
    let mut out: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let mut current: Option<String> = None;
    for line in doc.lines() {
        if let Some(h) = line.strip_prefix("## ") {
            current = h
                .trim()
                .strip_prefix("`softreach")
                .and_then(|r| r.strip_suffix('`'))
                .map(|r| r.trim().to_string());
            if let Some(c) = &current {
                assert!(
                    out.insert(c.clone(), BTreeSet::new()).is_none(),
                    "docs/cli.md documents `softreach {c}` twice"
                );
            }
            continue;
        }
        if let (Some(c), true) = (&current, line.starts_with("| `")) {
            let first = line.split('|').nth(1).unwrap_or_default();
            for f in first.split('`').skip(1).step_by(2) {
                if let Some(flag) = f.split_whitespace().next().filter(|f| f.starts_with("--")) {
                    out.get_mut(c).expect("section").insert(flag.to_string());
                }
            }
        }
    }
    for flags in out.values_mut() {
        flags.remove("--help");
    }
    out
}

#[test]
fn cli_reference_documents_exactly_the_commands_and_flags_of_the_parser() {
    let tree = cli_tree();
    assert!(tree["boundary"].contains("--n-z") && tree["boundary"].contains("--out"));
    let doc = documented_cli(&read_doc("cli.md"));
    let mut bad = Vec::new();
    let name = |c: &str| {
        if c.is_empty() {
            "softreach".into()
        } else {
            format!("softreach {c}")
        }
    };
    for (c, flags) in &tree {
        match doc.get(c) {
            None => bad.push(format!("`{}` exists but is not documented", name(c))),
            Some(d) => {
                for f in flags.difference(d) {
                    bad.push(format!("`{} {f}` exists but is not documented", name(c)));
                }
                for f in d.difference(flags) {
                    bad.push(format!(
                        "`{} {f}` is documented but does not exist",
                        name(c)
                    ));
                }
            }
        }
    }
    for c in doc.keys().filter(|c| !tree.contains_key(*c)) {
        bad.push(format!("`{}` is documented but does not exist", name(c)));
    }
    assert!(
        bad.is_empty(),
        "docs/cli.md and the clap parser disagree:\n{}",
        bad.join("\n")
    );
}
