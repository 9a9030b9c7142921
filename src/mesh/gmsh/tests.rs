//! Tests of the reader, on the fixtures in tests/fixtures.

use super::*;
use crate::mesh::TetMesh;

pub(crate) const MSH22: &[u8] = include_bytes!("../../../tests/fixtures/box_msh22.msh");
pub(crate) const MSH41: &[u8] = include_bytes!("../../../tests/fixtures/box_msh41.msh");
const MSH41_LE: &[u8] = include_bytes!("../../../tests/fixtures/box_msh41_bin_le.msh");
const MSH41_BE4: &[u8] = include_bytes!("../../../tests/fixtures/box_msh41_bin_be_size4.msh");
pub(crate) const ALL: [(&str, &[u8]); 4] = [
    ("msh22", MSH22),
    ("msh41", MSH41),
    ("msh41 binary LE", MSH41_LE),
    ("msh41 binary BE size_t=4", MSH41_BE4),
];

/// The mesh in every fixture (tests/fixtures/make_fixtures.py): a box split into five
/// tetrahedra, plus a vertex, two lines and two triangles. Nodes are in file order.
pub(crate) fn expected_box() -> RawMesh {
    RawMesh {
        nodes: vec![
            [-0.5, 0.0, 0.125],
            [1.25, 0.0, 0.125],
            [1.25, 2.5, 0.125],
            [-0.5, 2.5, 0.125],
            [-0.5, 0.0, 3.0],
            [1.25, 0.0, 3.0],
            [1.25, 2.5, 3.0],
            [-0.5, 2.5, 3.0],
        ],
        tets: vec![
            [0, 1, 3, 4],
            [2, 3, 1, 6],
            [5, 4, 6, 1],
            [7, 6, 4, 3],
            [1, 3, 4, 6],
        ],
        edge_nodes: vec![],
        skipped_cells: 5,
    }
}

