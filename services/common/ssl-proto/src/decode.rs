//! Checked decoding of the league's datagrams into the pipeline's frames: ssl-vision's
//! `SSL_WrapperPacket` to a [`DetectionFrame`] (and a [`GeometryFrame`]) in metres on
//! our clock, the game controller's `Referee` to a [`RefereeFrame`]. The tracker
//! decodes network input with it and the logger league logs; both own their sockets or
//! files, this only judges bytes.
//!
//! Datagrams come from the network, so every value used is checked, with an error
//! naming the value: exact about what a value means, liberal about how a legal producer
//! writes it, and one bad entity never takes the rest of a frame with it.
//!
//! - A packet whose frame-wide values make no sense (times, camera id, field size) is
//!   rejected whole; a ball or robot with a nonsensical value is dropped, reported in
//!   [`VisionPacket::dropped`], and the rest of the frame is kept.
//! - Any finite orientation is an angle: producers send [-π, π] in single precision
//!   (ssl-vision, grSim; the f32 π is above π), a little beyond it with noise (the
//!   ER-Force simulator), or [0, 2π) (seen in practice; an f32 2π is above τ), and it
//!   is wrapped into (-π, π]. More ball candidates than a frame holds keep the most
//!   confident. Times are on the sender's clock (grSim's simulated time starts at
//!   -1 s): only their difference is used.
//! - Optional fields a producer leaves out take the league's documented meaning: no
//!   `models` is no ball model (the stages keep the one they assume), no
//!   `penalty_area_*` is read off the `field_lines`, else the configured field's.
//!
//! Values the stack does not use (team names, game events) are not checked. Required
//! proto2 fields missing on the wire decode as zero (prost does not check them); the
//! checks below reject the zeros that make no sense (an empty field, no packet
//! timestamp).

use std::collections::BTreeMap;
use std::ops::RangeInclusive;

use bytemuck::Zeroable;
use field::Field;
use ipc_types::{
    BallModel, BallState, CameraCalibration, DetectedBall, DetectedRobot, DetectionFrame,
    FieldSize, FrameHeader, GeometryFrame, MAX_CAMERAS, MAX_ROBOTS, NO_COMMAND, RefereeCommand,
    RefereeFrame, RefereeSource, RefereeStage, RobotState, TeamInfo, flag,
};
use prost::Message;

use crate::referee::{Referee, TeamInfo as WireTeamInfo};
use crate::udp::MAX_DATAGRAM;
use crate::vision::{
    SslDetectionBall, SslDetectionFrame, SslDetectionRobot, SslGeometryData, SslGeometryFieldSize,
    SslWrapperPacket,
};

/// `t_sent` may precede `t_capture` by this much (clocks read in a different order), s.
pub const MAX_SEND_BEFORE_CAPTURE_S: f64 = 1e-3;
/// Vision taking longer than this from capture to sending is not believed, s.
pub const MAX_VISION_DELAY_S: f64 = 1.0;
/// Positions farther than this outside the boundary walls are absurd, m.
pub const COORDINATE_MARGIN_M: f64 = 1.0;
/// Heights (ball or robot) outside this range are absurd, m.
const HEIGHT_RANGE_M: RangeInclusive<f64> = -1.0..=10.0;
/// Field dimensions at or beyond this are absurd, m.
const MAX_LENGTH_M: f64 = 100.0;

/// Why a datagram was rejected; names what was wrong.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PacketError {
    /// Larger than any UDP datagram.
    #[error("datagram of {bytes} bytes exceeds the {MAX_DATAGRAM} a UDP datagram can carry")]
    Oversized {
        /// Its length.
        bytes: usize,
    },
    /// Not the message at all (truncated, wrong wire types, bad lengths).
    #[error("malformed {message}: {source}")]
    Malformed {
        /// The message expected.
        message: &'static str,
        /// What prost said.
        source: prost::DecodeError,
    },
    /// A value that must be there is not.
    #[error("{field} is missing")]
    Missing {
        /// Which.
        field: &'static str,
    },
    /// NaN or infinite.
    #[error("{field} is not a finite number")]
    NotFinite {
        /// Which value, e.g. `detection.balls[0].x`.
        field: String,
    },
    /// A number outside what makes sense.
    #[error("{field} = {value} {expected}")]
    OutOfRange {
        /// Which value.
        field: String,
        /// The value, in the wire's units.
        value: f64,
        /// What it must be.
        expected: &'static str,
    },
    /// More objects than can exist.
    #[error("{count} {what} is more than the {max} there can be")]
    TooMany {
        /// What was counted.
        what: &'static str,
        /// How many came.
        count: usize,
        /// How many there can be.
        max: usize,
    },
    /// A camera's frame captured before the latest one taken from that camera (a
    /// datagram overtaken on the network, or a duplicate).
    #[error(
        "detection.t_capture_camera = {t_s} s of camera {camera} is not after {latest_s} s, \
         that camera's latest frame"
    )]
    OutOfOrder {
        /// The camera.
        camera: u32,
        /// Its `t_capture_camera`.
        t_s: f64,
        /// The latest `t_capture_camera` taken from that camera.
        latest_s: f64,
    },
    /// A second source (game controller, vision producer, tracker), after the first was
    /// taken.
    #[error("packet from {from}, not from {taken}, the source taken")]
    ForeignSource {
        /// Where it came from.
        from: String,
        /// The source taken.
        taken: String,
    },
    /// An enum value this version does not know.
    #[error("{field} = {value} is not a known value")]
    Unknown {
        /// Which.
        field: &'static str,
        /// The number on the wire.
        value: i32,
    },
}

/// A vision datagram's content, as frames ready to publish.
#[derive(Clone, Debug)]
pub struct VisionPacket {
    /// One camera's detections in metres; the header carries the frame number as the
    /// camera frame id and the capture time on our clock (sequence and publish time
    /// zero).
    pub detections: Option<DetectionFrame>,
    /// Geometry in metres (header zero), with the venue's ball model where the packet
    /// carries one.
    pub geometry: Option<GeometryFrame>,
    /// The camera's own capture time (`t_capture_camera`, checked finite), where sent.
    pub camera_capture_s: Option<f64>,
    /// Balls and robots left out of `detections`, each with what was wrong, and the
    /// detections themselves when a packet with geometry carried them out of order.
    pub dropped: Vec<PacketError>,
}

