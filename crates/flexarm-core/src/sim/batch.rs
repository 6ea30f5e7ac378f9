//! Batches of independent jobs on the rayon pool, started in a chosen order.
//!
//! [`run_in_order`] is greedy list scheduling: every worker takes the next job of
//! `order` as soon as its previous one ends. With `order` by decreasing expected cost
//! this is Graham's LPT rule, whose makespan is at most (4/3 − 1/(3p)) times the optimum
//! on p workers; `rayon`'s recursive splitting of a `par_iter` instead hands each worker a
//! contiguous half, so a costly job near the end of a batch leaves the others idle.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// `job(i)` for every i of `order` (a permutation of 0..order.len()), started in that
/// order by the workers of the current rayon pool; results by index i. The caller's
/// cancel token is in scope in every job ([`crate::interrupt::inherit`]).
pub fn run_in_order<R: Send>(order: &[usize], job: impl Fn(usize) -> R + Sync) -> Vec<R> {
    let n = order.len();
    let slots: Vec<Mutex<Option<R>>> = (0..n).map(|_| Mutex::new(None)).collect();
    let next = AtomicUsize::new(0);
    let job = crate::interrupt::inherit(job);
    let worker = || {
        while let Some(&i) = order.get(next.fetch_add(1, Ordering::Relaxed)) {
            let r = job(i);
            *slots[i].lock().unwrap_or_else(|e| e.into_inner()) = Some(r);
        }
    };
    rayon::scope(|s| {
        for _ in 0..rayon::current_num_threads().min(n) {
            s.spawn(|_| worker());
        }
    });
    slots
        .into_iter()
        .map(|m| m.into_inner().unwrap_or_else(|e| e.into_inner()).expect("every index of `order` ran once"))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_by_index_and_start_order_followed() {
        let order = [3, 0, 4, 1, 2];
        let started = Mutex::new(Vec::new());
        let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let out = pool.install(|| {
            run_in_order(&order, |i| {
                started.lock().unwrap().push(i);
                10 * i
            })
        });
        assert_eq!(out, vec![0, 10, 20, 30, 40]);
        // One worker runs the jobs exactly in the given order.
        assert_eq!(*started.lock().unwrap(), order);
    }

    #[test]
    fn every_job_runs_once_on_several_workers() {
        let order: Vec<usize> = (0..64).rev().collect();
        let runs: Vec<AtomicUsize> = (0..64).map(|_| AtomicUsize::new(0)).collect();
        let pool = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap();
        let out = pool.install(|| {
            run_in_order(&order, |i| {
                runs[i].fetch_add(1, Ordering::Relaxed);
                i * i
            })
        });
        assert_eq!(out, (0..64).map(|i| i * i).collect::<Vec<_>>());
        assert!(runs.iter().all(|r| r.load(Ordering::Relaxed) == 1));
    }
}
