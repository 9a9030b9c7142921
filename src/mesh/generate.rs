//! Built-in mesh generators: a tapered solid cylinder ("trunk") and a box ("beam").
//!
//! Both return a [`RawMesh`] in metres whose tetrahedra are already positively oriented
//! (`det[x1-x0, x2-x0, x3-x0] > 0`) and conforming (every interior face is shared by exactly two
//! elements), so [`super::TetMesh::try_new`] reorients nothing and drops nothing.

use super::RawMesh;
use nalgebra::Vector3;
use std::f64::consts::PI;

/// Geometry and resolution of the trunk: a solid cylinder along +z from `z = 0` to
/// `z = length`, whose radius varies linearly from `base_radius` to `tip_radius`.
///
/// Each cross-section is the unit disk triangulated with `rings` concentric rings (ring `k` has
/// `6k` nodes on radius `k / rings`, plus the centre node), scaled to the local radius. The
/// disk has `1 + 3 rings (rings + 1)` nodes and `6 rings²` triangles; each of the `layers`
/// slabs between consecutive sections is a set of prisms split into 3 tetrahedra each, so the
/// mesh has `(layers + 1)(1 + 3 rings (rings + 1))` nodes and `18 rings² layers` tetrahedra.
///
/// Layer heights are graded with the local radius (`dz ∝ r(z)`, i.e. the section radii form a
/// geometric sequence), so every slab has the same height-to-width ratio and the elements keep
/// their shape along the taper; for a straight cylinder the layers are uniform.
///
/// Node numbering: section by section from `z = 0`, the centre first and then ring by ring, so
/// node 0 is the base centre and [`TrunkParams::tip_node`] the tip centre.
///
/// The mesh is mirror-symmetric about the plane `y = 0`, exactly (node coordinates bit for bit,
/// elements onto elements): the disk is triangulated on its upper half and mirrored, and the
/// prisms are split by an order of the nodes that mirror pairs share (see [`trunk`]). A robot
/// that is symmetric about that plane (the 3-tendon trunk with a tendon at 0°) then has an
/// exactly symmetric model: tensions mirrored give tip positions mirrored.
///
/// The outer boundary of each section is the inscribed regular `6 rings`-gon, so the mesh
/// volume is `sin(x)/x` times the frustum volume with `x = π / (3 rings)`: a relative deficit
/// of about `π² / (54 rings²)` (4.5 % at `rings = 2`, 2.0 % at `rings = 3`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrunkParams {
    /// Length along +z (m), > 0.
    pub length: f64,
    /// Radius at `z = 0` (m), > 0.
    pub base_radius: f64,
    /// Radius at `z = length` (m), > 0 (may exceed `base_radius`).
    pub tip_radius: f64,
    /// Number of element layers along z, >= 1.
    pub layers: usize,
    /// Number of concentric node rings per cross-section, >= 1.
    pub rings: usize,
}

impl Default for TrunkParams {
    /// The SOFA Trunk geometry: 0.195 m long, radius 0.013 m tapering to 0.005 m.
    ///
    /// `rings = 2, layers = 33`: 646 corner nodes and 2376 tetrahedra; as the default quadratic
    /// mesh (`[mesh] order = 2`) 4087 nodes, of which the 61 at `z = 0` are fixed: **12078 free
    /// DOFs**. It is the quadratic trunk with the fewest DOFs whose tip displacement along x at
    /// u = (30, 0, 0) and (100, 0, 0) N on the 3-tendon trunk is within 1 % of the
    /// mesh-converged value (Richardson extrapolation over 22/44/88 layers, plus the 2 → 3 ring
    /// correction): 31.51 mm against about 31.68 mm (−0.55 %) and 84.40 mm against about
    /// 85.15 mm (−0.89 %). 22 layers miss at 100 N (84.12 mm, −1.2 %); `rings = 1` misses at
    /// every layer count (31.16 mm at 30 N with 44 layers). The figures and the search are in
    /// `cargo bench --bench convergence` and the README. With `order = 1` the same parameters
    /// give linear tetrahedra (1881 free DOFs), which lock: about 40 % too stiff.
    ///
    /// Shape (corner tetrahedra): radius ratio min 0.643, mean 0.735; in-plane edge about
    /// `r(z) / 2`, layers about 1.4 times as tall as that.
    fn default() -> Self {
        Self {
            length: 0.195,
            base_radius: 0.013,
            tip_radius: 0.005,
            layers: 33,
            rings: 2,
        }
    }
}

