//! Stopping on request inside the solves, not only between them (`softreach::stop`).
//!
//! - A watched flag that is set ends a Newton solve, either ray solver and a forward run with
//!   `Error::Interrupted` (or an interrupted run), where they would otherwise have converged.
//! - A ray solve cut short records nothing: the boundary driver keeps exactly the rows
//!   finished before it, and resuming from them gives the rows of an uninterrupted run.
//! - A threaded sweep stopped by a timer at half its length keeps only finished rows, and its
//!   resumed run equals the uninterrupted one.

use nalgebra::Vector3;
use softreach::Error;
use softreach::nlp::ray::FullSpaceRaySolver;
use softreach::nlp::reduced::{ReducedRaySolver, ReducedSettings};
use softreach::nlp::solver::{EquilibriumPoint, RayResult, RaySolver};
use softreach::scenario::Scenario;
use softreach::statics::{Start, StaticSolver};
use softreach::workspace::boundary::{BoundaryPoint, PointLabel};
use softreach::workspace::driver::{BoundaryDriver, Phase};
use softreach::workspace::run::{
    BoundaryRun, RunOptions, SolverKind, boundary_settings, resume_boundary,
};
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use crate::common::ARC;

fn small() -> Scenario {
    Scenario::load(Path::new("scenarios/trunk-small.toml")).unwrap()
}

#[test]
fn a_set_flag_ends_a_newton_solve_before_its_first_factorization() {
    let sc = small();
    let (model, _) = sc.build_model().unwrap();
    let mut solver = StaticSolver::new(&model, sc.newton_settings()).unwrap();
    let u = [40.0, 0.0, 10.0];
    let stop = AtomicBool::new(true);
    let r = softreach::stop::watching(&stop, || solver.solve(&model, &u, Start::Rest));
    assert!(matches!(r, Err(Error::Interrupted)), "{r:?}");
    assert_eq!(solver.factorizations(), 0);
    // Not watched: the same solver converges.
    let eq = solver.solve(&model, &u, Start::Rest).unwrap();
    assert!(eq.converged);
    // A flag that is watched but not set changes nothing.
    let idle = AtomicBool::new(false);
    let again = softreach::stop::watching(&idle, || solver.solve(&model, &u, Start::Rest)).unwrap();
    assert_eq!(again.q, eq.q);
}

#[test]
fn a_set_flag_ends_both_ray_solvers() {
    let sc = Scenario::parse(ARC, None).unwrap();
    let (model, _) = sc.build_model().unwrap();
    let v = Vector3::new(0.05, 0.005, -0.5);
    let stop = AtomicBool::new(true);
    let mut reduced = ReducedRaySolver::new(&model, ReducedSettings::default()).unwrap();
    let r = softreach::stop::watching(&stop, || reduced.solve_ray(v, None));
    assert!(matches!(r, Err(Error::Interrupted)), "reduced: {r:?}");
    assert!(reduced.solve_ray(v, None).unwrap().status.is_acceptable());
    let mut full = FullSpaceRaySolver::new(&model, Default::default()).unwrap();
    let r = softreach::stop::watching(&stop, || full.solve_ray(v, None));
    assert!(matches!(r, Err(Error::Interrupted)), "full space: {r:?}");
    assert!(full.solve_ray(v, None).unwrap().status.is_acceptable());
}

/// A solver that sets the stop flag itself during its `at`-th solve (counting from 1), before
/// handing the solve to the reduced solver: the solve in flight is cut short.
struct StopsDuring<'m, 'f> {
    inner: ReducedRaySolver<'m>,
    stop: &'f AtomicBool,
    at: usize,
    solves: AtomicUsize,
}

impl RaySolver for StopsDuring<'_, '_> {
    type State = <ReducedRaySolver<'static> as RaySolver>::State;
    fn solve_ray(
        &mut self,
        v: Vector3<f64>,
        warm: Option<&Self::State>,
    ) -> softreach::Result<RayResult<Self::State>> {
        if self.solves.fetch_add(1, Ordering::Relaxed) + 1 == self.at {
            self.stop.store(true, Ordering::Relaxed);
        }
        self.inner.solve_ray(v, warm)
    }
    fn state_at(&mut self, u: &[f64]) -> softreach::Result<Option<Self::State>> {
        self.inner.state_at(u)
    }
    fn state_from_equilibrium(&mut self, point: &EquilibriumPoint) -> Option<Self::State> {
        self.inner.state_from_equilibrium(point)
    }
    fn begin_chain(&mut self) {
        self.inner.begin_chain()
    }
}

