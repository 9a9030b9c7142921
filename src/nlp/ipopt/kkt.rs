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

use std::collections::HashMap;
use std::os::raw::c_int;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use nalgebra::{DMatrix, SymmetricEigen};
use serde::{Deserialize, Serialize};

use crate::fem::assembly::Pattern;
use crate::statics::linear::SparseCholesky;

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
            _ => Err(crate::Error::Usage(format!(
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

static STRUCTURED: AtomicU64 = AtomicU64::new(0);
static FALLBACK: AtomicU64 = AtomicU64::new(0);
static SOLVES: AtomicU64 = AtomicU64::new(0);
static DECLINED: AtomicU64 = AtomicU64::new(0);
static INDEFINITE: AtomicU64 = AtomicU64::new(0);
static WARNED_INACTIVE: AtomicBool = AtomicBool::new(false);
static HAND_BACK_ALL: AtomicBool = AtomicBool::new(false);

/// For tests of the hand-back path: while on, every factorization of a taken-over instance goes
/// to MUMPS (which runs its analysis on the instance first), as if the structured solver had
/// declined it.
#[doc(hidden)]
pub fn hand_back_all(on: bool) {
    HAND_BACK_ALL.store(on, Ordering::Relaxed);
}

/// The counters so far.
pub fn counters() -> KktCounters {
    KktCounters {
        structured: STRUCTURED.load(Ordering::Relaxed),
        fallback: FALLBACK.load(Ordering::Relaxed),
        solves: SOLVES.load(Ordering::Relaxed),
        declined: DECLINED.load(Ordering::Relaxed),
        indefinite: INDEFINITE.load(Ordering::Relaxed),
    }
}

unsafe extern "C" {
    fn softreach_kkt_hook_active() -> c_int;
}

/// Whether Ipopt's MUMPS calls reach the hook in this process (the running binary exports
/// `dmumps_c`; see the module docs).
pub fn active() -> bool {
    // Fixed for the life of the process: looked up once, not on every ray solve.
    static ACTIVE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    // SAFETY: a C function without arguments that only calls dlsym.
    *ACTIVE.get_or_init(|| unsafe { softreach_kkt_hook_active() != 0 })
}

/// Sizes of the ray problem about to be solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Expected {
    n_u: usize,
    n: usize,
}

static EXPECTED: Mutex<Option<Expected>> = Mutex::new(None);

/// While alive, MUMPS instances of a KKT matrix with `2 n + n_u` rows in the ray problem's
/// block pattern are factorized by the structured solver.
pub(crate) struct Announcement(());

impl Drop for Announcement {
    fn drop(&mut self) {
        *EXPECTED.lock().unwrap_or_else(|e| e.into_inner()) = None;
    }
}

/// Announces the next solve's sizes: `n_u` tensions first, then `n` displacements, and `n`
/// equality rows. Warns once per process when the hook is not reachable.
pub(crate) fn expect(n_u: usize, n: usize) -> Announcement {
    if !active() && !WARNED_INACTIVE.swap(true, Ordering::Relaxed) {
        log::warn!(
            "the structured KKT solver is not reachable in this program (it does not export \
             dmumps_c); MUMPS factorizes the ray problems"
        );
    }
    *EXPECTED.lock().unwrap_or_else(|e| e.into_inner()) = Some(Expected { n_u, n });
    Announcement(())
}

// ---------------------------------------------------------------------------------------------
// The hook

const FORWARD: c_int = 0;
const HANDLED: c_int = 1;
const ANALYSE_FORWARD: c_int = 2;

/// MUMPS's INFO(1) for a numerically singular matrix.
const SINGULAR: c_int = -10;

struct Instance {
    layout: Box<Layout>,
    /// MUMPS's own analysis has been run on this instance.
    mumps_analysed: bool,
    /// The last factorization is ours (solves are ours), not MUMPS's.
    ours: bool,
    /// MUMPS's pivot tolerance at the analysis.
    pivtol: f64,
    /// Ipopt raised the pivot tolerance (its iterative refinement was not satisfied): MUMPS
    /// factorizes from then on.
    mumps_only: bool,
}

#[derive(Default)]
struct Hook {
    instances: HashMap<usize, Instance>,
    /// The layout of the last finished instance, re-used when the next has the same pattern.
    cache: Option<Box<Layout>>,
}

impl Hook {
    /// Stops tracking `instance`; its layout becomes the candidate for re-use.
    fn retire(&mut self, instance: usize) {
        if let Some(inst) = self.instances.remove(&instance) {
            self.cache = Some(inst.layout);
        }
    }
}

static HOOK: Mutex<Option<Hook>> = Mutex::new(None);

/// Called by `csrc/mumps_hook.c` for every `dmumps_c` call: `instance` is the MUMPS structure's
/// address, the rest its fields. Returns 0 (let MUMPS do it), 1 (done here; `info1` and
/// `negative_pivots` are the results) or 2 (run MUMPS's analysis first, then let MUMPS do it).
///
/// # Safety
/// For jobs 1 and 2 `irn`, `jcn` (and for job 2 `a`) must point to `nz` valid entries of an
/// `n × n` matrix (1-based); for job 3 `rhs` to `n` values. That is MUMPS's own contract, which
/// Ipopt honours.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn softreach_kkt_hook(
    instance: usize,
    job: c_int,
    n: c_int,
    nz: i64,
    irn: *const c_int,
    jcn: *const c_int,
    a: *const f64,
    rhs: *mut f64,
    pivtol: f64,
    info1: *mut c_int,
    negative_pivots: *mut c_int,
) -> c_int {
    let call = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        // SAFETY: forwarded from the caller's contract.
        unsafe { dispatch(instance, job, n, nz, irn, jcn, a, rhs, pivtol) }
    }));
    match call {
        Ok((action, info, negative)) => {
            // SAFETY: the C caller passes pointers to two local ints.
            unsafe {
                *info1 = info;
                *negative_pivots = negative;
            }
            action
        }
        Err(_) => {
            log::error!("the structured KKT solver panicked; MUMPS takes over this instance");
            let mut hook = HOOK.lock().unwrap_or_else(|e| e.into_inner());
            let analysed = hook
                .as_mut()
                .and_then(|h| h.instances.remove(&instance))
                .map(|i| i.mumps_analysed);
            match (job, analysed) {
                (2, Some(false)) => ANALYSE_FORWARD,
                _ => FORWARD,
            }
        }
    }
}

