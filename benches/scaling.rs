//! Scaling benchmark: both ray solvers on the 3-tendon trunk with linear tetrahedra at about 1k,
//! 2.5k (the former default), 10k and 30k free DOFs and with quadratic ones at 4k, 12k (the
//! default) and 24k, and the reduced solver against the number of rays; plus the full-space
//! Ipopt option comparison (`--tune`).
//!
//! Run: `cargo bench --bench scaling` (every size; `-- --quick` for P1 1k, 2.5k and P2 4k, 12k;
//! `--full-only`
//! for the full-space rows alone, with the structured and the MUMPS KKT solver; `--reduced-only`
//! for the reduced solver's rows and its table against the number of rays), or
//! `cargo bench --bench scaling -- --tune [--variants a,b,..]` for the Ipopt option table.
//!
//! Every configuration runs in its own child process (this binary re-executed with `--child`),
//! so the peak resident memory (VmHWM from /proc/self/status, a process-wide high-water mark)
//! belongs to that configuration alone. Runs go through `run_boundary_with` (the CLI's code
//! path) in one thread, with gap filling off (`gap_samples = 0`), so every row solves a fixed
//! set of rays. A subset is the first N solves of the sweep in its visiting order (stopped
//! through the run's stop flag): for the full-space solver the first 13 rays of the 72 × 12
//! sweep (1 cold start, 12 warm starts 5° apart, as in a real sweep); at 30k (P1) and 24k (P2)
//! DOFs 5 rays, and the reduced solver the first great circle (72 rays).
//! CPU time is user + system of the child during the run (/proc/self/stat, 100 ticks/s).
//! Prints markdown tables.

use softreach::nlp::ipopt::kkt::{self, KktSolver};
use softreach::nlp::ipopt::{MuStrategy, RawOption};
use softreach::nlp::ray::{FullSpaceRaySolver, FullSpaceSettings};
use softreach::scenario::Scenario;
use softreach::workspace::boundary::{BoundaryPoint, PointStart, status_word};
use softreach::workspace::driver::BoundaryDriver;
use softreach::workspace::run::{RunOptions, SolverKind, boundary_settings, run_boundary_with};
use std::collections::BTreeMap;
use std::process::Command;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

mod common;
use common::{arg, cpu_seconds, factorization_seconds, median};

fn parsed<T: std::str::FromStr>(name: &str) -> Option<T> {
    arg(name).map(|v| {
        v.parse()
            .unwrap_or_else(|_| panic!("{name}: cannot parse `{v}`"))
    })
}

fn flag(name: &str) -> bool {
    std::env::args().any(|a| a == name)
}

/// Peak resident set size of this process (VmHWM, kB).
fn vm_hwm_kb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse().ok())
        })
        .unwrap_or(f64::NAN)
}

/// The trunk meshes: (order, layers, rings). Linear tetrahedra at about 1k, 2.5k (the former
/// default), 10k and 30k free DOFs; quadratic ones at 4k, 12k (the default) and 24k.
const SIZES: [(usize, usize, usize); 7] = [
    (1, 17, 2),
    (1, 44, 2),
    (1, 90, 3),
    (1, 164, 4),
    (2, 11, 2),
    (2, 33, 2),
    (2, 66, 2),
];

/// The sizes `--quick` runs.
const QUICK: [(usize, usize, usize); 4] = [(1, 17, 2), (1, 44, 2), (2, 11, 2), (2, 33, 2)];

/// The largest meshes (30k linear, 24k quadratic) solve fewer rays.
fn large(order: usize, layers: usize, rings: usize) -> bool {
    (order, layers, rings) == (1, 164, 4) || (order, layers, rings) == (2, 66, 2)
}

/// The scenario (default `scenarios/trunk-3-tendons.toml`) with the trunk mesh resized and gap
/// filling off.
fn scenario(order: usize, layers: usize, rings: usize, n_z: usize, n_x: usize) -> Scenario {
    let path = arg("--scenario").unwrap_or_else(|| "scenarios/trunk-3-tendons.toml".into());
    let mut sc = Scenario::load(std::path::Path::new(&path)).expect("scenario");
    sc.spec.mesh.order = Some(order);
    sc.spec.mesh.layers = Some(layers);
    sc.spec.mesh.rings = Some(rings);
    sc.spec.rays.n_z = n_z;
    sc.spec.rays.n_x = n_x;
    sc.spec.rays.gap_samples = 0;
    sc
}

