//! `softreach._native`: the Python extension over the softreach library. The Python package
//! (`python/softreach/`) wraps these classes in documented, typed ones; users import
//! `softreach`, not this module.
//!
//! Three rules hold for every function here:
//! - the GIL is released while the library computes ([`interruptible`]), and Ctrl-C (SIGINT)
//!   sets the library's stop flag; the run ends with its finished work saved, then
//!   `KeyboardInterrupt` is raised;
//! - library errors become Python exceptions with the CLI's message ([`to_py`]): scenario and
//!   mesh errors `ScenarioError` (a `ValueError`), bad arguments `ValueError`, files `OSError`,
//!   solver failures and internal errors (a broken invariant, i.e. a bug) `SolverError` (a
//!   `RuntimeError`);
//! - a panic inside the library is caught and raised as `SolverError`, never unwound into
//!   Python.

use pyo3::prelude::*;
use std::panic::AssertUnwindSafe;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Duration;

mod arrays;
mod boundary;
mod scenario;

pyo3::create_exception!(
    softreach,
    ScenarioError,
    pyo3::exceptions::PyValueError,
    "A scenario or mesh file is malformed or a value in it is out of range; the message names \
     the file, line, column and field as the CLI does."
);
pyo3::create_exception!(
    softreach,
    SolverError,
    pyo3::exceptions::PyRuntimeError,
    "A computation failed: no equilibrium, an optimizer or linear-solver failure, or an internal \
     error (a bug in softreach; the message asks to report it)."
);
pyo3::create_exception!(
    softreach,
    EquilibriumError,
    SolverError,
    "The static equilibrium solver did not converge (`iterations` and `residual` are in the \
     message)."
);

/// A library error as the Python exception a user expects, with the CLI's message.
pub(crate) fn to_py(e: softreach::Error) -> PyErr {
    use softreach::Error as E;
    let msg = e.to_string();
    match &e {
        E::Scenario { .. } | E::MeshParse { .. } | E::Mesh { .. } => ScenarioError::new_err(msg),
        E::Usage(_) | E::InvalidArgument(_) => pyo3::exceptions::PyValueError::new_err(msg),
        E::Io { source, .. } => match source.kind() {
            std::io::ErrorKind::NotFound => pyo3::exceptions::PyFileNotFoundError::new_err(msg),
            std::io::ErrorKind::PermissionDenied => {
                pyo3::exceptions::PyPermissionError::new_err(msg)
            }
            _ => pyo3::exceptions::PyOSError::new_err(msg),
        },
        E::NotConverged { .. } => EquilibriumError::new_err(msg),
        E::Interrupted => pyo3::exceptions::PyKeyboardInterrupt::new_err(msg),
        _ => SolverError::new_err(msg),
    }
}

/// How often the waiting thread looks for a pending Ctrl-C.
const SIGNAL_POLL: Duration = Duration::from_millis(50);

/// Run `work` with the GIL released, on a helper thread, while this thread watches for signals:
/// on Ctrl-C (any pending exception from `check_signals`) the stop flag handed to `work` is
/// set, `work` is left to finish (it saves what is done), and the exception is returned beside
/// its result. A panic in `work` becomes a `SolverError`.
pub(crate) fn interruptible<R: Send>(
    py: Python<'_>,
    work: impl FnOnce(&AtomicBool) -> softreach::Result<R> + Send,
) -> PyResult<(R, Option<PyErr>)> {
    let stop = AtomicBool::new(false);
    let (outcome, signal) = py.detach(|| {
        std::thread::scope(|scope| {
            let (tx, rx) = mpsc::channel::<()>();
            let stop = &stop;
            let worker = std::thread::Builder::new()
                .name("softreach".into())
                // The main thread's size: the library was written for it.
                .stack_size(8 << 20)
                .spawn_scoped(scope, move || {
                    // Watched, so that a Ctrl-C also ends a single long solve between iterations.
                    let r = std::panic::catch_unwind(AssertUnwindSafe(|| {
                        softreach::stop::watching(stop, || work(stop))
                    }));
                    let _ = tx.send(());
                    r
                })
                .map_err(|e| SolverError::new_err(format!("cannot start a thread: {e}")));
            let worker = match worker {
                Ok(w) => w,
                Err(e) => return (Err(e), None),
            };
            let mut signal = None;
            loop {
                match rx.recv_timeout(SIGNAL_POLL) {
                    Ok(()) | Err(mpsc::RecvTimeoutError::Disconnected) => break,
                    Err(mpsc::RecvTimeoutError::Timeout) => {
                        if signal.is_none()
                            && let Err(e) = Python::attach(|py| py.check_signals())
                        {
                            stop.store(true, Ordering::SeqCst);
                            signal = Some(e);
                        }
                    }
                }
            }
            let r = match worker.join() {
                Ok(Ok(r)) => r.map_err(to_py),
                Ok(Err(panic)) | Err(panic) => Err(SolverError::new_err(format!(
                    "internal error in softreach (please report it): {}",
                    panic_message(&panic)
                ))),
            };
            (r, signal)
        })
    });
    match (outcome, signal) {
        // Interrupted before anything could be kept: the interrupt is what the user asked for.
        (Err(_), Some(sig)) => Err(sig),
        (Err(e), None) => Err(e),
        (Ok(r), sig) => Ok((r, sig)),
    }
}

/// Run `work` as [`interruptible`] and raise the interrupt (after `work` finished) if one came.
pub(crate) fn uninterrupted<R: Send>(
    py: Python<'_>,
    work: impl FnOnce(&AtomicBool) -> softreach::Result<R> + Send,
) -> PyResult<R> {
    match interruptible(py, work)? {
        (_, Some(sig)) => Err(sig),
        (r, None) => Ok(r),
    }
}

fn panic_message(p: &Box<dyn std::any::Any + Send>) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic without message".into())
}

/// Whether the full-space solver's KKT systems reach softreach's structured solver in this
/// process (otherwise MUMPS factorizes them all: same results, slower).
#[pyfunction]
fn structured_kkt_active() -> bool {
    softreach::nlp::ipopt::kkt::active()
}

/// The softreach library version this extension was built from, Ipopt's, and the model
/// revision (`softreach::MODEL_REVISION`).
#[pyfunction]
fn versions() -> (String, String, u32) {
    (
        env!("CARGO_PKG_VERSION").to_string(),
        softreach::nlp::ipopt::ipopt_version(),
        softreach::MODEL_REVISION,
    )
}

/// The number of cores (the default thread count).
#[pyfunction]
fn cores() -> usize {
    softreach::cores()
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("ScenarioError", py.get_type::<ScenarioError>())?;
    m.add("SolverError", py.get_type::<SolverError>())?;
    m.add("EquilibriumError", py.get_type::<EquilibriumError>())?;
    m.add_class::<scenario::NativeScenario>()?;
    m.add_class::<boundary::NativeBoundary>()?;
    m.add_function(wrap_pyfunction!(boundary::read_boundary, m)?)?;
    m.add_function(wrap_pyfunction!(boundary::compare, m)?)?;
    m.add_function(wrap_pyfunction!(boundary::verify, m)?)?;
    m.add_function(wrap_pyfunction!(structured_kkt_active, m)?)?;
    m.add_function(wrap_pyfunction!(versions, m)?)?;
    m.add_function(wrap_pyfunction!(cores, m)?)?;
    Ok(())
}
