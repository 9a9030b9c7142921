//! The ray problem: the reachable point closest to a target (the paper's eqs. 4 and 5).
//!
//! ```text
//!   minimise    ‖p_E(q) − v‖²                       p_E(q) = p_E⁽⁰⁾ + C q
//!   over        x = (u, q) ∈ R^{n_u} × R^{n_free}     tensions first (N), then displacements (m)
//!   subject to  r(q; u) = f_int(q) + Σ_k u_k ∇L_k(q) − f_ext = 0      (one row per free dof)
//!               min_tension_k ≤ u_k ≤ max_tension_k,  q free.
//! ```
//!
//! Derivatives (posed "full space": u and q are both variables, equilibrium is a constraint):
//! the Jacobian is `[∇L_1 … ∇L_{n_u} | K(q; u)]` with the full symmetric tangent `K`, and the
//! Hessian of `σ f + λᵀ r` has the blocks `qq: 2σ CᵀC + ∇²_qq(λᵀ r)` (third derivatives of
//! the energy, [`crate::fem::hessian`]), `u_k q: ∇²L_k λ` and `uu: 0`. Both patterns are built
//! once in [`RayNlp::new`]; evaluations write values in place through slot maps and allocate
//! nothing.
//!
//! # Scaling
//! Ipopt sees scaled quantities ([`RayScaling`]): `q = ℓ q̂` (length unit ℓ, 1 mm for our
//! robots), `u_k = ū_k û_k` (ū_k the tension bound, so `û ∈ [0, 1]`), rows `ĉ = r / f̄` (force
//! unit f̄ = the largest tension bound) and objective `f̂ = ω ‖p_E − v‖² / ℓ²` (distances in
//! units of ℓ, weighted by `ω = ℓ / (2 D)` with D the target's distance from the rest effector,
//! so the objective's gradient is O(1) however far the radiating sphere is). Everything public
//! is unscaled unless it says otherwise; [`RayState`] holds Ipopt's scaled iterate and
//! multipliers.
//!
//! Evidence (`report_ray_timings` in `tests/workspace/ray_nlp.rs`, 3 rays each on trunk-small and the
//! 2508-dof trunk, default settings): posed in metres and newtons ([`RayScaling::si`]) Ipopt
//! still converges, 0.3–0.7 nm farther from the target, tensions within 3e-6 N, but took 54
//! instead of 18 iterations on one fine-trunk ray and 18 instead of 11 on one trunk-small ray
//! (the other four within ±20 %). Before the objective weight and the `theta_max_fact` cap,
//! SI units stopped 13 nm farther with active tensions 2e-5 N inside their bounds on
//! trunk-small (an earlier formulation, measured before this code, was reported to stop 15 µm
//! farther; not reproduced here).
//!
//! # Starting points
//! Cold start ([`ColdStart`], no multipliers): by default the rest configuration `q = 0` with
//! every tension in the middle of its range (measured the fewest iterations); also rest at the
//! lower bounds, or the equilibrium at mid-range tensions. Warm start: a previous ray's
//! iterate and multipliers ([`RayNlp::set_start`]), e.g. the neighbouring ray's solution.

use std::time::Instant;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::Nlp;
use super::ipopt::kkt::{self, KktSolver};
use super::ipopt::{IpoptOptions, IpoptSolver, MuStrategy, RawOption, Solution};
use super::solver::{EquilibriumPoint, Outcome, RayResult, RaySolver, RayStart};
use crate::fem::assembly::NONE;
use crate::fem::hessian::HessianScratch;
use crate::fem::model::norm;
use crate::statics::Model;
use crate::statics::{NewtonSettings, Start, StaticSolver};
use crate::{Error, Result};

/// Units of the scaled problem Ipopt sees (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RayScaling {
    /// Length unit ℓ (m): `q = ℓ q̂`, objective `ω ‖p_E − v‖² / ℓ²`.
    pub length: f64,
    /// Force unit f̄ (N) of the equilibrium rows: `ĉ = r / f̄`.
    pub force: f64,
    /// Tension unit ū_k (N) per tendon, (n_u,): `u_k = ū_k û_k`.
    pub tension: Vec<f64>,
}

impl RayScaling {
    /// The default units for `model`: ℓ = the power of ten nearest to 1 % of the robot size
    /// (bounding-box diagonal; 1 mm for robots 5.5–55 cm across), ū_k = `max_tension_k`
    /// (1 N when that is 0), f̄ = the largest ū_k (1 N without tendons).
    ///
    /// Why: tensions then lie in [0, 1], the tendon columns of the Jacobian (`∇L_k ū_k / f̄`)
    /// are O(1), and the stiffness columns `K ℓ / f̄` (the force per mm of displacement in
    /// units of the largest tension) are O(1) too. Measured at the cold start for every
    /// scenario in `scenarios/`: tendon entries ≤ 0.6–0.8, stiffness entries median 0.3–0.4,
    /// largest 12–30.
    pub fn for_model(model: &Model) -> RayScaling {
        let size = model.size();
        let length = if size > 0.0 && size.is_finite() {
            10f64.powf((size / 100.0).log10().round())
        } else {
            1e-3
        };
        let tension: Vec<f64> = model
            .actuators
            .iter()
            .map(|t| if t.upper() > 0.0 { t.upper() } else { 1.0 })
            .collect();
        let force = tension.iter().copied().fold(0.0, f64::max);
        RayScaling {
            length,
            force: if force > 0.0 { force } else { 1.0 },
            tension,
        }
    }

