//! Motion control along a planned path (paper section 4): a translational and a
//! rotational PID loop close the robot's position and heading on the tracked world,
//! under speed and acceleration limits. The translational loop rides a velocity
//! profile that brakes in time for the end of the path, so the robot stops on its
//! target instead of passing it. On its way to an opponent the robot closes on it no
//! faster than it can brake to `crash_closing_speed` by contact at its full
//! deceleration, so that whatever the plan missed meets at most that speed (the rules
//! call a crash above 1.5 m/s, 8.4.2.3). The body velocity then becomes wheel speeds
//! through D; the robot's own per-wheel PI loops (in its firmware, or in the simulator)
//! follow them.

use field::wrap_angle;
use nalgebra::{Point2, Rotation2, Vector2};
use robot_model::{BodyVelocity, RobotModel};
use serde::{Deserialize, Serialize};

/// Gains of one PID loop.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Pid {
    /// Proportional gain.
    pub kp: f64,
    /// Integral gain.
    pub ki: f64,
    /// Derivative gain.
    pub kd: f64,
}

impl Default for Pid {
    fn default() -> Self {
        Self {
            kp: 3.0,
            ki: 0.0,
            kd: 0.0,
        }
    }
}

/// Gains and limits of the motion controller.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControllerGains {
    /// Translational loop, on position error (m -> m/s).
    pub translation: Pid,
    /// Rotational loop, on heading error (rad -> rad/s).
    pub rotation: Pid,
    /// Largest linear acceleration commanded, m/s².
    pub max_acceleration: f64,
    /// Deceleration the braking profile plans with, m/s² (below the robot's real one).
    pub braking: f64,
    /// Largest angular acceleration commanded, rad/s².
    pub max_angular_acceleration: f64,
    /// Fastest the robot closes on an opponent when their hulls meet, m/s (the rules
    /// call a crash above 1.5 m/s, 8.4.2.3). Farther away it may close faster, as fast
    /// as it can still brake to this at `max_acceleration` by contact.
    pub crash_closing_speed: f64,
}

impl Default for ControllerGains {
    fn default() -> Self {
        Self {
            translation: Pid {
                kp: 4.0,
                ki: 0.0,
                kd: 0.0,
            },
            rotation: Pid {
                kp: 5.0,
                ki: 0.0,
                kd: 0.1,
            },
            max_acceleration: 4.0,
            braking: 2.5,
            max_angular_acceleration: 30.0,
            crash_closing_speed: 1.0,
        }
    }
}

/// Where a robot is and how it moves, in the planning frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotPose {
    /// Centre.
    pub position: Point2<f64>,
    /// Heading, rad.
    pub heading: f64,
    /// Velocity.
    pub velocity: Vector2<f64>,
    /// Angular velocity.
    pub angular_velocity: f64,
}

/// One robot's motion controller: its gains and robot, its last command (for the
/// acceleration limits) and its loops' integrals.
#[derive(Clone, Debug)]
pub struct MotionController {
    gains: ControllerGains,
    model: RobotModel,
    state: LoopState,
}

/// What the loops remember between commands.
#[derive(Clone, Debug, Default)]
struct LoopState {
    last_velocity: Vector2<f64>,
    last_angular: f64,
    position_integral: Vector2<f64>,
    heading_integral: f64,
    last_heading_error: Option<f64>,
}

impl MotionController {
    /// A controller at rest for `model` with `gains`.
    pub fn new(gains: ControllerGains, model: RobotModel) -> Self {
        Self {
            gains,
            model,
            state: LoopState::default(),
        }
    }

    /// Forgets the last command (after the robot was stopped by something else).
    pub fn reset(&mut self) {
        self.state = LoopState::default();
    }

