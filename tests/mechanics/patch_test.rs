//! Patch test: an affine displacement field on an irregular mesh is an exact equilibrium of the
//! discrete problem, with exactly uniform stress, for linear (4-node) and for quadratic
//! (10-node) tetrahedra.
//!
//! Reference: the patch test of Irons (Bazeley, Cheung, Irons & Zienkiewicz 1965; Zienkiewicz &
//! Taylor, *The Finite Element Method*, vol. 1, ch. 9): with `u = G X` everywhere, every element
//! has `F = I + G`, so `P = P(F)` is the same everywhere and the internal force at an interior
//! node, `P Σ_e ∫ ∇N_a^e`, vanishes (the element gradients around a node sum to the closed
//! surface integral of `N_a n`). At a boundary node it equals the consistent nodal traction
//! `Σ_faces P (A n)_f ∫_f N_a / A_f` of the uniform stress: `1/3` at the corners of a linear
//! face; `0` at the corners and `1/3` at the mid-edge nodes of a straight quadratic face. The stresses are checked against closed forms
//! written out here (independent of `src/fem/material`):
//! linear `P = 2μ ε + λ tr ε I`, StVK `P = F (2μ E + λ tr E I)`,
//! neo-Hookean `P = μ (F − F⁻ᵀ) + λ ln J F⁻ᵀ`.
//!
//! Mesh: beam generator, box 1.0 × 0.8 × 0.8 m, cells 5 × 4 × 4 (h = 0.2 m, 480 tets, 150
//! nodes, 36 interior), every node coordinate that is not on the box boundary moved by a
//! deterministic pseudo-random amount uniform in ±0.2 h (face and edge nodes slide within their
//! face or edge), all elements still positively oriented (smallest volume 0.40 of the unperturbed
//! h³/6). The quadratic mesh is the same mesh elevated (straight-sided, mid-edge nodes at the
//! midpoints of the distorted edges, so the 4-point rule integrates ∇N_a exactly).
//! BCs: the corner node at the origin is fixed (the field vanishes there); `q` is the affine
//! field at every other node. No loads, no tendons.
//! Parameters: E = 1e6 Pa, ν = 0.3; `F = R(35° about (1, 2, 2)) · U` with U a stretch/shear of
//! 5–20 % (det F ≈ 1.05).
//! Tolerances: interior residuals below 1e-10 of the largest boundary nodal force; boundary
//! forces equal the consistent tractions to 1e-10 relative; every element's F equal to I + G to
//! 1e-13 and P to the closed form to 1e-10 relative (measured: 2e-15..1.3e-14). A quadratic field must
//! leave interior residuals above 1e-3 (the test can fail).

use nalgebra::{Matrix3, Rotation3, Vector3};
use softreach::fem::assembly::NONE;
use softreach::fem::material::{Material, MaterialModel};
use softreach::fem::model::{ModelParts, ModelScratch};
use softreach::mesh::generate;
use softreach::mesh::locate::PointLocator;
use softreach::mesh::{EDGES, Order, RawMesh, TetMesh};
use softreach::statics::Model;
use std::collections::HashMap;

const SIZE: [f64; 3] = [1.0, 0.8, 0.8];
const CELLS: [usize; 3] = [5, 4, 4];
const H: f64 = 0.2;

/// Deterministic uniform numbers in [-1, 1) (64-bit LCG, high bits).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

fn on_boundary(p: &[f64; 3], d: usize) -> bool {
    p[d] == 0.0 || p[d] == SIZE[d]
}

fn irregular_mesh(order: Order) -> TetMesh {
    let mut raw: RawMesh = generate::beam(SIZE, CELLS).unwrap();
    let mut rng = Lcg(20240607);
    for p in &mut raw.nodes {
        let fixed: [bool; 3] = [0, 1, 2].map(|d| on_boundary(p, d));
        for d in 0..3 {
            let r = rng.next();
            if !fixed[d] {
                p[d] += 0.2 * H * r;
            }
        }
    }
    let (mesh, report) = TetMesh::try_new(raw, 1.0, None).unwrap();
    assert!(
        report.reoriented.is_empty(),
        "perturbation inverted elements {:?}",
        report.reoriented
    );
    match order {
        Order::Linear => mesh,
        Order::Quadratic => mesh.elevate(|_, _, mid| mid),
    }
}

