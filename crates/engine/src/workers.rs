//! How the threads of a rayon pool share the parallel passes of a step.
//!
//! Each pass is cut into chunks of particles, handed out by a [`ChunkQueue`]: every
//! thread starts on its own contiguous block of them, the same pass after pass, and takes
//! over single chunks of another's block once its own is done. The results do not depend
//! on who computes which chunk.
//!
//! Between passes the threads stay awake. A step has three short parallel passes with a
//! little serial work between them. An idle rayon worker parks after about 33
//! `sched_yield`s (~10 µs) and must then be woken by the next pass, which on a virtual
//! machine costs more than the gap itself: a two-thread run parked about twice a step and
//! used 1.75 of its 2 CPUs. While a [`SpinningWorkers`] guard lives, the pool's other
//! workers wait for work by polling instead (as MPI ranks and OpenMP's active wait do).
//! Each poll that finds nothing yields the CPU to the OS (`sched_yield`): on a machine with
//! cores to spare it returns at once, but with more threads than free cores (a pool larger
//! than the machine, or other runs beside this one) a bare spin would keep the thread that
//! holds the work off its core: three threads on two cores ran 15× slower that way. (A
//! spin on the `pause` instruction instead, which wakes faster, made the 7k bench on two
//! threads about 10 % slower on this project's virtual machine.)

use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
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
/// particles pass after pass, whose data stay in its own cache (handing every chunk to
/// whichever thread asked first, as rayon does, made the 7k bench about 10 % slower on two
/// threads), and a thread that the machine slows down is relieved one chunk at a time.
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
/// pool's threads as [`ChunkQueue`] says, and returns the threads' states combined:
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
    (0..threads)
        .into_par_iter()
        .with_max_len(1)
        .map(|_| share(rayon::current_thread_index().unwrap_or(0)))
        .reduce_with(combine)
        .expect("a pool has a thread")
}

/// [`over_chunks`] without a state: `work` on every chunk index in `0..chunks`, once.
pub(crate) fn for_each_chunk(chunks: usize, work: impl Fn(usize) + Sync) {
    over_chunks(chunks, || (), |_, c| work(c), |_, _| ());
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

    /// However the threads race, every chunk is worked on exactly once and every thread's
    /// state reaches the result.
    #[test]
    fn every_chunk_is_worked_on_once() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(4)
            .build()
            .unwrap();
        for chunks in [0, 1, 3, 4, 5, 97, 1000] {
            let seen: Vec<AtomicU64> = (0..chunks).map(|_| AtomicU64::new(0)).collect();
            let sum = pool.install(|| {
                over_chunks(
                    chunks,
                    || 0,
                    |sum, c| {
                        seen[c].fetch_add(1, Ordering::Relaxed);
                        *sum += c;
                    },
                    |a, b| a + b,
                )
            });
            assert!(
                seen.iter().all(|s| s.load(Ordering::Relaxed) == 1),
                "{chunks}"
            );
            assert_eq!(sum, chunks * chunks.saturating_sub(1) / 2);
        }
    }
}
