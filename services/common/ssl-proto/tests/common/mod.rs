//! Hand-assembled messages shared by the tests.
//!
//! Each packet was assembled byte by byte from the field numbers and wire types of the
//! league's `.proto` files (`proto/`, after the league's protocol description: tag =
//! field_number << 3 | wire_type; 0 varint, 1 fixed64 (doubles), 2 length-delimited
//! (messages, strings), 5 fixed32 (floats); little-endian). Each constant is the list
//! of the message's top-level fields, in tag order, so a test can tell cuts between
//! fields from cuts inside one.

#![allow(dead_code)]

/// Concatenates a message's fields.
pub fn join(chunks: &[&[u8]]) -> Vec<u8> {
    chunks.concat()
}

/// Offsets at which a cut leaves whole top-level fields only.
pub fn boundaries(chunks: &[&[u8]]) -> Vec<usize> {
    let mut at = vec![0];
    for chunk in chunks {
        at.push(at.last().copied().unwrap_or(0) + chunk.len());
    }
    at
}

/// `SSL_WrapperPacket { detection: frame }` with one ball and one yellow
/// robot.
pub const WRAPPER: &[&[u8]] = &[&[
    0x0A, 0x5B, // detection (1, len) = 91 bytes:
    0x08, 0xAC, 0x02, //   frame_number (1, varint) = 300
    0x11, 0x00, 0x00, 0x20, 0x40, 0xFC, 0x54, 0xD9,
    0x41, //   t_capture (2, fixed64) = 1700000000.5
    0x19, 0x00, 0x00, 0x22, 0x40, 0xFC, 0x54, 0xD9,
    0x41, //   t_sent (3, fixed64) = 1700000000.53125
    0x20, 0x02, //   camera_id (4, varint) = 2
    0x2A, 0x1B, //   balls (5, len) = 27 bytes:
    0x0D, 0x00, 0x00, 0x40, 0x3F, //     confidence (1, fixed32) = 0.75
    0x10, 0x2A, //     area (2, varint) = 42
    0x1D, 0x00, 0x80, 0xBB, 0x44, //     x (3, fixed32) = 1500.0
    0x25, 0x00, 0x00, 0x7A, 0xC3, //     y (4, fixed32) = -250.0
    0x35, 0x00, 0x00, 0xA0, 0x43, //     pixel_x (6, fixed32) = 320.0
    0x3D, 0x00, 0x00, 0x70, 0x43, //     pixel_y (7, fixed32) = 240.0
    0x32, 0x25, //   robots_yellow (6, len) = 37 bytes:
    0x0D, 0x00, 0x00, 0x80, 0x3F, //     confidence (1, fixed32) = 1.0
    0x10, 0x03, //     robot_id (2, varint) = 3
    0x1D, 0x00, 0x00, 0x7A, 0xC4, //     x (3, fixed32) = -1000.0
    0x25, 0x00, 0x00, 0xFA, 0x43, //     y (4, fixed32) = 500.0
    0x2D, 0x00, 0x00, 0xC0, 0x3F, //     orientation (5, fixed32) = 1.5
    0x35, 0x00, 0x00, 0xC8, 0x42, //     pixel_x (6, fixed32) = 100.0
    0x3D, 0x00, 0x00, 0x48, 0x42, //     pixel_y (7, fixed32) = 50.0
    0x45, 0x00, 0x00, 0x16, 0x43, //     height (8, fixed32) = 150.0
]];