/// Packets and entities so far.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PacketCounts {
    /// Packets decoded.
    pub accepted: u64,
    /// Packets rejected.
    pub rejected: u64,
    /// Balls, robots and out-of-order detections dropped from accepted packets.
    pub dropped: u64,
}

impl PacketCounts {
    fn count<T>(&mut self, result: &Result<T, PacketError>) {
        match result {
            Ok(_) => self.accepted += 1,
            Err(_) => self.rejected += 1,
        }
    }
}

impl PacketError {
    /// What was wrong, without the entity's index, for counting drops by reason:
    /// `detection.robots_blue[*].orientation is not a finite number`.
    pub fn reason(&self) -> String {
        let mut reason = String::new();
        let mut in_index = false;
        for c in self.to_string().chars() {
            match c {
                '[' => {
                    in_index = true;
                    reason.push_str("[*]");
                }
                ']' => in_index = false,
                _ if in_index => {}
                _ => reason.push(c),
            }
        }
        // Drop the value: `... = 1e6 mm lies far outside` -> `... lies far outside`.
        match reason.split_once(" = ") {
            Some((what, rest)) => match rest.split_once(' ') {
                Some((_value, expected)) => format!("{what} {expected}"),
                None => what.to_owned(),
            },
            None => reason,
        }
    }
}

/// Decodes vision datagrams and counts them. Its limits follow the field: the one it
/// was made with, then the latest geometry it accepted (the number of robots a team
/// fields, which geometry does not carry, stays from the first).
#[derive(Clone, Debug)]
pub struct VisionDecoder {
    field: Field,
    counts: PacketCounts,
    dropped: BTreeMap<String, u64>,
    /// The latest `t_capture_camera` taken, by camera id.
    latest_capture_s: [Option<f64>; MAX_CAMERAS],
    /// The sender taken by [`VisionDecoder::decode_from`] and when it was last heard.
    source: Option<(std::net::SocketAddr, u64)>,
}

/// How far back a camera's capture time may jump and still be an overtaken datagram;
/// further back, the camera (or its producer) restarted and its clock with it.
pub const CAMERA_RESTART_S: f64 = 1.0;

impl VisionDecoder {
    /// A decoder for `field`.
    pub fn new(field: &Field) -> Self {
        Self {
            field: field.clone(),
            counts: PacketCounts::default(),
            dropped: BTreeMap::new(),
            latest_capture_s: [None; MAX_CAMERAS],
            source: None,
        }
    }

    /// One datagram from `from`, received at `receive_time_ns`. The first sender
    /// (address and port) whose packet is accepted is the vision producer until it is
    /// silent for [`SOURCE_SILENCE_NS`] (ssl-vision sends every camera from one
    /// socket; a restarted one is taken again); datagrams of any other sender are
    /// rejected as foreign before they are decoded, so a flood or a second producer
    /// on the group costs little and never reaches the tracker.
    pub fn decode_from(
        &mut self,
        bytes: &[u8],
        from: std::net::SocketAddr,
        receive_time_ns: u64,
    ) -> Result<VisionPacket, PacketError> {
        if let Some((taken, heard_ns)) = self.source
            && taken != from
            && receive_time_ns.saturating_sub(heard_ns) < SOURCE_SILENCE_NS
        {
            let foreign = Err(PacketError::ForeignSource {
                from: format!("vision producer {from}"),
                taken: format!("vision producer {taken}"),
            });
            self.counts.count(&foreign);
            return foreign;
        }
        let result = self.decode(bytes, receive_time_ns);
        if result.is_ok() {
            self.source = Some((from, receive_time_ns));
        }
        result
    }

    /// One datagram received at `receive_time_ns` (`CLOCK_MONOTONIC`). Detections are
    /// taken in the order of their camera's `t_capture_camera` where the producer sends
    /// it: an earlier frame than the latest of its camera (up to [`CAMERA_RESTART_S`]
    /// back) is out of order, and rejected, or dropped from a packet that also
    /// carries geometry.
    pub fn decode(
        &mut self,
        bytes: &[u8],
        receive_time_ns: u64,
    ) -> Result<VisionPacket, PacketError> {
        let result = vision_packet(bytes, receive_time_ns, &self.field)
            .and_then(|packet| self.in_camera_order(packet));
        self.counts.count(&result);
        if let Ok(packet) = &result {
            if let Some(geometry) = &packet.geometry {
                self.field = Field::new(geometry.field);
            }
            self.counts.dropped += packet.dropped.len() as u64;
            for error in &packet.dropped {
                *self.dropped.entry(error.reason()).or_default() += 1;
            }
        }
        result
    }

    fn in_camera_order(&mut self, mut packet: VisionPacket) -> Result<VisionPacket, PacketError> {
        let (Some(detections), Some(t_s)) = (&packet.detections, packet.camera_capture_s) else {
            return Ok(packet);
        };
        let camera = detections.camera_id;
        let latest = &mut self.latest_capture_s[camera as usize];
        match *latest {
            Some(latest_s) if t_s <= latest_s && latest_s - t_s < CAMERA_RESTART_S => {
                let error = PacketError::OutOfOrder {
                    camera,
                    t_s,
                    latest_s,
                };
                if packet.geometry.is_none() {
                    return Err(error);
                }
                packet.detections = None;
                packet.dropped.push(error);
            }
            _ => *latest = Some(t_s),
        }
        Ok(packet)
    }

    /// Packets so far.
    pub fn counts(&self) -> PacketCounts {
        self.counts
    }

    /// Balls, robots and out-of-order detections dropped so far, by [`PacketError::reason`].
    pub fn dropped(&self) -> &BTreeMap<String, u64> {
        &self.dropped
    }

    /// The field whose limits apply.
    pub fn field(&self) -> &Field {
        &self.field
    }
}

/// Decodes referee datagrams and counts them.
#[derive(Clone, Debug)]
pub struct RefereeDecoder {
    field: Field,
    counts: PacketCounts,
    /// The game controller taken, by address, port and `source_identifier`, and when
    /// it was last heard.
    source: Option<(std::net::SocketAddr, Option<String>, u64)>,
}

