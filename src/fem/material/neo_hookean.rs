//! Compressible neo-Hookean (Bonet & Wood form).
//!
//! With `J = det F` and `G = F⁻ᵀ`:
//!
//! `W = μ/2 (tr(FᵀF) − 3) − μ ln J + λ/2 (ln J)²` (J/m³),
//! `P = μ F + c G` with `c = λ ln J − μ` (Pa).
//!
//! Tangent, from `∂(ln J)/∂F = G` and `dG = −G dFᵀ G`, i.e. `∂G_ij/∂F_kl = −G_il G_kj`:
//!
//! `A_ijkl = μ δ_ik δ_jl + λ G_ij G_kl − c G_il G_kj`.
//!
//! Directional derivative along `H`, with `dG = −G Hᵀ G` and `dc = λ (G : H)`:
//!
//! `dA_ijkl = λ (dG_ij G_kl + G_ij dG_kl) − dc G_il G_kj − c (dG_il G_kj + G_il dG_kj)`.
//!
//! `G` is formed from the cofactor matrix, `G = cof(F) / J`, so no general inverse is needed;
//! `J > 0` is guaranteed by the caller. `W → +∞` as `J → 0⁺`, which keeps elements from
//! inverting when the solver backtracks on `None`.

use nalgebra::Matrix3;

use super::{Mat9, delta, tensor4};

/// `F⁻ᵀ = cof(F) / J`; row `i` of `cof(F)` is the cross product of rows `i+1` and `i+2` of `F`
/// (cyclically).
#[allow(non_snake_case)]
fn inverse_transpose(F: &Matrix3<f64>, J: f64) -> Matrix3<f64> {
    let (r0, r1, r2) = (F.row(0), F.row(1), F.row(2));
    Matrix3::from_rows(&[r1.cross(&r2), r2.cross(&r0), r0.cross(&r1)]) / J
}

/// `W(F)` (J/m³), given `J = det F > 0`.
#[allow(non_snake_case)]
pub(super) fn energy(mu: f64, lambda: f64, F: &Matrix3<f64>, J: f64) -> f64 {
    let lnJ = J.ln();
    0.5 * mu * (F.norm_squared() - 3.0) - mu * lnJ + 0.5 * lambda * lnJ * lnJ
}

/// `P = μ F + (λ ln J − μ) F⁻ᵀ` (Pa), given `J = det F > 0`.
#[allow(non_snake_case)]
pub(super) fn first_piola(mu: f64, lambda: f64, F: &Matrix3<f64>, J: f64) -> Matrix3<f64> {
    let G = inverse_transpose(F, J);
    F * mu + G * (lambda * J.ln() - mu)
}

/// `(W, P, A)` in one pass, given `J = det F > 0`.
#[allow(non_snake_case)]
pub(super) fn evaluate(
    mu: f64,
    lambda: f64,
    F: &Matrix3<f64>,
    J: f64,
) -> (f64, Matrix3<f64>, Mat9) {
    let lnJ = J.ln();
    let G = inverse_transpose(F, J);
    let c = lambda * lnJ - mu;
    let W = 0.5 * mu * (F.norm_squared() - 3.0) - mu * lnJ + 0.5 * lambda * lnJ * lnJ;
    let P = F * mu + G * c;
    let A = tensor4(|i, j, k, l| {
        mu * delta(i, k) * delta(j, l) + lambda * G[(i, j)] * G[(k, l)] - c * G[(i, l)] * G[(k, j)]
    });
    (W, P, A)
}

/// `dA = d/dt A(F + t H)` at `t = 0` (Pa per unit `H`), given `J = det F > 0`.
#[allow(non_snake_case)]
pub(super) fn tangent_derivative(
    mu: f64,
    lambda: f64,
    F: &Matrix3<f64>,
    H: &Matrix3<f64>,
    J: f64,
) -> Mat9 {
    let G = inverse_transpose(F, J);
    let c = lambda * J.ln() - mu;
    let dG = -(G * H.transpose() * G);
    let dc = lambda * G.dot(H);
    tensor4(|i, j, k, l| {
        lambda * (dG[(i, j)] * G[(k, l)] + G[(i, j)] * dG[(k, l)])
            - dc * G[(i, l)] * G[(k, j)]
            - c * (dG[(i, l)] * G[(k, j)] + G[(i, l)] * dG[(k, j)])
    })
}

