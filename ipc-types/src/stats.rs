use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;

use crate::{FrameHeader, assert_size, impl_frame};

/// The stages of the pipeline, in data-flow order.
#[repr(u32)]
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    strum::FromRepr,
    strum::EnumIter,
    strum::EnumString,
    strum::IntoStaticStr,
    strum::Display,
)]
#[strum(serialize_all = "kebab-case")]
pub enum StageId {
    /// The built-in world: physics, both teams, referee, camera.
    Sim = 0,
    /// Camera pixels to detections.
    Vision = 1,
    /// Detections to the filtered world.
    Tracker = 2,
    /// World and referee to tasks.
    Strategy = 3,
    /// Tasks to collision-free paths and robot commands.
    Planner = 4,
    /// Commands to the robots, with the safety limits.
    Radio = 5,
    /// Every topic to an append-only log.
    Logger = 6,
    /// Read-only: serves the live field view and latency panel to browsers.
    Viewer = 7,
    /// Our side of the game controller's team protocol: registration, keeper,
    /// advantage choice.
    TeamClient = 8,
}

impl StageId {
    /// Number of stages.
    pub const COUNT: usize = 9;

    /// The stage's name, as on the command line.
    pub fn name(self) -> &'static str {
        self.into()
    }
}

/// Bytes a serialized histogram may take in a stats frame.
pub const HISTOGRAM_SLOT_BYTES: usize = 4096;

/// An hdrhistogram in its V2 serialization, in a fixed-size slot.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, ZeroCopySend)]
pub struct HistogramSlot {
    /// Bytes used in `bytes`; zero for an empty histogram.
    pub len: u32,
    /// Nonzero when the histogram did not fit and was left out.
    pub overflowed: u32,
    /// The serialized histogram.
    pub bytes: [u8; HISTOGRAM_SLOT_BYTES],
}

/// Bits of [`StatsFrame::flags`].
pub mod stats_flags {
    /// The stage's first stats frame: it is set up and waiting for input.
    pub const READY: u32 = 1 << 0;
    /// The stage's last stats frame before a clean exit.
    pub const FINAL: u32 = 1 << 1;
    /// The stage handled at least one camera frame id in this interval.
    pub const HAS_CAMERA_FRAMES: u32 = 1 << 2;
}

/// What one stage did in one interval (about a second): counters are deltas over the
/// interval, histograms hold only the interval's samples. The supervisor merges them.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, ZeroCopySend)]
pub struct StatsFrame {
    /// Common header; `sequence` counts this stage process's stats frames.
    pub header: FrameHeader,
    /// A [`StageId`].
    pub stage: u32,
    /// Process id of the stage.
    pub pid: u32,
    /// Bits from [`stats_flags`].
    pub flags: u32,
    /// Keeps the layout free of padding.
    pub reserved: u32,
    /// Start of the interval.
    pub interval_start_ns: u64,
    /// End of the interval.
    pub interval_end_ns: u64,
    /// Frames taken from the trigger topic.
    pub frames_in: u64,
    /// Wake-ups that published at least one frame.
    pub frames_out: u64,
    /// Frames of the trigger topic the stage never handled (sequence gaps).
    pub skipped: u64,
    /// Inputs rejected as malformed, and handler errors.
    pub rejected: u64,
    /// Lowest camera frame id handled in the interval.
    pub first_camera_frame_id: u64,
    /// Highest camera frame id handled in the interval.
    pub last_camera_frame_id: u64,
    /// Camera frame ids that reached this stage's end-to-end mark within the deadline.
    pub end_to_end_on_time: u64,
    /// Camera frame ids that reached it after the deadline.
    pub end_to_end_late: u64,
    /// Time from taking a frame to finishing with it, ns.
    pub processing_ns: HistogramSlot,
    /// Time from the camera capture to taking the frame, ns.
    pub age_ns: HistogramSlot,
    /// Time from the camera capture to the end-to-end mark, ns (the radio's send).
    pub end_to_end_ns: HistogramSlot,
}
assert_size!(StatsFrame, 12_440);
impl_frame!(StatsFrame);

impl StatsFrame {
    /// The stage that sent this, if this version knows it.
    pub fn stage(&self) -> Option<StageId> {
        StageId::from_repr(self.stage)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use strum::IntoEnumIterator;

    #[test]
    fn count_is_every_stage() {
        assert_eq!(StageId::iter().count(), StageId::COUNT);
        assert_eq!(StageId::Viewer.name(), "viewer");
        assert_eq!("viewer".parse::<StageId>(), Ok(StageId::Viewer));
    }
}
