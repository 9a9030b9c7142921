//! Tetrahedral meshes, linear (4-node) or quadratic (10-node): the container, built-in
//! generators, file readers, validation, elevation to second order and uniform refinement.
//!
//! A [`TetMesh`] holds node coordinates (m), the corners of every tetrahedron with positive
//! orientation (`det[x1-x0, x2-x0, x3-x0] > 0`) and, for a quadratic mesh, the six mid-edge
//! nodes of every tetrahedron in the edge order [`EDGES`] (VTK's `VTK_QUADRATIC_TETRA` order;
//! readers translate their own orders). Meshes from any source pass through
//! [`TetMesh::try_new`], which rejects out-of-range indices, repeated nodes and zero-volume
//! elements (naming the element ids), reorients negatively oriented elements (permuting their
//! mid-edge nodes with them) and drops unused nodes. [`TetMesh::elevate`] turns a linear mesh
//! into a quadratic one with shared mid-edge nodes; [`refine::refine`] splits every element
//! into eight (uniform refinement, for mesh-convergence studies).

pub mod chambered;
pub mod contact;
pub mod faces;
pub mod generate;
pub mod gmsh;
pub mod groups;
pub mod locate;
pub mod mirror;
pub mod quality;
pub mod refine;
pub mod shape;
pub mod vtk;

use crate::error::{Error, Result};
use nalgebra::{Matrix3, Vector3};
use std::path::{Path, PathBuf};

/// Nodes and tetrahedra as read from a file or produced by a generator, before validation.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RawMesh {
    /// Node coordinates, in file units (scaled later).
    pub nodes: Vec<[f64; 3]>,
    /// Tetrahedra (their corners) as 0-based indices into `nodes`. May be invalid: validation
    /// checks them.
    pub tets: Vec<[usize; 4]>,
    /// Mid-edge nodes of each tetrahedron in [`EDGES`] order: empty for a linear mesh, else one
    /// entry per tetrahedron.
    pub edge_nodes: Vec<[usize; 6]>,
    /// Number of cells of other types that were skipped (triangles, lines, ...).
    pub skipped_cells: usize,
}

impl RawMesh {
    /// Where [`TetMesh::try_new`] puts each node: its index in the validated mesh (the used
    /// nodes, those of some tetrahedron, keep their order), or `usize::MAX` for a node no
    /// tetrahedron uses (dropped). Indices out of range are ignored.
    pub fn node_index(&self) -> Vec<usize> {
        kept_nodes(self.nodes.len(), &self.tets, &self.edge_nodes)
    }
}

/// The renumbering that drops the nodes of `0..n` no element uses and keeps the others' order:
/// new index per old one, `usize::MAX` for the dropped.
fn kept_nodes(n: usize, tets: &[[usize; 4]], edge_nodes: &[[usize; 6]]) -> Vec<usize> {
    let mut new_index = vec![usize::MAX; n];
    for &v in tets.iter().flatten().chain(edge_nodes.iter().flatten()) {
        if let Some(slot) = new_index.get_mut(v) {
            *slot = 0;
        }
    }
    let mut next = 0;
    for slot in new_index.iter_mut() {
        if *slot == 0 {
            *slot = next;
            next += 1;
        }
    }
    new_index
}

/// What validation changed, for reporting.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct MeshReport {
    /// Elements whose orientation was flipped (ids in input order).
    pub reoriented: Vec<usize>,
    /// Number of nodes dropped because no tetrahedron used them.
    pub dropped_nodes: usize,
    /// Number of non-tetrahedral cells skipped by the reader.
    pub skipped_cells: usize,
}

/// Polynomial order of a mesh's elements.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Order {
    /// 4-node tetrahedra, linear shape functions (constant strain).
    Linear,
    /// 10-node tetrahedra (corners + mid-edge nodes), quadratic shape functions.
    Quadratic,
}

impl Order {
    /// 1 or 2.
    pub fn degree(self) -> usize {
        match self {
            Order::Linear => 1,
            Order::Quadratic => 2,
        }
    }

