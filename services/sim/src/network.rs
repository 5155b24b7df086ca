//! The simulator on the network, as grSim is (`[sim.league]`): detections and geometry
//! made from the truth (with noise) as `SSL_WrapperPacket`s, and the referee state as
//! the game controller's `Referee`. Robot commands come back as `RobotControl` and
//! `grSim_Packet` datagrams, which `ssl_proto::robot_commands` decodes. This module only
//! makes packets; the stage owns the sockets.

use std::net::Ipv4Addr;

use field::camera::CameraModel;
use ipc_types::TeamColor;
use nalgebra::Point3;
use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};
use ssl_proto::Message;
use ssl_proto::vision::{SslDetectionBall, SslDetectionFrame, SslDetectionRobot, SslWrapperPacket};

use crate::simulation::Simulation;

/// Where the league-protocol mode sends and listens (the `[sim.league]` section).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LeagueConfig {
    /// Whether the simulator speaks the league's protocols at all.
    pub enabled: bool,
    /// The local interface to send and listen on; 127.0.0.1 keeps it on this machine.
    pub interface: Ipv4Addr,
    /// Multicast group of the vision packets.
    pub vision_group: Ipv4Addr,
    /// Port of the vision packets (simulators use 10020; ssl-vision 10006).
    pub vision_port: u16,
    /// Multicast group of the referee packets.
    pub referee_group: Ipv4Addr,
    /// Port of the referee packets (the game controller's 10003).
    pub referee_port: u16,
    /// Port for grSim packets.
    pub grsim_port: u16,
    /// Port for the simulation protocol's blue robot commands.
    pub blue_port: u16,
    /// Port for the simulation protocol's yellow robot commands.
    pub yellow_port: u16,
    /// Standard deviation of the detections' positions, m.
    pub position_noise_m: f64,
    /// Geometry is sent with every this many detection packets.
    pub geometry_every: u32,
}

impl Default for LeagueConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            interface: Ipv4Addr::LOCALHOST,
            vision_group: Ipv4Addr::new(224, 5, 23, 2),
            vision_port: 10020,
            referee_group: Ipv4Addr::new(224, 5, 23, 1),
            referee_port: 10003,
            grsim_port: 20011,
            blue_port: 10301,
            yellow_port: 10302,
            position_noise_m: 0.002,
            geometry_every: 60,
        }
    }
}

/// Metres to the wire's millimetres.
fn mm(metres: f64) -> f32 {
    (metres * 1000.0) as f32
}

/// What `camera` sees of the world now, as ssl-vision would report it: positions in
/// mm with noise of `noise_m`; `t_capture` and `t_sent` in unix seconds.
pub fn detection_packet(
    simulation: &Simulation,
    camera: &CameraModel,
    frame_number: u32,
    (t_capture, t_sent): (f64, f64),
    noise_m: f64,
    rng: &mut impl Rng,
) -> SslWrapperPacket {
    let mut noise =
        || noise_m * (0..4).map(|_| rng.random::<f64>() - 0.5).sum::<f64>() * 3f64.sqrt();
    let physics = simulation.physics();
    let in_view = |pixel: nalgebra::Point2<f64>| {
        (0.0..f64::from(camera.width)).contains(&pixel.x)
            && (0.0..f64::from(camera.height)).contains(&pixel.y)
    };
    let height = simulation.setup().robot.height;
    let mut frame = SslDetectionFrame {
        frame_number,
        t_capture,
        t_sent,
        camera_id: camera.camera_id,
        ..SslDetectionFrame::default()
    };
    let ball = physics.ball.position;
    if let Some(pixel) = camera.project(ball).filter(|p| in_view(*p)) {
        let radius = f64::from(simulation.setup().field.size.ball_radius);
        frame.balls.push(SslDetectionBall {
            confidence: 1.0,
            area: None,
            x: mm(ball.x + noise()),
            y: mm(ball.y + noise()),
            z: Some(mm((ball.z - radius).max(0.0))),
            pixel_x: pixel.x as f32,
            pixel_y: pixel.y as f32,
        });
    }
    for robot in &physics.robots {
        let top = Point3::new(robot.position.x, robot.position.y, height);
        let Some(pixel) = camera.project(top).filter(|p| in_view(*p)) else {
            continue;
        };
        let seen = SslDetectionRobot {
            confidence: 1.0,
            robot_id: Some(robot.id),
            x: mm(robot.position.x + noise()),
            y: mm(robot.position.y + noise()),
            orientation: Some(robot.heading as f32),
            pixel_x: pixel.x as f32,
            pixel_y: pixel.y as f32,
            height: Some(mm(height)),
        };
        match robot.team {
            TeamColor::Yellow => frame.robots_yellow.push(seen),
            TeamColor::Blue => frame.robots_blue.push(seen),
        }
    }
    SslWrapperPacket {
        detection: Some(frame),
        geometry: None,
    }
}

