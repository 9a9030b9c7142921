//! The multi-section trunks (`scenarios/trunk-2-sections.toml`, `trunk-3-sections.toml`)
//! against the one-section trunk they extend.
//!
//! - Their first three tendons are `trunk-3-tendons.toml`'s, routed the same, on the same mesh:
//!   with the others slack each robot is that trunk, so its equilibria at u = (t1, t2, t3, 0..)
//!   are the trunk's at (t1, t2, t3), to the solver's tolerance: the tips agree to 1e-9 m
//!   (measured 2.9e-15 and 2.5e-15 m).
//! - Each is mirror-symmetric about y = 0 with the tendon map the scenario's header states.
//! - A short tendon's tension moves the tip less than the same tension on the tip tendon at
//!   the opposite angle, and towards its own side (measured 51.6 mm for t5 against 97.6 mm
//!   for t1, 100 N each).

use softreach::fem::symmetry::symmetries;
use softreach::scenario::Scenario;
use softreach::statics::{Model, NewtonSettings, Start, StaticSolver};
use std::path::Path;

fn model(name: &str) -> Model {
    Scenario::load(Path::new(&format!("scenarios/{name}.toml")))
        .unwrap()
        .build_model()
        .unwrap()
        .0
}

fn tip(model: &Model, u: &[f64]) -> nalgebra::Vector3<f64> {
    let mut solver = StaticSolver::new(model, NewtonSettings::default()).unwrap();
    let eq = solver.solve(model, u, Start::Rest).unwrap();
    assert!(eq.converged);
    model.effector_position(&eq.q)
}

#[test]
fn with_the_other_sections_slack_each_is_the_three_tendon_trunk() {
    let trunk = model("trunk-3-tendons");
    let u3 = [60.0, 0.0, 25.0];
    let p3 = tip(&trunk, &u3);
    for (name, n) in [("trunk-2-sections", 6), ("trunk-3-sections", 9)] {
        let m = model(name);
        assert_eq!(m.n_actuators(), n, "{name}");
        assert_eq!(m.n_free, trunk.n_free, "{name}: same mesh");
        let mut u = vec![0.0; n];
        u[..3].copy_from_slice(&u3);
        let p = tip(&m, &u);
        let d = (p - p3).norm();
        println!("{name}: tip at u = (60, 0, 25, 0...) N differs from the trunk's by {d:.2e} m");
        assert!(d < 1e-9, "{name}: {d:e} m");
    }
}

#[test]
fn the_multi_section_trunks_are_mirror_symmetric() {
    for (name, map) in [
        ("trunk-2-sections", vec![0, 2, 1, 5, 4, 3]),
        ("trunk-3-sections", vec![0, 2, 1, 5, 4, 3, 6, 8, 7]),
    ] {
        let m = model(name);
        let s = symmetries(&m);
        assert_eq!(s.len(), 1, "{name}: {s:?}");
        assert_eq!(s[0].plane(), "y = 0");
        assert_eq!(s[0].actuators, map, "{name}");
    }
}

#[test]
fn a_short_tendon_bends_the_tip_less_and_to_its_side() {
    let m = model("trunk-2-sections");
    let rest = m.effector_position(&vec![0.0; m.n_free]);
    // t5 (180°, to mid-length) alone pulls the tip towards −x, in the mirror plane.
    let mut u = vec![0.0; 6];
    u[4] = 100.0;
    let short = tip(&m, &u) - rest;
    assert!(short.x < -1e-3 && short.y.abs() < 1e-9, "{short:?}");
    // The full-length tendon at 0° with the same tension moves the tip further.
    let mut u = vec![0.0; 6];
    u[0] = 100.0;
    let long = tip(&m, &u) - rest;
    assert!(long.x > 0.0);
    println!(
        "tip moved {:.1} mm by t5 (to mid-length), {:.1} mm by t1 (to the tip)",
        1e3 * short.norm(),
        1e3 * long.norm()
    );
    assert!(short.norm() < long.norm());
}

/// `scenarios/sofa-trunk-8-cables.toml` is `sofa-trunk-soft.toml` with the tutorial's four
/// short cables added: the same mesh, material, loads and long cables, so with the short
/// cables slack its equilibria are the soft trunk's (tips within 1e-9 m); each short cable runs
/// through its long cable's pulled end and first 10 guide points, and pulls the tip less than
/// its long cable at the same tension.
#[test]
fn the_eight_cable_sofa_trunk_is_the_soft_trunk_with_short_cables() {
    // The soft trunk's own solver settings (hybrid tangent, 100 iterations per load step).
    let load = |name: &str| {
        let sc = Scenario::load(Path::new(&format!("scenarios/{name}.toml"))).unwrap();
        let m = sc.build_model().unwrap().0;
        (m, sc.newton_settings())
    };
    let tip = |(m, s): &(Model, NewtonSettings), u: &[f64]| {
        let mut solver = StaticSolver::new(m, s.clone()).unwrap();
        let eq = solver.solve(m, u, Start::Rest).unwrap();
        assert!(eq.converged, "{u:?}");
        m.effector_position(&eq.q)
    };
    let soft = load("sofa-trunk-soft");
    let eight = load("sofa-trunk-8-cables");
    assert_eq!(eight.0.n_actuators(), 8);
    assert_eq!(eight.0.n_free, soft.0.n_free, "same mesh and supports");
    let u4 = [0.15, 0.0, 0.0, 0.1];
    let p4 = tip(&soft, &u4);
    let mut u = vec![0.0; 8];
    u[..4].copy_from_slice(&u4);
    let d = (tip(&eight, &u) - p4).norm();
    println!("short cables slack: tips differ by {d:.2e} m");
    assert!(d < 1e-9, "{d:e} m");
    let rest = tip(&eight, &[0.0; 8]);
    // c90 (long) and c90s (short) alone at the same tension.
    let mut long = vec![0.0; 8];
    long[0] = 0.1;
    let mut short = vec![0.0; 8];
    short[4] = 0.1;
    let dl = (tip(&eight, &long) - rest).norm();
    let ds = (tip(&eight, &short) - rest).norm();
    println!(
        "0.1 N moves the tip {:.1} mm on c90, {:.1} mm on c90s",
        dl * 1e3,
        ds * 1e3
    );
    assert!(ds > 1e-3 && ds < dl, "short {ds:e} m, long {dl:e} m");
    let names: Vec<&str> = eight.0.actuators.iter().map(|a| a.name()).collect();
    assert_eq!(
        names,
        ["c90", "c180", "c270", "c0", "c90s", "c180s", "c270s", "c0s"]
    );
}
