//! A built-in generator for a pneumatic trunk: the trunk's tapered solid with three closed
//! chambers along most of its length, at 0°, 120° and 240°.
//!
//! The cross-section is the unit disk cut into 12 sectors of 30° by four rings (see
//! [`ChamberedTrunkParams`]); a chamber is the annular sector between `chamber_inner` and
//! `chamber_outer` (fractions of the local radius) spanning the two sectors around its angle.
//! Between `chamber_start` and `chamber_end` the prisms over the chambers' cells are left out,
//! so each chamber is a closed hollow whose wall is an inner boundary component of the mesh:
//! side walls on the arcs and radii, a floor at `chamber_start` and a roof at `chamber_end`.
//! A scenario pressurizes it with `[[cavity]] inside = ...` at a point of
//! [`ChamberedTrunkParams::chamber_point`].

use super::RawMesh;
use super::generate::{MAX_NODES, positive, push_prism, ring_disk};
use nalgebra::Vector3;
/// Number of chambers, at `0°, 120°, 240°`.
pub const CHAMBERS: usize = 3;
/// Angular width of each chamber (degrees): two of the cross-section's 12 sectors.
pub const CHAMBER_WIDTH_DEG: f64 = 60.0;
/// Sectors of the cross-section (nodes on each of its three outer rings).
const SECTORS: usize = 12;

/// Geometry and resolution of the three-chamber trunk.
///
/// The outer shape is [`super::generate::TrunkParams`]'s: a solid along +z from `z = 0` to
/// `length` whose radius falls linearly from `base_radius` to `tip_radius`. Every
/// cross-section is the unit disk scaled to the local radius `r(z)`, triangulated with a centre
/// node and rings. With `subdivisions = 1`: 12 nodes each at `chamber_inner`, `chamber_outer`
/// and 1 (the surface), at angles `30° m`, the core a fan of 12 triangles: 37 nodes and 60
/// triangles per section. With `subdivisions = s`: core rings of `12 k` nodes at
/// `chamber_inner k / s` (k = 1..s), then `s` rings of `12 s` nodes across the chambers and `s`
/// across the outer wall: every cell split `s × s`. `chamber_cells = m` and `wall_cells = w`
/// set the rings across the chambers and the wall apart from `s` (the chambers' radial span
/// converges slowest: their walls bend under pressure and their corners are re-entrant). The triangulation is mirror-symmetric about
/// `y = 0` exactly (as the trunk's).
///
/// Chamber `k` (0, 1, 2) is centred on angle `120° k` and spans ±30° about it, from
/// `chamber_inner r(z)` to `chamber_outer r(z)`, for `chamber_start <= z <= chamber_end`: the
/// chambers taper with the trunk, so the walls keep their proportions. The wall between a
/// chamber and the surface is `(1 − chamber_outer) r(z)` thick; the septum between two chambers
/// spans 60°; the core inside the chambers has radius `chamber_inner r(z)`.
///
/// Layers: `layers` slabs in all, split between the solid base (`0..chamber_start`), the
/// chambered part and the solid tip (`chamber_end..length`), and graded within each part so
/// that `dz ∝ r(z)` as in the trunk; `chamber_start` and `chamber_end` are section heights
/// exactly. How the layers and rings are spread is [`Grading`]: by default
/// ([`Grading::Chambers`]) the base takes a sixth of the layers, the tip a twelfth, and the
/// layers of the chambered part and the rings across the chambers and the wall cluster
/// towards the chambers' floor, roof and walls, where the strain is singular
/// ([`ChamberedTrunkParams::section_heights`]). Each slab's prisms are split into 3
/// tetrahedra by the trunk's rule (conforming, mirror-symmetric).
///
/// With `[mesh] order = 2` the mid-edge nodes of an edge whose two ends lie at the same fraction
/// of the local radius go onto that circle (scaled to the local radius at the midpoint's height):
/// the outer surface, the chamber walls on arcs and the rings in between are round, not
/// 12-gons. `[mesh] refine` refines the cross-section (each level halves every edge).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChamberedTrunkParams {
    /// Length along +z (m), > 0.
    pub length: f64,
    /// Radius at `z = 0` (m), > 0.
    pub base_radius: f64,
    /// Radius at `z = length` (m), > 0.
    pub tip_radius: f64,
    /// Element layers along z, >= 3.
    pub layers: usize,
    /// In-plane subdivisions s, 1..=4: the cross-section has `12 s` sectors and `s` cells
    /// across the core's radius (and, unless given, across the chambers and the outer wall).
    pub subdivisions: usize,
    /// Cells across the chambers' radial span (the septa's length), 1..=8. `None`: `s`.
    #[serde(default)]
    pub chamber_cells: Option<usize>,
    /// Cells across the outer wall's thickness, 1..=8. `None`: `s`.
    #[serde(default)]
    pub wall_cells: Option<usize>,
    /// Inner wall of the chambers, as a fraction of the local radius, in (0, chamber_outer).
    pub chamber_inner: f64,
    /// Outer wall of the chambers, as a fraction of the local radius, in (chamber_inner, 1).
    pub chamber_outer: f64,
    /// Height of the chambers' floor (m), in (0, chamber_end).
    pub chamber_start: f64,
    /// Height of the chambers' roof (m), in (chamber_start, length).
    pub chamber_end: f64,
    /// How layers and rings are spread. Default [`Grading::Chambers`].
    #[serde(default)]
    pub grading: Grading,
}

