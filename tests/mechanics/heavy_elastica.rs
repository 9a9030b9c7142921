//! A heavy cantilever sagging far under its own weight, against the heavy elastica; the hybrid
//! tangent with 100 iterations (what `sofa-trunk-soft.toml` sets) reaches it from rest in one
//! load step, and the default solver reaches the same equilibrium.
//!
//! Reference: the inextensible Euler–Bernoulli elastica under its own distributed weight
//! (Frisch-Fay, *Flexible Bars*, 1962). With `θ(s)` the slope below the
//! horizontal at arc length `s`, weight `w = ρ g A` per length and bending stiffness `EI`, the
//! bending moment `M(s) = ∫_s^L w (x(σ) − x(s)) dσ` gives
//! `EI θ'' = −w (L − s) cos θ`, `θ(0) = 0` (clamped), `θ'(L) = 0` (free end).
//! It is integrated here by RK4 (4000 steps) and shooting on `θ'(0)` (a scan and bisection), written for
//! this test; nothing of the finite-element code is used. The tip is `x(L) = ∫ cos θ`,
//! `z(L) = −∫ sin θ`.
//!
//! Mesh: beam generator, L × h × h = 0.2 × 0.01 × 0.01 m (L/h = 20), 20 × 2 × 2 cells (6 tets
//! per hex), quadratic tetrahedra (the default). BCs: the x = 0 face clamped. Load: gravity
//! along −z. Material: neo-Hookean, E = 1 MPa, ν = 0 (no anticlastic or Poisson stiffening of
//! the clamp), ρ = 1000 kg/m³: `w L³ / EI = 9.42`, a sag of about 0.6 L.
//! A second case, five times softer (`w L³ / EI = 47.1`), hangs nearly vertical.
//! Tolerance: the tip (the centre of the x = L face, the effector) within 1.5 % of L of the
//! elastica's, in x and z. Measured: 0.07 % and 0.21 % of L; 0.20 % and 0.72 % for the
//! softer beam; the mesh convergence of both is in docs/benchmarks.md.

use softreach::scenario::Scenario;
use softreach::statics::{NewtonSettings, Start, StaticSolver, TangentMode};

const L: f64 = 0.2;
const H: f64 = 0.01;
const E: f64 = 1.0e6;
const RHO: f64 = 1000.0;
const G: f64 = 9.81;

