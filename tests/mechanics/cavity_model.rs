//! A pressurized cavity inside the model: the energy, residual, tangent and third derivatives
//! of a model with a cavity actuator against finite differences, and the pressure's work on a
//! dilation against Euler's identity for the volume.
//!
//! Reference: the definitions in `src/fem/model.rs` and `src/actuation/mod.rs`: a cavity adds
//! `u g(q)` with `g = −V(q)` to the total potential, so `r = ∇_q Π`, `K = ∇_q r`,
//! `∂Π/∂u = −V` and `∇²(λᵀ r)` is the derivative of `K λ`. V is homogeneous of degree 3 in the
//! node positions about any centre c, so `∇V · (x − c) = 3 V` (Euler); at rest (no strain,
//! no dead load) the residual is the pressure's force alone, `r(0) = −u ∇V`, and
//! `r(0) · (x − c) = −3 u V`.
//!
//! Mesh: beam generator, cube 0.03 m, cells 3 × 3 × 3 (162 tets), the middle cell's six
//! tetrahedra removed: a closed cubic cavity (edge 0.01 m, V = 1e-6 m³) found by
//! `mesh::faces::enclosing_component`; linear and quadratic (elevated) elements. Clamped at
//! x = 0. Material neo-Hookean, E = 1e5 Pa, ν = 0.3, no gravity. Pressure u = 5 kPa (bounds
//! 0..10 kPa). q: a smooth displacement field of ~0.3 mm (3 % of the cell).
//! Tolerances: central differences, step 1e-7 m (q) and 1e-3 Pa (u), relative errors below
//! 1e-6; the identities to 1e-12 relative.

use nalgebra::Vector3;
use softreach::actuation::{Actuator, Cavity};
use softreach::fem::assembly::NONE;
use softreach::fem::hessian::HessianScratch;
use softreach::fem::material::{Material, MaterialModel};
use softreach::fem::model::{ModelParts, ModelScratch};
use softreach::mesh::faces::enclosing_component;
use softreach::mesh::locate::PointLocator;
use softreach::mesh::{Order, TetMesh, generate};
use softreach::statics::Model;

use crate::common::fd::{diff_norm, residual};

const TOL: f64 = 1e-6;
const U: f64 = 5.0e3;

fn hollow_cube(order: Order) -> TetMesh {
    let raw = generate::beam([0.03, 0.03, 0.03], [3, 3, 3]).unwrap();
    let (mut mesh, _) = TetMesh::try_new(raw, 1.0, None).unwrap();
    let in_middle = |e: usize, m: &TetMesh| {
        let c: Vector3<f64> = m.tets[e].iter().map(|&n| m.nodes[n]).sum::<Vector3<f64>>() / 4.0;
        c.iter().all(|&v| v > 0.01 && v < 0.02)
    };
    let keep: Vec<usize> = (0..mesh.tets.len())
        .filter(|&e| !in_middle(e, &mesh))
        .collect();
    assert_eq!(keep.len(), 162 - 6);
    mesh.tets = keep.iter().map(|&e| mesh.tets[e]).collect();
    match order {
        Order::Linear => mesh,
        Order::Quadratic => mesh.elevate(|_, _, m| m),
    }
}

fn model(order: Order) -> Model {
    let mesh = hollow_cube(order);
    let fixed: Vec<[bool; 3]> = mesh.nodes.iter().map(|p| [p.x.abs() < 1e-12; 3]).collect();
    let wall = enclosing_component(&mesh, &Vector3::new(0.015, 0.015, 0.015)).unwrap();
    assert_eq!(wall.len(), 12);
    let cavity = Cavity::new("c1", wall, (0.0, 1.0e4), &mesh.nodes, &fixed).unwrap();
    let effector = PointLocator::new(&mesh)
        .locate(&mesh, &Vector3::new(0.025, 0.015, 0.015))
        .unwrap();
    let parts = ModelParts {
        mesh,
        material: Material::try_new(MaterialModel::NeoHookean, 1.0e5, 0.3, 0.0).unwrap(),
        element_materials: Default::default(),
        fixed,
        gravity: Vector3::zeros(),
        point_loads: vec![],
        actuators: vec![Actuator::from(cavity)],
        effector,
    };
    Model::try_new(parts).unwrap()
}

