//! Reductions whose result does not depend on the number of threads: values
//! are summed inside fixed chunks of indices, then the chunk sums in order.

use rayon::prelude::*;

/// Chunk length of every reduction.
pub const CHUNK: usize = 1024;

/// sum_{i < n} f(i), bitwise independent of the thread count.
pub fn sum(n: usize, f: impl Fn(usize) -> f64 + Sync) -> f64 {
    let partial: Vec<f64> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut s = 0.0;
            for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                s += f(i);
            }
            s
        })
        .collect();
    partial.iter().sum()
}

#[cfg(test)]
mod tests {
    #[test]
    fn chunked_sum_is_thread_count_independent() {
        let f = |i: usize| 1.0 / (1.0 + i as f64).powf(1.3);
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let two = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let a = one.install(|| super::sum(100_003, f));
        let b = two.install(|| super::sum(100_003, f));
        assert_eq!(a.to_bits(), b.to_bits());
    }
}
