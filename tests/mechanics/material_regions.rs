//! Bodies of several materials (`[[material.region]]`) against outside references: springs in
//! series, a hanging bar, composite beam theory, finite differences and mirror symmetry.
//!
//! - **Two materials in series** (beam generator, 0.1 × 0.01 × 0.01 m, cells 10 × 2 × 2, the
//!   x = 0 face clamped; linear material, ν = 0): the first L1 = 0.04 m E1 = 4e6 Pa and
//!   ρ1 = 3000 kg/m³ (a box region), the rest E2 = 1e6 Pa, ρ2 = 1000 kg/m³. With ν = 0 the
//!   exact solution is one-dimensional, u = (u(x), 0, 0), σ_xx = E u′: no lateral strain, so
//!   nothing is constrained at the interface or at the clamp. (a) An end traction F/A, F = 1 N,
//!   applied as the consistent load of a uniform traction: u(x) = F x / (E1 A) up to L1, then
//!   F L1 / (E1 A) + F (x − L1) / (E2 A), the two springs in series; piecewise linear, so linear
//!   and quadratic tetrahedra both hold it exactly. (b) Gravity g = 9.81 m/s² along +x: the
//!   axial force per area n(x) = g ∫_x^L ρ, u(x) = ∫_0^x n / E, piecewise quadratic, so
//!   quadratic tetrahedra hold it exactly; it checks that gravity takes each element's density.
//!   Tolerance: every node's displacement within 1e-9 of the tip's (the solver's residual
//!   tolerance); measured 1.1e-13 (P1) and 3.7e-13 (P2) in tension, 7.5e-13 under gravity
//!   (1.5e-1 against a bar of one density).
//! - **Bilayer cantilever** (L = 1 m, square h = 0.05 m section; cells 40 × 2 × 4 quadratic
//!   tetrahedra; linear material, ν = 0; bottom half E1 = 1e6 Pa, top half a box region
//!   E2 = 3e6 Pa; tip load P = 1 N along −z spread over the end face): composite beam theory
//!   with the transformed section (Gere & Timoshenko, *Mechanics of Materials*, composite
//!   beams): the neutral axis at z_n = Σ E_i A_i z_i / Σ E_i A_i and
//!   EI = Σ E_i (I_i + A_i (z_i − z_n)²), δ = P L³ / (3 EI). Shear deformation adds about
//!   0.2 % at L/h = 20 (`quadratic_slender_cantilever_matches_euler_bernoulli` measured 1.0013 on
//!   a homogeneous beam at ν = 0). Tolerance 1 %; the mean modulus (E1 + E2)/2 on the plain
//!   section, what ignoring the neutral axis's shift gives, is 23 % stiffer and fails it.
//!   Measured δ / δ_theory = 1.0014 (10 800 free dofs).
//! - **Derivatives**: the model of `model_derivatives` (beam 0.08 × 0.02 × 0.02 m, 4 × 1 × 1
//!   cells, two tendons, gravity, a point load) with a neo-Hookean default, an StVK region
//!   (E 3×, another density) and a linear one (another ν): energy → residual, residual →
//!   tangent and tangent × λ → the third-derivative term by central differences, on linear and
//!   quadratic tetrahedra. Tolerance 1e-7 relative (as `model_derivatives`); measured
//!   2.1e-10..5.9e-10. The regions change the residual by 0.49 (P1) and 0.56 (P2) relative.
//! - **Mirror symmetry**: the coarse trunk with a region symmetric about y = 0 keeps its mirror;
//!   a region on the y > 0 side loses it.

use crate::common::beam::Beam;
use crate::common::fd::{derivative_errors, residual_change, smooth};
use nalgebra::Vector3;
use softreach::mesh::faces::boundary_faces;
use softreach::scenario::Scenario;
use softreach::statics::{Model, NewtonSettings, Start, StaticSolver};

const L: f64 = 0.1;
const B: f64 = 0.01;
const L1: f64 = 0.04;
const E1: f64 = 4e6;
const E2: f64 = 1e6;
const RHO1: f64 = 3000.0;
const RHO2: f64 = 1000.0;

fn bar(order: usize, gravity: f64) -> Model {
    let text = format!(
        r#"
[mesh]
generator = "beam"
order = {order}
size = [{L}, {B}, {B}]
cells = [10, 2, 2]

[material]
model = "linear"
young = {E2}
poisson = 0.0
density = {RHO2}

[[material.region]]
name = "stiff"
young = {E1}
density = {RHO1}
box = [[-1.0, -1.0, -1.0], [{L1}, 1.0, 1.0]]

[loads]
gravity = [{gravity}, 0.0, 0.0]
"#
    );
    Scenario::parse(&text, None)
        .unwrap()
        .build_model()
        .unwrap()
        .0
}

/// Solve `model` at rest and return the node displacements.
fn displacements(model: &Model) -> Vec<Vector3<f64>> {
    let mut solver = StaticSolver::new(model, NewtonSettings::default()).unwrap();
    let eq = solver.solve(model, &[], Start::Rest).unwrap();
    assert!(eq.converged);
    model.displacements(&eq.q)
}

