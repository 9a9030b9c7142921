//! Pressurized test bodies: a spherical shell (one octant, or the whole shell made of eight
//! mirrored octants), quadratic with curved faces; its symmetry supports, inner wall and
//! model; a legacy VTK writer for a scenario file; and an equilibrium at a prescribed cavity
//! volume, which traces a pressure–volume curve through and past a pressure maximum.
//!
//! Mesh: the octant's spherical triangle (x, y, z ≥ 0) split into n² triangles (a barycentric
//! grid projected onto the sphere), extruded radially in m layers from r = a to r = b into
//! prisms, each prism cut into three tetrahedra by the vertex-index rule that keeps
//! neighbouring prisms conforming; quadratic, with every mid-edge node on the sphere of its
//! edge's mean radius.

use nalgebra::Vector3;
use softreach::actuation::{Actuator, Cavity};
use softreach::fem::material::Material;
use softreach::fem::model::{ModelParts, ModelScratch, norm};
use softreach::mesh::faces::boundary_faces;
use softreach::mesh::locate::PointLocator;
use softreach::mesh::{RawMesh, TetMesh};
use softreach::statics::Model;
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

/// The octant's corner nodes and linear tetrahedra (see the module docs).
fn octant_corners(a: f64, b: f64, n: usize, m: usize) -> RawMesh {
    let mut grid: HashMap<(usize, usize), usize> = HashMap::new();
    let mut dirs: Vec<Vector3<f64>> = Vec::new();
    for i in 0..=n {
        for j in 0..=n - i {
            let k = n - i - j;
            grid.insert((i, j), dirs.len());
            dirs.push(Vector3::new(i as f64, j as f64, k as f64).normalize());
        }
    }
    let ng = dirs.len();
    let radius = |l: usize| a + (b - a) * l as f64 / m as f64;
    let mut raw = RawMesh::default();
    for l in 0..=m {
        for d in &dirs {
            let p = d * radius(l);
            raw.nodes.push([p.x, p.y, p.z]);
        }
    }
    let mut tris: Vec<[usize; 3]> = Vec::new();
    for i in 0..n {
        for j in 0..n - i {
            tris.push([grid[&(i, j)], grid[&(i + 1, j)], grid[&(i, j + 1)]]);
            if i + j + 1 < n {
                tris.push([grid[&(i + 1, j)], grid[&(i + 1, j + 1)], grid[&(i, j + 1)]]);
            }
        }
    }
    for l in 0..m {
        for t in &tris {
            let mut s = *t;
            s.sort_unstable();
            let (bot, top) = (|g: usize| l * ng + g, |g: usize| (l + 1) * ng + g);
            let [i, j, k] = s;
            raw.tets.push([bot(i), bot(j), bot(k), top(i)]);
            raw.tets.push([bot(j), bot(k), top(i), top(j)]);
            raw.tets.push([bot(k), top(i), top(j), top(k)]);
        }
    }
    raw
}

/// Elevated to quadratic with every mid-edge node on the sphere of its edge's mean radius.
fn on_spheres(raw: RawMesh) -> TetMesh {
    let (mesh, _) = TetMesh::try_new(raw, 1.0, None).unwrap();
    mesh.elevate(|pa, pb, mid| mid.normalize() * (0.5 * (pa.norm() + pb.norm())))
}

/// One octant (x, y, z ≥ 0) of the shell a ≤ r ≤ b: n² triangles per sphere, m layers.
pub fn octant_shell(a: f64, b: f64, n: usize, m: usize) -> TetMesh {
    on_spheres(octant_corners(a, b, n, m))
}

/// The whole shell a ≤ r ≤ b: the octant mirrored into all eight, nodes on the cut planes
/// shared. Its inner wall is a closed surface.
pub fn full_shell(a: f64, b: f64, n: usize, m: usize) -> TetMesh {
    let oct = octant_corners(a, b, n, m);
    let mut raw = RawMesh::default();
    let mut index: HashMap<[i64; 3], usize> = HashMap::new();
    let key = |p: [f64; 3]| p.map(|c| (c * 1e12 / b).round() as i64);
    for signs in 0..8u32 {
        let s = [0, 1, 2].map(|i| if signs & (1 << i) != 0 { -1.0 } else { 1.0 });
        let map: Vec<usize> = oct
            .nodes
            .iter()
            .map(|p| {
                let q = [s[0] * p[0], s[1] * p[1], s[2] * p[2]];
                *index.entry(key(q)).or_insert_with(|| {
                    raw.nodes.push(q);
                    raw.nodes.len() - 1
                })
            })
            .collect();
        let flips = s.iter().filter(|&&c| c < 0.0).count();
        for t in &oct.tets {
            let mut u = t.map(|v| map[v]);
            if flips % 2 == 1 {
                u.swap(0, 1); // a reflection reverses the orientation
            }
            raw.tets.push(u);
        }
    }
    on_spheres(raw)
}

