//! Self-contact detection: does the deformed body pass through itself?
//!
//! The static model has no contact forces, so a soft robot bent far enough folds through its
//! own body (neighbouring disks of a trunk pressed into each other, a tip curled back into the
//! base) and the equilibrium is unphysical. This module finds such states after the fact:
//!
//! - [`BoundarySurface`] is the body's boundary, the faces that belong to one tetrahedron only,
//!   as flat triangles: a linear face is one triangle, a quadratic (6-node) face the four
//!   triangles of its corner and mid-edge nodes.
//! - [`BoundarySurface::check`] intersects every pair of those triangles that share no node,
//!   at deformed node positions. Triangles that share a node touch at rest by construction
//!   and are skipped; every other pair is disjoint at rest, so any intersection is the
//!   surface passing through itself. Candidate pairs come from a bounding-volume hierarchy
//!   (boxes split at the median centre of their widest axis) traversed against itself.
//! - The same check tells whether a given point (the effector) lies inside the deformed body
//!   away from where it started: inside a deformed tetrahedron (its corners) that shares no
//!   node with the effector's own element.
//!
//! A quadratic face is curved; its four flat triangles are its chordal approximation, within
//! O(h²) of the face. Intersections shallower than that can be missed or found spuriously, so
//! the check reports a fold, not a graze.

use crate::mesh::TetMesh;
use crate::mesh::faces::boundary_faces;
use nalgebra::Vector3;

/// The boundary of a tetrahedral mesh as flat triangles over its nodes.
#[derive(Debug, Clone)]
pub struct BoundarySurface {
    /// Triangles (node indices), outward oriented at rest.
    pub triangles: Vec<[usize; 3]>,
    /// For every triangle, the index of the boundary face it belongs to.
    pub face_of: Vec<usize>,
    /// Tetrahedra (corner nodes), for the point-inside test.
    tets: Vec<[usize; 4]>,
}

/// What [`BoundarySurface::check`] found.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SelfContact {
    /// Pairs of boundary triangles that intersect (each pair once).
    pub intersecting_pairs: usize,
    /// The first such pair found, as boundary-face indices.
    pub first_pair: Option<(usize, usize)>,
    /// The point given to the check lies inside the deformed body, in an element that does
    /// not touch the point's own element: the tip has entered the robot.
    pub point_inside: bool,
}

impl SelfContact {
    /// True when the body passes through itself or the point has entered it.
    pub fn any(&self) -> bool {
        self.intersecting_pairs > 0 || self.point_inside
    }
}

impl BoundarySurface {
    /// The boundary of `mesh`: faces of exactly one tetrahedron.
    pub fn new(mesh: &TetMesh) -> BoundarySurface {
        let mut triangles = Vec::new();
        let mut face_of = Vec::new();
        for (i, f) in boundary_faces(mesh, |_| true).iter().enumerate() {
            if let [p, q, r, pq, qr, rp] = f[..] {
                // A quadratic face as four flat triangles on its corner and mid-edge nodes.
                for tri in [[p, pq, rp], [q, qr, pq], [r, rp, qr], [pq, qr, rp]] {
                    triangles.push(tri);
                    face_of.push(i);
                }
            } else {
                triangles.push([f[0], f[1], f[2]]);
                face_of.push(i);
            }
        }
        BoundarySurface {
            triangles,
            face_of,
            tets: mesh.tets.clone(),
        }
    }

    /// Intersect the surface with itself at node positions `x`, and, when `point` is given
    /// as (its position, its own element), test whether it lies inside another part of the
    /// body.
    pub fn check(&self, x: &[Vector3<f64>], point: Option<(Vector3<f64>, usize)>) -> SelfContact {
        let boxes: Vec<Aabb> = self
            .triangles
            .iter()
            .map(|t| Aabb::of(&[x[t[0]], x[t[1]], x[t[2]]]))
            .collect();
        let tree = Bvh::new(&boxes);
        let mut found = SelfContact::default();
        tree.self_pairs(&boxes, |i, j| {
            let (t, s) = (&self.triangles[i], &self.triangles[j]);
            if t.iter().any(|a| s.contains(a)) {
                return;
            }
            let a = [x[t[0]], x[t[1]], x[t[2]]];
            let b = [x[s[0]], x[s[1]], x[s[2]]];
            if triangles_intersect(&a, &b) {
                found.intersecting_pairs += 1;
                let (fi, fj) = (self.face_of[i], self.face_of[j]);
                found.first_pair.get_or_insert((fi.min(fj), fi.max(fj)));
            }
        });
        if let Some((p, own)) = point {
            let own_nodes = self.tets.get(own).copied();
            found.point_inside = self.tets.iter().enumerate().any(|(e, t)| {
                if e == own || own_nodes.is_some_and(|o| t.iter().any(|n| o.contains(n))) {
                    return false;
                }
                Aabb::of(&t.map(|n| x[n])).contains(&p) && inside_tet(x, t, &p)
            });
        }
        found
    }
}

