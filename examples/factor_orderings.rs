//! The two fill-reducing orderings of a model's tangent side by side: faer's AMD and METIS's
//! nested dissection on the node graph, with the factor's size and the time of one numeric
//! factorization (the best of three) for each, and the one the model keeps.
//!
//! `cargo run --release --example factor_orderings -- SCENARIO` (default
//! `scenarios/pneumatic-3-chambers.toml`).

use softreach::scenario::Scenario;
use softreach::statics::linear::{CholeskyAnalysis, SparseCholesky};
use softreach::statics::ordering::nested_dissection;
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

/// The best of three numeric factorizations of `k` on `analysis` (s).
fn factor_time(analysis: Arc<CholeskyAnalysis>, k: &[f64]) -> Result<f64, softreach::Error> {
    let mut chol = SparseCholesky::with_analysis(analysis)?;
    let mut best = f64::INFINITY;
    for _ in 0..3 {
        let t = Instant::now();
        if !chol.factorize(k) {
            return Err(softreach::Error::LinearSolver(
                "the tangent at rest is not positive definite".into(),
            ));
        }
        best = best.min(t.elapsed().as_secs_f64());
    }
    Ok(best)
}

fn main() -> Result<(), softreach::Error> {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "scenarios/pneumatic-3-chambers.toml".into());
    let sc = Scenario::load(Path::new(&path))?;
    let (model, _) = sc.build_model()?;
    let n = model.n_free;
    let pattern = &model.pattern;
    // The tangent at rest (gravity only), positive definite.
    let k = model.tangent_at_rest()?;

    let t = Instant::now();
    let amd = Arc::new(CholeskyAnalysis::new(pattern)?);
    let amd_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let perm = nested_dissection(pattern, &model.dof_nodes()).ok_or_else(|| {
        softreach::Error::LinearSolver("METIS found no nested-dissection order".into())
    })?;
    let nd = Arc::new(CholeskyAnalysis::with_permutation(pattern, perm)?);
    let nd_s = t.elapsed().as_secs_f64();
    let lower = pattern.row_idx.len() as f64;
    println!(
        "{path}: {n} free DOFs, {} values in K's lower triangle",
        pattern.row_idx.len()
    );
    for (name, a, s) in [("AMD", &amd, amd_s), ("nested dissection", &nd, nd_s)] {
        println!(
            "{name:>18}: factor {:>11} values ({:.1}x K), analysis {s:.2} s, numeric LLT {:.3} s",
            a.factor_nnz(),
            a.factor_nnz() as f64 / lower,
            factor_time(a.clone(), &k)?
        );
    }
    println!(
        "the model keeps: {}",
        model.cholesky()?.analysis().ordering().as_str()
    );
    Ok(())
}
