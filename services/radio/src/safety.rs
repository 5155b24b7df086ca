//! What the radio lets through: every command clamped to the robot's limits, and stops
//! when the referee halts, the operator stops the robots or the commands stop coming.
//!
//! The radio is the last process before the robots, so it is the one place that can
//! guarantee a robot never gets a NaN, a kick above the rules' 6.5 m/s or a speed it
//! cannot drive, whatever the stages before it did.

use ipc_types::{DriveMode, KickTrigger, MAX_ROBOTS, RobotCommand, radio_flags};
use robot_model::{BodyVelocity, LEAGUE_MAX_KICK_SPEED_M_S, RobotModel};

/// A command that brings one robot to a standstill: zero body velocity, no kick, no
/// dribbler.
pub const STOP: RobotCommand = RobotCommand {
    active: 1,
    drive_mode: DriveMode::BodyVelocity as u32,
    velocity: [0.0; 2],
    angular_velocity: 0.0,
    wheel_speeds: [0.0; 4],
    kick_speed: 0.0,
    chip_speed: 0.0,
    kick_trigger: KickTrigger::StandDown as u32,
    dribbler: 0.0,
};

/// Clamps commands to one robot model's limits.
#[derive(Clone, Debug)]
pub struct SafetyLimits {
    model: RobotModel,
}

impl SafetyLimits {
    /// Limits of `model` (speeds, wheel speeds, kick and chip speeds).
    pub fn new(model: RobotModel) -> Self {
        Self { model }
    }

    /// `command` within the limits. An inactive command stays inactive; a command with
    /// any non-finite number, an unknown drive mode or an unknown kick trigger becomes
    /// [`STOP`].
    pub fn clamp(&self, command: &RobotCommand) -> RobotCommand {
        if command.active == 0 {
            return RobotCommand::default();
        }
        let numbers = command.velocity.iter().chain(&command.wheel_speeds).chain([
            &command.angular_velocity,
            &command.kick_speed,
            &command.chip_speed,
            &command.dribbler,
        ]);
        let finite = numbers.into_iter().all(|v| v.is_finite());
        let (Some(drive), Some(trigger)) = (
            DriveMode::from_repr(command.drive_mode),
            KickTrigger::from_repr(command.kick_trigger),
        ) else {
            return STOP;
        };
        if !finite {
            return STOP;
        }
        let limits = &self.model.limits;
        let mut out = RobotCommand {
            active: 1,
            drive_mode: drive as u32,
            kick_trigger: trigger as u32,
            kick_speed: up_to(command.kick_speed, kick_limit(limits.max_kick_speed)),
            chip_speed: up_to(command.chip_speed, kick_limit(limits.max_chip_speed)),
            dribbler: up_to(command.dribbler, 1.0),
            ..RobotCommand::default()
        };
        match drive {
            DriveMode::BodyVelocity => {
                let body = self.model.clamp(BodyVelocity {
                    forward: f64::from(command.velocity[0]),
                    left: f64::from(command.velocity[1]),
                    angular: f64::from(command.angular_velocity),
                });
                out.velocity = [body.forward as f32, body.left as f32];
                out.angular_velocity = body.angular as f32;
                out.wheel_speeds = self.model.wheel_speeds(body).map(|w| w as f32);
            }
            DriveMode::WheelSpeeds => {
                let fastest = command
                    .wheel_speeds
                    .iter()
                    .fold(0.0_f32, |m, w| m.max(w.abs()));
                let max = if limits.max_wheel_speed > 0.0 {
                    limits.max_wheel_speed.min(f64::from(f32::MAX)) as f32
                } else {
                    0.0
                };
                let scale = if fastest > max { max / fastest } else { 1.0 };
                out.wheel_speeds = command.wheel_speeds.map(|w| w * scale);
                let body = self.model.body_velocity(out.wheel_speeds.map(f64::from));
                out.velocity = [body.forward as f32, body.left as f32];
                out.angular_velocity = body.angular as f32;
            }
        }
        out
    }
}

/// The fastest kick a configured `limit` allows: never above the league's 6.5 m/s,
/// whatever the file says (infinity included), and none for a limit that is not a
/// positive number.
fn kick_limit(limit: f64) -> f32 {
    if limit > 0.0 {
        limit.min(LEAGUE_MAX_KICK_SPEED_M_S) as f32
    } else {
        0.0
    }
}

/// `value` within `0..=max`; unlike `clamp` it never panics (a NaN becomes 0).
fn up_to(value: f32, max: f32) -> f32 {
    value.max(0.0).min(max.max(0.0))
}

