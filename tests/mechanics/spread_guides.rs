//! Tendon guides spread over a contact patch (`route.guide_radius > 0`): whole-model
//! derivatives against finite differences, the stiffness pattern covering the couplings of
//! consecutive patches, and the scenario keys.
//!
//! Mesh: the trunk generator (0.195 m, radius 0.013 → 0.005 m), 6 layers × 1 ring, quadratic;
//! E = 1.8e7 Pa, ν = 0.45, neo-Hookean; one route tendon at 70 % of the radius with 5 guides,
//! patch radius 1.5 mm (tangent disc) and 1 mm (section disc). Tension u = 20 N; q is the
//! Newton equilibrium plus a smooth perturbation of ~0.1 mm. Central differences with step
//! 1e-7 m in q, over the whole tangent and over its tendon part `K(q; u) − K(q; 0)` (the FD of
//! `r(q; u) − r(q; 0)`; the tendon is ~1e-5 of the whole tangent, so it needs its own check);
//! a 1 N step in u (the residual is affine in u). Relative errors below 1e-7; measured
//! 8.5e-10 (whole), 4.4e-9 (tendon part), 1.6e-13 (u); nothing outside the pattern.

use softreach::actuation::TendonPoint;
use softreach::fem::model::{ModelScratch, norm};
use softreach::scenario::Scenario;
use softreach::statics::Model;
use softreach::statics::{NewtonSettings, Start, StaticSolver};

use crate::common::fd;
use fd::{diff_norm, residual};

const TOL: f64 = 1e-7;

fn text(extra: &str) -> String {
    format!(
        r#"
[mesh]
generator = "trunk"
length = 0.195
base_radius = 0.013
tip_radius = 0.005
layers = 6
rings = 1

[material]
model = "neo-hookean"
young = 1.8e7
poisson = 0.45

[fixed]
box = [[-0.02, -0.02, -1e-6], [0.02, 0.02, 1e-6]]

[[tendon]]
route = {{ angle_deg = 30.0, base_radius = 0.0091, tip_radius = 0.0037, z_end = 0.185, guides = 5{extra} }}
max_tension = 100.0
"#
    )
}

fn model(extra: &str) -> Model {
    Scenario::parse(&text(extra), None)
        .unwrap()
        .build_model()
        .unwrap()
        .0
}

#[test]
fn zero_radius_is_the_point_guide() {
    let (a, b) = (model(""), model(", guide_radius = 0.0"));
    assert_eq!(a.actuators, b.actuators);
    assert!(
        a.actuators[0].as_tendon().unwrap().points[1..]
            .iter()
            .all(|p| matches!(p, TendonPoint::Guide(_)))
    );
    let c = model(", guide_radius = 0.0015");
    assert!(
        c.actuators[0].as_tendon().unwrap().points[1..]
            .iter()
            .all(|p| matches!(p, TendonPoint::Spread(_)))
    );
    // Same rest polyline (the patch's weighted mean is its centre), more coupled nodes.
    let rest = |m: &Model| -> Vec<_> {
        m.actuators[0]
            .as_tendon()
            .unwrap()
            .points
            .iter()
            .map(|p| p.position(&m.mesh.nodes))
            .collect()
    };
    for (p, q) in rest(&a).iter().zip(rest(&c)) {
        assert!((p - q).norm() < 1e-12, "{p:?} vs {q:?}");
    }
    assert!(c.actuators[0].nodes().len() > a.actuators[0].nodes().len());
    assert!(c.pattern.nnz() > a.pattern.nnz());
}

#[test]
fn patch_outside_the_mesh_is_an_error_naming_the_key() {
    let err = Scenario::parse(
        &text(", guide_radius = 0.004, guide_patch = \"section\""),
        None,
    )
    .unwrap()
    .build_model()
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("guide_radius") && err.contains("outside the mesh"),
        "{err}"
    );
    let err = Scenario::parse(&text(", guide_radius = -0.001"), None)
        .map(|s| s.build_model().map(|_| ()))
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(err.contains("guide_radius"), "{err}");
}