/// Largest node count a generator will produce, to turn absurd inputs into an error instead of
/// an allocation failure.
pub(super) const MAX_NODES: usize = 50_000_000;

impl TrunkParams {
    /// Check the parameters; the message names the bad one and says what is allowed.
    pub fn validate(&self) -> Result<(), String> {
        positive("length", self.length)?;
        positive("base_radius", self.base_radius)?;
        positive("tip_radius", self.tip_radius)?;
        if self.layers < 1 {
            return Err("layers must be at least 1, got 0".into());
        }
        if self.rings < 1 {
            return Err("rings must be at least 1, got 0".into());
        }
        let n = self
            .rings
            .checked_add(1)
            .and_then(|v| v.checked_mul(self.rings))
            .and_then(|v| v.checked_mul(3))
            .and_then(|v| v.checked_add(1))
            .and_then(|v| v.checked_mul(self.layers.checked_add(1)?));
        match n {
            Some(n) if n <= MAX_NODES => Ok(()),
            _ => Err(format!(
                "layers = {} and rings = {} give more than {MAX_NODES} nodes; reduce them",
                self.layers, self.rings
            )),
        }
    }

    /// Nodes per cross-section, `1 + 3 rings (rings + 1)`.
    pub fn nodes_per_section(&self) -> usize {
        1 + 3 * self.rings * (self.rings + 1)
    }

    /// Total node count, `(layers + 1) * nodes_per_section()`.
    pub fn n_nodes(&self) -> usize {
        (self.layers + 1) * self.nodes_per_section()
    }

    /// Total tetrahedron count, `18 rings² layers`.
    pub fn n_tets(&self) -> usize {
        18 * self.rings * self.rings * self.layers
    }

    /// Index of the node on the axis at `z = length` (the default effector).
    pub fn tip_node(&self) -> usize {
        self.layers * self.nodes_per_section()
    }

    /// Radius (m) at height `z` (m): linear from `base_radius` to `tip_radius`.
    pub fn radius_at(&self, z: f64) -> f64 {
        self.base_radius + (self.tip_radius - self.base_radius) * (z / self.length)
    }

    /// Where the mid-edge node of the edge `x_a`–`x_b` goes on the quadratic trunk (`mid` is the
    /// straight midpoint): an edge on the lateral surface (both ends on it) gets its node on
    /// the true surface, the cone `r = radius_at(z)` at the midpoint's height and angle, so
    /// the quadratic mesh follows the round cross-section instead of its `6 rings`-gon. Every
    /// other node stays at the midpoint.
    pub fn surface_place(
        &self,
        xa: &Vector3<f64>,
        xb: &Vector3<f64>,
        mid: Vector3<f64>,
    ) -> Vector3<f64> {
        let on_surface = |p: &Vector3<f64>| {
            let r = self.radius_at(p.z);
            ((p.x * p.x + p.y * p.y).sqrt() - r).abs() <= 1e-9 * r
        };
        let rho = (mid.x * mid.x + mid.y * mid.y).sqrt();
        if !(on_surface(xa) && on_surface(xb)) || rho == 0.0 {
            return mid;
        }
        let r = self.radius_at(mid.z);
        Vector3::new(mid.x * r / rho, mid.y * r / rho, mid.z)
    }

    /// Heights (m) of the `layers + 1` cross-sections, graded so that `dz ∝ r(z)`:
    /// `r(z_i) = R (r / R)^(i / layers)`. Shape (layers + 1,), from 0 to `length` exactly.
    pub fn section_heights(&self) -> Vec<f64> {
        let n = self.layers;
        let log_ratio = (self.tip_radius / self.base_radius).ln();
        let denom = log_ratio.exp_m1();
        (0..=n)
            .map(|i| {
                if i == 0 {
                    0.0
                } else if i == n {
                    self.length
                } else if denom == 0.0 {
                    self.length * i as f64 / n as f64
                } else {
                    // z_i / L = (1 - (r/R)^(i/n)) / (1 - r/R), written with exp_m1 so it stays
                    // accurate as r -> R.
                    self.length * (log_ratio * i as f64 / n as f64).exp_m1() / denom
                }
            })
            .collect()
    }
}

