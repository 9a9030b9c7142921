//! The forward run API end to end: a forward job on `trunk-small` with an output folder,
//! stopped part-way (as Ctrl-C would stop it), resumed from its files, and checked against an
//! uninterrupted run in memory.
//!
//! `cargo run --release --example forward_job [-- OUT_DIR]` (default `out/forward-job`).

use softreach::forward::{ForwardSettings, TensionSet, read_forward_csv};
use softreach::scenario::Scenario;
use softreach::workspace::forward_job::ForwardJob;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

fn main() -> Result<(), softreach::Error> {
    let dir: PathBuf = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "out/forward-job".into())
        .into();
    let _ = std::fs::remove_dir_all(&dir);
    let scenario = Scenario::load(Path::new("scenarios/trunk-small.toml"))?;
    let (model, _) = scenario.build_model()?;
    let mut settings = ForwardSettings::for_scenario(TensionSet::Grid { n_d: 9 }, &scenario);
    settings.threads = Some(2);

    // 1. Stop after 300 of the 729 points: the flag a signal handler would set.
    let stop = AtomicBool::new(false);
    let first = ForwardJob::new(&scenario, &model, settings.clone())
        .out_dir(&dir)
        .run(&stop, |done, _| {
            if done >= 300 {
                stop.store(true, Ordering::SeqCst);
            }
        })?;
    println!(
        "first run:  {} of {} points, interrupted: {}; forward.csv holds {} rows",
        first.points.len(),
        first.summary.planned_points,
        first.summary.interrupted,
        read_forward_csv(&dir.join("forward.csv"))?.len()
    );

    // 2. Resume from the folder: only the missing points are solved.
    let resumed = ForwardJob::new(&scenario, &model, settings.clone())
        .out_dir(&dir)
        .resume(true)
        .run(&AtomicBool::new(false), |_, _| {})?;
    println!(
        "resumed:    {} points ({} kept, {} solved now)",
        resumed.points.len(),
        resumed.summary.kept,
        resumed.points.len() - resumed.summary.kept
    );

    // 3. The same grid in one go, in memory, and the two compared point by point.
    let whole =
        ForwardJob::new(&scenario, &model, settings).run(&AtomicBool::new(false), |_, _| {})?;
    let worst = whole
        .points
        .iter()
        .zip(&resumed.points)
        .filter(|(a, b)| a.converged && b.converged)
        .map(|(a, b)| (a.p - b.p).norm())
        .fold(0.0, f64::max);
    println!(
        "whole run:  {} points; the resumed run's tips differ by at most {worst:.2e} m",
        whole.points.len()
    );
    println!("files in    {}", dir.display());
    Ok(())
}
