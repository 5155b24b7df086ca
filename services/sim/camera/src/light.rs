//! The luminance model of the crate docs: albedos, brightness, colour shift and the
//! uneven-lighting gain.

use field::Field;
use field::camera::CameraModel;
use nalgebra::Point2;

use crate::noise::SplitMix64;

/// What a surface is made of; each has a fixed albedo.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Material {
    /// The green carpet, inside and beyond the field lines.
    Carpet,
    /// The white field lines.
    Line,
    /// The goals' walls.
    Goal,
    /// The robots' black tops and sides.
    Robot,
    /// The yellow team's centre dot.
    Yellow,
    /// The blue team's centre dot.
    Blue,
    /// A green identification dot.
    Green,
    /// A pink identification dot.
    Pink,
    /// The orange ball.
    Ball,
}

impl Material {
    /// Linear RGB albedo, 0..1 per channel. 255 times it is what a pixel shows at
    /// 1000 lux under even lighting.
    pub const fn albedo(self) -> [f64; 3] {
        match self {
            Self::Carpet => [0.20, 0.42, 0.22],
            Self::Line => [0.82, 0.84, 0.82],
            Self::Goal => [0.60, 0.60, 0.62],
            Self::Robot => [0.07, 0.07, 0.08],
            Self::Yellow => [0.86, 0.78, 0.12],
            Self::Blue => [0.11, 0.27, 0.78],
            Self::Green => [0.15, 0.80, 0.28],
            Self::Pink => [0.91, 0.31, 0.62],
            Self::Ball => [0.92, 0.40, 0.06],
        }
    }
}

/// Exponent of the brightness curve `(lux / 1000)^GAMMA`.
pub const GAMMA: f64 = 0.8;

/// How far red rises and blue falls per unit of `1 - lux / 1000`.
pub const WARMTH: f64 = 0.15;

/// Brightness relative to 1000 lux: `(max(lux, 0) / 1000)^0.8`.
pub fn brightness(lux: f64) -> f64 {
    (lux.max(0.0) / 1000.0).powf(GAMMA)
}

/// Per-channel colour shift: `(1 + 0.15 t, 1, 1 - 0.15 t)` with
/// `t = clamp(1 - lux / 1000, -1, 1)`; warmer below 1000 lux, cooler above.
pub fn color_shift(lux: f64) -> [f64; 3] {
    let t = (1.0 - lux.max(0.0) / 1000.0).clamp(-1.0, 1.0);
    [1.0 + WARMTH * t, 1.0, 1.0 - WARMTH * t]
}

/// 8-bit value per unit albedo and gain at `lux`: `255 B(lux) S_c(lux)`.
pub fn exposure(lux: f64) -> [f64; 3] {
    let brightness = brightness(lux);
    color_shift(lux).map(|shift| 255.0 * brightness * shift)
}

/// What a pixel of `material` shows at `lux` with uneven-lighting gain `gain`, before
/// noise: each channel rounded to the nearest integer and saturated to 0..=255.
pub fn pixel_value(material: Material, lux: f64, gain: f64) -> [u8; 3] {
    let exposure = exposure(lux);
    std::array::from_fn(|c| to_u8(material.albedo()[c] * exposure[c] * gain))
}

/// Rounds to the nearest integer and saturates to 0..=255 (NaN gives 0).
pub(crate) fn to_u8(value: f64) -> u8 {
    (value + 0.5) as u8
}

/// Number of lamps over the field.
const LAMPS: usize = 4;
/// Weight of the lamps' hot spots in the gain.
const HOT_SPOT: f64 = 0.4;
/// Weight of the vignetting in the gain.
const VIGNETTING: f64 = 0.5;

/// One lamp's hot spot on the carpet.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Lamp {
    center: Point2<f64>,
    weight: f64,
    sigma_m: f64,
}

/// The uneven-lighting gain `G(p, q)` of the crate docs for one camera.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Lighting {
    strength: f64,
    lamps: [Lamp; LAMPS],
    image_center_px: Point2<f64>,
    half_diagonal_px: f64,
}

