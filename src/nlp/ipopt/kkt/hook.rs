//! The unsafe half of the structured KKT solver: the C entry point [`softreach_kkt_hook`] that
//! `csrc/mumps_hook.c` calls for every `dmumps_c` call, the raw MUMPS arrays it turns into
//! slices, and the process-wide state: the MUMPS instances taken over, the sizes a ray solve
//! announced (`expect`), the hand-back switch and the counters. The elimination itself is in
//! `algebra.rs`.

use std::collections::HashMap;
use std::os::raw::c_int;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use super::algebra::{Layout, Refusal};

// The counts behind [`counters`](super::counters) (see [`KktCounters`](super::KktCounters)).
pub(super) static STRUCTURED: AtomicU64 = AtomicU64::new(0);
pub(super) static FALLBACK: AtomicU64 = AtomicU64::new(0);
pub(super) static SOLVES: AtomicU64 = AtomicU64::new(0);
pub(super) static DECLINED: AtomicU64 = AtomicU64::new(0);
pub(super) static INDEFINITE: AtomicU64 = AtomicU64::new(0);
static WARNED_INACTIVE: AtomicBool = AtomicBool::new(false);
/// Set by [`hand_back_all`](super::hand_back_all).
pub(super) static HAND_BACK_ALL: AtomicBool = AtomicBool::new(false);

// SAFETY: the declaration matches `int softreach_kkt_hook_active(void)` in csrc/mumps_hook.c,
// which build.rs compiles and links into every binary of this package.
unsafe extern "C" {
    fn softreach_kkt_hook_active() -> c_int;
}

/// Whether the process's global symbol lookup finds `csrc/mumps_hook.c`'s `dmumps_c` (the body
/// of [`active`](super::active)).
pub(super) fn reachable() -> bool {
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
    if !reachable() && !WARNED_INACTIVE.swap(true, Ordering::Relaxed) {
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
// SAFETY (no_mangle): the one definition of this symbol, with the C signature declared in
// csrc/mumps_hook.c.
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

/// The work of [`softreach_kkt_hook`] for one call, without the panic guard: returns (action,
/// INFO(1), negative pivots).
///
/// # Safety
/// The contract of [`softreach_kkt_hook`] for `irn`, `jcn`, `a` and `rhs`.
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
                Some(l) if l.matches(exp.n_u, exp.n, rows, cols) => Ok(l),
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
            let nz = inst.layout.nz();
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
                let result = inst.layout.factorize(values);
                if inst.layout.k_was_indefinite() {
                    INDEFINITE.fetch_add(1, Ordering::Relaxed);
                }
                result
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

#[cfg(test)]
mod tests {
    #[test]
    fn the_hook_is_reachable_from_this_test_binary() {
        assert!(
            super::super::active(),
            "build.rs exports dmumps_c from test binaries"
        );
    }
}
