//! Exports `dmumps_c` from the extension (see `exports.map` and vendor-notes.md), as the
//! library's build script does for its own binaries with `--export-dynamic-symbol`.

fn main() {
    let map = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("exports.map");
    println!("cargo:rerun-if-changed={}", map.display());
    println!(
        "cargo:rustc-cdylib-link-arg=-Wl,--version-script={}",
        map.display()
    );
}