/// Notices when commands stop arriving (the planner or strategy restarting or dead).
///
/// Fed with every command frame; once `timeout_ns` passes without one it stays
/// expired until the next frame arrives.
#[derive(Clone, Copy, Debug)]
pub struct Watchdog {
    timeout_ns: u64,
    last_fed_ns: Option<u64>,
}

impl Watchdog {
    /// A watchdog that expires `timeout_ns` after the last command; it starts expired,
    /// so a radio that starts before the planner keeps the robots stopped.
    pub fn new(timeout_ns: u64) -> Self {
        Self {
            timeout_ns,
            last_fed_ns: None,
        }
    }

    /// A command frame arrived at `now_ns`.
    pub fn feed(&mut self, now_ns: u64) {
        self.last_fed_ns = Some(now_ns);
    }

    /// True when no command arrived in the last `timeout_ns` before `now_ns`.
    pub fn expired(&self, now_ns: u64) -> bool {
        self.last_fed_ns
            .is_none_or(|fed| now_ns.saturating_sub(fed) > self.timeout_ns)
    }
}

/// Why the radio is sending stops instead of the planner's commands, as
/// [`radio_flags`] bits (0: it is not).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StopReasons {
    /// The referee's HALT.
    pub halted: bool,
    /// An operator stop holds the robots.
    pub operator_stop: bool,
    /// Commands stopped arriving.
    pub watchdog: bool,
    /// An input could not be read, or the radio is stopping: nothing it would send is
    /// known to be safe.
    pub fault: bool,
}

impl StopReasons {
    /// The [`radio_flags`] bits of these reasons.
    pub fn flags(self) -> u32 {
        let mut flags = 0;
        if self.halted {
            flags |= radio_flags::HALTED;
        }
        if self.operator_stop {
            flags |= radio_flags::OPERATOR_STOP;
        }
        if self.watchdog {
            flags |= radio_flags::WATCHDOG;
        }
        if self.fault {
            flags |= radio_flags::FAULT;
        }
        flags
    }

    /// True when any reason holds.
    pub fn any(self) -> bool {
        self.flags() != 0
    }
}

