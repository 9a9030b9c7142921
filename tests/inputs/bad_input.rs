//! Bad input, one test per kind of mistake (issue 5): each is rejected before any solve with an
//! error of the right kind whose message names the file, the place (line and column of the key
//! or value, the mesh file's line, or the element/point) and the offending key or value, and the
//! CLI exits with code 2 without writing an output file.
//!
//! Reference: the contract in `src/scenario/` and `src/mesh/` (unknown keys are errors; every
//! error names the file, the line and column, and the key) and the exit codes in `src/main.rs`
//! (2: bad input).
//! Inputs: a valid base scenario (beam generator 0.1 × 0.01 × 0.01 m, cells 4 × 1 × 1, one
//! tendon, one point load) with one line replaced or added per case, parsed as `x.toml`; mesh
//! files are written into a fresh directory under the system temp dir (hand-made Gmsh 2.2 and
//! VTK text, truncations of the committed fixtures in `tests/fixtures/`, seeded random bytes).
//! Checks: exact error variants, exact line and column (computed from the text), substrings of
//! the message. No tolerance.

use softreach::error::{Error, Location};
use softreach::scenario::Scenario;
use softreach::workspace::run::boundary_settings;
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::common::scenario_text;
use scenario_text::{position, replace_key};

const BASE: &str = r#"description = "bad-input fixture"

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

[rays]
n_z = 8
n_x = 2
"#;

/// BASE with the first line starting with `key =` inside `[table]` replaced by `line`.
fn with(table: &str, key: &str, line: &str) -> String {
    replace_key(BASE, table, key, line)
}

/// BASE with `lines` added at the end of `[table]` (just after its header line).
fn add(table: &str, lines: &str) -> String {
    let header = if BASE.contains(&format!("[[{table}]]\n")) {
        format!("[[{table}]]\n")
    } else {
        format!("[{table}]\n")
    };
    assert!(BASE.contains(&header), "no [{table}]");
    BASE.replacen(&header, &format!("{header}{lines}\n"), 1)
}

/// The error of parsing and building `text` as `x.toml`.
fn error(text: &str) -> Error {
    let result =
        Scenario::parse(text, Some(Path::new("x.toml"))).and_then(|s| s.build_model().map(|_| ()));
    match result {
        Ok(()) => panic!("accepted:\n{text}"),
        Err(e) => {
            println!("{e}");
            e
        }
    }
}

/// Asserts `e` is a scenario error at the position of `needle` in `text` (file `x.toml`), for
/// the dotted key `field`, and that its message and its display contain every string in `parts`.
fn check_scenario(e: &Error, text: &str, needle: &str, field: &str, parts: &[&str]) {
    let Error::Scenario {
        location,
        field: f,
        message,
    } = e
    else {
        panic!("not a scenario error: {e:?}");
    };
    let (l, c) = position(text, needle);
    assert_eq!(
        location,
        &Location::new(Some("x.toml".into()), Some(l), Some(c)),
        "{e}"
    );
    assert_eq!(f, field, "{e}");
    let shown = e.to_string();
    let prefix = if field.is_empty() {
        format!("x.toml:{l}:{c}: ")
    } else {
        format!("x.toml:{l}:{c}: {field}: ")
    };
    assert!(
        shown.starts_with(&prefix),
        "expected `{prefix}` in: {shown}"
    );
    for p in parts {
        assert!(message.contains(p), "expected `{p}` in: {shown}");
    }
}

#[test]
fn base_scenario_is_valid() {
    let sc = Scenario::parse(BASE, Some(Path::new("x.toml"))).unwrap();
    let (model, _) = sc.build_model().unwrap();
    assert_eq!(model.n_actuators(), 1);
}

