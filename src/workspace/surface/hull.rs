//! Convex hull of a point set in 3D (incremental: each point outside the current hull replaces
//! the faces it sees by a cone over their horizon), for the hull volume of a boundary or of a
//! forward cloud. O(n · faces) time, which is quick for the ~10³–10⁴ points of a workspace.

use nalgebra::Vector3;
use serde::Serialize;
use std::collections::HashSet;

/// A convex hull: its triangles (outward, counter-clockwise seen from outside) and measures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Hull {
    /// Triangles as indices into the input points.
    #[serde(skip)]
    pub triangles: Vec<[usize; 3]>,
    /// Input points that are hull vertices.
    pub vertices: usize,
    /// Enclosed volume (m³).
    pub volume: f64,
    /// Surface area (m²).
    pub area: f64,
}

/// The convex hull of `points`, or None when they span less than a solid (fewer than 4
/// points, or all within `1e-9 ×` their extent of a plane). Non-finite points are ignored.
pub fn convex_hull(points: &[Vector3<f64>]) -> Option<Hull> {
    let ids: Vec<usize> = (0..points.len())
        .filter(|&i| points[i].iter().all(|c| c.is_finite()))
        .collect();
    if ids.len() < 4 {
        return None;
    }
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for &i in &ids {
        lo = lo.inf(&points[i]);
        hi = hi.sup(&points[i]);
    }
    let scale = (hi - lo).norm();
    if scale <= 0.0 {
        return None;
    }
    let eps = 1e-9 * scale;
    // A starting tetrahedron from extreme points: the farthest pair, then the farthest point
    // from their line, then from their plane.
    let p = |i: usize| points[i];
    let a = *ids
        .iter()
        .min_by(|&&i, &&j| p(i).x.total_cmp(&p(j).x))
        .expect("points");
    let b = farthest(&ids, |i| (p(i) - p(a)).norm())?;
    let ab = (p(b) - p(a)).normalize();
    let c = farthest(&ids, |i| (p(i) - p(a)).cross(&ab).norm())?;
    let n = (p(b) - p(a)).cross(&(p(c) - p(a)));
    if n.norm() <= eps * scale {
        return None;
    }
    let n = n.normalize();
    let d = farthest(&ids, |i| (p(i) - p(a)).dot(&n).abs())?;
    if (p(d) - p(a)).dot(&n).abs() <= eps {
        return None;
    }
    let inside = (p(a) + p(b) + p(c) + p(d)) / 4.0;
    let mut faces: Vec<Face> = Vec::new();
    for t in [[a, b, c], [a, b, d], [a, c, d], [b, c, d]] {
        faces.push(Face::new(points, t, &inside));
    }
    let mut horizon: HashSet<(usize, usize)> = HashSet::new();
    for &i in &ids {
        if [a, b, c, d].contains(&i) {
            continue;
        }
        let q = p(i);
        if !faces.iter().any(|f| f.alive && f.height(&q) > eps) {
            continue;
        }
        horizon.clear();
        for f in faces.iter_mut().filter(|f| f.alive) {
            if f.height(&q) > eps {
                f.alive = false;
                for k in 0..3 {
                    let e = (f.t[k], f.t[(k + 1) % 3]);
                    // An edge shared by two visible faces appears once in each direction.
                    if !horizon.remove(&(e.1, e.0)) {
                        horizon.insert(e);
                    }
                }
            }
        }
        faces.retain(|f| f.alive);
        for &(u, v) in &horizon {
            faces.push(Face::new(points, [u, v, i], &inside));
        }
    }
    let triangles: Vec<[usize; 3]> = faces.iter().map(|f| f.t).collect();
    let mut volume = 0.0;
    let mut area = 0.0;
    for t in &triangles {
        let (x, y, z) = (p(t[0]) - inside, p(t[1]) - inside, p(t[2]) - inside);
        volume += x.dot(&y.cross(&z)) / 6.0;
        area += (y - x).cross(&(z - x)).norm() / 2.0;
    }
    let vertices = triangles
        .iter()
        .flatten()
        .copied()
        .collect::<HashSet<_>>()
        .len();
    Some(Hull {
        triangles,
        vertices,
        volume,
        area,
    })
}

fn farthest(ids: &[usize], f: impl Fn(usize) -> f64) -> Option<usize> {
    ids.iter().copied().max_by(|&i, &j| f(i).total_cmp(&f(j)))
}

struct Face {
    t: [usize; 3],
    /// Unit outward normal.
    n: Vector3<f64>,
    /// Plane offset: n · x = off on the face.
    off: f64,
    alive: bool,
}

impl Face {
    /// The face through `t`, ordered so that its normal points away from `inside`.
    fn new(points: &[Vector3<f64>], mut t: [usize; 3], inside: &Vector3<f64>) -> Face {
        let (a, b, c) = (points[t[0]], points[t[1]], points[t[2]]);
        let mut n = (b - a).cross(&(c - a));
        if n.dot(&(a - inside)) < 0.0 {
            t.swap(1, 2);
            n = -n;
        }
        let n = n / n.norm().max(f64::MIN_POSITIVE);
        Face {
            t,
            n,
            off: n.dot(&a),
            alive: true,
        }
    }

    fn height(&self, q: &Vector3<f64>) -> f64 {
        self.n.dot(q) - self.off
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cube_corners_and_inner_points() {
        let mut pts = Vec::new();
        for i in 0..8 {
            pts.push(Vector3::new(
                (i & 1) as f64,
                ((i >> 1) & 1) as f64,
                ((i >> 2) & 1) as f64,
            ));
        }
        for k in 0..50 {
            let t = k as f64 * 0.37;
            pts.push(Vector3::new(t.sin().abs(), (2.0 * t).cos().abs(), 0.5));
        }
        let h = convex_hull(&pts).unwrap();
        assert!((h.volume - 1.0).abs() < 1e-12, "{}", h.volume);
        assert!((h.area - 6.0).abs() < 1e-12, "{}", h.area);
        assert_eq!(h.vertices, 8);
    }

    #[test]
    fn flat_or_tiny_sets_have_no_hull() {
        assert!(convex_hull(&[Vector3::zeros(); 3]).is_none());
        let flat: Vec<_> = (0..10)
            .map(|i| Vector3::new(i as f64, (i * i) as f64, 0.0))
            .collect();
        assert!(convex_hull(&flat).is_none());
    }
}
