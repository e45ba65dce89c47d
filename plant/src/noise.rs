//! Deterministic zero-mean Gaussian output noise (the paper's Fig 5: variance
//! σ² = 0.005 added to the measured output).
//!
//! The stream is ChaCha8 seeded with `seed_from_u64(seed)`, mapped through the standard
//! normal distribution of `rand_distr` and scaled by √variance: the same seed and the same
//! sequence of variances give the same samples on every platform.

use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use rand_distr::{Distribution, StandardNormal};

/// A seeded source of Gaussian measurement noise.
#[derive(Debug, Clone)]
pub struct OutputNoise {
    rng: ChaCha8Rng,
}

impl OutputNoise {
    /// A generator seeded with `seed` (the scenario's `seed`).
    pub fn new(seed: u64) -> Self {
        Self {
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// A generator seeded with `seed` on ChaCha's stream `stream` (`new` is stream 0): two
    /// streams of one seed are independent sequences (a CARMA plant's e(k) is stream 1,
    /// beside the output noise of the scenario's events on stream 0).
    pub fn with_stream(seed: u64, stream: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(stream);
        Self { rng }
    }

    /// One noise sample of the given variance (units of y²), units of y.
    ///
    /// Draws exactly one standard normal when variance > 0 and returns it times
    /// √variance; returns 0.0 without touching the stream when variance is 0 (or, outside
    /// what a validated scenario allows, negative or NaN).
    pub fn sample(&mut self, variance: f64) -> f64 {
        if variance > 0.0 {
            let z: f64 = StandardNormal.sample(&mut self.rng);
            z * variance.sqrt()
        } else {
            0.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_sequence() {
        let mut a = OutputNoise::new(42);
        let mut b = OutputNoise::new(42);
        let mut c = OutputNoise::new(43);
        let sa: Vec<u64> = (0..1000).map(|_| a.sample(0.005).to_bits()).collect();
        let sb: Vec<u64> = (0..1000).map(|_| b.sample(0.005).to_bits()).collect();
        let sc: Vec<u64> = (0..1000).map(|_| c.sample(0.005).to_bits()).collect();
        assert_eq!(sa, sb);
        assert_ne!(sa, sc);
    }

    #[test]
    fn streams_of_one_seed_differ_and_stream_0_is_new() {
        let mut a = OutputNoise::new(42);
        let mut a0 = OutputNoise::with_stream(42, 0);
        let mut a1 = OutputNoise::with_stream(42, 1);
        let s: Vec<f64> = (0..100).map(|_| a.sample(1.0)).collect();
        let s0: Vec<f64> = (0..100).map(|_| a0.sample(1.0)).collect();
        let s1: Vec<f64> = (0..100).map(|_| a1.sample(1.0)).collect();
        assert_eq!(s, s0);
        assert!(s.iter().zip(&s1).all(|(x, y)| x != y));
    }

    #[test]
    fn zero_variance_draws_nothing() {
        let mut a = OutputNoise::new(7);
        let mut b = OutputNoise::new(7);
        let mut seq_a = Vec::new();
        for i in 0..100 {
            assert_eq!(a.sample(0.0), 0.0);
            if i % 3 == 0 {
                seq_a.push(a.sample(1.0));
            }
        }
        let seq_b: Vec<f64> = (0..seq_a.len()).map(|_| b.sample(1.0)).collect();
        assert_eq!(seq_a, seq_b);
    }

    #[test]
    fn scaling_is_by_the_standard_deviation() {
        let mut a = OutputNoise::new(3);
        let mut b = OutputNoise::new(3);
        for _ in 0..100 {
            let z = a.sample(1.0);
            let w = b.sample(0.25);
            assert!((w - 0.5 * z).abs() < 1e-15);
        }
    }

    #[test]
    fn sample_variance_of_100k_draws_is_within_2_percent() {
        let mut n = OutputNoise::new(0);
        let var = 0.005;
        let draws: Vec<f64> = (0..100_000).map(|_| n.sample(var)).collect();
        let mean = draws.iter().sum::<f64>() / draws.len() as f64;
        let s2 =
            draws.iter().map(|d| (d - mean) * (d - mean)).sum::<f64>() / (draws.len() - 1) as f64;
        assert!(((s2 - var) / var).abs() < 0.02, "{s2}");
        // Mean within 4 standard errors (√(0.005/1e5) ≈ 2.2e-4) of zero.
        assert!(mean.abs() < 9e-4, "{mean}");
    }
}
