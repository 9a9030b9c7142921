//! End-to-end runs used by the CLI and by library users: the boundary sweep with its output
//! files, and the single-target reachability question.
//!
//! The files: this one holds the runs and their summary; `options.rs` the solver and thread
//! options; `executor.rs` the threaded sweep of the reduced solver; `reach.rs` the
//! single-target question; `fingerprint.rs` the inputs' fingerprint; `shards.rs` sharded
//! sweeps and their merge.

mod fingerprint;
mod options;
mod reach;
mod shards;

pub use fingerprint::{
    InputParts, inputs_fingerprint, inputs_fingerprints, run_fingerprint, run_fingerprints,
};
pub use options::{RunOptions, SolverKind};
pub use reach::{ReachAnswer, reach, reach_with};
pub use shards::{merge_shards, run_boundary_shard};

use super::boundary::{BoundaryPoint, status_word};
use super::certificate::ClosestPointCheck;
pub(crate) use super::driver::unless_stopped;
use super::driver::{
    BoundaryDriver, BoundarySettings, Counters, Executor, PassRound, Phase, Tally, Threads,
    resolve_settings,
};
pub use super::output::write_boundary_outputs;
use super::seeds::{Seeds, compute_seed_plan_mirrored};
use crate::error::{Error, Result};
use crate::nlp::ipopt::kkt::{self, KktCounters};
use crate::nlp::ray::FullSpaceRaySolver;
use crate::nlp::reduced::{EvalCounters, ReducedRaySolver, ReducedSettings};
use crate::nlp::solver::RaySolver;
use crate::scenario::Scenario;
use crate::statics::Model;
pub use crate::statics::model::{MeshSize, mesh_size};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// What `boundary` reports in `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct BoundarySummary {
    /// The scenario file.
    pub scenario: Option<PathBuf>,
    /// softreach version.
    pub tool_version: String,
    /// Ipopt version (from pkg-config at build time).
    pub ipopt_version: String,
    /// Ray solver: `full` or `reduced` ([`SolverKind`]).
    pub solver: String,
    /// What that solver does, in words.
    pub solver_description: String,
    /// Worker threads of the sweep.
    pub threads: usize,
    /// Mesh size.
    pub mesh: MeshSize,
    /// Resolved `[rays]` settings.
    pub rays: BoundarySettings,
    /// The gap threshold r actually used (m).
    pub gap_threshold: Option<f64>,
    /// Operations as in the paper's Table I: rays + gap solves.
    pub operations: Operations,
    /// Points per optimizer status.
    pub status_counts: BTreeMap<String, usize>,
    /// Rows (boundary or interior) whose equilibrium passes through itself or has the
    /// effector inside the body: unphysical, since the model has no contact forces (the
    /// `self_contact` column of `boundary.csv`).
    pub self_contact: usize,
    /// Counters (labels, warm/cold starts, iterations).
    pub counters: Counters,
    /// Mean optimizer iterations per solve (Ipopt's, or projected Newton's).
    pub mean_iterations: f64,
    /// Sparse numeric factorizations of the stiffness matrix over the run (reduced solver
    /// only; the full-space solver's factorizations happen inside Ipopt's MUMPS).
    pub factorizations: Option<usize>,
    /// Equilibrium solves (reduced solver only).
    pub equilibria: Option<usize>,
    /// The reduced solver's work counters (equilibria, factorizations, chord and Newton
    /// iterations, fallbacks, Hessians).
    pub reduced_work: Option<EvalCounters>,
    /// The full-space solver's KKT factorizations during this run: by the structured solver,
    /// handed to MUMPS, and right-hand sides solved (None for the reduced solver; all zero
    /// with [`KktSolver::Mumps`](crate::nlp::ipopt::kkt::KktSolver::Mumps), whose factorizations MUMPS does without counting).
    pub kkt: Option<KktCounters>,
    /// Wall time of the whole run inside the process (s), set-up included.
    pub wall_seconds: f64,
    /// Wall time spent in ray and gap solves (s).
    pub solve_seconds: f64,
    /// Mean wall time per solve (s).
    pub seconds_per_solve: f64,
    /// True when the run was stopped before finishing.
    pub interrupted: bool,
    /// The seeds: grid values per tendon, equilibria kept, grid points without equilibrium,
    /// wall time.
    pub seeding: SeedingSummary,
    /// Rounds of the neighbour passes.
    pub pass_rounds: Vec<PassRound>,
    /// The optimality certificate: every solved point against every point found and every
    /// seed (min_w ‖w − v_i‖ − d_i; violations are points beaten by more than `tol`).
    pub certificate: ClosestPointCheck,
}

