//! Cache hints for the scattered reads of the passes over memory-bound drums.
//!
//! On a drum whose fields do not fit the caches (the 100,000-particle drum
//! of `benches/`), the pair pass and the gather wait on memory for the data
//! of pairs and particles they reach through an index (a pair's second
//! particle, its history, a particle's facet history). The passes know these
//! indices a few items ahead ([`AHEAD`]), or all at once for the few
//! particles of a chunk at a facet, so they ask for the lines then, and the
//! loads find them in the cache. Measured on the 100,000-particle drum, 1
//! thread, 12 paired rounds of 150 steps (`benches/paired.py`,
//! 2026-12-24): the pair pass's hints took 13-16 % off it; the facet
//! hints 13 % off the fused gather pass.
//!
//! A prefetch is only a hint: it reads no value and changes no bit of the
//! state. An index out of range asks for nothing. On targets other than
//! x86-64 these are no-ops.

/// Asks the cache for the line where `items[index]` starts (no-op past
/// the end): for items of up to 32 bytes that is, most often, all of it.
#[inline(always)]
pub fn item<T>(items: &[T], index: usize) {
    if let Some(x) = items.get(index) {
        lines(x as *const T as *const u8, 1);
    }
}

/// Asks the cache for every line of `items[index]` (no-op past the end).
#[inline(always)]
pub fn whole_item<T>(items: &[T], index: usize) {
    if let Some(x) = items.get(index) {
        lines(x as *const T as *const u8, std::mem::size_of::<T>());
    }
}

/// How many items ahead of its use a pass asks for scattered data: enough
/// to cover a memory latency with the work of the items in between
/// (measured on the 100,000-particle drum: 6 better than 10).
pub const AHEAD: usize = 6;

/// From how many particles pass 3 asks for its pairs' data ahead
/// (`Engine::prefetch_min_particles`). On the 5000-particle bench drum,
/// whose data stay in the caches, the hints cost the pair pass 4 %; on the
/// 100,000-particle drum they take 13-16 % off it (`benches/paired.py`,
/// 2026-12-24). In between it was not measured: the threshold is about where
/// the pair pass's data (some 500 bytes per particle) outgrow a 16 MiB
/// last-level cache.
pub const MIN_PARTICLES: usize = 30_000;

#[inline(always)]
fn lines(start: *const u8, bytes: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        const LINE: usize = 64;
        let first = start as usize / LINE;
        let last = (start as usize + bytes.max(1) - 1) / LINE;
        for line in first..=last {
            // SAFETY: a prefetch never faults nor reads a value; the address
            // lies within (the lines of) a live item.
            unsafe { _mm_prefetch::<_MM_HINT_T0>((line * LINE) as *const i8) };
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (start, bytes);
}
