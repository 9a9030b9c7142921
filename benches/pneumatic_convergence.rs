//! Mesh convergence of the three-chamber trunk (`scenarios/pneumatic-3-chambers.toml`).
//!
//! For each mesh (layers along the length; in the cross-section `subdivisions` s, which sets
//! the 12 s sectors and the core's rings, `chamber_cells` m across the chambers and
//! `wall_cells` w across the outer wall; the default `grading = "chambers"` unless the row
//! says `radius`) it prints the free DOFs and the tip displacement at one chamber's pressure,
//! u = (p, 0, 0) for p at half and at the full pressure bound (each a Newton solve from rest,
//! timed), and the chamber's volume.
//!
//! The extrapolated value is the base mesh's (24 layers, s 2, m 3, w 2) plus the change
//! to the limit in each direction apart, each from three meshes that refine in that direction
//! alone (cell size h ∝ 1 / count): the observed order q solves
//! `(d0 − d1) / (d1 − d2) = (h0^q − h1^q) / (h1^q − h2^q)` and the limit is
//! `d2 + (d2 − d1) h2^q / (h1^q − h2^q)`:
//! - m = 3, 4, 5 across the chambers (m = 5's rings are clustered a little less on 24
//!   sectors, so that its elements stay valid. From m = 2, 3, 4 instead, all clustered alike,
//!   the order is about 3.5 and the change to the limit about a quarter smaller: m = 2 is not
//!   yet in the asymptotic range. The larger change is taken);
//! - s = 2, 3, 4, the sectors (at half pressure most of the base's error is theirs);
//! - 12, 24, 48 layers;
//! - w = 2, 3, 4 across the wall, at s = 3 (on 24 sectors w = 4 keeps valid elements only
//!   with far less clustering).
//!
//! Adding the parts assumes the directions do not interact; the benchmark tests that on
//! 24 × 3, 4, 3, its value predicted from its one-direction changes against its solve.
//! The shipped mesh is one of the rows.
//!
//! Errors of every mesh are against the extrapolated value. Where a direction's values do
//! not fit a positive order (at half pressure the wall's cells at s = 3: 34.916, 34.975,
//! 35.025 mm, docs/notes/2026-12-25-section-convergence.md) the benchmark says so and gives
//! no extrapolated value or errors at that pressure.
//!
//! Run: `cargo bench --bench pneumatic_convergence` (about 45 minutes on 2 cores; the
//! s = 3 meshes take most of it).
//! `-- --quick` runs the shipped mesh, the base and the base's earlier layout only.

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
/// `(d0 − d1) / (d1 − d2) = (h0^q − h1^q) / (h1^q − h2^q)` for q in [0.05, 12]; None when
/// no such q fits (values that do not converge monotonically, or whose steps shrink too
/// slowly).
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
    let mesh = |layers: usize, s: usize, m: usize, w: usize| Mesh {
        layers,
        s,
        m,
        w,
        grading: Grading::Chambers,
    };
    // The families refine this base in one direction each.
    let base = mesh(24, 2, 3, 2);
    let earlier = Mesh {
        grading: Grading::Radius,
        ..base
    };
    let inv = |n: [usize; 3]| n.map(|n| 1.0 / n as f64);
    let families: [(&str, [Mesh; 3], [f64; 3]); 4] = [
        (
            "m",
            [base, mesh(24, 2, 4, 2), mesh(24, 2, 5, 2)],
            inv([3, 4, 5]),
        ),
        (
            "s",
            [base, mesh(24, 3, 3, 2), mesh(24, 4, 3, 2)],
            inv([2, 3, 4]),
        ),
        (
            "layers",
            [mesh(12, 2, 3, 2), base, mesh(48, 2, 3, 2)],
            [2.0, 1.0, 0.5],
        ),
        // At s = 3: on 24 sectors the wall's thin end cells keep valid elements at w = 4
        // only with far less clustering, on 36 with the full one.
        (
            "w",
            [mesh(24, 3, 3, 2), mesh(24, 3, 3, 3), mesh(24, 3, 3, 4)],
            inv([2, 3, 4]),
        ),
    ];
    let check = mesh(24, 3, 4, 3);
    let mut meshes = vec![shipped, base, earlier];
    if !quick {
        for (_, f, _) in &families {
            meshes.extend(f);
        }
        meshes.push(check);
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
    let d_of = |m: Mesh, k: usize| find(m).expect("solved").d[k];
    let mut exact = vec![None; pressures.len()];
    if !quick {
        for (k, p) in pressures.iter().enumerate() {
            let mut total = d_of(base, k);
            let mut parts = Vec::new();
            let mut ok = true;
            for (name, f, h) in &families {
                let dv = f.map(|m| d_of(m, k));
                // The change to the limit from the base, or for w (whose family does not
                // hold the base) from its s = 3 counterpart, the family's first mesh.
                let start = dv[f.iter().position(|&m| m == base).unwrap_or(0)];
                match order(dv, *h) {
                    Some(q) => {
                        let change = limit(dv, *h, q) - start;
                        total += change;
                        parts.push(format!(
                            "{name} ({}): order {q:.2}, {change:+.4} mm",
                            f.map(|m| m.label()).join(", ")
                        ));
                    }
                    None => {
                        ok = false;
                        parts.push(format!(
                            "{name}: {:.4}, {:.4}, {:.4} mm, no positive order",
                            dv[0], dv[1], dv[2]
                        ));
                    }
                }
            }
            println!(
                "p = {p:.3e} Pa: {} {}: {} = {total:.4} mm",
                base.label(),
                d_of(base, k),
                parts.join("; ")
            );
            if ok {
                exact[k] = Some(total);
            }
            // Additivity: the check mesh against the base plus its one-direction changes.
            let one = |m: Mesh| d_of(m, k) - d_of(base, k);
            let predicted = d_of(base, k)
                + one(mesh(24, 3, 3, 2))
                + one(mesh(24, 2, 4, 2))
                + (d_of(mesh(24, 3, 3, 3), k) - d_of(mesh(24, 3, 3, 2), k));
            println!(
                "  {}: base plus its one-direction changes {predicted:.4} mm, solved {:.4} mm ({:+.4} mm)",
                check.label(),
                d_of(check, k),
                d_of(check, k) - predicted
            );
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
