//! Which topic a record holds, and how a frame becomes a payload and back.
//!
//! A payload is the frame's bytes as published, with its trailing zero bytes left out:
//! frames have fixed capacities and most of a frame is unused, zeroed capacity, so this
//! keeps logs small without a compressor in the hot path. Reading pads the payload with
//! zeros to the frame's size. Camera frames keep only what describes the image and its
//! rows (the rest of their buffer holds stale pixels, not zeros).

use bytemuck::{Pod, Zeroable};
use ipc_types::{
    CameraFrame, CommandFrame, DebugFrame, DetectionFrame, GeometryFrame, OperatorFrame,
    RadioFrame, RefereeFrame, StatsFrame, TaskFrame, TruthFrame, WorldFrame,
};

/// What a record holds: a topic's frame, or a note of the logger's own.
#[repr(u16)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, strum::EnumIter)]
pub enum TopicId {
    /// A [`LoggerEvent`]: the logger started, resumed a file, lost frames.
    Event = 0,
    /// `CameraFrame`s (decimated).
    Camera = 1,
    /// `TruthFrame`s.
    Truth = 2,
    /// `GeometryFrame`s.
    Geometry = 3,
    /// `DetectionFrame`s.
    Detections = 4,
    /// `WorldFrame`s.
    World = 5,
    /// `RefereeFrame`s.
    Referee = 6,
    /// `TaskFrame`s.
    Tasks = 7,
    /// `CommandFrame`s.
    Commands = 8,
    /// `RadioFrame`s.
    Radio = 9,
    /// `OperatorFrame`s.
    Operator = 10,
    /// `DebugFrame`s.
    Debug = 11,
    /// `StatsFrame`s.
    Stats = 12,
    /// `TeamLinkFrame`s.
    TeamLink = 13,
    /// `RobotFeedbackFrame`s.
    Feedback = 14,
}

impl TopicId {
    /// The topic of a record's topic number.
    pub fn from_u16(value: u16) -> Option<Self> {
        use strum::IntoEnumIterator;
        Self::iter().find(|t| *t as u16 == value)
    }

    /// The topic's name, the pipeline's topic of the same name (`event` for the
    /// logger's notes; the logger's tests hold the names to the stack's topics).
    pub fn name(self) -> &'static str {
        match self {
            Self::Event => "event",
            Self::Camera => "camera",
            Self::Truth => "truth",
            Self::Geometry => "geometry",
            Self::Detections => "detections",
            Self::World => "world",
            Self::Referee => "referee",
            Self::Tasks => "tasks",
            Self::Commands => "commands",
            Self::Radio => "radio",
            Self::Operator => "operator",
            Self::Debug => "debug",
            Self::Stats => "stats",
            Self::TeamLink => "team_link",
            Self::Feedback => "feedback",
        }
    }

    /// The topic called `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        use strum::IntoEnumIterator;
        Self::iter().find(|t| t.name() == name)
    }

    /// Bytes of the topic's frame.
    pub fn frame_size(self) -> usize {
        match self {
            Self::Event => size_of::<LoggerEvent>(),
            Self::Camera => size_of::<CameraFrame>(),
            Self::Truth => size_of::<TruthFrame>(),
            Self::Geometry => size_of::<GeometryFrame>(),
            Self::Detections => size_of::<DetectionFrame>(),
            Self::World => size_of::<WorldFrame>(),
            Self::Referee => size_of::<RefereeFrame>(),
            Self::Tasks => size_of::<TaskFrame>(),
            Self::Commands => size_of::<CommandFrame>(),
            Self::Radio => size_of::<RadioFrame>(),
            Self::Operator => size_of::<OperatorFrame>(),
            Self::Debug => size_of::<DebugFrame>(),
            Self::Stats => size_of::<StatsFrame>(),
            Self::TeamLink => size_of::<ipc_types::TeamLinkFrame>(),
            Self::Feedback => size_of::<ipc_types::RobotFeedbackFrame>(),
        }
    }
}

/// What a [`LoggerEvent`] says.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, strum::FromRepr)]
pub enum EventKind {
    /// A logger process started this file.
    Created = 1,
    /// A logger process went on with this file after another one stopped; `bytes` is
    /// the torn tail it cut off first (0 after a clean stop).
    Resumed = 2,
    /// Frames of `topic` never reached the log: `count` of them, found from a gap in the
    /// publisher's sequence numbers.
    Lost = 3,
    /// The logger stopped writing (`reason`): the disk is full, failing, or at the
    /// free-space reserve. Nothing follows in the file.
    Stopped = 4,
    /// The log goes on in part `count` ([`crate::parts`]); the last record of a part.
    Continued = 5,
}

/// A note of the logger's own, in records of [`TopicId::Event`].
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct LoggerEvent {
    /// An [`EventKind`].
    pub kind: u32,
    /// The logger's process id.
    pub pid: u32,
    /// [`EventKind::Lost`]: the topic number.
    pub topic: u32,
    /// [`EventKind::Stopped`]: why, 1 the free-space reserve, 2 a failed write; else 0.
    pub reason: u32,
    /// [`EventKind::Lost`]: frames lost. [`EventKind::Created`], [`EventKind::Continued`]:
    /// the number of the part created, or continued in.
    pub count: u64,
    /// [`EventKind::Resumed`]: torn bytes cut off. [`EventKind::Stopped`] at the
    /// reserve: bytes free.
    pub bytes: u64,
}

