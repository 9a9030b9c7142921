//! Imported meshes give the same model as the built-in generator.
//!
//! Reference: the generator itself. The beam of `scenarios/beam-small.toml` is written out by this
//! test as Gmsh 4.1 ASCII (in millimetres, read back with `scale = 0.001`) and as big-endian binary
//! legacy VTK (metres, with extra triangle cells that must be skipped), then solved at the same
//! tensions as the generated mesh. Tolerance: displacements equal to 1e-12 relative (the meshes are
//! identical up to the mm round trip).
//!
//! Quadratic files (Gmsh element type 11, VTK_QUADRATIC_TETRA) are checked the same way against
//! the generator's quadratic beam, and linear files are elevated unless `[mesh] order = 1`.

use softreach::mesh::{Order, TetMesh, generate};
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

# The generated and the imported meshes are compared through their solves: both take the same
# path (no start from a coarser generated mesh, which only the generator has).
[solver]
coarse_start = false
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

/// The generated 10 × 2 × 2 beam the imported files are compared with.
fn generated_beam() -> Scenario {
    Scenario::parse(
        &format!(
            "[mesh]\ngenerator = \"beam\"\nsize = [0.1, 0.01, 0.01]\ncells = [10, 2, 2]\n{BODY}"
        ),
        None,
    )
    .unwrap()
}

