//! Checked decoding: hand-assembled golden bytes decode to the expected frames in
//! metres on our clock, and bad packets (malformed, truncated, oversized, nonsensical)
//! are rejected, named and counted, never a panic.

use field::{Division, Field};
use ipc_types::{DetectionFrame, NO_COMMAND, RefereeCommand, RefereeSource, RefereeStage};
use proptest::prelude::*;
use prost::Message;
use ssl_proto::decode::{
    PacketCounts, PacketError, RefereeDecoder, VisionDecoder, referee_packet, vision_packet,
};
use ssl_proto::udp::MAX_DATAGRAM;

mod common;
use common::{
    GEOMETRY, RECEIVE_NS, REFEREE_PLACEMENT as REFEREE, VISION, VISION_BALL_X,
    VISION_BLUE_ORIENTATION, VISION_YELLOW_ID, boundaries, join,
};

fn field() -> Field {
    Field::new(Division::B.field())
}

fn close(a: f32, b: f32) -> bool {
    (a - b).abs() < 1e-6
}

fn with(bytes: &[u8], at: usize, value: &[u8]) -> Vec<u8> {
    let mut bytes = bytes.to_vec();
    bytes[at..at + value.len()].copy_from_slice(value);
    bytes
}

#[test]
fn golden_vision_packet_decodes_to_metres_on_our_clock() {
    let bytes = join(VISION);
    assert_eq!(bytes.len(), 132, "hand-counted length");
    let packet = vision_packet(&bytes, RECEIVE_NS, &field()).expect("valid packet");
    assert!(packet.geometry.is_none());
    let detections = packet.detections.expect("detections");
    assert_eq!(detections.camera_id, 1);
    assert_eq!(detections.header.camera_frame_id, 7);
    // receive - (t_sent - t_capture) = 10 s - 15.625 ms.
    assert_eq!(detections.header.capture_time_ns, RECEIVE_NS - 15_625_000);
    assert_eq!(
        (
            detections.header.sequence,
            detections.header.publish_time_ns
        ),
        (0, 0)
    );

    assert_eq!(detections.ball_count, 1);
    let ball = detections.balls[0];
    assert!(close(ball.position[0], 1.2345) && close(ball.position[1], -0.6));
    assert!(close(ball.height, 0.0215));
    assert_eq!(ball.confidence, 0.875);

    assert_eq!(detections.yellow_count, 1);
    let yellow = detections.yellow[0];
    assert_eq!(yellow.id, 5);
    assert!(close(yellow.position[0], -2.0) && close(yellow.position[1], 0.7505));
    assert_eq!((yellow.heading, yellow.no_heading), (-1.25, 0));
    assert_eq!(yellow.confidence, 1.0);

    assert_eq!(detections.blue_count, 1);
    let blue = detections.blue[0];
    assert_eq!(blue.id, 11);
    assert_eq!(blue.position, [3.0, -1.5]);
    assert!(close(blue.heading, 3.0) && blue.no_heading == 0);
    assert_eq!(blue.confidence, 0.5);
}

#[test]
fn golden_geometry_packet_decodes_to_metres() {
    let bytes = join(GEOMETRY);
    assert_eq!(bytes.len(), 137, "hand-counted length");
    let mut decoder = VisionDecoder::new(&field());
    let packet = decoder.decode(&bytes, RECEIVE_NS).expect("valid packet");
    assert!(packet.detections.is_none());
    let geometry = packet.geometry.expect("geometry");
    let size = geometry.field;
    assert_eq!(
        (size.field_length, size.field_width, size.goal_width),
        (9.0, 6.0, 1.0)
    );
    assert_eq!((size.goal_depth, size.boundary_width), (0.18, 0.3));
    assert_eq!(
        (size.defense_area_depth, size.defense_area_width),
        (1.0, 2.0)
    );
    assert_eq!((size.goal_height, size.ball_radius), (0.155, 0.0215));
    // Not in the packet: from the configured field.
    assert_eq!(size.center_circle_radius, 0.5);
    assert_eq!(size.robots_per_team, 6);

    let model = geometry.ball_model().expect("the packet's models");
    assert_eq!(
        (model.acc_slide, model.acc_roll, model.k_switch),
        (-3.0, -0.26, 0.625)
    );

    assert_eq!(geometry.camera_count, 1);
    let camera = geometry.cameras[0];
    assert_eq!(camera.camera_id, 0);
    assert_eq!(camera.focal_length_px, 800.0);
    assert_eq!(camera.principal_point_px, [640.0, 512.0]);
    assert_eq!(camera.rotation, [1.0, 0.0, 0.0, 0.0]);
    assert_eq!(camera.translation, [0.0, 0.0, 4.0]);
    assert_eq!(camera.position, [0.0, 0.0, 4.0]);
    assert_eq!((camera.image_width, camera.image_height), (1280, 1024));

    // The decoder's limits now follow the 300 mm boundary.
    let (x, y) = decoder.field().wall_extent();
    assert!(
        (x - 4.8).abs() < 1e-6 && (y - 3.3).abs() < 1e-6,
        "({x}, {y})"
    );
}

