//! The run API end to end: a boundary job on `trunk-small` with an output folder, stopped
//! part-way (as Ctrl-C would stop it), resumed from its files, and checked against an
//! uninterrupted run in memory.
//!
//! `cargo run --release --example boundary_job [-- OUT_DIR]` (default `out/boundary-job`).

use softreach::scenario::Scenario;
use softreach::workspace::boundary::compare;
use softreach::workspace::job::{BoundaryJob, JobProgress, csv_points, set_ray_counts};
use softreach::workspace::run::{RunOptions, SolverKind};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

fn main() -> Result<(), softreach::Error> {
    let dir: PathBuf = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "out/boundary-job".into())
        .into();
    let _ = std::fs::remove_dir_all(&dir);
    let mut scenario = Scenario::load(Path::new("scenarios/trunk-small.toml"))?;
    set_ray_counts(&mut scenario, Some(24), Some(4))?;
    let (model, _) = scenario.build_model()?;
    let options = RunOptions {
        solver: SolverKind::Reduced,
        threads: 2,
        ..RunOptions::default()
    };

    // 1. Stop after 30 solves: the flag a signal handler would set.
    let stop = AtomicBool::new(false);
    let first = BoundaryJob::new(&scenario, &model, options)
        .out_dir(&dir)
        .run(&stop, |p: &JobProgress<'_>| {
            if p.done >= 30 {
                stop.store(true, Ordering::SeqCst);
            }
        })?;
    println!(
        "first run:  {} rows, interrupted: {}; {}",
        first.run.points.len(),
        first.interrupted(),
        std::fs::read_to_string(dir.join("resume.json"))
            .unwrap_or_default()
            .lines()
            .find(|l| l.contains("complete"))
            .unwrap_or_default()
            .trim()
    );

    // 2. Resume from the folder: only the missing points are solved.
    let mut last = 0;
    let resumed = BoundaryJob::new(&scenario, &model, options)
        .out_dir(&dir)
        .resume(true)
        .run(&AtomicBool::new(false), |p| last = p.done)?;
    let volume = resumed.surface_stats().map_or(f64::NAN, |s| s.volume_cm3);
    println!(
        "resumed:    {} rows ({} put back, last progress {last}), surface {volume:.3} cm^3",
        resumed.run.points.len(),
        resumed.resumed_rows
    );

    // 3. The same sweep in one go, in memory, and the two compared.
    let whole =
        BoundaryJob::new(&scenario, &model, options).run(&AtomicBool::new(false), |_| {})?;
    let c = compare(
        &csv_points(&whole.run.points),
        &csv_points(&resumed.run.points),
    )?;
    println!(
        "whole run:  {} rows; Hausdorff distance to the resumed run {:.3e} m",
        whole.run.points.len(),
        c.hausdorff
    );
    println!("files in    {}", dir.display());
    Ok(())
}
