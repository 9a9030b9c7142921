//! Projection of a material tangent onto the positive semidefinite cone.
//!
//! Projected Newton (Teran, Sifakis, Irving and Fedkiw 2005) replaces each quadrature point's
//! tangent `A = ∂P/∂F` (9×9, symmetric) by its nearest positive semidefinite matrix in the
//! Frobenius norm, `Σ_k max(λ_k, 0) v_k v_kᵀ` over its eigenpairs. Every element matrix
//! `Σ_g w_g Bᵀ A_g B` is then positive semidefinite, and so is the assembled tangent plus the
//! tendons' terms (`u_k ∇²L_k` with `u_k ≥ 0` is: a segment length is convex in its end
//! points), so its Cholesky factor exists (up to the supports) and the Newton step is a
//! descent direction of the energy whatever the deformation.
//!
//! Most quadrature points need nothing: a neo-Hookean tangent is indefinite only under large
//! volume change or strong compression across a rotation, and the test below is one 9×9
//! Cholesky factorization. At rest and under pure rotations the tangent is positive
//! *semi*definite (the skew modes have eigenvalue 0 up to round-off), so the test adds a shift
//! of `TEST_SHIFT` times the largest diagonal entry: what it lets through has no eigenvalue
//! below `−TEST_SHIFT · max diag`, a perturbation of the Newton step far below the solver's
//! tolerances. Only the points that fail are decomposed (a symmetric eigensolver on 9×9).

use super::Mat9;
use nalgebra::SymmetricEigen;

/// Relative shift of the positive-definiteness test (see the module docs).
pub const TEST_SHIFT: f64 = 1e-10;

/// The tangent `a` projected onto the positive semidefinite matrices, or None when `a` is
/// already positive semidefinite to within `TEST_SHIFT · max diag` (use `a` itself).
#[allow(non_snake_case)]
pub fn project_psd(a: &Mat9) -> Option<Mat9> {
    let dmax = (0..9).map(|i| a[(i, i)].abs()).fold(0.0, f64::max);
    let mut shifted = *a;
    for i in 0..9 {
        shifted[(i, i)] += TEST_SHIFT * dmax;
    }
    if shifted.cholesky().is_some() {
        return None;
    }
    let eig = SymmetricEigen::new(*a);
    let mut out = Mat9::zeros();
    for (k, &lam) in eig.eigenvalues.iter().enumerate() {
        if lam > 0.0 {
            let v = eig.eigenvectors.column(k);
            out += v * v.transpose() * lam;
        }
    }
    // Exact symmetry (the eigenvector products round differently above and below).
    Some((out + out.transpose()) * 0.5)
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{material, rotation};
    use super::super::{Mat9, MaterialModel};
    use super::*;
    use nalgebra::Matrix3;

    fn min_eigenvalue(a: &Mat9) -> f64 {
        SymmetricEigen::new(*a).eigenvalues.min()
    }

    #[test]
    fn rest_and_rotations_need_no_projection() {
        let m = material(MaterialModel::NeoHookean);
        let a = m.tangent(&Matrix3::identity()).unwrap();
        assert!(project_psd(&a).is_none());
        let r = rotation([1.0, -2.0, 0.5], 2.2);
        let a = m.tangent(&r).unwrap();
        assert!(project_psd(&a).is_none());
    }

    #[test]
    #[allow(non_snake_case)]
    fn indefinite_tangents_become_the_nearest_semidefinite_matrix() {
        let m = material(MaterialModel::NeoHookean);
        // Strong compression with shear: the neo-Hookean tangent is indefinite here.
        let F = rotation([0.2, 1.0, -0.4], 0.7)
            * Matrix3::new(0.55, 0.3, 0.0, 0.0, 0.6, 0.2, 0.0, 0.0, 0.5);
        let a = m.tangent(&F).unwrap();
        let lam_min = min_eigenvalue(&a);
        assert!(lam_min < 0.0, "the sample must be indefinite: {lam_min}");
        let p = project_psd(&a).expect("an indefinite tangent is projected");
        let scale = a.norm();
        assert!(min_eigenvalue(&p) >= -1e-12 * scale);
        assert!((p - p.transpose()).norm() == 0.0);
        // Nearest in the Frobenius norm: the distance is the norm of the negative eigenvalues,
        // and the positive part is kept.
        let neg: f64 = SymmetricEigen::new(a)
            .eigenvalues
            .iter()
            .filter(|&&l| l < 0.0)
            .map(|l| l * l)
            .sum::<f64>()
            .sqrt();
        assert!(((a - p).norm() - neg).abs() <= 1e-10 * scale);
        // Projecting twice changes nothing more.
        assert!(project_psd(&p).is_none());
    }
}
