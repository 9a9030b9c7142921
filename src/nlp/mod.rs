//! Nonlinear programs in the form Ipopt solves,
//!
//! ```text
//!   minimise f(x)  over x ∈ ℝⁿ   subject to   g_l ≤ g(x) ≤ g_u,   x_l ≤ x ≤ x_u,
//! ```
//!
//! behind a safe trait ([`Nlp`]) that can be implemented and tested without Ipopt, a
//! finite-difference derivative checker ([`check_derivatives`]) and a reference problem
//! ([`Hs071`]). The Ipopt adapter lives in [`ipopt`].
//!
//! Sparse matrices are given as a pattern of `(row, col)` pairs (0-based) returned once per
//! solve, and values in the same order on every evaluation. Duplicate pairs are summed.
//! The Hessian of the Lagrangian
//! `L(x, λ) = σ f(x) + Σ_i λ_i g_i(x)` lists the lower triangle only (`row >= col`).

#[allow(unsafe_code)] // FFI: Ipopt's C interface and the KKT hook MUMPS calls.
pub mod ipopt;
pub mod ray;
pub mod reduced;
pub mod solver;

use crate::{Error, Result};

/// A smooth nonlinear program with `n_vars()` variables and `n_cons()` constraints.
///
/// Evaluation methods return `false` (`None` for the objective) when `x` is not a valid point
/// (e.g. an inverted element). Ipopt then treats the trial point as an evaluation error and
/// cuts the step back (backtracking line search); at the starting point it gives up. Never
/// return NaN instead.
///
/// Output buffers are zeroed before every call (by the Ipopt adapter and by
/// [`check_derivatives`]), so implementations may accumulate into them.
pub trait Nlp {
    /// Number of variables `n`.
    fn n_vars(&self) -> usize;
    /// Number of constraints `m`.
    fn n_cons(&self) -> usize;
    /// Fills variable bounds `x_l, x_u` (length `n`) and constraint bounds `g_l, g_u`
    /// (length `m`). Use `±f64::INFINITY` for absent bounds and `g_l[i] == g_u[i]` for
    /// equalities.
    fn bounds(&self, x_l: &mut [f64], x_u: &mut [f64], g_l: &mut [f64], g_u: &mut [f64]);
    /// Fills the starting point `x` (length `n`).
    fn initial_point(&self, x: &mut [f64]);
    /// Optional warm-start multipliers: bound multipliers `z_l, z_u` (length `n`, ≥ 0) and
    /// constraint multipliers `lambda` (length `m`). Return true if filled. Only used when the
    /// solver is asked to warm-start.
    fn initial_multipliers(&self, z_l: &mut [f64], z_u: &mut [f64], lambda: &mut [f64]) -> bool {
        let _ = (z_l, z_u, lambda);
        false
    }
    /// Objective `f(x)`, or `None` if `x` is not a valid point.
    fn objective(&mut self, x: &[f64]) -> Option<f64>;
    /// Gradient `∇f(x)` into `g` (length `n`); false if `x` is not a valid point.
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> bool;
    /// Constraint values `g(x)` into `c` (length `m`); false if `x` is not a valid point.
    fn constraints(&mut self, x: &[f64], c: &mut [f64]) -> bool;
    /// Sparsity pattern of the constraint Jacobian `∂g/∂x`, as `(row < m, col < n)` pairs.
    /// Called once per solve.
    fn jacobian_structure(&self) -> Vec<(usize, usize)>;
    /// Jacobian values in the order of [`jacobian_structure`](Self::jacobian_structure).
    fn jacobian_values(&mut self, x: &[f64], vals: &mut [f64]) -> bool;
    /// Sparsity pattern of the lower triangle (`row >= col`) of `∇²ₓₓL`. Called once per solve.
    fn hessian_structure(&self) -> Vec<(usize, usize)>;
    /// Values of `σ ∇²f(x) + Σ_i λ_i ∇²g_i(x)` (σ = `obj_factor`) in the order of
    /// [`hessian_structure`](Self::hessian_structure).
    fn hessian_values(
        &mut self,
        x: &[f64],
        obj_factor: f64,
        lambda: &[f64],
        vals: &mut [f64],
    ) -> bool;
}