pub(super) fn positive(name: &str, v: f64) -> Result<(), String> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(format!(
            "{name} must be a positive finite length in m, got {v}"
        ))
    }
}

/// The unit disk with `rings` concentric rings: ring `k` has `6k` nodes at radius `k / rings`,
/// at angles `2π m / (6k)`, after the centre node (see [`ring_disk`]).
fn unit_disk(rings: usize) -> Disk {
    let layout: Vec<(usize, f64)> = (1..=rings)
        .map(|k| (6 * k, k as f64 / rings as f64))
        .collect();
    ring_disk(&layout)
}

/// A disk of concentric rings around a centre node: ring `k` (1-based) has `layout[k-1].0`
/// nodes (an even count) at radius `layout[k-1].1`, at angles `2π m / n`. Triangles are
/// counter-clockwise. Also, per node, its key `(ring, min(m, n − m))`, which a node shares only
/// with its mirror image about `y = 0`.
///
/// The triangulation is mirror-symmetric about `y = 0`: each annulus is stitched on its upper
/// half (angles 0 to π, both rings' nodes at 0 and π included, so no edge crosses the axis) and
/// the triangles are mirrored; the lower half's node coordinates are the upper half's with `y`
/// negated, so the symmetry is exact in floating point.
pub(super) fn ring_disk(layout: &[(usize, f64)]) -> Disk {
    let mut pts = vec![[0.0, 0.0]];
    let mut keys = vec![(0, 0)];
    // mirror[i]: the node at i's mirror image.
    let mut mirror = vec![0];
    let mut tris = Vec::new();
    let mut inner: Vec<usize> = vec![0];
    for (k, &(n, r)) in layout.iter().enumerate() {
        let k = k + 1;
        debug_assert!(n >= 2 && n % 2 == 0);
        let start = pts.len();
        for m in 0..n {
            // sin π is not 0 in floating point: the node at π is placed on the axis.
            let p = if 2 * m == n {
                [-r, 0.0]
            } else if 2 * m < n {
                let a = 2.0 * PI * m as f64 / n as f64;
                [r * a.cos(), r * a.sin()]
            } else {
                let q = pts[start + n - m];
                [q[0], -q[1]]
            };
            pts.push(p);
            keys.push((k, m.min(n - m)));
            mirror.push(start + (n - m) % n);
        }
        let outer: Vec<usize> = (start..start + n).collect();
        // The upper halves of both rings, from angle 0 to π (the centre alone for k = 1).
        let first = tris.len();
        stitch_chains(
            &pts,
            &inner[..=inner.len() / 2],
            &outer[..=n / 2],
            &mut tris,
        );
        for t in first..tris.len() {
            let mirrored = tris[t].map(|v| mirror[v]);
            tris.push(mirrored);
        }
        inner = outer;
    }
    for t in &mut tris {
        let [a, b, c] = t.map(|i| pts[i]);
        if (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]) < 0.0 {
            t.swap(1, 2);
        }
    }
    Disk {
        points: pts,
        triangles: tris,
        keys,
    }
}

/// A triangulated disk ([`ring_disk`]).
pub(super) struct Disk {
    pub(super) points: Vec<[f64; 2]>,
    /// Counter-clockwise triangles.
    pub(super) triangles: Vec<[usize; 3]>,
    /// Per node `(ring, min(m, n − m))`: the prism split's node order.
    pub(super) keys: Vec<(usize, usize)>,
}

