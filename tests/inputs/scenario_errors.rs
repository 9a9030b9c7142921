//! Every way a scenario can be rejected, and what the message says.
//!
//! Reference: the contract in `src/scenario/`: unknown keys are errors, and
//! every error names the file, the line and column and the key (`material.poisson`), or for mesh
//! files the file (and line, for text formats) and the offending element ids.
//! Inputs: a valid base scenario (beam generator, box 0.1 × 0.01 × 0.01 m, cells 4 × 1 × 1, one
//! tendon, one point load) with one line replaced per case, parsed as `x.toml`; mesh-file cases
//! write Gmsh 2.2 files into a fresh directory under the system temp dir and use
//! `Scenario::load`.
//! Checks: each case is rejected (never a panic), the message starts with `x.toml:LINE:COL` of the
//! offending key or value (LINE and COL computed from the text), names the dotted key (validation
//! errors; TOML syntax, type and missing-key errors come from serde with the position and the
//! bare key or value only), and says what was wrong (the value, the range, the mesh extent...).
//! Exact string checks, no tolerance.

use softreach::scenario::Scenario;
use std::path::{Path, PathBuf};

use crate::common::scenario_text;
use scenario_text::{position, replace_key};

const BASE: &str = r#"description = "error-path fixture"

[mesh]
generator = "beam"
size = [0.1, 0.01, 0.01]
cells = [4, 1, 1]

[material]
model = "neo-hookean"
young = 1.0e6
poisson = 0.3
density = 1000.0

[loads]
gravity = [0.0, 0.0, -9.81]

[[loads.point]]
at = [0.1, 0.005, 0.005]
force = [0.0, 0.0, -0.01]

[fixed]
box = [[0.0, 0.0, 0.0], [0.0, 0.01, 0.01]]

[effector]
point = [0.1, 0.005, 0.005]

[[tendon]]
name = "top"
points = [[0.0, 0.005, 0.009], [0.05, 0.005, 0.009], [0.1, 0.005, 0.009]]
min_tension = 0.0
max_tension = 2.0

[solver]
rtol = 1e-9
"#;

/// BASE with the line starting with `key =` inside `[table]` replaced by `line`.
fn with(table: &str, key: &str, line: &str) -> String {
    replace_key(BASE, table, key, line)
}

/// The error of parsing and building `text` as `x.toml`.
fn error(text: &str) -> String {
    let result =
        Scenario::parse(text, Some(Path::new("x.toml"))).and_then(|s| s.build_model().map(|_| ()));
    match result {
        Ok(()) => panic!("accepted:\n{text}"),
        Err(e) => {
            let m = e.to_string();
            println!("{m}");
            m
        }
    }
}

/// Asserts `msg` starts with `x.toml:LINE:COL` for the position of `needle` in `text`, and
/// contains every string in `parts`.
fn check(msg: &str, text: &str, needle: &str, parts: &[&str]) {
    let (l, c) = position(text, needle);
    let at = format!("x.toml:{l}:{c}: ");
    assert!(
        msg.starts_with(&at),
        "expected `{at}` at the start of: {msg}"
    );
    for p in parts {
        assert!(msg.contains(p), "expected `{p}` in: {msg}");
    }
}

#[test]
fn base_scenario_is_valid() {
    let (model, _) = Scenario::parse(BASE, Some(Path::new("x.toml")))
        .unwrap()
        .build_model()
        .unwrap();
    assert_eq!(model.n_actuators(), 1);
}

#[test]
fn toml_syntax_error_gives_line_and_column() {
    let text = with("material", "young", "young = = 1.0e6");
    let msg = error(&text);
    check(&msg, &text, "= 1.0e6", &[]);
    // An unclosed array: the error is where the parser gave up (the next line's key).
    let text = with("mesh", "size", "size = [0.1, 0.01");
    let msg = error(&text);
    let (l, _) = position(&text, "size = [");
    assert!(msg.starts_with("x.toml:"), "{msg}");
    let line: usize = msg.split(':').nth(1).unwrap().parse().unwrap();
    assert!(
        line == l || line == l + 1,
        "line {line} for an error opened on line {l}: {msg}"
    );
}

