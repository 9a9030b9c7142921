//! `[mesh] mirror`: a mesh file that is half of the body, reflected about a coordinate plane
//! and joined to its image there.
//!
//! Mesh: the hollow cube of `tests/common/msh.rs` (x, y, z in [0, 0.03] m, the middle cell a
//! hole), mirrored about x = 0: a 0.06 x 0.03 x 0.03 m block with two holes, clamped at z = 0.
//! What we did not write and check against: the mirror image of an equilibrium is an
//! equilibrium (so the pressure in the left hole must move the effector exactly as the
//! pressure in the right hole does, mirrored), the volumes of the holes (1e-6 m³ each) and of
//! the block, and the symmetry the model finds by its own functional check.

use crate::common::msh::{self, Msh};
use softreach::fem::symmetry::symmetries;
use softreach::scenario::Scenario;
use softreach::statics::{Model, Start, StaticSolver};
use std::path::{Path, PathBuf};

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("softreach-mirror-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn scenario_text(file: &str, mirror: &str, order: usize, body: &str) -> String {
    format!(
        r#"
[mesh]
file = "{file}"
order = {order}
{mirror}

[material]
young = 1e5
poisson = 0.3

[fixed]
box = [[-1, -1, -1e-6], [1, 1, 1e-6]]

[effector]
point = [0.0, 0.015, 0.03]

[solver]
coarse_start = false
{body}
"#
    )
}

fn write(d: &Path, name: &str, m: &Msh, format: &str, text: &str) -> PathBuf {
    std::fs::write(d.join(format!("{name}.msh")), m.bytes(format)).unwrap();
    let p = d.join(format!("{name}.toml"));
    std::fs::write(&p, text).unwrap();
    p
}

fn build(p: &Path) -> Result<(Scenario, Model), String> {
    let sc = Scenario::load(p).map_err(|e| e.to_string())?;
    let (model, _) = sc.build_model().map_err(|e| e.to_string())?;
    Ok((sc, model))
}

const HOLES: &str = r#"
[[cavity]]
name = "right"
inside = [0.015, 0.015, 0.015]
max_pressure = 1e4

[[cavity]]
name = "left"
inside = [-0.015, 0.015, 0.015]
max_pressure = 1e4
"#;

#[test]
fn a_mirrored_half_is_the_whole_body_and_exactly_symmetric() {
    let d = dir("whole");
    for (quadratic, format) in [(false, "msh22"), (true, "msh41")] {
        let half = msh::hollow_cube(quadratic);
        let name = format!("half-{format}");
        let text = scenario_text(&format!("{name}.msh"), "mirror = \"x\"", 2, HOLES);
        let (sc, model) = build(&write(&d, &name, &half, format, &text)).unwrap();
        let label = format!("{format}, quadratic file {quadratic}");
        assert_eq!(model.mesh.n_tets(), 2 * half.tets.len(), "{label}");
        let solid = 2.0 * msh::SIDE.powi(3);
        let hole = (msh::HOLE[1] - msh::HOLE[0]).powi(3);
        assert!(
            (model.mesh.volume() / (solid - 2.0 * hole) - 1.0).abs() < 1e-12,
            "{label}: {}",
            model.mesh.volume()
        );
        let (lo, hi) = model.mesh.bounding_box();
        assert_eq!((lo.x, hi.x), (-msh::SIDE, msh::SIDE), "{label}");
        // Both holes are closed cavities of the whole mesh, 1e-6 m³ each.
        let q0 = vec![0.0; model.n_free];
        let mut scratch = softreach::fem::model::ModelScratch::default();
        for (k, g) in model.actuator_values(&q0, &mut scratch).iter().enumerate() {
            assert!(
                (-g / hole - 1.0).abs() < 1e-12,
                "{label}, cavity {k}: {g:e}"
            );
        }
        // The model finds the mirror itself, with the holes swapped.
        let found: Vec<String> = symmetries(&model).iter().map(|s| s.describe()).collect();
        assert!(
            found.contains(&"mirror x = 0, actuators 1 <-> 2".to_string()),
            "{label}: {found:?}"
        );
        // `softreach mesh` says so, in text and in JSON.
        let path = d.join(format!("{name}.toml"));
        let run = |json: bool| {
            let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_softreach"));
            cmd.arg("mesh").arg(&path);
            if json {
                cmd.arg("--json");
            }
            let out = cmd.output().unwrap();
            assert!(out.status.success(), "{label}: {out:?}");
            String::from_utf8(out.stdout).unwrap()
        };
        assert!(
            run(false).contains(
                "symmetry      mirror x = 0, actuators 1 <-> 2 (a boundary sweep copies mirrored rays)"
            ),
            "{label}"
        );
        let js: serde_json::Value = serde_json::from_str(&run(true)).unwrap();
        assert_eq!(
            js["symmetries"],
            serde_json::json!(["mirror x = 0, actuators 1 <-> 2"]),
            "{label}"
        );
        // The left hole's pressure moves the effector as the right one's does, mirrored.
        let mut solver = StaticSolver::new(&model, sc.newton_settings()).unwrap();
        let mut tip = |u: [f64; 2]| {
            let eq = solver.solve(&model, &u, Start::Rest).unwrap();
            assert!(eq.converged, "{label}: {u:?}");
            model.effector_position(&eq.q)
        };
        let right = tip([5e3, 0.0]);
        let left = tip([0.0, 5e3]);
        let both = tip([5e3, 5e3]);
        let scale = (right - nalgebra::Vector3::new(0.0, 0.015, 0.03)).norm();
        assert!(scale > 1e-6, "{label}: the pressure moves the effector");
        assert!(
            (right.x + left.x).abs() < 1e-10 * scale
                && (right.y - left.y).abs() < 1e-10 * scale
                && (right.z - left.z).abs() < 1e-10 * scale,
            "{label}: {right:?} vs {left:?}"
        );
        assert!(both.x.abs() < 1e-10 * scale, "{label}: {both:?}");
    }
}

