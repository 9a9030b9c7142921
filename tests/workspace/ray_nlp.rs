//! The ray problem (`softreach::nlp::ray`, the paper's eq. 4): exact derivatives, Ipopt solves
//! against a brute-force search, cold and warm starts.
//!
//! Reference: the NLP as defined in `src/nlp/ray.rs` (objective ‖p_E − v‖², equilibrium rows
//! r(q; u) = 0, tension bounds) and, for the solves, the reachable set itself sampled by a
//! tension grid of equilibria from `softreach::statics::StaticSolver`: the optimum can be no
//! farther from v than the best grid point.
//!
//! Meshes and parameters:
//! - derivative checks: beam 0.08 × 0.02 × 0.02 m, 4 × 1 × 1 cells of quadratic tetrahedra (216
//!   free dofs; 2 × 1 × 1 cells, 108 free dofs, for Ipopt's own checker), clamped at
//!   x = 0, E = 1e5 Pa, ν = 0.3, ρ = 1000 kg/m³, gravity, two tendons with u ∈ [0, 2] N and
//!   [0.1, 2] N; evaluated at u = (0.6, 1.3) N, q = equilibrium + a smooth 0.5 mm field,
//!   λ̂ a smooth O(30) field (scaled units), σ = 1, target 0.23 m away.
//! - brute force: `scenarios/beam-small.toml` (540 free dofs, 2 tendons in [0, 2] N), 11 × 11
//!   grid; targets 0.3 m from the rest tip.
//! - cold/warm: `scenarios/trunk-small.toml` (252 free dofs) and `scenarios/trunk-3-tendons.toml`
//!   (12078 free dofs, quadratic tetrahedra), targets on the sphere of radius 0.3 m about (0, 0, 0.1).
//!
//! Tolerances (from measurement): our FD checker with step 1e-5 (scaled units: 1e-8 m, 1e-5 of
//! the tension unit) agrees to max_rel ≤ 1e-7 (measured ≤ 5.5e-9 for both materials; the
//! Hessian entries are O(1–10)); Ipopt's own checker (second order, its default 1e-4 tolerance)
//! flags nothing. Solves: relative equilibrium residual ≤ 1e-6, bounds exact, distance within
//! 1e-9 m of (or below) the best grid point.

use nalgebra::Vector3;
use softreach::nlp::ipopt::{DerivativeTest, IpoptOptions, RawOption, derivative_test_report};
use softreach::nlp::ray::{FullSpaceRaySolver, FullSpaceSettings, RayNlp, RayScaling, RayState};
use softreach::nlp::solver::{RayResult, RaySolver, RayStart};
use softreach::nlp::{Nlp, check_derivatives};
use softreach::scenario::Scenario;
use softreach::statics::Model;
use softreach::statics::{NewtonSettings, Start, StaticSolver};
use std::path::Path;

fn small_beam(material: &str, tendons: bool) -> Model {
    beam(material, tendons, 4)
}

/// The derivative-check beam of the header with `nx` cells along its length.
fn beam(material: &str, tendons: bool, nx: usize) -> Model {
    let tendons = if tendons {
        r#"
[[tendon]]
points = [[0.0, 0.01, 0.017], [0.02, 0.01, 0.017], [0.04, 0.01, 0.017], [0.06, 0.01, 0.017], [0.08, 0.01, 0.017]]
max_tension = 2.0
[[tendon]]
points = [[-0.01, 0.016, 0.01], [0.02, 0.016, 0.01], [0.04, 0.016, 0.01], [0.06, 0.016, 0.01], [0.08, 0.016, 0.01]]
min_tension = 0.1
max_tension = 2.0
"#
    } else {
        ""
    };
    let text = format!(
        r#"
[mesh]
generator = "beam"
size = [0.08, 0.02, 0.02]
cells = [{nx}, 1, 1]
[material]
model = "{material}"
young = 1.0e5
poisson = 0.3
density = 1000.0
[loads]
gravity = [0.0, 0.0, -9.81]
[fixed]
box = [[0.0, 0.0, 0.0], [0.0, 0.02, 0.02]]
{tendons}"#
    );
    Scenario::parse(&text, None)
        .unwrap()
        .build_model()
        .unwrap()
        .0
}

