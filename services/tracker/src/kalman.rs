//! The Kalman filter's two steps over nalgebra's fixed-size matrices, and what else the
//! robot and the ball filters share: they differ only in their state and how they
//! predict.

use nalgebra::{SMatrix, SVector};

/// A measurement older than the filter by more than this is not used, s.
pub(crate) const MAX_LATE_S: f64 = 0.05;

/// What a filter did with a measurement.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Outcome {
    /// Within the gate: used.
    Accepted,
    /// A ball's sudden change of velocity: velocity and sliding phase were reset.
    Kicked,
    /// Outside the gate: ignored.
    Outlier,
    /// Older than the filter's state by more than the filter can take back: ignored.
    Late,
}

/// How much earlier `time_ns` is than `state_ns`, s (0 if it is not earlier).
pub(crate) fn late_by(state_ns: u64, time_ns: u64) -> f64 {
    state_ns.saturating_sub(time_ns) as f64 * 1e-9
}

/// A Gaussian state estimate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Estimate<const N: usize> {
    /// The state.
    pub mean: SVector<f64, N>,
    /// Its covariance.
    pub covariance: SMatrix<f64, N, N>,
}

/// A measurement's deviation from the estimate, with what is needed to gate and apply it.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Innovation<const N: usize, const M: usize> {
    residual: SVector<f64, M>,
    observation: SMatrix<f64, M, N>,
    noise: SMatrix<f64, M, M>,
    covariance_inverse: SMatrix<f64, M, M>,
}

impl<const N: usize, const M: usize> Innovation<N, M> {
    /// Mahalanobis distance of the measurement from the prediction, in standard
    /// deviations.
    pub fn distance(&self) -> f64 {
        (self.residual.transpose() * self.covariance_inverse * self.residual)[(0, 0)]
            .max(0.0)
            .sqrt()
    }
}

impl<const N: usize> Estimate<N> {
    /// Time update: `x = F x` (done by the caller when the model is not linear),
    /// `P = F P Fᵀ + Q`.
    pub fn propagate_covariance(
        &mut self,
        transition: &SMatrix<f64, N, N>,
        process_noise: &SMatrix<f64, N, N>,
    ) {
        self.covariance = transition * self.covariance * transition.transpose() + process_noise;
        self.symmetrize();
    }

    /// The innovation of a measurement whose `residual` (measured minus `H x`, angles
    /// already wrapped) the caller computed; `None` if its covariance is singular.
    pub fn innovation<const M: usize>(
        &self,
        residual: SVector<f64, M>,
        observation: SMatrix<f64, M, N>,
        noise: SMatrix<f64, M, M>,
    ) -> Option<Innovation<N, M>> {
        let covariance = observation * self.covariance * observation.transpose() + noise;
        let covariance_inverse = covariance.try_inverse()?;
        residual
            .iter()
            .all(|v| v.is_finite())
            .then_some(Innovation {
                residual,
                observation,
                noise,
                covariance_inverse,
            })
    }

    /// Measurement update, in Joseph form so the covariance stays positive.
    pub fn correct<const M: usize>(&mut self, innovation: &Innovation<N, M>) {
        let h = &innovation.observation;
        let gain = self.covariance * h.transpose() * innovation.covariance_inverse;
        self.mean += gain * innovation.residual;
        let keep = SMatrix::<f64, N, N>::identity() - gain * h;
        self.covariance =
            keep * self.covariance * keep.transpose() + gain * innovation.noise * gain.transpose();
        self.symmetrize();
    }

    fn symmetrize(&mut self) {
        self.covariance = (self.covariance + self.covariance.transpose()) * 0.5;
    }
}

/// Process noise of one axis under white-noise acceleration of spectral density `psd`
/// over `dt`: the `(position, velocity)` block `psd [dt³/3, dt²/2; dt²/2, dt]`.
pub(crate) fn white_acceleration(psd: f64, dt: f64) -> [[f64; 2]; 2] {
    let (dt2, dt3) = (dt * dt, dt * dt * dt);
    [
        [psd * dt3 / 3.0, psd * dt2 / 2.0],
        [psd * dt2 / 2.0, psd * dt],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix1, Matrix1x2, Matrix2, Vector1, Vector2};

    #[test]
    fn a_measurement_pulls_the_estimate_by_the_ratio_of_variances() {
        let mut estimate = Estimate {
            mean: Vector2::new(0.0, 0.0),
            covariance: Matrix2::new(1.0, 0.0, 0.0, 1.0),
        };
        let innovation = estimate
            .innovation(
                Vector1::new(2.0),
                Matrix1x2::new(1.0, 0.0),
                Matrix1::new(1.0),
            )
            .expect("regular");
        assert!((innovation.distance() - 2.0 / 2f64.sqrt()).abs() < 1e-12);
        estimate.correct(&innovation);
        assert!((estimate.mean.x - 1.0).abs() < 1e-12);
        assert!((estimate.covariance[(0, 0)] - 0.5).abs() < 1e-12);
        assert_eq!(estimate.mean.y, 0.0);
    }

    #[test]
    fn a_nan_residual_is_no_innovation() {
        let estimate = Estimate {
            mean: Vector2::new(0.0, 0.0),
            covariance: Matrix2::identity(),
        };
        assert!(
            estimate
                .innovation(
                    Vector1::new(f64::NAN),
                    Matrix1x2::new(1.0, 0.0),
                    Matrix1::new(1.0)
                )
                .is_none()
        );
    }
}
