//! The simulator in the league's protocols, as grSim speaks them: detections and
//! geometry made from the truth (with noise) as `SSL_WrapperPacket`s, and robot
//! commands taken from `RobotControl` (the SSL simulation protocol) and `grSim_Packet`
//! datagrams. This module only encodes and decodes; the stage owns the sockets.
//!
//! Conventions taken here: wheel speeds are contact-point speeds in m/s in our wheel
//! order (front-left, back-left, back-right, front-right; the simulation protocol's
//! front_right/back_right/back_left/front_left are reordered); a simulation-protocol
//! kick with `kick_angle` above zero is a chip (this simulator chips at 45°); a dribbler
//! at 1000 rpm or more runs at full speed; a grSim kick without a trigger mode fires at
//! once, as grSim does.

use std::net::Ipv4Addr;

use field::camera::CameraModel;
use ipc_types::{KickTrigger, TeamColor};
use nalgebra::Point3;
use rand::{Rng, RngExt};
use robot_model::BodyVelocity;
use serde::{Deserialize, Serialize};
use ssl_proto::Message;
use ssl_proto::vision::{SslDetectionBall, SslDetectionFrame, SslDetectionRobot, SslWrapperPacket};

use crate::physics::Kick;
use crate::simulation::Simulation;

/// Where the league-protocol mode sends and listens (the `[sim.league]` section).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LeagueConfig {
    /// Whether the simulator speaks the league's protocols at all.
    pub enabled: bool,
    /// The local interface to send and listen on; 127.0.0.1 keeps it on this machine.
    pub interface: Ipv4Addr,
    /// Multicast group of the vision packets.
    pub vision_group: Ipv4Addr,
    /// Port of the vision packets (simulators use 10020; ssl-vision 10006).
    pub vision_port: u16,
    /// Multicast group of the referee packets.
    pub referee_group: Ipv4Addr,
    /// Port of the referee packets (the game controller's 10003).
    pub referee_port: u16,
    /// Port for grSim packets.
    pub grsim_port: u16,
    /// Port for the simulation protocol's blue robot commands.
    pub blue_port: u16,
    /// Port for the simulation protocol's yellow robot commands.
    pub yellow_port: u16,
    /// Standard deviation of the detections' positions, m.
    pub position_noise_m: f64,
    /// Geometry is sent with every this many detection packets.
    pub geometry_every: u32,
}

impl Default for LeagueConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            interface: Ipv4Addr::LOCALHOST,
            vision_group: Ipv4Addr::new(224, 5, 23, 2),
            vision_port: 10020,
            referee_group: Ipv4Addr::new(224, 5, 23, 1),
            referee_port: 10003,
            grsim_port: 20011,
            blue_port: 10301,
            yellow_port: 10302,
            position_noise_m: 0.002,
            geometry_every: 60,
        }
    }
}

/// What a command asks the robot's drive to do.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Drive {
    /// Body velocity in the robot's frame.
    Body(BodyVelocity),
    /// Wheel speeds, our wheel order.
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
    /// Its kick request.
    pub kick: Kick,
    /// Its dribbler, 0..=1.
    pub dribbler: f64,
}

/// Why a datagram was not a command packet.
#[derive(Debug, thiserror::Error)]
pub enum LeagueError {
    /// The bytes are not the message.
    #[error("malformed {message} packet: {source}")]
    Malformed {
        /// The message expected.
        message: &'static str,
        /// What prost said.
        source: ssl_proto::DecodeError,
    },
    /// A robot id beyond the 16 a team can have.
    #[error("robot id {0} is out of range (0..=15)")]
    RobotId(u32),
    /// A grSim packet without commands.
    #[error("grSim packet carries no commands")]
    NoCommands,
}

fn check_id(id: u32) -> Result<u32, LeagueError> {
    if (id as usize) < ipc_types::MAX_ROBOTS {
        Ok(id)
    } else {
        Err(LeagueError::RobotId(id))
    }
}

