//! Every output's bytes against packets assembled by hand from the league's message
//! definitions (field numbers and wire types) and the base station layout, then sent
//! through the real link: a UDP socket on loopback, a pseudo-terminal as serial port.

use std::net::UdpSocket;
use std::time::Duration;

use ipc_types::{DriveMode, KickTrigger, MAX_ROBOTS, RobotCommand, TeamColor};
use radio::base_station;
use radio::{BaseStationConfig, OutputKind, RadioConfig, RadioLink};
use ssl_proto::robot_commands;

mod common;

/// Protobuf wire types.
const VARINT: u8 = 0;
const FIXED64: u8 = 1;
const LENGTH: u8 = 2;
const FIXED32: u8 = 5;

fn key(field: u8, wire_type: u8) -> u8 {
    field << 3 | wire_type
}

fn float(out: &mut Vec<u8>, field: u8, value: f32) {
    out.push(key(field, FIXED32));
    out.extend_from_slice(&value.to_le_bytes());
}

fn varint(out: &mut Vec<u8>, field: u8, value: u8) {
    assert!(value < 0x80, "one-byte varints only");
    out.push(key(field, VARINT));
    out.push(value);
}

fn nested(out: &mut Vec<u8>, field: u8, body: &[u8]) {
    assert!(body.len() < 0x80, "one-byte lengths only");
    out.push(key(field, LENGTH));
    out.push(body.len() as u8);
    out.extend_from_slice(body);
}

/// Robot 3 drives forward and left while turning, kicks flat at 4 m/s on the break
/// beam with the dribbler on; robot 5 follows wheel speeds and chips at 2 m/s.
fn commands() -> [RobotCommand; MAX_ROBOTS] {
    let mut commands = [RobotCommand::default(); MAX_ROBOTS];
    commands[3] = RobotCommand {
        active: 1,
        drive_mode: DriveMode::BodyVelocity as u32,
        velocity: [1.5, -0.25],
        angular_velocity: 2.0,
        kick_speed: 4.0,
        kick_trigger: KickTrigger::OnBreakBeam as u32,
        dribbler: 1.0,
        ..RobotCommand::default()
    };
    commands[5] = RobotCommand {
        active: 1,
        drive_mode: DriveMode::WheelSpeeds as u32,
        wheel_speeds: [0.5, -1.0, 1.25, -0.75],
        chip_speed: 2.0,
        kick_trigger: KickTrigger::Immediate as u32,
        ..RobotCommand::default()
    };
    commands
}

fn grsim_golden(timestamp_s: f64) -> Vec<u8> {
    let chip = 2.0_f32 * 45.0_f32.to_radians().cos();
    let chip_z = 2.0_f32 * 45.0_f32.to_radians().sin();
    // grSim_Robot_Command as grSim's own src/proto/grSim_Commands.proto numbers it
    // (github.com/RoboCup-SSL/grSim, master): id 1, kickspeedx 2, kickspeedz 3,
    // veltangent 4, velnormal 5, velangular 6, spinner 7, wheelsspeed 8, wheel1..4 9..12.
    let mut robot3 = Vec::new();
    varint(&mut robot3, 1, 3);
    float(&mut robot3, 2, 4.0);
    float(&mut robot3, 3, 0.0);
    float(&mut robot3, 4, 1.5);
    float(&mut robot3, 5, -0.25);
    float(&mut robot3, 6, 2.0);
    varint(&mut robot3, 7, 1);
    varint(&mut robot3, 8, 0);
    let mut robot5 = Vec::new();
    varint(&mut robot5, 1, 5);
    float(&mut robot5, 2, chip);
    float(&mut robot5, 3, chip_z);
    float(&mut robot5, 4, 0.0);
    float(&mut robot5, 5, 0.0);
    float(&mut robot5, 6, 0.0);
    varint(&mut robot5, 7, 0);
    varint(&mut robot5, 8, 1);
    float(&mut robot5, 9, 0.5);
    float(&mut robot5, 10, -1.0);
    float(&mut robot5, 11, 1.25);
    float(&mut robot5, 12, -0.75);
    // grSim_Commands: timestamp 1 (double), isteamyellow 2, robot_commands 3.
    let mut commands = vec![key(1, FIXED64)];
    commands.extend_from_slice(&timestamp_s.to_le_bytes());
    varint(&mut commands, 2, 0);
    nested(&mut commands, 3, &robot3);
    nested(&mut commands, 3, &robot5);
    // grSim_Packet: commands 1.
    let mut packet = Vec::new();
    nested(&mut packet, 1, &commands);
    packet
}

