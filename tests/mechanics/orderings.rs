//! The tangent's fill-reducing ordering: AMD, or METIS's nested dissection where it fills
//! less ([`CholeskyAnalysis::for_groups`]).
//!
//! - On the chambered trunk nested dissection is kept: its factor has at most 0.9 of AMD's
//!   values, and it solves the tangent's systems to the same solution.
//! - On the paper's trunk (a slender, solid body: nearly banded) AMD is kept, so the tendon
//!   robots' results do not move.
//! - A given order must be a permutation.

use softreach::fem::assembly::Pattern;
use softreach::scenario::Scenario;
use softreach::statics::Model;
use softreach::statics::linear::{CholeskyAnalysis, Ordering, SparseCholesky};
use softreach::statics::ordering::{ND_GAIN, nested_dissection};
use std::path::Path;
use std::sync::Arc;

fn model(path: &str) -> Model {
    Scenario::load(Path::new(path))
        .unwrap()
        .build_model()
        .unwrap()
        .0
}

fn solve(analysis: Arc<CholeskyAnalysis>, k: &[f64], b: &[f64]) -> Vec<f64> {
    let mut chol = SparseCholesky::with_analysis(analysis).unwrap();
    assert!(chol.factorize(k));
    let mut x = b.to_vec();
    chol.solve_in_place(&mut x).unwrap();
    x
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

#[test]
fn nested_dissection_is_kept_on_the_chambered_trunk_and_solves_the_same_systems() {
    let m = model("benches/scenarios/pneumatic-3-chambers-coarse.toml");
    let p = &m.pattern;
    let amd = Arc::new(CholeskyAnalysis::new(p).unwrap());
    let kept = m.cholesky().unwrap().analysis().clone();
    assert_eq!(kept.ordering(), Ordering::NestedDissection);
    assert!(
        (kept.factor_nnz() as f64) <= ND_GAIN * amd.factor_nnz() as f64,
        "{} against AMD's {}",
        kept.factor_nnz(),
        amd.factor_nnz()
    );
    // The same order as nested_dissection on the node graph gives.
    let nd = CholeskyAnalysis::with_permutation(p, nested_dissection(p, &m.dof_nodes()).unwrap())
        .unwrap();
    assert_eq!(nd.factor_nnz(), kept.factor_nnz());
    // K x = b with both factors: the same x to round-off, and a small residual.
    let k = m.tangent_at_rest().unwrap();
    let b: Vec<f64> = (0..m.n_free)
        .map(|i| ((i * 7919) % 1009) as f64 / 1009.0 - 0.5)
        .collect();
    let (xa, xn) = (solve(amd, &k, &b), solve(kept, &k, &b));
    let diff: Vec<f64> = xa.iter().zip(&xn).map(|(a, b)| a - b).collect();
    assert!(
        norm(&diff) <= 1e-9 * norm(&xa),
        "{:e}",
        norm(&diff) / norm(&xa)
    );
    let mut kx = vec![0.0; m.n_free];
    p.sym_mul_add(&k, &xn, &mut kx);
    let res: Vec<f64> = kx.iter().zip(&b).map(|(a, b)| a - b).collect();
    assert!(norm(&res) <= 1e-9 * norm(&b), "{:e}", norm(&res) / norm(&b));
}

#[test]
fn the_paper_trunk_keeps_amd() {
    let m = model("scenarios/trunk-3-tendons.toml");
    let kept = m.cholesky().unwrap().analysis().clone();
    assert_eq!(kept.ordering(), Ordering::Amd);
    assert_eq!(
        kept.factor_nnz(),
        CholeskyAnalysis::new(&m.pattern).unwrap().factor_nnz()
    );
}

#[test]
fn a_given_order_must_be_a_permutation() {
    let p = Pattern::from_groups(4, [&[0u32, 1, 2, 3][..]].into_iter());
    for (perm, why) in [
        (vec![0, 1, 2], "an ordering of 3 unknowns for a matrix of 4"),
        (vec![0, 1, 1, 3], "not a permutation (unknown 1 at 2)"),
        (vec![0, 1, 2, 4], "not a permutation (unknown 4 at 3)"),
    ] {
        let e = CholeskyAnalysis::with_permutation(&p, perm).unwrap_err();
        assert!(e.to_string().contains(why), "{e}");
    }
    let a = CholeskyAnalysis::with_permutation(&p, vec![3, 2, 1, 0]).unwrap();
    assert_eq!((a.ordering(), a.dim()), (Ordering::Given, 4));
    // Groups that are not one per unknown give no order.
    assert!(nested_dissection(&p, &[0, 0, 1]).is_none());
}