/// A smooth displacement field on the free dofs (~0.3 mm).
fn field(model: &Model, phase: f64) -> Vec<f64> {
    let mut q = vec![0.0; model.n_free];
    for (n, p) in model.mesh.nodes.iter().enumerate() {
        for i in 0..3 {
            let d = model.dof_map[3 * n + i];
            if d != NONE {
                let s = 100.0 * p[(i + 1) % 3] + 70.0 * p[(i + 2) % 3] + phase * (i + 1) as f64;
                q[d as usize] = 3e-4 * (p.x / 0.03) * s.sin();
            }
        }
    }
    q
}

fn tangent_times(model: &Model, k: &[f64], d: &[f64]) -> Vec<f64> {
    let mut y = vec![0.0; model.n_free];
    model.pattern.sym_mul_add(k, d, &mut y);
    y
}

fn rel(a: &[f64], b: &[f64]) -> f64 {
    diff_norm(a, b) / softreach::fem::model::norm(b).max(f64::MIN_POSITIVE)
}

#[test]
fn cavity_model_derivatives_agree_with_finite_differences() {
    for order in [Order::Linear, Order::Quadratic] {
        let m = model(order);
        let mut s = ModelScratch::default();
        let q = field(&m, 0.3);
        let d = field(&m, 1.1);
        let u = [U];
        let h = 1e-7;
        let plus: Vec<f64> = q.iter().zip(&d).map(|(a, b)| a + h * b).collect();
        let minus: Vec<f64> = q.iter().zip(&d).map(|(a, b)| a - h * b).collect();
        // Energy → residual.
        let r = residual(&m, &q, &u);
        let de = (m.energy(&plus, &u, 1.0, &mut s).unwrap()
            - m.energy(&minus, &u, 1.0, &mut s).unwrap())
            / (2.0 * h);
        let rd: f64 = r.iter().zip(&d).map(|(a, b)| a * b).sum();
        assert!(
            (de - rd).abs() <= TOL * rd.abs(),
            "{order:?}: dΠ·d {de} vs r·d {rd}"
        );
        // Residual → tangent.
        let mut k = vec![0.0; m.pattern.nnz()];
        let mut r0 = vec![0.0; m.n_free];
        m.assemble_into(&q, &u, 1.0, &mut r0, Some(&mut k), &mut s)
            .unwrap();
        let fd: Vec<f64> = residual(&m, &plus, &u)
            .iter()
            .zip(residual(&m, &minus, &u))
            .map(|(a, b)| (a - b) / (2.0 * h))
            .collect();
        let kd = tangent_times(&m, &k, &d);
        let e = rel(&kd, &fd);
        assert!(e <= TOL, "{order:?}: K·d off by {e:.2e}");
        // Without the cavity's stiffness the tangent is visibly wrong: the check can fail.
        let mut k_no = vec![0.0; m.pattern.nnz()];
        m.assemble_into(&q, &[0.0], 1.0, &mut r0, Some(&mut k_no), &mut s)
            .unwrap();
        let fd0: Vec<f64> = residual(&m, &plus, &[0.0])
            .iter()
            .zip(residual(&m, &minus, &[0.0]))
            .map(|(a, b)| (a - b) / (2.0 * h))
            .collect();
        let pressure_part: Vec<f64> = fd.iter().zip(&fd0).map(|(a, b)| a - b).collect();
        assert!(
            softreach::fem::model::norm(&pressure_part)
                > 1e3 * TOL * softreach::fem::model::norm(&fd),
            "{order:?}: the pressure's stiffness is too small to be checked"
        );
        // ∂Π/∂u = g = −V.
        let hu = 1e-3;
        let du = (m.energy(&q, &[U + hu], 1.0, &mut s).unwrap()
            - m.energy(&q, &[U - hu], 1.0, &mut s).unwrap())
            / (2.0 * hu);
        let g = m.actuator_values(&q, &mut s)[0];
        assert!(g < 0.0);
        assert!(
            (du - g).abs() <= TOL * g.abs(),
            "{order:?}: ∂Π/∂u {du} vs g {g}"
        );
        // ∂r/∂u = ∇g.
        let mut grad = vec![0.0; m.n_free];
        m.actuator_gradient_into(0, &q, &mut grad, &mut s);
        let fdu: Vec<f64> = residual(&m, &q, &[U + hu])
            .iter()
            .zip(residual(&m, &q, &[U - hu]))
            .map(|(a, b)| (a - b) / (2.0 * hu))
            .collect();
        assert!(
            rel(&grad, &fdu) <= TOL,
            "{order:?}: ∇g off by {:.2e}",
            rel(&grad, &fdu)
        );
        // ∇²(λᵀ r) · d against the derivative of K λ along d.
        let lambda = field(&m, 2.7);
        let mut hs = HessianScratch::default();
        let mut hv = vec![0.0; m.pattern.nnz()];
        m.residual_hessian_into(&q, &u, &lambda, &mut hv, &mut hs)
            .unwrap();
        let hd = tangent_times(&m, &hv, &d);
        let k_at = |x: &[f64]| {
            let mut kk = vec![0.0; m.pattern.nnz()];
            let mut rr = vec![0.0; m.n_free];
            m.assemble_into(
                x,
                &u,
                1.0,
                &mut rr,
                Some(&mut kk),
                &mut ModelScratch::default(),
            )
            .unwrap();
            tangent_times(&m, &kk, &lambda)
        };
        let fdh: Vec<f64> = k_at(&plus)
            .iter()
            .zip(k_at(&minus))
            .map(|(a, b)| (a - b) / (2.0 * h))
            .collect();
        let e = rel(&hd, &fdh);
        assert!(e <= TOL, "{order:?}: ∇²(λᵀr)·d off by {e:.2e}");
        // The actuator's Hessian-vector product against differences of its gradient.
        let mut hvec = vec![0.0; m.n_free];
        m.actuator_hessian_vector_into(0, &q, &d, &mut hvec, &mut hs);
        let grad_at = |x: &[f64]| {
            let mut g = vec![0.0; m.n_free];
            m.actuator_gradient_into(0, x, &mut g, &mut ModelScratch::default());
            g
        };
        let fdg: Vec<f64> = grad_at(&plus)
            .iter()
            .zip(grad_at(&minus))
            .map(|(a, b)| (a - b) / (2.0 * h))
            .collect();
        assert!(
            rel(&hvec, &fdg) <= TOL,
            "{order:?}: ∇²g·d off by {:.2e}",
            rel(&hvec, &fdg)
        );
    }
}

