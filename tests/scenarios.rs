//! Every scenario shipped in `scenarios/` runs as shipped: it loads (its mesh file included),
//! builds a model, and its static equilibrium at zero tension converges.
//!
//! Source: the files themselves. Tolerance: Newton's own (`[solver] rtol`).

use softreach::scenario::Scenario;
use softreach::statics::{Start, StaticSolver};
use std::path::PathBuf;

#[test]
fn every_shipped_scenario_builds_and_solves_at_zero_tension() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 6, "{files:?}");
    let mut names = Vec::new();
    for path in &files {
        let sc = Scenario::load(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let (model, _) = sc
            .build_model()
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let mut solver = StaticSolver::new(&model, sc.newton_settings()).unwrap();
        let u = vec![0.0; model.n_tendons()];
        let eq = solver
            .solve(&model, &u, Start::Rest)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(
            eq.converged && eq.residual.is_finite(),
            "{}: converged {}, residual {:e}",
            path.display(),
            eq.converged,
            eq.residual
        );
        names.push(path.file_name().unwrap().to_string_lossy().to_string());
    }
    assert!(names.contains(&"sofa-trunk.toml".to_string()), "{names:?}");
}
