//! The link to the robots: nothing (the built-in simulator reads the `radio` topic), a
//! UDP socket to a simulator or base station, or a serial port; and what comes back on
//! it ([`RadioLink::receive`]): grSim's robot status on the team's status port, the
//! simulation protocol's responses and the base station's replies on the socket or port
//! the commands leave from. Nothing here blocks: sockets are non-blocking, the serial
//! port is read only as far as it holds bytes.

use std::io::{ErrorKind, Read, Write};
use std::net::{Ipv4Addr, SocketAddr, SocketAddrV4, UdpSocket};
use std::time::Duration;

use ipc_types::{MAX_ROBOTS, RadioOutput, RobotCommand, TeamColor};
use ssl_proto::robot_feedback;
use ssl_proto::udp::{DATAGRAMS_PER_WAKE, MAX_DATAGRAM};

use crate::base_station::{self, ReplyStream};
use crate::config::{OutputKind, RadioConfig};
use crate::replies::{BadReply, Heard, Reply};

/// Bytes taken from the serial port in one call of [`RadioLink::receive`]: a dozen
/// replies; the rest wait for the next.
const SERIAL_READ_MAX: usize = 1024;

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
    /// Listening for grSim's robot status.
    #[error("listening for grSim's robot status on {address}: {source}")]
    StatusPort {
        /// The local address.
        address: SocketAddr,
        /// What the system said.
        source: std::io::Error,
    },
    /// Receiving replies.
    #[error("receiving replies on {local}: {source}")]
    Receive {
        /// The socket or device.
        local: String,
        /// What the system said.
        source: std::io::Error,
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

/// The local address for talking to `to`: loopback when `to` is.
fn local_ip(to: SocketAddr) -> Ipv4Addr {
    if to.ip().is_loopback() {
        Ipv4Addr::LOCALHOST
    } else {
        Ipv4Addr::UNSPECIFIED
    }
}

impl UdpLink {
    fn open(to: SocketAddr) -> Result<Self, LinkError> {
        let error = |source| LinkError::Udp {
            address: to,
            source,
        };
        let socket = UdpSocket::bind((local_ip(to), 0)).map_err(error)?;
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

/// Takes the datagrams waiting on `socket`, at most [`DATAGRAMS_PER_WAKE`], handing
/// each to `each` with its sender. A refused earlier send (nobody listening yet on
/// loopback) is no error.
fn drain(
    socket: &UdpSocket,
    buffer: &mut [u8],
    mut each: impl FnMut(&[u8], SocketAddr),
) -> Result<(), LinkError> {
    for _ in 0..DATAGRAMS_PER_WAKE {
        match socket.recv_from(buffer) {
            Ok((len, from)) => each(&buffer[..len], from),
            Err(e) if e.kind() == ErrorKind::WouldBlock => break,
            Err(e) if e.kind() == ErrorKind::ConnectionRefused => {}
            Err(source) => {
                return Err(LinkError::Receive {
                    local: socket
                        .local_addr()
                        .map_or_else(|_| "a UDP socket".to_owned(), |a| a.to_string()),
                    source,
                });
            }
        }
    }
    Ok(())
}

/// grSim's robot status for our colour: a socket on the status port, and grSim's
/// address (status from elsewhere is not grSim's).
struct StatusPort {
    socket: UdpSocket,
    grsim: SocketAddr,
}

impl StatusPort {
    fn open(grsim: SocketAddr, port: u16) -> Result<Self, LinkError> {
        let address = SocketAddr::V4(SocketAddrV4::new(local_ip(grsim), port));
        let error = |source| LinkError::StatusPort { address, source };
        let socket = UdpSocket::bind(address).map_err(error)?;
        socket.set_nonblocking(true).map_err(error)?;
        Ok(Self { socket, grsim })
    }
}

fn bad(what: &'static str, from: impl ToString, reason: &impl ToString) -> BadReply {
    BadReply {
        what,
        from: from.to_string(),
        reason: reason.to_string(),
    }
}

fn foreign(what: &'static str, from: SocketAddr, expected: SocketAddr) -> BadReply {
    bad(
        what,
        from,
        &format!("not from the output at {expected}: ignored"),
    )
}

fn base_station_reply(reply: &base_station::Reply) -> Reply {
    Reply {
        robots: reply
            .robots
            .iter()
            .filter_map(Heard::from_base_station)
            .collect(),
        simulator_errors: Vec::new(),
    }
}

enum Wire {
    Simulator,
    Grsim(UdpLink, TeamColor, StatusPort),
    Simulation(UdpLink),
    BaseStationUdp(UdpLink),
    BaseStationSerial(Box<dyn serialport::SerialPort>, String, ReplyStream),
}

/// The open link to the robots, as the configuration chose.
pub struct RadioLink {
    wire: Wire,
    sequence: u32,
    buffer: Vec<u8>,
    /// Received datagrams and serial bytes; empty for the built-in simulator.
    received: Vec<u8>,
}

impl RadioLink {
    /// Opens the output `config` names for `team`'s robots.
    pub fn open(config: &RadioConfig, team: TeamColor) -> Result<Self, LinkError> {
        let wire = match config.output {
            OutputKind::Simulator => Wire::Simulator,
            OutputKind::Grsim => {
                let status_port = match team {
                    TeamColor::Blue => config.grsim_blue_status_port,
                    TeamColor::Yellow => config.grsim_yellow_status_port,
                };
                Wire::Grsim(
                    UdpLink::open(config.grsim_address)?,
                    team,
                    StatusPort::open(config.grsim_address, status_port)?,
                )
            }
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
                    Wire::BaseStationSerial(port, path, ReplyStream::default())
                }
                None => Wire::BaseStationUdp(UdpLink::open(config.base_station.udp_address)?),
            },
        };
        let received = match wire {
            Wire::Simulator => Vec::new(),
            _ => vec![0; MAX_DATAGRAM],
        };
        Ok(Self {
            wire,
            sequence: 0,
            buffer: Vec::with_capacity(256),
            received,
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

    /// True when the output answers every command for every robot that hears it, so
    /// that a robot no longer named has stopped answering: the simulation protocol and
    /// the base station. grSim names only robots whose state changed, and the built-in
    /// simulator's feedback comes on the topic.
    pub fn answers_every_command(&self) -> bool {
        matches!(
            self.wire,
            Wire::Simulation(_) | Wire::BaseStationUdp(_) | Wire::BaseStationSerial(..)
        )
    }

    /// True when the replies come through this link (every output but the built-in
    /// simulator, whose feedback comes on the `feedback` topic).
    pub fn has_replies(&self) -> bool {
        !matches!(self.wire, Wire::Simulator)
    }

    /// The local address replies come to over UDP: grSim's status port, or the socket
    /// the commands leave from; `None` for the built-in simulator and a serial port.
    pub fn reply_address(&self) -> Option<SocketAddr> {
        let socket = match &self.wire {
            Wire::Grsim(_, _, status) => &status.socket,
            Wire::Simulation(link) | Wire::BaseStationUdp(link) => &link.socket,
            Wire::Simulator | Wire::BaseStationSerial(..) => return None,
        };
        socket.local_addr().ok()
    }

    /// Takes the replies waiting, without blocking, and hands each to `each`: decoded,
    /// or why not (bytes from elsewhere, bytes that are not the reply).
    pub fn receive(
        &mut self,
        mut each: impl FnMut(Result<Reply, BadReply>),
    ) -> Result<(), LinkError> {
        let buffer = &mut self.received;
        match &mut self.wire {
            Wire::Simulator => Ok(()),
            Wire::Grsim(_, _, status) => {
                let grsim = status.grsim;
                drain(&status.socket, buffer, |bytes, from| {
                    let what = "grSim robot status";
                    each(if from.ip() != grsim.ip() {
                        Err(foreign(what, from, grsim))
                    } else {
                        robot_feedback::grsim_status(bytes)
                            .map(|robots| Reply {
                                robots: robots.into_iter().map(Heard::from).collect(),
                                simulator_errors: Vec::new(),
                            })
                            .map_err(|e| bad(what, from, &e))
                    });
                })
            }
            Wire::Simulation(link) => {
                let to = link.to;
                drain(&link.socket, buffer, |bytes, from| {
                    let what = "RobotControlResponse";
                    each(if from != to {
                        Err(foreign(what, from, to))
                    } else {
                        robot_feedback::robot_control_response(bytes)
                            .map(|response| Reply {
                                robots: response.robots.into_iter().map(Heard::from).collect(),
                                simulator_errors: response.errors,
                            })
                            .map_err(|e| bad(what, from, &e))
                    });
                })
            }
            Wire::BaseStationUdp(link) => {
                let to = link.to;
                drain(&link.socket, buffer, |bytes, from| {
                    let what = "base station reply";
                    each(if from != to {
                        Err(foreign(what, from, to))
                    } else {
                        base_station::decode_reply(bytes)
                            .map(|reply| base_station_reply(&reply))
                            .map_err(|e| bad(what, from, &e))
                    });
                })
            }
            Wire::BaseStationSerial(port, path, stream) => {
                let error = |source| LinkError::Receive {
                    local: path.clone(),
                    source,
                };
                let waiting = port
                    .bytes_to_read()
                    .map_err(|e| error(std::io::Error::other(e)))?;
                let len = (waiting as usize).min(SERIAL_READ_MAX).min(buffer.len());
                if len > 0 {
                    match port.read(&mut buffer[..len]) {
                        Ok(n) => stream.push(&buffer[..n]),
                        Err(e) if e.kind() == ErrorKind::TimedOut => {}
                        Err(e) => return Err(error(e)),
                    }
                }
                while let Some(result) = stream.next_reply() {
                    each(
                        result
                            .map(|reply| base_station_reply(&reply))
                            .map_err(|e| bad("base station reply", &*path, &e)),
                    );
                }
                Ok(())
            }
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
            Wire::Grsim(link, team, _) => link.send(&ssl_proto::robot_commands::grsim_packet(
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
            Wire::BaseStationSerial(port, path, _) => {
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
