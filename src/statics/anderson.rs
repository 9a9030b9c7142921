//! Anderson acceleration of chord iterations.
//!
//! A chord iteration solves `r(q) = 0` with one fixed factor F of a tangent near the solution:
//! `q ← q + f(q)`, `f(q) = −F⁻¹ r(q)`, a residual and a back-solve per step and no assembly of
//! the tangent. It contracts at the rate of `I − F⁻¹ K(q*)`, which is small in most directions
//! when F was factorized close to q*, but not in the few directions where the tangent changed
//! the most: on a slender trunk, the soft bending mode out of the plane of bending, whose
//! stiffness the tension changes by a large fraction. Plain chord steps stall there.
//!
//! Anderson mixing (Anderson 1965; Walker & Ni, SIAM J. Numer. Anal. 49 (2011), "type II")
//! keeps the last `m` differences of iterates `Δq_i` and of corrections `Δf_i` and takes
//!
//! `q⁺ = q + f − (ΔQ + ΔF) γ`,  `γ = argmin ‖f − ΔF γ‖₂`,
//!
//! which on a linear problem is GMRES on the preconditioned system `F⁻¹K` (a Krylov method,
//! so a few outlying eigenvalues cost a few iterations each instead of stalling the
//! iteration). The small least-squares problem is solved through its m × m normal equations
//! with a pseudo-inverse (eigenvalues below 1e-12 of the largest dropped), so a repeated
//! difference does not break it.

use nalgebra::{DMatrix, DVector};

/// Differences kept by the chord iterations' mixing, in the static solver and in the reduced
/// evaluator's trials (measured on the 3-tendon trunk: depth 4 and 8 within 2 % of 6; see
/// `nlp::reduced::eval`).
pub const DEPTH: usize = 6;

/// Mixed iterates do not fall monotonically: only this many iterations in a row without a new
/// smallest residual mean that the mixing makes no more progress.
pub const STALL: usize = 3;

/// Anderson mixing state: the last `depth` differences of iterates and corrections.
#[derive(Debug, Clone)]
pub struct Anderson {
    depth: usize,
    dq: Vec<Vec<f64>>,
    df: Vec<Vec<f64>>,
    q_prev: Vec<f64>,
    f_prev: Vec<f64>,
    have_prev: bool,
    gamma: Vec<f64>,
}

impl Anderson {
    /// Mixing of vectors of length `n` over the last `depth` differences (`depth` = 0 gives
    /// plain chord steps).
    pub fn new(n: usize, depth: usize) -> Self {
        Anderson {
            depth,
            dq: Vec::with_capacity(depth),
            df: Vec::with_capacity(depth),
            q_prev: vec![0.0; n],
            f_prev: vec![0.0; n],
            have_prev: false,
            gamma: Vec::with_capacity(depth),
        }
    }

    /// Forget the history (a new iteration, or a new factor F).
    pub fn reset(&mut self) {
        self.dq.clear();
        self.df.clear();
        self.have_prev = false;
    }

    /// Move the iterate `q`, whose chord correction is `f = −F⁻¹ r(q)`, to the next iterate.
    pub fn step(&mut self, q: &mut [f64], f: &[f64]) {
        let n = q.len();
        assert_eq!(f.len(), n, "correction and iterate differ in length");
        if self.have_prev && self.depth > 0 {
            let (mut dq, mut df) = if self.dq.len() == self.depth {
                (self.dq.remove(0), self.df.remove(0))
            } else {
                (vec![0.0; n], vec![0.0; n])
            };
            for i in 0..n {
                dq[i] = q[i] - self.q_prev[i];
                df[i] = f[i] - self.f_prev[i];
            }
            self.dq.push(dq);
            self.df.push(df);
        }
        self.q_prev.copy_from_slice(q);
        self.f_prev.copy_from_slice(f);
        self.have_prev = true;
        let k = self.df.len();
        self.gamma.clear();
        if k > 0 {
            let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
            let g = DMatrix::from_fn(k, k, |i, j| dot(&self.df[i], &self.df[j]));
            let b = DVector::from_fn(k, |i, _| dot(&self.df[i], f));
            let eig = g.symmetric_eigen();
            let lmax = eig.eigenvalues.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let mut c = eig.eigenvectors.transpose() * b;
            for (ci, l) in c.iter_mut().zip(eig.eigenvalues.iter()) {
                *ci = if *l > 1e-12 * lmax { *ci / l } else { 0.0 };
            }
            self.gamma.extend((&eig.eigenvectors * c).iter());
        }
        for i in 0..n {
            let mut s = f[i];
            for (j, gj) in self.gamma.iter().enumerate() {
                s -= gj * (self.dq[j][i] + self.df[j][i]);
            }
            q[i] += s;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// On a linear system `A x = b` with a poor fixed preconditioner (the diagonal), plain
    /// chord steps crawl while Anderson mixing converges in about as many steps as GMRES
    /// needs (n + 1 in exact arithmetic; the normal equations square the condition of the
    /// small least-squares problem, so a few more here).
    #[test]
    fn solves_a_linear_system_that_chord_steps_crawl_on() {
        let n = 8;
        // A tridiagonal SPD matrix with a spread of eigenvalues.
        let a = DMatrix::from_fn(n, n, |i, j| {
            if i == j {
                2.05 + 0.1 * i as f64
            } else if i.abs_diff(j) == 1 {
                -1.0
            } else {
                0.0
            }
        });
        let b = DVector::from_fn(n, |i, _| (i as f64 + 1.0).sin());
        let x_true = a.clone().lu().solve(&b).unwrap();
        let f_of = |x: &[f64]| -> Vec<f64> {
            let r = &a * DVector::from_column_slice(x) - &b;
            (0..n).map(|i| -r[i] / a[(i, i)]).collect()
        };
        let err = |x: &[f64]| (DVector::from_column_slice(x) - &x_true).norm();
        let run = |depth: usize, steps: usize| {
            let mut x = vec![0.0; n];
            let mut mix = Anderson::new(n, depth);
            for _ in 0..steps {
                let f = f_of(&x);
                mix.step(&mut x, &f);
            }
            err(&x)
        };
        let start = err(&vec![0.0; n]);
        let plain = run(0, 2 * n) / start;
        let mixed = run(n, 2 * n) / start;
        println!(
            "relative error after {} steps: plain {plain:.2e}, mixed {mixed:.2e}",
            2 * n
        );
        assert!(mixed < 1e-9, "Anderson error {mixed:e}");
        assert!(plain > 1e-3, "plain chord error {plain:e}");
    }
}
