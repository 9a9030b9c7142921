//! The local corrector: from a predictor near an equilibrium, chord steps with the factor at
//! hand and Newton steps without a line search, until the residual meets its tolerance or
//! progress stalls.
//!
//! It is the local half of the one equilibrium engine; [`StaticSolver`] is the global half
//! (line search, projected tangents, load stepping, the coarse start), and it uses this
//! corrector for its own chord steps. Every path that continues equilibria goes through the
//! two:
//! - [`StaticSolver::solve`]: Newton with a line search, each full step followed by
//!   [`Corrector::chord`];
//! - the reduced ray solver's trials (`nlp::reduced`): its predictors, then
//!   [`Corrector::chord`] with the base point's factor and [`Corrector::newton`], then
//!   [`StaticSolver::solve`] where those stall;
//! - the forward method's walk (`forward::chord`): [`Corrector::chord`] with the last point's
//!   factor, [`Corrector::newton`], then [`StaticSolver::solve`].
//!
//! A chord step solves with a factor of some earlier tangent, `Δq = −F⁻¹ r(q)`, and Anderson
//! mixing ([`Anderson`]) accelerates the steps; it costs a residual and a back-solve, against
//! an assembly of the tangent and a factorization for a Newton step (about a fourteenth of one
//! on the default trunk). A Newton step here is `Δq = −K(q)⁻¹ r(q)` with the exact tangent, or
//! where that is indefinite the tangent with every quadrature point's material part projected
//! onto the positive semidefinite matrices ([`FeModel::assemble_projected_into`]).
//!
//! [`StaticSolver`]: super::StaticSolver
//! [`StaticSolver::solve`]: super::StaticSolver::solve

use super::anderson::{self, Anderson};
use super::linear::SparseCholesky;
use super::model::Model;
use crate::error::{Error, Result};
use crate::fem::model::{FeModel, ModelScratch, norm};

/// Most chord steps in one [`Corrector::chord`] (Anderson mixing keeps [`anderson::DEPTH`]
/// differences). Measured on the 3-tendon trunk's first great circle (one thread, the reduced
/// solver's trials): depth 6 and 20 steps, 274 factorizations and 33.3 s against 394 and 41.1 s
/// with plain chord steps; depth 4 / 15 and 8 / 30 within 2 % of that. With the mixing also
/// after each Newton step: 181 factorizations, 28.7 s.
pub const MAX_CHORD_STEPS: usize = 20;

/// When a chord iteration counts as converged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChordRule {
    /// Converged as soon as the relative residual is at most this.
    pub target: f64,
    /// Converged, when the steps stop making progress (round-off), if the smallest relative
    /// residual reached is at most this (`accept ≥ target`).
    pub accept: f64,
}

impl ChordRule {
    /// Converged at `rtol` (the static solver's rule).
    pub fn at(rtol: f64) -> ChordRule {
        ChordRule {
            target: rtol,
            accept: rtol,
        }
    }

    /// Converged a thousand times below `rtol`, or within `rtol` where the steps stop making
    /// progress. Chord steps are cheap: derivatives and φ at such a point are then as accurate
    /// as after Newton's quadratic last step (the ray solvers' rule).
    pub fn below(rtol: f64) -> ChordRule {
        ChordRule {
            target: 1e-3 * rtol,
            accept: rtol,
        }
    }
}

/// How a chord iteration ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Progress {
    /// Converged by its [`ChordRule`], at this relative residual; `q` holds the solution.
    Converged(f64),
    /// Not converged, but the residual fell to this; `q` holds the iterate of the smallest
    /// residual.
    Improved(f64),
    /// The residual did not fall (or the iterate became invalid); `q` is unchanged.
    Worse,
}

/// A solution found by [`Corrector::newton`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Corrected {
    /// Relative residual at the solution.
    pub residual: f64,
    /// Whether [`Corrector::tangent`] holds the tangent at the solution (converged right
    /// after an assembly of the tangent, not after chord steps).
    pub tangent: bool,
}

/// Work done by a [`Corrector`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct CorrectorCounters {
    /// Residual assemblies without the tangent.
    pub residuals: usize,
    /// Assemblies of residual and tangent.
    pub tangents: usize,
    /// Numeric factorizations.
    pub factorizations: usize,
    /// Factorizations of the projected tangent (the exact one was indefinite).
    pub projected: usize,
    /// Chord steps.
    pub chord_steps: usize,
    /// Newton steps.
    pub newton_steps: usize,
}

