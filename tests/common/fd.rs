//! Helpers of the finite-difference checks of the model (`model_derivatives`, `spread_guides`,
//! `material_regions`).

use softreach::fem::model::ModelScratch;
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

/// ‖a − b‖.
pub fn diff_norm(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}
