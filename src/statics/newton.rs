//! Newton's method for `r(q; u) = ∇Π(q; u) = 0`.
//!
//! Each iteration assembles the residual and the tangent, factorizes the tangent by sparse
//! Cholesky (symbolic analysis once per model) and takes the Newton step with a backtracking
//! line search on the energy Π (with a residual-decrease fallback near convergence, where
//! energy differences drown in round-off). An indefinite tangent (near buckling, or far from
//! equilibrium) is shifted, `K + τ diag(K)`, until it factorizes, which keeps the step a descent
//! direction. When Newton fails at the full load, the load is applied in steps
//! (`s ∈ (0, 1]`, halved on failure and grown after easy steps) along the straight path from
//! the start state's loads to the target.
//!
//! After a full Newton step that halved the residual, chord steps with the same factor (a
//! residual and a back-solve each, about a fourteenth of a Newton iteration on the default
//! trunk) follow while each halves it again: in Newton's local phase they replace
//! factorizations. A model with a coarser level
//! ([`Model::set_coarse`]) solves a cold start (from rest) there first and starts Newton from
//! that solution carried over to its own nodes ([`crate::statics::coarse`]); if that fails, the
//! solve goes on from rest as without one.

use super::corrector::{ChordRule, Corrector, Progress, relative};
use super::model::Model;
use crate::error::{Error, Result};
use crate::fem::model::{Assembled, ModelScratch, norm};

/// Chord steps follow a full Newton step only if that step shrank the relative residual at
/// least this much (Newton's local phase). Measured on the default trunk's cold solve at
/// u = (100, 0, 0) N (after the coarse start): 0.5 let mixed chord steps start one step too
/// early, 13 of them wasted, 3 fine factorizations and 0.40 s; 0.25 and 0.1: 2 and 0.30 s;
/// 0.03: 2 and 0.32 s.
const CHORD_CONTRACTION: f64 = 0.1;
/// Tolerance of a coarse level's solve (it only gives the fine solve its start).
const COARSE_RTOL: f64 = 1e-6;
/// Relative size of energy differences that count as round-off in the line search.
const ROUND_OFF: f64 = 1e-11;
/// The round-off floor of the residual. A Newton step whose largest component is below
/// `FLOOR_STEP` times the body's size no longer moves a node by more than a few units in the
/// last place of its position, so the residual cannot fall any further in double precision.
/// There the solve is converged if its relative residual is at most `FLOOR_RESIDUAL`, and it
/// reports that residual. Measured on a slender quadratic cantilever (L/h = 100, 120 × 2 × 2
/// cells, P L²/EI = 10, `tests/mechanics/mattiasson_large_deflection.rs`): Newton stalls at a
/// relative residual of 3.3e-9 (the default tolerance is 1e-9) with steps of 1e-14 m on a 1 m
/// body; without this rule the solve fails after 1200 futile iterations of load stepping.
const FLOOR_STEP: f64 = 1e3 * f64::EPSILON;
/// See [`FLOOR_STEP`].
const FLOOR_RESIDUAL: f64 = 1e-6;

/// Settings of the equilibrium solver (documented defaults in [`Default`]).
#[derive(Debug, Clone, PartialEq)]
pub struct NewtonSettings {
    /// Converged when `‖r‖ ≤ rtol · (‖f_int‖ + ‖f_ext‖ + Σ u_k ‖∇L_k‖)`. Default 1e-9.
    pub rtol: f64,
    /// Newton iterations allowed per load step. Default 30. A soft robot that bends far under
    /// its own weight needs about 50 from rest (SOFA's Trunk at 450 kPa: 43–49; its scenario
    /// sets 100), and a smaller limit sends it into load stepping, which costs several times
    /// more.
    pub max_iterations: usize,
    /// Smallest load-step fraction before giving up. Default 1/1024.
    pub min_load_step: f64,
    /// Maximum number of load steps in one solve. Default 200.
    pub max_load_steps: usize,
    /// Smallest line-search step before the iteration counts as failed. Default 1e-8.
    pub min_line_step: f64,
    /// Which tangent the Newton step is solved with. Default [`TangentMode::Shifted`] (until
    /// the hybrid tangent has been measured on the paper trunk's whole sweep).
    pub tangent: TangentMode,
}

/// The tangent of the Newton step. In a scenario: `[solver] tangent = "shifted"`,
/// `"hybrid"` or `"projected"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TangentMode {
    /// Projected Newton: every quadrature point's material tangent projected onto the
    /// positive semidefinite matrices ([`crate::fem::material::project_psd`]), so the step is
    /// a descent direction at every state; the exact tangent once a full step was taken
    /// (where it is positive definite), for quadratic convergence. Each line search starts
    /// below the step at which the first element would invert
    /// ([`FeModel::max_step_before_inversion`](crate::fem::model::FeModel::max_step_before_inversion)).
    Projected,
    /// The exact tangent whenever it is positive definite (quadratic convergence, no
    /// projection work), the projected one where it is not, instead of a diagonal shift; the
    /// same line search as `Projected`: as fast as `Shifted` where the tangent stays positive
    /// definite, and a descent step without trial shifts where it does not.
    Hybrid,
    /// The exact tangent, its diagonal shifted until it factorizes when it is indefinite
    /// (the solver before projected Newton; the default for now).
    #[default]
    Shifted,
}

