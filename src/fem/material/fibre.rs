//! A family of fibres that resist stretching only: the reinforcement of a fibre-reinforced
//! elastomer (the circumferential windings of a pneumatic actuator that keep its chambers from
//! ballooning).
//!
//! With `a` the fibre direction in the reference configuration (unit), `b = F a` its image
//! and `I₄ = b · b` the squared fibre stretch, the fibres store
//!
//! `W_f = k/8 ⟨I₄ − 1⟩²`, where `⟨x⟩ = max(x, 0)`,
//!
//! added to the isotropic matrix's energy. `k` (Pa) is the fibres' small-strain modulus
//! along `a`: for a small fibre strain `ε`, `I₄ − 1 ≈ 2 ε` and `W_f ≈ k ε² / 2`. The fibres
//! carry no compression (a fibre under compression buckles): `W_f`, the stress and the energy
//! are continuous at `I₄ = 1`, the tangent jumps there (the matrix alone below, matrix plus
//! fibres above). Energy depends on `F` only through `C = FᵀF`, so it is frame-indifferent.
//!
//! With `x = I₄ − 1 > 0` (every term is zero for `x ≤ 0`):
//!
//! - `P = ∂W_f/∂F = (k/2) x b ⊗ a`,
//! - `A_ijkl = k b_i a_j b_k a_l + (k/2) x δ_ik a_j a_l`,
//! - along `dH`, with `db = dH a`:
//!   `dA_ijkl = k (db_i a_j b_k a_l + b_i a_j db_k a_l) + k (b · db) δ_ik a_j a_l`.
//!
//! `x` is computed from `H` as `2 a·(H a) + |H a|²`, without forming `|F a|² − 1`, so tiny
//! strains keep their relative accuracy.

use nalgebra::{Matrix3, Vector3};

use super::{Mat9, delta, tensor4};

/// `x = I₄ − 1 = 2 a·(H a) + |H a|²` and `b = F a = a + H a`.
#[allow(non_snake_case)]
fn stretch(a: &Vector3<f64>, H: &Matrix3<f64>) -> (f64, Vector3<f64>) {
    let ha = H * a;
    (2.0 * a.dot(&ha) + ha.norm_squared(), a + ha)
}

/// `W_f` (J/m³).
#[allow(non_snake_case)]
pub(super) fn energy(k: f64, a: &Vector3<f64>, H: &Matrix3<f64>) -> f64 {
    let (x, _) = stretch(a, H);
    if x > 0.0 { k / 8.0 * x * x } else { 0.0 }
}

/// `P_f` (Pa).
#[allow(non_snake_case)]
pub(super) fn first_piola(k: f64, a: &Vector3<f64>, H: &Matrix3<f64>) -> Matrix3<f64> {
    let (x, b) = stretch(a, H);
    if x > 0.0 {
        b * a.transpose() * (k / 2.0 * x)
    } else {
        Matrix3::zeros()
    }
}

/// `(W_f, P_f, A_f)`.
#[allow(non_snake_case)]
pub(super) fn evaluate(k: f64, a: &Vector3<f64>, H: &Matrix3<f64>) -> (f64, Matrix3<f64>, Mat9) {
    let (x, b) = stretch(a, H);
    if x <= 0.0 {
        return (0.0, Matrix3::zeros(), Mat9::zeros());
    }
    let W = k / 8.0 * x * x;
    let P = b * a.transpose() * (k / 2.0 * x);
    let A = tensor4(|i, j, kk, l| {
        k * b[i] * a[j] * b[kk] * a[l] + k / 2.0 * x * delta(i, kk) * a[j] * a[l]
    });
    (W, P, A)
}

