//! A structured solver for the KKT systems Ipopt builds for the full-space ray problem.
//!
//! # Why
//! Each Ipopt iteration on the ray problem solves the primal-dual system
//!
//! ```text
//!   ⎡ H_uu  H_uqᵀ  Gᵀ ⎤ ⎡du⎤   ⎡r_u⎤      H = ∇²Lagrangian + Σ + δ_w I   (x = (u, q))
//!   ⎢ H_qu  H_qq   K  ⎥ ⎢dq⎥ = ⎢r_q⎥      J = [G  K]: the equilibrium rows' Jacobian,
//!   ⎣ G     K      0  ⎦ ⎣dλ⎦   ⎣r_λ⎦      K = ∂r/∂q the symmetric tangent stiffness
//! ```
//!
//! of 2 n + n_u rows. Debian's Ipopt 3.11 can only hand it to MUMPS (its C interface has no
//! other linear solver), whose general indefinite LDLᵀ of it costs ≈ 47 ms at 2508 free DOFs:
//! ≈ 17 Cholesky factorizations of K, and 85 % of a warm ray (vendor-notes.md). But K is
//! nonsingular (positive definite at every stable equilibrium and near it), so the system
//! reduces exactly to K and an n_u × n_u Schur complement (null-space elimination, Z = [I; −K⁻¹G]
//! spans the null space of J):
//!
//! ```text
//!   Z_q = −K⁻¹ G                                   (n_u solves, once per factorization)
//!   R   = H_uu + H_quᵀ Z_q + Z_qᵀ (H_qq Z_q + H_qu)   (= Zᵀ H Z, the reduced Hessian)
//!   dq₀ = K⁻¹ r_λ
//!   R du = r_u + Z_qᵀ r_q − H_quᵀ dq₀ − Z_qᵀ H_qq dq₀
//!   dq  = dq₀ + Z_q du,    dλ = K⁻¹ (r_q − H_qu du − H_qq dq)
//! ```
//!
//! One sparse Cholesky of K (faer, the same as the static solver's) per factorization and two
//! triangular solve pairs per right-hand side. The inertia Ipopt asks for follows from
//! Sylvester's law: with J of full row rank the KKT matrix has n + (negative eigenvalues of R)
//! negative eigenvalues, so Ipopt's inertia correction works unchanged. Ipopt's own iterative
//! refinement still checks every solve against the full residual. Ipopt's algorithm and iterates
//! are untouched; only its linear algebra is done differently.
//!
//! # How Ipopt reaches it
//! Ipopt calls MUMPS through the dynamic symbol `dmumps_c`. `csrc/mumps_hook.c` defines that
//! symbol in this package's binaries (exported by build.rs) and offers every call to
//! [`softreach_kkt_hook`] first. A MUMPS instance is taken over only when
//! - a ray solve has announced its sizes (`expect`, called by
//!   [`FullSpaceRaySolver`](crate::nlp::ray::FullSpaceRaySolver) around each solve with
//!   [`KktSolver::Structured`]), and
//! - the matrix has 2 n + n_u rows and exactly the block pattern above (variables in the order
//!   (u, q), no slack rows, the λλ block diagonal).
//!
//! Everything else goes to MUMPS unchanged.
//!
//! Ipopt's gradient-based scaling may divide some equality rows (when a row's largest entry
//! exceeds `nlp_scaling_max_gradient`, e.g. on SOFA's Trunk mesh): the q block of J is then
//! D K, and D is recovered from the ratios of mirrored entries (D K D⁻¹-symmetry along the
//! graph of K), after which the same elimination applies with dλ = D⁻¹ dλ'. An indefinite K (an
//! iterate past a limit point) is factorized by unpivoted LDLᵀ, kept only when it solves a
//! system with a known solution to 1e-9. A factorization is handed back to MUMPS (which then
//! runs its analysis once for that instance) when Ipopt regularizes the equality block
//! (δ_c ≠ 0), when the q block is not a row-scaled symmetric matrix, when the LDLᵀ check fails,
//! or once Ipopt raises MUMPS's pivot tolerance (its iterative refinement was not satisfied);
//! [`counters`] counts both kinds.
//!
//! Programs outside this package that link softreach must export `dmumps_c` themselves
//! (`-C link-arg=-Wl,--export-dynamic-symbol=dmumps_c`) to get the structured solver; without it
//! [`active`] is false and MUMPS factorizes, with the same results (slower).
//!
//! # Where the code is
//! - `hook.rs`: everything unsafe and process-wide: the C entry point [`softreach_kkt_hook`],
//!   the MUMPS instances it has taken over, the announced sizes and the counters;
//! - `algebra.rs`: the elimination itself, in safe code on slices (no `unsafe` there).

