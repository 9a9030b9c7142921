//! Uniform refinement of tetrahedral meshes: every tetrahedron split into eight by its edge
//! midpoints ("red" refinement, Bey 1995; Zhang 1995).
//!
//! One level of refinement gives every edge of the mesh one new node, shared by all the
//! tetrahedra around the edge, and replaces each tetrahedron by
//! - the four corner tetrahedra, each a copy of the parent scaled by 1/2 about one of its
//!   corners, and
//! - the four tetrahedra of the inner octahedron, split along its shortest diagonal (of the
//!   three joining midpoints of opposite edges). Zhang showed that this choice keeps the shapes
//!   of the descendants of any tetrahedron bounded away from degeneracy under repeated
//!   refinement; a fixed choice of diagonal does not.
//!
//! Children are positively oriented, listed parent by parent (the eight children of element
//! `e` are elements `8 e .. 8 e + 8`), and the element order is kept: a linear mesh refines to a
//! linear mesh, a quadratic one to a quadratic one. Fixed boxes, tendon guide points, loads and
//! the effector are given in coordinates, so they mean the same on the refined mesh.
//!
//! Geometry. For a linear mesh the new nodes are the edge midpoints (or wherever a `place`
//! callback moves them, e.g. onto the true surface a generator approximates); the refined mesh
//! covers exactly the same polyhedron. For a quadratic mesh the refinement is isoparametric:
//! the corners of the children are the parent's corners and its mid-edge nodes (whatever their
//! position: a curved edge stays curved), and the children's mid-edge nodes are the parent's
//! quadratic map evaluated at the midpoints of the child edges in the reference element. Each
//! child is then the image of one eighth of the reference element under the parent's map,
//! written exactly with ten nodes (a quadratic map composed with an affine one is quadratic),
//! so the refined quadratic mesh describes exactly the same body as the coarse one, curved
//! faces included; on straight-sided quadratic elements the result equals refining the corners
//! and elevating, up to round-off. The nodes on a face shared by two elements are computed from
//! the first element only; the two quadratic maps agree on the face (they are fixed by its six
//! nodes).

use super::{DEGENERATE_VOLUME_TOL, EDGES, Order, TetMesh, longest_edge, signed_volume6};
use crate::error::{Error, Result};
use nalgebra::Vector3;
use std::collections::HashMap;

/// Local points of a refined tetrahedron: the corners 0..4, then the edge midpoints 4..10 in
/// [`EDGES`] order (so local point `4 + k` is the midpoint of `EDGES[k]`).
const LOCAL_POINTS: usize = 10;

/// The three diagonals of the inner octahedron as pairs of local points, each joining the
/// midpoints of two opposite edges: (0,1)–(2,3), (2,0)–(1,3), (0,3)–(1,2).
const DIAGONALS: [[usize; 2]; 3] = [[4, 9], [6, 8], [7, 5]];

/// Largest number of levels [`refine_levels`] accepts (each level multiplies the elements by 8).
pub const MAX_LEVELS: usize = 3;

/// Barycentric coordinates of local point `k` in the parent.
fn local_barycentric(k: usize) -> [f64; 4] {
    let mut b = [0.0; 4];
    if k < 4 {
        b[k] = 1.0;
    } else {
        let [i, j] = EDGES[k - 4];
        b[i] = 0.5;
        b[j] = 0.5;
    }
    b
}

/// The parent corners a local point lies on (one for a corner, the edge's two for a midpoint).
fn local_corners(k: usize) -> Vec<usize> {
    if k < 4 {
        vec![k]
    } else {
        EDGES[k - 4].to_vec()
    }
}

