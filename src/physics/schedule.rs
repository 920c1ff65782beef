//! How the step's passes are spread over the threads: which thread takes
//! which chunks, and keeping the threads awake between passes. None of it
//! changes a bit: every pass works in fixed chunks (`step::PARTICLE_CHUNK`,
//! `step::PAIR_CHUNK`) and no sum crosses a chunk boundary in a
//! thread-dependent order, so which thread runs a chunk, and when, is free.
//!
//! Why (measured on the bench drum, 2 threads, `benches/paired.py`): two
//! threads gave 1.25 to 1.5 times one thread's speed, where two one-thread
//! runs side by side each kept their full speed (on 2026-12-23; at other
//! times the host slows either vCPU while the other works, whatever runs
//! there: benches/SPEED_LOG.md, 2026-12-24 10:21). With rayon's defaults the
//! second thread, having found no work between two passes, goes to sleep
//! and has to be woken for the next; and each pass hands its ~30 chunks
//! out anew. Two changes, in the manner of an OpenMP static schedule with
//! an active wait policy (paired over rayon's defaults: the active wait
//! alone 0.974 of the step's time, one block per thread on top of it 0.940,
//! both 0.868 in a later set of rounds; one block per thread alone had
//! changed nothing on 2026-12-23, when 97.7 % of the chunks already ran on
//! the thread that ran them in the pass before):
//!
//! - [`chunks_per_task`]: a pass over its chunks is cut into one
//!   contiguous block per thread (when the thread count is a power of two,
//!   which rayon's halving splits give exactly; else chunk by chunk), so
//!   that block b of every pass covers about the same particles, and pairs
//!   of those particles (the storage is sorted by cell, `neighbours`), and
//!   tends to stay on one core;
//! - [`with_workers_awake`]: while a loop of steps runs, the pool's other
//!   threads wait for the next pass by looking for work, not by sleeping;
//! - [`block_bounds`]: where those blocks start, so that the storage order
//!   can cut them apart by planes in space (`neighbours::NeighbourList::
//!   spatial_order`): the chunks at the boundary between two threads'
//!   particles were where a 2-thread step lost its time (2026-12-24).
//!
//! The cost: while a step loop runs on T threads, T cores are busy even in
//! its serial parts (a few per cent of a step).

use std::cell::Cell;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

/// The minimum number of chunks per rayon task for a pass over `len` items
/// in chunks of `chunk` (`IndexedParallelIterator::with_min_len`): one block
/// per thread where the pool's thread count is a power of two. Otherwise
/// rayon's halving would leave a thread without a block (3 threads: two
/// blocks), so the pass is left to balance itself chunk by chunk.
pub fn chunks_per_task(len: usize, chunk: usize) -> usize {
    let threads = rayon::current_num_threads();
    if threads.is_power_of_two() {
        (len.div_ceil(chunk) / threads).max(1)
    } else {
        1
    }
}

/// The chunks at which rayon's halving (`with_min_len(min)`, as
/// [`chunks_per_task`] gives) starts each block of a pass over `n_chunks`
/// chunks, and `n_chunks` at the end: a range is cut at its middle while
/// each half keeps at least `min` chunks (rayon's `LengthSplitter`; with
/// at least two chunks per thread, exactly its blocks, tested).
pub fn block_bounds(n_chunks: usize, min: usize) -> Vec<usize> {
    fn cut(start: usize, len: usize, min: usize, out: &mut Vec<usize>) {
        if len / 2 >= min.max(1) {
            cut(start, len / 2, min, out);
            cut(start + len / 2, len - len / 2, min, out);
        } else {
            out.push(start);
        }
    }
    let mut out = Vec::new();
    if n_chunks > 0 {
        cut(0, n_chunks, min, &mut out);
    }
    out.push(n_chunks);
    out
}

thread_local! {
    /// Step loops ([`with_workers_awake`]) under way on this thread, nested
    /// in its stack (a thread that waits for work may take up another
    /// simulation's loop, e.g. in parallel tests or validation cases).
    static LOOPS_UNDER_WAY: Cell<u32> = const { Cell::new(0) };
}

