//! Solve the paper's 3-tendon trunk at a few tensions from Rust, warm-starting each solve from the
//! previous one, then once cold at full tension (which starts on the coarser generated meshes
//! the scenario attached to the model), and write the last configuration for ParaView.
//!
//! Run: `cargo run --release --example solve_trunk [-- scenarios/trunk-3-tendons.toml]`

use softreach::io::vtu::{PointField, write_vtu};
use softreach::scenario::Scenario;
use softreach::statics::{Start, StaticSolver};
use std::path::PathBuf;

fn main() -> Result<(), softreach::Error> {
    let path = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("scenarios/trunk-3-tendons.toml"));
    let scenario = Scenario::load(&path)?;
    let (model, _report) = scenario.build_model()?;
    println!(
        "{}: {} nodes, {} tets, {} free dofs, {} tendons",
        path.display(),
        model.mesh.n_nodes(),
        model.mesh.n_tets(),
        model.n_free,
        model.n_actuators()
    );
    let mut solver = StaticSolver::new(&model, scenario.newton_settings())?;
    // Pull tendon 1 harder and harder; each solve starts from the previous equilibrium.
    let mut prev: Option<(Vec<f64>, Vec<f64>)> = None;
    for step in 0..=5 {
        let mut u = vec![0.0; model.n_actuators()];
        u[0] = 20.0 * step as f64;
        let start = match &prev {
            Some((q, u0)) => Start::From { q, u: u0 },
            None => Start::Rest,
        };
        let eq = solver.solve(&model, &u, start)?;
        let p = model.effector_position(&eq.q);
        println!(
            "u = {:?} N -> tip ({:+.5}, {:+.5}, {:+.5}) m, {} Newton iterations, residual {:.1e}",
            u, p.x, p.y, p.z, eq.iterations, eq.residual
        );
        prev = Some((eq.q, u));
    }
    // A cold solve: on a generated mesh it first solves the coarser levels (`[solver]
    // coarse_start`), then finishes on this mesh.
    let mut levels = Vec::new();
    let mut level = model.coarse.as_deref();
    while let Some(c) = level {
        levels.push(c.model.n_free);
        level = c.model.coarse.as_deref();
    }
    let u_full = prev.as_ref().expect("solved").1.clone();
    let t0 = std::time::Instant::now();
    let cold = solver.solve(&model, &u_full, Start::Rest)?;
    println!(
        "cold at u = {u_full:?} N: {} Newton iterations here after {} on the coarse levels \
         (free dofs {levels:?}), {:.2} s",
        cold.iterations,
        cold.coarse_iterations,
        t0.elapsed().as_secs_f64()
    );
    let (q, _) = prev.expect("solved");
    std::fs::create_dir_all("out").map_err(|e| softreach::Error::io("out", e))?;
    let out = PathBuf::from("out/solve_trunk.vtu");
    write_vtu(
        &out,
        &model.positions(&q),
        &model.mesh,
        &[PointField::Vector("displacement", &model.displacements(&q))],
        &[],
    )?;
    println!("wrote {}", out.display());
    Ok(())
}
