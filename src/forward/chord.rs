//! One equilibrium per grid point, cheaply: the walk reuses the last point's tangent factor
//! across neighbouring grid points, with the full [`StaticSolver`] as the fallback.
//!
//! At a point `u`, from the walk's predictor, the local corrector of the static solver
//! ([`Corrector`]) takes chord steps `q ← q − K_f⁻¹ r(q; u)` with the factor `K_f` of an
//! earlier point (Anderson-mixed, a residual and a back-solve each), then, while they do not
//! converge, Newton steps without a line search, each followed by chord steps with its fresh
//! factor ([`Corrector::newton`]), at most [`ChordSettings::max_refreshes`] of them. The
//! stopping test is the static solver's (relative residual ≤ [`NewtonSettings::rtol`]), so a
//! chord solution is as accurate as a Newton one.
//!
//! When that fails (Newton stalls, an inverted element, no tangent factorizes), the point is
//! solved by [`StaticSolver::solve`] from the walk's previous equilibrium, which itself falls
//! back to load stepping from rest. A model with a coarser level solves a point far in
//! tension from the previous one (a step of more than [`ChordSettings::far_step`], by default
//! a quarter, of some input's range, as between the vertices of the input box or scattered
//! Sobol points) from rest through that level straight away, without chord steps first.

use crate::error::Result;
use crate::statics::Model;
use crate::statics::corrector::{ChordRule, Corrector, CorrectorCounters, Progress};
use crate::statics::{NewtonSettings, Start, StaticSolver};
use serde::Serialize;

/// The default [`ChordSettings::far_step`]: a step of more than a quarter of some input's
/// range is far.
pub const FAR_STEP: f64 = 0.25;

/// Settings of the walk's corrector (documented defaults in [`Default`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChordSettings {
    /// Newton steps (tangent refreshes) allowed per point after the chord steps with the last
    /// point's factor, before falling back to the static solver. Default 4.
    pub max_refreshes: usize,
    /// On a model with a coarser level, a point whose step from the walk's previous point is
    /// more than this fraction of some input's range is solved from rest through that level,
    /// without chord steps first ([`ChordSolver::solve`]). Default [`FAR_STEP`] (0.25); 0
    /// sends every point of the walk but repeats there (`softreach forward --far-step 0`),
    /// which can pay on a large mesh with scattered inputs, where continuation across their
    /// steps costs more Newton steps than the coarse level's start (measured in
    /// docs/pneumatic.md for the hybrid robot's Sobol cloud). Left out of the settings' JSON
    /// (and so of resume fingerprints) at its default, so that runs begun before it existed
    /// still resume.
    #[serde(skip_serializing_if = "is_default_far_step")]
    pub far_step: f64,
}

/// Whether `f` is the default [`ChordSettings::far_step`] (then left out of the settings'
/// JSON and of the CLI's resume command).
pub fn is_default_far_step(f: &f64) -> bool {
    *f == FAR_STEP
}

impl Default for ChordSettings {
    fn default() -> Self {
        ChordSettings {
            max_refreshes: 4,
            far_step: FAR_STEP,
        }
    }
}

