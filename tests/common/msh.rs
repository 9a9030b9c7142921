//! Gmsh `.msh` files with physical groups, written by the tests (Gmsh itself is not needed):
//! MSH 2.2 ASCII, MSH 4.1 ASCII and MSH 4.1 binary (little-endian, 8-byte size_t), following the
//! Gmsh reference manual's "MSH file format" section.
//!
//! A [`Msh`] holds nodes, tetrahedra (4 or 10 nodes, in softreach's order: corners, then the
//! mid-edge nodes of edges (0,1), (1,2), (2,0), (0,3), (1,3), (2,3)) and triangles (3 or 6
//! nodes in Gmsh's order), each on an entity that carries physical tags, and the physical
//! names. The writers give nodes sparse tags and, in MSH 2.2, write an element once per
//! physical group, as Gmsh does.

use nalgebra::Vector3;
use softreach::mesh::faces::boundary_faces;
use softreach::mesh::{TetMesh, generate};
use std::fmt::Write as _;

/// A mesh to write.
#[derive(Debug, Clone, Default)]
pub struct Msh {
    /// Node coordinates.
    pub nodes: Vec<[f64; 3]>,
    /// Tetrahedra (4 or 10 node indices, softreach order) and their volume entity.
    pub tets: Vec<(Vec<usize>, usize)>,
    /// Physical tags of each volume entity (entity tag = index + 1).
    pub volumes: Vec<Vec<i32>>,
    /// Triangles (3 or 6 node indices, Gmsh order) and their surface entity.
    pub triangles: Vec<(Vec<usize>, usize)>,
    /// Physical tags of each surface entity (entity tag = index + 1).
    pub surfaces: Vec<Vec<i32>>,
    /// `$PhysicalNames`: (dimension, tag, name).
    pub names: Vec<(u8, i32, String)>,
}

/// Gmsh tag of node `i`: sparse, not in index order of size.
pub fn node_tag(i: usize) -> u64 {
    3 * i as u64 + 11
}

/// Gmsh tag of element `k` (tetrahedra first, then triangles).
fn element_tag(k: usize) -> u64 {
    2 * k as u64 + 101
}

/// A 10-node tetrahedron's nodes in Gmsh order from ours: Gmsh's nodes 8 and 9 lie on edges
/// (3,2) and (3,1), our slots 9 and 8.
fn gmsh_order(nodes: &[usize]) -> Vec<usize> {
    if nodes.len() == 10 {
        [0, 1, 2, 3, 4, 5, 6, 7, 9, 8].map(|k| nodes[k]).to_vec()
    } else {
        nodes.to_vec()
    }
}

fn tet_type(n: usize) -> i32 {
    if n == 10 { 11 } else { 4 }
}

fn triangle_type(n: usize) -> i32 {
    if n == 6 { 9 } else { 2 }
}

impl Msh {
    /// Gmsh element tag of the `k`-th triangle.
    pub fn triangle_tag(&self, k: usize) -> u64 {
        element_tag(self.tets.len() + k)
    }