impl Default for NewtonSettings {
    fn default() -> Self {
        NewtonSettings {
            rtol: 1e-9,
            max_iterations: 30,
            min_load_step: 1.0 / 1024.0,
            max_load_steps: 200,
            min_line_step: 1e-8,
            tangent: TangentMode::default(),
        }
    }
}

impl NewtonSettings {
    /// Check the settings.
    pub fn validate(&self) -> Result<()> {
        let bad = |m: &str| Err(Error::InvalidArgument(format!("newton settings: {m}")));
        if !(self.rtol > 0.0 && self.rtol < 1.0) {
            return bad("rtol must be in (0, 1)");
        }
        if self.max_iterations == 0 || self.max_load_steps == 0 {
            return bad("max_iterations and max_load_steps must be at least 1");
        }
        if !(self.min_load_step > 0.0 && self.min_load_step <= 1.0) {
            return bad("min_load_step must be in (0, 1]");
        }
        if !(self.min_line_step > 0.0 && self.min_line_step < 1.0) {
            return bad("min_line_step must be in (0, 1)");
        }
        Ok(())
    }
}

/// Where a solve starts.
#[derive(Debug, Clone, Copy)]
pub enum Start<'a> {
    /// From rest (q = 0, no load): load stepping scales tensions and dead loads together.
    Rest,
    /// From an equilibrium `q` at tensions `u` under the full dead load (e.g. a neighbour's
    /// solution). If this fails the solver retries from rest.
    From {
        /// Displacements (n_free,) (m).
        q: &'a [f64],
        /// Tensions (n_u,) (N) at which `q` is in equilibrium.
        u: &'a [f64],
    },
}

/// A [`StaticSolver`]'s work counters at the start of a solve.
#[derive(Debug, Clone, Copy)]
struct WorkMark {
    factorizations: usize,
    chord_steps: usize,
    projected_steps: usize,
    inversion_limited: usize,
}

/// A solved (or failed) equilibrium.
#[derive(Debug, Clone, PartialEq)]
pub struct Equilibrium {
    /// Displacements of the free dofs (m).
    pub q: Vec<f64>,
    /// Tensions (N).
    pub u: Vec<f64>,
    /// Whether the residual tolerance was met.
    pub converged: bool,
    /// Newton iterations over all load steps.
    pub iterations: usize,
    /// Relative residual `‖r‖ / force scale` at `q`.
    pub residual: f64,
    /// Load steps taken (1 when the full load converged at once).
    pub load_steps: usize,
    /// Numeric factorizations performed (including shifted retries).
    pub factorizations: usize,
    /// Chord steps: steps with the last factor (a residual and a back-solve, no
    /// factorization), taken after a full Newton step while they contract fast.
    pub chord_steps: usize,
    /// Newton steps solved with the projected tangent ([`TangentMode::Hybrid`] and
    /// [`TangentMode::Projected`]) because the exact one was indefinite or the iteration was
    /// not yet in its local phase (steps where no point needed projection are not counted).
    pub projected_steps: usize,
    /// Newton steps whose line search started short of the full step because an element
    /// would have inverted before it.
    pub inversion_limited_steps: usize,
    /// Newton iterations on the coarser models (all levels) of a solve that started from a
    /// coarse model's solution ([`crate::statics::coarse`]); 0 otherwise.
    pub coarse_iterations: usize,
    /// Whether the solve fell back to load stepping from rest.
    pub restarted_from_rest: bool,
}

/// Reusable equilibrium solver for one model: factorization workspace and vectors are
/// allocated once.
#[derive(Debug)]
pub struct StaticSolver {
    /// Settings.
    pub settings: NewtonSettings,
    /// The factorization workspace and the chord steps after a full Newton step.
    corr: Corrector,
    r: Vec<f64>,
    dq: Vec<f64>,
    trial: Vec<f64>,
    r_trial: Vec<f64>,
    scratch: ModelScratch,
    projected_steps: usize,
    inversion_limited: usize,
    /// The solver of the model's coarser level, if it has one.
    coarse: Option<Box<StaticSolver>>,
}

/// Load state along a stepping path.
#[derive(Debug, Clone)]
struct Loads {
    u: Vec<f64>,
    ext: f64,
}

enum StepOutcome {
    Converged {
        iterations: usize,
        residual: f64,
    },
    Failed {
        iterations: usize,
        residual: f64,
        why: String,
    },
    /// A tendon segment collapsed ([`collapsed_segment`]): no smaller load step or other
    /// start helps, and the solve ends with this error.
    Collapsed {
        iterations: usize,
        residual: f64,
        why: String,
    },
}

