//! Algorithm 1 of the paper as an explicit state machine: sweep the rays in visiting order,
//! each solve warm-started from the last good one; then find gaps (consecutive boundary points
//! farther apart than r, the sign of a non-convex boundary) and fill each with `n_s` points on
//! the segment between them, solved as eq. 4. A gap point whose target turns out reachable
//! (distance ≈ 0) lies inside the workspace and is labelled `interior`, not boundary. A gap
//! that repeats an earlier one (the same two ends, met again by another great circle) gets
//! copies of that gap's points ([`Gap::repeat_of`]), recorded as soon as the gap it repeats is
//! filled.
//!
//! Gap filling runs after the sweep rather than interleaved with it: the solves are the same
//! (each gap point warm-starts from the ray that opens its gap), and the threshold r can then
//! default to a multiple of the sweep's own median spacing.
//!
//! Phases: `Sweep` → `Pass` (the neighbour pass, `driver/pass.rs`) → `Gaps` → `Pass` →
//! `Done`. Every ray and gap solve is repeated from a seed that beats it ([`solve_seeded`]);
//! the pass then re-solves every point that another point found beats, and
//! [`BoundaryDriver::certificate`] checks them all.
//!
//! The files: this one holds the driver, its phases and the sweep's steps; `settings.rs` the
//! resolved `[rays]`; `mirror.rs` the mirror copies; `gaps.rs` finding and filling gaps;
//! `pass.rs` the neighbour pass and the certificate; `restore.rs` resuming; `shards.rs` the
//! shards.

mod executor;
mod gaps;
mod mirror;
mod pass;
mod restore;
mod settings;
mod shards;

pub(crate) use executor::unless_stopped;
pub use executor::{Executor, Threads};
pub use gaps::Gap;
pub use pass::{BatchSolve, MAX_PASS_ROUNDS, PassRound};
pub use settings::{BoundarySettings, resolve_settings};

use super::boundary::{BoundaryPoint, PointKind, PointLabel, PointStart};
use super::rays::{Ray, sweep};
use super::seeds::{SeedWork, Seeds, acceptable, solve_seeded};
use crate::error::{Error, Result};
use crate::fem::symmetry::Symmetry;
use crate::nlp::solver::{RayResult, RaySolver, RayStart};
use crate::statics::Model;
use crate::statics::{Start, StaticSolver};
use nalgebra::Vector3;
use serde::Serialize;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// Counters of a run.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Counters {
    /// Ray solves done.
    pub rays_done: usize,
    /// Gap solves done.
    pub gap_solves: usize,
    /// Gap points copied from a repeated gap ([`Gap::repeat_of`]) instead of solved.
    pub gap_copies: usize,
    /// Rays whose solution is the mirror image of an earlier ray's (not solved).
    pub ray_copies: usize,
    /// Gaps detected.
    pub gaps: usize,
    /// Points labelled boundary / interior / failed.
    pub boundary: usize,
    /// Interior gap points.
    pub interior: usize,
    /// Failed solves.
    pub failed: usize,
    /// Solutions left out of the workspace because the body passes through itself there
    /// ([`BoundarySettings::exclude_self_contact`]).
    pub excluded: usize,
    /// Ipopt iterations over all solves (including failed warm attempts).
    pub ipopt_iterations: usize,
    /// Solves that succeeded from a warm start.
    pub warm_starts: usize,
    /// Solves that started cold (first ray, or after a failure).
    pub cold_starts: usize,
    /// Warm starts that failed and were retried cold.
    pub cold_retries: usize,
    /// Ray and gap solves repeated from a seed that beat the first solution.
    pub seed_resolves: usize,
    /// Points whose kept solution came from a seed.
    pub seed_wins: usize,
    /// Wall time of the seed re-solves (s).
    pub seed_resolve_seconds: f64,
    /// Re-solves of the neighbour pass.
    pub neighbour_resolves: usize,
    /// Points the neighbour pass improved.
    pub neighbour_wins: usize,
    /// Wall time of the neighbour pass (s), both passes.
    pub neighbour_seconds: f64,
}

