//! One equilibrium per grid point, cheaply: chord (modified Newton) iterations that reuse one
//! tangent factorization across neighbouring grid points, with the full [`StaticSolver`] as the
//! fallback.
//!
//! At a point `u` the iteration is `q ← q − K_f⁻¹ r(q; u)`, where `K_f` is the tangent
//! factorized at some earlier iterate (usually of an earlier grid point). It contracts linearly
//! with rate `ρ ≈ ‖I − K_f⁻¹ K(q; u)‖`, small while the grid points are close to the one where
//! `K_f` was formed. Each iteration costs one residual-only assembly and one pair of triangular
//! solves; a tangent assembly plus a factorization costs about fifteen of those on the default
//! trunk, so the tangent is refreshed only when the measured contraction
//! `‖r_{k+1}‖ / ‖r_k‖` exceeds [`ChordSettings::max_contraction`] or a step increases the
//! residual. The stopping test is the plain Newton solver's (relative residual ≤
//! [`NewtonSettings::rtol`]), so a chord solution is as accurate as a Newton one.
//!
//! When the chord iteration fails (no decrease with a fresh tangent, an inverted element, an
//! indefinite tangent, too many iterations), the point is solved by [`StaticSolver::solve`] from
//! the walk's previous equilibrium, which itself falls back to load stepping from rest.

use crate::error::Result;
use crate::fem::model::{ModelScratch, norm};
use crate::statics::Model;
use crate::statics::linear::SparseCholesky;
use crate::statics::{NewtonSettings, Start, StaticSolver};
use serde::Serialize;

/// A tension step larger than this fraction of a tendon's range is "far" (see
/// [`ChordSolver::solve`]).
const FAR_STEP: f64 = 0.25;

/// Settings of the chord iteration (documented defaults in [`Default`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChordSettings {
    /// Keep the factor whatever the cost estimate while one iteration reduces the residual
    /// (in the `K_f⁻¹` norm) at least by this factor. Default 0.25.
    pub max_contraction: f64,
    /// Cost of a tangent refresh (assembly + factorization) in chord iterations (residual +
    /// triangular solves): with a poorer contraction θ the factor is refreshed when the
    /// iterations still needed, `ln(rel / rtol) / ln(1/θ)`, exceed it. A fixed number (not a
    /// timing) so that the work, and so the output, is reproducible. Default 10 (measured on
    /// the default trunk: assembly 5.7 ms + Cholesky 2.8 ms vs residual 0.41 ms + solve
    /// 0.3 ms, about 12).
    pub refresh_cost: f64,
    /// Chord iterations allowed per point before falling back to Newton. Default 25.
    pub max_iterations: usize,
    /// Tangent refreshes allowed per point before falling back to Newton. Default 4.
    pub max_refreshes: usize,
}

impl Default for ChordSettings {
    fn default() -> Self {
        ChordSettings {
            max_contraction: 0.25,
            refresh_cost: 10.0,
            max_iterations: 25,
            max_refreshes: 4,
        }
    }
}

impl ChordSettings {
    /// Check the settings.
    pub fn validate(&self) -> Result<()> {
        if !(self.max_contraction > 0.0 && self.max_contraction < 1.0) {
            return Err(crate::Error::Usage(
                "chord settings: max_contraction must be in (0, 1)".into(),
            ));
        }
        if self.max_iterations == 0 {
            return Err(crate::Error::Usage(
                "chord settings: max_iterations must be at least 1".into(),
            ));
        }
        Ok(())
    }
}

/// How a point was solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SolveKind {
    /// Chord iterations from the predictor.
    Chord,
    /// Full Newton from the walk's previous equilibrium (chord failed).
    Newton,
    /// Newton with load stepping from rest (first point of a block, or the warm start failed).
    Rest,
    /// No equilibrium found.
    Failed,
}

impl SolveKind {
    /// CSV name.
    pub fn as_str(self) -> &'static str {
        match self {
            SolveKind::Chord => "chord",
            SolveKind::Newton => "newton",
            SolveKind::Rest => "rest",
            SolveKind::Failed => "failed",
        }
    }
}

/// Work counters (deterministic: they depend only on the walk).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct SolveCounters {
    /// Linear solves with a factorized tangent: chord iterations plus fallback Newton
    /// iterations.
    pub iterations: usize,
    /// Numeric factorizations (chord refreshes plus the fallback solver's).
    pub factorizations: usize,
    /// Residual-only assemblies of the chord iteration.
    pub residual_assemblies: usize,
    /// Tangent assemblies of the chord iteration (the fallback's are not counted here).
    pub tangent_assemblies: usize,
    /// Points solved by the fallback Newton from the previous equilibrium.
    pub newton_fallbacks: usize,
    /// Points solved from rest.
    pub rest_solves: usize,
    /// Points without an equilibrium.
    pub failures: usize,
}

