//! Isotropic hyperelastic material models, evaluated per quadrature point from the deformation
//! gradient `F` (3×3, dimensionless).
//!
//! All models take the Lamé parameters `μ = E / (2 (1 + ν))` and `λ = E ν / ((1 + ν)(1 − 2ν))`
//! (Pa) from Young's modulus `E` and Poisson's ratio `ν`. Energies are per unit reference volume
//! (J/m³):
//!
//! - **Linear** (small strain, for validation): `ε = sym(F − I)`,
//!   `W = μ ε:ε + λ/2 (tr ε)²`.
//! - **StVK** (Saint Venant–Kirchhoff): `E = (FᵀF − I)/2`, `W = μ E:E + λ/2 (tr E)²`.
//! - **Neo-Hookean** (compressible, Bonet & Wood): `J = det F`,
//!   `W = μ/2 (tr(FᵀF) − 3) − μ ln J + λ/2 (ln J)²`.
//!
//! All three have zero energy and stress at `F = I` and the same small-strain tangent
//! `A_ijkl = λ δ_ij δ_kl + μ (δ_ik δ_jl + δ_il δ_jk)` there.
//!
//! # Layout of fourth-order tensors
//! A 3×3 tensor `T` is flattened row-major: entry `T_ij` sits at `vec_index(i, j) = 3 i + j`
//! (`i` spatial, `j` material index). The tangent `A = ∂P/∂F` is the 9×9 matrix
//! `A[(3i + j, 3k + l)] = ∂P_ij / ∂F_kl`. nalgebra stores `Matrix3` column-major, so
//! `F.as_slice()` is *not* in this order; index with `vec_index`.
//!
//! # Invalid states
//! Every evaluation returns `None` when `det F ≤ 0` (an inverted or degenerate element), when
//! `det F` is not finite (e.g. `F` contains NaN), or when a result would overflow. It never
//! returns NaN. Callers treat `None` as `W = +∞`.
//!
//! Everything here works on stack-allocated nalgebra types; nothing allocates.

mod linear;
mod neo_hookean;
mod stvk;

use nalgebra::{Matrix3, SMatrix};
use serde::{Deserialize, Serialize};

/// 9×9 matrix holding a fourth-order tensor in the layout described in the module docs.
type Mat9 = SMatrix<f64, 9, 9>;

/// Which strain-energy function to use. In TOML: `"linear"`, `"stvk"`, `"neo-hookean"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MaterialModel {
    /// Small-strain linear elasticity, `W = μ ε:ε + λ/2 (tr ε)²`, `ε = sym(F − I)`.
    /// Not frame-indifferent; meant for validating against linear theory.
    Linear,
    /// Saint Venant–Kirchhoff, `W = μ E:E + λ/2 (tr E)²`, `E = (FᵀF − I)/2`.
    Stvk,
    /// Compressible neo-Hookean, `W = μ/2 (tr(FᵀF) − 3) − μ ln J + λ/2 (ln J)²`, `J = det F`.
    NeoHookean,
}

/// A validated homogeneous isotropic material: model plus elastic constants and density.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    /// Strain-energy function.
    pub model: MaterialModel,
    /// Young's modulus `E` (Pa), finite and > 0.
    pub young: f64,
    /// Poisson's ratio `ν` (dimensionless), `0 ≤ ν < 0.5`.
    pub poisson: f64,
    /// Mass density `ρ` (kg/m³), finite and ≥ 0; used for gravity loads only.
    pub density: f64,
}

/// Flattened position `3 i + j` of tensor entry `T_ij` (`i`, `j` in `0..3`) in 9-vectors and
/// in the rows/columns of the 9×9 tangent.
pub const fn vec_index(i: usize, j: usize) -> usize {
    debug_assert!(i < 3 && j < 3);
    3 * i + j
}

/// Kronecker delta `δ_ab` as `f64`.
fn delta(a: usize, b: usize) -> f64 {
    if a == b { 1.0 } else { 0.0 }
}

/// Builds the 9×9 matrix `M[(3i + j, 3k + l)] = t(i, j, k, l)`.
fn tensor4(t: impl Fn(usize, usize, usize, usize) -> f64) -> Mat9 {
    Mat9::from_fn(|r, c| t(r / 3, r % 3, c / 3, c % 3))
}

