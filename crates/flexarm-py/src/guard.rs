//! How long calls run from Python: interruptible by Ctrl-C, and refused before
//! allocating when their sizes cannot be served.
//!
//! [`run`] executes the work on a helper thread inside a fresh
//! [`CancelToken`](flexarm_core::interrupt::CancelToken) while the calling thread
//! waits with the GIL released and takes it every [`POLL`] only to call
//! `py.check_signals()`. When that raises (KeyboardInterrupt from Ctrl-C), the token is
//! cancelled, the core stops at its next integrator step or optimiser iteration, and the
//! caller gets the partial outcome together with the exception to raise (see
//! [`attach_partial`]). Python callbacks made by the work (cost functions, per-iteration
//! callbacks) run on the helper thread, where Python never delivers signals.

use std::sync::mpsc::{channel, RecvTimeoutError};
use std::time::Duration;

use flexarm_core::interrupt::{self, CancelToken};
use flexarm_core::FlexError;
use pyo3::prelude::*;

/// Interval of the signal checks (well inside the 0.5 s interrupt latency goal).
pub(crate) const POLL: Duration = Duration::from_millis(20);

/// Largest `threads` accepted (a rayon pool of 1e5 threads does not come up).
pub(crate) const MAX_THREADS: usize = 1024;

/// Largest number of output samples of one open-loop run: the scenario grid's limit.
pub(crate) const MAX_OUTPUT_SAMPLES: usize = flexarm_core::scenario::MAX_OUTPUT_INTERVALS as usize + 1;

/// Runs `work` interruptibly (see the module doc). Returns its outcome and, if a
/// signal handler raised meanwhile, that exception.
pub(crate) fn run<R: Send>(py: Python<'_>, work: impl FnOnce() -> R + Send) -> (R, Option<PyErr>) {
    let token = CancelToken::new();
    let (done_tx, done_rx) = channel::<()>();
    std::thread::scope(|s| {
        let inner = token.clone();
        let handle = s.spawn(move || {
            // The helper attaches to the interpreter once and detaches for the work:
            // its thread state then persists, so a Python callback of the work (a
            // controller sampled every millisecond, a cost function) re-takes the GIL
            // instead of creating and destroying a thread state per call.
            let r = Python::attach(|py| py.detach(|| inner.scope(work)));
            let _ = done_tx.send(());
            r
        });
        let mut raised = None;
        let mut rx = done_rx;
        loop {
            let (back, waited) = py.detach(move || {
                let w = rx.recv_timeout(POLL);
                (rx, w)
            });
            rx = back;
            // Timeout = still running; Ok or Disconnected (the worker panicked) = finished.
            if !matches!(waited, Err(RecvTimeoutError::Timeout)) {
                break;
            }
            if raised.is_none() {
                if let Err(e) = py.check_signals() {
                    token.cancel();
                    raised = Some(e);
                }
            }
        }
        match handle.join() {
            Ok(r) => (r, raised),
            Err(panic) => std::panic::resume_unwind(panic),
        }
    })
}

/// `err` with `partial` set as its `partial` attribute (the partial result of an
/// interrupted call; the Python front end converts it).
pub(crate) fn attach_partial<'py, T>(py: Python<'py>, err: PyErr, partial: Bound<'py, T>) -> PyErr {
    let partial = partial.into_any();
    let _ = err.value(py).setattr("partial", partial);
    err
}

/// Checks `threads` (None = all cores) against 1..=[`MAX_THREADS`].
pub(crate) fn check_threads(threads: Option<usize>) -> Result<(), FlexError> {
    match threads {
        Some(t) if !(1..=MAX_THREADS).contains(&t) => {
            Err(FlexError::param("threads", t, format!("must be between 1 and {MAX_THREADS} (or None = all cores)")))
        }
        _ => Ok(()),
    }
}

/// Runs `f` on a rayon pool of `threads` threads (None = the global pool).
pub(crate) fn with_threads<R: Send>(threads: Option<usize>, f: impl FnOnce() -> R + Send) -> Result<R, FlexError> {
    check_threads(threads)?;
    let Some(t) = threads else { return Ok(f()) };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(t)
        .build()
        .map_err(|e| FlexError::param("threads", t, format!("could not build a thread pool: {e}")))?;
    // The pool's threads run inside the caller's cancellation token.
    let token = interrupt::current();
    Ok(pool.install(move || match token {
        Some(tok) => tok.scope(f),
        None => f(),
    }))
}

/// Checks the number of output samples of one run against [`MAX_OUTPUT_SAMPLES`].
pub(crate) fn check_samples(field: &str, value: impl std::fmt::Display, samples: f64) -> Result<(), FlexError> {
    if (1.0..=MAX_OUTPUT_SAMPLES as f64).contains(&samples) {
        Ok(())
    } else {
        Err(FlexError::param(
            field,
            value,
            format!("must give between 1 and {MAX_OUTPUT_SAMPLES} output samples (this gives {samples:.3e})"),
        ))
    }
}