/// The smallest relative diagonal shift [`Corrector::factorize_shifted`] tries.
pub const MIN_SHIFT: f64 = 1e-8;

/// The largest relative diagonal shift [`Corrector::factorize_shifted`] tries (the tangent
/// is then dominated by its diagonal).
pub const MAX_SHIFT: f64 = 1e4;

/// The local corrector for one model: a factorization workspace and vectors, allocated once.
#[derive(Debug)]
pub struct Corrector {
    chol: SparseCholesky,
    /// Whether `chol` holds a usable factor.
    factored: bool,
    k: Vec<f64>,
    // The projected and the shifted tangent, allocated at their first use.
    kproj: Vec<f64>,
    kshift: Vec<f64>,
    /// The last shift `τ` that factorized the exact (0) and the projected (1) tangent, 0 for
    /// none yet: [`factorize_shifted`](Self::factorize_shifted) starts its next search a
    /// decade below it.
    last_shift: [f64; 2],
    r: Vec<f64>,
    d: Vec<f64>,
    iterate: Vec<f64>,
    mix: Anderson,
    scratch: ModelScratch,
    /// Work done so far.
    pub counters: CorrectorCounters,
}

impl Corrector {
    /// Prepare a corrector for `model` (its numeric factor; the symbolic analysis is the
    /// model's, [`Model::cholesky`]).
    pub fn new(model: &Model) -> Result<Corrector> {
        let n = model.n_free;
        let nnz = model.pattern.nnz();
        Ok(Corrector {
            chol: model.cholesky()?,
            factored: false,
            k: vec![0.0; nnz],
            kproj: Vec::new(),
            kshift: Vec::new(),
            last_shift: [0.0; 2],
            r: vec![0.0; n],
            d: vec![0.0; n],
            iterate: vec![0.0; n],
            mix: Anderson::new(n, anderson::DEPTH),
            scratch: ModelScratch::default(),
            counters: CorrectorCounters::default(),
        })
    }

    /// The factorization workspace (its factor, when [`has_factor`](Self::has_factor), is of
    /// the last tangent factorized here).
    pub fn factor(&mut self) -> &mut SparseCholesky {
        &mut self.chol
    }

    /// Whether the workspace holds a usable factor.
    pub fn has_factor(&self) -> bool {
        self.factored
    }

    /// The tangent (lower triangle, [`FeModel::pattern`] order) of the last
    /// [`residual`](Self::residual) call that asked for it.
    pub fn tangent(&self) -> &[f64] {
        &self.k
    }

    /// The tangent's values, for a caller that assembles it itself.
    pub fn tangent_mut(&mut self) -> &mut [f64] {
        &mut self.k
    }

    /// The exact and the projected tangent's values, for a caller that assembles them itself
    /// ([`FeModel::assemble_projected_into`]).
    pub fn tangents_mut(&mut self) -> (&mut [f64], &mut [f64]) {
        if self.kproj.len() != self.k.len() {
            self.kproj = vec![0.0; self.k.len()];
        }
        (&mut self.k, &mut self.kproj)
    }

