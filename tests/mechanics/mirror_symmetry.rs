//! The generated trunk is exactly mirror-symmetric about the plane y = 0, so the model of a
//! robot that is symmetric about it answers symmetrically.
//!
//! Source: symmetry. The 3-tendon trunk (tendons at 0°, 120° and 240°, gravity along −z, the
//! base fixed) is its own mirror image under y → −y with tendons 2 and 3 swapped, so tensions
//! (a, b, c) and (a, c, b) must put the tip at mirror images. Tolerance: the equilibrium
//! residual (relative 1e-9) and the round-off of the tendons' guide points (sin 240° and
//! −sin 120° differ in the last bit), 1e-9 of the tip's displacement. On the former,
//! asymmetric disk triangulation and tetrahedral split this test fails: at u = (30, 0, 0) N the
//! tip of trunk-small moved 0.34 mm sideways (of 29 mm), that of the default mesh 7 µm.

use softreach::scenario::Scenario;
use softreach::statics::{Start, StaticSolver};
use std::path::Path;

#[test]
fn mirrored_tensions_give_a_mirrored_tip() {
    let sc = Scenario::load(Path::new("scenarios/trunk-small.toml")).unwrap();
    let (model, _) = sc.build_model().unwrap();
    let mut solver = StaticSolver::new(&model, sc.newton_settings()).unwrap();
    let rest = model.effector_position(&vec![0.0; model.n_free]);
    assert!(
        rest.y.abs() < 1e-15,
        "effector off the mirror plane: {rest:?}"
    );
    for (a, b, c) in [(30.0, 0.0, 0.0), (10.0, 25.0, 0.0), (5.0, 40.0, 15.0)] {
        let p = {
            let eq = solver.solve(&model, &[a, b, c], Start::Rest).unwrap();
            model.effector_position(&eq.q)
        };
        let m = {
            let eq = solver.solve(&model, &[a, c, b], Start::Rest).unwrap();
            model.effector_position(&eq.q)
        };
        let scale = (p - rest).norm();
        assert!(
            scale > 1e-3,
            "the tip hardly moved at ({a}, {b}, {c}) N: {scale:e} m"
        );
        let err = ((p.x - m.x).powi(2) + (p.y + m.y).powi(2) + (p.z - m.z).powi(2)).sqrt();
        assert!(
            err <= 1e-9 * scale,
            "u = ({a}, {b}, {c}) N: tip {p:?}, mirrored tensions {m:?}: off by {err:e} m"
        );
        if b == c {
            assert!(
                p.y.abs() <= 1e-9 * scale,
                "in-plane load moved the tip sideways: {p:?}"
            );
        }
    }
}
