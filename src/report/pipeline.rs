//! `softreach report` end to end: find or compute the boundary and the forward cloud, time
//! the forward method at the paper's resolution (n_d = 100, a measured subgrid extrapolated
//! when the full grid is too long), check the enclosure and distances, write the report.
//!
//! Layout of the output folder: `boundary/` (the `boundary` outputs), `forward/` (the cloud),
//! `forward-timing/` (the timing subgrid, when one was needed), and `report.md`,
//! `report.json`, `overlay.png`, `overlay.svg`. Existing `boundary/boundary.csv`,
//! `forward/forward.csv` and `forward-timing/summary.json` are reused, so a report can be
//! re-made without solving again.

use super::{
    CostRow, MethodCost, Report, boundary_points, boundary_to_cloud, enclosure, grid_resolution,
    paper_costs, read_ray_directions, write_report,
};
use crate::error::{Error, Result};
use crate::forward::{
    ForwardSettings, TensionSet, read_forward_csv, run_forward, write_forward_outputs,
};
use crate::nlp::ipopt::kkt::KktSolver;
use crate::scenario::Scenario;
use crate::workspace::boundary::read_csv;
use crate::workspace::certificate::{differs_from_model, summary_beside};
use crate::workspace::run::{
    RunOptions, SolverKind, boundary_settings, run_boundary_with, write_boundary_outputs,
};
use nalgebra::Vector3;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

/// The paper's grid: values per tendon.
pub const PAPER_ND: usize = 100;
/// The paper's sweep: 72 × 12 rays.
pub const PAPER_RAYS: usize = 864;
/// Stretches of the n_d = 100 walk that a report times when it does not solve the whole grid
/// ([`ForwardSettings::stretches`]): spread evenly along the walk, so the sample sees the
/// tension box's far corners too and not only its first, where all inputs but the last two
/// stay at their lower bounds and each step is cheap.
pub const TIMING_STRETCHES: usize = 8;

/// Options of a report (documented defaults in [`Default`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ReportOptions {
    /// Use this boundary CSV instead of `<dir>/boundary/boundary.csv`.
    pub boundary: Option<PathBuf>,
    /// Use this forward CSV instead of `<dir>/forward/forward.csv`.
    pub forward: Option<PathBuf>,
    /// Grid values per tendon of the cloud; None = [`default_nd`].
    pub n_d: Option<usize>,
    /// Override `[rays] n_z` for a boundary run.
    pub n_z: Option<usize>,
    /// Override `[rays] n_x` for a boundary run.
    pub n_x: Option<usize>,
    /// Points of the n_d = 100 walk timed when the cloud is not that grid, in
    /// [`TIMING_STRETCHES`] stretches spread along the walk; 0 skips the timing. Default 10000.
    pub timing_points: usize,
    /// Worker threads of the forward runs; None = one per core.
    pub threads: Option<usize>,
    /// Tolerance of the enclosure check (m). Default 1e-6.
    pub tol: f64,
    /// Ray solver of a boundary run. Default [`SolverKind::Reduced`] (on every core; its
    /// output does not depend on the thread count); [`SolverKind::Full`] runs in one thread.
    pub solver: SolverKind,
    /// KKT solver of the full-space ray solver. Default [`KktSolver::Structured`].
    pub kkt: KktSolver,
}

impl Default for ReportOptions {
    fn default() -> Self {
        ReportOptions {
            boundary: None,
            forward: None,
            n_d: None,
            n_z: None,
            n_x: None,
            timing_points: 10_000,
            threads: None,
            tol: 1e-6,
            solver: SolverKind::Reduced,
            kkt: KktSolver::Structured,
        }
    }
}

/// Default cloud resolution: the largest n_d with n_d^n_u ≤ 10000 (100 for 2 tendons, 21 for
/// 3, 10 for 4), at least 2.
pub fn default_nd(n_u: usize) -> usize {
    let fits = |m: usize| {
        (0..n_u)
            .try_fold(1usize, |a, _| a.checked_mul(m))
            .is_some_and(|t| t <= 10_000)
    };
    (2..=10_000).take_while(|&m| fits(m)).last().unwrap_or(2)
}

