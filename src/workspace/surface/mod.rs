//! The workspace boundary as a closed surface, and the numbers people compare workspaces by:
//! enclosed volume, surface area, and the volume of the convex hull of the boundary points.
//!
//! # The grid
//! A ray's direction is `d = R_x(θ_x) R_z(θ_z) e_x = (cos θ_z, sin θ_z cos θ_x, sin θ_z sin θ_x)`
//! ([`rays`](super::rays)): seen from the pole `+x`, θ_z (folded into `[0, π]`) is the polar
//! angle and θ_x the azimuth, and the second half of each great circle (θ_z > π) is the other
//! half of the sphere: polar angle 2π − θ_z at azimuth θ_x + π. So the `n_z × n_x` sweep is a
//! latitude–longitude grid of `n_z/2 − 1` rings of `2 n_x` points each, plus the two poles
//! `±x` (θ_z = 0 and θ_z = π), which every great circle visits once.
//!
//! # The triangulation
//! - Each quad of the grid is split along its shorter diagonal (measured between the solved
//!   points), the caps are fans around the poles. Triangles are ordered so that their normals
//!   point outwards on the sphere of directions; a closed surface then has a positive volume.
//! - A pole gets one vertex: of the `n_x` solves of the same target, the one closest to it (the
//!   best local optimum); how far apart they are is [`SurfaceStats::pole_spread`].
//! - Gap points lie on the grid edge between the two rays whose jump they fill (a meridian edge
//!   within a great circle, or a ring edge at the turn between circles); those labelled
//!   `boundary` are inserted on that edge in the order they were solved, and the two triangles
//!   beside it become fans. Interior gap points (reachable targets, on the segment itself) and
//!   gaps whose ends are not neighbours on the grid (a failed ray between them) are left out
//!   and counted.
//! - Failed (or interior) rays are left out: the triangles around them are dropped and each
//!   hole that leaves (a loop of boundary edges) is closed by a fan over its rim, flagged in
//!   [`Surface::patch`] and counted in [`SurfaceStats::holes`], so volumes stay defined.
//! - A *folded* triangle faces inwards: its normal (in the order the direction sphere gives)
//!   points against the outward normals `v − p` of its corners (at a closest point p to a
//!   target v outside the workspace, `v − p` is the workspace's outward normal). On a convex
//!   workspace the closest-point map keeps orientation and nothing folds; where the boundary is
//!   non-convex neighbouring rays can land on different sheets and the surface turns back on
//!   itself. Folded triangles are kept (they subtract from the volume, as a winding-number
//!   volume does) and counted, never hidden.
//!
//! # Accuracy
//! Flat triangles through points on a curved surface cut corners: at 72 × 12 (polar steps of
//! 5°, azimuth steps of 15°) a sphere's inscribed surface has 1.33 % less volume and 0.66 %
//! less area than the sphere (`tests/inputs/surface.rs`); both errors fall with the square of the
//! step. The solves also give the workspace's outward normal at every point (`v − p`, the
//! direction from the closest point to its target), so [`SurfaceStats::curved_volume`] and
//! `curved_area` measure the surface bent to meet those normals (a cubic PN triangle per
//! triangle): within 0.1 % on the same sphere and on an ellipsoid. Where the workspace has
//! edges and corners (tensions at their bounds) or folds, the normals jump and those triangles
//! stay flat; the flat volume is the surface written to the files, and both are reported.

pub mod hull;

pub use hull::{Hull, convex_hull};

use super::boundary::{BoundaryPoint, PointKind, PointLabel};
use crate::error::{Error, Result};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::collections::{HashMap, HashSet};
use std::f64::consts::PI;

/// A triangulated boundary.
#[derive(Debug, Clone)]
pub struct Surface {
    /// Vertex positions (m).
    pub vertices: Vec<Vector3<f64>>,
    /// Row (index into the boundary points) each vertex comes from.
    pub rows: Vec<usize>,
    /// Triangles (indices into `vertices`), outward by the direction sphere's orientation.
    pub triangles: Vec<[usize; 3]>,
    /// Per triangle: true when it faces inwards (see the module docs).
    pub folded: Vec<bool>,
    /// Per triangle: true when it closes a hole left by failed points.
    pub patch: Vec<bool>,
    /// Counts and measures.
    pub stats: SurfaceStats,
}