    /// MSH 2.2 ASCII.
    pub fn msh22(&self) -> String {
        let mut s = String::from("$MeshFormat\n2.2 0 8\n$EndMeshFormat\n");
        self.names_section(&mut s);
        writeln!(s, "$Nodes\n{}", self.nodes.len()).unwrap();
        for (i, p) in self.nodes.iter().enumerate() {
            writeln!(s, "{} {:e} {:e} {:e}", node_tag(i), p[0], p[1], p[2]).unwrap();
        }
        let mut lines = Vec::new();
        let mut k = 0;
        // One line per physical group, entity as second tag. Each copy has a number of its
        // own, as in Gmsh: the first copy element k's tag, the others far above.
        let mut add = |ty: i32, nodes: &[usize], entity: usize, physicals: &[i32]| {
            let tags: Vec<String> = nodes.iter().map(|&n| node_tag(n).to_string()).collect();
            let groups: Vec<i32> = if physicals.is_empty() {
                vec![0]
            } else {
                physicals.to_vec()
            };
            for (copy, p) in groups.into_iter().enumerate() {
                lines.push(format!(
                    "{} {ty} 2 {p} {} {}",
                    element_tag(k) + 1_000_000 * copy as u64,
                    entity + 1,
                    tags.join(" ")
                ));
            }
            k += 1;
        };
        for (nodes, v) in &self.tets {
            add(
                tet_type(nodes.len()),
                &gmsh_order(nodes),
                *v,
                &self.volumes[*v],
            );
        }
        for (nodes, f) in &self.triangles {
            add(triangle_type(nodes.len()), nodes, *f, &self.surfaces[*f]);
        }
        writeln!(s, "$EndNodes\n$Elements\n{}", lines.len()).unwrap();
        for l in lines {
            writeln!(s, "{l}").unwrap();
        }
        s.push_str("$EndElements\n");
        s
    }

    fn names_section(&self, s: &mut String) {
        if self.names.is_empty() {
            return;
        }
        writeln!(s, "$PhysicalNames\n{}", self.names.len()).unwrap();
        for (d, t, n) in &self.names {
            writeln!(s, "{d} {t} \"{n}\"").unwrap();
        }
        s.push_str("$EndPhysicalNames\n");
    }

    /// Element blocks of MSH 4.1: (dimension, entity tag, Gmsh type, [(element tag, nodes)]).
    #[allow(clippy::type_complexity)]
    fn blocks(&self) -> Vec<(i32, i32, i32, Vec<(u64, Vec<usize>)>)> {
        let mut out: Vec<(i32, i32, i32, Vec<(u64, Vec<usize>)>)> = Vec::new();
        let mut push = |dim: i32, entity: usize, ty: i32, tag: u64, nodes: Vec<usize>| {
            let entity = entity as i32 + 1;
            match out
                .iter_mut()
                .find(|b| b.0 == dim && b.1 == entity && b.2 == ty)
            {
                Some(b) => b.3.push((tag, nodes)),
                None => out.push((dim, entity, ty, vec![(tag, nodes)])),
            }
        };
        for (k, (nodes, v)) in self.tets.iter().enumerate() {
            push(
                3,
                *v,
                tet_type(nodes.len()),
                element_tag(k),
                gmsh_order(nodes),
            );
        }
        for (k, (nodes, f)) in self.triangles.iter().enumerate() {
            push(
                2,
                *f,
                triangle_type(nodes.len()),
                self.triangle_tag(k),
                nodes.clone(),
            );
        }
        out
    }

    fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in &self.nodes {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        (lo, hi)
    }

