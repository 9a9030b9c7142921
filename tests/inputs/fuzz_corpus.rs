//! Replays the committed fuzz corpus: no input may panic, hang or take long.
//!
//! Reference: issue 5 ("no input may panic") and the cargo-fuzz targets in `fuzz/`, whose entry
//! points (`fuzz/entry.rs`) this test includes, so both run exactly the same code.
//! Inputs: every file of `tests/corpus/scenario/`, `tests/corpus/gmsh/` and `tests/corpus/vtk/`:
//! hand-made nasty inputs (`tests/corpus/make_corpus.py`: truncations, huge counts, NaN
//! coordinates, negative indices, deeply nested TOML, ...) and inputs the fuzzers found.
//! Checks: each call returns without a panic (`catch_unwind`) within 2 s; the whole replay within
//! 20 s. Runs on a thread with a 2 MiB stack, a quarter of the fuzzers' main thread.

use std::path::Path;
use std::time::{Duration, Instant};

#[path = "../../fuzz/entry.rs"]
#[allow(dead_code)]
mod entry;

const PER_INPUT: Duration = Duration::from_secs(2);

fn replay(kind: &str, run: fn(&[u8])) -> usize {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/corpus")
        .join(kind);
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    assert!(files.len() >= 10, "{}: too few inputs", dir.display());
    let mut failures = Vec::new();
    for path in &files {
        let data = std::fs::read(path).unwrap();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let t0 = Instant::now();
        let outcome = std::thread::Builder::new()
            .stack_size(2 << 20)
            .spawn(move || std::panic::catch_unwind(|| run(&data)).is_ok())
            .unwrap()
            .join()
            .unwrap_or(false);
        let took = t0.elapsed();
        if !outcome {
            failures.push(format!("{kind}/{name}: panicked"));
        } else if took > PER_INPUT {
            failures.push(format!("{kind}/{name}: took {took:.2?}"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    files.len()
}

#[test]
fn corpus_replays_without_panics() {
    let t0 = Instant::now();
    let n = replay("scenario", entry::scenario)
        + replay("gmsh", entry::gmsh)
        + replay("vtk", entry::vtk);
    let took = t0.elapsed();
    println!("{n} inputs in {took:.2?}");
    assert!(took < Duration::from_secs(20), "replay took {took:.2?}");
}