fn build(mesh: TetMesh, model: MaterialModel) -> Model {
    let n = mesh.n_nodes();
    let mut fixed = vec![[false; 3]; n];
    let origin = mesh
        .nodes
        .iter()
        .position(|p| p.norm() == 0.0)
        .expect("corner node at the origin");
    fixed[origin] = [true; 3];
    let effector = PointLocator::new(&mesh)
        .locate(&mesh, &Vector3::new(0.5, 0.4, 0.4))
        .unwrap();
    let parts = ModelParts {
        mesh,
        material: Material::try_new(model, 1.0e6, 0.3, 0.0).unwrap(),
        element_materials: Default::default(),
        fixed,
        gravity: Vector3::zeros(),
        point_loads: vec![],
        actuators: vec![],
        effector,
    };
    Model::try_new(parts).unwrap()
}

#[allow(non_snake_case)]
fn deformation() -> Matrix3<f64> {
    let U = Matrix3::new(1.20, 0.10, -0.05, 0.10, 0.95, 0.08, -0.05, 0.08, 0.92);
    let R =
        Rotation3::new(Vector3::new(1.0, 2.0, 2.0).normalize() * 35f64.to_radians()).into_inner();
    R * U
}

/// Closed-form first Piola–Kirchhoff stress (Pa).
#[allow(non_snake_case)]
fn analytic_P(model: MaterialModel, mu: f64, lambda: f64, F: &Matrix3<f64>) -> Matrix3<f64> {
    let I = Matrix3::identity();
    match model {
        MaterialModel::Linear => {
            let eps = (F + F.transpose()) * 0.5 - I;
            eps * (2.0 * mu) + I * (lambda * eps.trace())
        }
        MaterialModel::Stvk => {
            let E = (F.transpose() * F - I) * 0.5;
            F * (E * (2.0 * mu) + I * (lambda * E.trace()))
        }
        MaterialModel::NeoHookean => {
            let Finv_t = F.try_inverse().unwrap().transpose();
            (F - Finv_t) * mu + Finv_t * (lambda * F.determinant().ln())
        }
    }
}

/// Free-dof vector of the nodal field `u(X)`.
fn field(model: &Model, u: impl Fn(&Vector3<f64>) -> Vector3<f64>) -> Vec<f64> {
    let mut q = vec![0.0; model.n_free];
    for (node, x) in model.mesh.nodes.iter().enumerate() {
        let d = u(x);
        for i in 0..3 {
            let k = model.dof_map[3 * node + i];
            if k != NONE {
                q[k as usize] = d[i];
            }
        }
    }
    q
}

/// Σ over boundary faces of `P (A n) ∫N_a/A` at each node: the consistent load of traction P N.
#[allow(non_snake_case)]
fn consistent_traction(mesh: &TetMesh, P: &Matrix3<f64>) -> Vec<Vector3<f64>> {
    // Mid-edge node of each corner pair (quadratic meshes).
    let mut mid: HashMap<(usize, usize), usize> = HashMap::new();
    for (t, m) in mesh.tets.iter().zip(&mesh.edge_nodes) {
        for (k, [i, j]) in EDGES.iter().enumerate() {
            mid.insert((t[*i].min(t[*j]), t[*i].max(t[*j])), m[k]);
        }
    }
    let quadratic = mesh.order() == Order::Quadratic;
    let mut faces: HashMap<[usize; 3], (usize, [usize; 3], usize)> = HashMap::new();
    for t in &mesh.tets {
        for opp in 0..4 {
            let f: Vec<usize> = (0..4).filter(|&a| a != opp).map(|a| t[a]).collect();
            let mut key = [f[0], f[1], f[2]];
            key.sort_unstable();
            faces
                .entry(key)
                .or_insert((0, [f[0], f[1], f[2]], t[opp]))
                .0 += 1;
        }
    }
    let mut out = vec![Vector3::zeros(); mesh.n_nodes()];
    for (_, (count, f, opp)) in faces {
        if count != 1 {
            continue;
        }
        let [a, b, c] = f.map(|i| mesh.nodes[i]);
        let mut an = (b - a).cross(&(c - a)) * 0.5;
        if an.dot(&(a - mesh.nodes[opp])) < 0.0 {
            an = -an;
        }
        if quadratic {
            for (a, b) in [(f[0], f[1]), (f[1], f[2]), (f[0], f[2])] {
                out[mid[&(a.min(b), a.max(b))]] += P * an / 3.0;
            }
        } else {
            for &v in &f {
                out[v] += P * an / 3.0;
            }
        }
    }
    out
}

#[test]
fn affine_field_is_an_exact_equilibrium_with_uniform_stress_linear() {
    patch_test(Order::Linear);
}

#[test]
fn affine_field_is_an_exact_equilibrium_with_uniform_stress_quadratic() {
    patch_test(Order::Quadratic);
}