/// Per node, the components held by the symmetry supports: component i where x_i = 0.
pub fn symmetry_supports(mesh: &TetMesh) -> Vec<[bool; 3]> {
    let tol = 1e-9 * mesh.nodes.iter().map(|p| p.norm()).fold(0.0, f64::max);
    mesh.nodes
        .iter()
        .map(|p| [p.x.abs() < tol, p.y.abs() < tol, p.z.abs() < tol])
        .collect()
}

/// The boundary faces on the inner sphere r = a.
pub fn inner_wall(mesh: &TetMesh, a: f64) -> Vec<Vec<usize>> {
    let on = |f: &Vec<usize>| {
        f.iter()
            .all(|&v| (mesh.nodes[v].norm() - a).abs() < 1e-9 * a)
    };
    boundary_faces(mesh, |_| true)
        .into_iter()
        .filter(on)
        .collect()
}

/// The shell (`mesh`, inner radius a, outer b) on its symmetry supports, pressurized inside
/// (one cavity, pressure bounds `bounds` in Pa); the effector is the outer pole (0, 0, b).
pub fn shell_model(mesh: TetMesh, a: f64, b: f64, material: Material, bounds: (f64, f64)) -> Model {
    let fixed = symmetry_supports(&mesh);
    let cavity = Cavity::new("inner", inner_wall(&mesh, a), bounds, &mesh.nodes, &fixed).unwrap();
    let effector = PointLocator::new(&mesh)
        .locate(&mesh, &Vector3::new(0.0, 0.0, b))
        .unwrap();
    Model::try_new(ModelParts {
        mesh,
        material,
        element_materials: Default::default(),
        fixed,
        gravity: Vector3::zeros(),
        point_loads: vec![],
        actuators: vec![Actuator::from(cavity)],
        effector,
    })
    .unwrap()
}

/// `mesh` as a legacy ASCII VTK file (10-node cells, type 24, in VTK's node order, which is
/// the mesh's).
pub fn write_vtk(mesh: &TetMesh, path: &Path) {
    let mut s = String::from("# vtk DataFile Version 2.0\nspherical shell\nASCII\n");
    writeln!(
        s,
        "DATASET UNSTRUCTURED_GRID\nPOINTS {} double",
        mesh.n_nodes()
    )
    .unwrap();
    for p in &mesh.nodes {
        writeln!(s, "{:.17e} {:.17e} {:.17e}", p.x, p.y, p.z).unwrap();
    }
    let ne = mesh.n_tets();
    writeln!(s, "CELLS {ne} {}", 11 * ne).unwrap();
    for e in 0..ne {
        let ids: Vec<String> = mesh.element_nodes(e).map(|v| v.to_string()).collect();
        writeln!(s, "10 {}", ids.join(" ")).unwrap();
    }
    writeln!(s, "CELL_TYPES {ne}").unwrap();
    for _ in 0..ne {
        writeln!(s, "24").unwrap();
    }
    std::fs::write(path, s).unwrap();
}

/// An equilibrium at a prescribed cavity volume: displacements `q`, the cavity's pressure `p`
/// (Pa, the multiplier of the volume constraint), and the path's slopes `dp/dV` (Pa/m³) and
/// `dq/dV` there.
#[derive(Debug, Clone)]
pub struct Controlled {
    pub q: Vec<f64>,
    pub p: f64,
    pub volume: f64,
    pub dp_dv: f64,
    pub dq_dv: Vec<f64>,
    pub iterations: usize,
}

/// The volume of cavity `k` (the model's actuator k, whose g_k is −V) at `q`.
pub fn cavity_volume(model: &Model, k: usize, q: &[f64]) -> f64 {
    -model.actuator_values(q, &mut ModelScratch::default())[k]
}

