//! Points embedded in the mesh: which tetrahedron holds a point, and its shape-function weights.
//!
//! Tendon guides, point loads and the effector are such points: their current position is
//! `x(q) = Σ_a w_a x_a(q)` over the nodes of their element (4 or 10), with the weights
//! `w_a = N_a(ξ)` fixed at rest, `ξ` the point's reference coordinates in the element. On a
//! quadratic mesh `ξ` solves the element's (possibly curved) isoparametric map
//! `X(ξ) = Σ_a N_a(ξ) X_a = p` by Newton's method from the straight-sided guess.

use super::shape::{self, MAX_NODES};
use super::{Order, TetMesh};
use nalgebra::{Matrix3, Vector3};

/// A point embedded in a tetrahedron, with shape-function weights summing to 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EmbeddedPoint {
    /// Element index.
    pub tet: usize,
    nodes: [usize; MAX_NODES],
    weights: [f64; MAX_NODES],
    len: usize,
}

impl EmbeddedPoint {
    /// A point moving with `nodes` by `weights` (same length, at most 10).
    pub fn new(tet: usize, nodes: &[usize], weights: &[f64]) -> Self {
        assert!(nodes.len() == weights.len() && nodes.len() <= MAX_NODES);
        let mut p = EmbeddedPoint {
            tet,
            nodes: [0; MAX_NODES],
            weights: [0.0; MAX_NODES],
            len: nodes.len(),
        };
        p.nodes[..p.len].copy_from_slice(nodes);
        p.weights[..p.len].copy_from_slice(weights);
        p
    }

    /// Node indices of its element (4 or 10).
    pub fn nodes(&self) -> &[usize] {
        &self.nodes[..self.len]
    }

    /// Weights `N_a(ξ)` of the rest position, one per node; linear weights lie in [0, 1],
    /// quadratic corner weights may be slightly negative.
    pub fn weights(&self) -> &[f64] {
        &self.weights[..self.len]
    }

    /// `(node, weight)` pairs.
    pub fn node_weights(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.nodes()
            .iter()
            .copied()
            .zip(self.weights().iter().copied())
    }

    /// Position from node positions `x` (m).
    pub fn position(&self, x: &[Vector3<f64>]) -> Vector3<f64> {
        self.node_weights().map(|(n, w)| x[n] * w).sum()
    }
}

/// A point moving as a weighted mean of several embedded points: `y(q) = Σ_j c_j x(p_j) =
/// Σ_a w_a x_a(q)` with `w_a = Σ_j c_j N_a(ξ_j)`, still linear in q. Used for tendon guides
/// spread over a contact patch, so the tendon's force on a guide is a load distributed over
/// the patch instead of a point load. Nodes are sorted and unique (duplicates merged).
#[derive(Debug, Clone, PartialEq)]
pub struct SpreadPoint {
    nodes: Vec<usize>,
    weights: Vec<f64>,
}

impl SpreadPoint {
    /// The mean of `points` weighted by `c` (same length, non-empty; normalized to sum 1).
    pub fn new(points: &[EmbeddedPoint], c: &[f64]) -> Self {
        assert!(!points.is_empty() && points.len() == c.len());
        let total: f64 = c.iter().sum();
        let mut pairs: Vec<(usize, f64)> = points
            .iter()
            .zip(c)
            .flat_map(|(p, &cj)| p.node_weights().map(move |(n, w)| (n, w * cj / total)))
            .collect();
        pairs.sort_by_key(|&(n, _)| n);
        let mut nodes: Vec<usize> = Vec::new();
        let mut weights: Vec<f64> = Vec::new();
        for (n, w) in pairs {
            if nodes.last() == Some(&n) {
                *weights.last_mut().expect("same length") += w;
            } else {
                nodes.push(n);
                weights.push(w);
            }
        }
        SpreadPoint { nodes, weights }
    }

    /// Node indices (sorted, unique).
    pub fn nodes(&self) -> &[usize] {
        &self.nodes
    }

    /// Weights, one per node, summing to 1.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// `(node, weight)` pairs.
    pub fn node_weights(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.nodes.iter().copied().zip(self.weights.iter().copied())
    }

    /// Position from node positions `x` (m).
    pub fn position(&self, x: &[Vector3<f64>]) -> Vector3<f64> {
        self.node_weights().map(|(n, w)| x[n] * w).sum()
    }
}