/// Phase of the state machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Phase {
    /// Solving ray `next` of the sweep.
    Sweep {
        /// Next ray.
        next: usize,
    },
    /// Filling gap number `gap`, sample `sample`.
    Gaps {
        /// Gap index into the detected list.
        gap: usize,
        /// Next sample within the gap.
        sample: usize,
    },
    /// The neighbour pass, after the sweep (`after_gaps` false) or after gap filling.
    Pass {
        /// Whether gap filling is done.
        after_gaps: bool,
    },
    /// Finished.
    Done,
    /// Stopped by the caller; finished work is kept.
    Interrupted,
}

/// How warm starts chain through the sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub enum BlockSeeding {
    /// Each ray starts from the last acceptable ray before it, across great circles (default).
    #[default]
    Chain,
    /// Each great circle (a block of `n_z` consecutive rays) chains within itself and starts
    /// from the first ray's solution (every circle passes through the first ray's direction
    /// +x), so blocks are independent of each other and can be solved in parallel with the
    /// same result as in one thread.
    FirstRay,
}

/// The boundary driver.
pub struct BoundaryDriver<'s, S: RaySolver> {
    solver: &'s mut S,
    /// Resolved settings.
    pub settings: BoundarySettings,
    /// The sweep in visiting order.
    pub rays: Vec<Ray>,
    /// Solved points (rays first, then gap points).
    pub points: Vec<BoundaryPoint>,
    /// Detected gaps (after the sweep).
    pub gaps: Vec<Gap>,
    /// Gap threshold in use (m), known after the sweep.
    pub gap_threshold: Option<f64>,
    /// Counters.
    pub counters: Counters,
    /// Current phase.
    pub phase: Phase,
    /// Rounds of the neighbour passes so far.
    pub pass_rounds: Vec<PassRound>,
    seeds: Arc<Seeds>,
    updated: Vec<usize>,
    states: Vec<Option<S::State>>,
    last_good: Option<usize>,
    seeding: BlockSeeding,
    shard: Option<(usize, usize)>,
    /// The model, its static solver for polishing, and its boundary surface for the
    /// self-contact check of every solution (from [`with_polish`](Self::with_polish)).
    polish: Option<(
        &'s Model,
        StaticSolver,
        crate::mesh::contact::BoundarySurface,
    )>,
    symmetries: Vec<Symmetry>,
    /// Per sweep ray: the earlier ray whose mirror image it is and the symmetry, when its
    /// solution is copied (see [`with_symmetries`](Self::with_symmetries)).
    ray_mirror: Vec<Option<(usize, usize)>>,
    /// Per row: the row it is a mirrored copy of and the symmetry, while it still is one (a
    /// copy the neighbour pass improves on its own is a copy no longer).
    copy_of: Vec<Option<(usize, usize)>>,
    /// Solves of rows put back by [`restore_all`](Self::restore_all) (not this run's work).
    restored_solves: usize,
}

/// How far a run has got, for progress reports ([`BoundaryDriver::tally`]): rows recorded and
/// planned, and the solves done and known to be left. Rows and solves differ: a mirror image of
/// an earlier ray, or a repeated gap's point, is a row recorded at once, without a solve, so an
/// estimate of the time left counts solves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Tally {
    /// Rows recorded (rows put back from an earlier run included).
    pub done: usize,
    /// Rows planned: rays, plus the gap points known so far.
    pub planned: usize,
    /// Solves done in this run (not counting copies or rows put back from an earlier run).
    pub solved: usize,
    /// Solves known to be left: the sweep's rays that are not copies, then the points of
    /// the gaps found so far that repeat no other gap. The neighbour pass's re-solves are not
    /// known in advance and are not counted.
    pub left: usize,
}

