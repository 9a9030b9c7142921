//! Imported meshes give the same model as the built-in generator.
//!
//! Reference: the generator itself. The beam of `scenarios/beam-small.toml` is written out by this
//! test as Gmsh 4.1 ASCII (in millimetres, read back with `scale = 0.001`) and as big-endian binary
//! legacy VTK (metres, with extra triangle cells that must be skipped), then solved at the same
//! tensions as the generated mesh. Tolerance: displacements equal to 1e-12 relative (the meshes are
//! identical up to the mm round trip).

use softreach::mesh::generate;
use softreach::scenario::Scenario;
use softreach::statics::{NewtonSettings, Start, StaticSolver};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

const BODY: &str = r#"
[material]
model = "neo-hookean"
young = 1.0e6
poisson = 0.3
density = 1000.0

[loads]
gravity = [0.0, 0.0, -9.81]

[fixed]
box = [[-1e-9, -1.0, -1.0], [1e-9, 1.0, 1.0]]

[effector]
point = [0.1, 0.005, 0.005]

[[tendon]]
points = [[0.0, 0.005, 0.009], [0.05, 0.005, 0.009], [0.1, 0.005, 0.009]]
max_tension = 2.0
"#;

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("softreach-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write_msh41(path: &Path, nodes: &[[f64; 3]], tets: &[[usize; 4]], scale: f64) {
    let mut s = String::from("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n");
    writeln!(s, "$Nodes\n1 {n} 1 {n}\n3 1 0 {n}", n = nodes.len()).unwrap();
    for i in 0..nodes.len() {
        writeln!(s, "{}", i + 1).unwrap();
    }
    for p in nodes {
        writeln!(
            s,
            "{:e} {:e} {:e}",
            p[0] * scale,
            p[1] * scale,
            p[2] * scale
        )
        .unwrap();
    }
    s.push_str("$EndNodes\n");
    writeln!(s, "$Elements\n1 {n} 1 {n}\n3 1 4 {n}", n = tets.len()).unwrap();
    for (e, t) in tets.iter().enumerate() {
        writeln!(
            s,
            "{} {} {} {} {}",
            e + 1,
            t[0] + 1,
            t[1] + 1,
            t[2] + 1,
            t[3] + 1
        )
        .unwrap();
    }
    s.push_str("$EndElements\n");
    std::fs::write(path, s).unwrap();
}

fn write_vtk_binary(path: &Path, nodes: &[[f64; 3]], tets: &[[usize; 4]]) {
    let mut b: Vec<u8> = Vec::new();
    b.extend_from_slice(
        b"# vtk DataFile Version 2.0\nexported beam\nBINARY\nDATASET UNSTRUCTURED_GRID\n",
    );
    b.extend_from_slice(format!("POINTS {} double\n", nodes.len()).as_bytes());
    for p in nodes {
        for c in p {
            b.extend_from_slice(&c.to_be_bytes());
        }
    }
    // Tetrahedra plus one triangle per tet (to be skipped).
    let n_cells = 2 * tets.len();
    b.extend_from_slice(
        format!("\nCELLS {} {}\n", n_cells, tets.len() * 5 + tets.len() * 4).as_bytes(),
    );
    for t in tets {
        b.extend_from_slice(&4i32.to_be_bytes());
        for &v in t {
            b.extend_from_slice(&(v as i32).to_be_bytes());
        }
        b.extend_from_slice(&3i32.to_be_bytes());
        for &v in &t[..3] {
            b.extend_from_slice(&(v as i32).to_be_bytes());
        }
    }
    b.extend_from_slice(format!("\nCELL_TYPES {n_cells}\n").as_bytes());
    for _ in tets {
        b.extend_from_slice(&10i32.to_be_bytes());
        b.extend_from_slice(&5i32.to_be_bytes());
    }
    b.push(b'\n');
    std::fs::write(path, b).unwrap();
}

fn solve(sc: &Scenario) -> (Vec<f64>, usize) {
    let (model, report) = sc.build_model().unwrap();
    let mut s = StaticSolver::new(&model, NewtonSettings::default()).unwrap();
    let eq = s.solve(&model, &[1.5], Start::Rest).unwrap();
    let p = model.effector_position(&eq.q);
    (vec![p.x, p.y, p.z], report.skipped_cells)
}

#[test]
fn imported_meshes_match_the_generator() {
    let raw = generate::beam([0.1, 0.01, 0.01], [10, 2, 2]).unwrap();
    let dir = temp_dir("import");
    let generated = Scenario::parse(
        &format!(
            "[mesh]\ngenerator = \"beam\"\nsize = [0.1, 0.01, 0.01]\ncells = [10, 2, 2]\n{BODY}"
        ),
        None,
    )
    .unwrap();
    let (p_gen, _) = solve(&generated);

    write_msh41(&dir.join("beam.msh"), &raw.nodes, &raw.tets, 1000.0);
    let msh_toml = dir.join("beam-msh.toml");
    std::fs::write(
        &msh_toml,
        format!("[mesh]\nfile = \"beam.msh\"\nscale = 0.001\n{BODY}"),
    )
    .unwrap();
    let (p_msh, _) = solve(&Scenario::load(&msh_toml).unwrap());

    write_vtk_binary(&dir.join("beam.vtk"), &raw.nodes, &raw.tets);
    let vtk_toml = dir.join("beam-vtk.toml");
    std::fs::write(&vtk_toml, format!("[mesh]\nfile = \"beam.vtk\"\n{BODY}")).unwrap();
    let (p_vtk, skipped) = solve(&Scenario::load(&vtk_toml).unwrap());
    assert_eq!(skipped, raw.tets.len(), "every triangle cell is skipped");

    let d0 = (p_gen[0] - 0.1).hypot(p_gen[2] - 0.005);
    assert!(d0 > 1e-3, "the tendon and gravity move the tip: {p_gen:?}");
    for (name, p) in [("msh", &p_msh), ("vtk", &p_vtk)] {
        for i in 0..3 {
            assert!(
                (p[i] - p_gen[i]).abs() <= 1e-12 * 0.1 + 1e-9 * d0,
                "{name}: {p:?} vs {p_gen:?}"
            );
        }
    }
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn reoriented_and_unused_nodes_are_reported_not_fatal() {
    let mut raw = generate::beam([0.1, 0.01, 0.01], [4, 1, 1]).unwrap();
    raw.tets[0].swap(0, 1);
    raw.tets[3].swap(2, 3);
    raw.nodes.push([5.0, 5.0, 5.0]);
    let dir = temp_dir("reorient");
    write_msh41(&dir.join("m.msh"), &raw.nodes, &raw.tets, 1.0);
    let toml = dir.join("m.toml");
    std::fs::write(&toml, format!("[mesh]\nfile = \"m.msh\"\n{BODY}")).unwrap();
    let (model, report) = Scenario::load(&toml).unwrap().build_model().unwrap();
    assert_eq!(report.reoriented, vec![0, 3]);
    assert_eq!(report.dropped_nodes, 1);
    assert!(
        model
            .mesh
            .tets
            .iter()
            .enumerate()
            .all(|(e, _)| model.mesh.tet_volume(e) > 0.0)
    );
    std::fs::remove_dir_all(dir).ok();
}