#[cfg(test)]
#[allow(non_snake_case)]
mod tests {
    use super::super::test_support::{
        check_derivatives, fd_stress, fd_tangent, material, rel_err, rotation, sample_deformations,
    };
    use super::super::{Material, MaterialModel, vec_index};
    use super::inverse_transpose;
    use nalgebra::{Matrix3, Vector3};

    #[test]
    fn derivatives_match_finite_differences() {
        check_derivatives(MaterialModel::NeoHookean, 1e-6);
    }

    #[test]
    fn cofactor_inverse_transpose_matches_nalgebra() {
        for F in sample_deformations() {
            let G = inverse_transpose(&F, F.determinant());
            let G_ref = F.try_inverse().unwrap().transpose();
            assert!(rel_err(&G, &G_ref, 1.0) < 1e-14);
        }
    }

    #[test]
    fn energy_and_stress_are_frame_indifferent() {
        let m = material(MaterialModel::NeoHookean);
        let (mu, _) = m.lame();
        let R = rotation([0.7, -0.2, 1.0], 2.2);
        for (n, F) in sample_deformations().iter().enumerate() {
            let (W, P) = (m.energy_density(F).unwrap(), m.first_piola(F).unwrap());
            let RF = R * F;
            let W_r = m.energy_density(&RF).unwrap();
            assert!(
                (W_r - W).abs() <= 1e-12 * W.abs().max(mu),
                "sample {n}: {W_r} vs {W}"
            );
            let e = rel_err(&m.first_piola(&RF).unwrap(), &(R * P), mu);
            assert!(e < 1e-12, "sample {n}: P(RF) != R P(F), rel {e:e}");
        }
    }

    #[test]
    fn pure_rotation_is_stress_free() {
        let m = material(MaterialModel::NeoHookean);
        let R = rotation([1.0, 1.0, -2.0], 2.9);
        assert!(m.energy_density(&R).unwrap().abs() < 1e-9);
        assert!(m.first_piola(&R).unwrap().norm() < 1e-9 * m.young);
    }

    #[test]
    fn hydrostatic_state_matches_closed_form() {
        // F = s I: J = s^3, P = (mu s + (lambda ln J - mu) / s) I.
        let m = material(MaterialModel::NeoHookean);
        let (mu, lambda) = m.lame();
        let s: f64 = 0.9;
        let F = Matrix3::identity() * s;
        let expected = mu * s + (lambda * (s * s * s).ln() - mu) / s;
        let P = m.first_piola(&F).unwrap();
        assert!(rel_err(&P, &(Matrix3::identity() * expected), mu) < 1e-14);
        // dP_xx/dF_xx = mu + (lambda - c) / s^2 with c = lambda ln J - mu.
        let c = lambda * (s * s * s).ln() - mu;
        let A = m.tangent(&F).unwrap();
        let got = A[(vec_index(0, 0), vec_index(0, 0))];
        let want = mu + (lambda - c) / (s * s);
        assert!((got - want).abs() < 1e-12 * want, "{got} vs {want}");
    }

    #[test]
    fn energy_grows_without_bound_under_compression() {
        let m = material(MaterialModel::NeoHookean);
        let w = |s: f64| {
            m.energy_density(&Matrix3::from_diagonal(&Vector3::new(s, 1.0, 1.0)))
                .unwrap()
        };
        assert!(w(1e-3) > w(1e-2) && w(1e-2) > w(1e-1) && w(1e-1) > w(0.5));
        assert!(w(1e-6) > 1e2 * m.young);
    }

    #[test]
    fn finite_difference_checks_detect_a_wrong_derivative() {
        // Guards the checkers themselves: a 1e-4 relative error in the constants must show up.
        let F = sample_deformations()[0];
        let m = material(MaterialModel::NeoHookean);
        let wrong = Material {
            young: m.young * (1.0 + 1e-4),
            ..m
        };
        let (mu, _) = m.lame();
        let P_wrong = wrong.first_piola(&F).unwrap();
        assert!(rel_err(&fd_stress(&m, &F, 1e-6), &P_wrong, mu) > 1e-5);
        let A_wrong = wrong.tangent(&F).unwrap();
        assert!(rel_err(&fd_tangent(&m, &F, 1e-6), &A_wrong, mu) > 1e-5);
    }
}
