//! Ipopt adapter over ipopt-sys 0.6's CNLP interface.
//!
//! - [`IpoptSolver`] owns one CNLP handle (an `IpoptApplication`); [`IpoptSolver::solve`]
//!   runs a [`Nlp`] and copies the results into a [`Solution`]. A second solve on the same
//!   solver is Ipopt's warm `ReOptimizeTNLP` when the sizes and sparsity patterns are
//!   unchanged; otherwise (or after a solve that failed before Ipopt's first iteration) the
//!   handle is transparently recreated with the same options, because `ReOptimizeTNLP` reuses
//!   the previous problem's structure.
//! - Options are typed ([`IpoptOptions`]); `option_file_name` is always set to `""` so that a
//!   stray `ipopt.opt` in the working directory is never read, and `sb yes` hides the banner.
//! - Ipopt's console output is always off (`print_level 0`). With
//!   [`IpoptOptions::print_level`] > 0 the adapter attaches a file journal at that level (a
//!   temporary file, via `cnlp_open_output_file`), reads what each solve appended and logs
//!   it line by line at `debug` level under the target `softreach::ipopt`; the text is also
//!   available from [`IpoptSolver::last_output`]. (Before the first solve Ipopt's console
//!   journal is still at its built-in level, so a rejected option name is additionally
//!   printed by Ipopt itself to stdout.)
//! - Evaluation callbacks that return false/`None` are evaluation errors for Ipopt: during
//!   the line search it cuts the step back; at the starting point the solve fails.
//!
//! # Threads
//! Debian's Ipopt 3.11 with sequential MUMPS is not re-entrant. Every call into Ipopt
//! (creating, solving, freeing) takes one process-wide lock, so two solves never overlap in a
//! process: parallel ray solves must use separate processes. Calling into Ipopt from inside
//! a callback is an error (it would deadlock). [`IpoptSolver`] is neither `Send` nor `Sync`.

mod callbacks;
pub mod kkt;
pub mod status;

use std::cell::Cell;
use std::fmt;
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

use callbacks::{Handle, ProblemData, SolveState};
pub use status::IpoptStatus;

use crate::nlp::{Nlp, validate_structure};
use crate::{Error, Result};

/// What we pass to Ipopt for an infinite bound; anything beyond ±1e19 (Ipopt's
/// `nlp_lower_bound_inf` / `nlp_upper_bound_inf`, set explicitly) is treated as absent.
const INFINITE_BOUND: f64 = 2e19;

// ---------------------------------------------------------------------------------------------
// Options

/// A value for an arbitrary Ipopt option ([`IpoptOptions::raw`]).
#[derive(Debug, Clone, PartialEq)]
pub enum RawOption {
    /// A string option (`cnlp_add_str_option`).
    Str(String),
    /// An integer option (`cnlp_add_int_option`).
    Int(i32),
    /// A numeric option (`cnlp_add_num_option`).
    Num(f64),
}

impl fmt::Display for RawOption {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RawOption::Str(s) => write!(f, "{s:?}"),
            RawOption::Int(i) => write!(f, "{i}"),
            RawOption::Num(v) => write!(f, "{v:e}"),
        }
    }
}

/// Ipopt's barrier-parameter update (`mu_strategy`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MuStrategy {
    /// Fiacco–McCormick monotone decrease (Ipopt's default).
    #[default]
    Monotone,
    /// Adaptive update (often fewer iterations).
    Adaptive,
}

/// Source of the Hessian of the Lagrangian (`hessian_approximation`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum HessianApproximation {
    /// [`Nlp::hessian_values`] (Ipopt's default).
    #[default]
    Exact,
    /// L-BFGS; `hessian_values` is never called.
    LimitedMemory,
}

/// Automatic problem scaling (`nlp_scaling_method`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum NlpScaling {
    /// No scaling.
    None,
    /// Scale so that the largest gradient entry at the start is ≤ `nlp_scaling_max_gradient`
    /// (100) (Ipopt's default).
    #[default]
    GradientBased,
    /// Equilibration of the Jacobian; needs HSL's MC19, which Debian's Ipopt lacks.
    EquilibrationBased,
}

/// Ipopt's own finite-difference derivative test at the starting point (`derivative_test`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DerivativeTest {
    /// No test (default).
    #[default]
    None,
    /// Gradient and Jacobian.
    FirstOrder,
    /// Gradient, Jacobian and the Hessians of objective and constraints.
    SecondOrder,
}