/// Why a payload cannot be a frame.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum PayloadError {
    /// Longer than the frame.
    #[error("{topic} payload of {len} bytes is longer than its {size}-byte frame")]
    TooLong {
        /// The topic.
        topic: &'static str,
        /// Payload bytes.
        len: usize,
        /// Frame bytes.
        size: usize,
    },
    /// A topic number this version does not know.
    #[error("unknown topic number {0}")]
    UnknownTopic(u16),
}

/// The part of `frame` (the bytes of a `topic` frame) a record keeps.
pub fn encode(topic: TopicId, frame: &[u8]) -> &[u8] {
    if topic == TopicId::Camera {
        return &frame[..camera_len(frame).min(frame.len())];
    }
    let end = frame
        .iter()
        .rposition(|&b| b != 0)
        .map_or(0, |last| last + 1);
    &frame[..end]
}

/// Bytes of a camera frame that describe the image: the fixed fields and the rows.
fn camera_len(frame: &[u8]) -> usize {
    let fixed = std::mem::offset_of!(CameraFrame, pixels);
    let Ok(camera) = bytemuck::try_from_bytes::<CameraFrame>(frame) else {
        return fixed;
    };
    match camera.validate() {
        Ok(()) => {
            fixed
                + (camera.height as usize - 1) * camera.stride_bytes as usize
                + camera.width as usize * ipc_types::RGB8_BYTES_PER_PIXEL
        }
        Err(_) => fixed,
    }
}

/// Copies a `topic` payload into `frame` (the frame's bytes), zeroing the rest.
pub fn decode_into(topic: TopicId, payload: &[u8], frame: &mut [u8]) -> Result<(), PayloadError> {
    if payload.len() > frame.len() {
        return Err(PayloadError::TooLong {
            topic: topic.name(),
            len: payload.len(),
            size: frame.len(),
        });
    }
    frame[..payload.len()].copy_from_slice(payload);
    frame[payload.len()..].fill(0);
    Ok(())
}

/// A `topic` payload as a frame of type `T`, boxed (frames can be megabytes).
pub fn decode<T: Pod>(topic: TopicId, payload: &[u8]) -> Result<Box<T>, PayloadError> {
    let mut frame: Box<T> = bytemuck::zeroed_box();
    if size_of::<T>() != topic.frame_size() {
        return Err(PayloadError::TooLong {
            topic: topic.name(),
            len: payload.len(),
            size: size_of::<T>(),
        });
    }
    decode_into(topic, payload, bytemuck::bytes_of_mut(frame.as_mut()))?;
    Ok(frame)
}

#[cfg(test)]
mod tests {
    use super::*;
    use strum::IntoEnumIterator;

    #[test]
    fn topic_numbers_and_names_round_trip() {
        for topic in TopicId::iter() {
            assert_eq!(TopicId::from_u16(topic as u16), Some(topic));
            assert_eq!(TopicId::from_name(topic.name()), Some(topic));
        }
        assert_eq!(TopicId::from_u16(999), None);
    }

    #[test]
    fn trailing_zeros_are_left_out_and_come_back() {
        let mut world = WorldFrame::zeroed();
        world.header.sequence = 3;
        world.ours[1].valid = 1;
        let bytes = bytemuck::bytes_of(&world);
        let payload = encode(TopicId::World, bytes);
        assert!(payload.len() < bytes.len());
        let back: Box<WorldFrame> = decode(TopicId::World, payload).expect("decode");
        assert_eq!(bytemuck::bytes_of(back.as_ref()), bytes);
        assert!(encode(TopicId::World, bytemuck::bytes_of(&WorldFrame::zeroed())).is_empty());
    }

    #[test]
    fn camera_frames_keep_only_their_image() {
        let mut camera: Box<CameraFrame> = bytemuck::zeroed_box();
        camera.set_rgb8_layout(4, 2);
        camera.pixels.fill(9);
        let payload = encode(TopicId::Camera, bytemuck::bytes_of(camera.as_ref()));
        assert_eq!(
            payload.len(),
            std::mem::offset_of!(CameraFrame, pixels) + 4 * 2 * 3
        );
        let back: Box<CameraFrame> = decode(TopicId::Camera, payload).expect("decode");
        assert_eq!(back.row(1), camera.row(1));
        camera.width = 0;
        let payload = encode(TopicId::Camera, bytemuck::bytes_of(camera.as_ref()));
        assert_eq!(payload.len(), std::mem::offset_of!(CameraFrame, pixels));
    }

    #[test]
    fn too_long_payloads_are_refused() {
        let long = std::mem::size_of::<RefereeFrame>() + 1;
        let error = decode::<RefereeFrame>(TopicId::Referee, &vec![1; long]).expect_err("long");
        assert!(
            error.to_string().contains(&format!("{long} bytes")),
            "{error}"
        );
        assert!(decode::<RefereeFrame>(TopicId::World, &[]).is_err());
    }
}
