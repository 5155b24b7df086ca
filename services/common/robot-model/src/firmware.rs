//! The robot's embedded wheel control (paper Fig. 6): a PI loop per wheel turns a
//! wheel-speed setpoint into motor force, under the motor's force and speed limits.
//! A body-velocity setpoint becomes wheel setpoints through D. Without a new command
//! for [`Firmware::COMMAND_TIMEOUT_S`] the robot stops.

use serde::{Deserialize, Serialize};

use crate::{BodyVelocity, RobotModel, WheelSpeeds};

/// What the robot was last told to do.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Setpoint {
    /// Drive at this body velocity.
    Body(BodyVelocity),
    /// Turn the wheels at these speeds.
    Wheels(WheelSpeeds),
}

/// Gains of the wheel-speed PI loops.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FirmwareGains {
    /// Proportional gain, N per m/s of wheel-speed error.
    pub kp: f64,
    /// Integral gain, N per m of accumulated wheel-speed error.
    pub ki: f64,
}

impl Default for FirmwareGains {
    fn default() -> Self {
        Self {
            kp: 30.0,
            ki: 300.0,
        }
    }
}

/// One robot's wheel controllers.
#[derive(Clone, Debug)]
pub struct Firmware {
    gains: FirmwareGains,
    targets: WheelSpeeds,
    integral: [f64; 4],
    since_command_s: f64,
}

impl Firmware {
    /// Seconds without a command after which the robot stops.
    pub const COMMAND_TIMEOUT_S: f64 = 0.1;

    /// Idle controllers: wheels held at zero speed.
    pub fn new(gains: FirmwareGains) -> Self {
        Self {
            gains,
            targets: [0.0; 4],
            integral: [0.0; 4],
            since_command_s: f64::INFINITY,
        }
    }

    /// Takes a new command; it applies from the next step.
    pub fn command(&mut self, model: &RobotModel, setpoint: Setpoint) {
        let max = model.limits.max_wheel_speed;
        self.targets = match setpoint {
            Setpoint::Body(body) => model.wheel_speeds(model.clamp(body)),
            Setpoint::Wheels(wheels) => wheels,
        }
        .map(|speed| {
            if speed.is_finite() {
                speed.clamp(-max, max)
            } else {
                0.0
            }
        });
        self.since_command_s = 0.0;
    }

    /// The wheel speeds the controllers aim at now.
    pub fn targets(&self) -> WheelSpeeds {
        if self.since_command_s > Self::COMMAND_TIMEOUT_S {
            [0.0; 4]
        } else {
            self.targets
        }
    }

    /// Advances the controllers by `dt_s` given the measured wheel speeds; returns the
    /// motor forces, each within the force limit (with anti-windup on the integral).
    pub fn step(&mut self, model: &RobotModel, measured: WheelSpeeds, dt_s: f64) -> [f64; 4] {
        self.since_command_s += dt_s;
        let targets = self.targets();
        let max_force = model.limits.max_wheel_force;
        let mut forces = [0.0; 4];
        for wheel in 0..4 {
            let error = targets[wheel] - measured[wheel];
            let integral = self.integral[wheel] + error * dt_s;
            let force = self.gains.kp * error + self.gains.ki * integral;
            forces[wheel] = force.max(-max_force).min(max_force);
            // Integrate only while the motor is not saturated.
            if force.abs() <= max_force {
                self.integral[wheel] = integral;
            }
        }
        forces
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A robot driven only by its wheels, with no other forces: integrates eq. (2).
    fn drive(setpoint: Setpoint, seconds: f64) -> BodyVelocity {
        let model = RobotModel::default();
        let mut firmware = Firmware::new(FirmwareGains::default());
        let mut body = BodyVelocity::default();
        let dt = 0.001;
        for step in 0..(seconds / dt) as usize {
            if step % 16 == 0 {
                firmware.command(&model, setpoint);
            }
            let forces = firmware.step(&model, model.wheel_speeds(body), dt);
            let a = model.body_acceleration(forces);
            body.forward += a.forward * dt;
            body.left += a.left * dt;
            body.angular += a.angular * dt;
        }
        body
    }

    #[test]
    fn body_setpoint_is_reached() {
        let target = BodyVelocity {
            forward: 1.5,
            left: -0.5,
            angular: 2.0,
        };
        let body = drive(Setpoint::Body(target), 1.0);
        assert!((body.forward - 1.5).abs() < 0.01, "{body:?}");
        assert!((body.left + 0.5).abs() < 0.01, "{body:?}");
        assert!((body.angular - 2.0).abs() < 0.05, "{body:?}");
    }

    #[test]
    fn wheel_setpoint_reproduces_the_body_velocity() {
        let model = RobotModel::default();
        let target = BodyVelocity {
            forward: 0.8,
            left: 0.6,
            angular: -1.0,
        };
        let body = drive(Setpoint::Wheels(model.wheel_speeds(target)), 1.0);
        assert!((body.forward - 0.8).abs() < 0.01, "{body:?}");
        assert!((body.left - 0.6).abs() < 0.01, "{body:?}");
        assert!((body.angular + 1.0).abs() < 0.05, "{body:?}");
    }

    #[test]
    fn forces_stay_within_the_motor_limit() {
        let model = RobotModel::default();
        let mut firmware = Firmware::new(FirmwareGains::default());
        firmware.command(&model, Setpoint::Wheels([100.0, -100.0, f64::NAN, 3.0]));
        let forces = firmware.step(&model, [0.0; 4], 0.001);
        assert!(
            forces
                .iter()
                .all(|f| f.abs() <= model.limits.max_wheel_force)
        );
        assert_eq!(firmware.targets()[2], 0.0, "NaN becomes a stop");
        assert_eq!(firmware.targets()[0], model.limits.max_wheel_speed);
    }

    #[test]
    fn stops_after_the_command_timeout() {
        let model = RobotModel::default();
        let mut firmware = Firmware::new(FirmwareGains::default());
        firmware.command(&model, Setpoint::Wheels([1.0; 4]));
        for _ in 0..99 {
            firmware.step(&model, [1.0; 4], 0.001);
        }
        assert_eq!(firmware.targets(), [1.0; 4]);
        for _ in 0..2 {
            firmware.step(&model, [1.0; 4], 0.001);
        }
        assert_eq!(firmware.targets(), [0.0; 4]);
    }
}