impl SolveCounters {
    /// Sum of two sets of counters.
    pub fn add(&mut self, o: &SolveCounters) {
        self.iterations += o.iterations;
        self.factorizations += o.factorizations;
        self.residual_assemblies += o.residual_assemblies;
        self.tangent_assemblies += o.tangent_assemblies;
        self.newton_fallbacks += o.newton_fallbacks;
        self.rest_solves += o.rest_solves;
        self.failures += o.failures;
    }
}

/// The outcome of one point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointOutcome {
    /// How it was solved.
    pub kind: SolveKind,
    /// Linear solves spent on this point.
    pub iterations: usize,
    /// Final relative residual (NaN when unknown).
    pub residual: f64,
}

/// Per-thread solver: a chord factorization, buffers and the fallback Newton solver.
#[derive(Debug)]
pub struct ChordSolver {
    newton: NewtonSettings,
    settings: ChordSettings,
    chol: SparseCholesky,
    have_factor: bool,
    k: Vec<f64>,
    r: Vec<f64>,
    dq: Vec<f64>,
    trial: Vec<f64>,
    scratch: ModelScratch,
    fallback: StaticSolver,
    /// Work done so far.
    pub counters: SolveCounters,
}

impl ChordSolver {
    /// Prepare a solver for `model` (two symbolic analyses: the chord's and the fallback's).
    pub fn new(model: &Model, newton: NewtonSettings, settings: ChordSettings) -> Result<Self> {
        settings.validate()?;
        let n = model.n_free;
        Ok(ChordSolver {
            fallback: StaticSolver::new(model, newton.clone())?,
            newton,
            settings,
            chol: model.cholesky()?,
            have_factor: false,
            k: vec![0.0; model.pattern.nnz()],
            r: vec![0.0; n],
            dq: vec![0.0; n],
            trial: vec![0.0; n],
            scratch: ModelScratch::default(),
            counters: SolveCounters::default(),
        })
    }

    /// Solve equilibrium at tensions `u` (N). On entry `q` (n_free,) holds the predictor; on
    /// exit the solution (unchanged when the point failed). `previous` is the walk's last
    /// equilibrium `(q, u)`, the fallback's warm start; None solves from rest directly, and
    /// so does a model with a coarser level ([`Model::set_coarse`]) when some tension is more
    /// than a quarter of its range away from `previous`.
    pub fn solve(
        &mut self,
        model: &Model,
        u: &[f64],
        q: &mut [f64],
        previous: Option<(&[f64], &[f64])>,
    ) -> PointOutcome {
        if previous.is_some() {
            match self.chord(model, u, q) {
                Ok(out) => return out,
                Err(iters) => {
                    self.counters.iterations += iters;
                    log::debug!("chord failed at u = {u:?} after {iters} iterations; Newton");
                }
            }
        }
        // A model with a coarser level solves a far point from rest through that level
        // faster than by continuation along the long path from the previous point (the 2³
        // seed grid of the 3-tendon trunk: 100 N between neighbours).
        let far =
            |u0: &[f64]| {
                model.coarse.is_some()
                    && model.tendons.iter().zip(u).zip(u0).any(|((t, a), b)| {
                        (a - b).abs() > FAR_STEP * (t.max_tension - t.min_tension)
                    })
            };
        let start = match previous {
            Some((q0, u0)) if !far(u0) => Start::From { q: q0, u: u0 },
            _ => Start::Rest,
        };
        match self.fallback.solve(model, u, start) {
            Ok(eq) => {
                q.copy_from_slice(&eq.q);
                self.counters.iterations += eq.iterations;
                self.counters.factorizations += eq.factorizations;
                let kind = if matches!(start, Start::Rest) || eq.restarted_from_rest {
                    self.counters.rest_solves += 1;
                    SolveKind::Rest
                } else {
                    self.counters.newton_fallbacks += 1;
                    SolveKind::Newton
                };
                PointOutcome {
                    kind,
                    iterations: eq.iterations,
                    residual: eq.residual,
                }
            }
            Err(e) => {
                // Interrupted: the caller abandons the point (it watches the same flag).
                if !matches!(e, crate::Error::Interrupted) {
                    log::warn!("no equilibrium at u = {u:?}: {e}");
                }
                self.counters.failures += 1;
                let (iterations, residual) = match e {
                    crate::Error::NotConverged {
                        iterations,
                        residual,
                        ..
                    } => (iterations, residual),
                    _ => (0, f64::NAN),
                };
                self.counters.iterations += iterations;
                PointOutcome {
                    kind: SolveKind::Failed,
                    iterations,
                    residual,
                }
            }
        }
    }

