//! The base station's two packets: commands out, one per frame, to a serial port or a
//! UDP base station; and its reply, one per frame it relayed, saying what each robot
//! answered. Both little-endian, both ending in a CRC-32, so a serial byte stream can
//! be cut into packets again and a damaged one is noticed.
//!
//! # The command packet
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 2 | sync bytes `0xA5 0x5A` |
//! | 2 | 1 | version, 1 |
//! | 3 | 1 | robot count n, 0..=16 |
//! | 4 | 4 | sequence number, u32, wraps |
//! | 8 | 12 n | robot records |
//! | 8 + 12 n | 4 | CRC-32 (IEEE 802.3, as zlib) of bytes 0 .. 8 + 12 n |
//!
//! A robot record:
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 1 | robot id, 0..=15 |
//! | 1 | 1 | flags: bit 0 wheel speeds (else body velocity), bit 1 flat kick, bit 2 chip kick, bit 3 kick on break beam (else at once) |
//! | 2 | 8 | four i16: wheel speeds in mm/s in the robot model's wheel order; or forward mm/s, left mm/s, angular mrad/s (counter-clockwise), 0 |
//! | 10 | 1 | kick speed, 0.1 m/s units (flat ≤ 65) |
//! | 11 | 1 | dribbler, 0..=255 of full speed |
//!
//! A packet for six robots is 84 bytes; sixteen robots take 204 bytes, so a serial link
//! needs at least 230 400 baud to keep up with 60 frames a second.
//!
//! Commands arrive here already clamped ([`crate::safety`]); only active robots are
//! sent. (grSim's and the simulation protocol's packets are the league's:
//! `ssl_proto::robot_commands`.)
//!
//! # The reply packet
//!
//! The base station sends one after relaying each command packet (over UDP to the
//! command packet's sender; on the serial port's other direction), naming each robot
//! it relayed to:
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 2 | sync bytes `0x5A 0xA5` (the command's, swapped: a reply is never taken for a command) |
//! | 2 | 1 | version, 1 |
//! | 3 | 1 | robot count n, 0..=16 |
//! | 4 | 4 | sequence number of the command packet it answers, u32 |
//! | 8 | 4 n | robot records |
//! | 8 + 4 n | 4 | CRC-32 (as the command packet's) of bytes 0 .. 8 + 4 n |
//!
//! A robot record:
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 1 | robot id, 0..=15, each at most once a packet |
//! | 1 | 1 | flags: bit 0 answered (the robot's own reply reached the base station; without it the rest of the record says nothing), bit 1 ball contact (the break beam is interrupted), bit 2 kicker charged; bits 3..=7 zero |
//! | 2 | 1 | battery, 0..=255 of full charge |
//! | 3 | 1 | error bits: bit 0 a wheel motor fault, bit 1 a kicker fault, bit 2 battery low (as `ipc_types::feedback_errors`); bits 3..=7 zero |
//!
//! Six robots take 36 bytes, sixteen 76. [`decode_reply`] checks every field and names
//! what was wrong; [`ReplyStream`] finds the packets in a serial byte stream.

use ipc_types::RobotCommand;
use ssl_proto::robot_commands::{kick, wheel_mode};

/// The two bytes every command packet starts with.
pub const SYNC: [u8; 2] = [0xA5, 0x5A];
/// The layout's version.
pub const VERSION: u8 = 1;
/// Bytes before the first robot record.
pub const HEADER_LEN: usize = 8;
/// Bytes of one robot record.
pub const RECORD_LEN: usize = 12;
/// Bytes of the trailing checksum.
pub const CHECKSUM_LEN: usize = 4;

/// Flag: the record carries wheel speeds.
pub const FLAG_WHEELS: u8 = 1 << 0;
/// Flag: flat kick.
pub const FLAG_KICK: u8 = 1 << 1;
/// Flag: chip kick.
pub const FLAG_CHIP: u8 = 1 << 2;
/// Flag: kick when the break beam sees the ball.
pub const FLAG_ON_BREAK_BEAM: u8 = 1 << 3;

fn milli(value: f32) -> [u8; 2] {
    // `as` saturates: the radio's limits keep real values far inside i16.
    ((value * 1000.0).round() as i16).to_le_bytes()
}

/// Writes the packet for `commands` (indexed by robot id; inactive ones are left
/// out) into `out`, replacing what it held.
pub fn encode(sequence: u32, commands: &[RobotCommand], out: &mut Vec<u8>) {
    out.clear();
    out.extend_from_slice(&SYNC);
    out.push(VERSION);
    out.push(0);
    out.extend_from_slice(&sequence.to_le_bytes());
    let mut count = 0u8;
    for (id, command) in commands.iter().enumerate().filter(|(_, c)| c.active != 0) {
        count += 1;
        let (speed, chip) = kick(command);
        let mut flags = 0;
        if wheel_mode(command) {
            flags |= FLAG_WHEELS;
        }
        if speed > 0.0 {
            flags |= if chip { FLAG_CHIP } else { FLAG_KICK };
            if command.kick_trigger == ipc_types::KickTrigger::OnBreakBeam as u32 {
                flags |= FLAG_ON_BREAK_BEAM;
            }
        }
        out.push(id as u8);
        out.push(flags);
        let drive = if wheel_mode(command) {
            command.wheel_speeds
        } else {
            [
                command.velocity[0],
                command.velocity[1],
                command.angular_velocity,
                0.0,
            ]
        };
        for value in drive {
            out.extend_from_slice(&milli(value));
        }
        out.push((speed * 10.0).round().clamp(0.0, 255.0) as u8);
        out.push((command.dribbler * 255.0).round().clamp(0.0, 255.0) as u8);
    }
    out[3] = count;
    let checksum = crc32fast::hash(out);
    out.extend_from_slice(&checksum.to_le_bytes());
}

/// The two bytes every reply packet starts with.
pub const REPLY_SYNC: [u8; 2] = [0x5A, 0xA5];
/// Bytes of one robot record of a reply.
pub const REPLY_RECORD_LEN: usize = 4;
/// The most robots a packet names.
pub const MAX_RECORDS: usize = ipc_types::MAX_ROBOTS;
/// The longest reply: sixteen robots.
pub const MAX_REPLY_LEN: usize = HEADER_LEN + MAX_RECORDS * REPLY_RECORD_LEN + CHECKSUM_LEN;

/// Reply flag: the robot answered.
pub const REPLY_ANSWERED: u8 = 1 << 0;
/// Reply flag: the ball interrupts the break beam.
pub const REPLY_BALL_CONTACT: u8 = 1 << 1;
/// Reply flag: the kicker is charged.
pub const REPLY_KICKER_CHARGED: u8 = 1 << 2;
const REPLY_FLAGS: u8 = REPLY_ANSWERED | REPLY_BALL_CONTACT | REPLY_KICKER_CHARGED;
/// Error bits a reply may carry: those of `ipc_types::feedback_errors`.
const REPLY_ERRORS: u8 = (ipc_types::feedback_errors::MOTOR
    | ipc_types::feedback_errors::KICKER
    | ipc_types::feedback_errors::BATTERY_LOW) as u8;

/// What the base station says of one robot.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RobotReply {
    /// The robot, 0..=15.
    pub id: u8,
    /// Its own reply reached the base station; the other fields mean nothing without.
    pub answered: bool,
    /// The ball interrupts its break beam.
    pub ball_contact: bool,
    /// Its kicker is charged.
    pub kicker_charged: bool,
    /// Battery charge, 0..=255 of full.
    pub battery: u8,
    /// Bits of `ipc_types::feedback_errors`.
    pub errors: u8,
}

