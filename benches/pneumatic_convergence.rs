//! Mesh convergence of the three-chamber trunk (`scenarios/pneumatic-3-chambers.toml`).
//!
//! For each mesh (layers along the length; in the cross-section `subdivisions` s, which sets
//! the 12 s sectors and the core's rings, `chamber_cells` m across the chambers and
//! `wall_cells` w across the outer wall) it prints the free DOFs and the tip displacement at
//! one chamber's pressure, u = (p, 0, 0) for p at half and at the full pressure bound (each a
//! Newton solve from rest, timed), and the chamber's volume.
//!
//! The chambers' radial span converges slowest, so the extrapolation is done in m: from
//! m = 2, 3, 4 at s = w = 2 and 24 layers (cell size h ∝ 1/m) the observed order q solves
//! `(d2 − d3) / (d3 − d4) = (2^−q − 3^−q) / (3^−q − 4^−q)` and the extrapolated value is
//! `d4 + (d4 − d3) / ((4/3)^q − 1)`. Two one-step corrections are added: the rest of the
//! cross-section (s = w = 3 against s = w = 2, at m = 4) and the length (48 against 24 layers,
//! at the shipped cross-section). Errors of every mesh are against that value.
//!
//! Run: `cargo bench --bench pneumatic_convergence` (about half an hour on 2 cores; the
//! s = 3 and 48-layer meshes dominate). `-- --quick` runs the shipped mesh and m = 2 only.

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
}

impl Mesh {
    fn label(&self) -> String {
        format!("{}x s{} m{} w{}", self.layers, self.s, self.m, self.w)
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

/// The observed order q of three values at h = 1/2, 1/3, 1/4 (bisection on the ratio
/// equation).
fn order(d2: f64, d3: f64, d4: f64) -> Option<f64> {
    let ratio = (d2 - d3) / (d3 - d4);
    let g = |q: f64| (2f64.powf(-q) - 3f64.powf(-q)) / (3f64.powf(-q) - 4f64.powf(-q)) - ratio;
    let (mut lo, mut hi) = (0.05, 12.0);
    if g(lo) * g(hi) > 0.0 {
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
    };
    let mesh = |layers, s, m, w| Mesh { layers, s, m, w };
    let mut meshes = vec![shipped, mesh(24, 2, 2, 2)];
    if !quick {
        meshes.extend([
            mesh(24, 2, 3, 2),
            mesh(24, 2, 4, 2),
            mesh(24, 3, 4, 3),
            mesh(2 * shipped.layers, shipped.s, shipped.m, shipped.w),
        ]);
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
    let mut exact = vec![None; pressures.len()];
    if let (Some(a), Some(b), Some(c), Some(fine), Some(long)) = (
        find(mesh(24, 2, 2, 2)),
        find(mesh(24, 2, 3, 2)),
        find(mesh(24, 2, 4, 2)),
        find(mesh(24, 3, 4, 3)),
        find(mesh(2 * shipped.layers, shipped.s, shipped.m, shipped.w)),
    ) {
        let base = find(shipped).expect("shipped mesh");
        for (k, p) in pressures.iter().enumerate() {
            let (d2, d3, d4) = (a.d[k], b.d[k], c.d[k]);
            match order(d2, d3, d4) {
                Some(q) => {
                    let e = d4 + (d4 - d3) / ((4.0f64 / 3.0).powf(q) - 1.0);
                    let section = fine.d[k] - c.d[k];
                    let layers = long.d[k] - base.d[k];
                    println!(
                        "p = {p:.3e} Pa: m = 2/3/4 (24 layers, s = w = 2): observed order {q:.2}, extrapolated {e:.4} mm; + section (s = w = 3 - 2 at m = 4) {section:+.4} mm; + layers ({} - {}) {layers:+.4} mm = {:.4} mm",
                        long.mesh.layers,
                        base.mesh.layers,
                        e + section + layers
                    );
                    exact[k] = Some(e + section + layers);
                }
                None => println!(
                    "p = {p:.3e} Pa: m = 2/3/4: {d2:.4}, {d3:.4}, {d4:.4} mm do not converge monotonically; no extrapolation"
                ),
            }
        }
    }
    print!("{:<16} {:>9}", "mesh", "free_dofs");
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
        print!("{:<16} {:>9}", r.mesh.label(), r.dofs);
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
        }
    }
}
