//! Hand-assembled messages shared by the tests. Each constant is the list of
//! a message's top-level fields (tag and value), in tag order.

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

/// A field 16 (game_events, not in this crate's schema) with 2 bytes.
pub const REFEREE_UNKNOWN_FIELD: &[u8] = &[0x82, 0x01, 0x02, 0x08, 0x01];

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

/// `grSim_Packet` with one robot command.
pub const GRSIM: &[&[u8]] = &[&[
    0x0A, 0x2E, // commands (1, len) = 46 bytes:
    0x09, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x29, 0x40, //   timestamp (1, fixed64) = 12.5
    0x10, 0x01, //   isteamyellow (2, varint) = true
    0x1A, 0x21, //   robot_commands (3, len) = 33 bytes:
    0x08, 0x04, //     id (1, varint) = 4
    0x15, 0x00, 0x00, 0x80, 0x40, //     kickspeedx (2, fixed32) = 4.0
    0x1D, 0x00, 0x00, 0x00, 0x00, //     kickspeedz (3, fixed32) = 0.0
    0x20, 0x01, //     triggermode (4, varint) = IMMEDIATE
    0x2D, 0x00, 0x00, 0x80, 0x3F, //     veltangent (5, fixed32) = 1.0
    0x35, 0x00, 0x00, 0x00, 0xBF, //     velnormal (6, fixed32) = -0.5
    0x3D, 0x00, 0x00, 0x00, 0x40, //     velangular (7, fixed32) = 2.0
    0x40, 0x01, //     spinner (8, varint) = true
    0x48, 0x00, //     wheelsspeed (9, varint) = false
]];
