//! Seeded and neighbour-checked ray solves, and the per-ray optimality certificate.
//!
//! Ray i promises p_i = argmin ‖p − v_i‖ over the workspace, so no equilibrium at any tension in
//! the box may lie closer to v_i than p_i (tolerance 1e-6 m).
//!
//! - A fold: `scenarios/trunk-small.toml` (252 free DOFs) at the paper's 72 × 12 sweep. Warm
//!   starts alone (`seed_nd = 0`, `neighbour_pass = false`: the old behaviour) leave some rays
//!   on one vertex of the tension box while an equilibrium elsewhere is closer to their target:
//!   an 11³ forward cloud beats them, and so does the run's own certificate. With seeds and the
//!   neighbour pass (the defaults) the certificate holds and the cloud beats no point.
//!   Reference: the forward cloud (the exact per-ray test). No mechanics numbers are assumed
//!   beyond "the old behaviour is beaten at least once".
//! - Both solvers give the same certified boundary (within 1e-6 m) on a 24 × 4 sweep of the
//!   same robot, which folds too.
//! - `softreach verify` passes a certified file, catches a doctored one (one point moved 1 cm
//!   away from its target: exit 1, the row named) and refuses bad input (exit 2); `report`
//!   fails (exit 1) on the doctored file and passes the certified one.

use softreach::forward::{ForwardSettings, TensionSet, run_forward};
use softreach::scenario::Scenario;
use softreach::workspace::boundary::{BoundaryPoint, compare, read_csv};
use softreach::workspace::certificate::{ClosestPointCheck, Promise, closest_point_check};
use softreach::workspace::run::{
    BoundaryRun, RunOptions, SolverKind, boundary_settings, run_boundary_with,
    write_boundary_outputs,
};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::AtomicBool;

const TOL: f64 = 1e-6;

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("softreach-cert-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn trunk_small(n_z: usize, n_x: usize, old: bool) -> Scenario {
    let mut sc = Scenario::load(Path::new("scenarios/trunk-small.toml")).unwrap();
    sc.spec.rays.n_z = n_z;
    sc.spec.rays.n_x = n_x;
    if old {
        sc.spec.rays.seed_nd = Some(0);
        sc.spec.rays.neighbour_pass = false;
    }
    sc
}

fn run(sc: &Scenario, solver: SolverKind, threads: usize) -> BoundaryRun {
    let (model, _) = sc.build_model().unwrap();
    let settings = boundary_settings(sc, &model).unwrap();
    let options = RunOptions {
        solver,
        threads,
        ..RunOptions::default()
    };
    let r = run_boundary_with(
        sc,
        &model,
        settings,
        options,
        &AtomicBool::new(false),
        |_, _, _| {},
    )
    .unwrap();
    assert_eq!(
        r.summary.counters.failed, 0,
        "{:?}",
        r.summary.status_counts
    );
    r
}

fn cloud(sc: &Scenario, n_d: usize) -> Vec<nalgebra::Vector3<f64>> {
    let (model, _) = sc.build_model().unwrap();
    let f = run_forward(
        Some(sc),
        &model,
        &ForwardSettings::new(TensionSet::Grid { n_d }, sc.newton_settings()),
    )
    .unwrap();
    f.points
        .iter()
        .filter(|p| p.converged)
        .map(|p| p.p)
        .collect()
}

fn against(points: &[BoundaryPoint], cloud: &[nalgebra::Vector3<f64>]) -> ClosestPointCheck {
    let promises: Vec<Promise> = points.iter().map(Promise::of).collect();
    closest_point_check(&promises, cloud, TOL)
}

#[test]
#[ignore = "long: two 72 x 12 trunk-small sweeps and an 11^3 forward cloud"]
fn seeds_and_the_neighbour_pass_fix_the_fold_that_warm_starts_miss() {
    let old = trunk_small(72, 12, true);
    let cloud = cloud(&old, 11);
    let before = run(&old, SolverKind::Reduced, 2);
    let beaten = against(&before.points, &cloud);
    println!("old: {beaten:?}");
    assert!(
        beaten.violations > 0,
        "warm starts alone should miss the fold: {beaten:?}"
    );
    assert!(
        !before.summary.certificate.passes(),
        "the run's own certificate sees it: {:?}",
        before.summary.certificate
    );
    let new = trunk_small(72, 12, false);
    let after = run(&new, SolverKind::Reduced, 2);
    let s = &after.summary;
    println!(
        "new: seeds {:?}, {} seed wins, {} neighbour wins, rounds {:?}",
        s.seeding, s.counters.seed_wins, s.counters.neighbour_wins, s.pass_rounds
    );
    assert!(s.seeding.seeds >= 8, "the box's vertices at least");
    assert!(s.certificate.passes(), "{:?}", s.certificate);
    assert!(s.certificate.worst >= -TOL);
    let check = against(&after.points, &cloud);
    assert!(check.passes(), "{check:?}");
    // boundary.csv says which start won.
    let won: Vec<&str> = after.points.iter().map(|p| p.start.as_str()).collect();
    assert!(
        won.iter().any(|s| *s == "seed" || *s == "neighbour"),
        "some point must have been won by a seed or a neighbour"
    );
    // The file round trip: `verify` against the cloud's own file.
    let dir = temp_dir("fold");
    let (model, _) = new.build_model().unwrap();
    write_boundary_outputs(&dir, &after, model.n_actuators()).unwrap();
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["certificate"]["violations"], 0);
    assert!(summary["seeding"]["seconds"].as_f64().is_some());
    std::fs::remove_dir_all(dir).ok();
}

