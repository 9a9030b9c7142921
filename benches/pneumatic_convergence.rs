//! Mesh convergence of the three-chamber trunk (`scenarios/pneumatic-3-chambers.toml`).
//!
//! For each mesh (layers along the length; in the cross-section `subdivisions` s, which sets
//! the 12 s sectors and the core's rings, `chamber_cells` m across the chambers and
//! `wall_cells` w across the outer wall; the default `grading = "chambers"` unless the row
//! says `radius`) it prints the free DOFs and the tip displacement at one chamber's pressure,
//! u = (p, 0, 0) for p at half and at the full pressure bound (each a Newton solve from rest,
//! timed), and the chamber's volume.
//!
//! The extrapolated value is the shipped mesh's (24 layers, s 2, m 3, w 2) plus the change
//! to the limit in each direction apart, each from three meshes that refine the shipped one
//! in that direction alone (cell size h ∝ 1 / count): the
//! observed order q solves `(d0 − d1) / (d1 − d2) = (h0^q − h1^q) / (h1^q − h2^q)` and the
//! limit is `d2 + (d2 − d1) h2^q / (h1^q − h2^q)`:
//! - m = 3, 4, 5 (across the chambers; m = 5's rings are clustered a little less, so that its
//!   elements stay valid. From m = 2, 3, 4 instead, all clustered alike, the order is about
//!   3.5 and the change to the limit about a quarter smaller: m = 2 is not yet in the
//!   asymptotic range. The larger change is taken);
//! - s = 2, 3, 4 (the sectors: the error at half pressure is mostly theirs);
//! - 12, 24, 48 layers;
//! - and w = 3 against w = 2, one step: w = 4 moves the tip less than w = 3 (by 0.03 %, its
//!   rings clustered slightly less so that its elements stay valid), so the wall is taken as
//!   converged at w = 3.
//!
//! Adding the parts assumes the directions do not interact. The candidate 24 × 3, 4, 3 tests
//! that: the benchmark prints its value predicted by adding its one-direction changes
//! (measured here) against its solve. 24 × 3, 5, 3 is the first mesh within 1 % at both
//! pressures.
//!
//! Errors of every mesh are against the extrapolated value.
//!
//! Run: `cargo bench --bench pneumatic_convergence` (about an hour on 2 cores; the
//! 24 × 3, 5, 3 mesh alone takes a quarter of it). `-- --quick` runs the shipped mesh and
//! its earlier layout only.

use softreach::mesh::chambered::Grading;
use softreach::scenario::Scenario;
use softreach::statics::{NewtonSettings, Start, StaticSolver};
use std::path::Path;
use std::time::Instant;

const SCENARIO: &str = "scenarios/pneumatic-3-chambers.toml";

#[derive(Clone, Copy, PartialEq)]
struct Mesh {
    layers: usize,
    s: usize,
    m: usize,
    w: usize,
    grading: Grading,
}

impl Mesh {
    fn label(&self) -> String {
        let g = match self.grading {
            Grading::Chambers => "",
            Grading::Radius => " radius",
        };
        format!("{}x s{} m{} w{}{g}", self.layers, self.s, self.m, self.w)
    }
}

struct Row {
    mesh: Mesh,
    dofs: usize,
    d: Vec<f64>,
    volume: Vec<f64>,
    seconds: Vec<f64>,
}