/// What goes on the air for one frame: the planner's commands clamped, or a stop for
/// every robot id when any stop reason holds.
pub fn outgoing(
    limits: &SafetyLimits,
    commands: Option<&[RobotCommand; MAX_ROBOTS]>,
    reasons: StopReasons,
) -> [RobotCommand; MAX_ROBOTS] {
    match commands {
        Some(commands) if !reasons.any() => commands.each_ref().map(|c| limits.clamp(c)),
        _ => [STOP; MAX_ROBOTS],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> SafetyLimits {
        SafetyLimits::new(RobotModel::default())
    }

    fn drive(forward: f32, left: f32, angular: f32) -> RobotCommand {
        RobotCommand {
            active: 1,
            velocity: [forward, left],
            angular_velocity: angular,
            ..RobotCommand::default()
        }
    }

    #[test]
    fn commands_within_limits_pass_unchanged() {
        let out = limits().clamp(&RobotCommand {
            kick_speed: 4.0,
            kick_trigger: KickTrigger::OnBreakBeam as u32,
            dribbler: 0.5,
            ..drive(1.0, -0.5, 2.0)
        });
        assert_eq!(out.velocity, [1.0, -0.5]);
        assert_eq!(out.angular_velocity, 2.0);
        assert_eq!(out.kick_speed, 4.0);
        assert_eq!(out.dribbler, 0.5);
        assert_eq!(out.kick_trigger, KickTrigger::OnBreakBeam as u32);
    }

    #[test]
    fn kicks_never_exceed_the_rules() {
        let out = limits().clamp(&RobotCommand {
            kick_speed: 12.0,
            chip_speed: 30.0,
            dribbler: 7.0,
            ..drive(0.0, 0.0, 0.0)
        });
        assert_eq!(out.kick_speed, 6.5);
        assert_eq!(out.chip_speed, 5.0);
        assert_eq!(out.dribbler, 1.0);
        let out = limits().clamp(&RobotCommand {
            kick_speed: -3.0,
            ..drive(0.0, 0.0, 0.0)
        });
        assert_eq!(out.kick_speed, 0.0);
    }

    #[test]
    fn speeds_are_scaled_into_the_limits_keeping_direction() {
        let model = RobotModel::default();
        let out = limits().clamp(&drive(30.0, 40.0, 0.0));
        let speed = out.velocity[0].hypot(out.velocity[1]);
        assert!(speed <= model.limits.max_speed as f32 + 1e-4, "{speed}");
        assert!((out.velocity[1] / out.velocity[0] - 4.0 / 3.0).abs() < 1e-4);
        for wheel in out.wheel_speeds {
            assert!(wheel.abs() <= model.limits.max_wheel_speed as f32 + 1e-4);
        }
        let wheels = limits().clamp(&RobotCommand {
            drive_mode: DriveMode::WheelSpeeds as u32,
            wheel_speeds: [8.0, -8.0, 4.0, 0.0],
            ..drive(0.0, 0.0, 0.0)
        });
        assert_eq!(wheels.wheel_speeds, [4.0, -4.0, 2.0, 0.0]);
    }

    #[test]
    fn nan_infinite_and_unknown_values_become_a_stop() {
        for bad in [
            drive(f32::NAN, 0.0, 0.0),
            drive(0.0, 0.0, f32::INFINITY),
            RobotCommand {
                kick_speed: f32::NAN,
                ..drive(1.0, 0.0, 0.0)
            },
            RobotCommand {
                drive_mode: DriveMode::WheelSpeeds as u32,
                wheel_speeds: [1.0, f32::NEG_INFINITY, 0.0, 0.0],
                ..drive(0.0, 0.0, 0.0)
            },
            RobotCommand {
                drive_mode: 9,
                ..drive(1.0, 0.0, 0.0)
            },
            RobotCommand {
                kick_trigger: 77,
                ..drive(1.0, 0.0, 0.0)
            },
        ] {
            assert_eq!(limits().clamp(&bad), STOP, "{bad:?}");
        }
        assert_eq!(limits().clamp(&RobotCommand::default()).active, 0);
    }

    #[test]
    fn kicks_stay_within_the_leagues_6_5_m_s_and_no_limit_panics_the_clamp() {
        let mut model = RobotModel::default();
        model.limits.max_kick_speed = 8.0;
        model.limits.max_chip_speed = f64::INFINITY;
        let kick = RobotCommand {
            active: 1,
            kick_speed: 8.0,
            chip_speed: 7.0,
            ..STOP
        };
        let out = SafetyLimits::new(model.clone()).clamp(&kick);
        assert_eq!((out.kick_speed, out.chip_speed), (6.5, 6.5));
        // Limits no file should hold, but none of them may panic or let a kick through.
        for bad in [f64::NAN, -1.0, f64::NEG_INFINITY] {
            model.limits.max_angular_speed = bad;
            model.limits.max_kick_speed = bad;
            let turn = RobotCommand {
                angular_velocity: 3.0,
                ..kick
            };
            let out = SafetyLimits::new(model.clone()).clamp(&turn);
            assert_eq!(out.kick_speed, 0.0, "limit {bad}");
            assert!(out.angular_velocity.is_finite(), "limit {bad}");
        }
    }

    #[test]
    fn the_watchdog_expires_after_its_timeout_until_fed_again() {
        let mut watchdog = Watchdog::new(50);
        assert!(watchdog.expired(0), "starts expired");
        watchdog.feed(100);
        assert!(!watchdog.expired(150));
        assert!(watchdog.expired(151));
        assert!(watchdog.expired(10_000));
        watchdog.feed(10_000);
        assert!(!watchdog.expired(10_001));
    }

    #[test]
    fn any_stop_reason_stops_every_robot() {
        let mut commands = [RobotCommand::default(); MAX_ROBOTS];
        commands[2] = drive(1.0, 0.0, 0.0);
        let passed = outgoing(&limits(), Some(&commands), StopReasons::default());
        assert_eq!(passed[2].velocity, [1.0, 0.0]);
        assert_eq!(passed[3].active, 0);
        for reasons in [
            StopReasons {
                halted: true,
                ..StopReasons::default()
            },
            StopReasons {
                operator_stop: true,
                ..StopReasons::default()
            },
            StopReasons {
                fault: true,
                ..StopReasons::default()
            },
        ] {
            assert!(reasons.any());
            assert_eq!(
                outgoing(&limits(), Some(&commands), reasons),
                [STOP; MAX_ROBOTS]
            );
        }
        assert_eq!(
            outgoing(&limits(), None, StopReasons::default()),
            [STOP; MAX_ROBOTS]
        );
        let flags = StopReasons {
            halted: true,
            operator_stop: true,
            watchdog: true,
            fault: true,
        }
        .flags();
        assert_eq!(
            flags,
            radio_flags::HALTED
                | radio_flags::OPERATOR_STOP
                | radio_flags::WATCHDOG
                | radio_flags::FAULT
        );
    }
}
