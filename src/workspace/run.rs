//! End-to-end runs used by the CLI and by library users: the boundary sweep with its output
//! files, and the single-target reachability question.

use super::boundary::BoundaryPoint;
use super::certificate::ClosestPointCheck;
use super::driver::{
    BoundaryDriver, BoundarySettings, Counters, PassRound, Phase, Tally, resolve_settings,
};
pub use super::output::write_boundary_outputs;
use super::seeds::{SeedWork, Seeds, compute_seeds, solve_seeded};
use crate::error::{Error, Result};
use crate::nlp::ipopt::kkt::{self, KktCounters, KktSolver};
use crate::nlp::ray::RayResult;
use crate::nlp::ray::{FullSpaceRaySolver, FullSpaceSettings, RaySolver};
use crate::nlp::reduced::{EvalCounters, ReducedRaySolver, ReducedSettings, ReducedState};
use crate::scenario::Scenario;
use crate::statics::Model;
pub use crate::statics::model::{MeshSize, mesh_size};
use crate::statics::{Start, StaticSolver};
use nalgebra::Vector3;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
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
    /// with [`KktSolver::Mumps`], whose factorizations MUMPS does without counting).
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
    /// Grid values per tendon (0: off).
    pub n_d: usize,
    /// Seeds kept (converged grid points).
    pub seeds: usize,
    /// Grid points without equilibrium.
    pub failed: usize,
    /// Grid points left out because their equilibrium self-intersects (`[solver]
    /// self_contact = "exclude"`).
    pub excluded: usize,
    /// Wall time of the forward run (s).
    pub seconds: f64,
}

impl From<&Seeds> for SeedingSummary {
    fn from(s: &Seeds) -> Self {
        SeedingSummary {
            n_d: s.n_d,
            seeds: s.points.len(),
            failed: s.failed,
            excluded: s.excluded,
            seconds: s.wall_seconds,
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

/// Which ray solver a boundary run uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SolverKind {
    /// The paper's formulation: the full-space (u, q) program through Ipopt
    /// ([`FullSpaceRaySolver`]).
    Full,
    /// q eliminated by equilibrium, projected Newton in u ([`ReducedRaySolver`]); the default
    /// (measured faster at equal robustness, see the README).
    #[default]
    Reduced,
}

impl SolverKind {
    /// `"full"` or `"reduced"`.
    pub fn as_str(self) -> &'static str {
        match self {
            SolverKind::Full => "full",
            SolverKind::Reduced => "reduced",
        }
    }

    /// The worker threads a run of this solver uses when the caller asks for `requested`
    /// (`None`: one per core). The full-space solver runs in one thread (Debian's Ipopt is not
    /// thread-safe); asking it for more, or anyone for 0, is an error whose message names the
    /// caller's option `option` (e.g. `"--threads"`).
    pub fn threads(self, requested: Option<usize>, option: &str) -> Result<usize> {
        match (self, requested) {
            (_, Some(0)) => Err(Error::Usage(format!("{option} must be at least 1"))),
            (SolverKind::Full, Some(n)) if n > 1 => Err(Error::Usage(format!(
                "{option} applies to the reduced solver only: Debian's Ipopt is not thread-safe, \
                 so the full-space solver runs in one thread"
            ))),
            (SolverKind::Full, _) => Ok(1),
            (SolverKind::Reduced, Some(n)) => Ok(n),
            (SolverKind::Reduced, None) => Ok(crate::cores()),
        }
    }

    fn describe(self) -> &'static str {
        match self {
            SolverKind::Full => "full-space (u, q) Ipopt, exact Hessian",
            SolverKind::Reduced => {
                "reduced-space: Newton equilibria, projected Newton in u, exact reduced Hessian"
            }
        }
    }
}

impl std::str::FromStr for SolverKind {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "full" => Ok(SolverKind::Full),
            "reduced" => Ok(SolverKind::Reduced),
            _ => Err(Error::Usage(format!(
                "unknown ray solver {s:?}: use full or reduced"
            ))),
        }
    }
}