/// One reply packet.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Reply {
    /// The sequence number of the command packet it answers.
    pub sequence: u32,
    /// The robots it names, in its order.
    pub robots: Vec<RobotReply>,
}

/// Why bytes are not a reply packet; names what was wrong and where.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ReplyError {
    /// Shorter than a reply's header and checksum.
    #[error("reply of {bytes} bytes is shorter than the {min} of a reply naming no robot")]
    TooShort {
        /// Its length.
        bytes: usize,
        /// The shortest reply.
        min: usize,
    },
    /// Not the reply's sync bytes.
    #[error("reply starts with {found:02X?}, not the sync bytes {REPLY_SYNC:02X?}")]
    Sync {
        /// The first two bytes.
        found: [u8; 2],
    },
    /// A layout version this radio does not know.
    #[error("reply version {0} at byte 2 is not {VERSION}, the one this radio reads")]
    Version(u8),
    /// More robots than a team has.
    #[error("reply robot count {0} at byte 3 is more than the {MAX_RECORDS} a team has")]
    Count(u8),
    /// The length does not match the robot count.
    #[error("reply of {bytes} bytes for {count} robots should be {expected} bytes")]
    Length {
        /// Its length.
        bytes: usize,
        /// The robot count it announces.
        count: u8,
        /// The length that count takes.
        expected: usize,
    },
    /// The checksum does not match the bytes.
    #[error("reply checksum {found:#010x} is not {computed:#010x}, the CRC-32 of its bytes")]
    Checksum {
        /// The checksum in the packet.
        found: u32,
        /// The checksum of its bytes.
        computed: u32,
    },
    /// A robot id beyond the team's.
    #[error("reply record {record} names robot id {id}, out of range (0..=15)")]
    RobotId {
        /// The record's index.
        record: usize,
        /// The id.
        id: u8,
    },
    /// A robot named twice.
    #[error("reply record {record} names robot {id} a second time")]
    Duplicate {
        /// The record's index.
        record: usize,
        /// The id.
        id: u8,
    },
    /// Flag or error bits that mean nothing in this version.
    #[error("reply record {record} (robot {id}) sets reserved {field} bits {bits:#04x}")]
    Reserved {
        /// The record's index.
        record: usize,
        /// The robot.
        id: u8,
        /// `flags` or `errors`.
        field: &'static str,
        /// The reserved bits set.
        bits: u8,
    },
}

