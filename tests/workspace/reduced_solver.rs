//! The reduced-space ray solver: its derivatives against finite differences of independently
//! solved equilibria, its optima against the full-space Ipopt solver and a brute-force grid,
//! and its behaviour on bad input.

use nalgebra::Vector3;
use softreach::nlp::ray::{FullSpaceRaySolver, FullSpaceSettings};
use softreach::nlp::reduced::{ReducedEvaluator, ReducedMethod, ReducedRaySolver, ReducedSettings};
use softreach::nlp::solver::{EquilibriumPoint, Outcome, RayResult, RaySolver};
use softreach::scenario::Scenario;
use softreach::statics::Model;
use softreach::statics::{NewtonSettings, Start, StaticSolver};
use std::path::Path;

/// The model of the scenario file at `path`, relative to the repository root.
fn model_at(path: &str) -> Model {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(path);
    Scenario::load(&path).unwrap().build_model().unwrap().0
}

fn scenario_model(name: &str) -> Model {
    model_at(&format!("scenarios/{name}"))
}

fn tight() -> NewtonSettings {
    NewtonSettings {
        rtol: 1e-12,
        ..NewtonSettings::default()
    }
}

/// Effector position at tensions `u`, solved from rest by the plain static solver.
fn tip(model: &Model, u: &[f64]) -> Vector3<f64> {
    let mut s = StaticSolver::new(model, tight()).unwrap();
    let eq = s.solve(model, u, Start::Rest).unwrap();
    assert!(eq.converged);
    model.effector_position(&eq.q)
}

/// φ(u) = ½ ‖p(u) − v‖².
fn phi(model: &Model, u: &[f64], v: Vector3<f64>) -> f64 {
    0.5 * (tip(model, u) - v).norm_squared()
}

fn check_derivatives(name: &str, u: &[f64], v: Vector3<f64>) {
    let model = scenario_model(name);
    let mut ev = ReducedEvaluator::new(&model, tight()).unwrap();
    assert!(ev.set_base_from_rest(u).unwrap());
    let j = ev.effector_jacobian().unwrap();
    let (g, h) = ev.distance_hessian(v).unwrap();
    let nu = u.len();
    // Central differences of independently solved equilibria, step 1e-4 of the range.
    for k in 0..nu {
        let hk = 1e-4 * model.actuators[k].upper();
        let mut up = u.to_vec();
        let mut um = u.to_vec();
        up[k] += hk;
        um[k] -= hk;
        let dp = (tip(&model, &up) - tip(&model, &um)) / (2.0 * hk);
        let jk = Vector3::new(j[(0, k)], j[(1, k)], j[(2, k)]);
        let err = (dp - jk).norm() / jk.norm().max(1e-12);
        println!("{name}: dp/du_{k} exact {jk:?} fd {dp:?} rel {err:.2e}");
        assert!(err < 1e-6, "{name}: dp/du_{k} relative error {err:e}");
        let dphi = (phi(&model, &up, v) - phi(&model, &um, v)) / (2.0 * hk);
        let err = (dphi - g[k]).abs() / g[k].abs().max(1e-12);
        assert!(
            err < 1e-6,
            "{name}: dphi/du_{k} {} vs fd {dphi}, rel {err:e}",
            g[k]
        );
        // Hessian column: central differences of the exact gradient.
        let mut evp = ReducedEvaluator::new(&model, tight()).unwrap();
        assert!(evp.set_base_from_rest(&up).unwrap());
        let (gp, _) = evp.distance_hessian(v).unwrap();
        let mut evm = ReducedEvaluator::new(&model, tight()).unwrap();
        assert!(evm.set_base_from_rest(&um).unwrap());
        let (gm, _) = evm.distance_hessian(v).unwrap();
        let hmax = h.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for a in 0..nu {
            let fd = (gp[a] - gm[a]) / (2.0 * hk);
            let err = (fd - h[(a, k)]).abs() / hmax;
            println!(
                "{name}: H[{a},{k}] exact {:.9e} fd {fd:.9e} rel {err:.2e}",
                h[(a, k)]
            );
            assert!(err < 1e-5, "{name}: H[{a},{k}] = {} vs fd {fd}", h[(a, k)]);
        }
    }
    // The Gauss-Newton part alone is measurably different: the exact Hessian is not JᵀJ.
    let gn = j.transpose() * &j;
    assert!(
        (&h - &gn).norm() > 1e-3 * h.norm(),
        "second-order term missing?"
    );
}

