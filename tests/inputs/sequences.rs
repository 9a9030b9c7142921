//! Quasi-random input vectors: the Sobol and Halton points of `forward --sequence` and of the
//! sweep's Sobol seeds, and the `forward` command line that uses them.
//!
//! Reference: the defining property of a base-b (0, 1)-sequence, which every 1-D projection of
//! the Sobol sequence is (dimension 1 is van der Corput's), and which the Halton sequence is in
//! its k-th prime base: among the first b^k points (and, for Sobol, any aligned block of 2^k
//! consecutive points) each interval [j/b^k, (j+1)/b^k) holds exactly one point. Owen
//! scrambling and random digit permutations keep the property, so it is checked on the
//! scrambled sequences of several seeds as well as on the unscrambled Sobol sequence (whose
//! dimension 1 is compared with the bit reversal of the index, exactly). Independence of two
//! seeds: no point in common, the mean distance from one cloud's points to the nearest point
//! of the other at least half the mean nearest-neighbour distance within a cloud (a slightly
//! moved copy would be far below), and for Sobol, whose seed also shuffles the index, a sample
//! correlation of the first coordinates of point i of two seeds within 0.25 (4 standard
//! deviations of 256 independent pairs). The command line: `forward --samples 64
//! --sequence sobol` on `scenarios/trunk-small.toml` writes 64 rows whose inputs are the
//! sequence's points mapped onto [0, 100] N (to 1e-12 N), and `summary.json` names the
//! sequence, the count and the seed; `--sequence` without `--samples` exits 2 naming both
//! flags; too many Sobol points exit 2 naming the limit.

use softreach::forward::sequence::{
    Halton, SOBOL_MAX_POINTS, Sequence, sobol_point, unit_points, unscrambled_sobol,
};
use std::path::PathBuf;
use std::process::Command;

/// Counts of `xs` in the `b^k` intervals [j/b^k, (j+1)/b^k).
fn counts(xs: impl Iterator<Item = f64>, cells: usize) -> Vec<usize> {
    let mut c = vec![0; cells];
    for x in xs {
        assert!((0.0..1.0).contains(&x), "{x} outside [0, 1)");
        c[((x * cells as f64) as usize).min(cells - 1)] += 1;
    }
    c
}

fn sobol(i: usize, d: usize, seed: u64) -> Vec<f64> {
    let mut x = vec![0.0; d];
    sobol_point(i as u32, seed, &mut x);
    x
}

#[test]
fn unscrambled_sobol_is_van_der_corput_in_dimension_one_and_stratified_in_each() {
    let d = 9;
    let mut x = vec![0.0; d];
    unscrambled_sobol(0, &mut x);
    assert!(x.iter().all(|&v| v == 0.0), "point 0 is the origin: {x:?}");
    for i in 0..4096u32 {
        unscrambled_sobol(i, &mut x);
        assert_eq!(x[0], i.reverse_bits() as f64 / 4_294_967_296.0, "index {i}");
    }
    for k in 0..=12 {
        let n = 1usize << k;
        let pts: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                let mut x = vec![0.0; d];
                unscrambled_sobol(i as u32, &mut x);
                x
            })
            .collect();
        for dim in 0..d {
            let c = counts(pts.iter().map(|p| p[dim]), n);
            assert!(c.iter().all(|&c| c == 1), "k {k} dimension {dim}: {c:?}");
        }
    }
}