/// The field, cameras and ball model as ssl-vision's geometry packet (millimetres).
pub fn geometry_packet(simulation: &Simulation, cameras: &[CameraModel]) -> SslWrapperPacket {
    let mut geometry: ipc_types::GeometryFrame = bytemuck::Zeroable::zeroed();
    simulation.write_geometry(&mut geometry, cameras);
    SslWrapperPacket {
        detection: None,
        geometry: Some(ssl_proto::encode::geometry_data(&geometry)),
    }
}

/// Encodes a packet for the wire.
pub fn encode(packet: &SslWrapperPacket) -> Vec<u8> {
    packet.encode_to_vec()
}

/// The built-in referee's state as the game controller's `Referee` message.
pub fn referee_packet(frame: &ipc_types::RefereeFrame) -> ssl_proto::referee::Referee {
    ssl_proto::referee::Referee {
        source_identifier: Some("ssl-stack simulator".to_owned()),
        ..ssl_proto::encode::referee_message(frame)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Setup, SimConfig};
    use field::FieldConfig;
    use rand::SeedableRng;
    use robot_model::RobotModel;

    fn simulation() -> Simulation {
        Simulation::new(
            Setup {
                field: FieldConfig::default().field(),
                robot: RobotModel::default(),
                our_color: TeamColor::Yellow,
                tick_s: 1.0 / 60.0,
                config: SimConfig::default(),
            },
            0,
        )
    }

    #[test]
    fn detections_report_every_robot_at_its_truth_in_mm() {
        let simulation = simulation();
        let field = &simulation.setup().field;
        let camera = &CameraModel::layout(field, 1, 1280, 1024, 4.0)[0];
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(1);
        let packet = detection_packet(&simulation, camera, 7, (100.0, 100.001), 0.0, &mut rng);
        let bytes = encode(&packet);
        let decoded = SslWrapperPacket::decode(bytes.as_slice()).expect("decodes");
        let frame = decoded.detection.expect("detection");
        assert_eq!((frame.frame_number, frame.camera_id), (7, 0));
        assert_eq!(frame.robots_yellow.len(), 6);
        assert_eq!(frame.robots_blue.len(), 6);
        assert_eq!(frame.balls.len(), 1);
        for seen in &frame.robots_blue {
            let robot = simulation
                .physics()
                .robots
                .iter()
                .find(|r| r.team == TeamColor::Blue && Some(r.id) == seen.robot_id)
                .expect("that robot");
            assert!((f64::from(seen.x) - robot.position.x * 1000.0).abs() < 0.01);
            assert!((f64::from(seen.y) - robot.position.y * 1000.0).abs() < 0.01);
        }
    }

    #[test]
    fn geometry_carries_the_field_in_mm() {
        let simulation = simulation();
        let cameras = CameraModel::layout(&simulation.setup().field, 1, 1280, 1024, 4.0);
        let packet = geometry_packet(&simulation, &cameras);
        let geometry = packet.geometry.expect("geometry");
        assert_eq!(geometry.field.field_length, 9000);
        assert_eq!(geometry.field.field_width, 6000);
        assert_eq!(geometry.field.penalty_area_width, Some(2000));
        assert_eq!(geometry.field.field_lines.len(), 12);
        assert_eq!(geometry.calib.len(), 1);
        assert_eq!(geometry.calib[0].derived_camera_world_tz, Some(4000.0));
    }

    #[test]
    fn referee_packet_carries_the_game_state() {
        let mut simulation = simulation();
        for _ in 0..120 {
            simulation.step(None);
        }
        let mut frame = bytemuck::Zeroable::zeroed();
        simulation.write_referee(&mut frame);
        let bytes = referee_packet(&frame).encode_to_vec();
        let packet = ssl_proto::referee::Referee::decode(bytes.as_slice()).expect("decodes");
        assert_eq!(packet.command, frame.command as i32);
        assert_eq!(packet.stage, frame.stage as i32);
        assert_eq!(packet.yellow.max_allowed_bots, Some(6));
        assert_eq!(packet.blue_team_on_positive_half, Some(false));
        assert_eq!(packet.command_counter, frame.command_counter);
        let spot = packet.designated_position.expect("the kickoff spot");
        assert_eq!((spot.x, spot.y), (0.0, 0.0));
    }
}
