//! The reduced map `u ↦ q(u)`: equilibrium by Newton from a base point, and the exact first
//! and second derivatives of the effector position through the implicit function theorem.
//!
//! At an equilibrium `r(q, u) = f_int(q) + Σ_k u_k ∇L_k(q) − f_ext = 0` with tangent
//! `K = ∂r/∂q` (symmetric positive definite at a stable equilibrium):
//! - sensitivities `S = dq/du = −K⁻¹ G`, `G = [∇L_1 … ∇L_n]` (n_u back-solves with the factor
//!   of K), so `J = dp_E/du = C S`;
//! - for an objective `f(q)` the reduced gradient is `∇φ = Gᵀ μ` with the adjoint
//!   `μ = −K⁻¹ ∇f`, and the reduced Hessian is exactly
//!   `∇²φ = Sᵀ (∇²f + R[μ]) S + Sᵀ B + Bᵀ S`, where `R[μ] = ∇²_qq (μᵀ r)` (the material's third
//!   derivative contracted with μ plus `u_k ∇³L_k[μ]`) and `B = [∇²L_1 μ … ∇²L_n μ]`
//!   (the second derivative of the Lagrangian `f + μᵀ r` along `(S, I)`; `r` is linear in u).
//!
//! Trial points are solved from the current base point with the first-order predictor
//! `q_base + S (u − u_base)`, plus the exact second-order term of the path `½ q''[d, d]`
//! (see `second_order_term`) or bent by the path's curvature when earlier base points lie on
//! the same line in tension space (see `curved_predictor`; a sweep walking along an edge of
//! the tension box), whichever leaves the smallest residual, then the static solver's local
//! corrector ([`Corrector`]): chord steps with the base's factor and full Newton steps. When
//! Newton does not converge quickly (typically its tangent at the predictor is indefinite: a
//! 15 N step along an edge of the tension box at full tension on the 3-tendon trunk), the step
//! is taken in two halves, each from its own predictor (the midpoint's sensitivities from
//! Newton's last factor there). Only when that fails too, or when a known equilibrium (an
//! anchor) is closer in tension than the base, does the safeguarded [`StaticSolver`] (line
//! search, shifted tangents, load stepping) take over.

use nalgebra::{DMatrix, Vector3};
use std::sync::Arc;

use crate::error::{Error, Result};
use crate::fem::hessian::HessianScratch;
use crate::fem::model::ModelScratch;
use crate::nlp::solver::EquilibriumPoint;
use crate::statics::Model;
use crate::statics::corrector::{ChordRule, Corrector, CorrectorCounters, Progress};
use crate::statics::{Equilibrium, NewtonSettings, Start, StaticSolver};

/// Work counters of a [`ReducedEvaluator`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct EvalCounters {
    /// Equilibria solved (trial points).
    pub equilibria: usize,
    /// Numeric factorizations (including those of the fallback solver).
    pub factorizations: usize,
    /// Newton iterations (including those of the fallback solver).
    pub newton_iterations: usize,
    /// Trial points handed to the safeguarded fallback solver.
    pub fallbacks: usize,
    /// Of them, those that started from an anchor (a seed closer in tension than the base).
    pub anchored_fallbacks: usize,
    /// Numeric factorizations inside the fallback solver (part of `factorizations`).
    pub fallback_factorizations: usize,
    /// Trial points with no equilibrium found.
    pub failures: usize,
    /// Fallback solves started from rest through the model's coarse levels (trials farther
    /// than 0.15 of the tension range from the base and every anchor; part of `fallbacks`).
    pub rest_fallbacks: usize,
    /// Chord iterations (back-solves with the base point's factor, no factorization).
    pub chord_iterations: usize,
    /// Reduced Hessians evaluated.
    pub hessians: usize,
    /// Trials tried in two halves before the fallback.
    pub halves: usize,
    /// Of them, those that converged.
    pub halves_won: usize,
    /// Trials whose predictor was bent by the path's curvature.
    pub curved: usize,
    /// Trials whose predictor took the second-order Taylor term (see
    /// [`ReducedEvaluator::trial`]).
    pub quadratic: usize,
    /// Trial Newton steps taken with the projected tangent, the exact one being indefinite.
    pub projected: usize,
    /// Trials far in tension from the base and every anchor rejected instead of solved from
    /// rest ([`ReducedEvaluator::set_rest_fallback`]).
    pub rejected_far: usize,
}

/// Earlier base points kept for the curved predictor.
const HISTORY: usize = 8;
/// Tension distance (in tension-range units) beyond which a fallback solve starts from rest
/// through the model's coarse levels (see [`ReducedEvaluator::trial`]).
const FAR_FALLBACK: f64 = 0.15;

