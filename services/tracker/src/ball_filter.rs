//! The ball's Kalman filter: position and velocity, predicted by the league's two-phase
//! model (a kicked ball slides, decelerating fast, until it has lost `1 - k_switch` of
//! its kick speed, then rolls, decelerating slowly, to a stop).
//!
//! A kick is a jump of the velocity that no filter follows in time: a detection
//! outside the gate that the ball could still have reached since it was last seen at
//! no more than the maximum speed is taken as a kick. The velocity is reset from the
//! displacement and the sliding phase starts again. Anything farther is an outlier.

use ipc_types::BallModel;
use nalgebra::{Matrix2, Matrix2x4, Matrix4, Point2, Vector2, Vector4};

use crate::kalman::{Estimate, Innovation, MAX_LATE_S, Outcome, late_by, white_acceleration};
use crate::{ConfigError, TrackerConfig};

/// Standard deviation of a new track's velocity, m/s.
const INITIAL_VELOCITY_STD: f64 = 2.0;
/// Velocity uncertainty after a kick, at least this, m/s (the reset velocity is
/// averaged over a frame the kick happened in).
const KICK_VELOCITY_STD: f64 = 1.0;
/// Slower than this the ball is at rest, m/s.
const REST_SPEED: f64 = 1e-3;

/// The league's straight two-phase ball model, checked and in `f64`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoPhase {
    acc_slide: f64,
    acc_roll: f64,
    k_switch: f64,
}

impl TwoPhase {
    /// The straight part of a ball model; the accelerations must be negative and
    /// `k_switch` in (0, 1].
    pub fn new(model: &BallModel) -> Result<Self, ConfigError> {
        let check = |key: &'static str, value: f64, ok: bool, expected: &'static str| {
            if ok && value.is_finite() {
                Ok(value)
            } else {
                Err(ConfigError::Geometry {
                    key,
                    value,
                    expected,
                })
            }
        };
        let negative = "must be a negative deceleration in m/s² (at most 100)";
        Ok(Self {
            acc_slide: check(
                "ball_model.acc_slide",
                model.acc_slide,
                (-100.0..0.0).contains(&model.acc_slide),
                negative,
            )?,
            acc_roll: check(
                "ball_model.acc_roll",
                model.acc_roll,
                (-100.0..0.0).contains(&model.acc_roll),
                negative,
            )?,
            k_switch: check(
                "ball_model.k_switch",
                model.k_switch,
                model.k_switch > 0.0 && model.k_switch <= 1.0,
                "must be in (0, 1]",
            )?,
        })
    }

    /// Position, velocity and phase `dt` seconds on. The ball decelerates along its
    /// direction of motion and stops; it never turns back.
    pub fn advance(
        &self,
        position: Point2<f64>,
        velocity: Vector2<f64>,
        phase: BallPhase,
        dt: f64,
    ) -> (Point2<f64>, Vector2<f64>, BallPhase) {
        let speed = velocity.norm();
        if speed < REST_SPEED || dt <= 0.0 {
            return (position, velocity, phase);
        }
        let direction = velocity / speed;
        let (mut speed, mut left, mut travelled, mut phase) = (speed, dt, 0.0, phase);
        if let BallPhase::Sliding { kick_speed } = phase {
            let switch = self.k_switch * kick_speed;
            let step = ((speed - switch) / -self.acc_slide).clamp(0.0, left);
            travelled += speed * step + 0.5 * self.acc_slide * step * step;
            speed = (speed + self.acc_slide * step).max(0.0);
            left -= step;
            if left > 0.0 || speed <= switch {
                phase = BallPhase::Rolling;
            }
        }
        if phase == BallPhase::Rolling {
            let step = (speed / -self.acc_roll).min(left);
            travelled += speed * step + 0.5 * self.acc_roll * step * step;
            speed = (speed + self.acc_roll * step).max(0.0);
        }
        (position + direction * travelled, direction * speed, phase)
    }
}

/// Which deceleration applies to the ball.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BallPhase {
    /// Kicked at `kick_speed` and still sliding.
    Sliding {
        /// Speed right after the kick, m/s.
        kick_speed: f64,
    },
    /// Rolling (or at rest).
    Rolling,
}