impl RefereeDecoder {
    /// A decoder for `field` (bounds the designated position; gives the robots a team
    /// may field when the referee does not say).
    pub fn new(field: &Field) -> Self {
        Self {
            field: field.clone(),
            counts: PacketCounts::default(),
            source: None,
        }
    }

    /// One datagram, as a frame ready to publish (header zero).
    pub fn decode(&mut self, bytes: &[u8]) -> Result<RefereeFrame, PacketError> {
        let result = referee_packet(bytes, &self.field);
        self.counts.count(&result);
        result
    }

    /// One datagram from `from`, received at `receive_time_ns`. The first game
    /// controller whose packet is accepted (its address, port and `source_identifier`)
    /// is the one taken until it is silent for [`SOURCE_SILENCE_NS`] (a controller sends
    /// ten times a second; a restarted one is taken again); any other is rejected as
    /// foreign, so neither a second controller nor a sender of altered copies ever
    /// steers the match. Another sender's datagrams are refused before they are decoded.
    pub fn decode_from(
        &mut self,
        bytes: &[u8],
        from: std::net::SocketAddr,
        receive_time_ns: u64,
    ) -> Result<RefereeFrame, PacketError> {
        let live = |heard_ns: u64| receive_time_ns.saturating_sub(heard_ns) < SOURCE_SILENCE_NS;
        let result = match &self.source {
            Some((address, identifier, heard_ns)) if *address != from && live(*heard_ns) => {
                Err(PacketError::ForeignSource {
                    from: from.to_string(),
                    taken: describe_source(address, identifier.as_deref()),
                })
            }
            // Past the check above, a live source taken has this address.
            _ => referee(bytes, &self.field).and_then(|(frame, identifier)| match &self.source {
                Some((address, taken, heard_ns)) if live(*heard_ns) && *taken != identifier => {
                    Err(PacketError::ForeignSource {
                        from: describe_source(&from, identifier.as_deref()),
                        taken: describe_source(address, taken.as_deref()),
                    })
                }
                _ => {
                    self.source = Some((from, identifier, receive_time_ns));
                    Ok(frame)
                }
            }),
        };
        self.counts.count(&result);
        result
    }

    /// Packets so far.
    pub fn counts(&self) -> PacketCounts {
        self.counts
    }

    /// Uses another field's limits from now on.
    pub fn set_field(&mut self, field: &Field) {
        self.field = field.clone();
    }
}

/// An `SSL_WrapperPacket` received at `receive_time_ns`: its detections with the capture
/// time moved to our clock (`receive - (t_sent - t_capture)`), and its geometry.
/// Positions must lie within [`COORDINATE_MARGIN_M`] of `field`'s walls.
pub fn vision_packet(
    bytes: &[u8],
    receive_time_ns: u64,
    field: &Field,
) -> Result<VisionPacket, PacketError> {
    check_size(bytes)?;
    let packet = SslWrapperPacket::decode(bytes).map_err(|source| PacketError::Malformed {
        message: "SSL_WrapperPacket",
        source,
    })?;
    if packet.detection.is_none() && packet.geometry.is_none() {
        return Err(PacketError::Missing {
            field: "SSL_WrapperPacket.detection or .geometry",
        });
    }
    let mut dropped = Vec::new();
    let camera_capture_s = packet
        .detection
        .as_ref()
        .and_then(|frame| frame.t_capture_camera)
        .map(|t| finite_f64(t, || "detection.t_capture_camera".to_owned()))
        .transpose()?;
    Ok(VisionPacket {
        detections: packet
            .detection
            .as_ref()
            .map(|frame| detections(frame, receive_time_ns, field, &mut dropped))
            .transpose()?,
        geometry: packet
            .geometry
            .as_ref()
            .map(|geometry| geometry_frame(geometry, &field.size))
            .transpose()?,
        camera_capture_s,
        dropped,
    })
}

fn describe_source(address: &std::net::SocketAddr, identifier: Option<&str>) -> String {
    match identifier {
        Some(identifier) => format!("{address} ({identifier:?})"),
        None => format!("{address} (no source_identifier)"),
    }
}

/// A `Referee` message as a frame (header zero, source network).
pub fn referee_packet(bytes: &[u8], field: &Field) -> Result<RefereeFrame, PacketError> {
    referee(bytes, field).map(|(frame, _)| frame)
}

/// A `Referee` message as a frame, and its `source_identifier`.
fn referee(bytes: &[u8], field: &Field) -> Result<(RefereeFrame, Option<String>), PacketError> {
    check_size(bytes)?;
    let referee = Referee::decode(bytes).map_err(|source| PacketError::Malformed {
        message: "Referee",
        source,
    })?;
    if referee.packet_timestamp == 0 {
        return Err(PacketError::Missing {
            field: "packet_timestamp",
        });
    }
    let stage = known("stage", referee.stage, RefereeStage::from_repr)?;
    let command = known("command", referee.command, RefereeCommand::from_repr)?;
    let next_command = match referee.next_command {
        Some(next) => known("next_command", next, RefereeCommand::from_repr)? as u32,
        None => NO_COMMAND,
    };
    let designated = referee
        .designated_position
        .map(|point| position(point.x, point.y, field, || "designated_position".to_owned()))
        .transpose()?;
    let mut frame = RefereeFrame::zeroed();
    frame.packet_timestamp_us = referee.packet_timestamp;
    frame.command_timestamp_us = referee.command_timestamp;
    frame.stage_time_left_us = referee.stage_time_left.unwrap_or(0);
    frame.action_time_remaining_us = referee.current_action_time_remaining.unwrap_or(0);
    frame.stage = stage as u32;
    frame.command = command as u32;
    frame.command_counter = referee.command_counter;
    frame.next_command = next_command;
    if let Some(point) = designated {
        frame.designated_position = point;
        frame.has_designated_position = 1;
    }
    frame.blue_team_on_positive_half = flag(referee.blue_team_on_positive_half.unwrap_or(false));
    frame.source = RefereeSource::Network as u32;
    if let Some(message) = &referee.status_message {
        ipc_types::write_text(&mut frame.status_message, message);
    }
    frame.yellow = team_info(&referee.yellow, "yellow", field)?;
    frame.blue = team_info(&referee.blue, "blue", field)?;
    let events: Vec<String> = referee
        .game_events
        .iter()
        .map(|e| game_event_line(e))
        .collect();
    frame.set_game_events(events.iter().map(String::as_str));
    Ok((frame, referee.source_identifier))
}

