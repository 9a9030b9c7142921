//! Second-order terms of the model for exact Hessians of optimisation Lagrangians.
//!
//! An NLP whose constraints are the equilibrium residual `r(q; u) = f_int(q) + Σ_k u_k ∇L_k(q)
//! − f_ext` (n_free rows) needs, for multipliers `λ ∈ R^{n_free}` (units of the Lagrangian per newton, per row),
//!
//! ```text
//!   ∇²_qq (λᵀ r) = Σ_e V_e Bᵀ dA(F_e)[G_e(λ)] B  +  Σ_k u_k ∇³L_k(q)[λ]      (n_free × n_free)
//!   ∂²(λᵀ r)/∂u_k ∂q = ∇²L_k(q) λ                                             (n_free,)
//!   ∂²(λᵀ r)/∂u² = 0
//! ```
//!
//! where `G_e(λ) = Σ_a λ_a ⊗ ∇N_a` is the "deformation-gradient change" the multipliers would
//! cause in element `e` (λ restricted to its nodes, zero on fixed nodes), `dA[G]` the
//! directional derivative of the material tangent ([`Material::tangent_derivative`]) and
//! `B` the element's gradient operator ([`Element::accumulate_matrix`] does `Bᵀ T B`), summed
//! over each element's quadrature points with their weights. This holds
//! because `λᵀ f_int = Σ_e Σ_g w_g P(F_g) : G_g(λ)` and each `F_g` is affine in `q`; the third
//! derivative of `W` is fully symmetric, so which slot `G` fills does not matter. The tendon
//! terms are in [`crate::actuation::tendon`]'s third-order section.
//!
//! The q-block has the sparsity of the tangent, so values go into [`FeModel::pattern`] order
//! through the same scatter maps as the stiffness.
//!
//! [`Material::tangent_derivative`]: super::material::Material::tangent_derivative
//! [`Element::accumulate_matrix`]: super::element::Element::accumulate_matrix

use super::assembly::NONE;
use super::element::{Element, ElementBuffer, MAX_DOFS, PACKED_DOFS, packed};
use super::material::MaterialModel;
use super::model::{FeModel, ModelScratch};
use crate::error::{Error, Result};
use nalgebra::{Matrix3, SMatrix, Vector3};

/// Scratch for the second-order evaluations: node positions and displacements at `q`, and
/// the multipliers as node vectors. Owned by the caller so repeated evaluations do not
/// allocate.
#[derive(Debug, Clone, Default)]
pub struct HessianScratch {
    /// Positions and displacements at `q`.
    pub model: ModelScratch,
    /// λ per node (zero on fixed nodes), one vector per node.
    pub dir: Vec<Vector3<f64>>,
    /// The directions of [`FeModel::residual_hessian_form`] per node.
    pub dirs: Vec<Vec<Vector3<f64>>>,
}

impl FeModel {
    /// `hv = ∇²_qq (λᵀ r)(q; u)` (overwritten; lower triangle in [`FeModel::pattern`] order):
    /// the internal-force term for every element plus `u_k ∇³g_k[λ]` for every actuator.
    ///
    /// `q`, `lambda`: (n_free,); `u`: (n_u,) (N). Units of `hv`: `[λ]·N/m²`.
    /// Errors with [`Error::InvalidState`] naming the inverted elements (det F ≤ 0).
    #[allow(non_snake_case)]
    pub fn residual_hessian_into(
        &self,
        q: &[f64],
        u: &[f64],
        lambda: &[f64],
        hv: &mut [f64],
        s: &mut HessianScratch,
    ) -> Result<()> {
        self.update(q, &mut s.model);
        self.displacements_into(lambda, &mut s.dir);
        hv.iter_mut().for_each(|v| *v = 0.0);
        let nd = self.element_dofs();
        let mut block: ElementBuffer = [0.0; PACKED_DOFS];
        self.for_each_tangent_derivative(&s.model.d, &s.dir, |e, el, point| match point {
            Some((g, _, dA)) => el.accumulate_matrix(g, dA, &mut block[..packed(nd)]),
            None => {
                self.scatter_element_matrix(e, &block[..packed(nd)], hv);
                block[..packed(nd)].iter_mut().for_each(|v| *v = 0.0);
            }
        })?;
        for (k, &uk) in u.iter().enumerate().take(self.actuators.len()) {
            if uk != 0.0 {
                self.accumulate_actuator_hessian_derivative(k, &s.model.x, &s.dir, uk, hv);
            }
        }
        Ok(())
    }

