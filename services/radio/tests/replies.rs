//! What comes back on each output: the base station's reply packet against bytes laid
//! out by hand from the documented table, every way a reply can be wrong named, a
//! serial stream cut into packets again; then the real link receiving each reply over
//! a UDP socket on loopback or a pseudo-terminal, with replies from elsewhere and
//! garbage refused without stopping it.

use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

use ipc_types::{MAX_ROBOTS, RobotCommand, TeamColor};
use radio::base_station::{
    self, Reply as StationReply, ReplyError, ReplyStream, RobotReply, StreamError,
};
use radio::{BadReply, BaseStationConfig, Heard, OutputKind, RadioConfig, RadioLink, Reply};
use ssl_proto::Message;
use ssl_proto::grsim::{RobotStatus, RobotsStatus};
use ssl_proto::simulation::{RobotControlResponse, RobotFeedback, SimulatorError};

mod common;

/// Robot 1 has the ball, a charged kicker and a full battery; robot 6 is low on
/// battery with a kicker fault; robot 9 did not answer.
fn robots() -> Vec<RobotReply> {
    vec![
        RobotReply {
            id: 1,
            answered: true,
            ball_contact: true,
            kicker_charged: true,
            battery: 255,
            errors: 0,
        },
        RobotReply {
            id: 6,
            answered: true,
            ball_contact: false,
            kicker_charged: false,
            battery: 40,
            errors: 0b110,
        },
        RobotReply {
            id: 9,
            ..RobotReply::default()
        },
    ]
}

/// The reply for [`robots`] as the module's table lays it out.
fn reply_golden(sequence: u32) -> Vec<u8> {
    let mut packet = vec![0x5A, 0xA5, 1, 3];
    packet.extend_from_slice(&sequence.to_le_bytes());
    packet.extend_from_slice(&[1, 0b111, 255, 0]);
    packet.extend_from_slice(&[6, 0b001, 40, 0b110]);
    packet.extend_from_slice(&[9, 0, 0, 0]);
    let crc = crc32fast::hash(&packet);
    packet.extend_from_slice(&crc.to_le_bytes());
    packet
}

#[test]
fn base_station_replies_match_the_documented_layout() {
    let mut out = Vec::new();
    base_station::encode_reply(0x0A0B_0C0D, &robots(), &mut out);
    assert_eq!(out, reply_golden(0x0A0B_0C0D));
    assert_eq!(
        out.len(),
        base_station::HEADER_LEN + 3 * base_station::REPLY_RECORD_LEN + base_station::CHECKSUM_LEN
    );
    assert_eq!(
        base_station::decode_reply(&out),
        Ok(StationReply {
            sequence: 0x0A0B_0C0D,
            robots: robots(),
        })
    );
    base_station::encode_reply(7, &[], &mut out);
    assert_eq!(out.len(), 12, "a reply naming no robot");
    assert_eq!(
        base_station::decode_reply(&out).map(|r| r.robots),
        Ok(vec![])
    );
}

/// `packet` with byte `at` set to `value` and the checksum made right again.
fn with_byte(packet: &[u8], at: usize, value: u8) -> Vec<u8> {
    let mut changed = packet[..packet.len() - 4].to_vec();
    changed[at] = value;
    let crc = crc32fast::hash(&changed);
    changed.extend_from_slice(&crc.to_le_bytes());
    changed
}

#[test]
fn bad_replies_are_errors_naming_what_was_wrong() {
    let good = reply_golden(3);
    let decode = |bytes: &[u8]| base_station::decode_reply(bytes).expect_err("not a reply");
    let cases: Vec<(Vec<u8>, ReplyError, &str)> = vec![
        (
            good[..3].to_vec(),
            ReplyError::TooShort { bytes: 3, min: 12 },
            "reply of 3 bytes is shorter than the 12",
        ),
        (
            base_station_command(),
            ReplyError::Sync {
                found: [0xA5, 0x5A],
            },
            "reply starts with [A5, 5A], not the sync bytes [5A, A5]",
        ),
        (
            with_byte(&good, 2, 2),
            ReplyError::Version(2),
            "reply version 2 at byte 2",
        ),
        (
            with_byte(&good, 3, 17),
            ReplyError::Count(17),
            "robot count 17 at byte 3",
        ),
        (
            good[..good.len() - 1].to_vec(),
            ReplyError::Length {
                bytes: 23,
                count: 3,
                expected: 24,
            },
            "reply of 23 bytes for 3 robots should be 24 bytes",
        ),
        (
            with_byte(&good, 12, 16),
            ReplyError::RobotId { record: 1, id: 16 },
            "record 1 names robot id 16",
        ),
        (
            with_byte(&good, 12, 1),
            ReplyError::Duplicate { record: 1, id: 1 },
            "record 1 names robot 1 a second time",
        ),
        (
            with_byte(&good, 9, 0b1000_0001),
            ReplyError::Reserved {
                record: 0,
                id: 1,
                field: "flags",
                bits: 0x80,
            },
            "robot 1) sets reserved flags bits 0x80",
        ),
        (
            with_byte(&good, 15, 0x10),
            ReplyError::Reserved {
                record: 1,
                id: 6,
                field: "errors",
                bits: 0x10,
            },
            "sets reserved errors bits 0x10",
        ),
    ];
    for (bytes, expected, message) in cases {
        let error = decode(&bytes);
        assert_eq!(error, expected, "{bytes:02X?}");
        assert!(error.to_string().contains(message), "{error}");
    }
    // A flipped bit anywhere fails the checksum.
    let mut damaged = good.clone();
    damaged[10] ^= 0x04;
    let error = decode(&damaged);
    assert!(matches!(error, ReplyError::Checksum { .. }), "{error}");
    assert!(
        error.to_string().contains("the CRC-32 of its bytes"),
        "{error}"
    );
}

