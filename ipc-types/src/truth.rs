use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;

use crate::{FrameHeader, MAX_ROBOTS, assert_size, impl_frame};

/// The simulated ball as it really is.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable, ZeroCopySend)]
pub struct TruthBall {
    /// Position (x, y, height above the carpet).
    pub position: [f32; 3],
    /// Velocity.
    pub velocity: [f32; 3],
}

/// One simulated robot as it really is.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable, ZeroCopySend)]
pub struct TruthRobot {
    /// Nonzero when this robot is on the field.
    pub present: u32,
    /// Heading, counter-clockwise from +x.
    pub heading: f32,
    /// Position of the robot's centre.
    pub position: [f32; 2],
    /// Velocity in the field frame.
    pub velocity: [f32; 2],
    /// Angular velocity, counter-clockwise.
    pub angular_velocity: f32,
    /// Wheel speeds at the contact point, in the robot model's wheel order.
    pub wheel_speeds: [f32; 4],
    /// Nonzero while the dribbler holds the ball.
    pub holds_ball: u32,
}

/// The simulator's ground truth, field-fixed, published with every camera frame.
///
/// Tests and experiments read it to judge the stages; no stage ever does. A restarted
/// simulator resumes from the last one it published.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, ZeroCopySend)]
pub struct TruthFrame {
    /// Common header; the camera frame published in the same tick has the same id.
    pub header: FrameHeader,
    /// Simulated time since the match started.
    pub sim_time_ns: u64,
    /// Seed of the simulator's random numbers.
    pub seed: u64,
    /// Illuminance the camera renders with, in lux.
    pub luminance_lux: f32,
    /// Keeps the layout free of padding.
    pub reserved: u32,
    /// The ball.
    pub ball: TruthBall,
    /// Yellow robots, indexed by robot id.
    pub yellow: [TruthRobot; MAX_ROBOTS],
    /// Blue robots, indexed by robot id.
    pub blue: [TruthRobot; MAX_ROBOTS],
}
assert_size!(TruthFrame, 1_616);
impl_frame!(TruthFrame);

/// What a restarted simulator resumes from: its last truth and referee state. Kept in
/// shared memory that outlives the simulator process.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, ZeroCopySend)]
pub struct SimSnapshot {
    /// Nonzero once a simulator saved a state.
    pub valid: u32,
    /// Keeps the layout free of padding.
    pub reserved: u32,
    /// The truth of the last tick.
    pub truth: TruthFrame,
    /// The referee state of the last tick.
    pub referee: crate::RefereeFrame,
}
assert_size!(SimSnapshot, 1_808);
