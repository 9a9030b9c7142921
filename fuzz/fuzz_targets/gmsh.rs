//! cargo-fuzz target: `entry::gmsh` on arbitrary bytes (see `fuzz/entry.rs`).
#![no_main]

#[path = "../entry.rs"]
#[allow(dead_code)]
mod entry;

libfuzzer_sys::fuzz_target!(|data: &[u8]| entry::gmsh(data));
