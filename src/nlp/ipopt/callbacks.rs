//! The only `unsafe` code of the crate: the CNLP handle of ipopt-sys and the `extern "C"`
//! trampolines that forward Ipopt's callbacks to a [`Nlp`].
//!
//! Contract of every trampoline:
//! - the user-data pointer is the `SolveState` that [`Handle::solve`] passes to `cnlp_solve`
//!   (or `cnlp_init_solution`); it outlives the C call and Rust does not touch it meanwhile;
//! - sizes passed by C (`n`, `m`, `nele_*`) are compared with the cached problem sizes before
//!   any slice is made; a mismatch is recorded as a contract error and the callback fails;
//! - output buffers are treated as uninitialised: they are zero-filled before a slice is made;
//! - the Rust call runs under `catch_unwind`; a panic is recorded, the callback fails, every
//!   later callback fails without calling Rust again, and the intermediate callback asks Ipopt
//!   to stop. The caller turns the record into an error after the solve.

use std::ffi::{CString, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::ptr::NonNull;

use ipopt_sys as sys;

use super::{IterInfo, RawOption};
use crate::nlp::Nlp;
use crate::{Error, Result};

/// Problem data fixed for one solve, evaluated in Rust before Ipopt starts.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct ProblemData {
    pub n: usize,
    pub m: usize,
    /// Bounds with ±∞ mapped to ±2e19 (beyond Ipopt's `nlp_*_bound_inf` = ±1e19).
    pub x_l: Vec<f64>,
    pub x_u: Vec<f64>,
    pub g_l: Vec<f64>,
    pub g_u: Vec<f64>,
    pub x0: Vec<f64>,
    pub z_l0: Vec<f64>,
    pub z_u0: Vec<f64>,
    pub lambda0: Vec<f64>,
    pub jac_rows: Vec<i32>,
    pub jac_cols: Vec<i32>,
    pub hess_rows: Vec<i32>,
    pub hess_cols: Vec<i32>,
}

impl ProblemData {
    /// True when `other` has the same sizes and sparsity patterns (so a CNLP handle that has
    /// solved `self` can re-optimize `other`).
    pub fn same_structure(&self, other: &ProblemData) -> bool {
        self.n == other.n
            && self.m == other.m
            && self.jac_rows == other.jac_rows
            && self.jac_cols == other.jac_cols
            && self.hess_rows == other.hess_rows
            && self.hess_cols == other.hess_cols
    }
}

/// Mutable state shared with the trampolines during one solve.
pub(super) struct SolveState<'a> {
    pub data: &'a ProblemData,
    pub nlp: &'a mut dyn Nlp,
    pub callback: Option<&'a mut dyn FnMut(&IterInfo) -> bool>,
    /// Last iteration number reported to the intermediate callback.
    pub iterations: usize,
    /// True once the intermediate callback ran (Ipopt's algorithm was initialised).
    pub reached_iterations: bool,
    /// Evaluations that reported an invalid point.
    pub eval_failures: usize,
    /// Message of the first panic in a callback.
    pub panic: Option<String>,
    /// First violation of the buffer-size contract by C.
    pub contract: Option<String>,
}

impl<'a> SolveState<'a> {
    pub fn new(
        data: &'a ProblemData,
        nlp: &'a mut dyn Nlp,
        callback: Option<&'a mut dyn FnMut(&IterInfo) -> bool>,
    ) -> Self {
        SolveState {
            data,
            nlp,
            callback,
            iterations: 0,
            reached_iterations: false,
            eval_failures: 0,
            panic: None,
            contract: None,
        }
    }

    fn broken(&self) -> bool {
        self.panic.is_some() || self.contract.is_some()
    }
}

/// Arrays copied out of CNLP's buffers right after a solve.
pub(super) struct RawSolution {
    pub status: i32,
    pub obj: f64,
    pub x: Vec<f64>,
    pub z_l: Vec<f64>,
    pub z_u: Vec<f64>,
    pub lambda: Vec<f64>,
    pub g: Vec<f64>,
}

/// Owner of one `CNLP_ProblemPtr` (an `IpoptApplication` plus the CNLP TNLP).
///
/// Not `Send`/`Sync` (it holds a raw pointer): a handle is used by the thread that made it.
pub(super) struct Handle {
    ptr: NonNull<sys::CNLP_Problem>,
    /// Lengths `(n, m)` of CNLP's solution vectors, once sized by `cnlp_init_solution`.
    c_lens: Option<(usize, usize)>,
    /// True once `cnlp_solve` ran: CNLP then re-optimizes on every later call.
    used: bool,
}