#[allow(clippy::too_many_arguments)]
unsafe fn dispatch(
    instance: usize,
    job: c_int,
    n: c_int,
    nz: i64,
    irn: *const c_int,
    jcn: *const c_int,
    a: *const f64,
    rhs: *mut f64,
    pivtol: f64,
) -> (c_int, c_int, c_int) {
    let mut guard = HOOK.lock().unwrap_or_else(|e| e.into_inner());
    let hook = guard.get_or_insert_with(Hook::default);
    match job {
        // Init: a new structure may reuse a freed one's address.
        -1 => {
            hook.instances.remove(&instance);
            (FORWARD, 0, 0)
        }
        -2 => {
            hook.retire(instance);
            (FORWARD, 0, 0)
        }
        1 => {
            // A re-analysis of a live instance (Ipopt's re-optimization).
            hook.retire(instance);
            let expected = *EXPECTED.lock().unwrap_or_else(|e| e.into_inner());
            let Some(exp) = expected else {
                return (FORWARD, 0, 0);
            };
            if n < 0
                || nz < 0
                || n as usize != 2 * exp.n + exp.n_u
                || irn.is_null()
                || jcn.is_null()
            {
                return (FORWARD, 0, 0);
            }
            // SAFETY: MUMPS's contract for job 1 (see `softreach_kkt_hook`).
            let (rows, cols) = unsafe {
                (
                    std::slice::from_raw_parts(irn, nz as usize),
                    std::slice::from_raw_parts(jcn, nz as usize),
                )
            };
            let layout = match hook.cache.take() {
                Some(l) if l.matches(exp, rows, cols) => Ok(l),
                _ => Layout::new(exp.n_u, exp.n, rows, cols).map(Box::new),
            };
            match layout {
                Ok(layout) => {
                    hook.instances.insert(
                        instance,
                        Instance {
                            layout,
                            mumps_analysed: false,
                            ours: false,
                            pivtol,
                            mumps_only: false,
                        },
                    );
                    (HANDLED, 0, 0)
                }
                Err(why) => {
                    // Once at info level (every ray of a sweep would repeat it), then debug.
                    if DECLINED.fetch_add(1, Ordering::Relaxed) == 0 {
                        log::info!(
                            "structured KKT solver declined a ray problem: {why}; using MUMPS"
                        );
                    } else {
                        log::debug!("structured KKT solver declined a ray problem: {why}");
                    }
                    (FORWARD, 0, 0)
                }
            }
        }
        2 => {
            let Some(inst) = hook.instances.get_mut(&instance) else {
                return (FORWARD, 0, 0);
            };
            let nz = inst.layout.rows.len();
            if a.is_null() {
                return (FORWARD, 0, 0);
            }
            // SAFETY: MUMPS's contract for job 2, with the structure analysed in job 1.
            let values = unsafe { std::slice::from_raw_parts(a, nz) };
            if pivtol > inst.pivtol && !inst.mumps_only {
                log::debug!(
                    "Ipopt asked for a more accurate factorization (pivot tolerance {:.1e} -> \
                     {pivtol:.1e}); MUMPS factorizes this problem from now on",
                    inst.pivtol
                );
                inst.mumps_only = true;
            }
            let result = if inst.mumps_only {
                Err(Refusal::Decline("Ipopt raised the pivot tolerance"))
            } else if HAND_BACK_ALL.load(Ordering::Relaxed) {
                Err(Refusal::Decline("hand-back requested (hand_back_all)"))
            } else {
                inst.layout.factorize(values)
            };
            match result {
                Ok(negative) => {
                    inst.ours = true;
                    STRUCTURED.fetch_add(1, Ordering::Relaxed);
                    (HANDLED, 0, negative as c_int)
                }
                Err(Refusal::Singular) => {
                    inst.ours = false;
                    STRUCTURED.fetch_add(1, Ordering::Relaxed);
                    (HANDLED, SINGULAR, 0)
                }
                Err(Refusal::Decline(why)) => {
                    log::debug!("structured KKT factorization handed to MUMPS: {why}");
                    inst.ours = false;
                    FALLBACK.fetch_add(1, Ordering::Relaxed);
                    if inst.mumps_analysed {
                        (FORWARD, 0, 0)
                    } else {
                        inst.mumps_analysed = true;
                        (ANALYSE_FORWARD, 0, 0)
                    }
                }
            }
        }
        3 => {
            let Some(inst) = hook.instances.get_mut(&instance) else {
                return (FORWARD, 0, 0);
            };
            if !inst.ours || rhs.is_null() {
                return (FORWARD, 0, 0);
            }
            // SAFETY: MUMPS's contract for job 3: `rhs` holds n values.
            let b = unsafe { std::slice::from_raw_parts_mut(rhs, inst.layout.dim()) };
            inst.layout.solve(b);
            SOLVES.fetch_add(1, Ordering::Relaxed);
            (HANDLED, 0, 0)
        }
        // Jobs Ipopt does not use: MUMPS needs its analysis for them.
        _ => match hook.instances.get_mut(&instance) {
            Some(inst) if !inst.mumps_analysed => {
                inst.mumps_analysed = true;
                inst.ours = false;
                (ANALYSE_FORWARD, 0, 0)
            }
            _ => (FORWARD, 0, 0),
        },
    }
}

