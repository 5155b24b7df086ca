//! One robot's Kalman filter: position and heading and their rates under a
//! constant-velocity model. Robots accelerate hard, so the model stays simple and the
//! process noise covers what it leaves out; the heading is an angle, so its innovation
//! and its state are wrapped to (-pi, pi].

use field::wrap_angle;
use nalgebra::{
    Matrix2, Matrix2x6, Matrix3, Matrix3x6, Matrix6, Point2, Vector2, Vector3, Vector6,
};

use crate::TrackerConfig;
use crate::kalman::{Estimate, Innovation, MAX_LATE_S, Outcome, late_by, white_acceleration};

/// Standard deviation of a new track's velocity, m/s.
const INITIAL_VELOCITY_STD: f64 = 2.0;
/// Standard deviation of a new track's angular velocity, rad/s.
const INITIAL_ANGULAR_VELOCITY_STD: f64 = 10.0;

/// The robot filter's noise and gate, from [`TrackerConfig`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotSettings {
    /// Measurement noise of the position, m.
    pub position_noise_m: f64,
    /// Measurement noise of the heading, rad.
    pub heading_noise_rad: f64,
    /// Growth of the velocity's variance, m²/s³.
    pub acceleration_psd: f64,
    /// Growth of the angular velocity's variance, rad²/s³.
    pub angular_acceleration_psd: f64,
    /// Outlier gate, Mahalanobis distance.
    pub gate: f64,
}

impl From<&TrackerConfig> for RobotSettings {
    fn from(config: &TrackerConfig) -> Self {
        Self {
            position_noise_m: config.robot_position_noise_m,
            heading_noise_rad: config.robot_heading_noise_rad,
            acceleration_psd: config.robot_acceleration_psd,
            angular_acceleration_psd: config.robot_angular_acceleration_psd,
            gate: config.gate,
        }
    }
}

/// A robot's filtered state at one time, field-fixed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotEstimate {
    /// Position of its centre.
    pub position: Point2<f64>,
    /// Heading, counter-clockwise from +x, in (-pi, pi].
    pub heading: f64,
    /// Velocity.
    pub velocity: Vector2<f64>,
    /// Angular velocity, counter-clockwise.
    pub angular_velocity: f64,
}

/// The Kalman filter of one robot. State: `[x, y, heading, vx, vy, angular velocity]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotFilter {
    estimate: Estimate<6>,
    time_ns: u64,
}

impl RobotFilter {
    /// A filter starting at a first detection, at rest. Without a measured heading, the
    /// heading starts at 0 and as uncertain as an angle can be.
    pub fn new(
        position: Point2<f64>,
        heading: Option<f64>,
        time_ns: u64,
        settings: &RobotSettings,
    ) -> Self {
        let heading_variance = match heading {
            Some(_) => settings.heading_noise_rad.powi(2),
            None => std::f64::consts::PI.powi(2),
        };
        let position_variance = settings.position_noise_m.powi(2);
        Self {
            estimate: Estimate {
                mean: Vector6::new(
                    position.x,
                    position.y,
                    wrap_angle(heading.unwrap_or(0.0)),
                    0.0,
                    0.0,
                    0.0,
                ),
                covariance: Matrix6::from_diagonal(&Vector6::new(
                    position_variance,
                    position_variance,
                    heading_variance,
                    INITIAL_VELOCITY_STD.powi(2),
                    INITIAL_VELOCITY_STD.powi(2),
                    INITIAL_ANGULAR_VELOCITY_STD.powi(2),
                )),
            },
            time_ns,
        }
    }

    /// Time of the state, `CLOCK_MONOTONIC` ns.
    pub fn time_ns(&self) -> u64 {
        self.time_ns
    }

    /// The state at its own time.
    pub fn estimate(&self) -> RobotEstimate {
        let x = &self.estimate.mean;
        RobotEstimate {
            position: Point2::new(x[0], x[1]),
            heading: x[2],
            velocity: Vector2::new(x[3], x[4]),
            angular_velocity: x[5],
        }
    }

    /// The state predicted to `time_ns` (the state itself if that is earlier).
    pub fn predicted(&self, time_ns: u64, settings: &RobotSettings) -> RobotEstimate {
        let mut ahead = *self;
        ahead.predict(time_ns, settings);
        ahead.estimate()
    }

    /// Standard deviation of the position along its most uncertain direction, m.
    pub fn position_std(&self) -> f64 {
        let block = self
            .estimate
            .covariance
            .fixed_view::<2, 2>(0, 0)
            .into_owned();
        block.symmetric_eigenvalues().max().max(0.0).sqrt()
    }

    /// Mahalanobis distance of a detection from the prediction to its time;
    /// infinite when it cannot be compared (late or not finite).
    pub fn distance(
        &self,
        position: Point2<f64>,
        heading: Option<f64>,
        time_ns: u64,
        settings: &RobotSettings,
    ) -> f64 {
        self.prepared(position, heading, time_ns, settings)
            .map_or(f64::INFINITY, |(_, prepared)| prepared.distance())
    }

    /// Uses a detection if it lies within the gate.
    pub fn update(
        &mut self,
        position: Point2<f64>,
        heading: Option<f64>,
        time_ns: u64,
        settings: &RobotSettings,
    ) -> Outcome {
        if late_by(self.time_ns, time_ns) > MAX_LATE_S {
            return Outcome::Late;
        }
        let Some((mut ahead, prepared)) = self.prepared(position, heading, time_ns, settings)
        else {
            return Outcome::Outlier;
        };
        if prepared.distance() > settings.gate {
            return Outcome::Outlier;
        }
        prepared.apply(&mut ahead.estimate);
        ahead.estimate.mean[2] = wrap_angle(ahead.estimate.mean[2]);
        *self = ahead;
        Outcome::Accepted
    }

