use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;

use crate::{FrameHeader, MAX_ROBOTS, assert_size, impl_frame};

/// The two team colours of the league.
#[repr(u32)]
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    Hash,
    strum::FromRepr,
    strum::Display,
    serde::Serialize,
    serde::Deserialize,
)]
#[strum(serialize_all = "lowercase")]
#[serde(rename_all = "lowercase")]
pub enum TeamColor {
    /// The yellow team.
    #[default]
    Yellow = 0,
    /// The blue team.
    Blue = 1,
}

impl TeamColor {
    /// The other team's colour.
    pub fn opponent(self) -> Self {
        match self {
            Self::Yellow => Self::Blue,
            Self::Blue => Self::Yellow,
        }
    }
}

/// The filtered ball.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable, ZeroCopySend)]
pub struct BallState {
    /// Nonzero while the ball is tracked.
    pub valid: u32,
    /// Keeps the layout free of padding.
    pub reserved: u32,
    /// Position (x, y, height).
    pub position: [f32; 3],
    /// Velocity (x, y, vertical).
    pub velocity: [f32; 3],
}

/// One filtered robot.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable, ZeroCopySend)]
pub struct RobotState {
    /// Nonzero while the robot is tracked.
    pub valid: u32,
    /// Heading, counter-clockwise from +x.
    pub heading: f32,
    /// Position of the robot's centre.
    pub position: [f32; 2],
    /// Velocity.
    pub velocity: [f32; 2],
    /// Angular velocity, counter-clockwise.
    pub angular_velocity: f32,
    /// Keeps the layout free of padding.
    pub reserved: u32,
}

/// The tracked world in our frame: x toward the opponent goal, our robots by id,
/// predicted forward to when commands derived from it will act.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, ZeroCopySend)]
pub struct WorldFrame {
    /// Common header.
    pub header: FrameHeader,
    /// Time the state is predicted to.
    pub predicted_time_ns: u64,
    /// Our colour, a [`TeamColor`].
    pub our_color: u32,
    /// Keeps the layout free of padding.
    pub reserved: u32,
    /// The ball.
    pub ball: BallState,
    /// Our robots, indexed by robot id.
    pub ours: [RobotState; MAX_ROBOTS],
    /// Their robots, indexed by robot id.
    pub theirs: [RobotState; MAX_ROBOTS],
}
assert_size!(WorldFrame, 1_104);
impl_frame!(WorldFrame);
