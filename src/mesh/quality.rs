//! Element shape quality, for reporting meshes and choosing generator resolutions.

use nalgebra::Vector3;

/// Per-element shape quality in (0, 1]: the normalized radius ratio `3 r_in / r_circ`, which is
/// 1 for the regular tetrahedron and tends to 0 for slivers, needles and caps. Invariant under
/// translation, rotation, uniform scaling and the node order; 0 for a degenerate element.
///
/// With `B = [x1-x0, x2-x0, x3-x0]`, `r_in = |det B| / (2 S)` (`S` the total face area) and
/// `r_circ = |o| / (2 |det B|)` where `o = |b|²(c×d) + |c|²(d×b) + |d|²(b×c)` for the columns
/// `b, c, d` of `B`, so `3 r_in / r_circ = 3 det(B)² / (S |o|)`, free of divisions by the volume.
pub fn radius_ratio(pts: &[Vector3<f64>], t: &[usize; 4]) -> f64 {
    let x = t.map(|i| pts[i]);
    let (b, c, d) = (x[1] - x[0], x[2] - x[0], x[3] - x[0]);
    let det = b.dot(&c.cross(&d));
    let o = c.cross(&d) * b.norm_squared()
        + d.cross(&b) * c.norm_squared()
        + b.cross(&c) * d.norm_squared();
    let face_area2 =
        |p: Vector3<f64>, q: Vector3<f64>, r: Vector3<f64>| (q - p).cross(&(r - p)).norm();
    // Twice the total face area.
    let s2 = face_area2(x[1], x[2], x[3])
        + face_area2(x[0], x[2], x[3])
        + face_area2(x[0], x[1], x[3])
        + face_area2(x[0], x[1], x[2]);
    let q = 6.0 * det * det / (s2 * o.norm());
    if q.is_finite() { q.min(1.0) } else { 0.0 }
}

/// Summary of element quality and edge lengths over a mesh.
#[derive(Debug, Clone, serde::Serialize)]
pub struct QualityStats {
    /// Smallest radius ratio.
    pub min: f64,
    /// Mean radius ratio.
    pub mean: f64,
    /// Largest radius ratio.
    pub max: f64,
    /// Element with the smallest radius ratio (first one on ties).
    pub worst_element: usize,
    /// Shortest element edge (m).
    pub min_edge: f64,
    /// Longest element edge (m).
    pub max_edge: f64,
}

/// Radius-ratio statistics ([`radius_ratio`]) and edge-length range of `mesh`. All fields are 0
/// for a mesh without elements.
pub fn quality_stats(mesh: &super::TetMesh) -> QualityStats {
    let mut s = QualityStats {
        min: f64::INFINITY,
        mean: 0.0,
        max: 0.0,
        worst_element: 0,
        min_edge: f64::INFINITY,
        max_edge: 0.0,
    };
    if mesh.tets.is_empty() {
        s.min = 0.0;
        s.min_edge = 0.0;
        return s;
    }
    let mut sum = 0.0;
    for (e, t) in mesh.tets.iter().enumerate() {
        let q = radius_ratio(&mesh.nodes, t);
        sum += q;
        if q < s.min {
            s.min = q;
            s.worst_element = e;
        }
        s.max = s.max.max(q);
        for a in 0..4 {
            for b in a + 1..4 {
                let h = (mesh.nodes[t[a]] - mesh.nodes[t[b]]).norm();
                s.min_edge = s.min_edge.min(h);
                s.max_edge = s.max_edge.max(h);
            }
        }
    }
    s.mean = sum / mesh.tets.len() as f64;
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::TetMesh;

    fn regular() -> Vec<Vector3<f64>> {
        vec![
            Vector3::new(1.0, 1.0, 1.0),
            Vector3::new(1.0, -1.0, -1.0),
            Vector3::new(-1.0, 1.0, -1.0),
            Vector3::new(-1.0, -1.0, 1.0),
        ]
    }

    #[test]
    fn regular_tetrahedron_has_quality_one() {
        let p = regular();
        assert!((radius_ratio(&p, &[0, 1, 2, 3]) - 1.0).abs() < 1e-12);
        // Node order (and hence orientation) does not matter.
        assert!((radius_ratio(&p, &[1, 0, 2, 3]) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn right_corner_tetrahedron_matches_closed_form() {
        // Unit right-corner tet: r_in = 1 / (3 + sqrt 3), r_circ = sqrt 3 / 2.
        let p = vec![Vector3::zeros(), Vector3::x(), Vector3::y(), Vector3::z()];
        let expected = 3.0 / (3.0 + 3f64.sqrt()) / (3f64.sqrt() / 2.0);
        assert!((radius_ratio(&p, &[0, 1, 2, 3]) - expected).abs() < 1e-14);
    }

    #[test]
    fn slivers_and_degenerate_elements_score_near_zero() {
        // A square with its diagonals lifted by eps: all edges comparable, volume ~ eps.
        let eps = 1e-6;
        let p = vec![
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1.0, 1.0, 0.0),
            Vector3::new(1.0, 0.0, eps),
            Vector3::new(0.0, 1.0, eps),
        ];
        let q = radius_ratio(&p, &[0, 1, 2, 3]);
        assert!(q > 0.0 && q < 1e-5, "{q}");
        let flat = vec![
            Vector3::zeros(),
            Vector3::x(),
            Vector3::y(),
            Vector3::new(1.0, 1.0, 0.0),
        ];
        assert_eq!(radius_ratio(&flat, &[0, 1, 2, 3]), 0.0);
        let collapsed = vec![Vector3::zeros(); 4];
        assert_eq!(radius_ratio(&collapsed, &[0, 1, 2, 3]), 0.0);
    }

    #[test]
    fn invariant_under_scaling_and_translation() {
        let p = vec![
            Vector3::new(0.1, 0.0, 0.2),
            Vector3::new(1.3, 0.1, 0.0),
            Vector3::new(0.2, 0.9, 0.1),
            Vector3::new(0.4, 0.3, 0.7),
        ];
        let q = radius_ratio(&p, &[0, 1, 2, 3]);
        assert!(q > 0.0 && q < 1.0);
        for (s, shift) in [
            (1e-3, Vector3::new(5.0, -2.0, 1.0)),
            (1e4, Vector3::new(-1e3, 0.0, 7.0)),
        ] {
            let moved: Vec<_> = p.iter().map(|x| x * s + shift).collect();
            let qm = radius_ratio(&moved, &[0, 1, 2, 3]);
            assert!((qm - q).abs() < 1e-9 * q, "scale {s}: {qm} vs {q}");
        }
    }

    #[test]
    fn stats_over_a_mesh() {
        let mut nodes = regular();
        nodes.push(Vector3::new(0.0, 0.0, 3.0));
        let mesh = TetMesh {
            nodes,
            tets: vec![[0, 1, 2, 3], [0, 2, 3, 4]],
            edge_nodes: vec![],
        };
        let s = quality_stats(&mesh);
        assert!((s.max - 1.0).abs() < 1e-12);
        assert_eq!(s.worst_element, 1);
        assert!(s.min < 1.0);
        assert!((s.mean - 0.5 * (s.min + s.max)).abs() < 1e-15);
        assert!((s.min_edge - 6f64.sqrt()).abs() < 1e-12);
        assert!((s.max_edge - (1.0 + 16.0 + 1.0f64).sqrt()).abs() < 1e-12);
    }
}
