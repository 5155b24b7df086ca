use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;

use crate::{FrameHeader, MAX_ROBOTS, assert_size, impl_frame};

/// Which setpoint of a [`RobotCommand`] the robot follows.
#[repr(u32)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, strum::FromRepr)]
pub enum DriveMode {
    /// Follow `velocity` and `angular_velocity`.
    #[default]
    BodyVelocity = 0,
    /// Follow `wheel_speeds`.
    WheelSpeeds = 1,
}

/// A command for one of our robots, in the robot's own frame.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable, ZeroCopySend)]
pub struct RobotCommand {
    /// Nonzero when this robot is commanded.
    pub active: u32,
    /// A [`DriveMode`].
    pub drive_mode: u32,
    /// Body velocity: x forward, y left.
    pub velocity: [f32; 2],
    /// Angular velocity, counter-clockwise.
    pub angular_velocity: f32,
    /// Wheel speeds at the contact point, m/s, in the robot model's wheel order.
    pub wheel_speeds: [f32; 4],
    /// Flat kick speed.
    pub kick_speed: f32,
    /// Chip kick speed (along the flight direction).
    pub chip_speed: f32,
    /// A [`crate::KickTrigger`].
    pub kick_trigger: u32,
    /// Dribbler speed as a fraction of its maximum, 0..=1.
    pub dribbler: f32,
}

/// What the planner commands every robot of our team to do, in our frame.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, ZeroCopySend)]
pub struct CommandFrame {
    /// Common header.
    pub header: FrameHeader,
    /// Commands, indexed by our robot id.
    pub robots: [RobotCommand; MAX_ROBOTS],
}
assert_size!(CommandFrame, 864);
impl_frame!(CommandFrame);

/// Where the radio sends commands.
#[repr(u32)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, strum::FromRepr)]
pub enum RadioOutput {
    /// The built-in simulator, through the `radio` topic.
    #[default]
    Simulator = 0,
    /// grSim's command port.
    GrSim = 1,
    /// The league's simulation protocol.
    SimulationProtocol = 2,
    /// Real robots through a serial or UDP base station.
    BaseStation = 3,
}

/// Bits of [`RadioFrame::flags`].
pub mod radio_flags {
    /// The referee halted the game: every robot was sent a stop.
    pub const HALTED: u32 = 1 << 0;
    /// Commands stopped arriving: the watchdog sent stops.
    pub const WATCHDOG: u32 = 1 << 1;
    /// An operator stop holds every robot.
    pub const OPERATOR_STOP: u32 = 1 << 2;
    /// The radio could not read one of its inputs (or is stopping): it sent stops.
    pub const FAULT: u32 = 1 << 3;
}

/// A robot that answered and then says nothing for this long is reported silent, ns.
pub const FEEDBACK_TIMEOUT_NS: u64 = 500_000_000;

/// What the radio actually sent, after its safety limits, in our frame.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, ZeroCopySend)]
pub struct RadioFrame {
    /// Common header.
    pub header: FrameHeader,
    /// Our colour, a [`crate::TeamColor`], so the simulator knows whose robots obey.
    pub team_color: u32,
    /// A [`RadioOutput`].
    pub output: u32,
    /// Bits from [`radio_flags`].
    pub flags: u32,
    /// Robots commanded that stopped answering (bit `id`): no feedback for
    /// [`FEEDBACK_TIMEOUT_NS`] after they had answered.
    pub silent_robots: u32,
    /// Commands sent, indexed by our robot id.
    pub robots: [RobotCommand; MAX_ROBOTS],
}
assert_size!(RadioFrame, 880);
impl_frame!(RadioFrame);