/// An axis-aligned box.
#[derive(Debug, Clone, Copy)]
struct Aabb {
    lo: Vector3<f64>,
    hi: Vector3<f64>,
}

impl Aabb {
    fn of(p: &[Vector3<f64>]) -> Aabb {
        let mut b = Aabb { lo: p[0], hi: p[0] };
        for q in &p[1..] {
            b.lo = b.lo.inf(q);
            b.hi = b.hi.sup(q);
        }
        b
    }

    fn merge(&self, o: &Aabb) -> Aabb {
        Aabb {
            lo: self.lo.inf(&o.lo),
            hi: self.hi.sup(&o.hi),
        }
    }

    fn overlaps(&self, o: &Aabb) -> bool {
        (0..3).all(|k| self.lo[k] <= o.hi[k] && o.lo[k] <= self.hi[k])
    }

    fn contains(&self, p: &Vector3<f64>) -> bool {
        (0..3).all(|k| self.lo[k] <= p[k] && p[k] <= self.hi[k])
    }
}

/// A bounding-volume hierarchy over boxes: nodes hold a box and either two children or a
/// short run of leaf indices.
struct Bvh {
    nodes: Vec<BvhNode>,
    order: Vec<usize>,
}

struct BvhNode {
    bounds: Aabb,
    /// Children (node indices) or, when `leaf`, a range of `order`.
    a: usize,
    b: usize,
    leaf: bool,
    /// Boxes under this node.
    size: usize,
}

const LEAF_SIZE: usize = 4;

impl Bvh {
    fn new(boxes: &[Aabb]) -> Bvh {
        let mut bvh = Bvh {
            nodes: Vec::with_capacity(2 * boxes.len() / LEAF_SIZE + 1),
            order: (0..boxes.len()).collect(),
        };
        if !boxes.is_empty() {
            let centres: Vec<[f64; 3]> = boxes
                .iter()
                .map(|b| [b.lo.x + b.hi.x, b.lo.y + b.hi.y, b.lo.z + b.hi.z])
                .collect();
            bvh.build(boxes, &centres, 0, boxes.len());
        }
        bvh
    }

    fn build(&mut self, boxes: &[Aabb], centres: &[[f64; 3]], start: usize, end: usize) -> usize {
        let id = self.nodes.len();
        if end - start <= LEAF_SIZE {
            let bounds = self.order[start + 1..end]
                .iter()
                .fold(boxes[self.order[start]], |b, &i| b.merge(&boxes[i]));
            self.nodes.push(BvhNode {
                bounds,
                a: start,
                b: end,
                leaf: true,
                size: end - start,
            });
            return id;
        }
        // Split at the median centre along the axis where the centres spread most.
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for &i in &self.order[start..end] {
            for k in 0..3 {
                lo[k] = lo[k].min(centres[i][k]);
                hi[k] = hi[k].max(centres[i][k]);
            }
        }
        let axis = (0..3)
            .max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])))
            .expect("three axes");
        let mid = (start + end) / 2;
        self.order[start..end].select_nth_unstable_by(mid - start, |&i, &j| {
            centres[i][axis].total_cmp(&centres[j][axis])
        });
        self.nodes.push(BvhNode {
            bounds: boxes[self.order[start]],
            a: 0,
            b: 0,
            leaf: false,
            size: end - start,
        });
        let a = self.build(boxes, centres, start, mid);
        let b = self.build(boxes, centres, mid, end);
        let bounds = self.nodes[a].bounds.merge(&self.nodes[b].bounds);
        let node = &mut self.nodes[id];
        node.bounds = bounds;
        node.a = a;
        node.b = b;
        id
    }

    /// Calls `f(i, j)` once for every pair of distinct boxes that overlap (a traversal of the
    /// tree against itself: a node with itself, then its two children against each other).
    fn self_pairs(&self, boxes: &[Aabb], mut f: impl FnMut(usize, usize)) {
        if self.nodes.is_empty() {
            return;
        }
        let mut stack = vec![(0usize, 0usize)];
        while let Some((a, b)) = stack.pop() {
            let (na, nb) = (&self.nodes[a], &self.nodes[b]);
            if a == b {
                if na.leaf {
                    let ids = &self.order[na.a..na.b];
                    for (k, &i) in ids.iter().enumerate() {
                        for &j in &ids[k + 1..] {
                            if boxes[i].overlaps(&boxes[j]) {
                                f(i, j);
                            }
                        }
                    }
                } else {
                    stack.push((na.a, na.a));
                    stack.push((na.b, na.b));
                    stack.push((na.a, na.b));
                }
                continue;
            }
            if !na.bounds.overlaps(&nb.bounds) {
                continue;
            }
            match (na.leaf, nb.leaf) {
                (true, true) => {
                    for &i in &self.order[na.a..na.b] {
                        for &j in &self.order[nb.a..nb.b] {
                            if boxes[i].overlaps(&boxes[j]) {
                                f(i, j);
                            }
                        }
                    }
                }
                // Split the inner node (the larger one when both are).
                (false, true) => {
                    stack.push((na.a, b));
                    stack.push((na.b, b));
                }
                (true, false) => {
                    stack.push((a, nb.a));
                    stack.push((a, nb.b));
                }
                (false, false) => {
                    if na.size >= nb.size {
                        stack.push((na.a, b));
                        stack.push((na.b, b));
                    } else {
                        stack.push((a, nb.a));
                        stack.push((a, nb.b));
                    }
                }
            }
        }
    }
}

