//! Whole-model derivatives against finite differences, and frame indifference of the hyperelastic
//! models.
//!
//! Reference: the definitions in `src/fem/model.rs`: the residual is the gradient of the total
//! potential energy, `r = ∇_q Π(q; u)`, and the tangent its Hessian, `K = ∇_q r` (symmetric), with
//! `∂Π/∂u_k = L_k(q)` and `∂r/∂u_k = ∇L_k(q)`. Frame indifference: for `x = R X + c` with `R` a
//! rotation, `W(R) = 0` and `P(R) = 0` for StVK and neo-Hookean (not for the linear model).
//!
//! Mesh: beam generator, box 0.08 × 0.02 × 0.02 m, cells 4 × 1 × 1 (24 tets, 20 nodes), with
//! linear (4-node) and with quadratic (10-node, 89 nodes) tetrahedra: every check runs on both.
//! BCs: derivative checks clamp the x = 0 face (48 free dofs); the rigid-motion checks fix only the
//! corner node at the origin (57 free dofs) and rotate about it, plus an element-level check
//! (no supports at all) with a rotation about an arbitrary point and a translation.
//! Loads: gravity, a point load at the tip, two tendons (top and side, guides at every cell face).
//! Parameters: E = 1e5 Pa, ν = 0.3, ρ = 1000 kg/m³, tensions u = (0.6, 0.4) N; q is the Newton
//! equilibrium plus a smooth perturbation of ~1 mm (5 % of the cell size), strains up to ~10 %.
//! Tolerances: central differences with step 1e-7 m (q) and 1e-6 N (u); relative errors
//! (norm of the difference over the norm of the exact value, and the worst tangent entry over
//! the largest one) below 1e-7; measured 3e-12..2.5e-10 (q) and 1e-9 (u). The tendon part of the
//! tangent is ~1e-3 of it, so a missing or wrong tendon Hessian would fail by four decades.
//! Rigid motions (30°–150° rotations): energy below 1e-12 μV and forces below 1e-12 μ·(cell
//! face area); the linear model must give a visibly non-zero energy (the check can fail).

use nalgebra::{Matrix3, Rotation3, Vector3};
use softreach::fem::assembly::NONE;
use softreach::fem::element::Elements;
use softreach::fem::material::{Material, MaterialModel};
use softreach::fem::model::{ModelScratch, norm};
use softreach::mesh::TetMesh;
use softreach::mesh::generate;
use softreach::scenario::Scenario;
use softreach::statics::Model;
use softreach::statics::{NewtonSettings, Start, StaticSolver};

use crate::common::fd;
use fd::{diff_norm, energy_gradient, residual};

const MODELS: [(&str, MaterialModel); 3] = [
    ("linear", MaterialModel::Linear),
    ("stvk", MaterialModel::Stvk),
    ("neo-hookean", MaterialModel::NeoHookean),
];

const E: f64 = 1.0e5;
const NU: f64 = 0.3;
/// Relative tolerance of the finite-difference checks.
const TOL: f64 = 1e-7;

/// Element orders every check runs on.
const ORDERS: [usize; 2] = [1, 2];

fn scenario(order: usize, material: &str, fixed: &str) -> String {
    format!(
        r#"
[mesh]
generator = "beam"
order = {order}
size = [0.08, 0.02, 0.02]
cells = [4, 1, 1]

[material]
model = "{material}"
young = {E}
poisson = {NU}
density = 1000.0

[loads]
gravity = [0.0, 0.0, -9.81]
[[loads.point]]
at = [0.08, 0.01, 0.01]
force = [0.0, 0.02, -0.05]

[fixed]
box = {fixed}

[[tendon]]
points = [[0.0, 0.01, 0.017], [0.02, 0.01, 0.017], [0.04, 0.01, 0.017], [0.06, 0.01, 0.017], [0.08, 0.01, 0.017]]
max_tension = 2.0

[[tendon]]
points = [[-0.01, 0.016, 0.01], [0.02, 0.016, 0.01], [0.04, 0.016, 0.01], [0.06, 0.016, 0.01], [0.08, 0.016, 0.01]]
max_tension = 2.0
"#
    )
}