/// Full-space settings of a named variant (`--tune`): the default plus the changes joined by
/// `&` (e.g. `pivot_order=4&mumps_scaling=1`).
fn variant(name: &str) -> FullSpaceSettings {
    let mut s = FullSpaceSettings::default();
    for part in name.split('&') {
        apply(&mut s, part);
    }
    s
}

/// One change of a variant.
fn apply(s: &mut FullSpaceSettings, name: &str) {
    let raw = |s: &mut FullSpaceSettings, k: &str, v: RawOption| {
        s.ipopt.raw.push((k.to_string(), v));
    };
    if let Some(p) = name.strip_prefix("kkt=") {
        s.kkt = p.parse().expect("kkt=structured|mumps");
    } else if let Some(p) = name.strip_prefix("pivot_order=") {
        raw(s, "mumps_pivot_order", RawOption::Int(p.parse().unwrap()));
    } else if let Some(p) = name.strip_prefix("mumps_scaling=") {
        raw(s, "mumps_scaling", RawOption::Int(p.parse().unwrap()));
    } else if let Some(p) = name.strip_prefix("pivtol=") {
        raw(s, "mumps_pivtol", RawOption::Num(p.parse().unwrap()));
    } else if let Some(p) = name.strip_prefix("linear_solver=") {
        s.ipopt.linear_solver = p.to_string();
    } else if let Some(p) = name.strip_prefix("mu_init=") {
        s.ipopt.mu_init = Some(p.parse().unwrap());
    } else if let Some(p) = name.strip_prefix("warm_push=") {
        // Bound push and frac, and the multiplier push, all set to p.
        let v: f64 = p.parse().unwrap();
        s.ipopt.warm_start_bound_push = Some(v);
        s.ipopt.warm_start_bound_frac = Some(v);
        s.ipopt.warm_start_mult_bound_push = Some(v);
    } else if let Some(p) = name.strip_prefix("warm_push+mu=") {
        let v: f64 = p.parse().unwrap();
        s.ipopt.warm_start_bound_push = Some(v);
        s.ipopt.warm_start_bound_frac = Some(v);
        s.ipopt.warm_start_mult_bound_push = Some(v);
        s.ipopt.mu_init = Some(1e-6);
    } else if let Some(p) = name.strip_prefix("raw:") {
        // raw:name=value (number if it parses, else a string)
        let (k, v) = p.split_once('=').expect("raw:name=value");
        let v = match (v.parse::<i32>(), v.parse::<f64>()) {
            (Ok(i), _) => RawOption::Int(i),
            (_, Ok(x)) => RawOption::Num(x),
            _ => RawOption::Str(v.to_string()),
        };
        raw(s, k, v);
    } else {
        match name {
            "default" => {}
            "monotone" => s.ipopt.mu_strategy = MuStrategy::Monotone,
            "diag" => {
                s.ipopt.print_level = 5;
                raw(s, "print_timing_statistics", RawOption::Str("yes".into()));
            }
            _ => panic!("unknown variant {name}"),
        }
    }
}

