//! The words every ray solver speaks, whatever its method: [`RaySolver`] (a solve towards a
//! target v), its [`RayResult`] with an [`Outcome`] of our own and a [`RayStart`], and
//! [`EquilibriumPoint`], the (u, q) pair that seeds, anchors and the reduced solver's warm
//! states all are.
//!
//! The full-space solver ([`crate::nlp::ray`]) and the reduced-space one
//! ([`crate::nlp::reduced`]) implement [`RaySolver`]; the workspace driver uses nothing else.
//! Ipopt's return statuses map into [`Outcome`] in [`crate::nlp::ipopt`]
//! (`From<IpoptStatus> for Outcome`); the reduced solver's projected Newton method reports
//! outcomes directly.
//!
//! # Words in files
//! `boundary.csv` and `summary.json` spell outcomes as they always have (the spelling came
//! from Ipopt's statuses and stored boundaries use it): [`Outcome::as_str`] writes and
//! [`Outcome::from_name`] reads
//!
//! | outcome | word |
//! |---|---|
//! | [`Outcome::Converged`] | `solve_succeeded` |
//! | [`Outcome::Acceptable`] | `solved_to_acceptable_level` |
//! | [`Outcome::NoEquilibrium`] | `infeasible_problem_detected` |
//! | [`Outcome::IterationLimit`] | `maximum_iterations_exceeded` |
//! | [`Outcome::Failed`] | the reason's word ([`FailReason::as_str`]) |

use std::fmt;
use std::sync::Arc;
use std::time::Duration;

use nalgebra::Vector3;

use crate::Result;
use crate::fem::symmetry::Symmetry;

/// A known equilibrium: tensions `u` (N, (n_u,)) and displacements of the free dofs `q` (m,
/// (n_free,)) in equilibrium at `u`. The sweep's seeds, the reduced solver's anchors and its
/// warm states are all this pair.
#[derive(Debug, Clone, PartialEq)]
pub struct EquilibriumPoint {
    /// Tensions (N).
    pub u: Vec<f64>,
    /// Displacements of the free dofs (m), in equilibrium at `u`.
    pub q: Vec<f64>,
}

/// Why a ray solve failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FailReason {
    /// The steps became too small to make progress before the optimality tolerance was met.
    Stalled,
    /// No step could be computed (a singular or indefinite linear system).
    NoStep,
    /// A function or derivative value was NaN or infinite where the solver could not recover.
    InvalidNumber,
    /// Ipopt's feasibility restoration found no acceptable point.
    RestorationFailed,
    /// The iterates grew without bound.
    Diverging,
    /// The solver's time budget ran out.
    TimeLimit,
    /// The solver was asked to stop (Ipopt's intermediate callback returned false).
    Stopped,
    /// The solver rejected the problem or its options before solving.
    Rejected,
    /// The solver broke down (an exception, memory, an unknown status).
    SolverError,
}

/// The word of each reason in files, in declaration order.
const REASONS: [(FailReason, &str); 9] = [
    (FailReason::Stalled, "search_direction_becomes_too_small"),
    (FailReason::NoStep, "error_in_step_computation"),
    (FailReason::InvalidNumber, "invalid_number_detected"),
    (FailReason::RestorationFailed, "restoration_failed"),
    (FailReason::Diverging, "diverging_iterates"),
    (FailReason::TimeLimit, "maximum_cpu_time_exceeded"),
    (FailReason::Stopped, "user_requested_stop"),
    (FailReason::Rejected, "invalid_problem_definition"),
    (FailReason::SolverError, "internal_error"),
];

impl FailReason {
    /// Every reason.
    pub fn all() -> impl Iterator<Item = FailReason> {
        REASONS.iter().map(|&(r, _)| r)
    }

    /// The word in files (see the [module docs](self)).
    pub fn as_str(self) -> &'static str {
        REASONS
            .iter()
            .find(|&&(r, _)| r == self)
            .map_or("internal_error", |&(_, w)| w)
    }
}

