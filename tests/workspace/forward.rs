//! The forward method (tension grid → tip cloud) and its validation against the optimization
//! boundary (the paper's Section VI).
//!
//! - Grid: `n_d^n_u` points, rows in grid order, both tension bounds on the grid.
//! - Continuation by chord iterations gives the same equilibria as plain Newton from rest
//!   (reference: `StaticSolver` at the same tensions; tolerance 1e-7 m on the tip, both
//!   converged to the relative residual 1e-9).
//! - The output does not depend on the thread count (bitwise-identical `forward.csv`).
//! - Points without equilibrium are recorded (converged = false), not dropped.
//! - A timing sample of a grid too large to solve is stretches spread along its walk, each its
//!   own block from rest, of the grid's own points.
//! - Agreement on `scenarios/trunk-small.toml` (684 free DOFs, quadratic tetrahedra, 3
//!   tendons): the boundary of a 12 × 3 sweep encloses an 11^3 cloud along every ray direction
//!   (tolerance 1e-6 m beyond the ray problem's slack), no cloud point is closer to a ray's
//!   target than its boundary point (the per-ray test, tolerance 1e-6 m), and every boundary
//!   point is within half the cloud's grid spacing of a cloud point (measured 4.6 mm of a
//!   10.1 mm spacing; the 1.5 mm cap of the stiffer linear-tetrahedron trunk, whose tip moved a
//!   third as far, is gone).

use nalgebra::Vector3;
use softreach::forward::chord::SolveKind;
use softreach::forward::{
    ForwardPoint, ForwardSettings, TensionSet, plan, read_forward_csv, run_forward,
    write_forward_outputs,
};
use softreach::report::pipeline::{ReportOptions, default_nd, run_report};
use softreach::report::{enclosure, write_fig11};
use softreach::scenario::Scenario;
use softreach::statics::{Start, StaticSolver};
use std::path::{Path, PathBuf};

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("softreach-forward-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn small() -> (Scenario, softreach::statics::Model) {
    let sc = Scenario::load(Path::new("scenarios/trunk-small.toml")).unwrap();
    let (model, _) = sc.build_model().unwrap();
    (sc, model)
}

#[test]
fn grid_has_nd_to_the_nu_points_in_grid_order_and_matches_newton() {
    // Tensions up to 10 N: grid steps of 3.3 N, which chord iterations bridge on this soft
    // (quadratic) trunk; with steps of 33 N every point went to Newton, with 10 N 31 of 64.
    let (mut sc, _) = small();
    for t in &mut sc.spec.tendon {
        t.max_tension = 10.0;
    }
    let (model, _) = sc.build_model().unwrap();
    let mut s = ForwardSettings::new(TensionSet::Grid { n_d: 4 }, sc.newton_settings());
    s.block_len = 10;
    let run = run_forward(Some(&sc), &model, &s).unwrap();
    assert_eq!(run.points.len(), 64);
    assert_eq!(run.summary.planned_points, 64);
    assert_eq!(run.summary.failures, 0);
    let step = 10.0 / 3.0;
    for (i, p) in run.points.iter().enumerate() {
        assert_eq!(p.index, i);
        let digits = [i / 16, (i / 4) % 4, i % 4];
        for (k, d) in digits.iter().enumerate() {
            assert!((p.u[k] - step * *d as f64).abs() < 1e-12, "{p:?}");
        }
        assert!(p.converged && p.residual <= 1e-9, "{p:?}");
    }
    assert_eq!(run.points[63].u, vec![10.0; 3]);
    let chord = run.summary.solved_by.get("chord").copied().unwrap_or(0);
    println!(
        "solved by chord iterations: {chord} of 64 ({:?})",
        run.summary.solved_by
    );
    assert!(chord > 40);
    // Same equilibria as plain Newton from rest.
    let mut newton = StaticSolver::new(&model, sc.newton_settings()).unwrap();
    for i in [1, 21, 42, 63] {
        let p = &run.points[i];
        let eq = newton.solve(&model, &p.u, Start::Rest).unwrap();
        let d = (model.effector_position(&eq.q) - p.p).norm();
        assert!(d < 1e-7, "point {i}: chord and Newton differ by {d:.3e} m");
    }
}