// ---------------------------------------------------------------------------------------------
// The elimination

/// Where one triplet of the KKT matrix goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Slot {
    /// K, lower triangle (slot in `k_lower`).
    KLower(u32),
    /// K, upper triangle: compared with the lower slot for symmetry.
    KUpper(u32),
    /// G (i + k n).
    G(u32),
    /// H_qu (i + k n).
    Hqu(u32),
    /// H_uu (a + b n_u), mirrored.
    Huu(u32, u32),
    /// H_qq, lower triangle (slot in `hqq`).
    Hqq(u32),
    /// The diagonal of the λλ block (−δ_c).
    Dc,
}

/// Why a factorization is not done here.
#[derive(Debug)]
enum Refusal {
    /// The reduced Hessian is singular: the KKT matrix is (MUMPS's INFO(1) = −10).
    Singular,
    /// Not ours to do; MUMPS does it.
    Decline(&'static str),
}

/// A symmetric sparse matrix, lower triangle in compressed columns.
struct LowerCsc {
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    values: Vec<f64>,
}

impl LowerCsc {
    /// From lower-triangle positions (i ≥ j), optionally with the whole diagonal.
    fn new(n: usize, mut entries: Vec<(usize, usize)>, with_diagonal: bool) -> LowerCsc {
        if with_diagonal {
            entries.extend((0..n).map(|j| (j, j)));
        }
        entries.sort_unstable_by_key(|&(i, j)| (j, i));
        entries.dedup();
        let mut col_ptr = vec![0; n + 1];
        for &(_, j) in &entries {
            col_ptr[j + 1] += 1;
        }
        for j in 0..n {
            col_ptr[j + 1] += col_ptr[j];
        }
        let row_idx = entries.iter().map(|&(i, _)| i).collect::<Vec<_>>();
        LowerCsc {
            values: vec![0.0; row_idx.len()],
            col_ptr,
            row_idx,
        }
    }

    fn slot(&self, i: usize, j: usize) -> Option<usize> {
        let col = &self.row_idx[self.col_ptr[j]..self.col_ptr[j + 1]];
        col.binary_search(&i).ok().map(|k| self.col_ptr[j] + k)
    }

    /// y += A x (A symmetric).
    fn mul_add(&self, x: &[f64], y: &mut [f64]) {
        for j in 0..self.col_ptr.len() - 1 {
            let xj = x[j];
            let mut acc = 0.0;
            for s in self.col_ptr[j]..self.col_ptr[j + 1] {
                let i = self.row_idx[s];
                let v = self.values[s];
                y[i] += v * xj;
                if i != j {
                    acc += v * x[i];
                }
            }
            y[j] += acc;
        }
    }
}

/// The pattern-dependent part of the structured solver for one KKT pattern, and its numeric
/// workspace.
struct Layout {
    n_u: usize,
    n: usize,
    /// The pattern (1-based, as given), to recognise it again.
    rows: Vec<c_int>,
    cols: Vec<c_int>,
    slots: Vec<Slot>,
    k: LowerCsc,
    /// The upper triangle of K's q block, in `k`'s slots (for the symmetry check).
    k_upper: Vec<f64>,
    chol: SparseCholesky,
    hqq: LowerCsc,
    g: Vec<f64>,
    hqu: Vec<f64>,
    huu: Vec<f64>,
    /// Z_q = −K⁻¹ G, (n, n_u) column-major.
    z: Vec<f64>,
    /// H_qq Z_q + H_qu, (n, n_u).
    hz: Vec<f64>,
    /// Graph of K for the row-scale recovery: neighbours of node a are
    /// `adj[adj_ptr[a]..adj_ptr[a + 1]]`, as (neighbour, slot in `k`).
    adj_ptr: Vec<usize>,
    adj: Vec<(usize, usize)>,
    /// The equality rows' scales d (J_q = D K) when `scaled_rows`.
    row_scale: Vec<f64>,
    scaled_rows: bool,
    /// The reduced Hessian R and R⁻¹ (n_u × n_u).
    r: DMatrix<f64>,
    r_inv: DMatrix<f64>,
    work: Vec<f64>,
    work2: Vec<f64>,
}

impl Layout {
    fn dim(&self) -> usize {
        self.n_u + 2 * self.n
    }

    fn matches(&self, exp: Expected, rows: &[c_int], cols: &[c_int]) -> bool {
        self.n_u == exp.n_u && self.n == exp.n && self.rows == rows && self.cols == cols
    }