#[test]
fn reduced_gradient_and_hessian_agree_with_finite_differences() {
    // Neo-Hookean trunk (large deformation, tendons active) and the StVK-free beam.
    check_derivatives(
        "trunk-small.toml",
        &[40.0, 10.0, 0.0],
        Vector3::new(0.25, -0.1, 0.15),
    );
    check_derivatives("beam-small.toml", &[0.8, 1.3], Vector3::new(0.1, 0.3, 0.2));
    // A tendon at its upper bound and one nearly slack, target far away.
    check_derivatives(
        "trunk-small.toml",
        &[100.0, 0.2, 0.0],
        target(30.0, 20.0, Vector3::new(0.0, 0.0, 0.12), 0.4),
    );
}

fn assert_solved<S>(r: &RayResult<S>, model: &Model, what: &str) {
    assert!(
        r.status.is_acceptable(),
        "{what}: {:?} after {} iterations",
        r.status,
        r.iterations
    );
    assert!(r.residual <= 1e-6, "{what}: residual {:e}", r.residual);
    for (k, t) in model.actuators.iter().enumerate() {
        assert!(
            (t.lower()..=t.upper()).contains(&r.u[k]),
            "{what}: u {:?}",
            r.u
        );
    }
    let p = model.effector_position(&r.q);
    assert!((p - r.p_e).norm() < 1e-12);
}

fn target(az: f64, el: f64, center: Vector3<f64>, radius: f64) -> Vector3<f64> {
    let (a, e) = (az.to_radians(), el.to_radians());
    center + Vector3::new(a.cos() * e.cos(), a.sin() * e.cos(), e.sin()) * radius
}

/// Reduced (both methods) and full-space solvers reach the same optima, warm-started along a
/// ring of rays.
#[test]
fn reduced_and_full_space_optima_agree() {
    let _ = env_logger::builder().is_test(true).try_init();
    let model = scenario_model("trunk-small.toml");
    let center = Vector3::new(0.0, 0.0, 0.12);
    let mut full = FullSpaceRaySolver::new(&model, FullSpaceSettings::default()).unwrap();
    let mut pn = ReducedRaySolver::new(&model, ReducedSettings::default()).unwrap();
    let mut ip = ReducedRaySolver::new(
        &model,
        ReducedSettings {
            method: ReducedMethod::Ipopt,
            ..ReducedSettings::default()
        },
    )
    .unwrap();
    let mut warm_pn: Option<EquilibriumPoint> = None;
    let mut warm_ip: Option<EquilibriumPoint> = None;
    let mut warm_full = None;
    for i in 0..12 {
        let v = target(30.0 * i as f64, 20.0, center, 0.4);
        let a = full.solve_ray(v, warm_full.as_ref()).unwrap();
        let b = pn.solve_ray(v, warm_pn.as_ref()).unwrap();
        let c = ip.solve_ray(v, warm_ip.as_ref()).unwrap();
        assert_solved(&a, &model, "full");
        assert_solved(&b, &model, "projected Newton");
        assert_solved(&c, &model, "reduced Ipopt");
        println!(
            "ray {i}: full {} it d {:.9} | PN {} it d {:.9} u {:.3?} | Ipopt-u {} it d {:.9}",
            a.iterations, a.distance, b.iterations, b.distance, b.u, c.iterations, c.distance
        );
        // Same local optimum: distances within 1 µm, tips within 10 µm.
        for (name, r) in [("projected Newton", &b), ("reduced Ipopt", &c)] {
            assert!(
                (r.distance - a.distance).abs() < 1e-6 && (r.p_e - a.p_e).norm() < 1e-5,
                "ray {i}: {name} distance {} tip {:?}, full {} tip {:?}",
                r.distance,
                r.p_e,
                a.distance,
                a.p_e
            );
        }
        warm_full = a.state;
        warm_pn = b.state;
        warm_ip = c.state;
    }
    let c = pn.counters();
    println!("projected Newton: {c:?}");
}

