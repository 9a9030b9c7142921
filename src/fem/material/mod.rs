//! Isotropic hyperelastic material models, evaluated per quadrature point from the displacement
//! gradient `H = ∂u/∂X` (3×3, dimensionless), with deformation gradient `F = I + H`.
//!
//! All models take the Lamé parameters `μ = E / (2 (1 + ν))` and `λ = E ν / ((1 + ν)(1 − 2ν))`
//! (Pa) from Young's modulus `E` and Poisson's ratio `ν`. Energies are per unit reference volume
//! (J/m³):
//!
//! - **Linear** (small strain, for validation): `ε = sym(H)`,
//!   `W = μ ε:ε + λ/2 (tr ε)²`.
//! - **StVK** (Saint Venant–Kirchhoff): `E = (FᵀF − I)/2`, `W = μ E:E + λ/2 (tr E)²`.
//! - **Neo-Hookean** (compressible, Bonet & Wood): `J = det F`,
//!   `W = μ/2 (tr(FᵀF) − 3) − μ ln J + λ/2 (ln J)²`.
//!
//! All three have zero energy and stress at `F = I` and the same small-strain tangent
//! `A_ijkl = λ δ_ij δ_kl + μ (δ_ik δ_jl + δ_il δ_jk)` there.
//!
//! # Fibre reinforcement
//! A material may carry a family of fibres ([`Fibre`]) that resist stretching only, added to
//! any of the three: `W_f = k/8 (I₄ − 1)²` (up to a constant) for taut fibres, with
//! `I₄ = |F a|²` for the unit reference direction `a` and the fibres' small-strain modulus `k`.
//! It makes the material transversely isotropic in tension along `a`; a fibre under
//! compression buckles and carries nothing, and between the two the fibres take up load
//! smoothly over fibre strains from 0 to [`Fibre::transition`], so that the energy is twice
//! continuously differentiable (see the `fibre` module source for the law, the stress, the
//! tangent and its derivative).
//!
//! # `H`-based and `F`-based entry points
//! The primary API takes `H` ([`Material::energy_density_grad`], [`Material::first_piola_grad`],
//! [`Material::tangent_grad`], [`Material::evaluate_grad`],
//! [`Material::tangent_derivative_grad`]). Every model computes strains, `J − 1`, `ln J` and the
//! stress from `H` without forming `F − I` or any other difference of nearly equal `O(1)`
//! numbers, so under tiny loads (`|H| ~ 1e-6` and below) `W` and `P` keep full relative
//! accuracy; see the model files for the formulas. Passing `F` instead would already have
//! rounded `H` to an absolute `≈ 1e-16` when `F = I + H` was formed, leaving a round-off floor
//! in the Newton residual.
//!
//! The `F`-based functions ([`Material::energy_density`], [`Material::first_piola`],
//! [`Material::tangent`], [`Material::evaluate`], [`Material::tangent_derivative`]) are thin
//! wrappers that call the `H` versions with `H = F − I`; they are kept for callers that only
//! have `F`.
//!
//! # Layout of fourth-order tensors
//! A 3×3 tensor `T` is flattened row-major: entry `T_ij` sits at `vec_index(i, j) = 3 i + j`
//! (`i` spatial, `j` material index). The tangent `A = ∂P/∂F` is the 9×9 matrix
//! `A[(3i + j, 3k + l)] = ∂P_ij / ∂F_kl`. nalgebra stores `Matrix3` column-major, so
//! `F.as_slice()` is *not* in this order; index with `vec_index`.
//!
//! # Invalid states
//! Every evaluation returns `None` when `det F ≤ 0` (an inverted or degenerate element), when
//! `det F` is not finite (e.g. `H` contains NaN), or when a result would overflow. It never
//! returns NaN. Callers treat `None` as `W = +∞`. `det F` is evaluated as `1 + (J − 1)` with
//! `J − 1` from the exact expansion of `det(I + H)` (`det_minus_one`).
//!
//! Everything here works on stack-allocated nalgebra types; nothing allocates.

mod fibre;
mod linear;
mod neo_hookean;
mod projection;
mod stvk;

pub use projection::project_psd;

use nalgebra::{Matrix3, SMatrix, Vector3};
use serde::{Deserialize, Serialize};

/// 9×9 matrix holding a fourth-order tensor in the layout described in the module docs.
type Mat9 = SMatrix<f64, 9, 9>;

