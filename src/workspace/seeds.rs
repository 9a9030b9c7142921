//! Seeds of the ray sweep: equilibria at every vertex of the tension box and on a coarse
//! tension grid (or, with `[rays] seeds = "sobol"`, at Sobol points of the box and at its
//! n_u + 1 corners nearest the all-minimum one), solved by the forward method before the
//! sweep, with their states kept.
//!
//! Warm starts chain each ray from its neighbour, so a ray follows the optimum it was handed;
//! where the workspace folds, the closest point to the next target can sit on another vertex
//! of the tension box (e.g. u = (100, 0, 0) instead of (0, 100, 100)) and the chain never sees
//! it. A seed closer to the target than the ray's solution is proof of that: the ray is solved
//! again from the seed and the better result kept ([`solve_seeded`]).

use crate::error::Result;
use crate::fem::symmetry::Symmetry;
use crate::forward::sequence::{Sequence, unit_points};
use crate::forward::{ForwardSettings, TensionSet, resume_forward};
use crate::nlp::solver::{EquilibriumPoint, RayResult, RaySolver};
use crate::scenario::SeedKind;
use crate::statics::Model;
use crate::statics::NewtonSettings;
use nalgebra::Vector3;
use std::collections::HashMap;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Points of the seeding walk per forward block at most (the block length depends on the grid
/// only, so that the seeds do not depend on the thread count).
const SEED_BLOCK: usize = 64;

/// Seeds tried per ray, closest first, while they still beat the best solution.
const MAX_SEED_TRIES: usize = 3;

/// Points of the seeding walk per forward block with Sobol seeds (fixed, so that the seeds do
/// not depend on the thread count): scattered points gain little from continuation, and short
/// blocks spread the solves over the threads.
const SOBOL_SEED_BLOCK: usize = 4;

/// The scramble seed of the Sobol seeds' sequence. `forward --sequence sobol` defaults to seed
/// 1, so its cloud is independent of a sweep's Sobol seeds.
pub const SOBOL_SEEDS_SCRAMBLE: u64 = 0;

/// Which seeds a sweep solves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeedPlan {
    /// The `n_d^n_u` grid over the input box, vertices included (`n_d = 0`: no seeds).
    Grid {
        /// Values per actuator.
        n_d: usize,
    },
    /// The all-minimum corner, the n_u corners with one input at its maximum and the others
    /// at their minimum, then the first `count` points of the Owen-scrambled Sobol sequence of
    /// seed [`SOBOL_SEEDS_SCRAMBLE`] mapped onto the box ([`sobol_seed_inputs`]).
    Sobol {
        /// Sobol points (≥ 1).
        count: usize,
    },
}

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
    /// Grid values per tendon (0: no grid; always 0 with Sobol seeds).
    pub n_d: usize,
    /// Grid or Sobol seeds.
    pub kind: SeedKind,
    /// Sobol points among the inputs solved (Sobol seeds; 0 for a grid).
    pub count: usize,
    /// Input vectors solved: `n_d^n_u`, or `count + n_u + 1` (0 without seeding).
    pub planned: usize,
    /// The converged grid points.
    pub points: Vec<Seed>,
    /// Grid points without equilibrium (left out).
    pub failed: usize,
    /// Grid points whose equilibrium passes through the body itself, left out because the
    /// run excludes those (`[solver] self_contact = "exclude"`).
    pub excluded: usize,
    /// Wall time of the forward run (s).
    pub wall_seconds: f64,
    /// Seeds copied from their mirror image instead of solved
    /// ([`compute_seed_plan_mirrored`]).
    pub mirrored: usize,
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

/// Default number of Sobol seeds (`[rays] seed_count` with `seeds = "sobol"`): the number of
/// points of the default seed grid ([`default_seed_nd`]`^n_u`), but at least `2 n_u + 1` and
/// at most 256 (the cap wins from 128 actuators on). With the n_u + 1 corners the sweep then solves at most 256 + n_u + 1 seeds
/// where the default grid of 9 actuators would solve 2^9 = 512.
pub fn default_seed_count(n_u: usize, n_rays: usize) -> usize {
    let grid = default_seed_nd(n_u, n_rays)
        .checked_pow(n_u as u32)
        .unwrap_or(usize::MAX);
    // The cap wins where 2 n_u + 1 passes it (128 actuators or more).
    grid.max(2 * n_u + 1).min(256)
}