    /// No scaling: metres and newtons (for comparisons; converges worse).
    pub fn si(n_u: usize) -> RayScaling {
        RayScaling {
            length: 1.0,
            force: 1.0,
            tension: vec![1.0; n_u],
        }
    }

    /// Checks that every unit is positive and finite and that there is one tension unit per
    /// tendon.
    pub fn validate(&self, n_u: usize) -> Result<()> {
        let ok = |v: f64| v > 0.0 && v.is_finite();
        if !ok(self.length) || !ok(self.force) {
            return Err(Error::InvalidArgument(format!(
                "ray scaling: length ({} m) and force ({} N) units must be positive and finite",
                self.length, self.force
            )));
        }
        if self.tension.len() != n_u {
            return Err(Error::InvalidArgument(format!(
                "ray scaling: {} input units for {n_u} actuators; give one per actuator",
                self.tension.len()
            )));
        }
        if let Some(k) = self.tension.iter().position(|&t| !ok(t)) {
            return Err(Error::InvalidArgument(format!(
                "ray scaling: tension unit {k} = {} N must be positive and finite",
                self.tension[k]
            )));
        }
        Ok(())
    }
}

/// The cold starting point (no multipliers).
///
/// Measured with the default [`FullSpaceSettings`] (cold solves; trunk rays: 36 targets 0.3 m
/// from (0, 0, 0.1), azimuths 0–330° in 30° steps at elevations −45°, 0° and 45°; beam-small:
/// the 5 far targets of `tests/workspace/ray_nlp.rs`), total Ipopt iterations, no failures anywhere:
///
/// | start | beam-small (5) | trunk-small (36) | trunk-3-tendons, 2508 dofs (36) |
/// |---|---|---|---|
/// | `Midpoint` | 65 | 488 | 987 (216 s) |
/// | `LowerBound` | 65 | 527 | 1312 (226 s) |
/// | `MidpointEquilibrium` | 59 | 497 | 1298 (257 s) |
///
/// Without the `theta_max_fact` cap (see [`FullSpaceSettings::ipopt`]) the starts differ
/// more: `LowerBound` then failed on 1 of 5 beam rays, 2 of 36 trunk-small rays and 5 of 36
/// on the fine trunk, `MidpointEquilibrium` on 2 of 5 beam rays and 1 of 36 trunk-small rays
/// (and 2 of the first 9 fine-trunk rays), `Midpoint` on 3 of 36 on the fine trunk only.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum ColdStart {
    /// Rest (q = 0) with every tension at its lower bound.
    LowerBound,
    /// Rest (q = 0) with every tension in the middle of its range (default).
    #[default]
    Midpoint,
    /// Every tension in the middle of its range and q its equilibrium (one Newton solve with
    /// [`StaticSolver`] when the cold start is set): Ipopt starts feasible.
    MidpointEquilibrium,
}

/// Ipopt's iterate and multipliers in the scaled units of one [`RayNlp`]: what a warm start
/// needs. Serialisable for checkpoints.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RayState {
    /// Scaled variables `(û, q̂)`, (n_u + n_free,).
    pub x: Vec<f64>,
    /// Lower-bound multipliers, (n_u + n_free,), ≥ 0.
    pub z_l: Vec<f64>,
    /// Upper-bound multipliers, (n_u + n_free,), ≥ 0.
    pub z_u: Vec<f64>,
    /// Equilibrium-row multipliers, (n_free,).
    pub lambda: Vec<f64>,
}

