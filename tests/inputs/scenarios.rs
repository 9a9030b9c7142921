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
        let u = vec![0.0; model.n_actuators()];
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

/// SOFA's Trunk tutorial places cable points where its disks taper, just outside the mesh:
/// `[[tendon]] outside = "extend"` carries them as SOFA's mapping does; without it the
/// scenario is refused, naming the tendon, the point and the mesh's extent.
#[test]
fn guides_outside_the_mesh_are_refused_unless_extended() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/sofa-trunk-soft.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    assert_eq!(text.matches("outside = \"extend\"").count(), 4);
    let sc = Scenario::parse(&text, Some(&path)).unwrap();
    let (model, _) = sc.build_model().unwrap();
    assert_eq!(model.n_actuators(), 4);
    let refused = text.replace("outside = \"extend\"\n", "");
    let err = Scenario::parse(&refused, Some(&path))
        .and_then(|sc| sc.build_model().map(|_| ()))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("tendon[0].points")
            && err.contains("guide point 3")
            && err.contains("outside the mesh"),
        "{err}"
    );
}