/// Writes the reply packet answering command packet `sequence` for `robots` into
/// `out`, replacing what it held (what a base station sends; tests and tools use it).
/// At most [`MAX_RECORDS`] robots are written.
pub fn encode_reply(sequence: u32, robots: &[RobotReply], out: &mut Vec<u8>) {
    let robots = &robots[..robots.len().min(MAX_RECORDS)];
    out.clear();
    out.extend_from_slice(&REPLY_SYNC);
    out.push(VERSION);
    out.push(robots.len() as u8);
    out.extend_from_slice(&sequence.to_le_bytes());
    for robot in robots {
        let mut flags = 0;
        for (set, bit) in [
            (robot.answered, REPLY_ANSWERED),
            (robot.ball_contact, REPLY_BALL_CONTACT),
            (robot.kicker_charged, REPLY_KICKER_CHARGED),
        ] {
            if set {
                flags |= bit;
            }
        }
        out.extend_from_slice(&[robot.id, flags, robot.battery, robot.errors]);
    }
    let checksum = crc32fast::hash(out);
    out.extend_from_slice(&checksum.to_le_bytes());
}

/// Bytes of a reply naming `count` robots.
fn reply_len(count: u8) -> usize {
    HEADER_LEN + usize::from(count) * REPLY_RECORD_LEN + CHECKSUM_LEN
}

/// Reads the header of a reply: its robot count, once sync, version and count are
/// right.
fn reply_header(bytes: &[u8]) -> Result<u8, ReplyError> {
    let min = reply_len(0);
    if bytes.len() < 4 {
        return Err(ReplyError::TooShort {
            bytes: bytes.len(),
            min,
        });
    }
    if bytes[..2] != REPLY_SYNC {
        return Err(ReplyError::Sync {
            found: [bytes[0], bytes[1]],
        });
    }
    if bytes[2] != VERSION {
        return Err(ReplyError::Version(bytes[2]));
    }
    let count = bytes[3];
    if usize::from(count) > MAX_RECORDS {
        return Err(ReplyError::Count(count));
    }
    Ok(count)
}

