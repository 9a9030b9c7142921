//! The boundary surface against shapes of known volume and area.
//!
//! Source: closed forms — sphere V = 4/3 π r³, A = 4 π r²; ellipsoid V = 4/3 π abc, A by
//! Knud Thomsen's approximation (p = 1.6075, relative error ≤ 1.06 %, so the area is checked
//! against a fine triangulation of the same ellipsoid instead); cube V = s³.
//! Mesh: the ray grid of `workspace::rays::sweep` (72 × 12 unless stated), each boundary point
//! placed on the shape along (sphere, ellipsoid) or towards (cube) its ray's direction.
//! Tolerance: the flat-triangle volume and area, the error of that grid, measured and stated
//! per case, and 0.5 % at 144 × 24; the curved surface (bent to the outward normals), 0.5 % at
//! 72 × 12.

use nalgebra::Vector3;
use softreach::nlp::solver::Outcome;
use softreach::workspace::boundary::{BoundaryPoint, PointKind, PointLabel, PointStart};
use softreach::workspace::rays::sweep;
use softreach::workspace::surface::{Surface, convex_hull};
use std::f64::consts::PI;

fn point(index: usize, ray: &softreach::workspace::rays::Ray, p: Vector3<f64>) -> BoundaryPoint {
    BoundaryPoint {
        index,
        kind: PointKind::Ray,
        label: PointLabel::Boundary,
        parent: ray.index,
        theta_z: ray.theta_z,
        theta_x: ray.theta_x,
        v: ray.v,
        p,
        u: vec![0.0],
        distance: (ray.v - p).norm(),
        status: Some(Outcome::Converged),
        iterations: 1,
        residual: 0.0,
        wall_seconds: 0.0,
        start: PointStart::Warm,
        self_contact: false,
    }
}

/// A sweep whose boundary point for direction d is `shape(d)`.
fn workspace(
    n_z: usize,
    n_x: usize,
    shape: impl Fn(Vector3<f64>) -> Vector3<f64>,
) -> Vec<BoundaryPoint> {
    let c = Vector3::new(0.01, -0.02, 0.15);
    sweep(c, 1.0, n_z, n_x)
        .iter()
        .map(|r| point(r.index, r, c + shape(r.dir)))
        .collect()
}

/// As [`workspace`], with each target moved onto the shape's outward normal `normal(p − c)` at
/// its point, as the closest-point solves of a real sweep leave them.
fn workspace_with_normals(
    n_z: usize,
    n_x: usize,
    shape: impl Fn(Vector3<f64>) -> Vector3<f64>,
    normal: impl Fn(Vector3<f64>) -> Vector3<f64>,
) -> Vec<BoundaryPoint> {
    let mut pts = workspace(n_z, n_x, shape);
    let c = Vector3::new(0.01, -0.02, 0.15);
    for p in &mut pts {
        p.v = p.p + normal(p.p - c).normalize() * 0.5;
        p.distance = 0.5;
    }
    pts
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b) / b
}

#[test]
fn sphere_volume_and_area() {
    let r: f64 = 0.05;
    let exact_v = 4.0 / 3.0 * PI * r.powi(3);
    let exact_a = 4.0 * PI * r * r;
    let s = Surface::build(&workspace(72, 12, |d| d * r)).unwrap();
    let st = &s.stats;
    assert!(
        st.closed && st.holes == 0 && st.folded_triangles == 0,
        "{st:?}"
    );
    assert_eq!((st.n_z, st.n_x), (72, 12));
    assert_eq!(st.vertices, 35 * 24 + 2);
    assert_eq!(st.triangles, 2 * 35 * 24);
    let (ev, ea) = (rel(st.volume, exact_v), rel(st.area, exact_a));
    eprintln!("sphere 72x12: volume {ev:.4e}, area {ea:.4e}");
    // Flat triangles through points on the sphere: -1.30 % volume, -0.66 % area at 72 x 12
    // (the 15° azimuth step dominates: a 24-gon has 1.1 % less area than its circle).
    assert!(ev < 0.0 && ev > -0.0135, "{ev}");
    assert!(ea < 0.0 && ea > -0.0070, "{ea}");
    // Hull of points on a sphere: the same polyhedron.
    assert!(rel(st.hull_volume.unwrap(), st.volume).abs() < 1e-9);
    // The surface bent to the outward normals (here the ray directions): within 0.5 %.
    let (cv, ca) = (rel(st.curved_volume, exact_v), rel(st.curved_area, exact_a));
    eprintln!("sphere 72x12 curved: volume {cv:.4e}, area {ca:.4e}");
    assert!(cv.abs() < 0.005 && ca.abs() < 0.005, "{cv} {ca}");
    // At 144 x 24 the errors are a quarter: within 0.5 %.
    let s = Surface::build(&workspace(144, 24, |d| d * r)).unwrap();
    let (ev, ea) = (rel(s.stats.volume, exact_v), rel(s.stats.area, exact_a));
    eprintln!("sphere 144x24: volume {ev:.4e}, area {ea:.4e}");
    assert!(ev.abs() < 0.005 && ea.abs() < 0.005, "{ev} {ea}");
    assert!((s.stats.volume_cm3 - s.stats.volume * 1e6).abs() < 1e-12);
}

