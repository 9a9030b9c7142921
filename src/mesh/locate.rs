//! Points embedded in the mesh: which tetrahedron holds a point and its barycentric weights.
//!
//! Tendon guides, point loads and the effector are such points: their current position is
//! `x(q) = Σ_a w_a x_a(q)` over the 4 nodes of their element, with weights fixed at rest.

use super::TetMesh;
use nalgebra::{Matrix3, Vector3};

/// A point embedded in a tetrahedron, with barycentric weights summing to 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EmbeddedPoint {
    /// Element index.
    pub tet: usize,
    /// Node indices of that element.
    pub nodes: [usize; 4],
    /// Barycentric weights of the rest position (each in [0, 1] up to round-off).
    pub weights: [f64; 4],
}

impl EmbeddedPoint {
    /// Position from node positions `x` (m).
    pub fn position(&self, x: &[Vector3<f64>]) -> Vector3<f64> {
        (0..4).map(|a| x[self.nodes[a]] * self.weights[a]).sum()
    }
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
        for (e, t) in mesh.tets.iter().enumerate() {
            let mut a = Vector3::repeat(f64::INFINITY);
            let mut b = Vector3::repeat(f64::NEG_INFINITY);
            for &v in t {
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
        let (lo, hi) = mesh.bounding_box();
        let slack = (hi - lo).norm() * 1e-9;
        if (0..3).any(|i| p[i] < lo[i] - slack || p[i] > hi[i] + slack)
            || !p.iter().all(|c| c.is_finite())
        {
            return Err(f64::INFINITY);
        }
        let c = self.cell_of(p);
        let mut best: Option<(f64, usize, [f64; 4])> = None;
        // Search the point's bucket first, then widen: buckets list every element overlapping them,
        // so the home bucket suffices for points inside; neighbours help for points on the surface.
        for ring in 0..2usize {
            for i in c[0].saturating_sub(ring)..=(c[0] + ring).min(self.dims[0] - 1) {
                for j in c[1].saturating_sub(ring)..=(c[1] + ring).min(self.dims[1] - 1) {
                    for k in c[2].saturating_sub(ring)..=(c[2] + ring).min(self.dims[2] - 1) {
                        for &e in &self.buckets[self.flat([i, j, k])] {
                            if let Some(w) = barycentric(mesh, e, p) {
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
        match best {
            Some((m, e, w)) if m >= -INSIDE_TOL => {
                // Clamp the round-off outside [0, 1] so weights stay a convex combination.
                let mut w = w.map(|x| x.max(0.0));
                let s: f64 = w.iter().sum();
                w.iter_mut().for_each(|x| *x /= s);
                Ok(EmbeddedPoint {
                    tet: e,
                    nodes: mesh.tets[e],
                    weights: w,
                })
            }
            Some((m, _, _)) => Err(-m),
            None => Err(f64::INFINITY),
        }
    }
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
                skipped_cells: 0,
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
            assert!(e.weights.iter().all(|&w| w >= 0.0));
        }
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
