//! Worker threads that stay awake through a run.
//!
//! A step is a handful of parallel stages of tens of microseconds each on a small run (the
//! piling benchmark's 3,300 spheres: 250 µs a step in eight stages). Between two stages rayon's
//! idle workers go to sleep after a few dozen rounds of looking for work, and a sleeping virtual
//! CPU is woken through the hypervisor, which can take longer than the stage itself: on the
//! 2-vCPU machines of docs/performance.md, funnel-700 ran slower on two threads than on one.
//! MPI codes (LIGGGHTS, LAMMPS) poll instead of sleeping, as OpenMP's `OMP_WAIT_POLICY=active`
//! does; here each worker but the one running the step polls for rayon work until the run ends,
//! and runs any it finds at once. Where it finds none it yields its CPU to the operating system
//! rather than spinning, so a run sharing its cores with other work takes no time from it beyond
//! a system call. A run on more threads than cores asks for one poller fewer than the cores.
//!
//! The results do not depend on which thread runs what (every stage splits its work at fixed
//! places and sums in a fixed order), so this changes the speed of a run, not its bits.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Runs `f` on the current rayon worker with the pool's other workers, at most one fewer than
/// the cores, polling for work until it returns (or unwinds). Inside `ThreadPool::install`;
/// elsewhere it only runs `f`.
pub fn with_workers_awake<R>(f: impl FnOnce() -> R) -> R {
    if rayon::current_thread_index().is_none() {
        return f();
    }
    // Pollers beyond the cores would take them from the threads doing the work.
    let helpers = rayon::current_num_threads()
        .min(crate::cores())
        .saturating_sub(1);
    if helpers == 0 {
        return f();
    }
    let done = AtomicBool::new(false);
    let started = AtomicUsize::new(0);
    rayon::in_place_scope(|scope| {
        for _ in 0..helpers {
            scope.spawn(|_| {
                started.fetch_add(1, Ordering::AcqRel);
                while !done.load(Ordering::Acquire) {
                    if rayon::yield_now() != Some(rayon::Yield::Executed) {
                        std::thread::yield_now();
                    }
                }
            });
        }
        // Wait until the other workers hold the pollers, without looking for rayon work here:
        // this thread must not run a poller itself, which would wait for `f` below it forever.
        while started.load(Ordering::Acquire) < helpers {
            std::thread::yield_now();
        }
        // The pollers stop when `f` returns or unwinds.
        struct Stop<'a>(&'a AtomicBool);
        impl Drop for Stop<'_> {
            fn drop(&mut self) {
                self.0.store(true, Ordering::Release);
            }
        }
        let _stop = Stop(&done);
        f()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rayon::prelude::*;
    use std::sync::mpsc;
    use std::time::Duration;

    /// `f` on a pool of `threads` workers, or a failure after 60 s: pollers that never stop
    /// would hang the pool's scope, and a hang is not a failure.
    fn on_pool<R: Send + 'static>(threads: usize, f: impl FnOnce() -> R + Send + 'static) -> R {
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let _ = tx.send(pool.install(f));
        });
        rx.recv_timeout(Duration::from_secs(60))
            .expect("the run did not end: its pollers did not stop")
    }

    #[test]
    fn work_runs_and_the_pollers_stop() {
        let sum = on_pool(3, || {
            with_workers_awake(|| {
                (0..200)
                    .map(|_| (0..10_000u64).into_par_iter().sum::<u64>())
                    .sum::<u64>()
            })
        });
        assert_eq!(sum, 200 * (10_000 * 9_999 / 2));
    }

    #[test]
    fn a_panic_inside_stops_the_pollers() {
        let after = on_pool(2, || {
            let caught = std::panic::catch_unwind(|| with_workers_awake(|| panic!("inside")));
            assert!(caught.is_err());
            // The pool's workers are free again.
            (0..100u32).into_par_iter().sum::<u32>()
        });
        assert_eq!(after, 4950);
    }
}
