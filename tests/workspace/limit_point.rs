//! Input ranges past a pressure maximum: the ray solvers, the boundary driver and the forward
//! method never report a point without a stable equilibrium.
//!
//! Model: one octant of a neo-Hookean shell A = 8 mm ≤ r ≤ B = 10 mm (E = 100 kPa, ν = 0.45)
//! on symmetry supports, its inner wall a cavity (`tests/common/shells.rs`, mesh 2 × 1: 90
//! free DOFs, small because every trial past the maximum costs a failed safeguarded solve),
//! the effector its outer pole (0, 0, B). By symmetry the pole moves along z only, upwards
//! with the pressure, up to the pressure maximum p* (found independently under volume
//! control, `shells::pressure_maximum`: 9321.8 Pa, the pole at z* = 13.03 mm); past it there
//! is no equilibrium under pressure control. The pressure range is [0, 1.5 p*] (and
//! [0, 3 p*], where the middle of the range has no equilibrium). So the workspace is the
//! segment of the z axis from B up to z*, which no equilibrium reaches: a target's closest
//! reachable point is its foot on the axis when that lies below z* (a reference known without
//! any solver), and for a target above z* there is none.
//! Checks:
//! - reduced solver: a target whose foot lies 0.5 mm below z* is reached (within 1e-6 m of
//!   the foot) after line-search trials past p* failed and were backtracked; a target above z*
//!   ends as `NoEquilibrium`, its last state an equilibrium below p*; with [0, 3 p*] the cold
//!   start (the middle of the range, 1.5 p*) has no equilibrium and the ray still converges,
//!   and the rays' default centre (the pole at the middle inputs) is the pole at the highest
//!   pressure reached, above its height at 0.99 p*;
//! - full-space solver: a target with its foot halfway up is reached; for the target above z*
//!   Ipopt ends at an unstable equilibrium, which is not reported as solved (without the
//!   stability test of `FullSpaceRaySolver` this test fails, and in the sweep below the
//!   full-space solver reported the upward ray converged at u = 1.5 p*, a boundary point);
//! - the boundary driver, both solvers, 2 × 4 rays with seeds, gap filling and the neighbour
//!   pass: the ray above z* is a failed row, every other row is an equilibrium at u ≤ p* that
//!   a static solve from rest at its u reproduces (stable), and the certificate holds;
//! - forward: grid points above p* are unconverged, those below converged.

use crate::common::shells::{octant_shell, pressure_maximum, shell_model};
use nalgebra::Vector3;
use softreach::fem::material::{Material, MaterialModel};
use softreach::forward::{ForwardSettings, TensionSet, run_forward};
use softreach::nlp::ray::{FullSpaceRaySolver, FullSpaceSettings};
use softreach::nlp::reduced::{ReducedRaySolver, ReducedSettings};
use softreach::nlp::solver::{Outcome, RayResult, RaySolver};
use softreach::scenario::RaysSpec;
use softreach::statics::{Model, NewtonSettings, Start, StaticSolver};
use softreach::workspace::boundary::{BoundaryPoint, PointLabel};
use softreach::workspace::certificate::ClosestPointCheck;
use softreach::workspace::driver::{BoundaryDriver, Executor, resolve_settings};
use softreach::workspace::seeds::compute_seeds;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

const A: f64 = 0.008;
const B: f64 = 0.010;
/// The octant mesh n × m.
const MESH: (usize, usize) = (2, 1);

fn material() -> Material {
    Material::try_new(MaterialModel::NeoHookean, 1e5, 0.45, 0.0).unwrap()
}

/// The octant shell with the pressure range [0, `over` p*], p* and the pole's height there.
fn shell(over: f64) -> (Model, f64, f64) {
    let probe = shell_model(
        octant_shell(A, B, MESH.0, MESH.1),
        A,
        B,
        material(),
        (0.0, 1e5),
    );
    let top = pressure_maximum(&probe, 0, 0.1);
    let z_top = probe.effector_position(&top.q).z;
    let model = shell_model(
        octant_shell(A, B, MESH.0, MESH.1),
        A,
        B,
        material(),
        (0.0, over * top.p),
    );
    (model, top.p, z_top)
}

/// Whether the tangent at `(q, u)` is positive definite (a stable equilibrium).
fn stable(model: &Model, q: &[f64], u: &[f64]) -> bool {
    let mut kv = vec![0.0; model.pattern.nnz()];
    let mut r = vec![0.0; model.n_free];
    let mut s = Default::default();
    model
        .assemble_into(q, u, 1.0, &mut r, Some(&mut kv), &mut s)
        .unwrap();
    model.cholesky().unwrap().factorize(&kv)
}

