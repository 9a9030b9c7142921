//! Seeds of the ray sweep: equilibria at every vertex of the tension box and on a coarse
//! tension grid, solved by the forward method before the sweep, with their states kept.
//!
//! Warm starts chain each ray from its neighbour, so a ray follows the optimum it was handed;
//! where the workspace folds, the closest point to the next target can sit on another vertex
//! of the tension box (e.g. u = (100, 0, 0) instead of (0, 100, 100)) and the chain never sees
//! it. A seed closer to the target than the ray's solution is proof of that: the ray is solved
//! again from the seed and the better result kept ([`solve_seeded`]).

use crate::error::Result;
use crate::forward::{ForwardSettings, TensionSet, resume_forward};
use crate::nlp::solver::{EquilibriumPoint, RayResult, RaySolver};
use crate::statics::Model;
use crate::statics::NewtonSettings;
use nalgebra::Vector3;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Points of the seeding walk per forward block at most (the block length depends on the grid
/// only, so that the seeds do not depend on the thread count).
const SEED_BLOCK: usize = 64;

/// Seeds tried per ray, closest first, while they still beat the best solution.
const MAX_SEED_TRIES: usize = 3;

/// One equilibrium of the seeding grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Seed {
    /// Tensions (N), (n_u,), and displacements of the free dofs (m), (n_free,), in
    /// equilibrium.
    pub point: EquilibriumPoint,
    /// Effector position (m).
    pub p: Vector3<f64>,
}

/// The seeds of a sweep.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Seeds {
    /// Grid values per tendon (0: no seeding).
    pub n_d: usize,
    /// The converged grid points.
    pub points: Vec<Seed>,
    /// Grid points without equilibrium (left out).
    pub failed: usize,
    /// Grid points whose equilibrium passes through the body itself, left out because the
    /// run excludes those (`[solver] self_contact = "exclude"`).
    pub excluded: usize,
    /// Wall time of the forward run (s).
    pub wall_seconds: f64,
}

impl Seeds {
    /// The seeds as known equilibria for a ray solver's own equilibrium solves
    /// ([`RaySolver::use_anchors`]).
    pub fn anchors(&self) -> Arc<Vec<EquilibriumPoint>> {
        Arc::new(self.points.iter().map(|s| s.point.clone()).collect())
    }
}

/// Default grid values per tendon: the largest `n_d ≥ 2` with `n_d^n_u ≤ n_rays / 100`. On a
/// grid this coarse the forward method's continuation steps are large (a vertex costs about
/// one Newton solve from rest, ~15 rays' worth of warm ray solves on the 3-tendon trunk), so
/// this keeps seeding near a tenth of the sweep; `n_d = 2`, the box's vertices (where most
/// optima sit), is the floor: on the paper's sweeps of 2–4 tendons the default is the vertices.
pub fn default_seed_nd(n_u: usize, n_rays: usize) -> usize {
    let budget = (n_rays / 100).max(1);
    let mut n_d = 2usize;
    while (n_d + 1)
        .checked_pow(n_u as u32)
        .is_some_and(|n| n <= budget)
    {
        n_d += 1;
    }
    n_d
}

/// Solve the equilibria of the `n_d^n_u` grid over the tension box (vertices included) by the
/// forward method in `threads` threads, keeping their states. `n_d = 0` gives no seeds.
/// [`Error::Interrupted`](crate::Error::Interrupted) when `stop` is set before they are all
/// solved. With `exclude_self_contact`, equilibria in which the body passes through itself
/// are left out (counted in [`Seeds::excluded`]).
pub fn compute_seeds(
    model: &Model,
    n_d: usize,
    newton: NewtonSettings,
    threads: usize,
    stop: &std::sync::atomic::AtomicBool,
    exclude_self_contact: bool,
) -> Result<Seeds> {
    if n_d == 0 || model.n_actuators() == 0 {
        return Ok(Seeds::default());
    }
    let t0 = Instant::now();
    let mut settings = ForwardSettings::new(TensionSet::Grid { n_d }, newton);
    // Vertex-only grids: one block per pair, so the few costly solves spread over the threads.
    let points = n_d
        .checked_pow(model.n_actuators() as u32)
        .unwrap_or(usize::MAX);
    settings.block_len = if points <= SEED_BLOCK {
        n_d
    } else {
        SEED_BLOCK
    };
    settings.threads = Some(threads.max(1));
    settings.keep_states = true;
    settings.exclude_self_contact = exclude_self_contact;
    let run = resume_forward(None, model, &settings, &[], stop, &|_, _| {})?;
    if run.summary.interrupted {
        return Err(crate::Error::Interrupted);
    }
    let mut seeds = Seeds {
        n_d,
        ..Seeds::default()
    };
    for (p, q) in run.points.into_iter().zip(run.states) {
        match q {
            Some(_) if p.excluded => seeds.excluded += 1,
            Some(q) if p.converged => seeds.points.push(Seed {
                point: EquilibriumPoint { u: p.u, q },
                p: p.p,
            }),
            _ => seeds.failed += 1,
        }
    }
    seeds.wall_seconds = t0.elapsed().as_secs_f64();
    log::info!(
        "seeds: {} equilibria of the {n_d}^{} input grid in {:.2} s ({} without equilibrium, {} \
         excluded for self-contact)",
        seeds.points.len(),
        model.n_actuators(),
        seeds.wall_seconds,
        seeds.failed,
        seeds.excluded
    );
    Ok(seeds)
}