    /// The form `M[a][b] = d_aᵀ ∇²_qq (λᵀ r)(q; u) d_b` of the same matrix as
    /// [`residual_hessian_into`](Self::residual_hessian_into) on a few directions `d_a`
    /// ((n_free,) each), without assembling it: per quadrature point
    /// `w_g vec(H_a)ᵀ dA[G(λ)] vec(H_b)` with `H_a = Σ_n d_{a,n} ⊗ ∇N_n`, plus the tendons'
    /// `u_k d_aᵀ ∇³L_k[λ] d_b`. The reduced Hessian needs only this (three sensitivities on
    /// the 3-tendon trunk), and it skips the element matrices and their scatter.
    ///
    /// Returns the symmetric `n_d × n_d` matrix (row-major). Errors with
    /// [`Error::InvalidState`] naming the inverted elements (det F ≤ 0).
    #[allow(non_snake_case)]
    pub fn residual_hessian_form(
        &self,
        q: &[f64],
        u: &[f64],
        lambda: &[f64],
        directions: &[&[f64]],
        s: &mut HessianScratch,
    ) -> Result<Vec<f64>> {
        let nd = directions.len();
        self.update(q, &mut s.model);
        self.displacements_into(lambda, &mut s.dir);
        s.dirs.resize_with(nd, Vec::new);
        for (field, d) in s.dirs.iter_mut().zip(directions) {
            self.displacements_into(d, field);
        }
        let mut out = vec![0.0; nd * nd];
        let mut h = vec![[0.0f64; 9]; nd];
        let mut th = vec![[0.0f64; 9]; nd];
        let dirs = &s.dirs;
        self.for_each_tangent_derivative(&s.model.d, &s.dir, |_, el, point| {
            let Some((g, _, dA)) = point else {
                return;
            };
            let w = el.weights[g];
            for (ha, field) in h.iter_mut().zip(dirs) {
                let H = el.displacement_gradient(g, field);
                for (r, v) in ha.iter_mut().enumerate() {
                    *v = H[(r / 3, r % 3)];
                }
            }
            // T vec(H_b), then the dots with vec(H_a).
            for (tb, hb) in th.iter_mut().zip(&h) {
                for (r, v) in tb.iter_mut().enumerate() {
                    *v = (0..9).map(|c| dA[(r, c)] * hb[c]).sum();
                }
            }
            for a in 0..nd {
                for b in 0..=a {
                    let v: f64 = h[a].iter().zip(&th[b]).map(|(x, y)| x * y).sum();
                    out[a * nd + b] += w * v;
                }
            }
        })?;
        for (k, &uk) in u.iter().enumerate().take(self.actuators.len()) {
            if uk == 0.0 {
                continue;
            }
            let act = &self.actuators[k];
            for group in 0..self.actuator_groups[k].len() {
                act.for_each_group_hessian_derivative(group, &s.model.x, &s.dir, |na, nb, m| {
                    for a in 0..nd {
                        let xa = s.dirs[a][na];
                        if xa == Vector3::zeros() {
                            continue;
                        }
                        for b in 0..=a {
                            out[a * nd + b] += uk * xa.dot(&(m * s.dirs[b][nb]));
                        }
                    }
                });
            }
        }
        for a in 0..nd {
            for b in 0..a {
                out[b * nd + a] = out[a * nd + b];
            }
        }
        Ok(out)
    }