fn clamped_model(order: usize, material: &str) -> Model {
    let text = scenario(order, material, "[[0.0, 0.0, 0.0], [0.0, 0.02, 0.02]]");
    Scenario::parse(&text, None)
        .unwrap()
        .build_model()
        .unwrap()
        .0
}

/// Equilibrium at `u` plus a smooth, deterministic perturbation (amplitude `amp` m).
fn test_point(model: &Model, u: &[f64], amp: f64) -> Vec<f64> {
    let mut solver = StaticSolver::new(model, NewtonSettings::default()).unwrap();
    let eq = solver.solve(model, u, Start::Rest).unwrap();
    assert!(eq.converged);
    let mut q = eq.q;
    for (i, qi) in q.iter_mut().enumerate() {
        let t = i as f64;
        *qi += amp * ((1.3 * t).sin() + 0.5 * (0.37 * t + 1.0).cos());
    }
    q
}

/// Full symmetric tangent (n × n, row-major) from the lower-triangle values.
fn dense_tangent(model: &Model, k: &[f64]) -> Vec<f64> {
    let n = model.n_free;
    let mut m = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            if let Some(s) = model.pattern.slot(i, j) {
                m[i * n + j] = k[s];
            }
        }
    }
    m
}

#[test]
fn energy_residual_tangent_agree_with_finite_differences() {
    let u = [0.6, 0.4];
    let h = 1e-7;
    for (order, (name, _)) in ORDERS.iter().flat_map(|&o| MODELS.map(|m| (o, m))) {
        let model = clamped_model(order, name);
        let n = model.n_free;
        // The x = 0 face is clamped: its 4 corners (and, quadratic, its 5 mid-edge nodes).
        let clamped = if order == 1 { 4 } else { 9 };
        assert_eq!(n, 3 * (model.mesh.n_nodes() - clamped));
        let q = test_point(&model, &u, 1e-3);
        let mut s = ModelScratch::default();

        // Exact residual and tangent, and the tangent's consistency with the pattern product.
        let mut r = vec![0.0; n];
        let mut k = vec![0.0; model.pattern.nnz()];
        model
            .assemble_into(&q, &u, 1.0, &mut r, Some(&mut k), &mut s)
            .unwrap();
        let r_only = residual(&model, &q, &u);
        assert_eq!(
            r, r_only,
            "{name}: residual with and without the tangent differ"
        );
        let kd = dense_tangent(&model, &k);
        let x: Vec<f64> = (0..n).map(|i| (0.7 * i as f64).cos()).collect();
        let mut y = vec![0.0; n];
        model.pattern.sym_mul_add(&k, &x, &mut y);
        let y_dense: Vec<f64> = (0..n)
            .map(|i| (0..n).map(|j| kd[i * n + j] * x[j]).sum())
            .collect();
        assert!(
            diff_norm(&y, &y_dense) <= 1e-12 * norm(&y_dense),
            "{name}: sym_mul_add"
        );

        // Energy → residual, every dof.
        let r_fd = energy_gradient(&model, &q, &u, h);
        let e_r = diff_norm(&r_fd, &r) / norm(&r);
        // Residual → tangent, full matrix (column j = ∂r/∂q_j).
        let mut k_fd = vec![0.0; n * n];
        for j in 0..n {
            let (mut qp, mut qm) = (q.clone(), q.clone());
            qp[j] += h;
            qm[j] -= h;
            let (rp, rm) = (residual(&model, &qp, &u), residual(&model, &qm, &u));
            for i in 0..n {
                k_fd[i * n + j] = (rp[i] - rm[i]) / (2.0 * h);
            }
        }
        let e_k = diff_norm(&k_fd, &kd) / norm(&kd);
        let kmax = kd.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let worst = (0..n * n)
            .map(|p| (k_fd[p] - kd[p]).abs())
            .fold(0.0, f64::max)
            / kmax;
        // The FD tangent must be symmetric by itself (conservative loads), and vanish outside
        // the pattern.
        let asym = (0..n)
            .flat_map(|i| (0..n).map(move |j| (i, j)))
            .map(|(i, j)| (k_fd[i * n + j] - k_fd[j * n + i]).abs())
            .fold(0.0, f64::max)
            / kmax;
        let outside = (0..n)
            .flat_map(|i| (0..n).map(move |j| (i, j)))
            .filter(|&(i, j)| model.pattern.slot(i, j).is_none())
            .map(|(i, j)| k_fd[i * n + j].abs())
            .fold(0.0, f64::max)
            / kmax;

        // Tensions: ∂Π/∂u_k = L_k and ∂r/∂u_k = ∇L_k.
        let lengths = model.actuator_values(&q, &mut s);
        let mut e_u: f64 = 0.0;
        for kt in 0..u.len() {
            let hu = 1e-6;
            let (mut up, mut um) = (u.to_vec(), u.to_vec());
            up[kt] += hu;
            um[kt] -= hu;
            let dl = (model.energy(&q, &up, 1.0, &mut s).unwrap()
                - model.energy(&q, &um, 1.0, &mut s).unwrap())
                / (2.0 * hu);
            e_u = e_u.max((dl - lengths[kt]).abs() / lengths[kt]);
            let (rp, rm) = (residual(&model, &q, &up), residual(&model, &q, &um));
            let dr: Vec<f64> = rp
                .iter()
                .zip(&rm)
                .map(|(a, b)| (a - b) / (2.0 * hu))
                .collect();
            let mut g = vec![0.0; n];
            model.actuator_gradient_into(kt, &q, &mut g, &mut s);
            e_u = e_u.max(diff_norm(&dr, &g) / norm(&g));
        }
        println!(
            "P{order} {name:12} ‖r‖ {:.3e} N, E→r rel {e_r:.2e}; ‖K‖ {:.3e} N/m, r→K rel {e_k:.2e} (worst entry {worst:.2e}), FD asym {asym:.2e}, outside pattern {outside:.2e}; u-derivatives {e_u:.2e}",
            norm(&r),
            norm(&kd)
        );
        assert!(norm(&r) > 1e-2, "{name}: q should be far from equilibrium");
        assert!(e_r < TOL, "{name}: energy → residual rel err {e_r:e}");
        assert!(
            e_k < TOL && worst < TOL,
            "{name}: residual → tangent rel err {e_k:e}, worst {worst:e}"
        );
        assert!(
            asym < TOL && outside < TOL,
            "{name}: FD asym {asym:e}, outside {outside:e}"
        );
        assert!(e_u < TOL, "{name}: tension derivatives {e_u:e}");
        // The tendons' share of the tangent is far above the tolerance: the check sees it.
        let mut k0 = vec![0.0; model.pattern.nnz()];
        model
            .assemble_into(&q, &[0.0, 0.0], 1.0, &mut r, Some(&mut k0), &mut s)
            .unwrap();
        let share = diff_norm(&k, &k0) / norm(&k);
        println!("P{order} {name:12} tendon share of the tangent {share:.2e}");
        assert!(
            share > 1e3 * TOL,
            "{name}: tendon Hessian too small to be tested ({share:e})"
        );
    }
}

