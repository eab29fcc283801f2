//! How the threads of a rayon pool share the parallel passes of a step.
//!
//! Each pass is cut into chunks of particles, handed out by a [`ChunkQueue`]: every
//! thread starts on its own contiguous block of them, the same pass after pass, and takes
//! over single chunks of another's block once its own is done. The results do not depend
//! on who computes which chunk.
//!
//! A step has three short parallel passes with a little serial work between them. While a
//! [`SpinningWorkers`] guard lives, the pool's other threads form a team with the thread
//! that steps: they poll a word that it bumps to start a pass, run their share, and check
//! in on a counter that it polls, so that a pass starts and ends within a microsecond of
//! the stepping thread instead of waiting for rayon's idle workers to wake (BENCHMARKS.md
//! has the delays measured both ways). Between passes the team's workers also run the
//! pool's own rayon jobs (the rebuild's permutation, a sampler).
//!
//! A waiting thread spins on plain loads for a few microseconds, then yields its core to
//! the OS at each poll: with more threads than free cores (a pool larger than the machine,
//! or other runs beside this one) a thread that only spins would keep the one holding the
//! work off its core. The spin does not use the `pause` instruction, which a hypervisor may
//! take as a sign to deschedule the virtual CPU (BENCHMARKS.md: slower with it).
//!
//! A pass that panics on the stepping thread is re-raised once the workers are done with
//! it; a panic on a worker aborts the process (rayon's rule for spawned work), where
//! waiting for its check-in would hang.

use rayon::prelude::*;
use std::cell::{RefCell, UnsafeCell};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// Polls without finding work before a waiting thread starts yielding its core at each
/// poll (a few microseconds: longer than the serial work between two passes).
const SPINS_BEFORE_YIELDING: u32 = 2_000;

/// A pass as the workers see it: the stepping thread's closure, called with the caller's
/// pool index. Valid only while that pass runs (see [`Team::run`]).
type Pass = *const (dyn Fn(usize) + Sync);

/// What the stepping thread shares with the workers of its team.
struct Team {
    /// Bumped by the stepping thread to start a pass.
    epoch: AtomicU64,
    /// The pass of the current epoch, written before the epoch is bumped.
    pass: UnsafeCell<Option<Pass>>,
    /// Workers that have finished the pass of the current epoch.
    finished: AtomicUsize,
    /// The workers besides the stepping thread.
    workers: usize,
    /// Set when the guard drops: the workers go back to rayon.
    done: AtomicBool,
}

// SAFETY: `pass` is written by the stepping thread only while no worker reads it (before
// the epoch that publishes it is bumped, and after every worker has checked in).
unsafe impl Sync for Team {}
unsafe impl Send for Team {}

thread_local! {
    /// The team this thread steps with, while its [`SpinningWorkers`] guard lives.
    static TEAM: RefCell<Option<Arc<Team>>> = const { RefCell::new(None) };
}

impl Team {
    /// Runs `pass` on the calling thread and on every worker, each with its pool index,
    /// and returns once all have finished.
    fn run(&self, me: usize, pass: &(dyn Fn(usize) + Sync)) {
        // SAFETY: the lifetime is erased for the workers, who call the pass only between
        // the epoch bump below and their check-in, which this function waits for before it
        // returns (or unwinds) and the closure goes out of scope.
        let erased: Pass = unsafe { std::mem::transmute::<&(dyn Fn(usize) + Sync), Pass>(pass) };
        unsafe { *self.pass.get() = Some(erased) };
        self.finished.store(0, Ordering::Relaxed);
        self.epoch.fetch_add(1, Ordering::Release);
        let own = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| pass(me)));
        let mut idle = 0;
        while self.finished.load(Ordering::Acquire) < self.workers {
            wait(&mut idle);
        }
        unsafe { *self.pass.get() = None };
        if let Err(panic) = own {
            std::panic::resume_unwind(panic);
        }
    }

    /// A worker's loop: each pass once, rayon jobs in between, until the guard drops.
    fn serve(&self, me: usize) {
        // From the team's first epoch: a worker may join after the first pass was posted,
        // which waits for it (each worker runs every pass once).
        let mut seen = 0;
        let mut idle = 0;
        let mut polls = 0u32;
        while !self.done.load(Ordering::Acquire) {
            let epoch = self.epoch.load(Ordering::Acquire);
            if epoch != seen {
                seen = epoch;
                // SAFETY: published before the epoch (Release/Acquire); valid until this
                // worker checks in.
                let pass = unsafe { &*(*self.pass.get()).expect("a pass is published") };
                pass(me);
                self.finished.fetch_add(1, Ordering::Release);
                idle = 0;
                continue;
            }
            // Now and then, one pending job of the pool (rayon's own work).
            polls = polls.wrapping_add(1);
            if polls.is_multiple_of(64) && rayon::yield_now() == Some(rayon::Yield::Executed) {
                idle = 0;
            } else {
                wait(&mut idle);
            }
        }
    }
}

