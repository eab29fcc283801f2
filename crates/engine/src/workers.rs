//! Keeping a thread pool's workers awake between the parallel passes of a step.
//!
//! A step has three short parallel passes with a little serial work between them. An idle
//! rayon worker parks after about 33 `sched_yield`s (~10 µs) and must then be woken by the
//! next pass, which on a virtual machine costs more than the gap itself: a two-thread run
//! parked about twice a step and used 1.75 of its 2 CPUs. While a [`SpinningWorkers`] guard
//! lives, the pool's other workers wait for work by polling instead (as MPI ranks and
//! OpenMP's active wait do); the results do not change, only who computes which chunk.
//! Each poll that finds nothing yields the CPU to the OS (`sched_yield`): on a machine with
//! cores to spare it returns at once, but with more threads than free cores (a pool larger
//! than the machine, or other runs beside this one) a bare spin would keep the thread that
//! holds the work off its core: three threads on two cores ran 15× slower that way.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Makes the other workers of the current rayon pool poll for work until dropped. Does
/// nothing outside a pool's `install` (the caller's thread is then not a worker, and a test
/// harness may be running other work on the global pool) or with a single thread.
pub struct SpinningWorkers {
    done: Option<Arc<AtomicBool>>,
}

impl SpinningWorkers {
    pub fn start() -> Self {
        let (Some(me), true) = (
            rayon::current_thread_index(),
            rayon::current_num_threads() > 1,
        ) else {
            return SpinningWorkers { done: None };
        };
        let done = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&done);
        rayon::spawn_broadcast(move |ctx| {
            // The caller's own copy returns at once: it must go on with the steps.
            if ctx.index() == me {
                return;
            }
            while !flag.load(Ordering::Acquire) {
                // Runs one pending job of the pool (a chunk of a pass) if there is one.
                if let Some(rayon::Yield::Idle) = rayon::yield_now() {
                    std::thread::yield_now();
                }
            }
        });
        SpinningWorkers { done: Some(done) }
    }
}

impl Drop for SpinningWorkers {
    fn drop(&mut self) {
        if let Some(done) = &self.done {
            done.store(true, Ordering::Release);
        }
    }
}