mod algebra;
mod hook;

use std::sync::atomic::Ordering;

use serde::{Deserialize, Serialize};

pub(crate) use hook::expect;
pub use hook::softreach_kkt_hook;

/// Which linear solver factorizes the full-space ray problem's KKT systems.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum KktSolver {
    /// The structured elimination on K (this module); MUMPS for what it declines.
    #[default]
    Structured,
    /// Ipopt's MUMPS for every factorization.
    Mumps,
}

impl KktSolver {
    /// The name used on the command line and in summaries.
    pub fn as_str(self) -> &'static str {
        match self {
            KktSolver::Structured => "structured",
            KktSolver::Mumps => "mumps",
        }
    }
}

impl std::str::FromStr for KktSolver {
    type Err = crate::Error;
    fn from_str(s: &str) -> crate::Result<Self> {
        match s {
            "structured" => Ok(KktSolver::Structured),
            "mumps" => Ok(KktSolver::Mumps),
            _ => Err(crate::Error::InvalidArgument(format!(
                "unknown KKT solver {s:?}: use structured or mumps"
            ))),
        }
    }
}

/// Process-wide counts of the KKT factorizations seen by the hook (all solves so far).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct KktCounters {
    /// Factorizations done by the structured solver.
    pub structured: u64,
    /// Factorizations of taken-over instances handed back to MUMPS.
    pub fallback: u64,
    /// Right-hand sides solved by the structured solver.
    pub solves: u64,
    /// Announced problems whose matrix did not have the expected pattern (left to MUMPS).
    pub declined: u64,
    /// Structured factorizations where K was indefinite (LDLᵀ instead of Cholesky).
    pub indefinite: u64,
}

impl KktCounters {
    /// `self − earlier`, field by field.
    pub fn since(&self, earlier: &KktCounters) -> KktCounters {
        KktCounters {
            structured: self.structured - earlier.structured,
            fallback: self.fallback - earlier.fallback,
            solves: self.solves - earlier.solves,
            declined: self.declined - earlier.declined,
            indefinite: self.indefinite - earlier.indefinite,
        }
    }
}

/// For tests of the hand-back path: while on, every factorization of a taken-over instance goes
/// to MUMPS (which runs its analysis on the instance first), as if the structured solver had
/// declined it.
#[doc(hidden)]
pub fn hand_back_all(on: bool) {
    hook::HAND_BACK_ALL.store(on, Ordering::Relaxed);
}

/// The counters so far.
pub fn counters() -> KktCounters {
    KktCounters {
        structured: hook::STRUCTURED.load(Ordering::Relaxed),
        fallback: hook::FALLBACK.load(Ordering::Relaxed),
        solves: hook::SOLVES.load(Ordering::Relaxed),
        declined: hook::DECLINED.load(Ordering::Relaxed),
        indefinite: hook::INDEFINITE.load(Ordering::Relaxed),
    }
}

/// Whether Ipopt's MUMPS calls reach the hook in this process (the running binary exports
/// `dmumps_c`; see the module docs).
pub fn active() -> bool {
    hook::reachable()
}