    /// `out = ∇²_qq r(q; u)[d, d]` (overwritten; (n_free,), newtons per unit of d squared): the second
    /// directional derivative of the equilibrium residual along `d` ((n_free,)), that is
    /// `d²/dε² r(q + ε d; u)` at ε = 0. Per quadrature point the stress `dA[G] vec(G)` with
    /// `G = Σ_n d_n ⊗ ∇N_n`, spread like the internal force, plus the tendons'
    /// `u_k ∇³L_k[d, d]`. The second-order term of the equilibrium path `q(u)`
    /// (`q'' = −K⁻¹ (r_qq[S δ, S δ] + 2 Σ_k δ_k ∇²L_k S δ)` along a tension step δ) needs it.
    ///
    /// Errors with [`Error::InvalidState`] naming the inverted elements (det F ≤ 0).
    #[allow(non_snake_case)]
    pub fn residual_second_derivative_into(
        &self,
        q: &[f64],
        u: &[f64],
        d: &[f64],
        out: &mut [f64],
        s: &mut HessianScratch,
    ) -> Result<()> {
        self.update(q, &mut s.model);
        self.displacements_into(d, &mut s.dir);
        out.iter_mut().for_each(|v| *v = 0.0);
        let nd = self.element_dofs();
        let mut fe = [0.0; MAX_DOFS];
        self.for_each_tangent_derivative(&s.model.d, &s.dir, |e, el, point| match point {
            Some((g, G, dA)) => {
                let P2 = Matrix3::from_fn(|i, k| {
                    let r = 3 * i + k;
                    (0..9).map(|c| dA[(r, c)] * G[(c / 3, c % 3)]).sum()
                });
                el.accumulate_forces(g, &P2, &mut fe[..nd]);
            }
            None => {
                for (&dof, &f) in self.elem_dofs(e).iter().zip(&fe[..nd]) {
                    if dof != NONE {
                        out[dof as usize] += f;
                    }
                }
                fe[..nd].iter_mut().for_each(|v| *v = 0.0);
            }
        })?;
        let dof_map = &self.dof_map;
        for (k, &uk) in u.iter().enumerate().take(self.actuators.len()) {
            if uk == 0.0 {
                continue;
            }
            let act = &self.actuators[k];
            for group in 0..self.actuator_groups[k].len() {
                act.for_each_group_hessian_derivative(group, &s.model.x, &s.dir, |na, nb, m| {
                    let v = uk * (m * s.dir[nb]);
                    for i in 0..3 {
                        let dof = dof_map[3 * na + i];
                        if dof != NONE {
                            out[dof as usize] += v[i];
                        }
                    }
                });
            }
        }
        Ok(())
    }

    /// The loop the second-order terms share: at every quadrature point of every element where
    /// the direction field `dir` (per node) has a non-zero gradient `G = Σ_n dir_n ⊗ ∇N_n`,
    /// `visit(e, el, Some((g, G, dA)))` with `dA = dA(F)[G]` the directional derivative of the
    /// material tangent at the displacements `d`; then `visit(e, el, None)` once the element's
    /// points are done, if any of them was visited (callers flush and clear their element
    /// buffer there, so an element the direction does not reach costs nothing). Each element
    /// takes its own material ([`FeModel::element_material`]); the linear material's tangent (without
    /// fibres) is constant: its elements are not visited, but their inversion still counts. Errors with
    /// [`Error::InvalidState`] naming the inverted elements (det F ≤ 0).
    #[allow(non_snake_case)]
    fn for_each_tangent_derivative(
        &self,
        d: &[Vector3<f64>],
        dir: &[Vector3<f64>],
        mut visit: impl FnMut(usize, &Element<'_>, Option<(usize, &Matrix3<f64>, &SMatrix<f64, 9, 9>)>),
    ) -> Result<()> {
        let mut bad = Vec::new();
        'elements: for (e, el) in self.elements.iter().enumerate() {
            let material = self.element_material(e);
            let constant_tangent =
                material.model == MaterialModel::Linear && material.fibre.is_none();
            let mut visited = false;
            for g in 0..el.weights.len() {
                if constant_tangent {
                    if !(el.deformation_gradient(g, d).determinant() > 0.0) {
                        bad.push(e);
                        continue 'elements;
                    }
                    continue;
                }
                // The material takes H = ∇u itself (forming F = I + H first would round tiny
                // strains to an absolute 1e-16); G = Σ_a dir_a ⊗ ∇N_a, in the same form.
                let H = el.displacement_gradient(g, d);
                let G = el.displacement_gradient(g, dir);
                let Some(dA) = self.point_material(e, g).tangent_derivative_grad(&H, &G) else {
                    bad.push(e);
                    continue 'elements;
                };
                if G != Matrix3::zeros() {
                    visit(e, &el, Some((g, &G, &dA)));
                    visited = true;
                }
            }
            if visited {
                visit(e, &el, None);
            }
        }
        if bad.is_empty() {
            Ok(())
        } else {
            Err(Error::InvalidState {
                message: "inverted element (det F <= 0)".into(),
                element_ids: bad,
            })
        }
    }

