//! Sobol seeds (`[rays] seeds = "sobol"`): a sweep seeded with Sobol points and the n_u + 1
//! corners instead of the `seed_nd^n_u` grid.
//!
//! - `scenarios/trunk-small.toml` (3 tendons, 684 free DOFs) at a 12 × 3 sweep with
//!   `seed_count = 5`: the seeds are the 9 inputs of `sobol_seed_inputs` (all-minimum corner,
//!   three one-cable corners, five Sobol points), every one converges, the run has no failed
//!   point, its certificate holds (no point or seed closer to a target than its solution, by
//!   1e-6 m), and an independent forward cloud (48 Owen-scrambled Sobol points of seed 7, not
//!   the seeds' sequence) beats no row. `summary.json` records the seeding and the resolved
//!   settings.
//! - Defaults: without `seed_count` the sweep takes `default_seed_count` (8 for 3 tendons at
//!   36 rays: the 2^3 vertices the default grid would have had); the grid's settings serialize
//!   without the new keys, so a grid run's resume fingerprint is what it was before them.

use softreach::forward::{ForwardSettings, TensionSet, run_forward};
use softreach::scenario::{Scenario, SeedKind};
use softreach::workspace::certificate::{Promise, closest_point_check};
use softreach::workspace::run::{
    RunOptions, SolverKind, boundary_settings, run_boundary_with, write_boundary_outputs,
};
use softreach::workspace::seeds::{SeedPlan, compute_seed_plan, sobol_seed_inputs};
use std::path::Path;
use std::sync::atomic::AtomicBool;

const TOL: f64 = 1e-6;

fn trunk_small(sobol: Option<Option<usize>>) -> Scenario {
    let mut sc = Scenario::load(Path::new("scenarios/trunk-small.toml")).unwrap();
    sc.spec.rays.n_z = 12;
    sc.spec.rays.n_x = 3;
    if let Some(count) = sobol {
        sc.spec.rays.seeds = Some(SeedKind::Sobol);
        sc.spec.rays.seed_count = count;
    }
    sc
}

#[test]
fn a_sweep_seeded_by_sobol_points_is_certified() {
    let sc = trunk_small(Some(Some(5)));
    let (model, _) = sc.build_model().unwrap();
    let settings = boundary_settings(&sc, &model).unwrap();
    assert_eq!(
        (settings.seeds, settings.seed_count, settings.seed_nd),
        (SeedKind::Sobol, 5, 0)
    );
    assert_eq!(settings.seed_plan(), SeedPlan::Sobol { count: 5 });

    // The seeds themselves: the corners first, then the Sobol points, all in equilibrium.
    let seeds = compute_seed_plan(
        &model,
        settings.seed_plan(),
        sc.newton_settings(),
        2,
        &AtomicBool::new(false),
        false,
    )
    .unwrap();
    let inputs = sobol_seed_inputs(&[0.0; 3], &[100.0; 3], 5).unwrap();
    assert_eq!((seeds.planned, seeds.failed), (9, 0));
    let got: Vec<f64> = seeds
        .points
        .iter()
        .flat_map(|s| s.point.u.clone())
        .collect();
    assert_eq!(got, inputs, "the seeds' inputs, in order");

    let run = run_boundary_with(
        &sc,
        &model,
        settings,
        RunOptions {
            solver: SolverKind::Reduced,
            threads: 2,
            ..RunOptions::default()
        },
        &AtomicBool::new(false),
        |_, _, _| {},
    )
    .unwrap();
    let s = &run.summary;
    assert_eq!(s.counters.failed, 0, "{:?}", s.status_counts);
    assert_eq!(s.seeding.kind, SeedKind::Sobol);
    assert_eq!(
        (s.seeding.count, s.seeding.planned, s.seeding.seeds),
        (5, 9, 9)
    );
    assert!(s.certificate.passes(), "{:?}", s.certificate);
    assert!(s.certificate.worst >= -TOL, "{:?}", s.certificate);

    // An independent cloud beats no row.
    let cloud = run_forward(
        Some(&sc),
        &model,
        &ForwardSettings::new(
            TensionSet::Sobol { count: 48, seed: 7 },
            sc.newton_settings(),
        ),
    )
    .unwrap();
    let cloud: Vec<_> = cloud
        .points
        .iter()
        .filter(|p| p.converged)
        .map(|p| p.p)
        .collect();
    assert_eq!(cloud.len(), 48);
    let promises: Vec<Promise> = run.points.iter().map(Promise::of).collect();
    let check = closest_point_check(&promises, &cloud, TOL);
    assert!(check.passes(), "{check:?}");

    let dir = std::env::temp_dir().join(format!("softreach-sobol-seeds-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    write_boundary_outputs(&dir, &run, model.n_actuators()).unwrap();
    let js: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(js["seeding"]["kind"], "sobol");
    assert_eq!(js["seeding"]["planned"], 9);
    assert_eq!(js["rays"]["seeds"], "sobol");
    assert_eq!(js["rays"]["seed_count"], 5);
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn sobol_seeds_default_to_the_grids_size_and_grid_settings_keep_their_json() {
    let sc = trunk_small(Some(None));
    let (model, _) = sc.build_model().unwrap();
    let sobol = boundary_settings(&sc, &model).unwrap();
    assert_eq!(sobol.seed_count, 8);
    let grid = boundary_settings(&trunk_small(None), &model).unwrap();
    assert_eq!(grid.seed_plan(), SeedPlan::Grid { n_d: 2 });
    let js = serde_json::to_value(&grid).unwrap();
    assert!(
        js.get("seeds").is_none() && js.get("seed_count").is_none(),
        "{js}"
    );
    assert_eq!(js["seed_nd"], 2);
}