#[test]
#[ignore = "long: a 24 x 4 trunk-small sweep with each ray solver"]
fn both_solvers_give_the_same_certified_boundary() {
    let sc = trunk_small(24, 4, false);
    let reduced = run(&sc, SolverKind::Reduced, 1);
    let full = run(&sc, SolverKind::Full, 1);
    for r in [&reduced, &full] {
        assert!(
            r.summary.certificate.passes(),
            "{}: {:?}",
            r.summary.solver,
            r.summary.certificate
        );
    }
    let dir = temp_dir("solvers");
    let (model, _) = sc.build_model().unwrap();
    let (a, b) = (dir.join("reduced"), dir.join("full"));
    write_boundary_outputs(&a, &reduced, model.n_actuators()).unwrap();
    write_boundary_outputs(&b, &full, model.n_actuators()).unwrap();
    let c = compare(
        &read_csv(&a.join("boundary.csv")).unwrap(),
        &read_csv(&b.join("boundary.csv")).unwrap(),
    )
    .unwrap();
    println!("reduced vs full: {c:?}");
    assert!(c.hausdorff <= 1e-6, "{c:?}");
    std::fs::remove_dir_all(dir).ok();
}

fn verify(args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_softreach"))
        .arg("verify")
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        ),
    )
}

#[test]
fn verify_catches_a_doctored_boundary_file() {
    let dir = temp_dir("verify");
    let sc = trunk_small(12, 3, false);
    let (model, _) = sc.build_model().unwrap();
    let b = dir.join("b");
    let good = run(&sc, SolverKind::Reduced, 1);
    write_boundary_outputs(&b, &good, model.n_actuators()).unwrap();
    let fw = dir.join("forward.csv");
    let f = run_forward(
        Some(&sc),
        &model,
        &ForwardSettings::new(TensionSet::Grid { n_d: 6 }, sc.newton_settings()),
    )
    .unwrap();
    softreach::forward::write_forward_outputs(&dir, &f).unwrap();
    let boundary = b.join("boundary.csv");
    let (code, out) = verify(&[boundary.to_str().unwrap(), fw.to_str().unwrap()]);
    assert_eq!(code, 0, "{out}");
    assert!(out.contains("every ray holds"), "{out}");
    assert!(!out.contains("different models"), "{out}");
    // A cloud whose summary names another mesh: said, and the check still runs.
    let other = dir.join("other");
    std::fs::create_dir_all(&other).unwrap();
    std::fs::copy(&fw, other.join("forward.csv")).unwrap();
    let mut summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let dofs = summary["mesh"]["free_dofs"].as_u64().unwrap();
    summary["mesh"]["free_dofs"] = serde_json::json!(dofs + 3);
    std::fs::write(other.join("summary.json"), summary.to_string()).unwrap();
    let other_fw = other.join("forward.csv");
    let (code, out) = verify(&[boundary.to_str().unwrap(), other_fw.to_str().unwrap()]);
    assert_eq!(code, 0, "{out}");
    assert!(out.contains("come from different models"), "{out}");
    assert!(out.contains(&format!("{} free dofs", dofs + 3)), "{out}");
    let (_, out) = verify(&[
        boundary.to_str().unwrap(),
        other_fw.to_str().unwrap(),
        "--json",
    ]);
    let js: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(js["models_differ"], true);
    // A cloud of the same mesh and actuators with another material: only the model's
    // fingerprint tells them apart. Said by verify and by report, which checks anyway.
    let mut stiff = sc.clone();
    stiff.spec.material.young *= 2.0;
    let (stiff_model, _) = stiff.build_model().unwrap();
    assert_ne!(stiff_model.fingerprint(), model.fingerprint());
    let stiff_dir = dir.join("stiff");
    let f = run_forward(
        Some(&stiff),
        &stiff_model,
        &ForwardSettings::new(TensionSet::Grid { n_d: 3 }, stiff.newton_settings()),
    )
    .unwrap();
    softreach::forward::write_forward_outputs(&stiff_dir, &f).unwrap();
    let stiff_fw = stiff_dir.join("forward.csv");
    assert!(softreach::workspace::certificate::models_differ(&boundary, &stiff_fw).is_some());
    assert!(softreach::workspace::certificate::models_differ(&boundary, &fw).is_none());
    let (code, out) = verify(&[boundary.to_str().unwrap(), stiff_fw.to_str().unwrap()]);
    assert_eq!(code, 0, "{out}");
    assert!(out.contains("come from different models"), "{out}");
    assert!(
        out.contains(&format!("model {}", stiff_model.fingerprint())),
        "{out}"
    );
    let report = |cloud: &Path, name: &str| {
        let out = Command::new(env!("CARGO_BIN_EXE_softreach"))
            .args(["report", "scenarios/trunk-small.toml", "-o"])
            .arg(dir.join(name))
            .arg("--boundary")
            .arg(&boundary)
            .arg("--forward")
            .arg(cloud)
            .args(["--timing-points", "0"])
            .output()
            .unwrap();
        String::from_utf8_lossy(&out.stdout).to_string()
    };
    let text = report(&stiff_fw, "report-stiff");
    assert!(
        text.contains("note          the cloud") && text.contains("comes from another model"),
        "{text}"
    );
    let md = std::fs::read_to_string(dir.join("report-stiff/report.md")).unwrap();
    assert!(md.contains("**Note:** the cloud"), "{md}");
    assert!(!report(&fw, "report-same").contains("note "));
    // Doctor row 5: its point 1 cm farther from its target (still a plausible number).
    let mut p = good.points.clone();
    let row = &mut p[5];
    let away = (row.p - row.v).normalize();
    row.p += away * 0.01;
    row.distance = (row.p - row.v).norm();
    let doctored = dir.join("doctored.csv");
    softreach::workspace::boundary::write_csv(&doctored, &p, model.n_actuators()).unwrap();
    let (code, out) = verify(&[doctored.to_str().unwrap(), fw.to_str().unwrap(), "--json"]);
    assert_eq!(code, 1, "{out}");
    let js: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(js["passed"], false);
    assert_eq!(js["models_differ"], false);
    assert_eq!(js["check"]["violating_rows"], serde_json::json!([5]));
    assert!(js["check"]["worst"].as_f64().unwrap() < -5e-3, "{out}");
    // `report` runs the same test and fails on it; the certified file passes.
    for (file, code, verdict) in [(&doctored, 1, "FAILS"), (&boundary, 0, "holds")] {
        let out = Command::new(env!("CARGO_BIN_EXE_softreach"))
            .args(["report", "scenarios/trunk-small.toml", "-o"])
            .arg(dir.join(format!("report-{code}")))
            .arg("--boundary")
            .arg(file)
            .arg("--forward")
            .arg(&fw)
            .args(["--timing-points", "0"])
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stdout);
        assert_eq!(out.status.code(), Some(code), "{text}");
        assert!(text.contains(&format!("per ray       {verdict}")), "{text}");
    }
    // Several clouds are checked as one: the forward cloud and the boundary itself pass with
    // their points summed; a third, hand-made cloud holding row 5's point moved 1 mm towards
    // its target beats row 5 by 1 mm; a cloud without a usable point is refused by name.
    let (code, out) = verify(&[
        boundary.to_str().unwrap(),
        fw.to_str().unwrap(),
        boundary.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(code, 0, "{out}");
    let js: serde_json::Value = serde_json::from_str(&out).unwrap();
    let promises = softreach::workspace::certificate::promises_from_file(&boundary).unwrap();
    let n_cloud = softreach::workspace::certificate::cloud_from_file(&fw)
        .unwrap()
        .len();
    assert_eq!(
        js["check"]["against"].as_u64().unwrap() as usize,
        n_cloud + promises.len()
    );
    assert_eq!(js["clouds"].as_array().unwrap().len(), 2);
    assert!(js.get("cloud").is_none(), "{out}");
    let r5 = &good.points[5];
    let nearer = r5.p + (r5.v - r5.p).normalize() * 1e-3;
    let hand = dir.join("hand.csv");
    std::fs::write(
        &hand,
        format!("px,py,pz\n{:e},{:e},{:e}\n", nearer.x, nearer.y, nearer.z),
    )
    .unwrap();
    let (code, out) = verify(&[
        boundary.to_str().unwrap(),
        fw.to_str().unwrap(),
        hand.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{out}");
    assert!(out.contains("(from 2 files)"), "{out}");
    assert!(out.contains("at row 5"), "{out}");
    let c = softreach::workspace::certificate::verify_files_all(&boundary, &[&fw, &hand], 1e-6)
        .unwrap();
    assert!((c.worst + 1e-3).abs() < 1e-9, "{c:?}");
    assert_eq!(c.violating_rows.first(), Some(&5));
    let failed = dir.join("failed.csv");
    std::fs::write(&failed, "px,py,pz,converged\nnan,nan,nan,false\n").unwrap();
    let (code, out) = verify(&[
        boundary.to_str().unwrap(),
        fw.to_str().unwrap(),
        failed.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{out}");
    assert!(out.contains("failed.csv: no converged points"), "{out}");
    // Bad input: a missing file, a cloud without points, a boundary without targets.
    let (code, out) = verify(&[dir.join("nope.csv").to_str().unwrap(), fw.to_str().unwrap()]);
    assert_eq!(code, 2, "{out}");
    let targetless = dir.join("targetless.csv");
    std::fs::write(&targetless, "px,py,pz\n0,0,0\n").unwrap();
    let (code, out) = verify(&[targetless.to_str().unwrap(), fw.to_str().unwrap()]);
    assert_eq!(code, 2, "{out}");
    assert!(out.contains("vx,vy,vz"), "{out}");
    std::fs::remove_dir_all(dir).ok();
}