    /// MSH 4.1 ASCII: no points or curves in `$Entities`, one node block per file.
    pub fn msh41(&self) -> String {
        let mut s = String::from("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n");
        self.names_section(&mut s);
        let (lo, hi) = self.bounds();
        let bbox = format!(
            "{} {} {} {} {} {}",
            lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]
        );
        writeln!(
            s,
            "$Entities\n0 0 {} {}",
            self.surfaces.len(),
            self.volumes.len()
        )
        .unwrap();
        for (i, tags) in self.surfaces.iter().enumerate() {
            let t: Vec<String> = tags.iter().map(i32::to_string).collect();
            writeln!(s, "{} {bbox} {} {} 0", i + 1, tags.len(), t.join(" ")).unwrap();
        }
        for (i, tags) in self.volumes.iter().enumerate() {
            let t: Vec<String> = tags.iter().map(i32::to_string).collect();
            let bounding: Vec<String> = (1..=self.surfaces.len()).map(|b| b.to_string()).collect();
            writeln!(
                s,
                "{} {bbox} {} {} {} {}",
                i + 1,
                tags.len(),
                t.join(" "),
                bounding.len(),
                bounding.join(" ")
            )
            .unwrap();
        }
        s.push_str("$EndEntities\n");
        let n = self.nodes.len();
        writeln!(
            s,
            "$Nodes\n1 {n} {} {}\n3 1 0 {n}",
            node_tag(0),
            node_tag(n - 1)
        )
        .unwrap();
        for i in 0..n {
            writeln!(s, "{}", node_tag(i)).unwrap();
        }
        for p in &self.nodes {
            writeln!(s, "{:e} {:e} {:e}", p[0], p[1], p[2]).unwrap();
        }
        let blocks = self.blocks();
        let total: usize = blocks.iter().map(|b| b.3.len()).sum();
        let last = element_tag(total - 1);
        writeln!(
            s,
            "$EndNodes\n$Elements\n{} {total} {} {last}",
            blocks.len(),
            element_tag(0)
        )
        .unwrap();
        for (dim, entity, ty, elements) in blocks {
            writeln!(s, "{dim} {entity} {ty} {}", elements.len()).unwrap();
            for (tag, nodes) in elements {
                let tags: Vec<String> = nodes.iter().map(|&v| node_tag(v).to_string()).collect();
                writeln!(s, "{tag} {}", tags.join(" ")).unwrap();
            }
        }
        s.push_str("$EndElements\n");
        s
    }

    /// MSH 4.1 binary, little-endian, 8-byte size_t.
    pub fn msh41_binary(&self) -> Vec<u8> {
        let int = |v: i32| v.to_le_bytes().to_vec();
        let size = |v: u64| v.to_le_bytes().to_vec();
        let real = |v: f64| v.to_le_bytes().to_vec();
        let mut b = b"$MeshFormat\n4.1 1 8\n".to_vec();
        b.extend(int(1));
        b.extend(b"\n$EndMeshFormat\n");
        let mut names = String::new();
        self.names_section(&mut names);
        b.extend(names.as_bytes());
        let (lo, hi) = self.bounds();
        b.extend(b"$Entities\n");
        for c in [0, 0, self.surfaces.len() as u64, self.volumes.len() as u64] {
            b.extend(size(c));
        }
        let entity = |b: &mut Vec<u8>, tag: usize, tags: &[i32], bounding: usize| {
            b.extend(int(tag as i32));
            for v in lo.iter().chain(&hi) {
                b.extend(real(*v));
            }
            b.extend(size(tags.len() as u64));
            for &t in tags {
                b.extend(int(t));
            }
            b.extend(size(bounding as u64));
            for k in 1..=bounding {
                b.extend(int(k as i32));
            }
        };
        for (i, tags) in self.surfaces.iter().enumerate() {
            entity(&mut b, i + 1, tags, 0);
        }
        for (i, tags) in self.volumes.iter().enumerate() {
            entity(&mut b, i + 1, tags, self.surfaces.len());
        }
        b.extend(b"\n$EndEntities\n$Nodes\n");
        let n = self.nodes.len();
        for v in [1, n as u64, node_tag(0), node_tag(n - 1)] {
            b.extend(size(v));
        }
        b.extend([int(3), int(1), int(0)].concat());
        b.extend(size(n as u64));
        for i in 0..n {
            b.extend(size(node_tag(i)));
        }
        for p in &self.nodes {
            for c in p {
                b.extend(real(*c));
            }
        }
        let blocks = self.blocks();
        let total: usize = blocks.iter().map(|b| b.3.len()).sum();
        b.extend(b"\n$EndNodes\n$Elements\n");
        for v in [
            blocks.len() as u64,
            total as u64,
            element_tag(0),
            element_tag(total - 1),
        ] {
            b.extend(size(v));
        }
        for (dim, entity, ty, elements) in blocks {
            b.extend([int(dim), int(entity), int(ty)].concat());
            b.extend(size(elements.len() as u64));
            for (tag, nodes) in elements {
                b.extend(size(tag));
                for v in nodes {
                    b.extend(size(node_tag(v)));
                }
            }
        }
        b.extend(b"\n$EndElements\n");
        b
    }

    /// The file in `format` (`"msh22"`, `"msh41"` or `"msh41-binary"`).
    pub fn bytes(&self, format: &str) -> Vec<u8> {
        match format {
            "msh22" => self.msh22().into_bytes(),
            "msh41" => self.msh41().into_bytes(),
            "msh41-binary" => self.msh41_binary(),
            other => panic!("unknown format {other}"),
        }
    }
}