/// Typed Ipopt options. The defaults are Ipopt 3.11's unless stated; [`to_ipopt`](Self::to_ipopt)
/// lists exactly what is sent.
#[derive(Debug, Clone, PartialEq)]
pub struct IpoptOptions {
    /// Desired relative convergence tolerance `tol`. Default 1e-8.
    pub tol: f64,
    /// "Acceptable" tolerance `acceptable_tol`. Default 1e-6.
    pub acceptable_tol: f64,
    /// Consecutive acceptable iterates before stopping with `SolvedToAcceptableLevel`
    /// (`acceptable_iter`). Default 15.
    pub acceptable_iter: i32,
    /// Iteration limit `max_iter`. Default 3000.
    pub max_iter: i32,
    /// Process CPU-time limit in s (`max_cpu_time`; 3.11 has no wall-clock limit). Default
    /// `None` (Ipopt's 1e6 s).
    pub max_cpu_time: Option<f64>,
    /// Barrier update `mu_strategy`. Default monotone.
    pub mu_strategy: MuStrategy,
    /// Initial barrier parameter `mu_init`. Default `None` (Ipopt's 0.1).
    pub mu_init: Option<f64>,
    /// Warm start from the [`Nlp`]'s initial point and multipliers (`warm_start_init_point
    /// yes`; multipliers are zero when [`Nlp::initial_multipliers`] returns false). Default
    /// false.
    pub warm_start: bool,
    /// `warm_start_bound_push`: how far a warm-start x is pushed inside its bounds
    /// (absolute). Default `None`: not sent, and Ipopt 3.11 then uses `bound_push` (0.01),
    /// not the 1e-3 its documentation lists (measured: see `vendor-notes.md`).
    pub warm_start_bound_push: Option<f64>,
    /// `warm_start_bound_frac`: the same relative to the bound interval. Default `None`
    /// (falls back to `bound_frac`, 0.01, like the push).
    pub warm_start_bound_frac: Option<f64>,
    /// `warm_start_mult_bound_push`: minimum of the warm-start bound multipliers. Default
    /// `None` (Ipopt's 1e-3).
    pub warm_start_mult_bound_push: Option<f64>,
    /// `hessian_approximation`. Default exact.
    pub hessian_approximation: HessianApproximation,
    /// `nlp_scaling_method`. Default gradient-based.
    pub nlp_scaling_method: NlpScaling,
    /// Verbosity (0–12) of Ipopt's output, which goes to the `log` crate at debug level (never
    /// to stdout; see the module docs). 5 is Ipopt's usual iteration table. Default 0 (none).
    pub print_level: i32,
    /// Ipopt's derivative test at the starting point. Default none.
    pub derivative_test: DerivativeTest,
    /// Relative error above which the derivative test flags an entry
    /// (`derivative_test_tol`). Default 1e-4.
    pub derivative_test_tol: f64,
    /// Print every checked entry, not only flagged ones (`derivative_test_print_all`).
    /// Default false.
    pub derivative_test_print_all: bool,
    /// Relative perturbation of the derivative test (`derivative_test_perturbation`).
    /// Default 1e-8.
    pub derivative_test_perturbation: f64,
    /// `linear_solver`. Default `"mumps"` (the only one in Debian's build).
    pub linear_solver: String,
    /// Any other options, applied last (so they override the typed fields).
    pub raw: Vec<(String, RawOption)>,
}

impl Default for IpoptOptions {
    fn default() -> Self {
        IpoptOptions {
            tol: 1e-8,
            acceptable_tol: 1e-6,
            acceptable_iter: 15,
            max_iter: 3000,
            max_cpu_time: None,
            mu_strategy: MuStrategy::Monotone,
            mu_init: None,
            warm_start: false,
            warm_start_bound_push: None,
            warm_start_bound_frac: None,
            warm_start_mult_bound_push: None,
            hessian_approximation: HessianApproximation::Exact,
            nlp_scaling_method: NlpScaling::GradientBased,
            print_level: 0,
            derivative_test: DerivativeTest::None,
            derivative_test_tol: 1e-4,
            derivative_test_print_all: false,
            derivative_test_perturbation: 1e-8,
            linear_solver: "mumps".to_string(),
            raw: Vec::new(),
        }
    }
}

fn yes_no(b: bool) -> RawOption {
    RawOption::Str(if b { "yes" } else { "no" }.to_string())
}

