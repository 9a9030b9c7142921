//! Mesh convergence of the three-chamber trunk (`scenarios/pneumatic-3-chambers.toml`).
//!
//! For each mesh (layers along the length; in the cross-section `subdivisions` s, which sets
//! the 12 s sectors and the core's rings, `chamber_cells` m across the chambers and
//! `wall_cells` w across the outer wall; the default `grading = "chambers"` unless the row
//! says `radius`) it prints the free DOFs and the tip displacement at one chamber's pressure,
//! u = (p, 0, 0) for p at half and at the full pressure bound (each a Newton solve from rest,
//! timed), and the chamber's volume.
//!
//! The extrapolated value is the sum of three parts:
//! - in m, the cells across the chambers (they converge slowest): from m = 3, 4, 5 at
//!   s = w = 2 and 24 layers (cell size h ∝ 1/m) the observed order q solves
//!   `(d3 − d4) / (d4 − d5) = (3^−q − 4^−q) / (4^−q − 5^−q)` and the value is
//!   `d5 + (d5 − d4) 5^−q / (4^−q − 5^−q)`;
//! - in the layers: from 12, 24 and 48 layers at the shipped cross-section, order
//!   `log2((d12 − d24) / (d24 − d48))`, the change from 24 layers to the limit;
//! - the rest of the cross-section: s = w = 3 against s = w = 2 at m = 5, one step and so a
//!   lower bound on its part.
//!
//! Errors of every mesh are against that value.
//!
//! Run: `cargo bench --bench pneumatic_convergence` (about a quarter of an hour on 2 cores;
//! the s = 3 and 48-layer meshes dominate). `-- --quick` runs the shipped mesh and its earlier
//! layout only.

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
    let mesh = |layers, s, m, w| Mesh {
        layers,
        s,
        m,
        w,
        grading: Grading::Chambers,
    };
    let earlier = Mesh {
        grading: Grading::Radius,
        ..shipped
    };
    let mut meshes = vec![shipped, earlier];
    let (half, double) = (
        Mesh {
            layers: shipped.layers.div_ceil(2),
            ..shipped
        },
        Mesh {
            layers: 2 * shipped.layers,
            ..shipped
        },
    );
    if !quick {
        meshes.extend([
            mesh(24, 2, 3, 2),
            mesh(24, 2, 4, 2),
            mesh(24, 2, 5, 2),
            mesh(24, 3, 5, 3),
            half,
            double,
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
    if let (Some(a), Some(b), Some(c), Some(fine), Some(short), Some(base), Some(long)) = (
        find(mesh(24, 2, 3, 2)),
        find(mesh(24, 2, 4, 2)),
        find(mesh(24, 2, 5, 2)),
        find(mesh(24, 3, 5, 3)),
        find(half),
        find(shipped),
        find(double),
    ) {
        for (k, p) in pressures.iter().enumerate() {
            let dm = [a.d[k], b.d[k], c.d[k]];
            let hm = [1.0 / 3.0, 0.25, 0.2];
            let dl = [short.d[k], base.d[k], long.d[k]];
            let hl = [2.0, 1.0, 0.5];
            match (order(dm, hm), order(dl, hl)) {
                (Some(q), Some(ql)) => {
                    let e = limit(dm, hm, q);
                    let layers = limit(dl, hl, ql) - base.d[k];
                    let section = fine.d[k] - c.d[k];
                    let total = e + layers + section;
                    println!(
                        "p = {p:.3e} Pa: m = 3/4/5 (24 layers, s = w = 2): observed order {q:.2}, extrapolated {e:.4} mm; + layers ({}/{}/{}: order {ql:.2}, {} to the limit) {layers:+.4} mm; + section (s = w = 3 - 2 at m = 5) {section:+.4} mm = {total:.4} mm",
                        short.mesh.layers, base.mesh.layers, long.mesh.layers, base.mesh.layers,
                    );
                    exact[k] = Some(total);
                }
                _ => println!(
                    "p = {p:.3e} Pa: m = 3/4/5: {:.4}, {:.4}, {:.4} mm; layers: {:.4}, {:.4}, {:.4} mm: not monotone, no extrapolation",
                    dm[0], dm[1], dm[2], dl[0], dl[1], dl[2]
                ),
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
