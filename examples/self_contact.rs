//! Self-contact and stopping from Rust: `scenarios/beam-curl.toml`, a beam that one cable curls
//! until its tip enters its own root. Each equilibrium is checked for self-contact (`Model::self_contact`); then the
//! boundary is swept twice, with `[solver] self_contact = "flag"` and `"exclude"`, and a solve
//! is stopped from another thread while it runs (`softreach::stop`).
//!
//! Run: `cargo run --release --example self_contact`

use softreach::mesh::contact::BoundarySurface;
use softreach::scenario::{Scenario, SelfContactMode};
use softreach::statics::{Start, StaticSolver};
use softreach::workspace::boundary::PointLabel;
use softreach::workspace::run::{SolverKind, boundary_settings, run_boundary_with};
use std::sync::atomic::{AtomicBool, Ordering};

fn main() -> Result<(), softreach::Error> {
    let path = std::path::Path::new("scenarios/beam-curl.toml");
    let flag = Scenario::load(path)?; // self_contact = "flag"
    let mut exclude = flag.clone();
    exclude.spec.solver.self_contact = Some(SelfContactMode::Exclude);
    let (model, _) = flag.build_model()?;
    let surface = BoundarySurface::new(&model.mesh);
    let mut solver = StaticSolver::new(&model, flag.newton_settings())?;
    for u in [2.0, 4.0, 6.0, 8.0] {
        let eq = solver.solve(&model, &[u], Start::Rest)?;
        let c = model.self_contact(&surface, &eq.q);
        let p = model.effector_position(&eq.q);
        println!(
            "u = {u} N: tip ({:+.4}, {:+.4}) m in x, z; {} crossing triangle pairs, tip inside the \
             body: {}",
            p.x, p.z, c.intersecting_pairs, c.point_inside
        );
    }

    for (name, sc) in [("flag", flag.clone()), ("exclude", exclude)] {
        let settings = boundary_settings(&sc, &model)?;
        let run = run_boundary_with(
            &sc,
            &model,
            settings,
            SolverKind::Reduced,
            &AtomicBool::new(false),
            |_, _, _| {},
        )?;
        let count = |l: PointLabel| run.points.iter().filter(|p| p.label == l).count();
        println!(
            "self_contact = \"{name}\": {} rows, {} boundary, {} excluded, {} marked self-contact; \
             certificate: {} of {} beaten",
            run.points.len(),
            count(PointLabel::Boundary),
            count(PointLabel::Excluded),
            run.summary.self_contact,
            run.summary.certificate.violations,
            run.summary.certificate.checked
        );
    }

    // A stop flag set by another thread 20 ms into a cold solve ends it between iterations.
    let stop = AtomicBool::new(false);
    let mut cold = StaticSolver::new(&model, flag.newton_settings())?;
    let r = std::thread::scope(|s| {
        s.spawn(|| {
            std::thread::sleep(std::time::Duration::from_millis(20));
            stop.store(true, Ordering::Relaxed);
        });
        softreach::stop::watching(&stop, || cold.solve(&model, &[8.0], Start::Rest))
    });
    match r {
        Err(softreach::Error::Interrupted) => println!("the cold solve at 8 N was stopped"),
        Ok(eq) => println!(
            "the cold solve finished first ({} iterations)",
            eq.iterations
        ),
        Err(e) => return Err(e),
    }
    Ok(())
}
