//! The step of projected Newton as the exact minimizer of its quadratic model over the input
//! box: `min_d gᵀd + ½ dᵀ M d` subject to `lo ≤ d ≤ hi` (with `lo ≤ 0 ≤ hi`, so `d = 0` is
//! feasible), `M` symmetric positive definite and small (the free inputs of one ray).
//!
//! Solved by a primal active-set method (Nocedal & Wright, *Numerical Optimization*, 2nd ed.,
//! Algorithm 16.3, specialised to bounds): a working set of inputs held at a bound; the model
//! minimized exactly over the others; a step to the first bound it crosses adds that bound;
//! at a minimizer over the working set, the bound whose multiplier has the wrong sign (the
//! model's gradient pointing back into the box) leaves it. With `M` positive definite the
//! model decreases strictly at every step that moves, no working set repeats, and the method
//! ends after finitely many steps at the unique minimizer.
//!
//! Why: the plain projected Newton step clamps the free Newton step onto the box, which is not
//! the model's minimizer over the box when the step crosses a bound; the next iteration (one
//! more equilibrium and reduced Hessian) corrects it. With 9 tendons, most of them at a bound
//! on every boundary point, rays spent about half of their iterations that way (a tendon
//! released by the ε-active set overshooting to its other bound and coming back).

use nalgebra::{DMatrix, DVector};

