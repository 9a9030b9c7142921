//! The sweep's machinery at 9 actuators: `scenarios/trunk-3-sections.toml` (three sections,
//! nine tendons) on a coarse mesh (6 layers, 1 ring: 684 free DOFs) with a 12 × 3 sweep and
//! Sobol seeds (`seed_count = 8`, so 18 seeds with the corners).
//!
//! - Mirror copies: the robot is its own mirror image about y = 0 (t2 ↔ t3, t4 ↔ t6,
//!   t8 ↔ t9), so rays are copied; each copy's tensions are its source's with the tendons
//!   swapped, and its tip the mirrored tip.
//! - Certificate and neighbour pass: no point found (and no seed) is closer to a row's target
//!   than the row's own solution, by 1e-6 m, checked here from the rows themselves; an
//!   independent cloud (64 Owen-scrambled Sobol input vectors of seed 11) beats no row either.
//! - Shards: three shards merged give the rows of `--jobs 1` (the same shard sweep in one
//!   process) exactly, and the rows of the threaded run with mirror copies to 1e-7 m.
//! - Resume: a run stopped after 20 points and resumed from its CSV has the rows of an
//!   uninterrupted run to 1e-7 m; an interrupted forward run over Sobol inputs resumes to the
//!   rows of an uninterrupted one, to the digit.
//! - Seeds of a mirror-symmetric model, one of each mirror pair solved, are the seeds solved
//!   one by one.

use nalgebra::Vector3;
use softreach::forward::{ForwardSettings, TensionSet, run_forward};
use softreach::scenario::{Scenario, SeedKind};
use softreach::workspace::boundary::{BoundaryPoint, PointStart, read_points, write_csv};
use softreach::workspace::certificate::{Promise, closest_point_check};
use softreach::workspace::run::{
    BoundaryRun, RunOptions, SolverKind, boundary_settings, merge_shards, resume_boundary,
    run_boundary_shard, run_boundary_with,
};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

const TOL: f64 = 1e-6;

fn nine_tendons() -> Scenario {
    let mut sc = Scenario::load(Path::new("scenarios/trunk-3-sections.toml")).unwrap();
    sc.spec.mesh.layers = Some(6);
    sc.spec.mesh.rings = Some(1);
    sc.spec.rays.n_z = 12;
    sc.spec.rays.n_x = 3;
    sc.spec.rays.seeds = Some(SeedKind::Sobol);
    sc.spec.rays.seed_count = Some(8);
    sc
}

fn options(threads: usize) -> RunOptions {
    RunOptions {
        solver: SolverKind::Reduced,
        threads,
        ..RunOptions::default()
    }
}

fn assert_rows_close(a: &[BoundaryPoint], b: &[BoundaryPoint], tol: f64, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: row counts");
    for (x, y) in a.iter().zip(b) {
        assert_eq!(
            (x.index, x.kind, x.label),
            (y.index, y.kind, y.label),
            "{what}"
        );
        assert!(
            (x.v - y.v).norm() < 1e-12,
            "{what}: row {} targets",
            x.index
        );
        assert!(
            (x.p - y.p).norm() < tol,
            "{what}: row {}: {:?} vs {:?} ({:.2e} m)",
            x.index,
            x.p,
            y.p,
            (x.p - y.p).norm()
        );
    }
}