/// The position test (`xtol`) ends a ray where one more Newton step would move the point by
/// less than xtol: along a ring of warm-started rays it saves iterations, and every point stays
/// within a few xtol of the one the gradient test alone reaches (the distance to the target,
/// stationary there, to far less).
#[test]
fn the_position_test_saves_the_last_step_and_not_the_accuracy() {
    let model = scenario_model("trunk-small.toml");
    let center = Vector3::new(0.0, 0.0, 0.12);
    let xtol = ReducedSettings::default().xtol;
    assert!(xtol > 0.0);
    let mut with = ReducedRaySolver::new(&model, ReducedSettings::default()).unwrap();
    let mut without = ReducedRaySolver::new(
        &model,
        ReducedSettings {
            xtol: 0.0,
            ..ReducedSettings::default()
        },
    )
    .unwrap();
    let (mut warm_a, mut warm_b): (Option<EquilibriumPoint>, Option<EquilibriumPoint>) =
        (None, None);
    let (mut its_a, mut its_b) = (0, 0);
    let mut worst: f64 = 0.0;
    for i in 0..24 {
        let v = target(15.0 * i as f64, 20.0, center, 0.4);
        let a = with.solve_ray(v, warm_a.as_ref()).unwrap();
        let b = without.solve_ray(v, warm_b.as_ref()).unwrap();
        assert_solved(&a, &model, "with the position test");
        assert_solved(&b, &model, "gradient test alone");
        let dp = (a.p_e - b.p_e).norm();
        worst = worst.max(dp);
        assert!(dp <= 10.0 * xtol, "ray {i}: points {dp:e} m apart");
        assert!(
            (a.distance - b.distance).abs() <= 1e-9,
            "ray {i}: distances {} and {}",
            a.distance,
            b.distance
        );
        its_a += a.iterations;
        its_b += b.iterations;
        warm_a = a.state;
        warm_b = b.state;
    }
    println!(
        "iterations {its_a} with the position test, {its_b} without; points within {worst:e} m"
    );
    assert!(
        its_a < its_b,
        "{its_a} iterations with the test, {its_b} without"
    );
    assert!(
        with.counters().factorizations < without.counters().factorizations,
        "{:?} against {:?}",
        with.counters(),
        without.counters()
    );
}

#[test]
fn bad_warm_states_are_errors_not_panics() {
    let model = scenario_model("beam-small.toml");
    let mut s = ReducedRaySolver::new(&model, ReducedSettings::default()).unwrap();
    let bad = EquilibriumPoint {
        u: vec![1.0],
        q: vec![0.0; model.n_free],
    };
    assert!(
        s.solve_ray(Vector3::new(0.3, 0.0, 0.0), Some(&bad))
            .is_err()
    );
    let bad = EquilibriumPoint {
        u: vec![1.0, f64::NAN],
        q: vec![0.0; model.n_free],
    };
    assert!(
        s.solve_ray(Vector3::new(0.3, 0.0, 0.0), Some(&bad))
            .is_err()
    );
    let bad = EquilibriumPoint {
        u: vec![1.0, 1.0],
        q: vec![0.0; 3],
    };
    assert!(
        s.solve_ray(Vector3::new(0.3, 0.0, 0.0), Some(&bad))
            .is_err()
    );
    let bad_settings = ReducedSettings {
        gtol: 0.0,
        ..ReducedSettings::default()
    };
    assert!(ReducedRaySolver::new(&model, bad_settings).is_err());
    for xtol in [-1e-7, f64::NAN, f64::INFINITY] {
        let bad = ReducedSettings {
            xtol,
            ..ReducedSettings::default()
        };
        let e = ReducedRaySolver::new(&model, bad)
            .err()
            .expect("bad xtol refused");
        assert!(e.to_string().contains("xtol"), "{e}");
    }
}