/// The input vectors of Sobol seeds (row-major `(count + n_u + 1, n_u)`, `lo` and `hi` the
/// inputs' bounds): the all-minimum corner; the n_u corners with input k at its maximum and
/// the others at their minimum (boundary points of a cable robot gather there: one cable
/// pulling); then the first `count` points of the Owen-scrambled Sobol sequence of seed
/// [`SOBOL_SEEDS_SCRAMBLE`], `lo + (hi − lo) s`.
pub fn sobol_seed_inputs(lo: &[f64], hi: &[f64], count: usize) -> Result<Vec<f64>> {
    let n_u = lo.len();
    let mut u = Vec::with_capacity((count + n_u + 1) * n_u);
    u.extend_from_slice(lo);
    for k in 0..n_u {
        u.extend((0..n_u).map(|j| if j == k { hi[j] } else { lo[j] }));
    }
    let unit = unit_points(Sequence::Sobol, count, n_u, SOBOL_SEEDS_SCRAMBLE)?;
    u.extend(unit.iter().enumerate().map(|(j, s)| {
        let k = j % n_u;
        lo[k] + (hi[k] - lo[k]) * s
    }));
    Ok(u)
}

/// Solve the equilibria of the `n_d^n_u` grid over the tension box (vertices included) by the
/// forward method in `threads` threads, keeping their states. `n_d = 0` gives no seeds.
/// [`Error::Interrupted`](crate::Error::Interrupted) when `stop` is set before they are all
/// solved. With `exclude_self_contact`, equilibria in which the body passes through itself
/// are left out (counted in [`Seeds::excluded`]). [`compute_seed_plan`] of a grid.
pub fn compute_seeds(
    model: &Model,
    n_d: usize,
    newton: NewtonSettings,
    threads: usize,
    stop: &std::sync::atomic::AtomicBool,
    exclude_self_contact: bool,
) -> Result<Seeds> {
    compute_seed_plan(
        model,
        SeedPlan::Grid { n_d },
        newton,
        threads,
        stop,
        exclude_self_contact,
    )
}

/// Solve the equilibria of the seeds of `plan` by the forward method in `threads` threads,
/// keeping their states (see [`compute_seeds`]). The seeds do not depend on `threads`.
pub fn compute_seed_plan(
    model: &Model,
    plan: SeedPlan,
    newton: NewtonSettings,
    threads: usize,
    stop: &std::sync::atomic::AtomicBool,
    exclude_self_contact: bool,
) -> Result<Seeds> {
    compute_seed_plan_mirrored(
        model,
        plan,
        newton,
        threads,
        stop,
        exclude_self_contact,
        &[],
    )
}