/// What the seeding step did.
#[derive(Debug, Clone, Default, Serialize)]
pub struct SeedingSummary {
    /// `grid` or `sobol` (`[rays] seeds`).
    pub kind: crate::scenario::SeedKind,
    /// Grid values per tendon (0: off, or Sobol seeds).
    pub n_d: usize,
    /// Sobol points among the seeds' inputs (Sobol seeds; 0 for a grid).
    pub count: usize,
    /// Input vectors solved: `n_d^n_u`, or the Sobol points and the n_u + 1 corners.
    pub planned: usize,
    /// Seeds kept (converged grid points).
    pub seeds: usize,
    /// Grid points without equilibrium.
    pub failed: usize,
    /// Grid points left out because their equilibrium self-intersects (`[solver]
    /// self_contact = "exclude"`).
    pub excluded: usize,
    /// Wall time of the forward run (s).
    pub seconds: f64,
    /// Seeds copied from their mirror image instead of solved (with `[rays] mirror`).
    pub mirrored: usize,
}

impl From<&Seeds> for SeedingSummary {
    fn from(s: &Seeds) -> Self {
        SeedingSummary {
            kind: s.kind,
            n_d: s.n_d,
            count: s.count,
            planned: s.planned,
            seeds: s.points.len(),
            failed: s.failed,
            excluded: s.excluded,
            seconds: s.wall_seconds,
            mirrored: s.mirrored,
        }
    }
}

/// Operation counts (the paper's Table I).
#[derive(Debug, Clone, Serialize)]
pub struct Operations {
    /// Ray solves.
    pub rays: usize,
    /// Rays whose solution is the mirror image of an earlier ray's, not solved (see
    /// [`BoundaryDriver::with_symmetries`](super::driver::BoundaryDriver::with_symmetries)).
    pub ray_copies: usize,
    /// Gap-filling solves.
    pub gap_solves: usize,
    /// Gap points copied from a gap that repeats or mirrors another, not solved (see
    /// [`Gap::repeat_of`](super::driver::Gap::repeat_of)).
    pub gap_copies: usize,
    /// Total optimizer solves.
    pub total: usize,
}

/// A finished (or interrupted) boundary run.
#[derive(Debug, Clone)]
pub struct BoundaryRun {
    /// Every point, in row order.
    pub points: Vec<BoundaryPoint>,
    /// The summary.
    pub summary: BoundarySummary,
}

/// Sweep the boundary of `scenario`'s model with the default ray solver
/// ([`SolverKind::default`]) in one thread; see [`run_boundary_with`].
pub fn run_boundary(
    scenario: &Scenario,
    model: &Model,
    settings: BoundarySettings,
    stop: &AtomicBool,
    progress: impl FnMut(usize, usize, &BoundaryPoint),
) -> Result<BoundaryRun> {
    run_boundary_with(
        scenario,
        model,
        settings,
        RunOptions::default(),
        stop,
        progress,
    )
}

/// Sweep the boundary of `scenario`'s model with the given solver and threads (a
/// [`SolverKind`] alone means one thread). `stop` ends the run early (finished points are
/// kept); `progress(done, planned, point)` is called after every recorded solve, in row order.
pub fn run_boundary_with(
    scenario: &Scenario,
    model: &Model,
    settings: BoundarySettings,
    options: impl Into<RunOptions>,
    stop: &AtomicBool,
    progress: impl FnMut(usize, usize, &BoundaryPoint),
) -> Result<BoundaryRun> {
    resume_boundary(scenario, model, settings, options, &[], stop, progress)
}

