//! The four-wheel omnidirectional robot of the paper's section 4, shared by the
//! simulator (which moves it), the planner (which commands it) and the radio (which
//! enforces its limits).
//!
//! Wheels are numbered as in the paper's Fig. 5 and measured by `ϕ`, the angle of a
//! wheel's axle from the horizontal axis of its quadrant: wheel 1 front-left, wheel 2
//! back-left, wheel 3 back-right, wheel 4 front-right, in the robot frame with x
//! forward and y to the left. Each wheel drives along the counter-clockwise tangent at
//! its position, so a positive wheel speed turns the robot counter-clockwise.
//!
//! - Equation (2): `(a_x, a_y, R ω') = (1/M) C f`, forces of the wheels to body
//!   acceleration.
//! - Equation (3): `v = D (v_x, v_y, R ω)`, body velocity to wheel speeds.
//! - The pseudo-inverse of D turns measured wheel speeds back into body velocity.

#![forbid(unsafe_code)]

mod firmware;

pub use firmware::{Firmware, FirmwareGains, Setpoint};

use nalgebra::{Matrix3x4, Matrix4x3, Vector3, Vector4};
use serde::{Deserialize, Serialize};

/// A velocity in the robot's own frame: x forward, y to the left.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BodyVelocity {
    /// Forward speed, m/s.
    pub forward: f64,
    /// Speed to the left, m/s.
    pub left: f64,
    /// Angular speed, counter-clockwise, rad/s.
    pub angular: f64,
}

/// Speeds of the four wheels at their contact points, m/s, in wheel order 1..4.
pub type WheelSpeeds = [f64; 4];

/// The fastest a robot may kick the ball, flat or chipped, m/s (the league's rules).
pub const LEAGUE_MAX_KICK_SPEED_M_S: f64 = 6.5;

/// `limit` if it is a positive number, else 0.
fn usable(limit: f64) -> f64 {
    if limit.is_finite() && limit > 0.0 {
        limit
    } else {
        0.0
    }
}

/// What the robot can do at most.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Limits {
    /// Fastest wheel speed, m/s.
    pub max_wheel_speed: f64,
    /// Largest force one motor puts on the carpet, N.
    pub max_wheel_force: f64,
    /// Fastest the robot drives, m/s.
    pub max_speed: f64,
    /// Fastest the robot turns, rad/s.
    pub max_angular_speed: f64,
    /// Fastest flat kick; the rules allow 6.5 m/s.
    pub max_kick_speed: f64,
    /// Fastest chip kick, along its flight direction, m/s.
    pub max_chip_speed: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_wheel_speed: 4.0,
            max_wheel_force: 6.0,
            max_speed: 3.5,
            max_angular_speed: 10.0,
            max_kick_speed: 6.5,
            max_chip_speed: 5.0,
        }
    }
}

/// The robot's shape, mass and wheels.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RobotModel {
    /// `ϕ1..ϕ4`, degrees, each from the horizontal axis of its quadrant (paper Fig. 5).
    pub wheel_angles_deg: [f64; 4],
    /// Distance from the centre to the wheels' contact points, m (`R`).
    pub wheel_radius_from_center: f64,
    /// Mass, kg (`M`).
    pub mass: f64,
    /// Mass distribution: the moment of inertia is `α M R²` (`α`).
    pub alpha: f64,
    /// Radius of the round hull, m.
    pub hull_radius: f64,
    /// Distance from the centre to the flat front, m.
    pub front_distance: f64,
    /// Height of the robot, m.
    pub height: f64,
    /// What the robot can do at most.
    pub limits: Limits,
}

impl Default for RobotModel {
    fn default() -> Self {
        Self {
            wheel_angles_deg: [60.0, 45.0, 45.0, 60.0],
            wheel_radius_from_center: 0.08,
            mass: 2.5,
            alpha: 0.5,
            hull_radius: 0.09,
            front_distance: 0.065,
            height: 0.15,
            limits: Limits::default(),
        }
    }
}