/// Whether `p` lies inside the tetrahedron `t` (corner indices into `x`), boundary included.
fn inside_tet(x: &[Vector3<f64>], t: &[usize; 4], p: &Vector3<f64>) -> bool {
    let Some(inv) = crate::mesh::edge_matrix(x, t).try_inverse() else {
        return false;
    };
    let l = inv * (p - x[t[0]]);
    let l0 = 1.0 - l.x - l.y - l.z;
    l.x >= 0.0 && l.y >= 0.0 && l.z >= 0.0 && l0 >= 0.0
}

/// Whether two triangles intersect (share a point), for triangles that are not coplanar. The
/// separating-plane test: each triangle must straddle the other's plane, and then the two
/// segments in which they cut the line common to both planes must overlap. Coplanar pairs
/// (a measure-zero case for deformed surfaces) count as not intersecting.
pub fn triangles_intersect(a: &[Vector3<f64>; 3], b: &[Vector3<f64>; 3]) -> bool {
    let na = (a[1] - a[0]).cross(&(a[2] - a[0]));
    let nb = (b[1] - b[0]).cross(&(b[2] - b[0]));
    let db = b.map(|p| na.dot(&(p - a[0])));
    if strictly_one_side(&db) {
        return false;
    }
    let da = a.map(|p| nb.dot(&(p - b[0])));
    if strictly_one_side(&da) {
        return false;
    }
    let dir = na.cross(&nb);
    if dir.norm_squared() <= 1e-30 * na.norm_squared() * nb.norm_squared() {
        return false;
    }
    let (Some(ia), Some(ib)) = (interval(a, &da, &dir), interval(b, &db, &dir)) else {
        return false;
    };
    ia.0 <= ib.1 && ib.0 <= ia.1
}

fn strictly_one_side(d: &[f64; 3]) -> bool {
    (d[0] > 0.0 && d[1] > 0.0 && d[2] > 0.0) || (d[0] < 0.0 && d[1] < 0.0 && d[2] < 0.0)
}

