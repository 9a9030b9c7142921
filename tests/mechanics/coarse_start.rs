//! Cold static solves that start on a coarser mesh of the same body (nested iteration).
//!
//! - The coarse start changes the path, not the answer: the equilibrium equals the one solved
//!   from rest on the fine mesh alone, with fewer fine Newton iterations.
//! - The map from coarse to fine displacements reproduces a linear field exactly at every fine
//!   node, those just outside the coarse mesh (on the curved surface) included.
//! - Which scenarios get coarse levels: generated meshes above 1500 free DOFs, unless
//!   `[solver] coarse_start = false`; a quadratic model of a mesh file starts from the same
//!   file at order 1.

use softreach::fem::assembly::NONE;
use softreach::scenario::Scenario;
use softreach::statics::{Start, StaticSolver};
use std::path::Path;

fn trunk(layers: usize, rings: usize, coarse_start: bool) -> Scenario {
    let mut sc = Scenario::load(Path::new("scenarios/trunk-3-tendons.toml")).unwrap();
    sc.spec.mesh.layers = Some(layers);
    sc.spec.mesh.rings = Some(rings);
    sc.spec.solver.coarse_start = Some(coarse_start);
    sc
}

#[test]
fn a_coarse_start_reaches_the_same_equilibrium_in_fewer_fine_iterations() {
    let (nested, _) = trunk(12, 2, true).build_model().unwrap();
    let (plain, _) = trunk(12, 2, false).build_model().unwrap();
    let coarse = nested.coarse.as_ref().expect("a coarse level");
    assert!(coarse.model.n_free * 2 < nested.n_free);
    assert!(plain.coarse.is_none());
    assert_eq!(nested.n_free, plain.n_free);
    let settings = trunk(12, 2, true).newton_settings();
    for u in [[80.0, 0.0, 0.0], [60.0, 20.0, 0.0], [100.0, 100.0, 100.0]] {
        let a = StaticSolver::new(&nested, settings.clone())
            .unwrap()
            .solve(&nested, &u, Start::Rest)
            .unwrap();
        let b = StaticSolver::new(&plain, settings.clone())
            .unwrap()
            .solve(&plain, &u, Start::Rest)
            .unwrap();
        assert!(a.converged && b.converged);
        assert!(a.coarse_iterations > 0, "{u:?}: the coarse level was used");
        assert_eq!(b.coarse_iterations, 0);
        assert!(
            a.iterations < b.iterations,
            "{u:?}: {} fine iterations with the coarse start, {} without",
            a.iterations,
            b.iterations
        );
        let (pa, pb) = (
            nested.effector_position(&a.q),
            plain.effector_position(&b.q),
        );
        let moved = (pb - plain.effector_rest()).norm();
        assert!(moved > 1e-3, "{u:?}: the tip moves ({moved} m)");
        assert!(
            (pa - pb).norm() <= 1e-7 * moved,
            "{u:?}: tip {pa:?} against {pb:?}"
        );
        let dq =
            a.q.iter()
                .zip(&b.q)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max);
        let qmax = b.q.iter().map(|x| x.abs()).fold(0.0, f64::max);
        assert!(dq <= 1e-7 * qmax, "{u:?}: displacements differ by {dq} m");
    }
}

#[test]
fn the_coarse_map_reproduces_a_linear_field_at_every_fine_node() {
    let (fine, _) = trunk(12, 2, true).build_model().unwrap();
    let coarse = fine.coarse.as_ref().unwrap();
    let cm = &coarse.model;
    // d(X) = z c vanishes on the fixed base z = 0, so it is a field of the coarse free dofs.
    let c = [0.03, -0.02, 0.01];
    let mut qc = vec![0.0; cm.n_free];
    for (n, x) in cm.mesh.nodes.iter().enumerate() {
        for (i, ci) in c.iter().enumerate() {
            let k = cm.dof_map[3 * n + i];
            if k != NONE {
                qc[k as usize] = x.z * ci;
            }
        }
    }
    let q = coarse.prolong(&fine, &qc);
    let (lo, hi) = cm.mesh.bounding_box();
    let mut outside = 0;
    let locator = softreach::mesh::locate::PointLocator::new(&cm.mesh);
    for (n, x) in fine.mesh.nodes.iter().enumerate() {
        if locator.locate(&cm.mesh, x).is_err() {
            outside += 1;
        }
        for (i, ci) in c.iter().enumerate() {
            let k = fine.dof_map[3 * n + i];
            if k != NONE {
                let err = (q[k as usize] - x.z * ci).abs();
                assert!(err <= 1e-13, "node {n} dof {i}: error {err:e}");
            }
        }
    }
    assert!(
        outside > 0,
        "some fine surface nodes lie outside the coarse mesh (the test covers them)"
    );
    assert!(hi.z > lo.z);
}