/// `dA_f` along `dH` (Pa per unit `dH`).
#[allow(non_snake_case)]
pub(super) fn tangent_derivative(
    k: f64,
    a: &Vector3<f64>,
    H: &Matrix3<f64>,
    dH: &Matrix3<f64>,
) -> Mat9 {
    let (x, b) = stretch(a, H);
    if x <= 0.0 {
        return Mat9::zeros();
    }
    let db = dH * a;
    let bdb = b.dot(&db);
    tensor4(|i, j, kk, l| {
        k * (db[i] * a[j] * b[kk] * a[l] + b[i] * a[j] * db[kk] * a[l])
            + k * bdb * delta(i, kk) * a[j] * a[l]
    })
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{
        fd_stress, fd_tangent, fd_tangent_derivative, rel_err, rotation, sample_deformations,
        sample_directions,
    };
    use super::super::{Material, MaterialModel};
    use nalgebra::{Matrix3, Vector3};

    const K: f64 = 5.0e6;

    fn reinforced(model: MaterialModel, a: [f64; 3]) -> Material {
        Material::try_new(model, 2.5e5, 0.45, 1070.0)
            .unwrap()
            .with_fibre(K, Vector3::from(a))
            .unwrap()
    }

    fn directions() -> [[f64; 3]; 4] {
        [
            [1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0],
            [1.0, 1.0, 0.0],
            [0.3, -0.5, 0.8],
        ]
    }

    /// W → P → A → dA agree with central differences for fibres in tension, in every model,
    /// and A, dA are symmetric. Samples whose fibres are within 1 % of their rest length
    /// (where the tangent jumps) are skipped; enough remain.
    #[test]
    #[allow(non_snake_case)]
    fn derivatives_match_finite_differences_with_stretched_fibres() {
        let mut checked = 0;
        for model in [
            MaterialModel::Linear,
            MaterialModel::Stvk,
            MaterialModel::NeoHookean,
        ] {
            for a in directions() {
                let m = reinforced(model, a);
                let av = Vector3::from(a).normalize();
                for (n, F) in sample_deformations().iter().enumerate() {
                    let x = (F * av).norm_squared() - 1.0;
                    if x.abs() < 0.02 {
                        continue;
                    }
                    let (W, P, A) = m.evaluate(F).unwrap();
                    assert_eq!(Some(W), m.energy_density(F));
                    assert_eq!(Some(P), m.first_piola(F));
                    let scale = K;
                    let e = rel_err(&fd_stress(&m, F, 1e-6), &P, scale);
                    assert!(e < 1e-6, "{model:?} a {a:?} sample {n}: W -> P {e:e}");
                    let e = rel_err(&fd_tangent(&m, F, 1e-6), &A, scale);
                    assert!(e < 1e-6, "{model:?} a {a:?} sample {n}: P -> A {e:e}");
                    assert!(rel_err(&A.transpose(), &A, scale) < 1e-14);
                    for H in sample_directions() {
                        let dA = m.tangent_derivative(F, &H).unwrap();
                        let e = rel_err(&fd_tangent_derivative(&m, F, &H, 1e-6), &dA, scale);
                        assert!(e < 1e-6, "{model:?} a {a:?} sample {n}: A -> dA {e:e}");
                        assert!(rel_err(&dA.transpose(), &dA, scale) < 1e-14);
                    }
                    if x > 0.0 {
                        checked += 1;
                    }
                }
            }
        }
        assert!(checked >= 15, "only {checked} samples had stretched fibres");
    }

    /// Fibres under compression carry nothing: every value is the matrix's.
    #[test]
    #[allow(non_snake_case)]
    fn compressed_fibres_add_nothing() {
        for model in [
            MaterialModel::Linear,
            MaterialModel::Stvk,
            MaterialModel::NeoHookean,
        ] {
            let plain = Material::try_new(model, 2.5e5, 0.45, 1070.0).unwrap();
            let m = reinforced(model, [1.0, 0.0, 0.0]);
            let F = rotation([0.2, 1.0, 0.4], 0.7)
                * Matrix3::from_diagonal(&Vector3::new(0.9, 1.1, 1.05));
            assert_eq!(m.evaluate(&F), plain.evaluate(&F));
            let H = sample_directions()[0];
            assert_eq!(
                m.tangent_derivative(&F, &H),
                plain.tangent_derivative(&F, &H)
            );
        }
    }

    /// Uniaxial stretch λ along the fibres: the fibres' stress is `P_11 = k/2 (λ² − 1) λ`
    /// (from `W_f = k/8 (λ² − 1)²`), `k ε` for a small strain; the energy is the same after
    /// any rotation (frame indifference), and the stress rotates with it.
    #[test]
    #[allow(non_snake_case)]
    fn uniaxial_stretch_along_the_fibres_gives_the_closed_form() {
        let plain = Material::try_new(MaterialModel::NeoHookean, 2.5e5, 0.45, 0.0).unwrap();
        let m = plain.with_fibre(K, Vector3::x()).unwrap();
        for lambda in [1.0 + 1e-7, 1.01, 1.3, 2.0] {
            let F = Matrix3::from_diagonal(&Vector3::new(lambda, 1.0, 1.0));
            let Pf = m.first_piola(&F).unwrap() - plain.first_piola(&F).unwrap();
            // λ² − 1 as (2 + h) h with h = λ − 1 (exact in floating point here).
            let h = lambda - 1.0;
            let want = K / 2.0 * ((2.0 + h) * h) * lambda;
            assert!(
                (Pf[(0, 0)] - want).abs() <= 1e-12 * want.abs(),
                "λ {lambda}"
            );
            assert!(Pf.iter().enumerate().all(|(i, v)| i == 0 || *v == 0.0));
            if h < 1e-3 {
                // A rotated F near a rotation has H = QF − I of order 1: its round-off would
                // swamp the tiny fibre strain.
                continue;
            }
            let Q = rotation([1.0, -2.0, 0.5], 2.2);
            let W = m.energy_density(&F).unwrap();
            let WQ = m.energy_density(&(Q * F)).unwrap();
            assert!((W - WQ).abs() <= 1e-12 * W.abs());
            let PQ = m.first_piola(&(Q * F)).unwrap();
            assert!(rel_err(&PQ, &(Q * m.first_piola(&F).unwrap()), K) < 1e-12);
        }
        // Small strain: P_f ≈ k ε to first order, from H directly (no cancellation).
        let eps = 1e-9;
        let H = Matrix3::from_diagonal(&Vector3::new(eps, 0.0, 0.0));
        let Pf = m.first_piola_grad(&H).unwrap() - plain.first_piola_grad(&H).unwrap();
        assert!((Pf[(0, 0)] / (K * eps) - 1.0).abs() < 1e-8);
    }

    #[test]
    fn fibre_parameters_are_checked_and_named() {
        let m = Material::try_new(MaterialModel::Linear, 1.0, 0.3, 0.0).unwrap();
        assert!(
            m.with_fibre(0.0, Vector3::x())
                .unwrap_err()
                .contains("stiffness")
        );
        assert!(
            m.with_fibre(f64::NAN, Vector3::x())
                .unwrap_err()
                .contains("stiffness")
        );
        assert!(
            m.with_fibre(1.0, Vector3::zeros())
                .unwrap_err()
                .contains("direction")
        );
        let f = m
            .with_fibre(2.0, Vector3::new(0.0, 3.0, 4.0))
            .unwrap()
            .fibre
            .unwrap();
        assert!((f.direction - Vector3::new(0.0, 0.6, 0.8)).norm() < 1e-15);
        // a and −a are the same fibres.
        let a = m.with_fibre(2.0, Vector3::y()).unwrap();
        assert!(a.same_as(&a.with_fibre_direction(-Vector3::y())));
        assert!(!a.same_as(&a.with_fibre_direction(Vector3::x())));
        assert!(!a.same_as(&m));
    }
}
