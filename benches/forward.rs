//! Forward-method benchmark: the paper's 100 × 100 tension grid on the 2-tendon trunk at the
//! default mesh (2508 free DOFs), next to the paper's 1463 s.
//!
//! Run: `cargo bench --bench forward` (the full grid on all cores), or
//! `cargo bench --bench forward -- [--scenario FILE] [--nd N] [--limit POINTS] [--threads T]
//! [--order 0|1|2] [--block B] [--refreshes R] [--out DIR]` (`--out` also writes the
//! forward outputs there). Prints wall time, per-point cost and the work counters.

use softreach::forward::{ForwardSettings, TensionSet, run_forward, write_forward_outputs};
use softreach::scenario::Scenario;
use std::path::PathBuf;
use std::time::Instant;

fn arg(name: &str) -> Option<String> {
    let a: Vec<String> = std::env::args().collect();
    a.iter()
        .position(|x| x == name)
        .and_then(|i| a.get(i + 1).cloned())
}

fn parsed<T: std::str::FromStr>(name: &str) -> Option<T> {
    arg(name).map(|v| {
        v.parse()
            .unwrap_or_else(|_| panic!("{name}: cannot parse `{v}`"))
    })
}

fn main() {
    let path =
        PathBuf::from(arg("--scenario").unwrap_or_else(|| "scenarios/trunk-2-tendons.toml".into()));
    let sc = Scenario::load(&path).expect("scenario");
    let t0 = Instant::now();
    let (model, _) = sc.build_model().expect("model");
    let setup = t0.elapsed().as_secs_f64();
    if std::env::args().any(|a| a == "--components") {
        components(&model);
        return;
    }
    let n_d = parsed("--nd").unwrap_or(100);
    let mut settings = ForwardSettings::new(TensionSet::Grid { n_d }, sc.newton_settings());
    settings.limit = parsed("--limit");
    settings.threads = parsed("--threads");
    if let Some(o) = parsed("--order") {
        settings.predictor_order = o;
    }
    if let Some(b) = parsed("--block") {
        settings.block_len = b;
    }
    if let Some(r) = parsed("--refreshes") {
        settings.chord.max_refreshes = r;
    }
    println!(
        "{}: {} free dofs, {} tendons, n_d = {n_d}, setup {setup:.2} s",
        path.display(),
        model.n_free,
        model.n_actuators()
    );
    let run = run_forward(Some(&sc), &model, &settings).expect("forward run");
    let s = &run.summary;
    let c = &s.counters;
    println!(
        "points {} of {} ({} failed) on {} threads, {} blocks",
        s.points, s.planned_points, s.failures, s.threads, s.blocks
    );
    println!(
        "wall {:.2} s, {:.2} ms per point (paper: 1463 s for 100 x 100, 146 ms per point)",
        s.wall_seconds,
        1e3 * s.seconds_per_point
    );
    println!(
        "per point: {:.2} linear solves, {:.3} factorizations, {:.2} residual and {:.3} tangent assemblies",
        s.mean_iterations,
        c.factorizations as f64 / s.points as f64,
        c.residual_assemblies as f64 / s.points as f64,
        c.tangent_assemblies as f64 / s.points as f64
    );
    println!(
        "solved by {:?}; Newton fallbacks {}, solves from rest {}",
        s.solved_by, c.newton_fallbacks, c.rest_solves
    );
    if let Some(dir) = arg("--out") {
        write_forward_outputs(&PathBuf::from(&dir), &run).expect("outputs");
        println!("wrote {dir}/{{forward.csv, forward.vtp, summary.json}}");
    }
}

/// Median times of the pieces a chord iteration and a tangent refresh are made of.
fn components(model: &softreach::statics::Model) {
    use softreach::statics::linear::SparseCholesky;
    let n = model.n_free;
    let u: Vec<f64> = model.actuators.iter().map(|t| 0.5 * t.upper()).collect();
    let mut s = softreach::statics::StaticSolver::new(model, Default::default()).expect("solver");
    let q = s
        .solve(model, &u, softreach::statics::Start::Rest)
        .expect("equilibrium")
        .q;
    let mut r = vec![0.0; n];
    let mut k = vec![0.0; model.pattern.nnz()];
    let mut scratch = Default::default();
    let mut chol = SparseCholesky::new(&model.pattern).expect("symbolic");
    let time = |f: &mut dyn FnMut()| {
        let mut t: Vec<f64> = (0..30)
            .map(|_| {
                let t0 = Instant::now();
                f();
                t0.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        t.sort_by(f64::total_cmp);
        t[t.len() / 2]
    };
    let res = time(&mut || {
        model
            .assemble_into(&q, &u, 1.0, &mut r, None, &mut scratch)
            .expect("residual");
    });
    let tan = time(&mut || {
        model
            .assemble_into(&q, &u, 1.0, &mut r, Some(&mut k), &mut scratch)
            .expect("tangent");
    });
    let fac = time(&mut || assert!(chol.factorize(&k)));
    let mut b = r.clone();
    let sol = time(&mut || chol.solve_in_place(&mut b).expect("solve"));
    println!(
        "{n} free dofs, medians of 30 (ms): residual {res:.3}, residual + tangent {tan:.3}, Cholesky {fac:.3}, solve {sol:.3}; refresh / chord iteration = {:.1}",
        (tan + fac) / (res + sol)
    );
}
