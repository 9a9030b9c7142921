//! The `"chambered-trunk"` generator in a scenario: three chambers found from points inside,
//! their rest volumes against the closed-form volume of a tapered annular sector, the mirror
//! symmetry the model detects, and the errors for bad chamber parameters.
//!
//! Source: the chamber is the annular sector a r(z) ≤ ρ ≤ b r(z), |θ − θ_k| ≤ 30°, for
//! z0 ≤ z ≤ z1 with r linear in z, so V = (π/6)(b² − a²) ∫ r(z)² dz
//! = (π/6)(b² − a²)(z1 − z0)(r0² + r0 r1 + r1²)/3 with r0 = r(z0), r1 = r(z1).
//! Linear elements replace each 30° arc by its chord: V_lin = 2 · ½ sin 30° (b² − a²) ∫ r² dz.

use softreach::scenario::Scenario;
use softreach::statics::Start;
use softreach::statics::StaticSolver;

fn scenario(order: usize, extra: &str) -> String {
    let r = |z: f64| 0.013 + (0.005 - 0.013) * z / 0.195;
    let rho = 0.55 * r(0.09);
    let mut s = format!(
        "[mesh]\ngenerator = \"chambered-trunk\"\nlayers = 12\norder = {order}\n{extra}\n\
         [material]\nmodel = \"neo-hookean\"\nyoung = 1.8e7\npoisson = 0.45\n\n\
         [effector]\npoint = [0.0, 0.0, 0.195]\n"
    );
    for k in 0..3 {
        let a = (120.0 * k as f64).to_radians();
        s += &format!(
            "\n[[cavity]]\nname = \"c{}\"\ninside = [{:.7}, {:.7}, 0.09]\nmax_pressure = 1e6\n",
            k + 1,
            rho * a.cos(),
            rho * a.sin()
        );
    }
    s
}

fn exact_volume(curved: bool) -> f64 {
    let (a, b, z0, z1) = (0.35f64, 0.75f64, 0.01, 0.175);
    let r = |z: f64| 0.013 + (0.005 - 0.013) * z / 0.195;
    let (r0, r1) = (r(z0), r(z1));
    let int_r2 = (z1 - z0) * (r0 * r0 + r0 * r1 + r1 * r1) / 3.0;
    let section = if curved {
        std::f64::consts::PI / 6.0 * (b * b - a * a)
    } else {
        (std::f64::consts::PI / 6.0).sin() * (b * b - a * a)
    };
    section * int_r2
}

#[test]
fn chambers_have_the_tapered_sector_volume() {
    // Quadratic elements replace each 30° arc by a parabola through three of its points: the
    // area's error is of order θ⁴ (θ = π/6), measured −1.8e-4 with evenly spaced layers and
    // −2.1e-4 with the default grading (the layers' spacing changes it a little).
    for (order, curved, tol) in [(1, false, 1e-12), (2, true, 3e-4)] {
        let sc = Scenario::parse(&scenario(order, ""), None).unwrap();
        let (model, _) = sc.build_model().unwrap();
        assert_eq!(model.n_actuators(), 3);
        let q = vec![0.0; model.n_free];
        let mut scratch = softreach::fem::model::ModelScratch::default();
        let volumes: Vec<f64> = model
            .actuator_values(&q, &mut scratch)
            .iter()
            .map(|g| -g)
            .collect();
        let exact = exact_volume(curved);
        for (k, v) in volumes.iter().enumerate() {
            assert!(
                (v / exact - 1.0).abs() < tol,
                "order {order}, chamber {}: {v:e} vs {exact:e}",
                k + 1
            );
        }
        // Chambers 2 and 3 are mirror images about y = 0 and the model knows it.
        let found = softreach::fem::symmetry::symmetries(&model);
        assert!(
            found.iter().any(|s| s.describe().contains("2 <-> 3")),
            "{:?}",
            found.iter().map(|s| s.describe()).collect::<Vec<_>>()
        );
    }
}

#[test]
fn pressure_in_one_chamber_bends_the_tip_away_from_it() {
    let sc = Scenario::parse(&scenario(2, ""), None).unwrap();
    let (model, _) = sc.build_model().unwrap();
    let mut solver = StaticSolver::new(&model, sc.newton_settings()).unwrap();
    let eq = solver.solve(&model, &[5e5, 0.0, 0.0], Start::Rest).unwrap();
    assert!(eq.converged);
    let p = model.effector_position(&eq.q);
    // The pressurized side lengthens: the tip moves towards −x, in the plane y = 0.
    assert!(p.x < -1e-4, "{p:?}");
    assert!(p.y.abs() < 1e-9 * p.x.abs().max(1e-3), "{p:?}");
}

