//! Golden bytes: messages assembled by hand from the league's field numbers
//! and wire types (tag = field_number << 3 | wire_type; 0 varint, 1 fixed64,
//! 2 length-delimited, 5 fixed32; all little-endian), decoded with prost.
//!
//! Each message is kept as its list of top-level fields so that the garbage
//! test can tell field boundaries from cuts inside a field.

use ssl_proto::Message;
use ssl_proto::grsim::GrSimPacket;
use ssl_proto::referee::{Command, MatchType, Referee, Stage};
use ssl_proto::simulation::{RobotControl, robot_move_command};
use ssl_proto::vision::SslWrapperPacket;

mod common;
use common::{GRSIM, REFEREE, REFEREE_UNKNOWN_FIELD, ROBOT_CONTROL, WRAPPER, join};

#[test]
fn wrapper_packet_decodes_field_by_field() {
    let bytes = join(WRAPPER);
    assert_eq!(bytes.len(), 93, "hand-counted length");
    let packet = SslWrapperPacket::decode(bytes.as_slice()).expect("decode");

    assert!(packet.geometry.is_none());
    let frame = packet.detection.expect("detection present");
    assert_eq!(frame.frame_number, 300);
    assert_eq!(frame.t_capture, 1_700_000_000.5);
    assert_eq!(frame.t_sent, 1_700_000_000.531_25);
    assert_eq!(frame.camera_id, 2);
    assert_eq!(frame.t_capture_camera, None);
    assert!(frame.robots_blue.is_empty());

    assert_eq!(frame.balls.len(), 1);
    let ball = &frame.balls[0];
    assert_eq!(ball.confidence, 0.75);
    assert_eq!(ball.area, Some(42));
    assert_eq!(ball.x, 1500.0);
    assert_eq!(ball.y, -250.0);
    assert_eq!(ball.z, None);
    assert_eq!(ball.pixel_x, 320.0);
    assert_eq!(ball.pixel_y, 240.0);

    assert_eq!(frame.robots_yellow.len(), 1);
    let robot = &frame.robots_yellow[0];
    assert_eq!(robot.confidence, 1.0);
    assert_eq!(robot.robot_id, Some(3));
    assert_eq!(robot.x, -1000.0);
    assert_eq!(robot.y, 500.0);
    assert_eq!(robot.orientation, Some(1.5));
    assert_eq!(robot.pixel_x, 100.0);
    assert_eq!(robot.pixel_y, 50.0);
    assert_eq!(robot.height, Some(150.0));

    assert_eq!(
        SslWrapperPacket {
            detection: Some(frame),
            geometry: None
        }
        .encode_to_vec(),
        bytes,
        "prost writes fields in tag order, so re-encoding is byte-identical"
    );
}

#[test]
fn referee_decodes_field_by_field_and_skips_unknown_fields() {
    let mut chunks = REFEREE.to_vec();
    // A game event proposal (field 17) sits between fields 12 and 19 on the wire.
    chunks.insert(chunks.len() - 1, REFEREE_UNKNOWN_FIELD);
    let bytes = join(&chunks);
    let referee = Referee::decode(bytes.as_slice()).expect("decode");

    assert_eq!(referee.packet_timestamp, 1_700_000_000_000_000);
    assert_eq!(referee.stage(), Stage::NormalFirstHalf);
    assert_eq!(referee.stage_time_left, Some(-5_000_000), "sint64 zigzag");
    assert_eq!(referee.command(), Command::DirectFreeBlue);
    assert_eq!(referee.command_counter, 7);
    assert_eq!(referee.command_timestamp, 1_699_999_999_000_000);
    assert_eq!(referee.designated_position, None);
    assert_eq!(referee.blue_team_on_positive_half, Some(true));
    assert_eq!(referee.next_command(), Command::NormalStart);
    assert_eq!(referee.match_type(), MatchType::GroupPhase);
    assert_eq!(referee.source_identifier, None);

    let yellow = &referee.yellow;
    assert_eq!(yellow.name, "ER-Force");
    assert_eq!(yellow.score, 2);
    assert_eq!(yellow.red_cards, 0);
    assert_eq!(yellow.yellow_card_times, [90_000_000]);
    assert_eq!(yellow.yellow_cards, 1);
    assert_eq!(yellow.timeouts, 4);
    assert_eq!(yellow.timeout_time, 300_000_000);
    assert_eq!(yellow.goalkeeper, 1);
    assert_eq!(yellow.foul_counter, None);
    assert_eq!(yellow.can_place_ball, Some(true));
    assert_eq!(yellow.max_allowed_bots, Some(11));

    let blue = &referee.blue;
    assert_eq!(blue.name, "TIGERs Mannheim");
    assert_eq!(blue.score, 1);
    assert!(blue.yellow_card_times.is_empty());
    assert_eq!(blue.yellow_cards, 0);
    assert_eq!(blue.timeouts, 3);
    assert_eq!(blue.timeout_time, 300_000_000);
    assert_eq!(blue.goalkeeper, 5);
    assert_eq!(blue.can_place_ball, None);

    assert_eq!(
        referee.encode_to_vec(),
        join(REFEREE),
        "re-encoding drops the unknown field and is otherwise byte-identical"
    );
}

