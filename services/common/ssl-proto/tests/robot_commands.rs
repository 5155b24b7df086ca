//! Robot commands both ways: what the radio encodes for grSim and the simulation
//! protocol decodes, as the built-in simulator (listening as grSim does) reads it, to
//! the same drive, kick and dribbler; the hand-assembled packets of `tests/common`
//! (from the league's `grSim_Packet.proto` and `ssl_simulation_robot_control.proto`
//! field numbers) decode as their comments say; bad packets are named errors.

mod common;

use common::{GRSIM, ROBOT_CONTROL, join};
use ipc_types::{DriveMode, KickTrigger, MAX_ROBOTS, RobotCommand as OurCommand, TeamColor};
use robot_model::BodyVelocity;
use ssl_proto::Message;
use ssl_proto::grsim::{GrSimCommands, GrSimPacket, GrSimRobotCommand};
use ssl_proto::robot_commands::{
    CommandError, Drive, NetworkCommand, grsim_commands, grsim_packet, robot_control,
    simulation_commands,
};
use ssl_proto::simulation::{
    MoveLocalVelocity, MoveWheelVelocity, RobotCommand, RobotControl, RobotMoveCommand,
    robot_move_command::Command,
};

/// Robot 2 drives and kicks flat on the break beam with the dribbler at full speed;
/// robot 9 follows wheel speeds and chips at once; robot 11 stands down.
fn ours() -> [OurCommand; MAX_ROBOTS] {
    let mut commands = [OurCommand::default(); MAX_ROBOTS];
    commands[2] = OurCommand {
        active: 1,
        drive_mode: DriveMode::BodyVelocity as u32,
        velocity: [1.25, -0.5],
        angular_velocity: 3.0,
        kick_speed: 5.5,
        kick_trigger: KickTrigger::OnBreakBeam as u32,
        dribbler: 1.0,
        ..OurCommand::default()
    };
    commands[9] = OurCommand {
        active: 1,
        drive_mode: DriveMode::WheelSpeeds as u32,
        wheel_speeds: [0.5, -1.0, 1.5, -2.0],
        chip_speed: 3.0,
        kick_trigger: KickTrigger::Immediate as u32,
        ..OurCommand::default()
    };
    commands[11] = OurCommand {
        active: 1,
        kick_speed: 4.0,
        kick_trigger: KickTrigger::StandDown as u32,
        ..OurCommand::default()
    };
    commands
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-5
}

/// What every output must deliver of `ours()`, whatever the wire's encoding.
fn assert_delivered(commands: &[NetworkCommand], grsim: bool) {
    assert_eq!(
        commands.iter().map(|c| c.id).collect::<Vec<_>>(),
        [2, 9, 11]
    );
    // Neither protocol carries a trigger: grSim kicks when the ball touches the kicker
    // while the command holds (decoded as at once, the command comes every frame), the
    // simulation protocol's kick waits for the ball.
    let trigger = if grsim {
        KickTrigger::Immediate
    } else {
        KickTrigger::OnBreakBeam
    };
    let driven = &commands[0];
    assert_eq!(
        driven.drive,
        Drive::Body(BodyVelocity {
            forward: 1.25,
            left: -0.5,
            angular: 3.0
        })
    );
    assert_eq!((driven.flat_kick_speed, driven.chip_kick_speed), (5.5, 0.0));
    assert_eq!(driven.kick_trigger, trigger);
    assert_eq!(driven.dribbler, 1.0);
    let chipper = &commands[1];
    assert_eq!(chipper.drive, Drive::Wheels([0.5, -1.0, 1.5, -2.0]));
    assert_eq!(chipper.flat_kick_speed, 0.0);
    assert!(close(chipper.chip_kick_speed, 3.0), "{chipper:?}");
    assert_eq!(chipper.kick_trigger, trigger);
    assert_eq!(chipper.dribbler, 0.0);
    let standing_down = &commands[2];
    assert_eq!(
        (standing_down.flat_kick_speed, standing_down.chip_kick_speed),
        (0.0, 0.0)
    );
}

#[test]
fn grsim_commands_round_trip() {
    let bytes = grsim_packet(TeamColor::Yellow, &ours(), 3.5);
    let (team, commands) = grsim_commands(&bytes).expect("decodes");
    assert_eq!(team, TeamColor::Yellow);
    assert_delivered(&commands, true);
    let (team, _) = grsim_commands(&grsim_packet(TeamColor::Blue, &ours(), 0.0)).expect("decodes");
    assert_eq!(team, TeamColor::Blue);
}

#[test]
fn robot_control_round_trips() {
    let commands = simulation_commands(&robot_control(&ours())).expect("decodes");
    assert_delivered(&commands, false);
}

#[test]
fn hand_assembled_packets_decode_as_written() {
    let commands = simulation_commands(&join(ROBOT_CONTROL)).expect("RobotControl");
    assert_eq!(commands.len(), 1);
    assert_eq!(commands[0].id, 3);
    assert_eq!(
        commands[0].drive,
        Drive::Body(BodyVelocity {
            forward: 1.5,
            left: -0.5,
            angular: 3.0
        })
    );
    assert_eq!(commands[0].dribbler, 1.0);
    let (team, commands) = grsim_commands(&join(GRSIM)).expect("grSim_Packet");
    assert_eq!(team, TeamColor::Yellow);
    assert_eq!(commands[0].id, 4);
    assert_eq!(commands[0].flat_kick_speed, 4.0);
    assert_eq!(commands[0].kick_trigger, KickTrigger::Immediate);
    assert_eq!(
        commands[0].drive,
        Drive::Body(BodyVelocity {
            forward: 1.0,
            left: -0.5,
            angular: 2.0
        })
    );
    assert_eq!(commands[0].dribbler, 1.0);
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
        (commands[0].flat_kick_speed, commands[0].dribbler),
        (4.0, 0.5)
    );
    assert_eq!(commands[1].drive, Drive::Wheels([4.0, 3.0, 2.0, 1.0]));
    // An unset kick angle is the league's default, 0: a straight kick.
    assert_eq!(
        (commands[1].flat_kick_speed, commands[1].chip_kick_speed),
        (3.0, 0.0)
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
    assert_eq!(commands[0].kick_trigger, KickTrigger::Immediate);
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
fn bad_packets_are_errors_that_say_why() {
    assert!(matches!(
        simulation_commands(&[0xFF, 0xFF, 0xFF]),
        Err(CommandError::Malformed {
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
        Err(CommandError::NoCommands)
    ));
}

#[test]
fn grsim_commands_are_numbered_as_grsim_numbers_them() {
    // As grSim's own Qt sample client sends a command (clients/qt/mainwindow.cpp,
    // MainWindow::sendPacket, every field set), assembled by hand from grSim's
    // src/proto/grSim_Commands.proto (tests/corpus/README.md): veltangent is field 4.
    // With triggermode = 4 and veltangent = 5 (a side branch of grSim's history, not
    // grSim), this did not decode at all.
    let bytes = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/corpus/grsim-packet-sample-client.bin"
    ))
    .expect("corpus fixture");
    let (team, commands) = grsim_commands(&bytes).expect("grSim's own packet");
    assert_eq!(team, TeamColor::Blue);
    assert_eq!(commands.len(), 1);
    assert_eq!(commands[0].id, 3);
    assert_eq!(
        commands[0].drive,
        Drive::Body(BodyVelocity {
            forward: 1.5,
            left: -0.25,
            angular: 2.0
        })
    );
    assert_eq!(commands[0].dribbler, 0.0);
}