/// Oneof fields of `GameEvent` whose message starts with `required Team by_team = 1`
/// (ssl-game-controller `proto/state/ssl_gc_game_event.proto`): every event but the
/// deprecated ones, `no_progress_in_game` (2) and `bot_crash_drawn` (21).
const TEAM_EVENT_FIELDS: [u32; 35] = [
    3, 5, 6, 7, 8, 11, 13, 14, 15, 17, 18, 19, 20, 22, 24, 26, 27, 28, 29, 31, 32, 34, 35, 36, 37,
    38, 39, 43, 44, 45, 46, 47, 48, 51, 52,
];

/// A game event as a line: its type in words and the team it names, e.g. "Ball left
/// field touch line (yellow)". An event this version cannot read is named by its bytes'
/// length rather than dropped: the count stays right.
fn game_event_line(bytes: &[u8]) -> String {
    use crate::referee::{GameEvent, GameEventTeam, game_event::Type};
    let Ok(event) = GameEvent::decode(bytes) else {
        return format!("Unreadable game event ({} bytes)", bytes.len());
    };
    let name = match event.r#type.map(Type::try_from) {
        Some(Ok(kind)) => {
            let words = kind.as_str_name().to_ascii_lowercase().replace('_', " ");
            let mut chars = words.chars();
            chars.next().map_or_else(String::new, |first| {
                first.to_ascii_uppercase().to_string() + chars.as_str()
            })
        }
        Some(Err(_)) | None => format!("Game event {}", event.r#type.unwrap_or(0)),
    };
    let team = event_message(bytes, &TEAM_EVENT_FIELDS)
        .and_then(|message| GameEventTeam::decode(message).ok())
        .and_then(|team| match team.by_team {
            Some(1) => Some("yellow"),
            Some(2) => Some("blue"),
            _ => None,
        });
    match team {
        Some(team) => format!("{name} ({team})"),
        None => name,
    }
}

/// The bytes of the first length-delimited field of `message` numbered in `fields`.
fn event_message<'a>(mut message: &'a [u8], fields: &[u32]) -> Option<&'a [u8]> {
    use prost::encoding::{DecodeContext, WireType, decode_key, decode_varint, skip_field};
    while !message.is_empty() {
        let (number, wire) = decode_key(&mut message).ok()?;
        if wire == WireType::LengthDelimited && fields.contains(&number) {
            let len = usize::try_from(decode_varint(&mut message).ok()?).ok()?;
            return message.get(..len);
        }
        skip_field(wire, number, &mut message, DecodeContext::default()).ok()?;
    }
    None
}

/// `text` in a fixed-size field, cut where it does not fit.
fn text<const N: usize>(text: &str) -> [u8; N] {
    let mut field = [0; N];
    ipc_types::write_text(&mut field, text);
    field
}

fn check_size(bytes: &[u8]) -> Result<(), PacketError> {
    if bytes.len() > MAX_DATAGRAM {
        return Err(PacketError::Oversized { bytes: bytes.len() });
    }
    Ok(())
}

fn known<T>(field: &'static str, value: i32, from: fn(u32) -> Option<T>) -> Result<T, PacketError> {
    u32::try_from(value)
        .ok()
        .and_then(from)
        .ok_or(PacketError::Unknown { field, value })
}

fn team_info(
    team: &WireTeamInfo,
    name: &'static str,
    field: &Field,
) -> Result<TeamInfo, PacketError> {
    if team.goalkeeper as usize >= MAX_ROBOTS {
        return Err(PacketError::OutOfRange {
            field: format!("{name}.goalkeeper"),
            value: f64::from(team.goalkeeper),
            expected: "is not a robot id (0..=15)",
        });
    }
    let max_allowed_bots = team.max_allowed_bots.unwrap_or(field.size.robots_per_team);
    if max_allowed_bots as usize > MAX_ROBOTS {
        return Err(PacketError::OutOfRange {
            field: format!("{name}.max_allowed_bots"),
            value: f64::from(max_allowed_bots),
            expected: "is more than the 16 robots a team can have",
        });
    }
    Ok(TeamInfo {
        score: team.score,
        red_cards: team.red_cards,
        yellow_cards: team.yellow_cards,
        timeouts: team.timeouts,
        timeout_time_us: team.timeout_time,
        goalkeeper: team.goalkeeper,
        foul_counter: team.foul_counter.unwrap_or(0),
        ball_placement_failures: team.ball_placement_failures.unwrap_or(0),
        // Game controllers before the field existed let every team place the ball.
        can_place_ball: flag(team.can_place_ball.unwrap_or(true)),
        max_allowed_bots,
        bot_substitution_intent: flag(team.bot_substitution_intent.unwrap_or(false)),
        bot_substitution_allowed: flag(team.bot_substitution_allowed.unwrap_or(false)),
        bot_substitutions_left: team.bot_substitutions_left.unwrap_or(0),
        bot_substitution_time_left_us: team.bot_substitution_time_left.unwrap_or(0),
        yellow_card_times_us: card_times(&team.yellow_card_times),
        name: text(&team.name),
    })
}

/// The soonest-ending active cards of `times`, in the frame's slots.
fn card_times(times: &[u32]) -> [u32; ipc_types::YELLOW_CARD_SLOTS] {
    let mut active: Vec<u32> = times.iter().copied().filter(|&t| t > 0).collect();
    active.sort_unstable();
    let mut slots = [0; ipc_types::YELLOW_CARD_SLOTS];
    for (slot, time) in slots.iter_mut().zip(active) {
        *slot = time;
    }
    slots
}

/// A value checked to be finite and in `range`; `field` names it if not.
fn checked(
    value: f64,
    range: RangeInclusive<f64>,
    expected: &'static str,
    field: impl FnOnce() -> String,
) -> Result<f64, PacketError> {
    if !value.is_finite() {
        Err(PacketError::NotFinite { field: field() })
    } else if !range.contains(&value) {
        Err(PacketError::OutOfRange {
            field: field(),
            value,
            expected,
        })
    } else {
        Ok(value)
    }
}

