//! A closed-end thick-walled cylinder under internal pressure against Lamé's solution.
//!
//! Reference (linear elasticity, e.g. Timoshenko & Goodier, *Theory of Elasticity*, §28): a
//! tube of inner radius a and outer radius b with internal pressure p has
//! `σ_r = A − C/r²`, `σ_θ = A + C/r²`, `A = p a² / (b² − a²)`, `C = p a² b² / (b² − a²)`;
//! with closed ends the end caps carry the axial force p π a², so away from them
//! `σ_z = A` and, from Hooke's law `ε_θ = u/r = (σ_θ − ν (σ_r + σ_z)) / E`, the radial
//! displacement is `u(r) = [(1 − 2ν) A r + (1 + ν) C / r] / E`.
//!
//! Model: a quarter of the tube (x, y ≥ 0) of half-length L, its mid-plane z = 0 a symmetry
//! plane, closed at z = L by a solid end cap of thickness t (the cap's region r ≤ b,
//! L ≤ z ≤ L + t). Supports: the nodes on x = 0, y = 0 and z = 0 hold that component
//! (rollers), so the quarter is the whole closed tube's solution and nothing else holds it.
//! The cavity is the inner wall r = a (0 ≤ z ≤ L) with the cap's inner face z = L (r ≤ a):
//! open only along x = 0, y = 0 and z = 0, planes through the origin across which its nodes
//! are held, so the missing lids add nothing to V (the rule of `src/actuation/cavity.rs`).
//! Its pressure loads the cap's inner face too, which is what closes the ends.
//! Mesh: the quarter disc r ≤ b in polar rings (n_in rings in r ≤ a around a fan at the axis,
//! n_w rings through the wall, n_θ sectors), extruded in z (n_z layers in the tube, the
//! annulus only; 2 in the cap, the whole disc), prisms cut into three tetrahedra by the
//! vertex-index rule; quadratic, with mid-edge nodes between nodes of one radius on that
//! circle (curved walls).
//! Parameters: a = 0.01 m, b = 0.02 m, L = 0.08 m, t = 0.01 m, E = 1e5 Pa, ν = 0.3 and 0.45,
//! p = 50 Pa, linear material, no gravity. The cap disturbs the tube near it as a damped
//! oscillation (printed along z: on the finer mesh at ν = 0.3, u_r at r = a is 80 % low at the
//! cap, 2 % high 0.027 m from it, and within 0.1 % of its mid-plane value from 0.05 m on), so
//! the mid-plane, 0.08 m from the cap, is the far field.
//! Check: the mean radial displacement of the inner and outer wall's corner nodes on the
//! mid-plane z = 0 within 1 % of Lamé, on two meshes (6 sectors, 2 + 3 rings, 8 layers: 5818
//! free DOFs; 8, 3 + 4, 12: 13746), the finer one closer; on the finer one every such node
//! within 1 %.
//! Measured (`cargo test --release --test mechanics thick_cylinder -- --nocapture`): ν = 0.3:
//! 0.20 % / 0.15 % (inner / outer), then 0.13 % / 0.02 %; ν = 0.45: 0.13 % / 0.40 %, then
//! 0.09 % / 0.15 % (spreads on the finer mesh at most 0.4 %).

use nalgebra::Vector3;
use softreach::actuation::{Actuator, Cavity};
use softreach::fem::material::{Material, MaterialModel};
use softreach::fem::model::ModelParts;
use softreach::mesh::faces::boundary_faces;
use softreach::mesh::locate::PointLocator;
use softreach::mesh::{RawMesh, TetMesh};
use softreach::statics::{Model, NewtonSettings, Start, StaticSolver};
use std::f64::consts::FRAC_PI_2;

const A: f64 = 0.01;
const B: f64 = 0.02;
const L: f64 = 0.08;
const T: f64 = 0.01;
const E: f64 = 1.0e5;
const P: f64 = 50.0;

