//! Small deterministic generators, so that random scenes and mutations are
//! reproducible from a seed without a dependency.
//!
//! There are two because their streams are part of what the tests and
//! benches check: the cluster and corpus tests were written against
//! [`Rng`]'s (xorshift64) sequences, and the bench scenes, whose measured
//! numbers are recorded, against [`Lcg`]'s. Replacing one by the other would
//! change every scene they generate.

use glam::Vec3;

/// Marsaglia's xorshift64 (shifts 13, 7, 17). The seed must not be zero.
pub struct Rng(pub u64);

impl Rng {
    /// The next 64 raw bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    /// Uniform in `[0, 1)` (the top 24 bits).
    pub fn f(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Uniform in `[a, b)`.
    pub fn range(&mut self, a: f32, b: f32) -> f32 {
        a + (b - a) * self.f()
    }

    /// One of `xs` (not empty), uniformly.
    pub fn pick(&mut self, xs: &[f32]) -> f32 {
        xs[(self.f() * xs.len() as f32) as usize % xs.len()]
    }

    /// Uniform in `0..n` (`0` when `n` is 0), from the raw bits.
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n.max(1) as u64) as usize
    }

    /// A uniformly distributed unit vector (rejection from the cube).
    pub fn unit(&mut self) -> Vec3 {
        loop {
            let v = Vec3::new(self.range(-1.0, 1.0), self.range(-1.0, 1.0), self.range(-1.0, 1.0));
            if v.length_squared() > 1e-4 && v.length_squared() <= 1.0 {
                return v.normalize();
            }
        }
    }
}

/// Knuth's MMIX linear congruential generator, for scene layouts.
pub struct Lcg(pub u64);

impl Lcg {
    /// Uniform in `[0, 1)` (the top 24 bits).
    pub fn f(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Uniform in `0..n` (`n` > 0).
    pub fn below(&mut self, n: usize) -> usize {
        ((self.f() * n as f32) as usize).min(n - 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The first values of both streams, so a change to either shows.
    #[test]
    fn streams_are_fixed() {
        let mut x = Rng(1);
        assert_eq!(x.next_u64(), 1082269761);
        let mut l = Lcg(0);
        assert_eq!(l.f(), (1442695040888963407u64 >> 40) as f32 / (1u64 << 24) as f32);
    }
}
