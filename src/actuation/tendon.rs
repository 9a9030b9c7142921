//! A tendon: an ordered polyline from an anchor fixed in space through guide points embedded in
//! the mesh.
//!
//! With point positions `y_0` (anchor, constant) and `y_p(q) = Σ_a w_pa x_a(q)` (guides), the
//! length is `L(q) = Σ_p ‖y_{p+1} − y_p‖`. A tension `u ≥ 0` adds the potential `u L(q)`, i.e.
//! the nodal force `−u ∂L/∂x`: the tendon pulls its guides towards each other and towards the
//! anchor. For a segment with unit vector `t = (y_{p+1} − y_p)/ℓ`,
//! `∂ℓ/∂y_{p+1} = t = −∂ℓ/∂y_p` and `∂²ℓ/∂y² = ±(I − t tᵀ)/ℓ` (blocks `[[M, −M], [−M, M]]`).

use crate::mesh::locate::{EmbeddedPoint, SpreadPoint};
use nalgebra::{Matrix3, Vector3};

/// One point of a tendon's polyline.
#[derive(Debug, Clone, PartialEq)]
pub enum TendonPoint {
    /// Fixed in space (m).
    Anchor(Vector3<f64>),
    /// Moves with the element it is embedded in.
    Guide(EmbeddedPoint),
    /// Moves as the mean of several material points on a small patch (a guide whose force is
    /// spread over the patch instead of acting at one point); may span several elements.
    Spread(SpreadPoint),
}

impl TendonPoint {
    /// Current position given node positions `x` (m).
    pub fn position(&self, x: &[Vector3<f64>]) -> Vector3<f64> {
        match self {
            TendonPoint::Anchor(p) => *p,
            TendonPoint::Guide(e) => e.position(x),
            TendonPoint::Spread(s) => s.position(x),
        }
    }

    /// `(node, weight)` pairs through which this point moves (empty for an anchor).
    pub fn node_weights(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        let (nodes, weights): (&[usize], &[f64]) = match self {
            TendonPoint::Anchor(_) => (&[], &[]),
            TendonPoint::Guide(e) => (e.nodes(), e.weights()),
            TendonPoint::Spread(s) => (s.nodes(), s.weights()),
        };
        nodes.iter().copied().zip(weights.iter().copied())
    }
}

/// A tendon with its tension bounds.
#[derive(Debug, Clone, PartialEq)]
pub struct Tendon {
    /// Name for reports.
    pub name: String,
    /// Polyline, first point usually an anchor.
    pub points: Vec<TendonPoint>,
    /// Lower tension bound (N), ≥ 0.
    pub min_tension: f64,
    /// Upper tension bound (N), ≥ `min_tension`.
    pub max_tension: f64,
}

/// Shortest segment length (relative to the tendon's total rest length) that is accepted: the
/// length gradient is singular for a zero-length segment.
pub const MIN_SEGMENT_FRACTION: f64 = 1e-9;

impl Tendon {
    /// Length `L` (m) at node positions `x`.
    pub fn length(&self, x: &[Vector3<f64>]) -> f64 {
        self.points
            .windows(2)
            .map(|s| (s[1].position(x) - s[0].position(x)).norm())
            .sum()
    }

    /// The segment that has shortened most, relative to its length at `rest`: (segment index
    /// `s`, joining points `s` and `s + 1`; its length at `x`; its length at `rest`). None for
    /// a tendon without segments.
    pub fn shortest_segment(
        &self,
        rest: &[Vector3<f64>],
        x: &[Vector3<f64>],
    ) -> Option<(usize, f64, f64)> {
        self.points
            .windows(2)
            .enumerate()
            .map(|(i, s)| {
                let now = (s[1].position(x) - s[0].position(x)).norm();
                let at_rest = (s[1].position(rest) - s[0].position(rest)).norm();
                (i, now, at_rest)
            })
            .min_by(|a, b| (a.1 / a.2).total_cmp(&(b.1 / b.2)))
    }