/// A position in millimetres on the wire, in metres, within reach of the field.
fn position(
    x_mm: f32,
    y_mm: f32,
    field: &Field,
    name: impl Fn() -> String,
) -> Result<[f32; 2], PacketError> {
    let (half_x, half_y) = field.wall_extent();
    let reach =
        |half: f64| -(half + COORDINATE_MARGIN_M) * 1e3..=(half + COORDINATE_MARGIN_M) * 1e3;
    let beyond = "mm lies far outside the field";
    let x = checked(f64::from(x_mm), reach(half_x), beyond, || {
        format!("{}.x", name())
    })?;
    let y = checked(f64::from(y_mm), reach(half_y), beyond, || {
        format!("{}.y", name())
    })?;
    Ok([(x / 1e3) as f32, (y / 1e3) as f32])
}

fn finite(value: f32, name: impl FnOnce() -> String) -> Result<f64, PacketError> {
    finite_f64(f64::from(value), name)
}

fn finite_f64(value: f64, name: impl FnOnce() -> String) -> Result<f64, PacketError> {
    checked(value, f64::MIN..=f64::MAX, "", name)
}

fn confidence(value: f32, name: impl FnOnce() -> String) -> Result<f64, PacketError> {
    checked(
        f64::from(value),
        0.0..=1.0,
        "is not a confidence in 0..=1",
        name,
    )
}

fn height_mm(value: Option<f32>, name: impl FnOnce() -> String) -> Result<f64, PacketError> {
    let range = HEIGHT_RANGE_M.start() * 1e3..=HEIGHT_RANGE_M.end() * 1e3;
    value.map_or(Ok(0.0), |mm| {
        checked(f64::from(mm), range, "mm is not a plausible height", name).map(|mm| mm / 1e3)
    })
}

fn count(what: &'static str, count: usize, max: usize) -> Result<(), PacketError> {
    if count > max {
        return Err(PacketError::TooMany { what, count, max });
    }
    Ok(())
}

fn detections(
    frame: &SslDetectionFrame,
    receive_time_ns: u64,
    field: &Field,
    dropped: &mut Vec<PacketError>,
) -> Result<DetectionFrame, PacketError> {
    // Times are on the sender's clock (unix seconds for ssl-vision, simulated time from
    // -1 s for grSim): only their difference is used, so any finite time is one.
    let t_capture = finite_f64(frame.t_capture, || "detection.t_capture".to_owned())?;
    let t_sent = finite_f64(frame.t_sent, || "detection.t_sent".to_owned())?;
    let delay_s = checked(
        t_sent - t_capture,
        -MAX_SEND_BEFORE_CAPTURE_S..=MAX_VISION_DELAY_S,
        "s from capture to sending is not believable",
        || "detection.t_sent - detection.t_capture".to_owned(),
    )?
    .max(0.0);
    let delay_ns = (delay_s * 1e9).round() as u64;
    let capture_time_ns =
        receive_time_ns
            .checked_sub(delay_ns)
            .ok_or_else(|| PacketError::OutOfRange {
                field: "receive_time_ns".to_owned(),
                value: receive_time_ns as f64,
                expected: "is earlier than vision's processing delay",
            })?;
    if frame.camera_id as usize >= MAX_CAMERAS {
        return Err(PacketError::OutOfRange {
            field: "detection.camera_id".to_owned(),
            value: f64::from(frame.camera_id),
            expected: "is not a camera id (0..=7)",
        });
    }
    let mut out = DetectionFrame::zeroed();
    out.header = FrameHeader {
        camera_frame_id: u64::from(frame.frame_number),
        capture_time_ns,
        ..FrameHeader::default()
    };
    out.camera_id = frame.camera_id;
    let mut balls = Vec::with_capacity(frame.balls.len());
    for (i, ball) in frame.balls.iter().enumerate() {
        match self::ball(ball, field, &|| format!("detection.balls[{i}]")) {
            Ok(ball) => balls.push(ball),
            Err(error) => dropped.push(error),
        }
    }
    out.ball_count = most_confident(balls, &mut out.balls, "balls", dropped);
    let mut robots = |list: &[SslDetectionRobot], colour: &str, slots: &mut [DetectedRobot]| {
        let mut valid = Vec::with_capacity(list.len());
        for (i, robot) in list.iter().enumerate() {
            match self::robot(robot, field, &|| format!("detection.robots_{colour}[{i}]")) {
                Ok(Some(robot)) => valid.push(robot),
                Ok(None) => {}
                Err(error) => dropped.push(error),
            }
        }
        let what = match colour {
            "yellow" => "yellow robots",
            _ => "blue robots",
        };
        most_confident(valid, slots, what, dropped)
    };
    out.yellow_count = robots(&frame.robots_yellow, "yellow", &mut out.yellow);
    out.blue_count = robots(&frame.robots_blue, "blue", &mut out.blue);
    Ok(out)
}

/// Something a camera reported with a confidence.
trait Confident {
    fn confidence(&self) -> f32;
}

impl Confident for DetectedBall {
    fn confidence(&self) -> f32 {
        self.confidence
    }
}

impl Confident for DetectedRobot {
    fn confidence(&self) -> f32 {
        self.confidence
    }
}

/// Fills `slots` with the most confident of `entities` (in their order when they fit,
/// by confidence when they do not) and returns how many; the rest are dropped.
fn most_confident<T: Confident + Copy>(
    mut all: Vec<T>,
    slots: &mut [T],
    what: &'static str,
    dropped: &mut Vec<PacketError>,
) -> u32 {
    if all.len() > slots.len() {
        dropped.push(PacketError::TooMany {
            what,
            count: all.len(),
            max: slots.len(),
        });
        // Stable: equally confident ones keep their order.
        all.sort_by(|a, b| b.confidence().total_cmp(&a.confidence()));
        all.truncate(slots.len());
    }
    slots[..all.len()].copy_from_slice(&all);
    all.len() as u32
}