/// How a boundary run is executed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct RunOptions {
    /// Ray solver.
    pub solver: SolverKind,
    /// Worker threads for the reduced solver's sweep (the full-space solver always runs in
    /// one thread: Debian's Ipopt and MUMPS are not thread-safe). Default 1. The output does
    /// not depend on it: the reduced sweep seeds every great circle from the first ray
    /// ([`super::driver::BlockSeeding::FirstRay`]), so circles are independent.
    pub threads: usize,
    /// Who factorizes the full-space solver's KKT systems ([`FullSpaceSettings::kkt`]);
    /// ignored by the reduced solver. Default [`KktSolver::Structured`].
    pub kkt: KktSolver,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            solver: SolverKind::default(),
            threads: 1,
            kkt: KktSolver::default(),
        }
    }
}

impl RunOptions {
    /// The solver's name and what it does, for summaries.
    fn describe(&self) -> String {
        match self.solver {
            SolverKind::Full => format!(
                "{}, {} KKT solver",
                self.solver.describe(),
                self.kkt.as_str()
            ),
            SolverKind::Reduced => self.solver.describe().into(),
        }
    }

    fn full_space_settings(&self) -> FullSpaceSettings {
        FullSpaceSettings {
            kkt: self.kkt,
            ..FullSpaceSettings::default()
        }
    }
}

