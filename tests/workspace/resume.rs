//! Interrupting a boundary run and resuming it gives the rows of an uninterrupted run.

use softreach::scenario::Scenario;
use softreach::workspace::boundary::{BoundaryPoint, PointStart, read_points, write_csv};
use softreach::workspace::run::{
    BoundaryRun, RunOptions, SolverKind, boundary_settings, resume_boundary, run_boundary_with,
};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::common;
use common::ARC;

/// Resume `sc` from `previous` (nothing: a fresh run), as the CLI's `--resume` does.
fn resume(
    sc: &Scenario,
    options: RunOptions,
    previous: &[BoundaryPoint],
    stop: &AtomicBool,
    progress: impl FnMut(usize, usize, &BoundaryPoint),
) -> softreach::Result<BoundaryRun> {
    let (model, _) = sc.build_model().unwrap();
    let settings = boundary_settings(sc, &model).unwrap();
    resume_boundary(sc, &model, settings, options, previous, stop, progress)
}

/// Resume `sc` from `previous`, interrupted once `stop_after` points are done.
fn run(
    sc: &Scenario,
    options: RunOptions,
    previous: &[BoundaryPoint],
    stop_after: usize,
) -> BoundaryRun {
    let stop = AtomicBool::new(false);
    resume(sc, options, previous, &stop, |done, _, _| {
        if done >= stop_after {
            stop.store(true, Ordering::Relaxed);
        }
    })
    .unwrap()
}

/// The error of resuming `sc` from `previous`, which must be refused.
fn refused(sc: &Scenario, options: RunOptions, previous: &[BoundaryPoint]) -> softreach::Error {
    resume(sc, options, previous, &AtomicBool::new(false), |_, _, _| {})
        .expect_err("the resume must be refused")
}