    /// Factorize the exact tangent (`projected` false) or the projected one, shifting its
    /// diagonal (`τ · max(|K_ii|, 10⁻⁶ max_j |K_jj|)`) until it factorizes where it is not
    /// positive definite: τ = [`MIN_SHIFT`], ×10 … up to [`MAX_SHIFT`], or, once a shift has
    /// factorized this kind of tangent here, from a decade below that shift (as Ipopt's
    /// inertia correction starts from its last δ): the tangents of one solve, and of
    /// neighbouring solves, need similar shifts, and each failed try is a whole numeric
    /// factorization. The projected tangent is positive semidefinite, so it needs a shift
    /// only where it is singular. `diag`: the positions of the diagonal in the pattern
    /// ([`crate::fem::assembly::Pattern::diag`]). False when no shift helps.
    pub fn factorize_shifted(&mut self, diag: &[usize], projected: bool) -> bool {
        let k = if projected { &self.kproj } else { &self.k };
        self.counters.factorizations += 1;
        self.factored = self.chol.factorize(k);
        if self.factored {
            return true;
        }
        let dmax = diag
            .iter()
            .map(|&s| k[s].abs())
            .fold(0.0, f64::max)
            .max(f64::MIN_POSITIVE);
        if self.kshift.len() != k.len() {
            self.kshift = vec![0.0; k.len()];
        }
        let last = &mut self.last_shift[usize::from(projected)];
        let mut tau = if *last > 0.0 {
            (0.1 * *last).max(MIN_SHIFT)
        } else {
            MIN_SHIFT
        };
        while tau <= MAX_SHIFT {
            self.kshift.copy_from_slice(k);
            for &s in diag {
                self.kshift[s] += tau * k[s].abs().max(1e-6 * dmax);
            }
            self.counters.factorizations += 1;
            if self.chol.factorize(&self.kshift) {
                log::debug!(
                    "indefinite tangent ({} unknowns): factorized with diagonal shift {tau:.1e}",
                    self.r.len()
                );
                *last = tau;
                self.factored = true;
                return true;
            }
            tau *= 10.0;
        }
        self.factored = false;
        false
    }

    /// Numeric factorizations done by this corrector's workspace so far.
    pub fn factorizations(&self) -> usize {
        self.chol.factorizations
    }

    /// Factorize the tangent in [`tangent`](Self::tangent) as it is (no projection); false
    /// when it is not positive definite.
    pub fn factorize_tangent(&mut self) -> bool {
        self.counters.factorizations += 1;
        self.factored = self.chol.factorize(&self.k);
        self.factored
    }

    /// Relative residual `‖r‖ / scale` at `q` under tensions `u` and the fraction `ext` of the
    /// dead load, the residual kept for the next step, and with
    /// `tangent` the tangent too ([`tangent`](Self::tangent)). None at an invalid state
    /// (an inverted element, non-finite values).
    pub fn residual(
        &mut self,
        model: &FeModel,
        q: &[f64],
        u: &[f64],
        ext: f64,
        tangent: bool,
    ) -> Result<Option<f64>> {
        let k = if tangent {
            self.counters.tangents += 1;
            Some(&mut self.k[..])
        } else {
            self.counters.residuals += 1;
            None
        };
        let scale = match model.assemble_into(q, u, ext, &mut self.r, k, &mut self.scratch) {
            Ok(s) => s,
            Err(Error::InvalidState { .. }) => return Ok(None),
            Err(e) => return Err(e),
        };
        let rel = relative(norm(&self.r), scale);
        Ok(rel.is_finite().then_some(rel))
    }

    /// Factorize the tangent of the last [`residual`](Self::residual) call with `tangent`
    /// (assembled at `q`), or where it is not positive definite the projected tangent at `q`
    /// (a second assembly; the tendons' terms kept exact). Its step is then a descent
    /// direction of the energy. False when neither factorizes, or `q` is invalid.
    pub fn factorize(&mut self, model: &FeModel, q: &[f64], u: &[f64], ext: f64) -> Result<bool> {
        self.counters.factorizations += 1;
        self.factored = self.chol.factorize(&self.k);
        if self.factored {
            return Ok(true);
        }
        if self.kproj.len() != self.k.len() {
            self.kproj = vec![0.0; self.k.len()];
        }
        match model.assemble_projected_into(
            q,
            u,
            ext,
            &mut self.r,
            None,
            &mut self.kproj,
            &mut self.scratch,
        ) {
            Ok(_) => {}
            Err(Error::InvalidState { .. }) => return Ok(false),
            Err(e) => return Err(e),
        }
        self.counters.factorizations += 1;
        self.counters.projected += 1;
        self.factored = self.chol.factorize(&self.kproj);
        Ok(self.factored)
    }

