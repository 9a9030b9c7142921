//! A family of fibres that resist stretching only: the reinforcement of a fibre-reinforced
//! elastomer (the circumferential windings of a pneumatic actuator that keep its chambers from
//! ballooning).
//!
//! With `a` the fibre direction in the reference configuration (unit), `b = F a` its image
//! and `x = I₄ − 1 = |b|² − 1` (the squared fibre stretch minus one), the fibres store
//!
//! `W_f = k/8 h(x)`,
//!
//! added to the isotropic matrix's energy. `k` (Pa) is the fibres' small-strain modulus
//! along `a`: for a small fibre strain `ε`, `x ≈ 2 ε` and `W_f ≈ k ε² / 2`. The fibres carry
//! no compression (a fibre under compression buckles), and they take up load smoothly:
//!
//! - `h(x) = 0` for `x ≤ 0` (slack);
//! - `h(x) = 4x³/(3w) − x⁴/(2w²)` for `0 < x < w` (taking up load);
//! - `h(x) = x² − w²/6` for `x ≥ w` (taut: the stress is exactly that of `k/8 x²`),
//!
//! where `w = (1 + ε_t)² − 1` for the transition strain `ε_t` ([`super::Fibre::transition`],
//! default [`super::FIBRE_TRANSITION`]). `h`, `h'` and `h''` are continuous (`h''` rises from
//! 0 to a peak of 8/3 at `x = 2w/3` and is 2 from `w` on), so the energy is twice continuously
//! differentiable: the tangent is continuous, and so are the sensitivities `dq/du` of an
//! equilibrium and the gradient of a ray's distance. With `ε_t = 0` the law is the sharp
//! `k/8 ⟨x⟩²`, whose tangent jumps at `x = 0`: a ray's optimum where fibres go slack then sits
//! on a kink of the distance, which costs projected Newton many iterations (docs/pneumatic.md,
//! "Fibres that take up load smoothly"). Inside the window the fibres are a little softer
//! than the sharp law (`h'(x) = 2x − 2x (1 − x/w)²`); at rest (`x = 0`) energy, stress and the
//! fibres' tangent are zero, as for the sharp law.
//!
//! With `h′, h″, h‴` the derivatives of `h` (all zero for `x ≤ 0`):
//!
//! - `P = ∂W_f/∂F = (k/4) h′ b ⊗ a`,
//! - `A_ijkl = (k/2) h″ b_i a_j b_k a_l + (k/4) h′ δ_ik a_j a_l`,
//! - along `dH`, with `db = dH a`:
//!   `dA_ijkl = k h‴ (b · db) b_i a_j b_k a_l + (k/2) h″ (db_i a_j b_k a_l + b_i a_j db_k a_l)
//!   + (k/2) h″ (b · db) δ_ik a_j a_l`.
//!
//! `x` is computed from `H` as `2 a·(H a) + |H a|²`, without forming `|F a|² − 1`, so tiny
//! strains keep their relative accuracy.

use nalgebra::{Matrix3, Vector3};

use super::{Fibre, Mat9, delta, tensor4};

/// `w = (1 + ε_t)² − 1`, the end of the transition window in `x = I₄ − 1`.
pub(super) fn window(transition: f64) -> f64 {
    transition * (2.0 + transition)
}

/// `(h, h′, h″, h‴)` at `x > 0` for the window `w ≥ 0` (module docs).
fn h(x: f64, w: f64) -> (f64, f64, f64, f64) {
    if x >= w {
        (x * x - w * w / 6.0, 2.0 * x, 2.0, 0.0)
    } else {
        let s = x / w;
        (
            x * x * s * (4.0 / 3.0 - 0.5 * s),
            x * s * (4.0 - 2.0 * s),
            s * (8.0 - 6.0 * s),
            (8.0 - 12.0 * s) / w,
        )
    }
}

/// `x = I₄ − 1 = 2 a·(H a) + |H a|²` and `b = F a = a + H a`.
#[allow(non_snake_case)]
fn stretch(a: &Vector3<f64>, H: &Matrix3<f64>) -> (f64, Vector3<f64>) {
    let ha = H * a;
    (2.0 * a.dot(&ha) + ha.norm_squared(), a + ha)
}

/// `W_f` (J/m³).
#[allow(non_snake_case)]
pub(super) fn energy(f: &Fibre, H: &Matrix3<f64>) -> f64 {
    let (x, _) = stretch(&f.direction, H);
    if x > 0.0 {
        f.stiffness / 8.0 * h(x, window(f.transition)).0
    } else {
        0.0
    }
}

