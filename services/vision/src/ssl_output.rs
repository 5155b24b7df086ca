//! The standard output: detections as ssl-vision sends them, so that any client of
//! the league's vision protocol (a tracker, a viewer, another team's software) can use
//! this vision system. Every frame becomes an `SSL_WrapperPacket` with its detection
//! (millimetres, radians, unix seconds); about once a second one more packet carries
//! the geometry. The stage sends them by UDP multicast as configured in
//! [`SslOutputConfig`]; this module only encodes, into buffers it keeps, so encoding
//! allocates nothing once they have grown.

use std::net::Ipv4Addr;

use ipc_types::{DetectionFrame, GeometryFrame};
use serde::{Deserialize, Serialize};
use ssl_proto::Message;
use ssl_proto::vision::SslWrapperPacket;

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
        ssl_proto::encode::fill_detection(detection, frame, frame_number, t_capture, t_sent);
        self.encode()
    }

    /// The packet of `geometry`. The bytes are valid until the next call.
    pub fn geometry(&mut self, geometry: &GeometryFrame) -> &[u8] {
        self.packet.detection = None;
        self.packet.geometry = Some(ssl_proto::encode::geometry_data(geometry));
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
            no_heading: 0,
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