#[test]
fn ellipsoid_volume_and_area() {
    let (a, b, c) = (0.03, 0.05, 0.08);
    let ell = |d: Vector3<f64>| Vector3::new(a * d.x, b * d.y, c * d.z);
    let exact_v = 4.0 / 3.0 * PI * a * b * c;
    let s = Surface::build(&workspace(72, 12, ell)).unwrap();
    // Reference area: Richardson extrapolation of two fine grids (the flat-triangle error
    // falls with the square of the step).
    let f1 = Surface::build(&workspace(144, 24, ell)).unwrap().stats;
    let f2 = Surface::build(&workspace(288, 48, ell)).unwrap().stats;
    let exact_a = (4.0 * f2.area - f1.area) / 3.0;
    assert!(
        s.stats.closed && s.stats.folded_triangles == 0,
        "{:?}",
        s.stats
    );
    let ev = rel(s.stats.volume, exact_v);
    assert!(rel((4.0 * f2.volume - f1.volume) / 3.0, exact_v).abs() < 1e-5);
    let ea = rel(s.stats.area, exact_a);
    eprintln!("ellipsoid 72x12: volume {ev:.4e}, area {ea:.4e}");
    assert!(ev < 0.0 && ev > -0.0135, "{ev}");
    // -1.33 % volume, -0.87 % area at 72 x 12.
    assert!(ea < 0.0 && ea > -0.0095, "{ea}");
    let s = Surface::build(&workspace(144, 24, ell)).unwrap();
    let (ev, ea) = (rel(s.stats.volume, exact_v), rel(s.stats.area, exact_a));
    assert!(ev.abs() < 0.005 && ea.abs() < 0.005, "{ev} {ea}");
    // With the targets on the outward normals, the curved surface at 72 x 12: within 0.5 %.
    let normal = |q: Vector3<f64>| Vector3::new(q.x / (a * a), q.y / (b * b), q.z / (c * c));
    let s = Surface::build(&workspace_with_normals(72, 12, ell, normal)).unwrap();
    assert_eq!(s.stats.folded_triangles, 0);
    assert!((s.stats.volume - fine_flat_72(ell)).abs() < 1e-15);
    let (cv, ca) = (
        rel(s.stats.curved_volume, exact_v),
        rel(s.stats.curved_area, exact_a),
    );
    eprintln!("ellipsoid 72x12 curved: volume {cv:.4e}, area {ca:.4e}");
    assert!(cv.abs() < 0.005 && ca.abs() < 0.005, "{cv} {ca}");
}

/// The flat volume at 72 x 12 (it does not depend on where the targets are).
fn fine_flat_72(shape: impl Fn(Vector3<f64>) -> Vector3<f64>) -> f64 {
    Surface::build(&workspace(72, 12, shape))
        .unwrap()
        .stats
        .volume
}

#[test]
fn cube_like_workspace_has_the_cube_as_hull() {
    // Each ray lands on a cube of side 2h centred on the centre: the ray's point on the cube.
    let h: f64 = 0.02;
    let cube = |d: Vector3<f64>| d * (h / d.amax());
    let s = Surface::build(&workspace(72, 12, cube)).unwrap();
    let hull = s.stats.hull_volume.unwrap();
    // The corners themselves are not on the grid: the hull is a little smaller than the cube.
    let exact = (2.0 * h).powi(3);
    eprintln!(
        "cube hull {:.4e} surface {:.4e}",
        rel(hull, exact),
        rel(s.stats.volume, exact)
    );
    assert!(rel(hull, exact) < 0.0 && rel(hull, exact) > -0.05, "{hull}");
    assert!(s.stats.volume <= hull * (1.0 + 1e-9));
    // With the corners added, the hull is the cube exactly.
    let c = Vector3::new(0.01, -0.02, 0.15);
    let mut pts: Vec<Vector3<f64>> = (0..8)
        .map(|i| {
            let sgn = |b: usize| if (i >> b) & 1 == 1 { h } else { -h };
            c + Vector3::new(sgn(0), sgn(1), sgn(2))
        })
        .collect();
    pts.extend_from_slice(&s.vertices);
    let hull = convex_hull(&pts).unwrap();
    assert!(rel(hull.volume, exact).abs() < 1e-12, "{}", hull.volume);
    assert!(rel(hull.area, 6.0 * (2.0 * h).powi(2)).abs() < 1e-12);
    assert!(hull.vertices >= 8);
}

