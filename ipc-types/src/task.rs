use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;

use crate::{FrameHeader, MAX_ROBOTS, assert_size, impl_frame};

/// Columns of the heuristic map, along the field length.
pub const HEURISTIC_MAP_WIDTH: usize = 64;
/// Rows of the heuristic map, along the field width.
pub const HEURISTIC_MAP_HEIGHT: usize = 48;

/// Roles of the strategy (paper Table 1).
#[repr(u32)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, strum::FromRepr)]
#[allow(missing_docs)]
pub enum Role {
    #[default]
    None = 0,
    GoalKeeper = 1,
    Defender = 2,
    MidFielder = 3,
    Attacker = 4,
}

/// Skills the roles choose from (paper Table 1).
#[repr(u32)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, strum::FromRepr)]
#[allow(missing_docs)]
pub enum Skill {
    #[default]
    None = 0,
    DribbleToPosition = 1,
    ShootToGoal = 2,
    PassToFloor = 3,
    PassToLift = 4,
    ReceivePass = 5,
    DeltaDefense = 6,
    TackleBall = 7,
    DefendGoal = 8,
    MoveTo = 9,
    Stop = 10,
}

/// How the kicker releases the ball.
#[repr(u32)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, strum::FromRepr)]
pub enum KickMode {
    /// No kick.
    #[default]
    None = 0,
    /// Flat kick along the floor.
    Flat = 1,
    /// Chip kick over obstacles.
    Chip = 2,
}

/// When a requested kick fires (as grSim's `TriggerMode`).
#[repr(u32)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, strum::FromRepr)]
pub enum KickTrigger {
    /// Do not kick.
    #[default]
    StandDown = 0,
    /// Kick now.
    Immediate = 1,
    /// Kick when the break beam sees the ball.
    OnBreakBeam = 2,
}

/// Bits of [`RobotTask::flags`].
pub mod task_flags {
    /// The robot may enter its own defense area (the goalkeeper).
    pub const MAY_ENTER_OWN_DEFENSE_AREA: u32 = 1 << 0;
    /// The robot may enter the opponent's defense area.
    pub const MAY_ENTER_THEIR_DEFENSE_AREA: u32 = 1 << 1;
    /// `approach_angle` is set: reach the target from that direction.
    pub const APPROACH_ANGLE: u32 = 1 << 2;
    /// The ball is out of play: keep the rules' distance from the opponent's defense
    /// area on the way, not only at the target (rules 8.4.1.1: 0.2 m during STOP and
    /// before a kick-off or free kick is taken).
    pub const KEEP_OFF_THEIR_DEFENSE_AREA: u32 = 1 << 3;
}

/// What the strategy wants one of our robots to do now.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable, ZeroCopySend)]
pub struct RobotTask {
    /// Nonzero when this robot has a task.
    pub active: u32,
    /// A [`Role`].
    pub role: u32,
    /// A [`Skill`].
    pub skill: u32,
    /// Bits from [`task_flags`].
    pub flags: u32,
    /// Where to go.
    pub target_position: [f32; 2],
    /// Heading to hold at the target.
    pub target_heading: f32,
    /// Direction of travel when arriving at the target, rad (with
    /// [`task_flags::APPROACH_ANGLE`]): the path enters the target through a 20° opening
    /// on the side it comes from.
    pub approach_angle: f32,
    /// Speed limit.
    pub max_speed: f32,
    /// Distance to keep from the ball (0: none).
    pub ball_avoid_distance: f32,
    /// Kick speed.
    pub kick_speed: f32,
    /// A [`KickMode`].
    pub kick_mode: u32,
    /// A [`KickTrigger`].
    pub kick_trigger: u32,
    /// Dribbler speed as a fraction of its maximum, 0..=1.
    pub dribbler: f32,
}

/// Weights over the field that bias the planner's random samples (paper 5.2, 6).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, ZeroCopySend)]
pub struct HeuristicMap {
    /// Nonzero when the map is set.
    pub valid: u32,
    /// Keeps the layout free of padding.
    pub reserved: u32,
    /// Row-major weights, row 0 at the most negative y, column 0 at the most negative x.
    pub weights: [u8; HEURISTIC_MAP_WIDTH * HEURISTIC_MAP_HEIGHT],
}

/// The strategy's decision for every robot of our team, in our frame.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, ZeroCopySend)]
pub struct TaskFrame {
    /// Common header.
    pub header: FrameHeader,
    /// Tasks, indexed by our robot id.
    pub robots: [RobotTask; MAX_ROBOTS],
    /// Sampling bias for the planner.
    pub heuristic_map: HeuristicMap,
}
assert_size!(TaskFrame, 4_008);
impl_frame!(TaskFrame);
