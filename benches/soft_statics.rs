//! Soft-robot statics benchmark: every vertex of the tension box solved from rest, on SOFA's
//! Trunk at SOFA's own material (`scenarios/sofa-trunk-soft.toml`: 450 kPa, 42 g, gravity
//! along −y, four long cables), on the same robot hanging along its axis
//! (`scenarios/sofa-trunk-soft-hanging.toml`) and on the paper's trunk
//! (`scenarios/trunk-3-tendons.toml`),
//! each with the default solver (the shifted Newton, 30 iterations per load step) beside the
//! hybrid tangent with 100 iterations (what `sofa-trunk-soft.toml` sets), both on the fine
//! mesh alone, and the hybrid tangent again from the model's coarse start (the solve on the
//! coarse level carried over), in the same run.
//!
//! Run: `cargo bench --bench soft_statics` (add `-- --bound 0.25` to scale the soft trunk's
//! tension box, `-- --only soft`, `-- --only hanging` or `-- --only paper` for one robot,
//! `-- --new-only` for the
//! last solver only, `-- --first N` for the first N vertices only). Prints, per vertex and solver: converged or why not, Newton iterations,
//! numeric factorizations (on the fine mesh), load steps, projected steps, Newton iterations on
//! the coarse levels and wall time; then the worst and
//! median over the vertices. Wall times are of one cold solve each (a fresh solver per
//! vertex, its symbolic analysis included), on one thread.

use softreach::scenario::Scenario;
use softreach::statics::{NewtonSettings, Start, StaticSolver, TangentMode};
use std::path::Path;
use std::time::Instant;

struct Row {
    ok: bool,
    iterations: usize,
    factorizations: usize,
    seconds: f64,
}

/// The solvers compared: (label, settings, keep the model's coarse start). The paper trunk's
/// coarse level is its generator's coarser mesh; a mesh file's (the soft trunk) is its own
/// mesh at order 1. "--new-only" runs the last row only.
fn solvers() -> Vec<(&'static str, NewtonSettings, bool)> {
    let shifted = NewtonSettings {
        tangent: TangentMode::Shifted,
        max_iterations: 30,
        ..NewtonSettings::default()
    };
    let hybrid = NewtonSettings {
        tangent: TangentMode::Hybrid,
        max_iterations: 100,
        ..NewtonSettings::default()
    };
    vec![
        (
            "shifted-30, fine mesh only (before)",
            shifted.clone(),
            false,
        ),
        ("hybrid-100, fine mesh only", hybrid.clone(), false),
        ("hybrid-100, coarse start", hybrid, true),
    ]
}

fn vertices(bounds: &[f64]) -> Vec<Vec<f64>> {
    let n = bounds.len();
    (0..1usize << n)
        .map(|m| {
            (0..n)
                .map(|k| if m >> k & 1 == 1 { bounds[k] } else { 0.0 })
                .collect()
        })
        .collect()
}

fn run(name: &str, path: &str, bound: Option<f64>, new_only: bool, first: usize) {
    let sc = Scenario::load(Path::new(path)).expect("scenario");
    let (model, _) = sc.build_model().expect("model");
    let bounds: Vec<f64> = model
        .actuators
        .iter()
        .map(|t| bound.unwrap_or(t.upper()))
        .collect();
    println!(
        "\n## {name}: {path}, {} free DOFs, tension box [0, {:?}] N, {} vertices",
        model.n_free,
        bounds,
        1usize << bounds.len()
    );
    println!(
        "| solver | u (N) | converged | iterations | factorizations | load steps | projected | \
         coarse iterations | s |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    let all = solvers();
    let n_solvers = all.len();
    let mut bare = model.clone();
    bare.coarse = None;
    for (i, (label, settings, coarse)) in all.into_iter().enumerate() {
        if new_only && i + 1 < n_solvers {
            continue;
        }
        if coarse && model.coarse.is_none() {
            println!("| {label} | (the model has no coarse level) |");
            continue;
        }
        let model = if coarse { &model } else { &bare };
        let mut rows = Vec::new();
        for u in vertices(&bounds).into_iter().take(first) {
            let t = Instant::now();
            let mut solver = StaticSolver::new(model, settings.clone()).expect("solver");
            let res = solver.solve(model, &u, Start::Rest);
            let seconds = t.elapsed().as_secs_f64();
            let factorizations = solver.factorizations();
            let (ok, iterations, detail) = match &res {
                Ok(eq) => (
                    true,
                    eq.iterations,
                    format!(
                        "| {} | {} | {} ",
                        eq.load_steps, eq.projected_steps, eq.coarse_iterations
                    ),
                ),
                Err(softreach::Error::NotConverged {
                    iterations,
                    message,
                    ..
                }) => (false, *iterations, format!("| {message} | ")),
                Err(e) => (false, 0, format!("| {e} | ")),
            };
            println!(
                "| {label} | {u:?} | {ok} | {iterations} | {factorizations} {detail}| {seconds:.2} |"
            );
            rows.push(Row {
                ok,
                iterations,
                factorizations,
                seconds,
            });
        }
        let solved = rows.iter().filter(|r| r.ok).count();
        let mut f: Vec<usize> = rows.iter().map(|r| r.factorizations).collect();
        let mut s: Vec<f64> = rows.iter().map(|r| r.seconds).collect();
        let mut it: Vec<usize> = rows.iter().map(|r| r.iterations).collect();
        f.sort();
        it.sort();
        s.sort_by(f64::total_cmp);
        println!(
            "summary {name} {label}: {solved}/{} solved; factorizations median {} max {}; \
             iterations median {} max {}; seconds median {:.2} max {:.2}",
            rows.len(),
            f[f.len() / 2],
            f[f.len() - 1],
            it[it.len() / 2],
            it[it.len() - 1],
            s[s.len() / 2],
            s[s.len() - 1]
        );
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let value = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let bound = value("--bound").map(|b| b.parse::<f64>().expect("--bound takes newtons"));
    let only = value("--only");
    let new_only = args.iter().any(|a| a == "--new-only");
    let first = value("--first").map_or(usize::MAX, |n| n.parse().expect("--first takes a count"));
    let wanted = |name: &str| only.as_deref().is_none_or(|o| o == name);
    if wanted("soft") {
        run(
            "soft SOFA trunk",
            "scenarios/sofa-trunk-soft.toml",
            bound,
            new_only,
            first,
        );
    }
    if wanted("hanging") {
        run(
            "soft SOFA trunk hanging along its axis",
            "scenarios/sofa-trunk-soft-hanging.toml",
            bound,
            new_only,
            first,
        );
    }
    if wanted("paper") {
        run(
            "paper trunk",
            "scenarios/trunk-3-tendons.toml",
            None,
            new_only,
            first,
        );
    }
}