    /// Adds `scale · ∇³g_k[dir]` (the derivative of actuator `k`'s Hessian along the node
    /// field `dir`) into `hv` (lower triangle, [`FeModel::pattern`] order). `x`: node positions.
    pub fn accumulate_actuator_hessian_derivative(
        &self,
        k: usize,
        x: &[Vector3<f64>],
        dir: &[Vector3<f64>],
        scale: f64,
        hv: &mut [f64],
    ) {
        let a = &self.actuators[k];
        for (group, local) in self.actuator_groups[k].iter().enumerate() {
            // Same local order and scatter map as the actuator's stiffness (`Actuator::groups`).
            let map = &self.actuator_scatter[k][group];
            let m = local.len() * 3;
            a.for_each_group_hessian_derivative(group, x, dir, |na, nb, h| {
                let (Ok(la), Ok(lb)) = (local.binary_search(&na), local.binary_search(&nb)) else {
                    return;
                };
                for i in 0..3 {
                    for j in 0..3 {
                        let slot = map[(3 * la + i) * m + 3 * lb + j];
                        if slot != NONE {
                            hv[slot as usize] += scale * h[(i, j)];
                        }
                    }
                }
            });
        }
    }

    /// `out = ∇²g_k(q) λ` (overwritten; (n_free,), `[λ]·[g]/m²`): the mixed derivative
    /// `∂²(λᵀ r)/∂u_k ∂q`.
    pub fn actuator_hessian_vector_into(
        &self,
        k: usize,
        q: &[f64],
        lambda: &[f64],
        out: &mut [f64],
        s: &mut HessianScratch,
    ) {
        self.positions_into(q, &mut s.model.x);
        self.displacements_into(lambda, &mut s.dir);
        out.iter_mut().for_each(|v| *v = 0.0);
        let dof_map = &self.dof_map;
        self.actuators[k].for_each_hessian_vector(&s.model.x, &s.dir, |node, v| {
            for i in 0..3 {
                let d = dof_map[3 * node + i];
                if d != NONE {
                    out[d as usize] += v[i];
                }
            }
        });
    }

    /// Free dofs (sorted) through which actuator `k` acts: the rows where `∇g_k` and
    /// `∇²g_k λ` can be non-zero.
    pub fn actuator_free_dofs(&self, k: usize) -> Vec<usize> {
        let mut v: Vec<usize> = self.actuators[k]
            .nodes()
            .into_iter()
            .flat_map(|n| (0..3).map(move |i| 3 * n + i))
            .filter_map(|g| {
                let d = self.dof_map[g];
                (d != NONE).then_some(d as usize)
            })
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    }
}

#[cfg(test)]
mod tests {
    //! Reference: central differences of the tangent-times-λ, `d/dε K(q + ε e_j; u) λ`, and of
    //! the tendon gradient, `d/dε ∇L_k(q + ε λ)`. Mesh: beam 0.08 × 0.02 × 0.02 m, 4 × 1 × 1
    //! cells, clamped at x = 0 (48 free dofs); E = 1e5 Pa, ν = 0.3; two tendons; u = (0.7,
    //! 1.3) N; q a smooth field of ~1 mm. Step 1e-7 m. Tolerance: relative error (norm of
    //! difference / norm of exact) 1e-6; measured 3.5e-11 (StVK), 8.4e-11 (neo-Hookean),
    //! 1.3e-8 (linear: tendon terms only, 400x smaller) and 4e-11..9e-11 (∇²L_k λ).
    use super::*;
    use crate::fem::model::norm;
    use crate::scenario::Scenario;

    fn model(material: &str) -> FeModel {
        let text = format!(
            r#"
[mesh]
generator = "beam"
size = [0.08, 0.02, 0.02]
cells = [4, 1, 1]
[material]
model = "{material}"
young = 1.0e5
poisson = 0.3
density = 1000.0
[fixed]
box = [[0.0, 0.0, 0.0], [0.0, 0.02, 0.02]]
[[tendon]]
points = [[0.0, 0.01, 0.017], [0.02, 0.01, 0.017], [0.04, 0.01, 0.017], [0.06, 0.01, 0.017], [0.08, 0.01, 0.017]]
max_tension = 2.0
[[tendon]]
points = [[-0.01, 0.016, 0.01], [0.02, 0.016, 0.01], [0.04, 0.016, 0.01], [0.06, 0.016, 0.01], [0.08, 0.016, 0.01]]
max_tension = 2.0
"#
        );
        Scenario::parse(&text, None)
            .unwrap()
            .build_model()
            .unwrap()
            .0
            .fe()
            .clone()
    }