/// `P_f` (Pa).
#[allow(non_snake_case)]
pub(super) fn first_piola(f: &Fibre, H: &Matrix3<f64>) -> Matrix3<f64> {
    let a = &f.direction;
    let (x, b) = stretch(a, H);
    if x > 0.0 {
        b * a.transpose() * (f.stiffness / 4.0 * h(x, window(f.transition)).1)
    } else {
        Matrix3::zeros()
    }
}

/// `(W_f, P_f, A_f)`.
#[allow(non_snake_case)]
pub(super) fn evaluate(f: &Fibre, H: &Matrix3<f64>) -> (f64, Matrix3<f64>, Mat9) {
    let (k, a) = (f.stiffness, &f.direction);
    let (x, b) = stretch(a, H);
    if x <= 0.0 {
        return (0.0, Matrix3::zeros(), Mat9::zeros());
    }
    let (h0, h1, h2, _) = h(x, window(f.transition));
    let W = k / 8.0 * h0;
    let P = b * a.transpose() * (k / 4.0 * h1);
    let A = tensor4(|i, j, kk, l| {
        k / 2.0 * h2 * b[i] * a[j] * b[kk] * a[l] + k / 4.0 * h1 * delta(i, kk) * a[j] * a[l]
    });
    (W, P, A)
}