#[test]
fn robot_control_decodes_a_local_velocity_command() {
    let bytes = join(ROBOT_CONTROL);
    let control = RobotControl::decode(bytes.as_slice()).expect("decode");
    assert_eq!(control.robot_commands.len(), 1);
    let command = &control.robot_commands[0];
    assert_eq!(command.id, 3);
    assert_eq!(command.kick_speed, None);
    assert_eq!(command.kick_angle, None);
    assert_eq!(command.kick_angle(), 0.0, "the league's default: straight");
    assert_eq!(command.dribbler_speed, Some(1000.0));
    let Some(robot_move_command::Command::LocalVelocity(velocity)) =
        command.move_command.and_then(|m| m.command)
    else {
        panic!("expected a local velocity, got {:?}", command.move_command);
    };
    assert_eq!(velocity.forward, 1.5);
    assert_eq!(velocity.left, -0.5);
    assert_eq!(velocity.angular, 3.0);
    assert_eq!(control.encode_to_vec(), bytes);
}

#[test]
fn grsim_packet_decodes_a_robot_command() {
    let bytes = join(GRSIM);
    let packet = GrSimPacket::decode(bytes.as_slice()).expect("decode");
    assert!(packet.replacement.is_none());
    let commands = packet.commands.as_ref().expect("commands present");
    assert_eq!(commands.timestamp, 12.5);
    assert!(commands.isteamyellow);
    assert_eq!(commands.robot_commands.len(), 1);
    let robot = &commands.robot_commands[0];
    assert_eq!(robot.id, 4);
    assert_eq!(robot.kickspeedx, 4.0);
    assert_eq!(robot.kickspeedz, 0.0);
    assert_eq!(robot.veltangent, 1.0);
    assert_eq!(robot.velnormal, -0.5);
    assert_eq!(robot.velangular, 2.0);
    assert!(robot.spinner);
    assert!(!robot.wheelsspeed);
    assert_eq!(robot.wheel1, None);
    assert_eq!(packet.encode_to_vec(), bytes);
}

#[test]
fn missing_required_fields_decode_as_defaults() {
    // prost does not check presence of proto2 required fields.
    let frame = ssl_proto::vision::SslDetectionFrame::decode(&[][..]).expect("decode");
    assert_eq!(frame.frame_number, 0);
    assert_eq!(frame.t_capture, 0.0);
    // ...but it does encode them, even at their default value.
    assert_eq!(
        frame.encode_to_vec(),
        [
            0x08, 0x00, // frame_number = 0
            0x11, 0, 0, 0, 0, 0, 0, 0, 0, // t_capture = 0.0
            0x19, 0, 0, 0, 0, 0, 0, 0, 0, // t_sent = 0.0
            0x20, 0x00, // camera_id = 0
        ]
    );
}
