//! Who solves the driver's work: the driver hands out independent chains of targets (a great
//! circle of the sweep, a gap, one neighbour-pass re-solve) and an [`Executor`] runs them,
//! serially with the driver's own solver or in worker threads with a solver each, for any
//! [`RaySolver`]. The driver records every result in row order, so its rows do not depend on
//! the executor or the thread count.

use super::{BlockSeeding, BoundaryDriver, Phase, Tally};
use crate::error::{Error, Result};
use crate::nlp::solver::{RayResult, RaySolver};
use crate::workspace::boundary::BoundaryPoint;
use crate::workspace::seeds::{SeedWork, Seeds, acceptable, solve_seeded};
use nalgebra::Vector3;
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;

/// How a [`BoundaryDriver`]'s work is solved.
pub enum Executor<'f, S> {
    /// One after the other with the driver's own solver ([`BoundaryDriver::step`]).
    Serial,
    /// In worker threads, each with its own solver.
    Threads(Threads<'f, S>),
}

/// The threaded executor: `threads` workers, each with a solver made by `make` and handed to
/// `retire` when the worker ends (e.g. to add up its counters). Needs a driver with
/// [`BlockSeeding::FirstRay`], whose great circles are independent.
pub struct Threads<'f, S> {
    /// Worker threads (at least 2 to run anything in parallel).
    pub threads: usize,
    /// Makes one worker's solver (called in the worker).
    pub make: &'f (dyn Fn() -> Result<S> + Sync),
    /// Receives each worker's solver when it ends.
    pub retire: &'f (dyn Fn(S) + Sync),
}

/// A run of targets solved one after the other by one solver, each warm-started from the last
/// good one (or, with `reset`, from that state after a failed one), the first from `initial`.
pub(crate) struct Chain<St> {
    pub(crate) targets: Vec<Vector3<f64>>,
    pub(crate) initial: Option<St>,
    /// With `Some`, a failed solve makes the next one start from this state.
    pub(crate) reset: Option<Option<St>>,
}

/// One solved target of a chain, with the work of its seed re-solves.
type Solved<St> = (RayResult<St>, SeedWork);

/// What a worker sends: target `index` of chain `chain` solved, or the error that ended it.
type Message<St> = Result<(usize, usize, Solved<St>)>;

