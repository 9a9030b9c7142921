//! A tendon running parallel to a straight cantilever at offset d bends it into a circular arc.
//!
//! Reference: beam statics of straight tendon routing (e.g. Camarillo et al., "Mechanics
//! modeling of tendon-driven continuum manipulators", IEEE T-RO 24 (2008); Rucker & Webster,
//! "Statics and dynamics of continuum robots with general tendon routing and external loading",
//! IEEE T-RO 27 (2011), the straight-routing case): a tendon fixed at the tip and
//! routed through closely spaced guides at constant offset d loads every cross-section with the
//! tension T acting at the offset, i.e. a bending moment M = T d and an axial compression T,
//! whatever the deflection. The beam bends into an arc of uniform curvature κ = T d / EI; its
//! tip, for an arc of length L, sits at x = sin(κL)/κ, z = (1 − cos κL)/κ with rotation κL
//! (δ ≈ κ L² / 2 for small κL).
//!
//! EI: the mesh's effective EI_eff = P L³ / (3 δ) from a tip shear load on the same mesh with the
//! linear material (as in `mattiasson_large_deflection.rs`); P1 tetrahedra lock in bending.
//! Mesh: beam generator, box L × h × h = 1.0 × 0.05 × 0.05 m, cells 60 × 3 × 3.
//! BCs: the x = 0 face fixed.
//! Tendon: anchor (0, h/2, h/2 + d) on the clamped face, guides at (i L/60, h/2, h/2 + d),
//! i = 1..60 (one per cell), the last at the tip; d = 0.02 m (0.4 h).
//! Parameters: E = 1e6 Pa, ν = 0, neo-Hookean; κL = 0.05 rad (small: δ ≈ κL²/2), 0.6 and
//! 1.5 rad (86°), T = κ EI_eff / d = 1.79, 21.5, 53.6 N. The arc length is L (1 − T/EA)
//! (axial strain up to 2.1 %).
//! Not the linear material: it is geometrically linear (equilibrium in the reference
//! configuration) while the tendon forces follow the deformed guides, so the section moment
//! becomes T (d − (w(L) − w(x))) instead of T d: measured δ = 0.48 κL²/2 at κL = 0.05 (δ/d = 0.6)
//! and 0.96 at κL = 0.002. StVK bends 3.5 % (κL = 0.6) to 10 % (1.5) more than T d / EI_eff: its
//! stress–strain law softens in compression, so its moment–curvature law is not linear there.
//! Measurements: section centroids (trapezoidal weights over each x = const node grid) give the
//! deformed centreline; local curvature at L/4, L/2, 3L/4 from the circle through the centroids
//! at s − L/8, s, s + L/8; a least-squares circle through the centroids on [L/8, 7L/8]; the tip
//! rotation from the tip face's top and bottom node rows.
//! Measured (local κ / κ_ref at L/4, L/2, 3L/4; fitted; tip rotation / κs; |tip − arc| / L):
//! κL = 0.05: 0.9985, 0.9985, 0.9986; 0.9985; 0.9957; 4e-5 (δ / (κL²/2) = 0.9968)
//! κL = 0.6:  1.0000, 1.0009, 1.0020; 1.0009; 0.9957; 2.1e-4
//! κL = 1.5:  1.0028, 1.0052, 1.0061; 1.0049; 0.9980; 2.1e-3
//! Tolerances: the TOL_* constants below (about 2–3 times the measured worst case).
//!
//! Quadratic tetrahedra (cells 30 × 2 × 2, two elements through the depth) against T d / EI with
//! the cross-section's EI = E h⁴/12, no calibration (their tip-load EI_eff is 0.9985 EI).
//! Measured (local κ / κ_ref at L/4, L/2, 3L/4; tip rotation / κs; |tip − arc| / L):
//! κL = 0.05: 1.0002 (all three); 0.9990; δ / (κL²/2) = 1.0003
//! κL = 0.6:  1.0032; 1.0019; 9.5e-4
//! κL = 1.5:  1.0093; 1.0084; 6.5e-3 (neo-Hookean's compression softening, as above)
//! Tolerance: 1 % on the curvatures (TOL_KAPPA_P2), TOL_TIP_P2 on the tip.

