//! The workspace boundary from Rust, end to end: sweep a trunk's boundary with both ray
//! solvers (the full-space one with its structured KKT solver and with MUMPS), write the usual
//! outputs, compare the boundaries, drive a single ray solver by hand, and ask whether the tip
//! can reach a point.
//!
//! Run: `cargo run --release --example boundary_trunk [-- scenarios/trunk-small.toml]`
//! (writes `out/boundary_trunk/{reduced,full,full-mumps}/`).

use nalgebra::Vector3;
use softreach::nlp::ipopt::kkt::{self, KktSolver};
use softreach::nlp::reduced::{ReducedRaySolver, ReducedSettings};
use softreach::nlp::solver::RaySolver;
use softreach::scenario::Scenario;
use softreach::workspace::boundary::{compare, read_csv};
use softreach::workspace::run::{
    RunOptions, SolverKind, boundary_settings, reach, run_boundary_with, write_boundary_outputs,
};
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

fn main() -> Result<(), softreach::Error> {
    let path = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("scenarios/trunk-small.toml"));
    let mut scenario = Scenario::load(&path)?;
    // A coarser sweep than the paper's 72 x 12 so the full-space run stays short.
    scenario.spec.rays.n_z = 24;
    scenario.spec.rays.n_x = 4;
    let (model, _) = scenario.build_model()?;
    let stop = AtomicBool::new(false); // set it from another thread to stop early
    let runs = [
        ("reduced", SolverKind::Reduced, KktSolver::Structured),
        ("full", SolverKind::Full, KktSolver::Structured),
        ("full-mumps", SolverKind::Full, KktSolver::Mumps),
    ];
    for (name, solver, kkt_solver) in runs {
        let settings = boundary_settings(&scenario, &model)?;
        let options = RunOptions {
            solver,
            kkt: kkt_solver,
            threads: 1,
        };
        let before = kkt::counters();
        let run = run_boundary_with(
            &scenario,
            &model,
            settings,
            options,
            &stop,
            |done, planned, _| {
                if done % 25 == 0 {
                    println!("  {name}: {done}/{planned}");
                }
            },
        )?;
        let dir = PathBuf::from("out/boundary_trunk").join(name);
        std::fs::create_dir_all(&dir).map_err(|e| softreach::Error::io(&dir, e))?;
        write_boundary_outputs(&dir, &run, model.n_actuators())?;
        let s = &run.summary;
        println!(
            "{name}: {} solves ({} rays copied from mirror images), {} boundary, {} failed, {:.2} s -> {}",
            s.operations.total,
            s.operations.ray_copies,
            s.counters.boundary,
            s.counters.failed,
            s.wall_seconds,
            dir.display()
        );
        if solver == SolverKind::Full {
            // What the structured KKT solver did (process-wide counters, so take differences).
            println!("  KKT factorizations: {:?}", kkt::counters().since(&before));
        }
    }
    let boundary = |name: &str| {
        read_csv(
            &PathBuf::from("out/boundary_trunk")
                .join(name)
                .join("boundary.csv"),
        )
    };
    let (full, reduced, mumps) = (
        boundary("full")?,
        boundary("reduced")?,
        boundary("full-mumps")?,
    );
    for (what, a, b) in [
        ("full vs reduced", &full, &reduced),
        ("structured vs MUMPS KKT", &full, &mumps),
    ] {
        let c = compare(a, b)?;
        println!(
            "{what}: Hausdorff {:.3e} m, mean nearest {:.3e} m",
            c.hausdorff, c.mean_nearest
        );
    }

    // One ray by hand: the solver keeps its factorization workspace between rays.
    let mut solver = ReducedRaySolver::new(
        &model,
        ReducedSettings {
            newton: scenario.newton_settings(),
            ..ReducedSettings::default()
        },
    )?;
    let v = Vector3::new(0.3, 0.1, 0.2);
    let first = solver.solve_ray(v, None)?;
    let next = solver.solve_ray(Vector3::new(0.3, 0.12, 0.2), first.state.as_ref())?;
    println!(
        "ray: closest tip ({:.4}, {:.4}, {:.4}) m at u = {:.2?} N ({}), then {} iterations warm",
        first.p_e.x,
        first.p_e.y,
        first.p_e.z,
        first.u,
        first.status.as_str(),
        next.iterations
    );

    // Can the tip reach a point? Try one it reached, then one far away.
    let target = first.p_e;
    let yes = reach(&model, target, 1e-4, scenario.newton_settings())?;
    let no = reach(
        &model,
        Vector3::new(0.0, 0.0, 1.0),
        1e-4,
        scenario.newton_settings(),
    )?;
    println!(
        "reach {:?}: {} (distance {:.2e} m); reach (0, 0, 1): {} (closest {:.4?}, {:.3} m away)",
        yes.target, yes.reachable, yes.distance, no.reachable, no.closest, no.distance
    );
    Ok(())
}
