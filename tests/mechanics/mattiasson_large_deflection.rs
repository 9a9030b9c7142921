//! Large-deflection cantilever under a dead tip load against Mattiasson's elastica solution.
//!
//! Reference: K. Mattiasson, "Numerical results from large deflection beam and frame problems
//! analysed by means of elliptic integrals", Int. J. Numer. Meth. Eng. 17 (1981) 145–153,
//! Table 1: for a cantilever with a vertical dead tip load, at P L² / EI = 1, 2, 5 the tip
//! deflection is v/L = 0.30172, 0.49346, 0.71379 and the tip's horizontal shortening
//! (L − x)/L = 0.05643, 0.16064, 0.38763.
//!
//! Discretization stiffness: P1 tetrahedra lock in bending, so the mesh is stiffer than EI. The
//! test calibrates `EI_eff = P L³ / (3 δ_small)` from the same mesh's linear-material response to
//! a small tip load and defines the load parameter with EI_eff; what remains is the geometric
//! nonlinearity, which is what this test is about.
//!
//! Mesh: beam generator, box L × h × h = 1.0 × 0.05 × 0.05 m (L/h = 20), cells MESH below.
//! BCs: every node of the x = 0 face fixed.
//! Load: total P along −z on the x = L face, nodal point loads with the trapezoidal weights of a
//! uniform traction; dead (it keeps its direction). Tip displacement: the load-weighted mean of
//! the face nodes' displacements.
//! Parameters: E = 1e6 Pa, ν = 0; StVK and neo-Hookean. Solved from rest at PL²/EI_eff = 1,
//! then continued (`Start::From`) to 2 and 5.
//! Measured (mesh 60 × 3 × 3, EI_eff = 1.373 EI), relative error of v/L and (L − x)/L:
//! StVK        PL²/EI = 1: −0.12 %, +0.33 %; 2: −0.06 %, +0.28 %; 5: +0.17 %, +0.37 %
//! neo-Hookean PL²/EI = 1: −0.10 %, +0.07 %; 2: −0.05 %, −0.01 %; 5: +0.20 %, +0.04 %
//! (40 × 2 × 2, EI_eff = 1.82 EI: within 0.71 %; 80 × 4 × 4, EI_eff = 1.21 EI: within 0.39 %).
//! Tolerance: 1 % relative on both ratios (measured at most 0.37 %). Without the calibration the
//! 37 % locking stiffness would dominate.
//!
//! Quadratic tetrahedra need no calibration: the same cantilever as in
//! `cantilever_beam_theory.rs` (L/h = 20, ν = 0.45, cells 120 × 2 × 2, two elements through the
//! depth) with EI = E h⁴/12 from the cross-section, within 1.5 % of Mattiasson on both ratios
//! (`elastica_with_quadratic_elements_and_the_cross_section_ei`). Measured, v/L and (L − x)/L:
//! StVK        PL²/EI = 1: −0.70 %, −1.16 %; 2: −0.49 %, −0.82 %; 5: −0.18 %, −0.35 %
//! neo-Hookean PL²/EI = 1: −0.69 %, −1.40 %; 2: −0.47 %, −1.06 %; 5: −0.12 %, −0.57 %
//! The shortening, second order in the deflection, carries about twice the mesh's 0.8 % bending
//! stiffness excess (0.9906 at 80 × 2 × 2 gave −1.54 %, outside the tolerance).

use crate::common::beam::Beam;
use softreach::fem::assembly::NONE;
use softreach::scenario::Scenario;
use softreach::statics::Model;
use softreach::statics::{NewtonSettings, Start, StaticSolver};
use std::time::Instant;

const L: f64 = 1.0;
const H: f64 = 0.05;
const E: f64 = 1.0e6;
const MESH: [usize; 3] = [60, 3, 3];
/// Relative tolerance on v/L and (L − x)/L.
const TOL: f64 = 0.01;

/// (P L² / EI, v / L, (L − x) / L), Mattiasson 1981 Table 1.
const MATTIASSON: [(f64, f64, f64); 3] = [
    (1.0, 0.30172, 0.05643),
    (2.0, 0.49346, 0.16064),
    (5.0, 0.71379, 0.38763),
];

fn model(material: &'static str, p: f64) -> Model {
    model_on(1, MESH, 0.0, material, p)
}

fn model_on(order: usize, cells: [usize; 3], nu: f64, material: &'static str, p: f64) -> Model {
    let beam = Beam {
        order,
        l: L,
        h: H,
        cells,
        material,
        young: E,
        poisson: nu,
    };
    let text = beam.text() + &beam.tip_load(p);
    Scenario::parse(&text, None)
        .unwrap()
        .build_model()
        .unwrap()
        .0
}

