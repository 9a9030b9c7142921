//! The sweep's settings: the scenario's `[rays]` with its defaults resolved for a model.

use crate::error::{Error, Result};
use crate::scenario::SeedKind;
use crate::statics::Model;
use crate::statics::{Start, StaticSolver};
use crate::workspace::seeds::SeedPlan;
use nalgebra::Vector3;
use serde::Serialize;

/// Resolved sweep parameters (the scenario's `[rays]` with defaults filled in).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BoundarySettings {
    /// Centre of the sphere of radiating points (m).
    pub center: Vector3<f64>,
    /// Its radius (m).
    pub radius: f64,
    /// Rays per great circle.
    pub n_z: usize,
    /// Great circles.
    pub n_x: usize,
    /// Gap threshold r (m); None = 3π × (bounding-box diagonal of the sweep's boundary
    /// points) / n_z, three ray steps on a sphere of the workspace's size.
    pub gap_threshold: Option<f64>,
    /// Gap points per gap (n_s).
    pub gap_samples: usize,
    /// Distance under which a gap point counts as interior (m); None = 1e-3 × r.
    pub interior_tol: Option<f64>,
    /// Largest acceptable relative equilibrium residual of a solution. Default 1e-6.
    pub max_residual: f64,
    /// Seed grid values per tendon (0: no grid seeds; always 0 with Sobol seeds); see
    /// [`crate::scenario::RaysSpec::seed_nd`].
    pub seed_nd: usize,
    /// Where the seeds sit: the `seed_nd` grid or Sobol points and corners
    /// ([`crate::scenario::SeedKind`]). Left out of the JSON (and so of the resume
    /// fingerprint) for the grid, as before this setting existed.
    #[serde(skip_serializing_if = "is_grid")]
    pub seeds: SeedKind,
    /// Sobol points among the seeds with `seeds = "sobol"` (besides the n_u + 1 corners); 0
    /// for the grid. See [`crate::scenario::RaysSpec::seed_count`].
    #[serde(skip_serializing_if = "is_zero")]
    pub seed_count: usize,
    /// Run the neighbour pass after the sweep and after gap filling.
    pub neighbour_pass: bool,
    /// Tolerance of the optimality certificate and of the re-solve triggers (m): a point or
    /// seed must be closer to a target than its solution by more than this. Default 1e-6.
    pub certificate_tol: f64,
    /// Copy the solutions of mirror-image rays and gaps (see
    /// [`crate::scenario::RaysSpec::mirror`]) when the model has a mirror symmetry.
    pub mirror: bool,
    /// Leave self-intersecting solutions out of the workspace (label
    /// [`PointLabel::Excluded`](crate::workspace::boundary::PointLabel::Excluded)); `[solver] self_contact = "exclude"`
    /// ([`crate::scenario::SelfContactMode`]). Default false: they are only flagged.
    pub exclude_self_contact: bool,
}

fn is_grid(k: &SeedKind) -> bool {
    *k == SeedKind::Grid
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

impl BoundarySettings {
    /// The seeds the sweep solves before its rays.
    pub fn seed_plan(&self) -> SeedPlan {
        match self.seeds {
            SeedKind::Grid => SeedPlan::Grid { n_d: self.seed_nd },
            SeedKind::Sobol => SeedPlan::Sobol {
                count: self.seed_count,
            },
        }
    }
}

/// Fill in the defaults of `[rays]` for `model` and check that the sphere lies outside the
/// robot: the centre defaults to the effector's equilibrium at mid tensions (where there is
/// none, at the highest inputs reached on the way there, [`StaticSolver::load_limit`]) and the
/// radius to twice the mesh's bounding-box diagonal.
pub fn resolve_settings(
    model: &Model,
    spec: &crate::scenario::RaysSpec,
    newton: crate::statics::NewtonSettings,
) -> Result<BoundarySettings> {
    let center = match spec.center {
        Some(c) => Vector3::from(c),
        None => {
            let u: Vec<f64> = model
                .actuators
                .iter()
                .map(|t| 0.5 * (t.lower() + t.upper()))
                .collect();
            let mut s = StaticSolver::new(model, newton)?;
            let eq = match s.solve(model, &u, Start::Rest) {
                Ok(eq) => eq,
                // None in the middle of the box (past a pressure maximum, say): the highest
                // inputs reached on the way there.
                Err(Error::NotConverged { message, .. }) => {
                    let l = s.load_limit(model, &u, 1e-3)?;
                    log::info!(
                        "rays centre: no equilibrium at the middle inputs {u:?} ({message}); the \
                         effector at {:.4} of them, the highest reached, instead",
                        l.reached
                    );
                    l.equilibrium
                }
                Err(e) => return Err(e),
            };
            model.effector_position(&eq.q)
        }
    };
    let radius = spec.radius.unwrap_or(2.0 * model.size());
    // Every node of the robot at rest must be well inside the sphere: the workspace of the tip
    // cannot be judged from radiating points that sit inside the robot.
    let far = model
        .mesh
        .nodes
        .iter()
        .map(|p| (p - center).norm())
        .fold(0.0, f64::max);
    // Scenario errors without a location: the caller places them with `Scenario::locate`.
    let rays_error = |field: &str, message: String| Error::Scenario {
        location: Default::default(),
        field: field.into(),
        message,
    };
    if radius <= far {
        return Err(rays_error(
            "rays.radius",
            format!(
                "radius {radius} m leaves radiating points inside the robot: the farthest node is {far:.4} m from the centre ({:.4}, {:.4}, {:.4}); use a radius above {:.4} m (e.g. twice that)",
                center.x, center.y, center.z, far
            ),
        ));
    }
    let n_rays = spec.n_z.checked_mul(spec.n_x);
    if !n_rays.is_some_and(|n| (1..=crate::scenario::MAX_RAYS).contains(&n)) {
        return Err(rays_error(
            "rays.n_z",
            format!(
                "n_z = {} and n_x = {} give {} rays: there must be between 1 and {}",
                spec.n_z,
                spec.n_x,
                n_rays.map_or("too many".to_string(), |n| n.to_string()),
                crate::scenario::MAX_RAYS
            ),
        ));
    }
    let seeds = spec.seeds.unwrap_or_default();
    Ok(BoundarySettings {
        center,
        radius,
        n_z: spec.n_z,
        n_x: spec.n_x,
        gap_threshold: spec.gap_threshold,
        gap_samples: spec.gap_samples,
        interior_tol: spec.interior_tol,
        max_residual: 1e-6,
        seed_nd: match seeds {
            SeedKind::Grid => spec.seed_nd.unwrap_or_else(|| {
                crate::workspace::seeds::default_seed_nd(model.n_actuators(), spec.n_z * spec.n_x)
            }),
            SeedKind::Sobol => 0,
        },
        seeds,
        seed_count: match seeds {
            SeedKind::Grid => 0,
            SeedKind::Sobol => spec.seed_count.unwrap_or_else(|| {
                crate::workspace::seeds::default_seed_count(
                    model.n_actuators(),
                    spec.n_z * spec.n_x,
                )
            }),
        },
        neighbour_pass: spec.neighbour_pass,
        certificate_tol: 1e-6,
        mirror: spec.mirror,
        exclude_self_contact: false,
    })
}