/// A predictor candidate: weighted corrections added to the linear predictor, and whether it
/// is the second-order Taylor one.
type Candidate<'a> = (Vec<(f64, &'a [f64])>, bool);

/// Equilibria and exact reduced derivatives for one model, with factorization workspaces and
/// vectors allocated once.
pub struct ReducedEvaluator<'m> {
    model: &'m Model,
    rtol: f64,
    max_newton: usize,
    // Whether a trial far from the base and every anchor may be solved from rest (else it is
    // rejected when the corrector cannot solve it).
    rest_allowed: bool,
    // The local corrector: its factor is the base point's while `factored`, its tangent the
    // base point's while `kv_base`.
    corr: Corrector,
    fallback: StaticSolver,
    selection: Vec<(usize, usize, f64)>,
    // Known equilibria the safeguarded solver may start from, and the tension range per
    // tendon that measures distances between tensions.
    anchors: Arc<Vec<EquilibriumPoint>>,
    // Earlier base points, most recent last (cleared when the base jumps).
    history: Vec<EquilibriumPoint>,
    range: Vec<f64>,
    // The base point: an equilibrium (u, q).
    u: Vec<f64>,
    q: Vec<f64>,
    have_base: bool,
    // The corrector's tangent is K(q_base) (assembled, maybe not factorized).
    kv_base: bool,
    // The corrector's factor is that of K(q_base).
    factored: bool,
    // `s` holds dq/du at the base.
    sens: bool,
    // Whether trials may start from the second-order Taylor predictor.
    second_order: bool,
    s: Vec<Vec<f64>>,
    // The last trial.
    u_trial: Vec<f64>,
    q_trial: Vec<f64>,
    q_pred: Vec<f64>,
    trial_ok: bool,
    trial_kv: bool,
    trial_residual: f64,
    base_residual: f64,
    // Work vectors.
    r: Vec<f64>,
    g: Vec<f64>,
    mu: Vec<f64>,
    tmp: Vec<f64>,
    scratch: ModelScratch,
    hscratch: HessianScratch,
    /// Work done so far.
    pub counters: EvalCounters,
}

impl EvalCounters {
    /// Sum of two counters (e.g. of several workers).
    pub fn plus(self, o: EvalCounters) -> EvalCounters {
        EvalCounters {
            equilibria: self.equilibria + o.equilibria,
            factorizations: self.factorizations + o.factorizations,
            newton_iterations: self.newton_iterations + o.newton_iterations,
            fallbacks: self.fallbacks + o.fallbacks,
            anchored_fallbacks: self.anchored_fallbacks + o.anchored_fallbacks,
            fallback_factorizations: self.fallback_factorizations + o.fallback_factorizations,
            rest_fallbacks: self.rest_fallbacks + o.rest_fallbacks,
            failures: self.failures + o.failures,
            chord_iterations: self.chord_iterations + o.chord_iterations,
            hessians: self.hessians + o.hessians,
            halves: self.halves + o.halves,
            halves_won: self.halves_won + o.halves_won,
            curved: self.curved + o.curved,
            quadratic: self.quadratic + o.quadratic,
            projected: self.projected + o.projected,
            rejected_far: self.rejected_far + o.rejected_far,
        }
    }
}

impl<'m> ReducedEvaluator<'m> {
    /// Prepare for `model`; `newton.rtol` is the relative residual every equilibrium is solved
    /// to, and `newton` configures the safeguarded fallback.
    pub fn new(model: &'m Model, newton: NewtonSettings) -> Result<Self> {
        newton.validate()?;
        let n = model.n_free;
        let nu = model.n_actuators();
        Ok(ReducedEvaluator {
            model,
            rtol: newton.rtol,
            max_newton: 6,
            rest_allowed: true,
            corr: Corrector::new(model)?,
            fallback: StaticSolver::new(model, newton)?,
            selection: model.effector_selection(),
            anchors: Arc::new(Vec::new()),
            history: Vec::new(),
            range: model
                .actuators
                .iter()
                .map(|t| {
                    let r = t.upper() - t.lower();
                    if r > 0.0 { r } else { t.upper().abs().max(1.0) }
                })
                .collect(),
            u: vec![0.0; nu],
            q: vec![0.0; n],
            have_base: false,
            kv_base: false,
            factored: false,
            sens: false,
            second_order: true,
            s: vec![vec![0.0; n]; nu],
            u_trial: vec![0.0; nu],
            q_trial: vec![0.0; n],
            q_pred: vec![0.0; n],
            trial_ok: false,
            trial_kv: false,
            trial_residual: f64::NAN,
            base_residual: f64::NAN,
            r: vec![0.0; n],
            g: vec![0.0; n],
            mu: vec![0.0; n],
            tmp: vec![0.0; n],
            scratch: ModelScratch::default(),
            hscratch: HessianScratch::default(),
            counters: EvalCounters::default(),
        })
    }