/// Mesh sizes: sectors, rings inside r ≤ a, rings through the wall, layers along the tube.
#[derive(Debug, Clone, Copy)]
struct Sizes {
    n_t: usize,
    n_in: usize,
    n_w: usize,
    n_z: usize,
}

/// The quarter tube with its end cap, quadratic with curved walls.
fn closed_quarter_tube(s: Sizes) -> TetMesh {
    // Rings: 0 is the axis (one node), 1..=n_in up to r = a, then the wall up to r = b.
    let rings = s.n_in + s.n_w;
    let radius = |j: usize| {
        if j <= s.n_in {
            A * j as f64 / s.n_in as f64
        } else {
            A + (B - A) * (j - s.n_in) as f64 / s.n_w as f64
        }
    };
    let per_ring = s.n_t + 1;
    let id = |j: usize, i: usize| {
        if j == 0 {
            0
        } else {
            1 + (j - 1) * per_ring + i
        }
    };
    let mut disc: Vec<[f64; 2]> = vec![[0.0, 0.0]];
    for j in 1..=rings {
        for i in 0..=s.n_t {
            let th = FRAC_PI_2 * i as f64 / s.n_t as f64;
            disc.push([radius(j) * th.cos(), radius(j) * th.sin()]);
        }
    }
    // Triangles of the quarter disc, each marked whether it lies in the wall (a ≤ r ≤ b).
    let mut tris: Vec<([usize; 3], bool)> = Vec::new();
    for i in 0..s.n_t {
        tris.push(([0, id(1, i), id(1, i + 1)], false));
    }
    for j in 2..=rings {
        let wall = j > s.n_in;
        for i in 0..s.n_t {
            tris.push(([id(j - 1, i), id(j, i), id(j, i + 1)], wall));
            tris.push(([id(j - 1, i), id(j, i + 1), id(j - 1, i + 1)], wall));
        }
    }
    // Levels in z: the tube's, then the cap's two layers.
    let mut zs: Vec<f64> = (0..=s.n_z).map(|l| L * l as f64 / s.n_z as f64).collect();
    zs.extend([L + 0.5 * T, L + T]);
    let nd = disc.len();
    let mut raw = RawMesh::default();
    for &z in &zs {
        for p in &disc {
            raw.nodes.push([p[0], p[1], z]);
        }
    }
    for l in 0..zs.len() - 1 {
        let in_cap = l >= s.n_z;
        for (t, wall) in &tris {
            if !wall && !in_cap {
                continue;
            }
            let mut v = *t;
            v.sort_unstable();
            let (bot, top) = (|g: usize| l * nd + g, |g: usize| (l + 1) * nd + g);
            let [i, j, k] = v;
            raw.tets.push([bot(i), bot(j), bot(k), top(i)]);
            raw.tets.push([bot(j), bot(k), top(i), top(j)]);
            raw.tets.push([bot(k), top(i), top(j), top(k)]);
        }
    }
    let (mesh, _) = TetMesh::try_new(raw, 1.0, None).unwrap();
    let rho = |p: &Vector3<f64>| p.x.hypot(p.y);
    mesh.elevate(|pa, pb, mid| {
        let (ra, rb) = (rho(pa), rho(pb));
        if ra > 0.0 && (ra - rb).abs() < 1e-9 * B {
            let h = mid.x.hypot(mid.y);
            Vector3::new(mid.x * ra / h, mid.y * ra / h, mid.z)
        } else {
            mid
        }
    })
}