impl IpoptOptions {
    /// Checks ranges that Ipopt would otherwise reject with a less helpful message.
    pub fn validate(&self) -> Result<()> {
        let bad =
            |field: &str, msg: &str| Err(Error::Optimizer(format!("IpoptOptions.{field}: {msg}")));
        let positive = [
            ("tol", Some(self.tol)),
            ("acceptable_tol", Some(self.acceptable_tol)),
            ("derivative_test_tol", Some(self.derivative_test_tol)),
            (
                "derivative_test_perturbation",
                Some(self.derivative_test_perturbation),
            ),
            ("warm_start_bound_push", self.warm_start_bound_push),
            (
                "warm_start_mult_bound_push",
                self.warm_start_mult_bound_push,
            ),
            ("mu_init", self.mu_init),
            ("max_cpu_time", self.max_cpu_time),
        ];
        for (field, v) in positive {
            if let Some(v) = v
                && !(v > 0.0 && v.is_finite())
            {
                return bad(field, &format!("must be positive and finite, got {v}"));
            }
        }
        if let Some(f) = self.warm_start_bound_frac
            && !(f > 0.0 && f <= 0.5)
        {
            return bad(
                "warm_start_bound_frac",
                &format!("must be in (0, 0.5], got {f}"),
            );
        }
        if self.max_iter < 0 || self.acceptable_iter < 0 {
            return bad("max_iter", "max_iter and acceptable_iter must be >= 0");
        }
        if !(0..=12).contains(&self.print_level) {
            return bad(
                "print_level",
                &format!("must be in 0..=12, got {}", self.print_level),
            );
        }
        if self.linear_solver.is_empty() {
            return bad("linear_solver", "must not be empty (use \"mumps\")");
        }
        Ok(())
    }

    /// The `(name, value)` pairs sent to Ipopt, in order.
    pub fn to_ipopt(&self) -> Vec<(String, RawOption)> {
        use RawOption::{Int, Num, Str};
        let s = |v: &str| Str(v.to_string());
        let mut o: Vec<(&str, RawOption)> = vec![
            ("sb", s("yes")),
            ("option_file_name", s("")),
            ("print_level", Int(0)),
            ("tol", Num(self.tol)),
            ("acceptable_tol", Num(self.acceptable_tol)),
            ("acceptable_iter", Int(self.acceptable_iter)),
            ("max_iter", Int(self.max_iter)),
        ];
        if let Some(t) = self.max_cpu_time {
            o.push(("max_cpu_time", Num(t)));
        }
        o.push((
            "mu_strategy",
            s(match self.mu_strategy {
                MuStrategy::Monotone => "monotone",
                MuStrategy::Adaptive => "adaptive",
            }),
        ));
        if let Some(mu) = self.mu_init {
            o.push(("mu_init", Num(mu)));
        }
        o.push(("warm_start_init_point", yes_no(self.warm_start)));
        let warm = [
            ("warm_start_bound_push", self.warm_start_bound_push),
            ("warm_start_bound_frac", self.warm_start_bound_frac),
            (
                "warm_start_mult_bound_push",
                self.warm_start_mult_bound_push,
            ),
        ];
        o.extend(warm.into_iter().filter_map(|(k, v)| Some((k, Num(v?)))));
        o.extend([
            (
                "hessian_approximation",
                s(match self.hessian_approximation {
                    HessianApproximation::Exact => "exact",
                    HessianApproximation::LimitedMemory => "limited-memory",
                }),
            ),
            (
                "nlp_scaling_method",
                s(match self.nlp_scaling_method {
                    NlpScaling::None => "none",
                    NlpScaling::GradientBased => "gradient-based",
                    NlpScaling::EquilibrationBased => "equilibration-based",
                }),
            ),
            (
                "derivative_test",
                s(match self.derivative_test {
                    DerivativeTest::None => "none",
                    DerivativeTest::FirstOrder => "first-order",
                    DerivativeTest::SecondOrder => "second-order",
                }),
            ),
            ("derivative_test_tol", Num(self.derivative_test_tol)),
            (
                "derivative_test_print_all",
                yes_no(self.derivative_test_print_all),
            ),
            (
                "derivative_test_perturbation",
                Num(self.derivative_test_perturbation),
            ),
            ("linear_solver", s(&self.linear_solver)),
            ("nlp_lower_bound_inf", Num(-1e19)),
            ("nlp_upper_bound_inf", Num(1e19)),
        ]);
        let mut out: Vec<(String, RawOption)> =
            o.into_iter().map(|(k, v)| (k.to_string(), v)).collect();
        out.extend(self.raw.iter().cloned());
        out
    }
}