#[test]
fn scrambled_sobol_points_are_stratified_in_every_aligned_block() {
    let d = 9;
    for seed in [0u64, 1, 2, 12_345, u64::MAX] {
        let pts: Vec<Vec<f64>> = (0..4096).map(|i| sobol(i, d, seed)).collect();
        for k in 0..=12 {
            let n = 1usize << k;
            // The first 2^k points, and the next aligned block of 2^k.
            for block in [0..n, n..2 * n] {
                if block.end > pts.len() {
                    continue;
                }
                for dim in 0..d {
                    let c = counts(pts[block.clone()].iter().map(|p| p[dim]), n);
                    assert!(
                        c.iter().all(|&c| c == 1),
                        "seed {seed} k {k} block {block:?} dimension {dim}: {c:?}"
                    );
                }
            }
        }
    }
    // The last points of the sequence are in the cube too.
    for i in [SOBOL_MAX_POINTS - 2, SOBOL_MAX_POINTS - 1] {
        assert!(sobol(i, d, 3).iter().all(|x| (0.0..1.0).contains(x)));
    }
}

fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let cov: f64 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f64 = a.iter().map(|x| (x - ma).powi(2)).sum();
    let vb: f64 = b.iter().map(|y| (y - mb).powi(2)).sum();
    cov / (va * vb).sqrt()
}