/// `J = det F` if it is finite and positive, else `None`.
#[allow(non_snake_case)]
fn checked_jacobian(F: &Matrix3<f64>) -> Option<f64> {
    let J = F.determinant();
    (J.is_finite() && J > 0.0).then_some(J)
}

/// True if every entry is finite.
fn all_finite<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> bool {
    m.iter().all(|x| x.is_finite())
}

impl Material {
    /// Validates and builds a material.
    ///
    /// Requires `young` (Pa) finite and > 0, `poisson` finite with `0 ≤ poisson < 0.5` and
    /// `density` (kg/m³) finite and ≥ 0. The error message names the field, the allowed range
    /// and the value given; the scenario layer adds file and line.
    pub fn try_new(
        model: MaterialModel,
        young: f64,
        poisson: f64,
        density: f64,
    ) -> std::result::Result<Self, String> {
        if !(young.is_finite() && young > 0.0) {
            return Err(format!("young must be finite and > 0 (Pa), got {young}"));
        }
        // Written so that NaN and ±inf fail too.
        if !((0.0..0.5).contains(&poisson)) {
            return Err(format!(
                "poisson must satisfy 0 <= poisson < 0.5, got {poisson}"
            ));
        }
        if !(density.is_finite() && density >= 0.0) {
            return Err(format!(
                "density must be finite and >= 0 (kg/m^3), got {density}"
            ));
        }
        Ok(Self {
            model,
            young,
            poisson,
            density,
        })
    }

    /// Lamé parameters `(μ, λ)` in Pa: `μ = E / (2 (1 + ν))`, `λ = E ν / ((1 + ν)(1 − 2ν))`.
    pub fn lame(&self) -> (f64, f64) {
        let (e, nu) = (self.young, self.poisson);
        let mu = e / (2.0 * (1.0 + nu));
        let lambda = e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu));
        (mu, lambda)
    }

    /// Strain-energy density `W(F)` (J/m³, per unit reference volume). `None` if `det F ≤ 0`.
    #[allow(non_snake_case)]
    pub fn energy_density(&self, F: &Matrix3<f64>) -> Option<f64> {
        let J = checked_jacobian(F)?;
        let (mu, lambda) = self.lame();
        let W = match self.model {
            MaterialModel::Linear => linear::energy(mu, lambda, F),
            MaterialModel::Stvk => stvk::energy(mu, lambda, F),
            MaterialModel::NeoHookean => neo_hookean::energy(mu, lambda, F, J),
        };
        W.is_finite().then_some(W)
    }

    /// First Piola–Kirchhoff stress `P = ∂W/∂F` (Pa). `None` if `det F ≤ 0`.
    #[allow(non_snake_case)]
    pub fn first_piola(&self, F: &Matrix3<f64>) -> Option<Matrix3<f64>> {
        let J = checked_jacobian(F)?;
        let (mu, lambda) = self.lame();
        let P = match self.model {
            MaterialModel::Linear => linear::first_piola(mu, lambda, F),
            MaterialModel::Stvk => stvk::first_piola(mu, lambda, F),
            MaterialModel::NeoHookean => neo_hookean::first_piola(mu, lambda, F, J),
        };
        all_finite(&P).then_some(P)
    }

    /// Tangent `A = ∂P/∂F` (Pa) as a 9×9 matrix, `A[(vec_index(i, j), vec_index(k, l))] =
    /// ∂P_ij/∂F_kl`. It has major symmetry (`A = Aᵀ`). `None` if `det F ≤ 0`.
    #[allow(non_snake_case)]
    pub fn tangent(&self, F: &Matrix3<f64>) -> Option<SMatrix<f64, 9, 9>> {
        self.evaluate(F).map(|(_, _, A)| A)
    }

    /// Energy density (J/m³), first Piola–Kirchhoff stress (Pa) and tangent (Pa) in one pass,
    /// sharing intermediate work. Same conventions as the separate functions; `None` if
    /// `det F ≤ 0`.
    #[allow(non_snake_case)]
    pub fn evaluate(&self, F: &Matrix3<f64>) -> Option<(f64, Matrix3<f64>, SMatrix<f64, 9, 9>)> {
        let J = checked_jacobian(F)?;
        let (mu, lambda) = self.lame();
        let (W, P, A) = match self.model {
            MaterialModel::Linear => linear::evaluate(mu, lambda, F),
            MaterialModel::Stvk => stvk::evaluate(mu, lambda, F),
            MaterialModel::NeoHookean => neo_hookean::evaluate(mu, lambda, F, J),
        };
        (W.is_finite() && all_finite(&P) && all_finite(&A)).then_some((W, P, A))
    }

    /// Directional derivative of the tangent, `dA = d/dt A(F + t H)|_{t=0}` (Pa per unit `H`),
    /// in the same 9×9 layout: `dA[(I, J)] = Σ_K ∂³W/∂F_I ∂F_J ∂F_K H_K`. Symmetric, linear in
    /// `H`, and zero for `Linear`. Used for the exact Hessian of `λᵀ f_int(q)`.
    /// `None` if `det F ≤ 0`.
    #[allow(non_snake_case)]
    pub fn tangent_derivative(
        &self,
        F: &Matrix3<f64>,
        H: &Matrix3<f64>,
    ) -> Option<SMatrix<f64, 9, 9>> {
        let J = checked_jacobian(F)?;
        let (mu, lambda) = self.lame();
        let dA = match self.model {
            MaterialModel::Linear => Mat9::zeros(),
            MaterialModel::Stvk => stvk::tangent_derivative(mu, lambda, F, H),
            MaterialModel::NeoHookean => neo_hookean::tangent_derivative(mu, lambda, F, H, J),
        };
        all_finite(&dA).then_some(dA)
    }
}