/// Worst disagreement of one derivative block with central differences.
///
/// The relative error of an entry is `|exact − fd| / max(1, |fd|)`, i.e. relative for entries
/// of magnitude ≥ 1 and absolute below (so that structurally zero entries with FD noise do not
/// count as 100 % errors).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BlockError {
    /// Largest `|exact − fd|`.
    pub max_abs: f64,
    /// Largest `|exact − fd| / max(1, |fd|)`.
    pub max_rel: f64,
    /// `(row, col)` of the entry with the largest relative error (`row = 0` for the gradient).
    pub worst: Option<(usize, usize)>,
}

impl BlockError {
    fn record(&mut self, row: usize, col: usize, exact: f64, fd: f64) {
        let abs = (exact - fd).abs();
        let rel = abs / fd.abs().max(1.0);
        // NaN errors win, so that a NaN derivative is never reported as agreement.
        if abs > self.max_abs || abs.is_nan() {
            self.max_abs = abs;
        }
        if rel > self.max_rel || rel.is_nan() {
            self.max_rel = rel;
            self.worst = Some((row, col));
        }
    }
}

/// Result of [`check_derivatives`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DerivativeReport {
    /// `∇f` against differences of `f`.
    pub gradient: BlockError,
    /// The full `m × n` Jacobian against differences of `g` (entries outside the pattern are
    /// compared with 0).
    pub jacobian: BlockError,
    /// The full symmetric `n × n` Hessian of the Lagrangian (σ = 1), rebuilt from the lower
    /// triangle, against differences of `∇f + Jᵀλ`.
    pub hessian: BlockError,
}

impl DerivativeReport {
    /// Largest relative error over all blocks.
    pub fn max_rel(&self) -> f64 {
        self.gradient
            .max_rel
            .max(self.jacobian.max_rel)
            .max(self.hessian.max_rel)
    }

    /// True when every block's relative error is at most `tol` (false if any is NaN).
    pub fn passes(&self, tol: f64) -> bool {
        [self.gradient, self.jacobian, self.hessian]
            .iter()
            .all(|b| b.max_rel <= tol)
    }
}

fn eval_failed(what: &str, x_desc: &str) -> Error {
    Error::Optimizer(format!(
        "derivative check: {what} reported an invalid point at {x_desc}; check at a point \
         farther from the boundary of the domain or use a smaller step"
    ))
}

