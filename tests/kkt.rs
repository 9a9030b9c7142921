//! The structured KKT solver (`softreach::nlp::ipopt::kkt`) inside Ipopt, against Ipopt's own
//! MUMPS on the same ray problems: same optima, same iterations, with Ipopt's row scaling too,
//! and MUMPS still factorizes what the structured solver hands back.
//!
//! One test function in a test program of its own: the hook's counters and its hand-back switch
//! are process-wide, so the checks run in sequence and no other test may solve in the same
//! process meanwhile (the other test programs, `tests/workspace` above all, solve ray problems
//! in parallel threads).

use nalgebra::Vector3;
use softreach::nlp::ipopt::RawOption;
use softreach::nlp::ipopt::kkt::{self, KktCounters, KktSolver};
use softreach::nlp::ray::{FullSpaceRaySolver, FullSpaceSettings, RayState};
use softreach::nlp::solver::{RayResult, RaySolver};
use softreach::scenario::Scenario;
use softreach::statics::Model;
use std::path::Path;

fn scenario_model(name: &str) -> Model {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(name);
    Scenario::load(&path).unwrap().build_model().unwrap().0
}

fn target(az: f64, el: f64, center: Vector3<f64>, radius: f64) -> Vector3<f64> {
    let (a, e) = (az.to_radians(), el.to_radians());
    center + Vector3::new(a.cos() * e.cos(), a.sin() * e.cos(), e.sin()) * radius
}

/// Solves a warm-chained ring of 12 rays; returns the results and what the hook counted.
fn ring(model: &Model, settings: FullSpaceSettings) -> (Vec<RayResult<RayState>>, KktCounters) {
    let mut solver = FullSpaceRaySolver::new(model, settings).unwrap();
    let before = kkt::counters();
    let mut warm = None;
    let mut out = Vec::new();
    for i in 0..12 {
        let v = target(30.0 * i as f64, 20.0, Vector3::new(0.0, 0.0, 0.12), 0.4);
        let r = solver.solve_ray(v, warm.as_ref()).unwrap();
        assert!(r.status.is_acceptable(), "ray {i}: {}", r.status.as_str());
        assert!(r.residual < 1e-6, "ray {i}: residual {:e}", r.residual);
        warm = r.state.clone();
        out.push(r);
    }
    (out, kkt::counters().since(&before))
}

fn settings(kkt: KktSolver) -> FullSpaceSettings {
    FullSpaceSettings {
        kkt,
        ..FullSpaceSettings::default()
    }
}

#[test]
#[ignore = "long: five warm-chained rings of 12 full-space rays on trunk-small"]
fn structured_kkt_reproduces_mumps_and_hands_back_what_it_cannot_do() {
    let _ = env_logger::builder().is_test(true).try_init();
    assert!(
        kkt::active(),
        "this test binary must export dmumps_c (build.rs); otherwise MUMPS factorizes everything"
    );
    let model = scenario_model("trunk-small.toml");

    let (mumps, c_mumps) = ring(&model, settings(KktSolver::Mumps));
    assert_eq!(
        c_mumps,
        KktCounters::default(),
        "--kkt mumps must not touch the hook"
    );

    let (structured, c) = ring(&model, settings(KktSolver::Structured));
    println!("structured: {c:?}");
    let iterations: usize = structured.iter().map(|r| r.iterations).sum();
    assert!(
        c.structured as usize >= iterations,
        "at least one structured factorization per iteration ({c:?}, {iterations} iterations)"
    );
    assert!(c.fallback * 10 <= c.structured, "few fallbacks: {c:?}");
    assert!(c.solves >= c.structured);
    assert_eq!(c.declined, 0);
    for (i, (a, b)) in structured.iter().zip(&mumps).enumerate() {
        println!(
            "ray {i}: structured {} it, MUMPS {} it, |Δp| {:.2e} m",
            a.iterations,
            b.iterations,
            (a.p_e - b.p_e).norm()
        );
        assert!((a.p_e - b.p_e).norm() < 1e-8, "ray {i}: tips differ");
        assert!(
            (a.distance - b.distance).abs() < 1e-9,
            "ray {i}: distances differ"
        );
    }
    // Rounding differs, so a long solve may take a few iterations more or less; in total the
    // same work.
    let it_mumps: usize = mumps.iter().map(|r| r.iterations).sum();
    println!("iterations: structured {iterations}, MUMPS {it_mumps}");
    assert!(iterations.abs_diff(it_mumps) * 5 <= it_mumps, "iterations");

    // Ipopt's per-row scaling (forced on here: trunk-small's rows are below the default
    // threshold) divides the equality rows: the q block is D K, the solver recovers D, and the
    // optima are MUMPS's under the same scaling.
    let row_scaled = |kkt| {
        let mut s = settings(kkt);
        s.ipopt
            .raw
            .push(("nlp_scaling_max_gradient".into(), RawOption::Num(1.0)));
        s
    };
    let (scaled, c) = ring(&model, row_scaled(KktSolver::Structured));
    println!("row-scaled: {c:?}");
    assert!(c.structured > 0 && c.fallback * 10 <= c.structured, "{c:?}");
    let (reference, _) = ring(&model, row_scaled(KktSolver::Mumps));
    for (i, (a, b)) in scaled.iter().zip(&reference).enumerate() {
        assert!((a.p_e - b.p_e).norm() < 1e-8, "ray {i}: tips differ");
    }

    // The hand-back path: every factorization goes to MUMPS (its analysis on first use), with
    // exactly MUMPS's iterates.
    kkt::hand_back_all(true);
    let (handed, c) = ring(&model, settings(KktSolver::Structured));
    kkt::hand_back_all(false);
    println!("handed back: {c:?}");
    assert!(
        c.fallback > 0 && c.structured == 0 && c.solves == 0,
        "{c:?}"
    );
    for (i, (a, b)) in handed.iter().zip(&mumps).enumerate() {
        assert_eq!(
            a.iterations, b.iterations,
            "ray {i}: MUMPS did the same work"
        );
        assert!((a.p_e - b.p_e).norm() < 1e-12, "ray {i}: tips differ");
    }
}
