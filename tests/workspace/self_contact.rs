//! `[solver] self_contact = "flag" | "exclude"` on `scenarios/beam-curl.toml`, a beam that a
//! tendon curls until its tip enters its own root (at the upper bound, 8 N, the tip lies inside
//! the body).
//!
//! - "flag": the self-intersecting solutions are boundary rows marked `self_contact`.
//! - "exclude": every self-intersecting solution is labelled `excluded` (no boundary row
//!   self-intersects), the counters say so, the seed at 8 N is dropped, and the forward method
//!   marks exactly the equilibria that the self-contact check (run again here) flags; such
//!   points are no cloud points when a cloud file is read back.

use softreach::forward::{ForwardSettings, TensionSet, run_forward, write_forward_outputs};
use softreach::mesh::contact::BoundarySurface;
use softreach::scenario::Scenario;
use softreach::statics::{Start, StaticSolver};
use softreach::workspace::boundary::{PointLabel, read_csv};
use softreach::workspace::certificate::cloud_from_csv;
use softreach::workspace::run::{BoundaryRun, SolverKind, boundary_settings, run_boundary_with};
use std::sync::atomic::AtomicBool;

/// `scenarios/beam-curl.toml` with `[solver] self_contact = mode`.
fn scenario(mode: &str) -> Scenario {
    let path = std::path::Path::new("scenarios/beam-curl.toml");
    let text = std::fs::read_to_string(path).unwrap().replace(
        "self_contact = \"flag\"",
        &format!("self_contact = \"{mode}\""),
    );
    Scenario::parse(&text, Some(path)).unwrap()
}

fn boundary(sc: &Scenario) -> BoundaryRun {
    let (model, _) = sc.build_model().unwrap();
    let settings = boundary_settings(sc, &model).unwrap();
    run_boundary_with(
        sc,
        &model,
        settings,
        SolverKind::Reduced,
        &AtomicBool::new(false),
        |_, _, _| {},
    )
    .unwrap()
}

#[test]
fn the_upper_bound_curls_the_tip_into_the_body() {
    let sc = scenario("flag");
    let (model, _) = sc.build_model().unwrap();
    let mut solver = StaticSolver::new(&model, sc.newton_settings()).unwrap();
    let surface = BoundarySurface::new(&model.mesh);
    let eq = solver.solve(&model, &[8.0], Start::Rest).unwrap();
    let c = model.self_contact(&surface, &eq.q);
    assert!(c.any() && c.point_inside, "{c:?}");
    let eq = solver.solve(&model, &[2.0], Start::Rest).unwrap();
    assert!(!model.self_contact(&surface, &eq.q).any());
}

#[test]
fn flagged_rows_stay_boundary_rows_and_excluded_ones_do_not() {
    let flag = boundary(&scenario("flag"));
    let flagged: Vec<_> = flag.points.iter().filter(|p| p.self_contact).collect();
    assert!(!flagged.is_empty(), "the flag run reaches into the body");
    assert!(flagged.iter().all(|p| p.label == PointLabel::Boundary));
    assert_eq!(flag.summary.counters.excluded, 0);

    let ex = boundary(&scenario("exclude"));
    let excluded = ex
        .points
        .iter()
        .filter(|p| p.label == PointLabel::Excluded)
        .count();
    assert!(excluded > 0);
    assert_eq!(ex.summary.counters.excluded, excluded);
    for p in &ex.points {
        // Every self-intersecting solution is excluded, and only those.
        assert_eq!(
            p.self_contact,
            p.label == PointLabel::Excluded,
            "row {}: {:?}, self_contact {}",
            p.index,
            p.label,
            p.self_contact
        );
    }
    assert_eq!(
        ex.summary.seeding.excluded, 1,
        "the seed at 8 N is inside the body"
    );
    // The certificate holds the other rows' promises only, against the other rows' points.
    let failed = ex.summary.counters.failed;
    assert_eq!(
        ex.summary.certificate.checked,
        ex.points.len() - excluded - failed
    );
}

#[test]
fn the_forward_method_marks_the_excluded_equilibria() {
    let sc = scenario("exclude");
    let (model, _) = sc.build_model().unwrap();
    let settings = ForwardSettings::for_scenario(TensionSet::Grid { n_d: 9 }, &sc);
    assert!(settings.exclude_self_contact);
    let run = run_forward(Some(&sc), &model, &settings).unwrap();
    assert_eq!(run.summary.converged, 9);
    // The same check, run again here on each equilibrium.
    let mut solver = StaticSolver::new(&model, sc.newton_settings()).unwrap();
    let surface = BoundarySurface::new(&model.mesh);
    let mut n = 0;
    for p in &run.points {
        let eq = solver.solve(&model, &p.u, Start::Rest).unwrap();
        assert_eq!(
            p.excluded,
            model.self_contact(&surface, &eq.q).any(),
            "u = {:?}",
            p.u
        );
        n += usize::from(p.excluded);
    }
    assert!(n > 0 && n < 9, "{n} of 9 excluded");
    assert_eq!(run.summary.excluded, n);
    // Read back as a cloud: the excluded points are not workspace points.
    let dir = std::env::temp_dir().join(format!("softreach-exclude-{}", std::process::id()));
    write_forward_outputs(&dir, &run).unwrap();
    let rows = read_csv(&dir.join("forward.csv")).unwrap();
    assert_eq!(cloud_from_csv(&rows).len(), 9 - n);
    let back = softreach::forward::read_forward_csv(&dir.join("forward.csv")).unwrap();
    assert_eq!(back.iter().filter(|p| p.excluded).count(), n);
    std::fs::remove_dir_all(dir).ok();
    // Without the option nothing is checked, so nothing is marked.
    let flag = scenario("flag");
    let plain = ForwardSettings::for_scenario(TensionSet::Grid { n_d: 9 }, &flag);
    let run = run_forward(Some(&flag), &model, &plain).unwrap();
    assert!(run.points.iter().all(|p| !p.excluded));
}

#[test]
fn an_unknown_mode_is_refused_with_its_location() {
    let text = std::fs::read_to_string("scenarios/beam-curl.toml")
        .unwrap()
        .replace("self_contact = \"flag\"", "self_contact = \"ignore\"");
    let err = Scenario::parse(&text, None).unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("self_contact") || msg.contains("ignore"),
        "{msg}"
    );
    assert!(msg.contains("flag") && msg.contains("exclude"), "{msg}");
}
