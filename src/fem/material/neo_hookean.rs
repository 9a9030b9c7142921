//! Compressible neo-Hookean (Bonet & Wood form).
//!
//! With `F = I + H` (`H` the displacement gradient), `J = det F` and `G = F⁻ᵀ`:
//!
//! `W = μ/2 (tr(FᵀF) − 3) − μ ln J + λ/2 (ln J)²` (J/m³),
//! `P = μ F + c G` with `c = λ ln J − μ` (Pa).
//!
//! # Evaluating from `H` without cancellation
//! At `F ≈ I` the textbook forms subtract nearly equal `O(1)` numbers. Everything is therefore
//! computed from `H` and `J − 1`:
//!
//! - `J − 1 = tr H + I₂(H) + det H` exactly (expansion of `det(I + H)`), with
//!   `I₂(H) = ½((tr H)² − tr(H²))` summed as the three principal 2×2 minors. The dispatcher
//!   in `mod.rs` computes it ([`super::det_minus_one`]) and passes it in.
//! - `ln J = ln_1p(J − 1)`.
//! - `tr(FᵀF) − 3 = 2 tr H + ‖H‖²`.
//! - `W = μ/2 ‖H‖² + μ (tr H − ln J) + λ/2 (ln J)²`, where the `O(H)` parts of `μ tr H` and
//!   `μ ln J` cancel. They are removed analytically:
//!   `tr H − ln J = −(I₂ + det H) + ((J − 1) − ln_1p(J − 1))`, and `x − ln_1p(x)` is summed by a
//!   series for small `|x|` ([`x_minus_ln_1p`]).
//! - `G − I = −G Hᵀ` (from `G Fᵀ = I`), so `F − G = H + G Hᵀ` and
//!   `P = μ (H + G Hᵀ) + λ ln J G`.
//!
//! # Tangent and its derivative
//! From `∂(ln J)/∂F = G` and `dG = −G dFᵀ G`, i.e. `∂G_ij/∂F_kl = −G_il G_kj`:
//!
//! `A_ijkl = μ δ_ik δ_jl + λ G_ij G_kl − c G_il G_kj`.
//!
//! Directional derivative along `dH` (= `dF`), with `dG = −G dHᵀ G` and `dc = λ (G : dH)`:
//!
//! `dA_ijkl = λ (dG_ij G_kl + G_ij dG_kl) − dc G_il G_kj − c (dG_il G_kj + G_il dG_kj)`.
//!
//! Both are `O(1)` at `F ≈ I` and have no cancellation problem; they use the same `G` and
//! `ln J` as the stress.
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

/// `x − ln(1 + x)` for `x > −1`, accurate to a few ulps also when `|x|` is tiny (where the
/// direct difference would cancel: the result is about `x²/2`).
///
/// For `|x| < 1/4` it uses `ln(1 + x) = 2 atanh(u)` with `u = x / (2 + x)`, and `x − 2u = u x`:
/// `x − ln(1 + x) = u x − 2 u³ (1/3 + u²/5 + u⁴/7 + …)`. There `|u| < 1/7`, so 12 terms
/// are far below round-off. Beyond, `x − ln_1p(x)` loses at most a few bits.
fn x_minus_ln_1p(x: f64) -> f64 {
    if x.abs() < 0.25 {
        let u = x / (2.0 + x);
        let u2 = u * u;
        let series = (1..=12u32)
            .rev()
            .fold(0.0, |s, k| s * u2 + 1.0 / f64::from(2 * k + 1));
        u * x - 2.0 * u * u2 * series
    } else {
        x - x.ln_1p()
    }
}

/// Kinematic quantities shared by the stress, tangent and its derivative.
#[allow(non_snake_case)]
struct Kinematics {
    /// `ln J = ln_1p(J − 1)`.
    lnJ: f64,
    /// `G = F⁻ᵀ`.
    G: Matrix3<f64>,
}

#[allow(non_snake_case)]
fn kinematics(H: &Matrix3<f64>, jm1: f64) -> Kinematics {
    let F = Matrix3::identity() + H;
    Kinematics {
        lnJ: jm1.ln_1p(),
        G: inverse_transpose(&F, 1.0 + jm1),
    }
}

/// `W(H)` (J/m³), given `jm1 = J − 1 = det(I + H) − 1` with `J > 0`.
#[allow(non_snake_case)]
pub(super) fn energy(mu: f64, lambda: f64, H: &Matrix3<f64>, jm1: f64) -> f64 {
    let lnJ = jm1.ln_1p();
    // tr H − ln J = (tr H − (J − 1)) + ((J − 1) − ln J), with tr H − (J − 1) = −(I₂ + det H).
    let trH_minus_lnJ = -(super::second_invariant(H) + H.determinant()) + x_minus_ln_1p(jm1);
    0.5 * mu * H.norm_squared() + mu * trH_minus_lnJ + 0.5 * lambda * lnJ * lnJ
}