impl RayState {
    /// The state of an Ipopt solution, or None when Ipopt produced no finite iterate.
    pub fn from_solution(s: &Solution) -> Option<RayState> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        (finite(&s.x) && finite(&s.z_l) && finite(&s.z_u) && finite(&s.lambda)).then(|| RayState {
            x: s.x.clone(),
            z_l: s.z_l.clone(),
            z_u: s.z_u.clone(),
            lambda: s.lambda.clone(),
        })
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Cache {
    Empty,
    Residual,
    Tangent,
}

/// The ray problem for one model as an [`Nlp`] (scaled; see the module docs). The target `v`
/// and the starting point change per solve; patterns, maps and buffers are fixed.
#[derive(Debug)]
pub struct RayNlp<'m> {
    model: &'m Model,
    scaling: RayScaling,
    target: Vector3<f64>,
    obj_weight: f64,
    n_u: usize,
    p0: Vector3<f64>,
    /// Effector selection C as (component, free dof, weight).
    select: Vec<(usize, usize, f64)>,
    /// Per tendon: the free dofs it acts on (rows of its Jacobian column / Hessian row).
    tendon_rows: Vec<Vec<usize>>,
    jac_pattern: Vec<(usize, usize)>,
    /// Per tendon: first Jacobian entry of its column (entries follow `tendon_rows`).
    jac_u_start: Vec<usize>,
    /// Per tangent slot (i ≥ j): the Jacobian entries of (i, j) and (j, i) (NONE on the
    /// diagonal).
    jac_k: Vec<(u32, u32)>,
    hess_pattern: Vec<(usize, usize)>,
    hess_u_start: Vec<usize>,
    /// Per tangent slot: its Hessian entry.
    hess_k: Vec<u32>,
    /// Entries of 2 CᵀC: (Hessian entry, value).
    hess_cc: Vec<(usize, f64)>,
    /// Scaled cold starting point.
    cold_x: Vec<f64>,
    start: Option<RayState>,
    // Buffers, allocated once.
    u: Vec<f64>,
    q: Vec<f64>,
    r: Vec<f64>,
    k_vals: Vec<f64>,
    h_vals: Vec<f64>,
    lam: Vec<f64>,
    tmp: Vec<f64>,
    scratch: HessianScratch,
    cache: Cache,
    cache_x: Vec<f64>,
}

impl<'m> RayNlp<'m> {
    /// Builds the patterns and buffers for `model` (target at the effector's rest position,
    /// cold start at the lower bounds).
    ///
    /// Errors when the model has no tendon, a tension range is invalid or the scaling does not
    /// fit the model.
    pub fn new(model: &'m Model, scaling: RayScaling) -> Result<Self> {
        let n_u = model.n_actuators();
        if n_u == 0 {
            return Err(Error::InvalidArgument(
                "the ray problem needs at least one actuator; add a [[tendon]] or a [[cavity]] to the scenario"
                    .into(),
            ));
        }
        for t in &model.actuators {
            if !(t.lower().is_finite() && t.upper().is_finite()) || t.lower() > t.upper() {
                return Err(Error::InvalidArgument(format!(
                    "{} {}: {} range [{}, {}] {} must be finite with min <= max",
                    t.kind().as_str(),
                    t.name(),
                    t.kind().input(),
                    t.lower(),
                    t.upper(),
                    t.kind().unit()
                )));
            }
        }
        scaling.validate(n_u)?;
        let n = model.n_free;
        let p = &model.pattern;
        let tendon_rows: Vec<Vec<usize>> = (0..n_u).map(|k| model.actuator_free_dofs(k)).collect();

        // Jacobian: tendon columns, then both triangles of K.
        let mut jac_pattern = Vec::new();
        let mut jac_u_start = Vec::with_capacity(n_u);
        for (k, rows) in tendon_rows.iter().enumerate() {
            jac_u_start.push(jac_pattern.len());
            jac_pattern.extend(rows.iter().map(|&i| (i, k)));
        }
        let mut jac_k = vec![(NONE, NONE); p.nnz()];
        // Hessian (lower triangle): u–q cross block, then the tangent pattern, then any CᵀC
        // entries outside it.
        let mut hess_pattern = Vec::new();
        let mut hess_u_start = Vec::with_capacity(n_u);
        for (k, rows) in tendon_rows.iter().enumerate() {
            hess_u_start.push(hess_pattern.len());
            hess_pattern.extend(rows.iter().map(|&i| (n_u + i, k)));
        }
        let mut hess_k = vec![NONE; p.nnz()];
        for j in 0..n {
            for s in p.col_ptr[j]..p.col_ptr[j + 1] {
                let i = p.row_idx[s];
                let lower = jac_pattern.len() as u32;
                jac_pattern.push((i, n_u + j));
                let upper = if i != j {
                    jac_pattern.push((j, n_u + i));
                    lower + 1
                } else {
                    NONE
                };
                jac_k[s] = (lower, upper);
                hess_k[s] = hess_pattern.len() as u32;
                hess_pattern.push((n_u + i, n_u + j));
            }
        }
        let select = model.effector_selection();
        let mut hess_cc: Vec<(usize, f64)> = Vec::new();
        for &(ca, da, wa) in &select {
            for &(cb, db, wb) in &select {
                if ca != cb || da < db {
                    continue;
                }
                let entry = match p.slot(da, db) {
                    Some(s) => hess_k[s] as usize,
                    None => match hess_pattern.iter().position(|&e| e == (n_u + da, n_u + db)) {
                        Some(e) => e,
                        None => {
                            hess_pattern.push((n_u + da, n_u + db));
                            hess_pattern.len() - 1
                        }
                    },
                };
                hess_cc.push((entry, 2.0 * wa * wb));
            }
        }
        let mut nlp = RayNlp {
            model,
            scaling,
            target: model.effector_rest(),
            obj_weight: 1.0,
            n_u,
            p0: model.effector_rest(),
            select,
            tendon_rows,
            jac_pattern,
            jac_u_start,
            jac_k,
            hess_pattern,
            hess_u_start,
            hess_k,
            hess_cc,
            cold_x: Vec::new(),
            start: None,
            u: vec![0.0; n_u],
            q: vec![0.0; n],
            r: vec![0.0; n],
            k_vals: vec![0.0; p.nnz()],
            h_vals: vec![0.0; p.nnz()],
            lam: vec![0.0; n],
            tmp: vec![0.0; n],
            scratch: HessianScratch::default(),
            cache: Cache::Empty,
            cache_x: vec![0.0; n_u + n],
        };
        nlp.set_cold_start(ColdStart::LowerBound)?;
        Ok(nlp)
    }

