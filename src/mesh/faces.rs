//! Triangle faces of a tetrahedral mesh: the boundary of a set of elements, its connected
//! components, and the closed inner boundary component around a point (a cavity wall).
//!
//! Faces are node lists in the order [`crate::actuation::cavity`] takes: 3 corners, then (for
//! a quadratic mesh) the mid-edge nodes of edges (0,1), (1,2) and (2,0). A boundary face is
//! oriented outward from the elements it bounds (counter-clockwise seen from outside them).

use super::{EDGES, TetMesh};
use nalgebra::Vector3;
use std::collections::HashMap;

/// Faces of a tetrahedron (local corners), outward for a positively oriented one.
const TET_FACES: [[usize; 3]; 4] = [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]];

fn edge_index(a: usize, b: usize) -> usize {
    EDGES
        .iter()
        .position(|e| (e[0] == a && e[1] == b) || (e[0] == b && e[1] == a))
        .expect("two distinct corners form an edge")
}

/// The corners of face `f` (0..4, the face opposite corner `f`) of element `e`, in the
/// order of [`element_face`]: counter-clockwise seen from outside the element.
pub fn face_corners(mesh: &TetMesh, e: usize, f: usize) -> [usize; 3] {
    let t = mesh.tets[e];
    TET_FACES[f].map(|i| t[i])
}

/// Face `f` (0..4, the face opposite corner `f`) of element `e` as a node list, outward from
/// the element.
pub fn element_face(mesh: &TetMesh, e: usize, f: usize) -> Vec<usize> {
    let t = mesh.tets[e];
    let c = TET_FACES[f];
    let mut nodes: Vec<usize> = c.iter().map(|&i| t[i]).collect();
    if !mesh.edge_nodes.is_empty() {
        let mid = |a: usize, b: usize| mesh.edge_nodes[e][edge_index(a, b)];
        nodes.extend([mid(c[0], c[1]), mid(c[1], c[2]), mid(c[2], c[0])]);
    }
    nodes
}

/// The boundary of the elements `e` with `in_set(e)`: every face of such an element that no
/// other element of the set shares, outward from the set, in element order. With a set of
/// all elements, the mesh's boundary.
pub fn boundary_faces(mesh: &TetMesh, in_set: impl Fn(usize) -> bool) -> Vec<Vec<usize>> {
    let key = |e: usize, f: usize| {
        let t = mesh.tets[e];
        let mut k = TET_FACES[f].map(|i| t[i]);
        k.sort_unstable();
        k
    };
    let mut count: HashMap<[usize; 3], usize> = HashMap::new();
    for e in (0..mesh.tets.len()).filter(|&e| in_set(e)) {
        for f in 0..4 {
            *count.entry(key(e, f)).or_insert(0) += 1;
        }
    }
    let mut out = Vec::new();
    for e in (0..mesh.tets.len()).filter(|&e| in_set(e)) {
        for f in 0..4 {
            if count[&key(e, f)] == 1 {
                out.push(element_face(mesh, e, f));
            }
        }
    }
    out
}

/// The faces grouped into connected components (faces sharing a corner edge are connected),
/// each a list of indices into `faces`, ordered by their first face.
pub fn components(faces: &[Vec<usize>]) -> Vec<Vec<usize>> {
    let mut parent: Vec<usize> = (0..faces.len()).collect();
    fn find(p: &mut [usize], i: usize) -> usize {
        let mut r = i;
        while p[r] != r {
            r = p[r];
        }
        let mut j = i;
        while p[j] != r {
            let n = p[j];
            p[j] = r;
            j = n;
        }
        r
    }
    let mut by_edge: HashMap<(usize, usize), usize> = HashMap::new();
    for (i, f) in faces.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (f[k], f[(k + 1) % 3]);
            let e = (a.min(b), a.max(b));
            match by_edge.get(&e) {
                Some(&j) => {
                    let (ri, rj) = (find(&mut parent, i), find(&mut parent, j));
                    if ri != rj {
                        parent[ri.max(rj)] = ri.min(rj);
                    }
                }
                None => {
                    by_edge.insert(e, i);
                }
            }
        }
    }
    let mut groups: Vec<Vec<usize>> = Vec::new();
    let mut index_of: HashMap<usize, usize> = HashMap::new();
    for i in 0..faces.len() {
        let r = find(&mut parent, i);
        let g = *index_of.entry(r).or_insert_with(|| {
            groups.push(Vec::new());
            groups.len() - 1
        });
        groups[g].push(i);
    }
    groups
}

