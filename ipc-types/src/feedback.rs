use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;

use crate::{FrameHeader, MAX_ROBOTS, assert_size, impl_frame};

/// Bits of [`RobotFeedback::errors`].
pub mod feedback_errors {
    /// A wheel motor reports a fault.
    pub const MOTOR: u32 = 1 << 0;
    /// The kicker reports a fault.
    pub const KICKER: u32 = 1 << 1;
    /// The battery is below its safe level.
    pub const BATTERY_LOW: u32 = 1 << 2;
}

/// What one of our robots says of itself.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable, ZeroCopySend)]
pub struct RobotFeedback {
    /// Nonzero when the robot answered since the last frame.
    pub answered: u32,
    /// Nonzero while the ball breaks the beam at the kicker.
    pub ball_contact: u32,
    /// Nonzero when the kicker is charged and ready to kick.
    pub kicker_charged: u32,
    /// Battery charge, 0..=1.
    pub battery: f32,
    /// Bits from [`feedback_errors`].
    pub errors: u32,
    /// Keeps the layout free of padding.
    pub reserved: u32,
}

/// Our robots' feedback, one frame a tick, indexed by our robot id: from the built-in
/// simulator, a simulator's robot status or the base station's replies.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, ZeroCopySend)]
pub struct RobotFeedbackFrame {
    /// Common header.
    pub header: FrameHeader,
    /// Each robot, by id.
    pub robots: [RobotFeedback; MAX_ROBOTS],
}
assert_size!(RobotFeedbackFrame, 416);
impl_frame!(RobotFeedbackFrame);
