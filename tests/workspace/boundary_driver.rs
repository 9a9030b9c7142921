//! The boundary driver (Algorithm 1), `reach`, and the regression comparison.
//!
//! - Gap filling: a cantilever bent by one tendon has a curved arc as its workspace; rays whose
//!   closest points are the arc's two ends jump across its chord, which must trigger gap filling,
//!   and the gap points must land on the arc (checked against a forward equilibrium solve at the
//!   tensions found). Reference: the forward solve. Tolerance 1e-6 m.
//! - Every solution satisfies equilibrium (relative residual ≤ 1e-6) and the tension bounds.
//! - `reach`: a point reached by a known tension is reachable; a far point is not.
//! - Regression: the boundary of `scenarios/trunk-small.toml` on a 12 × 3 sweep equals the
//!   committed `tests/reference/trunk-small-boundary.csv` within 1e-5 m (Hausdorff). Regenerate it
//!   only on purpose:
//!   `SOFTREACH_REGENERATE=1 cargo test --release --test workspace boundary_driver::`.

use nalgebra::Vector3;
use softreach::scenario::Scenario;
use softreach::statics::Model;
use softreach::statics::{NewtonSettings, Start, StaticSolver};
use softreach::workspace::boundary::{PointKind, PointLabel, PointStart, compare, read_csv};
use softreach::workspace::run::{
    BoundaryRun, RunOptions, SolverKind, boundary_settings, reach, run_boundary_with,
    write_boundary_outputs,
};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use crate::common;
use common::ARC;

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("softreach-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn gap_filling_finds_the_arc_between_distant_boundary_points() {
    for kind in [SolverKind::Full, SolverKind::Reduced] {
        gap_filling_with(kind);
    }
}

/// A whole boundary run of `sc` with `kind`, its counters printed.
fn run_with(sc: &Scenario, model: &Model, kind: SolverKind) -> BoundaryRun {
    let settings = boundary_settings(sc, model).unwrap();
    let run = run_boundary_with(
        sc,
        model,
        settings,
        kind,
        &AtomicBool::new(false),
        |_, _, _| {},
    )
    .unwrap();
    println!("{}: {:?}", kind.as_str(), run.summary.counters);
    run
}

fn gap_filling_with(kind: SolverKind) {
    let sc = Scenario::parse(ARC, None).unwrap();
    let (model, _) = sc.build_model().unwrap();
    let run = run_with(&sc, &model, kind);
    let s = &run.summary;
    assert_eq!(s.counters.failed, 0, "{:?}", s.status_counts);
    assert!(
        s.counters.gaps >= 1,
        "the jump across the arc's chord must be detected"
    );
    let gap_points: Vec<_> = run
        .points
        .iter()
        .filter(|p| p.kind == PointKind::Gap)
        .collect();
    assert_eq!(gap_points.len(), s.counters.gaps * 5);
    let mut newton = StaticSolver::new(&model, NewtonSettings::default()).unwrap();
    for p in &run.points {
        assert!(
            p.residual <= 1e-6,
            "row {}: residual {}",
            p.index,
            p.residual
        );
        let t = &model.actuators[0];
        assert!(p.u[0] >= t.lower() - 1e-9 && p.u[0] <= t.upper() + 1e-9);
    }
    let mut on_arc = 0;
    for p in &gap_points {
        // Points on the chord are not reachable: the gap solution is a boundary point at a
        // positive distance, and it is the tip position of the forward model at its tension.
        assert_eq!(p.label, PointLabel::Boundary, "row {}", p.index);
        assert!(
            p.distance > 1e-4,
            "row {}: distance {}",
            p.index,
            p.distance
        );
        let eq = newton.solve(&model, &p.u, Start::Rest).unwrap();
        let tip = model.effector_position(&eq.q);
        assert!(
            (tip - p.p).norm() < 1e-6,
            "row {}: {:?} vs {:?}",
            p.index,
            tip,
            p.p
        );
        if p.u[0] > 0.05 && p.u[0] < 5.95 {
            on_arc += 1;
        }
    }
    assert!(
        on_arc >= 3,
        "gap points should reach the inside of the arc, got {on_arc}"
    );
}

