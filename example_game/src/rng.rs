//! The game's only source of randomness: SplitMix64, seeded from `--seed`.
//!
//! Level generation draws from a [`SplitMix64`] stream; per-frame motion
//! (flicker, sway, fireflies) uses [`noise1`], a smooth value noise that is a
//! pure function of a per-light key and the game clock, so a frame depends
//! only on the seed and the frame number, never on the wall clock.

/// SplitMix64 (Steele, Lea and Flood 2014): a 64-bit state, one add and a
/// mixing function per draw. Small, fast and good enough for games.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A generator whose whole stream is fixed by `seed`.
    pub fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        mix(self.state)
    }

    /// Uniform in `[0, 1)` with 24 bits of precision.
    pub fn next_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Uniform in `[lo, hi)`.
    pub fn range_f32(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.next_f32()
    }

    /// Uniform integer in `lo..=hi` (`lo` when `hi < lo`).
    pub fn range_i32(&mut self, lo: i32, hi: i32) -> i32 {
        if hi <= lo {
            return lo;
        }
        let span = (hi - lo) as u64 + 1;
        lo + (self.next_u64() % span) as i32
    }

    /// `true` with probability `p`.
    pub fn chance(&mut self, p: f32) -> bool {
        self.next_f32() < p
    }

    /// A child stream for an independent purpose (`salt` names it), so adding
    /// draws to one part of the generator does not shift the others.
    pub fn fork(&self, salt: u64) -> Self {
        Self::new(mix(self.state ^ mix(salt)))
    }
}

/// SplitMix64's finaliser: a bijective 64-bit mix.
pub fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A hashed lattice value in `[-1, 1]` for key `key` at integer `i`.
fn lattice(key: u64, i: i64) -> f32 {
    let h = mix(key ^ mix(i as u64));
    (h >> 40) as f32 / (1u64 << 23) as f32 - 1.0
}

/// Smooth 1-D value noise in `[-1, 1]`: lattice values at the integers,
/// blended with a smoothstep. Continuous in `t`; a pure function of `(key, t)`.
pub fn noise1(key: u64, t: f32) -> f32 {
    if !t.is_finite() {
        return 0.0;
    }
    let i = t.floor();
    let f = t - i;
    let s = f * f * (3.0 - 2.0 * f);
    let (a, b) = (lattice(key, i as i64), lattice(key, i as i64 + 1));
    a + (b - a) * s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_stream_and_different_seeds_differ() {
        let (mut a, mut b, mut c) = (SplitMix64::new(7), SplitMix64::new(7), SplitMix64::new(8));
        let xs: Vec<u64> = (0..16).map(|_| a.next_u64()).collect();
        let ys: Vec<u64> = (0..16).map(|_| b.next_u64()).collect();
        let zs: Vec<u64> = (0..16).map(|_| c.next_u64()).collect();
        assert_eq!(xs, ys);
        assert_ne!(xs, zs);
    }

    #[test]
    fn known_first_value() {
        // The published SplitMix64 stream for seed 0 starts with 0xE220A8397B1DCDAF.
        assert_eq!(SplitMix64::new(0).next_u64(), 0xE220_A839_7B1D_CDAF);
    }

    #[test]
    fn ranges_hold() {
        let mut r = SplitMix64::new(3);
        for _ in 0..10_000 {
            let f = r.next_f32();
            assert!((0.0..1.0).contains(&f));
            let i = r.range_i32(-2, 2);
            assert!((-2..=2).contains(&i));
            let x = r.range_f32(5.0, 6.0);
            assert!((5.0..6.0).contains(&x));
        }
        assert_eq!(r.range_i32(4, 1), 4);
    }

    #[test]
    fn noise_is_bounded_and_continuous() {
        let mut prev = noise1(9, 0.0);
        for k in 1..10_000 {
            let t = k as f32 * 0.001;
            let v = noise1(9, t);
            assert!((-1.0..=1.0).contains(&v));
            assert!((v - prev).abs() < 0.01, "jump at {t}");
            prev = v;
        }
        assert_eq!(noise1(9, f32::NAN), 0.0);
    }
}