/// Load-weighted mean displacement of the loaded face: (u_x, u_z) (m).
fn tip_displacement(model: &Model, q: &[f64]) -> (f64, f64) {
    let total: f64 = model.f_ext.iter().sum();
    let (mut ux, mut uz) = (0.0, 0.0);
    for node in 0..model.mesh.n_nodes() {
        let (dx, dz) = (model.dof_map[3 * node], model.dof_map[3 * node + 2]);
        if dz != NONE {
            let w = model.f_ext[dz as usize] / total;
            ux += w * q[dx as usize];
            uz += w * q[dz as usize];
        }
    }
    (ux, uz)
}

#[test]
fn tip_displacements_follow_the_elastica() {
    let t0 = Instant::now();
    // Calibration: linear material (its response is exactly linear in P, so "small load" is any
    // load). Not a tiny load: at P = 1e-3 N the residual has a round-off floor (F − I is formed
    // from F = I + H) of ~2e-9 relative, above the default rtol, and Newton never converges.
    let ei = E * H.powi(4) / 12.0;
    let p_small = ei / (L * L);
    let lin = model("linear", p_small);
    let mut solver = StaticSolver::new(&lin, NewtonSettings::default()).unwrap();
    let eq = solver.solve(&lin, &[], Start::Rest).unwrap();
    let delta = -tip_displacement(&lin, &eq.q).1;
    let ei_eff = p_small * L.powi(3) / (3.0 * delta);
    println!(
        "mesh {MESH:?}: EI = {ei:.5} N m², EI_eff = {ei_eff:.5} N m² (ratio {:.4})",
        ei_eff / ei
    );
    follow_elastica("P1", ei_eff, TOL, model);
    println!("total {:.2} s", t0.elapsed().as_secs_f64());
}

/// Quadratic tetrahedra, no calibration: EI = E h⁴/12, ν = 0.45, cells 120 × 2 × 2.
#[test]
fn elastica_with_quadratic_elements_and_the_cross_section_ei() {
    let ei = E * H.powi(4) / 12.0;
    follow_elastica("P2", ei, 0.015, |material, p| {
        model_on(2, [120, 2, 2], 0.45, material, p)
    });
}

