//! What this stack sends the league (vision's standard output and the logger's export
//! write detections and geometry through `ssl_proto::encode`, the simulator's league
//! mode the referee state too) decodes back to the frames it was made from.

use bytemuck::Zeroable;
use field::{Division, Field};
use ipc_types::{
    BallModel, DetectedBall, DetectedRobot, DetectionFrame, GeometryFrame, NO_COMMAND,
    RefereeCommand, RefereeFrame, RefereeSource, RefereeStage,
};
use ssl_proto::Message;
use ssl_proto::decode::{referee_packet, vision_packet};
use ssl_proto::encode::{fill_detection, geometry_data, referee_message};
use ssl_proto::vision::{SslDetectionFrame, SslWrapperPacket};

const RECEIVE_NS: u64 = 10_000_000_000;

fn field() -> Field {
    Field::new(Division::A.field())
}

fn close(a: f32, b: f32) -> bool {
    (a - b).abs() < 1e-5
}

#[test]
fn detections_round_trip() {
    let mut frame = DetectionFrame::zeroed();
    frame.camera_id = 3;
    frame.ball_count = 2;
    frame.balls[0] = DetectedBall {
        position: [1.25, -0.5],
        height: 0.1,
        confidence: 0.9,
        pixel: [640.5, 512.25],
        area_px: 120,
        reserved: 0,
    };
    frame.balls[1] = DetectedBall {
        position: [-3.0, 2.0],
        confidence: 0.3,
        ..DetectedBall::default()
    };
    frame.yellow_count = 1;
    frame.yellow[0] = DetectedRobot {
        id: 7,
        confidence: 0.95,
        position: [-2.5, 1.0],
        heading: 3.0,
        height: 0.15,
        pixel: [100.0, 200.0],
        no_heading: 0,
    };
    frame.blue_count = 1;
    frame.blue[0] = DetectedRobot {
        id: 2,
        confidence: 0.5,
        position: [4.0, -3.0],
        heading: 0.0,
        height: 0.14,
        pixel: [1.0, 2.0],
        no_heading: 1,
    };
    let mut detection = SslDetectionFrame::default();
    fill_detection(&mut detection, &frame, 4711, 1000.25, 1000.265625);
    let bytes = SslWrapperPacket {
        detection: Some(detection),
        geometry: None,
    }
    .encode_to_vec();
    let packet = vision_packet(&bytes, RECEIVE_NS, &field()).expect("our own packet");
    assert!(packet.dropped.is_empty(), "{:?}", packet.dropped);
    let back = packet.detections.expect("detections");
    assert_eq!(back.header.camera_frame_id, 4711);
    assert_eq!(back.header.capture_time_ns, RECEIVE_NS - 15_625_000);
    assert_eq!(
        (
            back.camera_id,
            back.ball_count,
            back.yellow_count,
            back.blue_count
        ),
        (3, 2, 1, 1)
    );
    for (got, sent) in back.balls.iter().zip(&frame.balls).take(2) {
        assert!(
            close(got.position[0], sent.position[0]) && close(got.position[1], sent.position[1])
        );
        assert!(close(got.height, sent.height));
        assert_eq!(
            (got.confidence, got.pixel, got.area_px),
            (sent.confidence, sent.pixel, sent.area_px)
        );
    }
    for (got, sent) in [
        (back.yellow[0], frame.yellow[0]),
        (back.blue[0], frame.blue[0]),
    ] {
        assert_eq!(
            (got.id, got.confidence, got.pixel),
            (sent.id, sent.confidence, sent.pixel)
        );
        assert!(
            close(got.position[0], sent.position[0]) && close(got.position[1], sent.position[1])
        );
        assert!(close(got.height, sent.height));
        assert_eq!(got.no_heading, sent.no_heading);
        if sent.no_heading == 0 {
            assert!(close(got.heading, sent.heading));
        }
    }
}

#[test]
fn geometry_round_trips() {
    for division in [Division::A, Division::B] {
        let mut frame = GeometryFrame::zeroed();
        frame.field = division.field();
        let venue = BallModel {
            acc_slide: -3.2,
            acc_roll: -0.3,
            ..BallModel::default()
        };
        frame.set_ball_model(&venue);
        let bytes = SslWrapperPacket {
            detection: None,
            geometry: Some(geometry_data(&frame)),
        }
        .encode_to_vec();
        let packet = vision_packet(&bytes, RECEIVE_NS, &field()).expect("our own geometry");
        let back = packet.geometry.expect("geometry");
        let (sent, got) = (frame.field, back.field);
        for (a, b) in [
            (sent.field_length, got.field_length),
            (sent.field_width, got.field_width),
            (sent.goal_width, got.goal_width),
            (sent.defense_area_depth, got.defense_area_depth),
            (sent.defense_area_width, got.defense_area_width),
            (sent.boundary_width, got.boundary_width),
            (sent.ball_radius, got.ball_radius),
        ] {
            assert!(close(a, b), "{division:?}: {a} vs {b}");
        }
        let model = back.ball_model().expect("the venue's model");
        assert!((model.acc_slide - venue.acc_slide).abs() < 1e-9);
        assert!((model.acc_roll - venue.acc_roll).abs() < 1e-9);
        assert!((model.k_switch - venue.k_switch).abs() < 1e-9);
        // No model: none on the wire, none back.
        frame.has_ball_model = 0;
        let bytes = SslWrapperPacket {
            detection: None,
            geometry: Some(geometry_data(&frame)),
        }
        .encode_to_vec();
        let back = vision_packet(&bytes, RECEIVE_NS, &field()).expect("geometry");
        assert!(back.geometry.expect("geometry").ball_model().is_none());
    }
}

#[test]
fn referee_state_round_trips() {
    let mut frame = RefereeFrame::zeroed();
    frame.packet_timestamp_us = 1_700_000_000_000_000;
    frame.command_timestamp_us = 1_699_999_990_000_000;
    frame.stage = RefereeStage::NormalSecondHalf as u32;
    frame.command = RefereeCommand::BallPlacementYellow as u32;
    frame.command_counter = 12;
    frame.next_command = NO_COMMAND;
    frame.designated_position = [1.5, -2.25];
    frame.has_designated_position = 1;
    frame.blue_team_on_positive_half = 1;
    frame.yellow.score = 3;
    frame.yellow.goalkeeper = 4;
    frame.yellow.max_allowed_bots = 6;
    frame.blue.score = 1;
    frame.blue.goalkeeper = 9;
    frame.blue.max_allowed_bots = 6;
    let bytes = referee_message(&frame).encode_to_vec();
    let back = referee_packet(&bytes, &field()).expect("our own referee message");
    assert_eq!(back.stage, frame.stage);
    assert_eq!(back.command, frame.command);
    assert_eq!(back.command_counter, 12);
    assert_eq!(back.next_command, NO_COMMAND);
    assert_eq!(back.packet_timestamp_us, frame.packet_timestamp_us);
    assert!(close(back.designated_position[0], 1.5) && close(back.designated_position[1], -2.25));
    assert_eq!(back.blue_team_on_positive_half, 1);
    assert_eq!((back.yellow.score, back.yellow.goalkeeper), (3, 4));
    assert_eq!((back.blue.score, back.blue.goalkeeper), (1, 9));
    assert_eq!(back.source, RefereeSource::Network as u32);
}