/// The interval (along `dir`) in which triangle `t`, with signed distances `d` of its corners
/// to the other triangle's plane, meets that plane.
fn interval(t: &[Vector3<f64>; 3], d: &[f64; 3], dir: &Vector3<f64>) -> Option<(f64, f64)> {
    let proj = t.map(|p| dir.dot(&p));
    let mut pts = Vec::with_capacity(3);
    for i in 0..3 {
        let j = (i + 1) % 3;
        if d[i] == 0.0 {
            pts.push(proj[i]);
        }
        if (d[i] < 0.0 && d[j] > 0.0) || (d[i] > 0.0 && d[j] < 0.0) {
            let s = d[i] / (d[i] - d[j]);
            pts.push(proj[i] + s * (proj[j] - proj[i]));
        }
    }
    let lo = pts.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = pts.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (lo <= hi).then_some((lo, hi))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::RawMesh;

    fn v(x: f64, y: f64, z: f64) -> Vector3<f64> {
        Vector3::new(x, y, z)
    }

    #[test]
    fn crossing_triangles_intersect_and_apart_or_parallel_ones_do_not() {
        let a = [v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), v(0.0, 1.0, 0.0)];
        // Pierces a's interior.
        let b = [v(0.2, 0.2, -1.0), v(0.3, 0.2, 1.0), v(0.2, 0.3, 1.0)];
        assert!(triangles_intersect(&a, &b) && triangles_intersect(&b, &a));
        // Straddles a's plane but beside the triangle.
        let c = [v(2.0, 2.0, -1.0), v(2.1, 2.0, 1.0), v(2.0, 2.1, 1.0)];
        assert!(!triangles_intersect(&a, &c) && !triangles_intersect(&c, &a));
        // Above a's plane entirely.
        let d = a.map(|p| p + v(0.0, 0.0, 0.5));
        assert!(!triangles_intersect(&a, &d));
        // Edge through edge (an X in two planes).
        let e = [v(0.5, -0.5, 0.0), v(0.5, 0.5, 0.5), v(0.5, 0.5, -0.5)];
        assert!(triangles_intersect(&a, &e));
    }

    /// Two unit cubes of six tetrahedra each, side by side along x with a gap.
    fn two_blocks(gap: f64) -> TetMesh {
        let mut nodes = Vec::new();
        let mut tets = Vec::new();
        for b in 0..2 {
            let x0 = b as f64 * (1.0 + gap);
            let base = nodes.len();
            for k in 0..8 {
                nodes.push([
                    x0 + (k & 1) as f64,
                    ((k >> 1) & 1) as f64,
                    ((k >> 2) & 1) as f64,
                ]);
            }
            for t in [
                [0, 1, 3, 7],
                [0, 3, 2, 7],
                [0, 2, 6, 7],
                [0, 6, 4, 7],
                [0, 4, 5, 7],
                [0, 5, 1, 7],
            ] {
                tets.push(t.map(|i| base + i));
            }
        }
        let (m, _) = TetMesh::try_new(
            RawMesh {
                nodes,
                tets,
                ..Default::default()
            },
            1.0,
            None,
        )
        .expect("valid mesh");
        m
    }

    #[test]
    fn blocks_pushed_into_each_other_are_flagged_and_apart_they_are_not() {
        for mesh in [two_blocks(0.5), two_blocks(0.5).elevate(|_, _, m| m)] {
            let surf = BoundarySurface::new(&mesh);
            // 2 cubes x 6 faces x 2 triangles (x4 when quadratic).
            let per = if mesh.edge_nodes.is_empty() { 1 } else { 4 };
            assert_eq!(surf.triangles.len(), 24 * per);
            let rest = surf.check(&mesh.nodes, None);
            assert!(!rest.any(), "{rest:?}");
            // Move the second block 0.8 to -x: it overlaps the first by 0.3.
            let moved: Vec<Vector3<f64>> = mesh
                .nodes
                .iter()
                .map(|p| if p.x > 1.2 { p - v(0.8, 0.0, 0.0) } else { *p })
                .collect();
            let hit = surf.check(&moved, None);
            assert!(
                hit.intersecting_pairs > 0 && hit.first_pair.is_some(),
                "{hit:?}"
            );
            // A point of the second block (its element 6), moved into the first block.
            let p = v(0.9, 0.5, 0.5);
            assert!(surf.check(&moved, Some((p, 6))).point_inside);
            assert!(
                !surf
                    .check(&mesh.nodes, Some((v(2.0, 0.5, 0.5), 6)))
                    .point_inside
            );
        }
    }

    /// A strip 100 x 10 x 4 mm bent in its middle through a half turn of mid-surface radius R:
    /// its returning leg lies above the first with a gap of 2R − h. At R = 3 mm (gap 2 mm) the
    /// check finds nothing; at R = 1.5 mm (the legs overlap by 1 mm) it finds the surfaces
    /// crossing and the free end's top-surface point inside the first leg.
    #[test]
    fn a_strip_folded_onto_itself_is_flagged_and_a_clear_fold_is_not() {
        let (l, w, h) = (0.1, 0.01, 0.004);
        let raw = crate::mesh::generate::beam([l, w, h], [40, 2, 2]).unwrap();
        let (lin, _) = TetMesh::try_new(raw, 1.0, None).unwrap();
        for mesh in [lin.clone(), lin.elevate(|_, _, m| m)] {
            let surf = BoundarySurface::new(&mesh);
            let fold = |r: f64| -> Vec<Vector3<f64>> {
                let a = (l - std::f64::consts::PI * r) / 2.0;
                mesh.nodes
                    .iter()
                    .map(|p| {
                        let s = p.z - h / 2.0;
                        let arc = p.x - a;
                        if arc <= 0.0 {
                            *p
                        } else if arc <= std::f64::consts::PI * r {
                            let t = arc / r;
                            v(a + (r - s) * t.sin(), p.y, h / 2.0 + r - (r - s) * t.cos())
                        } else {
                            let back = arc - std::f64::consts::PI * r;
                            v(a - back, p.y, h / 2.0 + 2.0 * r - s)
                        }
                    })
                    .collect()
            };
            let tip = mesh
                .nodes
                .iter()
                .position(|p| (p - v(l, w / 2.0, h)).norm() < 1e-12)
                .expect("a node at the free end's top");
            let own = mesh.tets.iter().position(|t| t.contains(&tip)).unwrap();
            let clear = fold(0.003);
            let c = surf.check(&clear, Some((clear[tip], own)));
            assert!(!c.any(), "clear fold flagged: {c:?}");
            let through = fold(0.0015);
            let c = surf.check(&through, Some((through[tip], own)));
            assert!(c.intersecting_pairs > 0, "{c:?}");
            assert!(c.point_inside, "{c:?}");
        }
    }
}
