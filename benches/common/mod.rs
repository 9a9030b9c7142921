//! Helpers shared by the bench binaries.

use softreach::statics::Model;
use std::time::Instant;

/// The value after `name` on the command line.
pub fn arg(name: &str) -> Option<String> {
    let a: Vec<String> = std::env::args().collect();
    a.iter()
        .position(|x| x == name)
        .and_then(|i| a.get(i + 1).cloned())
}

/// User + system CPU time of this process (all threads) from /proc/self/stat.
pub fn cpu_seconds() -> f64 {
    std::fs::read_to_string("/proc/self/stat")
        .ok()
        .and_then(|t| {
            let rest = &t[t.rfind(')')? + 2..];
            let f: Vec<&str> = rest.split_whitespace().collect();
            Some((f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?) / 100.0)
        })
        .unwrap_or(f64::NAN)
}

/// The median (NaN for no values).
pub fn median(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut v = v.to_vec();
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// Median wall time of one numeric Cholesky factorization of the tangent at rest (faer), in
/// the model's own ordering ([`Model::cholesky`]: AMD, or nested dissection where it fills
/// less), as the solvers factorize it.
pub fn factorization_seconds(model: &Model, reps: usize) -> f64 {
    let k = model.tangent_at_rest().expect("assembly at rest");
    let mut chol = model.cholesky().expect("symbolic analysis");
    let times: Vec<f64> = (0..reps)
        .map(|_| {
            let t = Instant::now();
            assert!(chol.factorize(&k));
            t.elapsed().as_secs_f64()
        })
        .collect();
    median(&times)
}
