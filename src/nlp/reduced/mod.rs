//! The reduced-space ray solver: q is eliminated by equilibrium, leaving the small
//! box-constrained problem `min_u φ(u) = ½ ‖p_E(q(u)) − v‖²`, `u_min ≤ u ≤ u_max`, in the n_u
//! tensions alone.
//!
//! Every evaluation of φ at a new u is an equilibrium solve ([`ReducedEvaluator`]), warm-started
//! from the last accepted point with a first-order predictor; the gradient `Jᵀ (p − v)` and the
//! exact Hessian follow from the factorization of the tangent at that equilibrium (see
//! [`eval`]). Two methods solve the small problem ([`ReducedMethod`]):
//! - [`ReducedMethod::ProjectedNewton`] (default): Bertsekas' projected Newton method with an
//!   ε-active set, the free block of the exact Hessian made positive definite by taking the
//!   absolute values of its eigenvalues, the step on the free inputs the exact minimizer of
//!   that quadratic model over the input box ([`boxqp`]), and an Armijo search along it.
//!   Bounds become active in one step, so a ray whose optimum has tensions at their bounds
//!   (most of them) costs a handful of equilibria;
//! - [`ReducedMethod::Ipopt`]: the same problem through the Ipopt bridge (n_u variables, no
//!   constraints, exact dense Hessian), for comparison. An interior-point method approaches
//!   active bounds only as its barrier parameter falls, which costs equilibria.
//!
//! Variables are scaled `t_k = u_k / ū_k` (ū_k the largest |bound|) and the objective by the
//! robot's size L: `φ̂ = ½ ‖p_E − v‖² / L²`.
//!
//! Inputs without equilibrium (past a limit point, such as a thin wall's pressure maximum) are
//! infeasible: a line-search trial there is rejected and the step shortened, and a cold start
//! in the middle of the input box without equilibrium starts from the inputs nearest rest. A
//! ray whose optimum would be the limit point itself (which no equilibrium reaches) ends as
//! [`Outcome::NoEquilibrium`]. Such trials are costly: each is a failed safeguarded solve
//! (load stepping from the base, then from rest); on a neo-Hookean shell octant of 90 free
//! DOFs 5 of them took 31888 factorizations (`tests/workspace/limit_point.rs`).

pub mod boxqp;
pub mod eval;

use std::time::Instant;

use nalgebra::{DMatrix, DVector, Vector3};

pub use eval::{EvalCounters, ReducedEvaluator};

use super::Nlp;
use super::ipopt::{IpoptOptions, IpoptSolver};
use super::solver::{EquilibriumPoint, FailReason, Outcome, RayResult, RaySolver, RayStart};
use crate::error::{Error, Result};
use crate::statics::Model;
use crate::statics::NewtonSettings;

/// Line-search attempts of projected Newton (steps 1, 1/2, 1/4) in which a trial that the
/// corrector cannot solve and that lies far in tension from the base and every anchor is
/// rejected, and the step halved, instead of being solved from rest through the coarse levels
/// (a cold solve, about 27 factorizations on the soft SOFA trunk). Nearer trials always go to
/// the safeguarded solver. Measured at 5eeb521 on the soft trunk's 12 × 3 sweep and the paper
/// trunk's 72 × 12 (factorizations in all, fallbacks to the static solver; the boundaries within
/// 8.4e-8 and 1.7e-8 m of those with 0 attempts, every certificate holds):
///
/// | attempts | soft SOFA trunk | paper trunk, 72 × 12 |
/// |---|---|---|
/// | 0 (every far trial from rest) | 916, 33 fallbacks | 973, 10 fallbacks |
/// | 2 | 521 | 988 |
/// | 3 | 499, 39 fallbacks (none from rest) | 988, 13 (none from rest) |
/// | 3, every trial the corrector cannot solve rejected | 546 | 1013 |
const SHORTER_BEFORE_REST: usize = 3;

/// Relative decrease of φ below which a projected Newton iteration counts as flat. Ten times
/// the line search's allowance for φ's round-off (1e-10 φ): a distance known to 5e-10 of
/// itself, far below any tolerance of a boundary point.
pub const FLAT: f64 = 1e-9;

