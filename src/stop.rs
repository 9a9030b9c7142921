//! Stopping on request: the flag a caller sets (Ctrl-C, Python's `KeyboardInterrupt`, a job's
//! stop) is seen inside long computations, between Newton iterations and Ipopt iterations,
//! not only between solves.
//!
//! A run that owns a stop flag makes it visible to everything it calls on the same thread
//! with [`watching`]. The solvers deep below ask [`requested`] (or [`check`]) once per
//! iteration and return [`Error::Interrupted`]. A run that sees that error keeps what it had
//! finished and reports itself stopped; nothing solved while the flag was set is recorded,
//! since an interrupted solve is not an answer.
//!
//! Watching is per thread: a worker thread watches the flag of the run that started it.
//! Flags nest (a run inside a run watches both).
//!
//! ```
//! use std::sync::atomic::{AtomicBool, Ordering};
//! let stop = AtomicBool::new(false);
//! softreach::stop::watching(&stop, || {
//!     assert!(!softreach::stop::requested());
//!     stop.store(true, Ordering::Relaxed);
//!     assert!(softreach::stop::check().is_err());
//! });
//! assert!(!softreach::stop::requested()); // no longer watched
//! ```

use crate::{Error, Result};
use std::cell::RefCell;
use std::sync::atomic::{AtomicBool, Ordering};

/// How often a thread that waits for worker threads (the threaded sweep's recording thread,
/// the forward method's waiting thread) looks at the flags it watches and passes a stop on.
pub(crate) const POLL: std::time::Duration = std::time::Duration::from_millis(50);

thread_local! {
    /// The flags this thread watches, innermost last. Each pointer is valid while the
    /// [`watching`] call that pushed it runs (it pops it before returning, also on panic).
    static WATCHED: RefCell<Vec<*const AtomicBool>> = const { RefCell::new(Vec::new()) };
}

/// Run `f` with `flag` watched on this thread: inside it, [`requested`] is true once `flag`
/// (or any flag watched further out) is set.
pub fn watching<R>(flag: &AtomicBool, f: impl FnOnce() -> R) -> R {
    struct Pop;
    impl Drop for Pop {
        fn drop(&mut self) {
            WATCHED.with(|w| {
                w.borrow_mut().pop();
            });
        }
    }
    WATCHED.with(|w| w.borrow_mut().push(flag as *const AtomicBool));
    let _pop = Pop;
    f()
}

/// True when a flag watched on this thread is set.
// The one use of unsafe code outside `nlp::ipopt`: the registry holds borrowed flags of any
// lifetime, which safe code can store only as `'static` references or shared pointers, and
// every caller (the CLI's static flag, Python's per-call flag, a run's own halt flag) would
// then have to allocate its flag behind an `Arc`.
#[allow(unsafe_code)]
pub fn requested() -> bool {
    WATCHED.with(|w| {
        w.borrow().iter().any(|&p| {
            // SAFETY: `p` was pushed by a `watching` call still on this thread's stack (it
            // pops its pointer when it returns or unwinds), so the flag it borrows is alive.
            unsafe { &*p }.load(Ordering::Relaxed)
        })
    })
}

/// `Err(Error::Interrupted)` when a watched flag is set.
pub fn check() -> Result<()> {
    if requested() {
        Err(Error::Interrupted)
    } else {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_nest_and_end_with_their_scope() {
        let outer = AtomicBool::new(false);
        let inner = AtomicBool::new(false);
        assert!(!requested());
        watching(&outer, || {
            watching(&inner, || {
                assert!(!requested());
                outer.store(true, Ordering::Relaxed);
                assert!(requested(), "an outer flag is seen inside");
            });
            outer.store(false, Ordering::Relaxed);
            inner.store(true, Ordering::Relaxed);
            assert!(!requested(), "the inner flag is no longer watched");
        });
        outer.store(true, Ordering::Relaxed);
        assert!(!requested());
    }

    #[test]
    fn other_threads_do_not_see_the_flag() {
        let stop = AtomicBool::new(true);
        watching(&stop, || {
            assert!(requested());
            std::thread::scope(|s| {
                s.spawn(|| assert!(!requested())).join().unwrap();
            });
        });
    }

    #[test]
    fn a_panic_inside_pops_the_flag() {
        let stop = AtomicBool::new(true);
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            watching(&stop, || panic!("inside"));
        }));
        assert!(r.is_err());
        assert!(!requested());
    }
}