#[test]
fn golden_referee_packet_decodes_to_a_referee_frame() {
    let bytes = join(REFEREE);
    assert_eq!(bytes.len(), 101, "hand-counted length");
    let frame = referee_packet(&bytes, &field()).expect("valid packet");
    assert_eq!(frame.header, Default::default());
    assert_eq!(frame.packet_timestamp_us, 1_700_000_200_000_000);
    assert_eq!(frame.command_timestamp_us, 1_700_000_190_000_000);
    assert_eq!(frame.stage(), Some(RefereeStage::NormalSecondHalf));
    assert_eq!(frame.stage_time_left_us, 120_000_000, "sint64 zigzag");
    assert_eq!(frame.command(), Some(RefereeCommand::BallPlacementBlue));
    assert_eq!(frame.command_counter, 42);
    assert_eq!(frame.next_command, RefereeCommand::DirectFreeBlue as u32);
    assert_eq!(frame.action_time_remaining_us, 25_000_000);
    assert_eq!(frame.designated_position, [1.5, -0.25]);
    assert_eq!(frame.has_designated_position, 1);
    assert_eq!(frame.blue_team_on_positive_half, 1);
    assert_eq!(frame.source, RefereeSource::Network as u32);

    let yellow = frame.yellow;
    assert_eq!(
        (yellow.score, yellow.red_cards, yellow.yellow_cards),
        (1, 0, 2)
    );
    assert_eq!((yellow.timeouts, yellow.timeout_time_us), (3, 300_000_000));
    assert_eq!((yellow.goalkeeper, yellow.foul_counter), (2, 4));
    assert_eq!(yellow.max_allowed_bots, 5);
    assert_eq!(yellow.can_place_ball, 1, "absent: allowed");
    let blue = frame.blue;
    assert_eq!((blue.score, blue.red_cards, blue.timeouts), (0, 1, 4));
    assert_eq!((blue.goalkeeper, blue.ball_placement_failures), (7, 1));
    assert_eq!((blue.can_place_ball, blue.max_allowed_bots), (0, 6));

    // Without next_command (field 12) the frame says so.
    let chunks: Vec<&[u8]> = REFEREE
        .iter()
        .copied()
        .filter(|chunk| chunk[0] != 0x60)
        .collect();
    let frame = referee_packet(&join(&chunks), &field()).expect("valid packet");
    assert_eq!(frame.next_command, NO_COMMAND);
}