#[test]
fn unknown_key_is_named_with_its_position() {
    let text = with("material", "young", "youngs = 1.0e6");
    let msg = error(&text);
    check(&msg, &text, "youngs", &["unknown field `youngs`", "young"]);
    let text = BASE.replace("[solver]", "[solver]\nmax_iter = 3");
    let msg = error(&text);
    check(
        &msg,
        &text,
        "max_iter",
        &["unknown field `max_iter`", "max_iterations"],
    );
    let text = BASE.replace("[solver]", "[solvers]");
    let msg = error(&text);
    check(&msg, &text, "solvers", &["unknown field `solvers`"]);
}

#[test]
fn missing_required_key_is_reported_at_its_table() {
    let text = with("material", "poisson", "");
    let msg = error(&text);
    check(&msg, &text, "[material]", &["missing field `poisson`"]);
    let text = with("tendon", "max_tension", "");
    let msg = error(&text);
    check(&msg, &text, "[[tendon]]", &["missing field `max_tension`"]);
}

#[test]
fn inline_tables_and_later_array_items_are_located() {
    // The key inside an inline table.
    let start = BASE.find("[material]").unwrap();
    let end = BASE.find("[loads]").unwrap();
    let text = format!(
        "material = {{ model = \"stvk\", young = 1.0e6, poisson = 0.5 }}\n{}{}",
        &BASE[..start],
        &BASE[end..]
    );
    let msg = error(&text);
    check(&msg, &text, "poisson = 0.5", &["material.poisson", "0.5"]);
    // The second [[tendon]] and the second [[loads.point]].
    let text = format!(
        "{BASE}\n[[tendon]]\npoints = [[0.0, 0.005, 0.005], [0.05, 0.005, 0.005]]\nmin_tension = 3.0\nmax_tension = 2.5\n"
    );
    let msg = error(&text);
    check(
        &msg,
        &text,
        "max_tension = 2.5",
        &["tendon[1].max_tension", "2.5"],
    );
    let text = BASE.replace(
        "[fixed]",
        "[[loads.point]]\nat = [0.05, 0.005, -0.5]\nforce = [0.0, 0.0, 1.0]\n\n[fixed]",
    );
    let msg = error(&text);
    check(
        &msg,
        &text,
        "at = [0.05, 0.005, -0.5]",
        &["loads.point[1].at", "outside the mesh"],
    );
}

/// serde type errors carry the position of the value but not the dotted key: `Scenario::parse`
/// keeps only `toml::de::Error::message()` (see the report).
#[test]
fn wrong_type_is_reported_at_the_value() {
    let text = with("material", "young", "young = \"soft\"");
    let msg = error(&text);
    check(&msg, &text, "\"soft\"", &["string", "soft"]);
    let text = with("mesh", "cells", "cells = [4, 1.5, 1]");
    let msg = error(&text);
    check(&msg, &text, "1.5", &["1.5"]);
    let text = with("material", "model", "model = \"hookean\"");
    let msg = error(&text);
    check(
        &msg,
        &text,
        "\"hookean\"",
        &["hookean", "neo-hookean", "stvk", "linear"],
    );
}

#[test]
fn material_constants_out_of_range_name_the_field() {
    for (key, line, value) in [
        ("poisson", "poisson = 0.5", "0.5"),
        ("poisson", "poisson = -0.1", "-0.1"),
        ("young", "young = -1.0", "-1"),
        ("young", "young = 0.0", "0"),
        ("young", "young = nan", "NaN"),
        ("young", "young = inf", "inf"),
        ("density", "density = -1.0", "-1"),
    ] {
        let text = with("material", key, line);
        let msg = error(&text);
        check(&msg, &text, line, &[&format!("material.{key}"), value]);
    }
}

