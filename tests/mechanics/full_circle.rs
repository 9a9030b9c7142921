//! A tendon rolls a slender cantilever into a full circle (tip rotation θ = 2π).
//!
//! Reference: as in `tendon_arc.rs` (Camarillo et al. 2008; Rucker & Webster 2011, straight
//! routing): a tendon at offset d through closely spaced guides loads every section with the
//! moment T d and the axial compression T, whatever the deflection, so the beam bends into an
//! arc of uniform curvature κ = T d / EI over its compressed length s = L (1 − T / EA); the tip
//! turns by θ = κ s. Here T solves κ(T) s(T) = θ for θ = 2π: the beam closes into a circle of
//! radius s / 2π, its tip back at its root.
//!
//! Mesh: beam generator, L × h × h = 1.0 × 0.01 × 0.01 m (slender: the outer fibre's strain at
//! κ = 2π / L is κ h / 2 = 3.1 %, so the moment-curvature law of the neo-Hookean material stays
//! close to linear), quadratic tetrahedra, cells 50 × 2 × 2; the x = 0 face fixed.
//! Tendon: anchor (0, h/2, h/2 + d) on the clamped face, 200 guides (every 5 mm) at offset
//! d = 0.4 h (see [`GUIDES`]).
//! Material: neo-Hookean, E = 1 MPa, ν = 0; EI = E h⁴ / 12 (no calibration: quadratic elements).
//!
//! Measured (θ = 2π − 0.5, 2π, 2π + 0.5; printed by the test): local κ / (T d / EI) at L/4,
//! L/2, 3L/4 = 1.0024, 1.0025, 1.0027 (uniform to 1e-4); turning between the end chords /
//! θ (1 − 1/n) = 1.0027, 1.0029, 1.0031; |tip − arc| / L = 2.8e-3 (not mesh-converged:
//! the tip gap at 2π moves from 2.8 to 4.2 mm at 100 × 2 × 2; docs/benchmarks.md); one load
//! step, 10–14 Newton iterations (hybrid tangent). Tolerances: the `TOL_*` constants, 3–4 times these.
//! The deformed centreline is the section centroids (trapezoidal weights over each x = const
//! node grid); its total turning angle is the sum of the angles between successive chords,
//! which unwraps the rotation past π.
//!
//! Also, the self-contact check on a real geometry: rolled 0.5 rad short of the circle the
//! body is clear; rolled 0.5 rad past it the tip has passed through the root, and the check
//! flags it.

use crate::common::beam::{Beam, weight};
use nalgebra::Vector2;
use softreach::mesh::contact::BoundarySurface;
use softreach::scenario::Scenario;
use softreach::statics::Model;
use softreach::statics::{NewtonSettings, Start, StaticSolver, TangentMode};
use std::f64::consts::PI;

const L: f64 = 1.0;
const H: f64 = 0.01;
const D: f64 = 0.4 * H;
const E: f64 = 1.0e6;
const CELLS: [usize; 3] = [50, 2, 2];
/// Tendon segments. The tendon runs straight between guides, so on the concave side of a bend
/// of radius R a segment of length c sits up to c² / 8R further from the centroid than d: with
/// one guide per cell (c = 0.02 m) that lengthens the lever arm by 5 % on average near the full
/// circle (measured: κ 5.3 % above T d / EI); with 200 guides by 0.3 %.
const GUIDES: usize = 200;

/// Relative tolerance on the local and total curvature against κ = T d / EI (measured 3.1e-3).
const TOL_KAPPA: f64 = 0.01;
/// Tip against the arc's tip, over L (measured 2.8e-3).
const TOL_TIP: f64 = 0.01;

fn model() -> Model {
    let beam = Beam {
        order: 2,
        l: L,
        h: H,
        cells: CELLS,
        material: "neo-hookean",
        young: E,
        poisson: 0.0,
    };
    let (y, z) = (H / 2.0, H / 2.0 + D);
    let points: Vec<String> = (0..=GUIDES)
        .map(|i| format!("[{}, {y}, {z}]", L * i as f64 / GUIDES as f64))
        .collect();
    let text = format!(
        "{}\n[[tendon]]\npoints = [{}]\nmax_tension = 100.0\n",
        beam.text(),
        points.join(", ")
    );
    Scenario::parse(&text, None)
        .unwrap()
        .build_model()
        .unwrap()
        .0
}

/// Section centroids (x, z) at x_i = i L / nx from the corner nodes.
fn centreline(model: &Model, q: &[f64]) -> Vec<Vector2<f64>> {
    let [nx, ny, nz] = CELLS;
    let x = model.positions(q);
    let corner = model.mesh.corner_flags();
    let mut c = vec![Vector2::zeros(); nx + 1];
    for (node, p) in model.mesh.nodes.iter().enumerate() {
        if corner[node] {
            let i = (p.x / L * nx as f64).round() as usize;
            let j = (p.y / H * ny as f64).round() as usize;
            let k = (p.z / H * nz as f64).round() as usize;
            c[i] += Vector2::new(x[node].x, x[node].z) * (weight(j, ny) * weight(k, nz));
        }
    }
    c
}

/// Total turning angle of the polyline (rad, positive turning towards +z).
fn turning(c: &[Vector2<f64>]) -> f64 {
    c.windows(3)
        .map(|w| {
            let (a, b) = (w[1] - w[0], w[2] - w[1]);
            (a.x * b.y - a.y * b.x).atan2(a.dot(&b))
        })
        .sum()
}

