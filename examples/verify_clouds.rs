//! A boundary checked ray by ray against several independent clouds at once, as
//! `softreach verify BOUNDARY CLOUD...` does: a 6^3 grid of tensions and 256 Sobol points of
//! `trunk-small`, against its 24 x 4 boundary. Prints each cloud's worst margin, then the
//! union's, and the rows that hold by the least.
//!
//! `cargo run --release --example verify_clouds [-- OUT_DIR]` (default `out/verify-clouds`);
//! a few seconds.

use softreach::forward::{ForwardSettings, TensionSet, run_forward, write_forward_outputs};
use softreach::scenario::Scenario;
use softreach::workspace::certificate::{
    closest_point_margins, promises_from_file, verify_files, verify_files_all,
};
use softreach::workspace::job::{BoundaryJob, set_ray_counts};
use softreach::workspace::run::RunOptions;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

fn main() -> Result<(), softreach::Error> {
    let dir: PathBuf = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "out/verify-clouds".into())
        .into();
    let _ = std::fs::remove_dir_all(&dir);
    let mut scenario = Scenario::load(Path::new("scenarios/trunk-small.toml"))?;
    set_ray_counts(&mut scenario, Some(24), Some(4))?;
    let (model, _) = scenario.build_model()?;

    // The boundary, written as the CLI writes it.
    let b = dir.join("boundary");
    BoundaryJob::new(&scenario, &model, RunOptions::default())
        .out_dir(&b)
        .run(&AtomicBool::new(false), |_| {})?;
    let boundary = b.join("boundary.csv");

    // Two independent clouds: a grid and a quasi-random set.
    let mut clouds = Vec::new();
    for (name, set) in [
        ("grid6", TensionSet::Grid { n_d: 6 }),
        (
            "sobol256",
            TensionSet::Sobol {
                count: 256,
                seed: 1,
            },
        ),
    ] {
        let run = run_forward(
            Some(&scenario),
            &model,
            &ForwardSettings::new(set, scenario.newton_settings()),
        )?;
        write_forward_outputs(&dir.join(name), &run)?;
        let file = dir.join(name).join("forward.csv");
        let c = verify_files(&boundary, &file, 1e-6)?;
        println!(
            "{name:9} {} points: {} of {} rows beaten, worst margin {:.3e} m",
            c.against, c.violations, c.checked, c.worst
        );
        clouds.push(file);
    }

    // Both at once: each row's margin is its least over the two.
    let c = verify_files_all(&boundary, &clouds, 1e-6)?;
    println!(
        "together  {} points: {} of {} rows beaten, worst margin {:.3e} m at row {:?}",
        c.against, c.violations, c.checked, c.worst, c.worst_row
    );
    let promises = promises_from_file(&boundary)?;
    let mut points = Vec::new();
    for f in &clouds {
        points.extend(softreach::workspace::certificate::cloud_from_file(f)?);
    }
    let margins = closest_point_margins(&promises, &points);
    let mut order: Vec<usize> = (0..margins.len()).collect();
    order.sort_by(|&i, &j| margins[i].total_cmp(&margins[j]));
    for &i in order.iter().take(3) {
        println!(
            "row {:4}: margin {:.3e} m (target {:.4?})",
            promises[i].row,
            margins[i],
            promises[i].v.as_slice()
        );
    }
    Ok(())
}
