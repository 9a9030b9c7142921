//! Static-model benchmark, linear (P1) and quadratic (P2) tetrahedra side by side: assembly,
//! one sparse factorization (the floor), a Newton solve from rest at u = (60, 20, 0) N and one
//! at u = (100, 0, 0) N, on the 3-tendon trunk at several meshes. The solves from rest are
//! timed twice: on the mesh alone, and the default way, starting from the solution on the
//! coarser generated meshes (`[solver] coarse_start`, for meshes of 1500 free DOFs or more).
//!
//! Run: `cargo bench --bench statics` (add `-- --large` for the 30k-DOF meshes, `-- --bounds` for
//! the second part alone). Prints medians,
//! then what bounds a solve on the default mesh: the factor's fill under two orderings and the
//! smallest eigenvalue of the tangent at full tension.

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
    if std::env::args().any(|a| a == "--bounds") {
        // Only the second part.
        let sc = Scenario::parse(&scenario(2, 33, 2), None).expect("scenario");
        let (mut model, _) = sc.build_model().expect("model");
        model.coarse = None;
        bounds(&model);
        return;
    }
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
        "{:>5} {:>7} {:>9} {:>7} {:>9} {:>9} {:>9} {:>8} | {:>10} {:>6} {:>7} | {:>10} {:>6} | {:>10} {:>6} {:>7} {:>7}",
        "order",
        "mesh",
        "free_dofs",
        "tets",
        "residual",
        "assembly",
        "symbolic",
        "llt",
        "u60_20",
        "iters",
        "factors",
        "u100_rest",
        "iters",
        "u100",
        "iters",
        "coarse",
        "factors"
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
        // From rest on this mesh alone.
        let mut plain = model.clone();
        plain.coarse = None;
        let mut plain_solver =
            StaticSolver::new(&plain, NewtonSettings::default()).expect("solver");
        let mut iters_rest = 0;
        let t_rest = time(reps.min(5), || {
            let e = plain_solver
                .solve(&plain, &u100, Start::Rest)
                .expect("solve");
            iters_rest = e.iterations;
        });
        // The default: from the coarser meshes' solution when the model has them.
        let (mut iters100, mut coarse100, mut factors100) = (0, 0, 0);
        let t_100 = time(reps.min(5), || {
            let e = solver.solve(&model, &u100, Start::Rest).expect("solve");
            iters100 = e.iterations;
            coarse100 = e.coarse_iterations;
            factors100 = e.factorizations;
        });
        let levels = {
            let mut v = Vec::new();
            let mut c = model.coarse.clone();
            while let Some(l) = c {
                v.push(l.model.n_free.to_string());
                c = l.model.coarse.clone();
            }
            if v.is_empty() {
                "-".to_string()
            } else {
                v.join(",")
            }
        };
        println!(
            "{:>5} {:>7} {:>9} {:>7} {:>9.3} {:>9.3} {:>9.3} {:>8.3} | {:>10.1} {:>6} {:>7} | {:>10.1} {:>6} | {:>10.1} {:>6} {:>7} {:>7}   coarse levels (free dofs): {levels}",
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
            t_rest * 1e3,
            iters_rest,
            t_100 * 1e3,
            iters100,
            coarse100,
            factors100
        );
    }
    println!(
        "u = [60, 20, 0] N and [100, 0, 0] N on the 3-tendon trunk (E = 1.8e7 Pa, nu = 0.45, neo-Hookean), from rest; \
         times in ms; u60_20 and u100 the default way (from the coarser meshes' solution when the mesh has coarse levels: \
         iters are this mesh's Newton iterations, coarse the coarser meshes' ones, factors this mesh's factorizations), \
         u100_rest on the mesh alone."
    );
    let sc = Scenario::parse(&scenario(2, 33, 2), None).expect("scenario");
    let (mut model, _) = sc.build_model().expect("model");
    model.coarse = None;
    bounds(&model);
}