/// A reported solution: an equilibrium at u ≤ p*, stable, that a solve from rest reproduces.
fn assert_reachable<S>(model: &Model, r: &RayResult<S>, p_max: f64, what: &str) {
    assert!(r.status.is_acceptable(), "{what}: {:?}", r.status);
    assert!(r.residual <= 1e-6, "{what}: residual {}", r.residual);
    assert!(
        r.u[0] <= p_max * (1.0 + 1e-6),
        "{what}: u {} past {p_max}",
        r.u[0]
    );
    assert!(stable(model, &r.q, &r.u), "{what}: unstable");
    let mut s = StaticSolver::new(model, NewtonSettings::default()).unwrap();
    let eq = s.solve(model, &r.u, Start::Rest).unwrap();
    let p = model.effector_position(&eq.q);
    assert!((p - r.p_e).norm() < 1e-8, "{what}: {p:?} vs {:?}", r.p_e);
}

#[test]
fn the_reduced_solver_backtracks_from_trials_past_the_maximum() {
    let (model, p_max, z_top) = shell(1.5);
    eprintln!(
        "{} free dofs: p* = {p_max:.3} Pa, z* = {z_top:.6} m",
        model.n_free
    );
    // The foot 0.5 mm below z*: the optimal pressure is near p*.
    let side = Vector3::new(0.04, 0.0, z_top - 5e-4);
    let mut red = ReducedRaySolver::new(&model, ReducedSettings::default()).unwrap();
    let r = red.solve_ray(side, None).unwrap();
    let c = red.counters();
    eprintln!("side: {:?} u {:.3} p {:?}, {c:?}", r.status, r.u[0], r.p_e);
    assert_reachable(&model, &r, p_max, "side");
    assert!(
        (r.p_e - Vector3::new(0.0, 0.0, side.z)).norm() < 1e-6,
        "{:?}",
        r.p_e
    );
    assert!(
        c.failures > 0,
        "no trial past the maximum: the test tests nothing"
    );

    // Above z*: the optimum would be the limit point itself.
    let above = Vector3::new(0.0, 0.0, 0.05);
    let r = red.solve_ray(above, None).unwrap();
    eprintln!("above: {:?} u {:.6} p {:?}", r.status, r.u[0], r.p_e);
    assert_eq!(r.status, Outcome::NoEquilibrium);
    assert!(r.u[0] <= p_max * (1.0 + 1e-6) && r.p_e.z <= z_top + 1e-9);

    // The middle of [0, 3 p*] has no equilibrium: the cold start steps back to rest.
    let (wide, _, _) = shell(3.0);
    let mut red = ReducedRaySolver::new(&wide, ReducedSettings::default()).unwrap();
    let low = Vector3::new(0.04, 0.0, 0.5 * (B + z_top));
    let r = red.solve_ray(low, None).unwrap();
    eprintln!("wide range: {:?} u {:.3} p {:?}", r.status, r.u[0], r.p_e);
    assert_reachable(&wide, &r, p_max, "wide range");
    assert!((r.p_e - Vector3::new(0.0, 0.0, low.z)).norm() < 1e-6);
    // There the rays' default centre is the pole at the highest pressure reached on the way
    // to the middle: just below z*.
    let centre = resolve_settings(&wide, &RaysSpec::default(), NewtonSettings::default())
        .unwrap()
        .center;
    eprintln!("wide range: default centre {centre:?}");
    assert!(centre.x.abs() < 1e-12 && centre.y.abs() < 1e-12);
    // Above the pole's height at 0.99 p* (near the fold the height rises as the square root
    // of p* − p: measured, 0.99 p* leaves the pole 18 % of its stroke below z*, the centre
    // 3 %).
    let mut s = StaticSolver::new(&wide, NewtonSettings::default()).unwrap();
    let eq = s.solve(&wide, &[0.99 * p_max], Start::Rest).unwrap();
    let z_99 = wide.effector_position(&eq.q).z;
    eprintln!("pole at 0.99 p*: {z_99:.6} m, at p*: {z_top:.6} m");
    assert!(centre.z <= z_top + 1e-9 && centre.z > z_99);
}

