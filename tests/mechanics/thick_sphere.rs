//! A thick-walled sphere under internal pressure against Lamé's solution.
//!
//! Reference (linear elasticity, e.g. Timoshenko & Goodier, *Theory of Elasticity*, §141): a
//! sphere of inner radius a and outer radius b with internal pressure p displaces radially by
//! `u(r) = p a³ / (E (b³ − a³)) · [(1 − 2ν) r + (1 + ν) b³ / (2 r²)]`.
//!
//! Model: one octant of the shell (x, y, z ≥ 0) on symmetry supports: the nodes on each plane
//! x = 0, y = 0, z = 0 hold that component (rollers), so the octant is the whole sphere's
//! solution. Mesh: the octant's spherical triangle split into n² triangles (a barycentric grid
//! projected onto the sphere), extruded radially in m layers into prisms, each prism cut into
//! three tetrahedra by the vertex-index rule that keeps neighbouring prisms conforming;
//! quadratic, with every mid-edge node on its sphere (curved faces). The cavity is the inner
//! surface r = a, open along the three symmetry planes: its rims are held in planes through the
//! centre, so the missing lids add nothing to V.
//! Parameters: a = 0.01 m, b = 0.02 m, E = 1e5 Pa, ν = 0.3 and 0.45, p = 50 Pa (p/E = 5e-4:
//! the geometric nonlinearity of the follower load and of the linear model's deformed guide
//! geometry is of that order), linear material, no gravity.
//! Check: the mean radial displacement of the inner and of the outer surface's corner nodes
//! within 1 % of Lamé at the two meshes n × m = 6 × 3 and 10 × 5, the finer one closer, and
//! on the finer one their spread (max − min over the surface) below 1 % too.
//! Measured (`cargo test --release --test mechanics thick_sphere -- --nocapture`): ν = 0.3:
//! 0.12 % / 0.32 % (inner / outer) at 6 × 3, 0.04 % / 0.00 % at 10 × 5 (spreads 0.4 %, 0.2 %);
//! ν = 0.45: 0.87 % / 0.51 %, then 0.17 % / 0.05 % (spreads 0.8 %, 0.4 %).

use crate::common::shells::octant_shell;
use nalgebra::Vector3;
use softreach::actuation::{Actuator, Cavity};
use softreach::fem::material::{Material, MaterialModel};
use softreach::fem::model::ModelParts;
use softreach::mesh::faces::boundary_faces;
use softreach::mesh::locate::PointLocator;
use softreach::statics::{Model, NewtonSettings, Start, StaticSolver};

const A: f64 = 0.01;
const B: f64 = 0.02;
const E: f64 = 1.0e5;
const P: f64 = 50.0;

fn model(n: usize, m: usize, nu: f64) -> Model {
    let mesh = octant_shell(A, B, n, m);
    let tol = 1e-9 * B;
    let fixed: Vec<[bool; 3]> = mesh
        .nodes
        .iter()
        .map(|p| [p.x.abs() < tol, p.y.abs() < tol, p.z.abs() < tol])
        .collect();
    let on_inner = |f: &Vec<usize>| f.iter().all(|&v| (mesh.nodes[v].norm() - A).abs() < 1e-9);
    let wall: Vec<Vec<usize>> = boundary_faces(&mesh, |_| true)
        .into_iter()
        .filter(on_inner)
        .collect();
    let cavity = Cavity::new("inner", wall, (0.0, 1e3), &mesh.nodes, &fixed).unwrap();
    let effector = PointLocator::new(&mesh)
        .locate(
            &mesh,
            &(Vector3::new(1.0, 1.0, 1.0).normalize() * (0.5 * (A + B))),
        )
        .unwrap();
    let parts = ModelParts {
        mesh,
        material: Material::try_new(MaterialModel::Linear, E, nu, 0.0).unwrap(),
        element_materials: Default::default(),
        fixed,
        gravity: Vector3::zeros(),
        point_loads: vec![],
        actuators: vec![Actuator::from(cavity)],
        effector,
    };
    Model::try_new(parts).unwrap()
}

fn lame(r: f64, nu: f64) -> f64 {
    P * A.powi(3) / (E * (B.powi(3) - A.powi(3)))
        * ((1.0 - 2.0 * nu) * r + (1.0 + nu) * B.powi(3) / (2.0 * r * r))
}

/// Mean and spread (max − min) of the radial displacement of the corner nodes at radius `r`.
fn radial(model: &Model, q: &[f64], r: f64) -> (f64, f64) {
    let d = model.displacements(q);
    let corners = model.mesh.corner_flags();
    let ur: Vec<f64> = (0..model.mesh.n_nodes())
        .filter(|&n| corners[n] && (model.mesh.nodes[n].norm() - r).abs() < 1e-9)
        .map(|n| d[n].dot(&model.mesh.nodes[n].normalize()))
        .collect();
    let mean = ur.iter().sum::<f64>() / ur.len() as f64;
    let (lo, hi) = ur
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    (mean, hi - lo)
}

#[test]
fn inner_and_outer_displacements_match_lame() {
    for nu in [0.3, 0.45] {
        let mut errors = Vec::new();
        let mut spreads = Vec::new();
        for (n, m) in [(6, 3), (10, 5)] {
            let model = model(n, m, nu);
            let mut solver = StaticSolver::new(&model, NewtonSettings::default()).unwrap();
            let eq = solver.solve(&model, &[P], Start::Rest).unwrap();
            assert!(eq.converged);
            let mut worst = 0.0f64;
            for r in [A, B] {
                let (mean, spread) = radial(&model, &eq.q, r);
                let want = lame(r, nu);
                let e = (mean - want).abs() / want;
                eprintln!(
                    "ν = {nu}, {n} × {m}: r = {r}: u_r {mean:.6e} m (spread {:.2e}), Lamé {want:.6e} m, error {:.3} %",
                    spread / want,
                    100.0 * e
                );
                assert!(
                    e < 0.01,
                    "ν = {nu}, {n} × {m}, r = {r}: {:.3} % off",
                    100.0 * e
                );
                // On the finer mesh every node, not only the mean, is within 1 %.
                if n == 10 {
                    assert!(
                        spread < 0.01 * want,
                        "ν = {nu}, r = {r}: spread {spread:e} m"
                    );
                }
                spreads.push(spread / want);
                worst = worst.max(e);
            }
            errors.push(worst);
        }
        assert!(
            errors[1] <= errors[0],
            "ν = {nu}: finer mesh not closer: {errors:?}"
        );
    }
}
