//! The `[viewer]` section of the match configuration.

use std::net::SocketAddr;

use anyhow::{Result, bail};
use serde::Deserialize;

use crate::hosts::HostPort;

/// The viewer's documented default port.
pub const DEFAULT_PORT: u16 = 8060;

/// The `[viewer]` section.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ViewerConfig {
    /// Whether `supervisor match` starts the viewer (`--no-viewer` turns it off).
    pub enabled: bool,
    /// Where the page is served; loopback unless a team asks for another interface.
    pub address: String,
    /// Highest rate a client is sent world frames at, Hz (clients may ask for less).
    pub max_rate_hz: f64,
    /// Browsers served at once; more are refused with 503.
    pub max_clients: usize,
    /// Send the planner's search tree (10 Hz at most) as well as the paths.
    pub tree: bool,
    /// Names a browser may open the viewer by besides its address, `localhost` and
    /// loopback IPs (e.g. `"team-pc.local"` for the viewer's port, or
    /// `"team-pc.local:80"`); requests naming any other host are refused with 403.
    pub allowed_hosts: Vec<String>,
}

impl stack::StageConfig for ViewerConfig {
    const SECTION: &'static str = "viewer";

    fn validate(&self) -> anyhow::Result<()> {
        Self::validate(self)
    }
}

impl Default for ViewerConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            address: format!("127.0.0.1:{DEFAULT_PORT}"),
            max_rate_hz: 60.0,
            max_clients: 8,
            tree: true,
            allowed_hosts: Vec::new(),
        }
    }
}

impl ViewerConfig {
    /// Checks values that parse but make no sense; errors name the key.
    pub fn validate(&self) -> Result<()> {
        self.socket_address()?;
        if !(self.max_rate_hz.is_finite() && (1.0..=60.0).contains(&self.max_rate_hz)) {
            bail!(
                "viewer.max_rate_hz = {} is outside 1..=60",
                self.max_rate_hz
            );
        }
        if !(1..=64).contains(&self.max_clients) {
            bail!(
                "viewer.max_clients = {} is outside 1..=64",
                self.max_clients
            );
        }
        self.allowed_hosts()?;
        Ok(())
    }

    /// The `allowed_hosts` entries, parsed.
    pub fn allowed_hosts(&self) -> Result<Vec<HostPort>> {
        self.allowed_hosts
            .iter()
            .map(|entry| match HostPort::parse(entry) {
                Some(host) => Ok(host),
                None => bail!(
                    "viewer.allowed_hosts entry {entry:?} is not a host name with an optional port (e.g. \"team-pc.local:{DEFAULT_PORT}\")"
                ),
            })
            .collect()
    }

    /// The address to listen on.
    pub fn socket_address(&self) -> Result<SocketAddr> {
        match self.address.parse() {
            Ok(address) => Ok(address),
            Err(_) => bail!(
                "viewer.address = {:?} is not an IP address and port (e.g. \"127.0.0.1:{DEFAULT_PORT}\")",
                self.address
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_loopback_on_the_documented_port() {
        let config = ViewerConfig::default();
        config.validate().expect("valid");
        let address = config.socket_address().expect("address");
        assert!(address.ip().is_loopback());
        assert_eq!(address.port(), DEFAULT_PORT);
    }

    #[test]
    fn bad_values_name_the_key() {
        let config = ViewerConfig {
            address: "localhost".into(),
            ..ViewerConfig::default()
        };
        let error = format!("{:#}", config.validate().expect_err("no port"));
        assert!(error.contains("viewer.address"), "{error}");
        let config = ViewerConfig {
            max_rate_hz: 0.0,
            ..ViewerConfig::default()
        };
        let error = format!("{:#}", config.validate().expect_err("rate"));
        assert!(error.contains("viewer.max_rate_hz"), "{error}");
        let config = ViewerConfig {
            allowed_hosts: vec!["team-pc.local:8060".into(), "http://team-pc.local/".into()],
            ..ViewerConfig::default()
        };
        let error = format!("{:#}", config.validate().expect_err("a URL"));
        assert!(
            error.contains("viewer.allowed_hosts") && error.contains("\"http://team-pc.local/\""),
            "{error}"
        );
    }
}
