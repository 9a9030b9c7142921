//! Boundary-sweep benchmark: the paper's 3-tendon trunk at the default mesh (quadratic
//! tetrahedra, 12078 free DOFs), 72 × 12 = 864 rays.
//!
//! Run: `cargo bench --bench boundary` (the full sweep), or
//! `cargo bench --bench boundary -- --n-z 24 --n-x 4 [--scenario FILE] [--out DIR]` for a
//! smaller one (`--out` also writes the usual boundary outputs there; `--solver full|reduced`,
//! default reduced; `--threads N` for the reduced solver; `--gap-samples 0` for the sweep alone;
//! `--order 1|2 --layers L --rings R` to change the mesh, e.g. `--order 1 --layers 44 --rings 2`
//! for the former linear default).
//! Prints the wall time, time and Ipopt iterations per ray, and warm vs cold starts, and the
//! optimality certificate with the time of seeding, seed re-solves and the neighbour pass.
//!
//! `--baseline` first runs the same sweep without seeds and without the neighbour pass
//! (`seed_nd = 0`, `neighbour_pass = false`) and prints the ratio of the wall times;
//! `--cloud-nd N` also solves the forward cloud on the N^n_u tension grid and checks every
//! point of both runs against it (the per-ray test of `softreach verify`); `--seed-nd N`
//! overrides the seed grid.

use softreach::scenario::Scenario;
use softreach::statics::Model;
use softreach::workspace::certificate::{Promise, closest_point_check};
use softreach::workspace::run::{
    BoundaryRun, RunOptions, SolverKind, boundary_settings, run_boundary_with,
    write_boundary_outputs,
};
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

mod common;
use common::{arg, cpu_seconds, factorization_seconds};

fn stats(v: &mut [f64]) -> (f64, f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    (v[v.len() / 2], mean, v[v.len() - 1])
}

fn main() {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let path =
        PathBuf::from(arg("--scenario").unwrap_or_else(|| "scenarios/trunk-3-tendons.toml".into()));
    let mut sc = Scenario::load(&path).expect("scenario");
    if let Some(n) = arg("--n-z") {
        sc.spec.rays.n_z = n.parse().expect("--n-z");
    }
    if let Some(n) = arg("--n-x") {
        sc.spec.rays.n_x = n.parse().expect("--n-x");
    }
    if let Some(o) = arg("--order") {
        sc.spec.mesh.order = Some(o.parse().expect("--order 1|2"));
    }
    if let Some(n) = arg("--layers") {
        sc.spec.mesh.layers = Some(n.parse().expect("--layers"));
    }
    if let Some(n) = arg("--rings") {
        sc.spec.mesh.rings = Some(n.parse().expect("--rings"));
    }
    if let Some(n) = arg("--gap-samples") {
        sc.spec.rays.gap_samples = n.parse().expect("--gap-samples");
    }
    if let Some(n) = arg("--seed-nd") {
        sc.spec.rays.seed_nd = Some(n.parse().expect("--seed-nd"));
    }
    let kind: SolverKind = arg("--solver")
        .map(|s| s.parse().expect("--solver full|reduced"))
        .unwrap_or_default();
    let kkt: softreach::nlp::ipopt::kkt::KktSolver = arg("--kkt")
        .map(|s| s.parse().expect("--kkt structured|mumps"))
        .unwrap_or_default();
    let threads: usize = arg("--threads")
        .map(|s| s.parse().expect("--threads N"))
        .unwrap_or(1);
    let t0 = Instant::now();
    let (model, _) = sc.build_model().expect("model");
    let floor = factorization_seconds(&model, 21);
    let settings = boundary_settings(&sc, &model).expect("settings");
    let setup = t0.elapsed().as_secs_f64();
    let n_rays = settings.n_z * settings.n_x;
    let options = RunOptions {
        solver: kind,
        threads,
        kkt,
    };
    println!(
        "{}: {} solver, {} thread(s), {:?} elements, {} free dofs, {} rays ({} x {}), setup {:.2} s",
        path.display(),
        kind.as_str(),
        threads,
        model.mesh.order(),
        model.n_free,
        n_rays,
        settings.n_z,
        settings.n_x,
        setup
    );
    let baseline = std::env::args().any(|a| a == "--baseline").then(|| {
        let mut old = sc.clone();
        old.spec.rays.seed_nd = Some(0);
        old.spec.rays.neighbour_pass = false;
        println!("== baseline: no seeds, no neighbour pass");
        sweep(&old, &model, options, floor)
    });
    if baseline.is_some() {
        println!("== with seeds and the neighbour pass");
    }
    let run = sweep(&sc, &model, options, floor);
    if let Some(dir) = arg("--out") {
        std::fs::create_dir_all(&dir).expect("output folder");
        write_boundary_outputs(std::path::Path::new(&dir), &run, model.n_actuators())
            .expect("write outputs");
    }
    if let Some(b) = &baseline {
        println!(
            "wall ratio        {:.3} ({:.1} s with seeds and the pass / {:.1} s without)",
            run.summary.wall_seconds / b.summary.wall_seconds,
            run.summary.wall_seconds,
            b.summary.wall_seconds
        );
    }
    if let Some(n_d) = arg("--cloud-nd") {
        let n_d: usize = n_d.parse().expect("--cloud-nd N");
        let mut fs = softreach::forward::ForwardSettings::new(
            softreach::forward::TensionSet::Grid { n_d },
            sc.newton_settings(),
        );
        fs.threads = Some(threads);
        let t = Instant::now();
        let cloud = softreach::forward::run_forward(Some(&sc), &model, &fs).expect("forward");
        let pts: Vec<_> = cloud
            .points
            .iter()
            .filter(|p| p.converged)
            .map(|p| p.p)
            .collect();
        println!(
            "cloud             {n_d}^{} grid: {} converged points in {:.1} s",
            model.n_actuators(),
            pts.len(),
            t.elapsed().as_secs_f64()
        );
        for (name, r) in [("baseline", baseline.as_ref()), ("this run", Some(&run))] {
            let Some(r) = r else { continue };
            let promises: Vec<Promise> = r
                .points
                .iter()
                .filter(|p| p.label.as_str() != "failed")
                .map(Promise::of)
                .collect();
            let c = closest_point_check(&promises, &pts, 1e-6);
            println!(
                "cloud check       {name}: {} of {} points beaten by the cloud, worst excess {:.3} mm, rays {:?}",
                c.violations,
                c.checked,
                -c.worst.min(0.0) * 1e3,
                c.violating_rays
            );
        }
    }
}

