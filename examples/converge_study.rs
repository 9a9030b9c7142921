//! A mesh convergence study from Rust (`softreach::convergence`, the library side of
//! `softreach converge`): the small 3-tendon trunk at each tendon's upper bound, on its mesh
//! and two uniform refinements, with Richardson's estimate and the verdict at 1 %.
//!
//! Run: `cargo run --release --example converge_study` (about 15 s). The small trunk is far
//! from converged (level 0 about 14 % short at 100 N); `scenarios/trunk-3-tendons.toml` is
//! the mesh-converged one (docs/benchmarks.md, "Paper trunk mesh convergence").

use softreach::convergence::{self, Estimate, Event, Verdict};
use softreach::scenario::Scenario;
use std::path::Path;

fn main() -> Result<(), softreach::Error> {
    let sc = Scenario::load(Path::new("scenarios/trunk-small.toml"))?;
    let (model, _) = sc.build_model()?;
    let inputs = convergence::default_inputs(&model);
    let study = convergence::run(&sc, &inputs, 3, &mut |e| {
        if let Event::Built {
            level, free_dofs, ..
        } = e
        {
            println!("level {level}: {free_dofs} free DOFs");
        }
    })?;
    for (i, u) in study.inputs.iter().enumerate() {
        let d: Vec<String> = study
            .displacements(i)
            .iter()
            .map(|d| d.map_or("-".into(), |d| format!("{:.3}", 1e3 * d.norm())))
            .collect();
        print!("u = {u:?} N: |d| = {} mm", d.join(", "));
        match study.estimate(i) {
            Estimate::Extrapolated {
                order,
                displacement,
                errors,
            } => println!(
                " -> {:.3} mm (order {order:.2}); level 0 is {:.2} % off",
                1e3 * displacement.norm(),
                100.0 * errors[0]
            ),
            other => println!(" ({other:?})"),
        }
    }
    match study.verdict(convergence::TOLERANCE) {
        Verdict::Within { error } => println!(
            "converged within 1 % (largest error {:.3} %)",
            100.0 * error
        ),
        Verdict::Outside { error, input } => println!(
            "not converged: {:.2} % off at input {}",
            100.0 * error,
            input + 1
        ),
        Verdict::Unknown { reason } => println!("not shown: {reason}"),
    }
    Ok(())
}
