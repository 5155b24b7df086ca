//! Our side of the game controller's team protocol (`ssl_proto::team`, TCP port 10008):
//! we register under our name (signed where a key is configured), ask for the
//! goalkeeper we want until it is granted, tell the controller our advantage choice,
//! and ping it, reconnecting with a growing backoff whenever the connection fails.
//!
//! The connection runs on a thread of its own ([`TeamConnection`]): nothing the
//! controller does or fails to do can hold up the stage that drives it, which only
//! queues requests and reads what happened.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Result, bail};
use ipc_types::{AdvantageChoice, WorldFrame};
use serde::{Deserialize, Serialize};

mod connection;

pub use connection::{ConnectionSettings, LinkEvent, Registration, Request, TeamConnection};

/// The `[team_client]` section.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TeamClientConfig {
    /// Whether the team client runs (read by the supervisor too).
    pub enabled: bool,
    /// The game controller's team port, `host:port`.
    pub address: String,
    /// Our private key (PKCS #1 PEM, `RSA PRIVATE KEY`) to sign every message with;
    /// none: unsigned.
    pub private_key: Option<PathBuf>,
    /// The goalkeeper we ask for from the start (`supervisor keeper N` changes it).
    pub desired_keeper: Option<u32>,
    /// How long a connection attempt may take, ms.
    pub connect_timeout_ms: u64,
    /// How long the controller may take to answer, ms.
    pub reply_timeout_ms: u64,
    /// A ping after this long without a request, ms.
    pub ping_interval_ms: u64,
    /// The first wait before reconnecting, ms; it doubles up to `reconnect_max_ms`.
    pub reconnect_min_ms: u64,
    /// The longest wait before reconnecting, ms.
    pub reconnect_max_ms: u64,
    /// A refused keeper change is asked again after this long, or at the next command.
    pub keeper_retry_ms: u64,
}

impl Default for TeamClientConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            address: format!("127.0.0.1:{}", ssl_proto::team::TEAM_PORT),
            private_key: None,
            desired_keeper: None,
            connect_timeout_ms: 1000,
            reply_timeout_ms: 1000,
            ping_interval_ms: 1000,
            reconnect_min_ms: 250,
            reconnect_max_ms: 5000,
            keeper_retry_ms: 2000,
        }
    }
}

impl stack::StageConfig for TeamClientConfig {
    const SECTION: &'static str = "team_client";

    fn validate(&self) -> Result<()> {
        let port = self
            .address
            .rsplit_once(':')
            .filter(|(host, _)| !host.is_empty())
            .and_then(|(_, port)| port.parse::<u16>().ok());
        if port.is_none() {
            bail!(
                "address = {:?} is not host:port (e.g. \"127.0.0.1:10008\")",
                self.address
            );
        }
        if let Some(keeper) = self.desired_keeper
            && keeper as usize >= ipc_types::MAX_ROBOTS
        {
            bail!("desired_keeper = {keeper} is not a robot id (0..=15)");
        }
        for (name, value) in [
            ("connect_timeout_ms", self.connect_timeout_ms),
            ("reply_timeout_ms", self.reply_timeout_ms),
            ("ping_interval_ms", self.ping_interval_ms),
            ("reconnect_min_ms", self.reconnect_min_ms),
            ("reconnect_max_ms", self.reconnect_max_ms),
            ("keeper_retry_ms", self.keeper_retry_ms),
        ] {
            if !(1..=600_000).contains(&value) {
                bail!("{name} = {value} is outside 1..=600000");
            }
        }
        if self.reconnect_min_ms > self.reconnect_max_ms {
            bail!(
                "reconnect_min_ms = {} is more than reconnect_max_ms = {}",
                self.reconnect_min_ms,
                self.reconnect_max_ms
            );
        }
        if let Some(path) = &self.private_key {
            ssl_proto::team::TeamKey::read(path)
                .map_err(|e| anyhow::anyhow!("private_key: {e}"))?;
        }
        Ok(())
    }

    /// Registers once with the game controller, as the match would, and leaves.
    fn check_match(&self, config: &stack::MatchConfig) -> Vec<stack::config::MatchCheck> {
        use stack::config::MatchCheck;
        if !self.enabled {
            return Vec::new();
        }
        let mut checks = Vec::new();
        let key = match &self.private_key {
            Some(path) => match ssl_proto::team::TeamKey::read(path) {
                Ok(key) => {
                    checks.push(MatchCheck::ok(
                        "team key",
                        format!("{} loaded: every message is signed", path.display()),
                    ));
                    Some(key)
                }
                Err(error) => {
                    checks.push(MatchCheck::failed("team key", error.to_string()));
                    return checks;
                }
            },
            None => None,
        };
        let name = &config.game.team_name;
        if config.game.world == stack::config::WorldSource::Sim {
            checks.push(MatchCheck::ok(
                format!("game controller {}", self.address),
                "the built-in one, which answers once the match starts",
            ));
            return checks;
        }
        let registration = Registration {
            settings: self.settings(),
            team_name: name.clone(),
            team: None,
            key,
        };
        let what = format!("game controller {}", self.address);
        checks.push(match registration.register(|| {}) {
            Ok((_, _, verification)) => {
                MatchCheck::ok(what, format!("registered as {name:?} ({verification})"))
            }
            Err(reason) => MatchCheck::failed(what, reason),
        });
        checks
    }
}

