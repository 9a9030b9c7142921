//! The safe Ipopt bridge (`softreach::nlp::ipopt`) against Ipopt 3.11.9 through ipopt-sys 0.6.
//!
//! Reference: Hock–Schittkowski problem 71 as in Ipopt's tutorial and ipopt-sys's own raw test
//! (the hs071 test of the ipopt-sys crate, version 0.6.0): x* = (1, 4.743, 3.82115, 1.379408),
//! f* = 17.014017; the warm re-solve with the first constraint shifted by 0.2 has
//! x* = (1, 4.749269, 3.817510, 1.367870), f* = 16.90362. Tolerance 1e-6 relative, as there.

use std::cell::Cell;
use std::process::Command;

use softreach::nlp::ipopt::{
    DerivativeTest, HessianApproximation, IpoptOptions, IpoptSolver, IpoptStatus, IterInfo,
    MuStrategy, RawOption, derivative_test_report, ipopt_version,
};
use softreach::nlp::{Hs071, Nlp, check_derivatives};

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(1e-14 / rel)
}

fn assert_close(what: &str, got: &[f64], want: &[f64], rel: f64) {
    assert_eq!(got.len(), want.len(), "{what}");
    for (i, (&g, &w)) in got.iter().zip(want).enumerate() {
        assert!(
            close(g, w, rel),
            "{what}[{i}] = {g:e}, expected {w:e} (rel {rel})"
        );
    }
}

/// Wraps an [`Nlp`] and overrides single methods; used to break HS071 in controlled ways.
struct Tweak<F: FnMut(&mut Hs071, &[f64]) -> Option<f64>> {
    inner: Hs071,
    objective: F,
    hessian_error: Option<(usize, f64)>,
    hessian_calls: usize,
}

fn tweak<F: FnMut(&mut Hs071, &[f64]) -> Option<f64>>(objective: F) -> Tweak<F> {
    Tweak {
        inner: Hs071::default(),
        objective,
        hessian_error: None,
        hessian_calls: 0,
    }
}

fn plain(h: &mut Hs071, x: &[f64]) -> Option<f64> {
    h.objective(x)
}