fn c_string(what: &str, s: &str) -> Result<CString> {
    CString::new(s).map_err(|_| Error::Optimizer(format!("{what} {s:?} contains a NUL byte")))
}

impl Handle {
    /// Creates the CNLP problem with all trampolines installed (C-style 0-based indices).
    pub fn new() -> Result<Self> {
        let mut ptr: sys::CNLP_ProblemPtr = std::ptr::null_mut();
        // SAFETY: `ptr` is a valid out-pointer; every callback is a non-null `extern "C"` fn
        // with the exact signature of the CNLP typedef (checked by the compiler against the
        // bindgen types); the scaling callback may be null (CNLP then disables user scaling).
        let status = unsafe {
            sys::cnlp_create_problem(
                &mut ptr,
                0,
                Some(sizes_cb),
                Some(init_cb),
                Some(bounds_cb),
                Some(eval_f_cb),
                Some(eval_g_cb),
                Some(eval_grad_f_cb),
                Some(eval_jac_g_cb),
                Some(eval_h_cb),
                None,
            )
        };
        let ptr = match NonNull::new(ptr) {
            Some(p) if status == sys::CNLP_CreateProblemStatus_CNLP_SUCCESS => p,
            _ => {
                return Err(Error::Optimizer(format!(
                    "cnlp_create_problem failed (CNLP_CreateProblemStatus {status})"
                )));
            }
        };
        // SAFETY: `ptr` is the live problem just created; the callback has the CNLP signature.
        unsafe { sys::cnlp_set_intermediate_callback(ptr.as_ptr(), Some(intermediate_cb)) };
        Ok(Handle {
            ptr,
            c_lens: None,
            used: false,
        })
    }

    /// Sets one option; false if Ipopt rejects it (unknown name, wrong type, out of range).
    pub fn add_option(&mut self, name: &str, value: &RawOption) -> Result<bool> {
        let key = c_string("option name", name)?;
        let p = self.ptr.as_ptr();
        let ok = match value {
            RawOption::Str(s) => {
                let val = c_string("option value", s)?;
                // SAFETY: `p` is live; both strings are NUL-terminated and outlive the call
                // (CNLP copies them into std::string).
                unsafe { sys::cnlp_add_str_option(p, key.as_ptr(), val.as_ptr()) }
            }
            // SAFETY: `p` is live; `key` is NUL-terminated and outlives the call.
            RawOption::Int(i) => unsafe { sys::cnlp_add_int_option(p, key.as_ptr(), *i) },
            // SAFETY: as above.
            RawOption::Num(v) => unsafe { sys::cnlp_add_num_option(p, key.as_ptr(), *v) },
        };
        Ok(ok != 0)
    }

    /// True once this handle solved (its next solve is a `ReOptimizeTNLP`).
    pub fn used(&self) -> bool {
        self.used
    }

    /// Adds a file journal at `level` (Ipopt's `EJournalLevel`, 0–12) writing to `path`.
    pub fn open_output_file(&mut self, path: &Path, level: i32) -> Result<bool> {
        let name = c_string("output file", &path.to_string_lossy())?;
        // SAFETY: `p` is live; `name` is NUL-terminated and outlives the call (copied).
        let ok = unsafe { sys::cnlp_open_output_file(self.ptr.as_ptr(), name.as_ptr(), level) };
        Ok(ok != 0)
    }

