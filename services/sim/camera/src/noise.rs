//! Seeded random numbers and the sensor-noise table. Noise is drawn once, at
//! construction, so that a frame only adds a table to the image: a loop the compiler
//! turns into saturating SIMD adds.

/// SplitMix64: tiny, fast, and the same numbers on every platform.
#[derive(Clone, Debug)]
pub(crate) struct SplitMix64(u64);

const GOLDEN: u64 = 0x9e37_79b9_7f4a_7c15;

/// The SplitMix64 output function.
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

impl SplitMix64 {
    /// A generator seeded with `seed`.
    pub(crate) fn new(seed: u64) -> Self {
        Self(seed)
    }

    /// The `index`-th number (from 0) of the stream seeded with `seed`, directly.
    pub(crate) fn at(seed: u64, index: u64) -> u64 {
        mix(seed.wrapping_add(index.wrapping_add(1).wrapping_mul(GOLDEN)))
    }

    /// The next 64 random bits.
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(GOLDEN);
        mix(self.0)
    }

    /// Uniform in [0, 1).
    pub(crate) fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Keys that separate the seed's streams.
const NOISE_KEY: u64 = 0x6e6f_6973_6520_7478;
const OFFSET_KEY: u64 = 0x6f66_6673_6574_7321;

/// One image's worth of sensor noise, read cyclically from a per-frame offset.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct NoiseTable {
    values: Vec<i8>,
    seed: u64,
}

impl NoiseTable {
    /// `len` values of standard deviation `sigma`, or an empty table if `sigma` is 0.
    ///
    /// Each value is `sigma √3 (U1 + U2 + U3 + U4 - 2)` (Irwin–Hall: standard deviation
    /// `sigma`, bounded at ±3.46 `sigma`) with the four uniforms taken from the 16-bit
    /// quarters of one random word, rounded and clamped to ±127.
    pub(crate) fn new(len: usize, sigma: f64, seed: u64) -> Self {
        if sigma == 0.0 {
            return Self {
                values: Vec::new(),
                seed,
            };
        }
        let scale = sigma * 3f64.sqrt();
        let mut random = SplitMix64::new(seed ^ NOISE_KEY);
        let values = (0..len)
            .map(|_| {
                let bits = random.next_u64();
                let sum: f64 = (0..4)
                    .map(|quarter| {
                        let u = (bits >> (16 * quarter)) & 0xffff;
                        (u as f64 + 0.5) / 65_536.0
                    })
                    .sum();
                (scale * (sum - 2.0)).round().clamp(-127.0, 127.0) as i8
            })
            .collect();
        Self { values, seed }
    }

    /// Adds frame `frame_index`'s noise to `pixels` (which must be as long as the
    /// table) with saturation; nothing when the table is empty.
    pub(crate) fn apply(&self, pixels: &mut [u8], frame_index: u64) {
        if self.values.is_empty() {
            return;
        }
        let len = self.values.len();
        let offset = (SplitMix64::at(self.seed ^ OFFSET_KEY, frame_index) % len as u64) as usize;
        let (head, tail) = pixels.split_at_mut(len - offset);
        add_saturating(head, &self.values[offset..]);
        add_saturating(tail, &self.values[..offset]);
    }
}

/// `pixel = clamp(pixel + noise, 0, 255)`. Flipping the top bit maps 0..=255 onto
/// -128..=127, where a saturating signed add does exactly that clamp.
fn add_saturating(pixels: &mut [u8], noise: &[i8]) {
    for (pixel, &noise) in pixels.iter_mut().zip(noise) {
        *pixel = ((*pixel ^ 0x80) as i8).saturating_add(noise) as u8 ^ 0x80;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn saturating_add_clamps() {
        let mut pixels = [0, 10, 250, 255, 128];
        add_saturating(&mut pixels, &[-5, -3, 9, 1, -128]);
        assert_eq!(pixels, [0, 7, 255, 255, 0]);
    }

    #[test]
    fn noise_has_the_configured_spread() {
        let table = NoiseTable::new(200_000, 3.0, 7);
        let n = table.values.len() as f64;
        let mean = table.values.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
        let var = table
            .values
            .iter()
            .map(|&v| (f64::from(v) - mean).powi(2))
            .sum::<f64>()
            / n;
        assert!(mean.abs() < 0.05, "mean {mean}");
        // Rounding adds 1/12 to the variance.
        assert!((var.sqrt() - 3.0).abs() < 0.05, "std-dev {}", var.sqrt());
        assert!(table.values.iter().all(|v| v.abs() <= 11));
        assert!(NoiseTable::new(100, 0.0, 7).values.is_empty());
    }

    #[test]
    fn offsets_wrap_around_the_table() {
        let table = NoiseTable::new(1000, 20.0, 3);
        let mut pixels = vec![128u8; 1000];
        table.apply(&mut pixels, 5);
        let offset = (SplitMix64::at(3 ^ OFFSET_KEY, 5) % 1000) as usize;
        for (i, &pixel) in pixels.iter().enumerate() {
            let noise = table.values[(i + offset) % 1000];
            assert_eq!(i16::from(pixel), 128 + i16::from(noise), "pixel {i}");
        }
    }
}
