//! The conformance corpus: packets as the league's producers write them (ssl-vision
//! current and 2019, grSim, the ER-Force simulator, the game controller; see
//! `tests/corpus/README.md` for where each comes from, the `.proto` and the producer's
//! source function it follows). Every fixture decodes, with nothing dropped, to the
//! content `tests/corpus/expected.json` lists in the wire's units.

use std::path::PathBuf;

use field::{Division, Field};
use serde_json::Value;
use ssl_proto::decode::{referee_packet, tracked_packet, vision_packet};
use ssl_proto::robot_commands::grsim_commands;

const RECEIVE_NS: u64 = 10_000_000_000;

fn corpus() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/corpus"))
}

fn expected() -> serde_json::Map<String, Value> {
    let text = std::fs::read_to_string(corpus().join("expected.json")).expect("expected.json");
    match serde_json::from_str(&text).expect("JSON") {
        Value::Object(map) => map,
        other => panic!("expected.json is not an object: {other}"),
    }
}

fn number(value: &Value, key: &str) -> f64 {
    value[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} in {value}"))
}

/// `mm` on the wire as the frame's metres.
fn metres(mm: f64) -> f32 {
    (mm / 1e3) as f32
}

fn close(a: f32, b: f32) -> bool {
    (a - b).abs() <= 1e-6 * b.abs().max(1.0)
}

fn wrapped(orientation: f64) -> f32 {
    field::wrap_angle(orientation) as f32
}

fn check_robots(name: &str, expected: &Value, got: &[ipc_types::DetectedRobot]) {
    let with_id: Vec<&Value> = expected
        .as_array()
        .map(|list| list.iter().filter(|r| r["robot_id"].is_u64()).collect())
        .unwrap_or_default();
    assert_eq!(got.len(), with_id.len(), "{name}: robots with an id");
    for (robot, want) in got.iter().zip(with_id) {
        assert_eq!(
            u64::from(robot.id),
            want["robot_id"].as_u64().unwrap_or(99),
            "{name}"
        );
        assert!(
            close(robot.position[0], metres(number(want, "x"))),
            "{name}"
        );
        assert!(
            close(robot.position[1], metres(number(want, "y"))),
            "{name}"
        );
        assert!(
            close(robot.confidence, number(want, "confidence") as f32),
            "{name}"
        );
        match want["orientation"].as_f64() {
            Some(orientation) => {
                assert_eq!(robot.no_heading, 0, "{name}");
                assert!(
                    close(robot.heading, wrapped(orientation)),
                    "{name}: {} for {orientation}",
                    robot.heading
                );
            }
            None => assert_eq!(robot.no_heading, 1, "{name}"),
        }
    }
}