#[test]
fn tendon_bounds_and_geometry_errors_name_the_tendon() {
    let text = with("tendon", "max_tension", "max_tension = 0.5")
        .replace("min_tension = 0.0", "min_tension = 1.0");
    let msg = error(&text);
    check(
        &msg,
        &text,
        "max_tension = 0.5",
        &["tendon[0].max_tension", "min_tension", "0.5"],
    );

    let text = with("tendon", "min_tension", "min_tension = -1.0");
    let msg = error(&text);
    check(
        &msg,
        &text,
        "min_tension = -1",
        &["tendon[0].min_tension", "-1"],
    );

    // A guide point beyond the tip (x = 0.12 > 0.1).
    let text = with(
        "tendon",
        "points",
        "points = [[0.0, 0.005, 0.009], [0.05, 0.005, 0.009], [0.12, 0.005, 0.009]]",
    );
    let msg = error(&text);
    check(
        &msg,
        &text,
        "points = [[",
        &[
            "tendon[0].points",
            "guide point 2",
            "outside the mesh",
            "0.120000",
        ],
    );

    // Two coincident points.
    let text = with(
        "tendon",
        "points",
        "points = [[0.0, 0.005, 0.009], [0.05, 0.005, 0.009], [0.05, 0.005, 0.009]]",
    );
    let msg = error(&text);
    check(
        &msg,
        &text,
        "points = [[",
        &["tendon[0].points", "coincide"],
    );

    // Only an anchor.
    let text = with("tendon", "points", "points = [[0.0, 0.005, 0.009]]");
    let msg = error(&text);
    check(&msg, &text, "points = [[", &["tendon[0].points", "guide"]);

    // Neither points nor route.
    let text = with("tendon", "points", "");
    let msg = error(&text);
    assert!(
        msg.contains("tendon[0]") && msg.contains("points") && msg.contains("route"),
        "{msg}"
    );
}

#[test]
fn embedded_points_outside_the_mesh_are_rejected() {
    let text = with("effector", "point", "point = [0.1, 0.005, 0.02]");
    let msg = error(&text);
    check(
        &msg,
        &text,
        "point = [0.1, 0.005, 0.02]",
        &["effector.point", "outside the mesh", "0.020000"],
    );

    let text = with("loads.point", "at", "at = [0.2, 0.005, 0.005]");
    let msg = error(&text);
    check(
        &msg,
        &text,
        "at = [0.2",
        &["loads.point[0].at", "outside the mesh", "0.200000"],
    );
}

#[test]
fn fixed_boxes_that_fix_nothing_or_everything_are_rejected() {
    let text = with("fixed", "box", "box = [[0.5, 0.5, 0.5], [0.6, 0.6, 0.6]]");
    let msg = error(&text);
    check(
        &msg,
        &text,
        "box = [[0.5",
        &["fixed.box", "no mesh node", "0.100000"],
    );

    let text = with(
        "fixed",
        "box",
        "box = [[-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]]",
    );
    let msg = error(&text);
    check(&msg, &text, "box = [[-1.0", &["fixed.box", "every node"]);

    let text = with("fixed", "box", "box = [[0.1, 0.0, 0.0], [0.0, 0.01, 0.01]]");
    let msg = error(&text);
    check(&msg, &text, "box = [[0.1", &["fixed.box", "min <= max"]);
}

#[test]
fn other_validated_keys_name_the_field() {
    for (table, key, line, parts) in [
        (
            "solver",
            "rtol",
            "rtol = 2.0",
            vec!["solver.rtol", "(0, 1)", "2"],
        ),
        (
            "mesh",
            "generator",
            "generator = \"sphere\"",
            vec!["mesh.generator", "sphere"],
        ),
        (
            "mesh",
            "cells",
            "cells = [4, 0, 1]",
            vec!["mesh", "cells[1]"],
        ),
        (
            "mesh",
            "size",
            "size = [0.1, -0.01, 0.01]",
            vec!["mesh", "size[1]"],
        ),
        (
            "loads",
            "gravity",
            "gravity = [0.0, nan, 0.0]",
            vec!["loads.gravity", "finite"],
        ),
    ] {
        let text = with(table, key, line);
        let msg = error(&text);
        // Generator failures point at the name in the [mesh] table header.
        let needle = if key == "cells" || key == "size" {
            "mesh]"
        } else {
            line
        };
        check(&msg, &text, needle, &parts);
    }
}

#[test]
fn mesh_refine_out_of_range_names_the_field() {
    for (line, parts) in [
        ("refine = 4", vec!["mesh.refine", "0..=3", "got 4", "by 8"]),
        ("refine = -1", vec!["mesh.refine", "0..=3", "got -1"]),
    ] {
        let text = with("mesh", "cells", &format!("cells = [4, 1, 1]\n{line}"));
        let msg = error(&text);
        check(&msg, &text, line, &parts);
    }
    // More tetrahedra than the generator limit after refining: named at `refine`, before
    // anything is generated (6 · 100 · 100 · 10 = 600000 tets, 64 times that at 2 levels).
    let text = with("mesh", "cells", "cells = [100, 100, 10]\nrefine = 2");
    let msg = error(&text);
    check(
        &msg,
        &text,
        "refine = 2",
        &[
            "mesh.refine",
            "600000 tetrahedra",
            "38400000",
            "1000000",
            "fewer levels",
        ],
    );
    // Not an integer: a type error at the value.
    let text = with("mesh", "cells", "cells = [4, 1, 1]\nrefine = 1.5");
    let msg = error(&text);
    check(&msg, &text, "1.5", &["1.5"]);
}