    /// The body velocity that follows `path` (from the robot's position to its goal)
    /// and turns to `heading`, at most `max_speed`, for a control period of `dt_s`,
    /// closing on the `opponents` no faster than the crash guard allows.
    pub fn command(
        &mut self,
        robot: &RobotPose,
        path: &[Point2<f64>],
        heading: f64,
        max_speed: f64,
        dt_s: f64,
        opponents: &[RobotPose],
    ) -> BodyVelocity {
        let (gains, model, state) = (&self.gains, &self.model, &mut self.state);
        let max_speed = max_speed.min(model.limits.max_speed).max(0.0);
        let goal = path.last().copied().unwrap_or(robot.position);
        let next = path.get(1).copied().unwrap_or(goal);
        let remaining: f64 = std::iter::once(robot.position)
            .chain(path.iter().skip(1).copied())
            .collect::<Vec<_>>()
            .windows(2)
            .map(|w| (w[1] - w[0]).norm())
            .sum();
        // Cruise toward the next waypoint, braking in time for the goal.
        let toward = next - robot.position;
        let cruise = toward.try_normalize(1e-9).map_or(Vector2::zeros(), |d| {
            d * max_speed.min((2.0 * gains.braking * remaining).sqrt())
        });
        // Close the last centimetres with the loop itself.
        let error = goal - robot.position;
        if remaining < 0.5 {
            state.position_integral += error * dt_s;
        } else {
            state.position_integral = Vector2::zeros();
        }
        let pid = &gains.translation;
        let correction =
            error * pid.kp + state.position_integral * pid.ki - robot.velocity * pid.kd;
        let mut desired = if remaining < 0.05 { correction } else { cruise };
        if desired.norm() > max_speed {
            desired *= max_speed / desired.norm();
        }
        for opponent in opponents {
            desired = guard_crash(gains, model.hull_radius, robot, opponent, desired);
        }
        // Acceleration limit, from the last command.
        let change = desired - state.last_velocity;
        let most = gains.max_acceleration * dt_s;
        let velocity = if change.norm() > most {
            state.last_velocity + change * (most / change.norm())
        } else {
            desired
        };
        state.last_velocity = velocity;

        let heading_error = wrap_angle(heading - robot.heading);
        state.heading_integral += heading_error * dt_s;
        let derivative = state.last_heading_error.map_or(0.0, |last| {
            wrap_angle(heading_error - last) / dt_s.max(1e-6)
        });
        state.last_heading_error = Some(heading_error);
        let rotation = &gains.rotation;
        let desired_angular = (rotation.kp * heading_error
            + rotation.ki * state.heading_integral
            + rotation.kd * derivative)
            .clamp(
                -model.limits.max_angular_speed,
                model.limits.max_angular_speed,
            );
        let most_angular = gains.max_angular_acceleration * dt_s;
        let angular = state.last_angular
            + (desired_angular - state.last_angular).clamp(-most_angular, most_angular);
        state.last_angular = angular;

        // World velocity into the robot's frame (x forward, y left).
        let local = Rotation2::new(-robot.heading) * velocity;
        model.clamp(BodyVelocity {
            forward: local.x,
            left: local.y,
            angular,
        })
    }
}

/// Room beyond touching by which the robot's way must pass an opponent for the crash
/// guard to leave it alone, m.
const CRASH_MISS_MARGIN_M: f64 = 0.03;

/// `desired` with its speed toward `opponent` (relative to the opponent's own) cut to
/// what the robot can brake to `crash_closing_speed` at `max_acceleration` before their
/// hulls meet, when its way would meet the opponent at all. Only the robot's own
/// approach is cut: it does not back away from an opponent that comes at it (the
/// faster robot is the one at fault).
fn guard_crash(
    gains: &ControllerGains,
    hull_radius: f64,
    robot: &RobotPose,
    opponent: &RobotPose,
    desired: Vector2<f64>,
) -> Vector2<f64> {
    let between = opponent.position - robot.position;
    let Some(line) = between.try_normalize(1e-9) else {
        return desired;
    };
    let gap = (between.norm() - 2.0 * hull_radius).max(0.0);
    let allowed = (gains.crash_closing_speed.powi(2) + 2.0 * gains.max_acceleration * gap).sqrt();
    // Only an opponent the robot would meet on its way: one it passes with room to
    // spare it may pass at any speed.
    let relative = desired - opponent.velocity;
    let ahead_s = between.dot(&relative) / relative.norm_squared().max(1e-12);
    let miss = (between - relative * ahead_s.max(0.0)).norm();
    if miss > 2.0 * hull_radius + CRASH_MISS_MARGIN_M {
        return desired;
    }
    let closing = relative.dot(&line);
    let toward = desired.dot(&line);
    if closing.is_finite() && closing > allowed && toward > 0.0 {
        desired - line * (closing - allowed).min(toward)
    } else {
        desired
    }
}
