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

/// The model fingerprint (`mesh.model` in `summary.json`) follows the mechanics and nothing
/// else: the same for the file loaded twice and for other `[rays]` and `[solver]` settings;
/// another for another material, gravity or tendon bound.
#[test]
fn the_model_fingerprint_follows_the_mechanics_only() {
    let path = std::path::Path::new("scenarios/trunk-small.toml");
    let fp = |sc: &Scenario| sc.build_model().unwrap().0.fingerprint();
    let base = Scenario::load(path).unwrap();
    let f0 = fp(&base);
    assert_eq!(f0.len(), 16);
    assert_eq!(fp(&Scenario::load(path).unwrap()), f0);
    let mut rays = base.clone();
    rays.spec.rays.n_z += 4;
    rays.spec.solver.rtol = Some(1e-8);
    assert_eq!(fp(&rays), f0, "rays and solver settings are not the model");
    let mut soft = base.clone();
    soft.spec.material.young *= 0.5;
    let mut heavy = base.clone();
    heavy.spec.loads.gravity = [0.0, 0.0, -19.62];
    let mut bound = base.clone();
    bound.spec.tendon[0].max_tension += 1.0;
    let others = [fp(&soft), fp(&heavy), fp(&bound)];
    for (i, f) in others.iter().enumerate() {
        assert_ne!(f, &f0, "change {i}");
        assert!(others[..i].iter().all(|g| g != f), "change {i}");
    }
}