fn model(s: Sizes, nu: f64) -> Model {
    let mesh = closed_quarter_tube(s);
    let tol = 1e-9 * B;
    let fixed: Vec<[bool; 3]> = mesh
        .nodes
        .iter()
        .map(|p| [p.x.abs() < tol, p.y.abs() < tol, p.z.abs() < tol])
        .collect();
    let rho = |v: usize| mesh.nodes[v].x.hypot(mesh.nodes[v].y);
    let in_wall = |f: &Vec<usize>| {
        f.iter()
            .all(|&v| (rho(v) - A).abs() < tol && mesh.nodes[v].z <= L + tol)
            || f.iter()
                .all(|&v| (mesh.nodes[v].z - L).abs() < tol && rho(v) <= A + tol)
    };
    let wall: Vec<Vec<usize>> = boundary_faces(&mesh, |_| true)
        .into_iter()
        .filter(in_wall)
        .collect();
    let cavity = Cavity::new("bore", wall, (0.0, 1e3), &mesh.nodes, &fixed).unwrap();
    let effector = PointLocator::new(&mesh)
        .locate(&mesh, &Vector3::new(B, 0.0, 0.0))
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

/// Lamé's closed-end radial displacement (m) at radius r.
fn lame(r: f64, nu: f64) -> f64 {
    let d = B * B - A * A;
    let (a, c) = (P * A * A / d, P * A * A * B * B / d);
    ((1.0 - 2.0 * nu) * a * r + (1.0 + nu) * c / r) / E
}

/// Mean and spread (max − min) of the radial displacement of the corner nodes at radius `r`
/// on the plane z = `z`.
fn radial(model: &Model, q: &[f64], r: f64, z: f64) -> (f64, f64) {
    let d = model.displacements(q);
    let corners = model.mesh.corner_flags();
    let tol = 1e-9 * B;
    let ur: Vec<f64> = (0..model.mesh.n_nodes())
        .filter(|&n| {
            let x = model.mesh.nodes[n];
            corners[n] && (x.x.hypot(x.y) - r).abs() < tol && (x.z - z).abs() < tol
        })
        .map(|n| {
            let x = model.mesh.nodes[n];
            let e = Vector3::new(x.x, x.y, 0.0).normalize();
            d[n].dot(&e)
        })
        .collect();
    assert!(!ur.is_empty(), "no corner nodes at r = {r}, z = {z}");
    let mean = ur.iter().sum::<f64>() / ur.len() as f64;
    let (lo, hi) = ur
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    (mean, hi - lo)
}

#[test]
fn inner_and_outer_displacements_match_closed_end_lame() {
    let coarse = Sizes {
        n_t: 6,
        n_in: 2,
        n_w: 3,
        n_z: 8,
    };
    let fine = Sizes {
        n_t: 8,
        n_in: 3,
        n_w: 4,
        n_z: 12,
    };
    for nu in [0.3, 0.45] {
        let mut errors = Vec::new();
        for s in [coarse, fine] {
            let model = model(s, nu);
            let mut solver = StaticSolver::new(&model, NewtonSettings::default()).unwrap();
            let eq = solver.solve(&model, &[P], Start::Rest).unwrap();
            assert!(eq.converged);
            let mut worst = 0.0f64;
            for r in [A, B] {
                let want = lame(r, nu);
                // Along the tube, to show where the cap's disturbance has died out.
                for l in 0..=s.n_z {
                    let z = L * l as f64 / s.n_z as f64;
                    let (mean, _) = radial(&model, &eq.q, r, z);
                    eprintln!(
                        "ν = {nu}, {s:?}: r = {r}, z = {z:.3}: u_r {mean:.6e} m, {:+.3} %",
                        100.0 * (mean - want) / want
                    );
                }
                let (mean, spread) = radial(&model, &eq.q, r, 0.0);
                let e = (mean - want).abs() / want;
                eprintln!(
                    "ν = {nu}, {} free dofs: r = {r}: u_r {mean:.6e} m (spread {:.2e}), Lamé \
                     {want:.6e} m, error {:.3} %",
                    model.n_free,
                    spread / want,
                    100.0 * e
                );
                assert!(e < 0.01, "ν = {nu}, {s:?}, r = {r}: {:.3} % off", 100.0 * e);
                if s.n_t == fine.n_t {
                    assert!(
                        spread < 0.01 * want,
                        "ν = {nu}, r = {r}: spread {spread:e} m"
                    );
                }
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