    /// The model.
    pub fn model(&self) -> &'m Model {
        self.model
    }

    /// Known equilibria (the sweep's seeds) that a trial far from the base starts its
    /// safeguarded solve from when one is closer in tension than the base. The same anchors
    /// in every worker keep the output independent of the thread count.
    pub fn set_anchors(&mut self, anchors: Arc<Vec<EquilibriumPoint>>) {
        self.anchors = anchors;
    }

    /// Whether a trial that the corrector cannot solve, and that is farther in tension than
    /// 0.15 of the tension range from the base and from every anchor, is solved from rest through the
    /// model's coarse levels (the default) or rejected (the caller then takes a shorter step;
    /// see [`crate::nlp::reduced`]). Nearer trials always go on to the safeguarded solver.
    pub fn set_rest_fallback(&mut self, allowed: bool) {
        self.rest_allowed = allowed;
    }

    /// Distance between two tension vectors, each tendon measured in its tension range.
    fn tension_distance(&self, a: &[f64], b: &[f64]) -> f64 {
        a.iter()
            .zip(b)
            .zip(&self.range)
            .map(|((x, y), r)| ((x - y) / r).powi(2))
            .sum::<f64>()
            .sqrt()
    }

    /// Whether trial points may start from the second-order Taylor predictor (default true).
    /// Off leaves the first-order and curved predictors, as before it existed: for comparison.
    pub fn set_second_order(&mut self, on: bool) {
        self.second_order = on;
    }

    /// Whether a base point is set.
    pub fn has_base(&self) -> bool {
        self.have_base
    }

    /// Tensions of the base point (N).
    pub fn u(&self) -> &[f64] {
        &self.u
    }

    /// Displacements of the base point (m).
    pub fn q(&self) -> &[f64] {
        &self.q
    }

    /// Relative equilibrium residual of the base point.
    pub fn residual(&self) -> f64 {
        self.base_residual
    }

    /// Effector position at the base point (m).
    pub fn effector(&self) -> Vector3<f64> {
        self.model.effector_position(&self.q)
    }

    /// Forget the earlier base points the curved predictor uses (the base stays).
    pub fn forget_history(&mut self) {
        self.history.clear();
    }

    /// Forget the base point.
    pub fn clear(&mut self) {
        self.history.clear();
        self.have_base = false;
        self.kv_base = false;
        self.factored = false;
        self.sens = false;
        self.trial_ok = false;
    }

    /// Make `(u, q)` the base point, verifying (and if needed restoring) equilibrium there.
    /// Does nothing when it already is the base. Returns false when no equilibrium was found.
    pub fn set_base(&mut self, u: &[f64], q: &[f64]) -> Result<bool> {
        self.check_u(u)?;
        if q.len() != self.model.n_free {
            return Err(Error::InvalidArgument(format!(
                "expected {} displacements, got {}",
                self.model.n_free,
                q.len()
            )));
        }
        if self.have_base && self.u == u && self.q == q {
            return Ok(true);
        }
        self.history.clear();
        self.u.copy_from_slice(u);
        self.q.copy_from_slice(q);
        self.have_base = true;
        self.kv_base = false;
        self.factored = false;
        self.sens = false;
        // Re-solve at u from q (usually one assembly: q is already in equilibrium).
        if self.trial(u)? {
            self.accept();
            Ok(true)
        } else {
            self.clear();
            Ok(false)
        }
    }

    /// Solve the equilibrium at `u` from rest (load stepping) and make it the base point.
    pub fn set_base_from_rest(&mut self, u: &[f64]) -> Result<bool> {
        self.check_u(u)?;
        self.clear();
        self.counters.equilibria += 1;
        match safeguarded(
            &mut self.fallback,
            &mut self.counters,
            self.model,
            u,
            Start::Rest,
        )? {
            Some(eq) => {
                self.u.copy_from_slice(u);
                self.q.copy_from_slice(&eq.q);
                self.base_residual = eq.residual;
                self.have_base = true;
                Ok(true)
            }
            None => Ok(false),
        }
    }

    fn check_u(&self, u: &[f64]) -> Result<()> {
        if u.len() != self.model.n_actuators() {
            return Err(Error::InvalidArgument(format!(
                "expected {} tensions, got {}",
                self.model.n_actuators(),
                u.len()
            )));
        }
        if u.iter().any(|x| !x.is_finite()) {
            return Err(Error::InvalidArgument(format!("non-finite tensions {u:?}")));
        }
        Ok(())
    }

    /// Solve the equilibrium at tensions `u` from the base point (first-order predictor when
    /// the sensitivities are known, then Newton; the safeguarded solver when that stalls).
    /// The base stays unchanged; [`accept`](Self::accept) makes the trial the new base.
    /// Returns false when no equilibrium was found (the trial is then rejected).
    pub fn trial(&mut self, u: &[f64]) -> Result<bool> {
        self.check_u(u)?;
        crate::stop::check()?;
        if !self.have_base {
            return Err(Error::internal(
                "reduced evaluator: trial without a base point",
                "set_base to have found an equilibrium before trial",
            ));
        }
        self.counters.equilibria += 1;
        self.trial_ok = false;
        self.u_trial.copy_from_slice(u);
        self.q_trial.copy_from_slice(&self.q);
        if self.sens {
            step_along(&mut self.q_trial, &self.s, &self.u, u);
            self.curved_predictor(u)?;
        }
        // Chord steps with the base factor first (cheap when the predictor is close), then
        // Newton from wherever they stopped, restarting from the predictor if they diverged.
        if self.factored && self.chord_trial()? {
            self.trial_ok = true;
            return Ok(true);
        }
        if self.newton_trial()? {
            self.trial_ok = true;
            return Ok(true);
        }
        // The known equilibrium closest in tension: after a jump across the tension box (the
        // optimum moving to another face between neighbouring rays) a seed is often much
        // closer than the base.
        let base_distance = self.tension_distance(u, &self.u);
        let closest = self
            .anchors
            .iter()
            .map(|a| self.tension_distance(u, &a.u))
            .enumerate()
            .filter(|&(_, d)| d < base_distance)
            .min_by(|x, y| x.1.total_cmp(&y.1));
        let anchor = closest.map(|(i, _)| i);
        // Nearer the base than any anchor: the same step in two halves, each from its own
        // predictor. Measured on the 3-tendon trunk (864 rays + 110 gap points): 209 of 229
        // such trials converged, 6370 factorizations in all against 6718 with the fallback
        // alone (on its first great circle, 24 of 24 and 523 against 608).
        if anchor.is_none() && self.sens && self.halves_trial(u)? {
            self.trial_ok = true;
            return Ok(true);
        }
        self.u_trial.copy_from_slice(u);
        // Safeguarded fallback (continuation in u with line search) from that anchor or the
        // base. Measured on the 864 rays of the 3-tendon trunk: starting it from the predictor
        // instead took 3942 instead of 3547 factorizations (the tangent is often indefinite
        // there).
        self.counters.fallbacks += 1;
        let anchored = anchor.is_some();
        let start = match anchor {
            Some(i) => Start::From {
                q: &self.anchors[i].q,
                u: &self.anchors[i].u,
            },
            None => Start::From {
                q: &self.q,
                u: &self.u,
            },
        };
        // A trial far in tension from both the base and every anchor is solved from rest
        // through the model's coarse levels rather than by continuation along the long path
        // (then from the anchor or base if that fails). Measured on the 3-tendon trunk's
        // 864 rays + 110 gap points: with the distance threshold 0.15 (tension-range units),
        // 23 of 69 fallbacks went from rest, 323 fallback factorizations against 556, 236.4 s
        // against 259.3 s; threshold 0.3: 13, 393, 252.0 s; every fallback from rest: one point
        // failed.
        let nearest = closest.map_or(base_distance, |(_, d)| d);
        let far = self.model.coarse.is_some() && nearest > FAR_FALLBACK;
        if far && !self.rest_allowed {
            log::trace!("trial far from the base and every anchor: rejected, not solved from rest");
            self.counters.rejected_far += 1;
            return Ok(false);
        }
        if anchored {
            self.counters.anchored_fallbacks += 1;
        }
        let f0 = self.counters.factorizations;
        let mut solved = None;
        if far {
            self.counters.rest_fallbacks += 1;
            let failures = self.counters.failures;
            solved = safeguarded(
                &mut self.fallback,
                &mut self.counters,
                self.model,
                u,
                Start::Rest,
            )?;
            // Not a failure of the trial yet: the continuation follows.
            self.counters.failures = failures;
        }
        if solved.is_none() {
            solved = safeguarded(&mut self.fallback, &mut self.counters, self.model, u, start)?;
        }
        self.counters.fallback_factorizations += self.counters.factorizations - f0;
        match solved {
            Some(eq) => {
                self.q_trial.copy_from_slice(&eq.q);
                self.trial_residual = eq.residual;
                self.trial_kv = false;
                self.trial_ok = true;
                Ok(true)
            }
            None => Ok(false),
        }
    }

    /// Bend the first-order predictor in `q_trial` (towards `u` from the base) with the
    /// curvature of the path of equilibria seen at earlier base points on the same line in
    /// tension space. With `d = u − u_b`, earlier points at `u_h = u_b + t_h d` and their
    /// distances from the tangent `e_h = q_h − q_b − S (u_h − u_b)`, the path
    /// `q(t) = q_b + t S d + c₂ t² + c₃ t³` through one of them (`c₃ = 0`) or two is evaluated
    /// at `t = 1`. A further candidate is the second-order Taylor predictor
    /// `q_b + S d + ½ q''[d, d]` when the base is factorized ([`second_order_term`]); the
    /// candidate with the smallest residual, the linear one included, is kept.
    ///
    /// Along an edge of the tension box at full tension (the 3-tendon trunk's rays 5° apart
    /// move about 15 N along it) the large rotation makes the linear predictor's relative
    /// residual about 0.5 and its tangent indefinite; the curved ones are at 0.005–0.04.
    /// On the trunk's first great circle the Taylor predictor won 81 of 99 trials, with
    /// residuals of 0.002–0.008 where the others left 0.01–0.016; chord iterations 953 → 631,
    /// factorizations 162 → 147.
    ///
    /// [`second_order_term`]: Self::second_order_term
    fn curved_predictor(&mut self, u: &[f64]) -> Result<()> {
        let dn = self.tension_distance(u, &self.u);
        let taylor = self.factored && self.second_order;
        if dn == 0.0 || (self.history.is_empty() && !taylor) {
            return Ok(());
        }
        // The Taylor term ½ q''[d, d] at the base, from its factor (see `second_order_term`).
        let quadratic = if taylor {
            self.second_order_term(u)?
        } else {
            None
        };
        let d: Vec<f64> = u.iter().zip(&self.u).map(|(a, b)| a - b).collect();
        let dot = |a: &[f64], b: &[f64]| -> f64 {
            a.iter()
                .zip(b)
                .zip(&self.range)
                .map(|((x, y), r)| x * y / (r * r))
                .sum()
        };
        let dd = dot(&d, &d);
        // Earlier points on the line, most recent first: (index, t_h).
        let on_line: Vec<(usize, f64)> = self
            .history
            .iter()
            .enumerate()
            .rev()
            .filter_map(|(i, h)| {
                let e: Vec<f64> = h.u.iter().zip(&self.u).map(|(a, b)| a - b).collect();
                let en = self.tension_distance(&h.u, &self.u);
                if !(0.25 * dn..=6.0 * dn).contains(&en) {
                    return None;
                }
                let t = dot(&e, &d) / dd;
                let off = (en * en - t * t * dn * dn).max(0.0).sqrt();
                (off <= 0.02 * en).then_some((i, t))
            })
            .collect();
        if on_line.is_empty() && quadratic.is_none() {
            return Ok(());
        }
        let Some(r_linear) =
            self.corr
                .residual(self.model, &self.q_trial, &self.u_trial, 1.0, false)?
        else {
            return Ok(());
        };
        // Each candidate: weighted corrections added to the linear predictor, and whether it
        // is the Taylor one.
        let mut candidates: Vec<Candidate<'_>> = Vec::new();
        if let Some(t) = &quadratic {
            candidates.push((vec![(1.0, &t[..])], true));
        }
        let (e1, e2);
        if let Some(&(i1, t1)) = on_line.first() {
            // e_h for the chosen points.
            let off_tangent =
                |h: &EquilibriumPoint, q: &[f64], s: &[Vec<f64>], u: &[f64]| -> Vec<f64> {
                    let mut e: Vec<f64> = h.q.iter().zip(q).map(|(a, b)| a - b).collect();
                    step_along(&mut e, s, &h.u, u);
                    e
                };
            e1 = off_tangent(&self.history[i1], &self.q, &self.s, &self.u);
            candidates.push((vec![(1.0 / (t1 * t1), &e1[..])], false));
            let second = on_line
                .iter()
                .find(|&&(_, t)| (t - t1).abs() >= 0.5 * t1.abs())
                .copied();
            if let Some((i2, t2)) = second {
                e2 = off_tangent(&self.history[i2], &self.q, &self.s, &self.u);
                // c₂ + c₃ from c₂ t_j² + c₃ t_j³ = e_j, j = 1, 2.
                let det = t1 * t1 * t2 * t2 * (t2 - t1);
                candidates.push((
                    vec![
                        ((t2 * t2 * t2 - t2 * t2) / det, &e1[..]),
                        ((t1 * t1 - t1 * t1 * t1) / det, &e2[..]),
                    ],
                    false,
                ));
            }
        }
        self.q_pred.copy_from_slice(&self.q_trial);
        let mut best: (f64, Option<(Vec<f64>, bool)>) = (r_linear, None);
        for (terms, taylor) in &candidates {
            self.q_trial.copy_from_slice(&self.q_pred);
            for &(w, e) in terms {
                for (qj, ej) in self.q_trial.iter_mut().zip(e) {
                    *qj += w * ej;
                }
            }
            if let Some(r) =
                self.corr
                    .residual(self.model, &self.q_trial, &self.u_trial, 1.0, false)?
                && r < best.0
            {
                best = (r, Some((self.q_trial.clone(), *taylor)));
            }
        }
        match best.1 {
            Some((q, taylor)) => {
                self.q_trial.copy_from_slice(&q);
                if taylor {
                    self.counters.quadratic += 1;
                } else {
                    self.counters.curved += 1;
                }
            }
            None => self.q_trial.copy_from_slice(&self.q_pred),
        }
        Ok(())
    }

    /// The second-order Taylor term `½ q''[d, d]` of the equilibrium path at the base along
    /// the tension step `d = u − u_b`, with `q_trial` holding the first-order predictor
    /// `q_b + S d`: differentiating `r(q(u), u) = 0` twice gives
    /// `K q''[d, d] = −(r_qq[S d, S d] + 2 Σ_k d_k ∇²L_k S d)` (r is linear in u). One pass
    /// over the elements ([`Model::residual_second_derivative_into`]) and a back-solve with the
    /// base's factor in single precision (a predictor, corrected by the chord steps). None at
    /// an invalid point.
    fn second_order_term(&mut self, u: &[f64]) -> Result<Option<Vec<f64>>> {
        let model = self.model;
        let dir: Vec<f64> = self
            .q_trial
            .iter()
            .zip(&self.q)
            .map(|(a, b)| a - b)
            .collect();
        let mut b = vec![0.0; model.n_free];
        match model.residual_second_derivative_into(
            &self.q,
            &self.u,
            &dir,
            &mut b,
            &mut self.hscratch,
        ) {
            Ok(()) => {}
            Err(Error::InvalidState { .. }) => return Ok(None),
            Err(e) => return Err(e),
        }
        for (k, (uk, ub)) in u.iter().zip(&self.u).enumerate() {
            let dk = uk - ub;
            if dk == 0.0 {
                continue;
            }
            model.actuator_hessian_vector_into(k, &self.q, &dir, &mut self.tmp, &mut self.hscratch);
            for (bi, ti) in b.iter_mut().zip(&self.tmp) {
                *bi += 2.0 * dk * ti;
            }
        }
        // ½ q'' = −½ K⁻¹ b.
        for bi in b.iter_mut() {
            *bi *= -0.5;
        }
        self.corr.factor().approximate_solve(&mut b)?;
        Ok(b.iter().all(|v| v.is_finite()).then_some(b))
    }

    /// The trial in two halves: Newton from the predictor to the midpoint, then (with the
    /// sensitivities there) from its predictor to `u`. True when both converged.
    fn halves_trial(&mut self, u: &[f64]) -> Result<bool> {
        self.counters.halves += 1;
        let nu = u.len();
        let u_mid: Vec<f64> = (0..nu).map(|k| 0.5 * (self.u[k] + u[k])).collect();
        self.u_trial.copy_from_slice(&u_mid);
        self.q_trial.copy_from_slice(&self.q);
        step_along(&mut self.q_trial, &self.s, &self.u, &u_mid);
        if !self.newton_trial()? {
            return Ok(false);
        }
        // The factor of Newton's last tangent (one step before the midpoint's equilibrium)
        // gives the midpoint's sensitivities closely enough for a predictor.
        let model = self.model;
        let mut q_next = self.q_trial.clone();
        for k in 0..nu {
            model.actuator_gradient_into(k, &self.q_trial, &mut self.g, &mut self.scratch);
            for (d, gi) in self.tmp.iter_mut().zip(&self.g) {
                *d = -gi;
            }
            // (No usable factor: the midpoint converged before Newton factorized anything
            // after a failed factorization. Leave the step to the fallback.)
            if self.corr.factor().solve_in_place(&mut self.tmp).is_err() {
                return Ok(false);
            }
            let du = u[k] - u_mid[k];
            for (qi, si) in q_next.iter_mut().zip(&self.tmp) {
                *qi += si * du;
            }
        }
        self.u_trial.copy_from_slice(u);
        self.q_trial.copy_from_slice(&q_next);
        if self.chord_trial()? {
            self.counters.halves_won += 1;
            return Ok(true);
        }
        let ok = self.newton_trial()?;
        if ok {
            self.counters.halves_won += 1;
        }
        Ok(ok)
    }

    /// The corrector's work since `c0`, added to the counters; true when it factorized (the
    /// workspace no longer holds the base point's factor).
    fn sync(&mut self, c0: CorrectorCounters) -> bool {
        let c = self.corr.counters;
        self.counters.factorizations += c.factorizations - c0.factorizations;
        self.counters.newton_iterations += c.newton_steps - c0.newton_steps;
        self.counters.chord_iterations += c.chord_steps - c0.chord_steps;
        self.counters.projected += c.projected - c0.projected;
        c.factorizations != c0.factorizations
    }

    /// Chord steps from `q_trial` with the factor at hand ([`Corrector::chord`], the ray
    /// solvers' rule [`ChordRule::below`]); true when converged.
    fn chord_trial(&mut self) -> Result<bool> {
        let c0 = self.corr.counters;
        let progress = self.corr.chord(
            self.model,
            &mut self.q_trial,
            &self.u_trial,
            1.0,
            None,
            ChordRule::below(self.rtol),
        );
        self.sync(c0);
        match progress? {
            Progress::Converged(r) => {
                self.trial_residual = r;
                self.trial_kv = false;
                Ok(true)
            }
            Progress::Improved(_) | Progress::Worse => Ok(false),
        }
    }

    /// Newton from `q_trial` without a line search, each factorization followed by chord
    /// steps with it ([`Corrector::newton`]); true when converged.
    fn newton_trial(&mut self) -> Result<bool> {
        // The corrector's tangent is about to be overwritten with trial tangents.
        self.kv_base = false;
        let c0 = self.corr.counters;
        let solved = self.corr.newton(
            self.model,
            &mut self.q_trial,
            &self.u_trial,
            self.rtol,
            self.max_newton,
            ChordRule::below(self.rtol),
        );
        if self.sync(c0) {
            self.factored = false; // the factor no longer belongs to the base
        }
        match solved? {
            Some(c) => {
                self.trial_residual = c.residual;
                self.trial_kv = c.tangent;
                Ok(true)
            }
            None => Ok(false),
        }
    }

    /// The last successful trial's effector position (m), if any.
    pub fn trial_effector(&self) -> Option<Vector3<f64>> {
        self.trial_ok
            .then(|| self.model.effector_position(&self.q_trial))
    }

    /// Make the last successful trial the base point.
    pub fn accept(&mut self) {
        assert!(self.trial_ok, "accept() without a successful trial");
        if self.have_base && self.u != self.u_trial {
            if self.history.len() == HISTORY {
                self.history.remove(0);
            }
            self.history.push(EquilibriumPoint {
                u: self.u.clone(),
                q: self.q.clone(),
            });
        }
        std::mem::swap(&mut self.u, &mut self.u_trial);
        std::mem::swap(&mut self.q, &mut self.q_trial);
        self.base_residual = self.trial_residual;
        self.kv_base = self.trial_kv;
        self.factored = false;
        self.sens = false;
        self.trial_ok = false;
    }

    /// Factorize K at the base point (once).
    fn ensure_factored(&mut self) -> Result<()> {
        if self.factored {
            return Ok(());
        }
        if !self.kv_base {
            self.model.assemble_into(
                &self.q,
                &self.u,
                1.0,
                &mut self.r,
                Some(self.corr.tangent_mut()),
                &mut self.scratch,
            )?;
            self.kv_base = true;
        }
        let c0 = self.corr.counters;
        let ok = self.corr.factorize_tangent();
        self.sync(c0);
        if !ok {
            return Err(Error::LinearSolver(
                "the tangent at the equilibrium is not positive definite (unstable equilibrium): \
                 its sensitivities are undefined"
                    .into(),
            ));
        }
        self.factored = true;
        Ok(())
    }

    /// Sensitivities `dq/du_k` at the base point (one back-solve with n_u right-hand sides,
    /// computed once per base).
    pub fn sensitivities(&mut self) -> Result<&[Vec<f64>]> {
        if !self.sens {
            self.ensure_factored()?;
            for k in 0..self.model.n_actuators() {
                self.model
                    .actuator_gradient_into(k, &self.q, &mut self.g, &mut self.scratch);
                for (si, gi) in self.s[k].iter_mut().zip(&self.g) {
                    *si = -gi;
                }
            }
            let mut columns: Vec<&mut [f64]> = self.s.iter_mut().map(|c| &mut c[..]).collect();
            self.corr.factor().solve_columns(&mut columns)?;
            self.sens = true;
        }
        Ok(&self.s)
    }

    /// `J = dp_E/du` (3 × n_u, m/N) at the base point.
    pub fn effector_jacobian(&mut self) -> Result<DMatrix<f64>> {
        self.sensitivities()?;
        let nu = self.model.n_actuators();
        let mut j = DMatrix::zeros(3, nu);
        for &(i, d, w) in &self.selection {
            for k in 0..nu {
                j[(i, k)] += w * self.s[k][d];
            }
        }
        Ok(j)
    }

    /// Exact Hessian (n_u × n_u, m²/N²) of `φ(u) = ½ ‖p_E(q(u)) − v‖²` at the base point, and
    /// its gradient (n_u, m²/N).
    pub fn distance_hessian(&mut self, v: Vector3<f64>) -> Result<(Vec<f64>, DMatrix<f64>)> {
        let j = self.effector_jacobian()?;
        // The adjoint needs the factor of K at the base (a rejected trial may have replaced it).
        self.ensure_factored()?;
        let nu = self.model.n_actuators();
        let w = self.effector() - v;
        // ∇φ = Jᵀ (p − v).
        let grad: Vec<f64> = (0..nu)
            .map(|k| (0..3).map(|i| j[(i, k)] * w[i]).sum())
            .collect();
        // Adjoint μ = −K⁻¹ Cᵀ (p − v).
        self.mu.iter_mut().for_each(|x| *x = 0.0);
        for &(i, d, wt) in &self.selection {
            self.mu[d] -= wt * w[i];
        }
        self.corr.factor().solve_in_place(&mut self.mu)?;
        self.counters.hessians += 1;
        let model = self.model;
        // Sᵀ R[μ] S as a form on the sensitivities (R is never assembled).
        let directions: Vec<&[f64]> = self.s.iter().map(|c| &c[..]).collect();
        let form = model.residual_hessian_form(
            &self.q,
            &self.u,
            &self.mu,
            &directions,
            &mut self.hscratch,
        )?;
        let mut h = j.transpose() * &j;
        for a in 0..nu {
            for b in 0..nu {
                h[(a, b)] += form[a * nu + b];
            }
        }
        for k in 0..nu {
            // B_k = ∇²L_k μ; adds S_aᵀ B_k at (a, k) and (k, a).
            model.actuator_hessian_vector_into(
                k,
                &self.q,
                &self.mu,
                &mut self.tmp,
                &mut self.hscratch,
            );
            for a in 0..nu {
                let c = dot(&self.s[a], &self.tmp);
                h[(a, k)] += c;
                h[(k, a)] += c;
            }
        }
        // Symmetrize round-off.
        let h = (&h + h.transpose()) * 0.5;
        Ok((grad, h))
    }
}