impl ChordSettings {
    /// Check the settings: `far_step` is a fraction in [0, ∞).
    pub fn validate(&self) -> Result<()> {
        if !(self.far_step >= 0.0) {
            return Err(crate::Error::InvalidArgument(format!(
                "the far step (--far-step) must be a fraction >= 0 of the inputs' ranges, got {}",
                self.far_step
            )));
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

/// Per-thread solver: the local corrector (its factor carried from point to point) and the
/// fallback static solver.
#[derive(Debug)]
pub struct ChordSolver {
    newton: NewtonSettings,
    settings: ChordSettings,
    corr: Corrector,
    fallback: StaticSolver,
    /// Work done so far.
    pub counters: SolveCounters,
}

impl ChordSolver {
    /// Prepare a solver for `model` (two numeric factors, the corrector's and the fallback's;
    /// one symbolic analysis, the model's).
    pub fn new(model: &Model, newton: NewtonSettings, settings: ChordSettings) -> Result<Self> {
        settings.validate()?;
        Ok(ChordSolver {
            fallback: StaticSolver::new(model, newton.clone())?,
            corr: Corrector::new(model)?,
            newton,
            settings,
            counters: SolveCounters::default(),
        })
    }

    /// Solve equilibrium at tensions `u` (N). On entry `q` (n_free,) holds the predictor; on
    /// exit the solution (some iterate when the point failed). `previous` is the walk's last
    /// equilibrium `(q, u)`, the fallback's warm start; None solves from rest directly, and
    /// so does a model with a coarser level ([`Model::set_coarse`]) when some tension is more
    /// than a quarter of its range away from `previous` (without trying chord steps first).
    pub fn solve(
        &mut self,
        model: &Model,
        u: &[f64],
        q: &mut [f64],
        previous: Option<(&[f64], &[f64])>,
    ) -> PointOutcome {
        // A model with a coarser level solves a far point from rest through that level
        // faster than by continuation along the long path from the previous point (the 2³
        // seed grid of the 3-tendon trunk: 100 N between neighbours), and faster than chord
        // steps from the previous point, which seldom converge across such a step and cost up
        // to `max_refreshes` factorizations before they give up (the 2^9 vertices of the
        // 9-tendon trunk: 36 of 512 converged that way).
        let far = |u0: &[f64]| {
            model.coarse.is_some()
                && model.actuators.iter().zip(u).zip(u0).any(|((t, a), b)| {
                    (a - b).abs() > self.settings.far_step * (t.upper() - t.lower())
                })
        };
        // The previous equilibrium as a start, unless it is far.
        let near = previous.filter(|&(_, u0)| !far(u0));
        if near.is_some() {
            match self.walk(model, u, q) {
                Ok(out) => return out,
                Err(iters) => {
                    self.counters.iterations += iters;
                    log::debug!("chord failed at u = {u:?} after {iters} iterations; Newton");
                }
            }
        }
        let start = match near {
            Some((q0, u0)) => Start::From { q: q0, u: u0 },
            None => Start::Rest,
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

    /// The corrector from the predictor in `q`: chord steps with the factor at hand, then
    /// Newton steps. Ok: converged (q updated). Err(linear solves): give up.
    fn walk(
        &mut self,
        model: &Model,
        u: &[f64],
        q: &mut [f64],
    ) -> std::result::Result<PointOutcome, usize> {
        let rtol = self.newton.rtol;
        let rule = ChordRule::at(rtol);
        let c0 = self.corr.counters;
        let mut solved = match self.corr.chord(model, q, u, 1.0, None, rule) {
            Ok(Progress::Converged(r)) => Some(r),
            Ok(_) => None,
            Err(_) => return Err(self.count(c0)),
        };
        if solved.is_none() {
            solved = match self
                .corr
                .newton(model, q, u, rtol, self.settings.max_refreshes, rule)
            {
                Ok(c) => c.map(|c| c.residual),
                Err(_) => None,
            };
        }
        let iterations = self.count(c0);
        match solved {
            Some(residual) => {
                self.counters.iterations += iterations;
                Ok(PointOutcome {
                    kind: SolveKind::Chord,
                    iterations,
                    residual,
                })
            }
            None => Err(iterations),
        }
    }

    /// The corrector's work since `c0` added to the counters (its linear solves, the chord
    /// and Newton steps, are returned and left to the caller).
    fn count(&mut self, c0: CorrectorCounters) -> usize {
        let c = self.corr.counters;
        self.counters.factorizations += c.factorizations - c0.factorizations;
        self.counters.residual_assemblies += c.residuals - c0.residuals;
        self.counters.tangent_assemblies += c.tangents - c0.tangents;
        (c.chord_steps - c0.chord_steps) + (c.newton_steps - c0.newton_steps)
    }
}