/// Deterministic pseudo-random numbers (64-bit LCG, high bits).
pub(crate) struct Lcg(pub(crate) u64);
impl Lcg {
    pub(crate) fn next(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0 >> 33
    }
    pub(crate) fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

fn read(bytes: &[u8]) -> Result<RawMesh> {
    read_msh(bytes, Some(Path::new("box.msh")))
}

fn message(bytes: &[u8]) -> String {
    match read(bytes) {
        Ok(m) => panic!("expected an error, got {m:?}"),
        Err(e) => e.to_string(),
    }
}

fn line_of(bytes: &[u8]) -> Option<usize> {
    match read(bytes) {
        Err(Error::MeshParse { location, .. }) => location.line,
        other => panic!("expected a parse error, got {other:?}"),
    }
}

fn replace(bytes: &[u8], from: &[u8], to: &[u8]) -> Vec<u8> {
    let i = bytes
        .windows(from.len())
        .position(|w| w == from)
        .expect("pattern in fixture");
    [&bytes[..i], to, &bytes[i + from.len()..]].concat()
}

fn le(values: &[u64]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

#[test]
fn reads_every_fixture_exactly() {
    for (name, bytes) in ALL {
        assert_eq!(read(bytes).unwrap(), expected_box(), "{name}");
    }
}

#[test]
fn fixture_is_a_valid_mesh() {
    let (mesh, report) = TetMesh::try_new(read(MSH41).unwrap(), 1.0, None).unwrap();
    assert_eq!(
        (mesh.n_nodes(), mesh.n_tets(), report.skipped_cells),
        (8, 5, 5)
    );
    assert!((mesh.volume() - 1.75 * 2.5 * 2.875).abs() < 1e-12);
}

#[test]
fn every_truncation_errs_or_gives_the_whole_mesh() {
    for (name, bytes) in ALL {
        let essential = bytes
            .windows(12)
            .position(|w| w == b"$EndElements")
            .unwrap()
            + 12;
        for len in 0..=bytes.len() {
            match read(&bytes[..len]) {
                Ok(m) => {
                    assert!(len >= essential, "{name} cut at {len} parsed");
                    assert_eq!(m, expected_box(), "{name} cut at {len}");
                }
                Err(e) => assert!(len < bytes.len(), "{name}: {e}"),
            }
        }
    }
}

#[test]
fn random_garbage_errs() {
    let mut rng = Lcg(17);
    let prefixes: [&[u8]; 4] = [
        b"",
        b"$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n",
        b"$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Elements\n",
        b"$MeshFormat\n4.1 1 8\n\x01\x00\x00\x00\n$EndMeshFormat\n$Nodes\n",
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
    let mut rng = Lcg(5);
    for (_, bytes) in ALL {
        for _ in 0..1500 {
            let mut b = bytes.to_vec();
            for _ in 0..1 + rng.below(4) {
                let i = rng.below(b.len());
                b[i] = match rng.below(3) {
                    0 => rng.next() as u8,
                    1 => b"0123456789-$ \n"[rng.below(14)],
                    _ => 0xff,
                };
            }
            let _ = read(&b);
        }
    }
}

#[test]
fn rejects_counts_larger_than_the_file() {
    let b = replace(MSH22, b"$Nodes\n8\n", b"$Nodes\n99999999999\n");
    let e = message(&b);
    assert!(
        e.contains("declares 99999999999 nodes") && e.contains("box.msh:10"),
        "{e}"
    );

    let b = replace(
        MSH22,
        b"$Elements\n10\n",
        b"$Elements\n18446744073709551615\n",
    );
    assert!(message(&b).contains("declares 18446744073709551615 elements"));

    let b = replace(MSH22, b"$Nodes\n8\n", b"$Nodes\n-8\n");
    assert!(message(&b).contains("expected a non-negative integer, found `-8`"));

    // First node block of the binary file: 3 ints then its node count.
    let header = [b"$Nodes\n".as_slice(), &le(&[3, 8, 1, 100])].concat();
    let block = [0u32, 1, 0].iter().flat_map(|v| v.to_le_bytes());
    let from = [header.clone(), block.clone().collect(), le(&[3])].concat();
    let to = [header, block.collect(), le(&[1 << 60])].concat();
    let e = message(&replace(MSH41_LE, &from, &to));
    assert!(
        e.contains("declares 1152921504606846976 nodes") && e.contains("byte offset"),
        "{e}"
    );

    let e = message(&replace(
        MSH41_LE,
        &le(&[5, 10, 1, 51]),
        &le(&[u64::MAX, 10, 1, 51]),
    ));
    assert!(e.contains("element blocks"), "{e}");
}

#[test]
fn rejects_missing_end_markers() {
    let e = message(&replace(MSH22, b"$EndNodes\n", b""));
    assert!(e.contains("expected $EndNodes, found `$Elements`"), "{e}");
    assert!(e.contains("box.msh:19"), "{e}");
    let e = message(&replace(MSH41, b"$EndNodes\n", b""));
    assert!(e.contains("expected $EndNodes"), "{e}");
    let e = message(&replace(MSH41_LE, b"$EndNodes\n", b""));
    assert!(
        e.contains("expected $EndNodes") && e.contains("byte offset"),
        "{e}"
    );
    let e = message(&MSH22[..MSH22.len() - 13]);
    assert!(
        e.contains("$NodeData") && e.contains("not closed by $EndNodeData"),
        "{e}"
    );
    let b = replace(MSH41_LE, b"$EndNodeData", b"$EndNodeDatX");
    assert!(message(&b).contains("not closed by $EndNodeData"));
}

#[test]
fn rejects_elements_referencing_absent_nodes() {
    let b = replace(
        MSH22,
        b"21 4 3 2 1 3 12 1 3 56",
        b"21 4 3 2 1 3 12 1 999 56",
    );
    let e = message(&b);
    assert!(e.contains("element 21 references node 999"), "{e}");
    assert_eq!(line_of(&b), Some(24));

    let b = replace(MSH41, b"\n21 12 1 3 56\n", b"\n21 12 1 999 56\n");
    assert!(message(&b).contains("element 21 references node 999"));

    let b = replace(
        MSH41_LE,
        &le(&[21, 12, 1, 3, 56]),
        &le(&[21, 12, 1, 999, 56]),
    );
    let e = message(&b);
    assert!(
        e.contains("element 21 references node 999") && e.contains("byte offset"),
        "{e}"
    );
}

#[test]
fn rejects_unsupported_versions() {
    for to in [
        b"3.0 0 8".as_slice(),
        b"4.0 0 8",
        b"4 0 8",
        b"x 0 8",
        b"1e400 0 8",
    ] {
        let e = message(&replace(MSH41, b"4.1 0 8", to));
        assert!(
            e.contains("unsupported MSH version") && e.contains("2.2"),
            "{e}"
        );
        assert!(e.contains("4.1 (ASCII or binary)"), "{e}");
    }
    let e = message(&replace(MSH22, b"2.2 0 8", b"2.2 1 8"));
    assert!(e.contains("binary MSH 2.2 is not supported"), "{e}");
    let e = message(&replace(MSH41_LE, b"4.1 1 8", b"4.1 1 2"));
    assert!(e.contains("must be 4 or 8"), "{e}");
    let e = message(&replace(
        MSH41_LE,
        b"\x01\x00\x00\x00\n$End",
        b"\x02\x00\x00\x00\n$End",
    ));
    assert!(e.contains("endianness marker"), "{e}");
    let e = message(b"$Mesh\n");
    assert!(e.contains("must start with $MeshFormat"), "{e}");
    assert!(message(b"").contains("unexpected end of file"));
}

#[test]
fn rejects_bad_records() {
    let e = message(&replace(MSH22, b"12 1.25 2.5 0.125", b"3 1.25 2.5 0.125"));
    assert!(e.contains("node tag 3 is defined twice"), "{e}");
    let e = message(&replace(MSH22, b"12 1.25 2.5 0.125", b"12 1.25 nan 0.125"));
    assert!(e.contains("y coordinate `nan` is not finite"), "{e}");
    let e = message(&replace(MSH22, b"12 1.25 2.5 0.125", b"12 1.25 2.5"));
    assert!(e.contains("missing z coordinate"), "{e}");
    let e = message(&replace(
        MSH22,
        b"20 4 2 2 1 7 3 1 100",
        b"20 4 2 2 1 7 3 1",
    ));
    assert!(e.contains("element 20 is a 4-node tetrahedron"), "{e}");
    let e = message(&replace(MSH41, b"20 7 3 1 100", b"20 7 3 1 100 5"));
    assert!(e.contains("not list exactly 4"), "{e}");
    let e = message(&replace(MSH22, b"$Nodes\n8\n", b"$Nodes\n9\n"));
    assert!(
        e.contains("found `$EndNodes`") && e.contains("fewer entries"),
        "{e}"
    );
    let e = message(&replace(MSH41, b"3 8 1 100", b"3 9 1 100"));
    assert!(e.contains("declares 9 nodes but its blocks hold 8"), "{e}");
    let e = message(&replace(MSH41, b"1 2 1 2\n", b"1 2 7 2\n"));
    assert!(e.contains("parametric flag"), "{e}");
    let e = message(&replace(MSH22, b"7 -0.5 0 0.125", b"7 -0.5 \xff 0.125"));
    assert!(e.contains("not UTF-8"), "{e}");
    let e = message(&replace(MSH22, b"$Elements", b"Elements"));
    assert!(e.contains("expected a section header"), "{e}");
    let mut b = MSH22.to_vec();
    b.truncate(b.windows(9).position(|w| w == b"$Elements").unwrap());
    assert!(message(&b).contains("no $Elements section"));
    let e = message(&replace(
        MSH22,
        b"$Nodes\n",
        b"$Elements\n0\n$EndElements\n$Nodes\n",
    ));
    assert!(e.contains("before $Nodes"), "{e}");
    // Type 200 has no known size, so a binary block of it cannot be stepped over.
    let from = [0u32, 1, 15]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect::<Vec<_>>();
    let to = [0u32, 1, 200]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect::<Vec<_>>();
    let e = message(&replace(
        MSH41_LE,
        &[from, le(&[1])].concat(),
        &[to, le(&[1])].concat(),
    ));
    assert!(e.contains("element type 200"), "{e}");
}

#[test]
fn ascii_skips_unknown_element_types_and_crlf() {
    let b = replace(MSH41, b"0 1 15 1\n1 7\n", b"0 1 200 1\n1 7 3 1 2 5 8\n");
    assert_eq!(read(&b).unwrap(), expected_box());
    let crlf: Vec<u8> = MSH22
        .iter()
        .flat_map(|&c| {
            if c == b'\n' {
                vec![b'\r', b'\n']
            } else {
                vec![c]
            }
        })
        .collect();
    assert_eq!(read(&crlf).unwrap(), expected_box());
}

#[test]
fn element_sizes_match_gmsh_names() {
    let sizes = [
        (1, 2),
        (2, 3),
        (4, 4),
        (5, 8),
        (11, 10),
        (15, 1),
        (29, 20),
        (33, 28),
    ];
    for (t, n) in sizes
        .into_iter()
        .chain([(36, 16), (66, 11), (75, 286), (79, 74), (98, 1000)])
    {
        assert_eq!(nodes_per_element(t), Some(n), "type {t}");
    }
    for t in [0, 34, 35, 67, 76, 84, 99, u64::MAX] {
        assert_eq!(nodes_per_element(t), None, "type {t}");
    }
}

/// The box elevated to quadratic tetrahedra (mid-edge nodes numbered after the corners).
pub(crate) fn quadratic_box() -> TetMesh {
    let (m, _) = TetMesh::try_new(expected_box(), 1.0, None).unwrap();
    m.elevate(|_, _, mid| mid)
}

/// Gmsh's order of a 10-node tetrahedron's nodes as positions in ours (corners, then our mid-edge
/// slots): Gmsh's node 8 lies on edge (3,2), our slot 9; its node 9 on edge (3,1), our slot 8
/// (Gmsh reference manual, "Node ordering"; `MTetrahedron10` in Gmsh's source).
pub(crate) const GMSH_FROM_OURS: [usize; 10] = [0, 1, 2, 3, 4, 5, 6, 7, 9, 8];

/// Node tag of node `i` in the files written below: sparse and not in index order.
fn node_tag(i: usize) -> u64 {
    1000 - 7 * i as u64
}

/// An element to write: (Gmsh type, element tag, node tags in Gmsh order).
type GmshElement = (u64, u64, Vec<u64>);
/// A block of elements of one type: (Gmsh type, [(element tag, node tags)]).
type GmshBlock = (u64, Vec<(u64, Vec<u64>)>);

/// The elements of `m` as (Gmsh type, element tag, node tags in Gmsh order), plus a
/// second-order triangle (type 9) and a line, which the reader must skip.
fn gmsh_elements(m: &TetMesh, linear_ids: &[usize]) -> Vec<GmshElement> {
    let mut out: Vec<GmshElement> = vec![
        (9, 1, (0..6).map(node_tag).collect()),
        (1, 2, vec![node_tag(0), node_tag(1)]),
    ];
    for e in 0..m.n_tets() {
        let ours: Vec<usize> = m.element_nodes(e).collect();
        let tags: Vec<u64> = if linear_ids.contains(&e) {
            ours[..4].iter().map(|&v| node_tag(v)).collect()
        } else {
            GMSH_FROM_OURS.iter().map(|&k| node_tag(ours[k])).collect()
        };
        let ty = if tags.len() == 10 { 11 } else { 4 };
        out.push((ty, 10 + e as u64, tags));
    }
    out
}

/// `m` as MSH 2.2 ASCII; the elements in `linear_ids` are written as 4-node tetrahedra.
fn write_msh22(m: &TetMesh, linear_ids: &[usize]) -> Vec<u8> {
    let mut s = String::from("$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n");
    s += &format!("{}\n", m.n_nodes());
    for (i, p) in m.nodes.iter().enumerate() {
        s += &format!("{} {} {} {}\n", node_tag(i), p.x, p.y, p.z);
    }
    let elements = gmsh_elements(m, linear_ids);
    s += &format!("$EndNodes\n$Elements\n{}\n", elements.len());
    for (ty, tag, nodes) in elements {
        let nodes: Vec<String> = nodes.iter().map(u64::to_string).collect();
        s += &format!("{tag} {ty} 2 1 1 {}\n", nodes.join(" "));
    }
    s += "$EndElements\n";
    s.into_bytes()
}

/// One Gmsh entity block per element type, in first-use order.
fn blocks(elements: Vec<GmshElement>) -> Vec<GmshBlock> {
    let mut out: Vec<GmshBlock> = Vec::new();
    for (ty, tag, nodes) in elements {
        match out.iter_mut().find(|(t, _)| *t == ty) {
            Some((_, b)) => b.push((tag, nodes)),
            None => out.push((ty, vec![(tag, nodes)])),
        }
    }
    out
}

fn dim_of(ty: u64) -> u64 {
    match ty {
        1 => 1,
        9 => 2,
        _ => 3,
    }
}

/// `m` as MSH 4.1 ASCII (one node block).
fn write_msh41(m: &TetMesh, linear_ids: &[usize]) -> Vec<u8> {
    let n = m.n_nodes();
    let (lo, hi) = (node_tag(n - 1), node_tag(0));
    let mut s = String::from("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n");
    s += &format!("1 {n} {lo} {hi}\n3 1 0 {n}\n");
    for i in 0..n {
        s += &format!("{}\n", node_tag(i));
    }
    for p in &m.nodes {
        s += &format!("{} {} {}\n", p.x, p.y, p.z);
    }
    let elements = gmsh_elements(m, linear_ids);
    let total = elements.len();
    let blocks = blocks(elements);
    s += &format!(
        "$EndNodes\n$Elements\n{} {total} 1 {}\n",
        blocks.len(),
        10 + m.n_tets()
    );
    for (ty, elems) in blocks {
        s += &format!("{} 1 {ty} {}\n", dim_of(ty), elems.len());
        for (tag, nodes) in elems {
            let nodes: Vec<String> = nodes.iter().map(u64::to_string).collect();
            s += &format!("{tag} {}\n", nodes.join(" "));
        }
    }
    s += "$EndElements\n";
    s.into_bytes()
}

/// `m` as MSH 4.1 binary, little-endian, 8-byte size_t (one node block).
fn write_msh41_binary(m: &TetMesh, linear_ids: &[usize]) -> Vec<u8> {
    let n = m.n_nodes();
    let int = |v: i32| v.to_le_bytes().to_vec();
    let mut b = b"$MeshFormat\n4.1 1 8\n".to_vec();
    b.extend(int(1));
    b.extend(b"\n$EndMeshFormat\n$Nodes\n");
    b.extend(le(&[1, n as u64, node_tag(n - 1), node_tag(0)]));
    b.extend([int(3), int(1), int(0)].concat());
    b.extend(le(&[n as u64]));
    b.extend(le(&(0..n).map(node_tag).collect::<Vec<_>>()));
    for p in &m.nodes {
        b.extend([p.x, p.y, p.z].iter().flat_map(|c| c.to_le_bytes()));
    }
    let elements = gmsh_elements(m, linear_ids);
    let total = elements.len() as u64;
    let blocks = blocks(elements);
    b.extend(b"\n$EndNodes\n$Elements\n");
    b.extend(le(&[blocks.len() as u64, total, 1, 10 + m.n_tets() as u64]));
    for (ty, elems) in blocks {
        b.extend([int(dim_of(ty) as i32), int(1), int(ty as i32)].concat());
        b.extend(le(&[elems.len() as u64]));
        for (tag, nodes) in elems {
            b.extend(le(&[tag]));
            b.extend(le(&nodes));
        }
    }
    b.extend(b"\n$EndElements\n");
    b
}

type Writer = fn(&TetMesh, &[usize]) -> Vec<u8>;
const WRITERS: [(&str, Writer); 3] = [
    ("msh22", write_msh22),
    ("msh41", write_msh41),
    ("msh41 binary", write_msh41_binary),
];

#[test]
fn gmsh_order_is_our_edge_order_with_the_last_two_swapped() {
    // Gmsh node 4 + g lies on GMSH_EDGES[g]; in our order that node sits at GMSH_FROM_OURS.
    for (g, [a, b]) in GMSH_EDGES.iter().enumerate() {
        let ours = EDGES[GMSH_FROM_OURS[4 + g] - 4];
        assert!(ours == [*a, *b] || ours == [*b, *a], "gmsh node {}", 4 + g);
        assert_eq!(FROM_GMSH[GMSH_FROM_OURS[4 + g] - 4], 4 + g);
    }
}

#[test]
fn reads_quadratic_tetrahedra_in_every_format() {
    let q = quadratic_box();
    assert_eq!(q.n_nodes(), 8 + 18);
    for (name, write) in WRITERS {
        let raw = read(&write(&q, &[])).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(
            raw.skipped_cells, 2,
            "{name}: the 6-node triangle and the line"
        );
        assert_eq!(raw.tets, q.tets, "{name}");
        assert_eq!(raw.edge_nodes, q.edge_nodes, "{name}");
        let (m, report) = TetMesh::try_new(raw, 1.0, None).unwrap();
        assert!(
            report.reoriented.is_empty() && report.dropped_nodes == 0,
            "{name}"
        );
        assert_eq!(m, q, "{name}");
        // Each mid-edge node is the midpoint of the edge it is listed for.
        for (e, t) in m.tets.iter().enumerate() {
            for (k, [i, j]) in EDGES.iter().enumerate() {
                let mid = (m.nodes[t[*i]] + m.nodes[t[*j]]) * 0.5;
                assert_eq!(
                    m.nodes[m.edge_nodes[e][k]], mid,
                    "{name} element {e} edge {k}"
                );
            }
        }
        // A linear file written by the same writer still reads as linear.
        let raw = read(&write(&q, &[0, 1, 2, 3, 4])).unwrap();
        assert!(raw.edge_nodes.is_empty(), "{name}");
        assert_eq!(raw.tets, q.tets, "{name}");
    }
}

#[test]
fn rejects_files_mixing_linear_and_quadratic_tetrahedra() {
    let q = quadratic_box();
    // Element ids count tetrahedra in read order; MSH 4.1 groups them in blocks by type.
    let ids = [
        ("msh22", "3", "1, 3"),
        ("msh41", "4", "3, 4"),
        ("msh41 binary", "4", "3, 4"),
    ];
    for ((name, write), (_, one, two)) in WRITERS.into_iter().zip(ids) {
        let err = read(&write(&q, &[3])).unwrap_err();
        assert!(matches!(err, Error::Mesh { .. }), "{name}: {err:?}");
        let e = err.to_string();
        assert!(
            e.contains("box.msh")
                && e.contains("mixes 1 linear and 4 quadratic")
                && e.contains("Gmsh tags 13")
                && e.contains(&format!("element ids: {one}]")),
            "{name}: {e}"
        );
        let e = read(&write(&q, &[0, 2, 4])).unwrap_err().to_string();
        assert!(
            e.contains("10-node (type 11) tetrahedra (Gmsh tags 11, 13)")
                && e.contains(&format!("element ids: {two}]")),
            "{name}: {e}"
        );
    }
}

#[test]
fn rejects_quadratic_tetrahedra_with_the_wrong_node_count() {
    let q = quadratic_box();
    let b = write_msh22(&q, &[]);
    let line = format!("10 11 2 1 1 {}", node_tag(q.tets[0][0]));
    let text = String::from_utf8(b).unwrap();
    let start = text.find(&line).unwrap();
    let end = start + text[start..].find('\n').unwrap();
    let cut = format!("{} 5\n{}", &text[..end], &text[end + 1..]);
    let e = message(cut.as_bytes());
    assert!(
        e.contains("element 10 is a 10-node tetrahedron (type 11)") && e.contains("exactly 10"),
        "{e}"
    );
}

fn groups_of(bytes: &[u8]) -> PhysicalGroups {
    read_msh_with_groups(bytes, Some(Path::new("box.msh")))
        .unwrap()
        .1
}

/// The physical tags of each tetrahedron.
fn tet_sets(g: &PhysicalGroups) -> Vec<Vec<i32>> {
    g.tet_tags
        .iter()
        .map(|&k| g.tag_sets[k as usize].clone())
        .collect()
}

#[test]
fn fixtures_carry_their_physical_groups() {
    // MSH 2.2: every element's first tag is 2; both triangles are kept with it.
    let g = groups_of(MSH22);
    let name = |dim, tag, name: &str| PhysicalName {
        dim,
        tag,
        name: name.into(),
    };
    assert_eq!(g.names, vec![name(2, 1, "skin"), name(3, 2, "body")]);
    assert_eq!(tet_sets(&g), vec![vec![2]; 5]);
    assert_eq!(g.triangles.len(), 2);
    assert_eq!(
        (
            g.triangles[0].element,
            &g.triangles[0].nodes,
            &g.triangles[0].tags
        ),
        (50, &vec![0, 1, 2], &vec![2])
    );
    assert_eq!(g.tag_of(3, "body"), Some(2));
    assert_eq!(g.tag_of(2, "body"), None);
    // MSH 4.1: the tetrahedra sit on volume 1 (physical 1, "body"); the triangles on a surface
    // that $Entities does not list, so they belong to no group and are not kept.
    for bytes in [MSH41, MSH41_LE, MSH41_BE4] {
        let g = groups_of(bytes);
        assert_eq!(g.names, vec![name(3, 1, "body")]);
        assert_eq!(tet_sets(&g), vec![vec![1]; 5]);
        assert!(g.triangles.is_empty());
        assert_eq!(g.describe(3), "\"body\" (tag 1, 5 tetrahedra)");
        assert_eq!(g.describe(2), "none");
    }
}

#[test]
fn msh22_elements_repeated_for_another_group_are_kept_once() {
    // Gmsh writes an element once per physical group, under a new number each time.
    let b = replace(MSH22, b"$Elements\n10\n", b"$Elements\n12\n");
    let b = replace(
        &b,
        b"$EndElements",
        b"90 4 2 5 1 3 1 100 56\n91 2 2 6 1 7 3 12\n$EndElements",
    );
    let (raw, g) = read_msh_with_groups(&b, None).unwrap();
    assert_eq!(raw.tets, expected_box().tets);
    assert_eq!(
        tet_sets(&g),
        vec![vec![2], vec![2], vec![2], vec![2], vec![2, 5]]
    );
    assert_eq!(g.triangles.len(), 2);
    // The first copy's number stays, the tags merge.
    assert_eq!(
        (g.triangles[0].element, &g.triangles[0].tags),
        (50, &vec![2, 6])
    );
    // Physical tag 0 is no group; such a triangle is not kept.
    let b = replace(MSH22, b"51 2 2 2 1 7 12 1", b"51 2 2 0 1 7 12 1");
    assert_eq!(groups_of(&b).triangles.len(), 1);
}

#[test]
fn rejects_bad_groups_and_triangles() {
    let e = message(&replace(MSH22, b"2 1 \"skin\"", b"2 1 skin"));
    assert!(
        e.contains("must be in double quotes") && e.contains("box.msh:6"),
        "{e}"
    );
    let e = message(&replace(MSH22, b"2 1 \"skin\"", b"4 1 \"skin\""));
    assert!(e.contains("dimension must be 0 to 3"), "{e}");
    let e = message(&replace(
        MSH22,
        b"$PhysicalNames\n2\n",
        b"$PhysicalNames\n99999\n",
    ));
    assert!(e.contains("declares 99999 physical names"), "{e}");
    let e = message(&replace(MSH22, b"50 2 2 2 1 7 3 12", b"50 2 2 2 1 7 3"));
    assert!(
        e.contains("element 50 is a 3-node triangle (type 2)") && e.contains("exactly 3"),
        "{e}"
    );
    let e = message(&replace(MSH22, b"50 2 2 2 1 7 3 12", b"50 2 2 2 1 7 3 999"));
    assert!(e.contains("element 50 references node 999"), "{e}");
    let e = message(&replace(MSH22, b"50 2 2 2 1", b"50 2 2 9999999999 1"));
    assert!(e.contains("physical tag 9999999999 is out of range"), "{e}");
    // $Entities: a volume line cut short, a count the file cannot hold, a second section.
    let e = message(&replace(MSH41, b"1.25 2.5 3 1 1 0", b"1.25 2.5 3 1 1"));
    assert!(e.contains("missing number of bounding entities"), "{e}");
    let e = message(&replace(
        MSH41,
        b"$Entities\n1 1 0 1",
        b"$Entities\n1 1 0 99999",
    ));
    assert!(e.contains("declares 99999 entities"), "{e}");
    let e = message(&replace(
        MSH41,
        b"$EndEntities\n",
        b"$EndEntities\n$Entities\n0 0 0 0\n$EndEntities\n",
    ));
    assert!(e.contains("a second $Entities"), "{e}");
    let counts = le(&[1, 0, 0, 1]);
    let e = message(&replace(
        MSH41_LE,
        &[b"$Entities\n".as_slice(), &counts].concat(),
        &[b"$Entities\n".as_slice(), &le(&[1, 0, 0, 1 << 40])].concat(),
    ));
    assert!(e.contains("entities") && e.contains("byte offset"), "{e}");
}

#[test]
fn msh41_triangles_take_their_surface_entitys_groups() {
    // Give the fixture's surface entity 1 the physical tag 4 (named "skin").
    let b = replace(MSH41, b"$Entities\n1 1 0 1\n", b"$Entities\n1 1 1 1\n");
    let b = replace(
        &b,
        b"0 2 1 -1\n",
        b"0 2 1 -1\n1 -0.5 0 0.125 1.25 2.5 0.125 1 -4 0\n",
    );
    let b = replace(&b, b"1\n3 1 \"body\"", b"2\n3 1 \"body\"\n2 4 \"skin\"");
    let g = groups_of(&b);
    assert_eq!(g.triangles.len(), 2);
    // A negative physical tag counts as its absolute value.
    assert!(g.triangles.iter().all(|t| t.tags == vec![4]));
    assert_eq!(g.triangles[1].nodes, vec![0, 2, 3]);
    assert_eq!(g.tag_of(2, "skin"), Some(4));
    assert_eq!(g.describe(2), "\"skin\" (tag 4, 2 triangles)");
    // The mesh itself is unchanged, and so are the skipped cells.
    let raw = read(&b).unwrap();
    assert_eq!(raw, expected_box());
}