/// Status words that files written before [`Outcome`] may hold, each with the reason it is
/// read as (Ipopt's statuses that now share [`FailReason::Rejected`] or
/// [`FailReason::SolverError`]).
pub const LEGACY_WORDS: [(&str, FailReason); 7] = [
    ("feasible_point_found", FailReason::Rejected),
    ("not_enough_degrees_of_freedom", FailReason::Rejected),
    ("invalid_option", FailReason::Rejected),
    ("unrecoverable_exception", FailReason::SolverError),
    ("non_ipopt_exception_thrown", FailReason::SolverError),
    ("insufficient_memory", FailReason::SolverError),
    ("unknown", FailReason::SolverError),
];

/// How a ray solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Outcome {
    /// Converged to the solver's optimality tolerance.
    Converged,
    /// Stopped at a point that meets the looser "acceptable" tolerance only.
    Acceptable,
    /// No equilibrium: the starting equilibrium could not be solved, the solver found the
    /// equilibrium constraints locally infeasible, the reduced solver's steps towards the
    /// optimum ran into inputs without equilibrium and could not get closer (the
    /// optimum lies at a limit point, such as a thin wall's pressure maximum, which no
    /// equilibrium reaches), or the full-space solver's solution is an unstable equilibrium
    /// (its tangent stiffness is not positive definite, so no input holds it).
    NoEquilibrium,
    /// The iteration limit was reached.
    IterationLimit,
    /// The solve failed, for the reason given.
    Failed(FailReason),
}

impl Outcome {
    /// Every outcome (each reason of [`Outcome::Failed`] once).
    pub fn all() -> impl Iterator<Item = Outcome> {
        [
            Outcome::Converged,
            Outcome::Acceptable,
            Outcome::NoEquilibrium,
            Outcome::IterationLimit,
        ]
        .into_iter()
        .chain(FailReason::all().map(Outcome::Failed))
    }

    /// True for [`Converged`](Self::Converged) only.
    pub fn is_converged(self) -> bool {
        self == Outcome::Converged
    }

    /// True for [`Converged`](Self::Converged) and [`Acceptable`](Self::Acceptable): the
    /// final point is a usable (approximate) local optimum.
    pub fn is_acceptable(self) -> bool {
        matches!(self, Outcome::Converged | Outcome::Acceptable)
    }

    /// The word in files (see the [module docs](self)).
    pub fn as_str(self) -> &'static str {
        match self {
            Outcome::Converged => "solve_succeeded",
            Outcome::Acceptable => "solved_to_acceptable_level",
            Outcome::NoEquilibrium => "infeasible_problem_detected",
            Outcome::IterationLimit => "maximum_iterations_exceeded",
            Outcome::Failed(r) => r.as_str(),
        }
    }

    /// The outcome spelled `word` by [`as_str`](Self::as_str), or by a file written before
    /// these outcomes existed (the Ipopt status words that now share a reason:
    /// [`LEGACY_WORDS`]); None for any other text.
    pub fn from_name(word: &str) -> Option<Outcome> {
        Outcome::all().find(|o| o.as_str() == word).or_else(|| {
            LEGACY_WORDS
                .iter()
                .find(|&&(w, _)| w == word)
                .map(|&(_, r)| Outcome::Failed(r))
        })
    }
}

/// An outcome serializes as its word ([`Outcome::as_str`]).
impl serde::Serialize for Outcome {
    fn serialize<Z: serde::Serializer>(&self, s: Z) -> std::result::Result<Z::Ok, Z::Error> {
        s.serialize_str(self.as_str())
    }
}

impl fmt::Display for Outcome {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// How the solve behind a [`RayResult`] started.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RayStart {
    /// From the cold starting point (no warm state given).
    Cold,
    /// From the given warm state.
    Warm,
    /// The warm start ended with `warm_outcome` after `warm_iterations`; the result is the
    /// cold retry.
    ColdAfterWarmFailure {
        /// How the failed warm solve ended.
        warm_outcome: Outcome,
        /// Its iterations.
        warm_iterations: usize,
    },
}

