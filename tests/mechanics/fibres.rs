//! Fibre-reinforced materials (`[material] fibres`) against closed forms, finite differences
//! and mirror symmetry.
//!
//! - **A bar stretched along its fibres** (beam generator, 0.1 × 0.01 × 0.01 m, cells
//!   10 × 2 × 2, the x = 0 face held in x only at three points... see `held_bar`; linear
//!   material, ν = 0, E = 1e6 Pa; fibres k = 4e6 Pa): with ν = 0 a uniform end traction σ
//!   gives the uniform strain ε = σ / (E + k) when the fibres run along the bar (they add their
//!   modulus in parallel), σ / E when they run across it (no lateral strain, so they are not
//!   stretched) and σ / E under compression (fibres carry none). The traction is small
//!   (ε ≈ 1e-6) so that the fibres' geometric nonlinearity, O(ε), stays below the tolerance
//!   of 1e-5 relative. Measured: 2.4e-7 along the fibres (the O(ε) geometric term, ε = 2e-7),
//!   below 1e-13 in the other three cases, P1 and P2.
//! - **Derivatives**: the `material_regions` beam with hoop fibres about an axis along x (a
//!   neo-Hookean default with hoops, an StVK region with straight fibres, a linear region
//!   without): energy → residual, residual → tangent and tangent × λ → the third-derivative
//!   term by central differences, P1 and P2, 1e-7 relative as for the other materials; measured
//!   2.6e-11..3.9e-10, the fibres moving the residual by 0.58 (P1) and 0.63 (P2) relative.
//! - **Mirror symmetry**: hoops about the trunk's axis keep its mirror about y = 0; hoops about
//!   a parallel axis off the plane y = 0 lose it.

use crate::common::fd::{derivative_errors, residual_change, smooth};
use softreach::mesh::faces::boundary_faces;
use softreach::scenario::Scenario;
use softreach::statics::{Model, NewtonSettings, Start, StaticSolver};

const L: f64 = 0.1;
const B: f64 = 0.01;
const E: f64 = 1e6;
const K: f64 = 4e6;

/// The bar with fibres `fibres` (a TOML inline table or empty), its x = 0 face clamped (with
/// ν = 0 the clamp constrains nothing the exact solution moves).
fn bar(order: usize, fibres: &str) -> Model {
    let fibres = if fibres.is_empty() {
        String::new()
    } else {
        format!("fibres = {fibres}\n")
    };
    let text = format!(
        r#"
[mesh]
generator = "beam"
order = {order}
size = [{L}, {B}, {B}]
cells = [10, 2, 2]

[material]
model = "linear"
young = {E}
poisson = 0.0
{fibres}
[fixed]
box = [[0.0, 0.0, 0.0], [0.0, {B}, {B}]]
"#
    );
    Scenario::parse(&text, None)
        .unwrap_or_else(|e| panic!("{e}"))
        .build_model()
        .unwrap()
        .0
}

/// The strain along x of the bar under the end traction `sigma` (Pa) on x = L: the mean of
/// u_x / x over the nodes with x > 0, and its worst relative spread.
fn stretch(model: Model, sigma: f64) -> (f64, f64) {
    let mut fe = model.fe().clone();
    fe.f_ext.iter_mut().for_each(|v| *v = 0.0);
    let mesh = fe.mesh.clone();
    for face in boundary_faces(&mesh, |_| true) {
        if !face[..3]
            .iter()
            .all(|&n| (mesh.nodes[n].x - L).abs() < 1e-12)
        {
            continue;
        }
        let [a, b, c] = [0, 1, 2].map(|k| mesh.nodes[face[k]]);
        let share = sigma * (b - a).cross(&(c - a)).norm() / 2.0 / 3.0;
        let loaded = if face.len() == 6 {
            &face[3..]
        } else {
            &face[..3]
        };
        for &n in loaded {
            let dof = fe.dof_map[3 * n];
            fe.f_ext[dof as usize] += share;
        }
    }
    let model = Model::from(fe);
    let mut solver = StaticSolver::new(&model, NewtonSettings::default()).unwrap();
    let eq = solver.solve(&model, &[], Start::Rest).unwrap();
    let d = model.fe().displacements(&eq.q);
    let strains: Vec<f64> = model
        .mesh
        .nodes
        .iter()
        .zip(&d)
        .filter(|(p, _)| p.x > 1e-9)
        .map(|(p, u)| u.x / p.x)
        .collect();
    let mean = strains.iter().sum::<f64>() / strains.len() as f64;
    let spread = strains
        .iter()
        .map(|s| (s / mean - 1.0).abs())
        .fold(0.0, f64::max);
    (mean, spread)
}