/// What the triangulation did, and the numbers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SurfaceStats {
    /// Rays per great circle of the sweep.
    pub n_z: usize,
    /// Great circles of the sweep.
    pub n_x: usize,
    /// Vertices.
    pub vertices: usize,
    /// Triangles (patches included).
    pub triangles: usize,
    /// Gap points inserted on their grid edge.
    pub gap_points_inserted: usize,
    /// Boundary gap points left out (their gap's ends are not neighbours on the grid).
    pub gap_points_left_out: usize,
    /// Interior points (reachable targets) left out: they lie inside the workspace.
    pub interior_points: usize,
    /// Rows of the rays left out because they failed (their rows stay in `boundary.csv`); a
    /// pole keeps its vertex while any of its `n_x` solves succeeded.
    pub failed_rays: Vec<usize>,
    /// Holes the left-out rays opened, each closed by a fan over its rim.
    pub holes: usize,
    /// Triangles of those fans.
    pub patch_triangles: usize,
    /// Triangles that face inwards (see the module docs).
    pub folded_triangles: usize,
    /// Their share of the surface area.
    pub folded_area_fraction: f64,
    /// Largest distance between the pole solves of one pole and the point kept (m): `[+x, −x]`.
    pub pole_spread: [f64; 2],
    /// True when every edge is shared by exactly two triangles in opposite directions.
    pub closed: bool,
    /// Enclosed (signed) volume of the surface (m³).
    pub volume: f64,
    /// The same in cm³.
    pub volume_cm3: f64,
    /// Surface area (m²).
    pub area: f64,
    /// The same in cm².
    pub area_cm2: f64,
    /// Enclosed volume of the same surface bent to meet the workspace's outward normals
    /// `v − p` at its points ([`curved_measures`]): the estimate of the smooth workspace's
    /// volume, free of the flat triangles' corner cutting (m³).
    pub curved_volume: f64,
    /// The same in cm³.
    pub curved_volume_cm3: f64,
    /// Area of that curved surface (m²).
    pub curved_area: f64,
    /// Volume of the convex hull of the surface's vertices (m³), None when they are flat.
    pub hull_volume: Option<f64>,
    /// The same in cm³.
    pub hull_volume_cm3: Option<f64>,
    /// `volume / hull_volume`: 1 for a convex workspace, less the more non-convex it is.
    pub convexity: Option<f64>,
}

/// Flat pieces per edge of each curved patch in [`SurfaceStats::curved_volume`].
pub const CURVED_LEVEL: usize = 4;

/// cos 30°: a triangle is curved only where its corners' normals are within 30° of its own.
const SMOOTH_COS: f64 = 0.866_025_403_784_438_6;

/// A grid slot: ring `i` (1..=m) and azimuth `a` (0..2 n_x), or a pole.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Slot {
    North,
    South,
    Ring(usize, usize),
}

/// Where ray `(iz, ix)` of an `n_z × n_x` sweep sits on the grid.
fn slot(n_z: usize, n_x: usize, iz: usize, ix: usize) -> Slot {
    if iz == 0 {
        Slot::North
    } else if 2 * iz == n_z {
        Slot::South
    } else if 2 * iz < n_z {
        Slot::Ring(iz, ix)
    } else {
        Slot::Ring(n_z - iz, ix + n_x)
    }
}

/// Unit direction of a slot (pole `+x`), for orienting triangles.
fn slot_dir(n_z: usize, n_x: usize, s: Slot) -> Vector3<f64> {
    match s {
        Slot::North => Vector3::x(),
        Slot::South => -Vector3::x(),
        Slot::Ring(i, a) => {
            let (phi, psi) = (2.0 * PI * i as f64 / n_z as f64, PI * a as f64 / n_x as f64);
            Vector3::new(phi.cos(), phi.sin() * psi.cos(), phi.sin() * psi.sin())
        }
    }
}

/// The sweep's `(n_z, n_x)` and each ray row's `(iz, ix)`, recovered from the rays' angles.
/// `(row, iz, ix)` of each ray.
type RayCells = Vec<(usize, usize, usize)>;