    /// Runs Ipopt (a warm `ReOptimizeTNLP` after the first call) and copies the results out.
    ///
    /// `state.data` must have the structure this handle solved before, if any (the caller
    /// recreates the handle otherwise). Arrays Ipopt did not write (no final iterate) are NaN.
    pub fn solve(&mut self, state: &mut SolveState<'_>) -> RawSolution {
        let (n, m) = (state.data.n, state.data.m);
        let p = self.ptr.as_ptr();
        let user: *mut c_void = std::ptr::from_mut(state).cast();
        if self.c_lens != Some((n, m)) {
            // Sizes CNLP's solution vectors to (n, m) (filling them with the start point) so
            // that they can be pre-filled and read below whatever Ipopt does.
            // SAFETY: `p` is live; `user` points to `state`, which outlives the call and is not
            // used by Rust until it returns. Only the sizes and init trampolines run.
            let ok = unsafe { sys::cnlp_init_solution(p, user) };
            if ok != 0 {
                self.c_lens = Some((n, m));
            }
        }
        if self.c_lens == Some((n, m)) {
            // SAFETY: `p` is live; the four vectors have lengths n, n, n, m (c_lens) and are
            // not resized before `cnlp_solve` (they are resized to the same n, m during it).
            unsafe {
                let d = sys::cnlp_get_solver_data(p);
                fill_nan(d.x, n);
                fill_nan(d.mult_x_L, n);
                fill_nan(d.mult_x_U, n);
                fill_nan(d.mult_g, m);
            }
        }
        // SAFETY: `p` is live; `user` points to `state` (see above). Ipopt calls the
        // trampolines only during this call.
        let res = unsafe { sys::cnlp_solve(p, user) };
        self.used = true;
        let readable = self.c_lens == Some((n, m));
        // SAFETY: when `readable`, CNLP's vectors have lengths (n, m): init_solution sized
        // them and every resize during the solve used the same sizes (the sizes trampoline
        // reports the cached n, m). They stay valid until the next call on this handle.
        let copy = |ptr: *const f64, len: usize| -> Vec<f64> {
            if readable && !ptr.is_null() {
                // SAFETY: see the comment on `readable`.
                unsafe { std::slice::from_raw_parts(ptr, len) }.to_vec()
            } else {
                vec![f64::NAN; len]
            }
        };
        let x = copy(res.data.x, n);
        let finalized = readable && x.iter().all(|v| !v.is_nan());
        let g = if finalized {
            copy(res.g, m)
        } else {
            vec![f64::NAN; m]
        };
        RawSolution {
            status: res.status,
            obj: if finalized { res.obj_val } else { f64::NAN },
            z_l: copy(res.data.mult_x_L, n),
            z_u: copy(res.data.mult_x_U, n),
            lambda: copy(res.data.mult_g, m),
            x,
            g,
        }
    }
}

/// # Safety
/// `ptr` must be null or valid for writing `len` f64s.
unsafe fn fill_nan(ptr: *mut f64, len: usize) {
    if !ptr.is_null() {
        for i in 0..len {
            // SAFETY: in bounds by the function contract.
            unsafe { ptr.add(i).write(f64::NAN) };
        }
    }
}

impl Drop for Handle {
    fn drop(&mut self) {
        // Freeing destroys the MUMPS instance, which must not race a solve on another thread.
        let _guard = super::acquire_for_drop();
        // SAFETY: `ptr` came from `cnlp_create_problem`, is freed exactly once, here.
        unsafe { sys::cnlp_free_problem(self.ptr.as_ptr()) };
    }
}

// ---------------------------------------------------------------------------------------------
// Trampolines

/// # Safety
/// `user` must be the `SolveState` pointer passed to `cnlp_solve`/`cnlp_init_solution`.
unsafe fn state_mut<'s>(user: *mut c_void) -> &'s mut SolveState<'s> {
    // SAFETY: by the function contract the pointer is valid, aligned and uniquely borrowed by
    // this callback for its duration (Ipopt calls callbacks sequentially).
    unsafe { &mut *user.cast::<SolveState<'s>>() }
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "<non-string panic payload>".to_string()
    }
}

/// Runs `f` unless the solve is already broken; maps Ok(true) → 1, Ok(false) → 0 (invalid
/// point), Err(msg) → contract error, panic → recorded panic.
fn guarded(
    state: &mut SolveState<'_>,
    f: impl FnOnce(&mut SolveState<'_>) -> std::result::Result<bool, String>,
) -> sys::CNLP_Bool {
    if state.broken() {
        return 0;
    }
    match catch_unwind(AssertUnwindSafe(|| f(&mut *state))) {
        Ok(Ok(true)) => 1,
        Ok(Ok(false)) => {
            state.eval_failures += 1;
            0
        }
        Ok(Err(msg)) => {
            state.contract = Some(msg);
            0
        }
        Err(payload) => {
            state.panic = Some(panic_message(&*payload));
            0
        }
    }
}

fn check_len(what: &str, got: i32, expected: usize) -> std::result::Result<usize, String> {
    match usize::try_from(got) {
        Ok(v) if v == expected => Ok(v),
        _ => Err(format!(
            "{what}: Ipopt passed size {got}, expected {expected}"
        )),
    }
}

/// # Safety
/// `ptr` must be null or valid for reading `len` f64s for `'a`.
unsafe fn input<'a>(
    what: &str,
    ptr: *const f64,
    len: usize,
) -> std::result::Result<&'a [f64], String> {
    if len == 0 {
        return Ok(&[]);
    }
    if ptr.is_null() {
        return Err(format!("{what}: null input buffer of length {len}"));
    }
    // SAFETY: non-null and valid for `len` reads by the function contract.
    Ok(unsafe { std::slice::from_raw_parts(ptr, len) })
}

