//! Mesh convergence of the 3-tendon trunk with tendon guides spread over a contact patch
//! (`route.guide_radius`), against today's point guides (radius 0).
//!
//! For each patch radius and each mesh (quadratic, 2 rings at 11, 16, 22, 33, 44, 88 layers
//! and 44 × 3) it prints the free DOFs and the tip displacement along x at u = (1, 0, 0),
//! (30, 0, 0) and (100, 0, 0) N (Newton from rest, as `benches/convergence.rs`), then the
//! Richardson extrapolation over 22/44/88 layers plus the 44 × 3 − 44 × 2 cross-section term,
//! each mesh's error and the coarsest mesh within 1 % at 30 and 100 N. `--cost` instead
//! prints, per radius, the tangent pattern's nonzeros, the median time of one Cholesky
//! factorization at rest (of 7) and of one Newton solve from rest at 100 N (of 3) on a few
//! meshes.
//!
//! Run: `cargo bench --bench guide_patch -- --radii 0,0.001,0.002 [--patch tangent|section]
//! [--meshes 11x2,22x2] [--cost]` (radii in m).

#[allow(dead_code)]
mod common;

use softreach::scenario::{GuidePatch, Scenario};
use softreach::statics::{NewtonSettings, Start, StaticSolver};
use std::io::Write;
use std::path::Path;
use std::time::Instant;

const TENSIONS: [f64; 3] = [1.0, 30.0, 100.0];

fn scenario(layers: usize, rings: usize, radius: f64, patch: GuidePatch) -> Scenario {
    let mut sc = Scenario::load(Path::new("scenarios/trunk-3-tendons.toml")).expect("scenario");
    sc.spec.mesh.order = Some(2);
    sc.spec.mesh.layers = Some(layers);
    sc.spec.mesh.rings = Some(rings);
    for t in &mut sc.spec.tendon {
        let r = t.route.as_mut().expect("route tendons");
        r.guide_radius = radius;
        r.guide_patch = patch;
    }
    sc
}

/// Mean number of distinct nodes per guide over all tendons.
fn nodes_per_guide(model: &softreach::statics::Model) -> f64 {
    let (mut n, mut g) = (0usize, 0usize);
    for t in model.actuators.iter().filter_map(|a| a.as_tendon()) {
        for p in &t.points[1..] {
            n += p.node_weights().count();
            g += 1;
        }
    }
    n as f64 / g as f64
}