    /// Residual at `q` into `self.r`, optionally with the tangent into `self.k`: (‖r‖, relative).
    fn evaluate(
        &mut self,
        model: &Model,
        q: &[f64],
        u: &[f64],
        tangent: bool,
    ) -> Option<(f64, f64)> {
        let k = if tangent {
            self.counters.tangent_assemblies += 1;
            Some(self.k.as_mut_slice())
        } else {
            self.counters.residual_assemblies += 1;
            None
        };
        let scale = model
            .assemble_into(q, u, 1.0, &mut self.r, k, &mut self.scratch)
            .ok()?;
        let rn = norm(&self.r);
        let rel = if rn == 0.0 {
            0.0
        } else {
            rn / scale.max(f64::MIN_POSITIVE)
        };
        rel.is_finite().then_some((rn, rel))
    }

    /// Tangent at `q` (residual refreshed too) and its factorization. False when the tangent
    /// is not positive definite or the state is invalid.
    fn refresh(&mut self, model: &Model, q: &[f64], u: &[f64]) -> Option<(f64, f64)> {
        let res = self.evaluate(model, q, u, true)?;
        self.counters.factorizations += 1;
        self.have_factor = self.chol.factorize(&self.k);
        self.have_factor.then_some(res)
    }

    /// `dq = −K_f⁻¹ r` from `self.r` into `self.dq`; returns `η = sqrt(rᵀ K_f⁻¹ r)`, the
    /// residual in the norm in which the chord iteration contracts monotonically (its
    /// iteration matrix `I − K K_f⁻¹` is self-adjoint there), or None without a factor.
    fn step(&mut self) -> Option<f64> {
        for (d, r) in self.dq.iter_mut().zip(&self.r) {
            *d = -r;
        }
        self.chol.solve_in_place(&mut self.dq).ok()?;
        let rr: f64 = self.dq.iter().zip(&self.r).map(|(d, r)| -d * r).sum();
        (rr.is_finite()).then(|| rr.max(0.0).sqrt())
    }

    /// The chord iteration. Ok: converged (q updated). Err(iterations): give up; q is left at
    /// some iterate, which the caller does not use.
    fn chord(
        &mut self,
        model: &Model,
        u: &[f64],
        q: &mut [f64],
    ) -> std::result::Result<PointOutcome, usize> {
        let rtol = self.newton.rtol;
        let rho = self.settings.max_contraction;
        let mut iters = 0usize;
        let mut refreshes = 0usize;
        let Some((_, mut rel)) = self.evaluate(model, q, u, false) else {
            return Err(0);
        };
        // Whether the factor was formed at the current iterate (then a failed step is final).
        let mut fresh = false;
        let mut eta = if self.have_factor { self.step() } else { None };
        loop {
            if rel <= rtol {
                self.counters.iterations += iters;
                return Ok(PointOutcome {
                    kind: SolveKind::Chord,
                    iterations: iters,
                    residual: rel,
                });
            }
            if iters >= self.settings.max_iterations || crate::stop::requested() {
                return Err(iters);
            }
            let Some(eta0) = eta else {
                // No usable factor at this iterate: form the tangent here.
                if fresh || refreshes >= self.settings.max_refreshes {
                    return Err(iters);
                }
                refreshes += 1;
                let Some((_, r1)) = self.refresh(model, q, u) else {
                    return Err(iters);
                };
                rel = r1;
                fresh = true;
                eta = self.step();
                continue;
            };
            for ((t, qi), d) in self.trial.iter_mut().zip(q.iter()).zip(&self.dq) {
                *t = qi + d;
            }
            iters += 1;
            let trial = std::mem::take(&mut self.trial);
            let next = self.evaluate(model, &trial, u, false);
            self.trial = trial;
            let Some((_, rel1)) = next else {
                // Invalid state (an inverted element): retry from q with a fresh tangent.
                eta = None;
                continue;
            };
            if rel1 <= rtol {
                q.copy_from_slice(&self.trial);
                rel = rel1;
                continue;
            }
            let eta1 = self.step();
            if let Some(e1) = eta1.filter(|&e1| e1 < eta0) {
                q.copy_from_slice(&self.trial);
                rel = rel1;
                fresh = false;
                eta = Some(e1);
                // Keep the factor while the iterations still needed at the measured
                // contraction θ cost less than a refresh; else refresh it at q.
                let theta = e1 / eta0;
                let needed = (rel1 / rtol).ln() / (1.0 / theta).ln();
                if theta > rho && needed > self.settings.refresh_cost {
                    eta = None;
                }
            } else {
                // No decrease: reject the step and refresh at q (self.r and self.dq hold the
                // rejected trial's values; the refresh recomputes them at q).
                eta = None;
            }
        }
    }
}
