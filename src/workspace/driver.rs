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

mod pass;

pub use pass::{BatchSolve, MAX_PASS_ROUNDS, PassRound};

use super::boundary::{BoundaryPoint, PointKind, PointLabel};
use super::rays::{Ray, sweep};
use super::seeds::{SeedWork, Seeds, acceptable, solve_seeded};
use crate::error::{Error, Result};
use crate::fem::symmetry::Symmetry;
use crate::nlp::ipopt::IpoptStatus;
use crate::nlp::ray::{RayResult, RaySolver, RayStart};
use crate::statics::Model;
use crate::statics::{Start, StaticSolver};
use nalgebra::Vector3;
use serde::Serialize;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// Resolved sweep parameters (the scenario's `[rays]` with defaults filled in).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BoundarySettings {
    /// Centre of the sphere of radiating points (m).
    pub center: Vector3<f64>,
    /// Its radius (m).
    pub radius: f64,
    /// Rays per great circle.
    pub n_z: usize,
    /// Great circles.
    pub n_x: usize,
    /// Gap threshold r (m); None = 3π × (bounding-box diagonal of the sweep's boundary
    /// points) / n_z, three ray steps on a sphere of the workspace's size.
    pub gap_threshold: Option<f64>,
    /// Gap points per gap (n_s).
    pub gap_samples: usize,
    /// Distance under which a gap point counts as interior (m); None = 1e-3 × r.
    pub interior_tol: Option<f64>,
    /// Largest acceptable relative equilibrium residual of a solution. Default 1e-6.
    pub max_residual: f64,
    /// Seed grid values per tendon (0: no seeds); see [`crate::scenario::RaysSpec::seed_nd`].
    pub seed_nd: usize,
    /// Run the neighbour pass after the sweep and after gap filling.
    pub neighbour_pass: bool,
    /// Tolerance of the optimality certificate and of the re-solve triggers (m): a point or
    /// seed must be closer to a target than its solution by more than this. Default 1e-6.
    pub certificate_tol: f64,
    /// Copy the solutions of mirror-image rays and gaps (see
    /// [`crate::scenario::RaysSpec::mirror`]) when the model has a mirror symmetry.
    pub mirror: bool,
    /// Leave self-intersecting solutions out of the workspace (label
    /// [`PointLabel::Excluded`]); `[solver] self_contact = "exclude"`
    /// ([`crate::scenario::SelfContactMode`]). Default false: they are only flagged.
    pub exclude_self_contact: bool,
}

/// Fill in the defaults of `[rays]` for `model` and check that the sphere lies outside the
/// robot: the centre defaults to the effector's equilibrium at mid tensions and the radius to
/// twice the mesh's bounding-box diagonal.
pub fn resolve_settings(
    model: &Model,
    spec: &crate::scenario::RaysSpec,
    newton: crate::statics::NewtonSettings,
) -> Result<BoundarySettings> {
    let center = match spec.center {
        Some(c) => Vector3::from(c),
        None => {
            let u: Vec<f64> = model
                .tendons
                .iter()
                .map(|t| 0.5 * (t.min_tension + t.max_tension))
                .collect();
            let mut s = StaticSolver::new(model, newton)?;
            let eq = s.solve(model, &u, Start::Rest)?;
            model.effector_position(&eq.q)
        }
    };
    let radius = spec.radius.unwrap_or(2.0 * model.size());
    // Every node of the robot at rest must be well inside the sphere: the workspace of the tip
    // cannot be judged from radiating points that sit inside the robot.
    let far = model
        .mesh
        .nodes
        .iter()
        .map(|p| (p - center).norm())
        .fold(0.0, f64::max);
    // Scenario errors without a location: the caller places them with `Scenario::locate`.
    let rays_error = |field: &str, message: String| Error::Scenario {
        location: Default::default(),
        field: field.into(),
        message,
    };
    if radius <= far {
        return Err(rays_error(
            "rays.radius",
            format!(
                "radius {radius} m leaves radiating points inside the robot: the farthest node is {far:.4} m from the centre ({:.4}, {:.4}, {:.4}); use a radius above {:.4} m (e.g. twice that)",
                center.x, center.y, center.z, far
            ),
        ));
    }
    let n_rays = spec.n_z.checked_mul(spec.n_x);
    if !n_rays.is_some_and(|n| (1..=crate::scenario::MAX_RAYS).contains(&n)) {
        return Err(rays_error(
            "rays.n_z",
            format!(
                "n_z = {} and n_x = {} give {} rays: there must be between 1 and {}",
                spec.n_z,
                spec.n_x,
                n_rays.map_or("too many".to_string(), |n| n.to_string()),
                crate::scenario::MAX_RAYS
            ),
        ));
    }
    Ok(BoundarySettings {
        center,
        radius,
        n_z: spec.n_z,
        n_x: spec.n_x,
        gap_threshold: spec.gap_threshold,
        gap_samples: spec.gap_samples,
        interior_tol: spec.interior_tol,
        max_residual: 1e-6,
        seed_nd: spec.seed_nd.unwrap_or_else(|| {
            super::seeds::default_seed_nd(model.n_tendons(), spec.n_z * spec.n_x)
        }),
        neighbour_pass: spec.neighbour_pass,
        certificate_tol: 1e-6,
        mirror: spec.mirror,
        exclude_self_contact: false,
    })
}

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

