//! Linear tetrahedral meshes: the container, built-in generators, file readers and validation.
//!
//! A [`TetMesh`] holds node coordinates (m) and 4-node tetrahedra with positive orientation
//! (`det[x1-x0, x2-x0, x3-x0] > 0`). Meshes from any source pass through [`TetMesh::try_new`],
//! which rejects out-of-range indices, repeated nodes and zero-volume elements (naming the
//! element ids), reorients negatively oriented elements and drops unused nodes.

pub mod generate;
pub mod gmsh;
pub mod locate;
pub mod quality;
pub mod vtk;

use crate::error::{Error, Result};
use nalgebra::{Matrix3, Vector3};
use std::path::{Path, PathBuf};

/// Nodes and tetrahedra as read from a file or produced by a generator, before validation.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RawMesh {
    /// Node coordinates, in file units (scaled later).
    pub nodes: Vec<[f64; 3]>,
    /// Tetrahedra as 0-based indices into `nodes`. May be invalid: validation checks them.
    pub tets: Vec<[usize; 4]>,
    /// Number of cells of other types that were skipped (triangles, lines, ...).
    pub skipped_cells: usize,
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

/// A validated linear tetrahedral mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct TetMesh {
    /// Node coordinates (m), shape (n_nodes,).
    pub nodes: Vec<Vector3<f64>>,
    /// Positively oriented tetrahedra, indices into `nodes`.
    pub tets: Vec<[usize; 4]>,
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
                    "the mesh has no tetrahedra ({} other cells skipped; only 4-node tetrahedra \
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
        let bad_index: Vec<usize> = (0..raw.tets.len())
            .filter(|&e| raw.tets[e].iter().any(|&v| v >= n))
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
                let t = raw.tets[e];
                (0..4).any(|a| (a + 1..4).any(|b| t[a] == t[b]))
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
        let mut degenerate = Vec::new();
        let mut reoriented = Vec::new();
        for (e, t) in tets.iter_mut().enumerate() {
            let v6 = signed_volume6(&pts, t);
            let h = longest_edge(&pts, t);
            if v6.abs() / 6.0 <= DEGENERATE_VOLUME_TOL * h * h * h {
                degenerate.push(e);
            } else if v6 < 0.0 {
                t.swap(2, 3);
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
        let mut new_index = vec![usize::MAX; n];
        for t in &tets {
            for &v in t {
                new_index[v] = 0;
            }
        }
        let mut nodes = Vec::with_capacity(n);
        for (i, slot) in new_index.iter_mut().enumerate() {
            if *slot == 0 {
                *slot = nodes.len();
                nodes.push(pts[i]);
            }
        }
        let dropped_nodes = n - nodes.len();
        for t in &mut tets {
            for v in t.iter_mut() {
                *v = new_index[*v];
            }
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
            TetMesh { nodes, tets },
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

fn longest_edge(pts: &[Vector3<f64>], t: &[usize; 4]) -> f64 {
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
            skipped_cells: 0,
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
            tets: vec![],
            skipped_cells: 3,
        };
        let e = TetMesh::try_new(raw, 1.0, None).unwrap_err().to_string();
        assert!(e.contains("no tetrahedra"), "{e}");
    }
}