#[test]
fn toml_syntax_errors() {
    // (replaced table, key, new line, where the error points, words of the message)
    for (table, key, line, needle, parts) in [
        ("material", "young", "young = = 1.0e6", "= 1.0e6", vec!["="]),
        (
            "material",
            "poisson",
            "poisson = 0.3 0.4",
            "0.3 0.4",
            vec!["expected"],
        ),
        (
            "tendon",
            "name",
            "name = \"top",
            "\"top",
            vec!["string", "\""],
        ),
        ("material", "density", "density 1000.0", "1000.0", vec!["="]),
        ("material", "young", "[material", "[material\n", vec!["]"]),
    ] {
        let text = with(table, key, line);
        let e = error(&text);
        // The parser may report the position where it gave up, on the next token: accept the
        // needle's line and any column at or after it.
        let Error::Scenario {
            location, field, ..
        } = &e
        else {
            panic!("not a scenario error: {e:?}");
        };
        let (l, c) = position(&text, needle);
        assert_eq!(location.file.as_deref(), Some(Path::new("x.toml")), "{e}");
        assert_eq!(location.line, Some(l), "{line}: {e}");
        assert!(location.column.is_some_and(|col| col >= c), "{line}: {e}");
        assert!(field.is_empty(), "{e}");
        let shown = e.to_string();
        assert!(shown.starts_with(&format!("x.toml:{l}:")), "{shown}");
        for p in parts {
            assert!(shown.contains(p), "expected `{p}` in: {shown}");
        }
    }
    // A duplicate key is named at its second definition, and so is a duplicate table.
    let text = add("material", "young = 2.0e6");
    let e = error(&text);
    check_scenario(
        &e,
        &text,
        "young = 1.0e6",
        "",
        &["duplicate key `young`", "once"],
    );
    let text = format!("{BASE}\n[solver]\nrtol = 1e-8\n");
    let e = error(&text);
    let shown = e.to_string();
    let (l, _) = position(&text, "[solver]\nrtol = 1e-8");
    assert!(shown.starts_with(&format!("x.toml:{l}:")), "{shown}");
    assert!(
        shown.contains("duplicate") && shown.contains("solver"),
        "{shown}"
    );
}

#[test]
fn unknown_keys() {
    for (table, line, key, field, suggestion) in [
        ("material", "youngs = 1.0e6", "youngs", "material", "young"),
        (
            "solver",
            "max_iter = 3",
            "max_iter",
            "solver",
            "max_iterations",
        ),
        ("rays", "radious = 1.0", "radious", "rays", "radius"),
        ("fixed", "boxes = 1", "boxes", "fixed", "box"),
        (
            "effector",
            "pt = [0.0, 0.0, 0.0]",
            "pt",
            "effector",
            "point",
        ),
        ("tendon", "max = 3.0", "max", "tendon", "max_tension"),
    ] {
        let text = add(table, line);
        let e = error(&text);
        check_scenario(
            &e,
            &text,
            line,
            field,
            &[
                &format!("unknown field `{key}`"),
                &format!("`{suggestion}`"),
            ],
        );
    }
    // An unknown table at the top level.
    let text = BASE.replace("[solver]", "[solvers]");
    let e = error(&text);
    check_scenario(
        &e,
        &text,
        "solvers",
        "",
        &["unknown field `solvers`", "`solver`"],
    );
}

#[test]
fn wrong_types() {
    for (table, key, line, needle, field, parts) in [
        (
            "material",
            "young",
            "young = \"soft\"",
            "\"soft\"",
            "material.young",
            vec!["string \"soft\"", "f64"],
        ),
        (
            "material",
            "density",
            "density = true",
            "true",
            "material.density",
            vec!["boolean", "f64"],
        ),
        (
            "mesh",
            "cells",
            "cells = [4, 1.5, 1]",
            "1.5",
            "mesh.cells",
            vec!["1.5", "usize"],
        ),
        (
            "mesh",
            "cells",
            "cells = [4, -1, 1]",
            "-1",
            "mesh.cells",
            vec!["-1"],
        ),
        (
            "fixed",
            "box",
            "box = [0.0, 0.0, 0.0]",
            "0.0, 0.0, 0.0]",
            "fixed.box",
            vec!["float", "array"],
        ),
        (
            "tendon",
            "max_tension",
            "max_tension = \"2\"",
            "\"2\"",
            "tendon.max_tension",
            vec!["string \"2\""],
        ),
        (
            "material",
            "model",
            "model = \"hookean\"",
            "\"hookean\"",
            "material.model",
            vec!["hookean", "neo-hookean", "stvk", "linear"],
        ),
    ] {
        let text = with(table, key, line);
        let e = error(&text);
        check_scenario(&e, &text, needle, field, &parts);
    }
}

