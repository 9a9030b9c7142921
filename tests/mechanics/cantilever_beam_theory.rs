//! Small-load cantilever with a tip shear load against beam theory: linear tetrahedra under
//! mesh refinement (they lock), and a slender quadratic-tetrahedron cantilever at ν = 0.45 with
//! two elements through the depth against Euler–Bernoulli.
//!
//! Reference: Timoshenko & Gere, *Mechanics of Materials*: tip deflection of a cantilever under a
//! tip load, `δ = P L³ / (3 E I) + P L / (κ G A)` (Euler–Bernoulli bending plus Timoshenko shear,
//! κ = 10 (1 + ν) / (12 + 11 ν) = 5/6 for a rectangle at ν = 0, Cowper 1966). At L/h = 10 the
//! shear term is 0.6 % of the bending term.
//!
//! Mesh: beam generator, box L × h × h = 1.0 × 0.1 × 0.1 m (L/h = 10), cells 10 × 1 × 1,
//! 20 × 2 × 2, 40 × 4 × 4 and 80 × 8 × 8 (6 tets per hex).
//! BCs: every node of the x = 0 face fixed (full clamp; with ν = 0 it adds no lateral stiffening).
//! Load: total P = 1 N along −z on the x = L face, as nodal point loads with the trapezoidal
//! weights of a uniform traction (the resultant acts at the face centre). The deflection is the
//! work-conjugate one, `δ = f_extᵀ q / P` (the load-weighted mean of the face nodes' −u_z).
//! Parameters: linear material, E = 1e6 Pa, ν = 0 (the response is exactly linear in P).
//! Measured ratio δ_FEM / δ_theory: 0.2438, 0.5496, 0.8243, 0.9486 (P1 tetrahedra lock in
//! bending), errors 0.756, 0.450, 0.176, 0.051: reduction factors 0.60, 0.39, 0.29, approaching
//! the asymptotic O(h²) factor 0.25. Richardson extrapolation of the two finest meshes with
//! O(h²), `(4 δ_80 − δ_40) / 3`, gives 0.990 of theory.
//! Tolerance: the error 1 − ratio must fall strictly with each refinement, the ratio must stay
//! below 1 (a locking discretization is stiff), the last refinement must at least halve the error
//! (measured 0.29), the finest mesh must be within 7 % of theory (measured 5.1 %) and the
//! extrapolation within 2 % (measured 1.0 %).

use softreach::scenario::Scenario;
use softreach::statics::{NewtonSettings, Start, StaticSolver};
use std::time::Instant;

const L: f64 = 1.0;
const H: f64 = 0.1;
const E: f64 = 1.0e6;
const P: f64 = 1.0;

/// Load weights of node `j` of `n` intervals for a uniform distribution (trapezoidal rule).
fn weight(j: usize, n: usize) -> f64 {
    if j == 0 || j == n {
        0.5 / n as f64
    } else {
        1.0 / n as f64
    }
}

fn scenario(order: usize, cells: [usize; 3], h: f64, nu: f64) -> String {
    let [nx, ny, nz] = cells;
    let mut s = format!(
        r#"
[mesh]
generator = "beam"
order = {order}
size = [{L}, {h}, {h}]
cells = [{nx}, {ny}, {nz}]

[material]
model = "linear"
young = {E}
poisson = {nu}

[fixed]
box = [[0.0, 0.0, 0.0], [0.0, {h}, {h}]]

[effector]
point = [{L}, {c}, {c}]
"#,
        c = h / 2.0
    );
    for j in 0..=ny {
        for k in 0..=nz {
            let (y, z) = (h * j as f64 / ny as f64, h * k as f64 / nz as f64);
            let f = -P * weight(j, ny) * weight(k, nz);
            s.push_str(&format!(
                "[[loads.point]]\nat = [{L}, {y}, {z}]\nforce = [0.0, 0.0, {f:e}]\n"
            ));
        }
    }
    s
}

/// Work-conjugate tip deflection (m) and the number of free dofs.
fn tip_deflection(order: usize, cells: [usize; 3], h: f64, nu: f64) -> (f64, usize) {
    let (model, _) = Scenario::parse(&scenario(order, cells, h, nu), None)
        .unwrap()
        .build_model()
        .unwrap();
    let total: f64 = model.f_ext.iter().sum();
    assert!((total + P).abs() < 1e-12, "load not fully applied: {total}");
    let mut solver = StaticSolver::new(&model, NewtonSettings::default()).unwrap();
    let eq = solver.solve(&model, &[], Start::Rest).unwrap();
    assert!(eq.converged);
    let work: f64 = model.f_ext.iter().zip(&eq.q).map(|(f, q)| f * q).sum();
    (work / P, model.n_free)
}

