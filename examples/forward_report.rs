//! End to end through the library: the forward cloud of the coarse trunk, then the validation
//! report against the optimization boundary (overlay figure, enclosure, distances, Tables I–II).
//!
//! Run: `cargo run --release --example forward_report [-- OUT_DIR]` (default
//! `out/forward-report`); takes a few seconds on `scenarios/trunk-small.toml`.

use softreach::forward::{ForwardSettings, TensionSet, run_forward, write_forward_outputs};
use softreach::report::pipeline::{ReportOptions, run_report};
use softreach::scenario::Scenario;
use std::path::{Path, PathBuf};

fn main() -> softreach::Result<()> {
    let out = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "out/forward-report".into()),
    );
    let scenario = Scenario::load(Path::new("scenarios/trunk-small.toml"))?;
    let (model, _) = scenario.build_model()?;

    // The forward method alone: an 11^3 tension grid, every core, same output on any count.
    let settings = ForwardSettings::new(TensionSet::Grid { n_d: 11 }, scenario.newton_settings());
    let run = run_forward(Some(&scenario), &model, &settings)?;
    write_forward_outputs(&out.join("forward"), &run)?;
    let s = &run.summary;
    println!(
        "forward: {} points ({} failed) in {:.2} s, {:.2} linear solves and {:.2} factorizations per point",
        s.points,
        s.failures,
        s.wall_seconds,
        s.mean_iterations,
        s.factorizations as f64 / s.points as f64
    );

    // The report reuses out/forward/forward.csv and computes a 12 x 3 ray boundary.
    let opts = ReportOptions {
        n_z: Some(12),
        n_x: Some(3),
        timing_points: 2000,
        ..ReportOptions::default()
    };
    let report = run_report(&scenario, &out, &opts)?.report;
    let e = &report.enclosure;
    println!(
        "enclosure {} (worst violation {:.2e} m); boundary to cloud max {:.2e} m, mean {:.2e} m",
        if e.passed { "passes" } else { "FAILS" },
        e.worst_violation,
        report.distances.max,
        report.distances.mean
    );
    println!(
        "{}",
        softreach::report::tables_markdown(std::slice::from_ref(&report.costs))
    );
    println!("wrote {}/report.md", out.display());
    Ok(())
}