fn base_station_command() -> Vec<u8> {
    let mut out = Vec::new();
    base_station::encode(3, &[RobotCommand::default(); MAX_ROBOTS], &mut out);
    out
}

#[test]
fn a_serial_stream_is_cut_into_replies_again() {
    let first = reply_golden(1);
    let second = reply_golden(2);
    let mut damaged = reply_golden(3);
    damaged[9] ^= 0x01;
    let mut bytes = vec![0x00, 0x5A, 0x13];
    bytes.extend_from_slice(&first);
    bytes.extend_from_slice(&damaged);
    bytes.extend_from_slice(&second);
    let mut stream = ReplyStream::default();
    let mut results = Vec::new();
    // Bytes arrive in pieces of any size.
    for piece in bytes.chunks(5) {
        stream.push(piece);
        while let Some(result) = stream.next_reply() {
            results.push(result);
        }
    }
    let sequences: Vec<u32> = results
        .iter()
        .filter_map(|r| r.as_ref().ok())
        .map(|r| r.sequence)
        .collect();
    assert_eq!(
        sequences,
        [1, 2],
        "both good replies, in order: {results:?}"
    );
    assert!(
        results
            .iter()
            .any(|r| matches!(r, Err(StreamError::Reply(ReplyError::Checksum { .. })))),
        "the damaged one is reported: {results:?}"
    );
    assert!(
        matches!(results[0], Err(StreamError::Skipped(3))),
        "{results:?}"
    );
    assert_eq!(stream.next_reply(), None, "nothing left");
}

fn socket() -> UdpSocket {
    let socket = UdpSocket::bind("127.0.0.1:0").expect("bind a loopback socket");
    socket
        .set_read_timeout(Some(Duration::from_secs(5)))
        .expect("timeout");
    socket
}

/// Robot 2 commanded, so that the link sends something.
fn commands() -> [RobotCommand; MAX_ROBOTS] {
    let mut commands = [RobotCommand::default(); MAX_ROBOTS];
    commands[2].active = 1;
    commands
}

/// Every reply the link receives within a few seconds, until `count` came.
fn receive(link: &mut RadioLink, count: usize) -> Vec<Result<Reply, BadReply>> {
    let mut got = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(5);
    while got.len() < count {
        assert!(Instant::now() < deadline, "only {got:?} arrived");
        link.receive(|reply| got.push(reply)).expect("receive");
        std::thread::yield_now();
    }
    got
}

fn contact(id: u32, ball_contact: bool) -> Heard {
    Heard {
        id,
        ball_contact: Some(ball_contact),
        ..Heard::default()
    }
}

#[test]
fn grsim_status_arrives_on_the_status_port_and_foreign_status_is_refused() {
    let grsim = socket();
    let config = RadioConfig {
        output: OutputKind::Grsim,
        grsim_address: grsim.local_addr().expect("address"),
        grsim_yellow_status_port: 0,
        ..RadioConfig::default()
    };
    let mut link = RadioLink::open(&config, TeamColor::Yellow).expect("grSim link");
    assert!(!link.answers_every_command(), "grSim names changes only");
    let status_port = link.reply_address().expect("a status port");
    let status = RobotsStatus {
        robots_status: vec![RobotStatus {
            robot_id: 4,
            infrared: true,
            flat_kick: false,
            chip_kick: false,
        }],
    };
    grsim
        .send_to(&status.encode_to_vec(), status_port)
        .expect("send status");
    grsim
        .send_to(b"\xFF\xFF", status_port)
        .expect("send garbage");
    let got = receive(&mut link, 2);
    assert_eq!(
        got[0],
        Ok(Reply {
            robots: vec![contact(4, true)],
            simulator_errors: vec![],
        })
    );
    let bad = got[1].as_ref().expect_err("garbage");
    assert!(
        bad.to_string().starts_with(&format!(
            "grSim robot status from {}: malformed",
            grsim.local_addr().expect("address")
        )),
        "{bad}"
    );
    // grSim sends from its own address; this one is not it.
    let elsewhere = UdpSocket::bind("127.0.0.2:0").expect("another loopback address");
    elsewhere
        .send_to(&status.encode_to_vec(), status_port)
        .expect("send");
    let got = receive(&mut link, 1);
    let bad = got[0].as_ref().expect_err("not grSim");
    assert!(bad.to_string().contains("not from the output at"), "{bad}");
}