    /// From 1 or 2.
    pub fn from_degree(d: usize) -> Option<Order> {
        match d {
            1 => Some(Order::Linear),
            2 => Some(Order::Quadratic),
            _ => None,
        }
    }

    /// Nodes per element: 4 or 10.
    pub fn nodes_per_element(self) -> usize {
        match self {
            Order::Linear => 4,
            Order::Quadratic => 10,
        }
    }
}

/// The six edges of a tetrahedron as corner pairs, in the order of its mid-edge nodes 4..9
/// (VTK's quadratic tetrahedron; Gmsh swaps the last two).
pub const EDGES: [[usize; 2]; 6] = [[0, 1], [1, 2], [2, 0], [0, 3], [1, 3], [2, 3]];

/// A validated tetrahedral mesh, linear or quadratic.
#[derive(Debug, Clone, PartialEq)]
pub struct TetMesh {
    /// Node coordinates (m), shape (n_nodes,).
    pub nodes: Vec<Vector3<f64>>,
    /// Positively oriented tetrahedra (their corners), indices into `nodes`.
    pub tets: Vec<[usize; 4]>,
    /// Mid-edge nodes of each tetrahedron in [`EDGES`] order; empty for a linear mesh.
    pub edge_nodes: Vec<[usize; 6]>,
}

/// Relative volume below which a tetrahedron counts as degenerate: |V_e| < tol * (h_e)^3 with h_e
/// the element's longest edge.
pub const DEGENERATE_VOLUME_TOL: f64 = 1e-10;

impl TetMesh {
    /// Validate `raw` (scaled by `scale`) into a mesh. `file` is only used in error messages.
    ///
    /// Errors: no tetrahedra; node index out of range; a repeated node within an element;
    /// a (near-)zero-volume element; a non-finite coordinate. Negatively oriented elements are
    /// reoriented and listed in the report; unused nodes are dropped.
    pub fn try_new(raw: RawMesh, scale: f64, file: Option<&Path>) -> Result<(TetMesh, MeshReport)> {
        let file: Option<PathBuf> = file.map(Path::to_path_buf);
        if !(scale.is_finite() && scale > 0.0) {
            return Err(Error::mesh(
                file,
                format!("scale must be a positive finite number, got {scale}"),
                vec![],
            ));
        }
        if raw.tets.is_empty() {
            return Err(Error::mesh(
                file,
                format!(
                    "the mesh has no tetrahedra ({} other cells skipped; only 4- and 10-node tetrahedra \
                     are read): export a volume mesh, e.g. `gmsh -3`",
                    raw.skipped_cells
                ),
                vec![],
            ));
        }
        if let Some(i) = raw
            .nodes
            .iter()
            .position(|p| p.iter().any(|c| !c.is_finite()))
        {
            return Err(Error::mesh(
                file,
                format!(
                    "node {i} (0-based) has a non-finite coordinate: {:?}",
                    raw.nodes[i]
                ),
                vec![],
            ));
        }
        let n = raw.nodes.len();
        let quadratic = !raw.edge_nodes.is_empty();
        if quadratic && raw.edge_nodes.len() != raw.tets.len() {
            return Err(Error::mesh(
                file,
                format!(
                    "{} tetrahedra but {} sets of mid-edge nodes: a mesh is either all linear \
                     or all quadratic",
                    raw.tets.len(),
                    raw.edge_nodes.len()
                ),
                vec![],
            ));
        }
        let all_nodes = |e: usize| {
            let mid: &[usize] = if quadratic { &raw.edge_nodes[e] } else { &[] };
            raw.tets[e].iter().chain(mid.iter()).copied()
        };
        let bad_index: Vec<usize> = (0..raw.tets.len())
            .filter(|&e| all_nodes(e).any(|v| v >= n))
            .collect();
        if !bad_index.is_empty() {
            return Err(Error::mesh(
                file,
                format!("node index out of range (the mesh has {n} nodes, 0-based indices)"),
                bad_index,
            ));
        }
        let repeated: Vec<usize> = (0..raw.tets.len())
            .filter(|&e| {
                let t: Vec<usize> = all_nodes(e).collect();
                (0..t.len()).any(|a| (a + 1..t.len()).any(|b| t[a] == t[b]))
            })
            .collect();
        if !repeated.is_empty() {
            return Err(Error::mesh(
                file,
                "element uses the same node twice: remove it or fix its connectivity",
                repeated,
            ));
        }
        let pts: Vec<Vector3<f64>> = raw
            .nodes
            .iter()
            .map(|p| Vector3::new(p[0], p[1], p[2]) * scale)
            .collect();
        let mut tets = raw.tets;
        let mut edge_nodes = raw.edge_nodes;
        let mut degenerate = Vec::new();
        let mut reoriented = Vec::new();
        for (e, t) in tets.iter_mut().enumerate() {
            let v6 = signed_volume6(&pts, t);
            let h = longest_edge(&pts, t);
            if v6.abs() / 6.0 <= DEGENERATE_VOLUME_TOL * h * h * h {
                degenerate.push(e);
            } else if v6 < 0.0 {
                t.swap(2, 3);
                if let Some(m) = edge_nodes.get_mut(e) {
                    // Swapping corners 2 and 3 maps the edges (0,1) (1,2) (2,0) (0,3) (1,3)
                    // (2,3) to (0,1) (1,3) (3,0) (0,2) (1,2) (3,2).
                    *m = [m[0], m[4], m[3], m[2], m[1], m[5]];
                }
                reoriented.push(e);
            }
        }
        if !degenerate.is_empty() {
            return Err(Error::mesh(
                file,
                "element has zero (or near-zero) volume: remesh, or remove the flat elements",
                degenerate,
            ));
        }
        // Drop unused nodes, keeping the order of the rest.
        let new_index = kept_nodes(n, &tets, &edge_nodes);
        let mut nodes = Vec::with_capacity(n);
        for (i, &slot) in new_index.iter().enumerate() {
            if slot != usize::MAX {
                nodes.push(pts[i]);
            }
        }
        let dropped_nodes = n - nodes.len();
        for v in tets
            .iter_mut()
            .flatten()
            .chain(edge_nodes.iter_mut().flatten())
        {
            *v = new_index[*v];
        }
        if !reoriented.is_empty() {
            log::info!(
                "reoriented {} negatively oriented tetrahedra",
                reoriented.len()
            );
        }
        if dropped_nodes > 0 {
            log::info!("dropped {dropped_nodes} nodes not used by any tetrahedron");
        }
        Ok((
            TetMesh {
                nodes,
                tets,
                edge_nodes,
            },
            MeshReport {
                reoriented,
                dropped_nodes,
                skipped_cells: raw.skipped_cells,
            },
        ))
    }