impl From<SolverKind> for RunOptions {
    fn from(solver: SolverKind) -> Self {
        RunOptions {
            solver,
            ..RunOptions::default()
        }
    }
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
    progress: impl FnMut(usize, usize, &BoundaryPoint),
) -> Result<BoundaryRun> {
    resume_tallied(scenario, model, settings, options, previous, stop, {
        let mut progress = progress;
        move |t: Tally, p: &BoundaryPoint| progress(t.done, t.planned, p)
    })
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

/// `Ok` for `Ok` and for [`Error::Interrupted`]: the run goes on to its end, which the stop
/// flag makes immediate, and reports the rows it finished.
fn unless_stopped<T>(r: Result<T>) -> Result<Option<T>> {
    match r {
        Ok(t) => Ok(Some(t)),
        Err(Error::Interrupted) => Ok(None),
        Err(e) => Err(e),
    }
}

/// [`resume_boundary`] with its stop flag watched.
fn resume_watched(
    scenario: &Scenario,
    model: &Model,
    settings: BoundarySettings,
    options: RunOptions,
    previous: &[BoundaryPoint],
    stop: &AtomicBool,
    mut progress: impl FnMut(Tally, &BoundaryPoint),
) -> Result<BoundaryRun> {
    if options.threads == 0 {
        return Err(Error::Usage("threads must be at least 1".into()));
    }
    let t0 = Instant::now();
    let kind = options.solver;
    // The forward method runs in threads even for the full-space solver (no Ipopt in it).
    let seed_threads = match kind {
        SolverKind::Full => crate::cores(),
        SolverKind::Reduced => options.threads,
    };
    // Stopped while seeding: no seeds, and the driver below stops before its first solve.
    let seeds = Arc::new(
        unless_stopped(compute_seeds(
            model,
            settings.seed_nd,
            scenario.newton_settings(),
            seed_threads,
            stop,
            settings.exclude_self_contact,
        ))?
        .unwrap_or_default(),
    );
    let symmetries = if settings.mirror {
        crate::fem::symmetry::symmetries(model)
    } else {
        Vec::new()
    };
    match kind {
        SolverKind::Full => {
            let kkt_before = kkt::counters();
            let mut solver = FullSpaceRaySolver::new(model, options.full_space_settings())?;
            let mut driver = BoundaryDriver::new(&mut solver, settings)
                .with_polish(model, scenario.newton_settings())?
                .with_seeds(seeds)
                .with_symmetries(symmetries);
            unless_stopped(driver.restore_all(previous))?;
            driver.run(stop, |d, p| progress(d.tally(), p))?;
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
            let mut extra = EvalCounters::default();
            if options.threads > 1 && driver.rays.len() > 1 {
                // Ray 0 seeds every circle: solve it here, the rest in the workers.
                if driver.points.is_empty()
                    && let Some(Some(row)) = unless_stopped(driver.step())?
                {
                    let p = driver.points[row].clone();
                    progress(driver.tally(), &p);
                }
                extra = unless_stopped(parallel_run(
                    &mut driver,
                    model,
                    &reduced,
                    options.threads,
                    stop,
                    &mut progress,
                ))?
                .unwrap_or_default();
            }
            driver.run(stop, |d, p| progress(d.tally(), p))?;
            let mut run = finish(&driver, scenario, model, &options, t0);
            drop(driver);
            let c = solver.counters().plus(extra);
            run.summary.factorizations = Some(c.factorizations);
            run.summary.equilibria = Some(c.equilibria);
            run.summary.reduced_work = Some(c);
            run.summary.threads = options.threads;
            Ok(run)
        }
    }
}

/// A run of targets solved one after the other, each warm-started from the last good one
/// (or, with `reset_on_failure`, from the previous one when it was good), the first from
/// `initial`.
struct Chain {
    targets: Vec<Vector3<f64>>,
    initial: Option<ReducedState>,
    /// With `Some`, a failed solve makes the next one start from this state.
    reset: Option<Option<ReducedState>>,
}

/// One solved target of a chain, with the work of its seed re-solves.
type Solved = (RayResult<ReducedState>, SeedWork);

/// Solve `chains` in `threads` workers (chains handed out in order, each solved by one worker
/// with its own solver; every target by [`solve_seeded`] with `seeds`, tolerance `tol`) and
/// pass every result to `sink(chain, index, result)` in order (all of chain 0, then chain 1,
/// …) until `stop` is set: from then on nothing more is passed. Returns the workers' counters.
#[allow(clippy::too_many_arguments)]
fn solve_chains(
    model: &Model,
    settings: &ReducedSettings,
    threads: usize,
    (max_residual, tol): (f64, f64),
    seeds: &Seeds,
    chains: &[Chain],
    stop: &AtomicBool,
    mut sink: impl FnMut(usize, usize, Solved) -> Result<()>,
) -> Result<EvalCounters> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::mpsc;
    let next_chain = AtomicUsize::new(0);
    let (tx, rx) = mpsc::channel::<Result<(usize, usize, Solved)>>();
    let mut totals = EvalCounters::default();
    let anchors = seeds.anchors();
    std::thread::scope(|scope| -> Result<()> {
        let mut handles = Vec::new();
        for _ in 0..threads.min(chains.len()) {
            let tx = tx.clone();
            let anchors = anchors.clone();
            let next_chain = &next_chain;
            // Each worker watches `stop` inside its solves (see `crate::stop`).
            handles.push(scope.spawn(move || -> EvalCounters {
                crate::stop::watching(stop, || {
                    let mut solver = match ReducedRaySolver::new(model, settings.clone()) {
                        Ok(s) => s,
                        Err(e) => {
                            let _ = tx.send(Err(e));
                            return EvalCounters::default();
                        }
                    };
                    solver.use_anchors(anchors);
                    loop {
                        let c = next_chain.fetch_add(1, Ordering::Relaxed);
                        let Some(chain) = chains.get(c) else { break };
                        solver.begin_chain();
                        let mut warm = chain.initial.clone();
                        for (i, &v) in chain.targets.iter().enumerate() {
                            if stop.load(Ordering::Relaxed) {
                                return solver.counters();
                            }
                            match solve_seeded(
                                &mut solver,
                                v,
                                warm.as_ref(),
                                seeds,
                                tol,
                                max_residual,
                            ) {
                                Ok(res) => {
                                    // The driver's rule: chain from solves that did not fail.
                                    let good = super::seeds::acceptable(&res.0, max_residual)
                                        && res.0.state.is_some();
                                    if good {
                                        warm = res.0.state.clone();
                                    } else if let Some(reset) = &chain.reset {
                                        warm = reset.clone();
                                    }
                                    if tx.send(Ok((c, i, res))).is_err() {
                                        return solver.counters();
                                    }
                                }
                                // Stopped: this target is not sent, so nothing after it in
                                // row order is recorded either.
                                Err(Error::Interrupted) => return solver.counters(),
                                Err(e) => {
                                    let _ = tx.send(Err(e));
                                    return solver.counters();
                                }
                            }
                        }
                    }
                    solver.counters()
                })
            }));
        }
        drop(tx);
        let mut pending = BTreeMap::new();
        let mut next = (0usize, 0usize);
        let mut failure = None;
        loop {
            // The caller's stop flag, watched on this thread, reaches the workers through
            // `stop` within one poll.
            let msg = match rx.recv_timeout(crate::stop::POLL) {
                Ok(msg) => msg,
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    if crate::stop::requested() {
                        stop.store(true, Ordering::Relaxed);
                    }
                    continue;
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            };
            if crate::stop::requested() {
                stop.store(true, Ordering::Relaxed);
            }
            match msg {
                Ok((c, i, res)) => {
                    pending.insert((c, i), res);
                    // Once stopped (by the sink's caller or an error) nothing more is
                    // recorded, even results already solved: a stop set from a progress
                    // callback ends the rows right there, however far the workers ran ahead.
                    while !stop.load(Ordering::Relaxed)
                        && let Some(res) = pending.remove(&next)
                    {
                        if failure.is_none()
                            && let Err(e) = sink(next.0, next.1, res)
                        {
                            stop.store(true, Ordering::Relaxed);
                            failure = Some(e);
                        }
                        next.1 += 1;
                        while next.0 < chains.len() && next.1 >= chains[next.0].targets.len() {
                            next = (next.0 + 1, 0);
                        }
                    }
                }
                Err(e) => {
                    stop.store(true, Ordering::Relaxed);
                    failure.get_or_insert(e);
                }
            }
        }
        for h in handles {
            let c = h
                .join()
                .map_err(|_| Error::Optimizer("a sweep worker panicked".into()))?;
            totals = totals.plus(c);
        }
        match failure {
            Some(e) => Err(e),
            None => Ok(()),
        }
    })?;
    Ok(totals)
}

