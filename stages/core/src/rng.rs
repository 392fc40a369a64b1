//! Deterministic randomness and hashing: the same numbers on every machine
//! and thread count (the demo corpus, the aligner's dither, held-out splits).
//!
//! No OS entropy, clock or global state: every draw comes from an explicit seed.

/// splitmix64: a small, well-known deterministic generator (no OS entropy).
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Standard normal (Box-Muller).
    pub fn normal(&mut self) -> f64 {
        let (u1, u2) = (1.0 - self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
    /// Fill `out` with standard normals, using both values of each
    /// Box-Muller pair (half the draws of calling [`Self::normal`]).
    pub fn fill_normal(&mut self, out: &mut [f32]) {
        for pair in out.chunks_mut(2) {
            let (u1, u2) = (1.0 - self.uniform(), self.uniform());
            let r = (-2.0 * u1.ln()).sqrt();
            let (s, c) = (2.0 * std::f64::consts::PI * u2).sin_cos();
            pair[0] = (r * c) as f32;
            if let Some(second) = pair.get_mut(1) {
                *second = (r * s) as f32;
            }
        }
    }

    /// Fill `out` with `keep` where a draw is at least `p` and 0 elsewhere:
    /// a dropout mask, four 16-bit draws per generator step (`p` is thus
    /// rounded to a multiple of 1/65536).
    pub fn fill_mask(&mut self, out: &mut [f32], p: f64, keep: f32) {
        let threshold = (p * 65536.0).round() as u64;
        for quad in out.chunks_mut(4) {
            let bits = self.next_u64();
            for (k, v) in quad.iter_mut().enumerate() {
                *v = if (bits >> (16 * k)) & 0xFFFF < threshold {
                    0.0
                } else {
                    keep
                };
            }
        }
    }
}

/// A stable 64-bit hash of a name (FNV-1a, offset basis xor `seed`).
pub fn seed_of(name: &str, seed: u64) -> u64 {
    seed_of_bytes(name.as_bytes(), seed)
}

/// [`seed_of`] of any bytes (e.g. a sentence's input rows, so that the
/// same input draws the same noise wherever it is sampled).
pub fn seed_of_bytes(bytes: &[u8], seed: u64) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325 ^ seed, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3)
    })
}