/// A `Referee` message with both teams.
pub const REFEREE: &[&[u8]] = &[
    // packet_timestamp (1, varint) = 1_700_000_000_000_000
    &[0x08, 0x80, 0x80, 0xF9, 0xC0, 0xC1, 0xC4, 0x82, 0x03],
    &[0x10, 0x01], // stage (2, varint) = NORMAL_FIRST_HALF
    // stage_time_left (3, varint, sint64 zigzag) = -5_000_000 -> 9_999_999
    &[0x18, 0xFF, 0xAC, 0xE2, 0x04],
    &[0x20, 0x09], // command (4, varint) = DIRECT_FREE_BLUE
    &[0x28, 0x07], // command_counter (5, varint) = 7
    // command_timestamp (6, varint) = 1_699_999_999_000_000
    &[0x30, 0xC0, 0xFB, 0xBB, 0xC0, 0xC1, 0xC4, 0x82, 0x03],
    &[
        0x3A, 0x24, // yellow (7, len) = 36 bytes:
        0x0A, 0x08, b'E', b'R', b'-', b'F', b'o', b'r', b'c',
        b'e', // name (1, len) = "ER-Force"
        0x10, 0x02, // score (2) = 2
        0x18, 0x00, // red_cards (3) = 0
        0x22, 0x04, 0x80, 0x95, 0xF5, 0x2A, // yellow_card_times (4, packed) = [90_000_000]
        0x28, 0x01, // yellow_cards (5) = 1
        0x30, 0x04, // timeouts (6) = 4
        0x38, 0x80, 0xC6, 0x86, 0x8F, 0x01, // timeout_time (7) = 300_000_000
        0x40, 0x01, // goalkeeper (8) = 1
        0x60, 0x01, // can_place_ball (12) = true
        0x68, 0x0B, // max_allowed_bots (13) = 11
    ],
    &[
        0x42, 0x21, // blue (8, len) = 33 bytes:
        0x0A, 0x0F, b'T', b'I', b'G', b'E', b'R', b's', b' ', b'M', b'a', b'n', b'n', b'h', b'e',
        b'i', b'm', // name (1, len) = "TIGERs Mannheim"
        0x10, 0x01, // score (2) = 1
        0x18, 0x00, // red_cards (3) = 0
        0x28, 0x00, // yellow_cards (5) = 0
        0x30, 0x03, // timeouts (6) = 3
        0x38, 0x80, 0xC6, 0x86, 0x8F, 0x01, // timeout_time (7) = 300_000_000
        0x40, 0x05, // goalkeeper (8) = 5
    ],
    &[0x50, 0x01],       // blue_team_on_positive_half (10, varint) = true
    &[0x60, 0x02],       // next_command (12, varint) = NORMAL_START
    &[0x98, 0x01, 0x01], // match_type (19 -> tag 152, varint) = GROUP_PHASE
];

/// A field 17 (game_event_proposals, not in this crate's schema) with 2 bytes.
pub const REFEREE_UNKNOWN_FIELD: &[u8] = &[0x8A, 0x01, 0x02, 0x08, 0x01];

/// `RobotControl` with one local-velocity command.
pub const ROBOT_CONTROL: &[&[u8]] = &[&[
    0x0A, 0x1A, // robot_commands (1, len) = 26 bytes:
    0x08, 0x03, //   id (1, varint) = 3
    0x12, 0x11, //   move_command (2, len) = 17 bytes:
    0x12, 0x0F, //     local_velocity (2, len) = 15 bytes:
    0x0D, 0x00, 0x00, 0xC0, 0x3F, //       forward (1, fixed32) = 1.5
    0x15, 0x00, 0x00, 0x00, 0xBF, //       left (2, fixed32) = -0.5
    0x1D, 0x00, 0x00, 0x40, 0x40, //       angular (3, fixed32) = 3.0
    0x2D, 0x00, 0x00, 0x7A, 0x44, //   dribbler_speed (5, fixed32) = 1000.0
]];

