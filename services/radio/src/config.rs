//! The radio's settings: the `[radio]` section of the match configuration.

use std::net::{Ipv4Addr, SocketAddr, SocketAddrV4};
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

/// Where the radio sends the commands.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum OutputKind {
    /// The built-in simulator, through the `radio` topic.
    #[default]
    Simulator,
    /// grSim's command port (`grSim_Packet`).
    Grsim,
    /// The league's simulation protocol (`RobotControl`), as the ER-Force simulator
    /// and grSim speak it.
    Simulation,
    /// Real robots, through a base station on a serial port or UDP.
    BaseStation,
}

/// The base station of real robots.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BaseStationConfig {
    /// Serial device of the base station (e.g. `/dev/ttyUSB0`); when unset the packets
    /// go to `udp_address` instead.
    pub serial_port: Option<PathBuf>,
    /// Baud rate of the serial port (≥ 230 400 keeps up with 16 robots at 60 Hz).
    pub baud_rate: u32,
    /// UDP address of a networked base station (default port 10050: 10010 is the
    /// league's tracked vision).
    pub udp_address: SocketAddr,
}

impl Default for BaseStationConfig {
    fn default() -> Self {
        Self {
            serial_port: None,
            baud_rate: 460_800,
            udp_address: local(10_050),
        }
    }
}

/// The radio's settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RadioConfig {
    /// Where the commands go.
    pub output: OutputKind,
    /// Stops are sent once commands have not arrived for this long, ms.
    pub watchdog_ms: u32,
    /// grSim's command address.
    pub grsim_address: SocketAddr,
    /// Port grSim sends blue robots' status to (its `BlueStatusSendPort`), at the
    /// address the commands come from.
    pub grsim_blue_status_port: u16,
    /// Port grSim sends yellow robots' status to (its `YellowStatusSendPort`).
    pub grsim_yellow_status_port: u16,
    /// Address for blue robots' `RobotControl`.
    pub simulation_blue_address: SocketAddr,
    /// Address for yellow robots' `RobotControl`.
    pub simulation_yellow_address: SocketAddr,
    /// The real robots' base station.
    pub base_station: BaseStationConfig,
}

impl stack::StageConfig for RadioConfig {
    const SECTION: &'static str = "radio";

    fn validate(&self) -> anyhow::Result<()> {
        Ok(Self::validate(self)?)
    }

    /// Opens the output the match would send on.
    fn check_match(&self, config: &stack::MatchConfig) -> Vec<stack::config::MatchCheck> {
        use stack::config::MatchCheck;
        let color = config.game.team_color;
        let destination = match self.output {
            OutputKind::Simulator => "the built-in simulator (radio topic)".to_owned(),
            OutputKind::Grsim => format!(
                "grSim at {}, its robot status on port {}",
                self.grsim_address,
                match color {
                    ipc_types::TeamColor::Blue => self.grsim_blue_status_port,
                    ipc_types::TeamColor::Yellow => self.grsim_yellow_status_port,
                }
            ),
            OutputKind::Simulation => format!(
                "simulation protocol at {}",
                match color {
                    ipc_types::TeamColor::Blue => self.simulation_blue_address,
                    ipc_types::TeamColor::Yellow => self.simulation_yellow_address,
                }
            ),
            OutputKind::BaseStation => match &self.base_station.serial_port {
                Some(path) => format!("base station on {}", path.display()),
                None => format!("base station at {}", self.base_station.udp_address),
            },
        };
        let what = format!("radio output to {destination}");
        vec![match crate::RadioLink::open(self, color) {
            Ok(_) => MatchCheck::ok(what, format!("open, commanding the {color} robots")),
            Err(error) => MatchCheck::failed(what, error.to_string()),
        }]
    }
}

fn local(port: u16) -> SocketAddr {
    SocketAddr::V4(SocketAddrV4::new(Ipv4Addr::LOCALHOST, port))
}

impl Default for RadioConfig {
    fn default() -> Self {
        Self {
            output: OutputKind::Simulator,
            watchdog_ms: 50,
            grsim_address: local(20_011),
            grsim_blue_status_port: 30_011,
            grsim_yellow_status_port: 30_012,
            simulation_blue_address: local(10_301),
            simulation_yellow_address: local(10_302),
            base_station: BaseStationConfig::default(),
        }
    }
}

/// A setting the radio cannot work with.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The watchdog would let robots drive on longer than their own firmware does.
    #[error(
        "radio.watchdog_ms = {0} is out of range: it must be 1..=100 (the robots stop by \
         themselves after 100 ms)"
    )]
    Watchdog(u32),
    /// A serial link too slow for the frame rate.
    #[error("radio.base_station.baud_rate = {0} is too slow: use at least 9600")]
    BaudRate(u32),
}

impl RadioConfig {
    /// Checks the settings, naming the first one that is wrong.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !(1..=100).contains(&self.watchdog_ms) {
            return Err(ConfigError::Watchdog(self.watchdog_ms));
        }
        if self.base_station.baud_rate < 9_600 {
            return Err(ConfigError::BaudRate(self.base_station.baud_rate));
        }
        Ok(())
    }

    /// The watchdog's timeout, ns.
    pub fn watchdog_ns(&self) -> u64 {
        u64::from(self.watchdog_ms) * 1_000_000
    }
}