impl<'s, S: RaySolver> BoundaryDriver<'s, S> {
    /// Prepare a sweep.
    pub fn new(solver: &'s mut S, settings: BoundarySettings) -> Self {
        let rays = sweep(settings.center, settings.radius, settings.n_z, settings.n_x);
        BoundaryDriver {
            solver,
            settings,
            rays,
            points: Vec::new(),
            gaps: Vec::new(),
            gap_threshold: None,
            counters: Counters::default(),
            phase: Phase::Sweep { next: 0 },
            pass_rounds: Vec::new(),
            seeds: Arc::new(Seeds::default()),
            updated: Vec::new(),
            states: Vec::new(),
            last_good: None,
            seeding: BlockSeeding::Chain,
            shard: None,
            polish: None,
            symmetries: Vec::new(),
            ray_mirror: Vec::new(),
            copy_of: Vec::new(),
            restored_solves: 0,
        }
    }

    /// Polish every optimizer solution whose equilibrium residual exceeds a tenth of
    /// `max_residual` with a few Newton iterations at its tensions (the optimizer's tolerance is
    /// on the scaled problem; Newton at fixed u brings the residual to round-off for the price of
    /// one or two factorizations). The effector position and distance are recomputed. The
    /// model also serves the self-contact check of every row ([`BoundaryPoint::self_contact`]).
    pub fn with_polish(
        mut self,
        model: &'s Model,
        newton: crate::statics::NewtonSettings,
    ) -> Result<Self> {
        self.polish = Some((
            model,
            StaticSolver::new(model, newton)?,
            crate::mesh::contact::BoundarySurface::new(&model.mesh),
        ));
        Ok(self)
    }

    /// The self-contact check of a solution (false without a model, for a failed solve, or
    /// when the solution carries no displacements).
    pub(crate) fn self_contact_of(&self, res: &RayResult<S::State>, label: PointLabel) -> bool {
        match &self.polish {
            Some((model, _, surface))
                if label != PointLabel::Failed && res.q.len() == model.n_free =>
            {
                model.self_contact(surface, &res.q).any()
            }
            _ => false,
        }
    }

    /// `res` polished; `Err` only when a stop request cut the polishing short.
    fn polished(&mut self, mut res: RayResult<S::State>) -> Result<RayResult<S::State>> {
        let limit = 0.1 * self.settings.max_residual;
        if let Some((model, newton, _)) = self.polish.as_mut()
            && res.status.is_acceptable()
            && res.residual.is_finite()
            && res.residual > limit
            && res.q.len() == model.n_free
        {
            match newton.solve(
                model,
                &res.u,
                Start::From {
                    q: &res.q,
                    u: &res.u,
                },
            ) {
                Ok(eq)
                    if !eq.restarted_from_rest
                        || (model.effector_position(&eq.q) - res.p_e).norm()
                            < 1e-3 * model.size() =>
                {
                    res.p_e = model.effector_position(&eq.q);
                    res.distance = (res.p_e - res.target).norm();
                    res.residual = eq.residual;
                    res.q = eq.q;
                }
                Ok(_) => log::warn!(
                    "polishing moved to another equilibrium; keeping the optimizer's point"
                ),
                Err(Error::Interrupted) => return Err(Error::Interrupted),
                Err(e) => log::warn!("polishing the optimizer's equilibrium failed: {e}"),
            }
        }
        Ok(res)
    }

    /// Use `seeds` (equilibria of the seeding grid, [`super::seeds::compute_seeds`]): every
    /// ray and gap solve that a seed beats is repeated from it, the neighbour pass and the
    /// certificate include them.
    pub fn with_seeds(mut self, seeds: Arc<Seeds>) -> Self {
        self.solver.use_anchors(seeds.anchors());
        self.seeds = seeds;
        self
    }

    /// The seeds in use (none unless [`with_seeds`](Self::with_seeds)).
    pub fn seeds(&self) -> &Arc<Seeds> {
        &self.seeds
    }

    /// Rows changed by the neighbour pass since the last call (for progress and checkpoints).
    pub fn take_updated(&mut self) -> Vec<usize> {
        std::mem::take(&mut self.updated)
    }

    /// Total solves planned so far (rays, plus gap points once gaps are known).
    pub fn planned(&self) -> usize {
        self.rays.len() + self.gaps.len() * self.settings.gap_samples
    }