#[test]
fn fibres_stiffen_a_bar_only_along_them_and_only_in_tension() {
    let sigma = 1.0; // Pa: ε ≈ 1e-6
    for order in [1, 2] {
        let cases = [
            ("none", "", sigma, sigma / E),
            (
                "along",
                &format!("{{ stiffness = {K}, direction = [1.0, 0.0, 0.0], transition = 0.0 }}")[..],
                sigma,
                sigma / (E + K),
            ),
            (
                "across",
                &format!("{{ stiffness = {K}, direction = [0.0, 1.0, 0.0], transition = 0.0 }}")[..],
                sigma,
                sigma / E,
            ),
            (
                "along, compressed",
                &format!("{{ stiffness = {K}, direction = [1.0, 0.0, 0.0], transition = 0.0 }}")[..],
                -sigma,
                -sigma / E,
            ),
        ];
        for (what, fibres, s, want) in cases {
            let (eps, spread) = stretch(bar(order, fibres), s);
            let err = (eps / want - 1.0).abs();
            println!(
                "P{order} fibres {what}: strain {eps:.6e} (closed form {want:.6e}), error {err:.1e}, spread {spread:.1e}"
            );
            assert!(
                err < 1e-5,
                "P{order} fibres {what}: strain {eps:e}, want {want:e}"
            );
            assert!(spread < 1e-5, "P{order} fibres {what}: spread {spread:e}");
        }
    }
}

/// A beam with hoop fibres, a region of straight ones and a region without, whose fibres take
/// up load over fibre strains from 0 to `transition`.
fn fibred_model(order: usize, transition: f64) -> Model {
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
fibres = {{ stiffness = 1e6, hoop = [1.0, 0.0, 0.0], origin = [0.0, 0.013, 0.007], transition = {transition} }}

[[material.region]]
model = "stvk"
young = 3e5
fibres = {{ stiffness = 5e5, direction = [1.0, 1.0, 0.0], transition = {transition} }}
box = [[0.02, -1, -1], [0.04, 1, 1]]

[[material.region]]
model = "linear"
fibres = {{ stiffness = 0, direction = [1.0, 0.0, 0.0] }}
box = [[0.06, -1, -1], [0.08, 1, 1]]

[loads]
gravity = [0.0, 0.0, -9.81]

[fixed]
box = [[0.0, 0.0, 0.0], [0.0, 0.02, 0.02]]

[[tendon]]
points = [[0.0, 0.01, 0.017], [0.02, 0.01, 0.017], [0.04, 0.01, 0.017], [0.06, 0.01, 0.017], [0.08, 0.01, 0.017]]
max_tension = 2.0
"#
    );
    Scenario::parse(&text, None)
        .unwrap_or_else(|e| panic!("{e}"))
        .build_model()
        .unwrap()
        .0
}