/// What bounds a static solve on the default mesh: Newton's iteration count from rest, the
/// factor's fill (AMD against a geometric nested dissection), and the conditioning of the
/// tangent (its smallest eigenvalue, by inverse iteration, and where its mode lives).
fn bounds(model: &softreach::statics::Model) {
    use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
    use faer::linalg::cholesky::llt::factor::LltRegularization;
    use faer::perm::PermRef;
    use faer::sparse::linalg::cholesky::{
        CholeskySymbolicParams, SymmetricOrdering, factorize_symbolic_cholesky,
    };
    use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
    use faer::{Par, Side};
    let n = model.n_free;
    let p = &model.pattern;
    println!();
    println!("what bounds it, P2 33x2 ({n} free dofs):");
    // The equilibria from rest at rest (gravity only), 30 N and 100 N, each solved once; the
    // tangent at each is assembled from them.
    let mut solver = StaticSolver::new(model, NewtonSettings::default()).expect("solver");
    let mut scratch = ModelScratch::default();
    let mut r = vec![0.0; n];
    let mut tangents = Vec::new();
    for u in [[0.0, 0.0, 0.0], [30.0, 0.0, 0.0], [100.0, 0.0, 0.0]] {
        let e = solver.solve(model, &u, Start::Rest).expect("solve");
        if u[0] > 0.0 {
            println!(
                "  from rest to u = {u:?} N: {} Newton iterations, {} factorizations",
                e.iterations, e.factorizations
            );
        }
        let mut k = vec![0.0; p.nnz()];
        model
            .assemble_into(&e.q, &u, 1.0, &mut r, Some(&mut k), &mut scratch)
            .unwrap();
        tangents.push((u, k));
    }
    let k = &tangents[2].1;
    // Fill: AMD (what the solvers use) against geometric nested dissection.
    let sym = SymbolicSparseColMatRef::new_checked(n, n, &p.col_ptr, None, &p.row_idx);
    let a = SparseColMatRef::new(sym, k);
    let mut xyz = vec![[0.0; 3]; n];
    for (slot, &d) in model.dof_map.iter().enumerate() {
        if d != u32::MAX {
            let x = model.mesh.nodes[slot / 3];
            xyz[d as usize] = [x.x, x.y, x.z];
        }
    }
    let mut adj = vec![Vec::new(); n];
    for j in 0..n {
        for &i in &p.row_idx[p.col_ptr[j]..p.col_ptr[j + 1]] {
            if i != j {
                adj[i].push(j);
                adj[j].push(i);
            }
        }
    }
    let mut fwd = Vec::with_capacity(n);
    let mut mark = vec![0u32; n];
    let mut stamp = 0u32;
    nested_dissection(
        (0..n).collect(),
        &adj,
        &xyz,
        &mut mark,
        &mut stamp,
        &mut fwd,
    );
    let mut inv = vec![0usize; n];
    for (new, &old) in fwd.iter().enumerate() {
        inv[old] = new;
    }
    for (name, ordering) in [
        ("AMD", SymmetricOrdering::Amd),
        (
            "geometric nested dissection",
            SymmetricOrdering::Custom(PermRef::new_checked(&fwd, &inv, n)),
        ),
    ] {
        let symbolic = factorize_symbolic_cholesky(
            sym,
            Side::Lower,
            ordering,
            CholeskySymbolicParams::default(),
        )
        .expect("symbolic");
        let mut mem = MemBuffer::new(StackReq::any_of(&[
            symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default())
        ]));
        let mut l = vec![0.0; symbolic.len_val()];
        let t = time(5, || {
            symbolic
                .factorize_numeric_llt(
                    &mut l,
                    a,
                    Side::Lower,
                    LltRegularization::default(),
                    Par::Seq,
                    MemStack::new(&mut mem),
                    Default::default(),
                )
                .expect("the tangent at a stable equilibrium factorizes");
        });
        println!(
            "  {name:<28} factor nnz {:>9} ({:.1}x the lower triangle of K), numeric LLT {:.1} ms",
            symbolic.len_val(),
            symbolic.len_val() as f64 / p.nnz() as f64,
            t * 1e3
        );
    }
    // Conditioning: inverse iteration for the smallest eigenvalue of K at the equilibria at
    // rest (gravity only), 30 N and 100 N (the mode is kept for the last). About the same at
    // all three: the trunk's first bending mode, soft because the trunk is slender, not an
    // instability.
    let mut chol = SparseCholesky::new(p).unwrap();
    let mut x: Vec<f64> = Vec::new();
    let mut lambdas = Vec::new();
    for (u, kk) in &tangents {
        assert!(chol.factorize(kk));
        x = (0..n).map(|i| ((i * 7919) % 101) as f64 - 50.0).collect();
        let mut lambda = 0.0;
        for _ in 0..60 {
            let nx = x.iter().map(|v| v * v).sum::<f64>().sqrt();
            x.iter_mut().for_each(|v| *v /= nx);
            let mut y = x.clone();
            chol.solve_in_place(&mut y).unwrap();
            lambda = 1.0 / x.iter().zip(&y).map(|(a, b)| a * b).sum::<f64>();
            x = y;
        }
        lambdas.push((*u, lambda));
    }
    let nx = x.iter().map(|v| v * v).sum::<f64>().sqrt();
    x.iter_mut().for_each(|v| *v /= nx);
    let mut diag: Vec<f64> = p.diag.iter().map(|&d| k[d]).collect();
    diag.sort_by(|a, b| a.total_cmp(b));
    let median = diag[diag.len() / 2];
    // The mode's mean displacement over the tip's nodes, and its share in the top fifth.
    let length = 0.195;
    let (mut tip, mut top, mut total) = ([0.0; 3], 0.0, 0.0);
    for (node, x0) in model.mesh.nodes.iter().enumerate() {
        let mut d = [0.0; 3];
        for (c, dc) in d.iter_mut().enumerate() {
            let f = model.dof_map[3 * node + c];
            if f != u32::MAX {
                *dc = x[f as usize];
            }
        }
        let e: f64 = d.iter().map(|v| v * v).sum();
        total += e;
        if x0.z > 0.8 * length {
            top += e;
        }
        if x0.z > length - 1e-9 {
            for c in 0..3 {
                tip[c] += d[c];
            }
        }
    }
    for (u, lambda) in &lambdas {
        println!(
            "  smallest eigenvalue of K at the equilibrium at u = {u:?} N: {lambda:.3e} N/m, {:.1e} of the median diagonal ({median:.3e})",
            lambda / median
        );
    }
    // The direction of the tip nodes' mean displacement in the mode.
    let length_tip = tip.iter().map(|v| v * v).sum::<f64>().sqrt();
    println!(
        "  the mode at 100 N: {:.0} % of it in the top fifth of the trunk, tip direction ({:.2}, {:.2}, {:.2}): out of the bending plane",
        100.0 * top / total,
        tip[0] / length_tip,
        tip[1] / length_tip,
        tip[2] / length_tip,
    );
}

