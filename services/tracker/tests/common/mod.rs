//! Shared by the tests: noise.

use rand::RngExt;

/// A normally distributed sample (Box-Muller).
pub fn gaussian(rng: &mut impl rand::Rng, sigma: f64) -> f64 {
    let u: f64 = rng.random::<f64>().max(f64::MIN_POSITIVE);
    let v: f64 = rng.random();
    sigma * (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}