    /// Classifies every triplet; `Err` when the pattern is not the ray problem's.
    fn new(n_u: usize, n: usize, rows: &[c_int], cols: &[c_int]) -> Result<Layout, String> {
        let dim = n_u + 2 * n;
        let (q0, l0) = (n_u, n_u + n);
        #[derive(Clone, Copy)]
        enum Raw {
            K(usize, usize),
            G(usize),
            Hqu(usize),
            Huu(usize, usize),
            Hqq(usize, usize),
            Dc,
        }
        let mut raw = Vec::with_capacity(rows.len());
        let mut k_entries = Vec::new();
        let mut hqq_entries = Vec::new();
        for (t, (&r, &c)) in rows.iter().zip(cols).enumerate() {
            if r < 1 || c < 1 || r as usize > dim || c as usize > dim {
                return Err(format!(
                    "entry {t} at ({r}, {c}) is outside the {dim}-row matrix"
                ));
            }
            let (r, c) = (r as usize - 1, c as usize - 1);
            let (r, c) = if r >= c { (r, c) } else { (c, r) };
            raw.push(if c < q0 {
                if r < q0 {
                    Raw::Huu(r, c)
                } else if r < l0 {
                    Raw::Hqu(r - q0 + c * n)
                } else {
                    Raw::G(r - l0 + c * n)
                }
            } else if c < l0 {
                let j = c - q0;
                if r < l0 {
                    hqq_entries.push((r - q0, j));
                    Raw::Hqq(r - q0, j)
                } else {
                    let i = r - l0;
                    k_entries.push((i.max(j), i.min(j)));
                    Raw::K(i, j)
                }
            } else if r == c {
                Raw::Dc
            } else {
                return Err(format!(
                    "entry {t} couples two equality rows ({}, {})",
                    r - l0,
                    c - l0
                ));
            });
        }
        let k = LowerCsc::new(n, k_entries, true);
        let hqq = LowerCsc::new(n, hqq_entries, false);
        let slots = raw
            .into_iter()
            .map(|e| match e {
                Raw::K(i, j) if i >= j => Slot::KLower(k.slot(i, j).unwrap() as u32),
                Raw::K(i, j) => Slot::KUpper(k.slot(j, i).unwrap() as u32),
                Raw::G(s) => Slot::G(s as u32),
                Raw::Hqu(s) => Slot::Hqu(s as u32),
                Raw::Huu(a, b) => Slot::Huu((a + b * n_u) as u32, (b + a * n_u) as u32),
                Raw::Hqq(i, j) => Slot::Hqq(hqq.slot(i, j).unwrap() as u32),
                Raw::Dc => Slot::Dc,
            })
            .collect();
        let diag = (0..n).map(|j| k.slot(j, j).unwrap()).collect();
        let pattern = Pattern {
            n,
            col_ptr: k.col_ptr.clone(),
            row_idx: k.row_idx.clone(),
            diag,
        };
        let chol = SparseCholesky::new(&pattern).map_err(|e| e.to_string())?;
        let mut degree = vec![0usize; n + 1];
        for j in 0..n {
            for s in k.col_ptr[j]..k.col_ptr[j + 1] {
                let i = k.row_idx[s];
                if i != j {
                    degree[i + 1] += 1;
                    degree[j + 1] += 1;
                }
            }
        }
        for a in 0..n {
            degree[a + 1] += degree[a];
        }
        let adj_ptr = degree;
        let mut fill = adj_ptr.clone();
        let mut adj = vec![(0, 0); adj_ptr[n]];
        for j in 0..n {
            for s in k.col_ptr[j]..k.col_ptr[j + 1] {
                let i = k.row_idx[s];
                if i != j {
                    adj[fill[i]] = (j, s);
                    fill[i] += 1;
                    adj[fill[j]] = (i, s);
                    fill[j] += 1;
                }
            }
        }
        Ok(Layout {
            n_u,
            n,
            rows: rows.to_vec(),
            cols: cols.to_vec(),
            slots,
            k_upper: vec![0.0; k.values.len()],
            k,
            chol,
            hqq,
            g: vec![0.0; n * n_u],
            hqu: vec![0.0; n * n_u],
            huu: vec![0.0; n_u * n_u],
            z: vec![0.0; n * n_u],
            hz: vec![0.0; n * n_u],
            adj_ptr,
            adj,
            row_scale: vec![1.0; n],
            scaled_rows: false,
            r: DMatrix::zeros(n_u, n_u),
            r_inv: DMatrix::zeros(n_u, n_u),
            work: vec![0.0; n],
            work2: vec![0.0; n],
        })
    }