/// The elastica's tip (x, z) for load parameter `k = w / EI` (1/m³), by shooting.
fn elastica_tip(k: f64) -> (f64, f64) {
    let n = 4000;
    let h = L / n as f64;
    // State (θ, θ', x, z) along s; returns the end state.
    let integrate = |kappa0: f64| {
        let f = |s: f64, y: [f64; 4]| [y[1], -k * (L - s) * y[0].cos(), y[0].cos(), -y[0].sin()];
        let mut y = [0.0, kappa0, 0.0, 0.0];
        let mut theta_max = 0.0f64;
        for i in 0..n {
            let s = i as f64 * h;
            let add = |y: [f64; 4], d: [f64; 4], c: f64| {
                [
                    y[0] + c * d[0],
                    y[1] + c * d[1],
                    y[2] + c * d[2],
                    y[3] + c * d[3],
                ]
            };
            let k1 = f(s, y);
            let k2 = f(s + h / 2.0, add(y, k1, h / 2.0));
            let k3 = f(s + h / 2.0, add(y, k2, h / 2.0));
            let k4 = f(s + h, add(y, k3, h));
            for j in 0..4 {
                y[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
            }
            theta_max = theta_max.max(y[0].abs());
        }
        (y, theta_max)
    };
    let max_slope = |kappa0: f64| integrate(kappa0).1;
    let integrate = |kappa0: f64| integrate(kappa0).0;
    // θ'(L) as a function of θ'(0) can have several roots under heavy loads (the others
    // curl past the vertical, θ > π/2, and are not the hanging cantilever). Scan θ'(0) over
    // (0, 1.01 k L² / 2] (the moment at the clamp of the straight beam bounds it), bisect each
    // sign change from the top down, and keep the first root whose slope stays within π/2.
    let top = k * L * L / 2.0 * 1.01;
    let steps = 400;
    let mut found = None;
    for j in (1..=steps).rev() {
        let (mut lo, mut hi) = (
            top * (j - 1) as f64 / steps as f64,
            top * j as f64 / steps as f64,
        );
        if (integrate(lo)[1] < 0.0) == (integrate(hi)[1] < 0.0) {
            continue;
        }
        let increasing = integrate(hi)[1] > 0.0;
        for _ in 0..80 {
            let m = 0.5 * (lo + hi);
            if (integrate(m)[1] < 0.0) == increasing {
                lo = m;
            } else {
                hi = m;
            }
        }
        let kappa0 = 0.5 * (lo + hi);
        if max_slope(kappa0) <= std::f64::consts::FRAC_PI_2 {
            found = Some(kappa0);
            break;
        }
    }
    let y = integrate(found.expect("a hanging solution"));
    (y[2], y[3])
}

fn scenario(young: f64) -> Scenario {
    let src = format!(
        r#"
[mesh]
generator = "beam"
size = [{L}, {H}, {H}]
cells = [20, 2, 2]

[material]
model = "neo-hookean"
young = {young}
poisson = 0.0
density = {RHO}

[loads]
gravity = [0.0, 0.0, -{G}]

[fixed]
box = [[0.0, 0.0, 0.0], [0.0, {H}, {H}]]

[solver]
coarse_start = false

[effector]
point = [{L}, {h2}, {h2}]

[[tendon]]
points = [[0.0, {h2}, {h2}], [{L}, {h2}, {h2}]]
max_tension = 1.0
"#,
        h2 = H / 2.0
    );
    Scenario::parse(&src, None).expect("scenario")
}

#[test]
fn elastica_reference_reproduces_the_small_sag_limit() {
    // Small load: the linear cantilever under uniform load sags w L⁴ / (8 EI).
    let k = 1e-3;
    let (_, z) = elastica_tip(k);
    let linear = k * L.powi(4) / 8.0;
    assert!((-z - linear).abs() < 1e-6 * linear, "{z} vs {linear}");
}

#[test]
fn heavy_cantilever_sags_as_the_heavy_elastica_from_rest_in_one_load_step() {
    check(E, 0.5);
}

#[test]
fn a_cantilever_five_times_softer_hangs_nearly_vertical_as_the_elastica() {
    check(E / 5.0, 0.85);
}

fn check(young: f64, min_sag: f64) {
    let sc = scenario(young);
    let (model, _) = sc.build_model().expect("model");
    let i = H.powi(4) / 12.0;
    let k = RHO * G * H * H / (young * i);
    let (xe, ze) = elastica_tip(k);
    assert!(-ze > min_sag * L, "a large sag: {ze}");
    let hybrid = NewtonSettings {
        tangent: TangentMode::Hybrid,
        max_iterations: 100,
        ..NewtonSettings::default()
    };
    let mut solver = StaticSolver::new(&model, hybrid).unwrap();
    let eq = solver
        .solve(&model, &[0.0], Start::Rest)
        .expect("equilibrium");
    assert!(eq.converged);
    assert_eq!(eq.load_steps, 1, "no load stepping: {eq:?}");
    let p = model.effector_position(&eq.q);
    let (xf, zf) = (p.x, p.z - H / 2.0);
    eprintln!(
        "heavy elastica w L^3/EI = {:.2}: FEM tip ({xf:.5}, {zf:.5}) m, elastica ({xe:.5}, {ze:.5}) m, {} iterations",
        k * L.powi(3),
        eq.iterations
    );
    assert!((xf - xe).abs() < 0.015 * L, "x: {xf} vs {xe}");
    assert!((zf - ze).abs() < 0.015 * L, "z: {zf} vs {ze}");

    // The default solver (shifted Newton, 30 iterations per load step) reaches the same
    // equilibrium.
    let before = NewtonSettings::default();
    let mut old = StaticSolver::new(&model, before).unwrap();
    let eq_old = old.solve(&model, &[0.0], Start::Rest).expect("equilibrium");
    eprintln!(
        "before: {} iterations in {} load steps; now {} in {}",
        eq_old.iterations, eq_old.load_steps, eq.iterations, eq.load_steps
    );
    let q_diff =
        eq.q.iter()
            .zip(&eq_old.q)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
    assert!(q_diff < 1e-6, "the same equilibrium: {q_diff}");
}