/// What a report run did.
#[derive(Debug, Clone)]
pub struct ReportRun {
    /// The report.
    pub report: Report,
    /// Whether the boundary was computed (not read).
    pub ran_boundary: bool,
    /// Whether the cloud was computed (not read).
    pub ran_forward: bool,
    /// Whether the forward timing subgrid was computed.
    pub ran_timing: bool,
}

fn read_json(path: &Path) -> Option<Value> {
    let text = std::fs::read_to_string(path).ok()?;
    serde_json::from_str(&text).ok()
}

fn f64_at(v: &Value, path: &[&str]) -> Option<f64> {
    path.iter().try_fold(v, |v, k| v.get(k))?.as_f64()
}

/// Run (or reuse) everything and write the report into `dir`.
pub fn run_report(scenario: &Scenario, dir: &Path, opts: &ReportOptions) -> Result<ReportRun> {
    if !(opts.tol >= 0.0 && opts.tol.is_finite()) {
        return Err(Error::InvalidArgument(
            "--tol must be a length >= 0 in m".into(),
        ));
    }
    let (model, _) = scenario.build_model()?;
    let n_u = model.n_actuators();
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    // The boundary.
    let mut ran_boundary = false;
    let boundary_file = match &opts.boundary {
        Some(f) => f.clone(),
        None => {
            let f = dir.join("boundary").join("boundary.csv");
            if !f.is_file() {
                let mut sc = scenario.clone();
                if let Some(n) = opts.n_z {
                    sc.spec.rays.n_z = n;
                }
                if let Some(n) = opts.n_x {
                    sc.spec.rays.n_x = n;
                }
                if sc.spec.rays.n_z < 2 || sc.spec.rays.n_x < 1 {
                    return Err(Error::InvalidArgument(
                        "--n-z must be at least 2 and --n-x at least 1".into(),
                    ));
                }
                let settings = boundary_settings(&sc, &model).map_err(|e| sc.locate(e))?;
                let mut last = 0;
                // The reduced solver on every core (its output does not depend on the thread
                // count); the full-space one in one thread (Ipopt is not thread-safe).
                let options = RunOptions {
                    solver: opts.solver,
                    threads: match opts.solver {
                        SolverKind::Reduced => opts.threads.unwrap_or_else(crate::cores),
                        SolverKind::Full => 1,
                    },
                    kkt: opts.kkt,
                };
                let run = run_boundary_with(
                    &sc,
                    &model,
                    settings,
                    options,
                    &AtomicBool::new(false),
                    |d, n, _| {
                        if d * 20 / n.max(1) != last {
                            last = d * 20 / n.max(1);
                            log::info!("boundary: {d}/{n} solves");
                        }
                    },
                )?;
                write_boundary_outputs(&dir.join("boundary"), &run, n_u)?;
                ran_boundary = true;
            }
            f
        }
    };
    let bpoints = read_csv(&boundary_file)?;
    let bsummary = summary_beside(&boundary_file).filter(|v| v.get("operations").is_some());
    // The cloud.
    let mut ran_forward = false;
    let forward_file = match &opts.forward {
        Some(f) => f.clone(),
        None => {
            let f = dir.join("forward").join("forward.csv");
            if !f.is_file() {
                let n_d = opts.n_d.unwrap_or_else(|| default_nd(n_u));
                let mut s = ForwardSettings::for_scenario(TensionSet::Grid { n_d }, scenario);
                s.threads = opts.threads;
                let run = run_forward(Some(scenario), &model, &s)?;
                write_forward_outputs(&dir.join("forward"), &run)?;
                ran_forward = true;
            }
            f
        }
    };
    let cloud_rows = read_forward_csv(&forward_file)?;
    if cloud_rows.iter().any(|p| p.u.len() != n_u) {
        return Err(Error::InvalidArgument(format!(
            "{}: the cloud has {} tensions per row but the scenario has {n_u} tendons",
            forward_file.display(),
            cloud_rows[0].u.len()
        )));
    }
    let fsummary = summary_beside(&forward_file).filter(|v| v.get("planned_points").is_some());
    let cloud_nd = fsummary
        .as_ref()
        .and_then(|v| v.pointer("/settings/tensions/n_d"))
        .and_then(Value::as_u64)
        .map(|n| n as usize);
    // Forward cost at the paper's resolution.
    let paper_ops = (PAPER_ND as f64).powi(n_u as i32);
    let full_paper_grid = cloud_nd == Some(PAPER_ND)
        && fsummary
            .as_ref()
            .is_some_and(|v| v["points"].as_u64() == v["planned_points"].as_u64());
    let mut ran_timing = false;
    let timing: Option<Value> = if full_paper_grid {
        fsummary.clone()
    } else {
        let f = dir.join("forward-timing").join("summary.json");
        match read_json(&f) {
            Some(v) => Some(v),
            None if opts.timing_points > 0 => {
                let mut s = ForwardSettings::new(
                    TensionSet::Grid { n_d: PAPER_ND },
                    scenario.newton_settings(),
                );
                s.threads = opts.threads;
                s.limit = Some(opts.timing_points);
                // Stretches spread over the whole walk, each as long as the whole grid's
                // blocks allow (its first point from rest, as the grid's blocks start).
                s.stretches = TIMING_STRETCHES;
                s.block_len = crate::forward::MAX_BLOCK;
                let run = run_forward(Some(scenario), &model, &s)?;
                write_forward_outputs(&dir.join("forward-timing"), &run)?;
                ran_timing = true;
                read_json(&f)
            }
            None => None,
        }
    };
    let forward_cost = match &timing {
        Some(v) => {
            let points = v["points"].as_u64().unwrap_or(0) as usize;
            let threads = v["threads"].as_u64().unwrap_or(0);
            let wall = f64_at(v, &["wall_seconds"]);
            let stretches = v
                .pointer("/settings/stretches")
                .and_then(Value::as_u64)
                .unwrap_or(1);
            let note = if full_paper_grid {
                format!("measured: the full {PAPER_ND}^{n_u} grid on {threads} threads")
            } else if stretches > 1 {
                format!(
                    "{points} points of the {PAPER_ND}^{n_u} serpentine walk, in {stretches} stretches spread evenly along it (each from rest), measured on {threads} threads, time scaled by {paper_ops:.0e} / {points}"
                )
            } else {
                // The walk's first points vary the last two inputs only.
                let held = match n_u {
                    0..=2 => String::new(),
                    3 => " (input 1 at its lower bound)".to_string(),
                    _ => format!(" (inputs 1..{} at their lower bounds)", n_u - 2),
                };
                format!(
                    "{points} points of the {PAPER_ND}^{n_u} serpentine walk measured on {threads} threads{held}, time scaled by {paper_ops:.0e} / {points}"
                )
            };
            MethodCost::scaled(paper_ops, points, wall, note)
        }
        None => MethodCost {
            operations: paper_ops,
            seconds: None,
            extrapolated: false,
            measured_operations: 0,
            measured_seconds: None,
            note: "not timed (--timing-points 0)".into(),
        },
    };
    // Optimization cost at 864 rays.
    let optimization = match &bsummary {
        Some(v) => {
            let total = v
                .pointer("/operations/total")
                .and_then(Value::as_u64)
                .unwrap_or(0) as usize;
            let rays = v
                .pointer("/operations/rays")
                .and_then(Value::as_u64)
                .unwrap_or(0) as usize;
            // Rays copied from their mirror images are part of the sweep but not solved.
            let copies = v
                .pointer("/operations/ray_copies")
                .and_then(Value::as_u64)
                .unwrap_or(0) as usize;
            let sweep = rays + copies;
            let wall = f64_at(v, &["wall_seconds"]);
            let ops = if sweep == PAPER_RAYS || sweep == 0 {
                total as f64
            } else {
                total as f64 * PAPER_RAYS as f64 / sweep as f64
            };
            let copied = if copies > 0 {
                format!(" ({copies} more copied from their mirror images)")
            } else {
                String::new()
            };
            let note = if sweep == PAPER_RAYS {
                format!(
                    "measured: {rays} rays{copied} + {} gap solves",
                    total.saturating_sub(rays)
                )
            } else {
                format!(
                    "{rays} rays{copied} + {} gap solves measured, operations and time scaled by {PAPER_RAYS} / {sweep}",
                    total.saturating_sub(rays)
                )
            };
            MethodCost::scaled(ops, total, wall, note)
        }
        None => MethodCost {
            operations: bpoints.len() as f64,
            seconds: None,
            extrapolated: false,
            measured_operations: bpoints.len(),
            measured_seconds: None,
            note: "no summary.json beside the boundary file: time unknown".into(),
        },
    };
    // Checks.
    let bnd = boundary_points(&bpoints);
    let bnd_p: Vec<Vector3<f64>> = bnd.iter().map(|b| b.1).collect();
    let cloud: Vec<Vector3<f64>> = cloud_rows
        .iter()
        .filter(|p| p.converged)
        .map(|p| p.p)
        .collect();
    if bnd.is_empty() {
        return Err(Error::InvalidArgument(format!(
            "{}: no point labelled `boundary`",
            boundary_file.display()
        )));
    }
    if cloud.is_empty() {
        return Err(Error::InvalidArgument(format!(
            "{}: no converged point",
            forward_file.display()
        )));
    }
    let rays = read_ray_directions(&boundary_file)?;
    let sphere = bsummary.as_ref().and_then(|v| {
        let c = v.pointer("/rays/center")?.as_array()?;
        let c: Vec<f64> = c.iter().filter_map(Value::as_f64).collect();
        let r = f64_at(v, &["rays", "radius"])?;
        (c.len() == 3).then(|| (Vector3::new(c[0], c[1], c[2]), r))
    });
    let enc = enclosure(&bnd_p, &cloud, &rays, sphere, opts.tol)?;
    let distances = boundary_to_cloud(&bnd, &cloud)?;
    // A boundary file without targets (written elsewhere) gets the enclosure check only.
    let closest_point = match crate::workspace::certificate::promises_from_csv(&bpoints) {
        Ok(promises) => Some(crate::workspace::certificate::closest_point_check(
            &promises, &cloud, opts.tol,
        )),
        Err(e) => {
            log::warn!("{}: no per-ray test: {e}", boundary_file.display());
            None
        }
    };
    let resolution = cloud_nd.and_then(|n| grid_resolution(&cloud_rows, n, n_u));
    let surface = crate::workspace::boundary::read_boundary(&boundary_file)
        .and_then(|(points, _)| crate::workspace::surface::Surface::build(&points))
        .map_err(|e| log::info!("no boundary surface: {e}"))
        .ok()
        .map(|s| s.stats);
    let cloud_hull_volume = crate::workspace::surface::convex_hull(&cloud).map(|h| h.volume);
    // Files computed from another model than the scenario's: said, and checked anyway.
    let scenario_name = scenario
        .path
        .as_ref()
        .map_or("the scenario".into(), |p| p.display().to_string());
    let notes: Vec<String> = [("boundary", &boundary_file), ("cloud", &forward_file)]
        .into_iter()
        .filter_map(|(what, file)| {
            differs_from_model(file, &model).map(|theirs| {
                format!(
                    "the {what} {} comes from another model than {scenario_name}: {theirs}",
                    file.display()
                )
            })
        })
        .collect();
    let report = Report {
        notes,
        scenario: scenario.path.clone(),
        boundary_file,
        forward_file,
        boundary_points: bnd.len(),
        cloud_points: cloud.len(),
        cloud_failures: cloud_rows.len() - cloud.len(),
        boundary_failures: bpoints.iter().filter(|p| p.label == "failed").count(),
        enclosure: enc,
        closest_point,
        distances,
        cloud_resolution: resolution,
        costs: CostRow {
            n_u,
            free_dofs: model.n_free,
            forward: forward_cost,
            optimization,
            paper: paper_costs(n_u),
        },
        surface,
        cloud_hull_volume,
    };
    write_report(dir, &report, &cloud, &bnd_p)?;
    Ok(ReportRun {
        report,
        ran_boundary,
        ran_forward,
        ran_timing,
    })
}