impl<S: RaySolver> BoundaryDriver<'_, S>
where
    S::State: Send + Sync,
{
    /// Run to completion with `exec`, calling `progress` after each recorded row. Stops early
    /// (phase `Interrupted`) when `stop` becomes true. [`Executor::Serial`] is
    /// [`run`](Self::run); with [`Executor::Threads`] ray 0 is solved here, then every great
    /// circle of the sweep, every round of the neighbour pass and every gap is a chain for the
    /// workers. The rows are the same for any executor and thread count.
    pub fn execute(
        &mut self,
        exec: &Executor<'_, S>,
        stop: &AtomicBool,
        mut progress: impl FnMut(Tally, &BoundaryPoint),
    ) -> Result<()> {
        if let Executor::Threads(pool) = exec
            && pool.threads > 1
            && self.rays.len() > 1
        {
            if self.seeding != BlockSeeding::FirstRay {
                return Err(Error::invalid(
                    "a threaded sweep needs independent great circles (with_block_seeding)",
                ));
            }
            // Ray 0 seeds every circle: solve it here, the rest in the workers.
            if self.points.is_empty()
                && let Some(Some(row)) = unless_stopped(self.step())?
            {
                let p = self.points[row].clone();
                progress(self.tally(), &p);
            }
            unless_stopped(self.run_threaded(pool, stop, &mut progress))?;
        }
        self.run(stop, |d, p| progress(d.tally(), p))
    }

    /// The sweep from `first` on as chains, one per great circle, with the rows of their
    /// targets: the first (maybe partial) circle starts from the warm state the driver would
    /// use, the others from ray 0's solution. Mirror copies are not solved: the driver records
    /// them in order.
    fn sweep_chains(&self, first: usize) -> (Vec<Chain<S::State>>, Vec<Vec<usize>>) {
        let (n, n_z) = (self.rays.len(), self.settings.n_z);
        let seed = self.state(0).cloned();
        (0..n.div_ceil(n_z))
            .map(|b| ((b * n_z).max(first).max(1), ((b + 1) * n_z).min(n)))
            .map(|(a, b)| {
                let ids: Vec<usize> = (a..b).filter(|&i| self.ray_mirror(i).is_none()).collect();
                (a, ids)
            })
            .filter(|(_, ids)| !ids.is_empty())
            .map(|(a, ids)| {
                let chain = Chain {
                    targets: ids.iter().map(|&i| self.rays[i].v).collect(),
                    initial: if a == first {
                        self.warm_for_ray(ids[0]).cloned()
                    } else {
                        seed.clone()
                    },
                    reset: None,
                };
                (chain, ids)
            })
            .unzip()
    }

    /// The gaps from `(g0, s0)` on as chains, one per gap that repeats no other: each sample
    /// from the last good one, after a failure from the gap's first end.
    fn gap_chains(&self, g0: usize, s0: usize) -> Vec<Chain<S::State>> {
        let n_s = self.settings.gap_samples;
        self.solved_gaps()
            .filter(|&g| g >= g0)
            .map(|g| {
                let k0 = if g == g0 { s0 } else { 0 };
                Chain {
                    targets: (k0..n_s).map(|k| self.gap_target(g, k)).collect(),
                    initial: self.gap_warm(g, k0).cloned(),
                    reset: Some(self.gap_warm(g, 0).cloned()),
                }
            })
            .collect()
    }

    /// Record the mirror copies due before the next solved ray; false when stopped meanwhile.
    fn record_due_copies(
        &mut self,
        progress: &mut dyn FnMut(Tally, &BoundaryPoint),
        halt: &AtomicBool,
        stop: &AtomicBool,
    ) -> Result<bool> {
        while let Phase::Sweep { next } = self.phase
            && self.ray_mirror(next).is_some()
        {
            if halt.load(Ordering::Relaxed) {
                return Ok(false);
            }
            let row = self.record_ray_copy(next)?;
            let p = self.points[row].clone();
            progress(self.tally(), &p);
            relay(stop, halt);
        }
        Ok(!halt.load(Ordering::Relaxed))
    }

    /// The sweep, the neighbour pass, the gaps and the second pass in `pool`'s workers,
    /// recorded in row order.
    fn run_threaded(
        &mut self,
        pool: &Threads<'_, S>,
        stop: &AtomicBool,
        progress: &mut dyn FnMut(Tally, &BoundaryPoint),
    ) -> Result<()> {
        // A private flag: the workers stop on the caller's Ctrl-C and on our own errors.
        let halt = AtomicBool::new(false);
        let n = self.rays.len();
        let tols = (self.settings.max_residual, self.settings.certificate_tol);
        let seeds = self.seeds().clone();
        if let Phase::Sweep { next: first } = self.phase
            && first < n
        {
            let (chains, ids) = self.sweep_chains(first);
            solve_chains(pool, tols, &seeds, &chains, &halt, |c, i, (res, work)| {
                if !self.record_due_copies(progress, &halt, stop)? {
                    return Ok(());
                }
                let row = self.record_ray_seeded(ids[c][i], res, work)?;
                let p = self.points[row].clone();
                progress(self.tally(), &p);
                relay(stop, &halt);
                Ok(())
            })?;
            self.record_due_copies(progress, &halt, stop)?;
            if self.phase != (Phase::Sweep { next: n }) {
                return Ok(()); // stopped early
            }
        }
        self.finish_sweep();
        self.threaded_pass(pool, &halt, stop, progress)?;
        // Gaps may open at rows put back from an interrupted run: give them warm states.
        self.rebuild_warm_states()?;
        if let Phase::Gaps { gap, sample } = self.phase {
            let chains = self.gap_chains(gap, sample);
            solve_chains(pool, tols, &seeds, &chains, &halt, |_, _, (res, work)| {
                let Phase::Gaps { gap, sample } = self.phase else {
                    return Err(Error::internal(
                        "a gap result after the gap phase",
                        "every gap result recorded while the driver is in its gap phase",
                    ));
                };
                let row = self.record_gap_seeded(gap, sample, res, work)?;
                let p = self.points[row].clone();
                progress(self.tally(), &p);
                relay(stop, &halt);
                Ok(())
            })?;
        }
        self.threaded_pass(pool, &halt, stop, progress)
    }

    /// The neighbour pass (when the driver is in that phase) with every round's re-solves in
    /// `pool`'s workers, one single-target chain each.
    fn threaded_pass(
        &mut self,
        pool: &Threads<'_, S>,
        halt: &AtomicBool,
        stop: &AtomicBool,
        progress: &mut dyn FnMut(Tally, &BoundaryPoint),
    ) -> Result<()> {
        if !matches!(self.phase, Phase::Pass { .. }) {
            return Ok(());
        }
        if stop.load(Ordering::Relaxed) {
            self.phase = Phase::Interrupted;
            return Ok(());
        }
        let tols = (self.settings.max_residual, self.settings.certificate_tol);
        let no_seeds = Seeds::default();
        let mut batch = |jobs: &[(Vector3<f64>, S::State)]| -> Result<Vec<RayResult<S::State>>> {
            let chains: Vec<Chain<S::State>> = jobs
                .iter()
                .map(|(v, st)| Chain {
                    targets: vec![*v],
                    initial: Some(st.clone()),
                    reset: None,
                })
                .collect();
            let mut out = Vec::with_capacity(jobs.len());
            solve_chains(pool, tols, &no_seeds, &chains, halt, |_, _, (res, _)| {
                out.push(res);
                Ok(())
            })?;
            Ok(out) // shorter than `jobs` when stopped: the driver keeps what was solved
        };
        self.run_pass(Some(&mut batch))?;
        for row in self.take_updated() {
            let p = self.points[row].clone();
            progress(self.tally(), &p);
        }
        Ok(())
    }
}