/// Recursive coordinate bisection on the dof graph: split at the median of the longest extent,
/// take the smaller one-sided boundary as the separator, order (left, right, separator).
fn nested_dissection(
    set: Vec<usize>,
    adj: &[Vec<usize>],
    xyz: &[[f64; 3]],
    mark: &mut [u32],
    stamp: &mut u32,
    out: &mut Vec<usize>,
) {
    if set.len() <= 64 {
        out.extend(set);
        return;
    }
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for &i in &set {
        for d in 0..3 {
            lo[d] = lo[d].min(xyz[i][d]);
            hi[d] = hi[d].max(xyz[i][d]);
        }
    }
    let axis = (0..3)
        .max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])))
        .unwrap();
    let mut values: Vec<f64> = set.iter().map(|&i| xyz[i][axis]).collect();
    values.sort_by(|a, b| a.total_cmp(b));
    let cut = values[values.len() / 2];
    *stamp += 2;
    let (left, right) = (*stamp - 1, *stamp);
    for &i in &set {
        mark[i] = if xyz[i][axis] < cut { left } else { right };
    }
    let boundary = |side: u32, other: u32, mark: &[u32]| -> Vec<usize> {
        set.iter()
            .copied()
            .filter(|&i| mark[i] == side && adj[i].iter().any(|&j| mark[j] == other))
            .collect()
    };
    let sep_r = boundary(right, left, mark);
    let sep_l = boundary(left, right, mark);
    let sep = if sep_r.len() <= sep_l.len() {
        sep_r
    } else {
        sep_l
    };
    *stamp += 1;
    for &i in &sep {
        mark[i] = *stamp;
    }
    let a: Vec<usize> = set.iter().copied().filter(|&i| mark[i] == left).collect();
    let b: Vec<usize> = set.iter().copied().filter(|&i| mark[i] == right).collect();
    if a.is_empty() || b.is_empty() {
        out.extend(set);
        return;
    }
    nested_dissection(a, adj, xyz, mark, stamp, out);
    nested_dissection(b, adj, xyz, mark, stamp, out);
    out.extend(sep);
}