    /// Rows and solves done and planned ([`Tally`]).
    pub fn tally(&self) -> Tally {
        let n_s = self.settings.gap_samples;
        let solved_gap = |g: usize| self.gaps[g].repeat_of.is_none();
        let left = match self.phase {
            Phase::Sweep { next } => (next..self.rays.len())
                .filter(|&i| self.owns(i) && self.ray_mirror(i).is_none())
                .count(),
            Phase::Gaps { gap, sample } => (gap..self.gaps.len())
                .filter(|&g| solved_gap(g))
                .map(|g| if g == gap { n_s - sample.min(n_s) } else { n_s })
                .sum(),
            Phase::Pass { .. } | Phase::Done | Phase::Interrupted => 0,
        };
        Tally {
            done: self.points.len(),
            planned: self.planned(),
            solved: (self.counters.rays_done + self.counters.gap_solves)
                .saturating_sub(self.restored_solves),
            left,
        }
    }

    /// Run to completion, calling `progress` after each solve. Stops early (phase
    /// `Interrupted`) when `stop` becomes true.
    pub fn run(
        &mut self,
        stop: &AtomicBool,
        mut progress: impl FnMut(&Self, &BoundaryPoint),
    ) -> Result<()> {
        loop {
            if stop.load(Ordering::Relaxed) && !matches!(self.phase, Phase::Done) {
                self.phase = Phase::Interrupted;
                return Ok(());
            }
            // The solves watch `stop` (see `crate::stop`): one cut short records nothing.
            let step = match crate::stop::watching(stop, || self.step()) {
                Err(Error::Interrupted) => {
                    self.phase = Phase::Interrupted;
                    return Ok(());
                }
                r => r?,
            };
            for i in self.take_updated() {
                let p = self.points[i].clone();
                progress(self, &p);
            }
            match step {
                Some(i) => {
                    let p = self.points[i].clone();
                    progress(self, &p);
                }
                None => return Ok(()),
            }
        }
    }

    /// Seed every great circle of the sweep from the first ray (see [`BlockSeeding`]).
    pub fn with_block_seeding(mut self) -> Self {
        self.seeding = BlockSeeding::FirstRay;
        self
    }

    /// How warm starts chain through the sweep.
    pub fn seeding(&self) -> BlockSeeding {
        self.seeding
    }

    /// The warm state for sweep ray `next` (all earlier rays recorded): the last ray that
    /// ended acceptably, or with [`BlockSeeding::FirstRay`] the last such ray of the same
    /// great circle, else the first ray's.
    pub fn warm_for_ray(&self, next: usize) -> Option<&S::State> {
        self.warm_row(next).and_then(|i| self.states[i].as_ref())
    }

    fn warm_row(&self, next: usize) -> Option<usize> {
        self.warm_row_where(next, |i| self.states.get(i).is_some_and(|s| s.is_some()))
    }

    /// The row whose state ray `next` starts from, among the rows that are `usable`.
    fn warm_row_where(&self, next: usize, usable: impl Fn(usize) -> bool) -> Option<usize> {
        match self.seeding {
            BlockSeeding::Chain => self.last_good.filter(|&i| usable(i)),
            BlockSeeding::FirstRay => {
                if next == 0 {
                    return None;
                }
                // Copies are skipped: a threaded sweep's chains hold the solved rays only.
                let start = next - next % self.settings.n_z;
                (start.max(1)..next)
                    .rev()
                    .find(|&i| usable(i) && self.ray_mirror(i).is_none())
                    .or(Some(0).filter(|&i| usable(i)))
            }
        }
    }

    /// The warm state recorded for row `row`, if its solve ended acceptably.
    pub fn state(&self, row: usize) -> Option<&S::State> {
        self.states.get(row).and_then(|s| s.as_ref())
    }

    /// Record the solve of sweep ray `next`, which must be the next one (`Phase::Sweep {
    /// next }`): for callers that solve rays elsewhere (e.g. in worker threads) and hand the
    /// results back in order. Returns the row.
    pub fn record_ray(&mut self, next: usize, res: RayResult<S::State>) -> Result<usize> {
        self.record_ray_seeded(next, res, SeedWork::default())
    }