#[test]
fn imported_meshes_match_the_generator() {
    let raw = generate::beam([0.1, 0.01, 0.01], [10, 2, 2]).unwrap();
    let dir = temp_dir("import");
    let (p_gen, _) = solve(&generated_beam());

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

/// Gmsh's node order of a 10-node tetrahedron as positions in ours (corners, then mid-edge nodes
/// in `mesh::EDGES` order): Gmsh's nodes 8 and 9 lie on edges (3,2) and (3,1), our slots 9 and 8.
const GMSH_FROM_OURS: [usize; 10] = [0, 1, 2, 3, 4, 5, 6, 7, 9, 8];

/// A quadratic mesh as MSH 2.2 ASCII (element type 11), plus one 6-node triangle (type 9).
fn write_msh22_quadratic(path: &Path, mesh: &TetMesh) {
    let mut s = String::from("$MeshFormat\n2.2 0 8\n$EndMeshFormat\n");
    writeln!(s, "$Nodes\n{}", mesh.n_nodes()).unwrap();
    for (i, p) in mesh.nodes.iter().enumerate() {
        writeln!(s, "{} {:e} {:e} {:e}", i + 1, p.x, p.y, p.z).unwrap();
    }
    writeln!(s, "$EndNodes\n$Elements\n{}", mesh.n_tets() + 1).unwrap();
    writeln!(s, "1 9 2 0 1 1 2 3 4 5 6").unwrap();
    for e in 0..mesh.n_tets() {
        let ours: Vec<usize> = mesh.element_nodes(e).collect();
        let tags: Vec<String> = GMSH_FROM_OURS
            .iter()
            .map(|&k| (ours[k] + 1).to_string())
            .collect();
        writeln!(s, "{} 11 2 0 1 {}", e + 2, tags.join(" ")).unwrap();
    }
    s.push_str("$EndElements\n");
    std::fs::write(path, s).unwrap();
}

/// A quadratic mesh as ASCII legacy VTK (`VTK_QUADRATIC_TETRA`, our order is VTK's).
fn write_vtk_quadratic(path: &Path, mesh: &TetMesh) {
    let mut s = String::from("# vtk DataFile Version 3.0\nquadratic beam\nASCII\n");
    writeln!(
        s,
        "DATASET UNSTRUCTURED_GRID\nPOINTS {} double",
        mesh.n_nodes()
    )
    .unwrap();
    for p in &mesh.nodes {
        writeln!(s, "{:e} {:e} {:e}", p.x, p.y, p.z).unwrap();
    }
    writeln!(s, "CELLS {} {}", mesh.n_tets(), 11 * mesh.n_tets()).unwrap();
    for e in 0..mesh.n_tets() {
        let ids: Vec<String> = mesh.element_nodes(e).map(|v| v.to_string()).collect();
        writeln!(s, "10 {}", ids.join(" ")).unwrap();
    }
    writeln!(s, "CELL_TYPES {}", mesh.n_tets()).unwrap();
    for _ in 0..mesh.n_tets() {
        writeln!(s, "24").unwrap();
    }
    std::fs::write(path, s).unwrap();
}

#[test]
fn quadratic_files_round_trip_through_a_scenario() {
    let raw = generate::beam([0.1, 0.01, 0.01], [10, 2, 2]).unwrap();
    let (linear, _) = TetMesh::try_new(raw, 1.0, None).unwrap();
    let quadratic = linear.elevate(|_, _, mid| mid);
    let dir = temp_dir("import-p2");
    let (p_gen, _) = solve(&generated_beam());

    write_msh22_quadratic(&dir.join("beam2.msh"), &quadratic);
    write_vtk_quadratic(&dir.join("beam2.vtk"), &quadratic);
    for (file, skipped) in [("beam2.msh", 1), ("beam2.vtk", 0)] {
        let toml = dir.join(format!("{file}.toml"));
        std::fs::write(&toml, format!("[mesh]\nfile = \"{file}\"\n{BODY}")).unwrap();
        let sc = Scenario::load(&toml).unwrap();
        let (model, report) = sc.build_model().unwrap();
        assert_eq!(model.mesh.order(), Order::Quadratic, "{file}");
        assert_eq!(
            model.mesh, quadratic,
            "{file}: the mesh read back is the one written"
        );
        assert_eq!(report.skipped_cells, skipped, "{file}");
        let (p, _) = solve(&sc);
        for i in 0..3 {
            assert!(
                (p[i] - p_gen[i]).abs() <= 1e-12 * 0.1,
                "{file}: {p:?} vs {p_gen:?}"
            );
        }
        // `order = 1` keeps only the corners.
        let toml1 = dir.join(format!("{file}-1.toml"));
        std::fs::write(
            &toml1,
            format!("[mesh]\nfile = \"{file}\"\norder = 1\n{BODY}"),
        )
        .unwrap();
        let (model, _) = Scenario::load(&toml1).unwrap().build_model().unwrap();
        assert_eq!(model.mesh, linear, "{file} with order = 1");
    }
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn linear_files_are_elevated_unless_order_is_1() {
    let raw = generate::beam([0.1, 0.01, 0.01], [4, 1, 1]).unwrap();
    let dir = temp_dir("import-elevate");
    write_msh41(&dir.join("m.msh"), &raw.nodes, &raw.tets, 1.0);
    let build = |order: &str| {
        let toml = dir.join("m.toml");
        std::fs::write(&toml, format!("[mesh]\nfile = \"m.msh\"\n{order}{BODY}")).unwrap();
        Scenario::load(&toml).unwrap().build_model().unwrap().0
    };
    let default = build("");
    assert_eq!(default.mesh.order(), Order::Quadratic);
    assert_eq!(default.mesh.n_tets(), raw.tets.len());
    assert!(default.mesh.n_nodes() > raw.nodes.len());
    assert_eq!(default.elements.n_nodes, 10);
    let linear = build("order = 1\n");
    assert_eq!(linear.mesh.order(), Order::Linear);
    assert_eq!(linear.mesh.n_nodes(), raw.nodes.len());
    assert_eq!(linear.elements.n_nodes, 4);
    let quadratic = build("order = 2\n");
    assert_eq!(quadratic.mesh, default.mesh);
    std::fs::remove_dir_all(dir).ok();
}

/// `softreach mesh FILE ARGS...`: its standard output.
fn mesh_command(scenario: &Path, args: &[&str]) -> String {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_softreach"))
        .arg("mesh")
        .arg(scenario)
        .args(args)
        .env_remove("RUST_LOG")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn mesh_command_reports_the_order_and_writes_quadratic_cells() {
    let raw = generate::beam([0.1, 0.01, 0.01], [4, 1, 1]).unwrap();
    let dir = temp_dir("mesh-command");
    write_msh41(&dir.join("m.msh"), &raw.nodes, &raw.tets, 1.0);
    let p2 = dir.join("p2.toml");
    std::fs::write(&p2, format!("[mesh]\nfile = \"m.msh\"\n{BODY}")).unwrap();
    let p1 = dir.join("p1.toml");
    std::fs::write(&p1, format!("[mesh]\nfile = \"m.msh\"\norder = 1\n{BODY}")).unwrap();

    let text = mesh_command(&p2, &[]);
    assert!(
        text.contains("elements      quadratic (10-node tetrahedra)\n"),
        "{text}"
    );
    let text = mesh_command(&p1, &[]);
    assert!(
        text.contains("elements      linear (4-node tetrahedra)\n"),
        "{text}"
    );
    for (toml, order) in [(&p1, 1), (&p2, 2)] {
        let js: serde_json::Value = serde_json::from_str(&mesh_command(toml, &["--json"])).unwrap();
        assert_eq!(js["order"], order);
        // A straight-sided box: both orders give its volume.
        let v = js["volume"].as_f64().unwrap();
        assert!((v - 1e-5).abs() < 1e-15, "order {order}: {v}");
    }

    let vtu = dir.join("m.vtu");
    mesh_command(&p2, &["--vtu", vtu.to_str().unwrap()]);
    let xml = std::fs::read_to_string(&vtu).unwrap();
    let array = |name: &str| -> Vec<String> {
        let key = format!(r#"Name="{name}""#);
        let start = xml.find(&key).unwrap();
        let open = start + xml[start..].find('>').unwrap() + 1;
        let close = open + xml[open..].find("</DataArray>").unwrap();
        xml[open..close]
            .split_whitespace()
            .map(str::to_string)
            .collect()
    };
    let n_tets = raw.tets.len();
    assert_eq!(array("types"), vec!["24".to_string(); n_tets]);
    assert_eq!(array("connectivity").len(), 10 * n_tets);
    assert_eq!(array("radius_ratio").len(), n_tets);
    let (model, _) = Scenario::load(&p2).unwrap().build_model().unwrap();
    assert_eq!(array("fixed").len(), model.mesh.n_nodes());
    std::fs::remove_dir_all(dir).ok();
}