#[allow(non_snake_case)]
fn patch_test(order: Order) {
    let mesh = irregular_mesh(order);
    let vmin = (0..mesh.n_tets())
        .map(|e| mesh.tet_volume(e))
        .fold(f64::INFINITY, f64::min);
    let boundary: Vec<bool> = mesh
        .nodes
        .iter()
        .map(|p| (0..3).any(|d| p[d] == 0.0 || p[d] == SIZE[d]))
        .collect();
    let n_interior = boundary.iter().filter(|&&b| !b).count();
    if order == Order::Linear {
        assert_eq!(n_interior, 4 * 3 * 3);
    }
    println!(
        "{} nodes, {} tets, {n_interior} interior nodes, min volume / (h³/6) = {:.3}",
        mesh.n_nodes(),
        mesh.n_tets(),
        vmin / (H * H * H / 6.0)
    );
    let F = deformation();
    let G = F - Matrix3::identity();
    for model_kind in [
        MaterialModel::Linear,
        MaterialModel::Stvk,
        MaterialModel::NeoHookean,
    ] {
        let model = build(mesh.clone(), model_kind);
        let (mu, lambda) = model.material.lame();
        let P = analytic_P(model_kind, mu, lambda, &F);
        let q = field(&model, |X| G * X);
        let mut r = vec![0.0; model.n_free];
        let mut s = ModelScratch::default();
        model
            .assemble_into(&q, &[], 0.0, &mut r, None, &mut s)
            .unwrap();

        // Nodal forces: zero inside, the consistent traction on the boundary.
        let traction = consistent_traction(&model.mesh, &P);
        let force = |node: usize| Vector3::from_fn(|i, _| r[model.dof_map[3 * node + i] as usize]);
        let free: Vec<usize> = (0..model.mesh.n_nodes())
            .filter(|&n| model.dof_map[3 * n] != NONE)
            .collect();
        let fmax = free.iter().map(|&n| force(n).norm()).fold(0.0, f64::max);
        let interior = free
            .iter()
            .filter(|&&n| !boundary[n])
            .map(|&n| force(n).norm())
            .fold(0.0, f64::max)
            / fmax;
        let bnd = free
            .iter()
            .filter(|&&n| boundary[n])
            .map(|&n| (force(n) - traction[n]).norm())
            .fold(0.0, f64::max)
            / fmax;

        // Element stresses.
        let d = model.displacements(&q);
        let (mut f_err, mut p_err): (f64, f64) = (0.0, 0.0);
        for el in model.elements.iter() {
            for g in 0..el.weights.len() {
                let Fe = el.deformation_gradient(g, &d);
                f_err = f_err.max((Fe - F).norm());
                let Pe = model.material.first_piola(&Fe).unwrap();
                p_err = p_err.max((Pe - P).norm() / P.norm());
            }
        }
        println!(
            "{model_kind:?}: max interior |f| / max |f| = {interior:.1e}, boundary vs traction {bnd:.1e}, max ‖F_e − F‖ = {f_err:.1e}, max ‖P_e − P(F)‖/‖P‖ = {p_err:.1e} (‖P‖ = {:.3e} Pa)",
            P.norm()
        );
        assert!(
            interior < 1e-10,
            "{model_kind:?}: interior residual {interior:e}"
        );
        assert!(
            bnd < 1e-10,
            "{model_kind:?}: boundary forces vs traction {bnd:e}"
        );
        assert!(f_err < 1e-13, "{model_kind:?}: F error {f_err:e}");
        assert!(p_err < 1e-10, "{model_kind:?}: P error {p_err:e}");

        // Negative control: a quadratic field is not reproduced, interior nodes carry force.
        // (Cubic: a quadratic field is in the quadratic elements' span.)
        let q2 = field(&model, |X| {
            G * X + Vector3::new(0.0, 0.0, 0.3 * X.x * X.x * X.x)
        });
        model
            .assemble_into(&q2, &[], 0.0, &mut r, None, &mut s)
            .unwrap();
        let f2 = |node: usize| Vector3::from_fn(|i, _| r[model.dof_map[3 * node + i] as usize]);
        let fmax2 = free.iter().map(|&n| f2(n).norm()).fold(0.0, f64::max);
        let interior2 = free
            .iter()
            .filter(|&&n| !boundary[n])
            .map(|&n| f2(n).norm())
            .fold(0.0, f64::max)
            / fmax2;
        println!("{model_kind:?}: quadratic field, max interior |f| / max |f| = {interior2:.2e}");
        assert!(
            interior2 > 1e-3,
            "{model_kind:?}: a non-affine field should not be in equilibrium"
        );
    }
}