    /// [`record_ray`](Self::record_ray) of a solve done by [`solve_seeded`], with the work of
    /// its seed re-solves.
    pub fn record_ray_seeded(
        &mut self,
        next: usize,
        res: RayResult<S::State>,
        work: SeedWork,
    ) -> Result<usize> {
        if self.phase != (Phase::Sweep { next }) || next >= self.rays.len() {
            return Err(Error::internal(
                format!(
                    "record_ray({next}) out of order: the driver is at {:?}",
                    self.phase
                ),
                format!(
                    "the driver at {:?}, one of its {} rays",
                    Phase::Sweep { next },
                    self.rays.len()
                ),
            ));
        }
        let ray = self.rays[next];
        let res = self.polished(res)?;
        let row = self.record(res, PointKind::Ray, next, ray.theta_z, ray.theta_x);
        self.note_seed_work(row, work);
        self.counters.rays_done += 1;
        if self.points[row].label == PointLabel::Interior {
            return Err(Error::InvalidArgument(format!(
                "ray {next} reached its radiating point ({:.4}, {:.4}, {:.4}) m: the [rays] radius {} m is too small for this workspace",
                ray.v.x, ray.v.y, ray.v.z, self.settings.radius
            )));
        }
        self.phase = Phase::Sweep { next: next + 1 };
        Ok(row)
    }

    fn note_seed_work(&mut self, row: usize, work: SeedWork) {
        self.counters.seed_resolves += work.tries;
        self.counters.seed_resolve_seconds += work.time.as_secs_f64();
        if work.won {
            self.counters.seed_wins += 1;
            self.points[row].start = PointStart::Seed;
        }
    }

    /// End the sweep once every ray is recorded: move to the neighbour pass, or without it
    /// detect the gaps and move to the gap phase (or to `Done`). Does nothing in any other
    /// phase.
    pub fn finish_sweep(&mut self) {
        if self.phase
            == (Phase::Sweep {
                next: self.rays.len(),
            })
        {
            if self.settings.neighbour_pass {
                self.phase = Phase::Pass { after_gaps: false };
            } else {
                self.start_gaps();
            }
        }
    }

    /// End a neighbour pass without running (more of) it: to the gaps after the first, to
    /// `Done` after the second. Does nothing in any other phase.
    pub fn finish_pass(&mut self) {
        match self.phase {
            Phase::Pass { after_gaps: false } => self.start_gaps(),
            Phase::Pass { after_gaps: true } => self.phase = Phase::Done,
            _ => {}
        }
    }

    /// One transition; returns the row of the point it solved, or None when done.
    pub fn step(&mut self) -> Result<Option<usize>> {
        match self.phase {
            Phase::Sweep { next } if next < self.rays.len() => {
                let ray = self.rays[next];
                if !self.owns(next) {
                    // Another shard's ray: a placeholder row, dropped from the shard's output.
                    self.points.push(BoundaryPoint {
                        index: next,
                        kind: PointKind::Ray,
                        label: PointLabel::Failed,
                        parent: next,
                        theta_z: ray.theta_z,
                        theta_x: ray.theta_x,
                        v: ray.v,
                        p: Vector3::repeat(f64::NAN),
                        u: Vec::new(),
                        distance: f64::NAN,
                        status: None,
                        iterations: 0,
                        residual: f64::NAN,
                        wall_seconds: 0.0,
                        start: PointStart::NotSolved,
                        self_contact: false,
                    });
                    self.states.push(None);
                    self.copy_of.push(None);
                    self.phase = Phase::Sweep { next: next + 1 };
                    return self.step();
                }
                if self.ray_mirror(next).is_some() {
                    return self.record_ray_copy(next).map(Some);
                }
                // Where the threaded sweep starts its chains (ray 0, ray 1, every circle's
                // first solved ray), so the solver's history is the same in both.
                let circle = next - next % self.settings.n_z;
                if matches!(self.seeding, BlockSeeding::FirstRay)
                    && (circle.max(1)..next).all(|i| self.ray_mirror(i).is_some())
                {
                    self.solver.begin_chain();
                }
                let warm = self.warm_row(next).and_then(|i| self.states[i].as_ref());
                let (res, work) = solve_seeded(
                    self.solver,
                    ray.v,
                    warm,
                    &self.seeds,
                    self.settings.certificate_tol,
                    self.settings.max_residual,
                )?;
                self.record_ray_seeded(next, res, work).map(Some)
            }
            Phase::Sweep { .. } if self.shard.is_some() => {
                // A shard solves its share of the sweep only; gaps are filled after merging.
                self.phase = Phase::Done;
                Ok(None)
            }
            Phase::Sweep { .. } => {
                self.finish_sweep();
                // Gaps may open at rows put back by `restore`: give them warm states.
                self.rebuild_warm_states()?;
                self.step()
            }
            Phase::Gaps { gap, sample } => {
                let v = self.gap_target(gap, sample);
                if sample == 0 {
                    self.solver.begin_chain();
                }
                let warm = self
                    .gap_warm_row(gap, sample)
                    .and_then(|i| self.states[i].as_ref());
                let (res, work) = solve_seeded(
                    self.solver,
                    v,
                    warm,
                    &self.seeds,
                    self.settings.certificate_tol,
                    self.settings.max_residual,
                )?;
                self.record_gap_seeded(gap, sample, res, work).map(Some)
            }
            Phase::Pass { .. } => {
                self.run_pass(None)?;
                self.step()
            }
            Phase::Done | Phase::Interrupted => Ok(None),
        }
    }