/// Worst |u_node − u_exact(x)| over the nodes, relative to the exact tip displacement.
fn worst(model: &Model, d: &[Vector3<f64>], exact: impl Fn(f64) -> f64) -> f64 {
    let tip = exact(L);
    model
        .mesh
        .nodes
        .iter()
        .zip(d)
        .map(|(p, u)| (u - Vector3::new(exact(p.x), 0.0, 0.0)).norm() / tip)
        .fold(0.0, f64::max)
}

#[test]
fn two_materials_in_series_stretch_as_two_springs() {
    let (f, area) = (1.0, B * B);
    let exact = |x: f64| {
        if x <= L1 {
            f * x / (E1 * area)
        } else {
            f * L1 / (E1 * area) + f * (x - L1) / (E2 * area)
        }
    };
    for order in [1, 2] {
        let model = bar(order, 0.0);
        let counts = model.element_materials.counts(model.mesh.n_tets());
        assert_eq!(
            counts,
            vec![6 * 6 * 4, 6 * 4 * 4],
            "P{order}: elements per material"
        );
        // The consistent load of the traction f / A on the end face x = L.
        let mut fe = model.fe().clone();
        fe.f_ext.iter_mut().for_each(|v| *v = 0.0);
        let mesh = &model.mesh;
        let mut total = 0.0;
        for face in boundary_faces(mesh, |_| true) {
            if !face[..3]
                .iter()
                .all(|&n| (mesh.nodes[n].x - L).abs() < 1e-12)
            {
                continue;
            }
            let [a, b, c] = [0, 1, 2].map(|k| mesh.nodes[face[k]]);
            let share = f / area * (b - a).cross(&(c - a)).norm() / 2.0 / 3.0;
            // 3-node faces: a third at each corner; 6-node (flat) faces: a third at each edge
            // node, nothing at the corners.
            let loaded = if face.len() == 6 {
                &face[3..]
            } else {
                &face[..3]
            };
            for &n in loaded {
                let dof = fe.dof_map[3 * n];
                fe.f_ext[dof as usize] += share;
                total += share;
            }
        }
        assert!((total - f).abs() < 1e-12, "load {total}");
        let model = Model::from(fe);
        let d = displacements(&model);
        let err = worst(&model, &d, exact);
        println!(
            "P{order} bar in tension: tip {:.6e} m (series springs {:.6e} m), worst node {err:.2e} of the tip",
            d.iter()
                .zip(&model.mesh.nodes)
                .filter(|(_, p)| (p.x - L).abs() < 1e-12)
                .map(|(u, _)| u.x)
                .fold(0.0, f64::max),
            exact(L)
        );
        assert!(err < 1e-9, "P{order}: worst node {err:e} of the tip");
    }
}

#[test]
fn a_bar_of_two_densities_hangs_by_each_ones_weight() {
    let g = 9.81;
    // u(x) = ∫_0^x n / E with n(s) = g ∫_s^L ρ, the axial force per area.
    let exact = |rho1: f64| {
        move |x: f64| {
            let l2 = L - L1;
            if x <= L1 {
                g / E1 * (rho1 * (L1 * x - x * x / 2.0) + RHO2 * l2 * x)
            } else {
                let u1 = g / E1 * (rho1 * L1 * L1 / 2.0 + RHO2 * l2 * L1);
                u1 + g * RHO2 / E2 * (L * (x - L1) - (x * x - L1 * L1) / 2.0)
            }
        }
    };
    let model = bar(2, g);
    let d = displacements(&model);
    let err = worst(&model, &d, exact(RHO1));
    // The first part at the default's density instead: the check can fail.
    let wrong = worst(&model, &d, exact(RHO2));
    println!(
        "P2 bar under its weight: tip {:.6e} m, worst node {err:.2e} of the tip ({wrong:.2e} against one density)",
        exact(RHO1)(L)
    );
    assert!(err < 1e-9, "worst node {err:e} of the tip");
    assert!(wrong > 1e-2, "{wrong:e}");
}