/// Checks the exact derivatives of `nlp` at `x` against central differences with step
/// `h_j = h · max(1, |x_j|)`, using constraint multipliers `lambda` (length `m`) and σ = 1 for
/// the Hessian of the Lagrangian.
///
/// Cost: `2n` evaluations of f, g, ∇f and the Jacobian; memory `O(n + m + nnz)` (the matrices
/// are compared column by column, never densely). `h ≈ 1e-6` suits O(1) variables.
///
/// Errors when the patterns are out of range, the Hessian pattern is not lower-triangular, or
/// a callback reports an invalid point.
pub fn check_derivatives(
    nlp: &mut dyn Nlp,
    x: &[f64],
    lambda: &[f64],
    h: f64,
) -> Result<DerivativeReport> {
    let n = nlp.n_vars();
    let m = nlp.n_cons();
    if x.len() != n || lambda.len() != m {
        return Err(Error::Optimizer(format!(
            "derivative check: x has length {} and lambda {}, expected n = {n} and m = {m}",
            x.len(),
            lambda.len()
        )));
    }
    if !(h > 0.0 && h.is_finite()) {
        return Err(Error::Optimizer(format!(
            "derivative check: step h = {h} must be positive and finite"
        )));
    }
    let jac = nlp.jacobian_structure();
    let hess = nlp.hessian_structure();
    validate_structure(&jac, m, n, false)?;
    validate_structure(&hess, n, n, true)?;

    // Exact derivatives at x, arranged by column: (row, value) lists.
    let mut grad = vec![0.0; n];
    if !nlp.gradient(x, &mut grad) {
        return Err(eval_failed("gradient", "x"));
    }
    let mut jac_vals = vec![0.0; jac.len()];
    if !nlp.jacobian_values(x, &mut jac_vals) {
        return Err(eval_failed("jacobian_values", "x"));
    }
    let mut hess_vals = vec![0.0; hess.len()];
    if !nlp.hessian_values(x, 1.0, lambda, &mut hess_vals) {
        return Err(eval_failed("hessian_values", "x"));
    }
    let mut jac_cols: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
    for (&(r, c), &v) in jac.iter().zip(&jac_vals) {
        jac_cols[c].push((r, v));
    }
    let mut hess_cols: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
    for (&(r, c), &v) in hess.iter().zip(&hess_vals) {
        hess_cols[c].push((r, v));
        if r != c {
            hess_cols[r].push((c, v));
        }
    }

    let mut report = DerivativeReport::default();
    let mut xp = x.to_vec();
    let (mut c_plus, mut c_minus) = (vec![0.0; m], vec![0.0; m]);
    let (mut gl_plus, mut gl_minus) = (vec![0.0; n], vec![0.0; n]);
    let mut jv = vec![0.0; jac.len()];
    let mut exact_col_m = vec![0.0; m];
    let mut exact_col_n = vec![0.0; n];

    for j in 0..n {
        let hj = h * x[j].abs().max(1.0);
        let desc = |sign: &str| format!("x {sign} {hj:e}·e_{j}");
        let mut side = |sign: f64, c: &mut [f64], gl: &mut [f64]| -> Result<f64> {
            xp[j] = x[j] + sign * hj;
            c.fill(0.0);
            gl.fill(0.0);
            jv.fill(0.0);
            let s = if sign > 0.0 { "+" } else { "-" };
            let f = nlp
                .objective(&xp)
                .ok_or_else(|| eval_failed("objective", &desc(s)))?;
            if !nlp.constraints(&xp, c) {
                return Err(eval_failed("constraints", &desc(s)));
            }
            // ∇ₓL = ∇f + Jᵀλ at the perturbed point.
            if !nlp.gradient(&xp, gl) {
                return Err(eval_failed("gradient", &desc(s)));
            }
            if !nlp.jacobian_values(&xp, &mut jv) {
                return Err(eval_failed("jacobian_values", &desc(s)));
            }
            for (&(r, c), &v) in jac.iter().zip(&jv) {
                gl[c] += lambda[r] * v;
            }
            Ok(f)
        };
        let f_plus = side(1.0, &mut c_plus, &mut gl_plus)?;
        let f_minus = side(-1.0, &mut c_minus, &mut gl_minus)?;
        xp[j] = x[j];
        let inv = 0.5 / hj;

        report
            .gradient
            .record(0, j, grad[j], (f_plus - f_minus) * inv);

        exact_col_m.iter_mut().for_each(|v| *v = 0.0);
        for &(r, v) in &jac_cols[j] {
            exact_col_m[r] += v;
        }
        for i in 0..m {
            let fd = (c_plus[i] - c_minus[i]) * inv;
            report.jacobian.record(i, j, exact_col_m[i], fd);
        }

        exact_col_n.iter_mut().for_each(|v| *v = 0.0);
        for &(r, v) in &hess_cols[j] {
            exact_col_n[r] += v;
        }
        for i in 0..n {
            let fd = (gl_plus[i] - gl_minus[i]) * inv;
            report.hessian.record(i, j, exact_col_n[i], fd);
        }
    }
    Ok(report)
}

/// Checks a sparsity pattern: indices in range and, for a Hessian, lower-triangular.
pub(crate) fn validate_structure(
    pattern: &[(usize, usize)],
    rows: usize,
    cols: usize,
    lower: bool,
) -> Result<()> {
    let what = if lower {
        "hessian_structure"
    } else {
        "jacobian_structure"
    };
    for (k, &(r, c)) in pattern.iter().enumerate() {
        if r >= rows || c >= cols {
            return Err(Error::Optimizer(format!(
                "{what}: entry {k} = ({r}, {c}) is outside the {rows} x {cols} matrix"
            )));
        }
        if lower && r < c {
            return Err(Error::Optimizer(format!(
                "{what}: entry {k} = ({r}, {c}) is in the upper triangle; list the lower \
                 triangle (row >= col) only"
            )));
        }
    }
    Ok(())
}