use crate::common::beam::{Beam, weight};
use nalgebra::{Matrix3, Vector2, Vector3};
use softreach::scenario::Scenario;
use softreach::statics::Model;
use softreach::statics::{NewtonSettings, Start, StaticSolver};

const L: f64 = 1.0;
const H: f64 = 0.05;
const D: f64 = 0.02;
const E: f64 = 1.0e6;
/// The meshes: linear tetrahedra with the calibrated EI_eff, and quadratic ones with the
/// cross-section's EI (no calibration).
#[derive(Clone, Copy)]
struct Mesh {
    order: usize,
    cells: [usize; 3],
}
const P1: Mesh = Mesh {
    order: 1,
    cells: [60, 3, 3],
};
const P2: Mesh = Mesh {
    order: 2,
    cells: [30, 2, 2],
};
/// Relative tolerance on curvatures (local, fitted) and on δ / (κL²/2) (measured at most 0.61 %).
const TOL_KAPPA: f64 = 0.015;
/// Relative tolerance on curvatures and δ / (κL²/2) for quadratic elements against T d / EI
/// with the cross-section's EI (the 1 %).
const TOL_KAPPA_P2: f64 = 0.01;
/// Tip position against the arc's, over L, for quadratic elements: a 1 % curvature error moves
/// the tip by about κL · 1 % · L, 1.5e-2 L at κL = 1.5 (measured 6.5e-3, curvature +0.93 %).
const TOL_TIP_P2: f64 = 1e-2;
/// Largest over smallest local curvature, minus 1 (measured at most 0.33 %).
const TOL_UNIFORM: f64 = 0.01;
/// Relative tolerance on the tip rotation against κ s (measured at most 0.43 %).
const TOL_ROTATION: f64 = 0.01;
/// Tip position against the arc's, over L (measured at most 2.1e-3).
const TOL_TIP: f64 = 5e-3;

fn beam(m: Mesh, material: &'static str) -> Beam {
    Beam {
        order: m.order,
        l: L,
        h: H,
        cells: m.cells,
        material,
        young: E,
        poisson: 0.0,
    }
}

fn build(text: &str) -> Model {
    Scenario::parse(text, None)
        .unwrap()
        .build_model()
        .unwrap()
        .0
}

/// EI_eff (N m²) from a tip shear load P on the same mesh, linear material.
fn effective_ei(m: Mesh) -> f64 {
    let p = 1.0;
    let b = beam(m, "linear");
    let s = b.text() + &b.tip_load(p);
    let model = build(&s);
    let mut solver = StaticSolver::new(&model, NewtonSettings::default()).unwrap();
    let eq = solver.solve(&model, &[], Start::Rest).unwrap();
    let delta = model
        .f_ext
        .iter()
        .zip(&eq.q)
        .map(|(f, q)| f * q)
        .sum::<f64>()
        / p;
    p * L.powi(3) / (3.0 * delta)
}

fn tendon_model(m: Mesh, material: &'static str) -> Model {
    let nx = m.cells[0];
    let (y, z) = (H / 2.0, H / 2.0 + D);
    let points: Vec<String> = (0..=nx)
        .map(|i| format!("[{}, {y}, {z}]", L * i as f64 / nx as f64))
        .collect();
    let s = format!(
        "{}\n[[tendon]]\npoints = [{}]\nmax_tension = 100.0\n",
        beam(m, material).text(),
        points.join(", ")
    );
    build(&s)
}

/// Deformed section centroids (x, z) at x_i = i L / nx, i = 0..=nx, from the corner nodes
/// (they form the cells' grid; mid-edge nodes do not).
fn centreline(m: Mesh, model: &Model, q: &[f64]) -> Vec<Vector2<f64>> {
    let [nx, ny, nz] = m.cells;
    let x = model.positions(q);
    let corner = model.mesh.corner_flags();
    let mut c = vec![Vector2::zeros(); nx + 1];
    for (node, p) in model.mesh.nodes.iter().enumerate() {
        if !corner[node] {
            continue;
        }
        let i = (p.x / L * nx as f64).round() as usize;
        let j = (p.y / H * ny as f64).round() as usize;
        let k = (p.z / H * nz as f64).round() as usize;
        c[i] += Vector2::new(x[node].x, x[node].z) * (weight(j, ny) * weight(k, nz));
    }
    c
}