/// `P = μ (H + G Hᵀ) + λ ln J G` (Pa) from the shared kinematics.
#[allow(non_snake_case)]
fn stress(mu: f64, lambda: f64, H: &Matrix3<f64>, k: &Kinematics) -> Matrix3<f64> {
    (H + k.G * H.transpose()) * mu + k.G * (lambda * k.lnJ)
}

/// `P(H)` (Pa), given `jm1 = J − 1` with `J > 0`.
#[allow(non_snake_case)]
pub(super) fn first_piola(mu: f64, lambda: f64, H: &Matrix3<f64>, jm1: f64) -> Matrix3<f64> {
    stress(mu, lambda, H, &kinematics(H, jm1))
}

/// `(W, P, A)` in one pass, given `jm1 = J − 1` with `J > 0`.
#[allow(non_snake_case)]
pub(super) fn evaluate(
    mu: f64,
    lambda: f64,
    H: &Matrix3<f64>,
    jm1: f64,
) -> (f64, Matrix3<f64>, Mat9) {
    let kin = kinematics(H, jm1);
    let G = kin.G;
    let c = lambda * kin.lnJ - mu;
    let A = tensor4(|i, j, k, l| {
        mu * delta(i, k) * delta(j, l) + lambda * G[(i, j)] * G[(k, l)] - c * G[(i, l)] * G[(k, j)]
    });
    (energy(mu, lambda, H, jm1), stress(mu, lambda, H, &kin), A)
}

/// `dA = d/dt A(H + t dH)` at `t = 0` (Pa per unit `dH`), given `jm1 = J − 1` with `J > 0`.
#[allow(non_snake_case)]
pub(super) fn tangent_derivative(
    mu: f64,
    lambda: f64,
    H: &Matrix3<f64>,
    dH: &Matrix3<f64>,
    jm1: f64,
) -> Mat9 {
    let Kinematics { lnJ, G } = kinematics(H, jm1);
    let c = lambda * lnJ - mu;
    let dG = -(G * dH.transpose() * G);
    let dc = lambda * G.dot(dH);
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
        check_derivatives, check_grad_derivatives, check_tiny_strain, fd_stress, fd_tangent,
        material, rel_err, rotation, sample_deformations,
    };
    use super::super::{Material, MaterialModel, vec_index};
    use super::{inverse_transpose, x_minus_ln_1p};
    use nalgebra::{Matrix3, Vector3};

    #[test]
    fn derivatives_match_finite_differences() {
        check_derivatives(MaterialModel::NeoHookean, 1e-6);
    }

    #[test]
    fn grad_derivatives_match_finite_differences_and_f_versions() {
        check_grad_derivatives(MaterialModel::NeoHookean, 1e-6);
    }

    #[test]
    fn tiny_strain_matches_linearized_response() {
        check_tiny_strain(MaterialModel::NeoHookean, 1e-9);
    }

    #[test]
    fn f_based_path_loses_tiny_strains_that_the_grad_path_keeps() {
        // The point of the H-based API. At H = 1e-9 H0 the textbook F formulas lose the energy
        // to cancellation (its O(H) terms cancel, leaving O(H^2)), and every F-based stress
        // carries the ~eps/s ≈ 1e-7 error from rounding H when F = I + H is formed, about 100x
        // the grad path (whose remaining difference from C:H0 is the O(s) nonlinearity).
        let e = check_tiny_strain(MaterialModel::NeoHookean, 1e-9);
        assert!(e.w_textbook > 1e-6, "{e:?}");
        assert!(e.w_f_api > 10.0 * e.w_grad, "{e:?}");
        assert!(e.p_textbook > 10.0 * e.p_grad, "{e:?}");
        assert!(e.p_f_api > 10.0 * e.p_grad, "{e:?}");
        // At H = 1e-11 H0 the F-based stress error also exceeds 1e-6; the grad path does not.
        let e = check_tiny_strain(MaterialModel::NeoHookean, 1e-11);
        assert!(e.p_textbook > 1e-6 && e.p_f_api > 1e-6, "{e:?}");
        assert!(e.w_textbook > 1e-6 && e.w_f_api > 1e-6, "{e:?}");
    }

    #[test]
    fn x_minus_ln_1p_is_accurate_near_zero_and_continuous() {
        // Against the Taylor series x^2/2 - x^3/3 + x^4/4 - x^5/5 (truncation < 1e-25 rel).
        for x in [1e-12, -3e-9, 1e-5, -2e-5] {
            let taylor = x * x * (0.5 - x / 3.0 + x * x / 4.0 - x * x * x / 5.0);
            let got = x_minus_ln_1p(x);
            assert!(
                (got - taylor).abs() <= 2.0 * f64::EPSILON * taylor,
                "{x}: {got:e}"
            );
        }
        assert_eq!(x_minus_ln_1p(0.0), 0.0);
        // Both branches agree with the direct formula where it is still accurate.
        for x in [-0.5, -0.2499, -0.1, 0.1, 0.2499, 0.2501, 2.0] {
            let direct = x - f64::ln_1p(x);
            let got = x_minus_ln_1p(x);
            assert!(
                (got - direct).abs() < 1e-14 * direct,
                "{x}: {got} vs {direct}"
            );
        }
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