fn robot_control_golden() -> Vec<u8> {
    // RobotCommand: id 1, move_command 2, kick_speed 3, kick_angle 4, dribbler_speed 5.
    // RobotMoveCommand: wheel_velocity 1, local_velocity 2.
    let mut local = Vec::new();
    float(&mut local, 1, 1.5);
    float(&mut local, 2, -0.25);
    float(&mut local, 3, 2.0);
    let mut move3 = Vec::new();
    nested(&mut move3, 2, &local);
    let mut robot3 = Vec::new();
    varint(&mut robot3, 1, 3);
    nested(&mut robot3, 2, &move3);
    float(&mut robot3, 3, 4.0);
    float(&mut robot3, 4, 0.0);
    float(&mut robot3, 5, 1000.0);
    // MoveWheelVelocity: front_right 1, back_right 2, back_left 3, front_left 4; our
    // wheel order is front-left, back-left, back-right, front-right.
    let mut wheels = Vec::new();
    float(&mut wheels, 1, -0.75);
    float(&mut wheels, 2, 1.25);
    float(&mut wheels, 3, -1.0);
    float(&mut wheels, 4, 0.5);
    let mut move5 = Vec::new();
    nested(&mut move5, 1, &wheels);
    let mut robot5 = Vec::new();
    varint(&mut robot5, 1, 5);
    nested(&mut robot5, 2, &move5);
    float(&mut robot5, 3, 2.0);
    float(&mut robot5, 4, 45.0);
    float(&mut robot5, 5, 0.0);
    // RobotControl: robot_commands 1.
    let mut packet = Vec::new();
    nested(&mut packet, 1, &robot3);
    nested(&mut packet, 1, &robot5);
    packet
}

fn base_station_golden(sequence: u32) -> Vec<u8> {
    let mut packet = vec![0xA5, 0x5A, 1, 2];
    packet.extend_from_slice(&sequence.to_le_bytes());
    // Robot 3: body velocity (mm/s, mrad/s), flat kick on the break beam, 4.0 m/s.
    packet.extend_from_slice(&[3, 0b1010]);
    for v in [1500_i16, -250, 2000, 0] {
        packet.extend_from_slice(&v.to_le_bytes());
    }
    packet.extend_from_slice(&[40, 255]);
    // Robot 5: wheel speeds, chip at once, 2.0 m/s.
    packet.extend_from_slice(&[5, 0b0101]);
    for v in [500_i16, -1000, 1250, -750] {
        packet.extend_from_slice(&v.to_le_bytes());
    }
    packet.extend_from_slice(&[20, 0]);
    let crc = crc32fast::hash(&packet);
    packet.extend_from_slice(&crc.to_le_bytes());
    packet
}

#[test]
fn grsim_packets_match_the_hand_assembled_bytes() {
    assert_eq!(
        robot_commands::grsim_packet(TeamColor::Blue, &commands(), 12.5),
        grsim_golden(12.5)
    );
}

#[test]
fn robot_control_matches_the_hand_assembled_bytes() {
    assert_eq!(
        robot_commands::robot_control(&commands()),
        robot_control_golden()
    );
}