    fn smooth(n: usize, amp: f64, phase: f64) -> Vec<f64> {
        (0..n)
            .map(|i| {
                let t = i as f64 + phase;
                amp * ((1.3 * t).sin() + 0.5 * (0.37 * t + 1.0).cos())
            })
            .collect()
    }

    fn tangent(m: &FeModel, q: &[f64], u: &[f64]) -> Vec<f64> {
        let mut r = vec![0.0; m.n_free];
        let mut k = vec![0.0; m.pattern.nnz()];
        m.assemble_into(
            q,
            u,
            1.0,
            &mut r,
            Some(&mut k),
            &mut ModelScratch::default(),
        )
        .unwrap();
        k
    }

    #[test]
    fn residual_hessian_matches_differences_of_tangent_times_lambda() {
        for material in ["stvk", "neo-hookean", "linear"] {
            let m = model(material);
            let n = m.n_free;
            let (q, lambda, u) = (smooth(n, 1e-3, 0.0), smooth(n, 1.0, 3.0), [0.7, 1.3]);
            let mut hv = vec![0.0; m.pattern.nnz()];
            let mut s = HessianScratch::default();
            m.residual_hessian_into(&q, &u, &lambda, &mut hv, &mut s)
                .unwrap();
            let h = 1e-7;
            let (mut diff2, mut exact2) = (0.0, 0.0);
            for j in 0..n {
                let column = |sign: f64| {
                    let mut qp = q.clone();
                    qp[j] += sign * h;
                    let k = tangent(&m, &qp, &u);
                    let mut y = vec![0.0; n];
                    m.pattern.sym_mul_add(&k, &lambda, &mut y);
                    y
                };
                let (yp, ym) = (column(1.0), column(-1.0));
                for i in 0..n {
                    let fd = (yp[i] - ym[i]) / (2.0 * h);
                    let ex = m.pattern.slot(i, j).map_or(0.0, |s| hv[s]);
                    diff2 += (fd - ex).powi(2);
                    exact2 += ex * ex;
                }
            }
            let rel = diff2.sqrt() / exact2.sqrt().max(f64::MIN_POSITIVE);
            if material == "linear" {
                // Only the tendons' third derivative remains.
                assert!(exact2.sqrt() > 0.0 && rel < 1e-6, "{material}: rel {rel:e}");
            } else {
                assert!(rel < 1e-6, "{material}: rel {rel:e}");
            }
        }
    }

    #[test]
    fn hessian_form_matches_the_assembled_hessian_on_its_directions() {
        // The form on three directions against dᵀ H d with H assembled (itself checked
        // against differences above): the same sums in another order, so round-off apart.
        for material in ["stvk", "neo-hookean", "linear"] {
            let m = model(material);
            let n = m.n_free;
            let (q, lambda, u) = (smooth(n, 1e-3, 0.0), smooth(n, 1.0, 3.0), [0.7, 1.3]);
            let dirs = [
                smooth(n, 1.0, 1.0),
                smooth(n, 0.3, 7.0),
                smooth(n, 2.0, 11.0),
            ];
            let refs: Vec<&[f64]> = dirs.iter().map(|d| &d[..]).collect();
            let mut s = HessianScratch::default();
            let form = m
                .residual_hessian_form(&q, &u, &lambda, &refs, &mut s)
                .unwrap();
            let mut hv = vec![0.0; m.pattern.nnz()];
            m.residual_hessian_into(&q, &u, &lambda, &mut hv, &mut s)
                .unwrap();
            let mut scale = 0.0f64;
            let mut worst = 0.0f64;
            for b in 0..3 {
                let mut y = vec![0.0; n];
                m.pattern.sym_mul_add(&hv, &dirs[b], &mut y);
                for a in 0..3 {
                    let ex: f64 = dirs[a].iter().zip(&y).map(|(x, z)| x * z).sum();
                    scale = scale.max(ex.abs());
                    worst = worst.max((form[a * 3 + b] - ex).abs());
                }
            }
            assert!(scale > 0.0, "{material}: the form is zero");
            assert!(worst <= 1e-11 * scale, "{material}: {worst:e} of {scale:e}");
        }
        // Inverted elements are reported as by the assembly.
        let m = model("neo-hookean");
        let q: Vec<f64> = smooth(m.n_free, 0.5, 0.0);
        let d = vec![1.0; m.n_free];
        let e = m
            .residual_hessian_form(&q, &[0.0, 0.0], &d, &[&d], &mut HessianScratch::default())
            .unwrap_err();
        assert!(
            matches!(e, Error::InvalidState { ref element_ids, .. } if !element_ids.is_empty()),
            "{e}"
        );
    }