/// How the three-chamber trunk's layers and cross-section rings are spread (`[mesh] grading`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Grading {
    /// `"chambers"` (the default): the base takes `max(1, round(layers / 6))` layers, the tip
    /// `max(1, round(layers / 12))`, the chambered part the rest; within the chambered part
    /// and across the chambers' and the wall's radial spans the cells shrink towards both
    /// ends, by the map `t ↦ t − b sin(2πt) / (2π)` with `b =` [`END_CLUSTERING`] of the even
    /// spacing (end cells `(1 − b) / (1 + b)`, a ninth, of the middle ones; less across a span
    /// of many thin rings, so that quadratic elements stay valid, see [`MAX_BULGE`]). The chambers'
    /// floor, roof and walls carry the strain's singular edges; on the shipped mesh this
    /// takes the tip at full pressure 1.4 % further than `"radius"` on as many DOFs, closer
    /// to the converged value (docs/pneumatic.md, "Mesh convergence").
    #[default]
    Chambers,
    /// `"radius"`: the layers split between base, chambers and tip in proportion to
    /// `∫ dz / r(z)` over each (at least one each), evenly spaced rings: the layout before
    /// grading existed, kept for the benchmarks measured on it.
    Radius,
}

/// The clustering `b` of [`Grading::Chambers`]: end cells are `(1 − b) / (1 + b)` of the
/// middle ones. Measured on the shipped mesh with one chamber at full pressure: for the
/// layers 0.5 and 0.9 move the tip 0.2 % less and 0.06 % more than 0.8, for the rings across
/// the chambers 0.1 % less and 0.02 % more (docs/notes/2026-12-25-graded-chambers.md).
pub const END_CLUSTERING: f64 = 0.8;

/// Quadratic elements keep a positive Jacobian only while a curved edge bulges by less than a
/// quarter of the cell's thickness towards the opposite node, and the rings' arcs between two
/// of the `12 s` sectors bulge by `ρ (1 − cos(π / (12 s)))` at radius fraction `ρ`. The
/// clustering of `cells` rings across a radial `span` (fractions of the local radius, its
/// outer end at `outer`) is [`END_CLUSTERING`] unless that would make the end cells thinner
/// than this bulge over [`MAX_BULGE`] (many cells across a span, few sectors); then the
/// largest `b` that keeps them so thick, or none.
fn ring_clustering(cells: usize, span: f64, outer: f64, subdivisions: usize) -> f64 {
    let n = cells as f64;
    let tau = 2.0 * std::f64::consts::PI;
    let slope = (tau / n).sin() / tau;
    if cells < 3 || slope <= 0.0 {
        // One cell or two: no inner ring moves (t = 1/2 is fixed).
        return END_CLUSTERING;
    }
    let bulge = outer * (1.0 - (std::f64::consts::PI / (SECTORS * subdivisions) as f64).cos());
    // The end cell's thickness span (1/n − b slope) must be at least bulge / MAX_BULGE.
    ((1.0 / n - bulge / (MAX_BULGE * span)) / slope).clamp(0.0, END_CLUSTERING)
}