/// Shared fixtures and finite-difference checkers for the tests in this module and its
/// children.
#[cfg(test)]
mod test_support {
    use super::{Mat9, Material, MaterialModel, vec_index};
    use nalgebra::{Matrix3, Rotation3, SMatrix, Vector3};

    /// Silicone-like constants with a large λ/μ ratio (ν = 0.45) to stress the volumetric terms.
    pub(super) fn material(model: MaterialModel) -> Material {
        Material::try_new(model, 2.5e5, 0.45, 1070.0).unwrap()
    }

    /// Rotation by `angle` (rad) about `axis` (need not be unit).
    pub(super) fn rotation(axis: [f64; 3], angle: f64) -> Matrix3<f64> {
        let axis = Vector3::from(axis).normalize();
        Rotation3::new(axis * angle).into_inner()
    }

    /// Valid deformation gradients with det F in about [0.6, 1.5]: large rotations, shear,
    /// compression, expansion.
    #[allow(non_snake_case)]
    pub(super) fn sample_deformations() -> [Matrix3<f64>; 5] {
        let U = Matrix3::new(1.1, 0.2, 0.0, 0.1, 0.95, 0.15, 0.0, -0.1, 1.05);
        let shear = Matrix3::new(1.0, 0.8, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0);
        let compress = Matrix3::new(0.85, 0.05, 0.0, -0.1, 0.9, 0.1, 0.05, 0.0, 0.85);
        let expand = Matrix3::new(1.15, 0.1, -0.05, 0.0, 1.1, 0.1, 0.05, 0.0, 1.15);
        [
            rotation([1.0, 2.0, 3.0], 2.5) * U,
            rotation([0.0, 1.0, 1.0], -1.2) * shear,
            compress,
            rotation([-1.0, 0.5, 0.2], 1.0) * expand,
            rotation([0.3, -1.0, 0.4], 3.0),
        ]
    }

    /// Perturbation directions for the tangent-derivative check: general, symmetric, skew.
    pub(super) fn sample_directions() -> [Matrix3<f64>; 3] {
        [
            Matrix3::new(0.3, -0.7, 0.2, 0.5, 0.1, -0.4, -0.2, 0.6, 0.9),
            Matrix3::new(1.0, 0.2, -0.3, 0.2, -0.5, 0.4, -0.3, 0.4, 0.7),
            Matrix3::new(0.0, 0.6, -0.2, -0.6, 0.0, 0.8, 0.2, -0.8, 0.0),
        ]
    }