/// Signed volume enclosed by the corner triangles of `faces` (positive when they are oriented
/// outward from the region they enclose).
fn corner_volume(x: &[Vector3<f64>], faces: &[&Vec<usize>]) -> f64 {
    faces
        .iter()
        .map(|f| x[f[0]].dot(&x[f[1]].cross(&x[f[2]])) / 6.0)
        .sum()
}

/// Winding number of the closed corner-triangle surface `faces` around `p` (±1 inside, 0
/// outside; the solid angle sum of van Oosterom and Strackee).
fn winding_number(x: &[Vector3<f64>], faces: &[&Vec<usize>], p: &Vector3<f64>) -> f64 {
    let mut omega = 0.0;
    for f in faces {
        let (a, b, c) = (x[f[0]] - p, x[f[1]] - p, x[f[2]] - p);
        let (la, lb, lc) = (a.norm(), b.norm(), c.norm());
        let num = a.dot(&b.cross(&c));
        let den = la * lb * lc + a.dot(&b) * lc + b.dot(&c) * la + c.dot(&a) * lb;
        omega += 2.0 * num.atan2(den);
    }
    omega / (4.0 * std::f64::consts::PI)
}

/// The cavity wall around `point`: among the closed connected components of the mesh's
/// boundary, the one of smallest enclosed volume whose enclosed region contains `point`, with
/// its faces reversed so that they point out of the cavity (into the solid). None when no
/// closed boundary component encloses the point. A point inside the solid is enclosed by the
/// outer boundary only, so a caller that wants an inner wall checks that the result is not the
/// outer boundary (the component of largest volume).
pub fn enclosing_component(mesh: &TetMesh, point: &Vector3<f64>) -> Option<Vec<Vec<usize>>> {
    let faces = boundary_faces(mesh, |_| true);
    let x = &mesh.nodes;
    let mut best: Option<(f64, Vec<usize>)> = None;
    for comp in components(&faces) {
        let fs: Vec<&Vec<usize>> = comp.iter().map(|&i| &faces[i]).collect();
        let v = corner_volume(x, &fs).abs();
        if winding_number(x, &fs, point).abs() > 0.5 && best.as_ref().is_none_or(|b| v < b.0) {
            best = Some((v, comp));
        }
    }
    best.map(|(_, comp)| comp.iter().map(|&i| reversed(&faces[i])).collect())
}

/// `face` with its orientation reversed (corners 0, 2, 1 and their edge nodes).
pub fn reversed(face: &[usize]) -> Vec<usize> {
    match face.len() {
        6 => vec![face[0], face[2], face[1], face[5], face[4], face[3]],
        _ => vec![face[0], face[2], face[1]],
    }
}

