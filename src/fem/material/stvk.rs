//! Saint Venant–Kirchhoff: Hooke's law in Green–Lagrange strain.
//!
//! With the displacement gradient `H = F − I`:
//! `E = (FᵀF − I)/2 = (H + Hᵀ + HᵀH)/2`, `W = μ E:E + λ/2 (tr E)²` (J/m³),
//! `S = 2μ E + λ tr(E) I` (second Piola–Kirchhoff, Pa) and `P = F S = S + H S` (Pa).
//! `E` and `P` are formed from `H` directly, so a tiny `H` keeps all its bits (forming `FᵀF − I`
//! would cancel the leading 1s).
//!
//! Tangent (from `dP = dF S + F dS`, `dE = sym(Fᵀ dF)`, `dS = 2μ dE + λ tr(dE) I`, and
//! `tr(dE) = F : dF`), with `B = F Fᵀ`:
//!
//! `A_ijkl = δ_ik S_lj + μ (F_il F_kj + B_ik δ_jl) + λ F_ij F_kl`.
//!
//! Its directional derivative along `dH` (= `dF`) replaces each factor by its derivative, with
//! `dS = 2μ sym(Fᵀ dH) + λ (F : dH) I` and `dB = dH Fᵀ + F dHᵀ`:
//!
//! `dA_ijkl = δ_ik dS_lj + μ (dH_il F_kj + F_il dH_kj + dB_ik δ_jl) + λ (dH_ij F_kl + F_ij dH_kl)`.
//!
//! The tangent and its derivative are `O(1)` at `F ≈ I` and have no cancellation problem; they
//! use `F = I + H`.
//!
//! StVK is frame-indifferent but softens and loses stability under strong compression. Its
//! energy is finite for every `F`, even inverted ones; `det F ≤ 0` is rejected by the
//! dispatcher in `mod.rs` so that all models treat inversion alike.

use nalgebra::Matrix3;

use super::{Mat9, delta, tensor4};

/// Green–Lagrange strain `E = (H + Hᵀ + HᵀH)/2` from the displacement gradient `H`.
#[allow(non_snake_case)]
fn green_strain(H: &Matrix3<f64>) -> Matrix3<f64> {
    let Ht = H.transpose();
    (H + Ht + Ht * H) * 0.5
}

/// Second Piola–Kirchhoff stress `S = 2μ E + λ tr(E) I` (Pa).
#[allow(non_snake_case)]
fn pk2(mu: f64, lambda: f64, E: &Matrix3<f64>) -> Matrix3<f64> {
    E * (2.0 * mu) + Matrix3::identity() * (lambda * E.trace())
}

/// `W = μ E:E + λ/2 (tr E)²` (J/m³).
#[allow(non_snake_case)]
fn energy_from_strain(mu: f64, lambda: f64, E: &Matrix3<f64>) -> f64 {
    let tr = E.trace();
    mu * E.norm_squared() + 0.5 * lambda * tr * tr
}

/// `W(H)` (J/m³).
#[allow(non_snake_case)]
pub(super) fn energy(mu: f64, lambda: f64, H: &Matrix3<f64>) -> f64 {
    energy_from_strain(mu, lambda, &green_strain(H))
}

/// `P = (I + H) S = S + H S` (Pa).
#[allow(non_snake_case)]
pub(super) fn first_piola(mu: f64, lambda: f64, H: &Matrix3<f64>) -> Matrix3<f64> {
    let S = pk2(mu, lambda, &green_strain(H));
    S + H * S
}

/// `(W, P, A)` in one pass, from `H`.
#[allow(non_snake_case)]
pub(super) fn evaluate(mu: f64, lambda: f64, H: &Matrix3<f64>) -> (f64, Matrix3<f64>, Mat9) {
    let E = green_strain(H);
    let S = pk2(mu, lambda, &E);
    let F = Matrix3::identity() + H;
    let B = F * F.transpose();
    let A = tensor4(|i, j, k, l| {
        delta(i, k) * S[(l, j)]
            + mu * (F[(i, l)] * F[(k, j)] + B[(i, k)] * delta(j, l))
            + lambda * F[(i, j)] * F[(k, l)]
    });
    (energy_from_strain(mu, lambda, &E), S + H * S, A)
}