/// Robot commands of one team from a `RobotControl` datagram.
pub fn simulation_commands(bytes: &[u8]) -> Result<Vec<NetworkCommand>, LeagueError> {
    use ssl_proto::simulation::{RobotControl, robot_move_command::Command};
    let control = RobotControl::decode(bytes).map_err(|source| LeagueError::Malformed {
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
                kick: Kick {
                    flat_speed: if chip { 0.0 } else { speed },
                    chip_speed: if chip { speed } else { 0.0 },
                    trigger: KickTrigger::OnBreakBeam,
                },
                dribbler: (f64::from(
                    command.dribbler_speed.unwrap_or(0.0)
                        / ssl_proto::simulation::DRIBBLER_FULL_RPM,
                ))
                .clamp(0.0, 1.0),
            })
        })
        .collect()
}

/// The team and its robot commands from a `grSim_Packet` datagram.
pub fn grsim_commands(bytes: &[u8]) -> Result<(TeamColor, Vec<NetworkCommand>), LeagueError> {
    use ssl_proto::grsim::{GrSimPacket, TriggerMode};
    let packet = GrSimPacket::decode(bytes).map_err(|source| LeagueError::Malformed {
        message: "grSim_Packet",
        source,
    })?;
    let commands = packet.commands.ok_or(LeagueError::NoCommands)?;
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
            let trigger = match command.triggermode.map(|_| command.triggermode()) {
                None | Some(TriggerMode::Immediate) => KickTrigger::Immediate,
                Some(TriggerMode::OnBreakBeam) => KickTrigger::OnBreakBeam,
                Some(TriggerMode::StandDown) => KickTrigger::StandDown,
            };
            Ok(NetworkCommand {
                id: check_id(command.id)?,
                drive,
                kick: Kick {
                    flat_speed: if z > 0.0 { 0.0 } else { x },
                    chip_speed: if z > 0.0 { x.hypot(z) } else { 0.0 },
                    trigger,
                },
                dribbler: if command.spinner { 1.0 } else { 0.0 },
            })
        })
        .collect::<Result<_, _>>()?;
    Ok((team, list))
}

/// Metres to the wire's millimetres.
fn mm(metres: f64) -> f32 {
    (metres * 1000.0) as f32
}

/// What `camera` sees of the world now, as ssl-vision would report it: positions in
/// mm with noise of `noise_m`; `t_capture` and `t_sent` in unix seconds.
pub fn detection_packet(
    simulation: &Simulation,
    camera: &CameraModel,
    frame_number: u32,
    (t_capture, t_sent): (f64, f64),
    noise_m: f64,
    rng: &mut impl Rng,
) -> SslWrapperPacket {
    let mut noise =
        || noise_m * (0..4).map(|_| rng.random::<f64>() - 0.5).sum::<f64>() * 3f64.sqrt();
    let physics = simulation.physics();
    let in_view = |pixel: nalgebra::Point2<f64>| {
        (0.0..f64::from(camera.width)).contains(&pixel.x)
            && (0.0..f64::from(camera.height)).contains(&pixel.y)
    };
    let height = simulation.setup().robot.height;
    let mut frame = SslDetectionFrame {
        frame_number,
        t_capture,
        t_sent,
        camera_id: camera.camera_id,
        ..SslDetectionFrame::default()
    };
    let ball = physics.ball.position;
    if let Some(pixel) = camera.project(ball).filter(|p| in_view(*p)) {
        let radius = f64::from(simulation.setup().field.size.ball_radius);
        frame.balls.push(SslDetectionBall {
            confidence: 1.0,
            area: None,
            x: mm(ball.x + noise()),
            y: mm(ball.y + noise()),
            z: Some(mm((ball.z - radius).max(0.0))),
            pixel_x: pixel.x as f32,
            pixel_y: pixel.y as f32,
        });
    }
    for robot in &physics.robots {
        let top = Point3::new(robot.position.x, robot.position.y, height);
        let Some(pixel) = camera.project(top).filter(|p| in_view(*p)) else {
            continue;
        };
        let seen = SslDetectionRobot {
            confidence: 1.0,
            robot_id: Some(robot.id),
            x: mm(robot.position.x + noise()),
            y: mm(robot.position.y + noise()),
            orientation: Some(robot.heading as f32),
            pixel_x: pixel.x as f32,
            pixel_y: pixel.y as f32,
            height: Some(mm(height)),
        };
        match robot.team {
            TeamColor::Yellow => frame.robots_yellow.push(seen),
            TeamColor::Blue => frame.robots_blue.push(seen),
        }
    }
    SslWrapperPacket {
        detection: Some(frame),
        geometry: None,
    }
}