/// A quadratic file whose element is too curved to refine: its mid-edge node of (0,1) lies
/// beyond the opposite edge, so a child would turn inside out. The error names the file, the
/// key and the element, and comes before any solve.
#[test]
fn refining_a_strongly_curved_quadratic_file_is_an_error() {
    let dir = temp_dir("curved");
    let mut nodes = vec![
        (1, [0.0, 0.0, 0.0]),
        (2, [1.0, 0.0, 0.0]),
        (3, [0.0, 1.0, 0.0]),
        (4, [0.0, 0.0, 1.0]),
    ];
    // Gmsh's 10-node order: (0,1) (1,2) (2,0) (0,3) (2,3) (1,3).
    for (k, [i, j]) in [[0, 1], [1, 2], [2, 0], [0, 3], [2, 3], [1, 3]]
        .iter()
        .enumerate()
    {
        let (a, b) = (nodes[*i].1, nodes[*j].1);
        let mid = [0, 1, 2].map(|d| 0.5 * (a[d] + b[d]));
        nodes.push((5 + k, if k == 0 { [0.5, 2.0, 2.0] } else { mid }));
    }
    std::fs::write(
        dir.join("curved.msh"),
        msh22(&nodes, &[(1, 11, (1..=10).collect())]),
    )
    .unwrap();
    let path = file_scenario(&dir, "curved.msh");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("[mesh]\n", "[mesh]\nrefine = 1\n");
    std::fs::write(&path, text).unwrap();
    let msg = load_error(&path);
    for part in [
        "curved.msh",
        "refine",
        "level 1 of 1",
        "negative volume",
        "element ids: 0",
    ] {
        assert!(msg.contains(part), "expected `{part}` in: {msg}");
    }
    // Without `refine` the same file is accepted up to the model (no fixed node check here).
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("refine = 1\n", "");
    std::fs::write(&path, text).unwrap();
    assert!(Scenario::load(&path).unwrap().build_mesh().is_ok());
}

/// A fresh directory for this test's files.
fn temp_dir(name: &str) -> PathBuf {
    scenario_text::temp_dir("scenario-errors", name)
}