/// Flat iterations in a row after which projected Newton stops ([`FLAT`]).
pub const FLAT_ITERATIONS: usize = 3;

/// How the small problem in u is solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ReducedMethod {
    /// Projected Newton with the exact reduced Hessian (default).
    #[default]
    ProjectedNewton,
    /// Ipopt through the bridge, exact Hessian.
    Ipopt,
}

/// Settings of [`ReducedRaySolver`].
#[derive(Debug, Clone, PartialEq)]
pub struct ReducedSettings {
    /// Equilibrium tolerance and fallback solver settings. Default [`NewtonSettings::default`]
    /// (relative residual 1e-9).
    pub newton: NewtonSettings,
    /// Method for the problem in u. Default [`ReducedMethod::ProjectedNewton`].
    pub method: ReducedMethod,
    /// Iterations allowed per ray. Default 100.
    pub max_iterations: usize,
    /// Converged when the scaled projected gradient `‖t − P(t − ∇φ̂)‖∞ ≤ gtol`. Default 1e-8.
    pub gtol: f64,
    /// A stalled search still counts as acceptable below this projected gradient. Default 1e-5.
    pub acceptable_gtol: f64,
    /// Converged, too, when the next projected Newton step would move the effector by at most
    /// `xtol` (m), with the projected gradient within `acceptable_gtol` and the free block of
    /// the Hessian positive definite (a true Newton step, so its length is the remaining error
    /// to first order). Default 1e-7 m. It saves the last step's equilibrium and factorization
    /// where the gradient test alone would take one more step to move the point by less than
    /// that: on the 3-tendon trunk's first great circle 18 of 72 rays, which moved by at most
    /// 4.3e-8 m. 0 turns the test off.
    pub xtol: f64,
    /// Ipopt options for [`ReducedMethod::Ipopt`]. Default [`IpoptOptions::default`].
    pub ipopt: IpoptOptions,
    /// Retry from the cold start when a warm solve does not end acceptably. Default true.
    pub retry_cold: bool,
    /// Projected Newton's step minimizes the quadratic model over the input box exactly
    /// ([`boxqp::box_qp`]) instead of clamping the free Newton step onto it. Default true;
    /// false is the plain Bertsekas step, for comparison.
    pub box_step: bool,
}

impl Default for ReducedSettings {
    fn default() -> Self {
        ReducedSettings {
            newton: NewtonSettings::default(),
            method: ReducedMethod::default(),
            max_iterations: 100,
            gtol: 1e-8,
            acceptable_gtol: 1e-5,
            xtol: 1e-7,
            ipopt: IpoptOptions::default(),
            retry_cold: true,
            box_step: true,
        }
    }
}

/// The reduced-space ray solver (see the module docs).
pub struct ReducedRaySolver<'m> {
    ev: ReducedEvaluator<'m>,
    settings: ReducedSettings,
    ubar: Vec<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    length: f64,
    ipopt: Option<IpoptSolver>,
}

impl<'m> ReducedRaySolver<'m> {
    /// Prepare a solver for `model`.
    pub fn new(model: &'m Model, settings: ReducedSettings) -> Result<Self> {
        if model.n_actuators() == 0 {
            return Err(Error::InvalidArgument(
                "the reduced ray solver needs at least one actuator".into(),
            ));
        }
        if !(settings.gtol > 0.0 && settings.acceptable_gtol >= settings.gtol) {
            return Err(Error::InvalidArgument(
                "reduced solver: need 0 < gtol <= acceptable_gtol".into(),
            ));
        }
        if !(settings.xtol >= 0.0 && settings.xtol.is_finite()) {
            return Err(Error::InvalidArgument(format!(
                "reduced solver: xtol must be a finite length >= 0 m, got {}",
                settings.xtol
            )));
        }
        let ubar: Vec<f64> = model
            .actuators
            .iter()
            .map(|t| {
                let m = t.upper().abs().max(t.lower().abs());
                if m > 0.0 { m } else { 1.0 }
            })
            .collect();
        let lo = model
            .actuators
            .iter()
            .zip(&ubar)
            .map(|(t, b)| t.lower() / b)
            .collect();
        let hi = model
            .actuators
            .iter()
            .zip(&ubar)
            .map(|(t, b)| t.upper() / b)
            .collect();
        let size = model.size();
        let ipopt = match settings.method {
            ReducedMethod::Ipopt => Some(IpoptSolver::new(&settings.ipopt)?),
            ReducedMethod::ProjectedNewton => None,
        };
        Ok(ReducedRaySolver {
            ev: ReducedEvaluator::new(model, settings.newton.clone())?,
            settings,
            ubar,
            lo,
            hi,
            length: if size > 0.0 { size } else { 1.0 },
            ipopt,
        })
    }