/// Continue an interrupted run: `previous` are its rows (a prefix of the full run's rows, as
/// written to `boundary.csv` when it stopped); they are put back unchanged, the warm states
/// the rest needs are rebuilt by equilibrium solves at their tensions, and only the missing
/// points are solved. With the same scenario and settings the result has the rows of an
/// uninterrupted run (the continued chains start from rebuilt states, so values agree to the
/// solvers' tolerance).
pub fn resume_boundary(
    scenario: &Scenario,
    model: &Model,
    settings: BoundarySettings,
    options: impl Into<RunOptions>,
    previous: &[BoundaryPoint],
    stop: &AtomicBool,
    mut progress: impl FnMut(usize, usize, &BoundaryPoint),
) -> Result<BoundaryRun> {
    resume_tallied(
        scenario,
        model,
        settings,
        options,
        previous,
        stop,
        |t, p| progress(t.done, t.planned, p),
    )
}

/// [`resume_boundary`] whose progress callback sees the run's [`Tally`] (solves done and left
/// beside rows, for an estimate of the time left).
pub(crate) fn resume_tallied(
    scenario: &Scenario,
    model: &Model,
    settings: BoundarySettings,
    options: impl Into<RunOptions>,
    previous: &[BoundaryPoint],
    stop: &AtomicBool,
    progress: impl FnMut(Tally, &BoundaryPoint),
) -> Result<BoundaryRun> {
    let options = options.into();
    // Every solve below watches `stop` (see `crate::stop`), in this thread and the workers.
    crate::stop::watching(stop, || {
        resume_watched(scenario, model, settings, options, previous, stop, progress)
    })
}

/// [`resume_boundary`] with its stop flag watched.
fn resume_watched(
    scenario: &Scenario,
    model: &Model,
    settings: BoundarySettings,
    options: RunOptions,
    previous: &[BoundaryPoint],
    stop: &AtomicBool,
    progress: impl FnMut(Tally, &BoundaryPoint),
) -> Result<BoundaryRun> {
    if options.threads == 0 {
        return Err(Error::InvalidArgument("threads must be at least 1".into()));
    }
    let t0 = Instant::now();
    let kind = options.solver;
    // The forward method runs in threads even for the full-space solver (no Ipopt in it).
    let seed_threads = match kind {
        SolverKind::Full => crate::cores(),
        SolverKind::Reduced => options.threads,
    };
    let symmetries = if settings.mirror {
        crate::fem::symmetry::symmetries(model)
    } else {
        Vec::new()
    };
    // Stopped while seeding: no seeds, and the driver below stops before its first solve.
    let seeds = Arc::new(
        unless_stopped(compute_seed_plan_mirrored(
            model,
            settings.seed_plan(),
            scenario.newton_settings(),
            seed_threads,
            stop,
            settings.exclude_self_contact,
            &symmetries,
        ))?
        .unwrap_or_default(),
    );
    match kind {
        SolverKind::Full => {
            let kkt_before = kkt::counters();
            let mut solver = FullSpaceRaySolver::new(model, options.full_space_settings())?;
            let mut driver = BoundaryDriver::new(&mut solver, settings)
                .with_polish(model, scenario.newton_settings())?
                .with_seeds(seeds)
                .with_symmetries(symmetries);
            unless_stopped(driver.restore_all(previous))?;
            // Ipopt's KKT hook keeps global state: one thread.
            driver.execute(&Executor::Serial, stop, progress)?;
            let mut run = finish(&driver, scenario, model, &options, t0);
            run.summary.kkt = Some(kkt::counters().since(&kkt_before));
            Ok(run)
        }
        SolverKind::Reduced => {
            let reduced = reduced_settings(scenario);
            let mut solver = ReducedRaySolver::new(model, reduced.clone())?;
            let mut driver = BoundaryDriver::new(&mut solver, settings)
                .with_polish(model, scenario.newton_settings())?
                .with_block_seeding()
                .with_seeds(seeds)
                .with_symmetries(symmetries);
            unless_stopped(driver.restore_all(previous))?;
            // The workers' solvers hand their counters in when they end.
            let extra = Mutex::new(EvalCounters::default());
            let make = || ReducedRaySolver::new(model, reduced.clone());
            let retire = |s: ReducedRaySolver<'_>| {
                let mut e = extra.lock().unwrap_or_else(|p| p.into_inner());
                *e = e.plus(s.counters());
            };
            let exec = Executor::Threads(Threads {
                threads: options.threads,
                make: &make,
                retire: &retire,
            });
            driver.execute(&exec, stop, progress)?;
            let mut run = finish(&driver, scenario, model, &options, t0);
            drop(driver);
            let extra = extra.into_inner().unwrap_or_else(|p| p.into_inner());
            let c = solver.counters().plus(extra);
            run.summary.factorizations = Some(c.factorizations);
            run.summary.equilibria = Some(c.equilibria);
            run.summary.reduced_work = Some(c);
            run.summary.threads = options.threads;
            Ok(run)
        }
    }
}