    #[test]
    fn residual_second_derivative_matches_differences_of_the_tangent() {
        // d/dε K(q + ε d) d at ε = 0 by central differences of the assembled tangent.
        for material in ["stvk", "neo-hookean", "linear"] {
            let m = model(material);
            let n = m.n_free;
            let (q, d, u) = (smooth(n, 1e-3, 0.0), smooth(n, 1e-3, 5.0), [0.7, 1.3]);
            let mut exact = vec![0.0; n];
            m.residual_second_derivative_into(
                &q,
                &u,
                &d,
                &mut exact,
                &mut HessianScratch::default(),
            )
            .unwrap();
            let h = 1e-4;
            let kd = |sign: f64| {
                let qp: Vec<f64> = q.iter().zip(&d).map(|(a, b)| a + sign * h * b).collect();
                let k = tangent(&m, &qp, &u);
                let mut y = vec![0.0; n];
                m.pattern.sym_mul_add(&k, &d, &mut y);
                y
            };
            let (yp, ym) = (kd(1.0), kd(-1.0));
            let diff: Vec<f64> = (0..n)
                .map(|i| (yp[i] - ym[i]) / (2.0 * h) - exact[i])
                .collect();
            let rel = norm(&diff) / norm(&exact);
            assert!(norm(&exact) > 0.0 && rel < 1e-6, "{material}: rel {rel:e}");
        }
    }

    #[test]
    fn tendon_hessian_vector_matches_gradient_differences() {
        let m = model("neo-hookean");
        let n = m.n_free;
        let (q, lambda) = (smooth(n, 1e-3, 0.0), smooth(n, 1.0, 3.0));
        let mut s = HessianScratch::default();
        for k in 0..2 {
            let mut hv = vec![0.0; n];
            m.actuator_hessian_vector_into(k, &q, &lambda, &mut hv, &mut s);
            let h = 1e-7;
            let grad = |sign: f64| {
                let qp: Vec<f64> = q
                    .iter()
                    .zip(&lambda)
                    .map(|(a, b)| a + sign * h * b)
                    .collect();
                let mut g = vec![0.0; n];
                m.actuator_gradient_into(k, &qp, &mut g, &mut ModelScratch::default());
                g
            };
            let (gp, gm) = (grad(1.0), grad(-1.0));
            let fd: Vec<f64> = gp
                .iter()
                .zip(&gm)
                .map(|(a, b)| (a - b) / (2.0 * h))
                .collect();
            let diff: Vec<f64> = fd.iter().zip(&hv).map(|(a, b)| a - b).collect();
            let rel = norm(&diff) / norm(&hv);
            assert!(rel < 1e-6, "tendon {k}: rel {rel:e}");
            // Non-zero rows only where the tendon acts.
            let rows = m.actuator_free_dofs(k);
            for (i, v) in hv.iter().enumerate() {
                assert!(*v == 0.0 || rows.binary_search(&i).is_ok(), "row {i}");
            }
        }
    }

    #[test]
    fn inverted_elements_are_reported() {
        let m = model("neo-hookean");
        let q: Vec<f64> = smooth(m.n_free, 0.5, 0.0);
        let lambda = vec![1.0; m.n_free];
        let mut hv = vec![0.0; m.pattern.nnz()];
        let e = m
            .residual_hessian_into(
                &q,
                &[0.0, 0.0],
                &lambda,
                &mut hv,
                &mut HessianScratch::default(),
            )
            .unwrap_err();
        assert!(
            matches!(e, Error::InvalidState { ref element_ids, .. } if !element_ids.is_empty()),
            "{e}"
        );
    }
}
