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

/// What a restarted simulator resumes from: the last truth and referee state the
/// previous simulator process published. The supervisor keeps it for the restart.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, ZeroCopySend)]
pub struct SimSnapshot {
    /// [`crate::LAYOUT_VERSION`] of the writer; anything else is not a snapshot.
    pub layout_version: u32,
    /// Keeps the layout free of padding.
    pub reserved: u32,
    /// The last truth published.
    pub truth: TruthFrame,
    /// The last referee state published.
    pub referee: crate::RefereeFrame,
}
assert_size!(SimSnapshot, 2_288);

/// Why bytes are not a simulator snapshot.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SnapshotError {
    /// The bytes are not one snapshot long.
    WrongSize {
        /// Bytes given.
        len: usize,
    },
    /// The snapshot was written by another layout version.
    WrongVersion(u32),
}

impl core::fmt::Display for SnapshotError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::WrongSize { len } => write!(
                f,
                "a simulator snapshot has {} bytes, not {len}",
                size_of::<SimSnapshot>()
            ),
            Self::WrongVersion(version) => write!(
                f,
                "snapshot of layout version {version}, expected {}",
                crate::LAYOUT_VERSION
            ),
        }
    }
}

impl std::error::Error for SnapshotError {}

impl SimSnapshot {
    /// A snapshot of `truth` and `referee`.
    pub fn new(truth: &TruthFrame, referee: &crate::RefereeFrame) -> Self {
        Self {
            layout_version: crate::LAYOUT_VERSION,
            reserved: 0,
            truth: *truth,
            referee: *referee,
        }
    }

    /// Reads a snapshot from its bytes.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, SnapshotError> {
        let snapshot: Self = bytemuck::try_pod_read_unaligned(bytes)
            .map_err(|_| SnapshotError::WrongSize { len: bytes.len() })?;
        if snapshot.layout_version != crate::LAYOUT_VERSION {
            return Err(SnapshotError::WrongVersion(snapshot.layout_version));
        }
        Ok(snapshot)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn snapshot_round_trips_and_rejects_garbage() {
        let mut truth = TruthFrame::zeroed();
        truth.header.camera_frame_id = 41;
        let snapshot = SimSnapshot::new(&truth, &crate::RefereeFrame::zeroed());
        let bytes = bytemuck::bytes_of(&snapshot);
        let read = SimSnapshot::from_bytes(bytes).expect("valid");
        assert_eq!(read.truth.header.camera_frame_id, 41);
        assert_eq!(
            SimSnapshot::from_bytes(&bytes[1..]).map(|_| ()),
            Err(SnapshotError::WrongSize { len: 2_287 })
        );
        let mut other = snapshot;
        other.layout_version = 0;
        assert_eq!(
            SimSnapshot::from_bytes(bytemuck::bytes_of(&other)).map(|_| ()),
            Err(SnapshotError::WrongVersion(0))
        );
    }
}