fn ball(
    ball: &SslDetectionBall,
    field: &Field,
    name: &dyn Fn() -> String,
) -> Result<DetectedBall, PacketError> {
    let confidence = confidence(ball.confidence, || format!("{}.confidence", name()))?;
    let position = position(ball.x, ball.y, field, name)?;
    let height = height_mm(ball.z, || format!("{}.z", name()))?;
    let pixel_x = finite(ball.pixel_x, || format!("{}.pixel_x", name()))?;
    let pixel_y = finite(ball.pixel_y, || format!("{}.pixel_y", name()))?;
    Ok(DetectedBall {
        position,
        height: height as f32,
        confidence: confidence as f32,
        pixel: [pixel_x as f32, pixel_y as f32],
        area_px: ball.area.unwrap_or(0),
        reserved: 0,
    })
}

/// A robot detection; `None` for one without an id (vision saw a robot but not its
/// pattern), which is legal but cannot be tracked.
fn robot(
    robot: &SslDetectionRobot,
    field: &Field,
    name: &dyn Fn() -> String,
) -> Result<Option<DetectedRobot>, PacketError> {
    let confidence = confidence(robot.confidence, || format!("{}.confidence", name()))?;
    let position = position(robot.x, robot.y, field, name)?;
    let heading = robot
        .orientation
        .map(|heading| finite(heading, || format!("{}.orientation", name())))
        .transpose()?;
    let height = height_mm(robot.height, || format!("{}.height", name()))?;
    let pixel_x = finite(robot.pixel_x, || format!("{}.pixel_x", name()))?;
    let pixel_y = finite(robot.pixel_y, || format!("{}.pixel_y", name()))?;
    let Some(id) = robot.robot_id else {
        return Ok(None);
    };
    if id as usize >= MAX_ROBOTS {
        return Err(PacketError::OutOfRange {
            field: format!("{}.robot_id", name()),
            value: f64::from(id),
            expected: "is not a robot id (0..=15)",
        });
    }
    Ok(Some(DetectedRobot {
        id,
        confidence: confidence as f32,
        position,
        heading: heading.map_or(0.0, field::wrap_angle) as f32,
        height: height as f32,
        pixel: [pixel_x as f32, pixel_y as f32],
        no_heading: flag(heading.is_none()),
    }))
}

/// Geometry in metres; dimensions the packet leaves out come from `fallback`.
fn geometry_frame(
    geometry: &SslGeometryData,
    fallback: &FieldSize,
) -> Result<GeometryFrame, PacketError> {
    let wire = &geometry.field;
    let length = |value: i32, name: &'static str, min_mm: f64| {
        checked(
            f64::from(value),
            min_mm..=MAX_LENGTH_M * 1e3,
            "mm is not a plausible field dimension",
            || format!("geometry.field.{name}"),
        )
        .map(|mm| (mm / 1e3) as f32)
    };
    let optional = |value: Option<i32>, name: &'static str, fallback: f32| {
        value.map_or(Ok(fallback), |value| length(value, name, 0.0))
    };
    let radius = |value: Option<f32>, name: &'static str, fallback: f32| {
        value.map_or(Ok(fallback), |mm| {
            checked(
                f64::from(mm),
                0.0..=1e3,
                "mm is not a plausible radius",
                || format!("geometry.field.{name}"),
            )
            .map(|mm| (mm / 1e3) as f32)
        })
    };
    // Older producers draw the penalty area in the field lines only.
    let (drawn_depth, drawn_width) = penalty_area_from_lines(wire).map_or(
        (fallback.defense_area_depth, fallback.defense_area_width),
        |(depth_mm, width_mm)| ((depth_mm / 1e3) as f32, (width_mm / 1e3) as f32),
    );
    let size = FieldSize {
        field_length: length(wire.field_length, "field_length", 1.0)?,
        field_width: length(wire.field_width, "field_width", 1.0)?,
        goal_width: length(wire.goal_width, "goal_width", 1.0)?,
        goal_depth: length(wire.goal_depth, "goal_depth", 0.0)?,
        goal_height: optional(wire.goal_height, "goal_height", fallback.goal_height)?,
        boundary_width: length(wire.boundary_width, "boundary_width", 0.0)?,
        defense_area_depth: optional(wire.penalty_area_depth, "penalty_area_depth", drawn_depth)?,
        defense_area_width: optional(wire.penalty_area_width, "penalty_area_width", drawn_width)?,
        center_circle_radius: optional(
            wire.center_circle_radius,
            "center_circle_radius",
            fallback.center_circle_radius,
        )?,
        line_thickness: optional(
            wire.line_thickness,
            "line_thickness",
            fallback.line_thickness,
        )?,
        goal_center_to_penalty_mark: optional(
            wire.goal_center_to_penalty_mark,
            "goal_center_to_penalty_mark",
            fallback.goal_center_to_penalty_mark,
        )?,
        ball_radius: radius(wire.ball_radius, "ball_radius", fallback.ball_radius)?,
        max_robot_radius: radius(
            wire.max_robot_radius,
            "max_robot_radius",
            fallback.max_robot_radius,
        )?,
        robots_per_team: fallback.robots_per_team,
    };
    count("camera calibrations", geometry.calib.len(), MAX_CAMERAS)?;
    let mut frame = GeometryFrame::zeroed();
    frame.field = size;
    if let Some(model) = ball_model(geometry)? {
        frame.set_ball_model(&model);
    }
    frame.camera_count = geometry.calib.len() as u32;
    for (i, (calibration, slot)) in geometry.calib.iter().zip(&mut frame.cameras).enumerate() {
        *slot = camera(calibration, i)?;
    }
    Ok(frame)
}

