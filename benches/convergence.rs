//! Mesh-convergence benchmark of the 3-tendon trunk, linear (P1) and quadratic (P2)
//! tetrahedra side by side.
//!
//! For each mesh of a refinement sequence it prints the free DOFs, the tip displacement along x
//! at u = (1, 0, 0), (30, 0, 0) and (100, 0, 0) N (each a Newton solve from rest, timed), and
//! its error against the Richardson-extrapolated value; then the Hausdorff distance of a 72 × 3
//! boundary (reduced solver, no gap filling) to the one on the finest mesh of the boundary set.
//!
//! Richardson extrapolation: on the quadratic 2-ring family at 22, 44 and 88 layers (h halves
//! each time) the observed order is `p = log2((d44 − d22) / (d88 − d44))` and the extrapolated
//! value `d88 + (d88 − d44) / (2^p − 1)`; the cross-section's refinement is added as the
//! difference between 3 and 2 rings at 44 layers (one refinement step; its own order is not
//! measured). Both orders converge to the same continuum answer, so P1 errors are against the
//! same value.
//!
//! Run: `cargo bench --bench convergence` (about 10 minutes on 2 cores; the 88-layer and
//! 3-ring meshes dominate). `-- --no-boundaries` skips the boundaries, `-- --quick` the meshes
//! above 20k DOFs (and so the extrapolation).

use softreach::mesh::Order;
use softreach::scenario::Scenario;
use softreach::statics::{NewtonSettings, Start, StaticSolver};
use softreach::workspace::boundary::PointLabel;
use softreach::workspace::run::{RunOptions, SolverKind, boundary_settings, run_boundary_with};
use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

const TENSIONS: [f64; 3] = [1.0, 30.0, 100.0];

#[derive(Clone, Copy, PartialEq)]
struct Mesh {
    order: Order,
    layers: usize,
    rings: usize,
}

fn scenario(m: Mesh) -> Scenario {
    let mut sc = Scenario::load(Path::new("scenarios/trunk-3-tendons.toml")).expect("scenario");
    sc.spec.mesh.order = Some(m.order.degree());
    sc.spec.mesh.layers = Some(m.layers);
    sc.spec.mesh.rings = Some(m.rings);
    sc
}

struct Row {
    mesh: Mesh,
    dofs: usize,
    dx: [f64; 3],
    seconds: [f64; 3],
    iterations: [usize; 3],
}

fn solve(m: Mesh) -> Row {
    let (model, _) = scenario(m).build_model().expect("model");
    let mut solver = StaticSolver::new(&model, NewtonSettings::default()).expect("solver");
    let mut row = Row {
        mesh: m,
        dofs: model.n_free,
        dx: [0.0; 3],
        seconds: [0.0; 3],
        iterations: [0; 3],
    };
    for (k, &t) in TENSIONS.iter().enumerate() {
        let u = [t, 0.0, 0.0];
        let t0 = Instant::now();
        let eq = solver.solve(&model, &u, Start::Rest).expect("equilibrium");
        row.seconds[k] = t0.elapsed().as_secs_f64();
        assert!(eq.converged, "no equilibrium at u = {u:?}");
        row.dx[k] = model.effector_position(&eq.q).x - model.effector_rest().x;
        row.iterations[k] = eq.iterations;
    }
    row
}