/// A detected gap between consecutive boundary points `a` and `b` (indices into the points).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Gap {
    /// Row of the earlier point.
    pub a: usize,
    /// Row of the later point.
    pub b: usize,
    /// Their distance (m).
    pub length: f64,
    /// `Some(i)`: the same segment as the earlier gap `i`, its two ends within half the
    /// certificate tolerance of gap i's (in either order). Rays that end on a vertex of the
    /// workspace return the same point, so one jump is often met again by other great
    /// circles. Its points are copies of gap i's (same targets, same solutions), not solved
    /// again.
    pub repeat_of: Option<usize>,
    /// The repeated gap runs the other way (this gap's `a` is gap i's `b`).
    pub reversed: bool,
    /// With `repeat_of`: `Some(s)` when this gap is the mirror image of gap i under the
    /// model's symmetry `s` ([`BoundaryDriver::symmetries`]) rather than the same segment: its
    /// points are gap i's, mirrored.
    pub mirror: Option<usize>,
}

/// Status of the placeholder rows a shard keeps for other shards' rays.
pub const SKIPPED: &str = "skipped";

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

    /// Copy mirror-image solutions: with `symmetries` of the model
    /// ([`crate::fem::symmetry::symmetries`]), a ray whose target is, to 1e-9 of the radius,
    /// the mirror image of an earlier ray's target gets that ray's solution mirrored instead
    /// of a solve (a failed one is copied as failed, for the neighbour pass to retry), and a gap whose ends are the mirror images of
    /// an earlier gap's gets that gap's points mirrored. Does nothing when
    /// `settings.mirror` is false, for a shard, or when the sphere's centre is off the
    /// planes (no target is then another's image). Call before the first solve.
    pub fn with_symmetries(mut self, symmetries: Vec<Symmetry>) -> Self {
        if !self.settings.mirror || self.shard.is_some() || !self.points.is_empty() {
            return self;
        }
        let tol = 1e-9 * self.settings.radius;
        let n = self.rays.len();
        let mut mirror = vec![None; n];
        for (i, ray) in self.rays.iter().enumerate() {
            for (k, sym) in symmetries.iter().enumerate() {
                let image = sym.point(&ray.v);
                // The rays are few (at most MAX_RAYS): a linear search is fine.
                if let Some(j) = (0..i).find(|&j| (self.rays[j].v - image).norm() <= tol)
                    && mirror[i].is_none_or(|(j0, _)| j < j0)
                {
                    mirror[i] = Some((j, k));
                }
            }
        }
        // A copy's source must be solved, not a copy itself (possible only with two
        // symmetries, whose composition is not used): such a ray is solved.
        for i in 0..n {
            if mirror[i].is_some_and(|(j, _)| mirror[j].is_some()) {
                mirror[i] = None;
            }
        }
        let copies = mirror.iter().filter(|m| m.is_some()).count();
        if copies > 0 {
            for s in &symmetries {
                log::info!("model symmetry: {}", s.describe());
            }
            log::info!(
                "{copies} of {n} rays are mirror images of earlier rays: their solutions are copied"
            );
        }
        self.ray_mirror = mirror;
        self.symmetries = symmetries;
        self
    }

    /// The model's symmetries in use ([`with_symmetries`](Self::with_symmetries)).
    pub fn symmetries(&self) -> &[Symmetry] {
        &self.symmetries
    }

    /// For sweep ray `i` whose solution is copied: the ray it mirrors and the symmetry.
    pub fn ray_mirror(&self, i: usize) -> Option<(usize, usize)> {
        self.ray_mirror.get(i).copied().flatten()
    }

    /// For row `row`, while it is a mirrored copy: the row it copies and the symmetry.
    pub fn copy_of(&self, row: usize) -> Option<(usize, usize)> {
        self.copy_of.get(row).copied().flatten()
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

    /// Solve only shard `index` of `count` of the sweep: the great circles `c` with
    /// `c % count == index` (and ray 0, which seeds every circle, in every shard; it is
    /// reported by shard 0 only). Implies [`BlockSeeding::FirstRay`]; no gap filling (that
    /// happens when the shards are merged). The other rays appear as placeholder rows with
    /// status [`SKIPPED`], which [`shard_points`](Self::shard_points) leaves out.
    pub fn with_shard(mut self, index: usize, count: usize) -> Result<Self> {
        if count == 0 || index >= count {
            return Err(Error::Usage(format!(
                "shard {index}/{count}: need 0 <= index < count"
            )));
        }
        self.seeding = BlockSeeding::FirstRay;
        self.shard = Some((index, count));
        Ok(self)
    }

    /// Whether this run solves sweep ray `i` (always true without a shard).
    pub fn owns(&self, i: usize) -> bool {
        match self.shard {
            None => true,
            Some((k, n)) => i == 0 || (i / self.settings.n_z) % n == k,
        }
    }

    /// The rows this shard reports: its own rays (ray 0 in shard 0 only).
    pub fn shard_points(&self) -> Vec<BoundaryPoint> {
        self.points
            .iter()
            .filter(|p| p.status != SKIPPED)
            .filter(|p| match self.shard {
                Some((k, _)) => p.index != 0 || k == 0,
                None => true,
            })
            .cloned()
            .collect()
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
            return Err(Error::Usage(format!(
                "record_ray({next}) out of order: the driver is at {:?}",
                self.phase
            )));
        }
        let ray = self.rays[next];
        let res = self.polished(res)?;
        let row = self.record(res, PointKind::Ray, next, ray.theta_z, ray.theta_x);
        self.note_seed_work(row, work);
        self.counters.rays_done += 1;
        if self.points[row].label == PointLabel::Interior {
            return Err(Error::Usage(format!(
                "ray {next} reached its radiating point ({:.4}, {:.4}, {:.4}) m: the [rays] radius {} m is too small for this workspace",
                ray.v.x, ray.v.y, ray.v.z, self.settings.radius
            )));
        }
        self.phase = Phase::Sweep { next: next + 1 };
        Ok(row)
    }

    /// Record sweep ray `next` (the next one) as the mirror image of the ray it mirrors
    /// ([`ray_mirror`](Self::ray_mirror)), which is recorded: its tip, tensions and warm state
    /// mirrored, its own target and distance, start `mirror`, no iterations. Returns the row.
    pub fn record_ray_copy(&mut self, next: usize) -> Result<usize> {
        let Some((src, k)) = self.ray_mirror(next) else {
            return Err(Error::Usage(format!("ray {next} is not a mirror image")));
        };
        if self.phase != (Phase::Sweep { next }) {
            return Err(Error::Usage(format!(
                "record_ray_copy({next}) out of order: the driver is at {:?}",
                self.phase
            )));
        }
        let ray = self.rays[next];
        let row = self.push_mirrored(src, k, ray.v);
        let p = &mut self.points[row];
        (p.kind, p.parent, p.theta_z, p.theta_x) = (PointKind::Ray, next, ray.theta_z, ray.theta_x);
        self.counters.ray_copies += 1;
        self.phase = Phase::Sweep { next: next + 1 };
        Ok(row)
    }

    /// Push a new row, the mirror image under symmetry `k` of row `src`, for target `v`
    /// (kind, parent and angles as `src`'s until the caller sets them).
    fn push_mirrored(&mut self, src: usize, k: usize, v: Vector3<f64>) -> usize {
        let row = self.points.len();
        let mut p = self.points[src].clone();
        p.index = row;
        p.v = v;
        p.iterations = 0;
        p.wall_seconds = 0.0;
        p.start = "mirror".into();
        let state = self.mirror_into(src, k, &mut p);
        *self.label_count(p.label) += 1;
        self.points.push(p);
        self.states.push(state);
        self.copy_of.push(Some((src, k)));
        row
    }

    /// Make `p` (a row for its own target `p.v`) the mirror image under symmetry `k` of row
    /// `src`: its label, tip, tensions, distance, status and residual. Returns the mirrored
    /// warm state.
    fn mirror_into(&self, src: usize, k: usize, p: &mut BoundaryPoint) -> Option<S::State> {
        let (sym, q) = (&self.symmetries[k], &self.points[src]);
        p.label = q.label;
        p.p = sym.point(&q.p);
        p.u = sym.u(&q.u);
        p.distance = (p.p - p.v).norm();
        p.status.clone_from(&q.status);
        p.residual = q.residual;
        // The mirror image of a body that passes through itself passes through itself.
        p.self_contact = q.self_contact;
        self.states[src]
            .as_ref()
            .and_then(|st| self.solver.mirror_state(st, sym))
    }

    /// After row `src` changed (the neighbour pass), make its mirrored copies its mirror
    /// image again.
    fn refresh_copies(&mut self, src: usize) {
        for row in 0..self.points.len() {
            let Some((s, k)) = self.copy_of(row).filter(|&(s, _)| s == src) else {
                continue;
            };
            let mut p = self.points[row].clone();
            let state = self.mirror_into(s, k, &mut p);
            *self.label_count(self.points[row].label) -= 1;
            *self.label_count(p.label) += 1;
            self.points[row] = p;
            self.states[row] = state;
            self.updated.push(row);
        }
    }

    fn note_seed_work(&mut self, row: usize, work: SeedWork) {
        self.counters.seed_resolves += work.tries;
        self.counters.seed_resolve_seconds += work.time.as_secs_f64();
        if work.won {
            self.counters.seed_wins += 1;
            self.points[row].start = "seed".into();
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

    fn start_gaps(&mut self) {
        self.detect_gaps();
        self.phase = if self.gaps.is_empty() {
            self.after_gaps()
        } else {
            Phase::Gaps { gap: 0, sample: 0 }
        };
    }

    /// The phase after gap filling: the second neighbour pass, or done.
    fn after_gaps(&self) -> Phase {
        if self.settings.neighbour_pass && !self.gaps.is_empty() {
            Phase::Pass { after_gaps: true }
        } else {
            Phase::Done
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

    /// Target of sample `sample` of gap `gap`: evenly spaced on the segment between the gap's
    /// two boundary points.
    /// A repeated gap's targets are those of the gap it repeats (mirrored, for a mirror
    /// image).
    pub fn gap_target(&self, gap: usize, sample: usize) -> Vector3<f64> {
        if let Some((i, k)) = self.repeated_sample(gap, sample) {
            let v = self.gap_target(i, k);
            return match self.gaps[gap].mirror {
                Some(s) => self.symmetries[s].point(&v),
                None => v,
            };
        }
        let g = self.gaps[gap];
        let (pa, pb) = (self.points[g.a].p, self.points[g.b].p);
        let f = (sample + 1) as f64 / (self.settings.gap_samples + 1) as f64;
        pa + (pb - pa) * f
    }

    /// For a repeated gap, the gap and sample it copies.
    fn repeated_sample(&self, gap: usize, sample: usize) -> Option<(usize, usize)> {
        let g = self.gaps[gap];
        let n_s = self.settings.gap_samples;
        g.repeat_of
            .map(|i| (i, if g.reversed { n_s - 1 - sample } else { sample }))
    }

    /// Row of sample `sample` of gap `gap` (rays first, then each gap's samples in order).
    fn gap_row(&self, gap: usize, sample: usize) -> usize {
        self.rays.len() + gap * self.settings.gap_samples + sample
    }

    /// The gaps whose points are solved (not copies of another gap's), in order.
    pub fn solved_gaps(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.gaps.len()).filter(|&g| self.gaps[g].repeat_of.is_none())
    }

    /// While the next gap repeats an earlier one, record copies of that gap's points.
    fn copy_repeated_gaps(&mut self) {
        while let Phase::Gaps { gap, sample: 0 } = self.phase {
            if self.gaps[gap].repeat_of.is_none() {
                return;
            }
            let g = self.gaps[gap];
            let parent = self.points[g.b].parent;
            let (tz, tx) = (self.points[g.b].theta_z, self.points[g.b].theta_x);
            for k in 0..self.settings.gap_samples {
                let (i, j) = self.repeated_sample(gap, k).expect("a repeated gap");
                let src = self.gap_row(i, j);
                if let Some(s) = g.mirror {
                    let v = self.gap_target(gap, k);
                    let row = self.push_mirrored(src, s, v);
                    let p = &mut self.points[row];
                    (p.parent, p.theta_z, p.theta_x) = (parent, tz, tx);
                    self.counters.gap_copies += 1;
                    continue;
                }
                let row = self.points.len();
                let mut p = self.points[src].clone();
                p.index = row;
                p.parent = parent;
                p.theta_z = tz;
                p.theta_x = tx;
                p.iterations = 0;
                p.wall_seconds = 0.0;
                p.start = "copy".into();
                *self.label_count(p.label) += 1;
                self.points.push(p);
                self.states.push(self.states[src].clone());
                self.copy_of.push(None);
                self.counters.gap_copies += 1;
            }
            self.phase = self.after_gap(gap);
        }
    }

    /// The phase after the last sample of gap `gap`.
    fn after_gap(&self, gap: usize) -> Phase {
        if gap + 1 < self.gaps.len() {
            Phase::Gaps {
                gap: gap + 1,
                sample: 0,
            }
        } else {
            self.after_gaps()
        }
    }

    /// The warm state for a gap sample: the previous sample of the same gap if it did not
    /// fail, else the gap's first boundary point. (Gaps are independent of each other.)
    pub fn gap_warm(&self, gap: usize, sample: usize) -> Option<&S::State> {
        self.gap_warm_row(gap, sample)
            .and_then(|i| self.states[i].as_ref())
    }

    fn gap_warm_row(&self, gap: usize, sample: usize) -> Option<usize> {
        let g = self.gaps[gap];
        let prev = (sample > 0).then(|| self.points.len() - 1);
        prev.filter(|&i| self.points[i].label != PointLabel::Failed)
            .or(Some(g.a))
    }

    /// Record the solve of sample `sample` of gap `gap`, which must be the next one
    /// (`Phase::Gaps { gap, sample }`). Returns the row.
    pub fn record_gap(
        &mut self,
        gap: usize,
        sample: usize,
        res: RayResult<S::State>,
    ) -> Result<usize> {
        self.record_gap_seeded(gap, sample, res, SeedWork::default())
    }

    /// [`record_gap`](Self::record_gap) of a solve done by [`solve_seeded`].
    pub fn record_gap_seeded(
        &mut self,
        gap: usize,
        sample: usize,
        res: RayResult<S::State>,
        work: SeedWork,
    ) -> Result<usize> {
        if self.phase != (Phase::Gaps { gap, sample }) {
            return Err(Error::Usage(format!(
                "record_gap({gap}, {sample}) out of order: the driver is at {:?}",
                self.phase
            )));
        }
        let g = self.gaps[gap];
        let n_s = self.settings.gap_samples;
        let res = self.polished(res)?;
        let parent = self.points[g.b].parent;
        let (tz, tx) = (self.points[g.b].theta_z, self.points[g.b].theta_x);
        let row = self.record(res, PointKind::Gap, parent, tz, tx);
        self.note_seed_work(row, work);
        self.counters.gap_solves += 1;
        self.phase = if sample + 1 < n_s {
            Phase::Gaps {
                gap,
                sample: sample + 1,
            }
        } else {
            self.after_gap(gap)
        };
        self.copy_repeated_gaps();
        Ok(row)
    }

    /// Put back a point of an earlier, interrupted run of the same sweep: it must be the next
    /// row (the rows of a run are always a prefix of the full run's rows). Its label, counters
    /// and the phase advance as if it had just been solved; its warm state is rebuilt later by
    /// [`rebuild_warm_states`](Self::rebuild_warm_states).
    pub fn restore(&mut self, p: &BoundaryPoint) -> Result<()> {
        let bad = |what: String| Err(Error::Usage(format!("cannot resume: {what}")));
        // A repeated gap's copies were recorded with the gap they repeat: check them.
        if p.kind == PointKind::Gap
            && let Some(q) = self.points.get(p.index)
            && q.kind == PointKind::Gap
            && (q.start == "copy" || q.start == "mirror")
        {
            if (q.v - p.v).norm() > self.settings.certificate_tol {
                return bad(format!("row {} targets another gap point", p.index));
            }
            return Ok(());
        }
        if p.index != self.points.len() {
            return bad(format!(
                "row {} is out of order (expected {})",
                p.index,
                self.points.len()
            ));
        }
        if p.kind == PointKind::Gap {
            // The rows were written after the first neighbour pass: do not run it again.
            self.finish_sweep();
            if self.phase == (Phase::Pass { after_gaps: false }) {
                self.finish_pass();
            }
        }
        if p.start == "mirror" {
            // A ray copied from its mirror image: copy it again from the row put back.
            let row = match self.phase {
                Phase::Sweep { next }
                    if p.kind == PointKind::Ray && self.ray_mirror(next).is_some() =>
                {
                    self.record_ray_copy(next)?
                }
                phase => {
                    return bad(format!(
                        "row {} is a mirror copy, which does not fit the run at {phase:?} (different settings?)",
                        p.index
                    ));
                }
            };
            let q = &self.points[row];
            if q.label != p.label || (q.p - p.p).norm() > self.settings.certificate_tol {
                return bad(format!(
                    "row {} is a mirror copy of row {} but differs from it",
                    p.index,
                    self.copy_of(row).map_or(0, |c| c.0)
                ));
            }
            return Ok(());
        }
        let status = IpoptStatus::from_name(&p.status)
            .ok_or_else(|| Error::Usage(format!("cannot resume: unknown status `{}`", p.status)))?;
        let start = match p.start.as_str() {
            // Re-solves from a seed or a neighbour are warm starts.
            "warm" | "seed" | "neighbour" => RayStart::Warm,
            "cold" => RayStart::Cold,
            "cold-retry" => RayStart::ColdAfterWarmFailure {
                warm_status: IpoptStatus::Unknown(0),
                warm_iterations: 0,
            },
            s => return bad(format!("unknown start `{s}`")),
        };
        let res = RayResult {
            target: p.v,
            p_e: p.p,
            u: p.u.clone(),
            q: Vec::new(),
            distance: p.distance,
            status,
            iterations: p.iterations,
            total_iterations: p.iterations,
            residual: p.residual,
            wall_time: std::time::Duration::from_secs_f64(p.wall_seconds.max(0.0)),
            start,
            state: None,
        };
        let row = match (self.phase, p.kind) {
            (Phase::Sweep { next }, PointKind::Ray) if next < self.rays.len() => {
                if (self.rays[next].v - p.v).norm() > 1e-12 * (1.0 + p.v.norm()) {
                    return bad(format!("row {} targets another radiating point", p.index));
                }
                self.record_ray(next, res)?
            }
            (Phase::Gaps { gap, sample }, PointKind::Gap) => {
                let v = self.gap_target(gap, sample);
                if (v - p.v).norm() > 1e-9 * (1.0 + p.v.norm()) {
                    return bad(format!("row {} targets another gap point", p.index));
                }
                self.record_gap(gap, sample, res)?
            }
            (phase, kind) => {
                return bad(format!(
                    "row {} ({}) does not fit the run at {phase:?}",
                    p.index,
                    kind.as_str()
                ));
            }
        };
        if self.points[row].label != p.label {
            return bad(format!(
                "row {} was labelled {} but is {} now (different settings?)",
                p.index,
                p.label.as_str(),
                self.points[row].label.as_str()
            ));
        }
        self.points[row].wall_seconds = p.wall_seconds;
        self.points[row].start = p.start.clone();
        Ok(())
    }

    /// [`restore`](Self::restore) every row of an interrupted run, then
    /// [`rebuild_warm_states`](Self::rebuild_warm_states) for the rest of it.
    pub fn restore_all(&mut self, rows: &[BoundaryPoint]) -> Result<()> {
        for p in rows {
            self.restore(p)?;
        }
        self.restored_solves = self.counters.rays_done + self.counters.gap_solves;
        self.rebuild_warm_states()?;
        Ok(())
    }

    /// Rebuild (by an equilibrium solve at their tensions) the warm states that the rest of
    /// the run will start from, for rows put back by [`restore`](Self::restore). Returns how
    /// many were rebuilt.
    pub fn rebuild_warm_states(&mut self) -> Result<usize> {
        let mut need: Vec<usize> = Vec::new();
        match self.phase {
            Phase::Sweep { next } if next < self.rays.len() => {
                // Every non-failed row can have its state rebuilt.
                need.extend(
                    self.warm_row_where(next, |i| self.points[i].label != PointLabel::Failed),
                );
                if self.seeding == BlockSeeding::FirstRay && !self.points.is_empty() {
                    need.push(0);
                }
            }
            Phase::Sweep { .. } => {
                self.finish_sweep();
                return self.rebuild_warm_states();
            }
            Phase::Gaps { gap, sample } => {
                if sample > 0 {
                    need.push(self.points.len() - 1);
                }
                need.extend(self.gaps[gap..].iter().map(|g| g.a));
            }
            Phase::Pass { .. } | Phase::Done | Phase::Interrupted => {}
        }
        need.sort_unstable();
        need.dedup();
        let mut rebuilt = 0;
        for i in need {
            if self.states[i].is_none() && self.points[i].label != PointLabel::Failed {
                let u = self.points[i].u.clone();
                self.states[i] = self.solver.state_at(&u)?;
                rebuilt += 1;
            }
        }
        Ok(rebuilt)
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
                        status: SKIPPED.into(),
                        iterations: 0,
                        residual: f64::NAN,
                        wall_seconds: 0.0,
                        start: "none".into(),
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

    fn detect_gaps(&mut self) {
        let n = self.rays.len();
        let good: Vec<usize> = (0..n)
            .filter(|&i| self.points[i].label == PointLabel::Boundary)
            .collect();
        // Default r: three times the arc one ray step sweeps on a sphere the size of the
        // boundary found (its bounding-box diagonal): a gap is a jump of several ray steps.
        // (The median spacing would be useless here: rays that end on a vertex of the
        // workspace, where tensions sit at their bounds, all return the same point.)
        let r = self.settings.gap_threshold.unwrap_or_else(|| {
            let mut lo = Vector3::repeat(f64::INFINITY);
            let mut hi = Vector3::repeat(f64::NEG_INFINITY);
            for &i in &good {
                lo = lo.inf(&self.points[i].p);
                hi = hi.sup(&self.points[i].p);
            }
            let extent = if good.is_empty() {
                0.0
            } else {
                (hi - lo).norm()
            };
            3.0 * std::f64::consts::PI * extent / self.settings.n_z as f64
        });
        self.gap_threshold = Some(r);
        if self.settings.gap_samples == 0 {
            return;
        }
        // Ends closer than this are the same point: a copied gap point is then also within
        // the certificate tolerance of the answer for the gap's own target.
        let same = 0.5 * self.settings.certificate_tol;
        // An earlier gap's ends as they are (None) or mirrored by each symmetry.
        let maps: Vec<Option<usize>> = std::iter::once(None)
            .chain((0..self.symmetries.len()).map(Some))
            .collect();
        for w in good.windows(2) {
            let (pa, pb) = (self.points[w[0]].p, self.points[w[1]].p);
            let d = (pb - pa).norm();
            if d > r && r > 0.0 {
                // The same segment as an earlier solved gap, or its mirror image.
                let repeat = self.gaps.iter().enumerate().find_map(|(i, g)| {
                    if g.repeat_of.is_some() {
                        return None;
                    }
                    maps.iter().find_map(|&m| {
                        let map = |p: Vector3<f64>| match m {
                            Some(s) => self.symmetries[s].point(&p),
                            None => p,
                        };
                        let (qa, qb) = (map(self.points[g.a].p), map(self.points[g.b].p));
                        if (pa - qa).norm() <= same && (pb - qb).norm() <= same {
                            Some((i, false, m))
                        } else if (pa - qb).norm() <= same && (pb - qa).norm() <= same {
                            Some((i, true, m))
                        } else {
                            None
                        }
                    })
                });
                self.gaps.push(Gap {
                    a: w[0],
                    b: w[1],
                    length: d,
                    repeat_of: repeat.map(|r| r.0),
                    reversed: repeat.is_some_and(|r| r.1),
                    mirror: repeat.and_then(|r| r.2),
                });
            }
        }
        self.counters.gaps = self.gaps.len();
        if !self.gaps.is_empty() {
            log::info!(
                "{} gaps longer than r = {r:.3e} m: filling each with {} points",
                self.gaps.len(),
                self.settings.gap_samples
            );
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
                "warm"
            }
            RayStart::Cold => {
                self.counters.cold_starts += 1;
                "cold"
            }
            RayStart::ColdAfterWarmFailure { .. } => {
                self.counters.cold_retries += 1;
                "cold-retry"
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
            status: res.status.as_str().to_string(),
            iterations: res.total_iterations,
            residual: res.residual,
            wall_seconds: res.wall_time.as_secs_f64(),
            start: start.to_string(),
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