fn rotation(axis: [f64; 3], deg: f64) -> Matrix3<f64> {
    Rotation3::new(Vector3::from(axis).normalize() * deg.to_radians()).into_inner()
}

/// Model level: rotate the whole mesh about the single fixed node (the origin corner).
#[test]
fn rigid_rotation_about_the_fixed_node_gives_no_energy_and_no_force() {
    for (order, (name, model_kind)) in ORDERS.iter().flat_map(|&o| MODELS.map(|m| (o, m))) {
        let text = scenario(order, name, "[[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]");
        let model = Scenario::parse(&text, None)
            .unwrap()
            .build_model()
            .unwrap()
            .0;
        assert_eq!(
            model.n_free,
            3 * (model.mesh.n_nodes() - 1),
            "only the corner node is fixed"
        );
        let (mu, _) = model.material.lame();
        let volume = model.mesh.volume();
        let face = 0.02 * 0.02;
        for (axis, deg) in [
            ([1.0, 2.0, 3.0], 150.0),
            ([0.0, 1.0, 0.0], 90.0),
            ([-1.0, 0.3, 0.2], 30.0),
        ] {
            let rot = rotation(axis, deg);
            let mut q = vec![0.0; model.n_free];
            for (node, xn) in model.mesh.nodes.iter().enumerate() {
                let d = rot * xn - xn;
                for i in 0..3 {
                    let k = model.dof_map[3 * node + i];
                    if k != NONE {
                        q[k as usize] = d[i];
                    }
                }
            }
            let mut s = ModelScratch::default();
            // No tension, no dead load: Π is the strain energy alone, r the internal forces.
            let w = model.energy(&q, &[0.0, 0.0], 0.0, &mut s).unwrap();
            let mut r = vec![0.0; model.n_free];
            model
                .assemble_into(&q, &[0.0, 0.0], 0.0, &mut r, None, &mut s)
                .unwrap();
            let fmax = r.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            println!(
                "P{order} {name:12} rotation {deg:5.1}°: W/(μV) = {:.2e}, max|f|/(μ A) = {:.2e}",
                w / (mu * volume),
                fmax / (mu * face)
            );
            if model_kind == MaterialModel::Linear {
                // The small-strain model is not frame-indifferent: a 30° rotation already stores
                // energy of order μ V θ⁴. This keeps the check honest.
                assert!(
                    w / (mu * volume) > 1e-4,
                    "{name}: linear model should not be invariant"
                );
            } else {
                assert!(w.abs() < 1e-12 * mu * volume, "{name} {deg}°: W = {w:e} J");
                assert!(
                    fmax < 1e-12 * mu * face,
                    "{name} {deg}°: max force {fmax:e} N"
                );
            }
        }
    }
}