fn solve(mesh: Mesh, pressures: &[f64]) -> Row {
    let mut sc = Scenario::load(Path::new(SCENARIO)).expect("scenario");
    sc.spec.mesh.layers = Some(mesh.layers);
    sc.spec.mesh.subdivisions = Some(mesh.s);
    sc.spec.mesh.chamber_cells = Some(mesh.m);
    sc.spec.mesh.wall_cells = Some(mesh.w);
    sc.spec.mesh.grading = Some(mesh.grading);
    let (model, _) = sc.build_model().expect("model");
    let mut solver = StaticSolver::new(&model, NewtonSettings::default()).expect("solver");
    let rest = model.effector_position(&vec![0.0; model.n_free]);
    let mut scratch = softreach::fem::model::ModelScratch::default();
    let mut row = Row {
        mesh,
        dofs: model.n_free,
        d: Vec::new(),
        volume: Vec::new(),
        seconds: Vec::new(),
    };
    for &p in pressures {
        let mut u = vec![0.0; model.n_actuators()];
        u[0] = p;
        let t = Instant::now();
        let eq = solver.solve(&model, &u, Start::Rest).expect("solve");
        row.seconds.push(t.elapsed().as_secs_f64());
        assert!(eq.converged, "{}, p = {p}: no equilibrium", mesh.label());
        row.d
            .push((model.effector_position(&eq.q) - rest).norm() * 1e3);
        row.volume
            .push(-model.actuator_values(&eq.q, &mut scratch)[0] * 1e6);
        eprintln!(
            "  {}, p = {p:.3e} Pa: |d| = {:.4} mm, {:.1} s",
            mesh.label(),
            row.d.last().unwrap(),
            row.seconds.last().unwrap()
        );
    }
    row
}

/// The observed order q of three values at cell sizes `h` (decreasing), by bisection on
/// `(d0 − d1) / (d1 − d2) = (h0^q − h1^q) / (h1^q − h2^q)`; None when the values do not
/// converge monotonically.
fn order(d: [f64; 3], h: [f64; 3]) -> Option<f64> {
    let ratio = (d[0] - d[1]) / (d[1] - d[2]);
    let g = |q: f64| (h[0].powf(q) - h[1].powf(q)) / (h[1].powf(q) - h[2].powf(q)) - ratio;
    let (mut lo, mut hi) = (0.05, 12.0);
    if !ratio.is_finite() || g(lo) * g(hi) > 0.0 {
        return None;
    }
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if g(lo) * g(mid) <= 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Some(0.5 * (lo + hi))
}