/// A trial far from the base that the predictor cannot reach goes to the safeguarded solver;
/// with a seed (anchor) close to it in tension, that solve starts from the seed, finds the same
/// equilibrium as a solve from rest, and costs fewer factorizations than from the base.
#[test]
fn far_trials_start_from_the_closest_anchor() {
    use std::sync::Arc;
    let model = scenario_model("trunk-small.toml");
    let far = [100.0, 100.0, 0.0];
    let near = [90.0, 100.0, 0.0];
    let mut s = StaticSolver::new(&model, NewtonSettings::default()).unwrap();
    let exact = s.solve(&model, &far, Start::Rest).unwrap();
    let seed = s.solve(&model, &near, Start::Rest).unwrap();
    let run = |anchors: Vec<EquilibriumPoint>| {
        let mut ev = ReducedEvaluator::new(&model, NewtonSettings::default()).unwrap();
        ev.set_anchors(Arc::new(anchors));
        assert!(ev.set_base_from_rest(&[0.0, 0.0, 20.0]).unwrap());
        ev.sensitivities().unwrap();
        let before = ev.counters;
        assert!(ev.trial(&far).unwrap(), "no equilibrium at {far:?}");
        let p = ev.trial_effector().unwrap();
        (p, before, ev.counters)
    };
    let (p_base, b0, c0) = run(Vec::new());
    let (p_anchor, b1, c1) = run(vec![EquilibriumPoint {
        u: near.to_vec(),
        q: seed.q.clone(),
    }]);
    assert_eq!(
        c0.fallbacks - b0.fallbacks,
        1,
        "the predictor reached the far point"
    );
    assert_eq!(c0.anchored_fallbacks, 0);
    assert_eq!(c1.anchored_fallbacks - b1.anchored_fallbacks, 1);
    let p_exact = model.effector_position(&exact.q);
    for p in [p_base, p_anchor] {
        assert!((p - p_exact).norm() < 1e-8, "{p:?} vs {p_exact:?}");
    }
    let f0 = c0.fallback_factorizations - b0.fallback_factorizations;
    let f1 = c1.fallback_factorizations - b1.fallback_factorizations;
    println!("fallback factorizations: from the base {f0}, from the anchor {f1}");
    assert!(f1 < f0, "from the anchor {f1}, from the base {f0}");
}

/// A step along an edge of the tension box that plain Newton cannot take from the first-order
/// predictor (its tangent there is indefinite; measured on the default trunk's first great
/// circle, where such steps, about 15 N between rays 5° apart, here 41.29 -> 57.45 N on the
/// second tendon, had sent every one of them to the safeguarded fallback). The trial's Newton
/// mixes chord iterations after each factorization, which takes the step at once: no halves,
/// no fallback, the same equilibrium as a solve from rest, and fewer factorizations than the
/// safeguarded solver from the same base (both printed; 2 against 6 when written).
#[test]
fn a_step_plain_newton_cannot_take_needs_no_fallback() {
    let model = scenario_model("trunk-3-tendons.toml");
    let from = [100.0, 41.29, 0.0];
    let to = [100.0, 57.45, 0.0];
    let mut ev = ReducedEvaluator::new(&model, NewtonSettings::default()).unwrap();
    assert!(ev.set_base_from_rest(&from).unwrap());
    ev.sensitivities().unwrap();
    let before = ev.counters;
    assert!(ev.trial(&to).unwrap(), "no equilibrium at {to:?}");
    let c = ev.counters;
    println!("{:?}", c);
    assert_eq!(c.halves - before.halves, 0, "the step went in halves");
    assert_eq!(
        c.fallbacks - before.fallbacks,
        0,
        "the step went to the fallback"
    );
    let p = ev.trial_effector().unwrap();
    let p_rest = tip(&model, &to);
    assert!((p - p_rest).norm() < 1e-8, "{p:?} vs {p_rest:?}");
    let mut s = StaticSolver::new(&model, NewtonSettings::default()).unwrap();
    let eq = s
        .solve(
            &model,
            &to,
            Start::From {
                q: ev.q(),
                u: ev.u(),
            },
        )
        .unwrap();
    let f_trial = c.factorizations - before.factorizations;
    println!(
        "trial {f_trial} factorizations, safeguarded solver {}",
        eq.factorizations
    );
    assert!(eq.converged);
    assert!(
        (model.effector_position(&eq.q) - p_rest).norm() < 1e-8,
        "the fallback's equilibrium is the same"
    );
    assert!(
        f_trial < eq.factorizations,
        "{f_trial} vs {}",
        eq.factorizations
    );
}

