//! Radiating points (the paper's Step 2–3): `v = c + R_x(θ_x) R_z(θ_z) v0`, `‖v0‖ = radius`,
//! `v0 = radius · e_x`, with `θ_z = 2π i / n_z` (i < n_z) and `θ_x = π j / n_x` (j < n_x).
//!
//! `R_z(θ_z) e_x = (cos θ_z, sin θ_z, 0)` sweeps a great circle through ±e_x; `R_x(θ_x)` tilts
//! that circle about the x axis, so the `n_x` circles (tilts in `[0, π)`) cover the sphere.
//! The paper's sweep is `n_z × n_x = 72 × 12 = 864` rays.
//!
//! Visiting order: serpentine over the circles — circle j is walked forward in θ_z when j is
//! even and backward when j is odd — so consecutive rays are close and each solve can start
//! from its predecessor's solution.

use nalgebra::{Rotation3, Vector3};
use serde::{Deserialize, Serialize};

/// One radiating point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Ray {
    /// Position in the visiting order (0-based); also the row order of `boundary.csv`.
    pub index: usize,
    /// Index of θ_z (0..n_z).
    pub iz: usize,
    /// Index of θ_x (0..n_x).
    pub ix: usize,
    /// θ_z (rad).
    pub theta_z: f64,
    /// θ_x (rad).
    pub theta_x: f64,
    /// The radiating point v (m).
    pub v: Vector3<f64>,
    /// Unit direction from the centre.
    pub dir: Vector3<f64>,
}

/// The ray sweep: `n_z × n_x` directions around `center` at distance `radius`.
pub fn sweep(center: Vector3<f64>, radius: f64, n_z: usize, n_x: usize) -> Vec<Ray> {
    let mut out = Vec::with_capacity(n_z * n_x);
    for ix in 0..n_x {
        let theta_x = std::f64::consts::PI * ix as f64 / n_x as f64;
        for k in 0..n_z {
            let iz = if ix % 2 == 0 { k } else { n_z - 1 - k };
            let theta_z = 2.0 * std::f64::consts::PI * iz as f64 / n_z as f64;
            let dir = direction(theta_z, theta_x);
            out.push(Ray {
                index: out.len(),
                iz,
                ix,
                theta_z,
                theta_x,
                v: center + dir * radius,
                dir,
            });
        }
    }
    out
}

/// `R_x(θ_x) R_z(θ_z) e_x`.
pub fn direction(theta_z: f64, theta_x: f64) -> Vector3<f64> {
    let rz = Rotation3::from_axis_angle(&Vector3::z_axis(), theta_z);
    let rx = Rotation3::from_axis_angle(&Vector3::x_axis(), theta_x);
    rx * (rz * Vector3::x())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sweep_covers_the_sphere_in_serpentine_order() {
        let c = Vector3::new(0.0, 0.0, 0.1);
        let rays = sweep(c, 0.5, 72, 12);
        assert_eq!(rays.len(), 864);
        for r in &rays {
            assert!(((r.v - c).norm() - 0.5).abs() < 1e-12);
            assert!((r.dir.norm() - 1.0).abs() < 1e-12);
        }
        // Consecutive rays are at most one angular step apart (5° within a circle, and at the
        // turn between circles the two rays share θ_z, one tilt step apart).
        let step = (2.0 * std::f64::consts::PI / 72.0).max(std::f64::consts::PI / 12.0);
        for w in rays.windows(2) {
            let ang = w[0].dir.dot(&w[1].dir).clamp(-1.0, 1.0).acos();
            assert!(ang <= step + 1e-9, "{ang}");
        }
        // Every direction of a fine test set is within ~half a step of some ray.
        for i in 0..50 {
            let t = i as f64 * 0.7;
            let d = Vector3::new(
                t.sin() * (1.3 * t).cos(),
                t.sin() * (1.3 * t).sin(),
                t.cos(),
            )
            .normalize();
            let best = rays
                .iter()
                .map(|r| r.dir.dot(&d))
                .fold(-1.0, f64::max)
                .acos();
            assert!(best < 0.15, "{best}");
        }
    }

    #[test]
    fn first_direction_is_e_x_and_tilt_rotates_about_x() {
        assert!((direction(0.0, 1.0) - Vector3::x()).norm() < 1e-15);
        let d = direction(std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_2);
        assert!((d - Vector3::z()).norm() < 1e-12);
    }
}