// ---------------------------------------------------------------------------------------------
// Process-wide lock

static IPOPT_LOCK: Mutex<()> = Mutex::new(());

thread_local! {
    static HOLDS_LOCK: Cell<bool> = const { Cell::new(false) };
}

/// Held while this thread is inside Ipopt.
struct IpoptGuard {
    _guard: MutexGuard<'static, ()>,
}

impl Drop for IpoptGuard {
    fn drop(&mut self) {
        HOLDS_LOCK.with(|h| h.set(false));
    }
}

fn acquire(what: &str) -> Result<IpoptGuard> {
    if HOLDS_LOCK.with(Cell::get) {
        return Err(Error::Optimizer(format!(
            "{what} called from inside an Ipopt callback; Ipopt is not re-entrant"
        )));
    }
    // A panic while holding the lock is caught inside the callbacks, so poisoning only means
    // a panic elsewhere; Ipopt's state is unaffected.
    let guard = IPOPT_LOCK.lock().unwrap_or_else(|e| e.into_inner());
    HOLDS_LOCK.with(|h| h.set(true));
    Ok(IpoptGuard { _guard: guard })
}

/// For `Drop`: lock unless this thread already holds the lock (dropping inside a callback).
fn acquire_for_drop() -> Option<IpoptGuard> {
    acquire("drop").ok()
}

// ---------------------------------------------------------------------------------------------
// Solver

/// Progress reported once per Ipopt iteration (Ipopt's `intermediate_callback` arguments).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IterInfo {
    /// Iteration number (0 = starting point).
    pub iter: usize,
    /// True during the feasibility restoration phase.
    pub restoration: bool,
    /// Objective (unscaled).
    pub obj: f64,
    /// Primal infeasibility (max-norm of the constraint violation).
    pub inf_pr: f64,
    /// Dual infeasibility (scaled).
    pub inf_du: f64,
    /// Barrier parameter μ.
    pub mu: f64,
    /// Max-norm of the primal step.
    pub d_norm: f64,
    /// Hessian regularization δ_w.
    pub regularization_size: f64,
    /// Dual step size.
    pub alpha_du: f64,
    /// Primal step size.
    pub alpha_pr: f64,
    /// Line-search trials in this iteration.
    pub ls_trials: usize,
}

/// Result of one solve. Arrays are copied out of Ipopt's buffers; they are NaN (and `obj`,
/// `g` too) when Ipopt stopped before producing a final iterate (e.g. `InvalidOption`).
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// How the solve ended.
    pub status: IpoptStatus,
    /// Final iterate, (n,).
    pub x: Vec<f64>,
    /// Lower-bound multipliers, (n,), ≥ 0.
    pub z_l: Vec<f64>,
    /// Upper-bound multipliers, (n,), ≥ 0.
    pub z_u: Vec<f64>,
    /// Constraint multipliers λ, (m,), in Ipopt's sign convention (∇f + Jᵀλ − z_l + z_u = 0).
    pub lambda: Vec<f64>,
    /// Constraint values g(x), (m,).
    pub g: Vec<f64>,
    /// Objective f(x).
    pub obj: f64,
    /// Ipopt iterations (the last iteration number seen by the intermediate callback).
    pub iterations: usize,
    /// Evaluations that reported an invalid point (each made Ipopt cut its step back).
    pub eval_failures: usize,
    /// True when this solve re-used the handle (`ReOptimizeTNLP`), false for a fresh one.
    pub reoptimized: bool,
    /// Wall-clock time of the solve.
    pub wall_time: Duration,
}

/// A temporary file journal of Ipopt's output.
struct OutputLog {
    path: PathBuf,
    level: i32,
    offset: u64,
}

