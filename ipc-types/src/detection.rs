use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;

use crate::{FrameHeader, MAX_BALLS, MAX_ROBOTS, assert_size, impl_frame};

/// A ball candidate seen by one camera.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable, ZeroCopySend)]
pub struct DetectedBall {
    /// Position on the field.
    pub position: [f32; 2],
    /// Estimated height above the carpet (0 when unknown).
    pub height: f32,
    /// Confidence in 0..=1.
    pub confidence: f32,
    /// Position in the image.
    pub pixel: [f32; 2],
    /// Blob area in pixels.
    pub area_px: u32,
    /// Keeps the layout free of padding.
    pub reserved: u32,
}

/// A robot seen by one camera.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable, ZeroCopySend)]
pub struct DetectedRobot {
    /// Robot id from its pattern.
    pub id: u32,
    /// Confidence in 0..=1.
    pub confidence: f32,
    /// Position of the robot's centre on the field.
    pub position: [f32; 2],
    /// Heading, counter-clockwise from +x.
    pub heading: f32,
    /// Height of the pattern above the carpet.
    pub height: f32,
    /// Position in the image.
    pub pixel: [f32; 2],
    /// Nonzero when vision saw the robot but measured no heading (`heading` is then
    /// meaningless); the league's detections may leave the orientation out.
    pub no_heading: u32,
}

/// What one camera saw in one image, field-fixed, teams by colour.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, ZeroCopySend)]
pub struct DetectionFrame {
    /// Common header.
    pub header: FrameHeader,
    /// Camera that saw this.
    pub camera_id: u32,
    /// Number of valid entries in `balls`.
    pub ball_count: u32,
    /// Number of valid entries in `yellow`.
    pub yellow_count: u32,
    /// Number of valid entries in `blue`.
    pub blue_count: u32,
    /// Ball candidates, best first.
    pub balls: [DetectedBall; MAX_BALLS],
    /// Yellow robots.
    pub yellow: [DetectedRobot; MAX_ROBOTS],
    /// Blue robots.
    pub blue: [DetectedRobot; MAX_ROBOTS],
}
assert_size!(DetectionFrame, 1_456);
impl_frame!(DetectionFrame);