/// One configuration in this process: prints `RESULT k=v ...` and, with `--points`, one
/// `PT index px py pz` line per solve.
fn child() {
    let order: usize = parsed("--order").unwrap_or(2);
    let layers: usize = parsed("--layers").unwrap_or(33);
    let rings: usize = parsed("--rings").unwrap_or(2);
    let n_z: usize = parsed("--n-z").unwrap_or(72);
    let n_x: usize = parsed("--n-x").unwrap_or(12);
    let limit: Option<usize> = parsed("--limit");
    let kind: SolverKind = arg("--solver")
        .map(|s| s.parse().expect("--solver full|reduced"))
        .unwrap_or_default();
    let threads: usize = parsed("--threads").unwrap_or(1);
    let kkt: KktSolver = parsed("--kkt").unwrap_or_default();
    let sc = scenario(order, layers, rings, n_z, n_x);
    let t0 = Instant::now();
    let (model, _) = sc.build_model().expect("model");
    let settings = boundary_settings(&sc, &model).expect("settings");
    let setup = t0.elapsed().as_secs_f64();
    let floor = factorization_seconds(&model, if model.n_free > 20_000 { 5 } else { 11 });
    let stop = AtomicBool::new(false);
    let limit = limit.unwrap_or(usize::MAX);
    let cpu0 = cpu_seconds();
    let w0 = Instant::now();
    let (points, factorizations, iterations): (Vec<BoundaryPoint>, Option<usize>, usize) =
        if let Some(name) = arg("--variant") {
            let fs = variant(&name);
            let mut solver = FullSpaceRaySolver::new(&model, fs).expect("full-space solver");
            let mut driver = BoundaryDriver::new(&mut solver, settings)
                .with_polish(&model, sc.newton_settings())
                .expect("polish");
            driver
                .run(&stop, |d, _| {
                    if d.points.len() >= limit {
                        stop.store(true, Ordering::Relaxed);
                    }
                })
                .expect("run");
            (
                driver.points.clone(),
                None,
                driver.counters.ipopt_iterations,
            )
        } else {
            let run = run_boundary_with(
                &sc,
                &model,
                settings,
                RunOptions {
                    solver: kind,
                    threads,
                    kkt,
                },
                &stop,
                |done, _, _| {
                    if done >= limit {
                        stop.store(true, Ordering::Relaxed);
                    }
                },
            )
            .expect("run");
            // The full-space solver's factorizations: the structured KKT solver's (those
            // handed back to MUMPS included); with MUMPS alone they are not counted.
            let kkt_work = kkt::counters();
            let factorizations = match (kind, kkt) {
                (SolverKind::Full, KktSolver::Structured) => {
                    Some((kkt_work.structured + kkt_work.fallback) as usize)
                }
                _ => run.summary.factorizations,
            };
            (
                run.points,
                factorizations,
                run.summary.counters.ipopt_iterations,
            )
        };
    let wall = w0.elapsed().as_secs_f64();
    let cpu = cpu_seconds() - cpu0;
    let n = points.len();
    let t: Vec<f64> = points.iter().map(|p| p.wall_seconds).collect();
    let warm: Vec<f64> = points
        .iter()
        .filter(|p| p.start == PointStart::Warm)
        .map(|p| p.wall_seconds)
        .collect();
    let warm_it: Vec<f64> = points
        .iter()
        .filter(|p| p.start == PointStart::Warm)
        .map(|p| p.iterations as f64)
        .collect();
    let first = points.first().map_or(f64::NAN, |p| p.wall_seconds);
    let first_it = points.first().map_or(0, |p| p.iterations);
    let failed = points
        .iter()
        .filter(|p| p.label == softreach::workspace::boundary::PointLabel::Failed)
        .count();
    let not_warm = points
        .iter()
        .filter(|p| p.start != PointStart::Warm)
        .count();
    if flag("--points") {
        for p in &points {
            println!(
                "PT {} {:.15e} {:.15e} {:.15e} {} {:.4} {} {}",
                p.index,
                p.p.x,
                p.p.y,
                p.p.z,
                p.iterations,
                p.wall_seconds,
                p.start,
                status_word(p.status)
            );
        }
    }
    println!(
        "RESULT solver={} dofs={} tets={} rays={} solves={} setup={setup:.3} floor_ms={:.3} \
         wall={wall:.3} solve_sum={:.3} cpu={cpu:.3} median={:.6} warm_median={:.6} \
         warm_it_median={:.1} first={first:.3} first_it={first_it} iterations={iterations} \
         fact={} failed={failed} not_warm={not_warm} vmhwm_mb={:.1}",
        if arg("--variant").is_some() {
            "full"
        } else {
            kind.as_str()
        },
        model.n_free,
        model.mesh.n_tets(),
        n_z * n_x,
        n,
        floor * 1e3,
        t.iter().sum::<f64>(),
        median(&t),
        median(&warm),
        median(&warm_it),
        factorizations.map_or("-".to_string(), |f| f.to_string()),
        vm_hwm_kb() / 1024.0,
    );
}

/// A child run's `RESULT` fields and `PT` lines.
struct Outcome {
    r: BTreeMap<String, String>,
    points: Vec<[f64; 3]>,
}

impl Outcome {
    fn f(&self, k: &str) -> f64 {
        self.r
            .get(k)
            .and_then(|v| v.parse().ok())
            .unwrap_or(f64::NAN)
    }
    fn s(&self, k: &str) -> &str {
        self.r.get(k).map_or("?", |s| s.as_str())
    }
}