#[test]
fn the_full_space_solver_reports_no_unstable_equilibrium() {
    let (model, p_max, z_top) = shell(1.5);
    let mut full = FullSpaceRaySolver::new(&model, FullSpaceSettings::default()).unwrap();
    let side = Vector3::new(0.04, 0.0, 0.5 * (B + z_top));
    let r = full.solve_ray(side, None).unwrap();
    eprintln!("full, side: {:?} u {:.3} p {:?}", r.status, r.u[0], r.p_e);
    assert_reachable(&model, &r, p_max, "full, side");
    assert!((r.p_e - Vector3::new(0.0, 0.0, side.z)).norm() < 1e-6);
    let r = full.solve_ray(Vector3::new(0.0, 0.0, 0.05), None).unwrap();
    eprintln!(
        "full, above: {:?} after {} iterations, u {:.3} p {:?}, stable {}",
        r.status,
        r.iterations,
        r.u[0],
        r.p_e,
        stable(&model, &r.q, &r.u)
    );
    if r.status.is_acceptable() {
        assert_reachable(&model, &r, p_max, "full, above");
    }
}

#[test]
fn a_sweep_reports_no_point_past_the_maximum() {
    let (model, p_max, z_top) = shell(1.5);
    let spec = RaysSpec {
        n_z: 4,
        n_x: 2,
        radius: Some(0.05),
        ..RaysSpec::default()
    };
    let settings = resolve_settings(&model, &spec, NewtonSettings::default()).unwrap();
    let stop = AtomicBool::new(false);
    let seeds = compute_seeds(
        &model,
        settings.seed_nd,
        NewtonSettings::default(),
        1,
        &stop,
        false,
    )
    .unwrap();
    // The seed grid's top vertex, 1.5 p*, has no equilibrium.
    assert_eq!((seeds.points.len(), seeds.failed), (1, 1));
    let seeds = Arc::new(seeds);
    let mut reduced = ReducedRaySolver::new(&model, ReducedSettings::default()).unwrap();
    let mut full = FullSpaceRaySolver::new(&model, FullSpaceSettings::default()).unwrap();
    let check = |name: &str, points: &[BoundaryPoint], cert: ClosestPointCheck| {
        let mut s = StaticSolver::new(&model, NewtonSettings::default()).unwrap();
        let mut failed = 0;
        for p in points {
            eprintln!(
                "{name} row {} {:?} v ({:.4}, {:.4}, {:.4}): {:?} {:?} u {:?} p.z {:.6}",
                p.index, p.label, p.v.x, p.v.y, p.v.z, p.status, p.start, p.u, p.p.z
            );
            // A target whose foot on the axis lies above z* would have the limit point as its
            // closest point.
            if p.label == PointLabel::Failed {
                failed += 1;
                assert!(p.v.z > z_top, "{name} row {}: failed below z*", p.index);
                continue;
            }
            assert!(
                p.v.z <= z_top,
                "{name} row {}: {:?} above z*",
                p.index,
                p.label
            );
            assert!(p.u[0] <= p_max * (1.0 + 1e-6) && p.residual <= 1e-6);
            let eq = s.solve(&model, &p.u, Start::Rest).unwrap();
            let q = model.effector_position(&eq.q);
            assert!(
                (q - p.p).norm() < 1e-8,
                "{name} row {}: {q:?} vs {:?}",
                p.index,
                p.p
            );
            assert!(stable(&model, &eq.q, &p.u));
        }
        eprintln!("{name}: {failed} failed rows; certificate {cert:?}");
        assert!(failed >= 1, "{name}: no ray ran into the maximum");
        assert!(cert.passes(), "{name}: {cert:?}");
    };
    let mut driver = BoundaryDriver::new(&mut reduced, settings.clone())
        .with_polish(&model, NewtonSettings::default())
        .unwrap()
        .with_seeds(seeds.clone());
    driver.execute(&Executor::Serial, &stop, |_, _| {}).unwrap();
    check("reduced", &driver.points, driver.certificate());
    let mut driver = BoundaryDriver::new(&mut full, settings)
        .with_polish(&model, NewtonSettings::default())
        .unwrap()
        .with_seeds(seeds);
    driver.execute(&Executor::Serial, &stop, |_, _| {}).unwrap();
    check("full", &driver.points, driver.certificate());
}

#[test]
fn the_forward_method_marks_pressures_past_the_maximum_unconverged() {
    let (model, p_max, _) = shell(1.5);
    let settings = ForwardSettings::new(TensionSet::Grid { n_d: 6 }, NewtonSettings::default());
    let run = run_forward(None, &model, &settings).unwrap();
    for p in &run.points {
        eprintln!("u {:.1} Pa: converged {}", p.u[0], p.converged);
        assert_eq!(
            p.converged,
            p.u[0] < p_max,
            "u = {} Pa, p* = {p_max} Pa",
            p.u[0]
        );
    }
    let above = run.points.iter().filter(|p| p.u[0] >= p_max).count();
    assert!(above >= 1);
    assert_eq!(run.summary.failures, above);
}
