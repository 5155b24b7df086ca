//! The `[tracker]` section of the match configuration: how noisy the world and the
//! cameras are, how sure the tracker must be before it reports something, and how far
//! ahead it predicts.

use serde::{Deserialize, Serialize};

/// Why a tracker configuration (or a ball model) cannot be used; names the key.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// A value outside the range that makes sense for its key.
    #[error("tracker.{key} = {value} {expected}")]
    OutOfRange {
        /// The key, as in the configuration file.
        key: &'static str,
        /// The value given.
        value: f64,
        /// What it must be.
        expected: &'static str,
    },
    /// Geometry (field size or ball model) the tracker cannot work with.
    #[error("geometry {key} = {value} {expected}")]
    Geometry {
        /// The field, as in `GeometryFrame`.
        key: &'static str,
        /// The value given.
        value: f64,
        /// What it must be.
        expected: &'static str,
    },
}

/// The tracker's settings. Every key is optional; noise figures are standard deviations
/// unless named `_psd`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrackerConfig {
    /// Camera capture to robots acting on the commands derived from it: the world is
    /// predicted this far past the newest capture time.
    pub latency_ms: f64,
    /// Measurement noise of a robot's position, m.
    pub robot_position_noise_m: f64,
    /// Measurement noise of a robot's heading, rad.
    pub robot_heading_noise_rad: f64,
    /// Process noise of a robot: how fast its velocity's variance grows from
    /// unmodelled acceleration, m²/s³.
    pub robot_acceleration_psd: f64,
    /// Process noise of a robot's turning: growth of its angular velocity's variance,
    /// rad²/s³.
    pub robot_angular_acceleration_psd: f64,
    /// Measurement noise of the ball's position, m.
    pub ball_position_noise_m: f64,
    /// Process noise of the ball beyond the two-phase model, m²/s³.
    pub ball_acceleration_psd: f64,
    /// A detection farther than this from its track, in standard deviations
    /// (Mahalanobis distance), is an outlier; for the ball, a kick if it is in reach.
    pub gate: f64,
    /// The fastest a ball can plausibly move, m/s: bounds what a kick can explain.
    pub max_ball_speed: f64,
    /// Frames a new object must be seen in, consistently, before it is reported.
    pub frames_to_confirm: u32,
    /// A candidate not seen again within this long is forgotten, s.
    pub candidate_timeout_s: f64,
    /// A track not seen for this long is dropped, s.
    pub drop_after_s: f64,
    /// Ball candidates tracked at once; the most credible one is reported.
    pub max_ball_tracks: u32,
    /// Detections of one object closer in time than this count as one frame (several
    /// cameras seeing it in the same time slot), ms.
    pub merge_window_ms: f64,
    /// Detections farther than this outside the boundary walls are ignored, m.
    pub field_margin_m: f64,
    /// Where the league's packets come from, with network vision or referee.
    pub network: NetworkInputs,
}

impl stack::StageConfig for TrackerConfig {
    const SECTION: &'static str = "tracker";

    fn validate(&self) -> anyhow::Result<()> {
        Ok(Self::validate(self)?)
    }

    fn check_match(&self, config: &stack::MatchConfig) -> Vec<stack::config::MatchCheck> {
        crate::check::network_inputs(self, config)
    }
}

/// The league's multicast streams the tracker listens to (`[tracker.network]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NetworkInputs {
    /// The local interface to listen on; 127.0.0.1 keeps it on this machine.
    pub interface: std::net::Ipv4Addr,
    /// Multicast group of the vision packets.
    pub vision_group: std::net::Ipv4Addr,
    /// Port of the vision packets: by default 10020 (the simulators') when the built-in
    /// simulator is the world, else 10006 (ssl-vision's).
    pub vision_port: Option<u16>,
    /// Multicast group of the game controller.
    pub referee_group: std::net::Ipv4Addr,
    /// Port of the game controller.
    pub referee_port: u16,
    /// Multicast group of tracked vision (`--vision tracked`).
    pub tracked_group: std::net::Ipv4Addr,
    /// Port of tracked vision.
    pub tracked_port: u16,
    /// The tracker whose packets are taken, by `uuid` (default: the first one heard).
    pub tracked_uuid: Option<String>,
    /// Addresses vision packets are taken from (empty: any sender on the interface);
    /// others are rejected as foreign.
    pub vision_sources: Vec<std::net::IpAddr>,
    /// Addresses referee packets are taken from (empty: any); of those, the first
    /// game controller heard (address and `source_identifier`) is the only one taken.
    pub referee_sources: Vec<std::net::IpAddr>,
}

impl NetworkInputs {
    /// The port vision packets come to with `world`: `vision_port`, else 10020 (the
    /// simulators') for the built-in world and 10006 (ssl-vision's) for an external one.
    pub fn vision_port_for(&self, world: stack::config::WorldSource) -> u16 {
        self.vision_port.unwrap_or(match world {
            stack::config::WorldSource::Sim => 10020,
            stack::config::WorldSource::External => 10006,
        })
    }

    /// Whether a vision packet from `from` is taken.
    pub fn takes_vision_from(&self, from: std::net::IpAddr) -> bool {
        self.vision_sources.is_empty() || self.vision_sources.contains(&from)
    }

    /// Whether a referee packet from `from` is taken.
    pub fn takes_referee_from(&self, from: std::net::IpAddr) -> bool {
        self.referee_sources.is_empty() || self.referee_sources.contains(&from)
    }
}

