//! Deterministic random inputs for the unit tests: one xorshift64 stream per seed, so a
//! failing case reproduces from the seed its test names. (Integration tests in `tests/`
//! keep their own generators: a differential or fuzz case is identified by its seed, and
//! changing the generator would change every case.)

/// Marsaglia's xorshift64 (shifts 13, 7, 17). Not for anything but test inputs.
#[derive(Clone, Debug)]
pub(crate) struct Xorshift(u64);

impl Xorshift {
    /// A stream from `seed` (non-zero: zero is the generator's fixed point).
    pub(crate) const fn new(seed: u64) -> Self {
        assert!(seed != 0, "a xorshift seed of 0 gives only zeros");
        Self(seed)
    }

    /// The next 64 bits.
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    /// Uniform in [0, 1), from the top 24 bits (every value exact in f32).
    pub(crate) fn unit(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Uniform in [−0.5, 0.5).
    pub(crate) fn centred(&mut self) -> f32 {
        self.unit() - 0.5
    }

    /// Uniform in [−1, 1).
    pub(crate) fn signed(&mut self) -> f32 {
        self.unit() * 2.0 - 1.0
    }

    /// Uniform in [0, 1) in f64, from the top 53 bits.
    pub(crate) fn unit_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in `0..n` (`n > 0`; the modulo bias does not matter for test inputs).
    pub(crate) fn below(&mut self, n: u64) -> u64 {
        self.next_u64() % n
    }
}

#[cfg(test)]
mod tests {
    use super::Xorshift;

    #[test]
    fn stream_is_marsaglias_xorshift64() {
        // The first outputs of seed 1 under shifts (13, 7, 17), worked out by hand from
        // the recurrence: a changed shift or order changes them.
        let mut r = Xorshift::new(1);
        let first = r.next_u64();
        let mut x = 1u64;
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        assert_eq!(first, x);
        assert_eq!(first, 0x4082_2041);
    }

    #[test]
    fn floats_stay_in_their_ranges() {
        let mut r = Xorshift::new(0x9e37_79b9_7f4a_7c15);
        for _ in 0..10_000 {
            let (u, c, s, d) = (r.unit(), r.centred(), r.signed(), r.unit_f64());
            assert!((0.0..1.0).contains(&u));
            assert!((-0.5..0.5).contains(&c));
            assert!((-1.0..1.0).contains(&s));
            assert!((0.0..1.0).contains(&d));
            assert!(r.below(7) < 7);
        }
    }
}