/// Reference coordinates of `p` in the (possibly curved) quadratic element `t`, by Newton's
/// method from `xi` (the straight-sided guess). None if it does not converge.
fn inverse_map(
    mesh: &TetMesh,
    t: usize,
    p: &Vector3<f64>,
    mut xi: Vector3<f64>,
) -> Option<Vector3<f64>> {
    let nodes: Vec<usize> = mesh.element_nodes(t).collect();
    let h = (mesh.nodes[nodes[1]] - mesh.nodes[nodes[0]]).norm();
    let (mut n, mut g) = ([0.0; MAX_NODES], [Vector3::zeros(); MAX_NODES]);
    for _ in 0..30 {
        let l = shape::barycentric(&xi);
        shape::values(Order::Quadratic, &l, &mut n);
        shape::gradients(Order::Quadratic, &l, &mut g);
        let mut x = Vector3::zeros();
        let mut jac = Matrix3::zeros();
        for (a, &node) in nodes.iter().enumerate() {
            x += mesh.nodes[node] * n[a];
            jac += mesh.nodes[node] * g[a].transpose();
        }
        let r = x - p;
        if r.norm() <= 1e-13 * h {
            return Some(xi);
        }
        xi -= jac.try_inverse()? * r;
        if !xi.iter().all(|c| c.is_finite()) {
            return None;
        }
    }
    None
}

/// Barycentric coordinates of `p` in element `t`, or None for a degenerate element.
pub fn barycentric(mesh: &TetMesh, t: usize, p: &Vector3<f64>) -> Option<[f64; 4]> {
    let n = mesh.tets[t];
    let x0 = mesh.nodes[n[0]];
    let m = Matrix3::from_columns(&[
        mesh.nodes[n[1]] - x0,
        mesh.nodes[n[2]] - x0,
        mesh.nodes[n[3]] - x0,
    ]);
    let l = m.try_inverse()? * (p - x0);
    Some([1.0 - l[0] - l[1] - l[2], l[0], l[1], l[2]])
}

/// Barycentric coordinates of `p` in the reference element of `t`: through the straight-sided
/// map for a linear mesh, through the isoparametric (possibly curved) map for a quadratic one.
fn reference_barycentric(mesh: &TetMesh, t: usize, p: &Vector3<f64>) -> Option<[f64; 4]> {
    let l = barycentric(mesh, t, p)?;
    if mesh.order() == Order::Linear {
        return Some(l);
    }
    // Far outside the straight element the curved one cannot hold the point either.
    if l.iter().cloned().fold(f64::INFINITY, f64::min) < -0.5 {
        return Some(l);
    }
    inverse_map(mesh, t, p, Vector3::new(l[1], l[2], l[3])).map(|xi| shape::barycentric(&xi))
}

/// Spatial index over element bounding boxes for repeated point location.
#[derive(Debug, Clone)]
pub struct PointLocator {
    lo: Vector3<f64>,
    cell: f64,
    dims: [usize; 3],
    buckets: Vec<Vec<usize>>,
}

/// Relative tolerance (to the element size) under which a point slightly outside an element still
/// counts as inside: points on the surface must locate.
pub const INSIDE_TOL: f64 = 1e-7;

impl PointLocator {
    /// Build a uniform grid of buckets over the mesh's bounding box.
    pub fn new(mesh: &TetMesh) -> Self {
        let (lo, hi) = mesh.bounding_box();
        let ext = hi - lo;
        let vol = (ext.x * ext.y * ext.z).max(f64::MIN_POSITIVE);
        let target = (mesh.n_tets() as f64).max(1.0);
        let mut cell = (vol / target).cbrt() * 2.0;
        if !(cell > 0.0) || !cell.is_finite() {
            cell = ext.norm().max(1e-12);
        }
        let dims = [0, 1, 2].map(|i| ((ext[i] / cell).floor() as usize + 1).min(256));
        let mut loc = PointLocator {
            lo,
            cell,
            dims,
            buckets: vec![Vec::new(); dims[0] * dims[1] * dims[2]],
        };
        for e in 0..mesh.n_tets() {
            let mut a = Vector3::repeat(f64::INFINITY);
            let mut b = Vector3::repeat(f64::NEG_INFINITY);
            for v in mesh.element_nodes(e) {
                a = a.inf(&mesh.nodes[v]);
                b = b.sup(&mesh.nodes[v]);
            }
            let (ia, ib) = (loc.cell_of(&a), loc.cell_of(&b));
            for i in ia[0]..=ib[0] {
                for j in ia[1]..=ib[1] {
                    for k in ia[2]..=ib[2] {
                        let idx = loc.flat([i, j, k]);
                        loc.buckets[idx].push(e);
                    }
                }
            }
        }
        loc
    }

