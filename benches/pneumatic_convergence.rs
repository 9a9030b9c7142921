//! Mesh convergence of the three-chamber trunk (`scenarios/pneumatic-3-chambers.toml`).
//!
//! For each mesh (layers along the length, in-plane `subdivisions` s) it prints the free DOFs
//! and the tip displacement at one chamber's pressure, u = (p, 0, 0) for p at half and at the
//! full pressure bound (each a Newton solve from rest, timed), and the chamber's volume.
//!
//! Extrapolation: in the cross-section, at 24 layers, from s = 1, 2, 3 (element
//! size h ∝ 1/s) the observed order p solves
//! `(d1 − d2) / (d2 − d3) = (1 − 2^−p) / (2^−p − 3^−p)` and the extrapolated value is
//! `d3 + (d3 − d2) / ((3/2)^p − 1)`; the layers' effect is added as the difference between
//! 48 and 24 layers at s = 2 (one refinement step, its order not measured). Errors of every
//! mesh are against that value.
//!
//! Run: `cargo bench --bench pneumatic_convergence` (about 30 minutes on 2 cores; the s = 3
//! mesh dominates). `-- --quick` leaves out s = 3 and the extrapolation.

use softreach::scenario::Scenario;
use softreach::statics::{NewtonSettings, Start, StaticSolver};
use std::path::Path;
use std::time::Instant;

const SCENARIO: &str = "scenarios/pneumatic-3-chambers.toml";

struct Row {
    layers: usize,
    s: usize,
    dofs: usize,
    d: Vec<f64>,
    volume: Vec<f64>,
    seconds: Vec<f64>,
}

fn solve(layers: usize, s: usize, pressures: &[f64]) -> Row {
    let mut sc = Scenario::load(Path::new(SCENARIO)).expect("scenario");
    sc.spec.mesh.layers = Some(layers);
    sc.spec.mesh.subdivisions = Some(s);
    let (model, _) = sc.build_model().expect("model");
    let mut solver = StaticSolver::new(&model, NewtonSettings::default()).expect("solver");
    let rest = model.effector_position(&vec![0.0; model.n_free]);
    let mut scratch = softreach::fem::model::ModelScratch::default();
    let mut row = Row {
        layers,
        s,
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
        assert!(
            eq.converged,
            "{layers} layers, s = {s}, p = {p}: no equilibrium"
        );
        row.d
            .push((model.effector_position(&eq.q) - rest).norm() * 1e3);
        row.volume
            .push(-model.actuator_values(&eq.q, &mut scratch)[0] * 1e6);
        eprintln!(
            "  {layers} layers, s = {s}, p = {p:.3e} Pa: |d| = {:.4} mm, {:.1} s",
            row.d.last().unwrap(),
            row.seconds.last().unwrap()
        );
    }
    row
}

/// The observed order p of three values at h, h/2, h/3 (bisection on the ratio equation).
fn order(d1: f64, d2: f64, d3: f64) -> Option<f64> {
    let ratio = (d1 - d2) / (d2 - d3);
    let f = |p: f64| (1.0 - 2f64.powf(-p)) / (2f64.powf(-p) - 3f64.powf(-p)) - ratio;
    let (mut lo, mut hi) = (0.05, 12.0);
    if f(lo) * f(hi) > 0.0 {
        return None;
    }
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if f(lo) * f(mid) <= 0.0 {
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
    let mut meshes = vec![(24, 1), (48, 1), (24, 2), (48, 2)];
    if !quick {
        meshes.push((24, 3));
    }
    let rows: Vec<Row> = meshes
        .iter()
        .map(|&(l, s)| solve(l, s, &pressures))
        .collect();
    println!(
        "softreach mesh convergence: three-chamber trunk, tip displacement |d| (mm) at u = (p, 0, 0) Pa, Newton from rest"
    );
    let find = |l: usize, s: usize| rows.iter().find(|r| r.layers == l && r.s == s);
    let mut exact = vec![None; pressures.len()];
    if let (Some(a), Some(b), Some(c), Some(l48)) =
        (find(24, 1), find(24, 2), find(24, 3), find(48, 2))
    {
        for (k, p) in pressures.iter().enumerate() {
            let (d1, d2, d3) = (a.d[k], b.d[k], c.d[k]);
            match order(d1, d2, d3) {
                Some(q) => {
                    let e = d3 + (d3 - d2) / (1.5f64.powf(q) - 1.0);
                    let layer_corr = l48.d[k] - b.d[k];
                    println!(
                        "p = {p:.3e} Pa: s = 1/2/3 at 24 layers: observed order {q:.2}, extrapolated {e:.4} mm; layers (48 - 24 at s = 2) {layer_corr:+.4} mm: {:.4} mm",
                        e + layer_corr
                    );
                    exact[k] = Some(e + layer_corr);
                }
                None => println!(
                    "p = {p:.3e} Pa: s = 1/2/3 at 24 layers: {d1:.4}, {d2:.4}, {d3:.4} mm do not converge monotonically; no extrapolation"
                ),
            }
        }
    }
    print!("{:<10} {:>9}", "mesh", "free_dofs");
    for p in &pressures {
        print!(
            " {:>12} {:>8} {:>10} {:>7}",
            format!("d@{:.1}MPa", p / 1e6),
            "err",
            "V_cm3",
            "t_s"
        );
    }
    println!();
    for r in &rows {
        print!("{:<10} {:>9}", format!("{}x s{}", r.layers, r.s), r.dofs);
        for (k, e) in exact.iter().enumerate() {
            let err = e.map_or("-".to_string(), |e| {
                format!("{:+.2}%", 100.0 * (r.d[k] / e - 1.0))
            });
            print!(
                " {:>12.4} {:>8} {:>10.5} {:>7.1}",
                r.d[k], err, r.volume[k], r.seconds[k]
            );
        }
        println!();
    }
}
