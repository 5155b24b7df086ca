//! The simulators' replies, decoded from bytes assembled by hand from the producers'
//! own definitions: grSim's src/proto/grSim_Robotstatus.proto and what
//! src/sslworld.cpp (SSLWorld::addRobotStatus, processRobotControl, processMoveCommand)
//! fills in (github.com/RoboCup-SSL/grSim, fe2bd2915a46f9f11ea6cb48dc426b8047952073),
//! and the league's proto/ssl_simulation_robot_feedback.proto and
//! proto/ssl_simulation_error.proto (github.com/RoboCup-SSL/ssl-simulation-protocol,
//! 65ad6148671a2b1ead58be0b625ca0f8d269ced8).

use ssl_proto::robot_feedback::{
    ControlResponse, FeedbackError, RobotReport, grsim_status, robot_control_response,
};

/// Protobuf wire types.
const VARINT: u8 = 0;
const LENGTH: u8 = 2;

fn key(field: u8, wire_type: u8) -> u8 {
    field << 3 | wire_type
}

fn varint(out: &mut Vec<u8>, field: u8, value: u8) {
    assert!(value < 0x80, "one-byte varints only");
    out.push(key(field, VARINT));
    out.push(value);
}

fn nested(out: &mut Vec<u8>, field: u8, body: &[u8]) {
    assert!(body.len() < 0x80, "one-byte lengths only");
    out.push(key(field, LENGTH));
    out.push(body.len() as u8);
    out.extend_from_slice(body);
}

/// Robot_Status as grSim's addRobotStatus writes it: all four required fields, robot_id
/// 1 (int32), infrared 2, flat_kick 3, chip_kick 4.
fn robot_status(id: u8, infrared: bool, flat: bool, chip: bool) -> Vec<u8> {
    let mut out = Vec::new();
    varint(&mut out, 1, id);
    varint(&mut out, 2, infrared.into());
    varint(&mut out, 3, flat.into());
    varint(&mut out, 4, chip.into());
    out
}

#[test]
fn grsim_status_names_the_robots_that_changed() {
    // Robots_Status: robots_status 1. Robot 3 has the ball; robot 5 just kicked flat;
    // robot 0 chipped.
    let mut packet = Vec::new();
    nested(&mut packet, 1, &robot_status(3, true, false, false));
    nested(&mut packet, 1, &robot_status(5, false, true, false));
    nested(&mut packet, 1, &robot_status(0, false, false, true));
    let robots = grsim_status(&packet).expect("decodes");
    assert_eq!(
        robots,
        [
            RobotReport {
                id: 3,
                ball_contact: Some(true),
                kicked: Some(false),
            },
            RobotReport {
                id: 5,
                ball_contact: Some(false),
                kicked: Some(true),
            },
            RobotReport {
                id: 0,
                ball_contact: Some(false),
                kicked: Some(true),
            },
        ]
    );
    // Nothing changed: grSim sends nothing, but an empty status is no error.
    assert_eq!(grsim_status(&[]).expect("decodes"), []);
}

#[test]
fn grsim_status_with_a_bad_robot_id_names_it() {
    // robot_id is an int32: -1 is ten bytes on the wire.
    let mut robot = vec![key(1, VARINT)];
    robot.extend_from_slice(&[0xFF; 9]);
    robot.push(0x01);
    varint(&mut robot, 2, 1);
    let mut packet = Vec::new();
    nested(&mut packet, 1, &robot);
    let error = grsim_status(&packet).expect_err("no robot -1");
    assert!(
        matches!(error, FeedbackError::RobotId { id: -1, .. }),
        "{error}"
    );
    assert!(error.to_string().contains("robot id -1"), "{error}");

    let mut packet = Vec::new();
    nested(&mut packet, 1, &robot_status(16, true, false, false));
    let error = grsim_status(&packet).expect_err("no robot 16");
    assert!(error.to_string().contains("robot id 16"), "{error}");
}

#[test]
fn robot_control_response_carries_contact_and_errors() {
    // RobotControlResponse: errors 1 (SimulatorError: code 1, message 2), feedback 2
    // (RobotFeedback: id 1, dribbler_ball_contact 2, custom 3 as google.protobuf.Any:
    // type_url 1, value 2). grSim names every robot commanded and adds an error for a
    // command without a move.
    let mut error = Vec::new();
    nested(&mut error, 1, b"GRSIM_UNSUPPORTED_MOVE_COMMAND");
    nested(&mut error, 2, b"Unsupported move command");
    let mut robot2 = Vec::new();
    varint(&mut robot2, 1, 2);
    varint(&mut robot2, 2, 1);
    let mut any = Vec::new();
    nested(&mut any, 1, b"type.example/er_force.RobotFeedback");
    nested(&mut any, 2, &[0x08, 0x01]);
    let mut robot7 = Vec::new();
    varint(&mut robot7, 1, 7);
    nested(&mut robot7, 3, &any);
    let mut packet = Vec::new();
    nested(&mut packet, 1, &error);
    nested(&mut packet, 2, &robot2);
    nested(&mut packet, 2, &robot7);
    let response = robot_control_response(&packet).expect("decodes");
    assert_eq!(
        response,
        ControlResponse {
            robots: vec![
                RobotReport {
                    id: 2,
                    ball_contact: Some(true),
                    kicked: None,
                },
                // Optional contact left out: not said, not "no contact".
                RobotReport {
                    id: 7,
                    ball_contact: None,
                    kicked: None,
                },
            ],
            errors: vec!["GRSIM_UNSUPPORTED_MOVE_COMMAND: Unsupported move command".to_owned()],
        }
    );
}

#[test]
fn malformed_replies_are_errors_naming_the_message() {
    for bytes in [&[0xFFu8; 7][..], b"not a protobuf", &[0x12, 0x05, 0x08]] {
        let error = robot_control_response(bytes).expect_err("malformed");
        assert!(
            error
                .to_string()
                .starts_with("malformed RobotControlResponse"),
            "{error}"
        );
        let error = grsim_status(bytes).expect_err("malformed");
        assert!(
            error
                .to_string()
                .starts_with("malformed grSim Robots_Status"),
            "{error}"
        );
    }
    let mut robot = Vec::new();
    varint(&mut robot, 1, 40);
    let mut packet = Vec::new();
    nested(&mut packet, 2, &robot);
    let error = robot_control_response(&packet).expect_err("no robot 40");
    assert_eq!(
        error.to_string(),
        "RobotControlResponse names robot id 40, out of range (0..=15)"
    );
}