impl StaticSolver {
    /// Prepare a solver for `model` (symbolic analysis of its tangent pattern).
    pub fn new(model: &Model, settings: NewtonSettings) -> Result<Self> {
        settings.validate()?;
        let n = model.n_free;
        // The coarse solve only gives a start: a looser tolerance saves its last iterations.
        let coarse = match &model.coarse {
            Some(c) => Some(Box::new(StaticSolver::new(
                &c.model,
                NewtonSettings {
                    rtol: settings.rtol.max(COARSE_RTOL),
                    ..settings.clone()
                },
            )?)),
            None => None,
        };
        Ok(StaticSolver {
            settings,
            corr: Corrector::new(model)?,
            r: vec![0.0; n],
            dq: vec![0.0; n],
            trial: vec![0.0; n],
            r_trial: vec![0.0; n],
            scratch: ModelScratch::default(),
            projected_steps: 0,
            inversion_limited: 0,
            coarse,
        })
    }

    /// Total numeric factorizations done by this solver so far.
    pub fn factorizations(&self) -> usize {
        self.corr.factorizations()
    }

    /// The work counters now, to report one solve's own work ([`equilibrium`](Self::equilibrium)).
    fn work_mark(&self) -> WorkMark {
        WorkMark {
            factorizations: self.corr.factorizations(),
            chord_steps: self.corr.counters.chord_steps,
            projected_steps: self.projected_steps,
            inversion_limited: self.inversion_limited,
        }
    }

    /// A converged equilibrium at `u` reached from rest or a warm start (no coarse levels),
    /// with the work done since `mark`.
    fn equilibrium(
        &self,
        mark: WorkMark,
        u: &[f64],
        q: Vec<f64>,
        residual: f64,
        iterations: usize,
        load_steps: usize,
    ) -> Equilibrium {
        Equilibrium {
            q,
            u: u.to_vec(),
            converged: true,
            iterations,
            residual,
            load_steps,
            factorizations: self.corr.factorizations() - mark.factorizations,
            chord_steps: self.corr.counters.chord_steps - mark.chord_steps,
            projected_steps: self.projected_steps - mark.projected_steps,
            inversion_limited_steps: self.inversion_limited - mark.inversion_limited,
            coarse_iterations: 0,
            restarted_from_rest: false,
        }
    }

    /// Solve equilibrium at tensions `u` (N) under the full dead load.
    pub fn solve(&mut self, model: &Model, u: &[f64], start: Start<'_>) -> Result<Equilibrium> {
        if u.len() != model.n_actuators() {
            return Err(Error::InvalidArgument(format!(
                "expected {} tensions, got {}",
                model.n_actuators(),
                u.len()
            )));
        }
        if let Some(bad) = u.iter().position(|x| !x.is_finite()) {
            return Err(Error::InvalidArgument(format!(
                "tension {} is not finite",
                bad + 1
            )));
        }
        let mark = self.work_mark();
        let target = Loads {
            u: u.to_vec(),
            ext: 1.0,
        };
        let mut total_iters = 0;
        if let Start::From { q, u: u0 } = start
            && q.len() == model.n_free
            && u0.len() == u.len()
        {
            {
                let from = Loads {
                    u: u0.to_vec(),
                    ext: 1.0,
                };
                match self.continuation(model, q, &from, &target, &mut total_iters) {
                    Ok((q, residual, steps)) => {
                        return Ok(self.equilibrium(mark, u, q, residual, total_iters, steps));
                    }
                    Err(Error::Interrupted) => return Err(Error::Interrupted),
                    Err(e) => log::debug!("warm start failed ({e}); retrying from rest"),
                }
            }
        }
        if let Some((q, residual, coarse_iterations)) =
            self.solve_from_coarse(model, u, &target, &mut total_iters)?
        {
            return Ok(Equilibrium {
                coarse_iterations,
                restarted_from_rest: matches!(start, Start::From { .. }),
                ..self.equilibrium(mark, u, q, residual, total_iters, 1)
            });
        }
        let rest = Loads {
            u: vec![0.0; u.len()],
            ext: 0.0,
        };
        let q0 = vec![0.0; model.n_free];
        let (q, residual, steps) =
            self.continuation(model, &q0, &rest, &target, &mut total_iters)?;
        Ok(Equilibrium {
            restarted_from_rest: matches!(start, Start::From { .. }),
            ..self.equilibrium(mark, u, q, residual, total_iters, steps)
        })
    }

