//! Helpers of the finite-difference checks of the model (`model_derivatives`, `spread_guides`).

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

/// ‖a − b‖.
pub fn diff_norm(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}
