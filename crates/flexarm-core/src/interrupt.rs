//! Cooperative cancellation of long runs (Ctrl-C from the Python front end).
//!
//! A [`CancelToken`] is a shared flag. Work runs *inside* a token with
//! [`CancelToken::scope`]; long loops ask [`requested`] once per integrator step and
//! once per optimiser iteration and stop early (status `Interrupted`, stop reason
//! `interrupted`) with what they have. The token of the running thread is
//! thread-local, so concurrent calls from different threads are cancelled
//! independently; [`inherit`] carries it into rayon workers. A token made while
//! another one is in scope is its child: cancelling the outer call cancels nested
//! calls too (e.g. a Python cost function that itself runs simulations).

use std::cell::RefCell;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// A cancellation flag, cheap to clone (clones share the flag).
#[derive(Debug, Clone, Default)]
pub struct CancelToken {
    flag: Arc<AtomicBool>,
    parent: Option<Box<CancelToken>>,
}

thread_local! {
    static CURRENT: RefCell<Option<CancelToken>> = const { RefCell::new(None) };
}

impl CancelToken {
    /// A fresh token, child of the token in scope on this thread (if any).
    pub fn new() -> Self {
        CancelToken { flag: Arc::default(), parent: current().map(Box::new) }
    }

    /// Asks every run inside this token (and its children) to stop.
    pub fn cancel(&self) {
        self.flag.store(true, Ordering::Relaxed);
    }

    /// True once this token or one of its ancestors was cancelled.
    pub fn is_cancelled(&self) -> bool {
        self.flag.load(Ordering::Relaxed) || self.parent.as_ref().is_some_and(|p| p.is_cancelled())
    }

    /// Runs `f` with this token in scope on the current thread (restoring the previous one).
    pub fn scope<R>(&self, f: impl FnOnce() -> R) -> R {
        let prev = CURRENT.with(|c| c.replace(Some(self.clone())));
        struct Restore(Option<CancelToken>);
        impl Drop for Restore {
            fn drop(&mut self) {
                CURRENT.with(|c| *c.borrow_mut() = self.0.take());
            }
        }
        let _restore = Restore(prev);
        f()
    }
}

/// The token in scope on this thread.
pub fn current() -> Option<CancelToken> {
    CURRENT.with(|c| c.borrow().clone())
}

/// True when the token in scope on this thread was cancelled (false without one).
pub fn requested() -> bool {
    CURRENT.with(|c| c.borrow().as_ref().is_some_and(CancelToken::is_cancelled))
}

/// Wraps `f` so that it runs inside the caller's token on whatever thread calls it
/// (for rayon closures): `items.par_iter().map(inherit(|x| work(x)))`.
pub fn inherit<T, R>(f: impl Fn(T) -> R + Sync) -> impl Fn(T) -> R + Sync {
    let token = current();
    move |x| match &token {
        Some(t) => t.scope(|| f(x)),
        None => f(x),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rayon::prelude::*;

    #[test]
    fn scope_nesting_and_inheritance() {
        assert!(!requested());
        let outer = CancelToken::new();
        outer.scope(|| {
            let inner = CancelToken::new();
            assert!(!inner.is_cancelled());
            outer.cancel();
            // The child sees its parent's cancellation; rayon workers see the token.
            assert!(inner.is_cancelled());
            let seen: Vec<bool> = (0..64).into_par_iter().map(inherit(|_| requested())).collect();
            assert!(seen.iter().all(|&s| s));
        });
        // Out of scope again; an unrelated token is unaffected.
        assert!(!requested());
        assert!(!CancelToken::new().is_cancelled());
    }
}