/// Minimize `gᵀd + ½ dᵀ m d` over `lo ≤ d ≤ hi` (`m` symmetric positive definite,
/// `lo ≤ 0 ≤ hi` componentwise). Returns the minimizer, or `None` when a subproblem cannot be
/// factorized (`m` not positive definite) or the iteration limit `10 (n + 1)` is reached
/// (finite termination makes that an internal inconsistency, e.g. NaN input).
pub fn box_qp(m: &DMatrix<f64>, g: &DVector<f64>, lo: &[f64], hi: &[f64]) -> Option<DVector<f64>> {
    let n = g.len();
    debug_assert!(m.nrows() == n && m.ncols() == n && lo.len() == n && hi.len() == n);
    if (0..n).any(|k| !(lo[k] <= 0.0 && 0.0 <= hi[k])) {
        return None;
    }
    // Working set: Some(false) held at lo, Some(true) held at hi.
    let mut held: Vec<Option<bool>> = vec![None; n];
    let mut d = DVector::<f64>::zeros(n);
    // Start with the bounds the gradient at d = 0 pushes against and that are tight.
    for k in 0..n {
        if lo[k] == 0.0 && g[k] > 0.0 {
            held[k] = Some(false);
        } else if hi[k] == 0.0 && g[k] < 0.0 {
            held[k] = Some(true);
        }
    }
    for _ in 0..10 * (n + 1) {
        let free: Vec<usize> = (0..n).filter(|&k| held[k].is_none()).collect();
        // Minimizer over the free inputs with the held ones at their bounds.
        let mut target = d.clone();
        if !free.is_empty() {
            let f = free.len();
            let mff = DMatrix::from_fn(f, f, |a, b| m[(free[a], free[b])]);
            let rhs = DVector::from_fn(f, |a, _| {
                let k = free[a];
                -g[k]
                    - (0..n)
                        .filter(|&j| held[j].is_some())
                        .map(|j| m[(k, j)] * d[j])
                        .sum::<f64>()
            });
            let x = mff.cholesky()?.solve(&rhs);
            for (a, &k) in free.iter().enumerate() {
                target[k] = x[a];
            }
        }
        if target.iter().any(|x| !x.is_finite()) {
            return None;
        }
        // Step towards it as far as the box allows.
        let mut alpha = 1.0f64;
        let mut blocking = None;
        for &k in &free {
            let p = target[k] - d[k];
            let room = if p > 0.0 {
                (hi[k] - d[k]) / p
            } else if p < 0.0 {
                (lo[k] - d[k]) / p
            } else {
                f64::INFINITY
            };
            if room < alpha {
                alpha = room.max(0.0);
                blocking = Some((k, p > 0.0));
            }
        }
        if let Some((k, upper)) = blocking {
            d += (&target - &d) * alpha;
            // Exactly on the bound it reached.
            d[k] = if upper { hi[k] } else { lo[k] };
            held[k] = Some(upper);
            continue;
        }
        d = target;
        // Multipliers of the held bounds: the model's gradient must push outwards.
        let grad = g + m * &d;
        let worst = (0..n)
            .filter_map(|k| match held[k] {
                Some(false) if grad[k] < 0.0 => Some((k, -grad[k])),
                Some(true) if grad[k] > 0.0 => Some((k, grad[k])),
                _ => None,
            })
            .max_by(|a, b| a.1.total_cmp(&b.1));
        match worst {
            Some((k, _)) => held[k] = None,
            None => return Some(d),
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The minimizer by brute force: every assignment of each input to lo, hi or free, the
    /// free ones solved exactly, the feasible point of lowest model value kept.
    fn brute(m: &DMatrix<f64>, g: &DVector<f64>, lo: &[f64], hi: &[f64]) -> DVector<f64> {
        let n = g.len();
        let model = |d: &DVector<f64>| g.dot(d) + 0.5 * d.dot(&(m * d));
        let mut best: Option<(f64, DVector<f64>)> = None;
        for code in 0..3usize.pow(n as u32) {
            let mut c = code;
            let mut d = DVector::zeros(n);
            let mut free = Vec::new();
            for k in 0..n {
                match c % 3 {
                    0 => d[k] = lo[k],
                    1 => d[k] = hi[k],
                    _ => free.push(k),
                }
                c /= 3;
            }
            if !free.is_empty() {
                let f = free.len();
                let mff = DMatrix::from_fn(f, f, |a, b| m[(free[a], free[b])]);
                let rhs = DVector::from_fn(f, |a, _| {
                    let k = free[a];
                    -g[k]
                        - (0..n)
                            .filter(|j| !free.contains(j))
                            .map(|j| m[(k, j)] * d[j])
                            .sum::<f64>()
                });
                let x = mff.lu().solve(&rhs).unwrap();
                for (a, &k) in free.iter().enumerate() {
                    d[k] = x[a];
                }
            }
            if (0..n).all(|k| d[k] >= lo[k] - 1e-12 && d[k] <= hi[k] + 1e-12) {
                let v = model(&d);
                if best.as_ref().is_none_or(|(b, _)| v < *b) {
                    best = Some((v, d));
                }
            }
        }
        best.unwrap().1
    }

    /// A small deterministic generator (no dependency on the crate's random streams).
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((self.0 >> 11) as f64) / ((1u64 << 53) as f64)
        }
    }

    #[test]
    fn matches_brute_force_on_random_problems() {
        let mut r = Lcg(7);
        for case in 0..400 {
            let n = 1 + case % 6;
            // M = A Aᵀ + c I with c from 1e-3 (ill-conditioned) to 1.
            let a = DMatrix::from_fn(n, n, |_, _| 2.0 * r.next() - 1.0);
            let c = 10f64.powf(-3.0 * r.next());
            let m = &a * a.transpose() + DMatrix::identity(n, n) * c;
            let g = DVector::from_fn(n, |_, _| 4.0 * r.next() - 2.0);
            // Some bounds tight at 0 (an input on its bound), the others up to 1 away.
            let lo: Vec<f64> = (0..n)
                .map(|_| if r.next() < 0.3 { 0.0 } else { -r.next() })
                .collect();
            let hi: Vec<f64> = (0..n)
                .map(|_| if r.next() < 0.3 { 0.0 } else { r.next() })
                .collect();
            let d = box_qp(&m, &g, &lo, &hi).expect("positive definite");
            let e = brute(&m, &g, &lo, &hi);
            let err = (&d - &e).amax();
            assert!(err < 1e-9 * (1.0 + e.amax()) / c, "case {case}: {d} vs {e}");
            // KKT at the answer: feasible, and the gradient pushes against every bound held.
            let grad = &g + &m * &d;
            for k in 0..n {
                assert!(d[k] >= lo[k] && d[k] <= hi[k], "case {case}: infeasible");
                if d[k] > lo[k] && d[k] < hi[k] {
                    assert!(grad[k].abs() < 1e-9 * (1.0 + grad.amax()), "case {case}");
                }
            }
        }
    }

    #[test]
    fn unconstrained_minimizer_inside_the_box_is_the_newton_step() {
        let m = DMatrix::from_row_slice(2, 2, &[2.0, 0.5, 0.5, 1.0]);
        let g = DVector::from_row_slice(&[1.0, -1.0]);
        let d = box_qp(&m, &g, &[-10.0, -10.0], &[10.0, 10.0]).unwrap();
        let newton = -m.clone().cholesky().unwrap().solve(&g);
        assert!((d - newton).amax() < 1e-15);
    }

    #[test]
    fn a_clamped_newton_step_is_not_the_box_minimizer() {
        // The Newton step (-2.89, 2.11) clamped to the box is (-0.5, 0.5); with the first
        // input held at -0.5 the model's minimizer in the second is -0.05.
        let m = DMatrix::from_row_slice(2, 2, &[1.0, 0.9, 0.9, 1.0]);
        let g = DVector::from_row_slice(&[1.0, 0.5]);
        let lo = [-0.5, -0.5];
        let hi = [0.5, 0.5];
        let d = box_qp(&m, &g, &lo, &hi).unwrap();
        let e = brute(&m, &g, &lo, &hi);
        assert!((&d - &e).amax() < 1e-14, "{d} vs {e}");
        assert!(
            (d[0] + 0.5).abs() < 1e-15 && (d[1] + 0.05).abs() < 1e-14,
            "{d}"
        );
        let newton = -m.clone().cholesky().unwrap().solve(&g);
        let clamped = newton.map(|x| x.clamp(-0.5, 0.5));
        let model = |d: &DVector<f64>| g.dot(d) + 0.5 * d.dot(&(&m * d));
        assert!(model(&d) < model(&clamped) - 1e-3);
    }

    #[test]
    fn refuses_an_infeasible_origin_and_an_indefinite_matrix() {
        let m = DMatrix::identity(1, 1);
        let g = DVector::from_element(1, 1.0);
        assert!(box_qp(&m, &g, &[0.1], &[1.0]).is_none());
        let m = DMatrix::from_row_slice(1, 1, &[-1.0]);
        assert!(box_qp(&m, &g, &[-1.0], &[1.0]).is_none());
    }
}