/// One poll of a waiting thread: nothing (the caller's next load is the spin), or once it
/// has waited long, a `sched_yield`.
fn wait(idle: &mut u32) {
    if *idle < SPINS_BEFORE_YIELDING {
        *idle += 1;
    } else {
        std::thread::yield_now();
    }
}

/// Makes the other workers of the current rayon pool run the engine's passes with the
/// calling thread, polling between them, until dropped. Does nothing outside a pool's
/// `install` (the caller's thread is then not a worker, and a test harness may be running
/// other work on the global pool), with a single thread, or when the calling thread
/// already has a team (an outer guard).
pub struct SpinningWorkers {
    team: Option<Arc<Team>>,
}

impl SpinningWorkers {
    pub fn start() -> Self {
        let none = SpinningWorkers { team: None };
        let (Some(me), true) = (
            rayon::current_thread_index(),
            rayon::current_num_threads() > 1,
        ) else {
            return none;
        };
        if TEAM.with(|t| t.borrow().is_some()) {
            return none;
        }
        let team = Arc::new(Team {
            epoch: AtomicU64::new(0),
            pass: UnsafeCell::new(None),
            finished: AtomicUsize::new(0),
            workers: rayon::current_num_threads() - 1,
            done: AtomicBool::new(false),
        });
        let shared = Arc::clone(&team);
        rayon::spawn_broadcast(move |ctx| {
            // The caller's own copy returns at once: it must go on with the steps.
            if ctx.index() != me {
                shared.serve(ctx.index());
            }
        });
        TEAM.with(|t| *t.borrow_mut() = Some(Arc::clone(&team)));
        SpinningWorkers { team: Some(team) }
    }
}

impl Drop for SpinningWorkers {
    fn drop(&mut self) {
        if let Some(team) = &self.team {
            team.done.store(true, Ordering::Release);
            TEAM.with(|t| *t.borrow_mut() = None);
        }
    }
}

/// Most blocks a pass is cut into; threads beyond it share blocks (still each chunk once).
const MAX_BLOCKS: usize = 64;

/// The chunks of a block not yet claimed, `front..back`, as one word (front in the low
/// half), so that one compare-and-swap claims a chunk from either end.
#[repr(align(128))]
struct Block(AtomicU64);

fn pack(front: usize, back: usize) -> u64 {
    front as u64 | (back as u64) << 32
}

fn unpack(word: u64) -> (usize, usize) {
    ((word & u32::MAX as u64) as usize, (word >> 32) as usize)
}

/// The chunks of one parallel pass, cut into one contiguous block per thread. A thread
/// claims its own block's chunks from the front, then, when it has none left, the last
/// chunk of the fullest other block, one at a time. So each thread works on the same
/// particles pass after pass, whose data stay in its own cache (BENCHMARKS.md compares it
/// with handing every chunk to whichever thread asks first, as rayon does), and a thread
/// that the machine slows down is relieved one chunk at a time.
struct ChunkQueue {
    blocks: [Block; MAX_BLOCKS],
    count: usize,
}

