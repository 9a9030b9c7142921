//! The longest step along a direction before an element inverts.
//!
//! Along `q + α d` the deformation gradient at a quadrature point is `F(α) = F₀ + α D`, with
//! `D` the gradient of the direction's displacements, so
//! `J(α) = det F(α) = det F₀ + α tr(cof(F₀)ᵀ D) + α² tr(F₀ᵀ cof(D)) + α³ det D`
//! is a cubic in `α`. Its smallest positive root, over all quadrature points, is the first
//! step length at which the energy becomes infinite: a line search that starts below it never
//! meets an inverted state at its first trial, and never wastes trials on them.

use super::model::{FeModel, ModelScratch};
use nalgebra::Matrix3;

/// Cofactor matrix `cof(M)` (`cof(M) = det(M) M⁻ᵀ` when M is invertible).
fn cofactor(m: &Matrix3<f64>) -> Matrix3<f64> {
    let c = |r0: usize, r1: usize, c0: usize, c1: usize| {
        m[(r0, c0)] * m[(r1, c1)] - m[(r0, c1)] * m[(r1, c0)]
    };
    Matrix3::new(
        c(1, 2, 1, 2),
        -c(1, 2, 0, 2),
        c(1, 2, 0, 1),
        -c(0, 2, 1, 2),
        c(0, 2, 0, 2),
        -c(0, 2, 0, 1),
        c(0, 1, 1, 2),
        -c(0, 1, 0, 2),
        c(0, 1, 0, 1),
    )
}

/// Smallest root in `(0, limit]` of `p(α) = c0 + c1 α + c2 α² + c3 α³` with `c0 > 0`, or None
/// when `p > 0` on all of `(0, limit]`. `p` is split at its critical points into monotone
/// pieces; the first piece whose end is not positive holds the root, found by bisection to
/// `1e-12 · limit`.
pub fn first_root(c: [f64; 4], limit: f64) -> Option<f64> {
    let p = |a: f64| c[0] + a * (c[1] + a * (c[2] + a * c[3]));
    // Critical points: roots of p' = c1 + 2 c2 α + 3 c3 α².
    let (qa, qb, qc) = (3.0 * c[3], 2.0 * c[2], c[1]);
    let mut ends = [limit; 3];
    let mut n = 0;
    let mut push = |t: f64| {
        if t > 0.0 && t < limit {
            ends[n] = t;
            n += 1;
        }
    };
    if qa.abs() > 1e-300 {
        let disc = qb * qb - 4.0 * qa * qc;
        if disc >= 0.0 {
            let s = disc.sqrt();
            // Stable pair of roots.
            let k = -0.5 * (qb + qb.signum() * s);
            if k != 0.0 {
                push(k / qa);
                push(qc / k);
            } else {
                push(0.0);
            }
        }
    } else if qb.abs() > 1e-300 {
        push(-qc / qb);
    }
    let mut pieces = [limit; 3];
    pieces[..n].copy_from_slice(&ends[..n]);
    pieces[..n].sort_by(f64::total_cmp);
    let mut lo = 0.0;
    for &hi in pieces[..n].iter().chain(std::iter::once(&limit)) {
        if p(hi) <= 0.0 {
            let (mut a, mut b) = (lo, hi);
            while b - a > 1e-12 * limit {
                let m = 0.5 * (a + b);
                if p(m) > 0.0 {
                    a = m;
                } else {
                    b = m;
                }
            }
            return Some(b);
        }
        lo = hi;
    }
    None
}

impl FeModel {
    /// The largest `α ∈ (0, limit]` such that `det F > 0` at every quadrature point along
    /// `q + t d` for all `t < α` (`limit` when no element inverts before it). `q` must be a
    /// valid state; `d` is a direction in free dofs (n_free,). Uses `s.d` and `s.dd`.
    #[allow(non_snake_case)]
    pub fn max_step_before_inversion(
        &self,
        q: &[f64],
        d: &[f64],
        limit: f64,
        s: &mut ModelScratch,
    ) -> f64 {
        self.displacements_into(q, &mut s.d);
        self.displacements_into(d, &mut s.dd);
        let mut alpha = limit;
        for el in self.elements.iter() {
            for g in 0..el.weights.len() {
                let D = el.displacement_gradient(g, &s.dd);
                if D.iter().all(|&v| v == 0.0) {
                    continue;
                }
                let F = el.deformation_gradient(g, &s.d);
                let c0 = F.determinant();
                let c1 = cofactor(&F).component_mul(&D).sum();
                let c2 = cofactor(&D).component_mul(&F).sum();
                let c3 = D.determinant();
                if let Some(a) = first_root([c0, c1, c2, c3], alpha) {
                    alpha = a;
                }
            }
        }
        alpha
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cubic_roots_are_found_in_order() {
        // (1 − α)(2 − α)(3 − α) = 6 − 11 α + 6 α² − α³.
        let c = [6.0, -11.0, 6.0, -1.0];
        assert!((first_root(c, 10.0).unwrap() - 1.0).abs() < 1e-10);
        assert!(first_root(c, 0.9).is_none());
        // A double root that only touches zero: p = (α − 1)² (α + 1) counts as a root.
        let c = [1.0, -1.0, -1.0, 1.0];
        let r = first_root(c, 5.0).unwrap();
        assert!((r - 1.0).abs() < 1e-5, "{r}");
        // Linear and quadratic polynomials.
        assert!((first_root([1.0, -4.0, 0.0, 0.0], 1.0).unwrap() - 0.25).abs() < 1e-10);
        assert!((first_root([1.0, 0.0, -4.0, 0.0], 1.0).unwrap() - 0.5).abs() < 1e-10);
        assert!(first_root([1.0, 2.0, 3.0, 0.5], 100.0).is_none());
    }

    #[test]
    fn cofactor_times_transpose_is_the_determinant() {
        let m = Matrix3::new(1.1, 0.2, -0.3, 0.4, 0.9, 0.1, -0.2, 0.5, 1.3);
        let p = cofactor(&m).transpose() * m;
        let det = m.determinant();
        assert!((p - Matrix3::identity() * det).norm() < 1e-14);
    }

    #[test]
    fn determinant_expansion_is_exact() {
        let f = Matrix3::new(1.1, 0.2, -0.3, 0.4, 0.9, 0.1, -0.2, 0.5, 1.3);
        let d = Matrix3::new(-0.7, 0.1, 0.4, 0.3, -1.2, 0.2, 0.6, -0.1, -0.9);
        let c = [
            f.determinant(),
            cofactor(&f).component_mul(&d).sum(),
            cofactor(&d).component_mul(&f).sum(),
            d.determinant(),
        ];
        for a in [0.0, 0.3, 0.77, 1.5, -2.0] {
            let p = c[0] + a * (c[1] + a * (c[2] + a * c[3]));
            assert!((p - (f + d * a).determinant()).abs() < 1e-13, "alpha {a}");
        }
    }
}