/// The penalty area's depth and width (mm) as the field lines draw it: a penalty
/// stretch (by type, or by ssl-vision's name where the type is absent) runs across the
/// field at the area's depth from its goal line, as long as the area is wide. `None`
/// without one, or for a drawing that makes no sense.
fn penalty_area_from_lines(wire: &SslGeometryFieldSize) -> Option<(f64, f64)> {
    use crate::vision::SslFieldShapeType as Shape;
    let stretch = wire.field_lines.iter().find(|line| {
        let shape = line.r#type.and_then(|t| Shape::try_from(t).ok());
        matches!(
            shape,
            Some(Shape::LeftPenaltyStretch | Shape::RightPenaltyStretch)
        ) || line.name == "LeftPenaltyStretch"
            || line.name == "RightPenaltyStretch"
    })?;
    let (p1, p2) = (&stretch.p1, &stretch.p2);
    let x_mm = (f64::from(p1.x).abs() + f64::from(p2.x).abs()) / 2.0;
    let depth_mm = f64::from(wire.field_length) / 2.0 - x_mm;
    let width_mm = (f64::from(p2.y) - f64::from(p1.y)).abs();
    let half_length = f64::from(wire.field_length) / 2.0;
    let sensible = |mm: f64, max: f64| mm.is_finite() && mm > 0.0 && mm < max;
    (sensible(depth_mm, half_length) && sensible(width_mm, f64::from(wire.field_width)))
        .then_some((depth_mm, width_mm))
}

/// The venue's ball model, where the packet carries one; parts it leaves out are the
/// league's typical ball's.
fn ball_model(geometry: &SslGeometryData) -> Result<Option<BallModel>, PacketError> {
    let mut model = BallModel::default();
    let Some(models) = &geometry.models else {
        return Ok(None);
    };
    let deceleration = |value: f64, name: &'static str| {
        checked(
            value,
            -100e3..=-1e-3,
            "mm/s² is not a deceleration (negative, at most 100 m/s²)",
            || format!("geometry.models.straight_two_phase.{name}"),
        )
        .map(|mm| mm / 1e3)
    };
    let fraction = |value: f64, name: &'static str| {
        checked(value, 0.0..=1.0, "is not a fraction in 0..=1", || {
            format!("geometry.models.{name}")
        })
    };
    if let Some(straight) = &models.straight_two_phase {
        model.acc_slide = deceleration(straight.acc_slide, "acc_slide")?;
        model.acc_roll = deceleration(straight.acc_roll, "acc_roll")?;
        model.k_switch = fraction(straight.k_switch, "straight_two_phase.k_switch")?;
    }
    if let Some(chip) = &models.chip_fixed_loss {
        model.chip_damping_xy_first_hop = fraction(
            chip.damping_xy_first_hop,
            "chip_fixed_loss.damping_xy_first_hop",
        )?;
        model.chip_damping_xy_other_hops = fraction(
            chip.damping_xy_other_hops,
            "chip_fixed_loss.damping_xy_other_hops",
        )?;
        model.chip_damping_z = fraction(chip.damping_z, "chip_fixed_loss.damping_z")?;
    }
    Ok(Some(model))
}

fn camera(
    calibration: &crate::vision::SslGeometryCameraCalibration,
    index: usize,
) -> Result<CameraCalibration, PacketError> {
    let name = |key: &str| format!("geometry.calib[{index}].{key}");
    if calibration.camera_id as usize >= MAX_CAMERAS {
        return Err(PacketError::OutOfRange {
            field: name("camera_id"),
            value: f64::from(calibration.camera_id),
            expected: "is not a camera id (0..=7)",
        });
    }
    let value = |value: f32, key: &str| finite(value, || name(key)).map(|v| v as f32);
    let metres = |mm: f32, key: &str| value(mm, key).map(|mm| mm / 1e3);
    let optional_metres = |mm: Option<f32>, key: &str| mm.map_or(Ok(0.0), |mm| metres(mm, key));
    Ok(CameraCalibration {
        camera_id: calibration.camera_id,
        focal_length_px: value(calibration.focal_length, "focal_length")?,
        principal_point_px: [
            value(calibration.principal_point_x, "principal_point_x")?,
            value(calibration.principal_point_y, "principal_point_y")?,
        ],
        distortion: value(calibration.distortion, "distortion")?,
        rotation: [
            value(calibration.q0, "q0")?,
            value(calibration.q1, "q1")?,
            value(calibration.q2, "q2")?,
            value(calibration.q3, "q3")?,
        ],
        translation: [
            metres(calibration.tx, "tx")?,
            metres(calibration.ty, "ty")?,
            metres(calibration.tz, "tz")?,
        ],
        position: [
            optional_metres(
                calibration.derived_camera_world_tx,
                "derived_camera_world_tx",
            )?,
            optional_metres(
                calibration.derived_camera_world_ty,
                "derived_camera_world_ty",
            )?,
            optional_metres(
                calibration.derived_camera_world_tz,
                "derived_camera_world_tz",
            )?,
        ],
        image_width: calibration.pixel_image_width.unwrap_or(0),
        image_height: calibration.pixel_image_height.unwrap_or(0),
    })
}

/// Speeds beyond this are absurd for a robot or a ball, m/s.
const MAX_SPEED_M_S: f64 = 50.0;

/// A tracker's frame (`TrackerWrapperPacket`, metres, field-fixed), checked: the world
/// as that source filtered it.
#[derive(Clone, Debug)]
pub struct TrackedWorld {
    /// The source's UUID.
    pub uuid: String,
    /// Its frame counter.
    pub frame_number: u32,
    /// Unix seconds of the data, on the source's clock.
    pub timestamp_s: f64,
    /// The primary ball (the first that makes sense), if the source tracks one.
    pub ball: Option<BallState>,
    /// Yellow robots by id; `valid` is set for those tracked.
    pub yellow: [RobotState; MAX_ROBOTS],
    /// Blue robots by id.
    pub blue: [RobotState; MAX_ROBOTS],
    /// Balls and robots left out, each with what was wrong.
    pub dropped: Vec<PacketError>,
}

/// A source that stayed silent this long gives way to another one, ns (a tracker
/// restarted under a new `uuid` is taken again).
pub const SOURCE_SILENCE_NS: u64 = 1_000_000_000;

/// Decodes one tracker's packets: the source named, or else the one heard first
/// (several trackers and autorefs may publish on the same group, told apart by
/// `uuid`) until it is silent for [`SOURCE_SILENCE_NS`]; packets of any other source
/// are rejected as foreign.
#[derive(Clone, Debug)]
pub struct TrackedDecoder {
    field: Field,
    /// The source configured, if one is.
    named: Option<String>,
    /// The source taken and when it was last heard.
    taken: Option<(String, u64)>,
    counts: PacketCounts,
}