    /// `‖a − b‖ / max(‖b‖, floor)` (Frobenius norms).
    pub(super) fn rel_err<const R: usize, const C: usize>(
        a: &SMatrix<f64, R, C>,
        b: &SMatrix<f64, R, C>,
        floor: f64,
    ) -> f64 {
        (a - b).norm() / b.norm().max(floor)
    }

    /// Unit basis tensor `E_kl`.
    fn basis(k: usize, l: usize) -> Matrix3<f64> {
        let mut e = Matrix3::zeros();
        e[(k, l)] = 1.0;
        e
    }

    /// Central-difference gradient of `W` at `F`, step `h`.
    #[allow(non_snake_case)]
    pub(super) fn fd_stress(m: &Material, F: &Matrix3<f64>, h: f64) -> Matrix3<f64> {
        Matrix3::from_fn(|k, l| {
            let d = basis(k, l) * h;
            let wp = m.energy_density(&(F + d)).unwrap();
            let wm = m.energy_density(&(F - d)).unwrap();
            (wp - wm) / (2.0 * h)
        })
    }

    /// Central-difference derivative of `P` at `F`, step `h`, in the 9×9 tangent layout.
    #[allow(non_snake_case)]
    pub(super) fn fd_tangent(m: &Material, F: &Matrix3<f64>, h: f64) -> Mat9 {
        let mut A = Mat9::zeros();
        for (k, l) in (0..9).map(|c| (c / 3, c % 3)) {
            let d = basis(k, l) * h;
            let dP = m.first_piola(&(F + d)).unwrap() - m.first_piola(&(F - d)).unwrap();
            for (i, j) in (0..9).map(|r| (r / 3, r % 3)) {
                A[(vec_index(i, j), vec_index(k, l))] = dP[(i, j)] / (2.0 * h);
            }
        }
        A
    }

    /// Central-difference directional derivative of the tangent along `H`, step `h`.
    #[allow(non_snake_case)]
    pub(super) fn fd_tangent_derivative(
        m: &Material,
        F: &Matrix3<f64>,
        H: &Matrix3<f64>,
        h: f64,
    ) -> Mat9 {
        (m.tangent(&(F + H * h)).unwrap() - m.tangent(&(F - H * h)).unwrap()) / (2.0 * h)
    }

    /// Asserts W → P → A → dA agree with central differences at every sample `F` (and every
    /// sample `H`), to relative tolerance `tol`, and that A and dA are symmetric.
    #[allow(non_snake_case)]
    pub(super) fn check_derivatives(model: MaterialModel, tol: f64) {
        let m = material(model);
        let (mu, _) = m.lame();
        for (n, F) in sample_deformations().iter().enumerate() {
            let J = F.determinant();
            assert!((0.6..=1.5).contains(&J), "sample {n}: det F = {J}");
            let (W, P, A) = m.evaluate(F).unwrap();
            assert_eq!(
                Some(W),
                m.energy_density(F),
                "sample {n}: evaluate vs energy"
            );
            assert_eq!(Some(P), m.first_piola(F), "sample {n}: evaluate vs stress");
            assert_eq!(Some(A), m.tangent(F), "sample {n}: evaluate vs tangent");

            let e = rel_err(&fd_stress(&m, F, 1e-6), &P, mu);
            assert!(e < tol, "{model:?} sample {n}: W -> P rel err {e:e}");
            let e = rel_err(&fd_tangent(&m, F, 1e-6), &A, mu);
            assert!(e < tol, "{model:?} sample {n}: P -> A rel err {e:e}");
            let e = rel_err(&A.transpose(), &A, mu);
            assert!(e < 1e-14, "{model:?} sample {n}: A asymmetric, rel {e:e}");

            for (q, H) in sample_directions().iter().enumerate() {
                let dA = m.tangent_derivative(F, H).unwrap();
                let e = rel_err(&fd_tangent_derivative(&m, F, H, 1e-6), &dA, mu);
                assert!(
                    e < tol,
                    "{model:?} sample {n} dir {q}: A -> dA rel err {e:e}"
                );
                let e = rel_err(&dA.transpose(), &dA, mu);
                assert!(
                    e < 1e-14,
                    "{model:?} sample {n} dir {q}: dA asymmetric {e:e}"
                );
            }
        }
    }
}