/// Hock–Schittkowski problem 71, the Ipopt tutorial problem:
///
/// ```text
///   min  x₀x₃(x₀ + x₁ + x₂) + x₂
///   s.t. x₀x₁x₂x₃ + offset₀ ≥ 25,   x₀² + x₁² + x₂² + x₃² + offset₁ = 40,   1 ≤ x ≤ 5,
/// ```
///
/// started at (1, 5, 5, 1); optimum x* ≈ (1, 4.743, 3.82115, 1.379408), f* ≈ 17.014017.
/// Used to smoke-test the Ipopt installation and the adapter. `g_offset` shifts the
/// constraints (Ipopt's warm-start example uses `g_offset = [0.2, 0]`).
#[derive(Debug, Clone, Default)]
pub struct Hs071 {
    /// Added to the constraint values.
    pub g_offset: [f64; 2],
    /// Warm-start multipliers returned by `initial_multipliers` (`z_l`, `z_u`, `lambda`).
    pub multipliers: Option<(Vec<f64>, Vec<f64>, Vec<f64>)>,
}

impl Nlp for Hs071 {
    fn n_vars(&self) -> usize {
        4
    }
    fn n_cons(&self) -> usize {
        2
    }
    fn bounds(&self, x_l: &mut [f64], x_u: &mut [f64], g_l: &mut [f64], g_u: &mut [f64]) {
        x_l.fill(1.0);
        x_u.fill(5.0);
        g_l.copy_from_slice(&[25.0, 40.0]);
        g_u.copy_from_slice(&[f64::INFINITY, 40.0]);
    }
    fn initial_point(&self, x: &mut [f64]) {
        x.copy_from_slice(&[1.0, 5.0, 5.0, 1.0]);
    }
    fn initial_multipliers(&self, z_l: &mut [f64], z_u: &mut [f64], lambda: &mut [f64]) -> bool {
        match &self.multipliers {
            Some((l, u, lam)) => {
                z_l.copy_from_slice(l);
                z_u.copy_from_slice(u);
                lambda.copy_from_slice(lam);
                true
            }
            None => false,
        }
    }
    fn objective(&mut self, x: &[f64]) -> Option<f64> {
        Some(x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2])
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> bool {
        g[0] = x[0] * x[3] + x[3] * (x[0] + x[1] + x[2]);
        g[1] = x[0] * x[3];
        g[2] = x[0] * x[3] + 1.0;
        g[3] = x[0] * (x[0] + x[1] + x[2]);
        true
    }
    fn constraints(&mut self, x: &[f64], c: &mut [f64]) -> bool {
        c[0] = x[0] * x[1] * x[2] * x[3] + self.g_offset[0];
        c[1] = x.iter().map(|v| v * v).sum::<f64>() + self.g_offset[1];
        true
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        (0..2).flat_map(|r| (0..4).map(move |c| (r, c))).collect()
    }
    fn jacobian_values(&mut self, x: &[f64], vals: &mut [f64]) -> bool {
        vals[0] = x[1] * x[2] * x[3];
        vals[1] = x[0] * x[2] * x[3];
        vals[2] = x[0] * x[1] * x[3];
        vals[3] = x[0] * x[1] * x[2];
        for j in 0..4 {
            vals[4 + j] = 2.0 * x[j];
        }
        true
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        (0..4).flat_map(|r| (0..=r).map(move |c| (r, c))).collect()
    }
    fn hessian_values(&mut self, x: &[f64], sigma: f64, lambda: &[f64], v: &mut [f64]) -> bool {
        // Order: (0,0) (1,0) (1,1) (2,0) (2,1) (2,2) (3,0) (3,1) (3,2) (3,3).
        let (l0, l1) = (lambda[0], lambda[1]);
        v[0] = sigma * 2.0 * x[3] + l1 * 2.0;
        v[1] = sigma * x[3] + l0 * x[2] * x[3];
        v[2] = l1 * 2.0;
        v[3] = sigma * x[3] + l0 * x[1] * x[3];
        v[4] = l0 * x[0] * x[3];
        v[5] = l1 * 2.0;
        v[6] = sigma * (2.0 * x[0] + x[1] + x[2]) + l0 * x[1] * x[2];
        v[7] = sigma * x[0] + l0 * x[0] * x[2];
        v[8] = sigma * x[0] + l0 * x[0] * x[1];
        v[9] = l1 * 2.0;
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// HS071 with one Hessian entry off by `delta`.
    struct WrongHessian(Hs071, usize, f64);

    impl Nlp for WrongHessian {
        fn n_vars(&self) -> usize {
            self.0.n_vars()
        }
        fn n_cons(&self) -> usize {
            self.0.n_cons()
        }
        fn bounds(&self, a: &mut [f64], b: &mut [f64], c: &mut [f64], d: &mut [f64]) {
            self.0.bounds(a, b, c, d)
        }
        fn initial_point(&self, x: &mut [f64]) {
            self.0.initial_point(x)
        }
        fn objective(&mut self, x: &[f64]) -> Option<f64> {
            self.0.objective(x)
        }
        fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> bool {
            self.0.gradient(x, g)
        }
        fn constraints(&mut self, x: &[f64], c: &mut [f64]) -> bool {
            self.0.constraints(x, c)
        }
        fn jacobian_structure(&self) -> Vec<(usize, usize)> {
            self.0.jacobian_structure()
        }
        fn jacobian_values(&mut self, x: &[f64], v: &mut [f64]) -> bool {
            self.0.jacobian_values(x, v)
        }
        fn hessian_structure(&self) -> Vec<(usize, usize)> {
            self.0.hessian_structure()
        }
        fn hessian_values(&mut self, x: &[f64], s: f64, l: &[f64], v: &mut [f64]) -> bool {
            let ok = self.0.hessian_values(x, s, l, v);
            v[self.1] += self.2;
            ok
        }
    }

    const X: [f64; 4] = [1.3, 4.1, 3.7, 1.9];
    const LAMBDA: [f64; 2] = [-0.55, 0.16];

    #[test]
    fn hs071_exact_derivatives_agree_with_fd() {
        let report = check_derivatives(&mut Hs071::default(), &X, &LAMBDA, 1e-6).unwrap();
        assert!(report.passes(1e-7), "{report:?}");
        assert!(report.hessian.max_abs < 1e-6);
    }

    #[test]
    fn wrong_off_diagonal_hessian_entry_is_flagged_at_both_positions() {
        // Entry 4 is (2, 1); the checker must see the error in the symmetric matrix.
        let mut nlp = WrongHessian(Hs071::default(), 4, 0.01);
        let report = check_derivatives(&mut nlp, &X, &LAMBDA, 1e-6).unwrap();
        assert!(report.gradient.max_rel < 1e-7 && report.jacobian.max_rel < 1e-7);
        assert!((report.hessian.max_abs - 0.01).abs() < 1e-6, "{report:?}");
        let worst = report.hessian.worst.unwrap();
        assert!(worst == (2, 1) || worst == (1, 2), "{worst:?}");
        assert!(!report.passes(1e-4));
    }

    #[test]
    fn invalid_inputs_are_errors() {
        let mut nlp = Hs071::default();
        assert!(check_derivatives(&mut nlp, &X[..3], &LAMBDA, 1e-6).is_err());
        assert!(check_derivatives(&mut nlp, &X, &LAMBDA, 0.0).is_err());
        let e = validate_structure(&[(0, 1)], 4, 4, true).unwrap_err();
        assert!(e.to_string().contains("lower triangle"), "{e}");
        let e = validate_structure(&[(2, 0)], 2, 4, false).unwrap_err();
        assert!(e.to_string().contains("outside the 2 x 4"), "{e}");
    }
}