/// One solved (or failed) ray; `S` is the solver's warm-start state ([`RaySolver::State`]).
#[derive(Debug, Clone, PartialEq)]
pub struct RayResult<S> {
    /// The target v (m).
    pub target: Vector3<f64>,
    /// Effector position p_E = p_E⁽⁰⁾ + C q (m).
    pub p_e: Vector3<f64>,
    /// Tensions (N), (n_u,).
    pub u: Vec<f64>,
    /// Displacements of the free dofs (m), (n_free,).
    pub q: Vec<f64>,
    /// ‖p_E − v‖ (m).
    pub distance: f64,
    /// How the returned solve ended (branch on `status.is_acceptable()`).
    pub status: Outcome,
    /// Iterations of the returned solve.
    pub iterations: usize,
    /// Iterations including a failed warm attempt.
    pub total_iterations: usize,
    /// Equilibrium residual `‖r(q; u)‖ / (‖f_int‖ + ‖f_ext‖ + Σ u_k ‖∇L_k‖)` at the result,
    /// recomputed by assembly (∞ at an invalid point, NaN without a finite iterate).
    pub residual: f64,
    /// Wall-clock time including retries.
    pub wall_time: Duration,
    /// How the returned solve started.
    pub start: RayStart,
    /// State for warm-starting a neighbouring ray (None without a finite iterate).
    pub state: Option<S>,
}

/// A method for the ray problem. Implementations keep their setup (patterns, factorization
/// workspaces, solver handles) across rays.
pub trait RaySolver {
    /// What a solved ray hands to the next one as a warm start.
    type State: Clone;
    /// Solves the ray towards target `v` (m), warm-started from `warm` when given. `Err` only
    /// when the solver could not run, or [`crate::Error::Interrupted`] when a watched stop
    /// flag was set meanwhile ([`crate::stop`]); the solver's verdict is in
    /// [`RayResult::status`].
    fn solve_ray(
        &mut self,
        v: Vector3<f64>,
        warm: Option<&Self::State>,
    ) -> Result<RayResult<Self::State>>;

    /// A warm state rebuilt from tensions alone (e.g. a point read back from a file when a run
    /// is resumed): the equilibrium at `u`. None when the solver cannot build one.
    fn state_at(&mut self, u: &[f64]) -> Result<Option<Self::State>> {
        let _ = u;
        Ok(None)
    }

    /// A warm state from a known equilibrium (e.g. a seed of the forward method). No solve;
    /// None when the solver cannot start from it.
    fn state_from_equilibrium(&mut self, point: &EquilibriumPoint) -> Option<Self::State> {
        let _ = point;
        None
    }

    /// Known equilibria (the sweep's seeds) the solver may start its own equilibrium solves
    /// from. The default ignores them.
    fn use_anchors(&mut self, anchors: Arc<Vec<EquilibriumPoint>>) {
        let _ = anchors;
    }

    /// A new chain of warm-started solves begins: forget what earlier chains left behind
    /// (the reduced solver's path history), so that a chain's results do not depend on which
    /// chains the same solver did before (and a threaded sweep on which worker it ran). The
    /// default does nothing.
    fn begin_chain(&mut self) {}

    /// The mirror image of a warm state under a symmetry of the model (for a ray whose
    /// solution is copied from its mirror-image ray). None (the default) when the solver
    /// cannot map its states; the copy then gets its state rebuilt when one is needed.
    fn mirror_state(&self, state: &Self::State, sym: &Symmetry) -> Option<Self::State> {
        let _ = (state, sym);
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    #[test]
    fn words_round_trip_and_are_unique() {
        let mut words = HashSet::new();
        for o in Outcome::all() {
            assert!(words.insert(o.as_str()), "duplicate word {}", o.as_str());
            assert_eq!(Outcome::from_name(o.as_str()), Some(o));
            assert_eq!(o.to_string(), o.as_str());
        }
        assert_eq!(words.len(), 4 + 9);
        assert_eq!(Outcome::from_name("skipped"), None);
        for (w, r) in LEGACY_WORDS {
            assert!(!words.contains(w), "{w}");
            assert_eq!(Outcome::from_name(w), Some(Outcome::Failed(r)));
        }
        assert_eq!(Outcome::from_name("converged"), None);
    }

    #[test]
    fn acceptable_outcomes() {
        let ok: Vec<_> = Outcome::all().filter(|o| o.is_acceptable()).collect();
        assert_eq!(ok, vec![Outcome::Converged, Outcome::Acceptable]);
        assert!(Outcome::Converged.is_converged() && !Outcome::Acceptable.is_converged());
    }
}