#[test]
fn non_finite_negative_and_zero_moduli() {
    for (key, line, value) in [
        ("young", "young = nan", "NaN"),
        ("young", "young = inf", "inf"),
        ("young", "young = -inf", "-inf"),
        ("young", "young = -1.0e6", "-1000000"),
        ("young", "young = 0.0", "got 0"),
        ("density", "density = nan", "NaN"),
        ("density", "density = -1.0", "-1"),
        ("poisson", "poisson = nan", "NaN"),
    ] {
        let text = with("material", key, line);
        let e = error(&text);
        check_scenario(
            &e,
            &text,
            line,
            &format!("material.{key}"),
            &[key, value, "must"],
        );
    }
}

#[test]
fn poisson_ratio_at_or_above_one_half() {
    for value in ["0.5", "0.5000001", "0.7", "1.0", "inf", "-0.1"] {
        let line = format!("poisson = {value}");
        let text = with("material", "poisson", &line);
        let e = error(&text);
        let shown = value.trim_end_matches(".0");
        check_scenario(
            &e,
            &text,
            &line,
            "material.poisson",
            &["0 <= poisson < 0.5", shown],
        );
    }
}

#[test]
fn inverted_or_invalid_tension_bounds() {
    for (min, max, key, parts) in [
        (
            "3.0",
            "2.5",
            "max_tension",
            vec!["min_tension (3 N)", "2.5"],
        ),
        ("0.0", "-1.0", "max_tension", vec!["-1"]),
        ("0.0", "nan", "max_tension", vec!["NaN"]),
        ("-1.0", "2.0", "min_tension", vec![">= 0", "-1"]),
        ("inf", "inf", "min_tension", vec!["inf"]),
    ] {
        let text = with("tendon", "min_tension", &format!("min_tension = {min}"))
            .replace("max_tension = 2.0", &format!("max_tension = {max}"));
        let e = error(&text);
        let needle = if key == "min_tension" {
            format!("min_tension = {min}")
        } else {
            format!("max_tension = {max}")
        };
        check_scenario(&e, &text, &needle, &format!("tendon[0].{key}"), &parts);
    }
}

#[test]
fn tendon_points_outside_the_mesh() {
    // An explicit guide beyond the tip, below the beam, and a second tendon's guide.
    for (line, guide, coordinate) in [
        (
            "points = [[0.0, 0.005, 0.009], [0.05, 0.005, 0.009], [0.12, 0.005, 0.009]]",
            "guide point 2",
            "0.120000",
        ),
        (
            "points = [[0.0, 0.005, 0.009], [0.05, 0.005, -0.001], [0.1, 0.005, 0.009]]",
            "guide point 1",
            "-0.001000",
        ),
    ] {
        let text = with("tendon", "points", line);
        let e = error(&text);
        check_scenario(
            &e,
            &text,
            line,
            "tendon[0].points",
            &[guide, coordinate, "outside the mesh", "spans"],
        );
    }
    let text = format!(
        "{BASE}\n[[tendon]]\nmax_tension = 1.0\npoints = [[0.0, 0.005, 0.005], [0.5, 0.005, 0.005]]\n"
    );
    let e = error(&text);
    check_scenario(
        &e,
        &text,
        "points = [[0.0, 0.005, 0.005]",
        "tendon[1].points",
        &["guide point 1", "0.500000", "outside the mesh"],
    );
    // A generated route around the z axis: the beam lies along x, so its guides are outside.
    let route = "route = { angle_deg = 0.0, base_radius = 0.5, tip_radius = 0.5, z_end = 0.01 }";
    let text = with("tendon", "points", route);
    let e = error(&text);
    check_scenario(
        &e,
        &text,
        "route = {",
        "tendon[0].route",
        &["guide point 1", "0.500000", "outside the mesh"],
    );
}

#[test]
fn effector_and_point_loads_outside_the_mesh() {
    for (table, key, line, field, parts) in [
        (
            "effector",
            "point",
            "point = [0.1, 0.005, 0.02]",
            "effector.point",
            vec!["effector", "0.020000", "outside the mesh"],
        ),
        (
            "effector",
            "point",
            "point = [-5.0, 0.0, 0.0]",
            "effector.point",
            vec!["-5.000000", "outside the mesh"],
        ),
        (
            "effector",
            "point",
            "point = [0.1, nan, 0.005]",
            "effector.point",
            vec!["finite"],
        ),
        (
            "loads.point",
            "at",
            "at = [0.2, 0.005, 0.005]",
            "loads.point[0].at",
            vec!["point load", "0.200000", "outside the mesh"],
        ),
    ] {
        let text = with(table, key, line);
        let e = error(&text);
        check_scenario(&e, &text, line, field, &parts);
    }
}