/// The ball filter's model, noise and gates, from [`TrackerConfig`] and the geometry's
/// ball model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BallSettings {
    /// Deceleration model.
    pub model: TwoPhase,
    /// Measurement noise of the position, m.
    pub position_noise_m: f64,
    /// Growth of the velocity's variance beyond the model, m²/s³.
    pub acceleration_psd: f64,
    /// Outlier (or kick) gate, Mahalanobis distance.
    pub gate: f64,
    /// The fastest a ball plausibly moves, m/s.
    pub max_speed: f64,
    /// Detections closer in time than this are one time slot, s: no kick between them.
    pub merge_window_s: f64,
}

impl BallSettings {
    /// Settings from the configuration and a checked ball model.
    pub fn new(config: &TrackerConfig, model: TwoPhase) -> Self {
        Self {
            model,
            position_noise_m: config.ball_position_noise_m,
            acceleration_psd: config.ball_acceleration_psd,
            gate: config.gate,
            max_speed: config.max_ball_speed,
            merge_window_s: config.merge_window_ms / 1e3,
        }
    }
}

/// The ball's filtered state at one time, field-fixed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BallEstimate {
    /// Position on the field.
    pub position: Point2<f64>,
    /// Velocity.
    pub velocity: Vector2<f64>,
    /// Sliding or rolling.
    pub phase: BallPhase,
}

/// How a detection relates to a ball filter, before it is used.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BallMatch {
    /// Within the gate, at this Mahalanobis distance.
    Fits(f64),
    /// Outside the gate but within reach: a kick, this far from the last detection, m.
    Kick(f64),
    /// Neither.
    Outlier,
}

/// The Kalman filter of one ball candidate. State: `[x, y, vx, vy]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BallFilter {
    estimate: Estimate<4>,
    time_ns: u64,
    phase: BallPhase,
    /// The last detection used, and its time.
    last_seen: (Point2<f64>, u64),
    last_kick_ns: Option<u64>,
    kicks: u32,
}

impl BallFilter {
    /// A filter starting at a first detection, at rest and rolling.
    pub fn new(position: Point2<f64>, time_ns: u64, settings: &BallSettings) -> Self {
        let position_variance = settings.position_noise_m.powi(2);
        let velocity_variance = INITIAL_VELOCITY_STD.powi(2);
        Self {
            estimate: Estimate {
                mean: Vector4::new(position.x, position.y, 0.0, 0.0),
                covariance: Matrix4::from_diagonal(&Vector4::new(
                    position_variance,
                    position_variance,
                    velocity_variance,
                    velocity_variance,
                )),
            },
            time_ns,
            phase: BallPhase::Rolling,
            last_seen: (position, time_ns),
            last_kick_ns: None,
            kicks: 0,
        }
    }

    /// Time of the state, `CLOCK_MONOTONIC` ns.
    pub fn time_ns(&self) -> u64 {
        self.time_ns
    }

    /// The state at its own time.
    pub fn estimate(&self) -> BallEstimate {
        let x = &self.estimate.mean;
        BallEstimate {
            position: Point2::new(x[0], x[1]),
            velocity: Vector2::new(x[2], x[3]),
            phase: self.phase,
        }
    }

    /// The state predicted to `time_ns` (the state itself if that is earlier).
    pub fn predicted(&self, time_ns: u64, settings: &BallSettings) -> BallEstimate {
        let mut ahead = *self;
        ahead.predict(time_ns, settings);
        ahead.estimate()
    }

    /// When the last kick happened, as estimated: midway between the detections before
    /// and after it.
    pub fn last_kick_ns(&self) -> Option<u64> {
        self.last_kick_ns
    }

    /// Kicks detected so far.
    pub fn kicks(&self) -> u32 {
        self.kicks
    }

    /// How a detection at `time_ns` relates to this filter.
    pub fn classify(
        &self,
        position: Point2<f64>,
        time_ns: u64,
        settings: &BallSettings,
    ) -> BallMatch {
        match self.prepared(position, time_ns, settings) {
            Some((_, innovation)) if innovation.distance() <= settings.gate => {
                BallMatch::Fits(innovation.distance())
            }
            Some(_) => {
                let (seen_at, seen_ns) = self.last_seen;
                let since_s = time_ns.saturating_sub(seen_ns) as f64 * 1e-9;
                let jump = (position - seen_at).norm();
                let reach = settings.max_speed * since_s + 3.0 * settings.position_noise_m;
                if since_s > settings.merge_window_s && jump <= reach {
                    BallMatch::Kick(jump)
                } else {
                    BallMatch::Outlier
                }
            }
            None => BallMatch::Outlier,
        }
    }