impl Lighting {
    /// Lamps placed from `seed` over `field`, vignetting of `camera`, at `strength`
    /// (`uneven_lighting`).
    pub(crate) fn new(field: &Field, camera: &CameraModel, strength: f64, seed: u64) -> Self {
        let (wall_x, wall_y) = field.wall_extent();
        let mut random = SplitMix64::new(seed ^ 0x6c61_6d70_7320_6f6e);
        let lamps = std::array::from_fn(|_| Lamp {
            center: Point2::new(
                wall_x * (2.0 * random.uniform() - 1.0),
                wall_y * (2.0 * random.uniform() - 1.0),
            ),
            weight: 0.5 + 0.5 * random.uniform(),
            sigma_m: 0.75 + 0.75 * random.uniform(),
        });
        let (width, height) = (f64::from(camera.width), f64::from(camera.height));
        Self {
            strength,
            lamps,
            image_center_px: Point2::new(width / 2.0, height / 2.0),
            half_diagonal_px: width.hypot(height) / 2.0,
        }
    }

    /// True if the gain is 1 everywhere.
    pub(crate) fn is_even(&self) -> bool {
        self.strength == 0.0
    }

    /// `G(p, q) = max(0, 1 + u (0.4 H(p) - 0.5 rho(q)^2))` at field point `point` seen at
    /// image point `pixel`.
    pub(crate) fn gain(&self, point: Point2<f64>, pixel: Point2<f64>) -> f64 {
        if self.is_even() {
            return 1.0;
        }
        let hot: f64 = self
            .lamps
            .iter()
            .map(|lamp| {
                let d2 = (point - lamp.center).norm_squared();
                lamp.weight * (-d2 / (2.0 * lamp.sigma_m * lamp.sigma_m)).exp()
            })
            .sum();
        let rho = (pixel - self.image_center_px).norm() / self.half_diagonal_px;
        (1.0 + self.strength * (HOT_SPOT * hot - VIGNETTING * rho * rho)).max(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_at_1000_lux_are_255_times_the_albedo() {
        assert_eq!(pixel_value(Material::Carpet, 1000.0, 1.0), [51, 107, 56]);
        assert_eq!(pixel_value(Material::Yellow, 1000.0, 1.0), [219, 199, 31]);
        assert_eq!(pixel_value(Material::Ball, 1000.0, 1.0), [235, 102, 15]);
        assert_eq!(pixel_value(Material::Pink, 1000.0, 1.0), [232, 79, 158]);
        assert_eq!(pixel_value(Material::Line, 2000.0, 1.0), [255, 255, 255]);
        assert_eq!(pixel_value(Material::Robot, 0.0, 1.0), [0, 0, 0]);
    }

    #[test]
    fn brightness_and_shift_follow_the_formulas() {
        // 0.4^0.8 = exp(0.8 ln 0.4).
        assert!((brightness(400.0) - 0.480_450).abs() < 1e-6);
        assert_eq!(brightness(1000.0), 1.0);
        let [r, g, b] = color_shift(400.0);
        assert!((r - 1.09).abs() < 1e-12 && g == 1.0 && (b - 0.91).abs() < 1e-12);
        assert_eq!(color_shift(5000.0), [0.85, 1.0, 1.15]);
        assert_eq!(color_shift(f64::NAN), [1.15, 1.0, 0.85]);
    }

    #[test]
    fn markers_stay_apart_from_400_to_1600_lux() {
        // Yellow, orange and pink differ by at least 30 levels in some channel at every
        // lux level and any gain the default uneven lighting gives (0.875..1.1).
        for lux in [400.0, 600.0, 1000.0, 1600.0] {
            for gain in [0.875, 1.0, 1.1] {
                let value = |m| pixel_value(m, lux, gain).map(i32::from);
                let [yellow, ball, pink] =
                    [Material::Yellow, Material::Ball, Material::Pink].map(value);
                for (a, b) in [(yellow, ball), (yellow, pink), (ball, pink)] {
                    let apart = (0..3).map(|c| (a[c] - b[c]).abs()).max().unwrap_or(0);
                    assert!(apart >= 30, "{lux} lux, gain {gain}: {a:?} vs {b:?}");
                }
            }
        }
    }
}