/// Rotation (rad, about −y, positive when the tip turns up) of the tip face: the angle of the
/// line from its bottom node row to its top node row against +z.
fn tip_rotation(model: &Model, q: &[f64]) -> f64 {
    let x = model.positions(q);
    let corner = model.mesh.corner_flags();
    let (mut top, mut bottom) = (Vector3::zeros(), Vector3::zeros());
    for (node, p) in model.mesh.nodes.iter().enumerate() {
        if !corner[node] {
            continue;
        }
        if p.x == L && p.z == H {
            top += x[node];
        }
        if p.x == L && p.z == 0.0 {
            bottom += x[node];
        }
    }
    let d = top - bottom;
    (-d.x).atan2(d.z)
}

/// Curvature of the circle through three points.
fn menger(a: Vector2<f64>, b: Vector2<f64>, c: Vector2<f64>) -> f64 {
    let (u, v) = (b - a, c - a);
    let cross = u.x * v.y - u.y * v.x;
    2.0 * cross / (u.norm() * v.norm() * (c - b).norm())
}

/// Least-squares (Kåsa) circle through `pts`: curvature and rms distance of the points to it.
fn fit_circle(pts: &[Vector2<f64>]) -> (f64, f64) {
    // x² + z² + a x + b z + c = 0 in the least-squares sense.
    let mut m = Matrix3::zeros();
    let mut rhs = Vector3::zeros();
    for p in pts {
        let row = Vector3::new(p.x, p.y, 1.0);
        m += row * row.transpose();
        rhs -= row * (p.x * p.x + p.y * p.y);
    }
    let s = m.lu().solve(&rhs).unwrap();
    let centre = Vector2::new(-s.x / 2.0, -s.y / 2.0);
    let r = (centre.norm_squared() - s.z).sqrt();
    let rms = (pts
        .iter()
        .map(|p| ((p - centre).norm() - r).powi(2))
        .sum::<f64>()
        / pts.len() as f64)
        .sqrt();
    (1.0 / r, rms)
}

struct Arc {
    local: [f64; 3],
    fit: f64,
    fit_rms: f64,
    tip: Vector2<f64>,
    rotation: f64,
}

fn measure(m: Mesh, model: &Model, q: &[f64]) -> Arc {
    let nx = m.cells[0];
    let c = centreline(m, model, q);
    let w = nx / 8;
    let local = [nx / 4, nx / 2, 3 * nx / 4].map(|i| menger(c[i - w], c[i], c[i + w]));
    let (fit, fit_rms) = fit_circle(&c[nx / 8..=7 * nx / 8]);
    Arc {
        local,
        fit,
        fit_rms,
        tip: c[nx],
        rotation: tip_rotation(model, q),
    }
}

/// Tip of an arc of curvature κ and length s leaving (0, H/2) along +x: (x, z).
fn arc_tip(kappa: f64, s: f64) -> Vector2<f64> {
    Vector2::new(
        (kappa * s).sin() / kappa,
        H / 2.0 + (1.0 - (kappa * s).cos()) / kappa,
    )
}

fn solve_case(m: Mesh, material: &'static str, kappa_l: f64, ei: f64) -> (Arc, f64, f64) {
    let model = tendon_model(m, material);
    let kappa = kappa_l / L;
    let t = kappa * ei / D;
    let mut solver = StaticSolver::new(&model, NewtonSettings::default()).unwrap();
    let eq = solver.solve(&model, &[t], Start::Rest).unwrap();
    assert!(eq.converged);
    (measure(m, &model, &eq.q), kappa, t)
}