/// The reply packet `bytes` holds exactly, every field checked.
pub fn decode_reply(bytes: &[u8]) -> Result<Reply, ReplyError> {
    let count = reply_header(bytes)?;
    let expected = reply_len(count);
    if bytes.len() < reply_len(0) {
        return Err(ReplyError::TooShort {
            bytes: bytes.len(),
            min: reply_len(0),
        });
    }
    if bytes.len() != expected {
        return Err(ReplyError::Length {
            bytes: bytes.len(),
            count,
            expected,
        });
    }
    let (body, checksum) = bytes.split_at(expected - CHECKSUM_LEN);
    let found = u32::from_le_bytes([checksum[0], checksum[1], checksum[2], checksum[3]]);
    let computed = crc32fast::hash(body);
    if found != computed {
        return Err(ReplyError::Checksum { found, computed });
    }
    let sequence = u32::from_le_bytes([body[4], body[5], body[6], body[7]]);
    let mut seen = 0u32;
    let robots = body[HEADER_LEN..]
        .chunks_exact(REPLY_RECORD_LEN)
        .enumerate()
        .map(|(record, r)| {
            let (id, flags, battery, errors) = (r[0], r[1], r[2], r[3]);
            if usize::from(id) >= MAX_RECORDS {
                return Err(ReplyError::RobotId { record, id });
            }
            if seen & 1 << id != 0 {
                return Err(ReplyError::Duplicate { record, id });
            }
            seen |= 1 << id;
            for (field, value, known) in [
                ("flags", flags, REPLY_FLAGS),
                ("errors", errors, REPLY_ERRORS),
            ] {
                if value & !known != 0 {
                    return Err(ReplyError::Reserved {
                        record,
                        id,
                        field,
                        bits: value & !known,
                    });
                }
            }
            Ok(RobotReply {
                id,
                answered: flags & REPLY_ANSWERED != 0,
                ball_contact: flags & REPLY_BALL_CONTACT != 0,
                kicker_charged: flags & REPLY_KICKER_CHARGED != 0,
                battery,
                errors,
            })
        })
        .collect::<Result<_, _>>()?;
    Ok(Reply { sequence, robots })
}

/// Cuts a serial byte stream into reply packets: bytes go in as they arrive, packets
/// and errors come out. Bytes before a sync pair are skipped (counted as an error
/// once per run of them); a packet that fails its checks is reported and the search
/// resumes one byte after its sync, so one damaged byte costs at most that packet.
#[derive(Clone, Debug, Default)]
pub struct ReplyStream {
    buffer: Vec<u8>,
}

/// Why bytes of a serial stream were dropped.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum StreamError {
    /// Bytes that are no packet's start.
    #[error("{0} bytes between replies skipped: no sync bytes {REPLY_SYNC:02X?}")]
    Skipped(usize),
    /// A packet that failed its checks.
    #[error(transparent)]
    Reply(#[from] ReplyError),
}

impl ReplyStream {
    /// Takes bytes as they arrived.
    pub fn push(&mut self, bytes: &[u8]) {
        self.buffer.extend_from_slice(bytes);
    }

    /// The next packet (or error) in the bytes so far; `None` once it needs more.
    pub fn next_reply(&mut self) -> Option<Result<Reply, StreamError>> {
        let start = self
            .buffer
            .windows(2)
            .position(|pair| pair == REPLY_SYNC)
            .unwrap_or(self.buffer.len().saturating_sub(1));
        if start > 0 {
            self.buffer.drain(..start);
            return Some(Err(StreamError::Skipped(start)));
        }
        let count = match reply_header(&self.buffer) {
            Ok(count) => count,
            Err(ReplyError::TooShort { .. }) => return None,
            Err(error) => {
                self.buffer.drain(..1);
                return Some(Err(error.into()));
            }
        };
        let len = reply_len(count);
        if self.buffer.len() < len {
            return None;
        }
        let result = decode_reply(&self.buffer[..len]);
        let used = if result.is_ok() { len } else { 1 };
        self.buffer.drain(..used);
        Some(result.map_err(StreamError::from))
    }
}