/// The eight children, as local points, when the octahedron is split along `DIAGONALS[d]`;
/// each positively oriented when the parent is.
fn child_table(d: usize) -> [[usize; 4]; 8] {
    // The reference tetrahedron, positively oriented.
    let reference = [
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(0.0, 1.0, 0.0),
        Vector3::new(0.0, 0.0, 1.0),
    ];
    let pts: Vec<Vector3<f64>> = (0..LOCAL_POINTS)
        .map(|k| {
            let b = local_barycentric(k);
            (0..4).map(|i| reference[i] * b[i]).sum()
        })
        .collect();
    let [a, b] = DIAGONALS[d];
    // The four octahedron vertices off the diagonal, in cyclic order: consecutive ones are the
    // midpoints of edges with a common corner.
    let rest: Vec<usize> = (4..LOCAL_POINTS).filter(|&k| k != a && k != b).collect();
    let mut ring = vec![rest[0]];
    while ring.len() < 4 {
        let last = *ring.last().expect("non-empty");
        let next = rest
            .iter()
            .copied()
            .find(|&k| {
                !ring.contains(&k)
                    && local_corners(k)
                        .iter()
                        .any(|c| local_corners(last).contains(c))
            })
            .expect("the octahedron's equator is a 4-cycle");
        ring.push(next);
    }
    let mut children = [
        [0, 4, 6, 7],
        [4, 1, 5, 8],
        [6, 5, 2, 9],
        [7, 8, 9, 3],
        [a, b, ring[0], ring[1]],
        [a, b, ring[1], ring[2]],
        [a, b, ring[2], ring[3]],
        [a, b, ring[3], ring[0]],
    ];
    for c in &mut children {
        if signed_volume6(&pts, c) < 0.0 {
            c.swap(2, 3);
        }
        debug_assert!(signed_volume6(&pts, c) > 0.0);
    }
    children
}

/// A key that orders the diagonals of an octahedron: the squared length, then the absolute
/// coordinates of its end points (sorted). Mirroring the mesh about a coordinate plane through
/// the origin leaves every key unchanged, so a mesh that is its own mirror image refines to a
/// mesh that is its own mirror image, even where diagonals tie in length.
fn diagonal_key(p: &Vector3<f64>, q: &Vector3<f64>) -> [f64; 7] {
    let abs = |v: &Vector3<f64>| [v.x.abs(), v.y.abs(), v.z.abs()];
    let (mut lo, mut hi) = (abs(p), abs(q));
    if hi
        .iter()
        .zip(&lo)
        .map(|(h, l)| h.total_cmp(l))
        .find(|o| o.is_ne())
        == Some(std::cmp::Ordering::Less)
    {
        std::mem::swap(&mut lo, &mut hi);
    }
    [
        (p - q).norm_squared(),
        lo[0],
        lo[1],
        lo[2],
        hi[0],
        hi[1],
        hi[2],
    ]
}

/// Index into [`DIAGONALS`] of the shortest diagonal, given the ten local points' positions.
fn shortest_diagonal(x: &[Vector3<f64>; LOCAL_POINTS]) -> usize {
    let keys = DIAGONALS.map(|[a, b]| diagonal_key(&x[a], &x[b]));
    let cmp = |a: &[f64; 7], b: &[f64; 7]| {
        a.iter()
            .zip(b)
            .map(|(u, v)| u.total_cmp(v))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
    };
    (0..3)
        .min_by(|&i, &j| cmp(&keys[i], &keys[j]).then(i.cmp(&j)))
        .expect("three diagonals")
}

/// The parent's quadratic map at barycentric coordinates `b`, from its ten nodes `x` (corners,
/// then mid-edge nodes in [`EDGES`] order).
fn quadratic_map(x: &[Vector3<f64>; LOCAL_POINTS], b: &[f64; 4]) -> Vector3<f64> {
    let mut p = Vector3::zeros();
    for i in 0..4 {
        p += x[i] * (b[i] * (2.0 * b[i] - 1.0));
    }
    for (k, [i, j]) in EDGES.iter().enumerate() {
        p += x[4 + k] * (4.0 * b[*i] * b[*j]);
    }
    p
}