    /// Uses a detection: a normal update within the gate, a reset of the velocity and
    /// the phase on a kick, nothing for an outlier or a late detection.
    pub fn update(
        &mut self,
        position: Point2<f64>,
        time_ns: u64,
        settings: &BallSettings,
    ) -> Outcome {
        if late_by(self.time_ns, time_ns) > MAX_LATE_S {
            return Outcome::Late;
        }
        match self.classify(position, time_ns, settings) {
            BallMatch::Fits(_) => {
                let Some((mut ahead, innovation)) = self.prepared(position, time_ns, settings)
                else {
                    return Outcome::Outlier;
                };
                ahead.estimate.correct(&innovation);
                if let (BallPhase::Sliding { .. }, Some(kicked_ns)) =
                    (ahead.phase, self.last_kick_ns)
                {
                    // The speed of the kick, taken back from the newest estimate: the
                    // velocity reset at the kick is only a first guess.
                    let sliding_s = time_ns.saturating_sub(kicked_ns) as f64 * 1e-9;
                    let speed = ahead.estimate().velocity.norm();
                    ahead.phase = BallPhase::Sliding {
                        kick_speed: speed - settings.model.acc_slide * sliding_s,
                    };
                }
                ahead.last_seen = (position, time_ns.max(self.last_seen.1));
                *self = ahead;
                Outcome::Accepted
            }
            BallMatch::Kick(_) => {
                self.kick(position, time_ns, settings);
                Outcome::Kicked
            }
            BallMatch::Outlier => Outcome::Outlier,
        }
    }

    /// Restarts the velocity from the displacement since the last detection, taking the
    /// kick to have happened midway (until then the ball kept its old velocity).
    fn kick(&mut self, position: Point2<f64>, time_ns: u64, settings: &BallSettings) {
        let (seen_at, seen_ns) = self.last_seen;
        let half_s = time_ns.saturating_sub(seen_ns) as f64 * 1e-9 / 2.0;
        let kicked_at = seen_at + self.estimate().velocity * half_s;
        let mut velocity = (position - kicked_at) / half_s;
        if velocity.norm() > settings.max_speed {
            velocity *= settings.max_speed / velocity.norm();
        }
        let speed = velocity.norm();
        let position_variance = settings.position_noise_m.powi(2);
        let velocity_variance = speed.max(KICK_VELOCITY_STD).powi(2);
        self.estimate = Estimate {
            mean: Vector4::new(position.x, position.y, velocity.x, velocity.y),
            covariance: Matrix4::from_diagonal(&Vector4::new(
                position_variance,
                position_variance,
                velocity_variance,
                velocity_variance,
            )),
        };
        self.time_ns = time_ns;
        self.phase = BallPhase::Sliding { kick_speed: speed };
        self.last_seen = (position, time_ns);
        self.last_kick_ns = Some(seen_ns + (half_s * 1e9) as u64);
        self.kicks += 1;
    }