fn grid_of(points: &[BoundaryPoint]) -> Result<(usize, usize, RayCells)> {
    let rays: Vec<&BoundaryPoint> = points.iter().filter(|p| p.kind == PointKind::Ray).collect();
    let mut tx: Vec<f64> = rays.iter().map(|p| p.theta_x).collect();
    tx.sort_by(f64::total_cmp);
    tx.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    let n_x = tx.len();
    if n_x == 0 || !rays.len().is_multiple_of(n_x) {
        return Err(Error::InvalidArgument(format!(
            "surface: {} ray rows over {n_x} great circles is not a full n_z x n_x sweep",
            rays.len()
        )));
    }
    let n_z = rays.len() / n_x;
    if n_z < 4 || n_x < 2 {
        return Err(Error::InvalidArgument(format!(
            "surface: a {n_z} x {n_x} sweep is too coarse to enclose a volume (needs n_z >= 4 \
             rays per circle and n_x >= 2 circles)"
        )));
    }
    let mut out = Vec::with_capacity(rays.len());
    let mut seen = HashSet::new();
    for p in &rays {
        let fz = p.theta_z * n_z as f64 / (2.0 * PI);
        let fx = p.theta_x * n_x as f64 / PI;
        let (iz, ix) = (fz.round(), fx.round());
        if (fz - iz).abs() > 1e-6 || (fx - ix).abs() > 1e-6 || iz < 0.0 || ix < 0.0 {
            return Err(Error::InvalidArgument(format!(
                "surface: row {}: theta_z = {}, theta_x = {} is not on the {n_z} x {n_x} grid",
                p.index, p.theta_z, p.theta_x
            )));
        }
        let (iz, ix) = (iz as usize % n_z, ix as usize);
        if ix >= n_x || !seen.insert((iz, ix)) {
            return Err(Error::InvalidArgument(format!(
                "surface: row {}: ray ({iz}, {ix}) is out of range or repeated",
                p.index
            )));
        }
        out.push((p.index, iz, ix));
    }
    Ok((n_z, n_x, out))
}

fn usable(p: &BoundaryPoint) -> bool {
    p.label == PointLabel::Boundary && p.p.iter().all(|c| c.is_finite())
}