/// One level of uniform refinement with the new nodes at the edge midpoints (linear mesh) or
/// isoparametric (quadratic mesh): see the [module documentation](self). Eight times the
/// elements; a linear mesh with `V` nodes and `E` edges gets `V + E` nodes.
///
/// Never fails on a linear mesh or a straight-sided quadratic one. Errors (naming the parent
/// elements) when a child of a curved quadratic element would have corners of zero or negative
/// volume, i.e. the element is too strongly curved for its mid-edge nodes to become corners.
pub fn refine(mesh: &TetMesh) -> Result<TetMesh> {
    refine_with(mesh, |_, _, mid| mid)
}

/// One level of uniform refinement; on a linear mesh the new node of the edge `x_a`–`x_b` goes
/// to `place(x_a, x_b, midpoint)` (the same callback as [`TetMesh::elevate`]'s, e.g. onto a
/// curved surface the mesh approximates). On a quadratic mesh `place` is not used: its nodes
/// already carry the geometry (see the [module documentation](self)).
///
/// Errors, naming the parent elements, when a child would have zero or negative volume: a
/// `place` that moves nodes too far, or a strongly curved quadratic element.
pub fn refine_with(
    mesh: &TetMesh,
    place: impl Fn(&Vector3<f64>, &Vector3<f64>, Vector3<f64>) -> Vector3<f64>,
) -> Result<TetMesh> {
    let tables = [child_table(0), child_table(1), child_table(2)];
    let quadratic = mesh.order() == Order::Quadratic;
    let mut nodes = mesh.nodes.clone();
    let n_tets = mesh.n_tets();
    let mut tets = Vec::with_capacity(8 * n_tets);
    let mut edge_nodes = Vec::with_capacity(if quadratic { 8 * n_tets } else { 0 });
    // New node of each edge, keyed by its end nodes (smaller index first): the mesh's edges
    // (linear input) or the children's edges (quadratic input).
    let mut index: HashMap<(usize, usize), usize> = HashMap::with_capacity(2 * 8 * n_tets);
    let mut inverted = Vec::new();
    for (e, t) in mesh.tets.iter().enumerate() {
        // Global node of each local point.
        let mut g = [0usize; LOCAL_POINTS];
        g[..4].copy_from_slice(t);
        if quadratic {
            g[4..].copy_from_slice(&mesh.edge_nodes[e]);
        } else {
            for (k, [i, j]) in EDGES.iter().enumerate() {
                let (a, b) = (t[*i].min(t[*j]), t[*i].max(t[*j]));
                g[4 + k] = *index.entry((a, b)).or_insert_with(|| {
                    let mid = (mesh.nodes[a] + mesh.nodes[b]) * 0.5;
                    nodes.push(place(&mesh.nodes[a], &mesh.nodes[b], mid));
                    nodes.len() - 1
                });
            }
        }
        let x: [Vector3<f64>; LOCAL_POINTS] = g.map(|v| nodes[v]);
        let children = &tables[shortest_diagonal(&x)];
        let mut bad = false;
        for c in children {
            let child = c.map(|k| g[k]);
            let v6 = signed_volume6(&nodes, &child);
            let h = longest_edge(&nodes, &child);
            if v6 / 6.0 <= DEGENERATE_VOLUME_TOL * h * h * h {
                bad = true;
            }
            if quadratic {
                let mid = EDGES.map(|[i, j]| {
                    let (p, q) = (c[i], c[j]);
                    let key = (g[p].min(g[q]), g[p].max(g[q]));
                    *index.entry(key).or_insert_with(|| {
                        let (bp, bq) = (local_barycentric(p), local_barycentric(q));
                        let b = [0, 1, 2, 3].map(|i| 0.5 * (bp[i] + bq[i]));
                        nodes.push(quadratic_map(&x, &b));
                        nodes.len() - 1
                    })
                });
                edge_nodes.push(mid);
            }
            tets.push(child);
        }
        if bad {
            inverted.push(e);
        }
    }
    if !inverted.is_empty() {
        return Err(Error::mesh(
            None,
            format!(
                "{} element(s) would have children of zero or negative volume (a strongly \
                 curved quadratic element, or new nodes moved too far): refine the mesh in the \
                 mesher instead",
                inverted.len()
            ),
            inverted,
        ));
    }
    Ok(TetMesh {
        nodes,
        tets,
        edge_nodes,
    })
}