/// A broken packet: what is wrong, its bytes, and whether an error is the one expected.
type Broken = (&'static str, Vec<u8>, fn(&PacketError) -> bool);

/// Vision packets whose frame-wide values are each broken in one known way: rejected.
fn bad_vision_packets() -> Vec<Broken> {
    let good = join(VISION);
    let mut t_swapped = good.clone();
    t_swapped[6..14].copy_from_slice(&good[15..23]);
    t_swapped[15..23].copy_from_slice(&(1_700_000_099.0f64).to_le_bytes());
    vec![
        (
            "camera 8",
            with(&good, 24, &[8]),
            |e| matches!(e, PacketError::OutOfRange { field, .. } if field == "detection.camera_id"),
        ),
        (
            "t_sent a second before t_capture",
            t_swapped,
            |e| matches!(e, PacketError::OutOfRange { field, .. } if field.contains("t_sent")),
        ),
        ("empty datagram", Vec::new(), |e| {
            matches!(e, PacketError::Missing { .. })
        }),
        (
            "oversized",
            vec![0; MAX_DATAGRAM + 1],
            |e| matches!(e, PacketError::Oversized { bytes } if *bytes == MAX_DATAGRAM + 1),
        ),
        ("cut inside t_sent", good[..20].to_vec(), |e| {
            matches!(e, PacketError::Malformed { .. })
        }),
    ]
}

/// A packet with one bad ball or robot: what is wrong, its bytes, whether the drop is
/// the one expected, and the (balls, yellow, blue) kept.
type BadEntity = (
    &'static str,
    Vec<u8>,
    fn(&PacketError) -> bool,
    (u32, u32, u32),
);

/// The golden vision packet (a ball, yellow 5, blue 11) with one entity broken.
fn bad_entities() -> Vec<BadEntity> {
    let good = join(VISION);
    let nan = f32::NAN.to_le_bytes();
    let far = 1e6f32.to_le_bytes();
    vec![
        (
            "NaN ball x",
            with(&good, VISION_BALL_X, &nan),
            |e| matches!(e, PacketError::NotFinite { field } if field == "detection.balls[0].x"),
            (0, 1, 1),
        ),
        (
            "infinite orientation",
            with(&good, VISION_BLUE_ORIENTATION, &f32::INFINITY.to_le_bytes()),
            |e| matches!(e, PacketError::NotFinite { field } if field == "detection.robots_blue[0].orientation"),
            (1, 1, 0),
        ),
        (
            "robot id 16",
            with(&good, VISION_YELLOW_ID, &[16]),
            |e| matches!(e, PacketError::OutOfRange { field, .. } if field == "detection.robots_yellow[0].robot_id"),
            (1, 0, 1),
        ),
        (
            "ball 1 km away",
            with(&good, VISION_BALL_X, &far),
            |e| matches!(e, PacketError::OutOfRange { field, .. } if field == "detection.balls[0].x"),
            (0, 1, 1),
        ),
        (
            "confidence 2",
            with(&good, 28, &2f32.to_le_bytes()),
            |e| matches!(e, PacketError::OutOfRange { field, .. } if field == "detection.balls[0].confidence"),
            (0, 1, 1),
        ),
    ]
}

#[test]
fn the_golden_offsets_point_where_they_say() {
    let good = join(VISION);
    assert_eq!(good[VISION_BALL_X - 1], 3 << 3 | 5, "ball x tag");
    assert_eq!(good[VISION_YELLOW_ID - 1], 2 << 3, "robot_id tag");
    assert_eq!(good[VISION_YELLOW_ID], 5);
    assert_eq!(
        good[VISION_BLUE_ORIENTATION - 1],
        5 << 3 | 5,
        "orientation tag"
    );
    assert_eq!(good[23], 4 << 3, "camera_id tag");
    assert_eq!(good[27], 1 << 3 | 5, "ball confidence tag");
    assert_eq!(good[25], 5 << 3 | 2, "balls tag");
}

#[test]
fn broken_vision_packets_are_rejected_naming_the_problem() {
    let mut decoder = VisionDecoder::new(&field());
    let bad = bad_vision_packets();
    for (what, bytes, expected) in &bad {
        let error = decoder
            .decode(bytes, RECEIVE_NS)
            .expect_err(&format!("{what} accepted"));
        assert!(expected(&error), "{what}: {error}");
    }
    // A receive time earlier than vision's delay cannot be converted.
    let error = decoder
        .decode(&join(VISION), 1_000)
        .expect_err("receive time before the delay");
    assert!(error.to_string().contains("receive_time_ns"), "{error}");
    decoder.decode(&join(VISION), RECEIVE_NS).expect("good");
    assert_eq!(
        decoder.counts(),
        PacketCounts {
            accepted: 1,
            rejected: bad.len() as u64 + 1,
            dropped: 0,
        }
    );
}

#[test]
fn one_bad_entity_is_dropped_naming_the_problem_and_the_rest_is_kept() {
    let mut decoder = VisionDecoder::new(&field());
    let bad = bad_entities();
    for (what, bytes, expected, (balls, yellow, blue)) in &bad {
        let packet = decoder
            .decode(bytes, RECEIVE_NS)
            .unwrap_or_else(|e| panic!("{what}: the whole packet was rejected: {e}"));
        assert_eq!(packet.dropped.len(), 1, "{what}: {:?}", packet.dropped);
        assert!(
            expected(&packet.dropped[0]),
            "{what}: {}",
            packet.dropped[0]
        );
        let frame = packet.detections.expect("detections");
        assert_eq!(
            (frame.ball_count, frame.yellow_count, frame.blue_count),
            (*balls, *yellow, *blue),
            "{what}"
        );
        assert_sane(&frame, &field());
    }
    assert_eq!(
        decoder.counts(),
        PacketCounts {
            accepted: bad.len() as u64,
            rejected: 0,
            dropped: bad.len() as u64,
        }
    );
    // Counted by reason, without the entity's index or value.
    let reasons = decoder.dropped();
    assert_eq!(
        reasons.get("detection.balls[*].x is not a finite number"),
        Some(&1)
    );
    assert_eq!(
        reasons.get("detection.balls[*].x mm lies far outside the field"),
        Some(&1),
        "{reasons:?}"
    );
    assert_eq!(reasons.values().sum::<u64>(), bad.len() as u64);
}

#[test]
fn a_robot_at_two_pi_keeps_its_heading_and_the_frame() {
    // [0, 2π) producers: an f32 2π is 6.2831855, above τ in f64; 4 rad is -2.28 rad.
    let good = join(VISION);
    for (orientation, expected) in [
        (std::f32::consts::TAU, 0.0),
        (4.0, 4.0 - std::f64::consts::TAU),
        (-7.0, -7.0 + std::f64::consts::TAU),
    ] {
        let bytes = with(&good, VISION_BLUE_ORIENTATION, &orientation.to_le_bytes());
        let packet = vision_packet(&bytes, RECEIVE_NS, &field()).expect("a legal angle");
        assert!(packet.dropped.is_empty(), "{:?}", packet.dropped);
        let frame = packet.detections.expect("detections");
        assert_eq!(
            (frame.ball_count, frame.yellow_count, frame.blue_count),
            (1, 1, 1)
        );
        let heading = f64::from(frame.blue[0].heading);
        assert!(
            (heading - expected).abs() < 1e-6,
            "{orientation}: {heading}"
        );
        assert!(heading > -std::f64::consts::PI && heading <= std::f64::consts::PI);
    }
}

#[test]
fn more_balls_than_slots_keep_the_most_confident() {
    let good = join(VISION);
    // The golden ball (confidence 0.875) eight more times, the copies at 0.5 but the
    // fourth at 0.9: that one and seven others are kept.
    let ball = &good[25..25 + 34];
    let mut more = Vec::new();
    for n in 0..8 {
        let mut copy = ball.to_vec();
        let confidence: f32 = if n == 3 { 0.9 } else { 0.5 };
        copy[3..7].copy_from_slice(&confidence.to_le_bytes());
        more.extend_from_slice(&copy);
    }
    let mut nine_balls = good.clone();
    nine_balls.splice(25 + 34..25 + 34, more);
    // The detection's length (129) grows by 8 * 34 = 272 -> 401 = varint 0x91 0x03.
    nine_balls[1] = 0x91;
    nine_balls[2] = 0x03;
    let packet = vision_packet(&nine_balls, RECEIVE_NS, &field()).expect("nine balls");
    assert!(
        matches!(
            packet.dropped[..],
            [PacketError::TooMany {
                what: "balls",
                count: 9,
                max: 8
            }]
        ),
        "{:?}",
        packet.dropped
    );
    let frame = packet.detections.expect("detections");
    assert_eq!(frame.ball_count, 8);
    let confidences: Vec<f32> = frame.balls.iter().map(|b| b.confidence).collect();
    assert_eq!(confidences[..2], [0.9, 0.875], "{confidences:?}");
    assert_eq!(confidences.iter().filter(|&&c| c == 0.5).count(), 6);
}

#[test]
fn broken_geometry_is_rejected_naming_the_problem() {
    let good = join(GEOMETRY);
    // field_length (3 bytes at 5) = 0.
    let mut empty_field = good.clone();
    empty_field.splice(5..8, [0x08, 0x00]);
    empty_field[1] -= 1;
    empty_field[4] -= 1;
    let error = vision_packet(&empty_field, RECEIVE_NS, &field()).expect_err("zero length");
    assert!(error.to_string().contains("field_length"), "{error}");
    // acc_slide = +3000 mm/s².
    let at = good.len() - 27 + 1;
    let positive = with(&good, at, &3000f64.to_le_bytes());
    let error = vision_packet(&positive, RECEIVE_NS, &field()).expect_err("positive deceleration");
    assert!(error.to_string().contains("acc_slide"), "{error}");
}

#[test]
fn broken_referee_packets_are_rejected_naming_the_problem() {
    let mut decoder = RefereeDecoder::new(&field());
    let stage_99: Vec<&[u8]> = REFEREE
        .iter()
        .map(|chunk| {
            if chunk[0] == 0x10 {
                &[0x10, 99][..]
            } else {
                chunk
            }
        })
        .collect();
    let error = decoder.decode(&join(&stage_99)).expect_err("stage 99");
    assert_eq!(
        error,
        PacketError::Unknown {
            field: "stage",
            value: 99
        }
    );
    // Yellow's goalkeeper (8) = 16.
    let mut keeper = join(REFEREE);
    let at = keeper
        .windows(2)
        .position(|w| w == [0x40, 0x02])
        .expect("goalkeeper field");
    keeper[at + 1] = 16;
    let error = decoder.decode(&keeper).expect_err("goalkeeper 16");
    assert!(error.to_string().contains("yellow.goalkeeper"), "{error}");
    // designated_position.x = NaN.
    let mut nan = join(REFEREE);
    let at = nan
        .windows(2)
        .position(|w| w == [0x4A, 0x0A])
        .expect("designated position");
    nan[at + 3..at + 7].copy_from_slice(&f32::NAN.to_le_bytes());
    let error = decoder.decode(&nan).expect_err("NaN position");
    assert!(
        error.to_string().contains("designated_position.x"),
        "{error}"
    );
    assert_eq!(
        decoder.decode(&[]).expect_err("empty"),
        PacketError::Missing {
            field: "packet_timestamp"
        }
    );
    assert!(matches!(
        decoder.decode(&vec![0; MAX_DATAGRAM + 1]),
        Err(PacketError::Oversized { .. })
    ));
    // Every cut inside a field is malformed.
    let bytes = join(REFEREE);
    let whole = boundaries(REFEREE);
    let mut cuts = 0;
    for cut in (1..bytes.len()).filter(|cut| !whole.contains(cut)) {
        assert!(
            matches!(
                decoder.decode(&bytes[..cut]),
                Err(PacketError::Malformed { .. })
            ),
            "cut at {cut} accepted"
        );
        cuts += 1;
    }
    decoder.decode(&bytes).expect("good");
    assert_eq!(
        decoder.counts(),
        PacketCounts {
            accepted: 1,
            rejected: 5 + cuts,
            dropped: 0,
        }
    );
}

/// One edit of a valid packet.
#[derive(Clone, Debug)]
enum Mutation {
    Flip { at: usize, bit: u8 },
    Set { at: usize, value: u8 },
    Insert { at: usize, value: u8 },
    Remove { at: usize },
    Truncate { at: usize },
}

impl Mutation {
    fn apply(&self, bytes: &mut Vec<u8>) {
        let index = |at: usize, len: usize| if len == 0 { 0 } else { at % len };
        match *self {
            Self::Flip { at, bit } if !bytes.is_empty() => {
                let i = index(at, bytes.len());
                bytes[i] ^= 1 << (bit % 8);
            }
            Self::Set { at, value } if !bytes.is_empty() => {
                let i = index(at, bytes.len());
                bytes[i] = value;
            }
            Self::Insert { at, value } => bytes.insert(index(at, bytes.len() + 1), value),
            Self::Remove { at } if !bytes.is_empty() => {
                bytes.remove(index(at, bytes.len()));
            }
            Self::Truncate { at } => bytes.truncate(index(at, bytes.len() + 1)),
            _ => {}
        }
    }
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(at, bit)| Mutation::Flip { at, bit }),
        (any::<usize>(), any::<u8>()).prop_map(|(at, value)| Mutation::Set { at, value }),
        (any::<usize>(), any::<u8>()).prop_map(|(at, value)| Mutation::Insert { at, value }),
        any::<usize>().prop_map(|at| Mutation::Remove { at }),
        any::<usize>().prop_map(|at| Mutation::Truncate { at }),
    ]
}