/// Zero-fills an output buffer and returns it as a slice.
///
/// # Safety
/// `ptr` must be null or valid for writing `len` f64s for `'a`, and not aliased meanwhile.
unsafe fn output<'a>(
    what: &str,
    ptr: *mut f64,
    len: usize,
) -> std::result::Result<&'a mut [f64], String> {
    if len == 0 {
        return Ok(&mut []);
    }
    if ptr.is_null() {
        return Err(format!("{what}: null output buffer of length {len}"));
    }
    // SAFETY: valid for `len` writes by the contract; zeroing first makes every element
    // initialised before the slice exists.
    unsafe {
        ptr.write_bytes(0, len);
        Ok(std::slice::from_raw_parts_mut(ptr, len))
    }
}

/// Writes the cached index pattern into Ipopt's structure buffers.
///
/// # Safety
/// `rows`/`cols` must be null or valid for writing `nele` i32s.
unsafe fn write_structure(
    what: &str,
    nele: i32,
    src_rows: &[i32],
    src_cols: &[i32],
    rows: *mut i32,
    cols: *mut i32,
) -> std::result::Result<bool, String> {
    let len = check_len(what, nele, src_rows.len())?;
    if len == 0 {
        return Ok(true);
    }
    if rows.is_null() || cols.is_null() {
        return Err(format!("{what}: null structure buffer"));
    }
    // SAFETY: both destinations hold `len` = nele i32s (contract) and cannot overlap our Vecs.
    unsafe {
        std::ptr::copy_nonoverlapping(src_rows.as_ptr(), rows, len);
        std::ptr::copy_nonoverlapping(src_cols.as_ptr(), cols, len);
    }
    Ok(true)
}

unsafe extern "C" fn sizes_cb(
    n: *mut sys::CNLP_Index,
    m: *mut sys::CNLP_Index,
    nnz_jac_g: *mut sys::CNLP_Index,
    nnz_h_lag: *mut sys::CNLP_Index,
    user: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    // SAFETY: `user` is the SolveState (module contract).
    let state = unsafe { state_mut(user) };
    guarded(state, |s| {
        if n.is_null() || m.is_null() || nnz_jac_g.is_null() || nnz_h_lag.is_null() {
            return Err("sizes: null output pointer".into());
        }
        let d = s.data;
        // Sizes were checked to fit in i32 before the solve.
        // SAFETY: the four pointers are non-null out-parameters of get_nlp_info.
        unsafe {
            *n = d.n as i32;
            *m = d.m as i32;
            *nnz_jac_g = d.jac_rows.len() as i32;
            *nnz_h_lag = d.hess_rows.len() as i32;
        }
        Ok(true)
    })
}

unsafe extern "C" fn init_cb(
    n: sys::CNLP_Index,
    init_x: sys::CNLP_Bool,
    x: *mut sys::CNLP_Number,
    init_z: sys::CNLP_Bool,
    z_l: *mut sys::CNLP_Number,
    z_u: *mut sys::CNLP_Number,
    m: sys::CNLP_Index,
    init_lambda: sys::CNLP_Bool,
    lambda: *mut sys::CNLP_Number,
    user: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    // SAFETY: `user` is the SolveState (module contract).
    let state = unsafe { state_mut(user) };
    guarded(state, |s| {
        let d = s.data;
        let n = check_len("init: n", n, d.n)?;
        let m = check_len("init: m", m, d.m)?;
        // Ipopt passes buffers of n (x, z_L, z_U) and m (lambda) entries when the matching
        // init flag is set; n and m were checked above.
        if init_x != 0 {
            // SAFETY: x holds n entries (see above).
            unsafe { output("init: x", x, n) }?.copy_from_slice(&d.x0);
        }
        if init_z != 0 {
            // SAFETY: z_L holds n entries (see above).
            unsafe { output("init: z_L", z_l, n) }?.copy_from_slice(&d.z_l0);
            // SAFETY: z_U holds n entries, distinct from z_L.
            unsafe { output("init: z_U", z_u, n) }?.copy_from_slice(&d.z_u0);
        }
        if init_lambda != 0 {
            // SAFETY: lambda holds m entries (see above).
            unsafe { output("init: lambda", lambda, m) }?.copy_from_slice(&d.lambda0);
        }
        Ok(true)
    })
}

