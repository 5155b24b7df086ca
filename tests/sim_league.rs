//! The simulator in the league's protocols, over real UDP on loopback: detections on
//! multicast, robot commands in, bad datagrams rejected without stopping it.

mod common;

use std::net::{Ipv4Addr, UdpSocket};
use std::time::{Duration, Instant};

use common::{LoneStage, own_ports};
use ssl_proto::Message;
use ssl_proto::simulation::{
    MoveLocalVelocity, RobotCommand, RobotControl, RobotMoveCommand, robot_move_command::Command,
};
use ssl_proto::udp::{MulticastAddress, multicast_receiver};
use ssl_proto::vision::{SslDetectionFrame, SslWrapperPacket};

fn config(port: u16) -> String {
    format!(
        "[camera]\nwidth = 640\nheight = 512\n\n[sim.league]\nenabled = true\n\
         vision_port = {port}\ngrsim_port = {}\nblue_port = {}\nyellow_port = {}\n",
        port + 1,
        port + 2,
        port + 3
    )
}

/// A blocking receiver of the vision packets on `port`.
fn vision_receiver(port: u16) -> UdpSocket {
    let vision = multicast_receiver(MulticastAddress::loopback(
        Ipv4Addr::new(224, 5, 23, 2),
        port,
    ))
    .expect("join the vision group");
    vision.set_nonblocking(false).expect("blocking");
    vision
        .set_read_timeout(Some(Duration::from_secs(1)))
        .expect("timeout");
    vision
}

/// Waits for the next detection frame (geometry packets are skipped).
fn next_detection(socket: &UdpSocket) -> SslDetectionFrame {
    let mut buffer = vec![0u8; 65_536];
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        assert!(Instant::now() < deadline, "no detection packet arrived");
        let Ok(len) = socket.recv(&mut buffer) else {
            continue;
        };
        let packet = SslWrapperPacket::decode(&buffer[..len]).expect("a wrapper packet");
        if let Some(detection) = packet.detection {
            return detection;
        }
    }
}

fn yellow(frame: &SslDetectionFrame, id: u32) -> (f32, f32, f32) {
    let robot = frame
        .robots_yellow
        .iter()
        .find(|r| r.robot_id == Some(id))
        .expect("yellow robot seen");
    (robot.x, robot.y, robot.orientation.unwrap_or(0.0))
}

#[test]
fn sim_league_mode_sends_detections_and_obeys_robot_control() {
    let port = own_ports(0);
    let vision = vision_receiver(port);
    let mut sim = LoneStage::start("sim", "league", &config(port));

    let first = next_detection(&vision);
    assert_eq!(first.robots_yellow.len(), 6);
    assert_eq!(first.robots_blue.len(), 6);
    assert!(first.t_sent >= first.t_capture && first.t_capture > 1.6e9);

    let (x0, y0, heading) = yellow(&first, 1);
    let commands = UdpSocket::bind("127.0.0.1:0").expect("sender");
    let forward = RobotControl {
        robot_commands: vec![RobotCommand {
            id: 1,
            move_command: Some(RobotMoveCommand {
                command: Some(Command::LocalVelocity(MoveLocalVelocity {
                    forward: 1.0,
                    left: 0.0,
                    angular: 0.0,
                })),
            }),
            ..RobotCommand::default()
        }],
    }
    .encode_to_vec();
    // One command per detection, for two seconds of frames (the referee halts the very
    // first half second; afterwards the robot drives).
    let mut last = first;
    for _ in 0..120 {
        commands
            .send_to(&forward, ("127.0.0.1", port + 3))
            .expect("send the command");
        last = next_detection(&vision);
    }
    let (x1, y1, _) = yellow(&last, 1);
    let moved = ((x1 - x0) * heading.cos() + (y1 - y0) * heading.sin()) / 1000.0;
    assert!(moved > 0.8, "robot 1 moved {moved} m forward");

    // Garbage is rejected; the simulator carries on.
    for bad in [&[0xFFu8; 7][..], b"not a protobuf", &[0x08, 0x99, 0x01]] {
        commands
            .send_to(bad, ("127.0.0.1", port + 3))
            .expect("send garbage");
        commands
            .send_to(bad, ("127.0.0.1", port + 1))
            .expect("send garbage");
    }
    let after = next_detection(&vision);
    assert!(after.frame_number > last.frame_number);
    assert!(sim.running());
}

/// Under the realistic preset a detection is sent the vision delay after the simulator
/// captured it (35 ms), and says it was captured the processing time (10 ms) before it
/// was sent, as ssl-vision's clock sees a frame that reached it late.
#[test]
fn sim_league_mode_sends_detections_the_realistic_delay_after_their_capture() {
    let port = own_ports(1);
    let vision = vision_receiver(port);
    let realistic = format!("{}\n[sim.realism]\npreset = \"realistic\"\n", config(port));
    let sim = LoneStage::start("sim", "realism", &realistic);
    let mut observer = common::Observer::new(&sim.prefix);
    let mut arrivals = Vec::new();
    for _ in 0..30 {
        let frame = next_detection(&vision);
        arrivals.push((frame.frame_number, stack::clock::monotonic_ns()));
        assert!(
            ((frame.t_sent - frame.t_capture) - 0.010).abs() < 1e-6,
            "t_sent - t_capture = {} s",
            frame.t_sent - frame.t_capture
        );
        observer.wait_until("the truth so far", Duration::from_secs(5), |_| true);
    }
    let truth = observer.seen("truth");
    let mut judged = 0;
    for (frame_number, arrived_ns) in arrivals {
        let Some(captured) = truth
            .iter()
            .find(|t| t.camera_frame_id == u64::from(frame_number))
        else {
            continue;
        };
        let age_ms = arrived_ns.saturating_sub(captured.capture_time_ns) as f64 / 1e6;
        assert!(
            age_ms >= 35.0,
            "frame {frame_number} arrived {age_ms} ms after its capture"
        );
        judged += 1;
    }
    assert!(
        judged >= 20,
        "only {judged} detections matched a truth frame"
    );
}