#[test]
fn thread_count_does_not_change_the_output() {
    let (sc, model) = small();
    let mut files = Vec::new();
    for threads in [1, 2] {
        let mut s = ForwardSettings::new(TensionSet::Grid { n_d: 5 }, sc.newton_settings());
        s.block_len = 17;
        s.threads = Some(threads);
        let run = run_forward(Some(&sc), &model, &s).unwrap();
        assert_eq!(run.summary.threads, threads);
        let dir = temp_dir(&format!("threads{threads}"));
        write_forward_outputs(&dir, &run).unwrap();
        files.push(std::fs::read(dir.join("forward.csv")).unwrap());
        std::fs::remove_dir_all(dir).ok();
    }
    assert_eq!(
        files[0], files[1],
        "forward.csv differs between 1 and 2 threads"
    );
    // Random samples are reproducible from their seed and cover the whole box.
    let t = TensionSet::Samples {
        count: 200,
        seed: 7,
    };
    let a = plan(&model, &t, None).unwrap();
    assert_eq!(a, plan(&model, &t, None).unwrap());
    assert!(a.u.iter().all(|&u| (0.0..=100.0).contains(&u)));
    assert!(a.u.iter().any(|&u| u > 95.0) && a.u.iter().any(|&u| u < 5.0));
    let mut w = a.walk.clone();
    w.sort_unstable();
    assert_eq!(w, (0..200).collect::<Vec<_>>());
}