/// Element level, no supports: x = R (X − X_c) + X_c + c on every element of a beam mesh.
#[test]
#[allow(non_snake_case)]
fn rigid_motion_of_free_elements_gives_no_energy_and_no_force() {
    let raw = generate::beam([0.08, 0.02, 0.02], [4, 1, 1]).unwrap();
    let (linear, _) = TetMesh::try_new(raw, 1.0, None).unwrap();
    for mesh in [linear.clone(), linear.elevate(|_, _, mid| mid)] {
        rigid_motion_of_free_elements(&mesh);
    }
}

#[allow(non_snake_case)]
fn rigid_motion_of_free_elements(mesh: &TetMesh) {
    let elements = Elements::try_new(mesh).unwrap();
    let centre = Vector3::new(0.3, -0.2, 0.5);
    let shift = Vector3::new(-1.0, 2.5, 0.7);
    for model in [MaterialModel::Stvk, MaterialModel::NeoHookean] {
        let mat = Material::try_new(model, E, NU, 0.0).unwrap();
        let (mu, _) = mat.lame();
        for (axis, deg) in [([1.0, 2.0, 3.0], 170.0), ([0.0, 0.0, 1.0], 45.0)] {
            let rot = rotation(axis, deg);
            let disp: Vec<Vector3<f64>> = mesh
                .nodes
                .iter()
                .map(|X| rot * (X - centre) + centre + shift - X)
                .collect();
            let mut w = 0.0;
            let mut forces = vec![Vector3::zeros(); mesh.n_nodes()];
            let mut f_err: f64 = 0.0;
            for el in elements.iter() {
                let mut fe = [0.0; 30];
                for g in 0..el.weights.len() {
                    let F = el.deformation_gradient(g, &disp);
                    f_err = f_err.max((F - rot).norm());
                    w += el.weights[g] * mat.energy_density(&F).unwrap();
                    el.accumulate_forces(g, &mat.first_piola(&F).unwrap(), &mut fe);
                }
                for (a, &node) in el.nodes.iter().enumerate() {
                    forces[node] += Vector3::new(fe[3 * a], fe[3 * a + 1], fe[3 * a + 2]);
                }
            }
            let fmax = forces.iter().map(|f| f.norm()).fold(0.0, f64::max);
            println!(
                "{model:?} {deg}°: ‖F − R‖ {f_err:.1e}, W/(μV) {:.1e}, max|f|/(μ A) {:.1e}",
                w / (mu * mesh.volume()),
                fmax / (mu * 4e-4)
            );
            // Displacements of ~1 m on 0.02 m elements: F carries ~1e-14 round-off.
            assert!(f_err < 1e-12, "{model:?}: F differs from R by {f_err:e}");
            assert!(
                w.abs() < 1e-12 * mu * mesh.volume(),
                "{model:?} {deg}°: W = {w:e}"
            );
            assert!(fmax < 1e-12 * mu * 4e-4, "{model:?} {deg}°: force {fmax:e}");
        }
    }
}
