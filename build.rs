//! Records the Ipopt version for `softreach::nlp::ipopt::ipopt_version()` (Ipopt 3.11 has no
//! version API). Never fails: without pkg-config or Ipopt's .pc file the version is "unknown".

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
}