    /// The model.
    pub fn model(&self) -> &'m Model {
        self.model
    }

    /// The units Ipopt's problem is posed in.
    pub fn scaling(&self) -> &RayScaling {
        &self.scaling
    }

    /// The target v (m).
    pub fn target(&self) -> Vector3<f64> {
        self.target
    }

    /// Sets the target v (m) for the next solve.
    pub fn set_target(&mut self, v: Vector3<f64>) {
        self.target = v;
        // Objective weight ω = ℓ / (2 D), D the target's distance from the rest effector: the
        // scaled objective's gradient is then O(1) whatever the sphere's radius. Unweighted, a
        // target 0.5 m away gives gradients ~1e3 and Ipopt wanders far from equilibrium (one ray
        // took 1429 iterations where the weighted problem takes ~20).
        let d = (v - self.p0).norm().max(self.scaling.length);
        self.obj_weight = self.scaling.length / (2.0 * d);
    }

    /// The objective weight ω of the current target (see [`set_target`](Self::set_target)).
    pub fn objective_weight(&self) -> f64 {
        self.obj_weight
    }

    /// Sets the cold starting point (computing the equilibrium for
    /// [`ColdStart::MidpointEquilibrium`]) and drops any warm state: the next solve starts
    /// cold. Errors when that equilibrium cannot be found.
    pub fn set_cold_start(&mut self, how: ColdStart) -> Result<()> {
        let model = self.model;
        let mid: Vec<f64> = model
            .actuators
            .iter()
            .map(|t| 0.5 * (t.lower() + t.upper()))
            .collect();
        let (u, q) = match how {
            ColdStart::LowerBound => (
                model.actuators.iter().map(|t| t.lower()).collect(),
                vec![0.0; model.n_free],
            ),
            ColdStart::Midpoint => (mid, vec![0.0; model.n_free]),
            ColdStart::MidpointEquilibrium => {
                let mut statics = StaticSolver::new(model, NewtonSettings::default())?;
                let eq = statics.solve(model, &mid, Start::Rest).map_err(|e| {
                    Error::Optimizer(format!(
                        "ray cold start: no equilibrium at the middle tensions {mid:?} N ({e}); \
                         use ColdStart::Midpoint (rest) instead"
                    ))
                })?;
                (mid, eq.q)
            }
        };
        let mut x = vec![0.0; self.n_u + model.n_free];
        self.scale_into(&u, &q, &mut x);
        self.cold_x = x;
        self.start = None;
        Ok(())
    }

    /// Drops any warm state: the next solve starts from the cold point.
    pub fn clear_start(&mut self) {
        self.start = None;
    }

    /// The next solve starts from the scaled point `x` (n_u + n_free,) with multipliers
    /// `z_l`, `z_u` (n_u + n_free,) and `lambda` (n_free,), e.g. a previous solution
    /// ([`RayState`]). The multipliers are used only when Ipopt's `warm_start` option is on;
    /// the point always is.
    pub fn set_start(&mut self, x: &[f64], z_l: &[f64], z_u: &[f64], lambda: &[f64]) -> Result<()> {
        let (n, m) = (self.n_u + self.model.n_free, self.model.n_free);
        let lens = [x.len(), z_l.len(), z_u.len(), lambda.len()];
        if lens != [n, n, n, m] {
            return Err(Error::InvalidArgument(format!(
                "ray warm start: lengths (x, z_l, z_u, lambda) = {lens:?}, expected \
                 ({n}, {n}, {n}, {m}); was the state made for another model?"
            )));
        }
        if [x, z_l, z_u, lambda]
            .iter()
            .any(|v| v.iter().any(|a| !a.is_finite()))
        {
            return Err(Error::InvalidArgument(
                "ray warm start: the state holds non-finite values".into(),
            ));
        }
        self.start = Some(RayState {
            x: x.to_vec(),
            z_l: z_l.to_vec(),
            z_u: z_u.to_vec(),
            lambda: lambda.to_vec(),
        });
        Ok(())
    }

    /// True when the next solve starts from [`set_start`](Self::set_start)'s point.
    pub fn is_warm(&self) -> bool {
        self.start.is_some()
    }

    /// Scaled point `(û, q̂)` of tensions `u` (N) and displacements `q` (m) into `x`.
    pub fn scale_into(&self, u: &[f64], q: &[f64], x: &mut [f64]) {
        let s = &self.scaling;
        for k in 0..self.n_u {
            x[k] = u[k] / s.tension[k];
        }
        for (xi, qi) in x[self.n_u..].iter_mut().zip(q) {
            *xi = qi / s.length;
        }
    }

    /// Tensions (N) of a scaled point, (n_u,).
    pub fn tensions(&self, x: &[f64]) -> Vec<f64> {
        (0..self.n_u)
            .map(|k| x[k] * self.scaling.tension[k])
            .collect()
    }

    /// Displacements (m) of a scaled point, (n_free,).
    pub fn displacements(&self, x: &[f64]) -> Vec<f64> {
        x[self.n_u..]
            .iter()
            .map(|v| v * self.scaling.length)
            .collect()
    }

    fn unpack(&mut self, x: &[f64]) {
        let s = &self.scaling;
        for ((uk, xk), tk) in self.u.iter_mut().zip(&x[..self.n_u]).zip(&s.tension) {
            *uk = xk * tk;
        }
        for (qi, xi) in self.q.iter_mut().zip(&x[self.n_u..]) {
            *qi = xi * s.length;
        }
    }

    /// Residual (and tangent when `tangent`) at `x`, reusing the last evaluation at the
    /// same point. False at an invalid point.
    fn evaluate(&mut self, x: &[f64], tangent: bool) -> bool {
        let have = match self.cache {
            Cache::Empty => false,
            Cache::Residual => !tangent,
            Cache::Tangent => true,
        };
        if have && self.cache_x == x {
            return true;
        }
        self.unpack(x);
        self.cache = Cache::Empty;
        let k = if tangent {
            Some(&mut self.k_vals[..])
        } else {
            None
        };
        let res = self.model.assemble_into(
            &self.q,
            &self.u,
            1.0,
            &mut self.r,
            k,
            &mut self.scratch.model,
        );
        if res.is_err() {
            return false;
        }
        self.cache_x.copy_from_slice(x);
        self.cache = if tangent {
            Cache::Tangent
        } else {
            Cache::Residual
        };
        true
    }

    /// Effector position (m) at the scaled point `x`.
    fn effector(&self, x: &[f64]) -> Vector3<f64> {
        let mut p = self.p0;
        for &(c, d, w) in &self.select {
            p[c] += w * x[self.n_u + d] * self.scaling.length;
        }
        p
    }
}

