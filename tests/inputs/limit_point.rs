//! A pressure past the wall's pressure maximum: `solve` exits with code 3 and reports the
//! highest pressure reached in equilibrium, and [`StaticSolver::load_limit`] finds it.
//!
//! Model: the whole neo-Hookean shell A = 8 mm ≤ r ≤ B = 10 mm (E = 100 kPa, ν = 0.45; the
//! octant mesh 2 × 1 mirrored into eight, `tests/common/shells.rs`), written as a quadratic
//! legacy VTK file, held by three symmetry planes through its centre (`[[support]]`), its
//! closed inner wall a `[[cavity]]` found from the centre. Its pressure–volume curve has a
//! maximum (at p/μ ≈ 0.27, `tests/mechanics/inflated_sphere.rs`); the maximum of this very
//! model is found independently by following its path under volume control
//! (`shells::pressure_maximum`), which pressure control cannot pass.
//! Checks: at 1.3 times that maximum no equilibrium exists: exit code 3, and the reported
//! highest pressure lies between 99 % of the maximum and the maximum (plus 1e-6 of it, the
//! volume-controlled solve's own precision), both in `--json` and in the error message; at
//! 0.9 times the maximum `solve` succeeds; the library's `load_limit` agrees and ends within
//! its tolerance.

use crate::common::shells::{full_shell, pressure_maximum, write_vtk};
use softreach::scenario::Scenario;
use softreach::statics::{Model, NewtonSettings, StaticSolver};
use std::path::{Path, PathBuf};
use std::process::Command;

const A: f64 = 0.008;
const B: f64 = 0.010;

fn scenario(d: &Path) -> PathBuf {
    write_vtk(&full_shell(A, B, 2, 1), &d.join("shell.vtk"));
    let text = format!(
        r#"
[mesh]
file = "shell.vtk"

[material]
young = 1e5
poisson = 0.45

[[support]]
plane = {{ axis = "x", at = 0.0 }}
components = ["x"]

[[support]]
plane = {{ axis = "y", at = 0.0 }}
components = ["y"]

[[support]]
plane = {{ axis = "z", at = 0.0 }}
components = ["z"]

[effector]
point = [0.0, 0.0, {B}]

[[cavity]]
name = "bladder"
inside = [0.0, 0.0, 0.0]
max_pressure = 3e4
"#
    );
    let p = d.join("shell.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn temp_dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("softreach-limit-point-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn solve(path: &Path, p: f64) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_softreach"))
        .args(["solve", path.to_str().unwrap(), "--json", "--u"])
        .arg(format!("{p}"))
        .output()
        .unwrap()
}

fn model(path: &Path) -> Model {
    Scenario::load(path).unwrap().build_model().unwrap().0
}

#[test]
fn past_the_pressure_maximum_solve_reports_the_highest_pressure_reached() {
    let d = temp_dir();
    let path = scenario(&d);
    let model = model(&path);
    let top = pressure_maximum(&model, 0, 0.1);
    let p_max = top.p;
    eprintln!("{} free dofs: pressure maximum {p_max:.3} Pa", model.n_free);

    // Below the maximum: an equilibrium.
    let below = solve(&path, 0.9 * p_max);
    assert!(
        below.status.success(),
        "{}",
        String::from_utf8_lossy(&below.stderr)
    );

    // Past it: none, and how far it got.
    let past = solve(&path, 1.3 * p_max);
    let err = String::from_utf8_lossy(&past.stderr);
    assert_eq!(past.status.code(), Some(3), "{err}");
    let js: serde_json::Value = serde_json::from_slice(&past.stdout).unwrap();
    assert_eq!(js["converged"], false);
    let h = &js["highest_reached"];
    let reached = h["u"][0].as_f64().unwrap();
    let fraction = h["fraction"].as_f64().unwrap();
    let failed = h["failed_fraction"].as_f64().unwrap();
    let tol = h["tolerance"].as_f64().unwrap();
    eprintln!(
        "solve --u {:.3}: reached {reached:.3} Pa ({:.4} % below the maximum), fraction \
         {fraction:.6}, failed at {failed:.6}",
        1.3 * p_max,
        100.0 * (p_max - reached) / p_max
    );
    assert!(
        reached <= p_max * (1.0 + 1e-6) && reached >= 0.99 * p_max,
        "reached {reached} Pa, maximum {p_max} Pa"
    );
    assert!((reached - fraction * 1.3 * p_max).abs() <= 1e-9 * reached);
    assert!(failed > fraction && failed - fraction <= tol * fraction * (1.0 + 1e-12));
    assert!(h["residual"].as_f64().unwrap() <= 1e-9);
    assert_eq!(h["cavity_volumes"].as_array().unwrap().len(), 1);
    assert!(
        err.contains("highest input reached in equilibrium")
            && err.contains("pressure maximum")
            && err.contains(&format!("{reached:.6e} Pa")),
        "{err}"
    );
    eprintln!("{err}");

    // The library's search, on the same model.
    let mut solver = StaticSolver::new(&model, NewtonSettings::default()).unwrap();
    let lim = solver.load_limit(&model, &[1.3 * p_max], 1e-3).unwrap();
    assert!(!lim.complete());
    let got = lim.equilibrium.u[0];
    assert!(
        got <= p_max * (1.0 + 1e-6) && got >= 0.99 * p_max,
        "{got} vs {p_max}"
    );
    assert!(lim.equilibrium.converged && lim.equilibrium.residual <= 1e-9);
    // Below the maximum the search goes the whole way.
    let all = solver.load_limit(&model, &[0.9 * p_max], 1e-3).unwrap();
    assert!(all.complete() && all.reached == 1.0 && all.failed.is_none());
    assert_eq!(all.equilibrium.u, vec![0.9 * p_max]);
    assert!(solver.load_limit(&model, &[p_max], 0.0).is_err());
}

/// A convergence study at the bladder's upper bound, past its pressure maximum (about three
/// times it): no level has an equilibrium, each solve says so, the study has no estimate and
/// its verdict is "not shown" (not an error, not a converged mesh).
#[test]
fn a_convergence_study_past_the_pressure_maximum_reports_no_equilibrium() {
    use softreach::convergence::{self, Estimate, Verdict};
    // Not `temp_dir()`: the other tests here clear that folder.
    let d = std::env::temp_dir().join(format!("softreach-limit-converge-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let path = scenario(&d);
    let sc = Scenario::load(&path).unwrap();
    let inputs = convergence::default_inputs(&model(&path));
    assert_eq!(inputs, vec![vec![3e4]]);
    let study = convergence::run(&sc, &inputs, 2, &mut |_| {}).unwrap();
    for level in &study.levels {
        let s = &level.solves[0];
        assert!(s.displacement.is_none() && s.failure.is_some(), "{s:?}");
    }
    assert!(
        matches!(study.estimate(0), Estimate::None { reason } if reason == "no equilibrium on level 0")
    );
    assert!(
        matches!(study.verdict(0.01), Verdict::Unknown { reason } if reason.contains("no equilibrium"))
    );
    let _ = std::fs::remove_dir_all(&d);
}