fn check_vision(name: &str, bytes: &[u8], want: &Value) {
    let field = Field::new(Division::A.field());
    let packet =
        vision_packet(bytes, RECEIVE_NS, &field).unwrap_or_else(|e| panic!("{name} rejected: {e}"));
    assert!(packet.dropped.is_empty(), "{name}: {:?}", packet.dropped);
    match (&packet.detections, want.get("detection")) {
        (Some(frame), Some(detection)) => {
            assert_eq!(
                frame.header.camera_frame_id,
                detection["frame_number"].as_u64().unwrap_or(0),
                "{name}"
            );
            assert_eq!(
                u64::from(frame.camera_id),
                detection["camera_id"].as_u64().unwrap_or(99),
                "{name}"
            );
            let balls = detection["balls"].as_array().cloned().unwrap_or_default();
            assert_eq!(frame.ball_count as usize, balls.len(), "{name}");
            for (ball, want) in frame.balls.iter().zip(&balls) {
                assert!(close(ball.position[0], metres(number(want, "x"))), "{name}");
                assert!(close(ball.position[1], metres(number(want, "y"))), "{name}");
            }
            let yellow = &frame.yellow[..frame.yellow_count as usize];
            let blue = &frame.blue[..frame.blue_count as usize];
            check_robots(name, &detection["robots_yellow"], yellow);
            check_robots(name, &detection["robots_blue"], blue);
        }
        (None, None) => {}
        (got, want) => panic!("{name}: detections {got:?} against {want:?}"),
    }
    match (&packet.geometry, want.get("geometry")) {
        (Some(frame), Some(geometry)) => {
            let size = &frame.field;
            let wire = &geometry["field"];
            assert_eq!(
                size.field_length,
                metres(number(wire, "field_length")),
                "{name}"
            );
            assert_eq!(
                size.field_width,
                metres(number(wire, "field_width")),
                "{name}"
            );
            assert_eq!(
                size.goal_width,
                metres(number(wire, "goal_width")),
                "{name}"
            );
            if let Some(depth) = wire["penalty_area_depth"].as_f64() {
                assert_eq!(size.defense_area_depth, metres(depth), "{name}");
                assert_eq!(
                    size.defense_area_width,
                    metres(number(wire, "penalty_area_width")),
                    "{name}"
                );
            }
            assert!(size.defense_area_depth > 0.0 && size.defense_area_width > 0.0);
            assert_eq!(
                frame.ball_model().is_some(),
                geometry.get("models").is_some_and(|m| !m.is_null()),
                "{name}: ball models"
            );
            let cameras = geometry["calib"].as_array().map_or(0, Vec::len);
            assert_eq!(frame.camera_count as usize, cameras, "{name}");
        }
        (None, None) => {}
        (got, want) => panic!("{name}: geometry {got:?} against {want:?}"),
    }
}

fn check_referee(name: &str, bytes: &[u8], want: &Value) {
    let field = Field::new(Division::A.field());
    let frame = referee_packet(bytes, &field).unwrap_or_else(|e| panic!("{name} rejected: {e}"));
    assert_eq!(
        u64::from(frame.command),
        want["command"].as_u64().unwrap_or(99)
    );
    assert_eq!(u64::from(frame.stage), want["stage"].as_u64().unwrap_or(99));
    assert_eq!(
        u64::from(frame.command_counter),
        want["command_counter"].as_u64().unwrap_or(0)
    );
    assert_eq!(
        frame.packet_timestamp_us,
        want["packet_timestamp"].as_u64().unwrap_or(0)
    );
    for (team, got) in [("yellow", frame.yellow), ("blue", frame.blue)] {
        let want = &want[team];
        assert_eq!(
            u64::from(got.score),
            want["score"].as_u64().unwrap_or(99),
            "{name}"
        );
        assert_eq!(
            u64::from(got.goalkeeper),
            want["goalkeeper"].as_u64().unwrap_or(99),
            "{name}"
        );
        if let Some(bots) = want["max_allowed_bots"].as_u64() {
            assert_eq!(u64::from(got.max_allowed_bots), bots, "{name}");
        }
        let cards: Vec<u64> = want["yellow_card_times"]
            .as_array()
            .map_or_else(Vec::new, |t| t.iter().filter_map(Value::as_u64).collect());
        let got_cards: Vec<u64> = got
            .yellow_card_times_us
            .iter()
            .filter(|&&t| t > 0)
            .map(|&t| u64::from(t))
            .collect();
        assert_eq!(got_cards, cards, "{name}: {team} yellow card times");
    }
    // Game events as lines: the type in words and the team the event's message names.
    let events = want["game_events"]
        .as_array()
        .map_or(&[][..], Vec::as_slice);
    assert_eq!(frame.game_event_count as usize, events.len(), "{name}");
    for (line, event) in frame.game_event_lines().zip(events) {
        let kind = match event["type"].as_u64() {
            Some(6) => "Ball left field touch line",
            Some(7) => "Ball left field goal line",
            other => panic!("{name}: no line is written down here for event type {other:?}"),
        };
        let team = event
            .as_object()
            .and_then(|fields| fields.values().find_map(|v| v.get("by_team")?.as_u64()));
        let want = match team {
            Some(1) => format!("{kind} (yellow)"),
            Some(2) => format!("{kind} (blue)"),
            _ => kind.to_owned(),
        };
        assert_eq!(line, want, "{name}");
    }
    if let Some(point) = want.get("designated_position").filter(|p| !p.is_null()) {
        assert_eq!(frame.has_designated_position, 1, "{name}");
        assert!(close(
            frame.designated_position[0],
            metres(number(point, "x"))
        ));
        assert!(close(
            frame.designated_position[1],
            metres(number(point, "y"))
        ));
    }
    let positive = want["blue_team_on_positive_half"]
        .as_bool()
        .unwrap_or(false);
    assert_eq!(
        frame.blue_team_on_positive_half,
        u32::from(positive),
        "{name}"
    );
}

