//! The tracker on the league's network inputs, as at a competition: ssl-vision packets
//! and the game controller's over real loopback multicast become the `WorldFrame` and
//! `RefereeFrame` every stage reads, the sides swapping with the referee's half, and bad
//! datagrams are rejected and counted.

mod common;

use std::net::Ipv4Addr;
use std::time::Duration;

use common::{LoneStage, Wakeups, own_ports};
use iceoryx2::prelude::*;
use ipc_types::{RefereeFrame, StageId, StatsFrame, WorldFrame};
use runtime::{Input, topics};
use ssl_proto::Message;
use ssl_proto::referee::{Referee, TeamInfo};
use ssl_proto::udp::{MulticastAddress, multicast_sender};
use ssl_proto::vision::{SslDetectionBall, SslDetectionFrame, SslDetectionRobot, SslWrapperPacket};

const WAIT: Duration = Duration::from_secs(20);

fn config(port: u16) -> String {
    format!(
        "[match]\nteam_name = \"RoboFEI\"\nteam_color = \"blue\"\nworld = \"external\"\nvision = \"network\"\nreferee = \"network\"\n\n\
         [tracker.network]\nvision_port = {port}\nreferee_port = {}\n",
        port + 1
    )
}

fn robot(id: u32, x: f32, y: f32) -> SslDetectionRobot {
    SslDetectionRobot {
        confidence: 1.0,
        robot_id: Some(id),
        x,
        y,
        orientation: Some(0.5),
        pixel_x: 0.0,
        pixel_y: 0.0,
        height: Some(150.0),
    }
}

fn vision(frame_number: u32) -> Vec<u8> {
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .expect("after 1970")
        .as_secs_f64();
    SslWrapperPacket {
        detection: Some(SslDetectionFrame {
            frame_number,
            t_capture: now - 0.002,
            t_sent: now,
            camera_id: 0,
            balls: vec![SslDetectionBall {
                confidence: 1.0,
                area: None,
                x: 0.0,
                y: 0.0,
                z: None,
                pixel_x: 0.0,
                pixel_y: 0.0,
            }],
            robots_yellow: vec![robot(3, 1000.0, 500.0)],
            robots_blue: vec![robot(2, -2000.0, 0.0)],
            t_capture_camera: None,
        }),
        geometry: None,
    }
    .encode_to_vec()
}

fn referee(blue_on_positive_half: bool, counter: u32) -> Vec<u8> {
    named(blue_on_positive_half, counter, ["yellow", "blue"])
}

/// A referee packet naming the teams `[yellow, blue]`.
fn named(blue_on_positive_half: bool, counter: u32, names: [&str; 2]) -> Vec<u8> {
    let team = |name: &str, goalkeeper: u32| TeamInfo {
        name: name.into(),
        goalkeeper,
        max_allowed_bots: Some(6),
        ..TeamInfo::default()
    };
    Referee {
        packet_timestamp: 1_700_000_000_000_000,
        stage: ssl_proto::referee::Stage::NormalFirstHalf as i32,
        command: ssl_proto::referee::Command::ForceStart as i32,
        command_counter: counter,
        command_timestamp: 1_700_000_000_000_000,
        yellow: team(names[0], 1),
        blue: team(names[1], 2),
        blue_team_on_positive_half: Some(blue_on_positive_half),
        ..Referee::default()
    }
    .encode_to_vec()
}

struct Watch {
    world: Input<WorldFrame>,
    referee: Input<RefereeFrame>,
    stats: Input<StatsFrame>,
    wakeups: Wakeups,
    _node: Node<ipc::Service>,
}

impl Watch {
    fn new(node: Node<ipc::Service>) -> Self {
        Self {
            world: Input::open(&node, &topics::WORLD).expect("world"),
            referee: Input::open(&node, &topics::REFEREE).expect("referee"),
            stats: Input::open(&node, &topics::STATS).expect("stats"),
            wakeups: Wakeups::default()
                .on(&node, &topics::WORLD)
                .on(&node, &topics::REFEREE)
                .on(&node, &topics::STATS),
            _node: node,
        }
    }

    /// Waits on the tracker's frames until `done` holds (they arrive in milliseconds;
    /// the limit is for a broken build).
    fn until(&mut self, what: &str, mut done: impl FnMut(&mut Self) -> bool) {
        let wakeups = std::mem::take(&mut self.wakeups);
        wakeups.until(what, WAIT, || done(self));
        self.wakeups = wakeups;
    }
}

fn near(position: [f32; 2], x: f32, y: f32) -> bool {
    (position[0] - x).abs() < 0.05 && (position[1] - y).abs() < 0.05
}

/// A multicast sender and where it sends.
type Sender = (std::net::UdpSocket, std::net::SocketAddr);

