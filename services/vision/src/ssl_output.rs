//! The standard output: detections as ssl-vision sends them, so that any client of
//! the league's vision protocol (a tracker, a viewer, another team's software) can use
//! this vision system. Every frame becomes an `SSL_WrapperPacket` with its detection
//! (millimetres, radians, unix seconds); about once a second one more packet carries
//! the geometry. The stage sends them by UDP multicast as configured in
//! [`SslOutputConfig`]; this module only encodes, into buffers it keeps, so encoding
//! allocates nothing once they have grown.

use std::net::Ipv4Addr;

use ipc_types::{DetectedRobot, DetectionFrame, GeometryFrame};
use serde::{Deserialize, Serialize};
use ssl_proto::Message;
use ssl_proto::vision::{
    SslBallModelChipFixedLoss, SslBallModelStraightTwoPhase, SslDetectionBall, SslDetectionFrame,
    SslDetectionRobot, SslFieldCircularArc, SslFieldLineSegment, SslFieldShapeType,
    SslGeometryCameraCalibration, SslGeometryData, SslGeometryFieldSize, SslGeometryModels,
    SslWrapperPacket, Vector2f,
};

use crate::pipeline::ConfigError;

/// The `[vision.ssl_output]` section: where the standard output goes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SslOutputConfig {
    /// Whether to send at all (off by default).
    pub enabled: bool,
    /// Multicast group (ssl-vision's 224.5.23.2).
    pub group: Ipv4Addr,
    /// Port (ssl-vision's 10006).
    pub port: u16,
    /// Local interface to send on; 127.0.0.1 (with TTL 0) keeps it on this machine.
    pub interface: Ipv4Addr,
    /// Geometry is sent when this long has passed since the last time, ms.
    pub geometry_interval_ms: u64,
}

impl Default for SslOutputConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            group: Ipv4Addr::new(224, 5, 23, 2),
            port: 10006,
            interface: Ipv4Addr::LOCALHOST,
            geometry_interval_ms: 1000,
        }
    }
}

impl SslOutputConfig {
    /// Checks the settings; the error names the key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !self.group.is_multicast() {
            return Err(ConfigError {
                name: "ssl_output.group",
                value: f64::from(self.group.octets()[0]),
                range: "224..=239 (the first octet of a multicast group)",
            });
        }
        if self.port == 0 {
            return Err(ConfigError {
                name: "ssl_output.port",
                value: 0.0,
                range: "1..=65535",
            });
        }
        if !(1..=60_000).contains(&self.geometry_interval_ms) {
            return Err(ConfigError {
                name: "ssl_output.geometry_interval_ms",
                value: self.geometry_interval_ms as f64,
                range: "1..=60000",
            });
        }
        Ok(())
    }
}

/// Metres to the wire's millimetres.
fn mm(metres: f32) -> f32 {
    metres * 1000.0
}

/// Encodes frames into `SSL_WrapperPacket` bytes, reusing its buffers.
#[derive(Debug, Default)]
pub struct Encoder {
    packet: SslWrapperPacket,
    bytes: Vec<u8>,
}

impl Encoder {
    /// An encoder with empty buffers.
    pub fn new() -> Self {
        Self::default()
    }

    /// The packet of `frame`'s detections: numbered `frame_number` (the camera frame
    /// id), captured at `t_capture` and sent at `t_sent` (unix seconds). The bytes are
    /// valid until the next call.
    pub fn detection(
        &mut self,
        frame: &DetectionFrame,
        frame_number: u32,
        t_capture: f64,
        t_sent: f64,
    ) -> &[u8] {
        self.packet.geometry = None;
        let detection = self.packet.detection.get_or_insert_with(Default::default);
        fill_detection(detection, frame, frame_number, t_capture, t_sent);
        self.encode()
    }

    /// The packet of `geometry`. The bytes are valid until the next call.
    pub fn geometry(&mut self, geometry: &GeometryFrame) -> &[u8] {
        self.packet.detection = None;
        self.packet.geometry = Some(geometry_data(geometry));
        self.encode()
    }

    /// The bytes of the last packet encoded.
    pub fn bytes(&self) -> &[u8] {
        &self.bytes
    }

