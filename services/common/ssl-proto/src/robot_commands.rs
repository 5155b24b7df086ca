//! Robot commands in the league's two simulator protocols, both ways: grSim's own
//! `grSim_Packet` (UDP 20011) and the simulation protocol's `RobotControl` (UDP 10301
//! blue, 10302 yellow). The radio encodes the pipeline's [`RobotCommand`]s with
//! [`grsim_packet`] and [`robot_control`]; the built-in simulator, listening as grSim
//! does, decodes them with [`grsim_commands`] and [`simulation_commands`].
//!
//! Conventions taken here, the same in both directions: wheel speeds are contact-point
//! speeds in m/s in the robot model's wheel order (front-left, back-left, back-right,
//! front-right; the simulation protocol's front_right/back_right/back_left/front_left are
//! reordered); a chip leaves at [`CHIP_ANGLE_DEG`] and a `RobotControl` kick with
//! `kick_angle` above zero is a chip; a dribbler at [`DRIBBLER_FULL_RPM`] or more runs at
//! full speed. grSim's command has no trigger mode (field numbers as grSim's own
//! `grSim_Commands.proto`): it kicks when the ball touches the kicker while a kick speed
//! is set, which the radio resends every frame, so a grSim kick is decoded as one that
//! fires at once and a stand-down is sent as no kick.

use ipc_types::{DriveMode, KickTrigger, MAX_ROBOTS, RobotCommand, TeamColor};
use prost::Message;
use robot_model::BodyVelocity;

use crate::grsim::{GrSimCommands, GrSimPacket, GrSimRobotCommand};
use crate::simulation::{
    CHIP_ANGLE_DEG, DRIBBLER_FULL_RPM, MoveLocalVelocity, MoveWheelVelocity,
    RobotCommand as SimRobotCommand, RobotControl, RobotMoveCommand,
    robot_move_command::Command as Move,
};

/// What a received command asks the robot's drive to do.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Drive {
    /// Body velocity in the robot's frame.
    Body(BodyVelocity),
    /// Wheel speeds at the contact point, m/s, the robot model's wheel order.
    Wheels([f64; 4]),
    /// Velocity in the field frame (x, y, angular).
    Global([f64; 3]),
}

/// One robot command received from the network.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NetworkCommand {
    /// The robot.
    pub id: u32,
    /// Its drive setpoint.
    pub drive: Drive,
    /// Flat kick speed, m/s (0 for none).
    pub flat_kick_speed: f64,
    /// Chip kick speed along its flight, m/s (0 for none).
    pub chip_kick_speed: f64,
    /// When the kick fires.
    pub kick_trigger: KickTrigger,
    /// Its dribbler, 0..=1 of full speed.
    pub dribbler: f64,
}

/// Why a datagram was not a command packet.
#[derive(Debug, thiserror::Error)]
pub enum CommandError {
    /// The bytes are not the message.
    #[error("malformed {message} packet: {source}")]
    Malformed {
        /// The message expected.
        message: &'static str,
        /// What prost said.
        source: prost::DecodeError,
    },
    /// A robot id beyond the 16 a team can have.
    #[error("robot id {0} is out of range (0..=15)")]
    RobotId(u32),
    /// A grSim packet without commands.
    #[error("grSim packet carries no commands")]
    NoCommands,
}

fn active(commands: &[RobotCommand]) -> impl Iterator<Item = (u32, &RobotCommand)> {
    commands
        .iter()
        .enumerate()
        .filter(|(_, c)| c.active != 0)
        .map(|(id, c)| (id as u32, c))
}

/// Whether `command` sets wheel speeds rather than a body velocity.
pub fn wheel_mode(command: &RobotCommand) -> bool {
    command.drive_mode == DriveMode::WheelSpeeds as u32
}

/// Kick speed along the ball's flight and whether it is a chip.
pub fn kick(command: &RobotCommand) -> (f32, bool) {
    if command.kick_trigger == KickTrigger::StandDown as u32 {
        (0.0, false)
    } else if command.chip_speed > 0.0 {
        (command.chip_speed, true)
    } else {
        (command.kick_speed, false)
    }
}