unsafe extern "C" fn bounds_cb(
    n: sys::CNLP_Index,
    x_l: *mut sys::CNLP_Number,
    x_u: *mut sys::CNLP_Number,
    m: sys::CNLP_Index,
    g_l: *mut sys::CNLP_Number,
    g_u: *mut sys::CNLP_Number,
    user: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    // SAFETY: `user` is the SolveState (module contract).
    let state = unsafe { state_mut(user) };
    guarded(state, |s| {
        let d = s.data;
        let n = check_len("bounds: n", n, d.n)?;
        let m = check_len("bounds: m", m, d.m)?;
        // SAFETY: get_bounds_info passes four distinct buffers of n, n, m, m entries.
        unsafe {
            output("bounds: x_l", x_l, n)?.copy_from_slice(&d.x_l);
            output("bounds: x_u", x_u, n)?.copy_from_slice(&d.x_u);
            output("bounds: g_l", g_l, m)?.copy_from_slice(&d.g_l);
            output("bounds: g_u", g_u, m)?.copy_from_slice(&d.g_u);
        }
        Ok(true)
    })
}

unsafe extern "C" fn eval_f_cb(
    n: sys::CNLP_Index,
    x: *const sys::CNLP_Number,
    _new_x: sys::CNLP_Bool,
    obj_value: *mut sys::CNLP_Number,
    user: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    // SAFETY: `user` is the SolveState (module contract).
    let state = unsafe { state_mut(user) };
    guarded(state, |s| {
        let n = check_len("eval_f: n", n, s.data.n)?;
        // SAFETY: eval_f passes x with n entries (n checked above).
        let x = unsafe { input("eval_f: x", x, n) }?;
        if obj_value.is_null() {
            return Err("eval_f: null obj_value".into());
        }
        match s.nlp.objective(x) {
            Some(f) if f.is_finite() => {
                // SAFETY: non-null out-parameter (Ipopt passes a reference).
                unsafe { obj_value.write(f) };
                Ok(true)
            }
            _ => Ok(false),
        }
    })
}

unsafe extern "C" fn eval_grad_f_cb(
    n: sys::CNLP_Index,
    x: *const sys::CNLP_Number,
    _new_x: sys::CNLP_Bool,
    grad_f: *mut sys::CNLP_Number,
    user: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    // SAFETY: `user` is the SolveState (module contract).
    let state = unsafe { state_mut(user) };
    guarded(state, |s| {
        let n = check_len("eval_grad_f: n", n, s.data.n)?;
        // SAFETY: x and grad_f are distinct buffers of n entries (n checked above).
        let (x, g) = unsafe {
            (
                input("eval_grad_f: x", x, n)?,
                output("eval_grad_f: grad", grad_f, n)?,
            )
        };
        Ok(s.nlp.gradient(x, g))
    })
}

unsafe extern "C" fn eval_g_cb(
    n: sys::CNLP_Index,
    x: *const sys::CNLP_Number,
    _new_x: sys::CNLP_Bool,
    m: sys::CNLP_Index,
    g: *mut sys::CNLP_Number,
    user: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    // SAFETY: `user` is the SolveState (module contract).
    let state = unsafe { state_mut(user) };
    guarded(state, |s| {
        let n = check_len("eval_g: n", n, s.data.n)?;
        let m = check_len("eval_g: m", m, s.data.m)?;
        // SAFETY: x has n and g has m entries (checked above); distinct buffers.
        let (x, c) = unsafe { (input("eval_g: x", x, n)?, output("eval_g: g", g, m)?) };
        Ok(s.nlp.constraints(x, c))
    })
}

