//! `softreach --version`: the package version, the model revision and the Ipopt version the
//! binary was built against, on one line, and the package version has its entry in
//! `CHANGELOG.md`.
//!
//! Reference: `Cargo.toml` (`version`, seen here as `CARGO_PKG_VERSION`), `MODEL_REVISION`, build.rs (Ipopt's
//! version from `pkg-config --modversion ipopt`, read back through
//! `softreach::nlp::ipopt::ipopt_version`) and the changelog's `## [x.y.z] - date` headings.

use softreach::nlp::ipopt::ipopt_version;
use std::path::Path;
use std::process::Command;

#[test]
fn version_names_softreach_and_ipopt() {
    let out = Command::new(env!("CARGO_BIN_EXE_softreach"))
        .arg("--version")
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    let text = String::from_utf8(out.stdout).unwrap();
    let ipopt = ipopt_version();
    assert!(ipopt.starts_with("3."), "Ipopt version {ipopt:?}");
    assert_eq!(
        text,
        format!(
            "softreach {}, model revision {} (Ipopt {ipopt})\n",
            env!("CARGO_PKG_VERSION"),
            softreach::MODEL_REVISION
        )
    );
    // `-V` is the same.
    let short = Command::new(env!("CARGO_BIN_EXE_softreach"))
        .arg("-V")
        .output()
        .unwrap();
    assert_eq!(String::from_utf8(short.stdout).unwrap(), text);
}

#[test]
fn changelog_has_an_entry_for_this_version() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("CHANGELOG.md");
    let text = std::fs::read_to_string(&path).unwrap();
    let heading = format!("## [{}] - ", env!("CARGO_PKG_VERSION"));
    assert!(
        text.lines().any(|l| l.starts_with(&heading)),
        "{} has no line starting with {heading:?}",
        path.display()
    );
    assert!(text.contains("## [Unreleased]"), "no Unreleased section");
}