/// Curvature of the circle through three points.
fn menger(a: Vector2<f64>, b: Vector2<f64>, c: Vector2<f64>) -> f64 {
    let (u, v) = (b - a, c - a);
    2.0 * (u.x * v.y - u.y * v.x) / (u.norm() * v.norm() * (c - b).norm())
}

/// The tension that turns the tip by `theta`: κ(T) s(T) = θ with κ = T d / EI and
/// s = L (1 − T / EA), the smaller root.
fn tension_for(theta: f64) -> f64 {
    let (ei, ea) = (E * H.powi(4) / 12.0, E * H * H);
    // (d L / EI) T − (d L / (EI EA)) T² = θ.
    let (a, b) = (D * L / (ei * ea), D * L / ei);
    (b - (b * b - 4.0 * a * theta).sqrt()) / (2.0 * a)
}

struct Rolled {
    theta_ref: f64,
    t: f64,
    turning: f64,
    local: [f64; 3],
    kappa: f64,
    tip_error: f64,
    self_contact: bool,
    load_steps: usize,
    iterations: usize,
}

fn roll(model: &Model, theta: f64) -> Rolled {
    let t = tension_for(theta);
    let kappa = t * D / (E * H.powi(4) / 12.0);
    let s = L * (1.0 - t / (E * H * H));
    let settings = NewtonSettings {
        tangent: TangentMode::Hybrid,
        max_iterations: 100,
        ..NewtonSettings::default()
    };
    let mut solver = StaticSolver::new(model, settings).unwrap();
    let eq = solver.solve(model, &[t], Start::Rest).unwrap();
    assert!(eq.converged);
    let c = centreline(model, &eq.q);
    let nx = CELLS[0];
    let w = nx / 10;
    let local = [nx / 4, nx / 2, 3 * nx / 4].map(|i| menger(c[i - w], c[i], c[i + w]));
    // The arc's tip: leaving (0, h/2) along +x, curving towards +z.
    let tip_ref = Vector2::new(
        (kappa * s).sin() / kappa,
        H / 2.0 + (1.0 - (kappa * s).cos()) / kappa,
    );
    let surface = BoundarySurface::new(&model.mesh);
    Rolled {
        theta_ref: kappa * s,
        t,
        turning: turning(&c),
        local,
        kappa,
        tip_error: (c[nx] - tip_ref).norm() / L,
        self_contact: model.self_contact(&surface, &eq.q).any(),
        load_steps: eq.load_steps,
        iterations: eq.iterations,
    }
}

#[test]
#[ignore = "long: three quadratic solves of a beam rolled up to a full circle"]
fn a_tendon_rolls_the_beam_into_a_full_circle() {
    let model = model();
    // At θ = 2π exactly the tip arrives on its root (the check then flags the touch, as it
    // happens, which is not asserted); 0.5 rad either side the answer is clear.
    let cases = [
        (2.0 * PI - 0.5, Some(false)),
        (2.0 * PI, None),
        (2.0 * PI + 0.5, Some(true)),
    ];
    for (theta, contact) in cases {
        let r = roll(&model, theta);
        println!(
            "θ = {theta:.4}: T = {:.4} N, κ = Td/EI = {:.4} 1/m; turning {:.4} rad ({:.4} θ); \
             (between the end chords: {:.4} θ (1 − 1/n)); local κ / κ_ref at L/4, L/2, 3L/4 = {:.4}, {:.4}, {:.4}; |tip − arc| / L = {:.2e}; \
             self-contact {}; {} Newton iterations in {} load step(s)",
            r.t,
            r.kappa,
            r.turning,
            r.turning / r.theta_ref,
            r.turning / (r.theta_ref * (1.0 - 1.0 / CELLS[0] as f64)),
            r.local[0] / r.kappa,
            r.local[1] / r.kappa,
            r.local[2] / r.kappa,
            r.tip_error,
            r.self_contact,
            r.iterations,
            r.load_steps
        );
        assert!(
            (r.theta_ref - theta).abs() < 1e-9,
            "the tension solves κ s = θ"
        );
        // The polyline's first and last chords point along the arc at s / 2n and
        // s (1 − 1/2n): between them the arc turns by θ (1 − 1/n).
        let turning_ref = r.theta_ref * (1.0 - 1.0 / CELLS[0] as f64);
        assert!(
            (r.turning / turning_ref - 1.0).abs() < TOL_KAPPA,
            "θ = {theta}: the centreline turns by {:.4} rad, not {turning_ref:.4}",
            r.turning
        );
        for k in r.local {
            assert!(
                (k / r.kappa - 1.0).abs() < TOL_KAPPA,
                "θ = {theta}: local curvature {:.4} κ",
                k / r.kappa
            );
        }
        assert!(
            r.tip_error < TOL_TIP,
            "θ = {theta}: tip off by {:.3e} L",
            r.tip_error
        );
        if let Some(contact) = contact {
            assert_eq!(r.self_contact, contact, "θ = {theta}: self-contact");
        }
        if theta <= 2.0 * PI {
            assert_eq!(
                r.load_steps, 1,
                "θ = {theta}: solved from rest without load steps"
            );
        }
    }
}
