//! cargo-fuzz target: `entry::vtk` on arbitrary bytes (see `fuzz/entry.rs`).
#![no_main]

#[path = "../entry.rs"]
#[allow(dead_code)]
mod entry;

libfuzzer_sys::fuzz_target!(|data: &[u8]| entry::vtk(data));