fn run_child(args: &[String]) -> Option<Outcome> {
    let exe = std::env::current_exe().expect("current exe");
    eprintln!("  child: {}", args.join(" "));
    let mut cmd = Command::new(exe);
    cmd.arg("--child").args(args);
    if let Some(s) = arg("--scenario") {
        cmd.args(["--scenario", &s]);
    }
    let out = cmd
        .stderr(std::process::Stdio::inherit())
        .output()
        .expect("spawn child");
    let text = String::from_utf8_lossy(&out.stdout);
    let mut r = BTreeMap::new();
    let mut points = Vec::new();
    for line in text.lines() {
        if let Some(rest) = line.strip_prefix("RESULT ") {
            for kv in rest.split_whitespace() {
                if let Some((k, v)) = kv.split_once('=') {
                    r.insert(k.to_string(), v.to_string());
                }
            }
        } else if let Some(rest) = line.strip_prefix("PT ") {
            let f: Vec<f64> = rest
                .split_whitespace()
                .skip(1)
                .take(3)
                .map(|x| x.parse().unwrap_or(f64::NAN))
                .collect();
            points.push([f[0], f[1], f[2]]);
        }
    }
    if !out.status.success() || r.is_empty() {
        eprintln!("  child failed ({})", out.status);
        return None;
    }
    Some(Outcome { r, points })
}

fn strings(a: &[&str]) -> Vec<String> {
    a.iter().map(|s| s.to_string()).collect()
}

