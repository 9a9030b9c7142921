//! Convex hull of a point set in 3D (incremental: each point outside the current hull replaces
//! the faces it sees by a cone over their horizon), for the hull volume of a boundary or of a
//! forward cloud. O(n · faces) time, which is quick for the ~10³–10⁴ points of a workspace.

use nalgebra::Vector3;
use serde::Serialize;
use std::collections::{HashMap, HashSet};

/// A convex hull: its triangles (outward, counter-clockwise seen from outside) and measures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Hull {
    /// Triangles as indices into the input points.
    #[serde(skip)]
    pub triangles: Vec<[usize; 3]>,
    /// Input points that are corners of the hull's triangles (points on a flat face of the
    /// hull may be among them).
    pub vertices: usize,
    /// Enclosed volume (m³).
    pub volume: f64,
    /// Surface area (m²).
    pub area: f64,
}

/// The convex hull of `points`, or None when they span less than a solid (fewer than 4
/// distinct points, or all within `1e-8 ×` their extent of a plane). Non-finite points are
/// ignored, points within `1e-6 ×` the extent of another count once, and points within
/// `1e-8 ×` the extent outside the hull count as inside.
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
    let eps = 1e-8 * scale;
    // Points closer than 1e-6 × the extent are one point: near-duplicates (rays that end on the
    // same vertex of a workspace agree to round-off) would make faces of no size whose normals
    // are noise.
    let ids = distinct(points, &ids, 1e-6 * scale);
    if ids.len() < 4 {
        return None;
    }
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
    // Directed edge -> the face that has it (the neighbour across (u, v) owns (v, u)).
    let mut owner: HashMap<(usize, usize), usize> = HashMap::new();
    let add = |faces: &mut Vec<Face>, owner: &mut HashMap<(usize, usize), usize>, f: Face| {
        for k in 0..3 {
            owner.insert((f.t[k], f.t[(k + 1) % 3]), faces.len());
        }
        faces.push(f);
    };
    for t in [[a, b, c], [a, b, d], [a, c, d], [b, c, d]] {
        let f = Face::new(points, t, Some(&inside));
        add(&mut faces, &mut owner, f);
    }
    // Farthest points first: they make the hull grow fastest, and most later points fall
    // inside it at the first test.
    let mut order: Vec<usize> = ids
        .iter()
        .copied()
        .filter(|i| ![a, b, c, d].contains(i))
        .collect();
    order.sort_by(|&i, &j| {
        (p(j) - inside)
            .norm()
            .total_cmp(&(p(i) - inside).norm())
            .then(i.cmp(&j))
    });
    let mut visible: Vec<usize> = Vec::new();
    let mut seen: HashSet<usize> = HashSet::new();
    for i in order {
        let q = p(i);
        // The face the point is highest above, then its connected visible region, so the
        // region's rim is a single loop even where round-off makes far faces disagree.
        let Some((start, h)) = faces
            .iter()
            .enumerate()
            .filter(|(_, f)| f.alive)
            .map(|(k, f)| (k, f.height(&q)))
            .max_by(|x, y| x.1.total_cmp(&y.1))
        else {
            break;
        };
        if h <= eps {
            continue;
        }
        visible.clear();
        seen.clear();
        visible.push(start);
        seen.insert(start);
        let mut horizon: Vec<(usize, usize)> = Vec::new();
        let mut k = 0;
        while k < visible.len() {
            let f = faces[visible[k]].t;
            k += 1;
            for e in 0..3 {
                let (u, v) = (f[e], f[(e + 1) % 3]);
                let nb = owner[&(v, u)];
                if seen.contains(&nb) {
                    continue;
                }
                if faces[nb].height(&q) > eps {
                    seen.insert(nb);
                    visible.push(nb);
                } else {
                    horizon.push((u, v));
                }
            }
        }
        for &fi in &visible {
            faces[fi].alive = false;
            let t = faces[fi].t;
            for e in 0..3 {
                owner.remove(&(t[e], t[(e + 1) % 3]));
            }
        }
        // Each rim edge keeps the orientation it had in its visible face.
        for (u, v) in horizon {
            let f = Face::new(points, [u, v, i], None);
            add(&mut faces, &mut owner, f);
        }
    }
    faces.retain(|f| f.alive);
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

/// `ids` without the points within `tol` of an earlier one (a hash grid of cell `tol`).
fn distinct(points: &[Vector3<f64>], ids: &[usize], tol: f64) -> Vec<usize> {
    let cell = |p: &Vector3<f64>| -> [i64; 3] { [0, 1, 2].map(|k| (p[k] / tol).floor() as i64) };
    let mut grid: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
    let mut out = Vec::with_capacity(ids.len());
    for &i in ids {
        let c = cell(&points[i]);
        let mut near = false;
        'search: for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(list) = grid.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) {
                        if list.iter().any(|&j| (points[j] - points[i]).norm() < tol) {
                            near = true;
                            break 'search;
                        }
                    }
                }
            }
        }
        if !near {
            grid.entry(c).or_default().push(i);
            out.push(i);
        }
    }
    out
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
    /// The face through `t`; with `inside`, ordered so that its normal points away from it.
    fn new(points: &[Vector3<f64>], mut t: [usize; 3], inside: Option<&Vector3<f64>>) -> Face {
        let (a, b, c) = (points[t[0]], points[t[1]], points[t[2]]);
        let mut n = (b - a).cross(&(c - a));
        if inside.is_some_and(|o| n.dot(&(a - o)) < 0.0) {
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
        assert!(h.vertices >= 8);
    }

    #[test]
    fn near_duplicates_do_not_break_the_hull() {
        // Rays that end on one vertex of a workspace return the same point to round-off: many
        // copies 1e-13 apart, and clusters on a lens-shaped set.
        let mut pts = Vec::new();
        for k in 0..400 {
            let t = k as f64 * 0.61803;
            let z = 1.0 - 2.0 * ((k as f64 + 0.5) / 400.0);
            let r = (1.0 - z * z).sqrt();
            let p = Vector3::new(r * (7.0 * t).cos(), r * (7.0 * t).sin(), 0.2 * z);
            for j in 0..4 {
                pts.push(p + Vector3::repeat(1e-13 * j as f64));
            }
            pts.push(Vector3::new(0.3, 0.1, 0.2) + Vector3::repeat(1e-14 * k as f64));
        }
        let h = convex_hull(&pts).unwrap();
        for t in &h.triangles {
            let n = (pts[t[1]] - pts[t[0]]).cross(&(pts[t[2]] - pts[t[0]]));
            if n.norm() < 1e-9 {
                continue;
            }
            let n = n.normalize();
            let out = pts
                .iter()
                .map(|q| n.dot(&(q - pts[t[0]])))
                .fold(0.0, f64::max);
            assert!(out < 1e-6, "a point {out} outside face {t:?}");
        }
        let mut once: Vec<_> = pts.iter().step_by(5).copied().collect();
        once.push(pts[4]);
        let h1 = convex_hull(&once).unwrap();
        assert!(
            (h.volume - h1.volume).abs() < 1e-9 * h1.volume,
            "{} {}",
            h.volume,
            h1.volume
        );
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