/// The field, cameras and ball model as ssl-vision's geometry packet (millimetres).
pub fn geometry_packet(simulation: &Simulation, cameras: &[CameraModel]) -> SslWrapperPacket {
    let mut geometry: ipc_types::GeometryFrame = bytemuck::Zeroable::zeroed();
    simulation.write_geometry(&mut geometry, cameras);
    SslWrapperPacket {
        detection: None,
        geometry: Some(ssl_proto::frames::geometry_data(&geometry)),
    }
}

/// Encodes a packet for the wire.
pub fn encode(packet: &SslWrapperPacket) -> Vec<u8> {
    packet.encode_to_vec()
}

/// The built-in referee's state as the game controller's `Referee` message.
pub fn referee_packet(frame: &ipc_types::RefereeFrame) -> ssl_proto::referee::Referee {
    ssl_proto::referee::Referee {
        source_identifier: Some("ssl-stack simulator".to_owned()),
        ..ssl_proto::frames::referee_message(frame)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Setup, SimConfig};
    use field::FieldConfig;
    use rand::SeedableRng;
    use robot_model::RobotModel;
    use ssl_proto::grsim::{GrSimCommands, GrSimPacket, GrSimRobotCommand};
    use ssl_proto::simulation::{
        MoveLocalVelocity, MoveWheelVelocity, RobotCommand, RobotControl, RobotMoveCommand,
        robot_move_command::Command,
    };

    fn simulation() -> Simulation {
        Simulation::new(
            Setup {
                field: FieldConfig::default().field(),
                robot: RobotModel::default(),
                our_color: TeamColor::Yellow,
                tick_s: 1.0 / 60.0,
                config: SimConfig::default(),
            },
            0,
        )
    }

    #[test]
    fn detections_report_every_robot_at_its_truth_in_mm() {
        let simulation = simulation();
        let field = &simulation.setup().field;
        let camera = &CameraModel::layout(field, 1, 1280, 1024, 4.0)[0];
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(1);
        let packet = detection_packet(&simulation, camera, 7, (100.0, 100.001), 0.0, &mut rng);
        let bytes = encode(&packet);
        let decoded = SslWrapperPacket::decode(bytes.as_slice()).expect("decodes");
        let frame = decoded.detection.expect("detection");
        assert_eq!((frame.frame_number, frame.camera_id), (7, 0));
        assert_eq!(frame.robots_yellow.len(), 6);
        assert_eq!(frame.robots_blue.len(), 6);
        assert_eq!(frame.balls.len(), 1);
        for seen in &frame.robots_blue {
            let robot = simulation
                .physics()
                .robots
                .iter()
                .find(|r| r.team == TeamColor::Blue && Some(r.id) == seen.robot_id)
                .expect("that robot");
            assert!((f64::from(seen.x) - robot.position.x * 1000.0).abs() < 0.01);
            assert!((f64::from(seen.y) - robot.position.y * 1000.0).abs() < 0.01);
        }
    }

    #[test]
    fn geometry_carries_the_field_in_mm() {
        let simulation = simulation();
        let cameras = CameraModel::layout(&simulation.setup().field, 1, 1280, 1024, 4.0);
        let packet = geometry_packet(&simulation, &cameras);
        let geometry = packet.geometry.expect("geometry");
        assert_eq!(geometry.field.field_length, 9000);
        assert_eq!(geometry.field.field_width, 6000);
        assert_eq!(geometry.field.penalty_area_width, Some(2000));
        assert_eq!(geometry.field.field_lines.len(), 12);
        assert_eq!(geometry.calib.len(), 1);
        assert_eq!(geometry.calib[0].derived_camera_world_tz, Some(4000.0));
    }

    #[test]
    fn simulation_protocol_commands_decode_in_our_wheel_order() {
        let control = RobotControl {
            robot_commands: vec![
                RobotCommand {
                    id: 3,
                    move_command: Some(RobotMoveCommand {
                        command: Some(Command::LocalVelocity(MoveLocalVelocity {
                            forward: 1.0,
                            left: -0.5,
                            angular: 2.0,
                        })),
                    }),
                    kick_speed: Some(4.0),
                    kick_angle: Some(0.0),
                    dribbler_speed: Some(500.0),
                },
                RobotCommand {
                    id: 4,
                    move_command: Some(RobotMoveCommand {
                        command: Some(Command::WheelVelocity(MoveWheelVelocity {
                            front_right: 1.0,
                            back_right: 2.0,
                            back_left: 3.0,
                            front_left: 4.0,
                        })),
                    }),
                    kick_speed: Some(3.0),
                    kick_angle: None,
                    dribbler_speed: None,
                },
            ],
        };
        let commands = simulation_commands(&control.encode_to_vec()).expect("decodes");
        assert_eq!(commands[0].id, 3);
        assert_eq!(
            commands[0].drive,
            Drive::Body(BodyVelocity {
                forward: 1.0,
                left: -0.5,
                angular: 2.0
            })
        );
        assert_eq!(
            (commands[0].kick.flat_speed, commands[0].dribbler),
            (4.0, 0.5)
        );
        assert_eq!(commands[1].drive, Drive::Wheels([4.0, 3.0, 2.0, 1.0]));
        // The default kick angle (45°) is a chip.
        assert_eq!(
            (commands[1].kick.flat_speed, commands[1].kick.chip_speed),
            (0.0, 3.0)
        );
    }

    #[test]
    fn grsim_commands_name_their_team() {
        let packet = GrSimPacket {
            commands: Some(GrSimCommands {
                timestamp: 0.0,
                isteamyellow: false,
                robot_commands: vec![GrSimRobotCommand {
                    id: 1,
                    kickspeedx: 3.0,
                    kickspeedz: 0.0,
                    veltangent: 0.5,
                    velnormal: 0.25,
                    velangular: -1.0,
                    spinner: true,
                    wheelsspeed: false,
                    ..GrSimRobotCommand::default()
                }],
            }),
            replacement: None,
        };
        let (team, commands) = grsim_commands(&packet.encode_to_vec()).expect("decodes");
        assert_eq!(team, TeamColor::Blue);
        assert_eq!(commands[0].kick.trigger, KickTrigger::Immediate);
        assert_eq!(commands[0].dribbler, 1.0);
        assert_eq!(
            commands[0].drive,
            Drive::Body(BodyVelocity {
                forward: 0.5,
                left: 0.25,
                angular: -1.0
            })
        );
    }

    #[test]
    fn referee_packet_carries_the_game_state() {
        let mut simulation = simulation();
        for _ in 0..120 {
            simulation.step(None);
        }
        let mut frame = bytemuck::Zeroable::zeroed();
        simulation.write_referee(&mut frame);
        let bytes = referee_packet(&frame).encode_to_vec();
        let packet = ssl_proto::referee::Referee::decode(bytes.as_slice()).expect("decodes");
        assert_eq!(packet.command, frame.command as i32);
        assert_eq!(packet.stage, frame.stage as i32);
        assert_eq!(packet.yellow.max_allowed_bots, Some(6));
        assert_eq!(packet.blue_team_on_positive_half, Some(false));
        assert_eq!(packet.command_counter, frame.command_counter);
        let spot = packet.designated_position.expect("the kickoff spot");
        assert_eq!((spot.x, spot.y), (0.0, 0.0));
    }

    #[test]
    fn bad_packets_are_errors_that_say_why() {
        assert!(matches!(
            simulation_commands(&[0xFF, 0xFF, 0xFF]),
            Err(LeagueError::Malformed {
                message: "RobotControl",
                ..
            })
        ));
        let far = RobotControl {
            robot_commands: vec![RobotCommand {
                id: 16,
                ..RobotCommand::default()
            }],
        };
        let error = simulation_commands(&far.encode_to_vec()).expect_err("id 16");
        assert_eq!(error.to_string(), "robot id 16 is out of range (0..=15)");
        let empty = GrSimPacket {
            commands: None,
            replacement: None,
        };
        assert!(matches!(
            grsim_commands(&empty.encode_to_vec()),
            Err(LeagueError::NoCommands)
        ));
    }
}