/// A scenario reading `mesh_file`, written into `dir`; returns the path of the scenario.
fn file_scenario(dir: &Path, mesh_file: &str) -> PathBuf {
    let text = format!(
        "[mesh]\nfile = \"{mesh_file}\"\n\n[material]\nyoung = 1.0e6\npoisson = 0.3\n\n[fixed]\nbox = [[0.0, 0.0, 0.0], [0.0, 1.0, 1.0]]\n"
    );
    let path = dir.join("scenario.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn load_error(path: &Path) -> String {
    match Scenario::load(path).and_then(|s| s.build_model().map(|_| ())) {
        Ok(()) => panic!("{} accepted", path.display()),
        Err(e) => {
            let m = e.to_string();
            println!("{m}");
            m
        }
    }
}

/// A Gmsh 2.2 ASCII file with the given nodes (tag, x, y, z) and elements (tag, type, nodes).
fn msh22(nodes: &[(usize, [f64; 3])], elements: &[(usize, usize, Vec<usize>)]) -> String {
    let mut s = String::from("$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n");
    s.push_str(&format!("{}\n", nodes.len()));
    for (t, p) in nodes {
        s.push_str(&format!("{t} {} {} {}\n", p[0], p[1], p[2]));
    }
    s.push_str(&format!("$EndNodes\n$Elements\n{}\n", elements.len()));
    for (t, ty, n) in elements {
        let n: Vec<String> = n.iter().map(|v| v.to_string()).collect();
        s.push_str(&format!("{t} {ty} 2 1 1 {}\n", n.join(" ")));
    }
    s.push_str("$EndElements\n");
    s
}

#[test]
fn mesh_file_errors_name_the_file() {
    let dir = temp_dir("mesh");
    let corner = |x: f64, y: f64, z: f64| [x, y, z];
    let nodes = [
        (1, corner(0.0, 0.0, 0.0)),
        (2, corner(1.0, 0.0, 0.0)),
        (3, corner(0.0, 1.0, 0.0)),
        (4, corner(0.0, 0.0, 1.0)),
        (5, corner(1.0, 1.0, 0.0)),
        (6, corner(0.5, 0.5, 0.0)),
    ];

    // Missing file.
    let sc = file_scenario(&dir, "missing.msh");
    let msg = load_error(&sc);
    assert!(
        msg.contains("missing.msh") && msg.contains("mesh.file") && msg.contains("does not exist"),
        "{msg}"
    );

    // Garbage.
    std::fs::write(
        dir.join("garbage.msh"),
        "this is not a mesh\n\u{1}\u{2}\u{3}\n",
    )
    .unwrap();
    let sc = file_scenario(&dir, "garbage.msh");
    let msg = load_error(&sc);
    assert!(
        msg.contains("garbage.msh:1") && msg.contains("$MeshFormat"),
        "{msg}"
    );

    // Truncated: the $Nodes count promises more than the file has.
    let truncated =
        msh22(&nodes, &[(10, 4, vec![1, 2, 3, 4])]).replace("$Nodes\n6\n", "$Nodes\n60\n");
    std::fs::write(dir.join("truncated.msh"), truncated).unwrap();
    let sc = file_scenario(&dir, "truncated.msh");
    let msg = load_error(&sc);
    assert!(msg.contains("truncated.msh:"), "{msg}");

    // No tetrahedra: two triangles only.
    std::fs::write(
        dir.join("surface.msh"),
        msh22(&nodes, &[(10, 2, vec![1, 2, 3]), (11, 2, vec![2, 5, 3])]),
    )
    .unwrap();
    let sc = file_scenario(&dir, "surface.msh");
    let msg = load_error(&sc);
    assert!(
        msg.contains("surface.msh") && msg.contains("no tetrahedra"),
        "{msg}"
    );

    // A zero-volume tetrahedron (nodes 1, 2, 3, 6 are coplanar) after a valid one.
    std::fs::write(
        dir.join("flat.msh"),
        msh22(
            &nodes,
            &[(10, 4, vec![1, 2, 3, 4]), (11, 4, vec![1, 2, 3, 6])],
        ),
    )
    .unwrap();
    let sc = file_scenario(&dir, "flat.msh");
    let msg = load_error(&sc);
    assert!(
        msg.contains("flat.msh") && msg.contains("zero") && msg.contains("volume"),
        "{msg}"
    );
    assert!(
        msg.contains("element ids: 1"),
        "names the element (0-based index in file order): {msg}"
    );

    // A tetrahedron naming an undefined node tag.
    std::fs::write(
        dir.join("dangling.msh"),
        msh22(&nodes, &[(10, 4, vec![1, 2, 3, 99])]),
    )
    .unwrap();
    let sc = file_scenario(&dir, "dangling.msh");
    let msg = load_error(&sc);
    assert!(msg.contains("dangling.msh:") && msg.contains("99"), "{msg}");

    // Unknown extension.
    std::fs::write(dir.join("mesh.stl"), "solid x\nendsolid x\n").unwrap();
    let sc = file_scenario(&dir, "mesh.stl");
    let msg = load_error(&sc);
    assert!(
        msg.contains("mesh.stl") && msg.contains(".msh") && msg.contains(".vtk"),
        "{msg}"
    );

    // A file mesh needs [fixed].
    let text = "[mesh]\nfile = \"flat.msh\"\n\n[material]\nyoung = 1.0e6\npoisson = 0.3\n";
    let msg = error(text);
    assert!(
        msg.starts_with("x.toml") && msg.contains("[fixed]"),
        "{msg}"
    );

    // The scenario itself missing.
    let msg = load_error(&dir.join("nope.toml"));
    assert!(msg.contains("nope.toml"), "{msg}");

    // The scenario not UTF-8.
    std::fs::write(dir.join("latin1.toml"), b"description = \"caf\xe9\"\n").unwrap();
    let msg = load_error(&dir.join("latin1.toml"));
    assert!(
        msg.contains("latin1.toml") && msg.contains("UTF-8"),
        "{msg}"
    );

    std::fs::remove_dir_all(&dir).unwrap();
}