/// Triangulate the strip between two chains of nodes (both ordered by angle, from a common
/// start angle to a common end angle) by walking along them and always adding the shorter of
/// the two possible new edges. A one-node inner chain (the centre) gives a fan.
fn stitch_chains(pts: &[[f64; 2]], inner: &[usize], outer: &[usize], tris: &mut Vec<[usize; 3]>) {
    let dist2 = |a: usize, b: usize| {
        let (p, q) = (pts[a], pts[b]);
        (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)
    };
    let (li, lo) = (inner.len(), outer.len());
    let (mut i, mut j) = (0, 0);
    while i + 1 < li || j + 1 < lo {
        let advance_inner = if j + 1 == lo {
            true
        } else if i + 1 == li {
            false
        } else {
            // Ties (symmetric positions) go to the outer chain so the result is deterministic.
            dist2(inner[i + 1], outer[j]) < dist2(inner[i], outer[j + 1]) * (1.0 - 1e-9)
        };
        if advance_inner {
            tris.push([inner[i], outer[j], inner[i + 1]]);
            i += 1;
        } else {
            tris.push([inner[i], outer[j], outer[j + 1]]);
            j += 1;
        }
    }
}

fn signed_volume6(p: &[[f64; 3]], t: &[usize; 4]) -> f64 {
    let d = |k: usize, c: usize| p[t[k]][c] - p[t[0]][c];
    d(1, 0) * (d(2, 1) * d(3, 2) - d(2, 2) * d(3, 1))
        - d(1, 1) * (d(2, 0) * d(3, 2) - d(2, 2) * d(3, 0))
        + d(1, 2) * (d(2, 0) * d(3, 1) - d(2, 1) * d(3, 0))
}

/// Push the prism over the disk triangle `tri` between the sections whose first nodes are
/// `lo` and `hi`, as 3 positively oriented tetrahedra: with `a < b < c` in the order of
/// `keys`, `[a b c c'] [a b c' b'] [a b' c' a']` (see [`trunk`] for why neighbours agree).
pub(super) fn push_prism(
    nodes: &[[f64; 3]],
    tets: &mut Vec<[usize; 4]>,
    tri: &[usize; 3],
    keys: &[(usize, usize)],
    lo: usize,
    hi: usize,
) {
    let mut s = *tri;
    s.sort_unstable_by_key(|&j| keys[j]);
    let [a, b, c] = s.map(|j| lo + j);
    let [a1, b1, c1] = s.map(|j| hi + j);
    push_oriented(nodes, tets, [a, b, c, c1]);
    push_oriented(nodes, tets, [a, b, c1, b1]);
    push_oriented(nodes, tets, [a, b1, c1, a1]);
}

/// Push `t` with positive orientation.
fn push_oriented(nodes: &[[f64; 3]], tets: &mut Vec<[usize; 4]>, mut t: [usize; 4]) {
    if signed_volume6(nodes, &t) < 0.0 {
        t.swap(2, 3);
    }
    tets.push(t);
}

/// Generate the trunk mesh described by `p` (see [`TrunkParams`]).
///
/// Each prism `(a, b, c) × (a', b', c')` with `a < b < c` in the disk's node order (by ring,
/// then by the angle's distance from 0, which a node shares only with its mirror image, never
/// with a neighbour) is split as `[a b c c'] [a b c' b'] [a b' c' a']`: every quad face is cut
/// by the diagonal through its lowest node in that order, a rule that depends only on the face,
/// so neighbouring prisms agree, and that maps onto itself under the mirror `y → −y`.
///
/// Errors: a non-positive or non-finite length or radius, `layers` or `rings` of 0, or a mesh
/// that would exceed 50 million nodes; the message names the parameter.
pub fn trunk(p: &TrunkParams) -> Result<RawMesh, String> {
    p.validate()?;
    let Disk {
        points: disk,
        triangles: tris,
        keys,
    } = unit_disk(p.rings);
    let nps = disk.len();
    debug_assert_eq!(nps, p.nodes_per_section());
    let mut nodes = Vec::with_capacity(p.n_nodes());
    for z in p.section_heights() {
        let r = p.radius_at(z);
        nodes.extend(disk.iter().map(|q| [r * q[0], r * q[1], z]));
    }
    let mut tets = Vec::with_capacity(p.n_tets());
    for layer in 0..p.layers {
        let (lo, hi) = (layer * nps, (layer + 1) * nps);
        for tri in &tris {
            push_prism(&nodes, &mut tets, tri, &keys, lo, hi);
        }
    }
    log::debug!(
        "trunk mesh: {} nodes, {} tetrahedra ({} layers, {} rings)",
        nodes.len(),
        tets.len(),
        p.layers,
        p.rings
    );
    Ok(RawMesh {
        nodes,
        tets,
        ..Default::default()
    })
}