#[test]
fn bad_chamber_parameters_name_their_key() {
    for (extra, key, words) in [
        ("chamber_outer = 1.2", "chamber_outer", "fraction"),
        ("chamber_end = 0.3", "chamber_end", "height"),
        ("layers = 2", "layers", "at least 3"),
        ("rings = 3", "rings", "trunk"),
        ("grading = \"cosine\"", "grading", "chambers"),
    ] {
        let text = scenario(2, extra).replace("layers = 12\n", "");
        let err = Scenario::parse(&text, None).unwrap_err().to_string();
        assert!(
            err.contains(&format!("mesh.{key}")) && err.contains(words),
            "{extra}: {err}"
        );
    }
}

#[test]
fn grading_belongs_to_the_chambered_trunk_and_the_earlier_layout_stays_available() {
    // On another generator the key is refused by name.
    let trunk = "[mesh]\ngenerator = \"trunk\"\ngrading = \"radius\"\n\n[material]\n\
                 young = 1e6\npoisson = 0.4\n\n[effector]\npoint = [0.0, 0.0, 0.195]\n";
    let err = Scenario::parse(trunk, None).unwrap_err().to_string();
    assert!(
        err.contains("mesh.grading") && err.contains("chambered-trunk"),
        "{err}"
    );
    // Both layouts build the same chambers (their volumes do not depend on the rings'
    // spacing) on the same number of nodes per section.
    let mut volumes = Vec::new();
    for extra in ["", "grading = \"chambers\"", "grading = \"radius\""] {
        let sc = Scenario::parse(&scenario(1, extra), None).unwrap();
        let (model, _) = sc.build_model().unwrap();
        let q = vec![0.0; model.n_free];
        let mut scratch = softreach::fem::model::ModelScratch::default();
        volumes.push(-model.actuator_values(&q, &mut scratch)[0]);
    }
    assert_eq!(volumes[0], volumes[1], "the default is \"chambers\"");
    assert!((volumes[2] / volumes[0] - 1.0).abs() < 1e-12, "{volumes:?}");
    assert!((volumes[0] / exact_volume(false) - 1.0).abs() < 1e-12);
}

#[test]
fn the_default_grading_builds_valid_quadratic_elements_wherever_the_even_layout_does() {
    // Many rings across a span on few sectors would make the clustered end cells thinner than
    // a quarter of their arcs' bulge, where quadratic elements fold: the clustering then
    // eases off (mesh::chambered::MAX_BULGE). Where even the even layout folds (one sector
    // per 30° with two wall cells, eight wall cells on 24 sectors) the mesh is refused with
    // the element ids and the counts to change, and the graded one is no worse.
    let build = |s: usize, m: usize, w: usize, grading: &str| {
        let extra = format!(
            "subdivisions = {s}\nchamber_cells = {m}\nwall_cells = {w}\ngrading = \"{grading}\""
        );
        let text = scenario(2, &extra).replace("layers = 12\n", "layers = 3\n");
        Scenario::parse(&text, None)
            .unwrap()
            .build_model()
            .map(|_| ())
    };
    let (mut checked, mut refused) = (0, 0);
    for s in [1, 2, 4] {
        for m in [3, 6, 8] {
            for w in [2, 4, 8] {
                let graded = build(s, m, w, "chambers");
                match build(s, m, w, "radius") {
                    Ok(()) => {
                        checked += 1;
                        assert!(graded.is_ok(), "s {s}, m {m}, w {w}: {:?}", graded.err());
                    }
                    Err(e) => {
                        // Placed at the generator's line, with the counts to change.
                        let e = e.to_string();
                        for part in [
                            "2:1: mesh.generator: the generated mesh has",
                            "degenerate elements",
                            "[element ids: ",
                            "lower `chamber_cells` or `wall_cells`, or raise `subdivisions`",
                        ] {
                            assert!(e.contains(part), "s {s}, m {m}, w {w}: {e}");
                        }
                        assert!(!e.contains("grading"), "already the even layout: {e}");
                        refused += 1;
                    }
                }
            }
        }
    }
    assert!(
        checked >= 12 && refused >= 1,
        "{checked} built, {refused} refused"
    );
}