#[test]
fn spread_guides_residual_tangent_and_tension_derivatives_agree_with_finite_differences() {
    for extra in [
        ", guide_radius = 0.0015",
        ", guide_radius = 0.001, guide_patch = \"section\"",
    ] {
        let model = model(extra);
        let n = model.n_free;
        let u = [20.0];
        let mut solver = StaticSolver::new(&model, NewtonSettings::default()).unwrap();
        let eq = solver.solve(&model, &u, Start::Rest).unwrap();
        assert!(eq.converged);
        let mut q = eq.q;
        for (i, qi) in q.iter_mut().enumerate() {
            let t = i as f64;
            *qi += 1e-4 * ((1.3 * t).sin() + 0.5 * (0.37 * t + 1.0).cos());
        }
        let mut s = ModelScratch::default();
        let mut r = vec![0.0; n];
        let mut k = vec![0.0; model.pattern.nnz()];
        model
            .assemble_into(&q, &u, 1.0, &mut r, Some(&mut k), &mut s)
            .unwrap();
        let mut k0 = vec![0.0; model.pattern.nnz()];
        let mut r0 = vec![0.0; n];
        model
            .assemble_into(&q, &[0.0], 1.0, &mut r0, Some(&mut k0), &mut s)
            .unwrap();
        // The tendon's part of the residual, u ∇L(q) = r(q; u) − r(q; 0), and of the tangent.
        let tendon_part = |q: &[f64]| -> Vec<f64> {
            let (a, b) = (residual(&model, q, &u), residual(&model, q, &[0.0]));
            a.iter().zip(&b).map(|(x, y)| x - y).collect()
        };
        let kt: Vec<f64> = k.iter().zip(&k0).map(|(a, b)| a - b).collect();
        let h = 1e-7;
        // Residual → tangent, column by column, for the whole tangent and its tendon part;
        // entries outside the pattern must vanish.
        let (mut num, mut den, mut outside, mut kmax) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        let (mut num_t, mut den_t, mut outside_t, mut ktmax) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for j in 0..n {
            let (mut qp, mut qm) = (q.clone(), q.clone());
            qp[j] += h;
            qm[j] -= h;
            let (rp, rm) = (residual(&model, &qp, &u), residual(&model, &qm, &u));
            let (tp, tm) = (tendon_part(&qp), tendon_part(&qm));
            for i in 0..n {
                let fd = (rp[i] - rm[i]) / (2.0 * h);
                let fd_t = (tp[i] - tm[i]) / (2.0 * h);
                match model.pattern.slot(i, j) {
                    Some(sl) => {
                        num += (fd - k[sl]).powi(2);
                        den += k[sl].powi(2);
                        kmax = kmax.max(k[sl].abs());
                        num_t += (fd_t - kt[sl]).powi(2);
                        den_t += kt[sl].powi(2);
                        ktmax = ktmax.max(kt[sl].abs());
                    }
                    None => {
                        outside = outside.max(fd.abs());
                        outside_t = outside_t.max(fd_t.abs());
                    }
                }
            }
        }
        let (e_k, outside) = ((num / den).sqrt(), outside / kmax);
        let (e_kt, outside_t) = ((num_t / den_t).sqrt(), outside_t / ktmax);
        // Tension: ∂r/∂u = ∇L (r is affine in u, so a step of 1 N is exact up to round-off).
        let hu = 1.0;
        let (rp, rm) = (
            residual(&model, &q, &[u[0] + hu]),
            residual(&model, &q, &[u[0] - hu]),
        );
        let dr: Vec<f64> = rp
            .iter()
            .zip(&rm)
            .map(|(a, b)| (a - b) / (2.0 * hu))
            .collect();
        let mut g = vec![0.0; n];
        model.actuator_gradient_into(0, &q, &mut g, &mut s);
        let e_u = diff_norm(&dr, &g) / norm(&g);
        println!(
            "{extra}: {n} free dofs, {} tendon nodes; r→K rel {e_k:.2e}, outside pattern {outside:.2e}; tendon part rel {e_kt:.2e}, outside {outside_t:.2e}; u-derivative {e_u:.2e}",
            model.actuators[0].nodes().len()
        );
        assert!(
            e_kt < TOL && outside_t < TOL,
            "tendon Hessian {e_kt:e}, outside {outside_t:e}"
        );
        assert!(e_k < TOL && outside < TOL && e_u < TOL);
    }
}