fn report(name: &str, a: &Arc, kappa: f64, t: f64, tip_ref: Vector2<f64>, arc_len: f64) {
    println!(
        "{name}: T = {t:.4} N, κ = Td/EI_eff = {kappa:.5} 1/m; local κ/κ_ref at L/4, L/2, 3L/4 = {:.4}, {:.4}, {:.4}; fitted {:.4} (rms {:.1e} m); tip rotation / (κ s) = {:.4}; tip (x, z) = ({:.5}, {:.5}) m vs arc ({:.5}, {:.5}) m: δ/δ_arc = {:.4}",
        a.local[0] / kappa,
        a.local[1] / kappa,
        a.local[2] / kappa,
        a.fit / kappa,
        a.fit_rms,
        a.rotation / (kappa * arc_len),
        a.tip.x,
        a.tip.y,
        tip_ref.x,
        tip_ref.y,
        (a.tip.y - H / 2.0) / (tip_ref.y - H / 2.0),
    );
}

#[test]
fn tendon_bends_the_beam_into_a_uniform_arc_linear_calibrated() {
    let ei = effective_ei(P1);
    let ei_nominal = E * H.powi(4) / 12.0;
    println!(
        "EI = {ei_nominal:.5} N m², EI_eff = {ei:.5} N m² ({:.4} EI)",
        ei / ei_nominal
    );
    check_arcs(P1, ei, TOL_KAPPA, TOL_TIP);
}

/// Quadratic tetrahedra need no calibration: T d / EI with the cross-section's EI = E h⁴/12.
#[test]
fn tendon_bends_the_beam_into_a_uniform_arc_quadratic() {
    let ei = E * H.powi(4) / 12.0;
    let ei_mesh = effective_ei(P2);
    println!(
        "EI = {ei:.5} N m²; the quadratic mesh's tip-load EI_eff = {ei_mesh:.5} N m² ({:.4} EI)",
        ei_mesh / ei
    );
    check_arcs(P2, ei, TOL_KAPPA_P2, TOL_TIP_P2);
}

fn check_arcs(m: Mesh, ei: f64, tol_kappa: f64, tol_tip: f64) {
    for kappa_l in [0.05, 0.6, 1.5] {
        let (a, kappa, t) = solve_case(m, "neo-hookean", kappa_l, ei);
        let arc_len = L * (1.0 - t / (E * H * H));
        let tip_ref = arc_tip(kappa, arc_len);
        let name = format!("P{} neo-Hookean, κL = {kappa_l}", m.order);
        report(&name, &a, kappa, t, tip_ref, arc_len);
        for (s, k) in ["L/4", "L/2", "3L/4"].iter().zip(a.local) {
            assert!(
                (k / kappa - 1.0).abs() < tol_kappa,
                "{name}: curvature at {s} is {:.4} κ",
                k / kappa
            );
        }
        let (kmin, kmax) = a
            .local
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(lo, hi), &k| {
                (lo.min(k), hi.max(k))
            });
        assert!(
            kmax / kmin - 1.0 < TOL_UNIFORM,
            "{name}: local curvatures {:?} not uniform",
            a.local
        );
        assert!(
            (a.fit / kappa - 1.0).abs() < tol_kappa,
            "{name}: fitted curvature {:.4} κ",
            a.fit / kappa
        );
        assert!(
            a.fit_rms < 1e-4 * L,
            "{name}: centreline is not a circle (rms {:e} m)",
            a.fit_rms
        );
        assert!(
            (a.rotation / (kappa * arc_len) - 1.0).abs() < TOL_ROTATION,
            "{name}: tip rotation {:.4} κ s",
            a.rotation / (kappa * arc_len)
        );
        assert!(
            (a.tip - tip_ref).norm() < tol_tip * L,
            "{name}: tip {:?}, arc {:?}",
            a.tip,
            tip_ref
        );
        if kappa_l < 0.1 {
            let ratio = (a.tip.y - H / 2.0) / (kappa * L * L / 2.0);
            println!("  δ / (κ L²/2) = {ratio:.4}");
            assert!(
                (ratio - 1.0).abs() < tol_kappa,
                "{name}: δ / (κL²/2) = {ratio:.4}"
            );
        }
    }
}
