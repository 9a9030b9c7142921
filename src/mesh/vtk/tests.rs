//! Tests of the reader, on the fixtures in tests/fixtures.

use super::*;
use crate::mesh::TetMesh;
use crate::mesh::gmsh::read_msh;
use crate::mesh::gmsh::tests::{ALL as ALL_MSH, Lcg, expected_box};

const V2_ASCII: &[u8] = include_bytes!("../../../tests/fixtures/box_v2_ascii.vtk");
const V3_BIN_FLOAT: &[u8] = include_bytes!("../../../tests/fixtures/box_v3_binary_float.vtk");
const V2_BIN_DOUBLE: &[u8] = include_bytes!("../../../tests/fixtures/box_v2_binary_double.vtk");
const V51_ASCII: &[u8] = include_bytes!("../../../tests/fixtures/box_v51_ascii.vtk");
const V51_BIN: &[u8] = include_bytes!("../../../tests/fixtures/box_v51_binary.vtk");
const ALL: [(&str, &[u8]); 5] = [
    ("v2 ascii", V2_ASCII),
    ("v3 binary float", V3_BIN_FLOAT),
    ("v2 binary double", V2_BIN_DOUBLE),
    ("v5.1 ascii", V51_ASCII),
    ("v5.1 binary", V51_BIN),
];

fn read(bytes: &[u8]) -> Result<RawMesh> {
    read_vtk(bytes, Some(Path::new("box.vtk")))
}

fn message(bytes: &[u8]) -> String {
    match read(bytes) {
        Ok(m) => panic!("expected an error, got {m:?}"),
        Err(e) => e.to_string(),
    }
}

fn replace(bytes: &[u8], from: &[u8], to: &[u8]) -> Vec<u8> {
    let i = bytes
        .windows(from.len())
        .position(|w| w == from)
        .expect("pattern in fixture");
    [&bytes[..i], to, &bytes[i + from.len()..]].concat()
}

/// A binary file with one tetrahedron whose points have integer type `ty`.
fn binary_single_tet(ty: &str, coords: &[u8]) -> Vec<u8> {
    let mut b = b"# vtk DataFile Version 4.2\nt\nBINARY\nDATASET UNSTRUCTURED_GRID\n".to_vec();
    b.extend(format!("POINTS 4 {ty}\n").as_bytes());
    b.extend(coords);
    b.extend(b"\nCELLS 1 5\n");
    b.extend([4i32, 0, 1, 2, 3].iter().flat_map(|v| v.to_be_bytes()));
    b.extend(b"\nCELL_TYPES 1\n");
    b.extend(10i32.to_be_bytes());
    b
}

#[test]
fn reads_every_fixture_exactly() {
    for (name, bytes) in ALL {
        assert_eq!(read(bytes).unwrap(), expected_box(), "{name}");
    }
}

#[test]
fn all_formats_give_the_same_mesh() {
    let reference = read(V2_ASCII).unwrap();
    for (name, bytes) in ALL_MSH {
        assert_eq!(read_msh(bytes, None).unwrap(), reference, "{name}");
    }
    for (name, bytes) in ALL {
        assert_eq!(read(bytes).unwrap(), reference, "{name}");
    }
    let (mesh, report) = TetMesh::try_new(reference, 1.0, None).unwrap();
    assert_eq!(
        (mesh.n_nodes(), mesh.n_tets(), report.skipped_cells),
        (8, 5, 5)
    );
}

#[test]
fn reads_integer_points_and_lower_case_keywords() {
    let coords: Vec<u8> = [0i32, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1]
        .iter()
        .flat_map(|v| v.to_be_bytes())
        .collect();
    let m = read(&binary_single_tet("int", &coords)).unwrap();
    assert_eq!(m.nodes[3], [0.0, 0.0, 1.0]);
    assert_eq!(m.tets, vec![[0, 1, 2, 3]]);
    let coords = [0u8, 0, 0, 200, 0, 0, 0, 1, 0, 0, 0, 1];
    let m = read(&binary_single_tet("unsigned_char", &coords)).unwrap();
    assert_eq!(m.nodes[1], [200.0, 0.0, 0.0]);

    let lower = String::from_utf8(V2_ASCII.to_vec())
        .unwrap()
        .replace("POINTS 8 float", "points 8 Float")
        .replace("CELL_TYPES", "cell_types");
    assert_eq!(read(lower.as_bytes()).unwrap(), expected_box());
}