/// How long a waiting thread looks for work in vain before it gives up and
/// returns [s]: far longer than the gaps between the passes of a step (a few
/// microseconds), short enough that a waiting job which found itself on top
/// of other work on its thread's stack (which it cannot see) holds that work
/// up only briefly.
const IDLE_LIMIT_S: f64 = 200e-6;

/// The waiting of one step loop: when it is done, and how many of its
/// waiting jobs are still looking for work.
struct Waiters {
    done: AtomicBool,
    looking: AtomicUsize,
}

/// Sets `done` and takes the loop off its thread's count when the loop ends,
/// also by a panic (which `rayon::scope` passes on only once every waiting
/// job has returned).
struct EndOfLoop<'a>(&'a Waiters);

impl Drop for EndOfLoop<'_> {
    fn drop(&mut self) {
        self.0.done.store(true, Ordering::Release);
        LOOPS_UNDER_WAY.with(|n| n.set(n.get() - 1));
    }
}

/// Runs `steps` (a loop of time steps, on the current rayon pool; it calls
/// the `keep_awake` it is given once per step) while the other threads of
/// the pool wait for work actively: each runs a job that looks for work
/// (`rayon::yield_now`), runs what it finds, and otherwise yields its core
/// to the OS. rayon's own idle threads sleep after about 30 fruitless looks,
/// and a pass's chunks then waited on the wake-up of the thread meant to
/// take them.
///
/// Never blocks progress for long: a waiting job returns once `steps` is
/// done, or after `IDLE_LIMIT_S` without work (a job cannot tell whether
/// it runs on top of other work on its thread, which it would hold up;
/// `keep_awake` then sends the missing ones again at the next step), and
/// does not wait at all on a thread with a step loop of its own under way.
pub fn with_workers_awake<R: Send>(steps: impl FnOnce(&dyn Fn()) -> R + Send) -> R {
    let threads = rayon::current_num_threads();
    if threads < 2 {
        return steps(&|| {});
    }
    let waiters = Waiters {
        done: AtomicBool::new(false),
        looking: AtomicUsize::new(0),
    };
    rayon::scope(|scope| {
        let waiters = &waiters;
        let keep_awake = || {
            while waiters.looking.load(Ordering::Acquire) < threads - 1 {
                waiters.looking.fetch_add(1, Ordering::AcqRel);
                scope.spawn(move |_| wait_for_work(waiters));
            }
        };
        LOOPS_UNDER_WAY.with(|n| n.set(n.get() + 1));
        let _end = EndOfLoop(waiters);
        keep_awake();
        steps(&keep_awake)
    })
}