impl<F: FnMut(&mut Hs071, &[f64]) -> Option<f64>> Nlp for Tweak<F> {
    fn n_vars(&self) -> usize {
        self.inner.n_vars()
    }
    fn n_cons(&self) -> usize {
        self.inner.n_cons()
    }
    fn bounds(&self, a: &mut [f64], b: &mut [f64], c: &mut [f64], d: &mut [f64]) {
        self.inner.bounds(a, b, c, d)
    }
    fn initial_point(&self, x: &mut [f64]) {
        self.inner.initial_point(x)
    }
    fn objective(&mut self, x: &[f64]) -> Option<f64> {
        (self.objective)(&mut self.inner, x)
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> bool {
        self.inner.gradient(x, g)
    }
    fn constraints(&mut self, x: &[f64], c: &mut [f64]) -> bool {
        self.inner.constraints(x, c)
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        self.inner.jacobian_structure()
    }
    fn jacobian_values(&mut self, x: &[f64], v: &mut [f64]) -> bool {
        self.inner.jacobian_values(x, v)
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        self.inner.hessian_structure()
    }
    fn hessian_values(&mut self, x: &[f64], s: f64, l: &[f64], v: &mut [f64]) -> bool {
        self.hessian_calls += 1;
        let ok = self.inner.hessian_values(x, s, l, v);
        if let Some((k, delta)) = self.hessian_error {
            v[k] += s * delta; // an error in the objective's Hessian
        }
        ok
    }
}

/// `min Σ (x_i − i)²  s.t.  Σ x_i = 1`, any size; x*_i = i + (1 − n(n−1)/2)/n.
struct Quadratic(usize);

impl Nlp for Quadratic {
    fn n_vars(&self) -> usize {
        self.0
    }
    fn n_cons(&self) -> usize {
        1
    }
    fn bounds(&self, x_l: &mut [f64], x_u: &mut [f64], g_l: &mut [f64], g_u: &mut [f64]) {
        x_l.fill(f64::NEG_INFINITY);
        x_u.fill(f64::INFINITY);
        g_l[0] = 1.0;
        g_u[0] = 1.0;
    }
    fn initial_point(&self, x: &mut [f64]) {
        x.fill(0.0);
    }
    fn objective(&mut self, x: &[f64]) -> Option<f64> {
        Some(
            x.iter()
                .enumerate()
                .map(|(i, v)| (v - i as f64).powi(2))
                .sum(),
        )
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> bool {
        for (i, (gi, xi)) in g.iter_mut().zip(x).enumerate() {
            *gi = 2.0 * (xi - i as f64);
        }
        true
    }
    fn constraints(&mut self, x: &[f64], c: &mut [f64]) -> bool {
        c[0] = x.iter().sum();
        true
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        (0..self.0).map(|j| (0, j)).collect()
    }
    fn jacobian_values(&mut self, _x: &[f64], v: &mut [f64]) -> bool {
        v.fill(1.0);
        true
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        (0..self.0).map(|j| (j, j)).collect()
    }
    fn hessian_values(&mut self, _x: &[f64], s: f64, _l: &[f64], v: &mut [f64]) -> bool {
        v.fill(2.0 * s);
        true
    }
}

fn quadratic_optimum(n: usize) -> Vec<f64> {
    let shift = (1.0 - (n * (n - 1) / 2) as f64) / n as f64;
    (0..n).map(|i| i as f64 + shift).collect()
}

/// `min sqrt(1 + (x − 2)²)` over x ∈ ℝ, undefined for x < 0, started at 4: the full Newton
/// step lands at −6, so Ipopt must cut back through the undefined region.
struct PseudoHuber {
    undefined_evals: usize,
}

impl Nlp for PseudoHuber {
    fn n_vars(&self) -> usize {
        1
    }
    fn n_cons(&self) -> usize {
        0
    }
    fn bounds(&self, x_l: &mut [f64], x_u: &mut [f64], _: &mut [f64], _: &mut [f64]) {
        x_l[0] = f64::NEG_INFINITY;
        x_u[0] = f64::INFINITY;
    }
    fn initial_point(&self, x: &mut [f64]) {
        x[0] = 4.0;
    }
    fn objective(&mut self, x: &[f64]) -> Option<f64> {
        if x[0] < 0.0 {
            self.undefined_evals += 1;
            return None;
        }
        Some((1.0 + (x[0] - 2.0).powi(2)).sqrt())
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> bool {
        g[0] = (x[0] - 2.0) / (1.0 + (x[0] - 2.0).powi(2)).sqrt();
        x[0] >= 0.0
    }
    fn constraints(&mut self, x: &[f64], _: &mut [f64]) -> bool {
        x[0] >= 0.0
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        Vec::new()
    }
    fn jacobian_values(&mut self, _: &[f64], _: &mut [f64]) -> bool {
        true
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        vec![(0, 0)]
    }
    fn hessian_values(&mut self, x: &[f64], s: f64, _: &[f64], v: &mut [f64]) -> bool {
        v[0] = s * (1.0 + (x[0] - 2.0).powi(2)).powf(-1.5);
        x[0] >= 0.0
    }
}

const X_STAR: [f64; 4] = [1.0, 4.743, 3.82115, 1.379408];
const F_STAR: f64 = 17.014017;
const X_WARM: [f64; 4] = [1.0, 4.749269, 3.817510, 1.367870];
const F_WARM: f64 = 16.90362;

#[test]
fn hs071_then_warm_resolve_on_the_same_handle() {
    let mut solver = IpoptSolver::new(&IpoptOptions::default()).unwrap();
    let mut nlp = Hs071::default();
    let sol = solver.solve(&mut nlp).unwrap();
    assert_eq!(sol.status, IpoptStatus::SolveSucceeded);
    assert_close("x", &sol.x, &X_STAR, 1e-6);
    assert!(close(sol.obj, F_STAR, 1e-6), "f = {}", sol.obj);
    assert_close("lambda", &sol.lambda, &[-5.522936e-01, 1.614685e-01], 1e-6);
    assert!(close(sol.z_l[0], 1.087872, 1e-6), "z_l = {:?}", sol.z_l);
    assert!(
        sol.z_l[1..]
            .iter()
            .chain(&sol.z_u)
            .all(|z| (0.0..1e-7).contains(z))
    );
    assert!(
        close(sol.g[0], 25.0, 1e-7) && close(sol.g[1], 40.0, 1e-9),
        "g = {:?}",
        sol.g
    );
    assert_eq!(sol.iterations, 8); // Ipopt 3.11.9's "Number of Iterations....: 8"
    assert!(!sol.reoptimized);

    // Shift the first constraint and warm-start from the previous primal-dual point.
    nlp.g_offset[0] = 0.2;
    nlp.multipliers = Some((sol.z_l.clone(), sol.z_u.clone(), sol.lambda.clone()));
    let warm = IpoptOptions {
        warm_start: true,
        ..Default::default()
    };
    solver.set_options(&warm).unwrap();
    let sol2 = solver.solve(&mut nlp).unwrap();
    assert_eq!(sol2.status, IpoptStatus::SolveSucceeded);
    assert!(sol2.reoptimized);
    assert_close("x (warm)", &sol2.x, &X_WARM, 1e-6);
    assert!(close(sol2.obj, F_WARM, 1e-6), "f = {}", sol2.obj);
    assert_close(
        "lambda (warm)",
        &sol2.lambda,
        &[-5.517016e-01, 1.592915e-01],
        1e-6,
    );
    assert!(close(sol2.z_l[0], 1.090362, 1e-6));
}

/// ipopt-sys's `hs071_test`, step by step through the safe API: the same options, a first
/// solve stopped by the intermediate callback once inf_pr < 1e-4, and a warm re-solve with
/// zero initial multipliers; every value is compared as ipopt-sys does.
#[test]
fn reproduces_ipopt_sys_reference_test() {
    let approx = |what: &str, got: f64, want: f64| {
        let ok =
            (got - want).abs() <= 1e-14 || (got - want).abs() <= 1e-6 * got.abs().max(want.abs());
        assert!(ok, "{what}: {got:e} vs {want:e}");
    };
    let options = IpoptOptions {
        tol: 1e-7,
        mu_strategy: MuStrategy::Adaptive,
        ..Default::default()
    };
    let mut solver = IpoptSolver::new(&options).unwrap();
    let mut nlp = Hs071::default();
    let mut stop = |info: &IterInfo| info.inf_pr >= 1e-4;
    let sol = solver.solve_with_callback(&mut nlp, &mut stop).unwrap();
    assert_eq!(sol.status, IpoptStatus::UserRequestedStop);
    for (i, want) in [1.0, 4.743, 3.82115, 1.379408].into_iter().enumerate() {
        approx("x", sol.x[i], want);
    }
    approx("mult_g[0]", sol.lambda[0], -5.522936e-01);
    approx("mult_g[1]", sol.lambda[1], 1.614685e-01);
    let z_l = [1.087872e+00, 4.635819e-09, 9.087447e-09, 8.555955e-09];
    let z_u = [4.470027e-09, 4.075231e-07, 1.189791e-08, 6.398749e-09];
    for i in 0..4 {
        approx("mult_x_L", sol.z_l[i], z_l[i]);
        approx("mult_x_U", sol.z_u[i], z_u[i]);
    }
    approx("obj", sol.obj, 1.701402e+01);

    nlp.g_offset[0] = 0.2;
    let warm = IpoptOptions {
        warm_start: true,
        raw: vec![
            ("bound_push".into(), RawOption::Num(1e-5)),
            ("bound_frac".into(), RawOption::Num(1e-5)),
        ],
        ..options
    };
    solver.set_options(&warm).unwrap();
    let sol = solver.solve(&mut nlp).unwrap();
    assert_eq!(sol.status, IpoptStatus::SolveSucceeded);
    assert!(sol.reoptimized);
    for (i, want) in X_WARM.into_iter().enumerate() {
        approx("x (warm)", sol.x[i], want);
    }
    approx("mult_g[0] (warm)", sol.lambda[0], -5.517016e-01);
    approx("mult_g[1] (warm)", sol.lambda[1], 1.592915e-01);
    let z_l = [1.090362e+00, 2.664877e-12, 3.556758e-12, 2.718148e-11];
    let z_u = [2.498100e-12, 4.013263e-11, 8.455630e-12, 2.755724e-12];
    for i in 0..4 {
        approx("mult_x_L (warm)", sol.z_l[i], z_l[i]);
        approx("mult_x_U (warm)", sol.z_u[i], z_u[i]);
    }
    approx("obj (warm)", sol.obj, 1.690362e+01);
}

#[test]
fn sizes_may_change_between_solves_on_one_solver() {
    let mut solver = IpoptSolver::new(&IpoptOptions::default()).unwrap();
    for (n, reoptimized) in [(3, false), (5, false), (5, true), (2, false)] {
        let sol = solver.solve(&mut Quadratic(n)).unwrap();
        assert_eq!(sol.status, IpoptStatus::SolveSucceeded, "n = {n}");
        assert_eq!(sol.reoptimized, reoptimized, "n = {n}");
        assert_close("x", &sol.x, &quadratic_optimum(n), 1e-8);
        assert_eq!((sol.z_l.len(), sol.lambda.len(), sol.g.len()), (n, 1, 1));
    }
}

#[test]
fn ipopt_derivative_checker_passes_hs071_and_flags_a_wrong_hessian() {
    let report = derivative_test_report(&mut Hs071::default(), &IpoptOptions::default()).unwrap();
    assert_eq!(report.errors, 0, "{}", report.text);
    assert!(report.flagged.is_empty());
    assert!(
        report
            .text
            .contains("Starting derivative checker for second derivatives.")
    );
    assert!(
        report
            .text
            .contains("No errors detected by derivative checker.")
    );

    let mut wrong = tweak(plain);
    wrong.hessian_error = Some((4, 0.3)); // H[2][1] of the objective
    let report = derivative_test_report(&mut wrong, &IpoptOptions::default()).unwrap();
    assert_eq!(report.errors, 2, "{}", report.text); // obj_hess[1,2] and [2,1]
    assert_eq!(report.flagged.len(), 2);
    assert!(
        report.flagged.iter().all(|l| l.contains("obj_hess")),
        "{:?}",
        report.flagged
    );
    assert!(
        report.flagged[0].contains("[    1,    2]"),
        "{:?}",
        report.flagged
    );
}

#[test]
fn our_fd_checker_agrees_with_hs071_and_flags_a_wrong_hessian() {
    let x = [1.3, 4.1, 3.7, 1.9];
    let lambda = [-0.55, 0.16];
    let report = check_derivatives(&mut Hs071::default(), &x, &lambda, 1e-6).unwrap();
    assert!(report.passes(1e-7), "{report:?}");

    let mut wrong = tweak(plain);
    wrong.hessian_error = Some((9, 1e-3)); // H[3][3]
    let report = check_derivatives(&mut wrong, &x, &lambda, 1e-6).unwrap();
    assert!(report.gradient.max_rel < 1e-7 && report.jacobian.max_rel < 1e-7);
    assert_eq!(report.hessian.worst, Some((3, 3)));
    assert!(close(report.hessian.max_abs, 1e-3, 1e-3), "{report:?}");
}

#[test]
fn status_codes_match_ipopt_sys() {
    use IpoptStatus::*;
    use ipopt_sys as sys;
    let pairs = [
        (
            sys::CNLP_ApplicationReturnStatus_CNLP_SOLVE_SUCCEEDED,
            SolveSucceeded,
        ),
        (
            sys::CNLP_ApplicationReturnStatus_CNLP_SOLVED_TO_ACCEPTABLE_LEVEL,
            SolvedToAcceptableLevel,
        ),
        (
            sys::CNLP_ApplicationReturnStatus_CNLP_INFEASIBLE_PROBLEM_DETECTED,
            InfeasibleProblemDetected,
        ),
        (
            sys::CNLP_ApplicationReturnStatus_CNLP_SEARCH_DIRECTION_BECOMES_TOO_SMALL,
            SearchDirectionBecomesTooSmall,
        ),
        (
            sys::CNLP_ApplicationReturnStatus_CNLP_DIVERGING_ITERATES,
            DivergingIterates,
        ),
        (
            sys::CNLP_ApplicationReturnStatus_CNLP_USER_REQUESTED_STOP,
            UserRequestedStop,
        ),
        (
            sys::CNLP_ApplicationReturnStatus_CNLP_FEASIBLE_POINT_FOUND,
            FeasiblePointFound,
        ),
        (
            sys::CNLP_ApplicationReturnStatus_CNLP_MAXIMUM_ITERATIONS_EXCEEDED,
            MaximumIterationsExceeded,
        ),
        (
            sys::CNLP_ApplicationReturnStatus_CNLP_RESTORATION_FAILED,
            RestorationFailed,
        ),
        (
            sys::CNLP_ApplicationReturnStatus_CNLP_ERROR_IN_STEP_COMPUTATION,
            ErrorInStepComputation,
        ),
        (
            sys::CNLP_ApplicationReturnStatus_CNLP_MAXIMUM_CPUTIME_EXCEEDED,
            MaximumCpuTimeExceeded,
        ),
        (
            sys::CNLP_ApplicationReturnStatus_CNLP_NOT_ENOUGH_DEGREES_OF_FREEDOM,
            NotEnoughDegreesOfFreedom,
        ),
        (
            sys::CNLP_ApplicationReturnStatus_CNLP_INVALID_PROBLEM_DEFINITION,
            InvalidProblemDefinition,
        ),
        (
            sys::CNLP_ApplicationReturnStatus_CNLP_INVALID_OPTION,
            InvalidOption,
        ),
        (
            sys::CNLP_ApplicationReturnStatus_CNLP_INVALID_NUMBER_DETECTED,
            InvalidNumberDetected,
        ),
        (
            sys::CNLP_ApplicationReturnStatus_CNLP_UNRECOVERABLE_EXCEPTION,
            UnrecoverableException,
        ),
        (
            sys::CNLP_ApplicationReturnStatus_CNLP_NONIPOPT_EXCEPTION_THROWN,
            NonIpoptExceptionThrown,
        ),
        (
            sys::CNLP_ApplicationReturnStatus_CNLP_INSUFFICIENT_MEMORY,
            InsufficientMemory,
        ),
        (
            sys::CNLP_ApplicationReturnStatus_CNLP_INTERNAL_ERROR,
            InternalError,
        ),
    ];
    assert_eq!(pairs.len(), IpoptStatus::all().count());
    for (raw, status) in pairs {
        assert_eq!(IpoptStatus::from_raw(raw), status);
        assert_eq!(status.to_raw(), raw);
    }
    assert_eq!(IpoptStatus::from_raw(42), Unknown(42));
    assert!(SolveSucceeded.is_success() && !SolvedToAcceptableLevel.is_success());
    assert!(SolvedToAcceptableLevel.is_acceptable() && InfeasibleProblemDetected.is_infeasible());
    assert!(RestorationFailed.is_failure() && Unknown(42).is_failure());
}

#[test]
fn panicking_callback_is_an_error_and_the_process_survives() {
    let calls = Cell::new(0);
    let mut nlp = tweak(|h: &mut Hs071, x: &[f64]| {
        calls.set(calls.get() + 1);
        if calls.get() == 3 {
            panic!("objective exploded on call 3");
        }
        h.objective(x)
    });
    let mut solver = IpoptSolver::new(&IpoptOptions::default()).unwrap();
    let err = solver.solve(&mut nlp).unwrap_err().to_string();
    assert!(
        err.contains("callback panicked: objective exploded on call 3"),
        "{err}"
    );
    assert_eq!(
        calls.get(),
        3,
        "no callback may run the Rust code after a panic"
    );

    // The same solver (on a fresh handle) and a new one both still work.
    let sol = solver.solve(&mut Hs071::default()).unwrap();
    assert_eq!(sol.status, IpoptStatus::SolveSucceeded);
    assert!(!sol.reoptimized);
    let mut fresh = IpoptSolver::new(&IpoptOptions::default()).unwrap();
    assert_close(
        "x",
        &fresh.solve(&mut Hs071::default()).unwrap().x,
        &X_STAR,
        1e-6,
    );
}

#[test]
fn panicking_iteration_callback_is_an_error() {
    let mut solver = IpoptSolver::new(&IpoptOptions::default()).unwrap();
    let mut cb = |info: &IterInfo| -> bool {
        assert!(
            info.iter < 2,
            "progress callback failed at iteration {}",
            info.iter
        );
        true
    };
    let err = solver
        .solve_with_callback(&mut Hs071::default(), &mut cb)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("progress callback failed at iteration 2"),
        "{err}"
    );
}

#[test]
fn invalid_points_make_ipopt_backtrack() {
    let mut nlp = PseudoHuber { undefined_evals: 0 };
    let mut solver = IpoptSolver::new(&IpoptOptions::default()).unwrap();
    let sol = solver.solve(&mut nlp).unwrap();
    assert_eq!(sol.status, IpoptStatus::SolveSucceeded);
    assert!((sol.x[0] - 2.0).abs() < 1e-6, "x = {:?}", sol.x);
    assert!(
        nlp.undefined_evals > 0 && sol.eval_failures >= nlp.undefined_evals,
        "{sol:?}"
    );
}

#[test]
fn hs071_with_an_undefined_region_still_converges() {
    // Ipopt's first full step from (1, 5, 5, 1) lands at x[1] ≈ 4.388; declaring x[1] < 4.4
    // invalid forces a cut-back there, while the start and x* (x[1] = 4.743) stay valid.
    let mut nlp = tweak(
        |h: &mut Hs071, x: &[f64]| {
            if x[1] < 4.4 { None } else { h.objective(x) }
        },
    );
    let mut solver = IpoptSolver::new(&IpoptOptions::default()).unwrap();
    let sol = solver.solve(&mut nlp).unwrap();
    assert_eq!(sol.status, IpoptStatus::SolveSucceeded);
    assert!(sol.eval_failures >= 1, "{sol:?}");
    assert_close("x", &sol.x, &X_STAR, 1e-6);
}

#[test]
fn warm_start_pushes_fall_back_to_bound_push() {
    // Ipopt 3.11 documents warm_start_bound_push = warm_start_bound_frac = 1e-3, but when
    // they are not set it uses bound_push and bound_frac (0.01): the first iterate of a warm
    // start with the options unset equals the one with 0.01 set, not the one with 1e-3.
    let first_iterate = |push: Option<f64>, mult: Option<f64>| {
        let options = IpoptOptions {
            warm_start: true,
            warm_start_bound_push: push,
            warm_start_bound_frac: push,
            warm_start_mult_bound_push: mult,
            ..Default::default()
        };
        let mut first = None;
        let mut cb = |info: &IterInfo| {
            first.get_or_insert(*info);
            true
        };
        let mut solver = IpoptSolver::new(&options).unwrap();
        let sol = solver
            .solve_with_callback(&mut Hs071::default(), &mut cb)
            .unwrap();
        assert!(sol.status.is_success());
        first.unwrap()
    };
    let unset = first_iterate(None, None);
    assert_eq!(unset, first_iterate(Some(1e-2), None));
    assert_ne!(unset.obj, first_iterate(Some(1e-3), None).obj);
    assert_eq!(unset, first_iterate(None, Some(1e-3)));
}

#[test]
fn iteration_callback_sees_progress_and_can_stop() {
    let mut seen = Vec::new();
    let mut cb = |info: &IterInfo| {
        seen.push(*info);
        info.iter < 3
    };
    let mut solver = IpoptSolver::new(&IpoptOptions::default()).unwrap();
    let sol = solver
        .solve_with_callback(&mut Hs071::default(), &mut cb)
        .unwrap();
    assert_eq!(sol.status, IpoptStatus::UserRequestedStop);
    assert!(sol.status.is_user_stop() && !sol.status.is_failure());
    assert_eq!(sol.iterations, 3);
    let iters: Vec<usize> = seen.iter().map(|i| i.iter).collect();
    assert_eq!(iters, [0, 1, 2, 3]);
    assert!(close(seen[0].obj, 16.109693, 1e-6), "{:?}", seen[0]);
    assert!(
        seen.iter()
            .all(|i| i.mu > 0.0 && i.inf_pr >= 0.0 && !i.restoration)
    );
    assert!(
        sol.x.iter().all(|v| v.is_finite()),
        "a stopped solve still returns its iterate"
    );
}

#[test]
fn rejected_options_are_errors_naming_the_option() {
    let bad_name = IpoptOptions {
        raw: vec![("no_such_option".into(), RawOption::Int(1))],
        ..Default::default()
    };
    let err = IpoptSolver::new(&bad_name).err().unwrap().to_string();
    assert!(err.contains("`no_such_option`"), "{err}");

    let bad_value = IpoptOptions {
        raw: vec![("mu_strategy".into(), RawOption::Str("sideways".into()))],
        ..Default::default()
    };
    let err = IpoptSolver::new(&bad_value).err().unwrap().to_string();
    assert!(
        err.contains("`mu_strategy`") && err.contains("sideways"),
        "{err}"
    );

    let mut solver = IpoptSolver::new(&IpoptOptions::default()).unwrap();
    let err = solver.set_options(&bad_name).unwrap_err().to_string();
    assert!(err.contains("`no_such_option`"), "{err}");
    assert_eq!(solver.options(), &IpoptOptions::default());
    assert!(
        solver
            .solve(&mut Hs071::default())
            .unwrap()
            .status
            .is_success()
    );
}

#[test]
fn invalid_problem_data_is_rejected_before_ipopt() {
    struct UpperHessian(Hs071);
    impl Nlp for UpperHessian {
        fn n_vars(&self) -> usize {
            4
        }
        fn n_cons(&self) -> usize {
            2
        }
        fn bounds(&self, a: &mut [f64], b: &mut [f64], c: &mut [f64], d: &mut [f64]) {
            self.0.bounds(a, b, c, d);
            a[2] = 6.0; // above x_u[2] = 5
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
            self.0
                .hessian_structure()
                .into_iter()
                .map(|(r, c)| (c, r))
                .collect()
        }
        fn hessian_values(&mut self, x: &[f64], s: f64, l: &[f64], v: &mut [f64]) -> bool {
            self.0.hessian_values(x, s, l, v)
        }
    }
    let mut solver = IpoptSolver::new(&IpoptOptions::default()).unwrap();
    let err = solver
        .solve(&mut UpperHessian(Hs071::default()))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("hessian_structure") && err.contains("lower triangle"),
        "{err}"
    );
}

#[test]
fn limited_memory_never_asks_for_the_hessian() {
    let options = IpoptOptions {
        hessian_approximation: HessianApproximation::LimitedMemory,
        ..Default::default()
    };
    let mut nlp = tweak(plain);
    let sol = IpoptSolver::new(&options).unwrap().solve(&mut nlp).unwrap();
    assert!(sol.status.is_acceptable(), "{}", sol.status);
    assert_close("x", &sol.x, &X_STAR, 1e-5);
    assert_eq!(nlp.hessian_calls, 0);
}

#[test]
fn ipopt_output_is_captured_only_on_request() {
    let mut quiet = IpoptSolver::new(&IpoptOptions::default()).unwrap();
    quiet.solve(&mut Hs071::default()).unwrap();
    assert!(quiet.last_output().is_empty());

    let verbose = IpoptOptions {
        print_level: 5,
        ..Default::default()
    };
    let mut solver = IpoptSolver::new(&verbose).unwrap();
    solver.solve(&mut Hs071::default()).unwrap();
    let first = solver.last_output().to_string();
    assert!(first.contains("This is Ipopt version 3.11"), "{first}");
    assert!(first.contains("EXIT: Optimal Solution Found."), "{first}");
    assert!(
        !first.contains("Ipopt is released as open source"),
        "banner shown: {first}"
    );
    // Each solve reports only its own output.
    solver.solve(&mut Hs071::default()).unwrap();
    assert_eq!(solver.last_output().matches("EXIT:").count(), 1);
}

#[test]
fn a_cpu_time_limit_stops_the_solve() {
    let options = IpoptOptions {
        max_cpu_time: Some(1e-9),
        ..Default::default()
    };
    // Ipopt reads the process's CPU time, whose clock may tick coarsely: HS071 alone can
    // finish inside one tick, so each objective evaluation here burns 5 ms of CPU first.
    let mut nlp = tweak(|h: &mut Hs071, x: &[f64]| {
        let t0 = std::time::Instant::now();
        let mut spin = 0u64;
        while t0.elapsed() < std::time::Duration::from_millis(5) {
            spin = std::hint::black_box(spin.wrapping_add(1));
        }
        h.objective(x)
    });
    let sol = IpoptSolver::new(&options).unwrap().solve(&mut nlp).unwrap();
    assert_eq!(sol.status, IpoptStatus::MaximumCpuTimeExceeded);
    assert!(sol.status.is_limit());
}

#[test]
fn solves_from_two_threads_are_serialised() {
    let threads: Vec<_> = (0..2)
        .map(|t| {
            std::thread::spawn(move || {
                let mut solver = IpoptSolver::new(&IpoptOptions::default()).unwrap();
                for k in 0..15 {
                    let n = 2 + (k + t) % 4;
                    let sol = solver.solve(&mut Quadratic(n)).unwrap();
                    assert_eq!(sol.status, IpoptStatus::SolveSucceeded);
                    assert_close("x", &sol.x, &quadratic_optimum(n), 1e-8);
                    let sol = IpoptSolver::new(&IpoptOptions::default())
                        .unwrap()
                        .solve(&mut Hs071::default())
                        .unwrap();
                    assert_close("x", &sol.x, &X_STAR, 1e-6);
                }
            })
        })
        .collect();
    for t in threads {
        t.join().unwrap();
    }
}

#[test]
fn nested_ipopt_calls_from_callbacks_are_errors() {
    let mut nested = None;
    let mut cb = |_: &IterInfo| {
        if nested.is_none() {
            nested = Some(
                IpoptSolver::new(&IpoptOptions::default())
                    .err()
                    .map(|e| e.to_string()),
            );
        }
        true
    };
    let mut solver = IpoptSolver::new(&IpoptOptions::default()).unwrap();
    let sol = solver
        .solve_with_callback(&mut Hs071::default(), &mut cb)
        .unwrap();
    assert!(sol.status.is_success());
    let err = nested.flatten().expect("nested IpoptSolver::new must fail");
    assert!(err.contains("not re-entrant"), "{err}");
}

#[test]
fn ipopt_version_is_known() {
    let v = ipopt_version();
    assert!(v.starts_with("3."), "{v}");
}

const CHILD_ENV: &str = "SOFTREACH_OPTION_FILE_DIR";

/// A stray `ipopt.opt` in the working directory must be ignored. `chdir` is process-wide, so
/// the check runs in a child process: this test binary, filtered to the ignored test below.
#[test]
fn stray_ipopt_opt_in_working_directory_is_ignored() {
    let dir = std::env::temp_dir().join(format!("softreach-optfile-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("ipopt.opt"), "no_such_option_in_ipopt_opt 1\n").unwrap();
    std::fs::write(dir.join("override.opt"), "max_iter 1\n").unwrap();
    let out = Command::new(std::env::current_exe().unwrap())
        .args([
            "--ignored",
            "--exact",
            "ipopt_bridge::option_file_child",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(CHILD_ENV, &dir)
        .output()
        .unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    let text = format!(
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "child failed:\n{text}");
    // (Ipopt's own message about the bad file may interleave with the test harness' lines.)
    assert!(
        text.contains("test result: ok. 1 passed"),
        "child did not run:\n{text}"
    );
}

#[test]
#[ignore = "run by stray_ipopt_opt_in_working_directory_is_ignored in a child process"]
fn option_file_child() {
    let Ok(dir) = std::env::var(CHILD_ENV) else {
        return;
    };
    std::env::set_current_dir(dir).unwrap();
    // Our default: option_file_name "" → the file is not read.
    let sol = IpoptSolver::new(&IpoptOptions::default())
        .unwrap()
        .solve(&mut Hs071::default())
        .unwrap();
    assert_eq!(sol.status, IpoptStatus::SolveSucceeded);
    // Control: pointing option_file_name at the file makes Ipopt read it and reject it.
    let read_it = IpoptOptions {
        raw: vec![(
            "option_file_name".into(),
            RawOption::Str("ipopt.opt".into()),
        )],
        ..Default::default()
    };
    let mut solver = IpoptSolver::new(&read_it).unwrap();
    let sol = solver.solve(&mut Hs071::default()).unwrap();
    assert_eq!(sol.status, IpoptStatus::InvalidOption);
    assert!(
        sol.x.iter().all(|v| v.is_nan()) && sol.obj.is_nan(),
        "{sol:?}"
    );
    assert_eq!(sol.iterations, 0);
    // The solver recovers on a fresh handle (same options, so the file is read again).
    let sol = solver.solve(&mut Hs071::default()).unwrap();
    assert_eq!(sol.status, IpoptStatus::InvalidOption);
    assert!(!sol.reoptimized);
    // A file that is read overrides options set through the API (max_iter 3000 here).
    let read_override = IpoptOptions {
        raw: vec![(
            "option_file_name".into(),
            RawOption::Str("override.opt".into()),
        )],
        ..Default::default()
    };
    let sol = IpoptSolver::new(&read_override)
        .unwrap()
        .solve(&mut Hs071::default())
        .unwrap();
    assert_eq!(sol.status, IpoptStatus::MaximumIterationsExceeded);
    assert_eq!(sol.iterations, 1);
    assert!(sol.x.iter().all(|v| v.is_finite()));
}

#[test]
fn derivative_test_option_runs_inside_a_normal_solve() {
    let options = IpoptOptions {
        derivative_test: DerivativeTest::FirstOrder,
        print_level: 4,
        ..Default::default()
    };
    let mut solver = IpoptSolver::new(&options).unwrap();
    let sol = solver.solve(&mut Hs071::default()).unwrap();
    assert!(sol.status.is_success());
    assert!(
        solver
            .last_output()
            .contains("No errors detected by derivative checker.")
    );
    // The test is repeated on every re-optimization, too.
    let sol = solver.solve(&mut Hs071::default()).unwrap();
    assert!(sol.reoptimized);
    assert!(
        solver
            .last_output()
            .contains("Starting derivative checker for first derivatives.")
    );
}