    fn cell_of(&self, p: &Vector3<f64>) -> [usize; 3] {
        [0, 1, 2].map(|i| {
            let c = ((p[i] - self.lo[i]) / self.cell).floor();
            if c < 0.0 {
                0
            } else {
                (c as usize).min(self.dims[i] - 1)
            }
        })
    }

    fn flat(&self, c: [usize; 3]) -> usize {
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    /// Locate `p` (m). Returns the element containing it (best-inside element when several touch),
    /// or `Err(distance_hint)` with the most-violated barycentric coordinate of the nearest
    /// candidate when the point is outside the mesh.
    pub fn locate(&self, mesh: &TetMesh, p: &Vector3<f64>) -> Result<EmbeddedPoint, f64> {
        match self.best_candidate(mesh, p, 2) {
            Some((m, e, l)) if m >= -INSIDE_TOL => Ok(inside(mesh, e, l)),
            Some((m, _, _)) => Err(-m),
            None => Err(f64::INFINITY),
        }
    }

    /// Like [`locate`](Self::locate), but a point just outside the mesh (within about one
    /// element of its surface, e.g. a node of a finer mesh of the same curved body) gets the
    /// nearest element and that element's shape functions continued outside it (weights still
    /// summing to 1, some negative): a smooth extension of a field on this mesh to the point.
    /// None when no element is near.
    pub fn locate_or_extend(&self, mesh: &TetMesh, p: &Vector3<f64>) -> Option<EmbeddedPoint> {
        // One search, a ring wider than `locate`'s (the search stops early for points inside).
        let (m, e, l) = self.best_candidate(mesh, p, 3)?;
        if m >= -INSIDE_TOL {
            Some(inside(mesh, e, l))
        } else {
            (m > -1.0).then(|| embedded(mesh, e, &l))
        }
    }

    /// The element whose reference barycentric coordinates of `p` have the largest minimum,
    /// searching the point's bucket and then up to `rings` - 1 rings of neighbours (stopping
    /// early once the point is inside): (that minimum, element, coordinates).
    fn best_candidate(
        &self,
        mesh: &TetMesh,
        p: &Vector3<f64>,
        rings: usize,
    ) -> Option<(f64, usize, [f64; 4])> {
        let (lo, hi) = mesh.bounding_box();
        let slack = (hi - lo).norm() * 1e-9 + (rings.saturating_sub(2)) as f64 * self.cell;
        if (0..3).any(|i| p[i] < lo[i] - slack || p[i] > hi[i] + slack)
            || !p.iter().all(|c| c.is_finite())
        {
            return None;
        }
        let c = self.cell_of(p);
        let mut best: Option<(f64, usize, [f64; 4])> = None;
        // Search the point's bucket first, then widen: buckets list every element overlapping them,
        // so the home bucket suffices for points inside; neighbours help for points on the surface.
        for ring in 0..rings {
            for i in c[0].saturating_sub(ring)..=(c[0] + ring).min(self.dims[0] - 1) {
                for j in c[1].saturating_sub(ring)..=(c[1] + ring).min(self.dims[1] - 1) {
                    for k in c[2].saturating_sub(ring)..=(c[2] + ring).min(self.dims[2] - 1) {
                        for &e in &self.buckets[self.flat([i, j, k])] {
                            if let Some(w) = reference_barycentric(mesh, e, p) {
                                let m = w.iter().cloned().fold(f64::INFINITY, f64::min);
                                if best.is_none_or(|(bm, _, _)| m > bm) {
                                    best = Some((m, e, w));
                                }
                            }
                        }
                    }
                }
            }
            if best.is_some_and(|(m, _, _)| m >= -INSIDE_TOL) {
                break;
            }
        }
        best
    }
}

/// The point with reference barycentric coordinates `l` in element `e`, which holds it up to
/// round-off: the coordinates are clamped to [0, 1] so the point stays in its element.
fn inside(mesh: &TetMesh, e: usize, l: [f64; 4]) -> EmbeddedPoint {
    let mut l = l.map(|x| x.max(0.0));
    let s: f64 = l.iter().sum();
    l.iter_mut().for_each(|x| *x /= s);
    embedded(mesh, e, &l)
}

/// The point with reference barycentric coordinates `l` in element `e`.
fn embedded(mesh: &TetMesh, e: usize, l: &[f64; 4]) -> EmbeddedPoint {
    let mut w = [0.0; MAX_NODES];
    shape::values(mesh.order(), l, &mut w);
    let nodes: Vec<usize> = mesh.element_nodes(e).collect();
    EmbeddedPoint::new(e, &nodes, &w[..nodes.len()])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::RawMesh;

    fn cube() -> TetMesh {
        // Unit cube split into 6 tets around the diagonal 0-6.
        let nodes = vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 1.0],
            [1.0, 1.0, 1.0],
            [0.0, 1.0, 1.0],
        ];
        let tets = vec![
            [0, 1, 2, 6],
            [0, 2, 3, 6],
            [0, 3, 7, 6],
            [0, 7, 4, 6],
            [0, 4, 5, 6],
            [0, 5, 1, 6],
        ];
        TetMesh::try_new(
            RawMesh {
                nodes,
                tets,
                ..Default::default()
            },
            1.0,
            None,
        )
        .unwrap()
        .0
    }

    #[test]
    fn locates_inside_surface_and_corner_points() {
        let m = cube();
        let loc = PointLocator::new(&m);
        for p in [
            Vector3::new(0.3, 0.6, 0.2),
            Vector3::new(0.5, 0.5, 1.0),
            Vector3::new(1.0, 1.0, 1.0),
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1.0, 0.25, 0.75),
        ] {
            let e = loc.locate(&m, &p).expect("inside");
            assert!((e.position(&m.nodes) - p).norm() < 1e-12, "{p:?}");
            assert!(e.weights().iter().all(|&w| w >= 0.0));
        }
    }

    #[test]
    fn locates_in_curved_quadratic_elements() {
        // Bulge the mid-edge nodes: x -> x + 0.05 sin(pi y) sin(pi z) (corners do not move).
        let bulge = |p: Vector3<f64>| {
            let s = (std::f64::consts::PI * p.y).sin() * (std::f64::consts::PI * p.z).sin();
            p + Vector3::new(0.05 * s, 0.0, 0.0)
        };
        let m = cube().elevate(|_, _, mid| bulge(mid));
        let loc = PointLocator::new(&m);
        for p in [
            Vector3::new(0.3, 0.6, 0.2),
            Vector3::new(0.7, 0.5, 0.5),
            // Outside the straight elements, inside the bulge of the face x = 1.
            Vector3::new(1.01, 0.5, 0.5),
        ] {
            let e = loc.locate(&m, &p).expect("inside");
            assert_eq!(e.nodes().len(), 10);
            assert!((e.position(&m.nodes) - p).norm() < 1e-12, "{p:?}");
            assert!((e.weights().iter().sum::<f64>() - 1.0).abs() < 1e-14);
        }
    }

    #[test]
    fn extends_elements_to_points_just_outside() {
        let m = cube();
        let loc = PointLocator::new(&m);
        // Inside: the same as `locate`.
        let p = Vector3::new(0.3, 0.6, 0.2);
        assert_eq!(loc.locate_or_extend(&m, &p), loc.locate(&m, &p).ok());
        // Just outside a face and an edge: the nearest element's shape functions continued.
        for p in [
            Vector3::new(1.05, 0.5, 0.5),
            Vector3::new(-0.02, -0.03, 0.4),
        ] {
            assert!(loc.locate(&m, &p).is_err());
            let e = loc.locate_or_extend(&m, &p).expect("near the mesh");
            assert!((e.position(&m.nodes) - p).norm() < 1e-12, "{p:?}");
            assert!((e.weights().iter().sum::<f64>() - 1.0).abs() < 1e-14);
            assert!(e.weights().iter().any(|&w| w < 0.0));
        }
        // Far away: nothing.
        assert!(
            loc.locate_or_extend(&m, &Vector3::new(4.0, 0.5, 0.5))
                .is_none()
        );
    }

    #[test]
    fn rejects_outside_points() {
        let m = cube();
        let loc = PointLocator::new(&m);
        assert!(loc.locate(&m, &Vector3::new(1.1, 0.5, 0.5)).is_err());
        assert!(loc.locate(&m, &Vector3::new(0.5, 0.5, -0.001)).is_err());
        assert!(loc.locate(&m, &Vector3::new(f64::NAN, 0.5, 0.5)).is_err());
    }
}