    fn label_of(&self, res: &RayResult<S::State>) -> PointLabel {
        let interior_tol = self
            .settings
            .interior_tol
            .or(self.gap_threshold.map(|r| 1e-3 * r))
            .unwrap_or(1e-9 * self.settings.radius);
        if !acceptable(res, self.settings.max_residual) {
            PointLabel::Failed
        } else if res.distance <= interior_tol {
            PointLabel::Interior
        } else {
            PointLabel::Boundary
        }
    }

    fn label_count(&mut self, label: PointLabel) -> &mut usize {
        match label {
            PointLabel::Boundary => &mut self.counters.boundary,
            PointLabel::Interior => &mut self.counters.interior,
            PointLabel::Failed => &mut self.counters.failed,
            PointLabel::Excluded => &mut self.counters.excluded,
        }
    }

    /// The label and the self-contact flag of a solution: [`label_of`](Self::label_of), and
    /// [`PointLabel::Excluded`] for a self-intersecting one when the settings exclude those.
    pub(crate) fn label_and_contact(&self, res: &RayResult<S::State>) -> (PointLabel, bool) {
        let label = self.label_of(res);
        let contact = self.self_contact_of(res, label);
        if contact && self.settings.exclude_self_contact {
            (PointLabel::Excluded, true)
        } else {
            (label, contact)
        }
    }

    fn record(
        &mut self,
        res: RayResult<S::State>,
        kind: PointKind,
        parent: usize,
        theta_z: f64,
        theta_x: f64,
    ) -> usize {
        let (label, self_contact) = self.label_and_contact(&res);
        *self.label_count(label) += 1;
        self.counters.ipopt_iterations += res.total_iterations;
        let start = match res.start {
            RayStart::Warm => {
                self.counters.warm_starts += 1;
                PointStart::Warm
            }
            RayStart::Cold => {
                self.counters.cold_starts += 1;
                PointStart::Cold
            }
            RayStart::ColdAfterWarmFailure { .. } => {
                self.counters.cold_retries += 1;
                PointStart::ColdRetry
            }
        };
        let row = self.points.len();
        if label != PointLabel::Failed && kind == PointKind::Ray {
            self.last_good = Some(row);
        }
        self.points.push(BoundaryPoint {
            index: row,
            kind,
            label,
            parent,
            theta_z,
            theta_x,
            v: res.target,
            p: res.p_e,
            u: res.u,
            distance: res.distance,
            status: Some(res.status),
            iterations: res.total_iterations,
            residual: res.residual,
            wall_seconds: res.wall_time.as_secs_f64(),
            start,
            self_contact,
        });
        self.states.push(if label == PointLabel::Failed {
            None
        } else {
            res.state
        });
        self.copy_of.push(None);
        row
    }
}
