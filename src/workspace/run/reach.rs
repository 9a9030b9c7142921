//! The single-target question: can the tip reach a point, and with which tensions?

use crate::error::{Error, Result};
use crate::nlp::reduced::{ReducedRaySolver, ReducedSettings};
use crate::nlp::solver::{Outcome, RaySolver};
use crate::scenario::RaysSpec;
use crate::statics::Model;
use crate::workspace::driver::{BoundarySettings, resolve_settings};
use crate::workspace::seeds::{acceptable, compute_seed_plan, solve_seeded};
use nalgebra::Vector3;
use serde::Serialize;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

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
    /// Actuator inputs that reach it (N for tendons, Pa for cavities; tendons first).
    pub u: Vec<f64>,
    /// How the best solve ended (serialized as its word, [`Outcome::as_str`]).
    pub status: Outcome,
    /// Relative equilibrium residual at the answer.
    pub residual: f64,
    /// Solves tried (the cold start and the seeds').
    pub starts: usize,
    /// Wall time (s).
    pub wall_seconds: f64,
}

/// Can the tip reach `target`? [`reach_with`] with the sweep's default settings
/// ([`resolve_settings`] of a default `[rays]` table): its seed grid and tolerances.
pub fn reach(
    model: &Model,
    target: Vector3<f64>,
    tol: f64,
    newton: crate::statics::NewtonSettings,
) -> Result<ReachAnswer> {
    let settings = resolve_settings(model, &RaysSpec::default(), newton.clone())?;
    reach_with(model, target, tol, newton, &settings)
}

/// Can the tip reach `target`? Solves eq. 4 with the reduced ray solver as the sweep solves a
/// ray: from the cold start, then again from every seed of the sweep (`settings.seed_plan()`,
/// [`compute_seed_plan`]: the `seed_nd` grid or the Sobol seeds) that is closer to the target
/// than the best answer by more than `settings.certificate_tol`, closest first (at most three), and
/// keeps the closest answer whose equilibrium residual is within `settings.max_residual`
/// ([`solve_seeded`]). It uses the reduced solver: the full-space solver, tried from the
/// earlier version's starts (rest and a 3^n_u tension grid), failed from all of them on a
/// target 1 m above the small trunk.
pub fn reach_with(
    model: &Model,
    target: Vector3<f64>,
    tol: f64,
    newton: crate::statics::NewtonSettings,
    settings: &BoundarySettings,
) -> Result<ReachAnswer> {
    let t0 = Instant::now();
    let never = AtomicBool::new(false);
    let seeds = compute_seed_plan(
        model,
        settings.seed_plan(),
        newton.clone(),
        crate::cores(),
        &never,
        settings.exclude_self_contact,
    )?;
    let mut solver = ReducedRaySolver::new(
        model,
        ReducedSettings {
            newton,
            ..ReducedSettings::default()
        },
    )?;
    solver.use_anchors(seeds.anchors());
    let (b, work) = solve_seeded(
        &mut solver,
        target,
        None,
        &seeds,
        settings.certificate_tol,
        settings.max_residual,
    )?;
    if !acceptable(&b, settings.max_residual) {
        return Err(Error::Optimizer(format!(
            "no start reached an acceptable solution for target {target:?} ({} starts, the \
             last ended {})",
            1 + work.tries,
            b.status
        )));
    }
    Ok(ReachAnswer {
        target: [target.x, target.y, target.z],
        reachable: b.distance <= tol,
        tol,
        closest: [b.p_e.x, b.p_e.y, b.p_e.z],
        distance: b.distance,
        u: b.u.clone(),
        status: b.status,
        residual: b.residual,
        starts: 1 + work.tries,
        wall_seconds: t0.elapsed().as_secs_f64(),
    })
}