impl Drop for OutputLog {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

static OUTPUT_FILES: AtomicUsize = AtomicUsize::new(0);

/// One Ipopt application (CNLP handle) with its options; see the module docs.
///
/// Neither `Send` nor `Sync`: a solver stays on the thread that created it.
///
/// ```compile_fail
/// fn sync<T: Sync>() {}
/// sync::<softreach::nlp::ipopt::IpoptSolver>();
/// ```
/// ```compile_fail
/// fn send<T: Send>() {}
/// send::<softreach::nlp::ipopt::IpoptSolver>();
/// ```
pub struct IpoptSolver {
    // Field order matters: the handle (which writes to the journal) is dropped first.
    handle: Handle,
    output: Option<OutputLog>,
    options: IpoptOptions,
    /// The problem solved last, when the handle may re-optimize a problem of that structure.
    previous: Option<ProblemData>,
    last_output: String,
}

impl IpoptSolver {
    /// Creates a solver; errors if the options are invalid or Ipopt rejects one (naming it).
    pub fn new(options: &IpoptOptions) -> Result<Self> {
        options.validate()?;
        let _lock = acquire("IpoptSolver::new")?;
        let (handle, output) = Self::fresh_handle(options)?;
        Ok(IpoptSolver {
            handle,
            output,
            options: options.clone(),
            previous: None,
            last_output: String::new(),
        })
    }

    fn fresh_handle(options: &IpoptOptions) -> Result<(Handle, Option<OutputLog>)> {
        let mut handle = Handle::new()?;
        apply_options(&mut handle, options)?;
        let output = if options.print_level > 0 {
            let k = OUTPUT_FILES.fetch_add(1, Ordering::Relaxed);
            let path = std::env::temp_dir()
                .join(format!("softreach-ipopt-{}-{k}.log", std::process::id()));
            if !handle.open_output_file(&path, options.print_level)? {
                return Err(Error::Optimizer(format!(
                    "Ipopt could not open its output file {}",
                    path.display()
                )));
            }
            Some(OutputLog {
                path,
                level: options.print_level,
                offset: 0,
            })
        } else {
            None
        };
        Ok((handle, output))
    }

    /// The options in force.
    pub fn options(&self) -> &IpoptOptions {
        &self.options
    }

    /// Replaces the options for later solves (e.g. `warm_start` after a cold first solve);
    /// the next solve still re-optimizes warm when the structure is unchanged (unless
    /// `print_level` changed: a journal's level is fixed, so that needs a new handle). If Ipopt
    /// rejects an option the error names it and the solver keeps its previous options (on a
    /// fresh handle).
    pub fn set_options(&mut self, options: &IpoptOptions) -> Result<()> {
        options.validate()?;
        let _lock = acquire("IpoptSolver::set_options")?;
        let previous = self.previous.take();
        if let Err(e) = apply_options(&mut self.handle, options) {
            self.rebuild()?;
            return Err(e);
        }
        if options.print_level != self.output.as_ref().map_or(0, |o| o.level) {
            // A journal's level is fixed; start a new handle with a new journal next time.
            self.options = options.clone();
            self.rebuild()?;
            return Ok(());
        }
        self.options = options.clone();
        self.previous = previous;
        Ok(())
    }

    fn rebuild(&mut self) -> Result<()> {
        let (handle, output) = Self::fresh_handle(&self.options)?;
        self.handle = handle;
        self.output = output;
        self.previous = None;
        Ok(())
    }

    /// Ipopt's output of the last solve (empty unless `print_level > 0`).
    pub fn last_output(&self) -> &str {
        &self.last_output
    }

    /// Solves `nlp`. Ipopt's verdict is in [`Solution::status`]; `Err` means the adapter
    /// could not run or trust the solve: invalid problem data, a panicking callback
    /// (`"callback panicked: <message>"`), a size mismatch from C, or a nested call.
    pub fn solve(&mut self, nlp: &mut dyn Nlp) -> Result<Solution> {
        self.solve_impl(nlp, None)
    }

    /// Like [`solve`](Self::solve), calling `callback` once per iteration; returning false
    /// stops Ipopt with [`IpoptStatus::UserRequestedStop`].
    pub fn solve_with_callback(
        &mut self,
        nlp: &mut dyn Nlp,
        callback: &mut dyn FnMut(&IterInfo) -> bool,
    ) -> Result<Solution> {
        self.solve_impl(nlp, Some(callback))
    }