#[cfg(test)]
#[allow(non_snake_case)]
mod tests {
    use super::test_support::{material, sample_deformations};
    use super::*;

    const MODELS: [MaterialModel; 3] = [
        MaterialModel::Linear,
        MaterialModel::Stvk,
        MaterialModel::NeoHookean,
    ];

    #[test]
    fn lame_parameters_match_textbook_values() {
        let m = Material::try_new(MaterialModel::Linear, 1.0e6, 0.25, 0.0).unwrap();
        let (mu, lambda) = m.lame();
        assert!((mu - 4.0e5).abs() < 1e-9 && (lambda - 4.0e5).abs() < 1e-9);
    }

    #[test]
    fn invalid_states_give_none_everywhere() {
        // Third row = first + second, integer entries: det is exactly 0 in floating point.
        let singular = Matrix3::new(2.0, 1.0, 0.0, 1.0, 3.0, 1.0, 3.0, 4.0, 1.0);
        assert_eq!(singular.determinant(), 0.0);
        let bad = [
            singular,
            Matrix3::from_diagonal(&nalgebra::Vector3::new(-1.0, 1.0, 1.0)),
            -sample_deformations()[0],
            Matrix3::zeros(),
            Matrix3::from_element(f64::NAN),
        ];
        let H = Matrix3::identity();
        for model in MODELS {
            let m = material(model);
            for (n, F) in bad.iter().enumerate() {
                assert!(m.energy_density(F).is_none(), "{model:?} bad {n}: energy");
                assert!(m.first_piola(F).is_none(), "{model:?} bad {n}: stress");
                assert!(m.tangent(F).is_none(), "{model:?} bad {n}: tangent");
                assert!(m.evaluate(F).is_none(), "{model:?} bad {n}: evaluate");
                assert!(
                    m.tangent_derivative(F, &H).is_none(),
                    "{model:?} bad {n}: dA"
                );
            }
        }
    }

    #[test]
    fn try_new_rejects_out_of_range_parameters_naming_the_field() {
        let cases = [
            (1e5, 0.5, 0.0, "poisson"),
            (1e5, -0.1, 0.0, "poisson"),
            (1e5, f64::NAN, 0.0, "poisson"),
            (1e5, f64::INFINITY, 0.0, "poisson"),
            (0.0, 0.3, 0.0, "young"),
            (-1e5, 0.3, 0.0, "young"),
            (f64::NAN, 0.3, 0.0, "young"),
            (f64::INFINITY, 0.3, 0.0, "young"),
            (1e5, 0.3, -1.0, "density"),
            (1e5, 0.3, f64::NAN, "density"),
            (1e5, 0.3, f64::INFINITY, "density"),
        ];
        for (young, poisson, density, field) in cases {
            let err = Material::try_new(MaterialModel::Stvk, young, poisson, density).unwrap_err();
            assert!(
                err.starts_with(field),
                "({young}, {poisson}, {density}): {err}"
            );
        }
        let err = Material::try_new(MaterialModel::Stvk, 1e5, 0.5, 0.0).unwrap_err();
        assert_eq!(err, "poisson must satisfy 0 <= poisson < 0.5, got 0.5");
        assert!(Material::try_new(MaterialModel::Stvk, 1e5, 0.0, 0.0).is_ok());
        assert!(Material::try_new(MaterialModel::Stvk, 1e5, 0.499, 1000.0).is_ok());
    }

    #[test]
    fn model_names_round_trip_as_kebab_case() {
        for (model, name) in MODELS
            .iter()
            .zip(["\"linear\"", "\"stvk\"", "\"neo-hookean\""])
        {
            assert_eq!(serde_json::to_string(model).unwrap(), name);
            assert_eq!(serde_json::from_str::<MaterialModel>(name).unwrap(), *model);
        }
        assert!(serde_json::from_str::<MaterialModel>("\"neohookean\"").is_err());
    }

    #[test]
    fn vec_index_is_row_major() {
        assert_eq!(vec_index(0, 0), 0);
        assert_eq!(vec_index(0, 2), 2);
        assert_eq!(vec_index(1, 0), 3);
        assert_eq!(vec_index(2, 1), 7);
    }
}
