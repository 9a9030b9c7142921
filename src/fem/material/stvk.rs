//! Saint Venant–Kirchhoff: Hooke's law in Green–Lagrange strain.
//!
//! `E = (FᵀF − I)/2`, `W = μ E:E + λ/2 (tr E)²` (J/m³),
//! `S = 2μ E + λ tr(E) I` (second Piola–Kirchhoff, Pa) and `P = F S` (Pa).
//!
//! Tangent (from `dP = dF S + F dS`, `dE = sym(Fᵀ dF)`, `dS = 2μ dE + λ tr(dE) I`, and
//! `tr(dE) = F : dF`), with `B = F Fᵀ`:
//!
//! `A_ijkl = δ_ik S_lj + μ (F_il F_kj + B_ik δ_jl) + λ F_ij F_kl`.
//!
//! Its directional derivative along `H` replaces each factor by its derivative, with
//! `dS = 2μ sym(Fᵀ H) + λ (F : H) I` and `dB = H Fᵀ + F Hᵀ`:
//!
//! `dA_ijkl = δ_ik dS_lj + μ (H_il F_kj + F_il H_kj + dB_ik δ_jl) + λ (H_ij F_kl + F_ij H_kl)`.
//!
//! StVK is frame-indifferent but softens and loses stability under strong compression. Its
//! energy is finite for every `F`, even inverted ones; `det F ≤ 0` is rejected by the
//! dispatcher in `mod.rs` so that all models treat inversion alike.

use nalgebra::Matrix3;

use super::{Mat9, delta, tensor4};

/// Green–Lagrange strain `E` and second Piola–Kirchhoff stress `S` (Pa).
#[allow(non_snake_case)]
fn strain_and_pk2(mu: f64, lambda: f64, F: &Matrix3<f64>) -> (Matrix3<f64>, Matrix3<f64>) {
    let E = (F.transpose() * F - Matrix3::identity()) * 0.5;
    let S = E * (2.0 * mu) + Matrix3::identity() * (lambda * E.trace());
    (E, S)
}

/// `W = μ E:E + λ/2 (tr E)²` (J/m³).
#[allow(non_snake_case)]
fn energy_from_strain(mu: f64, lambda: f64, E: &Matrix3<f64>) -> f64 {
    let tr = E.trace();
    mu * E.norm_squared() + 0.5 * lambda * tr * tr
}

/// `W(F)` (J/m³).
#[allow(non_snake_case)]
pub(super) fn energy(mu: f64, lambda: f64, F: &Matrix3<f64>) -> f64 {
    let E = (F.transpose() * F - Matrix3::identity()) * 0.5;
    energy_from_strain(mu, lambda, &E)
}

/// `P = F S` (Pa).
#[allow(non_snake_case)]
pub(super) fn first_piola(mu: f64, lambda: f64, F: &Matrix3<f64>) -> Matrix3<f64> {
    let (_, S) = strain_and_pk2(mu, lambda, F);
    F * S
}

/// `(W, P, A)` in one pass.
#[allow(non_snake_case)]
pub(super) fn evaluate(mu: f64, lambda: f64, F: &Matrix3<f64>) -> (f64, Matrix3<f64>, Mat9) {
    let (E, S) = strain_and_pk2(mu, lambda, F);
    let B = F * F.transpose();
    let A = tensor4(|i, j, k, l| {
        delta(i, k) * S[(l, j)]
            + mu * (F[(i, l)] * F[(k, j)] + B[(i, k)] * delta(j, l))
            + lambda * F[(i, j)] * F[(k, l)]
    });
    (energy_from_strain(mu, lambda, &E), F * S, A)
}

/// `dA = d/dt A(F + t H)` at `t = 0` (Pa per unit `H`).
#[allow(non_snake_case)]
pub(super) fn tangent_derivative(mu: f64, lambda: f64, F: &Matrix3<f64>, H: &Matrix3<f64>) -> Mat9 {
    let FtH = F.transpose() * H;
    let dE = (FtH + FtH.transpose()) * 0.5;
    let dS = dE * (2.0 * mu) + Matrix3::identity() * (lambda * dE.trace());
    let HFt = H * F.transpose();
    let dB = HFt + HFt.transpose();
    tensor4(|i, j, k, l| {
        delta(i, k) * dS[(l, j)]
            + mu * (H[(i, l)] * F[(k, j)] + F[(i, l)] * H[(k, j)] + dB[(i, k)] * delta(j, l))
            + lambda * (H[(i, j)] * F[(k, l)] + F[(i, j)] * H[(k, l)])
    })
}

#[cfg(test)]
#[allow(non_snake_case)]
mod tests {
    use super::super::test_support::{
        check_derivatives, material, rel_err, rotation, sample_deformations,
    };
    use super::super::{MaterialModel, vec_index};
    use nalgebra::Matrix3;

    #[test]
    fn derivatives_match_finite_differences() {
        check_derivatives(MaterialModel::Stvk, 1e-6);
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