/// The largest bulge of a ring's arc, as a fraction of the end cell's thickness, that
/// [`Grading::Chambers`] allows: 0.15. Measured on the three-chamber trunk's quadratic
/// meshes (the arc's bulge at the end cell's inner ring over its thickness): 0.19 builds,
/// 0.21 and 0.27 are refused as degenerate; a quarter is where a quadratic triangle with one
/// curved edge folds.
pub const MAX_BULGE: f64 = 0.15;

/// `t ↦ t − b sin(2πt) / (2π)` on [0, 1]: fixed ends and middle, slope `1 − b` at the ends
/// and `1 + b` in the middle.
fn cluster_ends(t: f64, b: f64) -> f64 {
    if t <= 0.0 || t >= 1.0 {
        return t;
    }
    let tau = 2.0 * std::f64::consts::PI;
    t - b * (tau * t).sin() / tau
}

impl Default for ChamberedTrunkParams {
    /// The paper trunk's outer shape (0.195 m, radius 0.013 → 0.005 m) with chambers from
    /// 0.35 r to 0.75 r between z = 0.01 m and z = 0.175 m, on 24 layers.
    fn default() -> Self {
        Self {
            length: 0.195,
            base_radius: 0.013,
            tip_radius: 0.005,
            layers: 24,
            subdivisions: 1,
            chamber_cells: None,
            wall_cells: None,
            chamber_inner: 0.35,
            chamber_outer: 0.75,
            chamber_start: 0.01,
            chamber_end: 0.175,
            grading: Grading::Chambers,
        }
    }
}

impl ChamberedTrunkParams {
    /// Check the parameters; the message names the bad one and says what is allowed.
    pub fn validate(&self) -> Result<(), String> {
        positive("length", self.length)?;
        positive("base_radius", self.base_radius)?;
        positive("tip_radius", self.tip_radius)?;
        if self.layers < 3 {
            return Err(format!(
                "layers must be at least 3 (base, chambers, tip), got {}",
                self.layers
            ));
        }
        if !(1..=4).contains(&self.subdivisions) {
            return Err(format!(
                "subdivisions must be 1, 2, 3 or 4, got {}",
                self.subdivisions
            ));
        }
        for (name, v) in [
            ("chamber_cells", self.chamber_cells),
            ("wall_cells", self.wall_cells),
        ] {
            if let Some(n) = v
                && !(1..=8).contains(&n)
            {
                return Err(format!("{name} must be 1 to 8, got {n}"));
            }
        }
        let (a, b) = (self.chamber_inner, self.chamber_outer);
        if !(a.is_finite() && 0.0 < a && a < 1.0) {
            return Err(format!(
                "chamber_inner is a fraction of the local radius, 0 < chamber_inner < 1, got {a}"
            ));
        }
        if !(b.is_finite() && a < b && b < 1.0) {
            return Err(format!(
                "chamber_outer is a fraction of the local radius, chamber_inner = {a} < \
                 chamber_outer < 1, got {b}"
            ));
        }
        let (z0, z1) = (self.chamber_start, self.chamber_end);
        if !(z0.is_finite() && 0.0 < z0 && z0 < self.length) {
            return Err(format!(
                "chamber_start is a height (m), 0 < chamber_start < length = {}, got {z0}",
                self.length
            ));
        }
        if !(z1.is_finite() && z0 < z1 && z1 < self.length) {
            return Err(format!(
                "chamber_end is a height (m), chamber_start = {z0} < chamber_end < length = {}, \
                 got {z1}",
                self.length
            ));
        }
        match self
            .layers
            .checked_add(1)
            .and_then(|l| l.checked_mul(self.nodes_per_section()))
        {
            Some(n) if n <= MAX_NODES => Ok(()),
            _ => Err(format!(
                "layers = {} gives more than {MAX_NODES} nodes; reduce it",
                self.layers
            )),
        }
    }

    /// Cells across the chambers (`chamber_cells`, default `subdivisions`).
    pub fn chamber_cells(&self) -> usize {
        self.chamber_cells.unwrap_or(self.subdivisions)
    }

    /// Cells across the outer wall (`wall_cells`, default `subdivisions`).
    pub fn wall_cells(&self) -> usize {
        self.wall_cells.unwrap_or(self.subdivisions)
    }