#[test]
fn certificate_mirror_shards_and_resume_hold_at_nine_actuators() {
    let sc = nine_tendons();
    let (model, _) = sc.build_model().unwrap();
    assert_eq!(model.n_actuators(), 9);
    let settings = || boundary_settings(&sc, &model).unwrap();
    let no_stop = AtomicBool::new(false);

    // The threaded run with mirror copies.
    let full: BoundaryRun =
        run_boundary_with(&sc, &model, settings(), options(2), &no_stop, |_, _, _| {}).unwrap();
    let s = &full.summary;
    assert!(!s.interrupted);
    assert_eq!(s.counters.failed, 0, "{:?}", s.status_counts);
    assert_eq!((s.seeding.planned, s.seeding.seeds), (18, 18));
    assert!(s.operations.ray_copies > 0, "{:?}", s.operations);
    assert!(s.certificate.passes(), "{:?}", s.certificate);

    // Mirror copies: tensions of the mirror-image tendons swapped, the tip mirrored in y.
    let swap = [0usize, 2, 1, 5, 4, 3, 6, 8, 7];
    let copies: Vec<&BoundaryPoint> = full
        .points
        .iter()
        .filter(|p| p.start == PointStart::Mirror)
        .collect();
    assert_eq!(copies.len(), s.operations.ray_copies);
    for c in &copies {
        let (src, gap) = full
            .points
            .iter()
            .filter(|p| p.start != PointStart::Mirror)
            .map(|p| {
                let m = Vector3::new(p.v.x, -p.v.y, p.v.z);
                (p, (m - c.v).norm())
            })
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        assert!(gap < 1e-12, "row {}: no source ray", c.index);
        let mirrored = Vector3::new(src.p.x, -src.p.y, src.p.z);
        assert!((mirrored - c.p).norm() < 1e-12, "row {}", c.index);
        for (k, &j) in swap.iter().enumerate() {
            assert!(
                (c.u[k] - src.u[j]).abs() < 1e-9,
                "row {}: u{}",
                c.index,
                k + 1
            );
        }
    }

    // The promise, checked from the rows: no row's target is closer to another point found.
    let promises: Vec<Promise> = full.points.iter().map(Promise::of).collect();
    let found: Vec<Vector3<f64>> = full
        .points
        .iter()
        .filter(|p| p.status.is_some_and(|s| s.is_acceptable()))
        .map(|p| p.p)
        .collect();
    let own = closest_point_check(&promises, &found, TOL);
    assert!(own.passes(), "{own:?}");
    // An independent cloud beats no row.
    let cloud = run_forward(
        Some(&sc),
        &model,
        &ForwardSettings::new(
            TensionSet::Sobol {
                count: 64,
                seed: 11,
            },
            sc.newton_settings(),
        ),
    )
    .unwrap();
    let cloud: Vec<Vector3<f64>> = cloud
        .points
        .iter()
        .filter(|p| p.converged)
        .map(|p| p.p)
        .collect();
    assert_eq!(cloud.len(), 64);
    let check = closest_point_check(&promises, &cloud, TOL);
    assert!(check.passes(), "{check:?}");

    // Shards: three merged against `--jobs 1` (one shard of one), and against the run above.
    let merge = |shards: &[Vec<BoundaryPoint>]| {
        merge_shards(
            &sc,
            &model,
            settings(),
            options(1),
            shards,
            &no_stop,
            |_, _, _| {},
        )
        .unwrap()
    };
    let shard = |i: usize, n: usize| {
        run_boundary_shard(
            &sc,
            &model,
            settings(),
            options(1),
            (i, n),
            &no_stop,
            |_, _, _| {},
        )
        .unwrap()
        .points
    };
    let one = merge(&[shard(0, 1)]);
    let three = merge(&[shard(2, 3), shard(0, 3), shard(1, 3)]);
    assert!(
        three.summary.certificate.passes(),
        "{:?}",
        three.summary.certificate
    );
    assert_eq!(one.points.len(), three.points.len());
    for (a, b) in one.points.iter().zip(&three.points) {
        assert_eq!(
            (a.index, a.p, &a.u),
            (b.index, b.p, &b.u),
            "shards: row {}",
            a.index
        );
    }
    assert_rows_close(&three.points, &full.points, 1e-7, "shards vs mirrored run");

    // Resume: stopped after 20 points, resumed from the CSV.
    let stop = AtomicBool::new(false);
    let first = resume_boundary(
        &sc,
        &model,
        settings(),
        options(2),
        &[],
        &stop,
        |done, _, _| {
            if done >= 20 {
                stop.store(true, Ordering::Relaxed);
            }
        },
    )
    .unwrap();
    assert!(first.summary.interrupted);
    assert!(first.points.len() >= 20 && first.points.len() < full.points.len());
    let dir = std::env::temp_dir().join(format!("softreach-nine-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("boundary.csv");
    write_csv(&csv, &first.points, 9).unwrap();
    let back = read_points(&csv, 9).unwrap();
    let resumed = resume_boundary(
        &sc,
        &model,
        settings(),
        options(2),
        &back,
        &no_stop,
        |_, _, _| {},
    )
    .unwrap();
    assert!(!resumed.summary.interrupted);
    assert!(resumed.summary.certificate.passes());
    assert_rows_close(
        &resumed.points,
        &full.points,
        1e-7,
        "resumed vs uninterrupted",
    );
    std::fs::remove_dir_all(dir).ok();
}

/// Seeds solved one of each mirror pair are the seeds solved one by one: the same inputs in
/// the same order, tips within 1e-7 m (each solved to the relative residual 1e-9 along its own
/// continuation path), the same counts; `mirrored` counts the copies. On the
/// 3-tendon trunk's 3^3 grid (t2 ↔ t3: 9 inputs are their own image, 18 pair up) and on the
/// 9-tendon trunk's Sobol seeds (of the 10 corners, three pairs: t2 ↔ t3, t4 ↔ t6, t8 ↔ t9).
#[test]
fn mirrored_seeds_are_the_seeds_solved_one_by_one() {
    use softreach::fem::symmetry::symmetries;
    use softreach::workspace::seeds::{SeedPlan, compute_seed_plan, compute_seed_plan_mirrored};
    let small = Scenario::load(Path::new("scenarios/trunk-small.toml")).unwrap();
    let cases = [
        (small, SeedPlan::Grid { n_d: 3 }, 9),
        (nine_tendons(), SeedPlan::Sobol { count: 8 }, 3),
    ];
    for (sc, plan, pairs) in cases {
        let (model, _) = sc.build_model().unwrap();
        let sym = symmetries(&model);
        assert_eq!(sym.len(), 1, "mirror-symmetric about y = 0");
        let stop = AtomicBool::new(false);
        let plain = compute_seed_plan(&model, plan, sc.newton_settings(), 2, &stop, false).unwrap();
        let mirrored =
            compute_seed_plan_mirrored(&model, plan, sc.newton_settings(), 2, &stop, false, &sym)
                .unwrap();
        assert_eq!(plain.mirrored, 0);
        assert_eq!(mirrored.mirrored, pairs, "{plan:?}");
        assert_eq!(
            (mirrored.planned, mirrored.failed, mirrored.points.len()),
            (plain.planned, plain.failed, plain.points.len())
        );
        for (a, b) in mirrored.points.iter().zip(&plain.points) {
            assert_eq!(a.point.u, b.point.u, "{plan:?}: same inputs, same order");
            assert!(
                (a.p - b.p).norm() < 1e-7,
                "{plan:?}: {:?} vs {:?}",
                a.p,
                b.p
            );
        }
    }
}

/// A forward run over Sobol inputs of the 9 tendons, interrupted and resumed, gives the rows of
/// an uninterrupted run: every point finished before the stop is kept to the digit, the rest
/// of the stopped block starts again from rest (tips within 1e-7 m), and the blocks the stop
/// did not reach (16 points each, one thread) are solved exactly as before.
#[test]
fn an_interrupted_sobol_forward_run_resumes_to_the_same_rows() {
    use softreach::forward::resume_forward;
    let sc = nine_tendons();
    let (model, _) = sc.build_model().unwrap();
    let mut s = ForwardSettings::new(
        TensionSet::Sobol { count: 96, seed: 3 },
        sc.newton_settings(),
    );
    s.block_len = 16;
    s.threads = Some(1);
    let full = run_forward(Some(&sc), &model, &s).unwrap();
    assert!(!full.summary.interrupted);
    assert_eq!(full.points.len(), 96);
    let stop = AtomicBool::new(false);
    let first = resume_forward(Some(&sc), &model, &s, &[], &stop, &|done, _| {
        if done >= 40 {
            stop.store(true, Ordering::Relaxed);
        }
    })
    .unwrap();
    assert!(first.summary.interrupted);
    let n = first.points.len();
    assert!((40..96).contains(&n), "{n} points kept");
    let resumed = resume_forward(
        Some(&sc),
        &model,
        &s,
        &first.points,
        &AtomicBool::new(false),
        &|_, _| {},
    )
    .unwrap();
    assert!(!resumed.summary.interrupted);
    assert_eq!(resumed.summary.kept, n);
    assert_eq!(resumed.points.len(), 96);
    crate::forward::same_rows(&first.points, &resumed.points, &full.points);
}