/// The number of closed components of the mesh's boundary (1 for a solid without cavities).
pub fn boundary_component_count(mesh: &TetMesh) -> usize {
    components(&boundary_faces(mesh, |_| true)).len()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{Order, RawMesh};

    /// A structured block of `n³` cubes (6 tetrahedra each) of edge `h`, its corner at the origin.
    fn block(n: usize, h: f64, order: Order) -> TetMesh {
        let id = |i: usize, j: usize, k: usize| (i * (n + 1) + j) * (n + 1) + k;
        let mut raw = RawMesh::default();
        for i in 0..=n {
            for j in 0..=n {
                for k in 0..=n {
                    raw.nodes.push([i as f64 * h, j as f64 * h, k as f64 * h]);
                }
            }
        }
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    let c = |a, b, d| id(i + a, j + b, k + d);
                    let (v0, v6) = (c(0, 0, 0), c(1, 1, 1));
                    for [p, q] in [
                        [c(1, 0, 0), c(1, 1, 0)],
                        [c(1, 1, 0), c(0, 1, 0)],
                        [c(0, 1, 0), c(0, 1, 1)],
                        [c(0, 1, 1), c(0, 0, 1)],
                        [c(0, 0, 1), c(1, 0, 1)],
                        [c(1, 0, 1), c(1, 0, 0)],
                    ] {
                        raw.tets.push([v0, p, q, v6]);
                    }
                }
            }
        }
        let (mesh, _) = TetMesh::try_new(raw, 1.0, None).unwrap();
        match order {
            Order::Linear => mesh,
            Order::Quadratic => mesh.elevate(|_, _, m| m),
        }
    }

    fn volume(x: &[Vector3<f64>], faces: &[Vec<usize>]) -> f64 {
        corner_volume(x, &faces.iter().collect::<Vec<_>>())
    }

    #[test]
    fn the_boundary_of_a_block_is_one_closed_outward_surface() {
        for order in [Order::Linear, Order::Quadratic] {
            let m = block(3, 0.1, order);
            let faces = boundary_faces(&m, |_| true);
            // 6 sides of 3 × 3 squares, two triangles each.
            assert_eq!(faces.len(), 6 * 9 * 2);
            assert!(
                faces
                    .iter()
                    .all(|f| f.len() == if order == Order::Linear { 3 } else { 6 })
            );
            assert_eq!(components(&faces).len(), 1);
            assert!((volume(&m.nodes, &faces) - 0.027).abs() < 1e-15);
        }
    }

    #[test]
    fn a_block_with_a_hole_has_an_inner_wall_around_the_hole() {
        for order in [Order::Linear, Order::Quadratic] {
            let full = block(3, 0.1, order);
            // Remove the 6 tetrahedra of the middle cube: a closed cubic cavity inside.
            // Cube (i, j, k) = (1, 1, 1) of the 3 × 3 × 3 block holds tets 6 (9 i + 3 j + k) ...
            let mid = 6 * (9 + 3 + 1);
            let mut m = full.clone();
            let keep: Vec<usize> = (0..m.tets.len())
                .filter(|&e| !(mid..mid + 6).contains(&e))
                .collect();
            m.tets = keep.iter().map(|&e| full.tets[e]).collect();
            if !m.edge_nodes.is_empty() {
                m.edge_nodes = keep.iter().map(|&e| full.edge_nodes[e]).collect();
            }
            assert_eq!(boundary_component_count(&m), 2);
            let wall = enclosing_component(&m, &Vector3::new(0.15, 0.15, 0.15)).unwrap();
            assert_eq!(wall.len(), 12);
            // Oriented out of the cavity: the cavity's own volume, positive.
            assert!(
                (volume(&m.nodes, &wall) - 1e-3).abs() < 1e-15,
                "{}",
                volume(&m.nodes, &wall)
            );
            // The same faces as the removed cube's boundary, outward from it.
            let cube = boundary_faces(&full, |e| (mid..mid + 6).contains(&e));
            let sorted = |fs: &[Vec<usize>]| {
                let mut v: Vec<Vec<usize>> = fs
                    .iter()
                    .map(|f| {
                        let mut g = f.clone();
                        g.sort_unstable();
                        g
                    })
                    .collect();
                v.sort();
                v
            };
            assert_eq!(sorted(&wall), sorted(&cube));
            // A point in the solid is enclosed by the outer boundary only.
            let outer = enclosing_component(&m, &Vector3::new(0.05, 0.05, 0.05)).unwrap();
            assert_eq!(outer.len(), 6 * 9 * 2);
            // A point outside the body is enclosed by nothing.
            assert!(enclosing_component(&m, &Vector3::new(1.0, 0.0, 0.0)).is_none());
        }
    }
}
