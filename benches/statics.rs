//! Static-model benchmark, linear (P1) and quadratic (P2) tetrahedra side by side: assembly,
//! one sparse factorization (the floor), a Newton solve from rest at u = (60, 20, 0) N and one
//! at u = (100, 0, 0) N, on the 3-tendon trunk at several meshes.
//!
//! Run: `cargo bench --bench statics` (add `-- --large` for the 30k-DOF meshes). Prints medians.

use softreach::fem::model::ModelScratch;
use softreach::scenario::Scenario;
use softreach::statics::linear::SparseCholesky;
use softreach::statics::{NewtonSettings, Start, StaticSolver};
use std::time::Instant;

fn scenario(order: usize, layers: usize, rings: usize) -> String {
    let mut s = format!(
        r#"
[mesh]
generator = "trunk"
order = {order}
layers = {layers}
rings = {rings}
[material]
young = 1.8e7
poisson = 0.45
density = 1070.0
[loads]
gravity = [0.0, 0.0, -9.81]
"#
    );
    for a in [0.0, 120.0, 240.0] {
        s.push_str(&format!(
            "[[tendon]]\nroute = {{ angle_deg = {a}, base_radius = 0.0091, tip_radius = 0.0037, z_end = 0.185, guides = 20 }}\nmax_tension = 100.0\n"
        ));
    }
    s
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn time<F: FnMut()>(reps: usize, mut f: F) -> f64 {
    median(
        (0..reps)
            .map(|_| {
                let t = Instant::now();
                f();
                t.elapsed().as_secs_f64()
            })
            .collect(),
    )
}

fn main() {
    let large = std::env::args().any(|a| a == "--large");
    // (order, layers, rings): the former P1 default and its refinements, the P2 default and
    // its neighbours.
    let mut cases = vec![
        (1, 44, 2),
        (1, 90, 3),
        (2, 11, 2),
        (2, 16, 2),
        (2, 22, 2),
        (2, 33, 2),
    ];
    if large {
        cases.extend([(1, 164, 4), (2, 44, 2)]);
    }
    println!("softreach statics benchmark (medians; times in ms)");
    println!(
        "{:>5} {:>7} {:>9} {:>7} {:>10} {:>10} {:>10} {:>10} {:>11} {:>8} {:>8} {:>12} {:>13} {:>8}",
        "order",
        "mesh",
        "free_dofs",
        "tets",
        "residual",
        "assembly",
        "symbolic",
        "llt",
        "newton_solve",
        "iters",
        "factors",
        "solve/llt",
        "solve_u100_ms",
        "iters"
    );
    for (order, layers, rings) in cases {
        let sc = Scenario::parse(&scenario(order, layers, rings), None).expect("scenario");
        let (model, _) = sc.build_model().expect("model");
        let n = model.n_free;
        let u = [60.0, 20.0, 0.0];
        let mut scratch = ModelScratch::default();
        let mut r = vec![0.0; n];
        let mut k = vec![0.0; model.pattern.nnz()];
        // A deformed state: the equilibrium itself.
        let mut solver = StaticSolver::new(&model, NewtonSettings::default()).expect("solver");
        let eq = solver.solve(&model, &u, Start::Rest).expect("solve");
        let q = eq.q.clone();
        let reps = if n > 20_000 { 3 } else { 9 };
        let t_res = time(reps, || {
            model
                .assemble_into(&q, &u, 1.0, &mut r, None, &mut scratch)
                .unwrap();
        });
        let t_asm = time(reps, || {
            model
                .assemble_into(&q, &u, 1.0, &mut r, Some(&mut k), &mut scratch)
                .unwrap();
        });
        let t_sym = time(reps, || {
            SparseCholesky::new(&model.pattern).unwrap();
        });
        let mut chol = SparseCholesky::new(&model.pattern).unwrap();
        let t_llt = time(reps, || {
            assert!(chol.factorize(&k));
        });
        let mut iters = 0;
        let mut factors = 0;
        let t_solve = time(reps.min(5), || {
            let e = solver.solve(&model, &u, Start::Rest).expect("solve");
            iters = e.iterations;
            factors = e.factorizations;
        });
        let u100 = [100.0, 0.0, 0.0];
        let mut iters100 = 0;
        let t_100 = time(reps.min(5), || {
            let e = solver.solve(&model, &u100, Start::Rest).expect("solve");
            iters100 = e.iterations;
        });
        println!(
            "{:>5} {:>7} {:>9} {:>7} {:>10.3} {:>10.3} {:>10.3} {:>10.3} {:>11.2} {:>8} {:>8} {:>12.1} {:>13.1} {:>8}",
            format!("P{order}"),
            format!("{layers}x{rings}"),
            n,
            model.mesh.n_tets(),
            t_res * 1e3,
            t_asm * 1e3,
            t_sym * 1e3,
            t_llt * 1e3,
            t_solve * 1e3,
            iters,
            factors,
            t_solve / t_llt,
            t_100 * 1e3,
            iters100
        );
    }
    println!(
        "u = [60, 20, 0] N on the 3-tendon trunk (E = 1.8e7 Pa, nu = 0.45, neo-Hookean), from rest."
    );
}
