//! The run lifecycle (`workspace::job::BoundaryJob`) the CLI and the Python package share:
//! checkpoints, `resume.json`, resume refusals, progress reports and the stop flag.
//!
//! Inputs: `scenarios/trunk-small.toml` with 12 x 3 rays (reduced solver, 2 threads); a run
//! stopped from its progress callback after 10 solves (the callback sleeping at the second so
//! that the workers have run ahead), resumed from its folder, against an
//! uninterrupted run in memory. Checks: the files and their row counts, the state's fields,
//! the refusals' messages, progress counts; resumed rows within 1e-6 m of the uninterrupted
//! run (the continued chains start from rebuilt states: the solvers' tolerance).

use softreach::scenario::Scenario;
use softreach::workspace::boundary::{PointLabel, compare, read_points};
use softreach::workspace::job::{BoundaryJob, ResumeState, csv_points, set_ray_counts};
use softreach::workspace::run::{RunOptions, SolverKind};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

fn scenario(n_z: usize) -> Scenario {
    let mut sc = Scenario::load(Path::new("scenarios/trunk-small.toml")).unwrap();
    set_ray_counts(&mut sc, Some(n_z), Some(3)).unwrap();
    sc
}

const OPTIONS: RunOptions = RunOptions {
    solver: SolverKind::Reduced,
    threads: 2,
    kkt: softreach::nlp::ipopt::kkt::KktSolver::Structured,
};

#[test]
fn stopped_job_resumes_from_its_folder_to_the_uninterrupted_rows() {
    let dir = std::env::temp_dir().join(format!("softreach-job-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let sc = scenario(12);
    let (model, _) = sc.build_model().unwrap();

    let stop = AtomicBool::new(false);
    let mut seen = Vec::new();
    let first = BoundaryJob::new(&sc, &model, OPTIONS)
        .out_dir(&dir)
        .checkpoint_every(Duration::ZERO)
        .resume_command("my resume command")
        .run(&stop, |p| {
            seen.push((p.done, p.planned, p.failed));
            assert_eq!(p.failed, 0);
            if p.done == 2 {
                // A slow caller: the workers run ahead and solve every ray meanwhile. The
                // stop below must still end the rows at 10.
                std::thread::sleep(Duration::from_secs(3));
            }
            if p.done >= 10 {
                stop.store(true, Ordering::SeqCst);
            }
        })
        .unwrap();
    assert!(first.interrupted() && first.surface.is_none());
    let kept = first.run.points.len();
    assert_eq!(kept, 10);
    assert_eq!(seen.len(), kept);
    assert!(seen.iter().all(|&(_, planned, _)| planned >= 36));
    assert!(seen.windows(2).all(|w| w[1].0 == w[0].0 + 1));
    let state: ResumeState =
        serde_json::from_str(&std::fs::read_to_string(dir.join("resume.json")).unwrap()).unwrap();
    assert_eq!(
        (state.rows, state.complete, state.resume.as_str()),
        (kept, false, "my resume command")
    );
    assert_eq!(state.fingerprint, first.fingerprint);
    assert_eq!(
        read_points(&dir.join("boundary.csv"), 3).unwrap().len(),
        kept
    );

    // Changed settings: refused, the folder untouched.
    let other = scenario(16);
    let err = BoundaryJob::new(&other, &model, OPTIONS)
        .out_dir(&dir)
        .resume(true)
        .run(&AtomicBool::new(false), |_| {})
        .unwrap_err();
    // The ray count is a setting: named as such, the scenario file not.
    let why = err.to_string();
    assert!(
        why.contains("cannot resume") && why.contains("its settings changed"),
        "{why}"
    );
    assert!(!why.contains("scenario file"), "{why}");
    assert_eq!(
        state.inputs.as_ref().map(|i| i.version.clone()),
        Some(softreach::version_key())
    );

    let resumed = BoundaryJob::new(&sc, &model, OPTIONS)
        .out_dir(&dir)
        .resume(true)
        .run(&AtomicBool::new(false), |_| {})
        .unwrap();
    assert!(!resumed.interrupted() && resumed.resumed_rows == kept);
    assert!(resumed.surface_stats().is_some_and(|s| s.closed));
    let whole = BoundaryJob::new(&sc, &model, OPTIONS)
        .run(&AtomicBool::new(false), |_| {})
        .unwrap();
    assert_eq!(resumed.run.points.len(), whole.run.points.len());
    assert_eq!(resumed.fingerprint, whole.fingerprint);
    for (a, b) in resumed.run.points.iter().zip(&whole.run.points) {
        assert_eq!(a.label, b.label);
        assert!((a.p - b.p).norm() < 1e-6, "row {}", a.index);
    }
    let c = compare(
        &csv_points(&resumed.run.points),
        &csv_points(&whole.run.points),
    )
    .unwrap();
    assert!(c.hausdorff < 1e-6);
    assert_eq!(
        resumed.surface_stats().unwrap().vertices,
        whole.surface_stats().unwrap().vertices
    );
    let done: ResumeState =
        serde_json::from_str(&std::fs::read_to_string(dir.join("resume.json")).unwrap()).unwrap();
    assert!(done.complete && done.rows == whole.run.points.len());
    assert!(dir.join("summary.json").exists() && dir.join("boundary.stl").exists());

    let err = BoundaryJob::new(&sc, &model, OPTIONS)
        .out_dir(&dir)
        .resume(true)
        .run(&AtomicBool::new(false), |_| {})
        .unwrap_err();
    assert!(err.to_string().contains("nothing to resume"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn in_memory_job_needs_no_folder_and_refuses_resume_without_one() {
    let sc = scenario(8);
    let (model, _) = sc.build_model().unwrap();
    let run = BoundaryJob::new(&sc, &model, SolverKind::Reduced.into())
        .run(&AtomicBool::new(false), |_| {})
        .unwrap();
    assert!(run.out_dir.is_none() && !run.interrupted());
    assert!(run.run.points.iter().all(|p| p.label != PointLabel::Failed));
    let err = BoundaryJob::new(&sc, &model, SolverKind::Reduced.into())
        .resume(true)
        .run(&AtomicBool::new(false), |_| {})
        .unwrap_err();
    assert!(
        err.to_string().contains("resume needs the output folder"),
        "{err}"
    );
    let zero = RunOptions {
        threads: 0,
        ..RunOptions::default()
    };
    let err = BoundaryJob::new(&sc, &model, zero)
        .run(&AtomicBool::new(false), |_| {})
        .unwrap_err();
    assert!(
        err.to_string().contains("threads must be at least 1"),
        "{err}"
    );
}