#[test]
fn generated_meshes_above_1500_dofs_get_coarse_levels_and_files_do_not() {
    // The default trunk: 33 x 2 -> 17 x 1 -> 9 x 1 (1026 free DOFs, no further level).
    let sc = Scenario::load(Path::new("scenarios/trunk-3-tendons.toml")).unwrap();
    let (model, _) = sc.build_model().unwrap();
    let mut dofs = vec![model.n_free];
    let mut level = model.coarse.clone();
    while let Some(c) = level {
        dofs.push(c.model.n_free);
        level = c.model.coarse.clone();
    }
    assert_eq!(dofs, vec![12078, 1938, 1026]);
    let c1 = sc.coarse_scenario().unwrap();
    assert_eq!(
        (c1.spec.mesh.layers, c1.spec.mesh.rings),
        (Some(17), Some(1))
    );
    // Small meshes and `coarse_start = false` get none.
    let (small, _) = Scenario::load(Path::new("scenarios/trunk-small.toml"))
        .unwrap()
        .build_model()
        .unwrap();
    assert!(small.coarse.is_none());
    let (off, _) = trunk(33, 2, false).build_model().unwrap();
    assert!(off.coarse.is_none());
    // A quadratic model of a mesh file starts from the same file at order 1, which has no
    // coarser level.
    let sofa = Scenario::load(Path::new("scenarios/sofa-trunk.toml")).unwrap();
    let linear = sofa.coarse_scenario().expect("an order-1 level");
    assert_eq!(linear.spec.mesh.order, Some(1));
    assert_eq!(linear.spec.mesh.file, sofa.spec.mesh.file);
    assert!(linear.coarse_scenario().is_none());
    // The beam halves its cells.
    let beam = Scenario::parse(
        "[mesh]\ngenerator = \"beam\"\nsize = [0.2, 0.02, 0.02]\ncells = [40, 4, 4]\n\
         [material]\nyoung = 1e6\npoisson = 0.3\n",
        None,
    )
    .unwrap();
    assert_eq!(
        beam.coarse_scenario().unwrap().spec.mesh.cells,
        Some([20, 2, 2])
    );
    let (bm, _) = beam.build_model().unwrap();
    assert!(bm.coarse.is_some(), "{} free DOFs", bm.n_free);
}

/// A trial equilibrium far in tension from the base (and from every anchor) that the
/// predictor cannot reach is solved from rest through the coarse levels instead of by
/// continuation along the long path, and gives the same equilibrium.
#[test]
fn far_fallbacks_of_the_reduced_solver_start_from_rest_through_the_coarse_levels() {
    use softreach::nlp::reduced::ReducedEvaluator;
    let sc = trunk(12, 2, true);
    let (model, _) = sc.build_model().unwrap();
    let far = [100.0, 100.0, 0.0];
    let exact = StaticSolver::new(&model, sc.newton_settings())
        .unwrap()
        .solve(&model, &far, Start::Rest)
        .unwrap();
    let mut ev = ReducedEvaluator::new(&model, sc.newton_settings()).unwrap();
    assert!(ev.set_base_from_rest(&[0.0, 0.0, 20.0]).unwrap());
    ev.sensitivities().unwrap();
    let before = ev.counters;
    assert!(ev.trial(&far).unwrap(), "no equilibrium at {far:?}");
    let c = ev.counters;
    assert_eq!(
        c.fallbacks - before.fallbacks,
        1,
        "the predictor reached it"
    );
    assert_eq!(c.rest_fallbacks - before.rest_fallbacks, 1);
    assert_eq!(c.failures, before.failures);
    let p = ev.trial_effector().unwrap();
    let p_exact = model.effector_position(&exact.q);
    assert!((p - p_exact).norm() < 1e-8, "{p:?} vs {p_exact:?}");
}