    /// Nodes per cross-section: `1 + 6 s (s + 1) + 12 s (m + w)` (m chamber cells, w wall
    /// cells; `1 + 6 s (s + 1) + 24 s²` when both are s).
    pub fn nodes_per_section(&self) -> usize {
        let s = self.subdivisions;
        1 + 6 * s * (s + 1) + 12 * s * (self.chamber_cells() + self.wall_cells())
    }

    /// Total tetrahedron count: `3 (12 s² + 24 s (m + w))` per solid layer, `36 s m` fewer per
    /// chambered one (`180 s²` and `144 s²` when m = w = s).
    pub fn n_tets(&self) -> usize {
        let [n0, n1, n2] = self.part_layers();
        let s = self.subdivisions;
        let (m, w) = (self.chamber_cells(), self.wall_cells());
        let solid = 12 * s * s + 24 * s * (m + w);
        3 * (solid * (n0 + n1 + n2) - 12 * s * m * n1)
    }

    /// Radius (m) at height `z` (m): linear from `base_radius` to `tip_radius`.
    pub fn radius_at(&self, z: f64) -> f64 {
        self.base_radius + (self.tip_radius - self.base_radius) * (z / self.length)
    }

    /// Angle (degrees) of chamber `k`'s centre line: `120 k`.
    pub fn chamber_angle_deg(k: usize) -> f64 {
        120.0 * k as f64
    }

    /// A point (m) inside chamber `k` (0, 1, 2) at height `z`: on its centre line, halfway
    /// between its inner and outer walls. Use it as a cavity's `inside` point.
    pub fn chamber_point(&self, k: usize, z: f64) -> [f64; 3] {
        let rho = 0.5 * (self.chamber_inner + self.chamber_outer) * self.radius_at(z);
        let a = Self::chamber_angle_deg(k).to_radians();
        [rho * a.cos(), rho * a.sin(), z]
    }

    /// Layers of the solid base, the chambered part and the solid tip (sum `layers`, at least
    /// one each): see [`Grading`].
    pub fn part_layers(&self) -> [usize; 3] {
        let n = self.layers;
        if self.grading == Grading::Chambers {
            let share = |d: usize| ((n as f64 / d as f64).round() as usize).max(1);
            let (base, tip) = (share(6), share(12));
            // `validate` ensures layers >= 3, so the chambered part keeps at least one.
            return [base, n.saturating_sub(base + tip).max(1), tip];
        }
        let s = |z: f64| self.stretch(z);
        let w = [
            s(self.chamber_start),
            s(self.chamber_end) - s(self.chamber_start),
            s(self.length) - s(self.chamber_end),
        ];
        let total: f64 = w.iter().sum();
        let mut k = w.map(|wi| ((wi / total * n as f64).round() as usize).max(1));
        // Make the sum exact by adjusting the chambered part (the longest), keeping >= 1.
        let sum: usize = k.iter().sum();
        if sum > n {
            k[1] = k[1].saturating_sub(sum - n).max(1);
        } else {
            k[1] += n - sum;
        }
        let sum: usize = k.iter().sum();
        if sum > n {
            // Only when the chambered part could not shrink further: take from the larger end.
            let j = if k[0] >= k[2] { 0 } else { 2 };
            k[j] -= sum - n;
        }
        k
    }

    /// `∫_0^z dz / r(z)`: the grading's measure of length.
    fn stretch(&self, z: f64) -> f64 {
        let (r0, r1, l) = (self.base_radius, self.tip_radius, self.length);
        if (r1 - r0).abs() <= 1e-12 * r0 {
            z / r0
        } else {
            l / (r1 - r0) * (self.radius_at(z) / r0).ln()
        }
    }

    /// Heights (m) of the `layers + 1` cross-sections, from 0 to `length`, with
    /// `chamber_start` and `chamber_end` among them exactly, graded `dz ∝ r(z)` in each part;
    /// with [`Grading::Chambers`] the chambered part's sections are clustered towards its
    /// ends: section `i` of `n` sits at the fraction `t − b sin(2πt) / (2π)`, `t = i / n`, of
    /// the part's `∫ dz / r` measure.
    pub fn section_heights(&self) -> Vec<f64> {
        let parts = self.part_layers();
        let ends = [
            (0.0, self.chamber_start),
            (self.chamber_start, self.chamber_end),
            (self.chamber_end, self.length),
        ];
        let mut z = vec![0.0];
        for (part, (&n, &(za, zb))) in parts.iter().zip(&ends).enumerate() {
            let (ra, rb) = (self.radius_at(za), self.radius_at(zb));
            let log_ratio = (rb / ra).ln();
            let denom = log_ratio.exp_m1();
            let clustered = self.grading == Grading::Chambers && part == 1;
            for i in 1..=n {
                let t = i as f64 / n as f64;
                let t = if clustered {
                    cluster_ends(t, END_CLUSTERING)
                } else {
                    t
                };
                z.push(if i == n {
                    zb
                } else if denom.abs() < 1e-14 {
                    za + (zb - za) * t
                } else {
                    za + (zb - za) * (log_ratio * t).exp_m1() / denom
                });
            }
        }
        z
    }

