//! A whole mesh from half of one: reflect a mesh that lies on one side of a coordinate plane
//! through the origin and join the two halves on that plane.
//!
//! A mirror-symmetric robot meshed by an unstructured mesher is not mirror-symmetric node for
//! node, so softreach's symmetry detection ([`crate::fem::symmetry`]) would not find its
//! mirror plane and a boundary sweep could not copy mirrored rays. Meshing one half and
//! reflecting it makes the mesh exactly symmetric. `[mesh] mirror = "y"` does this to a mesh
//! file, before validation, refinement and elevation.
//!
//! The half must touch the plane: its nodes within `1e-9` of the bounding-box diagonal of
//! the plane are the joint, snapped onto the plane and shared by both halves (so the mesh
//! on the plane must be the half's own boundary faces there, as a mesher writes them). A
//! node on the other side of the plane is refused, as is a half with no node on it.
//! Reflected tetrahedra are reoriented (corners 2 and 3 swapped, with their mid-edge nodes),
//! so the mirror images have positive volume like their originals. A Gmsh file's physical
//! groups are mirrored with the mesh: every tetrahedron's copy keeps its tags, and every
//! group triangle off the plane gets a mirrored copy.

use super::RawMesh;
use super::groups::PhysicalGroups;
use crate::error::{Error, Result};
use std::path::Path;

/// Relative distance (to the bounding-box diagonal) within which a node lies on the plane.
pub const PLANE_TOL: f64 = 1e-9;

/// A coordinate plane through the origin, by the axis normal to it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MirrorPlane {
    /// The plane x = 0.
    X,
    /// The plane y = 0.
    Y,
    /// The plane z = 0.
    Z,
}

impl MirrorPlane {
    /// From `"x"`, `"y"` or `"z"`.
    pub fn parse(s: &str) -> Option<MirrorPlane> {
        match s {
            "x" => Some(MirrorPlane::X),
            "y" => Some(MirrorPlane::Y),
            "z" => Some(MirrorPlane::Z),
            _ => None,
        }
    }

    /// The coordinate normal to the plane: 0, 1 or 2.
    pub fn axis(self) -> usize {
        match self {
            MirrorPlane::X => 0,
            MirrorPlane::Y => 1,
            MirrorPlane::Z => 2,
        }
    }

    /// `"x"`, `"y"` or `"z"`.
    pub fn name(self) -> &'static str {
        ["x", "y", "z"][self.axis()]
    }
}

/// How the two halves were joined, for reporting.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MirrorReport {
    /// Nodes on the plane, shared by both halves.
    pub shared_nodes: usize,
    /// Nodes of the half (each has a mirror image unless it is shared).
    pub half_nodes: usize,
}