#[test]
fn tip_deflection_converges_to_timoshenko_from_below() {
    let nu: f64 = 0.0;
    let g = E / (2.0 * (1.0 + nu));
    let kappa = 10.0 * (1.0 + nu) / (12.0 + 11.0 * nu);
    let i = H.powi(4) / 12.0;
    let bending = P * L.powi(3) / (3.0 * E * i);
    let shear = P * L / (kappa * g * H * H);
    let theory = bending + shear;
    println!("Euler–Bernoulli {bending:.6e} m, shear {shear:.3e} m, Timoshenko {theory:.6e} m");
    let meshes = [[10, 1, 1], [20, 2, 2], [40, 4, 4], [80, 8, 8]];
    let mut errors = Vec::new();
    for cells in meshes {
        let t = Instant::now();
        let (delta, n_free) = tip_deflection(1, cells, H, nu);
        let ratio = delta / theory;
        println!(
            "cells {cells:?}: {n_free:6} free dofs, δ = {delta:.6e} m, δ/δ_T = {ratio:.4}, δ/δ_EB = {:.4}, {:.2} s",
            delta / bending,
            t.elapsed().as_secs_f64()
        );
        assert!(
            ratio > 0.0 && ratio < 1.0,
            "cells {cells:?}: ratio {ratio} (a locking mesh is stiff)"
        );
        errors.push(1.0 - ratio);
    }
    for w in errors.windows(2) {
        assert!(
            w[1] < w[0],
            "error does not fall with refinement: {errors:?}"
        );
    }
    let n = errors.len();
    let (coarse, finest) = (errors[n - 2], errors[n - 1]);
    let factor = finest / coarse;
    let extrapolated = (4.0 * (1.0 - finest) - (1.0 - coarse)) / 3.0;
    println!(
        "errors {errors:.4?}; last reduction factor {factor:.3}; O(h²) extrapolation {extrapolated:.4}"
    );
    assert!(
        factor < 0.5,
        "last refinement reduced the error by only {factor:.3} (measured 0.29)"
    );
    assert!(
        finest < 0.07,
        "finest mesh error {finest:.4} (measured 0.051)"
    );
    assert!(
        (1.0 - extrapolated).abs() < 0.02,
        "extrapolated ratio {extrapolated:.4} (measured 0.990)"
    );
}

/// Quadratic tetrahedra: a slender cantilever (L/h = 20) at ν = 0.45 with two elements through
/// the depth against Euler–Bernoulli, EI = E h⁴/12 from the cross-section (no calibration).
/// Cells 120 × 2 × 2 (hexes 0.0083 × 0.025 × 0.025 m, 6 tets each), as in the elastica test. Timoshenko's shear term is
/// `(E/κG)(h/L)²/4` ≈ +0.2 % here; the full clamp at x = 0 holds the root section's Poisson
/// contraction and stiffens by a few tenths of a per cent at ν = 0.45.
/// Measured δ/δ_EB at ν = 0.45: 0.9916 (120 × 2 × 2), 0.9906 (80 × 2 × 2), 0.9918 (80 × 4 × 4),
/// 0.9930 (160 × 4 × 4);
/// with longer elements 0.9734 (20 × 2 × 2) and 0.9863 (40 × 2 × 2): near incompressibility
/// wants elements no longer than they are deep. At ν = 0 on 20 × 2 × 2: 1.0013.
/// Tolerance 1 %.
#[test]
fn quadratic_slender_cantilever_matches_euler_bernoulli() {
    let (h, nu): (f64, f64) = (0.05, 0.45);
    let i = h.powi(4) / 12.0;
    let bending = P * L.powi(3) / (3.0 * E * i);
    let cells = [120, 2, 2];
    let (delta, n_free) = tip_deflection(2, cells, h, nu);
    let ratio = delta / bending;
    println!(
        "P2 cantilever L/h = 20, nu = 0.45, cells {cells:?}: {n_free} free dofs, δ = {delta:.6e} m, δ/δ_EB = {ratio:.5}"
    );
    assert!(
        (ratio - 1.0).abs() < 0.01,
        "δ/δ_EB = {ratio:.5}: quadratic tetrahedra should be within 1 % of beam theory"
    );
    // Linear tetrahedra on the same mesh lock: the contrast keeps the check honest.
    let (delta1, _) = tip_deflection(1, cells, h, nu);
    println!("P1 on the same mesh: δ/δ_EB = {:.4}", delta1 / bending);
    assert!(delta1 / bending < 0.8, "linear tetrahedra should lock here");
}