/// `levels` levels of [`refine_with`] (0 returns a copy): `8^levels` times the elements.
/// Errors as [`refine_with`], or when `levels` exceeds [`MAX_LEVELS`].
pub fn refine_levels(
    mesh: &TetMesh,
    levels: usize,
    place: impl Fn(&Vector3<f64>, &Vector3<f64>, Vector3<f64>) -> Vector3<f64>,
) -> Result<TetMesh> {
    if levels > MAX_LEVELS {
        return Err(Error::InvalidArgument(format!(
            "refinement levels must be 0..={MAX_LEVELS} (each multiplies the elements by 8), got \
             {levels}"
        )));
    }
    let mut m = mesh.clone();
    for _ in 0..levels {
        m = refine_with(&m, &place)?;
    }
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::RawMesh;
    use crate::mesh::quality::radius_ratio;

    fn mesh(nodes: &[[f64; 3]], tets: &[[usize; 4]]) -> TetMesh {
        let raw = RawMesh {
            nodes: nodes.to_vec(),
            tets: tets.to_vec(),
            ..Default::default()
        };
        TetMesh::try_new(raw, 1.0, None).unwrap().0
    }

    fn two_tets() -> TetMesh {
        mesh(
            &[
                [0.0, 0.0, 0.0],
                [1.0, 0.1, 0.0],
                [0.2, 0.9, 0.1],
                [0.1, 0.2, 1.1],
                [1.0, 1.0, 1.0],
            ],
            &[[0, 1, 2, 3], [1, 2, 3, 4]],
        )
    }

    #[test]
    fn child_tables_cover_the_reference_element_positively() {
        for (d, [a, b]) in DIAGONALS.iter().copied().enumerate() {
            let t = child_table(d);
            let reference = TetMesh {
                nodes: (0..LOCAL_POINTS)
                    .map(|k| {
                        let b = local_barycentric(k);
                        Vector3::new(b[1], b[2], b[3])
                    })
                    .collect(),
                tets: t.to_vec(),
                edge_nodes: vec![],
            };
            for e in 0..8 {
                assert!((reference.tet_volume(e) - 1.0 / 48.0).abs() < 1e-15);
            }
            // The diagonal is an edge of exactly the four inner children.
            let n = t
                .iter()
                .filter(|c| c.contains(&a) && c.contains(&b))
                .count();
            assert_eq!(n, 4);
        }
    }

    #[test]
    fn one_level_shares_midpoints_and_preserves_volume() {
        let m = two_tets();
        let r = refine(&m).unwrap();
        // 5 nodes + 9 edges.
        assert_eq!(r.n_nodes(), 14);
        assert_eq!(r.n_tets(), 16);
        assert_eq!(r.nodes[..5], m.nodes[..]);
        for e in 0..2 {
            let parent = m.tet_volume(e);
            let sum: f64 = (8 * e..8 * e + 8).map(|c| r.tet_volume(c)).sum();
            assert!((sum - parent).abs() <= 1e-14 * parent, "{sum} {parent}");
            for c in 8 * e..8 * e + 8 {
                assert!(r.tet_volume(c) > 0.0);
            }
        }
    }

    #[test]
    fn the_shortest_diagonal_is_used() {
        // A tetrahedron stretched along x: the diagonal (0,3)–(1,2) is the shortest.
        let m = mesh(
            &[
                [0.0, 0.0, 0.0],
                [4.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [4.0, 0.5, 1.0],
            ],
            &[[0, 1, 2, 3]],
        );
        let r = refine(&m).unwrap();
        let x: [Vector3<f64>; LOCAL_POINTS] = std::array::from_fn(|k| {
            let b = local_barycentric(k);
            (0..4).map(|i| m.nodes[i] * b[i]).sum()
        });
        let lengths = DIAGONALS.map(|[a, b]| (x[a] - x[b]).norm());
        let d = shortest_diagonal(&x);
        assert!(lengths.iter().all(|&l| l >= lengths[d]));
        let (pa, pb) = (x[DIAGONALS[d][0]], x[DIAGONALS[d][1]]);
        let has_diagonal = |t: &[usize; 4]| {
            t.iter().any(|&v| (r.nodes[v] - pa).norm() < 1e-12)
                && t.iter().any(|&v| (r.nodes[v] - pb).norm() < 1e-12)
        };
        assert_eq!(r.tets.iter().filter(|t| has_diagonal(t)).count(), 4);
        let q0 = radius_ratio(&m.nodes, &m.tets[0]);
        let qmin = r
            .tets
            .iter()
            .map(|t| radius_ratio(&r.nodes, t))
            .fold(f64::INFINITY, f64::min);
        assert!(qmin > 0.3 * q0, "{qmin} vs parent {q0}");
    }

    #[test]
    fn quadratic_refinement_is_exact_on_straight_and_curved_elements() {
        // Straight-sided: the same as refining the corners and elevating.
        let m = two_tets();
        let q = refine(&m.elevate(|_, _, p| p)).unwrap();
        let l = refine(&m).unwrap().elevate(|_, _, p| p);
        assert_eq!(q.tets, l.tets);
        assert_eq!(q.n_nodes(), l.n_nodes());
        for e in 0..q.n_tets() {
            for (a, b) in q.element_nodes(e).zip(l.element_nodes(e)) {
                assert!((q.nodes[a] - l.nodes[b]).norm() < 1e-15);
            }
        }
        // Curved: one mid-edge node moved off its edge. Every child's nodes are the parent's
        // quadratic map at the child's reference nodes.
        let mut c = m.elevate(|_, _, p| p);
        let bump = c.edge_nodes[0][0];
        c.nodes[bump] += Vector3::new(0.0, -0.05, 0.02);
        let r = refine(&c).unwrap();
        let x: [Vector3<f64>; LOCAL_POINTS] = std::array::from_fn(|k| {
            if k < 4 {
                c.nodes[c.tets[0][k]]
            } else {
                c.nodes[c.edge_nodes[0][k - 4]]
            }
        });
        // The old mid-edge node is a corner of the refined mesh.
        assert!(r.tets[..8].iter().any(|t| t.contains(&bump)));
        let table = child_table(shortest_diagonal(&x));
        for (ci, local) in table.iter().enumerate() {
            assert_eq!(r.tets[ci], local.map(|k| x_index(&c, k)));
            for (k, [i, j]) in EDGES.iter().enumerate() {
                let (bi, bj) = (local_barycentric(local[*i]), local_barycentric(local[*j]));
                let b = [0, 1, 2, 3].map(|n| 0.5 * (bi[n] + bj[n]));
                let got = r.nodes[r.edge_nodes[ci][k]];
                assert!((got - quadratic_map(&x, &b)).norm() < 1e-15);
            }
        }
    }

    /// Global node of local point `k` of element 0 of a quadratic mesh.
    fn x_index(m: &TetMesh, k: usize) -> usize {
        if k < 4 {
            m.tets[0][k]
        } else {
            m.edge_nodes[0][k - 4]
        }
    }

    #[test]
    fn strongly_curved_elements_and_too_many_levels_are_errors() {
        let mut c = two_tets().elevate(|_, _, p| p);
        // Push the mid-edge node of (0,1) through the opposite corners.
        let m = c.edge_nodes[0][0];
        c.nodes[m] = Vector3::new(0.5, 2.0, 2.0);
        let e = refine(&c).unwrap_err().to_string();
        assert!(
            e.contains("zero or negative volume") && e.contains("0"),
            "{e}"
        );
        let e = refine_levels(&two_tets(), 4, |_, _, p| p)
            .unwrap_err()
            .to_string();
        assert!(e.contains("0..=3") && e.contains("got 4"), "{e}");
        assert_eq!(
            refine_levels(&two_tets(), 0, |_, _, p| p).unwrap(),
            two_tets()
        );
    }
}
