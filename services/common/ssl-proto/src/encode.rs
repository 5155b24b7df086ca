//! The pipeline's frames as the league's messages: what this stack sends to clients of
//! ssl-vision and the game controller, and writes into league log files. Units become
//! the wire's (millimetres); teams stay yellow and blue, field-fixed, as in the frames.

use ipc_types::{DetectedRobot, DetectionFrame, GeometryFrame, NO_COMMAND, RefereeFrame};

use crate::referee::{Point, Referee, TeamInfo as WireTeamInfo};
use crate::vision::{
    SslBallModelChipFixedLoss, SslBallModelStraightTwoPhase, SslDetectionBall, SslDetectionFrame,
    SslDetectionRobot, SslFieldCircularArc, SslFieldLineSegment, SslFieldShapeType,
    SslGeometryCameraCalibration, SslGeometryData, SslGeometryFieldSize, SslGeometryModels,
    Vector2f,
};

/// Metres to the wire's millimetres.
fn mm(metres: f32) -> f32 {
    metres * 1000.0
}

/// Writes `frame` into `out`, reusing `out`'s lists.
pub fn fill_detection(
    out: &mut SslDetectionFrame,
    frame: &DetectionFrame,
    frame_number: u32,
    t_capture: f64,
    t_sent: f64,
) {
    out.frame_number = frame_number;
    out.t_capture = t_capture;
    out.t_sent = t_sent;
    out.t_capture_camera = None;
    out.camera_id = frame.camera_id;
    out.balls.clear();
    let balls = frame.balls.iter().take(frame.ball_count as usize);
    out.balls.extend(balls.map(|ball| SslDetectionBall {
        confidence: ball.confidence,
        area: Some(ball.area_px),
        x: mm(ball.position[0]),
        y: mm(ball.position[1]),
        z: Some(mm(ball.height)),
        pixel_x: ball.pixel[0],
        pixel_y: ball.pixel[1],
    }));
    let robot = |robot: &DetectedRobot| SslDetectionRobot {
        confidence: robot.confidence,
        robot_id: Some(robot.id),
        x: mm(robot.position[0]),
        y: mm(robot.position[1]),
        orientation: (robot.no_heading == 0).then_some(robot.heading),
        pixel_x: robot.pixel[0],
        pixel_y: robot.pixel[1],
        height: Some(mm(robot.height)),
    };
    out.robots_yellow.clear();
    let yellow = frame.yellow.iter().take(frame.yellow_count as usize);
    out.robots_yellow.extend(yellow.map(robot));
    out.robots_blue.clear();
    let blue = frame.blue.iter().take(frame.blue_count as usize);
    out.robots_blue.extend(blue.map(robot));
}