impl TrackedDecoder {
    /// A decoder for `field` taking the source `uuid`, or the first one heard.
    pub fn new(field: &Field, uuid: Option<String>) -> Self {
        Self {
            field: field.clone(),
            named: uuid,
            taken: None,
            counts: PacketCounts::default(),
        }
    }

    /// One datagram, received at `receive_time_ns`.
    pub fn decode(
        &mut self,
        bytes: &[u8],
        receive_time_ns: u64,
    ) -> Result<TrackedWorld, PacketError> {
        let result = tracked_packet(bytes, &self.field).and_then(|world| {
            let foreign = |taken: &str| PacketError::ForeignSource {
                from: format!("tracker {:?}", world.uuid),
                taken: format!("tracker {taken:?}"),
            };
            if let Some(named) = &self.named {
                if *named != world.uuid {
                    return Err(foreign(named));
                }
            } else if let Some((taken, heard_ns)) = &self.taken
                && *taken != world.uuid
                && receive_time_ns.saturating_sub(*heard_ns) < SOURCE_SILENCE_NS
            {
                return Err(foreign(taken));
            }
            self.taken = Some((world.uuid.clone(), receive_time_ns));
            Ok(world)
        });
        self.counts.count(&result);
        if let Ok(world) = &result {
            self.counts.dropped += world.dropped.len() as u64;
        }
        result
    }

    /// Packets so far.
    pub fn counts(&self) -> PacketCounts {
        self.counts
    }

    /// Uses another field's limits from now on.
    pub fn set_field(&mut self, field: &Field) {
        self.field = field.clone();
    }
}

/// A `TrackerWrapperPacket`; positions must lie within [`COORDINATE_MARGIN_M`] of
/// `field`'s walls.
pub fn tracked_packet(bytes: &[u8], field: &Field) -> Result<TrackedWorld, PacketError> {
    use crate::tracked::{Team, TrackerWrapperPacket};
    check_size(bytes)?;
    let packet = TrackerWrapperPacket::decode(bytes).map_err(|source| PacketError::Malformed {
        message: "TrackerWrapperPacket",
        source,
    })?;
    let frame = packet.tracked_frame.as_ref().ok_or(PacketError::Missing {
        field: "TrackerWrapperPacket.tracked_frame",
    })?;
    let timestamp_s = finite_f64(frame.timestamp, || "tracked_frame.timestamp".to_owned())?;
    let mut world = TrackedWorld {
        uuid: packet.uuid.clone(),
        frame_number: frame.frame_number,
        timestamp_s,
        ball: None,
        yellow: [RobotState::default(); MAX_ROBOTS],
        blue: [RobotState::default(); MAX_ROBOTS],
        dropped: Vec::new(),
    };
    // Metres on this wire, where `position` takes millimetres.
    let metres =
        |x: f32, y: f32, name: &dyn Fn() -> String| position(x * 1e3, y * 1e3, field, name);
    let speed = |value: f32, name: &dyn Fn() -> String| {
        checked(
            f64::from(value),
            -MAX_SPEED_M_S..=MAX_SPEED_M_S,
            "m/s is not a plausible speed",
            name,
        )
    };
    for (i, ball) in frame.balls.iter().enumerate() {
        let name = || format!("tracked_frame.balls[{i}]");
        let checked_ball = (|| {
            let [x, y] = metres(ball.pos.x, ball.pos.y, &|| format!("{}.pos", name()))?;
            let z = height_mm(Some(ball.pos.z * 1e3), || format!("{}.pos.z", name()))?;
            let velocity = match &ball.vel {
                Some(v) => [
                    speed(v.x, &|| format!("{}.vel.x", name()))?,
                    speed(v.y, &|| format!("{}.vel.y", name()))?,
                    speed(v.z, &|| format!("{}.vel.z", name()))?,
                ],
                None => [0.0; 3],
            };
            Ok::<_, PacketError>(BallState {
                valid: 1,
                reserved: 0,
                position: [x, y, z as f32],
                velocity: velocity.map(|v| v as f32),
            })
        })();
        match checked_ball {
            Ok(ball) if world.ball.is_none() => world.ball = Some(ball),
            Ok(_) => {}
            Err(error) => world.dropped.push(error),
        }
    }
    for (i, robot) in frame.robots.iter().enumerate() {
        let name = || format!("tracked_frame.robots[{i}]");
        let checked_robot = (|| {
            let id = robot.robot_id.id.ok_or(PacketError::Missing {
                field: "tracked_frame.robots[].robot_id.id",
            })?;
            if id as usize >= MAX_ROBOTS {
                return Err(PacketError::OutOfRange {
                    field: format!("{}.robot_id.id", name()),
                    value: f64::from(id),
                    expected: "is not a robot id (0..=15)",
                });
            }
            let team = robot
                .robot_id
                .team
                .map_or(Team::Unknown, |_| robot.robot_id.team());
            let [x, y] = metres(robot.pos.x, robot.pos.y, &|| format!("{}.pos", name()))?;
            let heading = finite(robot.orientation, || format!("{}.orientation", name()))?;
            let velocity = match &robot.vel {
                Some(v) => [
                    speed(v.x, &|| format!("{}.vel.x", name()))?,
                    speed(v.y, &|| format!("{}.vel.y", name()))?,
                ],
                None => [0.0; 2],
            };
            let angular = robot.vel_angular.map_or(Ok(0.0), |w| {
                checked(
                    f64::from(w),
                    -100.0..=100.0,
                    "rad/s is not a plausible turn rate",
                    || format!("{}.vel_angular", name()),
                )
            })?;
            let state = RobotState {
                valid: 1,
                heading: field::wrap_angle(heading) as f32,
                position: [x, y],
                velocity: velocity.map(|v| v as f32),
                angular_velocity: angular as f32,
                reserved: 0,
            };
            Ok((team, id, state))
        })();
        match checked_robot {
            Ok((Team::Yellow, id, state)) => world.yellow[id as usize] = state,
            Ok((Team::Blue, id, state)) => world.blue[id as usize] = state,
            Ok((Team::Unknown, _, _)) => world.dropped.push(PacketError::Missing {
                field: "tracked_frame.robots[].robot_id.team",
            }),
            Err(error) => world.dropped.push(error),
        }
    }
    Ok(world)
}