/// Solve the sweep (rays 1.., one chain per great circle, each seeded from ray 0), the
/// neighbour pass, the gaps (one chain per gap) and the second pass in `threads` workers,
/// recording everything in the driver in row order. Returns the workers' counters.
fn parallel_run(
    driver: &mut BoundaryDriver<'_, ReducedRaySolver<'_>>,
    model: &Model,
    settings: &ReducedSettings,
    threads: usize,
    stop: &AtomicBool,
    progress: &mut impl FnMut(Tally, &BoundaryPoint),
) -> Result<EvalCounters> {
    // A private flag: the workers stop on the caller's Ctrl-C and on our own errors.
    let halt = AtomicBool::new(false);
    let n = driver.rays.len();
    let n_z = driver.settings.n_z;
    let tols = (
        driver.settings.max_residual,
        driver.settings.certificate_tol,
    );
    let seeds = driver.seeds().clone();
    let watch = |halt: &AtomicBool| {
        if stop.load(std::sync::atomic::Ordering::Relaxed) {
            halt.store(true, std::sync::atomic::Ordering::Relaxed);
        }
    };
    let mut work = EvalCounters::default();
    if let Phase::Sweep { next: first } = driver.phase
        && first < n
    {
        // One chain per great circle from `first` on; the first (maybe partial) circle starts
        // from the warm state the driver would use, the others from ray 0's solution.
        // Mirror copies are not solved: the driver records them in order.
        let seed = driver.state(0).cloned();
        let (chains, ids): (Vec<Chain>, Vec<Vec<usize>>) = (0..n.div_ceil(n_z))
            .map(|b| ((b * n_z).max(first).max(1), ((b + 1) * n_z).min(n)))
            .map(|(a, b)| {
                let ids: Vec<usize> = (a..b).filter(|&i| driver.ray_mirror(i).is_none()).collect();
                (a, ids)
            })
            .filter(|(_, ids)| !ids.is_empty())
            .map(|(a, ids)| {
                let chain = Chain {
                    targets: ids.iter().map(|&i| driver.rays[i].v).collect(),
                    initial: if a == first {
                        driver.warm_for_ray(ids[0]).cloned()
                    } else {
                        seed.clone()
                    },
                    reset: None,
                };
                (chain, ids)
            })
            .unzip();
        // Record the copies due before the next solved ray; false when stopped meanwhile.
        let copies = |driver: &mut BoundaryDriver<'_, ReducedRaySolver<'_>>,
                      progress: &mut dyn FnMut(Tally, &BoundaryPoint),
                      halt: &AtomicBool|
         -> Result<bool> {
            while let Phase::Sweep { next } = driver.phase
                && driver.ray_mirror(next).is_some()
            {
                if halt.load(std::sync::atomic::Ordering::Relaxed) {
                    return Ok(false);
                }
                let row = driver.record_ray_copy(next)?;
                let p = driver.points[row].clone();
                progress(driver.tally(), &p);
                watch(halt);
            }
            Ok(!halt.load(std::sync::atomic::Ordering::Relaxed))
        };
        work = solve_chains(
            model,
            settings,
            threads,
            tols,
            &seeds,
            &chains,
            &halt,
            |c, i, (res, seed_work)| {
                if !copies(driver, progress, &halt)? {
                    return Ok(());
                }
                let row = driver.record_ray_seeded(ids[c][i], res, seed_work)?;
                let p = driver.points[row].clone();
                progress(driver.tally(), &p);
                watch(&halt);
                Ok(())
            },
        )?;
        copies(driver, progress, &halt)?;
        if driver.phase != (Phase::Sweep { next: n }) {
            return Ok(work); // stopped early
        }
    }
    driver.finish_sweep();
    work = work.plus(parallel_pass(
        driver, model, settings, threads, &halt, stop, progress,
    )?);
    // Gaps may open at rows put back from an interrupted run: give them warm states.
    driver.rebuild_warm_states()?;
    if let Phase::Gaps {
        gap: g0,
        sample: s0,
    } = driver.phase
    {
        let n_s = driver.settings.gap_samples;
        let chains: Vec<Chain> = driver
            .solved_gaps()
            .filter(|&g| g >= g0)
            .map(|g| {
                let k0 = if g == g0 { s0 } else { 0 };
                Chain {
                    targets: (k0..n_s).map(|k| driver.gap_target(g, k)).collect(),
                    initial: driver.gap_warm(g, k0).cloned(),
                    reset: Some(driver.gap_warm(g, 0).cloned()),
                }
            })
            .collect();
        let gaps = solve_chains(
            model,
            settings,
            threads,
            tols,
            &seeds,
            &chains,
            &halt,
            |_, _, (res, seed_work)| {
                let Phase::Gaps { gap, sample } = driver.phase else {
                    return Err(Error::Usage("gap result after the gap phase".into()));
                };
                let row = driver.record_gap_seeded(gap, sample, res, seed_work)?;
                let p = driver.points[row].clone();
                progress(driver.tally(), &p);
                watch(&halt);
                Ok(())
            },
        )?;
        work = work.plus(gaps);
    }
    work = work.plus(parallel_pass(
        driver, model, settings, threads, &halt, stop, progress,
    )?);
    Ok(work)
}