/// `dA = d/dt A(H + t dH)` at `t = 0` (Pa per unit `dH`).
#[allow(non_snake_case)]
pub(super) fn tangent_derivative(
    mu: f64,
    lambda: f64,
    H: &Matrix3<f64>,
    dH: &Matrix3<f64>,
) -> Mat9 {
    let F = Matrix3::identity() + H;
    let FtdH = F.transpose() * dH;
    let dE = (FtdH + FtdH.transpose()) * 0.5;
    let dS = dE * (2.0 * mu) + Matrix3::identity() * (lambda * dE.trace());
    let dHFt = dH * F.transpose();
    let dB = dHFt + dHFt.transpose();
    tensor4(|i, j, k, l| {
        delta(i, k) * dS[(l, j)]
            + mu * (dH[(i, l)] * F[(k, j)] + F[(i, l)] * dH[(k, j)] + dB[(i, k)] * delta(j, l))
            + lambda * (dH[(i, j)] * F[(k, l)] + F[(i, j)] * dH[(k, l)])
    })
}

#[cfg(test)]
#[allow(non_snake_case)]
mod tests {
    use super::super::test_support::{
        check_derivatives, check_grad_derivatives, check_tiny_strain, material, rel_err, rotation,
        sample_deformations,
    };
    use super::super::{MaterialModel, vec_index};
    use nalgebra::Matrix3;

    #[test]
    fn derivatives_match_finite_differences() {
        check_derivatives(MaterialModel::Stvk, 1e-6);
    }

    #[test]
    fn grad_derivatives_match_finite_differences_and_f_versions() {
        check_grad_derivatives(MaterialModel::Stvk, 1e-6);
    }

    #[test]
    fn tiny_strain_matches_linearized_response() {
        check_tiny_strain(MaterialModel::Stvk, 1e-9);
    }

    #[test]
    fn energy_and_stress_are_frame_indifferent() {
        let m = material(MaterialModel::Stvk);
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
        let m = material(MaterialModel::Stvk);
        let R = rotation([1.0, 1.0, -2.0], 2.9);
        assert!(m.energy_density(&R).unwrap().abs() < 1e-9);
        assert!(m.first_piola(&R).unwrap().norm() < 1e-9 * m.young);
    }

    #[test]
    fn uniaxial_stretch_matches_closed_form() {
        // F = diag(s, 1, 1): E_xx = (s^2 - 1)/2, S_xx = (2 mu + lambda) E_xx, P_xx = s S_xx,
        // P_yy = P_zz = lambda E_xx.
        let m = material(MaterialModel::Stvk);
        let (mu, lambda) = m.lame();
        let s = 1.3;
        let F = Matrix3::from_diagonal(&nalgebra::Vector3::new(s, 1.0, 1.0));
        let Exx = 0.5 * (s * s - 1.0);
        let P = m.first_piola(&F).unwrap();
        assert!((P[(0, 0)] - s * (2.0 * mu + lambda) * Exx).abs() < 1e-9 * m.young);
        assert!((P[(1, 1)] - lambda * Exx).abs() < 1e-9 * m.young);
        assert!((P[(2, 2)] - lambda * Exx).abs() < 1e-9 * m.young);
        let A = m.tangent(&F).unwrap();
        // dP_xx/dF_xx = S_xx + (2 mu + lambda) s^2.
        let expected = (2.0 * mu + lambda) * (Exx + s * s);
        let got = A[(vec_index(0, 0), vec_index(0, 0))];
        assert!(
            (got - expected).abs() < 1e-9 * expected,
            "{got} vs {expected}"
        );
    }
}