    /// Calls `f(node, ∂L/∂x_node)` for every node contribution (a node can appear several times).
    pub fn for_each_gradient(&self, x: &[Vector3<f64>], mut f: impl FnMut(usize, Vector3<f64>)) {
        for s in self.points.windows(2) {
            let d = s[1].position(x) - s[0].position(x);
            let l = d.norm();
            if l == 0.0 {
                continue;
            }
            let t = d / l;
            for (n, w) in s[0].node_weights() {
                f(n, -t * w);
            }
            for (n, w) in s[1].node_weights() {
                f(n, t * w);
            }
        }
    }

    /// Calls `f(node_i, node_j, ∂²L/∂x_i∂x_j)` for every pair of node contributions, both orders.
    pub fn for_each_hessian(
        &self,
        x: &[Vector3<f64>],
        mut f: impl FnMut(usize, usize, Matrix3<f64>),
    ) {
        for seg in 0..self.points.len().saturating_sub(1) {
            self.for_each_segment_hessian(seg, x, &mut f);
        }
    }

    /// The part of [`for_each_hessian`](Self::for_each_hessian) from segment `seg`
    /// (points `seg` and `seg + 1`).
    pub fn for_each_segment_hessian(
        &self,
        seg: usize,
        x: &[Vector3<f64>],
        mut f: impl FnMut(usize, usize, Matrix3<f64>),
    ) {
        let (p0, p1) = (&self.points[seg], &self.points[seg + 1]);
        let d = p1.position(x) - p0.position(x);
        let l = d.norm();
        if l == 0.0 {
            return;
        }
        let t = d / l;
        let m = (Matrix3::identity() - t * t.transpose()) / l;
        // Signed weights: −w for the segment's start, +w for its end.
        let sides = [(p0, -1.0), (p1, 1.0)];
        for (pa, sa) in sides {
            for (na, wa) in pa.node_weights() {
                for (pb, sb) in sides {
                    for (nb, wb) in pb.node_weights() {
                        f(na, nb, m * (sa * wa * sb * wb));
                    }
                }
            }
        }
    }

    /// Nodes this tendon moves through (with repetitions removed), for sparsity patterns.
    pub fn nodes(&self) -> Vec<usize> {
        let mut v: Vec<usize> = self
            .points
            .iter()
            .flat_map(|p| p.node_weights().map(|(n, _)| n).collect::<Vec<_>>())
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    }