#[test]
fn a_doctored_fold_is_counted() {
    let r: f64 = 0.05;
    let mut pts = workspace(72, 12, |d| d * r);
    let clean = Surface::build(&pts).unwrap().stats;
    // Swap two neighbouring rays' points (same circle, next θ_z): the strip between them
    // turns inside out, as where neighbouring rays land on different sheets.
    let k = 5 * 72 + 20;
    let (pk, pl) = (pts[k].p, pts[k + 1].p);
    pts[k].p = pl;
    pts[k + 1].p = pk;
    let s = Surface::build(&pts).unwrap();
    eprintln!(
        "folded {} of {}",
        s.stats.folded_triangles, s.stats.triangles
    );
    assert_eq!(clean.folded_triangles, 0);
    assert!(s.stats.folded_triangles >= 2, "{:?}", s.stats);
    assert!(s.stats.folded_area_fraction > 0.0);
    // Every folded triangle has a moved corner.
    for (t, _) in s.triangles.iter().zip(&s.folded).filter(|(_, f)| **f) {
        assert!(
            t.iter().any(|&v| s.rows[v] == k || s.rows[v] == k + 1),
            "{t:?}"
        );
    }
}

#[test]
fn failed_rays_leave_a_reported_hole_that_is_closed() {
    let r: f64 = 0.05;
    let mut pts = workspace(72, 12, |d| d * r);
    for k in [3 * 72 + 10, 3 * 72 + 11] {
        pts[k].label = PointLabel::Failed;
        pts[k].p = Vector3::repeat(f64::NAN);
    }
    let s = Surface::build(&pts).unwrap();
    let st = &s.stats;
    assert_eq!(st.failed_rays, vec![3 * 72 + 10, 3 * 72 + 11]);
    assert_eq!(st.holes, 1);
    assert!(st.patch_triangles > 0 && st.closed, "{st:?}");
    assert_eq!(st.vertices, 35 * 24);
    let exact = 4.0 / 3.0 * PI * r.powi(3);
    assert!(rel(st.volume, exact).abs() < 0.02);
    // A failed pole solve keeps the pole while another of its solves succeeded.
    let mut pts = workspace(72, 12, |d| d * r);
    pts[0].label = PointLabel::Failed;
    let s = Surface::build(&pts).unwrap();
    assert_eq!((s.stats.holes, s.stats.vertices), (0, 35 * 24 + 2));
}

#[test]
fn gap_points_are_inserted_on_their_edge() {
    let r: f64 = 0.05;
    let c = Vector3::new(0.01, -0.02, 0.15);
    let mut pts = workspace(72, 12, |d| d * r);
    let base = Surface::build(&pts).unwrap().stats;
    // A gap between rays 30 and 31 (one circle, neighbours in θ_z) with 3 points in a notch
    // below the chord (the closest points to targets on it), and one between the end of
    // circle 0 and the start of circle 1 (a ring edge).
    let mut add = |parent: usize, f: f64, depth: f64, label: PointLabel| {
        let (a, b) = (pts[parent - 1].p, pts[parent].p);
        let on = a + (b - a) * f;
        let mut g = pts[parent].clone();
        g.index = pts.len();
        g.kind = PointKind::Gap;
        g.label = label;
        g.v = on;
        g.p = c + (on - c) * depth;
        g.distance = (g.p - g.v).norm();
        pts.push(g);
    };
    for f in [0.25, 0.5, 0.75] {
        add(31, f, 0.99, PointLabel::Boundary);
    }
    add(72, 0.5, 0.99, PointLabel::Boundary);
    add(72, 0.75, 1.0, PointLabel::Interior);
    let s = Surface::build(&pts).unwrap();
    let st = &s.stats;
    assert_eq!(st.gap_points_inserted, 4);
    assert_eq!(st.interior_points, 1);
    assert_eq!(st.vertices, base.vertices + 4);
    // Each inserted point splits the two triangles beside its edge.
    assert_eq!(st.triangles, base.triangles + 2 * 4);
    assert!(st.closed && st.folded_triangles == 0, "{st:?}");
    // The notch takes volume away.
    assert!(st.volume < base.volume);
}

#[test]
fn too_coarse_or_foreign_grids_are_refused() {
    let e = Surface::build(&workspace(72, 1, |d| d))
        .unwrap_err()
        .to_string();
    assert!(e.contains("too coarse"), "{e}");
    let mut pts = workspace(8, 2, |d| d);
    pts[3].theta_z += 0.1;
    let e = Surface::build(&pts).unwrap_err().to_string();
    assert!(e.contains("not on the 8 x 2 grid"), "{e}");
}