    /// Nested iteration: the equilibrium at the full load `target` solved on the model's
    /// coarser level (from rest, recursively), carried over to this model and finished by
    /// Newton here. None (and the caller solves from rest) when the model has no coarser
    /// level or either solve fails. Returns (q, residual, coarse iterations).
    fn solve_from_coarse(
        &mut self,
        model: &Model,
        u: &[f64],
        target: &Loads,
        total_iters: &mut usize,
    ) -> Result<Option<(Vec<f64>, f64, usize)>> {
        let (Some(coarse), Some(solver)) = (model.coarse.as_deref(), self.coarse.as_deref_mut())
        else {
            return Ok(None);
        };
        if solver.r.len() != coarse.model.n_free {
            return Ok(None);
        }
        let eq = match solver.solve(&coarse.model, u, Start::Rest) {
            Ok(eq) if eq.converged => eq,
            Ok(_) => return Ok(None),
            Err(Error::NotConverged { .. }) | Err(Error::InvalidState { .. }) => {
                log::debug!("coarse level: no equilibrium at u = {u:?}; solving from rest");
                return Ok(None);
            }
            Err(e) => return Err(e),
        };
        let coarse_iterations = eq.iterations + eq.coarse_iterations;
        let mut q = coarse.prolong(model, &eq.q);
        match self.newton(model, &mut q, target)? {
            StepOutcome::Converged {
                iterations,
                residual,
            } => {
                *total_iters += iterations;
                Ok(Some((q, residual, coarse_iterations)))
            }
            StepOutcome::Collapsed {
                iterations,
                residual,
                why,
            } => {
                *total_iters += iterations;
                Err(Error::NotConverged {
                    message: why,
                    iterations: *total_iters + coarse_iterations,
                    residual,
                })
            }
            StepOutcome::Failed {
                iterations, why, ..
            } => {
                *total_iters += iterations;
                log::debug!(
                    "Newton from the coarse level's solution failed ({why}); solving from rest"
                );
                Ok(None)
            }
        }
    }

    fn continuation(
        &mut self,
        model: &Model,
        q_start: &[f64],
        from: &Loads,
        to: &Loads,
        total_iters: &mut usize,
    ) -> Result<(Vec<f64>, f64, usize)> {
        let mut q = q_start.to_vec();
        let mut s = 0.0f64;
        let mut ds = 1.0f64;
        let mut steps = 0usize;
        let mut last_residual = f64::NAN;
        let mut attempts = 0usize;
        while s < 1.0 {
            attempts += 1;
            if attempts > self.settings.max_load_steps {
                return Err(Error::NotConverged {
                    message: format!(
                        "load stepping exceeded {} steps at load fraction {s:.4}",
                        self.settings.max_load_steps
                    ),
                    iterations: *total_iters,
                    residual: last_residual,
                });
            }
            let s_try = (s + ds).min(1.0);
            let loads = Loads {
                u: from
                    .u
                    .iter()
                    .zip(&to.u)
                    .map(|(a, b)| a + s_try * (b - a))
                    .collect(),
                ext: from.ext + s_try * (to.ext - from.ext),
            };
            let mut q_try = q.clone();
            match self.newton(model, &mut q_try, &loads)? {
                StepOutcome::Converged {
                    iterations,
                    residual,
                } => {
                    *total_iters += iterations;
                    q = q_try;
                    s = s_try;
                    steps += 1;
                    last_residual = residual;
                    if iterations <= 5 {
                        ds = (ds * 2.0).min(1.0);
                    }
                }
                StepOutcome::Collapsed {
                    iterations,
                    residual,
                    why,
                } => {
                    *total_iters += iterations;
                    return Err(Error::NotConverged {
                        message: format!("{why} (at load fraction {s_try:.4})"),
                        iterations: *total_iters,
                        residual,
                    });
                }
                StepOutcome::Failed {
                    iterations,
                    residual,
                    why,
                } => {
                    *total_iters += iterations;
                    last_residual = residual;
                    ds *= 0.5;
                    log::debug!("load step to {s_try:.4} failed ({why}); step now {ds:.3e}");
                    if ds < self.settings.min_load_step {
                        return Err(Error::NotConverged {
                            message: format!(
                                "{why}; load step fell below {} at load fraction {s:.4}",
                                self.settings.min_load_step
                            ),
                            iterations: *total_iters,
                            residual,
                        });
                    }
                }
            }
        }
        Ok((q, last_residual, steps))
    }