enum End {
    Front,
    Back,
}

impl ChunkQueue {
    fn new(chunks: usize, count: usize) -> Self {
        ChunkQueue {
            blocks: std::array::from_fn(|b| {
                let (front, back) = if b < count {
                    (b * chunks / count, (b + 1) * chunks / count)
                } else {
                    (0, 0)
                };
                Block(AtomicU64::new(pack(front, back)))
            }),
            count,
        }
    }

    /// The next chunk for the thread of pool index `me`; `None` once every chunk is taken.
    fn claim(&self, me: usize) -> Option<usize> {
        if let Some(c) = self.take(me % self.count, End::Front) {
            return Some(c);
        }
        loop {
            let remaining = |b: usize| {
                let (front, back) = unpack(self.blocks[b].0.load(Ordering::Relaxed));
                back.saturating_sub(front)
            };
            let fullest = (0..self.count).max_by_key(|&b| remaining(b))?;
            if remaining(fullest) == 0 {
                return None;
            }
            if let Some(c) = self.take(fullest, End::Back) {
                return Some(c);
            }
        }
    }

    fn take(&self, b: usize, end: End) -> Option<usize> {
        // Relaxed: the claim only splits the indices; the data each chunk's work reads
        // and writes is ordered by the pass's start and end.
        let block = &self.blocks[b].0;
        let mut word = block.load(Ordering::Relaxed);
        loop {
            let (front, back) = unpack(word);
            if front >= back {
                return None;
            }
            let (next, chunk) = match end {
                End::Front => (pack(front + 1, back), front),
                End::Back => (pack(front, back - 1), back - 1),
            };
            match block.compare_exchange_weak(word, next, Ordering::Relaxed, Ordering::Relaxed) {
                Ok(_) => return Some(chunk),
                Err(now) => word = now,
            }
        }
    }
}

/// Runs `work` once on every chunk index in `0..chunks`, spread over the current rayon
/// pool's threads as [`ChunkQueue`] says (by the team of a [`SpinningWorkers`] guard when
/// the calling thread has one, else by rayon), and returns the threads' states combined:
/// each thread's starts as `init()` and collects its chunks' results. Which thread runs
/// which chunk, and the order in which states are combined, depend on timing: `work` must
/// write only its chunk's own data and `combine` must not care about order.
pub(crate) fn over_chunks<S: Send>(
    chunks: usize,
    init: impl Fn() -> S + Sync,
    work: impl Fn(&mut S, usize) + Sync,
    combine: impl Fn(S, S) -> S + Sync + Send,
) -> S {
    let threads = rayon::current_num_threads();
    if threads == 1 || chunks <= 1 {
        let mut state = init();
        for c in 0..chunks {
            work(&mut state, c);
        }
        return state;
    }
    let queue = ChunkQueue::new(chunks, threads.min(chunks).min(MAX_BLOCKS));
    let share = |me: usize| {
        let mut state = init();
        while let Some(c) = queue.claim(me) {
            work(&mut state, c);
        }
        state
    };
    let team = TEAM.with(|t| t.borrow().clone());
    match (team, rayon::current_thread_index()) {
        (Some(team), Some(me)) => {
            let result: Mutex<Option<S>> = Mutex::new(None);
            team.run(me, &|index| {
                let state = share(index);
                let mut result = result.lock().expect("no pass panicked");
                *result = Some(match result.take() {
                    Some(other) => combine(other, state),
                    None => state,
                });
            });
            result
                .into_inner()
                .expect("no pass panicked")
                .expect("the stepping thread ran its share")
        }
        _ => (0..threads)
            .into_par_iter()
            .with_max_len(1)
            .map(|_| share(rayon::current_thread_index().unwrap_or(0)))
            .reduce_with(combine)
            .expect("a pool has a thread"),
    }
}

/// [`over_chunks`] without a state: `work` on every chunk index in `0..chunks`, once.
pub(crate) fn for_each_chunk(chunks: usize, work: impl Fn(usize) + Sync) {
    over_chunks(chunks, || (), |_, c| work(c), |_, _| ());
}

