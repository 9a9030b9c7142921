//! The threaded executor of the reduced solver's sweep: chains of targets solved in worker
//! threads, each with its own solver, and recorded in the driver in row order.

use crate::error::{Error, Result};
use crate::nlp::ray::RayResult;
use crate::nlp::ray::RaySolver;
use crate::nlp::reduced::{EvalCounters, ReducedRaySolver, ReducedSettings, ReducedState};
use crate::statics::Model;
use crate::workspace::boundary::BoundaryPoint;
use crate::workspace::driver::{BoundaryDriver, Phase, Tally};
use crate::workspace::seeds::{SeedWork, Seeds, solve_seeded};
use nalgebra::Vector3;
use std::collections::BTreeMap;
use std::sync::atomic::AtomicBool;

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
                                    let good =
                                        crate::workspace::seeds::acceptable(&res.0, max_residual)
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
pub(super) fn parallel_run(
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
                    return Err(Error::internal(
                        "a gap result after the gap phase",
                        "every gap result recorded while the driver is in its gap phase",
                    ));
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
