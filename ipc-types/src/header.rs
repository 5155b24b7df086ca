use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;

/// The header every frame starts with.
///
/// Times are `CLOCK_MONOTONIC` nanoseconds, comparable across the processes of one
/// machine. `camera_frame_id` and `capture_time_ns` are copied from the camera frame a
/// frame derives from, so the radio can tell how long camera frame N took to become a
/// robot command.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable, ZeroCopySend)]
pub struct FrameHeader {
    /// Counts the frames of one publisher; gaps mean frames a subscriber never saw.
    pub sequence: u64,
    /// Id of the camera frame this frame derives from.
    pub camera_frame_id: u64,
    /// When that camera frame was captured.
    pub capture_time_ns: u64,
    /// When this frame was published.
    pub publish_time_ns: u64,
}

/// A frame that travels through shared memory.
pub trait Frame: Pod + ZeroCopySend + core::fmt::Debug {
    /// The header at the start of the frame.
    fn header(&self) -> &FrameHeader;
    /// The header, writable.
    fn header_mut(&mut self) -> &mut FrameHeader;
    /// Resets a recycled sample before a publisher fills it: all zero by default.
    /// Frames too large to clear every time (camera images) override it.
    fn clear(&mut self) {
        bytemuck::write_zeroes(self);
    }
}

/// A boolean stored as a `u32` so that frames stay [`Pod`]: zero is false.
pub fn flag(value: bool) -> u32 {
    u32::from(value)
}
