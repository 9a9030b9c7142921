//! Small-strain linear isotropic elasticity (for validation against linear theory).
//!
//! In terms of the displacement gradient `H = F − I`: `ε = sym(H)`,
//! `W = μ ε:ε + λ/2 (tr ε)²` (J/m³), `P = 2μ ε + λ tr(ε) I` (Pa), and the constant tangent
//! `A_ijkl = λ δ_ij δ_kl + μ (δ_ik δ_jl + δ_il δ_jk)`. Because `W` depends on `H` only through
//! the symmetric `ε`, `P` is symmetric and `∂W/∂F = ∂W/∂ε`. The third derivative is zero. Not
//! invariant under rotations: use it only for small displacements.
//!
//! Everything is computed from `H` directly, never from `F − I`, so no bits of a tiny `H` are
//! lost.

use nalgebra::Matrix3;

use super::{Mat9, delta, tensor4};

/// Small strain `ε = (H + Hᵀ)/2` (dimensionless) from the displacement gradient `H`.
#[allow(non_snake_case)]
fn small_strain(H: &Matrix3<f64>) -> Matrix3<f64> {
    (H + H.transpose()) * 0.5
}

/// `W = μ ε:ε + λ/2 (tr ε)²` (J/m³) from `ε`.
fn energy_from_strain(mu: f64, lambda: f64, eps: &Matrix3<f64>) -> f64 {
    let tr = eps.trace();
    mu * eps.norm_squared() + 0.5 * lambda * tr * tr
}

/// `P = 2μ ε + λ tr(ε) I` (Pa) from `ε`.
fn stress_from_strain(mu: f64, lambda: f64, eps: &Matrix3<f64>) -> Matrix3<f64> {
    eps * (2.0 * mu) + Matrix3::identity() * (lambda * eps.trace())
}

/// `W(H)` (J/m³).
#[allow(non_snake_case)]
pub(super) fn energy(mu: f64, lambda: f64, H: &Matrix3<f64>) -> f64 {
    energy_from_strain(mu, lambda, &small_strain(H))
}

/// `P(H) = 2μ ε + λ tr(ε) I` (Pa).
#[allow(non_snake_case)]
pub(super) fn first_piola(mu: f64, lambda: f64, H: &Matrix3<f64>) -> Matrix3<f64> {
    stress_from_strain(mu, lambda, &small_strain(H))
}

/// The isotropic elasticity tensor `λ δ_ij δ_kl + μ (δ_ik δ_jl + δ_il δ_jk)` (Pa) in 9×9 layout.
pub(super) fn tangent(mu: f64, lambda: f64) -> Mat9 {
    tensor4(|i, j, k, l| {
        lambda * delta(i, j) * delta(k, l)
            + mu * (delta(i, k) * delta(j, l) + delta(i, l) * delta(j, k))
    })
}

/// `(W, P, A)` in one pass, from `H`.
#[allow(non_snake_case)]
pub(super) fn evaluate(mu: f64, lambda: f64, H: &Matrix3<f64>) -> (f64, Matrix3<f64>, Mat9) {
    let eps = small_strain(H);
    (
        energy_from_strain(mu, lambda, &eps),
        stress_from_strain(mu, lambda, &eps),
        tangent(mu, lambda),
    )
}

#[cfg(test)]
#[allow(non_snake_case)]
mod tests {
    use super::super::test_support::{
        check_derivatives, check_grad_derivatives, check_tiny_strain, material, rel_err,
    };
    use super::super::{MaterialModel, delta, tensor4, vec_index};
    use nalgebra::Matrix3;

    #[test]
    fn derivatives_match_finite_differences() {
        check_derivatives(MaterialModel::Linear, 1e-6);
    }

    #[test]
    fn grad_derivatives_match_finite_differences_and_f_versions() {
        check_grad_derivatives(MaterialModel::Linear, 1e-6);
    }

    #[test]
    fn tiny_strain_matches_linearized_response() {
        check_tiny_strain(MaterialModel::Linear, 1e-9);
    }

    #[test]
    fn tangent_derivative_is_zero() {
        let m = material(MaterialModel::Linear);
        let F = Matrix3::new(1.1, 0.2, 0.0, -0.1, 0.9, 0.3, 0.0, 0.1, 1.2);
        let H = Matrix3::from_fn(|i, j| (i as f64) - 0.5 * (j as f64));
        assert_eq!(m.tangent_derivative(&F, &H).unwrap().norm(), 0.0);
    }

    #[test]
    fn uniaxial_stress_gives_young_times_strain() {
        // Uniaxial stress along x: axial strain eps, lateral strain -nu eps leaves the lateral
        // faces traction-free and sigma_xx = E eps (Hooke's law; P = sigma in small strain).
        let m = material(MaterialModel::Linear);
        let eps = 1e-3;
        let lateral = 1.0 - m.poisson * eps;
        let F = Matrix3::from_diagonal(&nalgebra::Vector3::new(1.0 + eps, lateral, lateral));
        let P = m.first_piola(&F).unwrap();
        let scale = m.young * eps;
        assert!(
            (P[(0, 0)] - m.young * eps).abs() < 1e-12 * scale,
            "P_xx = {}",
            P[(0, 0)]
        );
        assert!(P[(1, 1)].abs() < 1e-12 * scale, "P_yy = {}", P[(1, 1)]);
        assert!(P[(2, 2)].abs() < 1e-12 * scale, "P_zz = {}", P[(2, 2)]);
        let off = P - Matrix3::from_diagonal(&P.diagonal());
        assert_eq!(off.norm(), 0.0);
        // W = sigma eps / 2 for uniaxial stress.
        let W = m.energy_density(&F).unwrap();
        assert!((W - 0.5 * m.young * eps * eps).abs() < 1e-9 * W);
    }

    #[test]
    fn tangent_times_strain_is_stress() {
        // Linear model: P = A : (F - I) exactly, with the row-major vec layout.
        let m = material(MaterialModel::Linear);
        let F = Matrix3::new(1.02, 0.01, -0.03, 0.04, 0.97, 0.02, 0.0, -0.01, 1.01);
        let (_, P, A) = m.evaluate(&F).unwrap();
        let D = F - Matrix3::identity();
        for i in 0..3 {
            for j in 0..3 {
                let mut s = 0.0;
                for k in 0..3 {
                    for l in 0..3 {
                        s += A[(vec_index(i, j), vec_index(k, l))] * D[(k, l)];
                    }
                }
                assert!((s - P[(i, j)]).abs() < 1e-9 * m.young * D.norm());
            }
        }
    }

    #[test]
    fn every_model_is_stress_free_at_rest_with_the_linear_isotropic_tangent() {
        let I = Matrix3::identity();
        // The tensor is written out again here so the Linear case is not checked against itself.
        let models = [
            MaterialModel::Linear,
            MaterialModel::Stvk,
            MaterialModel::NeoHookean,
        ];
        for model in models {
            let m = material(model);
            let (mu, lambda) = m.lame();
            let C = tensor4(|i, j, k, l| {
                lambda * delta(i, j) * delta(k, l)
                    + mu * (delta(i, k) * delta(j, l) + delta(i, l) * delta(j, k))
            });
            let (W, P, A) = m.evaluate(&I).unwrap();
            assert!(W.abs() < 1e-9 * mu, "{model:?}: W(I) = {W}");
            assert!(P.norm() < 1e-9 * mu, "{model:?}: P(I) = {P}");
            let e = rel_err(&A, &C, mu);
            assert!(
                e < 1e-14,
                "{model:?}: A(I) differs from linear tensor, rel {e:e}"
            );
        }
    }
}