/// With four great circles several circles jump across the same chord of the arc (from the
/// unloaded tip to the fully bent one): those gaps are the same segment, so their points are
/// copies of the first one's, with the same targets and solutions, and are not solved again.
#[test]
#[ignore = "long: arc sweeps with gap filling on four great circles, with both ray solvers"]
fn repeated_gaps_are_copied_not_solved() {
    let mut sc = Scenario::parse(ARC, None).unwrap();
    sc.spec.rays.n_x = 4;
    let (model, _) = sc.build_model().unwrap();
    for kind in [SolverKind::Full, SolverKind::Reduced] {
        let run = run_with(&sc, &model, kind);
        let s = &run.summary;
        assert_eq!(s.counters.failed, 0, "{:?}", s.status_counts);
        assert!(s.counters.gap_copies > 0, "{:?}", s.counters);
        assert_eq!(
            s.counters.gap_solves + s.counters.gap_copies,
            5 * s.counters.gaps
        );
        assert_eq!(s.operations.gap_copies, s.counters.gap_copies);
        assert_eq!(
            s.operations.total,
            s.operations.rays + s.operations.gap_solves
        );
        let gap_rows: Vec<_> = run
            .points
            .iter()
            .filter(|p| p.kind == PointKind::Gap)
            .collect();
        // The neighbour pass after gap filling may solve a copied point again (it then says
        // `neighbour`); the others must still be exact copies.
        let copies: Vec<_> = gap_rows
            .iter()
            .filter(|p| p.start == PointStart::Copy)
            .collect();
        assert!(!copies.is_empty() && copies.len() <= s.counters.gap_copies);
        for c in copies {
            assert_eq!((c.iterations, c.wall_seconds), (0, 0.0));
            let solved = gap_rows
                .iter()
                .find(|p| p.start != PointStart::Copy && p.v == c.v)
                .unwrap_or_else(|| panic!("row {}: no solved gap point has its target", c.index));
            assert_eq!((c.p, &c.u, c.label), (solved.p, &solved.u, solved.label));
            assert_eq!(c.status, solved.status);
        }
        assert!(s.certificate.passes(), "{:?}", s.certificate);
    }
}

#[test]
fn reach_answers_yes_for_a_reached_point_and_no_for_a_far_one() {
    let sc = Scenario::load(Path::new("scenarios/beam-small.toml")).unwrap();
    let (model, _) = sc.build_model().unwrap();
    let mut newton = StaticSolver::new(&model, NewtonSettings::default()).unwrap();
    let u = [1.2, 0.7];
    let eq = newton.solve(&model, &u, Start::Rest).unwrap();
    let target = model.effector_position(&eq.q);
    let yes = reach(&model, target, 1e-5, NewtonSettings::default()).unwrap();
    assert!(yes.reachable, "{yes:?}");
    assert!(yes.distance < 1e-5);
    // The tensions it reports reach the target.
    let eq2 = newton.solve(&model, &yes.u, Start::Rest).unwrap();
    assert!((model.effector_position(&eq2.q) - target).norm() < 2e-5);

    let far = Vector3::new(0.3, 0.3, 0.3);
    let no = reach(&model, far, 1e-5, NewtonSettings::default()).unwrap();
    assert!(!no.reachable);
    assert!(no.distance > 0.3, "{no:?}");
    // The closest point is a real equilibrium at its tensions.
    let eq3 = newton.solve(&model, &no.u, Start::Rest).unwrap();
    let c = Vector3::from(no.closest);
    assert!((model.effector_position(&eq3.q) - c).norm() < 1e-6);
}

#[test]
fn trunk_small_boundary_matches_the_committed_reference() {
    // The reference was computed by the full-space solver; both solvers must reproduce it.
    for kind in [SolverKind::Full, SolverKind::Reduced] {
        reference_with(kind);
    }
}