/// Which strain-energy function to use. In TOML: `"linear"`, `"stvk"`, `"neo-hookean"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MaterialModel {
    /// Small-strain linear elasticity, `W = μ ε:ε + λ/2 (tr ε)²`, `ε = sym(H) = sym(F − I)`.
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
    /// Reinforcing fibres, if any ([`Material::with_fibre`]).
    pub fibre: Option<Fibre>,
}

/// The default [`Fibre::transition`]: fibres take up load over fibre strains from 0 to 0.1 %.
///
/// Chosen on the coarse three-chamber trunk's 864-ray sweep (docs/pneumatic.md, *Fibres that
/// take up load smoothly*): against the sharp law (`transition` 0) it removes all 38 rows
/// that ended on a kink of the distance, 39 % of the equilibria and 18 % of the
/// factorizations, and it moves no row's distance by more than 48 µm, far less than the
/// mesh's error.
pub const FIBRE_TRANSITION: f64 = 1e-3;

/// A family of reinforcing fibres that resist stretching only (module docs, *Fibre
/// reinforcement*): `W_f = k/8 h(|F a|² − 1)`, `h(x) = x²` (up to a constant) once the fibres
/// are taut, 0 while they are slack, and a smooth transition between.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fibre {
    /// The fibres' small-strain modulus along their direction `k` (Pa), finite and > 0.
    pub stiffness: f64,
    /// The fibre strain `ε_t` over which the fibres take up load (finite, ≥ 0, < 1; default
    /// [`FIBRE_TRANSITION`]): slack below zero strain, taut above `ε_t`, with an energy that
    /// is twice continuously differentiable across both ends (the `fibre` module source has the
    /// law). 0 gives the sharp law `k/8 ⟨|F a|² − 1⟩²`, whose tangent jumps where a fibre goes
    /// slack.
    pub transition: f64,
    /// The unit fibre direction `a` in the reference configuration, at the point evaluated.
    /// For hoops it is set per quadrature point ([`Material::at_point`]).
    pub direction: Vector3<f64>,
    /// Hoops: the fibres run circumferentially about this axis, so their direction changes
    /// from point to point. `None` for straight fibres.
    pub hoop: Option<Hoop>,
}

/// The axis of hoop fibres: the line through `origin` along the unit vector `axis`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hoop {
    /// Unit direction of the axis.
    pub axis: Vector3<f64>,
    /// A point on the axis (m).
    pub origin: Vector3<f64>,
}

