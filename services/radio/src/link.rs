//! The link to the robots: nothing (the built-in simulator reads the `radio` topic), a
//! UDP socket to a simulator or base station, or a serial port.

use std::io::Write;
use std::net::{Ipv4Addr, SocketAddr, UdpSocket};
use std::time::Duration;

use ipc_types::{MAX_ROBOTS, RadioOutput, RobotCommand, TeamColor};

use crate::base_station;
use crate::config::{OutputKind, RadioConfig};

/// How long a write to the serial port may block before the frame is given up.
const SERIAL_WRITE_TIMEOUT: Duration = Duration::from_millis(5);

/// Why the link could not be opened or a frame not sent.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// The UDP socket.
    #[error("UDP to {address}: {source}")]
    Udp {
        /// Where the packets go.
        address: SocketAddr,
        /// What the system said.
        source: std::io::Error,
    },
    /// Opening the serial port.
    #[error("opening serial port {path}: {source}")]
    SerialOpen {
        /// The device.
        path: String,
        /// What the driver said.
        source: serialport::Error,
    },
    /// Writing to the serial port.
    #[error("writing to serial port {path}: {source}")]
    SerialWrite {
        /// The device.
        path: String,
        /// What the system said.
        source: std::io::Error,
    },
}

/// A UDP socket sending to one address, bound to loopback when that address is.
struct UdpLink {
    socket: UdpSocket,
    to: SocketAddr,
}

impl UdpLink {
    fn open(to: SocketAddr) -> Result<Self, LinkError> {
        let local = if to.ip().is_loopback() {
            Ipv4Addr::LOCALHOST
        } else {
            Ipv4Addr::UNSPECIFIED
        };
        let error = |source| LinkError::Udp {
            address: to,
            source,
        };
        let socket = UdpSocket::bind((local, 0)).map_err(error)?;
        socket.set_nonblocking(true).map_err(error)?;
        Ok(Self { socket, to })
    }

    fn send(&self, bytes: &[u8]) -> Result<(), LinkError> {
        match self.socket.send_to(bytes, self.to) {
            Ok(_) => Ok(()),
            // Nobody listening on loopback yet: the next frame tries again.
            Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused => Ok(()),
            Err(source) => Err(LinkError::Udp {
                address: self.to,
                source,
            }),
        }
    }
}

enum Wire {
    Simulator,
    Grsim(UdpLink, TeamColor),
    Simulation(UdpLink),
    BaseStationUdp(UdpLink),
    BaseStationSerial(Box<dyn serialport::SerialPort>, String),
}

/// The open link to the robots, as the configuration chose.
pub struct RadioLink {
    wire: Wire,
    sequence: u32,
    buffer: Vec<u8>,
}

impl RadioLink {
    /// Opens the output `config` names for `team`'s robots.
    pub fn open(config: &RadioConfig, team: TeamColor) -> Result<Self, LinkError> {
        let wire = match config.output {
            OutputKind::Simulator => Wire::Simulator,
            OutputKind::Grsim => Wire::Grsim(UdpLink::open(config.grsim_address)?, team),
            OutputKind::Simulation => Wire::Simulation(UdpLink::open(match team {
                TeamColor::Blue => config.simulation_blue_address,
                TeamColor::Yellow => config.simulation_yellow_address,
            })?),
            OutputKind::BaseStation => match &config.base_station.serial_port {
                Some(path) => {
                    let path = path.display().to_string();
                    let port = serialport::new(&path, config.base_station.baud_rate)
                        .timeout(SERIAL_WRITE_TIMEOUT)
                        .open()
                        .map_err(|source| LinkError::SerialOpen {
                            path: path.clone(),
                            source,
                        })?;
                    Wire::BaseStationSerial(port, path)
                }
                None => Wire::BaseStationUdp(UdpLink::open(config.base_station.udp_address)?),
            },
        };
        Ok(Self {
            wire,
            sequence: 0,
            buffer: Vec::with_capacity(256),
        })
    }

    /// The output, as [`ipc_types::RadioFrame::output`] records it.
    pub fn output(&self) -> RadioOutput {
        match self.wire {
            Wire::Simulator => RadioOutput::Simulator,
            Wire::Grsim(..) => RadioOutput::GrSim,
            Wire::Simulation(_) => RadioOutput::SimulationProtocol,
            Wire::BaseStationUdp(_) | Wire::BaseStationSerial(..) => RadioOutput::BaseStation,
        }
    }

    /// Sends one frame of (already clamped) commands; `timestamp_s` stamps grSim's
    /// packets. The built-in simulator needs nothing sent here: it reads the frame the
    /// radio publishes.
    pub fn send(
        &mut self,
        commands: &[RobotCommand; MAX_ROBOTS],
        timestamp_s: f64,
    ) -> Result<(), LinkError> {
        match &mut self.wire {
            Wire::Simulator => Ok(()),
            Wire::Grsim(link, team) => link.send(&ssl_proto::robot_commands::grsim_packet(
                *team,
                commands,
                timestamp_s,
            )),
            Wire::Simulation(link) => {
                link.send(&ssl_proto::robot_commands::robot_control(commands))
            }
            Wire::BaseStationUdp(link) => {
                base_station::encode(self.sequence, commands, &mut self.buffer);
                self.sequence = self.sequence.wrapping_add(1);
                link.send(&self.buffer)
            }
            Wire::BaseStationSerial(port, path) => {
                base_station::encode(self.sequence, commands, &mut self.buffer);
                self.sequence = self.sequence.wrapping_add(1);
                port.write_all(&self.buffer)
                    .and_then(|()| port.flush())
                    .map_err(|source| LinkError::SerialWrite {
                        path: path.clone(),
                        source,
                    })
            }
        }
    }
}