    /// Work counters (equilibria, factorizations, …) since construction.
    pub fn counters(&self) -> EvalCounters {
        self.ev.counters
    }

    /// The settings.
    pub fn settings(&self) -> &ReducedSettings {
        &self.settings
    }

    fn cold_u(&self) -> Vec<f64> {
        self.ev
            .model()
            .actuators
            .iter()
            .map(|t| 0.5 * (t.lower() + t.upper()))
            .collect()
    }

    fn phi(&self, p: Vector3<f64>, v: Vector3<f64>) -> f64 {
        0.5 * (p - v).norm_squared() / (self.length * self.length)
    }

    /// One attempt from the evaluator's base point: (status, iterations).
    fn optimize(&mut self, v: Vector3<f64>) -> Result<(Outcome, usize)> {
        match self.settings.method {
            ReducedMethod::ProjectedNewton => self.projected_newton(v),
            ReducedMethod::Ipopt => self.ipopt_solve(v),
        }
    }

    fn scaled_gradient(&mut self, v: Vector3<f64>) -> Result<DVector<f64>> {
        let j = self.ev.effector_jacobian()?;
        let w = self.ev.effector() - v;
        let l2 = self.length * self.length;
        Ok(DVector::from_fn(self.ubar.len(), |k, _| {
            (0..3).map(|i| j[(i, k)] * w[i]).sum::<f64>() * self.ubar[k] / l2
        }))
    }

    fn scaled_derivatives(&mut self, v: Vector3<f64>) -> Result<(DVector<f64>, DMatrix<f64>)> {
        let (g, h) = self.ev.distance_hessian(v)?;
        let l2 = self.length * self.length;
        let n = g.len();
        let gs = DVector::from_fn(n, |k, _| g[k] * self.ubar[k] / l2);
        let hs = DMatrix::from_fn(n, n, |a, b| h[(a, b)] * self.ubar[a] * self.ubar[b] / l2);
        Ok((gs, hs))
    }