    /// Chord steps from `q` with the factor at hand, accelerated by Anderson mixing: a
    /// residual and a back-solve each, at most [`MAX_CHORD_STEPS`], and
    /// [`anderson::STALL`] in a row without a new smallest residual end them (mixed iterates
    /// do not fall monotonically). `first` is the relative residual at `q` when the last
    /// [`residual`](Self::residual) call was at `q` (its residual is then reused); None
    /// evaluates it. On return `q` holds the iterate of the smallest residual.
    pub fn chord(
        &mut self,
        model: &FeModel,
        q: &mut [f64],
        u: &[f64],
        ext: f64,
        first: Option<f64>,
        rule: ChordRule,
    ) -> Result<Progress> {
        let first = match first {
            Some(r) => r,
            None => match self.residual(model, q, u, ext, false)? {
                Some(r) => r,
                None => return Ok(Progress::Worse),
            },
        };
        if first <= rule.target {
            return Ok(Progress::Converged(first));
        }
        if !self.factored {
            return Ok(Progress::Worse);
        }
        self.mix.reset();
        self.iterate.copy_from_slice(q);
        let mut best = first;
        let mut since_best = 0;
        for _ in 0..MAX_CHORD_STEPS {
            for (d, r) in self.d.iter_mut().zip(&self.r) {
                *d = -r;
            }
            self.chol.approximate_solve(&mut self.d)?;
            self.mix.step(&mut self.iterate, &self.d);
            self.counters.chord_steps += 1;
            let iterate = std::mem::take(&mut self.iterate);
            let next = self.residual(model, &iterate, u, ext, false);
            self.iterate = iterate;
            let Some(next) = next? else {
                break;
            };
            log::trace!("chord step: relative residual {next:.3e}");
            if next < best {
                best = next;
                q.copy_from_slice(&self.iterate);
                since_best = 0;
                if next <= rule.target {
                    return Ok(Progress::Converged(next));
                }
            } else {
                since_best += 1;
                if since_best == anderson::STALL {
                    break;
                }
            }
        }
        Ok(if best <= rule.accept {
            Progress::Converged(best)
        } else if best < first {
            Progress::Improved(best)
        } else {
            Progress::Worse
        })
    }

    /// Newton from `q` under tensions `u` (full dead load) without a line search: at most
    /// `max_steps` steps, each followed by chord steps with its fresh factor ([`chord`] by
    /// `rule`), Newton going on from their best iterate. Converged when the residual is at
    /// most `rtol` after an assembly, or by `rule` after chord steps. None when the residual
    /// does not at least halve from one Newton step to the next (a predictor too far for
    /// Newton's quadratic phase), the state becomes invalid or no tangent factorizes; `q` is
    /// then left at some iterate.
    ///
    /// [`chord`]: Self::chord
    pub fn newton(
        &mut self,
        model: &FeModel,
        q: &mut [f64],
        u: &[f64],
        rtol: f64,
        max_steps: usize,
        rule: ChordRule,
    ) -> Result<Option<Corrected>> {
        let mut prev = f64::INFINITY;
        for it in 0..=max_steps {
            crate::stop::check()?;
            let Some(rel) = self.residual(model, q, u, 1.0, true)? else {
                log::trace!("Newton from the predictor: invalid point at iteration {it}");
                return Ok(None);
            };
            if rel <= rtol {
                return Ok(Some(Corrected {
                    residual: rel,
                    tangent: true,
                }));
            }
            // Newton converges quadratically from a good predictor: give up on a slow start.
            if it == max_steps || (it > 0 && rel > 0.5 * prev) {
                log::trace!(
                    "Newton from the predictor stalls: iteration {it}, residual {rel:.2e} after {prev:.2e}"
                );
                return Ok(None);
            }
            prev = rel;
            if !self.factorize(model, q, u, 1.0)? {
                log::trace!("Newton from the predictor: no tangent factorizes at iteration {it}");
                return Ok(None);
            }
            self.counters.newton_steps += 1;
            for (d, r) in self.d.iter_mut().zip(&self.r) {
                *d = -r;
            }
            self.chol.solve_in_place(&mut self.d)?;
            for (qi, d) in q.iter_mut().zip(&self.d) {
                *qi += d;
            }
            // The fresh factor drives chord steps from here; Newton goes on from their best
            // iterate (here, when they made no progress).
            if let Progress::Converged(residual) = self.chord(model, q, u, 1.0, None, rule)? {
                return Ok(Some(Corrected {
                    residual,
                    tangent: false,
                }));
            }
        }
        Ok(None)
    }
}

/// `‖r‖ / scale`, 0 for a zero residual.
pub(crate) fn relative(rnorm: f64, scale: f64) -> f64 {
    if rnorm == 0.0 {
        0.0
    } else {
        rnorm / scale.max(f64::MIN_POSITIVE)
    }
}