/// A `grSim_Packet` commanding `team`'s active robots, stamped `timestamp_s`. Wheels 1
/// to 4 are the robot model's wheel order, contact speeds in m/s.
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
            let wheels = wheel_mode(command).then_some(command.wheel_speeds);
            GrSimRobotCommand {
                id,
                kickspeedx: kick_x,
                kickspeedz: kick_z,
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

/// A `RobotControl` commanding the active robots of one team (the port says which).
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

fn check_id(id: u32) -> Result<u32, CommandError> {
    if (id as usize) < MAX_ROBOTS {
        Ok(id)
    } else {
        Err(CommandError::RobotId(id))
    }
}

/// The robot commands of one team from a `RobotControl` datagram.
pub fn simulation_commands(bytes: &[u8]) -> Result<Vec<NetworkCommand>, CommandError> {
    use crate::simulation::robot_move_command::Command;
    let control = RobotControl::decode(bytes).map_err(|source| CommandError::Malformed {
        message: "RobotControl",
        source,
    })?;
    control
        .robot_commands
        .iter()
        .map(|command| {
            let drive = match command
                .move_command
                .as_ref()
                .and_then(|m| m.command.as_ref())
            {
                Some(Command::WheelVelocity(w)) => Drive::Wheels(
                    [w.front_left, w.back_left, w.back_right, w.front_right].map(f64::from),
                ),
                Some(Command::LocalVelocity(v)) => Drive::Body(BodyVelocity {
                    forward: f64::from(v.forward),
                    left: f64::from(v.left),
                    angular: f64::from(v.angular),
                }),
                Some(Command::GlobalVelocity(v)) => {
                    Drive::Global([v.x, v.y, v.angular].map(f64::from))
                }
                None => Drive::Body(BodyVelocity::default()),
            };
            let speed = f64::from(command.kick_speed.unwrap_or(0.0));
            let chip = command.kick_angle() > 0.0;
            Ok(NetworkCommand {
                id: check_id(command.id)?,
                drive,
                flat_kick_speed: if chip { 0.0 } else { speed },
                chip_kick_speed: if chip { speed } else { 0.0 },
                kick_trigger: KickTrigger::OnBreakBeam,
                dribbler: f64::from(command.dribbler_speed.unwrap_or(0.0) / DRIBBLER_FULL_RPM)
                    .clamp(0.0, 1.0),
            })
        })
        .collect()
}

/// The team and its robot commands from a `grSim_Packet` datagram.
pub fn grsim_commands(bytes: &[u8]) -> Result<(TeamColor, Vec<NetworkCommand>), CommandError> {
    let packet = GrSimPacket::decode(bytes).map_err(|source| CommandError::Malformed {
        message: "grSim_Packet",
        source,
    })?;
    let commands = packet.commands.ok_or(CommandError::NoCommands)?;
    let team = if commands.isteamyellow {
        TeamColor::Yellow
    } else {
        TeamColor::Blue
    };
    let list = commands
        .robot_commands
        .iter()
        .map(|command| {
            let drive = if command.wheelsspeed {
                Drive::Wheels(
                    [
                        command.wheel1,
                        command.wheel2,
                        command.wheel3,
                        command.wheel4,
                    ]
                    .map(|w| f64::from(w.unwrap_or(0.0))),
                )
            } else {
                Drive::Body(BodyVelocity {
                    forward: f64::from(command.veltangent),
                    left: f64::from(command.velnormal),
                    angular: f64::from(command.velangular),
                })
            };
            let (x, z) = (f64::from(command.kickspeedx), f64::from(command.kickspeedz));
            Ok(NetworkCommand {
                id: check_id(command.id)?,
                drive,
                flat_kick_speed: if z > 0.0 { 0.0 } else { x },
                chip_kick_speed: if z > 0.0 { x.hypot(z) } else { 0.0 },
                kick_trigger: KickTrigger::Immediate,
                dribbler: if command.spinner { 1.0 } else { 0.0 },
            })
        })
        .collect::<Result<_, _>>()?;
    Ok((team, list))
}