    /// Projected Newton on the scaled tensions from the evaluator's base point. Ends
    /// [`Outcome::Converged`] at a small projected gradient or step, [`Outcome::Acceptable`]
    /// when φ stops falling (by more than [`FLAT`] of itself over [`FLAT_ITERATIONS`]
    /// iterations: a minimizer on a kink of φ) or when no step is accepted with a projected
    /// gradient within `acceptable_gtol`.
    fn projected_newton(&mut self, v: Vector3<f64>) -> Result<(Outcome, usize)> {
        let n = self.ubar.len();
        let mut it = 0;
        // Whether a trial of this ray had no equilibrium.
        let mut lost = false;
        // The smallest φ accepted so far, and for how many iterations in a row it has not
        // fallen by more than `FLAT` of itself.
        let mut best_phi = f64::INFINITY;
        let mut flat = 0;
        loop {
            crate::stop::check()?;
            // The gradient first (sensitivities only); the Hessian (an assembly of third
            // derivatives) only when a step is needed.
            let g = match self.scaled_gradient(v) {
                Ok(g) => g,
                Err(Error::LinearSolver(m)) => {
                    log::debug!("reduced solver: {m}");
                    return Ok((Outcome::Failed(FailReason::NoStep), it));
                }
                Err(e) => return Err(e),
            };
            let t: Vec<f64> = (0..n).map(|k| self.ev.u()[k] / self.ubar[k]).collect();
            let (lo, hi) = (self.lo.clone(), self.hi.clone());
            let clamp = |k: usize, x: f64| x.clamp(lo[k], hi[k]);
            let pg = (0..n)
                .map(|k| (t[k] - clamp(k, t[k] - g[k])).abs())
                .fold(0.0, f64::max);
            if !pg.is_finite() {
                return Ok((Outcome::Failed(FailReason::InvalidNumber), it));
            }
            if pg <= self.settings.gtol {
                return Ok((Outcome::Converged, it));
            }
            if it >= self.settings.max_iterations {
                return Ok((Outcome::IterationLimit, it));
            }
            let h = match self.scaled_derivatives(v) {
                Ok((_, h)) => h,
                Err(Error::LinearSolver(m)) => {
                    log::debug!("reduced solver: {m}");
                    return Ok((Outcome::Failed(FailReason::NoStep), it));
                }
                Err(e) => return Err(e),
            };
            // ε-active set (Bertsekas 1982): bounds within ε whose gradient pushes outwards.
            let eps = pg.min(1e-3);
            let active: Vec<bool> = (0..n)
                .map(|k| {
                    (t[k] - self.lo[k] <= eps && g[k] > 0.0)
                        || (self.hi[k] - t[k] <= eps && g[k] < 0.0)
                })
                .collect();
            let free: Vec<usize> = (0..n).filter(|&k| !active[k]).collect();
            let hmax = h.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let floor = 1e-8 * hmax.max(f64::MIN_POSITIVE);
            let mut d = DVector::zeros(n);
            // Whether d is a true Newton step on the free tensions (no eigenvalue flipped or
            // floored).
            let mut newton_step = true;
            if !free.is_empty() {
                let m = free.len();
                let hff = DMatrix::from_fn(m, m, |a, b| h[(free[a], free[b])]);
                let gf = DVector::from_fn(m, |a, _| g[free[a]]);
                let eig = hff.symmetric_eigen();
                newton_step = eig.eigenvalues.iter().all(|&lam| lam > floor);
                // The model's minimizer over the box ([`boxqp`]) with the free block made
                // positive definite; the unconstrained modified Newton step when the box QP
                // is off or fails (then the projection clamps it).
                let boxed = if self.settings.box_step {
                    let lam = eig.eigenvalues.map(|l| l.abs().max(floor));
                    let mm = &eig.eigenvectors
                        * DMatrix::from_diagonal(&lam)
                        * eig.eigenvectors.transpose();
                    let mm = (&mm + mm.transpose()) * 0.5;
                    let lo_d: Vec<f64> =
                        free.iter().map(|&k| (self.lo[k] - t[k]).min(0.0)).collect();
                    let hi_d: Vec<f64> =
                        free.iter().map(|&k| (self.hi[k] - t[k]).max(0.0)).collect();
                    boxqp::box_qp(&mm, &gf, &lo_d, &hi_d)
                } else {
                    None
                };
                let df = boxed.unwrap_or_else(|| {
                    let mut coef = eig.eigenvectors.transpose() * &gf;
                    for (c, lam) in coef.iter_mut().zip(eig.eigenvalues.iter()) {
                        *c /= lam.abs().max(floor);
                    }
                    -(&eig.eigenvectors * coef)
                });
                for (a, &k) in free.iter().enumerate() {
                    d[k] = df[a];
                }
            }
            // Never step the free tensions farther than the whole range in one go.
            let span = (0..n).map(|k| self.hi[k] - self.lo[k]).fold(0.0, f64::max);
            let dmax = d.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            if dmax > span && dmax > 0.0 {
                d *= span / dmax;
            }
            // Active tensions sit on their bounds: push them outwards, the projection keeps
            // them there (their step length must not shorten the free step).
            for k in (0..n).filter(|&k| active[k]) {
                d[k] = -g[k].signum() * span;
            }
            // Converged in position: the step would move the effector by at most xtol.
            if newton_step && pg <= self.settings.acceptable_gtol && self.settings.xtol > 0.0 {
                let du: Vec<f64> = (0..n)
                    .map(|k| (clamp(k, t[k] + d[k]) - t[k]) * self.ubar[k])
                    .collect();
                let j = self.ev.effector_jacobian()?;
                let moved = (0..3)
                    .map(|i| (0..n).map(|k| j[(i, k)] * du[k]).sum::<f64>().powi(2))
                    .sum::<f64>()
                    .sqrt();
                if moved <= self.settings.xtol {
                    log::trace!(
                        "projected Newton {it}: converged in position (pg {pg:.3e}, step {moved:.3e} m)"
                    );
                    return Ok((Outcome::Converged, it));
                }
            }
            let phi0 = self.phi(self.ev.effector(), v);
            log::trace!(
                "projected Newton {it}: phi {phi0:.12e}, pg {pg:.3e}, t {t:.6?}, g {:?}, d {:?}, active {active:?}",
                g.as_slice(),
                d.as_slice()
            );
            let mut alpha = 1.0;
            let mut accepted = false;
            let mut accepted_phi = phi0;
            for attempt in 0..40 {
                self.ev.set_rest_fallback(attempt >= SHORTER_BEFORE_REST);
                let tt: Vec<f64> = (0..n).map(|k| clamp(k, t[k] + alpha * d[k])).collect();
                let moved = (0..n).map(|k| (tt[k] - t[k]).abs()).fold(0.0, f64::max);
                if moved <= 1e-15 {
                    break;
                }
                let ut: Vec<f64> = (0..n).map(|k| tt[k] * self.ubar[k]).collect();
                // A trial whose equilibrium Newton cannot reach from the predictor goes to the
                // safeguarded solver: measured cheaper than shortening the step instead (864
                // trunk rays: 5.25 vs 6.07 factorizations per solve), except a far one in the
                // first attempts, which a shorter step serves better than a cold solve
                // ([`SHORTER_BEFORE_REST`]).
                let rejected = self.ev.counters.rejected_far;
                let ok = self.ev.trial(&ut);
                self.ev.set_rest_fallback(true);
                let ok = ok?;
                // Solved and found none (not merely rejected as far: see above).
                lost |= !ok && self.ev.counters.rejected_far == rejected;
                if ok {
                    let p = self.ev.trial_effector().expect("trial succeeded");
                    let phi = self.phi(p, v);
                    let slope: f64 = (0..n).map(|k| g[k] * (tt[k] - t[k])).sum();
                    // Armijo, with an allowance for the round-off of φ (equilibria are solved
                    // to a relative residual, so φ carries noise of about 1e-10 φ).
                    if phi <= phi0 + 1e-4 * slope + 1e-10 * phi0 {
                        self.ev.accept();
                        accepted = true;
                        accepted_phi = phi;
                        break;
                    }
                    alpha *= 0.5;
                } else if attempt < SHORTER_BEFORE_REST {
                    alpha *= 0.5;
                } else {
                    alpha *= 0.25;
                }
            }
            it += 1;
            // φ has a kink where a material law's tangent jumps (fibres that engage sharply,
            // `transition = 0`), and at a minimizer on a kink the projected gradient stays large
            // while the steps, accepted within φ's round-off, go back and forth across it:
            // measured on the coarse three-chamber trunk with sharp fibres, 100 such iterations
            // and as many again from the cold start, φ constant to 2e-10. Stop when φ no
            // longer falls.
            if accepted {
                if accepted_phi < best_phi * (1.0 - FLAT) {
                    flat = 0;
                } else {
                    flat += 1;
                }
                best_phi = best_phi.min(accepted_phi);
                if flat >= FLAT_ITERATIONS {
                    log::trace!(
                        "projected Newton {it}: phi unchanged to {FLAT:e} of itself over \
                         {FLAT_ITERATIONS} iterations (pg {pg:.3e}): stopped"
                    );
                    return Ok((Outcome::Acceptable, it));
                }
            }
            if !accepted {
                // A ray that ran into inputs without equilibrium and then could not get any
                // closer (or had no step left: near a limit point the gradient grows without
                // bound while the Newton steps vanish): the optimum lies where the equilibrium
                // ends (at a limit point, which no equilibrium reaches), not at a point the
                // solver can report.
                let status = if pg <= self.settings.acceptable_gtol {
                    Outcome::Acceptable
                } else if lost {
                    Outcome::NoEquilibrium
                } else {
                    Outcome::Failed(FailReason::Stalled)
                };
                return Ok((status, it));
            }
        }
    }