/// Central differences of step 1e-7 against the exact residual, tangent and third-derivative
/// term, with the sharp law (whose tangent jumps at zero fibre strain, where no quadrature
/// point of this state lies) and with a transition of 5 % strain (wide enough that the
/// differences resolve it; the default 0.1 % has `h‴` up to 4000 and its jumps, which a
/// difference straddling the window's ends smears; the material tests check it pointwise).
#[test]
fn derivatives_with_hoop_and_straight_fibres_agree_with_finite_differences() {
    let u = [0.6];
    let tol = 1e-7;
    for (order, transition) in [(1, 0.0), (2, 0.0), (1, 0.05), (2, 0.05)] {
        let model = fibred_model(order, transition);
        assert!(model.material.has_hoops());
        assert!(model.element_materials.regions[1].fibre.is_none());
        let n = model.n_free;
        let q = smooth(n, 1e-3, 0.0);
        // The fibres matter: without them the residual is far off.
        let mut plain = model.fe().clone();
        plain.material.fibre = None;
        plain.element_materials.regions[0].fibre = None;
        plain.point_fibres.clear();
        let plain = Model::from(plain);
        let off = residual_change(&model, &plain, &q, &u);
        assert!(
            off > 1e-2,
            "P{order}, transition {transition}: the fibres change the residual by {off:e} only"
        );

        let lambda = smooth(n, 1.0, 3.0);
        derivative_errors(&model, &q, &u, &lambda, 1e-7).assert_below(
            tol,
            &format!("P{order} fibres, transition {transition} (fibres move r by {off:.2e})"),
        );
    }
}

#[test]
fn hoops_about_the_axis_keep_the_mirror_and_hoops_off_the_plane_lose_it() {
    let base = std::fs::read_to_string("scenarios/trunk-small.toml").unwrap();
    let with = |origin: &str| {
        let text = base.replacen(
            "[material]\n",
            &format!(
                "[material]\nfibres = {{ stiffness = 1e8, hoop = [0.0, 0.0, 1.0], origin = {origin} }}\n"
            ),
            1,
        );
        assert_ne!(text, base);
        let (model, _) = Scenario::parse(&text, None).unwrap().build_model().unwrap();
        assert!(model.material.has_hoops());
        softreach::fem::symmetry::symmetries(&model)
    };
    let on_axis = with("[0.0, 0.0, 0.0]");
    assert_eq!(on_axis.len(), 1, "{on_axis:?}");
    assert_eq!(on_axis[0].plane(), "y = 0");
    // Moved along x (in the mirror plane): still symmetric.
    assert_eq!(with("[0.0004, 0.0, 0.0]").len(), 1);
    // Moved along y: the mirror image's hoops run about another line.
    assert!(with("[0.0, 0.0004, 0.0]").is_empty());
}

#[test]
fn bad_fibre_tables_are_named() {
    let base = std::fs::read_to_string("scenarios/trunk-small.toml").unwrap();
    let err = |fibres: &str| {
        let text = base.replacen(
            "[material]\n",
            &format!("[material]\nfibres = {fibres}\n"),
            1,
        );
        Scenario::parse(&text, None)
            .and_then(|s| s.build_model().map(|_| ()))
            .unwrap_err()
            .to_string()
    };
    let e = err("{ stiffness = -1, hoop = [0.0, 0.0, 1.0] }");
    assert!(
        e.contains("material.fibres.stiffness") && e.contains(">= 0"),
        "{e}"
    );
    let e = err("{ stiffness = 1e8 }");
    assert!(e.contains("material.fibres") && e.contains("hoop"), "{e}");
    let e = err("{ stiffness = 1e8, hoop = [0.0, 0.0, 1.0], direction = [1.0, 0.0, 0.0] }");
    assert!(e.contains("not both"), "{e}");
    let e = err("{ stiffness = 1e8, hoop = [0.0, 0.0, 0.0] }");
    assert!(
        e.contains("material.fibres.hoop") && e.contains("non-zero"),
        "{e}"
    );
    let e = err("{ stiffness = 1e8, direction = [1.0, 0.0, 0.0], origin = [0.0, 0.0, 0.0] }");
    assert!(e.contains("material.fibres.origin"), "{e}");
    for bad in ["-0.001", "1.0", "nan"] {
        let e = err(&format!(
            "{{ stiffness = 1e8, hoop = [0.0, 0.0, 1.0], transition = {bad} }}"
        ));
        assert!(
            e.contains("material.fibres.transition") && e.contains(">= 0 and < 1"),
            "{e}"
        );
    }
}
