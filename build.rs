//! Two jobs:
//! - records the Ipopt version for `softreach::nlp::ipopt::ipopt_version()` (Ipopt 3.11 has no
//!   version API). Never fails: without pkg-config or Ipopt's .pc file the version is "unknown";
//! - compiles `csrc/mumps_hook.c`, the `dmumps_c` entry point through which Ipopt's KKT systems
//!   of ray problems reach the structured solver in `src/nlp/ipopt/kkt/` (`hook.rs` receives
//!   them), and exports that symbol from this package's binaries, tests, examples and benches so
//!   that the dynamic linker binds Ipopt's calls to it (see vendor-notes.md, "Structured KKT
//!   solver").

use std::process::Command;

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-env-changed=PKG_CONFIG_PATH");
    let version = Command::new("pkg-config")
        .args(["--modversion", "ipopt"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty() && !s.contains(char::is_whitespace))
        .unwrap_or_else(|| "unknown".to_string());
    println!("cargo:rustc-env=SOFTREACH_IPOPT_VERSION={version}");

    println!("cargo:rerun-if-changed=csrc/mumps_hook.c");
    cc::Build::new()
        .file("csrc/mumps_hook.c")
        .include("/usr/include")
        .warnings(true)
        .extra_warnings(true)
        .compile("softreach_mumps_hook");
    println!("cargo:rustc-link-lib=dl");
    println!("cargo:rustc-link-arg=-Wl,--export-dynamic-symbol=dmumps_c");
}
