//! The HSV space the classifier's network reads (paper section 3.1). The seven classes
//! it tells apart are [`ColorClass`](color_samples::ColorClass), shared with the
//! sample files.

/// `1 / i` for `i` in 1..=255 (and 0 for 0).
const RECIPROCALS: [f32; 256] = {
    let mut table = [0.0; 256];
    let mut i = 1;
    while i < 256 {
        table[i] = 1.0 / i as f32;
        i += 1;
    }
    table
};

/// A colour in HSV: hue in degrees, saturation and value in 0..=1.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Hsv {
    /// Hue, degrees in `0..360` (0 for greys).
    pub h_deg: f32,
    /// Saturation, 0..=1 (0 for greys and black).
    pub s: f32,
    /// Value (the largest channel), 0..=1.
    pub v: f32,
}

impl Hsv {
    /// The HSV of an 8-bit RGB pixel. Per pixel on the HSV table's path, so it
    /// multiplies by reciprocals from a table instead of dividing; it agrees with
    /// [`from_rgb_f32`](Self::from_rgb_f32) to within rounding.
    #[inline]
    pub fn from_rgb([r, g, b]: [u8; 3]) -> Self {
        let max = r.max(g).max(b);
        let chroma = max - r.min(g).min(b);
        let v = f32::from(max) / 255.0;
        if chroma == 0 {
            return Self {
                h_deg: 0.0,
                s: 0.0,
                v,
            };
        }
        let (difference, base_deg) = if max == r {
            (i16::from(g) - i16::from(b), 0.0)
        } else if max == g {
            (i16::from(b) - i16::from(r), 120.0)
        } else {
            (i16::from(r) - i16::from(g), 240.0)
        };
        // |difference| >= 1, so a negative hue is at most -60/255 and adding 360 keeps
        // it below 360.
        let mut h_deg = base_deg + 60.0 * f32::from(difference) * RECIPROCALS[usize::from(chroma)];
        if h_deg < 0.0 {
            h_deg += 360.0;
        }
        Self {
            h_deg,
            s: f32::from(chroma) * RECIPROCALS[usize::from(max)],
            v,
        }
    }

    /// The HSV of an RGB colour with channels on the 0..=255 scale, not necessarily
    /// whole (a colour table's bin centres lie between the integers).
    pub fn from_rgb_f32([r, g, b]: [f32; 3]) -> Self {
        let max = r.max(g).max(b);
        let min = r.min(g).min(b);
        let chroma = max - min;
        let v = max / 255.0;
        if chroma <= 0.0 || max <= 0.0 {
            return Self {
                h_deg: 0.0,
                s: 0.0,
                v,
            };
        }
        let sector = if max == r {
            (g - b) / chroma
        } else if max == g {
            (b - r) / chroma + 2.0
        } else {
            (r - g) / chroma + 4.0
        };
        let mut h_deg = 60.0 * sector;
        if h_deg < 0.0 {
            h_deg += 360.0;
        }
        if h_deg >= 360.0 {
            h_deg -= 360.0;
        }
        Self {
            h_deg,
            s: chroma / max,
            v,
        }
    }

    /// Network inputs: hue, saturation and value each scaled to 0..=1.
    pub fn normalized(self) -> [f64; 3] {
        [
            f64::from(self.h_deg) / 360.0,
            f64::from(self.s),
            f64::from(self.v),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hsv_of_primaries_and_greys() {
        let close = |a: Hsv, h: f32, s: f32, v: f32| {
            (a.h_deg - h).abs() < 1e-3 && (a.s - s).abs() < 1e-6 && (a.v - v).abs() < 1e-6
        };
        assert!(close(Hsv::from_rgb([255, 0, 0]), 0.0, 1.0, 1.0));
        assert!(close(Hsv::from_rgb([0, 255, 0]), 120.0, 1.0, 1.0));
        assert!(close(Hsv::from_rgb([0, 0, 255]), 240.0, 1.0, 1.0));
        assert!(close(Hsv::from_rgb([255, 0, 255]), 300.0, 1.0, 1.0));
        assert!(close(Hsv::from_rgb([255, 0, 1]), 359.7647, 1.0, 1.0));
        assert!(close(Hsv::from_rgb([0, 0, 0]), 0.0, 0.0, 0.0));
        assert!(close(Hsv::from_rgb([51, 51, 51]), 0.0, 0.0, 0.2));
        // The renderer's orange ball at 1000 lux.
        let ball = Hsv::from_rgb([235, 102, 15]);
        assert!(
            (ball.h_deg - 23.727).abs() < 1e-2 && ball.s > 0.9,
            "{ball:?}"
        );
    }

    #[test]
    fn the_fast_conversion_agrees_with_the_exact_one() {
        for r in (0..=255).step_by(3) {
            for g in (0..=255).step_by(3) {
                for b in (0..=255).step_by(3) {
                    let fast = Hsv::from_rgb([r, g, b]);
                    let exact = Hsv::from_rgb_f32([r, g, b].map(f32::from));
                    let dh = (fast.h_deg - exact.h_deg).abs();
                    assert!(dh.min(360.0 - dh) < 1e-3, "{r} {g} {b}: {fast:?} {exact:?}");
                    assert!((fast.s - exact.s).abs() < 1e-6 && fast.v == exact.v);
                }
            }
        }
    }

    #[test]
    fn hue_stays_below_360_for_every_pixel() {
        for r in 0..=255 {
            for g in (0..=255).step_by(3) {
                for b in 0..=255 {
                    let hsv = Hsv::from_rgb([r, g, b]);
                    assert!((0.0..360.0).contains(&hsv.h_deg), "{r} {g} {b}: {hsv:?}");
                    assert!((0.0..=1.0).contains(&hsv.s) && (0.0..=1.0).contains(&hsv.v));
                }
            }
        }
    }
}