/// `grSim_Packet` with one robot command, numbered as grSim's own
/// `src/proto/grSim_Commands.proto` (github.com/RoboCup-SSL/grSim, master).
pub const GRSIM: &[&[u8]] = &[&[
    0x0A, 0x2C, // commands (1, len) = 44 bytes:
    0x09, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x29, 0x40, //   timestamp (1, fixed64) = 12.5
    0x10, 0x01, //   isteamyellow (2, varint) = true
    0x1A, 0x1F, //   robot_commands (3, len) = 31 bytes:
    0x08, 0x04, //     id (1, varint) = 4
    0x15, 0x00, 0x00, 0x80, 0x40, //     kickspeedx (2, fixed32) = 4.0
    0x1D, 0x00, 0x00, 0x00, 0x00, //     kickspeedz (3, fixed32) = 0.0
    0x25, 0x00, 0x00, 0x80, 0x3F, //     veltangent (4, fixed32) = 1.0
    0x2D, 0x00, 0x00, 0x00, 0xBF, //     velnormal (5, fixed32) = -0.5
    0x35, 0x00, 0x00, 0x00, 0x40, //     velangular (6, fixed32) = 2.0
    0x38, 0x01, //     spinner (7, varint) = true
    0x40, 0x00, //     wheelsspeed (8, varint) = false
]];

/// Receive time the golden vision packet is decoded at, ns.
pub const RECEIVE_NS: u64 = 10_000_000_000;

/// `SSL_WrapperPacket { detection }`: camera 1, a ball, yellow 5 and blue 11;
/// vision took t_sent - t_capture = 15.625 ms.
#[rustfmt::skip]
pub const VISION: &[&[u8]] = &[
    &[
        0x0A, 0x81, 0x01, // detection (1, len) = 129 bytes:
            0x08, 0x07, // frame_number (1, varint) = 7
            0x11, 0x00, 0x00, 0x10, 0x59, 0xFC, 0x54, 0xD9, 0x41, // t_capture (2, fixed64 double) = 1700000100.25
            0x19, 0x00, 0x00, 0x11, 0x59, 0xFC, 0x54, 0xD9, 0x41, // t_sent (3, fixed64 double) = 1700000100.265625
            0x20, 0x01, // camera_id (4, varint) = 1
            0x2A, 0x20, // balls (5, len) = 32 bytes:
                0x0D, 0x00, 0x00, 0x60, 0x3F, // confidence (1, fixed32 float) = 0.875
                0x10, 0x0C, // area (2, varint) = 12
                0x1D, 0x00, 0x50, 0x9A, 0x44, // x (3, fixed32 float) = 1234.5
                0x25, 0x00, 0x00, 0x16, 0xC4, // y (4, fixed32 float) = -600.0
                0x2D, 0x00, 0x00, 0xAC, 0x41, // z (5, fixed32 float) = 21.5
                0x35, 0x00, 0x00, 0xC8, 0x43, // pixel_x (6, fixed32 float) = 400.0
                0x3D, 0x00, 0x00, 0x96, 0x43, // pixel_y (7, fixed32 float) = 300.0
            0x32, 0x25, // robots_yellow (6, len) = 37 bytes:
                0x0D, 0x00, 0x00, 0x80, 0x3F, // confidence (1, fixed32 float) = 1.0
                0x10, 0x05, // robot_id (2, varint) = 5
                0x1D, 0x00, 0x00, 0xFA, 0xC4, // x (3, fixed32 float) = -2000.0
                0x25, 0x00, 0xA0, 0x3B, 0x44, // y (4, fixed32 float) = 750.5
                0x2D, 0x00, 0x00, 0xA0, 0xBF, // orientation (5, fixed32 float) = -1.25
                0x35, 0x00, 0x00, 0xC8, 0x42, // pixel_x (6, fixed32 float) = 100.0
                0x3D, 0x00, 0x00, 0x48, 0x43, // pixel_y (7, fixed32 float) = 200.0
                0x45, 0x00, 0x00, 0x16, 0x43, // height (8, fixed32 float) = 150.0
            0x3A, 0x20, // robots_blue (7, len) = 32 bytes:
                0x0D, 0x00, 0x00, 0x00, 0x3F, // confidence (1, fixed32 float) = 0.5
                0x10, 0x0B, // robot_id (2, varint) = 11
                0x1D, 0x00, 0x80, 0x3B, 0x45, // x (3, fixed32 float) = 3000.0
                0x25, 0x00, 0x80, 0xBB, 0xC4, // y (4, fixed32 float) = -1500.0
                0x2D, 0x00, 0x00, 0x40, 0x40, // orientation (5, fixed32 float) = 3.0
                0x35, 0x00, 0x00, 0x61, 0x44, // pixel_x (6, fixed32 float) = 900.0
                0x3D, 0x00, 0x00, 0x2F, 0x44, // pixel_y (7, fixed32 float) = 700.0
    ],
];