impl Surface {
    /// Triangulate the boundary points of one sweep (every row of its `boundary.csv`, rays and
    /// gap points, in row order: `points[k].index == k`). Errors when the rays do not form an
    /// `n_z × n_x` sweep (n_z ≥ 4, n_x ≥ 2).
    pub fn build(points: &[BoundaryPoint]) -> Result<Surface> {
        if let Some((k, p)) = points.iter().enumerate().find(|(k, p)| p.index != *k) {
            return Err(Error::InvalidArgument(format!(
                "surface: row {k} has index {}: rows must be in index order",
                p.index
            )));
        }
        let (n_z, n_x, grid) = grid_of(points)?;
        let mut vertices = Vec::new();
        let mut rows = Vec::new();
        let mut vertex_of: HashMap<Slot, usize> = HashMap::new();
        let mut slot_of_row: HashMap<usize, Slot> = HashMap::new();
        let mut failed_rays = Vec::new();
        let mut poles: HashMap<Slot, Vec<usize>> = HashMap::new();
        for &(row, iz, ix) in &grid {
            let s = slot(n_z, n_x, iz, ix);
            slot_of_row.insert(row, s);
            let p = &points[row];
            if !usable(p) {
                failed_rays.push(row);
                continue;
            }
            match s {
                Slot::Ring(..) => {
                    vertex_of.insert(s, vertices.len());
                    vertices.push(p.p);
                    rows.push(row);
                }
                _ => poles.entry(s).or_default().push(row),
            }
        }
        let mut pole_spread = [0.0; 2];
        for (k, pole) in [Slot::North, Slot::South].into_iter().enumerate() {
            let Some(list) = poles.get(&pole) else {
                continue;
            };
            let best = *list
                .iter()
                .min_by(|&&a, &&b| points[a].distance.total_cmp(&points[b].distance))
                .expect("non-empty");
            pole_spread[k] = list
                .iter()
                .map(|&r| (points[r].p - points[best].p).norm())
                .fold(0.0, f64::max);
            vertex_of.insert(pole, vertices.len());
            vertices.push(points[best].p);
            rows.push(best);
        }
        failed_rays.sort_unstable();

        // Triangles of the grid in slot space, outward on the direction sphere.
        let m = (n_z - 1) / 2; // rings
        let na = 2 * n_x; // azimuths per ring
        let ring = |i: usize, a: usize| Slot::Ring(i, a % na);
        let mut slot_tris: Vec<[Slot; 3]> = Vec::new();
        let pos = |s: Slot| vertex_of.get(&s).map(|&v| vertices[v]);
        for a in 0..na {
            slot_tris.push([Slot::North, ring(1, a), ring(1, a + 1)]);
            if 2 * (n_z / 2) == n_z {
                slot_tris.push([Slot::South, ring(m, a + 1), ring(m, a)]);
            }
            for i in 1..m {
                let (q00, q01, q10, q11) = (
                    ring(i, a),
                    ring(i, a + 1),
                    ring(i + 1, a),
                    ring(i + 1, a + 1),
                );
                // The shorter diagonal between solved points; a missing corner decides for the
                // diagonal that keeps the other three as one triangle.
                let len = |s: Slot, t: Slot| match (pos(s), pos(t)) {
                    (Some(x), Some(y)) => (x - y).norm(),
                    _ => f64::INFINITY,
                };
                if len(q00, q11) <= len(q01, q10) {
                    slot_tris.push([q00, q10, q11]);
                    slot_tris.push([q00, q11, q01]);
                } else {
                    slot_tris.push([q00, q10, q01]);
                    slot_tris.push([q01, q10, q11]);
                }
            }
        }
        if 2 * (n_z / 2) != n_z {
            // Odd n_z: no ray at −x; the last ring is closed by a fan over itself.
            for a in 1..na - 1 {
                slot_tris.push([ring(m, 0), ring(m, a + 1), ring(m, a)]);
            }
        }
        for t in &mut slot_tris {
            let d: Vec<Vector3<f64>> = t.iter().map(|&s| slot_dir(n_z, n_x, s)).collect();
            if (d[1] - d[0])
                .cross(&(d[2] - d[0]))
                .dot(&(d[0] + d[1] + d[2]))
                < 0.0
            {
                t.swap(1, 2);
            }
        }

        // Gap points, per grid edge (keyed by its two slots, in the gap's a → b order).
        let mut edge_points: HashMap<(Slot, Slot), Vec<usize>> = HashMap::new();
        let (mut inserted, mut left_out, mut interior) = (0, 0, 0);
        let mut k = 0;
        while k < points.len() {
            let p = &points[k];
            if p.kind != PointKind::Gap {
                interior += usize::from(p.label == PointLabel::Interior);
                k += 1;
                continue;
            }
            // One gap: consecutive gap rows with the same parent (the ray b that closes it);
            // its other end a is the last boundary ray before b in visiting order.
            let start = k;
            while k < points.len()
                && points[k].kind == PointKind::Gap
                && points[k].parent == p.parent
            {
                k += 1;
            }
            let b = p.parent;
            let a = (0..b)
                .rev()
                .find(|&r| points[r].kind == PointKind::Ray && usable(&points[r]));
            let members: Vec<usize> = (start..k).filter(|&r| usable(&points[r])).collect();
            interior += (start..k)
                .filter(|&r| points[r].label == PointLabel::Interior)
                .count();
            let edge = a.and_then(|a| Some((*slot_of_row.get(&a)?, *slot_of_row.get(&b)?)));
            let on_grid =
                edge.filter(|&(sa, sb)| sa != sb && slot_tris.iter().any(|t| has_edge(t, sa, sb)));
            match on_grid {
                Some(e) if !members.is_empty() => {
                    let ids = members
                        .iter()
                        .map(|&r| {
                            vertices.push(points[r].p);
                            rows.push(r);
                            vertices.len() - 1
                        })
                        .collect();
                    inserted += members.len();
                    edge_points.insert(e, ids);
                }
                _ => left_out += members.len(),
            }
        }

        // Slot triangles to vertex polygons (gap points on their edges), fanned into triangles.
        let mut triangles = Vec::new();
        for t in &slot_tris {
            let Some(vs) = t
                .iter()
                .map(|s| vertex_of.get(s).copied())
                .collect::<Option<Vec<_>>>()
            else {
                continue;
            };
            // Each side with its inserted points, in the triangle's order.
            let side = |i: usize| -> Vec<usize> {
                let (s, e) = (t[i], t[(i + 1) % 3]);
                if let Some(g) = edge_points.get(&(s, e)) {
                    g.clone()
                } else if let Some(g) = edge_points.get(&(e, s)) {
                    g.iter().rev().copied().collect()
                } else {
                    Vec::new()
                }
            };
            let sides: [Vec<usize>; 3] = [side(0), side(1), side(2)];
            // Fan from the corner whose two sides carry the fewest inserted points (the one
            // opposite the subdivided side when only one is).
            let apex = (0..3)
                .min_by_key(|&c| sides[c].len() + sides[(c + 2) % 3].len())
                .expect("3 corners");
            let mut poly = Vec::new();
            for j in 0..3 {
                let c = (apex + j) % 3;
                poly.push(vs[c]);
                poly.extend_from_slice(&sides[c]);
            }
            for j in 1..poly.len() - 1 {
                triangles.push([poly[0], poly[j], poly[j + 1]]);
            }
        }
        let mut patch = vec![false; triangles.len()];

        // Holes: loops of edges used in one direction only; each closed by a fan over its rim.
        let directed: HashSet<(usize, usize)> = triangles
            .iter()
            .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
            .collect();
        let mut next: HashMap<usize, usize> = HashMap::new();
        for &(u, v) in &directed {
            if !directed.contains(&(v, u)) {
                next.insert(u, v);
            }
        }
        let mut holes = 0;
        while let Some(&start) = next.keys().min() {
            let mut rim = vec![start];
            let mut cur = next.remove(&start).expect("key");
            while cur != start {
                rim.push(cur);
                match next.remove(&cur) {
                    Some(n) => cur = n,
                    None => break,
                }
            }
            holes += 1;
            for j in 1..rim.len().saturating_sub(1) {
                triangles.push([rim[0], rim[j + 1], rim[j]]);
                patch.push(true);
            }
        }

        // Folds, and the measures.
        let outward: Vec<Vector3<f64>> = rows
            .iter()
            .map(|&r| {
                let d = points[r].v - points[r].p;
                d / d.norm().max(f64::MIN_POSITIVE)
            })
            .collect();
        let mut folded = vec![false; triangles.len()];
        let (mut area, mut folded_area) = (0.0, 0.0);
        for (t, f) in triangles.iter().zip(&mut folded) {
            let n = normal(&vertices, t);
            let a = n.norm() / 2.0;
            area += a;
            let reference = outward[t[0]] + outward[t[1]] + outward[t[2]];
            if a > 0.0 && n.dot(&reference) < 0.0 {
                *f = true;
                folded_area += a;
            }
        }
        let volume = enclosed_volume(&vertices, &triangles);
        let (curved_volume, curved_area) =
            curved_measures(&vertices, &outward, &triangles, CURVED_LEVEL);
        let closed = {
            let mut count: HashMap<(usize, usize), i64> = HashMap::new();
            for t in &triangles {
                for (u, v) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                    *count.entry((u.min(v), u.max(v))).or_default() += if u < v { 1 } else { -1 };
                }
            }
            !triangles.is_empty() && count.values().all(|&c| c == 0)
        };
        let hull = convex_hull(&vertices);
        let hull_volume = hull.map(|h| h.volume);
        let stats = SurfaceStats {
            n_z,
            n_x,
            vertices: vertices.len(),
            triangles: triangles.len(),
            gap_points_inserted: inserted,
            gap_points_left_out: left_out,
            interior_points: interior,
            failed_rays,
            holes,
            patch_triangles: patch.iter().filter(|&&p| p).count(),
            folded_triangles: folded.iter().filter(|&&f| f).count(),
            folded_area_fraction: if area > 0.0 { folded_area / area } else { 0.0 },
            pole_spread,
            closed,
            volume,
            volume_cm3: volume * 1e6,
            area,
            area_cm2: area * 1e4,
            curved_volume,
            curved_volume_cm3: curved_volume * 1e6,
            curved_area,
            hull_volume,
            hull_volume_cm3: hull_volume.map(|v| v * 1e6),
            convexity: hull_volume.filter(|&h| h > 0.0).map(|h| volume / h),
        };
        Ok(Surface {
            vertices,
            rows,
            triangles,
            folded,
            patch,
            stats,
        })
    }
}