    fn solve_impl(
        &mut self,
        nlp: &mut dyn Nlp,
        callback: Option<&mut dyn FnMut(&IterInfo) -> bool>,
    ) -> Result<Solution> {
        let data = problem_data(nlp, self.options.warm_start)?;
        let lock = acquire("IpoptSolver::solve")?;
        // CNLP re-optimizes on every solve after the first one on a handle. That is only sound
        // for the structure Ipopt last optimized, so anything else gets a fresh handle.
        let reusable = self
            .previous
            .as_ref()
            .is_some_and(|prev| prev.same_structure(&data));
        if self.handle.used() && !reusable {
            log::debug!(
                target: "softreach::ipopt",
                "new Ipopt handle ({} vars, {} cons): structure changed or last solve aborted",
                data.n,
                data.m
            );
            self.rebuild()?;
        }
        let reoptimized = self.handle.used();
        self.previous = None;
        let start = Instant::now();
        // Reborrows shorten the trait objects' lifetimes to this call.
        let callback = callback.map(|c| -> &mut dyn FnMut(&IterInfo) -> bool { c });
        let mut state = SolveState::new(&data, &mut *nlp, callback);
        let raw = self.handle.solve(&mut state);
        let wall_time = start.elapsed();
        let (iterations, eval_failures, reached) = (
            state.iterations,
            state.eval_failures,
            state.reached_iterations,
        );
        let (panic, contract) = (state.panic.take(), state.contract.take());
        drop(state);
        drop(lock);
        self.collect_output();

        if let Some(msg) = panic {
            return Err(Error::Optimizer(format!("callback panicked: {msg}")));
        }
        if let Some(msg) = contract {
            return Err(Error::Optimizer(format!(
                "Ipopt broke the callback contract: {msg}"
            )));
        }
        let status = IpoptStatus::from_raw(raw.status);
        if reached {
            // Ipopt's algorithm objects exist for this structure: the next solve may re-optimize.
            self.previous = Some(data);
        }
        Ok(Solution {
            status,
            x: raw.x,
            z_l: raw.z_l,
            z_u: raw.z_u,
            lambda: raw.lambda,
            g: raw.g,
            obj: raw.obj,
            iterations,
            eval_failures,
            reoptimized,
            wall_time,
        })
    }