/// [`compute_seed_plan`] for a model with mirror symmetries ([`crate::fem::symmetry`]): of
/// two seeds whose inputs are mirror images (`Π u`, the inputs of mirror-image actuators
/// swapped), only the first is solved and the second is its mirror image `(Π u, M q)` with the
/// mirrored tip, as the sweep copies mirror-image rays. The seeds are the same, in the same
/// order, as without the symmetries (to the equilibrium tolerance: each solve follows its own
/// continuation path); [`Seeds::mirrored`] counts the copies.
/// The 2^9 vertices of the three-section trunk (t2 ↔ t3, t4 ↔ t6, t8 ↔ t9 about y = 0) are 288
/// solves instead of 512; the 2^3 of the three-tendon trunk 6 instead of 8.
pub fn compute_seed_plan_mirrored(
    model: &Model,
    plan: SeedPlan,
    newton: NewtonSettings,
    threads: usize,
    stop: &std::sync::atomic::AtomicBool,
    exclude_self_contact: bool,
    symmetries: &[Symmetry],
) -> Result<Seeds> {
    let n_u = model.n_actuators();
    if n_u == 0 || matches!(plan, SeedPlan::Grid { n_d: 0 }) {
        return Ok(Seeds::default());
    }
    // The forward method over the given inputs, keeping the states.
    let solve = |tensions: TensionSet, block_len: usize| -> Result<crate::forward::ForwardRun> {
        let mut settings = ForwardSettings::new(tensions, newton.clone());
        settings.block_len = block_len;
        settings.threads = Some(threads.max(1));
        settings.keep_states = true;
        settings.exclude_self_contact = exclude_self_contact;
        let run = resume_forward(None, model, &settings, &[], stop, &|_, _| {})?;
        if run.summary.interrupted {
            return Err(crate::Error::Interrupted);
        }
        Ok(run)
    };
    if !symmetries.is_empty() {
        return mirrored_seeds(model, plan, symmetries, &solve);
    }
    let t0 = Instant::now();
    let (run, planned) = match plan {
        SeedPlan::Grid { n_d } => {
            // Vertex-only grids: one block per pair, so the few costly solves spread over the
            // threads.
            let points = n_d.checked_pow(n_u as u32).unwrap_or(usize::MAX);
            let block = if points <= SEED_BLOCK {
                n_d
            } else {
                SEED_BLOCK
            };
            (solve(TensionSet::Grid { n_d }, block)?, points)
        }
        SeedPlan::Sobol { count } => {
            let u = plan_inputs(model, plan)?;
            (
                solve(TensionSet::Points { u }, SOBOL_SEED_BLOCK)?,
                count + n_u + 1,
            )
        }
    };
    let mut seeds = empty_seeds(plan, planned);
    for (p, q) in run.points.into_iter().zip(run.states) {
        seeds.add(p.converged, p.excluded, p.u, q, p.p);
    }
    seeds.wall_seconds = t0.elapsed().as_secs_f64();
    log_seeds(&seeds, plan, n_u);
    Ok(seeds)
}

/// The seeds of `plan` before any is solved.
fn empty_seeds(plan: SeedPlan, planned: usize) -> Seeds {
    match plan {
        SeedPlan::Grid { n_d } => Seeds {
            n_d,
            planned,
            ..Seeds::default()
        },
        SeedPlan::Sobol { count } => Seeds {
            kind: SeedKind::Sobol,
            count,
            planned,
            ..Seeds::default()
        },
    }
}

/// Every input vector of `plan` in the seeds' order (row-major): the grid in index order
/// (last input fastest), or [`sobol_seed_inputs`].
fn plan_inputs(model: &Model, plan: SeedPlan) -> Result<Vec<f64>> {
    let n_u = model.n_actuators();
    let lo: Vec<f64> = model.actuators.iter().map(|a| a.lower()).collect();
    let hi: Vec<f64> = model.actuators.iter().map(|a| a.upper()).collect();
    match plan {
        SeedPlan::Sobol { count } => sobol_seed_inputs(&lo, &hi, count),
        SeedPlan::Grid { n_d } => {
            // The forward method's own grid (its values to the bit), put back in index order.
            let walk = crate::forward::plan(model, &TensionSet::Grid { n_d }, None)?;
            let mut u = vec![0.0; walk.u.len()];
            for (w, &i) in walk.walk.iter().enumerate() {
                u[i * n_u..(i + 1) * n_u].copy_from_slice(walk.tensions(w));
            }
            Ok(u)
        }
    }
}