/// The whole mesh of which `raw` is the half on one side of `plane`, with `groups` mirrored
/// along. The result's first nodes and tetrahedra are `raw`'s, in order (the plane's nodes
/// snapped onto it); the mirror images follow, tetrahedron `i`'s image at `n_tets + i`.
/// `file` is only used in error messages.
///
/// Errors: nodes on both sides of the plane (naming the farthest one on the minority side),
/// or no node on the plane.
pub fn mirror_half(
    raw: &RawMesh,
    groups: Option<&PhysicalGroups>,
    plane: MirrorPlane,
    file: Option<&Path>,
) -> Result<(RawMesh, Option<PhysicalGroups>, MirrorReport)> {
    let a = plane.axis();
    let err = |msg: String| Error::mesh(file.map(Path::to_path_buf), msg, vec![]);
    // Only the nodes some element uses count: a file may carry stray points.
    let used: Vec<bool> = raw.node_index().iter().map(|&i| i != usize::MAX).collect();
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for (p, _) in raw.nodes.iter().zip(&used).filter(|(_, u)| **u) {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let diag = (0..3).map(|k| (hi[k] - lo[k]).powi(2)).sum::<f64>().sqrt();
    if !diag.is_finite() {
        return Err(err(format!(
            "[mesh] mirror = \"{}\": the mesh has no nodes to mirror",
            plane.name()
        )));
    }
    let tol = PLANE_TOL * diag;
    let below: Vec<usize> = (0..raw.nodes.len())
        .filter(|&i| used[i] && raw.nodes[i][a] < -tol)
        .collect();
    let above = (0..raw.nodes.len())
        .filter(|&i| used[i] && raw.nodes[i][a] > tol)
        .count();
    if !below.is_empty() && above > 0 {
        // Name the node farthest on the side with fewer nodes.
        let (side, far, count) = if below.len() <= above {
            let i = *below
                .iter()
                .min_by(|&&i, &&j| raw.nodes[i][a].total_cmp(&raw.nodes[j][a]))
                .expect("non-empty");
            ("negative", i, below.len())
        } else {
            let i = (0..raw.nodes.len())
                .filter(|&i| used[i])
                .max_by(|&i, &j| raw.nodes[i][a].total_cmp(&raw.nodes[j][a]))
                .expect("non-empty");
            ("positive", i, above)
        };
        return Err(err(format!(
            "[mesh] mirror = \"{n}\": the mesh must lie on one side of the plane {n} = 0, but \
             it has {below} nodes with {n} < 0 and {above} with {n} > 0 (the {count} on the \
             {side} side include node {far} (0-based) at {n} = {v:e}); mesh only the half to \
             mirror",
            n = plane.name(),
            below = below.len(),
            v = raw.nodes[far][a],
        )));
    }
    let on_plane: Vec<bool> = raw
        .nodes
        .iter()
        .zip(&used)
        .map(|(p, &u)| u && p[a].abs() <= tol)
        .collect();
    let shared = on_plane.iter().filter(|&&b| b).count();
    if shared == 0 {
        return Err(err(format!(
            "[mesh] mirror = \"{n}\": no node lies on the plane {n} = 0 (within {tol:e} in the \
             file's units), so the half and its mirror image would not be joined; the half \
             must have a face on the plane",
            n = plane.name()
        )));
    }
    let n = raw.nodes.len();
    let mut nodes = raw.nodes.clone();
    let mut image = vec![0usize; n];
    for i in 0..n {
        if on_plane[i] {
            nodes[i][a] = 0.0;
            image[i] = i;
        } else {
            let mut p = raw.nodes[i];
            p[a] = -p[a];
            image[i] = nodes.len();
            nodes.push(p);
        }
    }
    let m = |v: usize| image.get(v).copied().unwrap_or(v);
    let mut tets = raw.tets.clone();
    let mut edge_nodes = raw.edge_nodes.clone();
    for t in &raw.tets {
        // The reflection reverses orientation: swap corners 2 and 3.
        tets.push([m(t[0]), m(t[1]), m(t[3]), m(t[2])]);
    }
    for e in &raw.edge_nodes {
        // Swapping corners 2 and 3 takes the edges (0,1) (1,2) (2,0) (0,3) (1,3) (2,3) to
        // (0,1) (1,3) (3,0) (0,2) (1,2) (3,2).
        edge_nodes.push([m(e[0]), m(e[4]), m(e[3]), m(e[2]), m(e[1]), m(e[5])]);
    }
    let mirrored = RawMesh {
        nodes,
        tets,
        edge_nodes,
        skipped_cells: raw.skipped_cells * 2,
    };
    let groups = groups.map(|g| {
        let mut g = g.clone();
        let tags = g.tet_tags.clone();
        g.tet_tags.extend(tags);
        let images: Vec<_> = g
            .triangles
            .iter()
            .filter(|t| {
                !t.nodes
                    .iter()
                    .all(|&v| on_plane.get(v).copied().unwrap_or(false))
            })
            .map(|t| {
                let mut t = t.clone();
                let v = &t.nodes;
                // Reverse the triangle as the tetrahedra: corners 0 2 1, then the nodes on
                // edges (0,2) (2,1) (1,0), which were edges 2, 1 and 0.
                t.nodes = if v.len() == 6 {
                    vec![m(v[0]), m(v[2]), m(v[1]), m(v[5]), m(v[4]), m(v[3])]
                } else {
                    v.iter().rev().map(|&x| m(x)).collect()
                };
                t
            })
            .collect();
        g.triangles.extend(images);
        g
    });
    Ok((
        mirrored,
        groups,
        MirrorReport {
            shared_nodes: shared,
            half_nodes: used.iter().filter(|&&u| u).count(),
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::TetMesh;

    /// A unit cube [0, 1]^3 split into 6 positively oriented tetrahedra.
    fn cube() -> RawMesh {
        let mut nodes = Vec::new();
        for k in 0..2 {
            for j in 0..2 {
                for i in 0..2 {
                    nodes.push([i as f64, j as f64, k as f64]);
                }
            }
        }
        let tets = vec![
            [0, 1, 3, 7],
            [0, 1, 5, 7],
            [0, 2, 3, 7],
            [0, 2, 6, 7],
            [0, 4, 5, 7],
            [0, 4, 6, 7],
        ];
        let raw = RawMesh {
            nodes,
            tets,
            edge_nodes: vec![],
            skipped_cells: 0,
        };
        raw_of(&TetMesh::try_new(raw, 1.0, None).unwrap().0)
    }

    fn raw_of(mesh: &TetMesh) -> RawMesh {
        RawMesh {
            nodes: mesh.nodes.iter().map(|p| [p.x, p.y, p.z]).collect(),
            tets: mesh.tets.clone(),
            edge_nodes: mesh.edge_nodes.clone(),
            skipped_cells: 0,
        }
    }

    #[test]
    fn mirrored_cube_is_a_box_twice_as_large() {
        let (raw, _, report) = mirror_half(&cube(), None, MirrorPlane::X, None).unwrap();
        assert_eq!(report.shared_nodes, 4);
        assert_eq!(raw.nodes.len(), 12);
        assert_eq!(raw.tets.len(), 12);
        let (mesh, rep) = TetMesh::try_new(raw, 1.0, None).unwrap();
        // The images come out positively oriented: nothing to reorient.
        assert!(rep.reoriented.is_empty(), "{:?}", rep.reoriented);
        let half = TetMesh::try_new(cube(), 1.0, None).unwrap().0;
        assert!((mesh.volume() - 2.0 * half.volume()).abs() < 1e-14);
        let (lo, hi) = mesh.bounding_box();
        assert_eq!((lo.x, hi.x), (-1.0, 1.0));
    }

    #[test]
    fn quadratic_images_keep_their_edge_nodes_on_their_edges() {
        let half = TetMesh::try_new(cube(), 1.0, None)
            .unwrap()
            .0
            .elevate(|_, _, mid| mid);
        let (raw, _, _) = mirror_half(&raw_of(&half), None, MirrorPlane::X, None).unwrap();
        let (mesh, rep) = TetMesh::try_new(raw, 1.0, None).unwrap();
        assert!(rep.reoriented.is_empty());
        for (t, e) in mesh.tets.iter().zip(&mesh.edge_nodes) {
            for (k, [i, j]) in crate::mesh::EDGES.iter().enumerate() {
                let mid = (mesh.nodes[t[*i]] + mesh.nodes[t[*j]]) / 2.0;
                assert!((mesh.nodes[e[k]] - mid).norm() < 1e-15);
            }
        }
    }

    #[test]
    fn nodes_near_the_plane_are_snapped_and_shared() {
        let mut half = cube();
        half.nodes[0][0] = 1e-12;
        half.nodes[2][0] = -1e-12;
        let (raw, _, report) = mirror_half(&half, None, MirrorPlane::X, None).unwrap();
        assert_eq!(report.shared_nodes, 4);
        assert_eq!(raw.nodes[0][0], 0.0);
        assert_eq!(raw.nodes[2][0], 0.0);
    }

    #[test]
    fn a_mesh_across_the_plane_is_refused_naming_a_node() {
        let mut half = cube();
        for p in &mut half.nodes {
            p[0] -= 0.25;
        }
        let e = mirror_half(&half, None, MirrorPlane::X, Some(Path::new("half.msh")))
            .unwrap_err()
            .to_string();
        assert!(e.contains("half.msh"), "{e}");
        assert!(e.contains("one side of the plane x = 0"), "{e}");
        assert!(e.contains("4 nodes with x < 0 and 4 with x > 0"), "{e}");
        assert!(e.contains("node 0"), "{e}");
    }

    #[test]
    fn a_half_off_the_plane_is_refused() {
        let mut half = cube();
        for p in &mut half.nodes {
            p[1] += 0.5;
        }
        let e = mirror_half(&half, None, MirrorPlane::Y, None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("no node lies on the plane y = 0"), "{e}");
    }

    #[test]
    fn a_half_on_the_negative_side_works_too() {
        let mut half = cube();
        for p in &mut half.nodes {
            p[2] = -p[2];
        }
        let (raw, _, report) = mirror_half(&half, None, MirrorPlane::Z, None).unwrap();
        assert_eq!(report.shared_nodes, 4);
        let (mesh, _) = TetMesh::try_new(raw, 1.0, None).unwrap();
        assert!((mesh.volume() - 2.0).abs() < 1e-14);
    }
}