#[test]
fn every_truncation_errs_or_gives_the_whole_mesh() {
    for (name, bytes) in ALL {
        // Everything after the cell types is ignored, so only cuts before it must fail.
        let tail = [b"POINT_DATA".as_slice(), b"CELL_DATA"]
            .iter()
            .filter_map(|p| bytes.windows(p.len()).position(|w| w == *p))
            .min()
            .unwrap_or(bytes.len());
        let essential = bytes[..tail].trim_ascii_end().len();
        for len in 0..=bytes.len() {
            match read(&bytes[..len]) {
                Ok(m) => {
                    assert!(len >= essential, "{name} cut at {len} parsed");
                    assert_eq!(m, expected_box(), "{name} cut at {len}");
                }
                Err(e) => assert!(len < essential, "{name} cut at {len}: {e}"),
            }
        }
    }
}

#[test]
fn random_garbage_errs() {
    let mut rng = Lcg(99);
    let prefixes: [&[u8]; 4] = [
        b"",
        b"# vtk DataFile Version 3.0\nx\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 4 float\n",
        b"# vtk DataFile Version 2.0\nx\nBINARY\nDATASET UNSTRUCTURED_GRID\nPOINTS 4 double\n",
        b"# vtk DataFile Version 5.1\nx\nBINARY\nDATASET UNSTRUCTURED_GRID\nCELLS 3 8\n",
    ];
    for trial in 0..4000 {
        let mut bytes = prefixes[trial % prefixes.len()].to_vec();
        let n = rng.below(400);
        bytes.extend((0..n).map(|_| rng.next() as u8));
        assert!(read(&bytes).is_err(), "trial {trial}");
    }
}

#[test]
fn mutated_fixtures_never_panic() {
    let mut rng = Lcg(3);
    for (_, bytes) in ALL {
        for _ in 0..1500 {
            let mut b = bytes.to_vec();
            for _ in 0..1 + rng.below(4) {
                let i = rng.below(b.len());
                b[i] = match rng.below(3) {
                    0 => rng.next() as u8,
                    1 => b"0123456789- \n"[rng.below(13)],
                    _ => 0xff,
                };
            }
            let _ = read(&b);
        }
    }
}

#[test]
fn rejects_counts_larger_than_the_file() {
    let e = message(&replace(V2_ASCII, b"POINTS 8", b"POINTS 4000000000"));
    assert!(
        e.contains("declares 12000000000 values") && e.contains("box.vtk:5"),
        "{e}"
    );
    let e = message(&replace(V2_BIN_DOUBLE, b"POINTS 8", b"POINTS 4000000000"));
    assert!(
        e.contains("declares 12000000000 values") && e.contains("byte offset"),
        "{e}"
    );
    let e = message(&replace(
        V2_ASCII,
        b"POINTS 8",
        b"POINTS 18446744073709551615",
    ));
    assert!(e.contains("too large"), "{e}");
    let e = message(&replace(
        V3_BIN_FLOAT,
        b"CELLS 10 41",
        b"CELLS 10 99999999999",
    ));
    assert!(
        e.contains("CELLS: the file declares 99999999999 values"),
        "{e}"
    );
    let e = message(&replace(V51_BIN, b"CELLS 11 31", b"CELLS 11111111111 31"));
    assert!(
        e.contains("OFFSETS: the file declares 11111111111 values"),
        "{e}"
    );
    let e = message(&replace(V2_ASCII, b"POINTS 8", b"POINTS -8"));
    assert!(
        e.contains("expected a non-negative integer, found `-8`"),
        "{e}"
    );
}

#[test]
fn rejects_cells_referencing_absent_points() {
    let e = message(&replace(V2_ASCII, b"4 7 6 4 3", b"4 7 6 4 30"));
    assert!(e.contains("cell 6 (VTK_TETRA) references point 30") && e.contains("8 points"));
    let e = message(&replace(V51_ASCII, b"2 7 6 4 3", b"2 7 6 -4 3"));
    assert!(e.contains("cell 6 (VTK_TETRA) references point -4"), "{e}");
    let from: Vec<u8> = [4i32, 7, 6, 4, 3]
        .iter()
        .flat_map(|v| v.to_be_bytes())
        .collect();
    let to: Vec<u8> = [4i32, 7, 6, 4, 8]
        .iter()
        .flat_map(|v| v.to_be_bytes())
        .collect();
    let e = message(&replace(V3_BIN_FLOAT, &from, &to));
    assert!(e.contains("cell 6 (VTK_TETRA) references point 8") && e.contains("byte offset"));
}