/// The tracker alone on its network inputs (ports of `slot`), ready (it has sent its
/// first stats frame: its sockets are open by then), a watch on it, and senders to its
/// vision and referee groups.
fn start(name: &str, slot: u16) -> (LoneStage, Watch, Sender, Sender) {
    let port = own_ports(slot);
    let stage = LoneStage::start("tracker", name, &config(port));
    let mut watch = Watch::new(stage.prefix.node("watch").expect("node"));
    watch.until("the tracker to be ready", |w| {
        let mut ready = false;
        let _ = w
            .stats
            .drain(|s| ready |= s.stage() == Some(StageId::Tracker));
        ready
    });
    let sender = |group: Ipv4Addr, port: u16| {
        multicast_sender(MulticastAddress::loopback(group, port)).expect("multicast sender")
    };
    let vision = sender(Ipv4Addr::new(224, 5, 23, 2), port);
    let referee = sender(Ipv4Addr::new(224, 5, 23, 1), port + 1);
    (stage, watch, vision, referee)
}

#[test]
fn network_vision_and_referee_become_world_and_referee_frames() {
    let (_stage, mut watch, (vision_socket, vision_to), (referee_socket, referee_to)) =
        start("trknet", 1);

    referee_socket
        .send_to(&referee(false, 1), referee_to)
        .expect("send referee");
    watch.until("the referee frame", |w| {
        w.referee.latest().ok().flatten().is_some_and(|r| {
            r.command_counter == 1 && r.blue.goalkeeper == 2 && r.yellow.max_allowed_bots == 6
        })
    });

    // Blue is us and defends the negative half: our frame is the field's.
    let mut frame = 0;
    watch.until("our robot and theirs in the world", |w| {
        frame += 1;
        vision_socket
            .send_to(&vision(frame), vision_to)
            .expect("send vision");
        std::thread::sleep(Duration::from_millis(10));
        w.world.latest().ok().flatten().is_some_and(|world| {
            world.ours[2].valid != 0
                && near(world.ours[2].position, -2.0, 0.0)
                && world.theirs[3].valid != 0
                && near(world.theirs[3].position, 1.0, 0.5)
                && world.ball.valid != 0
        })
    });

    // Half time: blue now defends the positive half, so our frame turns half a turn.
    referee_socket
        .send_to(&referee(true, 2), referee_to)
        .expect("send referee");
    watch.until("the swapped sides", |w| {
        frame += 1;
        vision_socket
            .send_to(&vision(frame), vision_to)
            .expect("send vision");
        std::thread::sleep(Duration::from_millis(10));
        w.world.latest().ok().flatten().is_some_and(|world| {
            near(world.ours[2].position, 2.0, 0.0) && near(world.theirs[3].position, -1.0, -0.5)
        })
    });

    // Bad datagrams: every one is counted as rejected, and the tracker carries on.
    let bad: [&[u8]; 4] = [&[0xFF; 9], b"garbage", &[0x0A, 0x40, 0x01], &[]];
    for datagram in bad {
        vision_socket
            .send_to(datagram, vision_to)
            .expect("send garbage");
        referee_socket
            .send_to(datagram, referee_to)
            .expect("send garbage");
    }
    let mut rejected = 0;
    watch.until("the rejected count", |w| {
        let _ = w.stats.drain(|s| {
            if s.stage() == Some(StageId::Tracker) {
                rejected += s.rejected;
            }
        });
        rejected >= 8
    });
    assert_eq!(rejected, 8, "8 bad datagrams sent");
    frame += 1;
    vision_socket
        .send_to(&vision(frame), vision_to)
        .expect("send vision");
    let before = frame;
    watch.until("the world after the garbage", |w| {
        w.world
            .latest()
            .ok()
            .flatten()
            .is_some_and(|world| world.header.camera_frame_id >= u64::from(before))
    });
}

/// Our colour is the one the controller names us, and a change mid-match (the teams
/// swapped in the controller) is followed at the next packet, without a restart.
#[test]
fn our_colour_follows_the_controllers_names_mid_match() {
    let (_stage, mut watch, (vision_socket, vision_to), (referee_socket, referee_to)) =
        start("trkname", 9);
    let mut frame = 0;
    for (counter, names, color, our_robot) in [
        // Configured blue, but the controller names us yellow: we are yellow.
        (1, ["RoboFEI", "ER-Force"], ipc_types::TeamColor::Yellow, 3),
        // The controller swaps the names mid-match: we are blue from the next packet.
        (2, ["ER-Force", "RoboFEI"], ipc_types::TeamColor::Blue, 2),
    ] {
        watch.until("our colour from the controller's names", |w| {
            frame += 1;
            referee_socket
                .send_to(&named(false, counter, names), referee_to)
                .expect("send referee");
            vision_socket
                .send_to(&vision(frame), vision_to)
                .expect("send vision");
            std::thread::sleep(Duration::from_millis(10));
            w.world.latest().ok().flatten().is_some_and(|world| {
                world.our_color == color as u32 && world.ours[our_robot].valid != 0
            })
        });
    }
}