/// Run the driver's neighbour pass (when it is in that phase) with every round's re-solves
/// in `threads` workers, one single-target chain each. Returns the workers' counters.
fn parallel_pass(
    driver: &mut BoundaryDriver<'_, ReducedRaySolver<'_>>,
    model: &Model,
    settings: &ReducedSettings,
    threads: usize,
    halt: &AtomicBool,
    stop: &AtomicBool,
    progress: &mut impl FnMut(Tally, &BoundaryPoint),
) -> Result<EvalCounters> {
    if !matches!(driver.phase, Phase::Pass { .. }) {
        return Ok(EvalCounters::default());
    }
    if stop.load(std::sync::atomic::Ordering::Relaxed) {
        driver.phase = Phase::Interrupted;
        return Ok(EvalCounters::default());
    }
    let tols = (
        driver.settings.max_residual,
        driver.settings.certificate_tol,
    );
    let no_seeds = Seeds::default();
    let mut work = EvalCounters::default();
    let mut batch =
        |jobs: &[(Vector3<f64>, ReducedState)]| -> Result<Vec<RayResult<ReducedState>>> {
            let chains: Vec<Chain> = jobs
                .iter()
                .map(|(v, st)| Chain {
                    targets: vec![*v],
                    initial: Some(st.clone()),
                    reset: None,
                })
                .collect();
            let mut out = Vec::with_capacity(jobs.len());
            let w = solve_chains(
                model,
                settings,
                threads,
                tols,
                &no_seeds,
                &chains,
                halt,
                |_, _, (res, _)| {
                    out.push(res);
                    Ok(())
                },
            )?;
            work = work.plus(w);
            Ok(out) // shorter than `jobs` when stopped: the driver keeps what was solved
        };
    driver.run_pass(Some(&mut batch))?;
    for row in driver.take_updated() {
        let p = driver.points[row].clone();
        progress(driver.tally(), &p);
    }
    Ok(work)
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
        *status_counts.entry(p.status.clone()).or_insert(0) += 1;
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

/// The answer to "can the tip reach this point?".
#[derive(Debug, Clone, Serialize)]
pub struct ReachAnswer {
    /// The target (m).
    pub target: [f64; 3],
    /// Whether the closest reachable point is within `tol` of the target.
    pub reachable: bool,
    /// Tolerance used (m).
    pub tol: f64,
    /// Closest reachable point found (m).
    pub closest: [f64; 3],
    /// Its distance to the target (m).
    pub distance: f64,
    /// Tensions that reach it (N).
    pub u: Vec<f64>,
    /// Optimizer status of the best solve.
    pub status: String,
    /// Relative equilibrium residual at the answer.
    pub residual: f64,
    /// Solves tried (starts).
    pub starts: usize,
    /// Wall time (s).
    pub wall_seconds: f64,
}

/// Can the tip reach `target`? Solves eq. 4 with the reduced ray solver from several starts —
/// mid-range tensions, and the best points of a coarse tension grid (3 values per tendon) —
/// and keeps the closest acceptable answer. (The full-space solver, tried from the same
/// starts, failed from all of them on a target 1 m above the small trunk.)
pub fn reach(
    model: &Model,
    target: Vector3<f64>,
    tol: f64,
    newton: crate::statics::NewtonSettings,
) -> Result<ReachAnswer> {
    let t0 = Instant::now();
    let mut solver = ReducedRaySolver::new(
        model,
        ReducedSettings {
            newton: newton.clone(),
            ..ReducedSettings::default()
        },
    )?;
    let mut best: Option<RayResult<ReducedState>> = None;
    let mut starts = 0;
    let consider = |r: RayResult<ReducedState>, best: &mut Option<RayResult<ReducedState>>| {
        let ok = r.status.is_acceptable() && r.residual <= 1e-6;
        if ok && best.as_ref().is_none_or(|b| r.distance < b.distance) {
            *best = Some(r);
        }
    };
    starts += 1;
    let cold = solver.solve_ray(target, None)?;
    consider(cold, &mut best);
    // Grid starts: the equilibria closest to the target on a 3^n_u tension grid.
    let nu = model.n_tendons();
    if nu > 0 && nu <= 6 {
        let mut stat = StaticSolver::new(model, newton)?;
        let mut grid: Vec<(f64, Vec<f64>, Vec<f64>)> = Vec::new();
        let total = 3usize.pow(nu as u32);
        let mut prev: Option<(Vec<f64>, Vec<f64>)> = None;
        for idx in 0..total {
            let mut k = idx;
            let u: Vec<f64> = model
                .tendons
                .iter()
                .map(|t| {
                    let s = (k % 3) as f64 / 2.0;
                    k /= 3;
                    t.min_tension + s * (t.max_tension - t.min_tension)
                })
                .collect();
            let start = match &prev {
                Some((q, u0)) => Start::From { q, u: u0 },
                None => Start::Rest,
            };
            if let Ok(eq) = stat.solve(model, &u, start) {
                let d = (model.effector_position(&eq.q) - target).norm();
                grid.push((d, u.clone(), eq.q.clone()));
                prev = Some((eq.q, u));
            }
        }
        grid.sort_by(|a, b| a.0.total_cmp(&b.0));
        for (_, u, q) in grid.into_iter().take(2) {
            starts += 1;
            let r = solver.solve_ray(target, Some(&ReducedState { u, q }))?;
            consider(r, &mut best);
        }
    }
    let Some(b) = best else {
        return Err(Error::Optimizer(format!(
            "no start reached an acceptable solution for target {target:?}"
        )));
    };
    Ok(ReachAnswer {
        target: [target.x, target.y, target.z],
        reachable: b.distance <= tol,
        tol,
        closest: [b.p_e.x, b.p_e.y, b.p_e.z],
        distance: b.distance,
        u: b.u.clone(),
        status: b.status.as_str().to_string(),
        residual: b.residual,
        starts,
        wall_seconds: t0.elapsed().as_secs_f64(),
    })
}

/// A fingerprint (16 hex digits, FNV-1a 64) of everything that determines a boundary run's
/// rows: the scenario text, the mesh file's bytes, the resolved `[rays]` settings, the solver
/// and the tool version. `boundary --resume` refuses to continue a run whose fingerprint
/// differs.
pub fn run_fingerprint(
    scenario: &Scenario,
    settings: &BoundarySettings,
    options: impl Into<RunOptions>,
) -> Result<String> {
    let options = options.into();
    let settings =
        serde_json::to_string(settings).map_err(|e| Error::Usage(format!("settings: {e}")))?;
    let solver = match options.solver {
        SolverKind::Full => format!("full/{}", options.kkt.as_str()),
        SolverKind::Reduced => "reduced".into(),
    };
    inputs_fingerprint(scenario, &[settings.as_bytes(), solver.as_bytes()])
}

/// A fingerprint (16 hex digits, FNV-1a 64) of a scenario's text, its mesh file's bytes, the
/// tool version and `extra` (the run's settings): what `--resume` compares.
pub fn inputs_fingerprint(scenario: &Scenario, extra: &[&[u8]]) -> Result<String> {
    let mut h = Fnv::default();
    h.add(scenario.source().as_bytes());
    if let Some(file) = &scenario.spec.mesh.file {
        let path = scenario.base_dir().join(file);
        h.add(&std::fs::read(&path).map_err(|e| Error::io(&path, e))?);
    }
    for e in extra {
        h.add(e);
    }
    h.add(env!("CARGO_PKG_VERSION").as_bytes());
    Ok(format!("{:016x}", h.0))
}

struct Fnv(u64);

impl Default for Fnv {
    fn default() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv {
    fn add(&mut self, bytes: &[u8]) {
        // Length first, so that concatenations of different parts cannot collide trivially.
        for b in (bytes.len() as u64).to_le_bytes().iter().chain(bytes) {
            self.0 ^= *b as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
}

/// Solve shard `index` of `count` of the sweep (see
/// [`BoundaryDriver::with_shard`]): the rays of every `count`-th great circle, one thread, no
/// gap filling. The returned run holds only this shard's rows; [`merge_shards`] combines the
/// shards of a sweep and fills the gaps.
pub fn run_boundary_shard(
    scenario: &Scenario,
    model: &Model,
    settings: BoundarySettings,
    options: impl Into<RunOptions>,
    (index, count): (usize, usize),
    stop: &AtomicBool,
    mut progress: impl FnMut(usize, usize, &BoundaryPoint),
) -> Result<BoundaryRun> {
    let t0 = Instant::now();
    let options = options.into();
    match options.solver {
        SolverKind::Full => {
            let mut solver = FullSpaceRaySolver::new(model, options.full_space_settings())?;
            shard_sweep(
                &mut solver,
                scenario,
                model,
                settings,
                options,
                (index, count),
                stop,
                &mut progress,
                t0,
            )
        }
        SolverKind::Reduced => {
            let mut solver = ReducedRaySolver::new(model, reduced_settings(scenario))?;
            shard_sweep(
                &mut solver,
                scenario,
                model,
                settings,
                options,
                (index, count),
                stop,
                &mut progress,
                t0,
            )
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn shard_sweep<S: RaySolver>(
    solver: &mut S,
    scenario: &Scenario,
    model: &Model,
    settings: BoundarySettings,
    options: RunOptions,
    (index, count): (usize, usize),
    stop: &AtomicBool,
    progress: &mut impl FnMut(usize, usize, &BoundaryPoint),
    t0: Instant,
) -> Result<BoundaryRun> {
    // Every shard solves the same seeds (they do not depend on the thread count).
    let seeds = crate::stop::watching(stop, || {
        unless_stopped(compute_seeds(
            model,
            settings.seed_nd,
            scenario.newton_settings(),
            options.threads,
            stop,
            settings.exclude_self_contact,
        ))
    })?
    .unwrap_or_default();
    let mut driver = BoundaryDriver::new(solver, settings)
        .with_polish(model, scenario.newton_settings())?
        .with_shard(index, count)?
        .with_seeds(Arc::new(seeds));
    let planned = (0..driver.rays.len()).filter(|&i| driver.owns(i)).count();
    let mut done = 0;
    driver.run(stop, |_, p| {
        done += 1;
        progress(done, planned, p)
    })?;
    let mut run = finish(&driver, scenario, model, &options, t0);
    run.points = driver.shard_points();
    Ok(run)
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

/// Merge the rows of a sweep's shards (in any order) and finish the run: the rows are put back
/// in ray order, then the gaps are detected and filled. Every ray must be present exactly once.
pub fn merge_shards(
    scenario: &Scenario,
    model: &Model,
    settings: BoundarySettings,
    options: impl Into<RunOptions>,
    shards: &[Vec<BoundaryPoint>],
    stop: &AtomicBool,
    progress: impl FnMut(usize, usize, &BoundaryPoint),
) -> Result<BoundaryRun> {
    let n = settings.n_z * settings.n_x;
    let mut rows: Vec<BoundaryPoint> = shards.iter().flatten().cloned().collect();
    rows.sort_by_key(|p| p.index);
    for (i, p) in rows.iter().enumerate() {
        if p.index != i || p.kind != super::boundary::PointKind::Ray {
            return Err(Error::Usage(format!(
                "cannot merge: ray {i} is {} (the shards must hold every ray of the sweep once)",
                if p.index > i {
                    "missing"
                } else {
                    "present twice"
                }
            )));
        }
    }
    if rows.len() != n {
        return Err(Error::Usage(format!(
            "cannot merge: the shards hold {} of the sweep's {n} rays",
            rows.len()
        )));
    }
    resume_boundary(scenario, model, settings, options, &rows, stop, progress)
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
        assert!(matches!(e, Error::Usage(_)));
        let e = e.to_string();
        assert!(
            e.starts_with("--threads applies to the reduced solver only"),
            "{e}"
        );
        assert!(e.contains("not thread-safe"), "{e}");
    }
}
