//! Shared by the tests: hand-assembled league packets and noise.
//!
//! Each packet was assembled byte by byte from the field numbers and wire types in the
//! league's protocol description (tag = field_number << 3 | wire_type; 0 varint,
//! 1 fixed64 (doubles), 2 length-delimited (messages, strings), 5 fixed32 (floats);
//! little-endian). Each constant is the list of the message's top-level fields, so a
//! test can tell cuts between fields from cuts inside one.

#![allow(dead_code)]

use rand::RngExt;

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
pub const REFEREE: &[&[u8]] = &[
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

/// A normally distributed sample (Box-Muller).
pub fn gaussian(rng: &mut impl rand::Rng, sigma: f64) -> f64 {
    let u: f64 = rng.random::<f64>().max(f64::MIN_POSITIVE);
    let v: f64 = rng.random();
    sigma * (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}