/// Newton's method on the bordered system of equilibrium with cavity `k`'s volume held at
/// `v` (every other actuator at zero):
///
/// `r(q, p) = f_int(q) + p ∇g(q) = 0`, `c(q) = V(q) − v = 0`, with `g = −V` (so ∇V = −∇g):
///
/// `[K ∇g; ∇gᵀ 0] [dq; dp] = [−r; c]`, solved by elimination with one LDLᵀ factor of the
/// tangent `K = ∂f_int/∂q + p ∇²g`: `K a = −r`, `K b = ∇g`, `dp = (∇g·a − c) / (∇g·b)`,
/// `dq = a − dp b`. Under volume control the path has no limit point where the pressure
/// peaks (K is singular there, but the bordered matrix is not), so Newton follows it past the
/// maximum. At the solution, differentiating the two equations along the path gives
/// `dp/dV = 1 / (∇g·b)` and `dq/dV = −(dp/dV) b`. Converged when ‖r‖ ≤ 1e-10 of the model's
/// force scale and |c| ≤ 1e-12 v; None when Newton fails (a step that inverts an element is
/// halved).
pub fn volume_controlled(
    model: &Model,
    k: usize,
    start: (&[f64], f64),
    v: f64,
) -> Option<Controlled> {
    let n = model.n_free;
    let mut chol = model.cholesky().unwrap();
    let mut kv = vec![0.0; model.pattern.nnz()];
    let mut r = vec![0.0; n];
    let mut grad = vec![0.0; n];
    let mut s = ModelScratch::default();
    let (mut q, mut p) = (start.0.to_vec(), start.1);
    let mut u = vec![0.0; model.n_actuators()];
    for it in 0..40 {
        u[k] = p;
        let scale = model
            .assemble_into(&q, &u, 1.0, &mut r, Some(&mut kv), &mut s)
            .ok()?;
        model.actuator_gradient_into(k, &q, &mut grad, &mut s);
        let c = cavity_volume(model, k, &q) - v;
        if !chol.factorize_ldlt(&kv) {
            return None;
        }
        let mut b = grad.clone();
        chol.solve_in_place(&mut b).ok()?;
        let gb: f64 = grad.iter().zip(&b).map(|(x, y)| x * y).sum();
        if norm(&r) <= 1e-10 * scale && c.abs() <= 1e-12 * v {
            let dp_dv = 1.0 / gb;
            return Some(Controlled {
                dq_dv: b.iter().map(|bi| -dp_dv * bi).collect(),
                q,
                p,
                volume: v + c,
                dp_dv,
                iterations: it,
            });
        }
        let mut a: Vec<f64> = r.iter().map(|x| -x).collect();
        chol.solve_in_place(&mut a).ok()?;
        let ga: f64 = grad.iter().zip(&a).map(|(x, y)| x * y).sum();
        let dp = (ga - c) / gb;
        if !dp.is_finite() {
            return None;
        }
        // The full step, halved while it would invert an element.
        let mut t = 1.0;
        loop {
            let trial: Vec<f64> = (0..n).map(|i| q[i] + t * (a[i] - dp * b[i])).collect();
            if model.energy(&trial, &u, 1.0, &mut s).is_some() {
                q = trial;
                p += t * dp;
                break;
            }
            t *= 0.5;
            if t < 1e-6 {
                return None;
            }
        }
    }
    None
}

/// From `from` to the equilibrium at volume `v` along the path: Newton from the tangent
/// predictor, the volume step halved (at most six times) where Newton fails.
pub fn continue_to(model: &Model, k: usize, from: &Controlled, v: f64) -> Option<Controlled> {
    let predict = |c: &Controlled, v: f64| -> (Vec<f64>, f64) {
        let dv = v - c.volume;
        let q = c.q.iter().zip(&c.dq_dv).map(|(q, d)| q + dv * d).collect();
        (q, c.p + dv * c.dp_dv)
    };
    let (q, p) = predict(from, v);
    if let Some(c) = volume_controlled(model, k, (&q, p), v) {
        return Some(c);
    }
    // Halve the step: two halves, each from its own predictor.
    if (v - from.volume).abs() < 1e-3 * from.volume {
        return None;
    }
    let mid = continue_to(model, k, from, 0.5 * (from.volume + v))?;
    continue_to(model, k, &mid, v)
}

/// The rest state of cavity `k` as a [`Controlled`] point (q = 0, p = 0, its slopes).
pub fn rest_state(model: &Model, k: usize) -> Controlled {
    let q0 = vec![0.0; model.n_free];
    let v0 = cavity_volume(model, k, &q0);
    volume_controlled(model, k, (&q0, 0.0), v0).expect("the rest state is an equilibrium")
}

/// The pressure maximum along the volume-controlled path of cavity `k`: the path is followed
/// from rest in volume steps of `step` × V₀ until dp/dV changes sign, then the sign change of
/// dp/dV (a smooth function of V through its zero) is bisected until the bracket is below
/// 1e-6 V₀. Returns the bracket's end of the higher pressure.
pub fn pressure_maximum(model: &Model, k: usize, step: f64) -> Controlled {
    let rest = rest_state(model, k);
    let v0 = rest.volume;
    let mut lo = rest;
    let mut hi = loop {
        let next = continue_to(model, k, &lo, lo.volume + step * v0)
            .unwrap_or_else(|| panic!("no equilibrium at V = {:e}", lo.volume + step * v0));
        if next.dp_dv <= 0.0 {
            break next;
        }
        lo = next;
    };
    while hi.volume - lo.volume > 1e-6 * v0 {
        let v = 0.5 * (lo.volume + hi.volume);
        let mid = continue_to(model, k, &lo, v).expect("an equilibrium inside the bracket");
        if mid.dp_dv > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    if lo.p >= hi.p { lo } else { hi }
}
