//! Helpers of the finite-difference checks of the model (`model_derivatives`, `spread_guides`,
//! `material_regions`, `fibres`).

use softreach::fem::hessian::HessianScratch;
use softreach::fem::model::{ModelScratch, norm};
use softreach::statics::Model;

/// The residual r(q; u) under the full dead load.
pub fn residual(model: &Model, q: &[f64], u: &[f64]) -> Vec<f64> {
    let mut r = vec![0.0; model.n_free];
    model
        .assemble_into(q, u, 1.0, &mut r, None, &mut ModelScratch::default())
        .unwrap();
    r
}

/// The tangent's values (in `model.pattern`'s order) under the full dead load.
pub fn tangent(model: &Model, q: &[f64], u: &[f64]) -> Vec<f64> {
    let mut r = vec![0.0; model.n_free];
    let mut k = vec![0.0; model.pattern.nnz()];
    model
        .assemble_into(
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

/// Central differences of the energy with step `h`, every dof: the residual's approximation.
pub fn energy_gradient(model: &Model, q: &[f64], u: &[f64], h: f64) -> Vec<f64> {
    let mut s = ModelScratch::default();
    (0..q.len())
        .map(|i| {
            let (mut qp, mut qm) = (q.to_vec(), q.to_vec());
            qp[i] += h;
            qm[i] -= h;
            let ep = model.energy(&qp, u, 1.0, &mut s).unwrap();
            let em = model.energy(&qm, u, 1.0, &mut s).unwrap();
            (ep - em) / (2.0 * h)
        })
        .collect()
}

/// How far `other` (the same model with one ingredient taken out) moves the residual at
/// `(q, u)`: ‖r_other − r‖ / ‖r‖. A check that the ingredient matters in a derivative test.
pub fn residual_change(model: &Model, other: &Model, q: &[f64], u: &[f64]) -> f64 {
    let r = residual(model, q, u);
    diff_norm(&residual(other, q, u), &r) / norm(&r)
}

/// ‖a − b‖.
pub fn diff_norm(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// A smooth, deterministic test vector of length `n`: `amp (sin 1.3 t + ½ cos(0.37 t + 1))`,
/// `t = i + phase`.
pub fn smooth(n: usize, amp: f64, phase: f64) -> Vec<f64> {
    (0..n)
        .map(|i| {
            let t = i as f64 + phase;
            amp * ((1.3 * t).sin() + 0.5 * (0.37 * t + 1.0).cos())
        })
        .collect()
}

/// Relative errors of the model's derivatives at `(q, u)` against central differences of step
/// `h`, every dof: energy → residual, residual → tangent, and tangent × `lambda` → the
/// third-derivative term ∇²(λᵀ r) (`Model::residual_hessian_into`). Each is ‖FD − exact‖ /
/// ‖exact‖ over the whole vector or matrix.
pub struct DerivativeErrors {
    /// Energy → residual.
    pub residual: f64,
    /// Residual → tangent.
    pub tangent: f64,
    /// Tangent × λ → ∇²(λᵀ r).
    pub third: f64,
}

impl DerivativeErrors {
    /// Prints the three errors after `what` and asserts each is below `tol`.
    pub fn assert_below(&self, tol: f64, what: &str) {
        let (r, k, h) = (self.residual, self.tangent, self.third);
        println!("{what}: E→r {r:.2e}, r→K {k:.2e}, Kλ→∇²(λᵀr) {h:.2e}");
        assert!(r < tol, "{what}: energy → residual {r:e}");
        assert!(k < tol, "{what}: residual → tangent {k:e}");
        assert!(h < tol, "{what}: tangent → third derivative {h:e}");
    }
}

pub fn derivative_errors(
    model: &Model,
    q: &[f64],
    u: &[f64],
    lambda: &[f64],
    h: f64,
) -> DerivativeErrors {
    let n = model.n_free;
    let r = residual(model, q, u);
    let e_r = diff_norm(&energy_gradient(model, q, u, h), &r) / norm(&r);
    let k = tangent(model, q, u);
    let (mut diff2, mut exact2) = (0.0, 0.0);
    for j in 0..n {
        let (mut qp, mut qm) = (q.to_vec(), q.to_vec());
        qp[j] += h;
        qm[j] -= h;
        let (rp, rm) = (residual(model, &qp, u), residual(model, &qm, u));
        for i in 0..n {
            let ex = model.pattern.slot(i, j).map_or(0.0, |p| k[p]);
            diff2 += ((rp[i] - rm[i]) / (2.0 * h) - ex).powi(2);
            exact2 += ex * ex;
        }
    }
    let e_k = diff2.sqrt() / exact2.sqrt();
    let mut hv = vec![0.0; model.pattern.nnz()];
    model
        .residual_hessian_into(q, u, lambda, &mut hv, &mut HessianScratch::default())
        .unwrap();
    let (mut diff2, mut exact2) = (0.0, 0.0);
    for j in 0..n {
        let column = |sign: f64| {
            let mut qp = q.to_vec();
            qp[j] += sign * h;
            let k = tangent(model, &qp, u);
            let mut y = vec![0.0; n];
            model.pattern.sym_mul_add(&k, lambda, &mut y);
            y
        };
        let (yp, ym) = (column(1.0), column(-1.0));
        for i in 0..n {
            let ex = model.pattern.slot(i, j).map_or(0.0, |p| hv[p]);
            diff2 += ((yp[i] - ym[i]) / (2.0 * h) - ex).powi(2);
            exact2 += ex * ex;
        }
    }
    DerivativeErrors {
        residual: e_r,
        tangent: e_k,
        third: diff2.sqrt() / exact2.sqrt(),
    }
}