impl TeamClientConfig {
    /// The connection's timings.
    pub fn settings(&self) -> ConnectionSettings {
        ConnectionSettings {
            address: self.address.clone(),
            connect_timeout: Duration::from_millis(self.connect_timeout_ms),
            reply_timeout: Duration::from_millis(self.reply_timeout_ms),
            ping_interval: Duration::from_millis(self.ping_interval_ms),
            reconnect_min: Duration::from_millis(self.reconnect_min_ms),
            reconnect_max: Duration::from_millis(self.reconnect_max_ms),
        }
    }
}

/// How near the ball our robot must be to have it, m.
pub const POSSESSION_M: f32 = 0.15;

/// Our advantage choice in `world` (our frame): CONTINUE while we have the ball in
/// their half (our robot nearest it, within [`POSSESSION_M`], nearer than any of
/// theirs), else STOP. The choice only matters for the opponent's fouls the game
/// controller would stop the game for; play on where stopping would cost us the ball.
pub fn advantage_choice(world: &WorldFrame) -> AdvantageChoice {
    let ball = &world.ball;
    if ball.valid == 0 || ball.position[0] <= 0.0 {
        return AdvantageChoice::Stop;
    }
    let nearest = |robots: &[ipc_types::RobotState]| {
        robots
            .iter()
            .filter(|r| r.valid != 0)
            .map(|r| {
                let (dx, dy) = (
                    r.position[0] - ball.position[0],
                    r.position[1] - ball.position[1],
                );
                dx.hypot(dy)
            })
            .fold(f32::INFINITY, f32::min)
    };
    let (ours, theirs) = (nearest(&world.ours), nearest(&world.theirs));
    if ours <= POSSESSION_M && ours < theirs {
        AdvantageChoice::Continue
    } else {
        AdvantageChoice::Stop
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bytemuck::Zeroable;
    use stack::StageConfig;

    fn world(ball: [f32; 2], ours: [f32; 2], theirs: [f32; 2]) -> WorldFrame {
        let mut world = WorldFrame::zeroed();
        world.ball.valid = 1;
        world.ball.position = [ball[0], ball[1], 0.0];
        world.ours[1].valid = 1;
        world.ours[1].position = ours;
        world.theirs[4].valid = 1;
        world.theirs[4].position = theirs;
        world
    }

    #[test]
    fn we_play_on_only_with_the_ball_in_their_half() {
        use AdvantageChoice::*;
        assert_eq!(
            advantage_choice(&world([1.0, 0.0], [0.9, 0.0], [2.0, 0.0])),
            Continue
        );
        // In our half, not ours, theirs nearer, or lost: stop.
        assert_eq!(
            advantage_choice(&world([-1.0, 0.0], [-0.9, 0.0], [2.0, 0.0])),
            Stop
        );
        assert_eq!(
            advantage_choice(&world([1.0, 0.0], [0.5, 0.0], [2.0, 0.0])),
            Stop
        );
        assert_eq!(
            advantage_choice(&world([1.0, 0.0], [0.9, 0.0], [1.05, 0.0])),
            Stop
        );
        let mut lost = world([1.0, 0.0], [0.9, 0.0], [2.0, 0.0]);
        lost.ball.valid = 0;
        assert_eq!(advantage_choice(&lost), Stop);
        assert_eq!(advantage_choice(&WorldFrame::zeroed()), Stop);
    }

    #[test]
    fn bad_settings_are_named() {
        let bad = |text: &str| {
            let config: TeamClientConfig = toml::from_str(text).expect("parses");
            format!("{:#}", config.validate().expect_err(text))
        };
        assert!(bad("address = \"10008\"").contains("address = \"10008\""));
        assert!(bad("address = \"gc:port\"").contains("not host:port"));
        assert!(bad("desired_keeper = 16").contains("desired_keeper = 16"));
        assert!(bad("reply_timeout_ms = 0").contains("reply_timeout_ms = 0"));
        assert!(bad("reconnect_min_ms = 9000").contains("reconnect_min_ms = 9000"));
        let missing = bad("private_key = \"/nonexistent/team.key.pem\"");
        assert!(missing.contains("private_key") && missing.contains("/nonexistent/team.key.pem"));
        TeamClientConfig::default()
            .validate()
            .expect("defaults are valid");
        let named: TeamClientConfig =
            toml::from_str("address = \"gc.local:10008\"").expect("parses");
        named.validate().expect("a host name is an address");
    }
}