/// The field, the cameras and the ball model of `geometry` as ssl-vision's geometry
/// (millimetres), with the field's lines and centre circle.
pub fn geometry_data(geometry: &GeometryFrame) -> SslGeometryData {
    let size = &geometry.field;
    let (l, w) = (size.field_length / 2.0, size.field_width / 2.0);
    let depth = size.defense_area_depth;
    let half_defense = size.defense_area_width / 2.0;
    let thickness = mm(size.line_thickness);
    let line = |kind: SslFieldShapeType, a: (f32, f32), b: (f32, f32)| SslFieldLineSegment {
        name: kind.as_str_name().to_owned(),
        p1: Vector2f {
            x: mm(a.0),
            y: mm(a.1),
        },
        p2: Vector2f {
            x: mm(b.0),
            y: mm(b.1),
        },
        thickness,
        r#type: Some(kind as i32),
    };
    use SslFieldShapeType as T;
    let field_lines = vec![
        line(T::TopTouchLine, (-l, w), (l, w)),
        line(T::BottomTouchLine, (-l, -w), (l, -w)),
        line(T::LeftGoalLine, (-l, -w), (-l, w)),
        line(T::RightGoalLine, (l, -w), (l, w)),
        line(T::HalfwayLine, (0.0, -w), (0.0, w)),
        line(T::CenterLine, (-l, 0.0), (l, 0.0)),
        line(
            T::LeftPenaltyStretch,
            (-l + depth, -half_defense),
            (-l + depth, half_defense),
        ),
        line(
            T::RightPenaltyStretch,
            (l - depth, -half_defense),
            (l - depth, half_defense),
        ),
        line(
            T::LeftFieldLeftPenaltyStretch,
            (-l, -half_defense),
            (-l + depth, -half_defense),
        ),
        line(
            T::LeftFieldRightPenaltyStretch,
            (-l, half_defense),
            (-l + depth, half_defense),
        ),
        line(
            T::RightFieldLeftPenaltyStretch,
            (l, half_defense),
            (l - depth, half_defense),
        ),
        line(
            T::RightFieldRightPenaltyStretch,
            (l, -half_defense),
            (l - depth, -half_defense),
        ),
    ];
    let field_arcs = vec![SslFieldCircularArc {
        name: T::CenterCircle.as_str_name().to_owned(),
        center: Vector2f { x: 0.0, y: 0.0 },
        radius: mm(size.center_circle_radius),
        a1: 0.0,
        a2: std::f32::consts::TAU,
        thickness,
        r#type: Some(T::CenterCircle as i32),
    }];
    let count = (geometry.camera_count as usize).min(geometry.cameras.len());
    let calib = geometry.cameras[..count]
        .iter()
        .map(|c| SslGeometryCameraCalibration {
            camera_id: c.camera_id,
            focal_length: c.focal_length_px,
            principal_point_x: c.principal_point_px[0],
            principal_point_y: c.principal_point_px[1],
            distortion: c.distortion,
            q0: c.rotation[0],
            q1: c.rotation[1],
            q2: c.rotation[2],
            q3: c.rotation[3],
            tx: mm(c.translation[0]),
            ty: mm(c.translation[1]),
            tz: mm(c.translation[2]),
            derived_camera_world_tx: Some(mm(c.position[0])),
            derived_camera_world_ty: Some(mm(c.position[1])),
            derived_camera_world_tz: Some(mm(c.position[2])),
            pixel_image_width: Some(c.image_width),
            pixel_image_height: Some(c.image_height),
        })
        .collect();
    let models = geometry.ball_model().map(|ball| SslGeometryModels {
        straight_two_phase: Some(SslBallModelStraightTwoPhase {
            acc_slide: ball.acc_slide * 1e3,
            acc_roll: ball.acc_roll * 1e3,
            k_switch: ball.k_switch,
        }),
        chip_fixed_loss: Some(SslBallModelChipFixedLoss {
            damping_xy_first_hop: ball.chip_damping_xy_first_hop,
            damping_xy_other_hops: ball.chip_damping_xy_other_hops,
            damping_z: ball.chip_damping_z,
        }),
    });
    let whole = |metres: f32| mm(metres).round() as i32;
    SslGeometryData {
        field: SslGeometryFieldSize {
            field_length: whole(size.field_length),
            field_width: whole(size.field_width),
            goal_width: whole(size.goal_width),
            goal_depth: whole(size.goal_depth),
            boundary_width: whole(size.boundary_width),
            field_lines,
            field_arcs,
            penalty_area_depth: Some(whole(depth)),
            penalty_area_width: Some(whole(size.defense_area_width)),
            center_circle_radius: Some(whole(size.center_circle_radius)),
            line_thickness: Some(whole(size.line_thickness)),
            goal_center_to_penalty_mark: Some(whole(size.goal_center_to_penalty_mark)),
            goal_height: Some(whole(size.goal_height)),
            ball_radius: Some(mm(size.ball_radius)),
            max_robot_radius: Some(mm(size.max_robot_radius)),
        },
        calib,
        models,
    }
}

/// A referee frame as the game controller's message.
pub fn referee_message(frame: &RefereeFrame) -> Referee {
    let team = |info: &ipc_types::TeamInfo| WireTeamInfo {
        name: info.name().to_owned(),
        score: info.score,
        red_cards: info.red_cards,
        yellow_card_times: info
            .yellow_card_times_us
            .iter()
            .copied()
            .filter(|&t| t > 0)
            .collect(),
        yellow_cards: info.yellow_cards,
        timeouts: info.timeouts,
        timeout_time: info.timeout_time_us,
        goalkeeper: info.goalkeeper,
        foul_counter: Some(info.foul_counter),
        ball_placement_failures: Some(info.ball_placement_failures),
        can_place_ball: Some(info.can_place_ball != 0),
        max_allowed_bots: Some(info.max_allowed_bots),
        bot_substitution_intent: Some(info.bot_substitution_intent != 0),
        bot_substitution_allowed: Some(info.bot_substitution_allowed != 0),
        bot_substitutions_left: Some(info.bot_substitutions_left),
        bot_substitution_time_left: Some(info.bot_substitution_time_left_us),
        ..WireTeamInfo::default()
    };
    Referee {
        packet_timestamp: frame.packet_timestamp_us,
        stage: frame.stage as i32,
        stage_time_left: Some(frame.stage_time_left_us),
        command: frame.command as i32,
        command_counter: frame.command_counter,
        command_timestamp: frame.command_timestamp_us,
        yellow: team(&frame.yellow),
        blue: team(&frame.blue),
        designated_position: (frame.has_designated_position != 0).then(|| Point {
            x: mm(frame.designated_position[0]),
            y: mm(frame.designated_position[1]),
        }),
        blue_team_on_positive_half: Some(frame.blue_team_on_positive_half != 0),
        next_command: (frame.next_command != NO_COMMAND).then_some(frame.next_command as i32),
        current_action_time_remaining: Some(frame.action_time_remaining_us),
        status_message: Some(ipc_types::read_text(&frame.status_message))
            .filter(|message| !message.is_empty())
            .map(str::to_owned),
        ..Referee::default()
    }
}