fn has_edge(t: &[Slot; 3], a: Slot, b: Slot) -> bool {
    t.contains(&a) && t.contains(&b)
}

/// `(b − a) × (c − a)` of triangle `t`: twice its area, along its normal.
fn normal(v: &[Vector3<f64>], t: &[usize; 3]) -> Vector3<f64> {
    (v[t[1]] - v[t[0]]).cross(&(v[t[2]] - v[t[0]]))
}

/// Signed volume enclosed by closed oriented triangles, `Σ a · (b × c) / 6` about the
/// vertices' centroid (any origin gives the same for a closed surface; the centroid keeps
/// round-off small).
pub fn enclosed_volume(vertices: &[Vector3<f64>], triangles: &[[usize; 3]]) -> f64 {
    if vertices.is_empty() {
        return 0.0;
    }
    let o = vertices.iter().sum::<Vector3<f64>>() / vertices.len() as f64;
    triangles
        .iter()
        .map(|t| {
            let (a, b, c) = (vertices[t[0]] - o, vertices[t[1]] - o, vertices[t[2]] - o);
            a.dot(&b.cross(&c)) / 6.0
        })
        .sum()
}

/// Volume and area of the curved surface through the same points that also meets the
/// workspace's outward unit normals `normals` there (one cubic PN triangle per triangle,
/// Vlachos et al. 2001: positions and normals at the corners fix a cubic Bézier patch;
/// neighbouring patches share their curved edges, so the surface stays closed), measured on
/// `level`² flat pieces per patch. A triangle with a corner normal more than 30° off its own
/// normal stays flat (the workspace is not smooth there at the grid's scale; a curved edge
/// next to it then leaves a sliver, a small error of the estimate). Returns `(volume, area)`.
pub fn curved_measures(
    vertices: &[Vector3<f64>],
    normals: &[Vector3<f64>],
    triangles: &[[usize; 3]],
    level: usize,
) -> (f64, f64) {
    if vertices.is_empty() {
        return (0.0, 0.0);
    }
    let level = level.max(1);
    let o = vertices.iter().sum::<Vector3<f64>>() / vertices.len() as f64;
    let (mut volume, mut area) = (0.0, 0.0);
    for t in triangles {
        let p = [vertices[t[0]] - o, vertices[t[1]] - o, vertices[t[2]] - o];
        let n = [normals[t[0]], normals[t[1]], normals[t[2]]];
        let face = (p[1] - p[0]).cross(&(p[2] - p[0]));
        // Where a corner's normal is more than 30° off the face's (an edge or corner of the
        // workspace, a fold, a degenerate triangle), the surface is not smooth at this scale:
        // the flat triangle is kept.
        let smooth = face.norm() > 0.0
            && n.iter()
                .all(|m| m.dot(&face) > SMOOTH_COS * face.norm() * m.norm());
        if !smooth {
            volume += p[0].dot(&p[1].cross(&p[2])) / 6.0;
            area += face.norm() / 2.0;
            continue;
        }
        // Edge control point next to corner i towards corner j.
        let b = |i: usize, j: usize| (2.0 * p[i] + p[j] - n[i] * (p[j] - p[i]).dot(&n[i])) / 3.0;
        let (b210, b120, b021, b012, b102, b201) =
            (b(0, 1), b(1, 0), b(1, 2), b(2, 1), b(2, 0), b(0, 2));
        let e = (b210 + b120 + b021 + b012 + b102 + b201) / 6.0;
        let b111 = e + (e - (p[0] + p[1] + p[2]) / 3.0) / 2.0;
        let at = |u: f64, v: f64| {
            let w = 1.0 - u - v;
            p[0] * u.powi(3)
                + p[1] * v.powi(3)
                + p[2] * w.powi(3)
                + b210 * (3.0 * u * u * v)
                + b120 * (3.0 * u * v * v)
                + b021 * (3.0 * v * v * w)
                + b012 * (3.0 * v * w * w)
                + b102 * (3.0 * u * w * w)
                + b201 * (3.0 * u * u * w)
                + b111 * (6.0 * u * v * w)
        };
        // Row r of the barycentric grid (w = r / level) has level − r + 1 points.
        let k = level as f64;
        let mut rows: Vec<Vec<Vector3<f64>>> = Vec::with_capacity(level + 1);
        for r in 0..=level {
            rows.push(
                (0..=level - r)
                    .map(|c| at((level - r - c) as f64 / k, c as f64 / k))
                    .collect(),
            );
        }
        let mut piece = |a: Vector3<f64>, b: Vector3<f64>, c: Vector3<f64>| {
            volume += a.dot(&b.cross(&c)) / 6.0;
            area += (b - a).cross(&(c - a)).norm() / 2.0;
        };
        for r in 0..level {
            for c in 0..level - r {
                piece(rows[r][c], rows[r][c + 1], rows[r + 1][c]);
                if c + 1 < level - r {
                    piece(rows[r][c + 1], rows[r + 1][c + 1], rows[r + 1][c]);
                }
            }
        }
    }
    (volume, area)
}