impl Nlp for RayNlp<'_> {
    fn n_vars(&self) -> usize {
        self.n_u + self.model.n_free
    }

    fn n_cons(&self) -> usize {
        self.model.n_free
    }

    fn bounds(&self, x_l: &mut [f64], x_u: &mut [f64], g_l: &mut [f64], g_u: &mut [f64]) {
        for (k, t) in self.model.actuators.iter().enumerate() {
            x_l[k] = t.lower() / self.scaling.tension[k];
            x_u[k] = t.upper() / self.scaling.tension[k];
        }
        x_l[self.n_u..].fill(f64::NEG_INFINITY);
        x_u[self.n_u..].fill(f64::INFINITY);
        g_l.fill(0.0);
        g_u.fill(0.0);
    }

    fn initial_point(&self, x: &mut [f64]) {
        if let Some(s) = &self.start {
            x.copy_from_slice(&s.x);
            return;
        }
        x.copy_from_slice(&self.cold_x);
    }

    fn initial_multipliers(&self, z_l: &mut [f64], z_u: &mut [f64], lambda: &mut [f64]) -> bool {
        let Some(s) = &self.start else {
            return false;
        };
        z_l.copy_from_slice(&s.z_l);
        z_u.copy_from_slice(&s.z_u);
        lambda.copy_from_slice(&s.lambda);
        true
    }

    fn objective(&mut self, x: &[f64]) -> Option<f64> {
        let d = (self.effector(x) - self.target) / self.scaling.length;
        Some(self.obj_weight * d.norm_squared())
    }

    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> bool {
        // ∇_q̂ f̂ = 2 ℓ Cᵀ(p − v) / ℓ² .
        let d = (self.effector(x) - self.target) / self.scaling.length;
        g.fill(0.0);
        for &(c, dof, w) in &self.select {
            g[self.n_u + dof] += 2.0 * self.obj_weight * w * d[c];
        }
        true
    }

    fn constraints(&mut self, x: &[f64], c: &mut [f64]) -> bool {
        if !self.evaluate(x, false) {
            return false;
        }
        let inv = 1.0 / self.scaling.force;
        for (ci, ri) in c.iter_mut().zip(&self.r) {
            *ci = ri * inv;
        }
        true
    }

    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        self.jac_pattern.clone()
    }

    fn jacobian_values(&mut self, x: &[f64], vals: &mut [f64]) -> bool {
        if !self.evaluate(x, true) {
            return false;
        }
        let s = &self.scaling;
        // ∂ĉ/∂q̂ = K ℓ / f̄ (both triangles).
        let kq = s.length / s.force;
        for (&(lo, up), &k) in self.jac_k.iter().zip(&self.k_vals) {
            vals[lo as usize] = k * kq;
            if up != NONE {
                vals[up as usize] = k * kq;
            }
        }
        // ∂ĉ/∂û_k = ∇L_k ū_k / f̄.
        for k in 0..self.n_u {
            let ku = s.tension[k] / s.force;
            self.model
                .actuator_gradient_into(k, &self.q, &mut self.tmp, &mut self.scratch.model);
            let start = self.jac_u_start[k];
            for (e, &row) in self.tendon_rows[k].iter().enumerate() {
                vals[start + e] = self.tmp[row] * ku;
            }
        }
        true
    }

    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        self.hess_pattern.clone()
    }

    fn hessian_values(&mut self, x: &[f64], sigma: f64, lambda: &[f64], vals: &mut [f64]) -> bool {
        self.unpack(x);
        let (l, f) = (self.scaling.length, self.scaling.force);
        // λ̂ᵀ ĉ = (λ̂ / f̄)ᵀ r: the unscaled residual weighted by λ̂ / f̄.
        for (a, b) in self.lam.iter_mut().zip(lambda) {
            *a = b / f;
        }
        let model = self.model;
        if model
            .residual_hessian_into(
                &self.q,
                &self.u,
                &self.lam,
                &mut self.h_vals,
                &mut self.scratch,
            )
            .is_err()
        {
            return false;
        }
        vals.fill(0.0);
        // ∂²/∂q̂² = ℓ² ∂²/∂q².
        for (&e, &h) in self.hess_k.iter().zip(&self.h_vals) {
            vals[e as usize] += h * l * l;
        }
        for &(e, w) in &self.hess_cc {
            vals[e] += sigma * self.obj_weight * w;
        }
        // ∂²/∂û_k∂q̂ = ū_k ℓ ∇²L_k λ.
        for k in 0..self.n_u {
            let ku = self.scaling.tension[k] * l;
            model.actuator_hessian_vector_into(
                k,
                &self.q,
                &self.lam,
                &mut self.tmp,
                &mut self.scratch,
            );
            let start = self.hess_u_start[k];
            for (e, &row) in self.tendon_rows[k].iter().enumerate() {
                vals[start + e] = self.tmp[row] * ku;
            }
        }
        true
    }
}

