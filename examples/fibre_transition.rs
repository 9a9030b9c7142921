//! Fibres that take up load smoothly, against fibres that engage sharply, from Rust.
//!
//! First the law itself: the fibres' stress under a uniaxial stretch along them, through the
//! transition window (`Material::with_fibre_transition`). Then one ray of the coarse
//! three-chamber trunk whose optimum lies where hoop fibres go slack, solved by the reduced
//! ray solver with the scenario's default law and with the sharp law (`transition = 0`, set
//! on the parsed scenario before the model is built): the sharp law leaves a kink in the
//! distance there, and projected Newton ends on it after more iterations and equilibria.
//!
//! Run: `cargo run --release --example fibre_transition [-- SCENARIO]` (default
//! `benches/scenarios/pneumatic-3-chambers-coarse.toml`, about half a minute).

use nalgebra::{Matrix3, Vector3};
use softreach::fem::material::{FIBRE_TRANSITION, Material, MaterialModel};
use softreach::nlp::reduced::{ReducedRaySolver, ReducedSettings};
use softreach::nlp::solver::RaySolver;
use softreach::scenario::Scenario;
use std::error::Error;
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn Error>> {
    // The law: stress of the fibres alone (the matrix's subtracted) along a uniaxial stretch.
    let matrix = Material::try_new(MaterialModel::NeoHookean, 1.8e7, 0.45, 0.0)?;
    let smooth = matrix.with_fibre(1.8e8, Vector3::x())?;
    let sharp = smooth.with_fibre_transition(0.0)?;
    println!(
        "fibre stress P_11 (Pa) along a stretch 1 + e, default transition {FIBRE_TRANSITION}:"
    );
    println!("{:>10} {:>14} {:>14}", "e", "smooth", "sharp");
    for e in [-1e-3, 0.0, 2e-4, 5e-4, 8e-4, 1e-3, 2e-3, 1e-2] {
        let f = Matrix3::from_diagonal(&Vector3::new(1.0 + e, 1.0, 1.0));
        let fibres = |m: &Material| -> Result<f64, Box<dyn Error>> {
            let p = m.first_piola(&f).ok_or("no stress")?;
            let p0 = matrix.first_piola(&f).ok_or("no stress")?;
            Ok(p[(0, 0)] - p0[(0, 0)])
        };
        println!(
            "{e:>10.1e} {:>14.6e} {:>14.6e}",
            fibres(&smooth)?,
            fibres(&sharp)?
        );
    }

    // One ray, both laws.
    let path = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("benches/scenarios/pneumatic-3-chambers-coarse.toml"));
    // Ray 9 of the coarse three-chamber trunk's 864-ray sweep.
    let v = Vector3::new(0.2795781802376022, 0.2806314308839947, 0.20216307972845213);
    for transition in [None, Some(0.0)] {
        let mut scenario = Scenario::load(&path)?;
        if let Some(t) = transition {
            let fibres = scenario.spec.material.fibres.as_mut().ok_or("no fibres")?;
            fibres.transition = Some(t);
        }
        let (model, _) = scenario.build_model()?;
        let mut solver = ReducedRaySolver::new(&model, ReducedSettings::default())?;
        let r = solver.solve_ray(v, None)?;
        let c = solver.counters();
        println!(
            "transition {}: {:?} after {} iterations, {} equilibria, {} factorizations; \
             u = [{}] Pa, distance {:.9} m",
            transition.map_or(format!("{FIBRE_TRANSITION} (default)"), |t| t.to_string()),
            r.status,
            r.iterations,
            c.equilibria,
            c.factorizations,
            r.u.iter()
                .map(|x| format!("{x:.6e}"))
                .collect::<Vec<_>>()
                .join(", "),
            r.distance
        );
    }
    Ok(())
}