    /// Number of nodes.
    pub fn n_nodes(&self) -> usize {
        self.nodes.len()
    }

    /// Number of tetrahedra.
    pub fn n_tets(&self) -> usize {
        self.tets.len()
    }

    /// Element order: quadratic when the mesh has mid-edge nodes.
    pub fn order(&self) -> Order {
        if self.edge_nodes.is_empty() {
            Order::Linear
        } else {
            Order::Quadratic
        }
    }

    /// Nodes of element `e`: the 4 corners, then (quadratic) the 6 mid-edge nodes in
    /// [`EDGES`] order.
    pub fn element_nodes(&self, e: usize) -> impl Iterator<Item = usize> + '_ {
        let mid: &[usize] = self.edge_nodes.get(e).map_or(&[], |m| m.as_slice());
        self.tets[e].iter().chain(mid).copied()
    }

    /// Nodes that are corners of some element (true) or only mid-edge nodes (false).
    pub fn corner_flags(&self) -> Vec<bool> {
        let mut c = vec![false; self.n_nodes()];
        for &v in self.tets.iter().flatten() {
            c[v] = true;
        }
        c
    }

    /// This mesh with quadratic elements: a linear mesh gains one node at the midpoint of every
    /// edge (shared by the elements around it, numbered after the existing nodes in order of
    /// first use); a quadratic mesh is returned unchanged. `place(x_a, x_b, midpoint)` may move
    /// a new node, given the positions of the edge's end nodes (e.g. onto a curved surface).
    pub fn elevate(
        &self,
        place: impl Fn(&Vector3<f64>, &Vector3<f64>, Vector3<f64>) -> Vector3<f64>,
    ) -> TetMesh {
        if self.order() == Order::Quadratic {
            return self.clone();
        }
        let mut nodes = self.nodes.clone();
        let mut index: std::collections::HashMap<(usize, usize), usize> =
            std::collections::HashMap::with_capacity(self.tets.len() * 2);
        let edge_nodes = self
            .tets
            .iter()
            .map(|t| {
                EDGES.map(|[i, j]| {
                    let (a, b) = (t[i].min(t[j]), t[i].max(t[j]));
                    *index.entry((a, b)).or_insert_with(|| {
                        let mid = (self.nodes[a] + self.nodes[b]) * 0.5;
                        nodes.push(place(&self.nodes[a], &self.nodes[b], mid));
                        nodes.len() - 1
                    })
                })
            })
            .collect();
        TetMesh {
            nodes,
            tets: self.tets.clone(),
            edge_nodes,
        }
    }

    /// This mesh with linear elements: mid-edge nodes are dropped (corners keep their order
    /// and indices when every node is a corner or comes after them, as after [`elevate`]).
    ///
    /// [`elevate`]: Self::elevate
    pub fn linear(&self) -> TetMesh {
        if self.order() == Order::Linear {
            return self.clone();
        }
        let raw = RawMesh {
            nodes: self.nodes.iter().map(|p| [p.x, p.y, p.z]).collect(),
            tets: self.tets.clone(),
            edge_nodes: vec![],
            skipped_cells: 0,
        };
        TetMesh::try_new(raw, 1.0, None)
            .expect("the corners of a valid mesh are a valid mesh")
            .0
    }

    /// Rest volume of element `e` (m³), positive.
    pub fn tet_volume(&self, e: usize) -> f64 {
        signed_volume6(&self.nodes, &self.tets[e]) / 6.0
    }

    /// Total volume (m³).
    pub fn volume(&self) -> f64 {
        (0..self.n_tets()).map(|e| self.tet_volume(e)).sum()
    }

    /// Axis-aligned bounding box `(min, max)` (m).
    pub fn bounding_box(&self) -> (Vector3<f64>, Vector3<f64>) {
        let mut lo = Vector3::repeat(f64::INFINITY);
        let mut hi = Vector3::repeat(f64::NEG_INFINITY);
        for p in &self.nodes {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        (lo, hi)
    }

    /// The edge matrix `[x1-x0, x2-x0, x3-x0]` of element `e` at rest.
    pub fn edge_matrix(&self, e: usize) -> Matrix3<f64> {
        edge_matrix(&self.nodes, &self.tets[e])
    }
}