/// Solve at PL²/EI = 1, 2, 5 (continuing each from the previous load) for StVK and
/// neo-Hookean on the models `build(material, P)` gives, and check v/L and (L − x)/L against
/// Mattiasson within `tol` (relative).
fn follow_elastica(label: &str, ei: f64, tol: f64, build: impl Fn(&'static str, f64) -> Model) {
    for material in ["stvk", "neo-hookean"] {
        let mut prev: Option<Vec<f64>> = None;
        for (k, v_ref, s_ref) in MATTIASSON {
            let t = Instant::now();
            let m = build(material, k * ei / (L * L));
            let mut solver = StaticSolver::new(&m, NewtonSettings::default()).unwrap();
            let start = match &prev {
                Some(q) => Start::From { q, u: &[] },
                None => Start::Rest,
            };
            let eq = solver.solve(&m, &[], start).unwrap();
            assert!(eq.converged);
            assert!(
                !eq.restarted_from_rest,
                "continuation from the previous load failed"
            );
            let (ux, uz) = tip_displacement(&m, &eq.q);
            let (v, s) = (-uz / L, -ux / L);
            println!(
                "{label} {material:12} PL²/EI = {k}: v/L = {v:.5} (ref {v_ref}, {:+.2} %), (L−x)/L = {s:.5} (ref {s_ref}, {:+.2} %); {} load steps, {} iterations, {:.2} s",
                100.0 * (v / v_ref - 1.0),
                100.0 * (s / s_ref - 1.0),
                eq.load_steps,
                eq.iterations,
                t.elapsed().as_secs_f64()
            );
            assert!(
                (v / v_ref - 1.0).abs() < tol,
                "{label} {material} PL²/EI = {k}: v/L = {v:.5}, ref {v_ref}"
            );
            assert!(
                (s / s_ref - 1.0).abs() < tol,
                "{label} {material} PL²/EI = {k}: (L−x)/L = {s:.5}, ref {s_ref}"
            );
            prev = Some(eq.q);
        }
    }
}

/// Mattiasson 1981 Table 1 at P L² / EI = 10: v / L and (L − x) / L.
const MATTIASSON_10: (f64, f64) = (0.81061, 0.55500);

/// The inextensible elastica of a cantilever under a dead end load P (θ'' = −(P L²/EI) cos θ
/// in s ∈ [0, 1], θ(0) = 0, θ'(1) = 0), integrated by RK4 (2000 steps) with the root
/// curvature found by bisection: (v / L, (L − x) / L). No finite-element code.
fn elastica_tip(k: f64) -> (f64, f64) {
    // State (θ, θ', x, z); returns the state at s = 1.
    let shoot = |a: f64| -> [f64; 4] {
        let n = 2000;
        let h = 1.0 / n as f64;
        let f = |y: [f64; 4]| [y[1], -k * y[0].cos(), y[0].cos(), y[0].sin()];
        let mut y = [0.0, a, 0.0, 0.0];
        for _ in 0..n {
            let add = |y: [f64; 4], d: [f64; 4], c: f64| std::array::from_fn(|i| y[i] + c * d[i]);
            let k1 = f(y);
            let k2 = f(add(y, k1, h / 2.0));
            let k3 = f(add(y, k2, h / 2.0));
            let k4 = f(add(y, k3, h));
            y = std::array::from_fn(|i| {
                y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            });
        }
        y
    };
    // θ'(1) as a function of the root curvature a: positive for a = k (too much), negative
    // for a = 0; the tip angle stays below π/2 on the branch between.
    let (mut lo, mut hi) = (0.0, k);
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        if shoot(mid)[1] > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let y = shoot(0.5 * (lo + hi));
    (y[3], 1.0 - y[2])
}

/// Past P L² / EI = 10, solved from rest in one load step: a slender quadratic cantilever
/// (L/h = 100, so that the outer fibre's strain, P L h / 2EI = 5 %, keeps the neo-Hookean
/// moment-curvature law close to linear; cells 120 × 2 × 2; ν = 0; the hybrid tangent)
/// against Mattiasson and against the elastica integrated here (which reproduces the table's
/// rows to 1e-5). Measured: v/L = 0.81074 (+0.02 %), (L − x)/L = 0.55504 (+0.01 %), one load
/// step, 53 Newton iterations on the coarser meshes and 1 on this one, which ends at the
/// round-off floor (relative residual 3.3e-9; see `FLOOR_STEP` in `statics/newton.rs`).
#[test]
fn elastica_past_pl2_over_ei_10_from_rest() {
    const H10: f64 = 0.01;
    /// Relative tolerance on both ratios (ten times the measured error).
    const TOL_10: f64 = 0.002;
    let (v_ode, s_ode) = elastica_tip(10.0);
    let (v_ref, s_ref) = MATTIASSON_10;
    println!(
        "elastica integrated: v/L = {v_ode:.5}, (L−x)/L = {s_ode:.5}; Mattiasson {v_ref}, {s_ref}"
    );
    assert!((v_ode - v_ref).abs() < 1e-4 && (s_ode - s_ref).abs() < 1e-4);
    // The same integration reproduces the table's other rows.
    for (k, v, s) in MATTIASSON {
        let (vi, si) = elastica_tip(k);
        assert!(
            (vi - v).abs() < 1e-4 && (si - s).abs() < 1e-4,
            "PL²/EI = {k}"
        );
    }
    let ei = E * H10.powi(4) / 12.0;
    let p = 10.0 * ei / (L * L);
    let beam = Beam {
        order: 2,
        l: L,
        h: H10,
        cells: [120, 2, 2],
        material: "neo-hookean",
        young: E,
        poisson: 0.0,
    };
    let text = beam.text() + &beam.tip_load(p);
    let m = Scenario::parse(&text, None)
        .unwrap()
        .build_model()
        .unwrap()
        .0;
    let settings = NewtonSettings {
        tangent: softreach::statics::TangentMode::Hybrid,
        max_iterations: 100,
        ..NewtonSettings::default()
    };
    let t = Instant::now();
    let mut solver = StaticSolver::new(&m, settings).unwrap();
    let eq = solver.solve(&m, &[], Start::Rest).unwrap();
    let (ux, uz) = tip_displacement(&m, &eq.q);
    let (v, s) = (-uz / L, -ux / L);
    println!(
        "P2 neo-Hookean L/h = 100, PL²/EI = 10: v/L = {v:.5} ({:+.2} %), (L−x)/L = {s:.5} ({:+.2} %); \
         {} load step(s), {} iterations, {} factorizations, {:.2} s",
        100.0 * (v / v_ref - 1.0),
        100.0 * (s / s_ref - 1.0),
        eq.load_steps,
        eq.iterations,
        eq.factorizations,
        t.elapsed().as_secs_f64()
    );
    assert_eq!(eq.load_steps, 1, "solved from rest without load steps");
    assert!(
        (v / v_ref - 1.0).abs() < TOL_10,
        "v/L = {v:.5}, ref {v_ref}"
    );
    assert!(
        (s / s_ref - 1.0).abs() < TOL_10,
        "(L−x)/L = {s:.5}, ref {s_ref}"
    );
}