/// The scaling tables.
fn scaling(quick: bool, full_only: bool, reduced_only: bool) {
    let sizes: &[(usize, usize, usize)] = if quick { &QUICK } else { &SIZES };
    let mut rows: Vec<(String, String, Outcome)> = Vec::new();
    for &(order, layers, rings) in sizes {
        let big = large(order, layers, rings);
        let fl = if big { 5 } else { 13 };
        let rl = big.then_some(72);
        let mesh = [
            "--order".into(),
            order.to_string(),
            "--layers".into(),
            layers.to_string(),
            "--rings".into(),
            rings.to_string(),
        ];
        let mut jobs: Vec<(String, Vec<String>)> = Vec::new();
        if !full_only {
            let mut a = strings(&["--solver", "reduced"]);
            if let Some(l) = rl {
                a.extend(["--limit".into(), l.to_string()]);
            }
            jobs.push((
                match rl {
                    Some(l) => format!("reduced, first {l} rays of 72 × 12"),
                    None => "reduced, 72 × 12".into(),
                },
                a,
            ));
            jobs.push((
                format!("reduced, first {fl} rays of 72 × 12"),
                vec![
                    "--solver".into(),
                    "reduced".into(),
                    "--limit".into(),
                    fl.to_string(),
                ],
            ));
        }
        for k in ["structured", "mumps"] {
            if reduced_only {
                break;
            }
            jobs.push((
                format!("full ({k} KKT), first {fl} rays of 72 × 12"),
                vec![
                    "--solver".into(),
                    "full".into(),
                    "--kkt".into(),
                    k.into(),
                    "--limit".into(),
                    fl.to_string(),
                ],
            ));
        }
        for (label, mut a) in jobs {
            a.extend(mesh.iter().cloned());
            if let Some(o) = run_child(&a) {
                rows.push((format!("P{order} {layers}×{rings}"), label, o));
            }
        }
    }
    println!();
    println!("### Both solvers against mesh size (3-tendon trunk, 1 thread, gap filling off)\n");
    println!(
        "| mesh | free DOFs | tets | run | solves | wall | CPU | wall per ray (mean) | median ray | \
         first (cold) ray | median warm ray | iterations per ray (mean; warm median) | \
         factorizations per ray | failed | cold retries | peak RSS | faer LLT |"
    );
    println!(
        "|---|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    );
    for (mesh, label, o) in &rows {
        let n = o.f("solves").max(1.0);
        let fact = o.f("fact");
        println!(
            "| {mesh} | {} | {} | {label} | {} | {:.2} s | {:.2} s | {:.1} ms | {:.2} ms | {:.0} ms ({} it) | \
             {:.2} ms | {:.2}; {} | {} | {} | {} | {:.0} MB | {:.2} ms |",
            o.s("dofs"),
            o.s("tets"),
            o.s("solves"),
            o.f("wall"),
            o.f("cpu"),
            o.f("solve_sum") / n * 1e3,
            o.f("median") * 1e3,
            o.f("first") * 1e3,
            o.s("first_it"),
            o.f("warm_median") * 1e3,
            o.f("iterations") / n,
            o.s("warm_it_median"),
            if fact.is_finite() {
                format!("{:.2}", fact / n)
            } else {
                "(in MUMPS)".into()
            },
            o.s("failed"),
            (o.f("not_warm") - 1.0).max(0.0),
            o.f("vmhwm_mb"),
            o.f("floor_ms"),
        );
    }
    if full_only {
        return;
    }
    // Reduced solver against the number of rays at the default mesh.
    let mut rows = Vec::new();
    let counts: &[(usize, usize)] = if quick {
        &[(72, 3), (72, 6)]
    } else {
        &[(72, 3), (72, 6), (72, 12), (144, 12)]
    };
    for &(n_z, n_x) in counts {
        let a = vec![
            "--solver".into(),
            "reduced".into(),
            "--n-z".into(),
            n_z.to_string(),
            "--n-x".into(),
            n_x.to_string(),
        ];
        if let Some(o) = run_child(&a) {
            rows.push((format!("{n_z} × {n_x}"), o));
        }
    }
    println!();
    println!(
        "### Reduced solver against the number of rays (default mesh, 1 thread, gap filling off)\n"
    );
    println!(
        "| rays | wall | CPU | wall per ray (mean) | median ray | iterations per ray | \
         factorizations per ray | failed | peak RSS |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    for (label, o) in &rows {
        let n = o.f("solves").max(1.0);
        println!(
            "| {label} | {:.2} s | {:.2} s | {:.1} ms | {:.2} ms | {:.2} | {:.2} | {} | {:.0} MB |",
            o.f("wall"),
            o.f("cpu"),
            o.f("solve_sum") / n * 1e3,
            o.f("median") * 1e3,
            o.f("iterations") / n,
            o.f("fact") / n,
            o.s("failed"),
            o.f("vmhwm_mb"),
        );
    }
}

/// The full-space Ipopt option table: each variant on the same warm-chained rays.
fn tune() {
    let limit: usize = parsed("--limit").unwrap_or(13);
    let list = arg("--variants").unwrap_or_else(|| {
        "default,pivot_order=0,pivot_order=2,pivot_order=3,pivot_order=4,pivot_order=5,\
         pivot_order=6,mumps_scaling=0,mumps_scaling=1,mumps_scaling=8,monotone,\
         warm_push=1e-9,mu_init=1e-6,warm_push+mu=1e-9,linear_solver=ma27"
            .into()
    });
    let order: usize = parsed("--order").unwrap_or(2);
    let layers: usize = parsed("--layers").unwrap_or(33);
    let rings: usize = parsed("--rings").unwrap_or(2);
    let mut base: Option<Vec<[f64; 3]>> = None;
    println!(
        "\n### Full-space Ipopt options (P{order} {layers}×{rings} trunk, first {limit} rays of \
         72 × 12, 1 cold + warm chain)\n"
    );
    println!(
        "| variant | solves | run wall | CPU | median warm ray | mean per ray | first (cold) ray | \
         iterations (total; warm median) | ms per iteration | failed | cold retries | \
         max ‖Δp‖ vs default |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for name in list.split(',').filter(|s| !s.is_empty()) {
        let a = vec![
            "--variant".into(),
            name.to_string(),
            "--limit".into(),
            limit.to_string(),
            "--order".into(),
            order.to_string(),
            "--layers".into(),
            layers.to_string(),
            "--rings".into(),
            rings.to_string(),
            "--points".into(),
        ];
        let Some(o) = run_child(&a) else {
            println!("| {name} | did not run (see stderr) | | | | | | | | | | |");
            continue;
        };
        let dev = match &base {
            Some(b) if b.len() == o.points.len() => {
                let d = b
                    .iter()
                    .zip(&o.points)
                    .map(|(p, q)| {
                        ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2))
                            .sqrt()
                    })
                    .fold(0.0, f64::max);
                format!("{d:.1e} m")
            }
            Some(_) => "different count".into(),
            None => "—".into(),
        };
        if base.is_none() {
            base = Some(o.points.clone());
        }
        let n = o.f("solves").max(1.0);
        println!(
            "| {name} | {} | {:.2} s | {:.2} s | {:.3} s | {:.3} s | {:.2} s ({} it) | {}; {} | \
             {:.0} | {} | {} | {dev} |",
            o.s("solves"),
            o.f("wall"),
            o.f("cpu"),
            o.f("warm_median"),
            o.f("solve_sum") / n,
            o.f("first"),
            o.s("first_it"),
            o.s("iterations"),
            o.s("warm_it_median"),
            o.f("solve_sum") / o.f("iterations") * 1e3,
            o.s("failed"),
            (o.f("not_warm") - 1.0).max(0.0),
        );
    }
}

fn main() {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    if flag("--child") {
        child();
    } else if flag("--tune") {
        tune();
    } else {
        scaling(flag("--quick"), flag("--full-only"), flag("--reduced-only"));
    }
}