    /// Where a new node of the edge `x_a`–`x_b` goes (`mid` is the straight midpoint): when
    /// both ends lie at the same fraction `f` of the local radius, on the circle of radius
    /// `f r(z)` at the midpoint's height and angle; otherwise at the midpoint.
    pub fn surface_place(
        &self,
        xa: &Vector3<f64>,
        xb: &Vector3<f64>,
        mid: Vector3<f64>,
    ) -> Vector3<f64> {
        let fraction = |p: &Vector3<f64>| (p.x * p.x + p.y * p.y).sqrt() / self.radius_at(p.z);
        let (fa, fb) = (fraction(xa), fraction(xb));
        let rho = (mid.x * mid.x + mid.y * mid.y).sqrt();
        if (fa - fb).abs() > 1e-9 || fa < 1e-9 || rho == 0.0 {
            return mid;
        }
        let r = fa * self.radius_at(mid.z);
        Vector3::new(mid.x * r / rho, mid.y * r / rho, mid.z)
    }

    /// The chamber (0, 1, 2) whose cell a cross-section triangle with centroid `c` (unit disk)
    /// is, or None for a solid cell.
    fn chamber_of(&self, c: [f64; 2]) -> Option<usize> {
        let rho = (c[0] * c[0] + c[1] * c[1]).sqrt();
        if rho <= self.chamber_inner || rho >= self.chamber_outer {
            return None;
        }
        let angle = c[1].atan2(c[0]).to_degrees();
        (0..CHAMBERS).find(|&k| {
            let d = (angle - Self::chamber_angle_deg(k) + 540.0).rem_euclid(360.0) - 180.0;
            d.abs() < 0.5 * CHAMBER_WIDTH_DEG
        })
    }
}