    fn newton(&mut self, model: &Model, q: &mut [f64], loads: &Loads) -> Result<StepOutcome> {
        let st = self.settings.clone();
        // Whether the projection is used at all (see [`TangentMode`]).
        let projected = st.tangent != TangentMode::Shifted;
        let mut residual = f64::NAN;
        // Projected mode: the exact tangent is tried first once a full step was taken (the
        // local phase), the projected one otherwise and whenever the exact one is indefinite.
        let mut local = false;
        let floor_step = FLOOR_STEP * model.size();
        for it in 0..st.max_iterations {
            crate::stop::check()?;
            let assembled = if st.tangent == TangentMode::Projected {
                let (k, kproj) = self.corr.tangents_mut();
                model.assemble_projected_into(
                    q,
                    &loads.u,
                    loads.ext,
                    &mut self.r,
                    local.then_some(k),
                    kproj,
                    &mut self.scratch,
                )
            } else {
                model
                    .assemble_into(
                        q,
                        &loads.u,
                        loads.ext,
                        &mut self.r,
                        Some(self.corr.tangent_mut()),
                        &mut self.scratch,
                    )
                    .map(|scale| Assembled {
                        scale,
                        projected_points: 0,
                    })
            };
            let assembled = match assembled {
                Ok(a) => a,
                Err(e) => {
                    return Ok(StepOutcome::Failed {
                        iterations: it,
                        residual,
                        why: e.to_string(),
                    });
                }
            };
            let rnorm = norm(&self.r);
            residual = relative(rnorm, assembled.scale);
            if !residual.is_finite() {
                return Ok(StepOutcome::Failed {
                    iterations: it,
                    residual,
                    why: "non-finite residual".into(),
                });
            }
            log::trace!(
                "Newton iteration {it}: relative residual {residual:.3e}, {} projected points",
                assembled.projected_points
            );
            if residual <= st.rtol {
                return Ok(StepOutcome::Converged {
                    iterations: it,
                    residual,
                });
            }
            let factorized = match st.tangent {
                TangentMode::Shifted => self.corr.factorize_shifted(&model.pattern.diag, false),
                TangentMode::Hybrid => {
                    self.corr.factorize_tangent() || {
                        // Indefinite: the projected tangent (a second assembly) instead of a
                        // shift.
                        if let Err(e) = model.assemble_projected_into(
                            q,
                            &loads.u,
                            loads.ext,
                            &mut self.r,
                            None,
                            self.corr.tangents_mut().1,
                            &mut self.scratch,
                        ) {
                            return Ok(StepOutcome::Failed {
                                iterations: it,
                                residual,
                                why: e.to_string(),
                            });
                        }
                        self.projected_steps += 1;
                        self.corr.factorize_shifted(&model.pattern.diag, true)
                    }
                }
                TangentMode::Projected => {
                    if local && assembled.projected_points == 0 {
                        // The projected tangent is the exact one.
                        self.corr.factorize_shifted(&model.pattern.diag, true)
                    } else if local && self.corr.factorize_tangent() {
                        true
                    } else {
                        if assembled.projected_points > 0 {
                            self.projected_steps += 1;
                        }
                        self.corr.factorize_shifted(&model.pattern.diag, true)
                    }
                }
            };
            if !factorized {
                return Ok(StepOutcome::Failed {
                    iterations: it,
                    residual,
                    why: "tangent could not be factorized even with a large shift".into(),
                });
            }
            for (d, r) in self.dq.iter_mut().zip(&self.r) {
                *d = -r;
            }
            self.corr.factor().solve_in_place(&mut self.dq)?;
            let dq_max = self.dq.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            if dq_max <= floor_step && residual <= FLOOR_RESIDUAL {
                log::debug!(
                    "Newton iteration {it}: at the round-off floor (step {dq_max:.1e} m, relative \
                     residual {residual:.2e} above the tolerance {:.1e}): converged",
                    st.rtol
                );
                return Ok(StepOutcome::Converged {
                    iterations: it,
                    residual,
                });
            }
            let slope: f64 = self.dq.iter().zip(&self.r).map(|(d, r)| d * r).sum();
            let Some(e0) = model.energy(q, &loads.u, loads.ext, &mut self.scratch) else {
                return Ok(StepOutcome::Failed {
                    iterations: it,
                    residual,
                    why: "invalid state".into(),
                });
            };
            // Start the line search inside the valid states: at 0.9 of the step at which the
            // first quadrature point would invert (the energy is infinite there).
            let mut alpha = if projected {
                let a = model.max_step_before_inversion(q, &self.dq, 1.0, &mut self.scratch);
                log::trace!(
                    "Newton iteration {it}: energy {e0:.6e}, slope {slope:.3e}, step to inversion {a:.3e}, |dq|max {dq_max:.3e}"
                );
                if a < 1.0 {
                    self.inversion_limited += 1;
                    0.9 * a
                } else {
                    1.0
                }
            } else {
                1.0
            };
            let mut accepted = false;
            while alpha >= st.min_line_step {
                for ((t, qi), d) in self.trial.iter_mut().zip(q.iter()).zip(&self.dq) {
                    *t = qi + alpha * d;
                }
                if let Some(e1) = model.energy(&self.trial, &loads.u, loads.ext, &mut self.scratch)
                {
                    // Armijo on the energy; where energy differences drown in round-off (tiny
                    // loads, near convergence) a sufficient decrease of the residual norm also
                    // accepts the step.
                    let armijo = e1 <= e0 + 1e-4 * alpha * slope;
                    // Only there: far from equilibrium a residual decrease that raises the
                    // energy can cycle (seen on the soft trunk).
                    // (The shifted solver keeps its old rule, for comparison.)
                    let in_round_off = !projected || e1 - e0 <= ROUND_OFF * e0.abs().max(e1.abs());
                    let ok = armijo
                        || (in_round_off
                            && model
                                .assemble_into(
                                    &self.trial,
                                    &loads.u,
                                    loads.ext,
                                    &mut self.r_trial,
                                    None,
                                    &mut self.scratch,
                                )
                                .is_ok()
                            && norm(&self.r_trial) < (1.0 - 1e-4 * alpha) * rnorm);
                    if ok {
                        accepted = true;
                        break;
                    }
                }
                alpha *= 0.5;
            }
            if !accepted {
                return Ok(match collapsed_segment(model, q) {
                    Some(why) => StepOutcome::Collapsed {
                        iterations: it + 1,
                        residual,
                        why,
                    },
                    None => StepOutcome::Failed {
                        iterations: it + 1,
                        residual,
                        why: "line search found no decrease".into(),
                    },
                });
            }
            log::trace!("Newton iteration {it}: step length {alpha}");
            q.copy_from_slice(&self.trial);
            local = alpha == 1.0;
            if alpha == 1.0
                && let Some(r) = self.chord_steps(model, q, loads, residual)?
            {
                return Ok(StepOutcome::Converged {
                    iterations: it + 1,
                    residual: r,
                });
            }
        }
        // Last check after the final step.
        let scale =
            match model.assemble_into(q, &loads.u, loads.ext, &mut self.r, None, &mut self.scratch)
            {
                Ok(s) => s,
                Err(e) => {
                    return Ok(StepOutcome::Failed {
                        iterations: st.max_iterations,
                        residual,
                        why: e.to_string(),
                    });
                }
            };
        residual = relative(norm(&self.r), scale);
        if residual <= st.rtol {
            return Ok(StepOutcome::Converged {
                iterations: st.max_iterations,
                residual,
            });
        }
        if let Some(why) = collapsed_segment(model, q) {
            return Ok(StepOutcome::Collapsed {
                iterations: st.max_iterations,
                residual,
                why,
            });
        }
        Ok(StepOutcome::Failed {
            iterations: st.max_iterations,
            residual,
            why: format!("no convergence in {} iterations", st.max_iterations),
        })
    }