/// The rows of a serial reduced sweep of `sc`, from `previous`, stopped during solve `at`.
fn driven(sc: &Scenario, previous: &[BoundaryPoint], at: usize) -> (Vec<BoundaryPoint>, Phase) {
    let (model, _) = sc.build_model().unwrap();
    let settings = boundary_settings(sc, &model).unwrap();
    let stop = AtomicBool::new(false);
    let mut solver = StopsDuring {
        inner: ReducedRaySolver::new(&model, ReducedSettings::default()).unwrap(),
        stop: &stop,
        at,
        solves: AtomicUsize::new(0),
    };
    let mut driver = BoundaryDriver::new(&mut solver, settings)
        .with_polish(&model, sc.newton_settings())
        .unwrap();
    driver.restore_all(previous).unwrap();
    driver.run(&stop, |_, _| {}).unwrap();
    (driver.points.clone(), driver.phase)
}

#[test]
fn a_ray_solve_cut_short_records_nothing_and_resuming_completes_the_run() {
    let sc = Scenario::parse(ARC, None).unwrap();
    let (full, phase) = driven(&sc, &[], usize::MAX);
    assert_eq!(phase, Phase::Done);
    // Stopped inside the 7th solve (a sweep ray: no mirror copies, no seeds here): six rows.
    let (first, phase) = driven(&sc, &[], 7);
    assert_eq!(phase, Phase::Interrupted);
    assert_eq!(first.len(), 6, "only the rows finished before the stop");
    for (a, b) in first.iter().zip(&full) {
        assert_eq!((a.index, a.label), (b.index, b.label));
        assert!((a.p - b.p).norm() < 1e-9, "row {}", a.index);
    }
    let (resumed, phase) = driven(&sc, &first, usize::MAX);
    assert_eq!(phase, Phase::Done);
    assert_same_rows(&resumed, &full, 1e-7);
}

fn assert_same_rows(a: &[BoundaryPoint], b: &[BoundaryPoint], tol: f64) {
    assert_eq!(a.len(), b.len(), "same number of rows");
    for (x, y) in a.iter().zip(b) {
        assert_eq!((x.index, x.kind, x.label), (y.index, y.kind, y.label));
        assert!(
            (x.p - y.p).norm() < tol,
            "row {}: {:?} vs {:?}",
            x.index,
            x.p,
            y.p
        );
    }
}

/// `sc`'s boundary with `options` from `previous`, its stop flag set after `after` (never
/// with None) by another thread, as a Ctrl-C would.
fn timed(
    sc: &Scenario,
    options: RunOptions,
    previous: &[BoundaryPoint],
    after: Option<Duration>,
) -> BoundaryRun {
    let (model, _) = sc.build_model().unwrap();
    let settings = boundary_settings(sc, &model).unwrap();
    let stop = AtomicBool::new(false);
    let done = AtomicBool::new(false);
    std::thread::scope(|s| {
        if let Some(after) = after {
            let (stop, done) = (&stop, &done);
            s.spawn(move || {
                let t0 = Instant::now();
                while t0.elapsed() < after && !done.load(Ordering::Relaxed) {
                    std::thread::sleep(Duration::from_millis(2));
                }
                stop.store(true, Ordering::Relaxed);
            });
        }
        let run = resume_boundary(sc, &model, settings, options, previous, &stop, |_, _, _| {});
        done.store(true, Ordering::Relaxed);
        run.unwrap()
    })
}

#[test]
fn a_threaded_sweep_stopped_mid_solve_keeps_finished_rows_and_resumes() {
    let mut sc = small();
    sc.spec.rays.n_z = 12;
    sc.spec.rays.n_x = 3;
    let options = RunOptions {
        solver: SolverKind::Reduced,
        threads: 2,
        ..RunOptions::default()
    };
    let t0 = Instant::now();
    let full = timed(&sc, options, &[], None);
    let whole = t0.elapsed();
    // Stopped at a third, two thirds and nine tenths of the run's length: in the seeding, the
    // sweep or the passes, wherever this machine is by then; the resumed run must not care.
    for part in [1.0 / 3.0, 2.0 / 3.0, 0.9] {
        let after = whole.mul_f64(part);
        let first = timed(&sc, options, &[], Some(after));
        if !first.summary.interrupted {
            continue; // finished first (a machine much faster than the first run's)
        }
        assert!(first.points.len() < full.points.len());
        println!(
            "stopped after {after:?}: {} of {} rows kept",
            first.points.len(),
            full.points.len()
        );
        for (a, b) in first.points.iter().zip(&full.points) {
            // A kept row is a finished one: never a solve that the stop cut short (which
            // would show as a failure where the uninterrupted run has none).
            assert_eq!(a.index, b.index);
            assert!(
                a.label != PointLabel::Failed || b.label == PointLabel::Failed,
                "row {} failed only in the stopped run",
                a.index
            );
        }
        let resumed = timed(&sc, options, &first.points, None);
        assert!(!resumed.summary.interrupted);
        assert_same_rows(&resumed.points, &full.points, 1e-7);
    }
}