    /// Factorizes the matrix with values `a` (one per triplet); returns the number of negative
    /// eigenvalues of the whole KKT matrix.
    fn factorize(&mut self, a: &[f64]) -> Result<usize, Refusal> {
        let (n, n_u) = (self.n, self.n_u);
        self.k.values.fill(0.0);
        self.k_upper.fill(0.0);
        self.hqq.values.fill(0.0);
        self.g.fill(0.0);
        self.hqu.fill(0.0);
        self.huu.fill(0.0);
        let mut dc_max = 0.0f64;
        for (&slot, &v) in self.slots.iter().zip(a) {
            match slot {
                Slot::KLower(s) => self.k.values[s as usize] += v,
                Slot::KUpper(s) => self.k_upper[s as usize] += v,
                Slot::G(s) => self.g[s as usize] += v,
                Slot::Hqu(s) => self.hqu[s as usize] += v,
                Slot::Huu(s, t) => {
                    self.huu[s as usize] += v;
                    if s != t {
                        self.huu[t as usize] += v;
                    }
                }
                Slot::Hqq(s) => self.hqq.values[s as usize] += v,
                Slot::Dc => dc_max = dc_max.max(v.abs()),
            }
        }
        if !a.iter().all(|v| v.is_finite()) {
            return Err(Refusal::Decline("the matrix has non-finite entries"));
        }
        if dc_max != 0.0 {
            return Err(Refusal::Decline(
                "Ipopt regularized the equality block (δ_c ≠ 0)",
            ));
        }
        // The q block of J is K itself, unless Ipopt scaled the equality rows (its
        // gradient-based scaling does when a row's largest entry exceeds
        // `nlp_scaling_max_gradient`): then it is D K, D diagonal, and the rows' scales are
        // recovered from the ratios of mirrored entries.
        self.scaled_rows = false;
        if !self.k_is_symmetric() {
            if !self.recover_row_scaling() || !self.k_is_symmetric() {
                return Err(Refusal::Decline(
                    "the Jacobian's displacement block is not a row-scaled symmetric matrix",
                ));
            }
            self.scaled_rows = true;
        }
        if !self.chol.factorize(&self.k.values) {
            // An indefinite K (an iterate past a limit point): LDLᵀ without pivoting, kept
            // only if it solves a system with a known solution accurately.
            if !self.chol.factorize_ldlt(&self.k.values) || !self.ldlt_is_accurate() {
                return Err(Refusal::Decline(
                    "K is indefinite and its unpivoted LDLᵀ is inaccurate",
                ));
            }
            INDEFINITE.fetch_add(1, Ordering::Relaxed);
        }
        // Z_q = −K⁻¹ G and H_qq Z_q + H_qu.
        for k in 0..n_u {
            let zk = &mut self.z[k * n..(k + 1) * n];
            for (z, g) in zk.iter_mut().zip(&self.g[k * n..(k + 1) * n]) {
                *z = -g;
            }
            self.chol
                .solve_in_place(zk)
                .map_err(|_| Refusal::Decline("the K solve failed"))?;
            let hzk = &mut self.hz[k * n..(k + 1) * n];
            hzk.copy_from_slice(&self.hqu[k * n..(k + 1) * n]);
            self.hqq.mul_add(&self.z[k * n..(k + 1) * n], hzk);
        }
        let mut r = DMatrix::zeros(n_u, n_u);
        for a in 0..n_u {
            for b in 0..n_u {
                let za = &self.z[a * n..(a + 1) * n];
                let hza = &self.hqu[a * n..(a + 1) * n];
                let zb = &self.z[b * n..(b + 1) * n];
                let hzb = &self.hz[b * n..(b + 1) * n];
                r[(a, b)] = self.huu[a + b * n_u] + dot(hza, zb) + dot(za, hzb);
            }
        }
        let r = (&r + r.transpose()) * 0.5;
        if !r.iter().all(|v| v.is_finite()) {
            return Err(Refusal::Decline("the reduced Hessian is not finite"));
        }
        // Symmetric diagonal scaling before the eigenvalues: tensions at a bound carry barrier
        // terms Σ of 1e14 and more next to O(1) curvature of the free ones, and an unscaled
        // eigen-decomposition would lose the small eigenvalues to rounding. D R D is congruent
        // to R (same inertia) and R⁻¹ = D (D R D)⁻¹ D.
        let d = nalgebra::DVector::from_fn(n_u, |a, _| {
            let v = r[(a, a)].abs();
            if v > 0.0 { 1.0 / v.sqrt() } else { 1.0 }
        });
        let scaled = DMatrix::from_fn(n_u, n_u, |a, b| d[a] * r[(a, b)] * d[b]);
        let eig = SymmetricEigen::new(scaled);
        let scale = eig.eigenvalues.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if n_u > 0 && eig.eigenvalues.iter().any(|&l| l.abs() <= 1e-14 * scale) {
            return Err(Refusal::Singular);
        }
        let negative = eig.eigenvalues.iter().filter(|&&l| l < 0.0).count();
        let inv = eig.eigenvalues.map(|l| 1.0 / l);
        let dm = DMatrix::from_diagonal(&d);
        self.r = r;
        self.r_inv = &dm
            * (&eig.eigenvectors * DMatrix::from_diagonal(&inv) * eig.eigenvectors.transpose())
            * &dm;
        Ok(n + negative)
    }

    /// Whether the q block is symmetric to 1e-10 of its largest entry.
    fn k_is_symmetric(&self) -> bool {
        let k_max = self.k.values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let tol = 1e-10 * k_max;
        (0..self.n).all(|j| {
            (self.k.col_ptr[j]..self.k.col_ptr[j + 1]).all(|s| {
                self.k.row_idx[s] == j || (self.k.values[s] - self.k_upper[s]).abs() <= tol
            })
        })
    }