unsafe extern "C" fn eval_jac_g_cb(
    n: sys::CNLP_Index,
    x: *const sys::CNLP_Number,
    _new_x: sys::CNLP_Bool,
    m: sys::CNLP_Index,
    nele_jac: sys::CNLP_Index,
    i_row: *mut sys::CNLP_Index,
    j_col: *mut sys::CNLP_Index,
    values: *mut sys::CNLP_Number,
    user: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    // SAFETY: `user` is the SolveState (module contract).
    let state = unsafe { state_mut(user) };
    guarded(state, |s| {
        let d = s.data;
        check_len("eval_jac_g: n", n, d.n)?;
        check_len("eval_jac_g: m", m, d.m)?;
        if values.is_null() {
            // SAFETY: structure request: iRow/jCol hold nele_jac entries (checked inside).
            return unsafe {
                write_structure(
                    "eval_jac_g: nele_jac",
                    nele_jac,
                    &d.jac_rows,
                    &d.jac_cols,
                    i_row,
                    j_col,
                )
            };
        }
        let nnz = check_len("eval_jac_g: nele_jac", nele_jac, d.jac_rows.len())?;
        // SAFETY: x has n entries (Ipopt passes the current iterate with value requests);
        // values has nele_jac = nnz entries (checked above).
        let (x, v) = unsafe {
            (
                input("eval_jac_g: x", x, d.n)?,
                output("eval_jac_g: values", values, nnz)?,
            )
        };
        Ok(s.nlp.jacobian_values(x, v))
    })
}

unsafe extern "C" fn eval_h_cb(
    n: sys::CNLP_Index,
    x: *const sys::CNLP_Number,
    _new_x: sys::CNLP_Bool,
    obj_factor: sys::CNLP_Number,
    m: sys::CNLP_Index,
    lambda: *const sys::CNLP_Number,
    _new_lambda: sys::CNLP_Bool,
    nele_hess: sys::CNLP_Index,
    i_row: *mut sys::CNLP_Index,
    j_col: *mut sys::CNLP_Index,
    values: *mut sys::CNLP_Number,
    user: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    // SAFETY: `user` is the SolveState (module contract).
    let state = unsafe { state_mut(user) };
    guarded(state, |s| {
        let d = s.data;
        check_len("eval_h: n", n, d.n)?;
        check_len("eval_h: m", m, d.m)?;
        if values.is_null() {
            // SAFETY: structure request: iRow/jCol hold nele_hess entries (checked inside).
            return unsafe {
                write_structure(
                    "eval_h: nele_hess",
                    nele_hess,
                    &d.hess_rows,
                    &d.hess_cols,
                    i_row,
                    j_col,
                )
            };
        }
        let nnz = check_len("eval_h: nele_hess", nele_hess, d.hess_rows.len())?;
        // SAFETY: x has n and lambda m entries; values has nele_hess = nnz entries (checked).
        let (x, l, v) = unsafe {
            (
                input("eval_h: x", x, d.n)?,
                input("eval_h: lambda", lambda, d.m)?,
                output("eval_h: values", values, nnz)?,
            )
        };
        Ok(s.nlp.hessian_values(x, obj_factor, l, v))
    })
}

unsafe extern "C" fn intermediate_cb(
    alg_mod: sys::CNLP_AlgorithmMode,
    iter_count: sys::CNLP_Index,
    obj_value: sys::CNLP_Number,
    inf_pr: sys::CNLP_Number,
    inf_du: sys::CNLP_Number,
    mu: sys::CNLP_Number,
    d_norm: sys::CNLP_Number,
    regularization_size: sys::CNLP_Number,
    alpha_du: sys::CNLP_Number,
    alpha_pr: sys::CNLP_Number,
    ls_trials: sys::CNLP_Index,
    user: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    // SAFETY: `user` is the SolveState (module contract).
    let state = unsafe { state_mut(user) };
    if state.broken() {
        return 0; // asks Ipopt to stop: the error is reported after the solve
    }
    if crate::stop::requested() {
        return 0; // the caller's stop flag (see `crate::stop`): User_Requested_Stop
    }
    state.reached_iterations = true;
    state.iterations = usize::try_from(iter_count).unwrap_or(0);
    let info = IterInfo {
        iter: state.iterations,
        restoration: alg_mod == sys::CNLP_AlgorithmMode_CNLP_RESTORATION_PHASE_MODE,
        obj: obj_value,
        inf_pr,
        inf_du,
        mu,
        d_norm,
        regularization_size,
        alpha_du,
        alpha_pr,
        ls_trials: usize::try_from(ls_trials).unwrap_or(0),
    };
    let Some(cb) = state.callback.as_mut() else {
        return 1;
    };
    match catch_unwind(AssertUnwindSafe(|| cb(&info))) {
        Ok(go_on) => go_on as sys::CNLP_Bool,
        Err(payload) => {
            state.panic = Some(panic_message(&*payload));
            0
        }
    }
}