impl RobotModel {
    /// Checks values that parse but make no sense (the `[robot]` section); the error
    /// names the key and its value. Every size, mass and limit must be a positive
    /// number, the wheels between 0 and 90 degrees, and no kick faster than the
    /// league's [`LEAGUE_MAX_KICK_SPEED_M_S`].
    pub fn validate(&self) -> Result<(), String> {
        for (k, angle) in self.wheel_angles_deg.iter().enumerate() {
            if !(angle.is_finite() && *angle > 0.0 && *angle < 90.0) {
                return Err(format!(
                    "robot.wheel_angles_deg[{k}] = {angle} must be between 0 and 90 degrees"
                ));
            }
        }
        let limits = &self.limits;
        let positive = [
            (
                "robot.wheel_radius_from_center",
                self.wheel_radius_from_center,
                "m",
            ),
            ("robot.mass", self.mass, "kg"),
            ("robot.alpha", self.alpha, ""),
            ("robot.hull_radius", self.hull_radius, "m"),
            ("robot.front_distance", self.front_distance, "m"),
            ("robot.height", self.height, "m"),
            (
                "robot.limits.max_wheel_speed",
                limits.max_wheel_speed,
                "m/s",
            ),
            ("robot.limits.max_wheel_force", limits.max_wheel_force, "N"),
            ("robot.limits.max_speed", limits.max_speed, "m/s"),
            (
                "robot.limits.max_angular_speed",
                limits.max_angular_speed,
                "rad/s",
            ),
            ("robot.limits.max_kick_speed", limits.max_kick_speed, "m/s"),
            ("robot.limits.max_chip_speed", limits.max_chip_speed, "m/s"),
        ];
        for (key, value, unit) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(
                    format!("{key} = {value} must be a positive number ({unit})")
                        .replace(" ()", ""),
                );
            }
        }
        for (key, value) in [
            ("robot.limits.max_kick_speed", limits.max_kick_speed),
            ("robot.limits.max_chip_speed", limits.max_chip_speed),
        ] {
            if value > LEAGUE_MAX_KICK_SPEED_M_S {
                return Err(format!(
                    "{key} = {value} m/s is above the league's {LEAGUE_MAX_KICK_SPEED_M_S} m/s"
                ));
            }
        }
        if self.front_distance > self.hull_radius {
            return Err(format!(
                "robot.front_distance = {} is beyond robot.hull_radius = {}",
                self.front_distance, self.hull_radius
            ));
        }
        Ok(())
    }

    /// `ϕ1..ϕ4` in radians.
    fn angles(&self) -> [f64; 4] {
        self.wheel_angles_deg.map(f64::to_radians)
    }

    /// The force coupling matrix C of equation (2).
    pub fn force_matrix(&self) -> Matrix3x4<f64> {
        let [p1, p2, p3, p4] = self.angles();
        let a = 1.0 / self.alpha;
        Matrix3x4::new(
            -p1.sin(),
            -p2.sin(),
            p3.sin(),
            p4.sin(),
            p1.cos(),
            -p2.cos(),
            -p3.cos(),
            p4.cos(),
            a,
            a,
            a,
            a,
        )
    }

    /// The velocity coupling matrix D of equation (3).
    pub fn velocity_matrix(&self) -> Matrix4x3<f64> {
        let [p1, p2, p3, p4] = self.angles();
        Matrix4x3::new(
            -p1.sin(),
            p1.cos(),
            1.0,
            -p2.sin(),
            -p2.cos(),
            1.0,
            p3.sin(),
            -p3.cos(),
            1.0,
            p4.sin(),
            p4.cos(),
            1.0,
        )
    }

    /// The pseudo-inverse `(DᵀD)⁻¹ Dᵀ`: wheel speeds to `(v_x, v_y, R ω)` in the
    /// least-squares sense (four wheels overdetermine three velocities).
    pub fn velocity_pseudo_inverse(&self) -> Matrix3x4<f64> {
        let d = self.velocity_matrix();
        // DᵀD is invertible for any four wheels not all on one line through the centre.
        (d.transpose() * d)
            .try_inverse()
            .map_or_else(Matrix3x4::zeros, |inverse| inverse * d.transpose())
    }

    /// Wheel speeds that give `body` (equation 3).
    pub fn wheel_speeds(&self, body: BodyVelocity) -> WheelSpeeds {
        let v = self.velocity_matrix()
            * Vector3::new(
                body.forward,
                body.left,
                self.wheel_radius_from_center * body.angular,
            );
        [v[0], v[1], v[2], v[3]]
    }

    /// The body velocity that best explains measured wheel speeds (odometry).
    pub fn body_velocity(&self, wheels: WheelSpeeds) -> BodyVelocity {
        let b = self.velocity_pseudo_inverse() * Vector4::from(wheels);
        BodyVelocity {
            forward: b[0],
            left: b[1],
            angular: b[2] / self.wheel_radius_from_center,
        }
    }

    /// Body acceleration from wheel forces (equation 2): forward and left in m/s², and
    /// angular in rad/s².
    pub fn body_acceleration(&self, forces: [f64; 4]) -> BodyVelocity {
        let a = self.force_matrix() * Vector4::from(forces) / self.mass;
        BodyVelocity {
            forward: a[0],
            left: a[1],
            angular: a[2] / self.wheel_radius_from_center,
        }
    }

    /// Scales `body` down, keeping its direction, until it is within the speed limits.
    /// A limit that is not a positive number (which [`RobotModel::validate`] refuses)
    /// allows no motion rather than any.
    pub fn clamp(&self, body: BodyVelocity) -> BodyVelocity {
        let limits = &self.limits;
        let max_speed = usable(limits.max_speed);
        let max_angular = usable(limits.max_angular_speed);
        let speed = body.forward.hypot(body.left);
        let linear = if speed > max_speed {
            max_speed / speed
        } else {
            1.0
        };
        // `max`/`min` rather than `clamp`, which panics on a bad limit.
        let angular = body.angular.max(-max_angular).min(max_angular);
        let clamped = BodyVelocity {
            forward: body.forward * linear,
            left: body.left * linear,
            angular,
        };
        let fastest = self
            .wheel_speeds(clamped)
            .iter()
            .fold(0.0_f64, |m, v| m.max(v.abs()));
        let max_wheel = usable(limits.max_wheel_speed);
        if fastest > max_wheel {
            let s = max_wheel / fastest;
            BodyVelocity {
                forward: clamped.forward * s,
                left: clamped.left * s,
                angular: clamped.angular * s,
            }
        } else {
            clamped
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix3;
    use proptest::prelude::*;

    #[test]
    fn a_model_that_makes_no_sense_is_refused_naming_the_key() {
        assert_eq!(RobotModel::default().validate(), Ok(()));
        type Spoil = fn(&mut RobotModel);
        let cases: [(Spoil, &str); 6] = [
            (
                |m| m.limits.max_kick_speed = 8.0,
                "robot.limits.max_kick_speed = 8 m/s is above",
            ),
            (
                |m| m.limits.max_angular_speed = f64::NAN,
                "robot.limits.max_angular_speed = NaN",
            ),
            (|m| m.limits.max_speed = -1.0, "robot.limits.max_speed = -1"),
            (
                |m| m.limits.max_chip_speed = f64::INFINITY,
                "robot.limits.max_chip_speed = inf",
            ),
            (|m| m.mass = 0.0, "robot.mass = 0"),
            (
                |m| m.wheel_angles_deg[2] = 95.0,
                "robot.wheel_angles_deg[2] = 95",
            ),
        ];
        for (spoil, says) in cases {
            let mut model = RobotModel::default();
            spoil(&mut model);
            let error = model.validate().expect_err(says);
            assert!(error.starts_with(says), "{error}");
        }
    }

    #[test]
    fn pseudo_inverse_undoes_d() {
        let model = RobotModel::default();
        let identity = model.velocity_pseudo_inverse() * model.velocity_matrix();
        assert!(
            (identity - Matrix3::identity()).abs().max() < 1e-12,
            "{identity}"
        );
    }

    #[test]
    fn c_is_d_transposed_with_the_inertia_row() {
        let model = RobotModel::default();
        let c = model.force_matrix();
        let d = model.velocity_matrix();
        for wheel in 0..4 {
            assert_eq!(c[(0, wheel)], d[(wheel, 0)]);
            assert_eq!(c[(1, wheel)], d[(wheel, 1)]);
            assert_eq!(c[(2, wheel)], 1.0 / model.alpha);
        }
    }

    #[test]
    fn matrices_follow_the_wheel_angles() {
        let model = RobotModel {
            wheel_angles_deg: [30.0, 50.0, 40.0, 20.0],
            ..RobotModel::default()
        };
        let d = model.velocity_matrix();
        let rad = f64::to_radians;
        assert!((d[(0, 0)] + rad(30.0).sin()).abs() < 1e-15);
        assert!((d[(1, 1)] + rad(50.0).cos()).abs() < 1e-15);
        assert!((d[(2, 0)] - rad(40.0).sin()).abs() < 1e-15);
        assert!((d[(3, 1)] - rad(20.0).cos()).abs() < 1e-15);
    }

    #[test]
    fn pure_rotation_turns_every_wheel_equally() {
        let model = RobotModel::default();
        let wheels = model.wheel_speeds(BodyVelocity {
            angular: 2.0,
            ..Default::default()
        });
        for speed in wheels {
            assert!((speed - 2.0 * model.wheel_radius_from_center).abs() < 1e-12);
        }
    }

    #[test]
    fn driving_forward_turns_front_and_back_wheels_opposite_ways() {
        let model = RobotModel::default();
        let [w1, w2, w3, w4] = model.wheel_speeds(BodyVelocity {
            forward: 1.0,
            ..Default::default()
        });
        // Left wheels run backward (clockwise tangent), right wheels forward.
        assert!(w1 < 0.0 && w2 < 0.0 && w3 > 0.0 && w4 > 0.0);
    }

    #[test]
    fn equal_forces_turn_without_driving_forward() {
        let model = RobotModel::default();
        let a = model.body_acceleration([1.0; 4]);
        let inertia_ratio = 4.0 / (model.alpha * model.mass * model.wheel_radius_from_center);
        assert!((a.angular - inertia_ratio).abs() < 1e-9, "{a:?}");
        // Left and right mirror each other; front and back wheels sit at different
        // angles, so their sideways components do not cancel.
        assert!(a.forward.abs() < 1e-12, "{a:?}");
        let sideways = 2.0 * (60f64.to_radians().cos() - 45f64.to_radians().cos()) / model.mass;
        assert!((a.left - sideways).abs() < 1e-12, "{a:?}");
    }

    #[test]
    fn clamp_keeps_direction_and_limits() {
        let model = RobotModel::default();
        let fast = BodyVelocity {
            forward: 6.0,
            left: 8.0,
            angular: 30.0,
        };
        let clamped = model.clamp(fast);
        assert!(clamped.forward.hypot(clamped.left) <= model.limits.max_speed + 1e-9);
        assert!((clamped.left / clamped.forward - 8.0 / 6.0).abs() < 1e-9);
        assert!(
            model
                .wheel_speeds(clamped)
                .iter()
                .all(|w| w.abs() <= model.limits.max_wheel_speed + 1e-9)
        );
    }

    proptest! {
        #[test]
        fn wheel_speeds_reproduce_the_body_velocity(
            forward in -4.0..4.0f64, left in -4.0..4.0f64, angular in -10.0..10.0f64,
        ) {
            let model = RobotModel::default();
            let body = BodyVelocity { forward, left, angular };
            let back = model.body_velocity(model.wheel_speeds(body));
            prop_assert!((back.forward - forward).abs() < 1e-9);
            prop_assert!((back.left - left).abs() < 1e-9);
            prop_assert!((back.angular - angular).abs() < 1e-9);
        }
    }
}