#[test]
fn the_half_alone_has_no_mirror_symmetry() {
    let d = dir("alone");
    let half = msh::hollow_cube(false);
    let text = scenario_text("alone.msh", "", 2, "");
    let path = write(&d, "alone", &half, "msh41", &text);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_softreach"))
        .arg("mesh")
        .arg(&path)
        .output()
        .unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("symmetry      none about x = 0 or y = 0"),
        "{text}"
    );
}

#[test]
fn the_groups_are_mirrored_with_the_mesh() {
    let d = dir("groups");
    let half = msh::hollow_cube(true);
    let n_top = half.tets.iter().filter(|(_, v)| *v == 1).count();
    let body = "[[cavity]]\nname = \"walls\"\nsurface = \"wall\"\nmax_pressure = 1e4\n\n\
                [[material.region]]\nname = \"stiff\"\nyoung = 3e5\nvolume = \"top\"\n";
    let text = scenario_text("g.msh", "mirror = \"x\"", 2, body);
    let (_, model) = build(&write(&d, "g", &half, "msh41-binary", &text)).unwrap();
    // The wall group of the half is one hole's wall; mirrored, it is both holes' walls.
    let q0 = vec![0.0; model.n_free];
    let g = model.actuator_values(&q0, &mut Default::default())[0];
    let hole = (msh::HOLE[1] - msh::HOLE[0]).powi(3);
    assert!((-g / (2.0 * hole) - 1.0).abs() < 1e-12, "{g:e}");
    // The copies of the "top" tetrahedra are in the region too.
    let counts = model.element_materials.counts(model.mesh.n_tets());
    assert_eq!(counts[1], 2 * n_top, "{counts:?}");
    assert_eq!(counts.iter().sum::<usize>(), 2 * half.tets.len());
}

#[test]
fn bad_mirrors_are_refused_with_the_key_or_the_file() {
    let d = dir("errors");
    let half = msh::hollow_cube(false);
    let err = |name: &str, m: &Msh, mirror: &str| {
        let text = scenario_text(&format!("{name}.msh"), mirror, 2, "");
        build(&write(&d, name, m, "msh41", &text)).unwrap_err()
    };
    let e = err("plane", &half, "mirror = \"w\"");
    assert!(
        e.contains("mesh.mirror") && e.contains("unknown mirror plane `w`"),
        "{e}"
    );
    // Across the plane x = 0.
    let mut across = half.clone();
    for p in &mut across.nodes {
        p[0] -= 0.01;
    }
    let e = err("across", &across, "mirror = \"x\"");
    assert!(
        e.contains("across.msh") && e.contains("must lie on one side of the plane x = 0"),
        "{e}"
    );
    // Away from the plane: the halves would not touch.
    let mut away = half.clone();
    for p in &mut away.nodes {
        p[1] += 0.01;
    }
    let e = err("away", &away, "mirror = \"y\"");
    assert!(
        e.contains("away.msh") && e.contains("no node lies on the plane y = 0"),
        "{e}"
    );
    // A generator is whole already.
    let text = "[mesh]\ngenerator = \"trunk\"\nlayers = 4\nrings = 1\nmirror = \"y\"\n\n\
                [material]\nyoung = 1e6\npoisson = 0.3\n";
    let e = Scenario::parse(text, None).unwrap_err().to_string();
    assert!(
        e.contains("mesh.mirror") && e.contains("applies to mesh files only"),
        "{e}"
    );
}