/// The formats [`Msh::bytes`] writes.
pub const FORMATS: [&str; 3] = ["msh22", "msh41", "msh41-binary"];

/// Side of the hollow cube (m) and of its hole.
pub const SIDE: f64 = 0.03;
/// The hole: the middle cell, [0.01, 0.02]³.
pub const HOLE: [f64; 2] = [0.01, 0.02];

/// Physical groups of [`hollow_cube`]: volumes 1 "bottom" (z < 0.015) and 2 "top", both also
/// in 3 "body"; surfaces 7 "wall" (the hole's wall) and 8 (unnamed: the outer boundary).
pub const BOTTOM: i32 = 1;
/// See [`BOTTOM`].
pub const TOP: i32 = 2;
/// See [`BOTTOM`].
pub const BODY: i32 = 3;
/// See [`BOTTOM`].
pub const WALL: i32 = 7;
/// See [`BOTTOM`].
pub const OUTER: i32 = 8;

/// A 0.03 m cube of 3 × 3 × 3 cells (beam generator, 6 tetrahedra per cell) with its middle
/// cell removed, as a Gmsh mesh with the groups of [`BOTTOM`]; quadratic (10-node tetrahedra,
/// 6-node triangles) when `quadratic`. Every other wall triangle is written with its winding
/// reversed (the reader must orient them itself).
pub fn hollow_cube(quadratic: bool) -> Msh {
    let raw = generate::beam([SIDE; 3], [3, 3, 3]).unwrap();
    let (full, _) = TetMesh::try_new(raw, 1.0, None).unwrap();
    let full = if quadratic {
        full.elevate(|_, _, m| m)
    } else {
        full
    };
    let centroid = |e: usize| -> Vector3<f64> {
        full.tets[e]
            .iter()
            .map(|&n| full.nodes[n])
            .sum::<Vector3<f64>>()
            / 4.0
    };
    let in_hole = |e: usize| centroid(e).iter().all(|&v| v > HOLE[0] && v < HOLE[1]);
    let keep: Vec<usize> = (0..full.n_tets()).filter(|&e| !in_hole(e)).collect();
    let mut msh = Msh {
        nodes: full.nodes.iter().map(|p| [p.x, p.y, p.z]).collect(),
        volumes: vec![vec![BOTTOM, BODY], vec![TOP, BODY]],
        surfaces: vec![vec![WALL], vec![OUTER]],
        names: vec![
            (3, BOTTOM, "bottom".into()),
            (3, TOP, "top".into()),
            (3, BODY, "body".into()),
            (2, WALL, "wall".into()),
        ],
        ..Default::default()
    };
    // The bottom volume's tetrahedra first: every format lists them in this order (MSH 4.1
    // by entity).
    for bottom in [true, false] {
        for &e in &keep {
            if (centroid(e).z < 0.5 * SIDE) == bottom {
                let nodes: Vec<usize> = full.element_nodes(e).collect();
                msh.tets.push((nodes, if bottom { 0 } else { 1 }));
            }
        }
    }
    let wall = boundary_faces(&full, in_hole);
    for (k, f) in wall.into_iter().enumerate() {
        let f = if k % 2 == 1 {
            softreach::mesh::faces::reversed(&f)
        } else {
            f
        };
        msh.triangles.push((f, 0));
    }
    let outer = boundary_faces(&full, |_| true);
    msh.triangles.extend(outer.into_iter().map(|f| (f, 1)));
    msh
}