fn name(m: Mesh) -> String {
    format!("P{} {}x{}", m.order.degree(), m.layers, m.rings)
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let boundaries = !std::env::args().any(|a| a == "--no-boundaries");
    let p = |order, layers, rings| Mesh {
        order,
        layers,
        rings,
    };
    use Order::{Linear, Quadratic};
    let mut meshes = vec![
        p(Linear, 44, 2),
        p(Linear, 90, 3),
        p(Quadratic, 11, 2),
        p(Quadratic, 16, 2),
        p(Quadratic, 22, 2),
        p(Quadratic, 33, 2),
        p(Quadratic, 44, 2),
        p(Quadratic, 22, 1),
        p(Quadratic, 44, 1),
    ];
    if !quick {
        meshes.extend([
            p(Linear, 164, 4),
            p(Quadratic, 66, 2),
            p(Quadratic, 88, 2),
            p(Quadratic, 44, 3),
        ]);
    }
    println!(
        "softreach mesh convergence: 3-tendon trunk, tip displacement along x (mm), u = (t, 0, 0) N, Newton from rest"
    );
    let mut rows = Vec::new();
    for m in meshes {
        let r = solve(m);
        eprintln!("  {} done ({} dofs)", name(m), r.dofs);
        rows.push(r);
    }
    let find = |m: Mesh| rows.iter().find(|r| r.mesh == m);
    // Richardson on the quadratic 2-ring family, plus the ring correction.
    let reference: Option<[f64; 3]> = (|| {
        let (a, b, c) = (
            find(p(Quadratic, 22, 2))?,
            find(p(Quadratic, 44, 2))?,
            find(p(Quadratic, 88, 2))?,
        );
        let rings = find(p(Quadratic, 44, 3))?;
        let mut out = [0.0; 3];
        for k in 0..3 {
            let (d1, d2) = (b.dx[k] - a.dx[k], c.dx[k] - b.dx[k]);
            let order = (d1 / d2).log2();
            let extrapolated = c.dx[k] + d2 / (2f64.powf(order) - 1.0);
            out[k] = extrapolated + (rings.dx[k] - b.dx[k]);
            println!(
                "u = {:>5} N: P2 x 2 rings at 22/44/88 layers: observed order {order:.2}, extrapolated {:.4} mm; + ring correction (44x3 - 44x2) {:+.4} mm = {:.4} mm",
                TENSIONS[k],
                extrapolated * 1e3,
                (rings.dx[k] - b.dx[k]) * 1e3,
                out[k] * 1e3
            );
        }
        Some(out)
    })();
    println!(
        "{:<10} {:>9} {:>11} {:>11} {:>11} {:>8} {:>8} {:>8} {:>9} {:>9} {:>9} {:>6}",
        "mesh",
        "free_dofs",
        "dx@1N",
        "dx@30N",
        "dx@100N",
        "err@1N",
        "err@30N",
        "err@100",
        "t@1N_s",
        "t@30N_s",
        "t@100N_s",
        "it100"
    );
    for r in &rows {
        let err = |k: usize| {
            reference.map_or("-".to_string(), |e| {
                format!("{:+.2}%", 100.0 * (r.dx[k] / e[k] - 1.0))
            })
        };
        println!(
            "{:<10} {:>9} {:>11.5} {:>11.4} {:>11.4} {:>8} {:>8} {:>8} {:>9.3} {:>9.3} {:>9.3} {:>6}",
            name(r.mesh),
            r.dofs,
            r.dx[0] * 1e3,
            r.dx[1] * 1e3,
            r.dx[2] * 1e3,
            err(0),
            err(1),
            err(2),
            r.seconds[0],
            r.seconds[1],
            r.seconds[2],
            r.iterations[2]
        );
    }
    if let Some(e) = reference {
        let within = |r: &&Row| (1..3).all(|k| (r.dx[k] / e[k] - 1.0).abs() <= 0.01);
        if let Some(best) = rows
            .iter()
            .filter(|r| r.mesh.order == Quadratic)
            .filter(within)
            .min_by_key(|r| r.dofs)
        {
            println!(
                "fewest-DOF quadratic mesh within 1 % at 30 and 100 N: {} ({} free DOFs)",
                name(best.mesh),
                best.dofs
            );
        }
    }
    if !boundaries {
        return;
    }
    // Boundaries: 72 x 3 rays, reduced solver, sweep only; Hausdorff to the finest.
    let set = [
        p(Linear, 44, 2),
        p(Linear, 90, 3),
        p(Quadratic, 11, 2),
        p(Quadratic, 22, 2),
        p(Quadratic, 33, 2),
        p(Quadratic, 44, 2),
    ];
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut sweeps = Vec::new();
    for m in set {
        let mut sc = scenario(m);
        sc.spec.rays.n_z = 72;
        sc.spec.rays.n_x = 3;
        sc.spec.rays.gap_samples = 0;
        let (model, _) = sc.build_model().expect("model");
        let settings = boundary_settings(&sc, &model).expect("settings");
        let t0 = Instant::now();
        let run = run_boundary_with(
            &sc,
            &model,
            settings,
            RunOptions {
                solver: SolverKind::Reduced,
                threads,
                ..Default::default()
            },
            &AtomicBool::new(false),
            |_, _, _| {},
        )
        .expect("boundary");
        let pts: Vec<_> = run
            .points
            .iter()
            .filter(|q| q.label == PointLabel::Boundary)
            .map(|q| q.p)
            .collect();
        eprintln!("  boundary {} done", name(m));
        sweeps.push((m, model.n_free, pts, t0.elapsed().as_secs_f64()));
    }
    let finest = sweeps.last().expect("boundaries").2.clone();
    let hausdorff = |a: &[nalgebra::Vector3<f64>], b: &[nalgebra::Vector3<f64>]| {
        let one = |x: &[nalgebra::Vector3<f64>], y: &[nalgebra::Vector3<f64>]| {
            x.iter()
                .map(|p| {
                    y.iter()
                        .map(|q| (p - q).norm())
                        .fold(f64::INFINITY, f64::min)
                })
                .fold(0.0, f64::max)
        };
        one(a, b).max(one(b, a))
    };
    println!(
        "72 x 3 boundaries (reduced solver, {threads} threads, no gap filling), Hausdorff to {}:",
        name(set[set.len() - 1])
    );
    println!(
        "{:<10} {:>9} {:>7} {:>14} {:>9}",
        "mesh", "free_dofs", "points", "hausdorff_mm", "wall_s"
    );
    for (m, dofs, pts, wall) in &sweeps {
        println!(
            "{:<10} {:>9} {:>7} {:>14.3} {:>9.1}",
            name(*m),
            dofs,
            pts.len(),
            hausdorff(pts, &finest) * 1e3,
            wall
        );
    }
}