impl Seeds {
    /// The seeds closer to `v` than `limit` (m), closest first (ties by index).
    pub fn closer_than(&self, v: &Vector3<f64>, limit: f64) -> Vec<(usize, f64)> {
        let mut out: Vec<(usize, f64)> = self
            .points
            .iter()
            .enumerate()
            .map(|(k, s)| (k, (s.p - v).norm()))
            .filter(|&(_, d)| d < limit)
            .collect();
        out.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
        out
    }
}

/// Work of the seed re-solves behind one solution.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SeedWork {
    /// Re-solves from seeds.
    pub tries: usize,
    /// Whether one of them won.
    pub won: bool,
    /// Their wall time.
    pub time: Duration,
}

/// Whether a ray result may be kept as a solution (the driver's rule).
pub fn acceptable<S>(r: &RayResult<S>, max_residual: f64) -> bool {
    r.status.is_acceptable() && r.residual.is_finite() && r.residual <= max_residual
}

/// Solve the ray towards `v` from `warm`, then, while a seed is closer to `v` than the best
/// solution by more than `tol` (m) (any seed, when the solve failed), solve again from that
/// seed's state and keep the closer acceptable result (at most `MAX_SEED_TRIES` = 3 seeds,
/// closest first). Iterations and wall time of every attempt are added to the result.
pub fn solve_seeded<S: RaySolver>(
    solver: &mut S,
    v: Vector3<f64>,
    warm: Option<&S::State>,
    seeds: &Seeds,
    tol: f64,
    max_residual: f64,
) -> Result<(RayResult<S::State>, SeedWork)> {
    let mut best = solver.solve_ray(v, warm)?;
    let mut work = SeedWork::default();
    let limit = |b: &RayResult<S::State>| {
        if acceptable(b, max_residual) {
            b.distance - tol
        } else {
            f64::INFINITY
        }
    };
    for (k, _) in seeds
        .closer_than(&v, limit(&best))
        .into_iter()
        .take(MAX_SEED_TRIES)
    {
        let seed = &seeds.points[k];
        if (seed.p - v).norm() >= limit(&best) {
            break; // an earlier seed's solve already beat this one
        }
        let Some(state) = solver.state_from_equilibrium(&seed.point) else {
            break;
        };
        let r = solver.solve_ray(v, Some(&state))?;
        work.tries += 1;
        work.time += r.wall_time;
        let better = acceptable(&r, max_residual)
            && (!acceptable(&best, max_residual) || r.distance < best.distance);
        if better {
            let (it, wall) = (best.total_iterations, best.wall_time);
            best = r;
            best.total_iterations += it;
            best.wall_time += wall;
            work.won = true;
        } else {
            best.total_iterations += r.total_iterations;
            best.wall_time += r.wall_time;
        }
    }
    Ok((best, work))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_grid_follows_the_ray_budget() {
        assert_eq!(default_seed_nd(3, 864), 2); // 8 <= 8 < 27
        assert_eq!(default_seed_nd(2, 864), 2); // 4 <= 8 < 9
        assert_eq!(default_seed_nd(4, 864), 2); // the vertices at least
        assert_eq!(default_seed_nd(3, 36), 2);
        assert_eq!(default_seed_nd(1, 864), 8);
        assert_eq!(default_seed_nd(2, 2500), 5);
    }

    #[test]
    fn closest_seeds_first() {
        let seed = |x: f64| Seed {
            point: EquilibriumPoint {
                u: vec![],
                q: vec![],
            },
            p: Vector3::new(x, 0.0, 0.0),
        };
        let s = Seeds {
            n_d: 2,
            points: vec![seed(3.0), seed(1.0), seed(2.0)],
            ..Seeds::default()
        };
        let v = Vector3::zeros();
        let got: Vec<usize> = s.closer_than(&v, 2.5).iter().map(|x| x.0).collect();
        assert_eq!(got, vec![1, 2]);
    }
}