// ---------------------------------------------------------------------------------------------
// Solvers

/// Settings of [`FullSpaceRaySolver`], fixed at construction.
#[derive(Debug, Clone, PartialEq)]
pub struct FullSpaceSettings {
    /// Ipopt options; `warm_start` is managed by the solver (on for warm solves only).
    /// Default: [`IpoptOptions::default`] plus two choices measured on the cold rays of
    /// [`ColdStart`]:
    /// - `theta_max_fact = 10` (Ipopt's default 1e4): the filter then rejects trial points whose
    ///   equilibrium violation (ℓ1, scaled) exceeds 10 max(1, that of the start). Without it
    ///   Ipopt sometimes accepts a long step far off the equilibrium manifold (the effector
    ///   near the target, rows violated by ~10 f̄) and does not recover: 3 of the 36 rays on
    ///   the 2508-dof trunk stopped at the 200-iteration cap (1539 iterations over all 36);
    ///   capped, all 36 converge in 987, the worst in 51;
    /// - the adaptive barrier update ([`MuStrategy::Adaptive`]): with the cap, the monotone
    ///   default needs about as many iterations on trunk-small (496 vs 488) but 1022 in 284 s
    ///   vs 987 in 216 s on the fine trunk;
    /// - `mumps_pivot_order = 4` (PORD; Ipopt's default 7 lets MUMPS choose, and it chose AMF
    ///   here: the same iterates as an explicit 2): one KKT factorization per iteration costs
    ///   64 instead of 198 ms at 2508 free DOFs (40 warm-chained rays: 18.7 s instead of 61.2 s,
    ///   median warm ray 0.30 s instead of 0.69 s) and 463 instead of 2527 ms at 9990 (6 rays),
    ///   same iterations and no failures, and boundary points within 1.2e-9 m of the reduced
    ///   solver's (the AMF run was 1.5e-7 m off on one ray). AMD (0) was close; SCOTCH (3), QAMD
    ///   (6) slower; METIS (5) is not compiled into Debian's MUMPS (`cargo bench --bench scaling
    ///   -- --tune`, see `vendor-notes.md`).
    pub ipopt: IpoptOptions,
    /// Units of the scaled problem. Default `None`: [`RayScaling::for_model`].
    pub scaling: Option<RayScaling>,
    /// Cold starting point. Default [`ColdStart::Midpoint`] (fewest iterations; see
    /// [`ColdStart`]).
    pub cold_start: ColdStart,
    /// Retry cold when a warm solve does not end acceptably. Default true.
    pub retry_cold: bool,
    /// Iteration limit of a warm solve before it is abandoned for a cold retry. A warm start
    /// from a neighbour normally converges in 5–20 iterations; one whose solution jumps to the
    /// other side of the workspace (a tension moving from one bound to the other) can crawl for
    /// thousands, where a cold start takes ~25. Default 60.
    pub warm_max_iter: i32,
    /// Who factorizes Ipopt's KKT systems. Default [`KktSolver::Structured`]: an exact
    /// elimination on the stiffness matrix (one faer Cholesky of K per factorization instead of
    /// MUMPS's LDLᵀ of the whole 2 n + n_u system; see [`crate::nlp::ipopt::kkt`]), with MUMPS
    /// for what it declines.
    pub kkt: KktSolver,
}