#[test]
fn a_bilayer_cantilever_bends_as_its_transformed_section() {
    let (l, h, p) = (1.0, 0.05, 1.0);
    let (e1, e2) = (1e6, 3e6);
    let beam = Beam {
        order: 2,
        l,
        h,
        cells: [40, 2, 4],
        material: "linear",
        young: e1,
        poisson: 0.0,
    };
    let text = format!(
        "{}{}[[material.region]]\nname = \"top\"\nyoung = {e2}\nbox = [[-1.0, -1.0, {}], [2.0, 2.0, 2.0]]\n",
        beam.text(),
        beam.tip_load(p),
        h / 2.0
    );
    let (model, _) = Scenario::parse(&text, None).unwrap().build_model().unwrap();
    let counts = model.element_materials.counts(model.mesh.n_tets());
    assert_eq!(counts[0], counts[1], "two equal layers: {counts:?}");
    let mut solver = StaticSolver::new(&model, NewtonSettings::default()).unwrap();
    let eq = solver.solve(&model, &[], Start::Rest).unwrap();
    assert!(eq.converged);
    let delta = model
        .f_ext
        .iter()
        .zip(&eq.q)
        .map(|(f, q)| f * q)
        .sum::<f64>()
        / p;
    // The transformed section: two layers of area b h/2 at z = h/4 and 3h/4.
    let (area, i_own) = (h * h / 2.0, h * (h / 2.0).powi(3) / 12.0);
    let (z1, z2) = (h / 4.0, 3.0 * h / 4.0);
    let zn = (e1 * z1 + e2 * z2) / (e1 + e2);
    let ei = e1 * (i_own + area * (z1 - zn).powi(2)) + e2 * (i_own + area * (z2 - zn).powi(2));
    let theory = p * l.powi(3) / (3.0 * ei);
    let naive = p * l.powi(3) / (3.0 * 0.5 * (e1 + e2) * h.powi(4) / 12.0);
    let ratio = delta / theory;
    println!(
        "bilayer cantilever: {} free dofs, neutral axis at {zn:.5} m (of h = {h}), δ = {delta:.6e} m, transformed section {theory:.6e} m, ratio {ratio:.5}; mean modulus {naive:.6e} m, ratio {:.4}",
        model.n_free,
        delta / naive
    );
    assert!((ratio - 1.0).abs() < 0.01, "δ/δ_theory = {ratio:.5}");
    assert!(
        (delta / naive - 1.0).abs() > 0.1,
        "the mean modulus must not pass"
    );
}

fn regions_model(order: usize) -> Model {
    let text = format!(
        r#"
[mesh]
generator = "beam"
order = {order}
size = [0.08, 0.02, 0.02]
cells = [4, 1, 1]

[material]
model = "neo-hookean"
young = 1e5
poisson = 0.3
density = 1000.0

[[material.region]]
model = "stvk"
young = 3e5
density = 2500.0
box = [[0.02, -1, -1], [0.04, 1, 1]]

[[material.region]]
model = "linear"
poisson = 0.1
box = [[0.06, -1, -1], [0.08, 1, 1]]

[loads]
gravity = [0.0, 0.0, -9.81]
[[loads.point]]
at = [0.08, 0.01, 0.01]
force = [0.0, 0.02, -0.05]

[fixed]
box = [[0.0, 0.0, 0.0], [0.0, 0.02, 0.02]]

[[tendon]]
points = [[0.0, 0.01, 0.017], [0.02, 0.01, 0.017], [0.04, 0.01, 0.017], [0.06, 0.01, 0.017], [0.08, 0.01, 0.017]]
max_tension = 2.0

[[tendon]]
points = [[-0.01, 0.016, 0.01], [0.02, 0.016, 0.01], [0.04, 0.016, 0.01], [0.06, 0.016, 0.01], [0.08, 0.016, 0.01]]
max_tension = 2.0
"#
    );
    Scenario::parse(&text, None)
        .unwrap()
        .build_model()
        .unwrap()
        .0
}

#[test]
fn derivatives_of_a_three_material_model_agree_with_finite_differences() {
    let u = [0.6, 0.4];
    let tol = 1e-7;
    for order in [1, 2] {
        let model = regions_model(order);
        let counts = model.element_materials.counts(model.mesh.n_tets());
        assert_eq!(counts, vec![12, 6, 6], "P{order}");
        let n = model.n_free;
        let q = smooth(n, 1e-3, 0.0);
        // The regions matter: the homogeneous model's residual is far off.
        let mut plain = model.fe().clone();
        plain.element_materials = Default::default();
        let plain = Model::from(plain);
        let off = residual_change(&model, &plain, &q, &u);
        assert!(
            off > 1e-2,
            "P{order}: the regions change the residual by {off:e} only"
        );

        let lambda = smooth(n, 1.0, 3.0);
        derivative_errors(&model, &q, &u, &lambda, 1e-7).assert_below(
            tol,
            &format!("P{order} three materials (regions move r by {off:.2e})"),
        );
    }
}

#[test]
fn a_mirror_needs_mirrored_materials() {
    let base = std::fs::read_to_string("scenarios/trunk-small.toml").unwrap();
    let with = |bbox: &str| {
        let text = format!("{base}\n[[material.region]]\nyoung = 3.6e7\nbox = {bbox}\n");
        let (model, _) = Scenario::parse(&text, None).unwrap().build_model().unwrap();
        let n = model.element_materials.counts(model.mesh.n_tets())[1];
        assert!(n > 0 && n < model.mesh.n_tets(), "{bbox}: {n} elements");
        softreach::fem::symmetry::symmetries(&model)
    };
    let symmetric = with("[[-1.0, -1.0, 0.0], [1.0, 1.0, 0.05]]");
    assert_eq!(symmetric.len(), 1, "{symmetric:?}");
    assert_eq!(symmetric[0].plane(), "y = 0");
    let one_side = with("[[-1.0, 0.0, 0.0], [1.0, 1.0, 0.05]]");
    assert!(one_side.is_empty(), "{one_side:?}");
}