    fn ipopt_solve(&mut self, v: Vector3<f64>) -> Result<(Outcome, usize)> {
        let mut ipopt = self.ipopt.take().expect("Ipopt method has a solver");
        let t0: Vec<f64> = (0..self.ubar.len())
            .map(|k| self.ev.u()[k] / self.ubar[k])
            .collect();
        let mut nlp = ReducedNlp {
            solver: self,
            v,
            t0,
            error: None,
        };
        let sol = ipopt.solve(&mut nlp);
        let error = nlp.error.take();
        self.ipopt = Some(ipopt);
        if let Some(e) = error {
            return Err(e);
        }
        let sol = sol?;
        // Ipopt may return a point it evaluated before its last trial: make it the base.
        let u: Vec<f64> = sol.x.iter().zip(&self.ubar).map(|(t, b)| t * b).collect();
        if u != self.ev.u() {
            if !self.ev.trial(&u)? {
                return Ok((Outcome::Failed(FailReason::InvalidNumber), sol.iterations));
            }
            self.ev.accept();
        }
        Ok((Outcome::from(sol.status), sol.iterations))
    }

    fn result(
        &mut self,
        v: Vector3<f64>,
        status: Outcome,
        iterations: usize,
        start: RayStart,
    ) -> RayResult<EquilibriumPoint> {
        let have = self.ev.has_base();
        let (u, q) = if have {
            (self.ev.u().to_vec(), self.ev.q().to_vec())
        } else {
            (self.cold_u(), vec![f64::NAN; self.ev.model().n_free])
        };
        let p_e = if have {
            self.ev.effector()
        } else {
            Vector3::repeat(f64::NAN)
        };
        RayResult {
            target: v,
            p_e,
            distance: (p_e - v).norm(),
            status,
            iterations,
            total_iterations: iterations,
            residual: if have { self.ev.residual() } else { f64::NAN },
            wall_time: Default::default(),
            start,
            state: have.then(|| EquilibriumPoint {
                u: u.clone(),
                q: q.clone(),
            }),
            u,
            q,
        }
    }