#[test]
fn pressure_at_rest_does_the_work_of_euler_s_identity() {
    for order in [Order::Linear, Order::Quadratic] {
        let m = model(order);
        let mut s = ModelScratch::default();
        let zero = vec![0.0; m.n_free];
        let r = residual(&m, &zero, &[U]);
        let c = Vector3::new(0.015, 0.015, 0.015);
        // The dilation about c on the free dofs (the wall's nodes are all free).
        let mut dil = vec![0.0; m.n_free];
        for (n, p) in m.mesh.nodes.iter().enumerate() {
            for i in 0..3 {
                let d = m.dof_map[3 * n + i];
                if d != NONE {
                    dil[d as usize] = p[i] - c[i];
                }
            }
        }
        let v = -m.actuator_values(&zero, &mut s)[0];
        assert!((v - 1e-6).abs() < 1e-18, "{order:?}: V = {v}");
        let work: f64 = r.iter().zip(&dil).map(|(a, b)| a * b).sum();
        assert!(
            (work + 3.0 * U * v).abs() <= 1e-12 * 3.0 * U * v,
            "{order:?}: r(0)·(x − c) = {work}, −3 u V = {}",
            -3.0 * U * v
        );
    }
}

#[test]
fn cavity_walls_are_oriented_and_open_ones_refused() {
    let mesh = hollow_cube(Order::Quadratic);
    let fixed: Vec<[bool; 3]> = mesh.nodes.iter().map(|p| [p.x.abs() < 1e-12; 3]).collect();
    let wall = enclosing_component(&mesh, &Vector3::new(0.015, 0.015, 0.015)).unwrap();
    // Given inward, the wall is turned outward: V > 0 either way.
    let inward: Vec<Vec<usize>> = wall
        .iter()
        .map(|f| softreach::mesh::faces::reversed(f))
        .collect();
    for faces in [wall.clone(), inward] {
        let c = Cavity::new("c1", faces, (0.0, 1.0e4), &mesh.nodes, &fixed).unwrap();
        assert!((c.surface.volume(&mesh.nodes) - 1e-6).abs() < 1e-18);
    }
    // A wall with a face missing is open on free nodes: refused, naming the cavity and edges.
    let open: Vec<Vec<usize>> = wall[1..].to_vec();
    let e = Cavity::new("c1", open, (0.0, 1.0e4), &mesh.nodes, &fixed)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("cavity c1") && e.contains("open") && e.contains('-'),
        "{e}"
    );
    // Bad bounds.
    let e = Cavity::new("c1", wall, (1.0, 0.0), &mesh.nodes, &fixed)
        .unwrap_err()
        .to_string();
    assert!(e.contains("pressure range"), "{e}");
}