/// One waiting thread of [`with_workers_awake`]: looks for work until the
/// loop is done or none came for `IDLE_LIMIT_S`.
fn wait_for_work(waiters: &Waiters) {
    if LOOPS_UNDER_WAY.with(Cell::get) == 0 {
        let mut idle_since: Option<Instant> = None;
        while !waiters.done.load(Ordering::Acquire) {
            if rayon::yield_now() == Some(rayon::Yield::Executed) {
                idle_since = None;
                continue;
            }
            let since = *idle_since.get_or_insert_with(Instant::now);
            if since.elapsed().as_secs_f64() > IDLE_LIMIT_S {
                break;
            }
            std::thread::yield_now();
        }
    }
    // (On a thread with a loop of its own under way: not at all.)
    waiters.looking.fetch_sub(1, Ordering::AcqRel);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pool(threads: usize) -> rayon::ThreadPool {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
    }

    #[test]
    fn a_pass_is_one_block_per_thread_where_the_count_is_a_power_of_two() {
        // 27 chunks of 10 (the last one short).
        assert_eq!(pool(1).install(|| chunks_per_task(265, 10)), 27);
        assert_eq!(pool(2).install(|| chunks_per_task(265, 10)), 13);
        assert_eq!(pool(4).install(|| chunks_per_task(265, 10)), 6);
        assert_eq!(pool(3).install(|| chunks_per_task(265, 10)), 1);
        assert_eq!(pool(4).install(|| chunks_per_task(20, 10)), 1);
    }

    /// `block_bounds` gives the blocks rayon's halving cuts a pass into
    /// (the pieces a `fold` sees), for the passes' own `chunks_per_task`,
    /// on 1, 2 and 4 threads and chunk counts odd and even: the storage
    /// order's bisection (`neighbours`) relies on it.
    #[test]
    fn block_bounds_are_rayons_blocks() {
        use rayon::prelude::*;
        for threads in [1, 2, 4] {
            // (At least two chunks per thread: with fewer, a piece rayon's
            // halving leaves may be cut again when another thread steals
            // it, which no list of bounds can foretell.)
            for n_chunks in [7, 27, 35, 64, 723]
                .into_iter()
                .filter(|&n| n >= 2 * threads)
            {
                let (got, want) = pool(threads).install(|| {
                    let min = chunks_per_task(n_chunks * 10, 10);
                    let pieces: Vec<usize> = (0..n_chunks)
                        .into_par_iter()
                        .with_min_len(min)
                        .fold(|| usize::MAX, |first, c| first.min(c))
                        .collect();
                    let mut starts: Vec<usize> =
                        pieces.into_iter().filter(|&c| c != usize::MAX).collect();
                    starts.sort_unstable();
                    starts.push(n_chunks);
                    (starts, block_bounds(n_chunks, min))
                });
                assert_eq!(got, want, "{threads} threads, {n_chunks} chunks");
            }
        }
    }

    /// Runs `job` on a thread of its own and fails if it has not finished
    /// within `limit_s` (a hang would otherwise stall the test run).
    fn within<T: Send + 'static>(limit_s: u64, job: impl FnOnce() -> T + Send + 'static) -> T {
        let (send, receive) = std::sync::mpsc::channel();
        std::thread::spawn(move || send.send(job()).unwrap());
        receive
            .recv_timeout(std::time::Duration::from_secs(limit_s))
            .expect("the step loops did not finish: a waiting job blocked one")
    }

    /// A loop of 200 "steps", each a parallel pass cut as the engine's are.
    fn work(seed: u64) -> u64 {
        use rayon::prelude::*;
        with_workers_awake(|keep_awake| {
            (0..200)
                .map(|round: u64| {
                    keep_awake();
                    let v: Vec<u64> = (0..4096u32)
                        .into_par_iter()
                        .with_min_len(chunks_per_task(4096, 64) * 64)
                        .map(|i| (u64::from(i) ^ seed).wrapping_mul(round + 1))
                        .collect();
                    v.iter().fold(0u64, |a, &b| a.wrapping_add(b))
                })
                .fold(0u64, |a, b| a.rotate_left(5) ^ b)
        })
    }

    /// Loops side by side and nested on one pool of 2, 3 and 4 threads,
    /// each with parallel work inside, 5 times: all finish within the
    /// watchdog's limit and each gives its serial result.
    #[test]
    fn loops_side_by_side_on_one_pool_all_finish() {
        use rayon::prelude::*;
        let serial: Vec<u64> = pool(1).install(|| (0..8).map(work).collect());
        for threads in [2, 3, 4] {
            for _ in 0..5 {
                let side_by_side: Vec<u64> = within(120, move || {
                    pool(threads).install(|| (0..8u64).into_par_iter().map(work).collect())
                });
                assert_eq!(side_by_side, serial, "{threads} threads");
                let nested: Vec<u64> = within(120, move || {
                    pool(threads).install(|| with_workers_awake(|_| (0..8).map(work).collect()))
                });
                assert_eq!(nested, serial, "{threads} threads, nested");
            }
        }
    }

    /// A panic inside a loop reaches the caller, and leaves its thread
    /// counted as running no loop (else that thread's waiting jobs would
    /// never wait again).
    #[test]
    fn a_panic_in_a_loop_reaches_the_caller_and_is_uncounted() {
        let (panicked, loops_after) = within(60, || {
            pool(2).install(|| {
                let panicked = std::panic::catch_unwind(|| {
                    with_workers_awake(|_| -> () { panic!("a step failed") })
                })
                .is_err();
                (panicked, LOOPS_UNDER_WAY.with(Cell::get))
            })
        });
        assert!(panicked);
        assert_eq!(loops_after, 0);
    }
}