/// Generate the box `[0, size[0]] × [0, size[1]] × [0, size[2]]` (m) with `cells[d]` hexahedra
/// along axis `d`, each split into 6 tetrahedra around its main diagonal (the Kuhn split: one
/// tetrahedron per order in which the axes are stepped). Every square face is then cut along
/// its diagonal through the corner of lowest coordinates, so neighbouring hexahedra agree.
///
/// Node `(i, j, k)` has index `i + (cells[0] + 1) (j + (cells[1] + 1) k)`. The mesh has
/// `Π (cells[d] + 1)` nodes and `6 Π cells[d]` tetrahedra.
///
/// Errors: a non-positive or non-finite size, a cell count of 0, or more than 50 million nodes;
/// the message names the component.
pub fn beam(size: [f64; 3], cells: [usize; 3]) -> Result<RawMesh, String> {
    for (d, &s) in size.iter().enumerate() {
        positive(&format!("size[{d}]"), s)?;
    }
    if let Some(d) = cells.iter().position(|&c| c == 0) {
        return Err(format!("cells[{d}] must be at least 1, got 0"));
    }
    let n_nodes = cells
        .iter()
        .try_fold(1usize, |acc, &c| acc.checked_mul(c.checked_add(1)?))
        .filter(|&n| n <= MAX_NODES)
        .ok_or_else(|| {
            format!("cells = {cells:?} give more than {MAX_NODES} nodes; reduce them")
        })?;
    let coord = |d: usize, i: usize| {
        if i == cells[d] {
            size[d]
        } else {
            size[d] * i as f64 / cells[d] as f64
        }
    };
    let [nx, ny, nz] = cells;
    let id = |i: usize, j: usize, k: usize| i + (nx + 1) * (j + (ny + 1) * k);
    let mut nodes = Vec::with_capacity(n_nodes);
    for k in 0..=nz {
        for j in 0..=ny {
            for i in 0..=nx {
                nodes.push([coord(0, i), coord(1, j), coord(2, k)]);
            }
        }
    }
    const AXIS_ORDERS: [[usize; 3]; 6] = [
        [0, 1, 2],
        [0, 2, 1],
        [1, 0, 2],
        [1, 2, 0],
        [2, 0, 1],
        [2, 1, 0],
    ];
    let mut tets = Vec::with_capacity(6 * nx * ny * nz);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                for order in AXIS_ORDERS {
                    let mut c = [i, j, k];
                    let mut t = [id(i, j, k), 0, 0, 0];
                    for (step, &axis) in order.iter().enumerate() {
                        c[axis] += 1;
                        t[step + 1] = id(c[0], c[1], c[2]);
                    }
                    push_oriented(&nodes, &mut tets, t);
                }
            }
        }
    }
    Ok(RawMesh {
        nodes,
        tets,
        ..Default::default()
    })
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::mesh::TetMesh;
    use crate::mesh::quality::quality_stats;
    use std::collections::HashMap;

    /// Every node's mirror image (y negated) is a node, bit for bit, and every tetrahedron's
    /// mirror image is a tetrahedron; `what` names the mesh in the failure message.
    pub(in crate::mesh) fn assert_mirror_symmetric(raw: &RawMesh, what: &str) {
        let key = |x: &[f64; 3]| x.map(|c| (c + 0.0).to_bits());
        let index: HashMap<[u64; 3], usize> = raw
            .nodes
            .iter()
            .enumerate()
            .map(|(i, x)| (key(x), i))
            .collect();
        assert_eq!(index.len(), raw.nodes.len(), "{what}: repeated nodes");
        let mirror: Vec<usize> = raw
            .nodes
            .iter()
            .map(|x| {
                *index
                    .get(&key(&[x[0], -x[1], x[2]]))
                    .unwrap_or_else(|| panic!("{what}: no mirror of node {x:?}"))
            })
            .collect();
        let sorted = |t: [usize; 4]| {
            let mut t = t;
            t.sort_unstable();
            t
        };
        let tets: std::collections::HashSet<[usize; 4]> =
            raw.tets.iter().map(|&t| sorted(t)).collect();
        for t in &raw.tets {
            assert!(
                tets.contains(&sorted(t.map(|i| mirror[i]))),
                "{what}: tetrahedron {t:?} has no mirror image"
            );
        }
    }

    fn mesh(raw: RawMesh) -> TetMesh {
        let (m, report) = TetMesh::try_new(raw, 1.0, None).unwrap();
        assert!(report.reoriented.is_empty(), "{report:?}");
        assert_eq!(report.dropped_nodes, 0);
        m
    }

    /// Faces (sorted node triples) with the number of elements that use them.
    fn face_counts(tets: &[[usize; 4]]) -> HashMap<[usize; 3], usize> {
        let mut faces = HashMap::new();
        for t in tets {
            for skip in 0..4 {
                let mut f = [0; 3];
                let mut n = 0;
                for (a, &v) in t.iter().enumerate() {
                    if a != skip {
                        f[n] = v;
                        n += 1;
                    }
                }
                f.sort_unstable();
                *faces.entry(f).or_insert(0) += 1;
            }
        }
        faces
    }

    fn polygon_frustum_volume(p: &TrunkParams) -> f64 {
        let n = 6.0 * p.rings as f64;
        let area_factor = 0.5 * n * (2.0 * PI / n).sin();
        let (r0, r1) = (p.base_radius, p.tip_radius);
        area_factor * p.length * (r0 * r0 + r0 * r1 + r1 * r1) / 3.0
    }

    fn frustum_volume(p: &TrunkParams) -> f64 {
        let (r0, r1) = (p.base_radius, p.tip_radius);
        PI * p.length * (r0 * r0 + r0 * r1 + r1 * r1) / 3.0
    }

    #[test]
    fn unit_disk_tiles_the_polygon() {
        for rings in 1..=6 {
            let Disk {
                points: pts,
                triangles: tris,
                ..
            } = unit_disk(rings);
            assert_eq!(pts.len(), 1 + 3 * rings * (rings + 1));
            assert_eq!(tris.len(), 6 * rings * rings);
            let mut area = 0.0;
            for t in &tris {
                let [a, b, c] = t.map(|i| pts[i]);
                let a2 = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
                assert!(a2 > 0.0, "rings {rings}: inverted triangle {t:?}");
                area += 0.5 * a2;
            }
            let n = 6.0 * rings as f64;
            let exact = 0.5 * n * (2.0 * PI / n).sin();
            assert!(
                (area - exact).abs() < 1e-13,
                "rings {rings}: {area} vs {exact}"
            );
        }
    }

    #[test]
    fn trunk_is_exactly_mirror_symmetric() {
        for (layers, rings) in [(2, 1), (3, 2), (2, 3), (1, 5)] {
            let p = TrunkParams {
                layers,
                rings,
                ..TrunkParams::default()
            };
            assert_mirror_symmetric(&trunk(&p).unwrap(), &format!("{layers} x {rings}"));
        }
    }

    #[test]
    fn trunk_counts_match_formulas() {
        for (layers, rings) in [(1, 1), (3, 2), (5, 3), (2, 4)] {
            let p = TrunkParams {
                layers,
                rings,
                ..TrunkParams::default()
            };
            let raw = trunk(&p).unwrap();
            assert_eq!(
                raw.nodes.len(),
                (layers + 1) * (1 + 3 * rings * (rings + 1))
            );
            assert_eq!(raw.nodes.len(), p.n_nodes());
            assert_eq!(raw.tets.len(), 18 * rings * rings * layers);
            assert_eq!(raw.tets.len(), p.n_tets());
            assert_eq!(raw.nodes[0], [0.0, 0.0, 0.0]);
            assert_eq!(raw.nodes[p.tip_node()], [0.0, 0.0, p.length]);
            mesh(raw);
        }
    }

    #[test]
    fn trunk_sections_are_graded_with_radius() {
        let p = TrunkParams::default();
        let z = p.section_heights();
        assert_eq!(z.len(), p.layers + 1);
        assert_eq!((z[0], z[p.layers]), (0.0, p.length));
        let ratios: Vec<f64> = z
            .windows(2)
            .map(|w| (w[1] - w[0]) / p.radius_at(w[0]))
            .collect();
        for r in &ratios {
            assert!((r - ratios[0]).abs() < 1e-12 * ratios[0], "{ratios:?}");
        }
        // A straight cylinder gets uniform layers.
        let c = TrunkParams {
            tip_radius: p.base_radius,
            ..p
        };
        for (i, zi) in c.section_heights().iter().enumerate() {
            assert!((zi - c.length * i as f64 / c.layers as f64).abs() < 1e-15);
        }
    }

    #[test]
    fn trunk_volume_is_the_polygonal_frustum_and_converges() {
        let mut last_err = f64::INFINITY;
        for rings in [1, 2, 4, 8, 16] {
            let p = TrunkParams {
                rings,
                layers: 7,
                ..TrunkParams::default()
            };
            let m = mesh(trunk(&p).unwrap());
            let v = m.volume();
            let poly = polygon_frustum_volume(&p);
            assert!(
                (v - poly).abs() < 1e-12 * poly,
                "rings {rings}: {v} vs {poly}"
            );
            let err = (frustum_volume(&p) - v) / frustum_volume(&p);
            let bound = PI * PI / (54.0 * (rings * rings) as f64);
            println!(
                "rings {rings:2}: relative volume deficit {err:.3e} (pi^2/(54 rings^2) = {bound:.3e})"
            );
            assert!(err > 0.0 && err <= bound, "rings {rings}: {err} vs {bound}");
            // Second order in the ring spacing (the first step is not yet asymptotic).
            assert!(err < last_err / 3.8, "rings {rings}: {err} vs {last_err}");
            last_err = err;
        }
        // Tip wider than base is allowed.
        let p = TrunkParams {
            base_radius: 0.005,
            tip_radius: 0.013,
            ..TrunkParams::default()
        };
        let v = mesh(trunk(&p).unwrap()).volume();
        assert!((v - polygon_frustum_volume(&p)).abs() < 1e-12 * v);
    }

    #[test]
    fn trunk_is_conforming_with_boundary_on_the_surface() {
        for (layers, rings) in [(1, 1), (4, 2), (3, 3), (2, 5)] {
            let p = TrunkParams {
                layers,
                rings,
                ..TrunkParams::default()
            };
            let raw = trunk(&p).unwrap();
            for t in &raw.tets {
                assert!(signed_volume6(&raw.nodes, t) > 0.0, "{t:?}");
            }
            let on_lateral = |v: usize| {
                let [x, y, z] = raw.nodes[v];
                ((x * x + y * y).sqrt() - p.radius_at(z)).abs() < 1e-12 * p.base_radius
            };
            let on_cap = |f: &[usize; 3], z: f64| f.iter().all(|&v| raw.nodes[v][2] == z);
            let faces = face_counts(&raw.tets);
            let mut boundary = 0;
            for (f, &count) in &faces {
                assert!(count <= 2, "face {f:?} is shared by {count} elements");
                if count == 1 {
                    boundary += 1;
                    assert!(
                        f.iter().all(|&v| on_lateral(v)) || on_cap(f, 0.0) || on_cap(f, p.length),
                        "boundary face {f:?} is inside the trunk"
                    );
                }
            }
            // Two caps of 6 rings² triangles, and 2 triangles per outer segment per layer.
            assert_eq!(boundary, 2 * 6 * rings * rings + 2 * 6 * rings * layers);
        }
    }

    #[test]
    fn default_trunk_figures() {
        let p = TrunkParams::default();
        let m = mesh(trunk(&p).unwrap());
        let fixed = m.nodes.iter().filter(|x| x.z == 0.0).count();
        assert_eq!(fixed, p.nodes_per_section());
        let free_dofs = 3 * (m.n_nodes() - fixed);
        let q = quality_stats(&m);
        println!(
            "default trunk: {} nodes, {} fixed, {} free DOFs, {} tets, quality min {:.3} mean {:.3} max {:.3}, edges {:.2e}..{:.2e} m",
            m.n_nodes(),
            fixed,
            free_dofs,
            m.n_tets(),
            q.min,
            q.mean,
            q.max,
            q.min_edge,
            q.max_edge
        );
        assert_eq!(free_dofs, 1881);
        let quadratic = m.elevate(|a, b, mid| p.surface_place(a, b, mid));
        assert_eq!(3 * (quadratic.n_nodes() - 61), 12078);
        assert!(q.min > 0.64 && q.mean > 0.73, "{q:?}");
    }

    #[test]
    fn beam_volume_counts_and_conformity() {
        let size = [0.3, 0.02, 0.05];
        let cells = [7, 2, 3];
        let raw = beam(size, cells).unwrap();
        assert_eq!(raw.nodes.len(), 8 * 3 * 4);
        assert_eq!(raw.tets.len(), 6 * 7 * 2 * 3);
        assert_eq!(raw.nodes.last().unwrap(), &size);
        let faces = face_counts(&raw.tets);
        let mut boundary = 0;
        for (f, &count) in &faces {
            assert!(count <= 2);
            if count == 1 {
                boundary += 1;
                let on_side = (0..3).any(|d| {
                    f.iter().all(|&v| raw.nodes[v][d] == 0.0)
                        || f.iter().all(|&v| raw.nodes[v][d] == size[d])
                });
                assert!(on_side, "boundary face {f:?} is inside the box");
            }
        }
        assert_eq!(boundary, 4 * (7 * 2 + 2 * 3 + 7 * 3));
        let m = mesh(raw);
        let exact = size[0] * size[1] * size[2];
        assert!((m.volume() - exact).abs() < 1e-14 * exact);
        let q = quality_stats(&m);
        assert!(q.min > 0.3, "{q:?}");
    }

    #[test]
    fn bad_parameters_are_rejected_by_name() {
        let d = TrunkParams::default();
        let cases = [
            (
                TrunkParams {
                    length: 0.0,
                    ..d.clone()
                },
                "length",
            ),
            (
                TrunkParams {
                    length: f64::NAN,
                    ..d.clone()
                },
                "length",
            ),
            (
                TrunkParams {
                    base_radius: -0.01,
                    ..d.clone()
                },
                "base_radius",
            ),
            (
                TrunkParams {
                    tip_radius: 0.0,
                    ..d.clone()
                },
                "tip_radius",
            ),
            (
                TrunkParams {
                    tip_radius: f64::INFINITY,
                    ..d.clone()
                },
                "tip_radius",
            ),
            (
                TrunkParams {
                    layers: 0,
                    ..d.clone()
                },
                "layers",
            ),
            (
                TrunkParams {
                    rings: 0,
                    ..d.clone()
                },
                "rings",
            ),
            (
                TrunkParams {
                    rings: 100_000,
                    ..d.clone()
                },
                "rings",
            ),
            (
                TrunkParams {
                    layers: usize::MAX,
                    ..d.clone()
                },
                "layers",
            ),
            (
                TrunkParams {
                    rings: usize::MAX,
                    ..d.clone()
                },
                "rings",
            ),
        ];
        for (p, name) in cases {
            let e = trunk(&p).unwrap_err();
            assert!(
                e.starts_with(name) || e.contains(&format!("{name} =")),
                "{name}: {e}"
            );
        }
        let e = beam([1.0, -1.0, 1.0], [1, 1, 1]).unwrap_err();
        assert!(e.contains("size[1]") && e.contains("-1"), "{e}");
        let e = beam([1.0, 1.0, 1.0], [1, 1, 0]).unwrap_err();
        assert!(e.contains("cells[2]"), "{e}");
        let e = beam([1.0, 1.0, 1.0], [usize::MAX, 1, 1]).unwrap_err();
        assert!(e.contains("nodes"), "{e}");
    }

    #[test]
    fn trunk_params_serde_round_trip() {
        let p = TrunkParams::default();
        let s = serde_json::to_string(&p).unwrap();
        assert_eq!(serde_json::from_str::<TrunkParams>(&s).unwrap(), p);
        assert!(serde_json::from_str::<TrunkParams>(r#"{"length":1}"#).is_err());
    }
}