/// Generate the three-chamber trunk described by `p` (see [`ChamberedTrunkParams`]).
///
/// Errors: a parameter out of range; the message names it.
pub fn chambered_trunk(p: &ChamberedTrunkParams) -> Result<RawMesh, String> {
    p.validate()?;
    let (a, b, n) = (p.chamber_inner, p.chamber_outer, p.subdivisions);
    let sectors = SECTORS * n;
    // The core: rings of 12, 24, ... nodes out to the chambers' inner wall (a fan of 12 for
    // s = 1); then m cells across the chambers and w across the outer wall, 12 s nodes each.
    let mut layout: Vec<(usize, f64)> = (1..=n)
        .map(|k| (SECTORS * k, a * k as f64 / n as f64))
        .collect();
    // With the default grading the rings across the chambers and the wall cluster towards
    // the chambers' walls and the surface.
    // (Each span's clustering once; 0 leaves the rings evenly spaced.)
    let (m, w) = (p.chamber_cells(), p.wall_cells());
    let clustering = |cells: usize, span: f64, outer: f64| match p.grading {
        Grading::Chambers => ring_clustering(cells, span, outer, n),
        Grading::Radius => 0.0,
    };
    let (bm, bw) = (clustering(m, b - a, b), clustering(w, 1.0 - b, 1.0));
    for j in 1..=m {
        layout.push((sectors, a + (b - a) * cluster_ends(j as f64 / m as f64, bm)));
    }
    for j in 1..=w {
        layout.push((
            sectors,
            if j == w {
                1.0
            } else {
                b + (1.0 - b) * cluster_ends(j as f64 / w as f64, bw)
            },
        ));
    }
    let disk = ring_disk(&layout);
    debug_assert_eq!(disk.points.len(), p.nodes_per_section());
    let nps = disk.points.len();
    let chamber: Vec<Option<usize>> = disk
        .triangles
        .iter()
        .map(|t| {
            let c = t.iter().fold([0.0; 2], |s, &i| {
                [
                    s[0] + disk.points[i][0] / 3.0,
                    s[1] + disk.points[i][1] / 3.0,
                ]
            });
            p.chamber_of(c)
        })
        .collect();
    debug_assert_eq!(
        chamber.iter().filter(|c| c.is_some()).count(),
        4 * n * m * CHAMBERS
    );
    let heights = p.section_heights();
    let mut nodes = Vec::with_capacity(heights.len() * nps);
    for &z in &heights {
        let r = p.radius_at(z);
        nodes.extend(disk.points.iter().map(|q| [r * q[0], r * q[1], z]));
    }
    let [n0, n1, _] = p.part_layers();
    let mut tets = Vec::with_capacity(p.n_tets());
    for layer in 0..heights.len() - 1 {
        let hollow = layer >= n0 && layer < n0 + n1;
        let (lo, hi) = (layer * nps, (layer + 1) * nps);
        for (tri, ch) in disk.triangles.iter().zip(&chamber) {
            if hollow && ch.is_some() {
                continue;
            }
            push_prism(&nodes, &mut tets, tri, &disk.keys, lo, hi);
        }
    }
    log::debug!(
        "chambered trunk mesh: {} nodes, {} tetrahedra ({} layers: {:?})",
        nodes.len(),
        tets.len(),
        p.layers,
        p.part_layers()
    );
    Ok(RawMesh {
        nodes,
        tets,
        ..Default::default()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::TetMesh;
    use crate::mesh::faces::{boundary_component_count, enclosing_component};
    use std::f64::consts::PI;

    #[test]
    fn sections_include_the_chamber_ends_and_grade_with_the_radius() {
        let p = ChamberedTrunkParams {
            grading: Grading::Radius,
            ..Default::default()
        };
        let z = p.section_heights();
        assert_eq!(z.len(), p.layers + 1);
        assert_eq!(z[0], 0.0);
        assert_eq!(*z.last().unwrap(), p.length);
        assert!(z.contains(&p.chamber_start) && z.contains(&p.chamber_end));
        assert!(z.windows(2).all(|w| w[1] > w[0]));
        // Within the chambered part, dz / r(z) is constant to first order.
        let [n0, n1, _] = p.part_layers();
        let ratio = |i: usize| (z[i + 1] - z[i]) / p.radius_at(0.5 * (z[i] + z[i + 1]));
        let (first, last) = (ratio(n0), ratio(n0 + n1 - 1));
        assert!((first / last - 1.0).abs() < 0.02, "{first} vs {last}");
    }

    #[test]
    fn the_default_grading_clusters_layers_and_rings_towards_the_chambers_ends_and_walls() {
        let p = ChamberedTrunkParams {
            subdivisions: 2,
            chamber_cells: Some(3),
            wall_cells: Some(3),
            ..Default::default()
        };
        assert_eq!(p.grading, Grading::Chambers);
        // 24 layers: a sixth in the base, a twelfth in the tip.
        assert_eq!(p.part_layers(), [4, 18, 2]);
        let z = p.section_heights();
        assert_eq!(z.len(), 25);
        assert!(z.contains(&p.chamber_start) && z.contains(&p.chamber_end));
        assert!(z.windows(2).all(|w| w[1] > w[0]));
        // In the chambered part, the layers' ∫ dz / r measure follows the slope of the map:
        // 1 − b at the ends, 1 + b in the middle (to first order in the layer's size).
        let measure = |i: usize| (z[i + 1] - z[i]) / p.radius_at(0.5 * (z[i] + z[i + 1]));
        let (first, middle, last) = (measure(4), measure(4 + 9), measure(4 + 17));
        let b = END_CLUSTERING;
        let ends = (1.0 - b) / (1.0 + b);
        assert!(
            first / middle < 1.5 * ends && first / middle > 0.5 * ends,
            "{first} {middle}"
        );
        assert!((first / last - 1.0).abs() < 0.02, "{first} vs {last}");
        // The rings across the chambers and the wall, from the mesh's nodes at the section
        // z = 0 along the x axis (angle 0): a, then m − 1 inner rings, b, then w − 1, 1.
        let raw = chambered_trunk(&p).unwrap();
        let r0 = p.base_radius;
        let mut radii: Vec<f64> = raw
            .nodes
            .iter()
            .filter(|x| x[2] == 0.0 && x[1] == 0.0 && x[0] >= 0.35 * r0 - 1e-12)
            .map(|x| x[0] / r0)
            .collect();
        radii.sort_by(f64::total_cmp);
        // Across the chambers the full clustering; across the wall, whose thin end cells
        // lie under the surface's arcs, a little less (MAX_BULGE).
        let (bc, bw) = (
            ring_clustering(3, 0.4, 0.75, 2),
            ring_clustering(3, 0.25, 1.0, 2),
        );
        assert_eq!(bc, b);
        assert!(bw < b && bw > 0.7, "{bw}");
        let expect = [
            0.35,
            0.35 + 0.4 * cluster_ends(1.0 / 3.0, bc),
            0.35 + 0.4 * cluster_ends(2.0 / 3.0, bc),
            0.75,
            0.75 + 0.25 * cluster_ends(1.0 / 3.0, bw),
            0.75 + 0.25 * cluster_ends(2.0 / 3.0, bw),
            1.0,
        ];
        assert_eq!(radii.len(), expect.len(), "{radii:?}");
        for (r, e) in radii.iter().zip(expect) {
            assert!((r - e).abs() < 1e-12, "{radii:?}");
        }
        // The end cells of each span are the narrower ones.
        assert!(radii[1] - radii[0] < radii[2] - radii[1]);
        assert!(radii[5] - radii[4] > radii[6] - radii[5]);
        // The same chambers and a conforming, mirror-symmetric mesh.
        three_chambers(p.clone());
        mirror_symmetric(p);
    }

    #[test]
    fn ring_clustering_eases_off_where_end_cells_would_be_thinner_than_their_arcs_bulge() {
        // Few cells, or many sectors: the full clustering.
        assert_eq!(ring_clustering(2, 0.4, 0.75, 1), END_CLUSTERING);
        assert_eq!(ring_clustering(4, 0.4, 0.75, 2), END_CLUSTERING);
        assert_eq!(ring_clustering(8, 0.4, 0.75, 4), END_CLUSTERING);
        // Otherwise the end cell is exactly bulge / MAX_BULGE thick, or none is clustered.
        for (cells, span, outer, s) in [(6, 0.4, 0.75, 2), (4, 0.25, 1.0, 2), (3, 0.4, 0.75, 1)] {
            let b = ring_clustering(cells, span, outer, s);
            let bulge = outer * (1.0 - (PI / (12 * s) as f64).cos());
            let end = span * cluster_ends(1.0 / cells as f64, b);
            assert!(b < END_CLUSTERING, "{cells} {span} {outer} {s}: {b}");
            if b > 0.0 {
                assert!(
                    (end * MAX_BULGE / bulge - 1.0).abs() < 1e-12,
                    "{b} {end} {bulge}"
                );
            } else {
                assert!(end * MAX_BULGE <= bulge * (1.0 + 1e-12));
            }
        }
        assert_eq!(ring_clustering(8, 0.25, 1.0, 1), 0.0);
    }

    #[test]
    fn three_closed_chambers_of_the_right_volume() {
        for subdivisions in [1, 2, 3] {
            three_chambers(ChamberedTrunkParams {
                subdivisions,
                layers: 12,
                ..Default::default()
            });
        }
        // Cells across the chambers and the wall apart from the sectors (the shipped
        // pneumatic trunk's 2, 3, 2 among them).
        for (s, m, w) in [(2, 3, 2), (1, 2, 1), (2, 1, 3)] {
            let p = ChamberedTrunkParams {
                subdivisions: s,
                chamber_cells: Some(m),
                wall_cells: Some(w),
                layers: 12,
                ..Default::default()
            };
            assert_eq!(
                p.nodes_per_section(),
                1 + 6 * s * (s + 1) + 12 * s * (m + w)
            );
            three_chambers(p);
        }
    }

    fn three_chambers(p: ChamberedTrunkParams) {
        let raw = chambered_trunk(&p).unwrap();
        assert_eq!(raw.tets.len(), p.n_tets());
        assert_eq!(raw.nodes.len(), (p.layers + 1) * p.nodes_per_section());
        let (mesh, report) = TetMesh::try_new(raw, 1.0, None).unwrap();
        assert!(report.reoriented.is_empty(), "{report:?}");
        // The outer boundary and three chamber walls.
        assert_eq!(boundary_component_count(&mesh), 4);
        let [n0, n1, _] = p.part_layers();
        let z = p.section_heights();
        let zm = 0.5 * (z[n0] + z[n0 + n1]);
        let mut found = Vec::new();
        for k in 0..CHAMBERS {
            let x = p.chamber_point(k, zm);
            let wall = enclosing_component(&mesh, &Vector3::from(x)).expect("a wall");
            found.push(wall.len());
            // Volume of the (polygonal) chamber: 4 triangles per layer of the quad cells.
            let mut v = 0.0;
            for f in &wall {
                let [a, b, c] = [f[0], f[1], f[2]].map(|i| mesh.nodes[i]);
                v += a.dot(&b.cross(&c)) / 6.0;
            }
            // Faces point out of the cavity (into the solid): Σ is the enclosed volume.
            // Exact: the chamber is the union of frusta of two quads (corner polygon), area of
            // the polygon section at unit radius × ∫ r(z)² dz between its ends.
            let quad = |r0: f64, r1: f64| {
                // 2 s sectors of 30° / s of the annulus, with straight chords.
                let n = 2.0 * p.subdivisions as f64;
                n * 0.5 * (PI / (3.0 * n)).sin() * (r1 * r1 - r0 * r0)
            };
            let area = quad(p.chamber_inner, p.chamber_outer);
            let (z0, z1) = (p.chamber_start, p.chamber_end);
            let (ra, rb) = (p.radius_at(z0), p.radius_at(z1));
            let int_r2 = (z1 - z0) * (ra * ra + ra * rb + rb * rb) / 3.0;
            let exact = area * int_r2;
            assert!(
                (v / exact - 1.0).abs() < 1e-9,
                "chamber {k}: {v} vs {exact}"
            );
        }
        // Mirror images: chambers 1 and 2 have the same number of faces.
        assert_eq!(found[1], found[2]);
    }

    #[test]
    fn mesh_is_exactly_mirror_symmetric() {
        for subdivisions in [1, 2] {
            mirror_symmetric(ChamberedTrunkParams {
                layers: 6,
                subdivisions,
                ..Default::default()
            });
        }
        mirror_symmetric(ChamberedTrunkParams {
            layers: 6,
            subdivisions: 2,
            chamber_cells: Some(3),
            wall_cells: Some(2),
            ..Default::default()
        });
    }

    fn mirror_symmetric(p: ChamberedTrunkParams) {
        let what = format!("subdivisions {}", p.subdivisions);
        crate::mesh::generate::tests::assert_mirror_symmetric(&chambered_trunk(&p).unwrap(), &what);
    }

    #[test]
    fn every_part_keeps_a_layer_and_the_layers_add_up() {
        for (layers, grading) in
            (3..40).flat_map(|n| [(n, Grading::Chambers), (n, Grading::Radius)])
        {
            for (start, end) in [(0.01, 0.175), (0.09, 0.1), (0.001, 0.194), (0.18, 0.19)] {
                let p = ChamberedTrunkParams {
                    layers,
                    chamber_start: start,
                    chamber_end: end,
                    grading,
                    ..Default::default()
                };
                let k = p.part_layers();
                assert_eq!(
                    k.iter().sum::<usize>(),
                    layers,
                    "{layers}, {start}..{end}: {k:?}"
                );
                assert!(k.iter().all(|&n| n >= 1), "{layers}, {start}..{end}: {k:?}");
            }
        }
    }

    #[test]
    fn bad_parameters_are_named() {
        let bad = |f: fn(&mut ChamberedTrunkParams)| {
            let mut p = ChamberedTrunkParams::default();
            f(&mut p);
            chambered_trunk(&p).unwrap_err()
        };
        assert!(bad(|p| p.chamber_outer = 1.0).contains("chamber_outer"));
        assert!(bad(|p| p.chamber_inner = 0.8).contains("chamber_inner"));
        assert!(bad(|p| p.chamber_end = 0.3).contains("chamber_end"));
        assert!(bad(|p| p.layers = 2).contains("layers"));
        assert!(bad(|p| p.subdivisions = 0).contains("subdivisions"));
        assert!(bad(|p| p.chamber_cells = Some(0)).starts_with("chamber_cells"));
        assert!(bad(|p| p.wall_cells = Some(9)).starts_with("wall_cells"));
    }
}
