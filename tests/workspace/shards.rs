//! Sharded sweeps (`boundary --shard I/N` + `merge`, and `boundary --jobs N`): the merged
//! boundary is the same for any number of shards, and bad merges are refused. Every shard
//! solves the same seeds (here only the two ends of the tension range, so that the merge's
//! neighbour pass has points to improve), and the merged boundary is certified.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::common;
use common::ARC;

fn exe() -> &'static str {
    env!("CARGO_BIN_EXE_softreach")
}

fn run(args: &[&str]) -> (i32, String) {
    let out = Command::new(exe()).args(args).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The rows without the wall-time column.
fn rows(dir: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(dir.join("boundary.csv")).unwrap();
    let wall = text
        .lines()
        .next()
        .and_then(|h| h.split(',').position(|c| c == "wall_seconds"))
        .expect("a wall_seconds column");
    text.lines()
        .map(|l| {
            let mut f: Vec<&str> = l.split(',').collect();
            f.remove(wall);
            f.join(",")
        })
        .collect()
}

#[test]
#[ignore = "long: arc sweeps through the CLI with --jobs and --shard, with both ray solvers"]
fn jobs_and_shards_give_the_same_boundary_for_any_count() {
    let base = std::env::temp_dir().join(format!("softreach-shards-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    std::fs::create_dir_all(&base).unwrap();
    let scenario = base.join("arc.toml");
    // Three great circles, so three shards have work.
    std::fs::write(&scenario, ARC.replace("n_x = 2", "n_x = 3\nseed_nd = 2")).unwrap();
    let sc = scenario.to_str().unwrap();
    for solver in ["full", "reduced"] {
        let mut outputs: Vec<PathBuf> = Vec::new();
        for jobs in [1, 3] {
            let d = base.join(format!("{solver}-jobs{jobs}"));
            let (code, err) = run(&[
                "boundary",
                sc,
                "-o",
                d.to_str().unwrap(),
                "--solver",
                solver,
                "--jobs",
                &jobs.to_string(),
            ]);
            assert_eq!(code, 0, "{err}");
            assert!(!d.join("shards").exists(), "worker folders are removed");
            outputs.push(d);
        }
        // By hand: two shards, merged in reverse order.
        let s: Vec<PathBuf> = (0..2)
            .map(|k| base.join(format!("{solver}-s{k}")))
            .collect();
        for (k, d) in s.iter().enumerate() {
            let (code, err) = run(&[
                "boundary",
                sc,
                "-o",
                d.to_str().unwrap(),
                "--solver",
                solver,
                "--shard",
                &format!("{k}/2"),
            ]);
            assert_eq!(code, 0, "{err}");
        }
        let merged = base.join(format!("{solver}-merged"));
        let (code, err) = run(&[
            "merge",
            s[1].to_str().unwrap(),
            s[0].to_str().unwrap(),
            "-o",
            merged.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{err}");
        outputs.push(merged);
        let reference = rows(&outputs[0]);
        let summary = std::fs::read_to_string(outputs[0].join("summary.json")).unwrap();
        assert!(summary.contains("\"gaps\": "), "{summary}");
        assert!(
            !summary.contains("\"gaps\": 0,"),
            "the arc has gaps to fill: {summary}"
        );
        assert_eq!(reference.len(), 1 + 48 + 5 * reference_gaps(&summary));
        let v: serde_json::Value = serde_json::from_str(&summary).unwrap();
        assert_eq!(v["certificate"]["violations"], 0, "{summary}");
        assert_eq!(v["seeding"]["seeds"], 2, "{summary}");
        // The shards' seed re-solves are in their rows; the merge's pass in its counters.
        let won = reference
            .iter()
            .filter(|r| r.contains(",seed,") || r.contains(",neighbour,"))
            .count();
        assert!(won > 0, "seeds or the pass must have improved a point");
        for o in &outputs[1..] {
            assert_eq!(rows(o), reference, "{solver}: {} differs", o.display());
        }
        // A merge with a shard missing, or twice, is refused.
        let (code, err) = run(&[
            "merge",
            s[0].to_str().unwrap(),
            "-o",
            base.join("x").to_str().unwrap(),
        ]);
        assert_eq!(code, 2);
        assert!(err.contains("missing"), "{err}");
        let (code, err) = run(&[
            "merge",
            s[0].to_str().unwrap(),
            s[0].to_str().unwrap(),
            "-o",
            base.join("x").to_str().unwrap(),
        ]);
        assert_eq!(code, 2);
        assert!(err.contains("twice"), "{err}");
    }
    let (code, err) = run(&[
        "boundary",
        sc,
        "-o",
        base.join("y").to_str().unwrap(),
        "--shard",
        "2/2",
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("--shard 2/2"), "{err}");
    std::fs::remove_dir_all(&base).ok();
}

fn reference_gaps(summary: &str) -> usize {
    let v: serde_json::Value = serde_json::from_str(summary).unwrap();
    v["counters"]["gaps"].as_u64().unwrap() as usize
}