/// One boundary run with its statistics printed.
fn sweep(sc: &Scenario, model: &Model, options: RunOptions, floor: f64) -> BoundaryRun {
    let t0 = Instant::now();
    let kind = options.solver;
    let settings = boundary_settings(sc, model).expect("settings");
    let mut done = 0;
    let run = run_boundary_with(
        sc,
        model,
        settings,
        options,
        &AtomicBool::new(false),
        |d, planned, _| {
            if d % 50 == 0 {
                eprintln!(
                    "  {d}/{planned} solves, {:.1} s",
                    t0.elapsed().as_secs_f64()
                );
            }
            done = d;
        },
    )
    .expect("run");
    let _ = done;
    let s = &run.summary;
    let by = |start: &str| -> (Vec<f64>, Vec<f64>) {
        let pts: Vec<_> = run
            .points
            .iter()
            .filter(|p| p.start.as_str() == start)
            .collect();
        (
            pts.iter().map(|p| p.wall_seconds).collect(),
            pts.iter().map(|p| p.iterations as f64).collect(),
        )
    };
    println!(
        "wall time         {:.1} s for {} solves ({} rays + {} gap points; {} rays and {} gap points copied)",
        s.wall_seconds,
        s.operations.total,
        s.operations.rays,
        s.operations.gap_solves,
        s.operations.ray_copies,
        s.operations.gap_copies
    );
    println!(
        "labels            {} boundary, {} interior, {} failed",
        s.counters.boundary, s.counters.interior, s.counters.failed
    );
    println!(
        "{:<16} {:>6} {:>12} {:>12} {:>12} {:>10} {:>10}",
        "start", "solves", "median_s", "mean_s", "max_s", "median_it", "mean_it"
    );
    for start in ["warm", "cold", "cold-retry", "seed", "neighbour"] {
        let (mut t, mut it) = by(start);
        if t.is_empty() {
            continue;
        }
        let n = t.len();
        let (tm, ta, tx) = stats(&mut t);
        let (im, ia, _) = stats(&mut it);
        println!("{start:<16} {n:>6} {tm:>12.3} {ta:>12.3} {tx:>12.3} {im:>10.0} {ia:>10.1}");
    }
    let (mut all, _) = (
        run.points
            .iter()
            .map(|p| p.wall_seconds)
            .collect::<Vec<_>>(),
        (),
    );
    let (m, a, _) = stats(&mut all);
    if let Some(w) = &s.reduced_work {
        println!("reduced work      {w:?}");
    }
    if kind == SolverKind::Full {
        println!(
            "kkt factorizations {:?}",
            softreach::nlp::ipopt::kkt::counters()
        );
    }
    println!(
        "process CPU time  {:.1} s (user + system, all threads)",
        cpu_seconds()
    );
    let per_ray = s.solve_seconds / s.operations.total.max(1) as f64;
    println!(
        "floor             one numeric factorization {:.2} ms (median of 21); mean time per solve = {:.1} factorizations",
        floor * 1e3,
        per_ray / floor
    );
    if let Some(f) = s.factorizations {
        let per = f as f64 / s.operations.total.max(1) as f64;
        println!(
            "factorizations    {f} ({per:.2} per solve), {} equilibria",
            s.equilibria.unwrap_or(0)
        );
    }
    println!(
        "per solve         median {m:.3} s, mean {a:.3} s; paper: ~1.2 s per ray, 1034 s for 864 rays"
    );
    let c = &s.counters;
    println!(
        "seeding           {} seeds ({}^{} grid) in {:.2} s; {} seed re-solves ({} won) in {:.2} s",
        s.seeding.seeds,
        s.seeding.n_d,
        model.n_actuators(),
        s.seeding.seconds,
        c.seed_resolves,
        c.seed_wins,
        c.seed_resolve_seconds
    );
    for r in &s.pass_rounds {
        println!(
            "neighbour pass    after the {}, round {}: {} solved again, {} improved, {:.2} s",
            r.after, r.round, r.resolved, r.improved, r.seconds
        );
    }
    println!(
        "neighbour pass    {} re-solves, {} improved, {:.2} s in all",
        c.neighbour_resolves, c.neighbour_wins, c.neighbour_seconds
    );
    println!(
        "certificate       {} of {} points beaten by another point or seed (worst {:.3e} m)",
        s.certificate.violations, s.certificate.checked, s.certificate.worst
    );
    run
}