/// `Ok` for `Ok` and for [`Error::Interrupted`]: the run goes on to its end, which the stop
/// flag makes immediate, and reports the rows it finished.
pub(crate) fn unless_stopped<T>(r: Result<T>) -> Result<Option<T>> {
    match r {
        Ok(t) => Ok(Some(t)),
        Err(Error::Interrupted) => Ok(None),
        Err(e) => Err(e),
    }
}

/// Pass the caller's stop flag on to the workers' flag.
fn relay(stop: &AtomicBool, halt: &AtomicBool) {
    if stop.load(Ordering::Relaxed) {
        halt.store(true, Ordering::Relaxed);
    }
}

/// Solve `chains` in `pool`'s workers (chains handed out in order, each solved by one worker
/// with its own solver; every target by [`solve_seeded`] with `seeds`, tolerance `tol`) and
/// pass every result to `sink(chain, index, result)` in order (all of chain 0, then chain 1,
/// …) until `stop` is set: from then on nothing more is passed.
fn solve_chains<S: RaySolver>(
    pool: &Threads<'_, S>,
    (max_residual, tol): (f64, f64),
    seeds: &Seeds,
    chains: &[Chain<S::State>],
    stop: &AtomicBool,
    mut sink: impl FnMut(usize, usize, Solved<S::State>) -> Result<()>,
) -> Result<()>
where
    S::State: Send + Sync,
{
    let next_chain = AtomicUsize::new(0);
    let (tx, rx) = mpsc::channel::<Message<S::State>>();
    let anchors = seeds.anchors();
    std::thread::scope(|scope| -> Result<()> {
        let mut handles = Vec::new();
        for _ in 0..pool.threads.min(chains.len()) {
            let tx = tx.clone();
            let anchors = anchors.clone();
            let next_chain = &next_chain;
            // Each worker watches `stop` inside its solves (see `crate::stop`).
            handles.push(scope.spawn(move || {
                crate::stop::watching(stop, || {
                    let mut solver = match (pool.make)() {
                        Ok(s) => s,
                        Err(e) => {
                            let _ = tx.send(Err(e));
                            return;
                        }
                    };
                    solver.use_anchors(anchors);
                    work_chains(
                        &mut solver,
                        chains,
                        next_chain,
                        seeds,
                        (max_residual, tol),
                        stop,
                        &tx,
                    );
                    (pool.retire)(solver);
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
            h.join()
                .map_err(|_| Error::Optimizer("a sweep worker panicked".into()))?;
        }
        match failure {
            Some(e) => Err(e),
            None => Ok(()),
        }
    })
}

/// One worker's loop: take the next chain until none is left or `stop` is set, and send every
/// result (or the error that ended the worker) to `tx`.
fn work_chains<S: RaySolver>(
    solver: &mut S,
    chains: &[Chain<S::State>],
    next_chain: &AtomicUsize,
    seeds: &Seeds,
    (max_residual, tol): (f64, f64),
    stop: &AtomicBool,
    tx: &mpsc::Sender<Message<S::State>>,
) where
    S::State: Send,
{
    loop {
        let c = next_chain.fetch_add(1, Ordering::Relaxed);
        let Some(chain) = chains.get(c) else { return };
        solver.begin_chain();
        let mut warm = chain.initial.clone();
        for (i, &v) in chain.targets.iter().enumerate() {
            if stop.load(Ordering::Relaxed) {
                return;
            }
            match solve_seeded(solver, v, warm.as_ref(), seeds, tol, max_residual) {
                Ok(res) => {
                    // The driver's rule: chain from solves that did not fail.
                    if acceptable(&res.0, max_residual) && res.0.state.is_some() {
                        warm = res.0.state.clone();
                    } else if let Some(reset) = &chain.reset {
                        warm = reset.clone();
                    }
                    if tx.send(Ok((c, i, res))).is_err() {
                        return;
                    }
                }
                // Stopped: this target is not sent, so nothing after it in row order is
                // recorded either.
                Err(Error::Interrupted) => return,
                Err(e) => {
                    let _ = tx.send(Err(e));
                    return;
                }
            }
        }
    }
}