    /// The inputs nearest rest: each actuator's bound nearest zero (zero inside its range).
    fn rest_u(&self) -> Vec<f64> {
        (self.ev.model().actuators.iter())
            .map(|t| 0.0f64.clamp(t.lower(), t.upper()))
            .collect()
    }

    fn cold(&mut self, v: Vector3<f64>, start: RayStart) -> Result<RayResult<EquilibriumPoint>> {
        let u0 = self.cold_u();
        if !self.ev.set_base_from_rest(&u0)? {
            // No equilibrium in the middle of the input box (past a pressure maximum, say):
            // start from the inputs nearest rest instead.
            let u1 = self.rest_u();
            if u1 == u0 || !self.ev.set_base_from_rest(&u1)? {
                return Ok(self.result(v, Outcome::NoEquilibrium, 0, start));
            }
            log::debug!("reduced solver: no equilibrium at the cold start {u0:?}; from {u1:?}");
        }
        let (status, it) = self.optimize(v)?;
        Ok(self.result(v, status, it, start))
    }
}

impl RaySolver for ReducedRaySolver<'_> {
    type State = EquilibriumPoint;

    fn mirror_state(
        &self,
        state: &EquilibriumPoint,
        sym: &crate::fem::symmetry::Symmetry,
    ) -> Option<EquilibriumPoint> {
        Some(EquilibriumPoint {
            u: sym.u(&state.u),
            q: sym.q(&state.q),
        })
    }

    fn use_anchors(&mut self, anchors: std::sync::Arc<Vec<EquilibriumPoint>>) {
        self.ev.set_anchors(anchors);
    }

    fn begin_chain(&mut self) {
        self.ev.forget_history();
    }

    fn state_at(&mut self, u: &[f64]) -> Result<Option<EquilibriumPoint>> {
        Ok(self.ev.set_base_from_rest(u)?.then(|| EquilibriumPoint {
            u: self.ev.u().to_vec(),
            q: self.ev.q().to_vec(),
        }))
    }

    fn state_from_equilibrium(&mut self, point: &EquilibriumPoint) -> Option<EquilibriumPoint> {
        Some(point.clone())
    }

    fn solve_ray(
        &mut self,
        v: Vector3<f64>,
        warm: Option<&EquilibriumPoint>,
    ) -> Result<RayResult<EquilibriumPoint>> {
        let t0 = Instant::now();
        let c0 = self.ev.counters;
        let mut res = match warm {
            Some(w) => {
                let (status, it) = if self.ev.set_base(&w.u, &w.q)? {
                    self.optimize(v)?
                } else {
                    (Outcome::NoEquilibrium, 0)
                };
                if status.is_acceptable() || !self.settings.retry_cold {
                    self.result(v, status, it, RayStart::Warm)
                } else {
                    let mut r = self.cold(
                        v,
                        RayStart::ColdAfterWarmFailure {
                            warm_outcome: status,
                            warm_iterations: it,
                        },
                    )?;
                    r.total_iterations += it;
                    r
                }
            }
            None => self.cold(v, RayStart::Cold)?,
        };
        // A solve cut short by a stop request is not an answer (see `crate::stop`).
        crate::stop::check()?;
        res.wall_time = t0.elapsed();
        let c = self.ev.counters;
        log::debug!(
            "reduced ray towards {v:?}: {} after {} iterations ({:?}), distance {:.6e} m, \
             {} equilibria, {} factorizations, {:.3} s",
            res.status.as_str(),
            res.iterations,
            res.start,
            res.distance,
            c.equilibria - c0.equilibria,
            c.factorizations - c0.factorizations,
            res.wall_time.as_secs_f64()
        );
        Ok(res)
    }
}