    /// Chord steps from `q` (just reached by a full Newton step from a point of relative
    /// residual `before`) with the factor of that step ([`Corrector::chord`]), taken only in
    /// the local phase of Newton's method (the Newton step cut the residual at least tenfold);
    /// `q` is left at the iterate of the smallest residual. Returns the residual when
    /// converged.
    fn chord_steps(
        &mut self,
        model: &Model,
        q: &mut [f64],
        loads: &Loads,
        before: f64,
    ) -> Result<Option<f64>> {
        let rtol = self.settings.rtol;
        let Some(rel) = self.corr.residual(model, q, &loads.u, loads.ext, false)? else {
            return Ok(None);
        };
        if rel <= rtol {
            return Ok(Some(rel));
        }
        if rel > CHORD_CONTRACTION * before {
            return Ok(None);
        }
        let progress = self.corr.chord(
            model,
            q,
            &loads.u,
            loads.ext,
            Some(rel),
            ChordRule::at(rtol),
        );
        Ok(match progress? {
            Progress::Converged(r) => Some(r),
            Progress::Improved(_) | Progress::Worse => None,
        })
    }

    /// Relative residual of `q` at tensions `u` under the full dead load.
    pub fn relative_residual(&mut self, model: &Model, q: &[f64], u: &[f64]) -> Result<f64> {
        let scale = model.assemble_into(q, u, 1.0, &mut self.r, None, &mut self.scratch)?;
        Ok(relative(norm(&self.r), scale))
    }
}

/// How far the equilibrium path towards given inputs goes: the answer of
/// [`StaticSolver::load_limit`].
#[derive(Debug, Clone, PartialEq)]
pub struct LoadLimit {
    /// The largest load fraction `s ∈ [0, 1]` at which an equilibrium was found, at the inputs
    /// `s u` under the full dead load; 1 when the whole path was solved.
    pub reached: f64,
    /// The load fraction of the last step that failed, Newton's method from the equilibrium at
    /// [`reached`](Self::reached): at most `reached (1 + tol)`, or at most `tol` when nothing
    /// beyond `u = 0` was reached. None when the whole path was solved.
    pub failed: Option<f64>,
    /// Why that step failed.
    pub why: Option<String>,
    /// The relative tolerance of the search on the load fraction.
    pub tolerance: f64,
    /// The equilibrium at `reached`: its `u` is the highest inputs reached
    /// (`reached` times the requested ones).
    pub equilibrium: Equilibrium,
}

impl LoadLimit {
    /// Whether the whole path, up to the requested inputs, was solved.
    pub fn complete(&self) -> bool {
        self.failed.is_none()
    }