    /// Moves the state forward to `time_ns` by the two-phase model; no-op for earlier
    /// times. The covariance is propagated as for constant velocity.
    fn predict(&mut self, time_ns: u64, settings: &BallSettings) {
        let Some(elapsed) = time_ns.checked_sub(self.time_ns) else {
            return;
        };
        let dt = elapsed as f64 * 1e-9;
        let now = self.estimate();
        let (position, velocity, phase) =
            settings
                .model
                .advance(now.position, now.velocity, self.phase, dt);
        self.estimate.mean = Vector4::new(position.x, position.y, velocity.x, velocity.y);
        self.phase = phase;
        let mut transition = Matrix4::identity();
        let mut noise = Matrix4::zeros();
        let block = white_acceleration(settings.acceleration_psd, dt);
        for axis in 0..2 {
            transition[(axis, axis + 2)] = dt;
            for (row, col) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                noise[(axis + 2 * row, axis + 2 * col)] = block[row][col];
            }
        }
        self.estimate.propagate_covariance(&transition, &noise);
        self.time_ns = time_ns;
    }

    /// The filter at the detection's time and the detection's innovation; a detection
    /// slightly older than the state is moved forward along the estimated velocity.
    fn prepared(
        &self,
        position: Point2<f64>,
        time_ns: u64,
        settings: &BallSettings,
    ) -> Option<(Self, Innovation<4, 2>)> {
        let late_s = late_by(self.time_ns, time_ns);
        if late_s > MAX_LATE_S {
            return None;
        }
        let mut ahead = *self;
        ahead.predict(time_ns, settings);
        let x = &ahead.estimate.mean;
        let position = position + Vector2::new(x[2], x[3]) * late_s;
        let residual = Vector2::new(position.x - x[0], position.y - x[1]);
        let observation = Matrix2x4::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0);
        let noise = Matrix2::identity() * settings.position_noise_m.powi(2);
        let innovation = ahead.estimate.innovation(residual, observation, noise)?;
        Some((ahead, innovation))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> TwoPhase {
        TwoPhase::new(&BallModel {
            acc_slide: -3.6,
            acc_roll: -0.35,
            k_switch: 0.69,
            ..BallModel::default()
        })
        .expect("valid model")
    }

    #[test]
    fn advance_slides_then_rolls_then_stops() {
        let model = model();
        let kicked = BallPhase::Sliding { kick_speed: 5.0 };
        // Sliding lasts (5 - 3.45) / 3.6 s.
        let slide_time = (5.0 - 0.69 * 5.0) / 3.6;
        let (p, v, phase) = model.advance(Point2::origin(), Vector2::new(5.0, 0.0), kicked, 0.1);
        assert_eq!(phase, kicked);
        assert!((v.x - (5.0 - 0.36)).abs() < 1e-6);
        assert!((p.x - (0.5 - 0.5 * 3.6 * 0.01)).abs() < 1e-6);
        let (p, v, phase) = model.advance(Point2::origin(), Vector2::new(5.0, 0.0), kicked, 1.0);
        assert_eq!(phase, BallPhase::Rolling);
        let roll = 1.0 - slide_time;
        assert!((v.x - (3.45 - 0.35 * roll)).abs() < 1e-6, "{v}");
        let expected = 5.0 * slide_time - 0.5 * 3.6 * slide_time.powi(2) + 3.45 * roll
            - 0.5 * 0.35 * roll * roll;
        assert!((p.x - expected).abs() < 1e-6);
        let (p, v, _) = model.advance(
            Point2::origin(),
            Vector2::new(0.0, -0.7),
            BallPhase::Rolling,
            10.0,
        );
        assert_eq!(v, Vector2::zeros());
        assert!(
            (p.y + 0.7 * 0.7 / (2.0 * 0.35)).abs() < 1e-6,
            "stops after v²/2a"
        );
    }

    #[test]
    fn bad_models_are_named() {
        let error = TwoPhase::new(&BallModel {
            acc_slide: 3.6,
            acc_roll: -0.35,
            k_switch: 0.69,
            ..BallModel::default()
        })
        .expect_err("positive deceleration");
        assert!(error.to_string().contains("acc_slide"), "{error}");
        assert!(
            TwoPhase::new(&bytemuck::Zeroable::zeroed()).is_err(),
            "all zero"
        );
        assert!(
            TwoPhase::new(&BallModel::default()).is_ok(),
            "the league's ball"
        );
        assert!(
            TwoPhase::new(&BallModel {
                acc_slide: -3.6,
                acc_roll: f64::NAN,
                k_switch: 0.69,
                ..BallModel::default()
            })
            .is_err()
        );
    }

    #[test]
    fn a_jump_of_metres_is_an_outlier_and_a_step_in_reach_is_a_kick() {
        let settings = BallSettings::new(&TrackerConfig::default(), model());
        let mut filter = BallFilter::new(Point2::origin(), 0, &settings);
        for step in 1..=10u64 {
            assert_eq!(
                filter.update(Point2::origin(), step * 16_000_000, &settings),
                Outcome::Accepted
            );
        }
        let t = 11 * 16_000_000;
        assert_eq!(
            filter.update(Point2::new(3.0, 0.0), t, &settings),
            Outcome::Outlier
        );
        assert_eq!(
            filter.update(Point2::new(0.05, 0.0), t, &settings),
            Outcome::Kicked
        );
        assert_eq!(filter.kicks(), 1);
        let estimate = filter.estimate();
        // Kicked midway: 5 cm in the last 8 ms.
        assert!((estimate.velocity.x - 0.05 / 0.008).abs() < 1e-9);
        assert!(matches!(estimate.phase, BallPhase::Sliding { .. }));
    }
}
