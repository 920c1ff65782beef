//! Counter-based random numbers: the n-th draw of a stream is a pure function
//! of (seed, stream, n), so it depends on neither thread count nor history and
//! the whole generator state is one integer counter per stream.

/// SplitMix64 finaliser (Steele, Lea, Flood 2014), a bijective 64-bit mixer.
fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Independent streams, one per use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u64)]
pub enum Stream {
    Fill = 1,
    Wetting = 2,
}

/// The `counter`-th 64-bit draw of `stream` under `seed`.
pub fn draw_u64(seed: u64, stream: Stream, counter: u64) -> u64 {
    let key = mix64(seed ^ mix64(stream as u64).wrapping_add(0x9e37_79b9_7f4a_7c15));
    mix64(key.wrapping_add(counter.wrapping_mul(0x9e37_79b9_7f4a_7c15)))
}

/// Uniform in [0, 1) with 53 random bits.
pub fn draw_unit(seed: u64, stream: Stream, counter: u64) -> f64 {
    (draw_u64(seed, stream, counter) >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// A sequential view on one stream: the counter is the only state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CounterRng {
    pub seed: u64,
    pub stream: Stream,
    pub counter: u64,
}

impl CounterRng {
    pub fn new(seed: u64, stream: Stream) -> Self {
        CounterRng {
            seed,
            stream,
            counter: 0,
        }
    }
    pub fn unit(&mut self) -> f64 {
        let x = draw_unit(self.seed, self.stream, self.counter);
        self.counter += 1;
        x
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    /// Uniform integer in [0, n).
    pub fn below(&mut self, n: u64) -> u64 {
        let x = draw_u64(self.seed, self.stream, self.counter);
        self.counter += 1;
        ((x as u128 * n as u128) >> 64) as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_are_pure_functions_of_seed_stream_counter() {
        assert_eq!(draw_u64(7, Stream::Fill, 3), draw_u64(7, Stream::Fill, 3));
        assert_ne!(
            draw_u64(7, Stream::Fill, 3),
            draw_u64(7, Stream::Wetting, 3)
        );
        assert_ne!(draw_u64(7, Stream::Fill, 3), draw_u64(8, Stream::Fill, 3));
        let mut r = CounterRng::new(1, Stream::Fill);
        let mean: f64 = (0..100_000).map(|_| r.unit()).sum::<f64>() / 1e5;
        assert!((mean - 0.5).abs() < 0.01, "mean {mean}");
        assert_eq!(r.counter, 100_000);
    }
}
