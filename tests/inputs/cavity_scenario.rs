//! `[[cavity]]` in a scenario: a VTK mesh with a hollow, its wall found from a point inside,
//! pressurized through the static solver and the command line; and the errors for points that
//! are not in a hollow.
//!
//! Mesh: a 0.03 m cube of 3 × 3 × 3 cells (beam generator, 6 tetrahedra per cell), the middle
//! cell removed, written as a linear legacy VTK file and elevated to quadratic (`order = 2`).
//! Clamped at x = 0; neo-Hookean E = 1e5 Pa, ν = 0.3; one cavity of 1e-6 m³, 0..10 kPa.

use nalgebra::Vector3;
use softreach::mesh::{TetMesh, generate};
use softreach::scenario::Scenario;
use softreach::statics::{NewtonSettings, Start, StaticSolver};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("softreach-cavity-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The hollow cube as legacy VTK (linear tetrahedra).
fn write_hollow_cube(path: &Path) {
    let raw = generate::beam([0.03, 0.03, 0.03], [3, 3, 3]).unwrap();
    let (mesh, _) = TetMesh::try_new(raw, 1.0, None).unwrap();
    let tets: Vec<[usize; 4]> = mesh
        .tets
        .iter()
        .copied()
        .filter(|t| {
            let c: Vector3<f64> = t.iter().map(|&n| mesh.nodes[n]).sum::<Vector3<f64>>() / 4.0;
            !c.iter().all(|&v| v > 0.01 && v < 0.02)
        })
        .collect();
    let mut s = String::from("# vtk DataFile Version 2.0\nhollow cube\nASCII\n");
    writeln!(
        s,
        "DATASET UNSTRUCTURED_GRID\nPOINTS {} double",
        mesh.n_nodes()
    )
    .unwrap();
    for p in &mesh.nodes {
        writeln!(s, "{:e} {:e} {:e}", p.x, p.y, p.z).unwrap();
    }
    writeln!(s, "CELLS {} {}", tets.len(), 5 * tets.len()).unwrap();
    for t in &tets {
        writeln!(s, "4 {} {} {} {}", t[0], t[1], t[2], t[3]).unwrap();
    }
    writeln!(s, "CELL_TYPES {}", tets.len()).unwrap();
    for _ in &tets {
        writeln!(s, "10").unwrap();
    }
    std::fs::write(path, s).unwrap();
}

fn scenario(d: &Path, inside: [f64; 3]) -> PathBuf {
    scenario_with(
        d,
        inside,
        "[fixed]\nbox = [[-1e-6, -1, -1], [1e-6, 1, 1]]\n",
    )
}

fn scenario_with(d: &Path, inside: [f64; 3], supports: &str) -> PathBuf {
    write_hollow_cube(&d.join("hollow.vtk"));
    let text = format!(
        r#"
[mesh]
file = "hollow.vtk"
order = 2

[material]
model = "neo-hookean"
young = 1e5
poisson = 0.3
density = 0

{supports}

[effector]
point = [0.025, 0.015, 0.015]

[[cavity]]
name = "chamber"
inside = [{}, {}, {}]
max_pressure = 1e4
"#,
        inside[0], inside[1], inside[2]
    );
    let p = d.join("hollow.toml");
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn a_pressurized_cavity_inflates_its_wall() {
    let d = dir("inflate");
    let sc = Scenario::load(&scenario(&d, [0.015, 0.015, 0.015])).unwrap();
    let (model, _) = sc.build_model().unwrap();
    assert_eq!(model.n_actuators(), 1);
    let a = &model.actuators[0];
    assert_eq!(
        (a.kind().as_str(), a.name(), a.kind().unit()),
        ("cavity", "chamber", "Pa")
    );
    assert_eq!((a.lower(), a.upper()), (0.0, 1e4));
    let mut s = softreach::fem::model::ModelScratch::default();
    let zero = vec![0.0; model.n_free];
    let v0 = -model.actuator_values(&zero, &mut s)[0];
    assert!((v0 - 1e-6).abs() < 1e-18, "V at rest {v0}");
    let mut solver = StaticSolver::new(&model, NewtonSettings::default()).unwrap();
    let mut last = v0;
    for p in [2.5e3, 5e3, 1e4] {
        let eq = solver.solve(&model, &[p], Start::Rest).unwrap();
        assert!(eq.converged);
        let v = -model.actuator_values(&eq.q, &mut s)[0];
        // Inflation: the volume grows with the pressure, by a small strain at these loads
        // (p / E = 0.1 at most).
        assert!(v > last && v < 2.0 * v0, "p = {p}: V = {v}");
        last = v;
    }
    // The command line solves it too, in Pa.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_softreach"))
        .args([
            "solve",
            d.join("hollow.toml").to_str().unwrap(),
            "--u",
            "5000",
        ])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bad = std::process::Command::new(env!("CARGO_BIN_EXE_softreach"))
        .args([
            "solve",
            d.join("hollow.toml").to_str().unwrap(),
            "--u",
            "20000",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&bad.stderr);
    assert_eq!(bad.status.code(), Some(2), "{err}");
    assert!(
        err.contains("cavity chamber") && err.contains("Pa"),
        "{err}"
    );
}

#[test]
fn points_outside_a_hollow_are_refused_naming_the_key() {
    for (inside, want) in [
        ([0.005, 0.005, 0.005], "lies in the solid"),
        ([0.5, 0.0, 0.0], "no closed wall"),
    ] {
        let d = dir(if want.contains("solid") {
            "solid"
        } else {
            "outside"
        });
        let e = Scenario::load(&scenario(&d, inside))
            .and_then(|sc| sc.build_model().map(|_| ()))
            .unwrap_err()
            .to_string();
        assert!(e.contains("cavity[0].inside") && e.contains(want), "{e}");
    }
}

/// Rollers on the three planes through the corner hold the cube without a clamp: each plane's
/// nodes keep their normal component, and nothing else.
#[test]
fn rollers_hold_chosen_components_on_planes() {
    let d = dir("rollers");
    let rollers = "[[support]]\nplane = { axis = \"x\", at = 0.0 }\ncomponents = [\"x\"]\n\n\
                   [[support]]\nplane = { axis = \"y\", at = 0.0 }\ncomponents = [\"y\"]\n\n\
                   [[support]]\nplane = { axis = \"z\", at = 0.0 }\ncomponents = [\"z\"]\n";
    let sc = Scenario::load(&scenario_with(&d, [0.015, 0.015, 0.015], rollers)).unwrap();
    let (model, _) = sc.build_model().unwrap();
    let on = |i: usize| {
        model
            .mesh
            .nodes
            .iter()
            .filter(|p| p[i].abs() < 1e-12)
            .count()
    };
    assert_eq!(
        model.n_free,
        3 * model.mesh.n_nodes() - on(0) - on(1) - on(2)
    );
    for (n, p) in model.mesh.nodes.iter().enumerate() {
        for i in 0..3 {
            let held = model.dof_map[3 * n + i] == softreach::fem::assembly::NONE;
            assert_eq!(held, p[i].abs() < 1e-12, "node {n} component {i}");
        }
    }
    // Pressurized, the cube swells away from the three planes.
    let mut solver = StaticSolver::new(&model, NewtonSettings::default()).unwrap();
    let eq = solver.solve(&model, &[5e3], Start::Rest).unwrap();
    assert!(eq.converged);
    let tip = model.effector_position(&eq.q) - model.effector_rest();
    assert!(tip.x > 0.0 && tip.y > 0.0 && tip.z > 0.0, "{tip:?}");
    // Bad tables are refused naming the key.
    for (bad, key, want) in [
        (
            "[[support]]\nplane = { axis = \"x\", at = 0.5 }\ncomponents = [\"x\"]\n",
            "support[0].plane",
            "no mesh node",
        ),
        (
            "[[support]]\nplane = { axis = \"x\", at = 0.0 }\nbox = [[0, 0, 0], [1, 1, 1]]\ncomponents = [\"x\"]\n",
            "support[0].plane",
            "not both",
        ),
        (
            "[[support]]\nplane = { axis = \"x\", at = 0.0 }\ncomponents = []\n",
            "support[0].components",
            "at least one",
        ),
        (
            "[[support]]\nplane = { axis = \"x\", at = 0.0 }\ncomponents = [\"w\"]\n",
            "support",
            "unknown variant",
        ),
    ] {
        let d = dir("bad-support");
        let e = Scenario::load(&scenario_with(&d, [0.015, 0.015, 0.015], bad))
            .and_then(|sc| sc.build_model().map(|_| ()))
            .unwrap_err()
            .to_string();
        assert!(e.contains(key) && e.contains(want), "{e}");
    }
}