#[test]
fn rejects_wrong_headers_and_datasets() {
    let e = message(&replace(V2_ASCII, b"UNSTRUCTURED_GRID", b"POLYDATA"));
    assert!(
        e.contains("unsupported dataset type `POLYDATA`") && e.contains("box.vtk:4"),
        "{e}"
    );
    let e = message(&replace(V2_ASCII, b"Version 2.0", b"Version 1.0"));
    assert!(e.contains("supported are 2.0, 3.0, 4.x and 5.1"), "{e}");
    let e = message(&replace(V2_ASCII, b"Version 2.0", b"Version 6.1"));
    assert!(e.contains("unsupported legacy VTK version `6.1`"), "{e}");
    assert!(message(b"").contains("not a legacy VTK file"));
    assert!(message(b"\xff\xfe# vtk").contains("not a legacy VTK file"));
    let e = message(&replace(V2_ASCII, b"ASCII", b"TEXT"));
    assert!(e.contains("ASCII or BINARY"), "{e}");
    // The title may be any bytes.
    let b = replace(V2_BIN_DOUBLE, b"box, binary", b"\xff\x00\xfe");
    assert_eq!(read(&b).unwrap(), expected_box());
}

#[test]
fn rejects_inconsistent_cells() {
    let e = message(&replace(V2_ASCII, b"CELL_TYPES 10\n1\n", b"CELL_TYPES 9\n"));
    assert!(
        e.contains("CELL_TYPES lists 9 cells but CELLS holds 10"),
        "{e}"
    );
    let e = message(&replace(V51_ASCII, b"10\n5\n5\n", b"10\n10\n5\n"));
    assert!(
        e.contains("cell 8 is a VTK_TETRA (type 10) but has 3 points"),
        "{e}"
    );
    let e = message(&replace(V2_ASCII, b"CELLS 10 41\n1 0", b"CELLS 10 41\n9 0"));
    assert!(e.contains("CELLS data ends in cell 9 of 10"), "{e}");
    let e = message(&replace(
        V2_ASCII,
        b"CELLS 10 41\n1 0",
        b"CELLS 10 41\n99 0",
    ));
    assert!(e.contains("cell 0 claims 99 points"), "{e}");
    let e = message(&replace(
        V2_ASCII,
        b"CELLS 10 41\n1 0",
        b"CELLS 10 41\n-1 0",
    ));
    assert!(e.contains("cell 0 claims -1 points"), "{e}");
    let e = message(&replace(V2_ASCII, b"CELLS 10 41", b"CELLS 10 42"));
    assert!(
        e.contains("CELLS: expected an integer, found `CELL_TYPES`"),
        "{e}"
    );
    let e = message(&replace(V51_ASCII, b"0 1 5 9 13", b"0 5 1 9 13"));
    assert!(e.contains("OFFSETS value 2 is invalid"), "{e}");
    let e = message(&replace(V51_ASCII, b"25 28 31", b"25 28 30"));
    assert!(
        e.contains("last offset must equal the connectivity size 31"),
        "{e}"
    );
    let e = message(&replace(
        V51_ASCII,
        b"CONNECTIVITY vtktypeint64",
        b"CONNECTIVITY float",
    ));
    assert!(
        e.contains("CONNECTIVITY must have an integer data type"),
        "{e}"
    );
    let e = message(&replace(V2_ASCII, b"POINTS 8 float", b"POINTS 8 bit"));
    assert!(e.contains("unsupported data type `bit`"), "{e}");
    let e = message(&replace(V2_ASCII, b"1.25 2.5 3", b"1.25 inf 3"));
    assert!(
        e.contains("point 6 (0-based) of POINTS has a non-finite") && e.contains(":5:"),
        "{e}"
    );
    let e = message(&replace(V2_ASCII, b"POINTS", b"VERTICES"));
    assert!(e.contains("unexpected `VERTICES`"), "{e}");
    let tail = V2_ASCII
        .windows(10)
        .position(|w| w == b"CELL_TYPES")
        .unwrap();
    assert!(message(&V2_ASCII[..tail]).contains("no CELL_TYPES section"));
    let e = message(&replace(V51_BIN, b"INFORMATION 0\n\n", b"INFORMATION 0\n"));
    assert!(
        e.contains("unexpected `CELLS`") || e.contains("METADATA"),
        "{e}"
    );
}