/// `[x1-x0, x2-x0, x3-x0]` for the element `t` over `pts`.
pub fn edge_matrix(pts: &[Vector3<f64>], t: &[usize; 4]) -> Matrix3<f64> {
    let x0 = pts[t[0]];
    Matrix3::from_columns(&[pts[t[1]] - x0, pts[t[2]] - x0, pts[t[3]] - x0])
}

/// Six times the signed volume of element `t`.
pub fn signed_volume6(pts: &[Vector3<f64>], t: &[usize; 4]) -> f64 {
    edge_matrix(pts, t).determinant()
}

/// The longest edge of element `t` (m).
pub(crate) fn longest_edge(pts: &[Vector3<f64>], t: &[usize; 4]) -> f64 {
    let mut h: f64 = 0.0;
    for a in 0..4 {
        for b in a + 1..4 {
            h = h.max((pts[t[a]] - pts[t[b]]).norm());
        }
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_tet() -> RawMesh {
        RawMesh {
            nodes: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, 0.0, 1.0],
            ],
            tets: vec![[0, 1, 2, 3]],
            edge_nodes: vec![],
            skipped_cells: 0,
        }
    }

    #[test]
    fn elevation_shares_mid_edge_nodes_and_survives_reorientation() {
        let raw = RawMesh {
            nodes: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, 0.0, 1.0],
                [1.0, 1.0, 1.0],
            ],
            tets: vec![[0, 1, 2, 3], [1, 2, 3, 4]],
            ..Default::default()
        };
        let (m, _) = TetMesh::try_new(raw, 1.0, None).unwrap();
        let q = m.elevate(|_, _, p| p);
        assert_eq!(q.order(), Order::Quadratic);
        // 9 distinct edges (the shared face has 3).
        assert_eq!(q.n_nodes(), 5 + 9);
        for (e, t) in q.tets.iter().enumerate() {
            for (k, [i, j]) in EDGES.iter().enumerate() {
                let mid = (q.nodes[t[*i]] + q.nodes[t[*j]]) * 0.5;
                assert!((q.nodes[q.edge_nodes[e][k]] - mid).norm() < 1e-15);
            }
        }
        // A quadratic element given with negative orientation is flipped with its edges.
        let mut raw = RawMesh {
            nodes: q.nodes.iter().map(|p| [p.x, p.y, p.z]).collect(),
            tets: q.tets.clone(),
            edge_nodes: q.edge_nodes.clone(),
            skipped_cells: 0,
        };
        raw.tets[0].swap(2, 3);
        let m = raw.edge_nodes[0];
        raw.edge_nodes[0] = [m[0], m[4], m[3], m[2], m[1], m[5]];
        let (r, rep) = TetMesh::try_new(raw, 1.0, None).unwrap();
        assert_eq!(rep.reoriented, vec![0]);
        assert_eq!(r.tets[0], q.tets[0]);
        assert_eq!(r.edge_nodes[0], q.edge_nodes[0]);
        assert_eq!(r.linear(), m_linear(&q));
    }

    fn m_linear(q: &TetMesh) -> TetMesh {
        TetMesh {
            nodes: q.nodes[..5].to_vec(),
            tets: q.tets.clone(),
            edge_nodes: vec![],
        }
    }

    #[test]
    fn accepts_and_scales() {
        let (m, r) = TetMesh::try_new(unit_tet(), 0.001, None).unwrap();
        assert!((m.volume() - 1e-9 / 6.0).abs() < 1e-20);
        assert!(r.reoriented.is_empty());
    }

    #[test]
    fn reorients_negative_elements() {
        let mut raw = unit_tet();
        raw.tets[0] = [0, 2, 1, 3];
        let (m, r) = TetMesh::try_new(raw, 1.0, None).unwrap();
        assert_eq!(r.reoriented, vec![0]);
        assert!(m.tet_volume(0) > 0.0);
    }

    #[test]
    fn drops_unused_nodes() {
        let mut raw = unit_tet();
        raw.nodes.insert(0, [5.0, 5.0, 5.0]);
        raw.tets[0] = [1, 2, 3, 4];
        let (m, r) = TetMesh::try_new(raw, 1.0, None).unwrap();
        assert_eq!(r.dropped_nodes, 1);
        assert_eq!(m.n_nodes(), 4);
        assert_eq!(m.tets[0], [0, 1, 2, 3]);
    }

    #[test]
    fn rejects_bad_elements_naming_ids() {
        let mut raw = unit_tet();
        raw.tets.push([0, 1, 2, 9]);
        let e = TetMesh::try_new(raw, 1.0, None).unwrap_err().to_string();
        assert!(
            e.contains("out of range") && e.contains("element ids: 1"),
            "{e}"
        );

        let mut raw = unit_tet();
        raw.tets.push([0, 1, 1, 3]);
        let e = TetMesh::try_new(raw, 1.0, None).unwrap_err().to_string();
        assert!(
            e.contains("same node twice") && e.contains("element ids: 1"),
            "{e}"
        );

        let mut raw = unit_tet();
        raw.nodes.push([0.5, 0.5, 0.0]);
        raw.tets.push([0, 1, 2, 4]);
        let e = TetMesh::try_new(raw, 1.0, None).unwrap_err().to_string();
        assert!(e.contains("zero") && e.contains("element ids: 1"), "{e}");

        let raw = RawMesh {
            nodes: vec![[0.0; 3]],
            skipped_cells: 3,
            ..Default::default()
        };
        let e = TetMesh::try_new(raw, 1.0, None).unwrap_err().to_string();
        assert!(e.contains("no tetrahedra"), "{e}");
    }
}