#[test]
fn failed_points_are_recorded_not_dropped() {
    let (sc, model) = small();
    let mut newton = sc.newton_settings();
    newton.max_iterations = 1;
    newton.max_load_steps = 1;
    let mut s = ForwardSettings::new(TensionSet::Grid { n_d: 3 }, newton);
    s.chord.max_refreshes = 0;
    let run = run_forward(Some(&sc), &model, &s).unwrap();
    assert_eq!(run.points.len(), 27);
    let failed: Vec<_> = run.points.iter().filter(|p| !p.converged).collect();
    assert!(
        !failed.is_empty(),
        "a single iteration cannot converge every point"
    );
    assert_eq!(run.summary.failures, failed.len());
    assert_eq!(run.summary.converged + run.summary.failures, 27);
    for p in &failed {
        assert_eq!(p.solver, SolveKind::Failed);
        assert!(p.p.x.is_nan());
    }
    let dir = temp_dir("failed");
    write_forward_outputs(&dir, &run).unwrap();
    let back = read_forward_csv(&dir.join("forward.csv")).unwrap();
    assert_eq!(back.len(), 27);
    assert_eq!(back.iter().filter(|p| !p.converged).count(), failed.len());
    let summary = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    assert!(summary.contains("\"failures\"") && summary.contains("\"factorizations\""));
    // Bad input: a clear error, not a panic.
    std::fs::write(
        dir.join("bad.csv"),
        "index,u1,px,py,pz,converged,iterations,residual\n0,1,2,3,x,true,1,0\n",
    )
    .unwrap();
    let e = read_forward_csv(&dir.join("bad.csv"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("bad.csv:2") && e.contains("`pz`"), "{e}");
    let bad = ForwardSettings::new(TensionSet::Grid { n_d: 1 }, sc.newton_settings());
    assert!(
        run_forward(None, &model, &bad)
            .unwrap_err()
            .to_string()
            .contains("--nd")
    );
    let huge = ForwardSettings::new(TensionSet::Grid { n_d: 1000 }, sc.newton_settings());
    assert!(
        run_forward(None, &model, &huge)
            .unwrap_err()
            .to_string()
            .contains("limit")
    );
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn enclosure_check_detects_a_point_outside() {
    let dirs: Vec<Vector3<f64>> = (0..40)
        .map(|i| {
            let t = i as f64 * std::f64::consts::TAU / 40.0;
            Vector3::new(t.cos(), t.sin(), 0.0)
        })
        .collect();
    let boundary = dirs.clone();
    let rays: Vec<_> = dirs.iter().map(|d| (*d, *d)).collect();
    let inside: Vec<Vector3<f64>> = dirs.iter().map(|d| d * 0.9).collect();
    let e = enclosure(&boundary, &inside, &rays, None, 1e-9).unwrap();
    assert!(e.passed && (e.worst_violation + 0.1).abs() < 1e-12, "{e:?}");
    let mut outside = inside.clone();
    outside.push(Vector3::new(1.05, 0.0, 0.0));
    let e = enclosure(&boundary, &outside, &rays, None, 1e-9).unwrap();
    assert!(
        !e.passed && (e.worst_violation - 0.05).abs() < 1e-12,
        "{e:?}"
    );
    assert_eq!(e.worst_direction, [1.0, 0.0, 0.0]);
    assert_eq!(default_nd(2), 100);
    assert_eq!(default_nd(3), 21);
    assert_eq!(default_nd(4), 10);
}

/// The only test here that runs Ipopt (not re-entrant: one solve at a time per process).
#[test]
#[ignore = "long: a trunk-small forward cloud against boundaries of both ray solvers"]
fn forward_and_optimization_agree_on_trunk_small() {
    let (sc, _) = small();
    let dir = temp_dir("report");
    let opts = ReportOptions {
        n_d: Some(11),
        n_z: Some(12),
        n_x: Some(3),
        timing_points: 500,
        ..ReportOptions::default()
    };
    let run = run_report(&sc, &dir, &opts).unwrap();
    assert!(run.ran_boundary && run.ran_forward && run.ran_timing);
    let r = &run.report;
    assert_eq!(r.cloud_points, 1331);
    assert_eq!((r.cloud_failures, r.boundary_failures), (0, 0));
    assert!(r.enclosure.slack_used && r.enclosure.directions == 36);
    assert!(r.enclosure.passed, "{:?}", r.enclosure);
    // The exact per-ray test: no cloud point beats a boundary point.
    let k = r.closest_point.as_ref().expect("per-ray test");
    assert!(k.passes() && k.checked == r.boundary_points, "{k:?}");
    let (spacing, _) = r.cloud_resolution.expect("a full grid");
    assert!(
        r.distances.max <= 0.5 * spacing,
        "boundary point {} is {:.3e} m from the cloud (grid spacing {spacing:.3e} m)",
        r.distances.worst_index,
        r.distances.max
    );
    let c = &r.costs;
    assert_eq!(c.forward.operations, 1e6);
    assert!(c.forward.extrapolated && c.forward.measured_operations == 500);
    assert!(
        c.forward
            .note
            .contains("in 8 stretches spread evenly along it"),
        "{}",
        c.forward.note
    );
    // The solves of the 36-ray sweep (the mirror copies among its rays are not solves),
    // scaled to the paper's 864 rays.
    let o = &c.optimization;
    assert!(o.extrapolated && o.measured_operations >= 12, "{o:?}");
    assert!(
        (o.operations / o.measured_operations as f64 - 24.0).abs() < 1e-12,
        "{o:?}"
    );
    for f in [
        "report.md",
        "report.json",
        "boundary/boundary.csv",
        "forward/forward.csv",
    ] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    // A second report reuses the files instead of solving again.
    let again = run_report(&sc, &dir, &opts).unwrap();
    assert!(!again.ran_boundary && !again.ran_forward && !again.ran_timing);
    assert_eq!(again.report.distances, r.distances);
    // The boundary by the full-space solver (structured KKT), against the same cloud: the
    // enclosure holds too and the distances match the reduced solver's.
    let full_dir = dir.join("full");
    let full_opts = ReportOptions {
        forward: Some(dir.join("forward/forward.csv")),
        solver: softreach::workspace::run::SolverKind::Full,
        timing_points: 0,
        ..opts.clone()
    };
    let full = run_report(&sc, &full_dir, &full_opts).unwrap();
    assert!(full.ran_boundary && !full.ran_forward);
    let f = &full.report;
    assert!(f.enclosure.passed, "{:?}", f.enclosure);
    assert!(f.closest_point.as_ref().is_some_and(|k| k.passes()));
    assert_eq!(f.boundary_failures, 0);
    assert!(
        (f.distances.max - r.distances.max).abs() < 1e-8,
        "{:?} vs {:?}",
        f.distances,
        r.distances
    );
    // Fig. 11 from report.json files.
    let rows = write_fig11(&dir.join("fig11"), &[dir.join("report.json")]).unwrap();
    assert_eq!(rows.len(), 1);
    assert!(dir.join("fig11/costs.md").is_file());
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn cli_forward_writes_outputs_and_rejects_bad_input() {
    let exe = env!("CARGO_BIN_EXE_softreach");
    let dir = temp_dir("cli");
    let out = std::process::Command::new(exe)
        .args(["forward", "scenarios/trunk-small.toml", "--nd", "3", "-o"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rows = read_forward_csv(&dir.join("forward.csv")).unwrap();
    assert_eq!(rows.len(), 27);
    assert!(dir.join("forward.vtp").is_file() && dir.join("summary.json").is_file());
    let out = std::process::Command::new(exe)
        .args(["forward", "scenarios/trunk-small.toml", "--nd", "1", "-o"])
        .arg(&dir)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--nd must be at least 2"));
    std::fs::remove_dir_all(dir).ok();
}

/// A forward run killed outright (SIGKILL: no chance to save anything at the end) keeps the
/// points of its last checkpoint: `forward.csv` holds them, `resume.json` says the run is
/// unfinished, and `--resume` completes it to the rows of an uninterrupted run. A second
/// resume is refused: the run is complete.
#[test]
fn a_killed_forward_run_resumes_from_its_last_checkpoint() {
    use std::process::{Command, Stdio};
    let exe = env!("CARGO_BIN_EXE_softreach");
    let dir = temp_dir("killed");
    let args = |extra: &[&str]| {
        let mut a: Vec<String> = [
            "forward",
            "scenarios/trunk-small.toml",
            "--nd",
            "12",
            "--threads",
            "2",
            "-o",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        a.push(dir.display().to_string());
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    let mut child = Command::new(exe)
        .args(args(&[]))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // The first checkpoint with points in it comes 5 s after the start.
    let csv = dir.join("forward.csv");
    let t0 = std::time::Instant::now();
    let rows_on_disk =
        || std::fs::read_to_string(&csv).map_or(0, |t| t.lines().count().saturating_sub(1));
    while rows_on_disk() == 0 && t0.elapsed().as_secs() < 120 {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    if child.try_wait().unwrap().is_some() {
        eprintln!("the run finished before a checkpoint (a very fast machine): nothing to test");
        return;
    }
    let status = Command::new("kill")
        .args(["-KILL", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    child.wait().unwrap();
    let kept = read_forward_csv(&csv).unwrap();
    assert!((1..1728).contains(&kept.len()), "{} rows", kept.len());
    let state = std::fs::read_to_string(dir.join("resume.json")).unwrap();
    assert!(state.contains("\"complete\": false"), "{state}");
    assert!(
        !dir.join("summary.json").exists(),
        "the run never reached its end"
    );
    let done = Command::new(exe)
        .args(args(&["--resume"]))
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&done.stdout);
    assert_eq!(
        done.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );
    let line = format!(
        "resumed       {} points kept from the interrupted run",
        kept.len()
    );
    assert!(stdout.contains(&line), "{stdout}");
    let resumed = read_forward_csv(&csv).unwrap();
    let (sc, model) = small();
    let full = run_forward(
        Some(&sc),
        &model,
        &ForwardSettings::for_scenario(TensionSet::Grid { n_d: 12 }, &sc),
    )
    .unwrap();
    assert_eq!(resumed.len(), full.points.len());
    same_rows(&kept, &resumed, &full.points);
    let again = Command::new(exe)
        .args(args(&["--resume"]))
        .output()
        .unwrap();
    assert_eq!(again.status.code(), Some(2));
    let why = String::from_utf8_lossy(&again.stderr);
    assert!(why.contains("nothing to resume"), "{why}");
    std::fs::remove_dir_all(dir).ok();
}

#[test]
#[ignore = "long: an 11^3 trunk-small forward grid, whole and interrupted then resumed"]
fn interrupted_run_resumes_to_the_same_points() {
    use std::sync::atomic::{AtomicBool, Ordering};
    let (sc, model) = small();
    let mut s = ForwardSettings::new(TensionSet::Grid { n_d: 11 }, sc.newton_settings());
    s.block_len = 200;
    s.threads = Some(1);
    let full = run_forward(Some(&sc), &model, &s).unwrap();
    assert!(!full.summary.interrupted);
    let stop = AtomicBool::new(false);
    let first = softreach::forward::resume_forward(Some(&sc), &model, &s, &[], &stop, &|d, _| {
        if d >= 450 {
            stop.store(true, Ordering::Relaxed);
        }
    })
    .unwrap();
    assert!(first.summary.interrupted);
    // Every point finished before the stop is kept, the third block's first 50 and more.
    let n = first.points.len();
    assert!((450..1331).contains(&n), "{n} points kept");
    let resumed = softreach::forward::resume_forward(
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
    assert_eq!(resumed.points.len(), full.points.len());
    same_rows(&first.points, &resumed.points, &full.points);
}

/// The rows of a run resumed from `kept` against an uninterrupted run's `full`: the same
/// inputs and outcomes everywhere, the kept rows to the digit, and the tips of the rows solved
/// again within 1e-7 m (the part of a block that the stop cut off starts from rest, where the
/// uninterrupted run continued from the previous point; the blocks the stop did not reach
/// are solved exactly as before).
pub fn same_rows(kept: &[ForwardPoint], resumed: &[ForwardPoint], full: &[ForwardPoint]) {
    let kept: std::collections::HashSet<usize> = kept.iter().map(|p| p.index).collect();
    let mut worst = 0.0f64;
    let mut differ = 0;
    for (a, b) in resumed.iter().zip(full) {
        assert_eq!((a.index, &a.u, a.converged), (b.index, &b.u, b.converged));
        if kept.contains(&a.index) {
            assert_eq!(a.csv_row(), b.csv_row());
        } else if a.csv_row() != b.csv_row() {
            differ += 1;
            worst = worst.max((a.p - b.p).norm());
        }
    }
    assert!(worst <= 1e-7, "a tip moved by {worst:e} m");
    eprintln!(
        "{} rows kept, {differ} of the others differ from the uninterrupted run's, by at most {worst:.2e} m",
        kept.len()
    );
}

/// A timing sample of a grid too large to solve (the report's Table II): `limit` points as
/// stretches spread evenly along the serpentine walk, each its own block from rest. The
/// stretch j starts at walk position ⌊j · n_d^n_u / k⌋ (here 100³ / 8 = 125 000 apart, so
/// the first tension runs through the whole range, not only its lower bound), consecutive
/// points of a stretch are one grid step of one tension apart, and the points are the grid's
/// own (the equilibrium of each is the one solved from rest, to 1e-7 m).
#[test]
fn a_timing_sample_is_stretches_spread_along_the_whole_walk() {
    use softreach::forward::{plan_stretches, serpentine_digits};
    let (sc, model) = small();
    let grid = TensionSet::Grid { n_d: 100 };
    let p = plan_stretches(&model, &grid, Some(44), 8).unwrap();
    assert_eq!(p.len(), 44);
    assert_eq!(p.planned, 1_000_000);
    // 44 = 8 × 5 + 4: the first four stretches have 6 points, the others 5.
    assert_eq!(p.starts, vec![0, 6, 12, 18, 24, 29, 34, 39]);
    let mut digits = [0usize; 3];
    for (j, &a) in p.starts.iter().enumerate() {
        let b = p.starts.get(j + 1).copied().unwrap_or(p.len());
        for (w, pos) in (a..b).zip(j * 125_000..) {
            serpentine_digits(pos, 3, 100, &mut digits);
            assert_eq!(p.walk[w], digits[0] * 10_000 + digits[1] * 100 + digits[2]);
            for (k, &d) in digits.iter().enumerate() {
                assert!((p.tensions(w)[k] - 100.0 * d as f64 / 99.0).abs() < 1e-12);
            }
            if w > a {
                let steps: Vec<f64> = (0..3)
                    .map(|k| (p.tensions(w)[k] - p.tensions(w - 1)[k]).abs())
                    .collect();
                let moved = steps.iter().filter(|&&s| s > 0.0).count();
                assert_eq!(moved, 1, "one tension moves: {steps:?}");
                assert!(
                    steps
                        .iter()
                        .all(|&s| s == 0.0 || (s - 100.0 / 99.0).abs() < 1e-9)
                );
            }
        }
    }
    // The last stretch starts 7/8 of the way along: its first tension near 87.5 % of 100 N.
    assert!(p.tensions(39)[0] > 85.0, "{:?}", p.tensions(39));
    // Without stretches the limit is the walk's first points: the first tension stays at 0.
    let prefix = plan_stretches(&model, &grid, Some(44), 1).unwrap();
    assert_eq!(prefix.starts, vec![0]);
    assert!((0..44).all(|w| prefix.tensions(w)[0] == 0.0));

    // Solved: one block per stretch, the grid's own equilibria.
    let mut s = ForwardSettings::new(grid.clone(), sc.newton_settings());
    s.limit = Some(16);
    s.stretches = 4;
    s.block_len = 500;
    s.threads = Some(1);
    let run = run_forward(Some(&sc), &model, &s).unwrap();
    assert_eq!(run.summary.blocks, 4);
    assert_eq!((run.points.len(), run.summary.failures), (16, 0));
    let rest: Vec<_> = run
        .points
        .iter()
        .filter(|p| p.solver == SolveKind::Rest)
        .collect();
    assert_eq!(rest.len(), 4, "each stretch starts from rest");
    for p in [rest[0], rest[3], &run.points[7]] {
        let eq = StaticSolver::new(&model, sc.newton_settings())
            .unwrap()
            .solve(&model, &p.u, Start::Rest)
            .unwrap();
        let tip = model.effector_position(&eq.q);
        assert!((p.p - tip).norm() < 1e-7, "{:?}: {:?} vs {tip:?}", p.u, p.p);
    }
    // Stretches need a grid and a limit.
    let mut bad = s.clone();
    bad.limit = None;
    assert!(run_forward(Some(&sc), &model, &bad).is_err());
    bad.limit = Some(16);
    bad.stretches = 0;
    assert!(run_forward(Some(&sc), &model, &bad).is_err());
}

/// `ChordSettings::far_step` = 0 (`forward --far-step 0`) sends every point of the walk to the
/// coarse level's start from rest; the equilibria are the default walk's (chord steps between
/// grid neighbours a quarter of the range apart, or Newton steps from the previous point) to
/// the solver's tolerance. At its default the
/// field stays out of the settings' JSON, so resume fingerprints of runs begun before it
/// existed do not change.
#[test]
fn far_step_zero_starts_every_point_from_the_coarse_level_to_the_same_equilibria() {
    let sc = Scenario::load(Path::new("scenarios/trunk-3-tendons.toml")).unwrap();
    let (model, _) = sc.build_model().unwrap();
    assert!(model.coarse.is_some(), "the test needs a coarse level");
    let mut walk = ForwardSettings::for_scenario(TensionSet::Grid { n_d: 5 }, &sc);
    walk.limit = Some(12);
    walk.block_len = 12;
    let json = serde_json::to_value(&walk).unwrap();
    assert!(json["chord"].get("far_step").is_none(), "{json}");
    let mut rest = walk.clone();
    rest.chord.far_step = 0.0;
    assert_eq!(
        serde_json::to_value(&rest).unwrap()["chord"]["far_step"],
        0.0
    );
    let a = run_forward(Some(&sc), &model, &walk).unwrap();
    let b = run_forward(Some(&sc), &model, &rest).unwrap();
    // The default walk continues from each previous point (chord or Newton steps).
    assert!(
        a.summary.solved_by.get("rest").copied().unwrap_or(0) < 12,
        "{:?}",
        a.summary.solved_by
    );
    assert_eq!(b.summary.solved_by.len(), 1, "{:?}", b.summary.solved_by);
    assert_eq!(b.summary.solved_by.get("rest"), Some(&12));
    let worst = a
        .points
        .iter()
        .zip(&b.points)
        .map(|(x, y)| {
            assert_eq!(x.index, y.index);
            assert!(x.converged && y.converged);
            (x.p - y.p).norm()
        })
        .fold(0.0, f64::max);
    println!("default walk against every point from rest: tips within {worst:.2e} m");
    assert!(worst < 1e-8, "{worst:e}");
    let mut bad = walk.clone();
    bad.chord.far_step = -1.0;
    let err = run_forward(Some(&sc), &model, &bad).unwrap_err();
    assert!(err.to_string().contains("--far-step"), "{err}");
}