fn finish<S: RaySolver>(
    driver: &BoundaryDriver<'_, S>,
    scenario: &Scenario,
    model: &Model,
    options: &RunOptions,
    t0: Instant,
) -> BoundaryRun {
    let kind = options.solver;
    let interrupted = matches!(driver.phase, Phase::Interrupted);
    let points = driver.points.clone();
    let mut status_counts = BTreeMap::new();
    for p in &points {
        *status_counts
            .entry(status_word(p.status).to_string())
            .or_insert(0) += 1;
    }
    let solve_seconds: f64 = points.iter().map(|p| p.wall_seconds).sum();
    let n = points.len().max(1) as f64;
    let summary = BoundarySummary {
        scenario: scenario.path.clone(),
        tool_version: env!("CARGO_PKG_VERSION").to_string(),
        ipopt_version: crate::nlp::ipopt::ipopt_version(),
        solver: kind.as_str().into(),
        solver_description: options.describe(),
        threads: 1,
        mesh: mesh_size(model),
        rays: driver.settings.clone(),
        gap_threshold: driver.gap_threshold,
        operations: Operations {
            rays: driver.counters.rays_done,
            ray_copies: driver.counters.ray_copies,
            gap_solves: driver.counters.gap_solves,
            gap_copies: driver.counters.gap_copies,
            total: driver.counters.rays_done + driver.counters.gap_solves,
        },
        status_counts,
        self_contact: points.iter().filter(|p| p.self_contact).count(),
        counters: driver.counters.clone(),
        mean_iterations: driver.counters.ipopt_iterations as f64 / n,
        factorizations: None,
        kkt: None,
        equilibria: None,
        reduced_work: None,
        wall_seconds: t0.elapsed().as_secs_f64(),
        solve_seconds,
        seconds_per_solve: solve_seconds / n,
        interrupted,
        seeding: SeedingSummary::from(driver.seeds().as_ref()),
        pass_rounds: driver.pass_rounds.clone(),
        certificate: driver.certificate(),
    };
    BoundaryRun { points, summary }
}

/// Resolve `[rays]` for a scenario (see [`resolve_settings`]).
pub fn boundary_settings(scenario: &Scenario, model: &Model) -> Result<BoundarySettings> {
    let mut s = resolve_settings(model, &scenario.spec.rays, scenario.newton_settings())?;
    s.exclude_self_contact =
        scenario.self_contact_mode() == crate::scenario::SelfContactMode::Exclude;
    Ok(s)
}

/// The reduced solver's settings for a scenario (its `[solver]` equilibrium tolerance and
/// `[rays] point_tol`).
fn reduced_settings(scenario: &Scenario) -> ReducedSettings {
    let defaults = ReducedSettings::default();
    ReducedSettings {
        newton: scenario.newton_settings(),
        xtol: scenario.spec.rays.point_tol.unwrap_or(defaults.xtol),
        ..defaults
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn threads_rule_names_the_callers_option() {
        let r = SolverKind::Reduced;
        let f = SolverKind::Full;
        assert_eq!(r.threads(Some(3), "--threads").unwrap(), 3);
        assert_eq!(r.threads(None, "--threads").unwrap(), crate::cores());
        assert_eq!(f.threads(None, "--threads").unwrap(), 1);
        assert_eq!(f.threads(Some(1), "--threads").unwrap(), 1);
        let e = r.threads(Some(0), "threads").unwrap_err().to_string();
        assert!(e.contains("threads must be at least 1"), "{e}");
        let e = f.threads(Some(2), "--threads").unwrap_err();
        assert!(matches!(e, Error::InvalidArgument(_)));
        let e = e.to_string();
        assert!(
            e.starts_with("--threads applies to the reduced solver only"),
            "{e}"
        );
        assert!(e.contains("not thread-safe"), "{e}");
    }
}