/// Walking along an edge of the tension box (as the sweep's rays do). Without the second-order
/// predictor, the trial's predictor is bent by the curvature of the path seen at the previous
/// base point: the next step of the walk then converges with fewer factorizations than from the
/// straight predictor alone. With it (the default), the second-order Taylor predictor is taken
/// and does at least as well as the bent one. Every way reaches the equilibrium a solve from
/// rest finds.
#[test]
fn a_walk_along_an_edge_bends_its_predictor_with_the_paths_curvature() {
    let model = scenario_model("trunk-3-tendons.toml");
    let (u0, u1, u2) = (
        [100.0, 11.63, 0.0],
        [100.0, 25.91, 0.0],
        [100.0, 40.19, 0.0],
    );
    let p_rest = tip(&model, &u2);
    // With history: u0 -> u1 accepted, then the step to u2 (factorizations, counters).
    let walk = |second_order: bool| {
        let mut ev = ReducedEvaluator::new(&model, NewtonSettings::default()).unwrap();
        ev.set_second_order(second_order);
        assert!(ev.set_base_from_rest(&u0).unwrap());
        ev.sensitivities().unwrap();
        assert!(ev.trial(&u1).unwrap());
        ev.accept();
        ev.sensitivities().unwrap();
        let before = ev.counters;
        assert!(ev.trial(&u2).unwrap());
        let p = ev.trial_effector().unwrap();
        assert!((p - p_rest).norm() < 1e-8, "{p:?} vs {p_rest:?}");
        let c = ev.counters;
        (
            c.factorizations - before.factorizations,
            c.curved - before.curved,
            c.quadratic - before.quadratic,
            ev,
        )
    };
    let (f_curved, curved, quadratic, _) = walk(false);
    assert_eq!((curved, quadratic), (1, 0), "the predictor was not bent");
    let (f_taylor, curved, quadratic, mut ev) = walk(true);
    assert_eq!(
        (curved, quadratic),
        (0, 1),
        "the Taylor predictor was not taken"
    );
    // Without history, first-order only: the base at u1 from rest, the same step.
    let mut fresh = ReducedEvaluator::new(&model, NewtonSettings::default()).unwrap();
    fresh.set_second_order(false);
    assert!(fresh.set_base_from_rest(&u1).unwrap());
    fresh.sensitivities().unwrap();
    let b0 = fresh.counters;
    assert!(fresh.trial(&u2).unwrap());
    let without = fresh.counters;
    let p_without = fresh.trial_effector().unwrap();
    assert!((p_without - p_rest).norm() < 1e-8);
    assert_eq!(without.curved - b0.curved, 0);
    assert_eq!(without.quadratic - b0.quadratic, 0);
    let f_straight = without.factorizations - b0.factorizations;
    println!(
        "factorizations: straight {f_straight}, curved predictor {f_curved}, Taylor predictor {f_taylor}"
    );
    assert!(f_curved < f_straight, "{f_curved} vs {f_straight}");
    assert!(f_taylor <= f_curved, "{f_taylor} vs {f_curved}");
    // A jump off the line is not bent.
    ev.accept();
    ev.sensitivities().unwrap();
    let b = ev.counters;
    assert!(ev.trial(&[90.0, 40.19, 10.0]).unwrap());
    assert_eq!(ev.counters.curved - b.curved, 0);
}

