//! Every frame the stages of the pipeline exchange through iceoryx2 shared memory.
//!
//! A frame is a `#[repr(C)]`, [`bytemuck::Pod`] struct with fixed capacities and no
//! pointers, so a 3.9 MB camera image crosses processes without a copy and two binaries
//! built from the same version of this crate agree on every byte. Each frame starts with
//! the same [`FrameHeader`]. The size of every frame is pinned at compile time; changing
//! a layout means bumping [`LAYOUT_VERSION`], which is part of every service name, so
//! binaries of incompatible versions never connect.
//!
//! Units are metres, seconds and radians unless a name says otherwise (`_ns`, `_us`,
//! `_px`). Frames named field-fixed (`CameraFrame`, `TruthFrame`, `GeometryFrame`,
//! `DetectionFrame`, `RefereeFrame`) use the league's yellow/blue convention with the
//! origin at the field centre; `WorldFrame`, `TaskFrame`, `CommandFrame` and
//! `RadioFrame` are in our frame: x toward the opponent goal, robots indexed by our ids.

#![forbid(unsafe_code)]

mod camera;
mod command;
mod control;
mod debug;
mod detection;
mod feedback;
mod geometry;
mod header;
mod referee;
mod stats;
mod task;
mod team_link;
mod text;
mod truth;
mod world;

pub use camera::*;
pub use command::*;
pub use control::*;
pub use debug::*;
pub use detection::*;
pub use feedback::*;
pub use geometry::*;
pub use header::*;
pub use referee::*;
pub use stats::*;
pub use task::*;
pub use team_link::*;
pub use text::*;
pub use truth::*;
pub use world::*;

/// Version of the frame layouts; part of every service name.
pub const LAYOUT_VERSION: u32 = 5;

/// Robots a team can field at most (SSL robot ids are 0..=15).
pub const MAX_ROBOTS: usize = 16;

/// Balls a detection frame can hold (false positives included).
pub const MAX_BALLS: usize = 8;

/// Pins the size of a frame type at compile time.
macro_rules! assert_size {
    ($ty:ty, $size:expr) => {
        const _: () = assert!(
            core::mem::size_of::<$ty>() == $size,
            concat!(
                "layout of ",
                stringify!($ty),
                " changed: update its size and bump LAYOUT_VERSION"
            )
        );
    };
}
pub(crate) use assert_size;

/// Implements [`Frame`] for a struct whose first field is `header: FrameHeader`.
macro_rules! impl_frame {
    ($ty:ty) => {
        impl $crate::Frame for $ty {
            fn header(&self) -> &$crate::FrameHeader {
                &self.header
            }
            fn header_mut(&mut self) -> &mut $crate::FrameHeader {
                &mut self.header
            }
        }
    };
}
pub(crate) use impl_frame;

#[cfg(test)]
mod tests {
    use super::*;
    use bytemuck::Zeroable;

    #[test]
    fn every_frame_starts_with_its_header() {
        fn header_offset<T: Frame>(frame: &T) -> usize {
            let frame_addr = std::ptr::from_ref(frame) as usize;
            std::ptr::from_ref(frame.header()) as usize - frame_addr
        }
        assert_eq!(header_offset(&TruthFrame::zeroed()), 0);
        assert_eq!(header_offset(&DetectionFrame::zeroed()), 0);
        assert_eq!(header_offset(&WorldFrame::zeroed()), 0);
        assert_eq!(header_offset(&RefereeFrame::zeroed()), 0);
        assert_eq!(header_offset(&TaskFrame::zeroed()), 0);
        assert_eq!(header_offset(&CommandFrame::zeroed()), 0);
        assert_eq!(header_offset(&RadioFrame::zeroed()), 0);
        assert_eq!(header_offset(&OperatorFrame::zeroed()), 0);
        assert_eq!(header_offset(&GeometryFrame::zeroed()), 0);
        assert_eq!(header_offset(&DebugFrame::zeroed()), 0);
        assert_eq!(header_offset(&*bytemuck::zeroed_box::<StatsFrame>()), 0);
        assert_eq!(header_offset(&*bytemuck::zeroed_box::<CameraFrame>()), 0);
    }

    #[test]
    fn clear_resets_a_recycled_frame() {
        let mut world = WorldFrame::zeroed();
        world.header.sequence = 7;
        world.ours[3].valid = 1;
        world.clear();
        assert_eq!(world.header.sequence, 0);
        assert_eq!(world.ours[3].valid, 0);
    }
}
