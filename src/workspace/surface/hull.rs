//! Convex hull of a point set in 3D, for the hull volume of a boundary or of a forward cloud.
//!
//! Incremental: each point outside the current hull replaces the faces it sees by a cone over
//! their rim. Whether a point sees a face is decided exactly: the points are first snapped to
//! a grid of `1e-6 ×` their extent (moving each by at most 5e-7 of the extent, a hull volume
//! change of that order relative to the hull's), and the orientation determinant is evaluated
//! in 128-bit integers. Floating-point predicates fail here: a workspace's boundary has many
//! points on its edges (rays that end where tensions sit at their bounds) and repeated
//! corners, so long thin faces appear whose rounded normals misjudge far points, and the hull
//! came out non-convex. O(n · faces) time, quick for the 10³–10⁴ points of a workspace.

use nalgebra::Vector3;
use serde::Serialize;
use std::collections::{HashMap, HashSet};

/// A convex hull: its triangles (outward, counter-clockwise seen from outside) and measures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Hull {
    /// Triangles as indices into the input points.
    #[serde(skip)]
    pub triangles: Vec<[usize; 3]>,
    /// Input points that are corners of the hull's triangles.
    pub vertices: usize,
    /// Enclosed volume (m³).
    pub volume: f64,
    /// Surface area (m²).
    pub area: f64,
}

/// Grid steps per extent of the snapping grid.
const STEPS: f64 = 1e6;

/// The convex hull of `points`, or None when they span less than a solid (fewer than 4
/// distinct points, or all in one plane, after snapping to a grid of `1e-6 ×` their extent).
/// Non-finite points are ignored; points that snap to the same grid point count once. The
/// measures are those of the hull's triangles through the input points themselves.
pub fn convex_hull(points: &[Vector3<f64>]) -> Option<Hull> {
    let finite: Vec<usize> = (0..points.len())
        .filter(|&i| points[i].iter().all(|c| c.is_finite()))
        .collect();
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for &i in &finite {
        lo = lo.inf(&points[i]);
        hi = hi.sup(&points[i]);
    }
    let extent = (hi - lo).max();
    if finite.len() < 4 || extent <= 0.0 {
        return None;
    }
    let step = extent / STEPS;
    // Snapped coordinates (at most 1e6 per axis, so orientation products fit in i128).
    let mut seen: HashSet<[i64; 3]> = HashSet::new();
    let mut ids = Vec::new();
    let mut grid: Vec<[i64; 3]> = vec![[0; 3]; points.len()];
    for &i in &finite {
        let g = [0, 1, 2].map(|k| ((points[i][k] - lo[k]) / step).round() as i64);
        if seen.insert(g) {
            grid[i] = g;
            ids.push(i);
        }
    }
    let g = |i: usize| grid[i];
    // A starting tetrahedron: the extreme point in x, the farthest from it, the farthest from
    // their line, the farthest from their plane (all exact).
    let a = *ids.iter().min_by_key(|&&i| (g(i)[0], i))?;
    let b = *ids
        .iter()
        .max_by_key(|&&i| (norm2(sub(g(i), g(a))), usize::MAX - i))?;
    let c = *ids.iter().max_by_key(|&&i| {
        (
            norm2c(cross(sub(g(b), g(a)), sub(g(i), g(a)))),
            usize::MAX - i,
        )
    })?;
    if norm2c(cross(sub(g(b), g(a)), sub(g(c), g(a)))) == 0 {
        return None;
    }
    let d = *ids
        .iter()
        .max_by_key(|&&i| (orient(g(a), g(b), g(c), g(i)).abs(), usize::MAX - i))?;
    if orient(g(a), g(b), g(c), g(d)) == 0 {
        return None;
    }
    let mut faces: Vec<Face> = Vec::new();
    // Directed edge -> the face that has it (the neighbour across (u, v) owns (v, u)).
    let mut owner: HashMap<(usize, usize), usize> = HashMap::new();
    let add = |faces: &mut Vec<Face>, owner: &mut HashMap<(usize, usize), usize>, t: [usize; 3]| {
        for k in 0..3 {
            owner.insert((t[k], t[(k + 1) % 3]), faces.len());
        }
        faces.push(Face { t, alive: true });
    };
    for (mut t, opposite) in [
        ([a, b, c], d),
        ([a, b, d], c),
        ([a, c, d], b),
        ([b, c, d], a),
    ] {
        // Outward: the opposite corner is behind the face.
        if orient(g(t[0]), g(t[1]), g(t[2]), g(opposite)) > 0 {
            t.swap(1, 2);
        }
        add(&mut faces, &mut owner, t);
    }
    let sees = |t: &[usize; 3], q: usize| orient(g(t[0]), g(t[1]), g(t[2]), g(q)) > 0;
    let mut visible: Vec<usize> = Vec::new();
    let mut in_visible: HashSet<usize> = HashSet::new();
    for &i in ids.iter().filter(|i| ![a, b, c, d].contains(i)) {
        let Some(start) = faces.iter().position(|f| f.alive && sees(&f.t, i)) else {
            continue;
        };
        // The faces the point sees form one connected patch (exact predicates): walk it from
        // the first one, collecting the rim.
        visible.clear();
        in_visible.clear();
        visible.push(start);
        in_visible.insert(start);
        let mut rim: Vec<(usize, usize)> = Vec::new();
        let mut k = 0;
        while k < visible.len() {
            let t = faces[visible[k]].t;
            k += 1;
            for e in 0..3 {
                let (u, v) = (t[e], t[(e + 1) % 3]);
                let nb = owner[&(v, u)];
                if in_visible.contains(&nb) {
                    continue;
                }
                if sees(&faces[nb].t, i) {
                    in_visible.insert(nb);
                    visible.push(nb);
                } else {
                    rim.push((u, v));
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
        for (u, v) in rim {
            add(&mut faces, &mut owner, [u, v, i]);
        }
        if faces.len() > 4 * (faces.iter().filter(|f| f.alive).count() + 64) {
            // Drop the dead faces now and then (the edge map holds indices: rebuild it).
            faces.retain(|f| f.alive);
            owner.clear();
            for (n, f) in faces.iter().enumerate() {
                for k in 0..3 {
                    owner.insert((f.t[k], f.t[(k + 1) % 3]), n);
                }
            }
        }
    }
    faces.retain(|f| f.alive);
    let triangles: Vec<[usize; 3]> = faces.iter().map(|f| f.t).collect();
    let p = |i: usize| points[i];
    let inside = (p(a) + p(b) + p(c) + p(d)) / 4.0;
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

struct Face {
    t: [usize; 3],
    alive: bool,
}

fn sub(a: [i64; 3], b: [i64; 3]) -> [i64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn norm2(a: [i64; 3]) -> i128 {
    a.iter().map(|&x| x as i128 * x as i128).sum()
}

fn cross(a: [i64; 3], b: [i64; 3]) -> [i128; 3] {
    let (a, b) = (a.map(i128::from), b.map(i128::from));
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn norm2c(c: [i128; 3]) -> i128 {
    // |c| ≤ 2 · (2e6)² ≈ 2^43 per component, so the sum of squares fits.
    c.iter().map(|&x| x * x).sum()
}

/// `((b − a) × (c − a)) · (d − a)`, exactly: positive when d is on the side the face (a, b, c)
/// faces (counter-clockwise seen from there).
fn orient(a: [i64; 3], b: [i64; 3], c: [i64; 3], d: [i64; 3]) -> i128 {
    let n = cross(sub(b, a), sub(c, a));
    let w = sub(d, a).map(i128::from);
    n[0] * w[0] + n[1] * w[1] + n[2] * w[2]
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