#[test]
fn nothing_fixed() {
    let line = "box = [[0.5, 0.5, 0.5], [0.6, 0.6, 0.6]]";
    let text = with("fixed", "box", line);
    let e = error(&text);
    check_scenario(
        &e,
        &text,
        line,
        "fixed.box",
        &[
            "no mesh node",
            "[0.000000, 0.000000, 0.000000] to [0.100000, 0.010000, 0.010000]",
        ],
    );
    // An inverted box, and a non-finite one.
    for line in [
        "box = [[0.1, 0.0, 0.0], [0.0, 0.01, 0.01]]",
        "box = [[0.0, 0.0, 0.0], [nan, 0.01, 0.01]]",
    ] {
        let text = with("fixed", "box", line);
        let e = error(&text);
        check_scenario(&e, &text, line, "fixed.box", &["finite min <= max"]);
    }
    // A mesh file has no default support: [fixed] is required, reported at `mesh.file`.
    let text = "[mesh]\nfile = \"m.msh\"\n\n[material]\nyoung = 1.0e6\npoisson = 0.3\n";
    let e = error(text);
    check_scenario(
        &e,
        text,
        "file = ",
        "fixed",
        &["missing table [fixed]", "box = "],
    );
}

#[test]
fn everything_fixed() {
    for line in [
        "box = [[-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]]",
        "box = [[0.0, 0.0, 0.0], [0.1, 0.01, 0.01]]",
    ] {
        let text = with("fixed", "box", line);
        let e = error(&text);
        check_scenario(&e, &text, line, "fixed.box", &["every node", "shrink"]);
    }
}

/// A fresh directory for this test's files, under the system temp dir.
fn temp_dir(name: &str) -> PathBuf {
    scenario_text::temp_dir("bad-input", name)
}