fn main() {
    let radii: Vec<f64> = common::arg("--radii")
        .unwrap_or_else(|| "0".into())
        .split(',')
        .map(|s| s.parse().expect("radius (m)"))
        .collect();
    let patch = match common::arg("--patch").as_deref() {
        None | Some("tangent") => GuidePatch::Tangent,
        Some("section") => GuidePatch::Section,
        Some(p) => panic!("unknown patch {p}"),
    };
    let cost = std::env::args().any(|a| a == "--cost");
    let default_meshes = if cost {
        "11x2,16x2,33x2"
    } else {
        "11x2,16x2,22x2,33x2,44x2,88x2,44x3"
    };
    let meshes: Vec<(usize, usize)> = common::arg("--meshes")
        .unwrap_or_else(|| default_meshes.into())
        .split(',')
        .map(|m| {
            let (l, r) = m.split_once('x').expect("LAYERSxRINGS");
            (l.parse().unwrap(), r.parse().unwrap())
        })
        .collect();
    let mut out = std::io::stdout();
    for &a in &radii {
        println!("== guide patch radius {:.2} mm ({patch:?})", a * 1e3);
        if cost {
            println!(
                "{:<8} {:>9} {:>10} {:>11} {:>10} {:>11}",
                "mesh", "free_dofs", "nnz", "nodes/guide", "factor_ms", "solve100_s"
            );
            for &(l, r) in &meshes {
                let (model, _) = scenario(l, r, a, patch).build_model().expect("model");
                // Warm-up, then the median of 7.
                common::factorization_seconds(&model, 1);
                let t = common::factorization_seconds(&model, 7);
                // Newton from rest at u = (100, 0, 0) N: median of 3.
                let mut solver =
                    StaticSolver::new(&model, NewtonSettings::default()).expect("solver");
                let solves: Vec<f64> = (0..3)
                    .map(|_| {
                        let t0 = Instant::now();
                        let eq = solver
                            .solve(&model, &[100.0, 0.0, 0.0], Start::Rest)
                            .expect("equilibrium");
                        assert!(eq.converged);
                        t0.elapsed().as_secs_f64()
                    })
                    .collect();
                println!(
                    "{:<8} {:>9} {:>10} {:>11.1} {:>10.2} {:>11.2}",
                    format!("{l}x{r}"),
                    model.n_free,
                    model.pattern.nnz(),
                    nodes_per_guide(&model),
                    t * 1e3,
                    common::median(&solves)
                );
                out.flush().ok();
            }
            continue;
        }
        println!(
            "{:<8} {:>9} {:>11} {:>9} {:>9} {:>11} {:>8} {:>6}",
            "mesh", "free_dofs", "nodes/guide", "dx@1N", "dx@30N", "dx@100N", "t_all_s", "it100"
        );
        let mut rows: Vec<((usize, usize), usize, [f64; 3])> = Vec::new();
        for &(l, r) in &meshes {
            let (model, _) = scenario(l, r, a, patch).build_model().expect("model");
            let mut solver = StaticSolver::new(&model, NewtonSettings::default()).expect("solver");
            let mut dx = [0.0; 3];
            let mut it = 0;
            let t0 = Instant::now();
            for (k, &t) in TENSIONS.iter().enumerate() {
                let u = [t, 0.0, 0.0];
                let eq = solver.solve(&model, &u, Start::Rest).expect("equilibrium");
                assert!(eq.converged, "no equilibrium at u = {u:?}");
                dx[k] = model.effector_position(&eq.q).x - model.effector_rest().x;
                it = eq.iterations;
            }
            println!(
                "{:<8} {:>9} {:>11.1} {:>9.5} {:>9.4} {:>11.4} {:>8.1} {:>6}",
                format!("{l}x{r}"),
                model.n_free,
                nodes_per_guide(&model),
                dx[0] * 1e3,
                dx[1] * 1e3,
                dx[2] * 1e3,
                t0.elapsed().as_secs_f64(),
                it
            );
            out.flush().ok();
            rows.push(((l, r), model.n_free, dx));
        }
        let find = |m: (usize, usize)| rows.iter().find(|r| r.0 == m).map(|r| r.2);
        let (Some(a22), Some(a44), Some(a88), Some(b44)) =
            (find((22, 2)), find((44, 2)), find((88, 2)), find((44, 3)))
        else {
            continue;
        };
        let mut reference = [0.0; 3];
        for k in 0..3 {
            let (d1, d2) = (a44[k] - a22[k], a88[k] - a44[k]);
            let p = (d1 / d2).log2();
            let extrapolated = a88[k] + d2 / (2f64.powf(p) - 1.0);
            reference[k] = extrapolated + (b44[k] - a44[k]);
            println!(
                "u = {:>5} N: order {p:.2}, Richardson {:.4} mm, + rings (44x3 - 44x2) {:+.4} mm = {:.4} mm",
                TENSIONS[k],
                extrapolated * 1e3,
                (b44[k] - a44[k]) * 1e3,
                reference[k] * 1e3
            );
        }
        println!(
            "{:<8} {:>9} {:>8} {:>8} {:>8}",
            "mesh", "free_dofs", "err@1N", "err@30N", "err@100"
        );
        for (m, dofs, dx) in &rows {
            let e = |k: usize| 100.0 * (dx[k] / reference[k] - 1.0);
            println!(
                "{:<8} {:>9} {:>+7.2}% {:>+7.2}% {:>+7.2}%",
                format!("{}x{}", m.0, m.1),
                dofs,
                e(0),
                e(1),
                e(2)
            );
        }
        if let Some(best) = rows
            .iter()
            .filter(|(_, _, dx)| (1..3).all(|k| (dx[k] / reference[k] - 1.0).abs() <= 0.01))
            .min_by_key(|r| r.1)
        {
            println!(
                "fewest-DOF mesh within 1 % at 30 and 100 N: {}x{} ({} free DOFs)",
                best.0.0, best.0.1, best.1
            );
        }
        out.flush().ok();
    }
}