/// The problem in u for Ipopt: n_u scaled variables, no constraints.
struct ReducedNlp<'a, 'm> {
    solver: &'a mut ReducedRaySolver<'m>,
    v: Vector3<f64>,
    t0: Vec<f64>,
    error: Option<Error>,
}

impl ReducedNlp<'_, '_> {
    /// Make `x` the evaluator's base point; false if it has no equilibrium.
    fn at(&mut self, x: &[f64]) -> bool {
        let s = &mut *self.solver;
        let u: Vec<f64> = x.iter().zip(&s.ubar).map(|(t, b)| t * b).collect();
        if u == s.ev.u() {
            return true;
        }
        match s.ev.trial(&u) {
            Ok(true) => {
                s.ev.accept();
                true
            }
            Ok(false) => false,
            Err(e) => {
                self.error.get_or_insert(e);
                false
            }
        }
    }
}

impl Nlp for ReducedNlp<'_, '_> {
    fn n_vars(&self) -> usize {
        self.solver.ubar.len()
    }
    fn n_cons(&self) -> usize {
        0
    }
    fn bounds(&self, x_l: &mut [f64], x_u: &mut [f64], _: &mut [f64], _: &mut [f64]) {
        x_l.copy_from_slice(&self.solver.lo);
        x_u.copy_from_slice(&self.solver.hi);
    }
    fn initial_point(&self, x: &mut [f64]) {
        x.copy_from_slice(&self.t0);
    }
    fn objective(&mut self, x: &[f64]) -> Option<f64> {
        self.at(x)
            .then(|| self.solver.phi(self.solver.ev.effector(), self.v))
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> bool {
        if !self.at(x) {
            return false;
        }
        let v = self.v;
        match self.solver.scaled_gradient(v) {
            Ok(gs) => {
                g.copy_from_slice(gs.as_slice());
                true
            }
            Err(Error::LinearSolver(_)) => false,
            Err(e) => {
                self.error.get_or_insert(e);
                false
            }
        }
    }
    fn constraints(&mut self, x: &[f64], _: &mut [f64]) -> bool {
        self.at(x)
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        Vec::new()
    }
    fn jacobian_values(&mut self, x: &[f64], _: &mut [f64]) -> bool {
        self.at(x)
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        let n = self.n_vars();
        (0..n).flat_map(|a| (0..=a).map(move |b| (a, b))).collect()
    }
    fn hessian_values(&mut self, x: &[f64], sigma: f64, _: &[f64], vals: &mut [f64]) -> bool {
        if !self.at(x) {
            return false;
        }
        let v = self.v;
        match self.solver.scaled_derivatives(v) {
            Ok((_, h)) => {
                let n = h.nrows();
                let mut e = 0;
                for a in 0..n {
                    for b in 0..=a {
                        vals[e] = sigma * h[(a, b)];
                        e += 1;
                    }
                }
                true
            }
            Err(Error::LinearSolver(_)) => false,
            Err(e) => {
                self.error.get_or_insert(e);
                false
            }
        }
    }
}