fn scenario_model(name: &str) -> Model {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(name);
    Scenario::load(&path).unwrap().build_model().unwrap().0
}

fn smooth(n: usize, amp: f64, phase: f64) -> Vec<f64> {
    (0..n)
        .map(|i| {
            let t = i as f64 + phase;
            amp * ((1.3 * t).sin() + 0.5 * (0.37 * t + 1.0).cos())
        })
        .collect()
}

/// A target on the sphere of radius 0.3 m about (0, 0, 0.1) (azimuth and elevation in degrees).
fn trunk_target(az: f64, el: f64) -> Vector3<f64> {
    let (a, e) = (az.to_radians(), el.to_radians());
    Vector3::new(0.0, 0.0, 0.1) + Vector3::new(a.cos() * e.cos(), a.sin() * e.cos(), e.sin()) * 0.3
}

/// The derivative-check point of the header, as a scaled NLP point.
fn check_point(model: &Model, nlp: &mut RayNlp<'_>) -> (Vec<f64>, Vec<f64>) {
    let u = [0.6, 1.3];
    let mut statics = StaticSolver::new(model, NewtonSettings::default()).unwrap();
    let eq = statics.solve(model, &u, Start::Rest).unwrap();
    assert!(eq.converged);
    let q: Vec<f64> =
        eq.q.iter()
            .zip(smooth(model.n_free, 5e-4, 0.0))
            .map(|(a, b)| a + b)
            .collect();
    nlp.set_target(model.effector_rest() + Vector3::new(0.05, -0.1, 0.2));
    let mut x = vec![0.0; nlp.n_vars()];
    nlp.scale_into(&u, &q, &mut x);
    (x, smooth(model.n_free, 30.0, 2.0))
}

/// Drops the constraint part of the Hessian (keeps σ ∇²f): what a solver without the
/// third-order terms would use. Used to show the checks can fail.
struct ObjectiveHessianOnly<'a, 'm>(&'a mut RayNlp<'m>);