    /// What the search found, in words, for the error of a solve at the requested inputs `u`
    /// of `model` (with a hint at the pressure maximum when a cavity is pressurized).
    pub fn describe(&self, model: &Model, u: &[f64]) -> String {
        let inputs: Vec<String> = (model.actuators.iter().zip(&self.equilibrium.u))
            .map(|(a, x)| format!("{} {x:.6e} {}", a.name(), a.kind().unit()))
            .collect();
        let mut words = format!(
            "the highest input reached in equilibrium on the way from u = 0 is {:.4} of the one \
             requested: {} (Newton's method from there found no equilibrium at {:.4} of it; the \
             load fraction bisected to {} relative)",
            self.reached,
            inputs.join(", "),
            self.failed.unwrap_or(1.0),
            self.tolerance
        );
        let pressurized = (model.actuators.iter().zip(u))
            .any(|(a, &x)| a.kind() == crate::actuation::ActuatorKind::Cavity && x > 0.0);
        if pressurized {
            words.push_str(
                "; a thin wall under pressure control has a pressure maximum, past which no \
                 equilibrium exists",
            );
        }
        words
    }
}

/// A solve of [`StaticSolver::solve_or_limit`] that found no equilibrium: the error (its
/// message saying how far the path from u = 0 went) and that search, None when it found no
/// equilibrium even at u = 0 or did not run (another error).
#[derive(Debug)]
pub struct Unsolved {
    /// The error.
    pub error: Error,
    /// The search for the highest inputs reached.
    pub limit: Option<Box<LoadLimit>>,
}

/// The relative tolerance on the load fraction with which the command line's `solve` and
/// Python's `Scenario.solve` search for the highest inputs reached
/// ([`StaticSolver::solve_or_limit`]).
pub const LOAD_LIMIT_TOL: f64 = 1e-3;

/// Load steps [`StaticSolver::load_limit`] takes at most.
const MAX_LIMIT_STEPS: usize = 1000;

impl StaticSolver {
    /// The equilibrium at `u` from rest ([`solve`](Self::solve)); where there is none, how far
    /// the straight path from u = 0 goes ([`load_limit`](Self::load_limit) to `tol`): its
    /// equilibrium when the search reaches `u` after all, else the solve's
    /// [`Error::NotConverged`] with the search's finding ([`LoadLimit::describe`]) appended to
    /// its message, and the search. The command line's `solve` and Python's `Scenario.solve`
    /// report this error.
    pub fn solve_or_limit(
        &mut self,
        model: &Model,
        u: &[f64],
        tol: f64,
    ) -> std::result::Result<Equilibrium, Unsolved> {
        let unsolved = |error| Unsolved { error, limit: None };
        let (message, iterations, residual) = match self.solve(model, u, Start::Rest) {
            Ok(eq) => return Ok(eq),
            Err(Error::NotConverged {
                message,
                iterations,
                residual,
            }) => (message, iterations, residual),
            Err(e) => return Err(unsolved(e)),
        };
        let limit = match self.load_limit(model, u, tol) {
            Ok(l) if l.complete() => return Ok(l.equilibrium),
            Ok(l) => Some(Box::new(l)),
            Err(Error::Interrupted) => return Err(unsolved(Error::Interrupted)),
            Err(e) => {
                log::debug!("load limit search: {e}");
                None
            }
        };
        let words = match &limit {
            Some(l) => l.describe(model, u),
            None => "no equilibrium was found even at zero actuator inputs (the dead loads \
                     alone)"
                .into(),
        };
        Err(Unsolved {
            error: Error::NotConverged {
                message: format!("{message}; {words}"),
                iterations,
                residual,
            },
            limit,
        })
    }

