//! The single-target question: can the tip reach a point, and with which tensions?

use crate::error::{Error, Result};
use crate::nlp::reduced::{ReducedRaySolver, ReducedSettings};
use crate::nlp::solver::{EquilibriumPoint, RayResult, RaySolver};
use crate::statics::Model;
use crate::statics::{Start, StaticSolver};
use nalgebra::Vector3;
use serde::Serialize;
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
    let mut best: Option<RayResult<EquilibriumPoint>> = None;
    let mut starts = 0;
    let consider = |r: RayResult<EquilibriumPoint>,
                    best: &mut Option<RayResult<EquilibriumPoint>>| {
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
            let r = solver.solve_ray(target, Some(&EquilibriumPoint { u, q }))?;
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
