//! What one vertex seed of a many-tendon sweep costs, and what a coarser level could save.
//!
//! The seeds of the 9-tendon trunk (`scenarios/trunk-3-sections.toml`) are the 2^9 vertices of
//! its tension box, each solved from rest through the model's coarse start: the equilibrium on
//! the coarser meshes first (17 layers × 1 ring, and 9 × 1 under it), carried over, then
//! Newton on the 12 078-DOF mesh. This bench measures, on every `--stride`-th vertex
//! (default 7: 74 of the 512, all tendon counts among them):
//!
//! 1. the Newton iterations and factorizations on the fine mesh per vertex, with the default
//!    coarse level and with two richer ones (17 × 2 and 33 × 1): does a better start save fine
//!    factorizations?
//! 2. how far the coarse level's own tip lies from the fine tip (absolute, and relative to the
//!    tip's displacement): the margin a seed screened on its coarse tip would need; and the
//!    share of a vertex's wall spent on the coarse levels, which such a screen would still
//!    pay for every vertex.
//!
//! Run: `cargo bench --bench seed_cost` (`-- --stride N`, `-- --scenario FILE` for another
//! generated trunk). Counts are deterministic; wall times are of one thread, each solver
//! warm (its symbolic analysis done once).

use softreach::scenario::Scenario;
use softreach::statics::{Model, Start, StaticSolver};
use std::path::Path;
use std::time::Instant;

#[allow(dead_code)]
mod common;
use common::arg;

/// The vertex of the box with bit k of `g` choosing input k's upper bound.
fn vertex(model: &Model, g: usize) -> Vec<f64> {
    model
        .actuators
        .iter()
        .enumerate()
        .map(|(k, a)| {
            if (g >> k) & 1 == 1 {
                a.upper()
            } else {
                a.lower()
            }
        })
        .collect()
}

/// The scenario's trunk at `layers` × `rings`.
fn trunk(sc: &Scenario, layers: usize, rings: usize) -> Model {
    let mut c = sc.clone();
    c.spec.mesh.layers = Some(layers);
    c.spec.mesh.rings = Some(rings);
    c.build_model().expect("coarse trunk").0
}

fn main() {
    let path = arg("--scenario").unwrap_or_else(|| "scenarios/trunk-3-sections.toml".into());
    let stride: usize = arg("--stride").map_or(7, |s| s.parse().expect("--stride N"));
    let sc = Scenario::load(Path::new(&path)).expect("scenario");
    let newton = sc.newton_settings();
    let (model, _) = sc.build_model().expect("model");
    let n_u = model.n_actuators();
    let picked: Vec<usize> = (0..1usize << n_u).step_by(stride.max(1)).collect();
    println!(
        "{path}: {} free DOFs, {n_u} inputs, {} of the 2^{n_u} vertices (every {stride}th)",
        model.n_free,
        picked.len()
    );

    // 1. Fine-mesh work per vertex with each coarse level.
    println!("\n1. fine-mesh work per vertex, by coarse level");
    println!(
        "{:>26} {:>12} {:>14} {:>14} {:>16} {:>10}",
        "coarse level",
        "coarse DOFs",
        "fine Newton it",
        "fine factors",
        "coarse Newton it",
        "wall s"
    );
    let variants: [(&str, Option<(usize, usize)>); 3] = [
        ("default (17 x 1, 9 x 1)", None),
        ("17 x 2", Some((17, 2))),
        ("33 x 1", Some((33, 1))),
    ];
    for (label, mesh) in variants {
        let mut m = sc.build_model().expect("model").0;
        if let Some((layers, rings)) = mesh {
            m.set_coarse(trunk(&sc, layers, rings))
                .expect("coarse level");
        }
        let coarse_dofs = m.coarse.as_ref().map_or(0, |c| c.model.n_free);
        let mut solver = StaticSolver::new(&m, newton.clone()).expect("solver");
        let (mut it, mut fact, mut cit) = (0usize, 0usize, 0usize);
        let t = Instant::now();
        for &g in &picked {
            let f0 = solver.factorizations();
            let eq = solver
                .solve(&m, &vertex(&m, g), Start::Rest)
                .expect("vertex equilibrium");
            assert!(eq.converged, "vertex {g}: no equilibrium");
            fact += solver.factorizations() - f0;
            it += eq.iterations;
            cit += eq.coarse_iterations;
        }
        let n = picked.len() as f64;
        println!(
            "{label:>26} {coarse_dofs:>12} {:>14.2} {:>14.2} {:>16.1} {:>10.2}",
            it as f64 / n,
            fact as f64 / n,
            cit as f64 / n,
            t.elapsed().as_secs_f64()
        );
    }

    // 2. The coarse levels' tips against the fine tip.
    let level = model
        .coarse
        .clone()
        .expect("the scenario has a coarse level");
    let lower = level.model.coarse.clone();
    let mut fine = StaticSolver::new(&model, newton.clone()).expect("solver");
    let mut coarse = StaticSolver::new(&level.model, newton.clone()).expect("solver");
    let mut coarser = lower
        .as_ref()
        .map(|l| StaticSolver::new(&l.model, newton.clone()).expect("solver"));
    let rest = model.effector_rest();
    let mut worst = [(0.0f64, 0.0f64); 2];
    let mut median: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
    let (mut t_fine, mut t_coarse) = (0.0, 0.0);
    for &g in &picked {
        let u = vertex(&model, g);
        let t = Instant::now();
        let pf = model.effector_position(&fine.solve(&model, &u, Start::Rest).expect("fine").q);
        t_fine += t.elapsed().as_secs_f64();
        let t = Instant::now();
        let pc = level.model.effector_position(
            &coarse
                .solve(&level.model, &u, Start::Rest)
                .expect("coarse")
                .q,
        );
        t_coarse += t.elapsed().as_secs_f64();
        let mut errs = vec![(pc - pf).norm()];
        if let (Some(l), Some(s)) = (lower.as_ref(), coarser.as_mut()) {
            let q = s.solve(&l.model, &u, Start::Rest).expect("coarser").q;
            errs.push((l.model.effector_position(&q) - pf).norm());
        }
        let d = (pf - rest).norm();
        for (k, e) in errs.into_iter().enumerate() {
            worst[k].0 = worst[k].0.max(e);
            // Relative to the tip's displacement, where it is not tiny (the all-slack vertex).
            if d > 0.01 {
                worst[k].1 = worst[k].1.max(e / d);
            }
            median[k].push(e);
        }
    }
    println!("\n2. coarse tip against fine tip over the same vertices");
    println!(
        "wall of the vertex solves {t_fine:.2} s, of which the coarse levels' solves (the same \
         as solving the coarse level alone) {t_coarse:.2} s ({:.0} %)",
        100.0 * t_coarse / t_fine
    );
    for (k, name) in [
        format!("{} DOFs", level.model.n_free),
        lower
            .as_ref()
            .map_or("-".into(), |l| format!("{} DOFs", l.model.n_free)),
    ]
    .iter()
    .enumerate()
    {
        if median[k].is_empty() {
            continue;
        }
        median[k].sort_by(f64::total_cmp);
        println!(
            "level of {name:>10}: tip error median {:.2} mm, worst {:.2} mm, worst {:.1} % of the tip displacement (tips moved > 10 mm)",
            1e3 * median[k][median[k].len() / 2],
            1e3 * worst[k].0,
            100.0 * worst[k].1
        );
    }
}
