//! Mesh convergence from Rust: the 3-tendon trunk's tip displacement at u = (30, 0, 0) N on
//! linear and quadratic tetrahedra over a refinement sequence, with a Richardson estimate of the
//! converged value from the three finest quadratic meshes (each halves the layer height).
//!
//! Shows the element-order API: `[mesh] order` through the scenario (`spec.mesh.order`),
//! `TetMesh::order`, `Model::elements` (nodes and quadrature points per element), and
//! `TetMesh::elevate` / `TetMesh::linear` for meshes built by hand.
//!
//! Run: `cargo run --release --example mesh_convergence` (about a minute). The three meshes here
//! are coarse enough to run quickly; on finer ones (22/44/88 layers, `cargo bench --bench
//! convergence`) the observed order at 30 N falls from about 1.7 to about 1, and the
//! extrapolation rises from 31.59 to 31.65 mm (see the README, "Mechanics").

use softreach::mesh::Order;
use softreach::scenario::Scenario;
use softreach::statics::{Start, StaticSolver};
use std::path::Path;

fn tip_dx(
    order: Order,
    layers: usize,
    rings: usize,
    u: f64,
) -> Result<(usize, f64), softreach::Error> {
    let mut sc = Scenario::load(Path::new("scenarios/trunk-3-tendons.toml"))?;
    sc.spec.mesh.order = Some(order.degree());
    sc.spec.mesh.layers = Some(layers);
    sc.spec.mesh.rings = Some(rings);
    let (model, _) = sc.build_model()?;
    assert_eq!(model.mesh.order(), order);
    let mut solver = StaticSolver::new(&model, sc.newton_settings())?;
    let eq = solver.solve(&model, &[u, 0.0, 0.0], Start::Rest)?;
    let dx = model.effector_position(&eq.q).x - model.effector_rest().x;
    println!(
        "P{} {layers:>3} x {rings}: {:>6} free dofs, {} nodes per element, {} quadrature points, tip dx = {:8.4} mm",
        order.degree(),
        model.n_free,
        model.elements.n_nodes,
        model.elements.n_qp,
        dx * 1e3
    );
    Ok((model.n_free, dx))
}

fn main() -> Result<(), softreach::Error> {
    let u = 30.0;
    println!("3-tendon trunk, u = ({u}, 0, 0) N, Newton from rest");
    for (layers, rings) in [(44, 2), (90, 3)] {
        tip_dx(Order::Linear, layers, rings, u)?;
    }
    let mut quadratic = Vec::new();
    for layers in [11, 22, 44] {
        quadratic.push(tip_dx(Order::Quadratic, layers, 2, u)?.1);
    }
    let (a, b, c) = (quadratic[0], quadratic[1], quadratic[2]);
    let p = ((b - a) / (c - b)).log2();
    let extrapolated = c + (c - b) / (2f64.powf(p) - 1.0);
    println!(
        "Richardson (11/22/44 layers): observed order {p:.2}, extrapolated tip dx {:.4} mm",
        extrapolated * 1e3
    );
    Ok(())
}