impl Default for FullSpaceSettings {
    fn default() -> Self {
        FullSpaceSettings {
            ipopt: IpoptOptions {
                mu_strategy: MuStrategy::Adaptive,
                raw: vec![
                    ("theta_max_fact".into(), RawOption::Num(10.0)),
                    ("mumps_pivot_order".into(), RawOption::Int(4)),
                ],
                ..IpoptOptions::default()
            },
            scaling: None,
            cold_start: ColdStart::default(),
            retry_cold: true,
            warm_max_iter: 60,
            kkt: KktSolver::default(),
        }
    }
}

impl FullSpaceSettings {
    /// Checks the Ipopt options (the scaling is checked against the model at construction).
    pub fn validate(&self) -> Result<()> {
        self.ipopt.validate()
    }
}

/// The full-space ray problem ([`RayNlp`]) solved by Ipopt with exact second derivatives,
/// one Ipopt handle re-used across rays (Ipopt's re-optimization).
pub struct FullSpaceRaySolver<'m> {
    nlp: RayNlp<'m>,
    ipopt: IpoptSolver,
    settings: FullSpaceSettings,
    r: Vec<f64>,
    scratch: crate::fem::model::ModelScratch,
    /// The tangent at a solution and its factorization: the stability test of [`Self::result`].
    tangent: Vec<f64>,
    chol: crate::statics::linear::SparseCholesky,
}

impl<'m> FullSpaceRaySolver<'m> {
    /// Sets up the NLP and the Ipopt handle for `model`.
    pub fn new(model: &'m Model, settings: FullSpaceSettings) -> Result<Self> {
        settings.validate()?;
        let scaling = match &settings.scaling {
            Some(s) => s.clone(),
            None => RayScaling::for_model(model),
        };
        let mut nlp = RayNlp::new(model, scaling)?;
        nlp.set_cold_start(settings.cold_start)?;
        let options = IpoptOptions {
            warm_start: false,
            ..settings.ipopt.clone()
        };
        Ok(FullSpaceRaySolver {
            nlp,
            ipopt: IpoptSolver::new(&options)?,
            settings,
            r: vec![0.0; model.n_free],
            scratch: Default::default(),
            tangent: vec![0.0; model.pattern.nnz()],
            chol: model.cholesky()?,
        })
    }