    /// Reads what Ipopt appended to the journal and logs it.
    fn collect_output(&mut self) {
        self.last_output.clear();
        let Some(out) = self.output.as_mut() else {
            return;
        };
        let read = File::open(&out.path).and_then(|mut f| {
            f.seek(SeekFrom::Start(out.offset))?;
            let mut bytes = Vec::new();
            f.read_to_end(&mut bytes)?;
            Ok(bytes)
        });
        match read {
            Ok(bytes) => {
                out.offset += bytes.len() as u64;
                self.last_output = String::from_utf8_lossy(&bytes).into_owned();
                for line in self.last_output.lines() {
                    log::debug!(target: "softreach::ipopt", "{line}");
                }
            }
            Err(e) => log::warn!(
                target: "softreach::ipopt",
                "cannot read Ipopt output {}: {e}",
                out.path.display()
            ),
        }
    }
}

fn apply_options(handle: &mut Handle, options: &IpoptOptions) -> Result<()> {
    for (name, value) in options.to_ipopt() {
        if !handle.add_option(&name, &value)? {
            return Err(Error::Optimizer(format!(
                "Ipopt rejected option `{name}` = {value} (unknown name, wrong type or value out \
                 of range; see Ipopt's option list)"
            )));
        }
    }
    Ok(())
}

/// Evaluates and validates everything Ipopt will ask for before the first iteration.
fn problem_data(nlp: &mut dyn Nlp, warm_start: bool) -> Result<ProblemData> {
    let (n, m) = (nlp.n_vars(), nlp.n_cons());
    if n == 0 {
        return Err(Error::Optimizer("the problem has no variables".into()));
    }
    let jac = nlp.jacobian_structure();
    let hess = nlp.hessian_structure();
    validate_structure(&jac, m, n, false)?;
    validate_structure(&hess, n, n, true)?;
    let fits = |v: usize| i32::try_from(v).is_ok();
    if !(fits(n) && fits(m) && fits(jac.len()) && fits(hess.len())) {
        return Err(Error::Optimizer(format!(
            "problem too large for Ipopt's 32-bit indices: n = {n}, m = {m}, nnz(J) = {}, \
             nnz(H) = {}",
            jac.len(),
            hess.len()
        )));
    }
    let (mut x_l, mut x_u, mut g_l, mut g_u) =
        (vec![0.0; n], vec![0.0; n], vec![0.0; m], vec![0.0; m]);
    nlp.bounds(&mut x_l, &mut x_u, &mut g_l, &mut g_u);
    for (what, lo, hi) in [("variable", &x_l, &x_u), ("constraint", &g_l, &g_u)] {
        let bad = |i: &usize| {
            let (l, h) = (lo[*i], hi[*i]);
            l.is_nan() || h.is_nan() || l > h || l == f64::INFINITY || h == f64::NEG_INFINITY
        };
        if let Some(i) = (0..lo.len()).find(bad) {
            return Err(Error::Optimizer(format!(
                "{what} {i} has bounds [{}, {}]; need lower <= upper, no NaN, and finite or \
                 -inf lower / +inf upper",
                lo[i], hi[i]
            )));
        }
    }
    for v in x_l.iter_mut().chain(g_l.iter_mut()) {
        if *v == f64::NEG_INFINITY {
            *v = -INFINITE_BOUND;
        }
    }
    for v in x_u.iter_mut().chain(g_u.iter_mut()) {
        if *v == f64::INFINITY {
            *v = INFINITE_BOUND;
        }
    }
    let mut x0 = vec![0.0; n];
    nlp.initial_point(&mut x0);
    if let Some(i) = x0.iter().position(|v| !v.is_finite()) {
        return Err(Error::Optimizer(format!(
            "initial point: x[{i}] = {} is not finite",
            x0[i]
        )));
    }
    let (mut z_l0, mut z_u0, mut lambda0) = (vec![0.0; n], vec![0.0; n], vec![0.0; m]);
    if !nlp.initial_multipliers(&mut z_l0, &mut z_u0, &mut lambda0) {
        z_l0.fill(0.0);
        z_u0.fill(0.0);
        lambda0.fill(0.0);
        if warm_start {
            log::debug!(target: "softreach::ipopt", "warm start without multipliers: using zeros");
        }
    }
    let idx = |v: usize| v as i32; // fits: checked above
    Ok(ProblemData {
        n,
        m,
        x_l,
        x_u,
        g_l,
        g_u,
        x0,
        z_l0,
        z_u0,
        lambda0,
        jac_rows: jac.iter().map(|&(r, _)| idx(r)).collect(),
        jac_cols: jac.iter().map(|&(_, c)| idx(c)).collect(),
        hess_rows: hess.iter().map(|&(r, _)| idx(r)).collect(),
        hess_cols: hess.iter().map(|&(_, c)| idx(c)).collect(),
    })
}

// ---------------------------------------------------------------------------------------------
// Ipopt's derivative checker

/// What Ipopt's derivative test reported ([`derivative_test_report`]).
///
/// Ipopt 3.11.9 prints, at journal level ≥ 4 (J_WARNING), one line per flagged entry with 0-based
/// indices, e.g.
///
/// ```text
/// * grad_f[          1] =  3.23e+00    ~  2.73e+00  [ 1.829e-01]
/// * jac_g [    1,    1] =  6.63e+00 v  ~  5.63e+00  [ 1.774e-01]
/// *             obj_hess[    1,    2] =  3.0e-01 v  ~  0.0e+00  [ 3.000e-01]
/// *     0-th constr_hess[    3,    3] =  1.0e-01 v  ~  0.0e+00  [ 1.000e-01]
/// ```
///
/// (exact value, `v` if the entry is in the sparsity pattern, `~` finite difference, relative
/// error), followed by `Derivative checker detected N error(s).` or
/// `No errors detected by derivative checker.`. The Hessians of the objective and of each
/// constraint are checked separately and as full symmetric matrices.
#[derive(Debug, Clone, PartialEq)]
pub struct DerivativeTestReport {
    /// Number of flagged entries (Ipopt's summary count).
    pub errors: usize,
    /// The flagged lines (starting with `*`).
    pub flagged: Vec<String>,
    /// Ipopt's derivative-checker output.
    pub text: String,
}

/// Runs Ipopt's own finite-difference derivative test on `nlp` and returns what it flagged.
///
/// Ipopt tests at the starting point randomly perturbed within `point_perturbation_radius`
/// (default 10, clipped to the bounds), not at the starting point itself.
/// `options.derivative_test` = none is replaced by second-order, the print level is raised to
/// 5 and no iterations are taken (`max_iter 0`).
pub fn derivative_test_report(
    nlp: &mut dyn Nlp,
    options: &IpoptOptions,
) -> Result<DerivativeTestReport> {
    let mut opts = options.clone();
    if opts.derivative_test == DerivativeTest::None {
        opts.derivative_test = DerivativeTest::SecondOrder;
    }
    opts.print_level = opts.print_level.max(5);
    opts.max_iter = 0;
    let mut solver = IpoptSolver::new(&opts)?;
    solver.solve(nlp)?;
    parse_derivative_test(solver.last_output())
}

const NO_ERRORS: &str = "No errors detected by derivative checker.";
const DETECTED: &str = "Derivative checker detected ";

fn parse_derivative_test(text: &str) -> Result<DerivativeTestReport> {
    let start = text.find("Starting derivative checker").ok_or_else(|| {
        Error::Optimizer("Ipopt printed no derivative-checker output".to_string())
    })?;
    let mut body = String::new();
    let mut summary = None;
    for line in text[start..].lines() {
        body.push_str(line);
        body.push('\n');
        if line.starts_with(NO_ERRORS) {
            summary = Some(0);
            break;
        }
        if let Some(rest) = line.strip_prefix(DETECTED) {
            summary = rest.split_whitespace().next().and_then(|n| n.parse().ok());
            break;
        }
    }
    let flagged: Vec<String> = body
        .lines()
        .filter(|l| l.starts_with('*'))
        .map(str::to_string)
        .collect();
    let Some(errors) = summary else {
        return Err(Error::Optimizer(format!(
            "Ipopt's derivative-checker output has no summary line:\n{body}"
        )));
    };
    Ok(DerivativeTestReport {
        errors,
        flagged,
        text: body,
    })
}

/// Ipopt's version as reported by `pkg-config --modversion ipopt` when softreach was built
/// (Ipopt 3.11 has no version API), or `"unknown"`.
pub fn ipopt_version() -> String {
    env!("SOFTREACH_IPOPT_VERSION").to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_options_are_valid_and_always_ignore_option_files() {
        let o = IpoptOptions::default();
        o.validate().unwrap();
        let sent = o.to_ipopt();
        assert_eq!(sent[0], ("sb".into(), RawOption::Str("yes".into())));
        assert!(sent.contains(&("option_file_name".into(), RawOption::Str(String::new()))));
        assert!(sent.contains(&("print_level".into(), RawOption::Int(0))));
        assert!(sent.contains(&("linear_solver".into(), RawOption::Str("mumps".into()))));
    }

    #[test]
    fn raw_options_come_last() {
        let o = IpoptOptions {
            raw: vec![("tol".into(), RawOption::Num(1e-3))],
            ..Default::default()
        };
        assert_eq!(o.to_ipopt().last().unwrap().0, "tol");
    }

    #[test]
    fn validation_names_the_field() {
        let cases: Vec<(IpoptOptions, &str)> = vec![
            (
                IpoptOptions {
                    tol: 0.0,
                    ..Default::default()
                },
                "tol",
            ),
            (
                IpoptOptions {
                    print_level: 13,
                    ..Default::default()
                },
                "print_level",
            ),
            (
                IpoptOptions {
                    max_iter: -1,
                    ..Default::default()
                },
                "max_iter",
            ),
            (
                IpoptOptions {
                    max_cpu_time: Some(0.0),
                    ..Default::default()
                },
                "max_cpu_time",
            ),
            (
                IpoptOptions {
                    warm_start_bound_frac: Some(0.9),
                    ..Default::default()
                },
                "bound_frac",
            ),
            (
                IpoptOptions {
                    mu_init: Some(-1.0),
                    ..Default::default()
                },
                "mu_init",
            ),
            (
                IpoptOptions {
                    linear_solver: String::new(),
                    ..Default::default()
                },
                "linear_solver",
            ),
        ];
        for (o, field) in cases {
            let e = o.validate().unwrap_err().to_string();
            assert!(e.contains(field), "{e}");
        }
    }

    #[test]
    fn parses_derivative_checker_output() {
        let text = "junk\nStarting derivative checker for first derivatives.\n\n\
            * grad_f[          1] =  3.2e+00    ~  2.7e+00  [ 1.829e-01]\n\
            Starting derivative checker for second derivatives.\n\n\
            *     0-th constr_hess[    3,    3] =  1.0e-01 v  ~  0.0e+00  [ 1.000e-01]\n\
            Derivative checker detected 2 error(s).\n\nNumber of nonzeros...\n";
        let r = parse_derivative_test(text).unwrap();
        assert_eq!(r.errors, 2);
        assert_eq!(r.flagged.len(), 2);
        assert!(!r.text.contains("junk") && !r.text.contains("nonzeros"));
        let ok = "Starting derivative checker for first derivatives.\n\n\
            No errors detected by derivative checker.\n";
        assert_eq!(parse_derivative_test(ok).unwrap().errors, 0);
        assert!(parse_derivative_test("EXIT: Optimal Solution Found.").is_err());
        assert!(parse_derivative_test("Starting derivative checker for first").is_err());
    }
}
