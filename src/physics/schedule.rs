//! How the step's passes are spread over the threads: which thread takes
//! which chunks, and keeping the threads awake between passes. None of it
//! changes a bit: every pass works in fixed chunks (`step::PARTICLE_CHUNK`,
//! `step::PAIR_CHUNK`) and no sum crosses a chunk boundary in a
//! thread-dependent order, so which thread runs a chunk, and when, is free.
//!
//! Why (measured on the bench drum, 2 threads, `benches/paired.py`): with
//! rayon's defaults, every pass handed its ~30 chunks out anew, so a
//! particle's data moved from one core's cache to the other's between
//! passes, and the second thread, having found no work between two passes,
//! went to sleep and had to be woken for the next (two threads gave 1.25 to
//! 1.5 times one thread's speed, where two one-thread runs side by side
//! each kept their full speed). Two changes, in the manner of an OpenMP
//! static schedule with an active wait policy:
//!
//! - [`chunks_per_task`]: a pass over `count` chunks is cut into one
//!   contiguous block per thread (when the thread count is a power of two,
//!   which rayon's halving splits give exactly), so that block b of every
//!   pass covers about the same particles, and pairs of those particles (the
//!   storage is sorted by cell, `neighbours`), and tends to stay on one core;
//! - [`with_workers_awake`]: while a loop of steps runs, the pool's other
//!   threads wait for the next pass by looking for work, not by sleeping.
//!
//! The cost: while a step loop runs on T threads, T cores are busy even in
//! its serial parts (a few per cent of a step).

use std::cell::Cell;
use std::sync::atomic::{AtomicBool, Ordering};

/// The minimum number of chunks per rayon task for a pass over `count`
/// chunks (`IndexedParallelIterator::with_min_len`): one block per thread
/// where the pool's thread count is a power of two. Otherwise rayon's
/// halving would leave a thread without a block (3 threads: two blocks), so
/// the pass is left to balance itself chunk by chunk, as before.
pub fn chunks_per_task(count: usize) -> usize {
    let threads = rayon::current_num_threads();
    if threads.is_power_of_two() {
        (count / threads).max(1)
    } else {
        1
    }
}

thread_local! {
    /// Step loops ([`with_workers_awake`]) under way on this thread, nested
    /// in its stack (a thread that waits for work may take up another
    /// simulation's loop, e.g. in parallel tests or validation cases).
    static LOOPS_UNDER_WAY: Cell<u32> = const { Cell::new(0) };
}

/// Runs `steps` (a loop of time steps, on the current rayon pool) while
/// every other thread of the pool waits for work actively: each runs a job
/// that looks for work (`rayon::yield_now`), runs what it finds, and
/// otherwise yields its core to the OS, until `steps` returns. rayon's own
/// idle threads sleep after about 30 fruitless looks, and a pass's chunks
/// then waited on the wake-up of the thread meant to take them.
///
/// Never blocks progress: a waiting job that finds itself on a thread with
/// a step loop of its own under way (below it on that thread's stack) does
/// not wait but hands itself back to the pool, so no two loops can each
/// wait on the other; a waiting job that does wait keeps running other
/// jobs, as rayon's own waits do.
pub fn with_workers_awake<R: Send>(steps: impl FnOnce() -> R + Send) -> R {
    let threads = rayon::current_num_threads();
    if threads < 2 {
        return steps();
    }
    let done = AtomicBool::new(false);
    rayon::scope(|scope| {
        for _ in 1..threads {
            let done = &done;
            scope.spawn(move |scope| wait_for_work(scope, done));
        }
        LOOPS_UNDER_WAY.with(|n| n.set(n.get() + 1));
        let result = steps();
        LOOPS_UNDER_WAY.with(|n| n.set(n.get() - 1));
        done.store(true, Ordering::Release);
        result
    })
}

/// One waiting thread of [`with_workers_awake`], until `done`.
fn wait_for_work<'s>(scope: &rayon::Scope<'s>, done: &'s AtomicBool) {
    if LOOPS_UNDER_WAY.with(Cell::get) > 0 {
        // A thread busy with a loop of its own took this job while waiting
        // on a pass: give it back for another thread.
        if !done.load(Ordering::Acquire) {
            scope.spawn(move |scope| wait_for_work(scope, done));
        }
        return;
    }
    while !done.load(Ordering::Acquire) {
        if rayon::yield_now() != Some(rayon::Yield::Executed) {
            std::thread::yield_now();
        }
    }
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
        assert_eq!(pool(1).install(|| chunks_per_task(27)), 27);
        assert_eq!(pool(2).install(|| chunks_per_task(27)), 13);
        assert_eq!(pool(4).install(|| chunks_per_task(27)), 6);
        assert_eq!(pool(3).install(|| chunks_per_task(27)), 1);
        assert_eq!(pool(4).install(|| chunks_per_task(2)), 1);
    }

    /// Loops nested and side by side on one pool, each with parallel work
    /// inside: all finish (a waiting job that blocked its own thread's
    /// loop would hang this test) and each gives its serial result.
    #[test]
    fn loops_side_by_side_on_one_pool_all_finish() {
        use rayon::prelude::*;
        let work = |seed: u64| {
            with_workers_awake(|| {
                (0..200)
                    .map(|round: u64| {
                        let v: Vec<u64> = (0..4096u32)
                            .into_par_iter()
                            .with_min_len(chunks_per_task(64) * 64)
                            .map(|i| (u64::from(i) ^ seed).wrapping_mul(round + 1))
                            .collect();
                        v.iter().fold(0u64, |a, &b| a.wrapping_add(b))
                    })
                    .fold(0u64, |a, b| a.rotate_left(5) ^ b)
            })
        };
        let serial: Vec<u64> = pool(1).install(|| (0..6).map(work).collect());
        for threads in [2, 3] {
            let side_by_side: Vec<u64> =
                pool(threads).install(|| (0..6u64).into_par_iter().map(work).collect());
            assert_eq!(side_by_side, serial, "{threads} threads");
            let nested = pool(threads)
                .install(|| with_workers_awake(|| (0..6).map(work).collect::<Vec<_>>()));
            assert_eq!(nested, serial, "{threads} threads, nested");
        }
    }
}