/// `SSL_WrapperPacket { geometry }`: a Division B field with 300 mm boundary, one
/// camera 4 m up, the straight two-phase ball model.
#[rustfmt::skip]
pub const GEOMETRY: &[&[u8]] = &[
    &[
        0x12, 0x86, 0x01, // geometry (2, len) = 134 bytes:
            0x0A, 0x1D, // field (1, len) = 29 bytes:
                0x08, 0xA8, 0x46, // field_length (1, varint) = 9000
                0x10, 0xF0, 0x2E, // field_width (2, varint) = 6000
                0x18, 0xE8, 0x07, // goal_width (3, varint) = 1000
                0x20, 0xB4, 0x01, // goal_depth (4, varint) = 180
                0x28, 0xAC, 0x02, // boundary_width (5, varint) = 300
                0x40, 0xE8, 0x07, // penalty_area_depth (8, varint) = 1000
                0x48, 0xD0, 0x0F, // penalty_area_width (9, varint) = 2000
                0x68, 0x9B, 0x01, // goal_height (13, varint) = 155
                0x75, 0x00, 0x00, 0xAC, 0x41, // ball_radius (14, fixed32 float) = 21.5
            0x12, 0x46, // calib (2, len) = 70 bytes:
                0x08, 0x00, // camera_id (1, varint) = 0
                0x15, 0x00, 0x00, 0x48, 0x44, // focal_length (2, fixed32 float) = 800.0
                0x1D, 0x00, 0x00, 0x20, 0x44, // principal_point_x (3, fixed32 float) = 640.0
                0x25, 0x00, 0x00, 0x00, 0x44, // principal_point_y (4, fixed32 float) = 512.0
                0x2D, 0x00, 0x00, 0x00, 0x00, // distortion (5, fixed32 float) = 0.0
                0x35, 0x00, 0x00, 0x80, 0x3F, // q0 (6, fixed32 float) = 1.0
                0x3D, 0x00, 0x00, 0x00, 0x00, // q1 (7, fixed32 float) = 0.0
                0x45, 0x00, 0x00, 0x00, 0x00, // q2 (8, fixed32 float) = 0.0
                0x4D, 0x00, 0x00, 0x00, 0x00, // q3 (9, fixed32 float) = 0.0
                0x55, 0x00, 0x00, 0x00, 0x00, // tx (10, fixed32 float) = 0.0
                0x5D, 0x00, 0x00, 0x00, 0x00, // ty (11, fixed32 float) = 0.0
                0x65, 0x00, 0x00, 0x7A, 0x45, // tz (12, fixed32 float) = 4000.0
                0x7D, 0x00, 0x00, 0x7A, 0x45, // derived_camera_world_tz (15, fixed32 float) = 4000.0
                0x80, 0x01, 0x80, 0x0A, // pixel_image_width (16, varint) = 1280
                0x88, 0x01, 0x80, 0x08, // pixel_image_height (17, varint) = 1024
            0x1A, 0x1D, // models (3, len) = 29 bytes:
                0x0A, 0x1B, // straight_two_phase (1, len) = 27 bytes:
                    0x09, 0x00, 0x00, 0x00, 0x00, 0x00, 0x70, 0xA7, 0xC0, // acc_slide (1, fixed64 double) = -3000.0
                    0x11, 0x00, 0x00, 0x00, 0x00, 0x00, 0x40, 0x70, 0xC0, // acc_roll (2, fixed64 double) = -260.0
                    0x19, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xE4, 0x3F, // k_switch (3, fixed64 double) = 0.625
    ],
];

