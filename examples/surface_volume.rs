//! The workspace as a surface and a number: sweep a trunk's boundary, triangulate it
//! (`workspace::surface::Surface`), and read off its enclosed volume, area, convex hull and
//! folds; then the same from a stored `boundary.csv`, as `softreach surface` does.
//!
//! Run: `cargo run --release --example surface_volume [-- scenarios/trunk-small.toml]`
//! (writes `out/surface_volume/`).

use softreach::scenario::Scenario;
use softreach::workspace::boundary::read_boundary;
use softreach::workspace::output::{summary_lines, write_boundary_outputs};
use softreach::workspace::run::{RunOptions, boundary_settings, run_boundary_with};
use softreach::workspace::surface::{Surface, convex_hull};
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

fn main() -> Result<(), softreach::Error> {
    let path = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("scenarios/trunk-small.toml"));
    let mut scenario = Scenario::load(&path)?;
    scenario.spec.rays.n_z = 24;
    scenario.spec.rays.n_x = 6;
    let (model, _) = scenario.build_model()?;
    let settings = boundary_settings(&scenario, &model)?;
    let run = run_boundary_with(
        &scenario,
        &model,
        settings,
        RunOptions::default(),
        &AtomicBool::new(false),
        |_, _, _| {},
    )?;
    // The surface straight from the finished points.
    let surface = Surface::build(&run.points)?;
    let st = &surface.stats;
    println!(
        "{} vertices, {} triangles, closed: {}",
        st.vertices, st.triangles, st.closed
    );
    println!(
        "volume {:.4} cm³, area {:.3} cm², {} folded triangles",
        st.volume_cm3, st.area_cm2, st.folded_triangles
    );
    // The convex hull of any point set, e.g. the boundary points alone.
    let hull = convex_hull(&surface.vertices).expect("a solid");
    println!("convex hull {:.4} cm³", hull.volume * 1e6);
    // The output stage writes the files (boundary.csv ... boundary.html) and returns the same
    // numbers; reading the CSV back rebuilds them exactly.
    let dir = PathBuf::from("out/surface_volume");
    write_boundary_outputs(&dir, &run, model.n_actuators())?;
    let (points, _n_u) = read_boundary(&dir.join("boundary.csv"))?;
    let again = Surface::build(&points)?;
    assert_eq!(again.stats.volume, st.volume);
    for line in summary_lines(&again.stats) {
        println!("{line}");
    }
    println!("wrote {}/", dir.display());
    Ok(())
}
