use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;

use crate::{FrameHeader, MAX_ROBOTS, assert_size, impl_frame};

/// Points of one planned path a debug frame can hold.
pub const MAX_PATH_POINTS: usize = 32;
/// Edges of one planning tree a debug frame can hold.
pub const MAX_TREE_EDGES: usize = 1024;

/// One robot's planned path.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, ZeroCopySend)]
pub struct DebugPath {
    /// Our robot id.
    pub robot_id: u32,
    /// Number of valid entries in `points`.
    pub point_count: u32,
    /// Waypoints from the robot to the goal, in our frame.
    pub points: [[f32; 2]; MAX_PATH_POINTS],
}

/// Bounded planning detail for viewers: paths, and one robot's search tree.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, ZeroCopySend)]
pub struct DebugFrame {
    /// Common header.
    pub header: FrameHeader,
    /// Number of valid entries in `paths`.
    pub path_count: u32,
    /// Robot whose tree `tree_edges` shows.
    pub tree_robot_id: u32,
    /// Number of valid entries in `tree_edges`.
    pub tree_edge_count: u32,
    /// Keeps the layout free of padding.
    pub reserved: u32,
    /// Planned paths.
    pub paths: [DebugPath; MAX_ROBOTS],
    /// Tree edges as (x0, y0, x1, y1), in our frame.
    pub tree_edges: [[f32; 4]; MAX_TREE_EDGES],
}
assert_size!(DebugFrame, 20_656);
impl_frame!(DebugFrame);