/// Plays the simulator or base station at `peer`: takes one packet the link sent and
/// answers its sender with `answer`.
fn answer(peer: &UdpSocket, answer: &[u8]) -> SocketAddr {
    let mut buffer = [0u8; 2048];
    let (_, from) = peer.recv_from(&mut buffer).expect("a command packet");
    peer.send_to(answer, from).expect("answer");
    from
}

#[test]
fn robot_control_responses_come_back_on_the_command_socket() {
    let simulator = socket();
    let config = RadioConfig {
        output: OutputKind::Simulation,
        simulation_blue_address: simulator.local_addr().expect("address"),
        ..RadioConfig::default()
    };
    let mut link = RadioLink::open(&config, TeamColor::Blue).expect("simulation link");
    assert!(link.answers_every_command());
    link.send(&commands(), 0.0).expect("send");
    let response = RobotControlResponse {
        errors: vec![SimulatorError {
            code: Some("GRSIM_UNSUPPORTED_MOVE_COMMAND".to_owned()),
            message: Some("Unsupported move command".to_owned()),
        }],
        feedback: vec![RobotFeedback {
            id: 2,
            dribbler_ball_contact: Some(false),
            custom: None,
        }],
    };
    let from = answer(&simulator, &response.encode_to_vec());
    assert_eq!(Some(from), link.reply_address());
    let got = receive(&mut link, 1);
    assert_eq!(
        got[0],
        Ok(Reply {
            robots: vec![contact(2, false)],
            simulator_errors: vec![
                "GRSIM_UNSUPPORTED_MOVE_COMMAND: Unsupported move command".to_owned()
            ],
        })
    );
    // A response from another port is not the simulator's.
    let other = socket();
    other
        .send_to(&response.encode_to_vec(), from)
        .expect("send");
    let got = receive(&mut link, 1);
    assert!(
        got[0]
            .as_ref()
            .is_err_and(|bad| bad.to_string().contains("not from the output")),
        "{got:?}"
    );
}

#[test]
fn base_station_replies_come_back_over_udp() {
    let station = socket();
    let config = RadioConfig {
        output: OutputKind::BaseStation,
        base_station: BaseStationConfig {
            udp_address: station.local_addr().expect("address"),
            ..BaseStationConfig::default()
        },
        ..RadioConfig::default()
    };
    let mut link = RadioLink::open(&config, TeamColor::Blue).expect("base station link");
    assert!(link.answers_every_command());
    link.send(&commands(), 0.0).expect("send");
    answer(&station, &reply_golden(0));
    link.send(&commands(), 0.0).expect("send");
    let mut bad = reply_golden(1);
    bad[3] = 2;
    answer(&station, &bad);
    let got = receive(&mut link, 2);
    // Robot 9 did not answer: not heard.
    assert_eq!(
        got[0]
            .as_ref()
            .map(|r| r.robots.iter().map(|h| h.id).collect::<Vec<_>>()),
        Ok(vec![1, 6])
    );
    let robot6 = got[0].as_ref().map(|r| r.robots[1]).expect("a reply");
    assert_eq!(
        robot6,
        Heard {
            id: 6,
            ball_contact: Some(false),
            kicker_charged: Some(false),
            battery: Some(40.0 / 255.0),
            errors: Some(0b110),
        }
    );
    let bad = got[1].as_ref().expect_err("length wrong");
    assert!(
        bad.to_string()
            .contains("reply of 24 bytes for 2 robots should be 20 bytes"),
        "{bad}"
    );
}

#[test]
fn serial_base_station_replies_are_read_without_blocking() {
    let (pty, mut link) = common::serial_base_station();
    // Nothing waiting: receive returns at once with nothing.
    let started = Instant::now();
    let mut nothing = Vec::new();
    link.receive(|r| nothing.push(r)).expect("receive");
    assert!(nothing.is_empty());
    assert!(
        started.elapsed() < Duration::from_millis(50),
        "it did not block"
    );
    // A reply in two pieces, behind a stray byte.
    let reply = reply_golden(5);
    nix::unistd::write(&pty.master, &[0x42]).expect("write");
    nix::unistd::write(&pty.master, &reply[..7]).expect("write");
    let mut got = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(5);
    nix::unistd::write(&pty.master, &reply[7..]).expect("write");
    while got
        .iter()
        .filter(|r: &&Result<Reply, BadReply>| r.is_ok())
        .count()
        == 0
    {
        assert!(Instant::now() < deadline, "only {got:?} arrived");
        link.receive(|r| got.push(r)).expect("receive");
        std::thread::yield_now();
    }
    let skipped = got[0].as_ref().expect_err("the stray byte");
    assert!(
        skipped
            .to_string()
            .contains("1 bytes between replies skipped"),
        "{skipped}"
    );
    let heard = got[1].as_ref().expect("the reply");
    assert_eq!(heard.robots.len(), 2);
}