/// `dA_f` along `dH` (Pa per unit `dH`).
#[allow(non_snake_case)]
pub(super) fn tangent_derivative(f: &Fibre, H: &Matrix3<f64>, dH: &Matrix3<f64>) -> Mat9 {
    let (k, a) = (f.stiffness, &f.direction);
    let (x, b) = stretch(a, H);
    if x <= 0.0 {
        return Mat9::zeros();
    }
    let (_, _, h2, h3) = h(x, window(f.transition));
    let db = dH * a;
    let bdb = b.dot(&db);
    tensor4(|i, j, kk, l| {
        k * h3 * bdb * b[i] * a[j] * b[kk] * a[l]
            + k / 2.0 * h2 * (db[i] * a[j] * b[kk] * a[l] + b[i] * a[j] * db[kk] * a[l])
            + k / 2.0 * h2 * bdb * delta(i, kk) * a[j] * a[l]
    })
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{
        fd_stress, fd_tangent, fd_tangent_derivative, rel_err, rotation, sample_deformations,
        sample_directions,
    };
    use super::super::{Material, MaterialModel};
    use super::window;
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

    /// Inside the transition window the derivatives agree with central differences too, and
    /// `h`, `h′`, `h″` are continuous at both ends of the window (energy, stress and tangent
    /// just below and just above each end agree to first order in the gap), while the
    /// derivative of the tangent jumps there (the law is C², not C³).
    #[test]
    #[allow(non_snake_case)]
    fn the_transition_is_twice_continuously_differentiable() {
        let t = 0.05;
        let w = window(t);
        let plain = Material::try_new(MaterialModel::NeoHookean, 2.5e5, 0.45, 0.0).unwrap();
        let m = plain
            .with_fibre(K, Vector3::x())
            .unwrap()
            .with_fibre_transition(t)
            .unwrap();
        // Uniaxial stretches whose x = λ² − 1 lies across the window.
        let at = |x: f64| Matrix3::from_diagonal(&Vector3::new((1.0 + x).sqrt(), 1.0, 1.0));
        for frac in [0.1, 0.3, 2.0 / 3.0, 0.9] {
            let F = rotation([0.3, -1.0, 0.2], 0.4)
                * at(frac * w)
                * Matrix3::from_diagonal(&Vector3::new(1.0, 0.97, 1.02));
            let (_, P, A) = m.evaluate(&F).unwrap();
            assert!(
                rel_err(&fd_stress(&m, &F, 1e-7), &P, K) < 1e-6,
                "W -> P at {frac} w"
            );
            assert!(
                rel_err(&fd_tangent(&m, &F, 1e-7), &A, K) < 1e-6,
                "P -> A at {frac} w"
            );
            for H in sample_directions() {
                let dA = m.tangent_derivative(&F, &H).unwrap();
                let e = rel_err(&fd_tangent_derivative(&m, &F, &H, 1e-8), &dA, K);
                assert!(e < 1e-5, "A -> dA at {frac} w: {e:e}");
                assert!(rel_err(&dA.transpose(), &dA, K) < 1e-14);
            }
        }
        let gap = 1e-9;
        for end in [0.0, w] {
            let (lo, hi) = (at(end - gap), at(end + gap));
            let (W0, P0, A0) = m.evaluate(&lo).unwrap();
            let (W1, P1, A1) = m.evaluate(&hi).unwrap();
            let (Wp0, Pp0, Ap0) = plain.evaluate(&lo).unwrap();
            let (Wp1, Pp1, Ap1) = plain.evaluate(&hi).unwrap();
            // The fibres' parts alone.
            let (dW, dP, dA) = (
                (W1 - Wp1) - (W0 - Wp0),
                (P1 - Pp1) - (P0 - Pp0),
                (A1 - Ap1) - (A0 - Ap0),
            );
            assert!(dW.abs() <= K * gap, "energy jumps at x = {end}: {dW:e}");
            assert!(
                dP.norm() <= 10.0 * K * gap,
                "stress jumps at x = {end}: {:e}",
                dP.norm()
            );
            assert!(
                dA.norm() <= 1e-4 * K,
                "tangent jumps at x = {end}: {:e}",
                dA.norm()
            );
        }
        // The sharp law's tangent jumps at x = 0 by about k b a b a: the bound above is tight
        // enough to see it.
        let sharp = m.with_fibre_transition(0.0).unwrap();
        let jump = sharp
            .tangent_grad(&(at(gap) - Matrix3::identity()))
            .unwrap()
            - sharp
                .tangent_grad(&(at(-gap) - Matrix3::identity()))
                .unwrap();
        assert!(jump.norm() > 0.5 * K);
        // h‴ jumps from 8/w to 0 at x = 0⁺ and from −4/w to 0 at w: the tangent's derivative
        // along the fibre stretch is discontinuous there, by design.
        let H = Matrix3::from_diagonal(&Vector3::new(1.0, 0.0, 0.0));
        let below = m.tangent_derivative(&at(w - gap), &H).unwrap();
        let above = m.tangent_derivative(&at(w + gap), &H).unwrap();
        assert!((below - above).norm() > 1.0 * K);
    }

    /// With the default transition, taut fibres carry exactly the sharp law's stress, slack
    /// ones nothing, and fibres inside the window less than the sharp law; at rest nothing.
    #[test]
    #[allow(non_snake_case)]
    fn the_default_transition_changes_only_the_first_tenth_of_a_percent() {
        let plain = Material::try_new(MaterialModel::NeoHookean, 2.5e5, 0.45, 0.0).unwrap();
        let smooth = plain.with_fibre(K, Vector3::x()).unwrap();
        assert_eq!(
            smooth.fibre.unwrap().transition,
            super::super::FIBRE_TRANSITION
        );
        let sharp = smooth.with_fibre_transition(0.0).unwrap();
        let fibre_stress = |m: &Material, lambda: f64| {
            let F = Matrix3::from_diagonal(&Vector3::new(lambda, 1.0, 1.0));
            m.first_piola(&F).unwrap()[(0, 0)] - plain.first_piola(&F).unwrap()[(0, 0)]
        };
        let t = super::super::FIBRE_TRANSITION;
        for lambda in [1.0 + 1.0001 * t, 1.01, 1.3] {
            let (a, b) = (fibre_stress(&smooth, lambda), fibre_stress(&sharp, lambda));
            assert!(
                (a - b).abs() <= 1e-9 * b.abs(),
                "λ {lambda}: {a} against {b}"
            );
        }
        for lambda in [1.0 + 0.1 * t, 1.0 + 0.5 * t, 1.0 + 0.99 * t] {
            let (a, b) = (fibre_stress(&smooth, lambda), fibre_stress(&sharp, lambda));
            assert!(a > 0.0 && a < b, "λ {lambda}: {a} against {b}");
        }
        for lambda in [0.9, 1.0 - 1e-6] {
            assert_eq!(fibre_stress(&smooth, lambda), 0.0);
        }
        let (W, P, A) = smooth.evaluate(&Matrix3::identity()).unwrap();
        assert_eq!((W, P, A), plain.evaluate(&Matrix3::identity()).unwrap());
    }

    /// Uniaxial stretch λ along the fibres: the fibres' stress is `P_11 = k/2 (λ² − 1) λ`
    /// (from `W_f = k/8 (λ² − 1)²`), `k ε` for a small strain; the energy is the same after
    /// any rotation (frame indifference), and the stress rotates with it.
    #[test]
    #[allow(non_snake_case)]
    fn uniaxial_stretch_along_the_fibres_gives_the_closed_form() {
        let plain = Material::try_new(MaterialModel::NeoHookean, 2.5e5, 0.45, 0.0).unwrap();
        let m = plain
            .with_fibre(K, Vector3::x())
            .unwrap()
            .with_fibre_transition(0.0)
            .unwrap();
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
        assert!(!a.same_as(&a.with_fibre_transition(0.0).unwrap()));
        for bad in [-1e-3, 1.0, f64::NAN] {
            assert!(
                a.with_fibre_transition(bad)
                    .unwrap_err()
                    .contains("transition")
            );
        }
        assert!(
            m.with_fibre_transition(1e-3)
                .unwrap_err()
                .contains("without fibres")
        );
    }
}