/// The limit of values `d` at cell sizes `h` converging at order `q`, from the last two.
fn limit(d: [f64; 3], h: [f64; 3], q: f64) -> f64 {
    d[2] + (d[2] - d[1]) * h[2].powf(q) / (h[1].powf(q) - h[2].powf(q))
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let sc = Scenario::load(Path::new(SCENARIO)).expect("scenario");
    let pmax = sc.spec.cavity[0].max_pressure;
    let pressures = [0.5 * pmax, pmax];
    let d = ChamberedDefaults::of(&sc);
    let shipped = Mesh {
        layers: d.layers,
        s: d.s,
        m: d.m,
        w: d.w,
        grading: d.grading,
    };
    let earlier = Mesh {
        grading: Grading::Radius,
        ..shipped
    };
    let with = |layers: usize, s: usize, m: usize, w: usize| Mesh {
        layers,
        s,
        m,
        w,
        ..shipped
    };
    let (l, s0, m0, w0) = (shipped.layers, shipped.s, shipped.m, shipped.w);
    // The one-direction families, each through the shipped mesh.
    let families: [(&str, [Mesh; 3], [f64; 3]); 3] = [
        (
            "m",
            [shipped, with(l, s0, m0 + 1, w0), with(l, s0, m0 + 2, w0)],
            [
                1.0 / m0 as f64,
                1.0 / (m0 + 1) as f64,
                1.0 / (m0 + 2) as f64,
            ],
        ),
        (
            "s",
            [shipped, with(l, s0 + 1, m0, w0), with(l, s0 + 2, m0, w0)],
            [
                1.0 / s0 as f64,
                1.0 / (s0 + 1) as f64,
                1.0 / (s0 + 2) as f64,
            ],
        ),
        (
            "layers",
            [
                with(l.div_ceil(2), s0, m0, w0),
                shipped,
                with(2 * l, s0, m0, w0),
            ],
            [2.0, 1.0, 0.5],
        ),
    ];
    let wall = [with(l, s0, m0, w0 + 1), with(l, s0, m0, w0 + 2)];
    let candidates = [with(l, 3, 4, 3), with(l, 3, 5, 3)];
    let mut meshes = vec![shipped, earlier];
    if !quick {
        for (_, f, _) in &families {
            meshes.extend(f);
        }
        meshes.extend(wall);
        meshes.extend(candidates);
    }
    let mut unique: Vec<Mesh> = Vec::new();
    for m in meshes {
        if !unique.contains(&m) {
            unique.push(m);
        }
    }
    let rows: Vec<Row> = unique.iter().map(|&m| solve(m, &pressures)).collect();
    println!(
        "softreach mesh convergence: three-chamber trunk, tip displacement |d| (mm) at u = (p, 0, 0) Pa, Newton from rest"
    );
    let find = |m: Mesh| rows.iter().find(|r| r.mesh == m);
    let base = find(shipped).expect("the shipped mesh");
    let mut exact = vec![None; pressures.len()];
    if !quick {
        for (k, p) in pressures.iter().enumerate() {
            let mut total = base.d[k];
            let mut parts = Vec::new();
            let mut ok = true;
            for (name, f, h) in &families {
                let dv = f.map(|m| find(m).expect("solved").d[k]);
                match order(dv, *h) {
                    Some(q) => {
                        let change = limit(dv, *h, q) - base.d[k];
                        total += change;
                        parts.push(format!(
                            "{name} ({}): order {q:.2}, {change:+.4} mm",
                            f.map(|m| m.label()).join(", ")
                        ));
                    }
                    None => {
                        ok = false;
                        parts.push(format!(
                            "{name}: {:.4}, {:.4}, {:.4} mm, not monotone",
                            dv[0], dv[1], dv[2]
                        ));
                    }
                }
            }
            let dw = wall.map(|m| find(m).expect("solved").d[k]);
            let change = dw[0] - base.d[k];
            total += change;
            parts.push(format!(
                "w (w {} - {}, one step; w {}: {:+.4} mm more): {change:+.4} mm",
                w0 + 1,
                w0,
                w0 + 2,
                dw[1] - dw[0]
            ));
            println!("p = {p:.3e} Pa: {} = {total:.4} mm", parts.join("; "));
            if ok {
                exact[k] = Some(total);
            }
            // Additivity: each candidate against the shipped value plus its one-direction
            // changes, where the meshes of those changes were solved here.
            for c in candidates {
                let one = |m: Mesh| find(m).map(|r| r.d[k] - base.d[k]);
                let predicted = [
                    with(l, c.s, m0, w0),
                    with(l, s0, c.m, w0),
                    with(l, s0, m0, c.w),
                ]
                .into_iter()
                .map(one)
                .sum::<Option<f64>>()
                .map(|sum| base.d[k] + sum);
                if let (Some(r), Some(predicted)) = (find(c), predicted) {
                    println!(
                        "  {}: sum of one-direction changes {predicted:.4} mm, solved {:.4} mm ({:+.4} mm)",
                        c.label(),
                        r.d[k],
                        r.d[k] - predicted
                    );
                }
            }
        }
    }
    print!("{:<22} {:>9}", "mesh", "free_dofs");
    for p in &pressures {
        print!(
            " {:>12} {:>8} {:>10} {:>7}",
            format!("d@{:.2}MPa", p / 1e6),
            "err",
            "V_cm3",
            "t_s"
        );
    }
    println!();
    for r in &rows {
        let tag = if r.mesh == shipped { " (shipped)" } else { "" };
        print!("{:<22} {:>9}", r.mesh.label(), r.dofs);
        for (k, e) in exact.iter().enumerate() {
            let err = e.map_or("-".to_string(), |e| {
                format!("{:+.2}%", 100.0 * (r.d[k] / e - 1.0))
            });
            print!(
                " {:>12.4} {:>8} {:>10.5} {:>7.1}",
                r.d[k], err, r.volume[k], r.seconds[k]
            );
        }
        println!("{tag}");
    }
}

/// The shipped scenario's mesh parameters.
struct ChamberedDefaults {
    layers: usize,
    s: usize,
    m: usize,
    w: usize,
    grading: Grading,
}

impl ChamberedDefaults {
    fn of(sc: &Scenario) -> Self {
        let p = sc
            .chambered_trunk_params()
            .expect("a chambered-trunk scenario");
        Self {
            layers: p.layers,
            s: p.subdivisions,
            m: p.chamber_cells(),
            w: p.wall_cells(),
            grading: p.grading,
        }
    }
}