/// The forward method over the vertices of the tension box (as the sweep's seeds are solved):
/// each step to the next vertex is a whole tension range, so with a coarse level every point
/// is solved from rest through it, with no chord steps from the previous vertex tried first
/// (the run's iterations are the points' own), and every tip is the one solved from rest
/// alone.
#[test]
fn forward_steps_across_the_tension_range_go_straight_to_the_coarse_start() {
    use softreach::forward::chord::SolveKind;
    use softreach::forward::{ForwardSettings, TensionSet, run_forward};
    let sc = trunk(12, 2, true);
    let (model, _) = sc.build_model().unwrap();
    let vertices: Vec<[f64; 3]> = vec![
        [0.0, 0.0, 0.0],
        [100.0, 0.0, 0.0],
        [100.0, 100.0, 0.0],
        [0.0, 100.0, 0.0],
        [0.0, 100.0, 100.0],
        [100.0, 0.0, 100.0],
    ];
    let u: Vec<f64> = vertices.iter().flatten().copied().collect();
    let mut settings = ForwardSettings::new(TensionSet::Points { u }, sc.newton_settings());
    settings.block_len = vertices.len();
    settings.threads = Some(1);
    let run = run_forward(None, &model, &settings).unwrap();
    assert_eq!(run.summary.blocks, 1, "one walk through every vertex");
    let own: usize = run.points.iter().map(|p| p.iterations).sum();
    assert_eq!(
        run.summary.counters.iterations, own,
        "linear solves beyond the points' own: chord steps tried and abandoned"
    );
    assert_eq!(run.points.len(), vertices.len());
    for p in &run.points {
        let u = &p.u;
        assert!(p.converged, "{u:?}");
        assert_eq!(p.solver, SolveKind::Rest, "{u:?}");
        let exact = StaticSolver::new(&model, sc.newton_settings())
            .unwrap()
            .solve(&model, u, Start::Rest)
            .unwrap();
        let tip = model.effector_position(&exact.q);
        assert!((p.p - tip).norm() < 1e-8, "{u:?}: {:?} vs {tip:?}", p.p);
    }
}
/// The soft SOFA trunk (a mesh file, quadratic): hanging under its own weight from rest, with
/// and without the start from its own mesh at order 1. The same equilibrium, and the order-1
/// start leaves fewer quadratic iterations.
#[test]
fn a_mesh_file_starts_from_its_own_linear_mesh_at_the_same_equilibrium() {
    let sc = Scenario::load(Path::new("scenarios/sofa-trunk-soft.toml")).unwrap();
    let (model, _) = sc.build_model().unwrap();
    let coarse = model.coarse.as_ref().expect("an order-1 level");
    assert_eq!(coarse.model.mesh.order(), softreach::mesh::Order::Linear);
    assert_eq!(coarse.model.mesh.tets, model.mesh.tets);
    let mut bare = model.clone();
    bare.coarse = None;
    let u = vec![0.0; model.n_actuators()];
    let eq_rest = StaticSolver::new(&bare, sc.newton_settings())
        .unwrap()
        .solve(&bare, &u, Start::Rest)
        .unwrap();
    let eq_coarse = StaticSolver::new(&model, sc.newton_settings())
        .unwrap()
        .solve(&model, &u, Start::Rest)
        .unwrap();
    assert!(eq_rest.coarse_iterations == 0 && eq_coarse.coarse_iterations > 0);
    assert_eq!((eq_rest.load_steps, eq_coarse.load_steps), (1, 1));
    let (p1, p2) = (
        bare.effector_position(&eq_rest.q),
        model.effector_position(&eq_coarse.q),
    );
    // The hanging tip moves about 0.2 m; both solves stop at a relative residual of 1e-9.
    assert!((p1 - p2).norm() < 1e-6, "{p1:?} vs {p2:?}");
    assert!(
        eq_coarse.iterations < eq_rest.iterations,
        "{} quadratic iterations from the linear start, {} from rest",
        eq_coarse.iterations,
        eq_rest.iterations
    );
}