impl Default for NetworkInputs {
    fn default() -> Self {
        Self {
            interface: std::net::Ipv4Addr::LOCALHOST,
            vision_group: std::net::Ipv4Addr::new(224, 5, 23, 2),
            vision_port: None,
            referee_group: std::net::Ipv4Addr::new(224, 5, 23, 1),
            referee_port: 10003,
            tracked_group: std::net::Ipv4Addr::new(224, 5, 23, 2),
            tracked_port: 10010,
            tracked_uuid: None,
            vision_sources: Vec::new(),
            referee_sources: Vec::new(),
        }
    }
}

impl Default for TrackerConfig {
    fn default() -> Self {
        Self {
            latency_ms: 30.0,
            robot_position_noise_m: 0.003,
            robot_heading_noise_rad: 0.02,
            robot_acceleration_psd: 0.2,
            robot_angular_acceleration_psd: 5.0,
            ball_position_noise_m: 0.003,
            ball_acceleration_psd: 0.1,
            gate: 5.0,
            max_ball_speed: 10.0,
            frames_to_confirm: 3,
            candidate_timeout_s: 0.1,
            drop_after_s: 0.5,
            max_ball_tracks: 4,
            merge_window_ms: 4.0,
            field_margin_m: 0.5,
            network: NetworkInputs::default(),
        }
    }
}

impl TrackerConfig {
    /// Checks that every value makes sense; the error names the key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let positive = "must be a positive, finite number";
        let checks = [
            (
                "latency_ms",
                self.latency_ms,
                0.0..=1_000.0,
                "must be in 0..=1000",
            ),
            (
                "robot_position_noise_m",
                self.robot_position_noise_m,
                1e-6..=1.0,
                positive,
            ),
            (
                "robot_heading_noise_rad",
                self.robot_heading_noise_rad,
                1e-6..=1.0,
                positive,
            ),
            (
                "robot_acceleration_psd",
                self.robot_acceleration_psd,
                1e-9..=1e6,
                positive,
            ),
            (
                "robot_angular_acceleration_psd",
                self.robot_angular_acceleration_psd,
                1e-9..=1e6,
                positive,
            ),
            (
                "ball_position_noise_m",
                self.ball_position_noise_m,
                1e-6..=1.0,
                positive,
            ),
            (
                "ball_acceleration_psd",
                self.ball_acceleration_psd,
                1e-9..=1e6,
                positive,
            ),
            ("gate", self.gate, 1.0..=100.0, "must be in 1..=100"),
            (
                "max_ball_speed",
                self.max_ball_speed,
                0.1..=100.0,
                "must be in 0.1..=100",
            ),
            (
                "frames_to_confirm",
                f64::from(self.frames_to_confirm),
                1.0..=100.0,
                "must be in 1..=100",
            ),
            (
                "candidate_timeout_s",
                self.candidate_timeout_s,
                1e-3..=10.0,
                "must be in 0.001..=10",
            ),
            (
                "drop_after_s",
                self.drop_after_s,
                1e-3..=60.0,
                "must be in 0.001..=60",
            ),
            (
                "max_ball_tracks",
                f64::from(self.max_ball_tracks),
                1.0..=16.0,
                "must be in 1..=16",
            ),
            (
                "merge_window_ms",
                self.merge_window_ms,
                0.0..=100.0,
                "must be in 0..=100",
            ),
            (
                "field_margin_m",
                self.field_margin_m,
                0.0..=10.0,
                "must be in 0..=10",
            ),
        ];
        for (key, value, range, expected) in checks {
            // NaN fails `contains`, so it is named like any other bad value.
            if !range.contains(&value) {
                return Err(ConfigError::OutOfRange {
                    key,
                    value,
                    expected,
                });
            }
        }
        Ok(())
    }

    /// The system latency in nanoseconds.
    pub fn latency_ns(&self) -> u64 {
        seconds_to_ns(self.latency_ms / 1e3)
    }
}

/// Seconds to whole nanoseconds; negative and NaN become 0.
pub(crate) fn seconds_to_ns(seconds: f64) -> u64 {
    // `as` saturates, so no value can overflow.
    (seconds * 1e9).round().max(0.0) as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_bad_values_are_named() {
        assert_eq!(TrackerConfig::default().validate(), Ok(()));
        let bad = TrackerConfig {
            gate: f64::NAN,
            ..TrackerConfig::default()
        };
        let error = bad.validate().expect_err("NaN gate");
        assert!(error.to_string().contains("tracker.gate"), "{error}");
        let bad = TrackerConfig {
            frames_to_confirm: 0,
            ..TrackerConfig::default()
        };
        assert!(matches!(
            bad.validate(),
            Err(ConfigError::OutOfRange {
                key: "frames_to_confirm",
                ..
            })
        ));
    }

    #[test]
    fn parses_as_a_toml_section_and_rejects_unknown_keys() {
        let config: TrackerConfig =
            toml::from_str("latency_ms = 45.0\nframes_to_confirm = 5").expect("parse");
        assert_eq!(config.latency_ms, 45.0);
        assert_eq!(config.frames_to_confirm, 5);
        assert_eq!(config.drop_after_s, TrackerConfig::default().drop_after_s);
        assert_eq!(config.latency_ns(), 45_000_000);
        assert!(toml::from_str::<TrackerConfig>("latncy_ms = 1.0").is_err());
    }

    #[test]
    fn only_configured_sources_are_taken() {
        let any = NetworkInputs::default();
        let here = "127.0.0.1".parse().expect("address");
        let there = "127.0.0.2".parse().expect("address");
        assert!(any.takes_vision_from(there) && any.takes_referee_from(there));
        let config: TrackerConfig = toml::from_str(
            "[network]\nvision_sources = [\"127.0.0.1\"]\nreferee_sources = [\"127.0.0.1\"]",
        )
        .expect("parse");
        let network = &config.network;
        assert!(network.takes_vision_from(here) && !network.takes_vision_from(there));
        assert!(network.takes_referee_from(here) && !network.takes_referee_from(there));
    }
}