    /// Node pairs coupled by consecutive points (for the stiffness pattern).
    pub fn coupled_node_sets(&self) -> Vec<Vec<usize>> {
        self.points
            .windows(2)
            .map(|s| {
                let mut v: Vec<usize> = s[0]
                    .node_weights()
                    .chain(s[1].node_weights())
                    .map(|(n, _)| n)
                    .collect();
                v.sort_unstable();
                v.dedup();
                v
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(x: &[Vector3<f64>]) -> Tendon {
        let _ = x;
        let g1 = EmbeddedPoint::new(0, &[0, 1, 2, 3], &[0.1, 0.2, 0.3, 0.4]);
        let g2 = EmbeddedPoint::new(1, &[2, 3, 4, 5], &[0.25, 0.25, 0.4, 0.1]);
        let g3 = EmbeddedPoint::new(1, &[2, 3, 4, 5], &[0.0, 0.1, 0.1, 0.8]);
        Tendon {
            name: "t".into(),
            points: vec![
                TendonPoint::Anchor(Vector3::new(-0.5, 0.1, -1.0)),
                TendonPoint::Guide(g1),
                TendonPoint::Guide(g2),
                TendonPoint::Guide(g3),
            ],
            min_tension: 0.0,
            max_tension: 1.0,
        }
    }

    fn nodes() -> Vec<Vector3<f64>> {
        (0..6)
            .map(|i| {
                let f = i as f64;
                Vector3::new(f.sin() + 0.3 * f, (1.7 * f).cos(), 0.5 * f + 0.1 * f * f)
            })
            .collect()
    }

    fn grad_flat(t: &Tendon, x: &[Vector3<f64>]) -> Vec<f64> {
        let mut g = vec![0.0; 3 * x.len()];
        t.for_each_gradient(x, |n, v| {
            for i in 0..3 {
                g[3 * n + i] += v[i];
            }
        });
        g
    }

    #[test]
    fn shortest_segment_is_the_one_shortened_most_relative_to_rest() {
        let rest = nodes();
        let t = sample(&rest);
        let lengths = |x: &[Vector3<f64>]| -> Vec<f64> {
            t.points
                .windows(2)
                .map(|s| (s[1].position(x) - s[0].position(x)).norm())
                .collect()
        };
        let l0 = lengths(&rest);
        // At rest every ratio is 1: the first segment wins the tie.
        let (s, now, r) = t.shortest_segment(&rest, &rest).unwrap();
        assert_eq!(s, 0);
        assert!((now - l0[0]).abs() < 1e-15 && (r - l0[0]).abs() < 1e-15);
        // Node 3 moved onto node 4: the segment whose ends weigh those nodes most shrinks
        // most; the answer is the brute-force minimum of the length ratios.
        let mut x = rest.clone();
        x[3] = rest[4];
        let l1 = lengths(&x);
        let (ratio_min, i_min) = l1
            .iter()
            .zip(&l0)
            .enumerate()
            .map(|(i, (a, b))| (a / b, i))
            .fold((f64::MAX, 0), |m, v| if v.0 < m.0 { v } else { m });
        let (s, now, r) = t.shortest_segment(&rest, &x).unwrap();
        assert_eq!(s, i_min);
        assert!((now / r - ratio_min).abs() < 1e-14);
        assert!(ratio_min < 1.0);
    }

    #[test]
    fn gradient_matches_finite_differences() {
        let x = nodes();
        let t = sample(&x);
        let g = grad_flat(&t, &x);
        let h = 1e-6;
        for dof in 0..3 * x.len() {
            let mut xp = x.clone();
            let mut xm = x.clone();
            xp[dof / 3][dof % 3] += h;
            xm[dof / 3][dof % 3] -= h;
            let fd = (t.length(&xp) - t.length(&xm)) / (2.0 * h);
            assert!(
                (fd - g[dof]).abs() < 1e-8,
                "dof {dof}: fd {fd} exact {}",
                g[dof]
            );
        }
    }

    #[test]
    fn hessian_matches_finite_differences_and_is_symmetric() {
        let x = nodes();
        let t = sample(&x);
        let n = 3 * x.len();
        let mut hess = vec![0.0; n * n];
        t.for_each_hessian(&x, |a, b, m| {
            for i in 0..3 {
                for j in 0..3 {
                    hess[(3 * a + i) * n + 3 * b + j] += m[(i, j)];
                }
            }
        });
        let h = 1e-6;
        for dof in 0..n {
            let mut xp = x.clone();
            let mut xm = x.clone();
            xp[dof / 3][dof % 3] += h;
            xm[dof / 3][dof % 3] -= h;
            let (gp, gm) = (grad_flat(&t, &xp), grad_flat(&t, &xm));
            for r in 0..n {
                let fd = (gp[r] - gm[r]) / (2.0 * h);
                let ex = hess[r * n + dof];
                assert!(
                    (fd - ex).abs() < 1e-6 * (1.0 + ex.abs()),
                    "({r},{dof}): fd {fd} exact {ex}"
                );
                assert!((hess[r * n + dof] - hess[dof * n + r]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn straight_tendon_length_is_distance_sum() {
        let x = nodes();
        let t = sample(&x);
        let p: Vec<Vector3<f64>> = t.points.iter().map(|p| p.position(&x)).collect();
        let l: f64 = (0..3).map(|i| (p[i + 1] - p[i]).norm()).sum();
        assert!((t.length(&x) - l).abs() < 1e-14);
    }
}

/// Third-order terms, for exact Hessians of Lagrangians that contain `λᵀ ∇L(q)`.
///
/// A direction field `dir` gives one vector per node (e.g. constraint multipliers λ mapped to
/// the nodes, zero on fixed nodes). It moves a segment's end points by
/// `δy_p = Σ_a w_pa dir_a` (anchors do not move), i.e. changes the segment vector
/// `d = y_1 − y_0` by `w = δy_1 − δy_0`. With `ℓ = ‖d‖`, `t = d/ℓ` and `M = (I − t tᵀ)/ℓ`:
///
/// - `∇²ℓ · dir` has node blocks `s_a w_a M w` (`s = −1` at the start point, `+1` at the end);
/// - the derivative of `∇²ℓ` along `dir` has blocks `s_a w_a s_b w_b dM[w]` with
///   `dM[w] = −((tᵀw) M + M w tᵀ + t wᵀ M)/ℓ` (from `dℓ = tᵀw`, `dt = M w`). `dM[w]` is
///   symmetric, and so is the contraction of the third derivative in any two of its slots.
impl Tendon {
    /// Change `w = δy_{seg+1} − δy_seg` of segment `seg`'s vector when the nodes move by `dir`.
    pub fn segment_direction(&self, seg: usize, dir: &[Vector3<f64>]) -> Vector3<f64> {
        let moved =
            |p: &TendonPoint| -> Vector3<f64> { p.node_weights().map(|(n, w)| dir[n] * w).sum() };
        moved(&self.points[seg + 1]) - moved(&self.points[seg])
    }

    /// Calls `f(node, (∇²L · dir)_node)` for every node contribution (a node can appear
    /// several times); the Hessian-vector product without forming the Hessian.
    pub fn for_each_hessian_vector(
        &self,
        x: &[Vector3<f64>],
        dir: &[Vector3<f64>],
        mut f: impl FnMut(usize, Vector3<f64>),
    ) {
        for seg in 0..self.points.len().saturating_sub(1) {
            let (p0, p1) = (&self.points[seg], &self.points[seg + 1]);
            let d = p1.position(x) - p0.position(x);
            let l = d.norm();
            if l == 0.0 {
                continue;
            }
            let t = d / l;
            let w = self.segment_direction(seg, dir);
            // M w = (w − t (tᵀw)) / ℓ.
            let mw = (w - t * t.dot(&w)) / l;
            for (n, wt) in p0.node_weights() {
                f(n, -mw * wt);
            }
            for (n, wt) in p1.node_weights() {
                f(n, mw * wt);
            }
        }
    }

    /// Calls `f(node_i, node_j, D)` with `D = d/dε ∂²ℓ_seg/∂x_i∂x_j (x + ε dir)` for every pair
    /// of node contributions of segment `seg`, both orders (the third derivative of the
    /// segment length contracted with `dir`).
    pub fn for_each_segment_hessian_derivative(
        &self,
        seg: usize,
        x: &[Vector3<f64>],
        dir: &[Vector3<f64>],
        mut f: impl FnMut(usize, usize, Matrix3<f64>),
    ) {
        let (p0, p1) = (&self.points[seg], &self.points[seg + 1]);
        let d = p1.position(x) - p0.position(x);
        let l = d.norm();
        if l == 0.0 {
            return;
        }
        let t = d / l;
        let w = self.segment_direction(seg, dir);
        let m = (Matrix3::identity() - t * t.transpose()) / l;
        let mw = m * w;
        let dm = -(m * t.dot(&w) + mw * t.transpose() + t * mw.transpose()) / l;
        let sides = [(p0, -1.0), (p1, 1.0)];
        for (pa, sa) in sides {
            for (na, wa) in pa.node_weights() {
                for (pb, sb) in sides {
                    for (nb, wb) in pb.node_weights() {
                        f(na, nb, dm * (sa * wa * sb * wb));
                    }
                }
            }
        }
    }

    /// [`for_each_segment_hessian_derivative`](Self::for_each_segment_hessian_derivative) over
    /// all segments: the derivative of `∇²L` along `dir`.
    pub fn for_each_hessian_derivative(
        &self,
        x: &[Vector3<f64>],
        dir: &[Vector3<f64>],
        mut f: impl FnMut(usize, usize, Matrix3<f64>),
    ) {
        for seg in 0..self.points.len().saturating_sub(1) {
            self.for_each_segment_hessian_derivative(seg, x, dir, &mut f);
        }
    }
}

/// `n` node positions in general position (no symmetry), for the derivative tests.
#[cfg(test)]
fn sample_nodes(n: usize) -> Vec<Vector3<f64>> {
    (0..n)
        .map(|i| {
            let f = i as f64;
            Vector3::new(f.sin() + 0.3 * f, (1.7 * f).cos(), 0.5 * f + 0.1 * f * f)
        })
        .collect()
}

/// A direction field on `n` nodes, for the derivative tests.
#[cfg(test)]
fn sample_direction(n: usize) -> Vec<Vector3<f64>> {
    (0..n)
        .map(|i| {
            let f = i as f64;
            Vector3::new((0.7 * f).cos(), 0.4 - 0.2 * f, (1.3 * f + 0.5).sin())
        })
        .collect()
}

#[cfg(test)]
mod third_order_tests {
    //! Reference: central differences of the Hessian (from `for_each_hessian`) along a
    //! direction field, and of the gradient for the Hessian-vector product. Step 1e-6 on O(1)
    //! coordinates; tolerance 1e-6 relative to max(1, |entry|); measured 2.5e-11 (third
    //! derivative, largest entry 0.13) and 2.4e-11 (Hessian-vector product).
    use super::*;

    fn tendon() -> Tendon {
        let g = |tet: usize, nodes: [usize; 4], weights: [f64; 4]| {
            TendonPoint::Guide(EmbeddedPoint::new(tet, &nodes, &weights))
        };
        Tendon {
            name: "t".into(),
            points: vec![
                TendonPoint::Anchor(Vector3::new(-0.5, 0.1, -1.0)),
                g(0, [0, 1, 2, 3], [0.1, 0.2, 0.3, 0.4]),
                g(1, [2, 3, 4, 5], [0.25, 0.25, 0.4, 0.1]),
                // Shares nodes with the previous guide: repeated nodes must accumulate.
                g(1, [2, 3, 4, 5], [0.0, 0.1, 0.1, 0.8]),
            ],
            min_tension: 0.0,
            max_tension: 1.0,
        }
    }

    fn dense_hessian(t: &Tendon, x: &[Vector3<f64>]) -> Vec<f64> {
        let n = 3 * x.len();
        let mut h = vec![0.0; n * n];
        t.for_each_hessian(x, |a, b, m| {
            for i in 0..3 {
                for j in 0..3 {
                    h[(3 * a + i) * n + 3 * b + j] += m[(i, j)];
                }
            }
        });
        h
    }

    fn moved(x: &[Vector3<f64>], dir: &[Vector3<f64>], eps: f64) -> Vec<Vector3<f64>> {
        x.iter().zip(dir).map(|(p, d)| p + d * eps).collect()
    }

    #[test]
    fn hessian_derivative_matches_finite_differences_and_is_symmetric() {
        let (x, dir, t) = (sample_nodes(6), sample_direction(6), tendon());
        let n = 3 * x.len();
        let mut exact = vec![0.0; n * n];
        t.for_each_hessian_derivative(&x, &dir, |a, b, m| {
            for i in 0..3 {
                for j in 0..3 {
                    exact[(3 * a + i) * n + 3 * b + j] += m[(i, j)];
                }
            }
        });
        let h = 1e-6;
        let hp = dense_hessian(&t, &moved(&x, &dir, h));
        let hm = dense_hessian(&t, &moved(&x, &dir, -h));
        let mut largest: f64 = 0.0;
        for r in 0..n {
            for c in 0..n {
                let fd = (hp[r * n + c] - hm[r * n + c]) / (2.0 * h);
                let ex = exact[r * n + c];
                largest = largest.max(ex.abs());
                assert!(
                    (fd - ex).abs() < 1e-6 * ex.abs().max(1.0),
                    "({r},{c}): fd {fd} exact {ex}"
                );
                assert!((ex - exact[c * n + r]).abs() < 1e-14 * ex.abs().max(1.0));
            }
        }
        // The check is not vacuous.
        assert!(largest > 1e-2, "largest entry {largest}");
    }

    #[test]
    fn hessian_vector_product_matches_gradient_differences() {
        let (x, dir, t) = (sample_nodes(6), sample_direction(6), tendon());
        let n = 3 * x.len();
        let grad = |x: &[Vector3<f64>]| {
            let mut g = vec![0.0; n];
            t.for_each_gradient(x, |a, v| {
                for i in 0..3 {
                    g[3 * a + i] += v[i];
                }
            });
            g
        };
        let mut exact = vec![0.0; n];
        t.for_each_hessian_vector(&x, &dir, |a, v| {
            for i in 0..3 {
                exact[3 * a + i] += v[i];
            }
        });
        // Same as the dense Hessian times dir.
        let hd = dense_hessian(&t, &x);
        let flat: Vec<f64> = dir.iter().flat_map(|d| [d.x, d.y, d.z]).collect();
        let h = 1e-6;
        let (gp, gm) = (grad(&moved(&x, &dir, h)), grad(&moved(&x, &dir, -h)));
        for r in 0..n {
            let fd = (gp[r] - gm[r]) / (2.0 * h);
            let dense: f64 = (0..n).map(|c| hd[r * n + c] * flat[c]).sum();
            assert!(
                (fd - exact[r]).abs() < 1e-6 * exact[r].abs().max(1.0),
                "{r}: fd {fd} exact {}",
                exact[r]
            );
            assert!((dense - exact[r]).abs() < 1e-13 * exact[r].abs().max(1.0));
        }
    }

    #[test]
    fn anchors_do_not_move_and_zero_length_segments_are_skipped() {
        let (x, dir, t) = (sample_nodes(6), sample_direction(6), tendon());
        // Segment 0 starts at the anchor: w is the first guide's motion only.
        let w = t.segment_direction(0, &dir);
        let g1: Vector3<f64> = t.points[1].node_weights().map(|(n, wt)| dir[n] * wt).sum();
        assert!((w - g1).norm() < 1e-15);
        let mut degenerate = t.clone();
        degenerate.points[2] = degenerate.points[1].clone();
        let mut calls = 0;
        degenerate.for_each_segment_hessian_derivative(1, &x, &dir, |_, _, _| calls += 1);
        assert_eq!(calls, 0);
    }
}

#[cfg(test)]
mod spread_tests {
    //! Spread guides (a guide moving as the mean of several embedded points): the same central
    //! differences as above (step 1e-6, tolerance 1e-8 on the gradient, 1e-6 relative on the
    //! Hessian and its derivative) on a tendon whose spread guides overlap each other and a point
    //! guide in several nodes, so merged and repeated nodes must accumulate.
    use super::*;

    fn ep(tet: usize, nodes: [usize; 4], weights: [f64; 4]) -> EmbeddedPoint {
        EmbeddedPoint::new(tet, &nodes, &weights)
    }

    fn tendon() -> Tendon {
        let s1 = SpreadPoint::new(
            &[
                ep(0, [0, 1, 2, 3], [0.1, 0.2, 0.3, 0.4]),
                ep(1, [2, 3, 4, 5], [0.25, 0.25, 0.4, 0.1]),
                ep(2, [3, 4, 6, 7], [0.5, 0.1, 0.2, 0.2]),
            ],
            &[0.5, 0.3, 0.2],
        );
        let s2 = SpreadPoint::new(
            &[
                ep(2, [3, 4, 6, 7], [0.1, 0.1, 0.1, 0.7]),
                ep(3, [6, 7, 8, 9], [0.3, 0.3, 0.2, 0.2]),
            ],
            &[1.0, 3.0],
        );
        Tendon {
            name: "t".into(),
            points: vec![
                TendonPoint::Anchor(Vector3::new(-0.5, 0.1, -1.0)),
                TendonPoint::Spread(s1),
                TendonPoint::Guide(ep(1, [2, 3, 4, 5], [0.0, 0.1, 0.1, 0.8])),
                TendonPoint::Spread(s2),
            ],
            min_tension: 0.0,
            max_tension: 1.0,
        }
    }

    fn grad(t: &Tendon, x: &[Vector3<f64>]) -> Vec<f64> {
        crate::actuation::testing::flat_gradient(x.len(), |f| t.for_each_gradient(x, f))
    }

    use crate::actuation::testing::dense;

    fn moved(x: &[Vector3<f64>], dof: usize, h: f64) -> Vec<Vector3<f64>> {
        let mut y = x.to_vec();
        y[dof / 3][dof % 3] += h;
        y
    }

    #[test]
    fn spread_point_merges_nodes_and_is_the_weighted_mean() {
        let x = sample_nodes(10);
        let t = tendon();
        let TendonPoint::Spread(s) = &t.points[1] else {
            unreachable!()
        };
        assert_eq!(s.nodes(), &[0, 1, 2, 3, 4, 5, 6, 7]);
        assert!((s.weights().iter().sum::<f64>() - 1.0).abs() < 1e-15);
        let parts = [
            ep(0, [0, 1, 2, 3], [0.1, 0.2, 0.3, 0.4]).position(&x),
            ep(1, [2, 3, 4, 5], [0.25, 0.25, 0.4, 0.1]).position(&x),
            ep(2, [3, 4, 6, 7], [0.5, 0.1, 0.2, 0.2]).position(&x),
        ];
        let mean = parts[0] * 0.5 + parts[1] * 0.3 + parts[2] * 0.2;
        assert!((s.position(&x) - mean).norm() < 1e-14);
        // A spread point of one embedded point is that point.
        let one = ep(1, [2, 3, 4, 5], [0.25, 0.25, 0.4, 0.1]);
        let s1 = SpreadPoint::new(&[one], &[2.0]);
        assert!((s1.position(&x) - one.position(&x)).norm() < 1e-15);
    }

    #[test]
    fn gradient_matches_finite_differences() {
        let (x, t) = (sample_nodes(10), tendon());
        let g = grad(&t, &x);
        let h = 1e-6;
        let mut largest: f64 = 0.0;
        for (dof, &ex) in g.iter().enumerate() {
            let fd = (t.length(&moved(&x, dof, h)) - t.length(&moved(&x, dof, -h))) / (2.0 * h);
            largest = largest.max(ex.abs());
            assert!((fd - ex).abs() < 1e-8, "dof {dof}: fd {fd} exact {ex}");
        }
        assert!(largest > 0.1, "largest {largest}");
    }

    #[test]
    fn hessian_matches_finite_differences_and_pattern_covers_it() {
        let (x, t) = (sample_nodes(10), tendon());
        let n = 3 * x.len();
        let hess = dense(n, |f| t.for_each_hessian(&x, f));
        let h = 1e-6;
        for dof in 0..n {
            let (gp, gm) = (grad(&t, &moved(&x, dof, h)), grad(&t, &moved(&x, dof, -h)));
            for r in 0..n {
                let fd = (gp[r] - gm[r]) / (2.0 * h);
                let ex = hess[r * n + dof];
                assert!(
                    (fd - ex).abs() < 1e-6 * (1.0 + ex.abs()),
                    "({r},{dof}): fd {fd} exact {ex}"
                );
                assert!((ex - hess[dof * n + r]).abs() < 1e-12);
            }
        }
        // Every Hessian pair of a segment lies in that segment's coupled node set.
        let sets = t.coupled_node_sets();
        for (seg, set) in sets.iter().enumerate() {
            t.for_each_segment_hessian(seg, &x, |a, b, _| {
                assert!(set.binary_search(&a).is_ok() && set.binary_search(&b).is_ok());
            });
        }
        assert_eq!(sets[1], vec![0, 1, 2, 3, 4, 5, 6, 7]);
        assert_eq!(sets[2], vec![2, 3, 4, 5, 6, 7, 8, 9]);
        assert_eq!(t.nodes(), (0..10).collect::<Vec<_>>());
    }

    #[test]
    fn third_order_terms_match_finite_differences() {
        let (x, dir, t) = (sample_nodes(10), sample_direction(10), tendon());
        let n = 3 * x.len();
        let along = |eps: f64| -> Vec<Vector3<f64>> {
            x.iter().zip(&dir).map(|(p, d)| p + d * eps).collect()
        };
        let exact = dense(n, |f| t.for_each_hessian_derivative(&x, &dir, f));
        let h = 1e-6;
        let hp = dense(n, |f| t.for_each_hessian(&along(h), f));
        let hm = dense(n, |f| t.for_each_hessian(&along(-h), f));
        for r in 0..n * n {
            let fd = (hp[r] - hm[r]) / (2.0 * h);
            assert!(
                (fd - exact[r]).abs() < 1e-6 * exact[r].abs().max(1.0),
                "{r}: fd {fd} exact {}",
                exact[r]
            );
        }
        let mut hv = vec![0.0; n];
        t.for_each_hessian_vector(&x, &dir, |a, v| {
            for i in 0..3 {
                hv[3 * a + i] += v[i];
            }
        });
        let (gp, gm) = (grad(&t, &along(h)), grad(&t, &along(-h)));
        for r in 0..n {
            let fd = (gp[r] - gm[r]) / (2.0 * h);
            assert!(
                (fd - hv[r]).abs() < 1e-6 * hv[r].abs().max(1.0),
                "{r}: fd {fd} exact {}",
                hv[r]
            );
        }
    }
}