#[test]
fn base_station_packets_match_the_documented_layout() {
    let mut out = Vec::new();
    base_station::encode(0x0102_0304, &commands(), &mut out);
    assert_eq!(out, base_station_golden(0x0102_0304));
    assert_eq!(
        out.len(),
        base_station::HEADER_LEN + 2 * base_station::RECORD_LEN + base_station::CHECKSUM_LEN
    );
    // The checksum is the standard CRC-32: "123456789" gives 0xCBF43926.
    assert_eq!(crc32fast::hash(b"123456789"), 0xCBF4_3926);
}

fn receiver() -> UdpSocket {
    let socket = UdpSocket::bind("127.0.0.1:0").expect("bind a loopback receiver");
    socket
        .set_read_timeout(Some(Duration::from_secs(5)))
        .expect("receive timeout");
    socket
}

fn receive(socket: &UdpSocket) -> Vec<u8> {
    let mut buffer = [0u8; 2048];
    let (n, _) = socket.recv_from(&mut buffer).expect("a datagram");
    buffer[..n].to_vec()
}

#[test]
fn udp_outputs_reach_a_loopback_socket() {
    let socket = receiver();
    let address = socket.local_addr().expect("address");
    let grsim = RadioConfig {
        output: OutputKind::Grsim,
        grsim_address: address,
        // grSim's status port: one the system picks, not grSim's 30011.
        grsim_blue_status_port: 0,
        ..RadioConfig::default()
    };
    let mut link = RadioLink::open(&grsim, TeamColor::Blue).expect("grSim link");
    link.send(&commands(), 12.5).expect("send");
    assert_eq!(receive(&socket), grsim_golden(12.5));

    let simulation = RadioConfig {
        output: OutputKind::Simulation,
        simulation_yellow_address: address,
        ..RadioConfig::default()
    };
    let mut link = RadioLink::open(&simulation, TeamColor::Yellow).expect("simulation link");
    link.send(&commands(), 0.0).expect("send");
    assert_eq!(receive(&socket), robot_control_golden());

    let station = RadioConfig {
        output: OutputKind::BaseStation,
        base_station: BaseStationConfig {
            udp_address: address,
            ..BaseStationConfig::default()
        },
        ..RadioConfig::default()
    };
    let mut link = RadioLink::open(&station, TeamColor::Yellow).expect("base station link");
    for sequence in 0..3 {
        link.send(&commands(), 0.0).expect("send");
        assert_eq!(receive(&socket), base_station_golden(sequence));
    }
}

#[test]
fn the_serial_base_station_writes_the_packet_to_the_port() {
    let (pty, mut link) = common::serial_base_station();
    link.send(&commands(), 0.0).expect("send");
    let expected = base_station_golden(0);
    let mut got = Vec::new();
    let mut buffer = [0u8; 512];
    while got.len() < expected.len() {
        let n = nix::unistd::read(&pty.master, &mut buffer).expect("read the pty");
        assert!(n > 0, "the port closed");
        got.extend_from_slice(&buffer[..n]);
    }
    assert_eq!(got, expected);
}

#[test]
fn a_missing_serial_port_is_an_error_naming_it() {
    let config = RadioConfig {
        output: OutputKind::BaseStation,
        base_station: BaseStationConfig {
            serial_port: Some("/dev/no-such-base-station".into()),
            ..BaseStationConfig::default()
        },
        ..RadioConfig::default()
    };
    let error = RadioLink::open(&config, TeamColor::Blue)
        .err()
        .expect("no such port");
    assert!(
        error.to_string().contains("/dev/no-such-base-station"),
        "{error}"
    );
}

#[test]
fn bad_settings_are_errors_naming_them() {
    let text = "output = \"carrier-pigeon\"\n";
    let error = toml::from_str::<RadioConfig>(text).expect_err("unknown output");
    assert!(error.to_string().contains("carrier-pigeon"), "{error}");
    let config: RadioConfig = toml::from_str("watchdog_ms = 500\n").expect("parses");
    let error = config.validate().expect_err("too long");
    assert!(error.to_string().contains("radio.watchdog_ms"), "{error}");
}