    /// Moves the state forward to `time_ns`; no-op for earlier times.
    fn predict(&mut self, time_ns: u64, settings: &RobotSettings) {
        let Some(elapsed) = time_ns.checked_sub(self.time_ns) else {
            return;
        };
        let dt = elapsed as f64 * 1e-9;
        let mut transition = Matrix6::identity();
        let mut noise = Matrix6::zeros();
        for (axis, psd) in [
            (0, settings.acceleration_psd),
            (1, settings.acceleration_psd),
            (2, settings.angular_acceleration_psd),
        ] {
            transition[(axis, axis + 3)] = dt;
            let block = white_acceleration(psd, dt);
            for (row, col) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                noise[(axis + 3 * row, axis + 3 * col)] = block[row][col];
            }
        }
        self.estimate.mean = transition * self.estimate.mean;
        self.estimate.mean[2] = wrap_angle(self.estimate.mean[2]);
        self.estimate.propagate_covariance(&transition, &noise);
        self.time_ns = time_ns;
    }

    /// The filter at the detection's time and the detection's innovation. A detection
    /// slightly older than the state is moved forward along the estimated velocity.
    fn prepared(
        &self,
        position: Point2<f64>,
        heading: Option<f64>,
        time_ns: u64,
        settings: &RobotSettings,
    ) -> Option<(Self, Prepared)> {
        let late_s = late_by(self.time_ns, time_ns);
        if late_s > MAX_LATE_S {
            return None;
        }
        let mut ahead = *self;
        ahead.predict(time_ns, settings);
        let x = &ahead.estimate.mean;
        let position = position + Vector2::new(x[3], x[4]) * late_s;
        let position_variance = settings.position_noise_m.powi(2);
        let prepared = match heading {
            Some(heading) => {
                let residual = Vector3::new(
                    position.x - x[0],
                    position.y - x[1],
                    wrap_angle(heading + x[5] * late_s - x[2]),
                );
                let mut observation = Matrix3x6::zeros();
                observation
                    .fixed_view_mut::<3, 3>(0, 0)
                    .fill_with_identity();
                let noise = Matrix3::from_diagonal(&Vector3::new(
                    position_variance,
                    position_variance,
                    settings.heading_noise_rad.powi(2),
                ));
                Prepared::Full(ahead.estimate.innovation(residual, observation, noise)?)
            }
            None => {
                let residual = Vector2::new(position.x - x[0], position.y - x[1]);
                let mut observation = Matrix2x6::zeros();
                observation
                    .fixed_view_mut::<2, 2>(0, 0)
                    .fill_with_identity();
                let noise = Matrix2::identity() * position_variance;
                Prepared::Position(ahead.estimate.innovation(residual, observation, noise)?)
            }
        };
        Some((ahead, prepared))
    }
}

/// A robot measurement with or without its heading.
enum Prepared {
    Full(Innovation<6, 3>),
    Position(Innovation<6, 2>),
}

impl Prepared {
    fn distance(&self) -> f64 {
        match self {
            Self::Full(innovation) => innovation.distance(),
            Self::Position(innovation) => innovation.distance(),
        }
    }

    fn apply(&self, estimate: &mut Estimate<6>) {
        match self {
            Self::Full(innovation) => estimate.correct(innovation),
            Self::Position(innovation) => estimate.correct(innovation),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings() -> RobotSettings {
        RobotSettings::from(&TrackerConfig::default())
    }

    #[test]
    fn heading_innovation_wraps_across_pi() {
        let settings = settings();
        let mut filter = RobotFilter::new(Point2::origin(), Some(3.1), 0, &settings);
        // -3.1 is 0.08 rad from 3.1 the short way round, not 6.2.
        let outcome = filter.update(Point2::origin(), Some(-3.1), 16_000_000, &settings);
        assert_eq!(outcome, Outcome::Accepted);
        let heading = filter.estimate().heading;
        assert!(heading.abs() > 3.09, "heading {heading} went the long way");
    }

    #[test]
    fn a_far_detection_is_an_outlier_and_a_late_one_is_late() {
        let settings = settings();
        let mut filter = RobotFilter::new(Point2::origin(), Some(0.0), 1_000_000_000, &settings);
        let far = Point2::new(2.0, 0.0);
        assert_eq!(
            filter.update(far, Some(0.0), 1_016_000_000, &settings),
            Outcome::Outlier
        );
        assert_eq!(filter.estimate().position, Point2::origin());
        assert_eq!(
            filter.update(Point2::origin(), Some(0.0), 900_000_000, &settings),
            Outcome::Late
        );
    }

    #[test]
    fn prediction_moves_along_the_velocity() {
        let settings = settings();
        let mut filter = RobotFilter::new(Point2::origin(), Some(0.0), 0, &settings);
        for step in 1..=60u64 {
            let t = step as f64 / 60.0;
            let outcome = filter.update(
                Point2::new(t, 0.0),
                Some(0.5 * t),
                (t * 1e9) as u64,
                &settings,
            );
            assert_eq!(outcome, Outcome::Accepted);
        }
        let ahead = filter.predicted(1_100_000_000, &settings);
        assert!((ahead.position.x - 1.1).abs() < 0.01, "{ahead:?}");
        assert!((ahead.heading - 0.55).abs() < 0.01, "{ahead:?}");
        assert!((ahead.velocity.x - 1.0).abs() < 0.05, "{ahead:?}");
    }
}