/// A packet known to be invalid: a NaN or infinity in a float the decoder uses, an id
/// of 16 or more, or a cut inside the detection.
fn known_bad() -> impl Strategy<Value = Vec<u8>> {
    let good = join(VISION);
    let floats = [
        VISION_BALL_X,
        VISION_BALL_X + 5,
        VISION_BLUE_ORIENTATION,
        28,
    ];
    let poison = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY];
    let (a, b, c) = (good.clone(), good.clone(), good.clone());
    prop_oneof![
        (0..floats.len(), 0..poison.len()).prop_map(move |(f, p)| with(
            &a,
            floats[f],
            &poison[p].to_le_bytes()
        )),
        (16u8..128).prop_map(move |id| with(&b, VISION_YELLOW_ID, &[id])),
        (1..c.len()).prop_map(move |cut| c[..cut].to_vec()),
    ]
}

/// Whatever the decoder accepts is sane: finite, ids in range, on the field.
fn assert_sane(detections: &DetectionFrame, field: &Field) {
    let (x, y) = field.wall_extent();
    let on_field =
        |[px, py]: [f32; 2]| f64::from(px).abs() <= x + 1.0 && f64::from(py).abs() <= y + 1.0;
    let balls = &detections.balls[..detections.ball_count as usize];
    for ball in balls {
        assert!(on_field(ball.position) && ball.height.is_finite());
        assert!((0.0..=1.0).contains(&ball.confidence));
    }
    let yellow = &detections.yellow[..detections.yellow_count as usize];
    let blue = &detections.blue[..detections.blue_count as usize];
    for robot in yellow.iter().chain(blue) {
        assert!(robot.id < 16 && on_field(robot.position));
        assert!(robot.heading.is_finite());
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn random_bytes_never_panic_and_every_error_is_counted(
        datagrams in prop::collection::vec(prop::collection::vec(any::<u8>(), 0..400), 1..16),
        receive_ns in any::<u64>(),
    ) {
        let mut vision = VisionDecoder::new(&field());
        let mut referee = RefereeDecoder::new(&field());
        let (mut vision_errors, mut referee_errors) = (0, 0);
        for bytes in &datagrams {
            match vision.decode(bytes, receive_ns) {
                Ok(packet) => {
                    if let Some(detections) = &packet.detections {
                        assert_sane(detections, &field());
                    }
                }
                Err(_) => vision_errors += 1,
            }
            referee_errors += u64::from(referee.decode(bytes).is_err());
        }
        let n = datagrams.len() as u64;
        prop_assert_eq!(vision.counts().rejected, vision_errors);
        prop_assert_eq!(vision.counts().accepted, n - vision_errors);
        prop_assert_eq!(referee.counts().rejected, referee_errors);
        prop_assert_eq!(referee.counts().accepted, n - referee_errors);
    }

    #[test]
    fn mutated_packets_never_panic_and_known_bad_ones_are_never_taken(
        edits in prop::collection::vec(prop::collection::vec(mutation(), 1..4), 1..12),
        bad in prop::collection::vec(known_bad(), 1..8),
    ) {
        let mut vision = VisionDecoder::new(&field());
        let mut referee = RefereeDecoder::new(&field());
        let mut vision_errors = 0;
        let mut referee_errors = 0;
        for (i, edit) in edits.iter().enumerate() {
            let source = if i % 2 == 0 { VISION } else { GEOMETRY };
            let mut bytes = join(source);
            let mut referee_bytes = join(REFEREE);
            for mutation in edit {
                mutation.apply(&mut bytes);
                mutation.apply(&mut referee_bytes);
            }
            let limits = vision.field().clone();
            match vision.decode(&bytes, RECEIVE_NS) {
                Ok(packet) => {
                    if let Some(detections) = &packet.detections {
                        assert_sane(detections, &limits);
                    }
                }
                Err(_) => vision_errors += 1,
            }
            referee_errors += u64::from(referee.decode(&referee_bytes).is_err());
        }
        // A known bad packet is rejected, or its bad entity is dropped: never taken.
        let mut bad_rejected = 0;
        for bytes in &bad {
            let limits = vision.field().clone();
            match vision.decode(bytes, RECEIVE_NS) {
                Err(_) => bad_rejected += 1,
                Ok(packet) => {
                    prop_assert!(!packet.dropped.is_empty(), "known bad accepted");
                    if let Some(detections) = &packet.detections {
                        assert_sane(detections, &limits);
                    }
                }
            }
        }
        prop_assert_eq!(vision.counts().rejected, vision_errors + bad_rejected);
        prop_assert_eq!(
            vision.counts().accepted + vision.counts().rejected,
            (edits.len() + bad.len()) as u64
        );
        prop_assert_eq!(referee.counts().rejected, referee_errors);
    }
}

#[test]
fn geometry_without_models_carries_no_ball_model() {
    // The golden geometry without its last field, `models` (tag, length, 29 bytes):
    // older ssl-vision and several simulators leave it out.
    let good = join(GEOMETRY);
    assert_eq!(good[good.len() - 31], 3 << 3 | 2, "models tag");
    let mut bytes = vec![0x12, 134 - 31];
    bytes.extend_from_slice(&good[3..good.len() - 31]);
    let packet = vision_packet(&bytes, RECEIVE_NS, &field()).expect("models are optional");
    let geometry = packet.geometry.expect("geometry");
    assert!(geometry.ball_model().is_none());
    assert_eq!(geometry.field.field_length, 9.0);
}

#[test]
fn a_penalty_area_only_drawn_in_the_lines_is_read_off_them() {
    use ssl_proto::Message;
    use ssl_proto::vision::SslWrapperPacket;
    let mut geometry: ipc_types::GeometryFrame = bytemuck::Zeroable::zeroed();
    geometry.field = Division::A.field();
    let mut wire = ssl_proto::encode::geometry_data(&geometry);
    wire.field.penalty_area_depth = None;
    wire.field.penalty_area_width = None;
    let decoded = |wire: &ssl_proto::vision::SslGeometryData| {
        let bytes = SslWrapperPacket {
            detection: None,
            geometry: Some(wire.clone()),
        }
        .encode_to_vec();
        // The decoder's own field is Division B: 1 m deep, 2 m wide.
        let size = vision_packet(&bytes, RECEIVE_NS, &field())
            .expect("geometry")
            .geometry
            .expect("geometry")
            .field;
        (size.defense_area_depth, size.defense_area_width)
    };
    assert_eq!(decoded(&wire), (1.8, 3.6), "by the lines' types");
    for line in &mut wire.field.field_lines {
        line.r#type = None;
    }
    assert_eq!(decoded(&wire), (1.8, 3.6), "by ssl-vision's names");
    wire.field
        .field_lines
        .retain(|line| !line.name.contains("PenaltyStretch"));
    assert_eq!(
        decoded(&wire),
        (1.0, 2.0),
        "not drawn: the configured field's"
    );
}

#[test]
fn grsims_simulated_clock_is_a_clock() {
    // grSim stamps t_capture = t_sent with its simulated time, -1 s in its first frame
    // (src/sslworld.cpp); only the difference is used.
    let mut bytes = join(VISION);
    bytes[6..14].copy_from_slice(&(-1.0f64).to_le_bytes());
    bytes[15..23].copy_from_slice(&(-1.0f64).to_le_bytes());
    let packet = vision_packet(&bytes, RECEIVE_NS, &field()).expect("grSim's first frame");
    let frame = packet.detections.expect("detections");
    assert_eq!(frame.header.capture_time_ns, RECEIVE_NS);
    let nan = with(&bytes, 6, &f64::NAN.to_le_bytes());
    let error = vision_packet(&nan, RECEIVE_NS, &field()).expect_err("NaN time");
    assert!(error.to_string().contains("detection.t_capture"), "{error}");
}

#[test]
fn the_first_game_controller_heard_is_the_only_one_taken() {
    use std::net::SocketAddr;
    let mut decoder = RefereeDecoder::new(&field());
    let here: SocketAddr = "127.0.0.1:40000".parse().expect("address");
    let there: SocketAddr = "127.0.0.2:40000".parse().expect("address");
    let bytes = join(REFEREE);
    decoder
        .decode_from(&bytes, here, RECEIVE_NS)
        .expect("the first controller");
    decoder
        .decode_from(&bytes, here, RECEIVE_NS)
        .expect("the same controller");
    let error = decoder
        .decode_from(&bytes, there, RECEIVE_NS)
        .expect_err("another address");
    assert!(
        matches!(error, PacketError::ForeignSource { .. }),
        "{error}"
    );
    assert!(error.to_string().contains("127.0.0.2"), "{error}");
    // Another controller on the same machine: told apart by its source_identifier
    // (field 18, "B").
    let mut other = bytes.clone();
    other.extend_from_slice(&[0x92, 0x01, 0x01, b'B']);
    let error = decoder
        .decode_from(&other, here, RECEIVE_NS)
        .expect_err("another identifier");
    assert!(error.to_string().contains("\"B\""), "{error}");
    // A bad packet takes no lock.
    let mut fresh = RefereeDecoder::new(&field());
    assert!(fresh.decode_from(&[], there, RECEIVE_NS).is_err());
    fresh
        .decode_from(&bytes, here, RECEIVE_NS)
        .expect("the first good one is taken");
    assert_eq!(
        decoder.counts(),
        PacketCounts {
            accepted: 2,
            rejected: 2,
            dropped: 0,
        }
    );
}

fn tracked(uuid: &str, robots: Vec<ssl_proto::tracked::TrackedRobot>) -> Vec<u8> {
    use ssl_proto::Message;
    use ssl_proto::tracked::{TrackedFrame, TrackerWrapperPacket};
    TrackerWrapperPacket {
        uuid: uuid.to_owned(),
        source_name: None,
        tracked_frame: Some(TrackedFrame {
            frame_number: 5,
            timestamp: 1.0,
            balls: Vec::new(),
            robots,
            kicked_ball: None,
            capabilities: Vec::new(),
        }),
    }
    .encode_to_vec()
}

fn tracked_robot(id: u32, x: f32, orientation: f32) -> ssl_proto::tracked::TrackedRobot {
    use ssl_proto::tracked::{RobotId, Team, TrackedRobot, Vector2};
    TrackedRobot {
        robot_id: RobotId {
            id: Some(id),
            team: Some(Team::Blue as i32),
        },
        pos: Vector2 { x, y: 0.0 },
        orientation,
        vel: None,
        vel_angular: None,
        visibility: None,
    }
}

#[test]
fn a_bad_tracked_robot_is_dropped_and_the_rest_kept() {
    use ssl_proto::decode::tracked_packet;
    let bytes = tracked(
        "a",
        vec![
            tracked_robot(1, 1.0, 6.2831855),
            tracked_robot(2, f32::NAN, 0.0),
            tracked_robot(16, 0.0, 0.0),
        ],
    );
    let world = tracked_packet(&bytes, &field()).expect("decodes");
    assert_eq!(world.blue[1].valid, 1);
    assert!(
        world.blue[1].heading.abs() < 1e-6,
        "{}",
        world.blue[1].heading
    );
    assert_eq!(world.blue[1].position, [1.0, 0.0]);
    assert_eq!(world.dropped.len(), 2, "{:?}", world.dropped);
    assert!(world.dropped[0].to_string().contains("robots[1].pos.x"));
    assert!(
        world.dropped[1]
            .to_string()
            .contains("robots[2].robot_id.id")
    );
    assert!(world.ball.is_none());
}

#[test]
fn one_tracker_is_taken_until_it_falls_silent() {
    use ssl_proto::decode::{SOURCE_SILENCE_NS, TrackedDecoder};
    let mut decoder = TrackedDecoder::new(&field(), None);
    let (a, b) = (tracked("a", Vec::new()), tracked("b", Vec::new()));
    decoder.decode(&a, 1_000).expect("the first heard");
    let error = decoder.decode(&b, 2_000).expect_err("another tracker");
    assert!(
        matches!(error, PacketError::ForeignSource { .. }),
        "{error}"
    );
    decoder.decode(&a, 3_000).expect("the one taken");
    // Silent for a second: the other one is taken (a tracker restarted under a new id).
    decoder
        .decode(&b, 3_000 + SOURCE_SILENCE_NS)
        .expect("the silent one gave way");
    assert!(decoder.decode(&a, 3_001 + SOURCE_SILENCE_NS).is_err());
    // A named tracker is the only one, however long the others wait.
    let mut named = TrackedDecoder::new(&field(), Some("b".to_owned()));
    assert!(named.decode(&a, 0).is_err());
    assert!(named.decode(&a, 10 * SOURCE_SILENCE_NS).is_err());
    named
        .decode(&b, 10 * SOURCE_SILENCE_NS)
        .expect("the named one");
}

/// The golden packet from `camera` with `t_capture_camera` set, and geometry if asked.
fn from_camera_at(camera: u32, t_capture_camera: f64, with_geometry: bool) -> Vec<u8> {
    use ssl_proto::Message;
    use ssl_proto::vision::SslWrapperPacket;
    let mut packet = SslWrapperPacket::decode(join(VISION).as_slice()).expect("golden");
    let detection = packet.detection.as_mut().expect("golden detection");
    detection.camera_id = camera;
    detection.t_capture_camera = Some(t_capture_camera);
    if with_geometry {
        let geometry = SslWrapperPacket::decode(join(GEOMETRY).as_slice()).expect("golden");
        packet.geometry = geometry.geometry;
    }
    packet.encode_to_vec()
}

#[test]
fn detections_are_taken_in_their_cameras_capture_order() {
    let mut decoder = VisionDecoder::new(&field());
    let taken = |decoder: &mut VisionDecoder, camera, t, geometry| {
        decoder
            .decode(&from_camera_at(camera, t, geometry), RECEIVE_NS)
            .map(|packet| (packet.detections.is_some(), packet.geometry.is_some()))
    };
    assert_eq!(taken(&mut decoder, 0, 100.0, false), Ok((true, false)));
    assert_eq!(taken(&mut decoder, 0, 100.1, false), Ok((true, false)));
    // Overtaken on the network: older than camera 0's latest, and a duplicate.
    for t in [100.05, 100.1] {
        let error = taken(&mut decoder, 0, t, false).expect_err("out of order");
        assert!(
            matches!(error, PacketError::OutOfOrder { camera: 0, latest_s, .. } if latest_s == 100.1),
            "{error}"
        );
        assert!(
            error
                .to_string()
                .contains("of camera 0 is not after 100.1 s"),
            "{error}"
        );
    }
    // Each camera has its own clock.
    assert_eq!(taken(&mut decoder, 1, 5.0, false), Ok((true, false)));
    // With geometry, the geometry is kept and the old detections dropped.
    assert_eq!(taken(&mut decoder, 0, 100.0, true), Ok((false, true)));
    assert_eq!(decoder.counts().dropped, 1);
    assert!(
        decoder
            .dropped()
            .keys()
            .any(|reason| reason.contains("t_capture_camera")),
        "{:?}",
        decoder.dropped()
    );
    // A second or more back: the camera restarted, and its new clock is taken.
    assert_eq!(taken(&mut decoder, 0, 3.0, false), Ok((true, false)));
    assert_eq!(taken(&mut decoder, 0, 3.1, false), Ok((true, false)));
    let nan = decoder.decode(&from_camera_at(0, f64::NAN, false), RECEIVE_NS);
    assert!(
        matches!(&nan, Err(PacketError::NotFinite { field }) if field == "detection.t_capture_camera"),
        "{nan:?}"
    );
}

/// Game events come as lines: the type in words and the team of the event's message.
/// The bytes follow ssl-game-controller's `proto/state/ssl_gc_game_event.proto`
/// (commit 671c2937): `too_many_robots` is oneof field 38 with `by_team` (1) = BLUE
/// (2), and `type` (40) = TOO_MANY_ROBOTS (38); `no_progress_in_game` (2) starts with
/// a location, not a team; a type newer than this crate is named by its number; bytes
/// that are no message are named as such, and the rest of the packet is kept.
#[test]
fn game_events_are_lines_naming_the_event_and_its_team() {
    let too_many = vec![0xB2, 0x02, 0x02, 0x08, 0x02, 0xC0, 0x02, 0x26];
    // location (1) = {x (1) = 1.0f}, then type (40) = NO_PROGRESS_IN_GAME (2).
    let no_progress = vec![
        0x12, 0x07, 0x0A, 0x05, 0x0D, 0x00, 0x00, 0x80, 0x3F, 0xC0, 0x02, 0x02,
    ];
    let newer = vec![0xC0, 0x02, 0x63];
    let garbage = vec![0xFF];
    let mut referee =
        ssl_proto::referee::Referee::decode(join(REFEREE).as_slice()).expect("golden");
    referee.game_events = vec![
        too_many,
        no_progress,
        newer,
        garbage,
        vec![0xC0, 0x02, 0x08],
    ];
    let frame = referee_packet(&referee.encode_to_vec(), &field()).expect("kept");
    assert_eq!(frame.game_event_count, 5);
    // The newest four are carried.
    let lines: Vec<&str> = frame.game_event_lines().collect();
    assert_eq!(
        lines,
        [
            "No progress in game",
            "Game event 99",
            "Unreadable game event (1 bytes)",
            "Goal"
        ]
    );
    referee.game_events.truncate(1);
    let frame = referee_packet(&referee.encode_to_vec(), &field()).expect("kept");
    assert_eq!(
        frame.game_event_lines().collect::<Vec<_>>(),
        ["Too many robots (blue)"]
    );
}

#[test]
fn a_second_vision_sender_is_foreign_until_the_first_falls_silent() {
    let mut decoder = VisionDecoder::new(&field());
    let producer: std::net::SocketAddr = "127.0.0.1:40000".parse().expect("address");
    let flood: std::net::SocketAddr = "127.0.0.1:40001".parse().expect("address");
    // Garbage takes nobody.
    let error = decoder
        .decode_from(b"\xff\xff\xff", flood, RECEIVE_NS)
        .expect_err("garbage");
    assert!(
        !matches!(error, PacketError::ForeignSource { .. }),
        "{error}"
    );
    decoder
        .decode_from(&join(VISION), producer, RECEIVE_NS)
        .expect("the first producer is taken");
    // Anything else from another sender is refused before it is decoded.
    for bytes in [join(VISION), b"\xff\xff\xff".to_vec()] {
        let error = decoder
            .decode_from(&bytes, flood, RECEIVE_NS + 1)
            .expect_err("a foreign sender");
        assert!(
            matches!(error, PacketError::ForeignSource { .. })
                && error.to_string().contains("127.0.0.1:40000"),
            "{error}"
        );
    }
    // The producer silent for a second: another sender may be taken.
    let later = RECEIVE_NS + ssl_proto::decode::SOURCE_SILENCE_NS + 1;
    let error = decoder
        .decode_from(b"\xff\xff\xff", flood, later)
        .expect_err("garbage");
    assert!(
        !matches!(error, PacketError::ForeignSource { .. }),
        "{error}"
    );
}

#[test]
fn altered_referee_copies_from_another_port_never_steer_the_match() {
    let mut decoder = RefereeDecoder::new(&field());
    let controller: std::net::SocketAddr = "127.0.0.1:40000".parse().expect("address");
    let flood: std::net::SocketAddr = "127.0.0.1:40001".parse().expect("address");
    let bytes = join(REFEREE);
    decoder
        .decode_from(&bytes, controller, RECEIVE_NS)
        .expect("the controller");
    // A copy with the same source_identifier from the same machine, another socket.
    let error = decoder
        .decode_from(&bytes, flood, RECEIVE_NS + 1)
        .expect_err("another port");
    assert!(
        matches!(error, PacketError::ForeignSource { .. })
            && error.to_string().contains("127.0.0.1:40000"),
        "{error}"
    );
    // A restarted controller (a new port) is taken once the old one fell silent.
    let later = RECEIVE_NS + ssl_proto::decode::SOURCE_SILENCE_NS + 1;
    decoder
        .decode_from(&bytes, flood, later)
        .expect("the old controller is silent");
}