fn check_tracked(name: &str, bytes: &[u8], want: &Value) {
    let field = Field::new(Division::A.field());
    let world = tracked_packet(bytes, &field).unwrap_or_else(|e| panic!("{name} rejected: {e}"));
    assert!(world.dropped.is_empty(), "{name}: {:?}", world.dropped);
    assert_eq!(Some(world.uuid.as_str()), want["uuid"].as_str(), "{name}");
    let frame = &want["tracked_frame"];
    assert_eq!(
        u64::from(world.frame_number),
        frame["frame_number"].as_u64().unwrap_or(0)
    );
    // Metres on this wire; the first ball is the primary one.
    let ball = world.ball.expect("a ball");
    let first = &frame["balls"][0];
    assert!(
        close(ball.position[0], number(&first["pos"], "x") as f32),
        "{name}"
    );
    assert!(
        close(ball.velocity[0], number(&first["vel"], "x") as f32),
        "{name}"
    );
    let robots = frame["robots"].as_array().cloned().unwrap_or_default();
    for want in &robots {
        let id = want["robot_id"]["id"].as_u64().unwrap_or(99) as usize;
        let got = match want["robot_id"]["team"].as_u64() {
            Some(1) => world.yellow[id],
            Some(2) => world.blue[id],
            other => panic!("{name}: team {other:?}"),
        };
        assert_eq!(got.valid, 1, "{name}");
        assert!(
            close(got.position[0], number(&want["pos"], "x") as f32),
            "{name}"
        );
        assert!(
            close(got.position[1], number(&want["pos"], "y") as f32),
            "{name}"
        );
        assert!(
            close(got.heading, wrapped(number(want, "orientation"))),
            "{name}: {} for {}",
            got.heading,
            want["orientation"]
        );
    }
    let tracked = world
        .yellow
        .iter()
        .chain(&world.blue)
        .filter(|r| r.valid != 0);
    assert_eq!(tracked.count(), robots.len(), "{name}");
}

#[test]
fn every_producers_packets_decode_to_their_content() {
    let expected = expected();
    let mut decoded = Vec::new();
    for (name, entry) in &expected {
        let bytes = std::fs::read(corpus().join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(
            bytes.len() as u64,
            entry["bytes"].as_u64().unwrap_or(0),
            "{name}"
        );
        let want = &entry["value"];
        match entry["message"].as_str() {
            Some("SSL_WrapperPacket") => check_vision(name, &bytes, want),
            Some("Referee") => check_referee(name, &bytes, want),
            Some("grSim_Packet") => {
                let (_, commands) =
                    grsim_commands(&bytes).unwrap_or_else(|e| panic!("{name}: {e}"));
                let count = want["commands"]["robot_commands"]
                    .as_array()
                    .map_or(0, Vec::len);
                assert_eq!(commands.len(), count, "{name}");
            }
            Some("TrackerWrapperPacket") => check_tracked(name, &bytes, want),
            other => panic!("{name}: unknown message {other:?}"),
        }
        decoded.push(name.as_str());
    }
    for producer in [
        "ssl-vision-",
        "ssl-vision-2019-",
        "grsim-",
        "tigers-",
        "erforce-",
        "gc-",
    ] {
        assert!(
            decoded.iter().any(|name| name.starts_with(producer)),
            "no {producer} fixture decoded: {decoded:?}"
        );
    }
}
