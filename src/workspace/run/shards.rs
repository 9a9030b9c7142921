//! Shards: a sweep split into independent jobs, each a share of the great circles, and their
//! merge.

use super::{
    BoundaryRun, RunOptions, SolverKind, finish, reduced_settings, resume_boundary, unless_stopped,
};
use crate::error::{Error, Result};
use crate::nlp::ray::FullSpaceRaySolver;
use crate::nlp::reduced::ReducedRaySolver;
use crate::nlp::solver::RaySolver;
use crate::scenario::Scenario;
use crate::statics::Model;
use crate::workspace::boundary::BoundaryPoint;
use crate::workspace::driver::{BoundaryDriver, BoundarySettings};
use crate::workspace::seeds::compute_seed_plan_mirrored;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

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
    // Every shard solves the same seeds (they do not depend on the thread count), one of each
    // mirror pair as in an unsharded run (shards solve every ray, but seeds are not rays).
    let symmetries = if settings.mirror {
        crate::fem::symmetry::symmetries(model)
    } else {
        Vec::new()
    };
    let seeds = crate::stop::watching(stop, || {
        unless_stopped(compute_seed_plan_mirrored(
            model,
            settings.seed_plan(),
            scenario.newton_settings(),
            options.threads,
            stop,
            settings.exclude_self_contact,
            &symmetries,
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
        if p.index != i || p.kind != crate::workspace::boundary::PointKind::Ray {
            return Err(Error::InvalidArgument(format!(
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
        return Err(Error::InvalidArgument(format!(
            "cannot merge: the shards hold {} of the sweep's {n} rays",
            rows.len()
        )));
    }
    resume_boundary(scenario, model, settings, options, &rows, stop, progress)
}