impl Nlp for ObjectiveHessianOnly<'_, '_> {
    fn n_vars(&self) -> usize {
        self.0.n_vars()
    }
    fn n_cons(&self) -> usize {
        self.0.n_cons()
    }
    fn bounds(&self, a: &mut [f64], b: &mut [f64], c: &mut [f64], d: &mut [f64]) {
        self.0.bounds(a, b, c, d)
    }
    fn initial_point(&self, x: &mut [f64]) {
        self.0.initial_point(x)
    }
    fn objective(&mut self, x: &[f64]) -> Option<f64> {
        self.0.objective(x)
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> bool {
        self.0.gradient(x, g)
    }
    fn constraints(&mut self, x: &[f64], c: &mut [f64]) -> bool {
        self.0.constraints(x, c)
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        self.0.jacobian_structure()
    }
    fn jacobian_values(&mut self, x: &[f64], v: &mut [f64]) -> bool {
        self.0.jacobian_values(x, v)
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        self.0.hessian_structure()
    }
    fn hessian_values(&mut self, x: &[f64], s: f64, l: &[f64], v: &mut [f64]) -> bool {
        let zero = vec![0.0; l.len()];
        self.0.hessian_values(x, s, &zero, v)
    }
}

#[test]
fn exact_jacobian_and_hessian_agree_with_finite_differences() {
    for material in ["neo-hookean", "stvk"] {
        let model = small_beam(material, true);
        let mut nlp = RayNlp::new(&model, RayScaling::for_model(&model)).unwrap();
        let (x, lambda) = check_point(&model, &mut nlp);
        let report = check_derivatives(&mut nlp, &x, &lambda, 1e-5).unwrap();
        assert!(report.passes(1e-7), "{material}: {report:?}");
        // Not vacuous: without the λ terms (third derivatives of the energy, ∇²L_k λ) the
        // Hessian is off by O(1).
        let report =
            check_derivatives(&mut ObjectiveHessianOnly(&mut nlp), &x, &lambda, 1e-5).unwrap();
        assert!(report.hessian.max_rel > 0.1, "{material}: {report:?}");
    }
}

#[test]
fn ipopt_derivative_checker_finds_no_errors() {
    // Two cells, not four: Ipopt 3.11's second-order checker takes time far beyond linear in
    // the number of variables (minutes at 4 x 1 x 1), and two cells still carry every term
    // (both tendons cross an element boundary).
    let model = beam("neo-hookean", true, 2);
    println!("{} free dofs", model.n_free);
    let mut nlp = RayNlp::new(&model, RayScaling::for_model(&model)).unwrap();
    let (x, _) = check_point(&model, &mut nlp);
    let n = x.len();
    nlp.set_start(&x, &vec![0.0; n], &vec![0.0; n], &vec![0.0; model.n_free])
        .unwrap();
    let options = IpoptOptions {
        derivative_test: DerivativeTest::SecondOrder,
        // Ipopt perturbs the point by up to this (scaled units: 0.1 mm, 0.05 of the tension
        // unit) before testing; its default 10 would invert the 20 mm elements.
        raw: vec![("point_perturbation_radius".into(), RawOption::Num(0.1))],
        ..Default::default()
    };
    let report = derivative_test_report(&mut nlp, &options).unwrap();
    assert_eq!(report.errors, 0, "{}", report.text);
    assert!(
        report.text.contains("second derivatives"),
        "{}",
        report.text
    );
}

#[test]
fn invalid_points_are_reported_not_computed() {
    let model = small_beam("neo-hookean", true);
    let mut nlp = RayNlp::new(&model, RayScaling::for_model(&model)).unwrap();
    let (n, m) = (nlp.n_vars(), nlp.n_cons());
    // 0.5 m displacements of 20 mm elements invert some of them.
    let mut x = vec![0.0; n];
    nlp.scale_into(&[0.5, 0.5], &smooth(model.n_free, 0.5, 0.0), &mut x);
    assert!(nlp.objective(&x).is_some());
    assert!(!nlp.constraints(&x, &mut vec![0.0; m]));
    assert!(!nlp.jacobian_values(&x, &mut vec![0.0; nlp.jacobian_structure().len()]));
    let lambda = vec![1.0; m];
    assert!(!nlp.hessian_values(
        &x,
        1.0,
        &lambda,
        &mut vec![0.0; nlp.hessian_structure().len()]
    ));
}

#[test]
fn invalid_setups_are_rejected_with_a_fix() {
    let model = small_beam("neo-hookean", false);
    let e = RayNlp::new(&model, RayScaling::si(0))
        .unwrap_err()
        .to_string();
    assert!(e.contains("at least one actuator"), "{e}");

    let model = small_beam("neo-hookean", true);
    let mut bad = RayScaling::for_model(&model);
    bad.length = 0.0;
    let e = RayNlp::new(&model, bad).unwrap_err().to_string();
    assert!(e.contains("positive and finite"), "{e}");
    let e = RayNlp::new(&model, RayScaling::si(3))
        .unwrap_err()
        .to_string();
    assert!(e.contains("3 input units for 2 actuators"), "{e}");

    let mut nlp = RayNlp::new(&model, RayScaling::for_model(&model)).unwrap();
    let n = nlp.n_vars();
    let e = nlp.set_start(
        &vec![0.0; n - 1],
        &vec![0.0; n],
        &vec![0.0; n],
        &vec![0.0; n - 2],
    );
    assert!(e.unwrap_err().to_string().contains("another model"));
    let mut x = vec![0.0; n];
    x[0] = f64::NAN;
    let e = nlp.set_start(&x, &vec![0.0; n], &vec![0.0; n], &vec![0.0; n - 2]);
    assert!(e.unwrap_err().to_string().contains("non-finite"));
}

fn assert_solved(r: &RayResult<RayState>, model: &Model, what: &str) {
    assert!(
        r.status.is_converged(),
        "{what}: {:?} after {} iterations",
        r.status,
        r.iterations
    );
    assert!(
        r.residual <= 1e-6,
        "{what}: equilibrium residual {:e}",
        r.residual
    );
    for (k, t) in model.actuators.iter().enumerate() {
        assert!(
            (t.lower()..=t.upper()).contains(&r.u[k]),
            "{what}: u[{k}] = {} outside [{}, {}]",
            r.u[k],
            t.lower(),
            t.upper()
        );
    }
    let p = model.effector_position(&r.q);
    assert!((p - r.p_e).norm() < 1e-12 && ((p - r.target).norm() - r.distance).abs() < 1e-12);
}

#[test]
fn beam_small_optimum_is_no_farther_than_the_best_grid_point() {
    let model = scenario_model("beam-small.toml");
    let p0 = model.effector_rest();
    // Reachable set sampled on an 11 x 11 tension grid (warm-started along rows).
    let mut statics = StaticSolver::new(&model, NewtonSettings::default()).unwrap();
    let mut grid = Vec::new();
    for i in 0..=10 {
        let mut prev: Option<(Vec<f64>, Vec<f64>)> = None;
        for j in 0..=10 {
            let u = vec![0.2 * i as f64, 0.2 * j as f64];
            let start = match &prev {
                Some((q, u)) => Start::From { q, u },
                None => Start::Rest,
            };
            let eq = statics.solve(&model, &u, start).unwrap();
            assert!(eq.converged, "grid point {u:?}");
            grid.push(model.effector_position(&eq.q));
            prev = Some((eq.q, u));
        }
    }
    let mut solver = FullSpaceRaySolver::new(&model, FullSpaceSettings::default()).unwrap();
    let dirs = [
        Vector3::new(0.0, 0.0, 1.0),
        Vector3::new(0.0, 1.0, 0.0),
        Vector3::new(0.0, 1.0, 1.0),
        Vector3::new(-1.0, 0.3, 1.0),
        Vector3::new(0.2, 1.0, -0.3),
    ];
    let mut targets: Vec<Vector3<f64>> = dirs.iter().map(|d| p0 + d.normalize() * 0.3).collect();
    // A target whose optimum is interior to the tension box: 0.3 m along the outward normal
    // of the reachable surface at u* = (1.1, 0.7) N (between grid points).
    let u_star = [1.1, 0.7];
    let mut tip = |u: &[f64]| {
        let eq = statics.solve(&model, u, Start::Rest).unwrap();
        model.effector_position(&eq.q)
    };
    let p_star = tip(&u_star);
    let du = 1e-3;
    let d1 = tip(&[u_star[0] + du, u_star[1]]) - tip(&[u_star[0] - du, u_star[1]]);
    let d2 = tip(&[u_star[0], u_star[1] + du]) - tip(&[u_star[0], u_star[1] - du]);
    let mut normal = d1.cross(&d2).normalize();
    if normal.dot(&(p_star - Vector3::new(0.0, 0.005, 0.005))) < 0.0 {
        normal = -normal;
    }
    targets.push(p_star + normal * 0.3);
    for (i, v) in targets.into_iter().enumerate() {
        let r = solver.solve_ray(v, None).unwrap();
        assert_solved(&r, &model, &format!("target {v:?}"));
        let best = grid
            .iter()
            .map(|p| (p - v).norm())
            .fold(f64::INFINITY, f64::min);
        println!(
            "beam-small {v:?}: {} iterations ({:?}), distance {:.9} m, best grid {best:.9} m, u {:.4?}",
            r.iterations, r.wall_time, r.distance, r.u
        );
        assert!(
            r.distance <= best + 1e-9,
            "target {v:?}: optimum {:.9} m, best grid point {best:.9} m",
            r.distance
        );
        if i == dirs.len() {
            let off = ((r.u[0] - u_star[0]).powi(2) + (r.u[1] - u_star[1]).powi(2)).sqrt();
            assert!(
                off < 1e-3,
                "interior optimum at {:?}, expected {u_star:?}",
                r.u
            );
            assert!(r.distance < best, "{} vs grid {best}", r.distance);
        }
    }
}

#[test]
fn warm_start_from_the_neighbour_ray_takes_fewer_iterations_than_cold() {
    let model = scenario_model("trunk-small.toml");
    let mut solver = FullSpaceRaySolver::new(&model, FullSpaceSettings::default()).unwrap();
    let first = solver.solve_ray(trunk_target(0.0, 0.0), None).unwrap();
    assert_solved(&first, &model, "first ray");
    assert_eq!(first.start, RayStart::Cold);
    let v = trunk_target(20.0, 0.0);
    let cold = solver.solve_ray(v, None).unwrap();
    assert_solved(&cold, &model, "neighbour, cold");
    let warm = solver.solve_ray(v, first.state.as_ref()).unwrap();
    assert_solved(&warm, &model, "neighbour, warm");
    assert_eq!(warm.start, RayStart::Warm);
    println!(
        "trunk-small neighbour ray: cold {} iterations ({:?}), warm {} ({:?})",
        cold.iterations, cold.wall_time, warm.iterations, warm.wall_time
    );
    assert!(
        warm.iterations < cold.iterations,
        "warm {} vs cold {}",
        warm.iterations,
        cold.iterations
    );
    assert!(
        (warm.distance - cold.distance).abs() < 1e-7,
        "{} vs {}",
        warm.distance,
        cold.distance
    );
}

#[test]
#[ignore = "long: the full-space solver on the 12078-dof default trunk, cold and warm"]
fn converges_cold_and_warm_on_the_default_trunk() {
    let model = scenario_model("trunk-3-tendons.toml");
    assert_eq!(model.n_free, 12078);
    let mut solver = FullSpaceRaySolver::new(&model, FullSpaceSettings::default()).unwrap();
    let cold = solver.solve_ray(trunk_target(0.0, 0.0), None).unwrap();
    assert_solved(&cold, &model, "cold");
    let warm = solver
        .solve_ray(trunk_target(15.0, 0.0), cold.state.as_ref())
        .unwrap();
    assert_solved(&warm, &model, "warm");
    assert_eq!(warm.start, RayStart::Warm);
    println!(
        "trunk-3-tendons: cold {} iterations ({:?}), warm neighbour {} ({:?})",
        cold.iterations, cold.wall_time, warm.iterations, warm.wall_time
    );
}

/// Per-ray iterations and times, cold and warm, and the SI-units comparison quoted in the
/// report:
/// `cargo test --release --test workspace -- --ignored --nocapture ray_nlp::report_ray_timings`.
#[test]
#[ignore]
fn report_ray_timings() {
    for name in ["trunk-small.toml", "trunk-3-tendons.toml"] {
        let model = scenario_model(name);
        println!("{name}: {} free dofs", model.n_free);
        let mut solver = FullSpaceRaySolver::new(&model, FullSpaceSettings::default()).unwrap();
        let mut prev = None;
        for (az, el) in [
            (0.0, 0.0),
            (30.0, 0.0),
            (60.0, 0.0),
            (90.0, 0.0),
            (120.0, 0.0),
            (90.0, 30.0),
        ] {
            let v = trunk_target(az, el);
            let cold = solver.solve_ray(v, None).unwrap();
            let warm = prev.as_ref().map(|s| solver.solve_ray(v, Some(s)).unwrap());
            let w = warm
                .as_ref()
                .map_or("-".to_string(), |w: &RayResult<RayState>| {
                    format!(
                        "{:?} {} it {:.2} s ({:?})",
                        w.status,
                        w.iterations,
                        w.wall_time.as_secs_f64(),
                        w.start
                    )
                });
            println!(
                "  az {az:5.1} el {el:4.1}: cold {:?} {} it {:.2} s, dist {:.9} m, u {:.3?} | warm {w}",
                cold.status,
                cold.iterations,
                cold.wall_time.as_secs_f64(),
                cold.distance,
                cold.u
            );
            prev = cold.state.clone();
        }
        // Scaling: the same rays posed in metres and newtons.
        let settings = FullSpaceSettings {
            scaling: Some(RayScaling::si(model.n_actuators())),
            ..Default::default()
        };
        let mut si = FullSpaceRaySolver::new(&model, settings).unwrap();
        for (az, el) in [(0.0, 0.0), (60.0, 0.0), (90.0, 30.0)] {
            let v = trunk_target(az, el);
            let a = solver.solve_ray(v, None).unwrap();
            let b = si.solve_ray(v, None).unwrap();
            println!(
                "  scaling az {az}: scaled {:?} {} it, residual {:.1e} | SI {:?} {} it, residual {:.1e}, \
                 distance SI − scaled {:+.3e} m, max |Δu| {:.2e} N",
                a.status,
                a.iterations,
                a.residual,
                b.status,
                b.iterations,
                b.residual,
                b.distance - a.distance,
                a.u.iter()
                    .zip(&b.u)
                    .map(|(x, y)| (x - y).abs())
                    .fold(0.0, f64::max)
            );
        }
    }
}