    /// Row scales d with J_q = D K, K symmetric, up to one factor per connected block: from
    /// d_0 = 1 along the graph of K, d_i = d_j J_ij / J_ji over entries that are not
    /// negligible (≥ 1e-6 of their rows' largest). Then the q block, G and (in solves) the
    /// equality rows are divided by d and the multipliers recovered as dλ = D⁻¹ dλ'. False when
    /// some row is reached by no usable entry or a scale is not positive and finite.
    fn recover_row_scaling(&mut self) -> bool {
        let n = self.n;
        // Largest entry of each row of J_q: the lower slot (i, j) holds J_ij, the mirrored
        // J_ji is in `k_upper`.
        let mut row_max = vec![0.0f64; n];
        for j in 0..n {
            for s in self.k.col_ptr[j]..self.k.col_ptr[j + 1] {
                let i = self.k.row_idx[s];
                row_max[i] = row_max[i].max(self.k.values[s].abs());
                row_max[j] = row_max[j].max(self.k_upper[s].abs());
            }
        }
        let d = &mut self.row_scale;
        let mut seen = vec![false; n];
        let mut queue = std::collections::VecDeque::new();
        for start in 0..n {
            if seen[start] {
                continue;
            }
            seen[start] = true;
            d[start] = 1.0;
            queue.push_back(start);
            while let Some(a) = queue.pop_front() {
                for e in self.adj_ptr[a]..self.adj_ptr[a + 1] {
                    let (b, s) = self.adj[e];
                    if seen[b] {
                        continue;
                    }
                    // Slot s is (max(a,b), min(a,b)): values = J_{max,min}, upper = J_{min,max}.
                    let (j_ab, j_ba) = if a > b {
                        (self.k.values[s], self.k_upper[s])
                    } else {
                        (self.k_upper[s], self.k.values[s])
                    };
                    if j_ab.abs() < 1e-6 * row_max[a] || j_ba.abs() < 1e-6 * row_max[b] {
                        continue;
                    }
                    // J_ab = d_a K_ab, J_ba = d_b K_ab.
                    let db = d[a] * j_ba / j_ab;
                    if !(db.is_finite() && db > 0.0) {
                        return false;
                    }
                    d[b] = db;
                    seen[b] = true;
                    queue.push_back(b);
                }
            }
        }
        // Divide the q block's rows and G by d.
        for j in 0..n {
            for s in self.k.col_ptr[j]..self.k.col_ptr[j + 1] {
                let i = self.k.row_idx[s];
                self.k.values[s] /= d[i];
                self.k_upper[s] /= d[j];
            }
        }
        for k in 0..self.n_u {
            for (g, di) in self.g[k * n..(k + 1) * n].iter_mut().zip(d.iter()) {
                *g /= di;
            }
        }
        true
    }

    /// Whether the last factorization of K solves K x = K x* for x*_i = 1 + (i mod 7) / 7 to a
    /// relative error of 1e-9.
    fn ldlt_is_accurate(&mut self) -> bool {
        let n = self.n;
        let want: Vec<f64> = (0..n).map(|i| 1.0 + (i % 7) as f64 / 7.0).collect();
        self.work.fill(0.0);
        self.k.mul_add(&want, &mut self.work);
        if self.chol.solve_in_place(&mut self.work).is_err() {
            return false;
        }
        let err = self
            .work
            .iter()
            .zip(&want)
            .map(|(x, w)| (x - w) * (x - w))
            .sum::<f64>()
            .sqrt();
        let scale = want.iter().map(|w| w * w).sum::<f64>().sqrt();
        err <= 1e-9 * scale
    }