/// [`compute_seed_plan_mirrored`] with symmetries: solve one of each mirror pair.
fn mirrored_seeds(
    model: &Model,
    plan: SeedPlan,
    symmetries: &[Symmetry],
    solve: &dyn Fn(TensionSet, usize) -> Result<crate::forward::ForwardRun>,
) -> Result<Seeds> {
    let t0 = Instant::now();
    let n_u = model.n_actuators();
    let inputs = plan_inputs(model, plan)?;
    let count = inputs.len() / n_u;
    let key = |u: &[f64]| u.iter().map(|x| x.to_bits()).collect::<Vec<u64>>();
    let mut index: HashMap<Vec<u64>, usize> = HashMap::with_capacity(count);
    // source[i]: seed i is the image under symmetry s of the earlier seed j.
    let mut source: Vec<Option<(usize, usize)>> = vec![None; count];
    for i in 0..count {
        let u = &inputs[i * n_u..(i + 1) * n_u];
        source[i] = symmetries.iter().enumerate().find_map(|(s, sym)| {
            index
                .get(&key(&sym.u(u)))
                .map(|&j| (j, s))
                .filter(|&(j, _)| j < i)
        });
        index.entry(key(u)).or_insert(i);
    }
    let solved: Vec<usize> = (0..count).filter(|&i| source[i].is_none()).collect();
    let u: Vec<f64> = solved
        .iter()
        .flat_map(|&i| inputs[i * n_u..(i + 1) * n_u].iter().copied())
        .collect();
    // The solved vertices of a 2-value grid are scattered like Sobol points (a continuation
    // step across the whole range seldom converges: 14 of the 512 vertices of a 9-tendon trunk
    // did); short blocks spread them over the threads.
    let block = match plan {
        SeedPlan::Grid { n_d } if n_d > 2 => SEED_BLOCK,
        _ => SOBOL_SEED_BLOCK,
    };
    let run = solve(TensionSet::Points { u }, block)?;
    // Every seed's (converged, excluded, u, q, p), the solved ones first.
    type Solved = (bool, bool, Vec<f64>, Option<Vec<f64>>, Vector3<f64>);
    let mut all: Vec<Option<Solved>> = vec![None; count];
    for ((p, q), &i) in run.points.into_iter().zip(run.states).zip(&solved) {
        all[i] = Some((p.converged, p.excluded, p.u, q, p.p));
    }
    let mut seeds = empty_seeds(plan, count);
    for i in 0..count {
        let (converged, excluded, u, q, p) = match source[i] {
            None => all[i].clone().expect("solved"),
            Some((j, s)) => {
                let sym = &symmetries[s];
                let (c, e, u, q, p) = all[j].as_ref().expect("earlier seed");
                seeds.mirrored += 1;
                (*c, *e, sym.u(u), q.as_ref().map(|q| sym.q(q)), sym.point(p))
            }
        };
        seeds.add(converged, excluded, u.clone(), q.clone(), p);
        all[i] = Some((converged, excluded, u, q, p));
    }
    seeds.wall_seconds = t0.elapsed().as_secs_f64();
    log_seeds(&seeds, plan, n_u);
    Ok(seeds)
}

impl Seeds {
    /// Record one solved seed input.
    fn add(
        &mut self,
        converged: bool,
        excluded: bool,
        u: Vec<f64>,
        q: Option<Vec<f64>>,
        p: Vector3<f64>,
    ) {
        match q {
            Some(_) if excluded => self.excluded += 1,
            Some(q) if converged => self.points.push(Seed {
                point: EquilibriumPoint { u, q },
                p,
            }),
            _ => self.failed += 1,
        }
    }
}

fn log_seeds(seeds: &Seeds, plan: SeedPlan, n_u: usize) {
    let what = match plan {
        SeedPlan::Grid { n_d } => format!("the {n_d}^{n_u} input grid"),
        SeedPlan::Sobol { count } => format!("{count} Sobol points and {} corners", n_u + 1),
    };
    log::info!(
        "seeds: {} equilibria of {what} in {:.2} s ({} of them mirror images, {} without \
         equilibrium, {} excluded for self-contact)",
        seeds.points.len(),
        seeds.wall_seconds,
        seeds.mirrored,
        seeds.failed,
        seeds.excluded
    );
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
    fn default_sobol_count_follows_the_grid_within_its_bounds() {
        assert_eq!(default_seed_count(3, 864), 8); // the 2^3 vertices
        assert_eq!(default_seed_count(2, 864), 5); // 4 < 2 * 2 + 1
        assert_eq!(default_seed_count(6, 864), 64);
        assert_eq!(default_seed_count(9, 864), 256); // not 512
        assert_eq!(default_seed_count(1, 864), 8);
        assert_eq!(default_seed_count(200, 864), 256); // 2^200 overflows: the cap
    }

    #[test]
    fn sobol_seeds_start_with_the_corners() {
        let u = sobol_seed_inputs(&[0.0, 1.0], &[10.0, 3.0], 4).unwrap();
        assert_eq!(u.len(), (4 + 3) * 2);
        assert_eq!(&u[..6], &[0.0, 1.0, 10.0, 1.0, 0.0, 3.0]);
        for p in u[6..].chunks(2) {
            assert!(
                (0.0..10.0).contains(&p[0]) && (1.0..3.0).contains(&p[1]),
                "{p:?}"
            );
        }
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
