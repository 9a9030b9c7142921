//! # softreach — reachable workspace of soft robots driven by cables and pressurized cavities
//!
//! A soft robot is modelled by static finite elements on tetrahedra: quadratic (10-node) ones by
//! default, linear (4-node) ones with `[mesh] order = 1` ([`fem::element`]). Its unknowns are the
//! displacements `q ∈ R^{n_free}` (m) of the free nodes; its actuators act with inputs
//! `u ∈ R^{n_u}` in a box: a tendon's tension (N), a cavity's gauge pressure (Pa), the tendons
//! first and then the cavities, each in file order. Equilibrium is the stationarity of the total
//! potential energy
//!
//! `Π(q; u) = Σ_e ∫_e W(F(q)) dV + Σ_k u_k g_k(q) − f_extᵀ q` (each element's integral by
//! its quadrature rule),
//!
//! i.e. `r(q; u) = f_int(q) + Σ_k u_k ∇g_k(q) − f_ext = 0` (the paper's `K_N(q) = Hᵀ(q) u + F`),
//! where `W` is the strain-energy density ([`fem::material`]), `g_k` the actuator's measure
//! ([`actuation`]): a tendon's length `L_k` through guide points embedded in the mesh, or minus
//! the enclosed volume `V_k` of a cavity's deformed surface (a follower pressure load that comes
//! from a potential, so its stiffness `−u_k ∇²V_k` is symmetric and exact in the tangent), and
//! `f_ext` gravity plus dead point loads. The effector position is `p_E(q) = p_E⁰ + C q`.
//!
//! The workspace boundary is found, ray by ray, by solving
//! `min_{u, q} ‖p_E(q) − v‖²  s.t.  r(q; u) = 0, u ∈ U` with Ipopt ([`nlp`]).
//! Each ray promises `p = argmin ‖p_E − v‖` over the whole workspace; warm starts alone can stop
//! at a local optimum where the workspace folds, so the sweep is seeded with equilibria of a
//! coarse grid of inputs and checked against its own points ([`workspace::seeds`],
//! [`workspace::driver`]), and every run carries a per-ray certificate
//! ([`workspace::certificate`]): no point found and no seed is closer to a target than its
//! solution.
//!
//! Data flows one way: [`scenario`] → [`mesh`] → [`fem`] + [`actuation`] → [`statics`] /
//! [`nlp`] → [`io`].
//!
//! ```no_run
//! use softreach::scenario::Scenario;
//! use softreach::statics::{StaticSolver, Start};
//! use std::path::Path;
//!
//! let scenario = Scenario::load(Path::new("scenarios/trunk-3-tendons.toml"))?;
//! let (model, _report) = scenario.build_model()?;
//! let mut solver = StaticSolver::new(&model, scenario.newton_settings())?;
//! let eq = solver.solve(&model, &[100.0, 0.0, 0.0], Start::Rest)?;
//! println!("tip at {:?} m", model.effector_position(&eq.q));
//! # Ok::<(), softreach::Error>(())
//! ```

// `!(x > 0.0)` is how this crate rejects NaN together with non-positive values.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Unsafe code lives in three places only: the Ipopt bridge and its structured KKT solver
// (`nlp::ipopt`, FFI), METIS's nested dissection (`statics::ordering`, FFI), and the stop
// flags' thread-local registry (`stop::requested`).
#![deny(unsafe_code)]

pub mod actuation;
pub mod convergence;
pub mod error;
pub mod fem;
pub mod forward;
pub mod io;
pub mod mesh;
pub mod nlp;
pub mod report;
pub mod scenario;
pub mod statics;
pub mod stop;
pub mod workspace;

pub use error::{Error, Result};

/// The revision of the numbers softreach computes from unchanged inputs. Raised by every
/// change that moves the equilibria, boundaries or clouds a run writes (a material law, an
/// element, a default tolerance), including changes between releases, so that `--resume`
/// never joins the rows of two revisions into one result: it is part of every resume
/// fingerprint ([`version_key`]).
///
/// - 1: up to and including 0.9.0.
/// - 2: fibres take up load smoothly (`[material.fibres] transition`, default 0.1 %).
/// - 3: the generated three-chamber trunk's layers and rings cluster towards its chambers'
///   floor, roof and walls (`[mesh] grading = "chambers"`, the default).
pub const MODEL_REVISION: u32 = 3;

/// The version a run's resume fingerprint records: the package version and
/// [`MODEL_REVISION`], e.g. `0.9.0, model revision 2`.
pub fn version_key() -> String {
    format!(
        "{}, model revision {MODEL_REVISION}",
        env!("CARGO_PKG_VERSION")
    )
}

/// Worker threads to use when the caller does not say: one per core (1 if unknown).
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}
