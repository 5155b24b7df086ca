//! The base station packet: one per frame, to a serial port or a UDP base station.
//!
//! Little-endian throughout:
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

use ipc_types::RobotCommand;
use ssl_proto::robot_commands::{kick, wheel_mode};

/// The two bytes every packet starts with.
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