impl Hoop {
    /// The circumferential direction at the reference point `x`: `axis × (x − origin)`
    /// normalised; `None` on the axis (within `tol` m).
    pub fn direction_at(&self, x: &Vector3<f64>, tol: f64) -> Option<Vector3<f64>> {
        let h = self.axis.cross(&(x - self.origin));
        let n = h.norm();
        (n > tol).then(|| h / n)
    }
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

/// Second principal invariant `I₂(H) = ½((tr H)² − tr(H²))`, summed as the three principal
/// 2×2 minors.
#[allow(non_snake_case)]
fn second_invariant(H: &Matrix3<f64>) -> f64 {
    (H[(0, 0)] * H[(1, 1)] - H[(0, 1)] * H[(1, 0)])
        + (H[(0, 0)] * H[(2, 2)] - H[(0, 2)] * H[(2, 0)])
        + (H[(1, 1)] * H[(2, 2)] - H[(1, 2)] * H[(2, 1)])
}

/// `J − 1 = det(I + H) − 1 = tr H + I₂(H) + det H` (exact expansion), accurate to round-off
/// relative to `|H|` also when `H` is tiny.
#[allow(non_snake_case)]
fn det_minus_one(H: &Matrix3<f64>) -> f64 {
    H.trace() + second_invariant(H) + H.determinant()
}

/// `J − 1` (see [`det_minus_one`]) if `J = 1 + (J − 1)` is finite and positive, else `None`.
#[allow(non_snake_case)]
fn checked_jacobian_minus_one(H: &Matrix3<f64>) -> Option<f64> {
    let jm1 = det_minus_one(H);
    let J = 1.0 + jm1;
    (J.is_finite() && J > 0.0).then_some(jm1)
}

/// Displacement gradient `H = F − I` for the `F`-based wrappers.
#[allow(non_snake_case)]
fn displacement_gradient(F: &Matrix3<f64>) -> Matrix3<f64> {
    F - Matrix3::identity()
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
            fibre: None,
        })
    }

    /// The same material reinforced by fibres of modulus `stiffness` (Pa, finite and > 0)
    /// along `direction` (finite, non-zero; normalised here). The message names the field.
    pub fn with_fibre(
        self,
        stiffness: f64,
        direction: Vector3<f64>,
    ) -> std::result::Result<Self, String> {
        if !(stiffness.is_finite() && stiffness > 0.0) {
            return Err(format!(
                "fibre stiffness must be finite and > 0 (Pa), got {stiffness}"
            ));
        }
        let n = direction.norm();
        if !(n.is_finite() && n > 0.0) {
            return Err(format!(
                "fibre direction must be a finite non-zero vector, got [{}, {}, {}]",
                direction.x, direction.y, direction.z
            ));
        }
        Ok(Self {
            fibre: Some(Fibre {
                stiffness,
                transition: FIBRE_TRANSITION,
                direction: direction / n,
                hoop: None,
            }),
            ..self
        })
    }

    /// The same material with its fibres taking up load over fibre strains from 0 to
    /// `transition` ([`Fibre::transition`]; finite, ≥ 0 and < 1; 0 for the sharp law). Errors
    /// when the material has no fibres. The message names the field.
    pub fn with_fibre_transition(self, transition: f64) -> std::result::Result<Self, String> {
        if !(transition.is_finite() && (0.0..1.0).contains(&transition)) {
            return Err(format!(
                "fibre transition must be a strain >= 0 and < 1 (0 for fibres that engage \
                 sharply), got {transition}"
            ));
        }
        match self.fibre {
            Some(f) => Ok(Self {
                fibre: Some(Fibre { transition, ..f }),
                ..self
            }),
            None => Err("fibre transition given for a material without fibres".into()),
        }
    }

    /// The same material reinforced by hoop fibres of modulus `stiffness` (Pa, finite and
    /// positive), wound about the line through `origin` along `axis` (finite, non-zero). Each
    /// quadrature point takes its own circumferential direction ([`Material::at_point`]).
    pub fn with_hoop_fibre(
        self,
        stiffness: f64,
        axis: Vector3<f64>,
        origin: Vector3<f64>,
    ) -> std::result::Result<Self, String> {
        let m = self.with_fibre(stiffness, axis)?;
        if !origin.iter().all(|v| v.is_finite()) {
            return Err("fibre origin must be finite".into());
        }
        let f = m.fibre.expect("set above");
        Ok(Self {
            fibre: Some(Fibre {
                hoop: Some(Hoop {
                    axis: f.direction,
                    origin,
                }),
                ..f
            }),
            ..m
        })
    }

    /// This material as it acts at the reference point `x`: hoop fibres take their
    /// circumferential direction there; `None` when `x` lies on their axis (within `tol` m),
    /// where it is undefined. Other materials are returned as they are.
    pub fn at_point(&self, x: &Vector3<f64>, tol: f64) -> Option<Self> {
        match self.fibre {
            Some(f @ Fibre { hoop: Some(h), .. }) => Some(Self {
                fibre: Some(Fibre {
                    direction: h.direction_at(x, tol)?,
                    ..f
                }),
                ..*self
            }),
            _ => Some(*self),
        }
    }

    /// This material with its fibres (if any) along `direction` (unit) at the point evaluated.
    pub fn with_fibre_direction(self, direction: Vector3<f64>) -> Self {
        Self {
            fibre: self.fibre.map(|f| Fibre { direction, ..f }),
            ..self
        }
    }

    /// Whether any fibres of this material are hoops.
    pub fn has_hoops(&self) -> bool {
        self.fibre.is_some_and(|f| f.hoop.is_some())
    }

    /// The mirror image of this material under the point map `x ↦ diag(signs) x`: fibre
    /// directions, hoop axes and origins mapped.
    pub fn mirrored(&self, signs: [f64; 3]) -> Self {
        let s = Vector3::from(signs);
        Self {
            fibre: self.fibre.map(|f| Fibre {
                direction: f.direction.component_mul(&s),
                hoop: f.hoop.map(|h| Hoop {
                    axis: h.axis.component_mul(&s),
                    origin: h.origin.component_mul(&s),
                }),
                ..f
            }),
            ..*self
        }
    }

    /// Whether `other` is the same material, counting fibres (and hoop axes) along `a` and
    /// `−a`, which store the same energy, as equal, and vectors within `1e-9` as equal.
    pub fn same_as(&self, other: &Material) -> bool {
        let parallel =
            |a: &Vector3<f64>, b: &Vector3<f64>| (a - b).norm() < 1e-9 || (a + b).norm() < 1e-9;
        let fibres_match = match (&self.fibre, &other.fibre) {
            (None, None) => true,
            (Some(a), Some(b)) => {
                a.stiffness == b.stiffness
                    && a.transition == b.transition
                    && match (&a.hoop, &b.hoop) {
                        (None, None) => parallel(&a.direction, &b.direction),
                        // The same line: parallel axes, and each origin on the other's line.
                        (Some(ha), Some(hb)) => {
                            parallel(&ha.axis, &hb.axis)
                                && ha.axis.cross(&(hb.origin - ha.origin)).norm()
                                    <= 1e-9 * (1.0 + ha.origin.norm() + hb.origin.norm())
                        }
                        _ => false,
                    }
            }
            _ => false,
        };
        self.model == other.model
            && self.young == other.young
            && self.poisson == other.poisson
            && self.density == other.density
            && fibres_match
    }

    /// Lamé parameters `(μ, λ)` in Pa: `μ = E / (2 (1 + ν))`, `λ = E ν / ((1 + ν)(1 − 2ν))`.
    pub fn lame(&self) -> (f64, f64) {
        let (e, nu) = (self.young, self.poisson);
        let mu = e / (2.0 * (1.0 + nu));
        let lambda = e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu));
        (mu, lambda)
    }

    /// Strain-energy density `W` (J/m³, per unit reference volume) from the displacement
    /// gradient `H = F − I`. `None` if `det F ≤ 0` or non-finite.
    #[allow(non_snake_case)]
    pub fn energy_density_grad(&self, H: &Matrix3<f64>) -> Option<f64> {
        let jm1 = checked_jacobian_minus_one(H)?;
        let (mu, lambda) = self.lame();
        let W = match self.model {
            MaterialModel::Linear => linear::energy(mu, lambda, H),
            MaterialModel::Stvk => stvk::energy(mu, lambda, H),
            MaterialModel::NeoHookean => neo_hookean::energy(mu, lambda, H, jm1),
        } + self.fibre.map_or(0.0, |f| fibre::energy(&f, H));
        W.is_finite().then_some(W)
    }

    /// First Piola–Kirchhoff stress `P = ∂W/∂F = ∂W/∂H` (Pa) from `H = F − I`. `None` if
    /// `det F ≤ 0` or non-finite.
    #[allow(non_snake_case)]
    pub fn first_piola_grad(&self, H: &Matrix3<f64>) -> Option<Matrix3<f64>> {
        let jm1 = checked_jacobian_minus_one(H)?;
        let (mu, lambda) = self.lame();
        let P = match self.model {
            MaterialModel::Linear => linear::first_piola(mu, lambda, H),
            MaterialModel::Stvk => stvk::first_piola(mu, lambda, H),
            MaterialModel::NeoHookean => neo_hookean::first_piola(mu, lambda, H, jm1),
        };
        let P = match self.fibre {
            Some(f) => P + fibre::first_piola(&f, H),
            None => P,
        };
        all_finite(&P).then_some(P)
    }

    /// Tangent `A = ∂P/∂F = ∂P/∂H` (Pa) from `H = F − I`, as a 9×9 matrix,
    /// `A[(vec_index(i, j), vec_index(k, l))] = ∂P_ij/∂H_kl`. It has major symmetry
    /// (`A = Aᵀ`). `None` if `det F ≤ 0` or non-finite.
    #[allow(non_snake_case)]
    pub fn tangent_grad(&self, H: &Matrix3<f64>) -> Option<SMatrix<f64, 9, 9>> {
        self.evaluate_grad(H).map(|(_, _, A)| A)
    }

    /// Energy density (J/m³), first Piola–Kirchhoff stress (Pa) and tangent (Pa) from
    /// `H = F − I` in one pass, sharing intermediate work. Same values as the separate `_grad`
    /// functions; `None` if `det F ≤ 0` or non-finite.
    #[allow(non_snake_case)]
    pub fn evaluate_grad(
        &self,
        H: &Matrix3<f64>,
    ) -> Option<(f64, Matrix3<f64>, SMatrix<f64, 9, 9>)> {
        let jm1 = checked_jacobian_minus_one(H)?;
        let (mu, lambda) = self.lame();
        let (W, P, A) = match self.model {
            MaterialModel::Linear => linear::evaluate(mu, lambda, H),
            MaterialModel::Stvk => stvk::evaluate(mu, lambda, H),
            MaterialModel::NeoHookean => neo_hookean::evaluate(mu, lambda, H, jm1),
        };
        let (W, P, A) = match self.fibre {
            Some(f) => {
                let (w, p, a) = fibre::evaluate(&f, H);
                (W + w, P + p, A + a)
            }
            None => (W, P, A),
        };
        (W.is_finite() && all_finite(&P) && all_finite(&A)).then_some((W, P, A))
    }

    /// Directional derivative of the tangent at `H = F − I` along `dH`,
    /// `dA = d/dt A(H + t dH)|_{t=0}` (Pa per unit `dH`), in the same 9×9 layout:
    /// `dA[(I, J)] = Σ_K ∂³W/∂H_I ∂H_J ∂H_K dH_K`. Symmetric, linear in `dH`, and zero for
    /// `Linear` without fibres. Used for the exact Hessian of `λᵀ f_int(q)`. `None` if `det F ≤ 0` or
    /// non-finite.
    #[allow(non_snake_case)]
    pub fn tangent_derivative_grad(
        &self,
        H: &Matrix3<f64>,
        dH: &Matrix3<f64>,
    ) -> Option<SMatrix<f64, 9, 9>> {
        let jm1 = checked_jacobian_minus_one(H)?;
        let (mu, lambda) = self.lame();
        let dA = match self.model {
            MaterialModel::Linear => Mat9::zeros(),
            MaterialModel::Stvk => stvk::tangent_derivative(mu, lambda, H, dH),
            MaterialModel::NeoHookean => neo_hookean::tangent_derivative(mu, lambda, H, dH, jm1),
        };
        let dA = match self.fibre {
            Some(f) => dA + fibre::tangent_derivative(&f, H, dH),
            None => dA,
        };
        all_finite(&dA).then_some(dA)
    }

    /// Strain-energy density `W(F)` (J/m³, per unit reference volume). `None` if `det F ≤ 0`.
    /// Wrapper for [`Self::energy_density_grad`] with `H = F − I`; prefer that when `H` is
    /// available.
    #[allow(non_snake_case)]
    pub fn energy_density(&self, F: &Matrix3<f64>) -> Option<f64> {
        self.energy_density_grad(&displacement_gradient(F))
    }

    /// First Piola–Kirchhoff stress `P = ∂W/∂F` (Pa). `None` if `det F ≤ 0`.
    /// Wrapper for [`Self::first_piola_grad`] with `H = F − I`.
    #[allow(non_snake_case)]
    pub fn first_piola(&self, F: &Matrix3<f64>) -> Option<Matrix3<f64>> {
        self.first_piola_grad(&displacement_gradient(F))
    }

    /// Tangent `A = ∂P/∂F` (Pa) as a 9×9 matrix, `A[(vec_index(i, j), vec_index(k, l))] =
    /// ∂P_ij/∂F_kl`. It has major symmetry (`A = Aᵀ`). `None` if `det F ≤ 0`.
    /// Wrapper for [`Self::tangent_grad`] with `H = F − I`.
    #[allow(non_snake_case)]
    pub fn tangent(&self, F: &Matrix3<f64>) -> Option<SMatrix<f64, 9, 9>> {
        self.tangent_grad(&displacement_gradient(F))
    }

    /// Energy density (J/m³), first Piola–Kirchhoff stress (Pa) and tangent (Pa) in one pass,
    /// sharing intermediate work. Same conventions as the separate functions; `None` if
    /// `det F ≤ 0`. Wrapper for [`Self::evaluate_grad`] with `H = F − I`.
    #[allow(non_snake_case)]
    pub fn evaluate(&self, F: &Matrix3<f64>) -> Option<(f64, Matrix3<f64>, SMatrix<f64, 9, 9>)> {
        self.evaluate_grad(&displacement_gradient(F))
    }

    /// Directional derivative of the tangent, `dA = d/dt A(F + t H)|_{t=0}` (Pa per unit `H`),
    /// in the same 9×9 layout: `dA[(I, J)] = Σ_K ∂³W/∂F_I ∂F_J ∂F_K H_K`. Symmetric, linear in
    /// `H`, and zero for `Linear` without fibres. Used for the exact Hessian of `λᵀ f_int(q)`.
    /// `None` if `det F ≤ 0`. Here `H` is the direction, not the displacement gradient;
    /// wrapper for [`Self::tangent_derivative_grad`]`(F − I, H)`.
    #[allow(non_snake_case)]
    pub fn tangent_derivative(
        &self,
        F: &Matrix3<f64>,
        H: &Matrix3<f64>,
    ) -> Option<SMatrix<f64, 9, 9>> {
        self.tangent_derivative_grad(&displacement_gradient(F), H)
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

    /// Central-difference gradient of a scalar function `f` at `X`, step `h`.
    #[allow(non_snake_case)]
    fn fd_gradient(f: impl Fn(&Matrix3<f64>) -> f64, X: &Matrix3<f64>, h: f64) -> Matrix3<f64> {
        Matrix3::from_fn(|k, l| {
            let d = basis(k, l) * h;
            (f(&(X + d)) - f(&(X - d))) / (2.0 * h)
        })
    }

    /// Central-difference Jacobian of a tensor function `f` at `X`, step `h`, in the 9×9
    /// tangent layout.
    #[allow(non_snake_case)]
    fn fd_jacobian(f: impl Fn(&Matrix3<f64>) -> Matrix3<f64>, X: &Matrix3<f64>, h: f64) -> Mat9 {
        let mut A = Mat9::zeros();
        for (k, l) in (0..9).map(|c| (c / 3, c % 3)) {
            let d = basis(k, l) * h;
            let dP = f(&(X + d)) - f(&(X - d));
            for (i, j) in (0..9).map(|r| (r / 3, r % 3)) {
                A[(vec_index(i, j), vec_index(k, l))] = dP[(i, j)] / (2.0 * h);
            }
        }
        A
    }

    /// Central-difference gradient of `W` at `F`, step `h`.
    #[allow(non_snake_case)]
    pub(super) fn fd_stress(m: &Material, F: &Matrix3<f64>, h: f64) -> Matrix3<f64> {
        fd_gradient(|F| m.energy_density(F).unwrap(), F, h)
    }

    /// Central-difference derivative of `P` at `F`, step `h`, in the 9×9 tangent layout.
    #[allow(non_snake_case)]
    pub(super) fn fd_tangent(m: &Material, F: &Matrix3<f64>, h: f64) -> Mat9 {
        fd_jacobian(|F| m.first_piola(F).unwrap(), F, h)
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

    /// The `H`-based derivative chain: asserts `W → P → A → dA` of the `_grad` functions agree
    /// with central differences in `H` at every `H = F − I` of the sample deformations (and
    /// every sample direction `dH`), to relative tolerance `tol`; that `evaluate_grad` matches
    /// the separate functions; that `A` and `dA` are symmetric; and that every `_grad` value
    /// agrees with the `F`-based function at `F = I + H` and with the textbook `F` formulas
    /// ([`textbook_energy_and_stress`]) to 1e-13 relative.
    #[allow(non_snake_case)]
    pub(super) fn check_grad_derivatives(model: MaterialModel, tol: f64) {
        let m = material(model);
        let (mu, _) = m.lame();
        // Largest error seen per check: [agreement with F API / textbook, W->P, P->A, A->dA].
        let mut worst = [0.0_f64; 4];
        for (n, F) in sample_deformations().iter().enumerate() {
            let H = F - Matrix3::identity();
            let (W, P, A) = m.evaluate_grad(&H).unwrap();
            assert_eq!(Some(W), m.energy_density_grad(&H), "sample {n}: W");
            assert_eq!(Some(P), m.first_piola_grad(&H), "sample {n}: P");
            assert_eq!(Some(A), m.tangent_grad(&H), "sample {n}: A");

            // Moderate strain: H and F versions agree, and match the textbook F formulas.
            let (W_F, P_F, A_F) = m.evaluate(F).unwrap();
            let (W_t, P_t) = textbook_energy_and_stress(&m, F).unwrap();
            for (what, w) in [("F API", W_F), ("textbook", W_t)] {
                let e = (W - w).abs() / W.abs().max(mu);
                worst[0] = worst[0].max(e);
                assert!(e < 1e-13, "{model:?} sample {n}: W vs {what}, rel {e:e}");
            }
            for (what, p) in [("F API", P_F), ("textbook", P_t)] {
                let e = rel_err(&P, &p, mu);
                worst[0] = worst[0].max(e);
                assert!(e < 1e-13, "{model:?} sample {n}: P vs {what}, rel {e:e}");
            }
            let e = rel_err(&A, &A_F, mu);
            worst[0] = worst[0].max(e);
            assert!(e < 1e-13, "{model:?} sample {n}: A vs F API, rel {e:e}");

            let e = rel_err(
                &fd_gradient(|H| m.energy_density_grad(H).unwrap(), &H, 1e-6),
                &P,
                mu,
            );
            worst[1] = worst[1].max(e);
            assert!(
                e < tol,
                "{model:?} sample {n}: W_grad -> P_grad rel err {e:e}"
            );
            let e = rel_err(
                &fd_jacobian(|H| m.first_piola_grad(H).unwrap(), &H, 1e-6),
                &A,
                mu,
            );
            worst[2] = worst[2].max(e);
            assert!(
                e < tol,
                "{model:?} sample {n}: P_grad -> A_grad rel err {e:e}"
            );
            let e = rel_err(&A.transpose(), &A, mu);
            assert!(
                e < 1e-14,
                "{model:?} sample {n}: A_grad asymmetric, rel {e:e}"
            );

            for (q, dH) in sample_directions().iter().enumerate() {
                let dA = m.tangent_derivative_grad(&H, dH).unwrap();
                let e = rel_err(&dA, &m.tangent_derivative(F, dH).unwrap(), mu);
                worst[0] = worst[0].max(e);
                assert!(e < 1e-13, "{model:?} sample {n} dir {q}: dA vs F API {e:e}");
                let h = 1e-6;
                let fd = (m.tangent_grad(&(H + dH * h)).unwrap()
                    - m.tangent_grad(&(H - dH * h)).unwrap())
                    / (2.0 * h);
                let e = rel_err(&fd, &dA, mu);
                worst[3] = worst[3].max(e);
                assert!(
                    e < tol,
                    "{model:?} sample {n} dir {q}: A_grad -> dA_grad {e:e}"
                );
                let e = rel_err(&dA.transpose(), &dA, mu);
                assert!(
                    e < 1e-14,
                    "{model:?} sample {n} dir {q}: dA asymmetric {e:e}"
                );
            }
        }
        eprintln!(
            "{model:?} grad checks, max rel err: vs F/textbook {:.1e}, W->P {:.1e}, \
             P->A {:.1e}, A->dA {:.1e}",
            worst[0], worst[1], worst[2], worst[3]
        );
    }

    /// Textbook `F`-based energy and stress, as the models computed them before the `H`-based
    /// API: `ε = sym(F − I)`; `E = (FᵀF − I)/2`, `P = F S`; neo-Hookean
    /// `W = μ/2 (tr(FᵀF) − 3) − μ ln(det F) + λ/2 ln²(det F)`, `P = μ F + (λ ln J − μ) F⁻ᵀ`.
    /// An independent reference at moderate strain, and the demonstration of the cancellation
    /// at tiny strain. `None` if `det F ≤ 0`.
    #[allow(non_snake_case)]
    pub(super) fn textbook_energy_and_stress(
        m: &Material,
        F: &Matrix3<f64>,
    ) -> Option<(f64, Matrix3<f64>)> {
        let (mu, lambda) = m.lame();
        let I = Matrix3::identity();
        let J = F.determinant();
        if !(J.is_finite() && J > 0.0) {
            return None;
        }
        let hooke = |e: &Matrix3<f64>| {
            let tr = e.trace();
            (
                mu * e.norm_squared() + 0.5 * lambda * tr * tr,
                e * (2.0 * mu) + I * (lambda * tr),
            )
        };
        Some(match m.model {
            MaterialModel::Linear => hooke(&((F - I + (F - I).transpose()) * 0.5)),
            MaterialModel::Stvk => {
                let (W, S) = hooke(&((F.transpose() * F - I) * 0.5));
                (W, F * S)
            }
            MaterialModel::NeoHookean => {
                let lnJ = J.ln();
                let G = F.try_inverse()?.transpose();
                (
                    0.5 * mu * (F.norm_squared() - 3.0) - mu * lnJ + 0.5 * lambda * lnJ * lnJ,
                    F * mu + G * (lambda * lnJ - mu),
                )
            }
        })
    }

    /// Relative errors at tiny strain `H = s H0` (`H0` the general first sample direction) against the linearized response, `P ≈ s C:H0` and `W ≈ s²/2 H0:C:H0` with
    /// `C` the isotropic small-strain tensor (the true values differ from these by `O(s)`
    /// relative).
    #[derive(Debug)]
    pub(super) struct TinyStrainErrors {
        /// `_grad` functions at `H`.
        pub p_grad: f64,
        pub w_grad: f64,
        /// `F`-based API at `F = I + H` (`H` already rounded when forming `F`).
        pub p_f_api: f64,
        pub w_f_api: f64,
        /// Textbook `F` formulas at `F = I + H`.
        pub p_textbook: f64,
        pub w_textbook: f64,
    }

    /// Measures [`TinyStrainErrors`] for `model` at scale `s`.
    #[allow(non_snake_case)]
    pub(super) fn tiny_strain_errors(model: MaterialModel, s: f64) -> TinyStrainErrors {
        let m = material(model);
        let (mu, lambda) = m.lame();
        let H0 = sample_directions()[0];
        let eps0 = (H0 + H0.transpose()) * 0.5;
        let P_lin = eps0 * (2.0 * mu) + Matrix3::identity() * (lambda * eps0.trace());
        let W_lin = 0.5 * P_lin.dot(&H0);
        let H = H0 * s;
        let F = Matrix3::identity() + H;
        let p_err = |P: Matrix3<f64>| rel_err(&(P / s), &P_lin, 0.0);
        let w_err = |W: f64| (W / (s * s) - W_lin).abs() / W_lin;
        let (W_t, P_t) = textbook_energy_and_stress(&m, &F).unwrap();
        TinyStrainErrors {
            p_grad: p_err(m.first_piola_grad(&H).unwrap()),
            w_grad: w_err(m.energy_density_grad(&H).unwrap()),
            p_f_api: p_err(m.first_piola(&F).unwrap()),
            w_f_api: w_err(m.energy_density(&F).unwrap()),
            p_textbook: p_err(P_t),
            w_textbook: w_err(W_t),
        }
    }

    /// Asserts the `_grad` functions reproduce the linearized response at `H = s H0` to 1e-6
    /// relative; returns the measured errors (printed for the record).
    pub(super) fn check_tiny_strain(model: MaterialModel, s: f64) -> TinyStrainErrors {
        let e = tiny_strain_errors(model, s);
        eprintln!("{model:?} tiny strain s = {s:e}: {e:?}");
        assert!(e.p_grad < 1e-6, "{model:?}: P_grad rel err {:e}", e.p_grad);
        assert!(e.w_grad < 1e-6, "{model:?}: W_grad rel err {:e}", e.w_grad);
        e
    }
}

#[cfg(test)]
#[allow(non_snake_case)]
mod tests {
    use super::test_support::{material, sample_deformations, sample_directions};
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
                let D = F - Matrix3::identity();
                assert!(
                    m.energy_density_grad(&D).is_none(),
                    "{model:?} bad {n}: W_grad"
                );
                assert!(
                    m.first_piola_grad(&D).is_none(),
                    "{model:?} bad {n}: P_grad"
                );
                assert!(m.tangent_grad(&D).is_none(), "{model:?} bad {n}: A_grad");
                assert!(
                    m.evaluate_grad(&D).is_none(),
                    "{model:?} bad {n}: eval_grad"
                );
                assert!(
                    m.tangent_derivative_grad(&D, &H).is_none(),
                    "{model:?} bad {n}: dA_grad"
                );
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

    #[test]
    fn det_minus_one_matches_determinant_and_keeps_tiny_strains() {
        // Moderate strain: same as det(I + H) - 1 up to round-off.
        for (n, F) in sample_deformations().iter().enumerate() {
            let H = F - Matrix3::identity();
            let d = det_minus_one(&H) - (F.determinant() - 1.0);
            assert!(d.abs() < 1e-14, "sample {n}: {d:e}");
        }
        // Tiny strain: J - 1 = s tr H0 + s^2 I2(H0) + s^3 det H0 to full relative accuracy.
        let H0 = sample_directions()[0];
        let s = 1e-9;
        let exact = s * H0.trace() + s * s * second_invariant(&H0);
        let got = det_minus_one(&(H0 * s));
        assert!(
            (got - exact).abs() < 4.0 * f64::EPSILON * exact.abs(),
            "{got:e} vs {exact:e}"
        );
        assert_eq!(
            checked_jacobian_minus_one(&Matrix3::identity().scale(-1.0)),
            None
        );
    }
}
