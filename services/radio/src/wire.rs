//! The bytes each output puts on the wire for one frame of commands: grSim's
//! `grSim_Packet`, the league's simulation protocol `RobotControl`, and the base
//! station packet this stack defines for real robots.
//!
//! Commands arrive here already clamped ([`crate::safety`]); only active robots are
//! sent. Chip kicks leave at 45° in the built-in simulator, so the network outputs
//! describe them that way too.

use ipc_types::{DriveMode, KickTrigger, RobotCommand, TeamColor};
use ssl_proto::Message;
use ssl_proto::grsim::{GrSimCommands, GrSimPacket, GrSimRobotCommand, TriggerMode};
use ssl_proto::simulation::{
    CHIP_ANGLE_DEG, DRIBBLER_FULL_RPM, MoveLocalVelocity, MoveWheelVelocity,
    RobotCommand as SimRobotCommand, RobotControl, RobotMoveCommand,
    robot_move_command::Command as Move,
};

fn active(commands: &[RobotCommand]) -> impl Iterator<Item = (u32, &RobotCommand)> {
    commands
        .iter()
        .enumerate()
        .filter(|(_, c)| c.active != 0)
        .map(|(id, c)| (id as u32, c))
}

fn wheel_mode(command: &RobotCommand) -> bool {
    command.drive_mode == DriveMode::WheelSpeeds as u32
}

/// Kick speed along the ball's flight and whether it is a chip.
fn kick(command: &RobotCommand) -> (f32, bool) {
    if command.kick_trigger == KickTrigger::StandDown as u32 {
        (0.0, false)
    } else if command.chip_speed > 0.0 {
        (command.chip_speed, true)
    } else {
        (command.kick_speed, false)
    }
}

/// A `grSim_Packet` (UDP port 20011) commanding `team`'s active robots, stamped
/// `timestamp_s`. Wheels 1 to 4 are the robot model's wheel order.
pub fn grsim_packet(team: TeamColor, commands: &[RobotCommand], timestamp_s: f64) -> Vec<u8> {
    let robot_commands = active(commands)
        .map(|(id, command)| {
            let (speed, chip) = kick(command);
            let (kick_x, kick_z) = if chip {
                let angle = CHIP_ANGLE_DEG.to_radians();
                (speed * angle.cos(), speed * angle.sin())
            } else {
                (speed, 0.0)
            };
            let trigger = match KickTrigger::from_repr(command.kick_trigger) {
                Some(KickTrigger::Immediate) => TriggerMode::Immediate,
                Some(KickTrigger::OnBreakBeam) => TriggerMode::OnBreakBeam,
                _ => TriggerMode::StandDown,
            };
            let wheels = wheel_mode(command).then_some(command.wheel_speeds);
            GrSimRobotCommand {
                id,
                kickspeedx: kick_x,
                kickspeedz: kick_z,
                triggermode: Some(trigger as i32),
                veltangent: command.velocity[0],
                velnormal: command.velocity[1],
                velangular: command.angular_velocity,
                spinner: command.dribbler > 0.0,
                wheelsspeed: wheels.is_some(),
                wheel1: wheels.map(|w| w[0]),
                wheel2: wheels.map(|w| w[1]),
                wheel3: wheels.map(|w| w[2]),
                wheel4: wheels.map(|w| w[3]),
            }
        })
        .collect();
    GrSimPacket {
        commands: Some(GrSimCommands {
            timestamp: timestamp_s,
            isteamyellow: team == TeamColor::Yellow,
            robot_commands,
        }),
        replacement: None,
    }
    .encode_to_vec()
}

/// A `RobotControl` of the league's simulation protocol (UDP 10301 blue, 10302
/// yellow). Our wheel order is front-left, back-left, back-right, front-right.
pub fn robot_control(commands: &[RobotCommand]) -> Vec<u8> {
    let robot_commands = active(commands)
        .map(|(id, command)| {
            let movement = if wheel_mode(command) {
                let [front_left, back_left, back_right, front_right] = command.wheel_speeds;
                Move::WheelVelocity(MoveWheelVelocity {
                    front_right,
                    back_right,
                    back_left,
                    front_left,
                })
            } else {
                Move::LocalVelocity(MoveLocalVelocity {
                    forward: command.velocity[0],
                    left: command.velocity[1],
                    angular: command.angular_velocity,
                })
            };
            let (speed, chip) = kick(command);
            SimRobotCommand {
                id,
                move_command: Some(RobotMoveCommand {
                    command: Some(movement),
                }),
                kick_speed: Some(speed),
                kick_angle: Some(if chip { CHIP_ANGLE_DEG } else { 0.0 }),
                dribbler_speed: Some(command.dribbler * DRIBBLER_FULL_RPM),
            }
        })
        .collect();
    RobotControl { robot_commands }.encode_to_vec()
}

/// The base station packet: one per frame, to a serial port or a UDP base station.
///
/// Little-endian throughout:
///
/// | offset | size | field |
/// |---|---|---|
/// | 0 | 2 | sync bytes `0xA5 0x5A` |
/// | 2 | 1 | version, 1 |
/// | 3 | 1 | robot count n, 0..=16 |
/// | 4 | 4 | sequence number, u32, wraps |
/// | 8 | 12 n | robot records |
/// | 8 + 12 n | 4 | CRC-32 (IEEE 802.3, as zlib) of bytes 0 .. 8 + 12 n |
///
/// A robot record:
///
/// | offset | size | field |
/// |---|---|---|
/// | 0 | 1 | robot id, 0..=15 |
/// | 1 | 1 | flags: bit 0 wheel speeds (else body velocity), bit 1 flat kick, bit 2 chip kick, bit 3 kick on break beam (else at once) |
/// | 2 | 8 | four i16: wheel speeds in mm/s in the robot model's wheel order; or forward mm/s, left mm/s, angular mrad/s (counter-clockwise), 0 |
/// | 10 | 1 | kick speed, 0.1 m/s units (flat ≤ 65) |
/// | 11 | 1 | dribbler, 0..=255 of full speed |
///
/// A packet for six robots is 84 bytes; sixteen robots take 204 bytes, so a serial link
/// needs at least 230 400 baud to keep up with 60 frames a second.
pub mod base_station {
    use super::{RobotCommand, kick, wheel_mode};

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
        for (id, command) in super::active(commands) {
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
}