    /// The NLP (e.g. for its scaling or to run derivative checks).
    pub fn nlp(&mut self) -> &mut RayNlp<'m> {
        &mut self.nlp
    }

    /// The settings.
    pub fn settings(&self) -> &FullSpaceSettings {
        &self.settings
    }

    fn run(&mut self, warm: Option<&RayState>) -> Result<Solution> {
        match warm {
            Some(s) => self.nlp.set_start(&s.x, &s.z_l, &s.z_u, &s.lambda)?,
            None => self.nlp.clear_start(),
        }
        let want = warm.is_some();
        let max_iter = if want {
            self.settings
                .warm_max_iter
                .min(self.settings.ipopt.max_iter)
        } else {
            self.settings.ipopt.max_iter
        };
        if self.ipopt.options().warm_start != want || self.ipopt.options().max_iter != max_iter {
            let options = IpoptOptions {
                warm_start: want,
                max_iter,
                ..self.ipopt.options().clone()
            };
            self.ipopt.set_options(&options)?;
        }
        let _announced = (self.settings.kkt == KktSolver::Structured)
            .then(|| kkt::expect(self.nlp.model().n_actuators(), self.nlp.model().n_free));
        self.ipopt.solve(&mut self.nlp)
    }

    /// The ray's result from Ipopt's solution: its equilibrium residual recomputed, and its
    /// stability tested. The equality constraints hold at every equilibrium, stable or not, and
    /// past a limit point (a thin wall's pressure maximum) Ipopt can end on the unstable branch
    /// beyond it, an equilibrium no input can hold (found on a neo-Hookean shell:
    /// `tests/workspace/limit_point.rs`). An acceptable solution whose tangent stiffness K is
    /// not positive definite (one factorization) is therefore reported as
    /// [`Outcome::NoEquilibrium`].
    fn result(&mut self, v: Vector3<f64>, sol: &Solution) -> RayResult<RayState> {
        let state = RayState::from_solution(sol);
        let u = self.nlp.tensions(&sol.x);
        let q = self.nlp.displacements(&sol.x);
        let model = self.nlp.model();
        let mut status = Outcome::from(sol.status);
        let want_tangent = status.is_acceptable();
        let residual = if state.is_none() {
            f64::NAN
        } else {
            let tangent = want_tangent.then_some(&mut self.tangent[..]);
            match model.assemble_into(&q, &u, 1.0, &mut self.r, tangent, &mut self.scratch) {
                Ok(scale) => {
                    if want_tangent && !self.chol.factorize(&self.tangent) {
                        log::debug!(
                            "ray towards {v:?}: Ipopt's solution is an unstable equilibrium (its \
                             tangent is not positive definite): no equilibrium"
                        );
                        status = Outcome::NoEquilibrium;
                    }
                    let rn = norm(&self.r);
                    if rn == 0.0 {
                        0.0
                    } else {
                        rn / scale.max(f64::MIN_POSITIVE)
                    }
                }
                Err(_) => f64::INFINITY,
            }
        };
        let p_e = self.nlp.effector(&sol.x);
        RayResult {
            target: v,
            p_e,
            u,
            q,
            distance: (p_e - v).norm(),
            status,
            iterations: sol.iterations,
            total_iterations: sol.iterations,
            residual,
            wall_time: sol.wall_time,
            start: RayStart::Cold,
            state,
        }
    }
}

impl RaySolver for FullSpaceRaySolver<'_> {
    type State = RayState;

    fn state_at(&mut self, u: &[f64]) -> Result<Option<RayState>> {
        let model = self.nlp.model();
        let mut statics = StaticSolver::new(model, crate::statics::NewtonSettings::default())?;
        let eq = match statics.solve(model, u, crate::statics::Start::Rest) {
            Ok(eq) if eq.converged => eq,
            _ => return Ok(None),
        };
        Ok(self.state_from_equilibrium(&EquilibriumPoint {
            u: u.to_vec(),
            q: eq.q,
        }))
    }

    /// The scaled point of `(u, q)` with zero multipliers (Ipopt's warm start then rebuilds
    /// them from its barrier parameter).
    fn state_from_equilibrium(&mut self, point: &EquilibriumPoint) -> Option<RayState> {
        let (u, q) = (&point.u, &point.q);
        let n_free = self.nlp.model().n_free;
        if q.len() != n_free {
            return None;
        }
        let n = u.len() + n_free;
        let mut x = vec![0.0; n];
        self.nlp.scale_into(u, q, &mut x);
        Some(RayState {
            x,
            z_l: vec![0.0; n],
            z_u: vec![0.0; n],
            lambda: vec![0.0; n_free],
        })
    }

    fn solve_ray(
        &mut self,
        v: Vector3<f64>,
        warm: Option<&RayState>,
    ) -> Result<RayResult<RayState>> {
        let t0 = Instant::now();
        let res = self.solve_with_retry(v, warm)?;
        // A solve cut short by a stop request is not an answer (see `crate::stop`).
        crate::stop::check()?;
        log::debug!(
            "ray towards {v:?}: {} after {} iterations ({:?}), distance {:.6e} m, residual {:.2e}, \
             {:.3} s",
            res.status.as_str(),
            res.iterations,
            res.start,
            res.distance,
            res.residual,
            t0.elapsed().as_secs_f64()
        );
        Ok(res)
    }
}

impl FullSpaceRaySolver<'_> {
    fn solve_with_retry(
        &mut self,
        v: Vector3<f64>,
        warm: Option<&RayState>,
    ) -> Result<RayResult<RayState>> {
        let t0 = Instant::now();
        self.nlp.set_target(v);
        let mut failed_warm = None;
        if let Some(state) = warm {
            let sol = self.run(Some(state))?;
            let mut res = self.result(v, &sol);
            if res.status.is_acceptable() || !self.settings.retry_cold {
                res.start = RayStart::Warm;
                res.wall_time = t0.elapsed();
                return Ok(res);
            }
            log::warn!(
                "ray towards {v:?}: warm start ended with {} after {} iterations; retrying cold",
                res.status.as_str(),
                sol.iterations
            );
            failed_warm = Some((res.status, sol.iterations));
        }
        let sol = self.run(None)?;
        let mut res = self.result(v, &sol);
        if let Some((warm_outcome, warm_iterations)) = failed_warm {
            res.start = RayStart::ColdAfterWarmFailure {
                warm_outcome,
                warm_iterations,
            };
            res.total_iterations += warm_iterations;
        }
        res.wall_time = t0.elapsed();
        Ok(res)
    }
}