/// A `Referee` message: second half, blue places the ball at (1.5, -0.25) m.
#[rustfmt::skip]
pub const REFEREE_PLACEMENT: &[&[u8]] = &[
    &[
        0x08, 0x80, 0x84, 0xA8, 0xA0, 0xC2, 0xC4, 0x82, 0x03, // packet_timestamp (1, varint) = 1700000200000000
    ],
    &[
        0x10, 0x04, // stage (2, varint) = NORMAL_SECOND_HALF
    ],
    &[
        0x18, 0x80, 0xB8, 0xB8, 0x72, // stage_time_left (3, varint) = 120_000_000 (sint64: zigzag 2n)
    ],
    &[
        0x20, 0x11, // command (4, varint) = BALL_PLACEMENT_BLUE
    ],
    &[
        0x28, 0x2A, // command_counter (5, varint) = 42
    ],
    &[
        0x30, 0x80, 0xD7, 0xC5, 0x9B, 0xC2, 0xC4, 0x82, 0x03, // command_timestamp (6, varint) = 1700000190000000
    ],
    &[
        0x3A, 0x17, // yellow (7, len) = 23 bytes:
            0x0A, 0x01, 0x59, // name (1, len 1) = "Y"
            0x10, 0x01, // score (2, varint) = 1
            0x18, 0x00, // red_cards (3, varint) = 0
            0x28, 0x02, // yellow_cards (5, varint) = 2
            0x30, 0x03, // timeouts (6, varint) = 3
            0x38, 0x80, 0xC6, 0x86, 0x8F, 0x01, // timeout_time (7, varint) = 300000000
            0x40, 0x02, // goalkeeper (8, varint) = 2
            0x48, 0x04, // foul_counter (9, varint) = 4
            0x68, 0x05, // max_allowed_bots (13, varint) = 5
    ],
    &[
        0x42, 0x18, // blue (8, len) = 24 bytes:
            0x0A, 0x01, 0x42, // name (1, len 1) = "B"
            0x10, 0x00, // score (2, varint) = 0
            0x18, 0x01, // red_cards (3, varint) = 1
            0x28, 0x00, // yellow_cards (5, varint) = 0
            0x30, 0x04, // timeouts (6, varint) = 4
            0x38, 0x80, 0xB8, 0xB8, 0x72, // timeout_time (7, varint) = 240000000
            0x40, 0x07, // goalkeeper (8, varint) = 7
            0x50, 0x01, // ball_placement_failures (10, varint) = 1
            0x60, 0x00, // can_place_ball (12, varint) = false
            0x68, 0x06, // max_allowed_bots (13, varint) = 6
    ],
    &[
        0x4A, 0x0A, // designated_position (9, len) = 10 bytes:
            0x0D, 0x00, 0x80, 0xBB, 0x44, // x (1, fixed32 float) = 1500.0
            0x15, 0x00, 0x00, 0x7A, 0xC3, // y (2, fixed32 float) = -250.0
    ],
    &[
        0x50, 0x01, // blue_team_on_positive_half (10, varint) = true
    ],
    &[
        0x60, 0x09, // next_command (12, varint) = DIRECT_FREE_BLUE
    ],
    &[
        0x78, 0xC0, 0xF0, 0xF5, 0x0B, // current_action_time_remaining (15, varint) = 25000000
    ],
];

/// Offsets in [`VISION`] (joined) of the first ball's x value, the yellow robot's id
/// byte, and the blue robot's orientation value.
pub const VISION_BALL_X: usize = 3 + 2 + 9 + 9 + 2 + 2 + 5 + 2 + 1;
/// See [`VISION_BALL_X`].
pub const VISION_YELLOW_ID: usize = 3 + 2 + 9 + 9 + 2 + 2 + 32 + 2 + 5 + 1;
/// See [`VISION_BALL_X`].
pub const VISION_BLUE_ORIENTATION: usize =
    3 + 2 + 9 + 9 + 2 + 2 + 32 + 2 + 37 + 2 + 5 + 2 + 5 + 5 + 1;
