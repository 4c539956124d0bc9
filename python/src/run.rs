//! Running long work off the interpreter: on a thread pool of the requested size, with
//! the GIL released, stoppable by Ctrl-C, and with a panic turned into an exception.
//!
//! Python runs its SIGINT handler only on the main thread and only when something asks
//! (`PyErr_CheckSignals`). So the calling thread does not do the work itself: it hands
//! it to the pool and waits for it in slices of [`POLL`], checking signals between
//! slices. When a check raises (Ctrl-C gives `KeyboardInterrupt`), it sets the work's
//! cancel flag and waits for the work to stop. The work stops at its next checkpoint:
//! the binding's own loops test the flag per item, and the library's long calls are
//! given a progress callback that unwinds with a private marker once the flag is set
//! (`resume_unwind`, which runs no panic hook and prints nothing). Either way the result
//! is discarded and the `KeyboardInterrupt` is raised. Files are written atomically by
//! the library, so an interrupted call leaves none half-written.

use crate::errors::{Error, Kind};
use pyo3::prelude::*;
use std::collections::HashMap;
use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{mpsc, Arc, Mutex};
use std::time::Duration;

/// How often the waiting thread checks for signals.
const POLL: Duration = Duration::from_millis(50);

/// The payload of the unwind that stops cancelled work.
struct Cancelled;

/// A cancel flag that the work polls.
pub struct Cancel(AtomicBool);

impl Cancel {
    pub fn flag(&self) -> &AtomicBool {
        &self.0
    }

    /// A progress callback for the library: stops the work once cancelled.
    pub fn checkpoint(&self, _done: u64, _total: u64) {
        if self.0.load(Ordering::Relaxed) {
            resume_unwind(Box::new(Cancelled));
        }
    }
}

/// Threads of the module's default pool; 0: one per core.
static DEFAULT_THREADS: AtomicUsize = AtomicUsize::new(0);

/// The module setting `penumbra.set_threads(n)` (0: one per core).
pub fn set_default_threads(n: usize) {
    DEFAULT_THREADS.store(n, Ordering::Relaxed);
}

/// The threads a call with `threads=None` uses.
pub fn default_threads() -> usize {
    match DEFAULT_THREADS.load(Ordering::Relaxed) {
        0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
        n => n,
    }
}

type Pools = (u32, HashMap<usize, Arc<rayon::ThreadPool>>);

/// One pool per thread count, built on first use and kept (building one costs more
/// than most calls). A process forked from one that had pools (Python's
/// `multiprocessing` on Linux) has none of their threads: it builds its own, and lets
/// the parent's copies leak rather than wait on threads that do not exist.
fn pool(threads: Option<usize>) -> Result<Arc<rayon::ThreadPool>, Error> {
    static POOLS: Mutex<Option<Pools>> = Mutex::new(None);
    let n = match threads {
        Some(0) => {
            return Err(Error::value(
                "threads must be at least 1 (or None for the module setting)",
            ))
        }
        Some(n) => n,
        None => default_threads(),
    };
    let mut pools = POOLS.lock().unwrap_or_else(|p| p.into_inner());
    let pid = std::process::id();
    if pools.as_ref().is_some_and(|(owner, _)| *owner != pid) {
        if let Some((_, inherited)) = pools.take() {
            std::mem::forget(inherited);
        }
    }
    let (_, pools) = pools.get_or_insert_with(|| (pid, HashMap::new()));
    if let Some(p) = pools.get(&n) {
        return Ok(p.clone());
    }
    let p = rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .thread_name(|i| format!("penumbra-{i}"))
        .build()
        .map_err(|e| Error::new(Kind::General, format!("cannot start {n} threads: {e}")))?;
    let p = Arc::new(p);
    pools.insert(n, p.clone());
    Ok(p)
}

/// The message of a panic's payload.
fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "a panic without a message".into()
    }
}

/// A panic as the exception it becomes.
pub fn internal(payload: &(dyn std::any::Any + Send)) -> PyErr {
    Error::new(
        Kind::Internal,
        format!(
            "internal error (a bug in penumbra; please report it with the input that caused it): {}",
            panic_message(payload)
        ),
    )
    .into()
}

/// Run `work` on the pool of `threads` threads with the GIL released, returning its
/// result, a `KeyboardInterrupt` (or whatever a signal handler raised) if interrupted,
/// or an `InternalError` if it panicked.
pub fn run<T, F>(py: Python<'_>, threads: Option<usize>, work: F) -> PyResult<T>
where
    T: Send,
    F: FnOnce(&Cancel) -> T + Send,
{
    let pool = pool(threads)?;
    let cancel = Cancel(AtomicBool::new(false));
    let (tx, rx) = mpsc::channel();
    let cancel_ref = &cancel;
    let mut interrupted: Option<PyErr> = None;
    let outcome = pool.in_place_scope(|scope| {
        scope.spawn(move |_| {
            let r = catch_unwind(AssertUnwindSafe(|| work(cancel_ref)));
            // The receiver outlives the scope: sending cannot fail.
            let _ = tx.send(r);
        });
        // A receiver is not `Sync`: it moves into each wait and back out.
        let mut rx = rx;
        loop {
            let (back, got) = py.detach(move || {
                let got = rx.recv_timeout(POLL);
                (rx, got)
            });
            rx = back;
            match got {
                Ok(r) => break r,
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    if interrupted.is_none() {
                        if let Err(e) = py.check_signals() {
                            cancel.0.store(true, Ordering::Relaxed);
                            interrupted = Some(e);
                        }
                    }
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    break Err(Box::new("the worker ended without an answer"));
                }
            }
        }
    });
    if let Some(e) = interrupted {
        return Err(e);
    }
    match outcome {
        Ok(v) => Ok(v),
        Err(payload) if payload.is::<Cancelled>() => {
            Err(pyo3::exceptions::PyKeyboardInterrupt::new_err(()))
        }
        Err(payload) => Err(internal(payload.as_ref())),
    }
}

/// Run short work with the GIL released on the calling thread (no pool hand-off, no
/// signal polling: for calls that take milliseconds), a panic turned into an exception.
pub fn detached<T, F>(py: Python<'_>, work: F) -> PyResult<T>
where
    T: Send,
    F: FnOnce() -> T + Send,
{
    py.detach(|| catch_unwind(AssertUnwindSafe(work)))
        .map_err(|payload| internal(payload.as_ref()))
}