/// Mean over the points of `b` of the distance to the nearest point of `a` (other than
/// itself when `a` is `b`).
fn mean_nearest(a: &[f64], b: &[f64], d: usize) -> f64 {
    let dist = |p: &[f64], q: &[f64]| -> f64 {
        p.iter()
            .zip(q)
            .map(|(x, y)| (x - y).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let n = b.len() / d;
    b.chunks(d)
        .map(|q| {
            a.chunks(d)
                .map(|p| dist(p, q))
                .filter(|&r| r > 0.0)
                .fold(f64::INFINITY, f64::min)
        })
        .sum::<f64>()
        / n as f64
}

#[test]
fn seeds_choose_independent_sequences_and_repeat_exactly() {
    for seq in [Sequence::Sobol, Sequence::Halton] {
        let (n, d) = (256, 3);
        let a = unit_points(seq, n, d, 1).unwrap();
        assert_eq!(a, unit_points(seq, n, d, 1).unwrap(), "{seq:?}: same seed");
        assert!(a.iter().all(|x| (0.0..1.0).contains(x)), "{seq:?}");
        let within = mean_nearest(&a, &a, d);
        for other in [2u64, 3, 1 << 40] {
            let b = unit_points(seq, n, d, other).unwrap();
            let shared = a.chunks(d).filter(|p| b.chunks(d).any(|q| q == *p)).count();
            assert_eq!(shared, 0, "{seq:?} seeds 1 and {other} share points");
            // The other cloud is no slightly moved copy: its points are about as far from
            // this cloud's as this cloud's points are from each other.
            let across = mean_nearest(&a, &b, d);
            println!("{seq:?} seeds 1, {other}: nearest {across:.4} across, {within:.4} within");
            assert!(
                across > 0.5 * within,
                "{seq:?} seeds 1 and {other}: {across} vs {within}"
            );
            // Sobol's seed also shuffles the index: point i of one seed says nothing about
            // point i of another.
            if seq == Sequence::Sobol {
                let first = |u: &[f64]| u.iter().step_by(d).copied().collect::<Vec<f64>>();
                let r = correlation(&first(&a), &first(&b));
                assert!(r.abs() < 0.25, "seeds 1 and {other}: correlation {r}");
            }
        }
    }
}

#[test]
fn scrambled_halton_is_stratified_in_its_bases() {
    for seed in [0u64, 1, 99] {
        let h = Halton::new(4, seed);
        assert_eq!(h.dimensions(), 4);
        for (dim, base) in [(0usize, 2usize), (1, 3), (2, 5), (3, 7)] {
            let mut k = 1;
            while base.pow(k) <= 3125 {
                let n = base.pow(k);
                let mut x = [0.0; 4];
                let c = counts(
                    (0..n).map(|i| {
                        h.point(i as u64, &mut x);
                        x[dim]
                    }),
                    n,
                );
                assert!(
                    c.iter().all(|&c| c == 1),
                    "seed {seed} base {base} k {k}: {c:?}"
                );
                k += 1;
            }
        }
    }
}

#[test]
fn the_sobol_sequence_refuses_what_it_cannot_give() {
    let e = unit_points(Sequence::Sobol, SOBOL_MAX_POINTS + 1, 3, 1).unwrap_err();
    assert!(e.to_string().contains("at most 65536 points"), "{e}");
    let e = unit_points(Sequence::Sobol, 4, 257, 1).unwrap_err();
    assert!(e.to_string().contains("at most 256 dimensions"), "{e}");
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("softreach-seq-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn forward(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_softreach"))
        .arg("forward")
        .arg("scenarios/trunk-small.toml")
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn summary(dir: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn forward_solves_the_sobol_points_and_records_the_sampling() {
    let dir = temp_dir("sobol");
    let d = dir.to_str().unwrap();
    let (code, out, err) = forward(&[
        "-o",
        d,
        "--samples",
        "64",
        "--sequence",
        "sobol",
        "--seed",
        "5",
    ]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(
        out.contains("Owen-scrambled Sobol sequence, seed 5"),
        "{out}"
    );
    let csv = std::fs::read_to_string(dir.join("forward.csv")).unwrap();
    let mut lines = csv.lines();
    assert!(
        lines
            .next()
            .unwrap()
            .starts_with("index,u1,u2,u3,px,py,pz,")
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 64);
    // Rows in sequence order; the inputs are the points mapped onto [0, 100] N.
    let unit = unit_points(Sequence::Sobol, 64, 3, 5).unwrap();
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r[0], i.to_string());
        for k in 0..3 {
            let u: f64 = r[1 + k].parse().unwrap();
            assert!(
                (u - 100.0 * unit[i * 3 + k]).abs() < 1e-12,
                "row {i}: {r:?}"
            );
        }
        assert_eq!(r[7], "true", "row {i} converged");
    }
    let s = summary(&dir);
    assert_eq!(
        s["sampling"],
        serde_json::json!({"kind": "sobol", "samples": 64, "seed": 5, "scrambling": "owen"})
    );
    // The keys that were there before stay.
    assert_eq!(s["points"], 64);
    assert_eq!(s["planned_points"], 64);
    assert_eq!(s["settings"]["tensions"]["mode"], "sobol");

    // A grid records its nd; the default sequence is today's random one.
    let grid = temp_dir("grid");
    let (code, out, err) = forward(&["-o", grid.to_str().unwrap(), "--nd", "2"]);
    assert_eq!(code, 0, "{out}{err}");
    assert_eq!(
        summary(&grid)["sampling"],
        serde_json::json!({"kind": "grid", "nd": 2})
    );
    let random = temp_dir("random");
    let (code, out, err) = forward(&["-o", random.to_str().unwrap(), "--samples", "3"]);
    assert_eq!(code, 0, "{out}{err}");
    assert_eq!(
        summary(&random)["sampling"],
        serde_json::json!({"kind": "random", "samples": 3, "seed": 1})
    );
    for d in [dir, grid, random] {
        std::fs::remove_dir_all(d).ok();
    }
}

#[test]
fn forward_refuses_a_sequence_without_samples_and_too_many_sobol_points() {
    let dir = temp_dir("refused");
    let d = dir.to_str().unwrap();
    let (code, _, err) = forward(&["-o", d, "--sequence", "sobol"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--sequence") && err.contains("--samples"),
        "{err}"
    );
    let (code, _, err) = forward(&["-o", d, "--nd", "3", "--sequence", "halton"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--sequence"), "{err}");
    let (code, _, err) = forward(&["-o", d, "--samples", "65537", "--sequence", "sobol"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("at most --samples 65536"), "{err}");
    let (code, _, err) = forward(&["-o", d, "--samples", "4", "--sequence", "lattice"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("sobol"), "{err}");
    assert!(!dir.join("forward.csv").exists(), "nothing written");
    std::fs::remove_dir_all(dir).ok();
}