    /// The highest inputs on the straight path from `u = 0` to `u` that are reached in
    /// equilibrium, under the full dead load: where [`solve`](Self::solve) finds no
    /// equilibrium at `u`, how far towards it one exists. A thin wall under pressure control
    /// has a pressure maximum (a limit point): past it there is no equilibrium, and this
    /// locates it.
    ///
    /// The equilibrium at `u = 0` (the dead loads alone) is solved from rest; from it the load
    /// fraction `s` (inputs `s u`) is continued in steps, each solved by Newton's method from
    /// the last equilibrium: a step that fails is halved, a step that converged in at most 5
    /// iterations doubles the next one, and no step goes past the last failure (it is tried
    /// again from the nearer equilibrium instead): a bisection of the failing step. The search
    /// ends at `s = 1`, or when a failed step is shorter than `tol` times the last
    /// equilibrium's fraction: then `reached` is an equilibrium at `reached · u` and Newton's
    /// method found none at `failed ≤ reached (1 + tol)` from it. (A failure of Newton's method is not
    /// a proof that no equilibrium exists; near a limit point the tangent turns singular and
    /// the failures close in on it from below, so `reached` is a lower bound of the limit.)
    ///
    /// Errors: [`Error::NotConverged`] when there is no equilibrium even at `u = 0`, or after
    /// 1000 steps; [`Error::InvalidArgument`] for a `tol` outside (0, 1) or a wrong `u`;
    /// [`Error::Interrupted`] on a stop request.
    pub fn load_limit(&mut self, model: &Model, u: &[f64], tol: f64) -> Result<LoadLimit> {
        if !(tol > 0.0 && tol < 1.0) {
            return Err(Error::InvalidArgument(format!(
                "load limit: the tolerance must be in (0, 1), got {tol}"
            )));
        }
        let zero = vec![0.0; u.len()];
        let mark = self.work_mark();
        let start = self.solve(model, &zero, Start::Rest)?;
        let mut total_iters = start.iterations;
        let (mut q, mut s, mut residual) = (start.q, 0.0f64, start.residual);
        let (mut ds, mut steps) = (1.0f64, 1usize);
        let mut failed: Option<(f64, String)> = None;
        let mut attempts = 0usize;
        while s < 1.0 {
            attempts += 1;
            if attempts > MAX_LIMIT_STEPS {
                return Err(Error::NotConverged {
                    message: format!(
                        "the load limit search took {MAX_LIMIT_STEPS} steps and stopped at load \
                         fraction {s:.6}"
                    ),
                    iterations: total_iters,
                    residual,
                });
            }
            // Never past the last failure: there the next try starts from a nearer state.
            let s_try = (s + ds).min(failed.as_ref().map_or(1.0, |f| f.0));
            let loads = Loads {
                u: u.iter().map(|x| s_try * x).collect(),
                ext: 1.0,
            };
            let mut q_try = q.clone();
            match self.newton(model, &mut q_try, &loads)? {
                StepOutcome::Converged {
                    iterations,
                    residual: r,
                } => {
                    total_iters += iterations;
                    (q, s, residual) = (q_try, s_try, r);
                    steps += 1;
                    if failed.as_ref().is_some_and(|f| s >= f.0) {
                        failed = None; // passed from nearer
                    }
                    if iterations <= 5 {
                        ds *= 2.0;
                    }
                }
                StepOutcome::Failed {
                    iterations, why, ..
                }
                | StepOutcome::Collapsed {
                    iterations, why, ..
                } => {
                    total_iters += iterations;
                    log::debug!("load limit: no equilibrium at fraction {s_try:.6} ({why})");
                    let close = if s > 0.0 {
                        s_try - s <= tol * s
                    } else {
                        s_try <= tol
                    };
                    failed = Some((s_try, why));
                    if close {
                        break;
                    }
                    ds = 0.5 * (s_try - s);
                }
            }
        }
        let complete = s >= 1.0;
        let reached_u: Vec<f64> = u.iter().map(|x| s * x).collect();
        let (failed, why) = match failed {
            Some((f, w)) if !complete => (Some(f), Some(w)),
            _ => (None, None),
        };
        Ok(LoadLimit {
            reached: s,
            failed,
            why,
            tolerance: tol,
            equilibrium: Equilibrium {
                coarse_iterations: start.coarse_iterations,
                ..self.equilibrium(mark, &reached_u, q, residual, total_iters, steps)
            },
        })
    }
}

/// The relative residual at `q` under `loads`, the residual into `r`; None at an invalid state.
/// A tendon segment shorter than this fraction of its rest length has collapsed: where Newton's
/// method stalls with one, the solve ends with an error naming the tendon and the segment
/// (the tendon's length has a kink there, so no smooth equilibrium exists). The collapses seen
/// on the soft SOFA trunk stall at 1e-10 or less; a solver passing through a transient state on
/// its way to a smooth equilibrium was seen at 1e-3 (the shifted tangent at 0.1 N on c270), so
/// the threshold sits well between.
pub const COLLAPSED_SEGMENT_FRACTION: f64 = 1e-6;

/// Where Newton's method stalls, a tendon segment that has shrunk to (nearly) nothing is the
/// reason: the tendon's length |x_b − x_a| has a kink at zero, so the minimum of the energy
/// sits on the kink, where the residual jumps with the direction of the vanished segment and
/// no smooth equilibrium exists. Physically, the two parts of the robot that the segment
/// joins have met (self-contact), which this model does not resist. That is no failure of
/// the globalization, and load stepping cannot mend it: an error that names the tendon and
/// the segment, instead of a search through ever smaller load steps.
fn collapsed_segment(model: &Model, q: &[f64]) -> Option<String> {
    let x = model.positions(q);
    model
        .actuators
        .iter()
        .filter_map(|a| a.as_tendon())
        .find_map(|t| {
            let (s, now, rest) = t.shortest_segment(&model.mesh.nodes, &x)?;
            (now <= COLLAPSED_SEGMENT_FRACTION * rest).then(|| {
            format!(
                "tendon {}: its segment between points {s} and {} (0-based) shrank to {now:.1e} m \
                 ({rest:.1e} m at rest), so the parts of the robot it joins meet (self-contact, \
                 which the model does not resist) and no smooth equilibrium exists; lower the \
                 tendon's tension",
                t.name,
                s + 1
            )
        })
        })
}