fn check(sc: &Scenario, options: RunOptions, stop_after: usize, tol: f64) {
    let (model, _) = sc.build_model().unwrap();
    let full = {
        let settings = boundary_settings(sc, &model).unwrap();
        run_boundary_with(
            sc,
            &model,
            settings,
            options,
            &AtomicBool::new(false),
            |_, _, _| {},
        )
        .unwrap()
    };
    let first = run(sc, options, &[], stop_after);
    assert!(first.summary.interrupted, "the first part must stop early");
    assert!(first.points.len() >= stop_after && first.points.len() < full.points.len());
    // Through the file, as the CLI does.
    let dir = std::env::temp_dir().join(format!(
        "softreach-resume-{}-{}-{}",
        std::process::id(),
        options.solver.as_str(),
        stop_after
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("boundary.csv");
    write_csv(&csv, &first.points, model.n_actuators()).unwrap();
    let back = read_points(&csv, model.n_actuators()).unwrap();
    assert_eq!(back.len(), first.points.len());
    let resumed = run(sc, options, &back, usize::MAX);
    assert!(!resumed.summary.interrupted);
    assert_eq!(resumed.points.len(), full.points.len(), "same rows");
    for (a, b) in resumed.points.iter().zip(&full.points) {
        assert_eq!((a.index, a.kind, a.label), (b.index, b.kind, b.label));
        assert!((a.v - b.v).norm() < 1e-9, "row {}: targets differ", a.index);
        assert!(
            (a.p - b.p).norm() < tol,
            "row {}: {:?} vs {:?} ({:.2e} m)",
            a.index,
            a.p,
            b.p,
            (a.p - b.p).norm()
        );
    }
    // The restored prefix is kept as it was, unless the neighbour pass improved a row.
    for (a, b) in resumed.points.iter().zip(&first.points) {
        if a.start != PointStart::Neighbour || b.start == PointStart::Neighbour {
            assert_eq!(a.p, b.p);
            assert_eq!(a.u, b.u);
        }
    }
    assert!(
        resumed.summary.certificate.passes(),
        "{:?}",
        resumed.summary.certificate
    );
    std::fs::remove_dir_all(dir).ok();
}

#[test]
#[ignore = "long: interrupted and resumed reduced sweeps beside uninterrupted ones"]
fn resumed_reduced_runs_match_uninterrupted_ones() {
    let mut sc = Scenario::load(Path::new("scenarios/trunk-small.toml")).unwrap();
    sc.spec.rays.n_z = 12;
    sc.spec.rays.n_x = 3;
    for threads in [1, 2] {
        let options = RunOptions {
            solver: SolverKind::Reduced,
            threads,
            ..RunOptions::default()
        };
        // Mid-circle, and at a circle boundary.
        check(&sc, options, 17, 1e-7);
        check(&sc, options, 12, 1e-7);
    }
    // Interrupted during gap filling.
    let arc = Scenario::parse(ARC, None).unwrap();
    let options = RunOptions {
        solver: SolverKind::Reduced,
        threads: 2,
        ..RunOptions::default()
    };
    check(&arc, options, 36, 1e-7);
    // Four circles: gaps that repeat another are copied once the gaps before them are filled.
    let mut arc4 = arc.clone();
    arc4.spec.rays.n_x = 4;
    check(&arc4, options, 66, 1e-7);
    check(&arc4, options, 71, 1e-7);
    // Without seeds the neighbour pass has work after the sweep: interrupted before it, and
    // interrupted in the gap filling that follows it.
    sc.spec.rays.seed_nd = Some(0);
    check(&sc, options, 20, 1e-7);
    let mut arc = arc;
    arc.spec.rays.seed_nd = Some(0);
    check(&arc, options, 34, 1e-7);
}

#[test]
#[ignore = "long: an interrupted and resumed full-space sweep beside an uninterrupted one"]
fn resumed_full_space_run_matches_an_uninterrupted_one() {
    let arc = Scenario::parse(ARC, None).unwrap();
    check(&arc, SolverKind::Full.into(), 20, 1e-6);
}

#[test]
fn resuming_rows_of_another_sweep_is_refused() {
    let mut sc = Scenario::load(Path::new("scenarios/trunk-small.toml")).unwrap();
    sc.spec.rays.n_z = 12;
    sc.spec.rays.n_x = 3;
    let first = run(&sc, SolverKind::Reduced.into(), &[], 5);
    sc.spec.rays.n_z = 16;
    let err = refused(&sc, SolverKind::Reduced.into(), &first.points);
    assert!(err.to_string().contains("cannot resume"), "{err}");
}

/// The CLI on SIGTERM: finished rows saved, exit code 130 with a resume hint; `--resume`
/// completes the run; a second resume is refused, and so is one with other settings.
#[test]
fn cli_interrupt_and_resume() {
    use std::process::{Command, Stdio};
    let exe = env!("CARGO_BIN_EXE_softreach");
    let dir = std::env::temp_dir().join(format!("softreach-cli-resume-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let args_nz = |nz: &str, extra: &[&str]| {
        let mut a: Vec<String> = [
            "boundary",
            "scenarios/trunk-small.toml",
            "-o",
            dir.to_str().unwrap(),
            "--solver",
            "full",
            "--n-z",
            nz,
            "--n-x",
            "3",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    let args = |extra: &[&str]| args_nz("24", extra);
    let child = Command::new(exe)
        .args(args(&[]))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until some rows are on disk, then ask it to stop.
    let t0 = std::time::Instant::now();
    while !dir.join("resume.json").exists() && t0.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let status = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    if out.status.code() == Some(0) {
        // The run finished before the signal arrived (a very fast machine): nothing to test.
        eprintln!("run finished before the signal; skipping the resume part");
        return;
    }
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    // The hint and resume.json give the whole command, with the options that change the rows.
    let command = format!(
        "softreach boundary scenarios/trunk-small.toml -o {} --n-z 24 --n-x 3 --solver full --resume",
        dir.display()
    );
    assert!(stderr.contains(&command), "{stderr}");
    let state = std::fs::read_to_string(dir.join("resume.json")).unwrap();
    assert!(state.contains("\"complete\": false"), "{state}");
    assert!(state.contains(&command), "{state}");
    let summary = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    assert!(summary.contains("\"interrupted\": true"));
    // Other settings: refused, nothing changed.
    let other = Command::new(exe)
        .args(args_nz("30", &["--resume"]))
        .output()
        .unwrap();
    assert_eq!(other.status.code(), Some(2));
    // It names what changed: the settings (--n-z), not the scenario file or the version.
    let why = String::from_utf8_lossy(&other.stderr);
    assert!(why.contains("its settings changed"), "{why}");
    assert!(
        !why.contains("scenario file") && !why.contains("started by"),
        "{why}"
    );
    let done = Command::new(exe)
        .args(args(&["--resume"]))
        .output()
        .unwrap();
    assert_eq!(
        done.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );
    let rows = std::fs::read_to_string(dir.join("boundary.csv")).unwrap();
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["interrupted"], false);
    let ops = |k: &str| summary["operations"][k].as_u64().unwrap() as usize;
    // Solved rays and mirror copies make the sweep; the rows are every solve and copy.
    assert_eq!(ops("rays") + ops("ray_copies"), 72);
    assert_eq!(
        rows.lines().count(),
        1 + ops("total") + ops("ray_copies") + ops("gap_copies"),
        "header + every ray and gap point"
    );
    let again = Command::new(exe)
        .args(args(&["--resume"]))
        .output()
        .unwrap();
    assert_eq!(again.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&again.stderr).contains("complete"));
    std::fs::remove_dir_all(&dir).ok();
}

/// The rows of a finished run, copied gap points included, are put back as they are.
#[test]
fn resuming_a_finished_run_with_copied_gap_points_keeps_every_row() {
    let mut sc = Scenario::parse(ARC, None).unwrap();
    sc.spec.rays.n_x = 4;
    let options = RunOptions {
        solver: SolverKind::Reduced,
        threads: 2,
        ..RunOptions::default()
    };
    let full = run(&sc, options, &[], usize::MAX);
    assert!(full.summary.counters.gap_copies > 0);
    let dir = std::env::temp_dir().join(format!("softreach-resume-copies-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("boundary.csv");
    let (model, _) = sc.build_model().unwrap();
    write_csv(&csv, &full.points, model.n_actuators()).unwrap();
    let back = read_points(&csv, model.n_actuators()).unwrap();
    let resumed = run(&sc, options, &back, usize::MAX);
    assert_eq!(resumed.points.len(), full.points.len());
    for (a, b) in resumed.points.iter().zip(&full.points) {
        assert_eq!(
            (a.index, a.kind, a.label, &a.start),
            (b.index, b.kind, b.label, &b.start)
        );
        assert_eq!((a.v, a.p, &a.u), (b.v, b.p, &b.u), "row {}", a.index);
    }
    // A copied row whose target is not its gap's is refused.
    let mut doctored = back.clone();
    let row = doctored
        .iter()
        .position(|p| p.start == PointStart::Copy)
        .unwrap();
    doctored[row].v.x += 1e-3;
    let err = refused(&sc, options, &doctored);
    assert!(
        err.to_string().contains("targets another gap point"),
        "{err}"
    );
    std::fs::remove_dir_all(dir).ok();
}

/// The resume command a run stores in `resume.json` is one a user can paste: run through a
/// shell, it continues the same run (a complete one is refused as complete, not for other
/// settings), the folder's name quoted although it holds a space and a quote. Boundary and
/// forward runs alike.
#[test]
fn the_stored_resume_command_is_the_runs_own() {
    use std::process::Command;
    let exe = env!("CARGO_BIN_EXE_softreach");
    let root = std::env::temp_dir().join(format!("softreach-resume-cmd-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let dir = root.join("run 'one'");
    let runs: [(&str, &[&str]); 3] = [
        ("boundary", &["--n-z", "8", "--n-x", "2", "--no-mirror"]),
        ("forward", &["--nd", "2"]),
        (
            "forward",
            &[
                "--samples",
                "5",
                "--sequence",
                "halton",
                "--seed",
                "3",
                "--far-step",
                "0",
            ],
        ),
    ];
    for (command, options) in runs {
        let _ = std::fs::remove_dir_all(&dir);
        let out = Command::new(exe)
            .args([command, "scenarios/trunk-small.toml", "-o"])
            .arg(&dir)
            .args(options)
            .args(["--threads", "1"])
            .output()
            .unwrap();
        assert!(out.status.success(), "{out:?}");
        let state: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("resume.json")).unwrap())
                .unwrap();
        let stored = state["resume"].as_str().unwrap();
        assert!(
            stored.starts_with(&format!("softreach {command} ")),
            "{stored}"
        );
        assert!(stored.contains(&options.join(" ")), "{stored}");
        assert!(stored.contains("run '\\''one'\\'''"), "{stored}");
        let again = Command::new("sh")
            .arg("-c")
            .arg(stored.replacen("softreach", exe, 1))
            .output()
            .unwrap();
        assert_eq!(again.status.code(), Some(2), "{again:?}");
        let why = String::from_utf8_lossy(&again.stderr);
        assert!(
            why.contains("complete") && !why.contains("changed"),
            "{stored}: {why}"
        );
    }
    std::fs::remove_dir_all(&root).ok();
}