    /// Solves with the last factorization, in place: `b = (r_u, r_q, r_λ)` in, `(du, dq, dλ)`
    /// out.
    fn solve(&mut self, b: &mut [f64]) {
        let (n, n_u) = (self.n, self.n_u);
        let (ru, rest) = b.split_at_mut(n_u);
        let (rq, rl) = rest.split_at_mut(n);
        if self.scaled_rows {
            // The rows D (G du + K dq) = r_λ.
            for (r, d) in rl.iter_mut().zip(&self.row_scale) {
                *r /= d;
            }
        }
        // dq₀ = K⁻¹ r_λ (in `work`), t = H_qq dq₀ (in `work2`).
        self.work.copy_from_slice(rl);
        self.chol
            .solve_in_place(&mut self.work)
            .expect("factorized before solving");
        self.work2.fill(0.0);
        self.hqq.mul_add(&self.work, &mut self.work2);
        let mut rhs = nalgebra::DVector::zeros(n_u);
        for a in 0..n_u {
            let za = &self.z[a * n..(a + 1) * n];
            let ha = &self.hqu[a * n..(a + 1) * n];
            rhs[a] = ru[a] + dot(za, rq) - dot(ha, &self.work) - dot(za, &self.work2);
        }
        // Two steps of refinement: with barrier terms of 1e14 on some tensions, R⁻¹ from the
        // scaled eigen-decomposition is accurate only relative to the largest component, and
        // the rows of R with huge diagonals need their small components to full precision.
        let mut du = &self.r_inv * &rhs;
        for _ in 0..2 {
            let s = &rhs - &self.r * &du;
            du += &self.r_inv * s;
        }
        // dq = dq₀ + Z_q du (into `work`), then s = r_q − H_qu du − H_qq dq (into r_λ's place).
        for a in 0..n_u {
            let za = &self.z[a * n..(a + 1) * n];
            for (w, z) in self.work.iter_mut().zip(za) {
                *w += z * du[a];
            }
        }
        self.work2.fill(0.0);
        self.hqq.mul_add(&self.work, &mut self.work2);
        for i in 0..n {
            let mut s = rq[i] - self.work2[i];
            for a in 0..n_u {
                s -= self.hqu[i + a * n] * du[a];
            }
            rl[i] = s;
        }
        self.chol
            .solve_in_place(rl)
            .expect("factorized before solving");
        if self.scaled_rows {
            // That was dλ' = D dλ.
            for (r, d) in rl.iter_mut().zip(&self.row_scale) {
                *r /= d;
            }
        }
        rq.copy_from_slice(&self.work);
        for a in 0..n_u {
            ru[a] = du[a];
        }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small random KKT system in the ray problem's pattern, as Ipopt hands it to MUMPS:
    /// 1-based triplets, mixed triangles, duplicated diagonal entries (Σ + δ_w added apart),
    /// the full J block. Returns (rows, cols, values, dense matrix).
    fn kkt(
        n_u: usize,
        n: usize,
        seed: u64,
        indefinite: bool,
    ) -> (Vec<c_int>, Vec<c_int>, Vec<f64>, DMatrix<f64>) {
        let mut s = seed;
        let mut rnd = move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let dim = n_u + 2 * n;
        // K: a banded SPD matrix; H_qq: banded symmetric (indefinite); G, H_qu dense.
        let mut k = DMatrix::<f64>::zeros(n, n);
        let mut hqq = DMatrix::<f64>::zeros(n, n);
        for i in 0..n {
            for j in 0..=i {
                if i - j <= 2 {
                    let v = rnd();
                    k[(i, j)] = v;
                    k[(j, i)] = v;
                    let w = rnd();
                    hqq[(i, j)] = w;
                    hqq[(j, i)] = w;
                }
            }
            // Every third diagonal entry negative: an indefinite K.
            k[(i, i)] += if indefinite && i % 3 == 1 { -4.0 } else { 4.0 };
        }
        let mut m = DMatrix::<f64>::zeros(dim, dim);
        let (mut rows, mut cols, mut vals) = (vec![], vec![], vec![]);
        let mut push = |i: usize, j: usize, v: f64, m: &mut DMatrix<f64>| {
            rows.push(i as c_int + 1);
            cols.push(j as c_int + 1);
            vals.push(v);
            m[(i, j)] += v;
            if i != j {
                m[(j, i)] += v;
            }
        };
        for a in 0..n_u {
            push(a, a, 0.5 + rnd().abs(), &mut m); // Σ_u
            for b in 0..a {
                push(a, b, 0.1 * rnd(), &mut m);
            }
            for i in 0..n {
                push(n_u + i, a, rnd(), &mut m); // H_qu
                push(n_u + n + i, a, rnd(), &mut m); // G
            }
        }
        for i in 0..n {
            for j in 0..=i {
                if hqq[(i, j)] != 0.0 {
                    push(n_u + i, n_u + j, hqq[(i, j)], &mut m);
                }
            }
            push(n_u + i, n_u + i, 1e-3, &mut m); // δ_w, separately
            push(n_u + n + i, n_u + n + i, 0.0, &mut m); // −δ_c
        }
        for i in 0..n {
            for j in 0..n {
                if k[(i, j)] != 0.0 {
                    // Ipopt's J block: row λ_i, column q_j (upper entries given transposed).
                    if i >= j {
                        push(n_u + n + i, n_u + j, k[(i, j)], &mut m);
                    } else {
                        push(n_u + j, n_u + n + i, k[(i, j)], &mut m);
                    }
                }
            }
        }
        (rows, cols, vals, m)
    }

    #[test]
    fn structured_solve_matches_dense_lu_and_inertia() {
        let cases = [(1, 5, 1), (2, 9, 2), (3, 12, 3), (4, 20, 4)];
        for ((n_u, n, seed), indefinite) in cases.into_iter().flat_map(|c| [(c, false), (c, true)])
        {
            let (rows, cols, vals, m) = kkt(n_u, n, seed, indefinite);
            let mut layout = Layout::new(n_u, n, &rows, &cols).unwrap();
            let negative = layout.factorize(&vals).unwrap();
            let eig = SymmetricEigen::new(m.clone()).eigenvalues;
            let dense_negative = eig.iter().filter(|&&l| l < 0.0).count();
            assert_eq!(
                negative, dense_negative,
                "inertia, n_u {n_u} n {n} {indefinite}"
            );
            let dim = n_u + 2 * n;
            let b = nalgebra::DVector::from_fn(dim, |i, _| ((i * 7 % 11) as f64) - 5.0);
            let x = m.clone().lu().solve(&b).unwrap();
            let mut y = b.as_slice().to_vec();
            layout.solve(&mut y);
            let err = (nalgebra::DVector::from_vec(y) - &x).norm() / x.norm();
            assert!(
                err < 1e-10,
                "relative error {err:e}, n_u {n_u} n {n} {indefinite}"
            );
        }
    }

    /// Ipopt's gradient-based scaling divides some equality rows: the q block of J becomes
    /// D K. The solver recovers D and solves exactly.
    #[test]
    fn row_scaled_equalities_are_solved_exactly() {
        for (n_u, n, seed, indefinite) in [(2, 9, 5, false), (3, 14, 6, true)] {
            let (rows, cols, mut vals, m) = kkt(n_u, n, seed, indefinite);
            let dim = n_u + 2 * n;
            // Rows λ_i scaled by d_i in (0.01, 1] (a few left at 1, as Ipopt does).
            let scale: Vec<f64> = (0..dim)
                .map(|i| match i.checked_sub(n_u + n) {
                    Some(l) if l % 3 != 0 => 0.01 + 0.99 * ((l * 37 % 17) as f64 / 17.0),
                    _ => 1.0,
                })
                .collect();
            for t in 0..rows.len() {
                vals[t] *= scale[rows[t] as usize - 1] * scale[cols[t] as usize - 1];
            }
            let m = DMatrix::from_fn(dim, dim, |i, j| scale[i] * m[(i, j)] * scale[j]);
            let mut layout = Layout::new(n_u, n, &rows, &cols).unwrap();
            let negative = layout
                .factorize(&vals)
                .expect("a row-scaled symmetric block");
            assert!(layout.scaled_rows);
            let dense_negative = SymmetricEigen::new(m.clone())
                .eigenvalues
                .iter()
                .filter(|&&l| l < 0.0)
                .count();
            assert_eq!(negative, dense_negative);
            let b = nalgebra::DVector::from_fn(dim, |i, _| ((i * 3 % 7) as f64) - 3.0);
            let x = m.clone().lu().solve(&b).unwrap();
            let mut y = b.as_slice().to_vec();
            layout.solve(&mut y);
            let err = (nalgebra::DVector::from_vec(y) - &x).norm() / x.norm();
            assert!(err < 1e-10, "relative error {err:e}");
        }
    }

    /// Tensions at their bounds carry barrier terms ~1e14 beside O(1) entries: not singular,
    /// and solved accurately.
    #[test]
    fn huge_barrier_terms_on_some_tensions_are_not_singular() {
        let (n_u, n) = (3, 12);
        let (rows, cols, mut vals, mut m) = kkt(n_u, n, 11, false);
        for a in 0..n_u - 1 {
            let t = (0..rows.len())
                .find(|&t| rows[t] == cols[t] && rows[t] as usize == a + 1)
                .unwrap();
            vals[t] += 1e14 * (a + 1) as f64;
            m[(a, a)] += 1e14 * (a + 1) as f64;
        }
        let mut layout = Layout::new(n_u, n, &rows, &cols).unwrap();
        let negative = layout.factorize(&vals).expect("not singular");
        // Inertia from the congruent, well-scaled matrix D M D.
        let dim = n_u + 2 * n;
        let d = nalgebra::DVector::from_fn(dim, |i, _| 1.0 / m[(i, i)].abs().max(1.0).sqrt());
        let scaled = DMatrix::from_fn(dim, dim, |i, j| d[i] * m[(i, j)] * d[j]);
        let dense_negative = SymmetricEigen::new(scaled)
            .eigenvalues
            .iter()
            .filter(|&&l| l < 0.0)
            .count();
        assert_eq!(negative, dense_negative);
        let b = nalgebra::DVector::from_fn(dim, |i, _| ((i * 5 % 13) as f64) - 6.0);
        let mut y = b.as_slice().to_vec();
        layout.solve(&mut y);
        let x = nalgebra::DVector::from_vec(y);
        let res = (&m * &x - &b).norm() / b.norm();
        // Dense LU with partial pivoting on the same matrix, for scale.
        let lu = m.clone().lu().solve(&b).unwrap();
        let res_lu = (&m * &lu - &b).norm() / b.norm();
        println!("relative residual {res:e} (dense LU {res_lu:e})");

        assert!(
            res < 1e-8 && res <= 100.0 * res_lu.max(1e-12),
            "relative residual {res:e}"
        );
    }

    #[test]
    fn declines_what_it_cannot_do() {
        let (n_u, n) = (2, 6);
        let (rows, cols, mut vals, _) = kkt(n_u, n, 7, false);
        let mut layout = Layout::new(n_u, n, &rows, &cols).unwrap();
        // δ_c ≠ 0.
        let dc = (0..rows.len())
            .find(|&t| rows[t] == cols[t] && rows[t] as usize > n_u + n)
            .unwrap();
        vals[dc] = -1e-8;
        assert!(matches!(layout.factorize(&vals), Err(Refusal::Decline(_))));
        vals[dc] = 0.0;
        // An unsymmetric q block (row scaling).
        let up = (0..rows.len())
            .find(|&t| cols[t] as usize > n_u + n && (rows[t] as usize) <= n_u + n)
            .unwrap();
        let saved = vals[up];
        vals[up] *= 1.5;
        assert!(matches!(layout.factorize(&vals), Err(Refusal::Decline(_))));
        vals[up] = saved;
        assert!(layout.factorize(&vals).is_ok());
        // A matrix coupling two equality rows is not the ray problem's.
        let mut rows2 = rows.clone();
        let mut cols2 = cols.clone();
        rows2.push((n_u + n + 2) as c_int);
        cols2.push((n_u + n + 1) as c_int);
        assert!(Layout::new(n_u, n, &rows2, &cols2).is_err());
        // Out of range.
        rows2.pop();
        cols2.pop();
        rows2.push((n_u + 2 * n + 1) as c_int);
        cols2.push(1);
        assert!(Layout::new(n_u, n, &rows2, &cols2).is_err());
    }

    #[test]
    fn the_hook_is_reachable_from_this_test_binary() {
        assert!(active(), "build.rs exports dmumps_c from test binaries");
    }
}
