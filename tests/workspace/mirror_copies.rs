//! Mirror copies: on a model that is its own mirror image about y = 0 (the generated trunk,
//! tendons 2 and 3 swapped), a ray whose target mirrors an earlier ray's gets that solution
//! mirrored instead of a solve. The copies must be the boundary the solves would have found.
//!
//! Source: the run with `[rays] mirror = false`, which solves every ray (and the symmetry
//! itself: a copy is the exact mirror image of its source). Inputs: `scenarios/trunk-small.toml`
//! with 24 x 6 rays, reduced solver, 2 threads; the full-space solver on 8 x 3 rays. Checks:
//! the number of copies (half of circle 0 but its two self-mirrored rays, the two circles
//! tilted past π/2, and on circles 1 to 3 the rays at θ_z = 0 and π, whose targets are those
//! of circle 0's: 11 + 2 x 24 + 3 x 2 = 65), every copy the mirror image of its source ray's row
//! bit for bit, the rows of both runs within 1e-6 m (the certificate's tolerance: the two
//! runs' solvers stop at points that agree to their tolerance) with the same labels, and the
//! optimality certificate of both. A centre off the plane y = 0 gets no copies.

use softreach::scenario::Scenario;
use softreach::workspace::boundary::{BoundaryPoint, PointKind, PointStart};
use softreach::workspace::job::set_ray_counts;
use softreach::workspace::run::{
    BoundaryRun, RunOptions, SolverKind, boundary_settings, run_boundary_with,
};
use std::path::Path;
use std::sync::atomic::AtomicBool;

fn run(n_z: usize, n_x: usize, solver: SolverKind, edit: impl Fn(&mut Scenario)) -> BoundaryRun {
    let mut sc = Scenario::load(Path::new("scenarios/trunk-small.toml")).unwrap();
    set_ray_counts(&mut sc, Some(n_z), Some(n_x)).unwrap();
    edit(&mut sc);
    let (model, _) = sc.build_model().unwrap();
    let settings = boundary_settings(&sc, &model).unwrap();
    let options = RunOptions {
        solver,
        threads: if solver == SolverKind::Reduced { 2 } else { 1 },
        kkt: softreach::nlp::ipopt::kkt::KktSolver::Structured,
    };
    run_boundary_with(
        &sc,
        &model,
        settings,
        options,
        &AtomicBool::new(false),
        |_, _, _| {},
    )
    .unwrap()
}

/// The row whose target is the mirror image (y → −y) of `p`'s, among the rays.
fn source_of<'a>(rows: &'a [BoundaryPoint], p: &BoundaryPoint) -> &'a BoundaryPoint {
    let image = nalgebra::Vector3::new(p.v.x, -p.v.y, p.v.z);
    rows.iter()
        .filter(|q| q.kind == PointKind::Ray && q.start != PointStart::Mirror)
        .min_by(|a, b| {
            (a.v - image)
                .norm()
                .partial_cmp(&(b.v - image).norm())
                .unwrap()
        })
        .unwrap()
}

fn same_rows(a: &BoundaryRun, b: &BoundaryRun) {
    assert_eq!(a.points.len(), b.points.len());
    for (p, q) in a.points.iter().zip(&b.points) {
        assert_eq!((p.kind, p.label), (q.kind, q.label), "row {}", p.index);
        assert!((p.v - q.v).norm() < 1e-6, "row {}: targets differ", p.index);
        assert!(
            (p.p - q.p).norm() < 1e-6,
            "row {} ({}): {:?} with copies, {:?} without",
            p.index,
            p.start,
            p.p,
            q.p
        );
    }
    for r in [a, b] {
        let c = &r.summary.certificate;
        assert_eq!(
            c.violations, 0,
            "worst {:e} at row {:?}",
            c.worst, c.worst_row
        );
    }
}

#[test]
fn mirrored_rays_are_copied_and_match_the_solved_ones() {
    let on = run(24, 6, SolverKind::Reduced, |_| {});
    let off = run(24, 6, SolverKind::Reduced, |sc| sc.spec.rays.mirror = false);
    let ops = &on.summary.operations;
    assert_eq!(ops.ray_copies, 65);
    assert_eq!(ops.rays, 144 - 65);
    assert_eq!(off.summary.operations.ray_copies, 0);
    assert!(off.points.iter().all(|p| p.start != PointStart::Mirror));
    let copies: Vec<&BoundaryPoint> = on
        .points
        .iter()
        .filter(|p| p.kind == PointKind::Ray && p.start == PointStart::Mirror)
        .collect();
    assert_eq!(copies.len(), 65);
    for p in &copies {
        let s = source_of(&on.points, p);
        assert!(s.index < p.index);
        assert_eq!(
            (p.p.x, p.p.y, p.p.z),
            (s.p.x, -s.p.y, s.p.z),
            "row {}",
            p.index
        );
        assert_eq!(p.u, vec![s.u[0], s.u[2], s.u[1]], "row {}", p.index);
        assert_eq!(p.iterations, 0);
        assert!((p.distance - s.distance).abs() < 1e-9);
    }
    same_rows(&on, &off);
}

#[test]
#[ignore = "long: trunk sweeps with the full-space solver, with and without mirror copies"]
fn full_space_solver_copies_too() {
    let on = run(8, 3, SolverKind::Full, |_| {});
    let off = run(8, 3, SolverKind::Full, |sc| sc.spec.rays.mirror = false);
    // Circle 0: rays 5..7 mirror 3..1; circle 1: θ_z = 0 and π (circle 0's targets);
    // circle 2 (tilt 2π/3) mirrors circle 1.
    assert_eq!(on.summary.operations.ray_copies, 3 + 2 + 8);
    same_rows(&on, &off);
}

#[test]
fn a_centre_off_the_mirror_plane_gets_no_copies() {
    let r = run(12, 3, SolverKind::Reduced, |sc| {
        sc.spec.rays.center = Some([-4.5e-4, 2e-3, 0.188]);
    });
    assert_eq!(r.summary.operations.ray_copies, 0);
    assert!(r.points.iter().all(|p| p.start != PointStart::Mirror));
}
