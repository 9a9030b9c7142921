//! Gmsh physical groups in scenarios: `[[cavity]] surface` and `[[material.region]] volume`.
//!
//! Mesh: the hollow cube of `tests/common/msh.rs` (a 0.03 m cube of 3 × 3 × 3 cells, 6
//! tetrahedra each, the middle cell removed), written by the test as MSH 2.2, 4.1 ASCII and
//! 4.1 binary, linear (4-node tetrahedra, 3-node triangles) and quadratic (10-node, 6-node).
//! Groups: volumes "bottom" (1), "top" (2) and "body" (3, both); surfaces "wall" (7, the
//! hole's wall, every other triangle written with reversed winding) and an unnamed 8 (the
//! outer boundary). MSH 2.2 lists each tetrahedron twice (once per physical group, as Gmsh
//! writes it).
//!
//! Reference for the cavity wall: the wall found from a point in the hole (`inside`), which
//! takes the mesh's boundary components and none of the groups: on every format, file order,
//! model order and refinement level the two must give the same faces, the same rest volume
//! (1e-6 m³, the hole) and the same volume gradient. For the regions: the element counts of the
//! groups as written.

use crate::common::msh::{self, FORMATS, Msh};
use nalgebra::Vector3;
use softreach::mesh::gmsh::read_msh_with_groups;
use softreach::scenario::Scenario;
use softreach::statics::Model;
use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("softreach-groups-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A scenario on `file` with `body` appended (cavities, regions).
fn scenario(d: &Path, file: &str, order: usize, refine: usize, body: &str) -> PathBuf {
    let text = format!(
        r#"
[mesh]
file = "{file}"
order = {order}
refine = {refine}

[material]
young = 1e5
poisson = 0.3

[fixed]
box = [[-1e-6, -1, -1], [1e-6, 1, 1]]

[effector]
point = [0.025, 0.015, 0.015]

[solver]
coarse_start = false
{body}
"#
    );
    let p = d.join(format!("s-{}.toml", file.replace('.', "-")));
    std::fs::write(&p, text).unwrap();
    p
}

fn build(path: &Path) -> Result<Model, String> {
    Scenario::load(path)
        .and_then(|sc| sc.build_model())
        .map(|(m, _)| m)
        .map_err(|e| e.to_string())
}

fn write(d: &Path, name: &str, msh: &Msh, format: &str) -> String {
    let file = format!("{name}.msh");
    std::fs::write(d.join(&file), msh.bytes(format)).unwrap();
    file
}

fn cavity(spec: &str) -> String {
    format!("[[cavity]]\n{spec}\nmax_pressure = 1e4\n")
}

#[test]
fn every_format_reads_the_same_groups() {
    for quadratic in [false, true] {
        let m = msh::hollow_cube(quadratic);
        let mut first = None;
        for format in FORMATS {
            let (raw, groups) = read_msh_with_groups(&m.bytes(format), None)
                .unwrap_or_else(|e| panic!("{format}: {e}"));
            let label = format!("{format}, quadratic {quadratic}");
            // MSH 2.2 lists each tetrahedron once per group: they are merged.
            assert_eq!(raw.tets.len(), m.tets.len(), "{label}");
            assert_eq!(raw.nodes.len(), m.nodes.len(), "{label}");
            for (k, (nodes, v)) in m.tets.iter().enumerate() {
                assert_eq!(raw.tets[k].to_vec(), nodes[..4].to_vec(), "{label} tet {k}");
                if quadratic {
                    assert_eq!(raw.edge_nodes[k].to_vec(), nodes[4..].to_vec(), "{label}");
                }
                let set = &groups.tag_sets[groups.tet_tags[k] as usize];
                assert_eq!(set, &m.volumes[*v], "{label} tet {k}");
            }
            assert_eq!(groups.triangles.len(), m.triangles.len(), "{label}");
            for (k, (t, (nodes, f))) in groups.triangles.iter().zip(&m.triangles).enumerate() {
                assert_eq!(&t.nodes, nodes, "{label} triangle {k}");
                assert_eq!(t.tags, m.surfaces[*f], "{label} triangle {k}");
                assert_eq!(t.element, m.triangle_tag(k), "{label} triangle {k}");
            }
            assert_eq!(groups.tag_of(2, "wall"), Some(msh::WALL), "{label}");
            assert_eq!(groups.tag_of(3, "top"), Some(msh::TOP), "{label}");
            assert_eq!(groups.tag_of(2, "top"), None, "{label}");
            // The same mesh, triangles and names from every format (the sets of tags may be
            // numbered differently).
            let sets: Vec<Vec<i32>> = groups
                .tet_tags
                .iter()
                .map(|&k| groups.tag_sets[k as usize].clone())
                .collect();
            let this = (raw, sets, groups.triangles, groups.names);
            match &first {
                None => first = Some(this),
                Some(f) => assert!(f == &this, "{label} differs from msh22"),
            }
        }
    }
}

/// A cavity wall's faces (sorted node lists), rest volume and volume gradient per node.
type Wall = (BTreeSet<Vec<usize>>, f64, Vec<(usize, Vector3<f64>)>);

/// Faces of cavity 0 as sets of sorted node lists, its rest volume and its volume gradient.
fn wall(model: &Model) -> Wall {
    let c = model.actuators[0].as_cavity().expect("a cavity");
    let faces = c
        .surface
        .faces()
        .iter()
        .map(|f| {
            let mut v = f.clone();
            v.sort_unstable();
            v
        })
        .collect();
    let x = &model.mesh.nodes;
    let mut g = Vec::new();
    c.surface.for_each_gradient(x, |n, v| g.push((n, v)));
    g.sort_by_key(|(n, _)| *n);
    // Sum the contributions per node.
    let mut summed: Vec<(usize, Vector3<f64>)> = Vec::new();
    for (n, v) in g {
        match summed.last_mut() {
            Some((m, w)) if *m == n => *w += v,
            _ => summed.push((n, v)),
        }
    }
    (faces, c.surface.volume(x), summed)
}

#[test]
fn a_surface_group_is_the_wall_found_from_a_point_in_the_hole() {
    let d = dir("wall");
    for quadratic in [false, true] {
        let m = msh::hollow_cube(quadratic);
        for format in FORMATS {
            let file = write(&d, &format!("cube-{format}-{quadratic}"), &m, format);
            for order in [1, 2] {
                for refine in [0, 1] {
                    let label = format!(
                        "{format}, quadratic file {quadratic}, order {order}, refine {refine}"
                    );
                    let by_point = build(&scenario(
                        &d,
                        &file,
                        order,
                        refine,
                        &cavity("inside = [0.015, 0.015, 0.015]"),
                    ))
                    .unwrap_or_else(|e| panic!("{label}: {e}"));
                    let by_group = build(&scenario(
                        &d,
                        &file,
                        order,
                        refine,
                        &cavity("surface = \"wall\""),
                    ))
                    .unwrap_or_else(|e| panic!("{label}: {e}"));
                    let (fa, va, ga) = wall(&by_point);
                    let (fb, vb, gb) = wall(&by_group);
                    let per_side = 2 * 4usize.pow(refine as u32);
                    assert_eq!(fa.len(), 6 * per_side, "{label}");
                    assert_eq!(fa, fb, "{label}: faces");
                    let nodes = if order == 2 { 6 } else { 3 };
                    assert!(fb.iter().all(|f| f.len() == nodes), "{label}");
                    assert!((va - 1e-6).abs() < 1e-18, "{label}: V = {va}");
                    assert!((vb - va).abs() < 1e-20, "{label}: V {vb} vs {va}");
                    // The same gradient, up to the round-off of summing the faces in
                    // another order.
                    assert_eq!(ga.len(), gb.len(), "{label}");
                    let gmax = ga.iter().map(|(_, a)| a.norm()).fold(0.0, f64::max);
                    for ((na, a), (nb, b)) in ga.iter().zip(&gb) {
                        assert_eq!(na, nb, "{label}");
                        assert!((a - b).norm() <= 1e-13 * gmax, "{label}: {a} vs {b}");
                    }
                }
            }
        }
    }
    // By tag: the same wall.
    let m = msh::hollow_cube(true);
    let file = write(&d, "cube-tag", &m, "msh41");
    let by_name = build(&scenario(&d, &file, 2, 0, &cavity("surface = \"wall\""))).unwrap();
    let by_tag = build(&scenario(&d, &file, 2, 0, &cavity("surface = 7"))).unwrap();
    assert_eq!(wall(&by_name).0, wall(&by_tag).0);
}

#[test]
fn a_pressurized_surface_group_inflates_like_the_wall_around_a_point() {
    // The same equilibrium at 5 kPa either way (the models are the same model).
    let d = dir("inflate");
    let m = msh::hollow_cube(false);
    let file = write(&d, "cube", &m, "msh22");
    let solve = |spec: &str| {
        let model = build(&scenario(&d, &file, 2, 0, &cavity(spec))).unwrap();
        let mut solver = softreach::statics::StaticSolver::new(&model, Default::default()).unwrap();
        let eq = solver
            .solve(&model, &[5e3], softreach::statics::Start::Rest)
            .unwrap();
        assert!(eq.converged);
        model.effector_position(&eq.q)
    };
    let (a, b) = (
        solve("inside = [0.015, 0.015, 0.015]"),
        solve("surface = 7"),
    );
    let rest = Vector3::new(0.025, 0.015, 0.015);
    assert!(
        (a - rest).norm() > 1e-6,
        "the tip moved {:e}",
        (a - rest).norm()
    );
    assert!((a - b).norm() <= 1e-12, "{a} vs {b}");
}

fn error_of(d: &Path, file: &str, order: usize, body: &str) -> String {
    match build(&scenario(d, file, order, 0, body)) {
        Ok(_) => panic!("expected an error for\n{body}"),
        Err(e) => e,
    }
}

#[test]
fn surface_errors_name_the_cavity_the_group_and_the_triangles() {
    let d = dir("surface-errors");
    let m = msh::hollow_cube(false);
    let file = write(&d, "cube", &m, "msh41");
    let e = error_of(
        &d,
        &file,
        2,
        &cavity("name = \"bellows\"\nsurface = \"nope\""),
    );
    assert!(
        e.contains("cavity[0].surface")
            && e.contains("cavity bellows")
            && e.contains("no physical surface \"nope\"")
            && e.contains("\"wall\" (tag 7, 12 triangles)")
            && e.contains("tag 8 (108 triangles)"),
        "{e}"
    );
    let e = error_of(&d, &file, 2, &cavity("surface = 99"));
    assert!(e.contains("no physical surface tag 99"), "{e}");
    // A volume group is not a surface.
    let e = error_of(&d, &file, 2, &cavity("surface = \"top\""));
    assert!(e.contains("no physical surface \"top\""), "{e}");

    // A group with a triangle that is no face: three corners of the cube.
    let corner = |p: [f64; 3]| {
        m.nodes
            .iter()
            .position(|q| (0..3).all(|k| (q[k] - p[k]).abs() < 1e-12))
            .unwrap()
    };
    let mut bad = m.clone();
    bad.surfaces.push(vec![9]);
    bad.names.push((2, 9, "bad".into()));
    for (nodes, f) in &m.triangles {
        if *f == 0 {
            bad.triangles.push((nodes.clone(), 2));
        }
    }
    let stray = [[0.0, 0.0, 0.0], [0.03, 0.0, 0.0], [0.0, 0.03, 0.0]].map(corner);
    bad.triangles.push((stray.to_vec(), 2));
    let stray_tag = bad.triangle_tag(bad.triangles.len() - 1);
    for format in FORMATS {
        let file = write(&d, &format!("bad-{format}"), &bad, format);
        let e = error_of(&d, &file, 2, &cavity("surface = \"bad\""));
        assert!(
            e.contains("cavity[0].surface")
                && e.contains("cavity c1")
                && e.contains("physical surface \"bad\" (tag 9)")
                && e.contains("1 of its 13 triangles is not a face of any tetrahedron")
                && e.contains(&format!("Gmsh elements {stray_tag})")),
            "{format}: {e}"
        );
    }

    // A quadratic file whose wall triangle carries another edge's node.
    let mut q = msh::hollow_cube(true);
    let k = q.triangles.iter().position(|(_, f)| *f == 0).unwrap();
    q.triangles[k].0.swap(3, 4);
    let tag = q.triangle_tag(k);
    let file = write(&d, "swapped", &q, "msh22");
    let e = error_of(&d, &file, 2, &cavity("surface = \"wall\""));
    assert!(
        e.contains("1 of its 12 triangles carries edge nodes that are not the mid-edge nodes")
            && e.contains(&format!("Gmsh elements {tag})")),
        "{e}"
    );

    // 6-node triangles on 4-node tetrahedra.
    let mut mixed = msh::hollow_cube(true);
    for (nodes, _) in &mut mixed.tets {
        nodes.truncate(4);
    }
    let file = write(&d, "mixed", &mixed, "msh41-binary");
    let e = error_of(&d, &file, 2, &cavity("surface = \"wall\""));
    assert!(
        e.contains("12 of its 12 triangles are 6-node triangles, but the tetrahedra have 4 nodes"),
        "{e}"
    );

    // `surface` on a VTK mesh; and the keys' own checks.
    let vtk = write_vtk(&d, &m);
    let e = error_of(&d, &vtk, 2, &cavity("surface = \"wall\""));
    assert!(
        e.contains("cavity[0].surface") && e.contains("not a Gmsh .msh file"),
        "{e}"
    );
    for (spec, want) in [
        (
            "surface = \"wall\"\ninside = [0.015, 0.015, 0.015]",
            "give either `inside` or `surface`",
        ),
        ("min_pressure = 0.0", "give `inside = [x, y, z]`"),
        ("surface = 0", "a physical tag is a positive integer"),
        ("surface = -7", "a physical tag is a positive integer"),
        ("surface = \"\"", "the group name is empty"),
        ("surface = 7.5", "a physical group's name (a string) or tag"),
    ] {
        let e = error_of(&d, &file, 2, &cavity(spec));
        assert!(e.contains("cavity") && e.contains(want), "{spec}: {e}");
    }
}

/// The mesh of `m` (linear tetrahedra) as legacy VTK, with no groups.
fn write_vtk(d: &Path, m: &Msh) -> String {
    let mut s =
        String::from("# vtk DataFile Version 2.0\ncube\nASCII\nDATASET UNSTRUCTURED_GRID\n");
    writeln!(s, "POINTS {} double", m.nodes.len()).unwrap();
    for p in &m.nodes {
        writeln!(s, "{:e} {:e} {:e}", p[0], p[1], p[2]).unwrap();
    }
    writeln!(s, "CELLS {} {}", m.tets.len(), 5 * m.tets.len()).unwrap();
    for (t, _) in &m.tets {
        writeln!(s, "4 {} {} {} {}", t[0], t[1], t[2], t[3]).unwrap();
    }
    writeln!(s, "CELL_TYPES {}", m.tets.len()).unwrap();
    for _ in &m.tets {
        writeln!(s, "10").unwrap();
    }
    std::fs::write(d.join("cube.vtk"), s).unwrap();
    "cube.vtk".into()
}

fn region(spec: &str) -> String {
    format!("[[material.region]]\n{spec}\n")
}

#[test]
fn volume_regions_take_the_groups_elements() {
    let d = dir("regions");
    let m = msh::hollow_cube(false);
    let n_top = m.tets.iter().filter(|(_, v)| *v == 1).count();
    let n_bottom = m.tets.len() - n_top;
    assert!(n_top > 0 && n_bottom > 0);
    for format in FORMATS {
        let file = write(&d, &format!("cube-{format}"), &m, format);
        for refine in [0, 1] {
            let f = 8usize.pow(refine as u32);
            let body = region("name = \"stiff\"\nyoung = 3e5\nvolume = \"top\"");
            let model = build(&scenario(&d, &file, 2, refine, &body)).unwrap();
            let em = &model.element_materials;
            assert_eq!(
                em.counts(model.mesh.n_tets()),
                vec![f * n_bottom, f * n_top]
            );
            assert_eq!(em.regions[0].young, 3e5);
            assert_eq!(em.regions[0].poisson, 0.3, "left out: [material]'s");
            // The stiff elements are the top entity's (and their children).
            for (e, &k) in em.of_element.iter().enumerate() {
                assert_eq!(
                    k == 1,
                    m.tets[e / f].1 == 1,
                    "{format} refine {refine} element {e}"
                );
            }
            // By tag, and the last region wins.
            let body = region("young = 2e5\nvolume = 3") + &region("young = 3e5\nvolume = 2");
            let model = build(&scenario(&d, &file, 1, refine, &body)).unwrap();
            let counts = model.element_materials.counts(model.mesh.n_tets());
            assert_eq!(counts, vec![0, f * n_bottom, f * n_top], "{format}");
        }
    }
    let file = write(&d, "cube", &m, "msh41");
    let e = error_of(&d, &file, 2, &region("young = 2e5\nvolume = \"nope\""));
    assert!(
        e.contains("material.region[0].volume")
            && e.contains("region r1")
            && e.contains("no physical volume \"nope\"")
            && e.contains(&format!("\"bottom\" (tag 1, {n_bottom} tetrahedra)"))
            && e.contains(&format!("\"top\" (tag 2, {n_top} tetrahedra)"))
            && e.contains(&format!("\"body\" (tag 3, {} tetrahedra)", m.tets.len())),
        "{e}"
    );
    let e = error_of(&d, &file, 2, &region("young = 2e5\nvolume = 7"));
    assert!(e.contains("no physical volume tag 7"), "{e}");
    let vtk = write_vtk(&d, &m);
    let e = error_of(&d, &vtk, 2, &region("young = 2e5\nvolume = \"top\""));
    assert!(
        e.contains("material.region[0].volume")
            && e.contains("not a Gmsh .msh file")
            && e.contains("use `box` instead"),
        "{e}"
    );
    let e = error_of(
        &d,
        &file,
        2,
        &region("young = 2e5\nbox = [[1, 1, 1], [2, 2, 2]]"),
    );
    assert!(
        e.contains("material.region[0].box") && e.contains("region r1 contains no element"),
        "{e}"
    );
    for (spec, key, want) in [
        (
            "young = 2e5\nvolume = 2\nbox = [[0, 0, 0], [1, 1, 1]]",
            "material.region[0].volume",
            "give either `box` or `volume`",
        ),
        ("young = 2e5", "material.region[0]", "give `box = "),
        ("volume = 2", "material.region[0]", "gives no material"),
        (
            "poisson = 0.5\nvolume = 2",
            "material.region[0].poisson",
            "poisson",
        ),
        (
            "young = -1.0\nvolume = 2",
            "material.region[0].young",
            "young",
        ),
        (
            "density = -1.0\nvolume = 2",
            "material.region[0].density",
            "density",
        ),
        (
            "young = 2e5\nbox = [[1, 0, 0], [0, 1, 1]]",
            "material.region[0].box",
            "min <= max",
        ),
        (
            "young = 2e5\nvolume = 0",
            "material.region[0].volume",
            "positive integer",
        ),
        (
            "young = 2e5\nshape = 1",
            "material.region",
            "unknown field `shape`",
        ),
    ] {
        let e = error_of(&d, &file, 2, &region(spec));
        assert!(e.contains(key) && e.contains(want), "{spec}: {e}");
    }
}

#[test]
fn regions_need_a_gmsh_file_for_volume_and_are_listed_by_the_mesh_command() {
    let text = |region: &str| {
        format!(
            r#"
[mesh]
generator = "beam"
size = [0.1, 0.01, 0.01]
cells = [10, 1, 1]
[material]
young = 1e6
poisson = 0.3
{region}
"#
        )
    };
    let e = Scenario::parse(&text("[[material.region]]\nyoung = 2e6\nvolume = 1"), None)
        .unwrap()
        .build_model()
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("the mesh is generated") && e.contains("use `box` instead"),
        "{e}"
    );

    let d = dir("mesh-cli");
    let p = d.join("beam.toml");
    let body =
        "[[material.region]]\nname = \"tip\"\nyoung = 3e6\nbox = [[0.05, 0, 0], [0.1, 0.01, 0.01]]";
    std::fs::write(&p, text(body)).unwrap();
    let run = |json: bool| {
        let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_softreach"));
        c.arg("mesh").arg(&p);
        if json {
            c.arg("--json");
        }
        let out = c.output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8(out.stdout).unwrap()
    };
    let js: serde_json::Value = serde_json::from_str(&run(true)).unwrap();
    let mats = js["materials"].as_array().unwrap();
    assert_eq!(mats.len(), 2);
    assert_eq!(mats[0]["name"], "default");
    assert_eq!(mats[0]["elements"], 30);
    assert_eq!(mats[1]["name"], "tip");
    assert_eq!(mats[1]["elements"], 30);
    assert_eq!(mats[1]["young"], 3e6);
    let text = run(false);
    assert!(
        text.contains("materials     2") && text.contains("tip         30 elements"),
        "{text}"
    );
}