fn reference_with(kind: SolverKind) {
    let mut sc = Scenario::load(Path::new("scenarios/trunk-small.toml")).unwrap();
    sc.spec.rays.n_z = 12;
    sc.spec.rays.n_x = 3;
    let (model, _) = sc.build_model().unwrap();
    let settings = boundary_settings(&sc, &model).unwrap();
    let run = run_boundary_with(
        &sc,
        &model,
        settings,
        kind,
        &AtomicBool::new(false),
        |_, _, _| {},
    )
    .unwrap();
    assert_eq!(
        run.summary.counters.failed, 0,
        "{:?}",
        run.summary.status_counts
    );
    let dir = temp_dir(&format!("regression-{}", kind.as_str()));
    write_boundary_outputs(&dir, &run, model.n_actuators()).unwrap();
    for f in ["boundary.csv", "summary.json", "boundary.vtp"] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    let reference = Path::new("tests/reference/trunk-small-boundary.csv");
    if kind == SolverKind::Full && std::env::var_os("SOFTREACH_REGENERATE").is_some() {
        std::fs::copy(dir.join("boundary.csv"), reference).unwrap();
    }
    let c = compare(
        &read_csv(reference).unwrap(),
        &read_csv(&dir.join("boundary.csv")).unwrap(),
    )
    .unwrap();
    println!(
        "{}: Hausdorff {:.3e} m to the reference",
        kind.as_str(),
        c.hausdorff
    );
    assert!(c.hausdorff <= 1e-5, "{}: {c:?}", kind.as_str());
    assert_eq!(c.n_a, c.n_b);
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn reduced_sweep_output_does_not_depend_on_the_thread_count() {
    let mut sc = Scenario::load(Path::new("scenarios/trunk-small.toml")).unwrap();
    sc.spec.rays.n_z = 12;
    sc.spec.rays.n_x = 3;
    same_output_for_any_thread_count(&sc);
    // The arc has gaps: gap filling runs in the workers too.
    let arc = Scenario::parse(ARC, None).unwrap();
    same_output_for_any_thread_count(&arc);
}

fn same_output_for_any_thread_count(sc: &Scenario) {
    let sc = sc.clone();
    let (model, _) = sc.build_model().unwrap();
    let runs: Vec<_> = [1, 2, 3]
        .into_iter()
        .map(|threads| {
            let settings = boundary_settings(&sc, &model).unwrap();
            let options = RunOptions {
                solver: SolverKind::Reduced,
                threads,
                ..RunOptions::default()
            };
            let mut order: Vec<usize> = Vec::new();
            let run = run_boundary_with(
                &sc,
                &model,
                settings,
                options,
                &AtomicBool::new(false),
                |_, _, p| {
                    // New rows arrive in row order whatever the threads; rows the neighbour
                    // pass improved come again later.
                    if p.index >= order.len() {
                        assert_eq!(p.index, order.len(), "rows out of order");
                        order.push(p.index);
                    } else {
                        assert_eq!(p.start, PointStart::Neighbour, "row {} sent twice", p.index);
                    }
                },
            )
            .unwrap();
            assert_eq!(order.len(), run.points.len());
            assert_eq!(run.summary.threads, threads);
            run
        })
        .collect();
    println!(
        "{} points, {} gaps",
        runs[0].points.len(),
        runs[0].summary.counters.gaps
    );
    for r in &runs[1..] {
        assert_eq!(r.points.len(), runs[0].points.len());
        for (a, b) in r.points.iter().zip(&runs[0].points) {
            // Everything but the wall time is bitwise the same.
            assert_eq!(
                (
                    a.index,
                    a.kind,
                    a.label,
                    a.p,
                    &a.u,
                    a.distance,
                    &a.status,
                    a.iterations,
                    a.residual,
                    &a.start
                ),
                (
                    b.index,
                    b.kind,
                    b.label,
                    b.p,
                    &b.u,
                    b.distance,
                    &b.status,
                    b.iterations,
                    b.residual,
                    &b.start
                )
            );
        }
    }
}