/// Particles per parallel chunk, the unit of work a thread claims. Small, because a pass
/// ends when the last claimed chunk does (BENCHMARKS.md has the waits measured at 128 and
/// 256). The results do not depend on it.
pub(crate) const CHUNK: usize = 128;
const _: () = assert!(
    CHUNK <= 256,
    "entry_owner holds a place in a chunk in one byte"
);

/// The particles of chunk `c` of `n`.
pub(crate) fn chunk_range(c: usize, n: usize) -> std::ops::Range<usize> {
    c * CHUNK..((c + 1) * CHUNK).min(n)
}

/// A slice shared by parallel workers that each write their own disjoint range.
pub(crate) struct SharedMut<T> {
    ptr: *mut T,
    len: usize,
}

// SAFETY: access goes through `slice`, whose callers guarantee disjoint ranges.
unsafe impl<T: Send> Send for SharedMut<T> {}
unsafe impl<T: Send> Sync for SharedMut<T> {}

impl<T> SharedMut<T> {
    pub(crate) fn new(v: &mut [T]) -> Self {
        SharedMut {
            ptr: v.as_mut_ptr(),
            len: v.len(),
        }
    }

    /// # Safety
    /// No two live slices obtained from the same `SharedMut` may overlap.
    #[allow(clippy::mut_from_ref)]
    pub(crate) unsafe fn slice(&self, range: std::ops::Range<usize>) -> &mut [T] {
        assert!(range.start <= range.end && range.end <= self.len);
        std::slice::from_raw_parts_mut(self.ptr.add(range.start), range.end - range.start)
    }

    /// # Safety
    /// As for [`SharedMut::slice`] with the range `i..i + 1`.
    #[allow(clippy::mut_from_ref)]
    pub(crate) unsafe fn element(&self, i: usize) -> &mut T {
        &mut self.slice(i..i + 1)[0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One thread alone takes its own block front first, then one chunk at a time from the
    /// end of whichever other block has the most left.
    #[test]
    fn a_thread_takes_its_own_block_first_then_the_others_from_their_ends() {
        // Blocks 0..3, 3..6 and 6..10.
        let queue = ChunkQueue::new(10, 3);
        let order: Vec<usize> = std::iter::from_fn(|| queue.claim(1)).collect();
        assert_eq!(order, [3, 4, 5, 9, 8, 2, 7, 1, 6, 0]);
        assert_eq!(queue.claim(0), None);
    }

    /// However the threads race, with a team or through rayon, every chunk is worked on
    /// exactly once and every thread's state reaches the result; rayon's own jobs still
    /// run while the team polls.
    #[test]
    fn every_chunk_is_worked_on_once() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(4)
            .build()
            .unwrap();
        for team in [false, true] {
            pool.install(|| {
                let _team = team.then(SpinningWorkers::start);
                // A second guard adds nothing: the outer guard's team stays.
                let nested = team.then(SpinningWorkers::start);
                assert!(nested.is_none_or(|guard| guard.team.is_none()));
                assert_eq!(TEAM.with(|t| t.borrow().is_some()), team);
                for chunks in [0, 1, 3, 4, 5, 97, 1000] {
                    let seen: Vec<AtomicU64> = (0..chunks).map(|_| AtomicU64::new(0)).collect();
                    let sum = over_chunks(
                        chunks,
                        || 0,
                        |sum, c| {
                            seen[c].fetch_add(1, Ordering::Relaxed);
                            *sum += c;
                        },
                        |a, b| a + b,
                    );
                    assert!(
                        seen.iter().all(|s| s.load(Ordering::Relaxed) == 1),
                        "{chunks}"
                    );
                    assert_eq!(sum, chunks * chunks.saturating_sub(1) / 2);
                    let through_rayon: usize = (0..chunks).into_par_iter().sum();
                    assert_eq!(through_rayon, sum);
                }
            });
        }
    }
}