/// An equilibrium at `u` by the safeguarded static solver (line search, shifted tangents,
/// load stepping), its work counted; None (a failure counted) when it finds none.
fn safeguarded(
    fallback: &mut StaticSolver,
    counters: &mut EvalCounters,
    model: &Model,
    u: &[f64],
    start: Start<'_>,
) -> Result<Option<Equilibrium>> {
    let f0 = fallback.factorizations();
    let res = fallback.solve(model, u, start);
    counters.factorizations += fallback.factorizations() - f0;
    match res {
        Ok(eq) if eq.converged => {
            counters.newton_iterations += eq.iterations;
            Ok(Some(eq))
        }
        Ok(_) => {
            counters.failures += 1;
            Ok(None)
        }
        Err(Error::NotConverged { message: m, .. })
        | Err(Error::InvalidState { message: m, .. }) => {
            log::debug!("no equilibrium at u = {u:?}: {m}");
            counters.failures += 1;
            Ok(None)
        }
        Err(e) => Err(e),
    }
}

/// `q += S (to − from)`: the first-order step along the sensitivities `S` (one vector per
/// tendon) from tensions `from` to `to`.
fn step_along(q: &mut [f64], s: &[Vec<f64>], from: &[f64], to: &[f64]) {
    for (k, sk) in s.iter().enumerate() {
        let du = to[k] - from[k];
        if du != 0.0 {
            for (qi, si) in q.iter_mut().zip(sk) {
                *qi += si * du;
            }
        }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}
