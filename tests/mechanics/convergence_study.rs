//! The mesh convergence study (`softreach::convergence`, `softreach converge`) on a cantilever
//! whose answer is known: its estimate of the converged tip deflection against beam theory,
//! and its verdicts on a converged and on a locking mesh.
//!
//! Reference: Timoshenko & Gere, *Mechanics of Materials*: a cantilever's tip deflection under
//! a tip load, `δ = P L³ / (3 E I) + P L / (κ G A)` with κ = 5/6 (Cowper 1966, a rectangle at
//! ν = 0). Beam L × h × h = 1.0 × 0.1 × 0.1 m, clamped at x = 0, P = 1 N along −z spread over
//! the end face, linear material E = 1 MPa, ν = 0: δ = 40.0 + 0.24 = 40.24 mm.
//! The effector is the end face's centre (not the load-weighted mean of the face that
//! `cantilever_beam_theory` compares; at L/h = 10 the two differ by less than 0.01 %).
//!
//! Measured (commit of this test): quadratic tetrahedra on 10 × 1 × 1 cells and two uniform
//! refinements give 40.1739, 40.2278 and 40.2324 mm, observed order 3.43, estimate
//! 40.2329 mm (0.018 % below theory), and level 0's error is estimated at 0.152 % (0.165 %
//! against theory). Linear tetrahedra on the same cells lock (10.04, 22.31, 33.21 mm) and the
//! study calls the mesh not converged. Tolerances: the estimate within 0.1 % of theory, the
//! order above 2, level 0's estimated error within 0.05 points of its error against theory.

use crate::common::beam::Beam;
use softreach::convergence::{self, Estimate, Verdict};
use softreach::scenario::Scenario;

const THEORY: f64 = 0.040 + 1.0 / (5.0 / 6.0 * 0.5e6 * 0.01);

fn beam(order: usize) -> Scenario {
    let b = Beam {
        order,
        l: 1.0,
        h: 0.1,
        cells: [10, 1, 1],
        material: "linear",
        young: 1e6,
        poisson: 0.0,
    };
    Scenario::parse(&(b.text() + &b.tip_load(1.0)), None).unwrap()
}

#[test]
fn the_study_estimates_a_cantilevers_deflection_and_its_error() {
    let sc = beam(2);
    let (model, _) = sc.build_model().unwrap();
    let inputs = convergence::default_inputs(&model);
    assert_eq!(
        inputs,
        vec![Vec::<f64>::new()],
        "no actuators: one input, the loads"
    );
    let mut events = 0;
    let study = convergence::run(&sc, &inputs, 3, &mut |_| events += 1).unwrap();
    assert_eq!(events, 9, "three builds, three built, three solves");
    assert_eq!(study.levels.len(), 3);
    assert!(!study.interrupted);
    let tets: Vec<usize> = study.levels.iter().map(|l| l.tetrahedra).collect();
    assert_eq!(tets, [60, 480, 3840]);
    let Estimate::Extrapolated {
        order,
        displacement,
        errors,
    } = study.estimate(0)
    else {
        panic!("{:?}", study.estimate(0))
    };
    let delta = -displacement.z;
    eprintln!(
        "order {order:.2}, estimate {:.4} mm (theory {:.4}), errors {errors:?}",
        1e3 * delta,
        1e3 * THEORY
    );
    assert!(order > 2.0, "order {order}");
    assert!(
        (delta / THEORY - 1.0).abs() < 1e-3,
        "{delta} against {THEORY}"
    );
    let d0 = study.displacements(0)[0].unwrap();
    let true_error = (d0.norm() - THEORY).abs() / THEORY;
    assert!(
        (errors[0] - true_error).abs() < 5e-4,
        "estimated {} against {true_error}",
        errors[0]
    );
    assert!(errors[0] > errors[1] && errors[1] > errors[2]);
    match study.verdict(0.01) {
        Verdict::Within { error } => assert_eq!(error, errors[0]),
        v => panic!("{v:?}"),
    }
    // The same levels at a tolerance below level 0's error.
    assert!(matches!(
        study.verdict(1e-3),
        Verdict::Outside { input: 0, .. }
    ));
}

#[test]
fn the_study_finds_a_locking_mesh_not_converged() {
    let sc = beam(1);
    let study = convergence::run(&sc, &[vec![]], 2, &mut |_| {}).unwrap();
    match study.estimate(0) {
        // 10.04 then 22.31 mm: more than half of the finer deflection.
        Estimate::LowerBound { change } => assert!(change > 0.5, "{change}"),
        e => panic!("{e:?}"),
    }
    assert!(matches!(study.verdict(0.01), Verdict::Outside { .. }));
}

#[test]
fn the_study_refuses_what_it_cannot_do() {
    let sc = beam(2);
    let err = |r: softreach::Result<convergence::Study>| r.unwrap_err().to_string();
    let e = err(convergence::run(&sc, &[vec![]], 1, &mut |_| {}));
    assert!(e.contains("at least 2 levels"), "{e}");
    let e = err(convergence::run(&sc, &[vec![]], 5, &mut |_| {}));
    assert!(e.contains("[mesh] refine"), "{e}");
    let e = err(convergence::run(&sc, &[vec![1.0]], 2, &mut |_| {}));
    assert!(
        e.contains("input 1 has 1 values but the scenario has 0 actuators"),
        "{e}"
    );
    let e = err(convergence::run(&sc, &[], 2, &mut |_| {}));
    assert!(e.contains("at least one input"), "{e}");
}
