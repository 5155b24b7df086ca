use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;

use crate::{FrameHeader, assert_size, impl_frame};

/// Where the team client's connection to the game controller stands.
#[repr(u32)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, strum::FromRepr, strum::Display)]
#[strum(serialize_all = "kebab-case")]
pub enum TeamLinkState {
    /// No game controller to talk to (none configured, or the team client not running).
    #[default]
    Off = 0,
    /// Opening the TCP connection.
    Connecting = 1,
    /// Connected; the registration is under way.
    Registering = 2,
    /// Registered: requests are answered.
    Registered = 3,
    /// The connection failed or was refused; waiting before the next attempt.
    Backoff = 4,
}

/// Whether the game controller verified our signature, as in `ControllerReply`.
#[repr(u32)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, strum::FromRepr, strum::Display)]
#[strum(serialize_all = "kebab-case")]
pub enum TeamVerification {
    /// Not said (yet).
    #[default]
    Unknown = 0,
    /// Signed requests are verified.
    Verified = 1,
    /// Requests are taken unsigned.
    Unverified = 2,
}

/// An advantage choice, as in the team protocol's `AdvantageChoice`.
#[repr(u32)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, strum::FromRepr, strum::Display)]
#[strum(serialize_all = "kebab-case")]
pub enum AdvantageChoice {
    /// Stop the game for the opponent's foul.
    #[default]
    Stop = 0,
    /// Play on.
    Continue = 1,
}

/// Marks "no keeper asked for".
pub const NO_KEEPER: u32 = u32::MAX;

/// Bytes the controller's address may take in a frame.
pub const TEAM_LINK_ADDRESS_BYTES: usize = 64;

/// Bytes the last rejection's reason may take in a frame.
pub const TEAM_LINK_REASON_BYTES: usize = 128;

/// The team client's connection to the game controller's team port, published at
/// every change and once a second.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, ZeroCopySend)]
pub struct TeamLinkFrame {
    /// Common header.
    pub header: FrameHeader,
    /// A [`TeamLinkState`].
    pub state: u32,
    /// A [`TeamVerification`].
    pub verification: u32,
    /// The advantage choice last sent, an [`AdvantageChoice`].
    pub advantage: u32,
    /// The keeper last asked for, or [`NO_KEEPER`].
    pub desired_keeper: u32,
    /// Registrations accepted since the start.
    pub registrations: u32,
    /// Connections that failed or were closed since the start.
    pub disconnects: u32,
    /// Requests answered since the start.
    pub replies: u32,
    /// Requests rejected since the start.
    pub rejections: u32,
    /// The controller's address ([`crate::read_text`]).
    pub controller: [u8; TEAM_LINK_ADDRESS_BYTES],
    /// The reason of the last rejection, or of the last failed connection
    /// ([`crate::read_text`]).
    pub last_error: [u8; TEAM_LINK_REASON_BYTES],
}
assert_size!(TeamLinkFrame, 256);
impl_frame!(TeamLinkFrame);

impl TeamLinkFrame {
    /// The connection's state, if this version knows it.
    pub fn state(&self) -> Option<TeamLinkState> {
        TeamLinkState::from_repr(self.state)
    }

    /// The controller's address.
    pub fn controller(&self) -> &str {
        crate::read_text(&self.controller)
    }

    /// The last error.
    pub fn last_error(&self) -> &str {
        crate::read_text(&self.last_error)
    }
}