/// `m` as a classic legacy file (version 4.2, `CELLS n size`), ASCII or big-endian binary, with
/// a 6-node triangle (type 22) that the reader must skip. The elements in `linear_ids` are
/// written as `VTK_TETRA`, the others as `VTK_QUADRATIC_TETRA` in VTK's order, which is ours.
fn write_legacy(m: &TetMesh, linear_ids: &[usize], binary: bool) -> Vec<u8> {
    let mut cells: Vec<(i32, Vec<i32>)> = vec![(22, (0..6).collect())];
    for e in 0..m.n_tets() {
        let mut nodes: Vec<i32> = m.element_nodes(e).map(|v| v as i32).collect();
        if linear_ids.contains(&e) {
            nodes.truncate(4);
        }
        cells.push((if nodes.len() == 10 { 24 } else { 10 }, nodes));
    }
    let size: usize = cells.iter().map(|(_, n)| 1 + n.len()).sum();
    let format = if binary { "BINARY" } else { "ASCII" };
    let mut b = format!(
        "# vtk DataFile Version 4.2\nquadratic box\n{format}\nDATASET UNSTRUCTURED_GRID\n\
         POINTS {} double\n",
        m.n_nodes()
    )
    .into_bytes();
    let ints = |v: &[i32]| -> Vec<u8> {
        if binary {
            v.iter().flat_map(|x| x.to_be_bytes()).collect()
        } else {
            let s: Vec<String> = v.iter().map(i32::to_string).collect();
            format!("{}\n", s.join(" ")).into_bytes()
        }
    };
    for p in &m.nodes {
        if binary {
            b.extend([p.x, p.y, p.z].iter().flat_map(|c| c.to_be_bytes()));
        } else {
            b.extend(format!("{} {} {}\n", p.x, p.y, p.z).as_bytes());
        }
    }
    b.extend(format!("\nCELLS {} {size}\n", cells.len()).as_bytes());
    for (_, nodes) in &cells {
        b.extend(ints(&[[nodes.len() as i32].as_slice(), nodes].concat()));
    }
    b.extend(format!("\nCELL_TYPES {}\n", cells.len()).as_bytes());
    b.extend(ints(&cells.iter().map(|(t, _)| *t).collect::<Vec<_>>()));
    b.extend(b"\n");
    b
}

#[test]
fn reads_quadratic_tetrahedra_ascii_and_binary() {
    let q = crate::mesh::gmsh::tests::quadratic_box();
    for binary in [false, true] {
        let raw = read(&write_legacy(&q, &[], binary)).unwrap();
        assert_eq!(raw.skipped_cells, 1, "binary {binary}");
        assert_eq!(raw.tets, q.tets, "binary {binary}");
        assert_eq!(raw.edge_nodes, q.edge_nodes, "binary {binary}");
        let (m, _) = TetMesh::try_new(raw, 1.0, None).unwrap();
        assert_eq!(m, q, "binary {binary}");
        let raw = read(&write_legacy(&q, &[0, 1, 2, 3, 4], binary)).unwrap();
        assert!(raw.edge_nodes.is_empty());
        assert_eq!(raw.tets, q.tets);
    }
    // A 4-point cell typed as quadratic.
    let e = message(&replace(
        &write_legacy(&q, &[0], false),
        b"\n22 10 24 ",
        b"\n22 24 24 ",
    ));
    assert!(
        e.contains("cell 1 is a VTK_QUADRATIC_TETRA (type 24) but has 4 points, not 10"),
        "{e}"
    );
}

#[test]
fn rejects_files_mixing_linear_and_quadratic_tetrahedra() {
    let q = crate::mesh::gmsh::tests::quadratic_box();
    for binary in [false, true] {
        let err = read(&write_legacy(&q, &[2], binary)).unwrap_err();
        assert!(matches!(err, Error::Mesh { .. }), "{err:?}");
        let e = err.to_string();
        assert!(
            e.contains("box.vtk")
                && e.contains("mixes 1 linear and 4 quadratic")
                && e.contains("VTK_TETRA (type 10) cells (cell ids 3)")
                && e.contains("element ids: 2]"),
            "{e}"
        );
        let e = read(&write_legacy(&q, &[0, 1, 3], binary))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("VTK_QUADRATIC_TETRA (type 24) cells (cell ids 3, 5)")
                && e.contains("element ids: 2, 4]"),
            "{e}"
        );
    }
}