/// The coarse three-chamber trunk (hoop fibres, 9 117 free DOFs), its fibres taking up load
/// over fibre strains from 0 to `transition` (0: sharply).
fn coarse_chambers(transition: f64) -> Model {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("benches/scenarios/pneumatic-3-chambers-coarse.toml");
    let mut scenario = Scenario::load(&path).unwrap();
    let fibres = scenario.spec.material.fibres.as_mut();
    fibres.expect("the coarse trunk has fibres").transition = Some(transition);
    scenario.build_model().unwrap().0
}

/// Ray 9 of the 864-ray sweep of the coarse three-chamber trunk: its optimum (c1 empty, c3
/// full, c2 near 0.03 of its range) is where hoop fibres go slack.
fn kink_ray() -> Vector3<f64> {
    Vector3::new(
        2.795781802376022e-1,
        2.806314308839947e-1,
        2.0216307972845213e-1,
    )
}

#[test]
fn a_minimizer_on_a_kink_of_phi_ends_the_ray_instead_of_cycling() {
    // With fibres that engage sharply φ has a kink at ray 9's optimum: the projected gradient
    // stays near 1e-4 while the steps cross the kink back and forth. Without the flat-φ stop
    // the ray took 100 iterations, and as many again from the cold start.
    let model = coarse_chambers(0.0);
    let v = kink_ray();
    let mut red = ReducedRaySolver::new(&model, ReducedSettings::default()).unwrap();
    let r = red.solve_ray(v, None).unwrap();
    eprintln!(
        "{:?} after {} iterations, u {:?}",
        r.status, r.iterations, r.u
    );
    assert_eq!(
        r.status,
        Outcome::Acceptable,
        "the ray does not meet the kink"
    );
    assert!(r.iterations <= 20, "{} iterations", r.iterations);
    // A minimizer: moving the one free pressure either way, or filling c1 a little, takes
    // the tip farther from v (φ from independent solves from rest).
    let f = |u: &[f64]| phi(&model, u, v);
    let best = f(&r.u);
    let span = model.actuators[1].upper();
    for du in [[0.0, 1e-3, 0.0], [0.0, -1e-3, 0.0], [1e-3, 0.0, 0.0]] {
        let u: Vec<f64> = (0..3)
            .map(|k| (r.u[k] + du[k] * span).clamp(0.0, model.actuators[k].upper()))
            .collect();
        assert!(f(&u) >= best * (1.0 - 1e-9), "{du:?}: {} < {best}", f(&u));
    }
}

#[test]
fn fibres_that_take_up_load_smoothly_leave_no_kink_at_that_ray() {
    // The same ray with the default transition (fibre strains 0 to 0.1 %): φ is twice
    // continuously differentiable, projected Newton converges by its gradient test, in fewer
    // iterations, and the optimum moves by far less than the mesh's error.
    let smooth = model_at("benches/scenarios/pneumatic-3-chambers-coarse.toml");
    let sharp = coarse_chambers(0.0);
    let v = kink_ray();
    let mut red = ReducedRaySolver::new(&smooth, ReducedSettings::default()).unwrap();
    let r = red.solve_ray(v, None).unwrap();
    let mut red0 = ReducedRaySolver::new(&sharp, ReducedSettings::default()).unwrap();
    let r0 = red0.solve_ray(v, None).unwrap();
    eprintln!(
        "smooth: {:?} after {} iterations, u {:?}; sharp: {:?} after {}",
        r.status, r.iterations, r.u, r0.status, r0.iterations
    );
    assert_eq!(r.status, Outcome::Converged);
    assert_eq!(r0.status, Outcome::Acceptable);
    assert!(r.iterations < r0.iterations);
    let d = (tip(&smooth, &r.u) - v).norm();
    let d0 = (tip(&sharp, &r0.u) - v).norm();
    assert!((d - d0).abs() < 1e-4 * d0, "distance {d} against {d0}");
}