/// A scenario in `dir` reading `mesh_file`; returns its path.
fn file_scenario(dir: &Path, mesh_file: &str) -> PathBuf {
    let text = format!(
        "[mesh]\nfile = \"{mesh_file}\"\n\n[material]\nyoung = 1.0e6\npoisson = 0.3\n\n[fixed]\nbox = [[-1.0, -1.0, -1.0], [1.0, 1.0, 0.2]]\n"
    );
    let path = dir.join(format!("{mesh_file}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

fn load_error(path: &Path) -> Error {
    match Scenario::load(path).and_then(|s| s.build_model().map(|_| ())) {
        Ok(()) => panic!("{} accepted", path.display()),
        Err(e) => {
            println!("{e}");
            e
        }
    }
}

/// Asserts `e` is a parse error in `file` (at `line` when given) whose message contains `parts`.
fn check_parse(e: &Error, file: &Path, line: Option<usize>, parts: &[&str]) {
    let Error::MeshParse { location, message } = e else {
        panic!("not a mesh parse error: {e:?}");
    };
    assert_eq!(location.file.as_deref(), Some(file), "{e}");
    if let Some(l) = line {
        assert_eq!(location.line, Some(l), "{e}");
    }
    assert!(
        e.to_string().starts_with(&file.display().to_string()),
        "{e}"
    );
    for p in parts {
        assert!(message.contains(p), "expected `{p}` in: {e}");
    }
}

#[test]
fn mesh_file_missing() {
    let dir = temp_dir("missing");
    let sc = file_scenario(&dir, "nope.msh");
    let e = load_error(&sc);
    let Error::Scenario {
        location, field, ..
    } = &e
    else {
        panic!("{e:?}");
    };
    assert_eq!(field, "mesh.file");
    assert_eq!(
        (location.file.as_deref(), location.line, location.column),
        (Some(sc.as_path()), Some(2), Some(1))
    );
    let shown = e.to_string();
    assert!(
        shown.contains("nope.msh")
            && shown.contains("does not exist")
            && shown.contains("relative"),
        "{shown}"
    );
    // A directory with the mesh's name is not a mesh file either.
    std::fs::create_dir(dir.join("dir.vtk")).unwrap();
    let e = load_error(&file_scenario(&dir, "dir.vtk"));
    assert!(e.to_string().contains("does not exist"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

fn fixture(name: &str) -> Vec<u8> {
    std::fs::read(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/fixtures")
            .join(name),
    )
    .unwrap()
}

#[test]
fn mesh_file_truncated() {
    let dir = temp_dir("truncated");
    for name in [
        "box_msh22.msh",
        "box_msh41.msh",
        "box_msh41_bin_le.msh",
        "box_msh41_bin_be_size4.msh",
        "box_v2_ascii.vtk",
        "box_v2_binary_double.vtk",
        "box_v3_binary_float.vtk",
        "box_v51_ascii.vtk",
        "box_v51_binary.vtk",
    ] {
        let full = fixture(name);
        // The whole file is a valid mesh (the fixtures' units make the box fit the support).
        let path = dir.join(name);
        std::fs::write(&path, &full).unwrap();
        let sc = file_scenario(&dir, name);
        Scenario::load(&sc).unwrap().build_mesh().unwrap();
        // Cut in the middle of its data: a parse error in that file, at a line for text files.
        for cut in [full.len() / 3, full.len() / 2, 2 * full.len() / 3] {
            std::fs::write(&path, &full[..cut]).unwrap();
            let e = load_error(&sc);
            let Error::MeshParse { location, message } = &e else {
                panic!("{name} cut at {cut}: {e:?}");
            };
            assert_eq!(location.file.as_deref(), Some(path.as_path()), "{e}");
            let binary = name.contains("bin");
            assert_eq!(location.line.is_some(), !binary, "{name}: {e}");
            assert_eq!(message.contains("byte offset"), binary, "{name}: {e}");
        }
    }
    // A declared count larger than the file can hold is named with its line.
    let text = String::from_utf8(fixture("box_msh22.msh"))
        .unwrap()
        .replace("$Nodes\n8\n", "$Nodes\n8000000000\n");
    let path = dir.join("huge.msh");
    std::fs::write(&path, text).unwrap();
    let e = load_error(&file_scenario(&dir, "huge.msh"));
    check_parse(&e, &path, Some(10), &["8000000000", "truncated or corrupt"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn mesh_file_binary_garbage() {
    let dir = temp_dir("garbage");
    let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut bytes = vec![0u8; 4096];
    for b in &mut bytes {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        *b = (state >> 56) as u8;
    }
    for (name, parts) in [
        ("garbage.msh", ["$MeshFormat", "Gmsh", "binary"]),
        (
            "garbage.vtk",
            ["# vtk DataFile Version", "VTK", "first line"],
        ),
    ] {
        let path = dir.join(name);
        std::fs::write(&path, &bytes).unwrap();
        let e = load_error(&file_scenario(&dir, name));
        check_parse(&e, &path, Some(1), &parts);
    }
    // Garbage after a valid header: the error is further in, still in that file.
    let mut after = b"$MeshFormat\n4.1 1 8\n".to_vec();
    after.extend_from_slice(&bytes);
    let path = dir.join("header.msh");
    std::fs::write(&path, &after).unwrap();
    let e = load_error(&file_scenario(&dir, "header.msh"));
    check_parse(&e, &path, None, &["byte offset"]);
    // Non-UTF-8 bytes in a scenario: the file, the line and column of the first bad byte.
    let path = dir.join("latin1.toml");
    std::fs::write(&path, b"# ok\ndescription = \"caf\xe9\"\n").unwrap();
    let e = load_error(&path);
    let Error::Scenario { location, .. } = &e else {
        panic!("{e:?}");
    };
    assert_eq!(
        location,
        &Location::new(Some(path.clone()), Some(2), Some(19)),
        "{e}"
    );
    assert!(e.to_string().contains("UTF-8"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn mesh_file_without_tetrahedra() {
    let dir = temp_dir("surface");
    let msh = "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n4\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n$EndNodes\n$Elements\n2\n1 2 2 0 1 1 2 3\n2 2 2 0 1 1 2 4\n$EndElements\n";
    let vtk = "# vtk DataFile Version 2.0\nsurface\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 4 double\n0 0 0 1 0 0 0 1 0 0 0 1\nCELLS 2 8\n3 0 1 2\n3 0 1 3\nCELL_TYPES 2\n5 5\n";
    for (name, text) in [("surface.msh", msh), ("surface.vtk", vtk)] {
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        let e = load_error(&file_scenario(&dir, name));
        let Error::Mesh {
            file, element_ids, ..
        } = &e
        else {
            panic!("{e:?}");
        };
        assert_eq!(file.as_deref(), Some(path.as_path()));
        assert!(element_ids.is_empty());
        let shown = e.to_string();
        for p in [
            name,
            "no tetrahedra",
            "2 other cells skipped",
            "volume mesh",
        ] {
            assert!(shown.contains(p), "expected `{p}` in: {shown}");
        }
    }
    // Tetrahedra that are all flat name their element ids.
    let flat = msh
        .replace("$Nodes\n4\n", "$Nodes\n5\n5 0.5 0.5 0\n")
        .replace(
            "$Elements\n2\n1 2 2 0 1 1 2 3\n2 2 2 0 1 1 2 4\n",
            "$Elements\n2\n1 4 2 0 1 1 2 3 4\n2 4 2 0 1 1 2 3 5\n",
        );
    let path = dir.join("flat.msh");
    std::fs::write(&path, flat).unwrap();
    let e = load_error(&file_scenario(&dir, "flat.msh"));
    let Error::Mesh { element_ids, .. } = &e else {
        panic!("{e:?}");
    };
    assert_eq!(element_ids, &[1]);
    let shown = e.to_string();
    assert!(
        shown.contains("flat.msh") && shown.contains("zero") && shown.contains("element ids: 1"),
        "{shown}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The `[rays]` settings of `text` (parsed and built as `x.toml`), as the boundary command
/// resolves them, or the located error.
fn rays_error(text: &str) -> Error {
    let sc =
        Scenario::parse(text, Some(Path::new("x.toml"))).unwrap_or_else(|e| panic!("parse: {e}"));
    let (model, _) = sc.build_model().unwrap();
    match boundary_settings(&sc, &model) {
        Ok(s) => panic!("accepted: {s:?}"),
        Err(e) => {
            let e = sc.locate(e);
            println!("{e}");
            e
        }
    }
}

#[test]
fn radius_leaving_radiating_points_inside_the_robot() {
    // The beam's farthest node is about 0.0505 m from its middle.
    let text = add("rays", "center = [0.05, 0.005, 0.005]\nradius = 0.04");
    let e = rays_error(&text);
    check_scenario(
        &e,
        &text,
        "radius = 0.04",
        "rays.radius",
        &[
            "radius 0.04 m",
            "inside the robot",
            "0.0505",
            "use a radius above",
        ],
    );
    // With the default centre (an equilibrium at mid tensions, the only solve before the check).
    let text = add("rays", "radius = 1e-3");
    let e = rays_error(&text);
    check_scenario(
        &e,
        &text,
        "radius = 1e-3",
        "rays.radius",
        &["inside the robot"],
    );
    // A radius that is not a positive length is rejected at parse time.
    for line in ["radius = 0.0", "radius = -1.0", "radius = nan"] {
        let text = add("rays", line);
        let e = error(&text);
        check_scenario(&e, &text, line, "rays.radius", &["positive length"]);
    }
}

#[test]
fn zero_or_too_many_rays() {
    for (line, field, parts) in [
        ("n_z = 0", "rays.n_z", vec!["at least 2", "got 0"]),
        ("n_z = 1", "rays.n_z", vec!["at least 2", "got 1"]),
        ("n_x = 0", "rays.n_x", vec!["at least 1 circle"]),
    ] {
        let key = line.split(' ').next().unwrap();
        let text = with("rays", key, line);
        let e = error(&text);
        check_scenario(&e, &text, line, field, &parts);
    }
    let line = "n_z = 100000000000";
    let text = with("rays", "n_z", line);
    let e = error(&text);
    check_scenario(&e, &text, line, "rays.n_z", &["more than 1000000 rays"]);
    let line = "gap_samples = 100000000";
    let text = add("rays", line);
    let e = error(&text);
    check_scenario(
        &e,
        &text,
        line,
        "rays.gap_samples",
        &["at most 10000", "100000000"],
    );
    // A seed grid of one value per tendon misses a bound; one too big for memory.
    for (line, parts) in [
        ("seed_nd = 1", vec!["0 (no seeds) or at least 2", "got 1"]),
        (
            "seed_nd = 1000000",
            vec!["at most 100000 seeds", "got 1000000"],
        ),
    ] {
        let text = add("rays", line);
        let e = error(&text);
        check_scenario(&e, &text, line, "rays.seed_nd", &parts);
    }
    // Sobol seeds: seed_count belongs to them, and counts at least one point; seed_nd is the
    // grid's.
    for (line, field, parts) in [
        (
            "seed_count = 4",
            "rays.seed_count",
            vec!["needs seeds = \"sobol\""],
        ),
        (
            "seeds = \"grid\"\nseed_count = 4",
            "rays.seed_count",
            vec!["needs seeds = \"sobol\""],
        ),
        (
            "seeds = \"sobol\"\nseed_count = 0",
            "rays.seed_count",
            vec!["between 1 and 65536", "got 0"],
        ),
        (
            "seeds = \"sobol\"\nseed_count = 70000",
            "rays.seed_count",
            vec!["between 1 and 65536", "got 70000"],
        ),
        (
            "seeds = \"sobol\"\nseed_nd = 3",
            "rays.seed_nd",
            vec!["give seed_count instead"],
        ),
    ] {
        let text = add("rays", line);
        let e = error(&text);
        let key_line = line.lines().last().unwrap();
        check_scenario(&e, &text, key_line, field, &parts);
    }
    let line = "seeds = \"halton\"";
    let text = add("rays", line);
    let e = error(&text);
    assert!(
        e.to_string().contains("rays.seeds") && e.to_string().contains("`grid` or `sobol`"),
        "{e}"
    );
    for line in ["point_tol = -1e-7", "point_tol = nan", "point_tol = inf"] {
        let text = add("rays", line);
        let e = error(&text);
        check_scenario(&e, &text, line, "rays.point_tol", &["a length >= 0 m"]);
    }
}

#[test]
fn generated_meshes_beyond_the_size_limit() {
    let text = BASE.replace("cells = [4, 1, 1]", "cells = [1000, 1000, 1000]");
    let e = error(&text);
    check_scenario(
        &e,
        &text,
        "cells = [1000",
        "mesh.cells",
        &[
            "6000000000 tetrahedra",
            "limit of 1000000",
            "reduce `cells`",
        ],
    );
    let text = "[mesh]\ngenerator = \"trunk\"\nlayers = 18446744073709551615\n\n[material]\nyoung = 1.0e6\npoisson = 0.3\n";
    let e = error(text);
    check_scenario(
        &e,
        text,
        "layers = ",
        "mesh.layers",
        &["too many tetrahedra", "reduce `layers`"],
    );
}

// ---- The library: a caller's bad argument is `Error::InvalidArgument`, shown as is.

#[test]
fn library_calls_with_bad_arguments_return_invalid_argument() {
    // Comparing point sets without a `boundary`-labelled point.
    let e = softreach::workspace::boundary::compare(&[], &[]).unwrap_err();
    match &e {
        Error::InvalidArgument(m) => assert!(m.contains("no points labelled `boundary`"), "{m}"),
        other => panic!("expected InvalidArgument, got {other:?}"),
    }
    assert_eq!(
        e.to_string(),
        "a file has no points labelled `boundary` to compare"
    );
    // Newton settings out of range.
    let settings = softreach::statics::NewtonSettings {
        rtol: 2.0,
        ..Default::default()
    };
    match settings.validate().unwrap_err() {
        Error::InvalidArgument(m) => assert!(m.contains("rtol must be in (0, 1)"), "{m}"),
        other => panic!("expected InvalidArgument, got {other:?}"),
    }
}

// ---- The command line: exit code 2, `error: FILE:LINE:COL: KEY: MESSAGE`, no output written.

fn softreach(args: &[&std::ffi::OsStr]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_softreach"))
        .args(args)
        .env_remove("RUST_LOG")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    println!("{stderr}");
    (out.status.code().unwrap_or(-1), stderr)
}

#[test]
fn cli_rejects_bad_input_with_exit_code_2_and_writes_nothing() {
    let dir = temp_dir("cli");
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let vtu = dir.join("out.vtu");
    let out_dir = dir.join("boundary-out");
    let os = |s: &Path| s.as_os_str().to_owned();

    // solve: ν = 0.5.
    let text = with("material", "poisson", "poisson = 0.5");
    let sc = write("poisson.toml", &text);
    let (l, c) = position(&text, "poisson = 0.5");
    let (code, stderr) = softreach(&["solve".as_ref(), &os(&sc), "--vtu".as_ref(), &os(&vtu)]);
    assert_eq!(code, 2, "{stderr}");
    let want = format!("error: {}:{l}:{c}: material.poisson: ", sc.display());
    assert!(stderr.starts_with(&want), "expected `{want}` in: {stderr}");
    assert!(stderr.contains("< 0.5, got 0.5"), "{stderr}");

    // solve: a TOML syntax error.
    let text = with("material", "young", "young = = 1.0e6");
    let sc = write("syntax.toml", &text);
    let (code, stderr) = softreach(&["solve".as_ref(), &os(&sc), "--vtu".as_ref(), &os(&vtu)]);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.starts_with(&format!("error: {}:10:", sc.display())),
        "{stderr}"
    );

    // mesh: an effector outside the mesh.
    let text = with("effector", "point", "point = [0.3, 0.005, 0.005]");
    let sc = write("effector.toml", &text);
    let (l, c) = position(&text, "point = [0.3");
    let (code, stderr) = softreach(&["mesh".as_ref(), &os(&sc), "--vtu".as_ref(), &os(&vtu)]);
    assert_eq!(code, 2, "{stderr}");
    let want = format!("error: {}:{l}:{c}: effector.point: ", sc.display());
    assert!(stderr.starts_with(&want), "expected `{want}` in: {stderr}");
    assert!(stderr.contains("outside the mesh"), "{stderr}");

    // mesh: a mesh file of binary garbage.
    std::fs::write(dir.join("junk.vtk"), [0u8, 159, 146, 150, 255, 10, 1, 2]).unwrap();
    let sc = file_scenario(&dir, "junk.vtk");
    let (code, stderr) = softreach(&["mesh".as_ref(), &os(&sc), "--vtu".as_ref(), &os(&vtu)]);
    assert_eq!(code, 2, "{stderr}");
    let want = format!(
        "error: {}:1: not a legacy VTK file",
        dir.join("junk.vtk").display()
    );
    assert!(stderr.starts_with(&want), "expected `{want}` in: {stderr}");

    // boundary: a radius inside the robot, and zero rays.
    let text = add("rays", "center = [0.05, 0.005, 0.005]\nradius = 0.04");
    let sc = write("radius.toml", &text);
    let (l, c) = position(&text, "radius = 0.04");
    let (code, stderr) = softreach(&["boundary".as_ref(), &os(&sc), "-o".as_ref(), &os(&out_dir)]);
    assert_eq!(code, 2, "{stderr}");
    let want = format!("error: {}:{l}:{c}: rays.radius: ", sc.display());
    assert!(stderr.starts_with(&want), "expected `{want}` in: {stderr}");
    assert!(stderr.contains("inside the robot"), "{stderr}");

    let text = with("rays", "n_x", "n_x = 0");
    let sc = write("rays.toml", &text);
    let (l, c) = position(&text, "n_x = 0");
    let (code, stderr) = softreach(&["boundary".as_ref(), &os(&sc), "-o".as_ref(), &os(&out_dir)]);
    assert_eq!(code, 2, "{stderr}");
    let want = format!("error: {}:{l}:{c}: rays.n_x: ", sc.display());
    assert!(stderr.starts_with(&want), "expected `{want}` in: {stderr}");

    let (code, stderr) = softreach(&[
        "boundary".as_ref(),
        &os(&write("ok.toml", BASE)),
        "-o".as_ref(),
        &os(&out_dir),
        "--n-z".as_ref(),
        "0".as_ref(),
    ]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("--n-z"), "{stderr}");

    // An unknown solver or KKT solver name.
    for (extra, want) in [
        (
            &["--solver", "fast"][..],
            "unknown ray solver \"fast\": use full or reduced",
        ),
        (
            &["--solver", "full", "--kkt", "lu"][..],
            "unknown KKT solver \"lu\": use structured or mumps",
        ),
    ] {
        let sc = write("ok.toml", BASE);
        let mut args = vec![
            os(Path::new("boundary")),
            os(&sc),
            "-o".into(),
            os(&out_dir),
        ];
        args.extend(extra.iter().map(std::ffi::OsString::from));
        let args: Vec<&std::ffi::OsStr> = args.iter().map(|a| a.as_os_str()).collect();
        let (code, stderr) = softreach(&args);
        assert_eq!(code, 2, "{stderr}");
        assert!(stderr.contains(want), "{stderr}");
    }

    assert!(!vtu.exists(), "a .vtu was written");
    assert!(!out_dir.exists(), "the boundary output folder was created");
    std::fs::remove_dir_all(&dir).unwrap();
}