    fn encode(&mut self) -> &[u8] {
        self.bytes.clear();
        // A Vec grows as needed: encoding into it cannot run out of room.
        let _ = self.packet.encode(&mut self.bytes);
        &self.bytes
    }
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
        orientation: Some(robot.heading),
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
    let ball = &geometry.ball_model;
    // A zero model is no model (a venue that publishes none).
    let models = (*ball != ipc_types::BallModel::default()).then(|| SslGeometryModels {
        straight_two_phase: Some(SslBallModelStraightTwoPhase {
            acc_slide: f64::from(mm(ball.acc_slide)),
            acc_roll: f64::from(mm(ball.acc_roll)),
            k_switch: f64::from(ball.k_switch),
        }),
        chip_fixed_loss: Some(SslBallModelChipFixedLoss {
            damping_xy_first_hop: f64::from(ball.chip_damping_xy_first_hop),
            damping_xy_other_hops: f64::from(ball.chip_damping_xy_other_hops),
            damping_z: f64::from(ball.chip_damping_z),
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

#[cfg(test)]
mod tests {
    use super::*;
    use ipc_types::{DetectedBall, DetectedRobot};

    fn frame() -> DetectionFrame {
        let mut frame: DetectionFrame = bytemuck::Zeroable::zeroed();
        frame.camera_id = 1;
        frame.ball_count = 1;
        frame.balls[0] = DetectedBall {
            position: [0.5, -0.25],
            height: 0.0,
            confidence: 0.9,
            pixel: [10.0, 20.0],
            area_px: 33,
            reserved: 0,
        };
        frame.yellow_count = 1;
        frame.yellow[0] = DetectedRobot {
            id: 3,
            confidence: 0.8,
            position: [1.0, 2.0],
            heading: -0.5,
            height: 0.15,
            pixel: [100.0, 200.0],
        };
        frame.blue_count = 2;
        for (i, robot) in frame.blue[..2].iter_mut().enumerate() {
            robot.id = 7 + i as u32;
            robot.position = [-1.5, i as f32];
        }
        frame
    }

    #[test]
    fn detection_round_trips_in_millimetres() {
        let mut encoder = Encoder::new();
        let bytes = encoder.detection(&frame(), 42, 100.0, 100.002).to_vec();
        let packet = SslWrapperPacket::decode(bytes.as_slice()).expect("decodes");
        assert!(packet.geometry.is_none());
        let d = packet.detection.expect("detection");
        assert_eq!((d.frame_number, d.camera_id), (42, 1));
        assert_eq!((d.t_capture, d.t_sent), (100.0, 100.002));
        assert_eq!(d.balls.len(), 1);
        assert_eq!((d.balls[0].x, d.balls[0].y), (500.0, -250.0));
        assert_eq!(d.balls[0].area, Some(33));
        assert_eq!(d.robots_yellow.len(), 1);
        let y = &d.robots_yellow[0];
        assert_eq!((y.robot_id, y.x, y.y), (Some(3), 1000.0, 2000.0));
        assert_eq!((y.orientation, y.height), (Some(-0.5), Some(150.0)));
        assert_eq!((y.pixel_x, y.pixel_y, y.confidence), (100.0, 200.0, 0.8));
        let ids: Vec<_> = d.robots_blue.iter().map(|r| r.robot_id).collect();
        assert_eq!(ids, vec![Some(7), Some(8)]);
        // The buffers are reused: the next frame replaces, never appends.
        let mut empty = frame();
        empty.blue_count = 0;
        let bytes = encoder.detection(&empty, 43, 1.0, 1.0).to_vec();
        let d = SslWrapperPacket::decode(bytes.as_slice())
            .expect("decodes")
            .detection
            .expect("detection");
        assert!(d.robots_blue.is_empty());
        assert_eq!(d.robots_yellow.len(), 1);
    }

    #[test]
    fn geometry_carries_field_and_cameras() {
        let field = field::FieldConfig::default().field();
        let cameras = field::camera::CameraModel::layout(&field, 2, 1280, 1024, 4.0);
        let mut geometry: GeometryFrame = bytemuck::Zeroable::zeroed();
        geometry.field = field.size;
        geometry.camera_count = 2;
        for (slot, camera) in geometry.cameras.iter_mut().zip(&cameras) {
            *slot = camera.calibration();
        }
        let mut encoder = Encoder::new();
        let bytes = encoder.geometry(&geometry).to_vec();
        let packet = SslWrapperPacket::decode(bytes.as_slice()).expect("decodes");
        assert!(packet.detection.is_none());
        let g = packet.geometry.expect("geometry");
        assert_eq!(
            g.field.field_length,
            (field.size.field_length * 1000.0).round() as i32
        );
        assert_eq!(g.field.field_lines.len(), 12);
        assert_eq!(g.field.field_arcs.len(), 1);
        assert_eq!(g.calib.len(), 2);
        assert_eq!(g.calib[1].camera_id, 1);
        assert_eq!(g.calib[0].pixel_image_width, Some(1280));
        assert!(g.models.is_none());
    }

    #[test]
    fn settings_are_checked() {
        assert!(SslOutputConfig::default().validate().is_ok());
        let unicast = SslOutputConfig {
            group: Ipv4Addr::new(10, 0, 0, 1),
            ..SslOutputConfig::default()
        };
        let error = unicast.validate().expect_err("not multicast").to_string();
        assert!(error.contains("vision.ssl_output.group = 10"), "{error}");
    }
}
